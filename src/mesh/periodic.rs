//! Periodic patch pairs (OpenFOAM's `cyclic`), joined at the level of the global
//! topology so that the operators see ordinary interior faces.
//!
//! A pair $(a, b)$ names two patches that are translates of each other:
//! $b = a + \mathbf o$ (translations only: no rotational cyclics). The offset is found from the patches themselves, as the difference
//! of their area-weighted centroids,
//! $\mathbf o = \bar{\mathbf c}_b - \bar{\mathbf c}_a$ with
//! $\bar{\mathbf c}_p = \sum_{f\in p}|\mathbf S_f|\mathbf c_f / \sum_{f\in p}|\mathbf S_f|$,
//! after checking that both patches have the same number of faces and the same total
//! area. Each face of $a$ is then matched with the face of $b$ whose centroid lies within
//! $\epsilon\,h_f$ of $\mathbf c_f + \mathbf o$ and whose area vector is $-\mathbf S_f$
//! (to $10^{-3}|\mathbf S_f|$), with $h_f$ the face's shortest edge and $\epsilon =
//! 10^{-4}$ (the default of OpenFOAM's `matchTolerance`); candidates come from a hash grid of the
//! centroids of $b$, so matching is $O(n)$. The translation that brings the $b$ side onto
//! the $a$ side is $\mathbf t = -\mathbf o$.
//!
//! The two faces become one interior face with owner $P$ (the cell on $a$), neighbour
//! $N$ (the cell on $b$), the geometry of the $a$-side face ($\mathbf S_f$ out of $P$,
//! $\mathbf c_f$) and owner-to-neighbour vector
//! $\mathbf d = \mathbf C_N + \mathbf t - \mathbf C_P$: the neighbour's centre as seen
//! across the face. Both patches leave the patch list. When the renumbering of the
//! partitioner makes $N$ the owner (owner = lower global id), the face is stored from the
//! $b$ side instead: $b$-side vertices, area vector and centroid, and
//! $\mathbf d = \mathbf C_P - \mathbf t - \mathbf C_N$. Either way the local mesh keeps,
//! for each periodic face, the translation that maps the neighbour's side onto the face
//! ([`PeriodicFaces::shift`], so $\mathbf d = \mathbf C_N + \text{shift} - \mathbf C_P$)
//! and the neighbour-side vertex list, which the XDMF writer uses for the neighbour cell.
//!
//! A periodic face must join two cells that share no other face (at least three cells
//! across a periodic direction): the operators and the matrix assembly keep one
//! coefficient per cell pair and face, so a doubled pair would be overwritten.

use std::collections::HashMap;

use super::raw::{RawMesh, Vec3};
use super::topology::{GlobalTopology, NONE};
use super::MeshError;

/// Relative tolerance of the face match, in units of the face's shortest edge.
const MATCH_TOLERANCE: f64 = 1e-4;
/// Relative tolerance of the total-area check of a pair.
const AREA_TOLERANCE: f64 = 1e-6;
/// Relative tolerance of $|\mathbf S_a + \mathbf S_b|$ for matched faces.
const NORMAL_TOLERANCE: f64 = 1e-3;

/// Why a periodic pair cannot be joined (in [`MeshError::Periodic`]). Each names the
/// file and the pair's patches.
#[derive(Debug, thiserror::Error)]
pub enum PeriodicError {
    /// A periodic pair names a patch the file does not have.
    #[error(
        "{file}: periodic pair {a}/{b}: no patch named `{name}` (the file's patches: {known})"
    )]
    UnknownPatch {
        /// Mesh file.
        file: String,
        /// First patch of the pair.
        a: String,
        /// Second patch of the pair.
        b: String,
        /// The unknown name.
        name: String,
        /// The patches the file has, comma-separated.
        known: String,
    },
    /// A patch given in two periodic pairs (or paired with itself).
    #[error("{file}: patch `{name}` is in two periodic pairs ({first} and {second}); a patch can be periodic with one other patch only")]
    PatchReused {
        /// Mesh file.
        file: String,
        /// The patch.
        name: String,
        /// The first pair naming it, `a/b`.
        first: String,
        /// The second pair naming it, `a/b`.
        second: String,
    },
    /// The two patches of a pair cannot be translates of each other (face counts or
    /// total areas differ, or a patch is empty).
    #[error("{file}: periodic pair {a}/{b}: {reason}")]
    Mismatch {
        /// Mesh file.
        file: String,
        /// First patch of the pair.
        a: String,
        /// Second patch of the pair.
        b: String,
        /// What differs.
        reason: String,
    },
    /// A face of the first patch of a pair with no partner on the second.
    #[error("{file}: periodic pair {a}/{b}: face at {} of patch {a} (gmsh element {element_tag}) has no partner on {b}: no face of {b} within {tolerance:.1e} m of {} (the face moved by the pair's offset {}) with the opposite area vector", point(.centre), point(.target), point(.offset))]
    Unmatched {
        /// Mesh file.
        file: String,
        /// First patch of the pair.
        a: String,
        /// Second patch of the pair.
        b: String,
        /// Centroid of the face [m].
        centre: Vec3,
        /// gmsh tag of the element the face belongs to.
        element_tag: usize,
        /// Where its partner was looked for [m].
        target: Vec3,
        /// Offset from patch `a` to patch `b` (difference of area-weighted centroids) [m].
        offset: Vec3,
        /// Distance allowed [m].
        tolerance: f64,
    },
    /// A periodic face joining a cell to itself or to a cell it already shares a face with.
    #[error("{file}: periodic pair {a}/{b}: the face at {} of patch {a} joins gmsh elements {} and {}, which are the same cell or already share a face; a periodic direction needs at least 3 cells across", point(.centre), .element_tags[0], .element_tags[1])]
    TooThin {
        /// Mesh file.
        file: String,
        /// First patch of the pair.
        a: String,
        /// Second patch of the pair.
        b: String,
        /// Centroid of the face (on patch `a`) [m].
        centre: Vec3,
        /// gmsh tags of the two elements.
        element_tags: [usize; 2],
    },
}

/// Two patches (gmsh 2D physical groups) to be joined periodically: patch `b` is patch
/// `a` translated by a constant vector, found from the mesh.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PeriodicPair {
    /// Name of the first patch (its faces give the joined faces' geometry wherever its
    /// cell has the lower global id).
    pub a: String,
    /// Name of the partner patch.
    pub b: String,
}

impl PeriodicPair {
    /// The pair `a`/`b`.
    pub fn new(a: &str, b: &str) -> PeriodicPair {
        PeriodicPair {
            a: a.to_string(),
            b: b.to_string(),
        }
    }
}

impl std::fmt::Display for PeriodicPair {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.a, self.b)
    }
}

/// A matched pair and its translation.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicTranslation {
    /// The pair.
    pub pair: PeriodicPair,
    /// $\mathbf t$, which brings patch `b` onto patch `a`: $\mathbf x_a = \mathbf x_b +
    /// \mathbf t$ [m] (for `xmin`/`xmax` of the unit box, $(-1, 0, 0)$).
    pub translation: Vec3,
    /// Number of faces joined.
    pub faces: usize,
}

/// A joined face of the global topology, seen from its `b` side.
#[derive(Debug, Clone)]
pub struct PeriodicLink {
    /// The topology face (geometry and vertices of the `a` side, owner on `a`).
    pub face: usize,
    /// Index of its pair (in the pairs given, and in `GlobalTopology::translations`).
    pub pair: usize,
    /// $\mathbf t$ of its pair: $\mathbf x_a = \mathbf x_b + \mathbf t$ [m].
    pub translation: Vec3,
    /// Vertices of the `b`-side face, right-hand normal out of the `b`-side cell.
    pub partner_nodes: Vec<usize>,
    /// Area vector of the `b`-side face, out of the `b`-side cell [m²].
    pub partner_area: Vec3,
    /// Centroid of the `b`-side face [m].
    pub partner_centre: Vec3,
}

/// The periodic faces among a rank's local interior faces.
#[derive(Debug, Clone, Default)]
pub struct PeriodicFaces {
    /// Local face ids, increasing.
    pub faces: Vec<usize>,
    /// For each face, the translation that maps the neighbour's side onto the face:
    /// $\mathbf C_N + \text{shift}$ is the neighbour's centre seen from the owner, so
    /// $\mathbf d = \mathbf C_N + \text{shift} - \mathbf C_P$ [m].
    pub shift: Vec<Vec3>,
    /// CSR offsets into `nodes`, length `faces.len() + 1`.
    pub offsets: Vec<usize>,
    /// Neighbour-side vertex lists (local point ids, in [`Mesh::points`](super::Mesh)),
    /// ordered like the face's own list: right-hand normal out of the owner.
    pub nodes: Vec<usize>,
}

impl PeriodicFaces {
    /// No periodic faces.
    pub fn new() -> PeriodicFaces {
        PeriodicFaces {
            offsets: vec![0],
            ..Default::default()
        }
    }

    /// Number of periodic faces.
    pub fn len(&self) -> usize {
        self.faces.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.faces.is_empty()
    }

    /// Position of local face `f` in the lists, if it is periodic.
    pub fn index(&self, f: usize) -> Option<usize> {
        self.faces.binary_search(&f).ok()
    }

    /// Neighbour-side vertices of the `k`-th periodic face.
    pub fn neighbour_nodes(&self, k: usize) -> &[usize] {
        &self.nodes[self.offsets[k]..self.offsets[k + 1]]
    }
}

/// `(x, y, z)` for messages.
pub(crate) fn point(x: &Vec3) -> String {
    format!("({:.6}, {:.6}, {:.6})", x.x, x.y, x.z)
}

/// Joins the faces of each pair in `topo` (see the module documentation); the paired
/// patches leave `topo.patches`.
pub(crate) fn connect(
    raw: &RawMesh,
    topo: &mut GlobalTopology,
    pairs: &[PeriodicPair],
) -> Result<(), MeshError> {
    if pairs.is_empty() {
        return Ok(());
    }
    let file = raw.source.display().to_string();
    let patch_ids = check_names(&file, &topo.patches, pairs)?;

    let n_faces = topo.n_faces();
    let mut by_patch: Vec<Vec<usize>> = vec![Vec::new(); topo.patches.len()];
    for f in 0..n_faces {
        if topo.patch[f] != NONE {
            by_patch[topo.patch[f]].push(f);
        }
    }

    // (a face, b face, pair) of every joined face.
    let mut matches: Vec<(usize, usize, usize)> = Vec::new();
    let mut translations = Vec::with_capacity(pairs.len());
    for (k, (pair, &(pa, pb))) in pairs.iter().zip(&patch_ids).enumerate() {
        let mismatch = |reason: String| PeriodicError::Mismatch {
            file: file.clone(),
            a: pair.a.clone(),
            b: pair.b.clone(),
            reason,
        };
        let (fa, fb) = (&by_patch[pa], &by_patch[pb]);
        if fa.is_empty() || fb.is_empty() {
            let empty = if fa.is_empty() { &pair.a } else { &pair.b };
            return Err(mismatch(format!("patch {empty} has no faces")).into());
        }
        if fa.len() != fb.len() {
            return Err(mismatch(format!(
                "patch {} has {} faces and patch {} has {}",
                pair.a,
                fa.len(),
                pair.b,
                fb.len()
            ))
            .into());
        }
        let centroid = |faces: &[usize]| {
            let mut area = 0.0;
            let mut moment = Vec3::zeros();
            for &f in faces {
                let s = topo.face_area[f].norm();
                area += s;
                moment += s * topo.face_centre[f];
            }
            (area, moment / area)
        };
        let (area_a, centre_a) = centroid(fa);
        let (area_b, centre_b) = centroid(fb);
        if (area_a - area_b).abs() > AREA_TOLERANCE * area_a.max(area_b) {
            return Err(mismatch(format!(
                "total areas differ: {area_a:.9e} m² on {} and {area_b:.9e} m² on {}",
                pair.a, pair.b
            ))
            .into());
        }
        let offset = centre_b - centre_a;
        let translation = -offset;
        let found = match_faces(raw, topo, fa, fb, offset).map_err(|f| -> MeshError {
            let centre = topo.face_centre[f];
            PeriodicError::Unmatched {
                file: file.clone(),
                a: pair.a.clone(),
                b: pair.b.clone(),
                centre,
                element_tag: raw.cells[topo.owner[f]].element_tag,
                target: centre + offset,
                offset,
                tolerance: MATCH_TOLERANCE * shortest_edge(raw, topo.face(f)),
            }
            .into()
        })?;
        matches.extend(found.into_iter().map(|(a, b)| (a, b, k)));
        translations.push(PeriodicTranslation {
            pair: pair.clone(),
            translation,
            faces: fa.len(),
        });
    }

    merge(topo, &matches, &translations);
    topo.translations = translations;

    // Remaining patches, renumbered in file order.
    let paired: Vec<bool> = (0..topo.patches.len())
        .map(|p| patch_ids.iter().any(|&(a, b)| a == p || b == p))
        .collect();
    let mut new_patch = vec![NONE; topo.patches.len()];
    let mut names = Vec::new();
    for (p, name) in topo.patches.iter().enumerate() {
        if !paired[p] {
            new_patch[p] = names.len();
            names.push(name.clone());
        }
    }
    for p in topo.patch.iter_mut() {
        if *p != NONE {
            debug_assert!(new_patch[*p] != NONE, "a paired patch face was not joined");
            *p = new_patch[*p];
        }
    }
    topo.patches = names;

    check_joined(raw, topo, pairs, &file)
}

/// Patch indices `(a, b)` of every pair, after checking the names.
fn check_names(
    file: &str,
    patches: &[String],
    pairs: &[PeriodicPair],
) -> Result<Vec<(usize, usize)>, MeshError> {
    let mut owner_pair: Vec<Option<usize>> = vec![None; patches.len()];
    let mut ids = Vec::with_capacity(pairs.len());
    for (k, pair) in pairs.iter().enumerate() {
        let mut both = [0usize; 2];
        for (slot, name) in both.iter_mut().zip([&pair.a, &pair.b]) {
            let Some(p) = patches.iter().position(|q| q == name) else {
                return Err(PeriodicError::UnknownPatch {
                    file: file.to_string(),
                    a: pair.a.clone(),
                    b: pair.b.clone(),
                    name: name.clone(),
                    known: patches.join(", "),
                }
                .into());
            };
            if let Some(first) = owner_pair[p] {
                return Err(PeriodicError::PatchReused {
                    file: file.to_string(),
                    name: name.clone(),
                    first: pairs[first].to_string(),
                    second: pair.to_string(),
                }
                .into());
            }
            owner_pair[p] = Some(k);
            *slot = p;
        }
        ids.push((both[0], both[1]));
    }
    Ok(ids)
}

/// Shortest edge of a face [m].
fn shortest_edge(raw: &RawMesh, nodes: &[usize]) -> f64 {
    let n = nodes.len();
    (0..n)
        .map(|k| (raw.nodes[nodes[(k + 1) % n]] - raw.nodes[nodes[k]]).norm())
        .fold(f64::INFINITY, f64::min)
}

/// Pairs every face of `fa` with the face of `fb` at its centroid plus `offset`; on
/// failure, the face of `fa` without a partner.
fn match_faces(
    raw: &RawMesh,
    topo: &GlobalTopology,
    fa: &[usize],
    fb: &[usize],
    offset: Vec3,
) -> Result<Vec<(usize, usize)>, usize> {
    let tol: Vec<f64> = fa
        .iter()
        .map(|&f| MATCH_TOLERANCE * shortest_edge(raw, topo.face(f)))
        .collect();
    // Grid spacing at least every tolerance: the 27 cells about a point hold every
    // centroid within its tolerance.
    let h = tol
        .iter()
        .copied()
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let key = |x: &Vec3| -> [i64; 3] {
        [
            (x.x / h).floor() as i64,
            (x.y / h).floor() as i64,
            (x.z / h).floor() as i64,
        ]
    };
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::with_capacity(fb.len());
    for (k, &f) in fb.iter().enumerate() {
        grid.entry(key(&topo.face_centre[f])).or_default().push(k);
    }
    let mut taken = vec![false; fb.len()];
    let mut out = Vec::with_capacity(fa.len());
    for (&f, &tol) in fa.iter().zip(&tol) {
        let target = topo.face_centre[f] + offset;
        let s = topo.face_area[f];
        let [i, j, k] = key(&target);
        let mut best: Option<(f64, usize)> = None;
        for di in -1..=1 {
            for dj in -1..=1 {
                for dk in -1..=1 {
                    let Some(list) = grid.get(&[i + di, j + dj, k + dk]) else {
                        continue;
                    };
                    for &m in list {
                        let g = fb[m];
                        let dist = (topo.face_centre[g] - target).norm();
                        let opposite =
                            (topo.face_area[g] + s).norm() <= NORMAL_TOLERANCE * s.norm();
                        if !taken[m] && dist <= tol && opposite && best.is_none_or(|b| dist < b.0) {
                            best = Some((dist, m));
                        }
                    }
                }
            }
        }
        let (_, m) = best.ok_or(f)?;
        taken[m] = true;
        out.push((f, fb[m]));
    }
    Ok(out)
}

/// Makes each `(a, b, pair)` of `matches` one face: face `a` gains the cell of `b` as its
/// neighbour, face `b` is removed and the faces are renumbered.
fn merge(
    topo: &mut GlobalTopology,
    matches: &[(usize, usize, usize)],
    translations: &[PeriodicTranslation],
) {
    let n = topo.n_faces();
    let mut into = vec![NONE; n];
    for &(a, b, _) in matches {
        into[b] = a;
    }
    let mut new_id = vec![NONE; n];
    let mut k = 0;
    for f in 0..n {
        if into[f] == NONE {
            new_id[f] = k;
            k += 1;
        }
    }

    let mut links: Vec<PeriodicLink> = matches
        .iter()
        .map(|&(a, b, pair)| PeriodicLink {
            face: new_id[a],
            pair,
            translation: translations[pair].translation,
            partner_nodes: topo.face(b).to_vec(),
            partner_area: topo.face_area[b],
            partner_centre: topo.face_centre[b],
        })
        .collect();
    links.sort_unstable_by_key(|l| l.face);

    let mut neighbour_of = vec![NONE; n];
    for &(a, b, _) in matches {
        neighbour_of[a] = topo.owner[b];
    }
    let mut face_offsets = Vec::with_capacity(k + 1);
    face_offsets.push(0);
    let mut face_nodes = Vec::with_capacity(topo.face_nodes.len());
    let mut owner = Vec::with_capacity(k);
    let mut neighbour = Vec::with_capacity(k);
    let mut patch = Vec::with_capacity(k);
    let mut face_area = Vec::with_capacity(k);
    let mut face_centre = Vec::with_capacity(k);
    for f in 0..n {
        if into[f] != NONE {
            continue;
        }
        face_nodes.extend_from_slice(topo.face(f));
        face_offsets.push(face_nodes.len());
        owner.push(topo.owner[f]);
        if neighbour_of[f] == NONE {
            neighbour.push(topo.neighbour[f]);
            patch.push(topo.patch[f]);
        } else {
            neighbour.push(neighbour_of[f]);
            patch.push(NONE);
        }
        face_area.push(topo.face_area[f]);
        face_centre.push(topo.face_centre[f]);
    }
    for f in topo.cell_faces.iter_mut() {
        *f = if into[*f] == NONE {
            new_id[*f]
        } else {
            new_id[into[*f]]
        };
    }
    topo.face_offsets = face_offsets;
    topo.face_nodes = face_nodes;
    topo.owner = owner;
    topo.neighbour = neighbour;
    topo.patch = patch;
    topo.face_area = face_area;
    topo.face_centre = face_centre;
    topo.periodic = links;
}

/// Checks every joined face: the translated neighbour lies across it, and the two cells
/// share no other face.
fn check_joined(
    raw: &RawMesh,
    topo: &GlobalTopology,
    pairs: &[PeriodicPair],
    file: &str,
) -> Result<(), MeshError> {
    for link in &topo.periodic {
        let f = link.face;
        let (p, n) = (topo.owner[f], topo.neighbour[f]);
        let tags = [raw.cells[p].element_tag, raw.cells[n].element_tag];
        let d = topo.cell_centre[n] + link.translation - topo.cell_centre[p];
        if d.dot(&topo.face_area[f]) <= 0.0 {
            return Err(MeshError::Tangled {
                file: file.to_string(),
                element_tags: tags,
                centre: topo.face_centre[f],
            });
        }
        let shared = topo.cell_faces[topo.cell_offsets[p]..topo.cell_offsets[p + 1]]
            .iter()
            .any(|&g| {
                g != f
                    && ((topo.owner[g] == p && topo.neighbour[g] == n)
                        || (topo.owner[g] == n && topo.neighbour[g] == p))
            });
        if p == n || shared {
            let pair = &pairs[link.pair];
            return Err(PeriodicError::TooThin {
                file: file.to_string(),
                a: pair.a.clone(),
                b: pair.b.clone(),
                centre: topo.face_centre[f],
                element_tags: tags,
            }
            .into());
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    //! Periodic boxes (hexahedra and tetrahedra), the orientation rule under renumbering,
    //! the least-squares gradient across periodic faces, and the error messages. Every
    //! test runs on any number of ranks (`mpirun -n 2 <test binary> periodic
    //! --test-threads=1`).
    use super::*;
    use crate::discretisation::fvc::LeastSquares;
    use crate::fields::{BoundaryCondition, ScalarField};
    use crate::linalg::test_session;
    use crate::mesh::geometry::face_area_centroid;
    use crate::mesh::{gmsh, Mesh};
    use mpi::traits::*;
    use std::f64::consts::PI;
    use std::path::{Path, PathBuf};

    fn path(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("meshes")
            .join(name)
    }

    fn pairs(list: &[(&str, &str)]) -> Vec<PeriodicPair> {
        list.iter().map(|&(a, b)| PeriodicPair::new(a, b)).collect()
    }

    const XYZ: [(&str, &str); 3] = [("xmin", "xmax"), ("ymin", "ymax"), ("zmin", "zmax")];

    /// `periodic_box.geo` at resolution `n`, meshed by gmsh into the temporary directory
    /// (one file per rank and process, so concurrent runs do not share it).
    fn periodic_box(n: usize, rank: i32) -> PathBuf {
        let out = std::env::temp_dir().join(format!(
            "meniscus-periodic-box-{n}-{}-{rank}.msh",
            std::process::id()
        ));
        let status = std::process::Command::new("gmsh")
            .arg("-3")
            .arg(path("periodic_box.geo"))
            .args(["-setnumber", "N", &n.to_string(), "-format", "msh41", "-o"])
            .arg(&out)
            .output()
            .expect("gmsh must be installed (ci/setup.sh)");
        assert!(status.status.success(), "gmsh failed");
        out
    }

    /// Checks that hold on every periodic mesh: geometry of both vertex lists, orientation,
    /// closure, and the ghost exchange.
    fn check_invariants(m: &Mesh, what: &str) {
        for f in 0..m.n_faces() {
            let (s, c) = face_area_centroid(&m.points, m.face(f));
            assert!((s - m.face_area[f]).norm() < 1e-12, "{what}: face {f} area");
            assert!(
                (c - m.face_centre[f]).norm() < 1e-12,
                "{what}: face {f} centre"
            );
            assert!(
                m.delta[f].dot(&m.face_area[f]) > 0.0,
                "{what}: face {f}: d.S <= 0"
            );
        }
        for (k, &f) in m.periodic.faces.iter().enumerate() {
            assert!(f < m.n_internal);
            let shift = m.periodic.shift[k];
            assert_eq!(m.periodic.index(f), Some(k));
            // The neighbour-side face is the owner-side face moved back by the shift, to
            // the error of gmsh's node coordinates on periodic surfaces (about 1e-12;
            // relative area differences up to 5e-11).
            let (s, c) = face_area_centroid(&m.points, m.neighbour_face(f));
            let a = m.face_area[f].norm();
            assert!((s - m.face_area[f]).norm() < 1e-9 * a, "{what}: face {f}");
            assert!(
                (c + shift - m.face_centre[f]).norm() < 1e-9 * a.sqrt(),
                "{what}: face {f}"
            );
            assert_eq!(m.neighbour_face(f).len(), m.face(f).len());
            let n = m.neighbour[f];
            let expected = m.cell_centre[n] + shift - m.cell_centre[m.owner[f]];
            assert_eq!(m.delta[f], expected);
            assert!((m.neighbour_centre(f) - (m.cell_centre[n] + shift)).norm() < 1e-14);
            // The face lies between the owner and the translated neighbour.
            let w = m.weight[f];
            assert!(w > 0.0 && w < 1.0, "{what}: weight {w}");
        }
        for f in 0..m.n_internal {
            if m.periodic.index(f).is_none() {
                assert_eq!(m.neighbour_face(f), m.face(f));
                let d = m.cell_centre[m.neighbour[f]] - m.cell_centre[m.owner[f]];
                assert_eq!(m.delta[f], d);
            }
        }
        for c in 0..m.n_owned {
            let mut closed = Vec3::zeros();
            let mut total = 0.0;
            for &f in m.faces_of(c) {
                closed += if m.owner[f] == c {
                    m.face_area[f]
                } else {
                    -m.face_area[f]
                };
                total += m.face_area[f].norm();
            }
            // A cell on the b side of a periodic face closes with the a-side area vector,
            // which differs from its own face as above.
            assert!(
                closed.norm() < 1e-9 * total,
                "{what}: cell {c}: sum S = {closed}"
            );
        }
        // Ghosts (also across periodic faces) receive their owners' values.
        let mut ids: Vec<f64> = (0..m.n_local()).map(|c| m.global_id(c) as f64).collect();
        for v in &mut ids[m.n_owned..] {
            *v = -1.0;
        }
        m.exchange(&mut ids, 1);
        for c in 0..m.n_local() {
            assert_eq!(ids[c], m.global_id(c) as f64, "{what}: ghost {c}");
        }
        let volume = m.sum(m.cell_volume[..m.n_owned].iter().sum());
        assert!((volume - 1.0).abs() < 1e-12, "{what}: volume {volume}");
    }

    #[test]
    fn periodic_box_is_closed_in_all_directions() {
        let s = test_session();
        let m = Mesh::read_periodic(&path("periodic_box_4.msh"), s.world(), &pairs(&XYZ)).unwrap();
        assert!(m.patches.is_empty());
        assert_eq!(m.n_faces(), m.n_internal, "boundary faces left");
        assert_eq!(m.n_global, 64);
        for c in 0..m.n_owned {
            assert_eq!(m.faces_of(c).len(), 6);
            assert!(m.faces_of(c).iter().all(|&f| f < m.n_internal));
        }
        let t: Vec<Vec3> = m.periodic_pairs.iter().map(|p| p.translation).collect();
        for (k, e) in [Vec3::x(), Vec3::y(), Vec3::z()].iter().enumerate() {
            assert!((t[k] + e).norm() < 1e-12, "translation {}", t[k]);
            assert_eq!(m.periodic_pairs[k].faces, 16);
            assert_eq!(
                m.periodic_pairs[k].pair,
                PeriodicPair::new(XYZ[k].0, XYZ[k].1)
            );
        }
        // 3 x 16 periodic faces, counted once (on the owner's rank).
        let owned = |f: usize| m.owner[f] < m.n_owned;
        let n_periodic = m.periodic.faces.iter().filter(|&&f| owned(f)).count();
        assert_eq!(m.sum_usize(n_periodic), 48);
        assert_eq!(
            m.sum_usize((0..m.n_internal).filter(|&f| owned(f)).count()),
            3 * 64,
            "every cell has 6 interior faces, each shared by 2 cells"
        );
        // Across a periodic face the neighbour sits one spacing away along the normal.
        for (k, &f) in m.periodic.faces.iter().enumerate() {
            let d = m.delta[f];
            let n = m.face_area[f].normalize();
            assert!((d - 0.25 * n).norm() < 1e-12, "delta {d} on face {f}");
            assert!((m.weight[f] - 0.5).abs() < 1e-12);
            assert!((m.periodic.shift[k].norm() - 1.0).abs() < 1e-12);
        }
        check_invariants(&m, "periodic_box_4");

        // The same file without pairs is the plain box.
        let plain = Mesh::read(&path("periodic_box_4.msh"), s.world()).unwrap();
        assert_eq!(plain.patches.len(), 6);
        assert!(plain.periodic.is_empty() && plain.periodic_pairs.is_empty());
        assert_eq!(plain.sum_usize(plain.n_faces() - plain.n_internal), 96);
    }

    /// A face between an owned and a ghost cell is stored on both ranks: periodic ones
    /// too must have the same orientation and bitwise the same geometry there. All ranks
    /// gather (owner, neighbour, S, c, d, w) of their processor faces and compare.
    #[test]
    fn processor_faces_agree_across_ranks() {
        let s = test_session();
        let m = Mesh::read_periodic(&path("periodic_box_4.msh"), s.world(), &pairs(&XYZ)).unwrap();
        const W: usize = 12;
        let mut local: Vec<f64> = Vec::new();
        let mut periodic_ghosts = 0;
        for f in 0..m.n_internal {
            let (p, n) = (m.owner[f], m.neighbour[f]);
            if p < m.n_owned && n < m.n_owned {
                continue;
            }
            if m.periodic.index(f).is_some() {
                periodic_ghosts += 1;
            }
            local.extend([m.global_id(p) as f64, m.global_id(n) as f64]);
            for v in [m.face_area[f], m.face_centre[f], m.delta[f]] {
                local.extend([v.x, v.y, v.z]);
            }
            local.push(m.weight[f]);
        }
        let size = s.world().size() as usize;
        if size == 1 {
            assert!(local.is_empty());
            return;
        }
        assert!(
            m.sum_usize(periodic_ghosts) > 0,
            "no periodic face crosses ranks"
        );
        let mut counts = vec![0i32; size];
        s.world()
            .all_gather_into(&(local.len() as i32), &mut counts[..]);
        let displs: Vec<i32> = counts
            .iter()
            .scan(0, |acc, &c| {
                let d = *acc;
                *acc += c;
                Some(d)
            })
            .collect();
        let mut all = vec![0.0f64; counts.iter().sum::<i32>() as usize];
        {
            let mut part = mpi::datatype::PartitionMut::new(&mut all[..], counts, displs);
            s.world().all_gather_varcount_into(&local[..], &mut part);
        }
        let mut seen: HashMap<(u64, u64), Vec<&[f64]>> = HashMap::new();
        for row in all.chunks_exact(W) {
            let key = (row[0] as u64, row[1] as u64);
            assert!(key.0 < key.1, "owner must be the lower global id: {key:?}");
            seen.entry(key).or_default().push(row);
        }
        for (key, rows) in &seen {
            // Two cells share at most one face (checked when joining), so each key is
            // one face, stored on exactly two ranks.
            assert_eq!(rows.len(), 2, "face {key:?}");
            assert_eq!(rows[0], rows[1], "face {key:?} differs between ranks");
        }
    }

    /// Swapping a and b swaps which side of each periodic face is the pair's `a` side, but
    /// the face is always stored from its owner's side (owner = lower global id), so the
    /// mesh must come out the same, bit for bit. In one of the two orders the owner is on
    /// the `b` side of the pair (the flipped case) for some faces.
    #[test]
    fn swapped_pairs_give_the_same_mesh() {
        let s = test_session();
        let file = path("periodic_box_4.msh");
        let ab = Mesh::read_periodic(&file, s.world(), &pairs(&XYZ)).unwrap();
        let swapped: Vec<(&str, &str)> = XYZ.iter().map(|&(a, b)| (b, a)).collect();
        let ba = Mesh::read_periodic(&file, s.world(), &pairs(&swapped)).unwrap();
        check_invariants(&ab, "a/b");
        check_invariants(&ba, "b/a");
        for (k, p) in ba.periodic_pairs.iter().enumerate() {
            assert_eq!(p.translation, -ab.periodic_pairs[k].translation);
        }
        if s.world().size() > 1 {
            return; // the partitions may differ: the cell graphs list faces in other orders
        }
        // Faces owned from the pair's a side have shift = t; the others -t.
        let from_a = |m: &Mesh| {
            let t: Vec<Vec3> = m.periodic_pairs.iter().map(|p| p.translation).collect();
            m.periodic.shift.iter().filter(|x| t.contains(x)).count()
        };
        assert_eq!(ab.periodic.len(), 48);
        assert_eq!(
            from_a(&ab) + from_a(&ba),
            48,
            "each face is flipped in one order"
        );
        assert_eq!(ab.n_internal, ba.n_internal);
        assert_eq!(ab.owner, ba.owner);
        assert_eq!(ab.neighbour, ba.neighbour);
        assert_eq!(ab.face_area, ba.face_area);
        assert_eq!(ab.face_centre, ba.face_centre);
        assert_eq!(ab.delta, ba.delta);
        assert_eq!(ab.weight, ba.weight);
        assert_eq!(ab.points, ba.points);
        assert_eq!(ab.face_nodes, ba.face_nodes);
        assert_eq!(ab.periodic.faces, ba.periodic.faces);
        assert_eq!(ab.periodic.shift, ba.periodic.shift);
        assert_eq!(ab.periodic.nodes, ba.periodic.nodes);
    }

    /// Tetrahedra whose surface meshes gmsh made periodic: the matcher pairs them.
    #[test]
    fn periodic_tet_box() {
        let s = test_session();
        let file = path("periodic_tet_box_4.msh");
        let m = Mesh::read_periodic(&file, s.world(), &pairs(&XYZ)).unwrap();
        assert!(m.patches.is_empty() && m.n_faces() == m.n_internal);
        let raw = gmsh::read_gmsh(&file).unwrap();
        let per_patch = |name: &str| {
            let p = raw.patch_index(name).unwrap();
            raw.boundary_faces.iter().filter(|f| f.patch == p).count()
        };
        for (k, (a, b)) in XYZ.iter().enumerate() {
            assert_eq!(m.periodic_pairs[k].faces, per_patch(a));
            assert_eq!(per_patch(a), per_patch(b));
        }
        check_invariants(&m, "periodic_tet_box_4");
        // Periodic in x only: the other four patches stay, in file order.
        let m = Mesh::read_periodic(&file, s.world(), &pairs(&XYZ[..1])).unwrap();
        let names: Vec<&str> = m.patches.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["ymin", "ymax", "zmin", "zmax"]);
        check_invariants(&m, "periodic_tet_box_4, x");
    }

    /// The `periodic_*` meshes of the ladder (`meshes/generate.sh ladder`, or
    /// `MENISCUS_MESH_LADDER`) join in all three directions and pass the invariants.
    /// `cargo test --release --lib ladder_periodic -- --ignored --nocapture`.
    #[test]
    #[ignore = "needs meshes/generate.sh ladder"]
    fn ladder_periodic_meshes_join() {
        let s = test_session();
        let dir =
            std::env::var_os("MENISCUS_MESH_LADDER").map_or_else(|| path("ladder"), PathBuf::from);
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}; run meshes/generate.sh ladder", dir.display()))
            .map(|e| e.unwrap().path())
            .filter(|p| {
                let name = p.file_name().unwrap().to_string_lossy();
                name.starts_with("periodic_") && name.ends_with(".msh")
            })
            .collect();
        files.sort();
        assert!(!files.is_empty(), "no periodic_*.msh in {}", dir.display());
        for file in files {
            let name = file.file_name().unwrap().to_string_lossy().to_string();
            let m = Mesh::read_periodic(&file, s.world(), &pairs(&XYZ))
                .unwrap_or_else(|e| panic!("{e}"));
            assert!(m.patches.is_empty(), "{name}");
            check_invariants(&m, &name);
            if s.world().rank() == 0 {
                println!("{name}: {} cells, {:?} faces joined", m.n_global, {
                    m.periodic_pairs.iter().map(|p| p.faces).collect::<Vec<_>>()
                });
            }
        }
    }

    /// A field `f` at cell centres and on the boundary faces (fixed values).
    fn field(m: &Mesh, f: impl Fn(&Vec3) -> f64) -> ScalarField {
        let bcs = vec![BoundaryCondition::FixedValue; m.patches.len()];
        let mut phi = ScalarField::new("phi", m, bcs);
        for c in 0..m.n_local() {
            phi.values[c] = f(&m.cell_centre[c]);
        }
        for k in 0..phi.boundary.len() {
            phi.boundary[k] = f(&m.face_centre[m.n_internal + k]);
        }
        phi
    }

    /// Fields constant along the periodic direction and linear in the others have exact
    /// least-squares gradients: the translated neighbour differs only along x.
    #[test]
    fn least_squares_exact_for_linear_fields_across_periodic_faces() {
        let s = test_session();
        let g = Vec3::new(0.0, -3.0, 0.5);
        for name in ["periodic_box_4.msh", "periodic_tet_box_4.msh"] {
            let m = Mesh::read_periodic(&path(name), s.world(), &pairs(&XYZ[..1])).unwrap();
            let phi = field(&m, |x| 1.5 + g.dot(x));
            let grad = LeastSquares::new(&m).unwrap().grad(&m, &phi);
            for c in 0..m.n_local() {
                assert!(
                    (grad[c] - g).norm() < 1e-11,
                    "{name}: cell {c}: {}",
                    grad[c]
                );
            }
        }
    }

    /// $\phi = \sin 2\pi x + 0.7 y$, periodic in x and z: the least-squares gradient
    /// converges at second order in x (central differences across the periodic faces
    /// too), is exact in y (linear, non-periodic) and zero in z.
    #[test]
    fn least_squares_gradient_of_periodic_sine_converges_at_second_order() {
        let s = test_session();
        let rank = s.world().rank();
        let xz = pairs(&[XYZ[0], XYZ[2]]);
        let mut errors = Vec::new();
        for n in [4, 8, 16] {
            let file = periodic_box(n, rank);
            let m = Mesh::read_periodic(&file, s.world(), &xz).unwrap();
            std::fs::remove_file(&file).ok();
            let phi = field(&m, |x| (2.0 * PI * x.x).sin() + 0.7 * x.y);
            let grad = LeastSquares::new(&m).unwrap().grad(&m, &phi);
            let mut e = 0.0f64;
            for c in 0..m.n_owned {
                let x = m.cell_centre[c];
                e = e.max((grad[c].x - 2.0 * PI * (2.0 * PI * x.x).cos()).abs());
                assert!((grad[c].y - 0.7).abs() < 1e-11, "N = {n}: {}", grad[c]);
                assert!(grad[c].z.abs() < 1e-11, "N = {n}: {}", grad[c]);
            }
            // On the uniform grid: exactly the central difference, 2 pi cos(2 pi x)
            // sin(2 pi h) / (2 pi h), largest at the centres nearest x = 0 and 1.
            let h = 1.0 / n as f64;
            let sinc = (2.0 * PI * h).sin() / (2.0 * PI * h);
            let expected = 2.0 * PI * (PI * h).cos() * (1.0 - sinc);
            let e = m.max(e);
            assert!(
                (e - expected).abs() < 1e-9 * expected,
                "N = {n}: {e} vs {expected}"
            );
            errors.push(e);
        }
        // The orders approach 2 from below (1.48, 1.88 for N = 4, 8, 16).
        let order = |k: usize| (errors[k - 1] / errors[k]).log2();
        assert!(order(1) < order(2) && order(2) > 1.85, "errors {errors:?}");
    }

    fn expect_err(raw: &RawMesh, s: &crate::linalg::Session, p: &[(&str, &str)]) -> PeriodicError {
        match Mesh::distribute_periodic(raw, s.world(), &pairs(p)) {
            Ok(_) => panic!("pairs {p:?} accepted"),
            Err(MeshError::Periodic(e)) => *e,
            Err(e) => panic!("not a periodic error: {e}"),
        }
    }

    #[test]
    fn bad_pair_names_are_rejected() {
        let s = test_session();
        let raw = gmsh::read_gmsh(&path("periodic_box_4.msh")).unwrap();
        let e = expect_err(&raw, &s, &[("xmin", "xmax"), ("ymin", "top")]);
        assert!(matches!(e, PeriodicError::UnknownPatch { .. }), "{e}");
        let msg = e.to_string();
        for needle in ["periodic_box_4.msh", "ymin/top", "`top`", "zmax"] {
            assert!(msg.contains(needle), "{msg}");
        }
        let e = expect_err(&raw, &s, &[("xmin", "xmax"), ("ymin", "xmin")]);
        assert!(matches!(e, PeriodicError::PatchReused { .. }), "{e}");
        let msg = e.to_string();
        for needle in ["periodic_box_4.msh", "`xmin`", "xmin/xmax", "ymin/xmin"] {
            assert!(msg.contains(needle), "{msg}");
        }
        let e = expect_err(&raw, &s, &[("xmin", "xmin")]);
        assert!(matches!(e, PeriodicError::PatchReused { .. }), "{e}");
    }

    /// xmin and ymax have equal face counts and areas, but no translation maps one onto
    /// the other.
    #[test]
    fn faces_without_partner_are_named() {
        let s = test_session();
        let raw = gmsh::read_gmsh(&path("hex_box_4.msh")).unwrap();
        let e = expect_err(&raw, &s, &[("xmin", "ymax")]);
        let PeriodicError::Unmatched {
            centre,
            element_tag,
            ..
        } = &e
        else {
            panic!("{e}");
        };
        assert!(centre.x.abs() < 1e-12, "a face of xmin: {centre}");
        let msg = e.to_string();
        for needle in [
            "hex_box_4.msh",
            "periodic pair xmin/ymax: face at (0.000000, ",
            "of patch xmin",
            "has no partner on ymax",
            &format!("gmsh element {element_tag}"),
        ] {
            assert!(msg.contains(needle), "{msg}");
        }
        assert!(raw.cells.iter().any(|c| c.element_tag == *element_tag));

        // Independently meshed opposite faces (plain tet_box) do not match either.
        let raw = gmsh::read_gmsh(&path("tet_box_4.msh")).unwrap();
        let e = expect_err(&raw, &s, &[("xmin", "xmax")]);
        assert!(matches!(e, PeriodicError::Unmatched { .. }), "{e}");
    }

    /// One node of xmax moved within its plane: the four faces around it move, the total
    /// area does not; the faces of xmin facing them have no partner.
    #[test]
    fn shifted_face_is_unmatched() {
        let s = test_session();
        let mut raw = gmsh::read_gmsh(&path("periodic_box_4.msh")).unwrap();
        let target = Vec3::new(1.0, 0.5, 0.5);
        let k = raw
            .nodes
            .iter()
            .position(|x| (x - target).norm() < 1e-12)
            .unwrap();
        raw.nodes[k].y += 0.01;
        let e = expect_err(&raw, &s, &[("xmin", "xmax")]);
        let PeriodicError::Unmatched { centre, .. } = &e else {
            panic!("{e}");
        };
        assert!(centre.x.abs() < 1e-12, "{e}");
        assert!(
            (centre.y - 0.5).abs() < 0.2 && (centre.z - 0.5).abs() < 0.2,
            "{e}"
        );
        // The other pairs are not affected.
        Mesh::distribute_periodic(&raw, s.world(), &pairs(&XYZ[1..])).unwrap();
    }

    #[test]
    fn patches_that_are_not_translates_are_rejected() {
        let s = test_session();
        // The distorted block's faces have equal counts but different areas.
        let raw = gmsh::read_gmsh(&path("distorted_hex_box_4.msh")).unwrap();
        let e = expect_err(&raw, &s, &[("xmin", "xmax")]);
        assert!(matches!(e, PeriodicError::Mismatch { .. }), "{e}");
        let msg = e.to_string();
        for needle in ["distorted_hex_box_4.msh", "xmin/xmax", "total areas differ"] {
            assert!(msg.contains(needle), "{msg}");
        }
        // Different face counts: drop one quad of xmax into a new patch.
        let mut raw = gmsh::read_gmsh(&path("periodic_box_4.msh")).unwrap();
        let xmax = raw.patch_index("xmax").unwrap();
        raw.patches.push("spare".into());
        let spare = raw.patches.len() - 1;
        let bf = raw
            .boundary_faces
            .iter_mut()
            .find(|f| f.patch == xmax)
            .unwrap();
        bf.patch = spare;
        let e = expect_err(&raw, &s, &[("xmin", "xmax")]);
        assert!(
            e.to_string()
                .contains("patch xmin has 16 faces and patch xmax has 15"),
            "{e}"
        );
        let e = expect_err(&raw, &s, &[("ymin", "ymax"), ("xmax", "spare")]);
        assert!(matches!(e, PeriodicError::Mismatch { .. }), "{e}");
    }

    /// Two cells across: each periodic face joins cells that already share a face.
    #[test]
    fn too_thin_periodic_direction_is_rejected() {
        let s = test_session();
        let file = periodic_box(2, s.world().rank());
        let raw = gmsh::read_gmsh(&file).unwrap();
        std::fs::remove_file(&file).ok();
        let e = expect_err(&raw, &s, &[("ymin", "ymax")]);
        assert!(matches!(e, PeriodicError::TooThin { .. }), "{e}");
        assert!(e.to_string().contains("periodic pair ymin/ymax"), "{e}");
    }
}
