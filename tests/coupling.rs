//! Resolved CFD–DEM coupling through the `meniscus` binary: a coarse settling sphere
//! (the coupled loop runs, the corrected flux is divergence free, the sphere sinks and
//! the fluid force opposes it), 1 vs 2 ranks, the case checks of `[coupling]`, and the
//! quick Zick & Homsy verification (also with the sphere cut by the partition), and the
//! hard density ratios (near neutral, DKT, buoyant) under the added-mass stabilisation.
//! The quick variants of the ten Cate and DKT validations, and a sphere settling across
//! the partition on 1 and 2 ranks; the quick drag validation; a sphere settling onto a
//! resting one through the last cells of the gap.

mod common;

use common::*;

/// Goal: the coupled loop of paper Fig. 5 runs end to end on one and two ranks with the
/// corrected flux divergence free (Eqs. 42–44), the sphere sinking, and the same
/// trajectory on both rank counts to solver tolerance.
#[test]
fn coarse_settling_sphere_one_and_two_ranks() {
    let d1 = tmpdir("couple1");
    let d2 = tmpdir("couple2");
    let c = settling_case(&d1, "", true);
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

/// Goal: bad `[coupling]` input exits 2 naming the key, and writes nothing.
#[test]
fn coupling_case_checks() {
    let d = tmpdir("couplebad");
    // The case with `coupling` and `[coupling]` replaced by `section` fails naming `key`.
    let rejected = |extra_particles: &str, coupling: bool, section: &str, key: &str| {
        let c = settling_case(&d, extra_particles, coupling);
        let text = std::fs::read_to_string(&c)
            .unwrap()
            .replace("[coupling]", section);
        std::fs::write(&c, text).unwrap();
        let out = meniscus(&["run", &c, "--out", s(&d.join("o"))]);
        assert_eq!(out.status.code(), Some(2));
        assert!(stderr(&out).contains(key), "{key}: {}", stderr(&out));
        assert!(!d.join("o").exists());
    };
    rejected("", false, "", "needs a [coupling] section");
    rejected(
        "fluid_density = 1000.0",
        true,
        "[coupling]",
        "particles.fluid_density",
    );
    // The lubrication section: a smallest gap above the cut-off is named.
    rejected(
        "",
        true,
        "[coupling]\n[coupling.lubrication]\ncutoff = 1e-4\nmin_gap = 1e-3",
        "coupling.lubrication.min_gap",
    );
    // A reference speed must be a speed.
    rejected(
        "",
        true,
        "[coupling]\n[coupling.reference]\nterminal_settling_velocity = -0.1",
        "coupling.reference.terminal_settling_velocity",
    );
    // A reference curve must exist and parse; a gap needs a wall plane to be measured from.
    rejected(
        "",
        true,
        "[coupling]\n[coupling.reference]\nvelocity_curve = \"nowhere.csv\"",
        "coupling.reference.velocity_curve",
    );
    rejected(
        "",
        true,
        &format!(
            "[coupling]\n[coupling.reference]\ngap_curve = \"{}\"",
            root()
                .join("../shared/reference/tencate2002_Re11_6_gap.csv")
                .display()
        ),
        "[[particles.wall]] plane",
    );
    // The retraction is a fraction of a cell.
    rejected(
        "",
        true,
        "[coupling]\nretraction = 0.7",
        "coupling.retraction",
    );
}

/// Goal: the lubrication cut-off defaults to two cells of the resolution around the
/// particles, not of the smallest cell anywhere: the ten Cate E1 case at 4 cells per
/// diameter (3.75 × 3.75 × 3.79 mm cells in the column, flatter ones in the graded
/// layers by the bottom) gets 7.53 mm.
#[test]
fn lubrication_cutoff_is_two_cells_around_the_particle() {
    let d = tmpdir("lub-cutoff");
    let text = std::fs::read_to_string(root().join("cases/ten-cate/e1.toml"))
        .unwrap()
        .replace(
            "../../meshes/settling_graded.geo",
            s(&root().join("meshes/settling_graded.geo")),
        )
        .replace(
            "../../../shared/reference/",
            &format!("{}/", root().join("../shared/reference").display()),
        )
        .replace("h = 0.0015,", "h = 0.00375,")
        .replace("end_time = 4.1", "end_time = 0.002")
        .replace("[coupling]\n", "[coupling]\n[coupling.lubrication]\n");
    let c = d.join("case.toml");
    std::fs::write(&c, text).unwrap();
    let out = meniscus(&["run", s(&c), "--out", s(&d.join("o"))]);
    run_ok(&out, &d.join("o"));
    let log = stderr(&out);
    let cutoff: f64 = log
        .split("lubrication correction below a gap of ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("{log}"));
    // 3.75 mm across, 3.79 mm along the column (39 layers over 148 mm).
    assert!((cutoff - 7.53e-3).abs() < 0.05e-3, "{cutoff}");
}

/// Runs `meniscus validate NAME --quick` into `dir`, asserts it passed, and returns the
/// rows of its validation.json.
fn quick_validation(name: &str, dir: &std::path::Path) -> Vec<serde_json::Value> {
    let out = meniscus(&[
        "validate",
        name,
        "--quick",
        "--out",
        s(&dir.join("v")),
        "--cases",
        s(&root().join("cases")),
    ]);
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("v/validation.json")).unwrap())
            .unwrap();
    assert_eq!(json["pass"], true);
    json["rows"].as_array().unwrap().clone()
}

/// Goal: the resolved coupling reproduces Stokes flow through a cubic array of spheres
/// (Zick & Homsy 1982) at 6 cells per diameter within the validation's tolerance (3 %
/// on the superficial velocity, 2 % on the force against the momentum balance), and the
/// paper's un-forced coupling is reported beside it.
#[test]
fn zick_homsy_quick_validation_passes() {
    let d = tmpdir("zh-quick");
    let rows = quick_validation("zick-homsy", &d);
    let err = |label: &str| {
        rows.iter()
            .find(|r| r["label"].as_str().unwrap().starts_with(label))
            .map(|r| r["error"].as_f64().unwrap())
            .unwrap_or_else(|| panic!("no row {label}"))
    };
    assert!(err("U_s, 6.0") < 0.03);
    assert!(err("fluid force, 6.0") < 0.02);
    // The coupling as printed in the paper leaks through the sphere at this step.
    assert!(err("U_s, paper") > 3.0 * err("U_s, 6.0"));
    assert!(d.join("v/zick_homsy.png").exists());
}

/// Goal: the forcing is the same when the partition boundary cuts through the sphere:
/// 1 and 2 ranks give the same flow through the cubic array to solver tolerance.
#[test]
fn zick_homsy_sphere_across_the_partition_one_and_two_ranks() {
    let d = tmpdir("zh-ranks");
    let text = std::fs::read_to_string(root().join("cases/zick-homsy/case.toml"))
        .unwrap()
        .replace("N = 16", "N = 12")
        .replace("end_time = 1.2", "end_time = 0.1")
        .replace("../../meshes/", &format!("{}/meshes/", root().display()));
    let c = d.join("case.toml");
    std::fs::write(&c, text).unwrap();
    let s1 = run_ok(
        &meniscus(&["run", s(&c), "--out", s(&d.join("o1"))]),
        &d.join("o1"),
    );
    let s2 = run_ok(
        &mpirun(2, &["run", s(&c), "--out", s(&d.join("o2"))]),
        &d.join("o2"),
    );
    let (u1, u2) = (metric(&s1, "mean_ux"), metric(&s2, "mean_ux"));
    assert!(
        u1 > 0.0 && (u1 - u2).abs() < 1e-6 * u1,
        "1 rank {u1}, 2 ranks {u2}"
    );
    let (f1, f2) = (
        metric(&s1, "particle0_fluid_fx"),
        metric(&s2, "particle0_fluid_fx"),
    );
    assert!(
        (f1 - f2).abs() < 1e-6 * f1.abs(),
        "1 rank {f1}, 2 ranks {f2}"
    );
}

/// The committed settling-stability case with the particle density and end time set, at
/// 6 cells per diameter; returns the sphere's vertical velocity at each written ms.
fn settling_velocities(name: &str, density: f64, virtual_mass: f64) -> Vec<f64> {
    let d = tmpdir(name);
    let text = std::fs::read_to_string(root().join("cases/settling-stability/case.toml"))
        .unwrap()
        .replace(
            "../../meshes/settling_box.geo",
            s(&root().join("meshes/settling_box.geo")),
        )
        .replace("density = 3000.0", &format!("density = {density:.1}"))
        .replace(
            "end_time = 0.01",
            "end_time = 0.006\nwrite_interval = 0.001",
        )
        .replace(
            "\n[coupling]\n",
            &format!("\n[coupling]\nvirtual_mass = {virtual_mass:.1}\n"),
        )
        + "\n[output]\nfields = false\n";
    let c = d.join("case.toml");
    std::fs::write(&c, text).unwrap();
    let out = meniscus(&[
        "run",
        s(&c),
        "--param",
        "h=0.000333",
        "--out",
        s(&d.join("o")),
    ]);
    run_ok(&out, &d.join("o"));
    let csv = std::fs::read_to_string(d.join("o/particles.csv")).unwrap();
    csv.lines()
        .skip(1)
        .map(|l| l.split(',').nth(7).unwrap().parse::<f64>().unwrap())
        .collect()
}

/// Goal (issue 5, hard cases): with the added-mass stabilisation a sphere settles or
/// rises without oscillation at density ratios where the explicit fluid force alone
/// diverges (it did at 1.5 and below): near neutral (1.01), the DKT ratio (1.14) and a
/// buoyant sphere (0.5). In this Stokes regime (Re < 0.01) the velocity is linear in
/// the net weight, so the three must stand in the ratio of (ρp − ρf), to 2 %; the
/// approach to the terminal velocity must be monotone (no sign change of the increments
/// after the first ms) and bounded.
#[test]
fn near_neutral_and_buoyant_spheres_settle_and_rise_stably() {
    let series: Vec<(f64, Vec<f64>)> = [1010.0, 1140.0, 500.0]
        .iter()
        .map(|&rho| (rho, settling_velocities(&format!("stab{rho}"), rho, 1.0)))
        .collect();
    let last = |v: &Vec<f64>| *v.last().unwrap();
    let buoyant = &series[2].1;
    for (rho, v) in &series {
        assert!(v.len() >= 6, "{rho}: {v:?}");
        assert!(
            v.iter().all(|x| x.is_finite() && x.abs() < 0.01),
            "{rho}: {v:?}"
        );
        let sign = (rho - 1000.0).signum();
        for w in v[1..].windows(2) {
            assert!(
                -sign * (w[1] - w[0]) >= -1e-3 * last(v).abs(),
                "{rho}: not monotone {v:?}"
            );
        }
        let expected = last(buoyant) * (rho - 1000.0) / (500.0 - 1000.0);
        assert!(
            (last(v) - expected).abs() < 0.02 * expected.abs(),
            "{rho}: {} vs {expected} from the buoyant sphere",
            last(v)
        );
    }
    assert!(last(buoyant) > 5e-4, "rises: {buoyant:?}");
}

/// Goal (issue 5): the quick ten Cate variant — experiment E4 (Re 31.9) at 4 cells per
/// diameter through its acceleration phase (0.4 s) — follows the measured velocity
/// curve within 10 % of the peak velocity (RMS over the measured points and at the end),
/// with the added-mass stabilisation at ρp/ρf = 1.17, and writes its plots.
#[test]
fn ten_cate_quick_validation_passes() {
    let d = tmpdir("tc-quick");
    let rows = quick_validation("ten-cate", &d);
    assert_eq!(rows.len(), 2, "{rows:?}");
    for r in &rows {
        assert!(r["error"].as_f64().unwrap() < 0.10, "{r}");
    }
    assert!(d.join("v/ten_cate_velocity.png").exists());
    assert!(d.join("v/ten_cate_gap.png").exists());
}

/// Goal (issue 5): the quick drag validation — paper Table 3 case 1 (μ = 2.5 Pa s,
/// Re 0.0014), 5 cells per diameter, to 0.05 s — settles within 10 % of the Brown &
/// Lawler terminal velocity times the stated (body-fitted) wall factor of the 20 mm box,
/// has stopped accelerating (change over the last fifth below 2 %), reports Di Felice's
/// correction, the body-fitted run in the same box, the raw C_d and the paper's Table 4
/// beside it, and writes its plots.
#[test]
fn drag_quick_validation_passes() {
    let d = tmpdir("drag-quick");
    let rows = quick_validation("drag", &d);
    assert_eq!(rows.len(), 7, "{rows:?}");
    assert!(
        rows[0]["label"]
            .as_str()
            .unwrap()
            .contains("body-fitted wall factor"),
        "{}",
        rows[0]
    );
    assert!(rows[0]["error"].as_f64().unwrap() < 0.10, "{}", rows[0]);
    let row = |part: &str| {
        rows.iter()
            .find(|r| r["label"].as_str().unwrap().contains(part))
            .unwrap_or_else(|| panic!("no row with `{part}`: {rows:?}"))
    };
    for part in [
        "Di Felice",
        "OpenFOAM in the same 20 mm duct",
        "raw",
        "Table 4",
    ] {
        row(part);
    }
    let steady = row("change over the last");
    assert!(steady["error"].as_f64().unwrap() < 0.02, "{steady}");
    for png in ["drag.png", "drag_velocity.png"] {
        assert!(d.join("v").join(png).exists(), "{png}");
    }
}

/// Goal (issue 5): the quick drafting-kissing-tumbling validation — two 1.67 mm spheres of
/// 1500 kg/m³ in water, 6 cells per diameter, to 0.1 s — follows the digitised reference
/// curves of both spheres within 10 % of the trailing sphere's peak speed (RMS), with the
/// drafting visible (the trailing sphere the faster at the end), and writes its plots.
#[test]
fn dkt_quick_validation_passes() {
    let d = tmpdir("dkt-quick");
    let rows = quick_validation("dkt", &d);
    assert_eq!(rows.len(), 4, "{rows:?}");
    for r in &rows[..2] {
        assert!(r["error"].as_f64().unwrap() < 0.10, "{r}");
    }
    assert!(rows[2]["value"].as_f64().unwrap() > 0.0, "{}", rows[2]);
    for png in ["dkt_velocity.png", "dkt_position.png", "dkt_path.png"] {
        assert!(d.join("v").join(png).exists(), "{png}");
    }
}

/// The settling-stability case with two 2 mm spheres of 1500 kg/m³, one resting on the
/// bottom wall and one with its centre at `upper`, edited by `edits`, written into `d`.
fn two_spheres(d: &std::path::Path, upper: f64, edits: &[(&str, &str)]) -> String {
    let mut text = std::fs::read_to_string(root().join("cases/settling-stability/case.toml"))
        .unwrap()
        .replace(
            "../../meshes/settling_box.geo",
            s(&root().join("meshes/settling_box.geo")),
        )
        .replace("density = 3000.0", "density = 1500.0")
        .replace(
            "positions = [[0.004, 0.004, 0.008]]",
            &format!("positions = [[0.004, 0.004, 0.001], [0.004, 0.004, {upper}]]"),
        )
        + "\n[output]\nfields = false\n";
    for (from, to) in edits {
        assert!(text.contains(from), "{from}");
        text = text.replace(from, to);
    }
    let c = d.join("case.toml");
    std::fs::write(&c, text).unwrap();
    s(&c).to_string()
}

/// [`two_spheres`] in water (μ = 0.001 Pa s) at 6 cells per diameter, the step adaptive
/// (Courant 0.5) from 5e-4 s, to `end_time`, written every `write_interval`: the upper
/// sphere's centre at `upper` above the resting one, or with `None` a single sphere
/// released with its centre 3 mm above the bottom.
fn in_water(d: &std::path::Path, upper: Option<f64>, end_time: f64, write_interval: f64) -> String {
    let time = format!(
        "end_time = {end_time}\ndt = 5e-4\nmax_courant = 0.5\nwrite_interval = {write_interval}"
    );
    let mut edits = vec![
        ("h = 0.00025", "h = 0.000333"),
        ("viscosity = 0.5", "viscosity = 0.001"),
        ("end_time = 0.01\ndt = 2e-4", time.as_str()),
    ];
    if upper.is_none() {
        edits.push((
            "[[0.004, 0.004, 0.001], [0.004, 0.004, 0]]",
            "[[0.004, 0.004, 0.003]]",
        ));
    }
    two_spheres(d, upper.unwrap_or(0.0), &edits)
}

/// Goal (issue 5, hard cases): a sphere resting on the bottom wall with a second one
/// resting on it (two spheres in contact, ρp/ρf = 1.5, the forced regions touching) stay
/// put: no NaN; the speeds, which start like a free sphere's while the soft contacts
/// load, stay below the free settling speed (1.1 mm/s) and decay to under 10 % of it in
/// 4 ms; wall and pair penetrations stay below 1 % of the radius (the DEM's own limit is
/// 25 %). Before the forcing left wall and contact cells free, the resting sphere's
/// velocity grew ×10 per step.
#[test]
fn resting_sphere_and_two_in_contact_stay_at_rest() {
    let d = tmpdir("resting");
    let r = 0.001;
    let c = two_spheres(
        &d,
        3.0 * r,
        &[(
            "end_time = 0.01",
            "end_time = 0.004\nwrite_interval = 0.0002",
        )],
    );
    let out = meniscus(&["run", &c, "--param", "h=0.000333", "--out", s(&d.join("o"))]);
    run_ok(&out, &d.join("o"));
    let rows = particle_rows(&d.join("o/particles.csv"));
    assert!(rows.len() >= 10, "{} rows", rows.len());
    let free_speed = 1.1e-3;
    let track = pair_track(&rows, r);
    for (k, p) in track.iter().enumerate() {
        let limit = if k + 1 == track.len() {
            0.1 * free_speed
        } else {
            free_speed
        };
        p.assert_bounded(limit, 0.01 * r);
    }
}

/// Two spheres (ids 0 below, 1 above) at one written time.
struct Pair {
    t: f64,
    /// Speeds [m/s].
    speed: [f64; 2],
    /// Surface gap of sphere 0 to the bottom wall z = 0 [m].
    wall_gap: f64,
    /// Surface gap between the two [m].
    gap: f64,
}

impl Pair {
    /// Both speeds below `speed` [m/s], wall and pair penetration below `depth` [m].
    fn assert_bounded(&self, speed: f64, depth: f64) {
        for (i, s) in self.speed.iter().enumerate() {
            assert!(*s < speed, "t = {}: particle {i} at {s} m/s", self.t);
        }
        assert!(
            -self.wall_gap < depth,
            "wall penetration {} at t = {}",
            -self.wall_gap,
            self.t
        );
        assert!(
            -self.gap < depth,
            "pair penetration {} at t = {}",
            -self.gap,
            self.t
        );
    }
}

/// The pair of radius `r` at every written time of `rows` (no NaN anywhere).
fn pair_track(rows: &[Vec<f64>], r: f64) -> Vec<Pair> {
    rows.chunks(2)
        .map(|t| {
            let (a, b) = if t[0][1] == 0.0 {
                (&t[0], &t[1])
            } else {
                (&t[1], &t[0])
            };
            for p in [a, b] {
                assert!(p.iter().all(|x| x.is_finite()), "{p:?}");
            }
            let speed = |p: &[f64]| (p[5] * p[5] + p[6] * p[6] + p[7] * p[7]).sqrt();
            let centres =
                ((b[2] - a[2]).powi(2) + (b[3] - a[3]).powi(2) + (b[4] - a[4]).powi(2)).sqrt();
            Pair {
                t: a[0],
                speed: [speed(a), speed(b)],
                wall_gap: a[4] - r,
                gap: centres - 2.0 * r,
            }
        })
        .collect()
}

/// The rows of a `particles.csv`: time, id, x, y, z, vx, vy, vz.
fn particle_rows(csv: &std::path::Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(csv)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').take(8).map(|x| x.parse().unwrap()).collect())
        .collect()
}

/// Goal (issue 5, hard cases): a sphere settling in water (2 mm, 1500 kg/m³, 6 cells per
/// diameter) onto one resting on the bottom wall passes through the last cells of the gap
/// into DEM contact: the interface cells within two cells of the other sphere are left
/// unforced (`forcing::GAP_CELLS`). Without that rule the fluid between the two forced
/// bands is held rigid: the sphere stalls 0.3 d above the other at 3 mm/s (measured; in
/// the DKT pair, both free, the same bridge threw them apart at 1.2 m/s). Checked: no NaN,
/// speeds below 0.1 m/s (it arrives at 0.05 m/s), contact (surface gap below 1 % of the
/// radius) within 0.04 s, pair and wall penetration below 2 % of the radius.
#[test]
fn a_sphere_settles_onto_a_resting_one_through_the_gap() {
    let d = tmpdir("gap-approach");
    let r = 0.001;
    let c = in_water(&d, Some(4.0 * r), 0.04, 0.001);
    let out = meniscus(&["run", &c, "--out", s(&d.join("o"))]);
    run_ok(&out, &d.join("o"));
    let rows = particle_rows(&d.join("o/particles.csv"));
    assert!(rows.len() >= 60, "{} rows", rows.len());
    let mut contact = None;
    for p in pair_track(&rows, r) {
        p.assert_bounded(0.1, 0.02 * r);
        if p.gap < 0.01 * r && contact.is_none() {
            contact = Some(p.t);
        }
    }
    assert!(
        contact.is_some(),
        "the upper sphere never reached the resting one"
    );
}

/// Goal: the peak settling velocity a run reports is that of the resolved settling: the
/// last two cells above a wall (the unresolved gap, where the forcing leaves the wall
/// cells free and the sphere falls almost unresisted) do not count. A 2 mm sphere of
/// 1500 kg/m³ in water, 6 cells per diameter, released one diameter above the bottom:
/// the reported peak lies below the speed it reaches in those last cells, and at most
/// the largest written speed above them (plus what the steps between writes add).
#[test]
fn peak_settling_velocity_leaves_out_the_unresolved_gap() {
    let d = tmpdir("peak-wall");
    let (r, h) = (0.001, 0.000333);
    let c = in_water(&d, None, 0.055, 0.001);
    let out = meniscus(&["run", &c, "--out", s(&d.join("o"))]);
    let summary = run_ok(&out, &d.join("o"));
    let peak = metric(&summary, "particle0_peak_settling_velocity");
    let rows = particle_rows(&d.join("o/particles.csv"));
    let above = |p: &&Vec<f64>| p[4] - r >= 2.0 * h;
    let resolved = rows.iter().filter(above).map(|p| -p[7]).fold(0.0, f64::max);
    let last_cells = rows
        .iter()
        .filter(|p| !above(p))
        .map(|p| -p[7])
        .fold(0.0, f64::max);
    assert!(last_cells > 1.03 * resolved, "{last_cells} vs {resolved}");
    assert!(
        peak < last_cells && peak <= 1.01 * resolved,
        "{peak}: {resolved}, {last_cells}"
    );
}

/// Goal (issue 5, hard cases: a sphere resting on the bottom wall): a 2 mm sphere of
/// 1500 kg/m³ landing on the wall in water (6 cells per diameter, no lubrication, DEM
/// restitution 0.5) bounces a few times, each lower, and comes to rest: no NaN, wall
/// penetration below 1 % of the radius, speeds below the 0.06 m/s it lands with, and at
/// rest (below 1e-5 m/s) from 0.22 s. Measured: lands at 0.05 s, at rest (1e-9 m/s) from
/// 0.21 s. When the virtual-mass term took only the non-contact acceleration, the fluid's
/// late answer to each rebound threw it back at the wall every step: ±4 mm/s for good.
#[test]
fn a_sphere_landing_in_water_comes_to_rest() {
    let d = tmpdir("landing");
    let r = 0.001;
    let c = in_water(&d, None, 0.24, 0.002);
    let out = meniscus(&["run", &c, "--out", s(&d.join("o"))]);
    run_ok(&out, &d.join("o"));
    let rows = particle_rows(&d.join("o/particles.csv"));
    assert!(rows.len() >= 100, "{} rows", rows.len());
    let mut landed = None;
    for p in &rows {
        assert!(p.iter().all(|x| x.is_finite()), "{p:?}");
        let speed = (p[5] * p[5] + p[6] * p[6] + p[7] * p[7]).sqrt();
        assert!(speed < 0.07, "t = {}: {speed} m/s", p[0]);
        assert!(
            r - p[4] < 0.01 * r,
            "t = {}: penetration {}",
            p[0],
            r - p[4]
        );
        // The first rebound: only the wall turns it.
        if p[7] > 0.0 && landed.is_none() {
            landed = Some(p[0]);
        }
        if p[0] >= 0.22 {
            assert!(speed < 1e-5, "t = {}: still moving at {speed} m/s", p[0]);
        }
    }
    assert!(
        landed.is_some_and(|t| (0.04..0.07).contains(&t)),
        "landed at {landed:?}"
    );
}

/// Goal: a sphere settling through the plane between two ranks' parts of the mesh (PT-Scotch
/// cuts the 10 x 10 x 40 mm box across its length) moves exactly as on one rank: position
/// and velocity at every written time agree to solver tolerance, before, while and after
/// it is cut by the partition.
#[test]
fn sphere_settling_across_the_partition_one_and_two_ranks() {
    let d = tmpdir("cross-ranks");
    // The coarse settling case, twice as tall, less viscous, for 60 steps from higher up.
    let c = std::path::PathBuf::from(settling_case(&d, "", true));
    let mut text = std::fs::read_to_string(&c).unwrap();
    for (from, to) in [
        ("Lz = 0.02,", "Lz = 0.04,"),
        ("viscosity = 0.5\n", "viscosity = 0.05\n"),
        (
            "-9.81]\n[time]",
            "-9.81]\ninitial_pressure = \"-1000*9.81*z\"\n[time]",
        ),
        (
            "end_time = 0.002\ndt = 2e-4\n",
            "end_time = 0.12\ndt = 2e-3\nwrite_interval = 0.01\n[output]\nfields = false\n",
        ),
        (
            "[[0.005, 0.005, 0.012]]",
            "[[0.005, 0.005, 0.0235]]\n[particles.output]\nxdmf = false",
        ),
    ] {
        assert!(text.contains(from), "`{from}` not in the coarse case");
        text = text.replacen(from, to, 1);
    }
    std::fs::write(&c, text).unwrap();
    run_ok(
        &meniscus(&["run", s(&c), "--out", s(&d.join("o1"))]),
        &d.join("o1"),
    );
    let s2 = run_ok(
        &mpirun(2, &["run", s(&c), "--out", s(&d.join("o2"))]),
        &d.join("o2"),
    );
    // Where the two parts meet along z.
    let parts = s2["partition"]
        .as_array()
        .expect("partition in summary.json");
    assert_eq!(parts.len(), 2);
    let z = |p: &serde_json::Value, k: &str| p[k][2].as_f64().unwrap();
    let (lower, upper) = if z(&parts[0], "max") < z(&parts[1], "max") {
        (&parts[0], &parts[1])
    } else {
        (&parts[1], &parts[0])
    };
    let cut = 0.5 * (z(lower, "max") + z(upper, "min"));
    assert!(
        z(lower, "max") < z(upper, "min") + 1e-12 && (0.015..0.025).contains(&cut),
        "the parts should meet across z: {parts:?}"
    );
    let rows = |dir: &str| -> Vec<Vec<f64>> {
        std::fs::read_to_string(d.join(dir).join("particles.csv"))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').take(8).map(|x| x.parse().unwrap()).collect())
            .collect()
    };
    let (r1, r2) = (rows("o1"), rows("o2"));
    assert_eq!(r1.len(), r2.len());
    assert!(r1.len() >= 9, "{} rows", r1.len());
    let (z0, z1) = (r1[0][4], r1.last().unwrap()[4]);
    let radius = 0.0015;
    // Wholly above the cut at the start, wholly below it at the end.
    assert!(
        z0 - radius > cut && z1 + radius < cut,
        "z from {z0} to {z1}, cut at {cut}"
    );
    let vmax = r1.iter().map(|r| r[7].abs()).fold(0.0, f64::max);
    for (a, b) in r1.iter().zip(&r2) {
        for k in 2..5 {
            assert!(
                (a[k] - b[k]).abs() < 1e-9,
                "t = {}: x{} {} vs {}",
                a[0],
                k - 2,
                a[k],
                b[k]
            );
        }
        for k in 5..8 {
            assert!(
                (a[k] - b[k]).abs() < 1e-6 * vmax,
                "t = {}: v{} {} vs {}",
                a[0],
                k - 5,
                a[k],
                b[k]
            );
        }
    }
}
