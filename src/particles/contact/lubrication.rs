//! Lubrication correction for gaps the mesh does not resolve (the paper has
//! none and reports its Re = 1.5 settling curve too fast near the wall).
//!
//! When two surfaces approach through a viscous liquid, the film between them is
//! squeezed out with a normal force that grows like the inverse gap $\delta$; to
//! leading order (Brenner 1961 for a sphere and a plane, Cox & Brenner 1967 for two
//! spheres; Kim & Karrila, *Microhydrodynamics*, ch. 9)
//! $$ F = -6\pi\mu\,R^{*2}\,\frac{v_n}{\delta}, \qquad R^* = \frac{R_iR_j}{R_i+R_j}
//!    \ (\text{wall: } R^* = R_i), $$
//! with $v_n$ the normal relative velocity (negative when approaching). A resolved
//! simulation gets this force right while the gap spans a couple of cells and misses it
//! below, so only the part beyond a cut-off $\delta_c$ is added (Kempe & Fröhlich 2012
//! use the same construction):
//! $$ F_{lub} = -6\pi\mu R^{*2}\,v_n\left(\frac1{\max(\delta,\delta_{min})} -
//!    \frac1{\delta_c}\right), \qquad \delta < \delta_c, $$
//! and nothing at $\delta \ge \delta_c$. $\delta_{min}$ (surface roughness) keeps the
//! force finite in contact, where the Hertz–Mindlin law takes over. The damping
//! coefficient is capped at $m^*/\Delta t^{DEM}$ so that the explicit DEM step stays
//! stable (it bites only at gaps of about $10^{-3}R$). Normal force only: the
//! tangential (logarithmic) terms are left out.

use std::f64::consts::PI;

/// Lubrication model of a coupled run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lubrication {
    /// Liquid viscosity $\mu$ [Pa s].
    pub viscosity: f64,
    /// Cut-off gap $\delta_c$ [m] (the gap the mesh still resolves).
    pub cutoff: f64,
    /// Smallest gap $\delta_{min}$ [m].
    pub min_gap: f64,
}

impl Lubrication {
    /// Normal force on body `i` along the normal from `j` (or the wall) to `i`, for a
    /// gap `gap`, effective radius `r_eff`, normal relative velocity `v_n` and effective
    /// mass `m_eff` (with the DEM step `dt` for the stability cap) [N].
    #[inline]
    pub fn force(&self, gap: f64, r_eff: f64, v_n: f64, m_eff: f64, dt: f64) -> Option<f64> {
        if gap >= self.cutoff {
            return None;
        }
        let g = gap.max(self.min_gap);
        let c = 6.0 * PI * self.viscosity * r_eff * r_eff * (1.0 / g - 1.0 / self.cutoff);
        Some(-c.min(m_eff / dt) * v_n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brenner_leading_order_with_the_cut_off_removed() {
        let l = Lubrication {
            viscosity: 0.1,
            cutoff: 1e-3,
            min_gap: 1e-6,
        };
        let (r, v) = (1e-3, -0.01);
        // Far gap: none; at the cut-off it vanishes continuously.
        assert!(l.force(1e-3, r, v, 1.0, 1e-9).is_none());
        assert!(l.force(0.999e-3, r, v, 1.0, 1e-9).unwrap().abs() < 1e-6);
        // Small gap: 6 pi mu R^2 |v| (1/d - 1/d_c), repulsive on approach.
        let f = l.force(1e-5, r, v, 1.0, 1e-9).unwrap();
        let expect = 6.0 * PI * 0.1 * 1e-6 * 0.01 * (1e5 - 1e3);
        assert!((f - expect).abs() < 1e-12 * expect, "{f} vs {expect}");
        // Separating: attractive. Inside contact: the roughness gap.
        assert!(l.force(1e-5, r, -v, 1.0, 1e-9).unwrap() < 0.0);
        let fc = l.force(-1e-5, r, v, 1.0, 1e-9).unwrap();
        assert!((fc - 6.0 * PI * 0.1 * 1e-6 * 0.01 * (1e6 - 1e3)).abs() < 1e-9 * fc);
        // The stability cap m/dt.
        let capped = l.force(1e-6, r, v, 1e-6, 1e-4).unwrap();
        assert!((capped - 1e-6 / 1e-4 * 0.01).abs() < 1e-15);
    }

    /// A sphere released towards a wall against the lubrication force alone decelerates
    /// as the analytic solution m dv/dt = -6 pi mu R^2 v / d (with d' = v) says:
    /// v(d) = v0 - (6 pi mu R^2 / m) ln(d / d0): it stops at d0 exp(v0 m / 6 pi mu R^2)
    /// without touching.
    #[test]
    fn squeeze_film_approach_follows_the_analytic_velocity() {
        let l = Lubrication {
            viscosity: 0.1,
            cutoff: 1.0,
            min_gap: 1e-12,
        };
        let (r, m) = (1e-3, 1e-5);
        let k = 6.0 * PI * 0.1 * r * r / m;
        let (mut d, mut v) = (1e-4, -1e-3);
        let (d0, v0) = (d, v);
        let dt = 1e-7;
        for _ in 0..20000 {
            // Cut-off at 1 m: 1/d_c is negligible.
            let f = l.force(d, r, v, m, dt).unwrap();
            v += dt * f / m;
            d += dt * v;
        }
        let exact = v0 - k * (d / d0).ln();
        let stop = d0 * (v0 / k).exp();
        assert!((v - exact).abs() < 1e-3 * v0.abs(), "{v} vs {exact}");
        assert!(d > stop && d < stop * (1.0 + 1e-3), "{d} vs {stop}");
    }
}
