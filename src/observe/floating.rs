//! A particle floating at a free surface (a coupled free-surface run): particle 0's
//! height above the waterline far from it, against the Archimedes equilibrium of its
//! density without surface tension, and how its heave decays.
//!
//! **The waterline** is the liquid volume of the cells farther than $2R$ from the
//! particle's axis along gravity, over their area across it: that area is their volume
//! over the domain's height along gravity, so the measure assumes a domain prismatic
//! along gravity (a box, a cylinder), as the floating cases are.
//!
//! **The Archimedes equilibrium** without surface tension immerses the cap of volume
//! $V_l$ with $\rho_p V = \rho_l V_l + \rho_g (V - V_l)$; the cap's height $h$ solves
//! $\pi h^2(3R - h)/3 = V_l$ (bisection), and the particle's centre lies $R - h$ above
//! the waterline. Reported: `particle0_height_above_waterline`, `archimedes_height`, and
//! `archimedes_depth_error`, their difference over the diameter; `heave_amplitude_first`
//! and `heave_amplitude_last`, the largest distance from the final height over the first
//! and the last fifth of the run.
//!
//! **With a contact angle** (`[coupling.capillary]`): the vanishing-Bond equilibrium
//! puts the centre $-R\cos\theta$ above the waterline (the flat interface meets the
//! sphere at $\theta$, `float_bo0_limits.csv`), $\theta$ particle 0's material's; reported:
//! `contact_angle_height` and `contact_angle_height_error`, their difference over $R$.

use std::path::Path;

use super::{ObserveError, Observer};
use crate::case::Case;
use crate::effect::Metrics;
use crate::mesh::{Mesh, Vec3};
use crate::step::Effects;

/// Particle 0's height, every step.
pub struct FloatingObserver {
    down: Vec3,
    history: Vec<(f64, f64)>,
    /// The contact angle of each material [degrees] (`[coupling.capillary]`).
    angles: Option<Vec<f64>>,
}

impl FloatingObserver {
    /// The observer of a coupled free-surface case with gravity.
    pub fn from_case(case: &Case) -> Option<FloatingObserver> {
        case.file.coupling.as_ref()?;
        case.free_surface.as_ref()?.gas?;
        let down = Vec3::from(case.flow.as_ref()?.gravity).try_normalize(0.0)?;
        let wetting = case.file.coupling.as_ref()?.capillary.is_some();
        let angles = case.file.particles.as_ref().filter(|_| wetting).map(|p| {
            p.material
                .iter()
                .map(|m| m.get_ref().contact_angle.unwrap_or(90.0))
                .collect()
        });
        Some(FloatingObserver {
            down,
            history: Vec::new(),
            angles,
        })
    }
}

/// The cap height $h$ of a sphere of radius `r` holding volume `v` (bisection).
pub fn cap_height(r: f64, v: f64) -> f64 {
    let cap = |h: f64| std::f64::consts::PI * h * h * (3.0 * r - h) / 3.0;
    let (mut lo, mut hi) = (0.0, 2.0 * r);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if cap(mid) < v {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

impl Observer for FloatingObserver {
    fn sample(&mut self, _mesh: Option<&Mesh>, fx: &Effects, t: f64, _step: usize) {
        if let Some(p) = &fx.particles {
            if let Some(k) = p.dem.index_of(0) {
                self.history
                    .push((t, -p.dem.particles.x[k].dot(&self.down)));
            }
        }
    }

    fn finish(
        &mut self,
        mesh: Option<&Mesh>,
        fx: &Effects,
        _t: f64,
        _out: &Path,
        _rank: usize,
        metrics: &mut Metrics,
    ) -> Result<(), ObserveError> {
        let (Some(mesh), Some(fs), Some(p)) = (mesh, &fx.free_surface, &fx.particles) else {
            return Ok(());
        };
        let (Some(ph), Some(k)) = (fs.phases, p.dem.index_of(0)) else {
            return Ok(());
        };
        let dem = &p.dem;
        let (x, r) = (dem.particles.x[k], dem.particles.radius[k]);
        let volume = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let rho_p = dem.particles.mass[k] / volume;
        let up = -self.down;
        // The waterline far from the particle.
        let (mut liquid, mut vol) = (0.0, 0.0);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for c in 0..mesh.n_owned {
            let d = mesh.cell_centre[c] - x;
            let h = d.dot(&up);
            lo = lo.min(mesh.cell_centre[c].dot(&up));
            hi = hi.max(mesh.cell_centre[c].dot(&up));
            if (d - h * up).norm() > 2.0 * r {
                liquid += fs.alpha.values[c] * mesh.cell_volume[c];
                vol += mesh.cell_volume[c];
            }
        }
        let (liquid, vol) = (mesh.sum(liquid), mesh.sum(vol));
        // The domain's extent along gravity: the cells' centres' span and a cell.
        let (lo, hi) = (-mesh.max(-lo), mesh.max(hi));
        let cell =
            (mesh.sum(mesh.cell_volume[..mesh.n_owned].iter().sum()) / mesh.n_global as f64).cbrt();
        let height = hi - lo + cell;
        if vol <= 0.0 {
            return Ok(());
        }
        let waterline = lo - 0.5 * cell + liquid / vol * height;
        let above = x.dot(&up) - waterline;
        metrics.insert("particle0_height_above_waterline".into(), above);
        metrics.insert("waterline_height".into(), waterline);
        if let Some(angles) = &self.angles {
            let theta = angles[dem.particles.material[k] as usize].to_radians();
            let expected = -r * theta.cos();
            metrics.insert("contact_angle_height".into(), expected);
            metrics.insert(
                "contact_angle_height_error".into(),
                (above - expected).abs() / r,
            );
        } else if rho_p > ph.rho_g && rho_p < ph.rho_l {
            let v_l = volume * (rho_p - ph.rho_g) / (ph.rho_l - ph.rho_g);
            let expected = r - cap_height(r, v_l);
            metrics.insert("archimedes_height".into(), expected);
            metrics.insert(
                "archimedes_depth_error".into(),
                (above - expected).abs() / (2.0 * r),
            );
        }
        if let Some(&(t_end, z_end)) = self.history.last() {
            let amplitude = |a: f64, b: f64| {
                self.history
                    .iter()
                    .filter(|(t, _)| *t >= a * t_end && *t <= b * t_end)
                    .map(|(_, z)| (z - z_end).abs())
                    .fold(0.0, f64::max)
            };
            metrics.insert("heave_amplitude_first".into(), amplitude(0.0, 0.2));
            metrics.insert("heave_amplitude_last".into(), amplitude(0.8, 1.0));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::cap_height;

    /// The cap of half the sphere is its radius high; a cap of volume 5 pi r^3 / 24 is
    /// half a radius high.
    #[test]
    fn cap_heights_of_half_and_whole_spheres() {
        let r: f64 = 2e-3;
        let v = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        assert!((cap_height(r, 0.5 * v) - r).abs() < 1e-12 * r);
        let quarter = 5.0 * std::f64::consts::PI * r.powi(3) / 24.0;
        assert!((cap_height(r, quarter) - 0.5 * r).abs() < 1e-12 * r);
    }
}
