//! Polyhedral geometry: face area vectors and centroids, cell volumes and centroids.
//!
//! A face with vertices $p_0 \dots p_{n-1}$ is split into triangles about its vertex
//! average $\bar p$; with $\mathbf a_k = \tfrac12 (p_k - \bar p) \times (p_{k+1} - \bar p)$
//! the area vector is $\mathbf S_f = \sum_k \mathbf a_k$ and the centroid
//! $\mathbf c_f = \sum_k w_k \mathbf c_k / \sum_k w_k$ with $w_k = \mathbf a_k \cdot \hat{\mathbf S}_f$
//! (exact for planar polygons, the usual approximation for warped ones).
//!
//! A cell is split into pyramids, one per face, with apex at the face-centroid average
//! $\bar c$: $V_f = \tfrac13 \mathbf S_f \cdot (\mathbf c_f - \bar c)$ with outward
//! $\mathbf S_f$, pyramid centroid $\tfrac34 \mathbf c_f + \tfrac14 \bar c$, so
//! $V = \sum_f V_f$ and $\mathbf C = \sum_f V_f (\tfrac34 \mathbf c_f + \tfrac14 \bar c)/V$.
//! Closed cells satisfy $\sum_f \mathbf S_f = 0$. This is the decomposition OpenFOAM
//! uses (`primitiveMeshFaceCentresAndAreas`, `primitiveMeshCellCentresAndVols`); the
//! formulas are textbook (e.g. Moukalled, Mangani & Darwish, *The Finite Volume Method
//! in CFD*, 2016, §6.2).

use super::raw::Vec3;

/// Area vector (right-hand rule over the vertex order) and centroid of a polygon.
pub fn face_area_centroid(points: &[Vec3], nodes: &[usize]) -> (Vec3, Vec3) {
    let n = nodes.len();
    debug_assert!(n >= 3, "a face needs three vertices");
    let mut mean = Vec3::zeros();
    for &v in nodes {
        mean += points[v];
    }
    mean /= n as f64;
    if n == 3 {
        let (a, b, c) = (points[nodes[0]], points[nodes[1]], points[nodes[2]]);
        return (0.5 * (b - a).cross(&(c - a)), (a + b + c) / 3.0);
    }
    let mut area = Vec3::zeros();
    let mut tri = Vec::with_capacity(n);
    for k in 0..n {
        let p = points[nodes[k]];
        let q = points[nodes[(k + 1) % n]];
        let a = 0.5 * (p - mean).cross(&(q - mean));
        area += a;
        tri.push((a, (p + q + mean) / 3.0));
    }
    let mag = area.norm();
    if mag <= 0.0 {
        return (area, mean);
    }
    let unit = area / mag;
    let mut sum_w = 0.0;
    let mut centroid = Vec3::zeros();
    for (a, c) in tri {
        let w = a.dot(&unit);
        sum_w += w;
        centroid += w * c;
    }
    if sum_w.abs() > 0.0 {
        (area, centroid / sum_w)
    } else {
        (area, mean)
    }
}

/// Volume and centroid of a closed polyhedron from its faces' outward area vectors and
/// centroids. The volume is negative if the area vectors point inwards.
pub fn cell_volume_centroid(faces: impl Iterator<Item = (Vec3, Vec3)> + Clone) -> (f64, Vec3) {
    let mut apex = Vec3::zeros();
    let mut n = 0usize;
    for (_, c) in faces.clone() {
        apex += c;
        n += 1;
    }
    apex /= n.max(1) as f64;
    let mut volume = 0.0;
    let mut moment = Vec3::zeros();
    for (s, c) in faces {
        let v = s.dot(&(c - apex)) / 3.0;
        volume += v;
        moment += v * (0.75 * c + 0.25 * apex);
    }
    if volume.abs() > 0.0 {
        (volume, moment / volume)
    } else {
        (volume, apex)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::raw::CellKind;

    fn unit_shape(kind: CellKind) -> (Vec<Vec3>, f64, Vec3) {
        let v = |x: f64, y: f64, z: f64| Vec3::new(x, y, z);
        match kind {
            CellKind::Tet => (
                vec![v(0., 0., 0.), v(1., 0., 0.), v(0., 1., 0.), v(0., 0., 1.)],
                1.0 / 6.0,
                v(0.25, 0.25, 0.25),
            ),
            CellKind::Hex => (
                vec![
                    v(0., 0., 0.),
                    v(1., 0., 0.),
                    v(1., 1., 0.),
                    v(0., 1., 0.),
                    v(0., 0., 1.),
                    v(1., 0., 1.),
                    v(1., 1., 1.),
                    v(0., 1., 1.),
                ],
                1.0,
                v(0.5, 0.5, 0.5),
            ),
            CellKind::Prism => (
                vec![
                    v(0., 0., 0.),
                    v(1., 0., 0.),
                    v(0., 1., 0.),
                    v(0., 0., 1.),
                    v(1., 0., 1.),
                    v(0., 1., 1.),
                ],
                0.5,
                v(1.0 / 3.0, 1.0 / 3.0, 0.5),
            ),
            CellKind::Pyramid => (
                vec![
                    v(0., 0., 0.),
                    v(1., 0., 0.),
                    v(1., 1., 0.),
                    v(0., 1., 0.),
                    v(0.5, 0.5, 1.),
                ],
                1.0 / 3.0,
                v(0.5, 0.5, 0.25),
            ),
        }
    }

    fn check_shape(kind: CellKind, points: &[Vec3], volume: f64, centroid: Vec3) {
        let faces: Vec<(Vec3, Vec3)> = kind
            .faces()
            .iter()
            .map(|f| face_area_centroid(points, f))
            .collect();
        let closure: Vec3 = faces.iter().map(|(s, _)| *s).sum();
        assert!(closure.norm() < 1e-14, "{kind:?}: sum S_f = {closure}");
        let (v, c) = cell_volume_centroid(faces.iter().copied());
        assert!(
            (v - volume).abs() < 1e-14,
            "{kind:?}: V = {v}, expected {volume}"
        );
        assert!((c - centroid).norm() < 1e-14, "{kind:?}: C = {c}");
    }

    #[test]
    fn unit_shapes_volume_centroid_closure() {
        for kind in [
            CellKind::Tet,
            CellKind::Hex,
            CellKind::Prism,
            CellKind::Pyramid,
        ] {
            let (p, v, c) = unit_shape(kind);
            check_shape(kind, &p, v, c);
        }
    }

    #[test]
    fn transformed_shapes_keep_exact_geometry() {
        // An affine map x -> A x + b scales volumes by det A and maps centroids.
        let a = nalgebra::Matrix3::new(1.3, 0.2, -0.1, 0.1, 0.9, 0.3, -0.2, 0.1, 1.1);
        let b = Vec3::new(0.3, -1.0, 2.0);
        for kind in [
            CellKind::Tet,
            CellKind::Hex,
            CellKind::Prism,
            CellKind::Pyramid,
        ] {
            let (p, v, c) = unit_shape(kind);
            let q: Vec<Vec3> = p.iter().map(|x| a * x + b).collect();
            check_shape(kind, &q, v * a.determinant(), a * c + b);
        }
    }

    #[test]
    fn general_polyhedron_hexagonal_prism() {
        // A regular hexagonal prism of side 1, height 2: V = 3*sqrt(3)/2 * 2.
        let mut p = Vec::new();
        for z in [0.0, 2.0] {
            for k in 0..6 {
                let t = std::f64::consts::PI / 3.0 * k as f64;
                p.push(Vec3::new(t.cos(), t.sin(), z));
            }
        }
        let mut faces: Vec<Vec<usize>> = vec![(0..6).rev().collect(), (6..12).collect()];
        for k in 0..6 {
            let k1 = (k + 1) % 6;
            faces.push(vec![k, k1, k1 + 6, k + 6]);
        }
        let fs: Vec<(Vec3, Vec3)> = faces.iter().map(|f| face_area_centroid(&p, f)).collect();
        let closure: Vec3 = fs.iter().map(|(s, _)| *s).sum();
        assert!(closure.norm() < 1e-14);
        let (v, c) = cell_volume_centroid(fs.iter().copied());
        assert!((v - 3.0 * 3f64.sqrt()).abs() < 1e-13);
        assert!((c - Vec3::new(0.0, 0.0, 1.0)).norm() < 1e-14);
    }

    #[test]
    fn inverted_cell_has_negative_volume() {
        let (mut p, v, _) = unit_shape(CellKind::Tet);
        p.swap(1, 2);
        let fs: Vec<(Vec3, Vec3)> = CellKind::Tet
            .faces()
            .iter()
            .map(|f| face_area_centroid(&p, f))
            .collect();
        let (vol, _) = cell_volume_centroid(fs.iter().copied());
        assert!((vol + v).abs() < 1e-14);
    }
}
