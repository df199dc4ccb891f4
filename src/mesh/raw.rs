//! Element-level mesh as read from a mesh file, before any face topology is built.
//!
//! A [`RawMesh`] holds the node coordinates, the first-order volume elements (cells) and the
//! surface elements that carry a patch name (a gmsh 2D physical group). Every rank reads and
//! holds the whole of it; the topology code derives the owner/neighbour face list from it and
//! the partitioner distributes the result.
//!
//! Local node numbering follows gmsh (manual, section "Node ordering"). With reference
//! coordinates $\boldsymbol\xi = (u, v, w)$:
//!
//! | kind    | nodes 0..n-1 |
//! |---------|--------------|
//! | tet     | (0,0,0) (1,0,0) (0,1,0) (0,0,1) |
//! | hex     | (-1,-1,-1) (1,-1,-1) (1,1,-1) (-1,1,-1) (-1,-1,1) (1,-1,1) (1,1,1) (-1,1,1) |
//! | prism   | (0,0,-1) (1,0,-1) (0,1,-1) (0,0,1) (1,0,1) (0,1,1) |
//! | pyramid | (-1,-1,0) (1,-1,0) (1,1,0) (-1,1,0) (0,0,1) |
//!
//! An element is positively oriented when its Jacobian $\det(\partial\mathbf{x}/\partial
//! \boldsymbol\xi)$ is positive, which gmsh guarantees for the elements it generates. For such an
//! element each face in [`CellKind::faces`] lists its nodes $\mathbf{x}_0 \dots \mathbf{x}_{m-1}$
//! so that the right-hand (Newell) area vector
//! $\mathbf{S} = \tfrac12 \sum_k \mathbf{x}_k \times \mathbf{x}_{k+1}$ points out of the cell.
//! The tables were checked against the manual and numerically on gmsh-generated elements (the
//! tests here on the reference elements, `mesh::gmsh` tests on whole meshes).

use nalgebra::Vector3;
use std::path::PathBuf;

/// A point or vector in physical space \[m\].
pub type Vec3 = Vector3<f64>;

/// Volume element kinds (first-order only).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CellKind {
    /// 4-node tetrahedron (gmsh type 4).
    Tet,
    /// 8-node hexahedron (gmsh type 5).
    Hex,
    /// 6-node triangular prism, or wedge (gmsh type 6).
    Prism,
    /// 5-node pyramid with a quadrilateral base (gmsh type 7).
    Pyramid,
}

const TET_FACES: [&[usize]; 4] = [&[0, 2, 1], &[0, 1, 3], &[0, 3, 2], &[1, 2, 3]];
const HEX_FACES: [&[usize]; 6] = [
    &[0, 4, 7, 3],
    &[1, 2, 6, 5],
    &[0, 1, 5, 4],
    &[2, 3, 7, 6],
    &[0, 3, 2, 1],
    &[4, 5, 6, 7],
];
const PRISM_FACES: [&[usize]; 5] = [
    &[0, 2, 1],
    &[3, 4, 5],
    &[0, 1, 4, 3],
    &[1, 2, 5, 4],
    &[0, 3, 5, 2],
];
const PYRAMID_FACES: [&[usize]; 5] = [
    &[0, 3, 2, 1],
    &[0, 1, 4],
    &[1, 2, 4],
    &[2, 3, 4],
    &[3, 0, 4],
];

impl CellKind {
    /// All kinds, in declaration order.
    pub const ALL: [CellKind; 4] = [
        CellKind::Tet,
        CellKind::Hex,
        CellKind::Prism,
        CellKind::Pyramid,
    ];

    /// Number of nodes of the element.
    pub fn n_nodes(self) -> usize {
        match self {
            CellKind::Tet => 4,
            CellKind::Hex => 8,
            CellKind::Prism => 6,
            CellKind::Pyramid => 5,
        }
    }

    /// Lower-case name, for messages and logs.
    pub fn name(self) -> &'static str {
        match self {
            CellKind::Tet => "tetrahedron",
            CellKind::Hex => "hexahedron",
            CellKind::Prism => "prism",
            CellKind::Pyramid => "pyramid",
        }
    }

    /// Faces as local node indices in gmsh node ordering, each ordered so that its right-hand
    /// normal points OUT of the cell (for a positively oriented gmsh element).
    ///
    /// Tet: 4 triangles (opposite nodes 3, 2, 1, 0). Hex: 6 quads ($u=-1$, $u=1$, $v=-1$,
    /// $v=1$, $w=-1$, $w=1$). Prism: 2 triangles ($w=-1$, $w=1$) then 3 quads ($v=0$,
    /// $u+v=1$, $u=0$). Pyramid: the quad base, then 4 triangles (sides $v=-1$, $u=1$, $v=1$,
    /// $u=-1$).
    pub fn faces(self) -> &'static [&'static [usize]] {
        match self {
            CellKind::Tet => &TET_FACES,
            CellKind::Hex => &HEX_FACES,
            CellKind::Prism => &PRISM_FACES,
            CellKind::Pyramid => &PYRAMID_FACES,
        }
    }
}

/// One volume element.
#[derive(Clone, Debug, PartialEq)]
pub struct RawCell {
    /// Element kind; `nodes.len() == kind.n_nodes()`.
    pub kind: CellKind,
    /// 0-based indices into [`RawMesh::nodes`], in gmsh local order.
    pub nodes: Vec<usize>,
    /// gmsh element tag, for error messages.
    pub element_tag: usize,
}

/// One surface element (triangle or quadrilateral) that belongs to a named boundary patch.
#[derive(Clone, Debug, PartialEq)]
pub struct RawBoundaryFace {
    /// 0-based indices into [`RawMesh::nodes`], in the order of the file (orientation is not
    /// guaranteed: the topology code matches faces by node set).
    pub nodes: Vec<usize>,
    /// Index into [`RawMesh::patches`].
    pub patch: usize,
    /// gmsh element tag, for error messages.
    pub element_tag: usize,
}

/// Element-level mesh as read from a file (replicated on every rank).
#[derive(Clone, Debug, PartialEq)]
pub struct RawMesh {
    /// File the mesh was read from, for messages.
    pub source: PathBuf,
    /// Node coordinates \[m\].
    pub nodes: Vec<Vec3>,
    /// Volume elements.
    pub cells: Vec<RawCell>,
    /// Surface elements carrying a patch.
    pub boundary_faces: Vec<RawBoundaryFace>,
    /// Patch names, indexed by [`RawBoundaryFace::patch`]; unique.
    pub patches: Vec<String>,
    /// Quadrilaterals split by local refinement ([`super::refine`]): sorted vertex key →
    /// the four children. A cell face found here whose children are faces of finer cells
    /// is joined to them (hanging nodes); empty for a mesh read from a file.
    pub split_faces: std::collections::HashMap<[usize; 4], [[usize; 4]; 4]>,
}

impl RawMesh {
    /// Number of cells of the given kind.
    pub fn count_cells(&self, kind: CellKind) -> usize {
        self.cells.iter().filter(|c| c.kind == kind).count()
    }

    /// Index of the patch with this name, if any.
    pub fn patch_index(&self, name: &str) -> Option<usize> {
        self.patches.iter().position(|p| p == name)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::collections::{HashMap, HashSet};

    /// Reference-element node coordinates from the gmsh manual.
    fn reference_nodes(kind: CellKind) -> Vec<Vec3> {
        let v = |x: f64, y: f64, z: f64| Vec3::new(x, y, z);
        match kind {
            CellKind::Tet => vec![v(0., 0., 0.), v(1., 0., 0.), v(0., 1., 0.), v(0., 0., 1.)],
            CellKind::Hex => vec![
                v(-1., -1., -1.),
                v(1., -1., -1.),
                v(1., 1., -1.),
                v(-1., 1., -1.),
                v(-1., -1., 1.),
                v(1., -1., 1.),
                v(1., 1., 1.),
                v(-1., 1., 1.),
            ],
            CellKind::Prism => vec![
                v(0., 0., -1.),
                v(1., 0., -1.),
                v(0., 1., -1.),
                v(0., 0., 1.),
                v(1., 0., 1.),
                v(0., 1., 1.),
            ],
            CellKind::Pyramid => vec![
                v(-1., -1., 0.),
                v(1., -1., 0.),
                v(1., 1., 0.),
                v(-1., 1., 0.),
                v(0., 0., 1.),
            ],
        }
    }

    /// Newell area vector of a polygon (independent of `geometry`, for checking it).
    pub(crate) fn area_vector(x: &[Vec3]) -> Vec3 {
        let mut s = Vec3::zeros();
        for k in 0..x.len() {
            s += x[k].cross(&x[(k + 1) % x.len()]);
        }
        0.5 * s
    }

    /// Vertex average.
    pub(crate) fn centroid(x: &[Vec3]) -> Vec3 {
        x.iter().sum::<Vec3>() / x.len() as f64
    }

    /// Reference element mapped by a proper affine map (positive determinant), so the test does
    /// not depend on the symmetric reference shape.
    fn mapped_nodes(kind: CellKind) -> Vec<Vec3> {
        let a = nalgebra::Matrix3::new(1.3, 0.2, -0.1, 0.1, 0.9, 0.3, -0.2, 0.1, 1.1);
        assert!(a.determinant() > 0.0);
        let b = Vec3::new(0.5, -2.0, 3.0);
        reference_nodes(kind).iter().map(|x| a * x + b).collect()
    }

    #[test]
    fn face_counts_and_sizes() {
        let count = |k: CellKind, m: usize| k.faces().iter().filter(|f| f.len() == m).count();
        assert_eq!((count(CellKind::Tet, 3), count(CellKind::Tet, 4)), (4, 0));
        assert_eq!((count(CellKind::Hex, 3), count(CellKind::Hex, 4)), (0, 6));
        assert_eq!(
            (count(CellKind::Prism, 3), count(CellKind::Prism, 4)),
            (2, 3)
        );
        assert_eq!(
            (count(CellKind::Pyramid, 3), count(CellKind::Pyramid, 4)),
            (4, 1)
        );
        for kind in CellKind::ALL {
            assert_eq!(reference_nodes(kind).len(), kind.n_nodes());
            assert!(!kind.name().is_empty());
        }
    }

    #[test]
    fn faces_use_valid_distinct_nodes_and_cover_every_node() {
        for kind in CellKind::ALL {
            let mut used = HashSet::new();
            for face in kind.faces() {
                let set: HashSet<_> = face.iter().copied().collect();
                assert_eq!(
                    set.len(),
                    face.len(),
                    "{kind:?} face {face:?} repeats a node"
                );
                assert!(face.iter().all(|&i| i < kind.n_nodes()));
                used.extend(set);
            }
            assert_eq!(used.len(), kind.n_nodes(), "{kind:?}");
        }
    }

    /// Each edge is shared by exactly two faces and traversed in opposite directions by them:
    /// the faces form a closed, consistently oriented surface.
    #[test]
    fn faces_form_closed_consistently_oriented_surface() {
        for kind in CellKind::ALL {
            let mut directed: HashMap<(usize, usize), usize> = HashMap::new();
            for face in kind.faces() {
                for k in 0..face.len() {
                    *directed
                        .entry((face[k], face[(k + 1) % face.len()]))
                        .or_default() += 1;
                }
            }
            for (&(a, b), &n) in &directed {
                assert_eq!(n, 1, "{kind:?}: edge {a}->{b} used {n} times");
                assert_eq!(
                    directed.get(&(b, a)),
                    Some(&1),
                    "{kind:?}: edge {a}->{b} unmatched"
                );
            }
            let n_edges = directed.len() / 2;
            let expected = match kind {
                CellKind::Tet => 6,
                CellKind::Hex => 12,
                CellKind::Prism => 9,
                CellKind::Pyramid => 8,
            };
            assert_eq!(n_edges, expected, "{kind:?}");
        }
    }

    #[test]
    fn face_normals_point_out_of_the_cell() {
        for kind in CellKind::ALL {
            for x in [reference_nodes(kind), mapped_nodes(kind)] {
                let c = centroid(&x);
                let mut closed = Vec3::zeros();
                for face in kind.faces() {
                    let fx: Vec<Vec3> = face.iter().map(|&i| x[i]).collect();
                    let s = area_vector(&fx);
                    closed += s;
                    assert!(
                        s.dot(&(centroid(&fx) - c)) > 0.0,
                        "{kind:?} face {face:?} points inward"
                    );
                    // Planar faces on these elements: every node lies in the face plane.
                    let n = s.normalize();
                    for p in &fx {
                        assert!((p - fx[0]).dot(&n).abs() < 1e-12);
                    }
                }
                assert!(
                    closed.norm() < 1e-12,
                    "{kind:?}: sum of area vectors {closed}"
                );
            }
        }
    }

    /// Divergence theorem: $V = \tfrac13 \sum_f \mathbf{x}_f \cdot \mathbf{S}_f$ reproduces the
    /// reference volumes, positive, which only holds with outward normals.
    #[test]
    fn divergence_theorem_gives_reference_volume() {
        for (kind, v_ref) in [
            (CellKind::Tet, 1.0 / 6.0),
            (CellKind::Hex, 8.0),
            (CellKind::Prism, 1.0),
            (CellKind::Pyramid, 4.0 / 3.0),
        ] {
            let x = reference_nodes(kind);
            let v: f64 = kind
                .faces()
                .iter()
                .map(|face| {
                    let fx: Vec<Vec3> = face.iter().map(|&i| x[i]).collect();
                    centroid(&fx).dot(&area_vector(&fx)) / 3.0
                })
                .sum();
            assert!((v - v_ref).abs() < 1e-12, "{kind:?}: {v} != {v_ref}");
        }
    }

    #[test]
    fn raw_mesh_helpers() {
        let mesh = RawMesh {
            source: PathBuf::from("x.msh"),
            nodes: reference_nodes(CellKind::Tet),
            cells: vec![RawCell {
                kind: CellKind::Tet,
                nodes: vec![0, 1, 2, 3],
                element_tag: 1,
            }],
            boundary_faces: vec![RawBoundaryFace {
                nodes: vec![0, 2, 1],
                patch: 0,
                element_tag: 2,
            }],
            patches: vec!["wall".to_string()],
            split_faces: Default::default(),
        };
        assert_eq!(mesh.count_cells(CellKind::Tet), 1);
        assert_eq!(mesh.count_cells(CellKind::Hex), 0);
        assert_eq!(mesh.patch_index("wall"), Some(0));
        assert_eq!(mesh.patch_index("inlet"), None);
    }
}
