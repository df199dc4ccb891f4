//! Face-based topology of the whole (replicated) mesh, built from gmsh elements.
//!
//! Every element face is matched with its twin by its sorted vertex list; a face seen
//! once is a boundary face and must coincide with a surface element of a physical group
//! (its patch). A face seen three times is a non-manifold mesh and is rejected. Each
//! element's own signed volume (from its gmsh node order) is checked before anything
//! else, so an inverted element is named by its gmsh tag.
//!
//! Periodic patch pairs ([`GlobalTopology::build_periodic`], see [`super::periodic`])
//! are joined afterwards: each face of patch `a` and its translate on patch `b` become
//! one interior face (owner on `a`, `a`-side geometry), the `b` faces are removed, both
//! patches leave [`GlobalTopology::patches`], and [`GlobalTopology::periodic`] keeps the
//! `b` side of each joined face. The cell graph (for the partitioner) and the ghost
//! layer then include the periodic neighbours like any other.

use std::collections::HashMap;

use super::geometry::{cell_volume_centroid, face_area_centroid};
use super::periodic::{self, PeriodicLink, PeriodicPair, PeriodicTranslation};
use super::raw::{RawMesh, Vec3};
use super::MeshError;

/// Marker for "no neighbour" (boundary face) and "no patch" (interior face).
pub const NONE: usize = usize::MAX;

/// Faces of the whole mesh in file numbering, each oriented out of its owner.
#[derive(Debug, Clone)]
pub struct GlobalTopology {
    /// CSR offsets into `face_nodes`, length `n_faces + 1`.
    pub face_offsets: Vec<usize>,
    /// Vertex lists of all faces, ordered so the right-hand normal leaves the owner.
    pub face_nodes: Vec<usize>,
    /// Owner cell of each face (file numbering).
    pub owner: Vec<usize>,
    /// Neighbour cell of each face, or [`NONE`] on the boundary.
    pub neighbour: Vec<usize>,
    /// Patch of each boundary face (index into `patches`), or [`NONE`] for interior
    /// faces.
    pub patch: Vec<usize>,
    /// Patch names: the file's physical groups, in file order, less the periodic ones.
    pub patches: Vec<String>,
    /// Area vector of each face (outward from the owner) [m²].
    pub face_area: Vec<Vec3>,
    /// Centroid of each face [m].
    pub face_centre: Vec<Vec3>,
    /// Volume of each cell [m³].
    pub cell_volume: Vec<f64>,
    /// Centroid of each cell [m].
    pub cell_centre: Vec<Vec3>,
    /// CSR offsets into `cell_faces`, length `n_cells + 1`.
    pub cell_offsets: Vec<usize>,
    /// Faces of each cell.
    pub cell_faces: Vec<usize>,
    /// Periodic (joined) faces, by increasing face; empty without periodic pairs.
    pub periodic: Vec<PeriodicLink>,
    /// The periodic pairs joined, in the order given, with their translations.
    pub translations: Vec<PeriodicTranslation>,
}

type FaceKey = [usize; 4];

fn face_key(nodes: &[usize]) -> Result<FaceKey, usize> {
    if nodes.len() > 4 {
        return Err(nodes.len());
    }
    let mut k = [NONE; 4];
    k[..nodes.len()].copy_from_slice(nodes);
    k.sort_unstable();
    Ok(k)
}

impl GlobalTopology {
    /// Number of faces.
    pub fn n_faces(&self) -> usize {
        self.owner.len()
    }

    /// Number of cells.
    pub fn n_cells(&self) -> usize {
        self.cell_volume.len()
    }

    /// Vertices of face `f`.
    pub fn face(&self, f: usize) -> &[usize] {
        &self.face_nodes[self.face_offsets[f]..self.face_offsets[f + 1]]
    }

    /// The periodic link of face `f`, if `f` is a joined face.
    pub fn periodic_link(&self, f: usize) -> Option<&PeriodicLink> {
        self.periodic
            .binary_search_by_key(&f, |l| l.face)
            .ok()
            .map(|k| &self.periodic[k])
    }

    /// [`build`](Self::build), then joins the faces of each periodic pair (see
    /// [`super::periodic`]). With no pairs, the same as `build`.
    pub fn build_periodic(raw: &RawMesh, pairs: &[PeriodicPair]) -> Result<Self, MeshError> {
        let mut topo = GlobalTopology::build(raw)?;
        periodic::connect(raw, &mut topo, pairs)?;
        Ok(topo)
    }

    /// Builds faces, matches boundary faces to patches and computes the geometry.
    pub fn build(raw: &RawMesh) -> Result<Self, MeshError> {
        let file = raw.source.display().to_string();
        // Element-own orientation check first: an inverted element is a file defect.
        for cell in &raw.cells {
            let faces = cell.kind.faces().iter().map(|lf| {
                let nodes: Vec<usize> = lf.iter().map(|&i| cell.nodes[i]).collect();
                face_area_centroid(&raw.nodes, &nodes)
            });
            let faces: Vec<(Vec3, Vec3)> = faces.collect();
            let (v, _) = cell_volume_centroid(faces.iter().copied());
            if v.is_nan() || v <= 0.0 {
                return Err(MeshError::InvertedCell {
                    file: file.clone(),
                    element_tag: cell.element_tag,
                    kind: cell.kind.name(),
                    volume: v,
                });
            }
        }

        let n_guess: usize = raw.cells.iter().map(|c| c.kind.faces().len()).sum();
        let mut index: HashMap<FaceKey, usize> = HashMap::with_capacity(n_guess / 2 + 16);
        let mut face_offsets = vec![0];
        let mut face_nodes = Vec::with_capacity(n_guess * 2);
        let mut owner = Vec::with_capacity(n_guess / 2);
        let mut neighbour = Vec::with_capacity(n_guess / 2);
        let mut cell_offsets = vec![0];
        let mut cell_faces = Vec::with_capacity(n_guess);
        let mut local = Vec::with_capacity(4);
        for (c, cell) in raw.cells.iter().enumerate() {
            for lf in cell.kind.faces() {
                local.clear();
                local.extend(lf.iter().map(|&i| cell.nodes[i]));
                let key = face_key(&local).map_err(|n| MeshError::Unsupported {
                    file: file.clone(),
                    what: format!("a face with {n} vertices"),
                })?;
                match index.get(&key) {
                    None => {
                        let f = owner.len();
                        index.insert(key, f);
                        face_nodes.extend_from_slice(&local);
                        face_offsets.push(face_nodes.len());
                        owner.push(c);
                        neighbour.push(NONE);
                        cell_faces.push(f);
                    }
                    Some(&f) => {
                        if neighbour[f] != NONE || owner[f] == c {
                            return Err(MeshError::NonManifold {
                                file: file.clone(),
                                element_tag: cell.element_tag,
                                nodes: local.iter().map(|n| n + 1).collect(),
                            });
                        }
                        neighbour[f] = c;
                        cell_faces.push(f);
                    }
                }
            }
            cell_offsets.push(cell_faces.len());
        }

        let n_faces = owner.len();
        let mut patch = vec![NONE; n_faces];
        for bf in &raw.boundary_faces {
            let Ok(key) = face_key(&bf.nodes) else {
                continue;
            };
            if let Some(&f) = index.get(&key) {
                if neighbour[f] == NONE {
                    patch[f] = bf.patch;
                }
                // Surface elements on interior faces (baffles, internal groups) are
                // not boundaries: ignored.
            }
        }

        if !raw.split_faces.is_empty() {
            join_hanging(
                &raw.split_faces,
                &index,
                &mut face_offsets,
                &mut face_nodes,
                &mut owner,
                &mut neighbour,
                &mut patch,
                &mut cell_offsets,
                &mut cell_faces,
            );
        }
        let n_faces = owner.len();

        let mut face_area = Vec::with_capacity(n_faces);
        let mut face_centre = Vec::with_capacity(n_faces);
        for f in 0..n_faces {
            let (s, c) = face_area_centroid(
                &raw.nodes,
                &face_nodes[face_offsets[f]..face_offsets[f + 1]],
            );
            face_area.push(s);
            face_centre.push(c);
        }

        for f in 0..n_faces {
            if neighbour[f] == NONE && patch[f] == NONE {
                let cell = &raw.cells[owner[f]];
                let nodes: Vec<usize> = face_nodes[face_offsets[f]..face_offsets[f + 1]]
                    .iter()
                    .map(|n| n + 1)
                    .collect();
                return Err(MeshError::UnpatchedBoundaryFace {
                    file,
                    element_tag: cell.element_tag,
                    nodes,
                    centre: face_centre[f],
                });
            }
        }

        let n_cells = raw.cells.len();
        let mut cell_volume = Vec::with_capacity(n_cells);
        let mut cell_centre = Vec::with_capacity(n_cells);
        for c in 0..n_cells {
            let faces = cell_faces[cell_offsets[c]..cell_offsets[c + 1]]
                .iter()
                .map(|&f| {
                    let s = if owner[f] == c {
                        face_area[f]
                    } else {
                        -face_area[f]
                    };
                    (s, face_centre[f])
                });
            let (v, x) = cell_volume_centroid(faces);
            cell_volume.push(v);
            cell_centre.push(x);
        }

        // Cells on the same side of their shared face (gmsh can write such overlapping
        // tetrahedra without a warning): the face normal must point from owner to neighbour.
        for f in 0..n_faces {
            let n = neighbour[f];
            if n != NONE && (cell_centre[n] - cell_centre[owner[f]]).dot(&face_area[f]) <= 0.0 {
                return Err(MeshError::Tangled {
                    file,
                    element_tags: [raw.cells[owner[f]].element_tag, raw.cells[n].element_tag],
                    centre: face_centre[f],
                });
            }
        }

        Ok(GlobalTopology {
            face_offsets,
            face_nodes,
            owner,
            neighbour,
            patch,
            patches: raw.patches.clone(),
            face_area,
            face_centre,
            cell_volume,
            cell_centre,
            cell_offsets,
            cell_faces,
            periodic: Vec::new(),
            translations: Vec::new(),
        })
    }
}

/// Joins each unmatched face split by local refinement ([`RawMesh::split_faces`]) to the
/// finer cells holding its four children: each child becomes an interior face (owner the
/// fine cell, oriented out of it; neighbour the coarse cell), the coarse cell lists the
/// four in place of its whole face, and the whole face is dropped (faces renumbered).
#[allow(clippy::too_many_arguments)]
fn join_hanging(
    split: &HashMap<[usize; 4], [[usize; 4]; 4]>,
    index: &HashMap<FaceKey, usize>,
    face_offsets: &mut Vec<usize>,
    face_nodes: &mut Vec<usize>,
    owner: &mut Vec<usize>,
    neighbour: &mut Vec<usize>,
    patch: &mut Vec<usize>,
    cell_offsets: &mut Vec<usize>,
    cell_faces: &mut Vec<usize>,
) {
    let n_faces = owner.len();
    let mut replaced: HashMap<usize, [usize; 4]> = HashMap::new();
    for f in 0..n_faces {
        if neighbour[f] != NONE || patch[f] != NONE {
            continue;
        }
        let nodes = &face_nodes[face_offsets[f]..face_offsets[f + 1]];
        let Ok(key) = face_key(nodes) else { continue };
        let Some(kids) = split.get(&key) else {
            continue;
        };
        let mut ids = [NONE; 4];
        for (slot, k) in ids.iter_mut().zip(kids) {
            let Ok(kk) = face_key(k) else { break };
            match index.get(&kk) {
                Some(&g) if neighbour[g] == NONE && patch[g] == NONE && owner[g] != owner[f] => {
                    *slot = g
                }
                _ => break,
            }
        }
        if ids.iter().all(|&g| g != NONE) {
            for &g in &ids {
                neighbour[g] = owner[f];
            }
            replaced.insert(f, ids);
        }
    }
    if replaced.is_empty() {
        return;
    }
    let mut new_id = vec![NONE; n_faces];
    let mut next = 0;
    for (f, id) in new_id.iter_mut().enumerate() {
        if !replaced.contains_key(&f) {
            *id = next;
            next += 1;
        }
    }
    let (mut offsets, mut nodes_out, mut own, mut nbr, mut pat) = (
        vec![0],
        Vec::with_capacity(face_nodes.len()),
        Vec::new(),
        Vec::new(),
        Vec::new(),
    );
    for f in 0..n_faces {
        if new_id[f] == NONE {
            continue;
        }
        nodes_out.extend_from_slice(&face_nodes[face_offsets[f]..face_offsets[f + 1]]);
        offsets.push(nodes_out.len());
        own.push(owner[f]);
        nbr.push(neighbour[f]);
        pat.push(patch[f]);
    }
    let mut c_offsets = vec![0];
    let mut c_faces = Vec::with_capacity(cell_faces.len() + 3 * replaced.len());
    for c in 0..cell_offsets.len() - 1 {
        for &f in &cell_faces[cell_offsets[c]..cell_offsets[c + 1]] {
            match replaced.get(&f) {
                Some(kids) => c_faces.extend(kids.iter().map(|&g| new_id[g])),
                None => c_faces.push(new_id[f]),
            }
        }
        c_offsets.push(c_faces.len());
    }
    *face_offsets = offsets;
    *face_nodes = nodes_out;
    *owner = own;
    *neighbour = nbr;
    *patch = pat;
    *cell_offsets = c_offsets;
    *cell_faces = c_faces;
}
