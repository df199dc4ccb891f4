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
//! - [`bubble`]: a rising bubble's centroid, rise velocity and circularity (Hysing
//!   et al. 2009's benchmark quantities) against reference values and curves;
//! - [`sessile`]: a sessile drop's cap height and contact radius against the
//!   equilibrium cap of its volume and contact angle;
//! - [`two_phase`]: the free-surface flow: $\alpha$ moved by the flow, the mixture's
//!   density, viscosity and mass flux handed to [`crate::flow`];
//! - [`kinematic`]: runs the transport in a prescribed divergence-free velocity (the
//!   classic advection tests), reporting volume conservation, bounds and shape error.
//!
//! A case without `[free_surface]` builds none of this.

pub mod bubble;
pub mod curvature;
pub mod heights;
pub mod init;
pub mod kinematic;
pub mod level_set;
pub mod plic;
pub mod sessile;
pub mod two_phase;
pub mod vof;
