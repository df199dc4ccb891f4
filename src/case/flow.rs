//! `[flow]` (incompressible Navier–Stokes) and `[time]`, and their check: the
//! properties positive, the correctors in range, the time scheme allowed with a free
//! surface, `[time]` present with `[flow]` (and only with a transient effect); the
//! resolved [`FlowSettings`] and the step limits of `[time]` ([`TimeLimits`]).

use serde::Deserialize;
use toml::Spanned;

use super::{positive_value, yes, CaseError, CaseFile, InvalidFn, ValueSpec};
use crate::expr::Expr;

/// Time integration of the flow.
#[derive(
    Debug, Clone, Copy, Deserialize, PartialEq, Eq, Default, serde::Serialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum TimeScheme {
    /// Backward Euler (first order).
    Euler,
    /// Second-order backward differences (Euler on the first step).
    #[default]
    Bdf2,
}

/// `[flow]`: incompressible Navier–Stokes (paper Eqs. 1–2 with constant density).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FlowSection {
    /// Density $\rho$ [kg/m³], > 0 (with `[free_surface]`: the liquid's).
    #[schemars(with = "f64")]
    pub density: Spanned<f64>,
    /// Dynamic viscosity $\mu$ [Pa s], > 0 (with `[free_surface]`: the liquid's).
    #[schemars(with = "f64")]
    pub viscosity: Spanned<f64>,
    /// Gravity [m/s²] (default zero).
    #[serde(default)]
    pub gravity: [f64; 3],
    /// Convection scheme of the momentum equation.
    #[serde(default)]
    pub convection: crate::discretisation::convection::ConvectionScheme,
    /// Time scheme (default `bdf2`; with a `[free_surface]` only `euler`, its default
    /// there: the explicit interface transport is first order in its coupling).
    pub time_scheme: Option<TimeScheme>,
    /// PISO pressure correctors per outer iteration [-] (1..=10).
    #[serde(default = "default_piso")]
    #[schemars(with = "i64")]
    pub correctors: Spanned<i64>,
    /// PIMPLE outer iterations per time step [-] (1..=50).
    #[serde(default = "default_outer")]
    #[schemars(with = "i64")]
    pub outer_correctors: Spanned<i64>,
    /// Stop the outer iterations once one changes u by less than this, relative to
    /// max |u| [-], in [0, 1) (0: always run all `outer_correctors`).
    #[serde(default)]
    pub outer_tolerance: f64,
    /// A step whose continuity error (the summed |net flux| of the cells over the summed
    /// |face flux|) exceeds this stops the run (diverging or unconverged pressure) [-].
    #[serde(default = "default_max_continuity")]
    pub max_continuity_error: f64,
    /// Relative tolerance of the pressure solves before the last corrector of each outer
    /// iteration [-], in (0, 1) (OpenFOAM's `p` relTol; the last uses `-p_ksp_rtol`,
    /// OpenFOAM's `pFinal`; absent: every solve uses `-p_ksp_rtol`).
    pub pressure_relative_tolerance: Option<f64>,
    /// Non-orthogonal corrections of each pressure solve [-] (0..=10; larger values are
    /// taken as 10).
    #[serde(default)]
    pub non_orthogonal_correctors: usize,
    /// Solve the momentum predictor (else start the correctors from the old velocity).
    #[serde(default = "yes")]
    pub momentum_predictor: bool,
    /// Initial velocity components [m/s], numbers or expressions of x, y, z (default
    /// zero).
    pub initial_velocity: Option<[ValueSpec; 3]>,
    /// Initial static pressure $p$ [Pa], a number or an expression of x, y, z (default
    /// 0).
    pub initial_pressure: Option<ValueSpec>,
    /// Exact velocity [m/s], expressions of x, y, z, t: enables `velocity_l2_error`.
    pub exact_velocity: Option<[String; 3]>,
}

fn default_max_continuity() -> f64 {
    1e-6
}

fn default_piso() -> Spanned<i64> {
    Spanned::new(0..0, 2)
}

fn default_outer() -> Spanned<i64> {
    Spanned::new(0..0, 1)
}

/// `[time]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TimeSection {
    /// End time [s], > 0.
    #[schemars(with = "f64")]
    pub end_time: Spanned<f64>,
    /// Time step [s], > 0 (the initial one when `max_courant` is set). Required with
    /// `[flow]`; particle-only cases take theirs from `[particles]`.
    #[schemars(with = "Option<f64>")]
    pub dt: Option<Spanned<f64>>,
    /// Adapt dt to keep the Courant number below this [-] (0 < Co ≤ 10; ≤ 1 with a
    /// free surface; absent: fixed dt).
    #[schemars(with = "Option<f64>")]
    pub max_courant: Option<Spanned<f64>>,
    /// Largest step when adapting [s] (default: 10 dt).
    pub max_dt: Option<f64>,
    /// Write fields every this much simulated time [s] (default: only the end).
    pub write_interval: Option<f64>,
}

/// The step limits of a case's `[time]` section (kinematic runs share this type).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeLimits {
    /// The fixed (or first) step [s].
    pub dt: f64,
    /// Courant limit, if the step adapts.
    pub max_courant: Option<f64>,
    /// Largest adapted step [s].
    pub max_dt: f64,
}

/// `[flow]` and `[time]` validated.
#[derive(Debug, Clone)]
pub struct FlowSettings {
    /// Density [kg/m³].
    pub density: f64,
    /// Dynamic viscosity [Pa s].
    pub viscosity: f64,
    /// Gravity [m/s²].
    pub gravity: [f64; 3],
    /// Convection scheme.
    pub convection: crate::discretisation::convection::ConvectionScheme,
    /// Time scheme.
    pub time_scheme: TimeScheme,
    /// PISO correctors.
    pub correctors: usize,
    /// Most PIMPLE outer iterations.
    pub outer_correctors: usize,
    /// Relative velocity change that ends the outer iterations.
    pub outer_tolerance: f64,
    /// Continuity error that stops the run.
    pub max_continuity_error: f64,
    /// Pressure rtol of non-final correctors.
    pub pressure_relative_tolerance: Option<f64>,
    /// Pressure non-orthogonal corrections.
    pub non_orthogonal_correctors: usize,
    /// Solve the momentum predictor.
    pub momentum_predictor: bool,
    /// Initial velocity.
    pub initial_velocity: [ValueSpec; 3],
    /// Initial pressure.
    pub initial_pressure: ValueSpec,
    /// Exact velocity (x, y, z, t).
    pub exact_velocity: Option<[Expr; 3]>,
    /// End time [s].
    pub end_time: f64,
    /// (Initial) time step [s].
    pub dt: f64,
    /// Courant limit for adaptive stepping.
    pub max_courant: Option<f64>,
    /// Largest adaptive step [s].
    pub max_dt: f64,
    /// Output interval [s].
    pub write_interval: Option<f64>,
}

/// `[time]`: the end time and the step limits; `max_courant` at most `co_limit` (`why`
/// says for what), `dt` required (`effect` names the section that needs it).
pub(super) fn time_limits(
    tm: &TimeSection,
    co_limit: f64,
    why: &str,
    effect: &str,
    invalid: &InvalidFn<'_>,
) -> Result<(f64, TimeLimits), CaseError> {
    let positive = |v: &Spanned<f64>, key: &str| positive_value(v, key, invalid);
    let end_time = positive(&tm.end_time, "time.end_time")?;
    let dt = match &tm.dt {
        Some(dt) => positive(dt, "time.dt")?,
        None => {
            return Err(invalid(
                0..0,
                "time.dt",
                format!("is required with {effect}"),
            ))
        }
    };
    let max_courant = match &tm.max_courant {
        None => None,
        Some(c) => {
            let x = positive(c, "time.max_courant")?;
            if x > co_limit {
                return Err(invalid(
                    c.span(),
                    "time.max_courant",
                    format!("must be <= {co_limit}{why} (got {x})"),
                ));
            }
            Some(x)
        }
    };
    Ok((
        end_time,
        TimeLimits {
            dt,
            max_courant,
            max_dt: tm.max_dt.unwrap_or(10.0 * dt),
        },
    ))
}

/// `[flow]` and `[time]` checked and resolved (`None` without `[flow]`).
pub(super) fn resolve(
    parsed: &CaseFile,
    invalid: &InvalidFn<'_>,
) -> Result<Option<FlowSettings>, CaseError> {
    let flow = match (&parsed.flow, &parsed.time) {
        (None, None) => None,
        (Some(_), None) => {
            return Err(invalid(
                0..0,
                "time",
                "[flow] needs a [time] section".into(),
            ))
        }
        (None, Some(_)) if parsed.particles.is_some() || parsed.free_surface.is_some() => None,
        (None, Some(_)) => {
            return Err(invalid(
                0..0,
                "time",
                "[time] without a transient effect ([flow] or [particles])".into(),
            ))
        }
        (Some(fl), Some(tm)) => {
            let positive = |v: &Spanned<f64>, key: &str| positive_value(v, key, invalid);
            let ranged =
                |v: &Spanned<i64>, key: &str, lo: i64, hi: i64| -> Result<usize, CaseError> {
                    let x = *v.get_ref();
                    if (lo..=hi).contains(&x) {
                        Ok(x as usize)
                    } else {
                        Err(invalid(
                            v.span(),
                            key,
                            format!("must be between {lo} and {hi} (got {x})"),
                        ))
                    }
                };
            let density = positive(&fl.density, "flow.density")?;
            let viscosity = positive(&fl.viscosity, "flow.viscosity")?;
            let (end_time, limits) = time_limits(tm, 10.0, "", "[flow]", invalid)?;
            let exact_velocity = match &fl.exact_velocity {
                None => None,
                Some([a, b, c]) => {
                    let e = |t: &str| {
                        Expr::parse(t).map_err(|m| invalid(0..0, "flow.exact_velocity", m))
                    };
                    Some([e(a)?, e(b)?, e(c)?])
                }
            };
            let zero = || ValueSpec::Number(0.0);
            Some(FlowSettings {
                density,
                viscosity,
                gravity: fl.gravity,
                convection: fl.convection,
                time_scheme: match (fl.time_scheme, parsed.free_surface.is_some()) {
                    (None, false) => TimeScheme::Bdf2,
                    (None, true) | (Some(TimeScheme::Euler), _) => TimeScheme::Euler,
                    (Some(TimeScheme::Bdf2), true) => {
                        return Err(invalid(
                            0..0,
                            "flow.time_scheme",
                            "a free-surface flow steps with \"euler\" (its density and \
                                 mass flux come from one explicit interface step)"
                                .into(),
                        ))
                    }
                    (Some(s), false) => s,
                },
                correctors: ranged(&fl.correctors, "flow.correctors", 1, 10)?,
                outer_correctors: ranged(&fl.outer_correctors, "flow.outer_correctors", 1, 50)?,
                outer_tolerance: if (0.0..1.0).contains(&fl.outer_tolerance) {
                    fl.outer_tolerance
                } else {
                    return Err(invalid(
                        0..0,
                        "flow.outer_tolerance",
                        format!("must be in [0, 1) (got {})", fl.outer_tolerance),
                    ));
                },
                non_orthogonal_correctors: fl.non_orthogonal_correctors.min(10),
                momentum_predictor: fl.momentum_predictor,
                initial_velocity: fl
                    .initial_velocity
                    .clone()
                    .unwrap_or([zero(), zero(), zero()]),
                initial_pressure: fl.initial_pressure.clone().unwrap_or(zero()),
                exact_velocity,
                max_continuity_error: fl.max_continuity_error,
                pressure_relative_tolerance: match fl.pressure_relative_tolerance {
                    Some(r) if !(r > 0.0 && r < 1.0) => {
                        return Err(invalid(
                            0..0,
                            "flow.pressure_relative_tolerance",
                            format!("must be in (0, 1) (got {r})"),
                        ))
                    }
                    other => other,
                },
                end_time,
                dt: limits.dt,
                max_courant: limits.max_courant,
                max_dt: limits.max_dt,
                write_interval: tm.write_interval,
            })
        }
    };
    Ok(flow)
}
