//! Case files: TOML, typed with serde, unknown keys rejected.
//!
//! ```toml
//! description = "manufactured-solution Poisson on hexahedra"
//! [mesh]
//! file = "../../meshes/hex_box.geo"   # .msh (gmsh 4.1) or .geo (meshed with gmsh -3)
//! parameters = { N = 8 }              # gmsh -setnumber, for .geo files
//! [poisson]                           # effect: -div(k grad u) = f
//! diffusivity = 1.0
//! exact_solution = "sin(pi*x)*sin(pi*y)*sin(pi*z)"
//! [boundary."*"]                      # "*" applies to every patch not named
//! type = "fixed_value"
//! value = "exact"
//! [solver.u]                          # PETSc options for the u solver (prefix u_)
//! ksp_rtol = 1e-10
//! [study]
//! parameter = "N"
//! values = [4, 8, 16, 32]
//! ```
//! Relative paths are relative to the case file. Which effects exist is decided here:
//! an effect's section present means the effect is built; absent means it costs nothing.
//! Errors name the file, the key and the line.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use crate::expr::Expr;

/// A problem with a case file. Always names the file.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The file cannot be read.
    #[error("{file}: cannot read case file: {source}")]
    Read {
        /// Case file.
        file: String,
        /// OS error.
        source: std::io::Error,
    },
    /// TOML syntax error, unknown key, missing key or wrong type (toml's message names
    /// the key and the line).
    #[error("{file}: {message}")]
    Parse {
        /// Case file.
        file: String,
        /// toml's message.
        message: String,
    },
    /// A value that parses but is not allowed.
    #[error("{file}:{line}: {key}: {message}")]
    Invalid {
        /// Case file.
        file: String,
        /// Line of the key (1-based; 0 if unknown).
        line: usize,
        /// Dotted TOML path.
        key: String,
        /// What is wrong.
        message: String,
    },
}

/// `[mesh]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSection {
    /// Mesh file, `.msh` or `.geo`, relative to the case file.
    pub file: Spanned<String>,
    /// Numbers passed to gmsh with `-setnumber` when meshing a `.geo` file.
    #[serde(default)]
    pub parameters: BTreeMap<String, f64>,
}

/// Gradient scheme used by explicit corrections.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GradientScheme {
    /// Least squares (exact for linear fields on any mesh).
    #[default]
    LeastSquares,
    /// Gauss with linear interpolation.
    GaussLinear,
}

/// `[poisson]`: steady diffusion $-\nabla\cdot(k\nabla u) = f$.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoissonSection {
    /// Name of the unknown (also the PETSc options prefix, `<field>_`).
    #[serde(default = "default_field")]
    pub field: String,
    /// Diffusivity $k$ [m²/s or field units]; must be > 0.
    pub diffusivity: Spanned<f64>,
    /// Source $f$ as an expression of x, y, z; if absent and `exact_solution` is given,
    /// $f = -k\nabla^2 u_{exact}$ is derived symbolically.
    pub source: Option<Spanned<String>>,
    /// Exact solution, enabling the error metrics (`l2_error`, `linf_error`).
    pub exact_solution: Option<Spanned<String>>,
    /// Gradient scheme for the non-orthogonal correction.
    #[serde(default)]
    pub gradient: GradientScheme,
    /// Most deferred non-orthogonal corrections after the first solve (0..=50).
    #[serde(default = "default_correctors")]
    pub non_orthogonal_correctors: Spanned<i64>,
    /// Stop correcting once a corrector changes u by less than this, relative to
    /// max |u| (0 = always run all correctors).
    #[serde(default = "default_correction_tolerance")]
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

/// A boundary value: a number or an expression (`"exact"` = the exact solution).
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum ValueSpec {
    /// A constant.
    Number(f64),
    /// An expression of x, y, z, t, or `exact`.
    Expression(String),
}

/// Boundary condition kinds.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryKind {
    /// Dirichlet (`value` required).
    FixedValue,
    /// Neumann, outward normal gradient (`gradient` required).
    FixedGradient,
    /// Homogeneous Neumann.
    ZeroGradient,
}

/// `[boundary.<patch>]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundarySection {
    /// Condition kind.
    #[serde(rename = "type")]
    pub kind: BoundaryKind,
    /// Face value for `fixed_value`.
    pub value: Option<ValueSpec>,
    /// Outward normal gradient for `fixed_gradient`.
    pub gradient: Option<ValueSpec>,
}

/// `[output]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Write the fields as XDMF/HDF5.
    #[serde(default = "yes")]
    pub fields: bool,
}

fn yes() -> bool {
    true
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection { fields: true }
    }
}

/// `[study]`: a resolution ladder.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySection {
    /// gmsh parameter varied from level to level (for `.geo` meshes).
    pub parameter: Option<String>,
    /// Its values, coarse to fine.
    #[serde(default)]
    pub values: Vec<f64>,
    /// Alternatively, one mesh file per level (relative to the case file).
    #[serde(default)]
    pub files: Vec<String>,
    /// Extra solver configurations run on every level beside the default, as PETSc
    /// option strings, e.g. `{ jacobi = "-pc_type jacobi" }`.
    #[serde(default)]
    pub variants: BTreeMap<String, String>,
}

/// `[check]`: what the regression tests run.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckSection {
    /// Rank counts to run at.
    #[serde(default = "default_ranks")]
    pub ranks: Vec<usize>,
    /// Relative tolerance of metric comparisons.
    #[serde(default = "default_tol")]
    pub tolerance: f64,
}

fn default_ranks() -> Vec<usize> {
    vec![1, 2]
}

fn default_tol() -> f64 {
    1e-8
}

/// The file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseFile {
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The mesh.
    pub mesh: MeshSection,
    /// The Poisson effect.
    pub poisson: Option<PoissonSection>,
    /// Boundary conditions by patch name (`"*"` for all others).
    #[serde(default)]
    pub boundary: BTreeMap<String, BoundarySection>,
    /// PETSc options by field: `[solver.u] ksp_type = "cg"` sets `-u_ksp_type cg`.
    #[serde(default)]
    pub solver: BTreeMap<String, BTreeMap<String, toml::Value>>,
    /// Output.
    #[serde(default)]
    pub output: OutputSection,
    /// Resolution ladder.
    pub study: Option<StudySection>,
    /// Regression settings.
    pub check: Option<CheckSection>,
}

/// A validated case, ready to build a simulation from.
#[derive(Debug, Clone)]
pub struct Case {
    /// The case file.
    pub path: PathBuf,
    /// Its text (for line numbers of later errors).
    pub text: String,
    /// Parsed contents.
    pub file: CaseFile,
    /// Mesh file, resolved against the case directory.
    pub mesh_file: PathBuf,
    /// gmsh parameters for `.geo` meshes.
    pub mesh_parameters: BTreeMap<String, f64>,
    /// Resolved Poisson problem, if the case has one.
    pub poisson: Option<PoissonProblem>,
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

fn line_of(text: &str, offset: usize) -> usize {
    if offset == 0 && text.is_empty() {
        return 0;
    }
    text[..offset.min(text.len())].matches('\n').count() + 1
}

impl Case {
    /// Reads, parses and validates a case file.
    pub fn load(path: &Path) -> Result<Case, CaseError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| CaseError::Read {
            file: file.clone(),
            source,
        })?;
        Case::from_str(path, &text)
    }

    /// Parses and validates case text that was read from `path`.
    pub fn from_str(path: &Path, text: &str) -> Result<Case, CaseError> {
        let file = path.display().to_string();
        let parsed: CaseFile = toml::from_str(text).map_err(|e| CaseError::Parse {
            file: file.clone(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let invalid =
            |span: std::ops::Range<usize>, key: &str, message: String| CaseError::Invalid {
                file: file.clone(),
                line: if span.is_empty() && span.start == 0 {
                    0
                } else {
                    line_of(text, span.start)
                },
                key: key.to_string(),
                message,
            };

        let mesh_name = parsed.mesh.file.get_ref();
        if mesh_name.is_empty() {
            return Err(invalid(
                parsed.mesh.file.span(),
                "mesh.file",
                "must name a .msh or .geo file".into(),
            ));
        }
        let mesh_file = dir.join(mesh_name);
        if !mesh_file.is_file() {
            return Err(invalid(
                parsed.mesh.file.span(),
                "mesh.file",
                format!("mesh file {} does not exist", mesh_file.display()),
            ));
        }
        let ext = mesh_file.extension().and_then(|e| e.to_str()).unwrap_or("");
        if ext != "msh" && ext != "geo" {
            return Err(invalid(
                parsed.mesh.file.span(),
                "mesh.file",
                format!("{} is neither .msh nor .geo", mesh_file.display()),
            ));
        }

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
                    (Some(s), _) => Expr::parse(s.get_ref())
                        .map_err(|m| invalid(s.span(), "poisson.source", m))?,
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
        if poisson.is_none() {
            return Err(invalid(
                0..0,
                "poisson",
                "the case enables no effect: add a [poisson] section".into(),
            ));
        }

        for (name, bc) in &parsed.boundary {
            let key = format!("boundary.{name}");
            match bc.kind {
                BoundaryKind::FixedValue if bc.value.is_none() => {
                    return Err(invalid(0..0, &key, "fixed_value needs `value`".into()))
                }
                BoundaryKind::FixedGradient if bc.gradient.is_none() => {
                    return Err(invalid(
                        0..0,
                        &key,
                        "fixed_gradient needs `gradient`".into(),
                    ))
                }
                _ => {}
            }
            for (what, v) in [("value", &bc.value), ("gradient", &bc.gradient)] {
                if let Some(ValueSpec::Expression(s)) = v {
                    if s == "exact" {
                        let has_exact = poisson.as_ref().is_some_and(|p| p.exact.is_some());
                        if !has_exact {
                            return Err(invalid(
                                0..0,
                                &format!("{key}.{what}"),
                                "`exact` needs poisson.exact_solution".into(),
                            ));
                        }
                    } else {
                        Expr::parse(s).map_err(|m| invalid(0..0, &format!("{key}.{what}"), m))?;
                    }
                }
            }
        }

        if let Some(study) = &parsed.study {
            if study.files.is_empty() && study.values.is_empty() {
                return Err(invalid(
                    0..0,
                    "study",
                    "give `parameter` and `values`, or `files`".into(),
                ));
            }
            if !study.values.is_empty() && study.parameter.is_none() {
                return Err(invalid(0..0, "study.parameter", "missing".into()));
            }
            if !study.values.is_empty() && ext != "geo" {
                return Err(invalid(
                    0..0,
                    "study.values",
                    "a parameter ladder needs a .geo mesh file".into(),
                ));
            }
        }
        for field in parsed.solver.keys() {
            let known = poisson.as_ref().is_some_and(|p| &p.field == field);
            if !known {
                return Err(invalid(
                    0..0,
                    &format!("solver.{field}"),
                    "no solved field of that name".into(),
                ));
            }
        }

        Ok(Case {
            path: path.to_path_buf(),
            text: text.to_string(),
            mesh_parameters: parsed.mesh.parameters.clone(),
            file: parsed,
            mesh_file,
            poisson,
        })
    }

    /// The effects this case builds, by name.
    pub fn effects(&self) -> Vec<&'static str> {
        let mut e = Vec::new();
        if self.poisson.is_some() {
            e.push("poisson");
        }
        e
    }

    /// The condition for a patch: its own section, else `"*"`.
    pub fn boundary_for(&self, patch: &str) -> Option<&BoundarySection> {
        self.file
            .boundary
            .get(patch)
            .or_else(|| self.file.boundary.get("*"))
    }

    /// PETSc options of `[solver.<field>]` as (`-<field>_<key>`, value) pairs.
    pub fn solver_options(&self, field: &str, prefix: &str) -> Vec<(String, Option<String>)> {
        let mut out = Vec::new();
        if let Some(table) = self.file.solver.get(field) {
            for (k, v) in table {
                let name = format!("-{prefix}{}", k.trim_start_matches('-'));
                let value = match v {
                    toml::Value::Boolean(true) => None,
                    toml::Value::Boolean(false) => Some("false".to_string()),
                    toml::Value::String(s) => Some(s.clone()),
                    other => Some(other.to_string()),
                };
                out.push((name, value));
            }
        }
        out
    }

    /// A copy of this case with other gmsh parameters or another mesh file (study levels).
    pub fn with_mesh(&self, file: Option<PathBuf>, parameters: BTreeMap<String, f64>) -> Case {
        let mut c = self.clone();
        if let Some(f) = file {
            c.mesh_file = f;
        }
        c.mesh_parameters = parameters;
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(text: &str) -> Result<Case, CaseError> {
        let dir = std::env::temp_dir().join(format!("meniscus-case-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("m.msh"), "").unwrap();
        Case::from_str(&dir.join("case.toml"), text)
    }

    const GOOD: &str = r#"
[mesh]
file = "m.msh"
[poisson]
diffusivity = 2.0
exact_solution = "x^2"
[boundary."*"]
type = "fixed_value"
value = "exact"
"#;

    #[test]
    fn good_case_derives_source() {
        let c = case(GOOD).unwrap();
        let p = c.poisson.unwrap();
        let v = p.source.eval(&crate::mesh::Vec3::new(0.3, 0.0, 0.0), 0.0);
        assert!((v + 4.0).abs() < 1e-14, "source = {v}");
    }

    #[test]
    fn unknown_key_names_key_and_line() {
        let e = case(&GOOD.replace("diffusivity = 2.0", "diffusivity = 2.0\nbogus = 1"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("bogus") && e.contains("line 6"), "{e}");
    }

    #[test]
    fn negative_value_names_key_and_line() {
        let e = case(&GOOD.replace("2.0", "-1.0")).unwrap_err().to_string();
        assert!(
            e.contains("poisson.diffusivity") && e.contains(":5:"),
            "{e}"
        );
    }

    #[test]
    fn missing_required_value() {
        let e = case(&GOOD.replace("diffusivity = 2.0\n", ""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("diffusivity"), "{e}");
    }

    #[test]
    fn missing_mesh_file() {
        let e = case(&GOOD.replace("m.msh", "nothere.msh"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("nothere.msh") && e.contains("mesh.file"), "{e}");
    }

    #[test]
    fn solver_options_get_prefix() {
        let c = case(&format!(
            "{GOOD}\n[solver.u]\nksp_rtol = 1e-9\nksp_monitor = true\n"
        ))
        .unwrap();
        let o = c.solver_options("u", "u_");
        let rtol = o.iter().find(|(k, _)| k == "-u_ksp_rtol").unwrap();
        let v: f64 = rtol.1.as_deref().unwrap().parse().unwrap();
        assert_eq!(v, 1e-9);
        assert!(o.contains(&("-u_ksp_monitor".into(), None)));
    }
}
