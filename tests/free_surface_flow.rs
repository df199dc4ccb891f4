//! The free-surface flow (issue 6), at test size: the liquid fraction moved by the flow
//! solver with the mixture's density and viscosity (density ratio 1000, gravity in p_rgh).
//! - still water under air stays at rest (balanced buoyancy and pressure forces);
//! - the Martin & Moyce column at 8 cells per width: bounded within 1e-9 without
//!   clipping, liquid volume to 1e-10 per step, the front against the published table
//!   (the full comparison, with interFoam beside it, is `ci/bench_dambreak.sh`);
//! - 1 and 2 ranks agree to solver tolerance;
//! - surface tension: the static drop's pressure jump against Laplace, its spurious
//!   currents, the curvature converging pointwise with the mesh, the capillary time-step
//!   warning, 1 and 2 ranks (the full ladder and the comparison with interFoam are
//!   `meniscus study cases/droplet/static2d.toml` and `ci/bench_droplet.sh`);
//! - sessile drops relax to their contact angle (30 and 120 degrees at test size; all
//!   four angles are `ci/validate_sessile.sh`);
//! - the rising bubble (Hysing et al. 2009, case 1) at h = 1/20 reaches the benchmark's
//!   largest velocity within 2 % (the ladders are `meniscus study cases/bubble/hysing1.toml`
//!   and `hysing2.toml`);
//! - bad input names the key.
mod common;
use common::*;

const STILL: &str = "cases/dambreak/still_tank.toml";
const COLUMN: &str = "cases/dambreak/martin_moyce.toml";
const DROP: &str = "cases/droplet/static2d.toml";
const SESSILE: &str = "cases/droplet/sessile2d.toml";

fn assert_bounded_and_conservative(s: &serde_json::Value) {
    let (lo, hi) = (metric(s, "alpha_min"), metric(s, "alpha_max"));
    assert!(lo >= -1e-9 && hi <= 1.0 + 1e-9, "alpha in [{lo}, {hi}]");
    let dv = metric(s, "volume_change_per_step");
    assert!(dv <= 1e-10, "volume change per step {dv}");
}

/// Goal: a flat water surface under air (density ratio 1000) in a closed tank stays at
/// rest for 100 steps: kinetic energy below 1e-18 J (measured 1e-26 J; a cell source
/// rho g against a face pressure gradient would drive mm/s currents at the interface).
#[test]
fn still_water_under_air_stays_at_rest() {
    let d = tmpdir("still-tank");
    let s = run_ok(
        &meniscus(&["run", STILL, "--no-fields", "--out", s(&d)]),
        &d,
    );
    assert_bounded_and_conservative(&s);
    let ke = metric(&s, "kinetic_energy");
    assert!(ke < 1e-18, "kinetic energy {ke} J");
    assert_eq!(metric(&s, "steps"), 100.0);
}

/// Goal: the Martin & Moyce column (n^2 = 2) at 8 cells per column width to T = 3.5:
/// bounded, conservative, and the front within 0.1 a RMS of Table 2 after the fitted
/// shift of the time origin (measured: 0.059 a after a shift of 0.16; raw 0.21 a, the
/// experiment lagging as interFoam's run on the same mesh shows too).
#[test]
fn martin_moyce_column_front() {
    let d = tmpdir("martin-moyce-8");
    let s = run_ok(
        &meniscus(&[
            "run",
            COLUMN,
            "--param",
            "N=8",
            "--no-fields",
            "--out",
            s(&d),
        ]),
        &d,
    );
    assert_bounded_and_conservative(&s);
    assert!(metric(&s, "max_continuity_error") < 1e-8);
    assert_eq!(metric(&s, "front_points"), 15.0);
    let shifted = metric(&s, "front_shifted_rms_error");
    assert!(shifted <= 0.1, "shifted front RMS {shifted} a");
    assert_eq!(metric(&s, "front_pass"), 1.0);
    let shift = metric(&s, "front_time_shift");
    assert!((0.0..0.4).contains(&shift), "time shift {shift}");
    // The raw deviation is reported, and bounded: the simulated front leads the
    // experiment by about 0.2-0.3 a, it does not run away.
    let raw = metric(&s, "front_rms_error");
    assert!(raw < 0.4, "raw front RMS {raw} a");
    assert!(d.join("front.csv").exists());
}

/// Goal: 1 and 2 ranks agree to solver tolerance (every corrector to -p_ksp_rtol: the
/// looser relative tolerance of the non-final correctors is taken out, since it stops
/// the two decompositions' iterations at different points): same steps and front,
/// kinetic energy to 1e-8 relative (measured 5e-14).
#[test]
fn dam_break_one_and_two_ranks_agree() {
    let d = tmpdir("martin-moyce-ranks");
    let case = edited(COLUMN, &d, "column.toml", |t| {
        t.replace("pressure_relative_tolerance = 0.05", "")
    });
    let (o1, o2) = (d.join("np1"), d.join("np2"));
    let s1 = run_case(&case, "N=8", 1, &o1);
    let s2 = run_case(&case, "N=8", 2, &o2);
    assert_eq!(s2["ranks"].as_u64(), Some(2));
    assert_eq!(metric(&s1, "steps"), metric(&s2, "steps"));
    assert_eq!(
        metric(&s1, "front_rms_error"),
        metric(&s2, "front_rms_error")
    );
    let (k1, k2) = (metric(&s1, "kinetic_energy"), metric(&s2, "kinetic_energy"));
    assert!((k1 - k2).abs() <= 1e-8 * k1, "{k1} vs {k2}");
    assert_bounded_and_conservative(&s2);
}

/// Goal: a bad free-surface flow case is refused naming the key, before anything is
/// written.
#[test]
fn free_surface_flow_bad_input_names_the_key() {
    let d = tmpdir("free-surface-flow-bad");
    let cases: [(&str, Edit, &str); 6] = [
        (
            "no gas",
            |t| {
                t.replace(
                    "[free_surface.gas]\ndensity = 1.0\nviscosity = 1.8e-5\n",
                    "",
                )
            },
            "free_surface.gas",
        ),
        (
            "bdf2",
            |t| t.replace("convection = \"linear_upwind\"", "time_scheme = \"bdf2\""),
            "flow.time_scheme",
        ),
        (
            "courant",
            |t| t.replace("max_courant = 0.5", "max_courant = 2.0"),
            "time.max_courant",
        ),
        (
            "gas density",
            |t| t.replace("density = 1.0\n", "density = -1.0\n"),
            "free_surface.gas.density",
        ),
        (
            "front lengths",
            |t| t.replace("reference_position = [1.11, ", "reference_position = ["),
            "free_surface.front.reference_position",
        ),
        (
            "no liquid",
            |t| t.replace("initial = \"0.5 *", "initial = \"-1 + 0 *"),
            "no liquid",
        ),
    ];
    assert_refused(COLUMN, &d, &cases);
}

/// Goal: the static drop (D = 0.8, sigma = 1, La = 12000) at 12.8 cells per diameter for
/// 0.5 time units: pressure jump within 2 % of sigma / R (measured 1.13 %), spurious
/// currents Ca = mu max|u| / sigma below 1e-4 at the end (measured 1.8e-6 with the
/// height functions, 4.2e-5 with the filtered fit; with the exact curvature imposed the
/// balanced-force discretisation gives 8e-13), bounded and conservative, and
/// `capillary.csv` written; 1 and 2 ranks agree (measured: Ca to 7e-8, the mean
/// curvature to 6e-12).
#[test]
fn static_drop_pressure_jump_and_spurious_currents() {
    let d = tmpdir("static-drop");
    let case = edited(DROP, &d, "drop.toml", |t| {
        t.replace("end_time = 1.0", "end_time = 0.5")
    });
    let (o1, o2) = (d.join("np1"), d.join("np2"));
    let s1 = run_case(&case, "N=16", 1, &o1);
    assert_bounded_and_conservative(&s1);
    let jump = metric(&s1, "pressure_jump_error");
    assert!(jump < 0.02, "pressure jump error {jump}");
    let ca = metric(&s1, "capillary_number");
    assert!(ca < 1e-4, "Ca {ca}");
    assert!(o1.join("capillary.csv").exists());
    let s2 = run_case(&case, "N=16", 2, &o2);
    assert_eq!(metric(&s1, "steps"), metric(&s2, "steps"));
    let (c1, c2) = (ca, metric(&s2, "capillary_number"));
    assert!((c1 - c2).abs() <= 1e-6 * c1, "{c1} vs {c2}");
    // The height columns cross the partition (shifted through the halo).
    let (k1, k2) = (metric(&s1, "mean_curvature"), metric(&s2, "mean_curvature"));
    assert!((k1 - k2).abs() <= 1e-9 * k1, "mean curvature {k1} vs {k2}");
}

/// Goal: the balanced-force discretisation on its own: with the exact curvature imposed
/// (`prescribed_curvature`), pressure and surface tension meet the same face gradient and
/// the drop stays at rest to the solver's tolerance (Ca below 1e-10; measured 8e-13 at
/// N = 32), the pressure jump within 0.1 % (measured 4.5e-5 at N = 32).
#[test]
fn balanced_force_holds_a_drop_with_exact_curvature_at_rest() {
    let d = tmpdir("drop-balanced");
    let case = edited(DROP, &d, "drop.toml", |t| {
        t.replace("end_time = 1.0", "end_time = 0.3").replace(
            "surface_tension = 1.0",
            "surface_tension = 1.0\nprescribed_curvature = 2.5",
        )
    });
    let s1 = run_ok(
        &meniscus(&[
            "run",
            s(&case),
            "--param",
            "N=16",
            "--no-fields",
            "--out",
            s(&d),
        ]),
        &d,
    );
    let ca = metric(&s1, "capillary_number_max");
    assert!(ca < 1e-10, "Ca {ca}");
    let jump = metric(&s1, "pressure_jump_error");
    assert!(jump < 1e-3, "pressure jump error {jump}");
}

/// Goal: the curvature estimator on its own (no filter) on the initial drop (one step of
/// 1e-6): the height functions converge pointwise at second order — RMS error over the
/// cut cells measured 1.30 / 0.313 / 0.0765 % at N = 16 / 32 / 64 (13 / 26 / 51 cells
/// per diameter; the paraboloid fit alone gave 2.7 / 2.4 / 2.4 %, not converging) — and
/// in 3D on the water sphere 5.0 / 0.67 % at 8 / 16 cells per diameter.
#[test]
fn drop_curvature_converges_pointwise() {
    let d = tmpdir("drop-curvature");
    let one_step = |t: String| {
        t.replace("end_time = 1.0", "end_time = 1.0e-6")
            .replace("end_time = 2.0e-3", "end_time = 1.0e-6")
            .replace("dt = 1.0e-3", "dt = 1.0e-6")
            .replace("max_courant = 0.5", "")
            .replace("curvature_filter = 40\n", "")
            .replace("[free_surface]", "[free_surface]\ncurvature_filter = 0")
    };
    let case = edited(DROP, &d, "drop.toml", one_step);
    let case3 = edited("cases/droplet/static3d.toml", &d, "drop3.toml", one_step);
    let mut rms = Vec::new();
    for (case, n) in [
        (&case, 16),
        (&case, 32),
        (&case, 64),
        (&case3, 16),
        (&case3, 32),
    ] {
        let o = d.join(format!("{}-n{n}", rms.len()));
        let s1 = run_case(case, &format!("N={n}"), 1, &o);
        rms.push(metric(&s1, "curvature_error"));
    }
    assert!(rms[0] < 0.02, "RMS errors {rms:?}");
    assert!(
        rms[1] < 0.3 * rms[0] && rms[2] < 0.3 * rms[1],
        "2D RMS errors {rms:?} (not second order)"
    );
    assert!(
        rms[4] < 0.01 && rms[4] < 0.2 * rms[3],
        "3D RMS errors {rms:?}"
    );
}

/// Goal: i-CLSVoF's curvature, the reinitialised level set built from alpha
/// (`curvature = "level_set"`), with the filter (10 passes) gets the drop's mean curvature
/// within 3 % on the initial drop at 13 / 26 / 51 cells per diameter (measured 0.73 /
/// 2.07 / 0.50 %; pointwise it does not converge: RMS 2.1 / 12 / 14 %) and holds the drop
/// (N = 16 to t = 0.5: pressure jump 0.31 %, Ca at the end 1.1e-4); the height
/// functions, the default, leave currents at least ten times weaker on the same drop.
#[test]
fn level_set_curvature_holds_the_drop_less_well_than_heights() {
    let d = tmpdir("drop-level-set");
    let level_set = |t: String| {
        t.replace(
            "[free_surface]",
            "[free_surface]\ncurvature = \"level_set\"\ncurvature_filter = 10",
        )
    };
    let one_step = |t: String| {
        level_set(t)
            .replace("end_time = 1.0", "end_time = 1.0e-6")
            .replace("dt = 1.0e-3", "dt = 1.0e-6")
            .replace("max_courant = 0.5", "")
    };
    let case = edited(DROP, &d, "one.toml", one_step);
    for n in [16, 32, 64] {
        let o = d.join(format!("one-n{n}"));
        let s1 = run_case(&case, &format!("N={n}"), 1, &o);
        let mean = metric(&s1, "mean_curvature");
        assert!(
            (mean / 2.5 - 1.0).abs() < 0.03,
            "N = {n}: mean curvature {mean}"
        );
    }
    let run = |edit: fn(String) -> String, name: &str| {
        let case = edited(DROP, &d, &format!("{name}.toml"), edit);
        let s1 = run_case(&case, "N=16", 1, &d.join(name));
        assert_bounded_and_conservative(&s1);
        s1
    };
    let ls = run(
        |t| {
            t.replace("end_time = 1.0", "end_time = 0.5").replace(
                "[free_surface]",
                "[free_surface]\ncurvature = \"level_set\"\ncurvature_filter = 10",
            )
        },
        "ls",
    );
    let hf = run(|t| t.replace("end_time = 1.0", "end_time = 0.5"), "hf");
    let jump = metric(&ls, "pressure_jump_error");
    assert!(jump < 0.01, "level set: pressure jump error {jump}");
    let (ca_ls, ca_hf) = (
        metric(&ls, "capillary_number"),
        metric(&hf, "capillary_number"),
    );
    assert!(ca_ls < 5e-4, "level set: Ca {ca_ls}");
    assert!(
        ca_hf < 0.1 * ca_ls,
        "heights Ca {ca_hf} vs level set {ca_ls}"
    );
}

/// Goal: a fixed step above the capillary limit runs with a warning that names Eqs. 47
/// and 48 and their values.
#[test]
fn capillary_limit_exceeded_warns() {
    let d = tmpdir("drop-capillary-warning");
    let case = edited(DROP, &d, "drop.toml", |t| {
        t.replace("end_time = 1.0", "end_time = 0.02")
            .replace("dt = 1.0e-3", "dt = 0.01")
            .replace("max_courant = 0.5", "")
    });
    let out = meniscus(&[
        "run",
        s(&case),
        "--param",
        "N=16",
        "--no-fields",
        "--out",
        s(&d.join("out")),
    ]);
    let err = stderr(&out);
    assert!(err.contains("exceeds the capillary limit"), "{err}");
    assert!(err.contains("Eq. 47") && err.contains("Eq. 48"), "{err}");
}

/// Goal: bad surface-tension keys are refused naming the key.
#[test]
fn surface_tension_bad_input_names_the_key() {
    let d = tmpdir("drop-bad");
    let cases: [(&str, Edit, &str); 4] = [
        (
            "negative sigma",
            |t| t.replace("surface_tension = 1.0", "surface_tension = -1.0"),
            "free_surface.surface_tension",
        ),
        (
            "curvature without sigma",
            |t| t.replace("surface_tension = 1.0\n", ""),
            "free_surface.exact_curvature",
        ),
        (
            "filter",
            |t| {
                t.replace(
                    "surface_tension = 1.0",
                    "surface_tension = 1.0\ncurvature_filter = 99",
                )
            },
            "free_surface.curvature_filter",
        ),
        (
            "unknown curvature estimator",
            |t| {
                t.replace(
                    "surface_tension = 1.0",
                    "surface_tension = 1.0\ncurvature = \"levelset\"",
                )
            },
            "unknown variant `levelset`",
        ),
    ];
    assert_refused(DROP, &d, &cases);
}

/// A water-in-air case in a 1 mm square slab (meshes/tank_slab.geo, 32 x 32), gravity
/// down, surface tension 0.07 N/m, the step at the capillary limit itself
/// (`capillary_dt_factor = 1`), with the liquid given by `initial`.
fn hard_case(
    dir: &std::path::Path,
    name: &str,
    initial: &str,
    end_time: f64,
) -> std::path::PathBuf {
    let text = format!(
        r#"description = "hard case: {name}"
[mesh]
file = "{mesh}"
parameters = {{ a = 1.0e-3, N = 32, Lx = 1, Ly = 1 }}
[flow]
density = 1000.0
viscosity = 1.0e-3
gravity = [0.0, -9.81, 0.0]
correctors = 3
momentum_predictor = false
[free_surface]
initial = "{initial}"
surface_tension = 0.07
capillary_dt_factor = 1.0
[free_surface.gas]
density = 1.0
viscosity = 1.8e-5
[time]
end_time = {end_time}
dt = 1.0e-7
max_courant = 0.5
[boundary]
walls = {{ type = "wall" }}
top = {{ type = "wall" }}
front_back = {{ type = "slip" }}
"#,
        mesh = s(&root().join("meshes/tank_slab.geo")),
    );
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// Goal: hard cases stay numerically stable at density ratio 1000 with the step at the
/// capillary limit: a drop cut by the floor (touching the wall; no contact-angle model
/// yet, so the wall's zero-gradient fraction), and a film 1.5 cells thick with a
/// perturbed surface. No NaN, alpha bounded within 1e-9, volume to 1e-10 per step, the
/// spurious currents bounded (Ca < 0.05), the steps capillary-limited.
#[test]
fn hard_cases_stay_stable() {
    let d = tmpdir("hard-cases");
    let cases = [
        (
            "drop-on-wall",
            "0.00025 - sqrt((x - 0.0005)^2 + (y - 0.0002)^2)",
            2.0e-4,
        ),
        (
            "thin-film",
            "0.000047 + 0.00001 * cos(6.283185307 * x / 0.001) - y",
            2.0e-4,
        ),
    ];
    for (name, initial, end) in cases {
        let case = hard_case(&d, name, initial, end);
        let o = d.join(name);
        let s1 = run_ok(
            &meniscus(&["run", s(&case), "--no-fields", "--out", s(&o)]),
            &o,
        );
        assert_bounded_and_conservative(&s1);
        let ca = metric(&s1, "capillary_number_max");
        assert!(ca.is_finite() && ca < 0.05, "{name}: Ca {ca}");
        let cap = metric(&s1, "capillary_dt");
        assert!(
            metric(&s1, "steps") >= (end / cap).floor(),
            "{name}: steps longer than the capillary limit"
        );
    }
}

/// Goal: a half-disc on the floor relaxes to the circular cap of its area meeting the wall
/// at the contact angle: height and contact half-width within 2 % at 16 cells per initial
/// radius, for a wetting and a non-wetting wall, in boxes smaller than the case's and to
/// t = 8 (the contact line has stopped by then): measured 0.41 / 0.28 % at 30 degrees,
/// 0.51 / 0.39 % at 120 (the case's 6 x 2 box to t = 12: 1.00 / 0.96 % and 0.16 / 0.76 %);
/// bounded and conservative.
#[test]
fn sessile_drops_relax_to_their_contact_angle() {
    let d = tmpdir("sessile");
    for (angle, lx) in [(30, 5.0), (120, 3.0)] {
        let case = edited(SESSILE, &d, &format!("s{angle}.toml"), |t| {
            t.replace(
                "contact_angle = 60.0",
                &format!("contact_angle = {angle}.0"),
            )
            .replace("\nangle = 60.0", &format!("\nangle = {angle}.0"))
            .replace("Lx = 6, Ly = 2", &format!("Lx = {lx}, Ly = 1.5"))
            .replace("(x - 3.0)", &format!("(x - {})", lx / 2.0))
            .replace("origin = [3.0,", &format!("origin = [{},", lx / 2.0))
            .replace("end_time = 12.0", "end_time = 8.0")
        });
        let o = d.join(format!("o{angle}"));
        let s1 = run_case(&case, "N=16", 1, &o);
        assert_bounded_and_conservative(&s1);
        let (eh, er) = (
            metric(&s1, "sessile_height_error"),
            metric(&s1, "sessile_radius_error"),
        );
        assert!(
            eh < 0.02 && er < 0.02,
            "{angle} degrees: height error {eh}, radius error {er}"
        );
        assert!(o.join("sessile.csv").exists());
    }
}

/// Goal: the contact angle and the sessile measurement refuse bad input naming the key.
#[test]
fn contact_angle_bad_input_names_the_key() {
    let d = tmpdir("sessile-bad");
    let cases: [(&str, Edit, &str); 9] = [
        (
            "a contact angle that is neither a number nor \"pinned\"",
            |t| t.replace("contact_angle = 60.0", "contact_angle = \"pinnned\""),
            "contact_angle",
        ),
        (
            "a pinned line on a patch that is not a plane",
            |t| t.replace("contact_angle = 60.0", "contact_angle = \"pinned\""),
            "boundary.walls.contact_angle",
        ),
        (
            "fraction above one",
            |t| t.replace("tolerance = 0.02\n", "tolerance = 0.02\nfraction = 2.0\n"),
            "free_surface.sessile.fraction",
        ),
        (
            "sessile without surface tension",
            |t| t.replace("surface_tension = 1.0\n", ""),
            "free_surface.sessile",
        ),
        (
            "angle out of range",
            |t| t.replace("contact_angle = 60.0", "contact_angle = 180.0"),
            "boundary.walls.contact_angle",
        ),
        (
            "angle on an outlet",
            |t| {
                t.replace(
                    "top = { type = \"slip\" }",
                    "top = { type = \"outlet\", contact_angle = 30.0 }",
                )
            },
            "boundary.top.contact_angle",
        ),
        (
            "angle without surface tension",
            |t| {
                t.replace("surface_tension = 1.0\n", "").replace(
                    "[free_surface.sessile]\norigin = [3.0, 0.0, 0.0]\nnormal = [0.0, 1.0, 0.0]\nangle = 60.0\ntolerance = 0.02\n",
                    "",
                )
            },
            "boundary.walls.contact_angle",
        ),
        (
            "oblique wall normal",
            |t| t.replace("normal = [0.0, 1.0, 0.0]", "normal = [0.0, 0.7, 0.7]"),
            "free_surface.sessile.normal",
        ),
        (
            "reference angle",
            |t| t.replace("\nangle = 60.0", "\nangle = -5.0"),
            "free_surface.sessile.angle",
        ),
    ];
    assert_refused(SESSILE, &d, &cases);
}

const BUBBLE: &str = "cases/bubble/hysing1.toml";

/// Goal: Hysing et al.'s test case 1 at test size (h = 1/20, to t = 1.3, past the velocity
/// maximum): the largest mean rise velocity within the issue's 2 % of the benchmark's
/// 0.2417 (measured 0.2420, 0.13 %; the case's h = 1/40: 0.04 %), at t within 0.05 of
/// 0.9213 (measured 0.932); bounded and conservative at density ratio 10. The circularity's measure (the
/// alpha = 1/2 contour) on the initial circle at h = 1/40 within 0.3 % of 1 (measured
/// 1.0015), and the same on 2 ranks to 1e-3 (a partition corner's vertex misses a cell).
#[test]
fn rising_bubble_reaches_the_benchmark_velocity() {
    let d = tmpdir("bubble");
    let case = edited(BUBBLE, &d, "b.toml", |t| {
        t.replace("end_time = 3.0", "end_time = 1.3")
    });
    let s1 = run_case(&case, "N=20", 1, &d.join("o20"));
    assert_bounded_and_conservative(&s1);
    let (v, tv) = (
        metric(&s1, "bubble_velocity_max"),
        metric(&s1, "bubble_velocity_max_time"),
    );
    assert!(
        (v - 0.2417).abs() / 0.2417 < 0.02 && (tv - 0.9213).abs() < 0.05,
        "largest rise velocity {v} at t = {tv}"
    );
    assert_eq!(metric(&s1, "bubble_pass"), 1.0);
    assert!(d.join("o20").join("bubble.csv").exists());

    let first = edited(BUBBLE, &d, "b0.toml", |t| {
        t.replace("end_time = 3.0", "end_time = 1.0e-3")
    });
    let initial = |out: &std::path::Path| -> f64 {
        let text = std::fs::read_to_string(out.join("bubble.csv")).unwrap();
        let row = text.lines().nth(2).expect("the t = 0 row");
        row.split(',').nth(3).unwrap().parse().unwrap()
    };
    run_case(&first, "N=40", 1, &d.join("c1"));
    run_case(&first, "N=40", 2, &d.join("c2"));
    let (c1, c2) = (initial(&d.join("c1")), initial(&d.join("c2")));
    assert!(
        (c1 - 1.0).abs() < 3e-3,
        "circularity of the initial circle {c1}"
    );
    assert!((c1 - c2).abs() < 1e-3, "1 rank {c1}, 2 ranks {c2}");
}

/// Goal: the rising-bubble measurement refuses bad input naming the key.
#[test]
fn rising_bubble_bad_input_names_the_key() {
    let d = tmpdir("bubble-bad");
    let cases: [(&str, Edit, &str); 4] = [
        (
            "no gravity",
            |t| t.replace("gravity = [0.0, -0.98, 0.0]", "gravity = [0.0, 0.0, 0.0]"),
            "free_surface.bubble",
        ),
        (
            "curve times not increasing",
            |t| {
                t.replace(
                    "[[0.24535, 0.114461], [0.49537,",
                    "[[0.74535, 0.114461], [0.49537,",
                )
            },
            "free_surface.bubble.velocity_curve",
        ),
        (
            "time without its value",
            |t| t.replace("max_velocity = 0.2417\n", ""),
            "free_surface.bubble.max_velocity_time",
        ),
        (
            "negative tolerance",
            |t| t.replace("tolerance = 0.02", "tolerance = -0.02"),
            "free_surface.bubble.tolerance",
        ),
    ];
    assert_refused(BUBBLE, &d, &cases);
}
