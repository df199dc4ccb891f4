//! Walls from the boundary patches of a gmsh mesh (placeholder, filled in on its branch).
