//! Voronoi local packing fraction (placeholder, filled in on its branch).
