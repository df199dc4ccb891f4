//! A particle-only run (`meniscus run` of a case with `[particles]` and no flow):
//! build the scene, insert, step the DEM to `[time] end_time`, write particle frames
//! (CSV history, XDMF/HDF5 points, optional Voronoi packing fraction) and
//! `summary.json`.
//!
//! Every rank advances the same replicated particle set (see [`super::dem`]); rank 0
//! writes. Bad input stops before the output folder exists; a failing step (non-finite
//! state, escaped particle, excessive overlap) stops with the particle named, after the
//! frames already written, which stay valid.

use std::collections::BTreeMap;
use std::time::Instant;

use mpi::topology::{Communicator, SimpleCommunicator};

use super::config::{self, DemScene, MeshInfo};
use super::dem::Dem;
use super::Vec3;
use crate::case::{Case, CaseError};
use crate::io::particles::{ParticleFrame, ParticleWriter};
use crate::io::Summary;
use crate::simulation::{default_out_dir, RunOptions, SimError};
use crate::timers::{process_cpu_seconds, Timers};

/// Builds the case's DEM scene (reads the mesh if walls or the domain come from it).
/// Collective (meshing a `.geo` happens on rank 0).
pub fn scene(case: &Case, comm: &SimpleCommunicator) -> Result<DemScene, SimError> {
    let section = case
        .file
        .particles
        .as_ref()
        .ok_or_else(|| SimError::Input("no [particles] section".into()))?;
    let raw = match &case.file.mesh {
        None => None,
        Some(_) => {
            let msh = crate::simulation::mesh_file(case, comm)?;
            Some(
                crate::mesh::gmsh::read_gmsh(&msh)
                    .map_err(|e| SimError::Mesh(crate::mesh::MeshError::from(e)))?,
            )
        }
    };
    let info = match &raw {
        None => None,
        Some(raw) => {
            let mut periodic = Vec::new();
            for [a, b] in case.file.mesh.iter().flat_map(|m| m.periodic.iter()) {
                let c = |name: &str| -> Result<Vec3, SimError> {
                    let k = raw.patch_index(name).ok_or_else(|| {
                        SimError::Input(format!(
                            "{}: mesh.periodic: the mesh has no patch `{name}`",
                            case.path.display()
                        ))
                    })?;
                    let mut s = Vec3::zeros();
                    let mut n = 0.0f64;
                    for f in raw.boundary_faces.iter().filter(|f| f.patch == k) {
                        for &v in &f.nodes {
                            s += raw.nodes[v];
                            n += 1.0;
                        }
                    }
                    Ok(s / n.max(1.0))
                };
                periodic.push(c(b)? - c(a)?);
            }
            Some(MeshInfo { raw, periodic })
        }
    };
    let text = &case.text;
    let line = |offset: usize| -> usize {
        if offset == 0 {
            0
        } else {
            text[..offset.min(text.len())].matches('\n').count() + 1
        }
    };
    config::build(section, info.as_ref(), &line).map_err(|(line, key, message)| {
        SimError::Case(CaseError::Invalid {
            file: case.path.display().to_string(),
            line,
            key,
            message,
        })
    })
}

fn frame<'a>(dem: &'a Dem, scalars: &'a [(&'a str, &'a [f64])]) -> ParticleFrame<'a> {
    let p = &dem.particles;
    ParticleFrame {
        step: dem.step,
        time: dem.time,
        id: &p.id,
        radius: &p.radius,
        material: &p.material,
        position: &p.x,
        velocity: &p.v,
        omega: &p.w,
        force: &p.f,
        scalars,
    }
}

struct Output {
    writer: Option<ParticleWriter>,
    packing: bool,
    frames: usize,
    last_packing_mean: f64,
}

impl Output {
    fn write(&mut self, dem: &Dem) -> Result<(), SimError> {
        let Some(w) = self.writer.as_mut() else {
            return Ok(());
        };
        let phi = if self.packing {
            let d = &dem.domain;
            let p = &dem.particles;
            let pk = super::voronoi::packing_fractions(&p.x, &p.radius, d.lo, d.hi, d.periodic)
                .map_err(|e| SimError::Input(format!("packing fraction: {e}")))?;
            self.last_packing_mean =
                pk.fraction.iter().sum::<f64>() / pk.fraction.len().max(1) as f64;
            Some(pk.fraction)
        } else {
            None
        };
        let scalars: Vec<(&str, &[f64])> = match &phi {
            Some(v) => vec![("packing_fraction", v.as_slice())],
            None => vec![],
        };
        w.write(&frame(dem, &scalars))
            .map_err(|e| SimError::ParticleOutput(e.to_string()))?;
        self.frames += 1;
        Ok(())
    }
}

/// Runs a particle-only case. Collective.
pub fn run(case: &Case, comm: &SimpleCommunicator, opts: &RunOptions) -> Result<Summary, SimError> {
    let rank = comm.rank();
    let started = (Instant::now(), process_cpu_seconds());
    let mut timers = Timers::default();
    let scene = {
        let _t = timers.scope("setup");
        scene(case, comm)?
    };
    let end_time = case
        .file
        .time
        .as_ref()
        .map(|t| *t.end_time.get_ref())
        .ok_or_else(|| SimError::Input("no [time] end_time".into()))?;
    if let Some(w) = &scene.dt_warning {
        crate::log0!(rank, "meniscus: WARNING: {w}");
    }
    let output = scene.output.clone();
    let rayleigh_dt = scene.rayleigh_dt;
    let mut dem = Dem::new(scene.setup);
    dem.add(&scene.particles);
    // A whole number of steps per output interval and to end_time: dt only shrinks here.
    let frames = output
        .interval
        .map(|i| (end_time / i).round().max(1.0) as u64)
        .unwrap_or(1);
    let every = ((end_time / frames as f64 / dem.dt) * (1.0 - 1e-12))
        .ceil()
        .max(1.0) as u64;
    let steps = every * frames;
    dem.dt = end_time / steps as f64;
    crate::log0!(
        rank,
        "meniscus: {} particles, dt = {:.4e} s ({}), {} steps to t = {:.4e} s; {} walls{}",
        dem.particles.len(),
        dem.dt,
        scene.dt_reason,
        steps,
        end_time,
        dem.walls.len(),
        if dem.van_der_waals.is_some() {
            ", van der Waals"
        } else {
            ""
        }
    );

    let out = opts
        .out
        .clone()
        .unwrap_or_else(|| default_out_dir(&case.path));
    let write = opts.write_fields.unwrap_or(case.file.output.fields);
    if rank == 0 {
        std::fs::create_dir_all(&out).map_err(|source| SimError::Io {
            path: out.display().to_string(),
            source,
        })?;
    }
    let mut output_state = Output {
        writer: if rank == 0 && write && (output.csv || output.xdmf) {
            Some(
                ParticleWriter::create(&out, output.csv, output.xdmf)
                    .map_err(|e| SimError::ParticleOutput(e.to_string()))?,
            )
        } else {
            None
        },
        packing: output.packing_fraction,
        frames: 0,
        last_packing_mean: f64::NAN,
    };
    dem.compute_forces()?;
    {
        let _t = timers.scope("output");
        output_state.write(&dem)?;
    }
    let e0 = dem.total_energy();
    let progress_every = (steps / 10).max(1);
    let loop_start = Instant::now();
    let mut dem_s = 0.0;
    let result: Result<(), SimError> = (|| {
        for s in 1..=steps {
            let t = Instant::now();
            dem.advance()?;
            dem_s += t.elapsed().as_secs_f64();
            if s % every == 0 || s == steps {
                let _t = timers.scope("output");
                output_state.write(&dem)?;
            }
            if opts.progress && s % progress_every == 0 {
                crate::log0!(
                    rank,
                    "meniscus: step {s}/{steps} t = {:.4e} s, contacts {} + {} wall, KE {:.4e} J, max overlap {:.2e} R",
                    dem.time,
                    dem.stats.contacts,
                    dem.stats.wall_contacts,
                    dem.kinetic_energy(),
                    dem.stats.max_overlap_ratio
                );
            }
        }
        dem.check_finite()?;
        Ok(())
    })();
    let loop_s = loop_start.elapsed().as_secs_f64();
    if let Some(w) = output_state.writer.take() {
        w.finish()
            .map_err(|e| SimError::ParticleOutput(e.to_string()))?;
    }
    result?;
    timers.add("dem", std::time::Duration::from_secs_f64(dem_s));

    let n = dem.particles.len() as f64;
    let mut metrics = BTreeMap::new();
    let mut put = |k: &str, v: f64| {
        metrics.insert(k.to_string(), v);
    };
    put("particles", n);
    put("steps", dem.step as f64);
    put("dt", dem.dt);
    put("rayleigh_dt", rayleigh_dt);
    put("dem_s", dem_s);
    put("loop_s", loop_s);
    put(
        "particle_steps_per_s",
        n * dem.step as f64 / dem_s.max(1e-12),
    );
    put("contacts", dem.stats.contacts as f64);
    put("wall_contacts", dem.stats.wall_contacts as f64);
    put("max_overlap_ratio", dem.stats.max_overlap_ratio);
    put("neighbour_rebuilds", dem.stats.rebuilds as f64);
    put("kinetic_energy", dem.kinetic_energy());
    put("total_energy", dem.total_energy());
    put("total_energy_initial", e0);
    put("frames", output_state.frames as f64);
    if output.packing_fraction && output_state.frames > 0 {
        put("packing_fraction_mean", output_state.last_packing_mean);
    }
    let cpu_local = process_cpu_seconds() - started.1;
    let summary = Summary {
        case: case.path.display().to_string(),
        mesh: case.mesh_file.display().to_string(),
        cells: 0,
        ranks: comm.size() as usize,
        wall_s: started.0.elapsed().as_secs_f64(),
        cpu_s: {
            let mut total = 0.0;
            mpi::traits::CommunicatorCollectives::all_reduce_into(
                comm,
                &cpu_local,
                &mut total,
                mpi::collective::SystemOperation::sum(),
            );
            total
        },
        effects: case.effects().iter().map(|s| s.to_string()).collect(),
        metrics,
        timings: timers.seconds(),
        solvers: BTreeMap::new(),
        quality: None,
        partition: Vec::new(),
    };
    crate::simulation::write_summary(&summary, &out, rank)?;
    Ok(summary)
}
