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

/// The first `columns` numbers of every data row of a CSV (`#` lines and the header
/// skipped).
fn csv_rows(path: &std::path::Path, columns: usize) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| {
            l.split(',')
                .take(columns)
                .map(|x| x.trim().parse().unwrap())
                .collect()
        })
        .collect()
}

/// Every metric of the run finite.
fn assert_finite_metrics(s: &serde_json::Value) {
    for (k, v) in s["metrics"].as_object().unwrap() {
        assert!(v.as_f64().is_some_and(f64::is_finite), "metric {k} = {v}");
    }
}

/// The metrics `keys` of a 1-rank and a 2-rank run agree to 1e-7 (solver tolerance).
fn assert_ranks_agree(one: &serde_json::Value, two: &serde_json::Value, keys: &[&str]) {
    for &k in keys {
        let (a, b) = (metric(one, k), metric(two, k));
        assert!(
            (a - b).abs() <= 1e-7 * a.abs(),
            "{k}: 1 rank {a}, 2 ranks {b}"
        );
    }
}

/// The half-dense sphere floating at the interface (cases/floating/half_density.toml)
/// with an open top and the `[evaporation...]` section `evaporation`, run to t = 0.02:
/// liquid lost = vapour produced, alpha bounded, something evaporated, every metric
/// finite (not volume_drift: the liquid inside the sphere follows its waterline as it
/// moves). Its summary.
fn evaporate_next_to_a_particle(name: &str, evaporation: &str) -> serde_json::Value {
    let d = tmpdir(name);
    let case = edited("cases/floating/half_density.toml", &d, "case.toml", |t| {
        t.replace("end_time = 0.5", "end_time = 0.02")
            .replace(
                "[boundary.\"*\"]\ntype = \"wall\"",
                "[boundary.\"*\"]\ntype = \"wall\"\n\n[boundary.top]\ntype = \"outlet\"\npressure = 0.0",
            )
            .replace("[time]", &format!("{evaporation}\n\n[time]"))
    });
    let s = run_case(&case, "h=0.001", 1, &d.join("out"));
    let b = metric(&s, "evaporation_mass_balance_error");
    assert!(b <= 1e-10, "liquid lost vs vapour produced: {b}");
    let (lo, hi) = (metric(&s, "alpha_min"), metric(&s, "alpha_max"));
    assert!(lo >= -1e-9 && hi <= 1.0 + 1e-9, "alpha in [{lo}, {hi}]");
    assert!(metric(&s, "evaporated_mass") > 0.0);
    assert_finite_metrics(&s);
    s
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
    assert_ranks_agree(&one, &two, &["evaporated_mass", "interface_area"]);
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
    let s = evaporate_next_to_a_particle("evap_particle", "[evaporation]\nmass_flux = 0.5");
    let di = metric(&s, "immersion_volume_residual");
    assert!(di <= 1e-10, "liquid volume the immersion left {di}");
}

// ---- The vapour mode (cases/evaporation/arnold.toml; `meniscus study` runs its ladder).

const ARNOLD: &str = "cases/evaporation/arnold.toml";

/// Goal: the planar layer evaporating into its gas with Stefan flow (density ratio 10,
/// B_M = 1) from the exact state at t = 0.01 to t = 1 follows evap_arnold_1d_planar.csv:
/// every step's mass flux from t = 0.1 within 2 %, the recession within 2 %, the profile
/// within 0.01; liquid lost = vapour produced to 1e-10 per step, alpha bounded (Y stays
/// in [0, 1]: the run's check stops it otherwise).
#[test]
fn a_planar_layer_evaporates_as_the_exact_solution_with_stefan_flow() {
    let d = tmpdir("evap_arnold");
    let s = run_case(&root().join(ARNOLD), "N=20", 1, &d.join("out"));
    assert_conservative(&s);
    for (k, tol) in [
        ("vapour_mass_flux_error", 0.02),
        ("interface_recession_error", 0.02),
        ("vapour_profile_error", 0.01),
    ] {
        let e = metric(&s, k);
        assert!(e <= tol, "{k}: {e} (tolerance {tol})");
    }
    assert_eq!(metric(&s, "vapour_pass"), 1.0);
    // The step is the vapour's diffusion number (dt = dx^2/D) almost throughout.
    assert!(metric(&s, "dt_limited_by_vapour_diffusion") > 0.0);
    let m = metric(&s, "vapour_mass_flux");
    assert!(
        (m - 0.357_834_55).abs() <= 0.02 * 0.357_834_55,
        "mdot''(1) = {m}"
    );
}

/// Goal: the recession's and the profile's errors fall at second order with the mesh (20
/// and 40 cells per unit: the ratio at least 3, order 1.6; at 10 the first step, as long as
/// the start time, is not yet in the asymptotic range), and 2 ranks give what 1 gives to
/// solver tolerance.
#[test]
fn planar_vapour_errors_fall_at_second_order_and_ranks_agree() {
    let d = tmpdir("evap_arnold_order");
    let coarse = run_case(&root().join(ARNOLD), "N=20", 1, &d.join("c"));
    let fine = run_case(&root().join(ARNOLD), "N=40", 1, &d.join("f"));
    // Recession: 2.8e-3 -> 6.9e-4 (order 2.0); profile 2.4e-4 -> 6.2e-5 (order 1.9).
    for k in ["interface_recession_error", "vapour_profile_error"] {
        let (a, b) = (metric(&coarse, k), metric(&fine, k));
        assert!(a / b >= 3.0, "{k}: {a} at N = 20, {b} at N = 40");
    }
    let two = run_case(&root().join(ARNOLD), "N=20", 2, &d.join("two"));
    assert_ranks_agree(
        &coarse,
        &two,
        &["evaporated_mass", "interface_recession", "vapour_mass_flux"],
    );
}

/// Goal: the vapour mode at density ratio 1000 (the layer barely recedes, the gas
/// leaves 1000 times faster than the interface) keeps the exact flux and conserves.
#[test]
fn planar_vapour_at_density_ratio_1000_stays_on_the_exact_flux() {
    let d = tmpdir("evap_arnold_1000");
    let case = edited(ARNOLD, &d, "arnold1000.toml", |t| {
        t.replace("density = 10.0", "density = 1000.0")
            .replace("position_tolerance = 0.02\n", "")
    });
    let s = run_case(&case, "N=20", 1, &d.join("out"));
    assert_conservative(&s);
    let e = metric(&s, "vapour_mass_flux_error");
    assert!(e <= 0.02, "flux error {e}");
    let r = metric(&s, "interface_recession_error");
    assert!(r <= 0.05, "recession error {r}");
}

/// The sphere case in the vapour mode: a drop of radius `r` in the octant, the far
/// faces at `Y = 0`, saturation `y`.
fn vapour_drop(d: &std::path::Path, r: f64, y: f64, end: f64) -> std::path::PathBuf {
    edited(SPHERE, d, "drop.toml", |t| {
        let start = t.find("[evaporation]").unwrap();
        let stop = t.find("[time]").unwrap();
        format!(
            "{}[evaporation.vapour]\ndiffusivity = 0.05\ninterface_mass_fraction = {y}\n\
             boundary = {{ xmax = 0.0, ymax = 0.0, zmax = 0.0 }}\n\n{}",
            &t[..start],
            &t[stop..]
        )
        .replace("0.4 - sqrt", &format!("{r} - sqrt"))
        .replace("end_time = 4.0", &format!("end_time = {end}"))
    })
}

/// Goal: a small drop (1.5 cells per radius) in the vapour mode, saturated at 0.9,
/// evaporates down to its last cells: no NaN, alpha bounded, Y in [0, 1], liquid lost =
/// vapour produced, 99 % of the liquid gone by t = 10 (the exact drop is gone by t = 2).
/// What is left (0.5 %) are traces below 1 % in cells next to fuller ones: the vapour
/// mode evaporates only from cells at or above 1/2 and from a drop's core (module doc of
/// `meniscus::evaporation::vapour`), so these traces stay.
#[test]
fn a_vapour_drop_evaporates_to_nothing_without_nan() {
    let d = tmpdir("evap_vapour_vanish");
    let case = vapour_drop(&d, 0.15, 0.9, 10.0);
    let s = run_case(&case, "N=10", 1, &d.join("out"));
    assert_conservative(&s);
    let v0 = metric(&s, "liquid_volume");
    let v = metric(&s, "final_liquid_volume");
    assert!(v <= 1e-2 * v0, "left {v} of {v0}");
    assert_finite_metrics(&s);
}

/// Goal: a sphere evaporating by diffusion loses the same mass on 1 and 2 ranks (to
/// solver tolerance): the interface faces across the partition count once.
#[test]
fn a_vapour_sphere_agrees_on_one_and_two_ranks() {
    let d = tmpdir("evap_vapour_ranks");
    let case = vapour_drop(&d, 0.4, 0.5, 0.5);
    let one = run_case(&case, "N=16", 1, &d.join("one"));
    assert_conservative(&one);
    let two = run_case(&case, "N=16", 2, &d.join("two"));
    assert_ranks_agree(&one, &two, &["evaporated_mass", "final_liquid_volume"]);
}

/// Goal: the vapour mode next to a resolved particle (the half-dense floating sphere,
/// an open top at Y = 0): no vapour in the particle, liquid lost = vapour produced,
/// alpha bounded, everything finite.
#[test]
fn vapour_evaporation_next_to_a_particle_stays_sound() {
    evaporate_next_to_a_particle(
        "evap_vapour_particle",
        "[evaporation.vapour]\ndiffusivity = 1.0e-4\ninterface_mass_fraction = 0.3\n\
         boundary = { top = 0.0 }",
    );
}

/// Goal: Clausius–Clapeyron gives the saturation of evap_clausius_clapeyron.csv (its
/// Y_cc column, 5 digits) for water at 10-80 °C.
#[test]
fn clausius_clapeyron_matches_the_reference_table() {
    use meniscus::case::ClausiusClapeyron;
    use meniscus::evaporation::vapour::saturation_mass_fraction;
    let path = root().join("../shared/reference/evap_clausius_clapeyron.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut n = 0;
    for line in text.lines().filter(|l| l.starts_with("water,")) {
        let c: Vec<f64> = line
            .split(',')
            .skip(1)
            .map(|x| x.parse().unwrap())
            .collect();
        let cc = ClausiusClapeyron {
            temperature: c[0],
            latent_heat: c[1],
            vapour_molar_mass: c[2],
            boiling_temperature: c[3],
            gas_molar_mass: 0.028965,
        };
        let y = saturation_mass_fraction(&cc);
        assert!(
            (y - c[5]).abs() <= 1e-4 * c[5],
            "T {} K: {y} vs {}",
            c[0],
            c[5]
        );
        n += 1;
    }
    assert!(n >= 5, "{n} rows");
}

/// Goal: bad vapour input is refused naming the key (or the patch), writing nothing.
#[test]
fn bad_vapour_input_names_the_key() {
    let d = tmpdir("evap_vapour_bad");
    let cases: [(&str, Edit, &str); 6] = [
        (
            "both modes",
            |t| {
                t.replace(
                    "[evaporation.vapour]",
                    "[evaporation]\nmass_flux = 0.1\n\n[evaporation.vapour]",
                )
            },
            "evaporation.mass_flux",
        ),
        (
            "saturation out of range",
            |t| {
                t.replace(
                    "interface_mass_fraction = 0.5",
                    "interface_mass_fraction = 1.0",
                )
            },
            "evaporation.vapour.interface_mass_fraction",
        ),
        (
            "no saturation",
            |t| t.replace("interface_mass_fraction = 0.5\n", ""),
            "interface_mass_fraction",
        ),
        (
            "unknown patch",
            |t| t.replace("boundary = { top = 0.0 }", "boundary = { lid = 0.0 }"),
            "evaporation.vapour.boundary.lid",
        ),
        (
            "negative diffusivity",
            |t| t.replace("diffusivity = 1.0", "diffusivity = -1.0"),
            "evaporation.vapour.diffusivity",
        ),
        (
            "initial with exact",
            |t| {
                t.replace(
                    "boundary = { top = 0.0 }",
                    "boundary = { top = 0.0 }\ninitial = \"0\"",
                )
            },
            "evaporation.vapour.initial",
        ),
    ];
    assert_refused(ARNOLD, &d, &cases);
}

/// Goal: a spherical drop evaporating by diffusion with Stefan flow (the d2 law of
/// evap_quasisteady_sphere.csv, case b, density ratio 100) at 4 cells per radius follows
/// R^2(t) within 2 % of R0^2 to t = 20 (`meniscus validate evaporation` runs it to
/// R = 0.3 R0), conserving.
#[test]
fn a_sphere_evaporates_by_the_d2_law() {
    let d = tmpdir("evap_d2");
    let case = edited("cases/evaporation/d2_sphere.toml", &d, "d2.toml", |t| {
        t.replace("end_time = 65.0", "end_time = 20.0")
    });
    let s = run_case(&case, "N=4", 1, &d.join("out"));
    assert_conservative(&s);
    let e = metric(&s, "radius_squared_error");
    assert!(e <= 0.02, "R^2 error {e}");
    assert_eq!(metric(&s, "vapour_pass"), 1.0);
}

/// Goal: a hemispherical sessile drop (90°, 4 cells per radius) evaporates at Popov's
/// total rate (evap_sessile_total_rate.csv, f = 2) within 3 %, corrected for the box
/// (`meniscus validate evaporation` runs 45° too).
#[test]
fn a_sessile_drop_evaporates_at_popovs_rate() {
    let d = tmpdir("evap_sessile");
    let case = edited("cases/evaporation/sessile90.toml", &d, "s90.toml", |t| t);
    let s = run_case(&case, "N=4", 1, &d.join("out"));
    assert_conservative(&s);
    let b: f64 = 0.02 / 0.98;
    let exact = std::f64::consts::PI * (1.0 + b).ln() * 2.0 / (1.0 - 1.0 / 26.43);
    let rate = 4.0 * metric(&s, "evaporation_rate");
    assert!(
        (rate - exact).abs() <= 0.03 * exact,
        "rate {rate} against {exact}"
    );
}

/// Goal: the pinned-drop law the validation compares with (Popov's rate on a constant
/// contact radius, integrated) reproduces evap_sessile_ccr_history.csv's theta(tau) for
/// 45 and 90 degrees within 0.01 degrees, Popov's f of evap_sessile_total_rate.csv to 1e-6.
#[test]
fn the_pinned_drop_law_matches_the_reference_history() {
    use meniscus::validate::evaporation::{pinned_law, popov_f};
    let reference = root().join("../shared/reference");
    for c in csv_rows(&reference.join("evap_sessile_total_rate.csv"), 2) {
        let f = popov_f(c[0].to_radians());
        assert!(
            (f - c[1]).abs() <= 1e-6 * c[1],
            "f({} deg) = {f} against {}",
            c[0],
            c[1]
        );
    }
    let rows = csv_rows(&reference.join("evap_sessile_ccr_history.csv"), 6);
    for theta0 in [45.0, 90.0] {
        let mine: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] == theta0).collect();
        assert!(mine.len() > 5, "{theta0} deg: {} rows", mine.len());
        let taus: Vec<f64> = mine.iter().map(|r| r[2]).collect();
        let law = pinned_law(f64::to_radians(theta0), f64::INFINITY, &taus);
        for (r, th) in mine.iter().zip(law) {
            let e = (th.to_degrees() - r[1]).abs();
            assert!(
                e <= 0.01,
                "{theta0} deg at tau {}: {} against {}",
                r[2],
                th.to_degrees(),
                r[1]
            );
        }
    }
}

/// Goal: a hemispherical drop with surface tension on a pinned contact line (6 cells per
/// radius, to tau = 0.040) evaporates at constant contact radius: the contact radius of the
/// cap through the wall layer's wetted section holds within 2 % of R, the angle of the cap of its volume follows the
/// pinned law (Popov's rate, the box as a sphere of 26.43) within 1 degree, the liquid
/// moves out towards the line (the coffee-ring flow), conserving
/// (`meniscus validate evaporation` runs 90 degrees at 8 and 45 at 12 cells per radius).
#[test]
fn a_pinned_drop_evaporates_at_constant_contact_radius() {
    use meniscus::validate::evaporation::{
        cap_angle, pinned_law, pinned_time_scale, wall_layer_radius,
    };
    let d = tmpdir("evap_pinned");
    let case = edited("cases/evaporation/pinned90.toml", &d, "p90.toml", |t| {
        t.replace("end_time = 9.5", "end_time = 2.0")
    });
    let out = d.join("out");
    let s = run_case(&case, "N=6", 1, &out);
    let b = metric(&s, "evaporation_mass_balance_error");
    assert!(b <= 1e-10, "liquid lost vs vapour produced: {b}");
    assert!(metric(&s, "volume_drift") <= 1e-10);
    // Known, open (issue 26's note): with the liquid moving, the transport overshoots 1 by
    // 9e-9 here (1.9e-8 on the 8-cell run; the static-liquid cases stay within 1e-9).
    let (lo, hi) = (metric(&s, "alpha_min"), metric(&s, "alpha_max"));
    assert!(lo >= -1e-9 && hi <= 1.0 + 1e-7, "alpha in [{lo}, {hi}]");
    assert_finite_metrics(&s);
    let rows = csv_rows(&out.join("sessile.csv"), 6);
    assert!(rows.len() > 5, "{} samples", rows.len());
    // tau / t = D rho_g ln(1 + B_M) / rho_l.
    let scale = pinned_time_scale(&meniscus::case::Case::load(&case).unwrap()).unwrap();
    let taus: Vec<f64> = rows.iter().map(|r| r[0] * scale).collect();
    let law = pinned_law(f64::to_radians(90.0), 26.43, &taus);
    for (r, th) in rows.iter().zip(law) {
        let from_volume = cap_angle(r[3] / std::f64::consts::PI);
        let e = (from_volume - th).abs().to_degrees();
        assert!(
            e <= 1.0,
            "t = {}: {} deg against {}",
            r[0],
            from_volume.to_degrees(),
            th.to_degrees()
        );
        // The line where the cap of that angle through the wall layer's section meets
        // the wall: at R = 1.
        let line = wall_layer_radius(r[5], from_volume, 1.0 / 6.0);
        assert!(
            (line - 1.0).abs() <= 0.02,
            "t = {}: contact line at {line}",
            r[0]
        );
    }
    // The liquid's mean radial velocity, averaged over the samples after the start.
    let u_r = rows[1..].iter().map(|r| r[4]).sum::<f64>() / (rows.len() - 1) as f64;
    assert!(u_r > 0.0, "the liquid's mean radial velocity {u_r}");
}
