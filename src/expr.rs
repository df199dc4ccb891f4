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

/// `text` with every number in scientific notation written out in positional form
/// (exmex reads `2.5e-4` as `2.5e - 4`): a digit run with an optional fraction, then `e`
/// or `E`, an optional sign and digits, not preceded by a letter, digit, `_` or `.`.
fn expand_exponents(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        let starts = (b[i].is_ascii_digit()
            || (b[i] == b'.' && b.get(i + 1).is_some_and(u8::is_ascii_digit)))
            && (i == 0
                || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_' || b[i - 1] == b'.'));
        if !starts {
            out.push(b[i] as char);
            i += 1;
            continue;
        }
        let mut j = i;
        while j < b.len() && (b[j].is_ascii_digit() || b[j] == b'.') {
            j += 1;
        }
        let mantissa_end = j;
        if j < b.len() && (b[j] == b'e' || b[j] == b'E') {
            let mut k = j + 1;
            if k < b.len() && (b[k] == b'+' || b[k] == b'-') {
                k += 1;
            }
            if k < b.len() && b[k].is_ascii_digit() {
                while k < b.len() && b[k].is_ascii_digit() {
                    k += 1;
                }
                if let Ok(v) = text[i..k].parse::<f64>() {
                    out.push_str(&format!("{v}"));
                    i = k;
                    continue;
                }
            }
        }
        out.push_str(&text[i..mantissa_end]);
        i = mantissa_end;
    }
    out
}

impl Expr {
    /// Parses `text`; unknown variables are an error naming them. Numbers may be
    /// written with an exponent (`2.5e-4`, `1E3`).
    pub fn parse(text: &str) -> Result<Expr, String> {
        let plain = expand_exponents(text);
        let flat =
            exmex::parse::<f64>(&plain).map_err(|e| format!("cannot parse `{text}`: {e}"))?;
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
        let e = Expr::parse("2.5e-4 - x * 1E3 + .5e1").unwrap();
        assert!((e.eval(&Vec3::new(1e-6, 0.0, 0.0), 0.0) - (2.5e-4 - 1e-3 + 5.0)).abs() < 1e-15);
        assert!(Expr::parse("exp(-x) + 1e-30").is_ok());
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
