//! The command line end to end: MPI parity, ParaView read-back, PETSc options, exit
//! codes and bad input (exit 2, a message naming the problem, nothing written).

mod common;
use common::*;

use std::path::Path;

const HEX: &str = "cases/poisson-mms/case.toml";
const TET: &str = "cases/poisson-mms/tet.toml";

/// 1 and 2 ranks: the same L2 error to 1e-8 relative, iterations within a quarter (hypre's
/// coarsening depends on where the mesh is cut: the 16^3 box takes 12 CG iterations on
/// one rank and 13, 14 or 15 on two for its three equivalent cuts, x, y or z; the tet
/// box 17 on both).
#[test]
fn two_ranks_match_one_rank() {
    for (case, n) in [(HEX, "16"), (TET, "8")] {
        let param = format!("N={n}");
        let d1 = tmpdir(&format!("np1-{n}"));
        let d2 = tmpdir(&format!("np2-{n}"));
        let s1 = run_ok(
            &meniscus(&["run", case, "--param", &param, "--out", s(&d1)]),
            &d1,
        );
        let s2 = run_ok(
            &mpirun(2, &["run", case, "--param", &param, "--out", s(&d2)]),
            &d2,
        );
        assert_eq!(s2["ranks"], 2);
        assert_eq!(s1["cells"], s2["cells"]);
        let (e1, e2) = (metric(&s1, "l2_error"), metric(&s2, "l2_error"));
        assert!(
            ((e1 - e2) / e1).abs() < 1e-8,
            "{case}: l2 {e1} (1 rank) vs {e2} (2 ranks)"
        );
        let (i1, i2) = (metric(&s1, "ksp_iterations"), metric(&s2, "ksp_iterations"));
        assert!(
            (i1 - i2).abs() <= 0.25 * i1,
            "{case}: iterations {i1} vs {i2}"
        );
        // 2 ranks really split the mesh.
        assert!(d2.join("fields.h5").is_file());
    }
}

fn pvpython(xdmf: &Path, cells: u64, field: &str, min: f64, max: f64) {
    let out = std::process::Command::new("pvpython")
        .arg("--force-offscreen-rendering")
        .arg(root().join("tests/pvpython/check_xdmf.py"))
        .arg(xdmf)
        .args(["--cells", &cells.to_string(), "--field", field])
        .args(["--min", &min.to_string(), "--max", &max.to_string()])
        .args(["--tol", "1e-9"])
        .output()
        .expect("cannot start pvpython (ci/setup.sh installs paraview + python3-paraview)");
    assert!(
        out.status.success(),
        "ParaView could not read {}: {}{}",
        xdmf.display(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// ParaView's own reader opens the XDMF written by 1 and 2 ranks: cell count and the
/// range of the exact solution at cell centres (known in closed form on hex_box N = 8).
#[test]
fn paraview_reads_output() {
    let lo = (std::f64::consts::PI / 16.0).sin().powi(3);
    let hi = (7.0 * std::f64::consts::PI / 16.0).sin().powi(3);
    for ranks in [1, 2] {
        let d = tmpdir(&format!("pv{ranks}"));
        let args = ["run", HEX, "--out", s(&d)];
        let out = if ranks == 1 {
            meniscus(&args)
        } else {
            mpirun(2, &args)
        };
        run_ok(&out, &d);
        pvpython(&d.join("fields.xdmf"), 512, "exact", lo, hi);
    }
}

/// Mixed mesh (tets, prisms, hexes, pyramids) through ParaView: the cell count only
/// (checked against check's count) and the rank field.
#[test]
fn paraview_reads_mixed_mesh_on_two_ranks() {
    let d = tmpdir("pv-mixed");
    let s2 = run_ok(
        &mpirun(
            2,
            &[
                "run",
                "cases/poisson-mms/mixed.toml",
                "--param",
                "N=4",
                "--out",
                s(&d),
            ],
        ),
        &d,
    );
    pvpython(
        &d.join("fields.xdmf"),
        s2["cells"].as_u64().unwrap(),
        "rank",
        0.0,
        1.0,
    );
}

/// PETSc options pass through: unprefixed ones reach every solver, prefixed ones win.
#[test]
fn petsc_options_pass_through() {
    let d = tmpdir("opts");
    let s1 = run_ok(
        &meniscus(&[
            "run",
            HEX,
            "--no-fields",
            "--out",
            s(&d),
            "--",
            "-pc_type",
            "jacobi",
        ]),
        &d,
    );
    assert_eq!(s1["solvers"]["u"], "cg+jacobi");
    let s2 = run_ok(
        &meniscus(&[
            "run",
            HEX,
            "--no-fields",
            "--out",
            s(&d),
            "--",
            "-pc_type",
            "jacobi",
            "-u_ksp_type",
            "gmres",
            "-u_pc_type",
            "gamg",
        ]),
        &d,
    );
    assert_eq!(s2["solvers"]["u"], "gmres+gamg");
    assert!(!d.join("fields.h5").exists(), "--no-fields wrote fields");
}

/// A solver that cannot converge is a solver failure: exit 1, with PETSc's reason.
/// (On the uniform hex mesh the manufactured source is an eigenvector of the discrete
/// operator and CG converges in one iteration, so this uses tetrahedra.)
#[test]
fn solver_failure_exits_1() {
    let d = tmpdir("diverge");
    let out = meniscus(&[
        "run",
        TET,
        "--out",
        s(&d),
        "--",
        "-u_ksp_max_it",
        "1",
        "-u_pc_type",
        "none",
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("DIVERGED_ITS"), "{}", stderr(&out));
}

/// `check` prints the mesh size, quality and every patch's condition.
#[test]
fn check_prints_mesh_and_quality() {
    let out = meniscus(&["check", "cases/poisson-mms/distorted.toml"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("cells:     512"), "{text}");
    assert!(text.contains("non-orthogonality max"), "{text}");
    for p in ["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"] {
        assert!(text.contains(p), "{text}");
    }
}

// ---------------------------------------------------------------------------------------
// Bad input: exit 2, a message naming the problem, and no output folder.

fn write_case(dir: &Path, mesh: &str, body: &str) -> String {
    let path = dir.join("case.toml");
    std::fs::write(&path, format!("[mesh]\nfile = \"{mesh}\"\n{body}")).unwrap();
    path.to_str().unwrap().to_string()
}

const BODY: &str = r#"
[poisson]
diffusivity = 1.0
exact_solution = "x*y"
[boundary."*"]
type = "fixed_value"
value = "exact"
"#;

fn expect_input_error(name: &str, mesh: &str, body: &str, needles: &[&str]) {
    let dir = tmpdir(name);
    let case = write_case(&dir, mesh, body);
    let out_dir = dir.join("out");
    let out = meniscus(&["run", &case, "--out", s(&out_dir)]);
    let err = stderr(&out);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{name}: exit {:?}: {err}",
        out.status
    );
    for n in needles {
        assert!(err.contains(n), "{name}: message lacks `{n}`: {err}");
    }
    assert!(
        !out_dir.exists(),
        "{name}: output folder written despite bad input"
    );
}

fn hex4() -> String {
    root().join("meshes/hex_box_4.msh").display().to_string()
}

#[test]
fn bad_input_missing_mesh_file() {
    expect_input_error(
        "nomesh",
        "nothere.msh",
        BODY,
        &["mesh.file", "nothere.msh", "does not exist"],
    );
}

fn gmsh(dir: &Path, args: &[&str], out: &str) -> String {
    let path = dir.join(out);
    let st = std::process::Command::new("gmsh")
        .args(args)
        .arg("-o")
        .arg(&path)
        .args(["-v", "1"])
        .status()
        .expect("gmsh");
    assert!(st.success());
    path.display().to_string()
}

#[test]
fn bad_input_msh_version_2() {
    let dir = tmpdir("msh2-src");
    let geo = root().join("meshes/hex_box.geo");
    let m = gmsh(
        &dir,
        &["-3", s(&geo), "-setnumber", "N", "2", "-format", "msh22"],
        "v2.msh",
    );
    expect_input_error("msh2", &m, BODY, &["v2.msh", "2.2", "msh41"]);
}

#[test]
fn bad_input_second_order_elements() {
    let dir = tmpdir("order2-src");
    let geo = root().join("meshes/tet_box.geo");
    let m = gmsh(
        &dir,
        &[
            "-3",
            s(&geo),
            "-setnumber",
            "N",
            "2",
            "-order",
            "2",
            "-format",
            "msh41",
        ],
        "o2.msh",
    );
    expect_input_error(
        "order2",
        &m,
        BODY,
        &["o2.msh", "10-node tetrahedron", "first-order"],
    );
}

#[test]
fn bad_input_boundary_face_without_group() {
    let geo = root()
        .join("tests/data/unpatched_box.geo")
        .display()
        .to_string();
    expect_input_error("unpatched", &geo, BODY, &["belongs to no physical group"]);
}

#[test]
fn bad_input_inverted_cell() {
    // Mirror the first hexahedron of hex_box_4.msh (bottom and top node quads swapped):
    // same faces, negative volume.
    let text = std::fs::read_to_string(hex4()).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let start = lines.iter().position(|l| l == "$Elements").unwrap();
    let mut done = false;
    let mut i = start + 2;
    while !done {
        let head: Vec<&str> = lines[i].split_whitespace().collect();
        let (etype, count) = (head[2], head[3].parse::<usize>().unwrap());
        if etype == "5" {
            let mut v: Vec<String> = lines[i + 1]
                .split_whitespace()
                .map(str::to_string)
                .collect();
            for k in 1..5 {
                v.swap(k, k + 4);
            }
            lines[i + 1] = v.join(" ");
            done = true;
        }
        i += count + 1;
    }
    let dir = tmpdir("inverted-src");
    let m = dir.join("inverted.msh");
    std::fs::write(&m, lines.join("\n") + "\n").unwrap();
    expect_input_error("inverted", s(&m), BODY, &["inverted cell", "element"]);
}

#[test]
fn bad_input_unknown_case_key() {
    let body = BODY.replace("diffusivity = 1.0", "diffusivity = 1.0\nviscosity = 3");
    expect_input_error(
        "unknownkey",
        &hex4(),
        &body,
        &["unknown field", "viscosity", "line 6"],
    );
}

#[test]
fn bad_input_negative_value() {
    let body = BODY.replace("1.0", "-2.0");
    expect_input_error(
        "negative",
        &hex4(),
        &body,
        &["poisson.diffusivity", "must be > 0", ":5:"],
    );
}

#[test]
fn bad_input_missing_required_value() {
    let body = BODY.replace("diffusivity = 1.0\n", "");
    expect_input_error("missing", &hex4(), &body, &["missing field", "diffusivity"]);
}

#[test]
fn bad_input_patch_without_condition() {
    let body = BODY.replace("[boundary.\"*\"]", "[boundary.xmin]");
    expect_input_error(
        "nobc",
        &hex4(),
        &body,
        &["patch `xmax`", "no boundary condition"],
    );
}

#[test]
fn bad_input_condition_on_unknown_patch() {
    let body = format!("{BODY}\n[boundary.inlet]\ntype = \"zero_gradient\"\n");
    expect_input_error(
        "unknownpatch",
        &hex4(),
        &body,
        &["boundary.inlet", "no patch `inlet`"],
    );
}

#[test]
fn bad_input_unknown_variable_in_expression() {
    let body = BODY.replace("x*y", "x*q");
    expect_input_error(
        "badexpr",
        &hex4(),
        &body,
        &["poisson.exact_solution", "unknown variable `q`"],
    );
}

#[test]
fn bad_command_line_exits_2() {
    let out = meniscus(&["run"]);
    assert_eq!(out.status.code(), Some(2));
    let out = meniscus(&["study", HEX, "--levels", "9"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("only 4 levels"), "{}", stderr(&out));
}

/// Goal: `meniscus study --reuse` extends a ladder without running again the levels (and
/// their solver variants) already finished in the output folder, and runs them again once
/// the case file is newer than their summaries.
#[test]
fn study_reuse_runs_only_the_missing_levels() {
    let d = tmpdir("study-reuse");
    let mesh = root().join("meshes/hex_box.geo");
    let text = std::fs::read_to_string(root().join(HEX))
        .unwrap()
        .replace("../../meshes/hex_box.geo", s(&mesh))
        .replace("values = [8, 16, 32, 64]", "values = [4, 8, 12]")
        .replace(", gamg = \"-pc_type gamg\"", "");
    let case = d.join("case.toml");
    std::fs::write(&case, text).unwrap();
    let out_dir = d.join("study");
    let study = |extra: &[&str]| {
        let mut args = vec!["study", s(&case), "--out", s(&out_dir)];
        args.extend_from_slice(extra);
        let out = meniscus(&args);
        assert!(out.status.success(), "{}", stderr(&out));
        (json(&out_dir.join("study.json")), stderr(&out))
    };
    let (first, _) = study(&["--levels", "2"]);
    assert_eq!(first["levels"].as_array().unwrap().len(), 2);
    let (second, log) = study(&["--reuse"]);
    let levels = second["levels"].as_array().unwrap();
    assert_eq!(levels.len(), 3);
    assert_eq!(log.matches("reusing the finished run").count(), 4, "{log}");
    for k in 0..2 {
        assert_eq!(levels[k]["wall_s"], first["levels"][k]["wall_s"]);
        assert_eq!(levels[k]["metrics"], first["levels"][k]["metrics"]);
        assert_eq!(levels[k]["variants"], first["levels"][k]["variants"]);
    }
    assert!(levels[2]["metrics"]["l2_error"].as_f64().unwrap() > 0.0);
    // An edited case makes every level stale.
    std::thread::sleep(std::time::Duration::from_millis(20));
    let text = std::fs::read_to_string(&case).unwrap();
    std::fs::write(&case, text.replace("ksp_rtol = 1e-10", "ksp_rtol = 1e-11")).unwrap();
    let (third, log) = study(&["--reuse"]);
    assert_eq!(log.matches("reusing the finished run").count(), 0, "{log}");
    assert_ne!(third["levels"][0]["wall_s"], first["levels"][0]["wall_s"]);
}

/// Goal: `validate --param` overrides the mesh of the coupling validations only; elsewhere
/// it is refused (exit 2, nothing written).
#[test]
fn validate_param_only_for_the_coupling_sets() {
    let d = tmpdir("validate-param");
    for name in ["restitution", "zick-homsy"] {
        let o = d.join(name);
        let out = meniscus(&["validate", name, "--param", "h=0.001", "--out", s(&o)]);
        assert_eq!(out.status.code(), Some(2), "{name}");
        assert!(stderr(&out).contains("--param"), "{}", stderr(&out));
        assert!(!o.exists(), "{name}");
    }
}

/// Goal: `validate drag/ten-cate/dkt/capillary --only` names an unknown run and the runs it knows; `--only` on
/// another validation is refused; both exit 2 and write nothing.
#[test]
fn validate_only_picks_known_runs() {
    let d = tmpdir("validate-only");
    for (name, only, expect) in [
        ("drag", "case5,case9", "unknown run `case9`"),
        ("ten-cate", "e1,case5", "unknown run `case5`"),
        ("dkt", "case1", "unknown run `case1`"),
        ("capillary", "held,cone", "unknown run `cone`"),
        (
            "restitution",
            "case1",
            "--only applies to drag, ten-cate, dkt and capillary",
        ),
    ] {
        let o = d.join(name);
        let out = meniscus(&["validate", name, "--only", only, "--out", s(&o)]);
        assert_eq!(out.status.code(), Some(2), "{name}");
        assert!(stderr(&out).contains(expect), "{}", stderr(&out));
        assert!(!o.exists(), "{name}");
    }
    assert!(stderr(&meniscus(&["validate", "drag", "--only", "x"])).contains("case5-wide"));
    assert!(stderr(&meniscus(&["validate", "ten-cate", "--only", "x"])).contains("e1-lubrication"));
    assert!(stderr(&meniscus(&["validate", "dkt", "--only", "x"])).contains("rho1140"));
    assert!(stderr(&meniscus(&["validate", "capillary", "--only", "x"])).contains("floating"));
}

/// Goal: `validate capillary --merge FILE` names a missing or foreign file before it runs
/// or writes anything; `--merge` on another validation is refused; all exit 2.
#[test]
fn validate_merge_needs_a_capillary_validation_json() {
    let d = tmpdir("validate-merge");
    let foreign = root().join("cases/drag/validation.json");
    let missing = d.join("none.json");
    for (name, file, expect) in [
        ("capillary", s(&missing), "none.json"),
        (
            "capillary",
            s(&foreign),
            "needs a capillary validation.json",
        ),
        ("drag", s(&foreign), "--merge applies to capillary"),
    ] {
        let o = d.join(format!("{name}-out"));
        let out = meniscus(&[
            "validate",
            name,
            "--only",
            "held",
            "--merge",
            file,
            "--out",
            s(&o),
        ]);
        assert_eq!(out.status.code(), Some(2), "{name} {file}");
        assert!(stderr(&out).contains(expect), "{}", stderr(&out));
        assert!(!o.exists(), "{name}");
    }
}

/// `--refined` runs each case's `<case>_refined.toml`: a set without them is refused
/// before anything is run or written, naming the missing file; it has no quick variant
/// and no meaning outside drag, ten-cate and dkt.
#[test]
fn validate_refined_needs_the_refined_case_files() {
    let d = tmpdir("validate-refined");
    // A cases folder with the graded ten Cate cases only.
    let cases = d.join("cases");
    std::fs::create_dir_all(cases.join("ten-cate")).unwrap();
    for k in 1..=4 {
        let f = format!("ten-cate/e{k}.toml");
        std::fs::copy(root().join("cases").join(&f), cases.join(&f)).unwrap();
    }
    for (args, expect) in [
        (
            &["ten-cate", "--refined"][..],
            "ten-cate/e1_refined.toml: no refined variant",
        ),
        (
            &["ten-cate", "--refined", "--only", "e4"][..],
            "ten-cate/e4_refined.toml: no refined variant",
        ),
        (&["drag", "--refined", "--quick"][..], "not --quick"),
        (&["zick-homsy", "--refined"][..], "not zick-homsy"),
        (
            &["restitution", "--refined"][..],
            "--refined applies to drag, ten-cate and dkt",
        ),
    ] {
        let o = d.join(args[0]);
        let mut a = vec!["validate"];
        a.extend_from_slice(args);
        a.extend_from_slice(&["--out", s(&o), "--cases", s(&cases)]);
        let out = meniscus(&a);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(stderr(&out).contains(expect), "{args:?}: {}", stderr(&out));
        assert!(!o.exists(), "{args:?}");
    }
}
