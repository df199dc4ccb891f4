//! Resolved CFD–DEM coupling (paper sections 3.1–3.3) as an effect of the time step:
//! the void fraction of the cells covered by particles ([`void_fraction`]), the implicit
//! forcing of the particles' rigid motion inside the flow step ([`forcing`]), the
//! velocity correction (Eqs. 42–45) and the fluid force and torque (Eqs. 16, 18) on the
//! particles ([`resolved`]).
//!
//! Its stages in a step ([`crate::step`]): before the flow, [`ResolvedCoupling::force_flow`]
//! (the implicit forcing); after it, [`ResolvedCoupling::correct`] (impose, correct, the
//! fluid force and torque added to the particles' external load, the virtual mass of
//! the added-mass stabilisation); after the DEM sub-steps,
//! [`ResolvedCoupling::update_void_fraction`].
//!
//! The particles are replicated on every rank (see [`crate::particles::dem`]); the fluid
//! force is summed over the ranks, so every rank advances the same particles.
//!
//! **Time-step limits.** The explicit fluid force answers a particle's velocity change
//! one step late; its stability depends on the step against the viscous response time
//! $\tau = (m_p + m_v)/(6\pi\mu R)$. Measured in the settling-stability case (d = 2 mm,
//! μ = 0.5 Pa s, 8 cells per diameter): without virtual mass ($m_v = 0$) stable at
//! 0.15 τ for $\rho_p/\rho_f = 3$, growing oscillations at 0.18–0.22 τ (2.5, 2), unstable
//! at any step for 1.5 and below — a warning above 0.1 τ; with the default virtual mass
//! stable at 0.23 τ ($\rho_p/\rho_f$ = 1.5 and 0.5 at Δt = 5e-4 s), oscillating at
//! 0.42–0.49 τ (1.5 and 1.01 at 1e-3 s) — a warning above 0.25 τ. An adaptive step is
//! capped at $0.25\min(1, 4h/d)\,\tau$ (the `added mass` limit): in drag case 1 at 5
//! cells per diameter it grew to 0.45 τ and the settling velocity went erratic; the limit
//! shrinks with the cell, since the viscous force answers through the first cell layer
//! (~ μ 4πR²/h): case 1 at 10 cells per diameter grew ×2.2 per step at 0.25 and at 0.2
//! of it, and was smooth at 0.1.

pub mod body;
pub mod contact_line;
pub mod forcing;
pub mod immersion;
pub mod resolved;
pub mod void_fraction;
pub mod wetting;

use crate::case::{Case, CouplingSection, ForcingKind};
use crate::effect::{DtLimit, Effect, Metrics, OutputFields};
use crate::flow::{Flow, FlowError};
use crate::linalg::LinalgError;
use crate::mesh::{Mesh, Vec3};
use crate::particles::dem::{Dem, NewParticle};
use forcing::Forcing;
use immersion::Immersion;
use resolved::{fluid_forces, forced_cell_forces, Projection, ProjectionReport};
use void_fraction::{void_fraction, CellIndex, VoidFraction};
use wetting::Wetting;

/// Why the coupling cannot start or go on.
#[derive(Debug, thiserror::Error)]
pub enum CouplingError {
    /// The case, the mesh and the particles do not fit.
    #[error("{0}")]
    Input(String),
    /// A linear solve or PETSc call failed.
    #[error("{stage}: {source}")]
    Solver {
        /// Where it failed.
        stage: String,
        /// PETSc's error.
        source: LinalgError,
    },
    /// The flow part of the correction failed.
    #[error(transparent)]
    Flow(#[from] FlowError),
}

/// Interface cells of the forcing (outside the particle) whose liquid fraction lies in
/// $(\epsilon, 1 - \epsilon)$ are left free: the contact line slips there.
pub const CONTACT_LINE_EPSILON: f64 = 1e-6;

/// Figures of the run so far.
#[derive(Debug, Clone, Copy, Default)]
pub struct CouplingStats {
    /// Krylov iterations of the correction solves.
    pub phi_r_iterations: i64,
}

/// The resolved coupling of the flow and the particles.
pub struct ResolvedCoupling {
    settings: CouplingSection,
    index: CellIndex,
    /// Void fraction of the current particle positions.
    pub vf: VoidFraction,
    forcing: Forcing,
    projection: Projection,
    /// The cell size the particles are resolved with: the mean $V^{1/3}$ of the cells
    /// their centres cover at the start (the resolved gap is a couple of these).
    pub h_p: f64,
    /// The added-mass limit of an adaptive step, once the virtual mass is known.
    added_mass_cap: Option<f64>,
    /// Fluid force of the last step by particle id [N] (the external load also holds
    /// the other effects' parts).
    fluid_force: Vec<(u64, Vec3)>,
    /// The last correction's figures.
    pub last: Option<ProjectionReport>,
    /// Figures of the run.
    pub stats: CouplingStats,
    /// In a two-phase flow: the phases and the fluid the particles displace.
    immersion: Option<(crate::interface::free_surface::Phases, Immersion)>,
    /// `[coupling.capillary]`: the liquid fraction extended into the particles with their
    /// contact angle, and the capillary force ([`wetting`]).
    pub wetting: Option<Wetting>,
    /// `[[coupling.fixed]]`: the fixed bodies ([`body`]) and the owned cells they cover
    /// (cell, solid fraction, body).
    bodies: Vec<body::FixedBody>,
    body_cover: Vec<(usize, f64, u32)>,
}

/// Mean edge $V^{1/3}$ of the cells whose centres lie inside the particles at the start:
/// the resolution of the particles (on a graded mesh that of the fine region around
/// them, not the smallest cell anywhere). Collective; the smallest cell size when no
/// cell centre is covered.
fn cell_size_around(mesh: &Mesh, index: &CellIndex, particles: &[NewParticle]) -> f64 {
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

/// The warning for a CFD step too long for the explicit fluid force: above `limit` times
/// the shortest viscous response time $\tau = (m_p + m_v)/(6\pi\mu R)$ of the particles
/// (module doc).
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

impl ResolvedCoupling {
    /// The case's coupling, if it has one: the correction solver (options prefix
    /// `phi_r_`), the cell index, the void fraction of the inserted particles, and the
    /// lubrication correction handed to the DEM. `particles` are the inserted ones (for
    /// the resolution around them). Collective.
    pub fn from_case(
        mesh: &Mesh,
        case: &Case,
        flow: &Flow,
        dem: &mut Dem,
        particles: &[NewParticle],
    ) -> Result<Option<ResolvedCoupling>, CouplingError> {
        let Some(settings) = case.file.coupling.clone() else {
            return Ok(None);
        };
        let rank = mesh.rank();
        let projection = Projection::new(mesh, flow)?;
        let index = CellIndex::new(mesh);
        let h_p = cell_size_around(mesh, &index, particles);
        if let Some(l) = &settings.lubrication {
            let r_min = particles
                .iter()
                .map(|p| p.radius)
                .fold(f64::INFINITY, f64::min);
            let lub = crate::particles::contact::lubrication::Lubrication {
                viscosity: flow.settings.viscosity,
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
        if settings.virtual_mass == 0.0 {
            if let Some(w) = dt_warning(dem, flow.settings.viscosity, flow.settings.dt, 0.1) {
                crate::log0!(rank, "meniscus: WARNING: {w}");
            }
        }
        let materials = case.file.particles.as_ref().map(|p| &p.material[..]);
        let bodies: Vec<body::FixedBody> = settings
            .fixed
            .iter()
            .map(|b| {
                let angle = materials
                    .and_then(|m| m.iter().find(|m| m.get_ref().name == b.material))
                    .and_then(|m| m.get_ref().contact_angle);
                body::FixedBody::from_section(b, angle)
            })
            .collect();
        let body_cover = body::cover(mesh, &index, &bodies);
        for (j, b) in settings.fixed.iter().enumerate() {
            crate::log0!(
                rank,
                "meniscus: fixed body {j}: {:?} of radius {} through {:?} along {:?}, material `{}`",
                b.shape,
                b.radius,
                b.point,
                b.axis,
                b.material
            );
        }
        let mut coupling = ResolvedCoupling {
            forcing: Forcing::new(settings.retraction),
            settings,
            index,
            vf: VoidFraction::new(mesh),
            projection,
            h_p,
            added_mass_cap: None,
            fluid_force: Vec::new(),
            last: None,
            stats: CouplingStats::default(),
            immersion: None,
            wetting: Wetting::from_case(case, rank),
            bodies,
            body_cover,
        };
        coupling.update_void_fraction(mesh, dem)?;
        Ok(Some(coupling))
    }

    /// In a two-phase flow: the waterline around each particle and the liquid fraction
    /// inside it, set from the waterline with the fluid's liquid volume kept
    /// ([`immersion`]); `gravity` is the flow's. Collective.
    pub fn immerse(
        &mut self,
        mesh: &Mesh,
        gravity: Vec3,
        fs: &mut crate::interface::free_surface::FreeSurface,
        dem: &Dem,
    ) -> Option<immersion::ImmersionReport> {
        let phases = fs.phases?;
        let wetting = self.wetting.is_some();
        let (_, im) = self
            .immersion
            .get_or_insert_with(|| (phases, Immersion::new(wetting)));
        let report = im.update(
            mesh,
            &self.index,
            gravity,
            &mut fs.alpha,
            &self.vf.eps,
            &phases,
            dem,
            self.h_p,
            fs.stats.initial_volume,
        );
        // [capillary] The interface continued inside at each particle's contact angle,
        // from the last step's (Eqs. 19-33).
        if let Some(w) = self.wetting.as_mut() {
            w.extend(mesh, &mut fs.alpha, &self.vf, &dem.particles, &self.bodies);
        }
        Some(report)
    }

    /// The particles the interface meets at their contact angle (empty without
    /// `[coupling.capillary]` or when none touches the interface).
    pub fn contact_solids(&self, dem: &Dem) -> Vec<crate::interface::embedded::Solid> {
        self.wetting
            .as_ref()
            .map_or_else(Vec::new, |w| w.solids(dem, &self.bodies))
    }

    /// With `[coupling.capillary]`, after the surface-tension force of the step is set:
    /// the virtual interface's part taken out of the flow and kept as the particles'
    /// capillary load ([`Wetting::take_virtual_force`]). Collective.
    pub fn take_capillary(
        &mut self,
        mesh: &Mesh,
        flow: &mut Flow,
        alpha: &crate::fields::ScalarField,
        dem: &Dem,
        reaction: &[f64],
    ) {
        if let Some(w) = self.wetting.as_mut() {
            w.take_virtual_force(
                mesh,
                flow,
                alpha,
                wetting::Covered {
                    vf: &self.vf,
                    index: &self.index,
                    h_p: self.h_p,
                    bodies: &self.bodies,
                },
                dem,
                reaction,
            );
        }
    }

    /// The mass of the fluid each particle displaces, in storage order (a two-phase
    /// flow).
    fn displaced_masses(&self, dem: &Dem) -> Option<Vec<f64>> {
        let (phases, im) = self.immersion.as_ref()?;
        let p = &dem.particles;
        (0..p.len())
            .map(|k| im.displaced_mass(p.id[k], p.radius[k], phases))
            .collect()
    }

    /// The implicit forcing: the flow step holds the cells of each particle in its rigid
    /// motion ([`forcing`]). Nothing with `forcing = "paper"`.
    pub fn force_flow(
        &mut self,
        mesh: &Mesh,
        flow: &mut Flow,
        dem: &Dem,
        alpha: Option<&[f64]>,
        dt: f64,
    ) {
        if self.settings.forcing != ForcingKind::Implicit {
            return;
        }
        let p = &dem.particles;
        let vf = &self.vf;
        let owner = |c: usize| {
            let i = vf.owner_particle[c];
            (i != u32::MAX).then_some(i as usize)
        };
        let mut b = flow.body_forcing.take().unwrap_or_default();
        let rho = |c: usize| flow.density(c);
        // Interface cells of particle `i` at the contact line (within a cell of its
        // waterline), or holding the other phase than the surroundings at their height
        // (a collar or coat it would drag along). A trace of the other phase away from
        // the waterline stays forced: freed, it would take the cell out of the particle.
        let up = -crate::mesh::Vec3::from(flow.settings.gravity)
            .try_normalize(0.0)
            .unwrap_or_default();
        let immersion = self.immersion.as_ref().map(|(_, im)| im);
        let wetting = self.wetting.is_some();
        let free_fluid = |i: usize, c: usize| {
            let Some(a) = alpha else { return false };
            let a = a[c];
            let cut = a > CONTACT_LINE_EPSILON && a < 1.0 - CONTACT_LINE_EPSILON;
            // With the contact angle the interface inside is the extension's, wherever
            // the contact line is: its cut cells outside the particle are free.
            if wetting {
                return cut && vf.eps[c] >= 0.5;
            }
            let h = mesh.cell_volume[c].cbrt();
            let z = (mesh.cell_centre[c] - p.x[i]).dot(&up);
            let Some((below, above_waterline)) = immersion
                .and_then(|im| Some((im.liquid_fraction(i, z, h)?, z - im.waterline.get(i)?.1)))
            else {
                return cut;
            };
            (cut && above_waterline.abs() <= h) || (a - below).abs() > 0.5
        };
        self.forcing.build(
            &mut b,
            mesh,
            vf.touched(),
            &owner,
            &p.x,
            &p.v,
            &p.w,
            &p.radius,
            &rho,
            &free_fluid,
            dt,
        );
        // The fixed bodies' cells inside them, held at rest.
        let inside: Vec<usize> = self
            .body_cover
            .iter()
            .filter(|&&(c, _, j)| {
                self.bodies[j as usize].shape.distance(&mesh.cell_centre[c]) < 0.0
            })
            .map(|&(c, _, _)| c)
            .collect();
        self.forcing.add_fixed(&mut b, &inside, &rho, dt);
        flow.body_forcing = Some(b);
    }

    /// After the flow step: the particle velocities imposed and the flux corrected
    /// (Eqs. 42–45), the fluid force and torque (Eqs. 16, 18) added to the particles'
    /// external load, and the virtual mass of the added-mass stabilisation. `step` is
    /// the step's number (messages). Collective.
    pub fn correct(
        &mut self,
        mesh: &Mesh,
        flow: &mut Flow,
        dem: &mut Dem,
        dt: f64,
        step: usize,
        timers: &mut crate::timers::Timers,
    ) -> Result<ProjectionReport, CouplingError> {
        let p = &dem.particles;
        let (x, v, w) = (p.x.clone(), p.v.clone(), p.w.clone());
        let rigid = |i: usize, at: &Vec3| v[i] + w[i].cross(&(at - x[i]));
        let targets = flow
            .body_forcing
            .as_ref()
            .map(|b| self.forcing.targets(b, mesh, &flow.u.values));
        let pr = {
            let _t = timers.scope("coupling correction");
            self.projection
                .correct(mesh, flow, &self.vf, &rigid, targets.as_deref(), dt, step)?
        };
        self.stats.phi_r_iterations += pr.iterations as i64;
        flow.set_continuity(pr.continuity, "coupling correction");
        let displaced = self.displaced_masses(dem);
        let (force, torque) = {
            let _t = timers.scope("fluid force");
            match &targets {
                Some(t) => forced_cell_forces(
                    mesh,
                    flow,
                    t,
                    &x,
                    &dem.particles.radius,
                    displaced.as_deref(),
                ),
                None => fluid_forces(mesh, flow, &self.vf, &x),
            }
        };
        if self.settings.virtual_mass > 0.0 {
            self.set_virtual_mass(mesh, flow, dem, dt, step);
        }
        // [capillary] The capillary load of the virtual interface (Eqs. 36-41).
        let mut force = force;
        let mut torque = torque;
        if let Some(w) = &self.wetting {
            for k in 0..force.len() {
                if let Some((f, t)) = w.load(dem.particles.id[k]) {
                    force[k] += f;
                    torque[k] += t;
                }
            }
        }
        let p = &mut dem.particles;
        for k in 0..p.len() {
            p.f_ext[k] += force[k];
            p.t_ext[k] += torque[k];
        }
        self.fluid_force.clear();
        self.fluid_force
            .extend(p.id.iter().copied().zip(force.iter().copied()));
        dem.invalidate();
        self.last = Some(pr);
        Ok(pr)
    }

    /// Virtual mass of each particle for the added-mass stabilisation
    /// ([`Dem::set_virtual_mass`]): $m_v = C_v\,\rho_f\,(V_{forced} + 4\pi R^2\sqrt{\nu\Delta t})$,
    /// an estimate of the mass $M$ the explicit fluid force answers a velocity change with
    /// one step late — the fluid held rigid in the particle's forced cells (larger than the
    /// sphere by about a cell) plus the viscous layer that one step drags along. Measured in
    /// the settling-stability case (d = 2 mm, μ = 0.5 Pa s, 8 cells per diameter, Δt = 2e-4 s):
    /// $M/\rho_f V_p$ lies between 2.5 and 3 (unstable with $m_v = \rho_f V_p$ at
    /// $\rho_p/\rho_f = 0.5$, stable at 1.01), and this estimate gives 2.74; with it the
    /// sphere settles (or rises) without oscillation from $\rho_p/\rho_f$ = 0.1 to 3. Without
    /// forcing (`forcing = "paper"`) the sphere's volume stands for the forced region. At the
    /// first step it also states the added-mass limit of an adaptive step (module doc).
    /// Collective.
    fn set_virtual_mass(&mut self, mesh: &Mesh, flow: &Flow, dem: &mut Dem, dt: f64, step: usize) {
        use mpi::collective::SystemOperation;
        use mpi::traits::CommunicatorCollectives;
        let settings = &flow.settings;
        let radius = &dem.particles.radius;
        let sphere = |r: f64| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let volume = match flow.body_forcing.as_ref() {
            Some(b) => {
                let local = self.forcing.forced_volume(b, mesh, radius.len());
                let mut total = vec![0.0; radius.len()];
                mesh.comm
                    .all_reduce_into(&local[..], &mut total[..], SystemOperation::sum());
                total
            }
            None => radius.iter().map(|&r| sphere(r)).collect(),
        };
        let nu = settings.viscosity / settings.density;
        let coefficient = self.settings.virtual_mass;
        let m_v: Vec<f64> = if flow.has_mixture() {
            // Two phases: the mass of the fluid held rigid, cell by cell, and the layer
            // of the fluid around the particle (the mean density of its cells; the
            // liquid's viscosity, the larger drag).
            let rho: Vec<f64> = match self.displaced_masses(dem) {
                Some(m) => m.iter().zip(radius).map(|(m, &r)| m / sphere(r)).collect(),
                None => vec![settings.density; radius.len()],
            };
            let held = self.held_mass(mesh, flow, radius.len());
            radius
                .iter()
                .zip(&volume)
                .zip(held.iter().zip(&rho))
                .map(|((&r, &v), (&m, &rho))| {
                    let layer = 4.0 * std::f64::consts::PI * r * r * (nu * dt).sqrt();
                    let rigid = if v > sphere(r) {
                        m.max(rho * sphere(r))
                    } else {
                        rho * sphere(r)
                    };
                    coefficient * (rigid + rho * layer)
                })
                .collect()
        } else {
            radius
                .iter()
                .zip(&volume)
                .map(|(&r, &v)| {
                    let layer = 4.0 * std::f64::consts::PI * r * r * (nu * dt).sqrt();
                    coefficient * settings.density * (v.max(sphere(r)) + layer)
                })
                .collect()
        };
        dem.set_virtual_mass(&m_v);
        if step != 1 || m_v.is_empty() {
            return;
        }
        let rank = mesh.rank();
        if let Some(w) = dt_warning(dem, settings.viscosity, dt, 0.25) {
            crate::log0!(rank, "meniscus: WARNING: {w}");
        }
        let p = &dem.particles;
        let (limit, share) = (0..p.len())
            .map(|k| {
                let share = 0.25 * (2.0 * self.h_p / p.radius[k]).min(1.0);
                let tau = (p.mass[k] + p.virtual_mass[k])
                    / (6.0 * std::f64::consts::PI * settings.viscosity * p.radius[k]);
                (share * tau, share)
            })
            .fold((f64::INFINITY, 0.0), |a, b| if b.0 < a.0 { b } else { a });
        if settings.max_courant.is_some() && limit < settings.max_dt {
            crate::log0!(
                rank,
                "meniscus: adaptive CFD dt capped at {limit:.3e} s = {share:.3} (m + m_v)/(6 pi mu R) (explicit fluid force)"
            );
            self.added_mass_cap = Some(limit);
        }
        let ratio = m_v[0] / (settings.density * sphere(p.radius[0]));
        crate::log0!(
            rank,
            "meniscus: added-mass stabilisation: virtual mass of particle {} = {ratio:.3} rho_f V_p (C_v = {})",
            p.id[0],
            coefficient
        );
    }

    /// Mass of the fluid each particle's forced cells hold rigid [kg] (a two-phase flow;
    /// each cell's own density). Collective.
    fn held_mass(&self, mesh: &Mesh, flow: &Flow, n: usize) -> Vec<f64> {
        use mpi::collective::SystemOperation;
        use mpi::traits::CommunicatorCollectives;
        let mut local = vec![0.0; n];
        if let Some(b) = flow.body_forcing.as_ref() {
            for (k, &c) in b.cells.iter().enumerate() {
                let i = self.forcing.particle[k];
                if i != forcing::FIXED {
                    local[i as usize] += flow.density(c) * mesh.cell_volume[c];
                }
            }
        }
        let mut total = vec![0.0; n];
        mesh.comm
            .all_reduce_into(&local[..], &mut total[..], SystemOperation::sum());
        total
    }

    /// The void fraction of the particles' current positions (after the DEM sub-steps).
    /// Collective.
    pub fn update_void_fraction(&mut self, mesh: &Mesh, dem: &Dem) -> Result<(), CouplingError> {
        void_fraction(
            mesh,
            &self.index,
            &dem.particles.x,
            &dem.particles.radius,
            &mut self.vf,
        )
        .map_err(|e| CouplingError::Input(format!("void fraction: {e}")))?;
        self.vf.add_bodies(&self.body_cover);
        self.vf.exchange_ghosts(mesh);
        Ok(())
    }

    /// DEM sub-steps per CFD step, if the case fixes them (`[coupling] interval`).
    pub fn interval(&self) -> Option<u64> {
        self.settings.interval
    }

    /// The fluid force of the last step on particle `id` [N].
    pub fn fluid_force(&self, id: u64) -> Option<Vec3> {
        self.fluid_force
            .iter()
            .find(|(i, _)| *i == id)
            .map(|(_, f)| *f)
    }
}

impl Effect for ResolvedCoupling {
    fn name(&self) -> &'static str {
        "resolved coupling"
    }

    /// The added-mass limit of an adaptive step (module doc), once known, and the
    /// capillary spring's ([`Wetting`]).
    fn dt_limit(&self, _mesh: Option<&Mesh>, _last_dt: f64) -> Option<DtLimit> {
        let added_mass = self.added_mass_cap.map(|dt| DtLimit {
            dt,
            name: "added mass",
        });
        let spring = self
            .wetting
            .as_ref()
            .and_then(|w| w.dt_limit)
            .map(|dt| DtLimit {
                dt,
                name: "capillary spring",
            });
        match (added_mass, spring) {
            (Some(a), Some(b)) => Some(if b.dt < a.dt { b } else { a }),
            (a, b) => a.or(b),
        }
    }

    fn metrics(&self, _mesh: Option<&Mesh>, _t: f64, m: &mut Metrics) {
        m.insert(
            "phi_r_iterations".into(),
            self.stats.phi_r_iterations as f64,
        );
        if let Some(w) = &self.wetting {
            let s = &w.stats;
            m.insert("wetting_extensions".into(), s.steps as f64);
            m.insert("wetting_skipped_steps".into(), s.skipped as f64);
            if s.steps > 0 {
                m.insert(
                    "wetting_mean_iterations".into(),
                    s.iterations as f64 / s.steps as f64,
                );
            }
            m.insert("wetting_max_iterations".into(), s.max_iterations as f64);
            m.insert("wetting_unconverged_steps".into(), s.unconverged as f64);
            m.insert("wetting_unconverged_change".into(), s.unconverged_change);
            // The fluid's liquid volume after an extension less before, largest, relative.
            m.insert("wetting_volume_error".into(), s.max_volume_error);
            if let Some(dt) = w.dt_limit {
                m.insert("capillary_spring_dt".into(), dt);
            }
            if let Some((_, f, t)) = w.force.first() {
                for (k, axis) in ["x", "y", "z"].iter().enumerate() {
                    m.insert(format!("capillary_force_{axis}"), f[k]);
                    m.insert(format!("capillary_torque_{axis}"), t[k]);
                }
            }
            if let Some(&l) = w.line_length.first() {
                m.insert("contact_line_length".into(), l);
            }
        }
        if let Some((_, im)) = &self.immersion {
            // The fluid's liquid volume the liquid set inside the particles changed and
            // the correction could not put back, largest per step, relative.
            m.insert("immersion_volume_residual".into(), im.max_residual);
            // The liquid outside the particles (the transport conserves the liquid
            // volume with what the particles hold, `volume_drift`).
            if let Some((v0, v)) = im.fluid_liquid.filter(|v| v.0 > 0.0) {
                m.insert("fluid_liquid_volume_drift".into(), (v - v0).abs() / v0);
            }
        }
    }

    fn output(&self, mesh: &Mesh, fields: &mut OutputFields) {
        fields.scalar("voidfraction", self.vf.eps[..mesh.n_owned].to_vec());
    }
}
