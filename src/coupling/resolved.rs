//! The resolved (fictitious-domain) coupling step of paper section 3.2 and the fluid
//! force on the particles of section 3.1.
//!
//! After the flow step has produced $\hat{\mathbf U}$ ignoring the particles:
//! 1. impose the rigid-body velocity in the covered cells, weighted by the solid
//!    fraction $\alpha_s = 1 - \epsilon_f$ (Hager's smooth representation):
//!    $\tilde{\mathbf U} = \hat{\mathbf U} + \alpha_s(\mathbf U_i + \boldsymbol\omega_i\times
//!    (\mathbf x - \mathbf x_i) - \hat{\mathbf U})$;
//! 2. solve $\nabla\cdot(\beta\nabla\varphi_r) = \nabla\cdot\tilde{\mathbf U} - s$
//!    (Eq. 42 with the flow's divergence source $s = \epsilon_f\dot m(1/\rho_g - 1/\rho_l)$,
//!    zero without evaporation) with the same face coefficients as the pressure
//!    Laplacian: $\varphi_r$ has zero normal gradient on patches whose flux is fixed
//!    (walls, inlets) and is zero on fixed-pressure patches;
//! 3. $\mathbf U = \tilde{\mathbf U} - \beta\nabla\varphi_r$ (Eq. 43), and the face flux
//!    $\phi_f = \tilde\phi_f - \beta_f\frac{|\mathbf S_f|^2}{\mathbf d\cdot\mathbf S_f}
//!    (\varphi_N - \varphi_P)$, which is divergence free to the solver tolerance because
//!    it uses the matrix's own coefficients;
//! 4. $p = \hat p + \rho_{ref}\varphi_r/\Delta t$ (Eq. 45).
//!
//! With one density $\beta = 1$ and $\rho_{ref} = \rho$: the paper's equations. In a
//! two-phase flow the paper's Eq. 45 ($p = \hat p + \rho\varphi_r/\Delta t$ with the local
//! $\rho$) is consistent with Eq. 43 only where $\rho$ is uniform; here the correction
//! is the variable-density projection $\mathbf U = \tilde{\mathbf U} - (\Delta t/\rho)\nabla p'$,
//! $p = \hat p + p'$, written in $\varphi_r = \Delta t\,p'/\rho_{ref}$ with $\rho_{ref}$ the
//! liquid's density: $\beta = \rho_{ref}/\rho$, on faces $\beta_f = \rho_{ref}\,\overline{(1/\rho)}_f$
//! (the specific volume interpolated, as the pressure equation's $(V/a_P)_f$ is). The
//! matrix then changes with the interface: it is assembled every step, its
//! preconditioner kept until the iterations grow by half.
//!
//! The fluid force and torque on particle $i$ (Eqs. 15–18, with the physical sign: the
//! traction of the fluid on the body is $(-p\mathbf I + \boldsymbol\tau)\cdot\mathbf n$):
//! $$ \mathbf F_i = \sum_{c:\,\alpha_{s,c}>0} (-\alpha_{s,c}\nabla p + \mu\nabla^2\mathbf U)_c V_c, \qquad
//!    \mathbf M_i = \sum_{c:\,\alpha_{s,c}>0} (\mathbf x_c - \mathbf x_i)\times
//!    (-\alpha_{s,c}\nabla p + \mu\nabla^2\mathbf U)_c V_c, $$
//! summed over the owned cells of every rank. The paper sums both terms over every
//! cell a particle touches; here the pressure term is weighted by the solid fraction
//! (so a hydrostatic field gives exactly the buoyancy of the represented volume) while
//! the viscous term is not (inside a rigid body $\nabla^2\mathbf U = 0$ and the viscous
//! traction is a surface delta that each cut cell holds in full). With gravity in the flow's momentum
//! equation the hydrostatic part of $\nabla p$ is the buoyancy, so the DEM must not add
//! its own (`fluid_density = 0`).

use super::CouplingError;
use crate::discretisation::fv_matrix::{Assembler, SolverSet};
use crate::discretisation::{fvc, fvm, FvMatrix};
use crate::fields::ScalarField;
use crate::flow::Flow;
use crate::linalg::{Ksp, LinalgError, PVec};
use crate::mesh::{Mesh, Vec3};
use mpi::topology::Communicator;

use super::void_fraction::VoidFraction;

/// The velocity-correction solver of Eq. 42 (options prefix `phi_r_`).
pub struct Projection {
    /// The assembled matrix (held for the solver's lifetime; reassembled every step in a
    /// two-phase flow).
    asm: Assembler,
    ksp: Ksp,
    b: PVec,
    x: PVec,
    matrix: FvMatrix,
    /// The velocity potential $\varphi_r$ of the last correction.
    pub phi_r: ScalarField,
    /// A two-phase flow: the face coefficients $\beta_f$ of the last correction.
    beta_f: Vec<f64>,
    /// Iterations of the first solve after the last preconditioner setup.
    setup_iterations: Option<i32>,
}

/// What one correction did.
#[derive(Debug, Clone, Copy, Default)]
pub struct ProjectionReport {
    /// Krylov iterations of the $\varphi_r$ solve.
    pub iterations: i32,
    /// Relative continuity error of the corrected flux.
    pub continuity: f64,
    /// Cells whose velocity was imposed (this rank).
    pub covered_cells: usize,
}

impl Projection {
    /// Builds the $\varphi_r$ matrix (constant on a static mesh) and its solver; the
    /// caller has set the `phi_r_` options (e.g. `simulation::configure_solver`).
    pub fn new(mesh: &Mesh, flow: &Flow) -> Result<Projection, CouplingError> {
        let phi_r = ScalarField::new("phi_r", mesh, flow.bcs.scalar_conditions());
        let ones_f = vec![1.0; mesh.n_faces()];
        let matrix = fvm::laplacian(mesh, &flow.geom, &ones_f, &phi_r);
        let solver = |e| CouplingError::Solver {
            stage: "coupling: velocity correction setup".into(),
            source: e,
        };
        let SolverSet { asm, ksp, b, x } =
            SolverSet::new(mesh, &matrix, "phi_r_", !flow.bcs.pressure_fixed).map_err(solver)?;
        Ok(Projection {
            asm,
            ksp,
            b,
            x,
            matrix,
            phi_r,
            beta_f: Vec::new(),
            setup_iterations: None,
        })
    }

    /// Imposes the particle velocities and corrects `flow` (Eqs. 42–45). `rigid(i, x)`
    /// is the velocity of particle `i` at point `x`, imposed weighted by the solid
    /// fraction; or, with `targets` (owned cell, particle, velocity), exactly those
    /// velocities on those cells (the implicit forcing's targets). Collective.
    #[allow(clippy::too_many_arguments)]
    pub fn correct(
        &mut self,
        mesh: &Mesh,
        flow: &mut Flow,
        vf: &VoidFraction,
        rigid: &dyn Fn(usize, &Vec3) -> Vec3,
        targets: Option<&[(usize, u32, Vec3)]>,
        dt: f64,
        step: usize,
    ) -> Result<ProjectionReport, CouplingError> {
        let n = mesh.n_local();
        let mut du = vec![Vec3::zeros(); n];
        let mut covered = 0;
        if let Some(targets) = targets {
            for &(c, _, target) in targets {
                du[c] = target - flow.u.values[c];
            }
            covered = targets.len();
            mesh.exchange(crate::fields::flatten_mut(&mut du), 3);
        } else {
            for c in 0..n {
                let a = vf.solid[c];
                let owner = vf.owner_particle[c];
                if a > 0.0 && (owner != u32::MAX || vf.owner_body[c] != u32::MAX) {
                    // A fixed body's cell: at rest.
                    let target = if owner != u32::MAX {
                        rigid(owner as usize, &mesh.cell_centre[c])
                    } else {
                        Vec3::zeros()
                    };
                    du[c] = a * (target - flow.u.values[c]);
                    if c < mesh.n_owned {
                        covered += 1;
                    }
                }
            }
        }
        // Fluxes of the imposed field.
        let mut phi = flow.phi.clone();
        for f in 0..mesh.n_internal {
            let (p, q, w) = (mesh.owner[f], mesh.neighbour[f], mesh.weight[f]);
            if du[p] != Vec3::zeros() || du[q] != Vec3::zeros() {
                phi[f] += (w * du[p] + (1.0 - w) * du[q]).dot(&mesh.face_area[f]);
            }
        }
        for (i, patch) in mesh.patches.iter().enumerate() {
            if flow.bcs.flux_fixed(i) {
                continue;
            }
            for f in patch.faces() {
                phi[f] += du[mesh.owner[f]].dot(&mesh.face_area[f]);
            }
        }
        for c in 0..n {
            flow.u.values[c] += du[c];
        }
        let fail = |e| CouplingError::Solver {
            stage: format!("step {step}: coupling velocity correction (phi_r)"),
            source: e,
        };
        if flow.has_mixture() {
            self.assemble_mixture(mesh, flow).map_err(fail)?;
        }
        // Eq. 42 in the SPD form: A φ = -(∇·φ̃ - s) V.
        let div = fvc::div(mesh, &phi);
        let s = &flow.divergence_source;
        let mut rhs: Vec<f64> = (0..mesh.n_owned)
            .map(|c| self.matrix.source[c] - (div[c] - s[c]) * mesh.cell_volume[c])
            .collect();
        if !flow.bcs.pressure_fixed {
            let mean = mesh.sum(rhs.iter().sum()) / mesh.n_global as f64;
            for r in rhs.iter_mut() {
                *r -= mean;
            }
        }
        self.b.copy_from_local(&rhs).map_err(fail)?;
        self.x
            .copy_from_local(&vec![0.0; mesh.n_owned])
            .map_err(fail)?;
        // A BoomerAMG hierarchy that turns indefinite in round-off (seen at rtol 1e-10
        // with the implicit forcing's small right-hand sides) gives way to smoothed
        // aggregation for the rest of the run.
        let (stats, failed) = self
            .ksp
            .solve_or_switch_pc(&self.b, &mut self.x, "gamg")
            .map_err(fail)?;
        if let Some(failed) = failed {
            crate::log0!(
                mesh.comm.rank(),
                "meniscus: step {step}: coupling correction (phi_r): {failed}; switched to \
                 gamg for the rest of the run (choose with -phi_r_pc_type)"
            );
            self.setup_iterations = None;
        }
        if flow.has_mixture() {
            // A changing matrix: keep the hierarchy until the iterations grow by half.
            match self.setup_iterations {
                None => self.setup_iterations = Some(stats.iterations),
                Some(its0) if 2 * stats.iterations > 3 * its0 + 4 => {
                    self.setup_iterations = None;
                }
                Some(_) => {}
            }
        }
        self.x
            .copy_to_local(&mut self.phi_r.values[..mesh.n_owned])
            .map_err(fail)?;
        self.phi_r.exchange(mesh);
        self.phi_r.update_boundary(mesh);
        // Eq. 43 on faces (the matrix's coefficients) and cells.
        let a_f = &flow.geom.delta_coeff_area;
        let r = &self.phi_r.values;
        let mixture = flow.has_mixture();
        let beta = |f: usize| if mixture { self.beta_f[f] } else { 1.0 };
        for f in 0..mesh.n_internal {
            let d = r[mesh.neighbour[f]] - r[mesh.owner[f]];
            if mixture {
                phi[f] -= beta(f) * a_f[f] * d;
            } else {
                phi[f] -= a_f[f] * d;
            }
        }
        for (i, patch) in mesh.patches.iter().enumerate() {
            if flow.bcs.flux_fixed(i) {
                continue;
            }
            for f in patch.faces() {
                let b = self.phi_r.boundary[f - mesh.n_internal];
                let d = b - r[mesh.owner[f]];
                if mixture {
                    phi[f] -= beta(f) * a_f[f] * d;
                } else {
                    phi[f] -= a_f[f] * d;
                }
            }
        }
        flow.phi = phi;
        let grad = fvc::grad_gauss(mesh, &self.phi_r);
        let rho_ref = flow.settings.density;
        for c in 0..mesh.n_owned {
            if mixture {
                let beta = rho_ref / flow.density(c);
                flow.u.values[c] -= beta * grad[c];
            } else {
                flow.u.values[c] -= grad[c];
            }
        }
        flow.u.exchange(mesh);
        let mut boundary = std::mem::take(&mut flow.u.boundary);
        flow.bcs
            .update_velocity(mesh, &flow.u.values, &mut boundary);
        flow.u.boundary = boundary;
        // Eq. 45.
        let rho = flow.settings.density;
        for c in 0..mesh.n_owned {
            flow.p.values[c] += rho * self.phi_r.values[c] / dt;
        }
        flow.p.exchange(mesh);
        flow.update_pressure_boundary(mesh);
        Ok(ProjectionReport {
            iterations: stats.iterations,
            continuity: flow.continuity_error(mesh),
            covered_cells: covered,
        })
    }
}

impl Projection {
    /// The matrix of a two-phase flow's correction: face coefficients
    /// $\beta_f = \rho_{ref}\,(w/\rho_P + (1-w)/\rho_N)$ (boundary faces $\rho_{ref}/\rho_b$),
    /// assembled; the preconditioner rebuilt when [`Projection::correct`] asked for it.
    fn assemble_mixture(&mut self, mesh: &Mesh, flow: &Flow) -> Result<(), LinalgError> {
        let rho_ref = flow.settings.density;
        self.beta_f.clear();
        self.beta_f.extend((0..mesh.n_faces()).map(|f| {
            if f < mesh.n_internal {
                let w = mesh.weight[f];
                rho_ref
                    * (w / flow.density(mesh.owner[f])
                        + (1.0 - w) / flow.density(mesh.neighbour[f]))
            } else {
                rho_ref / flow.boundary_density(f - mesh.n_internal)
            }
        }));
        self.matrix = fvm::laplacian(mesh, &flow.geom, &self.beta_f, &self.phi_r);
        self.asm.assemble(mesh, &self.matrix)?;
        self.ksp
            .set_reuse_preconditioner(self.setup_iterations.is_some())
    }
}

/// Fluid force and torque on each of `centres.len()` particles (Eqs. 16, 18 with the
/// physical sign), summed over all ranks. Collective.
pub fn fluid_forces(
    mesh: &Mesh,
    flow: &Flow,
    vf: &VoidFraction,
    centres: &[Vec3],
) -> (Vec<Vec3>, Vec<Vec3>) {
    if let Some(fd) = flow.force_density(mesh) {
        return mixture_fluid_forces(mesh, flow, vf, centres, &fd);
    }
    let np = centres.len();
    let mu = flow.settings.viscosity;
    let mut acc = vec![0.0; 6 * np];
    // Only the cells a particle touches: O(covered cells) per coupling step.
    for &c in vf.touched() {
        let a = vf.solid[c];
        let i = vf.owner_particle[c];
        if a <= 0.0 || i == u32::MAX {
            continue;
        }
        let i = i as usize;
        let (grad_p, lap_u) = cell_terms(mesh, flow, c);
        // Pressure: a smooth field, integrated over the solid part of the cell. Viscous:
        // inside a rigid body ∇²U vanishes and the traction is the jump of ∇U at the
        // surface, a surface delta that every cut cell's ∇²U V holds in full whatever
        // its solid fraction; weighting it by α_s would drop about half of it.
        let f = mesh.cell_volume[c] * (-a * grad_p + mu * lap_u);
        let m = (mesh.cell_centre[c] - centres[i]).cross(&f);
        for k in 0..3 {
            acc[6 * i + k] += f[k];
            acc[6 * i + 3 + k] += m[k];
        }
    }
    sum_over_ranks(mesh, acc, np)
}

/// Fluid force and torque on each particle with the implicit forcing
/// ([`super::forcing`]): Eq. 16 summed over the particle's forced cells (solid and
/// interface, where the fields are those of the fluid held in rigid motion), with the
/// hydrostatic part of the pressure taken out and put back exactly as the buoyancy of
/// the sphere, $V_i = \tfrac43\pi R_i^3$:
/// $$ \mathbf F_i = \sum_{c\,\in\,\text{forced}(i)} (-\nabla p + \rho\mathbf g +
///    \mu\nabla^2\mathbf U)_c V_c \;-\; \rho\mathbf g V_i, $$
/// $$ \mathbf M_i = \sum_{c\,\in\,\text{forced}(i)} (\mathbf x_c - \mathbf X_i)\times
///    (-\nabla p + \rho\mathbf g + \mu\nabla^2\mathbf U)_c V_c .$$
/// Verified in Stokes flow through a cubic array (`meniscus validate zick-homsy`): the
/// force matches the momentum balance to 0.2 % at 6 cells per diameter, where the
/// paper's sum over every touched cell with the pressure weighted by $\alpha_s$ was 19 %
/// high. The exact volume matters near neutral buoyancy: the represented volume
/// $\sum_c\alpha_{s,c}V_c$ is off by a fraction of a percent, which at
/// $\rho_p/\rho_f = 1.01$ is tens of percent of the net weight. Collective.
pub fn forced_cell_forces(
    mesh: &Mesh,
    flow: &Flow,
    forced: &[(usize, u32, Vec3)],
    centres: &[Vec3],
    radii: &[f64],
    displaced: Option<&[f64]>,
) -> (Vec<Vec3>, Vec<Vec3>) {
    if let (Some(fd), Some(m)) = (flow.force_density(mesh), displaced) {
        return mixture_forced_cell_forces(mesh, flow, forced, centres, m, &fd);
    }
    let np = centres.len();
    let mu = flow.settings.viscosity;
    let rho = flow.settings.density;
    let g = Vec3::from(flow.settings.gravity);
    let mut acc = vec![0.0; 6 * np];
    for &(c, i, _) in forced {
        if i == super::forcing::FIXED {
            continue;
        }
        let i = i as usize;
        let (grad_p, lap_u) = cell_terms(mesh, flow, c);
        let f = mesh.cell_volume[c] * (-grad_p + rho * g + mu * lap_u);
        let m = (mesh.cell_centre[c] - centres[i]).cross(&f);
        for k in 0..3 {
            acc[6 * i + k] += f[k];
            acc[6 * i + 3 + k] += m[k];
        }
    }
    let (mut force, torque) = sum_over_ranks(mesh, acc, np);
    for (f, r) in force.iter_mut().zip(radii) {
        *f -= rho * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) * g;
    }
    (force, torque)
}

/// [`forced_cell_forces`] in a two-phase flow: with the mixture's force density
/// $\mathbf f = -\nabla p + \rho\mathbf g + \mathbf F_{st}$ of the balanced face forces
/// ([`Flow::force_density`]: zero in a fluid at rest, whatever the interface does) and
/// the viscous term $\nabla\cdot(\mu\nabla\mathbf U)$ with the face viscosities,
/// $$ \mathbf F_i = \sum_{c\,\in\,\text{forced}(i)} (\mathbf f + \nabla\cdot(\mu\nabla\mathbf U))_c V_c
///    \;-\; \mathbf g\,M_i, $$
/// $M_i$ the mass of the fluid the sphere displaces: its exact cap below the waterline
/// around it ([`super::immersion`], which also makes the pressure inside hydrostatic
/// with that waterline). The pressure acts through the particle's centre on a sphere,
/// so the buoyancy has no torque. Collective.
fn mixture_forced_cell_forces(
    mesh: &Mesh,
    flow: &Flow,
    forced: &[(usize, u32, Vec3)],
    centres: &[Vec3],
    displaced: &[f64],
    fd: &[Vec3],
) -> (Vec<Vec3>, Vec<Vec3>) {
    let np = centres.len();
    let mut acc = vec![0.0; 6 * np];
    for &(c, i, _) in forced {
        if i == super::forcing::FIXED {
            continue;
        }
        let i = i as usize;
        let f = mesh.cell_volume[c] * (fd[c] + mixture_viscous(mesh, flow, c));
        let m = (mesh.cell_centre[c] - centres[i]).cross(&f);
        for k in 0..3 {
            acc[6 * i + k] += f[k];
            acc[6 * i + 3 + k] += m[k];
        }
    }
    let (mut force, torque) = sum_over_ranks(mesh, acc, np);
    let g = Vec3::from(flow.settings.gravity);
    for (f, m) in force.iter_mut().zip(displaced) {
        *f -= *m * g;
    }
    (force, torque)
}

/// [`fluid_forces`] (the paper's forcing) in a two-phase flow: the pressure term
/// $-\alpha_s\nabla p = \alpha_s(\mathbf f - \rho\mathbf g)$ from the mixture's force density,
/// the viscous term with the face viscosities. Collective.
fn mixture_fluid_forces(
    mesh: &Mesh,
    flow: &Flow,
    vf: &VoidFraction,
    centres: &[Vec3],
    fd: &[Vec3],
) -> (Vec<Vec3>, Vec<Vec3>) {
    let np = centres.len();
    let g = Vec3::from(flow.settings.gravity);
    let mut acc = vec![0.0; 6 * np];
    for &c in vf.touched() {
        let a = vf.solid[c];
        let i = vf.owner_particle[c];
        if a <= 0.0 || i == u32::MAX {
            continue;
        }
        let i = i as usize;
        let pressure = a * (fd[c] - flow.density(c) * g);
        let f = mesh.cell_volume[c] * (pressure + mixture_viscous(mesh, flow, c));
        let m = (mesh.cell_centre[c] - centres[i]).cross(&f);
        for k in 0..3 {
            acc[6 * i + k] += f[k];
            acc[6 * i + 3 + k] += m[k];
        }
    }
    sum_over_ranks(mesh, acc, np)
}

/// $\nabla\cdot(\mu\nabla\mathbf U)$ of owned cell `c` with the face viscosities (orthogonal
/// part; boundary faces against the boundary values).
fn mixture_viscous(mesh: &Mesh, flow: &Flow, c: usize) -> Vec3 {
    let u = &flow.u;
    let a = &flow.geom.delta_coeff_area;
    let mu = flow.face_viscosity();
    let mut l = Vec3::zeros();
    for &f in mesh.faces_of(c) {
        if f < mesh.n_internal {
            let other = if mesh.owner[f] == c {
                mesh.neighbour[f]
            } else {
                mesh.owner[f]
            };
            l += mu[f] * a[f] * (u.values[other] - u.values[c]);
        } else {
            l += mu[f] * a[f] * (u.boundary[f - mesh.n_internal] - u.values[c]);
        }
    }
    l / mesh.cell_volume[c]
}

fn sum_over_ranks(mesh: &Mesh, acc: Vec<f64>, np: usize) -> (Vec<Vec3>, Vec<Vec3>) {
    use mpi::collective::SystemOperation;
    use mpi::traits::CommunicatorCollectives;
    let mut total = vec![0.0; 6 * np];
    mesh.comm
        .all_reduce_into(&acc[..], &mut total[..], SystemOperation::sum());
    let force = (0..np)
        .map(|i| Vec3::new(total[6 * i], total[6 * i + 1], total[6 * i + 2]))
        .collect();
    let torque = (0..np)
        .map(|i| Vec3::new(total[6 * i + 3], total[6 * i + 4], total[6 * i + 5]))
        .collect();
    (force, torque)
}

/// Gauss-linear $\nabla p = \nabla p_{rgh} + \rho\mathbf g_{rgh}$ (the cell-wise form of
/// [`fvc::grad_gauss`] on the solver's $p_{rgh}$, so a fluid at rest gives exactly $\rho\mathbf g$)
/// and the orthogonal
/// $\nabla^2\mathbf U = \frac1V\sum_f \frac{|\mathbf S_f|^2}{\mathbf d\cdot\mathbf S_f}
/// (\mathbf U_N - \mathbf U_P)$ (boundary faces against the boundary values) of one
/// owned cell.
fn cell_terms(mesh: &Mesh, flow: &Flow, c: usize) -> (Vec3, Vec3) {
    let (p, u) = (&flow.p, &flow.u);
    let a = &flow.geom.delta_coeff_area;
    let (mut g, mut l) = (Vec3::zeros(), Vec3::zeros());
    for &f in mesh.faces_of(c) {
        if f < mesh.n_internal {
            let (o, n, w) = (mesh.owner[f], mesh.neighbour[f], mesh.weight[f]);
            let p_f = w * p.values[o] + (1.0 - w) * p.values[n];
            let (sign, other) = if o == c { (1.0, n) } else { (-1.0, o) };
            g += sign * p_f * mesh.face_area[f];
            l += a[f] * (u.values[other] - u.values[c]);
        } else {
            let b = f - mesh.n_internal;
            g += p.boundary[b] * mesh.face_area[f];
            l += a[f] * (u.boundary[b] - u.values[c]);
        }
    }
    let v = mesh.cell_volume[c];
    let rho_g = flow.settings.density * flow.gravity_in_pressure();
    (g / v + rho_g, l / v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::Case;
    use crate::linalg::session::test_session;

    /// Helmholtz–Hodge projection of a uniform velocity U inside a small sphere (zero
    /// outside) in a closed box: potential theory (the uniformly polarised sphere) gives
    /// the divergence-free part inside as exactly 2/3 U in unbounded space; the corrected
    /// flux must be divergence free to the solver tolerance.
    #[test]
    fn projection_of_a_moving_sphere_is_two_thirds_and_divergence_free() {
        let s = test_session();
        let dir = std::env::temp_dir().join(format!("meniscus-proj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let text = format!(
            r#"
[mesh]
file = "{}"
parameters = {{ N = 24 }}
[flow]
density = 1000.0
viscosity = 1e-3
[time]
end_time = 1e-3
dt = 1e-3
[boundary."*"]
type = "wall"
"#,
            root.join("meshes/hex_box.geo").display()
        );
        let case = Case::from_str(&dir.join("case.toml"), &text).unwrap();
        let mesh = crate::simulation::load_mesh(&case, s.world()).unwrap();
        crate::linalg::options_insert(&crate::linalg::poisson_options("phi_r_")).unwrap();
        let mut flow = Flow::new(&mesh, &case).unwrap();
        let mut proj = Projection::new(&mesh, &flow).unwrap();
        let centre = Vec3::new(0.5, 0.5, 0.5);
        let r = 0.15;
        let n = mesh.n_local();
        let mut vf = VoidFraction::new(&mesh);
        for c in 0..n {
            if (mesh.cell_centre[c] - centre).norm() < r {
                vf.solid[c] = 1.0;
                vf.eps[c] = 0.0;
                vf.owner_particle[c] = 0;
            }
        }
        let u = Vec3::new(1.0, 0.0, 0.0);
        let report = proj
            .correct(&mesh, &mut flow, &vf, &|_, _| u, None, 1e-3, 1)
            .unwrap();
        assert!(report.continuity < 1e-8, "continuity {}", report.continuity);
        let (mut sum, mut count) = (Vec3::zeros(), 0.0);
        for c in 0..mesh.n_owned {
            // Cells well inside (the stair-step surface blurs the outermost layer).
            if (mesh.cell_centre[c] - centre).norm() < 0.6 * r {
                sum += flow.u.values[c];
                count += 1.0;
            }
        }
        let mean = mesh.sum(sum.x) / mesh.sum(count);
        eprintln!("interior velocity {mean}, continuity {}", report.continuity);
        assert!(
            (mean - 2.0 / 3.0).abs() < 0.03,
            "interior velocity {mean} vs 2/3"
        );
        let side = mesh.sum(sum.y.abs() + sum.z.abs()) / mesh.sum(count);
        assert!(side < 1e-3, "transverse velocity {side}");
    }

    /// Eq. 42's divergence source: with a source s (zero mean in the closed box, as
    /// evaporation's volume source would be balanced by an outlet) the corrected flux
    /// has div(phi) = s to the solver's tolerance, the imposed sphere velocity as before.
    #[test]
    fn the_correction_keeps_the_flows_divergence_source() {
        let s = test_session();
        let dir = std::env::temp_dir().join(format!("meniscus-proj-src-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let text = format!(
            "[mesh]\nfile = \"{}\"\nparameters = {{ N = 16 }}\n[flow]\ndensity = 1000.0\nviscosity = 1e-3\n[time]\nend_time = 1e-3\ndt = 1e-3\n[boundary.\"*\"]\ntype = \"wall\"\n",
            root.join("meshes/hex_box.geo").display()
        );
        let case = Case::from_str(&dir.join("case.toml"), &text).unwrap();
        let mesh = crate::simulation::load_mesh(&case, s.world()).unwrap();
        crate::linalg::options_insert(&crate::linalg::poisson_options("phi_r_")).unwrap();
        let mut flow = Flow::new(&mesh, &case).unwrap();
        // A source in the lower half, a sink of the same volume in the upper.
        for c in 0..mesh.n_owned {
            flow.divergence_source[c] = if mesh.cell_centre[c].z < 0.5 {
                2.0
            } else {
                -2.0
            };
        }
        let mut proj = Projection::new(&mesh, &flow).unwrap();
        let mut vf = VoidFraction::new(&mesh);
        let centre = Vec3::new(0.5, 0.5, 0.5);
        for c in 0..mesh.n_local() {
            if (mesh.cell_centre[c] - centre).norm() < 0.15 {
                vf.solid[c] = 1.0;
                vf.eps[c] = 0.0;
                vf.owner_particle[c] = 0;
            }
        }
        let u = Vec3::new(1.0, 0.0, 0.0);
        let report = proj
            .correct(&mesh, &mut flow, &vf, &|_, _| u, None, 1e-3, 1)
            .unwrap();
        // The continuity error measures div(phi) - s.
        assert!(report.continuity < 1e-8, "continuity {}", report.continuity);
        let div = fvc::div(&mesh, &flow.phi);
        let worst = (0..mesh.n_owned)
            .map(|c| (div[c] - flow.divergence_source[c]).abs())
            .fold(0.0, f64::max);
        assert!(mesh.max(worst) < 1e-6, "largest |div - s| {worst}");
    }

    /// Archimedes: a fluid at rest with the hydrostatic pressure p = -ρ g z gives the
    /// force ρ g V_s upwards on the represented solid volume V_s = Σ α_s V (Eq. 16's
    /// pressure term, with its sign), no torque about the centre, no viscous part.
    #[test]
    fn hydrostatic_pressure_gives_the_buoyancy() {
        let s = test_session();
        let dir = std::env::temp_dir().join(format!("meniscus-buoy-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let text = format!(
            "[mesh]\nfile = \"{}\"\nparameters = {{ N = 16 }}\n[flow]\ndensity = 1000.0\nviscosity = 1e-3\n[time]\nend_time = 1e-3\ndt = 1e-3\n[boundary.\"*\"]\ntype = \"wall\"\n",
            root.join("meshes/hex_box.geo").display()
        );
        let case = Case::from_str(&dir.join("case.toml"), &text).unwrap();
        let mesh = crate::simulation::load_mesh(&case, s.world()).unwrap();
        let mut flow = Flow::new(&mesh, &case).unwrap();
        let (rho, g) = (1000.0, 9.81);
        for c in 0..mesh.n_local() {
            flow.p.values[c] = -rho * g * mesh.cell_centre[c].z;
        }
        flow.p.update_boundary(&mesh);
        for (k, f) in (mesh.n_internal..mesh.n_faces()).enumerate() {
            flow.p.boundary[k] = -rho * g * mesh.face_centre[f].z;
        }
        let centre = Vec3::new(0.5, 0.5, 0.5);
        let index = super::super::void_fraction::CellIndex::new(&mesh);
        let mut vf = VoidFraction::new(&mesh);
        super::super::void_fraction::void_fraction(&mesh, &index, &[centre], &[0.2], &mut vf)
            .unwrap();
        let vs: f64 = mesh.sum(
            (0..mesh.n_owned)
                .map(|c| vf.solid[c] * mesh.cell_volume[c])
                .sum(),
        );
        let (f, m) = fluid_forces(&mesh, &flow, &vf, &[centre]);
        assert!(
            (f[0].z - rho * g * vs).abs() < 1e-9 * rho * g * vs,
            "{} vs {}",
            f[0].z,
            rho * g * vs
        );
        assert!(f[0].x.abs() + f[0].y.abs() < 1e-9 * f[0].z);
        assert!(m[0].norm() < 1e-9 * f[0].z * 0.2, "torque {:?}", m[0]);
        let exact = 4.0 / 3.0 * std::f64::consts::PI * 0.008;
        assert!(
            (vs - exact).abs() < 0.03 * exact,
            "solid volume {vs} vs {exact}"
        );
    }
}
