//! Hertz–Mindlin contact with tangential history and a Coulomb limit (the `hertz`
//! model of LIGGGHTS; Di Renzo & Di Maio 2004, Chem. Eng. Sci. 59, 525):
//! $$ \mathbf F_n = \left(\tfrac43E^*\sqrt{R^*}\,\delta^{3/2} -
//!      \eta\sqrt{S_n m^*}\;\mathbf v_{rel}\cdot\mathbf n\right)\mathbf n,
//!    \qquad S_n = 2E^*\sqrt{R^*\delta}, $$
//! $$ \mathbf F_t = -S_t\,\boldsymbol\xi - \eta\sqrt{S_t m^*}\,\mathbf v_t,
//!    \quad S_t = 8G^*\sqrt{R^*\delta},\quad |\mathbf F_t| \le \mu F_n, $$
//! where $\boldsymbol\xi = \int \mathbf v_t\,dt$ is the tangential spring, rotated into the
//! current tangent plane every step (its length kept). When the trial force exceeds the
//! Coulomb limit the spring is reset to the value that gives $|\mathbf F_t| = \mu F_n$
//! (Luding 2008, Granular Matter 10, 235). The normal force is not clipped at zero
//! (like LIGGGHTS without `limitForce`), which is what the restitution relation of
//! [`crate::particles::material`] assumes. Rolling resistance: constant directional torque,
//! $\mathbf M_r = -\mu_r R^* F_n\,\hat{\boldsymbol\omega}_{rel}$ (Zhou et al. 1999,
//! Physica A 269, 536).

use super::{ContactForce, ContactGeometry};
use crate::particles::material::PairProps;
use crate::particles::Vec3;

/// The contact force on `i`, or `None` (and the spring reset) without overlap.
/// `xi` is the pair's tangential spring [m], updated in place; `dt` the DEM step [s].
#[inline]
pub fn hertz_mindlin(
    g: &ContactGeometry,
    p: &PairProps,
    xi: &mut Vec3,
    dt: f64,
) -> Option<ContactForce> {
    if g.overlap <= 0.0 {
        *xi = Vec3::zeros();
        return None;
    }
    let n = g.normal;
    let sqrt_rd = (g.r_eff * g.overlap).sqrt();
    let s_n = 2.0 * p.e_star * sqrt_rd;
    let vn = g.v_rel.dot(&n);
    let f_elastic = 4.0 / 3.0 * p.e_star * sqrt_rd * g.overlap;
    let f_n = f_elastic - p.eta * (s_n * g.m_eff).sqrt() * vn;
    let mut energy = 0.4 * f_elastic * g.overlap;

    let mut f_t = Vec3::zeros();
    if p.friction > 0.0 {
        let s_t = 8.0 * p.g_star * sqrt_rd;
        let v_t = g.v_rel - vn * n;
        // Rotate the old spring into the current tangent plane, keeping its length.
        let old = xi.norm_squared();
        let mut s = *xi - xi.dot(&n) * n;
        let new = s.norm_squared();
        if new > 0.0 && old > 0.0 {
            s *= (old / new).sqrt();
        }
        s += v_t * dt;
        let gamma_t = p.eta * (s_t * g.m_eff).sqrt();
        let trial = -s_t * s - gamma_t * v_t;
        let limit = p.friction * f_n.max(0.0);
        let mag = trial.norm();
        if mag > limit {
            f_t = if mag > 0.0 {
                trial * (limit / mag)
            } else {
                trial
            };
            s = -(f_t + gamma_t * v_t) / s_t;
        } else {
            f_t = trial;
        }
        *xi = s;
        energy += 0.5 * s_t * s.norm_squared();
    }

    let mut m_r = Vec3::zeros();
    if p.rolling_friction > 0.0 {
        let w = g.omega_rel - g.omega_rel.dot(&n) * n;
        let wn = w.norm();
        if wn > 0.0 {
            m_r = -(p.rolling_friction * g.r_eff * f_n.max(0.0) / wn) * w;
        }
    }
    Some(ContactForce {
        normal: f_n,
        tangential: f_t,
        rolling_torque: m_r,
        elastic_energy: energy,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::material::{Material, PairLaw};

    fn props(e: f64, mu: f64) -> PairProps {
        let m = Material {
            name: "m".into(),
            density: 2500.0,
            youngs_modulus: 1e8,
            poisson_ratio: 0.3,
        };
        PairProps::new(
            &m,
            &m,
            &PairLaw {
                restitution: e,
                friction: mu,
                rolling_friction: 0.0,
            },
        )
    }

    fn geom(overlap: f64, v_rel: Vec3) -> ContactGeometry {
        ContactGeometry {
            normal: Vec3::z(),
            overlap,
            r_eff: 5e-4,
            m_eff: 1e-6,
            v_rel,
            omega_rel: Vec3::zeros(),
        }
    }

    #[test]
    fn elastic_normal_force_is_hertz() {
        let p = props(1.0, 0.0);
        let mut xi = Vec3::zeros();
        let f = hertz_mindlin(&geom(1e-6, Vec3::zeros()), &p, &mut xi, 1e-7).unwrap();
        let expected = 4.0 / 3.0 * p.e_star * (5e-4f64).sqrt() * 1e-9;
        assert!((f.normal - expected).abs() < 1e-12 * expected);
        // E* of two equal bodies is E / (2 (1 - ν²)).
        assert!((p.e_star - 1e8 / (2.0 * 0.91)).abs() < 1e-6);
    }

    #[test]
    fn no_overlap_resets_spring() {
        let p = props(0.5, 0.3);
        let mut xi = Vec3::new(1e-7, 0.0, 0.0);
        assert!(hertz_mindlin(&geom(-1e-9, Vec3::zeros()), &p, &mut xi, 1e-7).is_none());
        assert_eq!(xi, Vec3::zeros());
    }

    #[test]
    fn coulomb_limit_holds_and_opposes_sliding() {
        let p = props(0.5, 0.3);
        let mut xi = Vec3::zeros();
        let v = Vec3::new(1.0, 0.0, 0.0);
        for _ in 0..1000 {
            let f = hertz_mindlin(&geom(1e-6, v), &p, &mut xi, 1e-6).unwrap();
            assert!(f.tangential.norm() <= 0.3 * f.normal * (1.0 + 1e-12));
            assert!(f.tangential.x < 0.0);
        }
        let f = hertz_mindlin(&geom(1e-6, v), &p, &mut xi, 1e-6).unwrap();
        assert!((f.tangential.norm() - 0.3 * f.normal).abs() < 1e-12 * f.normal);
    }

    #[test]
    fn spring_is_rotated_into_tangent_plane() {
        let p = props(1.0, 10.0);
        let mut xi = Vec3::new(1e-9, 0.0, 1e-9);
        hertz_mindlin(&geom(1e-6, Vec3::zeros()), &p, &mut xi, 1e-7).unwrap();
        assert!(xi.z.abs() < 1e-24 && (xi.norm() - 2f64.sqrt() * 1e-9).abs() < 1e-20);
    }

    /// Constant directional torque: |M_r| = μ_r R* F_n, opposing the rolling part of the
    /// relative angular velocity (the twisting part about n is left alone).
    #[test]
    fn rolling_torque_opposes_rolling() {
        let m = Material {
            name: "m".into(),
            density: 2500.0,
            youngs_modulus: 1e8,
            poisson_ratio: 0.3,
        };
        let law = PairLaw {
            restitution: 1.0,
            friction: 0.0,
            rolling_friction: 0.1,
        };
        let p = PairProps::new(&m, &m, &law);
        let mut g = geom(1e-6, Vec3::zeros());
        g.omega_rel = Vec3::new(3.0, 0.0, 7.0);
        let mut xi = Vec3::zeros();
        let f = hertz_mindlin(&g, &p, &mut xi, 1e-7).unwrap();
        let expected = 0.1 * g.r_eff * f.normal;
        assert!((f.rolling_torque.norm() - expected).abs() < 1e-12 * expected);
        assert!(f.rolling_torque.x < 0.0 && f.rolling_torque.y == 0.0 && f.rolling_torque.z == 0.0);
    }
}
