//! Implicit operators: return the [`FvMatrix`] of a term.
//!
//! `laplacian` discretises $-\int_V \nabla\cdot(\Gamma\nabla\phi)\,dV$ (sign chosen so
//! the matrix is symmetric positive definite, as CG requires):
//! $\sum_f \Gamma_f \frac{|\mathbf S_f|^2}{\mathbf d\cdot\mathbf S_f}(\phi_P - \phi_N)$,
//! with the boundary conditions folded in:
//! - fixed value $\phi_b$: $a_b = \Gamma_f|\mathbf S_f|^2/(\mathbf d\cdot\mathbf S_f)$ on
//!   the diagonal, $a_b\phi_b$ on the right;
//! - fixed gradient $g$: $\Gamma_f|\mathbf S_f| g$ on the right (outward flux);
//! - zero gradient: nothing.
//!
//! The explicit non-orthogonal part lives in [`super::fvc::laplacian_correction`] and is
//! added to the right-hand side by the caller (deferred correction).

use super::{FaceGeometry, FvMatrix};
use crate::fields::{BoundaryCondition, ScalarField};
use crate::mesh::Mesh;

/// Matrix of $-\nabla\cdot(\Gamma\nabla\phi)$ with `phi`'s boundary conditions.
pub fn laplacian(mesh: &Mesh, geom: &FaceGeometry, gamma_f: &[f64], phi: &ScalarField) -> FvMatrix {
    let mut m = FvMatrix::new(mesh);
    for f in 0..mesh.n_internal {
        let a = gamma_f[f] * geom.delta_coeff_area[f];
        let (p, n) = (mesh.owner[f], mesh.neighbour[f]);
        if p < mesh.n_owned {
            m.diag[p] += a;
        }
        if n < mesh.n_owned {
            m.diag[n] += a;
        }
        m.upper[f] = -a;
        m.lower[f] = -a;
    }
    for (patch, bc) in mesh.patches.iter().zip(&phi.bcs) {
        for (k, f) in patch.faces().enumerate() {
            let p = mesh.owner[f];
            match bc {
                BoundaryCondition::FixedValue => {
                    let a = gamma_f[f] * geom.delta_coeff_area[f];
                    m.diag[p] += a;
                    m.source[p] += a * phi.boundary[f - mesh.n_internal];
                }
                BoundaryCondition::FixedGradient(g) => {
                    m.source[p] += gamma_f[f] * mesh.face_area[f].norm() * g[k];
                }
                BoundaryCondition::ZeroGradient => {}
            }
        }
    }
    m
}
