//! The fluid a resolved particle displaces in a two-phase flow.
//!
//! Inside a particle the fluid is fictitious: the forcing holds it in the particle's
//! rigid motion, and the liquid fraction there would move with the particle (it is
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
//!    particle): the height $z_w$ above the centre of the flat interface that gives the
//!    shell's cells their heavier-phase volume, each cell of height $h_c$ at $z_c$ the
//!    part $\mathrm{clamp}((z_w - z_c)/h_c + \tfrac12, 0, 1)$ of it below the plane
//!    (bisection; monotone in $z_w$). Exact for a flat interface across cells aligned
//!    with gravity, on faces or in cells, and for a shell cut by a wall; a volume
//!    balance, so a trace of the other phase moves it by its volume only (the mean
//!    height of the cut cells, tried first, was thrown half a cell off by traces);
//! 2. **the liquid inside**: the cells whose centre lies inside the particle take the
//!    fraction of the cell below the waterline,
//!    $\mathrm{clamp}((z_w - z_c)/h_c + \tfrac12, 0, 1)$ of the heavier phase, as the
//!    liquid fraction (the flat-interface, 90° case of the paper's immersed free surface,
//!    Eqs. 19–24). The change this makes to the fluid's liquid volume
//!    $\int\epsilon_f\alpha\,dV$ (Eqs. 28–29, 31 without evaporation) is taken back from
//!    the interface cells of the fluid ($\epsilon_f > 0.5$, Eq. 32) in proportion to
//!    $\epsilon_f J$ ($J$ the largest jump of $\alpha$ to a neighbour: the paper's
//!    $|\nabla\alpha|$ in cell sizes, nonzero also where the interface lies on faces) times
//!    $\alpha$ where liquid is removed and $1-\alpha$ where it is added, which keeps
//!    $\alpha$ in [0, 1] without the clamp (Eq. 27) that would break the balance again;
//!    the paper's Eq. 32 adds $\Delta V$ where it must subtract
//!    it. The mixture (density, viscosity, mass flux) then follows from $\alpha$ as
//!    everywhere. Left carried instead, the fluid inside leaked out through the cells at
//!    the surface: a sphere that had settled from a light liquid into a heavy one kept a
//!    coat of the light one and settled 10–25 % too fast;
//! 3. **the buoyancy**: the displaced mass $M = \rho_h V_h + \rho_o (V - V_h)$ with
//!    $V_h = \pi a^2(3R - a)/3$, $a = \mathrm{clamp}(R + z_w, 0, 2R)$, the exact cap of the
//!    sphere below the waterline ([`super::resolved`] adds $-\mathbf g M$).
//!
//! The waterline is that of a locally flat interface: a particle held across a flat
//! interface, floating, or crossing one. An interface curved at the particle's scale (a
//! drop on a particle) needs the immersed free surface of paper Eqs. 19–24, which
//! extends the liquid fraction into the particles from outside.

use super::void_fraction::CellIndex;
use crate::fields::ScalarField;
use crate::interface::free_surface::Phases;
use crate::mesh::{Mesh, Vec3};
use crate::particles::dem::Dem;

/// Halvings of the waterline's bracket (from the shell's size to 1e-12 of it).
const BISECTIONS: usize = 40;

/// Inner and outer radius of the shell the waterline is measured in, in cell sizes
/// beyond the particle's surface.
pub const SHELL: (f64, f64) = (1.5, 3.5);

/// Volume of a ball of radius `r` below the plane at height `z` above its centre.
pub fn ball_below(r: f64, z: f64) -> f64 {
    let a = (r + z).clamp(0.0, 2.0 * r);
    std::f64::consts::PI * a * a * (3.0 * r - a) / 3.0
}

/// The waterline of every particle and the liquid fraction inside.
#[derive(Debug, Default)]
pub struct Immersion {
    /// Height of the waterline above each particle's centre along $-\mathbf g$ [m], by
    /// storage position at the last update, with the particles' ids.
    pub waterline: Vec<(u64, f64)>,
    /// The heavier phase is the liquid.
    liquid_heavy: bool,
    /// Largest $|\Delta V|$ of the fluid's liquid volume an update left uncorrected,
    /// relative to `volume` (0 unless the correction had to be bounded).
    pub max_residual: f64,
    /// The fluid's liquid volume $\sum\epsilon_f\alpha V$ at the first and the last update
    /// [m³].
    pub fluid_liquid: Option<(f64, f64)>,
    /// Leave the liquid inside the particles as it is (the waterline only measured): the
    /// immersed free surface of [`super::wetting`] sets it.
    pub keep_inside: bool,
    near: Vec<usize>,
    jump: Vec<f64>,
    shell: Vec<Vec<(f64, f64, f64)>>,
}

/// What one update changed.
#[derive(Debug, Clone, Copy, Default)]
pub struct ImmersionReport {
    /// $V_{after} - V_{before}$ of the fluid's liquid volume $\sum \epsilon_f \alpha V$ that
    /// the fractions set inside the particles made (Eq. 31 without evaporation) [m³].
    pub extension: f64,
    /// What the correction (Eq. 32) could not put back [m³].
    pub residual: f64,
}

impl Immersion {
    /// An immersion that sets the liquid inside the particles from the waterline, or
    /// (`keep_inside`) leaves it to the immersed free surface.
    pub fn new(keep_inside: bool) -> Immersion {
        Immersion {
            keep_inside,
            ..Immersion::default()
        }
    }

    /// Measures the waterlines, sets the liquid fraction of the cells inside the
    /// particles from them and corrects the fluid's liquid volume (module doc); `eps` is
    /// the void fraction of the current positions, `h` the cell size the particles are
    /// resolved with, `volume` the liquid volume the residual is measured against.
    /// Collective.
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        mesh: &Mesh,
        index: &CellIndex,
        gravity: Vec3,
        alpha: &mut ScalarField,
        eps: &[f64],
        phases: &Phases,
        dem: &Dem,
        h: f64,
        volume: f64,
    ) -> ImmersionReport {
        use mpi::collective::SystemOperation;
        use mpi::traits::CommunicatorCollectives;
        let Some(up) = (-gravity).try_normalize(0.0) else {
            return ImmersionReport::default();
        };
        self.liquid_heavy = phases.rho_l >= phases.rho_g;
        let liquid_heavy = self.liquid_heavy;
        let heavy = |a: f64| {
            let a = a.clamp(0.0, 1.0);
            if liquid_heavy {
                a
            } else {
                1.0 - a
            }
        };
        let p = &dem.particles;
        let np = p.len();
        let (s1, s2) = SHELL;
        // Per particle: the shell's cells (height above the centre, size, volume) and
        // their heavy volume.
        self.shell.resize_with(np, Vec::new);
        let mut heavy_volume = vec![0.0; np];
        for k in 0..np {
            let (x, r) = (p.x[k], p.radius[k]);
            let (r1, r2) = (r + s1 * h, r + s2 * h);
            let cells = &mut self.shell[k];
            cells.clear();
            index.cells_near(x - Vec3::repeat(r2), x + Vec3::repeat(r2), &mut self.near);
            for &c in &self.near {
                let d = mesh.cell_centre[c] - x;
                let n = d.norm();
                if n >= r1 && n < r2 {
                    let v = mesh.cell_volume[c];
                    heavy_volume[k] += heavy(alpha.values[c]) * v;
                    cells.push((d.dot(&up), v.cbrt(), v));
                }
            }
        }
        let mut target = vec![0.0; np];
        mesh.comm
            .all_reduce_into(&heavy_volume[..], &mut target[..], SystemOperation::sum());
        // The waterline: the height of the flat interface that gives the shell's cells
        // their heavy volume, each cell the part of it below the plane (bisection, all
        // particles at once: one reduction per halving).
        let below = |zw: f64, cells: &[(f64, f64, f64)]| -> f64 {
            cells
                .iter()
                .map(|&(z, hc, v)| v * ((zw - z) / hc + 0.5).clamp(0.0, 1.0))
                .sum()
        };
        let mut bounds: Vec<(f64, f64)> = (0..np)
            .map(|k| {
                let r2 = p.radius[k] + (s2 + 1.0) * h;
                (-r2, r2)
            })
            .collect();
        let (mut here, mut sum) = (vec![0.0; np], vec![0.0; np]);
        for _ in 0..BISECTIONS {
            for k in 0..np {
                here[k] = below(0.5 * (bounds[k].0 + bounds[k].1), &self.shell[k]);
            }
            mesh.comm
                .all_reduce_into(&here[..], &mut sum[..], SystemOperation::sum());
            for k in 0..np {
                let mid = 0.5 * (bounds[k].0 + bounds[k].1);
                if sum[k] < target[k] {
                    bounds[k].0 = mid;
                } else {
                    bounds[k].1 = mid;
                }
            }
        }
        self.waterline.clear();
        // The fluid's liquid volume changed by the fractions set inside (Eq. 28-29).
        let mut change = 0.0;
        for k in 0..np {
            let (x, r) = (p.x[k], p.radius[k]);
            let zw = 0.5 * (bounds[k].0 + bounds[k].1);
            self.waterline.push((p.id[k], zw));
            if self.keep_inside {
                continue;
            }
            index.cells_near(x - Vec3::repeat(r), x + Vec3::repeat(r), &mut self.near);
            for &c in &self.near {
                let d = mesh.cell_centre[c] - x;
                if c >= mesh.n_owned || d.norm() >= r {
                    continue;
                }
                let hc = mesh.cell_volume[c].cbrt();
                let below = ((zw - d.dot(&up)) / hc + 0.5).clamp(0.0, 1.0);
                let a = if liquid_heavy { below } else { 1.0 - below };
                change += eps[c] * (a - alpha.values[c]) * mesh.cell_volume[c];
                alpha.values[c] = a;
            }
        }
        let mut dv = 0.0f64;
        mesh.comm
            .all_reduce_into(&change, &mut dv, SystemOperation::sum());
        let residual = give_back(mesh, alpha, eps, dv, &mut self.jump);
        mesh.exchange(&mut alpha.values, 1);
        alpha.update_boundary(mesh);
        let now = fluid_liquid_volume(mesh, alpha, eps);
        let first = self.fluid_liquid.map_or(now, |v| v.0);
        self.fluid_liquid = Some((first, now));
        if volume > 0.0 {
            self.max_residual = self.max_residual.max(residual.abs() / volume);
        }
        ImmersionReport {
            extension: dv,
            residual,
        }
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

/// The fluid's liquid volume $\sum\epsilon_f\alpha V$ over all ranks [m³] (Eqs. 28–29).
/// Collective.
pub fn fluid_liquid_volume(mesh: &Mesh, alpha: &ScalarField, eps: &[f64]) -> f64 {
    let own: f64 = (0..mesh.n_owned)
        .map(|c| eps[c] * alpha.values[c] * mesh.cell_volume[c])
        .sum();
    mesh.sum(own)
}

/// Eq. 32 made exactly conservative: takes the change `dv` of the fluid's liquid volume
/// $\sum\epsilon_f\alpha V$ [m³] (global; positive: liquid gained) back from the
/// interface cells of the fluid ($\epsilon_f > 0.5$, module doc) and returns what it
/// could not take (0 unless the weights ran out). `jump` is a reused buffer. Exchanges
/// `alpha`'s ghosts before; the caller exchanges them after. Collective.
pub fn give_back(
    mesh: &Mesh,
    alpha: &mut ScalarField,
    eps: &[f64],
    dv: f64,
    jump: &mut Vec<f64>,
) -> f64 {
    use mpi::collective::SystemOperation;
    use mpi::traits::CommunicatorCollectives;
    // Eq. 32: the change taken back from the interface cells of the fluid
    // (eps_f > 0.5): first in proportion to eps_f a (1 - a), which vanishes in pure
    // cells; what that cannot take within [0, 1] then in proportion to eps_f J, J the
    // largest jump of a to a neighbour (|grad a| in cell sizes, nonzero also where the
    // interface lies on faces), times a where liquid is removed and 1 - a where it is
    // added. Both stay in [0, 1] while |k| <= 1, without the clamp (Eq. 27) that
    // breaks the balance again.
    mesh.exchange(&mut alpha.values, 1);
    jump.clear();
    jump.resize(mesh.n_local(), 0.0);
    for f in 0..mesh.n_internal {
        let (o, n) = (mesh.owner[f], mesh.neighbour[f]);
        let d = (alpha.values[o] - alpha.values[n]).abs();
        jump[o] = jump[o].max(d);
        jump[n] = jump[n].max(d);
    }
    let mixed = |_: usize, a: f64, _: bool| a * (1.0 - a);
    let beside = |c: usize, a: f64, remove: bool| jump[c] * if remove { a } else { 1.0 - a };
    let mut left = dv;
    for weight in [&mixed as &dyn Fn(usize, f64, bool) -> f64, &beside] {
        if left == 0.0 {
            break;
        }
        let mut sums = [0.0; 2];
        for c in 0..mesh.n_owned {
            if eps[c] > 0.5 {
                let (a, v) = (alpha.values[c], eps[c] * eps[c] * mesh.cell_volume[c]);
                sums[0] += v * weight(c, a, true);
                sums[1] += v * weight(c, a, false);
            }
        }
        let mut global = [0.0f64; 2];
        mesh.comm
            .all_reduce_into(&sums[..], &mut global[..], SystemOperation::sum());
        let remove = left > 0.0;
        let s = if remove { global[0] } else { global[1] };
        let k = if s > 0.0 {
            (left.abs() / s).min(1.0)
        } else {
            0.0
        };
        if k > 0.0 {
            for c in 0..mesh.n_owned {
                if eps[c] > 0.5 {
                    let a = alpha.values[c];
                    let w = k * eps[c] * weight(c, a, remove);
                    alpha.values[c] = if remove { a - w } else { a + w };
                }
            }
        }
        left -= left.signum() * k * s;
    }
    left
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
