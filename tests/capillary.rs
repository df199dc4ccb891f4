//! Capillarity at walls and particles (issue 27): the meniscus at a vertical plate against
//! the exact plate solution of `meniscus_plate_fibre.csv`.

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
