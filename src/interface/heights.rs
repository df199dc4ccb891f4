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

use std::cell::RefCell;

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
/// Cells on either side of the centre of a column.
const HALF_COLUMN: usize = 5;
/// Face layers around the cut cells in which columns are built: the curvature stencil's
/// two plus a column's half-length.
const BAND: usize = HALF_COLUMN + 2;

/// No aligned neighbour in a direction (not a column there).
const NONE: isize = -2;
/// An aligned boundary face in a direction.
const BOUNDARY: isize = -1;

/// Rays: direction $2d$ is $-\mathbf e_d$, $2d+1$ is $+\mathbf e_d$. Heights: combination $2d$
/// is liquid below along $d$, $2d+1$ liquid above.
const RAYS: usize = 6;
/// Values per ray in the column sums: $\sum\alpha L$, $\sum L$, $\alpha$ at the end,
/// complete, and $\cot\theta$ of the wall it ended at (NaN if it did not).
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
    /// Whether any owned cell anywhere has a column (else nothing is computed).
    pub any: bool,
    /// Buffers kept from one call of [`Heights::heights`] to the next.
    scratch: RefCell<Scratch>,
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
    /// The neighbours along the axes of every owned cell (collective).
    pub fn new(mesh: &Mesh, contact_slope: &[f64]) -> Heights {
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
        Heights {
            next,
            step,
            length,
            wall,
            any,
            scratch: RefCell::default(),
        }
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
                    let on_wall = w[4].is_finite();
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
    pub fn curvature(&self, c: usize, n: &Vec3, cols: &Columns) -> Option<f64> {
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| n[b].abs().total_cmp(&n[a].abs()));
        for &d in &order[..2] {
            if n[d].abs() < 0.3 * n.norm() {
                break;
            }
            // Normal out of the liquid along +e_d: liquid below.
            let combo = if n[d] > 0.0 { 2 * d } else { 2 * d + 1 };
            if let Some(k) = self.column_curvature(c, d, combo, cols, n) {
                return Some(k);
            }
        }
        None
    }

    fn column_curvature(
        &self,
        c: usize,
        d: usize,
        combo: usize,
        cols: &Columns,
        n: &Vec3,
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
        let ghost = |r: usize, h: f64, other: f64| {
            let (gap, cot) = self.wall[c][r];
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
        let lat = [(d + 1) % 3, (d + 2) % 3];
        let slopes = [-n[lat[0]] / n[d], -n[lat[1]] / n[d]];
        for (i, &t) in lat.iter().enumerate() {
            let other = slopes[1 - i];
            let mut sides = [(0.0, 0.0); 2];
            for (j, out) in sides.iter_mut().enumerate() {
                let r = 2 * t + j;
                *out = match self.next[c][r] {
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
                    if !(cot.is_finite() && cot != 0.0) {
                        return None;
                    }
                    let s2 = 1.0 / (cot * cot) - other * other;
                    if s2 <= 0.0 {
                        return None;
                    }
                    out.1 = h0 - below * out.0 * s2.sqrt() * cot.signum();
                }
                if out.1.is_nan() {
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
                if *v == f64::NEG_INFINITY {
                    // A dry corner: bilinear from its two sides.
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

/// First and second derivatives at the middle of three heights `hm`, `h0`, `hp` at
/// distances `a` before and `b` after it (centred differences when `a = b`).
fn three_point(a: f64, b: f64, hm: f64, h0: f64, hp: f64) -> (f64, f64) {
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
