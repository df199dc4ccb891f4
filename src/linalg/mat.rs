//! Square sparse matrices (`MATAIJ`: `SEQAIJ` on one rank, `MPIAIJ` on several) with exact
//! preallocation: an owning wrapper over PETSc's `Mat`.
//!
//! FV assembly knows each row's stencil before the first insertion (a cell and its face
//! neighbours), so the matrix is created with exact per-row counts: `d_nnz[i]` columns
//! inside this rank's row block (the "diagonal block") and `o_nnz[i]` outside it.
//! `MAT_NEW_NONZERO_ALLOCATION_ERR` is on: an insertion outside the preallocated pattern
//! is an error instead of a silent, quadratic-cost reallocation. [`PMat::zero_entries`]
//! keeps the pattern for the next time step's assembly.

use std::ops::Range;

use mpi::topology::Communicator;
use petsc_sys as ffi;

use super::error::{petsc_alive, petsc_int, type_name, LinalgError};
use super::vec::PVec;
use crate::petsc_call;

/// A square AIJ matrix owned by this wrapper (`MatDestroy` on drop).
pub struct PMat {
    raw: ffi::Mat,
}

impl PMat {
    /// A square AIJ matrix with `n_local_rows` rows (and as many columns of the diagonal
    /// block) on this rank, preallocated with exactly `d_nnz[i]` / `o_nnz[i]` entries in
    /// local row `i` inside / outside the diagonal block (collective). On one rank only
    /// `d_nnz` is used (every column is in the diagonal block).
    pub fn new_aij<C: Communicator>(
        comm: &C,
        n_local_rows: usize,
        d_nnz: &[i32],
        o_nnz: &[i32],
    ) -> Result<PMat, LinalgError> {
        if d_nnz.len() != n_local_rows || o_nnz.len() != n_local_rows {
            return Err(LinalgError::Argument(format!(
                "PMat::new_aij: {n_local_rows} rows but d_nnz has {} and o_nnz {} entries",
                d_nnz.len(),
                o_nnz.len()
            )));
        }
        let n = petsc_int(n_local_rows, "n_local_rows")?;
        let mut m = PMat {
            raw: std::ptr::null_mut(),
        };
        petsc_call!(ffi::MatCreate(comm.as_raw(), &mut m.raw))?;
        petsc_call!(ffi::MatSetSizes(
            m.raw,
            n,
            n,
            ffi::PETSC_DETERMINE,
            ffi::PETSC_DETERMINE
        ))?;
        petsc_call!(ffi::MatSetType(m.raw, type_name(ffi::MATAIJ)))?;
        // Calls MatSeqAIJSetPreallocation or MatMPIAIJSetPreallocation, whichever applies.
        petsc_call!(ffi::MatXAIJSetPreallocation(
            m.raw,
            1,
            d_nnz.as_ptr(),
            o_nnz.as_ptr(),
            std::ptr::null(),
            std::ptr::null()
        ))?;
        m.set_option(ffi::MAT_NEW_NONZERO_ALLOCATION_ERR, true)?;
        Ok(m)
    }

    /// Takes ownership of a PETSc `Mat` (it is destroyed on drop).
    ///
    /// # Safety
    /// `raw` must be a live `Mat` whose reference this wrapper may release.
    pub unsafe fn from_raw(raw: ffi::Mat) -> PMat {
        PMat { raw }
    }

    /// The PETSc handle (still owned by `self`).
    pub fn raw(&self) -> ffi::Mat {
        self.raw
    }

    /// `MatSetOption(option, flag)`, e.g. `ffi::MAT_NO_OFF_PROC_ENTRIES`.
    pub fn set_option(&mut self, option: ffi::MatOption, flag: bool) -> Result<(), LinalgError> {
        let flag = if flag {
            ffi::PETSC_TRUE
        } else {
            ffi::PETSC_FALSE
        };
        petsc_call!(ffi::MatSetOption(self.raw, option, flag))
    }

    /// Inserts (`add == false`) or adds the dense block `vals` (row-major,
    /// `rows.len() x cols.len()`) at global `rows` x `cols` (`MatSetValues`). Rows of other
    /// ranks are stashed until [`PMat::assemble`]; negative indices are ignored.
    pub fn set_values(
        &mut self,
        rows: &[i32],
        cols: &[i32],
        vals: &[f64],
        add: bool,
    ) -> Result<(), LinalgError> {
        if rows.len().checked_mul(cols.len()) != Some(vals.len()) {
            return Err(LinalgError::Argument(format!(
                "PMat::set_values: {} rows x {} cols but {} values",
                rows.len(),
                cols.len(),
                vals.len()
            )));
        }
        let m = petsc_int(rows.len(), "rows")?;
        let n = petsc_int(cols.len(), "cols")?;
        let mode = if add {
            ffi::ADD_VALUES
        } else {
            ffi::INSERT_VALUES
        };
        petsc_call!(ffi::MatSetValues(
            self.raw,
            m,
            rows.as_ptr(),
            n,
            cols.as_ptr(),
            vals.as_ptr(),
            mode
        ))
    }

    /// Fixes the nonzero pattern as the list of global `(rows[k], cols[k])` pairs that
    /// later [`PMat::set_values_coo`] calls fill in the same order
    /// (`MatSetPreallocationCOO`; collective). Replaces any earlier preallocation.
    pub fn set_preallocation_coo(&mut self, rows: &[i32], cols: &[i32]) -> Result<(), LinalgError> {
        if rows.len() != cols.len() {
            return Err(LinalgError::Argument(format!(
                "PMat::set_preallocation_coo: {} rows but {} cols",
                rows.len(),
                cols.len()
            )));
        }
        let n = ffi::PetscCount::try_from(rows.len()).map_err(|_| {
            LinalgError::Argument("PMat::set_preallocation_coo: too many entries".into())
        })?;
        // PETSc may reorder the index arrays in place: hand it copies.
        let (mut i, mut j) = (rows.to_vec(), cols.to_vec());
        petsc_call!(ffi::MatSetPreallocationCOO(
            self.raw,
            n,
            i.as_mut_ptr(),
            j.as_mut_ptr()
        ))
    }

    /// Inserts (`add == false`) or adds one value per entry of the pattern given to
    /// [`PMat::set_preallocation_coo`], in its order; the matrix is assembled on return
    /// (`MatSetValuesCOO`; collective).
    pub fn set_values_coo(&mut self, vals: &[f64], add: bool) -> Result<(), LinalgError> {
        let mode = if add {
            ffi::ADD_VALUES
        } else {
            ffi::INSERT_VALUES
        };
        petsc_call!(ffi::MatSetValuesCOO(self.raw, vals.as_ptr(), mode))
    }

    /// One entry (`MatSetValue`).
    pub fn set_value(
        &mut self,
        row: i32,
        col: i32,
        val: f64,
        add: bool,
    ) -> Result<(), LinalgError> {
        let mode = if add {
            ffi::ADD_VALUES
        } else {
            ffi::INSERT_VALUES
        };
        petsc_call!(ffi::MatSetValue(self.raw, row, col, val, mode))
    }

    /// `MatAssemblyBegin` + `MatAssemblyEnd` with `MAT_FINAL_ASSEMBLY` (collective).
    pub fn assemble(&mut self) -> Result<(), LinalgError> {
        petsc_call!(ffi::MatAssemblyBegin(self.raw, ffi::MAT_FINAL_ASSEMBLY))?;
        petsc_call!(ffi::MatAssemblyEnd(self.raw, ffi::MAT_FINAL_ASSEMBLY))
    }

    /// Sets all stored entries to zero, keeping the nonzero pattern (`MatZeroEntries`).
    pub fn zero_entries(&mut self) -> Result<(), LinalgError> {
        petsc_call!(ffi::MatZeroEntries(self.raw))
    }

    /// Global rows owned by this rank.
    pub fn ownership_range(&self) -> Result<Range<i32>, LinalgError> {
        let (mut lo, mut hi) = (0, 0);
        petsc_call!(ffi::MatGetOwnershipRange(self.raw, &mut lo, &mut hi))?;
        Ok(lo..hi)
    }

    /// Global size `(rows, columns)`.
    pub fn size(&self) -> Result<(usize, usize), LinalgError> {
        let (mut m, mut n) = (0, 0);
        petsc_call!(ffi::MatGetSize(self.raw, &mut m, &mut n))?;
        Ok((super::error::to_usize(m), super::error::to_usize(n)))
    }

    /// Vectors laid out like the columns (`x` of `A x`) and rows (`b`) (`MatCreateVecs`).
    pub fn create_vecs(&self) -> Result<(PVec, PVec), LinalgError> {
        let mut x: ffi::Vec = std::ptr::null_mut();
        let mut b: ffi::Vec = std::ptr::null_mut();
        petsc_call!(ffi::MatCreateVecs(self.raw, &mut x, &mut b))?;
        // SAFETY: both were just created and are owned by nobody else.
        Ok(unsafe { (PVec::from_raw(x), PVec::from_raw(b)) })
    }

    /// `y = A x` (`MatMult`).
    pub fn mult(&self, x: &PVec, y: &mut PVec) -> Result<(), LinalgError> {
        petsc_call!(ffi::MatMult(self.raw, x.raw(), y.raw()))
    }

    /// Declares the constant vector the null space of the matrix (pure-Neumann pressure
    /// problems): Krylov solvers then project it out of the residual (`MatSetNullSpace`).
    pub fn set_constant_nullspace(&mut self) -> Result<(), LinalgError> {
        let mut comm = ffi::MPI_Comm(std::ptr::null_mut());
        petsc_call!(ffi::PetscObjectGetComm(
            self.raw as ffi::PetscObject,
            &mut comm
        ))?;
        let mut ns: ffi::MatNullSpace = std::ptr::null_mut();
        petsc_call!(ffi::MatNullSpaceCreate(
            comm,
            ffi::PETSC_TRUE,
            0,
            std::ptr::null(),
            &mut ns
        ))?;
        // Also as the transpose null space (the matrix is symmetric), so that KSP
        // projects the constant out of the right-hand side: a slightly inconsistent
        // right-hand side (round-off in the divergence) otherwise lets CG drift along
        // the null space, and with a near-singular block (nearly rigid forced cells) it
        // stops with DIVERGED_INDEFINITE_PC.
        let set = petsc_call!(ffi::MatSetNullSpace(self.raw, ns))
            .and_then(|_| petsc_call!(ffi::MatSetTransposeNullSpace(self.raw, ns)));
        // The matrix holds its own reference.
        let destroyed = petsc_call!(ffi::MatNullSpaceDestroy(&mut ns));
        set.and(destroyed)
    }
}

impl Drop for PMat {
    fn drop(&mut self) {
        if !self.raw.is_null() && petsc_alive() {
            let _ = petsc_call!(ffi::MatDestroy(&mut self.raw));
        }
    }
}
