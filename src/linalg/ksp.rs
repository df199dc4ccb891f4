//! Krylov solvers: an owning wrapper over PETSc's `KSP` (with its `PC`).
//!
//! Each field's solver has an options prefix (`p_` pressure, `u_` momentum, `alpha_`
//! volume fraction), so `-p_ksp_type cg -p_pc_type hypre` on the command line or in the
//! case's `[solver.p]` configures only the pressure solve; [`Ksp::set_from_options`] reads
//! them. Defaults are put in the options database, not hard-set on the object
//! ([`default_poisson_options`](super::default_poisson_options)), so the user always wins.
//!
//! [`Ksp::solve`] solves `A x = b` and returns [`SolveStats`]; a negative
//! `KSPConvergedReason` (iteration limit, breakdown, NaN, PC failure) is returned as
//! [`LinalgError::Diverged`], so the caller can name the stage and write a checkpoint.

use mpi::topology::Communicator;
use petsc_sys as ffi;

use super::error::{cstring, lossy, petsc_alive, LinalgError};
use super::mat::PMat;
use super::vec::PVec;
use crate::petsc_call;

/// Outcome of a converged solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveStats {
    /// Krylov iterations done.
    pub iterations: i32,
    /// Last residual norm the solver computed (preconditioned for left-preconditioned
    /// methods, see `-ksp_norm_type`).
    pub residual_norm: f64,
    /// `KSPConvergedReason` (positive: converged).
    pub reason: i32,
}

/// PETSc's name of a `KSPConvergedReason`, as in `KSPConvergedReasons[]`.
pub fn converged_reason_name(reason: i32) -> &'static str {
    match reason {
        ffi::KSP_CONVERGED_RTOL_NORMAL => "CONVERGED_RTOL_NORMAL",
        ffi::KSP_CONVERGED_ATOL_NORMAL => "CONVERGED_ATOL_NORMAL",
        ffi::KSP_CONVERGED_RTOL => "CONVERGED_RTOL",
        ffi::KSP_CONVERGED_ATOL => "CONVERGED_ATOL",
        ffi::KSP_CONVERGED_ITS => "CONVERGED_ITS",
        ffi::KSP_CONVERGED_CG_NEG_CURVE => "CONVERGED_CG_NEG_CURVE",
        ffi::KSP_CONVERGED_CG_CONSTRAINED => "CONVERGED_CG_CONSTRAINED",
        ffi::KSP_CONVERGED_STEP_LENGTH => "CONVERGED_STEP_LENGTH",
        ffi::KSP_CONVERGED_HAPPY_BREAKDOWN => "CONVERGED_HAPPY_BREAKDOWN",
        ffi::KSP_CONVERGED_ITERATING => "CONVERGED_ITERATING",
        ffi::KSP_DIVERGED_NULL => "DIVERGED_NULL",
        ffi::KSP_DIVERGED_ITS => "DIVERGED_ITS",
        ffi::KSP_DIVERGED_DTOL => "DIVERGED_DTOL",
        ffi::KSP_DIVERGED_BREAKDOWN => "DIVERGED_BREAKDOWN",
        ffi::KSP_DIVERGED_BREAKDOWN_BICG => "DIVERGED_BREAKDOWN_BICG",
        ffi::KSP_DIVERGED_NONSYMMETRIC => "DIVERGED_NONSYMMETRIC",
        ffi::KSP_DIVERGED_INDEFINITE_PC => "DIVERGED_INDEFINITE_PC",
        ffi::KSP_DIVERGED_NANORINF => "DIVERGED_NANORINF",
        ffi::KSP_DIVERGED_INDEFINITE_MAT => "DIVERGED_INDEFINITE_MAT",
        ffi::KSP_DIVERGED_PC_FAILED => "DIVERGED_PC_FAILED",
        _ => "UNKNOWN_REASON",
    }
}

/// A Krylov solver owned by this wrapper (`KSPDestroy` on drop).
pub struct Ksp {
    raw: ffi::KSP,
}

impl Ksp {
    /// `KSPCreate` on `comm` with options prefix `prefix` (e.g. `"p_"`; `""` for none).
    pub fn new<C: Communicator>(comm: &C, prefix: &str) -> Result<Ksp, LinalgError> {
        let prefix = cstring(prefix)?;
        let mut k = Ksp {
            raw: std::ptr::null_mut(),
        };
        petsc_call!(ffi::KSPCreate(comm.as_raw(), &mut k.raw))?;
        if !prefix.as_bytes().is_empty() {
            petsc_call!(ffi::KSPSetOptionsPrefix(k.raw, prefix.as_ptr()))?;
        }
        Ok(k)
    }

    /// The PETSc handle (still owned by `self`).
    pub fn raw(&self) -> ffi::KSP {
        self.raw
    }

    /// Uses `a` as operator and preconditioning matrix (`KSPSetOperators`). PETSc keeps
    /// its own reference, so `a` may be dropped before the solver; refilling `a` with new
    /// values (same pattern) makes the next solve rebuild the preconditioner.
    pub fn set_operators(&mut self, a: &PMat) -> Result<(), LinalgError> {
        petsc_call!(ffi::KSPSetOperators(self.raw, a.raw(), a.raw()))
    }

    /// Operator `a` with a different preconditioning matrix `p`.
    pub fn set_operators_with_pmat(&mut self, a: &PMat, p: &PMat) -> Result<(), LinalgError> {
        petsc_call!(ffi::KSPSetOperators(self.raw, a.raw(), p.raw()))
    }

    /// Reads `-<prefix>ksp_*` / `-<prefix>pc_*` from the options database
    /// (`KSPSetFromOptions`).
    pub fn set_from_options(&mut self) -> Result<(), LinalgError> {
        petsc_call!(ffi::KSPSetFromOptions(self.raw))
    }

    /// Relative and absolute residual tolerances; divergence tolerance and iteration limit
    /// keep their values (`KSPSetTolerances`). Overrides `-<prefix>ksp_rtol`/`_atol` when
    /// called after [`Ksp::set_from_options`].
    pub fn set_tolerances(&mut self, rtol: f64, atol: f64) -> Result<(), LinalgError> {
        let keep = f64::from(ffi::PETSC_DEFAULT);
        petsc_call!(ffi::KSPSetTolerances(
            self.raw,
            rtol,
            atol,
            keep,
            ffi::PETSC_DEFAULT
        ))
    }

    /// Divergence tolerance (`KSPSetTolerances`, other tolerances kept): the solve stops
    /// as diverged when the residual exceeds `dtol` times the right-hand side's norm.
    pub fn set_divergence_tolerance(&mut self, dtol: f64) -> Result<(), LinalgError> {
        let keep = f64::from(ffi::PETSC_DEFAULT);
        petsc_call!(ffi::KSPSetTolerances(
            self.raw,
            keep,
            keep,
            dtol,
            ffi::PETSC_DEFAULT
        ))
    }

    /// Maximum number of iterations (`KSPSetTolerances`, other tolerances kept).
    pub fn set_max_iterations(&mut self, max_it: i32) -> Result<(), LinalgError> {
        let keep = f64::from(ffi::PETSC_DEFAULT);
        petsc_call!(ffi::KSPSetTolerances(self.raw, keep, keep, keep, max_it))
    }

    /// Start from the current content of `x` instead of zero (`KSPSetInitialGuessNonzero`).
    pub fn set_initial_guess_nonzero(&mut self, nonzero: bool) -> Result<(), LinalgError> {
        let flag = if nonzero {
            ffi::PETSC_TRUE
        } else {
            ffi::PETSC_FALSE
        };
        petsc_call!(ffi::KSPSetInitialGuessNonzero(self.raw, flag))
    }

    /// Keep the preconditioner across solves even when the operator's values changed
    /// (`KSPSetReusePreconditioner`).
    pub fn set_reuse_preconditioner(&mut self, reuse: bool) -> Result<(), LinalgError> {
        let flag = if reuse {
            ffi::PETSC_TRUE
        } else {
            ffi::PETSC_FALSE
        };
        petsc_call!(ffi::KSPSetReusePreconditioner(self.raw, flag))
    }

    /// `KSPSetType`, e.g. `"cg"`, `"gmres"`, `"bcgs"`.
    pub fn set_type(&mut self, ksp_type: &str) -> Result<(), LinalgError> {
        let t = cstring(ksp_type)?;
        petsc_call!(ffi::KSPSetType(self.raw, t.as_ptr()))
    }

    /// `PCSetType` of the solver's preconditioner, e.g. `"hypre"`, `"jacobi"`, `"gamg"`.
    pub fn set_pc_type(&mut self, pc_type: &str) -> Result<(), LinalgError> {
        let t = cstring(pc_type)?;
        let pc = self.pc()?;
        petsc_call!(ffi::PCSetType(pc, t.as_ptr()))
    }

    fn pc(&self) -> Result<ffi::PC, LinalgError> {
        let mut pc: ffi::PC = std::ptr::null_mut();
        petsc_call!(ffi::KSPGetPC(self.raw, &mut pc))?;
        Ok(pc)
    }

    /// Solves `A x = b` (collective). Fails with [`LinalgError::Diverged`] if the
    /// `KSPConvergedReason` is negative.
    pub fn solve(&mut self, b: &PVec, x: &mut PVec) -> Result<SolveStats, LinalgError> {
        petsc_call!(ffi::KSPSolve(self.raw, b.raw(), x.raw()))?;
        let mut reason: ffi::KSPConvergedReason = 0;
        petsc_call!(ffi::KSPGetConvergedReason(self.raw, &mut reason))?;
        let mut iterations = 0;
        petsc_call!(ffi::KSPGetIterationNumber(self.raw, &mut iterations))?;
        let mut residual_norm = 0.0;
        petsc_call!(ffi::KSPGetResidualNorm(self.raw, &mut residual_norm))?;
        if reason < 0 {
            return Err(LinalgError::Diverged {
                reason,
                reason_name: converged_reason_name(reason).to_owned(),
                iterations,
            });
        }
        Ok(SolveStats {
            iterations,
            residual_norm,
            reason,
        })
    }

    /// [`Ksp::solve`], and if it fails because the preconditioner broke down
    /// (`DIVERGED_INDEFINITE_PC`, `DIVERGED_BREAKDOWN`, `DIVERGED_PC_FAILED`), switches
    /// the preconditioner to `fallback_pc` for good and solves again from the same initial
    /// `x`. Returns the stats and, after a switch, what failed (for the caller's log).
    /// Other failures (iteration limit, NaN) are returned as they are: a new
    /// preconditioner would not cure them. Collective.
    pub fn solve_or_switch_pc(
        &mut self,
        b: &PVec,
        x: &mut PVec,
        fallback_pc: &str,
    ) -> Result<(SolveStats, Option<String>), LinalgError> {
        let mut x0 = x.duplicate()?;
        x0.copy_from(x)?;
        match self.solve(b, x) {
            Ok(stats) => Ok((stats, None)),
            Err(LinalgError::Diverged {
                reason,
                reason_name,
                iterations,
            }) if matches!(
                reason,
                ffi::KSP_DIVERGED_INDEFINITE_PC
                    | ffi::KSP_DIVERGED_BREAKDOWN
                    | ffi::KSP_DIVERGED_PC_FAILED
            ) && self.pc_type()? != fallback_pc =>
            {
                let failed = format!(
                    "{} preconditioner: {reason_name} after {iterations} iterations",
                    self.pc_type()?
                );
                self.set_pc_type(fallback_pc)?;
                // The PC keeps its failure across a change of type.
                petsc_call!(ffi::PCSetFailedReason(self.pc()?, ffi::PC_NOERROR))?;
                x.copy_from(&x0)?;
                let stats = self.solve(b, x)?;
                Ok((stats, Some(failed)))
            }
            Err(e) => Err(e),
        }
    }

    /// The Krylov method's name (`KSPGetType`), `""` before one is chosen.
    pub fn ksp_type(&self) -> Result<String, LinalgError> {
        let mut t: ffi::KSPType = std::ptr::null();
        petsc_call!(ffi::KSPGetType(self.raw, &mut t))?;
        // SAFETY: NULL or a NUL-terminated type name owned by the KSP.
        Ok(unsafe { lossy(t) })
    }

    /// The preconditioner's name (`PCGetType`), `""` before one is chosen.
    pub fn pc_type(&self) -> Result<String, LinalgError> {
        let pc = self.pc()?;
        let mut t: ffi::PCType = std::ptr::null();
        petsc_call!(ffi::PCGetType(pc, &mut t))?;
        // SAFETY: NULL or a NUL-terminated type name owned by the PC.
        Ok(unsafe { lossy(t) })
    }

    /// The options prefix given at creation.
    pub fn prefix(&self) -> Result<String, LinalgError> {
        let mut p: *const std::os::raw::c_char = std::ptr::null();
        petsc_call!(ffi::KSPGetOptionsPrefix(self.raw, &mut p))?;
        // SAFETY: NULL or a NUL-terminated string owned by the KSP.
        Ok(unsafe { lossy(p) })
    }

    /// Relative tolerance, absolute tolerance, divergence tolerance, iteration limit
    /// (`KSPGetTolerances`).
    pub fn tolerances(&self) -> Result<(f64, f64, f64, i32), LinalgError> {
        let (mut rtol, mut atol, mut dtol, mut maxits) = (0.0, 0.0, 0.0, 0);
        petsc_call!(ffi::KSPGetTolerances(
            self.raw,
            &mut rtol,
            &mut atol,
            &mut dtol,
            &mut maxits
        ))?;
        Ok((rtol, atol, dtol, maxits))
    }
}

impl Drop for Ksp {
    fn drop(&mut self) {
        if !self.raw.is_null() && petsc_alive() {
            let _ = petsc_call!(ffi::KSPDestroy(&mut self.raw));
        }
    }
}
