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
use std::path::{Path, PathBuf};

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
            let done = crate::io::Summary::finished(dir, c).map_err(|source| SimError::Io {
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
            progress: false,
        };
        let s = run_or_reuse(c, &opts)?;
        let mut variants = BTreeMap::new();
        for (vname, vopts) in &spec.variants {
            let opts = RunOptions {
                out: Some(out.join(format!("level{k}-{vname}"))),
                write_fields: Some(false),
                variant: Some((vname.clone(), vopts.clone())),
                progress: false,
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

fn font_file() -> Option<PathBuf> {
    [
        "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    ]
    .iter()
    .map(PathBuf::from)
    .find(|p| p.is_file())
}

/// Registers the TrueType font plotters draws text with (once per process).
pub fn register_font() -> Result<(), String> {
    static DONE: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    DONE.get_or_init(|| {
        let font = font_file().ok_or("no TrueType font found (install fonts-dejavu-core)")?;
        let bytes = std::fs::read(&font).map_err(|e| e.to_string())?;
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, bytes)
            .map_err(|_| "cannot load font".to_string())
    })
    .clone()
}

/// Log–log plot of the error metrics against wall time and against cells.
pub fn plot(study: &Study, path: &Path) -> Result<(), String> {
    use plotters::prelude::*;
    register_font()?;

    let names = error_metrics(study);
    let metrics: Vec<&String> = names.iter().collect();
    if metrics.is_empty() {
        return Err("no error metric to plot".into());
    }
    let root = BitMapBackend::new(path, (1200, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let panels = root.split_evenly((1, 2));
    // Ten distinct colours (Tableau 10), so that a ladder's metrics rarely share one.
    let colors = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    for (panel, (xname, xs)) in panels.iter().zip([
        (
            "wall time [s]",
            study.levels.iter().map(|l| l.wall_s).collect::<Vec<f64>>(),
        ),
        (
            "cells",
            study
                .levels
                .iter()
                .map(|l| l.cells as f64)
                .collect::<Vec<f64>>(),
        ),
    ]) {
        let all_e: Vec<f64> = study
            .levels
            .iter()
            .flat_map(|l| metrics.iter().filter_map(|m| l.metrics.get(*m).copied()))
            .filter(|v| *v > 0.0)
            .collect();
        let (emin, emax) = all_e
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        let (xmin, xmax) = xs
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("error vs {xname}"), ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(
                (xmin * 0.7..xmax * 1.4).log_scale(),
                (emin * 0.5..emax * 2.0).log_scale(),
            )
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(xname)
            .y_desc("error")
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&|v| format!("{v:.1e}"))
            .y_label_formatter(&|v| format!("{v:.1e}"))
            .light_line_style(WHITE)
            .draw()
            .map_err(|e| e.to_string())?;
        if xname == "cells" {
            // Second-order guide, error ~ h^2 ~ cells^(-2/3) (or ^-1 in a slab: the
            // levels' h against their cells), through the finest level.
            let h_per_cells = match (study.levels.first(), study.levels.last()) {
                (Some(a), Some(b)) if b.cells > a.cells => {
                    match (a.metrics.get("h"), b.metrics.get("h")) {
                        (Some(ha), Some(hb)) => {
                            (hb / ha).ln() / (b.cells as f64 / a.cells as f64).ln()
                        }
                        _ => -1.0 / 3.0,
                    }
                }
                _ => -1.0 / 3.0,
            };
            if let (Some(last), Some(m)) = (study.levels.last(), metrics.first()) {
                if let Some(e) = last.metrics.get(*m) {
                    let x1 = last.cells as f64;
                    let guide: Vec<(f64, f64)> = [xmin, x1]
                        .iter()
                        .map(|&x| (x, e * (x / x1).powf(2.0 * h_per_cells)))
                        .collect();
                    chart
                        .draw_series(LineSeries::new(guide, BLACK.mix(0.5)))
                        .map_err(|e| e.to_string())?
                        .label("2nd order")
                        .legend(|(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.5))
                        });
                }
            }
        }
        for (m, color) in metrics.iter().zip(colors.iter().cycle()) {
            let pts: Vec<(f64, f64)> = xs
                .iter()
                .zip(&study.levels)
                .filter_map(|(x, l)| l.metrics.get(*m).map(|e| (*x, *e)))
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                .map_err(|e| e.to_string())?
                .label(m.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 4, color.filled())))
                .map_err(|e| e.to_string())?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}
