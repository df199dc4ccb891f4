//! Van der Waals attraction between two spheres (paper Eq. A.1, Hamaker 1937; Yang, Zou &
//! Yu 2000) and between a sphere and a wall (Eq. A.2, Abbasfard et al. 2016):
//! $$ F_{ij} = \frac{H_a}{6}\,
//!    \frac{64R_i^3R_j^3(h+R_i+R_j)}{(h^2+2R_ih+2R_jh)^2\,(h^2+2R_ih+2R_jh+4R_iR_j)^2},
//!    \qquad F_{pw} = \frac{H_aR_i}{6h^2}, $$
//! attractive, with the surface separation $h$ replaced by $h_{min}$ below the cut-off
//! $h_{min}$ (so the force is constant there, in contact too), and the Hamaker constant
//! either given or from the surface energy, $H_a = 24\pi\gamma_s h_{min}^2$ (Eq. A.3,
//! Götzinger & Peukert 2003). Beyond `range` the force is taken as zero: the neighbour
//! search has to look that far, so keep it a fraction of the radius.

/// Parameters of the van der Waals model, present only when a case asks for it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VanDerWaals {
    /// Hamaker constant $H_a$ [J].
    pub hamaker: f64,
    /// Cut-off separation $h_{min}$ [m].
    pub h_min: f64,
    /// Largest separation with a force [m].
    pub range: f64,
}

impl VanDerWaals {
    /// Hamaker constant from the surface energy density (Eq. A.3) [J].
    pub fn hamaker_from_surface_energy(surface_energy: f64, h_min: f64) -> f64 {
        24.0 * std::f64::consts::PI * surface_energy * h_min * h_min
    }

    /// Attraction magnitude between spheres `ri`, `rj` at separation `h` (Eq. A.1) [N].
    #[inline]
    pub fn particle_particle(&self, h: f64, ri: f64, rj: f64) -> Option<f64> {
        if h > self.range {
            return None;
        }
        let h = h.max(self.h_min);
        let a = h * h + 2.0 * ri * h + 2.0 * rj * h;
        let b = a + 4.0 * ri * rj;
        Some(self.hamaker / 6.0 * 64.0 * ri.powi(3) * rj.powi(3) * (h + ri + rj) / (a * a * b * b))
    }

    /// Attraction magnitude between a sphere `r` and a wall at separation `h` (Eq. A.2) [N].
    #[inline]
    pub fn particle_wall(&self, h: f64, r: f64) -> Option<f64> {
        if h > self.range {
            return None;
        }
        let h = h.max(self.h_min);
        Some(self.hamaker * r / (6.0 * h * h))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_spheres_tend_to_the_plate_limit() {
        // For R_j → ∞, Eq. A.1 becomes the sphere–plate force of Eq. A.2.
        let v = VanDerWaals {
            hamaker: 1e-19,
            h_min: 1e-12,
            range: 1.0,
        };
        // Corrections are O(h/R) = 1e-4 here.
        let f = v.particle_particle(1e-10, 1e-6, 1e3).unwrap();
        let g = v.particle_wall(1e-10, 1e-6).unwrap();
        assert!((f - g).abs() < 1e-3 * g, "{f} vs {g}");
        // Close equal spheres: Derjaguin, H R / (12 h²).
        let f = v.particle_particle(2e-9, 1e-5, 1e-5).unwrap();
        let d = 1e-19 * 1e-5 / (12.0 * 4e-18);
        assert!((f - d).abs() < 1e-3 * d, "{f} vs {d}");
    }

    #[test]
    fn constant_below_cutoff_and_zero_beyond_range() {
        let v = VanDerWaals {
            hamaker: 1e-19,
            h_min: 1e-8,
            range: 1e-6,
        };
        let at = v.particle_particle(1e-8, 5e-6, 5e-6).unwrap();
        assert_eq!(v.particle_particle(1e-9, 5e-6, 5e-6).unwrap(), at);
        assert_eq!(v.particle_particle(-1e-7, 5e-6, 5e-6).unwrap(), at);
        assert!(v.particle_particle(1.1e-6, 5e-6, 5e-6).is_none());
        assert!(v.particle_wall(2e-6, 5e-6).is_none());
    }

    #[test]
    fn hamaker_of_table_a1() {
        // γ_s = 0.86e-3 J/m², h_min = 1e-8 m: H_a = 24 π γ_s h_min² = 6.4843e-18 J.
        let h = VanDerWaals::hamaker_from_surface_energy(0.86e-3, 1e-8);
        assert!((h - 6.484247e-18).abs() < 1e-23, "{h}");
    }
}
