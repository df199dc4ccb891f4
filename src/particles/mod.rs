//! The solid phase: a discrete-element (DEM) engine for spheres, paper Eqs. (5)–(6) and
//! its Appendix.
//!
//! $$ m_i \ddot{\mathbf x}_i = \sum_j \mathbf F_{ij} + m_i \mathbf g + \mathbf F_b
//!    + \mathbf F^{c}_{fp} + \mathbf F_{cp}, \qquad
//!    I_i \dot{\boldsymbol\omega}_i = \sum_j \mathbf M_{ij} + \mathbf M^{c}_{fp}
//!    + \mathbf M_{cp} $$
//!
//! - [`material`]: materials, pair properties precomputed once (effective radius, mass,
//!   moduli, damping from the restitution coefficient);
//! - [`contact`]: pure pairwise kernels (Hertz–Mindlin, van der Waals) returning
//!   `Option`s the caller sums;
//! - [`neighbours`]: linked cells and a Verlet list with a skin, O(N) per step;
//! - [`walls`]: planes and triangulated gmsh patches ([`mesh_wall`], queried through parry);
//! - [`insertion`]: explicit lists, lattices, random non-overlapping packs;
//! - [`dem`]: the particle set, forces and velocity-Verlet integration;
//! - [`voronoi`]: local packing fraction (Eq. A.4) through voro++;
//! - [`config`]: the `[particles]` section of a case file.
//!
//! The coupling and capillary forces enter as a per-particle external force and torque,
//! held fixed over the DEM sub-steps of one CFD step (Eq. 50).

pub mod mesh_wall;
pub mod voronoi;

/// Vectors are nalgebra's, as in the mesh.
pub use crate::mesh::Vec3;
