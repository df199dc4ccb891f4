//! The meniscus of a liquid pool on a vertical fibre (`[free_surface.fibre_meniscus]`),
//! a fixed cylinder of `[[coupling.fixed]]` wetted through the immersed free surface
//! (Models A and B, Eqs. 19–24), against the exact axisymmetric meniscus
//! ([`super::fibre`]) of the fibre's contact angle.
//!
//! **Measured**, as at a plate ([`super::plate`]): the liquid's mean height over the ring
//! of cells beside the fibre, $\bar z = z_0 + H\sum\alpha V/\sum V$ over the cells whose
//! footprint (their box seen along the axis) lies outside the fibre and comes within one
//! cell width of it ($z_0$ the domain's bottom, $H$ its height: the ring spans the
//! domain's height), the same over the cells whose footprint lies beyond `far` from the
//! axis, and their difference, the rise. Exact sums of $\alpha$, no reconstruction. It is
//! compared with the exact profile averaged over each cell's footprint and the same
//! cells (the ring holds a mean of $z(r)$ over a cell width, not the height at the
//! fibre, which is reported beside it). The pool is closed by the domain's walls: its
//! level beyond `far` differs from the unbounded pool's by the tail $A K_0(r/\ell_c)$
//! there, kept in the exact value.

use std::path::Path;

use super::fibre::FibreMeniscus as Exact;
use super::plate::{mean_height, vertical_extent};
use super::{write_csv, ObserveError, Observer};
use crate::case::FibreMeniscus;
use crate::effect::Metrics;
use crate::mesh::{Mesh, Vec3};
use crate::step::Effects;

/// Sub-points per footprint side of the exact mean.
const FOOTPRINT_POINTS: usize = 8;

/// The ring beside the fibre and the far cells, with their exact mean heights.
struct Geometry {
    ring: Vec<usize>,
    far: Vec<usize>,
    bottom: f64,
    height: f64,
    /// The exact mean heights over the ring and the far cells [m].
    exact: (f64, f64),
    /// The exact height at the fibre [m].
    at_fibre: f64,
}

/// Records the rise beside the fibre every step.
pub struct FibreMeniscusObserver {
    settings: FibreMeniscus,
    geometry: Option<Result<Geometry, String>>,
    /// (t, mean height beside the fibre, far away) [s, m, m].
    history: Vec<[f64; 3]>,
}

impl FibreMeniscusObserver {
    /// The observer of `[free_surface.fibre_meniscus]`, if the case has one.
    pub fn from_case(case: &crate::case::Case) -> Option<FibreMeniscusObserver> {
        Some(FibreMeniscusObserver {
            settings: case.free_surface.as_ref()?.fibre_meniscus.clone()?,
            geometry: None,
            history: Vec::new(),
        })
    }

    /// The cells and the exact means (collective).
    fn geometry(&self, mesh: &Mesh) -> Result<Geometry, String> {
        let m = &self.settings;
        let k = (0..3)
            .find(|&k| m.up[k].abs() > 1.0 - 1e-9)
            .ok_or("gravity must be along a coordinate axis")?;
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        let l = m.capillary_length;
        let exact = Exact::new(m.radius / l, m.angle, 1.0)
            .ok_or("no exact meniscus for the fibre's radius and angle")?;
        let (mut ring, mut far) = (Vec::new(), Vec::new());
        let mut sums = [0.0f64; 4];
        for c in 0..mesh.n_owned {
            let (mut lo, mut hi) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
            for &f in mesh.faces_of(c) {
                for &v in mesh.face(f) {
                    lo = lo.inf(&mesh.points[v]);
                    hi = hi.sup(&mesh.points[v]);
                }
            }
            let (x0, x1) = (lo[i] - m.point[i], hi[i] - m.point[i]);
            let (y0, y1) = (lo[j] - m.point[j], hi[j] - m.point[j]);
            let gap = |a: f64, b: f64| a.max(-b).max(0.0);
            let nearest = gap(x0, x1).hypot(gap(y0, y1));
            let width = (x1 - x0).max(y1 - y0);
            let v = mesh.cell_volume[c];
            let mean = || {
                exact
                    .mean_over(x0 / l, x1 / l, y0 / l, y1 / l, FOOTPRINT_POINTS)
                    .map_or(0.0, |z| z * l)
            };
            if nearest >= m.radius && nearest < m.radius + width {
                ring.push(c);
                sums[0] += v * mean();
                sums[1] += v;
            } else if nearest >= m.far {
                far.push(c);
                sums[2] += v * mean();
                sums[3] += v;
            }
        }
        let s: Vec<f64> = sums.iter().map(|&x| mesh.sum(x)).collect();
        if s[1] == 0.0 {
            return Err("no cell beside the fibre".into());
        }
        if s[3] == 0.0 {
            return Err(format!(
                "no cell farther than far = {} from the fibre",
                m.far
            ));
        }
        let (bottom, height) = vertical_extent(mesh, &m.up);
        Ok(Geometry {
            ring,
            far,
            bottom,
            height,
            exact: (s[0] / s[1], s[2] / s[3]),
            at_fibre: exact.height * l,
        })
    }
}

impl Observer for FibreMeniscusObserver {
    fn sample(&mut self, mesh: Option<&Mesh>, fx: &Effects, t: f64, _step: usize) {
        let (Some(mesh), Some(fs)) = (mesh, &fx.free_surface) else {
            return;
        };
        if self.geometry.is_none() {
            self.geometry = Some(self.geometry(mesh));
        }
        if let Some(Ok(g)) = &self.geometry {
            let a = &fs.alpha.values;
            self.history.push([
                t,
                mean_height(mesh, a, &g.ring, g.bottom, g.height),
                mean_height(mesh, a, &g.far, g.bottom, g.height),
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
        let g = match &self.geometry {
            None => return Ok(()),
            Some(Err(e)) => {
                return Err(ObserveError::Input(format!(
                    "[free_surface.fibre_meniscus]: {e}"
                )))
            }
            Some(Ok(g)) => g,
        };
        let Some(last) = self.history.last() else {
            return Ok(());
        };
        let rise = |h: &[f64; 3]| h[1] - h[2];
        let exact = g.exact.0 - g.exact.1;
        let lc = m.capillary_length;
        let scale = if exact.abs() > 1e-6 * lc {
            exact.abs()
        } else {
            lc
        };
        let got = rise(last);
        let error = (got - exact).abs() / scale;
        let (t0, t_end) = (self.history[0][0], last[0]);
        let earlier = self
            .history
            .iter()
            .rev()
            .find(|h| h[0] <= t_end - 0.1 * (t_end - t0))
            .unwrap_or(&self.history[0]);
        metrics.insert("fibre_meniscus_rise".into(), got);
        metrics.insert("fibre_meniscus_rise_exact".into(), exact);
        metrics.insert("fibre_meniscus_rise_error".into(), error);
        metrics.insert("fibre_meniscus_height_exact".into(), g.at_fibre);
        metrics.insert(
            "fibre_meniscus_rise_change".into(),
            (got - rise(earlier)).abs() / scale,
        );
        metrics.insert(
            "fibre_meniscus_pass".into(),
            f64::from(u8::from(error <= m.tolerance)),
        );
        if rank == 0 {
            let rows: Vec<[f64; 4]> = self
                .history
                .iter()
                .map(|h| [h[0], h[1], h[2], rise(h)])
                .collect();
            write_csv(
                &out.join("fibre_meniscus.csv"),
                &format!(
                    "# meniscus on a fibre: the liquid's mean height in the ring of cells \
                     beside the fibre and beyond {} m [m] and their difference, the rise \
                     (exact for these cells {exact:.6e} m; the exact height at the fibre \
                     {:.6e} m)\nt,z_ring,z_far,rise",
                    m.far, g.at_fibre
                ),
                &rows,
            )?;
        }
        Ok(())
    }
}
