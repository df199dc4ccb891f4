//! Distributed vectors (`VECMPI`): an owning wrapper over PETSc's `Vec`.
//!
//! Layout: rank `r` owns the contiguous global rows `[start_r, end_r)`
//! ([`PVec::ownership_range`]); cell-centred fields of the FV solver map their owned cells
//! onto that block in order, so [`PVec::copy_from_local`] / [`PVec::copy_to_local`] move a
//! whole field without index lists (`VecGetArray`/`VecRestoreArray`). Entries owned by
//! other ranks go through [`PVec::set_values`] (stashed, sent at [`PVec::assemble`]).

use std::ops::Range;

use mpi::topology::Communicator;
use petsc_sys as ffi;

use super::error::{petsc_alive, petsc_int, to_usize, LinalgError};
use crate::petsc_call;

/// Vector norms (`NormType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NormType {
    /// Sum of absolute values.
    One,
    /// Euclidean norm.
    Two,
    /// Largest absolute value.
    Infinity,
}

impl NormType {
    /// The PETSc constant.
    pub fn raw(self) -> ffi::NormType {
        match self {
            NormType::One => ffi::NORM_1,
            NormType::Two => ffi::NORM_2,
            NormType::Infinity => ffi::NORM_INFINITY,
        }
    }
}

/// An MPI vector of `f64` owned by this wrapper (`VecDestroy` on drop).
pub struct PVec {
    raw: ffi::Vec,
}

impl PVec {
    /// `VecCreateMPI`: `n_local` rows on this rank; `n_global` is checked against the sum
    /// over ranks if given (collective).
    pub fn new<C: Communicator>(
        comm: &C,
        n_local: usize,
        n_global: Option<usize>,
    ) -> Result<PVec, LinalgError> {
        let n = petsc_int(n_local, "n_local")?;
        let big_n = match n_global {
            Some(g) => petsc_int(g, "n_global")?,
            None => ffi::PETSC_DETERMINE,
        };
        let mut v = PVec {
            raw: std::ptr::null_mut(),
        };
        petsc_call!(ffi::VecCreateMPI(comm.as_raw(), n, big_n, &mut v.raw))?;
        Ok(v)
    }

    /// Takes ownership of a PETSc `Vec` (it is destroyed on drop).
    ///
    /// # Safety
    /// `raw` must be a live `Vec` whose reference this wrapper may release.
    pub unsafe fn from_raw(raw: ffi::Vec) -> PVec {
        PVec { raw }
    }

    /// The PETSc handle (still owned by `self`).
    pub fn raw(&self) -> ffi::Vec {
        self.raw
    }

    /// A new vector with the same layout (`VecDuplicate`; values are not copied).
    pub fn duplicate(&self) -> Result<PVec, LinalgError> {
        let mut v = PVec {
            raw: std::ptr::null_mut(),
        };
        petsc_call!(ffi::VecDuplicate(self.raw, &mut v.raw))?;
        Ok(v)
    }

    /// Number of rows owned by this rank.
    pub fn local_size(&self) -> Result<usize, LinalgError> {
        let mut n = 0;
        petsc_call!(ffi::VecGetLocalSize(self.raw, &mut n))?;
        Ok(to_usize(n))
    }

    /// Global number of rows.
    pub fn size(&self) -> Result<usize, LinalgError> {
        let mut n = 0;
        petsc_call!(ffi::VecGetSize(self.raw, &mut n))?;
        Ok(to_usize(n))
    }

    /// Global rows owned by this rank.
    pub fn ownership_range(&self) -> Result<Range<i32>, LinalgError> {
        let (mut lo, mut hi) = (0, 0);
        petsc_call!(ffi::VecGetOwnershipRange(self.raw, &mut lo, &mut hi))?;
        Ok(lo..hi)
    }

    /// Inserts `vals[k]` at global row `rows[k]` (`VecSetValues`, `INSERT_VALUES`); any
    /// rank's rows. Call [`PVec::assemble`] before use. Negative rows are ignored.
    pub fn set_values(&mut self, rows: &[i32], vals: &[f64]) -> Result<(), LinalgError> {
        self.values(rows, vals, ffi::INSERT_VALUES)
    }

    /// Adds `vals[k]` to global row `rows[k]` (`VecSetValues`, `ADD_VALUES`).
    pub fn add_values(&mut self, rows: &[i32], vals: &[f64]) -> Result<(), LinalgError> {
        self.values(rows, vals, ffi::ADD_VALUES)
    }

    fn values(
        &mut self,
        rows: &[i32],
        vals: &[f64],
        mode: ffi::InsertMode,
    ) -> Result<(), LinalgError> {
        if rows.len() != vals.len() {
            return Err(LinalgError::Argument(format!(
                "PVec::set_values: {} rows but {} values",
                rows.len(),
                vals.len()
            )));
        }
        let n = petsc_int(rows.len(), "number of values")?;
        petsc_call!(ffi::VecSetValues(
            self.raw,
            n,
            rows.as_ptr(),
            vals.as_ptr(),
            mode
        ))
    }

    /// `VecAssemblyBegin` + `VecAssemblyEnd` (collective): sends stashed off-rank values.
    pub fn assemble(&mut self) -> Result<(), LinalgError> {
        petsc_call!(ffi::VecAssemblyBegin(self.raw))?;
        petsc_call!(ffi::VecAssemblyEnd(self.raw))
    }

    /// Sets every entry to `value` (`VecSet`).
    pub fn set_all(&mut self, value: f64) -> Result<(), LinalgError> {
        petsc_call!(ffi::VecSet(self.raw, value))
    }

    /// Copies the values of `other` (same layout) into `self` (`VecCopy`).
    pub fn copy_from(&mut self, other: &PVec) -> Result<(), LinalgError> {
        petsc_call!(ffi::VecCopy(other.raw, self.raw))
    }

    /// `self += alpha * x` (`VecAXPY`).
    pub fn axpy(&mut self, alpha: f64, x: &PVec) -> Result<(), LinalgError> {
        petsc_call!(ffi::VecAXPY(self.raw, alpha, x.raw))
    }

    /// Dot product with `other` (`VecDot`, collective).
    pub fn dot(&self, other: &PVec) -> Result<f64, LinalgError> {
        let mut d = 0.0;
        petsc_call!(ffi::VecDot(self.raw, other.raw, &mut d))?;
        Ok(d)
    }

    /// Global norm (`VecNorm`, collective).
    pub fn norm(&self, kind: NormType) -> Result<f64, LinalgError> {
        let mut n = 0.0;
        petsc_call!(ffi::VecNorm(self.raw, kind.raw(), &mut n))?;
        Ok(n)
    }

    /// Overwrites the owned rows with `src` (length [`PVec::local_size`]).
    pub fn copy_from_local(&mut self, src: &[f64]) -> Result<(), LinalgError> {
        self.with_local_mut(|dst| {
            if dst.len() == src.len() {
                dst.copy_from_slice(src);
                Ok(())
            } else {
                Err(LinalgError::Argument(format!(
                    "PVec::copy_from_local: slice of {} for {} owned rows",
                    src.len(),
                    dst.len()
                )))
            }
        })?
    }

    /// Copies the owned rows into `dst` (length [`PVec::local_size`]).
    pub fn copy_to_local(&self, dst: &mut [f64]) -> Result<(), LinalgError> {
        self.with_local(|src| {
            if dst.len() == src.len() {
                dst.copy_from_slice(src);
                Ok(())
            } else {
                Err(LinalgError::Argument(format!(
                    "PVec::copy_to_local: slice of {} for {} owned rows",
                    dst.len(),
                    src.len()
                )))
            }
        })?
    }

    /// The owned rows as a vector.
    pub fn to_local_vec(&self) -> Result<Vec<f64>, LinalgError> {
        self.with_local(|s| s.to_vec())
    }

    /// Runs `f` on the owned rows, read-only (`VecGetArrayRead`/`VecRestoreArrayRead`).
    pub fn with_local<R>(&self, f: impl FnOnce(&[f64]) -> R) -> Result<R, LinalgError> {
        let n = self.local_size()?;
        let mut ptr: *const f64 = std::ptr::null();
        petsc_call!(ffi::VecGetArrayRead(self.raw, &mut ptr))?;
        let out = if n == 0 || ptr.is_null() {
            f(&[])
        } else {
            // SAFETY: PETSc hands out the `n` owned entries until the matching restore.
            f(unsafe { std::slice::from_raw_parts(ptr, n) })
        };
        petsc_call!(ffi::VecRestoreArrayRead(self.raw, &mut ptr))?;
        Ok(out)
    }

    /// Runs `f` on the owned rows, writable (`VecGetArray`/`VecRestoreArray`).
    pub fn with_local_mut<R>(&mut self, f: impl FnOnce(&mut [f64]) -> R) -> Result<R, LinalgError> {
        let n = self.local_size()?;
        let mut ptr: *mut f64 = std::ptr::null_mut();
        petsc_call!(ffi::VecGetArray(self.raw, &mut ptr))?;
        let out = if n == 0 || ptr.is_null() {
            f(&mut [])
        } else {
            // SAFETY: as above; `&mut self` rules out another view of the same array.
            f(unsafe { std::slice::from_raw_parts_mut(ptr, n) })
        };
        petsc_call!(ffi::VecRestoreArray(self.raw, &mut ptr))?;
        Ok(out)
    }
}

impl Drop for PVec {
    fn drop(&mut self) {
        if !self.raw.is_null() && petsc_alive() {
            let _ = petsc_call!(ffi::VecDestroy(&mut self.raw));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::session::test_session;
    use super::*;

    #[test]
    fn local_copies_round_trip() {
        let s = test_session();
        let mut v = PVec::new(s.world(), 5, None).expect("VecCreateMPI");
        let r = v.ownership_range().expect("range");
        assert_eq!(r.len(), 5);
        let data: Vec<f64> = (0..5).map(|i| i as f64 + 0.5).collect();
        v.copy_from_local(&data).expect("copy in");
        let mut back = vec![0.0; 5];
        v.copy_to_local(&mut back).expect("copy out");
        assert_eq!(back, data);
        assert!(v.copy_from_local(&data[..3]).is_err());
        assert!((v.norm(NormType::Infinity).expect("norm") - 4.5).abs() < 1e-15);
        let rows: Vec<i32> = r.clone().collect();
        v.set_values(&rows[..1], &[10.0]).expect("VecSetValues");
        v.assemble().expect("assemble");
        assert_eq!(v.to_local_vec().expect("local")[0], 10.0);
    }
}
