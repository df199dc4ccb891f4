//! Scalar expressions of space and time in case files, e.g.
//! `"sin(pi*x)*sin(pi*y)*exp(-t)"`: parsed once with `exmex`, evaluated per point.
//!
//! Variables: `x`, `y`, `z` [m], `t` [s]; constant `pi` (also `PI`, `E`). Exact
//! solutions can be differentiated symbolically ([`Expr::laplacian`]) so a manufactured
//! source term need not be written by hand.

use exmex::prelude::*;
use exmex::Differentiate;

use crate::mesh::Vec3;

/// A parsed expression with its variables resolved.
#[derive(Debug, Clone)]
pub struct Expr {
    text: String,
    flat: FlatEx<f64>,
    /// For each variable of `flat`, in exmex's (sorted) order, what it is bound to.
    bind: Vec<Var>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Var {
    X,
    Y,
    Z,
    T,
    Pi,
}

impl Expr {
    /// Parses `text`; unknown variables are an error naming them.
    pub fn parse(text: &str) -> Result<Expr, String> {
        let flat = exmex::parse::<f64>(text).map_err(|e| format!("cannot parse `{text}`: {e}"))?;
        Self::from_flat(text.to_string(), flat)
    }

    fn from_flat(text: String, flat: FlatEx<f64>) -> Result<Expr, String> {
        let mut bind = Vec::new();
        for v in flat.var_names() {
            bind.push(match v.as_str() {
                "x" => Var::X,
                "y" => Var::Y,
                "z" => Var::Z,
                "t" => Var::T,
                "pi" => Var::Pi,
                other => {
                    return Err(format!(
                        "`{text}`: unknown variable `{other}` (allowed: x, y, z, t, pi)"
                    ))
                }
            });
        }
        Ok(Expr { text, flat, bind })
    }

    /// The source text.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// Value at point `p` and time `t`.
    pub fn eval(&self, p: &Vec3, t: f64) -> f64 {
        let mut vals = [0.0; 5];
        for (k, v) in self.bind.iter().enumerate() {
            vals[k] = match v {
                Var::X => p.x,
                Var::Y => p.y,
                Var::Z => p.z,
                Var::T => t,
                Var::Pi => std::f64::consts::PI,
            };
        }
        self.flat.eval(&vals[..self.bind.len()]).unwrap_or(f64::NAN)
    }

    fn partial_of(&self, var: Var) -> Result<Option<FlatEx<f64>>, String> {
        match self.bind.iter().position(|v| *v == var) {
            None => Ok(None),
            Some(i) => self
                .flat
                .clone()
                .partial(i)
                .map(Some)
                .map_err(|e| format!("cannot differentiate `{}`: {e}", self.text)),
        }
    }

    /// $\nabla^2$ of the expression, by symbolic differentiation in x, y and z.
    pub fn laplacian(&self) -> Result<Expr, String> {
        let mut terms = Vec::new();
        for var in [Var::X, Var::Y, Var::Z] {
            if let Some(first) = self.partial_of(var)? {
                let e1 = Expr::from_flat(format!("d({})", self.text), first)?;
                if let Some(second) = e1.partial_of(var)? {
                    terms.push(format!("({})", second.unparse()));
                }
            }
        }
        if terms.is_empty() {
            return Expr::parse("0");
        }
        Expr::parse(&terms.join("+"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn evaluates_with_pi_and_coordinates() {
        let e = Expr::parse("sin(pi*x)*sin(pi*y)*sin(pi*z)").unwrap();
        let v = e.eval(&Vec3::new(0.5, 0.5, 0.5), 0.0);
        assert!((v - 1.0).abs() < 1e-15);
        assert!(Expr::parse("x + q").is_err());
        assert!(Expr::parse("sin(").is_err());
    }

    #[test]
    fn laplacian_of_manufactured_solution() {
        let e = Expr::parse("sin(pi*x)*sin(pi*y)*sin(pi*z)").unwrap();
        let l = e.laplacian().unwrap();
        let p = Vec3::new(0.3, 0.2, 0.7);
        let exact = -3.0 * std::f64::consts::PI.powi(2) * e.eval(&p, 0.0);
        assert!((l.eval(&p, 0.0) - exact).abs() < 1e-12 * exact.abs());
        let q = Expr::parse("x^2 + 3*y").unwrap().laplacian().unwrap();
        assert!((q.eval(&p, 0.0) - 2.0).abs() < 1e-14);
    }
}
