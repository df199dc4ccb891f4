//! A rising bubble's benchmark quantities (Hysing et al. 2009, "Quantitative benchmark
//! computations of two-dimensional bubble dynamics", Int. J. Numer. Meth. Fluids 60:
//! 1259–1288, section 3): with $\Omega_2$ the gas (here the gas fraction $1-\alpha$),
//! $$ \mathbf X_c = \frac{\int_{\Omega_2}\mathbf x}{\int_{\Omega_2}1},\qquad
//!    \mathbf U_c = \frac{\int_{\Omega_2}\mathbf u}{\int_{\Omega_2}1},\qquad
//!    \not c = \frac{P_a}{P_b} = \frac{\pi d_a}{P_b}, $$
//! the centroid, the mean rise velocity and the circularity: the perimeter of the circle
//! of the bubble's area over the bubble's perimeter. Centroid and velocity are reported
//! along the rise direction $-\mathbf g/|\mathbf g|$.
//!
//! **The perimeter** is the length of the $\alpha = \tfrac12$ contour on the slab's face
//! (the circularity is defined in 2D: a one-cell slab, which every 2D case here is): $\alpha$
//! at the face's vertices is the inverse-distance mean of the cells around the vertex,
//! at the face's centre the mean of its vertices; each face is cut into triangles from
//! its centre and the contour is linear in each (marching triangles: ParaView's contour
//! of the cell-to-point field). The contour needs no reconstructed normals and is blind
//! to the near-pure cells ($10^{-6} < \alpha < 0.99$) that a sum of PLIC polygons counts
//! as interface. On the initial circle of $r = 0.25$ it gives 1.0099 / 1.0015 / 0.9992
//! at $h$ = 1/20, 1/40, 1/80 (the cell's own $\alpha$ at the centre instead zig-zags:
//! 0.978 at 1/40). A vertex on a partition boundary misses the cells of ranks it touches
//! only at a corner (a one-face halo), so 1 and 2 ranks differ slightly where the contour
//! crosses such a vertex's triangles.

use crate::case::BubbleReference;
use crate::fields::ScalarField;
use crate::mesh::{Mesh, Vec3};

/// The α = ½ contour on a slab's face: the faces and the vertex stencils.
struct Slab {
    /// Thickness of the slab [m] (areas are volumes over it).
    thickness: f64,
    /// Each owned cell's face on the slab's front plane.
    faces: Vec<usize>,
    /// Local point index to slot in the stencils (`usize::MAX`: not on the plane).
    slot: Vec<usize>,
    /// CSR stencil of each slot: offsets into `cells`/`weights`.
    offsets: Vec<usize>,
    /// Cells (local, owned or ghost) around each vertex.
    cells: Vec<usize>,
    /// Their normalised inverse-distance weights.
    weights: Vec<f64>,
}

/// Measures a bubble: centroid, rise velocity and (in a slab) circularity.
pub struct BubbleProbe {
    /// Unit rise direction $-\mathbf g/|\mathbf g|$.
    rise: Vec3,
    /// The contour's geometry; `None` in 3D.
    slab: Option<Slab>,
}

/// One measurement.
#[derive(Debug, Clone, Copy)]
pub struct BubbleSample {
    /// Centroid along the rise [m].
    pub centroid: f64,
    /// Mean rise velocity [m/s].
    pub velocity: f64,
    /// Circularity (NaN in 3D).
    pub circularity: f64,
}

impl BubbleProbe {
    /// The probe for a mesh and gravity (non-zero).
    pub fn new(mesh: &Mesh, gravity: Vec3) -> BubbleProbe {
        let rise = -gravity / gravity.norm();
        let slab = crate::observe::sessile::slab_axis(mesh)
            .map(|(k, thickness)| Slab::new(mesh, k, thickness));
        BubbleProbe { rise, slab }
    }

    /// The bubble now (collective). `alpha` and `u` with current ghost values.
    pub fn measure(&self, mesh: &Mesh, alpha: &ScalarField, u: &[Vec3]) -> BubbleSample {
        let (mut vol, mut x, mut v) = (0.0, Vec3::zeros(), Vec3::zeros());
        for c in 0..mesh.n_owned {
            let g = (1.0 - alpha.values[c].clamp(0.0, 1.0)) * mesh.cell_volume[c];
            vol += g;
            x += g * mesh.cell_centre[c];
            v += g * u[c];
        }
        let vol = mesh.sum(vol);
        let centroid = mesh.sum(x.dot(&self.rise)) / vol;
        let velocity = mesh.sum(v.dot(&self.rise)) / vol;
        let circularity = self.slab.as_ref().map_or(f64::NAN, |s| {
            let perimeter = mesh.sum(s.contour_length(mesh, &alpha.values));
            let area = vol / s.thickness;
            2.0 * (std::f64::consts::PI * area).sqrt() / perimeter
        });
        BubbleSample {
            centroid,
            velocity,
            circularity,
        }
    }
}

impl Slab {
    fn new(mesh: &Mesh, k: usize, thickness: f64) -> Slab {
        // The front plane: the largest face-centre coordinate along the slab's axis.
        let top = mesh.max(
            mesh.face_centre
                .iter()
                .map(|x| x[k])
                .fold(f64::NEG_INFINITY, f64::max),
        );
        let on_plane = |f: usize| {
            let a = mesh.face_area[f];
            a[k] > 0.999 * a.norm() && (mesh.face_centre[f][k] - top).abs() <= 1e-9 * thickness
        };
        let mut faces = Vec::with_capacity(mesh.n_owned);
        let mut slot = vec![usize::MAX; mesh.points.len()];
        let mut n_slots = 0;
        for f in mesh.n_internal..mesh.n_faces() {
            if on_plane(f) {
                faces.push(f);
                for &p in mesh.face(f) {
                    if slot[p] == usize::MAX {
                        slot[p] = n_slots;
                        n_slots += 1;
                    }
                }
            }
        }
        // The cells around each plane vertex: those of every face through it (owner and
        // neighbour, ghosts included), without repeats.
        let mut around: Vec<Vec<usize>> = vec![Vec::new(); n_slots];
        for f in 0..mesh.n_faces() {
            for &p in mesh.face(f) {
                if slot[p] == usize::MAX {
                    continue;
                }
                let list = &mut around[slot[p]];
                list.push(mesh.owner[f]);
                if f < mesh.n_internal {
                    list.push(mesh.neighbour[f]);
                }
            }
        }
        let mut position = vec![Vec3::zeros(); n_slots];
        for (p, &s) in slot.iter().enumerate() {
            if s != usize::MAX {
                position[s] = mesh.points[p];
            }
        }
        let (mut offsets, mut cells, mut weights) = (vec![0], Vec::new(), Vec::new());
        for (s, list) in around.iter_mut().enumerate() {
            list.sort_unstable();
            list.dedup();
            let w: Vec<f64> = list
                .iter()
                .map(|&c| {
                    let mut d = mesh.cell_centre[c] - position[s];
                    d[k] = 0.0;
                    1.0 / d.norm().max(1e-300)
                })
                .collect();
            let total: f64 = w.iter().sum();
            cells.extend_from_slice(list);
            weights.extend(w.iter().map(|w| w / total));
            offsets.push(cells.len());
        }
        Slab {
            thickness,
            faces,
            slot,
            offsets,
            cells,
            weights,
        }
    }

    /// Length of the α = ½ contour over the owned cells' faces [m].
    fn contour_length(&self, mesh: &Mesh, alpha: &[f64]) -> f64 {
        // α − ½ at every plane vertex, once (a vertex is shared by up to four faces).
        let phi: Vec<f64> = self
            .offsets
            .windows(2)
            .map(|o| {
                (o[0]..o[1])
                    .map(|i| self.weights[i] * alpha[self.cells[i]].clamp(0.0, 1.0))
                    .sum::<f64>()
                    - 0.5
            })
            .collect();
        let mut length = 0.0;
        for &f in &self.faces {
            let nodes = mesh.face(f);
            let vertex = |i: usize| {
                let p = nodes[i % nodes.len()];
                (mesh.points[p], phi[self.slot[p]])
            };
            let mean = nodes.iter().map(|&p| phi[self.slot[p]]).sum::<f64>() / nodes.len() as f64;
            let centre = (mesh.face_centre[f], mean);
            for i in 0..nodes.len() {
                length += triangle_contour(&[centre, vertex(i), vertex(i + 1)]);
            }
        }
        length
    }
}

/// Length of the zero contour of the linear function with values `s` at the corners of
/// a triangle (a value of exactly zero counts as positive, so that no piece is counted
/// twice).
fn triangle_contour(tri: &[(Vec3, f64); 3]) -> f64 {
    let mut points = [Vec3::zeros(); 2];
    let mut n = 0;
    for i in 0..3 {
        let (a, sa) = tri[i];
        let (b, sb) = tri[(i + 1) % 3];
        if (sa >= 0.0) != (sb >= 0.0) {
            let t = sa / (sa - sb);
            if n < 2 {
                points[n] = a + t * (b - a);
            }
            n += 1;
        }
    }
    if n == 2 {
        (points[1] - points[0]).norm()
    } else {
        0.0
    }
}

/// The benchmark quantities of a run's history `(t, sample)`: largest velocity and its
/// time, smallest circularity and its time, last centroid.
#[derive(Debug, Clone, Copy)]
pub struct BubbleSummary {
    /// Largest rise velocity [m/s] and its time [s].
    pub max_velocity: (f64, f64),
    /// Smallest circularity and its time [s] (NaN in 3D).
    pub min_circularity: (f64, f64),
    /// Centroid at the end [m].
    pub final_centroid: f64,
}

/// Extremum of one column of the history, refined by the parabola through the extreme
/// sample and its neighbours: (value, time).
fn extremum(
    history: &[(f64, BubbleSample)],
    get: impl Fn(&BubbleSample) -> f64,
    max: bool,
) -> (f64, f64) {
    let sign = if max { 1.0 } else { -1.0 };
    let Some((i, _)) = history
        .iter()
        .enumerate()
        .filter(|(_, (_, s))| get(s).is_finite())
        .max_by(|a, b| (sign * get(&a.1 .1)).total_cmp(&(sign * get(&b.1 .1))))
    else {
        return (f64::NAN, f64::NAN);
    };
    let (t1, y1) = (history[i].0, get(&history[i].1));
    if i == 0 || i + 1 >= history.len() {
        return (y1, t1);
    }
    let (t0, y0) = (history[i - 1].0, get(&history[i - 1].1));
    let (t2, y2) = (history[i + 1].0, get(&history[i + 1].1));
    let (d0, d2) = (t0 - t1, t2 - t1);
    let denom = d0 * d2 * (d0 - d2);
    if denom == 0.0 {
        return (y1, t1);
    }
    let a = ((y0 - y1) * d2 - (y2 - y1) * d0) / denom;
    let b = ((y2 - y1) * d0 * d0 - (y0 - y1) * d2 * d2) / denom;
    if sign * a >= 0.0 {
        return (y1, t1);
    }
    let tv = (-b / (2.0 * a)).clamp(d0, d2);
    (y1 + b * tv + a * tv * tv, t1 + tv)
}

/// The summary of a history.
pub fn summarise(history: &[(f64, BubbleSample)]) -> BubbleSummary {
    BubbleSummary {
        max_velocity: extremum(history, |s| s.velocity, true),
        min_circularity: extremum(history, |s| s.circularity, false),
        final_centroid: history.last().map_or(f64::NAN, |h| h.1.centroid),
    }
}

/// RMS of the history's value (linear in time between samples) minus the curve's, over
/// the curve's points within the history's time span; `None` with none.
pub fn curve_rms(
    history: &[(f64, BubbleSample)],
    get: impl Fn(&BubbleSample) -> f64,
    curve: &[[f64; 2]],
) -> Option<f64> {
    let (first, last) = (history.first()?.0, history.last()?.0);
    let mut sum = 0.0;
    let mut n = 0usize;
    for &[t, y] in curve {
        if t < first || t > last {
            continue;
        }
        let j = history
            .partition_point(|h| h.0 < t)
            .max(1)
            .min(history.len() - 1);
        let (ta, a) = (history[j - 1].0, get(&history[j - 1].1));
        let (tb, b) = (history[j].0, get(&history[j].1));
        let ours = if tb > ta {
            a + (b - a) * (t - ta) / (tb - ta)
        } else {
            b
        };
        sum += (ours - y).powi(2);
        n += 1;
    }
    (n > 0).then(|| (sum / n as f64).sqrt())
}

/// Measures the bubble every step (`bubble.csv`) and its benchmark quantities at the end.
pub struct BubbleObserver {
    reference: BubbleReference,
    probe: Option<BubbleProbe>,
    history: Vec<(f64, BubbleSample)>,
}

impl BubbleObserver {
    /// The observer of `[free_surface.bubble]`, if the case has one.
    pub fn from_case(case: &crate::case::Case, mesh: Option<&Mesh>) -> Option<BubbleObserver> {
        let reference = case.free_surface.as_ref()?.bubble.clone()?;
        let gravity = Vec3::from(case.flow.as_ref()?.gravity);
        Some(BubbleObserver {
            reference,
            probe: mesh.map(|m| BubbleProbe::new(m, gravity)),
            history: Vec::new(),
        })
    }
}

impl super::Observer for BubbleObserver {
    fn sample(&mut self, mesh: Option<&Mesh>, fx: &crate::step::Effects, t: f64, _step: usize) {
        if let (Some(mesh), Some(probe), Some(fs), Some(flow)) =
            (mesh, &self.probe, &fx.free_surface, &fx.flow)
        {
            self.history
                .push((t, probe.measure(mesh, &fs.alpha, &flow.u.values)));
        }
    }

    fn finish(
        &mut self,
        _mesh: Option<&Mesh>,
        _fx: &crate::step::Effects,
        _t: f64,
        out: &std::path::Path,
        rank: usize,
        metrics: &mut crate::effect::Metrics,
    ) -> Result<(), super::ObserveError> {
        bubble_metrics(metrics, &self.history, &self.reference);
        if rank == 0 {
            let rows: Vec<[f64; 4]> = self
                .history
                .iter()
                .map(|(t, s)| [*t, s.centroid, s.velocity, s.circularity])
                .collect();
            super::write_csv(
                &out.join("bubble.csv"),
                "# rising bubble (Hysing et al. 2009): centroid y_c [m] and mean velocity U_c [m/s] along -g, circularity\nt,y_c,U_c,circularity",
                &rows,
            )?;
        }
        Ok(())
    }
}

/// The rising bubble's benchmark quantities and, where the case gives references, their
/// errors: relative for the extreme velocity and circularity and the final centroid,
/// absolute for the extremes' times, RMS over the reference curves' points (absolute,
/// in their units).
fn bubble_metrics(
    metrics: &mut crate::effect::Metrics,
    history: &[(f64, BubbleSample)],
    reference: &BubbleReference,
) {
    let s = summarise(history);
    let mut put = |k: &str, v: f64| {
        metrics.insert(format!("bubble_{k}"), v);
    };
    put("velocity_max", s.max_velocity.0);
    put("velocity_max_time", s.max_velocity.1);
    put("centroid_final", s.final_centroid);
    if s.min_circularity.0.is_finite() {
        put("circularity_min", s.min_circularity.0);
        put("circularity_min_time", s.min_circularity.1);
    }
    let relative = |ours: f64, theirs: f64| (ours - theirs).abs() / theirs.abs();
    if let Some((v, tv)) = reference.max_velocity {
        let err = relative(s.max_velocity.0, v);
        put("velocity_max_error", err);
        put("pass", f64::from(u8::from(err <= reference.tolerance)));
        if let Some(tv) = tv {
            put("velocity_max_time_error", (s.max_velocity.1 - tv).abs());
        }
    }
    if let (Some((c, tc)), true) = (reference.min_circularity, s.min_circularity.0.is_finite()) {
        put("circularity_min_error", relative(s.min_circularity.0, c));
        if let Some(tc) = tc {
            put(
                "circularity_min_time_error",
                (s.min_circularity.1 - tc).abs(),
            );
        }
    }
    if let Some(y) = reference.final_centroid {
        put("centroid_final_error", relative(s.final_centroid, y));
    }
    if let Some(e) = curve_rms(history, |b| b.velocity, &reference.velocity_curve) {
        put("velocity_curve_error", e);
    }
    if let Some(e) = curve_rms(history, |b| b.centroid, &reference.centroid_curve) {
        put("centroid_curve_error", e);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(v: f64) -> BubbleSample {
        BubbleSample {
            centroid: 0.0,
            velocity: v,
            circularity: 1.0 - v,
        }
    }

    #[test]
    fn extremum_of_a_parabola_is_its_vertex() {
        // v = 1 - (t - 0.33)^2 sampled every 0.1: the vertex is found between samples.
        let h: Vec<(f64, BubbleSample)> = (0..10)
            .map(|i| {
                let t = f64::from(i) * 0.1;
                (t, sample(1.0 - (t - 0.33).powi(2)))
            })
            .collect();
        let (v, t) = extremum(&h, |s| s.velocity, true);
        assert!(
            (v - 1.0).abs() < 1e-12 && (t - 0.33).abs() < 1e-12,
            "{v} {t}"
        );
        let (c, t) = extremum(&h, |s| s.circularity, false);
        assert!(c.abs() < 1e-12 && (t - 0.33).abs() < 1e-12, "{c} {t}");
    }

    #[test]
    fn curve_rms_interpolates_and_skips_points_outside() {
        let h: Vec<(f64, BubbleSample)> = (0..=10)
            .map(|i| (f64::from(i) * 0.1, sample(2.0 * f64::from(i) * 0.1)))
            .collect();
        // On the line v = 2t: zero; one point 0.1 off; points past the end ignored.
        let on = [[0.05, 0.1], [0.55, 1.1], [2.0, 9.0]];
        assert!(curve_rms(&h, |s| s.velocity, &on).unwrap() < 1e-14);
        let off = [[0.25, 0.6]];
        assert!((curve_rms(&h, |s| s.velocity, &off).unwrap() - 0.1).abs() < 1e-12);
        assert!(curve_rms(&h, |s| s.velocity, &[[5.0, 1.0]]).is_none());
    }

    #[test]
    fn triangle_contour_is_the_cut_segment() {
        let x = |a: f64, b: f64| Vec3::new(a, b, 0.0);
        // s = x - 0.5 on the unit right triangle: the segment from (0.5, 0) to (0.5, 0.5).
        let tri = [(x(0.0, 0.0), -0.5), (x(1.0, 0.0), 0.5), (x(0.0, 1.0), -0.5)];
        assert!((triangle_contour(&tri) - 0.5_f64.hypot(0.0)).abs() < 1e-14);
        let none = [(x(0.0, 0.0), 1.0), (x(1.0, 0.0), 0.5), (x(0.0, 1.0), 0.2)];
        assert_eq!(triangle_contour(&none), 0.0);
    }
}
