//! The particles as an effect of the time step: the DEM scene built from `[particles]`
//! (materials, walls, domain, insertion; reading the mesh when walls or the domain come
//! from it), the engine, and what the loop asks of it.
//!
//! Alone (no flow), one step of the loop is one DEM step of the fixed size the scene
//! chose (Eq. 46 with its safety factor, or the given `dt`), shortened once at the start
//! so that each output interval is a whole number of steps. With the resolved coupling,
//! one CFD step holds $i_c$ DEM sub-steps (Eq. 50) with the coupling's load fixed.
//!
//! Every rank advances the same replicated particle set (see [`super::dem`]); rank 0
//! writes. A failing step (non-finite state, escaped particle, excessive overlap) names
//! the particle ([`super::dem::DemError`]).

use super::config::{self, DemScene, MeshInfo};
use super::dem::{Dem, DemError, DemState, NewParticle};
use super::Vec3;
use crate::case::particles::ParticleOutputSection;
use crate::case::{Case, CaseError};
use crate::effect::{DtLimit, Effect, Metrics};
use crate::mesh::Mesh;
use mpi::topology::SimpleCommunicator;

/// Why the particles cannot be set up.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// A bad value in `[particles]` (names the file, line and key).
    #[error(transparent)]
    Case(#[from] CaseError),
    /// The mesh the walls or the domain come from cannot be read.
    #[error(transparent)]
    Mesh(#[from] crate::mesh::MeshError),
    /// The case and the mesh do not fit.
    #[error("{0}")]
    Input(String),
}

/// Builds the case's DEM scene from the raw mesh `raw` (when the case has one: walls
/// from its patches, the domain from its box and periodic pairs).
pub fn scene(case: &Case, raw: Option<&crate::mesh::raw::RawMesh>) -> Result<DemScene, SceneError> {
    let section = case
        .file
        .particles
        .as_ref()
        .ok_or_else(|| SceneError::Input("no [particles] section".into()))?;
    let info = match raw {
        None => None,
        Some(raw) => {
            let mut periodic = Vec::new();
            for [a, b] in case.file.mesh.iter().flat_map(|m| m.periodic.iter()) {
                let c = |name: &str| -> Result<Vec3, SceneError> {
                    let k = raw.patch_index(name).ok_or_else(|| {
                        SceneError::Input(format!(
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
    let fixed = case
        .file
        .coupling
        .as_ref()
        .is_some_and(|c| !c.fixed.is_empty());
    config::build(section, info.as_ref(), &line, fixed).map_err(|(line, key, message)| {
        SceneError::Case(CaseError::Invalid {
            file: case.path.display().to_string(),
            line,
            key,
            message,
        })
    })
}

/// Figures of the run so far.
#[derive(Debug, Clone, Copy, Default)]
pub struct ParticleStats {
    /// DEM sub-steps of the coupled steps.
    pub substeps: u64,
    /// Wall time in the DEM [s].
    pub dem_s: f64,
    /// Total energy after the insertion [J].
    pub initial_energy: f64,
    /// Mean Voronoi packing fraction of the last frame.
    pub last_packing_mean: f64,
    /// Frames written.
    pub frames: usize,
}

/// The particles of a run.
pub struct Particles {
    /// The engine.
    pub dem: Dem,
    /// The particles inserted at the start.
    pub inserted: Vec<NewParticle>,
    /// Output of the particle frames.
    pub output: ParticleOutputSection,
    /// Largest DEM step [s] (Eq. 46 with its safety, or the given one).
    pub dt_max: f64,
    /// Rayleigh step of the inserted particles (no safety factor) [s].
    pub rayleigh_dt: f64,
    /// Why the DEM step has its size (logged).
    pub dt_reason: String,
    /// Coupled to a flow: one loop step holds several DEM steps.
    pub coupled: bool,
    /// Figures of the run.
    pub stats: ParticleStats,
}

impl Particles {
    /// The case's particles, if it has `[particles]`: the scene built and inserted (the
    /// mesh `raw` read by the caller when the case has one). `end_time` and `coupled`
    /// fix the step of a particle-only run. Logs a warning when a given DEM step exceeds
    /// the safe one.
    pub fn from_case(
        case: &Case,
        raw: Option<&crate::mesh::raw::RawMesh>,
        comm: &SimpleCommunicator,
        coupled: bool,
    ) -> Result<Option<Particles>, SceneError> {
        use mpi::topology::Communicator;
        if case.file.particles.is_none() {
            return Ok(None);
        }
        let scene = scene(case, raw)?;
        let rank = comm.rank();
        if let Some(w) = &scene.dt_warning {
            crate::log0!(rank, "meniscus: WARNING: {w}");
        }
        let mut dem = Dem::new(scene.setup);
        let dt_max = dem.dt;
        dem.add(&scene.particles);
        Ok(Some(Particles {
            dem,
            inserted: scene.particles,
            output: scene.output,
            dt_max,
            rayleigh_dt: scene.rayleigh_dt,
            dt_reason: scene.dt_reason,
            coupled,
            stats: ParticleStats {
                last_packing_mean: f64::NAN,
                ..ParticleStats::default()
            },
        }))
    }

    /// A particle-only run: shortens the DEM step so that every output interval up to
    /// `end_time` is a whole number of steps; returns the interval between frames.
    pub fn fit_step_to_output(&mut self, end_time: f64) -> f64 {
        let frames = self
            .output
            .interval
            .map(|i| (end_time / i).round().max(1.0) as u64)
            .unwrap_or(1);
        let every = ((end_time / frames as f64 / self.dem.dt) * (1.0 - 1e-12))
            .ceil()
            .max(1.0) as u64;
        let steps = every * frames;
        self.dem.dt = end_time / steps as f64;
        end_time / frames as f64
    }

    /// The forces of the inserted particles, and the initial energy. Once, before the
    /// first step.
    pub fn start(&mut self) -> Result<(), DemError> {
        self.dem.compute_forces()?;
        self.stats.initial_energy = self.dem.total_energy();
        Ok(())
    }

    /// Clears the external load: the effects of the coming step add their parts.
    pub fn clear_load(&mut self) {
        let p = &mut self.dem.particles;
        p.f_ext.iter_mut().for_each(|f| *f = Vec3::zeros());
        p.t_ext.iter_mut().for_each(|t| *t = Vec3::zeros());
    }

    /// One CFD step of `dt` in DEM sub-steps (Eq. 50): `interval` of them if the case
    /// fixes it, else as many as [`Particles::dt_max`] needs. The external load stays
    /// fixed over them. Returns $i_c$.
    pub fn advance_coupled(&mut self, dt: f64, interval: Option<u64>) -> Result<u64, DemError> {
        let t0 = std::time::Instant::now();
        let ic = match interval {
            Some(n) => {
                self.dem.advance_sub_steps(dt, n)?;
                n
            }
            None => self.dem.advance_coupled(dt, self.dt_max)?,
        };
        self.stats.substeps += ic;
        self.stats.dem_s += t0.elapsed().as_secs_f64();
        Ok(ic)
    }

    /// Fails on the first particle with a non-finite state (the DEM checks every 64
    /// steps on its own; a coupled step checks after its sub-steps).
    pub fn check_finite(&self) -> Result<(), DemError> {
        self.dem.check_finite()
    }

    /// One DEM step of its own size (a particle-only run).
    pub fn advance(&mut self) -> Result<(), DemError> {
        let t0 = std::time::Instant::now();
        let r = self.dem.advance();
        self.stats.dem_s += t0.elapsed().as_secs_f64();
        r
    }

    /// The part of the last good state: particles and contact history.
    pub fn snapshot(&self, into: &mut DemState) {
        self.dem.save_state(into);
    }

    /// Puts back a [`Particles::snapshot`].
    pub fn restore(&mut self, from: &DemState) {
        self.dem.restore_state(from);
    }

    /// The Voronoi packing fraction of every particle (Eq. A.4) for the frame, if the
    /// output asks for it; records its mean.
    pub fn packing_fraction(&mut self) -> Result<Option<Vec<f64>>, String> {
        if !self.output.packing_fraction {
            return Ok(None);
        }
        let d = &self.dem.domain;
        let p = &self.dem.particles;
        let pk = super::voronoi::packing_fractions(&p.x, &p.radius, d.lo, d.hi, d.periodic)
            .map_err(|e| format!("packing fraction: {e}"))?;
        self.stats.last_packing_mean =
            pk.fraction.iter().sum::<f64>() / pk.fraction.len().max(1) as f64;
        Ok(Some(pk.fraction))
    }
}

impl Effect for Particles {
    fn name(&self) -> &'static str {
        "particles"
    }

    /// Alone, the DEM step (Eq. 46); coupled, none (the CFD step is sub-stepped).
    fn dt_limit(&self, _mesh: Option<&Mesh>, _last_dt: f64) -> Option<DtLimit> {
        (!self.coupled).then_some(DtLimit {
            dt: self.dem.dt,
            name: "DEM (Eq. 46)",
        })
    }

    fn metrics(&self, _mesh: Option<&Mesh>, _t: f64, m: &mut Metrics) {
        let dem = &self.dem;
        let n = dem.particles.len() as f64;
        let mut put = |k: &str, v: f64| {
            m.insert(k.to_string(), v);
        };
        put("particles", n);
        put("dem_s", self.stats.dem_s);
        if self.coupled {
            put("dem_substeps", self.stats.substeps as f64);
            return;
        }
        put("rayleigh_dt", self.rayleigh_dt);
        put(
            "particle_steps_per_s",
            n * dem.step as f64 / self.stats.dem_s.max(1e-12),
        );
        put("contacts", dem.stats.contacts as f64);
        put("wall_contacts", dem.stats.wall_contacts as f64);
        put("max_overlap_ratio", dem.stats.max_overlap_ratio);
        put("neighbour_rebuilds", dem.stats.rebuilds as f64);
        put("kinetic_energy", dem.kinetic_energy());
        put("total_energy", dem.total_energy());
        put("total_energy_initial", self.stats.initial_energy);
        put("frames", self.stats.frames as f64);
        if self.output.packing_fraction && self.stats.frames > 0 {
            put("packing_fraction_mean", self.stats.last_packing_mean);
        }
    }
}
