//! The free surface as an effect of the time step (paper section 2, Eqs. 1–2 with $\rho$
//! and $\mu$ from the liquid fraction): the liquid volume fraction $\alpha$ transported by
//! the face flux of the flow, or of a prescribed velocity ([`super::vof`]), and the
//! mixture
//! $$ \rho = \alpha\rho_l + (1-\alpha)\rho_g,\qquad \mu = \alpha\mu_l + (1-\alpha)\mu_g $$
//! (with $\alpha$ limited to $[0, 1]$ for the properties, as interFoam does), with the mass
//! flux of the step from the same liquid flux that moved $\alpha$,
//! $(\rho\phi)_f = \rho_g\phi_f + (\rho_l-\rho_g)F_f$, so that mass and momentum are
//! convected consistently ([`crate::flow::Mixture`]). The stage order is in
//! [`crate::step`]: the interface moves with $\phi^n$, then the flow with the new density.
//!
//! Checks after every step: $\alpha$ finite, and within $[-\delta, 1 + \delta]$ with
//! $\delta$ = [`BOUND_TOLERANCE`] (the transport is bounded up to the divergence error of
//! the flux, about 1e-9 in the validations; a larger excursion means the flux was not
//! divergence free or the step too long). Metrics: the bounds of $\alpha$ over the run,
//! the largest liquid volume change per step (against what left through the boundary),
//! the drift of the liquid volume.

use super::vof::{liquid_volume, AdvectionReport, VofAdvection};
use super::InterfaceError;
use crate::case::Case;
use crate::diagnosis::{CellRef, Location, Violation};
use crate::effect::{Effect, Metrics, OutputFields, StepInfo};
use crate::fields::{BoundaryCondition, ScalarField};
use crate::flow::Flow;
use crate::mesh::Mesh;

/// Largest excursion of $\alpha$ outside $[0, 1]$ a step may leave.
pub const BOUND_TOLERANCE: f64 = 1e-6;

/// The two phases' properties.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phases {
    /// Liquid density [kg/m³].
    pub rho_l: f64,
    /// Gas density [kg/m³].
    pub rho_g: f64,
    /// Liquid viscosity [Pa s].
    pub mu_l: f64,
    /// Gas viscosity [Pa s].
    pub mu_g: f64,
}

impl Phases {
    /// Density of liquid fraction `a` (limited to [0, 1]) [kg/m³].
    pub fn density(&self, a: f64) -> f64 {
        self.rho_g + (self.rho_l - self.rho_g) * limited(a)
    }

    /// Viscosity of liquid fraction `a` (limited to [0, 1]) [Pa s].
    pub fn viscosity(&self, a: f64) -> f64 {
        self.mu_g + (self.mu_l - self.mu_g) * limited(a)
    }
}

/// Figures of the run so far.
#[derive(Debug, Clone, Copy)]
pub struct FreeSurfaceStats {
    /// Liquid volume at the start [m³].
    pub initial_volume: f64,
    /// Smallest $\alpha$ after a step.
    pub min: f64,
    /// Largest $\alpha$ after a step.
    pub max: f64,
    /// Largest $|V^{n+1} - V^n + \text{outflow}|/V^0$.
    pub max_volume_change: f64,
    /// Largest interface Courant number.
    pub max_courant: f64,
    /// Liquid volume taken out by sinks (evaporation) [m³].
    pub removed_volume: f64,
}

/// The interface: $\alpha$, its transport and the two phases.
pub struct FreeSurface {
    /// Liquid volume fraction (local cells, boundary values).
    pub alpha: ScalarField,
    /// Its transport.
    pub scheme: VofAdvection,
    /// Phase properties (`None` for a prescribed velocity: no flow to hand them to).
    pub phases: Option<Phases>,
    /// The last step's transport figures.
    pub last: Option<AdvectionReport>,
    /// Figures of the run.
    pub stats: FreeSurfaceStats,
}

fn limited(a: f64) -> f64 {
    a.clamp(0.0, 1.0)
}

impl FreeSurface {
    /// The case's free surface, if it has one: $\alpha$ from its level set. With a flow,
    /// walls are zero-gradient and outlets (open boundaries) let only gas in (OpenFOAM's
    /// `inletOutlet` with 0); with a prescribed velocity every patch is zero-gradient.
    /// Collective.
    pub fn from_case(
        mesh: &Mesh,
        case: &Case,
        flow: Option<&Flow>,
    ) -> Result<Option<FreeSurface>, InterfaceError> {
        let Some(fs) = case.free_surface.as_ref() else {
            return Ok(None);
        };
        let bcs = match flow {
            Some(flow) => flow.bcs.scalar_conditions(),
            None => vec![BoundaryCondition::ZeroGradient; mesh.patches.len()],
        };
        let mut alpha = ScalarField::new("alpha", mesh, bcs);
        alpha.values = super::init::volume_fraction(mesh, &fs.initial, fs.initial_depth);
        alpha.update_boundary(mesh);
        let scheme = VofAdvection::new(mesh, fs.compression, fs.time_scheme)
            .map_err(InterfaceError::Input)?;
        let phases = match (flow, fs.gas) {
            (Some(flow), Some((rho_g, mu_g))) => Some(Phases {
                rho_l: flow.settings.density,
                rho_g,
                mu_l: flow.settings.viscosity,
                mu_g,
            }),
            (Some(_), None) => {
                return Err(InterfaceError::Input(
                    "no [free_surface.gas] section".into(),
                ))
            }
            (None, _) => None,
        };
        let v0 = liquid_volume(mesh, &alpha.values);
        if v0 <= 0.0 {
            return Err(InterfaceError::Input(format!(
                "{}: free_surface.initial puts no liquid in the mesh",
                case.path.display()
            )));
        }
        Ok(Some(FreeSurface {
            alpha,
            scheme,
            phases,
            last: None,
            stats: FreeSurfaceStats {
                initial_volume: v0,
                min: f64::INFINITY,
                max: f64::NEG_INFINITY,
                max_volume_change: 0.0,
                max_courant: 0.0,
                removed_volume: 0.0,
            },
        }))
    }

    /// Moves $\alpha$ with the face flux `phi` over `dt`; returns the face liquid flux.
    pub fn advect(&mut self, mesh: &Mesh, phi: &[f64], dt: f64) -> Vec<f64> {
        let (liquid_flux, report) = self.scheme.advance(mesh, &mut self.alpha, phi, dt);
        let change = self.volume_change(&report);
        let st = &mut self.stats;
        st.min = st.min.min(report.min);
        st.max = st.max.max(report.max);
        st.max_courant = st.max_courant.max(report.courant);
        st.max_volume_change = st.max_volume_change.max(change);
        self.last = Some(report);
        liquid_flux
    }

    /// $|V^{n+1} - V^n + \text{outflow}|/V^0$ of a step.
    pub fn volume_change(&self, r: &AdvectionReport) -> f64 {
        (r.volume_after - r.volume_before + r.boundary_outflow).abs() / self.stats.initial_volume
    }

    /// Hands the flow the mixture of the current $\alpha$: cell and boundary densities, the
    /// mass flux $\rho_g\phi + (\rho_l-\rho_g)F$ from the volume flux `phi` and the liquid flux
    /// `liquid_flux` of the step, and the face viscosities.
    pub fn update_mixture(&self, mesh: &Mesh, flow: &mut Flow, phi: &[f64], liquid_flux: &[f64]) {
        let Some(ph) = self.phases else { return };
        let a = &self.alpha;
        let rho: Vec<f64> = a.values.iter().map(|&x| ph.density(x)).collect();
        let rho_b: Vec<f64> = a.boundary.iter().map(|&x| ph.density(x)).collect();
        let mass: Vec<f64> = phi
            .iter()
            .zip(liquid_flux)
            .map(|(p, fl)| ph.rho_g * p + (ph.rho_l - ph.rho_g) * fl)
            .collect();
        let mu_f: Vec<f64> = (0..mesh.n_faces())
            .map(|f| {
                let af = if f < mesh.n_internal {
                    let w = mesh.weight[f];
                    w * a.values[mesh.owner[f]] + (1.0 - w) * a.values[mesh.neighbour[f]]
                } else {
                    a.boundary[f - mesh.n_internal]
                };
                ph.viscosity(af)
            })
            .collect();
        flow.set_mixture(mesh, rho, rho_b, mass, mu_f);
    }

    /// Takes the liquid volume `take[c]` [m³] out of each owned cell's fluid part (a sink:
    /// evaporation), $\alpha_c \leftarrow \alpha_c - V^{take}_c/(\epsilon_cV_c)$ with `eps` the void
    /// fraction (`None`: 1); a cell asked for all its liquid is emptied exactly. Returns
    /// the volume taken from all ranks [m³]. Collective.
    pub fn take_liquid(&mut self, mesh: &Mesh, take: &[f64], eps: Option<&[f64]>) -> f64 {
        let mut taken = 0.0;
        for (c, &v) in take.iter().enumerate().take(mesh.n_owned) {
            if v <= 0.0 {
                continue;
            }
            let e = eps.map_or(1.0, |e| e[c]);
            let a = &mut self.alpha.values[c];
            let has = e * a.max(0.0) * mesh.cell_volume[c];
            if v >= has {
                *a = 0.0;
                taken += has;
            } else {
                *a -= v / (e * mesh.cell_volume[c]);
                taken += v;
            }
        }
        self.alpha.exchange(mesh);
        self.alpha.update_boundary(mesh);
        let taken = mesh.sum(taken);
        self.stats.removed_volume += taken;
        taken
    }

    /// The liquid volume now [m³] (collective).
    pub fn liquid_volume(&self, mesh: &Mesh) -> f64 {
        liquid_volume(mesh, &self.alpha.values)
    }

    /// The part of the last good state: $\alpha$.
    pub fn snapshot(&self, into: &mut Vec<f64>) {
        into.clone_from(&self.alpha.values);
    }

    /// Puts back a [`FreeSurface::snapshot`].
    pub fn restore(&mut self, mesh: &Mesh, from: &[f64]) {
        self.alpha.values.clear();
        self.alpha.values.extend_from_slice(from);
        self.alpha.update_boundary(mesh);
    }
}

impl Effect for FreeSurface {
    fn name(&self) -> &'static str {
        "free surface"
    }

    /// $\alpha$ finite and within $[-\delta, 1 + \delta]$ ([`BOUND_TOLERANCE`]).
    fn check(&mut self, mesh: Option<&Mesh>, at: &StepInfo) -> Result<(), Violation> {
        let (Some(mesh), Some(r)) = (mesh, &self.last) else {
            return Ok(());
        };
        let finite = r.min.is_finite() && r.max.is_finite();
        let excess = if finite {
            (-r.min).max(r.max - 1.0)
        } else {
            f64::INFINITY
        };
        if excess <= BOUND_TOLERANCE {
            return Ok(());
        }
        // The worst cell: the first non-finite one, else the largest excursion.
        let a = &self.alpha.values[..mesh.n_owned];
        let out = |x: f64| {
            if x.is_finite() {
                (-x).max(x - 1.0)
            } else {
                f64::INFINITY
            }
        };
        let local = (0..mesh.n_owned).max_by(|&i, &j| out(a[i]).total_cmp(&out(a[j])));
        let worst = local.map_or(f64::NEG_INFINITY, |c| out(a[c]));
        let global = mesh.max(if worst.is_finite() { worst } else { f64::MAX });
        let here = local.filter(|_| (if worst.is_finite() { worst } else { f64::MAX }) == global);
        // Only one rank names the cell: the one with the largest global id among ties.
        let id = mesh.max(here.map_or(-1.0, |c| mesh.global_id(c) as f64));
        let cell = CellRef::shared(mesh, here.filter(|&c| mesh.global_id(c) as f64 == id));
        Err(Violation {
            step: at.step,
            time: at.time,
            stage: "free-surface advection",
            constraint: if finite {
                "liquid fraction outside [0, 1] by"
            } else {
                "non-finite liquid fraction (alpha)"
            },
            value: excess,
            limit: BOUND_TOLERANCE,
            location: Location::Cell(cell),
        })
    }

    fn metrics(&self, mesh: Option<&Mesh>, _t: f64, m: &mut Metrics) {
        let st = &self.stats;
        m.insert("liquid_volume".into(), st.initial_volume);
        m.insert("volume_change_per_step".into(), st.max_volume_change);
        m.insert("alpha_min".into(), st.min);
        m.insert("alpha_max".into(), st.max);
        if let Some(mesh) = mesh {
            let v = self.liquid_volume(mesh);
            // What sinks took out is not drift.
            m.insert(
                "volume_drift".into(),
                (v - st.initial_volume + st.removed_volume).abs() / st.initial_volume,
            );
        }
    }

    fn output(&self, mesh: &Mesh, fields: &mut OutputFields) {
        fields.scalar("alpha", self.alpha.owned(mesh).to_vec());
    }
}
