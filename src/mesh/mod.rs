//! Distributed polyhedral mesh.
//!
//! Every rank reads the gmsh file ([`gmsh::read_gmsh`]) and builds the face topology of
//! the whole mesh ([`topology::GlobalTopology`]); the cell graph is then partitioned
//! with PT-Scotch through PETSc's `MatPartitioning`, and cells are renumbered so that
//! each rank owns one contiguous range of global cell ids (PETSc's MPIAIJ row ranges).
//! Each rank keeps its owned cells, one layer of ghost cells (the face neighbours owned
//! by other ranks, in increasing global id) and every face touching an owned cell.
//!
//! Faces follow OpenFOAM's convention: interior faces first, oriented from the owner
//! (the lower *global* id) to the neighbour, then boundary faces grouped by patch. A
//! face between an owned and a ghost cell (a processor face) is stored on both ranks with
//! the same orientation and the same geometry, so a flux evaluated on it is bitwise the
//! same on both sides. Cells are polyhedra and faces are vertex lists: nothing in the
//! geometry or the operators depends on the element type.
//!
//! Periodic patch pairs ([`Mesh::read_periodic`], [`periodic`]) are joined in the global
//! topology, so a periodic face is an interior face like any other: its neighbour may be
//! a ghost, and [`Mesh::delta`] holds the neighbour's centre as seen across the face
//! (translated), which is all the operators use. Code that needs the neighbour's
//! position relative to the face uses [`Mesh::neighbour_centre`], never
//! `cell_centre[neighbour[f]]`.
//!
//! Limitation (for now): the file is read and its topology built on every rank; the
//! local mesh is then extracted. This is fine to a few million cells on a node; a
//! parallel reader replaces it later without changing [`Mesh`].

pub mod geometry;
pub mod gmsh;
pub mod halo;
pub mod periodic;
pub mod quality;
pub mod raw;
pub mod refine;
pub mod topology;

use std::path::{Path, PathBuf};

use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::traits::*;

pub use halo::Halo;
pub use periodic::{PeriodicError, PeriodicFaces, PeriodicPair, PeriodicTranslation};
pub use raw::{CellKind, RawMesh, Vec3};
use topology::{GlobalTopology, NONE};

/// Errors raised while reading or building a mesh. Each names the file.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The gmsh reader failed.
    #[error(transparent)]
    Gmsh(#[from] gmsh::GmshError),
    /// An element whose own node order gives a non-positive volume.
    #[error("{file}: inverted cell: {kind} element {element_tag} has volume {volume:.3e} (nodes in the wrong order or a tangled element)")]
    InvertedCell {
        /// Mesh file.
        file: String,
        /// gmsh element tag.
        element_tag: usize,
        /// Element kind.
        kind: &'static str,
        /// Signed volume found.
        volume: f64,
    },
    /// A boundary face that lies in no 2D physical group.
    #[error("{file}: boundary face with nodes {nodes:?} (centre {centre:?}) of element {element_tag} belongs to no physical group; every boundary surface needs a named 2D physical group (a patch)")]
    UnpatchedBoundaryFace {
        /// Mesh file.
        file: String,
        /// gmsh tag of the element owning the face.
        element_tag: usize,
        /// gmsh node tags of the face.
        nodes: Vec<usize>,
        /// Face centroid.
        centre: Vec3,
    },
    /// Two cells lying on the same side of their shared face.
    #[error("{file}: tangled cells: elements {element_tags:?} lie on the same side of their shared face at {centre:?} (overlapping elements; remesh)")]
    Tangled {
        /// Mesh file.
        file: String,
        /// gmsh tags of the two elements.
        element_tags: [usize; 2],
        /// Face centroid.
        centre: Vec3,
    },
    /// A face shared by more than two elements.
    #[error("{file}: non-manifold mesh: face with nodes {nodes:?} of element {element_tag} is shared by more than two elements")]
    NonManifold {
        /// Mesh file.
        file: String,
        /// gmsh element tag.
        element_tag: usize,
        /// gmsh node tags of the face.
        nodes: Vec<usize>,
    },
    /// Something the mesh code does not handle.
    #[error("{file}: unsupported: {what}")]
    Unsupported {
        /// Mesh file.
        file: String,
        /// What it was.
        what: String,
    },
    /// Generating a mesh from a .geo file failed.
    #[error("{file}: gmsh failed: {message}")]
    Generate {
        /// The .geo file.
        file: String,
        /// gmsh's output or the reason.
        message: String,
    },
    /// A periodic patch pair cannot be joined (boxed: the details are large).
    #[error(transparent)]
    Periodic(Box<periodic::PeriodicError>),
    /// Partitioning failed.
    #[error("partitioning {file} failed: {source}")]
    Partition {
        /// Mesh file.
        file: String,
        /// PETSc's error.
        source: crate::linalg::LinalgError,
    },
}

impl From<periodic::PeriodicError> for MeshError {
    fn from(e: periodic::PeriodicError) -> Self {
        MeshError::Periodic(Box::new(e))
    }
}

/// A named range of boundary faces (a gmsh 2D physical group).
#[derive(Debug, Clone)]
pub struct Patch {
    /// Physical group name.
    pub name: String,
    /// First face of the patch in the local face numbering.
    pub start: usize,
    /// Number of local faces on the patch.
    pub len: usize,
}

impl Patch {
    /// Local face indices of the patch.
    pub fn faces(&self) -> std::ops::Range<usize> {
        self.start..self.start + self.len
    }
}

/// The cells one rank owns: how many and the bounding box of their centres [m].
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize, Default, PartialEq)]
pub struct RankPart {
    /// Owned cells.
    pub cells: usize,
    /// Smallest cell-centre coordinates.
    pub min: [f64; 3],
    /// Largest cell-centre coordinates.
    pub max: [f64; 3],
}

/// One rank's part of the mesh with its ghost layer and geometry.
pub struct Mesh {
    /// Communicator the mesh is distributed over (a duplicate of the caller's).
    pub comm: SimpleCommunicator,
    /// The mesh file.
    pub source: PathBuf,
    /// Owned cells: local ids `0..n_owned`.
    pub n_owned: usize,
    /// Ghost cells: local ids `n_owned..n_owned + n_ghost`.
    pub n_ghost: usize,
    /// Global id of local cell 0.
    pub global_start: usize,
    /// Number of cells over all ranks.
    pub n_global: usize,
    /// First global id of each rank, plus the total (length `size + 1`).
    pub rank_starts: Vec<usize>,
    /// Global id of each ghost cell.
    pub ghost_global: Vec<usize>,
    /// Points used by local faces [m].
    pub points: Vec<Vec3>,
    /// CSR offsets into `face_nodes`.
    pub face_offsets: Vec<usize>,
    /// Local point ids of each face, right-hand normal out of the owner.
    pub face_nodes: Vec<usize>,
    /// Number of interior faces (faces `0..n_internal`, the rest are boundary faces).
    pub n_internal: usize,
    /// Local owner cell of every face (for boundary faces always an owned cell).
    pub owner: Vec<usize>,
    /// Local neighbour cell of every interior face.
    pub neighbour: Vec<usize>,
    /// Boundary patches, in the order of the file's physical groups (less the periodic
    /// ones).
    pub patches: Vec<Patch>,
    /// The periodic pairs joined, with their translations (empty for [`Mesh::read`]).
    pub periodic_pairs: Vec<PeriodicTranslation>,
    /// The local periodic faces (interior faces), with their translations and the
    /// neighbour-side vertex lists.
    pub periodic: PeriodicFaces,
    /// Area vector of each face, out of the owner [m²].
    pub face_area: Vec<Vec3>,
    /// Face centroids [m].
    pub face_centre: Vec<Vec3>,
    /// Owner-to-neighbour vector $\mathbf d$ of every face: $\mathbf C_N - \mathbf C_P$ on
    /// interior faces (with the periodic translation where the pair is periodic),
    /// $\mathbf c_f - \mathbf C_P$ on boundary faces [m]. Operators use it, never the
    /// difference of cell centres, so periodic faces need no special case.
    pub delta: Vec<Vec3>,
    /// Linear interpolation weight of the owner on each interior face:
    /// $w = \mathbf S\cdot(\mathbf C_N - \mathbf c_f) / \mathbf S\cdot(\mathbf C_N - \mathbf C_P)$.
    pub weight: Vec<f64>,
    /// Cell volumes, owned then ghost [m³].
    pub cell_volume: Vec<f64>,
    /// Cell centroids, owned then ghost [m].
    pub cell_centre: Vec<Vec3>,
    /// CSR offsets into `cell_faces` (owned cells only).
    pub cell_offsets: Vec<usize>,
    /// Faces of each owned cell.
    pub cell_faces: Vec<usize>,
    /// gmsh element tag of each owned cell (error messages name cells by it).
    pub element_tag: Vec<usize>,
    /// Ghost exchange plan.
    pub halo: Halo,
}

impl Mesh {
    /// Reads a gmsh file and distributes it over `comm`.
    pub fn read(path: &Path, comm: &SimpleCommunicator) -> Result<Mesh, MeshError> {
        Mesh::read_periodic(path, comm, &[])
    }

    /// Reads a gmsh file, joins the periodic patch `pairs` and distributes it over `comm`.
    pub fn read_periodic(
        path: &Path,
        comm: &SimpleCommunicator,
        pairs: &[PeriodicPair],
    ) -> Result<Mesh, MeshError> {
        let raw = gmsh::read_gmsh(path)?;
        Mesh::distribute_periodic(&raw, comm, pairs)
    }

    /// Builds the topology, partitions it over `comm` and extracts this rank's part.
    pub fn distribute(raw: &RawMesh, comm: &SimpleCommunicator) -> Result<Mesh, MeshError> {
        Mesh::distribute_periodic(raw, comm, &[])
    }

    /// [`distribute`](Self::distribute) with the periodic patch `pairs` joined.
    pub fn distribute_periodic(
        raw: &RawMesh,
        comm: &SimpleCommunicator,
        pairs: &[PeriodicPair],
    ) -> Result<Mesh, MeshError> {
        let topo = GlobalTopology::build_periodic(raw, pairs)?;
        let parts = partition(raw, &topo, comm)?;
        Ok(Mesh::extract(raw, &topo, &parts, comm))
    }

    /// This rank.
    pub fn rank(&self) -> usize {
        self.comm.rank() as usize
    }

    /// Number of ranks.
    pub fn size(&self) -> usize {
        self.comm.size() as usize
    }

    /// Owned plus ghost cells.
    pub fn n_local(&self) -> usize {
        self.n_owned + self.n_ghost
    }

    /// Number of local faces.
    pub fn n_faces(&self) -> usize {
        self.owner.len()
    }

    /// Vertices (local point ids) of face `f`.
    pub fn face(&self, f: usize) -> &[usize] {
        &self.face_nodes[self.face_offsets[f]..self.face_offsets[f + 1]]
    }

    /// Vertices of face `f` as seen from its neighbour cell, ordered like [`face`](Self::face)
    /// (right-hand normal out of the owner): the same list except on a periodic face,
    /// where it is the neighbour-side face.
    pub fn neighbour_face(&self, f: usize) -> &[usize] {
        match self.periodic.index(f) {
            Some(k) => self.periodic.neighbour_nodes(k),
            None => self.face(f),
        }
    }

    /// Centre of the neighbour of interior face `f` as seen from the owner across the face,
    /// $\mathbf C_P + \mathbf d$ (the cell centre translated on a periodic face) [m].
    pub fn neighbour_centre(&self, f: usize) -> Vec3 {
        debug_assert!(f < self.n_internal);
        self.cell_centre[self.owner[f]] + self.delta[f]
    }

    /// Faces of owned cell `c`.
    pub fn faces_of(&self, c: usize) -> &[usize] {
        &self.cell_faces[self.cell_offsets[c]..self.cell_offsets[c + 1]]
    }

    /// Global id of local cell `c` (owned or ghost).
    pub fn global_id(&self, c: usize) -> usize {
        if c < self.n_owned {
            self.global_start + c
        } else {
            self.ghost_global[c - self.n_owned]
        }
    }

    /// The patch a boundary face lies on.
    pub fn patch_of(&self, f: usize) -> usize {
        debug_assert!(f >= self.n_internal);
        self.patches
            .iter()
            .position(|p| f < p.start + p.len)
            .unwrap_or(self.patches.len() - 1)
    }

    /// Index of the patch named `name`.
    pub fn patch_index(&self, name: &str) -> Option<usize> {
        self.patches.iter().position(|p| p.name == name)
    }

    /// Exchanges ghost values of a field with `ncomp` components per cell.
    pub fn exchange(&self, data: &mut [f64], ncomp: usize) {
        self.halo.exchange(&self.comm, data, ncomp);
    }

    /// Sum over all ranks.
    pub fn sum(&self, x: f64) -> f64 {
        let mut out = 0.0;
        self.comm
            .all_reduce_into(&x, &mut out, mpi::collective::SystemOperation::sum());
        out
    }

    /// Maximum over all ranks.
    pub fn max(&self, x: f64) -> f64 {
        let mut out = 0.0;
        self.comm
            .all_reduce_into(&x, &mut out, mpi::collective::SystemOperation::max());
        out
    }

    /// The owned cells of every rank and the bounding box of their centres (collective).
    pub fn partition(&self) -> Vec<RankPart> {
        let mut mine = [
            self.n_owned as f64,
            f64::MAX,
            f64::MAX,
            f64::MAX,
            f64::MIN,
            f64::MIN,
            f64::MIN,
        ];
        for c in &self.cell_centre[..self.n_owned] {
            for a in 0..3 {
                mine[1 + a] = mine[1 + a].min(c[a]);
                mine[4 + a] = mine[4 + a].max(c[a]);
            }
        }
        let mut all = vec![0.0f64; 7 * self.size()];
        self.comm.all_gather_into(&mine[..], &mut all[..]);
        all.chunks(7)
            .map(|r| RankPart {
                cells: r[0] as usize,
                min: [r[1], r[2], r[3]],
                max: [r[4], r[5], r[6]],
            })
            .collect()
    }

    /// Sum of an integer over all ranks.
    pub fn sum_usize(&self, x: usize) -> usize {
        let x = x as u64;
        let mut out = 0u64;
        self.comm
            .all_reduce_into(&x, &mut out, mpi::collective::SystemOperation::sum());
        out as usize
    }

    fn extract(
        raw: &RawMesh,
        topo: &GlobalTopology,
        parts: &[usize],
        comm: &SimpleCommunicator,
    ) -> Mesh {
        let rank = comm.rank() as usize;
        let size = comm.size() as usize;
        let n_cells = topo.n_cells();

        // Contiguous renumbering: by part, then by file order within a part.
        let mut counts = vec![0usize; size];
        for &p in parts {
            counts[p] += 1;
        }
        let mut rank_starts = vec![0usize; size + 1];
        for r in 0..size {
            rank_starts[r + 1] = rank_starts[r] + counts[r];
        }
        let mut next = rank_starts.clone();
        let mut new_id = vec![0usize; n_cells];
        for c in 0..n_cells {
            new_id[c] = next[parts[c]];
            next[parts[c]] += 1;
        }
        let (start, end) = (rank_starts[rank], rank_starts[rank + 1]);
        let n_owned = end - start;
        let owned = |g: usize| g >= start && g < end;

        // Local faces: every face with an owned cell on either side.
        let mut ghost_global: Vec<usize> = Vec::new();
        let mut interior: Vec<(usize, usize, usize)> = Vec::new(); // (global owner, global neighbour, file face)
        let mut boundary: Vec<(usize, usize, usize)> = Vec::new(); // (patch, global owner, file face)
        for f in 0..topo.n_faces() {
            let a = new_id[topo.owner[f]];
            if topo.neighbour[f] == NONE {
                if owned(a) {
                    boundary.push((topo.patch[f], a, f));
                }
                continue;
            }
            let b = new_id[topo.neighbour[f]];
            if owned(a) || owned(b) {
                if !owned(a) {
                    ghost_global.push(a);
                }
                if !owned(b) {
                    ghost_global.push(b);
                }
                interior.push((a.min(b), a.max(b), f));
            }
        }
        ghost_global.sort_unstable();
        ghost_global.dedup();
        let n_ghost = ghost_global.len();
        let local_of = |g: usize| -> usize {
            if owned(g) {
                g - start
            } else {
                // ghost_global is sorted: binary search is exact.
                n_owned + ghost_global.binary_search(&g).unwrap_or(0)
            }
        };
        interior.sort_unstable_by_key(|&(a, b, _)| (local_of(a), local_of(b)));
        boundary.sort_unstable_by_key(|&(p, a, _)| (p, a));

        let mut point_local = vec![NONE; raw.nodes.len()];
        let mut points = Vec::new();
        let mut face_offsets = vec![0];
        let mut face_nodes = Vec::new();
        let mut owner = Vec::with_capacity(interior.len() + boundary.len());
        let mut neighbour = Vec::with_capacity(interior.len());
        let mut face_area = Vec::with_capacity(interior.len() + boundary.len());
        let mut face_centre = Vec::with_capacity(interior.len() + boundary.len());
        // Appends the local point ids of `nodes` to `out`, reversed (keeping the first
        // vertex) if `flip`.
        let mut push_nodes = |nodes: &[usize], flip: bool, out: &mut Vec<usize>| {
            let mut add = |n: usize| {
                if point_local[n] == NONE {
                    point_local[n] = points.len();
                    points.push(raw.nodes[n]);
                }
                out.push(point_local[n]);
            };
            if flip {
                add(nodes[0]);
                for &n in nodes[1..].iter().rev() {
                    add(n);
                }
            } else {
                for &n in nodes {
                    add(n);
                }
            }
        };
        let mut periodic = PeriodicFaces::new();
        for (k, &(a, b, f)) in interior.iter().enumerate() {
            let flip = new_id[topo.owner[f]] != a;
            owner.push(local_of(a));
            neighbour.push(local_of(b));
            match topo.periodic_link(f) {
                None => {
                    push_nodes(topo.face(f), flip, &mut face_nodes);
                    let s = topo.face_area[f];
                    face_area.push(if flip { -s } else { s });
                    face_centre.push(topo.face_centre[f]);
                }
                // Owner on the `a` side: the topology face as it is; the neighbour (on
                // `b`) is seen translated by t.
                Some(link) if !flip => {
                    push_nodes(topo.face(f), false, &mut face_nodes);
                    face_area.push(topo.face_area[f]);
                    face_centre.push(topo.face_centre[f]);
                    push_nodes(&link.partner_nodes, true, &mut periodic.nodes);
                    periodic.shift.push(link.translation);
                }
                // Owner on the `b` side: the `b` face, out of its own cell; the neighbour
                // (on `a`) is seen translated by -t.
                Some(link) => {
                    push_nodes(&link.partner_nodes, false, &mut face_nodes);
                    face_area.push(link.partner_area);
                    face_centre.push(link.partner_centre);
                    push_nodes(topo.face(f), true, &mut periodic.nodes);
                    periodic.shift.push(-link.translation);
                }
            }
            face_offsets.push(face_nodes.len());
            if topo.periodic_link(f).is_some() {
                periodic.faces.push(k);
                periodic.offsets.push(periodic.nodes.len());
            }
        }
        let n_internal = interior.len();
        let mut patches: Vec<Patch> = topo
            .patches
            .iter()
            .map(|name| Patch {
                name: name.clone(),
                start: 0,
                len: 0,
            })
            .collect();
        for (k, &(p, a, f)) in boundary.iter().enumerate() {
            push_nodes(topo.face(f), false, &mut face_nodes);
            face_offsets.push(face_nodes.len());
            owner.push(local_of(a));
            face_area.push(topo.face_area[f]);
            face_centre.push(topo.face_centre[f]);
            if patches[p].len == 0 {
                patches[p].start = n_internal + k;
            }
            patches[p].len += 1;
        }
        // Empty patches sit where they would start, so ranges stay ordered.
        let mut cursor = n_internal;
        for p in &mut patches {
            if p.len == 0 {
                p.start = cursor;
            }
            cursor = p.start + p.len;
        }

        let mut old_of_new = vec![0usize; n_cells];
        for c in 0..n_cells {
            old_of_new[new_id[c]] = c;
        }
        let mut cell_volume = Vec::with_capacity(n_owned + n_ghost);
        let mut cell_centre = Vec::with_capacity(n_owned + n_ghost);
        let mut element_tag = Vec::with_capacity(n_owned);
        for g in (start..end).chain(ghost_global.iter().copied()) {
            let old = old_of_new[g];
            cell_volume.push(topo.cell_volume[old]);
            cell_centre.push(topo.cell_centre[old]);
            if owned(g) {
                element_tag.push(raw.cells[old].element_tag);
            }
        }

        let mut cell_count = vec![0usize; n_owned + 1];
        for f in 0..owner.len() {
            if owner[f] < n_owned {
                cell_count[owner[f] + 1] += 1;
            }
            if f < n_internal && neighbour[f] < n_owned {
                cell_count[neighbour[f] + 1] += 1;
            }
        }
        for c in 0..n_owned {
            cell_count[c + 1] += cell_count[c];
        }
        let cell_offsets = cell_count.clone();
        let mut fill = cell_count;
        let mut cell_faces = vec![0usize; cell_offsets[n_owned]];
        for f in 0..owner.len() {
            if owner[f] < n_owned {
                cell_faces[fill[owner[f]]] = f;
                fill[owner[f]] += 1;
            }
            if f < n_internal && neighbour[f] < n_owned {
                cell_faces[fill[neighbour[f]]] = f;
                fill[neighbour[f]] += 1;
            }
        }

        let mut delta: Vec<Vec3> = (0..owner.len())
            .map(|f| {
                if f < n_internal {
                    cell_centre[neighbour[f]] - cell_centre[owner[f]]
                } else {
                    face_centre[f] - cell_centre[owner[f]]
                }
            })
            .collect();
        for (&f, shift) in periodic.faces.iter().zip(&periodic.shift) {
            delta[f] = (cell_centre[neighbour[f]] + shift) - cell_centre[owner[f]];
        }
        let weight = (0..n_internal)
            .map(|f| {
                let s = face_area[f];
                let p = cell_centre[owner[f]];
                let n = p + delta[f];
                let dn = s.dot(&(n - face_centre[f])).abs();
                let dp = s.dot(&(face_centre[f] - p)).abs();
                if dn + dp > 0.0 {
                    dn / (dn + dp)
                } else {
                    0.5
                }
            })
            .collect();

        let halo = Halo::build(
            rank,
            &rank_starts,
            &ghost_global,
            n_owned,
            &owner[..n_internal],
            &neighbour,
            |c| {
                if c < n_owned {
                    start + c
                } else {
                    ghost_global[c - n_owned]
                }
            },
        );

        Mesh {
            comm: comm.duplicate(),
            source: raw.source.clone(),
            n_owned,
            n_ghost,
            global_start: start,
            n_global: n_cells,
            rank_starts,
            ghost_global,
            points,
            face_offsets,
            face_nodes,
            n_internal,
            owner,
            neighbour,
            patches,
            periodic_pairs: topo.translations.clone(),
            periodic,
            face_area,
            face_centre,
            delta,
            weight,
            cell_volume,
            cell_centre,
            cell_offsets,
            cell_faces,
            element_tag,
            halo,
        }
    }
}

/// Partitions the cell graph over the ranks of `comm`; returns the part of every cell.
fn partition(
    raw: &RawMesh,
    topo: &GlobalTopology,
    comm: &SimpleCommunicator,
) -> Result<Vec<usize>, MeshError> {
    let size = comm.size() as usize;
    let n = topo.n_cells();
    if size == 1 {
        return Ok(vec![0; n]);
    }
    let rank = comm.rank() as usize;
    let block = |r: usize| r * n / size;
    let (lo, hi) = (block(rank), block(rank + 1));
    let mut xadj = Vec::with_capacity(hi - lo + 1);
    let mut adjncy = Vec::new();
    xadj.push(0i32);
    for c in lo..hi {
        for &f in &topo.cell_faces[topo.cell_offsets[c]..topo.cell_offsets[c + 1]] {
            let other = if topo.owner[f] == c {
                topo.neighbour[f]
            } else {
                topo.owner[f]
            };
            if other != NONE {
                adjncy.push(other as i32);
            }
        }
        xadj.push(adjncy.len() as i32);
    }
    let local = crate::linalg::partition_graph(comm, &xadj, &adjncy, n, size).map_err(|e| {
        MeshError::Partition {
            file: raw.source.display().to_string(),
            source: e,
        }
    })?;
    let counts: Vec<i32> = (0..size)
        .map(|r| (block(r + 1) - block(r)) as i32)
        .collect();
    let displs: Vec<i32> = (0..size).map(|r| block(r) as i32).collect();
    let mut all = vec![0i32; n];
    {
        let mut partition = mpi::datatype::PartitionMut::new(&mut all[..], counts, displs);
        comm.all_gather_varcount_into(&local[..], &mut partition);
    }
    Ok(all.into_iter().map(|p| p as usize).collect())
}
