//! The case templates of `cases/templates/`: every one is a valid case and runs end to
//! end (cut to a few steps here), and the folder's README lists each of them.

mod common;
use common::*;

use std::path::PathBuf;

/// The templates: every `cases/templates/*.toml`, sorted, as paths relative to the root.
fn templates() -> Vec<String> {
    let dir = root().join("cases/templates");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .map(|n| format!("cases/templates/{n}"))
        .collect();
    names.sort();
    names
}

/// The value of the first line `key = value` (a number, comment stripped) in `text`.
fn value_of(text: &str, key: &str) -> Option<f64> {
    text.lines().find_map(|l| {
        let (k, v) = l.split_once('=')?;
        if k.trim() != key {
            return None;
        }
        v.split('#').next()?.trim().parse().ok()
    })
}

/// `text` with its `end_time = ...` line replaced by `end_time = end`.
fn with_end_time(text: &str, end: f64) -> String {
    text.lines()
        .map(|l| match l.split_once('=') {
            Some((k, _)) if k.trim() == "end_time" => format!("end_time = {end:e}"),
            _ => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Goal: the folder holds the six templates the README's table lists (flow, free
/// surface, DEM, settling sphere, floating sphere, Poisson), each 30-80 lines, and
/// every one passes `meniscus check` (case, mesh and patches valid; it prints the
/// effects it would solve).
#[test]
fn every_template_passes_check() {
    let names = templates();
    let readme = std::fs::read_to_string(root().join("cases/templates/README.md")).unwrap();
    for stem in [
        "flow",
        "free_surface",
        "dem",
        "settling_sphere",
        "floating",
        "poisson",
    ] {
        let name = format!("cases/templates/{stem}.toml");
        assert!(names.contains(&name), "{name} missing");
    }
    for name in &names {
        let file = name.rsplit('/').next().unwrap();
        assert!(
            readme.contains(&format!("`{file}`")),
            "README.md does not list {file}"
        );
        let lines = std::fs::read_to_string(root().join(name))
            .unwrap()
            .lines()
            .count();
        assert!((30..=80).contains(&lines), "{name}: {lines} lines");
        let out = meniscus(&["check", s(&root().join(name))]);
        assert!(
            out.status.success(),
            "{name}: check failed: {}",
            stderr(&out)
        );
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("effects:"), "{name}: {text}");
    }
}

/// Goal: every template runs end to end — meshed, solved, summary written — with its
/// end time cut to five of its first steps (`dt`; the Poisson template, a single
/// steady solve, as it stands), from a copy in a temporary folder with the mesh path
/// made absolute: the run succeeds, reaches the cut end time in at least one step, and
/// every metric of its `summary.json` is a finite number.
#[test]
fn every_template_runs_a_few_steps() {
    let d = tmpdir("templates");
    for name in templates() {
        let stem = name.rsplit('/').next().unwrap().trim_end_matches(".toml");
        let text = std::fs::read_to_string(root().join(&name)).unwrap();
        let end = value_of(&text, "dt").map(|dt| 5.0 * dt);
        let case: PathBuf = edited(&name, &d, &format!("{stem}.toml"), |t| match end {
            Some(end) => with_end_time(&t, end),
            None => t,
        });
        let out_dir = d.join(stem);
        let out = meniscus(&["run", s(&case), "--out", s(&out_dir), "--no-fields"]);
        let summary = run_ok(&out, &out_dir);
        let metrics = summary["metrics"]
            .as_object()
            .unwrap_or_else(|| panic!("{name}: no metrics in {summary}"));
        assert!(!metrics.is_empty(), "{name}: no metrics");
        for (k, v) in metrics {
            let x = v
                .as_f64()
                .unwrap_or_else(|| panic!("{name}: metric {k} = {v} is not a number"));
            assert!(x.is_finite(), "{name}: metric {k} = {x}");
        }
        if let Some(end) = end {
            let t = metric(&summary, "end_time");
            assert!(
                (t - end).abs() < 1e-9 * end,
                "{name}: ended at {t}, not {end}"
            );
            assert!(metric(&summary, "steps") >= 1.0, "{name}: no step");
        }
    }
}
