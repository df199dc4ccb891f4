//! Velocity and pressure conditions of the flow, per patch, from `[boundary.<patch>]`.
//!
//! | kind        | velocity                         | pressure                     |
//! |-------------|----------------------------------|------------------------------|
//! | wall        | $\mathbf u = 0$                  | zero gradient (flux fixed)   |
//! | moving_wall | $\mathbf u = \mathbf u_w$        | zero gradient                |
//! | slip        | $\mathbf u_b = \mathbf u_P - (\mathbf u_P\cdot\hat n)\hat n$ (lagged) | zero gradient |
//! | inlet       | $\mathbf u = \mathbf u_{in}(x, y, z)$ | zero gradient           |
//! | outlet      | zero gradient                    | $p = p_{out}$                |
//!
//! Every velocity kind but the outlet fixes the face flux $\mathbf u_b\cdot\mathbf S_f$,
//! so the pressure has a zero-gradient (fixed-flux) condition there; only outlets fix p.

use super::FlowError;
use crate::case::{BoundaryKind, Case, ValueSpec};
use crate::expr::Expr;
use crate::fields::BoundaryCondition;
use crate::mesh::{Mesh, Vec3};

/// The velocity condition of one patch.
#[derive(Debug, Clone, PartialEq)]
pub enum VelocityBc {
    /// Fixed face velocities (wall, moving wall, inlet).
    Fixed,
    /// Free slip.
    Slip,
    /// Zero gradient with a fixed pressure.
    Outlet,
}

/// Conditions of all patches with their face values.
#[derive(Debug, Clone)]
pub struct FlowBoundaries {
    /// Velocity condition per patch.
    pub velocity: Vec<VelocityBc>,
    /// Prescribed face velocity of `Fixed` patches (indexed like boundary values).
    pub fixed_velocity: Vec<Vec3>,
    /// Pressure condition per patch.
    pub pressure: Vec<BoundaryCondition>,
    /// Prescribed face pressure of outlets.
    pub fixed_pressure: Vec<f64>,
    /// True if some patch fixes the pressure level.
    pub pressure_fixed: bool,
}

fn eval(spec: &ValueSpec, p: &Vec3, what: &str) -> Result<f64, FlowError> {
    match spec {
        ValueSpec::Number(v) => Ok(*v),
        ValueSpec::Expression(s) => Expr::parse(s)
            .map(|e| e.eval(p, 0.0))
            .map_err(|m| FlowError::Input(format!("{what}: {m}"))),
    }
}

impl FlowBoundaries {
    /// Resolves the case's sections against the mesh patches.
    pub fn new(mesh: &Mesh, case: &Case) -> Result<FlowBoundaries, FlowError> {
        case.check_boundary_names(mesh).map_err(FlowError::Input)?;
        let nb = mesh.n_faces() - mesh.n_internal;
        let mut fb = FlowBoundaries {
            velocity: Vec::new(),
            fixed_velocity: vec![Vec3::zeros(); nb],
            pressure: Vec::new(),
            fixed_pressure: vec![0.0; nb],
            pressure_fixed: false,
        };
        for patch in &mesh.patches {
            let bc = case
                .boundary_section(mesh, &patch.name)
                .map_err(FlowError::Input)?;
            let key = format!("boundary.{}", patch.name);
            let (u, p) = match bc.kind {
                BoundaryKind::Wall => (VelocityBc::Fixed, BoundaryCondition::ZeroGradient),
                BoundaryKind::MovingWall | BoundaryKind::Inlet => {
                    let spec = bc.velocity.as_ref().ok_or_else(|| {
                        FlowError::Input(format!("{key}: {:?} needs `velocity`", bc.kind))
                    })?;
                    for f in patch.faces() {
                        let x = &mesh.face_centre[f];
                        let mut v = Vec3::zeros();
                        for k in 0..3 {
                            v[k] = eval(&spec[k], x, &key)?;
                        }
                        if bc.kind == BoundaryKind::MovingWall {
                            // A wall moves in its own plane: drop any normal part.
                            let n = mesh.face_area[f].normalize();
                            v -= v.dot(&n) * n;
                        }
                        fb.fixed_velocity[f - mesh.n_internal] = v;
                    }
                    (VelocityBc::Fixed, BoundaryCondition::ZeroGradient)
                }
                BoundaryKind::Slip => (VelocityBc::Slip, BoundaryCondition::ZeroGradient),
                BoundaryKind::Outlet => {
                    let spec = bc.pressure.clone().unwrap_or(ValueSpec::Number(0.0));
                    for f in patch.faces() {
                        fb.fixed_pressure[f - mesh.n_internal] =
                            eval(&spec, &mesh.face_centre[f], &key)?;
                    }
                    fb.pressure_fixed = true;
                    (VelocityBc::Outlet, BoundaryCondition::FixedValue)
                }
                other => {
                    return Err(FlowError::Input(format!(
                        "{key}: {other:?} is not a flow boundary type (wall, moving_wall, slip, inlet, outlet)"
                    )))
                }
            };
            fb.velocity.push(u);
            fb.pressure.push(p);
        }
        // Any patch on any rank may hold the outlet.
        fb.pressure_fixed = mesh.max(if fb.pressure_fixed { 1.0 } else { 0.0 }) > 0.0;
        Ok(fb)
    }

    /// Component conditions of the velocity: Dirichlet on fixed and slip patches (slip
    /// values lagged), zero gradient on outlets.
    pub fn component_conditions(&self) -> Vec<BoundaryCondition> {
        self.velocity
            .iter()
            .map(|v| match v {
                VelocityBc::Outlet => BoundaryCondition::ZeroGradient,
                _ => BoundaryCondition::FixedValue,
            })
            .collect()
    }

    /// Boundary velocity values from the cell values.
    pub fn update_velocity(&self, mesh: &Mesh, u: &[Vec3], boundary: &mut [Vec3]) {
        for (patch, bc) in mesh.patches.iter().zip(&self.velocity) {
            for f in patch.faces() {
                let k = f - mesh.n_internal;
                let up = u[mesh.owner[f]];
                boundary[k] = match bc {
                    VelocityBc::Fixed => self.fixed_velocity[k],
                    VelocityBc::Outlet => up,
                    VelocityBc::Slip => {
                        let n = mesh.face_area[f].normalize();
                        up - up.dot(&n) * n
                    }
                };
            }
        }
    }

    /// True if the patch's face flux is prescribed (every kind but the outlet).
    pub fn flux_fixed(&self, patch: usize) -> bool {
        self.velocity[patch] != VelocityBc::Outlet
    }

    /// Conditions for a scalar carried by the flow: zero gradient where the face flux is
    /// prescribed (walls, inlets, slip), a fixed value on the open patches (outlets).
    pub fn scalar_conditions(&self) -> Vec<BoundaryCondition> {
        (0..self.velocity.len())
            .map(|i| {
                if self.flux_fixed(i) {
                    BoundaryCondition::ZeroGradient
                } else {
                    BoundaryCondition::FixedValue
                }
            })
            .collect()
    }

    /// Per boundary face (indexed like boundary values): true on the open patches.
    pub fn open_faces(&self, mesh: &Mesh) -> Vec<bool> {
        let mut open = vec![false; mesh.n_faces() - mesh.n_internal];
        for (i, patch) in mesh.patches.iter().enumerate() {
            if !self.flux_fixed(i) {
                for f in patch.faces() {
                    open[f - mesh.n_internal] = true;
                }
            }
        }
        open
    }
}
