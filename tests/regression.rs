//! Regression guard: quick variants of the validation and benchmark cases, run through
//! the `meniscus` binary on one rank, their figures compared with the values committed
//! in `tests/reference/regression/<run>.json`. It exists so that a refactor (of the time
//! loops, first) can be shown to change none of them.
//!
//! Regenerate the references (after a change that is meant to move the figures, and
//! only then) with
//!
//! ```sh
//! UPDATE_REFERENCE=1 cargo test --release --locked --test regression -- --test-threads=2
//! ```
//!
//! which rewrites the files instead of comparing; a test-name filter regenerates one run
//! only (`... --test regression -- oscillating_drop`). Review the diff before committing.
//!
//! What is pinned: every number in every JSON file the command writes (`summary.json`:
//! `cells`, `metrics`, `quality`, `partition`; `study.json`: each level's cells, metrics
//! and variants, the observed orders; `validation.json`: each row's value, reference,
//! error and tolerance, and `pass`; the summaries of a validation's runs) and, for the
//! DEM run, the last frame of `particles.csv`; plus the exit status. Names are the JSON
//! path (`summary/metrics/kinetic_energy`, `study/levels[N=16]/metrics/l2_error`,
//! `validation/rows[<label>]/error`). Left out: timing and throughput figures, by the
//! one rule of [`is_timing`]. A figure missing from the run is a difference too; one new
//! in it is listed on stderr but is not (a change may report more figures, it must not
//! change the ones it reported).
//!
//! How a figure is compared (the rule is written beside each value in the reference
//! file, and the file's rule is the one applied):
//! - by default `|new - ref| <= tolerance * max(|ref|, floor)`, floor 0 unless said;
//! - the run's tolerance is 1e-9 relative; 1e-6 for the long or unstable transients
//!   (both dam breaks, the oscillating drop, the rising bubble, ten Cate's Re 32 sphere,
//!   the DKT pair), where another CPU's round-off could grow over hundreds of steps (the
//!   libraries are CPU-independent: reference BLAS, generic PETSc and hypre; glibc picks
//!   its `exp`/`sin`/`pow` variants by CPU feature, and those can differ in the last bit);
//!   each reference file says which and why;
//! - values that are pure round-off are bounded, not pinned: `|new| <= 10 * max(|ref|,
//!   floor)`. These are the continuity and flux-divergence defects and the volume
//!   changes ([`ROUND_OFF`]), the components of a vector below 1e-5 of its magnitude
//!   (a sphere's sideways velocity and force on a symmetry line, the sideways mean flow
//!   of a closed box, a DEM sphere's spin about z: floor 1e-10 of the magnitude), the
//!   value and error of a validation row that checks round-off (its tolerance <= 1e-9:
//!   packings, van der Waals; floor 1e-15), and what a run names (the still tank's
//!   kinetic energy of 1e-26 J, its velocity and Courant number);
//! - quantities with a natural scale of one are compared against that scale: the liquid
//!   fraction's bounds to 1e-10 absolute (the issue's bound is 1e-9, the excursions are
//!   1e-12), the mesh's non-orthogonality [deg] and skewness to the run's tolerance
//!   absolute (both zero on a Cartesian mesh up to round-off);
//! - the final residual of an iterative solve stopped at rtol 1e-10 carries its
//!   round-off amplified by 1 / rtol: 1e-4 relative (the errors beside it stay at 1e-9).
//!
//! Reproducibility, checked when the references were written: two consecutive
//! `UPDATE_REFERENCE=1` runs of the whole binary on one machine (AMD EPYC, Debian 12
//! packages, one rank, `OMP_NUM_THREADS=1`) wrote byte-identical files, 1259 figures
//! (values are written shortest-round-trip, so identical text is identical bits). On one
//! machine, then, a refactor that keeps the arithmetic moves nothing here; the
//! tolerances only leave room for another x86_64 CPU. How much a perturbation grows was
//! measured on 2 ranks, whose Krylov iterates differ from one rank's at the solvers'
//! tolerance (1e-10, a million times round-off): the figures moved by 1e-14 (single
//! vortex) to 3e-8 (rising bubble), the validation errors (differences, which magnify)
//! by up to 2.5e-5, the DKT pair's sideways flow by 1.5e-4; the dam breaks, whose
//! non-final pressure correctors stop at 5 % (interFoam's relTol), by 6.5e-3 (Martin &
//! Moyce's largest velocity) and 0.36 (the tutorial's mean curvature, over the splash),
//! but with every corrector solved to its tolerance the tutorial's by 6e-11 after 299
//! steps. Round-off grown as much stays far inside 1e-9; the 1e-6 of the transients is
//! margin, not need. Two known soft spots on another CPU: a last-bit difference that
//! moves one of those 5 % solves across its stopping test moves a dam break's figures
//! by 1e-3 or more, beyond any sensible tolerance; and the DEM energy validation
//! follows 100 spheres for 1e5 steps, chaotic (its arithmetic is +, *, /, sqrt, exact
//! on any IEEE machine; libm enters only in the set-up). If either moves on a
//! CI machine while this one reproduces its references, regenerate them there.
//!
//! Cost: 138 to 214 s with `--test-threads=2` on the 2-core development machine while
//! another build and test suite shared it (load 3.5 to 5); `validate drag --quick` (100 s
//! or more) is the longest run, the others take 1 to 35 s.

mod common;
use common::*;

use serde_json::{json, Map, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Output;

/// Timing and throughput figures, which no reference can pin: compared by the last
/// component of a figure's name. `wall_s`, `cpu_s`, `loop_s`, `dem_s`, `solve_s` and any
/// other `*_s`; `solve_s_per_unknown` and the like (`*_s_*`); `cell_steps_per_s`,
/// `particle_steps_per_s`; the `timings` table of a summary.
fn is_timing(component: &str) -> bool {
    component == "timings" || component.ends_with("_s") || component.contains("_s_")
}

/// Figures that are round-off by construction: bounded by ten times the recorded value
/// (or the floor given here, whichever is larger), not pinned.
const ROUND_OFF: [(&str, f64); 4] = [
    ("max_continuity_error", 1e-12),
    ("flux_divergence_defect", 1e-16),
    ("volume_change_per_step", 1e-15),
    ("volume_drift", 1e-15),
];

/// The factor of the upper-bound rule.
const BOUND_FACTOR: f64 = 10.0;

/// A vector's component below this fraction of the vector's magnitude is round-off: the
/// sideways velocities and forces of a sphere on a symmetry line are 1e-8 to 1e-15 of
/// its speed and force, the mean sideways flow of a closed box 1e-6 of the mean flow
/// along the motion (itself a residue of zero); the first physical one, the DKT pair's
/// sideways drift, is 6e-5.
const COMPONENT_NOISE: f64 = 1e-5;

/// A validation row whose own tolerance is at or below this checks round-off (the
/// packings to 1e-9, van der Waals to 1e-10): its value and error are round-off.
const ROUND_OFF_CHECK: f64 = 1e-9;

/// A run's figures: name → value (`None`: null in the JSON, i.e. NaN or infinite).
type Figures = BTreeMap<String, Option<f64>>;

/// How one figure is compared.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Rule {
    /// `|new - ref| <= tolerance * max(|ref|, floor)`.
    Close { tolerance: f64, floor: f64 },
    /// `|new| <= factor * max(|ref|, floor)`: round-off, bounded.
    AtMost { factor: f64, floor: f64 },
}

impl Rule {
    fn holds(&self, reference: f64, new: f64) -> bool {
        match *self {
            Rule::Close { tolerance, floor } => {
                (new - reference).abs() <= tolerance * reference.abs().max(floor)
            }
            Rule::AtMost { factor, floor } => new.abs() <= factor * reference.abs().max(floor),
        }
    }

    fn describe(&self) -> String {
        match *self {
            Rule::Close { tolerance, floor } if floor > 0.0 => {
                format!("|new - ref| <= {tolerance:e} * max(|ref|, {floor:e})")
            }
            Rule::Close { tolerance, .. } => format!("relative tolerance {tolerance:e}"),
            Rule::AtMost { factor, floor } => {
                format!("bound |new| <= {factor} * max(|ref|, {floor:e})")
            }
        }
    }
}

/// One guarded run: its reference file's name, what was run, the default tolerance and
/// its reason, and the figures the run itself declares round-off (by last name component).
struct Guard {
    name: &'static str,
    command: String,
    tolerance: f64,
    why: &'static str,
    round_off: &'static [(&'static str, f64, &'static str)],
}

/// Why the default tolerances (written into each reference file).
const EXACT: &str = "one rank, bitwise reproducible on one machine; 1e-9 leaves room for another CPU's last-bit differences (glibc's exp/sin/pow variants) in a run that does not amplify them";
const TRANSIENT: &str = "a long or unstable transient (free surface with an adaptive step, or particles in a wake): another CPU's last-bit differences may grow over the steps, so 1e-6, still far below any change made on purpose";

impl Guard {
    fn new(name: &'static str, command: String, transient: bool) -> Guard {
        Guard {
            name,
            command,
            tolerance: if transient { 1e-6 } else { 1e-9 },
            why: if transient { TRANSIENT } else { EXACT },
            round_off: &[],
        }
    }

    fn path(&self) -> PathBuf {
        root()
            .join("tests/reference/regression")
            .join(format!("{}.json", self.name))
    }

    /// The rule for figure `name` among `figures`, and why when it is not the default.
    fn rule(&self, name: &str, figures: &Figures) -> (Rule, Option<String>) {
        let last = name.rsplit('/').next().unwrap_or(name);
        let bound = |floor: f64| Rule::AtMost {
            factor: BOUND_FACTOR,
            floor,
        };
        if let Some((_, floor, why)) = self.round_off.iter().find(|(n, ..)| *n == last) {
            return (bound(*floor), Some(why.to_string()));
        }
        if let Some((_, floor)) = ROUND_OFF.iter().find(|(n, _)| *n == last) {
            return (bound(*floor), Some("round-off by construction".into()));
        }
        if last == "alpha_min" || last == "alpha_max" {
            let rule = Rule::Close {
                tolerance: 1e-10,
                floor: 1.0,
            };
            return (rule, Some("liquid fraction bound: 1e-10 absolute".into()));
        }
        if last.contains("non_orthogonality") || last.contains("skewness") {
            let rule = Rule::Close {
                tolerance: self.tolerance,
                floor: 1.0,
            };
            let why = "mesh angle/skewness: absolute (zero on a Cartesian mesh up to round-off)";
            return (rule, Some(why.into()));
        }
        if last == "residual_norm" {
            let rule = Rule::Close {
                tolerance: 1e-4,
                floor: 0.0,
            };
            let why = "final residual of a solve to rtol 1e-10: round-off amplified by 1/rtol";
            return (rule, Some(why.into()));
        }
        if let Some(row) = name
            .strip_suffix("/value")
            .or_else(|| name.strip_suffix("/error"))
        {
            let tolerance = figures.get(&format!("{row}/tolerance")).copied().flatten();
            if tolerance.is_some_and(|t| t <= ROUND_OFF_CHECK) {
                let why = "a validation row checking round-off (its tolerance <= 1e-9)";
                return (bound(1e-15), Some(why.into()));
            }
        }
        if let Some((norm, value)) = vector_component(name, figures) {
            // An exact zero (no fluid force on a DEM-only particle) stays exact.
            if value != 0.0 && value.abs() < COMPONENT_NOISE * norm {
                let why = format!(
                    "component below {COMPONENT_NOISE:e} of its vector's magnitude {norm:e}: round-off (symmetry)"
                );
                return (bound(1e-10 * norm), Some(why));
            }
        }
        let rule = Rule::Close {
            tolerance: self.tolerance,
            floor: 0.0,
        };
        (rule, None)
    }

    /// Writes the reference file (`UPDATE_REFERENCE=1`) or compares `figures` with it,
    /// failing with every difference listed.
    fn check(&self, figures: &Figures) {
        if std::env::var("UPDATE_REFERENCE").is_ok_and(|v| v == "1") {
            self.write(figures);
            return;
        }
        let path = self.path();
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
            panic!(
                "{}: no reference {} ({e}); write it with UPDATE_REFERENCE=1",
                self.name,
                path.display()
            )
        });
        let reference: Value = serde_json::from_str(&text)
            .unwrap_or_else(|e| panic!("{}: {}: {e}", self.name, path.display()));
        let pinned = reference["figures"]
            .as_object()
            .unwrap_or_else(|| panic!("{}: no `figures` in {}", self.name, path.display()));
        let mut differences = Vec::new();
        for (name, entry) in pinned {
            let old = entry["value"].as_f64();
            let rule = stored_rule(entry)
                .unwrap_or_else(|| panic!("{}: {name}: no rule in {entry}", self.name));
            match (figures.get(name), old) {
                (None, _) => differences.push(format!("{name}: missing from the run")),
                (Some(None), None) => {}
                (Some(new), old) => {
                    let ok = matches!((old, new), (Some(a), Some(b)) if rule.holds(a, *b));
                    if !ok {
                        differences.push(format!(
                            "{name}: reference {}, new {}, {}",
                            show(old),
                            show(*new),
                            difference(old, *new, &rule)
                        ));
                    }
                }
            }
        }
        // New figures are listed but are no difference: a change may report more, it
        // must not change what it reported.
        for (name, value) in figures {
            if !pinned.contains_key(name) {
                eprintln!(
                    "{}: {name}: new figure {}, not in the reference",
                    self.name,
                    show(*value)
                );
            }
        }
        assert!(
            differences.is_empty(),
            "{}: {} of {} figures differ from {} ({}):\n  {}",
            self.name,
            differences.len(),
            pinned.len(),
            path.display(),
            self.command,
            differences.join("\n  ")
        );
    }

    fn write(&self, figures: &Figures) {
        let mut pinned = Map::new();
        for (name, value) in figures {
            let (rule, why) = self.rule(name, figures);
            let mut entry = Map::new();
            entry.insert("value".into(), value.map_or(Value::Null, |v| json!(v)));
            match rule {
                Rule::Close { tolerance, floor } => {
                    entry.insert("tolerance".into(), json!(tolerance));
                    if floor > 0.0 {
                        entry.insert("floor".into(), json!(floor));
                    }
                }
                Rule::AtMost { factor, floor } => {
                    entry.insert("at_most".into(), json!(factor));
                    entry.insert("floor".into(), json!(floor));
                }
            }
            if let Some(why) = why {
                entry.insert("why".into(), json!(why));
            }
            pinned.insert(name.clone(), Value::Object(entry));
        }
        let file = json!({
            "run": self.name,
            "command": self.command,
            "tolerance": self.tolerance,
            "why": self.why,
            "rules": "tolerance: |new - ref| <= tolerance * max(|ref|, floor) (floor 0 if absent); at_most: |new| <= at_most * max(|ref|, floor); value null: must stay null. Written by tests/regression.rs under UPDATE_REFERENCE=1.",
            "figures": pinned,
        });
        let path = self.path();
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        let text = serde_json::to_string_pretty(&file).unwrap() + "\n";
        std::fs::write(&path, text).unwrap();
        eprintln!(
            "{}: {} figures written to {}",
            self.name,
            figures.len(),
            path.display()
        );
    }
}

/// The rule stored beside a reference value.
fn stored_rule(entry: &Value) -> Option<Rule> {
    let floor = entry["floor"].as_f64().unwrap_or(0.0);
    if let Some(factor) = entry["at_most"].as_f64() {
        return Some(Rule::AtMost { factor, floor });
    }
    let tolerance = entry["tolerance"].as_f64()?;
    Some(Rule::Close { tolerance, floor })
}

fn show(v: Option<f64>) -> String {
    v.map_or("null".into(), |x| format!("{x:?}"))
}

/// How far `new` is from `old`, against the rule.
fn difference(old: Option<f64>, new: Option<f64>, rule: &Rule) -> String {
    match (old, new, rule) {
        (Some(a), Some(_), Rule::AtMost { factor, floor }) => {
            let bound = factor * a.abs().max(*floor);
            format!("|new| above the bound {bound:e}, {}", rule.describe())
        }
        (Some(a), Some(b), _) => {
            let rel = if a == 0.0 {
                f64::INFINITY
            } else {
                ((b - a) / a).abs()
            };
            format!("relative difference {rel:.3e}, {}", rule.describe())
        }
        _ => format!("null against a number, {}", rule.describe()),
    }
}

/// The magnitude of the vector whose component `name` is (`..x`, `..y`, `..z` beside
/// each other: `particle0_vx`, `mean_uz`, `particle3_wy`), and the component's value.
fn vector_component(name: &str, figures: &Figures) -> Option<(f64, f64)> {
    let stem = name.strip_suffix(['x', 'y', 'z'])?;
    let mut sq = 0.0;
    for axis in ["x", "y", "z"] {
        sq += figures.get(&format!("{stem}{axis}"))?.as_ref()?.powi(2);
    }
    Some((sq.sqrt(), (*figures.get(name)?)?))
}

/// Adds every number and boolean under `value` to `out`, named by its path from
/// `prefix`; arrays of objects with a `label` are indexed by it, other arrays by position.
fn walk(prefix: &str, value: &Value, out: &mut Figures) {
    match value {
        Value::Number(n) => {
            out.insert(prefix.to_string(), n.as_f64());
        }
        Value::Bool(b) => {
            out.insert(prefix.to_string(), Some(if *b { 1.0 } else { 0.0 }));
        }
        Value::Null => {
            out.insert(prefix.to_string(), None);
        }
        Value::Object(map) => {
            for (k, v) in map {
                if !is_timing(k) {
                    walk(&format!("{prefix}/{k}"), v, out);
                }
            }
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                let key = match v["label"].as_str() {
                    Some(l) if items.iter().filter(|w| w["label"] == v["label"]).count() == 1 => {
                        l.to_string()
                    }
                    _ => i.to_string(),
                };
                walk(&format!("{prefix}[{key}]"), v, out);
            }
        }
        Value::String(_) => {}
    }
}

/// The figures of every JSON file under `dir` (a study's `study.json` only: its levels
/// carry their runs' metrics), named from their path below `dir` without `.json`.
fn figures_in(dir: &Path, out: &mut Figures) {
    let study = dir.join("study.json");
    let files = if study.exists() {
        vec![study]
    } else {
        json_files(dir)
    };
    assert!(!files.is_empty(), "no JSON written in {}", dir.display());
    for f in files {
        let rel = f.strip_prefix(dir).unwrap().with_extension("");
        walk(&rel.to_string_lossy(), &json(&f), out);
    }
}

fn json_files(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files.extend(json_files(&p));
        } else if p.extension().is_some_and(|x| x == "json") {
            files.push(p);
        }
    }
    files.sort();
    files
}

/// The last frame of a `particles.csv`: each particle's columns (position, velocity,
/// angular velocity, fluid force) as `particles.csv/particle<id>_<column>`, and its time.
fn last_frame(csv: &Path, out: &mut Figures) {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let t_last = rows.last().expect("an empty particles.csv")[0];
    out.insert("particles.csv/time".into(), Some(t_last));
    for r in rows.iter().filter(|r| r[0] == t_last) {
        for (col, v) in header.iter().zip(r).skip(2) {
            out.insert(format!("particles.csv/particle{}_{col}", r[1]), Some(*v));
        }
    }
}

/// Runs `meniscus ARGS` on one rank; the output must hold the JSON even when the run
/// failed (a validation outside its tolerance exits 1 and still writes its table), so
/// the figures are compared either way and the exit status is a figure.
fn run(args: &[&str], out: &mut Figures) -> Output {
    let o = meniscus(args);
    out.insert("exit_status".into(), o.status.code().map(f64::from));
    o
}

/// `meniscus run CASE --no-fields --out DIR [--param P]`, its figures.
fn run_case_figures(case: &str, param: Option<&str>, dir: &Path) -> Figures {
    let mut args = vec!["run", case, "--no-fields", "--out", s(dir)];
    if let Some(p) = param {
        args.extend(["--param", p]);
    }
    let mut figures = Figures::new();
    let o = run(&args, &mut figures);
    assert!(dir.join("summary.json").exists(), "{case}: {}", stderr(&o));
    figures_in(dir, &mut figures);
    figures
}

/// `meniscus validate NAME --quick --cases <root>/cases --out DIR`, its figures.
fn validate_figures(name: &str, dir: &Path) -> Figures {
    let cases = root().join("cases");
    let args = [
        "validate",
        name,
        "--quick",
        "--cases",
        s(&cases),
        "--out",
        s(dir),
    ];
    let mut figures = Figures::new();
    let o = run(&args, &mut figures);
    assert!(dir.is_dir(), "validate {name}: {}", stderr(&o));
    figures_in(dir, &mut figures);
    figures
}

/// `meniscus study CASE [--levels N] --out DIR`, its figures.
fn study_figures(case: &str, levels: &str, dir: &Path) -> Figures {
    let mut figures = Figures::new();
    let o = run(
        &["study", case, "--levels", levels, "--out", s(dir)],
        &mut figures,
    );
    assert!(dir.join("study.json").exists(), "{case}: {}", stderr(&o));
    figures_in(dir, &mut figures);
    figures
}

fn command(args: &[&str]) -> String {
    format!("meniscus {}", args.join(" "))
}

/// The Martin & Moyce column at 8 cells per width, as `martin_moyce_column_front` runs it
/// (to T = 3.5, 197 adaptive steps): kinetic energy, the front against the table and its
/// fitted time shift, alpha bounds, volume change.
#[test]
fn dambreak_martin_moyce() {
    let d = tmpdir("regression-martin-moyce");
    let case = "cases/dambreak/martin_moyce.toml";
    let f = run_case_figures(case, Some("N=8"), &d);
    Guard::new(
        "dambreak_martin_moyce",
        command(&["run", case, "--param N=8"]),
        true,
    )
    .check(&f);
}

/// interFoam's damBreak tutorial on its own mesh (2268 cells), to its 0.5 s (295 steps,
/// the obstacle hit and the splash; 2 s here, so not shortened).
#[test]
fn dambreak_interfoam_mesh() {
    let d = tmpdir("regression-dambreak-of");
    let case = "cases/dambreak/dambreak_of.toml";
    let f = run_case_figures(case, None, &d);
    Guard::new("dambreak_interfoam_mesh", command(&["run", case]), true).check(&f);
}

/// Water at rest under air for 100 steps: everything that moves is round-off.
#[test]
fn still_tank() {
    let d = tmpdir("regression-still-tank");
    let case = "cases/dambreak/still_tank.toml";
    let f = run_case_figures(case, None, &d);
    let mut g = Guard::new("still_tank", command(&["run", case]), false);
    g.round_off = &[
        (
            "kinetic_energy",
            1e-24,
            "a liquid at rest: round-off (1e-26 J)",
        ),
        ("max_velocity", 1e-9, "a liquid at rest: round-off"),
        ("max_courant", 1e-9, "a liquid at rest: round-off"),
    ];
    g.check(&f);
}

/// The static drop at 12.8 cells per diameter to t = 0.5, as
/// `static_drop_pressure_jump_and_spurious_currents` runs it: pressure jump, curvature,
/// spurious currents.
#[test]
fn static_drop() {
    let d = tmpdir("regression-static-drop");
    let case = edited("cases/droplet/static2d.toml", &d, "drop.toml", |t| {
        t.replace("end_time = 1.0", "end_time = 0.5")
    });
    let f = run_case_figures(s(&case), Some("N=16"), &d.join("o"));
    let what = "run cases/droplet/static2d.toml (end_time 0.5) --param N=16";
    Guard::new("static_drop", format!("meniscus {what}"), false).check(&f);
}

/// The oscillating drop at its coarse level, 6.4 cells per diameter (N = 32), over the
/// case's three periods (1308 steps): frequency, energy ratio, minima.
#[test]
fn oscillating_drop() {
    let d = tmpdir("regression-oscillating-drop");
    let case = "cases/droplet/oscillating2d.toml";
    let f = run_case_figures(case, Some("N=32"), &d);
    Guard::new(
        "oscillating_drop",
        command(&["run", case, "--param N=32"]),
        true,
    )
    .check(&f);
}

/// Hysing et al.'s rising bubble, case 1, at h = 1/20 over the benchmark's whole t = 3
/// (the test stops at 1.3; here the circularity minimum and the final centroid are
/// reached, for 1.5 s).
#[test]
fn rising_bubble() {
    let d = tmpdir("regression-bubble");
    let case = "cases/bubble/hysing1.toml";
    let f = run_case_figures(case, Some("N=20"), &d);
    Guard::new(
        "rising_bubble",
        command(&["run", case, "--param N=20"]),
        true,
    )
    .check(&f);
}

/// Rider & Kothe's single vortex at N = 32 in the prescribed velocity: shape error,
/// bounds, volume.
#[test]
fn single_vortex() {
    let d = tmpdir("regression-vortex");
    let case = "cases/vof/single_vortex.toml";
    let f = run_case_figures(case, Some("N=32"), &d);
    Guard::new(
        "single_vortex",
        command(&["run", case, "--param N=32"]),
        false,
    )
    .check(&f);
}

/// The lid-driven cavity at Re 100, N = 32 to t = 40 (1288 PISO steps to the steady
/// state, which damps round-off): the Ghia errors and the kinetic energy.
#[test]
fn cavity_re100() {
    let d = tmpdir("regression-cavity");
    let case = "cases/cavity/re100.toml";
    let f = run_case_figures(case, None, &d);
    Guard::new("cavity_re100", command(&["run", case]), false).check(&f);
}

/// Poisson MMS on hexahedra, N = 8 / 16 / 32 with the Jacobi and GAMG variants: errors,
/// iterations, observed orders.
#[test]
fn poisson_orders() {
    let d = tmpdir("regression-poisson");
    let case = "cases/poisson-mms/case.toml";
    let f = study_figures(case, "3", &d);
    Guard::new(
        "poisson_orders",
        command(&["study", case, "--levels 3"]),
        false,
    )
    .check(&f);
}

/// Taylor–Green at N = 16 and 32 (BDF2, converged PIMPLE), as
/// `taylor_green_spatial_order_and_energy` runs it: errors, energy decay, spatial order.
#[test]
fn taylor_green() {
    let d = tmpdir("regression-taylor-green");
    let case = "cases/taylor-green/case.toml";
    let f = study_figures(case, "2", &d);
    Guard::new(
        "taylor_green",
        command(&["study", case, "--levels 2"]),
        false,
    )
    .check(&f);
}

/// Stokes flow through a cubic array at 6 cells per diameter, the resolved coupling and
/// the paper's: superficial velocity, force, and the runs' summaries.
#[test]
fn zick_homsy_quick() {
    let d = tmpdir("regression-zick-homsy");
    let f = validate_figures("zick-homsy", &d);
    Guard::new(
        "zick_homsy_quick",
        command(&["validate zick-homsy --quick"]),
        false,
    )
    .check(&f);
}

/// The drag validation's quick variant: Table 3 case 1 at 5 cells per diameter to
/// 0.05 s (483 steps, Stokes regime), as `drag_quick_validation_passes` runs it.
#[test]
fn drag_quick() {
    let d = tmpdir("regression-drag");
    let f = validate_figures("drag", &d);
    Guard::new("drag_quick", command(&["validate drag --quick"]), false).check(&f);
}

/// ten Cate's E4 (Re 31.9) at 4 cells per diameter through its acceleration (0.4 s).
#[test]
fn ten_cate_quick() {
    let d = tmpdir("regression-ten-cate");
    let f = validate_figures("ten-cate", &d);
    Guard::new(
        "ten_cate_quick",
        command(&["validate ten-cate --quick"]),
        true,
    )
    .check(&f);
}

/// The DKT pair (1500 kg/m³) at 6 cells per diameter to 0.1 s: both spheres' curves,
/// the drafting, the smallest gap.
#[test]
fn dkt_quick() {
    let d = tmpdir("regression-dkt");
    let f = validate_figures("dkt", &d);
    Guard::new("dkt_quick", command(&["validate dkt --quick"]), true).check(&f);
}

/// The eight quick DEM validations (restitution, Hertz contact duration, oblique impact,
/// energy, van der Waals, packings), as `dem_validations_quick` runs them.
#[test]
fn dem_validations_quick() {
    let d = tmpdir("regression-dem-validations");
    let mut f = Figures::new();
    let o = run(&["validate", "dem", "--quick", "--out", s(&d)], &mut f);
    assert!(d.is_dir(), "validate dem: {}", stderr(&o));
    figures_in(&d, &mut f);
    let what = command(&["validate dem --quick"]);
    Guard::new("dem_validations_quick", what, false).check(&f);
}

/// DEM only: 30 spheres (the mesh-walls case's 500 cut down) falling onto the gmsh
/// floor patch of the periodic box and bouncing for 0.4 s (18000 steps): energies,
/// contacts, and every particle's position, velocity and spin at the end.
#[test]
fn dem_mesh_walls_few() {
    let d = tmpdir("regression-dem-few");
    let case = edited("cases/dem-mesh-walls/case.toml", &d, "case.toml", |t| {
        assert!(t.contains("count = 500") && t.contains("interval = 0.02"));
        t.replace("count = 500", "count = 30")
            .replace("interval = 0.02", "interval = 0.4\nxdmf = false")
    });
    let o = d.join("o");
    let mut f = Figures::new();
    let out = run(&["run", s(&case), "--out", s(&o)], &mut f);
    assert!(o.join("summary.json").exists(), "{}", stderr(&out));
    figures_in(&o, &mut f);
    last_frame(&o.join("particles.csv"), &mut f);
    let what = "run cases/dem-mesh-walls/case.toml (count 30, output interval 0.4, no xdmf)";
    Guard::new("dem_mesh_walls_few", format!("meniscus {what}"), false).check(&f);
}

/// The coarse coupled settling sphere of `coarse_settling_sphere_one_and_two_ranks` on
/// one rank (10 steps): the particle's position, velocity and fluid force, the mean
/// flow, continuity.
#[test]
fn coupled_settling_sphere() {
    let d = tmpdir("regression-settling");
    let case = settling_case(&d, "", true);
    let o = d.join("o");
    let mut f = Figures::new();
    let out = run(&["run", &case, "--no-fields", "--out", s(&o)], &mut f);
    assert!(o.join("summary.json").exists(), "{}", stderr(&out));
    figures_in(&o, &mut f);
    let what = "run <tests/common settling_case, coupled>";
    Guard::new("coupled_settling_sphere", format!("meniscus {what}"), false).check(&f);
}
