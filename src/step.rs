//! The time step: the only place that orders the stages of a coupled step (ROADMAP,
//! paper Fig. 5). Every bracketed stage exists only when the case enables its effect;
//! what is off is `None` in [`Effects`] and costs nothing.
//!
//! ```text
//! choose dt          the smallest of the effects' limits (Courant, capillary Eqs. 47–49,
//!                    added mass, the DEM step Eq. 46), the 20 % growth limit, max_dt,
//!                    and landing on the next output time (choose_dt)
//! [particles]        clear the external load: the effects below add their parts
//! [prescribed]       the face flux of the prescribed velocity at the middle of the step
//! [evaporation]      (constant flux) the liquid's own flux: phi^n less the expansion
//!                    of the last step, phi_l = phi^n + grad psi . S with lap psi = -s
//! [free surface]     alpha moved with the face flux of the last step (phi^n, or phi_l)
//! [evaporation]      the interface's liquid evaporated (Eqs. 4, 30) and the divergence
//!                    source s = eps_f mdot (1/rho_g - 1/rho_l) of this step (Eq. 1)
//! [coupling]         (two phases) the waterline around each particle: the liquid
//!                    fraction inside it (the fluid's liquid volume kept, Eqs. 28-32)
//!                    and the fluid it displaces; (capillary) that fraction extended
//!                    at the particle's contact angle (Eqs. 19-33)
//! [free surface]     the mixture's density, viscosity and mass flux handed to the flow
//! [surface tension]  curvature and the balanced surface-tension face force
//! [coupling]         (capillary) the virtual interface's face force inside the
//!                    particles taken out of the flow: their capillary load (Eqs. 36-41)
//! [coupling]         the particles' rigid motion as the flow's implicit forcing
//! flow               momentum predictor, pressure correctors (PIMPLE)
//! [evaporation]      (verification) the gas velocity against the exact law
//! [coupling]         correction Poisson (Eq. 42), U = U~ - grad phi_r (43),
//!                    p = p^ + rho phi_r / dt (45); fluid force and torque (Eqs. 16, 18)
//!                    added to the particles' load
//! [particles]        DEM: i_c sub-steps (Eq. 50) with the load held, or one DEM step
//!                    without a flow
//! [coupling]         void fraction of the new positions
//! checks             each effect's (continuity, bounds of alpha, finite particles)
//! ```
//!
//! Adding an effect: its module implements [`crate::effect::Effect`] and its stages;
//! here it gets a field of [`Effects`], its place in [`advance`], and its entries in
//! [`Effects::each`] and [`Snapshot`].

use mpi::topology::SimpleCommunicator;

use crate::case::Case;
use crate::coupling::resolved::ProjectionReport;
use crate::coupling::ResolvedCoupling;
use crate::diagnosis::Violation;
use crate::effect::{DtLimit, Effect, Metrics, OutputFields, StepInfo};
use crate::error::SimError;
use crate::evaporation::Evaporation;
use crate::flow::{Flow, FlowSnapshot};
use crate::interface::free_surface::FreeSurface;
use crate::interface::kinematic::PrescribedFlow;
use crate::mesh::Mesh;
use crate::particles::dem::DemState;
use crate::particles::scene::Particles;
use crate::surface_tension::SurfaceTension;
use crate::timers::Timers;

pub use crate::case::TimeLimits;

/// The particles the interface meets at their contact angle, for the curvature (none
/// without capillary coupling).
fn contact_solids(
    coupling: Option<&ResolvedCoupling>,
    particles: Option<&Particles>,
) -> Vec<crate::interface::embedded::Solid> {
    match (coupling, particles) {
        (Some(c), Some(p)) => c.contact_solids(&p.dem),
        _ => Vec::new(),
    }
}

/// The step limits of a run (`[time]`, or the DEM's own step without a flow).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeControl {
    /// End time [s].
    pub end_time: f64,
    /// The fixed (or first) step [s].
    pub dt: f64,
    /// The step adapts (`max_courant` given): the effects' limits apply.
    pub adaptive: bool,
    /// Largest adapted step [s].
    pub max_dt: f64,
    /// Output every this much simulated time [s] (`None`: only the end).
    pub write_interval: Option<f64>,
}

/// The step chosen by [`choose_dt`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepSize {
    /// The step to take.
    pub dt: f64,
    /// Why it has that size (for the log).
    pub why: &'static str,
    /// The limit that set `target` (the reason before landing on an output time).
    pub limit: &'static str,
    /// The step the limits allow before landing on the output time: the `last_dt` of the
    /// next call (so that landing does not hold back the growth).
    pub target: f64,
}

/// The next step: fixed, or (adaptive) the smallest of the effects' `limits`, 1.2 times
/// `last_dt` and `max_dt`; then spread so as to land exactly on the next output time or
/// the end (`until` is the time left to it). A fixed step ignores the limits (the
/// effects warn at setup when it exceeds theirs).
pub fn choose_dt(time: &TimeControl, limits: &[DtLimit], last_dt: f64, until: f64) -> StepSize {
    let (dt, mut why): (f64, &'static str) = if !time.adaptive {
        (time.dt, "fixed")
    } else {
        let mut pick = (f64::INFINITY, "courant");
        for l in limits {
            if l.dt < pick.0 {
                pick = (l.dt, l.name);
            }
        }
        let grown = 1.2 * last_dt;
        if grown < pick.0 {
            pick = (grown, "growth limit");
        }
        if time.max_dt < pick.0 {
            pick = (time.max_dt, "max_dt");
        }
        pick
    };
    // Land exactly on the next output time or the end, spreading the time left evenly
    // over the steps it needs: a sliver of a step after full ones kicks a resolved
    // particle (the fluid held in its cells answers the previous step's acceleration
    // over the new, short step: a force x dt_prev / dt).
    let spread = land(dt, until);
    let limit = why;
    if (spread - dt).abs() > 1e-9 * dt {
        why = "output time";
    }
    StepSize {
        dt: spread,
        why,
        limit,
        target: dt,
    }
}

/// The step that reaches `until` in equal steps no longer than `dt` (to 1e-9).
fn land(dt: f64, until: f64) -> f64 {
    until / (until / dt * (1.0 - 1e-9)).ceil().max(1.0)
}

/// Everything a step advances: the effects the case enabled (`None`: off).
pub struct Effects {
    /// Incompressible (two-phase) flow.
    pub flow: Option<Flow>,
    /// A prescribed velocity in place of the flow.
    pub prescribed: Option<PrescribedFlow>,
    /// The liquid fraction and the mixture.
    pub free_surface: Option<FreeSurface>,
    /// Surface tension.
    pub tension: Option<SurfaceTension>,
    /// Evaporation at the interface.
    pub evaporation: Option<Evaporation>,
    /// The DEM particles.
    pub particles: Option<Particles>,
    /// The resolved coupling of flow and particles.
    pub coupling: Option<ResolvedCoupling>,
}

/// What one step did.
#[derive(Debug, Clone, Default)]
pub struct StepReport {
    /// Largest Courant number of the transports (flow, interface).
    pub courant: f64,
    /// The flow step's figures.
    pub flow: Option<crate::flow::StepReport>,
    /// The coupling correction's figures.
    pub correction: Option<ProjectionReport>,
    /// Liquid volume change of the step, relative to the initial volume.
    pub volume_change: Option<f64>,
    /// DEM steps taken.
    pub dem_steps: u64,
    /// What setting the liquid inside the particles changed (two phases).
    pub immersion: Option<crate::coupling::immersion::ImmersionReport>,
}

/// The last good state: what a step changes, saved before it.
#[derive(Debug, Default)]
pub struct Snapshot {
    /// Time [s].
    pub time: f64,
    flow: Option<FlowSnapshot>,
    alpha: Option<Vec<f64>>,
    particles: Option<DemState>,
    /// A state was saved.
    pub valid: bool,
}

impl Effects {
    /// Builds the effects the case enables, in dependency order (the free surface on
    /// the flow's conditions, surface tension on both, the coupling on flow and
    /// particles). `mesh` is the distributed mesh (`None` for a particle-only run), `raw`
    /// the mesh file as read (for walls made of patches). Collective.
    pub fn build(
        case: &Case,
        mesh: Option<&Mesh>,
        raw: Option<&crate::mesh::raw::RawMesh>,
        comm: &SimpleCommunicator,
        timers: &mut Timers,
    ) -> Result<Effects, SimError> {
        let _t = timers.scope("setup");
        let mut flow = match (mesh, case.flow.is_some()) {
            (Some(mesh), true) => Some(Flow::new(mesh, case)?),
            _ => None,
        };
        let prescribed = mesh.and_then(|m| PrescribedFlow::from_case(m, case));
        let free_surface = match mesh {
            Some(m) => FreeSurface::from_case(m, case, flow.as_ref())?,
            None => None,
        };
        let tension = match (mesh, flow.as_mut(), &free_surface) {
            (Some(m), Some(flow), Some(fs)) => SurfaceTension::from_case(m, case, flow, fs)?,
            _ => None,
        };
        let evaporation = match (mesh, &flow, &free_surface) {
            (Some(m), Some(flow), Some(fs)) => Evaporation::from_case(m, case, flow, fs)?,
            _ => None,
        };
        let mut particles = Particles::from_case(case, raw, comm, flow.is_some())?;
        let coupling = match (mesh, &flow, particles.as_mut()) {
            (Some(m), Some(flow), Some(p)) => {
                ResolvedCoupling::from_case(m, case, flow, &mut p.dem, &p.inserted)?
            }
            _ => None,
        };
        Ok(Effects {
            flow,
            prescribed,
            free_surface,
            tension,
            evaporation,
            particles,
            coupling,
        })
    }

    /// Before the first step: the mixture of the initial liquid fraction (the first
    /// step's old density and the pressure's hydrostatic part; its mass flux is replaced
    /// by the first step's), the surface-tension force of the initial interface, the
    /// forces of the inserted particles. Collective.
    pub fn start(&mut self, mesh: Option<&Mesh>) -> Result<(), SimError> {
        if let (Some(mesh), Some(fs), Some(flow)) =
            (mesh, self.free_surface.as_mut(), self.flow.as_mut())
        {
            let immersed = match (self.coupling.as_mut(), self.particles.as_ref()) {
                (Some(c), Some(p)) => {
                    let g = crate::mesh::Vec3::from(flow.settings.gravity);
                    c.immerse(mesh, g, fs, &p.dem);
                    true
                }
                _ => false,
            };
            let phi = flow.phi.clone();
            let none = vec![0.0; mesh.n_faces()];
            fs.update_mixture(mesh, flow, &phi, &none);
            if let Some(st) = self.tension.as_mut() {
                let solids = contact_solids(self.coupling.as_ref(), self.particles.as_ref());
                st.update(mesh, fs, flow, &solids);
                if let (Some(c), Some(p)) = (self.coupling.as_mut(), self.particles.as_ref()) {
                    c.take_capillary(mesh, flow, &fs.alpha, &p.dem, &st.reaction);
                }
            }
            // Forced cells cannot find the hydrostatic pressure of the first step by
            // themselves (Flow::settle_hydrostatic).
            if immersed {
                flow.settle_hydrostatic(mesh)?;
            }
        }
        if let Some(p) = self.particles.as_mut() {
            p.start()?;
        }
        Ok(())
    }

    /// The effects that are on, for the uniform parts of the contract.
    pub fn each(&self) -> Vec<&dyn Effect> {
        let mut v: Vec<&dyn Effect> = Vec::new();
        if let Some(e) = &self.flow {
            v.push(e);
        }
        if let Some(e) = &self.prescribed {
            v.push(e);
        }
        if let Some(e) = &self.free_surface {
            v.push(e);
        }
        if let Some(e) = &self.tension {
            v.push(e);
        }
        if let Some(e) = &self.evaporation {
            v.push(e);
        }
        if let Some(e) = &self.coupling {
            v.push(e);
        }
        if let Some(e) = &self.particles {
            v.push(e);
        }
        v
    }

    fn each_mut(&mut self) -> Vec<&mut dyn Effect> {
        let mut v: Vec<&mut dyn Effect> = Vec::new();
        if let Some(e) = &mut self.flow {
            v.push(e);
        }
        if let Some(e) = &mut self.prescribed {
            v.push(e);
        }
        if let Some(e) = &mut self.free_surface {
            v.push(e);
        }
        if let Some(e) = &mut self.tension {
            v.push(e);
        }
        if let Some(e) = &mut self.evaporation {
            v.push(e);
        }
        if let Some(e) = &mut self.coupling {
            v.push(e);
        }
        if let Some(e) = &mut self.particles {
            v.push(e);
        }
        v
    }

    /// Names of the effects that are on.
    pub fn names(&self) -> Vec<&'static str> {
        self.each().iter().map(|e| e.name()).collect()
    }

    /// Every effect's limit on the next step after one of `last_dt`.
    pub fn dt_limits(&self, mesh: Option<&Mesh>, last_dt: f64) -> Vec<DtLimit> {
        self.each()
            .iter()
            .filter_map(|e| e.dt_limit(mesh, last_dt))
            .collect()
    }

    /// Every effect's checks after a step (collective).
    pub fn check(&mut self, mesh: Option<&Mesh>, at: &StepInfo) -> Result<(), Violation> {
        for e in self.each_mut() {
            e.check(mesh, at)?;
        }
        Ok(())
    }

    /// Every effect's metrics at the end of a run at time `t` (collective).
    pub fn metrics(&self, mesh: Option<&Mesh>, t: f64, metrics: &mut Metrics) {
        for e in self.each() {
            e.metrics(mesh, t, metrics);
        }
    }

    /// Every effect's cell fields for an output level.
    pub fn output(&self, mesh: &Mesh) -> OutputFields {
        let mut fields = OutputFields::default();
        for e in self.each() {
            e.output(mesh, &mut fields);
        }
        fields
    }

    /// Saves what a step changes (at `time`) into `s`, its buffers reused.
    pub fn snapshot(&self, time: f64, s: &mut Snapshot) {
        s.time = time;
        if let Some(flow) = &self.flow {
            flow.snapshot(s.flow.get_or_insert_with(FlowSnapshot::default));
        }
        if let Some(fs) = &self.free_surface {
            fs.snapshot(s.alpha.get_or_insert_with(Vec::new));
        }
        if let Some(p) = &self.particles {
            p.snapshot(s.particles.get_or_insert_with(DemState::default));
        }
        s.valid = true;
    }

    /// Puts back the state of a [`Snapshot`] (to write it after a failed step).
    pub fn restore(&mut self, mesh: Option<&Mesh>, s: &Snapshot) {
        if let (Some(mesh), Some(flow), Some(from)) = (mesh, self.flow.as_mut(), &s.flow) {
            flow.restore(mesh, from);
        }
        if let (Some(mesh), Some(fs), Some(from)) = (mesh, self.free_surface.as_mut(), &s.alpha) {
            fs.restore(mesh, from);
        }
        if let (Some(p), Some(from)) = (self.particles.as_mut(), &s.particles) {
            p.restore(from);
        }
    }
}

/// One step of size `dt` from time `t`; `step` is its number (from 1). The stage order
/// is the module doc's. Collective.
pub fn advance(
    mesh: Option<&Mesh>,
    fx: &mut Effects,
    t: f64,
    dt: f64,
    step: usize,
    timers: &mut Timers,
) -> Result<StepReport, SimError> {
    let mut report = StepReport::default();
    // [particles] The load of this step starts from zero; each effect adds its part.
    if let Some(p) = fx.particles.as_mut() {
        if p.coupled {
            p.clear_load();
        }
    }
    if let Some(mesh) = mesh {
        // [prescribed] / [free surface] The interface moves with the face flux of the
        // last step (the flow's phi^n, or the prescribed flux of this step).
        if let Some(fs) = fx.free_surface.as_mut() {
            if let Some(pf) = fx.prescribed.as_mut() {
                let phi = pf.advance(mesh, t, dt);
                let _t = timers.scope("advection");
                fs.advect(mesh, phi, dt);
            } else if let Some(flow) = fx.flow.as_mut() {
                // The flux is lent out while the mixture is handed over (no copy).
                let phi = std::mem::take(&mut flow.phi);
                // [evaporation] The liquid moves without the gas's expansion.
                let liquid_phi = match fx.evaporation.as_mut() {
                    Some(e) => {
                        let _t = timers.scope("evaporation");
                        e.liquid_flux(mesh, flow, &phi, step)?
                    }
                    None => None,
                };
                let liquid_flux = {
                    let _t = timers.scope("interface advection");
                    fs.advect(mesh, liquid_phi.as_deref().unwrap_or(&phi), dt)
                };
                // [evaporation] The interface loses its liquid; the step's source.
                if let Some(e) = fx.evaporation.as_mut() {
                    let _t = timers.scope("evaporation");
                    let eps = fx.coupling.as_ref().map(|c| &c.vf.eps[..]);
                    e.evaporate(mesh, fs, flow, &phi, eps, dt, step)?;
                }
                // [coupling] The waterline around the particles, the liquid inside them.
                if let (Some(c), Some(p)) = (fx.coupling.as_mut(), fx.particles.as_ref()) {
                    let _t = timers.scope("immersion");
                    let g = crate::mesh::Vec3::from(flow.settings.gravity);
                    report.immersion = c.immerse(mesh, g, fs, &p.dem);
                }
                {
                    let _t = timers.scope("interface mixture and curvature");
                    fs.update_mixture(mesh, flow, &phi, &liquid_flux);
                    // [surface tension] The force of the new interface.
                    if let Some(st) = fx.tension.as_mut() {
                        let solids = contact_solids(fx.coupling.as_ref(), fx.particles.as_ref());
                        st.update(mesh, fs, flow, &solids);
                        // [coupling] (capillary) The virtual interface inside the
                        // particles: its force the particles' capillary load.
                        if let (Some(c), Some(p)) = (fx.coupling.as_mut(), fx.particles.as_ref()) {
                            c.take_capillary(mesh, flow, &fs.alpha, &p.dem, &st.reaction);
                        }
                    }
                }
                flow.phi = phi;
            }
            if let Some(a) = &fs.last {
                report.courant = report.courant.max(a.courant);
                report.volume_change = Some(fs.volume_change(a));
            }
        }
        if let Some(flow) = fx.flow.as_mut() {
            // [coupling] The particles' rigid motion held by the flow step itself.
            if let (Some(c), Some(p)) = (fx.coupling.as_mut(), fx.particles.as_ref()) {
                let alpha = fx.free_surface.as_ref().map(|fs| &fs.alpha.values[..]);
                c.force_flow(mesh, flow, &p.dem, alpha, dt);
            }
            // Flow: momentum and pressure.
            let r = flow.step(mesh, dt, timers)?;
            report.courant = report.courant.max(r.courant);
            report.flow = Some(r);
            // [evaporation] (verification) The gas velocity against the exact law.
            if let (Some(e), Some(fs)) = (fx.evaporation.as_mut(), fx.free_surface.as_ref()) {
                e.observe(mesh, flow, fs, t + dt);
            }
            // [coupling] Correction, fluid force and torque onto the particles.
            if let (Some(c), Some(p)) = (fx.coupling.as_mut(), fx.particles.as_mut()) {
                report.correction = Some(c.correct(mesh, flow, &mut p.dem, dt, step, timers)?);
            }
        }
    }
    // [particles] DEM sub-steps with the load held, or one DEM step alone.
    if let Some(p) = fx.particles.as_mut() {
        let _t = timers.scope("dem");
        if p.coupled {
            let interval = fx.coupling.as_ref().and_then(|c| c.interval());
            report.dem_steps = p.advance_coupled(dt, interval)?;
            p.check_finite()?;
        } else {
            p.advance()?;
            report.dem_steps = 1;
        }
    }
    // [coupling] The void fraction of the new positions.
    if let (Some(mesh), Some(c), Some(p)) = (mesh, fx.coupling.as_mut(), fx.particles.as_ref()) {
        let _t = timers.scope("void fraction");
        c.update_void_fraction(mesh, &p.dem)?;
    }
    fx.check(
        mesh,
        &StepInfo {
            step,
            time: t + dt,
            dt,
        },
    )?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::land;

    #[test]
    fn the_time_left_is_spread_evenly() {
        // A whole number of steps: unchanged (round-off tolerated).
        assert!((land(0.1, 0.3) - 0.1).abs() < 1e-15);
        assert!((land(0.1, 0.3 * (1.0 + 1e-12)) - 0.1).abs() < 1e-12);
        // 2.05 steps left: three steps of 0.0683, not two full ones and a sliver of 0.005.
        assert!((land(0.1, 0.205) - 0.205 / 3.0).abs() < 1e-15);
        // Less than one step left: land on it.
        assert_eq!(land(0.1, 0.04), 0.04);
        // Consecutive steps never differ by more than (n + 1) / n.
        let (dt, mut left, mut last) = (0.37, 5.0, f64::NAN);
        while left > 1e-12 {
            let s = land(dt, left);
            assert!(
                s <= dt && (last.is_nan() || (s - last).abs() < 1e-12),
                "{s} after {last}"
            );
            last = s;
            left -= s;
        }
    }
}
