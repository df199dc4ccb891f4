//! Height-function curvature (Cummins, Francois & Kothe 2005; Popinet 2009) where the
//! mesh is locally a stack of hexahedra or prisms aligned with the coordinate axes, the
//! curvature estimate that converges pointwise (second order in the spacing) on the
//! meshes gmsh's transfinite blocks produce; [`super::curvature`] falls back to its
//! neighbours' heights, then (box cells: under-resolved interface) the divergence of the
//! normal, then (tetrahedra, polyhedra) its paraboloid fit.
//!
//! **Columns.** For axis $d$ a cell's neighbour along $\pm\mathbf e_d$ is the cell across the
//! face whose unit normal is within `ALIGN` of $\pm\mathbf e_d$ and whose centre lies on the
//! axis through the cell's (lateral offset below `LATERAL` of the step). A column runs
//! from its centre cell up to `HALF_COLUMN` cells each way, stopping at the first full
//! cell on the liquid side and the first empty one on the other (or at a wall); its height
//! for liquid below (towards $-\mathbf e_d$) is
//! $$ h = \sum_{k<0}(\alpha_k-1)L_k + (\alpha_0-\tfrac12)L_0 + \sum_{k>0}\alpha_kL_k $$
//! relative to the centre (for liquid above, the mirror image), $L_k$ the cells' lengths
//! along $d$; it is the interface position exactly when the column's ends are full and
//! empty (within `END_TOLERANCE`), the only columns kept. The sums are gathered with
//! `HALF_COLUMN` one-cell shifts along each ray (each a one-layer halo exchange), so a
//! column may run across ranks and periodic faces (the shifts carry the
//! owner-to-neighbour vectors).
//!
//! **Curvature.** In a cut cell with the normal's largest component along $d$ (then its
//! second, if that fails) the heights of the $3\times3$ columns around it (one lateral shift
//! more, and one for the corners) give $h_x, h_y, h_{xx}, h_{yy}, h_{xy}$ by centred (on a
//! graded mesh, three-point) differences and
//! $$ \kappa = \mp\frac{h_{xx}(1+h_y^2) + h_{yy}(1+h_x^2) - 2h_{xy}h_xh_y}{(1+h_x^2+h_y^2)^{3/2}}, $$
//! positive for a drop.
//!
//! **Walls.** A lateral neighbour beyond a boundary face is a ghost column mirrored through
//! the face, its height set by the patch's contact angle $\theta$ (Afkhami & Bussmann
//! 2008): the interface meets the wall with $\hat{\mathbf n}\cdot\hat{\mathbf n}_w =
//! -\cos\theta$, i.e. a slope $\cot\theta\sqrt{1+h_o^2}$ towards the wall ($h_o$ the slope
//! along it); 90° (no angle given, slip and symmetry planes, the two faces of a 2D slab)
//! mirrors the column, so a slab's third axis is flat and the 2D formula follows. A
//! column may also stand on a wall (its liquid side ends there: the height is the
//! liquid's thickness); its dry neighbour past the contact line continues the interface
//! into the wall with $|\nabla h| = \tan\theta$.
//!
//! **Solids inside the mesh.** A resolved particle is no boundary: the columns run through
//! it (over the liquid fraction the particle's wetting continued inside it).
//! Where a lateral column of a cell whose interface point lies in the fluid crosses a
//! particle's sphere ([`Solid`]), its height is a ghost at the particle's contact angle,
//! as at a wall: the parabola along that axis through the opposite column and the cell's
//! own whose slope where it meets the sphere makes $\hat{\mathbf n}\cdot\mathbf m = \cos\theta$
//! with the sphere's normal $\mathbf m$ there ([`super::embedded`]); corners next to such a
//! ghost are bilinear from their sides. The cell next to the contact line then feels the
//! curvature of a wrong angle in its own pressure, as next to a wall, instead of only the
//! cells the particle's forcing holds.
//!
//! **Pinned contact lines.** A wall that pins the line imposes no angle but the line's
//! position: where the initial liquid met the wall (the initial level set's zero on the
//! wall plane, found once along each axis). The ghost beyond the wall of a column parallel
//! to it is $2x_\ell - h$, so that the interface meets the wall at the line $x_\ell$; the
//! dry neighbour of a column standing on the wall continues the interface straight down
//! to the line. A line that has moved feels the curvature that drives it back (the
//! restoring pressure of a displacement $\delta$ is of order $\sigma\delta/\Delta^2$), and
//! the angle is the drop's own: a cap on a pinned line relaxes to the spherical cap of its
//! volume on its contact radius (constant-contact-radius evaporation). (Continuing the
//! interface straight across the wall instead let an evaporating cap spread by 0.2 of its
//! radius; along the cut cell's normal, biased to 90° by the fraction's zero gradient at
//! the wall, it pulled the cap back towards 90° and receded.)

use std::cell::RefCell;

use super::embedded::{embedded_ghost, Solid};
use crate::expr::Expr;
use crate::mesh::{Mesh, Vec3};

/// Cosine above which a face normal is taken as a coordinate direction.
const ALIGN: f64 = 0.98;
/// Largest lateral offset of the next cell's centre, relative to the step along the axis.
const LATERAL: f64 = 0.05;
/// A column's ends must be full to $1-\epsilon$ and empty to $\epsilon$. With $10^{-4}$ the
/// transport's tails ($10^{-4}$–$10^{-3}$ a few cells off the interface) left 56–80 cut
/// cells of the 3D water drop (32³, near the diagonals, where the 3 × 3 columns reach
/// furthest) without heights in a third of the steps: their fallback curvature switching
/// in and out drove the unfiltered drop's currents to Ca 2e-3 by 0.3 ms. With $10^{-3}$
/// none is missing and Ca decays (1e-4 to 7e-6 by 1.2 ms); the height's error is at most
/// $\epsilon$ of a cell per end.
pub const END_TOLERANCE: f64 = 1e-3;
/// A column standing on a wall is dry (its height `-inf`: the contact line is past it)
/// below this much liquid per cell length.
const DRY_TOLERANCE: f64 = 1e-4;
/// The $\cot\theta$ of a wall that pins the contact line (no angle imposed).
pub const PINNED: f64 = f64::INFINITY;
/// A side height to be continued straight from the opposite side (a pinned line).
const EXTRAPOLATE: f64 = f64::INFINITY;
/// Cells on either side of the centre of a column.
const HALF_COLUMN: usize = 5;
/// Face layers around the cut cells in which columns are built: the curvature stencil's
/// two plus a column's half-length.
const BAND: usize = HALF_COLUMN + 2;
/// How far from a cell's centre its height-function curvature reads, in cells: a
/// column's end, one lateral step and a ghost's contact point beyond it.
pub const REACH: f64 = (HALF_COLUMN + 3) as f64;

/// No aligned neighbour in a direction (not a column there).
const NONE: isize = -2;
/// An aligned boundary face in a direction.
const BOUNDARY: isize = -1;

/// Rays: direction $2d$ is $-\mathbf e_d$, $2d+1$ is $+\mathbf e_d$. Heights: combination $2d$
/// is liquid below along $d$, $2d+1$ liquid above.
const RAYS: usize = 6;
/// Values per ray in the column sums: $\sum\alpha L$, $\sum L$, $\alpha$ at the end,
/// complete, and $\cot\theta$ of the wall it ended at (NaN if it did not, [`PINNED`] if
/// the wall pins the contact line).
const RAY_STATE: usize = 5;

/// The column heights of every local cell ([`Heights::heights`]).
pub struct Columns {
    /// Height per cell and combination, relative to the cell's centre along the axis (NaN:
    /// no column; `-inf`: a dry column standing on a wall).
    pub h: Vec<f64>,
    /// The heights of the six axis neighbours relative to this cell: `lateral[c*36 + 6*ray
    /// + combo]`.
    pub lateral: Vec<f64>,
    /// Per owned cell and combination: $\cot\theta$ of the wall the column's liquid side
    /// stands on (NaN if it ends in a full cell).
    pub foot: Vec<f64>,
    /// Which call of [`Heights::heights`] wrote it (see [`Heights::recycle`]).
    call: u64,
}

/// The column structure of one mesh (built once).
pub struct Heights {
    /// Aligned neighbour of every owned cell per ray (local index, `BOUNDARY` or `NONE`).
    next: Vec<[isize; RAYS]>,
    /// Owner-to-neighbour vector per ray (periodic translation included).
    step: Vec<[Vec3; RAYS]>,
    /// Length of every local cell along each axis (NaN where not a column cell).
    length: Vec<f64>,
    /// Per owned cell and `BOUNDARY` ray: the distance to the boundary face and the
    /// patch's $\cot\theta$ (contact angle; 0 for 90°).
    wall: Vec<[(f64, f64); RAYS]>,
    /// Per owned cell near a wall that pins the contact line: where the line stands.
    pins: Vec<Option<Pin>>,
    /// Whether any owned cell anywhere has a column (else nothing is computed).
    pub any: bool,
    /// Buffers kept from one call of [`Heights::heights`] to the next.
    scratch: RefCell<Scratch>,
}

/// Where a pinned contact line stands as seen from a cell: the offset of the wall from the
/// cell's centre along the wall's normal axis, and along each other axis the offset to
/// the line on the wall (NaN: none within a column's reach).
#[derive(Debug, Clone, Copy)]
struct Pin {
    axis: usize,
    wall: f64,
    line: [f64; 3],
}

/// The ray states and a returned [`Columns`] of the last call, with the cells they were
/// written in: only those are reset, instead of clearing (and on damBreak's fine mesh
/// allocating) 60 + 42 values for every cell each step (4.5 % of its loop).
#[derive(Default)]
struct Scratch {
    state: Vec<f64>,
    advanced: Vec<f64>,
    /// The band's owned cells and the ghosts of the last call.
    written: Vec<usize>,
    /// A [`Columns`] given back by [`Heights::recycle`], written in `written`.
    columns: Option<Columns>,
    /// Calls so far.
    calls: u64,
}

impl Heights {
    /// The neighbours along the axes of every owned cell; with a wall that pins the
    /// contact line ([`PINNED`]), where the line stands: where the initial level set
    /// `initial` is zero on the wall (collective). A pinning patch must be a plane normal
    /// to a coordinate axis.
    pub fn new(
        mesh: &Mesh,
        contact_slope: &[f64],
        initial: Option<&Expr>,
    ) -> Result<Heights, String> {
        let n_local = mesh.n_local();
        let mut wall = vec![[(0.0, 0.0); RAYS]; mesh.n_owned];
        let mut next = vec![[NONE; RAYS]; mesh.n_owned];
        let mut step = vec![[Vec3::zeros(); RAYS]; mesh.n_owned];
        let mut length = vec![f64::NAN; n_local * 3];
        let mut count = 0usize;
        for c in 0..mesh.n_owned {
            let mut face_pos = [f64::NAN; RAYS];
            for &f in mesh.faces_of(c) {
                let outward = if mesh.owner[f] == c { 1.0 } else { -1.0 };
                let s = outward * mesh.face_area[f];
                let n = s / s.norm();
                let Some(r) = (0..RAYS).find(|&r| n[r / 2] * sign(r) > ALIGN) else {
                    continue;
                };
                let d = r / 2;
                face_pos[r] = (mesh.face_centre[f] - mesh.cell_centre[c])[d];
                if f >= mesh.n_internal {
                    next[c][r] = BOUNDARY;
                    wall[c][r] = (face_pos[r].abs(), contact_slope[mesh.patch_of(f)]);
                    continue;
                }
                let q = if outward > 0.0 {
                    mesh.neighbour[f]
                } else {
                    mesh.owner[f]
                };
                let v = outward * mesh.delta[f];
                let along = v[d] * sign(r);
                let lateral = (v - v[d] * axis(d)).norm();
                if along > 0.0 && lateral <= LATERAL * along {
                    next[c][r] = q as isize;
                    step[c][r] = v;
                }
            }
            for d in 0..3 {
                let (lo, hi) = (face_pos[2 * d], face_pos[2 * d + 1]);
                if lo.is_finite() && hi.is_finite() {
                    length[c * 3 + d] = hi - lo;
                }
            }
            if next[c].iter().any(|&q| q >= 0) {
                count += 1;
            }
        }
        mesh.exchange(&mut length, 3);
        let any = mesh.sum_usize(count) > 0;
        let pins = if contact_slope.contains(&PINNED) {
            let initial = initial.ok_or("a pinned contact line needs the initial level set")?;
            pins(mesh, contact_slope, &length, initial)?
        } else {
            Vec::new()
        };
        Ok(Heights {
            next,
            step,
            length,
            wall,
            pins,
            any,
            scratch: RefCell::default(),
        })
    }

    /// The wall's offset and the pinned line's along axis `t` from owned cell `c`, if the
    /// cell sees a pinned line along `t`.
    fn pin(&self, c: usize, t: usize) -> Option<(f64, f64)> {
        let p = self.pins.get(c).copied().flatten()?;
        p.line[t].is_finite().then_some((p.wall, p.line[t]))
    }

    /// Whether owned cell `c` is a box of the column structure (faces aligned with all
    /// three axes): where its columns are incomplete the interface is under-resolved
    /// (a splash, a thin sheet), not the mesh unfit for heights.
    pub fn is_box(&self, c: usize) -> bool {
        (0..3).all(|d| self.length[c * 3 + d].is_finite())
    }

    /// The column heights of every local cell for the six combinations, and those of its
    /// six axis neighbours relative to it ([`Columns`]; collective).
    pub fn heights(&self, mesh: &Mesh, alpha: &[f64]) -> Columns {
        let n_local = mesh.n_local();
        let width = RAYS * 2 * RAY_STATE;
        // Only the owned cells within BAND face layers of a cut cell: the curvature reads
        // heights up to two cells from a cut cell (its 3 x 3 stencil's corners), each from
        // a column up to HALF_COLUMN cells long; a state read from outside the band is
        // wrong by at most one more cell per shift, which stops short of those two
        // layers. (On damBreak's fine mesh the sweep over every cell was 17 % of the loop.)
        let band = self.band(mesh, alpha);
        let mut scratch = self.scratch.borrow_mut();
        let Scratch {
            state,
            advanced,
            written,
            columns,
            calls,
        } = &mut *scratch;
        *calls += 1;
        // Every slot of the cells outside the band is zero in both buffers (their state
        // after zero steps is never read: a ray ends at them or is incomplete).
        if state.len() != n_local * width {
            *state = vec![0.0; n_local * width];
            *advanced = vec![0.0; n_local * width];
            written.clear();
            *columns = None;
        }
        let mut cols = columns.take().unwrap_or_else(|| Columns {
            h: vec![f64::NAN; n_local * RAYS],
            lateral: vec![f64::NAN; n_local * RAYS * RAYS],
            foot: vec![f64::NAN; mesh.n_owned * RAYS],
            call: 0,
        });
        for &c in written.iter() {
            state[c * width..(c + 1) * width].fill(0.0);
            advanced[c * width..(c + 1) * width].fill(0.0);
            cols.h[c * RAYS..(c + 1) * RAYS].fill(f64::NAN);
            cols.lateral[c * RAYS * RAYS..(c + 1) * RAYS * RAYS].fill(f64::NAN);
            if c < mesh.n_owned {
                cols.foot[c * RAYS..(c + 1) * RAYS].fill(f64::NAN);
            }
        }
        written.clear();
        written.extend(band.iter().copied().chain(mesh.n_owned..n_local));
        // Ray states (ray r, stopping at a full cell: 2r, at an empty one: 2r + 1) after
        // zero steps: nothing summed, the end is the cell itself.
        for c in band.iter().copied().chain(mesh.n_owned..n_local) {
            for r in 0..2 * RAYS {
                let k = c * width + r * RAY_STATE;
                state[k + 2] = alpha[c];
                state[k + 4] = f64::NAN;
                state[k + 3] = if self.length[c * 3 + r / 4].is_finite() {
                    1.0
                } else {
                    0.0
                };
            }
        }
        for _ in 0..HALF_COLUMN {
            for &c in &band {
                for r in 0..2 * RAYS {
                    let q = self.next[c][r / 2];
                    let k = c * width + r * RAY_STATE;
                    // (Every slot is written: the buffer holds the state of two shifts ago.)
                    advanced[k..k + RAY_STATE].fill(0.0);
                    if q == BOUNDARY {
                        // The column ends at the boundary: complete if this cell is
                        // pure (the end test below decides).
                        advanced[k..k + RAY_STATE].copy_from_slice(&state[k..k + RAY_STATE]);
                        advanced[k + 4] = self.wall[c][r / 2].1;
                        continue;
                    }
                    if q < 0 {
                        continue;
                    }
                    let q = q as usize;
                    let (aq, lq) = (alpha[q], self.length[q * 3 + r / 4]);
                    let kq = q * width + r * RAY_STATE;
                    let stop = if r % 2 == 0 {
                        aq >= 1.0 - END_TOLERANCE
                    } else {
                        aq <= END_TOLERANCE
                    };
                    if !lq.is_finite() {
                        continue;
                    }
                    if stop {
                        advanced[k..k + RAY_STATE].copy_from_slice(&[
                            aq * lq,
                            lq,
                            aq,
                            1.0,
                            f64::NAN,
                        ]);
                    } else if state[kq + 3] > 0.5 {
                        advanced[k] = aq * lq + state[kq];
                        advanced[k + 1] = lq + state[kq + 1];
                        advanced[k + 2] = state[kq + 2];
                        advanced[k + 3] = 1.0;
                        advanced[k + 4] = state[kq + 4];
                    } else {
                        advanced[k + 4] = f64::NAN;
                    }
                }
            }
            mesh.exchange(advanced, width);
            std::mem::swap(state, advanced);
        }
        let ray = |c: usize, r: usize, full: bool| {
            let k = c * width + (2 * r + usize::from(!full)) * RAY_STATE;
            &state[k..k + RAY_STATE]
        };
        let Columns {
            mut h,
            mut lateral,
            mut foot,
            ..
        } = cols;
        for &c in &band {
            for d in 0..3 {
                let l0 = self.length[c * 3 + d];
                if !l0.is_finite() {
                    continue;
                }
                let a0 = alpha[c] - 0.5;
                // Liquid below: full towards -e_d (or a wall: the liquid stands on it, the
                // height is its thickness), empty towards +e_d; liquid above: mirrored.
                for (combo, wet, dry) in [(2 * d, 2 * d, 2 * d + 1), (2 * d + 1, 2 * d + 1, 2 * d)]
                {
                    let (w, e) = (ray(c, wet, true), ray(c, dry, false));
                    let on_wall = !w[4].is_nan();
                    if !(w[3] > 0.5 && e[3] > 0.5 && e[2] <= END_TOLERANCE)
                        || !(w[2] >= 1.0 - END_TOLERANCE || on_wall)
                    {
                        continue;
                    }
                    let liquid = w[0] + (a0 + 0.5) * l0 + e[0];
                    let k = c * RAYS + combo;
                    if on_wall {
                        foot[k] = w[4];
                    }
                    h[k] = if on_wall && liquid < DRY_TOLERANCE * l0 {
                        f64::NEG_INFINITY
                    } else if combo % 2 == 0 {
                        (w[0] - w[1]) + a0 * l0 + e[0]
                    } else {
                        w[1] - w[0] - e[0] - a0 * l0
                    };
                }
            }
        }
        mesh.exchange(&mut h, RAYS);
        for &c in &band {
            for r in 0..RAYS {
                let q = self.next[c][r];
                if q < 0 {
                    continue;
                }
                let q = q as usize;
                for combo in 0..RAYS {
                    lateral[c * RAYS * RAYS + RAYS * r + combo] =
                        h[q * RAYS + combo] + self.step[c][r][combo / 2];
                }
            }
        }
        mesh.exchange(&mut lateral, RAYS * RAYS);
        Columns {
            h,
            lateral,
            foot,
            call: *calls,
        }
    }

    /// Gives back the output of [`Heights::heights`] so that the next call reuses its
    /// buffers (only that of the last call: an older one is dropped).
    pub fn recycle(&self, columns: Columns) {
        let mut scratch = self.scratch.borrow_mut();
        if columns.call == scratch.calls {
            scratch.columns = Some(columns);
        }
    }

    /// The owned cells within `BAND` face layers of a cut cell ($\epsilon < \alpha <
    /// 1-\epsilon$), in order (collective).
    fn band(&self, mesh: &Mesh, alpha: &[f64]) -> Vec<usize> {
        let eps = super::curvature::CUT_EPSILON;
        let cut: Vec<f64> = alpha
            .iter()
            .map(|&a| f64::from(u8::from(a > eps && a < 1.0 - eps)))
            .collect();
        let near = super::curvature::dilate(mesh, cut, BAND);
        (0..mesh.n_owned).filter(|&c| near[c] > 0.0).collect()
    }

    /// The height-function curvature of owned cell `c` with interface normal `n` (out of
    /// the liquid), from the output of [`Heights::heights`]; `None` where a needed column
    /// is missing.
    ///
    /// `solids` are the solids inside the mesh the interface meets at a contact angle
    /// (resolved particles; `at` is the cell's centre): a lateral column across one is a
    /// ghost at the angle ([`super::embedded`]).
    pub fn curvature(
        &self,
        c: usize,
        n: &Vec3,
        cols: &Columns,
        at: Vec3,
        solids: &[Solid],
    ) -> Option<f64> {
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| n[b].abs().total_cmp(&n[a].abs()));
        for &d in &order[..2] {
            if n[d].abs() < 0.3 * n.norm() {
                break;
            }
            // Normal out of the liquid along +e_d: liquid below.
            let combo = if n[d] > 0.0 { 2 * d } else { 2 * d + 1 };
            if let Some(k) = self.column_curvature(c, d, combo, cols, n, at, solids) {
                return Some(k);
            }
        }
        None
    }

    #[allow(clippy::too_many_arguments)]
    fn column_curvature(
        &self,
        c: usize,
        d: usize,
        combo: usize,
        cols: &Columns,
        n: &Vec3,
        at: Vec3,
        solids: &[Solid],
    ) -> Option<f64> {
        let lateral = &cols.lateral;
        let h0 = cols.h[c * RAYS + combo];
        if !h0.is_finite() {
            return None;
        }
        let side = |r: usize| lateral[c * RAYS * RAYS + RAYS * r + combo];
        // Liquid below (+1) or above (-1) along d.
        let below = if combo % 2 == 0 { 1.0 } else { -1.0 };
        // A ghost column beyond a wall, mirrored through its face: the interface meets
        // the wall at the contact angle (Afkhami & Bussmann 2008). With h_o the slope
        // along the wall (the other lateral axis), n . n_w = -cos(theta) gives the slope
        // towards the wall cot(theta) sqrt(1 + h_o^2); the ghost is h + 2 g times it for
        // a face g away.
        let lat = [(d + 1) % 3, (d + 2) % 3];
        let slopes = [-n[lat[0]] / n[d], -n[lat[1]] / n[d]];
        // A wall that pins the line gives no ghost (`EXTRAPOLATE`): the heights continue
        // straight from the other side.
        let ghost = |r: usize, h: f64, other: f64| {
            let (gap, cot) = self.wall[c][r];
            if cot == PINNED {
                return (2.0 * gap, EXTRAPOLATE);
            }
            (
                2.0 * gap,
                h + 2.0 * gap * below * cot * (1.0 + other * other).sqrt(),
            )
        };
        let deriv = |(a, b, hm, hp): (f64, f64, f64, f64)| three_point(a, b, hm, h0, hp);
        // Per lateral axis: (a, b, h-, h+), a and b the distances to the two sides. The
        // slopes along the axes in the ghosts come from the interface normal (the
        // heights' own first differences there, next to the contact line, feed their
        // noise back into the ghost and drive currents: measured Ca 0.2 against 6e-3 on a
        // 3D sessile drop).
        let mut axes = [(0.0, 0.0, 0.0, 0.0); 2];
        let mut embedded = [[false; 2]; 2];
        for (i, &t) in lat.iter().enumerate() {
            let other = slopes[1 - i];
            let mut sides = [(0.0, 0.0); 2];
            for (j, out) in sides.iter_mut().enumerate() {
                let r = 2 * t + j;
                *out = match self.next[c][r] {
                    // A wall that pins the line: the interface meets the wall where the
                    // line stands.
                    BOUNDARY if self.wall[c][r].1 == PINNED => (
                        2.0 * self.wall[c][r].0,
                        self.pin(c, d).map_or(EXTRAPOLATE, |(_, x)| 2.0 * x - h0),
                    ),
                    BOUNDARY => ghost(r, h0, other),
                    NONE => return None,
                    _ => (self.step[c][r][t].abs(), side(r)),
                };
                if out.1 == f64::NEG_INFINITY {
                    // A dry column beside one standing on a wall (the contact line
                    // between them): the interface continues into the wall at the
                    // contact angle, |grad h| = tan(theta), so the slope along this
                    // axis is sqrt(tan^2 - h_o^2) down.
                    let cot = cols.foot[c * RAYS + combo];
                    if cot == PINNED {
                        // Straight down to where the line stands on the wall (at least
                        // a quarter of the step away: a column past the line is pushed
                        // back).
                        out.1 = match self.pin(c, t) {
                            Some((wall, x)) if self.pins[c].is_some_and(|p| p.axis == d) => {
                                let ahead = (x * sign(r)).max(0.25 * out.0);
                                h0 + out.0 * (wall - h0) / ahead
                            }
                            _ => EXTRAPOLATE,
                        };
                        continue;
                    }
                    if !(cot.is_finite() && cot != 0.0) {
                        return None;
                    }
                    let s2 = 1.0 / (cot * cot) - other * other;
                    if s2 <= 0.0 {
                        return None;
                    }
                    out.1 = h0 - below * out.0 * s2.sqrt() * cot.signum();
                }
                if out.1.is_nan() && solids.is_empty() {
                    return None;
                }
            }
            // A pinned line: the heights continue straight (no curvature along the
            // axis in this cell) from the side that has a column.
            for j in 0..2 {
                if sides[j].1 == EXTRAPOLATE {
                    let (a, ha) = sides[1 - j];
                    if !ha.is_finite() {
                        return None;
                    }
                    sides[j].1 = h0 + (h0 - ha) * sides[j].0 / a;
                }
            }
            // A side across a solid inside the mesh: the ghost at its contact angle (the
            // cell's own interface point in the fluid).
            if !solids.is_empty() {
                let p0 = at + h0 * axis(d);
                if solids.iter().all(|s| s.distance(&p0) >= 0.0) {
                    let mut ghosts = sides;
                    for j in 0..2 {
                        let u = sign(2 * t + j) * axis(t);
                        let beyond = sides[j].1 - h0;
                        let (a, hm) = sides[1 - j];
                        for s in solids {
                            let g = embedded_ghost(
                                s,
                                p0,
                                u,
                                axis(d),
                                axis(lat[1 - i]),
                                sides[j].0,
                                beyond,
                                a,
                                hm - h0,
                                slopes[i] * sign(2 * t + j),
                                other,
                                below,
                            );
                            if let Some(g) = g {
                                ghosts[j].1 = h0 + g;
                                embedded[i][j] = true;
                            }
                        }
                    }
                    sides = ghosts;
                }
                if sides.iter().any(|s| s.1.is_nan()) {
                    return None;
                }
            }
            axes[i] = (sides[0].0, sides[1].0, sides[0].1, sides[1].1);
        }
        let (hx, hxx) = deriv(axes[0]);
        let (hy, hyy) = deriv(axes[1]);
        // Corners: the t1 sides' heights seen from the t2 sides (ghosts past walls).
        let (t1, t2) = (lat[0], lat[1]);
        let mut corner = [[0.0; 2]; 2];
        for (j, row) in corner.iter_mut().enumerate() {
            let r2 = 2 * t2 + j;
            for (i, v) in row.iter_mut().enumerate() {
                let r1 = 2 * t1 + i;
                *v = match (self.next[c][r2], self.next[c][r1]) {
                    (BOUNDARY, _) => {
                        ghost(r2, if i == 0 { axes[0].2 } else { axes[0].3 }, slopes[0]).1
                    }
                    (_, BOUNDARY) => ghost(r1, side(r2), slopes[1]).1,
                    (q, _) => {
                        lateral[q as usize * RAYS * RAYS + RAYS * r1 + combo] + self.step[c][r2][d]
                    }
                };
                // (Or one beside a side across a solid, or inside the solid.)
                let solid = embedded[0][i] || embedded[1][j] || (v.is_nan() && !solids.is_empty());
                if *v == f64::NEG_INFINITY || *v == EXTRAPOLATE || solid {
                    // A dry corner, or one past a wall that pins the line: bilinear from
                    // its two sides.
                    let s1 = if i == 0 { axes[0].2 } else { axes[0].3 };
                    let s2 = if j == 0 { axes[1].2 } else { axes[1].3 };
                    *v = s1 + s2 - h0;
                }
                if v.is_nan() {
                    return None;
                }
            }
        }
        let (x, y) = (axes[0], axes[1]);
        let hxy = (corner[1][1] - corner[1][0] - corner[0][1] + corner[0][0])
            / ((x.0 + x.1) * (y.0 + y.1));
        let sign = if combo % 2 == 0 { -1.0 } else { 1.0 };
        let num = hxx * (1.0 + hy * hy) + hyy * (1.0 + hx * hx) - 2.0 * hxy * hx * hy;
        Some(sign * num / (1.0 + hx * hx + hy * hy).powf(1.5))
    }
}

/// The pinned lines' positions seen from every owned cell within [`BAND`] cells of a wall
/// whose patch pins the line (collective): each such patch a plane normal to an axis
/// (else an error naming it), the line where the level set `initial` changes sign on it,
/// searched along each axis of the plane within `HALF_COLUMN + 1` cell lengths (the
/// nearest sign change, to 1e-12 of a cell by bisection).
fn pins(
    mesh: &Mesh,
    contact_slope: &[f64],
    length: &[f64],
    initial: &Expr,
) -> Result<Vec<Option<Pin>>, String> {
    let mut planes = Vec::new();
    for (p, patch) in mesh.patches.iter().enumerate() {
        if contact_slope[p] != PINNED {
            continue;
        }
        // The patch's extent along each axis (over all ranks): a plane is flat along one.
        let faces = patch.start..patch.start + patch.len;
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for f in faces.clone() {
            for k in 0..3 {
                lo[k] = lo[k].min(mesh.face_centre[f][k]);
                hi[k] = hi[k].max(mesh.face_centre[f][k]);
            }
        }
        let (lo, hi) = (lo.map(|x| -mesh.max(-x)), hi.map(|x| mesh.max(x)));
        let size = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
        // Flat along k, and every face's normal along k (a one-cell slab's side walls are
        // flat along the slab's thin axis too).
        let plane = |k: usize| {
            let aligned = faces.clone().all(|f| {
                let n = mesh.face_area[f];
                n[k].abs() > ALIGN * n.norm()
            });
            hi[k] - lo[k] <= 1e-9 * size && mesh.max(f64::from(u8::from(!aligned))) == 0.0
        };
        let Some(k) = (0..3).find(|&k| plane(k)) else {
            return Err(format!(
                "boundary.{}.contact_angle = \"pinned\": the patch is not a plane normal to \
                 x, y or z (a pinned line's position is found on such a plane)",
                patch.name
            ));
        };
        planes.push((k, 0.5 * (lo[k] + hi[k])));
    }
    let mut out = vec![None; mesh.n_owned];
    for (c, pin) in out.iter_mut().enumerate() {
        let x = mesh.cell_centre[c];
        for &(k, at) in &planes {
            let lk = length[c * 3 + k];
            let wall = at - x[k];
            if !lk.is_finite() || wall.abs() > BAND as f64 * lk {
                continue;
            }
            let mut p = x;
            p[k] = at;
            let mut line = [f64::NAN; 3];
            for (t, l) in line.iter_mut().enumerate() {
                let lt = length[c * 3 + t];
                if t != k && lt.is_finite() {
                    *l = sign_change(&|s| initial.eval(&(p + s * axis(t)), 0.0), lt);
                }
            }
            if pin.is_none_or(|q: Pin| wall.abs() < q.wall.abs()) {
                *pin = Some(Pin {
                    axis: k,
                    wall,
                    line,
                });
            }
        }
    }
    Ok(out)
}

/// The nearest zero of `f` within `HALF_COLUMN + 1` steps of `step` on either side of 0
/// (NaN if `f` keeps its sign there), by quarter-step scanning and bisection.
fn sign_change(f: &dyn Fn(f64) -> f64, step: f64) -> f64 {
    let f0 = f(0.0);
    if f0 == 0.0 {
        return 0.0;
    }
    let h = 0.25 * step;
    let n = 4 * (HALF_COLUMN + 1);
    for i in 1..=n {
        for dir in [1.0, -1.0] {
            let (a, b) = (dir * (i - 1) as f64 * h, dir * i as f64 * h);
            let (fa, fb) = (if i == 1 { f0 } else { f(a) }, f(b));
            if fa * fb <= 0.0 {
                let (mut a, mut b, mut fa) = (a, b, fa);
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    let fm = f(m);
                    if fa * fm <= 0.0 {
                        b = m;
                    } else {
                        (a, fa) = (m, fm);
                    }
                    if (b - a).abs() < 1e-12 * step {
                        break;
                    }
                }
                return 0.5 * (a + b);
            }
        }
    }
    f64::NAN
}

/// First and second derivatives at the middle of three heights `hm`, `h0`, `hp` at
/// distances `a` before and `b` after it (centred differences when `a = b`).
pub(super) fn three_point(a: f64, b: f64, hm: f64, h0: f64, hp: f64) -> (f64, f64) {
    let (up, down) = (hp - h0, h0 - hm);
    let den = a * b * (a + b);
    (
        (a * a * up + b * b * down) / den,
        2.0 * (a * up - b * down) / den,
    )
}

/// The sign of ray `r`'s direction.
fn sign(r: usize) -> f64 {
    if r % 2 == 0 {
        -1.0
    } else {
        1.0
    }
}

fn axis(d: usize) -> Vec3 {
    let mut e = Vec3::zeros();
    e[d] = 1.0;
    e
}

impl Heights {
    /// The interface's farthest point from a wall along axis `d` (`sign` +1: the largest
    /// coordinate, liquid below it; -1: the smallest), from the column heights of the cut
    /// cells, each moved to the vertex of the parabola through its lateral neighbours'
    /// heights when that lies within them (collective; -inf where no column exists).
    pub fn apex(&self, mesh: &Mesh, alpha: &[f64], d: usize, sign: f64) -> f64 {
        let columns = self.heights(mesh, alpha);
        let (h, lateral) = (&columns.h, &columns.lateral);
        let combo = if sign > 0.0 { 2 * d } else { 2 * d + 1 };
        let mut best = f64::NEG_INFINITY;
        for c in 0..mesh.n_owned {
            let a = alpha[c];
            let h0 = h[c * RAYS + combo];
            if !(a > 1e-6 && a < 1.0 - 1e-6 && h0.is_finite()) {
                continue;
            }
            let mut top = mesh.cell_centre[c][d] + h0;
            for t in [(d + 1) % 3, (d + 2) % 3] {
                let (lo, hi) = (2 * t, 2 * t + 1);
                if self.next[c][lo] < 0 || self.next[c][hi] < 0 {
                    continue;
                }
                let (hm, hp) = (
                    lateral[c * RAYS * RAYS + RAYS * lo + combo],
                    lateral[c * RAYS * RAYS + RAYS * hi + combo],
                );
                if !(hm.is_finite() && hp.is_finite()) {
                    continue;
                }
                let (a, b) = (self.step[c][lo][t].abs(), self.step[c][hi][t].abs());
                let (h1, h2) = three_point(a, b, hm, h0, hp);
                if sign * h2 < 0.0 && (h1 / h2).abs() <= a.max(b) {
                    top -= h1 * h1 / (2.0 * h2);
                }
            }
            best = best.max(sign * top);
        }
        self.recycle(columns);
        mesh.max(best)
    }
}
