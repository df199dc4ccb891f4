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

pub mod convection;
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
            let d = mesh.delta[f];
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

#[cfg(test)]
mod tests {
    //! Operator verification on the committed meshes (every cell type): exactness for
    //! linear fields, closure, and the over-relaxed decomposition.
    use super::*;
    use crate::fields::{BoundaryCondition, ScalarField};
    use crate::linalg::test_session;
    use std::path::Path;

    const MESHES: [&str; 5] = [
        "hex_box_4.msh",
        "hex_box_4_bin.msh",
        "tet_box_4.msh",
        "distorted_hex_box_4.msh",
        "mixed_box_4.msh",
    ];

    fn mesh(name: &str, s: &crate::linalg::Session) -> Mesh {
        let p = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("meshes")
            .join(name);
        Mesh::read(&p, s.world()).unwrap()
    }

    fn linear(mesh: &Mesh, g: Vec3) -> ScalarField {
        let f = |x: &Vec3| 1.5 + g.dot(x);
        let mut phi = ScalarField::new(
            "phi",
            mesh,
            vec![BoundaryCondition::FixedValue; mesh.patches.len()],
        );
        for c in 0..mesh.n_local() {
            phi.values[c] = f(&mesh.cell_centre[c]);
        }
        for k in 0..phi.boundary.len() {
            phi.boundary[k] = f(&mesh.face_centre[mesh.n_internal + k]);
        }
        phi
    }

    #[test]
    fn least_squares_gradient_exact_for_linear_fields() {
        let s = test_session();
        let g = Vec3::new(2.0, -3.0, 0.5);
        for name in MESHES {
            let m = mesh(name, &s);
            let phi = linear(&m, g);
            let grad = fvc::LeastSquares::new(&m).unwrap().grad(&m, &phi);
            for c in 0..m.n_owned {
                assert!(
                    (grad[c] - g).norm() < 1e-11,
                    "{name}: cell {c}: {}",
                    grad[c]
                );
            }
        }
    }

    #[test]
    fn gauss_gradient_exact_for_linear_fields_on_uniform_hexahedra() {
        let s = test_session();
        let g = Vec3::new(2.0, -3.0, 0.5);
        let m = mesh("hex_box_4.msh", &s);
        let grad = fvc::grad_gauss(&m, &linear(&m, g));
        for c in 0..m.n_owned {
            assert!((grad[c] - g).norm() < 1e-12, "cell {c}: {}", grad[c]);
        }
    }

    #[test]
    fn cells_are_closed_and_divergence_of_uniform_flux_vanishes() {
        let s = test_session();
        let u = Vec3::new(0.3, -1.1, 2.0);
        for name in MESHES {
            let m = mesh(name, &s);
            let flux: Vec<f64> = m.face_area.iter().map(|a| u.dot(a)).collect();
            let d = fvc::div(&m, &flux);
            let scale = u.norm()
                / m.cell_volume[..m.n_owned]
                    .iter()
                    .copied()
                    .fold(f64::MAX, f64::min)
                    .cbrt();
            for c in 0..m.n_owned {
                assert!(
                    d[c].abs() < 1e-12 * scale,
                    "{name}: div = {} in cell {c}",
                    d[c]
                );
            }
            // The boxes are unit cubes (the distorted block is not).
            let vol: f64 = m.sum(m.cell_volume[..m.n_owned].iter().sum());
            if !name.starts_with("distorted") {
                assert!((vol - 1.0).abs() < 1e-12, "{name}: volume {vol}");
            }
        }
    }

    /// The implicit part plus the explicit correction with the exact gradient gives the
    /// exact face flux of a linear field, so its discrete Laplacian vanishes on every mesh.
    #[test]
    fn laplacian_with_correction_exact_for_linear_fields() {
        let s = test_session();
        let g = Vec3::new(2.0, -3.0, 0.5);
        for name in MESHES {
            let m = mesh(name, &s);
            let geom = FaceGeometry::new(&m);
            let gamma = vec![1.7; m.n_faces()];
            let phi = linear(&m, g);
            let a = fvm::laplacian(&m, &geom, &gamma, &phi);
            let grad = vec![g; m.n_local()];
            let corr = fvc::laplacian_correction(&m, &geom, &gamma, &phi, &grad);
            let r = a.residual(&m, &phi.values);
            for c in 0..m.n_owned {
                let res = r[c] + corr[c];
                assert!(res.abs() < 1e-12, "{name}: residual {res} in cell {c}");
            }
        }
    }

    /// On uniform hexahedra the two-point flux is exact for quadratics: interior rows
    /// of -laplacian(x^2 + y^2) give -4 V.
    #[test]
    fn laplacian_of_quadratic_on_uniform_hexahedra() {
        let s = test_session();
        let m = mesh("hex_box_4.msh", &s);
        let geom = FaceGeometry::new(&m);
        let gamma = vec![1.0; m.n_faces()];
        let mut phi = linear(&m, Vec3::zeros());
        for c in 0..m.n_local() {
            let x = m.cell_centre[c];
            phi.values[c] = x.x * x.x + x.y * x.y;
        }
        let a = fvm::laplacian(&m, &geom, &gamma, &phi);
        let r = a.residual(&m, &phi.values);
        for c in 0..m.n_owned {
            let interior = m.faces_of(c).iter().all(|&f| f < m.n_internal);
            if interior {
                let lap = -r[c];
                assert!(
                    (lap + 4.0 * m.cell_volume[c]).abs() < 1e-13,
                    "cell {c}: {lap}"
                );
            }
        }
    }
}
