//! Advection of the liquid volume fraction $\alpha$ (paper section 2; Xia & Kamlah 2024's
//! i-CLSVoF builds on OpenFOAM's algebraic VoF, whose transport this follows):
//! $$ \partial_t\alpha + \nabla\cdot(\alpha\mathbf u) + \nabla\cdot(\alpha(1-\alpha)\mathbf u_r) = 0, $$
//! explicit in time, in flux form on the polyhedral mesh with the face flux $\phi_f$ of
//! the flow (or of a prescribed velocity), limited so that it stays bounded:
//!
//! 1. low-order flux $F^L_f = \phi_f\alpha_{up}$ (upwind: monotone for a Courant number
//!    $\tfrac12\Delta t\sum_f|\phi_f|/V \le 1$);
//! 2. high-order flux $F^H_f = \phi_f\alpha^{TVD}_f + \phi^r_f\,\overline\alpha_f(1-\overline\alpha_f)$:
//!    van Leer's limiter on the unstructured mesh ($r = 2\,\mathbf d\cdot(\nabla\alpha)_{up}/
//!    (\alpha_{dn}-\alpha_{up}) - 1$, Darwish & Moukalled 2003) between upwind and linear,
//!    plus interface compression with $\phi^r_f = c_\alpha\,|\phi_f|/|\mathbf S_f|\;\hat{\mathbf n}_f\cdot\mathbf S_f$,
//!    $\hat{\mathbf n}_f$ the interpolated unit gradient of $\alpha$ (interFoam's `cAlpha`);
//! 3. Zalesak's flux-corrected transport (OpenFOAM's MULES, one pass): the antidiffusive
//!    part $A_f = F^H_f - F^L_f$ is scaled by $\lambda_f\in[0,1]$ so that no cell leaves
//!    $[\alpha_{min}, \alpha_{max}]$, the extremes of $\alpha^n$ and of the low-order
//!    solution over the cell and its face neighbours, clipped to $[0, 1]$;
//! 4. $\alpha^{n+1} = \alpha^n - \frac{\Delta t}{V}\sum_f (F^L_f + \lambda_f A_f)$: one
//!    forward-Euler stage ([`VofTime::Euler`], interFoam's explicit MULES); the default
//!    [`VofTime::Rk2`] takes two such stages and their mean (Heun, strong-stability-
//!    preserving), which on the single vortex (T = 2) cuts the error at N = 64 from 7.9 %
//!    to 4.7 % for twice the transport cost.
//!
//! Every face flux is computed once (the same on the two ranks that share a face), added
//! to one cell and taken from the other: the liquid volume changes only by the boundary
//! fluxes, to round-off. No clipping: bounded up to the divergence error of $\phi$
//! ($\Delta t\,|\nabla\cdot\phi|$). The face liquid flux $F_f$ is returned, so that mass
//! and momentum can be convected consistently with it.

use crate::discretisation::fvc::{self, LeastSquares};
use crate::fields::ScalarField;
use crate::mesh::{Mesh, Vec3};

pub use crate::case::VofTime;

/// The advection scheme on one mesh.
pub struct VofAdvection {
    lsq: LeastSquares,
    /// Time integration.
    pub time: VofTime,
    /// $c_\alpha$.
    pub compression: f64,
    /// $\delta_N$: keeps $\hat{\mathbf n}_f$ finite where $\alpha$ is flat [1/m].
    delta_n: f64,
}

/// What one step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdvectionReport {
    /// Courant number $\tfrac12\Delta t\sum_f|\phi_f|/V$, largest cell.
    pub courant: f64,
    /// Smallest and largest $\alpha^{n+1}$ over the owned cells of all ranks.
    pub min: f64,
    /// See `min`.
    pub max: f64,
    /// Liquid volume before and after the step [m³] (all ranks).
    pub volume_before: f64,
    /// See `volume_before`.
    pub volume_after: f64,
    /// Net liquid volume that left through the boundary in the step [m³].
    pub boundary_outflow: f64,
}

impl VofAdvection {
    /// The scheme with compression coefficient `compression` (0: none).
    pub fn new(mesh: &Mesh, compression: f64, time: VofTime) -> Result<VofAdvection, String> {
        let total: f64 = mesh.sum(mesh.cell_volume[..mesh.n_owned].iter().sum());
        let mean = (total / mesh.n_global.max(1) as f64).cbrt();
        Ok(VofAdvection {
            lsq: LeastSquares::new(mesh)?,
            time,
            compression,
            delta_n: 1e-8 / mean,
        })
    }

    /// Courant number of the face flux `phi` over `dt` (all ranks).
    pub fn courant(mesh: &Mesh, phi: &[f64], dt: f64) -> f64 {
        let mut out = vec![0.0; mesh.n_owned];
        for (f, &flux) in phi.iter().enumerate().take(mesh.n_faces()) {
            let p = mesh.owner[f];
            if p < mesh.n_owned {
                out[p] += flux.abs();
            }
            if f < mesh.n_internal && mesh.neighbour[f] < mesh.n_owned {
                out[mesh.neighbour[f]] += flux.abs();
            }
        }
        let local = out
            .iter()
            .zip(&mesh.cell_volume)
            .map(|(s, v)| 0.5 * s * dt / v)
            .fold(0.0, f64::max);
        mesh.max(local)
    }

    /// Advances `alpha` (ghosts and boundary values current) by `dt` with the face flux
    /// `phi` [m³/s, out of the owner]; returns the face liquid flux $F_f$ [m³/s] of the
    /// step (the stages' mean with [`VofTime::Rk2`]) and the report. Ghosts and boundary
    /// values of `alpha` are current on return.
    pub fn advance(
        &self,
        mesh: &Mesh,
        alpha: &mut ScalarField,
        phi: &[f64],
        dt: f64,
    ) -> (Vec<f64>, AdvectionReport) {
        let volume_before = liquid_volume(mesh, &alpha.values);
        let flux = match self.time {
            VofTime::Euler => self.euler_stage(mesh, alpha, phi, dt),
            VofTime::Rk2 => {
                let start = alpha.values.clone();
                let f1 = self.euler_stage(mesh, alpha, phi, dt);
                let f2 = self.euler_stage(mesh, alpha, phi, dt);
                for (a, a0) in alpha.values.iter_mut().zip(&start) {
                    *a = 0.5 * (*a + a0);
                }
                alpha.update_boundary(mesh);
                f1.iter().zip(&f2).map(|(a, b)| 0.5 * (a + b)).collect()
            }
        };
        let owned = &alpha.values[..mesh.n_owned];
        let lo = owned.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = owned.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let outflow: f64 = (mesh.n_internal..mesh.n_faces())
            .filter(|&f| mesh.owner[f] < mesh.n_owned)
            .map(|f| flux[f] * dt)
            .sum();
        let report = AdvectionReport {
            courant: Self::courant(mesh, phi, dt),
            min: -mesh.max(-lo),
            max: mesh.max(hi),
            volume_before,
            volume_after: liquid_volume(mesh, &alpha.values),
            boundary_outflow: mesh.sum(outflow),
        };
        (flux, report)
    }

    /// One forward-Euler stage of the limited transport: updates `alpha` (ghosts and
    /// boundary values too) and returns the stage's face liquid flux.
    fn euler_stage(&self, mesh: &Mesh, alpha: &mut ScalarField, phi: &[f64], dt: f64) -> Vec<f64> {
        let n_in = mesh.n_internal;
        let n_owned = mesh.n_owned;
        let a = &alpha.values;
        let grad = self.lsq.grad(mesh, alpha);

        // Low-order and antidiffusive fluxes.
        let mut low = vec![0.0; mesh.n_faces()];
        let mut anti = vec![0.0; n_in];
        for f in 0..n_in {
            let (p, q, w) = (mesh.owner[f], mesh.neighbour[f], mesh.weight[f]);
            let flux = phi[f];
            let (up, dn, d) = if flux >= 0.0 {
                (p, q, mesh.delta[f])
            } else {
                (q, p, -mesh.delta[f])
            };
            let (au, ad) = (a[up], a[dn]);
            low[f] = flux * au;
            let linear = w * a[p] + (1.0 - w) * a[q];
            let jump = ad - au;
            let limited = if jump.abs() > 1e-300 {
                let r = 2.0 * d.dot(&grad[up]) / jump - 1.0;
                let psi = (r + r.abs()) / (1.0 + r.abs());
                au + psi * (linear - au)
            } else {
                au
            };
            let mut high = flux * limited;
            if self.compression > 0.0 {
                let g: Vec3 = w * grad[p] + (1.0 - w) * grad[q];
                let s = mesh.face_area[f];
                let n_dot_s = g.dot(&s) / (g.norm() + self.delta_n);
                let phi_r = self.compression * flux.abs() / s.norm() * n_dot_s;
                let ab = linear.clamp(0.0, 1.0);
                high += phi_r * ab * (1.0 - ab);
            }
            anti[f] = high - low[f];
        }
        for f in n_in..mesh.n_faces() {
            let flux = phi[f];
            let value = if flux >= 0.0 {
                a[mesh.owner[f]]
            } else {
                alpha.boundary[f - n_in]
            };
            low[f] = flux * value;
        }

        // Low-order solution and the local bounds.
        let mut a_low = vec![0.0; mesh.n_local()];
        for (c, d) in fvc::div(mesh, &low).into_iter().enumerate() {
            a_low[c] = a[c] - dt * d;
        }
        mesh.exchange(&mut a_low, 1);
        let mut hi: Vec<f64> = (0..n_owned).map(|c| a[c].max(a_low[c])).collect();
        let mut lo: Vec<f64> = (0..n_owned).map(|c| a[c].min(a_low[c])).collect();
        for f in 0..n_in {
            let (p, q) = (mesh.owner[f], mesh.neighbour[f]);
            let (vp, vq) = (a[p].max(a_low[p]), a[q].max(a_low[q]));
            let (wp, wq) = (a[p].min(a_low[p]), a[q].min(a_low[q]));
            if p < n_owned {
                hi[p] = hi[p].max(vq);
                lo[p] = lo[p].min(wq);
            }
            if q < n_owned {
                hi[q] = hi[q].max(vp);
                lo[q] = lo[q].min(wp);
            }
        }
        // Zalesak's sums: antidiffusive flux into (plus) and out of (minus) each cell.
        let mut into = vec![0.0; n_owned];
        let mut out_of = vec![0.0; n_owned];
        for (f, &af) in anti.iter().enumerate() {
            let (p, q) = (mesh.owner[f], mesh.neighbour[f]);
            if p < n_owned {
                if af > 0.0 {
                    out_of[p] += af;
                } else {
                    into[p] -= af;
                }
            }
            if q < n_owned {
                if af > 0.0 {
                    into[q] += af;
                } else {
                    out_of[q] -= af;
                }
            }
        }
        // R+ (room to rise) and R- (room to fall), owned then exchanged.
        let mut r_plus = vec![1.0; mesh.n_local()];
        let mut r_minus = vec![1.0; mesh.n_local()];
        for c in 0..n_owned {
            let v_dt = mesh.cell_volume[c] / dt;
            let q_plus = ((hi[c].min(1.0) - a_low[c]) * v_dt).max(0.0);
            let q_minus = ((a_low[c] - lo[c].max(0.0)) * v_dt).max(0.0);
            if into[c] > 0.0 {
                r_plus[c] = (q_plus / into[c]).min(1.0);
            }
            if out_of[c] > 0.0 {
                r_minus[c] = (q_minus / out_of[c]).min(1.0);
            }
        }
        mesh.exchange(&mut r_plus, 1);
        mesh.exchange(&mut r_minus, 1);

        // The limited flux and the update.
        let mut flux_alpha = low;
        for (f, &af) in anti.iter().enumerate() {
            let (p, q) = (mesh.owner[f], mesh.neighbour[f]);
            let lambda = if af >= 0.0 {
                r_minus[p].min(r_plus[q])
            } else {
                r_plus[p].min(r_minus[q])
            };
            flux_alpha[f] += lambda * af;
        }
        for (c, d) in fvc::div(mesh, &flux_alpha).into_iter().enumerate() {
            alpha.values[c] -= dt * d;
        }
        alpha.exchange(mesh);
        alpha.update_boundary(mesh);
        flux_alpha
    }
}

/// Liquid volume $\sum_P \alpha_P V_P$ over the owned cells of all ranks [m³].
pub fn liquid_volume(mesh: &Mesh, alpha: &[f64]) -> f64 {
    mesh.sum(
        alpha[..mesh.n_owned]
            .iter()
            .zip(&mesh.cell_volume)
            .map(|(a, v)| a * v)
            .sum::<f64>(),
    )
}
