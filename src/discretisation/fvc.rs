//! Explicit operators: evaluate on known fields, return fields.
//!
//! - Linear face interpolation $\phi_f = w\phi_P + (1-w)\phi_N$.
//! - Gauss gradient $(\nabla\phi)_P = \frac1{V_P}\sum_f \phi_f \mathbf S_f$ (first order
//!   on skewed meshes).
//! - Least-squares gradient: minimises $\sum_k w_k(\phi_k - \phi_P - \mathbf d_k\cdot\mathbf g)^2$
//!   over face neighbours and boundary faces with $w_k = |\mathbf d_k|^{-2}$, so
//!   $\mathbf g = G^{-1}\sum_k w_k\mathbf d_k(\phi_k-\phi_P)$, $G = \sum_k w_k \mathbf d_k\mathbf d_k^T$;
//!   exact for linear fields on any polyhedral mesh.
//! - Divergence of a face flux $\frac1{V_P}\sum_f \pm F_f$.
//! - The explicit non-orthogonal part of the Laplacian, $\sum_f \Gamma_f \mathbf T_f\cdot(\nabla\phi)_f$.
//!
//! Gradients are computed on owned cells, then ghost values are exchanged.

use nalgebra::Matrix3;

use super::FaceGeometry;
use crate::fields::{flatten_mut, BoundaryCondition, ScalarField};
use crate::mesh::{Mesh, Vec3};

/// Face values of a field: linear on interior faces, boundary values on the boundary.
pub fn interpolate(mesh: &Mesh, phi: &ScalarField) -> Vec<f64> {
    let mut out = Vec::with_capacity(mesh.n_faces());
    for f in 0..mesh.n_internal {
        let w = mesh.weight[f];
        out.push(w * phi.values[mesh.owner[f]] + (1.0 - w) * phi.values[mesh.neighbour[f]]);
    }
    out.extend_from_slice(&phi.boundary);
    out
}

/// Gauss-linear cell gradient (ghosts exchanged).
pub fn grad_gauss(mesh: &Mesh, phi: &ScalarField) -> Vec<Vec3> {
    let phi_f = interpolate(mesh, phi);
    let mut g = vec![Vec3::zeros(); mesh.n_local()];
    for f in 0..mesh.n_faces() {
        let flux = phi_f[f] * mesh.face_area[f];
        let p = mesh.owner[f];
        if p < mesh.n_owned {
            g[p] += flux;
        }
        if f < mesh.n_internal && mesh.neighbour[f] < mesh.n_owned {
            g[mesh.neighbour[f]] -= flux;
        }
    }
    for c in 0..mesh.n_owned {
        g[c] /= mesh.cell_volume[c];
    }
    mesh.exchange(flatten_mut(&mut g), 3);
    g
}

/// Precomputed least-squares vectors (OpenFOAM's `leastSquaresVectors`).
#[derive(Debug, Clone)]
pub struct LeastSquares {
    /// Owner-side vector $w G_P^{-1}\mathbf d$ of every face.
    owner_vec: Vec<Vec3>,
    /// Neighbour-side vector $w G_N^{-1}(-\mathbf d)$ of interior faces (zero if N is a ghost).
    neighbour_vec: Vec<Vec3>,
}

impl LeastSquares {
    /// Builds the vectors; fails with the cell's gmsh element tag if its stencil is
    /// degenerate (all neighbours in one plane).
    pub fn new(mesh: &Mesh) -> Result<LeastSquares, String> {
        Self::with_neumann(mesh, &vec![false; mesh.patches.len()])
    }

    /// As [`LeastSquares::new`], with the boundary conditions of the field the gradient
    /// is taken of: on patches that fix the normal gradient (zero or fixed gradient,
    /// slip), only the normal part of $\mathbf d$ enters the fit, since such a condition
    /// says nothing about the tangential variation. (With the full $\mathbf d$, a
    /// zero-gradient face value $\phi_b = \phi_P$ offset tangentially from $\mathbf C_P$,
    /// as on tetrahedra, would pollute the gradient at first order.)
    pub fn with_conditions(mesh: &Mesh, bcs: &[BoundaryCondition]) -> Result<LeastSquares, String> {
        let neumann: Vec<bool> = bcs
            .iter()
            .map(|b| !matches!(b, BoundaryCondition::FixedValue))
            .collect();
        Self::with_neumann(mesh, &neumann)
    }

    /// `neumann[patch]`: use the normal part of d only on that patch.
    pub fn with_neumann(mesh: &Mesh, neumann: &[bool]) -> Result<LeastSquares, String> {
        let mut gram = vec![Matrix3::<f64>::zeros(); mesh.n_owned];
        let mut face_neumann = vec![false; mesh.n_faces()];
        for (patch, &nm) in mesh.patches.iter().zip(neumann) {
            for f in patch.faces() {
                face_neumann[f] = nm;
            }
        }
        let d_of = |f: usize| -> Vec3 {
            if face_neumann[f] {
                let n = mesh.face_area[f].normalize();
                mesh.delta[f].dot(&n) * n
            } else {
                mesh.delta[f]
            }
        };
        for f in 0..mesh.n_faces() {
            let d = d_of(f);
            let dd = d * d.transpose() / d.norm_squared();
            if mesh.owner[f] < mesh.n_owned {
                gram[mesh.owner[f]] += dd;
            }
            if f < mesh.n_internal && mesh.neighbour[f] < mesh.n_owned {
                gram[mesh.neighbour[f]] += dd;
            }
        }
        let mut inv = Vec::with_capacity(mesh.n_owned);
        for (c, g) in gram.iter().enumerate() {
            match g.try_inverse() {
                Some(i) => inv.push(i),
                None => {
                    return Err(format!(
                        "least-squares gradient stencil of cell {} (gmsh element {}) is degenerate",
                        mesh.global_id(c),
                        mesh.element_tag[c]
                    ))
                }
            }
        }
        let mut owner_vec = Vec::with_capacity(mesh.n_faces());
        let mut neighbour_vec = Vec::with_capacity(mesh.n_internal);
        for f in 0..mesh.n_faces() {
            let d = d_of(f);
            let w = 1.0 / d.norm_squared();
            let p = mesh.owner[f];
            owner_vec.push(if p < mesh.n_owned {
                w * (inv[p] * d)
            } else {
                Vec3::zeros()
            });
            if f < mesh.n_internal {
                let n = mesh.neighbour[f];
                neighbour_vec.push(if n < mesh.n_owned {
                    -w * (inv[n] * d)
                } else {
                    Vec3::zeros()
                });
            }
        }
        Ok(LeastSquares {
            owner_vec,
            neighbour_vec,
        })
    }

    /// Least-squares cell gradient (ghosts exchanged).
    pub fn grad(&self, mesh: &Mesh, phi: &ScalarField) -> Vec<Vec3> {
        let mut g = vec![Vec3::zeros(); mesh.n_local()];
        for f in 0..mesh.n_internal {
            let (p, n) = (mesh.owner[f], mesh.neighbour[f]);
            let delta = phi.values[n] - phi.values[p];
            if p < mesh.n_owned {
                g[p] += self.owner_vec[f] * delta;
            }
            if n < mesh.n_owned {
                g[n] -= self.neighbour_vec[f] * delta;
            }
        }
        for f in mesh.n_internal..mesh.n_faces() {
            let p = mesh.owner[f];
            g[p] += self.owner_vec[f] * (phi.boundary[f - mesh.n_internal] - phi.values[p]);
        }
        mesh.exchange(flatten_mut(&mut g), 3);
        g
    }
}

/// Divergence of a face flux, $\frac1{V_P}\sum_f \pm F_f$, on owned cells.
pub fn div(mesh: &Mesh, flux: &[f64]) -> Vec<f64> {
    let mut d = vec![0.0; mesh.n_owned];
    for f in 0..mesh.n_faces() {
        let p = mesh.owner[f];
        if p < mesh.n_owned {
            d[p] += flux[f];
        }
        if f < mesh.n_internal && mesh.neighbour[f] < mesh.n_owned {
            d[mesh.neighbour[f]] -= flux[f];
        }
    }
    for c in 0..mesh.n_owned {
        d[c] /= mesh.cell_volume[c];
    }
    d
}

/// The explicit non-orthogonal part of $\int_V\nabla\cdot(\Gamma\nabla\phi)\,dV$:
/// $\sum_f \Gamma_f\mathbf T_f\cdot(\nabla\phi)_f$ per owned cell, with the face
/// gradient interpolated linearly (the owner's gradient on boundary faces).
/// `grad` must hold ghost values.
pub fn laplacian_correction(
    mesh: &Mesh,
    geom: &FaceGeometry,
    gamma_f: &[f64],
    phi: &ScalarField,
    grad: &[Vec3],
) -> Vec<f64> {
    let mut out = vec![0.0; mesh.n_owned];
    for f in 0..mesh.n_internal {
        let (p, q, w) = (mesh.owner[f], mesh.neighbour[f], mesh.weight[f]);
        let c = gamma_f[f] * geom.correction[f].dot(&(w * grad[p] + (1.0 - w) * grad[q]));
        if p < mesh.n_owned {
            out[p] += c;
        }
        if q < mesh.n_owned {
            out[q] -= c;
        }
    }
    // Neumann faces carry their whole prescribed flux in the implicit part.
    for (patch, bc) in mesh.patches.iter().zip(&phi.bcs) {
        if matches!(bc, crate::fields::BoundaryCondition::FixedValue) {
            for f in patch.faces() {
                let p = mesh.owner[f];
                out[p] += gamma_f[f] * geom.correction[f].dot(&grad[p]);
            }
        }
    }
    out
}
