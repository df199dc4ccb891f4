//! Materials and pair properties of the Hertz–Mindlin contact law, computed once.
//!
//! Effective moduli of two bodies (Di Renzo & Di Maio 2004, Chem. Eng. Sci. 59, 525):
//! $$ \frac{1}{E^*} = \frac{1-\nu_1^2}{E_1} + \frac{1-\nu_2^2}{E_2}, \qquad
//!    \frac{1}{G^*} = \frac{2(2-\nu_1)(1+\nu_1)}{E_1} + \frac{2(2-\nu_2)(1+\nu_2)}{E_2}. $$
//!
//! **Damping from the restitution coefficient.** The normal force is
//! $F_n = \tfrac43 E^*\sqrt{R^*}\,\delta^{3/2} - \eta\sqrt{m^* S_n}\,\dot\delta$ with
//! $S_n = 2E^*\sqrt{R^*\delta}$ (damping $\propto\delta^{1/4}$, Tsuji et al. 1992, Powder
//! Technol. 71, 239) and
//! $$ \eta = -2\sqrt{5/6}\,\beta,\qquad \beta = \frac{\ln e}{\sqrt{\ln^2 e + \pi^2}} $$
//! (the form LIGGGHTS and EDEM use). Scaling $\delta = \delta_0 x$,
//! $t = (\delta_0/v_0)\tau$ with $\delta_0 = (m^* v_0^2 / k)^{2/5}$,
//! $k = \tfrac43E^*\sqrt{R^*}$, turns an impact into
//! $$ x'' + a\,x^{1/4}x' + x^{3/2} = 0, \qquad x(0)=0,\ x'(0)=1,\qquad a = \eta\sqrt{3/2}, $$
//! so the restitution coefficient $e = -x'(\tau_c)$ depends on $\eta$ alone, not on the
//! impact velocity, sizes or moduli. [`scaled_impact`] integrates this equation (RK4);
//! the tests check that the closed form above restitutes the input $e$ to 1e-6 over
//! e = 0.05…0.9, so no calibration is needed. The tangential damping uses the same
//! $\eta$ with $S_t = 8G^*\sqrt{R^*\delta}$.

/// A particle or wall material.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// Name used in case files and messages.
    pub name: String,
    /// Density [kg/m³] (unused for walls).
    pub density: f64,
    /// Young's modulus [Pa].
    pub youngs_modulus: f64,
    /// Poisson's ratio [-], in (-1, 0.5).
    pub poisson_ratio: f64,
}

/// Contact law parameters of a pair of materials (one entry per pair, symmetric).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairLaw {
    /// Normal restitution coefficient, in (0, 1].
    pub restitution: f64,
    /// Coulomb friction coefficient, ≥ 0.
    pub friction: f64,
    /// Rolling friction coefficient (constant directional torque model), ≥ 0.
    pub rolling_friction: f64,
}

/// What the contact kernels need for a pair of materials, computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairProps {
    /// Effective Young's modulus $E^*$ [Pa].
    pub e_star: f64,
    /// Effective shear modulus $G^*$ [Pa].
    pub g_star: f64,
    /// Damping ratio $\eta$ (0 for e = 1).
    pub eta: f64,
    /// Coulomb friction coefficient.
    pub friction: f64,
    /// Rolling friction coefficient.
    pub rolling_friction: f64,
    /// Restitution coefficient the damping was derived from.
    pub restitution: f64,
}

/// Why a material or pair law is not physical. Names the material.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MaterialError {
    /// A value outside its physical range.
    #[error("material `{material}`: {key} = {value} {message}")]
    Value {
        /// Material (or `a/b` pair) name.
        material: String,
        /// Key.
        key: &'static str,
        /// Value given.
        value: f64,
        /// The allowed range.
        message: &'static str,
    },
}

impl Material {
    /// Checks the physical ranges: E > 0, −1 < ν < 0.5, ρ > 0.
    pub fn validate(&self) -> Result<(), MaterialError> {
        let bad = |key, value, message| MaterialError::Value {
            material: self.name.clone(),
            key,
            value,
            message,
        };
        if !(self.youngs_modulus > 0.0 && self.youngs_modulus.is_finite()) {
            return Err(bad("youngs_modulus", self.youngs_modulus, "must be > 0"));
        }
        if !(self.poisson_ratio > -1.0 && self.poisson_ratio < 0.5) {
            return Err(bad(
                "poisson_ratio",
                self.poisson_ratio,
                "must be in (-1, 0.5)",
            ));
        }
        if !(self.density > 0.0 && self.density.is_finite()) {
            return Err(bad("density", self.density, "must be > 0"));
        }
        Ok(())
    }

    /// Shear modulus $G = E / (2(1+\nu))$ [Pa].
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Rayleigh time step of a sphere of radius `r` of this material (paper Eq. 46,
    /// Li, Xu & Thornton 2005, without the safety factor):
    /// $\Delta t_R = \pi R\sqrt{\rho/G}/(0.1631\nu + 0.8766)$.
    /// (The paper prints $\sqrt{2\rho(1+\nu)}$ without the division by $E$; $\rho/G =
    /// 2\rho(1+\nu)/E$ is the dimensionally right form.)
    pub fn rayleigh_time(&self, r: f64) -> f64 {
        std::f64::consts::PI * r * (self.density / self.shear_modulus()).sqrt()
            / (0.1631 * self.poisson_ratio + 0.8766)
    }
}

impl PairLaw {
    /// Checks 0 < e ≤ 1, μ ≥ 0, μ_r ≥ 0. `pair` names the two materials.
    pub fn validate(&self, pair: &str) -> Result<(), MaterialError> {
        let bad = |key, value, message| MaterialError::Value {
            material: pair.to_string(),
            key,
            value,
            message,
        };
        if !(self.restitution > 0.0 && self.restitution <= 1.0) {
            return Err(bad("restitution", self.restitution, "must be in (0, 1]"));
        }
        if !(self.friction >= 0.0 && self.friction.is_finite()) {
            return Err(bad("friction", self.friction, "must be >= 0"));
        }
        if !(self.rolling_friction >= 0.0 && self.rolling_friction.is_finite()) {
            return Err(bad(
                "rolling_friction",
                self.rolling_friction,
                "must be >= 0",
            ));
        }
        Ok(())
    }
}

impl PairProps {
    /// Pair properties of materials `a` and `b` under `law`.
    pub fn new(a: &Material, b: &Material, law: &PairLaw) -> PairProps {
        let (e1, n1, e2, n2) = (
            a.youngs_modulus,
            a.poisson_ratio,
            b.youngs_modulus,
            b.poisson_ratio,
        );
        let e_star = 1.0 / ((1.0 - n1 * n1) / e1 + (1.0 - n2 * n2) / e2);
        let g_star =
            1.0 / (2.0 * (2.0 - n1) * (1.0 + n1) / e1 + 2.0 * (2.0 - n2) * (1.0 + n2) / e2);
        let eta = damping_ratio(law.restitution);
        PairProps {
            e_star,
            g_star,
            eta,
            friction: law.friction,
            rolling_friction: law.rolling_friction,
            restitution: law.restitution,
        }
    }
}

/// The damping ratio $\eta = -2\sqrt{5/6}\,\ln e/\sqrt{\ln^2 e+\pi^2}$ (0 for e = 1).
pub fn damping_ratio(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let l = e.ln();
    -2.0 * (5.0f64 / 6.0).sqrt() * l / (l * l + std::f64::consts::PI.powi(2)).sqrt()
}

/// Restitution coefficient of the scaled damped Hertz impact
/// $x'' + a x^{1/4} x' + x^{3/2} = 0$, $x(0) = 0$, $x'(0) = 1$: $-x'$ when $x$ returns
/// to 0. RK4 with step `h`, the crossing located by cubic Hermite interpolation.
/// Also returns the scaled contact duration $\tau_c$.
pub fn scaled_impact(a: f64, h: f64) -> (f64, f64) {
    let rhs = |x: f64, v: f64| -> f64 {
        let xp = x.max(0.0);
        -a * xp.sqrt().sqrt() * v - xp * xp.sqrt()
    };
    let (mut x, mut v, mut t) = (0.0f64, 1.0f64, 0.0f64);
    loop {
        let (k1x, k1v) = (v, rhs(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, rhs(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, rhs(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, rhs(x + h * k3x, v + h * k3v));
        let xn = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let vn = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if xn <= 0.0 && t > 0.0 {
            // Hermite cubic on [t, t+h] through (x, v) and (xn, vn); find its root.
            let (mut lo, mut hi) = (0.0f64, 1.0f64);
            let p = |s: f64| {
                let (h00, h10, h01, h11) = (
                    2.0 * s.powi(3) - 3.0 * s * s + 1.0,
                    s.powi(3) - 2.0 * s * s + s,
                    -2.0 * s.powi(3) + 3.0 * s * s,
                    s.powi(3) - s * s,
                );
                h00 * x + h10 * h * v + h01 * xn + h11 * h * vn
            };
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if p(mid) > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let s = 0.5 * (lo + hi);
            let vc = v + s * (vn - v);
            return (-vc, t + s * h);
        }
        x = xn;
        v = vn;
        t += h;
        if t > 1e3 {
            // Overdamped: the sphere never leaves (e → 0).
            return (0.0, t);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undamped_scaled_impact_is_elastic_with_hertz_duration() {
        let (e, tc) = scaled_impact(0.0, 1e-4);
        assert!((e - 1.0).abs() < 1e-9, "e = {e}");
        // Hertz: t_c = 2.9432751843 δ_max / v0 and δ_max = (5/4)^{2/5} δ_0 in these units.
        let expected = 2.9432751843247047 * 1.25f64.powf(0.4);
        assert!(
            (tc - expected).abs() < 1e-6,
            "tc = {tc}, expected {expected}"
        );
    }

    #[test]
    fn closed_form_damping_restitutes_input() {
        for &e in &[0.05, 0.1, 0.3, 0.5, 0.7, 0.9, 0.99] {
            let a = damping_ratio(e) * 1.5f64.sqrt();
            let (got, _) = scaled_impact(a, 1e-4);
            assert!((got - e).abs() < 1e-6, "e = {e}: restituted {got}");
        }
        // A 1 % change of η moves e by more than 1e-3: the check above resolves it.
        let (got, _) = scaled_impact(1.01 * damping_ratio(0.5) * 1.5f64.sqrt(), 1e-4);
        assert!((got - 0.5).abs() > 1e-3, "{got}");
    }

    #[test]
    fn unphysical_values_are_named() {
        let m = Material {
            name: "glass".into(),
            density: 2500.0,
            youngs_modulus: 1e7,
            poisson_ratio: 0.5,
        };
        let err = m.validate().unwrap_err().to_string();
        assert!(
            err.contains("glass") && err.contains("poisson_ratio"),
            "{err}"
        );
        let law = PairLaw {
            restitution: 1.2,
            friction: 0.3,
            rolling_friction: 0.0,
        };
        let err = law.validate("glass/steel").unwrap_err().to_string();
        assert!(
            err.contains("glass/steel") && err.contains("restitution"),
            "{err}"
        );
        let neg = Material {
            youngs_modulus: -1.0,
            poisson_ratio: 0.3,
            ..m
        };
        assert!(neg
            .validate()
            .unwrap_err()
            .to_string()
            .contains("youngs_modulus"));
    }

    #[test]
    fn rayleigh_time_of_table_a1() {
        // R = 5 µm, ρ = 2500, E = 1e7, ν = 0.29 (paper Table A.1).
        let m = Material {
            name: "a1".into(),
            density: 2500.0,
            youngs_modulus: 1e7,
            poisson_ratio: 0.29,
        };
        // G = E / (2 (1 + ν)) = 3.876e6 Pa; π R sqrt(ρ/G) / (0.1631 ν + 0.8766) = 4.3179e-7 s.
        let dt = m.rayleigh_time(5e-6);
        assert!((dt - 4.317926e-7).abs() < 1e-12, "dt_R = {dt}");
    }
}
