//! DEM verification and validation (`meniscus validate NAME`): each check compares the
//! engine against an analytic result with a stated tolerance, reports error and cost,
//! and writes `validation.json` and a PNG.
//!
//! | name | what | reference | tolerance |
//! |---|---|---|---|
//! | `restitution` | normal impact on a wall and between two spheres, e = 0.1…0.9, at 25/50/100/200 steps per contact | input e | 1 % from 100 steps per contact |
//! | `contact-duration` | elastic impact (e = 1) | Hertz: $t_c = 2.9433\,\delta_{max}/v_0$ | 2 % |
//! | `oblique-impact` | sphere on a wall, impact angles 5…85° | sliding limit $\omega R = \tfrac52\mu(1+e)v_n$, $v_t' = v_t - \mu(1+e)v_n$ | 5 % |
//! | `energy` | 10⁵ steps of elastic frictionless spheres in a walled box, dt = 0.2…0.025 Rayleigh | conserved total energy | 1e-6 relative at 0.025 Rayleigh |
//! | `vdw-pp`, `vdw-pw` | force along an approach path, cases/vdw-pp, cases/vdw-pw (Table A.1) | Eqs. A.1, A.2, constant below $h_{min}$ | 1e-10 relative |
//! | `packing-sc`, `packing-hcp` | single layers, cases/packing-sc, cases/packing-hcp | Eqs. A.5, A.6 | 1e-9 |

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::io::plot::{plot_xy, Series};
use crate::particles::config::hertz_duration;
use crate::particles::dem::{Constraint, Dem, DemSetup, Domain, NewParticle};
use crate::particles::material::{Material, PairLaw, PairProps};
use crate::particles::walls::{Wall, WallShape};
use crate::particles::Vec3;

/// One compared quantity.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Row {
    /// What was measured.
    pub label: String,
    /// Measured value.
    pub value: f64,
    /// Reference value.
    pub reference: f64,
    /// Error (relative unless the label says otherwise).
    pub error: f64,
    /// Tolerance on the error (infinite: reported only).
    pub tolerance: f64,
    /// Wall time of this measurement [s].
    pub wall_s: f64,
}

impl Row {
    /// A row whose error is $|value - reference| / |reference|$.
    pub fn relative(label: String, value: f64, reference: f64, tolerance: f64, wall_s: f64) -> Row {
        Row {
            label,
            value,
            reference,
            error: (value - reference).abs() / reference.abs(),
            tolerance,
            wall_s,
        }
    }

    /// Within tolerance.
    pub fn pass(&self) -> bool {
        self.error <= self.tolerance
    }
}

/// Result of one validation.
#[derive(Debug, Clone, Serialize)]
pub struct Validation {
    /// Name.
    pub name: String,
    /// What it checks and against what.
    pub description: String,
    /// The comparisons.
    pub rows: Vec<Row>,
    /// Total wall time [s].
    pub wall_s: f64,
    /// Plot written.
    pub plot: Option<PathBuf>,
    /// All rows within tolerance.
    pub pass: bool,
}

/// Names accepted by [`run`].
pub const NAMES: [&str; 8] = [
    "restitution",
    "contact-duration",
    "oblique-impact",
    "energy",
    "vdw-pp",
    "vdw-pw",
    "packing-sc",
    "packing-hcp",
];

/// Runs the validation `name`, writing into `out`. `quick` shortens ladders (tests).
/// `cases` is the repository's `cases/` folder (for the case-file validations).
pub fn run(name: &str, out: &Path, cases: &Path, quick: bool) -> Result<Validation, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let t0 = Instant::now();
    let (description, rows, plot) = match name {
        "restitution" => restitution(out, quick)?,
        "contact-duration" => contact_duration(out, quick)?,
        "oblique-impact" => oblique_impact(out, quick)?,
        "energy" => energy(quick)?,
        "vdw-pp" => van_der_waals(out, &cases.join("vdw-pp/case.toml"), false)?,
        "vdw-pw" => van_der_waals(out, &cases.join("vdw-pw/case.toml"), true)?,
        "packing-sc" => packing(
            out,
            &cases.join("packing-sc/case.toml"),
            std::f64::consts::PI / 6.0,
        )?,
        "packing-hcp" => packing(
            out,
            &cases.join("packing-hcp/case.toml"),
            std::f64::consts::PI / (3.0 * 3f64.sqrt()),
        )?,
        other => {
            return Err(format!(
                "unknown validation `{other}` (known: {})",
                NAMES.join(", ")
            ))
        }
    };
    finish(name, t0, (description, rows, plot), Some(out))
}

/// The validation `name` from its outcome, started at `t0`; written as
/// `validation.json` into `out` if given (rank 0).
pub(crate) fn finish(
    name: &str,
    t0: Instant,
    (description, rows, plot): Outcome,
    out: Option<&Path>,
) -> Result<Validation, String> {
    let pass = rows.iter().all(Row::pass);
    let v = Validation {
        name: name.to_string(),
        description,
        rows,
        wall_s: t0.elapsed().as_secs_f64(),
        plot,
        pass,
    };
    if let Some(out) = out {
        let text = serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?;
        std::fs::write(out.join("validation.json"), text + "\n")
            .map_err(|e| format!("{}: {e}", out.display()))?;
    }
    Ok(v)
}

/// The table printed by `meniscus validate`.
pub fn table(v: &Validation) -> String {
    let mut s = format!("{}: {}\n", v.name, v.description);
    s += &format!(
        "{:<44} {:>14} {:>14} {:>10} {:>9} {:>9} {}\n",
        "quantity", "value", "reference", "error", "tol", "wall_s", ""
    );
    for r in &v.rows {
        s += &format!(
            "{:<44} {:>14.8e} {:>14.8e} {:>10.2e} {:>9} {:>9.3} {}\n",
            r.label,
            r.value,
            r.reference,
            r.error,
            if r.tolerance.is_finite() {
                format!("{:.1e}", r.tolerance)
            } else {
                "-".into()
            },
            r.wall_s,
            if r.pass() { "ok" } else { "FAIL" }
        );
    }
    s += &format!(
        "{}: {} in {:.2} s\n",
        v.name,
        if v.pass { "PASS" } else { "FAIL" },
        v.wall_s
    );
    s
}

/// (description, rows, plot) of one validation.
pub(crate) type Outcome = (String, Vec<Row>, Option<PathBuf>);

fn material(name: &str, density: f64, e: f64, nu: f64) -> Material {
    Material {
        name: name.into(),
        density,
        youngs_modulus: e,
        poisson_ratio: nu,
    }
}

fn two_body_setup(mat: Material, law: PairLaw, wall: bool, dt: f64) -> DemSetup {
    let walls = if wall {
        vec![Wall {
            name: "floor".into(),
            material: 0,
            shape: WallShape::Plane {
                point: Vec3::zeros(),
                normal: Vec3::z(),
            },
        }]
    } else {
        vec![]
    };
    DemSetup {
        materials: vec![mat],
        laws: vec![law],
        walls,
        domain: Domain {
            lo: Vec3::new(-0.1, -0.1, 0.0),
            hi: Vec3::new(0.1, 0.1, 0.1),
            periodic: [false; 3],
        },
        gravity: Vec3::zeros(),
        fluid_density: 0.0,
        van_der_waals: None,
        constraint: Constraint::FREE,
        dt,
        skin: 0.0,
        max_overlap: 0.5,
        predict_velocity: true,
    }
}

/// One normal impact: returns (restitution, contact duration) measured with the
/// contact start and end interpolated linearly in the overlap.
fn normal_impact(
    mat: &Material,
    e: f64,
    wall: bool,
    v0: f64,
    steps_per_contact: f64,
) -> Result<(f64, f64), String> {
    let r: f64 = 1e-3;
    let law = PairLaw {
        restitution: e,
        friction: 0.0,
        rolling_friction: 0.0,
    };
    let m = mat.density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let p = PairProps::new(mat, mat, &law);
    let tc = if wall {
        hertz_duration(m, r, p.e_star, v0)
    } else {
        hertz_duration(0.5 * m, 0.5 * r, p.e_star, 2.0 * v0)
    };
    let dt = tc / steps_per_contact;
    let gap = 0.5 * v0 * tc; // starts a quarter contact away
    let mut dem = Dem::new(two_body_setup(mat.clone(), law, wall, dt));
    let ball = |x: Vec3, v: Vec3| NewParticle {
        x,
        v,
        w: Vec3::zeros(),
        radius: r,
        material: 0,
        prescribed: false,
    };
    if wall {
        dem.add(&[ball(Vec3::new(0.0, 0.0, r + gap), Vec3::new(0.0, 0.0, -v0))]);
    } else {
        dem.add(&[
            ball(Vec3::new(0.0, 0.0, 0.05 - r - gap), Vec3::new(0.0, 0.0, v0)),
            ball(
                Vec3::new(0.0, 0.0, 0.05 + r + gap),
                Vec3::new(0.0, 0.0, -v0),
            ),
        ]);
    }
    let overlap = |d: &Dem| -> f64 {
        if wall {
            r - d.particles.x[0].z
        } else {
            2.0 * r - (d.particles.x[0] - d.particles.x[1]).norm()
        }
    };
    let (mut start, mut end) = (None, None);
    let mut prev = overlap(&dem);
    let max_steps = (20.0 * steps_per_contact) as u64 + 100;
    for _ in 0..max_steps {
        dem.advance().map_err(|e| e.to_string())?;
        let now = overlap(&dem);
        if start.is_none() && now > 0.0 {
            start = Some(dem.time - dt * now / (now - prev));
        }
        if start.is_some() && end.is_none() && now <= 0.0 {
            end = Some(dem.time - dt * now / (now - prev));
        }
        if end.is_some() && dem.time > end.unwrap_or(0.0) + 2.0 * dt {
            break;
        }
        prev = now;
    }
    let (Some(s), Some(t)) = (start, end) else {
        return Err("the spheres did not separate".into());
    };
    let e_measured = if wall {
        dem.particles.v[0].z / v0
    } else {
        let (a, b) = (dem.index_of(0).unwrap_or(0), dem.index_of(1).unwrap_or(1));
        (dem.particles.v[b].z - dem.particles.v[a].z) / (2.0 * v0)
    };
    Ok((e_measured, t - s))
}

fn soft() -> Material {
    // The LIGGGHTS settling peer's beads (E = 5 MPa, ν = 0.45, ρ = 2500).
    material("beads", 2500.0, 5e6, 0.45)
}

fn restitution(out: &Path, quick: bool) -> Result<Outcome, String> {
    let mat = soft();
    let es: Vec<f64> = (1..=9).map(|k| k as f64 / 10.0).collect();
    let ladder: &[f64] = if quick {
        &[100.0]
    } else {
        &[25.0, 50.0, 100.0, 200.0]
    };
    let mut rows = Vec::new();
    let mut series: Vec<Series> = Vec::new();
    for &wall in &[true, false] {
        for &n in ladder {
            let mut pts = Vec::new();
            for &e in &es {
                let t = Instant::now();
                let (em, _) = normal_impact(&mat, e, wall, 1.0, n)?;
                let err = (em - e).abs() / e;
                pts.push((e, err));
                rows.push(Row {
                    label: format!(
                        "{} e={e:.1} {n} steps/contact",
                        if wall { "wall" } else { "pair" }
                    ),
                    value: em,
                    reference: e,
                    error: err,
                    tolerance: if n >= 100.0 { 0.01 } else { f64::INFINITY },
                    wall_s: t.elapsed().as_secs_f64(),
                });
            }
            series.push((
                format!("{} {n} steps", if wall { "wall" } else { "pair" }),
                pts,
                false,
            ));
        }
    }
    let plot = out.join("restitution.png");
    plot_xy(
        &plot,
        "restitution error vs input (Hertz, v = 1 m/s)",
        "input e",
        "|e_measured - e| / e",
        &series,
        false,
        true,
        Some(0.01),
    )?;
    Ok((
        "normal impacts sphere-wall and sphere-sphere, E = 5 MPa, R = 1 mm, v = 1 m/s; dt = contact duration / steps".into(),
        rows,
        Some(plot),
    ))
}

fn contact_duration(out: &Path, quick: bool) -> Result<Outcome, String> {
    let mat = soft();
    let vs: &[f64] = if quick { &[1.0] } else { &[0.1, 0.3, 1.0, 3.0] };
    let mut rows = Vec::new();
    let mut pts_w = Vec::new();
    let mut pts_p = Vec::new();
    let r: f64 = 1e-3;
    let m = mat.density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let law = PairLaw {
        restitution: 1.0,
        friction: 0.0,
        rolling_friction: 0.0,
    };
    let p = PairProps::new(&mat, &mat, &law);
    for &v in vs {
        for &wall in &[true, false] {
            let t = Instant::now();
            let (e, tc) = normal_impact(&mat, 1.0, wall, v, 100.0)?;
            let exact = if wall {
                hertz_duration(m, r, p.e_star, v)
            } else {
                hertz_duration(0.5 * m, 0.5 * r, p.e_star, 2.0 * v)
            };
            let err = (tc - exact).abs() / exact;
            if wall { &mut pts_w } else { &mut pts_p }.push((v, err));
            rows.push(Row {
                label: format!(
                    "{} v={v} m/s contact duration",
                    if wall { "wall" } else { "pair" }
                ),
                value: tc,
                reference: exact,
                error: err,
                tolerance: 0.02,
                wall_s: t.elapsed().as_secs_f64(),
            });
            rows.push(Row {
                label: format!(
                    "{} v={v} m/s restitution (e = 1)",
                    if wall { "wall" } else { "pair" }
                ),
                value: e,
                reference: 1.0,
                error: (e - 1.0).abs(),
                tolerance: 1e-3,
                wall_s: 0.0,
            });
        }
    }
    let plot = out.join("contact_duration.png");
    plot_xy(
        &plot,
        "Hertz contact duration error (e = 1, 100 steps per contact)",
        "impact velocity [m/s]",
        "relative error",
        &[("wall".into(), pts_w, false), ("pair".into(), pts_p, false)],
        true,
        true,
        Some(0.02),
    )?;
    Ok((
        "elastic normal impacts against the Hertz contact duration t_c = 2.9433 (15 m*/(16 E* sqrt R*))^(2/5) v^(-1/5)".into(),
        rows,
        Some(plot),
    ))
}

fn oblique_impact(out: &Path, quick: bool) -> Result<Outcome, String> {
    // An alumina sphere like the one of Kharaz, Gorham & Salman's oblique-impact
    // experiments (the standard test of Di Renzo & Di Maio 2004).
    let mat = material("alumina", 4000.0, 3.8e11, 0.23);
    let (r, e, mu, v): (f64, f64, f64, f64) = (2.5e-3, 0.98, 0.092, 3.9);
    let law = PairLaw {
        restitution: e,
        friction: mu,
        rolling_friction: 0.0,
    };
    let m = mat.density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let tc = hertz_duration(m, r, PairProps::new(&mat, &mat, &law).e_star, v);
    let angles: Vec<f64> = if quick {
        vec![70.0, 80.0]
    } else {
        (1..=17).map(|k| 5.0 * k as f64).collect()
    };
    let threshold = 3.5 * mu * (1.0 + e);
    let mut rows = Vec::new();
    let mut measured = Vec::new();
    let mut sliding = Vec::new();
    let mut rolling = Vec::new();
    for &deg in &angles {
        let t = Instant::now();
        let th = deg.to_radians();
        let (vt, vn) = (v * th.sin(), v * th.cos());
        let dt = tc / 200.0;
        let mut dem = Dem::new(two_body_setup(mat.clone(), law, true, dt));
        dem.add(&[NewParticle {
            x: Vec3::new(0.0, 0.0, r + 0.25 * vn * tc),
            v: Vec3::new(vt, 0.0, -vn),
            w: Vec3::zeros(),
            radius: r,
            material: 0,
            prescribed: false,
        }]);
        dem.run((4.0 * tc / dt) as u64).map_err(|x| x.to_string())?;
        let w = dem.particles.w[0].y;
        let psi = vt / vn;
        let omega_r = w * r / vn; // normalised rebound angular velocity
        measured.push((psi, omega_r));
        if psi > threshold * 1.05 {
            let exact = 2.5 * mu * (1.0 + e);
            rows.push(Row {
                label: format!("{deg:.0} deg: omega R / v_n (sliding)"),
                value: omega_r,
                reference: exact,
                error: (omega_r - exact).abs() / exact,
                tolerance: 0.05,
                wall_s: t.elapsed().as_secs_f64(),
            });
            let vt_exact = vt - mu * (1.0 + e) * vn;
            rows.push(Row {
                label: format!("{deg:.0} deg: rebound v_t (sliding)"),
                value: dem.particles.v[0].x,
                reference: vt_exact,
                error: (dem.particles.v[0].x - vt_exact).abs() / vt_exact.abs(),
                tolerance: 0.05,
                wall_s: 0.0,
            });
        } else {
            // Sticking regime: reported against the rigid no-slip bound ω R = 5/7 v_t
            // (tangential compliance lets Mindlin's sphere depart from it).
            rows.push(Row {
                label: format!("{deg:.0} deg: omega R / v_n (sticking; no-slip bound)"),
                value: omega_r,
                reference: 5.0 / 7.0 * psi,
                error: (omega_r - 5.0 / 7.0 * psi).abs() / (5.0 / 7.0 * psi),
                tolerance: f64::INFINITY,
                wall_s: t.elapsed().as_secs_f64(),
            });
        }
        sliding.push((psi, 2.5 * mu * (1.0 + e)));
        rolling.push((psi, 5.0 / 7.0 * psi));
    }
    let plot = out.join("oblique_impact.png");
    let clip = 2.5 * mu * (1.0 + e) * 1.6;
    plot_xy(
        &plot,
        "oblique impact: rebound angular velocity (alumina on a wall)",
        "tan(impact angle) = v_t / v_n",
        "omega R / v_n",
        &[
            ("meniscus".into(), measured, true),
            ("sliding limit 5/2 mu (1+e)".into(), sliding, false),
            (
                "rolling limit 5/7 v_t/v_n".into(),
                rolling.into_iter().filter(|p| p.1 < clip).collect(),
                false,
            ),
        ],
        true,
        false,
        None,
    )?;
    Ok((
        format!("sphere R = 2.5 mm, E = 380 GPa, nu = 0.23, e = 0.98, mu = 0.092, |v| = 3.9 m/s on a wall; gross sliding for v_t/v_n > 7/2 mu (1+e) = {threshold:.3}"),
        rows,
        Some(plot),
    ))
}

/// Elastic frictionless gas in a walled box: relative energy change after `steps` and
/// the largest excursion, at dt = `fs` Rayleigh times.
fn energy_run(fs: f64, count: usize, steps: u64) -> Result<(f64, f64, f64, usize, f64), String> {
    let mat = soft();
    let law = PairLaw {
        restitution: 1.0,
        friction: 0.0,
        rolling_friction: 0.0,
    };
    let l = 0.02;
    let domain = Domain {
        lo: Vec3::zeros(),
        hi: Vec3::repeat(l),
        periodic: [false; 3],
    };
    let walls = crate::particles::walls::box_planes(&domain, 0);
    let placed = crate::particles::insertion::random_pack(
        "energy",
        domain.lo,
        domain.hi,
        count,
        5e-4,
        5e-4,
        11,
        Vec3::zeros(),
        Vec3::repeat(0.2),
        &domain,
        1_000_000,
    )
    .map_err(|e| e.to_string())?;
    let mut dem = Dem::new(DemSetup {
        materials: vec![mat],
        laws: vec![law],
        walls,
        domain,
        gravity: Vec3::zeros(),
        fluid_density: 0.0,
        van_der_waals: None,
        constraint: Constraint::FREE,
        dt: 1.0,
        skin: 0.0,
        max_overlap: 0.5,
        predict_velocity: true,
    });
    let new: Vec<NewParticle> = placed
        .iter()
        .map(|&(x, r, v)| NewParticle {
            x,
            v,
            w: Vec3::zeros(),
            radius: r,
            material: 0,
            prescribed: false,
        })
        .collect();
    dem.add(&new);
    dem.dt = fs * dem.rayleigh_time();
    let t = Instant::now();
    dem.compute_forces().map_err(|e| e.to_string())?;
    let e0 = dem.total_energy();
    let mut worst: f64 = 0.0;
    let mut contact_steps = 0usize;
    for s in 0..steps {
        dem.advance().map_err(|e| e.to_string())?;
        contact_steps += dem.stats.contacts + dem.stats.wall_contacts;
        if s % 100 == 0 {
            worst = worst.max((dem.total_energy() - e0).abs() / e0);
        }
    }
    let drift = (dem.total_energy() - e0).abs() / e0;
    Ok((
        drift,
        worst,
        t.elapsed().as_secs_f64(),
        contact_steps,
        dem.dt,
    ))
}

fn energy(quick: bool) -> Result<Outcome, String> {
    let count = if quick { 100 } else { 200 };
    let steps = 100_000u64;
    let ladder: &[f64] = if quick {
        &[0.025]
    } else {
        &[0.2, 0.1, 0.05, 0.025]
    };
    let mut rows = Vec::new();
    for &fs in ladder {
        let (drift, worst, wall_s, contact_steps, dt) = energy_run(fs, count, steps)?;
        rows.push(Row {
            label: format!("dt = {fs} Rayleigh = {dt:.2e} s: |E - E0|/E0 after {steps} steps ({contact_steps} contact-steps)"),
            value: drift,
            reference: 0.0,
            error: drift,
            tolerance: if fs <= 0.025 { 1e-6 } else { f64::INFINITY },
            wall_s,
        });
        rows.push(Row {
            label: format!("dt = {fs} Rayleigh: largest excursion during the run"),
            value: worst,
            reference: 0.0,
            error: worst,
            tolerance: f64::INFINITY,
            wall_s: 0.0,
        });
    }
    Ok((
        format!(
            "{count} elastic frictionless spheres (R = 0.5 mm, E = 5 MPa) in a walled 2 cm box, |v| <= 0.35 m/s, {steps} steps; energy = kinetic + elastic (8/15 E* sqrt(R*) delta^5/2); 0.025 Rayleigh is about 100 steps per contact here"
        ),
        rows,
        None,
    ))
}

/// The case's DEM scene (the mesh read when walls or the domain come from it).
fn dem_scene(case: &crate::case::Case) -> Result<crate::particles::config::DemScene, String> {
    let world = mpi::topology::SimpleCommunicator::self_comm();
    let raw = match &case.file.mesh {
        Some(_) => {
            let msh = crate::setup::mesh_file(case, &world).map_err(|e| e.to_string())?;
            Some(crate::mesh::gmsh::read_gmsh(&msh).map_err(|e| e.to_string())?)
        }
        None => None,
    };
    crate::particles::scene::scene(case, raw.as_ref()).map_err(|e| e.to_string())
}

fn van_der_waals(out: &Path, case_path: &Path, wall: bool) -> Result<Outcome, String> {
    let case = crate::case::Case::load(case_path).map_err(|e| e.to_string())?;
    let scene = dem_scene(&case)?;
    let vdw = scene
        .setup
        .van_der_waals
        .ok_or("the case has no [particles.van_der_waals]")?;
    let end_time = case
        .file
        .time
        .as_ref()
        .map(|t| *t.end_time.get_ref())
        .unwrap_or(0.0);
    let mut dem = Dem::new(scene.setup);
    dem.add(&scene.particles);
    let steps = (end_time / dem.dt).round() as u64;
    let t = Instant::now();
    dem.compute_forces().map_err(|e| e.to_string())?;
    let mut samples = Vec::new(); // (h, recorded force magnitude along the normal)
    let record = |d: &Dem, samples: &mut Vec<(f64, f64)>| {
        let p = &d.particles;
        let i = d.index_of(0).unwrap_or(0);
        let ri = p.radius[i];
        if wall {
            // The wall is the plane z = domain min.
            let h = p.x[i].z - d.domain.lo.z - ri;
            samples.push((h, -p.f[i].z));
        } else {
            let j = d.index_of(1).unwrap_or(1);
            let dx = p.x[i] - p.x[j];
            let h = dx.norm() - ri - p.radius[j];
            samples.push((h, -p.f[i].dot(&dx.normalize())));
        }
    };
    record(&dem, &mut samples);
    for _ in 0..steps {
        dem.advance().map_err(|e| e.to_string())?;
        record(&dem, &mut samples);
    }
    let wall_s = t.elapsed().as_secs_f64();
    let r = dem.particles.radius.clone();
    let analytic = |h: f64| -> f64 {
        // Eqs. A.1 / A.2 written out again (not through the kernel).
        let h = h.max(vdw.h_min);
        let ha = vdw.hamaker;
        if wall {
            ha * r[0] / (6.0 * h * h)
        } else {
            let (ri, rj) = (r[0], r[1]);
            let a = h * h + 2.0 * ri * h + 2.0 * rj * h;
            ha / 6.0 * 64.0 * ri.powi(3) * rj.powi(3) * (h + ri + rj)
                / (a * a * (a + 4.0 * ri * rj).powi(2))
        }
    };
    let (mut above, mut below) = ((0.0f64, 0usize), (0.0f64, 0usize));
    let mut pts = Vec::new();
    let mut line = Vec::new();
    for &(h, f) in &samples {
        if h > vdw.range || h <= 0.0 {
            continue;
        }
        let exact = analytic(h);
        let err = (f - exact).abs() / exact;
        if h >= vdw.h_min {
            above = (above.0.max(err), above.1 + 1);
        } else {
            below = (below.0.max(err), below.1 + 1);
        }
        pts.push((h, f));
    }
    let (hmin_s, hmax_s) = samples
        .iter()
        .filter(|s| s.0 > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(a, b), s| {
            (a.min(s.0), b.max(s.0))
        });
    let n = 200;
    for k in 0..=n {
        let h = hmin_s * (hmax_s.min(vdw.range) / hmin_s).powf(k as f64 / n as f64);
        line.push((h, analytic(h)));
    }
    if above.1 == 0 || below.1 == 0 {
        return Err(format!(
            "the approach path must sample separations above and below h_min = {:e} m (got {} and {} samples)",
            vdw.h_min, above.1, below.1
        ));
    }
    let name = if wall { "vdw_pw" } else { "vdw_pp" };
    let plot = out.join(format!("{name}.png"));
    plot_xy(
        &plot,
        if wall {
            "van der Waals force, particle-wall (Eq. A.2)"
        } else {
            "van der Waals force, particle-particle (Eq. A.1)"
        },
        "separation h [m]",
        "attractive force [N]",
        &[
            ("analytic".into(), line, false),
            ("meniscus (recorded)".into(), thin(&pts, 80), true),
        ],
        true,
        true,
        None,
    )?;
    Ok((
        format!(
            "{} approaching along a prescribed path, Table A.1 (R = {:e} m, h_min = {:e} m, H_a = {:.4e} J from Eq. A.3), {} samples",
            if wall { "a particle and a wall" } else { "two particles" },
            r[0],
            vdw.h_min,
            vdw.hamaker,
            samples.len()
        ),
        vec![
            Row {
                label: format!("max rel. error, h >= h_min ({} samples)", above.1),
                value: above.0,
                reference: 0.0,
                error: above.0,
                tolerance: 1e-10,
                wall_s,
            },
            Row {
                label: format!("max rel. error, h < h_min, constant ({} samples)", below.1),
                value: below.0,
                reference: 0.0,
                error: below.0,
                tolerance: 1e-10,
                wall_s: 0.0,
            },
        ],
        Some(plot),
    ))
}

fn packing(out: &Path, case_path: &Path, exact: f64) -> Result<Outcome, String> {
    let case = crate::case::Case::load(case_path).map_err(|e| e.to_string())?;
    let scene = dem_scene(&case)?;
    let d = scene.setup.domain;
    let centres: Vec<Vec3> = scene.particles.iter().map(|p| p.x).collect();
    let radii: Vec<f64> = scene.particles.iter().map(|p| p.radius).collect();
    let t = Instant::now();
    let pk = crate::particles::voronoi::packing_fractions(&centres, &radii, d.lo, d.hi, d.periodic)
        .map_err(|e| e.to_string())?;
    let wall_s = t.elapsed().as_secs_f64();
    let mut worst: f64 = 0.0;
    let mut interior = 0;
    for (k, &phi) in pk.fraction.iter().enumerate() {
        if !pk.touches_wall[k] || d.periodic[0] && d.periodic[1] {
            worst = worst.max((phi - exact).abs());
            interior += 1;
        }
    }
    let stem = case_path
        .parent()
        .and_then(|p| p.file_name())
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "packing".into());
    let plot = out.join(format!("{stem}.png"));
    crate::io::plot::plot_packing(
        &plot,
        &centres,
        &radii,
        &pk.fraction,
        (0, 1),
        &format!("local packing fraction ({stem})"),
    )?;
    if interior == 0 {
        return Err("no interior particle".into());
    }
    Ok((
        format!(
            "{} spheres, {} interior (cells not touching a wall), against the analytic value",
            centres.len(),
            interior
        ),
        vec![Row {
            label: format!("max |phi - {exact:.6}| over interior particles"),
            value: worst,
            reference: exact,
            error: worst,
            tolerance: 1e-9,
            wall_s,
        }],
        Some(plot),
    ))
}

/// About `n` of `pts`, evenly spaced in log h (for markers).
fn thin(pts: &[(f64, f64)], n: usize) -> Vec<(f64, f64)> {
    let mut sorted: Vec<(f64, f64)> = pts.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (Some(first), Some(last)) = (sorted.first(), sorted.last()) else {
        return sorted;
    };
    let (l0, l1) = (first.0.ln(), last.0.ln());
    let mut out = Vec::new();
    let mut next = l0;
    for p in &sorted {
        if p.0.ln() >= next {
            out.push(*p);
            next += (l1 - l0) / n as f64;
        }
    }
    out
}
