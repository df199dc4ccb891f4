//! Output: XDMF/HDF5 fields ([`xdmf`]), `summary.json` ([`Summary`]) and the rank-0 log.
//!
//! Every run writes `summary.json` (cells, ranks, wall_s, cpu_s, effects, metrics,
//! timings): `study`, `validate` and the benchmarks read it.

pub mod particles;
pub mod xdmf;

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

/// Prints on rank 0 only (`log0!(rank, "...")`).
#[macro_export]
macro_rules! log0 {
    ($rank:expr, $($arg:tt)*) => {
        if $rank == 0 {
            eprintln!($($arg)*);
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

/// The cells one rank owns: how many and the bounding box of their centres [m].
#[derive(Debug, Clone, Copy, Serialize, Deserialize, Default, PartialEq)]
pub struct RankPart {
    /// Owned cells.
    pub cells: usize,
    /// Smallest cell-centre coordinates.
    pub min: [f64; 3],
    /// Largest cell-centre coordinates.
    pub max: [f64; 3],
}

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

    /// The run already finished in `dir` for `case`: its `summary.json` when that is newer
    /// than the case file and read the mesh the case reads now (for a `.geo`, the one its
    /// parameters give: a `--param` override or a study level is another mesh). A run is
    /// only written complete, so a summary means a finished run; an edited case or other
    /// mesh parameters make it stale. `None` when there is none or it is stale. The
    /// errors against `[coupling.reference]` are recomputed with the case's reference.
    pub fn finished(dir: &Path, case: &crate::case::Case) -> std::io::Result<Option<Summary>> {
        let path = dir.join("summary.json");
        let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified());
        let Ok(written) = modified(&path) else {
            return Ok(None);
        };
        if written <= modified(&case.path)? {
            return Ok(None);
        }
        let mut summary = Summary::read(&path)
            .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", path.display())))?;
        let name = |p: &Path| p.file_name().map(|n| n.to_os_string());
        let expected = crate::simulation::mesh_file_name(case);
        if expected.is_none() || name(Path::new(&summary.mesh)) != expected {
            return Ok(None);
        }
        crate::coupling::run::reference_metrics(case, dir, &mut summary.metrics);
        Ok(Some(summary))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Goal: a finished run is read back only for the mesh it ran on: the same case with
    /// other gmsh parameters (`validate --param h=...`, another study level) is stale.
    #[test]
    fn a_finished_run_is_reused_only_for_its_own_mesh() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let case = crate::case::Case::load(&root.join("cases/drag/case4.toml")).unwrap();
        let dir = std::env::temp_dir().join(format!("meniscus-finished-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        assert!(Summary::finished(&dir, &case).unwrap().is_none());
        let name = crate::simulation::mesh_file_name(&case).unwrap();
        let summary = Summary {
            mesh: Path::new("/somewhere/else")
                .join(&name)
                .display()
                .to_string(),
            cells: 7,
            ..Summary::default()
        };
        summary.write(&dir).unwrap();
        assert_eq!(Summary::finished(&dir, &case).unwrap().unwrap().cells, 7);
        let mut p = case.mesh_parameters.clone();
        p.insert("h".into(), 0.0004);
        let coarse = case.with_mesh(None, p);
        assert!(Summary::finished(&dir, &coarse).unwrap().is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Goal: the error against `[coupling.reference]` of a run read back is the one
    /// against the reference the case states now, not the one stored when it ran; a
    /// summary without `particle0_settling_velocity` (older runs) takes particle 0's
    /// velocity along gravity.
    #[test]
    fn a_reused_run_is_compared_with_the_current_reference() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let case = crate::case::Case::load(&root.join("cases/drag/case5.toml")).unwrap();
        let u_ref = case
            .file
            .coupling
            .as_ref()
            .and_then(|c| c.reference.as_ref())
            .and_then(|r| r.terminal_settling_velocity)
            .unwrap();
        let dir = std::env::temp_dir().join(format!("meniscus-reference-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut summary = Summary {
            mesh: crate::simulation::mesh_file_name(&case)
                .unwrap()
                .to_string_lossy()
                .into_owned(),
            ..Summary::default()
        };
        let m = &mut summary.metrics;
        m.insert("terminal_settling_velocity_error".into(), 0.5);
        for (k, v) in [("x", 1e-9), ("y", -1e-9), ("z", -1.1 * u_ref)] {
            m.insert(format!("particle0_v{k}"), v);
        }
        summary.write(&dir).unwrap();
        let back = Summary::finished(&dir, &case).unwrap().unwrap();
        let e = back.metrics["terminal_settling_velocity_error"];
        assert!((e - 0.1).abs() < 1e-9, "{e}");
        summary
            .metrics
            .insert("particle0_settling_velocity".into(), 0.95 * u_ref);
        summary.write(&dir).unwrap();
        let back = Summary::finished(&dir, &case).unwrap().unwrap();
        let e = back.metrics["terminal_settling_velocity_error"];
        assert!((e - 0.05).abs() < 1e-9, "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
