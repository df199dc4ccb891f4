//! A finite-volume linear system in owner/neighbour (LDU) form, and its assembly into
//! a PETSc AIJ matrix.
//!
//! Row $P$ of $A\phi = b$ reads $a_P\phi_P + \sum_f a_{PN(f)}\phi_{N(f)} = b_P$, the
//! sum running over the interior faces of $P$; `upper[f]` is the coefficient of the
//! neighbour in the owner's row, `lower[f]` that of the owner in the neighbour's row.
//! Rows of ghost cells are not stored: a processor face contributes to the owned row
//! only, with the ghost's global id as column.

use crate::linalg::{LinalgError, PMat, PVec};
use crate::mesh::Mesh;

/// The linear system of one scalar equation on the owned cells.
#[derive(Debug, Clone)]
pub struct FvMatrix {
    /// Diagonal coefficient of each owned cell.
    pub diag: Vec<f64>,
    /// Owner-row coefficient of the neighbour, per interior face.
    pub upper: Vec<f64>,
    /// Neighbour-row coefficient of the owner, per interior face.
    pub lower: Vec<f64>,
    /// Right-hand side of each owned cell.
    pub source: Vec<f64>,
}

impl FvMatrix {
    /// An empty system on `mesh`.
    pub fn new(mesh: &Mesh) -> FvMatrix {
        FvMatrix {
            diag: vec![0.0; mesh.n_owned],
            upper: vec![0.0; mesh.n_internal],
            lower: vec![0.0; mesh.n_internal],
            source: vec![0.0; mesh.n_owned],
        }
    }

    /// Adds $\int_V f\,dV \approx f_P V_P$ to the right-hand side.
    pub fn add_volume_source(&mut self, mesh: &Mesh, f: &[f64]) {
        for c in 0..mesh.n_owned {
            self.source[c] += f[c] * mesh.cell_volume[c];
        }
    }

    /// Adds an already integrated right-hand side (per owned cell).
    pub fn add_source(&mut self, b: &[f64]) {
        for (s, x) in self.source.iter_mut().zip(b) {
            *s += x;
        }
    }

    /// Residual $b - A\phi$ on owned cells (ghost values of `phi` must be current).
    pub fn residual(&self, mesh: &Mesh, phi: &[f64]) -> Vec<f64> {
        let mut r: Vec<f64> = (0..mesh.n_owned)
            .map(|c| self.source[c] - self.diag[c] * phi[c])
            .collect();
        for f in 0..mesh.n_internal {
            let (p, n) = (mesh.owner[f], mesh.neighbour[f]);
            if p < mesh.n_owned {
                r[p] -= self.upper[f] * phi[n];
            }
            if n < mesh.n_owned {
                r[n] -= self.lower[f] * phi[p];
            }
        }
        r
    }
}

/// The sparsity of a mesh's cell-to-cell matrix and the PETSc matrix built on it.
///
/// The pattern is fixed by the mesh: each owned row holds its diagonal, then its face
/// neighbours. PETSc learns it once as a coordinate list (`MatSetPreallocationCOO`) and
/// takes all values in one `MatSetValuesCOO` per assembly: the row-by-row
/// `MatSetValues`, with its column search, was 4.5 % of interFoam's damBreak loop.
pub struct Assembler {
    /// The PETSc matrix.
    pub mat: PMat,
    row_ptr: Vec<usize>,
    /// For each interior face, the position of the upper/lower coefficient in `vals`
    /// (`usize::MAX` where that row is not owned).
    pos_upper: Vec<usize>,
    pos_lower: Vec<usize>,
    vals: Vec<f64>,
}

impl Assembler {
    /// Preallocates the matrix for `mesh` (collective).
    pub fn new(mesh: &Mesh) -> Result<Assembler, LinalgError> {
        let n = mesh.n_owned;
        let mut count = vec![1usize; n];
        for f in 0..mesh.n_internal {
            if mesh.owner[f] < n {
                count[mesh.owner[f]] += 1;
            }
            if mesh.neighbour[f] < n {
                count[mesh.neighbour[f]] += 1;
            }
        }
        let mut row_ptr = vec![0usize; n + 1];
        for c in 0..n {
            row_ptr[c + 1] = row_ptr[c] + count[c];
        }
        let mut cols = vec![0i32; row_ptr[n]];
        let mut fill: Vec<usize> = row_ptr[..n].to_vec();
        let mut d_nnz = vec![1i32; n];
        let mut o_nnz = vec![0i32; n];
        for c in 0..n {
            cols[fill[c]] = mesh.global_id(c) as i32;
            fill[c] += 1;
        }
        let mut pos_upper = vec![usize::MAX; mesh.n_internal];
        let mut pos_lower = vec![usize::MAX; mesh.n_internal];
        for f in 0..mesh.n_internal {
            let (p, q) = (mesh.owner[f], mesh.neighbour[f]);
            if p < n {
                pos_upper[f] = fill[p];
                cols[fill[p]] = mesh.global_id(q) as i32;
                fill[p] += 1;
                if q < n {
                    d_nnz[p] += 1;
                } else {
                    o_nnz[p] += 1;
                }
            }
            if q < n {
                pos_lower[f] = fill[q];
                cols[fill[q]] = mesh.global_id(p) as i32;
                fill[q] += 1;
                if p < n {
                    d_nnz[q] += 1;
                } else {
                    o_nnz[q] += 1;
                }
            }
        }
        let mut mat = PMat::new_aij(&mesh.comm, n, &d_nnz, &o_nnz)?;
        let rows: Vec<i32> = (0..n)
            .flat_map(|c| std::iter::repeat_n(mesh.global_id(c) as i32, count[c]))
            .collect();
        mat.set_preallocation_coo(&rows, &cols)?;
        let nnz = cols.len();
        Ok(Assembler {
            mat,
            row_ptr,
            pos_upper,
            pos_lower,
            vals: vec![0.0; nnz],
        })
    }

    /// Inserts the coefficients of `m` (replacing the previous values) and assembles.
    pub fn assemble(&mut self, mesh: &Mesh, m: &FvMatrix) -> Result<(), LinalgError> {
        for c in 0..mesh.n_owned {
            self.vals[self.row_ptr[c]] = m.diag[c];
        }
        for f in 0..mesh.n_internal {
            if self.pos_upper[f] != usize::MAX {
                self.vals[self.pos_upper[f]] = m.upper[f];
            }
            if self.pos_lower[f] != usize::MAX {
                self.vals[self.pos_lower[f]] = m.lower[f];
            }
        }
        self.mat.set_values_coo(&self.vals, false)
    }
}

/// Copies owned values into a PETSc vector of matching layout.
pub fn to_pvec(x: &mut PVec, owned: &[f64]) -> Result<(), LinalgError> {
    x.copy_from_local(owned)
}

/// A matrix assembled once into PETSc with its Krylov solver (options prefix `prefix`,
/// its preconditioner kept between solves) and the right-hand side and solution
/// vectors: the set a Poisson-type correction holds for the run.
pub struct SolverSet {
    /// The assembled matrix.
    pub asm: Assembler,
    /// Its solver.
    pub ksp: crate::linalg::Ksp,
    /// Right-hand side.
    pub b: PVec,
    /// Solution.
    pub x: PVec,
}

impl SolverSet {
    /// Assembles `matrix` (with the constant null space when `singular`: no fixed
    /// value anywhere) and sets up its solver from the options database. Collective.
    pub fn new(
        mesh: &Mesh,
        matrix: &FvMatrix,
        prefix: &str,
        singular: bool,
    ) -> Result<SolverSet, LinalgError> {
        let mut asm = Assembler::new(mesh)?;
        if singular {
            asm.mat.set_constant_nullspace()?;
        }
        asm.assemble(mesh, matrix)?;
        let mut ksp = crate::linalg::Ksp::new(&mesh.comm, prefix)?;
        ksp.set_operators(&asm.mat)?;
        ksp.set_from_options()?;
        ksp.set_reuse_preconditioner(true)?;
        let b = PVec::new(&mesh.comm, mesh.n_owned, Some(mesh.n_global))?;
        let x = PVec::new(&mesh.comm, mesh.n_owned, Some(mesh.n_global))?;
        Ok(SolverSet { asm, ksp, b, x })
    }
}
