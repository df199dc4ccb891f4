//! Piecewise-linear interface reconstruction (PLIC) in a polyhedral cell: the plane
//! $\mathbf n\cdot\mathbf x = d$ with a given unit normal (out of the liquid) that cuts the
//! cell's liquid volume $\alpha V$ exactly, and the area and centroid of its cut polygon.
//! The next free-surface stages (curvature from a fit through the centroids, the level
//! set as a distance to the planes) start from these.
//!
//! The cell is taken as the union of tetrahedra ([`super::init::cell_tetrahedra`]); the
//! liquid $\{\mathbf n\cdot\mathbf x < d\}$ in each is exact ([`super::init::linear_cut_volume`]),
//! so the volume is a continuous, non-decreasing function of $d$ and bisection finds the
//! offset to round-off.

use super::init::linear_cut_volume;
use crate::mesh::Vec3;

/// The cut plane of one cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal, out of the liquid.
    pub normal: Vec3,
    /// Offset: the liquid is $\mathbf n\cdot\mathbf x < d$ [m].
    pub offset: f64,
    /// Area of the cut polygon [m²].
    pub area: f64,
    /// Its centroid [m].
    pub centroid: Vec3,
}

/// Liquid volume $\{\mathbf n\cdot\mathbf x < d\}$ in the tetrahedra [m³].
pub fn cut_volume(tets: &[[Vec3; 4]], normal: &Vec3, offset: f64) -> f64 {
    tets.iter()
        .map(|t| {
            let s: [f64; 4] = std::array::from_fn(|i| offset - normal.dot(&t[i]));
            linear_cut_volume(t, &s)
        })
        .sum()
}

/// Area and area-weighted centroid of $\{s = 0\}$ in a tetrahedron with vertex values
/// `s` of a linear function (zero when it does not cross).
fn cut_polygon(x: &[Vec3; 4], s: &[f64; 4]) -> (f64, Vec3) {
    let (inside, n_in, outside, n_out) = super::init::split_signs(s);
    let cut = |i: usize, j: usize| -> Vec3 {
        let t = s[i] / (s[i] - s[j]);
        x[i] + t * (x[j] - x[i])
    };
    let triangle = |a: Vec3, b: Vec3, c: Vec3| -> (f64, Vec3) {
        let area = 0.5 * (b - a).cross(&(c - a)).norm();
        (area, area * (a + b + c) / 3.0)
    };
    match (n_in, n_out) {
        (1, 3) => {
            let a = inside[0];
            triangle(cut(a, outside[0]), cut(a, outside[1]), cut(a, outside[2]))
        }
        (3, 1) => {
            let b = outside[0];
            triangle(cut(inside[0], b), cut(inside[1], b), cut(inside[2], b))
        }
        (2, 2) => {
            let (a, b, c, d) = (inside[0], inside[1], outside[0], outside[1]);
            // The quadrilateral p_ac, p_bc, p_bd, p_ad (consecutive points share a face
            // of the tetrahedron), as two triangles.
            let (pac, pbc, pbd, pad) = (cut(a, c), cut(b, c), cut(b, d), cut(a, d));
            let (a1, m1) = triangle(pac, pbc, pbd);
            let (a2, m2) = triangle(pac, pbd, pad);
            (a1 + a2, m1 + m2)
        }
        _ => (0.0, Vec3::zeros()),
    }
}

/// The plane with unit `normal` that leaves the liquid fraction `alpha` of the
/// tetrahedra on its liquid side, with its cut polygon; `None` for a full or empty cell
/// (`alpha` outside (0, 1)) or a cell of no volume.
pub fn reconstruct(tets: &[[Vec3; 4]], normal: &Vec3, alpha: f64) -> Option<Plane> {
    if !(alpha > 0.0 && alpha < 1.0) {
        return None;
    }
    let total = cut_volume(tets, normal, f64::INFINITY);
    if total <= 0.0 {
        return None;
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for t in tets {
        for v in t {
            let p = normal.dot(v);
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    let target = alpha * total;
    // The volume is continuous and non-decreasing in the offset: regula falsi (Illinois)
    // on the bracket, with a bisection whenever it stalls; converges in ~10 evaluations
    // where bisection takes ~60.
    let (mut f_lo, mut f_hi) = (-target, total - target);
    let mut side = 0i8;
    for _ in 0..200 {
        if hi - lo <= 4.0 * f64::EPSILON * (lo.abs() + hi.abs()) {
            break;
        }
        let mut mid = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);
        if !(mid > lo && mid < hi) {
            mid = 0.5 * (lo + hi);
        }
        let f = cut_volume(tets, normal, mid) - target;
        if f.abs() <= 1e-15 * total {
            lo = mid;
            hi = mid;
            break;
        }
        if f < 0.0 {
            lo = mid;
            f_lo = f;
            if side == -1 {
                f_hi *= 0.5;
            }
            side = -1;
        } else {
            hi = mid;
            f_hi = f;
            if side == 1 {
                f_lo *= 0.5;
            }
            side = 1;
        }
    }
    let offset = 0.5 * (lo + hi);
    let (mut area, mut moment) = (0.0, Vec3::zeros());
    for t in tets {
        let s: [f64; 4] = std::array::from_fn(|i| offset - normal.dot(&t[i]));
        let (a, m) = cut_polygon(t, &s);
        area += a;
        moment += m;
    }
    Some(Plane {
        normal: *normal,
        offset,
        area,
        centroid: if area > 0.0 {
            moment / area
        } else {
            Vec3::zeros()
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cube [0, h]^3 as six tetrahedra around its main diagonal.
    fn cube(h: f64) -> Vec<[Vec3; 4]> {
        let c = |i: u8| {
            Vec3::new(
                h * f64::from(i & 1),
                h * f64::from((i >> 1) & 1),
                h * f64::from((i >> 2) & 1),
            )
        };
        [[1, 3], [1, 5], [2, 3], [2, 6], [4, 5], [4, 6]]
            .iter()
            .map(|p| [c(0), c(p[0]), c(p[1]), c(7)])
            .collect()
    }

    /// An axis-aligned cut: the offset is alpha h, the polygon the cube's cross-section
    /// (area h^2, centroid on the axis).
    #[test]
    fn axis_aligned_cut_of_a_cube() {
        let (h, alpha) = (0.5, 0.3);
        let p = reconstruct(&cube(h), &Vec3::new(1.0, 0.0, 0.0), alpha).unwrap();
        assert!((p.offset - alpha * h).abs() < 1e-14, "{}", p.offset);
        assert!((p.area - h * h).abs() < 1e-14, "{}", p.area);
        let c = Vec3::new(alpha * h, 0.5 * h, 0.5 * h);
        assert!((p.centroid - c).norm() < 1e-14, "{:?}", p.centroid);
        assert!(reconstruct(&cube(h), &Vec3::new(1.0, 0.0, 0.0), 1.0).is_none());
        assert!(reconstruct(&cube(h), &Vec3::new(1.0, 0.0, 0.0), 0.0).is_none());
    }

    /// An oblique cut of the unit cube with normal (1, 1, 1)/sqrt(3): below the first
    /// corner the liquid is a corner tetrahedron, x + y + z < c with volume c^3/6, whose
    /// cut triangle has area sqrt(3) c^2 / 2 and centroid (c/3, c/3, c/3); the offset is
    /// d = c / sqrt(3). Any fraction: the volume of the found plane is alpha to 1e-12.
    #[test]
    fn oblique_cut_of_a_cube() {
        let tets = cube(1.0);
        let n = Vec3::new(1.0, 1.0, 1.0) / 3f64.sqrt();
        let c: f64 = 0.6;
        let alpha = c.powi(3) / 6.0;
        let p = reconstruct(&tets, &n, alpha).unwrap();
        assert!((p.offset - c / 3f64.sqrt()).abs() < 1e-12, "{}", p.offset);
        assert!(
            (p.area - 3f64.sqrt() * c * c / 2.0).abs() < 1e-12,
            "{}",
            p.area
        );
        assert!((p.centroid - Vec3::repeat(c / 3.0)).norm() < 1e-12);
        for alpha in [0.01, 0.2, 0.5, 0.77, 0.999] {
            let n = Vec3::new(0.3, -0.8, 0.52).normalize();
            let p = reconstruct(&tets, &n, alpha).unwrap();
            let v = cut_volume(&tets, &n, p.offset);
            assert!((v - alpha).abs() < 1e-12, "{alpha}: {v}");
            // The centroid lies on the plane and inside the cube.
            assert!((n.dot(&p.centroid) - p.offset).abs() < 1e-12);
            assert!(p
                .centroid
                .iter()
                .all(|&x| (-1e-12..=1.0 + 1e-12).contains(&x)));
        }
        // Half-full with a symmetric normal: the plane through the centre.
        let p = reconstruct(&tets, &n, 0.5).unwrap();
        assert!((p.centroid - Vec3::repeat(0.5)).norm() < 1e-12);
        assert!((p.offset - n.dot(&Vec3::repeat(0.5))).abs() < 1e-12);
    }
}
