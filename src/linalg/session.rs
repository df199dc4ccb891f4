//! The MPI + PETSc session: start-up and shutdown order, and PETSc's memory counters.
//!
//! Order (each step needs the previous one alive):
//! `mpi::initialize()` → `PETSC_COMM_WORLD = MPI_COMM_WORLD` → `PetscInitialize(argv)` →
//! ... PETSc objects ... → `PetscFinalize` → `MPI_Finalize` (drop of rsmpi's `Universe`).
//! [`Session`] owns the `Universe` and the argv storage PETSc keeps pointers into, and its
//! `Drop` runs `PetscFinalize` before its fields (the `Universe`) drop.
//!
//! PETSc is started with `-no_signal_handler` (its handler would catch the signals Rust
//! relies on, e.g. the stack-overflow guard) and its error handler is replaced by one that
//! prints nothing and returns the code (see [`error`](super::error)), so every failure
//! comes back as a [`LinalgError`].
//!
//! PETSc and MPI may be initialised once per process: tests share one leaked session
//! through `test_session()`.

use std::ffi::CString;
use std::os::raw::{c_char, c_int};

use mpi::environment::Universe;
use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::traits::AsRaw;
use mpi::Threading;
use petsc_sys as ffi;

use super::error::{cstring, record_error_handler, LinalgError};
use crate::petsc_call;

/// Program name given to PETSc as `argv[0]`.
const PROGRAM: &str = "meniscus";

/// A running MPI + PETSc environment; PETSc objects must not outlive it.
///
/// Dropping it calls `PetscFinalize`, then `MPI_Finalize`.
pub struct Session {
    // Fields drop in this order after `Drop::drop` (PetscFinalize) ran: the world
    // communicator handle, then the Universe (MPI_Finalize), then the argv storage.
    world: SimpleCommunicator,
    _universe: Universe,
    threading: Threading,
    _argv_ptrs: Vec<*mut c_char>,
    _argv: Vec<CString>,
}

impl Session {
    /// Starts MPI (`MPI_Init`, single-threaded) and PETSc with
    /// `argv = ["meniscus", petsc_args...]` (e.g. `["-log_view", "-p_ksp_monitor"]`).
    ///
    /// Fails if MPI or PETSc was already initialised in this process.
    pub fn init(petsc_args: &[String]) -> Result<Session, LinalgError> {
        let universe = mpi::initialize().ok_or_else(|| {
            LinalgError::Init("MPI is already initialised in this process".into())
        })?;
        Self::start(universe, Threading::Single, petsc_args)
    }

    /// Like [`Session::init`], requesting an MPI threading level (the level granted is
    /// [`Session::threading`]).
    pub fn init_with_threading(
        petsc_args: &[String],
        threading: Threading,
    ) -> Result<Session, LinalgError> {
        let (universe, granted) = mpi::initialize_with_threading(threading).ok_or_else(|| {
            LinalgError::Init("MPI is already initialised in this process".into())
        })?;
        Self::start(universe, granted, petsc_args)
    }

    fn start(
        universe: Universe,
        threading: Threading,
        petsc_args: &[String],
    ) -> Result<Session, LinalgError> {
        // SAFETY: plain read of PETSc's global flag.
        if unsafe { ffi::PetscInitializeCalled } == ffi::PETSC_TRUE {
            return Err(LinalgError::Init("PETSc is already initialised".into()));
        }
        let world = universe.world();

        // `-no_signal_handler` first, so a later user option can still override it.
        let mut argv = Vec::with_capacity(petsc_args.len() + 2);
        argv.push(cstring(PROGRAM)?);
        argv.push(cstring("-no_signal_handler")?);
        for a in petsc_args {
            argv.push(cstring(a)?);
        }
        // PETSc keeps `argv` (PetscGetArgs); the heap buffers do not move with `Session`.
        let mut argv_ptrs: Vec<*mut c_char> = argv
            .iter()
            .map(|s| s.as_ptr() as *mut c_char)
            .chain(std::iter::once(std::ptr::null_mut()))
            .collect();
        let mut argc = c_int::try_from(argv.len())
            .map_err(|_| LinalgError::Init("too many PETSc arguments".into()))?;
        let mut argv_raw = argv_ptrs.as_mut_ptr();

        // SAFETY: PETSC_COMM_WORLD must be set before PetscInitialize; MPI is up.
        unsafe {
            ffi::PETSC_COMM_WORLD = world.as_raw();
        }
        petsc_call!(ffi::PetscInitialize(
            &mut argc,
            &mut argv_raw,
            std::ptr::null(),
            std::ptr::null()
        ))
        .map_err(|e| LinalgError::Init(e.to_string()))?;

        let session = Session {
            world,
            _universe: universe,
            threading,
            _argv_ptrs: argv_ptrs,
            _argv: argv,
        };
        petsc_call!(ffi::PetscPushErrorHandler(
            Some(record_error_handler),
            std::ptr::null_mut()
        ))?;
        Ok(session)
    }

    /// `MPI_COMM_WORLD` (equal to `PETSC_COMM_WORLD`).
    pub fn world(&self) -> &SimpleCommunicator {
        &self.world
    }

    /// Rank of this process in the world communicator.
    pub fn rank(&self) -> i32 {
        self.world.rank()
    }

    /// Number of processes in the world communicator.
    pub fn size(&self) -> i32 {
        self.world.size()
    }

    /// MPI threading level granted at start-up.
    pub fn threading(&self) -> Threading {
        self.threading
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        // MPI (owned by `self._universe`) is still up here.
        finalize_petsc();
    }
}

/// Pops the error handler pushed at start-up (else `-malloc_debug` reports its 32 bytes
/// as a leak) and calls `PetscFinalize`, if PETSc is running. MPI must still be up.
fn finalize_petsc() {
    if super::error::petsc_alive() {
        // SAFETY: PETSc is initialised; errors are ignored at shutdown.
        unsafe {
            ffi::PetscPopErrorHandler();
            ffi::PetscFinalize();
        }
    }
}

/// Bytes currently allocated through PETSc's allocator (`PetscMallocGetCurrentUsage`).
///
/// Counts only when PETSc tracks its allocations (`-malloc_debug`, `-malloc_view`, or a
/// debug build of PETSc); 0 otherwise. Memory of external packages (hypre) is not counted.
pub fn malloc_current_usage() -> f64 {
    let mut bytes: ffi::PetscLogDouble = 0.0;
    // SAFETY: valid out-pointer.
    match petsc_call!(ffi::PetscMallocGetCurrentUsage(&mut bytes)) {
        Ok(()) => bytes,
        Err(_) => 0.0,
    }
}

/// Peak of [`malloc_current_usage`] so far (`PetscMallocGetMaximumUsage`).
pub fn malloc_maximum_usage() -> f64 {
    let mut bytes: ffi::PetscLogDouble = 0.0;
    match petsc_call!(ffi::PetscMallocGetMaximumUsage(&mut bytes)) {
        Ok(()) => bytes,
        Err(_) => 0.0,
    }
}

/// Prints PETSc's list of live allocations to stdout (`PetscMallocDump`), for leak hunts
/// under `-malloc_debug`.
pub fn malloc_dump() -> Result<(), LinalgError> {
    petsc_call!(ffi::PetscMallocDump(std::ptr::null_mut()))
}

#[cfg(test)]
pub(crate) use test_support::{test_session, TestSession};

#[cfg(test)]
mod test_support {
    use std::ops::Deref;
    use std::os::raw::c_int;
    use std::sync::{Mutex, MutexGuard, OnceLock, PoisonError, TryLockError};

    use petsc_sys as ffi;

    use super::Session;

    /// The leaked session, behind a pointer that may sit in a `static`.
    struct Shared(&'static Session);
    // SAFETY: the session is only ever used while `PETSC_LOCK` is held, so PETSc and MPI
    // (started with MPI_THREAD_SERIALIZED) are never entered from two threads at once.
    unsafe impl Send for Shared {}
    unsafe impl Sync for Shared {}

    static PETSC_LOCK: Mutex<()> = Mutex::new(());
    static SESSION: OnceLock<Shared> = OnceLock::new();

    /// Exclusive use of the process-wide test [`Session`]; derefs to it.
    ///
    /// Hold it for the whole test, and declare it before any PETSc object so that those
    /// drop first. Taking a second one in the same thread deadlocks.
    pub(crate) struct TestSession {
        session: &'static Session,
        _lock: MutexGuard<'static, ()>,
    }

    impl Deref for TestSession {
        type Target = Session;
        fn deref(&self) -> &Session {
            self.session
        }
    }

    extern "C" {
        fn atexit(callback: extern "C" fn()) -> c_int;
    }

    /// Runs at process exit: PetscFinalize + MPI_Finalize of the leaked session, so that
    /// `mpirun -n 2 <test binary> --test-threads=1` ends cleanly. Skipped if a test thread
    /// still holds the lock.
    extern "C" fn finalize_at_exit() {
        let _guard = match PETSC_LOCK.try_lock() {
            Ok(g) => g,
            Err(TryLockError::Poisoned(p)) => p.into_inner(),
            Err(TryLockError::WouldBlock) => return,
        };
        // No test is using PETSc (lock held); MPI is still running.
        super::finalize_petsc();
        if mpi::is_initialized() && !mpi::environment::is_finalized() {
            // SAFETY: the Universe is leaked, so nothing else will finalize MPI.
            unsafe {
                ffi::mpi_sys::MPI_Finalize();
            }
        }
    }

    /// The test session shared by all tests of the crate, locked for the caller.
    ///
    /// PETSc and MPI can start only once per process, and `cargo test` runs tests on many
    /// threads: the first call starts a [`Session`] (MPI_THREAD_SERIALIZED, PETSc with
    /// `-malloc_debug` so `malloc_current_usage()` counts) and leaks it (PetscFinalize and
    /// MPI_Finalize run from an `atexit` hook); every call locks a mutex serialising PETSc
    /// use. A test that panicked while holding it does not poison it for the others.
    ///
    /// Under MPI (`mpirun -n 2 <test binary> --test-threads=1`) every rank must run the
    /// same tests in the same order, since the calls are collective.
    pub(crate) fn test_session() -> TestSession {
        let lock = PETSC_LOCK.lock().unwrap_or_else(PoisonError::into_inner);
        let shared = SESSION.get_or_init(|| {
            let session = Session::init_with_threading(
                &["-malloc_debug".to_string()],
                mpi::Threading::Serialized,
            )
            .expect("test session: MPI/PETSc start-up failed");
            // SAFETY: registering a plain C callback.
            unsafe {
                atexit(finalize_at_exit);
            }
            Shared(Box::leak(Box::new(session)))
        });
        TestSession {
            session: shared.0,
            _lock: lock,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn session_reports_world() {
        let s = test_session();
        assert!(s.size() >= 1);
        assert!(s.rank() >= 0 && s.rank() < s.size());
        assert!(super::super::error::petsc_alive());
        assert!(
            malloc_current_usage() > 0.0,
            "-malloc_debug should track allocations"
        );
        assert!(malloc_maximum_usage() >= malloc_current_usage());
        // A second init in the same process is refused, not a crash.
        assert!(matches!(Session::init(&[]), Err(LinalgError::Init(_))));
    }
}
