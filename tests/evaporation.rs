//! Evaporation in the constant-flux mode (issue 26, in part), at test size, against the
//! exact laws of `evap_constant_flux.csv` (cases/evaporation/; the ladders are
//! `meniscus study cases/evaporation/film.toml` and `sphere.toml`):
//! - a planar film loses volume at the prescribed rate and its gas leaves at
//!   mdot''(1/rho_g - 1/rho_l), both to round-off (the 1D problem is exact), the liquid
//!   at rest;
//! - a sphere at 8 cells per radius loses volume within 0.5 % of R(t) = R0 - mdot'' t/rho_l,
//!   its gas flux within 2 %;
//! - liquid lost equals vapour produced to 1e-10 per step; alpha bounded;
//! - hard cases: density ratio 1000, a drop evaporating to nothing, the step limit
//!   binding; 1 and 2 ranks agree;
//! - a case without evaporation builds none of it; bad input names the key.
mod common;
use common::*;

const FILM: &str = "cases/evaporation/film.toml";
const SPHERE: &str = "cases/evaporation/sphere.toml";

fn assert_conservative(s: &serde_json::Value) {
    let b = metric(s, "evaporation_mass_balance_error");
    assert!(b <= 1e-10, "liquid lost vs vapour produced: {b}");
    let (lo, hi) = (metric(s, "alpha_min"), metric(s, "alpha_max"));
    assert!(lo >= -1e-9 && hi <= 1.0 + 1e-9, "alpha in [{lo}, {hi}]");
    let drift = metric(s, "volume_drift");
    assert!(
        drift <= 1e-10,
        "volume drift beyond what evaporated: {drift}"
    );
}

/// Goal: the film recedes at exactly mdot''/rho_l and the gas above it leaves at exactly
/// mdot''(1/rho_g - 1/rho_l) (the face velocities; the discrete 1D problem has the exact
/// solution), the liquid stays at rest.
#[test]
fn a_film_evaporates_at_the_prescribed_rate() {
    let d = tmpdir("evap_film");
    let s = run_case(&root().join(FILM), "N=20", 1, &d.join("out"));
    assert_conservative(&s);
    let e = metric(&s, "evaporated_volume_error");
    assert!(e <= 1e-6, "film volume lost vs exact: {e}");
    let u = metric(&s, "gas_velocity_error");
    assert!(u <= 1e-6, "gas velocity vs exact: {u}");
    assert_eq!(metric(&s, "evaporation_pass"), 1.0);
    assert_eq!(metric(&s, "evaporation_shortfall"), 0.0);
    // 0.05 kg/m2/s over the 0.1 x 0.05 m cross-section for 4 s.
    let m = metric(&s, "evaporated_mass");
    assert!(
        (m - 0.05 * 0.005 * 4.0).abs() <= 1e-9,
        "evaporated mass {m}"
    );
}

/// Goal: a sphere (octant, 8 cells per radius) loses volume within 0.5 % of the exact
/// law and sends out the exact gas flux within 2 %, with mass conserved; 2 ranks give the
/// same result to solver tolerance.
#[test]
fn a_sphere_evaporates_at_the_prescribed_rate_on_one_and_two_ranks() {
    let d = tmpdir("evap_sphere");
    let one = run_case(&root().join(SPHERE), "N=20", 1, &d.join("one"));
    assert_conservative(&one);
    let e = metric(&one, "evaporated_volume_error");
    assert!(e <= 0.005, "sphere volume lost vs exact: {e}");
    let q = metric(&one, "gas_flux_error");
    assert!(q <= 0.02, "gas flux vs exact: {q}");
    assert_eq!(metric(&one, "evaporation_pass"), 1.0);
    let two = run_case(&root().join(SPHERE), "N=20", 2, &d.join("two"));
    for k in ["evaporated_mass", "interface_area"] {
        let (a, b) = (metric(&one, k), metric(&two, k));
        assert!(
            (a - b).abs() <= 1e-7 * a.abs(),
            "{k}: 1 rank {a}, 2 ranks {b}"
        );
    }
}

/// Goal: a small drop (1.5 cells per radius) with a strong flux evaporates to nothing:
/// no NaN, alpha bounded, the evaporated mass 99.9 % of the initial liquid mass by
/// t = 10 (the exact drop is gone at t = 3; a drop smaller than a cell keeps an area that
/// shrinks with its volume, so its last traces fade exponentially); the step limit of the
/// effect binds and is counted.
#[test]
fn a_drop_evaporates_to_nothing_without_nan() {
    let d = tmpdir("evap_vanish");
    let case = edited(SPHERE, &d, "vanish.toml", |t| {
        t.replace(
            "initial = \"0.4 - sqrt(x^2 + y^2 + z^2)\"",
            "initial = \"0.15 - sqrt(x^2 + y^2 + z^2)\"",
        )
        .replace("mass_flux = 0.05", "mass_flux = 0.5")
        .replace("size = 0.4", "size = 0.15")
        .replace("end_time = 4.0", "end_time = 10.0\nwrite_interval = 2.0")
    });
    let s = run_case(&case, "N=10", 1, &d.join("out"));
    assert_conservative(&s);
    let v0 = metric(&s, "liquid_volume");
    let m = metric(&s, "evaporated_mass");
    assert!(
        m <= 10.0 * v0 * (1.0 + 1e-12) && m >= 0.999 * 10.0 * v0,
        "evaporated {m} of {}",
        10.0 * v0
    );
    assert!(metric(&s, "dt_limited_by_evaporation") > 0.0);
}

/// Goal: at density ratio 1000 (water and air) the film still loses exactly the
/// evaporated volume and the gas leaves at the exact speed.
#[test]
fn a_film_at_density_ratio_1000_stays_exact() {
    let d = tmpdir("evap_film_1000");
    let case = edited(FILM, &d, "film1000.toml", |t| {
        t.replace("density = 10.0", "density = 1000.0")
            .replace("mass_flux = 0.05", "mass_flux = 5.0")
    });
    let s = run_case(&case, "N=20", 1, &d.join("out"));
    assert_conservative(&s);
    for k in ["evaporated_volume_error", "gas_velocity_error"] {
        let e = metric(&s, k);
        assert!(e <= 1e-6, "{k}: {e}");
    }
}

/// Goal: a case without `[evaporation]` builds none of it (no effect, no metric).
#[test]
fn without_evaporation_nothing_of_it_runs() {
    let d = tmpdir("evap_off");
    let case = edited(FILM, &d, "off.toml", |t| {
        let start = t.find("[evaporation]").unwrap();
        let end = t.find("[time]").unwrap();
        format!("{}{}", &t[..start], &t[end..])
    });
    let s = run_case(&case, "N=10", 1, &d.join("out"));
    let effects = s["effects"].to_string();
    assert!(!effects.contains("evaporation"), "effects {effects}");
    assert!(s["metrics"].get("evaporated_mass").is_none());
}

/// Goal: evaporation without a two-phase flow, without an open boundary, or with values
/// out of range is refused naming the key (or the mesh), writing nothing.
#[test]
fn bad_evaporation_input_names_the_key() {
    let d = tmpdir("evap_bad");
    let cases: [(&str, Edit, &str); 4] = [
        (
            "no free surface",
            |t| {
                let start = t.find("[free_surface]").unwrap();
                let end = t.find("[evaporation]").unwrap();
                format!("{}{}", &t[..start], &t[end..])
            },
            "evaporation: evaporation needs a two-phase flow",
        ),
        (
            "negative flux",
            |t| t.replace("mass_flux = 0.05", "mass_flux = -0.05"),
            "evaporation.mass_flux",
        ),
        (
            "closed box",
            |t| {
                t.replace(
                    "top = { type = \"outlet\", pressure = 0.0 }",
                    "top = { type = \"wall\" }",
                )
            },
            "outlet",
        ),
        (
            "gas band",
            |t| {
                t.replace(
                    "axis = [0.0, 1.0, 0.0]",
                    "axis = [0.0, 1.0, 0.0]\ngas_band = [4.0, 3.0]",
                )
            },
            "evaporation.exact.gas_band",
        ),
    ];
    assert_refused(FILM, &d, &cases);
}

/// Goal: evaporation next to a resolved particle (the half-dense sphere floating at the
/// interface, an open top, a strong flux): the liquid fraction bounded, liquid lost =
/// vapour produced, the particle finite; the source carries the void fraction (Eq. 1's
/// eps_f), so nothing evaporates inside the sphere.
#[test]
fn evaporation_next_to_a_particle_stays_sound() {
    let d = tmpdir("evap_particle");
    let case = edited("cases/floating/half_density.toml", &d, "case.toml", |t| {
        t.replace("end_time = 0.5", "end_time = 0.02")
            .replace(
                "[boundary.\"*\"]\ntype = \"wall\"",
                "[boundary.\"*\"]\ntype = \"wall\"\n\n[boundary.top]\ntype = \"outlet\"\npressure = 0.0",
            )
            .replace("[time]", "[evaporation]\nmass_flux = 0.5\n\n[time]")
    });
    let s = run_case(&case, "h=0.001", 1, &d.join("out"));
    // Not volume_drift: the liquid inside the sphere follows its waterline as it moves.
    let b = metric(&s, "evaporation_mass_balance_error");
    assert!(b <= 1e-10, "liquid lost vs vapour produced: {b}");
    let (lo, hi) = (metric(&s, "alpha_min"), metric(&s, "alpha_max"));
    assert!(lo >= -1e-9 && hi <= 1.0 + 1e-9, "alpha in [{lo}, {hi}]");
    assert!(metric(&s, "evaporated_mass") > 0.0);
    let di = metric(&s, "immersion_volume_residual");
    assert!(di <= 1e-10, "liquid volume the immersion left {di}");
    for (k, v) in s["metrics"].as_object().unwrap() {
        assert!(v.as_f64().is_some_and(f64::is_finite), "metric {k} = {v}");
    }
}
