//! One run of a case: the one time loop.
//!
//! ```text
//! setup        mesh (a .geo meshed by gmsh, cached), effects built from the case
//!              (step::Effects), observers; only then the output folder: bad input
//!              never leaves a half-written output behind
//! loop         choose dt (step::choose_dt) · step::advance · checks · last good
//!              state · output at the output times · observers
//! summary      every effect's and observer's metrics, timers -> summary.json
//! ```
//!
//! A failing step (a solver failure, a non-finite field, a broken constraint: continuity,
//! the bounds of the liquid fraction, a particle leaving the domain) stops the run with
//! the stage, the cell or particle and the value named, after writing the last good
//! state (the start of the failed step) as a final output level. A steady `[poisson]`
//! case has no time loop: one solve.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use mpi::topology::{Communicator, SimpleCommunicator};

use crate::case::Case;
use crate::effect::Metrics;
pub use crate::error::SimError;
use crate::io::particles::{ParticleFrame, ParticleWriter};
pub use crate::io::progress::Progress;
use crate::io::progress::StepLog;
use crate::io::xdmf::XdmfWriter;
use crate::io::Summary;
use crate::linalg;
use crate::mesh::quality::Quality;
use crate::mesh::Mesh;
use crate::poisson::Poisson;
pub use crate::setup::{
    configure_solver, default_out_dir, load_mesh, mesh_file, mesh_file_name, solver_name,
};
use crate::setup::{configure_solvers, create_out, load_distributed, write_summary};
use crate::step::{self, Effects, Snapshot, TimeControl};
use crate::timers::{process_cpu_seconds, Timers};

/// How to run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output folder (created when the run starts writing).
    pub out: Option<PathBuf>,
    /// Override of `[output] fields`.
    pub write_fields: Option<bool>,
    /// Solver variant: its name prefixes the PETSc options prefix, its option string
    /// overrides the solver settings (study comparisons).
    pub variant: Option<(String, String)>,
    /// Per-step output on rank 0 (default: none).
    pub progress: Progress,
}

/// Steps of a particle-only run between two saves of the last good state: the DEM step
/// is cheap next to a copy of all particles, and its own checks look back 64 steps.
const DEM_SNAPSHOT_EVERY: usize = 16;

/// The step limits of a case: `[flow]`'s `[time]`, a prescribed flow's, or a
/// particle-only run's (its DEM step fitted to the output interval).
fn time_control(case: &Case, fx: &mut Effects) -> Result<TimeControl, SimError> {
    if let Some(f) = &case.flow {
        return Ok(TimeControl {
            end_time: f.end_time,
            dt: f.dt,
            adaptive: f.max_courant.is_some(),
            max_dt: f.max_dt,
            write_interval: f.write_interval,
        });
    }
    if let Some((_, k)) = case
        .free_surface
        .as_ref()
        .and_then(|fs| fs.kinematic.as_ref())
    {
        return Ok(TimeControl {
            end_time: k.end_time,
            dt: k.limits.dt,
            adaptive: k.limits.max_courant.is_some(),
            max_dt: k.limits.max_dt,
            write_interval: k.write_interval,
        });
    }
    let end_time = case
        .file
        .time
        .as_ref()
        .map(|t| *t.end_time.get_ref())
        .ok_or_else(|| SimError::Input("no [time] end_time".into()))?;
    let p = fx
        .particles
        .as_mut()
        .ok_or_else(|| SimError::Input("the case has no transient effect".into()))?;
    let interval = p.fit_step_to_output(end_time);
    Ok(TimeControl {
        end_time,
        dt: p.dem.dt,
        adaptive: false,
        max_dt: p.dem.dt,
        write_interval: Some(interval),
    })
}

/// The field and particle writers of a run.
struct Output {
    dir: PathBuf,
    fields: Option<XdmfWriter>,
    particles: Option<ParticleWriter>,
    /// Time of the last level written.
    last: f64,
}

impl Output {
    /// Creates the output folder and the writers (collective): fields if the case has a
    /// mesh and writes them (`--no-fields`, `[output] fields`); particle frames on rank
    /// 0 as `[particles.output]` asks (a coupled run writes them with the fields unless
    /// told to write nothing).
    fn open(
        case: &Case,
        opts: &RunOptions,
        mesh: Option<&Mesh>,
        fx: &Effects,
        comm: &SimpleCommunicator,
    ) -> Result<Output, SimError> {
        let dir = opts
            .out
            .clone()
            .unwrap_or_else(|| default_out_dir(&case.path));
        create_out(&dir, comm)?;
        let write_fields = opts.write_fields.unwrap_or(case.file.output.fields);
        let fields = match mesh {
            Some(mesh) if write_fields => Some(XdmfWriter::create(mesh, &dir, "fields")?),
            _ => None,
        };
        let particles = match &fx.particles {
            Some(p) if comm.rank() == 0 => {
                let write = if p.coupled {
                    opts.write_fields != Some(false)
                } else {
                    write_fields
                };
                if write && (p.output.csv || p.output.xdmf) {
                    Some(
                        ParticleWriter::create(&dir, p.output.csv, p.output.xdmf)
                            .map_err(|e| SimError::ParticleOutput(e.to_string()))?,
                    )
                } else {
                    None
                }
            }
            _ => None,
        };
        Ok(Output {
            dir,
            fields,
            particles,
            last: f64::NEG_INFINITY,
        })
    }

    /// One output level at time `t`: the effects' cell fields, the particle frame.
    fn write(&mut self, mesh: Option<&Mesh>, fx: &mut Effects, t: f64) -> Result<(), SimError> {
        if let (Some(w), Some(mesh)) = (self.fields.as_mut(), mesh) {
            let f = fx.output(mesh);
            let scalars: Vec<(&str, &[f64])> = f
                .scalars
                .iter()
                .map(|(n, v)| (n.as_str(), v.as_slice()))
                .collect();
            let vectors: Vec<(&str, &[crate::mesh::Vec3])> = f
                .vectors
                .iter()
                .map(|(n, v)| (n.as_str(), v.as_slice()))
                .collect();
            w.write(t, &scalars, &vectors)?;
        }
        if let Some(p) = fx.particles.as_mut() {
            let packing = if self.particles.is_some() {
                p.packing_fraction().map_err(SimError::Input)?
            } else {
                None
            };
            if let Some(w) = self.particles.as_mut() {
                let scalars: Vec<(&str, &[f64])> = match &packing {
                    Some(v) => vec![("packing_fraction", v.as_slice())],
                    None => vec![],
                };
                let dem = &p.dem;
                let d = &dem.particles;
                w.write(&ParticleFrame {
                    step: dem.step,
                    // A coupled frame has the flow's time (the DEM's clock sums its
                    // sub-steps to it).
                    time: if p.coupled { t } else { dem.time },
                    id: &d.id,
                    radius: &d.radius,
                    material: &d.material,
                    position: &d.x,
                    velocity: &d.v,
                    omega: &d.w,
                    force: &d.f,
                    scalars: &scalars,
                })
                .map_err(|e| SimError::ParticleOutput(e.to_string()))?;
                p.stats.frames += 1;
            }
        }
        self.last = t;
        Ok(())
    }

    /// Closes the particle writer (the fields' writer closes on drop).
    fn finish(&mut self) -> Result<(), SimError> {
        if let Some(w) = self.particles.take() {
            w.finish()
                .map_err(|e| SimError::ParticleOutput(e.to_string()))?;
        }
        Ok(())
    }
}

/// Runs a case: solve, write fields and `summary.json`. Collective.
pub fn run(case: &Case, comm: &SimpleCommunicator, opts: &RunOptions) -> Result<Summary, SimError> {
    if case.poisson.is_some() {
        return run_steady(case, comm, opts);
    }
    let rank = comm.rank();
    // Meshing a .geo is not part of the run's cost (cached).
    let msh = match &case.file.mesh {
        Some(_) => Some(mesh_file(case, comm)?),
        None => None,
    };
    let started = (Instant::now(), process_cpu_seconds());
    let mut timers = Timers::default();
    let on_mesh = case.flow.is_some() || case.free_surface.is_some();
    let mesh = match (&msh, on_mesh) {
        (Some(msh), true) => {
            let _t = timers.scope("mesh");
            Some(load_distributed(case, msh, comm)?)
        }
        _ => None,
    };
    let mesh = mesh.as_ref();
    let quality = mesh.map(Quality::of);
    // Walls made of mesh patches and the particles' domain come from the mesh as read.
    let raw = match (&msh, &case.file.particles) {
        (Some(msh), Some(_)) => Some(
            crate::mesh::gmsh::read_gmsh(msh)
                .map_err(|e| SimError::Mesh(crate::mesh::MeshError::from(e)))?,
        ),
        _ => None,
    };
    configure_solvers(case)?;
    let mut fx = Effects::build(case, mesh, raw.as_ref(), comm, &mut timers)?;
    drop(raw);
    let time = time_control(case, &mut fx)?;
    log_start(mesh, &fx, &time, quality.as_ref(), rank);
    fx.start(mesh)?;

    let mut out = Output::open(case, opts, mesh, &fx, comm)?;
    let mut observers = crate::observe::from_case(case, mesh, &fx);
    {
        let _t = timers.scope("output");
        out.write(mesh, &mut fx, 0.0)?;
    }
    for o in observers.iter_mut() {
        o.sample(mesh, &fx, 0.0, 0);
    }

    let interval = time.write_interval.unwrap_or(time.end_time);
    let mut next_write = interval.min(time.end_time);
    let (mut t, mut dt, mut steps) = (0.0f64, time.dt, 0usize);
    let mut max_courant = 0.0f64;
    let mut last_good = Snapshot::default();
    let snapshot_every = if mesh.is_none() {
        DEM_SNAPSHOT_EVERY
    } else {
        1
    };
    let loop_start = Instant::now();
    let mut progress = StepLog::start(opts.progress, rank, comm.size(), time.end_time);
    let mut limited_by: BTreeMap<&'static str, usize> = BTreeMap::new();
    let failed = loop {
        if t >= time.end_time * (1.0 - 1e-12) {
            break None;
        }
        if steps % snapshot_every == 0 {
            fx.snapshot(t, &mut last_good);
        }
        let limits = if time.adaptive {
            fx.dt_limits(mesh, dt)
        } else {
            Vec::new()
        };
        let size = step::choose_dt(&time, &limits, dt, next_write - t);
        let report = match step::advance(mesh, &mut fx, t, size.dt, steps + 1, &mut timers) {
            Ok(r) => r,
            Err(e) => break Some(e),
        };
        t += size.dt;
        steps += 1;
        *limited_by.entry(size.limit).or_default() += 1;
        // A step shortened to land on an output time does not shrink the next one.
        if time.adaptive {
            dt = size.target;
        }
        max_courant = max_courant.max(report.courant);
        for o in observers.iter_mut() {
            o.sample(mesh, &fx, t, steps);
        }
        if progress.step(steps, t, size.dt, size.why) {
            log_step(steps, t, &size, &report, &fx, rank);
        }
        if t >= next_write * (1.0 - 1e-12) {
            let _t = timers.scope("output");
            if let Err(e) = out.write(mesh, &mut fx, t) {
                break Some(e);
            }
            next_write = (next_write + interval).min(time.end_time);
        }
    };
    if let Some(e) = failed {
        drop(progress);
        // Keep the last good state on disk, then report.
        if last_good.valid && last_good.time > out.last {
            fx.restore(mesh, &last_good);
            let _ = out.write(mesh, &mut fx, last_good.time);
        }
        let _ = out.finish();
        crate::log0!(
            rank,
            "meniscus: run stopped; the last good state (t = {:.6e}) is in {}",
            last_good.time,
            out.dir.display()
        );
        return Err(e);
    }
    if let Some(p) = &fx.particles {
        p.check_finite()?;
    }
    progress.finish();
    let loop_s = loop_start.elapsed().as_secs_f64();
    out.finish()?;

    let mut metrics = Metrics::new();
    metrics.insert("steps".to_string(), steps as f64);
    metrics.insert("end_time".to_string(), t);
    metrics.insert("loop_s".to_string(), loop_s);
    metrics.insert("dt".to_string(), time.dt);
    for (why, n) in &limited_by {
        metrics.insert(
            format!("dt_limited_by_{}", why.replace(' ', "_")),
            *n as f64,
        );
    }
    if let (Some(mesh), Some(q)) = (mesh, &quality) {
        metrics.insert(
            "cell_steps_per_s".to_string(),
            mesh.n_global as f64 * steps as f64 / loop_s.max(1e-12),
        );
        metrics.insert("max_courant".to_string(), max_courant);
        metrics.insert("h".to_string(), (q.volume / mesh.n_global as f64).cbrt());
    }
    fx.metrics(mesh, t, &mut metrics);
    for o in observers.iter_mut() {
        o.finish(mesh, &fx, t, &out.dir, rank as usize, &mut metrics)
            .map_err(|e| match e {
                crate::observe::ObserveError::Io { path, source } => SimError::Io { path, source },
                crate::observe::ObserveError::Input(m) => SimError::Input(m),
            })?;
    }
    crate::observe::settling::after_output(case, &out.dir, &mut metrics);
    let mut solvers = BTreeMap::new();
    if fx.flow.is_some() {
        solvers.insert("U".to_string(), solver_name("U_"));
        solvers.insert("p".to_string(), solver_name("p_"));
    }
    let summary = summarise(
        case,
        mesh,
        started,
        metrics,
        &timers,
        solvers,
        quality.as_ref(),
        comm,
    );
    drop(out);
    write_summary(&summary, &opts_out(case, opts), rank)?;
    Ok(summary)
}

fn opts_out(case: &Case, opts: &RunOptions) -> PathBuf {
    opts.out
        .clone()
        .unwrap_or_else(|| default_out_dir(&case.path))
}

/// The run's first line: the effects, the mesh, the particles, the step.
fn log_start(
    mesh: Option<&Mesh>,
    fx: &Effects,
    time: &TimeControl,
    quality: Option<&Quality>,
    rank: i32,
) {
    let mut what = vec![fx.names().join(" + ")];
    if let (Some(mesh), Some(q)) = (mesh, quality) {
        what.push(format!(
            "{} cells on {} rank(s), max non-orthogonality {:.1} deg",
            mesh.n_global,
            mesh.size(),
            q.max_non_orthogonality
        ));
    }
    if let Some(fs) = &fx.free_surface {
        let v0 = fs.stats.initial_volume;
        match fs.phases {
            Some(ph) => what.push(format!(
                "liquid volume {v0:.6e} m3, density ratio {}",
                ph.rho_l / ph.rho_g
            )),
            None => what.push(format!("liquid volume {v0:.6e} m3")),
        }
    }
    if let Some(p) = &fx.particles {
        let dem = &p.dem;
        what.push(format!(
            "{} particles, {} walls{}, DEM dt {:.4e} s ({})",
            dem.particles.len(),
            dem.walls.len(),
            if dem.van_der_waals.is_some() {
                ", van der Waals"
            } else {
                ""
            },
            if p.coupled { p.dt_max } else { dem.dt },
            p.dt_reason
        ));
    }
    what.push(format!(
        "{} dt {:.3e} s to t = {:.4e} s",
        if time.adaptive { "first" } else { "fixed" },
        time.dt,
        time.end_time
    ));
    crate::log0!(rank, "meniscus: {}", what.join("; "));
}

/// A progress line: the step, its size and why, and each effect's figures.
fn log_step(
    steps: usize,
    t: f64,
    size: &step::StepSize,
    report: &step::StepReport,
    fx: &Effects,
    rank: i32,
) {
    let mut line = format!(
        "step {steps:>6}  t = {t:.5e}  dt = {:.3e} ({})",
        size.dt, size.why
    );
    if let Some(r) = &report.flow {
        line += &format!(
            "  Co = {:.3}  continuity = {:.2e}  its U {} p {}",
            r.courant, r.continuity, r.u_iterations, r.p_iterations
        );
    }
    if let Some(fs) = &fx.free_surface {
        if let Some(a) = &fs.last {
            line += &format!(
                "  alpha in [{:.2e}, 1 + {:.2e}]  volume change {:.1e}",
                a.min,
                a.max - 1.0,
                report.volume_change.unwrap_or(0.0)
            );
        }
    }
    if let Some(pr) = &report.correction {
        line += &format!(
            "  corrected continuity = {:.2e}  phi_r its {}",
            pr.continuity, pr.iterations
        );
    }
    if let Some(p) = &fx.particles {
        let dem = &p.dem;
        if p.coupled {
            if let Some(k) = dem.index_of(0) {
                let x = dem.particles.x[k];
                let v = dem.particles.v[k];
                let f = dem.particles.f_ext[k];
                line += &format!(
                    "  particle 0: z = {:.5e} vz = {:.4e} Fz = {:.3e}",
                    x.z, v.z, f.z
                );
                let capillary = fx.coupling.as_ref().and_then(|c| c.wetting.as_ref());
                if let Some((f, _)) = capillary.and_then(|w| w.load(0)) {
                    line += &format!(" (capillary {:.3e})", f.z);
                }
            }
        } else {
            line += &format!(
                "  contacts {} + {} wall, KE {:.4e} J, max overlap {:.2e} R",
                dem.stats.contacts,
                dem.stats.wall_contacts,
                dem.kinetic_energy(),
                dem.stats.max_overlap_ratio
            );
        }
    }
    crate::log0!(rank, "{line}");
}

/// A steady `[poisson]` case: one solve (with its deferred corrections), the fields and
/// `summary.json`.
fn run_steady(
    case: &Case,
    comm: &SimpleCommunicator,
    opts: &RunOptions,
) -> Result<Summary, SimError> {
    let rank = comm.rank();
    let msh = mesh_file(case, comm)?;
    let started = (Instant::now(), process_cpu_seconds());
    let mut timers = Timers::default();
    let mesh = {
        let _t = timers.scope("mesh");
        load_distributed(case, &msh, comm)?
    };
    let quality = Quality::of(&mesh);
    crate::log0!(
        rank,
        "meniscus: {} cells on {} rank(s), max non-orthogonality {:.1} deg",
        mesh.n_global,
        mesh.size(),
        quality.max_non_orthogonality
    );
    let p = case
        .poisson
        .as_ref()
        .ok_or_else(|| SimError::Input("no effect".into()))?;
    let prefix = match &opts.variant {
        Some((name, _)) => format!("{name}_{}_", p.field),
        None => format!("{}_", p.field),
    };
    configure_solver(
        case,
        &p.field,
        &prefix,
        opts.variant.as_ref().map(|v| v.1.as_str()),
        &linalg::poisson_options(&prefix),
    )?;
    let mut poisson = {
        let _t = timers.scope("setup");
        Poisson::new(&mesh, case, &prefix)?
    };
    if opts.progress != Progress::Quiet {
        crate::log0!(
            rank,
            "meniscus: solving {} ({} unknowns)",
            p.field,
            mesh.n_global
        );
    }
    let report = poisson.solve(&mesh, &mut timers)?;

    let out = opts_out(case, opts);
    let write_fields = opts.write_fields.unwrap_or(case.file.output.fields);
    create_out(&out, comm)?;
    if write_fields {
        let _t = timers.scope("output");
        let mut writer = XdmfWriter::create(&mesh, &out, "fields")?;
        let u_owned = poisson.u.values[..mesh.n_owned].to_vec();
        let mut scalars: Vec<(&str, &[f64])> = vec![(p.field.as_str(), &u_owned)];
        let exact = poisson.exact_field(&mesh);
        let err: Option<Vec<f64>> = exact
            .as_ref()
            .map(|e| e.iter().zip(&u_owned).map(|(a, b)| b - a).collect());
        if let (Some(e), Some(d)) = (&exact, &err) {
            scalars.push(("exact", e));
            scalars.push(("error", d));
        }
        writer.write(0.0, &scalars, &[])?;
    }

    let mut metrics = BTreeMap::new();
    metrics.insert("ksp_iterations".to_string(), report.iterations as f64);
    metrics.insert(
        "ksp_iterations_total".to_string(),
        report.iterations_total as f64,
    );
    metrics.insert("solves".to_string(), report.solves as f64);
    metrics.insert("solve_s".to_string(), report.solve_s);
    metrics.insert("first_solve_s".to_string(), report.first_solve_s);
    metrics.insert(
        "solve_s_per_unknown".to_string(),
        report.first_solve_s / mesh.n_global as f64,
    );
    metrics.insert("residual_norm".to_string(), report.residual_norm);
    metrics.insert(
        "non_orthogonal_change".to_string(),
        report.correction_change,
    );
    metrics.insert(
        "h".to_string(),
        (quality.volume / mesh.n_global as f64).cbrt(),
    );
    if let Some(e) = report.l2_error {
        metrics.insert("l2_error".to_string(), e);
    }
    if let Some(e) = report.linf_error {
        metrics.insert("linf_error".to_string(), e);
    }
    let solvers = BTreeMap::from([(
        p.field.clone(),
        format!("{}+{}", report.ksp_type, report.pc_type),
    )]);
    let summary = summarise(
        case,
        Some(&mesh),
        started,
        metrics,
        &timers,
        solvers,
        Some(&quality),
        comm,
    );
    write_summary(&summary, &out, rank)?;
    Ok(summary)
}

/// What `meniscus check` found: the text it prints.
#[derive(Debug)]
pub struct CheckReport {
    /// Effects that would be built.
    pub effects: Vec<&'static str>,
    /// The lines to print.
    pub lines: Vec<String>,
}

/// Validates a case without solving: reads and distributes its mesh, builds every effect
/// it enables (every section is checked: boundary conditions against the mesh's patches,
/// the free surface, the particles' scene, the coupling) and reports what would be
/// solved. Collective.
pub fn check(case: &Case, comm: &SimpleCommunicator) -> Result<CheckReport, SimError> {
    let msh = match &case.file.mesh {
        Some(_) => Some(mesh_file(case, comm)?),
        None => None,
    };
    let mesh = match &msh {
        Some(msh) => Some(load_distributed(case, msh, comm)?),
        None => None,
    };
    let mut lines = vec![
        format!("case:      {}", case.path.display()),
        format!("effects:   {}", case.effects().join(", ")),
    ];
    if let Some(p) = &case.poisson {
        lines.push(format!(
            "solves:    -div({} grad {f}) = {}   (exact: {})",
            p.diffusivity,
            p.source.text(),
            p.exact.as_ref().map_or("none", |e| e.text()),
            f = p.field
        ));
    }
    if let Some(mesh) = &mesh {
        let q = Quality::of(mesh);
        lines.push(format!("mesh:      {}", mesh.source.display()));
        lines.push(format!(
            "cells:     {}   interior faces {}   boundary faces {}   volume {:.6e}",
            q.cells, q.interior_faces, q.boundary_faces, q.volume
        ));
        lines.push(format!(
            "quality:   non-orthogonality max {:.2} deg mean {:.2} deg; skewness max {:.3}; volume ratio max {:.3}; cell volume {:.3e}..{:.3e}",
            q.max_non_orthogonality,
            q.mean_non_orthogonality,
            q.max_skewness,
            q.max_volume_ratio,
            q.min_volume,
            q.max_volume
        ));
    }
    if let Some(f) = &case.flow {
        lines.push(format!(
            "solves:    incompressible flow, rho {} mu {}, {:?} time, {:?} convection, {} PISO correctors x {} outer, dt {} to t = {}",
            f.density, f.viscosity, f.time_scheme, f.convection, f.correctors, f.outer_correctors, f.dt, f.end_time
        ));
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
        lines.push(format!(
            "free surface: {phases}; compression {}, {:?} transport; {tension}",
            fs.compression, fs.time_scheme
        ));
    }
    if let Some(mesh) = &mesh {
        if let Some(p) = &case.poisson {
            // Building the boundary conditions checks every patch has one.
            let mut u = crate::fields::ScalarField::new(
                &p.field,
                mesh,
                vec![crate::fields::BoundaryCondition::ZeroGradient; mesh.patches.len()],
            );
            crate::poisson::boundary_conditions(mesh, case, p.exact.as_ref(), &mut u)?;
            for (patch, bc) in mesh.patches.iter().zip(&u.bcs) {
                lines.push(format!(
                    "patch:     {:<12} {:<15} {} faces",
                    patch.name,
                    bc.name(),
                    mesh.sum_usize(patch.len)
                ));
            }
        } else if case.flow.is_some() {
            for patch in &mesh.patches {
                let kind = case
                    .boundary_for(&patch.name)
                    .map(|b| match b.contact_angle {
                        Some(angle) => format!("{} ({angle})", b.kind.name()),
                        None => b.kind.name().to_string(),
                    })
                    .unwrap_or_default();
                lines.push(format!(
                    "patch:     {:<12} {kind:<15} {} faces",
                    patch.name,
                    mesh.sum_usize(patch.len)
                ));
            }
        }
    }
    let mut effects = case.effects();
    if case.poisson.is_none() {
        // Every effect built as the run would build it: this is where the sections are
        // checked against the mesh and each other.
        configure_solvers(case)?;
        let raw = match (&msh, &case.file.particles) {
            (Some(msh), Some(_)) => Some(
                crate::mesh::gmsh::read_gmsh(msh)
                    .map_err(|e| SimError::Mesh(crate::mesh::MeshError::from(e)))?,
            ),
            _ => None,
        };
        let on_mesh = case.flow.is_some() || case.free_surface.is_some();
        let mesh = if on_mesh { mesh.as_ref() } else { None };
        let mut timers = Timers::default();
        let mut fx = Effects::build(case, mesh, raw.as_ref(), comm, &mut timers)?;
        let time = time_control(case, &mut fx)?;
        if let Some(p) = &fx.particles {
            particle_lines(p, &mut lines);
        }
        lines.push(format!(
            "time:      {} dt {:.4e} s to t = {:.4e} s{}",
            if time.adaptive { "first" } else { "fixed" },
            time.dt,
            time.end_time,
            time.write_interval
                .map_or(String::new(), |w| format!(", output every {w:.4e} s"))
        ));
        effects = fx.names();
    }
    Ok(CheckReport { effects, lines })
}

/// `check`'s lines about the particles: count, radii, materials, walls, domain, step.
fn particle_lines(p: &crate::particles::scene::Particles, lines: &mut Vec<String>) {
    let dem = &p.dem;
    let r = &dem.particles.radius;
    lines.push(format!(
        "particles: {} (radius {:.3e}..{:.3e} m)",
        r.len(),
        r.iter().copied().fold(f64::INFINITY, f64::min),
        r.iter().copied().fold(0.0, f64::max)
    ));
    for m in &dem.materials {
        lines.push(format!(
            "material:  {:<12} rho {} E {:e} nu {}",
            m.name, m.density, m.youngs_modulus, m.poisson_ratio
        ));
    }
    for w in &dem.walls {
        lines.push(format!(
            "wall:      {:<12} {}",
            w.name, dem.materials[w.material as usize].name
        ));
    }
    let d = &dem.domain;
    lines.push(format!(
        "domain:    {:?} to {:?}, periodic {:?}",
        d.lo.as_slice(),
        d.hi.as_slice(),
        d.periodic
    ));
    lines.push(format!(
        "dt:        {:.4e} s ({})",
        if p.coupled { p.dt_max } else { dem.dt },
        p.dt_reason
    ));
}

/// Assembles a run's `summary.json` contents (collective: CPU time is summed).
#[allow(clippy::too_many_arguments)]
pub(crate) fn summarise(
    case: &Case,
    mesh: Option<&Mesh>,
    started: (Instant, f64),
    metrics: BTreeMap<String, f64>,
    timers: &Timers,
    solvers: BTreeMap<String, String>,
    quality: Option<&Quality>,
    comm: &SimpleCommunicator,
) -> Summary {
    use mpi::collective::SystemOperation;
    use mpi::traits::CommunicatorCollectives;
    let cpu_local = process_cpu_seconds() - started.1;
    let mut cpu = 0.0;
    comm.all_reduce_into(&cpu_local, &mut cpu, SystemOperation::sum());
    Summary {
        case: case.path.display().to_string(),
        mesh: mesh.map_or_else(
            || case.mesh_file.display().to_string(),
            |m| m.source.display().to_string(),
        ),
        cells: mesh.map_or(0, |m| m.n_global),
        ranks: comm.size() as usize,
        wall_s: started.0.elapsed().as_secs_f64(),
        cpu_s: cpu,
        effects: case.effects().iter().map(|s| s.to_string()).collect(),
        metrics,
        timings: timers.seconds(),
        solvers,
        quality: quality.and_then(|q| serde_json::to_value(q).ok()),
        partition: mesh.map_or_else(Vec::new, |m| m.partition()),
    }
}
