//! `meniscus validate NAME`: runs that compare against an analytic or published result
//! with a stated tolerance and report error and cost (`validation.json`, a table, a PNG
//! per check). The harnesses live here, apart from the physics they check:
//!
//! - [`dem`]: the DEM's own checks (restitution, contact duration, oblique impact,
//!   energy, van der Waals, packing fractions) and the shared table and `validation.json`;
//! - [`coupling`]: the resolved coupling (Zick & Homsy, the drag cases of paper Tables
//!   3–4, ten Cate et al. 2002's settling); [`dkt`]: drafting, kissing and tumbling;
//!   [`body_fitted`]: the body-fitted wall factors of the drag cases' duct;
//! - [`evaporation`]: the constant-flux mode against the exact film and sphere laws.

pub mod body_fitted;
pub mod coupling;
pub mod dem;
pub mod dkt;
pub mod evaporation;

use std::path::{Path, PathBuf};

use mpi::topology::{Communicator, SimpleCommunicator};

use crate::error::SimError;

/// The validations `meniscus validate` knows.
pub const VALIDATIONS: &str = "restitution, contact-duration, oblique-impact, energy, vdw-pp, vdw-pw, packing-sc, packing-hcp, or dem (all); zick-homsy, drag, ten-cate, dkt (resolved coupling); evaporation";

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
    if !opts.only.is_empty() {
        return Err(SimError::Input(format!(
            "validate {name}: --only applies to drag, ten-cate and dkt"
        )));
    }
    if name == "evaporation" {
        if opts.refined || !opts.params.is_empty() {
            return Err(SimError::Input(
                "validate evaporation runs its own ladder: no --refined, no --param".into(),
            ));
        }
        let v =
            evaporation::run_validation(&dir, cases, opts.quick, comm).map_err(SimError::Input)?;
        if rank == 0 {
            println!("{}", dem::table(&v));
        }
        if !v.pass {
            return Err(SimError::Validation(
                "outside tolerance: evaporation".into(),
            ));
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
