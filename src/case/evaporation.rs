//! `[evaporation]`: phase change at the free surface ([`crate::evaporation`]), and
//! `[evaporation.exact]`, the exact constant-flux laws a verification case compares with
//! (`evap_constant_flux.csv`). The section needs a two-phase flow: `[flow]` and
//! `[free_surface]` with `[free_surface.gas]`.

use serde::Deserialize;
use toml::Spanned;

use super::{optional_positive, positive_value, CaseError, CaseFile, InvalidFn};

/// `[evaporation]`: the liquid evaporates at its interface (paper Eqs. 1, 4, 30, 42).
/// Today the constant-flux mode: a prescribed mass flux per unit interface area, without
/// a vapour field (the paper's first demonstration).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EvaporationSection {
    /// The evaporation mass flux $\dot m''$ per unit interface area [kg/(m² s)], > 0:
    /// every part of the interface loses liquid at the speed $\dot m''/\rho_l$.
    #[schemars(with = "f64")]
    pub mass_flux: Spanned<f64>,
    /// Largest fraction of a cell [-], in (0, 1], the interface may recede in one step
    /// (the step limit `evaporation`: $\Delta t \le C\,\Delta x\,\rho_l/\dot m''$; default
    /// 0.2).
    #[serde(default = "default_interface_courant")]
    pub max_interface_courant: f64,
    /// `[evaporation.exact]`: compare the liquid volume and the gas velocity with the
    /// exact laws of a film, cylinder or sphere (verification).
    pub exact: Option<ExactSection>,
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
    positive_value(&ev.mass_flux, "evaporation.mass_flux", invalid)?;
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
