//! A coupled run (`[flow]` + `[particles]` + `[coupling]`): the time loop of paper
//! Fig. 5, one CFD step at a time:
//!
//! ```text
//! flow step             Û, p̂ ignoring the particles (PIMPLE)
//! void fraction         ε_f of every cell from the particle positions
//! correction            impose U_i + ω_i × r in the covered cells, Eq. 42, U = Ũ − ∇φ_r, p = p̂ + ρφ_r/Δt
//! fluid force           F_i, M_i (Eqs. 16, 18) → the particles' external force and torque
//! DEM                   i_c sub-steps (Eq. 50) with that force held; contacts active
//! output                fields (U, p, ε_f) and particle frames
//! ```
//!
//! The particles are replicated on every rank (see [`crate::particles::dem`]); the fluid
//! force is summed over the ranks, so every rank advances the same particles.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use mpi::topology::{Communicator, SimpleCommunicator};

use super::forcing::Forcing;
use super::resolved::{fluid_forces, forced_cell_forces, Projection};
use super::void_fraction::{void_fraction, CellIndex, VoidFraction};
use crate::case::Case;
use crate::case::ForcingKind;
use crate::io::particles::{ParticleFrame, ParticleWriter};
use crate::io::xdmf::XdmfWriter;
use crate::io::Summary;
use crate::mesh::Vec3;
use crate::particles::dem::Dem;
use crate::simulation::{RunOptions, SimError};

/// Virtual mass of each particle for the added-mass stabilisation
/// ([`Dem::set_virtual_mass`]): $m_v = C_v\,\rho_f\,(V_{forced} + 4\pi R^2\sqrt{\nu\Delta t})$,
/// an estimate of the mass $M$ the explicit fluid force answers a velocity change with
/// one step late — the fluid held rigid in the particle's forced cells (larger than the
/// sphere by about a cell) plus the viscous layer that one step drags along. Measured in
/// the settling-stability case (d = 2 mm, μ = 0.5 Pa s, 8 cells per diameter, Δt = 2e-4 s):
/// $M/\rho_f V_p$ lies between 2.5 and 3 (unstable with $m_v = \rho_f V_p$ at
/// $\rho_p/\rho_f = 0.5$, stable at 1.01), and this estimate gives 2.74; with it the
/// sphere settles (or rises) without oscillation from $\rho_p/\rho_f$ = 0.1 to 3. Without forcing
/// (`forcing = "paper"`) the sphere's volume stands for the forced region. Collective.
fn virtual_mass(
    mesh: &crate::mesh::Mesh,
    forcing: &Forcing,
    body: Option<&crate::flow::BodyForcing>,
    radius: &[f64],
    coefficient: f64,
    settings: &crate::case::FlowSettings,
    dt: f64,
) -> Vec<f64> {
    use mpi::collective::SystemOperation;
    use mpi::traits::CommunicatorCollectives;
    let sphere = |r: f64| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let volume = match body {
        Some(b) => {
            let local = forcing.forced_volume(b, mesh, radius.len());
            let mut total = vec![0.0; radius.len()];
            mesh.comm
                .all_reduce_into(&local[..], &mut total[..], SystemOperation::sum());
            total
        }
        None => radius.iter().map(|&r| sphere(r)).collect(),
    };
    let nu = settings.viscosity / settings.density;
    radius
        .iter()
        .zip(&volume)
        .map(|(&r, &v)| {
            let layer = 4.0 * std::f64::consts::PI * r * r * (nu * dt).sqrt();
            coefficient * settings.density * (v.max(sphere(r)) + layer)
        })
        .collect()
}

/// The warning for a CFD step too long for the explicit fluid force: above `limit` times
/// the shortest viscous response time $\tau = (m_p + m_v)/(6\pi\mu R)$ of the particles.
/// Measured in the settling-stability case (d = 2 mm, μ = 0.5 Pa s, 8 cells per diameter):
/// without virtual mass ($m_v = 0$) stable at 0.15 τ for $\rho_p/\rho_f = 3$, growing
/// oscillations at 0.18–0.22 τ (2.5, 2), unstable at any step for 1.5 and below — the
/// caller warns above 0.1 τ; with the default virtual mass stable at 0.23 τ
/// ($\rho_p/\rho_f$ = 1.5 and 0.5 at Δt = 5e-4 s), oscillating at 0.42–0.49 τ (1.5 and
/// 1.01 at 1e-3 s) — the caller warns above 0.25 τ.
fn dt_warning(dem: &Dem, viscosity: f64, dt: f64, limit: f64) -> Option<String> {
    let p = &dem.particles;
    let (k, tau) = (0..p.len())
        .map(|k| {
            let m = p.mass[k] + p.virtual_mass[k];
            (
                k,
                m / (6.0 * std::f64::consts::PI * viscosity * p.radius[k]),
            )
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    (dt > limit * tau).then(|| {
        format!(
            "CFD dt {dt:.3e} s exceeds {limit} x the viscous response time (m + m_v)/(6 pi mu R) = {tau:.3e} s of particle {}: the explicit fluid force may oscillate and grow; use dt <= {:.1e} s",
            p.id[k],
            limit * tau
        )
    })
}

/// Runs a coupled case. Collective.
pub fn run(case: &Case, comm: &SimpleCommunicator, opts: &RunOptions) -> Result<Summary, SimError> {
    let rank = comm.rank();
    let mut settings = case
        .flow
        .clone()
        .ok_or_else(|| SimError::Input("no [flow] section".into()))?;
    let coupling = case
        .file
        .coupling
        .clone()
        .ok_or_else(|| SimError::Input("no [coupling] section".into()))?;
    let (mesh, quality, mut timers, (t0, cpu0)) = crate::simulation::start_run(case, comm)?;
    crate::simulation::configure_flow_solvers(case)?;
    // The correction is a plain Laplacian (constant matrix, its hierarchy built once):
    // CG + BoomerAMG with the pressure defaults, 19 iterations a step against GAMG's 33
    // at rtol 1e-10 (drag case 5, 206k cells: correction 12.3 s -> 7.2 s over 11 steps,
    // the whole step 24.6 s -> 18.4 s, the particle velocity equal to 1e-14). Should
    // BoomerAMG turn indefinite in round-off on the implicit forcing's small right-hand
    // sides, `Projection::correct` switches to GAMG for the rest of the run.
    let phi_r_defaults = crate::linalg::poisson_options("phi_r_");
    crate::simulation::configure_solver(case, "phi_r", "phi_r_", None, &phi_r_defaults)?;
    let scene = crate::particles::run::scene(case, comm)?;
    if let Some(w) = &scene.dt_warning {
        crate::log0!(rank, "meniscus: WARNING: {w}");
    }
    let mut flow = {
        let _t = timers.scope("setup");
        crate::flow::Flow::new(&mesh, case)?
    };
    let mut projection = Projection::new(&mesh, &flow)?;
    let index = {
        let _t = timers.scope("setup");
        CellIndex::new(&mesh)
    };
    let output = scene.output.clone();
    let dem_dt_max = scene.setup.dt;
    let mut dem = Dem::new(scene.setup);
    // The cell size the particles are resolved with: the resolved gap is a couple of
    // these (the lubrication cut-off, the near-wall part of the peak velocity).
    let h_p = cell_size_around(&mesh, &index, &scene.particles);
    if let Some(l) = &coupling.lubrication {
        let r_min = scene
            .particles
            .iter()
            .map(|p| p.radius)
            .fold(f64::INFINITY, f64::min);
        let lub = crate::particles::contact::lubrication::Lubrication {
            viscosity: settings.viscosity,
            cutoff: l.cutoff.unwrap_or(2.0 * h_p),
            min_gap: l.min_gap.unwrap_or(1e-3 * r_min),
        };
        crate::log0!(
            rank,
            "meniscus: lubrication correction below a gap of {:.3e} m (smallest gap {:.3e} m)",
            lub.cutoff,
            lub.min_gap
        );
        dem.lubrication = Some(lub);
    }
    dem.add(&scene.particles);
    if coupling.virtual_mass == 0.0 {
        if let Some(w) = dt_warning(&dem, settings.viscosity, settings.dt, 0.1) {
            crate::log0!(rank, "meniscus: WARNING: {w}");
        }
    }
    let mut vf = VoidFraction::new(&mesh);
    let implicit = coupling.forcing == ForcingKind::Implicit;
    let mut forcing = Forcing::new(coupling.retraction);
    crate::log0!(
        rank,
        "meniscus: coupled run, {} cells on {} rank(s), {} particles, CFD dt {:.3e} s, DEM dt <= {:.3e} s",
        mesh.n_global,
        mesh.size(),
        dem.particles.len(),
        settings.dt,
        dem_dt_max
    );

    let (out, mut fields) = crate::simulation::open_output(case, opts, &mesh, comm)?;
    // Particle frames follow the `[particles.output]` section (`[output] fields` is about
    // the mesh fields); only a run told to write nothing (studies) skips them.
    let write_particles = opts.write_fields != Some(false);
    let mut particles_out = if rank == 0 && write_particles && (output.csv || output.xdmf) {
        Some(
            ParticleWriter::create(&out, output.csv, output.xdmf)
                .map_err(|e| SimError::ParticleOutput(e.to_string()))?,
        )
    } else {
        None
    };
    let update_vf = |dem: &Dem, vf: &mut VoidFraction| -> Result<(), SimError> {
        void_fraction(&mesh, &index, &dem.particles.x, &dem.particles.radius, vf)
            .map_err(|e| SimError::Input(format!("void fraction: {e}")))?;
        vf.exchange_ghosts(&mesh);
        Ok(())
    };
    update_vf(&dem, &mut vf)?;
    dem.compute_forces()?;
    let write = |fields: &mut Option<XdmfWriter>,
                 particles_out: &mut Option<ParticleWriter>,
                 flow: &crate::flow::Flow,
                 dem: &Dem,
                 vf: &VoidFraction,
                 t: f64|
     -> Result<(), SimError> {
        if let Some(w) = fields.as_mut() {
            let u = flow.u.values[..mesh.n_owned].to_vec();
            let p = flow.pressure(&mesh);
            let eps = vf.eps[..mesh.n_owned].to_vec();
            w.write(t, &[("p", &p), ("voidfraction", &eps)], &[("U", &u)])?;
        }
        if let Some(w) = particles_out.as_mut() {
            let p = &dem.particles;
            w.write(&ParticleFrame {
                step: dem.step,
                time: t,
                id: &p.id,
                radius: &p.radius,
                material: &p.material,
                position: &p.x,
                velocity: &p.v,
                omega: &p.w,
                force: &p.f,
                scalars: &[],
            })
            .map_err(|e| SimError::ParticleOutput(e.to_string()))?;
        }
        Ok(())
    };
    write(&mut fields, &mut particles_out, &flow, &dem, &vf, 0.0)?;

    let mut t = 0.0;
    let mut dt = settings.dt;
    let interval = settings.write_interval.unwrap_or(settings.end_time);
    let mut next_write = interval.min(settings.end_time);
    let (mut max_cont, mut phi_its, mut substeps) = (0.0f64, 0i64, 0u64);
    let loop_start = Instant::now();
    let mut last_log = Instant::now();
    let mut dem_s = 0.0;
    let mut steps = 0usize;
    // Peak settling speed of particle 0 along gravity.
    let down = Vec3::from(settings.gravity)
        .try_normalize(0.0)
        .unwrap_or(Vec3::zeros());
    let mut peak_settling = 0.0f64;
    let mut last_settling = 0.0f64;
    let mut near_wall = Vec::new();
    let result: Result<(), SimError> = (|| {
        while t < settings.end_time * (1.0 - 1e-12) {
            let step = crate::step::choose_dt(&flow, &mesh, &settings, dt, next_write - t);
            let step_dt = step.dt;
            if implicit {
                let p = &dem.particles;
                let owner = |c: usize| {
                    let i = vf.owner_particle[c];
                    (i != u32::MAX).then_some(i as usize)
                };
                forcing.build(
                    flow.body_forcing.get_or_insert_with(Default::default),
                    &mesh,
                    vf.touched(),
                    &owner,
                    &p.x,
                    &p.v,
                    &p.w,
                    &p.radius,
                    flow.settings.density,
                    step_dt,
                );
            }
            let report = crate::step::advance(&mut flow, &mesh, step_dt, &mut timers)?;
            let p = &dem.particles;
            let (x, v, w) = (p.x.clone(), p.v.clone(), p.w.clone());
            let rigid = |i: usize, at: &Vec3| v[i] + w[i].cross(&(at - x[i]));
            let targets = flow
                .body_forcing
                .as_ref()
                .map(|b| forcing.targets(b, &mesh, &flow.u.values));
            let pr = {
                let _t = timers.scope("coupling correction");
                projection.correct(
                    &mesh,
                    &mut flow,
                    &vf,
                    &rigid,
                    targets.as_deref(),
                    step_dt,
                    steps + 1,
                )?
            };
            phi_its += pr.iterations as i64;
            if pr.continuity > settings.max_continuity_error {
                let (cell, element_tag, centre) = flow.worst_divergence(&mesh);
                return Err(SimError::Constraint {
                    step: steps + 1,
                    time: t + step_dt,
                    constraint: "continuity error after the coupling correction".into(),
                    value: pr.continuity,
                    limit: settings.max_continuity_error,
                    cell,
                    element_tag,
                    centre,
                });
            }
            max_cont = max_cont.max(pr.continuity);
            let (force, torque) = {
                let _t = timers.scope("fluid force");
                match &targets {
                    Some(t) => forced_cell_forces(&mesh, &flow, t, &x, &dem.particles.radius),
                    None => fluid_forces(&mesh, &flow, &vf, &x),
                }
            };
            if coupling.virtual_mass > 0.0 {
                let m_v = virtual_mass(
                    &mesh,
                    &forcing,
                    flow.body_forcing.as_ref(),
                    &dem.particles.radius,
                    coupling.virtual_mass,
                    &settings,
                    step_dt,
                );
                dem.set_virtual_mass(&m_v);
                if steps == 0 && !m_v.is_empty() {
                    if let Some(w) = dt_warning(&dem, settings.viscosity, step_dt, 0.25) {
                        crate::log0!(rank, "meniscus: WARNING: {w}");
                    }
                    // An adaptive step (max_courant) must not grow past the same limit:
                    // in drag case 1 at 5 cells per diameter it grew to 0.45 (m + m_v)/
                    // (6 pi mu R) and the settling velocity went erratic. The limit
                    // shrinks with the cell: the viscous force answers through the first
                    // cell layer (~ mu 4 pi R^2 / h). Case 1 at 10 cells per diameter
                    // grew x2.2 per step at 0.25 and at 0.2 of it, and was smooth at 0.1:
                    // the cap is 0.25 min(1, 4 h / d) of it.
                    if settings.max_courant.is_some() {
                        let p = &dem.particles;
                        let (limit, share) = (0..p.len())
                            .map(|k| {
                                let share = 0.25 * (2.0 * h_p / p.radius[k]).min(1.0);
                                let tau = (p.mass[k] + p.virtual_mass[k])
                                    / (6.0
                                        * std::f64::consts::PI
                                        * settings.viscosity
                                        * p.radius[k]);
                                (share * tau, share)
                            })
                            .fold((f64::INFINITY, 0.0), |a, b| if b.0 < a.0 { b } else { a });
                        if limit < settings.max_dt {
                            crate::log0!(
                                rank,
                                "meniscus: adaptive CFD dt capped at {limit:.3e} s = {share:.3} (m + m_v)/(6 pi mu R) (explicit fluid force)"
                            );
                            settings.max_dt = limit;
                        }
                    }
                    let p = &dem.particles;
                    let ratio = m_v[0]
                        / (settings.density * 4.0 / 3.0
                            * std::f64::consts::PI
                            * p.radius[0].powi(3));
                    crate::log0!(
                        rank,
                        "meniscus: added-mass stabilisation: virtual mass of particle {} = {ratio:.3} rho_f V_p (C_v = {})",
                        p.id[0],
                        coupling.virtual_mass
                    );
                }
            }
            dem.particles.f_ext.copy_from_slice(&force);
            dem.particles.t_ext.copy_from_slice(&torque);
            dem.invalidate();
            let td = Instant::now();
            let ic = match coupling.interval {
                Some(n) => {
                    dem.advance_sub_steps(step_dt, n)?;
                    n
                }
                None => dem.advance_coupled(step_dt, dem_dt_max)?,
            };
            dem_s += td.elapsed().as_secs_f64();
            {
                let _t = timers.scope("void fraction");
                update_vf(&dem, &mut vf)?;
            }
            substeps += ic;
            if let Some(k) = dem.index_of(0) {
                last_settling = dem.particles.v[k].dot(&down);
                // The peak of the resolved settling: not within the unresolved gap (two
                // cells, `forcing::GAP_CELLS`) of a DEM wall, where the forcing leaves the
                // wall cells free and the particle falls the last cell almost unresisted
                // (ten Cate E3 at 10 cells per diameter: 0.0900 m/s there against the
                // peak of 0.0856 m/s at h/d ≈ 2).
                let r = dem.particles.radius[k];
                let reach = r + super::forcing::GAP_CELLS * h_p;
                near_wall.clear();
                for wall in &dem.walls {
                    wall.touching(&dem.particles.x[k], reach, &mut near_wall);
                }
                if near_wall.is_empty() {
                    peak_settling = peak_settling.max(last_settling);
                }
            }
            t += step_dt;
            steps += 1;
            if settings.max_courant.is_some() {
                dt = step.target;
            }
            if opts.progress
                && (last_log.elapsed().as_secs_f64() > 2.0
                    || t >= settings.end_time * (1.0 - 1e-12))
            {
                let k = dem.index_of(0).unwrap_or(0);
                crate::log0!(
                    rank,
                    "step {steps:>6}  t = {t:.5e}  Co = {:.3}  continuity = {:.2e}  phi_r its {}  particle 0: z = {:.5e} vz = {:.4e} Fz = {:.3e}",
                    report.courant,
                    pr.continuity,
                    pr.iterations,
                    dem.particles.x[k].z,
                    dem.particles.v[k].z,
                    dem.particles.f_ext[k].z
                );
                last_log = Instant::now();
            }
            if t >= next_write * (1.0 - 1e-12) {
                let _t = timers.scope("output");
                write(&mut fields, &mut particles_out, &flow, &dem, &vf, t)?;
                next_write = (next_write + interval).min(settings.end_time);
            }
        }
        Ok(())
    })();
    if let Some(w) = particles_out.take() {
        w.finish()
            .map_err(|e| SimError::ParticleOutput(e.to_string()))?;
    }
    result?;
    let loop_s = loop_start.elapsed().as_secs_f64();

    let mut metrics = BTreeMap::new();
    metrics.insert("steps".to_string(), steps as f64);
    metrics.insert("loop_s".to_string(), loop_s);
    metrics.insert("dem_s".to_string(), dem_s);
    metrics.insert("dem_substeps".to_string(), substeps as f64);
    metrics.insert("phi_r_iterations".to_string(), phi_its as f64);
    metrics.insert("max_continuity_error".to_string(), max_cont);
    metrics.insert("particles".to_string(), dem.particles.len() as f64);
    metrics.insert(
        "particle0_peak_settling_velocity".to_string(),
        peak_settling,
    );
    metrics.insert("particle0_settling_velocity".to_string(), last_settling);
    reference_metrics(case, &out, &mut metrics);
    // Volume-averaged (superficial) velocity of the whole domain, particles included.
    let (mut mom, mut vol) = (Vec3::zeros(), 0.0);
    for c in 0..mesh.n_owned {
        mom += flow.u.values[c] * mesh.cell_volume[c];
        vol += mesh.cell_volume[c];
    }
    let vol = mesh.sum(vol);
    for (a, name) in ["x", "y", "z"].iter().enumerate() {
        metrics.insert(format!("mean_u{name}"), mesh.sum(mom[a]) / vol);
    }
    for k in 0..dem.particles.len().min(16) {
        let id = dem.particles.id[k];
        let x = dem.particles.x[k];
        let v = dem.particles.v[k];
        let f = dem.particles.f_ext[k];
        for (a, name) in ["x", "y", "z"].iter().enumerate() {
            metrics.insert(format!("particle{id}_{name}"), x[a]);
            metrics.insert(format!("particle{id}_v{name}"), v[a]);
            metrics.insert(format!("particle{id}_fluid_f{name}"), f[a]);
        }
    }
    let summary = crate::simulation::summarise(
        case,
        &mesh,
        (t0, cpu0),
        metrics,
        &timers,
        BTreeMap::new(),
        &quality,
    );
    crate::simulation::write_summary(&summary, &out, rank)?;
    Ok(summary)
}

/// The `*_error` metrics against the case's `[coupling.reference]`, from the particle-0
/// metrics of a run: computed at the end of the run, and again when a finished run is
/// read back ([`crate::io::Summary::finished`]), so that the reference the case states
/// now is the one compared with. The speed at the end of the run is
/// `particle0_settling_velocity` (older summaries: particle 0's velocity along the
/// flow's gravity).
pub fn reference_metrics(case: &Case, dir: &Path, metrics: &mut BTreeMap<String, f64>) {
    let Some(reference) = case
        .file
        .coupling
        .as_ref()
        .and_then(|c| c.reference.as_ref())
    else {
        return;
    };
    if let (Some(u), Some(&peak)) = (
        reference.peak_settling_velocity,
        metrics.get("particle0_peak_settling_velocity"),
    ) {
        metrics.insert(
            "peak_settling_velocity_error".to_string(),
            (peak - u).abs() / u,
        );
    }
    let last = metrics
        .get("particle0_settling_velocity")
        .copied()
        .or_else(|| {
            let down = Vec3::from(case.flow.as_ref()?.gravity).try_normalize(0.0)?;
            let v = ["x", "y", "z"].map(|a| metrics.get(&format!("particle0_v{a}")).copied());
            Some(Vec3::new(v[0]?, v[1]?, v[2]?).dot(&down))
        });
    if let (Some(u), Some(last)) = (reference.terminal_settling_velocity, last) {
        metrics.insert(
            "terminal_settling_velocity_error".to_string(),
            (last - u).abs() / u,
        );
    }
    // The measured curves, against particle 0's track in the run's particles.csv (where
    // it was written: rank 0's folder).
    if reference.velocity_curve.is_none() && reference.gap_curve.is_none() {
        return;
    }
    let base = case.path.parent().unwrap_or(Path::new("."));
    let Some(track) = super::validation::tracks(&dir.join("particles.csv"))
        .ok()
        .and_then(|t| t.into_iter().next())
    else {
        return;
    };
    if let Some(file) = &reference.velocity_curve {
        if let Ok(measured) = super::validation::reference_curve(&base.join(file)) {
            let v: Vec<(f64, f64)> = track.iter().map(|s| (s.t, s.v[2])).collect();
            let (rms, n) = super::validation::rms_deviation(&v, &measured);
            let scale = measured.iter().map(|m| m.1.abs()).fold(0.0, f64::max);
            if n > 0 && scale > 0.0 {
                metrics.insert("velocity_curve_error".to_string(), rms / scale);
            }
        }
    }
    if let (Some(file), Some((r, p, n))) = (&reference.gap_curve, gap_geometry(&case.file)) {
        if let Ok(measured) = super::validation::reference_curve(&base.join(file)) {
            let g: Vec<(f64, f64)> = track
                .iter()
                .map(|s| (s.t, ((Vec3::from(s.x) - p).dot(&n) - r) / (2.0 * r)))
                .collect();
            let (rms, n) = super::validation::rms_deviation(&g, &measured);
            if n > 0 {
                metrics.insert("gap_curve_error".to_string(), rms);
            }
        }
    }
}

/// What `[coupling.reference] gap_curve` measures: particle 0's radius (the first
/// `list` insertion's) and the first `[[particles.wall]]` plane (a point, the unit
/// normal); `None` when the case has either not.
pub(crate) fn gap_geometry(file: &crate::case::CaseFile) -> Option<(f64, Vec3, Vec3)> {
    let particles = file.particles.as_ref()?;
    let first = particles
        .insert
        .iter()
        .map(|i| i.get_ref())
        .find(|i| i.kind == crate::particles::config::InsertKind::List)?;
    let r = first.radius?;
    let plane = particles
        .wall
        .iter()
        .find_map(|w| w.get_ref().plane.as_ref())?;
    let n = Vec3::from(plane.normal).try_normalize(0.0)?;
    Some((r, Vec3::from(plane.point), n))
}

/// Mean edge $V^{1/3}$ of the cells whose centres lie inside the particles at the start:
/// the resolution of the particles (on a graded mesh that of the fine region around
/// them, not the smallest cell anywhere). Collective; the smallest cell size when no
/// cell centre is covered.
fn cell_size_around(
    mesh: &crate::mesh::Mesh,
    index: &CellIndex,
    particles: &[crate::particles::dem::NewParticle],
) -> f64 {
    use mpi::collective::SystemOperation;
    use mpi::traits::CommunicatorCollectives;
    let mut near = Vec::new();
    let mut local = [0.0f64, 0.0, f64::INFINITY];
    for p in particles {
        let r = Vec3::repeat(p.radius);
        index.cells_near(p.x - r, p.x + r, &mut near);
        for &c in &near {
            if (mesh.cell_centre[c] - p.x).norm() < p.radius {
                local[0] += mesh.cell_volume[c].cbrt();
                local[1] += 1.0;
            }
        }
    }
    for &v in &mesh.cell_volume[..mesh.n_owned] {
        local[2] = local[2].min(v.cbrt());
    }
    let mut sum = [0.0f64; 2];
    mesh.comm
        .all_reduce_into(&local[..2], &mut sum[..], SystemOperation::sum());
    let mut smallest = 0.0f64;
    mesh.comm
        .all_reduce_into(&local[2], &mut smallest, SystemOperation::min());
    if sum[1] > 0.0 {
        sum[0] / sum[1]
    } else {
        smallest
    }
}

#[cfg(test)]
mod tests {
    use super::super::validation::{interpolate, reference_curve};
    use super::*;

    /// Goal: the curve metrics measure a track against the measured curves: ten Cate E3's
    /// velocity curve plus 1 mm/s gives 0.001 / (largest measured speed), its gap curve
    /// shifted by 0.1 d gives 0.1 d; the track written as the sphere's centre above the
    /// bottom plane (gap × d + r).
    #[test]
    fn curve_references_measure_the_track() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let case = Case::load(&root.join("cases/ten-cate/e3_refined.toml")).unwrap();
        let reference = case
            .file
            .coupling
            .as_ref()
            .unwrap()
            .reference
            .clone()
            .unwrap();
        let base = root.join("cases/ten-cate");
        let v = reference_curve(&base.join(reference.velocity_curve.unwrap())).unwrap();
        let g = reference_curve(&base.join(reference.gap_curve.unwrap())).unwrap();
        let (r, d) = (0.0075, 0.015);
        let (t0, t1) = (0.0, 1.5);
        let mut csv = String::from("time,id,x,y,z,vx,vy,vz,wx,wy,wz,fx,fy,fz\n");
        for i in 0..=300 {
            let t = t0 + (t1 - t0) * i as f64 / 300.0;
            let (Some(vz), Some(gap)) = (interpolate(&v, t), interpolate(&g, t)) else {
                continue;
            };
            let z = (gap + 0.1) * d + r;
            csv += &format!("{t},0,0.05,0.05,{z},0,0,{},0,0,0,0,0,0\n", vz + 0.001);
        }
        let dir = std::env::temp_dir().join(format!("meniscus-curves-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("particles.csv"), csv).unwrap();
        let mut m = BTreeMap::new();
        reference_metrics(&case, &dir, &mut m);
        let umax = v.iter().map(|s| s.1.abs()).fold(0.0, f64::max);
        // The track is linear between its 5 ms samples; the measured curve is not.
        let ev = m["velocity_curve_error"];
        assert!((ev - 0.001 / umax).abs() < 0.1 * 0.001 / umax, "{ev}");
        let eg = m["gap_curve_error"];
        assert!((eg - 0.1).abs() < 0.01, "{eg}");
        // No track: no curve metrics.
        std::fs::remove_file(dir.join("particles.csv")).unwrap();
        let mut m = BTreeMap::new();
        reference_metrics(&case, &dir, &mut m);
        assert!(!m.contains_key("velocity_curve_error"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
