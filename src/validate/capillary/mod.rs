//! `meniscus validate capillary` (issue 27): the meniscus of a liquid pool at a vertical
//! plate (`cases/capillary/plate.toml`, the plate's contact angle edited to 30°, 60° and
//! 120° at 16 cells per capillary length, and 60° at 8; `--quick`: 60° at 8) against the
//! exact plate solution of `../shared/reference/meniscus_plate_fibre.csv`: the solution
//! as implemented against the table's heights and profiles (1e-6), then the rise of the
//! cell layer on the plate above the layer on the far wall against the exact profile's
//! mean over the same layers (3 %, [`crate::observe::plate`]), and how much it still
//! moved over the last tenth of the run (1 %). `capillary.png` plots the rise against
//! time with the exact values. Then the particles' wetting: the free sphere at vanishing
//! Bond number (`free_spheres`), the sphere held across the interface (`held_spheres`)
//! and at the height of its largest push and pull (`pushed_and_pulled`),
//! the sphere floating with gravity at Bond 0.5 (`floating_spheres`) and 0.1
//! (`floating_low_bond`) and two floating spheres' attraction (`attracting_pair`,
//! plotted in `capillary_pair.png`). `--reuse` reads back the runs already finished in
//! the output folder; `--only` runs the named parts alone ([`CAPILLARY_RUNS`]; the
//! whole takes about 3 h on two cores) and `--merge` keeps the other parts' rows from a
//! `validation.json`.

mod held;
mod merge;

use std::path::Path;

use mpi::topology::SimpleCommunicator;

use super::dem::{finish, Outcome, Row, Validation};
use super::{get, table};
use crate::case::Case;
use crate::observe::fibre::FibreMeniscus;
use crate::observe::plate::plate_profile;
use held::{held_spheres, pushed_and_pulled, N_HELD};
pub use merge::part_of;
use merge::{merge, read_previous};

/// One run of the validation: the case at `N` cells per radius into `out/tag`; its
/// metrics, wall time and cells.
type RunCase<'a> =
    dyn Fn(&Case, u32, &Path, &str) -> Result<(crate::effect::Metrics, f64, usize), String> + 'a;

/// What every part of the validation runs with: the output and cases folders, the
/// reference tables, `--quick`, how a case is run, the communicator.
#[derive(Clone, Copy)]
struct Part<'a> {
    out: &'a Path,
    cases: &'a Path,
    reference: &'a Path,
    quick: bool,
    run_case: &'a RunCase<'a>,
    comm: &'a SimpleCommunicator,
}

/// The path and text of the case `name` under `cases`.
fn case_text(cases: &Path, name: &str) -> Result<(std::path::PathBuf, String), String> {
    let path = cases.join(name);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((path, text))
}

/// The parts of the validation, as `--only` names them.
pub const CAPILLARY_RUNS: [&str; 8] = [
    "plate", "fibre", "free", "held", "push", "floating", "low-bond", "pair",
];

/// The validation (rank 0 writes `validation.json` and the plot into `out`); with
/// `opts.only`, the named parts of [`CAPILLARY_RUNS`] alone.
pub fn run_validation(
    out: &Path,
    cases: &Path,
    opts: &super::Options,
    comm: &SimpleCommunicator,
) -> Result<Validation, String> {
    if let Some(bad) = opts
        .only
        .iter()
        .find(|o| !CAPILLARY_RUNS.contains(&o.as_str()))
    {
        return Err(format!(
            "validate capillary --only: unknown run `{bad}` (known: {})",
            CAPILLARY_RUNS.join(", ")
        ));
    }
    // The rows to keep, read before the runs (a bad file fails at once).
    let previous = opts.merge.as_deref().map(read_previous).transpose()?;
    let wanted = |part: &str| opts.only.is_empty() || opts.only.iter().any(|o| o == part);
    let (quick, reuse) = (opts.quick, opts.reuse);
    let run_case = |case: &Case, n: u32, out: &Path, tag: &str| {
        super::run_case_reusing(case, n, None, out, tag, comm, reuse)
    };
    let (t0, rank, reference) = super::begin(out, cases, comm)?;
    let part = Part {
        out,
        cases,
        reference: &reference,
        quick,
        run_case: &run_case,
        comm,
    };
    let mut rows = Vec::new();
    let series = if wanted("plate") {
        plate(&part, &mut rows)?
    } else {
        Vec::new()
    };
    let fibre_series = if wanted("fibre") {
        fibre(&part, &mut rows)?
    } else {
        Vec::new()
    };
    if wanted("free") {
        free_spheres(&part, &mut rows)?;
    }
    if wanted("held") {
        held_spheres(&part, &mut rows)?;
    }
    if wanted("push") {
        pushed_and_pulled(&part, &mut rows)?;
    }
    if wanted("floating") {
        floating_spheres(&part, &mut rows)?;
    }
    if wanted("low-bond") {
        floating_low_bond(&part, &mut rows)?;
    }
    let pair = if wanted("pair") {
        attracting_pair(&part, &mut rows)?
    } else {
        Vec::new()
    };
    let plot = if rank == 0 && !series.is_empty() {
        let path = out.join("capillary.png");
        crate::io::plot::plot_lines(
            &path,
            "meniscus at a plate: the rise of the plate's cell layer against time",
            "t",
            "rise [l_c]",
            &series,
        )?;
        Some(path)
    } else {
        None
    };
    if rank == 0 && !fibre_series.is_empty() {
        crate::io::plot::plot_lines(
            &out.join("capillary_fibre.png"),
            "meniscus on a fibre (b = l_c): the rise of the ring of cells beside it against time",
            "t",
            "rise [l_c]",
            &fibre_series,
        )?;
    }
    if rank == 0 && !pair.is_empty() {
        crate::io::plot::plot_xy(
            &out.join("capillary_pair.png"),
            "two floating spheres (B = 0.5, density 2, 90 deg): lateral force on each",
            "centre distance d [R]",
            "force towards the other [2 pi sigma R]",
            &pair,
            false,
            false,
            None,
        )?;
    }
    let description = "the meniscus of a pool at a vertical plate (2D slab, l_c = 1, density \
                       ratio 100) against the exact plate solution of \
                       meniscus_plate_fibre.csv at 30, 60 and 120 deg; the meniscus on a \
                       fixed fibre of radius l_c against the exact axisymmetric meniscus at \
                       30 and 60 deg with Models A and B; a free sphere at a \
                       flat interface at vanishing Bond number against its equilibrium \
                       height -R cos(theta) (float_bo0_limits.csv) with Models A and B and \
                       the contact-line force; a sphere held across the interface (Bond \
                       0.1, 60 and 90 deg) against the capillary and pressure forces of \
                       float_fixed_sphere_force.csv; a sphere floating with gravity (Bond 0.5 \
                       and 0.1, density ratios 0.5-4) against float_sphere_equilibrium.csv, \
                       and spheres too heavy to float; two floating spheres' attraction against their distance"
        .to_string();
    let (rows, plot) = match previous {
        Some((kept, kept_plot)) => (merge(kept, rows, &wanted)?, plot.or(kept_plot)),
        None => (rows, plot),
    };
    finish(
        "capillary",
        t0,
        (description, rows, plot) as Outcome,
        (rank == 0).then_some(out),
    )
}

/// The plate series for `capillary.png`: label, (t, rise) points, drawn as a line.
type Series = Vec<(String, Vec<(f64, f64)>, bool)>;

/// The meniscus at a vertical plate (`cases/capillary/plate.toml`): the exact solution
/// as implemented against the table, then the runs' rise against it; their histories
/// and the exact values for `capillary.png`.
fn plate(part: &Part, rows: &mut Vec<Row>) -> Result<Series, String> {
    let Part {
        out,
        cases,
        reference,
        quick,
        run_case,
        comm,
    } = *part;
    // The exact solution as implemented against the table.
    let mut worst = 0.0_f64;
    for kind in ["plate_height", "plate_profile"] {
        let cols = ["theta_deg", "x_over_Lc", "h_or_z_over_Lc"];
        let t = if kind == "plate_height" {
            table(
                reference,
                "meniscus_plate_fibre.csv",
                Some(kind),
                &[cols[0], cols[2]],
            )?
            .into_iter()
            .map(|r| vec![r[0], 0.0, r[1]])
            .collect::<Vec<_>>()
        } else {
            table(reference, "meniscus_plate_fibre.csv", Some(kind), &cols)?
        };
        for r in t {
            let z = plate_profile(r[0].to_radians(), r[1]);
            worst = worst.max((z - r[2]).abs() / r[2].abs().max(1e-2));
        }
    }
    rows.push(Row {
        label: "plate meniscus as implemented vs meniscus_plate_fibre.csv (heights and profiles, relative)"
            .into(),
        value: worst,
        reference: 0.0,
        error: worst,
        tolerance: 1e-6,
        wall_s: 0.0,
    });

    let (path, text) = case_text(cases, "capillary/plate.toml")?;
    let runs: &[(u32, u32)] = if quick {
        &[(60, 8)]
    } else {
        &[(30, 16), (60, 16), (120, 16), (60, 8)]
    };
    let mut series = Vec::new();
    for &(theta, n) in runs {
        let edited = text.replace(
            "contact_angle = 60.0",
            &format!("contact_angle = {theta}.0"),
        );
        let case = Case::from_str(&path, &edited).map_err(|e| e.to_string())?;
        let tag = format!("plate{theta}-N{n}");
        let (m, wall, cells) = run_case(&case, n, out, &tag)?;
        let what =
            format!("plate meniscus, {theta} deg, {n} cells per capillary length ({cells} cells)");
        let got = get(&m, "meniscus_height", &what)?;
        let exact = get(&m, "meniscus_height_exact", &what)?;
        rows.push(Row {
            label: format!(
                "{what}: the rise of the plate's cell layer above the far wall's [l_c] \
                 against the exact profile's mean over the layers"
            ),
            value: got,
            reference: exact,
            error: get(&m, "meniscus_height_error", &what)?,
            tolerance: 0.03,
            wall_s: wall,
        });
        let change = get(&m, "meniscus_height_change", &what)?;
        rows.push(at_rest_row(&what, change));
        mpi::collective::CommunicatorCollectives::barrier(comm);
        rise_series(
            &mut series,
            &out.join(&tag).join("meniscus.csv"),
            format!("{theta} deg, {n} cells/l_c"),
            &format!("exact, {theta} deg, {n} cells/l_c"),
            exact,
        )?;
    }
    Ok(series)
}

/// The meniscus on a vertical fibre (`cases/capillary/fibre.toml`, a fixed cylinder of
/// radius l_c): the exact solution as implemented against the table's fibre heights,
/// then the runs' rise beside the fibre against the exact profile's mean over the same
/// cells, at 30 and 60 deg with Models A and B at 4 cells per l_c to t = 60, at 30 deg
/// with Model B at 6 to t = 120; their histories for `capillary_fibre.png`. `--quick`: 30 deg, Model B,
/// 4 cells per l_c.
fn fibre(part: &Part, rows: &mut Vec<Row>) -> Result<Series, String> {
    let Part {
        out,
        cases,
        reference,
        quick,
        run_case,
        comm,
    } = *part;
    let t = table(
        reference,
        "meniscus_plate_fibre.csv",
        Some("fibre_height"),
        &["theta_deg", "b_over_Lc", "h_or_z_over_Lc"],
    )?;
    let mut worst = 0.0_f64;
    for r in &t {
        let exact = FibreMeniscus::new(r[1], r[0].to_radians(), 1.0)
            .ok_or_else(|| format!("no fibre meniscus for b = {}, {} deg", r[1], r[0]))?;
        worst = worst.max((exact.height - r[2]).abs() / r[2]);
    }
    rows.push(Row {
        label: format!(
            "fibre meniscus as implemented vs meniscus_plate_fibre.csv ({} heights, b = 0.01-3 l_c, relative)",
            t.len()
        ),
        value: worst,
        reference: 0.0,
        error: worst,
        tolerance: 1e-4,
        wall_s: 0.0,
    });
    let (path, text) = case_text(cases, "capillary/fibre.toml")?;
    edits(
        &path,
        &text,
        &["contact_angle = 30.0", "model = \"b\"", "end_time = 60.0"],
    )?;
    // (angle, model, cells per l_c, end time): at 6 cells per l_c the rise still grew by
    // 1 % over the last tenth of t = 60; it is flat from t = 100.
    let runs: &[(u32, &str, u32, f64)] = if quick {
        &[(30, "b", 4, 60.0)]
    } else {
        &[
            (30, "b", 4, 60.0),
            (60, "b", 4, 60.0),
            (30, "a", 4, 60.0),
            (60, "a", 4, 60.0),
            (30, "b", 6, 120.0),
        ]
    };
    let mut series = Vec::new();
    for &(theta, model, n, end) in runs {
        let edited = text
            .replace(
                "contact_angle = 30.0",
                &format!("contact_angle = {theta}.0"),
            )
            .replace("model = \"b\"", &format!("model = \"{model}\""))
            .replace("end_time = 60.0", &format!("end_time = {end:?}"));
        let case = Case::from_str(&path, &edited).map_err(|e| e.to_string())?;
        let tag = format!("fibre{theta}-{model}-N{n}");
        let (m, wall, cells) = run_case(&case, n, out, &tag)?;
        let what = format!(
            "fibre meniscus, b = l_c, {theta} deg, model {}, {n} cells per l_c ({cells} cells, t = {end})",
            model.to_uppercase()
        );
        let got = get(&m, "fibre_meniscus_rise", &what)?;
        let exact = get(&m, "fibre_meniscus_rise_exact", &what)?;
        let at_fibre = get(&m, "fibre_meniscus_height_exact", &what)?;
        rows.push(Row {
            label: format!(
                "{what}: the rise of the ring of cells beside the fibre above the level beyond \
                 4 l_c [l_c] against the exact profile's mean over the same cells (the exact \
                 height at the fibre {at_fibre:.4})"
            ),
            value: got,
            reference: exact,
            error: get(&m, "fibre_meniscus_rise_error", &what)?,
            tolerance: 0.03,
            wall_s: wall,
        });
        let change = get(&m, "fibre_meniscus_rise_change", &what)?;
        rows.push(at_rest_row(&what, change));
        rows.push(volume_row(&m, &what)?);
        mpi::collective::CommunicatorCollectives::barrier(comm);
        rise_series(
            &mut series,
            &out.join(&tag).join("fibre_meniscus.csv"),
            format!("{theta} deg, model {model}, {n} cells/l_c"),
            &format!("exact, {theta} deg, {n} cells/l_c"),
            exact,
        )?;
    }
    Ok(series)
}

/// The row of a meniscus's rise at rest: its relative change over the run's last tenth
/// (1 %).
fn at_rest_row(what: &str, change: f64) -> Row {
    Row {
        label: format!("{what}: the rise's change over the run's last tenth, relative (at rest)"),
        value: change,
        reference: 0.0,
        error: change,
        tolerance: 0.01,
        wall_s: 0.0,
    }
}

/// A run's rise against time from its CSV `path` (columns `t`, `rise`) and the exact
/// rise as a flat line over the same time, added to `series`.
fn rise_series(
    series: &mut Series,
    path: &Path,
    label: String,
    exact_label: &str,
    exact: f64,
) -> Result<(), String> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or_default();
    let history = table(dir, name, None, &["t", "rise"])?;
    let t_end = history.last().map_or(0.0, |r| r[0]);
    series.push((label, history.iter().map(|r| (r[0], r[1])).collect(), true));
    series.push((
        exact_label.to_string(),
        vec![(0.0, exact), (t_end, exact)],
        false,
    ));
    Ok(())
}

/// The free sphere at vanishing Bond number (`cases/capillary/free_sphere.toml`): its
/// height above the waterline at the end against `float_bo0_limits.csv`'s
/// $-R\cos\theta$ (0.05 R) for 30°–120° with Model B, and at 60° with Model A and with the
/// contact-line force; the extension's volume error (1e-12) and its pseudo-time steps.
/// `--quick`: 60° with Model B (at 4 cells per radius it sits 0.051 R high).
fn free_spheres(part: &Part, rows: &mut Vec<Row>) -> Result<(), String> {
    let Part {
        out,
        cases,
        reference,
        quick,
        run_case,
        ..
    } = *part;
    let limits = table(
        reference,
        "float_bo0_limits.csv",
        None,
        &["theta_deg", "zs_eq_over_R"],
    )?;
    let (path, text) = case_text(cases, "capillary/free_sphere.toml")?;
    let runs: &[(u32, &str, &str, u32)] = if quick {
        &[(60, "b", "csf", N_SPHERE)]
    } else {
        &[
            (30, "b", "csf", N_SPHERE),
            (45, "b", "csf", N_SPHERE),
            (60, "b", "csf", N_SPHERE),
            (90, "b", "csf", N_SPHERE),
            (120, "b", "csf", N_SPHERE),
            (60, "a", "csf", N_SPHERE),
            (60, "b", "ccf", N_SPHERE),
        ]
    };
    for &(theta, model, force, n) in runs {
        let expected = limits
            .iter()
            .find(|r| (r[0] - theta as f64).abs() < 1e-9)
            .map(|r| r[1])
            .ok_or_else(|| format!("float_bo0_limits.csv: no row for {theta} deg"))?;
        // Released RELEASE above the equilibrium of a flat interface at z = 2.53.
        let z0 = 2.53 + expected + RELEASE;
        let edited = wetting_edit(
            &text,
            ("contact_angle = 60.0", theta),
            ("positions = [[2.0, 2.0, 2.23]]", [2.0, 2.0, z0]),
            (model, force),
        );
        let case = Case::from_str(&path, &edited).map_err(|e| e.to_string())?;
        let tag = format!("sphere{theta}-{model}-{force}-N{n}");
        let (m, wall, cells) = run_case(&case, n, out, &tag)?;
        let what = format!(
            "free sphere, {theta} deg, model {}, {}, {n} cells per radius ({cells} cells)",
            model.to_uppercase(),
            force.to_uppercase()
        );
        let got = get(&m, "particle0_height_above_waterline", &what)?;
        rows.push(Row {
            label: format!("{what}: centre above the waterline at rest [R] against -R cos(theta)"),
            value: got,
            reference: expected,
            error: (got - expected).abs(),
            tolerance: 0.05,
            wall_s: wall,
        });
        rows.push(volume_row(&m, &what)?);
    }
    Ok(())
}

/// A sphere case's text with its material's contact angle line `angle.0` set to
/// `angle.1` degrees, its insertion line `at.0` to the position `at.1`, and
/// `[coupling.capillary]`'s model and force. The force `ccf-ghosts` is the contact-line
/// force with the angle in the curvature: the level set's extension and the ghost
/// heights (`extension = "distance"`, `ghost_heights = true`), with which the traced line
/// is where the fluid's meniscus meets the sphere at its angle (without them a held
/// sphere's meniscus missed the angle at 60° and the force was 0.082 against 0.187 ×
/// 2πσR). The filtered force (`csf`) keeps the defaults: with the ghosts its split of the
/// surface cells' force between the sphere and the fluid is wrong away from 90° (0.065
/// against 0.203 × 2πσR at 60°).
fn wetting_edit(text: &str, angle: (&str, u32), at: (&str, [f64; 3]), how: (&str, &str)) -> String {
    let [x, y, z] = at.1;
    let (model, force) = how;
    let capillary = match force {
        "ccf-ghosts" => format!(
            "model = \"{model}\"\nforce = \"ccf\"\nextension = \"distance\"\nghost_heights = true"
        ),
        _ => format!("model = \"{model}\"\nforce = \"{force}\""),
    };
    text.replace(angle.0, &format!("contact_angle = {}.0", angle.1))
        .replace(at.0, &format!("positions = [[{x:?}, {y:?}, {z}]]"))
        .replace("model = \"b\"", &capillary)
}

/// Checks that a case's text holds each of the `lines` a validation edits (an edit that
/// finds nothing would run the case unedited).
fn edits(path: &Path, text: &str, lines: &[&str]) -> Result<(), String> {
    match lines.iter().find(|l| !text.contains(**l)) {
        Some(line) => Err(format!(
            "{}: no `{line}`, which the validation edits",
            path.display()
        )),
        None => Ok(()),
    }
}

/// A run's force in a row's label ([`wetting_edit`]'s spelling).
fn force_label(force: &str) -> String {
    if force == "ccf-ghosts" {
        "CCF with ghost heights and the distance extension".to_string()
    } else {
        force.to_uppercase()
    }
}

/// The cell of column `name` in a reference table's row (`header`, `cells`).
fn cell<'a>(header: &[&str], cells: &[&'a str], name: &str) -> Option<&'a str> {
    header
        .iter()
        .position(|h| *h == name)
        .and_then(|i| cells.get(i).copied())
}

/// Whether a reference table's row is at Bond number `bond` (its column `B`).
fn bond_is(header: &[&str], cells: &[&str], bond: f64) -> bool {
    cell(header, cells, "B").and_then(|b| b.parse::<f64>().ok()) == Some(bond)
}

/// The row of a run's largest change of the fluid's liquid volume by an extension
/// (1e-12, relative), with its mean pseudo-time steps.
fn volume_row(m: &crate::effect::Metrics, what: &str) -> Result<Row, String> {
    let volume = get(m, "wetting_volume_error", what)?;
    let iterations = get(m, "wetting_mean_iterations", what)?;
    Ok(Row {
        label: format!(
            "{what}: the fluid's liquid volume after each extension less before, \
             largest, relative ({iterations:.1} pseudo-time steps per extension)"
        ),
        value: volume,
        reference: 0.0,
        error: volume,
        tolerance: 1e-12,
        wall_s: 0.0,
    })
}

/// How far above its equilibrium the free sphere starts [R] (as in the case file).
const RELEASE: f64 = 0.2;

/// Cells per sphere radius of the free-sphere rows.
const N_SPHERE: u32 = 6;

/// Cells per sphere radius of the floating sphere with gravity (at 4 the neutral sphere
/// at 90 deg sits 0.058 R too deep, at 6 0.029 R).
const N_GRAVITY: u32 = 6;

/// Cells per sphere radius of the attracting spheres and of the sphere too heavy to float
/// (a sign and a trend, not a height).
const N_PAIR: u32 = 4;

/// The sphere floating with gravity (`cases/capillary/float_gravity.toml`, Bond 0.5):
/// its centre above the fitted far-field level, less the box's
/// image shift (the level an isolated sphere would see), at the end against
/// `float_sphere_equilibrium.csv`'s primary root (0.05 R), for density ratios 0.5, 1 and
/// 2 at 60°–120° with Model B, at 2 and 90° with Model A (at 90° the two models are one
/// equation, both velocities along the solid normal: the runs agree) and with the
/// contact-line force; how far it still moved
/// over the last fifth of the run (0.05 R); a sphere of density 4 at 90°, for which the
/// table has no root, sinks (its top ends below the far-field level).
/// `--quick`: density 2 at 90° at 4 cells per radius (at 3 it sinks).
fn floating_spheres(part: &Part, rows: &mut Vec<Row>) -> Result<(), String> {
    // (density ratio, angle, model, force, cells per radius)
    let runs: &[(f64, u32, &str, &str, u32)] = if part.quick {
        &[(2.0, 90, "b", "csf", N_PAIR)]
    } else {
        &[
            (2.0, 90, "b", "csf", N_GRAVITY),
            (1.0, 90, "b", "csf", N_GRAVITY),
            (1.0, 60, "b", "csf", N_GRAVITY),
            (2.0, 120, "b", "csf", N_GRAVITY),
            (0.5, 60, "b", "csf", N_GRAVITY),
            (2.0, 90, "a", "csf", N_GRAVITY),
            (2.0, 90, "b", "ccf", N_GRAVITY),
            (4.0, 90, "b", "csf", N_PAIR),
        ]
    };
    floating_at(
        part,
        rows,
        0.5,
        ("capillary/float_gravity.toml", [3.0, 3.0, 2.53]),
        runs,
    )
}

/// The free sphere floating with gravity at Bond number 0.1
/// (`cases/capillary/float_low_bond.toml`, the held sphere's box at 4 cells per radius):
/// against `float_sphere_equilibrium.csv` as at Bond 0.5, at density ratio 2 and 90°
/// and at 0.5 and 60° with the filtered force, and at 2 and 90° with the contact-line
/// force and the angle in the curvature (`ccf-ghosts`, [`wetting_edit`]). Not in
/// `--quick`.
fn floating_low_bond(part: &Part, rows: &mut Vec<Row>) -> Result<(), String> {
    if part.quick {
        return Ok(());
    }
    let runs: &[(f64, u32, &str, &str, u32)] = &[
        (2.0, 90, "b", "csf", N_HELD),
        (0.5, 60, "b", "csf", N_HELD),
        (2.0, 90, "b", "ccf-ghosts", N_HELD),
    ];
    floating_at(
        part,
        rows,
        0.1,
        ("capillary/float_low_bond.toml", [5.0, 5.0, 3.03]),
        runs,
    )
}

/// The floating spheres of `runs` (density ratio, angle, model, force, cells per radius)
/// at Bond number `bond` from the case `file` whose sphere's centre is at `at` on its
/// initial flat interface.
fn floating_at(
    part: &Part,
    rows: &mut Vec<Row>,
    bond: f64,
    (file, at): (&str, [f64; 3]),
    runs: &[(f64, u32, &str, &str, u32)],
) -> Result<(), String> {
    let Part {
        out,
        cases,
        reference,
        run_case,
        ..
    } = *part;
    let equilibria = super::table_where(
        reference,
        "float_sphere_equilibrium.csv",
        &["D", "theta_deg", "zs_over_R"],
        |header, cells| {
            bond_is(header, cells, bond) && cell(header, cells, "root") == Some("primary")
        },
    )?;
    let (path, text) = case_text(cases, file)?;
    let [x, y, level] = at;
    let placed = format!("positions = [[{x:?}, {y:?}, {level:?}]]");
    if !text.contains(&placed) {
        return Err(format!(
            "{}: the sphere is not placed by `{placed}`, which the validation edits",
            path.display()
        ));
    }
    for &(density, theta, model, force, n) in runs {
        let expected = equilibria
            .iter()
            .find(|r| (r[0] - density).abs() < 1e-9 && (r[1] - theta as f64).abs() < 1e-9)
            .map(|r| r[2]);
        // Placed where the flat interface meets it at its angle.
        let z0 = level - (theta as f64).to_radians().cos();
        let edited = wetting_edit(
            &text.replace("density = 2.0", &format!("density = {density:?}")),
            ("contact_angle = 90.0", theta),
            (&placed, [x, y, z0]),
            (model, force),
        );
        let case = Case::from_str(&path, &edited).map_err(|e| e.to_string())?;
        let tag = if bond == 0.5 {
            format!("float-D{density}-{theta}-{model}-{force}-N{n}")
        } else {
            format!("float-B{bond}-D{density}-{theta}-{model}-{force}-N{n}")
        };
        let (m, wall, cells) = run_case(&case, n, out, &tag)?;
        let what = format!(
            "floating sphere, B = {bond}, density ratio {density}, {theta} deg, model {}, {}, \
             {n} cells per radius ({cells} cells)",
            model.to_uppercase(),
            force_label(force)
        );
        let shift = get(&m, "far_field_image_shift", &what)?;
        let got = get(&m, "particle0_height_above_far_field", &what)? - shift;
        match expected {
            Some(expected) => {
                rows.push(Row {
                    label: format!(
                        "{what}: centre above the far-field level at rest [R] against \
                         float_sphere_equilibrium.csv (the fitted level raised by the box's \
                         image shift {shift:.3} R)"
                    ),
                    value: got,
                    reference: expected,
                    error: (got - expected).abs(),
                    tolerance: 0.05,
                    wall_s: wall,
                });
                let heave = get(&m, "heave_amplitude_last", &what)?;
                rows.push(Row {
                    label: format!(
                        "{what}: the centre's largest distance from its final height over \
                         the run's last fifth [R] (at rest)"
                    ),
                    value: heave,
                    reference: 0.0,
                    error: heave,
                    tolerance: 0.05,
                    wall_s: 0.0,
                });
            }
            None => {
                // No root: the sphere's top ends below the far-field level.
                let top = got + 1.0;
                rows.push(Row {
                    label: format!(
                        "{what}: no equilibrium in float_sphere_equilibrium.csv, it sinks: \
                         the sphere's top above the far-field level at the end [R] (below: \
                         error 0)"
                    ),
                    value: top,
                    reference: 0.0,
                    error: top.max(0.0),
                    tolerance: 0.0,
                    wall_s: wall,
                });
            }
        }
        rows.push(volume_row(&m, &what)?);
    }
    Ok(())
}

/// Two floating spheres (`cases/capillary/float_pair.toml`, its box lengthened to 16 R)
/// held at centre distances 4, 3 and 2.5 R: the lateral load on each (pressure, viscous and capillary) at the
/// end points to the other (error: the force away from it), the two agree to 10 % (equal
/// and opposite by symmetry), and the force grows as they approach (error: how much it
/// falls). `--quick`: 2.5 R. The series for the plot, with the
/// linear-superposition estimate.
fn attracting_pair(
    part: &Part,
    rows: &mut Vec<Row>,
) -> Result<Vec<crate::io::plot::Series>, String> {
    let Part {
        out,
        cases,
        quick,
        run_case,
        ..
    } = *part;
    let (path, text) = case_text(cases, "capillary/float_pair.toml")?;
    let runs: &[(f64, u32)] = if quick {
        &[(2.5, N_PAIR)]
    } else {
        &[(4.0, N_PAIR), (3.0, N_PAIR), (2.5, N_PAIR)]
    };
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut measured = Vec::new();
    for &(d, n) in runs {
        // In a box 16 R long: the end walls' mirror images lie 16 R - d or more from
        // each sphere (in the case's 8 R box, at d = 4 R, a sphere sits midway between
        // its partner and its image and feels no net pull).
        let edited = text.replace("L = 8,", "L = 16,").replace(
            "positions = [[2.75, 2.5, 2.53], [5.25, 2.5, 2.53]]",
            &format!(
                "positions = [[{:?}, 2.5, 2.53], [{:?}, 2.5, 2.53]]",
                8.0 - 0.5 * d,
                8.0 + 0.5 * d
            ),
        );
        let case = Case::from_str(&path, &edited).map_err(|e| e.to_string())?;
        let tag = format!("pair-d{d}-N{n}");
        let (m, wall, cells) = run_case(&case, n, out, &tag)?;
        let what = format!(
            "two floating spheres, B = 0.5, density ratio 2, 90 deg, {d} R apart, {n} cells \
             per radius ({cells} cells)"
        );
        let f0 = get(&m, "particle0_fluid_fx", &what)? / two_pi;
        let f1 = -get(&m, "particle1_fluid_fx", &what)? / two_pi;
        let c0 = get(&m, "particle0_capillary_fx", &what)? / two_pi;
        rows.push(Row {
            label: format!(
                "{what}: lateral load on sphere 0 towards sphere 1 at the end [2 pi sigma R] \
                 (its capillary part {c0:.4}; error: the load away from the other)"
            ),
            value: f0,
            reference: 0.0,
            error: (-f0).max(0.0),
            tolerance: 0.0,
            wall_s: wall,
        });
        let asym = (f0 - f1).abs() / f0.abs().max(1e-300);
        rows.push(Row {
            label: format!(
                "{what}: the two spheres' loads towards each other, difference over sphere 0's"
            ),
            value: asym,
            reference: 0.0,
            error: asym,
            tolerance: 0.1,
            wall_s: 0.0,
        });
        measured.push((d, f0));
    }
    for w in measured.windows(2) {
        let ((d_far, f_far), (d_near, f_near)) = (w[0], w[1]);
        rows.push(Row {
            label: format!(
                "two floating spheres: the lateral load at {d_near} R less at {d_far} R \
                 [2 pi sigma R] (it grows as they approach; error: how much it falls)"
            ),
            value: f_near - f_far,
            reference: 0.0,
            error: (f_far - f_near).max(0.0),
            tolerance: 0.0,
            wall_s: 0.0,
        });
    }
    // Linear superposition (the case file): F = 2 pi sigma Q^2 K_1(d / l_c) / l_c with
    // Q = r_c sin(psi) at the table's contact line, in units of 2 pi sigma R.
    let lc = 2.0_f64.sqrt();
    let (phi, psi) = (111.5609_f64.to_radians(), 21.5609_f64.to_radians());
    let q = phi.sin() * psi.sin();
    let estimate: Vec<(f64, f64)> = (0..=30)
        .map(|i| 2.5 + 0.05 * i as f64)
        .map(|d| (d, q * q * crate::observe::floating::bessel_k1(d / lc) / lc))
        .collect();
    Ok(vec![
        ("measured".to_string(), measured, true),
        ("linear superposition".to_string(), estimate, false),
    ])
}
