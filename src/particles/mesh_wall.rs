//! Walls made of the boundary patches (gmsh 2D physical groups) of the case's mesh.
//!
//! A [`MeshWall`] takes the surface elements of one or more patches of a [`RawMesh`],
//! splits each quadrilateral into two triangles (along its shorter diagonal) and holds the
//! triangles in a parry [`TriMesh`], whose bounding-volume hierarchy (BVH) answers the one
//! query the DEM needs: [`MeshWall::touching`], every point of the surface that a sphere
//! of radius `reach` around a particle centre touches. The element orientation of the file
//! is irrelevant: distances are unsigned, so a wall has no inside and no outside.
//!
//! # What counts as one touching point
//!
//! A touching point is a *local minimum* of the distance from the centre $\mathbf c$ to
//! the surface, at distance at most `reach`. Each candidate triangle (one whose bounding
//! box meets the sphere) gives its own closest point $\mathbf p$ (parry's triangle
//! projection, which also tells whether $\mathbf p$ is inside the face, on an edge or on a
//! vertex). The distance is convex on a triangle, so its minimiser there is unique, and
//! $\mathbf p$ is a local minimum on the whole surface unless a triangle that also
//! contains $\mathbf p$ has a distinct, hence closer, closest point. Hence:
//!
//! - a closest point inside a triangle's face is always kept;
//! - a closest point on an edge is dropped when, on another triangle sharing that edge,
//!   $(\mathbf c - \mathbf p)\cdot\mathbf m > \varepsilon$, $\mathbf m$ the unit normal of
//!   the edge in that triangle's plane pointing into it (the centre projects into that
//!   triangle, past the edge);
//! - a closest point on a vertex $\mathbf v$ is dropped when
//!   $(\mathbf c - \mathbf v)\cdot\mathbf e > \varepsilon$ for one of the unit edge
//!   directions $\mathbf e$ leaving $\mathbf v$ (the distance decreases along that edge);
//! - closest points that coincide (within $\varepsilon$) are one point.
//!
//! So a sphere resting on a finely triangulated flat floor touches it once, not once per
//! nearby triangle; over the shared edge or vertex of several coplanar triangles, or
//! outside a **convex** edge or corner of the surface, it touches once, with the normal
//! from that edge or vertex point to the centre (along the bisector when the centre is on
//! it); in a **concave** corner (a floor meeting a side wall, in one patch or two) it
//! touches once per face, each with that face's normal (the edge point between them is not
//! a minimum and is dropped).
//!
//! The edge and vertex tests use the connectivity of the triangles, built once: vertices
//! are the mesh nodes, merged when two nodes have bitwise equal coordinates. Where that
//! connectivity ends (an edge of a single triangle, on the rim of the wall or on a seam
//! between patches meshed without shared nodes), an edge or vertex point that survives is
//! also tested geometrically against every other candidate (dropped when a candidate
//! triangle contains it and has a distinct closest point), so non-conforming seams give no
//! extra points either; that fallback costs O(candidates) and only runs on the rim.
//!
//! The coincidence tolerance is
//! $\varepsilon = \max(10^{-9}\,\mathrm{reach},\ 10^{3}\,\epsilon_{\mathrm{mach}}\,L)$,
//! $L$ the largest absolute coordinate of the wall (the second term keeps the tests above
//! round-off when a small sphere sits far from the origin). Of coincident points, one
//! inside a triangle's face is reported in preference to one on an edge, and that to one
//! on a vertex (so a centre whose foot lies within the tolerance of an edge gets the exact
//! foot, not the edge point next to it, whose distance ties with it to second order), then
//! the nearest, then the smallest gmsh element tag: the result does not depend on the
//! BVH's traversal order. It does not depend on how the patches are triangulated, on quads
//! versus triangles or on the element orientation either, up to that tolerance.
//!
//! # Limits
//!
//! - Walls are static: the triangles are fixed at construction (no moving or deforming
//!   meshes; the BVH is never refitted).
//! - The surface is the faceted one: a curved wall is its facets, and inside a concave
//!   curved wall a sphere may touch two adjacent facets (two points) where the smooth
//!   surface would give one.
//! - Every local minimum within `reach` is reported, including on the far side of a body
//!   thinner than `reach` (the distance is unsigned and walls are two-sided surfaces).
//! - [`MeshWall::touching`] requires the centre off the surface: a point at distance zero
//!   has no normal (the side cannot be told), so closest points at a distance below
//!   $\max(10^{-14}\,\mathrm{reach},\ 16\,\epsilon_{\mathrm{mach}}\,L)$ are skipped. The DEM
//!   never puts a particle centre on a wall.
//!
//! # Cost
//!
//! One query costs the BVH descent, $O(\log T)$ for $T$ triangles, one triangle projection
//! per candidate and a few dot products per edge or vertex candidate (more only on the
//! rim, see above). The candidate list lives in a thread-local scratch buffer that keeps
//! its capacity, so `touching` takes `&self`, allocates nothing in the steady state besides
//! the growth of the caller's `out`, and a wall can be shared between threads
//! ([`MeshWall`] is `Send + Sync`).

use std::cell::RefCell;
use std::collections::HashMap;

use parry3d_f64::math::Vector as PVec;
use parry3d_f64::query::{PointQuery, PointQueryWithLocation};
use parry3d_f64::shape::{TriMesh, TriMeshBuilderError, TrianglePointLocation};

use super::Vec3;
use crate::mesh::RawMesh;

/// Relative coincidence tolerance of two touching points, times `reach`.
const COINCIDE_REL: f64 = 1e-9;
/// Coincidence tolerance floor, times machine epsilon times the largest coordinate.
const COINCIDE_ROUNDOFF: f64 = 1e3;
/// A closest point nearer than this times `reach` is "on the surface" and skipped.
const ON_SURFACE_REL: f64 = 1e-14;
/// On-surface floor, times machine epsilon times the largest coordinate.
const ON_SURFACE_ROUNDOFF: f64 = 16.0;
/// A triangle is degenerate when twice its area is below this times its longest edge squared.
const DEGENERATE_REL: f64 = 1e-12;
/// Vertex pairs of the edges of a triangle, in parry's edge numbering
/// ([`TrianglePointLocation::OnEdge`]: 0 is AB, 1 is BC, 2 is AC).
const EDGES: [[usize; 2]; 3] = [[0, 1], [1, 2], [0, 2]];

/// A wall made of the triangulated faces of one or more mesh patches (quads split into two
/// triangles), held in a parry [`TriMesh`] (its BVH does the queries).
pub struct MeshWall {
    /// Name of the wall (for messages).
    name: String,
    /// The patches it was built from, as given (duplicates removed).
    patches: Vec<String>,
    /// The triangles.
    mesh: TriMesh,
    /// gmsh element tag of the surface element each triangle comes from.
    element_tags: Vec<usize>,
    /// Connectivity for the local-minimum tests.
    topology: Topology,
    /// Largest absolute vertex coordinate \[m\], scale of the round-off floors.
    scale: f64,
}

/// What the edge and vertex tests of [`MeshWall::touching`] need, precomputed (the wall
/// is static).
struct Topology {
    /// CSR offsets into `edge_normals` over the edge slots `3 * triangle + edge` (parry's
    /// edge numbering).
    edge_offsets: Vec<usize>,
    /// For each edge slot, the unit normals of the edge in the planes of the *other*
    /// triangles sharing it, pointing into them.
    edge_normals: Vec<PVec>,
    /// CSR offsets into `vertex_dirs` over the vertices.
    vertex_offsets: Vec<usize>,
    /// Unit directions of the edges leaving each vertex.
    vertex_dirs: Vec<PVec>,
    /// Whether a vertex lies on an edge of a single triangle (where the geometric
    /// fallback runs).
    vertex_on_rim: Vec<bool>,
}

impl Topology {
    /// Builds the edge and vertex tables of the triangles `indices` over `vertices`.
    fn build(vertices: &[PVec], indices: &[[u32; 3]]) -> Topology {
        // Every triangle edge as (low vertex, high vertex, edge slot), grouped by edge.
        let mut slots: Vec<(u32, u32, usize)> = Vec::with_capacity(3 * indices.len());
        for (t, tri) in indices.iter().enumerate() {
            for (k, [i, j]) in EDGES.iter().enumerate() {
                let (a, b) = (tri[*i], tri[*j]);
                slots.push((a.min(b), a.max(b), 3 * t + k));
            }
        }
        slots.sort_unstable();
        // Inward unit normal of edge slot `s` in its own triangle's plane.
        let inward = |s: usize| -> PVec {
            let tri = indices[s / 3];
            let [i, j] = EDGES[s % 3];
            let (a, b) = (vertices[tri[i] as usize], vertices[tri[j] as usize]);
            let w = vertices[tri[3 - i - j] as usize];
            let e = (b - a).normalize_or_zero();
            let m = (w - a) - e * (w - a).dot(e);
            m.normalize_or_zero()
        };
        let mut count = vec![0usize; 3 * indices.len()];
        let mut groups: Vec<std::ops::Range<usize>> = Vec::new();
        let mut start = 0;
        while start < slots.len() {
            let key = (slots[start].0, slots[start].1);
            let mut end = start + 1;
            while end < slots.len() && (slots[end].0, slots[end].1) == key {
                end += 1;
            }
            for &(_, _, s) in &slots[start..end] {
                count[s] = end - start - 1;
            }
            groups.push(start..end);
            start = end;
        }
        let mut edge_offsets = Vec::with_capacity(count.len() + 1);
        edge_offsets.push(0);
        for n in &count {
            edge_offsets.push(edge_offsets[edge_offsets.len() - 1] + n);
        }
        let mut edge_normals = vec![PVec::ZERO; edge_offsets[count.len()]];
        let mut fill = edge_offsets.clone();
        let mut vertex_count = vec![0usize; vertices.len()];
        let mut vertex_on_rim = vec![false; vertices.len()];
        for g in &groups {
            let (lo, hi, _) = slots[g.start];
            vertex_count[lo as usize] += 1;
            vertex_count[hi as usize] += 1;
            if g.len() == 1 {
                vertex_on_rim[lo as usize] = true;
                vertex_on_rim[hi as usize] = true;
            }
            for &(_, _, s) in &slots[g.clone()] {
                for &(_, _, other) in &slots[g.clone()] {
                    if other != s {
                        edge_normals[fill[s]] = inward(other);
                        fill[s] += 1;
                    }
                }
            }
        }
        let mut vertex_offsets = Vec::with_capacity(vertices.len() + 1);
        vertex_offsets.push(0);
        for n in &vertex_count {
            vertex_offsets.push(vertex_offsets[vertex_offsets.len() - 1] + n);
        }
        let mut vertex_dirs = vec![PVec::ZERO; vertex_offsets[vertices.len()]];
        let mut fill = vertex_offsets.clone();
        for g in &groups {
            let (lo, hi, _) = slots[g.start];
            let e = (vertices[hi as usize] - vertices[lo as usize]).normalize_or_zero();
            vertex_dirs[fill[lo as usize]] = e;
            fill[lo as usize] += 1;
            vertex_dirs[fill[hi as usize]] = -e;
            fill[hi as usize] += 1;
        }
        Topology {
            edge_offsets,
            edge_normals,
            vertex_offsets,
            vertex_dirs,
            vertex_on_rim,
        }
    }
}

/// One touching point: `point` on the surface, `normal` unit from the surface point to the
/// sphere centre, `distance` = |centre - point| (> 0), `element_tag` of the gmsh surface
/// element.
#[derive(Clone, Copy, Debug)]
pub struct WallPoint {
    /// The point of the wall \[m\].
    pub point: Vec3,
    /// Unit vector from `point` to the sphere centre.
    pub normal: Vec3,
    /// Distance from `point` to the centre \[m\].
    pub distance: f64,
    /// gmsh tag of the surface element the point lies on (of several elements sharing the
    /// point, see the module documentation for which one).
    pub element_tag: usize,
}

/// Errors raised while building a [`MeshWall`]; each names the wall and the mesh file.
#[derive(Debug, thiserror::Error)]
pub enum MeshWallError {
    /// No patch was given.
    #[error("wall `{wall}`: no patches given (the patches of {file} are: {})", list(.available))]
    NoPatches {
        /// Wall name.
        wall: String,
        /// Mesh file.
        file: String,
        /// The patches of the file.
        available: Vec<String>,
    },
    /// A patch name the mesh file does not have.
    #[error("wall `{wall}`: {file} has no patch `{patch}`; its patches are: {}", list(.available))]
    UnknownPatch {
        /// Wall name.
        wall: String,
        /// Mesh file.
        file: String,
        /// The name asked for.
        patch: String,
        /// The patches of the file.
        available: Vec<String>,
    },
    /// A patch without surface elements.
    #[error("wall `{wall}`: patch `{patch}` of {file} has no surface elements")]
    EmptyPatch {
        /// Wall name.
        wall: String,
        /// Mesh file.
        file: String,
        /// The empty patch.
        patch: String,
    },
    /// A surface element that is neither a triangle nor a quadrilateral, or that references
    /// a node the mesh does not have.
    #[error("wall `{wall}`: {file}: surface element {element_tag} of patch `{patch}`: {what}")]
    BadFace {
        /// Wall name.
        wall: String,
        /// Mesh file.
        file: String,
        /// Its patch.
        patch: String,
        /// gmsh element tag.
        element_tag: usize,
        /// What is wrong with it.
        what: String,
    },
    /// A triangle of zero area (or with non-finite coordinates).
    #[error(
        "wall `{wall}`: {file}: surface element {element_tag} of patch `{patch}` gives a \
         degenerate triangle (area {area:.3e}, longest edge {edge:.3e}); fix the mesh"
    )]
    Degenerate {
        /// Wall name.
        wall: String,
        /// Mesh file.
        file: String,
        /// Its patch.
        patch: String,
        /// gmsh element tag.
        element_tag: usize,
        /// Triangle area \[m²\].
        area: f64,
        /// Longest edge \[m\].
        edge: f64,
    },
    /// More vertices or triangles than parry's 32-bit indices hold.
    #[error("wall `{wall}`: {count} {what} exceed the 32-bit indices of the triangle mesh")]
    TooLarge {
        /// Wall name.
        wall: String,
        /// "vertices" or "triangles".
        what: &'static str,
        /// How many there are.
        count: usize,
    },
    /// parry refused the triangle mesh.
    #[error("wall `{wall}`: building the triangle mesh failed: {source}")]
    Parry {
        /// Wall name.
        wall: String,
        /// parry's error.
        #[source]
        source: TriMeshBuilderError,
    },
}

/// Comma-separated list for messages.
fn list(names: &[String]) -> String {
    if names.is_empty() {
        "(none)".to_string()
    } else {
        names.join(", ")
    }
}

/// Where a closest point lies on its triangle; the order is the preference among
/// coincident points.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Feature {
    /// Inside the face.
    Face,
    /// On edge `k` (parry's numbering, see [`EDGES`]).
    Edge(u8),
    /// On vertex `k` of the triangle.
    Vertex(u8),
}

/// One triangle's closest point to the query centre.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    /// Closest point of the triangle.
    point: PVec,
    /// Its distance to the centre.
    distance: f64,
    /// Triangle index in the [`TriMesh`].
    triangle: u32,
    /// Where the point is on its triangle.
    feature: Feature,
    /// Whether it is a touching point (set after the local-minimum tests).
    keep: bool,
}

thread_local! {
    /// Candidate list of [`MeshWall::touching`], reused across calls and walls.
    static SCRATCH: RefCell<Vec<Candidate>> = const { RefCell::new(Vec::new()) };
}

fn to_parry(v: &Vec3) -> PVec {
    PVec::new(v.x, v.y, v.z)
}

fn to_vec3(v: PVec) -> Vec3 {
    Vec3::new(v.x, v.y, v.z)
}

/// Squared distance from `p` to the box `[mins, maxs]` (zero inside).
fn box_distance_sq(mins: PVec, maxs: PVec, p: PVec) -> f64 {
    (mins - p).max(p - maxs).max(PVec::ZERO).length_squared()
}

/// Bit pattern of a coordinate triple, `-0.0` taken as `0.0`, for merging nodes.
fn coordinate_key(v: &Vec3) -> [u64; 3] {
    [v.x, v.y, v.z].map(|x| if x == 0.0 { 0 } else { x.to_bits() })
}

impl MeshWall {
    /// Builds the wall `name` from the surface elements of `patches` (names of
    /// [`RawMesh::patches`]; a name given twice counts once).
    ///
    /// Triangles are taken as they are; quadrilaterals are split along their shorter
    /// diagonal. Errors: no patch, an unknown or empty patch, a surface element that is not
    /// a triangle or a quadrilateral, a degenerate triangle (named by its element tag).
    pub fn from_raw(
        raw: &RawMesh,
        name: &str,
        patches: &[String],
    ) -> Result<MeshWall, MeshWallError> {
        let file = raw.source.display().to_string();
        if patches.is_empty() {
            return Err(MeshWallError::NoPatches {
                wall: name.to_string(),
                file,
                available: raw.patches.clone(),
            });
        }
        let mut ids: Vec<usize> = Vec::with_capacity(patches.len());
        let mut names: Vec<String> = Vec::with_capacity(patches.len());
        for p in patches {
            let id = raw
                .patch_index(p)
                .ok_or_else(|| MeshWallError::UnknownPatch {
                    wall: name.to_string(),
                    file: file.clone(),
                    patch: p.clone(),
                    available: raw.patches.clone(),
                })?;
            if !ids.contains(&id) {
                ids.push(id);
                names.push(p.clone());
            }
        }
        let mut selected = vec![false; raw.patches.len()];
        for &id in &ids {
            selected[id] = true;
        }
        let mut face_count = vec![0usize; raw.patches.len()];
        for f in &raw.boundary_faces {
            if let Some(n) = face_count.get_mut(f.patch) {
                *n += 1;
            }
        }
        for (&id, p) in ids.iter().zip(&names) {
            if face_count[id] == 0 {
                return Err(MeshWallError::EmptyPatch {
                    wall: name.to_string(),
                    file,
                    patch: p.clone(),
                });
            }
        }

        // Compact vertex numbering: only the nodes the patches use, nodes at bitwise
        // equal coordinates merged.
        let mut local = vec![u32::MAX; raw.nodes.len()];
        let mut by_position: HashMap<[u64; 3], u32> = HashMap::new();
        let mut vertices: Vec<PVec> = Vec::new();
        let mut indices: Vec<[u32; 3]> = Vec::new();
        let mut element_tags: Vec<usize> = Vec::new();
        for face in &raw.boundary_faces {
            if !selected.get(face.patch).copied().unwrap_or(false) {
                continue;
            }
            let bad = |what: String| MeshWallError::BadFace {
                wall: name.to_string(),
                file: file.clone(),
                patch: raw.patches[face.patch].clone(),
                element_tag: face.element_tag,
                what,
            };
            let mut corners = [0u32; 4];
            let n = face.nodes.len();
            if n != 3 && n != 4 {
                return Err(bad(format!(
                    "{n} nodes (only triangles and quadrilaterals are supported)"
                )));
            }
            for (k, &node) in face.nodes.iter().enumerate() {
                let Some(slot) = local.get_mut(node) else {
                    return Err(bad(format!(
                        "node index {node} out of range (the mesh has {} nodes)",
                        raw.nodes.len()
                    )));
                };
                if *slot == u32::MAX {
                    let next =
                        u32::try_from(vertices.len()).map_err(|_| MeshWallError::TooLarge {
                            wall: name.to_string(),
                            what: "vertices",
                            count: vertices.len() + 1,
                        })?;
                    let x = &raw.nodes[node];
                    *slot = *by_position.entry(coordinate_key(x)).or_insert_with(|| {
                        vertices.push(to_parry(x));
                        next
                    });
                }
                corners[k] = *slot;
            }
            let x = |k: usize| raw.nodes[face.nodes[k]];
            let tris: &[[usize; 3]] = if n == 3 {
                &[[0, 1, 2]]
            } else if (x(2) - x(0)).norm_squared() <= (x(3) - x(1)).norm_squared() {
                &[[0, 1, 2], [0, 2, 3]]
            } else {
                &[[0, 1, 3], [1, 2, 3]]
            };
            for t in tris {
                let (a, b, c) = (x(t[0]), x(t[1]), x(t[2]));
                let twice_area = (b - a).cross(&(c - a)).norm();
                let edge2 = (b - a)
                    .norm_squared()
                    .max((c - b).norm_squared())
                    .max((a - c).norm_squared());
                let tri = [corners[t[0]], corners[t[1]], corners[t[2]]];
                // Written so that NaN coordinates are degenerate too.
                let proper = twice_area > DEGENERATE_REL * edge2
                    && edge2.is_finite()
                    && tri[0] != tri[1]
                    && tri[1] != tri[2]
                    && tri[0] != tri[2];
                if !proper {
                    return Err(MeshWallError::Degenerate {
                        wall: name.to_string(),
                        file,
                        patch: raw.patches[face.patch].clone(),
                        element_tag: face.element_tag,
                        area: 0.5 * twice_area,
                        edge: edge2.sqrt(),
                    });
                }
                indices.push(tri);
                element_tags.push(face.element_tag);
            }
        }
        if u32::try_from(indices.len()).is_err() {
            return Err(MeshWallError::TooLarge {
                wall: name.to_string(),
                what: "triangles",
                count: indices.len(),
            });
        }
        let scale = vertices
            .iter()
            .map(|v| v.abs().max_element())
            .fold(0.0, f64::max);
        let topology = Topology::build(&vertices, &indices);
        let mesh = TriMesh::new(vertices, indices).map_err(|source| MeshWallError::Parry {
            wall: name.to_string(),
            source,
        })?;
        Ok(MeshWall {
            name: name.to_string(),
            patches: names,
            mesh,
            element_tags,
            topology,
            scale,
        })
    }

    /// Name of the wall.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The patches the wall is made of.
    pub fn patches(&self) -> &[String] {
        &self.patches
    }

    /// Number of triangles (a quadrilateral counts two).
    pub fn triangles(&self) -> usize {
        self.mesh.num_triangles()
    }

    /// Axis-aligned bounding box of the wall, `(min, max)` corners \[m\].
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let aabb = self.mesh.local_aabb();
        (to_vec3(aabb.mins), to_vec3(aabb.maxs))
    }

    /// Every distinct surface point within `reach` of `centre`, appended to `out` (not
    /// cleared).
    ///
    /// One point per geometric contact: a sphere over the shared edge or vertex of several
    /// triangles (same closest point) gives one point; a sphere in a concave corner between
    /// two faces gives two (see the module documentation for the rule). Requires the
    /// centre off the surface (distance > 0): closest points closer than the on-surface
    /// threshold of the module documentation are skipped, having no normal. A `reach`
    /// that is not positive and finite, or a non-finite centre, gives nothing.
    ///
    /// Allocation-free in the steady state apart from `out` (thread-local scratch).
    pub fn touching(&self, centre: &Vec3, reach: f64, out: &mut Vec<WallPoint>) {
        if !(reach > 0.0 && reach.is_finite() && centre.iter().all(|x| x.is_finite())) {
            return;
        }
        SCRATCH.with(|cell| match cell.try_borrow_mut() {
            Ok(mut scratch) => self.touching_with(&mut scratch, centre, reach, out),
            // Not reachable (nothing called from here re-enters), but cheap to be safe.
            Err(_) => self.touching_with(&mut Vec::new(), centre, reach, out),
        });
    }

    /// [`touching`](Self::touching) with the candidate buffer given.
    fn touching_with(
        &self,
        scratch: &mut Vec<Candidate>,
        centre: &Vec3,
        reach: f64,
        out: &mut Vec<WallPoint>,
    ) {
        let c = to_parry(centre);
        let reach2 = reach * reach;
        scratch.clear();
        let leaves = self
            .mesh
            .bvh()
            .leaves(|node| box_distance_sq(node.mins(), node.maxs(), c) <= reach2);
        for triangle in leaves {
            let (proj, location) = self
                .mesh
                .triangle(triangle)
                .project_local_point_and_get_location(c, false);
            let distance = proj.point.distance(c);
            if distance <= reach {
                // Parry's indices are 0..3; anything else is treated as a face point.
                let feature = match location {
                    TrianglePointLocation::OnEdge(k, _) if k < 3 => Feature::Edge(k as u8),
                    TrianglePointLocation::OnVertex(k) if k < 3 => Feature::Vertex(k as u8),
                    _ => Feature::Face,
                };
                scratch.push(Candidate {
                    point: proj.point,
                    distance,
                    triangle,
                    feature,
                    keep: false,
                });
            }
        }

        let roundoff = f64::EPSILON * self.scale;
        let coincide = (COINCIDE_REL * reach).max(COINCIDE_ROUNDOFF * roundoff);
        let on_surface = (ON_SURFACE_REL * reach).max(ON_SURFACE_ROUNDOFF * roundoff);
        for i in 0..scratch.len() {
            let keep =
                scratch[i].distance > on_surface && self.local_minimum(i, scratch, c, coincide);
            scratch[i].keep = keep;
        }
        // Of coincident points keep one: preferably inside a face, then on an edge (the
        // exact minimiser when the others are edge or vertex points within the tolerance of
        // a face foot, whose distances tie to second order), then the nearest, then the
        // smallest element tag and triangle index (a total order: one survivor).
        let key = |c: &Candidate| {
            (
                c.feature,
                c.distance,
                self.element_tags[c.triangle as usize],
                c.triangle,
            )
        };
        for cand in scratch.iter().filter(|c| c.keep) {
            let superseded = scratch.iter().any(|other| {
                other.keep && other.point.distance(cand.point) <= coincide && key(other) < key(cand)
            });
            if superseded {
                continue;
            }
            let point = to_vec3(cand.point);
            out.push(WallPoint {
                point,
                normal: (centre - point) / cand.distance,
                distance: cand.distance,
                element_tag: self.element_tags[cand.triangle as usize],
            });
        }
    }

    /// Whether candidate `i` is a local minimum of the distance from `c` on the surface
    /// (up to `coincide`), by the tests of the module documentation.
    fn local_minimum(&self, i: usize, scratch: &[Candidate], c: PVec, coincide: f64) -> bool {
        let cand = &scratch[i];
        let topo = &self.topology;
        let tri = self.mesh.indices()[cand.triangle as usize];
        let to_centre = c - cand.point;
        let on_rim = match cand.feature {
            Feature::Face => return true,
            Feature::Edge(k) => {
                let s = 3 * cand.triangle as usize + k as usize;
                let normals = &topo.edge_normals[topo.edge_offsets[s]..topo.edge_offsets[s + 1]];
                if normals.iter().any(|m| to_centre.dot(*m) > coincide) {
                    return false;
                }
                normals.is_empty()
            }
            Feature::Vertex(k) => {
                let v = tri[k as usize] as usize;
                let dirs = &topo.vertex_dirs[topo.vertex_offsets[v]..topo.vertex_offsets[v + 1]];
                if dirs.iter().any(|e| to_centre.dot(*e) > coincide) {
                    return false;
                }
                topo.vertex_on_rim[v]
            }
        };
        !on_rim || !self.beaten_geometrically(i, scratch, coincide)
    }

    /// Whether another candidate triangle contains the point of candidate `i` and has a
    /// distinct, hence closer, closest point (the fallback where the connectivity ends).
    /// Every triangle containing the point is at most as far as it, so it is among the
    /// candidates.
    fn beaten_geometrically(&self, i: usize, scratch: &[Candidate], coincide: f64) -> bool {
        let p = scratch[i].point;
        let d = scratch[i].distance;
        scratch.iter().enumerate().any(|(j, other)| {
            j != i
                && other.distance <= d + coincide
                && other.point.distance(p) > coincide
                && self
                    .mesh
                    .triangle(other.triangle)
                    .project_local_point(p, false)
                    .point
                    .distance(p)
                    <= coincide
        })
    }
}

impl std::fmt::Debug for MeshWall {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MeshWall")
            .field("name", &self.name())
            .field("patches", &self.patches())
            .field("triangles", &self.triangles())
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::raw::RawBoundaryFace;
    use std::collections::HashMap;
    use std::path::{Path, PathBuf};

    const PATCHES: [&str; 6] = ["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"];

    fn names(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| s.to_string()).collect()
    }

    /// Surface of the unit cube, each face an `n` x `n` grid whose cells are, by turns, one
    /// quadrilateral or two triangles (split along either diagonal), with the node order
    /// reversed on about half of them. Patches as in `meshes/hex_box.geo`.
    fn cube(n: usize) -> RawMesh {
        cube_with(n, true)
    }

    /// [`cube`], the patches sharing their nodes or each with its own copies (at the same
    /// coordinates).
    fn cube_with(n: usize, shared: bool) -> RawMesh {
        let mut index: HashMap<([usize; 3], usize), usize> = HashMap::new();
        let mut nodes: Vec<Vec3> = Vec::new();
        let mut node = |g: [usize; 3], patch: usize| -> usize {
            let owner = if shared { 0 } else { patch };
            *index.entry((g, owner)).or_insert_with(|| {
                nodes.push(Vec3::new(
                    g[0] as f64 / n as f64,
                    g[1] as f64 / n as f64,
                    g[2] as f64 / n as f64,
                ));
                nodes.len() - 1
            })
        };
        let mut faces = Vec::new();
        let mut tag = 100;
        for (patch, (axis, side)) in [(0, 0), (0, n), (1, 0), (1, n), (2, 0), (2, n)]
            .into_iter()
            .enumerate()
        {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            for a in 0..n {
                for b in 0..n {
                    let mut corner = |da: usize, db: usize| {
                        let mut g = [0; 3];
                        g[axis] = side;
                        g[u] = a + da;
                        g[v] = b + db;
                        node(g, patch)
                    };
                    let mut q = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)];
                    if (7 * a + 3 * b + patch) % 2 == 1 {
                        q.reverse();
                    }
                    let elements = match (a + 2 * b + patch) % 3 {
                        0 => vec![q.to_vec()],
                        1 => vec![vec![q[0], q[1], q[2]], vec![q[2], q[3], q[0]]],
                        _ => vec![vec![q[1], q[0], q[3]], vec![q[1], q[2], q[3]]],
                    };
                    for nodes in elements {
                        tag += 1;
                        faces.push(RawBoundaryFace {
                            nodes,
                            patch,
                            element_tag: tag,
                        });
                    }
                }
            }
        }
        RawMesh {
            source: PathBuf::from("cube-by-hand.msh"),
            nodes,
            cells: Vec::new(),
            boundary_faces: faces,
            patches: names(&PATCHES),
            split_faces: Default::default(),
        }
    }

    fn wall(raw: &RawMesh, patches: &[&str]) -> MeshWall {
        MeshWall::from_raw(raw, "test", &names(patches)).expect("wall")
    }

    fn touch(w: &MeshWall, c: Vec3, reach: f64) -> Vec<WallPoint> {
        let mut out = Vec::new();
        w.touching(&c, reach, &mut out);
        out
    }

    fn assert_close(a: Vec3, b: Vec3, tol: f64, what: &str) {
        assert!((a - b).norm() <= tol, "{what}: {a:?} != {b:?}");
    }

    /// Tags of the surface elements of patch `name`.
    fn tags_of(raw: &RawMesh, name: &str) -> Vec<usize> {
        let p = raw.patch_index(name).expect("patch");
        raw.boundary_faces
            .iter()
            .filter(|f| f.patch == p)
            .map(|f| f.element_tag)
            .collect()
    }

    /// Deterministic uniform numbers in [0, 1).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.next()
        }
    }

    #[test]
    fn wall_is_send_and_sync_and_counts_triangles() {
        fn check<T: Send + Sync>() {}
        check::<MeshWall>();
        let raw = cube(4);
        let w = wall(&raw, &["zmin"]);
        let zmin = raw.patch_index("zmin").expect("zmin");
        let expected: usize = raw
            .boundary_faces
            .iter()
            .filter(|f| f.patch == zmin)
            .map(|f| f.nodes.len() - 2)
            .sum();
        assert_eq!(w.triangles(), expected);
        assert_eq!(w.name(), "test");
        assert_eq!(w.patches(), &names(&["zmin"])[..]);
        let (lo, hi) = w.bounds();
        assert_close(lo, Vec3::zeros(), 0.0, "min");
        assert_close(hi, Vec3::new(1.0, 1.0, 0.0), 0.0, "max");
        // A patch given twice counts once.
        let w2 = wall(&raw, &["zmin", "zmin"]);
        assert_eq!(w2.triangles(), expected);
    }

    /// Case 1: Above (and below) a face interior: one point, exact distance and normal.
    #[test]
    fn face_interior_gives_one_exact_point() {
        let raw = cube(4);
        let zmin = tags_of(&raw, "zmin");
        for patches in [&["zmin"][..], &PATCHES[..]] {
            let w = wall(&raw, patches);
            for (z, nz) in [(0.2, 1.0), (-0.2, -1.0)] {
                let pts = touch(&w, Vec3::new(0.31, 0.58, z), 0.25);
                assert_eq!(pts.len(), 1, "{patches:?} z = {z}: {pts:?}");
                let p = pts[0];
                assert_close(p.point, Vec3::new(0.31, 0.58, 0.0), 1e-12, "point");
                assert_close(p.normal, Vec3::new(0.0, 0.0, nz), 1e-12, "normal");
                assert!((p.distance - 0.2).abs() <= 1e-12, "distance {}", p.distance);
                assert!(zmin.contains(&p.element_tag), "tag {}", p.element_tag);
            }
        }
    }

    /// Case 2: Over a shared vertex, a shared edge, a quad's diagonal, and nearly so: one point.
    /// The random sweep over the floor fails if edge points of neighbouring triangles are
    /// not dropped.
    #[test]
    fn shared_edges_and_vertices_give_one_point() {
        let raw = cube(4);
        let w = wall(&raw, &["zmin"]);
        let mut xy = vec![
            (0.25, 0.5), // grid vertex (up to eight triangles)
            (0.25, 0.6), // grid edge
            (0.6, 0.25), // grid edge
            (0.6, 0.6),  // on one diagonal of cell (2, 2)
            (0.6, 0.65), // on the other diagonal or near it
            (0.0, 0.0),  // corner of the patch
            (0.0, 0.37), // edge of the patch
            (1.0, 0.75), // vertex on the edge of the patch
        ];
        for e in [1e-3, 1e-6, 1e-8, 1e-10, 1e-12, 1e-14] {
            xy.push((0.25 + e, 0.5 - e));
            xy.push((0.25 - e, 0.6));
            xy.push((0.625 + e, 0.625 - e));
        }
        for &(x, y) in &xy {
            check_floor(&w, x, y, 0.1);
        }
        sweep_floor(&w, 7);
    }

    /// One point, the foot, for a centre at height `h` over the floor `z = 0` at `(x, y)`.
    fn check_floor(w: &MeshWall, x: f64, y: f64, h: f64) {
        let pts = touch(w, Vec3::new(x, y, h), 0.35);
        assert_eq!(pts.len(), 1, "({x}, {y}, {h}): {pts:?}");
        assert_close(pts[0].point, Vec3::new(x, y, 0.0), 1e-12, "point");
        assert_close(pts[0].normal, Vec3::z(), 1e-12, "normal");
        assert!((pts[0].distance - h).abs() <= 1e-12);
    }

    /// [`check_floor`] at random centres over the unit square (reach 0.35, so each sees
    /// many triangles); fails if edge points of neighbouring triangles are not dropped.
    fn sweep_floor(w: &MeshWall, seed: u64) {
        let mut rng = Lcg(seed);
        for _ in 0..3000 {
            let (x, y) = (rng.range(0.0, 1.0), rng.range(0.0, 1.0));
            check_floor(w, x, y, rng.range(0.001, 0.3));
        }
    }

    /// Random centres inside the unit cube walled on all sides: exactly the foot on each
    /// face within reach (fails if edge points survive or if a face is missed).
    fn sweep_inside(w: &MeshWall, seed: u64) {
        let mut rng = Lcg(seed);
        for _ in 0..3000 {
            let c = Vec3::new(
                rng.range(0.005, 0.995),
                rng.range(0.005, 0.995),
                rng.range(0.005, 0.995),
            );
            let reach = rng.range(0.01, 0.6);
            let pts = touch(w, c, reach);
            // Foot on each face plane, with its distance and normal.
            let mut expected = Vec::new();
            for axis in 0..3 {
                for side in [0.0, 1.0] {
                    let d = (c[axis] - side).abs();
                    if d <= reach {
                        let mut p = c;
                        p[axis] = side;
                        expected.push(p);
                    }
                }
            }
            assert_eq!(pts.len(), expected.len(), "{c:?} reach {reach}: {pts:?}");
            for p in &expected {
                let hit = pts
                    .iter()
                    .find(|w| (w.point - p).norm() <= 1e-12)
                    .unwrap_or_else(|| panic!("{c:?}: no point at {p:?}: {pts:?}"));
                assert_close(hit.normal, (c - p).normalize(), 1e-12, "normal");
            }
        }
    }

    /// Random centres outside the unit cube walled on all sides: one point, the nearest
    /// point of the cube.
    fn sweep_outside(w: &MeshWall, seed: u64) {
        let mut rng = Lcg(seed);
        let mut tested = 0;
        while tested < 3000 {
            let c = Vec3::new(
                rng.range(-0.4, 1.4),
                rng.range(-0.4, 1.4),
                rng.range(-0.4, 1.4),
            );
            let p = c.map(|x| x.clamp(0.0, 1.0));
            let d = (c - p).norm();
            if d < 1e-3 {
                continue;
            }
            tested += 1;
            // Any other local minimum is on a face across the cube, at least 1 away.
            let pts = touch(w, c, d + 0.3);
            assert_eq!(pts.len(), 1, "{c:?}: {pts:?}");
            assert_close(pts[0].point, p, 1e-12, "point");
            assert!((pts[0].distance - d).abs() <= 1e-12);
        }
    }

    /// Patches with their own copies of the shared nodes (merged by position) behave as
    /// shared ones; a floor of two patches whose meshes do not match along their seam
    /// (T-junctions, where the connectivity ends) still gives one point everywhere.
    #[test]
    fn duplicated_nodes_and_nonconforming_seams() {
        let shared = cube(4);
        let copies = cube_with(4, false);
        assert!(copies.nodes.len() > shared.nodes.len());
        let w = wall(&copies, &PATCHES);
        assert_eq!(w.triangles(), wall(&shared, &PATCHES).triangles());
        sweep_inside(&w, 21);
        sweep_outside(&w, 22);
        let pts = touch(&w, Vec3::new(1.1, 0.5, 1.1), 0.2);
        assert_eq!(pts.len(), 1, "convex edge: {pts:?}");

        // Floor [0, 1]^2: quads of 1/4 on x < 1/2, triangles on a 1/6 x 1/3 grid on
        // x > 1/2, each half with its own nodes.
        let mut nodes = Vec::new();
        let mut faces = Vec::new();
        let mut grid = |nx: usize, ny: usize, x0: f64, dx: f64, dy: f64| -> Vec<usize> {
            let first = nodes.len();
            for j in 0..=ny {
                for i in 0..=nx {
                    nodes.push(Vec3::new(x0 + i as f64 * dx, j as f64 * dy, 0.0));
                }
            }
            (0..(nx + 1) * (ny + 1)).map(|k| first + k).collect()
        };
        let left = grid(2, 4, 0.0, 0.25, 0.25);
        let right = grid(3, 3, 0.5, 1.0 / 6.0, 1.0 / 3.0);
        let mut tag = 0;
        for b in 0..4 {
            for a in 0..2 {
                let id = |i: usize, j: usize| left[j * 3 + i];
                tag += 1;
                faces.push(RawBoundaryFace {
                    nodes: vec![id(a, b), id(a + 1, b), id(a + 1, b + 1), id(a, b + 1)],
                    patch: 0,
                    element_tag: tag,
                });
            }
        }
        for b in 0..3 {
            for a in 0..3 {
                let id = |i: usize, j: usize| right[j * 4 + i];
                for nodes in [
                    vec![id(a, b), id(a + 1, b), id(a + 1, b + 1)],
                    vec![id(a, b + 1), id(a + 1, b + 1), id(a, b)],
                ] {
                    tag += 1;
                    faces.push(RawBoundaryFace {
                        nodes,
                        patch: 1,
                        element_tag: tag,
                    });
                }
            }
        }
        let floor = RawMesh {
            source: PathBuf::from("seam-by-hand.msh"),
            nodes,
            cells: Vec::new(),
            boundary_faces: faces,
            patches: names(&["left", "right"]),
            split_faces: Default::default(),
        };
        let w = wall(&floor, &["left", "right"]);
        assert_eq!(w.triangles(), 8 * 2 + 9 * 2);
        sweep_floor(&w, 23);
        let mut rng = Lcg(24);
        for _ in 0..3000 {
            let x = 0.5 + rng.range(-0.05, 0.05);
            check_floor(&w, x, rng.range(0.0, 1.0), rng.range(0.001, 0.3));
        }
        for y in [0.25, 1.0 / 3.0, 0.5, 2.0 / 3.0, 0.75] {
            check_floor(&w, 0.5, y, 0.1);
        }
    }

    /// Beyond the edge of a lone patch: one point on its boundary edge, normal from it.
    #[test]
    fn beyond_the_edge_of_a_patch() {
        let raw = cube(4);
        let w = wall(&raw, &["zmin"]);
        let pts = touch(&w, Vec3::new(-0.1, 0.37, 0.1), 0.2);
        assert_eq!(pts.len(), 1, "{pts:?}");
        assert_close(pts[0].point, Vec3::new(0.0, 0.37, 0.0), 1e-12, "point");
        let n = Vec3::new(-1.0, 0.0, 1.0).normalize();
        assert_close(pts[0].normal, n, 1e-12, "normal");
    }

    /// Case 3: Concave corner, in two patches or one: two points with the two face normals; and
    /// from anywhere inside the cube, one point per face within reach (fails if edge
    /// points survive or if a face is missed).
    #[test]
    fn concave_corner_gives_one_point_per_face() {
        let raw = cube(4);
        let c = Vec3::new(0.1, 0.5, 0.15);
        for patches in [&["zmin", "xmin"][..], &PATCHES[..]] {
            let w = wall(&raw, patches);
            let mut pts = touch(&w, c, 0.2);
            assert_eq!(pts.len(), 2, "{patches:?}: {pts:?}");
            pts.sort_by(|a, b| a.distance.total_cmp(&b.distance));
            assert_close(pts[0].point, Vec3::new(0.0, 0.5, 0.15), 1e-12, "xmin point");
            assert_close(pts[0].normal, Vec3::x(), 1e-12, "xmin normal");
            assert!((pts[0].distance - 0.1).abs() <= 1e-12);
            assert_close(pts[1].point, Vec3::new(0.1, 0.5, 0.0), 1e-12, "zmin point");
            assert_close(pts[1].normal, Vec3::z(), 1e-12, "zmin normal");
            assert!((pts[1].distance - 0.15).abs() <= 1e-12);
            assert!(tags_of(&raw, "xmin").contains(&pts[0].element_tag));
            assert!(tags_of(&raw, "zmin").contains(&pts[1].element_tag));
        }
        // Equidistant from both faces (on the bisector of the corner): still two.
        let w = wall(&raw, &["zmin", "xmin"]);
        assert_eq!(touch(&w, Vec3::new(0.1, 0.5, 0.1), 0.2).len(), 2);

        sweep_inside(&wall(&raw, &PATCHES), 11);
    }

    /// Case 4: Convex edge and corner from outside: one point on the edge (vertex), normal from
    /// it to the centre (the bisector when the centre is on it); from anywhere outside, one
    /// point, the nearest point of the cube.
    #[test]
    fn convex_edge_and_corner_give_one_point() {
        let raw = cube(4);
        for patches in [&["xmax", "zmax"][..], &PATCHES[..]] {
            let w = wall(&raw, patches);
            let pts = touch(&w, Vec3::new(1.1, 0.5, 1.1), 0.2);
            assert_eq!(pts.len(), 1, "{patches:?}: {pts:?}");
            assert_close(pts[0].point, Vec3::new(1.0, 0.5, 1.0), 1e-12, "point");
            let bisector = Vec3::new(1.0, 0.0, 1.0).normalize();
            assert_close(pts[0].normal, bisector, 1e-12, "normal");
            assert!((pts[0].distance - 0.1 * 2f64.sqrt()).abs() <= 1e-12);

            let c = Vec3::new(1.1, 0.37, 1.2);
            let pts = touch(&w, c, 0.3);
            assert_eq!(pts.len(), 1, "{patches:?}: {pts:?}");
            let p = Vec3::new(1.0, 0.37, 1.0);
            assert_close(pts[0].point, p, 1e-12, "point");
            assert_close(pts[0].normal, (c - p).normalize(), 1e-12, "normal");
        }
        let w = wall(&raw, &PATCHES);
        let c = Vec3::new(1.1, 1.2, 1.3);
        let pts = touch(&w, c, 0.5);
        assert_eq!(pts.len(), 1, "{pts:?}");
        assert_close(pts[0].point, Vec3::new(1.0, 1.0, 1.0), 1e-12, "corner");
        assert_close(
            pts[0].normal,
            Vec3::new(0.1, 0.2, 0.3).normalize(),
            1e-12,
            "n",
        );

        sweep_outside(&w, 5);
    }

    /// Case 5: Reach short of the distance: nothing; reach equal to it: the point; `out` is
    /// appended to, not cleared; a centre on the surface or a bad reach: nothing.
    #[test]
    fn reach_limits_and_appending() {
        let raw = cube(4);
        let w = wall(&raw, &PATCHES);
        let c = Vec3::new(0.31, 0.58, 0.25);
        let marker = WallPoint {
            point: Vec3::zeros(),
            normal: Vec3::x(),
            distance: 1.0,
            element_tag: 0,
        };
        let mut out = vec![marker];
        w.touching(&c, 0.2499, &mut out);
        assert_eq!(out.len(), 1);
        w.touching(&c, 0.25, &mut out);
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].element_tag, 0);
        w.touching(&c, 0.25, &mut out);
        assert_eq!(out.len(), 3, "a second query appends again");
        assert!((out[2].distance - 0.25).abs() <= 1e-15);
        // Centre on the floor: the floor point is skipped, nothing else within reach.
        assert!(touch(&w, Vec3::new(0.31, 0.58, 0.0), 0.2).is_empty());
        for reach in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(touch(&w, c, reach).is_empty(), "reach {reach}");
        }
        assert!(touch(&w, Vec3::new(f64::NAN, 0.5, 0.5), 0.3).is_empty());
    }

    /// Case 6: Unknown patch names it and lists the file's; empty, bad and degenerate faces.
    #[test]
    fn construction_errors() {
        let mut raw = cube(2);
        let err =
            MeshWall::from_raw(&raw, "box", &names(&["zmin", "lid"])).expect_err("unknown patch");
        assert!(matches!(err, MeshWallError::UnknownPatch { .. }), "{err:?}");
        let msg = err.to_string();
        assert!(msg.contains("`lid`"), "{msg}");
        assert!(msg.contains("xmin, xmax, ymin, ymax, zmin, zmax"), "{msg}");
        assert!(
            msg.contains("cube-by-hand.msh") && msg.contains("`box`"),
            "{msg}"
        );

        let err = MeshWall::from_raw(&raw, "box", &[]).expect_err("no patch");
        assert!(matches!(err, MeshWallError::NoPatches { .. }), "{err:?}");

        raw.patches.push("unused".to_string());
        let err =
            MeshWall::from_raw(&raw, "box", &names(&["zmin", "unused"])).expect_err("empty patch");
        assert!(matches!(err, MeshWallError::EmptyPatch { .. }), "{err:?}");
        assert!(err.to_string().contains("`unused`"));

        let mut bad = raw.clone();
        bad.boundary_faces.push(RawBoundaryFace {
            nodes: vec![0, 1, 2, 3, 4],
            patch: 0,
            element_tag: 777,
        });
        let err = MeshWall::from_raw(&bad, "box", &names(&["xmin"])).expect_err("pentagon");
        assert!(matches!(err, MeshWallError::BadFace { .. }), "{err:?}");
        assert!(err.to_string().contains("777"), "{err}");

        // Collinear nodes: a straight line through three nodes of one cube edge.
        let on_edge: Vec<usize> = (0..raw.nodes.len())
            .filter(|&i| raw.nodes[i].y == 0.0 && raw.nodes[i].z == 0.0)
            .collect();
        assert_eq!(on_edge.len(), 3);
        let mut degenerate = raw.clone();
        degenerate.boundary_faces.push(RawBoundaryFace {
            nodes: on_edge,
            patch: 4,
            element_tag: 4242,
        });
        let err =
            MeshWall::from_raw(&degenerate, "box", &names(&["zmin"])).expect_err("degenerate");
        assert!(matches!(err, MeshWallError::Degenerate { .. }), "{err:?}");
        let msg = err.to_string();
        assert!(msg.contains("4242") && msg.contains("`zmin`"), "{msg}");
        // The other patches do not see it.
        assert!(MeshWall::from_raw(&degenerate, "box", &names(&["zmax"])).is_ok());
    }

    fn mesh_path(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("meshes")
            .join(name)
    }

    /// Case 7: A gmsh mesh of the unit cube (hexahedra: quad faces; tetrahedra: triangles), all
    /// patches: a sphere inside near a corner touches the three faces.
    #[test]
    fn gmsh_cube_corner_touches_three_faces() {
        if std::process::Command::new("gmsh")
            .arg("--version")
            .output()
            .is_err()
        {
            println!("skipped: gmsh is not on PATH");
            return;
        }
        let dir = std::env::temp_dir().join(format!("meniscus-mesh-wall-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        for geo in ["hex_box.geo", "tet_box.geo"] {
            let msh = dir.join(geo.replace(".geo", ".msh"));
            let run = std::process::Command::new("gmsh")
                .arg("-3")
                .arg(mesh_path(geo))
                .args(["-setnumber", "N", "4", "-format", "msh41", "-o"])
                .arg(&msh)
                .output()
                .expect("gmsh runs");
            assert!(
                run.status.success(),
                "gmsh failed on {geo}: {}",
                String::from_utf8_lossy(&run.stderr)
            );
            let raw = crate::mesh::gmsh::read_gmsh(&msh).expect("read");
            let w = MeshWall::from_raw(&raw, "box", &raw.patches).expect("wall");
            let faces: usize = raw.boundary_faces.iter().map(|f| f.nodes.len() - 2).sum();
            assert_eq!(w.triangles(), faces, "{geo}");
            if geo == "hex_box.geo" {
                assert_eq!(w.triangles(), 6 * 16 * 2);
            }
            let (lo, hi) = w.bounds();
            assert_close(lo, Vec3::zeros(), 1e-12, "min");
            assert_close(hi, Vec3::repeat(1.0), 1e-12, "max");

            let c = Vec3::new(0.1, 0.15, 0.2);
            let mut pts = touch(&w, c, 0.3);
            assert_eq!(pts.len(), 3, "{geo}: {pts:?}");
            pts.sort_by(|a, b| a.distance.total_cmp(&b.distance));
            for (axis, (p, patch)) in pts.iter().zip(["xmin", "ymin", "zmin"]).enumerate() {
                let mut foot = c;
                foot[axis] = 0.0;
                assert_close(p.point, foot, 1e-12, geo);
                let mut n = Vec3::zeros();
                n[axis] = 1.0;
                assert_close(p.normal, n, 1e-12, geo);
                assert!((p.distance - c[axis]).abs() <= 1e-12);
                assert!(
                    tags_of(&raw, patch).contains(&p.element_tag),
                    "{geo} {patch}"
                );
            }
            // Outside, off the same corner: one point, the corner.
            let pts = touch(&w, Vec3::new(-0.1, -0.1, -0.1), 0.3);
            assert_eq!(pts.len(), 1, "{geo}: {pts:?}");
            assert_close(pts[0].point, Vec3::zeros(), 1e-12, geo);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
