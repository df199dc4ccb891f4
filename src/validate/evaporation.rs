//! `meniscus validate evaporation`: the constant-flux mode against the exact laws of
//! `../shared/reference/evap_constant_flux.csv` (issue 26's first rung):
//!
//! - the planar film of `cases/evaporation/film.toml` (the CSV's rows at the paper's
//!   densities, 10 and 1) run to each tabulated time: the height lost and the evaporated
//!   mass per area against the table (tolerance 0.5 %), the gas velocity against the
//!   table's (2 %);
//! - the sphere of `cases/evaporation/sphere.toml` at 5, 8 and 12 cells per radius
//!   (`--quick`: 8): the volume lost against $V_0(R/R_0)^3$ (0.5 % from 8 cells per radius
//!   on), the gas flux out of the band against $u_0A(t)$ (2 %); the face velocities against
//!   the unbounded law are reported (the box's outlets bend the radial stream by a few per
//!   cent).
//!
//! - the vapour mode on the planar layer of `cases/evaporation/arnold.toml` against
//!   `../shared/reference/evap_arnold_1d_planar.csv` (density ratio 10, $B_M = 1$), from
//!   the exact state at t = 0.01 to t = 1 at 10, 20 and 40 cells per unit (`--quick`:
//!   20): the mass flux at t = 1 and every step's from t = 0.1 on (2 %), the recession
//!   $s_0 - s$ from t = 0.01 to 1 (2 %), the largest error of the profile (0.01).
//!
//! - the vapour mode on the spherical drop of `cases/evaporation/d2_sphere.toml` against
//!   the d² law of `../shared/reference/evap_quasisteady_sphere.csv` (case b: Stefan flow,
//!   $B_M = 1$, density ratio 100): the law as implemented against the CSV's rows
//!   (unbounded and $R_\infty = 10$), then $R^2(t)$ of the run within 2 % of $R_0^2$ while
//!   $R \ge 0.3R_0$, at 6 and 8 cells per radius, 4 reported (the drop ends 1.2 cells
//!   per radius; `--quick`: 4, to t = 20); with surface
//!   tension (`d2_sphere_tension.toml`, not in `--quick`) at 6, the liquid's and the
//!   whole flow's largest capillary numbers reported;
//! - the vapour mode on sessile drops (`cases/evaporation/sessile45.toml`, `sessile90.toml`)
//!   against Popov's total rate of `../shared/reference/evap_sessile_total_rate.csv`: the
//!   quarter drop's rate at t = 20 (the liquid 1000 times denser, so the shape holds),
//!   times 4, against $\pi RD\rho_g\ln(1 + B_M)f(\theta)/(1 - C/R_\infty)$ (the box as a
//!   sphere of 26.43, $C = Rf/2$), 3 %; 90° at 6, 45° at 6 (reported: the contact line's
//!   singular flux needs more) and 8 cells per contact radius (`--quick`: 90° at 4).
//!
//! - the vapour mode on drops with surface tension on a pinned contact line
//!   (`cases/evaporation/pinned90.toml` at 8, `pinned45.toml` at 12 cells per radius;
//!   `--quick`: 90° at 6 to t = 2) against the constant-contact-radius history of
//!   `../shared/reference/evap_sessile_ccr_history.csv`: Popov's $f(\theta)$ from his
//!   integral against `evap_sessile_total_rate.csv` (1e-6), the law integrated against
//!   the history (0.01°); from the run's `sessile.csv`, the angle of the cap of the drop's
//!   volume on $R$ against the law in the box (1°), $V/V_0$ (0.02 absolute), the contact
//!   line through the wall layer's section (2 % of $R$), the liquid's mean radial velocity
//!   over the run outward (the coffee-ring flow); the apex's angle and the evaporation
//!   stage's share of the step reported.
//!
//! Every row carries its wall time; `evaporation.png` plots the sphere's error against
//! the cells per radius, `evaporation_vapour.png` the planar layer's errors against the
//! cells per unit length, `evaporation_pinned.png` the pinned drops' angle against τ.

use std::path::Path;

use mpi::topology::SimpleCommunicator;

use super::dem::{finish, Outcome, Row, Validation};
use super::{get, run_case, table};
use crate::case::Case;

/// The validation (rank 0 writes `validation.json` and the plot into `out`).
pub fn run_validation(
    out: &Path,
    cases: &Path,
    quick: bool,
    comm: &SimpleCommunicator,
) -> Result<Validation, String> {
    let (t0, rank, reference) = super::begin(out, cases, comm)?;
    let mut rows = Vec::new();

    // The film at the table's times.
    let film = Case::load(&cases.join("evaporation/film.toml")).map_err(|e| e.to_string())?;
    let ev = film
        .file
        .evaporation
        .as_ref()
        .ok_or("film.toml: no [evaporation]")?;
    let h0 = *ev
        .exact
        .as_ref()
        .ok_or("film.toml: no [evaporation.exact]")?
        .size
        .get_ref();
    let u0 = film_gas_speed(&film)?;
    let film_rows = table(
        &reference,
        "evap_constant_flux.csv",
        Some("example_film_seed_densities"),
        &["t", "h_or_R", "u_gas", "evap_mass_per_area_or_area"],
    )?;
    for r in film_rows {
        let (t, h_ref, u_ref, m_ref) = (r[0], r[1], r[2], r[3]);
        if t <= 0.0 {
            continue;
        }
        let (m, wall, _) = run_case(&film, 20, Some(t), out, &format!("film-t{t}"), comm)?;
        let v0 = get(&m, "liquid_volume", "film")?;
        let v = get(&m, "final_liquid_volume", "film")?;
        let area = v0 / h0;
        rows.push(Row::relative(
            format!("film: height lost by t = {t}"),
            (v0 - v) / area,
            h0 - h_ref,
            0.005,
            wall,
        ));
        rows.push(Row::relative(
            format!("film: evaporated mass per area by t = {t}"),
            get(&m, "evaporated_mass", "film")? / area,
            m_ref,
            0.005,
            0.0,
        ));
        let err = get(&m, "gas_velocity_error", "film")?;
        // The face velocities' largest deviation, as a speed against the table's.
        rows.push(Row::relative(
            format!("film: gas velocity (largest deviation) at t = {t}"),
            u_ref + err * u0,
            u_ref,
            0.02,
            0.0,
        ));
    }

    // The sphere's ladder.
    let sphere = Case::load(&cases.join("evaporation/sphere.toml")).map_err(|e| e.to_string())?;
    let ladder: &[u32] = if quick { &[20] } else { &[12, 20, 30] };
    let mut series = Vec::new();
    for &n in ladder {
        let (m, wall, cells) = run_case(&sphere, n, None, out, &format!("sphere-N{n}"), comm)?;
        let per_r = 0.4 * n as f64;
        let tol = if per_r >= 7.9 { 0.005 } else { f64::INFINITY };
        let row = Row::relative(
            format!("sphere: volume lost, {per_r:.0} cells/R ({cells} cells)"),
            get(&m, "evaporated_volume", "sphere")?,
            get(&m, "evaporated_volume_exact", "sphere")?,
            tol,
            wall,
        );
        series.push((per_r, row.error.max(1e-9)));
        rows.push(row);
        rows.push(Row::relative(
            format!("sphere: gas flux out of the band, {per_r:.0} cells/R"),
            get(&m, "gas_flux", "sphere")?,
            get(&m, "gas_flux_exact", "sphere")?,
            0.02,
            0.0,
        ));
        let u = get(&m, "gas_velocity_error", "sphere")?;
        // Relative to the interface speed u_0: reported, not judged.
        rows.push(Row {
            label: format!("sphere: face velocity vs unbounded law / u_0, {per_r:.0} cells/R"),
            value: u,
            reference: 0.0,
            error: u,
            tolerance: f64::INFINITY,
            wall_s: 0.0,
        });
    }
    // The vapour mode: the planar layer from the exact state at t = 0.01 to t = 1.
    let arnold = Case::load(&cases.join("evaporation/arnold.toml")).map_err(|e| e.to_string())?;
    let history = table(
        &reference,
        "evap_arnold_1d_planar.csv",
        Some("history"),
        &["t", "mdot_s", "s_minus_s0"],
    )?;
    let at = |t: f64| {
        history
            .iter()
            .find(|r| (r[0] - t).abs() < 1e-12)
            .map(|r| (r[0], r[1], r[2]))
            .ok_or(format!(
                "evap_arnold_1d_planar.csv: no history row at t = {t}"
            ))
    };
    let (start, end) = (at(0.01)?, at(1.0)?);
    let ladder: &[u32] = if quick { &[20] } else { &[10, 20, 40] };
    let (mut flux_series, mut recession_series, mut profile_series) =
        (Vec::new(), Vec::new(), Vec::new());
    for &n in ladder {
        let (m, wall, cells) = run_case(&arnold, n, None, out, &format!("arnold-N{n}"), comm)?;
        let flux = Row::relative(
            format!("planar vapour: mass flux at t = 1, N = {n} ({cells} cells)"),
            get(&m, "vapour_mass_flux", "arnold")?,
            end.1,
            0.02,
            wall,
        );
        let worst = get(&m, "vapour_mass_flux_error", "arnold")?;
        let worst = Row {
            label: format!(
                "planar vapour: mass flux, largest error of a step from t = 0.1, N = {n}"
            ),
            value: worst,
            reference: 0.0,
            error: worst,
            tolerance: 0.02,
            wall_s: 0.0,
        };
        let recession = Row::relative(
            format!("planar vapour: recession s0 - s from t = 0.01 to 1, N = {n}"),
            get(&m, "interface_recession", "arnold")?,
            start.2 - end.2,
            0.02,
            0.0,
        );
        let profile = get(&m, "vapour_profile_error", "arnold")?;
        let profile = Row {
            label: format!("planar vapour: largest |Y - exact| at t = 1, N = {n} (absolute)"),
            value: profile,
            reference: 0.0,
            error: profile,
            tolerance: 0.01,
            wall_s: 0.0,
        };
        flux_series.push((n as f64, worst.error.max(1e-9)));
        recession_series.push((n as f64, recession.error.max(1e-9)));
        profile_series.push((n as f64, profile.error.max(1e-9)));
        rows.extend([flux, worst, recession, profile]);
    }
    // The d2 law as implemented against the CSV (R0 1, D 1, rho_g/rho_l 1/100, ln 2),
    // unbounded and at R_inf = 10, while R >= 0.3 (and not gone).
    let k = 2.0 * 1.0 * std::f64::consts::LN_2 / 100.0;
    let mut law = 0.0_f64;
    let d2_rows = table(
        &reference,
        "evap_quasisteady_sphere.csv",
        Some("b_stefan_flow"),
        &["t", "R_unbounded", "R_confined"],
    )?;
    for r in d2_rows {
        let t = r[0];
        for (inv, r) in [(0.0, r[1]), (0.1, r[2])] {
            if r >= 0.3 {
                let got = crate::evaporation::vapour::d2_law_radius(1.0, inv, k, t);
                law = law.max((got * got - r * r).abs());
            }
        }
    }
    rows.push(Row {
        label: "d2 law as implemented vs evap_quasisteady_sphere.csv (case b, R^2 / R0^2)".into(),
        value: law,
        reference: 0.0,
        error: law,
        tolerance: 1e-6,
        wall_s: 0.0,
    });
    let d2 = Case::load(&cases.join("evaporation/d2_sphere.toml")).map_err(|e| e.to_string())?;
    let (ladder, end): (&[u32], Option<f64>) = if quick {
        (&[4], Some(20.0))
    } else {
        (&[4, 6, 8], None)
    };
    let mut d2_series = Vec::new();
    for &n in ladder {
        let (m, wall, cells) = run_case(&d2, n, end, out, &format!("d2-N{n}"), comm)?;
        let e = get(&m, "radius_squared_error", "d2 sphere")?;
        let until = get(&m, "radius_compared_to", "d2 sphere")?;
        // The full run ends with the drop 0.3 R0 across: at 4 cells per R0, 1.2 cells
        // per radius, the ladder's coarse end (reported; the quick run stops at t = 20).
        let coarse = n == 4 && !quick;
        rows.push(Row {
            label: format!(
                "d2 sphere: largest |R^2 - R^2_exact| / R0^2 to t = {until:.1}, {n} cells/R \
                 ({cells} cells){}",
                if coarse {
                    " (the drop ends 1.2 cells per radius; reported)"
                } else {
                    ""
                }
            ),
            value: e,
            reference: 0.0,
            error: e,
            tolerance: if coarse { f64::INFINITY } else { 0.02 },
            wall_s: wall,
        });
        d2_series.push((n as f64, e.max(1e-9)));
    }
    // The same drop with surface tension: the d2 law through the spurious currents.
    if !quick {
        let case = Case::load(&cases.join("evaporation/d2_sphere_tension.toml"))
            .map_err(|e| e.to_string())?;
        let n = 6;
        let (m, wall, cells) = run_case(&case, n, None, out, &format!("d2-tension-N{n}"), comm)?;
        let e = get(&m, "radius_squared_error", "d2 sphere with surface tension")?;
        let until = get(&m, "radius_compared_to", "d2 sphere with surface tension")?;
        let what = format!(
            "d2 sphere with surface tension (sigma 1, Oh 0.01), {n} cells/R ({cells} cells)"
        );
        rows.push(Row {
            label: format!("{what}: largest |R^2 - R^2_exact| / R0^2 to t = {until:.1}"),
            value: e,
            reference: 0.0,
            error: e,
            tolerance: 0.02,
            wall_s: wall,
        });
        for (key, what_ca) in [
            (
                "capillary_number_liquid_max",
                "the liquid's largest capillary number mu_l |u| / sigma (its spurious currents; reported)",
            ),
            (
                "capillary_number_max",
                "the whole flow's largest capillary number (the Stefan flow in the gas included; reported)",
            ),
        ] {
            let ca = get(&m, key, "d2 sphere with surface tension")?;
            rows.push(Row {
                label: format!("{what}: {what_ca}"),
                value: ca,
                reference: 0.0,
                error: ca,
                tolerance: f64::INFINITY,
                wall_s: 0.0,
            });
        }
    }
    // Sessile drops: the total rate against Popov's.
    let b: f64 = 0.02 / 0.98;
    let popov = table(
        &reference,
        "evap_sessile_total_rate.csv",
        None,
        &["theta_deg", "f_popov"],
    )?;
    let runs: &[(u32, u32)] = if quick {
        &[(90, 4)]
    } else {
        &[(90, 6), (45, 6), (45, 8)]
    };
    for &(theta, n) in runs {
        let case = Case::load(&cases.join(format!("evaporation/sessile{theta}.toml")))
            .map_err(|e| e.to_string())?;
        let f = popov
            .iter()
            .find(|r| r[0] == theta as f64)
            .map(|r| r[1])
            .ok_or(format!(
                "evap_sessile_total_rate.csv: no row at {theta} deg"
            ))?;
        let exact = std::f64::consts::PI * (1.0 + b).ln() * f / (1.0 - 0.5 * f / 26.43);
        let (m, wall, cells) =
            run_case(&case, n, None, out, &format!("sessile{theta}-N{n}"), comm)?;
        // Below 90 deg the flux is singular at the contact line: the tolerance holds
        // from 8 cells per contact radius (6 is reported).
        let tol = if theta >= 90 || n >= 8 {
            0.03
        } else {
            f64::INFINITY
        };
        rows.push(Row::relative(
            format!("sessile {theta} deg: total rate at t = 20, {n} cells/R ({cells} cells)"),
            4.0 * get(&m, "evaporation_rate", "sessile")?,
            exact,
            tol,
            wall,
        ));
    }
    // Pinned drops: theta(tau) and V(tau) against the constant-contact-radius history.
    let mut f_error = 0.0_f64;
    for r in &popov {
        f_error = f_error.max((popov_f(r[0].to_radians()) - r[1]).abs() / r[1]);
    }
    rows.push(Row {
        label: "Popov's f(theta) as implemented vs evap_sessile_total_rate.csv (relative)".into(),
        value: f_error,
        reference: 0.0,
        error: f_error,
        tolerance: 1e-6,
        wall_s: 0.0,
    });
    let history = table(
        &reference,
        "evap_sessile_ccr_history.csv",
        None,
        &["theta0_deg", "theta_deg", "tau", "V_over_V0"],
    )?;
    let mut law_error = 0.0_f64;
    for theta0 in [45.0, 90.0] {
        let rows: Vec<&Vec<f64>> = history.iter().filter(|r| r[0] == theta0).collect();
        let taus: Vec<f64> = rows.iter().map(|r| r[2]).collect();
        let law = pinned_law(theta0.to_radians(), f64::INFINITY, &taus);
        for (r, th) in rows.iter().zip(law) {
            law_error = law_error.max((th.to_degrees() - r[1]).abs());
        }
    }
    rows.push(Row {
        label: "pinned-drop law as implemented vs evap_sessile_ccr_history.csv (theta, deg)".into(),
        value: law_error,
        reference: 0.0,
        error: law_error,
        tolerance: 0.01,
        wall_s: 0.0,
    });
    let runs: &[(u32, u32)] = if quick {
        &[(90, 6)]
    } else {
        &[(90, 8), (45, 12)]
    };
    let mut pinned_series = Vec::new();
    for &(theta0, n) in runs {
        let case = Case::load(&cases.join(format!("evaporation/pinned{theta0}.toml")))
            .map_err(|e| e.to_string())?;
        let tag = format!("pinned{theta0}-N{n}");
        let end = quick.then_some(2.0);
        let (m, wall, cells) = run_case(&case, n, end, out, &tag, comm)?;
        let scale = pinned_time_scale(&case)?;
        // Rank 0 wrote it.
        mpi::collective::CommunicatorCollectives::barrier(comm);
        let samples = table(
            &out.join(&tag),
            "sessile.csv",
            None,
            &["t", "H", "r", "V", "u_r", "r_0"],
        )?;
        if samples.len() < 2 {
            return Err(format!("{tag}: sessile.csv has {} samples", samples.len()));
        }
        let v0 = std::f64::consts::PI * cap_volume(theta0 as f64);
        let taus: Vec<f64> = samples.iter().map(|s| s[0] * scale).collect();
        let law = pinned_law((theta0 as f64).to_radians(), 26.43, &taus);
        let (mut e_theta, mut e_apex, mut e_volume, mut e_radius) =
            (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
        let mut run_curve = Vec::new();
        let mut law_curve = Vec::new();
        // The wall layer's thickness (cubes of R/N there).
        let delta = 1.0 / n as f64;
        for (s, &th) in samples.iter().zip(&law) {
            let (tau, h, r, v) = (s[0] * scale, s[1], s[2], s[3]);
            // The cap of the drop's volume on the contact radius R = 1, and the one of its
            // apex height on its extrapolated contact radius.
            let from_volume = cap_angle(v / std::f64::consts::PI);
            e_theta = e_theta.max((from_volume - th).abs().to_degrees());
            e_apex = e_apex.max((2.0 * (h / r).atan() - th).abs().to_degrees());
            let v_law = std::f64::consts::PI * cap_volume(th.to_degrees());
            e_volume = e_volume.max((v - v_law).abs() / v0);
            e_radius = e_radius.max((wall_layer_radius(s[5], from_volume, delta) - 1.0).abs());
            run_curve.push((tau, from_volume.to_degrees()));
            law_curve.push((tau, th.to_degrees()));
        }
        let until = taus.last().copied().unwrap_or(0.0);
        let last = law.last().copied().unwrap_or(f64::NAN).to_degrees();
        let what = format!(
            "pinned {theta0} deg, {n} cells/R ({cells} cells), to tau = {until:.3} ({last:.0} deg)"
        );
        rows.push(Row {
            label: format!("{what}: largest |theta - theta_law| (deg; the cap of V on R)"),
            value: e_theta,
            reference: 0.0,
            error: e_theta,
            tolerance: 1.0,
            wall_s: wall,
        });
        rows.push(Row {
            label: format!(
                "{what}: largest |theta - theta_law| (deg; the cap of the apex height H on the \
                 extrapolated contact radius r, 2 atan(H/r): the shape, reported)"
            ),
            value: e_apex,
            reference: 0.0,
            error: e_apex,
            tolerance: f64::INFINITY,
            wall_s: 0.0,
        });
        rows.push(Row {
            label: format!("{what}: largest |V - V_law| / V0 (absolute)"),
            value: e_volume,
            reference: 0.0,
            error: e_volume,
            tolerance: 0.02,
            wall_s: 0.0,
        });
        rows.push(Row {
            label: format!(
                "{what}: largest |r_line - R| / R, r_line the contact radius of the cap of \
                 V's angle through the wall layer's wetted radius (pinned)"
            ),
            value: e_radius,
            reference: 0.0,
            error: e_radius,
            tolerance: 0.02,
            wall_s: 0.0,
        });
        // The coffee-ring flow: the liquid moves out towards the pinned line (its mean
        // radial velocity averaged over the samples after the start; the spurious
        // currents' noise is of its size at these resolutions).
        let u_r = samples[1..].iter().map(|s| s[4]).sum::<f64>() / (samples.len() - 1) as f64;
        rows.push(Row {
            label: format!(
                "{what}: the liquid's mean radial velocity, averaged over the run (outward > \
                 0; error 1 if not)"
            ),
            value: u_r,
            reference: 0.0,
            error: if u_r > 0.0 { 0.0 } else { 1.0 },
            tolerance: 0.5,
            wall_s: 0.0,
        });
        let share = get(&m, "evaporation_stage_share", "pinned drop")?;
        rows.push(Row {
            label: format!("{what}: the evaporation stage's share of the step (reported)"),
            value: share,
            reference: 0.0,
            error: share,
            tolerance: f64::INFINITY,
            wall_s: 0.0,
        });
        pinned_series.push((
            format!("meniscus, {theta0} deg, {n} cells/R"),
            run_curve,
            true,
        ));
        pinned_series.push((
            format!("Popov CCR law in the box, {theta0} deg"),
            law_curve,
            false,
        ));
    }
    let plot = if rank == 0 {
        crate::io::plot::plot_lines(
            &out.join("evaporation_pinned.png"),
            "pinned sessile drops: contact angle against tau = t D dc / (rho_l R^2)",
            "tau",
            "contact angle [deg]",
            &pinned_series,
        )?;
        crate::io::plot::plot_xy(
            &out.join("evaporation_d2.png"),
            "evaporating sphere (d2 law, Stefan flow): largest error of R^2 / R0^2",
            "cells per radius",
            "error",
            &[("meniscus".into(), d2_series, false)],
            true,
            true,
            Some(0.02),
        )?;
        crate::io::plot::plot_xy(
            &out.join("evaporation_vapour.png"),
            "planar evaporation with Stefan flow (evap_arnold_1d_planar.csv)",
            "cells per unit length",
            "error",
            &[
                ("mass flux, worst step".into(), flux_series, false),
                ("recession by t = 1".into(), recession_series, false),
                ("profile at t = 1 (absolute)".into(), profile_series, false),
            ],
            true,
            true,
            Some(0.02),
        )?;
        let path = out.join("evaporation.png");
        crate::io::plot::plot_xy(
            &path,
            "constant-flux sphere: volume lost against R(t) = R0 - mdot'' t / rho_l",
            "cells per radius",
            "relative error of the volume lost",
            &[("meniscus".into(), series, false)],
            true,
            true,
            Some(0.005),
        )?;
        Some(path)
    } else {
        None
    };
    let description = "constant-flux evaporation against evap_constant_flux.csv: a planar \
                       film (rho_l 10, rho_g 1, mdot'' 0.05) at the table's times, a sphere \
                       (R0 0.4, octant) on a ladder; the vapour mode against \
                       evap_arnold_1d_planar.csv (planar layer with Stefan flow, rho_l/rho_g \
                       10, B_M 1) on a ladder and evap_quasisteady_sphere.csv (a drop by the \
                       d2 law, rho_l/rho_g 100) and evap_sessile_total_rate.csv (Popov's rate \
                       of sessile drops at 45 and 90 deg), evap_sessile_ccr_history.csv (the \
                       contact angle and volume of pinned drops evaporating, 90 and 45 deg)"
        .to_string();
    finish(
        "evaporation",
        t0,
        (description, rows, plot) as Outcome,
        (rank == 0).then_some(out),
    )
}

/// The contact radius $R$ of the cap of angle `theta` [rad] whose section, averaged (as
/// an area) over the cell layer of thickness `delta` on the wall, has the radius `r0`
/// (the sessile observer's $r_0$): with $R_s = R/\sin\theta$ and the sphere's centre
/// $R_s\cos\theta$ below the wall, $r_0^2 = R^2 - R\,\delta\cot\theta - \delta^2/3$.
pub fn wall_layer_radius(r0: f64, theta: f64, delta: f64) -> f64 {
    let b = delta / theta.tan();
    0.5 * (b + (b * b + 4.0 * (r0 * r0 + delta * delta / 3.0)).sqrt())
}

/// $V/R^3$ over $\pi$ of a spherical cap of contact radius $R$ and angle `theta` [deg]:
/// $(1-\cos\theta)^2(2+\cos\theta)/(3\sin^3\theta)$.
pub fn cap_volume(theta: f64) -> f64 {
    let (c, s) = (theta.to_radians().cos(), theta.to_radians().sin());
    (1.0 - c).powi(2) * (2.0 + c) / (3.0 * s.powi(3))
}

/// The angle [rad] of the cap of [`cap_volume`] `g` (it grows with the angle), by
/// bisection.
pub fn cap_angle(g: f64) -> f64 {
    let (mut a, mut b) = (1e-9_f64, std::f64::consts::PI - 1e-9);
    for _ in 0..100 {
        let m = 0.5 * (a + b);
        if cap_volume(m.to_degrees()) < g {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// Popov's (2005) total-rate factor of a sessile cap of angle `theta` [rad] (the rate
/// $\pi RD\Delta c f(\theta)$):
/// $$ f(\theta) = \frac{\sin\theta}{1+\cos\theta} + 4\int_0^\infty
///    \frac{1+\cosh 2\theta\tau}{\sinh 2\pi\tau}\tanh((\pi-\theta)\tau)\,d\tau, $$
/// the integrand written without overflow, by Simpson's rule on 4000 intervals to where it
/// has fallen by $e^{-80}$.
pub fn popov_f(theta: f64) -> f64 {
    use std::f64::consts::PI;
    let a = PI - theta;
    let g = |t: f64| {
        if t == 0.0 {
            return a / PI;
        }
        // (1 + cosh 2 theta t)/sinh 2 pi t, numerator and denominator times 2 e^(-2 pi t).
        let e = (-2.0 * PI * t).exp();
        let num = 2.0 * e + (2.0 * (theta - PI) * t).exp() + (-2.0 * (theta + PI) * t).exp();
        num / (1.0 - e * e) * (a * t).tanh()
    };
    let upper = 40.0 / a.max(1e-3);
    theta.sin() / (1.0 + theta.cos()) + 4.0 * crate::observe::simpson(g, 0.0, upper, 4000)
}

/// The angle [rad] at each of `taus` (ascending) of a cap of contact radius 1 and initial
/// angle `theta0` on a pinned line, evaporating at Popov's rate $\pi RD\Delta c f(\theta)$
/// ([`popov_f`]) in a gas that acts as a sphere of radius `r_inf` (infinite: unbounded):
/// with $dV/d\theta = \pi R^3/(1+\cos\theta)^2$ and the rate raised by $1/(1 - C/R_\infty)$,
/// $C = Rf/2$ the cap's capacitance,
/// $$ \frac{d\theta}{d\tau} = -\frac{f(\theta)(1+\cos\theta)^2}{1 - f(\theta)/(2R_\infty)}; $$
/// $f$ tabulated every 0.1° up to `theta0` and linear between; RK4 in steps of at most
/// 1e-4.
pub fn pinned_law(theta0: f64, r_inf: f64, taus: &[f64]) -> Vec<f64> {
    let step = 0.1_f64.to_radians();
    let n = (theta0 / step).ceil() as usize + 1;
    let table: Vec<f64> = (0..=n).map(|k| popov_f(k as f64 * step)).collect();
    let f = |th: f64| {
        let x = (th.max(0.0) / step).min(n as f64 - 1e-9);
        let k = x as usize;
        table[k] + (table[k + 1] - table[k]) * (x - k as f64)
    };
    let rhs = |th: f64| {
        let fth = f(th);
        -fth * (1.0 + th.cos()).powi(2) / (1.0 - 0.5 * fth / r_inf)
    };
    let (mut tau, mut th) = (0.0, theta0);
    taus.iter()
        .map(|&target| {
            while tau < target {
                let h = (target - tau).min(1e-4);
                let k1 = rhs(th);
                let k2 = rhs(th + 0.5 * h * k1);
                let k3 = rhs(th + 0.5 * h * k2);
                let k4 = rhs(th + h * k3);
                th += h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0;
                tau += h;
            }
            th
        })
        .collect()
}

/// $\tau/t = D\,\Delta c/(\rho_lR^2)$ of a pinned-drop case (R = 1, far field 0): $\Delta c =
/// \rho_g\ln(1 + B_M)$ with Stefan flow, $B_M = Y^\Gamma/(1 - Y^\Gamma)$.
pub fn pinned_time_scale(case: &Case) -> Result<f64, String> {
    let v = case
        .file
        .evaporation
        .as_ref()
        .and_then(|e| e.vapour.as_ref())
        .ok_or("a pinned-drop case needs [evaporation.vapour]")?;
    let y = v
        .interface_mass_fraction
        .ok_or("a pinned-drop case needs interface_mass_fraction")?;
    let (rho_l, rho_g) = densities(case)?;
    let dc = if v.stefan_flow {
        rho_g * (1.0 + y / (1.0 - y)).ln()
    } else {
        rho_g * y
    };
    Ok(*v.diffusivity.get_ref() * dc / rho_l)
}

/// The liquid's and the gas's densities of a free-surface case.
fn densities(case: &Case) -> Result<(f64, f64), String> {
    let rho_l = case.flow.as_ref().ok_or("no [flow]")?.density;
    let rho_g = *case
        .file
        .free_surface
        .as_ref()
        .and_then(|f| f.gas.as_ref())
        .ok_or("no [free_surface.gas]")?
        .density
        .get_ref();
    Ok((rho_l, rho_g))
}

/// $u_0 = \dot m''(1/\rho_g - 1/\rho_l)$ of the film case.
fn film_gas_speed(case: &Case) -> Result<f64, String> {
    let ev = case.file.evaporation.as_ref().ok_or("no [evaporation]")?;
    let (rho_l, rho_g) = densities(case)?;
    let m = ev
        .mass_flux
        .as_ref()
        .ok_or("the film case has no mass_flux")?;
    Ok(*m.get_ref() * (1.0 / rho_g - 1.0 / rho_l))
}
