//! Resolved CFD–DEM coupling through the `meniscus` binary: a coarse settling sphere
//! (the coupled loop runs, the corrected flux is divergence free, the sphere sinks and
//! the fluid force opposes it), 1 vs 2 ranks, and the case checks of `[coupling]`.
//! (The drag, ten Cate and DKT validations are not in yet: see issue 5.)

mod common;

use common::*;

fn case(dir: &std::path::Path, extra_particles: &str, coupling: bool) -> String {
    let text = format!(
        r#"
[mesh]
file = "{root}/meshes/settling_box.geo"
parameters = {{ Lx = 0.01, Ly = 0.01, Lz = 0.02, h = 0.001 }}
[flow]
density = 1000.0
viscosity = 0.5
gravity = [0.0, 0.0, -9.81]
[time]
end_time = 0.002
dt = 2e-4
[boundary."*"]
type = "wall"
{coupling}
[particles]
gravity = [0.0, 0.0, -9.81]
{extra_particles}
[[particles.material]]
name = "sphere"
density = 3000.0
youngs_modulus = 1e7
poisson_ratio = 0.3
[particles.contact]
restitution = 0.5
friction = 0.3
[[particles.insert]]
kind = "list"
material = "sphere"
radius = 0.0015
positions = [[0.005, 0.005, 0.012]]
"#,
        root = root().display(),
        coupling = if coupling { "[coupling]" } else { "" },
    );
    let p = dir.join("case.toml");
    std::fs::write(&p, text).unwrap();
    s(&p).to_string()
}

/// Goal: the coupled loop of paper Fig. 5 runs end to end on one and two ranks with the
/// corrected flux divergence free (Eqs. 42–44), the sphere sinking, and the same
/// trajectory on both rank counts to solver tolerance.
#[test]
fn coarse_settling_sphere_one_and_two_ranks() {
    let d1 = tmpdir("couple1");
    let d2 = tmpdir("couple2");
    let c = case(&d1, "", true);
    let s1 = run_ok(
        &meniscus(&["run", &c, "--out", s(&d1.join("o"))]),
        &d1.join("o"),
    );
    let s2 = run_ok(
        &mpirun(2, &["run", &c, "--out", s(&d2.join("o"))]),
        &d2.join("o"),
    );
    assert!(metric(&s1, "max_continuity_error") < 1e-9);
    let vz = metric(&s1, "particle0_vz");
    // Sinking, and slower than free fall with buoyancy over 2 ms (drag acts).
    assert!(vz < 0.0 && vz > -(2.0 / 3.0) * 9.81 * 0.002, "vz = {vz}");
    let vz2 = metric(&s2, "particle0_vz");
    assert!(
        (vz - vz2).abs() < 1e-6 * vz.abs(),
        "1 rank {vz}, 2 ranks {vz2}"
    );
    assert!((metric(&s1, "particle0_z") - metric(&s2, "particle0_z")).abs() < 1e-9);
    let csv = std::fs::read_to_string(d1.join("o/particles.csv")).unwrap();
    assert!(csv.lines().count() >= 3);
}

#[test]
fn coupling_case_checks() {
    let d = tmpdir("couplebad");
    let c = case(&d, "", false);
    let out = meniscus(&["run", &c, "--out", s(&d.join("o"))]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("needs a [coupling] section"),
        "{}",
        stderr(&out)
    );
    let c = case(&d, "fluid_density = 1000.0", true);
    let out = meniscus(&["run", &c, "--out", s(&d.join("o"))]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("particles.fluid_density"),
        "{}",
        stderr(&out)
    );
    assert!(!d.join("o").exists());
}
