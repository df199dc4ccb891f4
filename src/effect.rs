//! The contract between an optional physical effect and the time loop.
//!
//! A case enables effects separately (free surface, surface tension, particles,
//! resolved coupling, lubrication, van der Waals, later evaporation and capillary
//! forces). Each is built from its case section as an `Option`: what is off is `None`,
//! allocates nothing and costs nothing. [`crate::step`] orders the stages of a step;
//! through this trait every effect also
//! - states its own limit on the next time step, with a name for the log
//!   ([`Effect::dt_limit`]: Courant, capillary (Eqs. 47–49), added mass, …);
//! - checks its state after each step ([`Effect::check`]), naming the stage, the cell or
//!   particle and the value ([`crate::diagnosis::Violation`]);
//! - adds its metrics to `summary.json` ([`Effect::metrics`]) and its fields to the
//!   output ([`Effect::output`]).
//!
//! Forces and torques on the particles are summed into their external load
//! ([`crate::particles::dem::ParticleSet::f_ext`]), which the step clears before the
//! effects add their parts: never overwritten.

use std::collections::BTreeMap;

use crate::diagnosis::Violation;
use crate::mesh::{Mesh, Vec3};

/// Metrics of a run (`summary.json`).
pub type Metrics = BTreeMap<String, f64>;

/// The largest next step an effect allows, and its name for the log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DtLimit {
    /// Largest step [s].
    pub dt: f64,
    /// Name (`courant`, `capillary`, `added mass`, …).
    pub name: &'static str,
}

/// Where the step is: for checks and messages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// Steps taken, this one included.
    pub step: usize,
    /// Time at the end of the step [s].
    pub time: f64,
    /// The step's size [s].
    pub dt: f64,
}

/// Cell fields for the output (owned cells), by name.
#[derive(Debug, Default)]
pub struct OutputFields {
    /// Scalars.
    pub scalars: Vec<(String, Vec<f64>)>,
    /// Vectors.
    pub vectors: Vec<(String, Vec<Vec3>)>,
}

impl OutputFields {
    /// Adds a scalar field.
    pub fn scalar(&mut self, name: &str, values: Vec<f64>) {
        self.scalars.push((name.to_string(), values));
    }

    /// Adds a vector field.
    pub fn vector(&mut self, name: &str, values: Vec<Vec3>) {
        self.vectors.push((name.to_string(), values));
    }
}

/// What every optional effect offers the loop. The defaults do nothing: an effect
/// implements what it has.
pub trait Effect {
    /// The effect's name in the log and in `summary.json`.
    fn name(&self) -> &'static str;

    /// The largest next step it allows after a step of `last_dt` (`None`: no limit).
    fn dt_limit(&self, _mesh: Option<&Mesh>, _last_dt: f64) -> Option<DtLimit> {
        None
    }

    /// Checks the state after a step. Collective where the effect lives on the mesh.
    fn check(&mut self, _mesh: Option<&Mesh>, _at: &StepInfo) -> Result<(), Violation> {
        Ok(())
    }

    /// Adds the effect's metrics at the end of a run at time `t` (collective where it
    /// lives on the mesh).
    fn metrics(&self, _mesh: Option<&Mesh>, _t: f64, _metrics: &mut Metrics) {}

    /// Adds the effect's cell fields to an output level.
    fn output(&self, _mesh: &Mesh, _fields: &mut OutputFields) {}
}
