//! The free surface (issue 6; ROADMAP capability 5; paper section 2, Eqs. 1–2 and the
//! i-CLSVoF framework of Xia & Kamlah 2024): the liquid volume fraction $\alpha$, its
//! bounded conservative transport, its curvature (height functions, or the reinitialised
//! level set), variable density and viscosity, and the filtered surface-tension force.
//!
//! - [`init`]: $\alpha$ of every cell from a level-set expression (exact on split
//!   tetrahedra);
//! - [`vof`]: the advection step (upwind + limited high-order and compressive fluxes,
//!   Zalesak/MULES), conservative to round-off and bounded without clipping;
//! - [`plic`]: the interface plane of a cut cell (exact volume, cut polygon area and
//!   centroid), the start of the curvature and level-set stages;
//! - [`curvature`]: the interface curvature (height functions where the mesh has
//!   columns, [`heights`]; elsewhere a paraboloid fit through the PLIC centroids;
//!   filtered) and the balanced-force surface-tension face force;
//! - [`level_set`]: the level set built from $\alpha$ and reinitialised (i-CLSVoF's),
//!   its normal and curvature (`curvature = "level_set"`);
//! - [`free_surface`]: the free surface as an effect of the step: $\alpha$ moved by the
//!   flow's (or a prescribed) face flux, the mixture's density, viscosity and mass flux
//!   handed to [`crate::flow`], the checks on $\alpha$;
//! - [`kinematic`]: a prescribed divergence-free velocity in place of the flow (the
//!   classic advection tests).
//!
//! The surface-tension force built on the curvature is its own effect
//! ([`crate::surface_tension`]); the measurements of drops, fronts and bubbles are
//! observers ([`crate::observe`]).
//!
//! A case without `[free_surface]` builds none of this.

pub mod curvature;
pub mod embedded;
pub mod free_surface;
pub mod heights;
pub mod init;
pub mod kinematic;
pub mod level_set;
pub mod plic;
pub mod vof;

/// Why the free surface cannot be set up.
#[derive(Debug, thiserror::Error)]
pub enum InterfaceError {
    /// The case and the mesh do not fit.
    #[error("{0}")]
    Input(String),
}
