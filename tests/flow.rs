//! Incompressible flow, verified and validated at test size (the full-size runs are
//! `meniscus run`/`study` on the same cases):
//! - plane Couette flow, exact on hexahedra;
//! - plane Poiseuille flow, second order on hexahedra;
//! - lid-driven cavity at Re 100 against Ghia, Ghia & Shin (1982);
//! - 1 and 2 ranks, continuity, bad input and a diverging run.

mod common;
use common::*;

const COUETTE: &str = "cases/channel/couette.toml";
const POISEUILLE: &str = "cases/channel/poiseuille.toml";
const CAVITY: &str = "cases/cavity/re100.toml";

/// Goal: a linear velocity profile is reproduced to solver tolerance. Mesh: channel,
/// 8 hexahedra across, one layer. BCs: wall, moving wall, inlet u = y, outlet p = 0.
#[test]
fn couette_exact_on_hexahedra() {
    let d = tmpdir("couette");
    let s = run_ok(
        &meniscus(&["run", COUETTE, "--no-fields", "--out", s(&d)]),
        &d,
    );
    let e = metric(&s, "velocity_l2_error");
    assert!(e < 1e-9, "Couette velocity error {e}");
    assert!(metric(&s, "max_continuity_error") < 1e-10);
}

/// Goal: second-order convergence of the velocity to the parabolic profile on
/// hexahedra. Mesh: channel N = 8, 16, 32.
#[test]
fn poiseuille_second_order_on_hexahedra() {
    let d = tmpdir("poiseuille");
    let out = meniscus(&["study", POISEUILLE, "--out", s(&d)]);
    assert!(out.status.success(), "{}", stderr(&out));
    let st = json(&d.join("study.json"));
    let p = st["observed_order"]["velocity_l2_error"].as_f64().unwrap();
    assert!(p >= 1.8, "Poiseuille observed order {p}");
    let finest = st["levels"][2]["metrics"]["velocity_l2_error"]
        .as_f64()
        .unwrap();
    assert!(finest < 1e-3, "Poiseuille error at N = 32: {finest}");
}

/// Goal: the flow solver keeps second order across hanging faces: the Poiseuille ladder
/// with the middle of the channel split once (measured: orders 1.95 and 2.11; errors
/// 9.97e-3 / 2.58e-3 / 5.99e-4, within 25 % of the unrefined ladder's 9.33e-3 /
/// 2.23e-3 / 4.84e-4: the profile is quadratic, the refinement gains nothing here and
/// the interfaces cost a little).
#[test]
fn poiseuille_second_order_across_refinement() {
    let d = tmpdir("poiseuille-refined");
    let out = meniscus(&[
        "study",
        "cases/channel/poiseuille_refined.toml",
        "--out",
        s(&d),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let st = json(&d.join("study.json"));
    let p = st["observed_order"]["velocity_l2_error"].as_f64().unwrap();
    assert!(p >= 1.8, "observed order {p}");
    let finest = st["levels"][2]["metrics"]["velocity_l2_error"]
        .as_f64()
        .unwrap();
    assert!(finest < 7e-4, "error at N = 32: {finest}");
    let cells = st["levels"][0]["cells"].as_f64().unwrap();
    assert!(cells > 128.0, "{cells} cells: nothing refined");
}

/// Goal: centreline velocities of the Re 100 cavity within 2% of the lid speed of
/// Ghia et al. (1982, Tables I-II; shared/reference). Mesh: 32 x 32 slab, run to t = 20
/// (steady). The same comparison at 128^2 and Re 400/1000 is `meniscus run
/// cases/cavity/re*.toml --param N=128`. Also: continuity error <= 1e-10 every step.
#[test]
fn cavity_re100_against_ghia() {
    let d = tmpdir("cavity");
    let s = run_ok(
        &meniscus(&["run", CAVITY, "--no-fields", "--out", s(&d)]),
        &d,
    );
    for m in ["ghia_u_max_error", "ghia_v_max_error"] {
        let e = metric(&s, m);
        assert!(e <= 0.02, "{m} = {e} > 2% of the lid speed");
    }
    let c = metric(&s, "max_continuity_error");
    assert!(c <= 1e-10, "continuity error {c}");
}

/// 1 and 2 ranks: the same kinetic energy after 20 steps to solver tolerance.
#[test]
fn flow_two_ranks_match_one_rank() {
    let (d1, d2) = (tmpdir("flow-np1"), tmpdir("flow-np2"));
    let args = |d: &std::path::Path| {
        vec![
            "run".to_string(),
            CAVITY.to_string(),
            "--param".into(),
            "N=16".into(),
            "--no-fields".into(),
            "--out".into(),
            d.display().to_string(),
        ]
    };
    let a1 = args(&d1);
    let a2 = args(&d2);
    let v1: Vec<&str> = a1.iter().map(String::as_str).collect();
    let v2: Vec<&str> = a2.iter().map(String::as_str).collect();
    let s1 = run_ok(&meniscus(&v1), &d1);
    let s2 = run_ok(&mpirun(2, &v2), &d2);
    let (k1, k2) = (metric(&s1, "kinetic_energy"), metric(&s2, "kinetic_energy"));
    assert!(((k1 - k2) / k1).abs() < 1e-8, "kinetic energy {k1} vs {k2}");
    assert_eq!(metric(&s1, "steps"), metric(&s2, "steps"));
}

fn flow_case(dir: &std::path::Path, extra: &str, boundary: &str) -> String {
    let mesh = root().join("meshes/cavity_slab.geo");
    let text = format!(
        "[mesh]\nfile = \"{}\"\nparameters = {{ N = 8 }}\n[flow]\ndensity = 1.0\nviscosity = 0.01\n{extra}\n[time]\nend_time = 0.1\ndt = 0.01\n{boundary}",
        mesh.display()
    );
    let p = dir.join("case.toml");
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

const BCS: &str = "[boundary.lid]\ntype = \"moving_wall\"\nvelocity = [1.0, 0.0, 0.0]\n[boundary.walls]\ntype = \"wall\"\n[boundary.front_back]\ntype = \"slip\"\n";

fn expect_exit_2(name: &str, extra: &str, bcs: &str, needles: &[&str]) {
    let d = tmpdir(name);
    let case = flow_case(&d, extra, bcs);
    let out_dir = d.join("out");
    let out = meniscus(&["run", &case, "--out", s(&out_dir)]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{name}: {err}");
    for n in needles {
        assert!(err.contains(n), "{name}: message lacks `{n}`: {err}");
    }
    assert!(
        !out_dir.exists(),
        "{name}: output written despite bad input"
    );
}

#[test]
fn flow_bad_input_unknown_boundary_type() {
    let bcs = BCS.replace("type = \"wall\"", "type = \"wal\"");
    expect_exit_2(
        "badtype",
        "",
        &bcs,
        &["unknown variant `wal`", "moving_wall"],
    );
}

#[test]
fn flow_bad_input_patch_without_condition() {
    let bcs = BCS.replace("[boundary.walls]\ntype = \"wall\"\n", "");
    expect_exit_2(
        "flownobc",
        "",
        &bcs,
        &["patch `walls`", "no boundary condition"],
    );
}

#[test]
fn flow_bad_input_negative_viscosity_and_dt() {
    let d = tmpdir("negvisc");
    let case = flow_case(&d, "", BCS);
    let text = std::fs::read_to_string(&case).unwrap();
    std::fs::write(&case, text.replace("viscosity = 0.01", "viscosity = -0.01")).unwrap();
    let out = meniscus(&["run", &case, "--out", s(&d.join("out"))]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("flow.viscosity"), "{}", stderr(&out));
    std::fs::write(&case, text.replace("dt = 0.01", "dt = 0.0")).unwrap();
    let out = meniscus(&["run", &case, "--out", s(&d.join("out"))]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("time.dt") && stderr(&out).contains("must be > 0"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn flow_bad_input_scalar_condition_in_flow_case() {
    let bcs = BCS.replace("type = \"wall\"", "type = \"fixed_value\"\nvalue = 1.0");
    expect_exit_2(
        "scalarbc",
        "",
        &bcs,
        &["boundary.walls.type", "wall, moving_wall"],
    );
}

/// A run whose linear solver fails stops with exit 1, names the stage, and keeps the
/// fields written so far plus the last good state.
#[test]
fn flow_solver_failure_keeps_last_good_output() {
    let d = tmpdir("flowfail");
    let case = flow_case(&d, "", BCS);
    let out_dir = d.join("out");
    let out = meniscus(&[
        "run",
        &case,
        "--out",
        s(&out_dir),
        "--",
        "-p_ksp_max_it",
        "1",
        "-p_pc_type",
        "none",
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("pressure") && err.contains("DIVERGED_ITS"),
        "{err}"
    );
    assert!(out_dir.join("fields.xdmf").is_file(), "no fields kept");
}

/// Goal: spatial convergence of the Taylor–Green vortex on the periodic slab and the
/// kinetic energy within 1% of the exact decay on the finer level. Mesh: periodic_slab
/// N = 16, 32 (the N = 64 level is `meniscus study cases/taylor-green/case.toml`).
#[test]
fn taylor_green_spatial_order_and_energy() {
    let d = tmpdir("tg-space");
    let out = meniscus(&[
        "study",
        "cases/taylor-green/case.toml",
        "--levels",
        "2",
        "--out",
        s(&d),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let st = json(&d.join("study.json"));
    let p = st["observed_order"]["velocity_l2_error"].as_f64().unwrap();
    assert!(p >= 1.8, "Taylor-Green spatial order {p}");
    let ke = st["levels"][1]["metrics"]["kinetic_energy_error"]
        .as_f64()
        .unwrap();
    assert!(ke <= 0.01, "kinetic energy off by {ke}");
    let c = st["levels"][1]["metrics"]["max_continuity_error"]
        .as_f64()
        .unwrap();
    assert!(c <= 1e-10, "continuity error {c}");
}

/// Goal: temporal order of BDF2 + converged PIMPLE >= 1.8. Mesh: periodic_slab N = 64,
/// dt = 0.05, 0.025, 0.0125 to t = 0.5.
#[test]
fn taylor_green_temporal_order_bdf2() {
    let d = tmpdir("tg-time");
    let out = meniscus(&["study", "cases/taylor-green/temporal.toml", "--out", s(&d)]);
    assert!(out.status.success(), "{}", stderr(&out));
    let st = json(&d.join("study.json"));
    let p = st["observed_order"]["velocity_l2_error"].as_f64().unwrap();
    assert!(p >= 1.8, "Taylor-Green temporal order {p}");
}

/// Goal: a slip plane carries no tangential shear in a viscous transient without outer
/// iterations. The Taylor–Green vortex at Re 20 (nu = 0.05) in the one-cell slab (two
/// slip planes), N = 16, dt = 0.005 (nu dt / h^2 = 0.064), PISO with a predictor: the
/// velocity error at t = 0.5 is that of converged PIMPLE on the same mesh (whose outer
/// iterate leaves no shear on the planes) within 30 %. Measured 1.87e-3 against 2.17e-3
/// (the extrapolated tangential value's residual, mu a_f dt^2 d2u/dt2); with the value
/// lagged to u^n (the defect fixed in b9b09f9: an extra inertia 1 + 2 nu dt / h^2 per
/// plane) PISO gave 5.1e-2 and this test failed.
#[test]
fn slip_planes_carry_no_shear_in_a_piso_transient() {
    let d = tmpdir("tg-slip");
    let re20 = |t: String| {
        assert!(t.contains("outer_correctors = 20\n"));
        t.replace("viscosity = 0.01", "viscosity = 0.05")
            .replace("0.01*t", "0.05*t")
            .replace("\ncorrectors = 2\n", "\ncorrectors = 3\n")
    };
    let run = |name: &str, edit: &dyn Fn(String) -> String| {
        let case = edited(
            "cases/taylor-green/case.toml",
            &d,
            &format!("{name}.toml"),
            edit,
        );
        metric(
            &run_case(&case, "N=16", 1, &d.join(name)),
            "velocity_l2_error",
        )
    };
    let pimple = run("pimple", &re20);
    let piso = run("piso", &|t| {
        re20(t)
            .replace(
                "outer_correctors = 20",
                "outer_correctors = 1\nmomentum_predictor = true",
            )
            .replace("outer_tolerance = 1e-7\n", "")
    });
    assert!(pimple < 3e-3, "PIMPLE velocity error {pimple}");
    assert!(
        (piso - pimple).abs() < 0.3 * pimple,
        "PISO {piso} vs PIMPLE {pimple}"
    );
    eprintln!("velocity error: PISO {piso:.3e}, PIMPLE {pimple:.3e}");
}

/// Taylor–Green on 2 ranks: periodic faces across the partition give the same answer.
#[test]
fn taylor_green_two_ranks_match_one_rank() {
    let (d1, d2) = (tmpdir("tg-np1"), tmpdir("tg-np2"));
    let base = [
        "run",
        "cases/taylor-green/case.toml",
        "--param",
        "N=16",
        "--no-fields",
        "--out",
    ];
    let mut a1 = base.to_vec();
    a1.push(s(&d1));
    let mut a2 = base.to_vec();
    a2.push(s(&d2));
    let s1 = run_ok(&meniscus(&a1), &d1);
    let s2 = run_ok(&mpirun(2, &a2), &d2);
    let (e1, e2) = (
        metric(&s1, "velocity_l2_error"),
        metric(&s2, "velocity_l2_error"),
    );
    assert!(((e1 - e2) / e1).abs() < 1e-6, "velocity error {e1} vs {e2}");
}

/// A run that breaks continuity (here: a pressure solver told to stop early and call it
/// converged) stops with exit 1, names the constraint, the step and the worst cell, and
/// keeps the last good fields.
#[test]
fn flow_continuity_violation_stops_with_diagnosis() {
    let d = tmpdir("flowdiv");
    let out = meniscus(&[
        "run",
        CAVITY,
        "--param",
        "N=8",
        "--out",
        s(&d),
        "--",
        "-p_ksp_type",
        "richardson",
        "-p_pc_type",
        "none",
        "-p_ksp_max_it",
        "3",
        "-p_ksp_converged_maxits",
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    for n in [
        "continuity error",
        "exceeds",
        "step 1",
        "worst in cell",
        "gmsh element",
    ] {
        assert!(err.contains(n), "message lacks `{n}`: {err}");
    }
    assert!(d.join("fields.xdmf").is_file(), "last good fields not kept");
}

/// A periodic pair whose faces do not match: exit 2, naming the pair and a face.
#[test]
fn flow_bad_input_periodic_pair_mismatch() {
    let d = tmpdir("periodic-mismatch");
    let text = std::fs::read_to_string(root().join("cases/taylor-green/case.toml")).unwrap();
    let text = text
        .replace("../../meshes/", &format!("{}/meshes/", root().display()))
        .replace(
            "[[\"xmin\", \"xmax\"], [\"ymin\", \"ymax\"]]",
            "[[\"xmin\", \"ymax\"], [\"ymin\", \"xmax\"]]",
        );
    let case = d.join("case.toml");
    std::fs::write(&case, text).unwrap();
    let out_dir = d.join("out");
    let out = meniscus(&["run", s(&case), "--param", "N=8", "--out", s(&out_dir)]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("periodic pair xmin/ymax") && err.contains("face at"),
        "{err}"
    );
    assert!(!out_dir.exists());
}
