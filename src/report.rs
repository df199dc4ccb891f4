//! `meniscus report`: the results pages of `docs/results/`, written from the committed
//! `validation*.json` and `*_study.json` of each case family (`cases/<family>/`), so that
//! a re-run of `meniscus validate` or `meniscus study` updates the documentation by one
//! command, and `meniscus report --check` (and the test suite) fails when a committed page
//! and its JSON disagree.
//!
//! Each family with results gets `docs/results/<family>.md`: per validation, its
//! description and a table of checks (value, reference, relative error, tolerance,
//! verdict, wall time); per study, a table of levels (cells, wall and CPU time, every
//! `*_error` metric) and the observed orders; then the family's plots. An index,
//! `docs/results/README.md`, lists the families with their verdicts;
//! `docs/results/performance.md` holds the last recorded run of each benchmark script
//! (`ci/bench/results/*.json`, written by the scripts themselves). The case-file
//! reference, `docs/case-reference.md`, is written too ([`crate::case::reference`]).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::SimError;

/// A `meniscus validate` result (`validation*.json`).
#[derive(Debug, Deserialize)]
struct Validation {
    name: String,
    #[serde(default)]
    description: String,
    rows: Vec<Row>,
    #[serde(default)]
    pass: Option<bool>,
}

/// One check of a validation.
#[derive(Debug, Deserialize)]
struct Row {
    label: String,
    value: f64,
    reference: Option<f64>,
    error: Option<f64>,
    tolerance: Option<f64>,
    #[serde(default)]
    wall_s: f64,
}

/// A `meniscus study` result (`*_study.json`).
#[derive(Debug, Deserialize)]
struct Study {
    case: String,
    #[serde(default)]
    ranks: Option<u64>,
    levels: Vec<Level>,
    #[serde(default)]
    observed_order: BTreeMap<String, f64>,
}

/// One level of a study's ladder.
#[derive(Debug, Deserialize)]
struct Level {
    label: String,
    cells: u64,
    wall_s: f64,
    cpu_s: f64,
    metrics: BTreeMap<String, f64>,
}

/// A page to write: its path under the root and its text.
pub type Page = (PathBuf, String);

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, SimError> {
    let text = std::fs::read_to_string(path).map_err(|e| SimError::Io {
        path: path.display().to_string(),
        source: e,
    })?;
    serde_json::from_str(&text)
        .map_err(|e| SimError::Input(format!("{}: not a result file: {e}", path.display())))
}

/// A number for a table: four significant digits, or `—` when not finite.
fn num(x: f64) -> String {
    if !x.is_finite() {
        "—".into()
    } else if x == 0.0 {
        "0".into()
    } else if (1e-3..1e4).contains(&x.abs()) {
        let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
        format!("{x:.digits$}")
    } else {
        format!("{x:.3e}")
    }
}

/// A relative error as a percentage.
fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{} %", num(100.0 * x))
    } else {
        "—".into()
    }
}

/// Table cells may not hold `|` or line breaks.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

fn validation_section(out: &mut String, file: &str, v: &Validation) {
    let verdict = match v.pass {
        Some(true) => "pass",
        Some(false) => "fail",
        None => "reported",
    };
    let _ = writeln!(
        out,
        "## `meniscus validate {}` ({file}): {verdict}\n",
        v.name
    );
    if !v.description.is_empty() {
        let _ = writeln!(out, "{}\n", v.description);
    }
    out.push_str("| check | value | reference | error | tolerance | result | wall [s] |\n");
    out.push_str("|---|---|---|---|---|---|---|\n");
    for r in &v.rows {
        let error = r.error.unwrap_or(f64::NAN);
        // Errors are relative unless the label says they are absolute or in degrees.
        let show = if r.label.contains("(absolute") || r.label.contains("(deg") {
            num
        } else {
            pct
        };
        let (tol, result) = match r.tolerance {
            Some(t) if error <= t => (show(t), "pass"),
            Some(t) => (show(t), "**fail**"),
            None => ("—".into(), "reported"),
        };
        let wall = if r.wall_s > 0.0 {
            num(r.wall_s)
        } else {
            "—".into()
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {tol} | {result} | {wall} |",
            cell(&r.label),
            num(r.value),
            num(r.reference.unwrap_or(f64::NAN)),
            if r.reference.is_some() {
                show(error)
            } else {
                "—".into()
            },
        );
    }
    out.push('\n');
}

fn study_section(out: &mut String, file: &str, s: &Study) {
    let ranks = s
        .ranks
        .map(|r| format!(", {r} rank(s)"))
        .unwrap_or_default();
    let _ = writeln!(out, "## `meniscus study {}` ({file}{ranks})\n", s.case);
    // Every error metric some level reports, except the continuity check.
    let mut errors: Vec<&str> = Vec::new();
    for l in &s.levels {
        for k in l.metrics.keys() {
            if k.ends_with("_error") && k != "max_continuity_error" && !errors.contains(&&k[..]) {
                errors.push(k);
            }
        }
    }
    errors.sort_unstable();
    out.push_str("| level | cells | wall [s] | CPU [s] |");
    for e in &errors {
        let _ = write!(out, " {} |", e.trim_end_matches("_error").replace('_', " "));
    }
    out.push_str("\n|---|---|---|---|");
    for _ in &errors {
        out.push_str("---|");
    }
    out.push('\n');
    for l in &s.levels {
        let _ = write!(
            out,
            "| {} | {} | {} | {} |",
            cell(&l.label),
            l.cells,
            num(l.wall_s),
            num(l.cpu_s)
        );
        for e in &errors {
            let v = l.metrics.get(*e).copied().unwrap_or(f64::NAN);
            let _ = write!(out, " {} |", num(v));
        }
        out.push('\n');
    }
    out.push('\n');
    if !s.observed_order.is_empty() {
        out.push_str("Observed order (finest levels): ");
        let orders: Vec<String> = s
            .observed_order
            .iter()
            .map(|(k, v)| {
                format!(
                    "{} {}",
                    k.trim_end_matches("_error").replace('_', " "),
                    num(*v)
                )
            })
            .collect();
        out.push_str(&orders.join(", "));
        out.push_str(".\n\n");
    }
}

/// The files of `dir` whose names satisfy `keep`, sorted.
fn files(dir: &Path, keep: impl Fn(&str) -> bool) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|r| {
            r.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_file())
                .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(&keep))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

fn name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// A benchmark result (`ci/bench/results/<name>.json`, written by `ci/bench/record.py`).
#[derive(Debug, Deserialize)]
struct Bench {
    benchmark: String,
    script: String,
    #[serde(default)]
    arguments: Vec<String>,
    date: String,
    commit: String,
    #[serde(default)]
    uncommitted_changes: bool,
    machine: Machine,
    metrics: Vec<BenchMetric>,
}

/// The machine a benchmark ran on.
#[derive(Debug, Deserialize)]
struct Machine {
    #[serde(default)]
    cpu: String,
    #[serde(default)]
    cores: Option<u64>,
    #[serde(default)]
    memory_gib: Option<f64>,
    #[serde(default)]
    load_average: Vec<f64>,
}

/// One METRIC line of a benchmark.
#[derive(Debug, Deserialize)]
struct BenchMetric {
    name: String,
    value: f64,
    unit: String,
    #[serde(default)]
    note: String,
}

/// The benchmark scripts under `ci/` and the result name each records
/// (`bench_record NAME` in the script).
fn bench_scripts(root: &Path) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for p in files(&root.join("ci"), |n| n.ends_with(".sh")) {
        let text = std::fs::read_to_string(&p).unwrap_or_default();
        for line in text.lines() {
            if let Some(rest) = line.trim().strip_prefix("bench_record ") {
                if let Some(n) = rest.split_whitespace().next() {
                    out.push((format!("ci/{}", name(&p)), n.to_string()));
                }
            }
        }
    }
    out
}

/// `docs/results/performance.md`: every recorded benchmark's figures, and the scripts
/// that have none recorded yet.
fn performance_page(root: &Path) -> Result<String, SimError> {
    let dir = root.join("ci/bench/results");
    let mut page = String::from(
        "# Benchmarks: the last recorded run of each\n\nGenerated by `meniscus report` from \
         `ci/bench/results/*.json`, which each benchmark script writes at the end of a \
         successful run; do not edit by hand (re-run the script, then `meniscus report`). \
         What the scripts measure and how: [../performance.md](../performance.md).\n\n",
    );
    let mut recorded = Vec::new();
    for f in files(&dir, |n| n.ends_with(".json")) {
        let b: Bench = read_json(&f)?;
        recorded.push(b.benchmark.clone());
        let args = if b.arguments.is_empty() {
            String::new()
        } else {
            format!(" {}", b.arguments.join(" "))
        };
        let _ = writeln!(page, "## `{}{args}`\n", b.script);
        let mut machine = b.machine.cpu.clone();
        if let Some(c) = b.machine.cores {
            let _ = write!(machine, ", {c} cores");
        }
        if let Some(m) = b.machine.memory_gib {
            let _ = write!(machine, ", {m} GiB");
        }
        if let [one, five, fifteen] = b.machine.load_average[..] {
            let _ = write!(machine, ", load {one} / {five} / {fifteen} at the end");
        }
        let _ = writeln!(
            page,
            "Run {} at commit `{}`{} on {machine} (`ci/bench/results/{}`).\n",
            b.date,
            b.commit,
            if b.uncommitted_changes {
                " with uncommitted changes"
            } else {
                ""
            },
            name(&f)
        );
        page.push_str("| metric | value | unit | note |\n|---|---|---|---|\n");
        for m in &b.metrics {
            let _ = writeln!(
                page,
                "| {} | {} | {} | {} |",
                cell(&m.name),
                num(m.value),
                cell(&m.unit),
                cell(&m.note)
            );
        }
        page.push('\n');
    }
    let missing: Vec<String> = bench_scripts(root)
        .into_iter()
        .filter(|(_, n)| !recorded.contains(n))
        .map(|(s, n)| format!("- `{s}` (records `{n}.json`)"))
        .collect();
    if !missing.is_empty() {
        page.push_str("## Not recorded yet\n\n");
        page.push_str(&missing.join("\n"));
        page.push_str("\n\n");
    }
    Ok(page)
}

/// The results pages of the source tree at `root`, as they should be.
pub fn pages(root: &Path) -> Result<Vec<Page>, SimError> {
    let cases = root.join("cases");
    let mut families: Vec<PathBuf> = std::fs::read_dir(&cases)
        .map_err(|e| SimError::Io {
            path: cases.display().to_string(),
            source: e,
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    families.sort();
    let mut pages = Vec::new();
    let mut index = String::from(
        "# Results\n\nGenerated by `meniscus report` from the committed `validation*.json` and \
         `*_study.json` under `cases/`; do not edit by hand (re-run `meniscus validate` or \
         `meniscus study`, then `meniscus report`).\n\n| family | validations | studies |\n|---|---|---|\n",
    );
    for dir in families {
        let family = name(&dir);
        let validations = files(&dir, |n| {
            n.starts_with("validation") && n.ends_with(".json")
        });
        let studies = files(&dir, |n| n.ends_with("_study.json"));
        if validations.is_empty() && studies.is_empty() {
            continue;
        }
        let mut page = format!(
            "# {family}\n\nGenerated by `meniscus report` from `cases/{family}/*.json`; do not \
             edit by hand.\n\n"
        );
        let mut verdicts = Vec::new();
        for f in &validations {
            let v: Validation = read_json(f)?;
            let file = format!("cases/{family}/{}", name(f));
            validation_section(&mut page, &file, &v);
            let passed = v
                .rows
                .iter()
                .filter(|r| r.tolerance.is_some_and(|t| r.error.is_some_and(|e| e <= t)))
                .count();
            let checked = v.rows.iter().filter(|r| r.tolerance.is_some()).count();
            verdicts.push(format!("`{}`: {passed}/{checked} checks pass", name(f)));
        }
        for f in &studies {
            let s: Study = read_json(f)?;
            study_section(&mut page, &format!("cases/{family}/{}", name(f)), &s);
        }
        let plots = files(&dir, |n| n.ends_with(".png"));
        if !plots.is_empty() {
            page.push_str("## Plots\n\n");
            for p in &plots {
                let n = name(p);
                let _ = writeln!(page, "![{n}](../../cases/{family}/{n})\n");
            }
        }
        let _ = writeln!(
            index,
            "| [{family}]({family}.md) | {} | {} |",
            if verdicts.is_empty() {
                "—".into()
            } else {
                verdicts.join("; ")
            },
            studies.len()
        );
        pages.push((PathBuf::from(format!("docs/results/{family}.md")), page));
    }
    index.push_str(
        "\nBenchmarks against the peers (`ci/bench_*.sh`): [performance.md](performance.md).\n",
    );
    pages.push((PathBuf::from("docs/results/README.md"), index));
    pages.push((
        PathBuf::from("docs/results/performance.md"),
        performance_page(root)?,
    ));
    pages.push((
        PathBuf::from("docs/case-reference.md"),
        crate::case::reference::markdown(),
    ));
    Ok(pages)
}

/// The committed pages that differ from what their JSON gives (missing ones included).
pub fn stale(root: &Path) -> Result<Vec<PathBuf>, SimError> {
    Ok(pages(root)?
        .into_iter()
        .filter(|(p, text)| std::fs::read_to_string(root.join(p)).ok().as_deref() != Some(text))
        .map(|(p, _)| p)
        .collect())
}

/// Writes the pages under `root`, or with `check` fails naming those that differ.
pub fn run(root: &Path, check: bool) -> Result<(), SimError> {
    if check {
        let stale = stale(root)?;
        if stale.is_empty() {
            println!("report: docs/results is up to date");
            return Ok(());
        }
        let names: Vec<String> = stale.iter().map(|p| p.display().to_string()).collect();
        return Err(SimError::Input(format!(
            "report: these pages differ from their JSON (run `meniscus report`): {}",
            names.join(", ")
        )));
    }
    for (p, text) in pages(root)? {
        let path = root.join(&p);
        if let Some(d) = path.parent() {
            std::fs::create_dir_all(d).map_err(|e| SimError::Io {
                path: d.display().to_string(),
                source: e,
            })?;
        }
        // Written whole to a temporary file, then renamed: nothing half-written.
        let tmp = path.with_extension("md.part");
        std::fs::write(&tmp, &text)
            .and_then(|_| std::fs::rename(&tmp, &path))
            .map_err(|e| SimError::Io {
                path: path.display().to_string(),
                source: e,
            })?;
        println!("report: {}", p.display());
    }
    Ok(())
}
