//! Graph partitioning of the mesh's cell graph with PT-Scotch through PETSc's
//! `MatPartitioning` (Debian's PETSc has no METIS/ParMETIS).
//!
//! Input is the distributed CSR of the dual graph (vertices = cells, edges = interior
//! faces): rank `r` holds a contiguous block of vertices, in rank order, with local
//! offsets `xadj_local` into `adjncy` (global neighbour ids). The graph goes into a
//! `MATMPIADJ` matrix, which takes ownership of its index arrays and frees them with
//! `PetscFree`: they are copied into `PetscMalloc`'d memory first. Self-loops and
//! duplicate edges are dropped and rows sorted (PT-Scotch rejects loops). The result is
//! the target part of each local vertex; moving the cells is the caller's job.

use mpi::collective::{CommunicatorCollectives, SystemOperation};
use mpi::topology::Communicator;
use petsc_sys as ffi;

use super::error::{petsc_alive, petsc_int, to_usize, type_name, LinalgError};
use super::mat::PMat;
use crate::petsc_call;

/// Owns a `MatPartitioning` (destroyed on drop).
struct Partitioning(ffi::MatPartitioning);

impl Drop for Partitioning {
    fn drop(&mut self) {
        if !self.0.is_null() && petsc_alive() {
            let _ = petsc_call!(ffi::MatPartitioningDestroy(&mut self.0));
        }
    }
}

/// Owns an `IS` (destroyed on drop).
struct IndexSet(ffi::IS);

impl Drop for IndexSet {
    fn drop(&mut self) {
        if !self.0.is_null() && petsc_alive() {
            let _ = petsc_call!(ffi::ISDestroy(&mut self.0));
        }
    }
}

/// Copy of `src` in PETSc-allocated memory (at least one element, so never NULL).
fn petsc_array(src: &[i32]) -> Result<*mut ffi::PetscInt, LinalgError> {
    let mut p: *mut ffi::PetscInt = std::ptr::null_mut();
    petsc_call!(ffi::PetscMalloc1(src.len().max(1), &mut p))?;
    // SAFETY: `p` holds at least `src.len()` PetscInts (= i32) and does not overlap `src`.
    unsafe { std::ptr::copy_nonoverlapping(src.as_ptr(), p, src.len()) };
    Ok(p)
}

fn free_petsc_array(mut p: *mut ffi::PetscInt) {
    let _ = petsc_call!(ffi::PetscFree(&mut p));
}

/// Partitions the distributed graph into `n_parts` parts (collective) and returns the part
/// (`0..n_parts`) of each local vertex.
///
/// * `xadj_local`: `n_local + 1` offsets, `xadj_local[0] == 0`, last `== adjncy.len()`;
/// * `adjncy`: global ids (`0..n_global_vertices`) of the neighbours of local vertex `i`
///   at `adjncy[xadj_local[i]..xadj_local[i + 1]]`;
/// * local vertices are the contiguous global block after those of lower ranks.
///
/// `n_parts == 1` returns zeros without calling PETSc. The partitioner is `ptscotch`;
/// `-mat_partitioning_*` options apply.
pub fn partition_graph<C: Communicator>(
    comm: &C,
    xadj_local: &[i32],
    adjncy: &[i32],
    n_global_vertices: usize,
    n_parts: usize,
) -> Result<Vec<i32>, LinalgError> {
    let arg = |m: String| Err(LinalgError::Argument(format!("partition_graph: {m}")));
    let Some((&first, _)) = xadj_local.split_first() else {
        return arg("xadj_local is empty (needs n_local + 1 offsets)".into());
    };
    let n_local = xadj_local.len() - 1;
    if first != 0 || xadj_local.windows(2).any(|w| w[0] > w[1]) {
        return arg("xadj_local must start at 0 and not decrease".into());
    }
    if usize::try_from(xadj_local[n_local]).ok() != Some(adjncy.len()) {
        return arg(format!(
            "xadj_local ends at {} but adjncy has {} entries",
            xadj_local[n_local],
            adjncy.len()
        ));
    }
    let big_n = petsc_int(n_global_vertices, "n_global_vertices")?;
    if let Some(bad) = adjncy.iter().find(|&&c| c < 0 || c >= big_n) {
        return arg(format!("neighbour {bad} outside 0..{n_global_vertices}"));
    }
    if n_parts == 0 {
        return arg("n_parts must be at least 1".into());
    }
    if n_parts == 1 {
        return Ok(vec![0; n_local]);
    }
    let n_parts_i = petsc_int(n_parts, "n_parts")?;
    let m = petsc_int(n_local, "n_local")?;

    // Global id of the first local vertex: exclusive prefix sum of n_local.
    let mine = i64::from(m);
    let mut upto = 0_i64;
    comm.scan_into(&mine, &mut upto, SystemOperation::sum());
    let start = upto - mine;

    let mut ia: Vec<i32> = Vec::with_capacity(n_local + 1);
    let mut ja: Vec<i32> = Vec::with_capacity(adjncy.len());
    ia.push(0);
    let mut row: Vec<i32> = Vec::new();
    for (i, w) in xadj_local.windows(2).enumerate() {
        let me = start + i as i64;
        // Offsets were checked to be non-decreasing and to end at adjncy.len().
        row.clear();
        row.extend(
            adjncy[to_usize(w[0])..to_usize(w[1])]
                .iter()
                .copied()
                .filter(|&c| i64::from(c) != me),
        );
        row.sort_unstable();
        row.dedup();
        ja.extend_from_slice(&row);
        ia.push(petsc_int(ja.len(), "number of edges")?);
    }

    let i_ptr = petsc_array(&ia)?;
    let j_ptr = match petsc_array(&ja) {
        Ok(p) => p,
        Err(e) => {
            free_petsc_array(i_ptr);
            return Err(e);
        }
    };
    let mut adj_raw: ffi::Mat = std::ptr::null_mut();
    // From here the MPIAdj matrix owns i_ptr/j_ptr (freed by MatDestroy). Should creation
    // itself fail, ownership is unknown: leak them rather than risk a double free.
    petsc_call!(ffi::MatCreateMPIAdj(
        comm.as_raw(),
        m,
        big_n,
        i_ptr,
        j_ptr,
        std::ptr::null_mut(),
        &mut adj_raw
    ))?;
    // SAFETY: just created, owned by nobody else.
    let adj = unsafe { PMat::from_raw(adj_raw) };

    let mut part = Partitioning(std::ptr::null_mut());
    petsc_call!(ffi::MatPartitioningCreate(comm.as_raw(), &mut part.0))?;
    petsc_call!(ffi::MatPartitioningSetAdjacency(part.0, adj.raw()))?;
    petsc_call!(ffi::MatPartitioningSetNParts(part.0, n_parts_i))?;
    petsc_call!(ffi::MatPartitioningSetType(
        part.0,
        type_name(ffi::MATPARTITIONINGPTSCOTCH)
    ))?;
    petsc_call!(ffi::MatPartitioningSetFromOptions(part.0))?;
    let mut is = IndexSet(std::ptr::null_mut());
    petsc_call!(ffi::MatPartitioningApply(part.0, &mut is.0))?;

    let mut len = 0;
    petsc_call!(ffi::ISGetLocalSize(is.0, &mut len))?;
    if to_usize(len) != n_local {
        return Err(LinalgError::Argument(format!(
            "partition_graph: PETSc returned {len} parts for {n_local} local vertices"
        )));
    }
    let mut idx: *const ffi::PetscInt = std::ptr::null();
    petsc_call!(ffi::ISGetIndices(is.0, &mut idx))?;
    let parts = if n_local == 0 || idx.is_null() {
        Vec::new()
    } else {
        // SAFETY: the IS holds `n_local` indices until ISRestoreIndices.
        unsafe { std::slice::from_raw_parts(idx, n_local) }.to_vec()
    };
    petsc_call!(ffi::ISRestoreIndices(is.0, &mut idx))?;
    Ok(parts)
}
