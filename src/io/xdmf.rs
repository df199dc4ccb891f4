//! Cell fields of a distributed polyhedral mesh as an XDMF3 temporal collection over one
//! parallel HDF5 file, for ParaView (`Xdmf3ReaderS`) and VisIt.
//!
//! One output series is two files in `dir`:
//!
//! - `<stem>.h5`, written by all ranks at once through HDF5's MPI-IO driver on the mesh
//!   communicator. Each rank writes its own slab of every dataset; the transfers are
//!   collective (`H5Pset_dxpl_mpio(H5FD_MPIO_COLLECTIVE)`). The file is opened and closed
//!   for each call, so between calls it is complete on disk.
//! - `<stem>.xdmf`, the light-data XML written by rank 0 after each time level and
//!   replaced by renaming a temporary file (`<stem>.xdmf.tmp`): a run that stops half way
//!   keeps the `.xdmf` of the last complete level.
//!
//! Layout of `<stem>.h5` ($N$ cells, $P$ points, $L$ topology integers, all global):
//!
//! | object | type, shape | content |
//! |---|---|---|
//! | `/` attributes `n_cells`, `n_points`, `topology_len` | u64 | $N$, $P$, $L$ |
//! | `/` attribute `n_levels` | u64 | time levels written so far |
//! | `/` attribute `format_version` | u32 | 1 |
//! | `/mesh/points` | f64 `(P, 3)` | point coordinates [m] |
//! | `/mesh/topology` | i64 `(L)` | XDMF `Mixed` stream, cells in global order |
//! | `/mesh/rank` | i32 `(N)` | owning rank of each cell (partition) |
//! | `/levels/NNNNNN` attribute `time` | f64 | time of level `NNNNNN` (from 000000) [s] |
//! | `/levels/NNNNNN/<scalar>` | f64 `(N)` | a scalar cell field |
//! | `/levels/NNNNNN/<vector>` | f64 `(N, 3)` | a vector cell field |
//!
//! Every cell is written as a general polyhedron, whatever its shape (refinement makes
//! arbitrary polyhedra): XDMF cell code 16, the number of faces $m$, then for each face its
//! vertex count and vertex ids into `/mesh/points`, each face ordered with its right-hand
//! normal out of the cell; a periodic face (see [`crate::mesh::periodic`]) is written for
//! each of its two cells with the vertices of that cell's side
//! ([`Mesh::neighbour_face`] for the neighbour), so every cell is closed where it lies.
//! A cell with faces of $n_1 \dots n_m$ vertices takes
//! $2 + \sum_k (1 + n_k)$ integers. The `Topology` `DataItem`'s `Dimensions` is $L$: the
//! XDMF3 reader returns no cells at all when it differs.
//!
//! Rank $r$ writes the points its owned cells use, in order of first use, at an offset
//! equal to the sum of the counts of ranks $0 \dots r-1$ (points shared between ranks are
//! written once per rank). Its topology stream goes at the offset of the sum of the
//! lengths of the lower ranks, and its cell fields at rows `global_start..global_start +
//! n_owned`, so fields are in global cell order whatever the partition.
//!
//! Each level of the `.xdmf` is a `Uniform` grid with its `Time`, the shared topology and
//! geometry, the `rank` attribute and the level's fields (`Center="Cell"`); a field may be
//! present in some levels and not in others.

use std::fmt::Write as _;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use hdf5::{Dataset, File, H5Type, Hyperslab, SliceOrIndex};
use mpi::collective::SystemOperation;
use mpi::raw::AsRaw;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

use crate::mesh::{Mesh, Vec3};

/// XDMF cell code of a general polyhedron in a `Mixed` topology.
const XDMF_POLYHEDRON: i64 = 16;

/// Version of the HDF5 layout above (attribute `format_version`).
const FORMAT_VERSION: u32 = 1;

/// Errors of the XDMF/HDF5 output. Each names the file concerned.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// An HDF5 call failed.
    #[error("{file}: HDF5 error while {action}: {source}")]
    Hdf5 {
        /// The `.h5` file.
        file: String,
        /// What was being done.
        action: String,
        /// HDF5's error (with its error stack).
        source: hdf5::Error,
    },
    /// A file-system operation failed.
    #[error("{file}: {action}: {source}")]
    File {
        /// The file or directory.
        file: String,
        /// What was being done.
        action: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A field given to [`XdmfWriter::write`] cannot be written.
    #[error("{file}: field `{name}`: {reason}")]
    Field {
        /// The `.h5` file.
        file: String,
        /// Field name.
        name: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The time of a level is not finite or does not increase.
    #[error("{file}: time {time} of level {level}: {reason}")]
    Time {
        /// The `.h5` file.
        file: String,
        /// Level index.
        level: usize,
        /// Time given [s].
        time: f64,
        /// What is wrong with it.
        reason: String,
    },
    /// The output name cannot be used.
    #[error("{file}: bad output name: {reason}")]
    Name {
        /// The path that would have been written.
        file: String,
        /// Why not.
        reason: String,
    },
    /// Another rank failed in a collective call; its own error is reported there.
    #[error("{file}: {action} failed on rank {rank} (see that rank's error)")]
    OtherRank {
        /// The file concerned.
        file: String,
        /// What was being done.
        action: String,
        /// Lowest rank that failed.
        rank: i32,
    },
}

/// What one time level holds, kept to rewrite the whole `.xdmf` after each level.
#[derive(Debug, Clone)]
struct Level {
    time: f64,
    scalars: Vec<String>,
    vectors: Vec<String>,
}

/// One output series: `<dir>/<stem>.h5` (mesh once, then one group per time level) and
/// `<dir>/<stem>.xdmf` (the temporal collection over all levels written so far).
///
/// Every rank of the mesh communicator makes the same calls in the same order. The writer
/// holds a duplicate of that communicator: drop it before the MPI session ends, like the
/// [`Mesh`]. No file stays open between calls.
pub struct XdmfWriter {
    comm: SimpleCommunicator,
    h5_path: PathBuf,
    xdmf_path: PathBuf,
    /// File name of the `.h5` as the `.xdmf` refers to it (same directory).
    h5_name: String,
    n_owned: usize,
    global_start: usize,
    n_cells: usize,
    n_points: usize,
    topology_len: usize,
    levels: Vec<Level>,
}

impl XdmfWriter {
    /// Collective. Creates (truncates) `<dir>/<stem>.h5` and writes the mesh into it: the
    /// points, the `Mixed` polyhedral topology and the partition (`/mesh/rank`). Creates
    /// `dir` if needed and removes a stale `<stem>.xdmf`; the `.xdmf` is written by the
    /// first [`write`](Self::write).
    pub fn create(mesh: &Mesh, dir: &Path, stem: &str) -> Result<XdmfWriter, IoError> {
        let comm = mesh.comm.duplicate();
        let rank = comm.rank();
        let h5_path = dir.join(format!("{stem}.h5"));
        let xdmf_path = dir.join(format!("{stem}.xdmf"));
        let h5_file = h5_path.display().to_string();

        check_stem(stem).map_err(|reason| IoError::Name {
            file: h5_file.clone(),
            reason,
        })?;
        let h5_name = format!("{stem}.h5");

        let prepared = if rank == 0 {
            prepare_dir(dir, &xdmf_path)
        } else {
            Ok(())
        };
        agree(
            &comm,
            prepared,
            &dir.display().to_string(),
            "preparing the output directory",
        )?;

        let (points, topology) = local_mesh_streams(mesh);
        let counts = all_gather_counts(&comm, &[points.len() / 3, topology.len(), mesh.n_owned]);
        let r = rank as usize;
        // Topology streams in rank order are in global cell order only for this numbering.
        debug_assert_eq!(
            mesh.global_start,
            counts[..r].iter().map(|c| c[2]).sum::<usize>()
        );
        debug_assert_eq!(mesh.n_global, counts.iter().map(|c| c[2]).sum::<usize>());
        let point_start: usize = counts[..r].iter().map(|c| c[0]).sum();
        let topo_start: usize = counts[..r].iter().map(|c| c[1]).sum();
        let n_points: usize = counts.iter().map(|c| c[0]).sum();
        let topology_len: usize = counts.iter().map(|c| c[1]).sum();
        // Point ids in the stream are local to the rank until shifted here.
        let topology = shift_point_ids(mesh, topology, point_start as i64);

        let n_cells = mesh.n_global;
        let rank_field = vec![rank; mesh.n_owned];
        let hdf = |action: &str| {
            let file = h5_file.clone();
            let action = action.to_string();
            move |source| IoError::Hdf5 {
                file,
                action,
                source,
            }
        };
        let written = (|| -> Result<(), IoError> {
            let file = open_parallel(&comm, &h5_path, true).map_err(hdf("creating the file"))?;
            {
                let attrs = [
                    ("n_cells", n_cells as u64),
                    ("n_points", n_points as u64),
                    ("topology_len", topology_len as u64),
                    ("n_levels", 0),
                ];
                for (name, value) in attrs {
                    file.new_attr::<u64>()
                        .shape(())
                        .create(name)
                        .and_then(|a| a.write_scalar(&value))
                        .map_err(hdf(&format!("writing attribute /{name}")))?;
                }
                file.new_attr::<u32>()
                    .shape(())
                    .create("format_version")
                    .and_then(|a| a.write_scalar(&FORMAT_VERSION))
                    .map_err(hdf("writing attribute /format_version"))?;
                let g = file
                    .create_group("mesh")
                    .map_err(hdf("creating group /mesh"))?;
                file.create_group("levels")
                    .map_err(hdf("creating group /levels"))?;

                let ds = g
                    .new_dataset::<f64>()
                    .shape([n_points, 3])
                    .create("points")
                    .map_err(hdf("creating /mesh/points"))?;
                write_rows(&ds, point_start, 3, &points).map_err(hdf("writing /mesh/points"))?;
                let ds = g
                    .new_dataset::<i64>()
                    .shape([topology_len])
                    .create("topology")
                    .map_err(hdf("creating /mesh/topology"))?;
                write_rows(&ds, topo_start, 1, &topology).map_err(hdf("writing /mesh/topology"))?;
                let ds = g
                    .new_dataset::<i32>()
                    .shape([n_cells])
                    .create("rank")
                    .map_err(hdf("creating /mesh/rank"))?;
                write_rows(&ds, mesh.global_start, 1, &rank_field)
                    .map_err(hdf("writing /mesh/rank"))?;
            }
            file.close().map_err(hdf("closing the file"))
        })();
        agree(&comm, written, &h5_file, "writing the mesh")?;

        Ok(XdmfWriter {
            comm,
            h5_path,
            xdmf_path,
            h5_name,
            n_owned: mesh.n_owned,
            global_start: mesh.global_start,
            n_cells,
            n_points,
            topology_len,
            levels: Vec::new(),
        })
    }

    /// Collective. Appends one time level at `time` [s] with cell fields — `scalars` as
    /// (name, one value per owned cell) and `vectors` as (name, one vector per owned cell)
    /// — to the `.h5` in global cell order, then (rank 0) rewrites the `.xdmf` with all
    /// levels so far. Names must be unique, non-empty, without `/`, and the same on every
    /// rank; `time` must be finite and larger than the previous level's.
    pub fn write(
        &mut self,
        time: f64,
        scalars: &[(&str, &[f64])],
        vectors: &[(&str, &[Vec3])],
    ) -> Result<(), IoError> {
        let h5_file = self.h5_path.display().to_string();
        let level = self.levels.len();
        let checked = self.check_level(level, time, scalars, vectors);
        agree(&self.comm, checked, &h5_file, "checking the fields")?;

        let hdf = |action: String| {
            let file = h5_file.clone();
            move |source| IoError::Hdf5 {
                file,
                action,
                source,
            }
        };
        let group_name = format!("{level:06}");
        let (n, start) = (self.n_cells, self.global_start);
        let written = (|| -> Result<(), IoError> {
            let file = open_parallel(&self.comm, &self.h5_path, false)
                .map_err(hdf("opening the file".into()))?;
            {
                let g = file
                    .group("levels")
                    .and_then(|levels| levels.create_group(&group_name))
                    .map_err(hdf(format!("creating group /levels/{group_name}")))?;
                g.new_attr::<f64>()
                    .shape(())
                    .create("time")
                    .and_then(|a| a.write_scalar(&time))
                    .map_err(hdf(format!("writing /levels/{group_name} attribute time")))?;
                for &(name, values) in scalars {
                    let path = format!("/levels/{group_name}/{name}");
                    let ds = g
                        .new_dataset::<f64>()
                        .shape([n])
                        .create(name)
                        .map_err(hdf(format!("creating {path}")))?;
                    write_rows(&ds, start, 1, values).map_err(hdf(format!("writing {path}")))?;
                }
                for &(name, values) in vectors {
                    let path = format!("/levels/{group_name}/{name}");
                    let ds = g
                        .new_dataset::<f64>()
                        .shape([n, 3])
                        .create(name)
                        .map_err(hdf(format!("creating {path}")))?;
                    let flat: Vec<f64> = values.iter().flat_map(|v| [v.x, v.y, v.z]).collect();
                    write_rows(&ds, start, 3, &flat).map_err(hdf(format!("writing {path}")))?;
                }
                file.attr("n_levels")
                    .and_then(|a| a.write_scalar(&(level as u64 + 1)))
                    .map_err(hdf("updating attribute /n_levels".into()))?;
            }
            file.close().map_err(hdf("closing the file".into()))
        })();
        agree(&self.comm, written, &h5_file, "writing a time level")?;

        self.levels.push(Level {
            time,
            scalars: scalars.iter().map(|(s, _)| s.to_string()).collect(),
            vectors: vectors.iter().map(|(s, _)| s.to_string()).collect(),
        });
        let xml = if self.comm.rank() == 0 {
            self.write_xdmf()
        } else {
            Ok(())
        };
        agree(
            &self.comm,
            xml,
            &self.xdmf_path.display().to_string(),
            "writing the .xdmf",
        )
    }

    /// The `.xdmf` file of the series.
    pub fn xdmf_path(&self) -> &Path {
        &self.xdmf_path
    }

    /// The `.h5` file of the series.
    pub fn h5_path(&self) -> &Path {
        &self.h5_path
    }

    /// Number of time levels written.
    pub fn n_levels(&self) -> usize {
        self.levels.len()
    }

    /// Local checks of one level's arguments (no communication).
    fn check_level(
        &self,
        level: usize,
        time: f64,
        scalars: &[(&str, &[f64])],
        vectors: &[(&str, &[Vec3])],
    ) -> Result<(), IoError> {
        let file = self.h5_path.display().to_string();
        let time_error = |reason: String| IoError::Time {
            file: file.clone(),
            level,
            time,
            reason,
        };
        if !time.is_finite() {
            return Err(time_error("not finite".into()));
        }
        if let Some(last) = self.levels.last() {
            if time <= last.time {
                return Err(time_error(format!(
                    "must be larger than the previous level's time {}",
                    last.time
                )));
            }
        }
        let lengths = scalars
            .iter()
            .map(|(name, v)| (*name, v.len()))
            .chain(vectors.iter().map(|(name, v)| (*name, v.len())));
        let mut seen: Vec<&str> = Vec::new();
        for (name, len) in lengths {
            let field_error = |reason: String| IoError::Field {
                file: file.clone(),
                name: name.to_string(),
                reason,
            };
            check_field_name(name).map_err(field_error)?;
            if name == "rank" {
                return Err(field_error(
                    "`rank` is reserved for the partition (/mesh/rank)".into(),
                ));
            }
            if seen.contains(&name) {
                return Err(field_error("given twice in one level".into()));
            }
            seen.push(name);
            if len != self.n_owned {
                return Err(field_error(format!(
                    "{len} values on rank {}, which owns {} cells",
                    self.comm.rank(),
                    self.n_owned
                )));
            }
        }
        Ok(())
    }

    /// Rank 0: writes the `.xdmf` of all levels to a temporary file and renames it.
    fn write_xdmf(&self) -> Result<(), IoError> {
        let xml = self.xdmf_text();
        let tmp = self.xdmf_path.with_extension("xdmf.tmp");
        let io_error = |path: &Path, action: &str| {
            let file = path.display().to_string();
            let action = action.to_string();
            move |source| IoError::File {
                file,
                action,
                source,
            }
        };
        {
            let mut f = fs::File::create(&tmp).map_err(io_error(&tmp, "creating"))?;
            f.write_all(xml.as_bytes())
                .map_err(io_error(&tmp, "writing"))?;
            f.sync_all().map_err(io_error(&tmp, "syncing"))?;
        }
        fs::rename(&tmp, &self.xdmf_path).map_err(io_error(
            &self.xdmf_path,
            &format!("renaming {} to it", tmp.display()),
        ))
    }

    /// The XML of the temporal collection over all levels written so far.
    fn xdmf_text(&self) -> String {
        let h5 = xml_escape(&self.h5_name);
        let (n, p, l) = (self.n_cells, self.n_points, self.topology_len);
        let mut s = String::new();
        // Writing into a String cannot fail: the fmt::Results below are always Ok.
        let _ = writeln!(s, r#"<?xml version="1.0" encoding="utf-8"?>"#);
        let _ = writeln!(s, r#"<Xdmf Version="3.0">"#);
        let _ = writeln!(s, r#"  <Domain>"#);
        let _ = writeln!(
            s,
            r#"    <Grid Name="{}" GridType="Collection" CollectionType="Temporal">"#,
            xml_escape(self.h5_name.trim_end_matches(".h5"))
        );
        for (k, level) in self.levels.iter().enumerate() {
            let _ = writeln!(s, r#"      <Grid Name="level_{k:06}" GridType="Uniform">"#);
            let _ = writeln!(s, r#"        <Time Value="{:?}"/>"#, level.time);
            let _ = writeln!(
                s,
                r#"        <Topology TopologyType="Mixed" NumberOfElements="{n}">"#
            );
            let _ = writeln!(
                s,
                r#"          <DataItem Dimensions="{l}" NumberType="Int" Precision="8" Format="HDF">{h5}:/mesh/topology</DataItem>"#
            );
            let _ = writeln!(s, r#"        </Topology>"#);
            let _ = writeln!(s, r#"        <Geometry GeometryType="XYZ">"#);
            let _ = writeln!(
                s,
                r#"          <DataItem Dimensions="{p} 3" NumberType="Float" Precision="8" Format="HDF">{h5}:/mesh/points</DataItem>"#
            );
            let _ = writeln!(s, r#"        </Geometry>"#);
            let mut attribute = |name: &str, kind: &str, dims: &str, ty: &str, path: &str| {
                let _ = writeln!(
                    s,
                    r#"        <Attribute Name="{}" AttributeType="{kind}" Center="Cell">"#,
                    xml_escape(name)
                );
                let _ = writeln!(
                    s,
                    r#"          <DataItem Dimensions="{dims}" {ty} Format="HDF">{h5}:{}</DataItem>"#,
                    xml_escape(path)
                );
                let _ = writeln!(s, r#"        </Attribute>"#);
            };
            let f64_type = r#"NumberType="Float" Precision="8""#;
            attribute(
                "rank",
                "Scalar",
                &n.to_string(),
                r#"NumberType="Int" Precision="4""#,
                "/mesh/rank",
            );
            for name in &level.scalars {
                let path = format!("/levels/{k:06}/{name}");
                attribute(name, "Scalar", &n.to_string(), f64_type, &path);
            }
            for name in &level.vectors {
                let path = format!("/levels/{k:06}/{name}");
                attribute(name, "Vector", &format!("{n} 3"), f64_type, &path);
            }
            let _ = writeln!(s, r#"      </Grid>"#);
        }
        let _ = writeln!(s, r#"    </Grid>"#);
        let _ = writeln!(s, r#"  </Domain>"#);
        let _ = writeln!(s, r#"</Xdmf>"#);
        s
    }
}

/// Points used by the owned cells (x, y, z flattened, in order of first use) and the
/// `Mixed` topology stream of the owned cells with point ids local to this rank's points.
fn local_mesh_streams(mesh: &Mesh) -> (Vec<f64>, Vec<i64>) {
    const UNUSED: usize = usize::MAX;
    let mut out_id = vec![UNUSED; mesh.points.len()];
    let mut points = Vec::new();
    let mut topology = Vec::new();
    let mut n_used = 0usize;
    for c in 0..mesh.n_owned {
        let faces = mesh.faces_of(c);
        debug_assert!(faces.len() >= 4, "cell {c} has {} faces", faces.len());
        topology.push(XDMF_POLYHEDRON);
        topology.push(faces.len() as i64);
        for &f in faces {
            // A periodic face has one vertex list per side: each cell gets its own.
            let nodes = if mesh.owner[f] == c {
                mesh.face(f)
            } else {
                mesh.neighbour_face(f)
            };
            debug_assert!(nodes.len() >= 3, "face {f} has {} vertices", nodes.len());
            topology.push(nodes.len() as i64);
            let mut push = |p: usize| {
                if out_id[p] == UNUSED {
                    out_id[p] = n_used;
                    n_used += 1;
                    let x = mesh.points[p];
                    points.extend_from_slice(&[x.x, x.y, x.z]);
                }
                topology.push(out_id[p] as i64);
            };
            // Faces are stored with their normal out of the owner: reverse for the
            // neighbour, keeping the first vertex, so every face points out of `c`.
            if mesh.owner[f] == c {
                nodes.iter().for_each(|&p| push(p));
            } else {
                push(nodes[0]);
                nodes[1..].iter().rev().for_each(|&p| push(p));
            }
        }
    }
    (points, topology)
}

/// Adds `offset` to the point ids of a `Mixed` polyhedron stream.
fn shift_point_ids(mesh: &Mesh, mut topology: Vec<i64>, offset: i64) -> Vec<i64> {
    let mut i = 0;
    for _ in 0..mesh.n_owned {
        debug_assert_eq!(topology[i], XDMF_POLYHEDRON);
        let n_faces = topology[i + 1] as usize;
        i += 2;
        for _ in 0..n_faces {
            let n = topology[i] as usize;
            topology[i + 1..i + 1 + n]
                .iter_mut()
                .for_each(|p| *p += offset);
            i += 1 + n;
        }
    }
    debug_assert_eq!(i, topology.len());
    topology
}

/// `counts` of every rank, in rank order.
fn all_gather_counts<const K: usize>(
    comm: &SimpleCommunicator,
    counts: &[usize; K],
) -> Vec<[usize; K]> {
    let local: Vec<u64> = counts.iter().map(|&c| c as u64).collect();
    let mut all = vec![0u64; K * comm.size() as usize];
    comm.all_gather_into(&local[..], &mut all[..]);
    all.chunks_exact(K)
        .map(|c| std::array::from_fn(|k| c[k] as usize))
        .collect()
}

/// Makes every rank return an error when any rank has one: the failing ranks their own,
/// the others [`IoError::OtherRank`] naming the lowest failing rank.
fn agree<T>(
    comm: &SimpleCommunicator,
    local: Result<T, IoError>,
    file: &str,
    action: &str,
) -> Result<T, IoError> {
    let mine = if local.is_err() {
        comm.rank()
    } else {
        comm.size()
    };
    let mut first = mine;
    comm.all_reduce_into(&mine, &mut first, SystemOperation::min());
    match local {
        Ok(_) if first < comm.size() => Err(IoError::OtherRank {
            file: file.to_string(),
            action: action.to_string(),
            rank: first,
        }),
        other => other,
    }
}

/// Opens (`create`: creates or truncates) `path` for writing by all ranks of `comm`.
fn open_parallel(comm: &SimpleCommunicator, path: &Path, create: bool) -> hdf5::Result<File> {
    let raw = comm.as_raw();
    let mut builder = File::with_options();
    builder.with_fapl(|p| p.mpio(raw, None));
    if create {
        builder.create(path)
    } else {
        builder.open_rw(path)
    }
}

/// Collective. Writes `data` (rows of `cols` values, row-major) into rows `start..` of
/// the first axis of `ds`; every rank of the file's communicator calls it, possibly with
/// no data.
fn write_rows<T: H5Type>(ds: &Dataset, start: usize, cols: usize, data: &[T]) -> hdf5::Result<()> {
    use hdf5_sys::h5d::H5Dwrite;
    use hdf5_sys::h5p::{H5FD_mpio_xfer_t, H5Pcreate, H5Pset_dxpl_mpio};

    debug_assert!(cols > 0);
    let rows = data.len() / cols;
    debug_assert_eq!(rows * cols, data.len());
    let shape = ds.shape();
    let mut slab = vec![SliceOrIndex::from(start..start + rows)];
    let mut mem_shape = vec![rows];
    if shape.len() == 2 {
        slab.push(SliceOrIndex::from(..));
        mem_shape.push(cols);
    }
    if shape.len() != mem_shape.len() || (shape.len() == 2 && shape[1] != cols) {
        return Err(format!("dataset of shape {shape:?} written with {cols} columns").into());
    }
    if start + rows > shape[0] {
        return Err(format!(
            "rows {start}..{} outside the dataset's {} rows",
            start + rows,
            shape[0]
        )
        .into());
    }
    // An empty range becomes an empty ("none") selection, as collective I/O needs.
    let file_space = ds.space()?.select(Hyperslab::from(slab))?;
    let mem_space = hdf5::Dataspace::try_new(mem_shape)?;
    let mem_type = hdf5::Datatype::from_type::<T>()?;
    hdf5::sync::sync(|| {
        // SAFETY: plain HDF5 C calls on valid ids owned by the objects above (and the
        // transfer list below, closed by its Drop); `data` holds exactly the number of
        // elements the memory space describes, of the type `mem_type` describes.
        unsafe {
            let dxpl: hdf5::PropertyList =
                hdf5::from_id(hdf5::h5check(H5Pcreate(*hdf5::globals::H5P_DATASET_XFER))?)?;
            hdf5::h5check(H5Pset_dxpl_mpio(
                dxpl.id(),
                H5FD_mpio_xfer_t::H5FD_MPIO_COLLECTIVE,
            ))?;
            hdf5::h5check(H5Dwrite(
                ds.id(),
                mem_type.id(),
                mem_space.id(),
                file_space.id(),
                dxpl.id(),
                data.as_ptr().cast(),
            ))?;
        }
        Ok(())
    })
}

/// Rank 0: creates `dir` and removes a `.xdmf` left by an earlier run (it would point
/// into the `.h5` about to be truncated).
fn prepare_dir(dir: &Path, xdmf_path: &Path) -> Result<(), IoError> {
    fs::create_dir_all(dir).map_err(|source| IoError::File {
        file: dir.display().to_string(),
        action: "creating the output directory".into(),
        source,
    })?;
    match fs::remove_file(xdmf_path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(IoError::File {
            file: xdmf_path.display().to_string(),
            action: "removing the .xdmf of an earlier run".into(),
            source: e,
        }),
        _ => Ok(()),
    }
}

/// A stem becomes `<stem>.h5`, referred to as `<stem>.h5:/path` in the XML.
fn check_stem(stem: &str) -> Result<(), String> {
    if stem.is_empty() {
        return Err("empty stem".into());
    }
    if let Some(c) = stem
        .chars()
        .find(|c| matches!(c, '/' | '\\' | ':') || c.is_control())
    {
        return Err(format!("stem `{stem}` contains {c:?}"));
    }
    Ok(())
}

/// A field name becomes an HDF5 link name and an XML attribute value.
fn check_field_name(name: &str) -> Result<(), String> {
    if name.is_empty() || name == "." {
        return Err("empty name".into());
    }
    if let Some(c) = name.chars().find(|&c| c == '/' || c.is_control()) {
        return Err(format!("name contains {c:?}"));
    }
    Ok(())
}

/// Escapes the five XML special characters.
pub(crate) fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_checked() {
        assert!(check_stem("fields").is_ok());
        assert!(check_stem("a/b").is_err());
        assert!(check_stem("c:d").is_err());
        assert!(check_stem("").is_err());
        assert!(check_field_name("alpha.water").is_ok());
        assert!(check_field_name("u/x").is_err());
        assert!(check_field_name("").is_err());
    }

    /// Volume of each polyhedron of a `Mixed` stream by the divergence theorem over its
    /// faces, each split into triangles about its vertex mean (as `mesh::geometry`).
    fn stream_volumes(points: &[f64], topology: &[i64]) -> Vec<f64> {
        let x = |p: i64| {
            let p = p as usize;
            Vec3::new(points[3 * p], points[3 * p + 1], points[3 * p + 2])
        };
        let mut volumes = Vec::new();
        let mut i = 0;
        while i < topology.len() {
            assert_eq!(topology[i], XDMF_POLYHEDRON);
            let n_faces = topology[i + 1] as usize;
            i += 2;
            let mut v = 0.0;
            for _ in 0..n_faces {
                let n = topology[i] as usize;
                let face: Vec<Vec3> = topology[i + 1..i + 1 + n].iter().map(|&p| x(p)).collect();
                let c = face.iter().sum::<Vec3>() / n as f64;
                for k in 0..n {
                    v += c.dot(&(face[k] - c).cross(&(face[(k + 1) % n] - c))) / 6.0;
                }
                i += 1 + n;
            }
            volumes.push(v);
        }
        volumes
    }

    /// On a fully periodic box each cell must be written with the vertices of its own side
    /// of its periodic faces: a cell on the `b` side written with the `a`-side face
    /// would not be closed. Checked on the stream (each cell's volume) and through
    /// ParaView (tests/pvpython/check_xdmf.py: cell count, rank field, total volume 1).
    #[test]
    fn periodic_cells_are_written_from_their_own_side() {
        use crate::linalg::test_session;
        use crate::mesh::PeriodicPair;

        let s = test_session();
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let pairs = [("xmin", "xmax"), ("ymin", "ymax"), ("zmin", "zmax")]
            .map(|(a, b)| PeriodicPair::new(a, b));
        let mesh = Mesh::read_periodic(&root.join("meshes/periodic_box_4.msh"), s.world(), &pairs)
            .unwrap();
        assert_eq!(mesh.n_faces(), mesh.n_internal);
        let (points, topology) = local_mesh_streams(&mesh);
        let volumes = stream_volumes(&points, &topology);
        assert_eq!(volumes.len(), mesh.n_owned);
        for (c, v) in volumes.iter().enumerate() {
            assert!(
                (v - mesh.cell_volume[c]).abs() < 1e-12,
                "cell {c}: volume {v} in the stream, {} in the mesh",
                mesh.cell_volume[c]
            );
        }

        // One directory for all ranks: rank 0's process id.
        let mut id = std::process::id();
        s.world().process_at_rank(0).broadcast_into(&mut id);
        let size = s.world().size();
        let dir = std::env::temp_dir().join(format!("meniscus-xdmf-periodic-{id}-{size}"));
        let mut writer = XdmfWriter::create(&mesh, &dir, "fields").unwrap();
        let x: Vec<f64> = mesh.cell_centre[..mesh.n_owned]
            .iter()
            .map(|c| c.x)
            .collect();
        writer.write(0.0, &[("x", &x)], &[]).unwrap();
        if s.world().rank() == 0 {
            let mut pvpython = std::process::Command::new("pvpython");
            // Under mpirun: pvpython must start as its own singleton, not join this job.
            for (key, _) in std::env::vars_os() {
                let key_str = key.to_string_lossy();
                let launcher = [
                    "OMPI_", "PMIX_", "ORTE_", "OPAL_", "PRTE_", "PMI_", "HYDRA_",
                ]
                .iter()
                .any(|p| key_str.starts_with(p));
                if launcher && !key_str.starts_with("OMPI_ALLOW_RUN_AS_ROOT") {
                    pvpython.env_remove(&key);
                }
            }
            let out = pvpython
                .arg("--force-offscreen-rendering")
                .arg(root.join("tests/pvpython/check_xdmf.py"))
                .arg(writer.xdmf_path())
                .args(["--cells", "64", "--field", "rank", "--min", "0"])
                .args([
                    "--max",
                    &(size - 1).to_string(),
                    "--volume",
                    "1",
                    "--tol",
                    "1e-9",
                ])
                .output()
                .expect("cannot start pvpython (ci/setup.sh installs paraview)");
            assert!(
                out.status.success(),
                "ParaView: {}{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
            println!("{}", String::from_utf8_lossy(&out.stdout).trim());
            fs::remove_dir_all(&dir).ok();
        }
        s.world().barrier();
    }

    #[test]
    fn xml_is_escaped() {
        assert_eq!(xml_escape(r#"a<b>&"c'"#), "a&lt;b&gt;&amp;&quot;c&apos;");
    }
}
