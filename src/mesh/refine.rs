//! Local refinement of hexahedral meshes by octree splitting, with 2:1 balance.
//!
//! A hexahedron is split into eight by its edge midpoints, face centres and centre (the
//! trilinear map's points at parameters 0 and ±1); the new nodes are shared between
//! neighbours through a key of the corner nodes they average. Where a split cell meets an
//! unsplit one, the coarse face is left whole in the element list and recorded in
//! [`RawMesh::split_faces`] with its four children: [`super::topology::GlobalTopology`]
//! then joins the four fine faces to the coarse cell, which becomes a polyhedron with four
//! coplanar faces in place of one (hanging nodes, as OpenFOAM's refined meshes have).
//! Surface elements on split faces are split with them. The balance rule keeps face
//! neighbours within one level of each other, so a coarse face is split at most once.
//!
//! This is refinement near particles in its static form: the regions are boxes given in
//! the case (`[[mesh.refine]]`), e.g. the column a particle falls through; the graded
//! meshes' fine layers across the whole domain (a tensor-product mesh cannot do
//! otherwise) are what it saves.

use std::collections::{HashMap, HashSet};

use super::raw::{CellKind, RawBoundaryFace, RawCell, RawMesh, Vec3};

/// A box of local refinement: cells overlapping it are split until `level` times split.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RefineBox {
    /// Lower corner [m].
    pub min: [f64; 3],
    /// Upper corner [m].
    pub max: [f64; 3],
    /// Number of times the cells overlapping the box are split [-] (1..=6).
    pub level: u32,
}

/// Errors of [`refine`].
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RefineError {
    /// Only hexahedra can be split.
    #[error("{file}: [[mesh.refine]] splits hexahedra only; element {element_tag} is a {kind}")]
    NotHex {
        /// Mesh file.
        file: String,
        /// gmsh element tag.
        element_tag: usize,
        /// Its kind.
        kind: &'static str,
    },
    /// A box is empty or its level out of range.
    #[error("[[mesh.refine]] box {index}: {what}")]
    BadBox {
        /// Index of the box in the case.
        index: usize,
        /// What is wrong.
        what: String,
    },
}

/// Sorted vertex key of a quadrilateral face.
pub type QuadKey = [usize; 4];

fn quad_key(q: &[usize; 4]) -> QuadKey {
    let mut k = *q;
    k.sort_unstable();
    k
}

/// Parametric corner of each gmsh hexahedron node (0: −1, 1: +1 along u, v, w).
const CORNER: [[usize; 3]; 8] = [
    [0, 0, 0],
    [1, 0, 0],
    [1, 1, 0],
    [0, 1, 0],
    [0, 0, 1],
    [1, 0, 1],
    [1, 1, 1],
    [0, 1, 1],
];

struct Refiner {
    nodes: Vec<Vec3>,
    /// New node of each set of averaged corners (sorted ids).
    made: HashMap<Vec<usize>, usize>,
    /// Children of each split quad, in the parent's own vertex order.
    split: HashMap<QuadKey, [[usize; 4]; 4]>,
}

impl Refiner {
    /// The node averaging `corners` (made once, shared by every cell that asks).
    fn average(&mut self, corners: &[usize]) -> usize {
        if corners.len() == 1 {
            return corners[0];
        }
        let mut key = corners.to_vec();
        key.sort_unstable();
        if let Some(&n) = self.made.get(&key) {
            return n;
        }
        let x = corners.iter().map(|&c| self.nodes[c]).sum::<Vec3>() / corners.len() as f64;
        self.nodes.push(x);
        let n = self.nodes.len() - 1;
        self.made.insert(key, n);
        n
    }

    /// The four children of quad `q` (vertex order kept), recorded in `split`.
    fn split_quad(&mut self, q: [usize; 4]) -> [[usize; 4]; 4] {
        let m: Vec<usize> = (0..4)
            .map(|i| self.average(&[q[i], q[(i + 1) % 4]]))
            .collect();
        let c = self.average(&q);
        let kids = [
            [q[0], m[0], c, m[3]],
            [m[0], q[1], m[1], c],
            [c, m[1], q[2], m[2]],
            [m[3], c, m[2], q[3]],
        ];
        self.split.insert(quad_key(&q), kids);
        kids
    }

    /// The eight children of hexahedron `h` (gmsh node order), its faces recorded split.
    fn split_hex(&mut self, h: &[usize]) -> Vec<[usize; 8]> {
        // Lattice point (a, b, c), each 0..=2: the average of the corners whose
        // parametric coordinate is at that end (1: both ends).
        let mut lattice = [[[0usize; 3]; 3]; 3];
        for (a, plane) in lattice.iter_mut().enumerate() {
            for (b, row) in plane.iter_mut().enumerate() {
                for (c, slot) in row.iter_mut().enumerate() {
                    let corners: Vec<usize> = (0..8)
                        .filter(|&n| {
                            let p = CORNER[n];
                            [a, b, c]
                                .iter()
                                .zip(p.iter())
                                .all(|(&l, &e)| l == 1 || l == 2 * e)
                        })
                        .map(|n| h[n])
                        .collect();
                    *slot = self.average(&corners);
                }
            }
        }
        for face in CellKind::Hex.faces() {
            let q = [h[face[0]], h[face[1]], h[face[2]], h[face[3]]];
            if !self.split.contains_key(&quad_key(&q)) {
                self.split_quad(q);
            }
        }
        let mut kids = Vec::with_capacity(8);
        for i in 0..2 {
            for j in 0..2 {
                for k in 0..2 {
                    let mut child = [0; 8];
                    for (n, slot) in child.iter_mut().enumerate() {
                        let p = CORNER[n];
                        *slot = lattice[i + p[0]][j + p[1]][k + p[2]];
                    }
                    kids.push(child);
                }
            }
        }
        kids
    }
}

/// Splits the hexahedra of `raw` overlapping each box until they are `level` times split
/// (all of them, for boxes covering the mesh), keeping face neighbours within one level.
/// Returns the refined mesh (cells in a new order, children after their parents' place)
/// with [`RawMesh::split_faces`] filled. No boxes: `raw` unchanged.
pub fn refine(raw: &RawMesh, boxes: &[RefineBox]) -> Result<RawMesh, RefineError> {
    for (index, b) in boxes.iter().enumerate() {
        if !(1..=6).contains(&b.level) {
            return Err(RefineError::BadBox {
                index,
                what: format!("level must be 1..=6 (got {})", b.level),
            });
        }
        if (0..3).any(|k| b.min[k] >= b.max[k] || b.min[k].is_nan() || b.max[k].is_nan()) {
            return Err(RefineError::BadBox {
                index,
                what: format!("min {:?} must be below max {:?}", b.min, b.max),
            });
        }
    }
    if boxes.is_empty() {
        return Ok(raw.clone());
    }
    if let Some(c) = raw.cells.iter().find(|c| c.kind != CellKind::Hex) {
        return Err(RefineError::NotHex {
            file: raw.source.display().to_string(),
            element_tag: c.element_tag,
            kind: c.kind.name(),
        });
    }
    let mut r = Refiner {
        nodes: raw.nodes.clone(),
        made: HashMap::new(),
        split: raw.split_faces.clone(),
    };
    // Leaf cells: nodes, level, gmsh tag of the original element.
    let mut cells: Vec<([usize; 8], u32, usize)> = raw
        .cells
        .iter()
        .map(|c| {
            let mut n = [0; 8];
            n.copy_from_slice(&c.nodes);
            (n, 0, c.element_tag)
        })
        .collect();
    let top = boxes.iter().map(|b| b.level).max().unwrap_or(0);
    for pass in 0..top {
        let overlaps = |nodes: &[usize; 8], r: &Refiner| -> u32 {
            let (mut lo, mut hi) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
            for &n in nodes {
                lo = lo.inf(&r.nodes[n]);
                hi = hi.sup(&r.nodes[n]);
            }
            boxes
                .iter()
                .filter(|b| (0..3).all(|k| lo[k] < b.max[k] && hi[k] > b.min[k]))
                .map(|b| b.level)
                .max()
                .unwrap_or(0)
        };
        let mut flag: Vec<bool> = cells
            .iter()
            .map(|(n, l, _)| *l == pass && overlaps(n, &r) > pass)
            .collect();
        if !flag.iter().any(|&f| f) {
            continue;
        }
        balance(&cells, &mut flag, &r.split);
        let mut next = Vec::with_capacity(cells.len() + 7 * flag.iter().filter(|&&f| f).count());
        for (c, &(nodes, level, tag)) in cells.iter().enumerate() {
            if flag[c] {
                for kid in r.split_hex(&nodes) {
                    next.push((kid, level + 1, tag));
                }
            } else {
                next.push((nodes, level, tag));
            }
        }
        cells = next;
    }
    // Surface elements on split faces are split with them (as often as their faces).
    let mut boundary_faces = Vec::with_capacity(raw.boundary_faces.len());
    let mut stack: Vec<RawBoundaryFace> = raw.boundary_faces.iter().rev().cloned().collect();
    while let Some(bf) = stack.pop() {
        let kids = (bf.nodes.len() == 4)
            .then(|| {
                let q = [bf.nodes[0], bf.nodes[1], bf.nodes[2], bf.nodes[3]];
                r.split.get(&quad_key(&q)).copied()
            })
            .flatten();
        match kids {
            Some(kids) => {
                for k in kids.iter().rev() {
                    stack.push(RawBoundaryFace {
                        nodes: k.to_vec(),
                        ..bf.clone()
                    });
                }
            }
            None => boundary_faces.push(bf),
        }
    }
    Ok(RawMesh {
        source: raw.source.clone(),
        nodes: r.nodes,
        cells: cells
            .into_iter()
            .map(|(nodes, _, element_tag)| RawCell {
                kind: CellKind::Hex,
                nodes: nodes.to_vec(),
                element_tag,
            })
            .collect(),
        boundary_faces,
        patches: raw.patches.clone(),
        split_faces: r.split,
    })
}

/// Adds to `flag` (cells to split this pass, all of one level) every coarser face
/// neighbour of a flagged cell, repeatedly, so that no face joins cells two levels apart.
/// A cell's coarser neighbours are those holding the parent of one of its faces.
fn balance(
    cells: &[([usize; 8], u32, usize)],
    flag: &mut [bool],
    split: &HashMap<QuadKey, [[usize; 4]; 4]>,
) {
    // Parent of each split quad's children.
    let mut parent: HashMap<QuadKey, QuadKey> = HashMap::new();
    for (p, kids) in split {
        for k in kids {
            parent.insert(quad_key(k), *p);
        }
    }
    // Leaf cells by face key.
    let mut by_face: HashMap<QuadKey, Vec<usize>> = HashMap::new();
    for (c, (nodes, _, _)) in cells.iter().enumerate() {
        for face in CellKind::Hex.faces() {
            let q = [
                nodes[face[0]],
                nodes[face[1]],
                nodes[face[2]],
                nodes[face[3]],
            ];
            by_face.entry(quad_key(&q)).or_default().push(c);
        }
    }
    let mut todo: Vec<usize> = (0..cells.len()).filter(|&c| flag[c]).collect();
    let mut seen: HashSet<usize> = todo.iter().copied().collect();
    while let Some(c) = todo.pop() {
        let (nodes, level, _) = &cells[c];
        for face in CellKind::Hex.faces() {
            let q = [
                nodes[face[0]],
                nodes[face[1]],
                nodes[face[2]],
                nodes[face[3]],
            ];
            let Some(p) = parent.get(&quad_key(&q)) else {
                continue;
            };
            for &n in by_face.get(p).into_iter().flatten() {
                if cells[n].1 < *level && seen.insert(n) {
                    flag[n] = true;
                    todo.push(n);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::gmsh::read_gmsh;
    use super::super::topology::{GlobalTopology, NONE};
    use super::*;

    fn hex_box() -> RawMesh {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes/hex_box_4.msh");
        read_gmsh(&p).expect("hex_box_4.msh")
    }

    /// Every cell closed (signed face areas sum to zero), the volumes add up to the box,
    /// no face joins cells more than one level apart (volume ratio at most 8), every
    /// boundary face on a patch.
    fn check(topo: &GlobalTopology) {
        let total: f64 = topo.cell_volume.iter().sum();
        assert!((total - 1.0).abs() < 1e-12, "volume {total}");
        for c in 0..topo.n_cells() {
            let mut s = Vec3::zeros();
            for &f in &topo.cell_faces[topo.cell_offsets[c]..topo.cell_offsets[c + 1]] {
                s += if topo.owner[f] == c {
                    topo.face_area[f]
                } else {
                    -topo.face_area[f]
                };
            }
            assert!(s.norm() < 1e-14, "cell {c} not closed: {s}");
        }
        for f in 0..topo.n_faces() {
            let n = topo.neighbour[f];
            if n == NONE {
                assert_ne!(topo.patch[f], NONE, "face {f}");
                continue;
            }
            let r = topo.cell_volume[n] / topo.cell_volume[topo.owner[f]];
            assert!(
                (1.0 / 8.0 - 1e-9..=8.0 + 1e-9).contains(&r),
                "face {f}: ratio {r}"
            );
        }
    }

    /// Cells with `n` faces.
    fn with_faces(topo: &GlobalTopology, n: usize) -> usize {
        (0..topo.n_cells())
            .filter(|&c| topo.cell_offsets[c + 1] - topo.cell_offsets[c] == n)
            .count()
    }

    #[test]
    fn one_cell_split_hangs_its_three_neighbours() {
        let raw = hex_box();
        let b = RefineBox {
            min: [0.01; 3],
            max: [0.2; 3],
            level: 1,
        };
        let fine = refine(&raw, &[b]).expect("refine");
        assert_eq!(fine.cells.len(), 64 - 1 + 8);
        // The corner cell's three outer faces, split into 4 each: 12 extra surface quads.
        assert_eq!(fine.boundary_faces.len(), raw.boundary_faces.len() + 9);
        let topo = GlobalTopology::build(&fine).expect("topology");
        check(&topo);
        // Three coarse neighbours hold 4 faces in place of one.
        assert_eq!(with_faces(&topo, 9), 3);
        assert_eq!(with_faces(&topo, 6), 71 - 3);
        // Each hanging face points from the fine cell into the coarse one.
        let hanging = (0..topo.n_faces())
            .filter(|&f| {
                let n = topo.neighbour[f];
                n != NONE && topo.cell_volume[n] > 4.0 * topo.cell_volume[topo.owner[f]]
            })
            .count();
        assert_eq!(hanging, 12);
    }

    #[test]
    fn two_levels_are_balanced() {
        let raw = hex_box();
        // A small box inside the second cell along each axis, near its face with the first:
        // its corner child is split again and the first cells must follow.
        let b = RefineBox {
            min: [0.26; 3],
            max: [0.27; 3],
            level: 2,
        };
        let fine = refine(&raw, &[b]).expect("refine");
        let topo = GlobalTopology::build(&fine).expect("topology");
        check(&topo);
        let h = |c: usize| topo.cell_volume[c].cbrt();
        let finest = (0..topo.n_cells())
            .filter(|&c| (h(c) - 0.0625).abs() < 1e-9)
            .count();
        assert_eq!(finest, 8);
        // Balance: the three cells across the faces of the twice-split child were split.
        let once = (0..topo.n_cells())
            .filter(|&c| (h(c) - 0.125).abs() < 1e-9)
            .count();
        assert_eq!(once, 7 + 3 * 8);
        // Without the balance the same split would leave 2-level jumps: check() above
        // would fail; and a box outside the mesh splits nothing.
        let far = RefineBox {
            min: [2.0; 3],
            max: [3.0; 3],
            level: 2,
        };
        assert_eq!(refine(&raw, &[far]).expect("refine").cells.len(), 64);
    }

    #[test]
    fn whole_mesh_refined_twice_is_the_uniform_16_cube() {
        let raw = hex_box();
        let all = RefineBox {
            min: [-1.0; 3],
            max: [2.0; 3],
            level: 2,
        };
        let fine = refine(&raw, &[all]).expect("refine");
        assert_eq!(fine.cells.len(), 64 * 64);
        assert_eq!(fine.nodes.len(), 17 * 17 * 17);
        assert_eq!(fine.boundary_faces.len(), 6 * 16 * 16);
        let topo = GlobalTopology::build(&fine).expect("topology");
        check(&topo);
        assert_eq!(with_faces(&topo, 6), topo.n_cells());
    }

    #[test]
    fn bad_boxes_and_other_elements_are_refused() {
        let raw = hex_box();
        let b = |level, max| RefineBox {
            min: [0.0; 3],
            max,
            level,
        };
        let e = refine(&raw, &[b(1, [1.0; 3]), b(0, [1.0; 3])]).unwrap_err();
        assert!(e.to_string().contains("box 1: level must be 1..=6"), "{e}");
        let e = refine(&raw, &[b(1, [1.0, 0.0, 1.0])]).unwrap_err();
        assert!(e.to_string().contains("box 0: min"), "{e}");
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes/tet_box_4.msh");
        let tets = read_gmsh(&p).expect("tet_box_4.msh");
        let e = refine(&tets, &[b(1, [1.0; 3])]).unwrap_err();
        assert!(
            e.to_string().contains("tet_box_4.msh") && e.to_string().contains("tet"),
            "{e}"
        );
    }
}
