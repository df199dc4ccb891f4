//! Surface tension as an effect of the time step: the curvature of the interface
//! ([`crate::interface::curvature`]: height functions, a paraboloid fit, or i-CLSVoF's
//! level set; filtered as the paper's Eq. 25), the balanced-force CSF face force
//! $\sigma\kappa_f(\alpha_N-\alpha_P)a_f$ handed to the flow beside gravity (Brackbill et al.
//! 1992; Francois et al. 2006), and the capillary time-step limit (Eqs. 47–49).
//!
//! The effect exists only with `free_surface.surface_tension`; without it no curvature
//! is computed and nothing is allocated.

use crate::case::{Case, ContactAngle};
use crate::effect::{DtLimit, Effect, Metrics, OutputFields};
use crate::flow::Flow;
use crate::interface::curvature::Curvature;
use crate::interface::embedded::Solid;
use crate::interface::free_surface::FreeSurface;
use crate::interface::InterfaceError;
use crate::mesh::Mesh;

/// The capillary time-step limit of a free surface with surface tension (paper
/// Eqs. 47–49): $\Delta t_\sigma = \sqrt{\rho_{avg}\Delta x^3/(2\pi\sigma)}$ (Brackbill et al.'s
/// explicit surface tension), $\Delta t_c = \frac12(C_2\tau_\mu + \sqrt{(C_2\tau_\mu)^2 + 4C_1\tau_\rho^2})$
/// with $\tau_\mu = \mu_{avg}\Delta x/\sigma$, $\tau_\rho = \sqrt{\rho_{avg}\Delta x^3/\sigma}$ (Galusinski &
/// Vigneaux 2008, whose fitted $C_1 = 0.01$, $C_2 = 10$ are used; the paper does not give
/// them), and the step $C_{\Delta t}\min(\Delta t_\sigma, \Delta t_c)$ (Eq. 49).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CapillaryLimit {
    /// Eq. 47 [s].
    pub dt_sigma: f64,
    /// Eq. 48 [s].
    pub dt_c: f64,
    /// $C_{\Delta t}$.
    pub factor: f64,
    /// The cell size $\Delta x$ [m].
    pub dx: f64,
}

impl CapillaryLimit {
    /// Galusinski & Vigneaux's $C_1$.
    pub const C1: f64 = 0.01;
    /// Galusinski & Vigneaux's $C_2$.
    pub const C2: f64 = 10.0;

    /// The limit for mean density `rho_avg`, mean viscosity `mu_avg`, surface tension
    /// `sigma` and the smallest cell size `dx`.
    pub fn new(rho_avg: f64, mu_avg: f64, sigma: f64, dx: f64, factor: f64) -> CapillaryLimit {
        let tau_mu = mu_avg * dx / sigma;
        let tau_rho = (rho_avg * dx.powi(3) / sigma).sqrt();
        CapillaryLimit {
            dt_sigma: (rho_avg * dx.powi(3) / (2.0 * std::f64::consts::PI * sigma)).sqrt(),
            dt_c: 0.5
                * (Self::C2 * tau_mu
                    + ((Self::C2 * tau_mu).powi(2) + 4.0 * Self::C1 * tau_rho * tau_rho).sqrt()),
            factor,
            dx,
        }
    }

    /// Eq. 49's step [s].
    pub fn dt(&self) -> f64 {
        self.factor * self.dt_sigma.min(self.dt_c)
    }
}

/// Surface tension: $\sigma$, the curvature estimator and the capillary limit.
pub struct SurfaceTension {
    /// $\sigma$ [N/m].
    pub sigma: f64,
    /// The curvature.
    pub curvature: Curvature,
    /// Boundary faces open to the outside (outlets), where the force acts.
    open_face: Vec<bool>,
    /// The last curvature (local cells; NaN away from the interface) [1/m].
    pub kappa: Vec<f64>,
    /// Per face: the solids' reaction to the force their contact angles add through the
    /// curvature's ghosts (the force without them less the force with them; empty
    /// without solids).
    pub reaction: Vec<f64>,
    /// A curvature imposed instead of the estimate (verification).
    prescribed: Option<f64>,
    /// The capillary time-step limit on this mesh.
    pub limit: CapillaryLimit,
}

/// $\cot\theta$ of every patch's static contact angle (0 where none is given: 90°;
/// [`crate::interface::heights::PINNED`] where the contact line is pinned).
fn contact_slopes(mesh: &Mesh, case: &Case) -> Result<Vec<f64>, InterfaceError> {
    mesh.patches
        .iter()
        .map(|p| {
            let bc = case
                .boundary_section(mesh, &p.name)
                .map_err(InterfaceError::Input)?;
            Ok(match bc.contact_angle {
                None => 0.0,
                Some(ContactAngle::Degrees(theta)) => 1.0 / theta.to_radians().tan(),
                Some(ContactAngle::Pinned(_)) => crate::interface::heights::PINNED,
            })
        })
        .collect()
}

/// The smallest cell size: the shortest normal distance between neighbouring centres
/// (a slab's thickness does not count). Collective.
fn smallest_cell(mesh: &Mesh) -> f64 {
    let local = (0..mesh.n_internal)
        .map(|f| mesh.delta[f].dot(&mesh.face_area[f]).abs() / mesh.face_area[f].norm())
        .fold(f64::INFINITY, f64::min);
    -mesh.max(-local)
}

impl SurfaceTension {
    /// The case's surface tension, if it has one (it needs the free surface and the
    /// flow). Sets the flow's velocity floor to the grid-scale capillary wave speed
    /// $\Delta x/\Delta t_\sigma$, and warns when a fixed step exceeds the capillary limit.
    /// Collective.
    pub fn from_case(
        mesh: &Mesh,
        case: &Case,
        flow: &mut Flow,
        fs: &FreeSurface,
    ) -> Result<Option<SurfaceTension>, InterfaceError> {
        let Some(settings) = case.free_surface.as_ref() else {
            return Ok(None);
        };
        let Some(sigma) = settings.surface_tension else {
            return Ok(None);
        };
        let ph = fs
            .phases
            .ok_or_else(|| InterfaceError::Input("surface tension needs [flow]".into()))?;
        let curvature = Curvature::new(
            mesh,
            settings.curvature,
            settings.curvature_filter,
            &contact_slopes(mesh, case)?,
            Some(&settings.initial),
        )
        .map_err(InterfaceError::Input)?;
        let limit = CapillaryLimit::new(
            0.5 * (ph.rho_l + ph.rho_g),
            0.5 * (ph.mu_l + ph.mu_g),
            sigma,
            smallest_cell(mesh),
            settings.capillary_dt_factor,
        );
        flow.set_velocity_floor(limit.dx / limit.dt_sigma);
        let rank = mesh.rank();
        crate::log0!(
            rank,
            "meniscus: capillary time step {:.3e} s = C_dt {} x min(Eq. 47 {:.3e}, Eq. 48 {:.3e})",
            limit.dt(),
            limit.factor,
            limit.dt_sigma,
            limit.dt_c
        );
        let fl = &flow.settings;
        if fl.max_courant.is_none() && fl.dt > limit.dt() {
            crate::log0!(
                rank,
                "meniscus: warning: time.dt = {:.3e} s exceeds the capillary limit {:.3e} s \
                 (Eq. 49: C_dt = {} x min(Eq. 47 dt_sigma = {:.3e} s, Eq. 48 dt_c = {:.3e} s)); \
                 capillary waves may grow",
                fl.dt,
                limit.dt(),
                limit.factor,
                limit.dt_sigma,
                limit.dt_c
            );
        }
        Ok(Some(SurfaceTension {
            sigma,
            curvature,
            open_face: flow.bcs.open_faces(mesh),
            kappa: Vec::new(),
            reaction: Vec::new(),
            prescribed: settings.prescribed_curvature,
            limit,
        }))
    }

    /// The curvature of the current $\alpha$ and the face force it gives, handed to the
    /// flow for the coming step; `solids`: the resolved particles the interface meets at their contact angle.
    pub fn update(&mut self, mesh: &Mesh, fs: &FreeSurface, flow: &mut Flow, solids: &[Solid]) {
        let (mut kappa, mut plain) =
            self.curvature
                .curvatures(mesh, &fs.alpha, solids, !solids.is_empty());
        if let Some(k) = self.prescribed {
            for v in kappa
                .iter_mut()
                .chain(plain.iter_mut().flatten())
                .filter(|v| !v.is_nan())
            {
                *v = k;
            }
        }
        self.kappa = kappa;
        let force = |kappa: &[f64]| {
            crate::interface::curvature::face_force(
                mesh,
                &flow.geom,
                &fs.alpha,
                kappa,
                self.sigma,
                &self.open_face,
            )
        };
        let with = force(&self.kappa);
        self.reaction.clear();
        if let Some(plain) = plain {
            // The force without the solids' ghosts: the difference is what the contact
            // angle imposed in the curvature adds to the fluid, whose reaction the
            // solids take (momentum kept).
            let plain = force(&plain);
            self.reaction
                .extend(with.iter().zip(&plain).map(|(w, p)| p - w));
        }
        flow.set_surface_force(with);
    }
}

impl Effect for SurfaceTension {
    fn name(&self) -> &'static str {
        "surface tension"
    }

    /// Eq. 49.
    fn dt_limit(&self, _mesh: Option<&Mesh>, _last_dt: f64) -> Option<DtLimit> {
        Some(DtLimit {
            dt: self.limit.dt(),
            name: "capillary",
        })
    }

    fn metrics(&self, _mesh: Option<&Mesh>, _t: f64, m: &mut Metrics) {
        m.insert("capillary_dt".into(), self.limit.dt());
    }

    /// The curvature where defined, 0 elsewhere (ParaView has no use for NaN).
    fn output(&self, mesh: &Mesh, fields: &mut OutputFields) {
        let kappa = (0..mesh.n_owned)
            .map(|c| {
                self.kappa
                    .get(c)
                    .copied()
                    .filter(|k| k.is_finite())
                    .unwrap_or(0.0)
            })
            .collect();
        fields.scalar("kappa", kappa);
    }
}

#[cfg(test)]
mod tests {
    use super::CapillaryLimit;

    /// Eq. 47 and Eq. 48 against their closed forms for water/air at 1/32 mm, and the
    /// viscous limit: with mu -> 0 Eq. 48 tends to sqrt(C1) tau_rho.
    #[test]
    fn capillary_limits_follow_eqs_47_to_49() {
        let (rho, mu, sigma, dx) = (500.5, 5.0e-4, 0.07, 3.125e-5);
        let c = CapillaryLimit::new(rho, mu, sigma, dx, 0.5);
        let tau_rho = (rho * dx * dx * dx / sigma).sqrt();
        let tau_mu = mu * dx / sigma;
        assert!((c.dt_sigma - tau_rho / (2.0 * std::f64::consts::PI).sqrt()).abs() < 1e-15);
        let eq48 =
            0.5 * (10.0 * tau_mu + ((10.0 * tau_mu).powi(2) + 0.04 * tau_rho * tau_rho).sqrt());
        assert!((c.dt_c - eq48).abs() < 1e-18);
        assert_eq!(c.dt(), 0.5 * c.dt_sigma.min(c.dt_c));
        let inviscid = CapillaryLimit::new(rho, 0.0, sigma, dx, 1.0);
        assert!((inviscid.dt_c - 0.1 * tau_rho).abs() < 1e-15);
    }
}
