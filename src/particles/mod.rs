//! The solid phase: a discrete-element (DEM) engine for spheres, paper Eqs. (5)–(6) and
//! its Appendix.
//!
//! $$ m_i \ddot{\mathbf x}_i = \sum_j \mathbf F_{ij} + m_i \mathbf g + \mathbf F_b +
//!    \mathbf F^{c}_{fp} + \mathbf F_{cp}, \qquad
//!    I_i \dot{\boldsymbol\omega}_i = \sum_j \mathbf M_{ij} + \mathbf M^{c}_{fp} +
//!    \mathbf M_{cp} $$
//!
//! - [`material`]: materials, pair properties precomputed once (effective moduli,
//!   damping from the restitution coefficient), the Rayleigh time step (Eq. 46);
//! - [`contact`]: pure pairwise kernels (Hertz–Mindlin, van der Waals) returning
//!   `Option`s the caller sums;
//! - [`dem`]: the particle set, linked cells and Verlet lists (O(N) per step), forces and
//!   velocity-Verlet integration, MPI replication;
//! - [`walls`]: planes and triangulated gmsh patches ([`mesh_wall`], queried through parry);
//! - [`insertion`]: explicit lists, lattices, random non-overlapping packs, input checks;
//! - [`voronoi`]: local packing fraction (Eq. A.4) through voro++;
//! - [`config`]: the `[particles]` section of a case file and the DEM time step;
//! - [`scene`]: the particles as an effect of the time step (the scene built from the
//!   case, the DEM step alone or as the coupling's sub-steps).
//!
//! The coupling and capillary forces enter as a per-particle external force and torque,
//! held fixed over the DEM sub-steps of one CFD step (Eq. 50).

pub mod config;
pub mod contact;
pub mod dem;
pub mod insertion;
pub mod material;
pub mod mesh_wall;
pub mod scene;
pub mod voronoi;
pub mod walls;

/// Vectors are nalgebra's, as in the mesh.
pub use crate::mesh::Vec3;
