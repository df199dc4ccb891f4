//! The fluid a resolved particle displaces in a two-phase flow.
//!
//! Inside a particle the fluid is fictitious: the forcing holds it in the particle's
//! rigid motion, and the liquid fraction there moves with the particle (it is
//! transported by the rigid face flux, conservatively). What that carried fraction says
//! about the particle's immersion is out of date as soon as the particle moves through
//! the interface: a sphere settling from one liquid into another carries the upper
//! liquid inside it, a sphere rising to the surface carries water into the air. Its
//! buoyancy must be that of the part of it below the interface around it now, and the
//! pressure inside must be hydrostatic with that interface, not with the carried one
//! (the force sums $-\nabla p$ over the particle's cells, Eq. 16).
//!
//! So, every step, for each particle of centre $\mathbf X$ and radius $R$, with
//! $\hat{\mathbf e} = -\mathbf g/|\mathbf g|$:
//! 1. **the waterline around it**, in the spherical shell
//!    $R + 1.5h \le |\mathbf x - \mathbf X| < R + 3.5h$ ($h$ the cell size the particles
//!    are resolved with; beyond the cells the forcing holds, which move with the
//!    particle): the volume-weighted mean height $z_c + (a_c - \tfrac12)h_c$ of its cells
//!    cut by the interface ($a_c$ their heavier-phase fraction: exact for a flat
//!    interface across cells aligned with gravity); without cut cells there (an interface
//!    on faces, or none), the height $z_w$ above the centre at which a flat interface
//!    leaves the shell's heavier-phase fraction below it, from the exact volume of a
//!    shell below a plane (bisection);
//! 2. **the fluid inside**: the cells whose centre lies inside the particle take the
//!    density of the fraction of the cell below the waterline,
//!    $\mathrm{clamp}((z_w - z_c)/h_c + \tfrac12, 0, 1)$ of the heavier phase, for the
//!    flow step (its momentum, the buoyancy flux of its pressure equation), and the
//!    faces of these cells the viscosity of the fractions interpolated there (the
//!    shear at the particle's surface) — the liquid fraction itself is not touched, so
//!    the liquid volume is conserved as before;
//! 3. **the buoyancy**: the displaced mass $M = \rho_h V_h + \rho_o (V - V_h)$ with
//!    $V_h = \pi a^2(3R - a)/3$, $a = \mathrm{clamp}(R + z_w, 0, 2R)$, the exact cap of the
//!    sphere below the waterline ([`super::resolved`] adds $-\mathbf g M$).
//!
//! The waterline is that of a locally flat interface: a particle held across a flat
//! interface, floating, or crossing one. An interface curved at the particle's scale (a
//! drop on a particle) needs the immersed free surface of paper Eqs. 19–24, which
//! extends the liquid fraction into the particles from outside.

use super::void_fraction::CellIndex;
use crate::flow::Flow;
use crate::interface::free_surface::Phases;
use crate::mesh::{Mesh, Vec3};
use crate::particles::dem::Dem;

/// Cells of the shell with a heavier-phase fraction in $(\epsilon, 1 - \epsilon)$ are cut by
/// the interface.
const CUT: f64 = 1e-6;

/// Inner and outer radius of the shell the waterline is measured in, in cell sizes
/// beyond the particle's surface.
pub const SHELL: (f64, f64) = (1.5, 3.5);

/// Volume of a ball of radius `r` below the plane at height `z` above its centre.
pub fn ball_below(r: f64, z: f64) -> f64 {
    let a = (r + z).clamp(0.0, 2.0 * r);
    std::f64::consts::PI * a * a * (3.0 * r - a) / 3.0
}

/// The waterline of every particle and the densities of the fluid inside.
#[derive(Debug, Default)]
pub struct Immersion {
    /// Height of the waterline above each particle's centre along $-\mathbf g$ [m], by
    /// storage position at the last update, with the particles' ids.
    pub waterline: Vec<(u64, f64)>,
    /// The heavier phase is the liquid.
    liquid_heavy: bool,
    cells: Vec<(usize, f64)>,
    faces: Vec<(usize, f64)>,
    /// The liquid fraction of the local cells inside a particle (NaN elsewhere).
    inside: Vec<f64>,
    near: Vec<usize>,
}

impl Immersion {
    /// Measures the waterlines and sets the densities inside the particles for the
    /// coming step (module doc); `h` is the cell size the particles are resolved with.
    /// Collective.
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        mesh: &Mesh,
        index: &CellIndex,
        flow: &mut Flow,
        alpha: &[f64],
        phases: &Phases,
        dem: &Dem,
        h: f64,
    ) {
        use mpi::collective::SystemOperation;
        use mpi::traits::CommunicatorCollectives;
        let g = crate::mesh::Vec3::from(flow.settings.gravity);
        let Some(up) = (-g).try_normalize(0.0) else {
            return;
        };
        self.liquid_heavy = phases.rho_l >= phases.rho_g;
        if self.inside.len() != mesh.n_local() {
            self.inside = vec![f64::NAN; mesh.n_local()];
        }
        let heavy = |a: f64| {
            let a = a.clamp(0.0, 1.0);
            if self.liquid_heavy {
                a
            } else {
                1.0 - a
            }
        };
        let p = &dem.particles;
        let np = p.len();
        let (s1, s2) = SHELL;
        // Per particle: the shell's heavy volume and volume; the cut cells' interface
        // heights, volume-weighted, and their volume.
        let mut local = vec![0.0; 4 * np];
        for k in 0..np {
            let (x, r) = (p.x[k], p.radius[k]);
            let (r1, r2) = (r + s1 * h, r + s2 * h);
            index.cells_near(x - Vec3::repeat(r2), x + Vec3::repeat(r2), &mut self.near);
            for &c in &self.near {
                let d = mesh.cell_centre[c] - x;
                let n = d.norm();
                if n >= r1 && n < r2 {
                    let (a, v) = (heavy(alpha[c]), mesh.cell_volume[c]);
                    local[4 * k] += a * v;
                    local[4 * k + 1] += v;
                    if a > CUT && a < 1.0 - CUT {
                        // A flat interface across a cell aligned with gravity.
                        let z = d.dot(&up) + (a - 0.5) * v.cbrt();
                        local[4 * k + 2] += z * v;
                        local[4 * k + 3] += v;
                    }
                }
            }
        }
        let mut total = vec![0.0; 4 * np];
        mesh.comm
            .all_reduce_into(&local[..], &mut total[..], SystemOperation::sum());
        self.waterline.clear();
        self.cells.clear();
        for k in 0..np {
            let (x, r) = (p.x[k], p.radius[k]);
            let (r1, r2) = (r + s1 * h, r + s2 * h);
            let t = &total[4 * k..4 * k + 4];
            let zw = if t[3] > 0.0 {
                // The interface crosses cells of the shell: their mean height.
                t[2] / t[3]
            } else {
                // It lies on faces, or not in the shell: the height that leaves the
                // shell's heavy fraction below it.
                let f = if t[1] > 0.0 { t[0] / t[1] } else { 1.0 };
                let shell = |z: f64| ball_below(r2, z) - ball_below(r1, z);
                let full = shell(r2);
                let (mut lo, mut hi) = (-r2, r2);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if shell(mid) < f * full {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                0.5 * (lo + hi)
            };
            self.waterline.push((p.id[k], zw));
            index.cells_near(x - Vec3::repeat(r), x + Vec3::repeat(r), &mut self.near);
            for &c in &self.near {
                let d = mesh.cell_centre[c] - x;
                if d.norm() >= r {
                    continue;
                }
                let hc = mesh.cell_volume[c].cbrt();
                let below = ((zw - d.dot(&up)) / hc + 0.5).clamp(0.0, 1.0);
                let a = if self.liquid_heavy {
                    below
                } else {
                    1.0 - below
                };
                self.cells.push((c, phases.density(a)));
                self.inside[c] = a;
            }
        }
        flow.set_cell_densities(mesh, &self.cells);
        // The viscosity of every face of a cell inside a particle, from the same
        // fractions (the carried fraction there would set the shear at its surface).
        // (Every face a rank holds beside such a cell, owned or ghost, so that the two
        // ranks of a partition face agree.)
        mesh.exchange(&mut self.inside, 1);
        self.faces.clear();
        let frac = |k: usize| {
            if self.inside[k].is_nan() {
                alpha[k]
            } else {
                self.inside[k]
            }
        };
        for f in 0..mesh.n_faces() {
            let o = mesh.owner[f];
            if f < mesh.n_internal {
                let n = mesh.neighbour[f];
                if self.inside[o].is_nan() && self.inside[n].is_nan() {
                    continue;
                }
                let w = mesh.weight[f];
                let a = w * frac(o) + (1.0 - w) * frac(n);
                self.faces.push((f, phases.viscosity(a)));
            } else if !self.inside[o].is_nan() {
                self.faces.push((f, phases.viscosity(frac(o))));
            }
        }
        flow.set_face_viscosities(&self.faces);
        for &(c, _) in &self.cells {
            self.inside[c] = f64::NAN;
        }
        mesh.exchange(&mut self.inside, 1);
    }

    /// The liquid fraction the waterline of the particle in storage position `k` (at
    /// the last update) gives a cell of height `h` whose centre is `z` above the
    /// particle's centre along $-\mathbf g$.
    pub fn liquid_fraction(&self, k: usize, z: f64, h: f64) -> Option<f64> {
        let zw = self.waterline.get(k)?.1;
        let below = ((zw - z) / h + 0.5).clamp(0.0, 1.0);
        Some(if self.liquid_heavy {
            below
        } else {
            1.0 - below
        })
    }

    /// The mass of the fluid particle `id` (radius `r`) displaces: its cap below the
    /// waterline of the heavier phase, the rest of the other [kg]; `None` before the
    /// first update.
    pub fn displaced_mass(&self, id: u64, r: f64, phases: &Phases) -> Option<f64> {
        let zw = self.waterline.iter().find(|w| w.0 == id)?.1;
        let v = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let vh = ball_below(r, zw);
        let (rho_h, rho_o) = if self.liquid_heavy {
            (phases.rho_l, phases.rho_g)
        } else {
            (phases.rho_g, phases.rho_l)
        };
        Some(rho_h * vh + rho_o * (v - vh))
    }
}

#[cfg(test)]
mod tests {
    use super::ball_below;

    /// The ball below its equator is half of it; below its top, all of it.
    #[test]
    fn ball_below_a_plane() {
        let r = 1.5;
        let v = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        assert!((ball_below(r, 0.0) - 0.5 * v).abs() < 1e-12);
        assert!((ball_below(r, r) - v).abs() < 1e-12);
        assert_eq!(ball_below(r, -2.0 * r), 0.0);
    }
}
