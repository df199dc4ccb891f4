//! `[output]`, `[study]` (a resolution ladder) and `[check]` (what the regression tests
//! run), and the checks of `[[compare]]` (reference files readable, fields the case
//! has) and `[study]` (a parameter ladder needs a `.geo` mesh or a time-step parameter
//! with `[flow]`).

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use super::{yes, CaseError, CaseFile, FlowSettings, InvalidFn};

/// `[output]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Write the fields as XDMF/HDF5.
    #[serde(default = "yes")]
    pub fields: bool,
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection { fields: true }
    }
}

/// `[study]`: a resolution ladder.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StudySection {
    /// Parameter varied from level to level: a gmsh number of a `.geo` mesh (a
    /// `[mesh] parameters` name), or `"time.dt"` / `"time.max_dt"` with `[flow]`.
    pub parameter: Option<String>,
    /// Its values, coarse to fine [units of the parameter: a gmsh number's, or s for
    /// `"time.dt"` and `"time.max_dt"`].
    #[serde(default)]
    pub values: Vec<f64>,
    /// Alternatively, one mesh file per level (relative to the case file; default none).
    #[serde(default)]
    pub files: Vec<String>,
    /// Extra solver configurations run on every level beside the default, as PETSc
    /// option strings, e.g. `{ jacobi = "-pc_type jacobi" }`.
    #[serde(default)]
    pub variants: BTreeMap<String, String>,
}

/// `[check]`: what the regression tests run.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CheckSection {
    /// MPI rank counts to run at [-].
    #[serde(default = "default_ranks")]
    pub ranks: Vec<usize>,
    /// Relative tolerance of metric comparisons [-].
    #[serde(default = "default_tol")]
    pub tolerance: f64,
}

fn default_ranks() -> Vec<usize> {
    vec![1, 2]
}

fn default_tol() -> f64 {
    1e-8
}

/// `[[compare]]` and `[study]` checked; `ext` is the mesh file's extension.
pub(super) fn check(
    parsed: &CaseFile,
    flow: Option<&FlowSettings>,
    dir: &Path,
    ext: &str,
    invalid: &InvalidFn<'_>,
) -> Result<(), CaseError> {
    for (i, c) in parsed.compare.iter().enumerate() {
        let key = format!("compare[{i}] ({})", c.name);
        let f = dir.join(&c.file);
        if !f.is_file() {
            return Err(invalid(
                0..0,
                &key,
                format!("reference file {} does not exist", f.display()),
            ));
        }
        crate::probe::read_columns(&f, &c.position, &c.value)
            .map_err(|m| invalid(0..0, &key, m))?;
        let ok_field = match c.field.as_str() {
            "U" => flow.is_some() && c.component < 3,
            "p" => flow.is_some() && c.component == 0,
            _ => false,
        };
        if !ok_field || c.along > 2 {
            return Err(invalid(
                    0..0,
                    &key,
                    format!("field `{}` component {} along {}: needs a flow field U (component 0..2) or p, along 0..2", c.field, c.component, c.along),
                ));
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
        let dt_ladder = matches!(study.parameter.as_deref(), Some("time.dt" | "time.max_dt"));
        if dt_ladder && flow.is_none() {
            return Err(invalid(
                0..0,
                "study.parameter",
                "\"time.dt\" and \"time.max_dt\" need a [flow] case".into(),
            ));
        }
        if !study.values.is_empty() && ext != "geo" && !dt_ladder {
            return Err(invalid(
                0..0,
                "study.values",
                "a parameter ladder needs a .geo mesh file".into(),
            ));
        }
    }
    Ok(())
}
