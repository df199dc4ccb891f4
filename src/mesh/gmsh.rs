//! Reader for gmsh `.msh` files, format 4.1, ASCII or binary, into a [`RawMesh`].
//!
//! Parsing is done by `mshio` 0.4.2 (`$MeshFormat`, `$Entities`, `$Nodes`, `$Elements`); the
//! `$PhysicalNames` section, which `mshio` skips, is read here (it is ASCII even in binary
//! files and precedes `$Entities`/`$Nodes`). The mapping to the solver's vocabulary:
//!
//! - 3D elements of gmsh types 4, 5, 6, 7 (first-order tetrahedron, hexahedron, prism,
//!   pyramid) become cells, whether or not their volume is in a physical group (volume groups
//!   are not used yet). Any other 3D element type is an error.
//! - 2D elements of types 2 and 3 (triangle, quadrangle) on a surface entity that belongs to a
//!   2D physical group become boundary faces; the group is the patch, named by
//!   `$PhysicalNames`, or `patch_<tag>` when unnamed. Groups with the same name are one patch.
//!   A surface in two differently named 2D groups is an error (a face has one patch). Surface
//!   elements outside any 2D group are skipped: gmsh writes only elements of physical groups
//!   unless `Mesh.SaveAll=1`, and the topology code reports boundary faces lacking a patch.
//!   Nor is adjacency checked here: a patch surface that is interior (its faces shared by two
//!   cells) or listed twice in its group is passed on as is.
//! - 0D and 1D elements are ignored.
//! - Node tags may be sparse or out of order; nodes are numbered densely from 0 in file
//!   order. The tags are read here from `$Nodes` (ASCII or binary): `mshio` keeps them only
//!   when they are sparse, and gmsh 4.8.4 does write contiguous tags out of file order (seen
//!   on a pyramid mesh), which the k-th-node-has-tag-`min + k` reading would scramble.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use mshio::{ElementType, MshFile};

use super::raw::{CellKind, RawBoundaryFace, RawCell, RawMesh, Vec3};

/// Errors of [`read_gmsh`]; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum GmshError {
    /// The file does not exist or cannot be read.
    #[error("cannot read mesh file {}: {source}", .path.display())]
    Io {
        /// File asked for.
        path: PathBuf,
        /// Underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file does not start with a `$MeshFormat` section.
    #[error("{}: not a gmsh mesh file (no $MeshFormat header at the start)", .path.display())]
    NotMsh {
        /// File read.
        path: PathBuf,
    },
    /// The file is a gmsh mesh of a format version other than 4.1.
    #[error(
        "{}: msh version {version} is not supported; re-export with `gmsh -format msh41`",
        .path.display()
    )]
    UnsupportedVersion {
        /// File read.
        path: PathBuf,
        /// Version string from `$MeshFormat`.
        version: String,
    },
    /// The content does not follow the msh 4.1 format.
    #[error("{}: invalid msh 4.1 content: {message}", .path.display())]
    Parse {
        /// File read.
        path: PathBuf,
        /// What went wrong, and where.
        message: String,
    },
    /// A 3D element, or a 2D element of a patch, is of a type the solver does not handle.
    #[error(
        "{}: element {element_tag} is a {type_name} (type {type_id}); only first-order \
         tetrahedra, hexahedra, prisms and pyramids (with triangle and quadrangle boundary \
         faces) are supported; re-mesh with `-order 1`",
        .path.display()
    )]
    UnsupportedElement {
        /// File read.
        path: PathBuf,
        /// gmsh tag of the first element of that type met.
        element_tag: usize,
        /// gmsh element type id.
        type_id: i32,
        /// gmsh element name, e.g. "10-node tetrahedron".
        type_name: String,
    },
    /// The file holds no 3D element.
    #[error(
        "{}: no volume elements (tetrahedra, hexahedra, prisms, pyramids); mesh with `gmsh -3` \
         and put the volumes in a physical group (gmsh saves only elements of physical groups \
         unless Mesh.SaveAll=1)",
        .path.display()
    )]
    NoVolumeElements {
        /// File read.
        path: PathBuf,
    },
    /// An element references a node tag absent from `$Nodes`.
    #[error(
        "{}: element {element_tag} references node {node_tag}, which $Nodes does not define",
        .path.display()
    )]
    UndefinedNode {
        /// File read.
        path: PathBuf,
        /// gmsh element tag.
        element_tag: usize,
        /// Missing gmsh node tag.
        node_tag: u64,
    },
    /// A surface entity belongs to two 2D physical groups with different names.
    #[error(
        "{}: surface {surface_tag} is in two 2D physical groups, \"{first}\" and \"{second}\"; \
         a boundary face can belong to one patch only",
        .path.display()
    )]
    AmbiguousPatch {
        /// File read.
        path: PathBuf,
        /// gmsh surface entity tag.
        surface_tag: i32,
        /// One patch name.
        first: String,
        /// The other patch name.
        second: String,
    },
}

/// Reads a gmsh msh 4.1 file (ASCII or binary).
///
/// Cells keep the order of the file, boundary faces too; patches are ordered by physical tag.
pub fn read_gmsh(path: &Path) -> Result<RawMesh, GmshError> {
    let bytes = std::fs::read(path).map_err(|source| GmshError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let format = read_format(path, &bytes)?;
    let names = physical_names(path, &bytes)?;
    let msh = mshio::parse_msh_bytes(&bytes).map_err(|e| GmshError::Parse {
        path: path.to_path_buf(),
        message: describe_parse_error(&bytes, format.binary, &e),
    })?;
    let tags = match &msh.data.nodes {
        Some(nodes) => node_tags(&bytes, format, nodes).map_err(|message| GmshError::Parse {
            path: path.to_path_buf(),
            message: format!("in $Nodes: {message}"),
        })?,
        None => Vec::new(),
    };
    build(path, &msh, &tags, &names)
}

/// Encoding of a msh 4.1 file, from `$MeshFormat`.
#[derive(Clone, Copy, Debug)]
struct Format {
    binary: bool,
    /// Bytes of a `size_t` in binary files.
    size_t_size: usize,
    little_endian: bool,
}

/// Checks `$MeshFormat` for version 4.1 and reads the encoding.
fn read_format(path: &Path, bytes: &[u8]) -> Result<Format, GmshError> {
    let not_msh = || GmshError::NotMsh {
        path: path.to_path_buf(),
    };
    let start = bytes
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .ok_or_else(not_msh)?;
    let line_end = |from: usize| {
        bytes[from..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |i| from + i)
    };
    let first_end = line_end(start);
    if bytes[start..first_end].trim_ascii() != b"$MeshFormat" {
        return Err(not_msh());
    }
    let format_start = (first_end + 1).min(bytes.len());
    let format_end = line_end(format_start);
    let line = String::from_utf8_lossy(&bytes[format_start..format_end]);
    let mut tokens = line.split_ascii_whitespace();
    let version = tokens.next().ok_or_else(not_msh)?;
    if version.parse::<f64>().ok() != Some(4.1) {
        return Err(GmshError::UnsupportedVersion {
            path: path.to_path_buf(),
            version: version.to_string(),
        });
    }
    let binary = tokens.next() == Some("1");
    let size_t_size = tokens.next().and_then(|t| t.parse().ok()).unwrap_or(8);
    // Binary files follow the format line with the int 1, in the writer's byte order.
    let one = bytes.get(format_end + 1..format_end + 5);
    let little_endian = !binary || one != Some(&[0, 0, 0, 1][..]);
    Ok(Format {
        binary,
        size_t_size,
        little_endian,
    })
}

/// Physical group names keyed by (dimension, tag), from `$PhysicalNames` if present.
fn physical_names(path: &Path, bytes: &[u8]) -> Result<HashMap<(i32, i32), String>, GmshError> {
    let mut names = HashMap::new();
    // The section precedes $Entities and $Nodes, the first binary data of a binary file, so a
    // match before them cannot be binary content.
    let end = [b"\n$Entities".as_slice(), b"\n$Nodes"]
        .iter()
        .filter_map(|tag| find(bytes, tag))
        .min()
        .unwrap_or(bytes.len());
    let Some(start) = find(&bytes[..end], b"\n$PhysicalNames") else {
        return Ok(names);
    };
    let bad = |what: String| GmshError::Parse {
        path: path.to_path_buf(),
        message: format!("in $PhysicalNames: {what}"),
    };
    let section = &bytes[start + 1..];
    let section_end = find(section, b"$EndPhysicalNames")
        .map_or(section.len(), |i| i + b"$EndPhysicalNames".len());
    let text = String::from_utf8_lossy(&section[..section_end]);
    let mut lines = text.lines().map(str::trim).skip(1);
    let count: usize = lines
        .next()
        .and_then(|l| l.parse().ok())
        .ok_or_else(|| bad("expected the number of names".to_string()))?;
    for _ in 0..count {
        let line = lines
            .next()
            .ok_or_else(|| bad(format!("expected {count} names")))?;
        let mut parts = line.splitn(3, char::is_whitespace);
        let dim = parts.next().and_then(|s| s.parse::<i32>().ok());
        let tag = parts.next().and_then(|s| s.parse::<i32>().ok());
        let name = parts.next().map(|s| s.trim().trim_matches('"').to_string());
        match (dim, tag, name) {
            (Some(dim), Some(tag), Some(name)) => {
                names.insert((dim, tag), name);
            }
            _ => return Err(bad(format!("expected `dim tag \"name\"`, found `{line}`"))),
        }
    }
    if lines.next() != Some("$EndPhysicalNames") {
        return Err(bad("expected $EndPhysicalNames".to_string()));
    }
    Ok(names)
}

fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

/// A short message from mshio's error backtrace (its `Display` appends a hex dump of the whole
/// rest of the file).
fn describe_parse_error(bytes: &[u8], binary: bool, err: &mshio::MshParserError<&[u8]>) -> String {
    let backtrace = err.filtered_backtrace();
    let Some((rest, kind)) = backtrace.first() else {
        return "unknown parse error".to_string();
    };
    let offset = bytes.len().saturating_sub(rest.len());
    let place = if binary {
        format!("byte {offset}")
    } else {
        let line = bytes[..offset].iter().filter(|&&b| b == b'\n').count() + 1;
        format!("line {line}")
    };
    let what = match kind.context() {
        Some(c) => format!("cannot read {c}"),
        None => kind.to_string(),
    };
    let within: Vec<String> = backtrace[1..]
        .iter()
        .rev()
        .map(|(_, k)| k.context().map_or_else(|| k.to_string(), str::to_string))
        .collect();
    if within.is_empty() {
        format!("{what} at {place}")
    } else {
        format!("{what} at {place} (in {})", within.join(" > "))
    }
}

type Msh = MshFile<u64, i32, f64>;

/// Byte offset just past the line `$<name>` (first occurrence), if any.
fn section_start(bytes: &[u8], name: &[u8]) -> Option<usize> {
    let mut from = 0;
    while let Some(i) = find(&bytes[from..], name) {
        let at = from + i;
        let after = &bytes[at + name.len()..];
        let line_start = at == 0 || bytes[at - 1] == b'\n';
        if line_start && after.starts_with(b"\n") {
            return Some(at + name.len() + 1);
        }
        if line_start && after.starts_with(b"\r\n") {
            return Some(at + name.len() + 2);
        }
        from = at + 1;
    }
    None
}

/// Node tags in file order, read from `$Nodes` directly.
///
/// mshio 0.4.2 drops the tags when they are contiguous (`max - min + 1 == count`) and gmsh
/// does write contiguous tags out of file order (gmsh 4.8.4, `mixed_box.geo` at N = 32), so
/// assuming `min + k` for the k-th node would scramble cells. The block layout is checked
/// against what mshio parsed, which also guards against matching `$Nodes` inside binary data.
fn node_tags(
    bytes: &[u8],
    format: Format,
    nodes: &mshio::Nodes<u64, i32, f64>,
) -> Result<Vec<u64>, String> {
    let start = section_start(bytes, b"$Nodes").ok_or("section not found")?;
    let mut tags = Vec::with_capacity(nodes.num_nodes as usize);
    let mismatch = || "block layout differs from the parsed one".to_string();
    let expected_header = [
        nodes.node_blocks.len() as u64,
        nodes.num_nodes,
        nodes.min_node_tag,
        nodes.max_node_tag,
    ];
    if format.binary {
        let mut r = BinReader {
            bytes: &bytes[start..],
            pos: 0,
            format,
        };
        let header = [r.size_t()?, r.size_t()?, r.size_t()?, r.size_t()?];
        if header != expected_header {
            return Err(mismatch());
        }
        for block in &nodes.node_blocks {
            let (dim, tag, _parametric, n) = (r.int()?, r.int()?, r.int()?, r.size_t()?);
            if (dim, tag, n) != (block.entity_dim, block.entity_tag, block.nodes.len() as u64) {
                return Err(mismatch());
            }
            for _ in 0..n {
                tags.push(r.size_t()?);
            }
            r.skip(block.nodes.len() * 3 * 8)?;
        }
    } else {
        let end = find(&bytes[start..], b"$EndNodes").map_or(bytes.len(), |i| start + i);
        let text = std::str::from_utf8(&bytes[start..end]).map_err(|e| e.to_string())?;
        let mut tokens = text.split_ascii_whitespace();
        let header = [
            next_u64(&mut tokens, "block count")?,
            next_u64(&mut tokens, "node count")?,
            next_u64(&mut tokens, "min tag")?,
            next_u64(&mut tokens, "max tag")?,
        ];
        if header != expected_header {
            return Err(mismatch());
        }
        for block in &nodes.node_blocks {
            let (dim, tag) = (
                next_u64(&mut tokens, "entity dimension")?,
                next_u64(&mut tokens, "entity tag")?,
            );
            let (_parametric, n) = (
                next_u64(&mut tokens, "parametric flag")?,
                next_u64(&mut tokens, "block node count")?,
            );
            let same = i64::try_from(dim).ok() == Some(i64::from(block.entity_dim))
                && i64::try_from(tag).ok() == Some(i64::from(block.entity_tag))
                && n == block.nodes.len() as u64;
            if !same {
                return Err(mismatch());
            }
            for _ in 0..n {
                tags.push(next_u64(&mut tokens, "node tag")?);
            }
            // Coordinates: three per node (mshio rejects parametric nodes).
            for _ in 0..3 * n {
                tokens.next().ok_or("unexpected end of section")?;
            }
        }
    }
    Ok(tags)
}

/// Next token as an unsigned integer; `what` names it for the message.
fn next_u64<'a>(tokens: &mut impl Iterator<Item = &'a str>, what: &str) -> Result<u64, String> {
    let t = tokens.next().ok_or_else(|| format!("expected {what}"))?;
    t.parse::<u64>()
        .map_err(|_| format!("expected {what}, found `{t}`"))
}

/// Cursor over binary msh data.
struct BinReader<'a> {
    bytes: &'a [u8],
    pos: usize,
    format: Format,
}

impl BinReader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        let out = self
            .bytes
            .get(self.pos..self.pos + n)
            .ok_or("unexpected end of file")?;
        self.pos += n;
        Ok(out)
    }

    fn skip(&mut self, n: usize) -> Result<(), String> {
        self.take(n).map(|_| ())
    }

    fn uint(&mut self, size: usize) -> Result<u64, String> {
        let little = self.format.little_endian;
        let b = self.take(size)?;
        let mut v = 0u64;
        for k in 0..size {
            let byte = if little { b[size - 1 - k] } else { b[k] };
            v = (v << 8) | u64::from(byte);
        }
        Ok(v)
    }

    fn size_t(&mut self) -> Result<u64, String> {
        match self.format.size_t_size {
            4 | 8 => self.uint(self.format.size_t_size),
            n => Err(format!("unsupported size_t size {n}")),
        }
    }

    fn int(&mut self) -> Result<i32, String> {
        // Two's complement reinterpretation of the 4 bytes.
        Ok(self.uint(4)? as u32 as i32)
    }
}

/// gmsh tag -> dense 0-based node index.
enum NodeIndex {
    /// `slots[tag - min]`, `usize::MAX` where undefined.
    Dense {
        min: u64,
        slots: Vec<usize>,
    },
    Sparse(HashMap<u64, usize>),
}

impl NodeIndex {
    fn new(tags: &[u64]) -> Result<Self, u64> {
        let (Some(&min), Some(&max)) = (tags.iter().min(), tags.iter().max()) else {
            return Ok(NodeIndex::Sparse(HashMap::new()));
        };
        let span = usize::try_from(max - min)
            .ok()
            .filter(|&s| s < 4 * tags.len() + 1024);
        if let Some(span) = span {
            let mut slots = vec![usize::MAX; span + 1];
            for (i, &t) in tags.iter().enumerate() {
                let slot = &mut slots[(t - min) as usize];
                if *slot != usize::MAX {
                    return Err(t);
                }
                *slot = i;
            }
            Ok(NodeIndex::Dense { min, slots })
        } else {
            let mut map = HashMap::with_capacity(tags.len());
            for (i, &t) in tags.iter().enumerate() {
                if map.insert(t, i).is_some() {
                    return Err(t);
                }
            }
            Ok(NodeIndex::Sparse(map))
        }
    }

    fn get(&self, tag: u64) -> Option<usize> {
        match self {
            NodeIndex::Dense { min, slots } => {
                let i = usize::try_from(tag.checked_sub(*min)?).ok()?;
                slots.get(i).copied().filter(|&k| k != usize::MAX)
            }
            NodeIndex::Sparse(map) => map.get(&tag).copied(),
        }
    }
}

/// gmsh element name for a type, e.g. "10-node tetrahedron".
fn element_type_name(t: ElementType) -> String {
    let fixed = match t as i32 {
        1 => "2-node line",
        2 => "3-node triangle",
        3 => "4-node quadrangle",
        4 => "4-node tetrahedron",
        5 => "8-node hexahedron",
        6 => "6-node prism",
        7 => "5-node pyramid",
        8 => "3-node line",
        9 => "6-node triangle",
        10 => "9-node quadrangle",
        11 => "10-node tetrahedron",
        12 => "27-node hexahedron",
        13 => "18-node prism",
        14 => "14-node pyramid",
        15 => "1-node point",
        16 => "8-node quadrangle",
        17 => "20-node hexahedron",
        18 => "15-node prism",
        19 => "13-node pyramid",
        _ => "",
    };
    if !fixed.is_empty() {
        return fixed.to_string();
    }
    let debug = format!("{t:?}");
    let family = [
        ("Tet", "tetrahedron"),
        ("Hex", "hexahedron"),
        ("Pri", "prism"),
        ("Pyr", "pyramid"),
        ("Tri", "triangle"),
        ("Qua", "quadrangle"),
        ("Lin", "line"),
        ("Polyg", "polygon"),
        ("Polyh", "polyhedron"),
    ]
    .iter()
    .find(|(prefix, _)| debug.starts_with(prefix))
    .map_or("element", |(_, name)| name);
    match t.nodes() {
        Ok(n) => format!("{n}-node {family} ({debug})"),
        Err(()) => format!("{family} ({debug})"),
    }
}

fn build(
    path: &Path,
    msh: &Msh,
    tags: &[u64],
    names: &HashMap<(i32, i32), String>,
) -> Result<RawMesh, GmshError> {
    let nodes: Vec<Vec3> = msh.data.nodes.as_ref().map_or_else(Vec::new, |n| {
        n.node_blocks
            .iter()
            .flat_map(|b| b.nodes.iter().map(|p| Vec3::new(p.x, p.y, p.z)))
            .collect()
    });
    debug_assert_eq!(nodes.len(), tags.len());
    let index = NodeIndex::new(tags).map_err(|tag| GmshError::Parse {
        path: path.to_path_buf(),
        message: format!("node tag {tag} is defined twice"),
    })?;

    // Patches: every 2D physical tag, named or used by a surface, ordered by tag.
    let surfaces = msh
        .data
        .entities
        .as_ref()
        .map_or(&[][..], |e| &e.surfaces[..]);
    let mut group_tags: Vec<i32> = names
        .keys()
        .filter(|(dim, _)| *dim == 2)
        .map(|&(_, tag)| tag)
        .chain(
            surfaces
                .iter()
                .flat_map(|s| s.physical_tags.iter().map(|t| t.abs())),
        )
        .collect();
    group_tags.sort_unstable();
    group_tags.dedup();
    let mut patches: Vec<String> = Vec::new();
    let mut patch_of_tag = HashMap::new();
    for tag in group_tags {
        let name = names
            .get(&(2, tag))
            .cloned()
            .unwrap_or_else(|| format!("patch_{tag}"));
        let i = match patches.iter().position(|p| *p == name) {
            Some(i) => i,
            None => {
                patches.push(name);
                patches.len() - 1
            }
        };
        patch_of_tag.insert(tag, i);
    }
    let mut patch_of_surface: HashMap<i32, usize> = HashMap::new();
    for s in surfaces {
        for t in &s.physical_tags {
            let Some(&p) = patch_of_tag.get(&t.abs()) else {
                continue;
            };
            match patch_of_surface.insert(s.tag, p) {
                Some(q) if q != p => {
                    return Err(GmshError::AmbiguousPatch {
                        path: path.to_path_buf(),
                        surface_tag: s.tag,
                        first: patches[q].clone(),
                        second: patches[p].clone(),
                    })
                }
                _ => {}
            }
        }
    }

    let resolve = |element_tag: u64, tags: &[u64]| -> Result<Vec<usize>, GmshError> {
        tags.iter()
            .map(|&t| {
                index.get(t).ok_or(GmshError::UndefinedNode {
                    path: path.to_path_buf(),
                    element_tag: element_tag as usize,
                    node_tag: t,
                })
            })
            .collect()
    };
    let unsupported = |t: ElementType, element_tag: u64| GmshError::UnsupportedElement {
        path: path.to_path_buf(),
        element_tag: element_tag as usize,
        type_id: t as i32,
        type_name: element_type_name(t),
    };

    let blocks = msh
        .data
        .elements
        .as_ref()
        .map_or(&[][..], |e| &e.element_blocks[..]);
    // Volumes first, so a second-order mesh is reported by its volume element type.
    let mut cells = Vec::new();
    for block in blocks.iter().filter(|b| b.entity_dim == 3) {
        let kind = match block.element_type {
            ElementType::Tet4 => CellKind::Tet,
            ElementType::Hex8 => CellKind::Hex,
            ElementType::Pri6 => CellKind::Prism,
            ElementType::Pyr5 => CellKind::Pyramid,
            other => match block.elements.first() {
                Some(e) => return Err(unsupported(other, e.element_tag)),
                None => continue,
            },
        };
        for e in &block.elements {
            cells.push(RawCell {
                kind,
                nodes: resolve(e.element_tag, &e.nodes)?,
                element_tag: e.element_tag as usize,
            });
        }
    }
    if cells.is_empty() {
        return Err(GmshError::NoVolumeElements {
            path: path.to_path_buf(),
        });
    }

    let mut boundary_faces = Vec::new();
    for block in blocks.iter().filter(|b| b.entity_dim == 2) {
        let Some(&patch) = patch_of_surface.get(&block.entity_tag) else {
            continue;
        };
        match block.element_type {
            ElementType::Tri3 | ElementType::Qua4 => {}
            other => match block.elements.first() {
                Some(e) => return Err(unsupported(other, e.element_tag)),
                None => continue,
            },
        }
        for e in &block.elements {
            boundary_faces.push(RawBoundaryFace {
                nodes: resolve(e.element_tag, &e.nodes)?,
                patch,
                element_tag: e.element_tag as usize,
            });
        }
    }

    Ok(RawMesh {
        source: path.to_path_buf(),
        nodes,
        cells,
        boundary_faces,
        patches,
        split_faces: Default::default(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn mesh_path(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("meshes")
            .join(name)
    }

    fn read(name: &str) -> RawMesh {
        let path = mesh_path(name);
        read_gmsh(&path).unwrap_or_else(|e| panic!("{e}"))
    }

    /// Writes `contents` to a fresh file in a per-process temporary directory.
    fn temp_file(name: &str, contents: &[u8]) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("meniscus-gmsh-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, contents).unwrap();
        path
    }

    use crate::mesh::raw::tests::{area_vector, centroid};

    fn kind_counts(mesh: &RawMesh) -> [usize; 4] {
        CellKind::ALL.map(|k| mesh.count_cells(k))
    }

    fn patch_face_counts(mesh: &RawMesh) -> HashMap<&str, usize> {
        let mut counts = HashMap::new();
        for f in &mesh.boundary_faces {
            *counts.entry(mesh.patches[f.patch].as_str()).or_default() += 1;
        }
        counts
    }

    const BOX_PATCHES: [&str; 6] = ["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"];

    /// Checks every cell is positively oriented with outward faces (volume by the divergence
    /// theorem positive, each face pointing away from the cell centroid), that faces pair up
    /// and that the unpaired ones are exactly the boundary faces read. Returns the total volume.
    fn check_consistency(mesh: &RawMesh) -> f64 {
        let mut total = 0.0;
        let mut face_uses: HashMap<Vec<usize>, usize> = HashMap::new();
        for cell in &mesh.cells {
            assert_eq!(cell.nodes.len(), cell.kind.n_nodes());
            let x: Vec<Vec3> = cell.nodes.iter().map(|&i| mesh.nodes[i]).collect();
            let c = centroid(&x);
            let mut v = 0.0;
            for face in cell.kind.faces() {
                let fx: Vec<Vec3> = face.iter().map(|&i| x[i]).collect();
                let s = area_vector(&fx);
                let fc = centroid(&fx);
                assert!(
                    s.dot(&(fc - c)) > 0.0,
                    "{}: element {} face {face:?} points inward",
                    mesh.source.display(),
                    cell.element_tag
                );
                v += fc.dot(&s) / 3.0;
                let mut key: Vec<usize> = face.iter().map(|&i| cell.nodes[i]).collect();
                key.sort_unstable();
                *face_uses.entry(key).or_default() += 1;
            }
            assert!(v > 0.0, "element {} has volume {v}", cell.element_tag);
            total += v;
        }
        assert!(face_uses.values().all(|&n| n <= 2));
        // Cells sharing a face must lie on opposite sides of it (else the mesh folds over).
        let mut first_use: HashMap<Vec<usize>, Vec3> = HashMap::new();
        for cell in &mesh.cells {
            for face in cell.kind.faces() {
                let fx: Vec<Vec3> = face.iter().map(|&i| mesh.nodes[cell.nodes[i]]).collect();
                let s = area_vector(&fx);
                let mut key: Vec<usize> = face.iter().map(|&i| cell.nodes[i]).collect();
                key.sort_unstable();
                if let Some(other) = first_use.insert(key, s) {
                    assert!(
                        other.dot(&s) < 0.0,
                        "{}: element {} overlaps its neighbour",
                        mesh.source.display(),
                        cell.element_tag
                    );
                }
            }
        }
        let mut boundary: Vec<Vec<usize>> = mesh
            .boundary_faces
            .iter()
            .map(|f| {
                let mut key = f.nodes.clone();
                key.sort_unstable();
                key
            })
            .collect();
        boundary.sort();
        let mut unpaired: Vec<Vec<usize>> = face_uses
            .into_iter()
            .filter(|&(_, n)| n == 1)
            .map(|(k, _)| k)
            .collect();
        unpaired.sort();
        assert_eq!(boundary, unpaired, "boundary faces != unpaired cell faces");
        total
    }

    /// Sum of boundary-face areas per patch.
    fn patch_areas(mesh: &RawMesh) -> HashMap<&str, f64> {
        let mut areas = HashMap::new();
        for f in &mesh.boundary_faces {
            let x: Vec<Vec3> = f.nodes.iter().map(|&i| mesh.nodes[i]).collect();
            *areas.entry(mesh.patches[f.patch].as_str()).or_default() += area_vector(&x).norm();
        }
        areas
    }

    #[test]
    fn hex_box_4_ascii() {
        let mesh = read("hex_box_4.msh");
        assert_eq!(mesh.nodes.len(), 125);
        assert_eq!(kind_counts(&mesh), [0, 64, 0, 0]);
        assert_eq!(mesh.patches, BOX_PATCHES);
        assert_eq!(mesh.boundary_faces.len(), 96);
        assert!(patch_face_counts(&mesh).values().all(|&n| n == 16));
        assert!(mesh.boundary_faces.iter().all(|f| f.nodes.len() == 4));
        assert!((check_consistency(&mesh) - 1.0).abs() < 1e-12);
        for (name, area) in patch_areas(&mesh) {
            assert!((area - 1.0).abs() < 1e-12, "{name}: {area}");
        }
    }

    #[test]
    fn hex_box_4_binary_matches_ascii() {
        let ascii = read("hex_box_4.msh");
        let binary = read("hex_box_4_bin.msh");
        assert_eq!(binary.cells, ascii.cells);
        assert_eq!(binary.boundary_faces, ascii.boundary_faces);
        assert_eq!(binary.patches, ascii.patches);
        assert_eq!(binary.nodes.len(), ascii.nodes.len());
        for (a, b) in ascii.nodes.iter().zip(&binary.nodes) {
            assert!((a - b).norm() < 1e-14);
        }
    }

    #[test]
    fn tet_box_4() {
        let mesh = read("tet_box_4.msh");
        assert_eq!(kind_counts(&mesh), [400, 0, 0, 0]);
        assert_eq!(mesh.nodes.len(), 147);
        assert_eq!(mesh.patches, BOX_PATCHES);
        assert!(mesh.boundary_faces.iter().all(|f| f.nodes.len() == 3));
        assert!((check_consistency(&mesh) - 1.0).abs() < 1e-12);
        for (name, area) in patch_areas(&mesh) {
            assert!((area - 1.0).abs() < 1e-12, "{name}: {area}");
        }
    }

    #[test]
    fn distorted_hex_box_4() {
        let mesh = read("distorted_hex_box_4.msh");
        assert_eq!(kind_counts(&mesh), [0, 64, 0, 0]);
        assert_eq!(mesh.nodes.len(), 125);
        assert_eq!(mesh.patches, BOX_PATCHES);
        assert!(patch_face_counts(&mesh).values().all(|&n| n == 16));
        assert!(check_consistency(&mesh) > 0.5);
    }

    #[test]
    fn mixed_box_4() {
        let mesh = read("mixed_box_4.msh");
        assert_eq!(kind_counts(&mesh), [330, 8, 88, 12]);
        assert_eq!(mesh.patches, BOX_PATCHES);
        assert!(mesh.boundary_faces.iter().any(|f| f.nodes.len() == 3));
        assert!(mesh.boundary_faces.iter().any(|f| f.nodes.len() == 4));
        let faces = patch_face_counts(&mesh);
        assert_eq!(faces.len(), 6);
        assert!((check_consistency(&mesh) - 1.0).abs() < 1e-12);
        for (name, area) in patch_areas(&mesh) {
            assert!((area - 1.0).abs() < 1e-12, "{name}: {area}");
        }
    }

    /// One tetrahedron with sparse node tags and a triangle in an unnamed 2D group.
    const SPARSE_TET: &str = "$MeshFormat
4.1 0 8
$EndMeshFormat
$Entities
0 0 1 1
1 0 0 0 1 1 0 1 5 0
1 0 0 0 1 1 1 0 1 1
$EndEntities
$Nodes
1 4 10 40
3 1 0 4
10
20
30
40
0 0 0
1 0 0
0 1 0
0 0 1
$EndNodes
$Elements
2 2 1 2
2 1 2 1
1 10 30 20
3 1 4 1
2 10 20 30 40
$EndElements
";

    #[test]
    fn sparse_node_tags_and_unnamed_group() {
        let path = temp_file("sparse.msh", SPARSE_TET.as_bytes());
        let mesh = read_gmsh(&path).unwrap();
        assert_eq!(mesh.nodes.len(), 4);
        assert_eq!(mesh.nodes[1], Vec3::new(1.0, 0.0, 0.0));
        assert_eq!(mesh.cells.len(), 1);
        assert_eq!(mesh.cells[0].nodes, [0, 1, 2, 3]);
        assert_eq!(mesh.cells[0].element_tag, 2);
        assert_eq!(mesh.patches, ["patch_5"]);
        assert_eq!(mesh.boundary_faces.len(), 1);
        assert_eq!(mesh.boundary_faces[0].nodes, [0, 2, 1]);
        assert_eq!(mesh.boundary_faces[0].patch, 0);
        assert_eq!(mesh.boundary_faces[0].element_tag, 1);
        assert_eq!(mesh.source, path);
    }

    #[test]
    fn surface_outside_groups_is_skipped() {
        let text = SPARSE_TET.replace("1 0 0 0 1 1 0 1 5 0", "1 0 0 0 1 1 0 0 0");
        let path = temp_file("ungrouped.msh", text.as_bytes());
        let mesh = read_gmsh(&path).unwrap();
        assert!(mesh.boundary_faces.is_empty());
        assert!(mesh.patches.is_empty());
        assert_eq!(mesh.cells.len(), 1);
    }

    #[test]
    fn same_name_groups_merge_and_different_names_conflict() {
        let named = |a: &str, b: &str| {
            SPARSE_TET
                .replace("1 0 0 0 1 1 0 1 5 0", "1 0 0 0 1 1 0 2 5 6 0")
                .replace(
                    "$Entities",
                    &format!(
                        "$PhysicalNames\n2\n2 5 \"{a}\"\n2 6 \"{b}\"\n$EndPhysicalNames\n$Entities"
                    ),
                )
        };
        let path = temp_file("merge.msh", named("wall", "wall").as_bytes());
        let mesh = read_gmsh(&path).unwrap();
        assert_eq!(mesh.patches, ["wall"]);
        assert_eq!(mesh.boundary_faces.len(), 1);

        let path = temp_file("conflict.msh", named("wall", "inlet").as_bytes());
        let err = read_gmsh(&path).unwrap_err();
        assert!(
            matches!(err, GmshError::AmbiguousPatch { surface_tag: 1, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("\"wall\" and \"inlet\""), "{err}");
    }

    #[test]
    fn physical_names_with_spaces() {
        let text = SPARSE_TET.replace(
            "$Entities",
            "$PhysicalNames\n2\n2 5 \"hot wall\"\n3 1 \"fluid\"\n$EndPhysicalNames\n$Entities",
        );
        let path = temp_file("spaces.msh", text.as_bytes());
        assert_eq!(read_gmsh(&path).unwrap().patches, ["hot wall"]);
    }

    #[test]
    fn missing_file() {
        let path = mesh_path("no_such_mesh.msh");
        let err = read_gmsh(&path).unwrap_err();
        assert!(matches!(err, GmshError::Io { .. }), "{err}");
        assert!(err.to_string().contains("no_such_mesh.msh"), "{err}");
    }

    #[test]
    fn msh_version_2_2_rejected() {
        let text = "$MeshFormat
2.2 0 8
$EndMeshFormat
$Nodes
4
1 0 0 0
2 1 0 0
3 0 1 0
4 0 0 1
$EndNodes
$Elements
1
1 4 2 0 1 1 2 3 4
$EndElements
";
        let path = temp_file("v22.msh", text.as_bytes());
        let err = read_gmsh(&path).unwrap_err();
        assert!(matches!(err, GmshError::UnsupportedVersion { .. }), "{err}");
        let msg = err.to_string();
        assert!(msg.contains("v22.msh"), "{msg}");
        assert!(
            msg.contains("msh version 2.2 is not supported; re-export with `gmsh -format msh41`"),
            "{msg}"
        );
    }

    #[test]
    fn second_order_element_rejected() {
        let text = "$MeshFormat
4.1 0 8
$EndMeshFormat
$Nodes
1 10 1 10
3 1 0 10
1
2
3
4
5
6
7
8
9
10
0 0 0
1 0 0
0 1 0
0 0 1
0.5 0 0
0.5 0.5 0
0 0.5 0
0 0 0.5
0 0.5 0.5
0.5 0 0.5
$EndNodes
$Elements
1 1 7 7
3 1 11 1
7 1 2 3 4 5 6 7 8 9 10
$EndElements
";
        let path = temp_file("tet10.msh", text.as_bytes());
        let err = read_gmsh(&path).unwrap_err();
        assert!(
            matches!(
                err,
                GmshError::UnsupportedElement {
                    element_tag: 7,
                    type_id: 11,
                    ..
                }
            ),
            "{err}"
        );
        let msg = err.to_string();
        assert!(msg.contains("tet10.msh"), "{msg}");
        assert!(msg.contains("10-node tetrahedron (type 11)"), "{msg}");
        assert!(msg.contains("only first-order"), "{msg}");
    }

    #[test]
    fn no_volume_elements() {
        let text = SPARSE_TET
            .replace("2 2 1 2\n", "1 1 1 1\n")
            .replace("3 1 4 1\n2 10 20 30 40\n", "");
        let path = temp_file("surface_only.msh", text.as_bytes());
        let err = read_gmsh(&path).unwrap_err();
        assert!(matches!(err, GmshError::NoVolumeElements { .. }), "{err}");
    }

    #[test]
    fn undefined_node() {
        let text = SPARSE_TET.replace("2 10 20 30 40", "2 10 20 30 41");
        let path = temp_file("undefined.msh", text.as_bytes());
        let err = read_gmsh(&path).unwrap_err();
        assert!(
            matches!(
                err,
                GmshError::UndefinedNode {
                    element_tag: 2,
                    node_tag: 41,
                    ..
                }
            ),
            "{err}"
        );
    }

    #[test]
    fn truncated_file_is_a_parse_error() {
        let text = &SPARSE_TET[..SPARSE_TET.find("$Elements").unwrap() + 20];
        let path = temp_file("truncated.msh", text.as_bytes());
        let err = read_gmsh(&path).unwrap_err();
        assert!(matches!(err, GmshError::Parse { .. }), "{err}");
        let msg = err.to_string();
        assert!(
            msg.contains("truncated.msh") && msg.contains("line"),
            "{msg}"
        );
        assert!(msg.len() < 600, "message too long: {msg}");
    }

    #[test]
    fn not_a_mesh_file() {
        let path = temp_file("garbage.msh", b"hello\n");
        let err = read_gmsh(&path).unwrap_err();
        assert!(matches!(err, GmshError::NotMsh { .. }), "{err}");
    }

    /// The tetrahedron of `SPARSE_TET` with contiguous tags 1..4 written out of order, so mshio
    /// keeps no tag map: node k of the file has tag `TAGS[k]`.
    const TAGS: [u64; 4] = [3, 1, 4, 2];
    const COORDS: [[f64; 3]; 4] = [[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 1.]];

    fn check_permuted(mesh: &RawMesh) {
        assert_eq!(mesh.nodes.len(), 4);
        for (k, x) in COORDS.iter().enumerate() {
            assert_eq!(mesh.nodes[k], Vec3::new(x[0], x[1], x[2]));
        }
        // The element lists tags 3 1 4 2, i.e. file nodes 0 1 2 3.
        assert_eq!(mesh.cells[0].nodes, [0, 1, 2, 3]);
    }

    #[test]
    fn contiguous_tags_out_of_file_order_ascii() {
        let text = "$MeshFormat
4.1 0 8
$EndMeshFormat
$Nodes
1 4 1 4
3 1 0 4
3
1
4
2
0 0 0
1 0 0
0 1 0
0 0 1
$EndNodes
$Elements
1 1 1 1
3 1 4 1
1 3 1 4 2
$EndElements
";
        let path = temp_file("permuted.msh", text.as_bytes());
        check_permuted(&read_gmsh(&path).unwrap());
    }

    #[test]
    fn contiguous_tags_out_of_file_order_binary() {
        let mut b: Vec<u8> = b"$MeshFormat\n4.1 1 8\n".to_vec();
        b.extend(1i32.to_le_bytes());
        b.extend(b"\n$EndMeshFormat\n$Nodes\n");
        let size_t = |b: &mut Vec<u8>, v: u64| b.extend(v.to_le_bytes());
        let int = |b: &mut Vec<u8>, v: i32| b.extend(v.to_le_bytes());
        for v in [1, 4, 1, 4] {
            size_t(&mut b, v);
        }
        int(&mut b, 3);
        int(&mut b, 1);
        int(&mut b, 0);
        size_t(&mut b, 4);
        for t in TAGS {
            size_t(&mut b, t);
        }
        for x in COORDS.iter().flatten() {
            b.extend(x.to_le_bytes());
        }
        b.extend(b"\n$EndNodes\n$Elements\n");
        for v in [1, 1, 1, 1] {
            size_t(&mut b, v);
        }
        int(&mut b, 3);
        int(&mut b, 1);
        int(&mut b, 4);
        size_t(&mut b, 1);
        for v in [1, 3, 1, 4, 2] {
            size_t(&mut b, v);
        }
        b.extend(b"\n$EndElements\n");
        let path = temp_file("permuted_bin.msh", &b);
        check_permuted(&read_gmsh(&path).unwrap());
    }

    /// Validates a whole refinement ladder: `meshes/generate.sh ladder` writes it to
    /// `meshes/ladder/` (or set `MENISCUS_MESH_LADDER`), then
    /// `cargo test --release --lib ladder_meshes -- --ignored --nocapture`.
    #[test]
    #[ignore = "needs meshes/generate.sh ladder"]
    fn ladder_meshes_are_valid() {
        let dir = std::env::var_os("MENISCUS_MESH_LADDER")
            .map_or_else(|| mesh_path("ladder"), PathBuf::from);
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}; run meshes/generate.sh ladder", dir.display()))
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "msh"))
            .collect();
        files.sort();
        assert!(!files.is_empty(), "no .msh in {}", dir.display());
        for path in files {
            let mesh = read_gmsh(&path).unwrap_or_else(|e| panic!("{e}"));
            let volume = check_consistency(&mesh);
            assert_eq!(mesh.patches, BOX_PATCHES, "{}", path.display());
            let name = path.file_name().unwrap().to_string_lossy();
            if !name.starts_with("distorted") {
                assert!((volume - 1.0).abs() < 1e-9, "{name}: volume {volume}");
            }
            println!(
                "{name}: {} cells {:?} ok",
                mesh.cells.len(),
                kind_counts(&mesh)
            );
        }
    }

    #[test]
    fn element_names() {
        assert_eq!(element_type_name(ElementType::Tet10), "10-node tetrahedron");
        assert_eq!(element_type_name(ElementType::Pri18), "18-node prism");
        assert_eq!(
            element_type_name(ElementType::Hex64),
            "64-node hexahedron (Hex64)"
        );
    }
}
