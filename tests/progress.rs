//! The per-step output of `meniscus run`: step lines off a terminal, a live bar on one,
//! none with `--quiet`, lines with `--verbose`.

mod common;
use common::*;

use std::process::Command;

/// A short run: 14 steps of plane Couette flow in well under a second.
const CASE: &str = "cases/channel/couette.toml";

/// The step lines of a run's standard error ("step     14  t = 3.00000e0  dt = ...").
fn step_lines(err: &str) -> Vec<&str> {
    err.lines()
        .filter(|l| l.starts_with("step ") && l.contains(" t = ") && l.contains(" dt = "))
        .collect()
}

/// Runs the short case into a fresh folder named `name` with `flags`.
fn run(name: &str, flags: &[&str]) -> std::process::Output {
    let dir = tmpdir(name);
    let mut args = vec!["run", CASE, "--no-fields", "--out", s(&dir)];
    args.extend_from_slice(flags);
    meniscus(&args)
}

/// Goal: with standard error not a terminal (a log file, CI) the run prints its step
/// lines, the last one at the end time, and no bar.
#[test]
fn not_a_terminal_prints_step_lines() {
    let out = run("plain", &[]);
    assert!(out.status.success(), "{}", stderr(&out));
    let err = stderr(&out);
    let lines = step_lines(&err);
    assert!(!lines.is_empty(), "no step line: {err}");
    assert!(
        lines.last().unwrap().contains("t = 3.00000e0"),
        "the last step line is not at the end time: {err}"
    );
    assert!(
        !err.contains('\r') && !err.contains("left)"),
        "a bar: {err}"
    );
    assert!(err.contains("meniscus: done"), "{err}");
}

/// Goal: `--quiet` prints no step line, still the final "meniscus: done" line, and the
/// run succeeds.
#[test]
fn quiet_prints_no_step_line() {
    let out = run("quiet", &["--quiet"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(step_lines(&err).is_empty(), "step lines: {err}");
    assert!(!err.contains("left)"), "a bar: {err}");
    assert!(err.contains("meniscus: done"), "{err}");
}

/// Goal: `--verbose` prints the step lines.
#[test]
fn verbose_prints_step_lines() {
    let out = run("verbose", &["--verbose"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(!step_lines(&err).is_empty(), "no step line: {err}");
    assert!(err.contains("meniscus: done"), "{err}");
}

/// Goal: `--quiet --verbose` is refused as a bad command line (exit 2) before anything
/// runs.
#[test]
fn quiet_and_verbose_conflict() {
    let dir = tmpdir("conflict");
    let out = meniscus(&[
        "run",
        CASE,
        "--no-fields",
        "--out",
        s(&dir),
        "--quiet",
        "--verbose",
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("cannot be used with"),
        "{}",
        stderr(&out)
    );
    assert!(!dir.join("summary.json").exists(), "it ran");
}

/// Goal: on a terminal (a pseudo-terminal from `script`) the run draws the bar, full at
/// the end, instead of the step lines; `--verbose` there gives the lines and no bar.
/// Skipped without `script` (util-linux).
#[test]
fn terminal_draws_the_bar() {
    if Command::new("script").arg("--version").output().is_err() {
        eprintln!("skipped: script is not on PATH");
        return;
    }
    let on_terminal = |name: &str, flag: &str| {
        let dir = tmpdir(name);
        let cmd = format!(
            "{} run {CASE} --no-fields --out {} {flag}",
            env!("CARGO_BIN_EXE_meniscus"),
            s(&dir)
        );
        let out = Command::new("script")
            .args(["-qec", &cmd, "/dev/null"])
            .current_dir(root())
            .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
            .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
            .env("OMP_NUM_THREADS", "1")
            .output()
            .expect("cannot start script");
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        eprintln!("--- terminal ({flag})\n{text}");
        assert!(out.status.success(), "{text}");
        assert!(text.contains("meniscus: done"), "{text}");
        text
    };
    let bar = on_terminal("tty-bar", "");
    assert!(
        bar.contains("100% t 3.0000e0/3.0000e0 s  step 14"),
        "no full bar: {bar}"
    );
    assert!(
        step_lines(&bar).is_empty(),
        "step lines with the bar: {bar}"
    );
    let lines = on_terminal("tty-verbose", "--verbose");
    assert!(!step_lines(&lines).is_empty(), "no step line: {lines}");
    assert!(!lines.contains("100% t "), "a bar with --verbose: {lines}");
}
