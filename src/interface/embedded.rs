//! Solids inside the mesh that the interface meets at a contact angle (resolved
//! particles), for the height functions ([`super::heights`]): the ghost height of a
//! lateral column across a sphere, so that the interface continued into it meets the
//! sphere at the angle (Afkhami & Bussmann 2008's wall ghost, with the wall where the
//! sphere's surface cuts the interface).

use crate::mesh::Vec3;

/// Most fixed-point passes of an embedded ghost ([`embedded_ghost`]).
const PASSES: usize = 20;

/// A solid inside the mesh that the interface meets at a contact angle: a sphere (a
/// resolved particle) or an infinite cylinder (a fixed fibre).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solid {
    /// Centre [m] (a point of a cylinder's axis).
    pub centre: Vec3,
    /// Radius [m].
    pub radius: f64,
    /// $\cos\theta$ of the contact angle, measured in the liquid.
    pub cos_theta: f64,
    /// A cylinder's unit axis; `None`: a sphere.
    pub axis: Option<Vec3>,
}

impl Solid {
    /// The offset of `x` from the centre (a sphere) or from the axis (a cylinder).
    fn radial(&self, x: &Vec3) -> Vec3 {
        let d = x - self.centre;
        match self.axis {
            None => d,
            Some(a) => d - d.dot(&a) * a,
        }
    }

    /// The signed distance of `x` to the surface [m], negative inside.
    pub fn distance(&self, x: &Vec3) -> f64 {
        self.radial(x).norm() - self.radius
    }

    /// The outward normal at a point `x` of the surface (unit there: the offset over
    /// the radius).
    pub fn normal(&self, x: &Vec3) -> Vec3 {
        self.radial(x) / self.radius
    }
}

/// The ghost height (relative to the cell's, `step` along `u`) of a lateral column across
/// solid `s`, or `None` if the interface from the cell's point `p0` does not reach the
/// solid within the step. The interface is the parabola $h(\xi) = \beta\xi + \gamma\xi^2$
/// along `u` through the other side's height `hm` (at $-a$) whose slope where it meets
/// the sphere is the contact angle's: with $\mathbf m$ the sphere's outward normal there,
/// $\hat{\mathbf n}\cdot\mathbf m = \cos\theta$ for the normal out of the liquid
/// $\hat{\mathbf n} = \pm(-h_\xi, -h_o, 1)/N$ ($h_o$ the slope along the other lateral
/// axis), the root of the quadratic in $h_\xi$ on the right side, nearest the current
/// slope. The contact point and the parabola are found together by fixed-point passes
/// (to 1e-10 of the step, at most `PASSES`) (Afkhami & Bussmann 2008's ghost, with the wall where the particle's surface
/// cuts the interface). `beyond` is the side column's own height (NaN: none), `slope`
/// the interface's slope along `u` from its normal.
#[allow(clippy::too_many_arguments)]
pub(super) fn embedded_ghost(
    s: &Solid,
    p0: Vec3,
    u: Vec3,
    e_d: Vec3,
    e_o: Vec3,
    step: f64,
    beyond: f64,
    a: f64,
    hm: f64,
    slope: f64,
    other: f64,
    below: f64,
) -> Option<f64> {
    if !hm.is_finite() || s.distance(&p0) > 2.0 * step {
        return None;
    }
    let outside = |xi: f64, beta: f64, gamma: f64| {
        let p = p0 + xi * u + (beta * xi + gamma * xi * xi) * e_d;
        s.distance(&p)
    };
    // The first guess: the straight line to the side's height, else along the normal.
    let (mut beta, mut gamma) = if beyond.is_finite() {
        (beyond / step, 0.0)
    } else {
        (slope, 0.0)
    };
    let c = below * s.cos_theta;
    let mut last = f64::NAN;
    for pass in 0..PASSES {
        if outside(step, beta, gamma) >= 0.0 {
            if pass == 0 {
                return None;
            }
            break;
        }
        let (mut lo, mut hi) = (0.0, step);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if outside(mid, beta, gamma) >= 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let xi = 0.5 * (lo + hi);
        let p = p0 + xi * u + (beta * xi + gamma * xi * xi) * e_d;
        let m = s.normal(&p);
        let (mt, b) = (m.dot(&u), m.dot(&e_d) - other * m.dot(&e_o));
        let q2 = 1.0 + other * other;
        let (qa, qb, qc) = (mt * mt - c * c, -2.0 * mt * b, b * b - c * c * q2);
        let now = beta + 2.0 * gamma * xi;
        let roots = if qa.abs() < 1e-12 {
            if qb.abs() < 1e-12 {
                return None;
            }
            [-qc / qb, f64::NAN]
        } else {
            // (At 90 deg the discriminant is zero: round-off may take it below.)
            let disc = qb * qb - 4.0 * qa * qc;
            let disc = if disc < 0.0 && disc > -1e-12 * (qb * qb + (4.0 * qa * qc).abs()) {
                0.0
            } else {
                disc
            };
            if disc < 0.0 {
                return None;
            }
            let r = disc.sqrt();
            [(-qb + r) / (2.0 * qa), (-qb - r) / (2.0 * qa)]
        };
        let valid = |h: f64| {
            let lhs = -mt * h + b;
            c.abs() < 1e-12 || lhs * c > 0.0
        };
        let contact = roots
            .into_iter()
            .filter(|&h| h.is_finite() && valid(h))
            .min_by(|x, y| (x - now).abs().total_cmp(&(y - now).abs()))?;
        gamma = (hm + contact * a) / (a * a + 2.0 * xi * a);
        beta = contact - 2.0 * gamma * xi;
        if (xi - last).abs() < 1e-10 * step {
            break;
        }
        last = xi;
    }
    Some(beta * step + gamma * step * step)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interface::heights::three_point;

    /// The ghost of the cell at `p0` towards `u` (z up, y the other lateral axis, the
    /// other side `a` away at height `hm`), and where the parabola through the three
    /// heights meets the sphere: (contact point, slope there).
    fn ghost_contact(
        s: &Solid,
        p0: Vec3,
        u: Vec3,
        hm: f64,
        slope: f64,
        other: f64,
        below: f64,
    ) -> Option<(Vec3, f64)> {
        let (step, a, e_d, e_o) = (0.25, 0.25, Vec3::z(), Vec3::y());
        let g = embedded_ghost(
            s,
            p0,
            u,
            e_d,
            e_o,
            step,
            f64::NAN,
            a,
            hm,
            slope,
            other,
            below,
        )?;
        let (_, curv) = three_point(a, step, hm, 0.0, g);
        let gamma = 0.5 * curv;
        let beta = (g - gamma * step * step) / step;
        let at = |xi: f64| p0 + xi * u + (beta * xi + gamma * xi * xi) * e_d;
        let (mut lo, mut hi) = (0.0, step);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if (at(mid) - s.centre).norm() >= s.radius {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some((at(lo), beta + 2.0 * gamma * lo))
    }

    #[test]
    fn embedded_ghost_meets_the_sphere_at_the_contact_angle() {
        let s0 = Solid {
            centre: Vec3::zeros(),
            radius: 1.0,
            cos_theta: 0.0,
            axis: None,
        };
        let (u, e_d, e_o) = (-Vec3::x(), Vec3::z(), Vec3::y());
        let (hm, other) = (-0.03, 0.05);
        for below in [1.0, -1.0] {
            for theta in [60f64, 90.0, 120.0] {
                let s = Solid {
                    cos_theta: theta.to_radians().cos(),
                    ..s0
                };
                let p0 = Vec3::new(1.15, 0.0, -0.2);
                let (p, slope) = ghost_contact(&s, p0, u, hm, 0.1, other, below)
                    .unwrap_or_else(|| panic!("theta {theta} below {below}: no ghost"));
                let m = (p - s.centre) / s.radius;
                let n = (below * (e_d - slope * u - other * e_o)).normalize();
                assert!(
                    (n.dot(&m) - s.cos_theta).abs() < 1e-8,
                    "theta {theta}, below {below}: n.m {} against cos theta {}",
                    n.dot(&m),
                    s.cos_theta
                );
            }
        }
        // Short of the sphere: no ghost.
        let far = Vec3::new(1.6, 0.0, -0.2);
        assert!(ghost_contact(&s0, far, u, hm, 0.0, other, 1.0).is_none());
    }

    #[test]
    fn embedded_ghost_of_a_flat_wall_is_afkhami_bussmanns_slope() {
        // A sphere so large it is the plane x = 0.1 near the cell: the slope towards the
        // wall where the interface meets it is cot(theta) sqrt(1 + h_o^2) (liquid below).
        let big = 1e7;
        for theta in [30f64, 60.0, 120.0] {
            let s = Solid {
                centre: Vec3::new(0.1 + big, 0.0, 0.0),
                radius: big,
                cos_theta: theta.to_radians().cos(),
                axis: None,
            };
            let (hm, other) = (0.02, 0.1);
            let (_, slope) =
                ghost_contact(&s, Vec3::zeros(), Vec3::x(), hm, 0.0, other, 1.0).unwrap();
            let want = (1.0 + other * other).sqrt() / theta.to_radians().tan();
            assert!(
                (slope - want).abs() < 1e-6,
                "theta {theta}: slope {slope} against {want}"
            );
        }
    }
}
