//! The figures of a drop: its spurious currents and pressure jump against Laplace's
//! $\sigma\kappa$ (any case with surface tension), and the frequency of its shape
//! oscillation from the kinetic energy (`[free_surface.oscillation]`).

use std::path::Path;

use super::{write_series, ObserveError, Observer};
use crate::effect::Metrics;
use crate::fields::ScalarField;
use crate::flow::Flow;
use crate::mesh::Mesh;
use crate::step::Effects;

/// The capillary number $Ca = \mu_l\max|\mathbf u|/\sigma$ every step (`capillary.csv`),
/// and the liquid's own ($\max$ over the cells with $\alpha \ge \tfrac12$: the currents in
/// a drop whose gas moves, e.g. away from an evaporating interface); at the end the
/// pressure jump and mean curvature of the interface; with `free_surface.exact_curvature`
/// a static interface: its spurious velocity and errors.
pub struct CapillaryObserver {
    exact_curvature: Option<f64>,
    history: Vec<(f64, f64)>,
    liquid_max: f64,
}

impl CapillaryObserver {
    /// The observer of a case with surface tension.
    pub fn from_case(case: &crate::case::Case) -> Option<CapillaryObserver> {
        let fs = case.free_surface.as_ref()?;
        fs.surface_tension?;
        Some(CapillaryObserver {
            exact_curvature: fs.exact_curvature,
            history: Vec::new(),
            liquid_max: 0.0,
        })
    }
}

impl Observer for CapillaryObserver {
    fn sample(&mut self, mesh: Option<&Mesh>, fx: &Effects, t: f64, step: usize) {
        if step == 0 {
            return;
        }
        if let (Some(mesh), Some(flow), Some(st), Some(fs)) =
            (mesh, &fx.flow, &fx.tension, &fx.free_surface)
        {
            let mu_l = fs.phases.map_or(flow.settings.viscosity, |p| p.mu_l);
            self.history
                .push((t, mu_l * flow.max_speed(mesh) / st.sigma));
            let liquid = (0..mesh.n_owned)
                .filter(|&c| fs.alpha.values[c] >= 0.5)
                .map(|c| flow.u.values[c].norm())
                .fold(0.0, f64::max);
            self.liquid_max = self.liquid_max.max(mu_l * mesh.max(liquid) / st.sigma);
        }
    }

    fn finish(
        &mut self,
        mesh: Option<&Mesh>,
        fx: &Effects,
        _t: f64,
        out: &Path,
        rank: usize,
        metrics: &mut Metrics,
    ) -> Result<(), ObserveError> {
        let (Some(mesh), Some(flow), Some(st), Some(fs)) =
            (mesh, &fx.flow, &fx.tension, &fx.free_surface)
        else {
            return Ok(());
        };
        let ca_end = self.history.last().map_or(0.0, |h| h.1);
        let ca_max = self.history.iter().map(|h| h.1).fold(0.0, f64::max);
        metrics.insert("capillary_number".to_string(), ca_end);
        metrics.insert("capillary_number_max".to_string(), ca_max);
        metrics.insert("capillary_number_liquid_max".to_string(), self.liquid_max);
        let (jump, k_mean, k_err) =
            laplace_check(mesh, flow, &fs.alpha, &st.kappa, self.exact_curvature);
        metrics.insert("pressure_jump".to_string(), jump);
        metrics.insert("mean_curvature".to_string(), k_mean);
        if let Some(k) = self.exact_curvature {
            // A static interface: any velocity is an error; its largest over the run, as
            // a capillary number, joins the study's error table.
            metrics.insert("spurious_capillary_error".to_string(), ca_max);
            metrics.insert("curvature_error".to_string(), k_err);
            metrics.insert(
                "pressure_jump_error".to_string(),
                (jump - st.sigma * k).abs() / (st.sigma * k).abs(),
            );
        }
        if rank == 0 {
            write_series(
                &out.join("capillary.csv"),
                "# spurious currents: Ca = mu_l max|u| / sigma\nt,Ca",
                &self.history,
            )?;
        }
        Ok(())
    }
}

/// The kinetic energy every step (`energy.csv`) and the oscillation's frequency from it.
pub struct OscillationObserver {
    section: crate::case::OscillationSection,
    energy: Vec<(f64, f64)>,
}

impl OscillationObserver {
    /// The observer of `[free_surface.oscillation]`, if the case has one.
    pub fn from_case(case: &crate::case::Case) -> Option<OscillationObserver> {
        let section = case.free_surface.as_ref()?.oscillation.clone()?;
        Some(OscillationObserver {
            section,
            energy: Vec::new(),
        })
    }
}

impl Observer for OscillationObserver {
    fn sample(&mut self, mesh: Option<&Mesh>, fx: &Effects, t: f64, _step: usize) {
        if let (Some(mesh), Some(flow)) = (mesh, &fx.flow) {
            self.energy.push((t, flow.kinetic_energy(mesh)));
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
        if rank == 0 {
            write_series(
                &out.join("energy.csv"),
                "# kinetic energy of the oscillation [J]\nt,KE",
                &self.energy,
            )?;
        }
        let osc = &self.section;
        if let Some((omega, minima, growth)) = oscillation_frequency(&self.energy) {
            let err = (omega - osc.frequency).abs() / osc.frequency;
            metrics.insert("oscillation_frequency".to_string(), omega);
            metrics.insert("oscillation_frequency_error".to_string(), err);
            metrics.insert("oscillation_minima".to_string(), minima as f64);
            metrics.insert("oscillation_energy_ratio".to_string(), growth);
            if let Some(tol) = osc.tolerance {
                metrics.insert(
                    "oscillation_pass".to_string(),
                    f64::from(u8::from(err <= tol && growth <= 1.0)),
                );
            }
        }
        Ok(())
    }
}

/// The angular frequency $\omega = \pi/\overline{\Delta t}$ of an oscillation from the
/// minima of its kinetic energy `(t, E)`, their count, and the last maximum over the
/// first. Extrema are taken with hysteresis, so that noise on the energy does not count:
/// a maximum once $E$ has fallen below a quarter of the largest value since the last
/// minimum, a minimum once it has risen above four times the smallest since the last
/// maximum; each minimum is refined by the parabola through the sample and its
/// neighbours. The spacing is from $t = 0$ when there is only one. `None` without one.
pub fn oscillation_frequency(energy: &[(f64, f64)]) -> Option<(f64, usize, f64)> {
    let vertex = |i: usize| -> f64 {
        if i == 0 || i + 1 >= energy.len() {
            return energy[i].0;
        }
        let ((t0, e0), (t1, e1), (t2, e2)) = (energy[i - 1], energy[i], energy[i + 1]);
        let (d0, d2) = (t0 - t1, t2 - t1);
        let denom = d0 * d2 * (d0 - d2);
        if denom == 0.0 {
            return t1;
        }
        let a = ((e0 - e1) * d2 - (e2 - e1) * d0) / denom;
        let b = ((e2 - e1) * d0 * d0 - (e0 - e1) * d2 * d2) / denom;
        if a > 0.0 {
            (t1 - b / (2.0 * a)).clamp(t0, t2)
        } else {
            t1
        }
    };
    let (mut minima, mut maxima) = (Vec::new(), Vec::new());
    // Rising from the initial rest: look for a maximum first.
    let mut rising = true;
    let mut extreme = 0usize;
    for (i, &(_, e)) in energy.iter().enumerate() {
        if rising {
            if e > energy[extreme].1 {
                extreme = i;
            } else if e < 0.25 * energy[extreme].1 {
                maxima.push(energy[extreme].1);
                rising = false;
                extreme = i;
            }
        } else if e < energy[extreme].1 {
            extreme = i;
        } else if e > 4.0 * energy[extreme].1 {
            minima.push(vertex(extreme));
            rising = true;
            extreme = i;
        }
    }
    // A last minimum the run ends shortly after.
    if !rising && extreme + 1 < energy.len() && energy[extreme + 1].1 > energy[extreme].1 {
        minima.push(vertex(extreme));
    }
    let first = *minima.first()?;
    let spacing = if minima.len() > 1 {
        (minima[minima.len() - 1] - first) / (minima.len() - 1) as f64
    } else {
        first
    };
    let growth = match (maxima.first(), maxima.last()) {
        (Some(a), Some(b)) if *a > 0.0 => b / a,
        _ => f64::NAN,
    };
    Some((std::f64::consts::PI / spacing, minima.len(), growth))
}

/// The static-interface figures: the pressure jump (volume means of $p$ over the cells
/// with $\alpha > 0.99$ and with $\alpha < 0.01$), the mean curvature of the cut cells
/// (volume-weighted), and its RMS deviation from `exact` relative to it (NaN without).
fn laplace_check(
    mesh: &Mesh,
    flow: &Flow,
    alpha: &ScalarField,
    kappa: &[f64],
    exact: Option<f64>,
) -> (f64, f64, f64) {
    let p = flow.pressure(mesh);
    let (mut pin, mut vin, mut pout, mut vout) = (0.0, 0.0, 0.0, 0.0);
    let (mut ks, mut kv, mut e2) = (0.0, 0.0, 0.0);
    for c in 0..mesh.n_owned {
        let (a, v) = (alpha.values[c], mesh.cell_volume[c]);
        if a > 0.99 {
            pin += p[c] * v;
            vin += v;
        } else if a < 0.01 {
            pout += p[c] * v;
            vout += v;
        }
        let cut = a > crate::interface::curvature::CUT_EPSILON
            && a < 1.0 - crate::interface::curvature::CUT_EPSILON;
        if cut && kappa.get(c).is_some_and(|k| k.is_finite()) {
            ks += kappa[c] * v;
            kv += v;
            if let Some(k) = exact {
                e2 += (kappa[c] - k).powi(2) * v;
            }
        }
    }
    let jump = mesh.sum(pin) / mesh.sum(vin) - mesh.sum(pout) / mesh.sum(vout);
    let kv = mesh.sum(kv);
    let mean = mesh.sum(ks) / kv;
    let err = exact.map_or(f64::NAN, |k| (mesh.sum(e2) / kv).sqrt() / k.abs());
    (jump, mean, err)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// E = 1 - cos(2 w t) sampled unevenly: w recovered to 1e-4, three minima, energy
    /// ratio 1; a decaying E(t) e^{-t} gives a ratio below 1.
    #[test]
    fn oscillation_frequency_from_energy_minima() {
        let w = 77.42;
        let samples = |decay: f64| -> Vec<(f64, f64)> {
            (0..=1000)
                .map(|k| {
                    let t = 0.13 * (f64::from(k) / 1000.0).powf(1.1);
                    (t, (1.0 - (2.0 * w * t).cos()) * (-decay * t).exp())
                })
                .collect()
        };
        let (omega, n, ratio) = oscillation_frequency(&samples(0.0)).unwrap();
        assert!((omega / w - 1.0).abs() < 1e-4, "{omega}");
        assert_eq!(n, 3);
        assert!((ratio - 1.0).abs() < 1e-3, "{ratio}");
        let (_, _, ratio) = oscillation_frequency(&samples(10.0)).unwrap();
        assert!(ratio < 0.5, "{ratio}");
        assert!(oscillation_frequency(&[(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)]).is_none());
    }
}
