//! Cell-centred fields with per-patch boundary conditions.
//!
//! A field stores one value per local cell (owned, then ghost) and one per boundary
//! face. Ghost values are refreshed by [`ScalarField::exchange`]; boundary values by
//! [`ScalarField::update_boundary`] from each patch's condition:
//! - fixed value: the stored face value is kept;
//! - fixed gradient $g$: $\phi_b = \phi_P + g\,(\mathbf c_f - \mathbf C_P)\cdot\hat{\mathbf n}$;
//! - zero gradient: $\phi_b = \phi_P$.

use crate::mesh::{Mesh, Vec3};

/// A boundary condition on one patch.
#[derive(Debug, Clone, PartialEq)]
pub enum BoundaryCondition {
    /// Dirichlet: the field's boundary values hold the prescribed face values.
    FixedValue,
    /// Neumann: prescribed outward normal gradient per patch face [field unit/m].
    FixedGradient(Vec<f64>),
    /// Homogeneous Neumann.
    ZeroGradient,
}

impl BoundaryCondition {
    /// Name as used in case files.
    pub fn name(&self) -> &'static str {
        match self {
            BoundaryCondition::FixedValue => "fixed_value",
            BoundaryCondition::FixedGradient(_) => "fixed_gradient",
            BoundaryCondition::ZeroGradient => "zero_gradient",
        }
    }
}

/// A scalar cell field.
#[derive(Debug, Clone)]
pub struct ScalarField {
    /// Field name (output and error messages).
    pub name: String,
    /// Cell values, owned then ghost.
    pub values: Vec<f64>,
    /// Boundary face values, indexed by `f - mesh.n_internal`.
    pub boundary: Vec<f64>,
    /// Condition of each patch, in mesh patch order.
    pub bcs: Vec<BoundaryCondition>,
}

impl ScalarField {
    /// A field of zeros with the given conditions (one per patch).
    pub fn new(name: &str, mesh: &Mesh, bcs: Vec<BoundaryCondition>) -> ScalarField {
        debug_assert_eq!(bcs.len(), mesh.patches.len());
        ScalarField {
            name: name.to_string(),
            values: vec![0.0; mesh.n_local()],
            boundary: vec![0.0; mesh.n_faces() - mesh.n_internal],
            bcs,
        }
    }

    /// Refreshes ghost values from their owners.
    pub fn exchange(&mut self, mesh: &Mesh) {
        mesh.exchange(&mut self.values, 1);
    }

    /// Recomputes boundary values of non-Dirichlet patches from the cell values.
    pub fn update_boundary(&mut self, mesh: &Mesh) {
        for (patch, bc) in mesh.patches.iter().zip(&self.bcs) {
            match bc {
                BoundaryCondition::FixedValue => {}
                BoundaryCondition::ZeroGradient => {
                    for f in patch.faces() {
                        self.boundary[f - mesh.n_internal] = self.values[mesh.owner[f]];
                    }
                }
                BoundaryCondition::FixedGradient(g) => {
                    for (k, f) in patch.faces().enumerate() {
                        let n = mesh.face_area[f].normalize();
                        let d = (mesh.face_centre[f] - mesh.cell_centre[mesh.owner[f]]).dot(&n);
                        self.boundary[f - mesh.n_internal] = self.values[mesh.owner[f]] + g[k] * d;
                    }
                }
            }
        }
    }

    /// Owned cell values.
    pub fn owned<'a>(&'a self, mesh: &Mesh) -> &'a [f64] {
        &self.values[..mesh.n_owned]
    }
}

/// Views a slice of vectors as a flat slice of `f64` (three per vector).
pub fn flatten(v: &[Vec3]) -> &[f64] {
    bytemuck::cast_slice(v)
}

/// Views a mutable slice of vectors as a flat slice of `f64` (three per vector).
pub fn flatten_mut(v: &mut [Vec3]) -> &mut [f64] {
    bytemuck::cast_slice_mut(v)
}

/// A vector cell field (velocity), stored as one [`Vec3`] per cell and boundary face.
#[derive(Debug, Clone)]
pub struct VectorField {
    /// Field name.
    pub name: String,
    /// Cell values, owned then ghost.
    pub values: Vec<Vec3>,
    /// Boundary face values, indexed by `f - mesh.n_internal`.
    pub boundary: Vec<Vec3>,
}

impl VectorField {
    /// A zero field on `mesh`.
    pub fn new(name: &str, mesh: &Mesh) -> VectorField {
        VectorField {
            name: name.to_string(),
            values: vec![Vec3::zeros(); mesh.n_local()],
            boundary: vec![Vec3::zeros(); mesh.n_faces() - mesh.n_internal],
        }
    }

    /// Refreshes ghost values from their owners.
    pub fn exchange(&mut self, mesh: &Mesh) {
        mesh.exchange(flatten_mut(&mut self.values), 3);
    }

    /// Component `k` of the cell values as a scalar field with the given conditions
    /// and the matching boundary values.
    pub fn component(&self, k: usize, bcs: Vec<BoundaryCondition>) -> ScalarField {
        ScalarField {
            name: format!("{}{}", self.name, ["x", "y", "z"][k]),
            values: self.values.iter().map(|v| v[k]).collect(),
            boundary: self.boundary.iter().map(|v| v[k]).collect(),
            bcs,
        }
    }
}
