//! `[evaporation]`: phase change at the free surface ([`crate::evaporation`]), in one of
//! two modes: a prescribed mass flux (`mass_flux`, with `[evaporation.exact]`, the exact
//! constant-flux laws of `evap_constant_flux.csv`), or the flux the vapour's diffusion
//! carries away (`[evaporation.vapour]`, with `[evaporation.vapour.exact]`, the exact
//! planar solution of `evap_arnold_1d_planar.csv`). The section needs a two-phase flow:
//! `[flow]` and `[free_surface]` with `[free_surface.gas]`.

use std::collections::BTreeMap;

use serde::Deserialize;
use toml::Spanned;

use super::{optional_positive, positive_value, CaseError, CaseFile, InvalidFn};

/// `[evaporation]`: the liquid evaporates at its interface (paper Eqs. 1, 3, 4, 30, 42):
/// at a prescribed mass flux per unit interface area without a vapour field (`mass_flux`,
/// the paper's first demonstration), or at the rate the vapour's diffusion sets
/// (`[evaporation.vapour]`). Exactly one of the two.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EvaporationSection {
    /// The evaporation mass flux $\dot m''$ per unit interface area [kg/(m² s)], > 0:
    /// every part of the interface loses liquid at the speed $\dot m''/\rho_l$ (the
    /// constant-flux mode; not with `[evaporation.vapour]`).
    #[schemars(with = "Option<f64>")]
    pub mass_flux: Option<Spanned<f64>>,
    /// Largest fraction of a cell [-], in (0, 1], the interface may recede in one step
    /// (the step limit `evaporation`: $\Delta t \le C\,\Delta x\,\rho_l/\dot m''$; default
    /// 0.2).
    #[serde(default = "default_interface_courant")]
    pub max_interface_courant: f64,
    /// `[evaporation.exact]`: compare the liquid volume and the gas velocity with the
    /// exact laws of a film, cylinder or sphere (verification of the constant-flux mode).
    pub exact: Option<ExactSection>,
    /// `[evaporation.vapour]`: the vapour mass fraction $Y$ transported in the gas
    /// (Eq. 3), saturated at the interface, its diffusive flux setting the evaporation
    /// (Eq. 4).
    pub vapour: Option<VapourSection>,
}

/// `[evaporation.vapour]`: $\partial_t Y + \mathbf u\cdot\nabla Y = D_v\nabla^2 Y$ in the gas
/// (Eq. 3), $Y = Y^\Gamma$ at the interface, and the mass flux
/// $\dot m'' = \rho_g D_v\,\partial_n Y/(1 - Y^\Gamma)$ ($n$ into the liquid; Eq. 4 with the
/// Stefan-flow factor). $Y^\Gamma$ is given (`interface_mass_fraction`) or follows from
/// Clausius–Clapeyron at a given interface temperature (`[evaporation.vapour.clausius_clapeyron]`):
/// exactly one of the two. The vapour density is the gas's (`[free_surface.gas]`).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct VapourSection {
    /// Diffusivity $D_v$ of the vapour in the gas [m²/s], > 0.
    #[schemars(with = "f64")]
    pub diffusivity: Spanned<f64>,
    /// The saturation mass fraction $Y^\Gamma$ at the interface [-], in [0, 1).
    pub interface_mass_fraction: Option<f64>,
    /// `[evaporation.vapour.clausius_clapeyron]`: $Y^\Gamma$ from the interface temperature.
    pub clausius_clapeyron: Option<ClausiusClapeyron>,
    /// The initial $Y$ in the gas [-], an expression of x, y, z (default `"0"`; values in
    /// [0, 1]). Liquid cells hold $Y^\Gamma$.
    pub initial: Option<String>,
    /// Fixed $Y$ [-] on patches, by patch name (e.g. `{ top = 0.0 }`: the far field);
    /// every other patch has zero gradient (outflow, symmetry, walls).
    #[serde(default)]
    #[schemars(extend("x-key" = "patch"))]
    pub boundary: BTreeMap<String, f64>,
    /// Keep the Stefan-flow factor $1/(1 - Y^\Gamma)$ of Eq. 4 (default true; false: the
    /// purely diffusive flux $\rho_g D_v\partial_n Y$).
    #[serde(default = "default_true")]
    pub stefan_flow: bool,
    /// Largest diffusion number $D_v\Delta t/\Delta x_{min}^2$ [-], > 0 (the step limit
    /// `vapour diffusion`; default 1: the implicit solve is stable at any step, this bounds
    /// its time error).
    #[serde(default = "default_diffusion_number")]
    pub max_diffusion_number: f64,
    /// `[evaporation.vapour.exact]`: compare with the exact planar solution (verification).
    pub exact: Option<VapourExact>,
}

fn default_true() -> bool {
    true
}

fn default_diffusion_number() -> f64 {
    1.0
}

/// `[evaporation.vapour.clausius_clapeyron]`: the saturation at the interface from the
/// constant-latent-heat Clausius–Clapeyron relation (the Palmore & Desjardins form the
/// paper cites): $X_v = \exp[-(L M_v/R_u)(1/T_\Gamma - 1/T_b)]$,
/// $Y^\Gamma = X_v M_v/(X_v M_v + (1 - X_v)M_g)$.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ClausiusClapeyron {
    /// Interface temperature $T_\Gamma$ [K], > 0 and below the boiling temperature.
    pub temperature: f64,
    /// Boiling temperature $T_b$ at the ambient pressure [K], > 0.
    pub boiling_temperature: f64,
    /// Latent heat of vaporisation $L$ [J/kg], > 0.
    pub latent_heat: f64,
    /// Molar mass of the vapour $M_v$ [kg/mol], > 0.
    pub vapour_molar_mass: f64,
    /// Molar mass of the (dry) gas $M_g$ [kg/mol], > 0.
    pub gas_molar_mass: f64,
}

/// An exact solution of the vapour mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum VapourProblem {
    /// A planar liquid layer on a wall evaporating into a semi-infinite gas with Stefan
    /// flow (the Arnold problem; `evap_arnold_1d_planar.csv`):
    /// $\sqrt\pi\,\varphi e^{\varphi^2}(1 + \mathrm{erf}\,\varphi) = B_M
    /// = (Y^\Gamma - Y_\infty)/(1 - Y^\Gamma)$, $\dot m'' = \rho_g\varphi\sqrt{D/t}$,
    /// $s(t) = s_0 - 2(\rho_g/\rho_l)\varphi\sqrt{Dt}$,
    /// $Y = Y_\infty + (Y^\Gamma - Y_\infty)\,\mathrm{erfc}(z/(2\sqrt{Dt}) - \varphi)/\mathrm{erfc}(-\varphi)$.
    Planar,
    /// A spherical drop evaporating quasi-steadily by diffusion (the d² law;
    /// `evap_quasisteady_sphere.csv`), the far field $Y_\infty$ on a concentric sphere of
    /// radius $R_\infty$ (`outer_radius`; absent: unbounded):
    /// $R^2 - 2R^3/(3R_\infty) = R_0^2 - 2R_0^3/(3R_\infty) - 2D\rho_g\ln(1 + B_M)t/\rho_l$
    /// ($\rho_g(Y^\Gamma - Y_\infty)$ for $\ln(1 + B_M)$ without the Stefan factor). The run
    /// starts from the steady profile.
    Sphere,
}

/// `[evaporation.vapour.exact]`: a verification case starts from the exact state and is
/// compared with it. `planar`: the run starts at the exact solution's time `start_time`
/// and reports `vapour_mass_flux_error` (the largest relative error of a step's
/// evaporated mass per area and time against the exact mean over that step, over the
/// steps from `rate_from` on), `interface_recession_error` (the recession $s_0 - s$ from
/// the liquid volume against the exact, relative) and `vapour_profile_error` (the
/// largest $|Y - Y_{exact}|$ over the gas cells). `sphere`: reports
/// `radius_squared_error`, the largest $|R^2 - R^2_{exact}|/R_0^2$ while $R \ge$
/// `until` $R_0$, $R$ from the liquid volume ($V/V_0 = (R/R_0)^3$).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct VapourExact {
    /// `planar` or `sphere`.
    pub problem: VapourProblem,
    /// `planar`: the exact solution's time at the case's t = 0 [s], > 0 (its profile is
    /// then resolved).
    pub start_time: Option<f64>,
    /// The interface's distance from the wall (`planar`) or the drop's radius (`sphere`)
    /// at the case's t = 0 [m], > 0.
    pub size: f64,
    /// A point of the wall, or the drop's centre [m] (default the origin).
    #[serde(default)]
    pub origin: [f64; 3],
    /// `planar`: the wall's normal, into the liquid [-], non-zero (default z).
    #[serde(default = "default_axis")]
    pub axis: [f64; 3],
    /// The far-field mass fraction $Y_\infty$ [-], in [0, 1) (default 0).
    #[serde(default)]
    pub far_field: f64,
    /// `sphere`: the radius $R_\infty$ of the far field [m], > `size` (absent: unbounded).
    pub outer_radius: Option<f64>,
    /// `planar`: the run time from which the mass flux of every step is compared [s],
    /// >= 0 (default 0: all steps; the first steps resolve the start's thin profile).
    #[serde(default)]
    pub rate_from: f64,
    /// `sphere`: compare while $R/R_0$ is at least this [-], in (0, 1) (default 0.3).
    #[serde(default = "default_until")]
    pub until: f64,
    /// `planar`: largest relative error of the mass flux accepted [-] (reported as
    /// `vapour_pass` with the other tolerances; absent: not judged).
    pub rate_tolerance: Option<f64>,
    /// `planar`: largest relative error of the recession accepted [-] (absent: not
    /// judged).
    pub position_tolerance: Option<f64>,
    /// `planar`: largest error of the profile accepted [-] (absent: not judged).
    pub profile_tolerance: Option<f64>,
    /// `sphere`: largest `radius_squared_error` accepted [-] (absent: not judged).
    pub radius_tolerance: Option<f64>,
}

fn default_until() -> f64 {
    0.3
}

fn default_interface_courant() -> f64 {
    0.2
}

/// The shape of an evaporating interface with an exact constant-flux solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ExactShape {
    /// A planar film on a wall: $h(t) = h_0 - \dot m'' t/\rho_l$, the gas leaving at
    /// $u_g = \dot m''(1/\rho_g - 1/\rho_l)$ everywhere.
    Film,
    /// A cylinder (a disc in a slab): $R(t) = R_0 - \dot m'' t/\rho_l$,
    /// $u_r = \dot m''(1/\rho_g - 1/\rho_l)R/r$.
    Cylinder,
    /// A sphere: $R(t) = R_0 - \dot m'' t/\rho_l$, $u_r = \dot m''(1/\rho_g - 1/\rho_l)R^2/r^2$.
    Sphere,
}

/// `[evaporation.exact]`: the exact laws of `evap_constant_flux.csv` for a static
/// interface and liquid at rest. The run reports `evaporated_volume_error` (the volume
/// the liquid lost against $V_0(1 - (s/s_0)^k)$, $k$ = 1, 2, 3 for a film, cylinder,
/// sphere, relative to the exact loss); in the band of gas `gas_band` cells off the exact
/// interface, `gas_velocity_error` (the face velocities against the unbounded law,
/// relative to the exact speed at the interface $u_0$; a finite box's outlets bend a
/// radial flow by some per cent, a film's stream is exact), `gas_cell_velocity_error`
/// (the same of the cell velocities) and `gas_flux_error` (the gas flux out of the cells
/// inside the band's middle against $u_0A(t)$: no box changes it).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ExactSection {
    /// `film`, `cylinder` or `sphere`.
    pub shape: ExactShape,
    /// The initial film height $h_0$ or radius $R_0$ [m], > 0.
    #[schemars(with = "f64")]
    pub size: Spanned<f64>,
    /// A point of the wall under the film, the cylinder's axis or the sphere's centre [m]
    /// (default the origin).
    #[serde(default)]
    pub origin: [f64; 3],
    /// The film's normal or the cylinder's axis [-], non-zero (normalised; default z).
    #[serde(default = "default_axis")]
    pub axis: [f64; 3],
    /// The band of gas compared, from and to this many cells off the exact interface
    /// [-], 2 <= inner < outer (default [3, 6]).
    #[serde(default = "default_gas_band")]
    pub gas_band: [f64; 2],
    /// Largest relative error of the evaporated volume accepted [-] (reported as
    /// `evaporation_pass` with `gas_velocity_tolerance`; absent: no pass/fail).
    pub volume_tolerance: Option<f64>,
    /// Largest relative error of the gas velocity accepted [-]: of `gas_velocity_error`
    /// for a film, of `gas_flux_error` for a cylinder or sphere (absent: not judged).
    pub gas_velocity_tolerance: Option<f64>,
}

fn default_axis() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

fn default_gas_band() -> [f64; 2] {
    [3.0, 6.0]
}

/// Checks `[evaporation]`: a two-phase flow to evaporate in, the values in range.
pub fn check(parsed: &CaseFile, invalid: &InvalidFn<'_>) -> Result<(), CaseError> {
    let Some(ev) = &parsed.evaporation else {
        return Ok(());
    };
    let two_phase = parsed.flow.is_some()
        && parsed
            .free_surface
            .as_ref()
            .is_some_and(|fs| fs.gas.is_some() && fs.kinematic.is_none());
    if !two_phase {
        return Err(invalid(
            0..0,
            "evaporation",
            "evaporation needs a two-phase flow: [flow] and [free_surface] with \
             [free_surface.gas]"
                .into(),
        ));
    }
    match (&ev.mass_flux, &ev.vapour) {
        (Some(m), None) => {
            positive_value(m, "evaporation.mass_flux", invalid)?;
        }
        (None, Some(v)) => check_vapour(v, invalid)?,
        (Some(m), Some(_)) => {
            return Err(invalid(
                m.span(),
                "evaporation.mass_flux",
                "a prescribed mass flux and [evaporation.vapour] exclude each other: the \
                 vapour's diffusion sets the flux"
                    .into(),
            ))
        }
        (None, None) => {
            return Err(invalid(
                0..0,
                "evaporation",
                "give the mass flux (`mass_flux`, constant-flux mode) or \
                 [evaporation.vapour] (the vapour's diffusion sets it)"
                    .into(),
            ))
        }
    }
    if ev.exact.is_some() && ev.vapour.is_some() {
        return Err(invalid(
            0..0,
            "evaporation.exact",
            "the constant-flux laws do not apply with [evaporation.vapour]: use \
             [evaporation.vapour.exact]"
                .into(),
        ));
    }
    let c = ev.max_interface_courant;
    if !(c > 0.0 && c <= 1.0) {
        return Err(invalid(
            0..0,
            "evaporation.max_interface_courant",
            format!("must be in (0, 1] (got {c})"),
        ));
    }
    if let Some(ex) = &ev.exact {
        positive_value(&ex.size, "evaporation.exact.size", invalid)?;
        let n = ex.axis;
        if !(n.iter().all(|x| x.is_finite()) && n.iter().any(|&x| x != 0.0)) {
            return Err(invalid(
                0..0,
                "evaporation.exact.axis",
                format!("must be a non-zero vector (got {n:?})"),
            ));
        }
        let [inner, outer] = ex.gas_band;
        if !(inner >= 2.0 && outer > inner && outer.is_finite()) {
            return Err(invalid(
                0..0,
                "evaporation.exact.gas_band",
                format!(
                    "must be [inner, outer] with 2 <= inner < outer (got {:?})",
                    ex.gas_band
                ),
            ));
        }
        for (key, t) in [
            ("volume_tolerance", ex.volume_tolerance),
            ("gas_velocity_tolerance", ex.gas_velocity_tolerance),
        ] {
            optional_positive(t, &format!("evaporation.exact.{key}"), invalid)?;
        }
    }
    Ok(())
}

/// Checks `[evaporation.vapour]`.
fn check_vapour(v: &VapourSection, invalid: &InvalidFn<'_>) -> Result<(), CaseError> {
    positive_value(&v.diffusivity, "evaporation.vapour.diffusivity", invalid)?;
    let fraction = |key: &str, y: f64| {
        if (0.0..1.0).contains(&y) {
            Ok(())
        } else {
            Err(invalid(
                0..0,
                key,
                format!("must be a mass fraction in [0, 1) (got {y})"),
            ))
        }
    };
    match (v.interface_mass_fraction, &v.clausius_clapeyron) {
        (Some(y), None) => fraction("evaporation.vapour.interface_mass_fraction", y)?,
        (None, Some(cc)) => {
            for (key, x) in [
                ("temperature", cc.temperature),
                ("boiling_temperature", cc.boiling_temperature),
                ("latent_heat", cc.latent_heat),
                ("vapour_molar_mass", cc.vapour_molar_mass),
                ("gas_molar_mass", cc.gas_molar_mass),
            ] {
                optional_positive(
                    Some(x),
                    &format!("evaporation.vapour.clausius_clapeyron.{key}"),
                    invalid,
                )?;
            }
            if cc.temperature >= cc.boiling_temperature {
                return Err(invalid(
                    0..0,
                    "evaporation.vapour.clausius_clapeyron.temperature",
                    format!(
                        "must be below the boiling temperature {} K (got {} K): the \
                         interface would boil",
                        cc.boiling_temperature, cc.temperature
                    ),
                ));
            }
        }
        _ => {
            return Err(invalid(
                0..0,
                "evaporation.vapour",
                "give exactly one of `interface_mass_fraction` and \
                 [evaporation.vapour.clausius_clapeyron]"
                    .into(),
            ))
        }
    }
    for (patch, &y) in &v.boundary {
        if !(0.0..=1.0).contains(&y) {
            return Err(invalid(
                0..0,
                &format!("evaporation.vapour.boundary.{patch}"),
                format!("must be a mass fraction in [0, 1] (got {y})"),
            ));
        }
    }
    let d = v.max_diffusion_number;
    if !(d > 0.0 && d.is_finite()) {
        return Err(invalid(
            0..0,
            "evaporation.vapour.max_diffusion_number",
            format!("must be > 0 (got {d})"),
        ));
    }
    if let Some(text) = &v.initial {
        crate::expr::Expr::parse(text)
            .map_err(|e| invalid(0..0, "evaporation.vapour.initial", e))?;
    }
    if let Some(ex) = &v.exact {
        if v.initial.is_some() {
            return Err(invalid(
                0..0,
                "evaporation.vapour.initial",
                "[evaporation.vapour.exact] sets the initial vapour (its exact profile at \
                 start_time): leave `initial` out"
                    .into(),
            ));
        }
        optional_positive(Some(ex.size), "evaporation.vapour.exact.size", invalid)?;
        match ex.problem {
            VapourProblem::Planar => {
                let Some(t0) = ex.start_time else {
                    return Err(invalid(
                        0..0,
                        "evaporation.vapour.exact.start_time",
                        "the planar problem needs the exact solution's time at the start \
                         (its profile at t = 0 is a step)"
                            .into(),
                    ));
                };
                optional_positive(Some(t0), "evaporation.vapour.exact.start_time", invalid)?;
            }
            VapourProblem::Sphere => {
                if let Some(r) = ex.outer_radius {
                    if !(r > ex.size && r.is_finite()) {
                        return Err(invalid(
                            0..0,
                            "evaporation.vapour.exact.outer_radius",
                            format!("must exceed the drop's radius {} (got {r})", ex.size),
                        ));
                    }
                }
                if !(ex.until > 0.0 && ex.until < 1.0) {
                    return Err(invalid(
                        0..0,
                        "evaporation.vapour.exact.until",
                        format!("must be in (0, 1) (got {})", ex.until),
                    ));
                }
            }
        }
        let n = ex.axis;
        if !(n.iter().all(|x| x.is_finite()) && n.iter().any(|&x| x != 0.0)) {
            return Err(invalid(
                0..0,
                "evaporation.vapour.exact.axis",
                format!("must be a non-zero vector (got {n:?})"),
            ));
        }
        fraction("evaporation.vapour.exact.far_field", ex.far_field)?;
        if !(ex.rate_from >= 0.0 && ex.rate_from.is_finite()) {
            return Err(invalid(
                0..0,
                "evaporation.vapour.exact.rate_from",
                format!("must be >= 0 (got {})", ex.rate_from),
            ));
        }
        for (key, t) in [
            ("rate_tolerance", ex.rate_tolerance),
            ("position_tolerance", ex.position_tolerance),
            ("profile_tolerance", ex.profile_tolerance),
            ("radius_tolerance", ex.radius_tolerance),
        ] {
            optional_positive(t, &format!("evaporation.vapour.exact.{key}"), invalid)?;
        }
    }
    Ok(())
}
