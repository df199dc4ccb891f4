//! Particle output (placeholder, filled in on its branch).
