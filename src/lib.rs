//! meniscus: resolved CFD–DEM for gas–liquid–solid free-surface flow on unstructured
//! polyhedral meshes (Xia & Kamlah 2024, the paper in `shared/seed/`).
//!
//! Layout (one physical effect per module; `step` and `simulation` order the stages):
//! - [`mesh`]: gmsh import, polyhedral topology and geometry, partition, halo;
//! - [`fields`]: cell fields and boundary conditions;
//! - [`discretisation`]: explicit `fvc` and implicit `fvm` operators, `FvMatrix`;
//! - [`linalg`]: the safe layer over `petsc-sys`;
//! - [`case`]: the TOML case schema and its validation;
//! - [`poisson`]: the scalar diffusion problem (verification of the operators);
//! - [`flow`]: incompressible Navier–Stokes (PIMPLE) and its boundary conditions;
//! - [`step`]: the time step, the one place that orders the stages;
//! - [`simulation`], [`study`]: one run, and the accuracy-versus-cost ladder;
//! - [`io`]: XDMF/HDF5 fields, `summary.json`, rank-0 log.
#![warn(missing_docs)]
// FV loops index several per-cell and per-face arrays by one id; iterator zips of four
// slices read worse than the indexed form the equations are written in.
#![allow(clippy::needless_range_loop)]

pub mod case;
pub mod coupling;
pub mod diagnosis;
pub mod discretisation;
pub mod effect;
pub mod error;
pub mod evaporation;
pub mod expr;
pub mod fields;
pub mod flow;
pub mod interface;
pub mod io;
pub mod linalg;
pub mod mesh;
pub mod observe;
pub mod particles;
pub mod poisson;
pub mod probe;
pub mod report;
pub mod setup;
pub mod simulation;
pub mod step;
pub mod study;
pub mod surface_tension;
pub mod timers;
pub mod validate;
