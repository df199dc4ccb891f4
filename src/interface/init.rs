//! The initial liquid volume fraction of every cell from a level-set expression
//! $\psi(\mathbf x)$ (liquid where $\psi > 0$): the exact fraction of a piecewise-linear
//! $\psi$ on tetrahedra that are split adaptively where the interface passes.
//!
//! Each polyhedral cell is decomposed into tetrahedra (cell centroid, face centroid, one
//! edge of the face); a tetrahedron whose four vertex values have one sign and are all
//! farther from zero than its longest edge is wholly liquid or gas (a signed distance, or
//! any $\psi$ with $|\nabla\psi| \le 1$ near the interface, cannot change sign inside it);
//! any other is split into eight (edge midpoints) down to `depth` levels, and the leaves
//! take the exact volume of $\{\psi_h > 0\}$ for the linear interpolant $\psi_h$ of their
//! vertex values (one, two or three vertices inside: a corner tetrahedron, a planar-faced
//! prism, or the complement of a corner). The error is that of the linear interpolant on
//! the leaves, $O(h^2 2^{-2\,\mathrm{depth}})$ relative to the cut cells' volume.

use crate::expr::Expr;
use crate::mesh::{Mesh, Vec3};

/// Volume of a tetrahedron [m³].
fn tet_volume(a: &Vec3, b: &Vec3, c: &Vec3, d: &Vec3) -> f64 {
    ((b - a).cross(&(c - a)).dot(&(d - a))).abs() / 6.0
}

/// Volume of $\{\psi_h > 0\}$ in the tetrahedron `x` with vertex values `s` (linear
/// interpolation), exactly.
pub(crate) fn linear_cut_volume(x: &[Vec3; 4], s: &[f64; 4]) -> f64 {
    let (inside, n_in, outside, _) = split_signs(s);
    let full = || tet_volume(&x[0], &x[1], &x[2], &x[3]);
    // Where the edge i -> j (different signs) crosses zero.
    let cut = |i: usize, j: usize| -> Vec3 {
        let t = s[i] / (s[i] - s[j]);
        x[i] + t * (x[j] - x[i])
    };
    match n_in {
        0 => 0.0,
        4 => full(),
        1 => {
            let a = inside[0];
            let (p, q, r) = (cut(a, outside[0]), cut(a, outside[1]), cut(a, outside[2]));
            tet_volume(&x[a], &p, &q, &r)
        }
        3 => {
            let a = outside[0];
            let (p, q, r) = (cut(a, inside[0]), cut(a, inside[1]), cut(a, inside[2]));
            full() - tet_volume(&x[a], &p, &q, &r)
        }
        _ => {
            // Two inside (a, b), two outside (c, d): the prism a p_ac p_ad | b p_bc p_bd,
            // all of whose faces are planar (two lie in the tetrahedron's faces abc and
            // abd, one in the plane psi_h = 0), split into three tetrahedra.
            let (a, b, c, d) = (inside[0], inside[1], outside[0], outside[1]);
            let (pac, pad, pbc, pbd) = (cut(a, c), cut(a, d), cut(b, c), cut(b, d));
            tet_volume(&x[a], &pac, &pad, &pbd)
                + tet_volume(&x[a], &pac, &pbd, &pbc)
                + tet_volume(&x[a], &pbc, &pbd, &x[b])
        }
    }
}

/// The vertices with `s > 0` and the others, in order, with their counts (no
/// allocation: this runs for every tetrahedron of every cut cell, many times per step).
pub(crate) fn split_signs(s: &[f64; 4]) -> ([usize; 4], usize, [usize; 4], usize) {
    let (mut inside, mut outside) = ([0usize; 4], [0usize; 4]);
    let (mut ni, mut no) = (0, 0);
    for (i, &v) in s.iter().enumerate() {
        if v > 0.0 {
            inside[ni] = i;
            ni += 1;
        } else {
            outside[no] = i;
            no += 1;
        }
    }
    (inside, ni, outside, no)
}

/// Volume of $\{\psi > 0\}$ in a tetrahedron, splitting it where the interface may pass.
fn tet_liquid_volume(x: [Vec3; 4], psi: &dyn Fn(&Vec3) -> f64, depth: u32) -> f64 {
    let s = [psi(&x[0]), psi(&x[1]), psi(&x[2]), psi(&x[3])];
    let longest = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
        .iter()
        .map(|&(i, j)| (x[i] - x[j]).norm())
        .fold(0.0, f64::max);
    if s.iter().all(|&v| v > longest) {
        return tet_volume(&x[0], &x[1], &x[2], &x[3]);
    }
    if s.iter().all(|&v| v < -longest) {
        return 0.0;
    }
    if depth == 0 {
        return linear_cut_volume(&x, &s);
    }
    let m = |i: usize, j: usize| 0.5 * (x[i] + x[j]);
    let (m01, m02, m03, m12, m13, m23) = (m(0, 1), m(0, 2), m(0, 3), m(1, 2), m(1, 3), m(2, 3));
    let children = [
        [x[0], m01, m02, m03],
        [m01, x[1], m12, m13],
        [m02, m12, x[2], m23],
        [m03, m13, m23, x[3]],
        // The octahedron, split along its diagonal m02 - m13.
        [m01, m02, m03, m13],
        [m01, m02, m12, m13],
        [m02, m03, m13, m23],
        [m02, m12, m13, m23],
    ];
    children
        .into_iter()
        .map(|c| tet_liquid_volume(c, psi, depth - 1))
        .sum()
}

/// The tetrahedra (cell centroid, face centroid, one edge of the face) that make up the
/// owned cell `c`.
pub fn cell_tetrahedra(mesh: &Mesh, c: usize) -> Vec<[Vec3; 4]> {
    let centre = mesh.cell_centre[c];
    let mut tets = Vec::new();
    for &face in mesh.faces_of(c) {
        let nodes = mesh.face(face);
        let fc = mesh.face_centre[face];
        for k in 0..nodes.len() {
            let (p, q) = (
                mesh.points[nodes[k]],
                mesh.points[nodes[(k + 1) % nodes.len()]],
            );
            tets.push([centre, fc, p, q]);
        }
    }
    tets
}

/// Liquid fraction of every local cell (owned cells computed, ghosts exchanged) from the
/// level set `psi` at time 0, splitting cut tetrahedra `depth` times.
pub fn volume_fraction(mesh: &Mesh, psi: &Expr, depth: u32) -> Vec<f64> {
    let f = |p: &Vec3| psi.eval(p, 0.0);
    let mut alpha = vec![0.0; mesh.n_local()];
    for (c, a) in alpha.iter_mut().enumerate().take(mesh.n_owned) {
        // A cell whose every point is nearer its centre than |psi(centre)| is wholly on
        // one side (|grad psi| <= 1): one evaluation instead of the tetrahedra's.
        let centre = mesh.cell_centre[c];
        let reach = mesh
            .faces_of(c)
            .iter()
            .flat_map(|&face| mesh.face(face).iter())
            .map(|&p| (mesh.points[p] - centre).norm())
            .fold(0.0, f64::max);
        let at_centre = f(&centre);
        if at_centre > reach {
            *a = 1.0;
            continue;
        }
        if at_centre < -reach {
            continue;
        }
        let (mut liquid, mut total) = (0.0, 0.0);
        for tet in cell_tetrahedra(mesh, c) {
            total += tet_volume(&tet[0], &tet[1], &tet[2], &tet[3]);
            liquid += tet_liquid_volume(tet, &f, depth);
        }
        *a = if total > 0.0 {
            (liquid / total).clamp(0.0, 1.0)
        } else {
            0.0
        };
    }
    mesh.exchange(&mut alpha, 1);
    alpha
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> [Vec3; 4] {
        [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
        ]
    }

    /// The leaf formula against the closed form of a plane cutting the unit corner
    /// tetrahedron: $\{x + y + z < c\}$ has volume $c^3/6$ for $c \le 1$, and the
    /// complement's; the two-inside case against a plane $x < c$ (volume
    /// $(1 - (1 - c)^3)/6$), from each side.
    #[test]
    fn linear_cut_volumes_are_exact() {
        let x = unit();
        for c in [0.1, 0.37, 0.8, 1.0] {
            let s: [f64; 4] = std::array::from_fn(|i| c - (x[i].x + x[i].y + x[i].z));
            let v = linear_cut_volume(&x, &s);
            assert!((v - c * c * c / 6.0).abs() < 1e-15, "{c}: {v}");
            let s2 = s.map(|v| -v);
            let v2 = linear_cut_volume(&x, &s2);
            assert!((v + v2 - 1.0 / 6.0).abs() < 1e-15);
        }
        // x < c: vertex 0, 2, 3 inside (three-inside case); x > c: one inside.
        for c in [0.2, 0.5, 0.9] {
            let s: [f64; 4] = std::array::from_fn(|i| c - x[i].x);
            let v = linear_cut_volume(&x, &s);
            let exact = (1.0 - (1.0f64 - c).powi(3)) / 6.0;
            assert!((v - exact).abs() < 1e-15, "{c}: {v} vs {exact}");
        }
        // Two inside: y + z < c with vertices 0 and 1 inside (c in (0, 1)): the
        // region x + y + z... use the plane y + z = c: volume (1/6)(1 - (1 - c)^3) is
        // not it; compare with the complement computed by the one-inside formula.
        for c in [0.3, 0.6] {
            let s: [f64; 4] = std::array::from_fn(|i| c - (x[i].y + x[i].z));
            let two = linear_cut_volume(&x, &s);
            // The outside part {y + z > c} has vertices 2 and 3: also a two-inside case
            // of -s; together they fill the tetrahedron.
            let other = linear_cut_volume(&x, &s.map(|v| -v));
            assert!((two + other - 1.0 / 6.0).abs() < 1e-15);
            // Exact: the slice of the tetrahedron at height w = y + z has area
            // (1 - w) w (a triangle (1 - w) by ... ), integrated over w < c gives
            // c^2/2 - c^3/3 ... times 1/2: (c^2/2 - c^3/3) / 1.
            let exact = 0.5 * c * c - c * c * c / 3.0;
            assert!((two - exact).abs() < 1e-15, "{c}: {two} vs {exact}");
        }
    }

    /// The octant of a sphere of radius 0.3 in a cube of side 0.5 split into six
    /// tetrahedra converges to its exact volume at second order in the leaf size
    /// (measured: relative errors 6.0e-2, 1.5e-2, 3.7e-3, 9.3e-4 for depths 2 to 5).
    #[test]
    fn adaptive_split_converges_to_a_curved_volume() {
        let r = 0.3;
        let psi = |p: &Vec3| r - p.norm();
        // The cube [0, 0.5]^3 as six tetrahedra around its main diagonal.
        let h = 0.5;
        let c = |i: u8| {
            Vec3::new(
                h * f64::from(i & 1),
                h * f64::from((i >> 1) & 1),
                h * f64::from((i >> 2) & 1),
            )
        };
        let paths = [[1, 3], [1, 5], [2, 3], [2, 6], [4, 5], [4, 6]];
        let exact = std::f64::consts::PI * r * r * r / 6.0;
        let errors: Vec<f64> = (2..=5)
            .map(|depth| {
                let v: f64 = paths
                    .iter()
                    .map(|p| tet_liquid_volume([c(0), c(p[0]), c(p[1]), c(7)], &psi, depth))
                    .sum();
                (v - exact).abs() / exact
            })
            .collect();
        // Second order in the leaf size: each split divides the error by about 4.
        for w in errors.windows(2) {
            assert!(w[1] < w[0] / 3.0, "{errors:?}");
        }
        assert!(errors[3] < 2e-3, "{errors:?}");
    }
}
