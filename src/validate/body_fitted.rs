//! Body-fitted terminal velocities of the drag cases' sphere in square ducts: the wall
//! correction `meniscus validate drag` states for the 20 mm box.
//!
//! The file `cases/drag/openfoam_wall_factor.csv` is written by
//! `cases/drag/openfoam/wall_factors.sh`: OpenFOAM's simpleFoam on a snappyHexMesh
//! sphere (surface cells d/32), steady, in the sphere's frame, for each viscosity of
//! paper Table 3 in the 20 mm duct and in a 120 mm one (for the Stokes cases also a
//! 240 mm one), with the same cells around the sphere. The ratio of the terminal
//! velocities is the 20 mm duct's wall factor for that fluid; a body-fitted solver's own
//! discretisation error largely cancels in it.
//! Di Felice's (1996) correlation, the other correction reported, was fitted to
//! circular tubes and has no blockage dependence in its exponent.

use std::path::Path;

/// One row: a terminal velocity computed in a duct of side `width`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyFitted {
    /// Dynamic viscosity [Pa s].
    pub mu: f64,
    /// Duct side [m].
    pub width: f64,
    /// 0: surface cells d/32; 1: d/64 (the mesh check).
    pub shift: u32,
    /// Terminal velocity [m/s].
    pub u_t: f64,
    /// Cells of the mesh.
    pub cells: f64,
    /// Wall clock of the meshing and all solves [s].
    pub wall_s: f64,
}

/// The duct side of the unbounded reference run [m].
pub const WIDE: f64 = 0.12;
/// A duct twice as wide, for the Stokes cases [m].
pub const WIDER: f64 = 0.24;

/// Reads the rows of `path` (comment lines start with `#`, then a header
/// `mu,W,shift,u_t,re,cells,surface_cells_per_d,solves,wall_s`).
pub fn read(path: &Path) -> Result<Vec<BodyFitted>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.starts_with('#') && !l.trim().is_empty());
    let header = lines
        .next()
        .ok_or_else(|| format!("{}: no header line", path.display()))?;
    let names: Vec<&str> = header.1.split(',').map(str::trim).collect();
    let col = |name: &str| {
        names
            .iter()
            .position(|n| *n == name)
            .ok_or_else(|| format!("{}: no column `{name}` in the header", path.display()))
    };
    let (mu, w, shift, u, cells, wall) = (
        col("mu")?,
        col("W")?,
        col("shift")?,
        col("u_t")?,
        col("cells")?,
        col("wall_s")?,
    );
    let mut rows = Vec::new();
    for (i, line) in lines {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let num = |c: usize| -> Result<f64, String> {
            f.get(c)
                .and_then(|s| s.parse::<f64>().ok())
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    format!(
                        "{}:{}: column `{}` is not a number",
                        path.display(),
                        i + 1,
                        names[c]
                    )
                })
        };
        let row = BodyFitted {
            mu: num(mu)?,
            width: num(w)?,
            shift: num(shift)? as u32,
            u_t: num(u)?,
            cells: num(cells)?,
            wall_s: num(wall)?,
        };
        if row.u_t <= 0.0 || row.width <= 0.0 || row.mu <= 0.0 {
            return Err(format!(
                "{}:{}: mu, W and u_t must be positive",
                path.display(),
                i + 1
            ));
        }
        rows.push(row);
    }
    Ok(rows)
}

/// The row for viscosity `mu` in the duct of side `width` on the standard mesh.
pub fn find(rows: &[BodyFitted], mu: f64, width: f64, shift: u32) -> Option<BodyFitted> {
    rows.iter()
        .copied()
        .find(|r| same(r.mu, mu) && same(r.width, width) && r.shift == shift)
}

/// The unbounded terminal velocity for viscosity `mu`: the [`WIDE`] duct's, or, where
/// the [`WIDER`] one was run too, the two extrapolated to zero blockage linearly in
/// $d/W$, $2u_t(W_2) - u_t(W_1)$ (the Stokes wall effect is $1 - 1.9\,d/W$ to first
/// order, 3 % in the 120 mm duct; at Re ≳ 0.5 its walls are more than 20 Oseen lengths
/// $\nu/U$ away and the two widths agree).
pub fn unbounded(rows: &[BodyFitted], mu: f64) -> Option<f64> {
    let wide = find(rows, mu, WIDE, 0)?.u_t;
    Some(find(rows, mu, WIDER, 0).map_or(wide, |w2| 2.0 * w2.u_t - wide))
}

/// The wall factor $u_t(W)/u_{t,\infty}$ of the duct of side `width` for viscosity `mu`,
/// with [`unbounded`], on the standard mesh; an error naming the missing run otherwise.
pub fn wall_factor(rows: &[BodyFitted], mu: f64, width: f64, path: &Path) -> Result<f64, String> {
    duct_and_unbounded(rows, mu, width, path).map(|(duct, inf)| duct.u_t / inf)
}

/// The run in the duct of side `width` for viscosity `mu` and the [`unbounded`]
/// terminal velocity, both on the standard mesh; an error naming the missing run
/// otherwise.
pub fn duct_and_unbounded(
    rows: &[BodyFitted],
    mu: f64,
    width: f64,
    path: &Path,
) -> Result<(BodyFitted, f64), String> {
    let missing = |w: f64| {
        format!(
            "{}: no row for mu = {mu}, W = {w} (run cases/drag/openfoam/wall_factors.sh with RUNS=\"{mu}:{w}\")",
            path.display()
        )
    };
    let duct = find(rows, mu, width, 0).ok_or_else(|| missing(width))?;
    let inf = unbounded(rows, mu).ok_or_else(|| missing(WIDE))?;
    Ok((duct, inf))
}

fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("meniscus-bf-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("wall.csv");
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn reads_rows_and_forms_the_wall_factor() {
        let p = write(
            "ok",
            "# comment\nmu,W,shift,u_t,re,cells,surface_cells_per_d,solves,wall_s\n\
             0.1,0.02,0,0.0351,0.70,92000,32,3,400\n0.1,0.12,0,0.0390,0.78,169000,32,3,700\n\
             0.1,0.02,1,0.0352,0.70,400000,64,3,2000\n",
        );
        let rows = read(&p).unwrap();
        assert_eq!(rows.len(), 3);
        let f = wall_factor(&rows, 0.1, 0.02, &p).unwrap();
        assert!((f - 0.0351 / 0.0390).abs() < 1e-15);
        assert_eq!(find(&rows, 0.1, 0.02, 1).unwrap().cells, 400000.0);
        let e = wall_factor(&rows, 0.05, 0.02, &p).unwrap_err();
        assert!(e.contains("mu = 0.05") && e.contains("wall.csv"), "{e}");
        // With a 240 mm run the unbounded speed is extrapolated linearly in d/W.
        let mut more = rows.clone();
        more.push(BodyFitted {
            width: WIDER,
            u_t: 0.0395,
            shift: 0,
            ..rows[0]
        });
        let f = wall_factor(&more, 0.1, 0.02, &p).unwrap();
        assert!((f - 0.0351 / (2.0 * 0.0395 - 0.0390)).abs() < 1e-15);
    }

    #[test]
    fn a_bad_number_names_the_line_and_column() {
        let p = write(
            "bad",
            "mu,W,shift,u_t,re,cells,surface_cells_per_d,solves,wall_s\n0.1,0.02,0,abc,1,1,32,1,1\n",
        );
        let e = read(&p).unwrap_err();
        assert!(e.contains("wall.csv:2") && e.contains("`u_t`"), "{e}");
        let p = write(
            "neg",
            "mu,W,shift,u_t,re,cells,surface_cells_per_d,solves,wall_s\n0.1,0.02,0,-1,1,1,32,1,1\n",
        );
        assert!(read(&p).unwrap_err().contains("positive"));
        let p = write("nocol", "mu,W,u_t\n0.1,0.02,0.03\n");
        assert!(read(&p).unwrap_err().contains("`shift`"));
    }
}
