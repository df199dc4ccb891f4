//! Errors of the linear-algebra layer and the mapping of PETSc error codes.
//!
//! Every PETSc call goes through [`petsc_call!`](crate::petsc_call), which turns a
//! non-zero `PetscErrorCode` into [`LinalgError::Petsc`] carrying the name of the called
//! function (taken from the call's source text), the code, and PETSc's own text:
//! the generic text of the code and the specific message of the `SETERRQ`/`PetscCheck`
//! that raised it (`PetscErrorMessage`), plus the PETSc routine, file and line where it
//! was first raised (recorded by the error handler [`Session`](super::Session) installs,
//! which prints nothing and returns the code, like `PetscReturnErrorHandler`).
//!
//! A solve that stops with a negative `KSPConvergedReason` is not a PETSc error; it is
//! reported as [`LinalgError::Diverged`] by [`Ksp::solve`](super::Ksp::solve).

use std::ffi::{CStr, CString};
use std::os::raw::{c_char, c_int, c_void};
use std::sync::Mutex;

use petsc_sys as ffi;

/// Errors of the PETSc layer.
#[derive(Debug, thiserror::Error)]
pub enum LinalgError {
    /// A PETSc routine returned a non-zero error code.
    #[error("PETSc error {code} in {func}: {message}")]
    Petsc {
        /// The `PetscErrorCode` (`PETSC_ERR_*`, e.g. 63 = argument out of range).
        code: i32,
        /// The PETSc function called by meniscus, e.g. `"KSPSolve"`.
        func: &'static str,
        /// PETSc's generic text for the code, the specific message and where it was raised.
        message: String,
    },
    /// A Krylov solve ended with a negative `KSPConvergedReason`.
    #[error("linear solve diverged: {reason_name} (KSPConvergedReason {reason}) after {iterations} iterations")]
    Diverged {
        /// The `KSPConvergedReason` (negative).
        reason: i32,
        /// PETSc's name of the reason, e.g. `"DIVERGED_ITS"`.
        reason_name: String,
        /// Iterations done before stopping.
        iterations: i32,
    },
    /// MPI or PETSc could not be started.
    #[error("MPI/PETSc initialisation failed: {0}")]
    Init(String),
    /// An argument was rejected before reaching PETSc (length mismatch, interior NUL,
    /// size beyond the 32-bit `PetscInt`).
    #[error("invalid argument: {0}")]
    Argument(String),
}

/// Calls a PETSc function and maps its `PetscErrorCode` to `Result<(), LinalgError>`.
///
/// ```ignore
/// petsc_call!(ffi::KSPSolve(self.raw, b.raw(), x.raw()))?;
/// ```
/// The call is evaluated inside an `unsafe` block: the caller vouches for the arguments
/// (live handles, valid pointers and lengths), as for any FFI call. The function name in
/// the error is the last path segment before the `(` of the call text.
#[macro_export]
macro_rules! petsc_call {
    ($call:expr) => {{
        #[allow(unused_unsafe, clippy::macro_metavars_in_unsafe)]
        let code: $crate::linalg::error::PetscErrorCode = unsafe { $call };
        $crate::linalg::error::check(code, $crate::linalg::error::func_name(stringify!($call)))
    }};
}

/// PETSc's error code type (`int`).
pub type PetscErrorCode = ffi::PetscErrorCode;

/// Name of the called function in the source text of a call: `"ffi::KSPSolve(ksp, b, x)"`
/// gives `"KSPSolve"`.
pub fn func_name(call_text: &'static str) -> &'static str {
    let head = call_text.split('(').next().unwrap_or(call_text);
    head.rsplit(':').next().unwrap_or(head).trim()
}

/// Maps a `PetscErrorCode` to `Ok(())` (zero) or [`LinalgError::Petsc`].
pub fn check(code: PetscErrorCode, func: &'static str) -> Result<(), LinalgError> {
    if code == 0 {
        return Ok(());
    }
    Err(LinalgError::Petsc {
        code,
        func,
        message: error_message(code),
    })
}

/// Where and how PETSc first raised the latest error (`PETSC_ERROR_INITIAL`).
struct ErrorSite {
    code: i32,
    routine: String,
    file: String,
    line: i32,
    message: String,
}

static LAST_ERROR: Mutex<Option<ErrorSite>> = Mutex::new(None);

/// # Safety
/// `p` must be NULL or a NUL-terminated C string.
pub(crate) unsafe fn lossy(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        CStr::from_ptr(p).to_string_lossy().into_owned()
    }
}

/// PETSc error handler: records the site of the initial error, prints nothing, and
/// returns the code unchanged (as `PetscReturnErrorHandler` does).
pub(crate) unsafe extern "C" fn record_error_handler(
    _comm: ffi::MPI_Comm,
    line: c_int,
    routine: *const c_char,
    file: *const c_char,
    code: ffi::PetscErrorCode,
    kind: ffi::PetscErrorType,
    message: *const c_char,
    _ctx: *mut c_void,
) -> ffi::PetscErrorCode {
    if kind == ffi::PETSC_ERROR_INITIAL {
        let site = ErrorSite {
            code,
            routine: lossy(routine),
            file: lossy(file),
            line,
            message: lossy(message).trim().to_owned(),
        };
        // Never block or panic inside a C callback.
        if let Ok(mut last) = LAST_ERROR.try_lock() {
            *last = Some(site);
        }
    }
    code
}

/// Text of an error: PETSc's generic text of `code`, the specific message, and the site.
fn error_message(code: PetscErrorCode) -> String {
    let mut text: *const c_char = std::ptr::null();
    let mut specific: *mut c_char = std::ptr::null_mut();
    // SAFETY: PetscErrorMessage only reads static tables; both out-pointers are valid.
    let ierr = unsafe { ffi::PetscErrorMessage(code, &mut text, &mut specific) };
    let (generic, base) = if ierr == 0 {
        // SAFETY: PETSc returns NULL or pointers to static NUL-terminated strings.
        unsafe { (lossy(text), lossy(specific)) }
    } else {
        (String::new(), String::new())
    };
    let site = LAST_ERROR.lock().ok().and_then(|mut s| s.take());

    let mut parts: Vec<String> = Vec::new();
    let generic = generic.trim();
    parts.push(if generic.is_empty() {
        format!("error code {code}")
    } else {
        generic.to_owned()
    });
    match site {
        Some(s) if s.code == code => {
            if !s.message.is_empty() {
                parts.push(s.message);
            }
            parts.push(format!(
                "raised in {}() at {}:{}",
                s.routine, s.file, s.line
            ));
        }
        _ => {
            let base = base.trim();
            if !base.is_empty() {
                parts.push(base.to_owned());
            }
        }
    }
    parts.join(": ")
}

/// `&str` to `CString`, rejecting interior NULs.
pub(crate) fn cstring(s: &str) -> Result<CString, LinalgError> {
    CString::new(s).map_err(|_| LinalgError::Argument(format!("string {s:?} contains a NUL byte")))
}

/// `usize` to `PetscInt` (32-bit in Debian's PETSc).
pub(crate) fn petsc_int(n: usize, what: &str) -> Result<ffi::PetscInt, LinalgError> {
    ffi::PetscInt::try_from(n)
        .map_err(|_| LinalgError::Argument(format!("{what} = {n} exceeds PetscInt (32-bit)")))
}

/// `PetscInt` size returned by PETSc to `usize` (PETSc never returns negative sizes).
pub(crate) fn to_usize(n: ffi::PetscInt) -> usize {
    usize::try_from(n).unwrap_or(0)
}

/// A PETSc type-name constant from the bindings (`ffi::KSPCG == b"cg\0"`) as a C string.
pub(crate) fn type_name(name: &'static [u8]) -> *const c_char {
    debug_assert_eq!(name.last(), Some(&0), "PETSc type names are NUL-terminated");
    name.as_ptr() as *const c_char
}

/// True while PETSc is initialised and not finalised: `Drop`s skip `*Destroy` otherwise.
pub(crate) fn petsc_alive() -> bool {
    // SAFETY: plain reads of PETSc's global flags.
    unsafe {
        ffi::PetscInitializeCalled == ffi::PETSC_TRUE
            && ffi::PetscFinalizeCalled == ffi::PETSC_FALSE
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn func_name_from_call_text() {
        assert_eq!(
            func_name("ffi::KSPSolve(self.raw, b.raw, x.raw)"),
            "KSPSolve"
        );
        assert_eq!(func_name("petsc_sys :: VecNorm(v, t, &mut n)"), "VecNorm");
        assert_eq!(func_name("MatAssemblyEnd(a, t)"), "MatAssemblyEnd");
    }

    #[test]
    fn zero_code_is_ok() {
        assert!(check(0, "VecNorm").is_ok());
    }
}
