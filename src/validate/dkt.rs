//! Drafting, kissing and tumbling of two settling spheres (paper section 4.1.3; Glowinski
//! et al. 2001, 3D), run by `meniscus validate dkt`.
//!
//! Two cases in `cases/dkt/`:
//! - `rho1500.toml`, the setup of the digitised reference curves shipped with
//!   CFDEMcoupling (`../shared/reference/dkt3d_glowinski_{velocity,position}.csv`): their
//!   leading sphere settles at ~11.5 cm/s, which is a 1.5 g/cm³ sphere, and their centres
//!   start 5.0 mm apart. Both velocities against time are compared with the curves (RMS
//!   over the curve, relative to the trailing sphere's peak), and the events the curves
//!   show: the trailing sphere's peak speed and its time (the kissing), the leading
//!   sphere's peak, and the time the pair turns side by side (tumbling; the vertical
//!   distance of the centres falls below d/2, found the same way in the reference
//!   position curves);
//! - `rho1140.toml`, the setup (1140 kg/m³, centres at 31.6 and 35 mm), for which
//!   no curve is available: the same events are reported without a tolerance and plotted.
//!
//! The quick variant runs `rho1500` at 6 cells per diameter over the approach and the
//! start of the drafting (to 0.1 s) and checks both curves against the reference and that
//! the trailing sphere is the faster at the end (drafting; at 4 cells per diameter it is
//! not).

use std::path::Path;

use mpi::topology::SimpleCommunicator;

use super::coupling::{cached_run, Options};
use super::dem::{Outcome, Row};
use crate::case::Case;
use crate::io::plot::{plot_lines, Series};
use crate::io::reference::{interpolate, rms_deviation, tracks, Sample};

/// The runs (case files under cases/dkt/, `--only` names).
pub const DKT_RUNS: [&str; 2] = ["rho1500", "rho1140"];

/// Sphere diameter [m].
const D: f64 = 0.00167;
/// Vertical centre distance below which the pair counts as side by side (tumbled) [m].
const SIDE_BY_SIDE: f64 = 0.5 * D;
/// Full validation: curve RMS / trailing peak, peak speeds, event times (relative).
const TOL: f64 = 0.10;
/// Quick variant: 6 cells per diameter in a narrower column over the first 7 mm of the
/// fall, to this time [s] (the approach and the start of the drafting), and its tolerance.
const QUICK_END: f64 = 0.1;
const QUICK_TOL: f64 = 0.10;

/// Named curves: (label, points).
type Curves = Vec<(String, Vec<(f64, f64)>)>;

/// Curves of a three-column reference file `label,x,y` (comment lines `#`, one header),
/// in the order the labels first appear.
fn labelled_curves(path: &Path) -> Result<Curves, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut out: Curves = Vec::new();
    for l in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .skip(1)
    {
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        let num = |k: usize| {
            f.get(k)
                .and_then(|x| x.parse::<f64>().ok())
                .ok_or_else(|| format!("{}: bad line `{l}`", path.display()))
        };
        let (label, p) = (f[0].to_string(), (num(1)?, num(2)?));
        match out.iter_mut().find(|c| c.0 == label) {
            Some(c) => c.1.push(p),
            None => out.push((label, vec![p])),
        }
    }
    Ok(out)
}

fn curve<'a>(
    curves: &'a [(String, Vec<(f64, f64)>)],
    label: &str,
    path: &Path,
) -> Result<&'a [(f64, f64)], String> {
    curves
        .iter()
        .find(|c| c.0 == label)
        .map(|c| c.1.as_slice())
        .ok_or_else(|| format!("{}: no `{label}` curve", path.display()))
}

/// The largest value of a curve and where.
fn peak(series: &[(f64, f64)]) -> (f64, f64) {
    series
        .iter()
        .fold((f64::NAN, f64::NEG_INFINITY), |a, &(t, y)| {
            if y > a.1 {
                (t, y)
            } else {
                a
            }
        })
}

/// The first time a curve falls below `level` (linear between samples), after `after`.
fn first_below(series: &[(f64, f64)], level: f64, after: f64) -> Option<f64> {
    series.windows(2).find_map(|w| {
        let ((t0, y0), (t1, y1)) = (w[0], w[1]);
        (t1 > after && y0 >= level && y1 < level).then(|| t0 + (t1 - t0) * (y0 - level) / (y0 - y1))
    })
}

/// Events of a computed pair (leading = particle 0, trailing = particle 1).
struct Events {
    /// Settling speed −v_z against time [m/s] of the leading and trailing sphere.
    lead: Vec<(f64, f64)>,
    trail: Vec<(f64, f64)>,
    /// Vertical centre distance z_trail − z_lead against time [m].
    dz: Vec<(f64, f64)>,
    /// Centre positions z of both against time [m].
    z: [Vec<(f64, f64)>; 2],
    /// (x, z) paths of both [m].
    path: [Vec<(f64, f64)>; 2],
    /// Smallest surface gap and when [m, s].
    min_gap: (f64, f64),
}

fn events(tr: &[Vec<Sample>]) -> Result<Events, String> {
    if tr.len() < 2 || tr[0].len() != tr[1].len() {
        return Err("the DKT run must write both particles at every output time".into());
    }
    let speed = |k: usize| tr[k].iter().map(|s| (s.t, -s.v[2])).collect::<Vec<_>>();
    let dz = tr[0]
        .iter()
        .zip(&tr[1])
        .map(|(a, b)| (a.t, b.x[2] - a.x[2]))
        .collect();
    let min_gap = tr[0]
        .iter()
        .zip(&tr[1])
        .map(|(a, b)| {
            let d: f64 = (0..3)
                .map(|i| (b.x[i] - a.x[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            (d - D, a.t)
        })
        .fold(
            (f64::INFINITY, f64::NAN),
            |m, g| if g.0 < m.0 { g } else { m },
        );
    let z = |k: usize| tr[k].iter().map(|s| (s.t, s.x[2])).collect::<Vec<_>>();
    let path = |k: usize| tr[k].iter().map(|s| (s.x[0], s.x[2])).collect::<Vec<_>>();
    Ok(Events {
        lead: speed(0),
        trail: speed(1),
        dz,
        z: [z(0), z(1)],
        path: [path(0), path(1)],
        min_gap,
    })
}

pub(crate) fn dkt(
    out: &Path,
    cases: &Path,
    opts: &Options,
    comm: &SimpleCommunicator,
) -> Result<Outcome, String> {
    use mpi::traits::Communicator;
    let quick = opts.quick;
    let rank0 = comm.rank() == 0;
    let reference = cases.join("../../shared/reference");
    let vpath = reference.join("dkt3d_glowinski_velocity.csv");
    let ppath = reference.join("dkt3d_glowinski_position.csv");
    let (vcurves, pcurves) = (labelled_curves(&vpath)?, labelled_curves(&ppath)?);
    // cgs → SI, speeds positive downwards.
    let si = |c: &[(f64, f64)], s: f64| c.iter().map(|&(t, y)| (t, s * y)).collect::<Vec<_>>();
    let ref_trail = si(curve(&vcurves, "following", &vpath)?, -0.01);
    let ref_lead = si(curve(&vcurves, "leading", &vpath)?, -0.01);
    let ref_z = [
        si(curve(&pcurves, "leading", &ppath)?, 0.01),
        si(curve(&pcurves, "following", &ppath)?, 0.01),
    ];
    // The reference pair's vertical distance at the trailing sphere's position times.
    let ref_dz: Vec<(f64, f64)> = ref_z[1]
        .iter()
        .filter_map(|&(t, z1)| interpolate(&ref_z[0], t).map(|z0| (t, z1 - z0)))
        .collect();
    let (t_kiss_ref, u_trail_ref) = peak(&ref_trail);
    let (t_lead_ref, u_lead_ref) = peak(&ref_lead);
    let t_tumble_ref = first_below(&ref_dz, SIDE_BY_SIDE, 0.0)
        .ok_or_else(|| format!("{}: the pair never turns side by side", ppath.display()))?;

    let mut rows = Vec::new();
    let mut vs: Vec<Series> = Vec::new();
    let mut zs: Vec<Series> = Vec::new();
    let mut paths: Vec<Series> = Vec::new();
    let runs: &[(&str, bool)] = if quick {
        &[("rho1500", true)]
    } else {
        &[("rho1500", true), ("rho1140", false)]
    };
    let wanted = |file: &str| opts.only.is_empty() || opts.only.iter().any(|o| o == file);
    for &(file, against_reference) in runs.iter().filter(|r| wanted(r.0)) {
        let path = opts.case_file(cases, &format!("dkt/{file}"))?;
        let mut case = Case::load(&path).map_err(|e| e.to_string())?;
        if quick {
            let mut p = case.mesh_parameters.clone();
            p.insert("h".into(), D / 6.0);
            p.insert("w".into(), 0.0015);
            p.insert("z0".into(), 0.02);
            case = case.with_mesh(None, p);
            if let Some(f) = case.flow.as_mut() {
                f.end_time = QUICK_END;
            }
        }
        let dir = out.join(file);
        let (wall, cells) = cached_run(&case, &dir, opts, comm)?;
        if !rank0 {
            continue;
        }
        let ev = events(&tracks(&dir.join("particles.csv"))?)?;
        let label = if file == "rho1500" {
            "1500 kg/m3"
        } else {
            "1140 kg/m3"
        };
        let (t_kiss, u_trail) = peak(&ev.trail);
        let (t_lead, u_lead) = peak(&ev.lead);
        let t_tumble = first_below(&ev.dz, SIDE_BY_SIDE, 0.0);
        if against_reference {
            let end = ev.trail.last().map_or(0.0, |s| s.0);
            let in_run = |c: &[(f64, f64)]| -> Vec<(f64, f64)> {
                c.iter().copied().filter(|p| p.0 <= end).collect()
            };
            let tol = if quick { QUICK_TOL } else { TOL };
            for (name, comp, refc) in [
                ("trailing", &ev.trail, &ref_trail),
                ("leading", &ev.lead, &ref_lead),
            ] {
                let (rms, n) = rms_deviation(comp, &in_run(refc));
                rows.push(Row {
                    label: format!(
                        "{label}: {name} sphere velocity curve, RMS / trailing peak at {n} points, {cells:.0} cells"
                    ),
                    value: rms,
                    reference: u_trail_ref,
                    error: rms / u_trail_ref,
                    tolerance: tol,
                    wall_s: if name == "trailing" { wall } else { 0.0 },
                });
            }
            if quick {
                // Drafting visible: the trailing sphere, in the leading one's wake, is the
                // faster at the end (by 0.8 cm/s in the reference at 0.1 s).
                let at = |c: &[(f64, f64)]| c.last().map_or(f64::NAN, |p| p.1);
                let gain = at(&ev.trail) - at(&ev.lead);
                let gain_ref = interpolate(&ref_trail, end).unwrap_or(f64::NAN)
                    - interpolate(&ref_lead, end).unwrap_or(f64::NAN);
                rows.push(Row {
                    label: format!(
                        "{label}: drafting, trailing minus leading speed at t = {end} s > 0 (reference {gain_ref:.4} m/s)"
                    ),
                    value: gain,
                    reference: gain_ref,
                    error: if gain > 0.0 { 0.0 } else { 1.0 },
                    tolerance: 0.5,
                    wall_s: 0.0,
                });
            } else {
                rows.push(Row::relative(
                    format!("{label}: trailing sphere peak speed (kissing) [m/s]"),
                    u_trail,
                    u_trail_ref,
                    tol,
                    0.0,
                ));
                rows.push(Row::relative(
                    format!("{label}: time of the trailing peak (kissing) [s]"),
                    t_kiss,
                    t_kiss_ref,
                    tol,
                    0.0,
                ));
                rows.push(Row::relative(
                    format!("{label}: leading sphere peak speed [m/s] (reference at {t_lead_ref:.3} s, here at {t_lead:.3} s)"),
                    u_lead,
                    u_lead_ref,
                    tol,
                    0.0,
                ));
                rows.push(Row::relative(
                    format!("{label}: tumbling, vertical centre distance < d/2 [s]"),
                    t_tumble.unwrap_or(f64::NAN),
                    t_tumble_ref,
                    tol,
                    0.0,
                ));
            }
        } else {
            // No reference curve for the setup: the events, reported.
            let report = |l: String, v: f64| Row {
                label: l,
                value: v,
                reference: f64::NAN,
                error: 0.0,
                tolerance: f64::INFINITY,
                wall_s: 0.0,
            };
            rows.push(Row {
                wall_s: wall,
                ..report(
                    format!("{label}: trailing peak speed [m/s] (at {t_kiss:.3} s, the kiss), {cells:.0} cells"),
                    u_trail,
                )
            });
            rows.push(report(
                format!("{label}: leading peak speed [m/s] (at {t_lead:.3} s)"),
                u_lead,
            ));
            rows.push(report(
                format!("{label}: tumbling, vertical centre distance < d/2 [s]"),
                t_tumble.unwrap_or(f64::NAN),
            ));
        }
        rows.push(Row {
            label: format!(
                "{label}: smallest surface gap / d (at {:.3} s)",
                ev.min_gap.1
            ),
            value: ev.min_gap.0 / D,
            reference: f64::NAN,
            error: 0.0,
            tolerance: f64::INFINITY,
            wall_s: 0.0,
        });
        vs.push((format!("{label} leading, meniscus"), ev.lead.clone(), true));
        vs.push((
            format!("{label} trailing, meniscus"),
            ev.trail.clone(),
            true,
        ));
        paths.push((format!("{label} leading"), ev.path[0].clone(), true));
        paths.push((format!("{label} trailing"), ev.path[1].clone(), true));
        if against_reference {
            // The reference positions are shifted so that the trailing sphere starts at 5 cm.
            let shift = 0.05 - ev.z[1].first().map_or(0.0, |p| p.1);
            for (k, name) in [(0, "leading"), (1, "trailing")] {
                zs.push((
                    format!("{label} {name}, meniscus (shifted)"),
                    ev.z[k].iter().map(|&(t, z)| (t, z + shift)).collect(),
                    true,
                ));
            }
        }
    }
    let plot = if rank0 {
        vs.push((
            "reference leading (Glowinski, 1500)".into(),
            ref_lead.clone(),
            false,
        ));
        vs.push((
            "reference trailing (Glowinski, 1500)".into(),
            ref_trail.clone(),
            false,
        ));
        zs.push(("reference leading".into(), ref_z[0].clone(), false));
        zs.push(("reference trailing".into(), ref_z[1].clone(), false));
        for (file, what, x, y, series) in [
            (
                "dkt_velocity.png",
                "settling speed of the two spheres",
                "t [s]",
                "-u_z [m/s]",
                &vs,
            ),
            (
                "dkt_position.png",
                "height of the centres (trailing sphere starts at 5 cm)",
                "t [s]",
                "z [m]",
                &zs,
            ),
            (
                "dkt_path.png",
                "paths of the centres in the x-z plane",
                "x [m]",
                "z [m]",
                &paths,
            ),
        ] {
            plot_lines(
                &out.join(file),
                &format!("Drafting, kissing, tumbling: {what}"),
                x,
                y,
                series,
            )?;
        }
        let p = out.join("dkt_velocity.png");
        Some(p)
    } else {
        None
    };
    Ok((
        format!(
            "Drafting, kissing and tumbling of two spheres d = 1.67 mm in water, box 10 x 10 x 40 mm (paper section 4.1.3): \
             1500 kg/m3 against the digitised reference curves (Glowinski et al. 2001 via CFDEMcoupling; RMS relative to the \
             trailing peak, peak speeds, kissing and tumbling times, {:.0} %){}",
            100.0 * if quick { QUICK_TOL } else { TOL },
            if quick {
                format!("; quick: 6 cells per diameter to t = {QUICK_END} s")
            } else {
                "; the issue's 1140 kg/m3 setup reported and plotted".into()
            }
        ),
        rows,
        plot,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_of_a_curve() {
        let c = [(0.0, 1.0), (1.0, 3.0), (2.0, 2.0), (3.0, 0.0)];
        assert_eq!(peak(&c), (1.0, 3.0));
        assert_eq!(first_below(&c, 1.0, 0.0), Some(2.5));
        assert_eq!(first_below(&c, 5.0, 0.0), None);
    }
}
