//! Particle output: a CSV table and an XDMF3 temporal collection over one HDF5 file, for
//! ParaView (`Xdmf3ReaderS`), VisIt and scripts.
//!
//! **Serial, rank 0 only.** The particle set is replicated on every MPI rank, so one rank
//! writes it: the caller constructs a [`ParticleWriter`] on its rank 0 only and never on
//! the others. Nothing here communicates; the HDF5 file is opened with the default
//! (POSIX) driver even though the library is built with MPI-IO, and it is a different file
//! from the mesh fields' parallel one ([`super::xdmf`]).
//!
//! One output series is up to three files in a directory that must exist:
//!
//! - `particles.csv` (if asked for): the header
//!   `time,id,x,y,z,vx,vy,vz,wx,wy,wz,fx,fy,fz`, then one row per particle per frame.
//!   Numbers are written in Rust's shortest round-trip form (`{:?}` of `f64`: `0.1`,
//!   `1e-7`), so [`read_csv`] gets back the very same bits. The file is flushed after
//!   each frame.
//! - `particles.h5` (if XDMF is asked for): created once, kept open, one group per frame,
//!   flushed after each frame.
//! - `particles.xdmf`: the light-data XML of all frames completely written so far,
//!   rewritten after each frame into `particles.xdmf.tmp` and renamed over the old one,
//!   so a run that stops half way keeps a valid `.xdmf` of the last complete frame. A
//!   stale `particles.xdmf` is removed by [`ParticleWriter::create`]; no `.xdmf` exists
//!   before the first frame.
//!
//! Layout of `particles.h5` ($N$ particles in the frame of step $n$; $N$ may change from
//! frame to frame, e.g. by insertion):
//!
//! | object | type, shape | content |
//! |---|---|---|
//! | `/` attribute `format_version` | u32 | 1 |
//! | `/` attribute `n_frames` | u64 | frames completely written |
//! | `/step_<n>` attributes `step`, `time` | u64, f64 | step $n$, its time \[s\] |
//! | `/step_<n>/id` | u64 `(N)` | particle ids |
//! | `/step_<n>/radius` | f64 `(N)` | radii \[m\] |
//! | `/step_<n>/material` | u32 `(N)` | material indices |
//! | `/step_<n>/position` | f64 `(N, 3)` | centres \[m\] |
//! | `/step_<n>/velocity` | f64 `(N, 3)` | translational velocities \[m/s\] |
//! | `/step_<n>/omega` | f64 `(N, 3)` | angular velocities \[rad/s\] |
//! | `/step_<n>/force` | f64 `(N, 3)` | total forces \[N\] |
//! | `/step_<n>/vertices` | i64 `(N)` | $0 \dots N-1$: the `Polyvertex` connectivity |
//! | `/step_<n>/<scalar>` | f64 `(N)` | an extra per-particle scalar of the frame |
//!
//! Each frame of the `.xdmf` is a `Uniform` grid with its `Time`, a `Polyvertex` topology
//! of $N$ one-node elements, the `XYZ` geometry from `position`, and the other datasets
//! of the group as node attributes (`Center="Node"`; velocity, omega and force as
//! `Vector`s). Extra scalars may differ from frame to frame. The topology needs its
//! connectivity (`vertices`) although it is trivial: without it ParaView's XDMF3 reader
//! makes the points but no cells, and a grid without cells is not drawn. The `id`s are
//! declared to XDMF as signed 64-bit integers (XDMF3 has no unsigned 64-bit type, and
//! ParaView 5.11 reads `UInt` of precision 8 as 32 bits): readers see ids of $2^{63}$ and
//! more clamped by HDF5's conversion, while the `.h5` and the CSV hold them exactly.
//!
//! Frames must come with increasing step numbers and increasing, finite times. After an
//! error from [`ParticleWriter::write`] the `.xdmf` on disk still describes only frames
//! completely written: the ones before, or, when only its rewrite failed, the ones before
//! without this frame (then written to the `.h5` and the CSV, and listed by the next
//! rewrite). After a failure writing the data, the CSV may hold some rows of the frame
//! and the `.h5` part of its group.

use std::fmt::Write as _;
use std::fs;
use std::io::{BufRead as _, BufReader, BufWriter, Write as _};
use std::path::{Path, PathBuf};

use hdf5::{Group, H5Type};

use super::xdmf::xml_escape;
use crate::mesh::Vec3;

/// Version of the HDF5 layout above (attribute `format_version`).
const FORMAT_VERSION: u32 = 1;

/// First line of `particles.csv`.
const CSV_HEADER: &str = "time,id,x,y,z,vx,vy,vz,wx,wy,wz,fx,fy,fz";

/// Names of the datasets every frame has; extra scalars may not take them.
const RESERVED: [&str; 8] = [
    "id", "radius", "material", "position", "velocity", "omega", "force", "vertices",
];

/// One output frame of the particle set (all slices the same length).
#[derive(Debug, Clone, Copy)]
pub struct ParticleFrame<'a> {
    /// Time-step number; names the frame's HDF5 group (`/step_<step>`).
    pub step: u64,
    /// Time of the frame \[s\].
    pub time: f64,
    /// Particle ids.
    pub id: &'a [u64],
    /// Radii \[m\].
    pub radius: &'a [f64],
    /// Material indices.
    pub material: &'a [u32],
    /// Centres \[m\].
    pub position: &'a [Vec3],
    /// Translational velocities \[m/s\].
    pub velocity: &'a [Vec3],
    /// Angular velocities \[rad/s\].
    pub omega: &'a [Vec3],
    /// Total forces \[N\].
    pub force: &'a [Vec3],
    /// Extra per-particle scalars written with the frame, e.g. ("packing_fraction", &phi), ("coordination", &z).
    pub scalars: &'a [(&'a str, &'a [f64])],
}

/// Errors of the particle output. Each names the file or directory concerned.
#[derive(Debug, thiserror::Error)]
pub enum ParticleIoError {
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
    /// A frame given to [`ParticleWriter::write`] cannot be written; nothing of it was.
    #[error("{dir}: frame of step {step}: {reason}")]
    Frame {
        /// The output directory.
        dir: String,
        /// Step of the frame.
        step: u64,
        /// What is wrong with it.
        reason: String,
    },
    /// A line of a CSV file read by [`read_csv`] is not as [`ParticleWriter`] writes it.
    #[error("{file}:{line}: {reason}")]
    Parse {
        /// The `.csv` file.
        file: String,
        /// Line number, from 1.
        line: usize,
        /// What is wrong with it.
        reason: String,
    },
}

/// One row of `particles.csv`: one particle in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CsvRow {
    /// Time of the frame \[s\].
    pub time: f64,
    /// Particle id.
    pub id: u64,
    /// Centre \[m\].
    pub position: Vec3,
    /// Translational velocity \[m/s\].
    pub velocity: Vec3,
    /// Angular velocity \[rad/s\].
    pub omega: Vec3,
    /// Total force \[N\].
    pub force: Vec3,
}

/// The open `particles.csv`.
struct CsvOut {
    path: PathBuf,
    out: BufWriter<fs::File>,
}

/// What the `.xdmf` says about one frame.
#[derive(Debug, Clone)]
struct FrameMeta {
    step: u64,
    time: f64,
    n: usize,
    scalars: Vec<String>,
}

/// The open `particles.h5` and the frames the `.xdmf` describes.
/// HDF5 opens its files without close-on-exec: a subprocess started while the file is
/// open (gmsh, say) would inherit the descriptor and, with it, HDF5's lock on the file,
/// so the file could not be opened again until that subprocess ended. Marks the
/// descriptor close-on-exec (sec2 driver; a no-op if the handle is unavailable).
fn close_on_exec(file: &hdf5::File) {
    let id = file.id();
    let mut handle: *mut std::ffi::c_void = std::ptr::null_mut();
    let status = hdf5::sync::sync(|| {
        // SAFETY: a valid open file id and an out-pointer to a local.
        unsafe { hdf5_sys::h5f::H5Fget_vfd_handle(id, hdf5_sys::h5p::H5P_DEFAULT, &mut handle) }
    });
    if status >= 0 && !handle.is_null() {
        // SAFETY: for the sec2 driver the handle points to the int file descriptor.
        unsafe {
            let fd = *(handle as *const libc::c_int);
            let flags = libc::fcntl(fd, libc::F_GETFD);
            if flags >= 0 {
                libc::fcntl(fd, libc::F_SETFD, flags | libc::FD_CLOEXEC);
            }
        }
    }
}

struct H5Out {
    path: PathBuf,
    xdmf_path: PathBuf,
    file: hdf5::File,
    frames: Vec<FrameMeta>,
}

/// Writes the particle output series of one run into a directory (see the
/// [module documentation](self) for the files and their layout).
///
/// Serial: construct it on rank 0 only. Call [`finish`](Self::finish) at the end to see
/// errors of the final flush and close; dropping the writer closes the files too, but
/// silently.
pub struct ParticleWriter {
    dir: PathBuf,
    csv: Option<CsvOut>,
    h5: Option<H5Out>,
    /// Step and time of the last frame written.
    last: Option<(u64, f64)>,
    n_frames: usize,
}

impl ParticleWriter {
    /// Creates `dir/particles.csv` (if csv) and `dir/particles.h5` + `dir/particles.xdmf` (if xdmf). `dir` exists.
    ///
    /// Existing files of those names are truncated; a stale `particles.xdmf` is removed
    /// when `xdmf` is set (it would point into the truncated `.h5`) and written again by
    /// the first [`write`](Self::write). With neither output the writer only checks the
    /// frames it is given.
    pub fn create(dir: &Path, csv: bool, xdmf: bool) -> Result<ParticleWriter, ParticleIoError> {
        let meta = fs::metadata(dir).map_err(|source| ParticleIoError::File {
            file: dir.display().to_string(),
            action: "opening the output directory".into(),
            source,
        })?;
        if !meta.is_dir() {
            return Err(ParticleIoError::File {
                file: dir.display().to_string(),
                action: "opening the output directory".into(),
                source: std::io::Error::other("not a directory"),
            });
        }

        let csv = if csv {
            let path = dir.join("particles.csv");
            let file = fs::File::create(&path).map_err(file_error(&path, "creating"))?;
            let mut out = BufWriter::new(file);
            writeln!(out, "{CSV_HEADER}")
                .and_then(|()| out.flush())
                .map_err(file_error(&path, "writing the header"))?;
            Some(CsvOut { path, out })
        } else {
            None
        };

        let h5 = if xdmf {
            let path = dir.join("particles.h5");
            let xdmf_path = dir.join("particles.xdmf");
            match fs::remove_file(&xdmf_path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(ParticleIoError::File {
                        file: xdmf_path.display().to_string(),
                        action: "removing the .xdmf of an earlier run".into(),
                        source: e,
                    })
                }
                _ => {}
            }
            let hdf = |action: &str| hdf5_error(&path, action);
            let file = hdf5::File::create(&path).map_err(hdf("creating the file"))?;
            close_on_exec(&file);
            file.new_attr::<u32>()
                .shape(())
                .create("format_version")
                .and_then(|a| a.write_scalar(&FORMAT_VERSION))
                .map_err(hdf("writing attribute /format_version"))?;
            file.new_attr::<u64>()
                .shape(())
                .create("n_frames")
                .and_then(|a| a.write_scalar(&0u64))
                .map_err(hdf("writing attribute /n_frames"))?;
            file.flush().map_err(hdf("flushing"))?;
            Some(H5Out {
                path,
                xdmf_path,
                file,
                frames: Vec::new(),
            })
        } else {
            None
        };

        Ok(ParticleWriter {
            dir: dir.to_path_buf(),
            csv,
            h5,
            last: None,
            n_frames: 0,
        })
    }

    /// Appends one frame: its rows to the CSV (then flushed), its group to the `.h5`
    /// (then flushed), then rewrites the `.xdmf` with all frames so far.
    ///
    /// All slices must have the length of `frame.id`; extra scalar names must be unique,
    /// non-empty, without `/`, `:` or control characters and none of the standard
    /// datasets' names; `step` and `time` must be larger than the previous frame's and
    /// `time` finite. A frame failing these checks is not written at all.
    pub fn write(&mut self, frame: &ParticleFrame) -> Result<(), ParticleIoError> {
        self.check(frame).map_err(|reason| ParticleIoError::Frame {
            dir: self.dir.display().to_string(),
            step: frame.step,
            reason,
        })?;
        if let Some(csv) = &mut self.csv {
            csv.write(frame)?;
        }
        if let Some(h5) = &mut self.h5 {
            h5.write_group(frame)?;
        }
        // The frame's data is complete in every file: it counts as written even if the
        // .xdmf cannot be rewritten now (the next frame's rewrite lists it).
        self.last = Some((frame.step, frame.time));
        self.n_frames += 1;
        match &self.h5 {
            Some(h5) => h5.write_xdmf(),
            None => Ok(()),
        }
    }

    /// Flushes and closes; the XDMF always describes only frames completely written (rewrite it after every frame via temp file + rename so a crash leaves a valid file describing the last good frame).
    pub fn finish(self) -> Result<(), ParticleIoError> {
        if let Some(csv) = self.csv {
            // Flushes what is buffered and returns the file.
            let file = csv
                .out
                .into_inner()
                .map_err(|e| file_error(&csv.path, "flushing")(e.into_error()))?;
            file.sync_all().map_err(file_error(&csv.path, "syncing"))?;
        }
        if let Some(h5) = self.h5 {
            let hdf = |action: &str| hdf5_error(&h5.path, action);
            h5.file.flush().map_err(hdf("flushing"))?;
            h5.file.close().map_err(hdf("closing the file"))?;
        }
        Ok(())
    }

    /// Number of frames written.
    pub fn n_frames(&self) -> usize {
        self.n_frames
    }

    /// `particles.csv`, if written.
    pub fn csv_path(&self) -> Option<&Path> {
        self.csv.as_ref().map(|c| c.path.as_path())
    }

    /// `particles.h5`, if written.
    pub fn h5_path(&self) -> Option<&Path> {
        self.h5.as_ref().map(|h| h.path.as_path())
    }

    /// `particles.xdmf`, if written (it exists once a frame has been).
    pub fn xdmf_path(&self) -> Option<&Path> {
        self.h5.as_ref().map(|h| h.xdmf_path.as_path())
    }

    /// Checks a frame before anything of it is written.
    fn check(&self, frame: &ParticleFrame) -> Result<(), String> {
        if !frame.time.is_finite() {
            return Err(format!("time {} is not finite", frame.time));
        }
        if let Some((step, time)) = self.last {
            if frame.step <= step {
                return Err(format!(
                    "step must be larger than the previous frame's step {step}"
                ));
            }
            if frame.time <= time {
                return Err(format!(
                    "time {:?} must be larger than the previous frame's time {time:?}",
                    frame.time
                ));
            }
        }
        let n = frame.id.len();
        let lengths = [
            ("radius", frame.radius.len()),
            ("material", frame.material.len()),
            ("position", frame.position.len()),
            ("velocity", frame.velocity.len()),
            ("omega", frame.omega.len()),
            ("force", frame.force.len()),
        ]
        .into_iter()
        .chain(frame.scalars.iter().map(|&(name, v)| (name, v.len())));
        for (name, len) in lengths {
            if len != n {
                return Err(format!("`{name}` has {len} values for {n} ids"));
            }
        }
        for (k, &(name, _)) in frame.scalars.iter().enumerate() {
            check_scalar_name(name).map_err(|reason| format!("scalar `{name}`: {reason}"))?;
            if frame.scalars[..k].iter().any(|&(other, _)| other == name) {
                return Err(format!("scalar `{name}` given twice"));
            }
        }
        Ok(())
    }
}

impl CsvOut {
    /// Writes the rows of one frame and flushes.
    fn write(&mut self, frame: &ParticleFrame) -> Result<(), ParticleIoError> {
        let t = frame.time;
        let out = &mut self.out;
        let written = (|| -> std::io::Result<()> {
            for i in 0..frame.id.len() {
                let (x, v, w, f) = (
                    frame.position[i],
                    frame.velocity[i],
                    frame.omega[i],
                    frame.force[i],
                );
                writeln!(
                    out,
                    "{t:?},{},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
                    frame.id[i], x.x, x.y, x.z, v.x, v.y, v.z, w.x, w.y, w.z, f.x, f.y, f.z
                )?;
            }
            out.flush()
        })();
        written.map_err(file_error(
            &self.path,
            &format!("writing the frame of step {}", frame.step),
        ))
    }
}

impl H5Out {
    /// Writes the group of one frame, updates `/n_frames` and flushes.
    fn write_group(&mut self, frame: &ParticleFrame) -> Result<(), ParticleIoError> {
        let name = format!("step_{}", frame.step);
        let hdf = |action: String| hdf5_error(&self.path, &action);
        let n = frame.id.len();
        let g = self
            .file
            .create_group(&name)
            .map_err(hdf(format!("creating group /{name}")))?;
        g.new_attr::<u64>()
            .shape(())
            .create("step")
            .and_then(|a| a.write_scalar(&frame.step))
            .map_err(hdf(format!("writing /{name} attribute step")))?;
        g.new_attr::<f64>()
            .shape(())
            .create("time")
            .and_then(|a| a.write_scalar(&frame.time))
            .map_err(hdf(format!("writing /{name} attribute time")))?;

        let vectors = [
            ("position", frame.position),
            ("velocity", frame.velocity),
            ("omega", frame.omega),
            ("force", frame.force),
        ];
        write_dataset(&g, "id", &[n], frame.id).map_err(hdf(format!("writing /{name}/id")))?;
        let vertices: Vec<i64> = (0..n as i64).collect();
        write_dataset(&g, "vertices", &[n], &vertices)
            .map_err(hdf(format!("writing /{name}/vertices")))?;
        write_dataset(&g, "radius", &[n], frame.radius)
            .map_err(hdf(format!("writing /{name}/radius")))?;
        write_dataset(&g, "material", &[n], frame.material)
            .map_err(hdf(format!("writing /{name}/material")))?;
        for (field, values) in vectors {
            let flat: &[f64] = bytemuck::cast_slice(values);
            write_dataset(&g, field, &[n, 3], flat)
                .map_err(hdf(format!("writing /{name}/{field}")))?;
        }
        for &(field, values) in frame.scalars {
            write_dataset(&g, field, &[n], values)
                .map_err(hdf(format!("writing /{name}/{field}")))?;
        }
        self.file
            .attr("n_frames")
            .and_then(|a| a.write_scalar(&(self.frames.len() as u64 + 1)))
            .map_err(hdf("updating attribute /n_frames".into()))?;
        self.file.flush().map_err(hdf("flushing".into()))?;

        self.frames.push(FrameMeta {
            step: frame.step,
            time: frame.time,
            n,
            scalars: frame.scalars.iter().map(|(s, _)| s.to_string()).collect(),
        });
        Ok(())
    }

    /// Writes the `.xdmf` of all frames to a temporary file and renames it.
    fn write_xdmf(&self) -> Result<(), ParticleIoError> {
        let xml = xdmf_text(&self.frames, "particles.h5");
        let tmp = self.xdmf_path.with_extension("xdmf.tmp");
        {
            let mut f = fs::File::create(&tmp).map_err(file_error(&tmp, "creating"))?;
            f.write_all(xml.as_bytes())
                .map_err(file_error(&tmp, "writing"))?;
            f.sync_all().map_err(file_error(&tmp, "syncing"))?;
        }
        fs::rename(&tmp, &self.xdmf_path).map_err(file_error(
            &self.xdmf_path,
            &format!("renaming {} to it", tmp.display()),
        ))
    }
}

/// The XML of the temporal collection over `frames`, whose heavy data is in `h5_name`
/// (a file name in the `.xdmf`'s directory).
fn xdmf_text(frames: &[FrameMeta], h5_name: &str) -> String {
    let h5 = xml_escape(h5_name);
    let mut s = String::new();
    // Writing into a String cannot fail: the fmt::Results below are always Ok.
    let _ = writeln!(s, r#"<?xml version="1.0" encoding="utf-8"?>"#);
    let _ = writeln!(s, r#"<Xdmf Version="3.0">"#);
    let _ = writeln!(s, r#"  <Domain>"#);
    let _ = writeln!(
        s,
        r#"    <Grid Name="particles" GridType="Collection" CollectionType="Temporal">"#
    );
    for frame in frames {
        let (n, step) = (frame.n, frame.step);
        let _ = writeln!(s, r#"      <Grid Name="step_{step}" GridType="Uniform">"#);
        let _ = writeln!(s, r#"        <Time Value="{:?}"/>"#, frame.time);
        let _ = writeln!(
            s,
            r#"        <Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1">"#
        );
        let _ = writeln!(
            s,
            r#"          <DataItem Dimensions="{n}" NumberType="Int" Precision="8" Format="HDF">{h5}:/step_{step}/vertices</DataItem>"#
        );
        let _ = writeln!(s, r#"        </Topology>"#);
        let _ = writeln!(s, r#"        <Geometry GeometryType="XYZ">"#);
        let _ = writeln!(
            s,
            r#"          <DataItem Dimensions="{n} 3" NumberType="Float" Precision="8" Format="HDF">{h5}:/step_{step}/position</DataItem>"#
        );
        let _ = writeln!(s, r#"        </Geometry>"#);
        let mut attribute = |name: &str, kind: &str, ty: &str| {
            let dims = if kind == "Vector" {
                format!("{n} 3")
            } else {
                n.to_string()
            };
            let name = xml_escape(name);
            let _ = writeln!(
                s,
                r#"        <Attribute Name="{name}" AttributeType="{kind}" Center="Node">"#
            );
            let _ = writeln!(
                s,
                r#"          <DataItem Dimensions="{dims}" {ty} Format="HDF">{h5}:/step_{step}/{name}</DataItem>"#
            );
            let _ = writeln!(s, r#"        </Attribute>"#);
        };
        let f64_type = r#"NumberType="Float" Precision="8""#;
        // XDMF3 has no unsigned 64-bit type: ParaView reads `UInt` `Precision="8"` as
        // 32 bits. As `Int` 8 the HDF5 library converts, exact below 2^63.
        attribute("id", "Scalar", r#"NumberType="Int" Precision="8""#);
        attribute("radius", "Scalar", f64_type);
        attribute("material", "Scalar", r#"NumberType="UInt" Precision="4""#);
        for name in ["velocity", "omega", "force"] {
            attribute(name, "Vector", f64_type);
        }
        for name in &frame.scalars {
            attribute(name, "Scalar", f64_type);
        }
        let _ = writeln!(s, r#"      </Grid>"#);
    }
    let _ = writeln!(s, r#"    </Grid>"#);
    let _ = writeln!(s, r#"  </Domain>"#);
    let _ = writeln!(s, r#"</Xdmf>"#);
    s
}

/// Reads back `particles.csv` (for tests and validations): rows of (time, id, position, velocity, omega, force).
///
/// The header must be exactly the one [`ParticleWriter`] writes; every other line must
/// have its 14 fields.
pub fn read_csv(path: &Path) -> Result<Vec<CsvRow>, ParticleIoError> {
    let file = fs::File::open(path).map_err(file_error(path, "opening"))?;
    let parse_error = |line: usize, reason: String| ParticleIoError::Parse {
        file: path.display().to_string(),
        line,
        reason,
    };
    let mut lines = BufReader::new(file).lines();
    let header = lines
        .next()
        .transpose()
        .map_err(file_error(path, "reading"))?
        .ok_or_else(|| parse_error(1, "empty file: no header".into()))?;
    let header = header.trim_end_matches('\r');
    if header != CSV_HEADER {
        return Err(parse_error(
            1,
            format!("header `{header}`, expected `{CSV_HEADER}`"),
        ));
    }
    let mut rows = Vec::new();
    for (k, line) in lines.enumerate() {
        let line = line.map_err(file_error(path, "reading"))?;
        let row = parse_row(line.trim_end_matches('\r'));
        rows.push(row.map_err(|reason| parse_error(k + 2, reason))?);
    }
    Ok(rows)
}

/// One data line of `particles.csv`.
fn parse_row(line: &str) -> Result<CsvRow, String> {
    let fields: Vec<&str> = line.split(',').collect();
    if fields.len() != 14 {
        return Err(format!("{} fields, expected 14", fields.len()));
    }
    let float = |k: usize| -> Result<f64, String> {
        fields[k]
            .trim()
            .parse::<f64>()
            .map_err(|e| format!("field {} `{}`: {e}", k + 1, fields[k]))
    };
    let vector = |k: usize| -> Result<Vec3, String> {
        Ok(Vec3::new(float(k)?, float(k + 1)?, float(k + 2)?))
    };
    let id = fields[1]
        .trim()
        .parse::<u64>()
        .map_err(|e| format!("field 2 (id) `{}`: {e}", fields[1]))?;
    Ok(CsvRow {
        time: float(0)?,
        id,
        position: vector(2)?,
        velocity: vector(5)?,
        omega: vector(8)?,
        force: vector(11)?,
    })
}

/// Creates dataset `name` of `shape` in `g` and writes `data` (row-major) into it.
fn write_dataset<T: H5Type>(
    g: &Group,
    name: &str,
    shape: &[usize],
    data: &[T],
) -> hdf5::Result<()> {
    let ds = g.new_dataset::<T>().shape(shape.to_vec()).create(name)?;
    // An empty dataset has nothing to write (and a zero-length write is not needed).
    if !data.is_empty() {
        ds.write_raw(data)?;
    }
    Ok(())
}

/// A scalar name becomes an HDF5 link name, part of an XDMF `file:/path` and an XML value.
fn check_scalar_name(name: &str) -> Result<(), String> {
    if name.is_empty() || name == "." {
        return Err("empty name".into());
    }
    if let Some(c) = name
        .chars()
        .find(|&c| c == '/' || c == ':' || c.is_control())
    {
        return Err(format!("name contains {c:?}"));
    }
    if RESERVED.contains(&name) {
        return Err("reserved for the dataset every frame has".into());
    }
    Ok(())
}

/// Maps an I/O error to [`ParticleIoError::File`] naming `path`.
fn file_error(path: &Path, action: &str) -> impl FnOnce(std::io::Error) -> ParticleIoError {
    let file = path.display().to_string();
    let action = action.to_string();
    move |source| ParticleIoError::File {
        file,
        action,
        source,
    }
}

/// Maps an HDF5 error to [`ParticleIoError::Hdf5`] naming `path`.
fn hdf5_error(path: &Path, action: &str) -> impl FnOnce(hdf5::Error) -> ParticleIoError {
    let file = path.display().to_string();
    let action = action.to_string();
    move |source| ParticleIoError::Hdf5 {
        file,
        action,
        source,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngCore, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A fresh, empty directory under the system temp directory.
    fn test_dir(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("meniscus-particles-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// The owned data behind one [`ParticleFrame`].
    struct Data {
        step: u64,
        time: f64,
        id: Vec<u64>,
        radius: Vec<f64>,
        material: Vec<u32>,
        position: Vec<Vec3>,
        velocity: Vec<Vec3>,
        omega: Vec<Vec3>,
        force: Vec<Vec3>,
        phi: Vec<f64>,
        z: Vec<f64>,
    }

    impl Data {
        /// `n` particles with plausible values: radius 1–2 mm, speed below 1 m/s.
        fn physical(step: u64, time: f64, n: usize) -> Data {
            let v = |k: usize, s: f64| {
                let a = 0.7 * k as f64 + s;
                Vec3::new(a.cos(), a.sin(), (2.0 * a).cos()) * 0.5
            };
            Data {
                step,
                time,
                id: (0..n as u64).map(|k| 100 + k).collect(),
                radius: (0..n).map(|k| 1e-3 * (1.0 + k as f64 / n as f64)).collect(),
                material: (0..n as u32).map(|k| k % 2).collect(),
                position: (0..n).map(|k| v(k, time) * 0.01).collect(),
                velocity: (0..n).map(|k| v(k, 1.0)).collect(),
                omega: (0..n).map(|k| v(k, 2.0) * 10.0).collect(),
                force: (0..n).map(|k| v(k, 3.0) * 1e-4).collect(),
                phi: (0..n).map(|k| 0.3 + 0.01 * k as f64).collect(),
                z: (0..n).map(|k| (k % 7) as f64).collect(),
            }
        }

        /// `n` particles whose floats are random bit patterns (any finite value:
        /// subnormals, huge exponents, -0) plus a few edge values, and whose ids and
        /// materials use the full integer range.
        fn awkward(step: u64, time: f64, n: usize, seed: u64) -> Data {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let edges = [
                -0.0,
                5e-324,
                f64::MIN_POSITIVE,
                f64::MAX,
                -f64::MAX,
                0.1,
                1.0 / 3.0,
            ];
            let mut k = 0usize;
            let mut float = move || loop {
                k += 1;
                if k % 5 == 0 {
                    return edges[(k / 5) % edges.len()];
                }
                let x = f64::from_bits(rng.next_u64());
                if x.is_finite() {
                    return x;
                }
            };
            let mut scalars = |n: usize| -> Vec<f64> { (0..n).map(|_| float()).collect() };
            let radius = scalars(n);
            let phi = scalars(n);
            let z = scalars(n);
            let mut vectors = |n: usize| -> Vec<Vec3> {
                let flat = scalars(3 * n);
                flat.chunks_exact(3)
                    .map(|c| Vec3::new(c[0], c[1], c[2]))
                    .collect()
            };
            let (position, velocity, omega, force) =
                (vectors(n), vectors(n), vectors(n), vectors(n));
            let mut ids = ChaCha8Rng::seed_from_u64(seed + 1);
            Data {
                step,
                time,
                id: (0..n)
                    .map(|k| if k == 0 { u64::MAX } else { ids.next_u64() })
                    .collect(),
                radius,
                material: (0..n)
                    .map(|k| if k == 0 { u32::MAX } else { ids.next_u32() })
                    .collect(),
                position,
                velocity,
                omega,
                force,
                phi,
                z,
            }
        }

        fn scalars(&self) -> [(&str, &[f64]); 2] {
            [("packing_fraction", &self.phi), ("coordination", &self.z)]
        }

        fn frame<'a>(&'a self, scalars: &'a [(&'a str, &'a [f64])]) -> ParticleFrame<'a> {
            ParticleFrame {
                step: self.step,
                time: self.time,
                id: &self.id,
                radius: &self.radius,
                material: &self.material,
                position: &self.position,
                velocity: &self.velocity,
                omega: &self.omega,
                force: &self.force,
                scalars,
            }
        }
    }

    fn same_bits(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits()
    }

    fn same_vec(a: &Vec3, b: &Vec3) -> bool {
        (0..3).all(|k| same_bits(a[k], b[k]))
    }

    #[test]
    fn csv_round_trip_is_bit_exact() {
        let dir = test_dir("csv");
        // Two frames, the second with more particles (insertion); awkward times too.
        let frames = [
            Data::awkward(3, 1.0 / 3.0, 5, 1),
            Data::awkward(7, 2.0 / 3.0 + 1e-17, 9, 2),
        ];
        let mut w = ParticleWriter::create(&dir, true, false).unwrap();
        assert!(w.h5_path().is_none() && w.xdmf_path().is_none());
        for d in &frames {
            w.write(&d.frame(&d.scalars())).unwrap();
        }
        assert_eq!(w.n_frames(), 2);
        let path = w.csv_path().unwrap().to_path_buf();
        w.finish().unwrap();

        let text = fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().next(), Some(CSV_HEADER));
        let rows = read_csv(&path).unwrap();
        assert_eq!(rows.len(), 5 + 9);
        let expected = frames
            .iter()
            .flat_map(|d| (0..d.id.len()).map(move |i| (d, i)));
        for (r, (d, i)) in rows.iter().zip(expected) {
            let ctx = format!("step {} particle {i}: {r:?}", d.step);
            assert!(same_bits(r.time, d.time), "{ctx}");
            assert_eq!(r.id, d.id[i], "{ctx}");
            assert!(same_vec(&r.position, &d.position[i]), "{ctx}");
            assert!(same_vec(&r.velocity, &d.velocity[i]), "{ctx}");
            assert!(same_vec(&r.omega, &d.omega[i]), "{ctx}");
            assert!(same_vec(&r.force, &d.force[i]), "{ctx}");
        }
        // -0.0 must survive as -0.0 (PartialEq would not tell).
        assert!(rows
            .iter()
            .any(|r| (0..3).any(|k| r.position[k].to_bits() == (-0.0f64).to_bits())));

        // A line that is not ours is reported with its line number.
        fs::write(&path, format!("{CSV_HEADER}\n1,2,3\n")).unwrap();
        let e = read_csv(&path).unwrap_err().to_string();
        assert!(e.contains(":2:") && e.contains("14"), "{e}");
        fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn hdf5_datasets_equal_the_input() {
        let dir = test_dir("h5");
        let frames = [Data::awkward(0, 0.0, 6, 3), Data::awkward(10, 1e-3, 11, 4)];
        let mut w = ParticleWriter::create(&dir, false, true).unwrap();
        assert!(w.csv_path().is_none());
        // Only the second frame has extra scalars.
        w.write(&frames[0].frame(&[])).unwrap();
        w.write(&frames[1].frame(&frames[1].scalars())).unwrap();
        let h5_path = w.h5_path().unwrap().to_path_buf();
        w.finish().unwrap();
        assert!(!dir.join("particles.csv").exists());

        let file = hdf5::File::open(&h5_path).unwrap();
        let root_u64 = |name: &str| file.attr(name).unwrap().read_scalar::<u64>().unwrap();
        assert_eq!(root_u64("n_frames"), 2);
        let version: u32 = file.attr("format_version").unwrap().read_scalar().unwrap();
        assert_eq!(version, FORMAT_VERSION);
        assert_eq!(file.member_names().unwrap(), ["step_0", "step_10"]);

        let floats = |group: &Group, name: &str, shape: &[usize]| -> Vec<f64> {
            let ds = group.dataset(name).unwrap();
            assert_eq!(ds.shape(), shape, "{name}");
            ds.read_raw::<f64>().unwrap()
        };
        for (k, d) in frames.iter().enumerate() {
            let n = d.id.len();
            let g = file.group(&format!("step_{}", d.step)).unwrap();
            let step: u64 = g.attr("step").unwrap().read_scalar().unwrap();
            let time: f64 = g.attr("time").unwrap().read_scalar().unwrap();
            assert_eq!(step, d.step);
            assert!(same_bits(time, d.time));

            let vertices = g.dataset("vertices").unwrap();
            assert_eq!(vertices.shape(), [n]);
            assert_eq!(
                vertices.read_raw::<i64>().unwrap(),
                (0..n as i64).collect::<Vec<_>>()
            );
            let id = g.dataset("id").unwrap();
            assert_eq!(id.shape(), [n]);
            assert_eq!(id.read_raw::<u64>().unwrap(), d.id);
            let material = g.dataset("material").unwrap();
            assert_eq!(material.shape(), [n]);
            assert_eq!(material.read_raw::<u32>().unwrap(), d.material);
            let radius = floats(&g, "radius", &[n]);
            assert!(radius.iter().zip(&d.radius).all(|(a, b)| same_bits(*a, *b)));
            let vectors = [
                ("position", &d.position),
                ("velocity", &d.velocity),
                ("omega", &d.omega),
                ("force", &d.force),
            ];
            for (name, expected) in vectors {
                let got = floats(&g, name, &[n, 3]);
                for (i, v) in expected.iter().enumerate() {
                    let row = Vec3::new(got[3 * i], got[3 * i + 1], got[3 * i + 2]);
                    assert!(same_vec(&row, v), "{name} of particle {i}: {row:?}, {v:?}");
                }
            }
            let mut members = g.member_names().unwrap();
            members.sort();
            if k == 0 {
                assert_eq!(members.len(), RESERVED.len());
            } else {
                assert_eq!(members.len(), RESERVED.len() + 2);
                for (name, expected) in d.scalars() {
                    let got = floats(&g, name, &[n]);
                    assert!(got.iter().zip(expected).all(|(a, b)| same_bits(*a, *b)));
                }
            }
        }
        drop(file);
        fs::remove_dir_all(&dir).ok();
    }

    /// `(Dimensions, HDF path)` of every heavy-data item of an `.xdmf` text.
    fn data_items(xml: &str) -> Vec<(Vec<usize>, String)> {
        xml.split("<DataItem ")
            .skip(1)
            .map(|item| {
                let dims = item
                    .split("Dimensions=\"")
                    .nth(1)
                    .and_then(|s| s.split('"').next())
                    .unwrap();
                let dims = dims.split(' ').map(|d| d.parse().unwrap()).collect();
                assert!(item.contains(r#"Format="HDF">particles.h5:"#), "{item}");
                let path = item
                    .split("particles.h5:")
                    .nth(1)
                    .and_then(|s| s.split('<').next())
                    .unwrap();
                (dims, path.to_string())
            })
            .collect()
    }

    /// `Time Value`s and `NumberOfElements` of the frames of an `.xdmf` text, in order.
    fn frames_of(xml: &str) -> Vec<(f64, usize)> {
        let attr = |s: &str, key: &str| -> String {
            s.split(&format!("{key}=\""))
                .nth(1)
                .and_then(|s| s.split('"').next())
                .unwrap()
                .to_string()
        };
        xml.split(r#"GridType="Uniform""#)
            .skip(1)
            .map(|grid| {
                let time = attr(grid, "<Time Value").parse().unwrap();
                let topology = grid.split("<Topology ").nth(1).unwrap();
                assert!(topology.contains(r#"TopologyType="Polyvertex""#));
                assert!(topology.contains(r#"NodesPerElement="1""#));
                (time, attr(topology, "NumberOfElements").parse().unwrap())
            })
            .collect()
    }

    /// Writes four frames of 0, 4, 6 and 10 particles (`MENISCUS_PARTICLES_OUT`, if set,
    /// keeps them in that directory for `tests/pvpython/check_particles.py`).
    #[test]
    fn xdmf_lists_the_frames_written() {
        let keep = std::env::var_os("MENISCUS_PARTICLES_OUT").map(PathBuf::from);
        let dir = match &keep {
            Some(d) => {
                fs::create_dir_all(d).unwrap();
                d.clone()
            }
            None => test_dir("xdmf"),
        };
        // A stale .xdmf of an earlier run is removed at creation.
        fs::write(dir.join("particles.xdmf"), "stale").unwrap();
        let mut w = ParticleWriter::create(&dir, true, true).unwrap();
        let xdmf = w.xdmf_path().unwrap().to_path_buf();
        assert!(!xdmf.exists());
        let frames = [
            Data::physical(0, 0.0, 0),
            Data::physical(50, 0.125, 4),
            Data::physical(100, 0.25, 6),
            Data::physical(150, 0.375, 10),
        ];
        let mut expected = Vec::new();
        for d in &frames {
            w.write(&d.frame(&d.scalars())).unwrap();
            expected.push((d.time, d.id.len()));
            // After every frame the .xdmf on disk lists exactly the frames so far.
            let xml = fs::read_to_string(&xdmf).unwrap();
            assert_eq!(frames_of(&xml), expected);
            assert!(!xdmf.with_extension("xdmf.tmp").exists());
        }

        // A rejected frame leaves the .xdmf as it was.
        let before = fs::read_to_string(&xdmf).unwrap();
        let late = Data::physical(200, 0.375, 3);
        let e = w.write(&late.frame(&[])).unwrap_err().to_string();
        assert!(
            e.contains("time") && e.contains(&dir.display().to_string()),
            "{e}"
        );
        assert_eq!(fs::read_to_string(&xdmf).unwrap(), before);
        let h5_path = w.h5_path().unwrap().to_path_buf();
        w.finish().unwrap();

        let xml = fs::read_to_string(&xdmf).unwrap();
        assert!(xml.starts_with(r#"<?xml version="1.0" encoding="utf-8"?>"#));
        assert!(xml.contains(r#"GridType="Collection" CollectionType="Temporal""#));
        assert_eq!(xml.matches("<Grid ").count(), 1 + frames.len());
        assert_eq!(xml.matches("</Grid>").count(), 1 + frames.len());
        assert_eq!(
            frames_of(&xml),
            [(0.0, 0), (0.125, 4), (0.25, 6), (0.375, 10)]
        );
        for name in [
            "id",
            "radius",
            "material",
            "velocity",
            "omega",
            "force",
            "packing_fraction",
            "coordination",
        ] {
            let tag = format!(r#"<Attribute Name="{name}" "#);
            assert_eq!(xml.matches(&tag).count(), frames.len(), "{name}");
        }
        assert_eq!(xml.matches(r#"Center="Node""#).count(), 8 * frames.len());
        assert_eq!(
            xml.matches(r#"AttributeType="Vector""#).count(),
            3 * frames.len()
        );
        // Every DataItem names a dataset of the .h5 with its shape.
        let file = hdf5::File::open(&h5_path).unwrap();
        let items = data_items(&xml);
        assert_eq!(items.len(), 10 * frames.len());
        for (dims, path) in items {
            let ds = file.dataset(&path).unwrap();
            assert_eq!(ds.shape(), dims, "{path}");
        }
        drop(file);
        // The CSV of the same run holds the 20 rows.
        assert_eq!(read_csv(&dir.join("particles.csv")).unwrap().len(), 20);
        if keep.is_none() {
            fs::remove_dir_all(&dir).ok();
        }
    }

    /// A run killed after some frames (the writer never finished or dropped) leaves a
    /// CSV with all their rows and an `.h5` that opens and holds every dataset the
    /// `.xdmf` names. The `.h5` is read from a byte copy, as another process would see it
    /// (this process still has the original open).
    #[test]
    fn a_killed_run_leaves_readable_files() {
        let dir = test_dir("killed");
        let mut w = ParticleWriter::create(&dir, true, true).unwrap();
        let frames = [Data::physical(1, 0.5, 3), Data::physical(2, 1.0, 7)];
        for d in &frames {
            w.write(&d.frame(&d.scalars())).unwrap();
        }
        let (h5_path, xdmf) = (
            w.h5_path().unwrap().to_path_buf(),
            w.xdmf_path().unwrap().to_path_buf(),
        );
        std::mem::forget(w);

        assert_eq!(read_csv(&dir.join("particles.csv")).unwrap().len(), 10);
        let xml = fs::read_to_string(&xdmf).unwrap();
        assert_eq!(frames_of(&xml), [(0.5, 3), (1.0, 7)]);
        let copy = dir.join("copy.h5");
        fs::copy(&h5_path, &copy).unwrap();
        let file = hdf5::File::open(&copy).unwrap();
        let n_frames: u64 = file.attr("n_frames").unwrap().read_scalar().unwrap();
        assert_eq!(n_frames, 2);
        for (dims, path) in data_items(&xml) {
            let ds = file.dataset(&path).unwrap();
            assert_eq!(ds.shape(), dims, "{path}");
            assert_eq!(
                ds.read_raw::<f64>().unwrap().len(),
                dims.iter().product::<usize>()
            );
        }
        let position = file.dataset("step_2/position").unwrap();
        let got = position.read_raw::<f64>().unwrap();
        assert_eq!(got, bytemuck::cast_slice::<Vec3, f64>(&frames[1].position));
        drop(file);
        fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_missing_directory_is_named_in_the_error() {
        let dir = test_dir("missing").join("does-not-exist");
        for (csv, xdmf) in [(true, true), (true, false), (false, true), (false, false)] {
            let e = match ParticleWriter::create(&dir, csv, xdmf) {
                Ok(_) => panic!("created a writer in {}", dir.display()),
                Err(e) => e.to_string(),
            };
            assert!(e.contains(&dir.display().to_string()), "{e}");
        }
        assert!(!dir.exists());
        let e = read_csv(&dir.join("particles.csv"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&dir.join("particles.csv").display().to_string()),
            "{e}"
        );
        fs::remove_dir_all(dir.parent().unwrap()).ok();
    }

    #[test]
    fn bad_frames_are_rejected_whole() {
        let dir = test_dir("bad");
        let mut w = ParticleWriter::create(&dir, true, true).unwrap();
        let d = Data::physical(5, 1.0, 3);
        let short = [("phi", &d.phi[..2])];
        let twice = [("phi", &d.phi[..]), ("phi", &d.z[..])];
        let reserved = [("radius", &d.phi[..])];
        let slash = [("a/b", &d.phi[..])];
        for (scalars, what) in [
            (&short[..], "2 values"),
            (&twice[..], "twice"),
            (&reserved[..], "reserved"),
            (&slash[..], "'/'"),
        ] {
            let e = w.write(&d.frame(scalars)).unwrap_err().to_string();
            assert!(e.contains(what) && e.contains("step 5"), "{e}");
        }
        let mut f = d.frame(&[]);
        f.time = f64::NAN;
        assert!(w.write(&f).unwrap_err().to_string().contains("not finite"));
        f.time = 1.0;
        f.force = &d.force[..1];
        assert!(w.write(&f).unwrap_err().to_string().contains("`force`"));
        w.write(&d.frame(&[])).unwrap();
        // The same step again, or an earlier one, is refused.
        let e = w.write(&Data::physical(5, 2.0, 3).frame(&[])).unwrap_err();
        assert!(e.to_string().contains("step"), "{e}");
        assert_eq!(w.n_frames(), 1);
        w.finish().unwrap();
        // Nothing of the rejected frames reached the files.
        assert_eq!(read_csv(&dir.join("particles.csv")).unwrap().len(), 3);
        let xml = fs::read_to_string(dir.join("particles.xdmf")).unwrap();
        assert_eq!(frames_of(&xml), [(1.0, 3)]);
        fs::remove_dir_all(&dir).ok();
    }
}
