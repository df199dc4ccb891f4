//! Generates `bindings.rs` from Debian's PETSc headers.
//!
//! Include paths come from pkg-config `PETSc` plus `ompi-c` (PETSc.pc omits MPI's, so
//! `mpi.h` would not be found otherwise); the link line comes from pkg-config `PETSc`
//! (`-lpetsc_real`). MPI types are blocklisted and re-exported from `mpi-sys` in
//! `src/lib.rs`, so rsmpi handles pass straight to PETSc.

use std::env;
use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-changed=wrapper.h");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=PKG_CONFIG_PATH");

    // Emits cargo:rustc-link-search / rustc-link-lib=petsc_real.
    let petsc = pkg_config::Config::new()
        .probe("PETSc")
        .or_else(|_| pkg_config::Config::new().probe("petsc"))
        .expect("pkg-config could not find PETSc (install libpetsc-real3.18-dev)");
    // Only the include paths of MPI are wanted; mpi-sys links libmpi itself.
    let ompi = pkg_config::Config::new()
        .cargo_metadata(false)
        .probe("ompi-c")
        .or_else(|_| pkg_config::Config::new().cargo_metadata(false).probe("mpi"))
        .expect("pkg-config could not find ompi-c (install libopenmpi-dev)");

    let include_paths: Vec<PathBuf> = petsc
        .include_paths
        .iter()
        .chain(ompi.include_paths.iter())
        .cloned()
        .collect();
    if let Some(first) = petsc.include_paths.first() {
        println!("cargo:include={}", first.display());
    }

    let mut builder = bindgen::Builder::default()
        .header("wrapper.h")
        .parse_callbacks(Box::new(bindgen::CargoCallbacks::new()))
        .clang_args(include_paths.iter().map(|p| format!("-I{}", p.display())))
        .default_enum_style(bindgen::EnumVariation::Consts)
        .prepend_enum_name(false)
        .layout_tests(false)
        .derive_default(true)
        .generate_comments(false)
        // MPI comes from mpi-sys (same Open MPI headers), so that
        // `SimpleCommunicator::as_raw()` has exactly PETSc's `MPI_Comm` type.
        .blocklist_type("MPI_.*")
        .blocklist_type("ompi_.*")
        .blocklist_item("MPI_.*")
        .blocklist_item("ompi_.*")
        .blocklist_function("MPI_.*")
        .blocklist_function("PMPI_.*")
        // Variadic printf-family functions taking va_list: not needed.
        .blocklist_function(".*VPrintf.*")
        .blocklist_function("PetscVSNPrintf")
        .blocklist_function("PetscVFPrintf.*")
        .blocklist_item("PetscVFPrintf");

    for f in [
        "Vec.*",
        "Mat.*",
        "KSP.*",
        "PC.*",
        "IS.*",
        "PetscOptions.*",
        "PetscInitialize.*",
        "PetscFinalize.*",
        "PetscFinalized",
        "PetscInitialized",
        "PetscMalloc.*",
        "PetscFree.*",
        "PetscErrorMessage",
        "PetscError",
        "Petsc.*ErrorHandler",
        "PetscPushSignalHandler",
        "PetscPopSignalHandler",
        "PetscLog.*",
        "PetscObject(Reference|Dereference|GetComm|GetName|SetName|TypeCompare|SetOptionsPrefix|GetOptionsPrefix|View)",
        "PetscGetVersion",
        "PetscGetVersionNumber",
        "PetscMemoryGetCurrentUsage",
        "PetscMemoryGetMaximumUsage",
        "PetscMemorySetGetMaximumUsage",
        "PetscTime",
    ] {
        builder = builder.allowlist_function(f);
    }
    for v in [
        "PETSC_COMM_WORLD",
        "PETSC_DEFAULT",
        "PETSC_DECIDE",
        "PETSC_DETERMINE",
        "PETSC_IGNORE",
        "PETSC_VERSION_.*",
        "PETSC_USE_.*",
        "PETSC_HAVE_.*",
        "PETSC_SIZEOF_.*",
        "PETSC_ERR_.*",
        "PetscInitializeCalled",
        "PetscFinalizeCalled",
        "PetscTrMalloc",
        "PetscTrFree",
        "KSPConvergedReasons",
        "PCFailedReasons",
        "KSP[A-Z0-9]+",
        "PC[A-Z0-9]+",
        "MAT[A-Z0-9_]+",
        "VEC[A-Z0-9]+",
        "MATPARTITIONING[A-Z0-9]+",
        "ISGENERAL|ISSTRIDE|ISBLOCK",
        "NORM_.*",
        "PETSC_SUCCESS",
    ] {
        builder = builder.allowlist_var(v);
    }
    for t in [
        "InsertMode",
        "ScatterMode",
        "MatAssemblyType",
        "MatOption",
        "MatReuse",
        "MatStructure",
        "MatType",
        "MatPartitioningType",
        "MatDuplicateOption",
        "KSPConvergedReason",
        "KSPNormType",
        "KSPType",
        "PCType",
        "PCSide",
        "PCFailedReason",
        "NormType",
        "VecType",
        "VecOption",
        "PetscBool",
        "PetscErrorType",
        "PetscErrorCode",
        "PetscInt",
        "PetscScalar",
        "PetscReal",
        "PetscLogDouble",
        "PetscMPIInt",
        "PetscCopyMode",
        "PetscDataType",
        "PetscLogEvent",
        "PetscLogStage",
        "PetscClassId",
    ] {
        builder = builder.allowlist_type(t);
    }

    let bindings = builder.generate().expect("bindgen failed on PETSc headers");
    let out = PathBuf::from(env::var("OUT_DIR").expect("OUT_DIR not set"));
    bindings
        .write_to_file(out.join("bindings.rs"))
        .expect("could not write bindings.rs");
}
