//! Capillarity at walls and particles (issue 27): the meniscus at a vertical plate against
//! the exact plate solution of `meniscus_plate_fibre.csv`; spheres with a contact angle
//! at an interface, without gravity (`float_bo0_limits.csv`) and with it
//! (`float_sphere_equilibrium.csv`), a floating pair's attraction, the hard cases.

mod common;
use common::*;

use meniscus::observe::plate::{plate_profile, plate_profile_mean};

const PLATE: &str = "cases/capillary/plate.toml";

/// The rows of `meniscus_plate_fibre.csv` of `kind`: (theta [deg], x, h or z) in
/// capillary lengths.
fn plate_rows(kind: &str) -> Vec<(f64, f64, f64)> {
    let path = root().join("../shared/reference/meniscus_plate_fibre.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    text.lines()
        .filter(|l| l.starts_with(kind))
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            let num = |i: usize| c[i].trim().parse::<f64>().unwrap_or(0.0);
            (num(1), num(2), num(4))
        })
        .collect()
}

/// Goal: the exact plate meniscus as implemented (its height and its profile) is the
/// reference table's to its printed digits.
#[test]
fn the_plate_profile_matches_the_reference_table() {
    let heights = plate_rows("plate_height");
    assert!(heights.len() >= 7);
    for (theta, _, h) in heights {
        let got = plate_profile(theta.to_radians(), 0.0);
        assert!(
            (got - h).abs() <= 1e-7,
            "theta {theta}: h {got} against {h}"
        );
    }
    let profile = plate_rows("plate_profile");
    assert!(profile.len() >= 16);
    for (theta, x, z) in profile {
        let got = plate_profile(theta.to_radians(), x);
        assert!(
            (got - z).abs() <= 1e-6 * z.max(1e-2),
            "theta {theta}, x {x}: z {got} against {z}"
        );
    }
    // Above 90 degrees the meniscus is the depression of the supplementary angle.
    let (a, b) = (
        plate_profile(120f64.to_radians(), 0.3),
        plate_profile(60f64.to_radians(), 0.3),
    );
    assert!((a + b).abs() <= 1e-6 && b > 0.0, "{a} against {b}");
    // The mean over a layer lies between the profile's ends.
    let sixty = 60f64.to_radians();
    let m = plate_profile_mean(sixty, 0.0, 0.5);
    assert!(m < plate_profile(sixty, 0.0) && m > plate_profile(sixty, 0.5));
}

/// Goal: the pool's meniscus at a plate of 60 degrees (8 cells per capillary length)
/// rises to the exact plate solution's mean over the cell layer on the plate within 3 %,
/// at rest, with the liquid's volume kept.
#[test]
fn a_plate_meniscus_rises_to_the_exact_height() {
    let d = tmpdir("capillary_plate");
    let s = run_case(&root().join(PLATE), "N=8", 1, &d.join("out"));
    let e = metric(&s, "meniscus_height_error");
    assert!(
        e <= 0.03,
        "rise {} against {} (error {e})",
        metric(&s, "meniscus_height"),
        metric(&s, "meniscus_height_exact")
    );
    assert_eq!(metric(&s, "meniscus_pass"), 1.0);
    let change = metric(&s, "meniscus_height_change");
    assert!(change <= 0.01, "still moving: {change}");
    assert!(metric(&s, "volume_drift") <= 1e-10);
    assert!(std::fs::read_to_string(d.join("out/meniscus.csv"))
        .unwrap()
        .contains("t,z_plate,z_far,rise"));
}

/// Goal: `[free_surface.meniscus]` without what it needs is refused naming the key.
#[test]
fn bad_meniscus_input_names_the_key() {
    let d = tmpdir("capillary_plate_bad");
    assert_refused(
        PLATE,
        &d,
        &[
            (
                "a plate that is no patch",
                |t| t.replace("plate = \"plate\"", "plate = \"wall\""),
                "free_surface.meniscus.plate",
            ),
            (
                "a plate without a static angle",
                |t| t.replace("contact_angle = 60.0", "contact_angle = \"pinned\""),
                "free_surface.meniscus.plate",
            ),
            (
                "no gravity",
                |t| t.replace("gravity = [0.0, -1.0101010101010102, 0.0]", ""),
                "free_surface.meniscus",
            ),
            (
                "a tolerance of 0",
                |t| t.replace("tolerance = 0.03", "tolerance = 0.0"),
                "free_surface.meniscus.tolerance",
            ),
        ],
    );
}

const FIBRE: &str = "cases/capillary/fibre.toml";

/// Goal: the pool's meniscus on a vertical fibre (a fixed cylinder of radius l_c, 4
/// cells per radius, 30 degrees, Model B extended as a distance with the ghost heights)
/// rises to the exact axisymmetric meniscus's mean over the ring of cells beside the
/// fibre within 3 %, nearly at rest, with the fluid's liquid volume kept by the
/// extension; a quick variant of `validate capillary --only fibre` (the pool 4 l_c wide
/// instead of 6, to t = 40 instead of 60).
#[test]
fn a_fibre_meniscus_rises_to_the_exact_height() {
    let d = tmpdir("capillary_fibre");
    let case = edited(FIBRE, &d, "fibre.toml", |t| {
        t.replace("L = 6,", "L = 4,")
            .replace("far = 4.0", "far = 3.0")
            .replace("end_time = 60.0", "end_time = 40.0")
    });
    let s = run_case(&case, "N=4", 1, &d.join("out"));
    let e = metric(&s, "fibre_meniscus_rise_error");
    assert!(
        e <= 0.03,
        "rise {} against {} (error {e})",
        metric(&s, "fibre_meniscus_rise"),
        metric(&s, "fibre_meniscus_rise_exact")
    );
    assert_eq!(metric(&s, "fibre_meniscus_pass"), 1.0);
    let change = metric(&s, "fibre_meniscus_rise_change");
    assert!(change <= 0.01, "still moving: {change}");
    assert!(metric(&s, "wetting_volume_error") <= 1e-12);
    assert!(std::fs::read_to_string(d.join("out/fibre_meniscus.csv"))
        .unwrap()
        .contains("t,z_ring,z_far,rise"));
}

/// Goal: `[[coupling.fixed]]` and `[free_surface.fibre_meniscus]` without what they need
/// are refused naming the key.
#[test]
fn bad_fibre_input_names_the_key() {
    let d = tmpdir("capillary_fibre_bad");
    assert_refused(
        FIBRE,
        &d,
        &[
            (
                "a fibre of no radius",
                |t| t.replace("radius = 1.0\nmaterial", "radius = 0.0\nmaterial"),
                "coupling.fixed[0].radius",
            ),
            (
                "a fibre of an unknown material",
                |t| t.replace("material = \"fibre\"", "material = \"glass\""),
                "coupling.fixed[0].material",
            ),
            (
                "a fibre without an axis",
                |t| t.replace("axis = [0.0, 0.0, 1.0]", "axis = [0.0, 0.0, 0.0]"),
                "coupling.fixed[0].axis",
            ),
            (
                "a fibre across gravity",
                |t| t.replace("axis = [0.0, 0.0, 1.0]", "axis = [1.0, 0.0, 0.0]"),
                "free_surface.fibre_meniscus.body",
            ),
            (
                "a meniscus on no fibre",
                |t| t.replace("far = 4.0", "far = 4.0\nbody = 3"),
                "free_surface.fibre_meniscus.body",
            ),
            (
                "a far level inside the fibre",
                |t| t.replace("far = 4.0", "far = 0.5"),
                "free_surface.fibre_meniscus.far",
            ),
            (
                "a shape not known",
                |t| t.replace("shape = \"cylinder\"", "shape = \"cone\""),
                "unknown variant `cone`, expected `cylinder`",
            ),
        ],
    );
}

const FREE_SPHERE: &str = "cases/capillary/free_sphere.toml";

/// The free sphere's case until `end`, its angle `theta`, released with its equator on
/// the interface, with `extra` lines added to `[coupling.capillary]`.
fn free_sphere(
    d: &std::path::Path,
    name: &str,
    theta: f64,
    end: f64,
    extra: &str,
) -> std::path::PathBuf {
    edited(FREE_SPHERE, d, name, |t| {
        t.replace(
            "contact_angle = 60.0",
            &format!("contact_angle = {theta:.1}"),
        )
        .replace("end_time = 16.0", &format!("end_time = {end}"))
        .replace("model = \"b\"", &format!("model = \"b\"\n{extra}"))
    })
}

/// Goal: a sphere released with its equator on a flat interface (Bond 1e-3) is pulled
/// into the liquid at 60 degrees and out of it at 120 degrees by the capillary force of
/// the extended interface, while the extension keeps the fluid's liquid volume to
/// round-off and converges every step.
#[test]
fn a_wetted_sphere_is_pulled_in_and_an_unwetted_one_pushed_out() {
    let d = tmpdir("capillary_free_sphere");
    for (theta, sign) in [(60.0, -1.0), (120.0, 1.0)] {
        let case = free_sphere(&d, &format!("t{theta}.toml"), theta, 3.0, "");
        let out = d.join(format!("o{theta}"));
        let s = run_case(&case, "N=4", 1, &out);
        // Started on the waterline; -R cos(theta) = -/+ 0.5 R is the equilibrium.
        let moved = metric(&s, "particle0_height_above_waterline");
        assert!(sign * moved > 0.1, "theta {theta}: moved {moved}");
        assert!(metric(&s, "wetting_volume_error") <= 1e-12);
        assert_eq!(metric(&s, "wetting_unconverged_steps"), 0.0);
        assert!(metric(&s, "wetting_mean_iterations") >= 2.0);
        // The torque of an axisymmetric load vanishes.
        for axis in ["x", "y", "z"] {
            let t = metric(&s, &format!("capillary_torque_{axis}")).abs();
            assert!(t <= 1e-9, "theta {theta}: torque {axis} {t}");
        }
    }
}

/// Goal: with the contact-line force (CCF, Eqs. 40–41) in place of the virtual
/// interface's, a free sphere at vanishing Bond number released 0.2 R above its
/// equilibrium comes to rest at -R cos(theta) within the table's 0.05 R at 60 degrees
/// and 4 cells per radius (measured 0.0004 R; with the discrete interface normal as
/// Eq. 41's n_c instead of Eq. 21's n_e, 0.042 R at 6 cells per radius).
#[test]
fn the_contact_line_force_floats_a_free_sphere_at_its_angle() {
    let d = tmpdir("capillary_ccf");
    let case = edited(FREE_SPHERE, &d, "ccf.toml", |t| {
        t.replace("model = \"b\"", "model = \"b\"\nforce = \"ccf\"")
    });
    let s = run_case(&case, "N=4", 1, &d.join("o"));
    let err = metric(&s, "contact_angle_height_error");
    assert!(err <= 0.05, "CCF: {err} R from -R cos(theta)");
    assert!(metric(&s, "wetting_volume_error") <= 1e-12);
}

/// Goal: `[coupling.capillary]` and the materials' contact angles without what they need,
/// or out of range, are refused naming the key.
#[test]
fn bad_capillary_input_names_the_key() {
    let d = tmpdir("capillary_free_sphere_bad");
    assert_refused(
        FREE_SPHERE,
        &d,
        &[
            (
                "a contact angle without [coupling.capillary]",
                |t| t.replace("[coupling.capillary]\nmodel = \"b\"", ""),
                "particles.material[0].contact_angle",
            ),
            (
                "a contact angle of 180 degrees",
                |t| t.replace("contact_angle = 60.0", "contact_angle = 180.0"),
                "particles.material[0].contact_angle",
            ),
            (
                "no surface tension",
                |t| t.replace("surface_tension = 1.0", ""),
                "coupling.capillary",
            ),
            (
                "an unknown model",
                |t| t.replace("model = \"b\"", "model = \"c\""),
                "model",
            ),
            (
                "a tolerance of 0",
                |t| t.replace("model = \"b\"", "model = \"b\"\ntolerance = 0.0"),
                "coupling.capillary.tolerance",
            ),
        ],
    );
}

/// Goal: the extension is the same on one and two ranks (Jacobi pseudo-time steps):
/// the free sphere's height and capillary force after one capillary time agree to the
/// solvers' tolerance.
#[test]
fn free_sphere_one_and_two_ranks_agree() {
    let d = tmpdir("capillary_free_sphere_ranks");
    let case = free_sphere(&d, "t60.toml", 60.0, 1.0, "");
    let one = run_case(&case, "N=4", 1, &d.join("o1"));
    let two = run_case(&case, "N=4", 2, &d.join("o2"));
    for (key, scale) in [
        ("particle0_height_above_waterline", 1.0),
        ("capillary_force_z", 2.0 * std::f64::consts::PI),
    ] {
        let (a, b) = (metric(&one, key), metric(&two, key));
        assert!(
            (a - b).abs() <= 1e-6 * scale,
            "{key}: {a} on 1 rank, {b} on 2"
        );
    }
    assert_eq!(
        metric(&one, "wetting_mean_iterations"),
        metric(&two, "wetting_mean_iterations")
    );
}

/// Goal: the fibre's meniscus (the distance extension, the level set, the ghost heights
/// of a cylinder) is the same on one and two ranks: its rise after 3 time units agrees
/// to the solvers' tolerance (measured 2.6e-9 l_c; the pseudo-time iteration counts may
/// differ by one where the change crosses the tolerance).
#[test]
fn fibre_one_and_two_ranks_agree() {
    let d = tmpdir("capillary_fibre_ranks");
    let case = edited(FIBRE, &d, "fibre.toml", |t| {
        t.replace("L = 6,", "L = 4,")
            .replace("far = 4.0", "far = 3.0")
            .replace("end_time = 60.0", "end_time = 3.0")
    });
    let one = run_case(&case, "N=4", 1, &d.join("o1"));
    let two = run_case(&case, "N=4", 2, &d.join("o2"));
    let (a, b) = (
        metric(&one, "fibre_meniscus_rise"),
        metric(&two, "fibre_meniscus_rise"),
    );
    assert!(a > 0.1, "the meniscus rises: {a}");
    assert!((a - b).abs() <= 1e-7, "rise {a} on 1 rank, {b} on 2");
    assert_eq!(metric(&one, "steps"), metric(&two, "steps"));
}

/// Goal: with the contact angle on, the hard cases stay sound at 4 cells per radius: a
/// sphere pulled out of the liquid completely (prescribed, 1 R per capillary time), one
/// entering it from the gas at speed (Weber number 1, 120 degrees), two spheres touching
/// at the interface, a gas 1000 times lighter than the liquid, a sphere a tenth of the
/// liquid's density. Each: every figure finite, the liquid fraction in [0, 1] to 1e-9, the
/// liquid volume kept to 1e-10 per step by the transport and to 1e-12 by the extension,
/// which converges every step (1e-6), but for the touching pair: the cells between the
/// two spheres feed each other's extension, which then needs 128 pseudo-steps on average
/// and stops at 200 in 30 of 209 steps with a largest last change of 9e-5 (measured; it
/// is held below 1e-4 here).
#[test]
fn hard_cases_with_a_contact_angle_stay_stable() {
    let d = tmpdir("capillary_hard");
    let cases: [(&str, Edit); 5] = [
        ("pulled out of the liquid", |t| {
            t.replace("H = 5,", "H = 6,").replace(
                "positions = [[2.0, 2.0, 2.23]]",
                "positions = [[2.0, 2.0, 2.3]]\nvelocities = [[0.0, 0.0, 1.0]]\nprescribed = true",
            )
        }),
        ("entering at speed", |t| {
            t.replace("contact_angle = 60.0", "contact_angle = 120.0")
                .replace(
                    "positions = [[2.0, 2.0, 2.23]]",
                    "positions = [[2.0, 2.0, 3.7]]\nvelocities = [[0.0, 0.0, -1.0]]",
                )
                .replace("density = 1.0\nyoungs", "density = 2.0\nyoungs")
        }),
        ("two touching at the interface", |t| {
            t.replace("L = 4,", "L = 6,").replace(
                "positions = [[2.0, 2.0, 2.23]]",
                "positions = [[2.0, 3.0, 2.53], [4.0, 3.0, 2.53]]",
            )
        }),
        ("density ratio 1000", |t| {
            t.replace("density = 0.01", "density = 0.001")
                .replace("viscosity = 0.0005", "viscosity = 0.00005")
        }),
        ("a tenth of the liquid's density", |t| {
            t.replace("density = 1.0\nyoungs", "density = 0.1\nyoungs")
        }),
    ];
    for (k, (what, edit)) in cases.iter().enumerate() {
        let c = edited(FREE_SPHERE, &d, &format!("case{k}.toml"), |t| {
            edit(t.replace("end_time = 16.0", "end_time = 2.0"))
        });
        let base = std::fs::read_to_string(root().join(FREE_SPHERE)).unwrap();
        assert_ne!(edit(base.clone()), base, "{what}: the edit changed nothing");
        let s = run_case(&c, "N=4", 1, &d.join(format!("out{k}")));
        let (lo, hi) = (metric(&s, "alpha_min"), metric(&s, "alpha_max"));
        assert!(
            lo >= -1e-9 && hi <= 1.0 + 1e-9,
            "{what}: alpha in [{lo}, {hi}]"
        );
        let dv = metric(&s, "volume_change_per_step");
        assert!(dv <= 1e-10, "{what}: volume change per step {dv}");
        let dw = metric(&s, "wetting_volume_error");
        assert!(
            dw <= 1e-12,
            "{what}: the extension changed the liquid by {dw}"
        );
        if what.starts_with("two") {
            let left = metric(&s, "wetting_unconverged_change");
            assert!(left <= 1e-4, "{what}: the extension stopped {left} short");
        } else {
            assert_eq!(metric(&s, "wetting_unconverged_steps"), 0.0, "{what}");
        }
        for (key, v) in s["metrics"].as_object().unwrap() {
            assert!(
                v.as_f64().is_some_and(f64::is_finite),
                "{what}: metric {key} = {v}"
            );
        }
    }
}

/// Goal: a sphere whose cells neither hold nor border the interface (1.8 R below it)
/// makes no extension and gets no capillary force at any step.
#[test]
fn a_sphere_away_from_the_interface_makes_no_extension() {
    let d = tmpdir("capillary_away");
    let case = edited(FREE_SPHERE, &d, "away.toml", |t| {
        t.replace("initial = \"2.53 - z\"", "initial = \"4.8 - z\"")
            .replace("[2.0, 2.0, 2.23]", "[2.0, 2.0, 2.0]")
            .replace("end_time = 16.0", "end_time = 0.3")
    });
    let s = run_case(&case, "N=4", 1, &d.join("o"));
    assert_eq!(metric(&s, "wetting_extensions"), 0.0);
    assert!(metric(&s, "wetting_skipped_steps") >= 10.0);
    assert_eq!(metric(&s, "capillary_force_z"), 0.0);
}

const FLOAT_GRAVITY: &str = "cases/capillary/float_gravity.toml";

/// `float_sphere_equilibrium.csv`'s primary equilibrium height z_s / R at Bond 0.5 for
/// density ratio `d` and angle `theta`.
fn gravity_equilibrium(d: f64, theta: f64) -> f64 {
    let num = |r: &Row, n: &str| r[n].parse::<f64>().ok();
    reference_rows("float_sphere_equilibrium.csv")
        .iter()
        .find(|r| {
            r["B"] == "0.5"
                && num(r, "D") == Some(d)
                && num(r, "theta_deg") == Some(theta)
                && r["root"] == "primary"
        })
        .and_then(|r| num(r, "zs_over_R"))
        .unwrap_or_else(|| panic!("no primary row for B 0.5, D {d}, {theta} deg"))
}

/// A reference table's data row, by column name.
type Row = std::collections::HashMap<String, String>;

/// The data rows of `../shared/reference/{file}`.
fn reference_rows(file: &str) -> Vec<Row> {
    let path = root().join("../shared/reference").join(file);
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            let cells = l.split(',').map(|c| c.trim().to_string());
            header
                .iter()
                .map(|h| h.trim().to_string())
                .zip(cells)
                .collect()
        })
        .collect()
}

/// Goal: the far-field fit of the floating observer returns a flat interface's level
/// to 1e-6, with no meniscus amplitude, when the sphere (neutral, its top 0.4 R below
/// the interface) does not bend it (measured: 1.4e-12).
#[test]
fn the_far_field_level_of_a_flat_interface_is_its_height() {
    let d = tmpdir("capillary_far_field");
    let case = edited(FLOAT_GRAVITY, &d, "flat.toml", |t| {
        t.replace("density = 2.0", "density = 1.0")
            .replace("[3.0, 3.0, 2.53]", "[3.0, 3.0, 1.1]")
            .replace("end_time = 16.0", "end_time = 0.05")
    });
    let s = run_case(&case, "N=4", 1, &d.join("o"));
    let level = metric(&s, "far_field_level");
    assert!((level - 2.53).abs() < 1e-6, "far-field level {level}");
    let a = metric(&s, "far_field_amplitude");
    assert!(a.abs() < 1e-6, "amplitude {a}");
}

/// Goal: with gravity (Bond 0.5) a sphere twice the liquid's density floats at 90
/// degrees with its centre within 0.05 R of float_sphere_equilibrium.csv's height
/// (-0.693 R) above the fitted far-field level plus the images' shift (the level an
/// isolated sphere would see), at rest; one of four times the liquid's density, for
/// which the table has no equilibrium, sinks (its top ends below the level). 4 cells
/// per radius (from the fitted level alone it sat 0.042 R deep; at 6, 0.012 R high).
#[test]
fn a_heavy_sphere_floats_with_gravity_and_a_heavier_one_sinks() {
    let d = tmpdir("capillary_float_gravity");
    let case = edited(FLOAT_GRAVITY, &d, "d2.toml", |t| t);
    let s = run_case(&case, "N=4", 1, &d.join("d2"));
    let got = metric(&s, "particle0_height_above_far_field") - metric(&s, "far_field_image_shift");
    let expected = gravity_equilibrium(2.0, 90.0);
    assert!(
        (got - expected).abs() <= 0.05,
        "centre {got} R against {expected} R"
    );
    assert!(metric(&s, "heave_amplitude_last") <= 0.05);
    assert!(metric(&s, "wetting_volume_error") <= 1e-12);
    let case = edited(FLOAT_GRAVITY, &d, "d4.toml", |t| {
        t.replace("density = 2.0", "density = 4.0")
            .replace("end_time = 16.0", "end_time = 6.0")
    });
    let s = run_case(&case, "N=4", 1, &d.join("d4"));
    let top = metric(&s, "particle0_height_above_far_field") + 1.0;
    assert!(
        top < 0.0,
        "the top of the sphere of density 4 is {top} R above the level"
    );
}

/// Goal: two heavy spheres floating 2.5 R apart (Bond 0.5, density 2, 90 degrees,
/// moving along z only) each feel a lateral load towards the other, equal and opposite
/// to 1e-6 by symmetry, its capillary part pulling the same way.
#[test]
fn two_floating_spheres_attract() {
    let d = tmpdir("capillary_pair");
    let case = edited("cases/capillary/float_pair.toml", &d, "pair.toml", |t| {
        t.replace("end_time = 16.0", "end_time = 8.0")
    });
    let s = run_case(&case, "N=4", 1, &d.join("o"));
    let (f0, f1) = (
        metric(&s, "particle0_fluid_fx"),
        metric(&s, "particle1_fluid_fx"),
    );
    assert!(f0 > 0.0 && f1 < 0.0, "loads {f0}, {f1}");
    assert!((f0 + f1).abs() <= 1e-6 * f0, "loads {f0}, {f1}");
    let c0 = metric(&s, "particle0_capillary_fx");
    assert!(c0 > 0.0, "capillary part {c0}");
}

/// `float_fixed_sphere_force.csv` at Bond 0.1 and `theta` degrees, interpolated linearly
/// at the centre height `z` [R]: (F_cap, F_press) over 2 pi sigma R.
fn held_forces(theta: f64, z: f64) -> (f64, f64) {
    let num = |r: &Row, n: &str| r[n].parse::<f64>().unwrap();
    let table = reference_rows("float_fixed_sphere_force.csv");
    let mut rows: Vec<&Row> = table
        .iter()
        .filter(|r| r["B"] == "0.1" && num(r, "theta_deg") == theta)
        .collect();
    rows.sort_by(|a, b| num(a, "zs_over_R").total_cmp(&num(b, "zs_over_R")));
    let at = |column: &str| {
        let series: Vec<(f64, f64)> = rows
            .iter()
            .map(|r| (num(r, "zs_over_R"), num(r, column)))
            .collect();
        meniscus::io::reference::interpolate(&series, z)
            .unwrap_or_else(|| panic!("height {z} outside the table at {theta} deg"))
    };
    (at("Fcap_over_2pi_sigma_R"), at("Fpress_over_2pi_sigma_R"))
}

/// Goal: a sphere held 0.43 R above a flat interface at Bond 0.1 and 90 degrees (4
/// cells per radius, in a box 7 x 7 x 5 R, a third of the case's cells) raises a
/// meniscus that pulls it down: its capillary force and its pressure force (the fluid
/// load less that) within 0.05 x 2 pi sigma R of `float_fixed_sphere_force.csv` at its
/// height above the far-field level (less the box's image shift), the capillary torque
/// zero by symmetry, the load at rest (measured: -0.176 against -0.221, -0.0004 against
/// 0.0068, torque 3e-13; the case's 10 x 10 x 6 R box: -0.159 against -0.199).
#[test]
fn a_held_sphere_feels_the_young_laplace_forces() {
    let d = tmpdir("capillary_held");
    let case = edited("cases/capillary/held_sphere.toml", &d, "held.toml", |t| {
        t.replace("L = 10, H = 6,", "L = 7, H = 5,")
            .replace("initial = \"3.03 - z\"", "initial = \"2.53 - z\"")
            .replace("[[5.0, 5.0, 3.46]]", "[[3.5, 3.5, 2.96]]")
    });
    let s = run_case(&case, "N=4", 1, &d.join("o"));
    let two_pi = 2.0 * std::f64::consts::PI;
    let z = metric(&s, "particle0_height_above_far_field") - metric(&s, "far_field_image_shift");
    let (cap, press) = held_forces(90.0, z);
    let got_cap = metric(&s, "particle0_capillary_fz") / two_pi;
    let got_press = metric(&s, "particle0_fluid_fz") / two_pi - got_cap;
    assert!(got_cap < 0.0, "capillary force {got_cap}");
    assert!(
        (got_cap - cap).abs() <= 0.05,
        "capillary force {got_cap} against {cap} at {z} R"
    );
    assert!(
        (got_press - press).abs() <= 0.05,
        "pressure force {got_press} against {press} at {z} R"
    );
    for a in ["x", "y", "z"] {
        let t = metric(&s, &format!("capillary_torque_{a}")) / two_pi;
        assert!(t.abs() <= 1e-10, "capillary torque {a}: {t}");
    }
    assert!(metric(&s, "fluid_force_change_last") / two_pi <= 0.01);
    assert!(metric(&s, "wetting_volume_error") <= 1e-12);
}
