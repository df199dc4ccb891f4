//! `[particles]`: the schema of the DEM particles' section (materials, pair laws, walls,
//! the domain, insertion, van der Waals, the DEM time step and output). Its values are
//! checked, and the scene built, by [`crate::particles::config::build`]; here only what
//! the section needs from the rest of the case (a DEM-only case needs `[time]`).
//!
//! ```toml
//! [particles]
//! gravity = [0.0, 0.0, -9.81]
//! fluid_density = 0.0          # buoyancy -ρ_f V g until the coupling replaces it [kg/m³]
//! rayleigh_safety = 0.2        # dt = f_s Δt_R (Eq. 46) unless dt is given
//! # dt = 1e-6                  # [s]; a warning names both when dt > f_s Δt_R
//! # impact_velocity = 1.0      # [m/s]: also resolve a Hertz contact at this speed
//! # steps_per_contact = 100    #   with at least this many steps (1 % restitution)
//! # motion_axes = ["x", "y"]   # quasi-2D (paper 4.2.2): translate along these only
//! [particles.domain]           # box (or the mesh's bounds and periodic pairs)
//! min = [0.0, 0.0, 0.0]
//! max = [0.1, 0.1, 0.1]
//! periodic = ["x"]
//! walls = "wall"               # plane walls of this material on the non-periodic faces
//! [[particles.material]]
//! name = "glass"
//! density = 2500.0             # [kg/m³]
//! youngs_modulus = 5e6         # [Pa]
//! poisson_ratio = 0.45
//! [particles.contact]          # default pair law
//! restitution = 0.3
//! friction = 0.5
//! rolling_friction = 0.0
//! [[particles.pair]]           # a pair that differs
//! materials = ["glass", "wall"]
//! restitution = 0.5
//! [[particles.wall]]
//! name = "floor"
//! material = "wall"
//! plane = { point = [0, 0, 0], normal = [0, 0, 1] }   # or: patches = ["bottom"]
//! [particles.van_der_waals]   # the effect exists only with this section (Eqs. A.1–A.3)
//! surface_energy = 0.86e-3    # or hamaker_constant [J]
//! cutoff = 1e-8               # h_min [m]
//! range = 1e-6                # no force beyond this separation [m]
//! [[particles.insert]]
//! kind = "random"             # "list", "lattice", "random"
//! material = "glass"
//! radius = 1e-3
//! count = 1000
//! seed = 1
//! [particles.output]
//! interval = 1e-3             # [s]
//! ```

use serde::Deserialize;
use toml::Spanned;

use super::{yes, CaseError, CaseFile, InvalidFn, PoissonProblem};

fn default_safety() -> f64 {
    0.2
}
fn default_steps_per_contact() -> f64 {
    100.0
}
fn default_max_overlap() -> f64 {
    0.25
}
fn default_overlap_tolerance() -> f64 {
    1e-6
}
/// `[particles]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ParticlesSection {
    /// Gravity [m/s²] (default zero; with `[coupling]` it must equal `flow.gravity`).
    #[serde(default)]
    pub gravity: [f64; 3],
    /// Fluid density for the buoyancy $-\rho_f V\mathbf g$ of a DEM-only case [kg/m³]
    /// (default 0: none; 0 with `[coupling]`, where the flow's pressure gives it).
    #[serde(default)]
    pub fluid_density: f64,
    /// Safety factor $f_s$ of the Rayleigh step [-], in (0, 1] (paper: 0.1–0.3).
    #[serde(default = "default_safety")]
    pub rayleigh_safety: f64,
    /// DEM time step [s] (default: $f_s\Delta t_R$, or smaller to resolve
    /// `impact_velocity`; a warning names both when it exceeds them).
    #[schemars(with = "Option<f64>")]
    pub dt: Option<Spanned<f64>>,
    /// Characteristic impact speed whose Hertz contact must be resolved [m/s], > 0
    /// (absent: only the Rayleigh step limits dt).
    pub impact_velocity: Option<f64>,
    /// Steps per Hertz contact at `impact_velocity` [-].
    #[serde(default = "default_steps_per_contact")]
    pub steps_per_contact: f64,
    /// Verlet skin [m] (default 0: 0.1 of the largest radius).
    #[serde(default)]
    pub skin: f64,
    /// Largest overlap / radius before the run stops [-] (too large a step; Hertz theory
    /// itself is meant for overlaps of a few per cent).
    #[serde(default = "default_max_overlap")]
    pub max_overlap: f64,
    /// Velocity-dependent forces with the predicted end-of-step velocity (default; off:
    /// LIGGGHTS' half-step velocity).
    #[serde(default = "yes")]
    pub velocity_prediction: bool,
    /// Overlap / radius tolerated at insertion [-].
    #[serde(default = "default_overlap_tolerance")]
    pub overlap_tolerance: f64,
    /// Free translation axes, e.g. `["x", "y"]` (quasi-2D, paper 4.2.2; absent: all
    /// three).
    #[schemars(with = "Option<Vec<String>>")]
    pub motion_axes: Option<Spanned<Vec<String>>>,
    /// The box the particles move in (absent: the mesh's bounds and periodic pairs).
    pub domain: Option<DomainSection>,
    /// Materials of the particles and walls.
    #[serde(default)]
    #[schemars(with = "Vec<MaterialSection>")]
    pub material: Vec<Spanned<MaterialSection>>,
    /// Default pair law (absent: every pair of materials needs a `[[particles.pair]]`).
    pub contact: Option<ContactSection>,
    /// Pair laws that differ from the default.
    #[serde(default)]
    #[schemars(with = "Vec<PairSection>")]
    pub pair: Vec<Spanned<PairSection>>,
    /// Walls: planes or mesh patches.
    #[serde(default)]
    #[schemars(with = "Vec<WallSection>")]
    pub wall: Vec<Spanned<WallSection>>,
    /// Van der Waals attraction (Eqs. A.1–A.3; the effect exists only with this section).
    #[schemars(with = "Option<VdwSection>")]
    pub van_der_waals: Option<Spanned<VdwSection>>,
    /// Insertions of particles, in order.
    #[serde(default)]
    #[schemars(with = "Vec<InsertSection>")]
    pub insert: Vec<Spanned<InsertSection>>,
    /// Particle output.
    #[serde(default)]
    pub output: ParticleOutputSection,
}

/// `[particles.domain]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DomainSection {
    /// Lower corner [m].
    pub min: [f64; 3],
    /// Upper corner [m].
    pub max: [f64; 3],
    /// Periodic axes, e.g. `["x"]` (default none).
    #[serde(default)]
    pub periodic: Vec<String>,
    /// Material of plane walls on the non-periodic faces (none if absent).
    pub walls: Option<String>,
}

/// `[[particles.material]]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MaterialSection {
    /// Name, referred to by walls, pairs and insertions.
    pub name: String,
    /// Density [kg/m³] (walls: any positive value).
    #[serde(default = "wall_density")]
    pub density: f64,
    /// Young's modulus [Pa].
    pub youngs_modulus: f64,
    /// Poisson's ratio [-].
    pub poisson_ratio: f64,
    /// Contact angle of the liquid on this material [degrees], measured in the liquid,
    /// in (0, 180); used with `[coupling.capillary]` (default 90).
    pub contact_angle: Option<f64>,
}

fn wall_density() -> f64 {
    1.0
}

/// `[particles.contact]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ContactSection {
    /// Restitution coefficient [-].
    pub restitution: f64,
    /// Sliding friction coefficient [-].
    #[serde(default)]
    pub friction: f64,
    /// Rolling friction coefficient [-].
    #[serde(default)]
    pub rolling_friction: f64,
}

/// `[[particles.pair]]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PairSection {
    /// The two materials.
    pub materials: [String; 2],
    /// Restitution coefficient [-] (default: `[particles.contact]`'s).
    pub restitution: Option<f64>,
    /// Sliding friction coefficient [-] (default: `[particles.contact]`'s).
    pub friction: Option<f64>,
    /// Rolling friction coefficient [-] (default: `[particles.contact]`'s).
    pub rolling_friction: Option<f64>,
}

/// A plane.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlaneSection {
    /// A point on it [m].
    pub point: [f64; 3],
    /// Normal towards the particles [-] (normalised).
    pub normal: [f64; 3],
}

/// `[[particles.wall]]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WallSection {
    /// Name.
    pub name: String,
    /// Material, a `[[particles.material]]` name.
    pub material: String,
    /// A plane wall, e.g. `plane = { point = [0, 0, 0], normal = [0, 0, 1] }`.
    pub plane: Option<PlaneSection>,
    /// Or mesh patches (the case's `[mesh]`; default none).
    #[serde(default)]
    pub patches: Vec<String>,
}

/// `[particles.van_der_waals]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct VdwSection {
    /// Hamaker constant [J] (give it or `surface_energy`).
    pub hamaker_constant: Option<f64>,
    /// Surface energy density γ_s [J/m²] (Eq. A.3; give it or `hamaker_constant`).
    pub surface_energy: Option<f64>,
    /// Cut-off separation h_min [m].
    pub cutoff: f64,
    /// Largest separation with a force [m].
    pub range: f64,
}

/// Insertion kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum InsertKind {
    /// Explicit positions.
    List,
    /// A lattice filling a box.
    Lattice,
    /// Random non-overlapping.
    Random,
}

/// `[[particles.insert]]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct InsertSection {
    /// Kind of insertion.
    pub kind: InsertKind,
    /// Material, a `[[particles.material]]` name.
    pub material: String,
    /// Radius [m] (or `radius_range` for random).
    pub radius: Option<f64>,
    /// Uniform radius range [m] (random).
    pub radius_range: Option<[f64; 2]>,
    /// Centres (list) [m].
    #[serde(default)]
    pub positions: Vec<[f64; 3]>,
    /// Velocities (list; default zero) [m/s].
    #[serde(default)]
    pub velocities: Vec<[f64; 3]>,
    /// Angular velocities (list; default zero) [rad/s].
    #[serde(default)]
    pub angular_velocities: Vec<[f64; 3]>,
    /// Keep the given velocities (prescribed motion; forces are only recorded).
    #[serde(default)]
    pub prescribed: bool,
    /// Lattice kind (lattice).
    pub lattice: Option<Lattice>,
    /// Lower corner of the region (lattice, random) [m] (default: the domain's).
    pub min: Option<[f64; 3]>,
    /// Upper corner of the region (lattice, random) [m] (default: the domain's).
    pub max: Option<[f64; 3]>,
    /// Lattice spacing [m] (default: touching, 2 R).
    pub spacing: Option<f64>,
    /// Number of particles (random) [-].
    pub count: Option<usize>,
    /// Or the solid fraction of the region (random, mean radius) [-].
    pub solid_fraction: Option<f64>,
    /// Seed of the random generator (random) [-].
    #[serde(default)]
    pub seed: u64,
    /// Mean velocity [m/s] (lattice, random).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Uniform spread ± per component [m/s] (random).
    #[serde(default)]
    pub velocity_spread: [f64; 3],
    /// Most attempts (random) [-] (default 1000 per particle).
    pub max_attempts: Option<usize>,
}

/// `[particles.output]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ParticleOutputSection {
    /// Write every this much simulated time [s] (default: start and end).
    pub interval: Option<f64>,
    /// CSV history of the particles.
    #[serde(default = "yes")]
    pub csv: bool,
    /// XDMF/HDF5 points with the particles' fields.
    #[serde(default = "yes")]
    pub xdmf: bool,
    /// Voronoi packing fraction with each frame (Eq. A.4).
    #[serde(default)]
    pub packing_fraction: bool,
}

impl Default for ParticleOutputSection {
    fn default() -> Self {
        ParticleOutputSection {
            interval: None,
            csv: true,
            xdmf: true,
            packing_fraction: false,
        }
    }
}

/// Lattice kinds (`[[particles.insert]] lattice`; built by
/// [`crate::particles::insertion`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Lattice {
    /// Cubes of edge `spacing`.
    SimpleCubic,
    /// Hexagonal layers (rows `spacing` apart in x, offset rows √3/2 spacing apart in y),
    /// stacked ABAB at $\sqrt{2/3}$ spacing in z.
    HexagonalClosePacked,
    /// The same hexagonal layers stacked directly above each other (AA) at `spacing`
    /// in z: a single layer of the paper's Fig. A.3 when z holds one.
    Hexagonal,
}

/// `[particles]` without `[coupling]`: a DEM-only case, which needs `[time]` with an
/// end time and excludes `[poisson]` (the section's values are checked when the scene
/// is built, [`crate::particles::config::build`]).
pub(super) fn check(
    parsed: &CaseFile,
    poisson: Option<&PoissonProblem>,
    invalid: &InvalidFn<'_>,
) -> Result<(), CaseError> {
    if parsed.particles.is_some() && parsed.coupling.is_none() {
        if poisson.is_some() {
            return Err(invalid(
                0..0,
                "particles",
                "particles cannot be combined with [poisson]".into(),
            ));
        }
        match &parsed.time {
            Some(t) if *t.end_time.get_ref() > 0.0 => {}
            _ => {
                return Err(invalid(
                    0..0,
                    "time.end_time",
                    "a [particles] case needs [time] end_time > 0".into(),
                ))
            }
        }
    }
    Ok(())
}
