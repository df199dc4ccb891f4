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
//! and the last fifth of the run; `fluid_force_change_last`, the largest difference of
//! particle 0's fluid load along `up` from its final value over the last fifth (a held
//! particle's forces at rest).
//!
//! **With a contact angle** (`[coupling.capillary]`): the vanishing-Bond equilibrium
//! puts the centre $-R\cos\theta$ above the waterline (the flat interface meets the
//! sphere at $\theta$, `float_bo0_limits.csv`), $\theta$ particle 0's material's; reported:
//! `contact_angle_height` and `contact_angle_height_error`, their difference over $R$.
//!
//! **The far-field level with gravity** (one particle, a contact angle and a capillary length
//! $\ell_c = \sqrt{\sigma / (\Delta\rho\, g)}$ no larger than the box's half-width): the
//! floating tables (`float_sphere_equilibrium.csv`) measure the centre from the level the
//! meniscus decays to far away. The box's side walls meet the interface square, so the
//! box holds the sphere and its mirror images, a periodic array; there the linearised
//! meniscus is $h(\mathbf x) = h_\infty + A\,G(\mathbf x)$ with
//! $G = \sum_i K_0(|\mathbf x - \mathbf x_i| / \ell_c)$ over the images $\mathbf x_i$
//! (Young–Laplace with gravity, small slopes). $h_\infty$ and $A$ are fitted by
//! Galerkin least squares to the liquid columns farther than $2R$ from the particle's
//! axis ($\int (h - z_0)\,w\,dA = \sum_c \alpha_c V_c w_c$, $w \in \{1, G\}$, the
//! area element $V_c / H$ as for the waterline). Reported:
//! `particle0_height_above_far_field` (the centre above $h_\infty$), `far_field_level`,
//! `far_field_amplitude` ($A$) and `far_field_image_shift`, $A \sum_{i \ne 0}
//! K_0(d_i / \ell_c)$, how much the images raise the interface at the particle: the
//! estimated difference from an isolated sphere. And the meniscus's shape:
//! `particle0_meniscus_rise_{d}r`, the mean liquid column over the ring of cells whose
//! centres lie within half a cell of the distance $d = 1.5, 2, 3\,R$ from the axis
//! (clear of the particle from 3 cells per radius on) above the far-field level raised by that shift (the
//! images' field varies by a few per cent over these rings), to be set against the
//! exact meniscus ([`super::young_laplace`]).

use std::path::Path;

use super::{ObserveError, Observer};
use crate::case::Case;
use crate::effect::Metrics;
use crate::mesh::{Mesh, Vec3};
use crate::step::Effects;

/// The distances from particle 0's axis, in radii, of the rings whose mean liquid
/// column is reported against the far-field level (module doc).
const RINGS: [f64; 3] = [1.5, 2.0, 3.0];

/// Particle 0's height, every step.
pub struct FloatingObserver {
    down: Vec3,
    history: Vec<(f64, f64)>,
    /// Particle 0's fluid load along `up`, every step.
    load: Vec<(f64, f64)>,
    /// The contact angle of each material [degrees] (`[coupling.capillary]`).
    angles: Option<Vec<f64>>,
    /// The capillary length $\sqrt{\sigma / (\Delta\rho\, g)}$ (a contact angle, surface
    /// tension and gravity).
    capillary_length: Option<f64>,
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
        let (fs, flow) = (case.free_surface.as_ref()?, case.flow.as_ref()?);
        let g = Vec3::from(flow.gravity).norm();
        let capillary_length = fs
            .surface_tension
            .zip(fs.gas)
            .filter(|_| wetting)
            .map(|(sigma, (rho_g, _))| (sigma / ((flow.density - rho_g) * g)).sqrt())
            .filter(|l| l.is_finite() && *l > 0.0);
        Some(FloatingObserver {
            down,
            history: Vec::new(),
            load: Vec::new(),
            angles,
            capillary_length,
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
        if let Some(f) = fx.coupling.as_ref().and_then(|c| c.fluid_force(0)) {
            self.load.push((t, -f.dot(&self.down)));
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
        let cell =
            (mesh.sum(mesh.cell_volume[..mesh.n_owned].iter().sum()) / mesh.n_global as f64).cbrt();
        // Liquid and volume on each of the rings (module doc).
        let mut rings = [(0.0, 0.0); RINGS.len()];
        for c in 0..mesh.n_owned {
            let d = mesh.cell_centre[c] - x;
            let h = d.dot(&up);
            lo = lo.min(mesh.cell_centre[c].dot(&up));
            hi = hi.max(mesh.cell_centre[c].dot(&up));
            let (a, v) = (fs.alpha.values[c], mesh.cell_volume[c]);
            let across = (d - h * up).norm();
            if across > 2.0 * r {
                liquid += a * v;
                vol += v;
            }
            for (ring, sums) in RINGS.iter().zip(rings.iter_mut()) {
                if (across - ring * r).abs() < 0.5 * cell {
                    sums.0 += a * v;
                    sums.1 += v;
                }
            }
        }
        let (liquid, vol) = (mesh.sum(liquid), mesh.sum(vol));
        // The domain's extent along gravity: the cells' centres' span and a cell.
        let (lo, hi) = (-mesh.max(-lo), mesh.max(hi));
        let height = hi - lo + cell;
        if vol <= 0.0 {
            return Ok(());
        }
        let waterline = lo - 0.5 * cell + liquid / vol * height;
        let above = x.dot(&up) - waterline;
        metrics.insert("particle0_height_above_waterline".into(), above);
        metrics.insert("waterline_height".into(), waterline);
        if let Some(fit) = self
            .capillary_length
            .filter(|_| dem.particles.len() == 1)
            .and_then(|lc| far_field(mesh, &fs.alpha.values, x, r, up, lc))
        {
            metrics.insert(
                "particle0_height_above_far_field".into(),
                x.dot(&up) - fit.level,
            );
            metrics.insert("far_field_level".into(), fit.level);
            metrics.insert("far_field_amplitude".into(), fit.amplitude);
            metrics.insert("far_field_image_shift".into(), fit.image_shift);
            // The meniscus's rise on rings around the particle's axis.
            let base = fit.level + fit.image_shift;
            for (ring, (liquid, vol)) in RINGS.iter().zip(rings) {
                let (liquid, vol) = (mesh.sum(liquid), mesh.sum(vol));
                if vol > 0.0 {
                    let level = lo - 0.5 * cell + liquid / vol * height;
                    metrics.insert(format!("particle0_meniscus_rise_{ring}r"), level - base);
                }
            }
        }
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
        if let Some(first) = away_from_last(&self.history, 0.0, 0.2) {
            metrics.insert("heave_amplitude_first".into(), first);
        }
        if let Some(last) = away_from_last(&self.history, 0.8, 1.0) {
            metrics.insert("heave_amplitude_last".into(), last);
        }
        if let Some(change) = away_from_last(&self.load, 0.8, 1.0) {
            metrics.insert("fluid_force_change_last".into(), change);
        }
        Ok(())
    }
}

/// The largest distance of a series' values from its last one over the times between
/// the fractions `a` and `b` of its last time (`None` when empty).
fn away_from_last(series: &[(f64, f64)], a: f64, b: f64) -> Option<f64> {
    let &(t_end, v_end) = series.last()?;
    Some(
        series
            .iter()
            .filter(|(t, _)| *t >= a * t_end && *t <= b * t_end)
            .map(|(_, v)| (v - v_end).abs())
            .fold(0.0, f64::max),
    )
}

/// The linearised far field of a particle at an interface in a box (module doc).
struct FarField {
    /// $h_\infty$ along `up`.
    level: f64,
    /// $A$.
    amplitude: f64,
    /// $A \sum_{i \ne 0} K_0(d_i / \ell_c)$.
    image_shift: f64,
}

/// $h_\infty$ and $A$ fitted to the liquid columns farther than $2R$ from the particle
/// at `x` and its mirror images in the box's side walls (module doc); `None` if the
/// capillary length `lc` exceeds the box's half-width or the fit is singular.
/// Collective.
fn far_field(mesh: &Mesh, alpha: &[f64], x: Vec3, r: f64, up: Vec3, lc: f64) -> Option<FarField> {
    // Two horizontal directions.
    let axis = (0..3)
        .min_by(|&a, &b| up[a].abs().total_cmp(&up[b].abs()))
        .unwrap_or(0);
    let e1 = (Vec3::ith(axis, 1.0) - up * up[axis]).normalize();
    let e2 = up.cross(&e1);
    let owned = 0..mesh.n_owned;
    let bound = |e: &Vec3| {
        let (lo, hi) = owned
            .clone()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| {
                let s = mesh.cell_centre[c].dot(e);
                (lo.min(s), hi.max(s))
            });
        (-mesh.max(-lo), mesh.max(hi))
    };
    let cell =
        (mesh.sum(mesh.cell_volume[..mesh.n_owned].iter().sum()) / mesh.n_global as f64).cbrt();
    let (b1, b2, bz) = (bound(&e1), bound(&e2), bound(&up));
    let widen = |(lo, hi): (f64, f64)| (lo - 0.5 * cell, hi + 0.5 * cell);
    let (b1, b2, bz) = (widen(b1), widen(b2), widen(bz));
    let (l1, l2) = (b1.1 - b1.0, b2.1 - b2.0);
    if 2.0 * lc > l1.min(l2) {
        return None;
    }
    // The mirror images in the side walls, out to 12 capillary lengths (K_0 < 1e-5).
    let images_along = |p: f64, (lo, _): (f64, f64), l: f64| {
        let k = (12.0 * lc / (2.0 * l)).ceil() as i64 + 1;
        (-k..=k)
            .flat_map(move |j| [p + 2.0 * j as f64 * l, 2.0 * lo - p + 2.0 * j as f64 * l])
            .collect::<Vec<f64>>()
    };
    let p = (x.dot(&e1), x.dot(&e2));
    let images: Vec<(f64, f64)> = images_along(p.0, b1, l1)
        .iter()
        .flat_map(|&a| images_along(p.1, b2, l2).into_iter().map(move |b| (a, b)))
        .filter(|&(a, b)| ((a - p.0).powi(2) + (b - p.1).powi(2)).sqrt() < 14.0 * lc + l1 + l2)
        .collect();
    let green = |q: (f64, f64)| -> (f64, f64) {
        images
            .iter()
            .fold((0.0, f64::INFINITY), |(g, near), &(a, b)| {
                let d = ((q.0 - a).powi(2) + (q.1 - b).powi(2)).sqrt();
                (g + bessel_k0(d.max(r) / lc), near.min(d))
            })
    };
    let height = bz.1 - bz.0;
    let mut s = [0.0; 5];
    for c in owned {
        let q = (mesh.cell_centre[c].dot(&e1), mesh.cell_centre[c].dot(&e2));
        let (g, near) = green(q);
        if near <= 2.0 * r {
            continue;
        }
        let (v, a) = (mesh.cell_volume[c], alpha[c]);
        let area = v / height;
        s[0] += area;
        s[1] += g * area;
        s[2] += g * g * area;
        s[3] += a * v;
        s[4] += g * a * v;
    }
    let s: Vec<f64> = s.iter().map(|&v| mesh.sum(v)).collect();
    let det = s[0] * s[2] - s[1] * s[1];
    if det.is_nan() || det <= 1e-12 * s[0] * s[2] {
        return None;
    }
    let h = (s[3] * s[2] - s[1] * s[4]) / det;
    let amplitude = (s[0] * s[4] - s[1] * s[3]) / det;
    let others: f64 = images
        .iter()
        .map(|&(a, b)| ((a - p.0).powi(2) + (b - p.1).powi(2)).sqrt())
        .filter(|&d| d > 1e-9 * lc)
        .map(|d| bessel_k0(d / lc))
        .sum();
    Some(FarField {
        level: bz.0 + h,
        amplitude,
        image_shift: amplitude * others,
    })
}

/// The modified Bessel function $K_0(x)$, $x > 0$ (Abramowitz & Stegun 9.8.1, 9.8.5 and
/// 9.8.6: absolute error below 1e-7 for $x \le 2$, relative below 2e-7 beyond).
pub fn bessel_k0(x: f64) -> f64 {
    if x <= 2.0 {
        let t = (x / 3.75).powi(2);
        let i0 = 1.0
            + t * (3.5156229
                + t * (3.0899424
                    + t * (1.2067492 + t * (0.2659732 + t * (0.0360768 + t * 0.0045813)))));
        let y = x * x / 4.0;
        -(x / 2.0).ln() * i0 - 0.57721566
            + y * (0.42278420
                + y * (0.23069756
                    + y * (0.03488590 + y * (0.00262698 + y * (0.00010750 + y * 0.0000074)))))
    } else {
        let y = 2.0 / x;
        (-x).exp() / x.sqrt()
            * (1.25331414
                + y * (-0.07832358
                    + y * (0.02189568
                        + y * (-0.01062446
                            + y * (0.00587872 + y * (-0.00251540 + y * 0.00053208))))))
    }
}

/// The modified Bessel function $K_1(x)$, $x > 0$ (Abramowitz & Stegun 9.8.3, 9.8.7 and
/// 9.8.8: absolute error below 1e-7 for $x \le 2$, relative below 2e-7 beyond).
pub fn bessel_k1(x: f64) -> f64 {
    if x <= 2.0 {
        let t = (x / 3.75).powi(2);
        let i1 = x
            * (0.5
                + t * (0.87890594
                    + t * (0.51498869
                        + t * (0.15084934
                            + t * (0.02658733 + t * (0.00301532 + t * 0.00032411))))));
        let y = x * x / 4.0;
        (x / 2.0).ln() * i1
            + (1.0
                + y * (0.15443144
                    + y * (-0.67278579
                        + y * (-0.18156897
                            + y * (-0.01919402 + y * (-0.00110404 + y * (-0.00004686)))))))
                / x
    } else {
        let y = 2.0 / x;
        (-x).exp() / x.sqrt()
            * (1.25331414
                + y * (0.23498619
                    + y * (-0.03655620
                        + y * (0.01504268
                            + y * (-0.00780353 + y * (0.00325614 + y * (-0.00068245)))))))
    }
}

#[cfg(test)]
mod tests {
    use super::{bessel_k0, bessel_k1, cap_height};

    /// `f` within 2e-7 (relative beyond 1) of the tabulated `(x, f(x))`.
    fn matches(name: &str, f: fn(f64) -> f64, table: &[(f64, f64)]) {
        for &(x, exact) in table {
            assert!(
                (f(x) - exact).abs() < 2e-7 * exact.max(1.0),
                "{name}({x}) = {} against {exact}",
                f(x)
            );
        }
    }

    /// $K_0$ against tabulated values (Abramowitz & Stegun Table 9.8).
    #[test]
    fn bessel_k0_matches_the_table() {
        matches(
            "K0",
            bessel_k0,
            &[
                (0.1, 2.427_069_025),
                (0.5, 0.924_419_071),
                (1.0, 0.421_024_438),
                (2.0, 0.113_893_873),
                (3.0, 0.034_739_504),
                (5.0, 0.003_691_098),
            ],
        );
    }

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

    /// $K_1$ against tabulated values (Abramowitz & Stegun Table 9.8).
    #[test]
    fn bessel_k1_matches_the_table() {
        matches(
            "K1",
            bessel_k1,
            &[
                (0.5, 1.656_441_120),
                (1.0, 0.601_907_230),
                (2.0, 0.139_865_882),
                (3.0, 0.040_156_431),
            ],
        );
    }
}
