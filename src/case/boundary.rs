//! `[boundary.<patch>]`: the condition of each mesh patch (`"*"` for every patch not
//! named), its kinds and values, and the check that they suit the case's effect: flow
//! kinds with `[flow]`, the others with `[poisson]`, the values they need present and
//! their expressions parsed, contact angles only with surface tension.

use serde::Deserialize;

use super::{CaseError, CaseFile, FlowSettings, InvalidFn, PoissonProblem};
use crate::expr::Expr;

/// A boundary value: a number or an expression (`"exact"` = the exact solution).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(untagged)]
pub enum ValueSpec {
    /// A constant.
    Number(f64),
    /// An expression of x, y, z, t, or `exact`.
    Expression(String),
}

/// How the interface meets a wall (`contact_angle`).
#[derive(Debug, Clone, Copy, Deserialize, schemars::JsonSchema)]
#[serde(untagged)]
pub enum ContactAngle {
    /// A static angle [degrees, through the liquid].
    Degrees(f64),
    /// `"pinned"`: the contact line holds where it starts (a drop on a chemical or
    /// geometric edge, contact-angle hysteresis with the angle inside its range): no
    /// angle is imposed, the interface meets the wall at the angle of its own shape.
    Pinned(Pinned),
}

/// The one word of [`ContactAngle::Pinned`].
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Pinned {
    /// `"pinned"`.
    Pinned,
}

impl std::fmt::Display for ContactAngle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ContactAngle::Degrees(theta) => write!(f, "contact angle {theta} deg"),
            ContactAngle::Pinned(_) => write!(f, "contact line pinned"),
        }
    }
}

/// Boundary condition kinds.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryKind {
    /// Dirichlet (`value` required).
    FixedValue,
    /// Neumann, outward normal gradient (`gradient` required).
    FixedGradient,
    /// Homogeneous Neumann.
    ZeroGradient,
    /// Flow: no-slip wall (u = 0, zero pressure gradient).
    Wall,
    /// Flow: wall moving tangentially (`velocity` required).
    MovingWall,
    /// Flow: free-slip wall (zero normal velocity, zero shear).
    Slip,
    /// Flow: prescribed velocity (`velocity` required).
    Inlet,
    /// Flow: prescribed pressure (`pressure`, default 0), zero-gradient velocity.
    Outlet,
}

impl BoundaryKind {
    /// Name as written in case files.
    pub fn name(self) -> &'static str {
        match self {
            BoundaryKind::FixedValue => "fixed_value",
            BoundaryKind::FixedGradient => "fixed_gradient",
            BoundaryKind::ZeroGradient => "zero_gradient",
            BoundaryKind::Wall => "wall",
            BoundaryKind::MovingWall => "moving_wall",
            BoundaryKind::Slip => "slip",
            BoundaryKind::Inlet => "inlet",
            BoundaryKind::Outlet => "outlet",
        }
    }

    /// True for the kinds a flow case uses.
    pub fn is_flow(self) -> bool {
        matches!(
            self,
            BoundaryKind::Wall
                | BoundaryKind::MovingWall
                | BoundaryKind::Slip
                | BoundaryKind::Inlet
                | BoundaryKind::Outlet
        )
    }
}

/// `[boundary.<patch>]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BoundarySection {
    /// Condition kind: `fixed_value`, `fixed_gradient`, `zero_gradient` with `[poisson]`;
    /// `wall`, `moving_wall`, `slip`, `inlet`, `outlet` with `[flow]`.
    #[serde(rename = "type")]
    pub kind: BoundaryKind,
    /// Face value for `fixed_value` [units of the Poisson field]: a number, an expression
    /// of x, y, z, or `"exact"` (the exact solution).
    pub value: Option<ValueSpec>,
    /// Outward normal gradient for `fixed_gradient` [units of the Poisson field / m].
    pub gradient: Option<ValueSpec>,
    /// Velocity components for `moving_wall` and `inlet` [m/s]: numbers or expressions
    /// of x, y, z (evaluated once, at t = 0); a moving wall keeps only the part in its
    /// plane.
    pub velocity: Option<[ValueSpec; 3]>,
    /// Static pressure $p$ for `outlet` [Pa]: a number or an expression of x, y, z
    /// (default 0).
    pub pressure: Option<ValueSpec>,
    /// Static contact angle [degrees, through the liquid] of a `wall`, `moving_wall` or
    /// `slip` patch of a free-surface case with surface tension (absent: 90°, the
    /// zero-gradient fraction's angle). It sets the slope of the interface's heights at
    /// the wall (Afkhami & Bussmann 2008's ghost heights, [`crate::interface::heights`]).
    /// `"pinned"` (a plane wall): the contact line stays where the initial liquid met the
    /// wall and the angle is the interface's own (the ghost heights meet the wall at the
    /// line).
    pub contact_angle: Option<ContactAngle>,
}

/// Every `[boundary.<patch>]` checked against the resolved effects.
pub(super) fn check(
    parsed: &CaseFile,
    flow: Option<&FlowSettings>,
    poisson: Option<&PoissonProblem>,
    invalid: &InvalidFn<'_>,
) -> Result<(), CaseError> {
    for (name, bc) in &parsed.boundary {
        let key = format!("boundary.{name}");
        if flow.is_some() != bc.kind.is_flow() {
            let allowed = if flow.is_some() {
                "wall, moving_wall, slip, inlet, outlet"
            } else {
                "fixed_value, fixed_gradient, zero_gradient"
            };
            return Err(invalid(
                0..0,
                &format!("{key}.type"),
                format!(
                    "{:?} is not a boundary type of this case's effect (allowed: {allowed})",
                    bc.kind
                ),
            ));
        }
        if matches!(bc.kind, BoundaryKind::MovingWall | BoundaryKind::Inlet)
            && bc.velocity.is_none()
        {
            return Err(invalid(
                0..0,
                &key,
                format!("{:?} needs `velocity`", bc.kind),
            ));
        }
        if let Some(angle) = bc.contact_angle {
            let key = format!("{key}.contact_angle");
            let has_tension = parsed
                .free_surface
                .as_ref()
                .is_some_and(|fs| fs.surface_tension.is_some());
            if !has_tension {
                return Err(invalid(
                    0..0,
                    &key,
                    "needs [free_surface] with surface_tension".into(),
                ));
            }
            if !matches!(
                bc.kind,
                BoundaryKind::Wall | BoundaryKind::MovingWall | BoundaryKind::Slip
            ) {
                return Err(invalid(
                    0..0,
                    &key,
                    format!(
                        "only on wall, moving_wall or slip patches (this one is {})",
                        bc.kind.name()
                    ),
                ));
            }
            match angle {
                ContactAngle::Degrees(theta) if !(theta > 0.0 && theta < 180.0) => {
                    return Err(invalid(
                        0..0,
                        &key,
                        format!(
                            "must be strictly between 0 and 180 degrees, or \"pinned\" (got {theta})"
                        ),
                    ));
                }
                _ => {}
            }
        }
        for v in bc.velocity.iter().flatten().chain(bc.pressure.iter()) {
            if let ValueSpec::Expression(s) = v {
                Expr::parse(s).map_err(|m| invalid(0..0, &key, m))?;
            }
        }
        match bc.kind {
            BoundaryKind::FixedValue if bc.value.is_none() => {
                return Err(invalid(0..0, &key, "fixed_value needs `value`".into()))
            }
            BoundaryKind::FixedGradient if bc.gradient.is_none() => {
                return Err(invalid(
                    0..0,
                    &key,
                    "fixed_gradient needs `gradient`".into(),
                ))
            }
            _ => {}
        }
        for (what, v) in [("value", &bc.value), ("gradient", &bc.gradient)] {
            if let Some(ValueSpec::Expression(s)) = v {
                if s == "exact" {
                    let has_exact = poisson.is_some_and(|p| p.exact.is_some());
                    if !has_exact {
                        return Err(invalid(
                            0..0,
                            &format!("{key}.{what}"),
                            "`exact` needs poisson.exact_solution".into(),
                        ));
                    }
                } else {
                    Expr::parse(s).map_err(|m| invalid(0..0, &format!("{key}.{what}"), m))?;
                }
            }
        }
    }
    Ok(())
}
