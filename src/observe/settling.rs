//! The settling of the resolved particles (a coupled run): particle 0's speed along
//! gravity every step, its peak outside the unresolved gap at the walls and at the end,
//! against `[coupling.reference]` (speeds, measured velocity and gap curves); the
//! superficial velocity of the domain; the first particles' positions, velocities and
//! fluid forces, and their capillary forces with `[coupling.capillary]`.

use std::path::Path;

use super::{ObserveError, Observer};
use crate::case::coupling::gap_geometry;
use crate::case::Case;
use crate::effect::Metrics;
use crate::mesh::{Mesh, Vec3};
use crate::step::Effects;

/// Particle 0's settling speed, every step.
pub struct SettlingObserver {
    down: Vec3,
    peak: f64,
    last: f64,
    near_wall: Vec<crate::particles::mesh_wall::WallPoint>,
}

impl SettlingObserver {
    /// The observer of a coupled case.
    pub fn from_case(case: &Case) -> Option<SettlingObserver> {
        case.file.coupling.as_ref()?;
        let down = Vec3::from(case.flow.as_ref()?.gravity)
            .try_normalize(0.0)
            .unwrap_or(Vec3::zeros());
        Some(SettlingObserver {
            down,
            peak: 0.0,
            last: 0.0,
            near_wall: Vec::new(),
        })
    }
}

impl Observer for SettlingObserver {
    fn sample(&mut self, _mesh: Option<&Mesh>, fx: &Effects, _t: f64, step: usize) {
        let (Some(p), Some(c)) = (&fx.particles, &fx.coupling) else {
            return;
        };
        if step == 0 {
            return;
        }
        let dem = &p.dem;
        if let Some(k) = dem.index_of(0) {
            self.last = dem.particles.v[k].dot(&self.down);
            // The peak of the resolved settling: not within the unresolved gap (two
            // cells, `forcing::GAP_CELLS`) of a DEM wall, where the forcing leaves the
            // wall cells free and the particle falls the last cell almost unresisted
            // (ten Cate E3 at 10 cells per diameter: 0.0900 m/s there against the
            // peak of 0.0856 m/s at h/d ≈ 2).
            let r = dem.particles.radius[k];
            let reach = r + crate::coupling::forcing::GAP_CELLS * c.h_p;
            self.near_wall.clear();
            for wall in &dem.walls {
                wall.touching(&dem.particles.x[k], reach, &mut self.near_wall);
            }
            if self.near_wall.is_empty() {
                self.peak = self.peak.max(self.last);
            }
        }
    }

    fn finish(
        &mut self,
        mesh: Option<&Mesh>,
        fx: &Effects,
        _t: f64,
        _out: &Path,
        _rank: usize,
        metrics: &mut Metrics,
    ) -> Result<(), ObserveError> {
        let (Some(mesh), Some(flow), Some(p), Some(c)) =
            (mesh, &fx.flow, &fx.particles, &fx.coupling)
        else {
            return Ok(());
        };
        metrics.insert("particle0_peak_settling_velocity".to_string(), self.peak);
        metrics.insert("particle0_settling_velocity".to_string(), self.last);
        // Volume-averaged (superficial) velocity of the whole domain, particles included.
        let (mut mom, mut vol) = (Vec3::zeros(), 0.0);
        for cell in 0..mesh.n_owned {
            mom += flow.u.values[cell] * mesh.cell_volume[cell];
            vol += mesh.cell_volume[cell];
        }
        let vol = mesh.sum(vol);
        for (a, name) in ["x", "y", "z"].iter().enumerate() {
            metrics.insert(format!("mean_u{name}"), mesh.sum(mom[a]) / vol);
        }
        let dem = &p.dem;
        for k in 0..dem.particles.len().min(16) {
            let id = dem.particles.id[k];
            let x = dem.particles.x[k];
            let v = dem.particles.v[k];
            let f = c.fluid_force(id).unwrap_or_default();
            // The capillary load of the last step (`[coupling.capillary]`).
            let capillary = c.wetting.as_ref().map(|w| {
                w.force
                    .iter()
                    .find(|(i, _, _)| *i == id)
                    .map_or(Vec3::zeros(), |(_, f, _)| *f)
            });
            for (a, name) in ["x", "y", "z"].iter().enumerate() {
                metrics.insert(format!("particle{id}_{name}"), x[a]);
                metrics.insert(format!("particle{id}_v{name}"), v[a]);
                metrics.insert(format!("particle{id}_fluid_f{name}"), f[a]);
                if let Some(fc) = capillary {
                    metrics.insert(format!("particle{id}_capillary_f{name}"), fc[a]);
                }
            }
        }
        Ok(())
    }
}

/// After [`Observer::finish`] and the particle output: the reference errors, which read
/// the run's `particles.csv` (rank 0's folder).
pub fn after_output(case: &Case, out: &Path, metrics: &mut Metrics) {
    reference_metrics(case, out, metrics);
}

/// The `*_error` metrics against the case's `[coupling.reference]`, from the particle-0
/// metrics of a run: computed at the end of the run, and again when a finished run is
/// read back (`crate::study::finished`), so that the reference the case states
/// now is the one compared with. The speed at the end of the run is
/// `particle0_settling_velocity` (older summaries: particle 0's velocity along the
/// flow's gravity).
pub fn reference_metrics(case: &Case, dir: &Path, metrics: &mut Metrics) {
    let Some(reference) = case
        .file
        .coupling
        .as_ref()
        .and_then(|c| c.reference.as_ref())
    else {
        return;
    };
    if let (Some(u), Some(&peak)) = (
        reference.peak_settling_velocity,
        metrics.get("particle0_peak_settling_velocity"),
    ) {
        metrics.insert(
            "peak_settling_velocity_error".to_string(),
            (peak - u).abs() / u,
        );
    }
    let last = metrics
        .get("particle0_settling_velocity")
        .copied()
        .or_else(|| {
            let down = Vec3::from(case.flow.as_ref()?.gravity).try_normalize(0.0)?;
            let v = ["x", "y", "z"].map(|a| metrics.get(&format!("particle0_v{a}")).copied());
            Some(Vec3::new(v[0]?, v[1]?, v[2]?).dot(&down))
        });
    if let (Some(u), Some(last)) = (reference.terminal_settling_velocity, last) {
        metrics.insert(
            "terminal_settling_velocity_error".to_string(),
            (last - u).abs() / u,
        );
    }
    // The measured curves, against particle 0's track in the run's particles.csv (where
    // it was written: rank 0's folder).
    if reference.velocity_curve.is_none() && reference.gap_curve.is_none() {
        return;
    }
    let base = case.path.parent().unwrap_or(Path::new("."));
    let Some(track) = crate::io::reference::tracks(&dir.join("particles.csv"))
        .ok()
        .and_then(|t| t.into_iter().next())
    else {
        return;
    };
    if let Some(file) = &reference.velocity_curve {
        if let Ok(measured) = crate::io::reference::reference_curve(&base.join(file)) {
            let v: Vec<(f64, f64)> = track.iter().map(|s| (s.t, s.v[2])).collect();
            let (rms, n) = crate::io::reference::rms_deviation(&v, &measured);
            let scale = measured.iter().map(|m| m.1.abs()).fold(0.0, f64::max);
            if n > 0 && scale > 0.0 {
                metrics.insert("velocity_curve_error".to_string(), rms / scale);
            }
        }
    }
    if let (Some(file), Some((r, p, n))) = (&reference.gap_curve, gap_geometry(&case.file)) {
        if let Ok(measured) = crate::io::reference::reference_curve(&base.join(file)) {
            let g: Vec<(f64, f64)> = track
                .iter()
                .map(|s| (s.t, ((Vec3::from(s.x) - p).dot(&n) - r) / (2.0 * r)))
                .collect();
            let (rms, n) = crate::io::reference::rms_deviation(&g, &measured);
            if n > 0 {
                metrics.insert("gap_curve_error".to_string(), rms);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::reference::{interpolate, reference_curve};

    /// Goal: the curve metrics measure a track against the measured curves: ten Cate E3's
    /// velocity curve plus 1 mm/s gives 0.001 / (largest measured speed), its gap curve
    /// shifted by 0.1 d gives 0.1 d; the track written as the sphere's centre above the
    /// bottom plane (gap × d + r).
    #[test]
    fn curve_references_measure_the_track() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let case = Case::load(&root.join("cases/ten-cate/e3_refined.toml")).unwrap();
        let reference = case
            .file
            .coupling
            .as_ref()
            .unwrap()
            .reference
            .clone()
            .unwrap();
        let base = root.join("cases/ten-cate");
        let v = reference_curve(&base.join(reference.velocity_curve.unwrap())).unwrap();
        let g = reference_curve(&base.join(reference.gap_curve.unwrap())).unwrap();
        let (r, d) = (0.0075, 0.015);
        let (t0, t1) = (0.0, 1.5);
        let mut csv = String::from("time,id,x,y,z,vx,vy,vz,wx,wy,wz,fx,fy,fz\n");
        for i in 0..=300 {
            let t = t0 + (t1 - t0) * i as f64 / 300.0;
            let (Some(vz), Some(gap)) = (interpolate(&v, t), interpolate(&g, t)) else {
                continue;
            };
            let z = (gap + 0.1) * d + r;
            csv += &format!("{t},0,0.05,0.05,{z},0,0,{},0,0,0,0,0,0\n", vz + 0.001);
        }
        let dir = std::env::temp_dir().join(format!("meniscus-curves-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("particles.csv"), csv).unwrap();
        let mut m = Metrics::new();
        reference_metrics(&case, &dir, &mut m);
        let umax = v.iter().map(|s| s.1.abs()).fold(0.0, f64::max);
        // The track is linear between its 5 ms samples; the measured curve is not.
        let ev = m["velocity_curve_error"];
        assert!((ev - 0.001 / umax).abs() < 0.1 * 0.001 / umax, "{ev}");
        let eg = m["gap_curve_error"];
        assert!((eg - 0.1).abs() < 0.01, "{eg}");
        // No track: no curve metrics.
        std::fs::remove_file(dir.join("particles.csv")).unwrap();
        let mut m = Metrics::new();
        reference_metrics(&case, &dir, &mut m);
        assert!(!m.contains_key("velocity_curve_error"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
