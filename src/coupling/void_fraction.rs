//! Void fraction of the cells covered by spherical particles (paper sections 2 and 3.1,
//! coupling step 3.3): for every local cell $c$ and a set of spheres with centres
//! $\mathbf x_p$ and radii $R_p$, the solid fraction $\alpha_{s,c}$ and the void
//! fraction $\epsilon_{f,c} = 1 - \alpha_{s,c}$ ($\epsilon_f = 0$: the cell is fully
//! covered by a particle).
//!
//! **Idea.** A resolved CFD–DEM solver needs $\epsilon_f$ to move smoothly as a particle
//! moves through the mesh. The stair-step representation (a cell is solid if its centre
//! lies in a particle) makes $\epsilon_f$ jump by a whole cell whenever a centre crosses
//! the surface. Hager introduced a smooth representation in which the cells cut by the
//! particle surface get intermediate values (A. Hager, *CFD-DEM on multiple scales: an
//! extensive investigation of particle-fluid interactions*, PhD thesis, JKU Linz, 2014;
//! A. Hager, C. Kloss, S. Pirker, C. Goniva, "Parallel resolved open source CFD-DEM:
//! method, validation and application", J. Comput. Multiphase Flows 6(1), 13–27, 2014).
//! This module takes that idea (a smooth transition across the surface); the construction
//! below, an exact integral of a piecewise-linear level set, is this code's own and is not
//! claimed to be Hager's algorithm.
//!
//! **What is computed.** For particle $p$ the signed distance to its surface is
//!
//! $$ d_p(\mathbf x) = |\mathbf x - \mathbf x_p| - R_p \qquad (< 0 \text{ inside}). $$
//!
//! A cell (any polyhedron) with centroid $\mathbf C$ is split into tetrahedra: for every
//! face $f$ with centroid $\mathbf c_f$ and vertices $\mathbf p_0 \dots \mathbf p_{n-1}$
//! (ordered as seen from the cell), one tetrahedron
//! $T = (\mathbf C, \mathbf c_f, \mathbf p_k, \mathbf p_{k+1})$ per edge, of signed volume
//! $V_T = \tfrac16 \left[(\mathbf p_k - \mathbf c_f) \times (\mathbf p_{k+1} - \mathbf c_f)\right]
//! \cdot (\mathbf c_f - \mathbf C)$ (positive with outward vertex order). On each $T$,
//! $d_p$ is replaced by its linear interpolant $\tilde d_T$ through the four vertex values,
//! and the negative part is integrated exactly ([`tet_negative_fraction`]):
//!
//! $$ \alpha_{s,c}^{(p)} = \frac{\sum_T V_T\, \phi(\tilde d_T)}{\sum_T V_T},
//!    \qquad \phi(\tilde d_T) = \frac{|\{\mathbf x \in T : \tilde d_T(\mathbf x) < 0\}|}{|T|}. $$
//!
//! With the vertex values sorted into $k$ negative ones, $\phi$ has the closed form
//! ($p_i = -d_i > 0$ on negative vertices, $u_j = d_j \ge 0$ on the others):
//!
//! - $k = 0$: $\phi = 0$; $k = 4$: $\phi = 1$;
//! - $k = 1$: $\phi = \prod_{j=1}^{3} \frac{p}{p + u_j}$ (a corner tetrahedron cut off
//!   at the edge crossings $t_j = p/(p + u_j)$);
//! - $k = 2$ (a wedge): $\phi = N / D$ with
//!   $N = u_1 u_2 (p_1^2 + p_1 p_2 + p_2^2) + (u_1 + u_2)\, p_1 p_2 (p_1 + p_2) + p_1^2 p_2^2$
//!   and $D = (u_1 + p_1)(u_2 + p_1)(u_1 + p_2)(u_2 + p_2)$; every term is positive, so
//!   the form is free of cancellation when $p_1 \approx p_2$;
//! - $k = 3$: $\phi = 1 - \prod_{i=1}^{3} \frac{u}{u + p_i}$ (the complement of the corner
//!   of the one non-negative vertex).
//!
//! These are the case-wise forms of
//! $\phi = \sum_{i:\, d_i < 0} (-d_i)^3 / \prod_{j \ne i} (d_j - d_i)$, the distribution
//! function of a linear function under the uniform measure on a simplex; they agree on the
//! case boundaries (a value passing through 0), so $\phi$ is continuous in the values.
//! The many-particle fields are
//!
//! $$ \alpha_{s,c} = \min\Big(1, \sum_p \alpha_{s,c}^{(p)}\Big), \qquad
//!    \epsilon_{f,c} = 1 - \alpha_{s,c}, $$
//!
//! so overlapping particles (DEM contacts overlap slightly) never give $\epsilon_f < 0$.
//! [`VoidFraction::owner_particle`] is the particle with the largest
//! $\alpha_{s,c}^{(p)}$ (the lowest index on ties), for imposing its rigid-body velocity
//! on the cell later.
//!
//! **Properties.**
//! - *Smooth:* $d_p$ at a fixed point is 1-Lipschitz in $\mathbf x_p$ and $\phi$ is
//!   continuous (piecewise rational) in the vertex values, so $\alpha_{s,c}$ is continuous,
//!   and piecewise smooth, in the particle position: no jumps, unlike the stair step.
//! - *Second order:* $|\mathbf x - \mathbf x_p|$ is smooth near the surface with curvature
//!   $1/R_p$, so the interpolant differs from $d_p$ by $O(h^2/R_p)$ on tetrahedra of size
//!   $h$ and the solid volume $\sum_c \alpha_{s,c} V_c$ is within $O(h^2)$ of
//!   $\tfrac43\pi R_p^3$ (measured order 2 on hexahedra and tetrahedra, see the tests).
//!   The constant is not small: on uniform hexahedra of size $h$ the relative volume
//!   deficit is about $0.19\,(h/R_p)^2$, i.e. 1.2 % at 8 cells per diameter and 0.5 % at
//!   12.8.
//! - *One-sided:* $|\mathbf x - \mathbf x_p|$ is convex, so its linear interpolant lies
//!   above it on every tetrahedron: the computed solid region is inside the sphere and the
//!   solid volume is never over-estimated (for a sphere inside the mesh).
//! - A cell whose vertices are all inside a sphere gets exactly 1, all outside exactly 0.
//!
//! **Cost.** [`CellIndex`] is a parry bounding-volume hierarchy over the cells' axis-aligned
//! boxes, built once per mesh. Each call queries it with each sphere's box, so only cells
//! near particles are visited; a visited cell whose box misses the sphere is skipped, one
//! whose box is inside it gets 1, and only cut cells are integrated. The result buffers
//! are reused: a call resets only the cells the previous call touched, so it costs
//! O(cells near particles), not O(cells). [`VoidFraction::cells_visited`] counts the
//! (particle, cell) pairs the index returned.
//!
//! **Parallel.** Everything is local to a rank. The index and the computed values cover the
//! *owned* cells only: a rank does not hold all faces of a ghost cell (only those shared
//! with an owned cell), so a ghost's geometry is not available. Ghost entries are left as
//! they are; [`VoidFraction::exchange_ghosts`] (collective) fills them from their owners.
//! Every rank must be given all particles that reach its cells.
//!
//! **Limits.**
//! - Periodic meshes: a periodic face is seen from each of its cells with that cell's own
//!   vertices (the neighbour-side vertex list), so cells next to a periodic boundary are
//!   handled correctly, but the spheres are taken as given (already wrapped into the box)
//!   and their periodic images are ignored: a particle crossing a periodic boundary covers
//!   only the cells on its own side. Image handling (calling with the translated copies of
//!   the particles that cross) comes later.
//! - The parts of a sphere outside the mesh are not counted (the solid volume is that of
//!   sphere ∩ mesh).
//! - Moving particles are spheres (the signed distance above); the fixed bodies of
//!   [`super::body`] (cylinders) use the same integral with their own distance
//!   ([`cell_fraction`]) and are added by [`VoidFraction::add_bodies`].

use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::partitioning::{Bvh, BvhBuildStrategy};

use crate::mesh::{Mesh, Vec3};

/// Marker of a cell covered by no particle in [`VoidFraction::owner_particle`].
pub const NO_PARTICLE: u32 = u32::MAX;

/// Errors of [`void_fraction`]; each names the particle (or the sizes) at fault.
#[derive(Debug, thiserror::Error)]
pub enum VoidFractionError {
    /// The centre and radius lists differ in length.
    #[error("void fraction: {centres} particle centres but {radii} radii")]
    LengthMismatch {
        /// Number of centres.
        centres: usize,
        /// Number of radii.
        radii: usize,
    },
    /// A radius that is not a finite positive number.
    #[error("void fraction: particle {particle} has radius {radius:e} (must be finite and > 0)")]
    BadRadius {
        /// Index of the particle.
        particle: usize,
        /// Its radius.
        radius: f64,
    },
    /// A centre with a non-finite coordinate.
    #[error("void fraction: particle {particle} has a non-finite centre {centre:?}")]
    BadCentre {
        /// Index of the particle.
        particle: usize,
        /// Its centre.
        centre: [f64; 3],
    },
    /// More particles than [`VoidFraction::owner_particle`] can number.
    #[error("void fraction: {count} particles; at most {} are supported (u32 indices)", u32::MAX - 1)]
    TooManyParticles {
        /// Number of particles given.
        count: usize,
    },
    /// The cell index was built for another mesh.
    #[error("void fraction: the cell index holds {index} cells but the mesh has {mesh} owned cells (build the index for this mesh)")]
    IndexMismatch {
        /// Cells in the index.
        index: usize,
        /// Owned cells of the mesh.
        mesh: usize,
    },
}

fn to_parry(v: &Vec3) -> PVec {
    PVec::new(v.x, v.y, v.z)
}

/// One face of a cell as seen from that cell: its vertices, its centroid, and `+1` if
/// the vertex order gives the normal out of the cell (`-1` if into it).
struct CellFace<'a> {
    nodes: &'a [usize],
    centre: Vec3,
    sign: f64,
}

impl<'a> CellFace<'a> {
    /// Face `f` of owned cell `c`. On the neighbour side of a periodic face the vertices
    /// and the centroid are the neighbour's own (translated back by the shift).
    fn of(mesh: &'a Mesh, c: usize, f: usize) -> CellFace<'a> {
        if mesh.owner[f] == c {
            return CellFace {
                nodes: mesh.face(f),
                centre: mesh.face_centre[f],
                sign: 1.0,
            };
        }
        match mesh.periodic.index(f) {
            Some(k) => CellFace {
                nodes: mesh.periodic.neighbour_nodes(k),
                centre: mesh.face_centre[f] - mesh.periodic.shift[k],
                sign: -1.0,
            },
            None => CellFace {
                nodes: mesh.face(f),
                centre: mesh.face_centre[f],
                sign: -1.0,
            },
        }
    }
}

/// Spatial index of a rank's owned cells: their axis-aligned boxes (over the vertices,
/// face centroids and centroid of each cell) in a parry BVH. Build it once per mesh.
///
/// Ghost cells are not indexed: a rank holds only the ghost faces shared with its own
/// cells, so a ghost's box is unknown (see the module notes).
pub struct CellIndex {
    bvh: Bvh,
    lo: Vec<Vec3>,
    hi: Vec<Vec3>,
}

impl CellIndex {
    /// Boxes of the owned cells of `mesh` and the BVH over them (O(n log n)).
    pub fn new(mesh: &Mesh) -> CellIndex {
        let n = mesh.n_owned;
        assert!(n < u32::MAX as usize, "CellIndex: {n} cells exceed u32 ids");
        let mut lo = Vec::with_capacity(n);
        let mut hi = Vec::with_capacity(n);
        for c in 0..n {
            let mut a = mesh.cell_centre[c];
            let mut b = a;
            for &f in mesh.faces_of(c) {
                let face = CellFace::of(mesh, c, f);
                a = a.inf(&face.centre);
                b = b.sup(&face.centre);
                for &v in face.nodes {
                    a = a.inf(&mesh.points[v]);
                    b = b.sup(&mesh.points[v]);
                }
            }
            lo.push(a);
            hi.push(b);
        }
        let leaves = lo
            .iter()
            .zip(&hi)
            .map(|(a, b)| Aabb::new(to_parry(a), to_parry(b)))
            .enumerate();
        let bvh = Bvh::from_iter(BvhBuildStrategy::Binned, leaves);
        CellIndex { bvh, lo, hi }
    }

    /// Number of cells indexed (the owned cells of the mesh).
    pub fn len(&self) -> usize {
        self.lo.len()
    }

    /// Whether no cell is indexed.
    pub fn is_empty(&self) -> bool {
        self.lo.is_empty()
    }

    /// Axis-aligned box `(lo, hi)` of owned cell `c`.
    pub fn cell_box(&self, c: usize) -> (Vec3, Vec3) {
        (self.lo[c], self.hi[c])
    }

    /// The owned cells whose box meets the box `[lo, hi]` (boundaries included), in no
    /// particular order; `out` is cleared first.
    pub fn cells_near(&self, lo: Vec3, hi: Vec3, out: &mut Vec<usize>) {
        out.clear();
        let query = Aabb::new(to_parry(&lo), to_parry(&hi));
        out.extend(self.bvh.intersect_aabb(&query).map(|c| c as usize));
    }
}

/// Per-cell result for one set of spheres, reused from call to call.
///
/// Fields are indexed by local cell (`n_local`, owned then ghost). [`void_fraction`]
/// writes the owned entries; the ghost entries keep their initial values (eps 1, solid 0,
/// no particle) unless [`exchange_ghosts`](Self::exchange_ghosts) fills them. Do not
/// modify the owned entries between calls: only the cells touched by the previous call are
/// reset.
#[derive(Debug, Clone, Default)]
pub struct VoidFraction {
    /// Void fraction $\epsilon_f \in [0, 1]$ (1: no particle).
    pub eps: Vec<f64>,
    /// Solid fraction $\alpha_s = 1 - \epsilon_f \in [0, 1]$.
    pub solid: Vec<f64>,
    /// Index (into the particle lists) of the particle covering the largest part of the
    /// cell, [`NO_PARTICLE`] (`u32::MAX`) if none.
    pub owner_particle: Vec<u32>,
    /// Index of the fixed body ([`super::body`]) covering the cell, [`NO_PARTICLE`] if
    /// none (set by [`add_bodies`](Self::add_bodies)).
    pub owner_body: Vec<u32>,
    /// (particle, cell) pairs returned by the index in the last call: the work done.
    pub cells_visited: usize,
    /// Owned cells with $\alpha_s > 0$ in the last call, in order of first contribution.
    touched: Vec<usize>,
    /// Largest single-particle fraction of each touched cell (0 elsewhere).
    best: Vec<f64>,
    /// Buffer for the ghost exchange (3 values per cell).
    exchange: Vec<f64>,
}

impl VoidFraction {
    /// Buffers for `mesh`: no particle anywhere.
    pub fn new(mesh: &Mesh) -> VoidFraction {
        let mut out = VoidFraction::default();
        out.reset(mesh.n_local());
        out
    }

    /// The owned cells with a non-zero solid fraction in the last call, in order of their
    /// first contribution (each once).
    pub fn touched(&self) -> &[usize] {
        &self.touched
    }

    /// Undoes the last call (or sizes the buffers for `n` cells if they do not fit).
    fn reset(&mut self, n: usize) {
        let fits = self.eps.len() == n
            && self.solid.len() == n
            && self.owner_particle.len() == n
            && self.owner_body.len() == n
            && self.best.len() == n;
        if fits {
            for &c in &self.touched {
                self.eps[c] = 1.0;
                self.solid[c] = 0.0;
                self.owner_particle[c] = NO_PARTICLE;
                self.owner_body[c] = NO_PARTICLE;
                self.best[c] = 0.0;
            }
        } else {
            self.eps.clear();
            self.eps.resize(n, 1.0);
            self.solid.clear();
            self.solid.resize(n, 0.0);
            self.owner_particle.clear();
            self.owner_particle.resize(n, NO_PARTICLE);
            self.owner_body.clear();
            self.owner_body.resize(n, NO_PARTICLE);
            self.best.clear();
            self.best.resize(n, 0.0);
        }
        self.touched.clear();
        self.cells_visited = 0;
    }

    /// Adds the fixed bodies' cover ([`super::body::cover`]: cell, solid fraction, body)
    /// to the last call's particles: $\alpha_s = \min(1, \alpha_s + \alpha_{s,body})$; the cells
    /// keep their particle owner. Before [`exchange_ghosts`](Self::exchange_ghosts).
    pub fn add_bodies(&mut self, cover: &[(usize, f64, u32)]) {
        for &(c, fraction, j) in cover {
            if self.best[c] == 0.0 {
                self.touched.push(c);
                self.best[c] = f64::MIN_POSITIVE;
            }
            let s = (self.solid[c] + fraction).min(1.0);
            self.solid[c] = s;
            self.eps[c] = 1.0 - s;
            self.owner_body[c] = j;
        }
    }

    /// Fills the ghost entries of `eps`, `solid`, `owner_particle` and `owner_body` from their owning
    /// ranks. Collective over the mesh communicator; costs O(halo). The particle indices
    /// received refer to the *owning* rank's particle lists (the same as this rank's only
    /// if every rank is given the same list).
    pub fn exchange_ghosts(&mut self, mesh: &Mesh) {
        let n = mesh.n_local();
        assert_eq!(
            self.eps.len(),
            n,
            "exchange_ghosts: buffers sized for another mesh"
        );
        self.exchange.resize(4 * n, 0.0);
        for peer in &mesh.halo.peers {
            for &c in &peer.send {
                self.exchange[4 * c] = self.eps[c];
                self.exchange[4 * c + 1] = self.solid[c];
                self.exchange[4 * c + 2] = f64::from(self.owner_particle[c]);
                self.exchange[4 * c + 3] = f64::from(self.owner_body[c]);
            }
        }
        mesh.exchange(&mut self.exchange, 4);
        for c in mesh.n_owned..n {
            self.eps[c] = self.exchange[4 * c];
            self.solid[c] = self.exchange[4 * c + 1];
            self.owner_particle[c] = self.exchange[4 * c + 2] as u32;
            self.owner_body[c] = self.exchange[4 * c + 3] as u32;
        }
    }
}

/// How a cell's box lies relative to a sphere.
enum Cover {
    /// No point of the box is inside the sphere.
    Outside,
    /// Every point of the box is inside the sphere.
    Inside,
    /// The surface may cross the cell.
    Cut,
}

fn classify(lo: &Vec3, hi: &Vec3, x: &Vec3, r: f64) -> Cover {
    let mut near = 0.0;
    let mut far = 0.0;
    for k in 0..3 {
        let (a, b) = (lo[k] - x[k], x[k] - hi[k]);
        let gap = a.max(b).max(0.0);
        near += gap * gap;
        let reach = a.abs().max(b.abs());
        far += reach * reach;
    }
    let r2 = r * r;
    if near >= r2 {
        Cover::Outside
    } else if far < r2 {
        Cover::Inside
    } else {
        Cover::Cut
    }
}

/// Solid volume and tetrahedral volume $(\sum_T V_T \phi_T, \sum_T V_T)$ of owned cell
/// `c` for the signed distance `dist` (see the module notes).
fn cell_solid_volume(mesh: &Mesh, c: usize, dist: &dyn Fn(&Vec3) -> f64) -> (f64, f64) {
    let centre = mesh.cell_centre[c];
    let d_centre = dist(&centre);
    let mut solid = 0.0;
    let mut total = 0.0;
    for &f in mesh.faces_of(c) {
        let face = CellFace::of(mesh, c, f);
        let d_face = dist(&face.centre);
        let out = face.centre - centre;
        let n = face.nodes.len();
        let mut prev = mesh.points[face.nodes[n - 1]];
        let mut d_prev = dist(&prev);
        for &v in face.nodes {
            let p = mesh.points[v];
            let d_p = dist(&p);
            let vol = face.sign * (prev - face.centre).cross(&(p - face.centre)).dot(&out) / 6.0;
            total += vol;
            solid += vol * tet_negative_fraction([d_centre, d_face, d_prev, d_p]);
            prev = p;
            d_prev = d_p;
        }
    }
    (solid, total)
}

/// Solid fraction of owned cell `c` for the solid `dist < 0` (a signed distance, or any
/// function whose linear interpolant on the cell's tetrahedra stands for it), in
/// `[0, 1]`: the sphere's construction of the module notes with another distance.
pub fn cell_fraction(mesh: &Mesh, c: usize, dist: &dyn Fn(&Vec3) -> f64) -> f64 {
    let (solid, total) = cell_solid_volume(mesh, c, dist);
    if total > 0.0 {
        (solid / total).clamp(0.0, 1.0)
    } else if dist(&mesh.cell_centre[c]) < 0.0 {
        // A degenerate cell (the mesh reader rejects inverted ones): by its centre.
        1.0
    } else {
        0.0
    }
}

/// Solid fraction of owned cell `c` for the sphere `(x, r)`, in `[0, 1]`.
fn cell_solid_fraction(mesh: &Mesh, c: usize, x: &Vec3, r: f64) -> f64 {
    cell_fraction(mesh, c, &|p: &Vec3| (p - x).norm() - r)
}

/// Void and solid fractions of every owned cell of `mesh` for the spheres with the given
/// `centres` and `radii`, written into `out` (see the module notes for the definition).
///
/// `out` is reused: the cells the previous call touched are reset, then each sphere's box
/// is looked up in `index`, so the cost is O(cells near the particles). Particles that
/// reach no cell of this rank are fine. On error `out` is left unchanged.
pub fn void_fraction(
    mesh: &Mesh,
    index: &CellIndex,
    centres: &[Vec3],
    radii: &[f64],
    out: &mut VoidFraction,
) -> Result<(), VoidFractionError> {
    if centres.len() != radii.len() {
        return Err(VoidFractionError::LengthMismatch {
            centres: centres.len(),
            radii: radii.len(),
        });
    }
    if centres.len() >= NO_PARTICLE as usize {
        return Err(VoidFractionError::TooManyParticles {
            count: centres.len(),
        });
    }
    if index.len() != mesh.n_owned {
        return Err(VoidFractionError::IndexMismatch {
            index: index.len(),
            mesh: mesh.n_owned,
        });
    }
    for (p, (x, &r)) in centres.iter().zip(radii).enumerate() {
        if !(r.is_finite() && r > 0.0) {
            return Err(VoidFractionError::BadRadius {
                particle: p,
                radius: r,
            });
        }
        if !x.iter().all(|v| v.is_finite()) {
            return Err(VoidFractionError::BadCentre {
                particle: p,
                centre: [x.x, x.y, x.z],
            });
        }
    }

    out.reset(mesh.n_local());
    for (p, (x, &r)) in centres.iter().zip(radii).enumerate() {
        let half = Vec3::repeat(r);
        let query = Aabb::new(to_parry(&(x - half)), to_parry(&(x + half)));
        for leaf in index.bvh.intersect_aabb(&query) {
            let c = leaf as usize;
            out.cells_visited += 1;
            let alpha = match classify(&index.lo[c], &index.hi[c], x, r) {
                Cover::Outside => continue,
                Cover::Inside => 1.0,
                Cover::Cut => cell_solid_fraction(mesh, c, x, r),
            };
            if alpha <= 0.0 {
                continue;
            }
            if out.best[c] == 0.0 {
                out.touched.push(c);
            }
            out.solid[c] += alpha;
            if alpha > out.best[c] {
                out.best[c] = alpha;
                out.owner_particle[c] = p as u32;
            }
        }
    }
    for &c in &out.touched {
        let s = out.solid[c].min(1.0);
        out.solid[c] = s;
        out.eps[c] = 1.0 - s;
    }
    Ok(())
}

/// Exact volume of `{x in T : the linear interpolant of d is < 0}` over the volume of
/// the tetrahedron `T`, given the values `d` at its four vertices (finite; in any order,
/// any units). In `[0, 1]`; 0 if no value is negative, 1 if all are. Closed forms in
/// the module notes.
pub fn tet_negative_fraction(d: [f64; 4]) -> f64 {
    let mut neg = [0.0; 4];
    let mut pos = [0.0; 4];
    let (mut n_neg, mut n_pos) = (0, 0);
    for v in d {
        if v < 0.0 {
            neg[n_neg] = -v;
            n_neg += 1;
        } else {
            pos[n_pos] = v;
            n_pos += 1;
        }
    }
    // Fraction of the corner at a vertex of depth `a > 0` (or `a = 0`: nothing) whose
    // three edges end at heights `b_j >= 0` on the other side.
    let corner = |a: f64, b: [f64; 3]| b.iter().map(|&bj| a / (a + bj)).product::<f64>();
    let f = match n_neg {
        0 => 0.0,
        1 => corner(neg[0], [pos[0], pos[1], pos[2]]),
        2 => {
            let (p, q, u, v) = (neg[0], neg[1], pos[0], pos[1]);
            let num = u * v * (p * p + p * q + q * q) + (u + v) * p * q * (p + q) + p * p * q * q;
            num / ((u + p) * (v + p) * (u + q) * (v + q))
        }
        3 => 1.0 - corner(pos[0], [neg[0], neg[1], neg[2]]),
        _ => 1.0,
    };
    f.clamp(0.0, 1.0)
}

#[cfg(test)]
pub(crate) mod tests {
    //! The closed form against exact volumes, solid-volume convergence on hexahedra and
    //! tetrahedra (gmsh ladders; skipped without gmsh), continuity in the particle
    //! position, locality of the work and of the reset, overlapping particles, periodic
    //! cells and the errors. Written for any number of ranks (sums are global).
    use super::*;
    use crate::linalg::test_session;
    use mpi::topology::SimpleCommunicator;
    use mpi::traits::*;
    use std::f64::consts::PI;
    use std::path::{Path, PathBuf};

    fn path(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("meshes")
            .join(name)
    }

    fn read(name: &str, comm: &SimpleCommunicator) -> Mesh {
        Mesh::read(&path(name), comm).unwrap()
    }

    /// `geo` at resolution `n` meshed by gmsh into a temporary file (one per process and
    /// rank, removed once read) and distributed over `comm`, or `None` with a message if
    /// gmsh is not installed.
    pub(crate) fn gmsh_mesh(geo: &str, n: usize, comm: &SimpleCommunicator) -> Option<Mesh> {
        if std::process::Command::new("gmsh")
            .arg("--version")
            .output()
            .is_err()
        {
            eprintln!("gmsh not found: skipping the {geo} N = {n} case");
            return None;
        }
        let out = std::env::temp_dir().join(format!(
            "meniscus-void-fraction-{}-{}-{geo}-{n}.msh",
            std::process::id(),
            comm.rank()
        ));
        let status = std::process::Command::new("gmsh")
            .arg("-3")
            .arg(path(geo))
            .args(["-setnumber", "N", &n.to_string(), "-format", "msh41", "-o"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(status.status.success(), "gmsh failed on {geo} N = {n}");
        let mesh = Mesh::read(&out, comm);
        let _ = std::fs::remove_file(&out);
        Some(mesh.unwrap())
    }

    /// Global solid volume $\sum_c \alpha_{s,c} V_c$ over the owned cells.
    fn solid_volume(mesh: &Mesh, vf: &VoidFraction) -> f64 {
        let local: f64 = (0..mesh.n_owned)
            .map(|c| vf.solid[c] * mesh.cell_volume[c])
            .sum();
        mesh.sum(local)
    }

    /// Deterministic numbers in [0, 1) (splitmix64).
    struct Numbers(u64);
    impl Numbers {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The distribution-function form $\sum_{d_i < 0} (-d_i)^3 / \prod_{j \ne i}(d_j - d_i)$
    /// (exact for distinct values; an independent check of the case-wise forms).
    fn divided_difference_form(d: [f64; 4]) -> f64 {
        let mut f = 0.0;
        for i in 0..4 {
            if d[i] < 0.0 {
                let mut den = 1.0;
                for j in 0..4 {
                    if j != i {
                        den *= d[j] - d[i];
                    }
                }
                f += (-d[i]).powi(3) / den;
            }
        }
        f
    }

    #[test]
    fn tet_fraction_exact_cases() {
        assert_eq!(tet_negative_fraction([-1.0, -2.0, -0.5, -3.0]), 1.0);
        assert_eq!(tet_negative_fraction([1.0, 2.0, 0.5, 3.0]), 0.0);
        assert_eq!(tet_negative_fraction([0.0; 4]), 0.0);
        // Unit tetrahedron (0,0,0), (1,0,0), (0,1,0), (0,0,1); d linear, so the
        // interpolant is d itself and the fraction is an exact volume ratio (volume 1/6).
        let at = |g: &dyn Fn(f64, f64, f64) -> f64| {
            [
                g(0.0, 0.0, 0.0),
                g(1.0, 0.0, 0.0),
                g(0.0, 1.0, 0.0),
                g(0.0, 0.0, 1.0),
            ]
        };
        for k in 1..20 {
            let a = k as f64 / 20.0;
            let close = |f: f64, exact: f64, what: &str| {
                assert!((f - exact).abs() < 1e-14, "{what}, a = {a}: {f} vs {exact}");
            };
            // x + y + z < a: the corner tetrahedron at the origin, a^3 (one negative).
            let f = tet_negative_fraction(at(&|x, y, z| x + y + z - a));
            close(f, a.powi(3), "corner");
            // x + y < a: 6 ∫_0^a s (1 - s) ds = 3a^2 - 2a^3 (two negative).
            let f = tet_negative_fraction(at(&|x, y, _| x + y - a));
            close(f, 3.0 * a * a - 2.0 * a.powi(3), "wedge");
            // x < a: all but the corner at (1,0,0) of edge 1 - a (three negative).
            let f = tet_negative_fraction(at(&|x, _, _| x - a));
            close(f, 1.0 - (1.0 - a).powi(3), "slab");
            // x > a: that corner, (1 - a)^3.
            let f = tet_negative_fraction(at(&|x, _, _| a - x));
            close(f, (1.0 - a).powi(3), "corner at (1,0,0)");
        }
        // Symmetry d -> -d, permutations, scaling, and the independent form.
        let mut rng = Numbers(7);
        for _ in 0..2000 {
            let d = [(); 4].map(|_| 2.0 * rng.next() - 1.0);
            let f = tet_negative_fraction(d);
            assert!((0.0..=1.0).contains(&f));
            let g = tet_negative_fraction(d.map(|v| -v));
            assert!((f + g - 1.0).abs() < 1e-14, "{d:?}: {f} + {g} != 1");
            let p = tet_negative_fraction([d[2], d[0], d[3], d[1]]);
            assert!((f - p).abs() < 1e-14, "{d:?}: permutation {p} vs {f}");
            let s = tet_negative_fraction(d.map(|v| 1e-3 * v));
            assert!((f - s).abs() < 1e-13, "{d:?}: scaled {s} vs {f}");
            let mut sorted = d;
            sorted.sort_by(|a, b| a.partial_cmp(b).unwrap());
            let gap = sorted.windows(2).map(|w| w[1] - w[0]).fold(1.0, f64::min);
            if gap > 0.05 {
                let e = divided_difference_form(d);
                assert!((f - e).abs() < 1e-10, "{d:?}: {f} vs {e}");
            }
        }
        // Continuous as a vertex value crosses 0 (the case changes), and with equal values
        // (where the divided-difference form divides by zero).
        for base in [[-1.0, 0.5, 2.0], [-1.0, -0.5, 2.0], [-1.0, -0.5, -2.0]] {
            let f = |t: f64| tet_negative_fraction([base[0], base[1], base[2], t]);
            assert!((f(-1e-12) - f(1e-12)).abs() < 1e-10, "{base:?}");
            assert!((f(-1e-12) - f(0.0)).abs() < 1e-10, "{base:?}");
        }
        let a = tet_negative_fraction([-1.0, -1.0, 1.0, 1.0]);
        assert!((a - 0.5).abs() < 1e-15, "{a}");
        let b = tet_negative_fraction([-1.0, -1.0 - 1e-9, 1.0, 1.0 + 1e-9]);
        assert!((b - 0.5).abs() < 1e-8, "{b}");
    }

    /// The tetrahedra of every cell add up to the cell volume, on every element type and
    /// on periodic cells (seen from both sides of a periodic face).
    #[test]
    fn tet_decomposition_fills_the_cells() {
        let s = test_session();
        let far = Vec3::new(100.0, 100.0, 100.0);
        for (name, tol) in [
            ("hex_box_4.msh", 1e-13),
            ("tet_box_4.msh", 1e-13),
            ("mixed_box_4.msh", 1e-13),
            ("distorted_hex_box_4.msh", 1e-3),
        ] {
            let m = read(name, s.world());
            for c in 0..m.n_owned {
                let (solid, total) = cell_solid_volume(&m, c, &|p: &Vec3| (p - far).norm() - 1.0);
                assert_eq!(solid, 0.0);
                let rel = (total - m.cell_volume[c]).abs() / m.cell_volume[c];
                assert!(
                    rel < tol,
                    "{name}: cell {c}: {total} vs {}",
                    m.cell_volume[c]
                );
                // A sphere around the whole domain covers every cell exactly.
                let (solid, total) =
                    cell_solid_volume(&m, c, &|p: &Vec3| (p - far).norm() - 1000.0);
                assert_eq!(solid, total, "{name}: cell {c}");
            }
        }
        let pairs: Vec<_> = [("xmin", "xmax"), ("ymin", "ymax"), ("zmin", "zmax")]
            .iter()
            .map(|&(a, b)| crate::mesh::PeriodicPair::new(a, b))
            .collect();
        let m = Mesh::read_periodic(&path("periodic_box_4.msh"), s.world(), &pairs).unwrap();
        let index = CellIndex::new(&m);
        for c in 0..m.n_owned {
            let (_, total) = cell_solid_volume(&m, c, &|p: &Vec3| (p - far).norm() - 1.0);
            assert!(
                (total - m.cell_volume[c]).abs() < 1e-13,
                "periodic cell {c}"
            );
            let (lo, hi) = index.cell_box(c);
            let size = hi - lo;
            assert!(
                size.iter().all(|&e| (e - 0.25).abs() < 1e-12),
                "periodic cell {c}: box {lo} .. {hi}"
            );
        }
    }

    /// Solid volume of a sphere of radius 0.2 at the cube's centre against 4/3 pi R^3 on
    /// the hex and tet ladders N = 8, 16, 32: second order, and never above the exact
    /// volume (the interpolant of a convex distance lies above it).
    #[test]
    fn solid_volume_converges_second_order() {
        let s = test_session();
        let (x, r) = (Vec3::new(0.5, 0.5, 0.5), 0.2);
        let exact = 4.0 / 3.0 * PI * r * r * r;
        for geo in ["hex_box.geo", "tet_box.geo"] {
            let mut rows: Vec<(f64, f64)> = Vec::new(); // (h, relative error)
            for n in [8, 16, 32] {
                let Some(m) = gmsh_mesh(geo, n, s.world()) else {
                    return;
                };
                let index = CellIndex::new(&m);
                let mut vf = VoidFraction::new(&m);
                void_fraction(&m, &index, &[x], &[r], &mut vf).unwrap();
                let v = solid_volume(&m, &vf);
                assert!(v <= exact * (1.0 + 1e-12), "{geo} N = {n}: {v} > {exact}");
                let cells = m.sum_usize(m.n_owned);
                let h = (1.0 / cells as f64).cbrt();
                let err = (v - exact).abs() / exact;
                let order = rows
                    .last()
                    .map(|&(h0, e0)| (e0 / err).ln() / (h0 / h).ln())
                    .unwrap_or(f64::NAN);
                eprintln!(
                    "{geo} N = {n:2}: {cells:6} cells, h = {h:.4}, solid volume {v:.6e}, \
                     relative error {err:.3e}, order {order:.2}"
                );
                rows.push((h, err));
            }
            let orders: Vec<f64> = rows
                .windows(2)
                .map(|w| (w[0].1 / w[1].1).ln() / (w[0].0 / w[1].0).ln())
                .collect();
            if geo == "hex_box.geo" {
                assert!(orders.iter().all(|&p| p > 1.7), "{geo}: orders {orders:?}");
                // Absolute error of the finest level (1.6e-4 measured).
                let finest = rows[2].1 * exact;
                assert!(finest < 1e-3, "{geo}: finest absolute error {finest}");
                // The leading term: the interpolant of |x - c| exceeds it by about
                // h^2 / (12 R) on the surface, a relative volume error of about
                // (h / R)^2 / 4 (measured 0.19 (h / R)^2 on every level).
                for &(h, err) in &rows {
                    let bound = 0.25 * (h / r).powi(2);
                    assert!(err < bound, "{geo}: h = {h}: error {err} > {bound}");
                }
            } else {
                // Unstructured, not nested: the order of the whole ladder.
                let p = (rows[0].1 / rows[2].1).ln() / (rows[0].0 / rows[2].0).ln();
                assert!(p > 1.7, "{geo}: order {p} (levels {orders:?})");
                assert!(rows[2].1 < 1e-2, "{geo}: finest error {}", rows[2].1);
            }
        }
    }

    /// Moving a sphere in small steps through the mixed mesh (tets, hexes, prisms,
    /// pyramids) and a hex mesh: the solid volume of every cell changes by at most a
    /// bound proportional to the step (its surface area times the step), and cells go
    /// from empty to fully covered through intermediate values.
    #[test]
    fn solid_fraction_is_continuous_in_the_position() {
        let s = test_session();
        for name in ["mixed_box_4.msh", "hex_box_4.msh"] {
            let m = read(name, s.world());
            let index = CellIndex::new(&m);
            let mut vf = VoidFraction::new(&m);
            let area: Vec<f64> = (0..m.n_owned)
                .map(|c| m.faces_of(c).iter().map(|&f| m.face_area[f].norm()).sum())
                .collect();
            let r = 0.3;
            let step = 1e-3;
            let start = Vec3::new(-0.2, 0.45, 0.55);
            let dir = Vec3::new(1.0, 0.2, -0.1).normalize();
            let mut previous: Vec<f64> = vec![0.0; m.n_owned];
            let mut worst = 0.0f64; // largest change over its bound
            let (mut full, mut partial) = (vec![false; m.n_owned], vec![false; m.n_owned]);
            for k in 0..=1400 {
                let x = start + (k as f64 * step) * dir;
                void_fraction(&m, &index, &[x], &[r], &mut vf).unwrap();
                for c in 0..m.n_owned {
                    let v = vf.solid[c] * m.cell_volume[c];
                    if k > 0 {
                        let bound = area[c] * step;
                        worst = worst.max((v - previous[c]).abs() / bound);
                    }
                    previous[c] = v;
                    full[c] |= vf.solid[c] == 1.0;
                    partial[c] |= vf.solid[c] > 0.0 && vf.solid[c] < 1.0;
                }
            }
            eprintln!("{name}: largest change per step / (cell area x step) = {worst:.3}");
            assert!(worst <= 1.0, "{name}: jump of {worst} x (area x step)");
            let both = (0..m.n_owned).filter(|&c| full[c] && partial[c]).count();
            assert!(m.sum_usize(both) > 0, "{name}: no cell was swept through");
        }
    }

    /// The index returns only cells near the sphere, a second call resets the cells of
    /// the first, and the result equals a fresh computation.
    #[test]
    fn only_cells_near_particles_are_visited() {
        let s = test_session();
        let Some(m) = gmsh_mesh("hex_box.geo", 16, s.world()) else {
            return;
        };
        let index = CellIndex::new(&m);
        let mut vf = VoidFraction::new(&m);
        let r = 0.2;
        let inside_box = |x: Vec3| -> usize {
            let local = (0..m.n_owned)
                .filter(|&c| {
                    let d = m.cell_centre[c] - x;
                    d.iter().all(|v| v.abs() <= r)
                })
                .count();
            m.sum_usize(local)
        };
        let first = Vec3::new(0.3, 0.3, 0.3);
        void_fraction(&m, &index, &[first], &[r], &mut vf).unwrap();
        let visited = m.sum_usize(vf.cells_visited);
        let in_box = inside_box(first);
        let covered = m.sum_usize((0..m.n_owned).filter(|&c| vf.solid[c] > 0.0).count());
        eprintln!(
            "{} cells, {in_box} with centres in the sphere's box, {covered} covered, {visited} visited",
            m.n_global
        );
        assert!(
            covered <= visited && visited <= 3 * in_box,
            "{visited} visited"
        );
        assert_eq!(
            m.sum_usize(vf.touched().len()),
            covered,
            "touched list vs covered cells"
        );
        let before: Vec<usize> = (0..m.n_owned).filter(|&c| vf.solid[c] > 0.0).collect();

        let second = Vec3::new(0.7, 0.65, 0.7);
        void_fraction(&m, &index, &[second], &[r], &mut vf).unwrap();
        let mut fresh = VoidFraction::new(&m);
        void_fraction(&m, &index, &[second], &[r], &mut fresh).unwrap();
        assert_eq!(vf.eps, fresh.eps);
        assert_eq!(vf.solid, fresh.solid);
        assert_eq!(vf.owner_particle, fresh.owner_particle);
        let mut reset = 0;
        for &c in &before {
            if (m.cell_centre[c] - second).norm() > r + 0.1 {
                assert_eq!(vf.eps[c], 1.0, "cell {c} kept its old value");
                assert_eq!(vf.owner_particle[c], NO_PARTICLE);
                reset += 1;
            }
        }
        assert!(
            m.sum_usize(reset) > 100,
            "too few old cells checked: {reset}"
        );
        let visited = m.sum_usize(vf.cells_visited);
        assert!(visited <= 3 * inside_box(second), "{visited} visited");

        // No particle: nothing visited, everything reset.
        void_fraction(&m, &index, &[], &[], &mut vf).unwrap();
        assert_eq!(vf.cells_visited, 0);
        assert!(vf.eps.iter().all(|&e| e == 1.0));
        assert!(vf.solid.iter().all(|&e| e == 0.0));

        // cells_near agrees with a brute-force box test.
        let (lo, hi) = (Vec3::new(0.2, 0.4, 0.1), Vec3::new(0.5, 0.45, 0.9));
        let mut near = Vec::new();
        index.cells_near(lo, hi, &mut near);
        near.sort_unstable();
        let brute: Vec<usize> = (0..m.n_owned)
            .filter(|&c| {
                let (a, b) = index.cell_box(c);
                (0..3).all(|k| a[k] <= hi[k] && b[k] >= lo[k])
            })
            .collect();
        assert_eq!(near, brute);
    }

    /// Two overlapping spheres: the solid fraction is clamped at 1 (eps at 0, never
    /// negative) where both cover a cell, and each cell names the particle covering most
    /// of it.
    #[test]
    fn overlapping_particles_clamp_at_zero() {
        let s = test_session();
        for name in ["hex_box_4.msh", "mixed_box_4.msh"] {
            let m = read(name, s.world());
            let index = CellIndex::new(&m);
            let mut vf = VoidFraction::new(&m);
            let centres = [
                Vec3::new(0.45, 0.5, 0.5),
                Vec3::new(0.55, 0.5, 0.5),
                Vec3::new(0.1, 0.1, 0.1),
            ];
            let radii = [0.5, 0.5, 0.05];
            // The single-particle fractions, one particle at a time.
            let single: Vec<Vec<f64>> = (0..3)
                .map(|p| {
                    let (x, r) = (&centres[p..p + 1], &radii[p..p + 1]);
                    void_fraction(&m, &index, x, r, &mut vf).unwrap();
                    vf.solid.clone()
                })
                .collect();
            void_fraction(&m, &index, &centres, &radii, &mut vf).unwrap();
            let mut clamped = 0;
            for c in 0..m.n_owned {
                let (e, a) = (vf.eps[c], vf.solid[c]);
                assert!(
                    (0.0..=1.0).contains(&e) && (0.0..=1.0).contains(&a),
                    "{name}: {c}"
                );
                assert_eq!(e, 1.0 - a);
                let alone: Vec<f64> = single.iter().map(|s| s[c]).collect();
                let sum: f64 = alone.iter().sum();
                assert!((a - sum.min(1.0)).abs() < 1e-15, "{name}: cell {c}");
                if sum > 1.0 {
                    clamped += 1;
                }
                if alone[0] == 1.0 && alone[1] == 1.0 {
                    assert_eq!(e, 0.0);
                }
                let best = alone.iter().cloned().fold(0.0, f64::max);
                if best > 0.0 {
                    let p = vf.owner_particle[c] as usize;
                    assert_eq!(alone[p], best, "{name}: cell {c} owner {p} of {alone:?}");
                    assert!(alone[..p].iter().all(|&x| x < best), "ties go to the first");
                } else {
                    assert_eq!(vf.owner_particle[c], NO_PARTICLE);
                }
            }
            assert!(m.sum_usize(clamped) > 0, "{name}: no overlap clamped");
            let zero = (0..m.n_owned).filter(|&c| vf.eps[c] == 0.0).count();
            assert!(m.sum_usize(zero) > 0, "{name}: no cell fully covered");
        }
    }

    /// A periodic box gives the same fractions as the plain box with the same cells: the
    /// cells next to the periodic faces use their own side's vertices.
    #[test]
    fn periodic_cells_use_their_own_side() {
        let s = test_session();
        let pairs: Vec<_> = [("xmin", "xmax"), ("ymin", "ymax"), ("zmin", "zmax")]
            .iter()
            .map(|&(a, b)| crate::mesh::PeriodicPair::new(a, b))
            .collect();
        let periodic = Mesh::read_periodic(&path("periodic_box_4.msh"), s.world(), &pairs).unwrap();
        let plain = read("hex_box_4.msh", s.world());
        let (x, r) = (Vec3::new(0.1, 0.2, 0.95), 0.3);
        let moments = |m: &Mesh| -> [f64; 4] {
            let index = CellIndex::new(m);
            let mut vf = VoidFraction::new(m);
            void_fraction(m, &index, &[x], &[r], &mut vf).unwrap();
            let mut out = [0.0; 4];
            for c in 0..m.n_owned {
                let v = vf.solid[c] * m.cell_volume[c];
                out[0] += v;
                for k in 0..3 {
                    out[k + 1] += v * m.cell_centre[c][k];
                }
            }
            out.map(|v| m.sum(v))
        };
        let (a, b) = (moments(&periodic), moments(&plain));
        for k in 0..4 {
            assert!(
                (a[k] - b[k]).abs() < 1e-12,
                "moment {k}: {} vs {}",
                a[k],
                b[k]
            );
        }
        assert!(a[0] > 0.01, "the sphere covers little: {}", a[0]);
    }

    #[test]
    fn errors_name_the_particle() {
        let s = test_session();
        let m = read("hex_box_4.msh", s.world());
        let index = CellIndex::new(&m);
        let mut vf = VoidFraction::new(&m);
        let x = [Vec3::new(0.5, 0.5, 0.5); 3];
        void_fraction(&m, &index, &x, &[0.1, 0.2, 0.3], &mut vf).unwrap();
        let before = vf.solid.clone();
        let message = |r: Result<(), VoidFractionError>| r.unwrap_err().to_string();
        let e = message(void_fraction(&m, &index, &x, &[0.1, 0.2], &mut vf));
        assert!(e.contains("3 particle centres but 2 radii"), "{e}");
        let e = message(void_fraction(&m, &index, &x, &[0.1, -0.2, 0.3], &mut vf));
        assert!(e.contains("particle 1 has radius -2e-1"), "{e}");
        let e = message(void_fraction(
            &m,
            &index,
            &x,
            &[0.1, 0.2, f64::NAN],
            &mut vf,
        ));
        assert!(e.contains("particle 2 has radius NaN"), "{e}");
        let mut bad = x;
        bad[1].y = f64::INFINITY;
        let e = message(void_fraction(&m, &index, &bad, &[0.1, 0.2, 0.3], &mut vf));
        assert!(e.contains("particle 1 has a non-finite centre"), "{e}");
        assert_eq!(vf.solid, before, "an error changed the output");
        let other = read("tet_box_4.msh", s.world());
        let e = message(void_fraction(&other, &index, &x, &[0.1, 0.2, 0.3], &mut vf));
        assert!(e.contains("the cell index holds"), "{e}");
    }
}
