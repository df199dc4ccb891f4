//! Validations of the resolved coupling run by `meniscus validate NAME` (collective:
//! every rank runs the flow, rank 0 writes the table, JSON and plot).
//!
//! - `zick-homsy`: Stokes flow through a simple cubic array of fixed spheres (the case
//!   `cases/zick-homsy/case.toml`), the superficial velocity against Zick & Homsy's
//!   drag coefficient over a resolution ladder, the computed fluid force against the
//!   momentum balance, and the paper's un-forced coupling at one resolution for contrast;
//! - `drag`: the seven settling cases of paper Tables 2–3 (`cases/drag/case1..7.toml`),
//!   terminal velocity against Brown & Lawler (Eq. 56) raw and wall-corrected (the
//!   body-fitted wall factor of [`super::body_fitted`]; Di Felice's tube correlation
//!   reported beside it);
//! - `ten-cate`: the four settling experiments of ten Cate et al. (2002)
//!   (`cases/ten-cate/e1..e4.toml`, paper section 4.1.2), velocity and gap against time
//!   against the measured curves, peak velocity against their Table 2, and E1 again
//!   with the lubrication correction;
//! - `dkt`: drafting, kissing and tumbling of two spheres ([`super::dkt`]).

use std::path::{Path, PathBuf};
use std::time::Instant;

use mpi::topology::SimpleCommunicator;

use super::body_fitted;
use super::dem::{finish, Outcome, Row, Validation};
use crate::case::{Case, ForcingKind};
use crate::io::plot::{plot_lines, plot_xy, Series};
use crate::io::reference::{interpolate, reference_curve, rms_deviation, tracks};
use crate::simulation::RunOptions;

/// Names of the coupling validations.
pub const NAMES: [&str; 4] = ["zick-homsy", "drag", "ten-cate", "dkt"];

/// Zick & Homsy (1982) Table 2, simple cubic array: K at solid fraction 0.027.
const ZICK_HOMSY_K: f64 = 2.008;

/// How to run a coupling validation set.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// The coarse variant of the default tests.
    pub quick: bool,
    /// Read back a run already finished in the output folder (its summary.json newer
    /// than the case file) instead of running it again.
    pub reuse: bool,
    /// gmsh parameters overriding every run's mesh (`--param h=0.0004`).
    pub params: Vec<(String, f64)>,
    /// drag, ten-cate and dkt: the runs to make (folder names: [`DRAG_RUNS`],
    /// [`TEN_CATE_RUNS`], [`super::dkt::DKT_RUNS`]); empty: all.
    pub only: Vec<String>,
    /// drag, ten-cate, dkt: run the octree-refined variant of every case
    /// (`<case>_refined.toml` beside it) instead of the graded mesh.
    pub refined: bool,
    /// capillary: a `validation.json` whose rows of the parts not run are kept (in their
    /// place), so that a part run alone replaces its rows in it.
    pub merge: Option<PathBuf>,
}

impl Options {
    /// The case file `<stem>.toml` under `cases` (`<stem>_refined.toml` with
    /// `refined`; an error naming it when it is missing).
    pub(crate) fn case_file(&self, cases: &Path, stem: &str) -> Result<PathBuf, String> {
        if !self.refined {
            return Ok(cases.join(format!("{stem}.toml")));
        }
        let p = cases.join(format!("{stem}_refined.toml"));
        if p.is_file() {
            Ok(p)
        } else {
            Err(format!(
                "{}: no refined variant of {stem} (--refined)",
                p.display()
            ))
        }
    }

    /// `case` with the parameter overrides.
    fn mesh(&self, case: &Case) -> Case {
        if self.params.is_empty() {
            return case.clone();
        }
        let mut p = case.mesh_parameters.clone();
        p.extend(self.params.iter().cloned());
        case.with_mesh(None, p)
    }
}

/// Runs the coupling validation `name` (collective); writes `validation.json` and the
/// plot into `out` on rank 0.
pub fn run(
    name: &str,
    out: &Path,
    cases: &Path,
    opts: &Options,
    comm: &SimpleCommunicator,
) -> Result<Validation, String> {
    use mpi::traits::Communicator;
    if name == "zick-homsy" && !opts.params.is_empty() {
        return Err("zick-homsy runs its own ladder of cells per diameter: no --param".into());
    }
    if opts.refined && (opts.quick || name == "zick-homsy") {
        return Err(format!(
            "validate {name}: --refined applies to the full drag, ten-cate and dkt sets (not --quick, not zick-homsy)"
        ));
    }
    let known: Option<&[&str]> = match name {
        "drag" => Some(&DRAG_RUNS),
        "ten-cate" => Some(&TEN_CATE_RUNS),
        "dkt" => Some(&super::dkt::DKT_RUNS),
        _ => None,
    };
    if !opts.only.is_empty() {
        let Some(known) = known else {
            return Err(format!(
                "validate {name}: --only applies to drag, ten-cate, dkt and capillary"
            ));
        };
        if let Some(bad) = opts.only.iter().find(|o| !known.contains(&o.as_str())) {
            return Err(format!(
                "validate {name} --only: unknown run `{bad}` (known: {})",
                known.join(", ")
            ));
        }
    }
    if opts.refined {
        // Every refined case file of the runs to make, before anything is run or
        // written. A run's case file is its name with `-` for `_` (case4-wide:
        // drag/case4_wide), the lubrication variant E1's; the 60 mm boxes have no
        // refined variant and run only when named.
        let runs = known.unwrap_or_default().iter().filter(|r| {
            if opts.only.is_empty() {
                !r.ends_with("-wide")
            } else {
                opts.only.iter().any(|o| o == *r)
            }
        });
        for run in runs {
            let stem = run.trim_end_matches("-lubrication").replace('-', "_");
            opts.case_file(cases, &format!("{name}/{stem}"))?;
        }
    }
    let rank = comm.rank();
    if rank == 0 {
        std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    }
    let t0 = Instant::now();
    let outcome = match name {
        "zick-homsy" => zick_homsy(out, &cases.join("zick-homsy/case.toml"), opts.quick, comm)?,
        "drag" => drag(out, cases, opts, comm)?,
        "ten-cate" => ten_cate(out, cases, opts, comm)?,
        "dkt" => super::dkt::dkt(out, cases, opts, comm)?,
        other => return Err(format!("unknown coupling validation `{other}`")),
    };
    let mut outcome = outcome;
    if !opts.params.is_empty() {
        let p: Vec<String> = opts
            .params
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect();
        outcome.0 += &format!("; every run's mesh with --param {}", p.join(" "));
    }
    finish(name, t0, outcome, (rank == 0).then_some(out))
}

/// One steady run: (superficial velocity along x, fluid force on the sphere along x,
/// wall time, cells).
fn steady_run(
    case: &Case,
    n: u32,
    forcing: ForcingKind,
    retraction: Option<f64>,
    out: &Path,
    comm: &SimpleCommunicator,
) -> Result<(f64, f64, f64, f64), String> {
    let mut params = case.mesh_parameters.clone();
    params.insert("N".into(), n as f64);
    let mut c = case.with_mesh(None, params);
    if let Some(cp) = c.file.coupling.as_mut() {
        cp.forcing = forcing;
        if let Some(r) = retraction {
            cp.retraction = r;
        }
    }
    let tag = retraction.map_or(String::new(), |r| format!("-r{r}"));
    let opts = RunOptions {
        out: Some(out.join(format!("N{n}-{forcing:?}{tag}").to_lowercase())),
        write_fields: Some(false),
        variant: None,
        progress: crate::simulation::Progress::Quiet,
    };
    let s = crate::simulation::run(&c, comm, &opts).map_err(|e| format!("N = {n}: {e}"))?;
    let get = |k: &str| {
        s.metrics
            .get(k)
            .copied()
            .ok_or_else(|| format!("N = {n}: no metric {k}"))
    };
    Ok((
        get("mean_ux")?,
        get("particle0_fluid_fx")?,
        s.wall_s,
        s.cells as f64,
    ))
}

fn zick_homsy(
    out: &Path,
    path: &Path,
    quick: bool,
    comm: &SimpleCommunicator,
) -> Result<Outcome, String> {
    use mpi::traits::Communicator;
    let case = Case::load(path).map_err(|e| e.to_string())?;
    let flow = case.flow.as_ref().ok_or("zick-homsy: no [flow]")?;
    let (rho, mu, g) = (flow.density, flow.viscosity, flow.gravity[0]);
    let particles = case
        .file
        .particles
        .as_ref()
        .ok_or("zick-homsy: no [particles]")?;
    let a = particles
        .insert
        .first()
        .and_then(|i| i.get_ref().radius)
        .ok_or("zick-homsy: the insertion needs a radius")?;
    let volume = 1.0; // the unit cube
    let force_total = rho * g * volume;
    let u_ref = force_total / (6.0 * std::f64::consts::PI * mu * a * ZICK_HOMSY_K);
    let sphere = 4.0 / 3.0 * std::f64::consts::PI * a.powi(3);
    // The fluid force on the sphere excludes the body force on the fluid it holds:
    // rho g (L^3 - V) by the momentum balance.
    let f_ref = rho * g * (volume - sphere);
    let ladder: &[u32] = if quick { &[16] } else { &[12, 16, 24, 32] };
    let mut rows = Vec::new();
    let mut err_series = Vec::new();
    for &n in ladder {
        let (us, f, wall, cells) = steady_run(&case, n, ForcingKind::Implicit, None, out, comm)?;
        let per_d = 2.0 * a * n as f64;
        // 3 % from 6 cells per diameter on; coarser levels reported only.
        let tol = if per_d >= 5.9 { 0.03 } else { f64::INFINITY };
        let row = Row::relative(
            format!("U_s, {per_d:.1} cells/d ({cells:.0} cells)"),
            us,
            u_ref,
            tol,
            wall,
        );
        err_series.push((per_d, row.error.max(1e-6)));
        rows.push(row);
        rows.push(Row::relative(
            format!("fluid force, {per_d:.1} cells/d"),
            f,
            f_ref,
            0.02,
            0.0,
        ));
    }
    // A variant at n cells per side, its U_s row reported for contrast (no tolerance);
    // returns its U_s, fluid force and cells per diameter.
    let mut contrast = |n: u32, kind: ForcingKind, retraction: Option<f64>, what: &str| {
        let (us, f, wall, _) = steady_run(&case, n, kind, retraction, out, comm)?;
        let per_d = 2.0 * a * n as f64;
        rows.push(Row::relative(
            format!("U_s, {what}, {per_d:.1} cells/d"),
            us,
            u_ref,
            f64::INFINITY,
            wall,
        ));
        Ok::<_, String>((us, f, per_d))
    };
    // The nominal surface (no retraction): 13.0 / 4.9 / 3.5 % slow at 6 / 8.9 / 11.9
    // cells per diameter when it was the default.
    if !quick {
        contrast(
            24,
            ForcingKind::Implicit,
            Some(0.0),
            "forced surface not retracted (retraction = 0)",
        )?;
    }
    // The paper's coupling as printed (flow step ignoring the particle, weighted
    // imposition, Eq. 16 with the pressure weighted).
    let (us, f, per_d) = contrast(16, ForcingKind::Paper, None, "paper coupling")?;
    rows.push(Row::relative(
        format!("fluid force, paper coupling, {per_d:.1} cells/d"),
        f,
        f_ref,
        f64::INFINITY,
        0.0,
    ));
    let paper_point = vec![(per_d, ((us - u_ref).abs() / u_ref).max(1e-6))];
    let plot = if comm.rank() == 0 {
        let p = out.join("zick_homsy.png");
        let series: Vec<Series> = vec![
            ("implicit forcing (default)".into(), err_series, true),
            ("paper section 3.2 as printed".into(), paper_point, false),
        ];
        plot_xy(
            &p,
            "Zick & Homsy, SC array c = 0.027: error of the superficial velocity",
            "cells per diameter",
            "|U_s - U_ref| / U_ref",
            &series,
            true,
            true,
            None,
        )?;
        Some(p)
    } else {
        None
    };
    let dt = case.flow.as_ref().map_or(0.0, |f| f.dt);
    Ok((
        format!(
            "Stokes flow through a simple cubic array of fixed spheres, c = 0.027 (Zick & Homsy 1982, K = {ZICK_HOMSY_K}): \
             U_ref = rho g L^3 / (6 pi mu a K) = {u_ref:.5e}; the fluid force balances rho g (L^3 - V); dt = {dt:e}"
        ),
        rows,
        plot,
    ))
}

/// Brown & Lawler (2003), paper Eq. 56.
pub fn brown_lawler_cd(re: f64) -> f64 {
    24.0 / re * (1.0 + 0.15 * re.powf(0.681)) + 0.407 / (1.0 + 8710.0 / re)
}

/// Terminal velocity of a sphere (diameter `d`, densities `rho_p`, `rho_f`, viscosity
/// `mu`, gravity `g`) in unbounded fluid with the drag of Eq. 56: the root of
/// $C_d(Re(u))\,u^2 = \frac43\frac{\rho_p-\rho_f}{\rho_f} g d$ (Eq. 54), by bisection.
pub fn terminal_velocity_unbounded(d: f64, rho_p: f64, rho_f: f64, mu: f64, g: f64) -> f64 {
    let rhs = 4.0 / 3.0 * (rho_p - rho_f) / rho_f * g * d;
    let f = |u: f64| brown_lawler_cd(rho_f * u * d / mu) * u * u - rhs;
    let (mut lo, mut hi) = (1e-12f64, 1e3f64);
    for _ in 0..200 {
        let mid = (lo * hi).sqrt();
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    (lo * hi).sqrt()
}

/// Wall factor $u/u_\infty$ of a sphere settling on the axis of a square duct of side
/// `width`: Di Felice (1996), $((1-\lambda)/(1-0.33\lambda))^{\alpha}$ with $\alpha =
/// (3.3 + 0.085 Re)/(1 + 0.1 Re)$ (fitted for circular tubes, 0.01 < Re < 200), with the
/// square duct's equivalent blockage $\lambda = 0.904\,d/W$: the ratio of the Stokes
/// wall coefficients of a square (1.903) and a circular (2.104) cross-section (Happel &
/// Brenner 1965). To first order at $Re \to 0$ this gives $1 - 2.00\,d/W$ ($3.3 \cdot
/// 0.67 \cdot 0.904$; Di Felice's own tube coefficient is 2.21 against Haberman's 2.104),
/// against 1.903 for the square duct: 5 % of the wall effect, 1 % of the velocity at
/// d/W = 0.1.
pub fn wall_factor_square_duct(d: f64, width: f64, re: f64) -> f64 {
    let lambda = 1.903 / 2.104 * d / width;
    let alpha = (3.3 + 0.085 * re) / (1.0 + 0.1 * re);
    ((1.0 - lambda) / (1.0 - 0.33 * lambda)).powf(alpha)
}

/// Terminal velocity in the box: the unbounded one times the wall factor at the box's
/// own Reynolds number (fixed point).
pub fn terminal_velocity_in_duct(
    d: f64,
    width: f64,
    rho_p: f64,
    rho_f: f64,
    mu: f64,
    g: f64,
) -> f64 {
    let u_inf = terminal_velocity_unbounded(d, rho_p, rho_f, mu, g);
    let mut u = u_inf;
    for _ in 0..50 {
        u = u_inf * wall_factor_square_duct(d, width, rho_f * u * d / mu);
    }
    u
}

/// The mean settling speed $-v_z$ of a (time, vz) curve over samples with $t_0 < t \le t_1$
/// (NaN if none).
fn window_mean(curve: &[(f64, f64)], t0: f64, t1: f64) -> f64 {
    let w: Vec<f64> = curve
        .iter()
        .filter(|c| c.0 > t0 && c.0 <= t1)
        .map(|c| -c.1)
        .collect();
    w.iter().sum::<f64>() / w.len() as f64
}

/// The terminal settling speed of a (time, vz) curve: its mean over the last tenth of
/// the run.
fn terminal_speed(curve: &[(f64, f64)]) -> f64 {
    let t_end = curve.last().map_or(0.0, |c| c.0);
    window_mean(curve, 0.9 * t_end, t_end)
}

/// The settling velocity of particle 0 from a run's `particles.csv`: (times, vz).
fn settling_curve(csv: &Path) -> Result<Vec<(f64, f64)>, String> {
    Ok(track(csv)?.into_iter().map(|(t, _, vz)| (t, vz)).collect())
}

/// (time, z, v_z) of particle 0.
type Track = Vec<(f64, f64, f64)>;

/// (time, z, v_z) of particle 0 from a run's `particles.csv`.
fn track(csv: &Path) -> Result<Track, String> {
    let all = tracks(csv)?;
    let p0 = all
        .first()
        .ok_or_else(|| format!("{}: no particle 0", csv.display()))?;
    Ok(p0.iter().map(|s| (s.t, s.x[2], s.v[2])).collect())
}

/// When a falling gap curve first reaches `h` (linear between the samples around it).
fn crossing_time(curve: &[(f64, f64)], h: f64) -> Option<f64> {
    let k = curve.iter().position(|p| p.1 <= h)?;
    if k == 0 {
        return Some(curve[0].0);
    }
    let (a, b) = (curve[k - 1], curve[k]);
    Some(a.0 + (b.0 - a.0) * (a.1 - h) / (a.1 - b.1))
}

/// The final approach to the wall: the computed gap curve shifted in time so that it
/// crosses `h` (diameters) when the measured one does, then the RMS of (computed −
/// measured) at the measured points after that crossing, and how many; (NaN, 0) when
/// either curve never comes down to `h`. The full-curve RMS is dominated by when the
/// sphere arrives (the start height, the acceleration); this measures how it slows
/// down near the wall, which is what the lubrication correction acts on.
pub(crate) fn approach_deviation(
    computed: &[(f64, f64)],
    reference: &[(f64, f64)],
    h: f64,
) -> (f64, usize) {
    let (Some(tc), Some(tr)) = (crossing_time(computed, h), crossing_time(reference, h)) else {
        return (f64::NAN, 0);
    };
    let d: Vec<f64> = reference
        .iter()
        .filter(|p| p.0 > tr)
        .filter_map(|&(t, r)| interpolate(computed, t - tr + tc).map(|c| c - r))
        .collect();
    if d.is_empty() {
        return (f64::NAN, 0);
    }
    (
        (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt(),
        d.len(),
    )
}

/// Where the final approach of [`approach_deviation`] starts [d].
const APPROACH_GAP: f64 = 1.0;

/// ten Cate et al. (2002), experiments E1–E4: case file, reference curve suffix.
const TEN_CATE: [(&str, &str, &str); 4] = [
    ("E1", "e1", "Re1_5"),
    ("E2", "e2", "Re4_1"),
    ("E3", "e3", "Re11_6"),
    ("E4", "e4", "Re32_2"),
];

/// The runs of the ten Cate validation (their folders; `--only` picks from these).
pub const TEN_CATE_RUNS: [&str; 5] = ["e1", "e1-lubrication", "e2", "e3", "e4"];

/// One coupled run of `case` (with the parameter overrides of `opts`) into `dir`: its
/// wall time and cells. With `opts.reuse`, a finished run already in `dir` (its
/// summary.json newer than the case file) is read instead of run again.
pub(crate) fn cached_run(
    case: &Case,
    dir: &Path,
    opts: &Options,
    comm: &SimpleCommunicator,
) -> Result<(f64, f64), String> {
    let case = &opts.mesh(case);
    if opts.reuse {
        let done = crate::study::finished(dir, case)
            .map_err(|e| format!("{}: {e}", case.path.display()))?;
        if let Some(s) = done {
            return Ok((s.wall_s, s.cells as f64));
        }
    }
    let run = RunOptions {
        out: Some(dir.to_path_buf()),
        write_fields: None,
        variant: None,
        progress: crate::simulation::Progress::Quiet,
    };
    let s = crate::simulation::run(case, comm, &run)
        .map_err(|e| format!("{}: {e}", case.path.display()))?;
    Ok((s.wall_s, s.cells as f64))
}

/// One ten Cate run: the track of the sphere, wall time, cells.
fn ten_cate_run(
    case: &Case,
    dir: &Path,
    opts: &Options,
    comm: &SimpleCommunicator,
) -> Result<(Track, f64, f64), String> {
    use mpi::traits::Communicator;
    let (wall, cells) = cached_run(case, dir, opts, comm)?;
    let t = if comm.rank() == 0 {
        track(&dir.join("particles.csv"))?
    } else {
        vec![(0.0, 0.0, 0.0)]
    };
    Ok((t, wall, cells))
}

fn ten_cate(
    out: &Path,
    cases: &Path,
    opts: &Options,
    comm: &SimpleCommunicator,
) -> Result<Outcome, String> {
    use mpi::traits::Communicator;
    let quick = opts.quick;
    let reference = cases.join("../../shared/reference");
    let table = reference.join("tencate2002_terminal_velocities.csv");
    let text = std::fs::read_to_string(&table).map_err(|e| format!("{}: {e}", table.display()))?;
    // case,Re_nominal,rho_f,mu_f,u_inf,u_max_exp,...
    let u_max_exp = |name: &str| -> Result<f64, String> {
        text.lines()
            .find(|l| l.starts_with(&format!("{name},")))
            .and_then(|l| l.split(',').nth(5))
            .and_then(|x| x.parse().ok())
            .ok_or_else(|| format!("{}: no u_max_exp for {name}", table.display()))
    };
    // E3 last: its run is also level 2 of the study (`--reuse` can pick it up).
    let which: &[usize] = if quick { &[3] } else { &[3, 0, 1, 2] };
    let mut rows = Vec::new();
    let (mut v_series, mut g_series): (Vec<Series>, Vec<Series>) = (Vec::new(), Vec::new());
    // The final approach: each gap curve shifted to cross APPROACH_GAP at t = 0.
    let mut a_series: Vec<Series> = Vec::new();
    let approach = |curve: &[(f64, f64)]| -> Vec<(f64, f64)> {
        match crossing_time(curve, APPROACH_GAP) {
            None => Vec::new(),
            Some(tc) => curve
                .iter()
                .filter(|p| p.1 < 1.5 * APPROACH_GAP)
                .map(|&(t, h)| (t - tc, h))
                .collect(),
        }
    };
    let mut gap_rms_e1 = None;
    for &k in which {
        let (name, file, tag) = TEN_CATE[k];
        let path = opts.case_file(cases, &format!("ten-cate/{file}"))?;
        let mut case = Case::load(&path).map_err(|e| e.to_string())?;
        let d = 0.015;
        if quick {
            // 4 cells per diameter, the acceleration phase only.
            let mut p = case.mesh_parameters.clone();
            p.insert("h".into(), 0.00375);
            p.insert("z0".into(), 0.00375);
            case = case.with_mesh(None, p);
            if let Some(f) = case.flow.as_mut() {
                f.end_time = QUICK_TEN_CATE_END;
            }
        }
        let v_ref: Vec<(f64, f64)> =
            reference_curve(&reference.join(format!("tencate2002_{tag}_velocity.csv")))?;
        let g_ref: Vec<(f64, f64)> =
            reference_curve(&reference.join(format!("tencate2002_{tag}_gap.csv")))?;
        let u_max = u_max_exp(name)?;
        let mut variants = vec![(false, out.join(file))];
        if k == 0 && !quick {
            variants.push((true, out.join("e1-lubrication")));
        }
        variants.retain(|(_, dir)| {
            let run = dir.file_name().and_then(|f| f.to_str()).unwrap_or_default();
            opts.only.is_empty() || opts.only.iter().any(|o| o == run)
        });
        if variants.is_empty() {
            continue;
        }
        for (lub, dir) in variants {
            let mut c = case.clone();
            if lub {
                if let Some(cp) = c.file.coupling.as_mut() {
                    cp.lubrication = Some(Default::default());
                }
            }
            let (tr, wall, cells) = ten_cate_run(&c, &dir, opts, comm)?;
            if comm.rank() != 0 {
                continue;
            }
            let label = if lub {
                format!("{name} + lubrication")
            } else {
                name.to_string()
            };
            let v: Vec<(f64, f64)> = tr.iter().map(|&(t, _, vz)| (t, vz)).collect();
            let radius = d / 2.0;
            let g: Vec<(f64, f64)> = tr.iter().map(|&(t, z, _)| (t, (z - radius) / d)).collect();
            let peak = v.iter().map(|x| -x.1).fold(0.0, f64::max);
            if quick {
                // Short of the peak: the velocity reached, against the measured curve.
                let (t_end, u_end) = v.last().copied().unwrap_or((0.0, f64::NAN));
                let u_exp = interpolate(&v_ref, t_end).unwrap_or(f64::NAN);
                rows.push(Row::relative(
                    format!("{label}: velocity at t = {t_end} s vs the measured curve, {cells:.0} cells"),
                    -u_end,
                    -u_exp,
                    QUICK_TEN_CATE_TOL,
                    wall,
                ));
            } else {
                rows.push(Row::relative(
                    format!(
                        "{label}: peak settling velocity vs experiment (Table 2), {cells:.0} cells"
                    ),
                    peak,
                    u_max,
                    0.05,
                    wall,
                ));
            }
            let (rv, nv) = rms_deviation(&v, &v_ref);
            rows.push(Row {
                label: format!("{label}: velocity curve, RMS deviation / u_max at {nv} points"),
                value: rv,
                reference: u_max,
                error: rv / u_max,
                tolerance: if quick {
                    QUICK_TEN_CATE_TOL
                } else {
                    f64::INFINITY
                },
                wall_s: 0.0,
            });
            if !quick {
                let (rg, ng) = rms_deviation(&g, &g_ref);
                rows.push(Row {
                    label: format!("{label}: gap curve h/d, RMS deviation at {ng} points"),
                    value: rg,
                    reference: 0.0,
                    error: rg,
                    tolerance: f64::INFINITY,
                    wall_s: 0.0,
                });
                let (ra, na) = approach_deviation(&g, &g_ref, APPROACH_GAP);
                rows.push(Row {
                    label: format!(
                        "{label}: final approach (measured h/d < {APPROACH_GAP}, curves shifted to cross it together), RMS at {na} points"
                    ),
                    value: ra,
                    reference: 0.0,
                    error: ra,
                    tolerance: f64::INFINITY,
                    wall_s: 0.0,
                });
                if k == 0 {
                    match gap_rms_e1 {
                        None => gap_rms_e1 = Some((rg, ra)),
                        Some((without, without_approach)) => {
                            rows.push(Row {
                                label: "E1: gap RMS with lubrication / without (must be < 1)"
                                    .into(),
                                value: rg,
                                reference: without,
                                error: rg / without,
                                tolerance: 1.0,
                                wall_s: 0.0,
                            });
                            rows.push(Row {
                                label: "E1: final-approach RMS with lubrication / without (must be < 1)"
                                    .into(),
                                value: ra,
                                reference: without_approach,
                                error: ra / without_approach,
                                tolerance: 1.0,
                                wall_s: 0.0,
                            });
                        }
                    }
                }
            }
            v_series.push((
                format!("{label} meniscus"),
                v.iter().map(|&(t, u)| (t, -u)).collect(),
                true,
            ));
            a_series.push((format!("{label} meniscus"), approach(&g), true));
            g_series.push((format!("{label} meniscus"), g, true));
        }
        v_series.push((
            format!("{name} experiment"),
            v_ref.iter().map(|&(t, u)| (t, -u)).collect(),
            false,
        ));
        a_series.push((format!("{name} experiment"), approach(&g_ref), false));
        g_series.push((format!("{name} experiment"), g_ref, false));
    }
    let plot = if comm.rank() == 0 {
        let p = out.join("ten_cate_velocity.png");
        plot_lines(
            &p,
            "ten Cate et al. (2002): settling velocity of a 15 mm sphere",
            "t [s]",
            "-u_z [m/s]",
            &v_series,
        )?;
        plot_lines(
            &out.join("ten_cate_gap.png"),
            "ten Cate et al. (2002): gap between the sphere and the bottom",
            "t [s]",
            "h / d",
            &g_series,
        )?;
        if !quick {
            plot_lines(
                &out.join("ten_cate_approach.png"),
                "ten Cate et al. (2002): final approach (curves shifted to cross h/d = 1 at t = 0)",
                "t - t(h/d = 1) [s]",
                "h / d",
                &a_series,
            )?;
        }
        Some(p)
    } else {
        None
    };
    Ok((
        format!(
            "ten Cate et al. (2002) settling sphere d = 15 mm, 1120 kg/m3, box 100 x 100 x 160 mm, four fluids (paper Table 5): \
             peak velocity against the experiment's Table 2 (5 %), velocity and gap against the measured curves{}",
            if quick {
                format!("; quick: E4 at 4 cells per diameter to t = {QUICK_TEN_CATE_END} s, velocity reached and curve within {:.0} % of u_max", 100.0 * QUICK_TEN_CATE_TOL)
            } else {
                "; E1 also with the lubrication correction".into()
            }
        ),
        rows,
        plot,
    ))
}

/// The quick ten Cate variant: E4 to this time [s] (the acceleration phase).
const QUICK_TEN_CATE_END: f64 = 0.4;
/// Its tolerance (peak so far and curve RMS, relative to u_max).
const QUICK_TEN_CATE_TOL: f64 = 0.10;

/// Paper Tables 2–3: the seven viscosities, and the paper's own terminal velocities
/// (Table 4) for the comparison column.
const DRAG_CASES: [(f64, f64); 7] = [
    (2.5, 0.0017),
    (0.5, 0.0076),
    (0.1, 0.0356),
    (0.05, 0.066),
    (0.01, 0.1618),
    (0.005, 0.203),
    (0.003, 0.2317),
];

/// The runs of the drag validation (their folders; `--only` picks from these).
pub const DRAG_RUNS: [&str; 9] = [
    "case1",
    "case2",
    "case3",
    "case4",
    "case5",
    "case6",
    "case7",
    "case4-wide",
    "case5-wide",
];

/// The quick drag variant: case 1 (Stokes regime) to this time [s]; the wake reaches the
/// side walls in about W²/(4ν) = 0.04 s.
const QUICK_DRAG_END: f64 = 0.05;

fn drag(
    out: &Path,
    cases: &Path,
    opts: &Options,
    comm: &SimpleCommunicator,
) -> Result<Outcome, String> {
    use mpi::traits::Communicator;
    let quick = opts.quick;
    let (d, width, rho_p, rho_f, g) = (0.002, 0.02, 3000.0, 1000.0, 9.81);
    let wanted = |name: &str| opts.only.is_empty() || opts.only.iter().any(|o| o == name);
    let which: Vec<usize> = (0..if quick { 1 } else { 7 })
        .filter(|k| wanted(&format!("case{}", k + 1)))
        .collect();
    let peer_path = cases.join("drag/openfoam_wall_factor.csv");
    let peer = body_fitted::read(&peer_path)?;
    let mut rows = Vec::new();
    let mut cd_num = Vec::new();
    let mut curves = Vec::new();
    let mut terminal = std::collections::BTreeMap::new();
    for k in which {
        let (mu, u_paper) = DRAG_CASES[k];
        let path = opts.case_file(cases, &format!("drag/case{}", k + 1))?;
        let mut case = Case::load(&path).map_err(|e| e.to_string())?;
        if quick {
            // 5 cells per diameter, to where the Stokes case has settled.
            let mut p = case.mesh_parameters.clone();
            p.insert("h".into(), 0.0004);
            case = case.with_mesh(None, p);
            if let Some(f) = case.flow.as_mut() {
                f.end_time = QUICK_DRAG_END;
            }
        }
        let dir = out.join(format!("case{}", k + 1));
        let (wall, cells) = cached_run(&case, &dir, opts, comm)?;
        let curve = if comm.rank() == 0 {
            settling_curve(&dir.join("particles.csv"))?
        } else {
            vec![(0.0, 0.0)]
        };
        // The terminal velocity: the mean over the last tenth of the run (the speed
        // wavers by a few 0.1 % as the sphere crosses the cells). Still accelerating?
        // Its change from the mean over 0.7-0.8 of the run.
        let u = terminal_speed(&curve);
        let t_end = curve.last().map_or(0.0, |c| c.0);
        let earlier = window_mean(&curve, 0.7 * t_end, 0.8 * t_end);
        let re = rho_f * u * d / mu;
        let cd = 4.0 / 3.0 * (rho_p - rho_f) / rho_f * g * d / (u * u);
        let cd_bl = brown_lawler_cd(re);
        // The stated wall correction: Brown & Lawler's unbounded terminal velocity
        // times the 20 mm duct's body-fitted wall factor for this fluid.
        let u_inf = terminal_velocity_unbounded(d, rho_p, rho_f, mu, g);
        let (peer_box, peer_inf) = body_fitted::duct_and_unbounded(&peer, mu, width, &peer_path)?;
        let u_box = u_inf * (peer_box.u_t / peer_inf);
        // The bands by the unbounded Reynolds number (paper Table 3's).
        let re_inf = rho_f * u_inf * d / mu;
        let tol = if quick {
            0.10
        } else if (0.7..=80.0).contains(&re_inf) {
            0.03
        } else {
            0.05
        };
        rows.push(Row::relative(
            format!(
                "case {} (mu {mu}): u_t vs BL x body-fitted wall factor, Re {re:.3}, {cells:.0} cells",
                k + 1
            ),
            u,
            u_box,
            tol,
            wall,
        ));
        rows.push(Row::relative(
            format!(
                "case {}: u_t vs BL x Di Felice's tube correlation (reported)",
                k + 1
            ),
            u,
            terminal_velocity_in_duct(d, width, rho_p, rho_f, mu, g),
            f64::INFINITY,
            0.0,
        ));
        rows.push(Row::relative(
            format!(
                "case {}: u_t vs body-fitted OpenFOAM in the same 20 mm duct, {:.0} cells",
                k + 1,
                peer_box.cells
            ),
            u,
            peer_box.u_t,
            f64::INFINITY,
            peer_box.wall_s,
        ));
        rows.push(Row::relative(
            format!(
                "case {}: body-fitted OpenFOAM unbounded vs BL unbounded (the peer's own error)",
                k + 1
            ),
            peer_inf,
            u_inf,
            f64::INFINITY,
            0.0,
        ));
        // The peer's mesh check, where it was run: the wide duct with every band refined
        // once more (surface cells d/64), against Eq. 56 and against the standard mesh.
        if let Some(fine) = body_fitted::find(&peer, mu, body_fitted::WIDE, 1) {
            rows.push(Row::relative(
                format!(
                    "case {}: body-fitted OpenFOAM unbounded at d/64 ({:.0} cells) vs BL unbounded",
                    k + 1,
                    fine.cells
                ),
                fine.u_t,
                u_inf,
                f64::INFINITY,
                0.0,
            ));
            rows.push(Row::relative(
                format!(
                    "case {}: body-fitted OpenFOAM unbounded, d/64 vs d/32 (its mesh error)",
                    k + 1
                ),
                fine.u_t,
                peer_inf,
                f64::INFINITY,
                0.0,
            ));
        }
        rows.push(Row::relative(
            format!("case {}: C_d (Eq. 54) vs Eq. 56 raw", k + 1),
            cd,
            cd_bl,
            f64::INFINITY,
            0.0,
        ));
        rows.push(Row::relative(
            format!("case {}: u_t vs the paper's Table 4", k + 1),
            u,
            u_paper,
            f64::INFINITY,
            0.0,
        ));
        rows.push(Row {
            label: format!("case {}: u_t change over the last 20 % of the run", k + 1),
            value: u,
            reference: earlier,
            error: (u - earlier).abs() / u,
            tolerance: if quick { 0.02 } else { 0.01 },
            wall_s: 0.0,
        });
        cd_num.push((re, cd));
        curves.push((format!("mu = {mu} Pa s"), curve));
        terminal.insert(k, u);
    }
    // The wall-effect check: cases 4 and 5 (Re ~ 3 and ~ 30) in a box three times as
    // wide, the same cells around the sphere. The ratio to the 20 mm box is the box's
    // wall factor as the solver sees it, set against the correlation the rows above
    // correct with.
    // (No refined variant of the 60 mm box: with --refined only when named.)
    let wide: &[usize] = if quick || (opts.refined && opts.only.is_empty()) {
        &[]
    } else {
        &[3, 4]
    };
    for &k in wide {
        if !wanted(&format!("case{}-wide", k + 1)) {
            continue;
        }
        let (mu, _) = DRAG_CASES[k];
        let wide_width = 0.06;
        let path = opts.case_file(cases, &format!("drag/case{}_wide", k + 1))?;
        let case = Case::load(&path).map_err(|e| e.to_string())?;
        let dir = out.join(format!("case{}-wide", k + 1));
        let (wall, cells) = cached_run(&case, &dir, opts, comm)?;
        let u_wide = if comm.rank() == 0 {
            terminal_speed(&settling_curve(&dir.join("particles.csv"))?)
        } else {
            f64::NAN
        };
        let re = rho_f * u_wide * d / mu;
        let f_ratio =
            wall_factor_square_duct(d, width, re) / wall_factor_square_duct(d, wide_width, re);
        // The ratios need the 20 mm run (absent under --only without it).
        let u20 = terminal.get(&k).copied();
        if let (Some(u20), Some(a), Some(b)) = (
            u20,
            body_fitted::find(&peer, mu, width, 0),
            body_fitted::find(&peer, mu, wide_width, 0),
        ) {
            rows.push(Row::relative(
                format!(
                    "case {}: the 20 mm box's wall factor u_t(20 mm) / u_t(60 mm) vs body-fitted OpenFOAM's",
                    k + 1
                ),
                u20 / u_wide,
                a.u_t / b.u_t,
                f64::INFINITY,
                0.0,
            ));
        }
        rows.push(Row::relative(
            format!(
                "case {} in a 60 mm box: u_t vs Brown & Lawler unbounded, Re {re:.3}, {cells:.0} cells (wall-effect check)",
                k + 1
            ),
            u_wide,
            terminal_velocity_unbounded(d, rho_p, rho_f, mu, g),
            f64::INFINITY,
            wall,
        ));
        if let Some(u20) = u20 {
            rows.push(Row::relative(
                format!(
                    "case {}: the 20 mm box's wall factor u_t(20 mm) / u_t(60 mm) vs Di Felice's f(20 mm) / f(60 mm)",
                    k + 1
                ),
                u20 / u_wide,
                f_ratio,
                f64::INFINITY,
                0.0,
            ));
        }
    }
    let plot = if comm.rank() == 0 {
        let p = out.join("drag.png");
        let mut line: Vec<(f64, f64)> = (0..=60)
            .map(|i| {
                let re = 10f64.powf(-3.0 + 6.0 * i as f64 / 60.0);
                (re, brown_lawler_cd(re))
            })
            .collect();
        line.retain(|x| x.1.is_finite());
        let series: Vec<Series> = vec![
            ("Brown & Lawler (Eq. 56)".into(), line, true),
            ("meniscus, C_d from u_t (Eq. 54)".into(), cd_num, false),
        ];
        plot_xy(
            &p,
            "Drag coefficient of a settling sphere (paper Tables 2-4)",
            "Re",
            "C_d",
            &series,
            true,
            true,
            None,
        )?;
        let pv = out.join("drag_velocity.png");
        let series: Vec<Series> = curves
            .into_iter()
            .map(|(n, c)| (n, c.into_iter().map(|(t, v)| (t, -v)).collect(), true))
            .collect();
        plot_lines(
            &pv,
            "Settling velocity against time",
            "t [s]",
            "-v_z [m/s]",
            &series,
        )?;
        Some(p)
    } else {
        None
    };
    Ok((
        format!(
            "Settling sphere d = 2 mm, 3000 in 1000 kg/m3, box 20 x 20 x 60 mm (paper Tables 2-4): terminal velocity against \
             Brown & Lawler (Eq. 56) times the 20 mm duct's wall factor from body-fitted OpenFOAM runs in a 20 mm and a 120 mm duct \
             (240 mm too for the Stokes cases; cases/drag/openfoam_wall_factor.csv), and times Di Felice's (1996) tube correlation for comparison; \
             C_d raw as in the paper's Table 4; the box's own wall factor from cases 4 and 5 in a 60 mm box{}",
            if quick {
                format!("; quick: case 1 at 5 cells per diameter to t = {QUICK_DRAG_END} s")
            } else if !opts.only.is_empty() {
                format!("; only the runs {} (--only)", opts.only.join(", "))
            } else {
                String::new()
            }
        ),
        rows,
        plot,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eq. 56 reproduces the C_d column of the paper's Table 4 at its tabulated Re
    /// (../shared/reference/brown_lawler_seed_table4.csv), to its 4-5 printed digits.
    #[test]
    fn brown_lawler_matches_the_tabulated_values() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../shared/reference/brown_lawler_seed_table4.csv");
        let text = std::fs::read_to_string(&path).unwrap();
        let mut n = 0;
        for line in text
            .lines()
            .filter(|l| !l.starts_with('#') && !l.starts_with("mu"))
        {
            let f: Vec<f64> = line.split(',').map(|x| x.trim().parse().unwrap()).collect();
            let (re, cd_exp) = (f[1], f[4]);
            assert!(
                (brown_lawler_cd(re) - cd_exp).abs() < 2e-4 * cd_exp,
                "Re {re}: {} vs {cd_exp}",
                brown_lawler_cd(re)
            );
            n += 1;
        }
        assert_eq!(n, 7);
    }

    /// The terminal speed is the mean over the last tenth of the run: a speed wavering
    /// by ±0.4 % about 1.36e-3 m/s (drag case 1 at 8 cells per diameter) gives the mean,
    /// not the last sample; the steadiness window 0.7-0.8 of the run likewise.
    /// The final-approach measure ignores when the sphere arrives and sees how it slows
    /// down: a track that is the measured curve 0.4 s early scores 0, one that is also
    /// 0.05 d low below the crossing scores 0.05, and one that never comes down to 1 d
    /// scores NaN (a failure, not a pass).
    #[test]
    fn final_approach_is_measured_after_the_crossing() {
        let measured: Vec<(f64, f64)> = (0..=40)
            .map(|i| {
                let t = 0.1 * i as f64;
                (t, 2.0 * (-0.6 * t).exp())
            })
            .collect();
        let early: Vec<(f64, f64)> = (0..=400)
            .map(|i| {
                let t = 0.01 * i as f64;
                (t, 2.0 * (-0.6 * (t + 0.4)).exp())
            })
            .collect();
        let (rms, n) = approach_deviation(&early, &measured, 1.0);
        assert!(n > 20 && rms < 1e-3, "{rms} at {n}");
        // The full-curve RMS sees the 0.4 s offset.
        assert!(rms_deviation(&early, &measured).0 > 0.05);
        // (the step at the crossing moves it by less than one 10 ms sample: 0.006 d)
        let low: Vec<(f64, f64)> = early
            .iter()
            .map(|&(t, h)| (t, if h < 1.0 { h - 0.05 } else { h }))
            .collect();
        let (rms, _) = approach_deviation(&low, &measured, 1.0);
        assert!((rms - 0.05).abs() < 1e-2, "{rms}");
        let hovering: Vec<(f64, f64)> = early.iter().map(|&(t, h)| (t, h.max(1.2))).collect();
        assert!(approach_deviation(&hovering, &measured, 1.0).0.is_nan());
    }

    #[test]
    fn terminal_speed_is_the_mean_of_the_last_tenth() {
        let curve: Vec<(f64, f64)> = (0..=100)
            .map(|i| {
                let t = 1e-3 * i as f64;
                let wobble = if i % 2 == 0 { 1.004 } else { 0.996 };
                (
                    t,
                    -1.36e-3 * wobble * if i < 20 { i as f64 / 20.0 } else { 1.0 },
                )
            })
            .collect();
        let u = terminal_speed(&curve);
        assert!((u - 1.36e-3).abs() < 1e-3 * 1.36e-3, "{u}");
        assert!((curve.last().unwrap().1 + u).abs() > 3e-3 * u);
        let earlier = window_mean(&curve, 0.07, 0.08);
        assert!((earlier - 1.36e-3).abs() < 1e-3 * 1.36e-3, "{earlier}");
        assert!(window_mean(&curve, 0.2, 0.2).is_nan());
    }

    /// The terminal velocity solves Eq. 54 with Eq. 56; the Stokes limit is
    /// (ρp − ρf) g d² / (18 μ (1 + 0.15 Re^0.681)); the square-duct wall factor tends to
    /// 1 − 3.3·0.67·0.904 d/W + O(λ²) at small Re and blockage, about 5 % above the
    /// square duct's Stokes coefficient 1.903.
    #[test]
    fn terminal_velocity_and_wall_factor_limits() {
        let (d, rp, rf, mu, g) = (0.002, 3000.0, 1000.0, 2.5, 9.81);
        let u = terminal_velocity_unbounded(d, rp, rf, mu, g);
        let re = rf * u * d / mu;
        let cd = 4.0 / 3.0 * (rp - rf) / rf * g * d / (u * u);
        assert!((cd - brown_lawler_cd(re)).abs() < 1e-9 * cd);
        let stokes = (rp - rf) * g * d * d / (18.0 * mu) / (1.0 + 0.15 * re.powf(0.681));
        assert!((u - stokes).abs() < 1e-3 * stokes, "{u} vs {stokes}");
        let lambda = 1e-3;
        let f = wall_factor_square_duct(lambda, 1.0, 0.0);
        let first = 3.3 * 0.67 * 1.903 / 2.104;
        assert!(
            (f - (1.0 - first * lambda)).abs() < 5.0 * lambda * lambda,
            "{f}"
        );
        assert!((first - 1.903).abs() < 0.06 * 1.903);
        // The box velocity is the unbounded one times the factor at its own Re.
        let ub = terminal_velocity_in_duct(d, 0.02, rp, rf, 0.5, g);
        let ui = terminal_velocity_unbounded(d, rp, rf, 0.5, g);
        let f = wall_factor_square_duct(d, 0.02, rf * ub * d / 0.5);
        assert!((ub - f * ui).abs() < 1e-12 * ub);
    }
}
