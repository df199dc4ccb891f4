//! Implicit direct forcing of the particles' rigid motion inside the flow step.
//!
//! Paper section 3.2 computes the intermediate velocity ignoring the particles and then
//! imposes the particle velocity and projects (Eqs. 42–45). On its own that is leaky:
//! the flow step's pressure equation does not see the particles, so every step the
//! projection hands part of the imposed jump back to the fluid inside the particle (for
//! a uniform jump two thirds stay, one third leaks), and the fluid slips through the
//! particle by about $\Delta t$ times the viscous acceleration at its surface. Measured in
//! Stokes flow through a simple cubic array of spheres (Zick & Homsy 1982, c = 0.027,
//! 6 cells per diameter): the superficial velocity came out 10× too large at
//! $\nu\Delta t/R^2 = 1.4$ and 33 % too large at 0.03 (see the `zick-homsy` validation).
//!
//! Here the flow step itself carries a stiff implicit momentum source
//! $-\chi(\mathbf u - \mathbf u_t)$ (see [`crate::flow::BodyForcing`]) in two kinds of
//! cells of each particle $i$ (centre $\mathbf X_i$, radius $R_i$, distance
//! $d_c = |\mathbf x_c - \mathbf X_i|$ of the cell centre):
//! - solid cells ($d_c < R_i$): $\mathbf u_t = \mathbf U_i + \boldsymbol\omega_i \times
//!   (\mathbf x_c - \mathbf X_i)$;
//! - interface cells ($d_c \ge R_i$ with a solid face neighbour): the velocity
//!   reconstructed linearly between the surface and the fluid neighbours farther out
//!   (Fadlun et al. 2000; Mohd-Yusof 1997):
//!   $\mathbf u_t = \sum_n w_n\left[\mathbf U_b + (\mathbf u_n - \mathbf U_b)\frac{d_c -
//!   R_i}{d_n - R_i}\right]$ with face-area weights $w_n$ ($\sum w_n = 1$) and $\mathbf
//!   U_b$ the rigid velocity at the cell's surface point. The neighbour velocities enter
//!   the matrix implicitly (off-diagonal coefficients), so the reconstruction holds at
//!   convergence of the momentum solve, not one iteration behind.
//!
//! With $\chi = 10^3\rho/\Delta t$ the pressure equation (through $1/A$) sees the forced
//! cells as nearly rigid. The paper's correction (Eqs. 42–45) then runs on the same
//! targets and only removes the small remainder.
//!
//! **Retraction.** Forced at the nominal radius, the surface acts as if it sat about
//! 0.15 cell sizes outside it: Stokes flow through Zick & Homsy's array came out 13.0 /
//! 4.9 / 3.5 % slow at 6 / 8.9 / 11.9 cells per diameter, the Stokes drag case 4 % slow
//! against a body-fitted solution in the same box, the same few per cent at every Re —
//! an error of the effective radius, falling like $h$. As Breugem (2012, J. Comput.
//! Phys. 231:4469) does for his immersed boundary, the forced surface is retracted into
//! the particle by $r_d$ local cell sizes: $R_i$ above is replaced by $R_i - r_d
//! V_c^{1/3}$ ($V_c$ the volume of the cell being classified) in the classification and
//! the reconstruction. The particle's volume, void fraction, buoyancy, contacts and the
//! ω × r of the rigid velocity keep $R_i$. $r_d$ = 0.1 ([`DEFAULT_RETRACTION`]) was chosen
//! on Zick & Homsy's array from 0, 0.1, 0.15, 0.2, 0.3 (errors at 4.5 / 6 / 8.9 / 11.9
//! cells per diameter: 0.1 gives +2.3 / −0.1 / −2.2 / −0.3 %, 0.15 +5.2 / +1.9 / +3.5 /
//! +0.8 %, 0.2 +8 / +3.9 / +5.1 / +2.0 %) and checked on the drag cases, which were not
//! used to choose it (`meniscus validate drag`). `[coupling] retraction` sets it per case.
//!
//! **The contact line.** In a free-surface flow, interface cells (`free_fluid`) are left
//! free as well where the interface crosses them (liquid fraction strictly between
//! $\epsilon$ and $1-\epsilon$, [`super::CONTACT_LINE_EPSILON`]) within a cell of the
//! waterline around the particle ([`super::immersion`]), and where they hold the other
//! phase than the particle's surroundings at their height (more than half a cell off
//! that waterline). Forced, they carried their fluid with the particle: a sphere moving
//! through the interface dragged a one-cell collar or coat of the other phase along (a
//! sphere of 500 kg/m³ released 0.25 R above its floating equilibrium, 8 cells per
//! diameter, settled 2.3 % of its diameter too high, held up by the collar of air
//! dragged below the waterline). A trace of the other phase away from the waterline
//! stays forced: freed, such cells left a sphere that had settled into a heavier liquid
//! smaller than it is, 18 % too fast until the trace had gone. No-slip is relaxed over
//! one cell at the contact line: the slip a moving contact line needs.
//!
//! The force on the particles is Eq. 16 summed over their forced cells, with the
//! hydrostatic pressure put back as the exact buoyancy of the represented volume (see
//! [`super::resolved::forced_cell_forces`]). A momentum-exchange force
//! $\sum\chi V(\mathbf u - \mathbf u_t)$ was tried first and dropped: with the stiff
//! $\chi$ it amplifies the corrector's remainder and made a settling sphere oscillate with
//! growing amplitude (an apparent added mass of 15 $\rho V$).

use crate::flow::BodyForcing;
use crate::mesh::{Mesh, Vec3};

/// Default `[coupling] retraction`, defined with the case schema; chosen on Zick &
/// Homsy's array (module doc above).
pub use crate::case::DEFAULT_RETRACTION;

/// Stiffness $\chi\Delta t/\rho$ of the forcing.
pub const STIFFNESS: f64 = 1e3;

/// The particle index of a fixed body's forced cell ([`Forcing::add_fixed`]).
pub const FIXED: u32 = u32::MAX;

/// Which particle forces each cell (buffers reused from step to step); the forcing
/// itself lives in the flow ([`crate::flow::Flow::body_forcing`]).
#[derive(Debug, Default)]
pub struct Forcing {
    /// Particle of each forced cell.
    pub particle: Vec<u32>,
    /// Marker of the cells already classified (local cells).
    mark: Vec<u8>,
    /// Retraction $r_d$ of the forced surface, in cell sizes (`[coupling] retraction`).
    pub retraction: f64,
}

/// Interface cells closer than this many cell sizes to another particle's surface are
/// left unforced.
pub const GAP_CELLS: f64 = 2.0;

/// For every particle, the others whose surface comes within a few cell sizes of its own
/// (sort and sweep along x; the margin is 2 [`GAP_CELLS`] of the largest candidate cell,
/// so that the per-cell test against [`GAP_CELLS`] of the cell's own size never misses
/// a pair).
fn near_pairs(candidates: &[usize], mesh: &Mesh, x: &[Vec3], radius: &[f64]) -> Vec<Vec<usize>> {
    let n = x.len();
    let mut near = vec![Vec::new(); n];
    if n < 2 {
        return near;
    }
    let h = candidates
        .iter()
        .map(|&c| mesh.cell_volume[c].cbrt())
        .fold(0.0, f64::max);
    let margin = 2.0 * GAP_CELLS * h;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| (x[a].x - radius[a]).total_cmp(&(x[b].x - radius[b])));
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            if x[j].x - radius[j] > x[i].x + radius[i] + margin {
                break;
            }
            if (x[i] - x[j]).norm() - radius[i] - radius[j] < margin {
                near[i].push(j);
                near[j].push(i);
            }
        }
    }
    near
}

/// Distance of `x` from the surface of the sphere (`centre`, `radius`); negative inside.
fn signed_gap(x: &Vec3, centre: &Vec3, radius: f64) -> f64 {
    (x - centre).norm() - radius
}

/// The cell across interior face `f` from cell `c`, and its centre seen from `c`
/// (periodic faces carry their translation in `delta`).
fn across(mesh: &Mesh, c: usize, f: usize) -> (usize, Vec3) {
    if mesh.owner[f] == c {
        (mesh.neighbour[f], mesh.cell_centre[c] + mesh.delta[f])
    } else {
        (mesh.owner[f], mesh.cell_centre[c] - mesh.delta[f])
    }
}

impl Forcing {
    /// No cells yet; the forced surface retracted by `retraction` cell sizes.
    pub fn new(retraction: f64) -> Forcing {
        Forcing {
            retraction,
            ..Forcing::default()
        }
    }

    /// Classifies the cells around every particle and writes the flow's forcing `b` for
    /// a step of `dt`. `candidates` are the owned cells near the particles (the void
    /// fraction's touched cells); `owner_of(c)` is the particle covering most of cell
    /// `c`, if any.
    #[allow(clippy::too_many_arguments)]
    pub fn build(
        &mut self,
        b: &mut BodyForcing,
        mesh: &Mesh,
        candidates: &[usize],
        owner_of: &dyn Fn(usize) -> Option<usize>,
        x: &[Vec3],
        v: &[Vec3],
        w: &[Vec3],
        radius: &[f64],
        rho: &dyn Fn(usize) -> f64,
        free_fluid: &dyn Fn(usize, usize) -> bool,
        dt: f64,
    ) {
        b.cells.clear();
        b.chi.clear();
        b.target.clear();
        b.stencil_start.clear();
        b.stencil_face.clear();
        b.stencil_coeff.clear();
        self.particle.clear();
        if self.mark.len() != mesh.n_local() {
            self.mark = vec![0; mesh.n_local()];
        }
        // The stiffness of each cell: its own density (a mixture's, in a two-phase flow).
        let chi = |c: usize| STIFFNESS * rho(c) / dt;
        // The forced surface of particle i as seen from cell c (module doc).
        let retraction = self.retraction;
        let reff = |i: usize, c: usize| radius[i] - retraction * mesh.cell_volume[c].cbrt();
        let rigid = |i: usize, at: &Vec3| v[i] + w[i].cross(&(at - x[i]));
        // Solid cells first (marked 1), then their neighbours outside (marked 2). Left
        // free (marked 3): cells on the domain boundary, solid cells beside a solid cell
        // of another particle and interface cells near another particle (below). There the rigid motion is incompatible with
        // continuity (a sphere resting on a wall, two in contact: the forced cells would
        // have to move into the wall or into each other), and the pressure that the
        // projection needs to override the stiff forcing made the force on the particles
        // explode (velocities ×10 per step in the resting test).
        let on_boundary = |c: usize| mesh.faces_of(c).iter().any(|&f| f >= mesh.n_internal);
        // Interface cells within two cells of another particle's surface are left free
        // too: in a gap of a few cells the interface bands of the two particles would meet
        // and hold all the fluid between them rigid, and as the particles approach that
        // fluid must leave through forced cells — the pressure that takes made the pair of
        // DKT spheres fly apart at 1 m/s when they came within a cell of each other. This
        // keeps at least one free cell across any gap (geometric, so partition-blind).
        let near = near_pairs(candidates, mesh, x, radius);
        let near_other = |i: usize, at: &Vec3, c: usize| {
            let h = mesh.cell_volume[c].cbrt();
            near[i]
                .iter()
                .any(|&j| signed_gap(at, &x[j], radius[j]) < GAP_CELLS * h)
        };
        let mut solid = Vec::new();
        let mut free = Vec::new();
        for &c in candidates {
            let Some(i) = owner_of(c) else { continue };
            if signed_gap(&mesh.cell_centre[c], &x[i], reff(i, c)) >= 0.0 || self.mark[c] != 0 {
                continue;
            }
            let contested = mesh.faces_of(c).iter().any(|&f| {
                f < mesh.n_internal && {
                    let (n, xn) = across(mesh, c, f);
                    owner_of(n).is_some_and(|j| j != i && signed_gap(&xn, &x[j], reff(j, n)) < 0.0)
                }
            });
            if contested || on_boundary(c) {
                self.mark[c] = 3;
                free.push(c);
            } else {
                self.mark[c] = 1;
                solid.push((c, i));
            }
        }
        for &(c, i) in &solid {
            b.stencil_start.push(b.stencil_face.len());
            b.cells.push(c);
            b.chi.push(chi(c));
            b.target.push(rigid(i, &mesh.cell_centre[c]));
            self.particle.push(i as u32);
        }
        for &(c, i) in &solid {
            for &f in mesh.faces_of(c) {
                if f >= mesh.n_internal {
                    continue;
                }
                let (n, xn) = across(mesh, c, f);
                if n >= mesh.n_owned
                    || self.mark[n] != 0
                    || signed_gap(&xn, &x[i], reff(i, n)) < 0.0
                    || on_boundary(n)
                {
                    continue;
                }
                if near_other(i, &xn, n) || free_fluid(i, n) {
                    self.mark[n] = 3;
                    free.push(n);
                    continue;
                }
                self.mark[n] = 2;
                let shift = xn - mesh.cell_centre[n];
                self.interface_cell(b, mesh, n, shift, i, x, reff(i, n), chi(n), &rigid);
            }
        }
        // Owned cells beside a solid ghost cell (a solid cell of another rank), found
        // from the partition faces, so that an interface cell with no solid fraction of
        // its own is classified the same whatever the partition. (Partition faces ×
        // particles: fine for the tens to thousands of resolved particles.)
        for f in 0..mesh.n_internal {
            let (o, q) = (mesh.owner[f], mesh.neighbour[f]);
            let n = if o < mesh.n_owned && q >= mesh.n_owned {
                o
            } else if q < mesh.n_owned && o >= mesh.n_owned {
                q
            } else {
                continue;
            };
            if self.mark[n] != 0 || on_boundary(n) {
                continue;
            }
            let (_, ghost_at) = across(mesh, n, f);
            if let Some(i) = (0..x.len()).find(|&i| {
                let r = reff(i, n);
                signed_gap(&ghost_at, &x[i], r) < 0.0
                    && signed_gap(&mesh.cell_centre[n], &x[i], r) >= 0.0
            }) {
                if near_other(i, &mesh.cell_centre[n], n) || free_fluid(i, n) {
                    self.mark[n] = 3;
                    free.push(n);
                    continue;
                }
                self.mark[n] = 2;
                self.interface_cell(b, mesh, n, Vec3::zeros(), i, x, reff(i, n), chi(n), &rigid);
            }
        }
        for &c in b.cells.iter().chain(&free) {
            self.mark[c] = 0;
        }
        b.stencil_start.push(b.stencil_face.len());
    }

    /// Adds interface cell `c` of particle `i` to `b`; `shift` maps `c`'s own centre into
    /// the frame of the particle (zero except across periodic faces).
    #[allow(clippy::too_many_arguments)]
    fn interface_cell(
        &mut self,
        b: &mut BodyForcing,
        mesh: &Mesh,
        c: usize,
        shift: Vec3,
        i: usize,
        x: &[Vec3],
        radius: f64,
        chi: f64,
        rigid: &dyn Fn(usize, &Vec3) -> Vec3,
    ) {
        let xc = mesh.cell_centre[c] + shift;
        let gap_c = signed_gap(&xc, &x[i], radius).max(0.0);
        let normal = (xc - x[i]).normalize();
        let ub = rigid(i, &(x[i] + radius * normal));
        b.stencil_start.push(b.stencil_face.len());
        let first = b.stencil_face.len();
        let mut wsum = 0.0;
        for &f in mesh.faces_of(c) {
            if f >= mesh.n_internal {
                continue;
            }
            let (_, xn) = across(mesh, c, f);
            let gap_n = signed_gap(&(xn + shift), &x[i], radius);
            // Only neighbours clearly farther out carry the profile.
            if gap_n <= gap_c + 0.25 * mesh.delta[f].norm() {
                continue;
            }
            let a = mesh.face_area[f].norm();
            b.stencil_face.push(f);
            b.stencil_coeff.push(a * gap_c / gap_n);
            wsum += a;
        }
        let mut s_total = 0.0;
        if wsum > 0.0 {
            for s in &mut b.stencil_coeff[first..] {
                *s /= wsum;
                s_total += *s;
            }
        }
        b.cells.push(c);
        b.chi.push(chi);
        b.target.push((1.0 - s_total) * ub);
        self.particle.push(i as u32);
    }

    /// Adds the owned `cells` inside a fixed body to `b` (after [`build`](Self::build)),
    /// held at rest with the stiffness of a particle's solid cells; their particle is
    /// [`FIXED`]. Cells a particle forces already are left to it.
    pub fn add_fixed(
        &mut self,
        b: &mut BodyForcing,
        cells: &[usize],
        rho: &dyn Fn(usize) -> f64,
        dt: f64,
    ) {
        if cells.is_empty() {
            return;
        }
        for &c in &b.cells {
            self.mark[c] = 1;
        }
        let sentinel = b.stencil_start.pop().unwrap_or(b.stencil_face.len());
        for &c in cells {
            if self.mark[c] != 0 {
                continue;
            }
            b.stencil_start.push(sentinel);
            b.cells.push(c);
            b.chi.push(STIFFNESS * rho(c) / dt);
            b.target.push(Vec3::zeros());
            self.particle.push(FIXED);
        }
        b.stencil_start.push(sentinel);
        for &c in &b.cells {
            self.mark[c] = 0;
        }
    }

    /// Volume of each particle's forced region on this rank (`n` particles; sum over the
    /// ranks for the whole).
    pub fn forced_volume(&self, b: &BodyForcing, mesh: &Mesh, n: usize) -> Vec<f64> {
        let mut v = vec![0.0; n];
        for (k, &c) in b.cells.iter().enumerate() {
            if self.particle[k] != FIXED {
                v[self.particle[k] as usize] += mesh.cell_volume[c];
            }
        }
        v
    }

    /// (cell, particle, target velocity) of every forced cell of `b` with the neighbour
    /// velocities `u` (for the correction step and the force; a fixed body's cells have
    /// the particle [`FIXED`]).
    pub fn targets(&self, b: &BodyForcing, mesh: &Mesh, u: &[Vec3]) -> Vec<(usize, u32, Vec3)> {
        b.cells
            .iter()
            .enumerate()
            .map(|(k, &c)| {
                let t = (b.stencil_start[k]..b.stencil_start[k + 1]).fold(b.target[k], |t, j| {
                    let (n, _) = across(mesh, c, b.stencil_face[j]);
                    t + b.stencil_coeff[j] * u[n]
                });
                (c, self.particle[k], t)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coupling::void_fraction::tests::gmsh_mesh;
    use crate::coupling::void_fraction::{void_fraction, CellIndex, VoidFraction};
    use crate::linalg::test_session;

    /// Goal: the retraction moves the forced surface: with `retraction` r the solid
    /// (rigidly forced) cells are exactly the cells whose centre lies within R - r h of
    /// the centre, and every other forced cell is a face neighbour of one of them.
    #[test]
    fn retraction_moves_the_forced_surface_inward() {
        let s = test_session();
        let Some(m) = gmsh_mesh("hex_box.geo", 16, s.world()) else {
            return;
        };
        let (x, r) = (Vec3::new(0.513, 0.507, 0.496), 0.2);
        let mut vf = VoidFraction::new(&m);
        void_fraction(&m, &CellIndex::new(&m), &[x], &[r], &mut vf).unwrap();
        let owner = |c: usize| (vf.owner_particle[c] != u32::MAX).then_some(0);
        let h = 1.0 / 16.0;
        let dist = |c: usize| (m.cell_centre[c] - x).norm();
        let mut solid_counts = Vec::new();
        for retraction in [0.0, DEFAULT_RETRACTION] {
            let mut f = Forcing::new(retraction);
            let mut b = BodyForcing::default();
            let (v, w) = (Vec3::new(0.0, 0.0, -1.0), Vec3::zeros());
            f.build(
                &mut b,
                &m,
                vf.touched(),
                &owner,
                &[x],
                &[v],
                &[w],
                &[r],
                &|_| 1.0,
                &|_, _| false,
                1e-3,
            );
            let surface = r - retraction * h;
            let mut solid: Vec<usize> = b
                .cells
                .iter()
                .copied()
                .filter(|&c| dist(c) < surface)
                .collect();
            solid.sort_unstable();
            let mut expected: Vec<usize> = (0..m.n_owned).filter(|&c| dist(c) < surface).collect();
            expected.sort_unstable();
            assert_eq!(solid, expected, "retraction {retraction}");
            for &c in b.cells.iter().filter(|&&c| dist(c) >= surface) {
                let beside_solid = m.faces_of(c).iter().any(|&fc| {
                    fc < m.n_internal && {
                        let n = if m.owner[fc] == c {
                            m.neighbour[fc]
                        } else {
                            m.owner[fc]
                        };
                        dist(n) < surface
                    }
                });
                assert!(
                    beside_solid,
                    "retraction {retraction}: cell {c} forced, not beside a solid cell"
                );
            }
            solid_counts.push(expected.len());
        }
        // The shell between R - r h and R holds cells, so the two differ.
        assert!(solid_counts[1] < solid_counts[0], "{solid_counts:?}");
    }
}
