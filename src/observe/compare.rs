//! `[[compare]]`: a flow field sampled along a line at the end of a run (least-squares
//! linear reconstruction at the sample points, [`crate::probe`]) against a reference
//! CSV (e.g. Ghia et al. 1982's cavity centrelines); reported as `<name>_max_error` and
//! `<name>_rms_error`, scaled by the section's `scale`.

use std::path::Path;

use super::{ObserveError, Observer};
use crate::case::Case;
use crate::effect::Metrics;
use crate::mesh::{Mesh, Vec3};
use crate::probe::CompareSection;
use crate::step::Effects;

/// The comparisons of a flow case.
pub struct CompareObserver {
    sections: Vec<CompareSection>,
    dir: std::path::PathBuf,
}

impl CompareObserver {
    /// The observer of a flow case's `[[compare]]` sections, if it has any.
    pub fn from_case(case: &Case) -> Option<CompareObserver> {
        case.flow.as_ref()?;
        if case.file.compare.is_empty() {
            return None;
        }
        Some(CompareObserver {
            sections: case.file.compare.clone(),
            dir: case.path.parent().unwrap_or(Path::new(".")).to_path_buf(),
        })
    }
}

impl Observer for CompareObserver {
    fn sample(&mut self, _mesh: Option<&Mesh>, _fx: &Effects, _t: f64, _step: usize) {}

    fn finish(
        &mut self,
        mesh: Option<&Mesh>,
        fx: &Effects,
        _t: f64,
        _out: &Path,
        _rank: usize,
        metrics: &mut Metrics,
    ) -> Result<(), ObserveError> {
        let (Some(mesh), Some(flow)) = (mesh, &fx.flow) else {
            return Ok(());
        };
        let lsq =
            crate::discretisation::fvc::LeastSquares::new(mesh).map_err(ObserveError::Input)?;
        for c in &self.sections {
            let data = crate::probe::read_columns(&self.dir.join(&c.file), &c.position, &c.value)
                .map_err(ObserveError::Input)?;
            let field = if c.field == "p" {
                flow.pressure_field(mesh)
            } else {
                flow.u.component(
                    c.component,
                    vec![crate::fields::BoundaryCondition::ZeroGradient; mesh.patches.len()],
                )
            };
            let grad = lsq.grad(mesh, &field);
            let (mut max, mut sum2) = (0.0f64, 0.0);
            let mut used = 0usize;
            for (s, reference) in &data {
                if c.exclude.iter().any(|e| (e - s).abs() < 1e-9) {
                    continue;
                }
                used += 1;
                let mut x = Vec3::from(c.at);
                x[c.along] = *s;
                let v = crate::probe::sample(mesh, &field, &grad, &x);
                let e = (v - reference).abs() / c.scale;
                max = max.max(e);
                sum2 += e * e;
            }
            metrics.insert(format!("{}_max_error", c.name), max);
            metrics.insert(
                format!("{}_rms_error", c.name),
                (sum2 / used.max(1) as f64).sqrt(),
            );
        }
        Ok(())
    }
}
