//! The liquid front along a direction (`[free_surface.front]`), against a published
//! curve: $X(t) = \max\{(\mathbf C_P - \mathbf x_0)\cdot\hat{\mathbf e} : \alpha_P \ge \tfrac12\}$
//! over the cell centres (OpenFOAM's `fieldExtents` with threshold 0.5), written to
//! `front.csv`; with a reference, compared in the scales it is published in
//! ($Z = X/L$ against $T = t/t_s$), optionally after fitting a shift of its time origin.

use std::path::Path;

use super::{write_csv, ObserveError, Observer};
use crate::case::FrontSection;
use crate::effect::Metrics;
use crate::mesh::{Mesh, Vec3};
use crate::step::Effects;

/// Records the front every step.
pub struct FrontObserver {
    front: FrontSection,
    history: Vec<(f64, f64)>,
}

impl FrontObserver {
    /// The observer of `[free_surface.front]`, if the case has one.
    pub fn from_case(case: &crate::case::Case) -> Option<FrontObserver> {
        let front = case.free_surface.as_ref()?.front.clone()?;
        Some(FrontObserver {
            front,
            history: Vec::new(),
        })
    }
}

impl Observer for FrontObserver {
    fn sample(&mut self, mesh: Option<&Mesh>, fx: &Effects, t: f64, _step: usize) {
        if let (Some(mesh), Some(fs)) = (mesh, &fx.free_surface) {
            self.history
                .push((t, front_position(mesh, &fs.alpha.values, &self.front)));
        }
    }

    fn finish(
        &mut self,
        _mesh: Option<&Mesh>,
        _fx: &Effects,
        _t: f64,
        out: &Path,
        rank: usize,
        metrics: &mut Metrics,
    ) -> Result<(), ObserveError> {
        let (fr, history) = (&self.front, &self.history);
        let last = history.last().map_or(f64::NAN, |h| h.1);
        metrics.insert(
            "front_position".to_string(),
            last / fr.length_scale.unwrap_or(1.0),
        );
        if let Some(d) = front_deviation(history, fr, 0.0) {
            metrics.insert("front_rms_error".to_string(), d.rms);
            metrics.insert("front_max_error".to_string(), d.max);
            metrics.insert("front_points".to_string(), d.points as f64);
            let mut judged = d.rms;
            if fr.fit_time_shift {
                if let Some((shift, ds)) = best_time_shift(history, fr) {
                    metrics.insert("front_time_shift".to_string(), shift);
                    metrics.insert("front_shifted_rms_error".to_string(), ds.rms);
                    metrics.insert("front_shifted_max_error".to_string(), ds.max);
                    judged = ds.rms;
                }
            }
            if let Some(tol) = fr.tolerance {
                metrics.insert("front_pass".to_string(), f64::from(u8::from(judged <= tol)));
            }
        }
        if rank == 0 {
            write_front(out, history, fr)?;
        }
        Ok(())
    }
}

/// The front $X = \max\{(\mathbf C_P-\mathbf x_0)\cdot\hat{\mathbf e} : \alpha_P\ge\frac12\}$ over all
/// ranks (`-inf` without liquid).
fn front_position(mesh: &Mesh, alpha: &[f64], front: &FrontSection) -> f64 {
    let e = Vec3::from(front.direction).normalize();
    let x0 = Vec3::from(front.origin);
    let local = (0..mesh.n_owned)
        .filter(|&c| alpha[c] >= 0.5)
        .map(|c| (mesh.cell_centre[c] - x0).dot(&e))
        .fold(f64::NEG_INFINITY, f64::max);
    mesh.max(local)
}

/// The front's deviation from a reference curve, in the reference's units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrontDeviation {
    /// RMS of $Z - Z_{ref}$ at the reference times inside the run.
    pub rms: f64,
    /// Largest $|Z - Z_{ref}|$.
    pub max: f64,
    /// Reference points compared.
    pub points: usize,
}

/// $X$ of the recorded front `(t, X)` at time `t` (linear between steps), `None` outside.
fn front_at(history: &[(f64, f64)], t: f64) -> Option<f64> {
    let i = history
        .windows(2)
        .position(|w| w[0].0 <= t && t <= w[1].0)?;
    let ((t0, x0), (t1, x1)) = (history[i], history[i + 1]);
    Some(if t1 > t0 {
        x0 + (x1 - x0) * (t - t0) / (t1 - t0)
    } else {
        x1
    })
}

/// RMS and largest $|Z(T - \Delta T) - Z_{ref}(T)|$ of the recorded front at the reference
/// times (those inside the run); `None` without any.
pub fn front_deviation(
    history: &[(f64, f64)],
    front: &FrontSection,
    shift: f64,
) -> Option<FrontDeviation> {
    let (ls, ts) = (
        front.length_scale.unwrap_or(1.0),
        front.time_scale.unwrap_or(1.0),
    );
    let (mut sum2, mut worst, mut n) = (0.0, 0.0f64, 0usize);
    for (&tr, &zr) in front.reference_time.iter().zip(&front.reference_position) {
        let Some(x) = front_at(history, (tr - shift) * ts) else {
            continue;
        };
        let d = x / ls - zr;
        sum2 += d * d;
        worst = worst.max(d.abs());
        n += 1;
    }
    (n > 0).then(|| FrontDeviation {
        rms: (sum2 / n as f64).sqrt(),
        max: worst,
        points: n,
    })
}

/// The shift $\Delta T\in[-1, 1]$ (steps of $10^{-3}$) that minimises the RMS deviation over
/// the reference points the unshifted curve covers, and the deviation with it.
pub fn best_time_shift(
    history: &[(f64, f64)],
    front: &FrontSection,
) -> Option<(f64, FrontDeviation)> {
    let all = front_deviation(history, front, 0.0)?.points;
    (-1000..=1000)
        .map(|k| f64::from(k) * 1e-3)
        .filter_map(|s| {
            front_deviation(history, front, s)
                .filter(|d| d.points == all)
                .map(|d| (s, d))
        })
        .min_by(|a, b| a.1.rms.total_cmp(&b.1.rms))
}

/// `front.csv`: t [s], X [m], and the scaled T, Z.
fn write_front(out: &Path, history: &[(f64, f64)], fr: &FrontSection) -> Result<(), ObserveError> {
    let (ls, ts) = (fr.length_scale.unwrap_or(1.0), fr.time_scale.unwrap_or(1.0));
    let rows: Vec<[f64; 4]> = history
        .iter()
        .map(|&(t, x)| [t, x, t / ts, x / ls])
        .collect();
    write_csv(
        &out.join("front.csv"),
        "# liquid front (cell centres with alpha >= 0.5)\nt,X,T,Z",
        &rows,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn section(t: Vec<f64>, z: Vec<f64>) -> FrontSection {
        FrontSection {
            direction: [1.0, 0.0, 0.0],
            origin: [0.0; 3],
            length_scale: Some(2.0),
            time_scale: Some(0.5),
            reference_time: t,
            reference_position: z,
            fit_time_shift: true,
            tolerance: None,
        }
    }

    /// A front X = 2 (1 + T) (scales 2 m, 0.5 s) against a reference that lags it by
    /// 0.2 in T: raw RMS 0.2, the fitted shift 0.2 and nothing left after it; points
    /// outside the run are left out.
    #[test]
    fn the_fitted_time_shift_recovers_a_lag() {
        let history: Vec<(f64, f64)> = (0..=300)
            .map(|k| {
                let t = f64::from(k) * 0.01 * 0.5;
                (t, 2.0 * (1.0 + t / 0.5))
            })
            .collect();
        let t = vec![0.5, 1.0, 1.5, 2.0, 2.5, 9.0];
        let z: Vec<f64> = t.iter().map(|&x: &f64| 1.0 + (x - 0.2)).collect();
        let fr = section(t, z);
        let raw = front_deviation(&history, &fr, 0.0).unwrap();
        assert_eq!(raw.points, 5);
        assert!((raw.rms - 0.2).abs() < 1e-12 && (raw.max - 0.2).abs() < 1e-12);
        let (shift, after) = best_time_shift(&history, &fr).unwrap();
        assert!((shift - 0.2).abs() < 1e-9, "shift {shift}");
        assert!(after.rms < 1e-9, "{after:?}");
        // No reference point inside the run: nothing to report.
        assert!(front_deviation(&history, &section(vec![9.0], vec![1.0]), 0.0).is_none());
    }
}
