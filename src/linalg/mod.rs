//! Safe layer over PETSc (crate `petsc-sys`): session, vectors, matrices, Krylov
//! solvers, options database, graph partitioning.
//!
//! The FV discretisation produces, per implicit equation, a sparse system
//! $A\,x = b$ with one row per cell: the diagonal from the cell's own terms
//! (time derivative, sum of face coefficients), one off-diagonal per interior face. The
//! pressure equation $-\nabla\cdot(\beta_f \nabla p) = -\nabla\cdot u^*/\Delta t$ is SPD
//! (CG with algebraic multigrid); momentum and VoF systems are not symmetric
//! (BiCGStab or GMRES with Jacobi or ILU). All are chosen at run time by options with a
//! per-field prefix (`p_`, `u_`, `alpha_`).
//!
//! Design (after PETSc's examples and dolfinx):
//! * thin owning wrappers [`PVec`], [`PMat`], [`Ksp`] expose the raw handle (`raw()`) and
//!   call the matching `*Destroy` on drop; PETSc reference-counts, so a `Ksp` keeps its
//!   matrix alive by itself;
//! * every PETSc call is checked with [`petsc_call!`](crate::petsc_call) and mapped to
//!   [`LinalgError`] carrying the function name and PETSc's message;
//! * rows are distributed in contiguous blocks, rank by rank; the owned block of a
//!   vector maps 1:1 onto the rank's cells ([`PVec::copy_from_local`]);
//! * [`Session`] orders start-up and shutdown (MPI → PETSc → ... → PetscFinalize →
//!   MPI_Finalize); no PETSc object may outlive it (drops after PetscFinalize are
//!   skipped, i.e. leak, instead of crashing).
//!
//! PETSc is not thread-safe: use it from one thread (tests take the crate-wide lock of
//! `test_session()`).

pub mod error;
pub mod ksp;
pub mod mat;
pub mod options;
pub mod partition;
pub mod session;
pub mod vec;

#[cfg(test)]
mod tests;

pub use crate::petsc_call;
pub use error::LinalgError;
pub use ksp::{converged_reason_name, Ksp, SolveStats};
pub use mat::PMat;
pub use options::{
    default_poisson_options, options_all, options_clear, options_get_string, options_has,
    options_insert, options_insert_defaults, options_insert_str, parse_option_string,
    poisson_options,
};
pub use partition::partition_graph;
pub use petsc_sys as ffi;
pub use session::{malloc_current_usage, malloc_dump, malloc_maximum_usage, Session};
#[cfg(test)]
#[allow(unused_imports)]
pub(crate) use session::{test_session, TestSession};
pub use vec::{NormType, PVec};
