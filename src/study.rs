//! Accuracy versus cost: run a case on a ladder of meshes and report, per level, its
//! cells, wall and CPU time and metrics, with the observed order of every error metric
//! over the finest pair of levels,
//! $p = \ln(e_{c}/e_{f}) / \ln(h_{c}/h_{f})$, $h = (V/N_{cells})^{1/3}$.
//!
//! Solver variants (`[study] variants = { jacobi = "-pc_type jacobi" }`) are run on every
//! level beside the default solver, so their iteration counts and solve times stand in
//! the same table. Writes `study.json`, `study.png` (error against wall time and against
//! cells) and prints the table.

use std::collections::BTreeMap;
use std::path::Path;

use mpi::topology::{Communicator, SimpleCommunicator};
use serde::{Deserialize, Serialize};

use crate::case::Case;
use crate::simulation::{self, RunOptions, SimError};

/// One rung of the ladder.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Level {
    /// What distinguishes it (e.g. `N=16` or the mesh file).
    pub label: String,
    /// Cells.
    pub cells: usize,
    /// Wall time of the run [s].
    pub wall_s: f64,
    /// CPU time over all ranks [s].
    pub cpu_s: f64,
    /// The run's metrics.
    pub metrics: BTreeMap<String, f64>,
    /// Solver variants on the same mesh: name → metrics.
    pub variants: BTreeMap<String, BTreeMap<String, f64>>,
}

/// The whole study.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Study {
    /// Case file.
    pub case: String,
    /// MPI ranks.
    pub ranks: usize,
    /// Levels, coarse to fine.
    pub levels: Vec<Level>,
    /// Observed order of each `*_error` metric over the finest pair.
    pub observed_order: BTreeMap<String, f64>,
}

/// Observed orders of all `*_error` metrics between the last two levels.
/// `step` names the metric the errors are measured against: `h` (mesh ladders) or
/// `dt` (time-step ladders).
pub fn observed_orders(levels: &[Level], step: &str) -> BTreeMap<String, f64> {
    let mut out = BTreeMap::new();
    if levels.len() < 2 {
        return out;
    }
    let (c, f) = (&levels[levels.len() - 2], &levels[levels.len() - 1]);
    let (Some(hc), Some(hf)) = (c.metrics.get(step), f.metrics.get(step)) else {
        return out;
    };
    for (k, ec) in &c.metrics {
        if !k.ends_with("_error") || k.starts_with("max_continuity") {
            continue;
        }
        if let Some(ef) = f.metrics.get(k) {
            if *ec > 0.0 && *ef > 0.0 && hc != hf {
                out.insert(k.clone(), (ec / ef).ln() / (hc / hf).ln());
            }
        }
    }
    out
}

/// Runs the ladder (the first `max_levels` rungs if given). Collective.
pub fn run(
    case: &Case,
    comm: &SimpleCommunicator,
    max_levels: Option<usize>,
    out: &Path,
    reuse: bool,
) -> Result<Study, SimError> {
    let rank = comm.rank();
    let spec = case.file.study.as_ref().ok_or_else(|| {
        SimError::Input(format!(
            "{}: no [study] section: give `parameter` and `values`, or `files`",
            case.path.display()
        ))
    })?;
    let dir = case.path.parent().unwrap_or(Path::new("."));
    let mut rungs: Vec<(String, Case)> = Vec::new();
    if !spec.files.is_empty() {
        for f in &spec.files {
            let file = dir.join(f);
            if !file.is_file() {
                return Err(SimError::Input(format!(
                    "{}: study.files: {} does not exist",
                    case.path.display(),
                    file.display()
                )));
            }
            rungs.push((
                f.clone(),
                case.with_mesh(Some(file), case.mesh_parameters.clone()),
            ));
        }
    } else {
        let name = spec.parameter.clone().unwrap_or_default();
        for v in &spec.values {
            if name == "time.dt" || name == "time.max_dt" {
                let mut c = case.clone();
                match c.flow.as_mut() {
                    // time.max_dt: the cap of an adaptive step, and the first step too
                    // (so that the level's `dt` metric is the cap).
                    Some(f) if name == "time.max_dt" => {
                        f.max_dt = *v;
                        f.dt = *v;
                    }
                    Some(f) => f.dt = *v,
                    None => {
                        return Err(SimError::Input(format!(
                            "{}: study.parameter = \"time.dt\" needs a transient case",
                            case.path.display()
                        )))
                    }
                }
                let label = if name == "time.dt" { "dt" } else { "max_dt" };
                rungs.push((format!("{label}={v}"), c));
            } else {
                let mut params = case.mesh_parameters.clone();
                params.insert(name.clone(), *v);
                rungs.push((format!("{name}={v}"), case.with_mesh(None, params)));
            }
        }
    }
    if let Some(n) = max_levels {
        if n > rungs.len() {
            return Err(SimError::Input(format!(
                "--levels {n}: the case's ladder has only {} levels",
                rungs.len()
            )));
        }
        rungs.truncate(n);
    }
    if rank == 0 {
        std::fs::create_dir_all(out).map_err(|source| SimError::Io {
            path: out.display().to_string(),
            source,
        })?;
    }
    let mut levels = Vec::new();
    // With `reuse`, a level (or variant) already finished in its folder, newer than the
    // case file, is read back instead of run again: a ladder can be extended by a level.
    let run_or_reuse = |c: &Case, opts: &RunOptions| -> Result<crate::io::Summary, SimError> {
        let dir = opts.out.as_deref().unwrap_or(Path::new("."));
        if reuse {
            let done = finished(dir, c).map_err(|source| SimError::Io {
                path: dir.display().to_string(),
                source,
            })?;
            if let Some(s) = done {
                crate::log0!(rank, "study: reusing the finished run in {}", dir.display());
                return Ok(s);
            }
        }
        simulation::run(c, comm, opts)
    };
    for (k, (label, c)) in rungs.iter().enumerate() {
        crate::log0!(rank, "study: level {}/{} ({label})", k + 1, rungs.len());
        let opts = RunOptions {
            out: Some(out.join(format!("level{k}"))),
            write_fields: None,
            variant: None,
            progress: simulation::Progress::Quiet,
        };
        let s = run_or_reuse(c, &opts)?;
        let mut variants = BTreeMap::new();
        for (vname, vopts) in &spec.variants {
            let opts = RunOptions {
                out: Some(out.join(format!("level{k}-{vname}"))),
                write_fields: Some(false),
                variant: Some((vname.clone(), vopts.clone())),
                progress: simulation::Progress::Quiet,
            };
            let v = run_or_reuse(c, &opts)?;
            variants.insert(vname.clone(), v.metrics);
        }
        levels.push(Level {
            label: label.clone(),
            cells: s.cells,
            wall_s: s.wall_s,
            cpu_s: s.cpu_s,
            metrics: s.metrics,
            variants,
        });
    }
    let study = Study {
        case: case.path.display().to_string(),
        ranks: comm.size() as usize,
        observed_order: observed_orders(
            &levels,
            if matches!(spec.parameter.as_deref(), Some("time.dt" | "time.max_dt")) {
                "dt"
            } else {
                "h"
            },
        ),
        levels,
    };
    if rank == 0 {
        let path = out.join("study.json");
        let text = serde_json::to_string_pretty(&study).map_err(std::io::Error::other);
        text.and_then(|t| std::fs::write(&path, t + "\n"))
            .map_err(|source| SimError::Io {
                path: path.display().to_string(),
                source,
            })?;
        if let Err(e) = plot(&study, &out.join("study.png")) {
            eprintln!("study: no plot written: {e}");
        }
        println!("{}", table(&study));
    }
    Ok(study)
}

/// The `*_error` metrics any level reports (a level may lack one, e.g. an oscillation
/// too under-resolved to show a period).
fn error_metrics(study: &Study) -> Vec<String> {
    let mut names: Vec<String> = study
        .levels
        .iter()
        .flat_map(|l| l.metrics.keys())
        .filter(|k| k.ends_with("_error") && !k.starts_with("max_continuity"))
        .cloned()
        .collect();
    names.sort();
    names.dedup();
    names
}

/// The study as a text table: every `*_error` metric, then the cost (iterations and
/// solve time for a steady solve, steps for a transient one), then the variants.
pub fn table(study: &Study) -> String {
    let first = study.levels.first();
    let variants: Vec<String> = first
        .map(|l| l.variants.keys().cloned().collect())
        .unwrap_or_default();
    let errors = error_metrics(study);
    let transient = first.is_some_and(|l| l.metrics.contains_key("steps"));
    let cost: Vec<(&str, &str)> = if transient {
        vec![
            ("steps", "steps"),
            ("p_iterations_per_solve", "p_its"),
            ("loop_s", "loop_s"),
        ]
    } else {
        vec![("ksp_iterations", "its"), ("first_solve_s", "solve_s")]
    };
    let get = |m: &BTreeMap<String, f64>, k: &str| m.get(k).copied().unwrap_or(f64::NAN);
    let mut s = format!("{:<10} {:>9}", "level", "cells");
    for e in &errors {
        s.push_str(&format!(" {:>width$}", e, width = e.len().max(11)));
    }
    for (_, h) in &cost {
        s.push_str(&format!(" {h:>8}"));
    }
    s.push_str(&format!(" {:>8} {:>8}", "wall_s", "cpu_s"));
    for v in &variants {
        s.push_str(&format!(
            " {:>10} {:>9}",
            format!("{v}_its"),
            format!("{v}_s")
        ));
    }
    s.push('\n');
    for l in &study.levels {
        s.push_str(&format!("{:<10} {:>9}", l.label, l.cells));
        for e in &errors {
            s.push_str(&format!(
                " {:>width$.4e}",
                get(&l.metrics, e),
                width = e.len().max(11)
            ));
        }
        for (k, _) in &cost {
            let v = get(&l.metrics, k);
            if k.ends_with("_s") {
                s.push_str(&format!(" {v:>8.4}"));
            } else {
                s.push_str(&format!(" {v:>8.1}"));
            }
        }
        s.push_str(&format!(" {:>8.3} {:>8.3}", l.wall_s, l.cpu_s));
        for v in &variants {
            let m = l.variants.get(v).cloned().unwrap_or_default();
            s.push_str(&format!(
                " {:>10} {:>9.4}",
                get(&m, "ksp_iterations"),
                get(&m, "first_solve_s")
            ));
        }
        s.push('\n');
    }
    for (k, p) in &study.observed_order {
        if !k.starts_with("max_continuity") {
            s.push_str(&format!("observed order {k}: {p:.3}\n"));
        }
    }
    s
}

/// Log–log plot of the error metrics against wall time and against cells
/// ([`crate::io::plot::ladder`]).
pub fn plot(study: &Study, path: &Path) -> Result<(), String> {
    let names = error_metrics(study);
    let levels: Vec<crate::io::plot::LadderLevel> = study
        .levels
        .iter()
        .map(|l| crate::io::plot::LadderLevel {
            wall_s: l.wall_s,
            cells: l.cells as f64,
            metrics: &l.metrics,
        })
        .collect();
    crate::io::plot::ladder(&levels, &names, path)
}
/// The run already finished in `dir` for `case`: its `summary.json` when that is newer
/// than the case file, read the mesh the case reads now (for a `.geo`, the one its
/// parameters give: a `--param` override or a study level is another mesh) and ran to
/// the case's end time (when the summary states one). A run is
/// only written complete, so a summary means a finished run; an edited case or other
/// mesh parameters make it stale. `None` when there is none or it is stale. The
/// errors against `[coupling.reference]` are recomputed with the case's reference.
pub fn finished(
    dir: &Path,
    case: &crate::case::Case,
) -> std::io::Result<Option<crate::io::Summary>> {
    let path = dir.join("summary.json");
    let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified());
    let Ok(written) = modified(&path) else {
        return Ok(None);
    };
    if written <= modified(&case.path)? {
        return Ok(None);
    }
    let mut summary = crate::io::Summary::read(&path)
        .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", path.display())))?;
    let name = |p: &Path| p.file_name().map(|n| n.to_os_string());
    let expected = crate::setup::mesh_file_name(case);
    if expected.is_none() || name(Path::new(&summary.mesh)) != expected {
        return Ok(None);
    }
    // A run to another end time (a validation that edits it) is another run.
    if let (Some(flow), Some(&t)) = (&case.flow, summary.metrics.get("end_time")) {
        if (t - flow.end_time).abs() > 1e-9 * flow.end_time.abs() {
            return Ok(None);
        }
    }
    crate::observe::settling::reference_metrics(case, dir, &mut summary.metrics);
    Ok(Some(summary))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::Summary;

    /// Goal: a finished run is read back only for the mesh it ran on and to the end time
    /// it ran to: the same case with other gmsh parameters (`validate --param h=...`,
    /// another study level) or another end time is stale.
    #[test]
    fn a_finished_run_is_reused_only_for_its_own_mesh() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let case = crate::case::Case::load(&root.join("cases/drag/case4.toml")).unwrap();
        let dir = std::env::temp_dir().join(format!("meniscus-finished-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        assert!(finished(&dir, &case).unwrap().is_none());
        let name = crate::setup::mesh_file_name(&case).unwrap();
        let summary = Summary {
            mesh: Path::new("/somewhere/else")
                .join(&name)
                .display()
                .to_string(),
            cells: 7,
            ..Summary::default()
        };
        summary.write(&dir).unwrap();
        assert_eq!(finished(&dir, &case).unwrap().unwrap().cells, 7);
        let end = case.flow.as_ref().unwrap().end_time;
        let mut ran = summary.clone();
        ran.metrics.insert("end_time".into(), end);
        ran.write(&dir).unwrap();
        assert_eq!(finished(&dir, &case).unwrap().unwrap().cells, 7);
        ran.metrics.insert("end_time".into(), 0.5 * end);
        ran.write(&dir).unwrap();
        assert!(
            finished(&dir, &case).unwrap().is_none(),
            "a run to another end time is stale"
        );
        summary.write(&dir).unwrap();
        let mut p = case.mesh_parameters.clone();
        p.insert("h".into(), 0.0004);
        let coarse = case.with_mesh(None, p);
        assert!(finished(&dir, &coarse).unwrap().is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Goal: the error against `[coupling.reference]` of a run read back is the one
    /// against the reference the case states now, not the one stored when it ran; a
    /// summary without `particle0_settling_velocity` (older runs) takes particle 0's
    /// velocity along gravity.
    #[test]
    fn a_reused_run_is_compared_with_the_current_reference() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let case = crate::case::Case::load(&root.join("cases/drag/case5.toml")).unwrap();
        let u_ref = case
            .file
            .coupling
            .as_ref()
            .and_then(|c| c.reference.as_ref())
            .and_then(|r| r.terminal_settling_velocity)
            .unwrap();
        let dir = std::env::temp_dir().join(format!("meniscus-reference-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut summary = Summary {
            mesh: crate::setup::mesh_file_name(&case)
                .unwrap()
                .to_string_lossy()
                .into_owned(),
            ..Summary::default()
        };
        let m = &mut summary.metrics;
        m.insert("terminal_settling_velocity_error".into(), 0.5);
        for (k, v) in [("x", 1e-9), ("y", -1e-9), ("z", -1.1 * u_ref)] {
            m.insert(format!("particle0_v{k}"), v);
        }
        summary.write(&dir).unwrap();
        let back = finished(&dir, &case).unwrap().unwrap();
        let e = back.metrics["terminal_settling_velocity_error"];
        assert!((e - 0.1).abs() < 1e-9, "{e}");
        summary
            .metrics
            .insert("particle0_settling_velocity".into(), 0.95 * u_ref);
        summary.write(&dir).unwrap();
        let back = finished(&dir, &case).unwrap().unwrap();
        let e = back.metrics["terminal_settling_velocity_error"];
        assert!((e - 0.05).abs() < 1e-9, "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
