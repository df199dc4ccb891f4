//! The `meniscus` binary: parses the command line, starts MPI and PETSc, dispatches.
//! Exit codes: 0 success, 2 bad input (case, mesh, command line), 1 solver failure.

mod cli;

use clap::Parser;
use mpi::topology::Communicator;

use cli::{Cli, Command};
use meniscus::case::Case;
use meniscus::linalg::Session;
use meniscus::simulation::{self, RunOptions, SimError};
use meniscus::{log0, study};

fn with_params(case: Case, params: &[(String, f64)]) -> Case {
    let mut p = case.mesh_parameters.clone();
    p.extend(params.iter().cloned());
    case.with_mesh(None, p)
}

fn dispatch(cmd: &Command, session: &Session) -> Result<(), SimError> {
    let world = session.world();
    let rank = world.rank();
    match cmd {
        Command::Run {
            case,
            out,
            no_fields,
            params,
            quiet,
            verbose,
            ..
        } => {
            let case = with_params(Case::load(case)?, params);
            let progress = match (quiet, verbose) {
                (true, _) => simulation::Progress::Quiet,
                (_, true) => simulation::Progress::Verbose,
                _ => simulation::Progress::Auto,
            };
            let opts = RunOptions {
                out: out.clone(),
                write_fields: if *no_fields { Some(false) } else { None },
                variant: None,
                progress,
            };
            let s = simulation::run(&case, world, &opts)?;
            let out = out
                .clone()
                .unwrap_or_else(|| simulation::default_out_dir(&case.path));
            log0!(
                rank,
                "meniscus: done in {:.3} s wall, {:.3} s CPU; {}",
                s.wall_s,
                s.cpu_s,
                s.metrics
                    .iter()
                    .filter(|(k, _)| k.ends_with("_error") || k.as_str() == "ksp_iterations")
                    .map(|(k, v)| format!("{k} = {v:.6e}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            log0!(rank, "meniscus: output in {}", out.display());
        }
        Command::Check { case, params, .. } => {
            let case = with_params(Case::load(case)?, params);
            let report = simulation::check(&case, world)?;
            if rank == 0 {
                for line in &report.lines {
                    println!("{line}");
                }
            }
        }
        Command::Study {
            case,
            levels,
            out,
            reuse,
            ..
        } => {
            let case = Case::load(case)?;
            let out = out.clone().unwrap_or_else(|| {
                let d = simulation::default_out_dir(&case.path);
                let name = d.file_name().map(|n| n.to_string_lossy().into_owned());
                d.with_file_name(format!("{}-study", name.unwrap_or_default()))
            });
            study::run(&case, world, *levels, &out, *reuse)?;
            log0!(rank, "study: written to {}", out.display());
        }
        Command::Validate {
            name,
            out,
            quick,
            reuse,
            params,
            only,
            refined,
            merge,
            cases,
            ..
        } => {
            let cases = cases.clone().unwrap_or_else(|| {
                let here = std::path::PathBuf::from("cases");
                if here.is_dir() {
                    here
                } else {
                    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases")
                }
            });
            let opts = meniscus::validate::Options {
                quick: *quick,
                reuse: *reuse,
                params: params.clone(),
                only: only.clone(),
                refined: *refined,
                merge: merge.clone(),
            };
            meniscus::validate::run(name, out.as_deref(), &cases, &opts, world)?;
        }
        Command::Report { check, root } => {
            let root = root
                .clone()
                .unwrap_or_else(|| std::path::PathBuf::from("."));
            if rank == 0 {
                meniscus::report::run(&root, *check)?;
            }
        }
    }
    Ok(())
}

fn main() {
    // PT-Scotch (the mesh partitioner, through PETSc) partitions with as many threads as
    // it finds cores, and its cut then changes from run to run (a 16^3 box on 2 ranks:
    // split along x, y or z, 13 or 14 pressure iterations). One thread makes a run
    // reproducible; the partition is a small part of the start-up.
    if std::env::var_os("SCOTCH_PTHREAD_NUMBER").is_none() {
        // SAFETY: set before any other thread exists (MPI and PETSc start below).
        unsafe { std::env::set_var("SCOTCH_PTHREAD_NUMBER", "1") };
    }
    let cli = Cli::parse();
    let session = match Session::init(cli.command.petsc_args()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("meniscus: cannot start MPI/PETSc: {e}");
            std::process::exit(1);
        }
    };
    let code = match dispatch(&cli.command, &session) {
        Ok(()) => 0,
        Err(e) => {
            if session.rank() == 0 {
                eprintln!("meniscus: error: {e}");
            }
            e.exit_code()
        }
    };
    drop(session);
    std::process::exit(code);
}
