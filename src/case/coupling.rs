//! `[coupling]`: resolved CFD–DEM of `[flow]` and `[particles]` (paper sections
//! 3.1–3.3), with `[coupling.lubrication]` and `[coupling.reference]`, and its check:
//! both effects present, the settings in range, the reference curves readable, the
//! particles' gravity the flow's and their buoyancy left to the flow.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::particles::InsertKind;
use super::{CaseError, CaseFile, FlowSettings, InvalidFn};
use crate::mesh::Vec3;

/// `[coupling]`: resolved CFD–DEM (paper sections 3.1–3.3).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CouplingSection {
    /// DEM sub-steps per CFD step $i_c$ [-], ≥ 1 (Eq. 50); default: as many as the DEM
    /// step needs.
    pub interval: Option<u64>,
    /// How the particles act on the flow: `implicit` (default; forcing inside the flow
    /// step, second-order surface, Eq. 16 over the forced cells, see
    /// [`crate::coupling::forcing`]) or `paper` (section 3.2 as printed: the flow step
    /// ignores the particles, the correction imposes them weighted by the solid fraction,
    /// force by Eq. 16).
    #[serde(default)]
    pub forcing: ForcingKind,
    /// Virtual-mass coefficient $C_v$ [-], ≥ 0, of the added-mass stabilisation
    /// ([`crate::particles::dem::Dem::set_virtual_mass`]): $m_v = C_v \rho_f V_p$; 0 turns
    /// it off.
    #[serde(default = "default_virtual_mass")]
    pub virtual_mass: f64,
    /// Retraction $r_d$ of the forced no-slip surface into the particle [local cell
    /// sizes], in [0, 0.5) ($R_i - r_d V_c^{1/3}$ classifies and reconstructs the forced
    /// cells; the particle's volume, void fraction and DEM radius stay $R_i$); see
    /// [`crate::coupling::forcing`]. 0 forces the nominal surface.
    #[serde(default = "default_retraction")]
    pub retraction: f64,
    /// `[coupling.lubrication]`: the lubrication correction below the resolved gap
    /// ([`crate::particles::contact::lubrication`]); absent: off.
    pub lubrication: Option<LubricationSection>,
    /// `[coupling.reference]`: published values the run reports its error against
    /// (`*_error` metrics, for `meniscus study`).
    pub reference: Option<CouplingReference>,
    /// `[coupling.capillary]`: the liquid fraction extended into the particles with each
    /// material's `contact_angle` and the capillary force on the particles that cross the
    /// interface ([`crate::coupling::wetting`], paper Eqs. 19–41); needs
    /// `[free_surface] surface_tension`. Absent: off, and the liquid inside a particle is
    /// that of the flat waterline around it (a 90° angle, [`crate::coupling::immersion`]).
    pub capillary: Option<CapillarySection>,
    /// `[[coupling.fixed]]`: bodies that do not move (a fibre), seen by the flow as the
    /// particles' surfaces are ([`crate::coupling::body`]).
    #[serde(default)]
    pub fixed: Vec<FixedSection>,
}

/// `[[coupling.fixed]]`: a fixed body.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FixedSection {
    /// The shape: `cylinder` (infinite, through the whole mesh).
    pub shape: FixedShape,
    /// A point of the cylinder's axis [m].
    pub point: [f64; 3],
    /// The cylinder's axis [-], non-zero (normalised).
    pub axis: [f64; 3],
    /// The cylinder's radius [m], > 0.
    pub radius: f64,
    /// A `[[particles.material]]` name: its `contact_angle` is the body's.
    pub material: String,
}

/// `[[coupling.fixed]] shape`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum FixedShape {
    /// An infinite cylinder.
    Cylinder,
}

/// `[coupling.capillary]`.
#[derive(Debug, Clone, Copy, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CapillarySection {
    /// The extension's pseudo-time equation: `b` (default; Fujita et al. 2015, Eq. 24)
    /// or `a` (Nguyen et al. 2021, Eqs. 19–23).
    #[serde(default)]
    pub model: WettingModel,
    /// The capillary force on a particle: `csf` (default; the surface-tension force of
    /// the virtual interface inside it, Eqs. 36–39) or `ccf` (the contact-line force of
    /// Washino et al. 2013, Eqs. 40–41, in place of it).
    #[serde(default)]
    pub force: CapillaryForce,
    /// Passes of the face-area average of the advective term (Eqs. 25–26) per pseudo-time
    /// step [-]; default 0 (the upwind term is monotone without it).
    #[serde(default)]
    pub filter_passes: u32,
    /// The extension has converged when no cell's liquid fraction changes by more than
    /// this in a pseudo-time step [-], in (0, 0.1]; default 1e-6.
    #[serde(default = "default_wetting_tolerance")]
    pub tolerance: f64,
    /// Most pseudo-time steps per CFD step [-], ≥ 1; default 200 (a run that reaches it
    /// reports `wetting_unconverged_steps`).
    #[serde(default = "default_wetting_iterations")]
    pub max_iterations: u32,
    /// The contact angle imposed in the curvature too: the height functions' lateral
    /// columns across a particle or fixed body are ghosts at its angle; with `force =
    /// "csf"` the force they add to the fluid reacts on the particle and the force in the
    /// particle's surface cells is its in proportion to the solid there, with `"ccf"` the
    /// contact-line force is the particle's side of it; default false (not validated
    /// yet on spheres).
    #[serde(default)]
    pub ghost_heights: bool,
    /// What the pseudo-time equation extends: `fraction` (default; the liquid fraction
    /// itself, as the paper) or `distance` (the level set of the liquid fraction, each
    /// cell inside the particle then cut by its plane: a sharp virtual interface, see
    /// [`crate::coupling::wetting`]).
    #[serde(default)]
    pub extension: Extension,
}

/// `[coupling.capillary] extension`.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, serde::Serialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Extension {
    /// The liquid fraction.
    #[default]
    Fraction,
    /// The level set of the liquid fraction, cut into the cells by its planes.
    Distance,
}

fn default_wetting_tolerance() -> f64 {
    1e-6
}

fn default_wetting_iterations() -> u32 {
    200
}

/// `[coupling.capillary] model`.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, serde::Serialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum WettingModel {
    /// Nguyen et al. 2021: transport along the direction rotated by the contact angle.
    A,
    /// Fujita et al. 2015: $\partial_\tau\alpha + \epsilon_s\mathbf n_s\cdot\nabla\alpha = \epsilon_s|\nabla\alpha|\cos\theta$.
    #[default]
    B,
}

/// `[coupling.capillary] force`.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, serde::Serialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum CapillaryForce {
    /// Continuum surface force of the virtual interface inside the particle.
    #[default]
    Csf,
    /// Contact-line force.
    Ccf,
}

/// `[coupling.reference]`.
#[derive(Debug, Clone, Default, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CouplingReference {
    /// Peak settling speed of particle 0 along gravity [m/s]: the run reports
    /// `peak_settling_velocity_error`, relative.
    pub peak_settling_velocity: Option<f64>,
    /// Terminal settling speed of particle 0 along gravity [m/s], compared with its speed
    /// at the end of the run: `terminal_settling_velocity_error`, relative.
    pub terminal_settling_velocity: Option<f64>,
    /// A measured vertical velocity of particle 0 against time (CSV relative to the case
    /// file: `#` comments, one header line, then t [s], u_z [m/s]): the run reports
    /// `velocity_curve_error`, the RMS of computed − measured at the measured times
    /// inside the run over the largest measured |u_z|.
    pub velocity_curve: Option<PathBuf>,
    /// A measured gap between particle 0 and the first `[[particles.wall]]` plane, in
    /// particle diameters, against time (CSV as `velocity_curve`): `gap_curve_error`,
    /// the RMS deviation in diameters.
    pub gap_curve: Option<PathBuf>,
}

/// `[coupling.lubrication]`.
#[derive(Debug, Clone, Copy, Default, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LubricationSection {
    /// Cut-off gap $\delta_c$ [m]; default twice the cell size the particles are resolved
    /// with (the mean $V^{1/3}$ of the cells they cover at the start).
    pub cutoff: Option<f64>,
    /// Smallest gap $\delta_{min}$ [m]; default $10^{-3}$ of the smallest radius.
    pub min_gap: Option<f64>,
}

fn default_virtual_mass() -> f64 {
    DEFAULT_VIRTUAL_MASS
}

/// Default `[coupling] virtual_mass`.
pub const DEFAULT_VIRTUAL_MASS: f64 = 1.0;

fn default_retraction() -> f64 {
    DEFAULT_RETRACTION
}

/// `[coupling] forcing`.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, serde::Serialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum ForcingKind {
    /// Implicit direct forcing in the flow step.
    #[default]
    Implicit,
    /// Paper section 3.2 as printed.
    Paper,
}

/// Default `[coupling] retraction` $r_d$ [local cell sizes], chosen on Zick & Homsy's
/// array (the module doc of [`crate::coupling::forcing`] gives the errors it was chosen
/// from).
pub const DEFAULT_RETRACTION: f64 = 0.1;

/// What `[coupling.reference] gap_curve` measures: particle 0's radius (the first
/// `list` insertion's) and the first `[[particles.wall]]` plane (a point, the unit
/// normal); `None` when the case has either not.
pub(crate) fn gap_geometry(file: &CaseFile) -> Option<(f64, Vec3, Vec3)> {
    let particles = file.particles.as_ref()?;
    let first = particles
        .insert
        .iter()
        .map(|i| i.get_ref())
        .find(|i| i.kind == InsertKind::List)?;
    let r = first.radius?;
    let plane = particles
        .wall
        .iter()
        .find_map(|w| w.get_ref().plane.as_ref())?;
    let n = Vec3::from(plane.normal).try_normalize(0.0)?;
    Some((r, Vec3::from(plane.point), n))
}

/// `[coupling]` checked against the resolved flow: needs `[flow]` and `[particles]`,
/// and `[flow]` with `[particles]` needs it.
pub(super) fn check(
    parsed: &CaseFile,
    flow: Option<&FlowSettings>,
    dir: &Path,
    invalid: &InvalidFn<'_>,
) -> Result<(), CaseError> {
    if parsed.coupling.is_some() && (parsed.particles.is_none() || flow.is_none()) {
        return Err(invalid(
            0..0,
            "coupling",
            "[coupling] needs both [flow] and [particles]".into(),
        ));
    }
    if let Some(c) = &parsed.coupling {
        if c.interval == Some(0) {
            return Err(invalid(0..0, "coupling.interval", "must be >= 1".into()));
        }
        if let Some(l) = &c.lubrication {
            for (key, v) in [("cutoff", l.cutoff), ("min_gap", l.min_gap)] {
                if let Some(v) = v {
                    if !(v > 0.0 && v.is_finite()) {
                        return Err(invalid(
                            0..0,
                            &format!("coupling.lubrication.{key}"),
                            format!("must be a length > 0 (got {v})"),
                        ));
                    }
                }
            }
            if let (Some(c), Some(m)) = (l.cutoff, l.min_gap) {
                if m >= c {
                    return Err(invalid(
                        0..0,
                        "coupling.lubrication.min_gap",
                        format!("must be below the cutoff {c} (got {m})"),
                    ));
                }
            }
        }
        let speeds = c.reference.as_ref().map_or([None, None], |r| {
            [r.peak_settling_velocity, r.terminal_settling_velocity]
        });
        for (u, key) in speeds.into_iter().zip([
            "coupling.reference.peak_settling_velocity",
            "coupling.reference.terminal_settling_velocity",
        ]) {
            if let Some(u) = u.filter(|u| !(*u > 0.0 && u.is_finite())) {
                return Err(invalid(0..0, key, format!("must be a speed > 0 (got {u})")));
            }
        }
        let curves = c.reference.as_ref().map_or([None, None], |r| {
            [r.velocity_curve.as_ref(), r.gap_curve.as_ref()]
        });
        for (f, key) in curves.into_iter().zip([
            "coupling.reference.velocity_curve",
            "coupling.reference.gap_curve",
        ]) {
            let Some(f) = f else { continue };
            if key.ends_with("gap_curve") && gap_geometry(parsed).is_none() {
                return Err(invalid(
                        0..0,
                        key,
                        "needs particle 0 from a `list` insertion and a [[particles.wall]] plane to measure the gap from".into(),
                    ));
            }
            let path = dir.join(f);
            match crate::io::reference::reference_curve(&path) {
                Ok(c) if !c.is_empty() => {}
                Ok(_) => {
                    return Err(invalid(
                        0..0,
                        key,
                        format!("{}: no samples", path.display()),
                    ))
                }
                Err(m) => return Err(invalid(0..0, key, m)),
            }
        }
        if !(c.virtual_mass >= 0.0 && c.virtual_mass.is_finite()) {
            return Err(invalid(
                0..0,
                "coupling.virtual_mass",
                format!("must be a finite number >= 0 (got {})", c.virtual_mass),
            ));
        }
        if let Some(w) = &c.capillary {
            let sigma = parsed
                .free_surface
                .as_ref()
                .and_then(|fs| fs.surface_tension);
            if sigma.is_none() {
                return Err(invalid(
                    0..0,
                    "coupling.capillary",
                    "needs [free_surface] with surface_tension".into(),
                ));
            }
            if !(w.tolerance > 0.0 && w.tolerance <= 0.1) {
                return Err(invalid(
                    0..0,
                    "coupling.capillary.tolerance",
                    format!("must be in (0, 0.1] (got {})", w.tolerance),
                ));
            }
            if w.max_iterations == 0 {
                return Err(invalid(
                    0..0,
                    "coupling.capillary.max_iterations",
                    "must be >= 1".into(),
                ));
            }
        }
        for (k, b) in c.fixed.iter().enumerate() {
            let key = |field: &str| format!("coupling.fixed[{k}].{field}");
            if !(b.radius > 0.0 && b.radius.is_finite()) {
                return Err(invalid(
                    0..0,
                    &key("radius"),
                    format!("must be a length > 0 (got {})", b.radius),
                ));
            }
            if !b.point.iter().all(|v| v.is_finite()) {
                return Err(invalid(0..0, &key("point"), "must be finite".into()));
            }
            let a = Vec3::from(b.axis);
            if !(a.iter().all(|v| v.is_finite()) && a.norm() > 0.0) {
                return Err(invalid(
                    0..0,
                    &key("axis"),
                    "must be a finite non-zero vector".into(),
                ));
            }
            let known = parsed
                .particles
                .as_ref()
                .is_some_and(|p| p.material.iter().any(|m| m.get_ref().name == b.material));
            if !known {
                return Err(invalid(
                    0..0,
                    &key("material"),
                    format!("`{}` is not a [[particles.material]]", b.material),
                ));
            }
        }
        if !(0.0..0.5).contains(&c.retraction) {
            return Err(invalid(
                0..0,
                "coupling.retraction",
                format!("must be >= 0 and < 0.5 cell sizes (got {})", c.retraction),
            ));
        }
    }
    if let Some(p) = &parsed.particles {
        let wetting = parsed
            .coupling
            .as_ref()
            .is_some_and(|c| c.capillary.is_some());
        for (k, m) in p.material.iter().enumerate() {
            let Some(theta) = m.get_ref().contact_angle else {
                continue;
            };
            let key = format!("particles.material[{k}].contact_angle");
            if !wetting {
                return Err(invalid(
                    m.span(),
                    &key,
                    "is used only with [coupling.capillary]".into(),
                ));
            }
            if !(theta > 0.0 && theta < 180.0) {
                return Err(invalid(
                    m.span(),
                    &key,
                    format!("must be an angle in (0, 180) degrees (got {theta})"),
                ));
            }
        }
    }
    if let (Some(p), Some(f)) = (&parsed.particles, flow) {
        if parsed.coupling.is_none() {
            return Err(invalid(
                0..0,
                "coupling",
                "[flow] with [particles] needs a [coupling] section".into(),
            ));
        }
        if p.fluid_density != 0.0 {
            return Err(invalid(
                0..0,
                "particles.fluid_density",
                "must be 0 with [coupling]: the flow's pressure gives the buoyancy".into(),
            ));
        }
        if p.gravity != f.gravity {
            return Err(invalid(
                0..0,
                "particles.gravity",
                format!("{:?} differs from flow.gravity {:?}", p.gravity, f.gravity),
            ));
        }
    }
    Ok(())
}
