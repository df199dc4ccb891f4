//! DEM engine, end to end through the `meniscus` binary: the quick variants of the
//! validations (`meniscus validate dem --quick`), 1 vs 2 ranks, ParaView reading the
//! particle output, quasi-2D motion, buoyancy, bad input and a diverging run.

mod common;

use common::*;
use std::path::Path;

/// Goal: every DEM validation passes its stated tolerance (restitution e = 0.1…0.9 to
/// 1 %, Hertz contact duration to 2 %, oblique sliding limit to 5 %, energy to 1e-6
/// over 10⁵ steps, van der Waals Eqs. A.1/A.2 to 1e-10, packing fractions to 1e-9).
#[test]
fn dem_validations_quick() {
    let dir = tmpdir("validate");
    let out = meniscus(&["validate", "dem", "--quick", "--out", s(&dir)]);
    assert!(out.status.success(), "{}", stderr(&out));
    for name in [
        "restitution",
        "contact-duration",
        "oblique-impact",
        "energy",
        "vdw-pp",
        "vdw-pw",
        "packing-sc",
        "packing-hcp",
    ] {
        let v = json(&dir.join(name).join("validation.json"));
        assert_eq!(v["pass"], true, "{name}: {v}");
        let rows = v["rows"].as_array().unwrap();
        assert!(
            rows.iter().any(|r| r["tolerance"].as_f64().is_some()),
            "{name} compares nothing"
        );
        if let Some(p) = v["plot"].as_str() {
            assert!(
                std::fs::metadata(p).unwrap().len() > 5000,
                "{name}: plot {p}"
            );
        }
    }
    // The tolerances are the issue's, not looser ones.
    let tol = |name: &str| -> f64 {
        let v = json(&dir.join(name).join("validation.json"));
        v["rows"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|r| r["tolerance"].as_f64())
            .fold(0.0, f64::max)
    };
    assert!(tol("restitution") <= 0.01 && tol("contact-duration") <= 0.02);
    assert!(tol("oblique-impact") <= 0.05 && tol("energy") <= 1e-6);
    assert!(tol("vdw-pp") <= 1e-10 && tol("packing-hcp") <= 1e-9);
}

fn write(dir: &Path, body: &str) -> String {
    let p = dir.join("case.toml");
    std::fs::write(&p, body).unwrap();
    s(&p).to_string()
}

const BASE: &str = r#"
[time]
end_time = 0.02
[particles]
gravity = [0.0, 0.0, -9.81]
[particles.domain]
min = [0.0, 0.0, 0.0]
max = [0.02, 0.02, 0.02]
walls = "glass"
[[particles.material]]
name = "glass"
density = 2500.0
youngs_modulus = 1e7
poisson_ratio = 0.3
[particles.contact]
restitution = 0.5
friction = 0.3
"#;

const LIST: &str = r#"
[[particles.insert]]
kind = "list"
material = "glass"
radius = 1e-3
positions = [[0.005, 0.005, 0.005], [0.01, 0.01, 0.01]]
"#;

fn expect_input_error(name: &str, body: &str, needles: &[&str]) {
    let dir = tmpdir(name);
    let case = write(&dir, body);
    let out_dir = dir.join("out");
    let out = meniscus(&["run", &case, "--out", s(&out_dir)]);
    assert_eq!(out.status.code(), Some(2), "{name}: {}", stderr(&out));
    let err = stderr(&out);
    for n in needles {
        assert!(err.contains(n), "{name}: `{n}` not in: {err}");
    }
    assert!(
        !out_dir.exists(),
        "{name}: output written despite bad input"
    );
}

#[test]
fn bad_material_values_name_the_material() {
    let b = format!("{BASE}{LIST}");
    expect_input_error(
        "nu",
        &b.replace("poisson_ratio = 0.3", "poisson_ratio = 0.5"),
        &["glass", "poisson_ratio", "(-1, 0.5)"],
    );
    expect_input_error(
        "young",
        &b.replace("youngs_modulus = 1e7", "youngs_modulus = -1e7"),
        &["glass", "youngs_modulus"],
    );
    expect_input_error(
        "e",
        &b.replace("restitution = 0.5", "restitution = 1.5"),
        &["glass/glass", "restitution", "(0, 1]"],
    );
    expect_input_error(
        "e0",
        &b.replace("restitution = 0.5", "restitution = 0.0"),
        &["restitution"],
    );
    expect_input_error(
        "mat",
        &b.replace(
            "material = \"glass\"\nradius",
            "material = \"steel\"\nradius",
        ),
        &["unknown material `steel`", "particles.insert[0]"],
    );
}

#[test]
fn bad_insertion_names_the_particle() {
    let overlap = LIST.replace("[0.01, 0.01, 0.01]", "[0.0065, 0.005, 0.005]");
    expect_input_error(
        "overlap",
        &format!("{BASE}{overlap}"),
        &["particles.insert[0]", "particles 0 and 1 overlap"],
    );
    let outside = LIST.replace("[0.01, 0.01, 0.01]", "[0.0195, 0.01, 0.01]");
    expect_input_error(
        "outside",
        &format!("{BASE}{outside}"),
        &["particle 1", "outside the domain along x"],
    );
    let unknown =
        format!("{BASE}{LIST}").replace("friction = 0.3", "friction = 0.3\nstiffness = 2");
    expect_input_error("key", &unknown, &["stiffness"]);
}

#[test]
fn given_dt_above_rayleigh_warns_with_numbers() {
    let dir = tmpdir("dtwarn");
    let body = format!("{BASE}{LIST}").replace("[particles]\n", "[particles]\ndt = 2e-5\n");
    let case = write(&dir, &body);
    let out = meniscus(&["run", &case, "--out", s(&dir.join("o")), "--no-fields"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains("WARNING")
            && err.contains("particles.dt = 2.0000e-5 s exceeds")
            && err.contains("Rayleigh"),
        "{err}"
    );
}

/// A step far beyond the Rayleigh limit: the run stops with the particle and the
/// overlap named (exit 1) and the frames written so far stay readable.
#[test]
fn diverging_run_names_the_particle_and_keeps_output() {
    let dir = tmpdir("diverge");
    let body = format!("{BASE}{LIST}")
        .replace("[particles]\n", "[particles]\ndt = 2e-3\n")
        .replace("end_time = 0.02", "end_time = 0.5");
    let body = body + "[particles.output]\ninterval = 0.01\n";
    let case = write(&dir, &body);
    let o = dir.join("o");
    let out = meniscus(&["run", &case, "--out", s(&o)]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains("overlap") && err.contains("particle") && err.contains("reduce dt"),
        "{err}"
    );
    let csv = std::fs::read_to_string(o.join("particles.csv")).unwrap();
    assert!(csv.lines().count() > 2, "{csv}");
    assert!(std::fs::read_to_string(o.join("particles.xdmf"))
        .unwrap()
        .contains("Polyvertex"));
}

/// Goal: the replicated DEM gives bitwise the same particles on 1 and 2 ranks (mesh
/// walls from gmsh patches, periodic x and y from the mesh, friction, rolling friction).
#[test]
fn dem_two_ranks_identical_to_one() {
    let d1 = tmpdir("dem1");
    let d2 = tmpdir("dem2");
    let case = "cases/dem-mesh-walls/case.toml";
    run_ok(&meniscus(&["run", case, "--out", s(&d1)]), &d1);
    run_ok(&mpirun(2, &["run", case, "--out", s(&d2)]), &d2);
    let a = std::fs::read_to_string(d1.join("particles.csv")).unwrap();
    let b = std::fs::read_to_string(d2.join("particles.csv")).unwrap();
    assert!(a.lines().count() > 500 * 20);
    assert!(a == b, "1 and 2 ranks differ");
    // Walls hold the particles: none below the floor or above the lid, contacts happened.
    let summary = json(&d1.join("summary.json"));
    assert!(metric(&summary, "wall_contacts") > 10.0 && metric(&summary, "contacts") > 10.0);
    for line in a.lines().skip(1) {
        let z: f64 = line.split(',').nth(4).unwrap().parse().unwrap();
        assert!(z > 0.0 && z < 1.0, "{line}");
    }
}

#[test]
fn paraview_reads_particle_output() {
    if std::process::Command::new("pvpython")
        .arg("--version")
        .output()
        .is_err()
    {
        eprintln!("pvpython not installed (ci/setup.sh installs it): skipped");
        return;
    }
    let d = tmpdir("pvdem");
    run_ok(
        &meniscus(&["run", "cases/dem-mesh-walls/case.toml", "--out", s(&d)]),
        &d,
    );
    let out = std::process::Command::new("pvpython")
        .args([
            "--force-offscreen-rendering",
            s(&root().join("tests/pvpython/check_particles.py")),
        ])
        .arg(d.join("particles.xdmf"))
        .args([
            "21",
            "500",
            "--radius-min",
            "0.025",
            "--radius-max",
            "0.035",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Quasi-2D (paper 4.2.2): motion along x and y only, rotation about z only, whatever
/// the initial velocities; and buoyancy from a fluid density, against free fall with
/// g (1 - rho_f / rho_p) (velocity Verlet is exact for constant acceleration).
#[test]
fn quasi_2d_constraint_and_buoyancy() {
    let dir = tmpdir("q2d");
    let body = BASE.replace(
        "gravity = [0.0, 0.0, -9.81]",
        "gravity = [0.0, -9.81, 0.0]\nmotion_axes = [\"x\", \"y\"]",
    ) + r#"
[[particles.insert]]
kind = "random"
material = "glass"
radius = 5e-4
count = 60
seed = 4
velocity_spread = [0.3, 0.3, 0.3]
[particles.output]
interval = 0.005
"#;
    let case = write(&dir, &body);
    let o = dir.join("o");
    run_ok(
        &meniscus(&["run", &case, "--out", s(&o), "--no-fields"]),
        &o,
    );
    let o2 = dir.join("o2");
    run_ok(&meniscus(&["run", &case, "--out", s(&o2)]), &o2);
    let csv = std::fs::read_to_string(o2.join("particles.csv")).unwrap();
    let mut z0 = std::collections::HashMap::new();
    let mut moved = 0.0f64;
    for line in csv.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let z = *z0.entry(v[1] as u64).or_insert(v[4]);
        assert_eq!(v[4], z, "z changed: {line}");
        assert_eq!(v[7], 0.0, "vz: {line}");
        assert!(v[8] == 0.0 && v[9] == 0.0, "rotation about x or y: {line}");
        moved = moved.max(v[10].abs());
    }
    assert!(moved > 0.0, "no rotation about z at all");

    let dir = tmpdir("buoy");
    let body = BASE.replace("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, -9.81]\nfluid_density = 1000.0")
        + "[[particles.insert]]\nkind = \"list\"\nmaterial = \"glass\"\nradius = 1e-3\npositions = [[0.01, 0.01, 0.015]]\n";
    let case = write(&dir, &body.replace("end_time = 0.02", "end_time = 0.01"));
    let o = dir.join("o");
    run_ok(&meniscus(&["run", &case, "--out", s(&o)]), &o);
    let csv = std::fs::read_to_string(o.join("particles.csv")).unwrap();
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    let g = 9.81 * (1.0 - 1000.0 / 2500.0);
    assert!((last[0] - 0.01).abs() < 1e-12);
    assert!(
        (last[7] + g * 0.01).abs() < 1e-12,
        "vz = {} vs {}",
        last[7],
        -g * 0.01
    );
    assert!(
        (last[4] - (0.015 - 0.5 * g * 1e-4)).abs() < 1e-12,
        "z = {}",
        last[4]
    );
}
