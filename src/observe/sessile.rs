//! A sessile drop's shape against its equilibrium cap (issue 6's sessile validation):
//! with gravity negligible a drop at rest on a wall is a spherical cap (in a 2D slab a
//! circular one) of its own volume $V$ meeting the wall at the contact angle $\theta$:
//! $$ V = \frac{\pi R^3}{3}(2+\cos\theta)(1-\cos\theta)^2 \quad\text{(3D)},\qquad
//!    A = R^2(\theta - \sin\theta\cos\theta) \quad\text{(slab, } A = V/T\text{)}, $$
//! height $H = R(1-\cos\theta)$ and contact radius $r = R\sin\theta$ (the half-width in a
//! slab).
//!
//! **Measured.** The contact radius from the liquid in the two cell layers on the wall:
//! each layer's liquid section $Q_k = \sum\alpha V/\delta$ is the cap's section at the
//! layer's mid-height exactly up to the layer's curvature, $r_k = Q_k/(2T)$ in a slab or
//! $\sqrt{Q_k/\pi}$ in 3D, extrapolated to the wall as $r = \tfrac32 r_0 - \tfrac12 r_1$
//! (second order; the first layer's own $r_0$ is $\delta/2\cdot\cot\theta$ off). The height
//! from the column heights of the cut cells ([`crate::interface::heights::Heights::apex`]), the
//! same exact sums of $\alpha$ as the curvature uses. The wall's normal must be a
//! coordinate axis and the mesh made of columns there (gmsh's transfinite blocks). A drop
//! cut by symmetry planes (`fraction`, a quarter: 0.25) is measured as the whole.
//!
//! **Flow.** The liquid's mean radial velocity $\bar u_r = \sum\alpha V\,\mathbf u\cdot
//! \hat{\mathbf r}/\sum\alpha V$, $\hat{\mathbf r}$ the direction from the axis through
//! `origin` along the wall's normal (in a slab: from its mid-plane): positive when the
//! liquid moves towards the contact line, as the flow of an evaporating drop on a pinned
//! line does (Deegan et al. 1997's coffee-ring flow).

use crate::case::Sessile;
use crate::fields::ScalarField;
use crate::interface::curvature::Curvature;
use crate::mesh::Mesh;

/// The measured shape and its reference.
#[derive(Debug, Clone, Copy)]
pub struct Shape {
    /// Cap height $H$ [m].
    pub height: f64,
    /// Contact radius (half-width in a slab) [m].
    pub radius: f64,
    /// $H$ and $r$ of the equilibrium cap of the same volume (with a reference angle).
    pub cap: Option<(f64, f64)>,
    /// The whole drop's volume [m³].
    pub volume: f64,
    /// The liquid's mean radial velocity (outward positive) [m/s].
    pub radial_velocity: f64,
    /// The radius of the liquid's section in the cell layer on the wall, $r_0$ [m] (a
    /// pinned line keeps it).
    pub wall_radius: f64,
}

impl Sessile {
    /// The drop's height and contact radius now, and the cap's (collective).
    pub fn measure(
        &self,
        mesh: &Mesh,
        alpha: &ScalarField,
        u: &[crate::mesh::Vec3],
        curvature: &Curvature,
    ) -> Shape {
        let d = self.axis;
        let dist = |c: usize| self.sign * (mesh.cell_centre[c][d] - self.origin[d]);
        // The first layer's thickness: twice its centres' distance from the wall.
        let nearest = (0..mesh.n_owned)
            .map(dist)
            .filter(|&s| s > 0.0)
            .fold(f64::INFINITY, f64::min);
        let delta = -2.0 * mesh.max(-nearest);
        let thickness = slab_thickness(mesh, d);
        let thin = slab_axis(mesh).map(|(k, _)| k);
        let (mut q, mut volume, mut flow) = ([0.0; 2], 0.0, 0.0);
        for c in 0..mesh.n_owned {
            let v = alpha.values[c] * mesh.cell_volume[c];
            volume += v;
            let mut radial = mesh.cell_centre[c] - self.origin;
            radial[d] = 0.0;
            if let Some(k) = thin {
                radial[k] = 0.0;
            }
            if radial.norm() > 0.0 {
                flow += v * u[c].dot(&radial) / radial.norm();
            }
            let s = dist(c);
            if s > 0.0 && s < 2.0 * delta {
                q[usize::from(s > delta)] += v / delta;
            }
        }
        let q = [
            mesh.sum(q[0]) / self.fraction,
            mesh.sum(q[1]) / self.fraction,
        ];
        let radial_velocity = mesh.sum(flow) / mesh.sum(volume).max(1e-300);
        let volume = mesh.sum(volume) / self.fraction;
        let section = |q: f64| match thickness {
            Some(t) => q / (2.0 * t),
            None => (q / std::f64::consts::PI).sqrt(),
        };
        let radius = 1.5 * section(q[0]) - 0.5 * section(q[1]);
        let height = curvature.apex(mesh, alpha, d, self.sign) - self.sign * self.origin[d];
        let cap = self.angle.map(|th| {
            let (c, s) = (th.cos(), th.sin());
            let r_cap = match thickness {
                Some(t) => (volume / t / (th - s * c)).sqrt(),
                None => {
                    (3.0 * volume / (std::f64::consts::PI * (2.0 + c) * (1.0 - c).powi(2))).cbrt()
                }
            };
            (r_cap * (1.0 - c), r_cap * s)
        });
        Shape {
            height,
            radius,
            cap,
            volume,
            radial_velocity,
            wall_radius: section(q[0]),
        }
    }
}

/// The thickness of a one-cell slab across `d`: see [`slab_axis`]; `None` in 3D or
/// when the slab's thin axis is `d` itself.
fn slab_thickness(mesh: &Mesh, d: usize) -> Option<f64> {
    slab_axis(mesh).filter(|&(k, _)| k != d).map(|(_, t)| t)
}

/// The thin axis of a one-cell slab and its thickness: the axis along which every cell
/// centre lies at the same coordinate, and the extent of the faces along it; `None` in
/// 3D (collective).
pub(crate) fn slab_axis(mesh: &Mesh) -> Option<(usize, f64)> {
    for k in 0..3 {
        let extent = |xs: &mut dyn Iterator<Item = f64>| {
            let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                (lo.min(x), hi.max(x))
            });
            (-mesh.max(-lo), mesh.max(hi))
        };
        let (clo, chi) = extent(&mut (0..mesh.n_owned).map(|c| mesh.cell_centre[c][k]));
        let (flo, fhi) = extent(&mut mesh.face_centre.iter().map(|x| x[k]));
        if chi - clo <= 1e-9 * (fhi - flo) {
            return Some((k, fhi - flo));
        }
    }
    None
}

/// Steps between two sessile-drop measurements (`sessile.csv`).
const SESSILE_EVERY: usize = 20;

/// Measures the drop at the start, every [`SESSILE_EVERY`] steps and at the end
/// (`sessile.csv`), and its final shape against the cap.
pub struct SessileObserver {
    sessile: Sessile,
    history: Vec<[f64; 6]>,
}

impl SessileObserver {
    /// The observer of `[free_surface.sessile]`, if the case has one.
    pub fn from_case(case: &crate::case::Case) -> Option<SessileObserver> {
        let sessile = case.free_surface.as_ref()?.sessile.clone()?;
        Some(SessileObserver {
            sessile,
            history: Vec::new(),
        })
    }

    fn measure(&mut self, mesh: Option<&Mesh>, fx: &crate::step::Effects, t: f64) -> Option<Shape> {
        let (mesh, fs, st) = (mesh?, fx.free_surface.as_ref()?, fx.tension.as_ref()?);
        let flow = fx.flow.as_ref()?;
        let shape = self
            .sessile
            .measure(mesh, &fs.alpha, &flow.u.values, &st.curvature);
        self.history.push([
            t,
            shape.height,
            shape.radius,
            shape.volume,
            shape.radial_velocity,
            shape.wall_radius,
        ]);
        Some(shape)
    }
}

impl super::Observer for SessileObserver {
    fn sample(&mut self, mesh: Option<&Mesh>, fx: &crate::step::Effects, t: f64, step: usize) {
        if step % SESSILE_EVERY == 0 {
            self.measure(mesh, fx, t);
        }
    }

    fn finish(
        &mut self,
        mesh: Option<&Mesh>,
        fx: &crate::step::Effects,
        t: f64,
        out: &std::path::Path,
        rank: usize,
        metrics: &mut crate::effect::Metrics,
    ) -> Result<(), super::ObserveError> {
        let Some(shape) = self.measure(mesh, fx, t) else {
            return Ok(());
        };
        let se = &self.sessile;
        if rank == 0 {
            super::write_csv(
                &out.join("sessile.csv"),
                "# sessile drop: cap height H and contact radius r (half-width in a slab) [m], the \
                 whole drop's volume V [m3], the liquid's mean radial velocity u_r (outward \
                 positive) [m/s], the radius of the liquid in the cell layer on the wall r_0 [m]\n\
                 t,H,r,V,u_r,r_0",
                &self.history,
            )?;
        }
        metrics.insert("sessile_height".to_string(), shape.height);
        metrics.insert("sessile_radius".to_string(), shape.radius);
        metrics.insert("sessile_radial_velocity".to_string(), shape.radial_velocity);
        if let Some((h, r)) = shape.cap {
            let eh = (shape.height - h).abs() / h;
            let er = (shape.radius - r).abs() / r;
            metrics.insert("sessile_height_exact".to_string(), h);
            metrics.insert("sessile_radius_exact".to_string(), r);
            metrics.insert("sessile_height_error".to_string(), eh);
            metrics.insert("sessile_radius_error".to_string(), er);
            metrics.insert(
                "sessile_pass".to_string(),
                f64::from(u8::from(eh <= se.tolerance && er <= se.tolerance)),
            );
        }
        Ok(())
    }
}
