//! PETSc's global options database: case-file and command-line solver settings.
//!
//! Precedence, highest first: the command line (given to [`Session::init`](super::Session::init))
//! and `PETSC_OPTIONS`, then the case file's `[solver.<field>]` tables
//! ([`options_insert`]), then meniscus' defaults ([`default_poisson_options`], inserted
//! only where nothing is set). Objects read the database when their `set_from_options`
//! runs, so insert before that.
//!
//! Pressure defaults: CG + hypre BoomerAMG with the settings that halved the setup cost
//! of a 3D 7-point Poisson problem against Debian's defaults (strong threshold 0.5, HMIS
//! coarsening, ext+i interpolation, `P_max` 4, one level of aggressive coarsening),
//! `rtol` 1e-10. Smoothing: one forward hybrid Gauss–Seidel sweep on the way down and one
//! backward sweep on the way up (hypre's advice for CG: the V-cycle stays symmetric with
//! half the work of Debian's default, the symmetric sweep both ways). Measured: the
//! pressure correctors of interFoam's damBreak on its fine mesh 16.3 -> 13.3 s (9.5
//! iterations a solve instead of 8.9), of the 64³ lid-driven cavity 20.1 -> 15.5 s.

use std::os::raw::c_char;

use petsc_sys as ffi;

use super::error::{cstring, LinalgError};
use crate::petsc_call;

/// Sets each `(name, value)` (`PetscOptionsSetValue`), e.g. `("-p_ksp_type", Some("cg"))`
/// or a flag `("-p_ksp_monitor", None)`; names start with `-`. Overwrites earlier values.
pub fn options_insert(pairs: &[(String, Option<String>)]) -> Result<(), LinalgError> {
    for (name, value) in pairs {
        let n = cstring(name)?;
        let v = value.as_deref().map(cstring).transpose()?;
        let v_ptr = v.as_ref().map_or(std::ptr::null(), |v| v.as_ptr());
        petsc_call!(ffi::PetscOptionsSetValue(
            std::ptr::null_mut(),
            n.as_ptr(),
            v_ptr
        ))?;
    }
    Ok(())
}

/// Inserts only the pairs whose name is not set yet (see [`options_has`]).
pub fn options_insert_defaults(pairs: &[(String, Option<String>)]) -> Result<(), LinalgError> {
    let missing: Vec<(String, Option<String>)> = pairs
        .iter()
        .filter(|(n, _)| !options_has(n))
        .cloned()
        .collect();
    options_insert(&missing)
}

/// Parses a raw option string like `"-ksp_monitor -pc_type gamg"` into the database
/// (`PetscOptionsInsertString`).
pub fn options_insert_str(options: &str) -> Result<(), LinalgError> {
    let s = cstring(options)?;
    petsc_call!(ffi::PetscOptionsInsertString(
        std::ptr::null_mut(),
        s.as_ptr()
    ))
}

/// True if `name` (e.g. `"-p_ksp_type"`) is set, with or without a value
/// (`PetscOptionsHasName`). False on any error (e.g. a name with a NUL byte).
pub fn options_has(name: &str) -> bool {
    let Ok(n) = cstring(name) else {
        return false;
    };
    let mut set = ffi::PETSC_FALSE;
    let ok = petsc_call!(ffi::PetscOptionsHasName(
        std::ptr::null_mut(),
        std::ptr::null(),
        n.as_ptr(),
        &mut set
    ));
    ok.is_ok() && set == ffi::PETSC_TRUE
}

/// The value of `name`, if set (`PetscOptionsGetString`); `Some("")` for a flag without
/// value.
pub fn options_get_string(name: &str) -> Option<String> {
    const CAP: usize = 4096;
    let n = cstring(name).ok()?;
    let mut buf = vec![0 as c_char; CAP];
    let mut set = ffi::PETSC_FALSE;
    petsc_call!(ffi::PetscOptionsGetString(
        std::ptr::null_mut(),
        std::ptr::null(),
        n.as_ptr(),
        buf.as_mut_ptr(),
        CAP,
        &mut set
    ))
    .ok()?;
    if set != ffi::PETSC_TRUE {
        return None;
    }
    buf[CAP - 1] = 0;
    // SAFETY: PETSc wrote a NUL-terminated string into `buf`, whose last byte is NUL.
    Some(unsafe { super::error::lossy(buf.as_ptr()) })
}

/// Every option in the database, in PETSc's order, as `("-name", value)` pairs
/// (`PetscOptionsGetAll`, parsed with [`parse_option_string`]).
pub fn options_all() -> Result<Vec<(String, Option<String>)>, LinalgError> {
    let mut all: *mut c_char = std::ptr::null_mut();
    petsc_call!(ffi::PetscOptionsGetAll(std::ptr::null_mut(), &mut all))?;
    // SAFETY: PETSc returned NULL or a NUL-terminated string it allocated.
    let text = unsafe { super::error::lossy(all) };
    petsc_call!(ffi::PetscFree(&mut all))?;
    Ok(parse_option_string(&text))
}

/// Splits an option string like `"-ksp_type cg -ksp_monitor -pc_type hypre"` into
/// `("-ksp_type", Some("cg")), ("-ksp_monitor", None), ("-pc_type", Some("hypre"))`, as
/// `PetscOptionsInsertString` reads it: a name is a token starting with `-` followed by
/// a non-digit; the token after a name is its value unless it is a name itself (so
/// `-x -1.5` gives `-x = -1.5`). Whitespace separates tokens (no quoting); a value with
/// no name before it is dropped.
pub fn parse_option_string(options: &str) -> Vec<(String, Option<String>)> {
    let is_name = |t: &str| {
        t.strip_prefix('-')
            .and_then(|rest| rest.chars().next())
            .is_some_and(|c| !(c.is_ascii_digit() || c == '.'))
    };
    let mut out = Vec::new();
    let mut tokens = options.split_whitespace().peekable();
    while let Some(t) = tokens.next() {
        if !is_name(t) {
            continue;
        }
        let value = tokens.next_if(|v| !is_name(v)).map(str::to_owned);
        out.push((t.to_owned(), value));
    }
    out
}

/// Removes `name` from the database (`PetscOptionsClearValue`).
pub fn options_clear(name: &str) -> Result<(), LinalgError> {
    let n = cstring(name)?;
    petsc_call!(ffi::PetscOptionsClearValue(
        std::ptr::null_mut(),
        n.as_ptr()
    ))
}

/// All pressure-Poisson defaults for options prefix `prefix` (e.g. `"p_"`), whether set
/// or not. See the module doc for the choice.
pub fn poisson_options(prefix: &str) -> Vec<(String, Option<String>)> {
    [
        ("ksp_type", "cg"),
        ("ksp_rtol", "1e-10"),
        ("pc_type", "hypre"),
        ("pc_hypre_type", "boomeramg"),
        ("pc_hypre_boomeramg_strong_threshold", "0.5"),
        ("pc_hypre_boomeramg_coarsen_type", "HMIS"),
        ("pc_hypre_boomeramg_interp_type", "ext+i"),
        ("pc_hypre_boomeramg_P_max", "4"),
        ("pc_hypre_boomeramg_agg_nl", "1"),
        ("pc_hypre_boomeramg_relax_type_down", "SOR/Jacobi"),
        ("pc_hypre_boomeramg_relax_type_up", "backward-SOR/Jacobi"),
    ]
    .iter()
    .map(|(k, v)| (format!("-{prefix}{k}"), Some((*v).to_owned())))
    .collect()
}

/// The pressure-Poisson defaults of [`poisson_options`] that are not set yet in the
/// database, so that `options_insert(&default_poisson_options("p_"))` never overrides
/// the command line or the case file. Needs a live [`Session`](super::Session).
pub fn default_poisson_options(prefix: &str) -> Vec<(String, Option<String>)> {
    poisson_options(prefix)
        .into_iter()
        .filter(|(name, _)| !options_has(name))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(k: &str, v: Option<&str>) -> (String, Option<String>) {
        (k.to_owned(), v.map(str::to_owned))
    }

    #[test]
    fn option_strings_split_like_petsc() {
        assert_eq!(
            parse_option_string("  -ksp_type cg -ksp_monitor\t-pc_type hypre -x -1.5 -y .5 7 "),
            vec![
                pair("-ksp_type", Some("cg")),
                pair("-ksp_monitor", None),
                pair("-pc_type", Some("hypre")),
                pair("-x", Some("-1.5")),
                pair("-y", Some(".5")),
            ]
        );
        assert!(parse_option_string("").is_empty());
        assert_eq!(
            parse_option_string("-a -b"),
            vec![pair("-a", None), pair("-b", None)]
        );
    }

    #[test]
    fn options_all_lists_inserted_options() {
        let _s = super::super::test_session();
        options_insert(&[
            pair("-all_test_value", Some("42")),
            pair("-all_test_flag", None),
        ])
        .expect("insert");
        let all = options_all().expect("PetscOptionsGetAll");
        assert!(
            all.contains(&pair("-all_test_value", Some("42"))),
            "{all:?}"
        );
        assert!(all.contains(&pair("-all_test_flag", None)), "{all:?}");
        assert!(all.contains(&pair("-malloc_debug", None)), "{all:?}");
        options_clear("-all_test_value").expect("clear");
        options_clear("-all_test_flag").expect("clear");
    }
}
