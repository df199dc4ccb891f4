//! Setting a run up: the mesh file (a `.geo` meshed by gmsh on rank 0, cached by content
//! and parameters), the distributed mesh with its periodic pairs and static refinement,
//! the solvers' PETSc options, the output folder.
//!
//! PETSc options, strongest first: prefixed options on the command line
//! (`-u_pc_type gamg`); unprefixed command-line options (`-pc_type gamg`), which apply to
//! every solver; the case's `[solver.<field>]`; the defaults
//! ([`crate::linalg::default_poisson_options`]).

use std::collections::BTreeMap;
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};

use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::traits::*;

use crate::case::Case;
use crate::error::SimError;
use crate::io::Summary;
use crate::linalg::{self, LinalgError};
use crate::mesh::{Mesh, MeshError};

/// Writes `summary.json` into `out` on rank 0.
pub fn write_summary(summary: &Summary, out: &Path, rank: i32) -> Result<(), SimError> {
    if rank == 0 {
        summary.write(out).map_err(|source| SimError::Io {
            path: out.join("summary.json").display().to_string(),
            source,
        })?;
    }
    Ok(())
}

/// The default output folder of a case: `out/<case folder>[-<file stem>]`.
pub fn default_out_dir(case: &Path) -> PathBuf {
    let stem = case.file_stem().and_then(|s| s.to_str()).unwrap_or("case");
    let dir = case
        .canonicalize()
        .ok()
        .and_then(|p| {
            p.parent()
                .and_then(|d| d.file_name())
                .map(|d| d.to_string_lossy().into_owned())
        })
        .unwrap_or_else(|| "case".into());
    if stem == "case" {
        PathBuf::from("out").join(dir)
    } else {
        PathBuf::from("out").join(format!("{dir}-{stem}"))
    }
}

fn geo_cache_path(geo: &Path, text: &str, params: &BTreeMap<String, f64>) -> PathBuf {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    text.hash(&mut h);
    for (k, v) in params {
        k.hash(&mut h);
        v.to_bits().hash(&mut h);
    }
    let stem = geo.file_stem().and_then(|s| s.to_str()).unwrap_or("mesh");
    let tag: String = params.iter().map(|(k, v)| format!("_{k}{v}")).collect();
    let base = std::env::var_os("MENISCUS_MESH_CACHE")
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("meniscus-meshes"));
    base.join(format!("{stem}{tag}_{:016x}.msh", h.finish()))
}

/// The file name of the mesh a case reads — the `.msh` itself, or the cached file its
/// `.geo` and parameters give — without meshing; `None` if the `.geo` cannot be read.
pub fn mesh_file_name(case: &Case) -> Option<std::ffi::OsString> {
    let file = &case.mesh_file;
    let path = if file.extension().and_then(|e| e.to_str()) == Some("geo") {
        let text = std::fs::read_to_string(file).ok()?;
        geo_cache_path(file, &text, &case.mesh_parameters)
    } else {
        file.clone()
    };
    path.file_name().map(|n| n.to_os_string())
}

/// The `.msh` file of a case: the file itself, or its `.geo` meshed by gmsh (rank 0,
/// cached by content and parameters). Collective.
pub fn mesh_file(case: &Case, comm: &SimpleCommunicator) -> Result<PathBuf, SimError> {
    let file = &case.mesh_file;
    if file.extension().and_then(|e| e.to_str()) != Some("geo") {
        return Ok(file.clone());
    }
    let geo_text = std::fs::read_to_string(file).map_err(|e| MeshError::Generate {
        file: file.display().to_string(),
        message: e.to_string(),
    })?;
    let out = geo_cache_path(file, &geo_text, &case.mesh_parameters);
    let mut status: i32 = 0;
    let mut message = String::new();
    if comm.rank() == 0 && !out.is_file() {
        if let Some(dir) = out.parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        let tmp = out.with_extension(format!("{}.tmp.msh", std::process::id()));
        let mut cmd = std::process::Command::new("gmsh");
        cmd.arg("-3").arg(file);
        for (k, v) in &case.mesh_parameters {
            cmd.arg("-setnumber").arg(k).arg(v.to_string());
        }
        cmd.args(["-format", "msh41", "-bin", "-v", "2", "-o"])
            .arg(&tmp);
        match cmd.output() {
            Err(e) => {
                status = 1;
                message = format!("cannot run gmsh ({e}); install it (ci/setup.sh)");
            }
            Ok(o) if !o.status.success() || !tmp.is_file() => {
                status = 1;
                message = String::from_utf8_lossy(&o.stderr).trim().to_string()
                    + String::from_utf8_lossy(&o.stdout).trim();
            }
            Ok(_) => {
                if let Err(e) = std::fs::rename(&tmp, &out) {
                    status = 1;
                    message = e.to_string();
                }
            }
        }
    }
    comm.process_at_rank(0).broadcast_into(&mut status);
    if status != 0 {
        return Err(MeshError::Generate {
            file: file.display().to_string(),
            message: if comm.rank() == 0 {
                message
            } else {
                "see rank 0".into()
            },
        }
        .into());
    }
    Ok(out)
}

/// Reads and distributes the case's mesh (with its periodic pairs). Collective.
pub fn load_mesh(case: &Case, comm: &SimpleCommunicator) -> Result<Mesh, SimError> {
    let file = mesh_file(case, comm)?;
    load_distributed(case, &file, comm)
}

/// Sets the PETSc options of one solver (see the module doc for the precedence).
/// `defaults` apply last, where nothing else set the option.
pub fn configure_solver(
    case: &Case,
    field: &str,
    prefix: &str,
    variant: Option<&str>,
    defaults: &[(String, Option<String>)],
) -> Result<(), LinalgError> {
    let set_if_absent = |name: &str, value: &Option<String>| -> Result<(), LinalgError> {
        if !linalg::options_has(name) {
            linalg::options_insert(&[(name.to_string(), value.clone())])?;
        }
        Ok(())
    };
    // A variant's own options win over everything else for its prefix.
    if let Some(v) = variant {
        for (k, val) in linalg::parse_option_string(v) {
            let name = format!("-{prefix}{}", k.trim_start_matches('-'));
            linalg::options_insert(&[(name, val)])?;
        }
    }
    for (k, val) in linalg::options_all()? {
        let bare = k.trim_start_matches('-');
        let solver_key = ["ksp_", "pc_", "mat_", "mg_"]
            .iter()
            .any(|p| bare.starts_with(p));
        if solver_key {
            set_if_absent(&format!("-{prefix}{bare}"), &val)?;
        }
    }
    for (k, val) in case.solver_options(field, prefix) {
        set_if_absent(&k, &val)?;
    }
    for (k, val) in defaults {
        set_if_absent(k, val)?;
    }
    Ok(())
}

/// Creates the output folder `out` on rank 0 (collective).
pub fn create_out(out: &Path, comm: &SimpleCommunicator) -> Result<(), SimError> {
    if comm.rank() == 0 {
        std::fs::create_dir_all(out).map_err(|source| SimError::Io {
            path: out.display().to_string(),
            source,
        })?;
    }
    comm.barrier();
    Ok(())
}

/// `<ksp>+<pc>` of the solver with options prefix `prefix`.
pub fn solver_name(prefix: &str) -> String {
    let ksp = linalg::options_get_string(&format!("-{prefix}ksp_type")).unwrap_or_default();
    let pc = linalg::options_get_string(&format!("-{prefix}pc_type")).unwrap_or_default();
    format!("{ksp}+{pc}")
}

/// PETSc options of the solvers a case builds: momentum `U_` (BiCGStab + block
/// Jacobi/ILU), pressure `p_` (CG + BoomerAMG, true-residual norm so that the continuity
/// error is what the tolerance bounds), and with the resolved coupling its correction
/// `phi_r_`, and with evaporation the liquid's velocity potential `psi_` (and the vapour
/// `Y_`).
pub fn configure_solvers(case: &Case) -> Result<(), SimError> {
    if case.flow.is_none() {
        return Ok(());
    }
    let opt = |k: &str, v: &str| (k.to_string(), Some(v.to_string()));
    let u_defaults = [
        opt("-U_ksp_type", "bcgs"),
        opt("-U_pc_type", "bjacobi"),
        opt("-U_ksp_rtol", "1e-8"),
    ];
    let forced = case
        .file
        .coupling
        .as_ref()
        .is_some_and(|c| c.forcing == crate::case::ForcingKind::Implicit);
    // With resolved particles the coupling correction (Eq. 42, its own rtol 1e-10)
    // follows every flow step and makes the flux divergence free whatever the pressure
    // left: 1e-6 there halved the pressure time of the DKT case (58k cells, 5 steps:
    // 6.9 s -> 3.8 s, the correction 3.7 s -> 4.4 s; particle velocity changed by 2e-8).
    // Not in a two-phase flow, though: the correction removes the divergence a loose
    // pressure leaves, not its force imbalance, which in the light phase is a current
    // (a sphere held across a water/air interface, 8 cells per diameter: 1.6e-7 m/s in
    // the air at 1e-6, 8e-14 at 1e-12).
    let loose = forced && case.free_surface.is_none();
    let mut p_defaults = vec![
        opt("-p_ksp_norm_type", "unpreconditioned"),
        opt("-p_ksp_rtol", if loose { "1e-6" } else { "1e-12" }),
    ];
    if forced {
        // Nearly rigid forced cells make the pressure matrix nearly singular in blocks;
        // BoomerAMG then returned indefinite preconditioners now and then on graded
        // meshes (CG: DIVERGED_INDEFINITE_PC, GMRES: breakdown). Smoothed aggregation
        // with Chebyshev smoothing stays SPD.
        p_defaults.push(opt("-p_pc_type", "gamg"));
    } else {
        p_defaults.extend(linalg::poisson_options("p_"));
    }
    configure_solver(case, "U", "U_", None, &u_defaults)?;
    configure_solver(case, "p", "p_", None, &p_defaults)?;
    if case.file.coupling.is_some() {
        // The correction is a plain Laplacian (constant matrix, its hierarchy built
        // once): CG + BoomerAMG with the pressure defaults, 19 iterations a step against
        // GAMG's 33 at rtol 1e-10 (drag case 5, 206k cells: correction 12.3 s -> 7.2 s
        // over 11 steps, the whole step 24.6 s -> 18.4 s, the particle velocity equal to
        // 1e-14). Should BoomerAMG turn indefinite in round-off on the implicit forcing's
        // small right-hand sides, `Projection::correct` switches to GAMG for the rest of
        // the run.
        let phi_r_defaults = linalg::poisson_options("phi_r_");
        configure_solver(case, "phi_r", "phi_r_", None, &phi_r_defaults)?;
    }
    if case.file.evaporation.is_some() {
        // The liquid's velocity potential: a constant Laplacian, as the correction's, to
        // the pressure's tolerance (what it leaves in the liquid's flux unbalances alpha).
        let mut psi_defaults = vec![
            opt("-psi_ksp_norm_type", "unpreconditioned"),
            opt("-psi_ksp_rtol", "1e-12"),
        ];
        psi_defaults.extend(linalg::poisson_options("psi_"));
        configure_solver(case, "psi", "psi_", None, &psi_defaults)?;
    }
    if case
        .file
        .evaporation
        .as_ref()
        .is_some_and(|e| e.vapour.is_some())
    {
        // The vapour: an advection-diffusion matrix that changes every step (the gas's
        // cells and flux), non-symmetric: BiCGStab + block Jacobi/ILU, as the momentum,
        // to a tolerance below the interface fluxes' accuracy.
        let y_defaults = [
            opt("-Y_ksp_type", "bcgs"),
            opt("-Y_pc_type", "bjacobi"),
            opt("-Y_ksp_rtol", "1e-10"),
        ];
        configure_solver(case, "Y", "Y_", None, &y_defaults)?;
    }
    Ok(())
}

/// Reads and distributes the mesh with the case's periodic pairs.
pub fn load_distributed(
    case: &Case,
    msh: &Path,
    comm: &SimpleCommunicator,
) -> Result<Mesh, SimError> {
    let pairs: Vec<crate::mesh::periodic::PeriodicPair> = case
        .file
        .mesh
        .iter()
        .flat_map(|m| m.periodic.iter())
        .map(|[a, b]| crate::mesh::periodic::PeriodicPair::new(a, b))
        .collect();
    let boxes: &[crate::mesh::refine::RefineBox] =
        case.file.mesh.as_ref().map_or(&[], |m| &m.refine[..]);
    if boxes.is_empty() {
        return Ok(Mesh::read_periodic(msh, comm, &pairs)?);
    }
    let raw = crate::mesh::gmsh::read_gmsh(msh).map_err(MeshError::from)?;
    let raw = crate::mesh::refine::refine(&raw, boxes)
        .map_err(|e| SimError::Input(format!("{}: {e}", case.path.display())))?;
    Ok(Mesh::distribute_periodic(&raw, comm, &pairs)?)
}
