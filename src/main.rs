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

/// `meniscus check` of a particle case: the DEM scene as it would be built.
fn check_particles(
    case: &Case,
    world: &mpi::topology::SimpleCommunicator,
    rank: i32,
) -> Result<(), SimError> {
    let scene = meniscus::particles::run::scene(case, world)?;
    if rank == 0 {
        let s = &scene.setup;
        println!("case:      {}", case.path.display());
        println!("effects:   {}", case.effects().join(", "));
        println!(
            "particles: {} (radius {:.3e}..{:.3e} m)",
            scene.particles.len(),
            scene
                .particles
                .iter()
                .map(|p| p.radius)
                .fold(f64::INFINITY, f64::min),
            scene.particles.iter().map(|p| p.radius).fold(0.0, f64::max)
        );
        for m in &s.materials {
            println!(
                "material:  {:<12} rho {} E {:e} nu {}",
                m.name, m.density, m.youngs_modulus, m.poisson_ratio
            );
        }
        for w in &s.walls {
            println!(
                "wall:      {:<12} {}",
                w.name, s.materials[w.material as usize].name
            );
        }
        println!(
            "domain:    {:?} to {:?}, periodic {:?}",
            s.domain.lo.as_slice(),
            s.domain.hi.as_slice(),
            s.domain.periodic
        );
        println!("dt:        {:.4e} s ({})", s.dt, scene.dt_reason);
        if let Some(w) = &scene.dt_warning {
            println!("WARNING:   {w}");
        }
    }
    Ok(())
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
            ..
        } => {
            let case = with_params(Case::load(case)?, params);
            let opts = RunOptions {
                out: out.clone(),
                write_fields: if *no_fields { Some(false) } else { None },
                variant: None,
                progress: true,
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
            if case.file.particles.is_some() {
                return check_particles(&case, world, rank);
            }
            let report = simulation::check(&case, world)?;
            if rank == 0 {
                let q = &report.quality;
                println!("case:      {}", case.path.display());
                println!("effects:   {}", report.effects.join(", "));
                if let Some(p) = &case.poisson {
                    println!(
                        "solves:    -div({} grad {f}) = {}   (exact: {})",
                        p.diffusivity,
                        p.source.text(),
                        p.exact.as_ref().map_or("none", |e| e.text()),
                        f = p.field
                    );
                }
                println!("mesh:      {}", report.mesh);
                println!(
                    "cells:     {}   interior faces {}   boundary faces {}   volume {:.6e}",
                    q.cells, q.interior_faces, q.boundary_faces, q.volume
                );
                println!(
                    "quality:   non-orthogonality max {:.2} deg mean {:.2} deg; skewness max {:.3}; volume ratio max {:.3}; cell volume {:.3e}..{:.3e}",
                    q.max_non_orthogonality,
                    q.mean_non_orthogonality,
                    q.max_skewness,
                    q.max_volume_ratio,
                    q.min_volume,
                    q.max_volume
                );
                if let Some(f) = &case.flow {
                    println!(
                        "solves:    incompressible flow, rho {} mu {}, {:?} time, {:?} convection, {} PISO correctors x {} outer, dt {} to t = {}",
                        f.density, f.viscosity, f.time_scheme, f.convection, f.correctors, f.outer_correctors, f.dt, f.end_time
                    );
                }
                if let Some(fs) = &case.free_surface {
                    let phases = match fs.gas {
                        Some((rho, mu)) => format!("liquid as [flow], gas rho {rho} mu {mu}"),
                        None => "prescribed velocity (kinematic)".to_string(),
                    };
                    let tension = match fs.surface_tension {
                        Some(sigma) => format!(
                            "sigma {sigma}, curvature filter {} passes, capillary C_dt {}",
                            fs.curvature_filter, fs.capillary_dt_factor
                        ),
                        None => "no surface tension".to_string(),
                    };
                    println!(
                        "free surface: {phases}; compression {}, {:?} transport; {tension}",
                        fs.compression, fs.time_scheme
                    );
                }
                for (name, bc, n) in &report.patches {
                    println!("patch:     {name:<12} {bc:<15} {n} faces");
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
            cases,
            ..
        } => {
            use meniscus::particles::validation;
            let cases = cases.clone().unwrap_or_else(|| {
                let here = std::path::PathBuf::from("cases");
                if here.is_dir() {
                    here
                } else {
                    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases")
                }
            });
            if meniscus::coupling::validation::NAMES.contains(&name.as_str()) {
                // Collective: every rank runs the flow.
                let dir = out.clone().unwrap_or_else(|| {
                    std::path::PathBuf::from("out").join(format!("validate-{name}"))
                });
                let opts = meniscus::coupling::validation::Options {
                    quick: *quick,
                    reuse: *reuse,
                    params: params.clone(),
                    only: only.clone(),
                    refined: *refined,
                };
                let v = meniscus::coupling::validation::run(name, &dir, &cases, &opts, world)
                    .map_err(SimError::Input)?;
                if rank == 0 {
                    println!("{}", validation::table(&v));
                }
                if !v.pass {
                    return Err(SimError::Validation(format!("outside tolerance: {name}")));
                }
                return Ok(());
            }
            if !only.is_empty() {
                return Err(SimError::Input(format!(
                    "validate {name}: --only applies to drag, ten-cate and dkt"
                )));
            }
            if *refined {
                return Err(SimError::Input(format!(
                    "validate {name}: --refined applies to drag, ten-cate and dkt"
                )));
            }
            if !params.is_empty() {
                return Err(SimError::Input(format!(
                    "validate {name}: --param applies to the coupling validations (drag, ten-cate, dkt)"
                )));
            }
            let names: Vec<&str> = if name == "dem" {
                validation::NAMES.to_vec()
            } else if validation::NAMES.contains(&name.as_str()) {
                vec![name.as_str()]
            } else {
                return Err(SimError::Input(format!(
                    "unknown validation `{name}` (known: {})",
                    cli::VALIDATIONS
                )));
            };
            let mut failed = Vec::new();
            if rank == 0 {
                for n in names {
                    let dir = out
                        .clone()
                        .unwrap_or_else(|| {
                            std::path::PathBuf::from("out").join(format!("validate-{name}"))
                        })
                        .join(n);
                    let v = validation::run(n, &dir, &cases, *quick).map_err(SimError::Input)?;
                    println!("{}", validation::table(&v));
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
        }
    }
    Ok(())
}

fn main() {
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
