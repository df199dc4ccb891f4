//! Readers of reference data and of a run's own tables, for comparing them: two-column
//! reference curves (digitised experiments, published tables), the particle tracks of a
//! run's `particles.csv`, interpolation and the RMS deviation of two series.

use std::path::Path;

/// One sample of a particle: time, position, velocity.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    /// Time [s].
    pub t: f64,
    /// Position [m].
    pub x: [f64; 3],
    /// Velocity [m/s].
    pub v: [f64; 3],
}

/// The tracks of all particles in a run's `particles.csv`, indexed by id.
pub fn tracks(csv: &Path) -> Result<Vec<Vec<Sample>>, String> {
    let text = std::fs::read_to_string(csv).map_err(|e| format!("{}: {e}", csv.display()))?;
    let mut out: Vec<Vec<Sample>> = Vec::new();
    for (n, line) in text.lines().enumerate().skip(1) {
        let f: Vec<f64> = line
            .split(',')
            .take(8)
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("{}: line {}: bad number in `{line}`", csv.display(), n + 1))?;
        if f.len() < 8 {
            return Err(format!(
                "{}: line {}: too few columns",
                csv.display(),
                n + 1
            ));
        }
        let id = f[1] as usize;
        if out.len() <= id {
            out.resize(id + 1, Vec::new());
        }
        out[id].push(Sample {
            t: f[0],
            x: [f[2], f[3], f[4]],
            v: [f[5], f[6], f[7]],
        });
    }
    Ok(out)
}

/// A two-column reference curve (comment lines `#`, one header line).
pub fn reference_curve(path: &Path) -> Result<Vec<(f64, f64)>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let num = |k: usize| {
                f.get(k)
                    .and_then(|x| x.trim().parse::<f64>().ok())
                    .ok_or_else(|| format!("{}: bad line `{l}`", path.display()))
            };
            Ok((num(0)?, num(1)?))
        })
        .collect()
}

/// Linear interpolation in a time series (`None` outside it).
pub fn interpolate(series: &[(f64, f64)], t: f64) -> Option<f64> {
    let k = series.partition_point(|p| p.0 < t);
    if k == 0 {
        return (series.first()?.0 == t).then(|| series[0].1);
    }
    let (a, b) = (series[k - 1], *series.get(k)?);
    Some(a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0))
}

/// RMS of (computed − reference) at the reference times inside the run, and how many.
pub fn rms_deviation(computed: &[(f64, f64)], reference: &[(f64, f64)]) -> (f64, usize) {
    let d: Vec<f64> = reference
        .iter()
        .filter_map(|&(t, r)| interpolate(computed, t).map(|c| c - r))
        .collect();
    let n = d.len();
    (
        (d.iter().map(|x| x * x).sum::<f64>() / n.max(1) as f64).sqrt(),
        n,
    )
}
