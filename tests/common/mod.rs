//! Helpers shared by the CLI-level test binaries: run `meniscus` (plain or under
//! `mpirun`), read its JSON output, make temporary folders.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh, empty temporary folder for one test.
pub fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("meniscus-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn env(cmd: &mut Command) -> &mut Command {
    cmd.env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("OMP_NUM_THREADS", "1")
        .current_dir(root())
}

/// Runs `meniscus ARGS` as a plain process (one rank).
pub fn meniscus(args: &[&str]) -> Output {
    let out = env(&mut Command::new(env!("CARGO_BIN_EXE_meniscus")))
        .args(args)
        .output()
        .expect("cannot start meniscus");
    echo(&out);
    out
}

/// Runs `mpirun -n N meniscus ARGS`.
pub fn mpirun(n: usize, args: &[&str]) -> Output {
    let out = env(&mut Command::new("mpirun"))
        .args(["-n", &n.to_string(), "--oversubscribe"])
        .arg(env!("CARGO_BIN_EXE_meniscus"))
        .args(args)
        .output()
        .expect("cannot start mpirun (ci/setup.sh installs openmpi-bin)");
    echo(&out);
    out
}

fn echo(out: &Output) {
    eprintln!("--- stdout\n{}", String::from_utf8_lossy(&out.stdout));
    eprintln!("--- stderr\n{}", String::from_utf8_lossy(&out.stderr));
}

/// Standard error as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Reads a JSON file.
pub fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// A metric of a `summary.json`.
pub fn metric(summary: &serde_json::Value, name: &str) -> f64 {
    summary["metrics"][name]
        .as_f64()
        .unwrap_or_else(|| panic!("metric {name} missing in {summary}"))
}

/// Asserts success and returns the run's `summary.json`.
pub fn run_ok(out: &Output, dir: &Path) -> serde_json::Value {
    assert!(out.status.success(), "meniscus failed: {}", stderr(out));
    json(&dir.join("summary.json"))
}

/// Path as &str.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Runs `case` into `out_dir` and asserts the run is refused with an error naming `key`
/// and writes no summary (`what` names the case in the messages).
pub fn assert_run_refused(case: &Path, out_dir: &Path, key: &str, what: &str) {
    let out = meniscus(&["run", s(case), "--out", s(out_dir)]);
    assert!(!out.status.success(), "{what}: ran");
    let err = stderr(&out);
    assert!(err.contains(key), "{what}: {err}");
    assert!(
        !out_dir.join("summary.json").exists(),
        "{what}: wrote a summary"
    );
}

/// Runs `case` with `--param param` and no fields into `out` on `ranks` ranks; the summary.
pub fn run_case(case: &Path, param: &str, ranks: usize, out: &Path) -> serde_json::Value {
    let args = [
        "run",
        s(case),
        "--param",
        param,
        "--no-fields",
        "--out",
        s(out),
    ];
    let output = if ranks > 1 {
        mpirun(ranks, &args)
    } else {
        meniscus(&args)
    };
    run_ok(&output, out)
}

/// A case file in the test folder with the meshes' path made absolute and `edit` applied.
pub fn edited(case: &str, dir: &Path, name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(root().join(case))
        .unwrap()
        .replace("../../meshes/", &format!("{}/", s(&root().join("meshes"))));
    let path = dir.join(name);
    std::fs::write(&path, edit(text)).unwrap();
    path
}

/// The coarse settling case, written into `dir` as `case.toml`: a 3 mm sphere of
/// 3000 kg/m³ released in a 10 x 10 x 20 mm box of a viscous liquid (0.5 Pa s), h = 1 mm,
/// ten steps of 0.2 ms; `extra_particles` goes into `[particles]`, `coupling` adds the
/// `[coupling]` section. Its path.
pub fn settling_case(dir: &std::path::Path, extra_particles: &str, coupling: bool) -> String {
    let text = format!(
        r#"
[mesh]
file = "{root}/meshes/settling_box.geo"
parameters = {{ Lx = 0.01, Ly = 0.01, Lz = 0.02, h = 0.001 }}
[flow]
density = 1000.0
viscosity = 0.5
gravity = [0.0, 0.0, -9.81]
[time]
end_time = 0.002
dt = 2e-4
[boundary."*"]
type = "wall"
{coupling}
[particles]
gravity = [0.0, 0.0, -9.81]
{extra_particles}
[[particles.material]]
name = "sphere"
density = 3000.0
youngs_modulus = 1e7
poisson_ratio = 0.3
[particles.contact]
restitution = 0.5
friction = 0.3
[[particles.insert]]
kind = "list"
material = "sphere"
radius = 0.0015
positions = [[0.005, 0.005, 0.012]]
"#,
        root = root().display(),
        coupling = if coupling { "[coupling]" } else { "" },
    );
    let p = dir.join("case.toml");
    std::fs::write(&p, text).unwrap();
    s(&p).to_string()
}

/// An edit of a case file.
pub type Edit = fn(String) -> String;

/// Each `(what, edit, key)` applied to `case` makes a run that fails naming `key` and
/// writes no summary (the edit must change the file).
pub fn assert_refused(case: &str, d: &Path, cases: &[(&str, Edit, &str)]) {
    let base = edited(case, d, "base.toml", |t| t);
    for (k, (what, edit, key)) in cases.iter().enumerate() {
        let bad = edited(case, d, &format!("bad{k}.toml"), *edit);
        assert_ne!(
            std::fs::read_to_string(&bad).unwrap(),
            std::fs::read_to_string(&base).unwrap(),
            "{what}: the edit did not change the file"
        );
        assert_run_refused(&bad, &d.join(format!("out{k}")), key, what);
    }
}
