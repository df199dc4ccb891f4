//! The axisymmetric Young–Laplace meniscus around a sphere held with its centre at a
//! given height above the far-field level, with gravity (the exact solution behind
//! `float_fixed_sphere_force.csv`, computed here for any height and angle): the
//! reference for the capillary force beyond the table's rows and for the meniscus's
//! shape, which localises an error in the force to the interface itself.
//!
//! Lengths in the sphere's radius $R$, $\ell = \ell_c / R$ the capillary length, $z$ up,
//! liquid below, the far-field level at $z = 0$. The contact line sits at the polar
//! angle $\phi$ from the bottom pole: $r_c = \sin\phi$, $z_c = z_s - \cos\phi$, where the
//! interface leaves the sphere inclined by $\psi = \theta + \phi - \pi$ ($\psi > 0$: it rises
//! away from the sphere). In arc length $s$ along the meridian the interface obeys
//! $$ r' = \cos\beta,\quad z' = \sin\beta,\quad \beta' = z/\ell^2 - \sin\beta / r $$
//! ($\sigma\kappa = \Delta\rho g z$), integrated by RK4 from the contact line to
//! $r_m = r_c + 4\ell$, where it must join the decaying linear tail $A K_0(r/\ell)$:
//! $z' + z K_1(r_m/\ell) / (\ell K_0(r_m/\ell)) = 0$. $\phi$ is found by bisection on that
//! residual (an interface that leaves too steeply runs off upwards, too shallowly
//! downwards). Reported: $\phi$, $\psi$, the vertical capillary force
//! $F_{cap}/(2\pi\sigma R) = \sin\phi\sin\psi$, $z_c$, the tail's amplitude $A$ and the
//! profile $z(r)$.

use super::floating::{bessel_k0, bessel_k1};

/// The meniscus of a held sphere (module doc).
#[derive(Debug, Clone)]
pub struct HeldMeniscus {
    /// The contact line's polar angle from the bottom pole [rad].
    pub phi: f64,
    /// The interface's inclination at the contact line [rad].
    pub psi: f64,
    /// The contact line's height above the far-field level [R].
    pub z_contact: f64,
    /// The vertical capillary force [2 pi sigma R].
    pub force: f64,
    /// The far-field tail's amplitude $A$ in $z = A K_0(r/\ell)$ [R].
    pub amplitude: f64,
    /// The profile $(r, z)$ from the contact line out to $r_m$ [R].
    pub profile: Vec<(f64, f64)>,
    /// The capillary length [R].
    pub capillary_length: f64,
}

impl HeldMeniscus {
    /// The meniscus at centre height `zs` [R] above the far field, contact angle `theta`
    /// [rad], capillary length `l` [R]; `None` if no contact line gives a decaying
    /// meniscus (the sphere too far above or below the interface).
    pub fn new(zs: f64, theta: f64, l: f64) -> Option<HeldMeniscus> {
        let residual = |phi: f64| shoot(phi, zs, theta, l, false).0;
        // Scan for a sign change of the residual, then bisect.
        let n = 400;
        let eps = 1e-6;
        let at = |k: usize| eps + (std::f64::consts::PI - 2.0 * eps) * k as f64 / n as f64;
        // Every sign change, bisected; of the roots the widest contact line (a sphere
        // whose bottom is above the far field also has a spurious narrow one near its
        // pole, a meniscus that vanishes as the line shrinks to a point).
        let mut phi = None::<f64>;
        let mut prev = residual(at(0));
        for k in 1..=n {
            let g = residual(at(k));
            if prev.signum() != g.signum() {
                let (mut a, mut b) = (at(k - 1), at(k));
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    if residual(m).signum() == prev.signum() {
                        a = m;
                    } else {
                        b = m;
                    }
                }
                let root = 0.5 * (a + b);
                if phi.is_none_or(|p| root.sin() > p.sin()) {
                    phi = Some(root);
                }
            }
            prev = g;
        }
        let phi = phi?;
        let (_, amplitude, profile) = shoot(phi, zs, theta, l, true);
        let psi = theta + phi - std::f64::consts::PI;
        Some(HeldMeniscus {
            phi,
            psi,
            z_contact: zs - phi.cos(),
            force: phi.sin() * psi.sin(),
            amplitude,
            profile,
            capillary_length: l,
        })
    }

    /// The interface's height at distance `r` [R] from the axis (the tail beyond the
    /// integrated profile; `None` inside the contact line).
    pub fn height(&self, r: f64) -> Option<f64> {
        let p = &self.profile;
        let first = p.first()?;
        if r < first.0 {
            return None;
        }
        let last = p.last()?;
        if r >= last.0 {
            return Some(self.amplitude * bessel_k0(r / self.capillary_length));
        }
        let k = p.partition_point(|q| q.0 <= r);
        let (a, b) = (p[k - 1], p[k]);
        Some(a.1 + (b.1 - a.1) * (r - a.0) / (b.0 - a.0))
    }
}

/// Integrates the meniscus from the contact line at `phi` (module doc): the matching
/// residual at $r_m$ (or ±1 if the interface runs off first), the tail's amplitude and,
/// with `keep`, the profile.
fn shoot(phi: f64, zs: f64, theta: f64, l: f64, keep: bool) -> (f64, f64, Vec<(f64, f64)>) {
    let rc = phi.sin();
    let mut y = [rc, zs - phi.cos(), theta + phi - std::f64::consts::PI];
    let r_m = rc + 4.0 * l;
    let ds = (0.02 * rc).clamp(2e-4, 2e-3 * l.max(1.0));
    let f = |y: &[f64; 3]| [y[2].cos(), y[2].sin(), y[1] / (l * l) - y[2].sin() / y[0]];
    let mut profile = Vec::new();
    if keep {
        profile.push((y[0], y[1]));
    }
    let half = std::f64::consts::FRAC_PI_2;
    while y[0] < r_m {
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
        if keep {
            profile.push((y[0], y[1]));
        }
        // Run off: turning back towards the axis or far beyond the sphere's scale.
        if y[2].abs() >= half || y[1].abs() > 10.0 * l.max(1.0) {
            return (y[1].signum(), 0.0, profile);
        }
    }
    let x = y[0] / l;
    let (k0, k1) = (bessel_k0(x), bessel_k1(x));
    (y[2].tan() + y[1] * k1 / (l * k0), y[1] / k0, profile)
}

#[cfg(test)]
mod tests {
    use super::HeldMeniscus;

    /// The rows of `float_fixed_sphere_force.csv` at B = 0.1 (theta, phi, zs, F_cap),
    /// published figures of the reference table: the solver finds the tabulated contact
    /// line and force from the tabulated height.
    #[test]
    fn reproduces_the_held_sphere_table() {
        let rows = [
            (90.0, 50.0, 1.512148, -0.492404),
            (90.0, 60.0, 1.201655, -0.433013),
            (90.0, 70.0, 0.832425, -0.321394),
            (90.0, 80.0, 0.425455, -0.171010),
            (90.0, 110.0, -0.832425, 0.321394),
            (60.0, 100.0, 0.327616, -0.336824),
            (60.0, 130.0, -0.865921, 0.133022),
            (60.0, 150.0, -1.390931, 0.250000),
        ];
        let l = (1.0f64 / 0.1).sqrt();
        for (theta, phi, zs, force) in rows {
            let m = HeldMeniscus::new(zs, f64::to_radians(theta), l).expect("a meniscus");
            assert!(
                (m.phi.to_degrees() - phi).abs() < 0.05,
                "{theta} deg at {zs}: phi {} against {phi}",
                m.phi.to_degrees()
            );
            assert!(
                (m.force - force).abs() < 1e-3,
                "{theta} at {zs}: {}",
                m.force
            );
            // The profile starts at the contact line and decays.
            assert!((m.height(m.phi.sin()).unwrap() - m.z_contact).abs() < 1e-12);
            let far = m.height(8.0 * l).unwrap().abs();
            assert!(far < 1e-3 * m.z_contact.abs().max(0.01), "{far}");
        }
    }

    /// A sphere at its flat-interface height (zs = -cos theta) leaves the interface flat.
    #[test]
    fn flat_at_the_flat_interface_height() {
        for theta in [60.0f64, 90.0, 120.0] {
            let t = theta.to_radians();
            let m = HeldMeniscus::new(-t.cos(), t, 3.0).expect("a meniscus");
            assert!(m.force.abs() < 1e-6, "{theta}: {}", m.force);
            assert!(m.amplitude.abs() < 1e-6, "{theta}: {}", m.amplitude);
        }
    }
}
