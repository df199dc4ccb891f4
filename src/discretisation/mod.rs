//! Finite-volume discretisation, split as in OpenFOAM:
//! - [`fvc`]: explicit evaluation of operators on known fields (returns fields);
//! - [`fvm`]: implicit operators (return an [`FvMatrix`], assembled into PETSc).
//!
//! The face geometry used by both is the over-relaxed decomposition
//! $\mathbf S_f = \mathbf E_f + \mathbf T_f$, $\mathbf E_f = \frac{|\mathbf S_f|^2}{\mathbf d\cdot\mathbf S_f}\mathbf d$,
//! with $\mathbf d = \mathbf C_N - \mathbf C_P$ (or $\mathbf c_f - \mathbf C_P$ on a
//! boundary face): the implicit part of a face gradient is
//! $\frac{|\mathbf S_f|^2}{\mathbf d\cdot\mathbf S_f}(\phi_N - \phi_P)$ and the explicit
//! non-orthogonal correction $\mathbf T_f\cdot(\nabla\phi)_f$ (Jasak 1996, §3.3.1.3).

pub mod fv_matrix;
pub mod fvc;
pub mod fvm;

pub use fv_matrix::FvMatrix;

use crate::mesh::{Mesh, Vec3};

/// Per-face geometric factors shared by the operators.
#[derive(Debug, Clone)]
pub struct FaceGeometry {
    /// $|\mathbf S_f|^2 / (\mathbf d\cdot\mathbf S_f)$ for every local face [m].
    pub delta_coeff_area: Vec<f64>,
    /// Non-orthogonal correction vector $\mathbf T_f = \mathbf S_f - \mathbf E_f$ [m²].
    pub correction: Vec<Vec3>,
}

impl FaceGeometry {
    /// Computes the factors of every local face.
    pub fn new(mesh: &Mesh) -> FaceGeometry {
        let n = mesh.n_faces();
        let mut delta_coeff_area = Vec::with_capacity(n);
        let mut correction = Vec::with_capacity(n);
        for f in 0..n {
            let s = mesh.face_area[f];
            let p = mesh.cell_centre[mesh.owner[f]];
            let d = if f < mesh.n_internal {
                mesh.cell_centre[mesh.neighbour[f]] - p
            } else {
                mesh.face_centre[f] - p
            };
            // Guard against d nearly in the face plane (as OpenFOAM: 5% of |d||S|).
            let ds = d.dot(&s).max(0.05 * d.norm() * s.norm());
            let a = s.norm_squared() / ds;
            delta_coeff_area.push(a);
            correction.push(s - a * d);
        }
        FaceGeometry {
            delta_coeff_area,
            correction,
        }
    }
}
