//! The exact axisymmetric Young–Laplace meniscus on a vertical cylinder ("fibre") of
//! radius $b$ standing in a liquid pool with gravity: the reference for the meniscus a
//! resolved fixed cylinder raises (the wall's and the particle's contact angle on an
//! immersed solid), beyond the rows of `../shared/reference/meniscus_plate_fibre.csv`.
//!
//! Lengths in the unit of $b$, $\ell$ the capillary length $\sqrt{\sigma/(\Delta\rho g)}$
//! in that unit (1 in capillary lengths), $z$ up, liquid below, the level far away at
//! $z = 0$, $r$ the distance from the fibre's axis. In arc length $s$ along the meridian
//! the interface obeys
//! $$ r' = \cos\beta,\quad z' = \sin\beta,\quad \beta' = z/\ell^2 - \sin\beta / r $$
//! ($\sigma\kappa = \Delta\rho g z$). At the fibre it meets the wall at the contact angle
//! $\theta$ measured in the liquid: it leaves $r = b$ at the unknown contact height
//! $z = h$ with $\beta(0) = -(\pi/2 - \theta)$ (descending outwards for $\theta < 90°$,
//! rising for $\theta > 90°$). It is integrated by RK4 (step
//! $\le \min(4\cdot10^{-3}\ell, 0.02 r)$) out to $r_m = b + 4\ell$, where it must join the
//! decaying linear tail $z = A K_0(r/\ell)$:
//! $$ \tan\beta + z K_1(r_m/\ell) / (\ell K_0(r_m/\ell)) = 0 . $$
//! $h$ is found by bisection on that residual (a profile that starts too high curls up
//! and runs off upwards, one that starts too low runs off downwards; $h$ has the sign of
//! $\cos\theta$ and vanishes at $\theta = 90°$, and $|h|$ stays below the plate's
//! $\ell\sqrt{2(1 - \sin\theta)}$, which it approaches as $b \to \infty$).
//!
//! For a thin fibre ($b \ll \ell$) James (1974, J. Fluid Mech. 63:657) gives the
//! asymptotics $h \approx b\cos\theta\,[\ln(4\ell/(b(1 + \sin\theta))) - \gamma_E]$,
//! tabulated beside the numerical heights in `meniscus_plate_fibre.csv`.

use std::f64::consts::FRAC_PI_2;

use super::floating::{bessel_k0, bessel_k1};

/// The meniscus on a vertical fibre (module doc).
#[derive(Debug, Clone)]
pub struct FibreMeniscus {
    /// The fibre's radius $b$.
    pub radius: f64,
    /// The contact line's height $h$ above the far level (negative for
    /// $\theta > 90°$).
    pub height: f64,
    /// The far-field tail's amplitude $A$ in $z = A K_0(r/\ell)$.
    pub amplitude: f64,
    /// The profile $(r, z)$ from the contact line $(b, h)$ out to $r_m = b + 4\ell$,
    /// increasing in $r$.
    pub profile: Vec<(f64, f64)>,
    /// The capillary length $\ell$ (in the unit of $b$).
    pub capillary_length: f64,
}

impl FibreMeniscus {
    /// The meniscus on a fibre of radius `b` at the contact angle `theta` [rad, in
    /// $[0, \pi]$, measured in the liquid] for the capillary length `l` (same unit as
    /// `b`); `None` for a non-positive radius or length, an angle outside $[0, \pi]$, or
    /// if the shooting finds no decaying meniscus.
    pub fn new(b: f64, theta: f64, l: f64) -> Option<FibreMeniscus> {
        if !(b > 0.0 && l > 0.0 && b.is_finite() && l.is_finite()) {
            return None;
        }
        if !(0.0..=std::f64::consts::PI).contains(&theta) {
            return None;
        }
        let residual = |h: f64| shoot(b, theta, l, h, false).0;
        let r0 = residual(0.0);
        let h = if r0 == 0.0 {
            0.0
        } else {
            // The residual increases with h: bracket the root between 0 and the side
            // of cos(theta), starting from the plate's height (an upper bound).
            let s = if r0 < 0.0 { 1.0 } else { -1.0 };
            let plate = (2.0 * (1.0 - theta.sin())).max(0.0).sqrt();
            let mut far = s * 1.01 * plate.max(1e-6) * l;
            let mut tries = 0;
            while residual(far).signum() != s {
                far *= 2.0;
                tries += 1;
                if tries > 30 || far.abs() > 10.0 * l {
                    return None;
                }
            }
            let (mut lo, mut hi) = if s > 0.0 { (0.0, far) } else { (far, 0.0) };
            for _ in 0..200 {
                let m = 0.5 * (lo + hi);
                if m <= lo || m >= hi {
                    break;
                }
                let g = residual(m);
                if g == 0.0 {
                    lo = m;
                    hi = m;
                    break;
                }
                if g < 0.0 {
                    lo = m;
                } else {
                    hi = m;
                }
            }
            0.5 * (lo + hi)
        };
        let (_, amplitude, profile) = shoot(b, theta, l, h, true);
        Some(FibreMeniscus {
            radius: b,
            height: h,
            amplitude,
            profile,
            capillary_length: l,
        })
    }

    /// The interface's height at the distance `r` from the axis: `None` inside the fibre
    /// ($r < b$), the linear interpolation of the profile along it, the tail
    /// $A K_0(r/\ell)$ beyond its end.
    pub fn height_at(&self, r: f64) -> Option<f64> {
        if r.is_nan() || r < self.radius {
            return None;
        }
        let p = &self.profile;
        let first = *p.first()?;
        let last = *p.last()?;
        if r >= last.0 {
            return Some(self.amplitude * bessel_k0(r / self.capillary_length));
        }
        if r <= first.0 {
            return Some(first.1);
        }
        let k = p.partition_point(|q| q.0 <= r);
        let (a, c) = (p[k - 1], p[k]);
        Some(a.1 + (c.1 - a.1) * (r - a.0) / (c.0 - a.0))
    }

    /// Mean of the exact height over the axis-aligned square footprint
    /// $[x_0, x_1]\times[y_0, y_1]$ (the axis at the origin), over the part of it outside
    /// the fibre ($r \ge b$); `None` if no part is outside. Midpoint rule on an $n\times n$
    /// grid of sub-points.
    pub fn mean_over(&self, x0: f64, x1: f64, y0: f64, y1: f64, n: usize) -> Option<f64> {
        let (dx, dy) = ((x1 - x0) / n as f64, (y1 - y0) / n as f64);
        let mut sum = 0.0;
        let mut count = 0usize;
        for i in 0..n {
            let x = x0 + (i as f64 + 0.5) * dx;
            for j in 0..n {
                let y = y0 + (j as f64 + 0.5) * dy;
                if let Some(z) = self.height_at(x.hypot(y)) {
                    sum += z;
                    count += 1;
                }
            }
        }
        (count > 0).then(|| sum / count as f64)
    }
}

/// Integrates the meniscus from the contact line $(b, h)$ (module doc): the matching
/// residual at $r_m$ (±1 if the profile turns back or runs off first, by the side it
/// goes), the tail's amplitude and, with `keep`, the profile.
fn shoot(b: f64, theta: f64, l: f64, h: f64, keep: bool) -> (f64, f64, Vec<(f64, f64)>) {
    // (r, z, beta)
    let mut y = [b, h, theta - FRAC_PI_2];
    let r_m = b + 4.0 * l;
    let f = |y: &[f64; 3]| [y[2].cos(), y[2].sin(), y[1] / (l * l) - y[2].sin() / y[0]];
    let mut profile = Vec::new();
    if keep {
        profile.push((y[0], y[1]));
    }
    let max_steps = 10_000_000usize;
    let mut steps = 0usize;
    while r_m - y[0] > 1e-12 * l {
        let mut ds = (4e-3 * l).min(0.02 * y[0]);
        let c = y[2].cos();
        if c > 0.0 && y[0] + ds * c > r_m {
            // Land (to first order) on r_m.
            ds = (r_m - y[0]) / c;
        }
        let step = |y: &[f64; 3], k: &[f64; 3], h: f64| {
            [y[0] + h * k[0], y[1] + h * k[1], y[2] + h * k[2]]
        };
        let k1 = f(&y);
        let k2 = f(&step(&y, &k1, 0.5 * ds));
        let k3 = f(&step(&y, &k2, 0.5 * ds));
        let k4 = f(&step(&y, &k3, ds));
        for i in 0..3 {
            y[i] += ds / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        // Turned back towards the axis: curled up (beta >= 90 deg) or down.
        if y[2].cos() <= 0.0 {
            return (y[2].signum(), 0.0, profile);
        }
        // Run off far above or below the level.
        if y[1].abs() > 10.0 * l {
            return (y[1].signum(), 0.0, profile);
        }
        if keep {
            profile.push((y[0], y[1]));
        }
        steps += 1;
        if steps > max_steps {
            return (y[2].signum(), 0.0, profile);
        }
    }
    let x = y[0] / l;
    let (k0, k1) = (bessel_k0(x), bessel_k1(x));
    (y[2].tan() + y[1] * k1 / (l * k0), y[1] / k0, profile)
}

#[cfg(test)]
mod tests {
    use super::FibreMeniscus;

    /// The `fibre_height` rows of `meniscus_plate_fibre.csv`: (theta [deg], b, h) in
    /// capillary lengths.
    fn fibre_rows() -> Vec<(f64, f64, f64)> {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../shared/reference/meniscus_plate_fibre.csv");
        let text =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        text.lines()
            .filter(|line| !line.trim_start().starts_with('#'))
            .filter_map(|line| {
                let cells: Vec<&str> = line.split(',').map(str::trim).collect();
                if cells.first() != Some(&"fibre_height") {
                    return None;
                }
                let num = |k: usize| cells[k].parse::<f64>().expect("a number");
                Some((num(1), num(3), num(4)))
            })
            .collect()
    }

    /// Every `fibre_height` row of the reference table: the shooting reproduces the
    /// tabulated contact height (measured: within 6.0e-5 relative of every row, the
    /// largest at b = 0.01, 60 deg; the heights here are converged to 1e-8 in the step and
    /// in r_m, so the rest is the table's own error).
    #[test]
    fn reproduces_the_fibre_table() {
        let rows = fibre_rows();
        assert_eq!(rows.len(), 18, "the table's fibre rows");
        let mut worst = 0.0f64;
        for (theta, b, h) in rows {
            let m = FibreMeniscus::new(b, theta.to_radians(), 1.0).expect("a meniscus");
            let rel = (m.height - h).abs() / h.abs();
            worst = worst.max(rel);
            assert!(rel < 1e-4, "theta {theta} b {b}: {} against {h}", m.height);
            // The profile starts at the contact line and decays.
            assert_eq!(m.profile[0], (b, m.height));
            assert!(m.height_at(b + 8.0).unwrap().abs() < 1e-3 * h);
        }
        eprintln!("fibre table: worst relative difference {worst:.3e}");
    }

    /// A 90 degree contact angle leaves the interface flat; theta and 180 - theta give
    /// opposite menisci.
    #[test]
    fn flat_at_ninety_and_antisymmetric() {
        for b in [0.05, 1.0] {
            let m = FibreMeniscus::new(b, 90f64.to_radians(), 1.0).expect("a meniscus");
            assert_eq!(m.height, 0.0);
            assert!(m.amplitude.abs() < 1e-12);
            assert!(m.profile.iter().all(|p| p.1.abs() < 1e-12));
            for theta in [0.0f64, 30.0, 60.0, 80.0] {
                let a = FibreMeniscus::new(b, theta.to_radians(), 1.0).unwrap();
                let c = FibreMeniscus::new(b, (180.0 - theta).to_radians(), 1.0).unwrap();
                assert!(a.height > 0.0 && c.height < 0.0, "{theta}");
                assert!(
                    (a.height + c.height).abs() < 1e-9 * a.height,
                    "{theta} at b {b}: {} and {}",
                    a.height,
                    c.height
                );
            }
        }
    }

    /// A wide fibre (b = 30) rises nearly as high as a plate, sqrt(2(1 - sin theta))
    /// (measured: 1.4 % below it at 0 deg, 1.5 % at 30, 1.6 % at 60 and 120).
    #[test]
    fn wide_fibre_tends_to_the_plate() {
        for theta in [0.0f64, 30.0, 60.0, 120.0] {
            let t = theta.to_radians();
            let m = FibreMeniscus::new(30.0, t, 1.0).expect("a meniscus");
            let plate = (2.0 * (1.0 - t.sin())).sqrt() * t.cos().signum();
            let rel = (m.height - plate).abs() / plate.abs();
            assert!(rel < 0.02, "{theta}: {} against {plate}", m.height);
            // Below the plate's height (the hoop curvature lowers it).
            assert!(m.height.abs() < plate.abs());
        }
    }

    /// The tail continues the profile at its end, and the mean over a tiny square is
    /// the height at its centre; none inside the fibre.
    #[test]
    fn height_at_and_mean_over() {
        let l = 2.0;
        let m = FibreMeniscus::new(0.3, 40f64.to_radians(), l).expect("a meniscus");
        let last = *m.profile.last().unwrap();
        assert!((last.0 - (0.3 + 4.0 * l)).abs() < 1e-6);
        let tol = 1e-6 * last.1.abs();
        let before = m.height_at(last.0 * (1.0 - 1e-9)).unwrap();
        let after = m.height_at(last.0 * (1.0 + 1e-9)).unwrap();
        assert!((before - last.1).abs() < tol, "{before} {}", last.1);
        assert!((after - last.1).abs() < tol, "{after} {}", last.1);
        assert_eq!(m.height_at(0.3), Some(m.height));
        assert_eq!(m.height_at(0.2), None);
        for (cx, cy) in [(0.5, 0.2), (-1.0, 2.0), (6.0, 5.0)] {
            let d = 1e-6;
            let mean = m.mean_over(cx - d, cx + d, cy - d, cy + d, 4).unwrap();
            let at = m.height_at(f64::hypot(cx, cy)).unwrap();
            assert!((mean - at).abs() < 1e-8 * at.abs(), "{mean} {at}");
        }
        // Inside the fibre: nothing; straddling it: only the outside sub-points.
        assert_eq!(m.mean_over(-0.1, 0.1, -0.1, 0.1, 8), None);
        let straddle = m.mean_over(-0.4, 0.4, -0.4, 0.4, 40).unwrap();
        assert!(straddle > 0.0 && straddle <= m.height);
    }

    /// The weight of the raised liquid balances the wetting force on the fibre:
    /// $\int_b^\infty r z\,dr / \ell^2 = b\cos\theta$ (the profile by the trapezoidal
    /// rule, the tail exactly, $\int_{r_m}^\infty r K_0(r/\ell)dr = \ell r_m K_1(r_m/\ell)$;
    /// measured: within 4e-7 relative).
    #[test]
    fn raised_weight_balances_the_wetting_force() {
        for (b, theta, l) in [(0.1, 0.0f64, 1.0), (0.5, 45.0, 1.0), (1.0, 120.0, 2.0)] {
            let t = theta.to_radians();
            let m = FibreMeniscus::new(b, t, l).expect("a meniscus");
            let p = &m.profile;
            let body: f64 = p
                .windows(2)
                .map(|w| 0.5 * (w[0].0 * w[0].1 + w[1].0 * w[1].1) * (w[1].0 - w[0].0))
                .sum();
            let r_m = p.last().unwrap().0;
            let tail = m.amplitude * l * r_m * super::bessel_k1(r_m / l);
            let weight = (body + tail) / (l * l);
            let wetting = b * t.cos();
            assert!(
                (weight - wetting).abs() < 1e-5 * wetting.abs(),
                "{theta} at b {b}: {weight} against {wetting}"
            );
        }
    }
}
