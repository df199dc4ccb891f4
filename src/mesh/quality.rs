//! Mesh quality metrics, reduced over all ranks.
//!
//! - non-orthogonality: angle between $\mathbf d = \mathbf C_N - \mathbf C_P$ (or
//!   $\mathbf c_f - \mathbf C_P$ on the boundary) and $\mathbf S_f$, with
//!   [`Mesh::delta`] as $\mathbf d$, so across a periodic face $\mathbf C_N$ is the
//!   translated neighbour centre;
//! - skewness: distance from the face centroid to where the line $PN$ crosses the face
//!   plane, over $|\mathbf d|$ (OpenFOAM's `checkMesh` measure up to normalisation);
//! - volume ratio: largest $\max(V_P/V_N, V_N/V_P)$ over interior faces.

use serde::Serialize;

use super::Mesh;

/// Mesh size and quality summary over all ranks.
#[derive(Debug, Clone, Serialize)]
pub struct Quality {
    /// Cells over all ranks.
    pub cells: usize,
    /// Interior faces over all ranks (processor faces once).
    pub interior_faces: usize,
    /// Boundary faces over all ranks.
    pub boundary_faces: usize,
    /// Total volume [m³].
    pub volume: f64,
    /// Smallest cell volume [m³].
    pub min_volume: f64,
    /// Largest cell volume [m³].
    pub max_volume: f64,
    /// Largest non-orthogonality angle [deg].
    pub max_non_orthogonality: f64,
    /// Area-weighted mean non-orthogonality over interior faces [deg].
    pub mean_non_orthogonality: f64,
    /// Largest skewness [-].
    pub max_skewness: f64,
    /// Largest neighbour volume ratio [-].
    pub max_volume_ratio: f64,
}

impl Quality {
    /// Computes the metrics (collective over the mesh's communicator).
    pub fn of(mesh: &Mesh) -> Quality {
        let mut max_no = 0.0f64;
        let mut sum_no = 0.0;
        let mut sum_area = 0.0;
        let mut max_skew = 0.0f64;
        let mut max_ratio = 1.0f64;
        let mut interior = 0usize;
        for f in 0..mesh.n_faces() {
            let s = mesh.face_area[f];
            let p = mesh.cell_centre[mesh.owner[f]];
            let (d, is_interior) = (mesh.delta[f], f < mesh.n_internal);
            let cos = (d.dot(&s) / (d.norm() * s.norm())).clamp(-1.0, 1.0);
            let angle = cos.acos().to_degrees();
            max_no = max_no.max(angle);
            if is_interior {
                // A processor face is stored on two ranks: count it on the owner's.
                if mesh.owner[f] < mesh.n_owned {
                    interior += 1;
                    sum_no += angle * s.norm();
                    sum_area += s.norm();
                }
                let t = s.dot(&(mesh.face_centre[f] - p)) / s.dot(&d);
                let cross = p + t * d;
                max_skew = max_skew.max((mesh.face_centre[f] - cross).norm() / d.norm());
                let (vp, vn) = (
                    mesh.cell_volume[mesh.owner[f]],
                    mesh.cell_volume[mesh.neighbour[f]],
                );
                max_ratio = max_ratio.max((vp / vn).max(vn / vp));
            }
        }
        let vols = &mesh.cell_volume[..mesh.n_owned];
        let local_min = vols.iter().copied().fold(f64::INFINITY, f64::min);
        let local_max = vols.iter().copied().fold(0.0, f64::max);
        let sum_area_all = mesh.sum(sum_area);
        Quality {
            cells: mesh.n_global,
            interior_faces: mesh.sum_usize(interior),
            boundary_faces: mesh.sum_usize(mesh.n_faces() - mesh.n_internal),
            volume: mesh.sum(vols.iter().sum()),
            min_volume: -mesh.max(-local_min),
            max_volume: mesh.max(local_max),
            max_non_orthogonality: mesh.max(max_no),
            mean_non_orthogonality: if sum_area_all > 0.0 {
                mesh.sum(sum_no) / sum_area_all
            } else {
                0.0
            },
            max_skewness: mesh.max(max_skew),
            max_volume_ratio: mesh.max(max_ratio),
        }
    }
}
