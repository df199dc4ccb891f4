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
//!   $R \ge 0.3R_0$, at 4 and 6 cells per radius (`--quick`: 4, to t = 20);
//! - the vapour mode on sessile drops (`cases/evaporation/sessile45.toml`, `sessile90.toml`)
//!   against Popov's total rate of `../shared/reference/evap_sessile_total_rate.csv`: the
//!   quarter drop's rate at t = 20 (the liquid 1000 times denser, so the shape holds),
//!   times 4, against $\pi RD\rho_g\ln(1 + B_M)f(\theta)/(1 - C/R_\infty)$ (the box as a
//!   sphere of 26.43, $C = Rf/2$), 3 %; 90° at 6, 45° at 6 (reported: the contact line's
//!   singular flux needs more) and 8 cells per contact radius (`--quick`: 90° at 4).
//!
//! Every row carries its wall time; `evaporation.png` plots the sphere's error against
//! the cells per radius, `evaporation_vapour.png` the planar layer's errors against the
//! cells per unit length.

use std::path::Path;
use std::time::Instant;

use mpi::topology::SimpleCommunicator;

use super::dem::{finish, Outcome, Row, Validation};
use crate::case::Case;
use crate::simulation::{Progress, RunOptions};

/// Runs `case` with mesh parameter `N = n` to `end_time` (if given) into `out/tag`;
/// its metrics, wall time and cell count.
fn run(
    case: &Case,
    n: u32,
    end_time: Option<f64>,
    out: &Path,
    tag: &str,
    comm: &SimpleCommunicator,
) -> Result<(crate::effect::Metrics, f64, usize), String> {
    let mut params = case.mesh_parameters.clone();
    params.insert("N".into(), n as f64);
    let mut c = case.with_mesh(None, params);
    if let (Some(t), Some(flow)) = (end_time, c.flow.as_mut()) {
        flow.end_time = t;
    }
    let opts = RunOptions {
        out: Some(out.join(tag)),
        write_fields: Some(false),
        variant: None,
        progress: Progress::Quiet,
    };
    let s = crate::simulation::run(&c, comm, &opts).map_err(|e| format!("{tag}: {e}"))?;
    Ok((s.metrics, s.wall_s, s.cells))
}

fn get(m: &crate::effect::Metrics, k: &str, what: &str) -> Result<f64, String> {
    m.get(k)
        .copied()
        .ok_or_else(|| format!("{what}: no metric {k}"))
}

/// The columns `names` of the data rows of the reference table `file` (its `#` lines
/// skipped, the first other line its header) whose first cell is `kind` (`None`: every
/// row); at least one row.
fn table(
    reference: &Path,
    file: &str,
    kind: Option<&str>,
    names: &[&str],
) -> Result<Vec<Vec<f64>>, String> {
    let path = reference.join(file);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| format!("{}: no header", path.display()))?
        .split(',')
        .map(str::trim)
        .collect();
    let columns: Vec<usize> = names
        .iter()
        .map(|n| {
            header
                .iter()
                .position(|h| h == n)
                .ok_or_else(|| format!("{}: no column {n}", path.display()))
        })
        .collect::<Result<_, _>>()?;
    let mut rows = Vec::new();
    for line in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if kind.is_some_and(|k| cells.first() != Some(&k)) {
            continue;
        }
        let row = columns
            .iter()
            .map(|&i| cells.get(i).and_then(|c| c.parse().ok()))
            .collect::<Option<Vec<f64>>>()
            .ok_or_else(|| format!("{}: bad row `{line}`", path.display()))?;
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(format!(
            "{}: no {} rows",
            path.display(),
            kind.unwrap_or("data")
        ));
    }
    Ok(rows)
}

/// The validation (rank 0 writes `validation.json` and the plot into `out`).
pub fn run_validation(
    out: &Path,
    cases: &Path,
    quick: bool,
    comm: &SimpleCommunicator,
) -> Result<Validation, String> {
    use mpi::traits::Communicator;
    let t0 = Instant::now();
    let rank = comm.rank();
    if rank == 0 {
        std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    }
    let reference = cases.join("../../shared/reference");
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
        let (m, wall, _) = run(&film, 20, Some(t), out, &format!("film-t{t}"), comm)?;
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
        let (m, wall, cells) = run(&sphere, n, None, out, &format!("sphere-N{n}"), comm)?;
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
        let (m, wall, cells) = run(&arnold, n, None, out, &format!("arnold-N{n}"), comm)?;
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
        (&[4, 6], None)
    };
    let mut d2_series = Vec::new();
    for &n in ladder {
        let (m, wall, cells) = run(&d2, n, end, out, &format!("d2-N{n}"), comm)?;
        let e = get(&m, "radius_squared_error", "d2 sphere")?;
        let until = get(&m, "radius_compared_to", "d2 sphere")?;
        rows.push(Row {
            label: format!(
                "d2 sphere: largest |R^2 - R^2_exact| / R0^2 to t = {until:.1}, {n} cells/R \
                 ({cells} cells)"
            ),
            value: e,
            reference: 0.0,
            error: e,
            tolerance: 0.02,
            wall_s: wall,
        });
        d2_series.push((n as f64, e.max(1e-9)));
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
        let (m, wall, cells) = run(&case, n, None, out, &format!("sessile{theta}-N{n}"), comm)?;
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
    let plot = if rank == 0 {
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
                       of sessile drops at 45 and 90 deg)"
        .to_string();
    finish(
        "evaporation",
        t0,
        (description, rows, plot) as Outcome,
        (rank == 0).then_some(out),
    )
}

/// $u_0 = \dot m''(1/\rho_g - 1/\rho_l)$ of the film case.
fn film_gas_speed(case: &Case) -> Result<f64, String> {
    let ev = case.file.evaporation.as_ref().ok_or("no [evaporation]")?;
    let rho_l = case.flow.as_ref().ok_or("no [flow]")?.density;
    let rho_g = *case
        .file
        .free_surface
        .as_ref()
        .and_then(|f| f.gas.as_ref())
        .ok_or("no [free_surface.gas]")?
        .density
        .get_ref();
    let m = ev
        .mass_flux
        .as_ref()
        .ok_or("the film case has no mass_flux")?;
    Ok(*m.get_ref() * (1.0 / rho_g - 1.0 / rho_l))
}
