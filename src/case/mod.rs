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
//!
//! One file per section, each with its schema, defaults and the check that resolves it:
//! [`mesh`], [`boundary`], [`flow`] (`[flow]` and `[time]`), [`poisson`],
//! [`free_surface`], [`evaporation`], [`coupling`], [`particles`] and [`output`] (`[output]`, `[study]`,
//! `[check]`, `[[compare]]`). [`Case::from_str`] runs the checks in a fixed order (the
//! first to fail names the error). The case layer imports nothing above the numerics:
//! the physics take their settings from here.
//!
//! Every type a case file deserialises into also derives `schemars::JsonSchema`: its doc
//! comments (meaning, unit in brackets, default where it is not obvious) and its serde
//! attributes are the schema [`reference`] renders as the Markdown reference of every key
//! (`docs/case-reference.md`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

pub mod boundary;
pub mod coupling;
pub mod evaporation;
pub mod flow;
pub mod free_surface;
pub mod mesh;
pub mod output;
pub mod particles;
pub mod poisson;
pub mod reference;

pub use boundary::{BoundaryKind, BoundarySection, ContactAngle, ValueSpec};
pub use coupling::{
    CapillaryForce, CapillarySection, CouplingReference, CouplingSection, Extension, FixedSection,
    FixedShape, ForcingKind, LubricationSection, WettingModel, DEFAULT_RETRACTION,
    DEFAULT_VIRTUAL_MASS,
};
pub use evaporation::{
    ClausiusClapeyron, EvaporationSection, ExactSection, ExactShape, VapourExact, VapourProblem,
    VapourSection,
};
pub use flow::{FlowSection, FlowSettings, TimeLimits, TimeScheme, TimeSection};
pub use free_surface::{
    BubbleReference, BubbleSection, CurvatureMethod, FibreMeniscus, FibreMeniscusSection,
    FreeSurfaceSection, FreeSurfaceSettings, FrontSection, GasSection, KinematicSection,
    KinematicTime, Meniscus, MeniscusSection, OscillationSection, Sessile, SessileSection, VofTime,
    DEFAULT_COMPRESSION,
};
pub use mesh::MeshSection;
pub use output::{CheckSection, OutputSection, StudySection};
pub use particles::ParticlesSection;
pub use poisson::{GradientScheme, PoissonProblem, PoissonSection};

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

/// The default of the boolean keys that are on unless turned off.
fn yes() -> bool {
    true
}

/// The file as written.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CaseFile {
    /// Free text describing the case (default empty).
    #[serde(default)]
    pub description: String,
    /// The mesh (flow and Poisson cases; optional for particle-only cases).
    pub mesh: Option<MeshSection>,
    /// The Poisson effect.
    pub poisson: Option<PoissonSection>,
    /// Incompressible flow.
    pub flow: Option<FlowSection>,
    /// Time control (transient effects).
    pub time: Option<TimeSection>,
    /// Boundary conditions by patch name (`"*"` for all others).
    #[serde(default)]
    #[schemars(extend("x-key" = "patch"))]
    pub boundary: BTreeMap<String, BoundarySection>,
    /// PETSc options by field: `[solver.u] ksp_type = "cg"` sets `-u_ksp_type cg`; `true`
    /// gives the option without a value (`ksp_monitor = true`). Fields: the Poisson
    /// `field`, `U` and `p` with `[flow]`, `phi_r` with `[coupling]`, `psi` (the liquid's
    /// velocity potential) with `[evaporation]`, `Y` (the vapour) with
    /// `[evaporation.vapour]`.
    #[serde(default)]
    #[schemars(with = "BTreeMap<String, BTreeMap<String, serde_json::Value>>")]
    pub solver: BTreeMap<String, BTreeMap<String, toml::Value>>,
    /// Output.
    #[serde(default)]
    pub output: OutputSection,
    /// Resolution ladder (`meniscus study`).
    pub study: Option<StudySection>,
    /// Regression settings.
    pub check: Option<CheckSection>,
    /// Comparisons with reference curves, reported as metrics.
    #[serde(default)]
    pub compare: Vec<crate::probe::CompareSection>,
    /// The DEM particles (the effect exists only with this section).
    pub particles: Option<ParticlesSection>,
    /// Resolved CFD–DEM coupling of `[flow]` and `[particles]`.
    pub coupling: Option<CouplingSection>,
    /// The free surface: a liquid volume fraction (the effect exists only with this
    /// section; [`crate::interface`]).
    pub free_surface: Option<FreeSurfaceSection>,
    /// Evaporation at the free surface (the effect exists only with this section;
    /// [`crate::evaporation`]).
    pub evaporation: Option<EvaporationSection>,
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
    /// Resolved flow settings, if the case has flow.
    pub flow: Option<FlowSettings>,
    /// Resolved free surface, if the case has one.
    pub free_surface: Option<FreeSurfaceSettings>,
}

/// Builds the error naming a key (at the line of a span, 0..0: unknown) of this case
/// file; the sections' checks take it.
type InvalidFn<'a> = dyn Fn(std::ops::Range<usize>, &str, String) -> CaseError + 'a;

/// A finite value > 0, or the error naming `key` at its line.
fn positive_value(v: &Spanned<f64>, key: &str, invalid: &InvalidFn<'_>) -> Result<f64, CaseError> {
    let x = *v.get_ref();
    if x > 0.0 && x.is_finite() {
        Ok(x)
    } else {
        Err(invalid(v.span(), key, format!("must be > 0 (got {x})")))
    }
}

/// An optional value that, when given, must be finite and > 0, or the error naming `key`.
fn optional_positive(v: Option<f64>, key: &str, invalid: &InvalidFn<'_>) -> Result<(), CaseError> {
    match v {
        Some(x) if !(x > 0.0 && x.is_finite()) => {
            Err(invalid(0..0, key, format!("must be > 0 (got {x})")))
        }
        _ => Ok(()),
    }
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

        let (mesh_file, ext) = mesh::resolve(&parsed, dir, &invalid)?;
        let poisson = poisson::resolve(&parsed, &invalid)?;
        let flow = flow::resolve(&parsed, &invalid)?;
        coupling::check(&parsed, flow.as_ref(), dir, &invalid)?;
        particles::check(&parsed, poisson.as_ref(), &invalid)?;
        let free_surface = free_surface::resolve(&parsed, &invalid)?;
        evaporation::check(&parsed, &invalid)?;
        match (poisson.is_some(), flow.is_some()) {
            (false, false) if parsed.particles.is_some() || free_surface.is_some() => {}
            (false, false) => {
                return Err(invalid(
                    0..0,
                    "poisson",
                    "the case enables no effect: add a [poisson], [flow] or [particles] section"
                        .into(),
                ))
            }
            (true, true) => {
                return Err(invalid(
                    0..0,
                    "flow",
                    "a case solves either [poisson] or [flow]".into(),
                ))
            }
            _ => {}
        }

        boundary::check(&parsed, flow.as_ref(), poisson.as_ref(), &invalid)?;
        output::check(&parsed, flow.as_ref(), dir, &ext, &invalid)?;
        for field in parsed.solver.keys() {
            let known = poisson.as_ref().is_some_and(|p| &p.field == field)
                || (flow.is_some() && (field == "U" || field == "p"))
                || (parsed.coupling.is_some() && field == "phi_r")
                || (parsed.evaporation.is_some() && field == "psi")
                || (parsed
                    .evaporation
                    .as_ref()
                    .is_some_and(|e| e.vapour.is_some())
                    && field == "Y");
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
            mesh_parameters: parsed
                .mesh
                .as_ref()
                .map(|m| m.parameters.clone())
                .unwrap_or_default(),
            file: parsed,
            mesh_file,
            poisson,
            flow,
            free_surface,
        })
    }

    /// The effects this case builds, by name.
    pub fn effects(&self) -> Vec<&'static str> {
        let mut e = Vec::new();
        if self.poisson.is_some() {
            e.push("poisson");
        }
        if self.flow.is_some() {
            e.push("flow");
        }
        if self.file.coupling.is_some() {
            e.push("coupling");
        }
        if self.free_surface.is_some() {
            e.push("free_surface");
        }
        if self.file.evaporation.is_some() {
            e.push("evaporation");
        }
        if let Some(p) = &self.file.particles {
            e.push("particles");
            if p.van_der_waals.is_some() {
                e.push("van_der_waals");
            }
        }
        e
    }

    /// Rejects `[boundary.<name>]` sections naming no patch of `mesh`: the message names
    /// the case file, the section and the mesh's patches.
    pub fn check_boundary_names(&self, mesh: &crate::mesh::Mesh) -> Result<(), String> {
        for name in self.file.boundary.keys() {
            if name != "*" && mesh.patch_index(name).is_none() {
                let known: Vec<&str> = mesh.patches.iter().map(|p| p.name.as_str()).collect();
                return Err(format!(
                    "{}: boundary.{name}: the mesh {} has no patch `{name}` (patches: {})",
                    self.path.display(),
                    mesh.source.display(),
                    known.join(", ")
                ));
            }
        }
        Ok(())
    }

    /// The boundary section that applies to `patch` of `mesh`, or a message naming the
    /// patch and the section to add.
    pub fn boundary_section(
        &self,
        mesh: &crate::mesh::Mesh,
        patch: &str,
    ) -> Result<&BoundarySection, String> {
        self.boundary_for(patch).ok_or_else(|| {
            format!(
                "{}: patch `{patch}` of {} has no boundary condition: add [boundary.{patch}] (or [boundary.\"*\"])",
                self.path.display(),
                mesh.source.display(),
            )
        })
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

    /// Every case file shipped under cases/ parses and validates (its reference files
    /// included), so that a case a README line points to cannot rot unnoticed.
    #[test]
    fn every_shipped_case_loads() {
        fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
            for e in std::fs::read_dir(dir).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    walk(&p, out);
                } else if p.extension().is_some_and(|x| x == "toml") {
                    out.push(p);
                }
            }
        }
        let mut files = Vec::new();
        walk(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("cases"),
            &mut files,
        );
        assert!(files.len() > 30, "{} case files", files.len());
        for f in &files {
            if let Err(e) = Case::load(f) {
                panic!("{}: {e}", f.display());
            }
        }
    }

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
