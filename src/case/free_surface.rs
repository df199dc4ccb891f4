//! `[free_surface]` and its subsections (`kinematic`, `gas`, `front`, `oscillation`,
//! `sessile`, `bubble`): the schema, the settings they resolve to (the transport's time
//! scheme [`VofTime`], the curvature estimator [`CurvatureMethod`], the sessile-drop and
//! rising-bubble references [`Sessile`] and [`BubbleReference`]), and their check.

use serde::Deserialize;
use toml::Spanned;

use super::flow::time_limits;
use super::{optional_positive, positive_value, CaseError, CaseFile, InvalidFn, TimeLimits};
use crate::expr::Expr;
use crate::mesh::Vec3;

/// `[free_surface]`: the liquid volume fraction $\alpha$ ([`crate::interface`]).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FreeSurfaceSection {
    /// The initial liquid as a level set of `x`, `y`, `z` [m]: liquid where it is
    /// positive. A signed distance, or any function whose gradient is at most 1 near its
    /// zero (cells are split where it may change sign).
    #[schemars(with = "String")]
    pub initial: Spanned<String>,
    /// Interface compression coefficient $c_\alpha$ [-], in [0, 4] (0: none).
    #[serde(default = "default_compression")]
    pub compression: f64,
    /// Times a cut tetrahedron is split when the initial fraction is computed [-] (0 to
    /// 8; the default 4: the linear interpolant on 4096 pieces of each cut tetrahedron).
    #[serde(default = "default_initial_depth")]
    pub initial_depth: u32,
    /// Time integration of the transport: `rk2` (default) or `euler`.
    #[serde(default)]
    pub time_scheme: VofTime,
    /// `[free_surface.kinematic]`: a prescribed velocity instead of the flow solver
    /// (advection verification: Zalesak, Rider & Kothe).
    pub kinematic: Option<KinematicSection>,
    /// `[free_surface.gas]`: the second phase of a free-surface flow (`[flow]` density
    /// and viscosity are the liquid's).
    pub gas: Option<GasSection>,
    /// Surface tension coefficient $\sigma$ [N/m] (absent: no surface tension, and no
    /// curvature is computed).
    pub surface_tension: Option<f64>,
    /// Passes of the curvature filter [-], 0..=50 (paper Eq. 25's area-weighted average;
    /// default 0: the height-function curvature needs none on the 2D drops, where 10
    /// passes already slow the oscillating drop by 11 %, nor on the 3D water drop at
    /// density ratio 1000; the 3D sessile drop's contact line takes 10).
    #[serde(default = "default_curvature_filter")]
    pub curvature_filter: usize,
    /// The curvature estimator: `height_function` (default) or `level_set` (i-CLSVoF's
    /// reinitialised level set; give it a filter).
    #[serde(default)]
    pub curvature: CurvatureMethod,
    /// The stabilisation factor $C_{\Delta t}$ [-], in (0, 10], of the capillary time step
    /// (Eq. 49: $\Delta t \le C_{\Delta t}\min(\Delta t_\sigma, \Delta t_c)$ with Eqs. 47,
    /// 48; default 0.5, the middle of the paper's recommended 0.3–0.7).
    #[serde(default = "default_capillary_factor")]
    pub capillary_dt_factor: f64,
    /// `[free_surface.front]`: track the liquid front along a direction and compare it
    /// with a published curve.
    pub front: Option<FrontSection>,
    /// The exact curvature of a static interface [1/m] (a drop of radius R: 1/R in a
    /// slab, 2/R in 3D): the run reports `curvature_error` and `pressure_jump_error`
    /// against Laplace's $\sigma\kappa$.
    pub exact_curvature: Option<f64>,
    /// `[free_surface.oscillation]`: a shape oscillation's angular frequency from the
    /// kinetic energy's minima, against a reference.
    pub oscillation: Option<OscillationSection>,
    /// `[free_surface.sessile]`: a drop resting on a wall, its cap height and contact
    /// radius against the spherical (or, in a slab, circular) cap of its volume and angle.
    pub sessile: Option<SessileSection>,
    /// `[free_surface.bubble]`: a rising bubble's centroid, rise velocity and
    /// circularity against reference values and curves (Hysing et al. 2009).
    pub bubble: Option<BubbleSection>,
    /// `[free_surface.meniscus]`: the meniscus a liquid pool makes against a vertical
    /// plate, its height against the exact plate solution of the plate's contact angle.
    pub meniscus: Option<MeniscusSection>,
    /// `[free_surface.fibre_meniscus]`: the meniscus a liquid pool makes on a vertical
    /// fixed cylinder (`[[coupling.fixed]]`), its rise beside the fibre against the exact
    /// axisymmetric Young–Laplace solution of the fibre's contact angle.
    pub fibre_meniscus: Option<FibreMeniscusSection>,
    /// Verification of the balanced-force discretisation: the force uses this curvature
    /// [1/m] in every cell near the interface instead of the estimate (a static drop then
    /// stays at rest to the solver's tolerance).
    pub prescribed_curvature: Option<f64>,
}

/// `[free_surface.oscillation]`: the kinetic energy of a shape oscillation of angular
/// frequency $\omega$ vanishes at $t_k = k\pi/\omega$; the run finds those minima
/// (parabolic interpolation) and reports $\omega = \pi/\overline{\Delta t_k}$ against
/// `frequency`, and the ratio of the last kinetic-energy maximum to the first (an
/// oscillation that decays or keeps its amplitude: at most 1).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct OscillationSection {
    /// Reference angular frequency $\omega$ of the shape [rad/s] (e.g. Lamb's).
    pub frequency: f64,
    /// Largest relative frequency error accepted [-] (reported as `oscillation_pass`;
    /// absent: no pass/fail).
    pub tolerance: Option<f64>,
}

/// `[free_surface.gas]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GasSection {
    /// Density $\rho_g$ [kg/m³], > 0.
    #[schemars(with = "f64")]
    pub density: Spanned<f64>,
    /// Dynamic viscosity $\mu_g$ [Pa s], > 0.
    #[schemars(with = "f64")]
    pub viscosity: Spanned<f64>,
}

/// `[free_surface.front]`: the front $X(t) = \max\{(\mathbf C_P - \mathbf x_0)\cdot\hat{\mathbf e} :
/// \alpha_P \ge \tfrac12\}$ over the cell centres (OpenFOAM's `fieldExtents` with threshold
/// 0.5), written to `front.csv`; with a reference, compared in the scales the reference
/// is published in ($Z = X/L$ against $T = t/t_s$).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FrontSection {
    /// Direction $\hat{\mathbf e}$ [-], non-zero (normalised).
    pub direction: [f64; 3],
    /// Origin $\mathbf x_0$ [m] (default zero).
    #[serde(default)]
    pub origin: [f64; 3],
    /// Length scale $L$ of the reference [m] (default 1).
    pub length_scale: Option<f64>,
    /// Time scale $t_s$ of the reference [s] (default 1).
    pub time_scale: Option<f64>,
    /// Reference times $T$ [-] (in units of `time_scale`), increasing (default none).
    #[serde(default)]
    pub reference_time: Vec<f64>,
    /// Reference front positions $Z$ [-] (in units of `length_scale`), one per
    /// `reference_time` (default none).
    #[serde(default)]
    pub reference_position: Vec<f64>,
    /// Fit one shift $\Delta T$ of the reference's time origin (an experiment's release is
    /// not instantaneous): $Z(T - \Delta T)$ against $Z_{ref}(T)$, $\Delta T$ in $[-1, 1]$ by
    /// least squares; the shift and the RMS after it are reported, and `tolerance`
    /// applies to that RMS. Default false.
    #[serde(default)]
    pub fit_time_shift: bool,
    /// Largest RMS of $Z - Z_{ref}$ the validation accepts [-] (in units of
    /// `length_scale`; reported as `front_pass`; absent: no pass/fail).
    pub tolerance: Option<f64>,
}

/// `[free_surface.sessile]`: a sessile drop's equilibrium against the cap of the same
/// volume meeting the wall at `angle` ([`crate::observe::sessile`]).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SessileSection {
    /// A point of the wall plane [m].
    pub origin: [f64; 3],
    /// The wall's normal into the fluid [-]: a coordinate axis, e.g. `[0, 1, 0]`.
    pub normal: [f64; 3],
    /// The contact angle of the reference cap [degrees] (absent: the drop is measured,
    /// not compared, e.g. on a pinned line where its angle changes).
    pub angle: Option<f64>,
    /// Largest relative error of height and contact radius accepted [-] (default 0.02).
    pub tolerance: Option<f64>,
    /// The part of the drop inside the domain when symmetry planes cut it [-], in (0, 1]
    /// (a quarter: 0.25; default 1).
    pub fraction: Option<f64>,
}

/// `[free_surface.meniscus]`: the meniscus of a liquid pool against a vertical plate
/// ([`crate::observe::plate`]): the liquid's mean height in the cell layer on the plate
/// above its mean height in the layer on the far wall, against the exact plate solution
/// $h = \sqrt{2(1 - \sin\theta)}\,\ell_c$ (its profile averaged over the same layer),
/// $\theta$ the plate patch's `contact_angle` and $\ell_c = \sqrt{\sigma/((\rho_l - \rho_g)g)}$.
/// Needs surface tension and gravity.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MeniscusSection {
    /// The plate: a `[boundary]` patch with a numeric `contact_angle`, a plane parallel
    /// to gravity and normal to a coordinate axis.
    pub plate: String,
    /// The far wall: a `[boundary]` patch parallel to the plate, where the pool is level
    /// (several capillary lengths away).
    pub far: String,
    /// Largest relative error of the height accepted [-] (default 0.03).
    pub tolerance: Option<f64>,
}

/// `[free_surface.fibre_meniscus]`: the meniscus on a vertical fibre, a fixed cylinder
/// of `[[coupling.fixed]]` ([`crate::observe::fibre_meniscus`]): the liquid's mean height
/// in the ring of cells beside the fibre above its mean height beyond `far`, against the
/// exact meniscus ([`crate::observe::fibre`]) averaged over the same cells, $\theta$ the
/// fibre material's `contact_angle`. Needs surface tension and gravity along the axis.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FibreMeniscusSection {
    /// The fibre: an index into `[[coupling.fixed]]` [-] (default 0), a cylinder parallel
    /// to gravity.
    #[serde(default)]
    pub body: usize,
    /// The distance from the fibre's axis beyond which the pool's level is measured [m]
    /// (several capillary lengths).
    pub far: f64,
    /// Largest relative error of the rise accepted [-] (default 0.03).
    pub tolerance: Option<f64>,
}

/// The settings of `[free_surface.fibre_meniscus]`.
#[derive(Debug, Clone)]
pub struct FibreMeniscus {
    /// A point of the fibre's axis [m].
    pub point: Vec3,
    /// The fibre's radius [m].
    pub radius: f64,
    /// The fibre's contact angle [rad].
    pub angle: f64,
    /// The distance from the axis beyond which the level is measured [m].
    pub far: f64,
    /// The capillary length $\ell_c$ [m].
    pub capillary_length: f64,
    /// The upward unit vector, $-\mathbf g/|\mathbf g|$ (the axis).
    pub up: Vec3,
    /// Largest relative error accepted.
    pub tolerance: f64,
}

/// The settings of `[free_surface.meniscus]` (measured in [`crate::observe::plate`]).
#[derive(Debug, Clone)]
pub struct Meniscus {
    /// The plate's patch name.
    pub plate: String,
    /// The far wall's patch name.
    pub far: String,
    /// The plate's contact angle [rad].
    pub angle: f64,
    /// The capillary length $\ell_c$ [m].
    pub capillary_length: f64,
    /// The upward unit vector, $-\mathbf g/|\mathbf g|$.
    pub up: Vec3,
    /// Largest relative error accepted.
    pub tolerance: f64,
}

/// `[free_surface.bubble]`: the gas bubble's benchmark quantities
/// ([`crate::observe::bubble`]) written to `bubble.csv` every step and, where a
/// reference is given, compared with it. Needs `flow.gravity` (the rise direction is
/// $-\mathbf g$).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BubbleSection {
    /// Reference largest mean rise velocity [m/s].
    pub max_velocity: Option<f64>,
    /// Reference time of the largest rise velocity [s].
    pub max_velocity_time: Option<f64>,
    /// Reference smallest circularity [-].
    pub min_circularity: Option<f64>,
    /// Reference time of the smallest circularity [s].
    pub min_circularity_time: Option<f64>,
    /// Reference centroid along the rise at the end of the run [m].
    pub final_centroid: Option<f64>,
    /// Reference curve of the rise velocity [s, m/s]: `[[t, U_c], ...]`, times increasing
    /// (default none).
    #[serde(default)]
    pub velocity_curve: Vec<[f64; 2]>,
    /// Reference curve of the centroid [s, m]: `[[t, y_c], ...]`, times increasing
    /// (default none).
    #[serde(default)]
    pub centroid_curve: Vec<[f64; 2]>,
    /// Largest relative error of the largest rise velocity accepted [-] (`bubble_pass`;
    /// default 0.02).
    pub tolerance: Option<f64>,
}

/// `[free_surface.kinematic]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct KinematicSection {
    /// Vector potential $\mathbf A(\mathbf x, t)$ [m²/s] of the velocity
    /// $\mathbf u = \nabla\times\mathbf A$, three expressions of `x`, `y`, `z`, `t`: the face
    /// fluxes are the circulations $\oint\mathbf A\cdot d\mathbf l$ around the faces, so their
    /// sum over every cell vanishes to round-off on any mesh.
    #[schemars(with = "[String; 3]")]
    pub vector_potential: Spanned<[String; 3]>,
}

fn default_curvature_filter() -> usize {
    0
}

fn default_capillary_factor() -> f64 {
    0.5
}

fn default_compression() -> f64 {
    DEFAULT_COMPRESSION
}

fn default_initial_depth() -> u32 {
    4
}

/// `[free_surface]` resolved.
#[derive(Debug, Clone)]
pub struct FreeSurfaceSettings {
    /// Initial level set.
    pub initial: Expr,
    /// $c_\alpha$.
    pub compression: f64,
    /// Splits of cut tetrahedra.
    pub initial_depth: u32,
    /// Time integration.
    pub time_scheme: VofTime,
    /// The prescribed velocity's vector potential, with the run's time limits.
    pub kinematic: Option<([Expr; 3], KinematicTime)>,
    /// The gas of a free-surface flow: (density [kg/m³], viscosity [Pa s]).
    pub gas: Option<(f64, f64)>,
    /// $\sigma$ [N/m], if the case has surface tension.
    pub surface_tension: Option<f64>,
    /// Curvature filter passes.
    pub curvature_filter: usize,
    /// The curvature estimator.
    pub curvature: CurvatureMethod,
    /// $C_{\Delta t}$ of Eq. 47.
    pub capillary_dt_factor: f64,
    /// Front tracking.
    pub front: Option<FrontSection>,
    /// Exact curvature of a static interface [1/m].
    pub exact_curvature: Option<f64>,
    /// A curvature imposed on the force instead of the estimate [1/m] (verification).
    pub prescribed_curvature: Option<f64>,
    /// Shape-oscillation analysis.
    pub oscillation: Option<OscillationSection>,
    /// Sessile-drop analysis: wall origin, normal axis and sign, reference angle [rad],
    /// tolerance.
    pub sessile: Option<Sessile>,
    /// Rising-bubble analysis: the references.
    pub bubble: Option<BubbleReference>,
    /// Plate-meniscus analysis.
    pub meniscus: Option<Meniscus>,
    /// Fibre-meniscus analysis.
    pub fibre_meniscus: Option<FibreMeniscus>,
}

/// `[time]` of a kinematic free-surface run.
#[derive(Debug, Clone, Copy)]
pub struct KinematicTime {
    /// End time [s].
    pub end_time: f64,
    /// Step limits.
    pub limits: TimeLimits,
    /// Field output interval [s].
    pub write_interval: Option<f64>,
}

/// Default `[free_surface] compression`: the interface compression coefficient
/// $c_\alpha$ (interFoam's usual 1).
pub const DEFAULT_COMPRESSION: f64 = 1.0;

/// Time integration of the transport (`[free_surface] time_scheme`;
/// [`crate::interface::vof`]).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, serde::Serialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum VofTime {
    /// Forward Euler (interFoam's explicit MULES): first order in time.
    Euler,
    /// Heun's two-stage method (strong-stability-preserving RK2, Shu & Osher 1988): two
    /// limited Euler stages and their mean, so bounded and conservative as each stage is;
    /// second order for smooth data, at twice the cost.
    #[default]
    Rk2,
}

/// How the cut cells' curvature is estimated (`[free_surface] curvature`;
/// [`crate::interface::curvature`]).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, serde::Serialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum CurvatureMethod {
    /// Height functions of $\alpha$ where the mesh has columns, the paraboloid fit where
    /// it has none (the module doc of [`crate::interface::curvature`]).
    #[default]
    HeightFunction,
    /// $-\nabla\cdot(\nabla\phi/|\nabla\phi|)$ of the reinitialised level set
    /// ([`crate::interface::level_set`]), i-CLSVoF's estimate; needs the filter.
    LevelSet,
}

/// The settings of `[free_surface.sessile]` (measured by [`Sessile::measure`], in
/// [`crate::observe::sessile`]).
#[derive(Debug, Clone)]
pub struct Sessile {
    /// A point of the wall plane.
    pub origin: Vec3,
    /// The coordinate axis of the wall normal.
    pub axis: usize,
    /// +1 if the normal into the fluid is $+\mathbf e_{axis}$, else -1.
    pub sign: f64,
    /// Reference contact angle [rad] (`None`: measured only).
    pub angle: Option<f64>,
    /// Largest relative error of height and radius accepted.
    pub tolerance: f64,
    /// The part of the drop inside the domain (symmetry planes).
    pub fraction: f64,
}

/// The settings of `[free_surface.bubble]`: the reference values and curves (compared
/// with the measurements in [`crate::observe::bubble`]).
#[derive(Debug, Clone, Default)]
pub struct BubbleReference {
    /// Largest mean rise velocity [m/s] and its time [s].
    pub max_velocity: Option<(f64, Option<f64>)>,
    /// Smallest circularity and its time [s].
    pub min_circularity: Option<(f64, Option<f64>)>,
    /// Centroid (along the rise) at the end of the run [m].
    pub final_centroid: Option<f64>,
    /// Reference rise velocity against time: (t, U_c).
    pub velocity_curve: Vec<[f64; 2]>,
    /// Reference centroid against time: (t, y_c).
    pub centroid_curve: Vec<[f64; 2]>,
    /// Largest relative error of the maximum rise velocity accepted (`bubble_pass`).
    pub tolerance: f64,
}

/// `[free_surface.bubble]` checked.
fn bubble_reference(
    b: &BubbleSection,
    parsed: &CaseFile,
    invalid: &InvalidFn<'_>,
) -> Result<BubbleReference, CaseError> {
    let gravity = parsed.flow.as_ref().map_or([0.0; 3], |f| f.gravity);
    if gravity.iter().all(|&g| g == 0.0) {
        return Err(invalid(
            0..0,
            "free_surface.bubble",
            "needs flow.gravity (the bubble rises against it)".into(),
        ));
    }
    let positive = |key: &str, v: Option<f64>| {
        optional_positive(v, &format!("free_surface.bubble.{key}"), invalid)
    };
    positive("max_velocity", b.max_velocity)?;
    positive("max_velocity_time", b.max_velocity_time)?;
    positive("min_circularity", b.min_circularity)?;
    positive("min_circularity_time", b.min_circularity_time)?;
    positive("tolerance", b.tolerance)?;
    if let Some(c) = b.final_centroid {
        if !c.is_finite() {
            return Err(invalid(
                0..0,
                "free_surface.bubble.final_centroid",
                format!("must be finite (got {c})"),
            ));
        }
    }
    for (key, curve) in [
        ("velocity_curve", &b.velocity_curve),
        ("centroid_curve", &b.centroid_curve),
    ] {
        if curve.iter().flatten().any(|x| !x.is_finite())
            || curve.windows(2).any(|w| w[1][0] <= w[0][0])
        {
            return Err(invalid(
                0..0,
                &format!("free_surface.bubble.{key}"),
                "must be [t, value] pairs of finite numbers with t increasing".into(),
            ));
        }
    }
    for (key, value, time) in [
        ("max_velocity_time", b.max_velocity, b.max_velocity_time),
        (
            "min_circularity_time",
            b.min_circularity,
            b.min_circularity_time,
        ),
    ] {
        if time.is_some() && value.is_none() {
            return Err(invalid(
                0..0,
                &format!("free_surface.bubble.{key}"),
                format!(
                    "needs free_surface.bubble.{}",
                    key.trim_end_matches("_time")
                ),
            ));
        }
    }
    Ok(BubbleReference {
        max_velocity: b.max_velocity.map(|v| (v, b.max_velocity_time)),
        min_circularity: b.min_circularity.map(|c| (c, b.min_circularity_time)),
        final_centroid: b.final_centroid,
        velocity_curve: b.velocity_curve.clone(),
        centroid_curve: b.centroid_curve.clone(),
        tolerance: b.tolerance.unwrap_or(0.02),
    })
}

/// `[free_surface]` checked and resolved; `invalid` builds the error naming the key.
fn free_surface_settings(
    fs: &FreeSurfaceSection,
    parsed: &CaseFile,
    invalid: &InvalidFn<'_>,
) -> Result<FreeSurfaceSettings, CaseError> {
    let initial = Expr::parse(fs.initial.get_ref())
        .map_err(|m| invalid(fs.initial.span(), "free_surface.initial", m))?;
    if !(fs.compression >= 0.0 && fs.compression <= 4.0) {
        return Err(invalid(
            0..0,
            "free_surface.compression",
            format!("must be in [0, 4] (got {})", fs.compression),
        ));
    }
    if fs.initial_depth > 8 {
        return Err(invalid(
            0..0,
            "free_surface.initial_depth",
            format!("must be at most 8 (got {})", fs.initial_depth),
        ));
    }
    if parsed.mesh.is_none() {
        return Err(invalid(
            0..0,
            "mesh",
            "[free_surface] needs a [mesh] section".into(),
        ));
    }
    let kinematic = match &fs.kinematic {
        None => {
            if parsed.flow.is_none() {
                return Err(invalid(
                    0..0,
                    "free_surface",
                    "a free surface moves with [flow] (its density and viscosity are the \
                     liquid's, [free_surface.gas] the gas's) or with a prescribed \
                     [free_surface.kinematic] vector_potential = [...]"
                        .into(),
                ));
            }
            if parsed.poisson.is_some() {
                return Err(invalid(
                    0..0,
                    "free_surface",
                    "a free-surface flow cannot be combined with [poisson]".into(),
                ));
            }
            if let Some(tm) = &parsed.time {
                if let Some(c) = &tm.max_courant {
                    if *c.get_ref() > 1.0 {
                        return Err(invalid(
                            c.span(),
                            "time.max_courant",
                            format!(
                                "must be <= 1 for the explicit interface transport (got {})",
                                c.get_ref()
                            ),
                        ));
                    }
                }
            }
            None
        }
        Some(k) => {
            if parsed.flow.is_some() || parsed.poisson.is_some() || parsed.particles.is_some() {
                return Err(invalid(
                    0..0,
                    "free_surface.kinematic",
                    "a prescribed velocity excludes [flow], [poisson] and [particles]".into(),
                ));
            }
            let span = k.vector_potential.span();
            let a = k.vector_potential.get_ref();
            let e = |text: &str| {
                Expr::parse(text).map_err(|m| {
                    invalid(span.clone(), "free_surface.kinematic.vector_potential", m)
                })
            };
            let potential = [e(&a[0])?, e(&a[1])?, e(&a[2])?];
            let Some(tm) = &parsed.time else {
                return Err(invalid(
                    0..0,
                    "time",
                    "[free_surface.kinematic] needs a [time] section".into(),
                ));
            };
            let (end_time, limits) = time_limits(
                tm,
                1.0,
                " for the explicit interface transport",
                "[free_surface]",
                invalid,
            )?;
            Some((
                potential,
                KinematicTime {
                    end_time,
                    limits,
                    write_interval: tm.write_interval,
                },
            ))
        }
    };
    let gas = match (&fs.gas, &kinematic) {
        (Some(_), Some(_)) => {
            return Err(invalid(
                0..0,
                "free_surface.gas",
                "a prescribed velocity ([free_surface.kinematic]) has no phases".into(),
            ))
        }
        (None, None) => {
            return Err(invalid(
                0..0,
                "free_surface.gas",
                "a free-surface flow needs the gas: [free_surface.gas] density = ..., \
                 viscosity = ..."
                    .into(),
            ))
        }
        (Some(g), None) => Some((
            positive_value(&g.density, "free_surface.gas.density", invalid)?,
            positive_value(&g.viscosity, "free_surface.gas.viscosity", invalid)?,
        )),
        (None, Some(_)) => None,
    };
    if let Some(fr) = &fs.front {
        let d = Vec3::from(fr.direction);
        if !(d.norm() > 0.0 && d.norm().is_finite()) {
            return Err(invalid(
                0..0,
                "free_surface.front.direction",
                "must be a non-zero vector".into(),
            ));
        }
        for (key, v) in [
            ("length_scale", fr.length_scale),
            ("time_scale", fr.time_scale),
            ("tolerance", fr.tolerance),
        ] {
            optional_positive(v, &format!("free_surface.front.{key}"), invalid)?;
        }
        if fr.reference_time.len() != fr.reference_position.len() {
            return Err(invalid(
                0..0,
                "free_surface.front.reference_position",
                format!(
                    "has {} values for {} reference_time values",
                    fr.reference_position.len(),
                    fr.reference_time.len()
                ),
            ));
        }
        if fr.reference_time.windows(2).any(|w| w[1] <= w[0]) {
            return Err(invalid(
                0..0,
                "free_surface.front.reference_time",
                "must increase".into(),
            ));
        }
    }
    if let Some(sigma) = fs.surface_tension {
        if !(sigma > 0.0 && sigma.is_finite()) {
            return Err(invalid(
                0..0,
                "free_surface.surface_tension",
                format!("must be > 0 [N/m] (got {sigma})"),
            ));
        }
        if kinematic.is_some() {
            return Err(invalid(
                0..0,
                "free_surface.surface_tension",
                "a prescribed velocity ([free_surface.kinematic]) has no forces".into(),
            ));
        }
    }
    if fs.curvature_filter > 50 {
        return Err(invalid(
            0..0,
            "free_surface.curvature_filter",
            format!("must be at most 50 (got {})", fs.curvature_filter),
        ));
    }
    if !(fs.capillary_dt_factor > 0.0 && fs.capillary_dt_factor <= 10.0) {
        return Err(invalid(
            0..0,
            "free_surface.capillary_dt_factor",
            format!("must be in (0, 10] (got {})", fs.capillary_dt_factor),
        ));
    }
    if let Some(k) = fs.exact_curvature {
        if !k.is_finite() || fs.surface_tension.is_none() {
            return Err(invalid(
                0..0,
                "free_surface.exact_curvature",
                "needs a finite value and free_surface.surface_tension".into(),
            ));
        }
    }
    if let Some(k) = fs.prescribed_curvature {
        if !k.is_finite() || fs.surface_tension.is_none() {
            return Err(invalid(
                0..0,
                "free_surface.prescribed_curvature",
                "needs a finite value and free_surface.surface_tension".into(),
            ));
        }
    }
    if let Some(o) = &fs.oscillation {
        if !(o.frequency > 0.0 && o.frequency.is_finite()) {
            return Err(invalid(
                0..0,
                "free_surface.oscillation.frequency",
                format!("must be > 0 [rad/s] (got {})", o.frequency),
            ));
        }
    }
    let sessile = match &fs.sessile {
        None => None,
        Some(se) => {
            if fs.surface_tension.is_none() {
                return Err(invalid(
                    0..0,
                    "free_surface.sessile",
                    "needs free_surface.surface_tension".into(),
                ));
            }
            let axis = (0..3).find(|&d| {
                (se.normal[d].abs() - 1.0).abs() < 1e-12
                    && (0..3).all(|k| k == d || se.normal[k] == 0.0)
            });
            let Some(axis) = axis else {
                return Err(invalid(
                    0..0,
                    "free_surface.sessile.normal",
                    format!(
                        "must be a coordinate axis such as [0, 1, 0] (got {:?})",
                        se.normal
                    ),
                ));
            };
            if let Some(angle) = se.angle.filter(|a| !(*a > 0.0 && *a < 180.0)) {
                return Err(invalid(
                    0..0,
                    "free_surface.sessile.angle",
                    format!("must be strictly between 0 and 180 degrees (got {angle})"),
                ));
            }
            let tolerance = se.tolerance.unwrap_or(0.02);
            if tolerance.is_nan() || tolerance <= 0.0 {
                return Err(invalid(
                    0..0,
                    "free_surface.sessile.tolerance",
                    format!("must be > 0 (got {tolerance})"),
                ));
            }
            let fraction = se.fraction.unwrap_or(1.0);
            if !(fraction > 0.0 && fraction <= 1.0) {
                return Err(invalid(
                    0..0,
                    "free_surface.sessile.fraction",
                    format!("must be in (0, 1] (got {fraction})"),
                ));
            }
            Some(Sessile {
                fraction,
                origin: Vec3::from(se.origin),
                axis,
                sign: se.normal[axis].signum(),
                angle: se.angle.map(f64::to_radians),
                tolerance,
            })
        }
    };
    let bubble = match &fs.bubble {
        None => None,
        Some(b) => Some(bubble_reference(b, parsed, invalid)?),
    };
    let meniscus = match &fs.meniscus {
        None => None,
        Some(m) => Some(meniscus_settings(m, fs, parsed, invalid)?),
    };
    let fibre_meniscus = match &fs.fibre_meniscus {
        None => None,
        Some(m) => Some(fibre_meniscus_settings(m, fs, parsed, invalid)?),
    };
    Ok(FreeSurfaceSettings {
        bubble,
        meniscus,
        fibre_meniscus,
        sessile,
        oscillation: fs.oscillation.clone(),
        exact_curvature: fs.exact_curvature,
        prescribed_curvature: fs.prescribed_curvature,
        surface_tension: fs.surface_tension,
        curvature_filter: fs.curvature_filter,
        curvature: fs.curvature,
        capillary_dt_factor: fs.capillary_dt_factor,
        initial,
        compression: fs.compression,
        initial_depth: fs.initial_depth,
        time_scheme: fs.time_scheme,
        kinematic,
        gas,
        front: fs.front.clone(),
    })
}

/// A pool with a meniscus (section `key`): surface tension, gravity and a liquid denser
/// than the gas; its capillary length $\sqrt{\sigma/((\rho_l - \rho_g)g)}$ [m] and gravity.
fn pool(
    fs: &FreeSurfaceSection,
    parsed: &CaseFile,
    invalid: &InvalidFn<'_>,
    key: &str,
) -> Result<(f64, Vec3), CaseError> {
    let Some(sigma) = fs.surface_tension else {
        return Err(invalid(
            0..0,
            key,
            "needs free_surface.surface_tension".into(),
        ));
    };
    let g = Vec3::from(parsed.flow.as_ref().map_or([0.0; 3], |f| f.gravity));
    let rho_l = parsed.flow.as_ref().map_or(0.0, |f| *f.density.get_ref());
    let rho_g = fs.gas.as_ref().map_or(0.0, |g| *g.density.get_ref());
    if g.norm() == 0.0 || rho_l.partial_cmp(&rho_g) != Some(std::cmp::Ordering::Greater) {
        return Err(invalid(
            0..0,
            key,
            format!(
                "needs flow.gravity and a liquid denser than the gas (got |g| = {}, \
                 rho_l = {rho_l}, rho_g = {rho_g})",
                g.norm()
            ),
        ));
    }
    Ok(((sigma / ((rho_l - rho_g) * g.norm())).sqrt(), g))
}

/// `[free_surface.meniscus]` checked against the case: surface tension, gravity, the
/// two patches in `[boundary]`, the plate's numeric contact angle.
fn meniscus_settings(
    m: &MeniscusSection,
    fs: &FreeSurfaceSection,
    parsed: &CaseFile,
    invalid: &InvalidFn<'_>,
) -> Result<Meniscus, CaseError> {
    let key = "free_surface.meniscus";
    let (l_c, g) = pool(fs, parsed, invalid, key)?;
    for (name, k) in [(&m.plate, "plate"), (&m.far, "far")] {
        if !parsed.boundary.contains_key(name.as_str()) {
            return Err(invalid(
                0..0,
                &format!("{key}.{k}"),
                format!("\"{name}\" is not a [boundary] patch of the case"),
            ));
        }
    }
    let angle = match parsed.boundary[m.plate.as_str()].contact_angle {
        Some(super::boundary::ContactAngle::Degrees(a)) => a,
        _ => {
            return Err(invalid(
                0..0,
                &format!("{key}.plate"),
                format!(
                    "boundary.{}.contact_angle must be a number of degrees (the exact \
                     meniscus is the static angle's)",
                    m.plate
                ),
            ))
        }
    };
    let tolerance = m.tolerance.unwrap_or(0.03);
    if tolerance.is_nan() || tolerance <= 0.0 {
        return Err(invalid(
            0..0,
            &format!("{key}.tolerance"),
            format!("must be > 0 (got {tolerance})"),
        ));
    }
    Ok(Meniscus {
        plate: m.plate.clone(),
        far: m.far.clone(),
        angle: angle.to_radians(),
        capillary_length: l_c,
        up: -g / g.norm(),
        tolerance,
    })
}

/// `[free_surface.fibre_meniscus]` checked against the case: surface tension, gravity
/// along the fibre's axis, the fibre in `[[coupling.fixed]]`, its material's angle.
fn fibre_meniscus_settings(
    m: &FibreMeniscusSection,
    fs: &FreeSurfaceSection,
    parsed: &CaseFile,
    invalid: &InvalidFn<'_>,
) -> Result<FibreMeniscus, CaseError> {
    let key = "free_surface.fibre_meniscus";
    let (l_c, g) = pool(fs, parsed, invalid, key)?;
    let Some(body) = parsed.coupling.as_ref().and_then(|c| c.fixed.get(m.body)) else {
        return Err(invalid(
            0..0,
            &format!("{key}.body"),
            format!("{} is not a [[coupling.fixed]] body of the case", m.body),
        ));
    };
    let up = -g / g.norm();
    let axis = Vec3::from(body.axis);
    if axis.norm() == 0.0 || axis.normalize().dot(&up).abs() < 1.0 - 1e-9 {
        return Err(invalid(
            0..0,
            &format!("{key}.body"),
            "the fibre's axis must be parallel to gravity".into(),
        ));
    }
    let angle = parsed
        .particles
        .as_ref()
        .and_then(|p| {
            p.material
                .iter()
                .find(|x| x.get_ref().name == body.material)
        })
        .and_then(|x| x.get_ref().contact_angle)
        .unwrap_or(90.0);
    if !(m.far > body.radius && m.far.is_finite()) {
        return Err(invalid(
            0..0,
            &format!("{key}.far"),
            format!(
                "must be a distance beyond the fibre's radius {} (got {})",
                body.radius, m.far
            ),
        ));
    }
    let tolerance = m.tolerance.unwrap_or(0.03);
    if tolerance.is_nan() || tolerance <= 0.0 {
        return Err(invalid(
            0..0,
            &format!("{key}.tolerance"),
            format!("must be > 0 (got {tolerance})"),
        ));
    }
    Ok(FibreMeniscus {
        point: Vec3::from(body.point),
        radius: body.radius,
        angle: angle.to_radians(),
        far: m.far,
        capillary_length: l_c,
        up,
        tolerance,
    })
}

/// `[free_surface]` checked and resolved (`None` without the section).
pub(super) fn resolve(
    parsed: &CaseFile,
    invalid: &InvalidFn<'_>,
) -> Result<Option<FreeSurfaceSettings>, CaseError> {
    Ok(match &parsed.free_surface {
        None => None,
        Some(fs) => Some(free_surface_settings(fs, parsed, invalid)?),
    })
}
