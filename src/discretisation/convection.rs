//! Convection $\int_V \nabla\cdot(F\phi)\,dV = \sum_f F_f\phi_f$ with the face mass flux
//! $F_f = \rho_f\,\mathbf u_f\cdot\mathbf S_f$ (out of the owner).
//!
//! Face value schemes:
//! - `upwind`: $\phi_f = \phi_{up}$ (first order, bounded), fully implicit;
//! - `linear`: $\phi_f = w\phi_P + (1-w)\phi_N$ (second order, central; OpenFOAM's
//!   `Gauss linear`, as icoFoam's cavity uses), fully implicit;
//! - `linear_upwind`: $\phi_f = \phi_{up} + (\nabla\phi)_{up}\cdot(\mathbf c_f - \mathbf C_{up})$
//!   (second order, upwind-biased), implicit upwind plus the explicit difference as a
//!   deferred correction (OpenFOAM's `linearUpwind grad(U)`).
//!
//! Boundary faces: a known face value (Dirichlet, inflow) goes to the right-hand side;
//! a zero-gradient face takes the cell value implicitly on outflow.

use serde::Deserialize;

use super::FvMatrix;
use crate::fields::{BoundaryCondition, ScalarField};
use crate::mesh::{Mesh, Vec3};

/// Face interpolation of the convected velocity.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum ConvectionScheme {
    /// First-order upwind.
    Upwind,
    /// Central differencing.
    Linear,
    /// Second-order upwind with deferred correction.
    #[default]
    LinearUpwind,
}

/// Adds the implicit interior part of $\sum_f F_f\phi_f$ to `m`.
pub fn add_interior(mesh: &Mesh, flux: &[f64], scheme: ConvectionScheme, m: &mut FvMatrix) {
    let n = mesh.n_owned;
    for f in 0..mesh.n_internal {
        let (p, q, flx) = (mesh.owner[f], mesh.neighbour[f], flux[f]);
        let (wp, wq) = match scheme {
            ConvectionScheme::Linear => (mesh.weight[f], 1.0 - mesh.weight[f]),
            _ => {
                if flx >= 0.0 {
                    (1.0, 0.0)
                } else {
                    (0.0, 1.0)
                }
            }
        };
        if p < n {
            m.diag[p] += wp * flx;
        }
        m.upper[f] += wq * flx;
        if q < n {
            m.diag[q] -= wq * flx;
        }
        m.lower[f] -= wp * flx;
    }
}

/// Adds the boundary part of $\sum_f F_f\phi_f$ for one component with conditions
/// `phi.bcs` and boundary values `phi.boundary`.
pub fn add_boundary(mesh: &Mesh, flux: &[f64], phi: &ScalarField, m: &mut FvMatrix) {
    for (patch, bc) in mesh.patches.iter().zip(&phi.bcs) {
        for f in patch.faces() {
            let (p, flx) = (mesh.owner[f], flux[f]);
            let implicit = !matches!(bc, BoundaryCondition::FixedValue) && flx >= 0.0;
            if implicit {
                m.diag[p] += flx;
            } else {
                m.source[p] -= flx * phi.boundary[f - mesh.n_internal];
            }
        }
    }
}

/// The explicit part of linear upwind: $-\sum_f F_f(\nabla\phi)_{up}\cdot(\mathbf c_f-\mathbf C_{up})$
/// per owned cell, to add to the right-hand side. `grad` must hold ghost values.
pub fn linear_upwind_correction(mesh: &Mesh, flux: &[f64], grad: &[Vec3]) -> Vec<f64> {
    let mut out = vec![0.0; mesh.n_owned];
    for f in 0..mesh.n_internal {
        let (p, q, flx) = (mesh.owner[f], mesh.neighbour[f], flux[f]);
        let corr = if flx >= 0.0 {
            grad[p].dot(&(mesh.face_centre[f] - mesh.cell_centre[p]))
        } else {
            // The neighbour's centre as seen from this face (periodic-safe via delta).
            let cq = mesh.cell_centre[p] + mesh.delta[f];
            grad[q].dot(&(mesh.face_centre[f] - cq))
        };
        let c = flx * corr;
        if p < mesh.n_owned {
            out[p] -= c;
        }
        if q < mesh.n_owned {
            out[q] += c;
        }
    }
    out
}
