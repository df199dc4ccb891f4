//! `meniscus validate NAME`: runs that compare against an analytic or published result
//! with a stated tolerance and report error and cost (`validation.json`, a table, a PNG
//! per check). The harnesses live here, apart from the physics they check:
//!
//! - [`dem`]: the DEM's own checks (restitution, contact duration, oblique impact,
//!   energy, van der Waals, packing fractions) and the shared table and `validation.json`;
//! - [`coupling`]: the resolved coupling (Zick & Homsy, the drag cases of paper Tables
//!   3–4, ten Cate et al. 2002's settling); [`dkt`]: drafting, kissing and tumbling;
//!   [`body_fitted`]: the body-fitted wall factors of the drag cases' duct;
//! - [`evaporation`]: evaporation against the exact film, sphere, planar-layer and d² laws
//!   and Popov's sessile and pinned drops;
//! - [`capillary`]: the meniscus at a plate against the exact plate solution.

pub mod body_fitted;
pub mod capillary;
pub mod coupling;
pub mod dem;
pub mod dkt;
pub mod evaporation;

use std::path::{Path, PathBuf};

use mpi::topology::{Communicator, SimpleCommunicator};

use crate::error::SimError;

/// The validations `meniscus validate` knows.
pub const VALIDATIONS: &str = "restitution, contact-duration, oblique-impact, energy, vdw-pp, vdw-pw, packing-sc, packing-hcp, or dem (all); zick-homsy, drag, ten-cate, dkt (resolved coupling); evaporation; capillary";

pub use coupling::Options;

/// Runs validation `name` into `out` (default `out/validate-<name>`) with the cases of
/// `cases`; fails when a check ends outside its tolerance. Collective (the coupling
/// validations run the flow on every rank; the DEM ones on rank 0).
pub fn run(
    name: &str,
    out: Option<&Path>,
    cases: &Path,
    opts: &Options,
    comm: &SimpleCommunicator,
) -> Result<(), SimError> {
    let rank = comm.rank();
    let dir = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("out").join(format!("validate-{name}")));
    if opts.merge.is_some() && name != "capillary" {
        return Err(SimError::Input(format!(
            "validate {name}: --merge applies to capillary"
        )));
    }
    if coupling::NAMES.contains(&name) {
        let v = coupling::run(name, &dir, cases, opts, comm).map_err(SimError::Input)?;
        if rank == 0 {
            println!("{}", dem::table(&v));
        }
        if !v.pass {
            return Err(SimError::Validation(format!("outside tolerance: {name}")));
        }
        return Ok(());
    }
    if !opts.only.is_empty() && name != "capillary" {
        return Err(SimError::Input(format!(
            "validate {name}: --only applies to drag, ten-cate, dkt and capillary"
        )));
    }
    if name == "evaporation" || name == "capillary" {
        if opts.refined || !opts.params.is_empty() {
            return Err(SimError::Input(format!(
                "validate {name} runs its own ladder: no --refined, no --param"
            )));
        }
        let v = if name == "evaporation" {
            evaporation::run_validation(&dir, cases, opts.quick, comm)
        } else {
            capillary::run_validation(&dir, cases, opts, comm)
        }
        .map_err(SimError::Input)?;
        if rank == 0 {
            println!("{}", dem::table(&v));
        }
        if !v.pass {
            return Err(SimError::Validation(format!("outside tolerance: {name}")));
        }
        return Ok(());
    }
    if opts.refined {
        return Err(SimError::Input(format!(
            "validate {name}: --refined applies to drag, ten-cate and dkt"
        )));
    }
    if !opts.params.is_empty() {
        return Err(SimError::Input(format!(
            "validate {name}: --param applies to the coupling validations (drag, ten-cate, dkt)"
        )));
    }
    let names: Vec<&str> = if name == "dem" {
        dem::NAMES.to_vec()
    } else if dem::NAMES.contains(&name) {
        vec![name]
    } else {
        return Err(SimError::Input(format!(
            "unknown validation `{name}` (known: {VALIDATIONS})"
        )));
    };
    let mut failed = Vec::new();
    if rank == 0 {
        for n in names {
            let v = dem::run(n, &dir.join(n), cases, opts.quick).map_err(SimError::Input)?;
            println!("{}", dem::table(&v));
            if !v.pass {
                failed.push(n.to_string());
            }
        }
    }
    if !failed.is_empty() {
        return Err(SimError::Validation(format!(
            "outside tolerance: {}",
            failed.join(", ")
        )));
    }
    Ok(())
}

/// Runs `case` with mesh parameter `N = n` to `end_time` (if given) into `out/tag`;
/// its metrics, wall time and cell count.
pub(crate) fn run_case(
    case: &crate::case::Case,
    n: u32,
    end_time: Option<f64>,
    out: &Path,
    tag: &str,
    comm: &SimpleCommunicator,
) -> Result<(crate::effect::Metrics, f64, usize), String> {
    run_case_reusing(case, n, end_time, out, tag, comm, false)
}

/// [`run_case`]; with `reuse`, a finished run already in `out/tag` (its summary.json
/// newer than the case file, on the same mesh: [`crate::study::finished`]) is read
/// instead of run again.
pub(crate) fn run_case_reusing(
    case: &crate::case::Case,
    n: u32,
    end_time: Option<f64>,
    out: &Path,
    tag: &str,
    comm: &SimpleCommunicator,
    reuse: bool,
) -> Result<(crate::effect::Metrics, f64, usize), String> {
    let mut params = case.mesh_parameters.clone();
    params.insert("N".into(), n as f64);
    let mut c = case.with_mesh(None, params);
    if let (Some(t), Some(flow)) = (end_time, c.flow.as_mut()) {
        flow.end_time = t;
    }
    if reuse {
        let done = crate::study::finished(&out.join(tag), &c).map_err(|e| format!("{tag}: {e}"))?;
        if let Some(s) = done {
            return Ok((s.metrics, s.wall_s, s.cells));
        }
    }
    let opts = crate::simulation::RunOptions {
        out: Some(out.join(tag)),
        write_fields: Some(false),
        variant: None,
        progress: crate::simulation::Progress::Quiet,
    };
    let s = crate::simulation::run(&c, comm, &opts).map_err(|e| format!("{tag}: {e}"))?;
    let mut metrics = s.metrics;
    // The evaporation stage's share of the steps' time (setup, mesh and output left out).
    let steps: f64 = s
        .timings
        .iter()
        .filter(|(k, _)| !matches!(k.as_str(), "setup" | "mesh" | "output"))
        .map(|(_, v)| v)
        .sum();
    if let Some(e) = s.timings.get("evaporation") {
        metrics.insert("evaporation_stage_share".into(), e / steps.max(1e-300));
    }
    Ok((metrics, s.wall_s, s.cells))
}

pub(crate) fn get(m: &crate::effect::Metrics, k: &str, what: &str) -> Result<f64, String> {
    m.get(k)
        .copied()
        .ok_or_else(|| format!("{what}: no metric {k}"))
}

/// The columns `names` of the data rows of the reference table `file` (its `#` lines
/// skipped, the first other line its header) whose first cell is `kind` (`None`: every
/// row); at least one row.
pub(crate) fn table(
    reference: &Path,
    file: &str,
    kind: Option<&str>,
    names: &[&str],
) -> Result<Vec<Vec<f64>>, String> {
    table_where(reference, file, names, |_, cells| {
        kind.is_none_or(|k| cells.first() == Some(&k))
    })
}

/// The columns `names` of the data rows of the reference table `file` that `keep`
/// accepts (given the header and the row's cells); at least one row.
pub(crate) fn table_where(
    reference: &Path,
    file: &str,
    names: &[&str],
    keep: impl Fn(&[&str], &[&str]) -> bool,
) -> Result<Vec<Vec<f64>>, String> {
    let path = reference.join(file);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| format!("{}: no header", path.display()))?
        .split(',')
        .map(str::trim)
        .collect();
    let columns: Vec<usize> = names
        .iter()
        .map(|n| {
            header
                .iter()
                .position(|h| h == n)
                .ok_or_else(|| format!("{}: no column {n}", path.display()))
        })
        .collect::<Result<_, _>>()?;
    let mut rows = Vec::new();
    for line in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if !keep(&header, &cells) {
            continue;
        }
        let row = columns
            .iter()
            .map(|&i| cells.get(i).and_then(|c| c.parse().ok()))
            .collect::<Option<Vec<f64>>>()
            .ok_or_else(|| format!("{}: bad row `{line}`", path.display()))?;
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(format!("{}: no rows of the kind asked for", path.display()));
    }
    Ok(rows)
}

/// A harness's start: its clock, this rank, the output folder made (rank 0) and the
/// reference tables' folder beside the cases.
pub(crate) fn begin(
    out: &Path,
    cases: &Path,
    comm: &SimpleCommunicator,
) -> Result<(std::time::Instant, i32, PathBuf), String> {
    let t0 = std::time::Instant::now();
    let rank = comm.rank();
    if rank == 0 {
        std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    }
    Ok((t0, rank, cases.join("../../shared/reference")))
}
