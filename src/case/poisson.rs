//! `[poisson]`: steady diffusion $-\nabla\cdot(k\nabla u) = f$, its schema and its check:
//! $k > 0$, the source given or derived from the exact solution, the corrector settings
//! in range, the field a plain identifier (it is also the PETSc options prefix).

use serde::Deserialize;
use toml::Spanned;

use super::{CaseError, CaseFile, InvalidFn};
use crate::expr::Expr;

/// Gradient scheme used by explicit corrections.
#[derive(
    Debug, Clone, Copy, Deserialize, PartialEq, Eq, Default, serde::Serialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum GradientScheme {
    /// Least squares (exact for linear fields on any mesh).
    #[default]
    LeastSquares,
    /// Gauss with linear interpolation.
    GaussLinear,
}

/// `[poisson]`: steady diffusion $-\nabla\cdot(k\nabla u) = f$.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PoissonSection {
    /// Name of the unknown, a plain identifier (also the PETSc options prefix,
    /// `<field>_`, and the `[solver.<field>]` name).
    #[serde(default = "default_field")]
    pub field: String,
    /// Diffusivity $k$ [m²/s, or as the field's units make it]; must be > 0.
    #[schemars(with = "f64")]
    pub diffusivity: Spanned<f64>,
    /// Source $f$ as an expression of x, y, z; if absent and `exact_solution` is given,
    /// $f = -k\nabla^2 u_{exact}$ is derived symbolically.
    #[schemars(with = "Option<String>")]
    pub source: Option<Spanned<String>>,
    /// Exact solution, an expression of x, y, z, enabling the error metrics (`l2_error`,
    /// `linf_error`) and `value = "exact"` boundaries.
    #[schemars(with = "Option<String>")]
    pub exact_solution: Option<Spanned<String>>,
    /// Gradient scheme for the non-orthogonal correction.
    #[serde(default)]
    pub gradient: GradientScheme,
    /// Most deferred non-orthogonal corrections after the first solve [-] (0..=50).
    #[serde(default = "default_correctors")]
    #[schemars(with = "i64")]
    pub non_orthogonal_correctors: Spanned<i64>,
    /// Stop correcting once a corrector changes u by less than this, relative to
    /// max |u| [-], in [0, 1) (0 = always run all correctors).
    #[serde(default = "default_correction_tolerance")]
    #[schemars(with = "f64")]
    pub non_orthogonal_tolerance: Spanned<f64>,
}

fn default_correction_tolerance() -> Spanned<f64> {
    Spanned::new(0..0, 1e-6)
}

fn default_field() -> String {
    "u".into()
}

fn default_correctors() -> Spanned<i64> {
    Spanned::new(0..0, 2)
}

/// `[poisson]` with its expressions parsed.
#[derive(Debug, Clone)]
pub struct PoissonProblem {
    /// Name of the unknown.
    pub field: String,
    /// Diffusivity.
    pub diffusivity: f64,
    /// Source term $f$.
    pub source: Expr,
    /// Exact solution.
    pub exact: Option<Expr>,
    /// Gradient scheme.
    pub gradient: GradientScheme,
    /// Most deferred corrections.
    pub non_orthogonal_correctors: usize,
    /// Relative change below which corrections stop.
    pub non_orthogonal_tolerance: f64,
}

/// `[poisson]` checked, its expressions parsed (`None` without the section).
pub(super) fn resolve(
    parsed: &CaseFile,
    invalid: &InvalidFn<'_>,
) -> Result<Option<PoissonProblem>, CaseError> {
    let poisson = match &parsed.poisson {
        None => None,
        Some(p) => {
            let k = *p.diffusivity.get_ref();
            if !(k > 0.0 && k.is_finite()) {
                return Err(invalid(
                    p.diffusivity.span(),
                    "poisson.diffusivity",
                    format!("must be > 0 (got {k})"),
                ));
            }
            let n = *p.non_orthogonal_correctors.get_ref();
            if !(0..=50).contains(&n) {
                return Err(invalid(
                    p.non_orthogonal_correctors.span(),
                    "poisson.non_orthogonal_correctors",
                    format!("must be between 0 and 50 (got {n})"),
                ));
            }
            let tol = *p.non_orthogonal_tolerance.get_ref();
            if !(0.0..1.0).contains(&tol) {
                return Err(invalid(
                    p.non_orthogonal_tolerance.span(),
                    "poisson.non_orthogonal_tolerance",
                    format!("must be in [0, 1) (got {tol})"),
                ));
            }
            let exact = match &p.exact_solution {
                None => None,
                Some(s) => Some(
                    Expr::parse(s.get_ref())
                        .map_err(|m| invalid(s.span(), "poisson.exact_solution", m))?,
                ),
            };
            let source = match (&p.source, &exact) {
                (Some(s), _) => {
                    Expr::parse(s.get_ref()).map_err(|m| invalid(s.span(), "poisson.source", m))?
                }
                (None, Some(e)) => {
                    let lap = e
                        .laplacian()
                        .map_err(|m| invalid(0..0, "poisson.exact_solution", m))?;
                    Expr::parse(&format!("-({k})*({})", lap.text()))
                        .map_err(|m| invalid(0..0, "poisson.source", m))?
                }
                (None, None) => {
                    return Err(invalid(
                        0..0,
                        "poisson.source",
                        "missing: give `source`, or `exact_solution` to derive it".into(),
                    ))
                }
            };
            if !p
                .field
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_')
                || p.field.is_empty()
            {
                return Err(invalid(
                    0..0,
                    "poisson.field",
                    format!("`{}` must be a plain identifier", p.field),
                ));
            }
            Some(PoissonProblem {
                field: p.field.clone(),
                diffusivity: k,
                source,
                exact,
                gradient: p.gradient,
                non_orthogonal_correctors: n as usize,
                non_orthogonal_tolerance: tol,
            })
        }
    };
    Ok(poisson)
}
