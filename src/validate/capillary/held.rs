//! The sphere held across the interface (`held_spheres`) and at the height of its
//! largest push and pull (`pushed_and_pulled`), against `float_fixed_sphere_force.csv`,
//! `float_bo0_limits.csv` and the exact axisymmetric meniscus.

use super::{bond_is, case_text, edits, force_label, volume_row, wetting_edit, Part};
use crate::case::Case;
use crate::observe::young_laplace::HeldMeniscus;
use crate::validate::dem::Row;
use crate::validate::{get, table};

/// A held sphere's run read back: the box's image shift [R], the centre's height above
/// the far-field level less that shift (the level an isolated sphere would see) [R], and
/// the vertical capillary force [2πσR].
fn held_reading(m: &crate::effect::Metrics, what: &str) -> Result<(f64, f64, f64), String> {
    let shift = get(m, "far_field_image_shift", what)?;
    let height = get(m, "particle0_height_above_far_field", what)? - shift;
    let capillary = get(m, "particle0_capillary_fz", what)? / (2.0 * std::f64::consts::PI);
    Ok((shift, height, capillary))
}

/// Cells per sphere radius of the held sphere.
pub(super) const N_HELD: u32 = 4;

/// The held sphere case's end time, which [`held_spheres`] edits per run.
const END: &str = "end_time = 16.0";

/// The sphere held across the interface (`cases/capillary/held_sphere.toml`, Bond 0.1):
/// its vertical capillary force, and its fluid load less that (the pressure force, the
/// sphere at rest), against `float_fixed_sphere_force.csv`'s `F_cap` and `F_press`
/// interpolated linearly at the measured centre height above the far-field level less
/// the box's image shift (the level an isolated sphere would see), 0.05 × 2πσR; the
/// capillary torque zero by symmetry; the meniscus's rise 1.5 and 3 R from the axis
/// against the exact meniscus at that height ([`HeldMeniscus`]; 0.05 R, the table's
/// tolerance for the contact line); the load's change over the run's last fifth;
/// the extension's volume error. At 90° 0.43 and 0.83 R above the initial interface
/// and at 60° 0.1 and 0.87 R below it with Model B, at 60° and 0.1 R below with Model A,
/// with the filtered force; at 90° 0.43 and 0.83 R above and at 60° 0.1 R below with
/// the contact-line force with the angle in the curvature (`ccf-ghosts`,
/// [`wetting_edit`]); at 90° and 0.43 R also at 3 cells per radius (the error falls
/// with resolution). To t = 16, the contact-line force's 90° runs to t = 32.
/// `--quick`: 90°, 0.43 R.
pub(super) fn held_spheres(part: &Part, rows: &mut Vec<Row>) -> Result<(), String> {
    let Part {
        out,
        cases,
        reference,
        quick,
        run_case,
        ..
    } = *part;
    let bond = 0.1;
    let forces = crate::validate::table_where(
        reference,
        "float_fixed_sphere_force.csv",
        &[
            "theta_deg",
            "zs_over_R",
            "Fcap_over_2pi_sigma_R",
            "Fpress_over_2pi_sigma_R",
        ],
        |header, cells| bond_is(header, cells, bond),
    )?;
    let (path, text) = case_text(cases, "capillary/held_sphere.toml")?;
    // (angle, model, force, centre above the initial flat interface [R], cells per radius,
    // end time); `ccf-ghosts`: the contact-line force with the angle in the curvature
    // ([`wetting_edit`]). Its 90° runs go to t = 32: there the contact line moves a cell
    // near t = 14 and the load relaxes over some 6 s (0.088 × 2πσR over the last fifth
    // of t = 16 at 0.43 R).
    edits(&path, &text, &[END])?;
    let runs: &[(u32, &str, &str, f64, u32, f64)] = if quick {
        &[(90, "b", "csf", 0.43, N_HELD, 16.0)]
    } else {
        &[
            (90, "b", "csf", 0.43, N_HELD, 16.0),
            (90, "b", "csf", 0.83, N_HELD, 16.0),
            (60, "b", "csf", -0.1, N_HELD, 16.0),
            (60, "a", "csf", -0.1, N_HELD, 16.0),
            (60, "b", "csf", -0.87, N_HELD, 16.0),
            (90, "b", "csf", 0.43, 3, 16.0),
            (90, "b", "ccf-ghosts", 0.43, N_HELD, 32.0),
            (90, "b", "ccf-ghosts", 0.83, N_HELD, 32.0),
            (60, "b", "ccf-ghosts", -0.1, N_HELD, 16.0),
        ]
    };
    let two_pi = 2.0 * std::f64::consts::PI;
    // The capillary force's error of each run, by its row in `runs`.
    let mut errors = Vec::new();
    for &(theta, model, force, zs, n, end) in runs {
        // The table's rows at this angle, by height: (z_s, F_cap, F_press).
        let mut curve: Vec<(f64, f64, f64)> = forces
            .iter()
            .filter(|r| (r[0] - theta as f64).abs() < 1e-9)
            .map(|r| (r[1], r[2], r[3]))
            .collect();
        curve.sort_by(|a, b| a.0.total_cmp(&b.0));
        let at = |z: f64, pick: fn(&(f64, f64, f64)) -> f64| {
            let series: Vec<(f64, f64)> = curve.iter().map(|r| (r.0, pick(r))).collect();
            crate::io::reference::interpolate(&series, z).ok_or_else(|| {
                format!(
                    "float_fixed_sphere_force.csv: height {z:.3} R outside the rows at \
                     B = {bond}, {theta} deg"
                )
            })
        };
        let edited = wetting_edit(
            &text,
            ("contact_angle = 90.0", theta),
            ("positions = [[5.0, 5.0, 3.46]]", [5.0, 5.0, 3.03 + zs]),
            (model, force),
        )
        .replace(END, &format!("end_time = {end:?}"));
        let case = Case::from_str(&path, &edited).map_err(|e| e.to_string())?;
        let tag = format!("held{theta}-{zs}-{model}-{force}-N{n}");
        let (m, wall, cells) = run_case(&case, n, out, &tag)?;
        let what = format!(
            "held sphere, B = {bond}, {theta} deg, model {}, {}, {n} cells per radius \
             ({cells} cells, t = {end})",
            model.to_uppercase(),
            force_label(force)
        );
        let (shift, height, capillary) = held_reading(&m, &what)?;
        let pressure = get(&m, "particle0_fluid_fz", &what)? / two_pi - capillary;
        let what = format!("{what}, {height:.3} R above the far-field level");
        let expected_capillary = at(height, |r| r.1)?;
        errors.push((capillary - expected_capillary).abs());
        for (name, got, expected, wall_s) in [
            ("capillary force F_cap", capillary, expected_capillary, wall),
            (
                "pressure force F_press (fluid load less F_cap)",
                pressure,
                at(height, |r| r.2)?,
                0.0,
            ),
        ] {
            rows.push(Row {
                label: format!(
                    "{what}: vertical {name} [2 pi sigma R] against \
                     float_fixed_sphere_force.csv at that height (the fitted level \
                     raised by the box's image shift {shift:.3} R)"
                ),
                value: got,
                reference: expected,
                error: (got - expected).abs(),
                tolerance: 0.05,
                wall_s,
            });
        }
        let torque = ["x", "y", "z"]
            .iter()
            .map(|a| get(&m, &format!("capillary_torque_{a}"), &what))
            .collect::<Result<Vec<_>, _>>()?
            .iter()
            .map(|t| t * t)
            .sum::<f64>()
            .sqrt()
            / two_pi;
        rows.push(Row {
            label: format!(
                "{what}: capillary torque about the centre [2 pi sigma R^2] (zero by symmetry)"
            ),
            value: torque,
            reference: 0.0,
            error: torque,
            tolerance: 1e-10,
            wall_s: 0.0,
        });
        // The meniscus itself against the exact one at the same height.
        let exact = HeldMeniscus::new(height, (theta as f64).to_radians(), bond.powf(-0.5))
            .ok_or_else(|| format!("{what}: no exact meniscus at this height"))?;
        for ring in ["1.5", "3"] {
            let d: f64 = ring.parse().map_err(|e| format!("{ring}: {e}"))?;
            let got = get(&m, &format!("particle0_meniscus_rise_{ring}r"), &what)?;
            let expected = exact
                .height(d)
                .ok_or_else(|| format!("{what}: {d} R lies inside the contact line"))?;
            rows.push(Row {
                label: format!(
                    "{what}: the meniscus's rise {d} R from the axis above the far field [R] \
                     against the exact axisymmetric Young-Laplace meniscus at that height \
                     (its contact line at {:.1} deg from the bottom pole, {:.3} R up; the \
                     table's 0.05 R for the contact line)",
                    exact.phi.to_degrees(),
                    exact.z_contact
                ),
                value: got,
                reference: expected,
                error: (got - expected).abs(),
                tolerance: 0.05,
                wall_s: 0.0,
            });
        }
        let change = get(&m, "fluid_force_change_last", &what)? / two_pi;
        rows.push(Row {
            label: format!(
                "{what}: the vertical fluid load's largest change over the run's last fifth \
                 [2 pi sigma R] (at rest)"
            ),
            value: change,
            reference: 0.0,
            error: change,
            tolerance: 0.01,
            wall_s: 0.0,
        });
        rows.push(volume_row(&m, &what)?);
    }
    // The same sphere at two resolutions: the capillary force's error falls.
    let key = |r: &(u32, &'static str, &'static str, f64, u32, f64)| (r.0, r.1, r.2, r.3);
    for (coarse, c) in runs.iter().enumerate() {
        let Some(fine) = runs.iter().position(|f| key(f) == key(c) && f.4 > c.4) else {
            continue;
        };
        let (nf, nc) = (runs[fine].4, c.4);
        let (ef, ec) = (errors[fine], errors[coarse]);
        let order = (ec / ef).ln() / (nf as f64 / nc as f64).ln();
        rows.push(Row {
            label: format!(
                "held sphere, {} deg, {} R: the capillary force's error at {nf} cells per \
                 radius less at {nc} [2 pi sigma R] (it falls with resolution; observed \
                 order {order:.2})",
                c.0, c.3
            ),
            value: ef - ec,
            reference: 0.0,
            error: (ef - ec).max(0.0),
            tolerance: 0.0,
            wall_s: 0.0,
        });
    }
    Ok(())
}

/// The largest restoring force (`cases/capillary/held_sphere.toml` at 90°, Bond 0.1):
/// the sphere held at the height where the capillary force of a freely deforming
/// meniscus peaks, pushed 1.6 R below the initial interface and pulled 1.6 R above it,
/// the interface started dipped or raised around it by a Gaussian of 0.9 R (from a flat
/// start the pushed sphere is simply submerged, the pulled one left dry); its vertical
/// capillary force against `float_bo0_limits.csv`'s `F_push_max` and `F_pull_max`
/// (10 %, the table's tolerance), with the exact force at the measured height
/// ([`HeldMeniscus`] at B = 0.1) in the label. With the contact-line force (the
/// defaults: no ghost heights, which the pushed and pulled spheres' 90° does not need)
/// and with Model B's CSF. Not in `--quick`.
pub(super) fn pushed_and_pulled(part: &Part, rows: &mut Vec<Row>) -> Result<(), String> {
    let Part {
        out,
        cases,
        reference,
        quick,
        run_case,
        ..
    } = *part;
    if quick {
        return Ok(());
    }
    let (bond, theta) = (0.1f64, 90u32);
    let limits = table(
        reference,
        "float_bo0_limits.csv",
        None,
        &[
            "theta_deg",
            "F_push_max_over_2pi_sigma_R",
            "F_pull_max_over_2pi_sigma_R",
        ],
    )?;
    let limit = limits
        .iter()
        .find(|r| (r[0] - f64::from(theta)).abs() < 1e-9)
        .ok_or_else(|| format!("float_bo0_limits.csv: no row for {theta} deg"))?;
    let (path, text) = case_text(cases, "capillary/held_sphere.toml")?;
    // (pushed or pulled, centre above the initial interface [R], the interface's Gaussian
    // bump [R], force, the table's largest force)
    for (how, zs, bump, force, largest) in [
        ("pushed", -1.6, -0.9, "ccf", limit[1]),
        ("pulled", 1.6, 0.9, "ccf", -limit[2]),
        ("pushed", -1.6, -0.9, "csf", limit[1]),
        ("pulled", 1.6, 0.9, "csf", -limit[2]),
    ] {
        let edited = wetting_edit(
            &text,
            ("contact_angle = 90.0", theta),
            ("positions = [[5.0, 5.0, 3.46]]", [5.0, 5.0, 3.03 + zs]),
            ("b", force),
        )
        .replace(
            "initial = \"3.03 - z\"",
            &format!("initial = \"3.03 - z + ({bump})*exp(-((x-5)^2+(y-5)^2)/4)\""),
        );
        let case = Case::from_str(&path, &edited).map_err(|e| e.to_string())?;
        let tag = format!("{how}{theta}-{force}-N{N_HELD}");
        let (m, wall, cells) = run_case(&case, N_HELD, out, &tag)?;
        let what = format!(
            "held sphere {how}, B = {bond}, {theta} deg, model B, {}, {N_HELD} cells per \
             radius ({cells} cells)",
            force.to_uppercase()
        );
        let (_, height, capillary) = held_reading(&m, &what)?;
        let exact = HeldMeniscus::new(height, f64::from(theta).to_radians(), bond.powf(-0.5))
            .ok_or_else(|| format!("{what}: no exact meniscus at {height:.3} R"))?;
        rows.push(Row {
            label: format!(
                "{what}, {height:.3} R above the far-field level: vertical capillary force \
                 [2 pi sigma R] against the largest {} force of float_bo0_limits.csv, \
                 relative (the exact meniscus at this height and B = {bond}: {:.3})",
                if how == "pushed" { "push" } else { "pull" },
                exact.force
            ),
            value: capillary,
            reference: largest,
            error: (capillary / largest - 1.0).abs(),
            tolerance: 0.1,
            wall_s: wall,
        });
    }
    Ok(())
}
