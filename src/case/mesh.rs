//! `[mesh]`: the mesh file (`.msh`, or `.geo` meshed with gmsh and its `-setnumber`
//! parameters), periodic patch pairs and boxes of local refinement. The file must exist
//! and be `.msh` or `.geo`; a case with `[poisson]` or `[flow]` needs the section.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use super::{CaseError, CaseFile, InvalidFn};

/// `[mesh]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MeshSection {
    /// Mesh file, `.msh` (gmsh 4.1) or `.geo` (meshed with `gmsh -3`), relative to the
    /// case file.
    #[schemars(with = "String")]
    pub file: Spanned<String>,
    /// Numbers passed to gmsh with `-setnumber` when meshing a `.geo` file, by name
    /// [units the `.geo` file gives them, usually - or m].
    #[serde(default)]
    pub parameters: BTreeMap<String, f64>,
    /// Periodic patch pairs, e.g. `[["xmin", "xmax"]]` (default none).
    #[serde(default)]
    pub periodic: Vec<[String; 2]>,
    /// Local refinement of a hexahedral mesh (`[[mesh.refine]]` tables `min`, `max`,
    /// `level`): the cells overlapping each box split `level` times, face neighbours kept
    /// within one level ([`crate::mesh::refine`]).
    #[serde(default)]
    pub refine: Vec<crate::mesh::refine::RefineBox>,
}

/// `[mesh]` checked: the mesh file resolved against the case directory `dir` and its
/// extension (empty paths when the case has no mesh).
pub(super) fn resolve(
    parsed: &CaseFile,
    dir: &Path,
    invalid: &InvalidFn<'_>,
) -> Result<(PathBuf, String), CaseError> {
    let (mesh_file, ext) = match &parsed.mesh {
        None => {
            if parsed.poisson.is_some() || parsed.flow.is_some() {
                return Err(invalid(
                    0..0,
                    "mesh",
                    "[poisson] and [flow] need a [mesh] section".into(),
                ));
            }
            (PathBuf::new(), String::new())
        }
        Some(mesh) => {
            let mesh_name = mesh.file.get_ref();
            if mesh_name.is_empty() {
                return Err(invalid(
                    mesh.file.span(),
                    "mesh.file",
                    "must name a .msh or .geo file".into(),
                ));
            }
            let mesh_file = dir.join(mesh_name);
            if !mesh_file.is_file() {
                return Err(invalid(
                    mesh.file.span(),
                    "mesh.file",
                    format!("mesh file {} does not exist", mesh_file.display()),
                ));
            }
            let ext = mesh_file
                .extension()
                .and_then(|e| e.to_str())
                .unwrap_or("")
                .to_string();
            if ext != "msh" && ext != "geo" {
                return Err(invalid(
                    mesh.file.span(),
                    "mesh.file",
                    format!("{} is neither .msh nor .geo", mesh_file.display()),
                ));
            }
            (mesh_file, ext)
        }
    };
    Ok((mesh_file, ext))
}
