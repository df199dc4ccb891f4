//! The per-step output of a run on rank 0: a live bar on a terminal (one rank), else a
//! step line every 2 s and at the last step.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// How a run reports its steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Progress {
    /// No per-step output.
    #[default]
    Quiet,
    /// A live bar when standard error is a terminal and the run has one rank, else the
    /// step lines.
    Auto,
    /// The step lines, even on a terminal.
    Verbose,
}

/// Bar positions from t = 0 to the end time.
const TICKS: u64 = 1_000_000;
/// Seconds between two step lines.
const LINE_EVERY: f64 = 2.0;
/// The bar while running: simulated time as its position, the message (time, step, dt
/// and why, cut short on a narrow terminal), wall time elapsed and the time left
/// estimated from the simulated time.
const RUNNING: &str =
    "{spinner} [{bar:12}] {percent:>3}% {wide_msg} {elapsed_precise}, ~{eta} left";
/// The bar once the run is through.
const DONE: &str = "  [{bar:12}] {percent:>3}% {wide_msg} {elapsed_precise} wall";
/// The bar of a run that stopped before its end time.
const STOPPED: &str = "  [{bar:12}] {percent:>3}% {wide_msg} {elapsed_precise} wall, stopped";

/// The live bar of the run in progress, if one is drawn: [`eprint`] prints above it.
static LIVE: std::sync::Mutex<Option<ProgressBar>> = std::sync::Mutex::new(None);

/// Prints a line on standard error; while a bar is drawn, above it (the bar hidden for
/// the moment and redrawn below), so that warnings during a step do not tear it.
pub fn eprint(args: std::fmt::Arguments) {
    let live = LIVE.lock().ok().and_then(|l| l.clone());
    match live {
        Some(b) => b.suspend(|| eprintln!("{args}")),
        None => eprintln!("{args}"),
    }
}

fn set_live(bar: Option<&ProgressBar>) {
    if let Ok(mut l) = LIVE.lock() {
        *l = bar.cloned();
    }
}

enum Kind {
    Silent,
    Lines(Instant),
    Bar(ProgressBar),
}

/// The per-step output of one run. Dropped before [`StepLog::finish`] (a failed run),
/// the bar stays where the run stopped.
pub struct StepLog {
    kind: Kind,
    end_time: f64,
}

impl StepLog {
    /// Starts the output of a run to `end_time` on `rank` of `ranks`: a bar for
    /// [`Progress::Auto`] on one rank with standard error a terminal, lines for
    /// [`Progress::Verbose`] and the other `Auto` runs, nothing for [`Progress::Quiet`]
    /// and on ranks other than 0.
    pub fn start(mode: Progress, rank: i32, ranks: i32, end_time: f64) -> StepLog {
        let kind = match mode {
            _ if rank != 0 => Kind::Silent,
            Progress::Quiet => Kind::Silent,
            Progress::Auto if ranks == 1 && std::io::stderr().is_terminal() => {
                let b = bar(end_time);
                set_live(Some(&b));
                Kind::Bar(b)
            }
            Progress::Auto | Progress::Verbose => Kind::Lines(Instant::now()),
        };
        StepLog { kind, end_time }
    }

    /// Records a step done (`steps` so far, now at `t`, its size `dt` and why): moves the
    /// bar, or returns true when its step line is due (2 s after the last one, and at the
    /// end time).
    pub fn step(&mut self, steps: usize, t: f64, dt: f64, why: &str) -> bool {
        match &mut self.kind {
            Kind::Silent => false,
            Kind::Lines(last) => {
                let due =
                    last.elapsed().as_secs_f64() > LINE_EVERY || t >= self.end_time * (1.0 - 1e-12);
                if due {
                    *last = Instant::now();
                }
                due
            }
            Kind::Bar(b) => {
                b.set_position(position(t, self.end_time));
                b.set_message(message(steps, t, self.end_time, dt, why));
                false
            }
        }
    }

    /// Ends the output of a run that reached its end time: the bar stays, full, with the
    /// wall time taken.
    pub fn finish(self) {
        if let Kind::Bar(b) = &self.kind {
            set_live(None);
            b.set_style(style(DONE));
            b.finish();
        }
    }
}

impl Drop for StepLog {
    fn drop(&mut self) {
        if let Kind::Bar(b) = &self.kind {
            set_live(None);
            if !b.is_finished() {
                b.set_style(style(STOPPED));
                b.abandon();
            }
        }
    }
}

/// A bar on standard error from t = 0 to `end_time`, redrawn at least every 250 ms so
/// that the wall time moves during a long step.
fn bar(end_time: f64) -> ProgressBar {
    let b = ProgressBar::with_draw_target(Some(TICKS), ProgressDrawTarget::stderr());
    b.set_style(style(RUNNING));
    b.set_message(message(0, 0.0, end_time, 0.0, "start"));
    b.enable_steady_tick(Duration::from_millis(250));
    b
}

/// The bar's look with `template`.
fn style(template: &str) -> ProgressStyle {
    ProgressStyle::with_template(template)
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ")
}

/// The bar position of simulated time `t`.
fn position(t: f64, end_time: f64) -> u64 {
    if end_time > 0.0 {
        ((t / end_time).clamp(0.0, 1.0) * TICKS as f64).round() as u64
    } else {
        TICKS
    }
}

/// The bar's message: simulated time of end time, step, its size and why.
fn message(steps: usize, t: f64, end_time: f64, dt: f64, why: &str) -> String {
    format!("t {t:.4e}/{end_time:.4e} s  step {steps}  dt {dt:.3e} ({why})")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The position follows simulated time and stays on the bar.
    #[test]
    fn position_is_the_simulated_fraction() {
        assert_eq!(position(0.0, 2.0), 0);
        assert_eq!(position(0.5, 2.0), TICKS / 4);
        assert_eq!(position(3.0, 2.0), TICKS);
        assert_eq!(position(1.0, 0.0), TICKS);
    }

    /// Off a terminal, a step line is due at the end time and not again right after.
    #[test]
    fn lines_at_the_end_time() {
        let mut log = StepLog {
            kind: Kind::Lines(Instant::now()),
            end_time: 1.0,
        };
        assert!(!log.step(1, 0.5, 0.5, "courant"));
        assert!(log.step(2, 1.0, 0.5, "output time"));
        let mut quiet = StepLog::start(Progress::Quiet, 0, 1, 1.0);
        assert!(!quiet.step(1, 1.0, 1.0, "courant"));
    }
}
