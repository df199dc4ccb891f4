//! Wall-clock timers per phase (`timers.scope("solve")`) and process CPU time.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// Accumulated wall time per named phase.
#[derive(Debug, Default, Clone)]
pub struct Timers {
    totals: BTreeMap<&'static str, Duration>,
}

/// Adds the time from its creation to its drop to one phase.
pub struct Scope<'a> {
    timers: &'a mut Timers,
    name: &'static str,
    start: Instant,
}

impl Drop for Scope<'_> {
    fn drop(&mut self) {
        *self.timers.totals.entry(self.name).or_default() += self.start.elapsed();
    }
}

impl Timers {
    /// Starts timing `name` until the returned guard drops.
    pub fn scope(&mut self, name: &'static str) -> Scope<'_> {
        Scope {
            timers: self,
            name,
            start: Instant::now(),
        }
    }

    /// Adds a measured duration to `name`.
    pub fn add(&mut self, name: &'static str, d: Duration) {
        *self.totals.entry(name).or_default() += d;
    }

    /// Seconds spent in each phase.
    pub fn seconds(&self) -> BTreeMap<String, f64> {
        self.totals
            .iter()
            .map(|(k, v)| (k.to_string(), v.as_secs_f64()))
            .collect()
    }

    /// Seconds spent in one phase (0 if never timed).
    pub fn get(&self, name: &str) -> f64 {
        self.totals.get(name).map_or(0.0, |d| d.as_secs_f64())
    }
}

/// CPU time used by this process so far (user + system, all threads) [s].
pub fn process_cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own; the clock id is a constant.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return 0.0;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}
