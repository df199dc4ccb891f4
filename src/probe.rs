//! Point samples of cell fields and their comparison with reference curves.
//!
//! A value at a point $\mathbf x$ is reconstructed from the nearest cell centre
//! $\mathbf C$ (over all ranks) as $\phi(\mathbf x) \approx \phi_C + (\nabla\phi)_C\cdot(\mathbf x-\mathbf C)$
//! with the least-squares gradient: second order, like the solution itself.
//!
//! `[[compare]]` sections of a case name a CSV reference (e.g. Ghia et al. 1982 in
//! `shared/reference/`), the column with the position along a line, the column with the
//! reference value, the field component and the fixed coordinates of the line. The run
//! reports `<name>_max_error` and `<name>_rms_error`, divided by `scale`.

use std::path::Path;

use serde::Deserialize;

use crate::fields::ScalarField;
use crate::mesh::{Mesh, Vec3};

/// A flow field sampled along a line at the end of the run and compared with a column
/// of a reference CSV (one `[[compare]]` section).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CompareSection {
    /// Metric name prefix: the run reports `<name>_max_error` and `<name>_rms_error`.
    pub name: String,
    /// Reference CSV (relative to the case file); `#` lines are comments.
    pub file: String,
    /// CSV column with the position along the line.
    pub position: String,
    /// CSV column with the reference value.
    pub value: String,
    /// Field sampled: `U` or `p`.
    pub field: String,
    /// Component of the field [-]: 0, 1 or 2 for `U`, 0 for `p`.
    #[serde(default)]
    pub component: usize,
    /// Axis the position runs along [-]: 0 (x), 1 (y) or 2 (z).
    pub along: usize,
    /// The other coordinates of the line [m] (the one along `along` is replaced by the
    /// position).
    pub at: [f64; 3],
    /// Reference scale dividing the errors [units of the field], e.g. the lid speed.
    #[serde(default = "one")]
    pub scale: f64,
    /// Positions of reference rows left out of the comparison [m] (each with its reason
    /// in the case file), matched to 1e-9 (default none).
    #[serde(default)]
    pub exclude: Vec<f64>,
}

fn one() -> f64 {
    1.0
}

/// Reads two named columns of a CSV file.
pub fn read_columns(path: &Path, a: &str, b: &str) -> Result<Vec<(f64, f64)>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text
        .lines()
        .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty());
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| format!("{}: no header line", path.display()))?
        .split(',')
        .map(str::trim)
        .collect();
    let col = |name: &str| {
        header.iter().position(|h| *h == name).ok_or_else(|| {
            format!(
                "{}: no column `{name}` (columns: {})",
                path.display(),
                header.join(", ")
            )
        })
    };
    let (ia, ib) = (col(a)?, col(b)?);
    let mut out = Vec::new();
    for (k, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let num = |i: usize| -> Result<f64, String> {
            cells.get(i).and_then(|c| c.parse().ok()).ok_or_else(|| {
                format!(
                    "{}: data row {}: not a number in column {i}",
                    path.display(),
                    k + 1
                )
            })
        };
        out.push((num(ia)?, num(ib)?));
    }
    Ok(out)
}

/// Samples `phi` (ghost values and `grad` current) at `x` (collective: every rank
/// gets the value of the globally nearest cell).
pub fn sample(mesh: &Mesh, phi: &ScalarField, grad: &[Vec3], x: &Vec3) -> f64 {
    let mut best = (f64::INFINITY, 0.0);
    for c in 0..mesh.n_owned {
        let d = (mesh.cell_centre[c] - x).norm_squared();
        if d < best.0 {
            best = (d, phi.values[c] + grad[c].dot(&(x - mesh.cell_centre[c])));
        }
    }
    // Nearest over ranks: ties broken by the smaller value, so every rank agrees.
    let dmin = -mesh.max(-best.0);
    let mine = if best.0 == dmin {
        best.1
    } else {
        f64::INFINITY
    };
    -mesh.max(-mine)
}
