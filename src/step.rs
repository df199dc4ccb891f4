//! The time step: the only place that orders the stages of a coupled step (ROADMAP,
//! paper Fig. 5). Today a step is the flow alone; free surface, evaporation, particles
//! and capillary forces insert their stages here, each behind its `Option`.
//!
//! ```text
//! choose dt (fixed, or from max_courant, capped by the output times and max_dt)
//! [free surface]   (later)
//! flow             momentum predictor, pressure correctors (PIMPLE)
//! [particles]      (later)
//! report           Courant, continuity error, iterations
//! ```

use crate::case::FlowSettings;
use crate::flow::{Flow, StepReport};
use crate::mesh::Mesh;
use crate::simulation::SimError;
use crate::timers::Timers;

/// Why the step has the size it has (logged).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DtReason {
    /// The case's fixed dt.
    Fixed,
    /// The Courant limit.
    Courant,
    /// Growth limited to 20% per step.
    Growth,
    /// `time.max_dt`.
    MaxDt,
    /// Shortened to land on an output time or the end.
    Output,
}

impl DtReason {
    /// Name for the log.
    pub fn name(self) -> &'static str {
        match self {
            DtReason::Fixed => "fixed",
            DtReason::Courant => "courant",
            DtReason::Growth => "growth limit",
            DtReason::MaxDt => "max_dt",
            DtReason::Output => "output time",
        }
    }
}

/// The next step size: the one place dt is decided.
pub fn choose_dt(
    flow: &Flow,
    mesh: &Mesh,
    settings: &FlowSettings,
    last_dt: f64,
    until: f64,
) -> (f64, DtReason) {
    let (mut dt, mut why) = match settings.max_courant {
        None => (settings.dt, DtReason::Fixed),
        Some(co_max) => {
            let co = flow.courant(mesh, last_dt);
            let target = if co > 0.0 {
                last_dt * co_max / co
            } else {
                f64::INFINITY
            };
            let grown = 1.2 * last_dt;
            let mut pick = (target, DtReason::Courant);
            if grown < pick.0 {
                pick = (grown, DtReason::Growth);
            }
            if settings.max_dt < pick.0 {
                pick = (settings.max_dt, DtReason::MaxDt);
            }
            pick
        }
    };
    // Land exactly on the next output time or the end (`until` is the time left).
    if dt >= until * (1.0 - 1e-9) {
        if (dt - until).abs() > 1e-9 * until {
            why = DtReason::Output;
        }
        dt = until;
    }
    (dt, why)
}

/// One coupled step of size `dt`.
pub fn advance(
    flow: &mut Flow,
    mesh: &Mesh,
    dt: f64,
    timers: &mut Timers,
) -> Result<StepReport, SimError> {
    flow.step(mesh, dt, timers)
}
