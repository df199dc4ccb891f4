//! Steady scalar diffusion, $-\nabla\cdot(k\nabla u) = f$, the verification problem of
//! the finite-volume operators and of the PETSc/hypre path every Poisson equation of
//! the solver (pressure, Eq. 1; correction potential, Eq. 42) goes through.
//!
//! Discretisation: cell-centred FV, $\sum_f k\frac{|\mathbf S_f|^2}{\mathbf d\cdot\mathbf S_f}(u_P-u_N)
//! = f_P V_P + \sum_f k\,\mathbf T_f\cdot(\nabla u)_f$ ([`crate::discretisation`]), the
//! explicit non-orthogonal part iterated by deferred correction (`non_orthogonal_correctors`
//! re-solves, each from the previous solution). The matrix is assembled once; only the
//! right-hand side changes between corrections. Solved with KSP, by default CG +
//! BoomerAMG ([`crate::linalg::default_poisson_options`]), options prefix `<field>_`.
//!
//! With an exact solution, the errors are $L_2 = \big(\sum_P (u_P-u(\mathbf C_P))^2V_P/\sum_P V_P\big)^{1/2}$
//! and $L_\infty = \max_P|u_P - u(\mathbf C_P)|$ over all ranks.

use std::time::Instant;

use crate::case::{BoundaryKind, Case, GradientScheme, PoissonProblem, ValueSpec};
use crate::diagnosis::{CellRef, NonFinite};
use crate::discretisation::fv_matrix::Assembler;
use crate::discretisation::{fvc, fvm, FaceGeometry, FvMatrix};
use crate::expr::Expr;
use crate::fields::{BoundaryCondition, ScalarField};
use crate::linalg::{Ksp, LinalgError, PVec};
use crate::mesh::{Mesh, Vec3};
use crate::timers::Timers;

/// Figures of one Poisson solve.
#[derive(Debug, Clone, Default)]
pub struct PoissonReport {
    /// Iterations of the first KSP solve.
    pub iterations: i32,
    /// Iterations of all solves (first plus corrections).
    pub iterations_total: i32,
    /// Number of KSP solves.
    pub solves: usize,
    /// Wall time of the first KSP solve, setup included [s].
    pub first_solve_s: f64,
    /// Wall time of all KSP solves [s].
    pub solve_s: f64,
    /// Relative max-norm change of u made by the last corrector.
    pub correction_change: f64,
    /// Final true residual norm of the last solve (PETSc's norm).
    pub residual_norm: f64,
    /// KSP type in use.
    pub ksp_type: String,
    /// PC type in use.
    pub pc_type: String,
    /// $L_2$ error against the exact solution.
    pub l2_error: Option<f64>,
    /// $L_\infty$ error against the exact solution.
    pub linf_error: Option<f64>,
}

/// The Poisson effect: its field, operators and solver.
pub struct Poisson {
    problem: PoissonProblem,
    geom: FaceGeometry,
    lsq: Option<fvc::LeastSquares>,
    gamma_f: Vec<f64>,
    /// The unknown.
    pub u: ScalarField,
    matrix: FvMatrix,
    /// Owns the matrix the KSP solves with (kept for re-assembly).
    _assembler: Assembler,
    ksp: Ksp,
    b: PVec,
    x: PVec,
}

/// Resolves the case's boundary sections into one condition per mesh patch, and fills
/// the boundary values of `field`. Names the patch or key on error.
pub fn boundary_conditions(
    mesh: &Mesh,
    case: &Case,
    exact: Option<&Expr>,
    field: &mut ScalarField,
) -> Result<(), PoissonError> {
    case.check_boundary_names(mesh)
        .map_err(PoissonError::Input)?;
    let eval = |spec: &ValueSpec, p: &Vec3| -> f64 {
        match spec {
            ValueSpec::Number(v) => *v,
            ValueSpec::Expression(s) if s == "exact" => exact.map_or(f64::NAN, |e| e.eval(p, 0.0)),
            ValueSpec::Expression(s) => Expr::parse(s).map_or(f64::NAN, |e| e.eval(p, 0.0)),
        }
    };
    let mut bcs = Vec::with_capacity(mesh.patches.len());
    for patch in &mesh.patches {
        let bc = case
            .boundary_section(mesh, &patch.name)
            .map_err(PoissonError::Input)?;
        let cond = match bc.kind {
            BoundaryKind::FixedValue => {
                let spec = bc.value.as_ref().ok_or_else(|| {
                    PoissonError::Input(format!(
                        "boundary.{}: fixed_value needs `value`",
                        patch.name
                    ))
                })?;
                for f in patch.faces() {
                    field.boundary[f - mesh.n_internal] = eval(spec, &mesh.face_centre[f]);
                }
                BoundaryCondition::FixedValue
            }
            BoundaryKind::FixedGradient => {
                let spec = bc.gradient.as_ref().ok_or_else(|| {
                    PoissonError::Input(format!(
                        "boundary.{}: fixed_gradient needs `gradient`",
                        patch.name
                    ))
                })?;
                BoundaryCondition::FixedGradient(
                    patch
                        .faces()
                        .map(|f| eval(spec, &mesh.face_centre[f]))
                        .collect(),
                )
            }
            BoundaryKind::ZeroGradient => BoundaryCondition::ZeroGradient,
            other => {
                // Case validation rejects flow kinds in a Poisson case; kept as an error.
                return Err(PoissonError::Input(format!(
                    "boundary.{}: {other:?} is not a condition of a scalar field",
                    patch.name
                )));
            }
        };
        bcs.push(cond);
    }
    field.bcs = bcs;
    if let Some(bad) = field.boundary.iter().position(|v| !v.is_finite()) {
        let f = bad + mesh.n_internal;
        return Err(PoissonError::Input(format!(
            "boundary value of `{}` is not finite at face centre {:?} (patch `{}`)",
            field.name,
            mesh.face_centre[f],
            mesh.patches[mesh.patch_of(f)].name
        )));
    }
    Ok(())
}

impl Poisson {
    /// Builds the field, the operators and the solver (`prefix` selects PETSc options).
    pub fn new(mesh: &Mesh, case: &Case, prefix: &str) -> Result<Poisson, PoissonError> {
        let problem = case
            .poisson
            .clone()
            .ok_or_else(|| PoissonError::Input("no [poisson] section".into()))?;
        let mut u = ScalarField::new(
            &problem.field,
            mesh,
            vec![BoundaryCondition::ZeroGradient; mesh.patches.len()],
        );
        boundary_conditions(mesh, case, problem.exact.as_ref(), &mut u)?;
        let geom = FaceGeometry::new(mesh);
        let lsq = match problem.gradient {
            GradientScheme::LeastSquares => {
                Some(fvc::LeastSquares::new(mesh).map_err(PoissonError::Input)?)
            }
            GradientScheme::GaussLinear => None,
        };
        let gamma_f = vec![problem.diffusivity; mesh.n_faces()];
        let mut matrix = fvm::laplacian(mesh, &geom, &gamma_f, &u);
        let f: Vec<f64> = (0..mesh.n_owned)
            .map(|c| problem.source.eval(&mesh.cell_centre[c], 0.0))
            .collect();
        if let Some(c) = f.iter().position(|v| !v.is_finite()) {
            return Err(PoissonError::Input(format!(
                "poisson.source is not finite at cell {} (centre {:?})",
                mesh.global_id(c),
                mesh.cell_centre[c]
            )));
        }
        matrix.add_volume_source(mesh, &f);
        let mut assembler = Assembler::new(mesh)?;
        assembler.assemble(mesh, &matrix)?;
        let mut ksp = Ksp::new(&mesh.comm, prefix)?;
        ksp.set_operators(&assembler.mat)?;
        ksp.set_from_options()?;
        ksp.set_initial_guess_nonzero(true)?;
        let b = PVec::new(&mesh.comm, mesh.n_owned, Some(mesh.n_global))?;
        let x = PVec::new(&mesh.comm, mesh.n_owned, Some(mesh.n_global))?;
        Ok(Poisson {
            problem,
            geom,
            lsq,
            gamma_f,
            u,
            matrix,
            _assembler: assembler,
            ksp,
            b,
            x,
        })
    }

    fn gradient(&self, mesh: &Mesh) -> Vec<Vec3> {
        match &self.lsq {
            Some(l) => l.grad(mesh, &self.u),
            None => fvc::grad_gauss(mesh, &self.u),
        }
    }

    /// Solves with deferred non-orthogonal correction; returns the figures.
    pub fn solve(
        &mut self,
        mesh: &Mesh,
        timers: &mut Timers,
    ) -> Result<PoissonReport, PoissonError> {
        let mut report = PoissonReport {
            ksp_type: self.ksp.ksp_type().unwrap_or_default(),
            pc_type: self.ksp.pc_type().unwrap_or_default(),
            ..Default::default()
        };
        let n_solves = 1 + self.problem.non_orthogonal_correctors;
        let mut previous = vec![0.0; mesh.n_owned];
        for k in 0..n_solves {
            previous.copy_from_slice(&self.u.values[..mesh.n_owned]);
            let mut rhs = self.matrix.source.clone();
            if k > 0 {
                let _t = timers.scope("correction");
                let grad = self.gradient(mesh);
                let corr =
                    fvc::laplacian_correction(mesh, &self.geom, &self.gamma_f, &self.u, &grad);
                for (r, c) in rhs.iter_mut().zip(corr) {
                    *r += c;
                }
            }
            self.b.copy_from_local(&rhs)?;
            self.x.copy_from_local(&self.u.values[..mesh.n_owned])?;
            let t0 = Instant::now();
            let stats = self
                .ksp
                .solve(&self.b, &mut self.x)
                .map_err(|e| PoissonError::Solver {
                    stage: format!("{} solve {}", self.u.name, k + 1),
                    source: e,
                })?;
            let dt = t0.elapsed();
            timers.add("solve", dt);
            if k == 0 {
                report.iterations = stats.iterations;
                report.first_solve_s = dt.as_secs_f64();
            }
            report.iterations_total += stats.iterations;
            report.solve_s += dt.as_secs_f64();
            report.residual_norm = stats.residual_norm;
            report.solves += 1;
            self.x.copy_to_local(&mut self.u.values[..mesh.n_owned])?;
            if let Some(c) = self.u.values[..mesh.n_owned]
                .iter()
                .position(|v| !v.is_finite())
            {
                return Err(PoissonError::NonFinite(NonFinite {
                    stage: format!("{} solve {}", self.u.name, k + 1),
                    field: self.u.name.clone(),
                    cell: CellRef::of(mesh, c),
                }));
            }
            self.u.exchange(mesh);
            self.u.update_boundary(mesh);
            if k > 0 {
                // Deferred correction converged when a corrector no longer moves u.
                let (mut change, mut scale) = (0.0f64, 0.0f64);
                for (a, b) in self.u.values[..mesh.n_owned].iter().zip(&previous) {
                    change = change.max((a - b).abs());
                    scale = scale.max(a.abs());
                }
                let (change, scale) = (mesh.max(change), mesh.max(scale));
                report.correction_change = change / scale.max(f64::MIN_POSITIVE);
                if report.correction_change < self.problem.non_orthogonal_tolerance {
                    break;
                }
            }
        }
        if let Some(exact) = &self.problem.exact {
            let (l2, linf) = self.errors(mesh, exact);
            report.l2_error = Some(l2);
            report.linf_error = Some(linf);
        }
        Ok(report)
    }

    /// $L_2$ and $L_\infty$ errors against `exact` at cell centroids (collective).
    pub fn errors(&self, mesh: &Mesh, exact: &Expr) -> (f64, f64) {
        let mut sum = 0.0;
        let mut vol = 0.0;
        let mut max = 0.0f64;
        for c in 0..mesh.n_owned {
            let e = self.u.values[c] - exact.eval(&mesh.cell_centre[c], 0.0);
            sum += e * e * mesh.cell_volume[c];
            vol += mesh.cell_volume[c];
            max = max.max(e.abs());
        }
        ((mesh.sum(sum) / mesh.sum(vol)).sqrt(), mesh.max(max))
    }

    /// The exact solution at owned cell centres, if the case has one.
    pub fn exact_field(&self, mesh: &Mesh) -> Option<Vec<f64>> {
        self.problem.exact.as_ref().map(|e| {
            (0..mesh.n_owned)
                .map(|c| e.eval(&mesh.cell_centre[c], 0.0))
                .collect()
        })
    }

    /// Residual of the assembled system with the current solution (owned cells).
    pub fn residual(&self, mesh: &Mesh) -> Vec<f64> {
        self.matrix.residual(mesh, &self.u.values)
    }
}

/// Why the Poisson problem cannot be set up or solved.
#[derive(Debug, thiserror::Error)]
pub enum PoissonError {
    /// The case and the mesh do not fit.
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
    /// The solution is not finite.
    #[error(transparent)]
    NonFinite(#[from] NonFinite),
}

impl From<LinalgError> for PoissonError {
    fn from(source: LinalgError) -> Self {
        PoissonError::Solver {
            stage: "linear algebra".into(),
            source,
        }
    }
}
