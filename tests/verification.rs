//! Verification: manufactured-solution Poisson, `-div(grad u) = f` with
//! u = sin(pi x) sin(pi y) sin(pi z) and Dirichlet (one case: Neumann) boundaries, through
//! the `meniscus study` ladder of `cases/poisson-mms/`. Each test asserts the observed L2
//! order over the finest pair of levels, and the hypre iteration growth per refinement
//! (8x cells). The full ladders (one more level) run with `meniscus study` without
//! `--levels`.

mod common;
use common::*;

fn study(case: &str, levels: usize, name: &str) -> serde_json::Value {
    let dir = tmpdir(name);
    let out = meniscus(&[
        "study",
        case,
        "--levels",
        &levels.to_string(),
        "--out",
        s(&dir),
    ]);
    assert!(out.status.success(), "study failed: {}", stderr(&out));
    assert!(dir.join("study.png").is_file(), "no study.png");
    json(&dir.join("study.json"))
}

fn order(study: &serde_json::Value) -> f64 {
    study["observed_order"]["l2_error"].as_f64().unwrap()
}

fn iterations(study: &serde_json::Value, level: usize) -> f64 {
    study["levels"][level]["metrics"]["ksp_iterations"]
        .as_f64()
        .unwrap()
}

/// Goal: second order on uniform hexahedra. Mesh: hex_box N = 8, 16, 32.
#[test]
fn poisson_mms_hex_second_order() {
    let st = study("cases/poisson-mms/case.toml", 3, "mms-hex");
    assert_eq!(st["levels"].as_array().unwrap().len(), 3);
    let p = order(&st);
    assert!(p >= 1.9, "observed L2 order {p} < 1.9");
    // BoomerAMG: at most 20% more iterations for 8x the cells (16^3 -> 32^3).
    let (a, b) = (iterations(&st, 1), iterations(&st, 2));
    assert!(b <= 1.2 * a, "iterations grew from {a} to {b}");
    // Jacobi and GAMG ran on every level beside it.
    for v in ["jacobi", "gamg"] {
        let its = st["levels"][2]["variants"][v]["ksp_iterations"]
            .as_f64()
            .unwrap();
        assert!(its > 0.0, "{v} did not run");
    }
    // Jacobi-CG iterations grow like 1/h: AMG must beat it on the finest level.
    assert!(
        st["levels"][2]["variants"]["jacobi"]["ksp_iterations"]
            .as_f64()
            .unwrap()
            > 2.0 * b
    );
}

/// Goal: local refinement (hanging faces) keeps second order and pays where it is put:
/// hex_box N = 8, 16, 32 with the central box split once (1387 / 9199 / 67159 cells);
/// measured 2.10, and at N = 16 an L2 error of 5.80e-4 against the unrefined mesh's
/// 1.14e-3 (run beside it).
#[test]
fn poisson_mms_refined_hex_order() {
    let st = study("cases/poisson-mms/refined.toml", 3, "mms-refined");
    let p = order(&st);
    assert!(p >= 1.9, "observed L2 order {p} < 1.9");
    let levels = st["levels"].as_array().unwrap();
    let cells = levels[1]["cells"].as_f64().unwrap();
    assert!(cells > 4096.0 && cells < 8.0 * 4096.0, "{cells} cells");
    let err = levels[1]["metrics"]["l2_error"].as_f64().unwrap();
    let dir = tmpdir("mms-unrefined-16");
    let out = meniscus(&[
        "run",
        "cases/poisson-mms/case.toml",
        "--param",
        "N=16",
        "--no-fields",
        "--out",
        s(&dir),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let plain = json(&dir.join("summary.json"))["metrics"]["l2_error"]
        .as_f64()
        .unwrap();
    assert!(err < 0.6 * plain, "L2 error {err} refined, {plain} not");
}

/// Goal: second order on skewed, non-orthogonal hexahedra (max ~31 deg) with deferred
/// correction. Mesh: distorted_hex_box N = 8, 16, 32.
#[test]
fn poisson_mms_distorted_hex_order() {
    let st = study("cases/poisson-mms/distorted.toml", 3, "mms-distorted");
    let p = order(&st);
    assert!(p >= 1.8, "observed L2 order {p} < 1.8");
}

/// Goal: second order on unstructured tetrahedra. Mesh: tet_box N = 4, 8, 16.
#[test]
fn poisson_mms_tet_order() {
    let st = study("cases/poisson-mms/tet.toml", 3, "mms-tet");
    let p = order(&st);
    assert!(p >= 1.8, "observed L2 order {p} < 1.8");
}

/// Goal: prisms, tetrahedra, hexahedra and pyramids in one mesh, with a Neumann patch.
/// Mesh: mixed_box N = 4, 8, 16.
#[test]
fn poisson_mms_mixed_neumann_order() {
    let st = study("cases/poisson-mms/mixed.toml", 3, "mms-mixed");
    let p = order(&st);
    assert!(p >= 1.8, "observed L2 order {p} < 1.8");
}
