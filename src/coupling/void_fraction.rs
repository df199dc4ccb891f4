//! Void fraction (placeholder, filled in on its branch).
