//! The case-file reference `docs/case-reference.md` stays true to the schema: it is the
//! current output of `meniscus::case::reference::markdown()`, it names every key the
//! shipped case files use, and every key of the schema is described (with a unit where
//! its value is a number).

mod common;
use common::*;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use serde_json::{Map, Value};

const DOC: &str = "docs/case-reference.md";

/// The case schema as JSON and its `$defs`.
fn schema() -> Value {
    meniscus::case::reference::schema().to_value()
}

fn defs(schema: &Value) -> Map<String, Value> {
    schema
        .get("$defs")
        .and_then(Value::as_object)
        .cloned()
        .unwrap_or_default()
}

/// `s` with `$ref`s followed and the `null` of an `Option` dropped.
fn resolve<'a>(s: &'a Value, defs: &'a Map<String, Value>) -> &'a Value {
    if let Some(name) = s
        .get("$ref")
        .and_then(Value::as_str)
        .and_then(|r| r.strip_prefix("#/$defs/"))
    {
        return resolve(&defs[name], defs);
    }
    if let Some(any) = s.get("anyOf").and_then(Value::as_array) {
        let real: Vec<&Value> = any
            .iter()
            .filter(|v| v.get("type").and_then(Value::as_str) != Some("null"))
            .collect();
        if any.len() == 2 && real.len() == 1 {
            return resolve(real[0], defs);
        }
    }
    s
}

fn is_table(s: &Value) -> bool {
    s.get("properties").is_some_and(Value::is_object)
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

/// Goal: `docs/case-reference.md` is exactly what the schema renders, so the committed
/// reference cannot drift from the structs. With `MENISCUS_UPDATE_DOCS=1` the test
/// writes the file instead (and passes).
#[test]
fn committed_reference_is_the_generated_one() {
    let path = root().join(DOC);
    let generated = meniscus::case::reference::markdown();
    if std::env::var("MENISCUS_UPDATE_DOCS").as_deref() == Ok("1") {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &generated).unwrap();
        eprintln!("MENISCUS_UPDATE_DOCS=1: wrote {}", path.display());
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    if committed != generated {
        let first = committed
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .unwrap_or_else(|| committed.lines().count().min(generated.lines().count()));
        panic!(
            "{DOC} is out of date with the case schema (first difference at line {}: \
             committed {:?}, generated {:?}); regenerate it with \
             `MENISCUS_UPDATE_DOCS=1 cargo test --release --test case_reference` \
             (or `meniscus report`) and commit it",
            first + 1,
            committed.lines().nth(first).unwrap_or("<end of file>"),
            generated.lines().nth(first).unwrap_or("<end of file>"),
        );
    }
}

/// The dotted keys the reference documents: each section heading's path
/// (`` ## `[[particles.material]]` `` is `particles.material`) and, for each row of its
/// table, the heading's path joined with the row's key.
fn documented_keys(markdown: &str) -> BTreeSet<String> {
    let mut keys = BTreeSet::new();
    let mut section = String::new();
    for line in markdown.lines() {
        if line.starts_with('#') {
            section = line
                .split('`')
                .nth(1)
                .map(|h| h.trim_matches(['[', ']']).to_string())
                .unwrap_or_default();
            if !section.is_empty() {
                keys.insert(section.clone());
            }
        } else if let Some(row) = line.strip_prefix("| `") {
            if let Some(key) = row.split('`').next() {
                keys.insert(join(&section, key));
            }
        }
    }
    keys
}

/// The dotted keys of a parsed case file in the schema's form: array-of-tables entries
/// without their index (`particles.material.density`), tables by a chosen name under
/// the schema's placeholder (`boundary.<patch>.type`); a map of values rather than
/// tables (`mesh.parameters`, `solver`) ends the path, its entries being free names.
fn case_keys(
    value: &toml::Value,
    schema: &Value,
    defs: &Map<String, Value>,
    path: &str,
    out: &mut BTreeSet<String>,
) {
    let s = resolve(schema, defs);
    match value {
        toml::Value::Table(table) if is_table(s) => {
            let props = s["properties"].as_object().unwrap();
            for (k, v) in table {
                let p = join(path, k);
                out.insert(p.clone());
                if let Some(sub) = props.get(k) {
                    case_keys(v, sub, defs, &p, out);
                }
            }
        }
        toml::Value::Table(table) => {
            let Some(values) = s.get("additionalProperties").filter(|v| v.is_object()) else {
                return;
            };
            if !is_table(resolve(values, defs)) {
                return;
            }
            let name = schema
                .get("x-key")
                .or_else(|| s.get("x-key"))
                .and_then(Value::as_str)
                .unwrap_or("name");
            let p = join(path, &format!("<{name}>"));
            out.insert(p.clone());
            for v in table.values() {
                case_keys(v, values, defs, &p, out);
            }
        }
        toml::Value::Array(items) => {
            if let Some(item) = s.get("items") {
                for v in items {
                    case_keys(v, item, defs, path, out);
                }
            }
        }
        _ => {}
    }
}

fn case_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            case_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "toml") {
            out.push(p);
        }
    }
}

/// Goal: every key used by a committed case file (`cases/**/*.toml`, paths normalised
/// to the schema's form as [`case_keys`] says) appears in the reference, so a reader of
/// any shipped case finds each of its keys documented.
#[test]
fn every_key_of_the_shipped_cases_is_in_the_reference() {
    let schema = schema();
    let defs = defs(&schema);
    let documented = documented_keys(&meniscus::case::reference::markdown());
    let mut files = Vec::new();
    case_files(&root().join("cases"), &mut files);
    files.sort();
    assert!(files.len() > 30, "{} case files", files.len());
    let mut missing = Vec::new();
    let mut seen = BTreeSet::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let table: toml::Table =
            toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let mut keys = BTreeSet::new();
        case_keys(&toml::Value::Table(table), &schema, &defs, "", &mut keys);
        for k in keys {
            seen.insert(k.clone());
            if !documented.contains(&k) {
                missing.push(format!(
                    "{}: {k}",
                    f.strip_prefix(root()).unwrap().display()
                ));
            }
        }
    }
    for k in [
        "mesh.file",
        "boundary.<patch>.type",
        "particles.material.density",
        "solver",
    ] {
        assert!(
            seen.contains(k),
            "no shipped case uses `{k}`: is the walk broken?"
        );
    }
    assert!(
        missing.is_empty(),
        "keys of shipped cases the reference lacks:\n{}",
        missing.join("\n")
    );
}

/// True if a schema's values are numbers: a number or integer, an array or map of them,
/// or a choice including one (a number-or-expression value).
fn numeric(s: &Value, defs: &Map<String, Value>) -> bool {
    let s = resolve(s, defs);
    let types: Vec<&str> = match s.get("type") {
        Some(Value::String(t)) => vec![t.as_str()],
        Some(Value::Array(ts)) => ts.iter().filter_map(Value::as_str).collect(),
        _ => vec![],
    };
    if types.iter().any(|t| *t == "number" || *t == "integer") {
        return true;
    }
    if let Some(items) = s.get("items") {
        if numeric(items, defs) {
            return true;
        }
    }
    if let Some(values) = s.get("additionalProperties").filter(|v| v.is_object()) {
        if numeric(values, defs) {
            return true;
        }
    }
    ["anyOf", "oneOf"].iter().any(|k| {
        s.get(*k)
            .and_then(Value::as_array)
            .is_some_and(|m| m.iter().any(|v| numeric(v, defs)))
    })
}

/// True if `text` holds a unit bracket: `[...]` outside code spans (`` `...` ``) and
/// math (`$...$`) whose content is `-` (dimensionless) or has a letter (`[m]`,
/// `[kg/m³]`, `[Pa s]`, `[s, m/s]`, `[local cell sizes]`); intervals such as `[0, 1)`
/// or `[0, 1]` and examples such as `[0, 1, 0]` have none.
fn has_unit(text: &str) -> bool {
    let mut prose = String::new();
    let (mut code, mut math) = (false, false);
    for c in text.chars() {
        match c {
            '`' if !math => code = !code,
            '$' if !code => math = !math,
            _ if !code && !math => prose.push(c),
            _ => {}
        }
    }
    prose.match_indices('[').any(|(i, _)| {
        let rest = &prose[i + 1..];
        rest.find(']').is_some_and(|j| {
            let inner = rest[..j].trim();
            !inner.contains('[') && (inner == "-" || inner.chars().any(char::is_alphabetic))
        })
    })
}

/// Goal: a key added to the schema without a proper description fails here. Rule:
/// every property of every table of the schema (the top level and each `$defs` entry)
/// has a non-empty description; a property whose values are numbers (see [`numeric`]:
/// numbers, integers, arrays or maps of them, number-or-expression values) also states
/// its unit in brackets (see [`has_unit`]; `[-]` when dimensionless, counts included).
/// Booleans, strings (names, files, expressions), enumerations and tables need no unit.
#[test]
fn every_key_of_the_schema_is_described_with_its_unit() {
    let schema = schema();
    let defs = defs(&schema);
    let mut tables = vec![("(top level)".to_string(), schema.clone())];
    tables.extend(defs.iter().map(|(k, v)| (k.clone(), v.clone())));
    let mut bad = Vec::new();
    let mut checked = 0;
    for (name, table) in &tables {
        let Some(props) = table.get("properties").and_then(Value::as_object) else {
            continue;
        };
        for (key, prop) in props {
            checked += 1;
            let text = prop
                .get("description")
                .and_then(Value::as_str)
                .unwrap_or("");
            if text.trim().is_empty() {
                bad.push(format!("{name}.{key}: no description (doc comment)"));
            } else if numeric(prop, &defs) && !has_unit(text) {
                bad.push(format!(
                    "{name}.{key}: a number without a unit bracket: {text:?}"
                ));
            }
        }
    }
    assert!(checked > 100, "only {checked} keys in the schema");
    assert!(bad.is_empty(), "{} keys:\n{}", bad.len(), bad.join("\n"));
}

/// Goal: the unit rule of [`every_key_of_the_schema_is_described_with_its_unit`] tells
/// units from intervals, examples, code and math.
#[test]
fn unit_brackets_are_told_from_intervals_and_code() {
    for yes in [
        "Density [kg/m³]",
        "Count [-]",
        "Curve [s, m/s]",
        "r [local cell sizes]",
    ] {
        assert!(has_unit(yes), "{yes}");
    }
    for no in [
        "in [0, 1)",
        "a coordinate axis such as [0, 1, 0]",
        "see `[mesh]`",
        "see [`crate::mesh`]",
        "$\\Delta T$ in $[-1, 1]$",
        "`[[particles.wall]]`",
    ] {
        assert!(!has_unit(no), "{no}");
    }
}
