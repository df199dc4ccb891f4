//! Resolved particles in a two-phase flow (the one coupled step), at test size:
//! - a sphere held across a flat water/air interface gets the buoyancy of its immersed
//!   cap (Archimedes) and the fluid stays at rest, at two resolutions;
//! - a sphere of half the water's density released above its equilibrium sinks to the
//!   Archimedes depth, and one released under water rises and floats there;
//! - a sphere settling through two stacked liquids reaches the single-fluid terminal
//!   velocity of each layer;
//! - hard cases stay stable: density ratio 1000 with a sphere of a tenth of the water's
//!   density, a sphere touching a wall at the interface, surface tension at the
//!   capillary step; no NaN, the liquid fraction bounded, the liquid volume conserved;
//! - 1 and 2 ranks agree.
//!
//! The cases are `cases/floating/*.toml` and `cases/crossing/*.toml`; the tests shorten
//! them or make the liquid more viscous (its heave then decays in a fraction of the run).
mod common;
use common::*;

const HYDROSTATIC: &str = "cases/floating/hydrostatic.toml";
const HALF: &str = "cases/floating/half_density.toml";
const RISING: &str = "cases/floating/rising.toml";

/// `g (rho_l V_l + rho_g (V - V_l))` of a sphere of radius `r` whose centre lies `d`
/// below the interface (the cap below it is `r + d` high).
fn archimedes(r: f64, d: f64, rho_l: f64, rho_g: f64) -> f64 {
    let a = r + d;
    let v = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let vl = std::f64::consts::PI * a * a * (3.0 * r - a) / 3.0;
    9.81 * (rho_l * vl + rho_g * (v - vl))
}

/// Asserts no NaN in the run's figures, the liquid fraction bounded to 1e-9 and the
/// liquid volume conserved to 1e-10 per step (by the transport, and in the fluid by the
/// liquid set inside the particles).
fn assert_sound(s: &serde_json::Value, what: &str) {
    let (lo, hi) = (metric(s, "alpha_min"), metric(s, "alpha_max"));
    assert!(
        lo >= -1e-9 && hi <= 1.0 + 1e-9,
        "{what}: alpha in [{lo}, {hi}]"
    );
    let dv = metric(s, "volume_change_per_step");
    assert!(dv <= 1e-10, "{what}: volume change per step {dv}");
    let di = metric(s, "immersion_volume_residual");
    assert!(di <= 1e-10, "{what}: liquid volume the immersion left {di}");
    for (k, v) in s["metrics"].as_object().unwrap() {
        assert!(
            v.as_f64().is_some_and(f64::is_finite),
            "{what}: metric {k} = {v}"
        );
    }
}

/// Goal: Archimedes for a sphere held across a flat interface that cuts a cell layer
/// (R = 2 mm, the interface 0.6 mm above the centre, water/air). Mesh: settling box
/// at 4 and 8 cells per diameter. The fluid force equals the weight of the displaced
/// fluid within 0.5 % (measured: 1e-13 at both), the fluid stays at rest (largest
/// velocity measured 2e-14 and 1e-12 m/s, round-off: the balanced forces hold the
/// discrete hydrostatic state exactly, inside the particle too).
#[test]
fn hydrostatic_sphere_at_an_interface_gets_the_buoyancy_of_its_cap() {
    let exact = archimedes(2e-3, 0.6e-3, 1000.0, 1.2);
    for h in ["0.001", "0.0005"] {
        let d = tmpdir(&format!("hydrostatic-{h}"));
        let s = run_case(&root().join(HYDROSTATIC), &format!("h={h}"), 1, &d);
        let f = metric(&s, "particle0_fluid_fz");
        assert!(
            (f - exact).abs() < 5e-3 * exact,
            "h = {h}: force {f} against {exact}"
        );
        let u = metric(&s, "max_velocity");
        assert!(u < 1e-9, "h = {h}: largest velocity {u} m/s");
        assert_sound(&s, "hydrostatic");
    }
}

/// Asserts the heave decayed: the largest excursion from the end position over the last
/// fifth of the run under 5 % of that over the first.
fn assert_heave_decays(s: &serde_json::Value) {
    let (first, last) = (
        metric(s, "heave_amplitude_first"),
        metric(s, "heave_amplitude_last"),
    );
    assert!(last < 0.05 * first, "heave {first} -> {last} m");
}

/// A more viscous copy of a floating case (viscosity `mu` [Pa s]: the heave decays
/// within the run), ending at `end` s.
fn viscous(case: &str, d: &std::path::Path, mu: &str, end: &str) -> std::path::PathBuf {
    edited(case, d, "case.toml", |t| {
        t.replace("viscosity = 1.0e-3", &format!("viscosity = {mu}"))
            .replace("end_time = 0.5", &format!("end_time = {end}"))
    })
}

/// Goal: floating without surface tension. A sphere of 500 kg/m³ released 0.25 R above
/// its equilibrium comes to rest at the Archimedes depth (half immersed) within 1 % of
/// its diameter (measured 0.21 %), its heave decaying (the largest excursion from the
/// end position over the last fifth of the run under 5 % of that over the first: 0.3 %
/// measured), the liquid outside it kept within 0.1 % (measured 0.03 %). Mesh: 8 cells
/// per diameter, 0.2 s.
#[test]
fn floating_sphere_comes_to_rest_at_the_archimedes_depth() {
    let d = tmpdir("floating");
    let case = viscous(HALF, &d, "5.0e-2", "0.2");
    let s = run_case(&case, "h=0.0005", 1, &d.join("out"));
    let e = metric(&s, "archimedes_depth_error");
    assert!(e < 0.01, "height off Archimedes by {e} diameters");
    assert_heave_decays(&s);
    // The liquid outside the particle (the transport keeps that with the liquid set
    // inside it to round-off; the sphere's void fraction moving over the cells does not).
    let v = metric(&s, "fluid_liquid_volume_drift");
    assert!(v < 1e-3, "liquid outside the particle drifted by {v}");
    assert_sound(&s, "floating");
}

/// Goal: a light sphere (rho_p / rho_l = 0.5) released under water rises to the surface
/// and floats at the Archimedes depth within 1 % of its diameter (measured 0.02 %; in
/// 0.02 Pa s it reaches the surface within 0.08 s, then heaves with a period of about
/// 0.1 s), its heave decaying as in the floating test (measured 0.1 %). Mesh: 8 cells
/// per diameter, 0.4 s.
#[test]
fn light_sphere_rises_to_the_surface_and_floats() {
    let d = tmpdir("rising");
    let case = viscous(RISING, &d, "2.0e-2", "0.4");
    let s = run_case(&case, "h=0.0005", 1, &d.join("out"));
    let e = metric(&s, "archimedes_depth_error");
    assert!(e < 0.01, "height off Archimedes by {e} diameters");
    assert_heave_decays(&s);
    assert_sound(&s, "rising");
}

/// An edit of a case file's text.
type Edit = Box<dyn Fn(String) -> String>;

/// Goal: the hard cases of a coupled two-phase step stay stable over 0.05 s at 8 cells
/// per diameter — density ratio 1000 (water/air) with a sphere of a tenth of the
/// water's density released under water (it shoots up at nine times its weight); a
/// half-dense sphere cut by the interface and touching a side wall; the half-dense
/// sphere with surface tension (water's 0.072 N/m, 90 degrees on the walls) and the
/// step at the capillary limit (Eq. 49) — no NaN, the liquid fraction within 1e-9 of
/// [0, 1], the liquid volume conserved to 1e-10 per step.
#[test]
fn hard_cases_stay_stable() {
    let d = tmpdir("hard");
    let short = |t: String| t.replace("end_time = 0.5", "end_time = 0.05");
    let cases: [(&str, &str, Edit); 3] = [
        (
            "a tenth of the water's density",
            RISING,
            Box::new(move |t| short(t).replace("density = 500.0", "density = 100.0")),
        ),
        (
            "touching a wall at the interface",
            HALF,
            Box::new(move |t| {
                short(t)
                    .replace(
                        "positions = [[0.006, 0.006, 0.0085]]",
                        "positions = [[0.002, 0.006, 0.0081]]",
                    )
                    .replace(
                        "[particles.output]",
                        "[[particles.wall]]\nname = \"side\"\nmaterial = \"light\"\nplane = { point = [0.0, 0.0, 0.0], normal = [1.0, 0.0, 0.0] }\n\n[particles.output]",
                    )
            }),
        ),
        (
            "surface tension at the capillary step",
            HALF,
            Box::new(move |t| {
                short(t).replace(
                    "initial = \"0.008 - z\"",
                    "initial = \"0.008 - z\"\nsurface_tension = 0.072",
                )
            }),
        ),
    ];
    for (k, (what, case, edit)) in cases.iter().enumerate() {
        let c = edited(case, &d, &format!("case{k}.toml"), edit);
        let s = run_case(&c, "h=0.0005", 1, &d.join(format!("out{k}")));
        assert_sound(&s, what);
        if what.contains("capillary") {
            assert!(
                s["metrics"]["dt_limited_by_capillary"]
                    .as_f64()
                    .unwrap_or(0.0)
                    > 0.0,
                "{what}: the capillary limit never set the step: {}",
                s["metrics"]
            );
        }
    }
}

/// Goal: a coupled two-phase run gives the same particle on 1 and 2 ranks to solver
/// tolerance (the half-dense sphere released above its equilibrium, 0.05 s): its
/// height and speed within 1e-6 relative, the fluid force within 1e-5.
#[test]
fn floating_sphere_one_and_two_ranks_agree() {
    let d = tmpdir("floating-ranks");
    let case = edited(HALF, &d, "case.toml", |t| {
        t.replace("end_time = 0.5", "end_time = 0.05")
    });
    let one = run_case(&case, "h=0.0005", 1, &d.join("one"));
    let two = run_case(&case, "h=0.0005", 2, &d.join("two"));
    for (k, tol) in [
        ("particle0_z", 1e-6),
        ("particle0_vz", 1e-6),
        ("particle0_fluid_fz", 1e-5),
    ] {
        let (a, b) = (metric(&one, k), metric(&two, k));
        assert!(
            (a - b).abs() <= tol * a.abs().max(1e-12),
            "{k}: 1 rank {a}, 2 ranks {b}"
        );
    }
    assert_eq!(two["ranks"], 2);
}

/// Particle 0's mean settling speed between heights `z1 > z2`: the distance over the
/// time it took (the crossing times interpolated in the run's particles.csv), so that
/// the step-to-step wobble of the velocity does not enter.
fn mean_speed(csv: &std::path::Path, z1: f64, z2: f64) -> f64 {
    let text = std::fs::read_to_string(csv).unwrap();
    let rows: Vec<(f64, f64)> = text
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            (f[0], f[4])
        })
        .collect();
    let at = |z: f64| {
        let k = rows
            .windows(2)
            .position(|w| w[0].1 >= z && w[1].1 < z)
            .unwrap_or_else(|| panic!("{}: never at z = {z}", csv.display()));
        let ((t0, z0), (t1, z1)) = (rows[k], rows[k + 1]);
        t0 + (t1 - t0) * (z0 - z) / (z0 - z1)
    };
    (z1 - z2) / (at(z2) - at(z1))
}

/// Goal: a sphere settling through two stacked liquids (density and viscosity both 2x
/// apart) reaches in each layer the terminal velocity of that liquid alone on the same
/// mesh within 3 % (measured: -0.1 % over z = 17..15 mm in the upper layer, -0.1 % over
/// 6..4 mm, 3 to 4 diameters below the interface, in the lower one; it enters the lower
/// liquid 25 % slow, dragging a tail of the upper one, and relaxes over 2 diameters),
/// and crosses the interface without a spike in the continuity error (after the
/// correction at most 10x the single-fluid runs' and below 1e-10).
#[test]
fn sphere_crossing_two_liquids_keeps_each_layers_terminal_velocity() {
    let d = tmpdir("crossing");
    let runs = ["two_layers", "upper_only", "lower_only"].map(|n| {
        let out = d.join(n);
        let case = root().join(format!("cases/crossing/{n}.toml"));
        let s = run_ok(&meniscus(&["run", s(&case), "--out", s(&out)]), &out);
        (out.join("particles.csv"), s)
    });
    let (two, upper, lower) = (&runs[0], &runs[1], &runs[2]);
    for (layer, single, (z1, z2)) in [
        ("upper", upper, (0.017, 0.015)),
        ("lower", lower, (0.006, 0.004)),
    ] {
        let (a, b) = (mean_speed(&two.0, z1, z2), mean_speed(&single.0, z1, z2));
        assert!(
            (a - b).abs() < 0.03 * b,
            "{layer} layer over z = {z1}..{z2}: {a} against {b} m/s"
        );
    }
    let c = metric(&two.1, "max_continuity_error");
    let c_ref =
        metric(&upper.1, "max_continuity_error").max(metric(&lower.1, "max_continuity_error"));
    assert!(
        c < 1e-10 && c < 10.0 * c_ref,
        "continuity {c} against {c_ref}"
    );
    assert_sound(&two.1, "two layers");
}

/// Goal: `meniscus check` of a coupled two-phase case checks every section as the run
/// would build it and prints them: the mesh and its patches, the flow, the free
/// surface, the particles, the time step.
#[test]
fn check_reports_every_section_of_a_coupled_two_phase_case() {
    let out = meniscus(&["check", HALF]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", stderr(&out));
    for needle in [
        "cells:     18432",
        "patch:     ",
        "incompressible flow",
        "free surface: liquid as [flow], gas rho 1.2",
        "particles: 1 (radius 2.000e-3",
        "material:  light",
        "time:      first dt",
    ] {
        assert!(text.contains(needle), "`{needle}` not in:\n{text}");
    }
    // A bad particle value is caught by check too, naming the key.
    let d = tmpdir("check-coupled");
    let bad = edited(HALF, &d, "bad.toml", |t| {
        t.replace("radius = 0.002", "radius = -0.002")
    });
    let out = meniscus(&["check", s(&bad)]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("radius"), "{}", stderr(&out));
}

/// Goal: a coupled two-phase run whose correction solve fails stops with exit 1 naming
/// the stage, keeps the fields and particle frames written so far (the last good state),
/// and writes no summary.
#[test]
fn coupled_two_phase_failure_keeps_the_last_good_output() {
    let d = tmpdir("coupled-failure");
    let case = edited(HYDROSTATIC, &d, "case.toml", |t| {
        t.replace("[particles.output]\nxdmf = false", "[particles.output]")
    });
    let out_dir = d.join("out");
    let out = meniscus(&[
        "run",
        s(&case),
        "--param",
        "h=0.001",
        "--out",
        s(&out_dir),
        "--",
        "-phi_r_ksp_max_it",
        "1",
        "-phi_r_pc_type",
        "none",
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("coupling velocity correction"), "{err}");
    for f in [
        "fields.xdmf",
        "fields.h5",
        "particles.csv",
        "particles.xdmf",
    ] {
        assert!(out_dir.join(f).is_file(), "{f} not kept");
    }
    assert!(
        !out_dir.join("summary.json").exists(),
        "a summary was written"
    );
}
