//! The meniscus of a liquid pool against a vertical plate (`[free_surface.meniscus]`),
//! against the exact plate solution: in capillary lengths $\ell_c =
//! \sqrt{\sigma/((\rho_l - \rho_g)g)}$, the interface of contact angle $\theta$ at the plate
//! rises to $h = \sqrt{2(1 - \sin\theta)}$ above the level far away (below it for
//! $\theta > 90°$), its profile
//! $$ x(z) = F(z) - F(h),\qquad F(z) = \operatorname{acosh}(2/z) - \sqrt{4 - z^2} $$
//! at the distance $x$ from the plate (de Gennes, Brochard-Wyart & Quéré 2004, ch. 1;
//! `meniscus_plate_fibre.csv`).
//!
//! **Measured.** The liquid's mean height over the cell layer on the plate,
//! $\bar z = z_0 + H\sum\alpha V/\sum V$ over the layer ($z_0$ the domain's bottom, $H$ its
//! height along $-\mathbf g$: the layer spans the domain's height), the same over the layer
//! on the far wall, and their difference: exact sums of $\alpha$, with no reconstruction
//! and no extrapolation. It is compared with the exact profile averaged over the same
//! layers (the layer on the plate has the mean of $z$ over $[0, \delta]$, not $h$; the far
//! layer's exact mean is $\sim 2h e^{-L/\ell_c}$, kept). The far wall closes the pool at
//! the distance $L$: its level then differs from the unbounded pool's by $\sim 2he^{-L}$
//! (7e-4 h at $L = 8\ell_c$).

use std::path::Path;

use super::{write_csv, ObserveError, Observer};
use crate::case::Meniscus;
use crate::effect::Metrics;
use crate::mesh::{Mesh, Vec3};
use crate::step::Effects;

/// The exact height [in $\ell_c$] above the far level of the plate meniscus of contact
/// angle `theta` [rad] at the distance `x` [in $\ell_c$] from the plate.
pub fn plate_profile(theta: f64, x: f64) -> f64 {
    let h = (2.0 * (1.0 - theta.sin())).sqrt();
    if h == 0.0 {
        return 0.0;
    }
    let f = |z: f64| (2.0 / z).acosh() - (4.0 - z * z).sqrt();
    let target = f(h) + x.max(0.0);
    // F decreases from +inf at 0 to F(h): bisection on (0, h].
    let (mut lo, mut hi) = (0.0_f64, h);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid == lo || mid == hi {
            break;
        }
        if f(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi) * theta.cos().signum()
}

/// The mean of [`plate_profile`] over `[a, b]` [in $\ell_c$] (Simpson, 400 intervals).
pub fn plate_profile_mean(theta: f64, a: f64, b: f64) -> f64 {
    super::simpson(|x| plate_profile(theta, x), a, b, 400) / (b - a)
}

/// A wall's cell layer: its cells and the layer's thickness.
struct Layer {
    cells: Vec<usize>,
    /// The layer's thickness $\delta$ [m] (twice its centres' distance from the wall).
    thickness: f64,
    /// A point of the wall and its unit normal into the domain.
    origin: Vec3,
    normal: Vec3,
}

/// The cell layer on patch `name`, which must be a plane (collective).
fn layer(mesh: &Mesh, name: &str) -> Result<Layer, String> {
    let patch = mesh
        .patches
        .iter()
        .find(|p| p.name == name)
        .ok_or_else(|| format!("the mesh has no patch \"{name}\""))?;
    let (mut sum, mut at, mut area) = (Vec3::zeros(), Vec3::zeros(), 0.0);
    for f in patch.faces() {
        sum += mesh.face_area[f];
        at += mesh.face_centre[f] * mesh.face_area[f].norm();
        area += mesh.face_area[f].norm();
    }
    let area = mesh.sum(area);
    let s = Vec3::new(mesh.sum(sum[0]), mesh.sum(sum[1]), mesh.sum(sum[2]));
    let c = Vec3::new(mesh.sum(at[0]), mesh.sum(at[1]), mesh.sum(at[2]));
    if area == 0.0 || s.norm() < area * (1.0 - 1e-9) {
        return Err(format!("patch \"{name}\" is not a plane"));
    }
    let normal = -s / s.norm();
    let origin = c / area;
    let off = patch
        .faces()
        .map(|f| (mesh.face_centre[f] - origin).dot(&normal).abs())
        .fold(0.0, f64::max);
    if mesh.max(off) > 1e-9 * area.sqrt() {
        return Err(format!("patch \"{name}\" is not a plane"));
    }
    let dist = |c: usize| (mesh.cell_centre[c] - origin).dot(&normal);
    let nearest = -mesh.max(-(0..mesh.n_owned).map(dist).fold(f64::INFINITY, f64::min));
    let thickness = 2.0 * nearest;
    let cells = (0..mesh.n_owned).filter(|&c| dist(c) < thickness).collect();
    Ok(Layer {
        cells,
        thickness,
        origin,
        normal,
    })
}

/// Records the meniscus height every step.
pub struct MeniscusObserver {
    settings: Meniscus,
    /// The two layers, the pool's bottom and height along `up` (found at the first
    /// sample), or why they cannot be.
    geometry: Option<Result<(Layer, Layer, f64, f64), String>>,
    /// (t, mean height on the plate, on the far wall) [s, m, m].
    history: Vec<[f64; 3]>,
}

impl MeniscusObserver {
    /// The observer of `[free_surface.meniscus]`, if the case has one.
    pub fn from_case(case: &crate::case::Case) -> Option<MeniscusObserver> {
        Some(MeniscusObserver {
            settings: case.free_surface.as_ref()?.meniscus.clone()?,
            geometry: None,
            history: Vec::new(),
        })
    }

    fn geometry(&self, mesh: &Mesh) -> Result<(Layer, Layer, f64, f64), String> {
        let m = &self.settings;
        let plate = layer(mesh, &m.plate)?;
        let far = layer(mesh, &m.far)?;
        for (l, name) in [(&plate, &m.plate), (&far, &m.far)] {
            if l.normal.dot(&m.up).abs() > 1e-9 {
                return Err(format!(
                    "patch \"{name}\" is not vertical (parallel to gravity)"
                ));
            }
        }
        if plate.normal.dot(&far.normal) > -1.0 + 1e-9 {
            return Err(format!(
                "patches \"{}\" and \"{}\" are not parallel and facing",
                m.plate, m.far
            ));
        }
        let (lo, height) = vertical_extent(mesh, &m.up);
        Ok((plate, far, lo, height))
    }
}

/// The mesh's lowest point along `up` and its height along it (collective).
pub(super) fn vertical_extent(mesh: &Mesh, up: &Vec3) -> (f64, f64) {
    let heights = mesh.points.iter().map(|p| p.dot(up));
    let (lo, hi) = heights.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| {
        (a.min(z), b.max(z))
    });
    let (lo, hi) = (-mesh.max(-lo), mesh.max(hi));
    (lo, hi - lo)
}

/// The liquid's mean height over `cells` above `bottom`, the cells spanning `height`
/// (collective).
pub(super) fn mean_height(
    mesh: &Mesh,
    alpha: &[f64],
    cells: &[usize],
    bottom: f64,
    height: f64,
) -> f64 {
    let (mut liquid, mut volume) = (0.0, 0.0);
    for &c in cells {
        liquid += alpha[c].clamp(0.0, 1.0) * mesh.cell_volume[c];
        volume += mesh.cell_volume[c];
    }
    bottom + height * mesh.sum(liquid) / mesh.sum(volume)
}

impl Observer for MeniscusObserver {
    fn sample(&mut self, mesh: Option<&Mesh>, fx: &Effects, t: f64, _step: usize) {
        let (Some(mesh), Some(fs)) = (mesh, &fx.free_surface) else {
            return;
        };
        if self.geometry.is_none() {
            self.geometry = Some(self.geometry(mesh));
        }
        if let Some(Ok((plate, far, bottom, height))) = &self.geometry {
            let a = &fs.alpha.values;
            self.history.push([
                t,
                mean_height(mesh, a, &plate.cells, *bottom, *height),
                mean_height(mesh, a, &far.cells, *bottom, *height),
            ]);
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
        let m = &self.settings;
        let (plate, far) = match &self.geometry {
            None => return Ok(()),
            Some(Err(e)) => {
                return Err(ObserveError::Input(format!("[free_surface.meniscus]: {e}")))
            }
            Some(Ok((plate, far, _, _))) => (plate, far),
        };
        let lc = m.capillary_length;
        let span = (far.origin - plate.origin).dot(&plate.normal) / lc;
        let exact = (plate_profile_mean(m.angle, 0.0, plate.thickness / lc)
            - plate_profile_mean(m.angle, span - far.thickness / lc, span))
            * lc;
        let rise = |h: &[f64; 3]| h[1] - h[2];
        let Some(last) = self.history.last() else {
            return Ok(());
        };
        let got = rise(last);
        // Relative to the exact rise (to the capillary length at 90 degrees, where it is 0).
        let scale = if exact.abs() > 1e-6 * lc {
            exact.abs()
        } else {
            lc
        };
        let error = (got - exact).abs() / scale;
        // Still moving? The rise's change over the last tenth of the run.
        let t_end = last[0];
        let t0 = self.history[0][0];
        let earlier = self
            .history
            .iter()
            .rev()
            .find(|h| h[0] <= t_end - 0.1 * (t_end - t0))
            .unwrap_or(&self.history[0]);
        metrics.insert("meniscus_height".into(), got);
        metrics.insert("meniscus_height_exact".into(), exact);
        metrics.insert(
            "meniscus_height_plate_exact".into(),
            (2.0 * (1.0 - m.angle.sin())).sqrt() * m.angle.cos().signum() * lc,
        );
        metrics.insert("meniscus_height_error".into(), error);
        metrics.insert(
            "meniscus_height_change".into(),
            (got - rise(earlier)).abs() / scale,
        );
        metrics.insert("meniscus_capillary_length".into(), lc);
        metrics.insert(
            "meniscus_pass".into(),
            f64::from(u8::from(error <= m.tolerance)),
        );
        if rank == 0 {
            let rows: Vec<[f64; 4]> = self
                .history
                .iter()
                .map(|h| [h[0], h[1], h[2], rise(h)])
                .collect();
            write_csv(
                &out.join("meniscus.csv"),
                &format!(
                    "# meniscus at a plate: the liquid's mean height in the cell layer on the \
                     plate and on the far wall [m] and their difference, the rise (exact for \
                     these layers {exact:.6e} m)\nt,z_plate,z_far,rise"
                ),
                &rows,
            )?;
        }
        Ok(())
    }
}
