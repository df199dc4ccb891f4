//! `validate capillary --merge`: a part run alone replaces its rows in a committed
//! `validation.json`, the other parts' rows kept in their place.

use std::path::{Path, PathBuf};

use super::CAPILLARY_RUNS;
use crate::validate::dem::Row;

/// The part of [`CAPILLARY_RUNS`] a row belongs to, by its label's opening.
pub fn part_of(label: &str) -> Option<&'static str> {
    const OPENINGS: [(&str, &str); 9] = [
        ("plate meniscus", "plate"),
        ("fibre meniscus", "fibre"),
        ("free sphere", "free"),
        ("held sphere pushed", "push"),
        ("held sphere pulled", "push"),
        ("held sphere", "held"),
        ("floating sphere, B = 0.1,", "low-bond"),
        ("floating sphere", "floating"),
        ("two floating spheres", "pair"),
    ];
    OPENINGS
        .iter()
        .find(|(opening, _)| label.starts_with(opening))
        .map(|&(_, part)| part)
}

/// The rows and the plot of a `validation.json` of this validation (`--merge`).
pub(super) fn read_previous(path: &Path) -> Result<(Vec<Row>, Option<PathBuf>), String> {
    #[derive(serde::Deserialize)]
    struct Previous {
        rows: Vec<Row>,
        plot: Option<PathBuf>,
    }
    let bad = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let text = std::fs::read_to_string(path).map_err(|e| bad(&e))?;
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(&e))?;
    let name = value.get("name").and_then(|n| n.as_str()).unwrap_or("");
    if name != "capillary" {
        return Err(bad(&format_args!(
            "--merge needs a capillary validation.json, this is `{name}`"
        )));
    }
    let v: Previous = serde_json::from_value(value).map_err(|e| bad(&e))?;
    if let Some(r) = v.rows.iter().find(|r| part_of(&r.label).is_none()) {
        return Err(format!(
            "{}: row `{}` belongs to no part of the capillary validation",
            path.display(),
            r.label
        ));
    }
    Ok((v.rows, v.plot))
}

/// The rows of every part in [`CAPILLARY_RUNS`]'s order: the fresh rows of the parts
/// `run`, the kept rows of the others.
pub(super) fn merge(
    kept: Vec<Row>,
    fresh: Vec<Row>,
    run: &dyn Fn(&str) -> bool,
) -> Result<Vec<Row>, String> {
    if let Some(r) = fresh.iter().find(|r| part_of(&r.label).is_none()) {
        return Err(format!("row `{}` belongs to no part", r.label));
    }
    let mut rows = Vec::with_capacity(kept.len() + fresh.len());
    for part in CAPILLARY_RUNS {
        let from = if run(part) { &fresh } else { &kept };
        rows.extend(
            from.iter()
                .filter(|r| part_of(&r.label) == Some(part))
                .cloned(),
        );
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(label: &str, value: f64) -> Row {
        Row {
            label: label.to_string(),
            value,
            reference: 0.0,
            error: 0.0,
            tolerance: 1.0,
            wall_s: 0.0,
        }
    }

    #[test]
    fn every_committed_row_belongs_to_a_part() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/capillary/validation.json");
        let (rows, _) = read_previous(&path).unwrap();
        for part in CAPILLARY_RUNS {
            assert!(
                rows.iter().any(|r| part_of(&r.label) == Some(part)),
                "no committed row of part {part}"
            );
        }
    }

    #[test]
    fn merge_replaces_the_rows_of_the_parts_run_in_their_place() {
        let kept = vec![
            row("plate meniscus, 30 deg", 1.0),
            row("held sphere, 90 deg", 2.0),
            row("held sphere pushed, 90 deg", 3.0),
            row("two floating spheres, 4 R", 4.0),
        ];
        let fresh = vec![
            row("held sphere, 90 deg", 20.0),
            row("held sphere, 60 deg", 21.0),
        ];
        let merged = merge(kept, fresh, &|p: &str| p == "held").unwrap();
        let values: Vec<f64> = merged.iter().map(|r| r.value).collect();
        assert_eq!(values, [1.0, 20.0, 21.0, 3.0, 4.0]);
        let stray = vec![row("a cone", 0.0)];
        let err = merge(Vec::new(), stray, &|_: &str| true).unwrap_err();
        assert!(err.contains("a cone"), "{err}");
    }
}
