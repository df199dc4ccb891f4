//! Tests of the PETSc layer against exact discrete solutions; all share `test_session()`.
//!
//! * `laplacian_1d_dirichlet_cg_boomeramg`: $-u'' = 1$ on $(0,1)$, $u(0) = u(1) = 0$,
//!   3-point stencil on $n = 1000$ interior nodes. The stencil is exact for quadratics, so
//!   the discrete solution is $u_i = x_i (1 - x_i)/2$; CG + BoomerAMG (the pressure
//!   defaults) must reach it to 1e-8 in at most 20 iterations.
//! * `create_destroy_cycles_do_not_leak`: PETSc's tracked heap (`-malloc_debug`) is the
//!   same, to the byte, before and after 100 Vec/Mat/Ksp create-solve-destroy cycles.
//! * error mapping, options precedence, partitioning.

use super::*;
use mpi::topology::Communicator;

/// Rows `[lo, hi)` of an even block split of `n` rows over the world.
fn block(world: &impl Communicator, n: usize) -> (usize, usize) {
    let (size, rank) = (world.size() as usize, world.rank() as usize);
    let base = n / size;
    let extra = n % size;
    let lo = rank * base + rank.min(extra);
    let len = base + usize::from(rank < extra);
    (lo, lo + len)
}

/// Tridiagonal `[-1, 2, -1] / h^2` (Dirichlet, `neumann == false`) or the singular
/// `[-1, 1]`-ended Neumann version, rows `[lo, hi)` of `n`.
fn laplacian_1d(world: &impl Communicator, n: usize, h: f64, neumann: bool) -> PMat {
    let (lo, hi) = block(world, n);
    let cols = |i: usize| -> Vec<usize> {
        [i.checked_sub(1), Some(i), (i + 1 < n).then_some(i + 1)]
            .into_iter()
            .flatten()
            .collect()
    };
    let d_nnz: Vec<i32> = (lo..hi)
        .map(|i| cols(i).iter().filter(|&&c| c >= lo && c < hi).count() as i32)
        .collect();
    let o_nnz: Vec<i32> = (lo..hi)
        .map(|i| cols(i).iter().filter(|&&c| c < lo || c >= hi).count() as i32)
        .collect();
    let mut a = PMat::new_aij(world, hi - lo, &d_nnz, &o_nnz).expect("MatCreate");
    let s = 1.0 / (h * h);
    for i in lo..hi {
        let c = cols(i);
        let diag = if neumann { (c.len() - 1) as f64 } else { 2.0 };
        let vals: Vec<f64> = c
            .iter()
            .map(|&j| if j == i { diag * s } else { -s })
            .collect();
        let ci: Vec<i32> = c.iter().map(|&j| j as i32).collect();
        a.set_values(&[i as i32], &ci, &vals, false)
            .expect("MatSetValues");
    }
    a.assemble().expect("MatAssembly");
    a
}

#[test]
fn laplacian_1d_dirichlet_cg_boomeramg() {
    let s = test_session();
    let world = s.world();
    let n = 1000;
    let h = 1.0 / (n as f64 + 1.0);
    let a = laplacian_1d(world, n, h, false);
    let (lo, hi) = block(world, n);

    let (mut x, mut b) = a.create_vecs().expect("MatCreateVecs");
    b.set_all(1.0).expect("VecSet");

    // A user setting wins over the default; the rest of the defaults fill in.
    options_insert(&[("-lap_ksp_rtol".into(), Some("1e-11".into()))]).expect("options");
    let defaults = default_poisson_options("lap_");
    assert!(defaults.iter().all(|(k, _)| k != "-lap_ksp_rtol"));
    assert!(defaults.iter().any(|(k, _)| k == "-lap_pc_type"));
    options_insert(&defaults).expect("options");

    let mut ksp = Ksp::new(world, "lap_").expect("KSPCreate");
    ksp.set_operators(&a).expect("KSPSetOperators");
    ksp.set_from_options().expect("KSPSetFromOptions");
    assert_eq!(ksp.ksp_type().expect("type"), "cg");
    assert_eq!(ksp.pc_type().expect("type"), "hypre");
    assert_eq!(ksp.tolerances().expect("tol").0, 1e-11);
    let stats = ksp.solve(&b, &mut x).expect("KSPSolve");

    let u = x.to_local_vec().expect("local");
    assert_eq!(u.len(), hi - lo);
    let err = (lo..hi)
        .zip(&u)
        .map(|(i, ui)| {
            let xi = (i as f64 + 1.0) * h;
            (ui - 0.5 * xi * (1.0 - xi)).abs()
        })
        .fold(0.0, f64::max);
    assert!(err < 1e-8, "max error {err:e} ({stats:?})");
    assert!(stats.reason > 0);
    // Unpreconditioned CG needs ~n/2 = 500 iterations here; BoomerAMG about 11.
    assert!(stats.iterations <= 20, "{stats:?}");

    // Warm start from the solution: converged at once.
    ksp.set_initial_guess_nonzero(true).expect("guess");
    let again = ksp.solve(&b, &mut x).expect("KSPSolve");
    assert!(again.iterations <= 1, "{again:?}");
    for name in poisson_options("lap_").iter().map(|(k, _)| k) {
        options_clear(name).expect("clear");
    }
}

#[test]
fn neumann_laplacian_with_constant_nullspace() {
    let s = test_session();
    let world = s.world();
    let n = 200;
    let mut a = laplacian_1d(world, n, 1.0, true);
    a.set_constant_nullspace().expect("MatSetNullSpace");
    let (lo, hi) = block(world, n);
    let (mut x, mut b) = a.create_vecs().expect("vecs");
    // Zero-mean right-hand side: compatible with the null space.
    let rhs: Vec<f64> = (lo..hi)
        .map(|i| (2.0 * std::f64::consts::PI * (i as f64 + 0.5) / n as f64).cos())
        .collect();
    b.copy_from_local(&rhs).expect("copy");
    let mut ksp = Ksp::new(world, "nsp_").expect("KSPCreate");
    ksp.set_operators(&a).expect("ops");
    ksp.set_type("cg").expect("type");
    ksp.set_pc_type("jacobi").expect("pc");
    ksp.set_tolerances(1e-12, 1e-50).expect("tol");
    ksp.set_from_options().expect("opts");
    ksp.solve(&b, &mut x).expect("solve");
    let mut r = b.duplicate().expect("dup");
    a.mult(&x, &mut r).expect("mult");
    r.axpy(-1.0, &b).expect("axpy");
    let rel = r.norm(NormType::Two).expect("norm") / b.norm(NormType::Two).expect("norm");
    assert!(rel < 1e-9, "relative residual {rel:e}");
}

/// A preconditioner that breaks down is replaced and the solve redone: LU of the singular
/// Neumann Laplacian meets a zero pivot (`DIVERGED_PC_FAILED`); Jacobi-CG then solves
/// the consistent system. An iteration limit is not a breakdown and stays an error.
#[test]
fn broken_preconditioner_is_switched() {
    let s = test_session();
    let world = s.world();
    if world.size() > 1 {
        return; // serial LU
    }
    let n = 10;
    let a = laplacian_1d(world, n, 1.0, true);
    let (mut x, mut b) = a.create_vecs().expect("vecs");
    b.set_values(&[0, (n - 1) as i32], &[1.0, -1.0])
        .expect("set");
    b.assemble().expect("assemble");
    let residual = |x: &PVec| {
        let mut r = b.duplicate().expect("dup");
        a.mult(x, &mut r).expect("mult");
        r.axpy(-1.0, &b).expect("axpy");
        r.norm(NormType::Two).expect("norm")
    };
    let mut ksp = Ksp::new(world, "switch_").expect("ksp");
    ksp.set_operators(&a).expect("ops");
    ksp.set_type("cg").expect("cg");
    ksp.set_pc_type("lu").expect("lu");
    ksp.set_tolerances(1e-12, 1e-50).expect("tol");
    // As the coupling correction keeps it: the switch must still set the new PC up.
    ksp.set_reuse_preconditioner(true).expect("reuse");
    let (stats, failed) = ksp.solve_or_switch_pc(&b, &mut x, "jacobi").expect("solve");
    let failed = failed.expect("the LU preconditioner must have failed");
    assert!(
        failed.contains("lu") && failed.contains("DIVERGED_PC_FAILED"),
        "{failed}"
    );
    assert_eq!(ksp.pc_type().expect("pc"), "jacobi");
    assert!(stats.reason > 0 && residual(&x) < 1e-10, "{stats:?}");
    // The switch is for good: the next solve uses Jacobi without a report.
    x.set_all(0.0).expect("zero");
    let (_, again) = ksp.solve_or_switch_pc(&b, &mut x, "jacobi").expect("solve");
    assert!(again.is_none());
    // Too few iterations is not the preconditioner's fault.
    ksp.set_max_iterations(1).expect("max_it");
    x.set_all(0.0).expect("zero");
    match ksp.solve_or_switch_pc(&b, &mut x, "none") {
        Err(LinalgError::Diverged { reason_name, .. }) => assert_eq!(reason_name, "DIVERGED_ITS"),
        other => panic!("expected DIVERGED_ITS, got {other:?}"),
    }
    assert_eq!(ksp.pc_type().expect("pc"), "jacobi");
}

/// One Vec/Mat/Ksp lifetime with a hypre solve.
fn create_solve_destroy(world: &impl Communicator) {
    let a = laplacian_1d(world, 10, 0.1, false);
    let (mut x, mut b) = a.create_vecs().expect("vecs");
    b.set_all(1.0).expect("set");
    let mut v = PVec::new(world, 3, None).expect("vec");
    v.set_all(2.0).expect("set");
    let mut ksp = Ksp::new(world, "leak_").expect("ksp");
    ksp.set_operators(&a).expect("ops");
    ksp.set_from_options().expect("opts");
    ksp.solve(&b, &mut x).expect("solve");
}

#[test]
fn create_destroy_cycles_do_not_leak() {
    let s = test_session();
    let world = s.world();
    options_insert(&default_poisson_options("leak_")).expect("options");
    // First uses register packages, types and events once: not leaks.
    for _ in 0..2 {
        create_solve_destroy(world);
    }
    let before = malloc_current_usage();
    assert!(before > 0.0, "PETSc is not tracking memory (-malloc_debug)");
    for _ in 0..100 {
        create_solve_destroy(world);
    }
    let after = malloc_current_usage();
    assert_eq!(before, after, "PETSc heap grew by {} bytes", after - before);
}

#[test]
fn petsc_error_codes_map_to_linalg_error() {
    let s = test_session();
    let world = s.world();

    let mut v = PVec::new(world, 4, None).expect("vec");
    match v.set_values(&[1_000_000], &[1.0]) {
        Err(e @ LinalgError::Petsc { .. }) => {
            let text = e.to_string();
            let LinalgError::Petsc {
                code,
                func,
                message,
            } = e
            else {
                unreachable!()
            };
            assert_eq!(func, "VecSetValues");
            assert_eq!(code, 63, "PETSC_ERR_ARG_OUTOFRANGE");
            assert!(message.contains("out of range"), "{message}");
            assert!(message.contains("1000000"), "{message}");
            assert!(
                text.contains("VecSetValues") && text.contains("63"),
                "{text}"
            );
        }
        other => panic!("expected a PETSc error, got {other:?}"),
    }

    // One entry per row preallocated: a second one in the row must fail, not reallocate.
    let mut a = PMat::new_aij(world, 4, &[1; 4], &[0; 4]).expect("mat");
    let lo = a.ownership_range().expect("range").start;
    a.set_values(&[lo], &[lo], &[1.0], false)
        .expect("within preallocation");
    match a.set_values(&[lo], &[lo + 1], &[1.0], false) {
        Err(LinalgError::Petsc { func, message, .. }) => {
            assert_eq!(func, "MatSetValues");
            assert!(message.to_lowercase().contains("new nonzero"), "{message}");
        }
        other => panic!("expected a PETSc error, got {other:?}"),
    }

    // Wrong lengths never reach PETSc.
    assert!(matches!(
        a.set_values(&[lo], &[lo, lo + 1], &[1.0], false),
        Err(LinalgError::Argument(_))
    ));

    // A solve stopped by the iteration limit is a Diverged error.
    let a = laplacian_1d(world, 50, 1.0, false);
    let (mut x, mut b) = a.create_vecs().expect("vecs");
    b.set_all(1.0).expect("set");
    let mut ksp = Ksp::new(world, "div_").expect("ksp");
    ksp.set_operators(&a).expect("ops");
    ksp.set_type("cg").expect("type");
    ksp.set_pc_type("jacobi").expect("pc");
    ksp.set_from_options().expect("opts");
    ksp.set_tolerances(1e-14, 1e-50).expect("tol");
    ksp.set_max_iterations(2).expect("maxit");
    match ksp.solve(&b, &mut x) {
        Err(LinalgError::Diverged {
            reason,
            reason_name,
            iterations,
        }) => {
            assert_eq!(reason, -3);
            assert_eq!(reason_name, "DIVERGED_ITS");
            assert_eq!(iterations, 2);
        }
        other => panic!("expected DIVERGED_ITS, got {other:?}"),
    }
}

#[test]
fn options_reach_the_solver() {
    let s = test_session();
    options_insert(&[
        ("-t_ksp_type".into(), Some("gmres".into())),
        ("-t_ksp_monitor_dummy_flag".into(), None),
    ])
    .expect("options");
    assert!(options_has("-t_ksp_type"));
    assert_eq!(options_get_string("-t_ksp_type").as_deref(), Some("gmres"));
    assert!(options_has("-t_ksp_monitor_dummy_flag"));
    assert!(!options_has("-t_no_such_option"));
    assert_eq!(options_get_string("-t_no_such_option"), None);

    let mut ksp = Ksp::new(s.world(), "t_").expect("ksp");
    assert_eq!(ksp.prefix().expect("prefix"), "t_");
    ksp.set_from_options().expect("opts");
    assert_eq!(ksp.ksp_type().expect("type"), "gmres");

    options_insert_str("-t2_ksp_type bcgs -t2_pc_type jacobi").expect("insert string");
    let mut k2 = Ksp::new(s.world(), "t2_").expect("ksp");
    k2.set_from_options().expect("opts");
    assert_eq!(k2.ksp_type().expect("type"), "bcgs");
    assert_eq!(k2.pc_type().expect("type"), "jacobi");

    for name in [
        "-t_ksp_type",
        "-t_ksp_monitor_dummy_flag",
        "-t2_ksp_type",
        "-t2_pc_type",
    ] {
        options_clear(name).expect("clear");
    }
    assert!(!options_has("-t_ksp_type"));
}

/// Local CSR of a chain of `n` vertices for rows `[lo, hi)`.
fn chain(n: usize, lo: usize, hi: usize) -> (Vec<i32>, Vec<i32>) {
    let mut xadj = vec![0];
    let mut adj = Vec::new();
    for i in lo..hi {
        if i > 0 {
            adj.push(i as i32 - 1);
        }
        adj.push(i as i32); // self-loop: must be dropped
        if i + 1 < n {
            adj.push(i as i32 + 1);
        }
        xadj.push(adj.len() as i32);
    }
    (xadj, adj)
}

#[test]
fn partition_graph_gives_valid_parts() {
    let s = test_session();
    let world = s.world();
    let n = 100;
    let (lo, hi) = block(world, n);
    let (xadj, adj) = chain(n, lo, hi);

    let one = partition_graph(world, &xadj, &adj, n, 1).expect("1 part");
    assert_eq!(one, vec![0; hi - lo]);

    let two = partition_graph(world, &xadj, &adj, n, 2).expect("ptscotch");
    assert_eq!(two.len(), hi - lo);
    assert!(two.iter().all(|&p| p == 0 || p == 1), "{two:?}");
    if world.size() == 1 {
        let ones = two.iter().filter(|&&p| p == 1).count();
        assert!(
            (40..=60).contains(&ones),
            "unbalanced: {ones} of {n} in part 1"
        );
    }

    assert!(matches!(
        partition_graph(world, &[0, 5], &[1], n, 2),
        Err(LinalgError::Argument(_))
    ));
}
