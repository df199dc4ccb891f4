//! The level set built from $\alpha$ and reinitialised, for the interface normal and
//! curvature: the coupling of i-CLSVoF (Xia & Kamlah 2024, which the paper's section 2
//! builds on; the same construction as Albadawi et al. 2013's S-CLSVOF).
//!
//! 1. $\phi_0 = (2\alpha - 1)\,\Gamma$ with $\Gamma = 0.75\,h$ ($h$ the cell size): zero
//!    where $\alpha = \tfrac12$, positive in the liquid.
//! 2. Reinitialisation towards a signed distance (Sussman, Smereka & Osher 1994):
//!    $\partial\phi/\partial\tau = S(\phi_0)(1 - |\nabla\phi|)$,
//!    $S(\phi_0) = \phi_0/\sqrt{\phi_0^2 + h^2}$, forward Euler in pseudo-time with
//!    $\Delta\tau = 0.1\,h$ for $\epsilon/\Delta\tau$ steps, $\epsilon = 1.5\,h$ (so
//!    that the distance is right over the band the curvature reads). $\nabla\phi$ by the
//!    least-squares gradient (Albadawi et al. use OpenFOAM's Gauss gradient).
//! 3. Normal $\hat{\mathbf n} = \nabla\phi/|\nabla\phi|$ (into the liquid) and curvature
//!    $\kappa = -\nabla\cdot\hat{\mathbf n}$ (positive for a drop), the normal interpolated
//!    linearly to the faces.
//!
//! Chosen with `[free_surface] curvature = "level_set"`; the default is the height
//! functions of $\alpha$ ([`super::heights`]), which measured better on every drop
//! (README: the static drop's currents and pressure jump with both).

use crate::discretisation::fvc::LeastSquares;
use crate::fields::{BoundaryCondition, ScalarField};
use crate::mesh::Mesh;

/// $\Gamma/h$ of the initial level set.
const GAMMA: f64 = 0.75;
/// $\Delta\tau/h$ of the reinitialisation.
const PSEUDO_STEP: f64 = 0.1;
/// $\epsilon/h$: the band over which the level set is made a distance.
const BAND: f64 = 1.5;

/// The level set on one mesh: its cell sizes (the gradient is the caller's).
#[derive(Debug)]
pub struct LevelSet {
    /// Cell size $h$ of every local cell: the mean distance to its face neighbours (the
    /// planes of a one-cell slab do not count).
    h: Vec<f64>,
}

impl LevelSet {
    /// Cell sizes of `mesh` (collective).
    pub fn new(mesh: &Mesh) -> LevelSet {
        let mut sum = vec![0.0; mesh.n_local()];
        let mut count = vec![0usize; mesh.n_local()];
        for f in 0..mesh.n_internal {
            let (p, q) = (mesh.owner[f], mesh.neighbour[f]);
            let d = (mesh.cell_centre[q] - mesh.cell_centre[p]).norm();
            for c in [p, q] {
                sum[c] += d;
                count[c] += 1;
            }
        }
        let mut h: Vec<f64> = sum
            .iter()
            .zip(&count)
            .enumerate()
            .map(|(c, (s, &n))| {
                if n > 0 {
                    s / n as f64
                } else {
                    mesh.cell_volume[c].cbrt()
                }
            })
            .collect();
        mesh.exchange(&mut h, 1);
        LevelSet { h }
    }

    /// The reinitialised level set of `alpha` on every local cell (ghosts exchanged;
    /// zero-gradient boundaries; collective).
    pub fn build(&self, mesh: &Mesh, lsq: &LeastSquares, alpha: &[f64]) -> ScalarField {
        let bcs = vec![BoundaryCondition::ZeroGradient; mesh.patches.len()];
        let mut phi = ScalarField::new("phi", mesh, bcs);
        for (c, v) in phi.values.iter_mut().enumerate() {
            *v = (2.0 * alpha[c] - 1.0) * GAMMA * self.h[c];
        }
        let sign: Vec<f64> = phi
            .values
            .iter()
            .zip(&self.h)
            .map(|(p, h)| p / (p * p + h * h).sqrt())
            .collect();
        phi.update_boundary(mesh);
        for _ in 0..(BAND / PSEUDO_STEP).round() as usize {
            let grad = lsq.grad(mesh, &phi);
            for c in 0..mesh.n_owned {
                phi.values[c] += PSEUDO_STEP * self.h[c] * sign[c] * (1.0 - grad[c].norm());
            }
            phi.exchange(mesh);
            phi.update_boundary(mesh);
        }
        phi
    }

    /// $\kappa = -\nabla\cdot(\nabla\phi/|\nabla\phi|)$ of the reinitialised level set of
    /// `alpha` on the owned cells (collective).
    pub fn curvature(&self, mesh: &Mesh, lsq: &LeastSquares, alpha: &[f64]) -> Vec<f64> {
        let phi = self.build(mesh, lsq, alpha);
        super::curvature::normal_divergence(mesh, &lsq.grad(mesh, &phi))
    }
}
