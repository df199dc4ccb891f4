//! Output: XDMF/HDF5 fields ([`xdmf`]), `summary.json` ([`Summary`]) and the rank-0 log.
//!
//! Every run writes `summary.json` (cells, ranks, wall_s, cpu_s, effects, metrics,
//! timings): `study`, `validate` and the benchmarks read it.

pub mod particles;
pub mod plot;
pub mod progress;
pub mod reference;
pub mod xdmf;

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

/// Prints on rank 0 only (`log0!(rank, "...")`), above the live progress bar if one is
/// drawn ([`progress::eprint`]).
#[macro_export]
macro_rules! log0 {
    ($rank:expr, $($arg:tt)*) => {
        if $rank == 0 {
            $crate::io::progress::eprint(format_args!($($arg)*));
        }
    };
}

/// What one run reports.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct Summary {
    /// Case file.
    pub case: String,
    /// Mesh file read.
    pub mesh: String,
    /// Cells over all ranks.
    pub cells: usize,
    /// MPI ranks.
    pub ranks: usize,
    /// Wall time of the whole run (mesh read to output) [s].
    pub wall_s: f64,
    /// CPU time summed over ranks [s].
    pub cpu_s: f64,
    /// Effects the case enabled.
    pub effects: Vec<String>,
    /// Named numbers: errors, iteration counts, solve times.
    pub metrics: BTreeMap<String, f64>,
    /// Wall seconds per phase (rank 0).
    pub timings: BTreeMap<String, f64>,
    /// Solver description per field, e.g. `{"u": "cg+hypre"}`.
    pub solvers: BTreeMap<String, String>,
    /// Mesh quality summary.
    pub quality: Option<serde_json::Value>,
    /// The part of the mesh each rank owns (empty without a mesh).
    #[serde(default)]
    pub partition: Vec<RankPart>,
}

pub use crate::mesh::RankPart;

impl Summary {
    /// Writes `summary.json` into `dir` (temp file, then rename).
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        let path = dir.join("summary.json");
        let tmp = dir.join(".summary.json.tmp");
        let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        std::fs::write(&tmp, text + "\n")?;
        std::fs::rename(&tmp, &path)
    }

    /// Reads a `summary.json`.
    pub fn read(path: &Path) -> std::io::Result<Summary> {
        let text = std::fs::read_to_string(path)?;
        serde_json::from_str(&text).map_err(std::io::Error::other)
    }
}
