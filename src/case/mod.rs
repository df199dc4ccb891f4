//! Case files: TOML, typed with serde, unknown keys rejected.
//!
//! ```toml
//! description = "manufactured-solution Poisson on hexahedra"
//! [mesh]
//! file = "../../meshes/hex_box.geo"   # .msh (gmsh 4.1) or .geo (meshed with gmsh -3)
//! parameters = { N = 8 }              # gmsh -setnumber, for .geo files
//! [poisson]                           # effect: -div(k grad u) = f
//! diffusivity = 1.0
//! exact_solution = "sin(pi*x)*sin(pi*y)*sin(pi*z)"
//! [boundary."*"]                      # "*" applies to every patch not named
//! type = "fixed_value"
//! value = "exact"
//! [solver.u]                          # PETSc options for the u solver (prefix u_)
//! ksp_rtol = 1e-10
//! [study]
//! parameter = "N"
//! values = [4, 8, 16, 32]
//! ```
//! Relative paths are relative to the case file. Which effects exist is decided here:
//! an effect's section present means the effect is built; absent means it costs nothing.
//! Errors name the file, the key and the line.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use crate::expr::Expr;

/// A problem with a case file. Always names the file.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The file cannot be read.
    #[error("{file}: cannot read case file: {source}")]
    Read {
        /// Case file.
        file: String,
        /// OS error.
        source: std::io::Error,
    },
    /// TOML syntax error, unknown key, missing key or wrong type (toml's message names
    /// the key and the line).
    #[error("{file}: {message}")]
    Parse {
        /// Case file.
        file: String,
        /// toml's message.
        message: String,
    },
    /// A value that parses but is not allowed.
    #[error("{file}:{line}: {key}: {message}")]
    Invalid {
        /// Case file.
        file: String,
        /// Line of the key (1-based; 0 if unknown).
        line: usize,
        /// Dotted TOML path.
        key: String,
        /// What is wrong.
        message: String,
    },
}

/// `[mesh]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSection {
    /// Mesh file, `.msh` or `.geo`, relative to the case file.
    pub file: Spanned<String>,
    /// Numbers passed to gmsh with `-setnumber` when meshing a `.geo` file.
    #[serde(default)]
    pub parameters: BTreeMap<String, f64>,
    /// Periodic patch pairs, e.g. `[["xmin", "xmax"]]`.
    #[serde(default)]
    pub periodic: Vec<[String; 2]>,
    /// Local refinement of a hexahedral mesh (`[[mesh.refine]]` tables `min`, `max`,
    /// `level`): the cells overlapping each box split `level` times, face neighbours kept
    /// within one level ([`crate::mesh::refine`]).
    #[serde(default)]
    pub refine: Vec<crate::mesh::refine::RefineBox>,
}

/// Gradient scheme used by explicit corrections.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GradientScheme {
    /// Least squares (exact for linear fields on any mesh).
    #[default]
    LeastSquares,
    /// Gauss with linear interpolation.
    GaussLinear,
}

/// `[poisson]`: steady diffusion $-\nabla\cdot(k\nabla u) = f$.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoissonSection {
    /// Name of the unknown (also the PETSc options prefix, `<field>_`).
    #[serde(default = "default_field")]
    pub field: String,
    /// Diffusivity $k$ [m²/s or field units]; must be > 0.
    pub diffusivity: Spanned<f64>,
    /// Source $f$ as an expression of x, y, z; if absent and `exact_solution` is given,
    /// $f = -k\nabla^2 u_{exact}$ is derived symbolically.
    pub source: Option<Spanned<String>>,
    /// Exact solution, enabling the error metrics (`l2_error`, `linf_error`).
    pub exact_solution: Option<Spanned<String>>,
    /// Gradient scheme for the non-orthogonal correction.
    #[serde(default)]
    pub gradient: GradientScheme,
    /// Most deferred non-orthogonal corrections after the first solve (0..=50).
    #[serde(default = "default_correctors")]
    pub non_orthogonal_correctors: Spanned<i64>,
    /// Stop correcting once a corrector changes u by less than this, relative to
    /// max |u| (0 = always run all correctors).
    #[serde(default = "default_correction_tolerance")]
    pub non_orthogonal_tolerance: Spanned<f64>,
}

fn default_correction_tolerance() -> Spanned<f64> {
    Spanned::new(0..0, 1e-6)
}

fn default_field() -> String {
    "u".into()
}

fn default_correctors() -> Spanned<i64> {
    Spanned::new(0..0, 2)
}

/// A boundary value: a number or an expression (`"exact"` = the exact solution).
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum ValueSpec {
    /// A constant.
    Number(f64),
    /// An expression of x, y, z, t, or `exact`.
    Expression(String),
}

/// Boundary condition kinds.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryKind {
    /// Dirichlet (`value` required).
    FixedValue,
    /// Neumann, outward normal gradient (`gradient` required).
    FixedGradient,
    /// Homogeneous Neumann.
    ZeroGradient,
    /// Flow: no-slip wall (u = 0, zero pressure gradient).
    Wall,
    /// Flow: wall moving tangentially (`velocity` required).
    MovingWall,
    /// Flow: free-slip wall (zero normal velocity, zero shear).
    Slip,
    /// Flow: prescribed velocity (`velocity` required).
    Inlet,
    /// Flow: prescribed pressure (`pressure`, default 0), zero-gradient velocity.
    Outlet,
}

impl BoundaryKind {
    /// Name as written in case files.
    pub fn name(self) -> &'static str {
        match self {
            BoundaryKind::FixedValue => "fixed_value",
            BoundaryKind::FixedGradient => "fixed_gradient",
            BoundaryKind::ZeroGradient => "zero_gradient",
            BoundaryKind::Wall => "wall",
            BoundaryKind::MovingWall => "moving_wall",
            BoundaryKind::Slip => "slip",
            BoundaryKind::Inlet => "inlet",
            BoundaryKind::Outlet => "outlet",
        }
    }

    /// True for the kinds a flow case uses.
    pub fn is_flow(self) -> bool {
        matches!(
            self,
            BoundaryKind::Wall
                | BoundaryKind::MovingWall
                | BoundaryKind::Slip
                | BoundaryKind::Inlet
                | BoundaryKind::Outlet
        )
    }
}

/// `[boundary.<patch>]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundarySection {
    /// Condition kind.
    #[serde(rename = "type")]
    pub kind: BoundaryKind,
    /// Face value for `fixed_value`.
    pub value: Option<ValueSpec>,
    /// Outward normal gradient for `fixed_gradient`.
    pub gradient: Option<ValueSpec>,
    /// Velocity components for `moving_wall` and `inlet` [m/s].
    pub velocity: Option<[ValueSpec; 3]>,
    /// Pressure for `outlet` [Pa].
    pub pressure: Option<ValueSpec>,
    /// Static contact angle [degrees, through the liquid] of a `wall`, `moving_wall` or
    /// `slip` patch of a free-surface case with surface tension (absent: 90°, the
    /// zero-gradient fraction's angle). It sets the slope of the interface's heights at
    /// the wall (Afkhami & Bussmann 2008's ghost heights, [`crate::interface::heights`]).
    pub contact_angle: Option<f64>,
}

/// Time integration of the flow.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeScheme {
    /// Backward Euler (first order).
    Euler,
    /// Second-order backward differences (Euler on the first step).
    #[default]
    Bdf2,
}

/// `[flow]`: incompressible Navier–Stokes (paper Eqs. 1–2 with constant density).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowSection {
    /// Density $\rho$ [kg/m³], > 0.
    pub density: Spanned<f64>,
    /// Dynamic viscosity $\mu$ [Pa s], > 0.
    pub viscosity: Spanned<f64>,
    /// Gravity [m/s²].
    #[serde(default)]
    pub gravity: [f64; 3],
    /// Convection scheme.
    #[serde(default)]
    pub convection: crate::discretisation::convection::ConvectionScheme,
    /// Time scheme (default `bdf2`; with a `[free_surface]` only `euler`, its default
    /// there: the explicit interface transport is first order in its coupling).
    pub time_scheme: Option<TimeScheme>,
    /// PISO pressure correctors per outer iteration (1..=10).
    #[serde(default = "default_piso")]
    pub correctors: Spanned<i64>,
    /// PIMPLE outer iterations per time step (1..=50).
    #[serde(default = "default_outer")]
    pub outer_correctors: Spanned<i64>,
    /// Stop the outer iterations once one changes u by less than this, relative to
    /// max |u| (0: always run all `outer_correctors`).
    #[serde(default)]
    pub outer_tolerance: f64,
    /// A step whose continuity error exceeds this stops the run (diverging or
    /// unconverged pressure); default 1e-6.
    #[serde(default = "default_max_continuity")]
    pub max_continuity_error: f64,
    /// Relative tolerance of the pressure solves before the last corrector of each outer
    /// iteration (OpenFOAM's `p` relTol; the last uses `-p_ksp_rtol`, OpenFOAM's `pFinal`).
    pub pressure_relative_tolerance: Option<f64>,
    /// Non-orthogonal corrections of each pressure solve (0..=10).
    #[serde(default)]
    pub non_orthogonal_correctors: usize,
    /// Solve the momentum predictor (else start the correctors from the old velocity).
    #[serde(default = "yes")]
    pub momentum_predictor: bool,
    /// Initial velocity components (numbers or expressions of x, y, z).
    pub initial_velocity: Option<[ValueSpec; 3]>,
    /// Initial pressure.
    pub initial_pressure: Option<ValueSpec>,
    /// Exact velocity, expressions of x, y, z, t: enables `velocity_l2_error`.
    pub exact_velocity: Option<[String; 3]>,
}

fn default_max_continuity() -> f64 {
    1e-6
}

fn default_piso() -> Spanned<i64> {
    Spanned::new(0..0, 2)
}

fn default_outer() -> Spanned<i64> {
    Spanned::new(0..0, 1)
}

/// `[time]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSection {
    /// End time [s], > 0.
    pub end_time: Spanned<f64>,
    /// Time step [s], > 0 (the initial one when `max_courant` is set). Required with
    /// `[flow]`; particle-only cases take theirs from `[particles]`.
    pub dt: Option<Spanned<f64>>,
    /// Adapt dt to keep the Courant number below this (0 < Co ≤ 10).
    pub max_courant: Option<Spanned<f64>>,
    /// Largest step when adapting [s] (default: 10 dt).
    pub max_dt: Option<f64>,
    /// Write fields every this much simulated time [s] (default: only the end).
    pub write_interval: Option<f64>,
}

/// `[output]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Write the fields as XDMF/HDF5.
    #[serde(default = "yes")]
    pub fields: bool,
}

fn yes() -> bool {
    true
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection { fields: true }
    }
}

/// `[study]`: a resolution ladder.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySection {
    /// gmsh parameter varied from level to level (for `.geo` meshes).
    pub parameter: Option<String>,
    /// Its values, coarse to fine.
    #[serde(default)]
    pub values: Vec<f64>,
    /// Alternatively, one mesh file per level (relative to the case file).
    #[serde(default)]
    pub files: Vec<String>,
    /// Extra solver configurations run on every level beside the default, as PETSc
    /// option strings, e.g. `{ jacobi = "-pc_type jacobi" }`.
    #[serde(default)]
    pub variants: BTreeMap<String, String>,
}

/// `[check]`: what the regression tests run.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckSection {
    /// Rank counts to run at.
    #[serde(default = "default_ranks")]
    pub ranks: Vec<usize>,
    /// Relative tolerance of metric comparisons.
    #[serde(default = "default_tol")]
    pub tolerance: f64,
}

fn default_ranks() -> Vec<usize> {
    vec![1, 2]
}

fn default_tol() -> f64 {
    1e-8
}

/// The file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseFile {
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The mesh (flow and Poisson cases; optional for particle-only cases).
    pub mesh: Option<MeshSection>,
    /// The Poisson effect.
    pub poisson: Option<PoissonSection>,
    /// Incompressible flow.
    pub flow: Option<FlowSection>,
    /// Time control (transient effects).
    pub time: Option<TimeSection>,
    /// Boundary conditions by patch name (`"*"` for all others).
    #[serde(default)]
    pub boundary: BTreeMap<String, BoundarySection>,
    /// PETSc options by field: `[solver.u] ksp_type = "cg"` sets `-u_ksp_type cg`.
    #[serde(default)]
    pub solver: BTreeMap<String, BTreeMap<String, toml::Value>>,
    /// Output.
    #[serde(default)]
    pub output: OutputSection,
    /// Resolution ladder.
    pub study: Option<StudySection>,
    /// Regression settings.
    pub check: Option<CheckSection>,
    /// Comparisons with reference curves, reported as metrics.
    #[serde(default)]
    pub compare: Vec<crate::probe::CompareSection>,
    /// The DEM particles (the effect exists only with this section).
    pub particles: Option<crate::particles::config::ParticlesSection>,
    /// Resolved CFD–DEM coupling of `[flow]` and `[particles]`.
    pub coupling: Option<CouplingSection>,
    /// The free surface: a liquid volume fraction (the effect exists only with this
    /// section; [`crate::interface`]).
    pub free_surface: Option<FreeSurfaceSection>,
}

/// `[free_surface]`: the liquid volume fraction $\alpha$ ([`crate::interface`]).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FreeSurfaceSection {
    /// The initial liquid as a level set of `x`, `y`, `z` [m]: liquid where it is
    /// positive. A signed distance, or any function whose gradient is at most 1 near its
    /// zero (cells are split where it may change sign).
    pub initial: Spanned<String>,
    /// Interface compression coefficient $c_\alpha$ (0: none; default 1).
    #[serde(default = "default_compression")]
    pub compression: f64,
    /// Times a cut tetrahedron is split when the initial fraction is computed (0 to 8,
    /// default 4: the linear interpolant on 4096 pieces of each cut tetrahedron).
    #[serde(default = "default_initial_depth")]
    pub initial_depth: u32,
    /// Time integration of the transport: `rk2` (default) or `euler`.
    #[serde(default)]
    pub time_scheme: crate::interface::vof::VofTime,
    /// `[free_surface.kinematic]`: a prescribed velocity instead of the flow solver
    /// (advection verification: Zalesak, Rider & Kothe).
    pub kinematic: Option<KinematicSection>,
    /// `[free_surface.gas]`: the second phase of a free-surface flow (`[flow]` density
    /// and viscosity are the liquid's).
    pub gas: Option<GasSection>,
    /// Surface tension coefficient $\sigma$ [N/m] (absent: no surface tension, and no
    /// curvature is computed).
    pub surface_tension: Option<f64>,
    /// Passes of the curvature filter (paper Eq. 25's area-weighted average; default 0:
    /// the height-function curvature needs none on the 2D drops, where 10 passes already
    /// slow the oscillating drop by 11 %, nor on the 3D water drop at density ratio 1000;
    /// the 3D sessile drop's contact line takes 10).
    #[serde(default = "default_curvature_filter")]
    pub curvature_filter: usize,
    /// The curvature estimator: `height_function` (default) or `level_set` (i-CLSVoF's
    /// reinitialised level set; give it a filter).
    #[serde(default)]
    pub curvature: crate::interface::curvature::CurvatureMethod,
    /// The stabilisation factor $C_{\Delta t}$ of the capillary time step (Eq. 49:
    /// $\Delta t \le C_{\Delta t}\min(\Delta t_\sigma, \Delta t_c)$ with Eqs. 47, 48; default 0.5,
    /// the middle of the paper's recommended 0.3–0.7).
    #[serde(default = "default_capillary_factor")]
    pub capillary_dt_factor: f64,
    /// `[free_surface.front]`: track the liquid front along a direction and compare it
    /// with a published curve.
    pub front: Option<FrontSection>,
    /// The exact curvature of a static interface [1/m] (a drop of radius R: 1/R in a
    /// slab, 2/R in 3D): the run reports `curvature_error` and `pressure_jump_error`
    /// against Laplace's $\sigma\kappa$.
    pub exact_curvature: Option<f64>,
    /// `[free_surface.oscillation]`: a shape oscillation's angular frequency from the
    /// kinetic energy's minima, against a reference.
    pub oscillation: Option<OscillationSection>,
    /// `[free_surface.sessile]`: a drop resting on a wall, its cap height and contact
    /// radius against the spherical (or, in a slab, circular) cap of its volume and angle.
    pub sessile: Option<SessileSection>,
    /// `[free_surface.bubble]`: a rising bubble's centroid, rise velocity and
    /// circularity against reference values and curves (Hysing et al. 2009).
    pub bubble: Option<BubbleSection>,
    /// Verification of the balanced-force discretisation: the force uses this curvature
    /// [1/m] in every cell near the interface instead of the estimate (a static drop then
    /// stays at rest to the solver's tolerance).
    pub prescribed_curvature: Option<f64>,
}

/// `[free_surface.oscillation]`: the kinetic energy of a shape oscillation of angular
/// frequency $\omega$ vanishes at $t_k = k\pi/\omega$; the run finds those minima
/// (parabolic interpolation) and reports $\omega = \pi/\overline{\Delta t_k}$ against
/// `frequency`, and the ratio of the last kinetic-energy maximum to the first (an
/// oscillation that decays or keeps its amplitude: at most 1).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OscillationSection {
    /// Reference angular frequency $\omega$ of the shape [rad/s] (e.g. Lamb's).
    pub frequency: f64,
    /// Largest relative frequency error accepted (`oscillation_pass`).
    pub tolerance: Option<f64>,
}

/// `[free_surface.gas]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GasSection {
    /// Density $\rho_g$ [kg/m³], > 0.
    pub density: Spanned<f64>,
    /// Dynamic viscosity $\mu_g$ [Pa s], > 0.
    pub viscosity: Spanned<f64>,
}

/// `[free_surface.front]`: the front $X(t) = \max\{(\mathbf C_P - \mathbf x_0)\cdot\hat{\mathbf e} :
/// \alpha_P \ge \tfrac12\}$ over the cell centres (OpenFOAM's `fieldExtents` with threshold
/// 0.5), written to `front.csv`; with a reference, compared in the scales the reference
/// is published in ($Z = X/L$ against $T = t/t_s$).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrontSection {
    /// Direction $\hat{\mathbf e}$ (normalised).
    pub direction: [f64; 3],
    /// Origin $\mathbf x_0$ [m].
    #[serde(default)]
    pub origin: [f64; 3],
    /// Length scale $L$ of the reference [m] (default 1).
    pub length_scale: Option<f64>,
    /// Time scale $t_s$ of the reference [s] (default 1).
    pub time_scale: Option<f64>,
    /// Reference times $T$ (in units of `time_scale`).
    #[serde(default)]
    pub reference_time: Vec<f64>,
    /// Reference front positions $Z$ (in units of `length_scale`).
    #[serde(default)]
    pub reference_position: Vec<f64>,
    /// Fit one shift $\Delta T$ of the reference's time origin (an experiment's release is
    /// not instantaneous): $Z(T - \Delta T)$ against $Z_{ref}(T)$, $\Delta T$ in $[-1, 1]$ by
    /// least squares; the shift and the RMS after it are reported, and `tolerance`
    /// applies to that RMS. Default false.
    #[serde(default)]
    pub fit_time_shift: bool,
    /// Largest RMS of $Z - Z_{ref}$ the validation accepts (reported as `front_pass`).
    pub tolerance: Option<f64>,
}

/// `[free_surface.sessile]`: a sessile drop's equilibrium against the cap of the same
/// volume meeting the wall at `angle` ([`crate::interface::sessile`]).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessileSection {
    /// A point of the wall plane [m].
    pub origin: [f64; 3],
    /// The wall's normal into the fluid: a coordinate axis, e.g. `[0, 1, 0]`.
    pub normal: [f64; 3],
    /// The contact angle of the reference cap [degrees].
    pub angle: f64,
    /// Largest relative error of height and contact radius accepted (default 0.02).
    pub tolerance: Option<f64>,
    /// The part of the drop inside the domain when symmetry planes cut it (a quarter:
    /// 0.25; default 1).
    pub fraction: Option<f64>,
}

/// `[free_surface.bubble]`: the gas bubble's benchmark quantities
/// ([`crate::interface::bubble`]) written to `bubble.csv` every step and, where a
/// reference is given, compared with it. Needs `flow.gravity` (the rise direction is
/// $-\mathbf g$).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BubbleSection {
    /// Reference largest mean rise velocity [m/s].
    pub max_velocity: Option<f64>,
    /// Reference time of the largest rise velocity [s].
    pub max_velocity_time: Option<f64>,
    /// Reference smallest circularity.
    pub min_circularity: Option<f64>,
    /// Reference time of the smallest circularity [s].
    pub min_circularity_time: Option<f64>,
    /// Reference centroid along the rise at the end of the run [m].
    pub final_centroid: Option<f64>,
    /// Reference curve of the rise velocity: `[[t, U_c], ...]`, times increasing.
    #[serde(default)]
    pub velocity_curve: Vec<[f64; 2]>,
    /// Reference curve of the centroid: `[[t, y_c], ...]`, times increasing.
    #[serde(default)]
    pub centroid_curve: Vec<[f64; 2]>,
    /// Largest relative error of the largest rise velocity accepted (`bubble_pass`;
    /// default 0.02).
    pub tolerance: Option<f64>,
}

/// `[free_surface.kinematic]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KinematicSection {
    /// Vector potential $\mathbf A(\mathbf x, t)$ [m²/s] of the velocity
    /// $\mathbf u = \nabla\times\mathbf A$, three expressions of `x`, `y`, `z`, `t`: the face
    /// fluxes are the circulations $\oint\mathbf A\cdot d\mathbf l$ around the faces, so their
    /// sum over every cell vanishes to round-off on any mesh.
    pub vector_potential: Spanned<[String; 3]>,
}

fn default_curvature_filter() -> usize {
    0
}

fn default_capillary_factor() -> f64 {
    0.5
}

fn default_compression() -> f64 {
    crate::interface::vof::DEFAULT_COMPRESSION
}

fn default_initial_depth() -> u32 {
    4
}

/// `[free_surface]` resolved.
#[derive(Debug, Clone)]
pub struct FreeSurfaceSettings {
    /// Initial level set.
    pub initial: Expr,
    /// $c_\alpha$.
    pub compression: f64,
    /// Splits of cut tetrahedra.
    pub initial_depth: u32,
    /// Time integration.
    pub time_scheme: crate::interface::vof::VofTime,
    /// The prescribed velocity's vector potential, with the run's time limits.
    pub kinematic: Option<([Expr; 3], KinematicTime)>,
    /// The gas of a free-surface flow: (density [kg/m³], viscosity [Pa s]).
    pub gas: Option<(f64, f64)>,
    /// $\sigma$ [N/m], if the case has surface tension.
    pub surface_tension: Option<f64>,
    /// Curvature filter passes.
    pub curvature_filter: usize,
    /// The curvature estimator.
    pub curvature: crate::interface::curvature::CurvatureMethod,
    /// $C_{\Delta t}$ of Eq. 47.
    pub capillary_dt_factor: f64,
    /// Front tracking.
    pub front: Option<FrontSection>,
    /// Exact curvature of a static interface [1/m].
    pub exact_curvature: Option<f64>,
    /// A curvature imposed on the force instead of the estimate [1/m] (verification).
    pub prescribed_curvature: Option<f64>,
    /// Shape-oscillation analysis.
    pub oscillation: Option<OscillationSection>,
    /// Sessile-drop analysis: wall origin, normal axis and sign, reference angle [rad],
    /// tolerance.
    pub sessile: Option<crate::interface::sessile::Sessile>,
    /// Rising-bubble analysis: the references.
    pub bubble: Option<crate::interface::bubble::BubbleReference>,
}

/// `[time]` of a kinematic free-surface run.
#[derive(Debug, Clone, Copy)]
pub struct KinematicTime {
    /// End time [s].
    pub end_time: f64,
    /// Step limits.
    pub limits: crate::step::TimeLimits,
    /// Field output interval [s].
    pub write_interval: Option<f64>,
}

/// `[coupling]`: resolved CFD–DEM (paper sections 3.1–3.3).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CouplingSection {
    /// DEM sub-steps per CFD step $i_c$ (Eq. 50); default: as many as the DEM step needs.
    pub interval: Option<u64>,
    /// How the particles act on the flow: `implicit` (default; forcing inside the flow
    /// step, second-order surface, Eq. 16 over the forced cells, see
    /// [`crate::coupling::forcing`]) or `paper` (section 3.2 as printed: the flow step
    /// ignores the particles, the correction imposes them weighted by the solid fraction,
    /// force by Eq. 16).
    #[serde(default)]
    pub forcing: ForcingKind,
    /// Virtual-mass coefficient $C_v$ of the added-mass stabilisation
    /// ([`crate::particles::dem::Dem::set_virtual_mass`]): $m_v = C_v \rho_f V_p$; 0 turns
    /// it off.
    #[serde(default = "default_virtual_mass")]
    pub virtual_mass: f64,
    /// Retraction $r_d$ of the forced no-slip surface into the particle, in local cell
    /// sizes ($R_i - r_d V_c^{1/3}$ classifies and reconstructs the forced cells; the
    /// particle's volume, void fraction and DEM radius stay $R_i$); see
    /// [`crate::coupling::forcing`]. 0 forces the nominal surface.
    #[serde(default = "default_retraction")]
    pub retraction: f64,
    /// `[coupling.lubrication]`: the lubrication correction below the resolved gap
    /// ([`crate::particles::contact::lubrication`]); absent: off.
    pub lubrication: Option<LubricationSection>,
    /// `[coupling.reference]`: published values the run reports its error against
    /// (`*_error` metrics, for `meniscus study`).
    pub reference: Option<CouplingReference>,
}

/// `[coupling.reference]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CouplingReference {
    /// Peak settling speed of particle 0 along gravity [m/s]: the run reports
    /// `peak_settling_velocity_error`, relative.
    pub peak_settling_velocity: Option<f64>,
    /// Terminal settling speed of particle 0 along gravity [m/s], compared with its speed
    /// at the end of the run: `terminal_settling_velocity_error`, relative.
    pub terminal_settling_velocity: Option<f64>,
    /// A measured vertical velocity of particle 0 against time (CSV relative to the case
    /// file: `#` comments, one header line, then t [s], u_z [m/s]): the run reports
    /// `velocity_curve_error`, the RMS of computed − measured at the measured times
    /// inside the run over the largest measured |u_z|.
    pub velocity_curve: Option<PathBuf>,
    /// A measured gap between particle 0 and the first `[[particles.wall]]` plane, in
    /// particle diameters, against time (CSV as `velocity_curve`): `gap_curve_error`,
    /// the RMS deviation in diameters.
    pub gap_curve: Option<PathBuf>,
}

/// `[coupling.lubrication]`.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LubricationSection {
    /// Cut-off gap $\delta_c$ [m]; default twice the cell size the particles are resolved
    /// with (the mean $V^{1/3}$ of the cells they cover at the start).
    pub cutoff: Option<f64>,
    /// Smallest gap $\delta_{min}$ [m]; default $10^{-3}$ of the smallest radius.
    pub min_gap: Option<f64>,
}

fn default_virtual_mass() -> f64 {
    DEFAULT_VIRTUAL_MASS
}

/// Default `[coupling] virtual_mass`.
pub const DEFAULT_VIRTUAL_MASS: f64 = 1.0;

fn default_retraction() -> f64 {
    crate::coupling::forcing::DEFAULT_RETRACTION
}

/// `[coupling] forcing`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForcingKind {
    /// Implicit direct forcing in the flow step.
    #[default]
    Implicit,
    /// Paper section 3.2 as printed.
    Paper,
}

/// A validated case, ready to build a simulation from.
#[derive(Debug, Clone)]
pub struct Case {
    /// The case file.
    pub path: PathBuf,
    /// Its text (for line numbers of later errors).
    pub text: String,
    /// Parsed contents.
    pub file: CaseFile,
    /// Mesh file, resolved against the case directory.
    pub mesh_file: PathBuf,
    /// gmsh parameters for `.geo` meshes.
    pub mesh_parameters: BTreeMap<String, f64>,
    /// Resolved Poisson problem, if the case has one.
    pub poisson: Option<PoissonProblem>,
    /// Resolved flow settings, if the case has flow.
    pub flow: Option<FlowSettings>,
    /// Resolved free surface, if the case has one.
    pub free_surface: Option<FreeSurfaceSettings>,
}

/// `[flow]` and `[time]` validated.
#[derive(Debug, Clone)]
pub struct FlowSettings {
    /// Density [kg/m³].
    pub density: f64,
    /// Dynamic viscosity [Pa s].
    pub viscosity: f64,
    /// Gravity [m/s²].
    pub gravity: [f64; 3],
    /// Convection scheme.
    pub convection: crate::discretisation::convection::ConvectionScheme,
    /// Time scheme.
    pub time_scheme: TimeScheme,
    /// PISO correctors.
    pub correctors: usize,
    /// Most PIMPLE outer iterations.
    pub outer_correctors: usize,
    /// Relative velocity change that ends the outer iterations.
    pub outer_tolerance: f64,
    /// Continuity error that stops the run.
    pub max_continuity_error: f64,
    /// Pressure rtol of non-final correctors.
    pub pressure_relative_tolerance: Option<f64>,
    /// Pressure non-orthogonal corrections.
    pub non_orthogonal_correctors: usize,
    /// Solve the momentum predictor.
    pub momentum_predictor: bool,
    /// Initial velocity.
    pub initial_velocity: [ValueSpec; 3],
    /// Initial pressure.
    pub initial_pressure: ValueSpec,
    /// Exact velocity (x, y, z, t).
    pub exact_velocity: Option<[Expr; 3]>,
    /// End time [s].
    pub end_time: f64,
    /// (Initial) time step [s].
    pub dt: f64,
    /// Courant limit for adaptive stepping.
    pub max_courant: Option<f64>,
    /// Largest adaptive step [s].
    pub max_dt: f64,
    /// Output interval [s].
    pub write_interval: Option<f64>,
}

/// `[poisson]` with its expressions parsed.
#[derive(Debug, Clone)]
pub struct PoissonProblem {
    /// Name of the unknown.
    pub field: String,
    /// Diffusivity.
    pub diffusivity: f64,
    /// Source term $f$.
    pub source: Expr,
    /// Exact solution.
    pub exact: Option<Expr>,
    /// Gradient scheme.
    pub gradient: GradientScheme,
    /// Most deferred corrections.
    pub non_orthogonal_correctors: usize,
    /// Relative change below which corrections stop.
    pub non_orthogonal_tolerance: f64,
}

/// `[free_surface.bubble]` checked.
fn bubble_reference(
    b: &BubbleSection,
    parsed: &CaseFile,
    invalid: &dyn Fn(std::ops::Range<usize>, &str, String) -> CaseError,
) -> Result<crate::interface::bubble::BubbleReference, CaseError> {
    let gravity = parsed.flow.as_ref().map_or([0.0; 3], |f| f.gravity);
    if gravity.iter().all(|&g| g == 0.0) {
        return Err(invalid(
            0..0,
            "free_surface.bubble",
            "needs flow.gravity (the bubble rises against it)".into(),
        ));
    }
    let positive = |key: &str, v: Option<f64>| -> Result<(), CaseError> {
        match v {
            Some(x) if !(x.is_finite() && x > 0.0) => Err(invalid(
                0..0,
                &format!("free_surface.bubble.{key}"),
                format!("must be > 0 (got {x})"),
            )),
            _ => Ok(()),
        }
    };
    positive("max_velocity", b.max_velocity)?;
    positive("max_velocity_time", b.max_velocity_time)?;
    positive("min_circularity", b.min_circularity)?;
    positive("min_circularity_time", b.min_circularity_time)?;
    positive("tolerance", b.tolerance)?;
    if let Some(c) = b.final_centroid {
        if !c.is_finite() {
            return Err(invalid(
                0..0,
                "free_surface.bubble.final_centroid",
                format!("must be finite (got {c})"),
            ));
        }
    }
    for (key, curve) in [
        ("velocity_curve", &b.velocity_curve),
        ("centroid_curve", &b.centroid_curve),
    ] {
        if curve.iter().flatten().any(|x| !x.is_finite())
            || curve.windows(2).any(|w| w[1][0] <= w[0][0])
        {
            return Err(invalid(
                0..0,
                &format!("free_surface.bubble.{key}"),
                "must be [t, value] pairs of finite numbers with t increasing".into(),
            ));
        }
    }
    for (key, value, time) in [
        ("max_velocity_time", b.max_velocity, b.max_velocity_time),
        (
            "min_circularity_time",
            b.min_circularity,
            b.min_circularity_time,
        ),
    ] {
        if time.is_some() && value.is_none() {
            return Err(invalid(
                0..0,
                &format!("free_surface.bubble.{key}"),
                format!(
                    "needs free_surface.bubble.{}",
                    key.trim_end_matches("_time")
                ),
            ));
        }
    }
    Ok(crate::interface::bubble::BubbleReference {
        max_velocity: b.max_velocity.map(|v| (v, b.max_velocity_time)),
        min_circularity: b.min_circularity.map(|c| (c, b.min_circularity_time)),
        final_centroid: b.final_centroid,
        velocity_curve: b.velocity_curve.clone(),
        centroid_curve: b.centroid_curve.clone(),
        tolerance: b.tolerance.unwrap_or(0.02),
    })
}

/// `[free_surface]` checked and resolved; `invalid` builds the error naming the key.
fn free_surface_settings(
    fs: &FreeSurfaceSection,
    parsed: &CaseFile,
    invalid: &dyn Fn(std::ops::Range<usize>, &str, String) -> CaseError,
) -> Result<FreeSurfaceSettings, CaseError> {
    let initial = Expr::parse(fs.initial.get_ref())
        .map_err(|m| invalid(fs.initial.span(), "free_surface.initial", m))?;
    if !(fs.compression >= 0.0 && fs.compression <= 4.0) {
        return Err(invalid(
            0..0,
            "free_surface.compression",
            format!("must be in [0, 4] (got {})", fs.compression),
        ));
    }
    if fs.initial_depth > 8 {
        return Err(invalid(
            0..0,
            "free_surface.initial_depth",
            format!("must be at most 8 (got {})", fs.initial_depth),
        ));
    }
    if parsed.mesh.is_none() {
        return Err(invalid(
            0..0,
            "mesh",
            "[free_surface] needs a [mesh] section".into(),
        ));
    }
    let kinematic = match &fs.kinematic {
        None => {
            if parsed.flow.is_none() {
                return Err(invalid(
                    0..0,
                    "free_surface",
                    "a free surface moves with [flow] (its density and viscosity are the \
                     liquid's, [free_surface.gas] the gas's) or with a prescribed \
                     [free_surface.kinematic] vector_potential = [...]"
                        .into(),
                ));
            }
            if parsed.poisson.is_some() || parsed.particles.is_some() {
                return Err(invalid(
                    0..0,
                    "free_surface",
                    "a free-surface flow cannot yet be combined with [poisson] or [particles]"
                        .into(),
                ));
            }
            if let Some(tm) = &parsed.time {
                if let Some(c) = &tm.max_courant {
                    if *c.get_ref() > 1.0 {
                        return Err(invalid(
                            c.span(),
                            "time.max_courant",
                            format!(
                                "must be <= 1 for the explicit interface transport (got {})",
                                c.get_ref()
                            ),
                        ));
                    }
                }
            }
            None
        }
        Some(k) => {
            if parsed.flow.is_some() || parsed.poisson.is_some() || parsed.particles.is_some() {
                return Err(invalid(
                    0..0,
                    "free_surface.kinematic",
                    "a prescribed velocity excludes [flow], [poisson] and [particles]".into(),
                ));
            }
            let span = k.vector_potential.span();
            let a = k.vector_potential.get_ref();
            let e = |text: &str| {
                Expr::parse(text).map_err(|m| {
                    invalid(span.clone(), "free_surface.kinematic.vector_potential", m)
                })
            };
            let potential = [e(&a[0])?, e(&a[1])?, e(&a[2])?];
            let Some(tm) = &parsed.time else {
                return Err(invalid(
                    0..0,
                    "time",
                    "[free_surface.kinematic] needs a [time] section".into(),
                ));
            };
            let (end_time, limits) = time_limits(
                tm,
                1.0,
                " for the explicit interface transport",
                "[free_surface]",
                invalid,
            )?;
            Some((
                potential,
                KinematicTime {
                    end_time,
                    limits,
                    write_interval: tm.write_interval,
                },
            ))
        }
    };
    let gas = match (&fs.gas, &kinematic) {
        (Some(_), Some(_)) => {
            return Err(invalid(
                0..0,
                "free_surface.gas",
                "a prescribed velocity ([free_surface.kinematic]) has no phases".into(),
            ))
        }
        (None, None) => {
            return Err(invalid(
                0..0,
                "free_surface.gas",
                "a free-surface flow needs the gas: [free_surface.gas] density = ..., \
                 viscosity = ..."
                    .into(),
            ))
        }
        (Some(g), None) => Some((
            positive_value(&g.density, "free_surface.gas.density", invalid)?,
            positive_value(&g.viscosity, "free_surface.gas.viscosity", invalid)?,
        )),
        (None, Some(_)) => None,
    };
    if let Some(fr) = &fs.front {
        let d = crate::mesh::Vec3::from(fr.direction);
        if !(d.norm() > 0.0 && d.norm().is_finite()) {
            return Err(invalid(
                0..0,
                "free_surface.front.direction",
                "must be a non-zero vector".into(),
            ));
        }
        for (key, v) in [
            ("length_scale", fr.length_scale),
            ("time_scale", fr.time_scale),
            ("tolerance", fr.tolerance),
        ] {
            if let Some(v) = v {
                if !(v > 0.0 && v.is_finite()) {
                    return Err(invalid(
                        0..0,
                        &format!("free_surface.front.{key}"),
                        format!("must be > 0 (got {v})"),
                    ));
                }
            }
        }
        if fr.reference_time.len() != fr.reference_position.len() {
            return Err(invalid(
                0..0,
                "free_surface.front.reference_position",
                format!(
                    "has {} values for {} reference_time values",
                    fr.reference_position.len(),
                    fr.reference_time.len()
                ),
            ));
        }
        if fr.reference_time.windows(2).any(|w| w[1] <= w[0]) {
            return Err(invalid(
                0..0,
                "free_surface.front.reference_time",
                "must increase".into(),
            ));
        }
    }
    if let Some(sigma) = fs.surface_tension {
        if !(sigma > 0.0 && sigma.is_finite()) {
            return Err(invalid(
                0..0,
                "free_surface.surface_tension",
                format!("must be > 0 [N/m] (got {sigma})"),
            ));
        }
        if kinematic.is_some() {
            return Err(invalid(
                0..0,
                "free_surface.surface_tension",
                "a prescribed velocity ([free_surface.kinematic]) has no forces".into(),
            ));
        }
    }
    if fs.curvature_filter > 50 {
        return Err(invalid(
            0..0,
            "free_surface.curvature_filter",
            format!("must be at most 50 (got {})", fs.curvature_filter),
        ));
    }
    if !(fs.capillary_dt_factor > 0.0 && fs.capillary_dt_factor <= 10.0) {
        return Err(invalid(
            0..0,
            "free_surface.capillary_dt_factor",
            format!("must be in (0, 10] (got {})", fs.capillary_dt_factor),
        ));
    }
    if let Some(k) = fs.exact_curvature {
        if !k.is_finite() || fs.surface_tension.is_none() {
            return Err(invalid(
                0..0,
                "free_surface.exact_curvature",
                "needs a finite value and free_surface.surface_tension".into(),
            ));
        }
    }
    if let Some(k) = fs.prescribed_curvature {
        if !k.is_finite() || fs.surface_tension.is_none() {
            return Err(invalid(
                0..0,
                "free_surface.prescribed_curvature",
                "needs a finite value and free_surface.surface_tension".into(),
            ));
        }
    }
    if let Some(o) = &fs.oscillation {
        if !(o.frequency > 0.0 && o.frequency.is_finite()) {
            return Err(invalid(
                0..0,
                "free_surface.oscillation.frequency",
                format!("must be > 0 [rad/s] (got {})", o.frequency),
            ));
        }
    }
    let sessile = match &fs.sessile {
        None => None,
        Some(se) => {
            if fs.surface_tension.is_none() {
                return Err(invalid(
                    0..0,
                    "free_surface.sessile",
                    "needs free_surface.surface_tension".into(),
                ));
            }
            let axis = (0..3).find(|&d| {
                (se.normal[d].abs() - 1.0).abs() < 1e-12
                    && (0..3).all(|k| k == d || se.normal[k] == 0.0)
            });
            let Some(axis) = axis else {
                return Err(invalid(
                    0..0,
                    "free_surface.sessile.normal",
                    format!(
                        "must be a coordinate axis such as [0, 1, 0] (got {:?})",
                        se.normal
                    ),
                ));
            };
            if !(se.angle > 0.0 && se.angle < 180.0) {
                return Err(invalid(
                    0..0,
                    "free_surface.sessile.angle",
                    format!(
                        "must be strictly between 0 and 180 degrees (got {})",
                        se.angle
                    ),
                ));
            }
            let tolerance = se.tolerance.unwrap_or(0.02);
            if tolerance.is_nan() || tolerance <= 0.0 {
                return Err(invalid(
                    0..0,
                    "free_surface.sessile.tolerance",
                    format!("must be > 0 (got {tolerance})"),
                ));
            }
            let fraction = se.fraction.unwrap_or(1.0);
            if !(fraction > 0.0 && fraction <= 1.0) {
                return Err(invalid(
                    0..0,
                    "free_surface.sessile.fraction",
                    format!("must be in (0, 1] (got {fraction})"),
                ));
            }
            Some(crate::interface::sessile::Sessile {
                fraction,
                origin: crate::mesh::Vec3::from(se.origin),
                axis,
                sign: se.normal[axis].signum(),
                angle: se.angle.to_radians(),
                tolerance,
            })
        }
    };
    let bubble = match &fs.bubble {
        None => None,
        Some(b) => Some(bubble_reference(b, parsed, invalid)?),
    };
    Ok(FreeSurfaceSettings {
        bubble,
        sessile,
        oscillation: fs.oscillation.clone(),
        exact_curvature: fs.exact_curvature,
        prescribed_curvature: fs.prescribed_curvature,
        surface_tension: fs.surface_tension,
        curvature_filter: fs.curvature_filter,
        curvature: fs.curvature,
        capillary_dt_factor: fs.capillary_dt_factor,
        initial,
        compression: fs.compression,
        initial_depth: fs.initial_depth,
        time_scheme: fs.time_scheme,
        kinematic,
        gas,
        front: fs.front.clone(),
    })
}

/// A finite value > 0, or the error naming `key` at its line.
fn positive_value(
    v: &Spanned<f64>,
    key: &str,
    invalid: &dyn Fn(std::ops::Range<usize>, &str, String) -> CaseError,
) -> Result<f64, CaseError> {
    let x = *v.get_ref();
    if x > 0.0 && x.is_finite() {
        Ok(x)
    } else {
        Err(invalid(v.span(), key, format!("must be > 0 (got {x})")))
    }
}

/// `[time]`: the end time and the step limits; `max_courant` at most `co_limit` (`why`
/// says for what), `dt` required (`effect` names the section that needs it).
fn time_limits(
    tm: &TimeSection,
    co_limit: f64,
    why: &str,
    effect: &str,
    invalid: &dyn Fn(std::ops::Range<usize>, &str, String) -> CaseError,
) -> Result<(f64, crate::step::TimeLimits), CaseError> {
    let positive = |v: &Spanned<f64>, key: &str| positive_value(v, key, invalid);
    let end_time = positive(&tm.end_time, "time.end_time")?;
    let dt = match &tm.dt {
        Some(dt) => positive(dt, "time.dt")?,
        None => {
            return Err(invalid(
                0..0,
                "time.dt",
                format!("is required with {effect}"),
            ))
        }
    };
    let max_courant = match &tm.max_courant {
        None => None,
        Some(c) => {
            let x = positive(c, "time.max_courant")?;
            if x > co_limit {
                return Err(invalid(
                    c.span(),
                    "time.max_courant",
                    format!("must be <= {co_limit}{why} (got {x})"),
                ));
            }
            Some(x)
        }
    };
    Ok((
        end_time,
        crate::step::TimeLimits {
            dt,
            max_courant,
            max_dt: tm.max_dt.unwrap_or(10.0 * dt),
        },
    ))
}

fn line_of(text: &str, offset: usize) -> usize {
    if offset == 0 && text.is_empty() {
        return 0;
    }
    text[..offset.min(text.len())].matches('\n').count() + 1
}

impl Case {
    /// Reads, parses and validates a case file.
    pub fn load(path: &Path) -> Result<Case, CaseError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| CaseError::Read {
            file: file.clone(),
            source,
        })?;
        Case::from_str(path, &text)
    }

    /// Parses and validates case text that was read from `path`.
    pub fn from_str(path: &Path, text: &str) -> Result<Case, CaseError> {
        let file = path.display().to_string();
        let parsed: CaseFile = toml::from_str(text).map_err(|e| CaseError::Parse {
            file: file.clone(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let invalid =
            |span: std::ops::Range<usize>, key: &str, message: String| CaseError::Invalid {
                file: file.clone(),
                line: if span.is_empty() && span.start == 0 {
                    0
                } else {
                    line_of(text, span.start)
                },
                key: key.to_string(),
                message,
            };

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

        let poisson = match &parsed.poisson {
            None => None,
            Some(p) => {
                let k = *p.diffusivity.get_ref();
                if !(k > 0.0 && k.is_finite()) {
                    return Err(invalid(
                        p.diffusivity.span(),
                        "poisson.diffusivity",
                        format!("must be > 0 (got {k})"),
                    ));
                }
                let n = *p.non_orthogonal_correctors.get_ref();
                if !(0..=50).contains(&n) {
                    return Err(invalid(
                        p.non_orthogonal_correctors.span(),
                        "poisson.non_orthogonal_correctors",
                        format!("must be between 0 and 50 (got {n})"),
                    ));
                }
                let tol = *p.non_orthogonal_tolerance.get_ref();
                if !(0.0..1.0).contains(&tol) {
                    return Err(invalid(
                        p.non_orthogonal_tolerance.span(),
                        "poisson.non_orthogonal_tolerance",
                        format!("must be in [0, 1) (got {tol})"),
                    ));
                }
                let exact = match &p.exact_solution {
                    None => None,
                    Some(s) => Some(
                        Expr::parse(s.get_ref())
                            .map_err(|m| invalid(s.span(), "poisson.exact_solution", m))?,
                    ),
                };
                let source = match (&p.source, &exact) {
                    (Some(s), _) => Expr::parse(s.get_ref())
                        .map_err(|m| invalid(s.span(), "poisson.source", m))?,
                    (None, Some(e)) => {
                        let lap = e
                            .laplacian()
                            .map_err(|m| invalid(0..0, "poisson.exact_solution", m))?;
                        Expr::parse(&format!("-({k})*({})", lap.text()))
                            .map_err(|m| invalid(0..0, "poisson.source", m))?
                    }
                    (None, None) => {
                        return Err(invalid(
                            0..0,
                            "poisson.source",
                            "missing: give `source`, or `exact_solution` to derive it".into(),
                        ))
                    }
                };
                if !p
                    .field
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_')
                    || p.field.is_empty()
                {
                    return Err(invalid(
                        0..0,
                        "poisson.field",
                        format!("`{}` must be a plain identifier", p.field),
                    ));
                }
                Some(PoissonProblem {
                    field: p.field.clone(),
                    diffusivity: k,
                    source,
                    exact,
                    gradient: p.gradient,
                    non_orthogonal_correctors: n as usize,
                    non_orthogonal_tolerance: tol,
                })
            }
        };
        let flow = match (&parsed.flow, &parsed.time) {
            (None, None) => None,
            (Some(_), None) => {
                return Err(invalid(
                    0..0,
                    "time",
                    "[flow] needs a [time] section".into(),
                ))
            }
            (None, Some(_)) if parsed.particles.is_some() || parsed.free_surface.is_some() => None,
            (None, Some(_)) => {
                return Err(invalid(
                    0..0,
                    "time",
                    "[time] without a transient effect ([flow] or [particles])".into(),
                ))
            }
            (Some(fl), Some(tm)) => {
                let positive = |v: &Spanned<f64>, key: &str| positive_value(v, key, &invalid);
                let ranged =
                    |v: &Spanned<i64>, key: &str, lo: i64, hi: i64| -> Result<usize, CaseError> {
                        let x = *v.get_ref();
                        if (lo..=hi).contains(&x) {
                            Ok(x as usize)
                        } else {
                            Err(invalid(
                                v.span(),
                                key,
                                format!("must be between {lo} and {hi} (got {x})"),
                            ))
                        }
                    };
                let density = positive(&fl.density, "flow.density")?;
                let viscosity = positive(&fl.viscosity, "flow.viscosity")?;
                let (end_time, limits) = time_limits(tm, 10.0, "", "[flow]", &invalid)?;
                let exact_velocity = match &fl.exact_velocity {
                    None => None,
                    Some([a, b, c]) => {
                        let e = |t: &str| {
                            Expr::parse(t).map_err(|m| invalid(0..0, "flow.exact_velocity", m))
                        };
                        Some([e(a)?, e(b)?, e(c)?])
                    }
                };
                let zero = || ValueSpec::Number(0.0);
                Some(FlowSettings {
                    density,
                    viscosity,
                    gravity: fl.gravity,
                    convection: fl.convection,
                    time_scheme: match (fl.time_scheme, parsed.free_surface.is_some()) {
                        (None, false) => TimeScheme::Bdf2,
                        (None, true) | (Some(TimeScheme::Euler), _) => TimeScheme::Euler,
                        (Some(TimeScheme::Bdf2), true) => {
                            return Err(invalid(
                                0..0,
                                "flow.time_scheme",
                                "a free-surface flow steps with \"euler\" (its density and \
                                 mass flux come from one explicit interface step)"
                                    .into(),
                            ))
                        }
                        (Some(s), false) => s,
                    },
                    correctors: ranged(&fl.correctors, "flow.correctors", 1, 10)?,
                    outer_correctors: ranged(&fl.outer_correctors, "flow.outer_correctors", 1, 50)?,
                    outer_tolerance: if (0.0..1.0).contains(&fl.outer_tolerance) {
                        fl.outer_tolerance
                    } else {
                        return Err(invalid(
                            0..0,
                            "flow.outer_tolerance",
                            format!("must be in [0, 1) (got {})", fl.outer_tolerance),
                        ));
                    },
                    non_orthogonal_correctors: fl.non_orthogonal_correctors.min(10),
                    momentum_predictor: fl.momentum_predictor,
                    initial_velocity: fl.initial_velocity.clone().unwrap_or([
                        zero(),
                        zero(),
                        zero(),
                    ]),
                    initial_pressure: fl.initial_pressure.clone().unwrap_or(zero()),
                    exact_velocity,
                    max_continuity_error: fl.max_continuity_error,
                    pressure_relative_tolerance: match fl.pressure_relative_tolerance {
                        Some(r) if !(r > 0.0 && r < 1.0) => {
                            return Err(invalid(
                                0..0,
                                "flow.pressure_relative_tolerance",
                                format!("must be in (0, 1) (got {r})"),
                            ))
                        }
                        other => other,
                    },
                    end_time,
                    dt: limits.dt,
                    max_courant: limits.max_courant,
                    max_dt: limits.max_dt,
                    write_interval: tm.write_interval,
                })
            }
        };
        if parsed.coupling.is_some() && (parsed.particles.is_none() || flow.is_none()) {
            return Err(invalid(
                0..0,
                "coupling",
                "[coupling] needs both [flow] and [particles]".into(),
            ));
        }
        if let Some(c) = &parsed.coupling {
            if c.interval == Some(0) {
                return Err(invalid(0..0, "coupling.interval", "must be >= 1".into()));
            }
            if let Some(l) = &c.lubrication {
                for (key, v) in [("cutoff", l.cutoff), ("min_gap", l.min_gap)] {
                    if let Some(v) = v {
                        if !(v > 0.0 && v.is_finite()) {
                            return Err(invalid(
                                0..0,
                                &format!("coupling.lubrication.{key}"),
                                format!("must be a length > 0 (got {v})"),
                            ));
                        }
                    }
                }
                if let (Some(c), Some(m)) = (l.cutoff, l.min_gap) {
                    if m >= c {
                        return Err(invalid(
                            0..0,
                            "coupling.lubrication.min_gap",
                            format!("must be below the cutoff {c} (got {m})"),
                        ));
                    }
                }
            }
            let speeds = c.reference.as_ref().map_or([None, None], |r| {
                [r.peak_settling_velocity, r.terminal_settling_velocity]
            });
            for (u, key) in speeds.into_iter().zip([
                "coupling.reference.peak_settling_velocity",
                "coupling.reference.terminal_settling_velocity",
            ]) {
                if let Some(u) = u.filter(|u| !(*u > 0.0 && u.is_finite())) {
                    return Err(invalid(0..0, key, format!("must be a speed > 0 (got {u})")));
                }
            }
            let curves = c.reference.as_ref().map_or([None, None], |r| {
                [r.velocity_curve.as_ref(), r.gap_curve.as_ref()]
            });
            for (f, key) in curves.into_iter().zip([
                "coupling.reference.velocity_curve",
                "coupling.reference.gap_curve",
            ]) {
                let Some(f) = f else { continue };
                if key.ends_with("gap_curve")
                    && crate::coupling::run::gap_geometry(&parsed).is_none()
                {
                    return Err(invalid(
                        0..0,
                        key,
                        "needs particle 0 from a `list` insertion and a [[particles.wall]] plane to measure the gap from".into(),
                    ));
                }
                let path = dir.join(f);
                match crate::coupling::validation::reference_curve(&path) {
                    Ok(c) if !c.is_empty() => {}
                    Ok(_) => {
                        return Err(invalid(
                            0..0,
                            key,
                            format!("{}: no samples", path.display()),
                        ))
                    }
                    Err(m) => return Err(invalid(0..0, key, m)),
                }
            }
            if !(c.virtual_mass >= 0.0 && c.virtual_mass.is_finite()) {
                return Err(invalid(
                    0..0,
                    "coupling.virtual_mass",
                    format!("must be a finite number >= 0 (got {})", c.virtual_mass),
                ));
            }
            if !(0.0..0.5).contains(&c.retraction) {
                return Err(invalid(
                    0..0,
                    "coupling.retraction",
                    format!("must be >= 0 and < 0.5 cell sizes (got {})", c.retraction),
                ));
            }
        }
        if let (Some(p), Some(f)) = (&parsed.particles, &flow) {
            if parsed.coupling.is_none() {
                return Err(invalid(
                    0..0,
                    "coupling",
                    "[flow] with [particles] needs a [coupling] section".into(),
                ));
            }
            if p.fluid_density != 0.0 {
                return Err(invalid(
                    0..0,
                    "particles.fluid_density",
                    "must be 0 with [coupling]: the flow's pressure gives the buoyancy".into(),
                ));
            }
            if p.gravity != f.gravity {
                return Err(invalid(
                    0..0,
                    "particles.gravity",
                    format!("{:?} differs from flow.gravity {:?}", p.gravity, f.gravity),
                ));
            }
        }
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
        let free_surface = match &parsed.free_surface {
            None => None,
            Some(fs) => Some(free_surface_settings(fs, &parsed, &invalid)?),
        };
        match (poisson.is_some(), flow.is_some()) {
            (false, false) if parsed.particles.is_some() || free_surface.is_some() => {}
            (false, false) => {
                return Err(invalid(
                    0..0,
                    "poisson",
                    "the case enables no effect: add a [poisson], [flow] or [particles] section"
                        .into(),
                ))
            }
            (true, true) => {
                return Err(invalid(
                    0..0,
                    "flow",
                    "a case solves either [poisson] or [flow]".into(),
                ))
            }
            _ => {}
        }

        for (name, bc) in &parsed.boundary {
            let key = format!("boundary.{name}");
            if flow.is_some() != bc.kind.is_flow() {
                let allowed = if flow.is_some() {
                    "wall, moving_wall, slip, inlet, outlet"
                } else {
                    "fixed_value, fixed_gradient, zero_gradient"
                };
                return Err(invalid(
                    0..0,
                    &format!("{key}.type"),
                    format!(
                        "{:?} is not a boundary type of this case's effect (allowed: {allowed})",
                        bc.kind
                    ),
                ));
            }
            if matches!(bc.kind, BoundaryKind::MovingWall | BoundaryKind::Inlet)
                && bc.velocity.is_none()
            {
                return Err(invalid(
                    0..0,
                    &key,
                    format!("{:?} needs `velocity`", bc.kind),
                ));
            }
            if let Some(theta) = bc.contact_angle {
                let key = format!("{key}.contact_angle");
                let has_tension = parsed
                    .free_surface
                    .as_ref()
                    .is_some_and(|fs| fs.surface_tension.is_some());
                if !has_tension {
                    return Err(invalid(
                        0..0,
                        &key,
                        "needs [free_surface] with surface_tension".into(),
                    ));
                }
                if !matches!(
                    bc.kind,
                    BoundaryKind::Wall | BoundaryKind::MovingWall | BoundaryKind::Slip
                ) {
                    return Err(invalid(
                        0..0,
                        &key,
                        format!(
                            "only on wall, moving_wall or slip patches (this one is {})",
                            bc.kind.name()
                        ),
                    ));
                }
                if !(theta > 0.0 && theta < 180.0) {
                    return Err(invalid(
                        0..0,
                        &key,
                        format!("must be strictly between 0 and 180 degrees (got {theta})"),
                    ));
                }
            }
            for v in bc.velocity.iter().flatten().chain(bc.pressure.iter()) {
                if let ValueSpec::Expression(s) = v {
                    Expr::parse(s).map_err(|m| invalid(0..0, &key, m))?;
                }
            }
            match bc.kind {
                BoundaryKind::FixedValue if bc.value.is_none() => {
                    return Err(invalid(0..0, &key, "fixed_value needs `value`".into()))
                }
                BoundaryKind::FixedGradient if bc.gradient.is_none() => {
                    return Err(invalid(
                        0..0,
                        &key,
                        "fixed_gradient needs `gradient`".into(),
                    ))
                }
                _ => {}
            }
            for (what, v) in [("value", &bc.value), ("gradient", &bc.gradient)] {
                if let Some(ValueSpec::Expression(s)) = v {
                    if s == "exact" {
                        let has_exact = poisson.as_ref().is_some_and(|p| p.exact.is_some());
                        if !has_exact {
                            return Err(invalid(
                                0..0,
                                &format!("{key}.{what}"),
                                "`exact` needs poisson.exact_solution".into(),
                            ));
                        }
                    } else {
                        Expr::parse(s).map_err(|m| invalid(0..0, &format!("{key}.{what}"), m))?;
                    }
                }
            }
        }

        for (i, c) in parsed.compare.iter().enumerate() {
            let key = format!("compare[{i}] ({})", c.name);
            let f = dir.join(&c.file);
            if !f.is_file() {
                return Err(invalid(
                    0..0,
                    &key,
                    format!("reference file {} does not exist", f.display()),
                ));
            }
            crate::probe::read_columns(&f, &c.position, &c.value)
                .map_err(|m| invalid(0..0, &key, m))?;
            let ok_field = match c.field.as_str() {
                "U" => flow.is_some() && c.component < 3,
                "p" => flow.is_some() && c.component == 0,
                _ => false,
            };
            if !ok_field || c.along > 2 {
                return Err(invalid(
                    0..0,
                    &key,
                    format!("field `{}` component {} along {}: needs a flow field U (component 0..2) or p, along 0..2", c.field, c.component, c.along),
                ));
            }
        }
        if let Some(study) = &parsed.study {
            if study.files.is_empty() && study.values.is_empty() {
                return Err(invalid(
                    0..0,
                    "study",
                    "give `parameter` and `values`, or `files`".into(),
                ));
            }
            if !study.values.is_empty() && study.parameter.is_none() {
                return Err(invalid(0..0, "study.parameter", "missing".into()));
            }
            let dt_ladder = matches!(study.parameter.as_deref(), Some("time.dt" | "time.max_dt"));
            if dt_ladder && flow.is_none() {
                return Err(invalid(
                    0..0,
                    "study.parameter",
                    "\"time.dt\" and \"time.max_dt\" need a [flow] case".into(),
                ));
            }
            if !study.values.is_empty() && ext != "geo" && !dt_ladder {
                return Err(invalid(
                    0..0,
                    "study.values",
                    "a parameter ladder needs a .geo mesh file".into(),
                ));
            }
        }
        for field in parsed.solver.keys() {
            let known = poisson.as_ref().is_some_and(|p| &p.field == field)
                || (flow.is_some() && (field == "U" || field == "p"))
                || (parsed.coupling.is_some() && field == "phi_r");
            if !known {
                return Err(invalid(
                    0..0,
                    &format!("solver.{field}"),
                    "no solved field of that name".into(),
                ));
            }
        }

        Ok(Case {
            path: path.to_path_buf(),
            text: text.to_string(),
            mesh_parameters: parsed
                .mesh
                .as_ref()
                .map(|m| m.parameters.clone())
                .unwrap_or_default(),
            file: parsed,
            mesh_file,
            poisson,
            flow,
            free_surface,
        })
    }

    /// The effects this case builds, by name.
    pub fn effects(&self) -> Vec<&'static str> {
        let mut e = Vec::new();
        if self.poisson.is_some() {
            e.push("poisson");
        }
        if self.flow.is_some() {
            e.push("flow");
        }
        if self.file.coupling.is_some() {
            e.push("coupling");
        }
        if self.free_surface.is_some() {
            e.push("free_surface");
        }
        if let Some(p) = &self.file.particles {
            e.push("particles");
            if p.van_der_waals.is_some() {
                e.push("van_der_waals");
            }
        }
        e
    }

    /// The condition for a patch: its own section, else `"*"`.
    pub fn boundary_for(&self, patch: &str) -> Option<&BoundarySection> {
        self.file
            .boundary
            .get(patch)
            .or_else(|| self.file.boundary.get("*"))
    }

    /// PETSc options of `[solver.<field>]` as (`-<field>_<key>`, value) pairs.
    pub fn solver_options(&self, field: &str, prefix: &str) -> Vec<(String, Option<String>)> {
        let mut out = Vec::new();
        if let Some(table) = self.file.solver.get(field) {
            for (k, v) in table {
                let name = format!("-{prefix}{}", k.trim_start_matches('-'));
                let value = match v {
                    toml::Value::Boolean(true) => None,
                    toml::Value::Boolean(false) => Some("false".to_string()),
                    toml::Value::String(s) => Some(s.clone()),
                    other => Some(other.to_string()),
                };
                out.push((name, value));
            }
        }
        out
    }

    /// A copy of this case with other gmsh parameters or another mesh file (study levels).
    pub fn with_mesh(&self, file: Option<PathBuf>, parameters: BTreeMap<String, f64>) -> Case {
        let mut c = self.clone();
        if let Some(f) = file {
            c.mesh_file = f;
        }
        c.mesh_parameters = parameters;
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(text: &str) -> Result<Case, CaseError> {
        let dir = std::env::temp_dir().join(format!("meniscus-case-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("m.msh"), "").unwrap();
        Case::from_str(&dir.join("case.toml"), text)
    }

    const GOOD: &str = r#"
[mesh]
file = "m.msh"
[poisson]
diffusivity = 2.0
exact_solution = "x^2"
[boundary."*"]
type = "fixed_value"
value = "exact"
"#;

    /// Every case file shipped under cases/ parses and validates (its reference files
    /// included), so that a case a README line points to cannot rot unnoticed.
    #[test]
    fn every_shipped_case_loads() {
        fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
            for e in std::fs::read_dir(dir).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    walk(&p, out);
                } else if p.extension().is_some_and(|x| x == "toml") {
                    out.push(p);
                }
            }
        }
        let mut files = Vec::new();
        walk(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("cases"),
            &mut files,
        );
        assert!(files.len() > 30, "{} case files", files.len());
        for f in &files {
            if let Err(e) = Case::load(f) {
                panic!("{}: {e}", f.display());
            }
        }
    }

    #[test]
    fn good_case_derives_source() {
        let c = case(GOOD).unwrap();
        let p = c.poisson.unwrap();
        let v = p.source.eval(&crate::mesh::Vec3::new(0.3, 0.0, 0.0), 0.0);
        assert!((v + 4.0).abs() < 1e-14, "source = {v}");
    }

    #[test]
    fn unknown_key_names_key_and_line() {
        let e = case(&GOOD.replace("diffusivity = 2.0", "diffusivity = 2.0\nbogus = 1"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("bogus") && e.contains("line 6"), "{e}");
    }

    #[test]
    fn negative_value_names_key_and_line() {
        let e = case(&GOOD.replace("2.0", "-1.0")).unwrap_err().to_string();
        assert!(
            e.contains("poisson.diffusivity") && e.contains(":5:"),
            "{e}"
        );
    }

    #[test]
    fn missing_required_value() {
        let e = case(&GOOD.replace("diffusivity = 2.0\n", ""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("diffusivity"), "{e}");
    }

    #[test]
    fn missing_mesh_file() {
        let e = case(&GOOD.replace("m.msh", "nothere.msh"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("nothere.msh") && e.contains("mesh.file"), "{e}");
    }

    #[test]
    fn solver_options_get_prefix() {
        let c = case(&format!(
            "{GOOD}\n[solver.u]\nksp_rtol = 1e-9\nksp_monitor = true\n"
        ))
        .unwrap();
        let o = c.solver_options("u", "u_");
        let rtol = o.iter().find(|(k, _)| k == "-u_ksp_rtol").unwrap();
        let v: f64 = rtol.1.as_deref().unwrap().parse().unwrap();
        assert_eq!(v, 1e-9);
        assert!(o.contains(&("-u_ksp_monitor".into(), None)));
    }
}
