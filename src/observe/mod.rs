//! Observers: what a run measures beside the physics, sampled after every good step and
//! reported at the end (metrics in `summary.json`, time series as CSV), each built from
//! the case section that asks for it. They read the effects' state and never change it.
//!
//! - [`front`]: the liquid front against a published curve (`[free_surface.front]`);
//! - [`drop`]: spurious currents and the pressure jump of a drop against Laplace, the
//!   frequency of a shape oscillation;
//! - [`sessile`]: a sessile drop's cap height and contact radius against the cap of its
//!   volume and contact angle;
//! - [`plate`]: the meniscus of a pool at a vertical plate against the exact plate
//!   solution;
//! - [`fibre`], [`fibre_meniscus`]: the exact meniscus on a vertical fibre and the
//!   fibre meniscus of a run (a fixed cylinder) against it;
//! - [`bubble`]: a rising bubble's benchmark quantities (Hysing et al. 2009);
//! - [`settling`]: the settling of resolved particles against `[coupling.reference]`;
//! - [`floating`]: a particle floating at the free surface against Archimedes;
//! - [`young_laplace`]: the exact meniscus of a sphere held across the interface;
//! - [`compare`]: fields sampled along a line against a reference CSV (`[[compare]]`);
//! - [`ShapeObserver`]: the L1 shape error of a prescribed flow that returns the liquid
//!   to its start.

pub mod bubble;
pub mod compare;
pub mod drop;
pub mod fibre;
pub mod fibre_meniscus;
pub mod floating;
pub mod front;
pub mod plate;
pub mod sessile;
pub mod settling;
pub mod young_laplace;

use std::path::Path;

use crate::case::Case;
use crate::effect::Metrics;
use crate::mesh::Mesh;
use crate::step::Effects;

/// Why an observer cannot report.
#[derive(Debug, thiserror::Error)]
pub enum ObserveError {
    /// Writing its CSV failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// OS error.
        source: std::io::Error,
    },
    /// A reference it compares with cannot be read.
    #[error("{0}")]
    Input(String),
}

/// A measurement of a run.
pub trait Observer {
    /// After the start (`step` 0) and after every good step, at time `t`.
    /// Collective where it measures on the mesh.
    fn sample(&mut self, mesh: Option<&Mesh>, fx: &Effects, t: f64, step: usize);

    /// At the end of the run (time `t`): adds its metrics, writes its files into `out`
    /// on rank 0. Collective where it measures on the mesh.
    fn finish(
        &mut self,
        mesh: Option<&Mesh>,
        fx: &Effects,
        t: f64,
        out: &Path,
        rank: usize,
        metrics: &mut Metrics,
    ) -> Result<(), ObserveError>;
}

/// The observers a case asks for.
pub fn from_case(case: &Case, mesh: Option<&Mesh>, fx: &Effects) -> Vec<Box<dyn Observer>> {
    let mut v: Vec<Box<dyn Observer>> = Vec::new();
    if let Some(o) = drop::CapillaryObserver::from_case(case) {
        v.push(Box::new(o));
    }
    if let Some(o) = drop::OscillationObserver::from_case(case) {
        v.push(Box::new(o));
    }
    if let Some(o) = sessile::SessileObserver::from_case(case) {
        v.push(Box::new(o));
    }
    if let Some(o) = bubble::BubbleObserver::from_case(case, mesh) {
        v.push(Box::new(o));
    }
    if let Some(o) = front::FrontObserver::from_case(case) {
        v.push(Box::new(o));
    }
    if let Some(o) = plate::MeniscusObserver::from_case(case) {
        v.push(Box::new(o));
    }
    if let Some(o) = fibre_meniscus::FibreMeniscusObserver::from_case(case) {
        v.push(Box::new(o));
    }
    if let Some(o) = floating::FloatingObserver::from_case(case) {
        v.push(Box::new(o));
    }
    if let Some(o) = settling::SettlingObserver::from_case(case) {
        v.push(Box::new(o));
    }
    if let Some(o) = compare::CompareObserver::from_case(case) {
        v.push(Box::new(o));
    }
    if let Some(o) = ShapeObserver::from_effects(fx) {
        v.push(Box::new(o));
    }
    v
}

/// The L1 shape error $\sum_P V_P|\alpha_P - \alpha^0_P| / \sum_P V_P\alpha^0_P$ of a
/// prescribed flow (the error of a flow that returns the liquid to where it started).
pub struct ShapeObserver {
    initial: Vec<f64>,
}

impl ShapeObserver {
    /// With a prescribed velocity and a free surface: keeps the initial $\alpha$.
    pub fn from_effects(fx: &Effects) -> Option<ShapeObserver> {
        fx.prescribed.as_ref()?;
        Some(ShapeObserver {
            initial: fx.free_surface.as_ref()?.alpha.values.clone(),
        })
    }
}

impl Observer for ShapeObserver {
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
        let (Some(mesh), Some(fs)) = (mesh, &fx.free_surface) else {
            return Ok(());
        };
        let a = &fs.alpha.values;
        let shape = mesh.sum(
            (0..mesh.n_owned)
                .map(|c| (a[c] - self.initial[c]).abs() * mesh.cell_volume[c])
                .sum::<f64>(),
        ) / fs.stats.initial_volume;
        metrics.insert("shape_error".to_string(), shape);
        Ok(())
    }
}

/// A two-column time series as CSV under `header` (comment and column lines).
pub(crate) fn write_series(
    path: &Path,
    header: &str,
    rows: &[(f64, f64)],
) -> Result<(), ObserveError> {
    let rows: Vec<[f64; 2]> = rows.iter().map(|&(a, b)| [a, b]).collect();
    write_csv(path, header, &rows)
}

/// Rows of numbers as CSV (`%.6e`) under `header`.
pub(crate) fn write_csv<const N: usize>(
    path: &Path,
    header: &str,
    rows: &[[f64; N]],
) -> Result<(), ObserveError> {
    let mut text = format!("{header}\n");
    for row in rows {
        let cells: Vec<String> = row.iter().map(|v| format!("{v:.6e}")).collect();
        text.push_str(&cells.join(","));
        text.push('\n');
    }
    std::fs::write(path, text).map_err(|source| ObserveError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// $\int_a^b f$ by composite Simpson over `n` (even) intervals.
pub fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let h = (b - a) / n as f64;
    let sum: f64 = (0..=n)
        .map(|k| {
            let w = if k == 0 || k == n {
                1.0
            } else if k % 2 == 1 {
                4.0
            } else {
                2.0
            };
            w * f(a + k as f64 * h)
        })
        .sum();
    sum * h / 3.0
}
