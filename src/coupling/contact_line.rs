//! The contact line of a sphere as a curve: the isoline $\alpha = \tfrac12$ of the liquid
//! fraction on the sphere's surface, for the contact-line force (CCF, paper Eqs. 40–41).
//!
//! The paper's Eq. 41 spreads the line over the cells with the delta
//! $|\nabla_s\alpha|\,(\nabla\epsilon_s\cdot\mathbf n_s)$. At 4 cells per radius the sum of that product of
//! two smeared gradients is 77–97 % of the line's length, the less the farther the line
//! lies from the equator (the ε band is a cell or two thick, and the parallel surfaces it
//! spans carry shorter and longer lines that do not average to the true one), and the
//! force is short by as much. Here the line is traced instead: the sphere is tessellated
//! (an icosphere whose edges are at most half a cell); $\alpha$ is sampled at its
//! vertices by blending the cells' linear reconstructions
//! $\alpha_c + \nabla\alpha_c\cdot(\mathbf X - \mathbf x_c)$ with trilinear hat weights ([`sample`]:
//! continuous, so the isoline does not zigzag from cell to cell; the nearest cell's
//! reconstruction alone makes the line 7 % long at 4 cells per radius, and the hat
//! weights on the cell values alone move a sharp interface by up to 0.08 cells, against
//! 0.05 blended); and the isoline is cut out of each triangle by linear interpolation on
//! its edges (marching triangles). Each segment carries its length, its midpoint on the
//! sphere and $\mathbf t_s$, the unit tangent of the sphere across the segment pointing to
//! the liquid.
//!
//! Parallel: each rank sums the weighted values of its owned cells, one reduction of two
//! values per vertex gives every rank the same samples, and every rank traces the same
//! line. The cost is O(vertices × cells within reach) per particle and step, with the
//! vertices ≈ 250 (R/h)²: 4000 at 4 cells per radius.

use crate::fields::ScalarField;
use crate::mesh::{Mesh, Vec3};
use std::collections::HashMap;

use super::void_fraction::CellIndex;

/// A unit icosphere: the icosahedron with each triangle split in four `level` times,
/// the new vertices pushed out to the sphere.
#[derive(Debug, Clone)]
pub struct Icosphere {
    /// Subdivision level.
    pub level: u32,
    /// Unit vertices.
    pub vertices: Vec<Vec3>,
    /// Triangles (vertex indices, counter-clockwise seen from outside).
    pub triangles: Vec<[usize; 3]>,
}

impl Icosphere {
    /// The icosphere of `level` subdivisions: $10\cdot4^k + 2$ vertices.
    pub fn new(level: u32) -> Icosphere {
        let g = (1.0 + 5f64.sqrt()) / 2.0;
        let mut vertices: Vec<Vec3> = [
            (-1.0, g, 0.0),
            (1.0, g, 0.0),
            (-1.0, -g, 0.0),
            (1.0, -g, 0.0),
            (0.0, -1.0, g),
            (0.0, 1.0, g),
            (0.0, -1.0, -g),
            (0.0, 1.0, -g),
            (g, 0.0, -1.0),
            (g, 0.0, 1.0),
            (-g, 0.0, -1.0),
            (-g, 0.0, 1.0),
        ]
        .iter()
        .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
        .collect();
        let mut triangles = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        for _ in 0..level {
            let mut middle: HashMap<(usize, usize), usize> = HashMap::new();
            let mut split = |a: usize, b: usize, v: &mut Vec<Vec3>| -> usize {
                *middle.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    v.push(((v[a] + v[b]) / 2.0).normalize());
                    v.len() - 1
                })
            };
            let mut finer = Vec::with_capacity(4 * triangles.len());
            for &[a, b, c] in &triangles {
                let ab = split(a, b, &mut vertices);
                let bc = split(b, c, &mut vertices);
                let ca = split(c, a, &mut vertices);
                finer.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
            }
            triangles = finer;
        }
        Icosphere {
            level,
            vertices,
            triangles,
        }
    }

    /// A bound on the edges of the unit icosphere of `level`: the icosahedron's edge
    /// halved `level` times, by 1.26 (the pushed-out midpoints lengthen the inner edges,
    /// by 1.259 as the level grows).
    pub fn edge(level: u32) -> f64 {
        let g = (1.0 + 5f64.sqrt()) / 2.0;
        1.26 * 2.0 / (1.0 + g * g).sqrt() / f64::from(1u32 << level)
    }

    /// The coarsest level whose edges on a sphere of `radius` are at most `length`.
    pub fn level_for(radius: f64, length: f64) -> u32 {
        (0..12)
            .find(|&k| radius * Icosphere::edge(k) <= length)
            .unwrap_or(12)
    }
}

/// One piece of a traced contact line.
#[derive(Debug, Clone, Copy)]
pub struct Segment {
    /// Midpoint, on the sphere [m].
    pub x: Vec3,
    /// Length [m].
    pub length: f64,
    /// Unit tangent of the sphere across the segment, towards the liquid.
    pub t_s: Vec3,
}

/// $\alpha$ at the vertices of `sphere` scaled to the sphere `(centre, radius)` (module
/// doc): the cells' linear reconstructions blended with the weights
/// $w_c = \prod_k \max(0, 1 - |X_k - x_{c,k}|/h_c)$, $h_c = V_c^{1/3}$ (trilinear
/// interpolation on a uniform hexahedral mesh, continuous on any), over the cells of every
/// rank within `reach` of the vertex; `None` for a vertex no cell reaches. `gradient(c)`
/// is $\nabla\alpha$ in owned cell `c`. Collective.
#[allow(clippy::too_many_arguments)]
pub fn sample(
    mesh: &Mesh,
    index: &CellIndex,
    alpha: &ScalarField,
    gradient: impl Fn(usize) -> Vec3,
    sphere: &Icosphere,
    centre: Vec3,
    radius: f64,
    reach: f64,
) -> Vec<Option<f64>> {
    use mpi::collective::SystemOperation;
    use mpi::traits::CommunicatorCollectives;
    let n = sphere.vertices.len();
    let mut near = Vec::new();
    // (sum of w alpha, sum of w) per vertex.
    let mut mine = vec![0.0; 2 * n];
    let box_half = Vec3::repeat(reach);
    // Each cell's gradient once: a cell reaches several vertices.
    let mut grads: HashMap<usize, Vec3> = HashMap::new();
    for (k, v) in sphere.vertices.iter().enumerate() {
        let x = centre + radius * v;
        index.cells_near(x - box_half, x + box_half, &mut near);
        for &c in &near {
            let d = x - mesh.cell_centre[c];
            let h = mesh.cell_volume[c].cbrt();
            let w: f64 = d.iter().map(|t| (1.0 - t.abs() / h).max(0.0)).product();
            if w > 0.0 {
                let g = *grads.entry(c).or_insert_with(|| gradient(c));
                let a = alpha.values[c] + g.dot(&d);
                mine[2 * k] += w * a;
                mine[2 * k + 1] += w;
            }
        }
    }
    let mut all = vec![0.0f64; 2 * n];
    mesh.comm
        .all_reduce_into(&mine[..], &mut all[..], SystemOperation::sum());
    (0..n)
        .map(|k| (all[2 * k + 1] > 0.0).then(|| (all[2 * k] / all[2 * k + 1]).clamp(0.0, 1.0)))
        .collect()
}

/// The isoline $\alpha = \tfrac12$ of the vertex values `alpha` on the sphere
/// `(centre, radius)` tessellated by `sphere` (module doc). Triangles with a vertex
/// without a value are left out.
pub fn trace(sphere: &Icosphere, alpha: &[Option<f64>], centre: Vec3, radius: f64) -> Vec<Segment> {
    let mut out = Vec::new();
    for tri in &sphere.triangles {
        let (Some(a0), Some(a1), Some(a2)) = (alpha[tri[0]], alpha[tri[1]], alpha[tri[2]]) else {
            continue;
        };
        let a = [a0, a1, a2];
        let v = tri.map(|k| sphere.vertices[k]);
        let wet = a.map(|x| x >= 0.5);
        if wet[0] == wet[1] && wet[1] == wet[2] {
            continue;
        }
        // The two edges that cross the level, each cut where the linear interpolant is ½.
        let mut ends = [Vec3::zeros(); 2];
        let mut m = 0;
        for (i, j) in [(0, 1), (1, 2), (2, 0)] {
            if wet[i] != wet[j] {
                let s = (0.5 - a[i]) / (a[j] - a[i]);
                ends[m] = (v[i] + s * (v[j] - v[i])).normalize();
                m += 1;
            }
        }
        let mid = (ends[0] + ends[1]).normalize();
        let along = ends[1] - ends[0];
        let length = radius * along.norm();
        let Some(t) = mid.cross(&along).try_normalize(0.0) else {
            continue;
        };
        // Towards the wet vertices: the tangent is perpendicular to the segment, in the
        // sphere's tangent plane (mid is the outward normal).
        let wet_side: Vec3 = (0..3).filter(|&i| wet[i]).map(|i| v[i] - mid).sum();
        let t_s = if t.dot(&wet_side) >= 0.0 { t } else { -t };
        out.push(Segment {
            x: centre + radius * mid,
            length,
            t_s,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The icosphere has Euler's 10·4^k + 2 vertices, unit vertices, and its edges are
    /// within the stated bound.
    #[test]
    fn icosphere_counts_and_edges() {
        for k in 0..7 {
            let s = Icosphere::new(k);
            assert_eq!(s.vertices.len(), 10 * 4usize.pow(k) + 2);
            assert_eq!(s.triangles.len(), 20 * 4usize.pow(k));
            let longest = s
                .triangles
                .iter()
                .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
                .map(|(a, b)| (s.vertices[a] - s.vertices[b]).norm())
                .fold(0.0, f64::max);
            assert!(longest <= Icosphere::edge(k), "{k}: {longest}");
            assert!(s.vertices.iter().all(|v| (v.norm() - 1.0).abs() < 1e-14));
        }
        assert_eq!(Icosphere::level_for(1.0, 0.125), 4);
        assert_eq!(Icosphere::level_for(1.0, 0.2), 3);
    }

    /// A plane's trace on the sphere is its circle: the traced length converges to
    /// 2π sqrt(R² − z²) with the level, and t_s points to the wet side and is tangent.
    #[test]
    fn a_plane_traces_its_circle() {
        let centre = Vec3::new(0.1, -0.2, 0.3);
        let r = 2.0f64;
        for z in [0.0f64, 0.9, -1.6, 1.9] {
            let exact = 2.0 * std::f64::consts::PI * (r * r - z * z).sqrt();
            let mut errors = Vec::new();
            for k in [3, 4, 5] {
                let s = Icosphere::new(k);
                // Liquid below the plane z = centre.z + z, a linear field of slope 1/R.
                let alpha: Vec<Option<f64>> = s
                    .vertices
                    .iter()
                    .map(|v| Some(0.5 - (r * v.z - z) / r))
                    .collect();
                let line = trace(&s, &alpha, centre, r);
                let length: f64 = line.iter().map(|g| g.length).sum();
                for g in &line {
                    let n = (g.x - centre) / r;
                    assert!(((g.x - centre).norm() - r).abs() < 1e-12);
                    assert!(g.t_s.dot(&n).abs() < 1e-12, "tangent");
                    // Down the sphere (towards the liquid) at the line.
                    assert!(g.t_s.z < 0.0, "towards the liquid");
                }
                errors.push((length / exact - 1.0).abs());
            }
            eprintln!("z = {z}: relative length errors {errors:?}");
            assert!(errors[2] < 2e-3, "z = {z}: {errors:?}");
            assert!(errors[2] < errors[0], "z = {z}: converges {errors:?}");
        }
    }
}
