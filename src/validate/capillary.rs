//! `meniscus validate capillary` (issue 27, its first rung): the meniscus of a liquid pool
//! at a vertical plate (`cases/capillary/plate.toml`, the plate's contact angle edited to
//! 30°, 60° and 120° at 16 cells per capillary length, and 60° at 8; `--quick`: 60° at 8)
//! against the exact plate solution of `../shared/reference/meniscus_plate_fibre.csv`:
//! the solution as implemented against the table's heights and profiles (1e-6), then the
//! rise of the cell layer on the plate above the layer on the far wall against the exact
//! profile's mean over the same layers (3 %, [`crate::observe::plate`]), and how much
//! it still moved over the last tenth of the run (1 %). `capillary.png` plots the rise
//! against time with the exact values.

use std::path::Path;

use mpi::topology::SimpleCommunicator;

use super::dem::{finish, Outcome, Row, Validation};
use super::{get, run_case, table};
use crate::case::Case;
use crate::observe::plate::plate_profile;

/// The validation (rank 0 writes `validation.json` and the plot into `out`).
pub fn run_validation(
    out: &Path,
    cases: &Path,
    quick: bool,
    comm: &SimpleCommunicator,
) -> Result<Validation, String> {
    let (t0, rank, reference) = super::begin(out, cases, comm)?;
    let mut rows = Vec::new();

    // The exact solution as implemented against the table.
    let mut worst = 0.0_f64;
    for kind in ["plate_height", "plate_profile"] {
        let cols = ["theta_deg", "x_over_Lc", "h_or_z_over_Lc"];
        let t = if kind == "plate_height" {
            table(
                &reference,
                "meniscus_plate_fibre.csv",
                Some(kind),
                &[cols[0], cols[2]],
            )?
            .into_iter()
            .map(|r| vec![r[0], 0.0, r[1]])
            .collect::<Vec<_>>()
        } else {
            table(&reference, "meniscus_plate_fibre.csv", Some(kind), &cols)?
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

    let path = cases.join("capillary/plate.toml");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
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
        let (m, wall, cells) = run_case(&case, n, None, out, &tag, comm)?;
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
        rows.push(Row {
            label: format!(
                "{what}: the rise's change over the run's last tenth, relative (at rest)"
            ),
            value: change,
            reference: 0.0,
            error: change,
            tolerance: 0.01,
            wall_s: 0.0,
        });
        mpi::collective::CommunicatorCollectives::barrier(comm);
        let history = table(&out.join(&tag), "meniscus.csv", None, &["t", "rise"])?;
        series.push((
            format!("{theta} deg, {n} cells/l_c"),
            history.iter().map(|r| (r[0], r[1])).collect::<Vec<_>>(),
            true,
        ));
        let t_end = history.last().map_or(0.0, |r| r[0]);
        series.push((
            format!("exact, {theta} deg, {n} cells/l_c"),
            vec![(0.0, exact), (t_end, exact)],
            false,
        ));
    }
    free_spheres(out, cases, &reference, quick, comm, &mut rows)?;
    let plot = if rank == 0 {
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
    let description = "the meniscus of a pool at a vertical plate (2D slab, l_c = 1, density \
                       ratio 100) against the exact plate solution of \
                       meniscus_plate_fibre.csv at 30, 60 and 120 deg; a free sphere at a \
                       flat interface at vanishing Bond number against its equilibrium \
                       height -R cos(theta) (float_bo0_limits.csv) with Models A and B and \
                       the contact-line force"
        .to_string();
    finish(
        "capillary",
        t0,
        (description, rows, plot) as Outcome,
        (rank == 0).then_some(out),
    )
}

/// The free sphere at vanishing Bond number (`cases/capillary/free_sphere.toml`): its
/// height above the waterline at the end against `float_bo0_limits.csv`'s
/// $-R\cos\theta$ (0.05 R) for 30°–120° with Model B, and at 60° with Model A and with the
/// contact-line force; the extension's volume error (1e-12) and its pseudo-time steps.
/// `--quick`: 60° with Model B at 4 cells per radius.
fn free_spheres(
    out: &Path,
    cases: &Path,
    reference: &Path,
    quick: bool,
    comm: &SimpleCommunicator,
    rows: &mut Vec<Row>,
) -> Result<(), String> {
    let limits = table(
        reference,
        "float_bo0_limits.csv",
        None,
        &["theta_deg", "zs_eq_over_R"],
    )?;
    let path = cases.join("capillary/free_sphere.toml");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let runs: &[(u32, &str, &str, u32)] = if quick {
        &[(60, "b", "csf", 4)]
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
        let edited = text
            .replace(
                "contact_angle = 60.0",
                &format!("contact_angle = {theta}.0"),
            )
            .replace(
                "positions = [[2.0, 2.0, 2.23]]",
                &format!("positions = [[2.0, 2.0, {z0}]]"),
            )
            .replace(
                "model = \"b\"",
                &format!("model = \"{model}\"\nforce = \"{force}\""),
            );
        let case = Case::from_str(&path, &edited).map_err(|e| e.to_string())?;
        let tag = format!("sphere{theta}-{model}-{force}-N{n}");
        let (m, wall, cells) = run_case(&case, n, None, out, &tag, comm)?;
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
        let volume = get(&m, "wetting_volume_error", &what)?;
        let iterations = get(&m, "wetting_mean_iterations", &what)?;
        rows.push(Row {
            label: format!(
                "{what}: the fluid's liquid volume after each extension less before, \
                 largest, relative ({iterations:.1} pseudo-time steps per extension)"
            ),
            value: volume,
            reference: 0.0,
            error: volume,
            tolerance: 1e-12,
            wall_s: 0.0,
        });
    }
    Ok(())
}

/// How far above its equilibrium the free sphere starts [R] (as in the case file).
const RELEASE: f64 = 0.2;

/// Cells per sphere radius of the free-sphere rows.
const N_SPHERE: u32 = 6;
