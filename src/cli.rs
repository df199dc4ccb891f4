//! Command line: `meniscus run CASE`, `meniscus check CASE`, `meniscus study CASE`.
//! Everything after `--` goes to PETSc's options database unchanged
//! (`meniscus run case.toml -- -ksp_monitor -pc_type gamg`).

use std::path::PathBuf;

use clap::{Parser, Subcommand};

/// meniscus: resolved CFD–DEM for free-surface flow on unstructured meshes.
#[derive(Debug, Parser)]
#[command(name = "meniscus", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a case end to end: mesh, solve, write fields and summary.json.
    Run {
        /// The case file (TOML).
        case: PathBuf,
        /// Output folder (default: out/<case folder>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Do not write XDMF/HDF5 fields.
        #[arg(long)]
        no_fields: bool,
        /// Override a gmsh parameter of a .geo mesh, e.g. `--param N=64`.
        #[arg(long = "param", value_name = "KEY=VALUE", value_parser = parse_param)]
        params: Vec<(String, f64)>,
        /// No per-step output (neither the bar nor the step lines); errors and the final
        /// summary still print.
        #[arg(long, conflicts_with = "verbose")]
        quiet: bool,
        /// The step lines (one every 2 s and the last) even on a terminal, instead of the
        /// live bar.
        #[arg(long)]
        verbose: bool,
        /// PETSc options, after `--`.
        #[arg(last = true)]
        petsc: Vec<String>,
    },
    /// Validate a case and its mesh without solving; print what would be solved.
    Check {
        /// The case file (TOML).
        case: PathBuf,
        /// Override a gmsh parameter of a .geo mesh, e.g. `--param N=64`.
        #[arg(long = "param", value_name = "KEY=VALUE", value_parser = parse_param)]
        params: Vec<(String, f64)>,
        /// PETSc options, after `--`.
        #[arg(last = true)]
        petsc: Vec<String>,
    },
    /// Run the case's resolution ladder and report error against cost.
    Study {
        /// The case file (TOML) with a [study] section.
        case: PathBuf,
        /// Use only the first N levels of the ladder.
        #[arg(long)]
        levels: Option<usize>,
        /// Output folder (default: out/<case folder>-study).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Read back a level already finished in the output folder (its summary.json
        /// newer than the case file) instead of running it again.
        #[arg(long)]
        reuse: bool,
        /// PETSc options, after `--`.
        #[arg(last = true)]
        petsc: Vec<String>,
    },
    /// Compare against an analytic or published result with its tolerance; report
    /// error and cost (validation.json and a PNG per check).
    Validate {
        /// restitution, contact-duration, oblique-impact, energy, vdw-pp, vdw-pw,
        /// packing-sc, packing-hcp, or dem (all of them); zick-homsy, drag, ten-cate, dkt;
        /// evaporation; capillary.
        name: String,
        /// Output folder (default: out/validate-<name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Shorter ladders (as in the test suite).
        #[arg(long)]
        quick: bool,
        /// Coupling and capillary validations: read a finished run already in the output
        /// folder (its summary.json newer than the case file) instead of running it again.
        #[arg(long)]
        reuse: bool,
        /// Coupling validations: override a gmsh parameter of every run's mesh, e.g.
        /// `--param h=0.0004` (drag at 5 cells per diameter).
        #[arg(long = "param", value_name = "KEY=VALUE", value_parser = parse_param)]
        params: Vec<(String, f64)>,
        /// drag, ten-cate, dkt, capillary: run only these of its runs (comma-separated;
        /// drag: case1 .. case7, case4-wide, case5-wide; ten-cate: e1, e1-lubrication,
        /// e2, e3, e4; dkt: rho1500, rho1140; capillary: plate, fibre, free, held, push,
        /// floating, low-bond, pair); the rows of the others are left out.
        #[arg(long, value_delimiter = ',')]
        only: Vec<String>,
        /// drag, ten-cate, dkt: run each case's octree-refined variant
        /// (`<case>_refined.toml`, e.g. cases/drag/case5_refined.toml) instead of the
        /// graded mesh; `--param h=...` then sets its base cell size.
        #[arg(long)]
        refined: bool,
        /// capillary: keep the rows of the parts not run from this validation.json (e.g.
        /// cases/capillary/validation.json), so that `--only` replaces its parts' rows.
        #[arg(long, value_name = "VALIDATION_JSON")]
        merge: Option<PathBuf>,
        /// The cases folder (default: ./cases, else the source tree's).
        #[arg(long)]
        cases: Option<PathBuf>,
        /// PETSc options, after `--`.
        #[arg(last = true)]
        petsc: Vec<String>,
    },
    /// Write the documentation's results tables (docs/) from the committed
    /// validation.json, study.json and benchmark outputs; `--check` fails instead when a
    /// committed table differs from what its JSON gives.
    Report {
        /// Compare only: exit 1 naming the first table that differs.
        #[arg(long)]
        check: bool,
        /// The source tree (default: the current folder).
        #[arg(long)]
        root: Option<PathBuf>,
    },
}

impl Command {
    /// The PETSc options given after `--`.
    pub fn petsc_args(&self) -> &[String] {
        match self {
            Command::Run { petsc, .. }
            | Command::Check { petsc, .. }
            | Command::Study { petsc, .. }
            | Command::Validate { petsc, .. } => petsc,
            Command::Report { .. } => &[],
        }
    }
}

/// Parses `KEY=VALUE` with a numeric value.
fn parse_param(s: &str) -> Result<(String, f64), String> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}`: expected KEY=VALUE"))?;
    let v: f64 = v
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: {v} is not a number"))?;
    Ok((k.trim().to_string(), v))
}
