//! Incompressible flow: paper Eqs. (1)–(2) with constant density and viscosity,
//! $\nabla\cdot\mathbf u = s$, $\rho(\partial_t\mathbf u + \nabla\cdot(\mathbf u\mathbf u)) =
//! -\nabla p + \mu\nabla^2\mathbf u + \rho\mathbf g$, where the divergence source $s$
//! (zero here) is where evaporation enters later (Eq. 1).
//!
//! Discretisation: collocated finite volumes on the polyhedral mesh, PIMPLE (PISO
//! correctors inside outer iterations), as OpenFOAM's `pimpleFoam`/`icoFoam`:
//! 1. momentum matrix $a_P\mathbf u_P + \sum_N a_N\mathbf u_N = \mathbf b$: time term
//!    (Euler or BDF2), convection with the last face flux $\phi$
//!    ([`crate::discretisation::convection`]), diffusion $-\nabla\cdot(\mu\nabla\mathbf u)$;
//!    one matrix for the three components; predictor with $-\nabla p^{old}$;
//! 2. each corrector: $\mathbf H = \mathbf b - \sum_N a_N\mathbf u_N$, $\mathbf u^* = \mathbf H/a_P$,
//!    face flux $\phi^* = \overline{\mathbf u^*}_f\cdot\mathbf S_f$ + the Rhie–Chow time
//!    correction (OpenFOAM's `ddtCorr`); pressure equation
//!    $\nabla\cdot(\overline{(V/a_P)}_f\nabla p) = \nabla\cdot\phi^* - s$; then
//!    $\phi = \phi^* - \overline{(V/a_P)}_f (\nabla p)_f\cdot\mathbf S_f$ (conservative to
//!    the pressure solver's tolerance) and $\mathbf u = \mathbf u^* - (V/a_P)\nabla p$.
//!
//! Gravity (constant density) is carried by the pressure: the solver's `p` is
//! $p_{rgh} = p - \rho\mathbf g\cdot\mathbf x$ (OpenFOAM's `p_rgh`), so $\rho\mathbf g$ leaves the
//! momentum equation and a liquid at rest is exactly at rest on any mesh (with $\rho\mathbf g$
//! as a cell source and $\nabla p$ on faces, the two disagree on non-orthogonal faces:
//! 5 mm/s of spurious flow at the hanging faces of a refined mesh in water). Initial and
//! boundary pressures are given as $p$ and converted; [`Flow::pressure`] gives $p$ back
//! (output, comparisons), and $\nabla p = \nabla p_{rgh} + \rho\mathbf g$ where a force needs it.
//! Gravity along a periodic direction stays a body force ([`split_gravity`]).
//!
//! The face flux $\phi$ is the conserved quantity that convects everything (later the
//! VoF fraction too); density, viscosity and the divergence source are per-cell/face
//! arrays so that variable-property effects reuse this solver. Solvers: momentum
//! (prefix `U_`) BiCGStab + block Jacobi/ILU, pressure (prefix `p_`) CG + BoomerAMG.

pub mod boundary;

use crate::case::{Case, FlowSettings, TimeScheme};
use crate::diagnosis::{CellRef, Location, NonFinite, Violation};
use crate::discretisation::convection::{self, ConvectionScheme};
use crate::discretisation::fv_matrix::Assembler;
use crate::discretisation::{fvc, fvm, FaceGeometry, FvMatrix};
use crate::effect::{DtLimit, Effect, Metrics, OutputFields, StepInfo};
use crate::fields::{flatten_mut, BoundaryCondition, ScalarField, VectorField};
use crate::linalg::LinalgError;
use crate::linalg::{Ksp, PVec};
use crate::mesh::{Mesh, Vec3};
use crate::timers::Timers;
use boundary::FlowBoundaries;

/// Why the flow cannot start or go on.
#[derive(Debug, thiserror::Error)]
pub enum FlowError {
    /// The case and the mesh do not fit (a patch without a condition, a bad expression).
    #[error("{0}")]
    Input(String),
    /// A linear solve or PETSc call failed.
    #[error("{stage}: {source}")]
    Solver {
        /// Where it failed.
        stage: String,
        /// PETSc's error.
        source: LinalgError,
    },
    /// A field became NaN or infinite.
    #[error(transparent)]
    NonFinite(#[from] NonFinite),
}

impl From<LinalgError> for FlowError {
    fn from(source: LinalgError) -> Self {
        FlowError::Solver {
            stage: "flow: linear algebra".into(),
            source,
        }
    }
}

/// Figures of one time step.
#[derive(Debug, Clone, Default)]
pub struct StepReport {
    /// Largest cell Courant number at the step's start.
    pub courant: f64,
    /// $\sum_P|\sum_f\phi_f| / \sum_f|\phi_f|$ after the last corrector.
    pub continuity: f64,
    /// Momentum iterations (all components, all outer iterations).
    pub u_iterations: i32,
    /// Pressure iterations (all solves).
    pub p_iterations: i32,
    /// Pressure solves.
    pub p_solves: usize,
    /// Wall time in pressure solves [s].
    pub p_solve_s: f64,
    /// Wall time in momentum solves [s].
    pub u_solve_s: f64,
    /// Outer (PIMPLE) iterations done.
    pub outer_iterations: usize,
}

/// An implicit momentum source $-\chi_c(\mathbf u - \mathbf u_{t,c})$ [N/m³] on a few owned
/// cells: it enters the diagonal of the momentum matrix, so the pressure equation (through
/// $1/A$) sees it and cannot push fluid through the cells it holds.
#[derive(Debug, Clone, Default)]
pub struct BodyForcing {
    /// Owned cells.
    pub cells: Vec<usize>,
    /// $\chi_c$ [kg/(m³ s)].
    pub chi: Vec<f64>,
    /// Constant part of the target velocity $\mathbf u_{t,c}$ [m/s].
    pub target: Vec<Vec3>,
    /// The target's implicit part $\sum_j s_j\mathbf u_{n_j}$: for forced cell `k`, the
    /// faces `stencil_face[stencil_start[k]..stencil_start[k + 1]]` to the neighbours
    /// $n_j$ and their coefficients $s_j$ (empty ranges for a fixed target).
    pub stencil_start: Vec<usize>,
    /// Faces of the stencils.
    pub stencil_face: Vec<usize>,
    /// Coefficients of the stencils.
    pub stencil_coeff: Vec<f64>,
}

/// Variable density (a free-surface flow, [`crate::interface::free_surface`]): the cell
/// densities of the new and the old time level, the boundary-face density and the face
/// mass flux $\rho\phi$ of the step, consistent with the transport of the liquid fraction
/// (so that $(\rho^{n+1}-\rho^n)V/\Delta t + \sum_f(\rho\phi)_f = 0$ in every cell, and the
/// momentum equation in conservative form keeps a density ratio of 1000 stable).
///
/// With a mixture the momentum equation reads
/// $$ \partial_t(\rho\mathbf u) + \nabla\cdot(\rho\phi\,\mathbf u) =
///    \nabla\cdot(\mu\nabla\mathbf u) - \nabla p_{rgh} - (\mathbf g\cdot\mathbf x)\nabla\rho $$
/// (interFoam's form, paper Eq. 2 with $p = p_{rgh} + \rho\mathbf g\cdot\mathbf x$):
/// the buoyancy term is a face flux $-(\mathbf g\cdot\mathbf x_f)(\rho_N-\rho_P)\,a_f\,(V/a_P)_f$ with
/// the same face coefficient $a_f = |\mathbf S_f|^2/(\mathbf d\cdot\mathbf S_f)$ as the pressure's,
/// and the cell velocity is rebuilt from the face forces
/// ($\mathbf u = \mathbf H/a_P + (V/a_P)\,\mathcal R[\,\cdot\,]$, OpenFOAM's `fvc::reconstruct`), so that
/// a fluid at rest in any density field stays at rest (balanced force).
#[derive(Debug, Clone)]
pub struct Mixture {
    /// $\rho^{n+1}$ of the local cells [kg/m³].
    pub rho: Vec<f64>,
    /// $\rho^n$ of the local cells [kg/m³].
    pub rho_old: Vec<f64>,
    /// $\rho$ on the boundary faces (indexed like boundary values) [kg/m³].
    pub rho_boundary: Vec<f64>,
    /// $(\rho\phi)_f$ of every local face [kg/s].
    pub mass_flux: Vec<f64>,
    /// The surface-tension face force per unit $(V/a_P)_f$ ([`crate::interface::curvature::face_force`]),
    /// if the case has surface tension.
    pub surface_force: Option<Vec<f64>>,
    /// $(\sum_f \mathbf S_f\mathbf S_f^T/|\mathbf S_f|)^{-1}$ of the owned cells (the
    /// reconstruction of a cell vector from face-normal components).
    reconstruct: Vec<nalgebra::Matrix3<f64>>,
    /// Boundary faces of the open patches (the others carry no face force).
    open_face: Vec<bool>,
}

/// The flow effect: fields, old time levels, operators and solvers.
pub struct Flow {
    /// Validated settings.
    pub settings: FlowSettings,
    /// Velocity [m/s].
    pub u: VectorField,
    /// Pressure less its hydrostatic part, $p - \rho\mathbf g\cdot\mathbf x$ [Pa] (the pressure
    /// itself without gravity); [`Flow::pressure`] for $p$.
    pub p: ScalarField,
    /// Volumetric face flux $\mathbf u_f\cdot\mathbf S_f$ [m³/s] of every local face.
    pub phi: Vec<f64>,
    /// Divergence source $s$ per owned cell [1/s] (Eq. 1; zero without evaporation).
    pub divergence_source: Vec<f64>,
    /// Implicit forcing towards a target velocity in some cells (the resolved
    /// particles' rigid motion, set by [`crate::coupling`]); `None` costs nothing.
    pub body_forcing: Option<BodyForcing>,
    /// Variable density and viscosity (a free-surface flow); `None`: constant, nothing
    /// allocated.
    mixture: Option<Mixture>,
    u_old: Vec<Vec3>,
    u_old2: Option<Vec<Vec3>>,
    phi_old: Vec<f64>,
    phi_old2: Option<Vec<f64>>,
    pub(crate) bcs: FlowBoundaries,
    pub(crate) geom: FaceGeometry,
    /// Least-squares gradients of the velocity components (Neumann on slip and outlets).
    lsq: fvc::LeastSquares,
    /// Least-squares gradient of the pressure (Neumann on every fixed-flux patch).
    lsq_p: fvc::LeastSquares,
    mu_f: Vec<f64>,
    /// Skewness vectors $\mathbf c_f - (\mathbf C_P + (1-w)\mathbf d)$ of interior faces, if
    /// any is non-zero: the face flux of $\mathbf u^*$ is then gradient-corrected to the
    /// face centroid (linear fields exact on tetrahedra too).
    skew: Option<Vec<Vec3>>,
    rho: f64,
    u_asm: Assembler,
    u_ksp: Ksp,
    p_asm: Assembler,
    p_ksp: Ksp,
    b: PVec,
    x: PVec,
    steps: usize,
    /// Pressure iterations right after the last preconditioner setup.
    p_setup_iterations: Option<i32>,
    /// Rebuild the pressure preconditioner at the next assembly.
    p_rebuild: bool,
    /// The next pressure solve is the first after a fresh setup.
    p_fresh: bool,
    /// (rtol, atol) of the final pressure corrector, from the options.
    p_tolerances: (f64, f64),
    /// $\sum_f |\mathbf S_f|$ over all faces of all ranks [m²] (scale of the pressure's
    /// absolute tolerance).
    face_area_sum: f64,
    /// Gravity carried by the pressure, and gravity left as a body force (its part along
    /// periodic directions, where no hydrostatic pressure can balance it).
    g_rgh: Vec3,
    g_body: Vec3,
    /// The last step's velocity scale times `face_area_sum` [m³/s].
    flux_scale: f64,
    /// The corrector running is the last of its outer iteration.
    p_final: bool,
    /// Linear upwind or a non-orthogonal mesh: the momentum sources need grad u.
    needs_velocity_gradient: bool,
    /// A velocity scale below which |u| counts as rest for the solver's absolute
    /// tolerance and the continuity measure ([`Flow::set_velocity_floor`]) [m/s].
    velocity_floor: f64,
    /// The largest step the diffusion-number check has seen (without a momentum
    /// predictor; infinite once it has warned): checked again only for a longer step.
    diffusion_checked_dt: f64,
    /// Continuity error of the current face flux, and the stage that made the flux (the
    /// flow step, or the coupling correction after it).
    continuity: (f64, &'static str),
    /// Figures of the run so far.
    pub stats: FlowStats,
}

/// Figures of a run's flow steps.
#[derive(Debug, Clone, Copy, Default)]
pub struct FlowStats {
    /// Largest Courant number.
    pub max_courant: f64,
    /// Largest continuity error at the end of a step.
    pub max_continuity: f64,
    /// Momentum iterations.
    pub u_iterations: i64,
    /// Pressure iterations.
    pub p_iterations: i64,
    /// Pressure solves.
    pub p_solves: usize,
    /// Wall time in pressure solves [s].
    pub p_solve_s: f64,
    /// Wall time in momentum solves [s].
    pub u_solve_s: f64,
}

fn ddt_coefficients(scheme: TimeScheme, first_step: bool) -> (f64, f64, f64) {
    // a0 u^{n+1} - a1 u^n - a2 u^{n-1}, all over dt.
    match (scheme, first_step) {
        (TimeScheme::Bdf2, false) => (1.5, 2.0, -0.5),
        _ => (1.0, 1.0, 0.0),
    }
}

impl Flow {
    /// Builds fields from the initial conditions, the conditions and the solvers.
    pub fn new(mesh: &Mesh, case: &Case) -> Result<Flow, FlowError> {
        let settings = case
            .flow
            .clone()
            .ok_or_else(|| FlowError::Input("no [flow] section".into()))?;
        let bcs = FlowBoundaries::new(mesh, case)?;
        let mut u = VectorField::new("U", mesh);
        let eval = |spec: &crate::case::ValueSpec, x: &Vec3| -> Result<f64, FlowError> {
            match spec {
                crate::case::ValueSpec::Number(v) => Ok(*v),
                crate::case::ValueSpec::Expression(s) => crate::expr::Expr::parse(s)
                    .map(|e| e.eval(x, 0.0))
                    .map_err(|m| FlowError::Input(format!("flow initial condition: {m}"))),
            }
        };
        for c in 0..mesh.n_local() {
            for k in 0..3 {
                u.values[c][k] = eval(&settings.initial_velocity[k], &mesh.cell_centre[c])?;
            }
        }
        let mut p = ScalarField::new("p", mesh, bcs.pressure.clone());
        let (g_rgh, g_body) = split_gravity(mesh, Vec3::from(settings.gravity));
        let hydrostatic = |x: &Vec3| settings.density * g_rgh.dot(x);
        for c in 0..mesh.n_local() {
            let x = &mesh.cell_centre[c];
            p.values[c] = eval(&settings.initial_pressure, x)? - hydrostatic(x);
        }
        for (k, v) in bcs.fixed_pressure.iter().enumerate() {
            p.boundary[k] = *v - hydrostatic(&mesh.face_centre[mesh.n_internal + k]);
        }
        p.update_boundary(mesh);
        bcs.update_velocity(mesh, &u.values, &mut u.boundary);
        let phi = face_flux(mesh, &u);

        let geom = FaceGeometry::new(mesh);
        let neumann_u: Vec<bool> = bcs
            .velocity
            .iter()
            .map(|v| *v != boundary::VelocityBc::Fixed)
            .collect();
        let lsq = fvc::LeastSquares::with_neumann(mesh, &neumann_u).map_err(FlowError::Input)?;
        let lsq_p =
            fvc::LeastSquares::with_conditions(mesh, &bcs.pressure).map_err(FlowError::Input)?;
        let mu_f = vec![settings.viscosity; mesh.n_faces()];
        let skew_vec: Vec<Vec3> = (0..mesh.n_internal)
            .map(|f| {
                let ip = mesh.cell_centre[mesh.owner[f]] + (1.0 - mesh.weight[f]) * mesh.delta[f];
                mesh.face_centre[f] - ip
            })
            .collect();
        let skewed = skew_vec
            .iter()
            .zip(&mesh.delta[..mesh.n_internal])
            .any(|(s, d)| s.norm() > 1e-8 * d.norm());
        let skewed = mesh.max(if skewed { 1.0 } else { 0.0 }) > 0.0;
        let skew = skewed.then_some(skew_vec);
        let u_asm = Assembler::new(mesh)?;
        let mut u_ksp = Ksp::new(&mesh.comm, "U_")?;
        u_ksp.set_operators(&u_asm.mat)?;
        u_ksp.set_from_options()?;
        u_ksp.set_initial_guess_nonzero(true)?;
        let mut p_asm = Assembler::new(mesh)?;
        if !bcs.pressure_fixed {
            p_asm.mat.set_constant_nullspace()?;
        }
        let mut p_ksp = Ksp::new(&mesh.comm, "p_")?;
        p_ksp.set_operators(&p_asm.mat)?;
        p_ksp.set_from_options()?;
        p_ksp.set_initial_guess_nonzero(true)?;
        // A fluid at rest has a right-hand side of rounding errors while the last
        // pressure (the initial guess) need not solve it yet: no divergence test against
        // the right-hand side.
        p_ksp.set_divergence_tolerance(f64::MAX)?;
        let (p_rtol, p_atol, _, _) = p_ksp.tolerances()?;
        let non_orthogonal = geom.correction.iter().any(|t| t.norm_squared() > 0.0);
        let needs_velocity_gradient = settings.convection == ConvectionScheme::LinearUpwind
            || mesh.max(if non_orthogonal { 1.0 } else { 0.0 }) > 0.0;
        let b = PVec::new(&mesh.comm, mesh.n_owned, Some(mesh.n_global))?;
        let x = PVec::new(&mesh.comm, mesh.n_owned, Some(mesh.n_global))?;
        let mut flow = Flow {
            rho: settings.density,
            settings,
            u_old: u.values.clone(),
            u_old2: None,
            phi_old: phi.clone(),
            phi_old2: None,
            u,
            p,
            phi,
            divergence_source: vec![0.0; mesh.n_owned],
            body_forcing: None,
            mixture: None,
            bcs,
            geom,
            lsq,
            lsq_p,
            mu_f,
            skew,
            u_asm,
            u_ksp,
            p_asm,
            p_ksp,
            b,
            x,
            steps: 0,
            p_setup_iterations: None,
            p_rebuild: true,
            p_fresh: true,
            p_tolerances: (p_rtol, p_atol),
            flux_scale: 0.0,
            g_rgh,
            g_body,
            face_area_sum: mesh.sum(
                (0..mesh.n_faces())
                    .filter(|&f| mesh.owner[f] < mesh.n_owned)
                    .map(|f| mesh.face_area[f].norm())
                    .sum(),
            ),
            p_final: true,
            needs_velocity_gradient,
            velocity_floor: 0.0,
            diffusion_checked_dt: 0.0,
            continuity: (0.0, "flow"),
            stats: FlowStats::default(),
        };
        flow.update_pressure_boundary(mesh);
        Ok(flow)
    }

    /// Largest Courant number $\frac{\Delta t}{2V}\sum_f|\phi_f|$ for step `dt` (collective).
    pub fn courant(&self, mesh: &Mesh, dt: f64) -> f64 {
        let mut sum = vec![0.0; mesh.n_owned];
        for f in 0..mesh.n_faces() {
            let a = self.phi[f].abs();
            if mesh.owner[f] < mesh.n_owned {
                sum[mesh.owner[f]] += a;
            }
            if f < mesh.n_internal && mesh.neighbour[f] < mesh.n_owned {
                sum[mesh.neighbour[f]] += a;
            }
        }
        let local = (0..mesh.n_owned)
            .map(|c| 0.5 * sum[c] * dt / mesh.cell_volume[c])
            .fold(0.0, f64::max);
        mesh.max(local)
    }

    /// Kinetic energy $\sum_P \frac12\rho_P|\mathbf u_P|^2V_P$ [J] (collective).
    pub fn kinetic_energy(&self, mesh: &Mesh) -> f64 {
        let local: f64 = (0..mesh.n_owned)
            .map(|c| 0.5 * self.density(c) * self.u.values[c].norm_squared() * mesh.cell_volume[c])
            .sum();
        mesh.sum(local)
    }

    /// $L_2$ error of the velocity against the case's exact velocity at time `t`,
    /// $\big(\sum_P|\mathbf u_P-\mathbf u(\mathbf C_P,t)|^2V_P/\sum_P V_P\big)^{1/2}$.
    pub fn velocity_error(&self, mesh: &Mesh, t: f64) -> Option<f64> {
        let exact = self.settings.exact_velocity.as_ref()?;
        let (mut e2, mut vol) = (0.0, 0.0);
        for c in 0..mesh.n_owned {
            let x = &mesh.cell_centre[c];
            let ue = Vec3::new(
                exact[0].eval(x, t),
                exact[1].eval(x, t),
                exact[2].eval(x, t),
            );
            e2 += (self.u.values[c] - ue).norm_squared() * mesh.cell_volume[c];
            vol += mesh.cell_volume[c];
        }
        Some((mesh.sum(e2) / mesh.sum(vol)).sqrt())
    }

    /// Relative error of the kinetic energy against that of the exact velocity at time
    /// `t` (both summed over cell centres), if the case gives one.
    pub fn kinetic_energy_error(&self, mesh: &Mesh, t: f64) -> Option<f64> {
        let exact = self.settings.exact_velocity.as_ref()?;
        let local: f64 = (0..mesh.n_owned)
            .map(|c| {
                let x = &mesh.cell_centre[c];
                let ue = Vec3::new(
                    exact[0].eval(x, t),
                    exact[1].eval(x, t),
                    exact[2].eval(x, t),
                );
                0.5 * self.rho * ue.norm_squared() * mesh.cell_volume[c]
            })
            .sum();
        let ke_exact = mesh.sum(local);
        Some((self.kinetic_energy(mesh) - ke_exact).abs() / ke_exact.max(f64::MIN_POSITIVE))
    }

    fn check_finite(&self, mesh: &Mesh, stage: &str) -> Result<(), FlowError> {
        let finite = self.u.values[..mesh.n_owned]
            .iter()
            .all(|v| v.iter().all(|x| x.is_finite()))
            && self.p.values[..mesh.n_owned].iter().all(|x| x.is_finite());
        // Every rank must take the same branch.
        if mesh.max(if finite { 0.0 } else { 1.0 }) == 0.0 {
            return Ok(());
        }
        let stage = format!("step {}: {stage}", self.steps + 1);
        let u = crate::fields::flatten(&self.u.values);
        let (field, cell) = match crate::diagnosis::first_non_finite(mesh, u, 3) {
            Some(c) => ("U", c),
            None => (
                "p",
                crate::diagnosis::first_non_finite(mesh, &self.p.values, 1).unwrap_or_default(),
            ),
        };
        Err(FlowError::NonFinite(NonFinite {
            stage,
            field: field.into(),
            cell,
        }))
    }

    /// Boundary values of the pressure from its conditions (fixed values on outlets, zero
    /// gradient elsewhere: with gravity in $p_{rgh}$ a fluid at rest has no gradient).
    pub fn update_pressure_boundary(&mut self, mesh: &Mesh) {
        self.p.update_boundary(mesh);
    }

    /// $\rho\mathbf g\cdot\mathbf x$, the hydrostatic part taken out of [`Flow::p`] (the part of
    /// gravity along periodic directions stays a body force: [`split_gravity`]); the
    /// constant density's (a mixture's is per cell: [`Flow::pressure_field`]).
    pub fn hydrostatic(&self, x: &Vec3) -> f64 {
        self.rho * self.g_rgh.dot(x)
    }

    /// Density of local cell `c` [kg/m³] (the new time level's with a mixture).
    pub fn density(&self, c: usize) -> f64 {
        self.mixture.as_ref().map_or(self.rho, |m| m.rho[c])
    }

    /// A free-surface flow: density and viscosity per cell and face.
    pub fn has_mixture(&self) -> bool {
        self.mixture.is_some()
    }

    /// Face viscosities of every local face [Pa s].
    pub fn face_viscosity(&self) -> &[f64] {
        &self.mu_f
    }

    /// The force density of a mixture in the owned cells [N/m³]: the balanced face
    /// forces the correctors use (pressure, buoyancy $-(\mathbf g\cdot\mathbf x)\nabla\rho$,
    /// surface tension) reconstructed at the cells, plus the body part of gravity — that
    /// is $-\nabla p + \rho\mathbf g + \mathbf F_{st}$, zero in a fluid at rest. `None`
    /// without a mixture. Collective (the pressure gradient of a non-orthogonal
    /// correction).
    pub fn force_density(&self, mesh: &Mesh) -> Option<Vec<Vec3>> {
        self.mixture.as_ref()?;
        let body = self.body_face_forces(mesh);
        let grad_p =
            (self.settings.non_orthogonal_correctors > 0).then(|| self.lsq_p.grad(mesh, &self.p));
        let faces = self.face_forces(mesh, &body, grad_p.as_deref());
        let mut f = self.reconstruct(mesh, &faces);
        for (c, v) in f.iter_mut().enumerate() {
            *v += self.density(c) * self.g_body;
        }
        Some(f)
    }

    /// The surface-tension face force of the coming step (per unit $(V/a_P)_f$), to
    /// change before the step (`None` without surface tension).
    pub fn surface_force_mut(&mut self) -> Option<&mut Vec<f64>> {
        self.mixture.as_mut()?.surface_force.as_mut()
    }

    /// Density on boundary face `k` (indexed like boundary values) [kg/m³].
    pub fn boundary_density(&self, k: usize) -> f64 {
        self.mixture
            .as_ref()
            .map_or(self.rho, |m| m.rho_boundary[k])
    }

    /// Sets the density and viscosity of the coming step (a free-surface flow): cell
    /// densities `rho` (local cells, new time level), `rho_boundary` (boundary faces), the
    /// step's face mass flux `mass_flux` [kg/s] and face viscosities `mu_f` [Pa s]. The
    /// last step's densities become the old level. The first call also re-expresses the
    /// initial pressure with the cell densities ($p_{rgh} = p - \rho\mathbf g\cdot\mathbf x$) and
    /// builds the reconstruction operator. Outlet values of $p_{rgh}$ follow the boundary
    /// density.
    pub fn set_mixture(
        &mut self,
        mesh: &Mesh,
        rho: Vec<f64>,
        rho_boundary: Vec<f64>,
        mass_flux: Vec<f64>,
        mu_f: Vec<f64>,
    ) {
        match self.mixture.as_mut() {
            Some(m) => {
                m.rho_old = std::mem::replace(&mut m.rho, rho);
                m.rho_boundary = rho_boundary;
                m.mass_flux = mass_flux;
            }
            None => {
                // p was built with the constant density: p_rgh = p - rho_c g.x instead.
                for (c, v) in self.p.values.iter_mut().enumerate() {
                    *v += (self.rho - rho[c]) * self.g_rgh.dot(&mesh.cell_centre[c]);
                }
                self.mixture = Some(Mixture {
                    rho_old: rho.clone(),
                    rho,
                    rho_boundary,
                    mass_flux,
                    surface_force: None,
                    reconstruct: reconstruction_operator(mesh),
                    open_face: self.bcs.open_faces(mesh),
                });
            }
        }
        self.mu_f = mu_f;
        for (i, patch) in mesh.patches.iter().enumerate() {
            if !self.bcs.flux_fixed(i) {
                for f in patch.faces() {
                    let k = f - mesh.n_internal;
                    self.p.boundary[k] = self.bcs.fixed_pressure[k]
                        - self.boundary_density(k) * self.g_rgh.dot(&mesh.face_centre[f]);
                }
            }
        }
        self.update_pressure_boundary(mesh);
    }

    /// Replaces the pressure of a mixture at rest by its discrete hydrostatic
    /// equilibrium: $p_{rgh}$ with $\sum_f a_f\,[(p_N-p_P) + (\mathbf g\cdot\mathbf x_f)(\rho_N-\rho_P)] = 0$
    /// in every cell (the balanced face forces of a fluid at rest, with unit
    /// coefficients), one solve with the pressure's solver. Where the interface is a
    /// mesh plane every face force then vanishes exactly; elsewhere it is their least
    /// squares. Used before the first step of a free-surface flow with resolved
    /// particles: the flow's first pressure solve recovers the equilibrium from any
    /// start, but not inside the forced cells, whose rows carry the forcing's tiny
    /// $(V/a_P)$, and the mismatch at their boundary seeded spurious currents that the
    /// viscosity takes a second to damp (a sphere held across a water/air interface,
    /// 8 cells per diameter: 9e-5 m/s in the air from a start at p = 0). Collective.
    pub fn settle_hydrostatic(&mut self, mesh: &Mesh) -> Result<(), FlowError> {
        if self.mixture.is_none() || self.g_rgh == Vec3::zeros() {
            return Ok(());
        }
        let mut unit: Vec<f64> = vec![1.0; mesh.n_faces()];
        for (i, patch) in mesh.patches.iter().enumerate() {
            if self.bcs.flux_fixed(i) {
                for f in patch.faces() {
                    unit[f] = 0.0;
                }
            }
        }
        let body = self.body_face_forces(mesh);
        let m = fvm::laplacian(mesh, &self.geom, &unit, &self.p);
        self.p_asm.assemble(mesh, &m)?;
        let flux: Vec<f64> = body.iter().zip(&unit).map(|(b, u)| b * u).collect();
        let div = fvc::div(mesh, &flux);
        let mut rhs: Vec<f64> = (0..mesh.n_owned)
            .map(|c| m.source[c] - div[c] * mesh.cell_volume[c])
            .collect();
        if !self.bcs.pressure_fixed {
            let mean = mesh.sum(rhs.iter().sum()) / mesh.n_global as f64;
            for r in rhs.iter_mut() {
                *r -= mean;
            }
        }
        self.p_ksp.set_reuse_preconditioner(false)?;
        self.b.copy_from_local(&rhs)?;
        self.x.copy_from_local(&self.p.values[..mesh.n_owned])?;
        self.p_ksp
            .solve(&self.b, &mut self.x)
            .map_err(|e| FlowError::Solver {
                stage: "initial hydrostatic pressure".into(),
                source: e,
            })?;
        self.x.copy_to_local(&mut self.p.values[..mesh.n_owned])?;
        self.p.exchange(mesh);
        self.update_pressure_boundary(mesh);
        // The flow's own matrix is assembled, and its preconditioner set up, at the
        // first step.
        self.p_rebuild = true;
        Ok(())
    }

    /// A velocity scale of the forces the step sees besides gravity [m/s] (surface
    /// tension: the grid-scale capillary wave speed $\Delta x/\Delta t_\sigma$): a fluid held at
    /// rest by them has only rounding errors in its fluxes, measured against this scale
    /// (as against $|\mathbf g|\Delta t$ with gravity).
    pub fn set_velocity_floor(&mut self, v: f64) {
        self.velocity_floor = v;
    }

    /// Sets the surface-tension face force of the coming step (per unit $(V/a_P)_f$, as
    /// [`crate::interface::curvature::face_force`] gives it); needs a mixture.
    pub fn set_surface_force(&mut self, force: Vec<f64>) {
        if let Some(m) = self.mixture.as_mut() {
            m.surface_force = Some(force);
        }
    }

    /// The body part of the face force per unit $(V/a_P)_f$ of a mixture,
    /// $-(\mathbf g\cdot\mathbf x_f)(\rho_N-\rho_P)a_f + F^{st}_f$, zero on fixed-flux
    /// patches: fixed within a step (the mixture and the curvature change between steps
    /// only), so computed once per step.
    fn body_face_forces(&self, mesh: &Mesh) -> Vec<f64> {
        let mx = self.mixture.as_ref().expect("face forces need a mixture");
        let mut out = vec![0.0; mesh.n_faces()];
        for (f, v) in out.iter_mut().enumerate() {
            if f >= mesh.n_internal && !mx.open_face[f - mesh.n_internal] {
                continue;
            }
            let p = mesh.owner[f];
            let rho_n = if f < mesh.n_internal {
                mx.rho[mesh.neighbour[f]]
            } else {
                mx.rho_boundary[f - mesh.n_internal]
            };
            *v = -self.g_rgh.dot(&mesh.face_centre[f])
                * (rho_n - mx.rho[p])
                * self.geom.delta_coeff_area[f];
            if let Some(st) = &mx.surface_force {
                *v += st[f];
            }
        }
        out
    }

    /// The whole face force per unit $(V/a_P)_f$ of a mixture: `body` (from
    /// [`Flow::body_face_forces`]) $- (p_N - p_P)a_f$, plus the pressure's non-orthogonal
    /// part with `grad_p`; zero on fixed-flux patches.
    fn face_forces(&self, mesh: &Mesh, body: &[f64], grad_p: Option<&[Vec3]>) -> Vec<f64> {
        let mx = self.mixture.as_ref().expect("face forces need a mixture");
        let mut out = body.to_vec();
        for (f, v) in out.iter_mut().enumerate() {
            if f >= mesh.n_internal && !mx.open_face[f - mesh.n_internal] {
                continue;
            }
            let p = mesh.owner[f];
            let p_n = if f < mesh.n_internal {
                self.p.values[mesh.neighbour[f]]
            } else {
                self.p.boundary[f - mesh.n_internal]
            };
            *v -= (p_n - self.p.values[p]) * self.geom.delta_coeff_area[f];
            if let Some(g) = grad_p {
                let gf = if f < mesh.n_internal {
                    let w = mesh.weight[f];
                    w * g[p] + (1.0 - w) * g[mesh.neighbour[f]]
                } else {
                    g[p]
                };
                *v -= self.geom.correction[f].dot(&gf);
            }
        }
        out
    }

    /// Without a momentum predictor the PISO correctors meet the viscous coupling
    /// between cells only through H(u), one Jacobi sweep each (residual factor
    /// d / (1 + d) with the diffusion number d = dt sum_f mu_f a_f / (rho V)): where d
    /// exceeds 1 the viscous transients lag (the Hysing bubble at density ratio 1000 rose
    /// 3 % slow at h = 1/80). Warns once, naming the cell; runs at the first step and
    /// when the step grows (collective).
    fn warn_diffusion_number(&mut self, mesh: &Mesh, dt: f64) {
        self.diffusion_checked_dt = dt;
        let mut sum = vec![0.0; mesh.n_owned];
        for f in 0..mesh.n_faces() {
            let a = self.mu_f[f] * self.geom.delta_coeff_area[f];
            if mesh.owner[f] < mesh.n_owned {
                sum[mesh.owner[f]] += a;
            }
            if f < mesh.n_internal && mesh.neighbour[f] < mesh.n_owned {
                sum[mesh.neighbour[f]] += a;
            }
        }
        let (worst, d) = sum
            .iter()
            .enumerate()
            .map(|(c, a)| (c, a * dt / (self.density(c) * mesh.cell_volume[c])))
            .fold((0, 0.0f64), |b, x| if x.1 > b.1 { x } else { b });
        let d_max = mesh.max(d);
        if d_max > 1.0 {
            self.diffusion_checked_dt = f64::INFINITY;
            if d == d_max {
                let x = mesh.cell_centre[worst];
                crate::io::progress::eprint(format_args!(
                    "meniscus: warning: step {}: viscous diffusion number dt sum(mu a_f)/(rho V) = \
                     {d_max:.2} in cell {} at ({:.4e}, {:.4e}, {:.4e}); without \
                     flow.momentum_predictor the PISO correctors converge the viscous coupling \
                     only by {:.2} each: set momentum_predictor = true",
                    self.steps + 1,
                    mesh.global_id(worst),
                    x[0],
                    x[1],
                    x[2],
                    d_max / (1.0 + d_max)
                ));
            }
        }
    }

    /// The cell vectors of owned cells whose face-normal components times $|\mathbf S_f|$
    /// are `face` (OpenFOAM's `fvc::reconstruct`): $(\sum_f\mathbf S_f\mathbf S_f^T/|\mathbf S_f|)^{-1}
    /// \sum_f \mathbf S_f\,F_f/|\mathbf S_f|$, exact for a uniform vector.
    pub fn reconstruct(&self, mesh: &Mesh, face: &[f64]) -> Vec<Vec3> {
        let mx = self
            .mixture
            .as_ref()
            .expect("reconstruction needs a mixture");
        let mut sum = vec![Vec3::zeros(); mesh.n_owned];
        for (f, &v) in face.iter().enumerate() {
            if v == 0.0 {
                continue;
            }
            let s = mesh.face_area[f];
            let contribution = s * (v / s.norm());
            if mesh.owner[f] < mesh.n_owned {
                sum[mesh.owner[f]] += contribution;
            }
            if f < mesh.n_internal && mesh.neighbour[f] < mesh.n_owned {
                sum[mesh.neighbour[f]] += contribution;
            }
        }
        sum.iter()
            .zip(&mx.reconstruct)
            .map(|(b, m)| m * b)
            .collect()
    }

    /// The part of gravity carried by the pressure ($p_{rgh}$), so that
    /// $\nabla p = \nabla p_{rgh} + \rho\,\mathbf g_{rgh}$.
    pub fn gravity_in_pressure(&self) -> Vec3 {
        self.g_rgh
    }

    /// The pressure $p = p_{rgh} + \rho\mathbf g\cdot\mathbf x$ of the owned cells [Pa].
    pub fn pressure(&self, mesh: &Mesh) -> Vec<f64> {
        let mut p = self.pressure_field(mesh).values;
        p.truncate(mesh.n_owned);
        p
    }

    /// The pressure $p$ as a field: local cells and boundary faces [Pa].
    pub fn pressure_field(&self, mesh: &Mesh) -> ScalarField {
        let mut p = self.p.clone();
        for (c, v) in p.values.iter_mut().enumerate() {
            *v += self.density(c) * self.g_rgh.dot(&mesh.cell_centre[c]);
        }
        for (k, v) in p.boundary.iter_mut().enumerate() {
            *v += self.boundary_density(k) * self.g_rgh.dot(&mesh.face_centre[mesh.n_internal + k]);
        }
        p
    }

    /// Advances by `dt` (collective).
    pub fn step(
        &mut self,
        mesh: &Mesh,
        dt: f64,
        timers: &mut Timers,
    ) -> Result<StepReport, FlowError> {
        let mut report = StepReport {
            courant: self.courant(mesh, dt),
            ..Default::default()
        };
        let first = self.u_old2.is_none();
        if !self.settings.momentum_predictor && dt > self.diffusion_checked_dt {
            self.warn_diffusion_number(mesh, dt);
        }
        let (a0, a1, a2) = ddt_coefficients(self.settings.time_scheme, first);
        self.u_old.clone_from(&self.u.values);
        self.phi_old.clone_from(&self.phi);
        let comp_bcs = self.bcs.component_conditions();

        let mut previous = self.u.values.clone();
        let body = self.mixture.is_some().then(|| self.body_face_forces(mesh));
        for outer in 0..self.settings.outer_correctors {
            // --- momentum matrix (one for the three components) ---
            let (m, sources) = {
                let _t = timers.scope("momentum assembly");
                self.momentum_matrix(mesh, dt, (a0, a1, a2), &comp_bcs, outer > 0)
            };
            if self.settings.momentum_predictor {
                {
                    // (Without a predictor PETSc never sees the momentum matrix.)
                    let _t = timers.scope("momentum assembly");
                    self.u_asm.assemble(mesh, &m)?;
                }
                // -grad p_rgh, or with a mixture the reconstructed face forces (buoyancy
                // and pressure, as the correctors balance them).
                let force: Vec<Vec3> = if let Some(body) = &body {
                    self.reconstruct(mesh, &self.face_forces(mesh, body, None))
                } else {
                    self.lsq_p.grad(mesh, &self.p).iter().map(|g| -g).collect()
                };
                let t0 = std::time::Instant::now();
                for k in 0..3 {
                    let rhs: Vec<f64> = (0..mesh.n_owned)
                        .map(|c| sources[k][c] + force[c][k] * mesh.cell_volume[c])
                        .collect();
                    self.b.copy_from_local(&rhs)?;
                    let comp: Vec<f64> =
                        self.u.values[..mesh.n_owned].iter().map(|v| v[k]).collect();
                    self.x.copy_from_local(&comp)?;
                    let stats =
                        self.u_ksp
                            .solve(&self.b, &mut self.x)
                            .map_err(|e| FlowError::Solver {
                                stage: format!(
                                    "step {}: momentum predictor U{}",
                                    self.steps + 1,
                                    ["x", "y", "z"][k]
                                ),
                                source: e,
                            })?;
                    report.u_iterations += stats.iterations;
                    let mut out = vec![0.0; mesh.n_owned];
                    self.x.copy_to_local(&mut out)?;
                    for c in 0..mesh.n_owned {
                        self.u.values[c][k] = out[c];
                    }
                }
                let dt_u = t0.elapsed();
                timers.add("momentum solve", dt_u);
                report.u_solve_s += dt_u.as_secs_f64();
                self.u.exchange(mesh);
                self.bcs
                    .update_velocity(mesh, &self.u.values, &mut self.u.boundary);
            }

            // --- pressure correctors ---
            let r_au: Vec<f64> = {
                let mut r: Vec<f64> = (0..mesh.n_local())
                    .map(|c| {
                        if c < mesh.n_owned {
                            mesh.cell_volume[c] / m.diag[c]
                        } else {
                            0.0
                        }
                    })
                    .collect();
                mesh.exchange(&mut r, 1);
                r
            };
            let mut r_au_f: Vec<f64> = (0..mesh.n_faces())
                .map(|f| {
                    if f < mesh.n_internal {
                        let w = mesh.weight[f];
                        w * r_au[mesh.owner[f]] + (1.0 - w) * r_au[mesh.neighbour[f]]
                    } else {
                        r_au[mesh.owner[f]]
                    }
                })
                .collect();
            // Fixed-flux patches carry no pressure flux.
            for (i, patch) in mesh.patches.iter().enumerate() {
                if self.bcs.flux_fixed(i) {
                    for f in patch.faces() {
                        r_au_f[f] = 0.0;
                    }
                }
            }
            // The pressure matrix changes little from step to step: keep its AMG
            // hierarchy until the iteration count grows by half (then rebuild).
            self.p_fresh = self.p_rebuild || self.p_setup_iterations.is_none();
            self.p_ksp.set_reuse_preconditioner(!self.p_fresh)?;
            self.p_rebuild = false;
            let p_matrix = {
                let _t = timers.scope("pressure assembly");
                let pm = fvm::laplacian(mesh, &self.geom, &r_au_f, &self.p);
                self.p_asm.assemble(mesh, &pm)?;
                pm
            };
            // Absolute floor of the pressure residual [m³/s]: 1e-14 of the flux that a
            // velocity scale (the largest |u|, or what gravity gives in a step) carries
            // through all the faces. A fluid at rest (gravity in p_rgh) leaves a
            // right-hand side of rounding errors that no relative tolerance can reduce.
            let p_atol = {
                let u_max = mesh.max(
                    self.u.values[..mesh.n_owned]
                        .iter()
                        .map(|u| u.norm())
                        .fold(0.0, f64::max),
                );
                let u_ref = u_max
                    .max(Vec3::from(self.settings.gravity).norm() * dt)
                    .max(self.velocity_floor);
                self.flux_scale = u_ref * self.face_area_sum;
                self.p_tolerances.1.max(1e-14 * self.flux_scale)
            };
            for corr in 0..self.settings.correctors {
                let _t = timers.scope("pressure corrector");
                self.p_final = corr + 1 == self.settings.correctors;
                let rtol = match self.settings.pressure_relative_tolerance {
                    Some(rel) if !self.p_final => rel,
                    _ => self.p_tolerances.0,
                };
                self.p_ksp.set_tolerances(rtol, p_atol)?;
                self.correct(
                    mesh,
                    dt,
                    (a1, a2),
                    &m,
                    &sources,
                    &r_au,
                    &r_au_f,
                    &p_matrix,
                    body.as_deref(),
                    &mut report,
                )?;
            }
            report.outer_iterations = outer + 1;
            if self.settings.outer_tolerance > 0.0 {
                let (mut change, mut scale) = (0.0f64, 0.0f64);
                for (a, b) in self.u.values[..mesh.n_owned].iter().zip(&previous) {
                    change = change.max((a - b).amax());
                    scale = scale.max(a.amax());
                }
                let rel = mesh.max(change) / mesh.max(scale).max(f64::MIN_POSITIVE);
                if rel < self.settings.outer_tolerance {
                    break;
                }
                previous.clone_from(&self.u.values);
            }
        }
        report.continuity = self.continuity_error(mesh);
        if let Some(old2) = self.u_old2.as_mut() {
            old2.clone_from(&self.u_old);
        } else {
            self.u_old2 = Some(self.u_old.clone());
        }
        if let Some(old2) = self.phi_old2.as_mut() {
            old2.clone_from(&self.phi_old);
        } else {
            self.phi_old2 = Some(self.phi_old.clone());
        }
        self.check_finite(mesh, "end of step")?;
        self.steps += 1;
        self.continuity = (report.continuity, "flow");
        let st = &mut self.stats;
        st.max_courant = st.max_courant.max(report.courant);
        st.u_iterations += report.u_iterations as i64;
        st.p_iterations += report.p_iterations as i64;
        st.p_solves += report.p_solves;
        st.p_solve_s += report.p_solve_s;
        st.u_solve_s += report.u_solve_s;
        Ok(report)
    }

    /// The momentum matrix and, per component, its right-hand side without the
    /// pressure gradient.
    fn momentum_matrix(
        &self,
        mesh: &Mesh,
        dt: f64,
        (a0, a1, a2): (f64, f64, f64),
        comp_bcs: &[BoundaryCondition],
        iterate: bool,
    ) -> (FvMatrix, [Vec<f64>; 3]) {
        // Interior coefficients (the boundary coefficients follow, for all components).
        let mut m = fvm::laplacian(
            mesh,
            &self.geom,
            &self.mu_f,
            &self.u.component(0, comp_bcs.to_vec()),
        );
        m.source.iter_mut().for_each(|x| *x = 0.0);
        let mass_flux: std::borrow::Cow<[f64]> = match &self.mixture {
            Some(mx) => std::borrow::Cow::Borrowed(&mx.mass_flux),
            None => std::borrow::Cow::Owned(self.phi.iter().map(|f| self.rho * f).collect()),
        };
        convection::add_interior(mesh, &mass_flux, self.settings.convection, &mut m);
        let old2 = self.u_old2.as_ref().unwrap_or(&self.u_old);
        let rho_old = |c: usize| self.mixture.as_ref().map_or(self.rho, |m| m.rho_old[c]);
        let mut sources: [Vec<f64>; 3] = Default::default();
        for (k, src) in sources.iter_mut().enumerate() {
            *src = (0..mesh.n_owned)
                .map(|c| {
                    let v = mesh.cell_volume[c];
                    rho_old(c) * v / dt * (a1 * self.u_old[c][k] + a2 * old2[c][k])
                        + self.density(c) * self.g_body[k] * v
                })
                .collect();
        }
        // Boundary faces: diffusion to a known face velocity, convection of the face
        // value (inflow, Dirichlet) or of the cell value (outflow through an outlet).
        // A slip plane: the fixed value u_b is the tangential part of the cell's velocity,
        // with a_f on the (shared) diagonal, so the normal part is damped implicitly. The
        // tangential part must carry no shear: lagged to u^n it would make the plane an
        // extra inertia (rho V / dt + mu a_f)(u^{n+1} - u^n) that slowed every viscous
        // transient by 1 + 2 nu dt / h^2 per plane (a one-cell slab's two planes: the
        // Hysing bubble rose 8 % slow at h = 1/40, slower with refinement). Extrapolated,
        // 2u^n - u^{n-1}, the residual shear is mu a_f dt^2 du/dt^2, and the lag's
        // recurrence keeps its roots at 1 and r / (1 + r) (r = mu a_f dt / (rho V)):
        // stable at any step. From PIMPLE's second outer pass on (`iterate`) the current
        // iterate stands in for the extrapolation, so that converged outer iterations
        // leave no shear at all.
        for ((patch, bc), v) in mesh.patches.iter().zip(comp_bcs).zip(&self.bcs.velocity) {
            let fixed = matches!(bc, BoundaryCondition::FixedValue);
            let slip = *v == boundary::VelocityBc::Slip;
            for f in patch.faces() {
                let (c, mut ub, flx) = (
                    mesh.owner[f],
                    self.u.boundary[f - mesh.n_internal],
                    mass_flux[f],
                );
                if slip {
                    let n = mesh.face_area[f].normalize();
                    let u = if iterate {
                        self.u.values[c]
                    } else {
                        2.0 * self.u_old[c] - old2[c]
                    };
                    ub = u - u.dot(&n) * n;
                }
                if fixed {
                    // (fvm::laplacian put a on the diagonal already.)
                    let a = self.mu_f[f] * self.geom.delta_coeff_area[f];
                    for k in 0..3 {
                        sources[k][c] += a * ub[k];
                    }
                }
                if !fixed && flx >= 0.0 {
                    m.diag[c] += flx;
                } else {
                    for k in 0..3 {
                        sources[k][c] -= flx * ub[k];
                    }
                }
            }
        }
        // Variable viscosity: the stress is mu (grad u + grad u^T); the second part,
        // div(mu grad u^T) (zero for a constant mu, div u = 0), explicit from the last
        // velocity gradients as interFoam's fvc::div(muEff dev2(T(grad U))), over the
        // interior faces (at a wall or slip plane grad u^T . n vanishes with u.n = 0).
        let transpose = self.mixture.is_some();
        if self.needs_velocity_gradient || transpose {
            let grads: Vec<Vec<Vec3>> = (0..3)
                .map(|k| self.lsq.grad(mesh, &self.u.component(k, comp_bcs.to_vec())))
                .collect();
            if transpose {
                for f in 0..mesh.n_internal {
                    let (p, q, w) = (mesh.owner[f], mesh.neighbour[f], mesh.weight[f]);
                    let s = mesh.face_area[f];
                    // (grad u^T . S)_k = sum_i S_i du_i/dx_k at the face.
                    let t: Vec3 = (0..3)
                        .map(|i| s[i] * (w * grads[i][p] + (1.0 - w) * grads[i][q]))
                        .sum();
                    let flux = self.mu_f[f] * t;
                    for k in 0..3 {
                        if p < mesh.n_owned {
                            sources[k][p] += flux[k];
                        }
                        if q < mesh.n_owned {
                            sources[k][q] -= flux[k];
                        }
                    }
                }
            }
            if self.needs_velocity_gradient {
                for (k, g) in grads.iter().enumerate() {
                    let mut comp = self.u.component(k, comp_bcs.to_vec());
                    if self.settings.convection == ConvectionScheme::LinearUpwind {
                        let corr = convection::linear_upwind_correction(mesh, &mass_flux, g);
                        for c in 0..mesh.n_owned {
                            sources[k][c] += corr[c];
                        }
                    }
                    // No non-orthogonal shear on slip planes (zero shear stress there).
                    for (bc, v) in comp.bcs.iter_mut().zip(&self.bcs.velocity) {
                        if *v == boundary::VelocityBc::Slip {
                            *bc = BoundaryCondition::ZeroGradient;
                        }
                    }
                    let corr = fvc::laplacian_correction(mesh, &self.geom, &self.mu_f, &comp, g);
                    for c in 0..mesh.n_owned {
                        sources[k][c] += corr[c];
                    }
                }
            }
        }
        for c in 0..mesh.n_owned {
            m.diag[c] += a0 * self.density(c) * mesh.cell_volume[c] / dt;
        }
        if let Some(bf) = &self.body_forcing {
            for (j, ((&c, &chi), target)) in
                bf.cells.iter().zip(&bf.chi).zip(&bf.target).enumerate()
            {
                let a = chi * mesh.cell_volume[c];
                m.diag[c] += a;
                for k in 0..3 {
                    sources[k][c] += a * target[k];
                }
                if let Some(range) = bf.stencil_start.get(j..j + 2) {
                    for s in range[0]..range[1] {
                        let f = bf.stencil_face[s];
                        if mesh.owner[f] == c {
                            m.upper[f] -= a * bf.stencil_coeff[s];
                        } else {
                            m.lower[f] -= a * bf.stencil_coeff[s];
                        }
                    }
                }
            }
        }
        (m, sources)
    }

    /// One PISO corrector: pressure equation, conservative flux, velocity.
    #[allow(clippy::too_many_arguments)]
    fn correct(
        &mut self,
        mesh: &Mesh,
        dt: f64,
        (a1, a2): (f64, f64),
        m: &FvMatrix,
        sources: &[Vec<f64>; 3],
        r_au: &[f64],
        r_au_f: &[f64],
        p_matrix: &FvMatrix,
        body: Option<&[f64]>,
        report: &mut StepReport,
    ) -> Result<(), FlowError> {
        // H/a_P per component.
        let mut hbya = vec![Vec3::zeros(); mesh.n_local()];
        for k in 0..3 {
            let comp: Vec<f64> = self.u.values.iter().map(|v| v[k]).collect();
            let mut h = sources[k].clone();
            for f in 0..mesh.n_internal {
                let (p, q) = (mesh.owner[f], mesh.neighbour[f]);
                if p < mesh.n_owned {
                    h[p] -= m.upper[f] * comp[q];
                }
                if q < mesh.n_owned {
                    h[q] -= m.lower[f] * comp[p];
                }
            }
            for c in 0..mesh.n_owned {
                hbya[c][k] = h[c] / m.diag[c];
            }
        }
        mesh.exchange(flatten_mut(&mut hbya), 3);

        // phiHbyA with the Rhie–Chow time correction (OpenFOAM's ddtCorr).
        let old2 = self.u_old2.as_ref().unwrap_or(&self.u_old);
        let phi_old2 = self.phi_old2.as_ref().unwrap_or(&self.phi_old);
        let mut phi_star = vec![0.0; mesh.n_faces()];
        for f in 0..mesh.n_internal {
            let (p, q, w) = (mesh.owner[f], mesh.neighbour[f], mesh.weight[f]);
            let s = mesh.face_area[f];
            let interp = |v: &[Vec3]| (w * v[p] + (1.0 - w) * v[q]).dot(&s);
            let d1 = self.phi_old[f] - interp(&self.u_old);
            let d2 = phi_old2[f] - interp(old2);
            let coupling = 1.0 - (d1.abs() / (self.phi_old[f].abs() + 1e-300)).min(1.0);
            let rho_r_au = match &self.mixture {
                Some(mx) => w * mx.rho[p] * r_au[p] + (1.0 - w) * mx.rho[q] * r_au[q],
                None => self.rho * r_au_f[f],
            };
            phi_star[f] = interp(&hbya) + coupling * rho_r_au / dt * (a1 * d1 + a2 * d2);
        }
        if let Some(skew) = &self.skew {
            // Gradient correction from the point on PN to the face centroid.
            let mut hb = VectorField::new("HbyA", mesh);
            hb.values.clone_from(&hbya);
            hb.boundary.clone_from(&self.u.boundary);
            let comp_bcs = self.bcs.component_conditions();
            for k in 0..3 {
                let g = self.lsq.grad(mesh, &hb.component(k, comp_bcs.clone()));
                for f in 0..mesh.n_internal {
                    let w = mesh.weight[f];
                    let gf = w * g[mesh.owner[f]] + (1.0 - w) * g[mesh.neighbour[f]];
                    phi_star[f] += gf.dot(&skew[f]) * mesh.face_area[f][k];
                }
            }
        }
        for (i, patch) in mesh.patches.iter().enumerate() {
            for f in patch.faces() {
                phi_star[f] = if self.bcs.flux_fixed(i) {
                    self.u.boundary[f - mesh.n_internal].dot(&mesh.face_area[f])
                } else {
                    hbya[mesh.owner[f]].dot(&mesh.face_area[f])
                };
            }
        }
        if let Some(body) = body {
            // The buoyancy and surface-tension flux (-(g.x_f) snGrad(rho) + sigma kappa
            // snGrad(alpha)) |S_f| (V/a_P)_f.
            for (f, b) in body.iter().enumerate() {
                phi_star[f] += r_au_f[f] * b;
            }
        }

        // Pressure equation: -div(rAU grad p) = -div(phi*) + s.
        let mut rhs0 = p_matrix.source.clone();
        let div_star = fvc::div(mesh, &phi_star);
        for c in 0..mesh.n_owned {
            rhs0[c] += (-div_star[c] + self.divergence_source[c]) * mesh.cell_volume[c];
        }
        let mut grad_p = Vec::new();
        for k in 0..=self.settings.non_orthogonal_correctors {
            let mut rhs = rhs0.clone();
            if k > 0 {
                grad_p = self.lsq_p.grad(mesh, &self.p);
                let corr = fvc::laplacian_correction(mesh, &self.geom, r_au_f, &self.p, &grad_p);
                for c in 0..mesh.n_owned {
                    rhs[c] += corr[c];
                }
            }
            if !self.bcs.pressure_fixed {
                // The compatible part only: remove the mean (closed domain).
                let mean = mesh.sum(rhs.iter().sum()) / mesh.n_global as f64;
                for r in rhs.iter_mut() {
                    *r -= mean;
                }
            }
            self.b.copy_from_local(&rhs)?;
            self.x.copy_from_local(&self.p.values[..mesh.n_owned])?;
            let t0 = std::time::Instant::now();
            // BoomerAMG can turn indefinite in round-off (a fluid at rest leaves a
            // right-hand side of rounding errors): smoothed aggregation takes over.
            let (stats, failed) = self
                .p_ksp
                .solve_or_switch_pc(&self.b, &mut self.x, "gamg")
                .map_err(|e| FlowError::Solver {
                    stage: format!("step {}: pressure", self.steps + 1),
                    source: e,
                })?;
            if let Some(failed) = failed {
                crate::log0!(
                    mesh.rank(),
                    "meniscus: step {}: pressure: {failed}; switched to gamg for the rest of \
                     the run (choose with -p_pc_type)",
                    self.steps + 1
                );
                self.p_fresh = true;
            }
            let el = t0.elapsed();
            report.p_solve_s += el.as_secs_f64();
            report.p_iterations += stats.iterations;
            report.p_solves += 1;
            // Compare final-corrector solves only (non-final ones may be looser).
            if !self.p_final {
            } else if self.p_fresh {
                self.p_setup_iterations = Some(stats.iterations);
                self.p_fresh = false;
            } else if let Some(its0) = self.p_setup_iterations {
                if 2 * stats.iterations > 3 * its0 + 4 {
                    self.p_rebuild = true;
                }
            }
            self.x.copy_to_local(&mut self.p.values[..mesh.n_owned])?;
            self.p.exchange(mesh);
            self.update_pressure_boundary(mesh);
        }
        // Conservative flux: phi = phi* - rAU_f (grad p)_f . S with the same explicit part
        // as the last pressure solve, so that div(phi) = s to the solver's tolerance.
        for f in 0..mesh.n_faces() {
            let p = mesh.owner[f];
            let a = r_au_f[f] * self.geom.delta_coeff_area[f];
            let mut flux = if f < mesh.n_internal {
                a * (self.p.values[mesh.neighbour[f]] - self.p.values[p])
            } else {
                a * (self.p.boundary[f - mesh.n_internal] - self.p.values[p])
            };
            if self.settings.non_orthogonal_correctors > 0 && r_au_f[f] != 0.0 {
                let g = if f < mesh.n_internal {
                    let w = mesh.weight[f];
                    w * grad_p[p] + (1.0 - w) * grad_p[mesh.neighbour[f]]
                } else {
                    grad_p[p]
                };
                flux += r_au_f[f] * self.geom.correction[f].dot(&g);
            }
            self.phi[f] = phi_star[f] - flux;
        }

        // Cell velocity: -grad p, or with a mixture the reconstructed face forces.
        if let Some(body) = body {
            let non_orthogonal = self.settings.non_orthogonal_correctors > 0;
            let forces = self.face_forces(mesh, body, non_orthogonal.then_some(&grad_p[..]));
            let force = self.reconstruct(mesh, &forces);
            for c in 0..mesh.n_owned {
                self.u.values[c] = hbya[c] + r_au[c] * force[c];
            }
        } else {
            let gp = self.lsq_p.grad(mesh, &self.p);
            for c in 0..mesh.n_owned {
                self.u.values[c] = hbya[c] - r_au[c] * gp[c];
            }
        }
        self.u.exchange(mesh);
        self.bcs
            .update_velocity(mesh, &self.u.values, &mut self.u.boundary);
        Ok(())
    }

    /// $\sum_P|\sum_f\pm\phi_f - s_PV_P| / \sum_f|\phi_f|$ over all ranks.
    pub fn continuity_error(&self, mesh: &Mesh) -> f64 {
        let div = fvc::div(mesh, &self.phi);
        let num: f64 = (0..mesh.n_owned)
            .map(|c| ((div[c] - self.divergence_source[c]) * mesh.cell_volume[c]).abs())
            .sum();
        let den: f64 = (0..mesh.n_faces())
            .filter(|&f| mesh.owner[f] < mesh.n_owned)
            .map(|f| self.phi[f].abs())
            .sum();
        // Against at least the flux of the last step's velocity scale (the largest
        // |u|, or what gravity gives in a step) through every face times 1e-3: in a fluid
        // at rest both sums are rounding errors and their ratio means nothing.
        let (num, den) = (mesh.sum(num), mesh.sum(den).max(1e-3 * self.flux_scale));
        if den > 0.0 {
            num / den
        } else {
            num
        }
    }

    /// The owned cell with the largest $|\nabla\cdot\phi - s|V$ over all ranks. Collective.
    pub fn worst_divergence(&self, mesh: &Mesh) -> CellRef {
        let div = fvc::div(mesh, &self.phi);
        let mut best = (-1.0, 0usize);
        for c in 0..mesh.n_owned {
            let e = ((div[c] - self.divergence_source[c]) * mesh.cell_volume[c]).abs();
            if e > best.0 {
                best = (e, c);
            }
        }
        let worst = mesh.max(best.0);
        // The holder with the largest global id reports (ids travel as floats, exact
        // below 2^53).
        let mine = if best.0 == worst && mesh.n_owned > 0 {
            mesh.global_id(best.1) as f64
        } else {
            -1.0
        };
        let id = mesh.max(mine);
        CellRef::shared(mesh, (mine == id && mesh.n_owned > 0).then_some(best.1))
    }

    /// Time steps taken.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Records the continuity error of a flux that a later stage of the step made (the
    /// coupling correction), for the step's check.
    pub fn set_continuity(&mut self, continuity: f64, stage: &'static str) {
        self.continuity = (continuity, stage);
    }

    /// Largest $|\mathbf u_P|$ over all ranks [m/s].
    pub fn max_speed(&self, mesh: &Mesh) -> f64 {
        mesh.max(
            self.u.values[..mesh.n_owned]
                .iter()
                .map(|u| u.norm())
                .fold(0.0, f64::max),
        )
    }

    /// The fields a step changes, for the last good state.
    pub fn snapshot(&self, into: &mut FlowSnapshot) {
        into.u.clone_from(&self.u.values);
        into.p.clone_from(&self.p.values);
        into.phi.clone_from(&self.phi);
    }

    /// Puts back a [`Flow::snapshot`] (the boundary values follow the cells).
    pub fn restore(&mut self, mesh: &Mesh, from: &FlowSnapshot) {
        self.u.values.clone_from(&from.u);
        self.p.values.clone_from(&from.p);
        self.phi.clone_from(&from.phi);
        let mut boundary = std::mem::take(&mut self.u.boundary);
        self.bcs
            .update_velocity(mesh, &self.u.values, &mut boundary);
        self.u.boundary = boundary;
        self.update_pressure_boundary(mesh);
    }
}

/// The flow's part of the last good state.
#[derive(Debug, Clone, Default)]
pub struct FlowSnapshot {
    u: Vec<Vec3>,
    p: Vec<f64>,
    phi: Vec<f64>,
}

impl Effect for Flow {
    fn name(&self) -> &'static str {
        "flow"
    }

    /// The Courant limit of an adaptive step: the step that would have given
    /// `max_courant` with the last face flux.
    fn dt_limit(&self, mesh: Option<&Mesh>, last_dt: f64) -> Option<DtLimit> {
        let co_max = self.settings.max_courant?;
        let co = self.courant(mesh?, last_dt);
        Some(DtLimit {
            dt: if co > 0.0 {
                last_dt * co_max / co
            } else {
                f64::INFINITY
            },
            name: "courant",
        })
    }

    /// The continuity error of the step's final flux against `flow.max_continuity_error`.
    fn check(&mut self, mesh: Option<&Mesh>, at: &StepInfo) -> Result<(), Violation> {
        let (value, stage) = self.continuity;
        self.stats.max_continuity = self.stats.max_continuity.max(value);
        let limit = self.settings.max_continuity_error;
        match mesh {
            Some(mesh) if value > limit => Err(Violation {
                step: at.step,
                time: at.time,
                stage,
                constraint: "continuity error",
                value,
                limit,
                location: Location::Cell(self.worst_divergence(mesh)),
            }),
            _ => Ok(()),
        }
    }

    fn metrics(&self, mesh: Option<&Mesh>, t: f64, m: &mut Metrics) {
        let Some(mesh) = mesh else { return };
        let st = &self.stats;
        let steps = self.steps.max(1) as f64;
        m.insert("max_continuity_error".into(), st.max_continuity);
        m.insert("kinetic_energy".into(), self.kinetic_energy(mesh));
        m.insert("max_velocity".into(), self.max_speed(mesh));
        m.insert(
            "u_iterations_per_step".into(),
            st.u_iterations as f64 / steps,
        );
        m.insert(
            "p_iterations_per_solve".into(),
            st.p_iterations as f64 / st.p_solves.max(1) as f64,
        );
        m.insert("p_solve_s".into(), st.p_solve_s);
        m.insert("u_solve_s".into(), st.u_solve_s);
        if let Some(e) = self.velocity_error(mesh, t) {
            m.insert("velocity_l2_error".into(), e);
        }
        if let Some(e) = self.kinetic_energy_error(mesh, t) {
            m.insert("kinetic_energy_error".into(), e);
        }
    }

    fn output(&self, mesh: &Mesh, fields: &mut OutputFields) {
        fields.scalar("p", self.pressure(mesh));
        if self.mixture.is_some() {
            fields.scalar("p_rgh", self.p.owned(mesh).to_vec());
        }
        fields.vector("U", self.u.values[..mesh.n_owned].to_vec());
    }
}

/// $(\sum_f\mathbf S_f\mathbf S_f^T/|\mathbf S_f|)^{-1}$ of every owned cell.
fn reconstruction_operator(mesh: &Mesh) -> Vec<nalgebra::Matrix3<f64>> {
    let mut m = vec![nalgebra::Matrix3::zeros(); mesh.n_owned];
    for f in 0..mesh.n_faces() {
        let s = mesh.face_area[f];
        let t = s * s.transpose() / s.norm();
        if mesh.owner[f] < mesh.n_owned {
            m[mesh.owner[f]] += t;
        }
        if f < mesh.n_internal && mesh.neighbour[f] < mesh.n_owned {
            m[mesh.neighbour[f]] += t;
        }
    }
    m.into_iter()
        .map(|a| a.try_inverse().unwrap_or_else(nalgebra::Matrix3::zeros))
        .collect()
}

/// Face flux of a cell velocity field: linear interpolation, boundary values.
pub fn face_flux(mesh: &Mesh, u: &VectorField) -> Vec<f64> {
    (0..mesh.n_faces())
        .map(|f| {
            let v = if f < mesh.n_internal {
                let w = mesh.weight[f];
                w * u.values[mesh.owner[f]] + (1.0 - w) * u.values[mesh.neighbour[f]]
            } else {
                u.boundary[f - mesh.n_internal]
            };
            v.dot(&mesh.face_area[f])
        })
        .collect()
}

/// Splits gravity into the part carried by $p_{rgh}$ and the part along the periodic
/// translations (Gram–Schmidt over `mesh.periodic_pairs`), which stays a body force: a
/// periodic pressure has no mean gradient, so gravity there drives the flow (Zick &
/// Homsy's array). Without periodic pairs all of it goes into the pressure.
pub fn split_gravity(mesh: &Mesh, g: Vec3) -> (Vec3, Vec3) {
    let mut basis: Vec<Vec3> = Vec::new();
    for t in mesh.periodic_pairs.iter().map(|p| p.translation) {
        let mut e = t;
        for b in &basis {
            e -= e.dot(b) * b;
        }
        if e.norm() > 1e-12 * t.norm() {
            basis.push(e.normalize());
        }
    }
    let along: Vec3 = basis.iter().map(|e| g.dot(e) * e).sum();
    (g - along, along)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::session::test_session;

    /// A liquid at rest under gravity in a closed box, started from zero pressure, stays
    /// at rest: p_rgh becomes uniform (before p_rgh, zero-gradient wall values of p left
    /// ρg/2 unbalanced in every wall cell, a spurious velocity of ~Δt g/2).
    #[test]
    fn liquid_at_rest_under_gravity_stays_at_rest() {
        rest_case("", "meniscus-rest");
    }

    /// The same on a mesh with hanging faces (the central box split once, up to 25 deg
    /// non-orthogonal): with ρg as a cell source this moved at ~5 mm/s; with p_rgh it
    /// must stay at rest to the same bound.
    #[test]
    fn liquid_at_rest_on_a_refined_mesh_stays_at_rest() {
        rest_case(
            "[[mesh.refine]]\nmin = [0.25, 0.25, 0.25]\nmax = [0.75, 0.75, 0.75]\nlevel = 1\n",
            "meniscus-rest-refined",
        );
    }

    fn rest_case(refine: &str, tag: &str) {
        let s = test_session();
        let dir = std::env::temp_dir().join(format!("{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let text = format!(
            "[mesh]\nfile = \"{}\"\nparameters = {{ N = 8 }}\n{refine}[flow]\ndensity = 1000.0\nviscosity = 1e-3\ngravity = [0.0, 0.0, -9.81]\n[time]\nend_time = 0.05\ndt = 0.01\n[boundary.\"*\"]\ntype = \"wall\"\n",
            root.join("meshes/hex_box.geo").display()
        );
        let case = crate::case::Case::from_str(&dir.join("case.toml"), &text).unwrap();
        let mesh = crate::simulation::load_mesh(&case, s.world()).unwrap();
        let mut flow = Flow::new(&mesh, &case).unwrap();
        assert_eq!(
            mesh.n_global > 512,
            !refine.is_empty(),
            "{} cells",
            mesh.n_global
        );
        let mut timers = Timers::default();
        for _ in 0..5 {
            flow.step(&mesh, 0.01, &mut timers).unwrap();
        }
        let umax = mesh.max(
            flow.u.values[..mesh.n_owned]
                .iter()
                .map(|v| v.norm())
                .fold(0.0, f64::max),
        );
        // Δt g / 2 = 0.05 m/s before the fix; solver tolerance now.
        assert!(umax < 1e-5, "max |u| = {umax}");
    }
}
