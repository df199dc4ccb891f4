//! The layers of `src/`, checked: drivers import physics, physics imports the numerics,
//! never the other way (../shared/STYLE.md section 5), and no two top-level modules
//! import each other, even through others (an import loop stays within a module and its
//! own children).
//!
//! The import graph is read from the sources: every `crate::a::b` path (and `super::`
//! path resolved against the file's module) outside `#[cfg(test)]` code, reduced to the
//! top-level module it names. Tests inside a module may reach anywhere.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, lowest first; a module may import its own layer's and lower layers'
/// modules only.
const LAYERS: &[(&str, &[&str])] = &[
    (
        "numerics",
        &[
            "timers",
            "expr",
            "linalg",
            "mesh",
            "fields",
            "discretisation",
            "io",
            "probe",
            "diagnosis",
            "effect",
        ],
    ),
    ("case schema", &["case"]),
    (
        "physics",
        &[
            "flow",
            "interface",
            "surface_tension",
            "evaporation",
            "particles",
            "coupling",
            "poisson",
        ],
    ),
    ("stages and measurements", &["step", "observe", "error"]),
    (
        "drivers",
        &[
            "setup",
            "simulation",
            "study",
            "validate",
            "report",
            "main",
            "cli",
        ],
    ),
];

/// Upward imports tolerated, with the reason (keep this list short).
const ALLOWED_UPWARD: &[(&str, &str, &str)] = &[];

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The module path of a source file (`src/a/b.rs` -> ["a", "b"]; `mod.rs` is its
/// folder; `lib.rs` is the root).
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap();
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    let last = parts.pop().unwrap();
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" && stem != "lib" {
        parts.push(stem.to_string());
    }
    parts
}

/// The text of a file without its `#[cfg(test)]` items and without comments.
fn code(text: &str) -> String {
    let text = match text.find("#[cfg(test)]") {
        Some(i) => &text[..i],
        None => text,
    };
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The top-level modules a file's code names.
fn imports(module: &[String], text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let word = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    for (i, _) in text.match_indices("crate::") {
        let before = text[..i].chars().last();
        if before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_' || c == '$') {
            continue;
        }
        let name = word(&text[i + 7..]);
        if !name.is_empty() {
            out.insert(name);
        }
    }
    for (i, _) in text.match_indices("meniscus::") {
        // (Not the end of a longer name: `fibre_meniscus::`.)
        let before = text[..i].chars().last();
        if before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_') {
            continue;
        }
        let name = word(&text[i + 10..]);
        if !name.is_empty() {
            out.insert(name);
        }
    }
    // `super::x` from a module's child: `x` is a sibling; from deeper, its parent.
    for (i, _) in text.match_indices("super::") {
        let mut k = i + 7;
        let mut up = 1;
        while text[k..].starts_with("super::") {
            k += 7;
            up += 1;
        }
        // A file `a/b.rs` is module [a, b]; super is [a].
        if module.len() > up {
            out.insert(module[0].clone());
        } else if module.len() == up {
            let name = word(&text[k..]);
            if !name.is_empty() {
                out.insert(name);
            }
        }
    }
    out
}

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|(_, ms)| ms.contains(&module))
}

/// Goal: every import runs down the layers (or within one), and no import loop joins
/// two top-level modules.
#[test]
fn imports_run_down_the_layers_without_loops() {
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut upward = Vec::new();
    let mut unknown = Vec::new();
    for f in &files {
        let module = module_of(&src, f);
        let Some(top) = module.first().cloned() else {
            continue; // lib.rs only declares the modules
        };
        let text = code(&std::fs::read_to_string(f).unwrap());
        let Some(own) = layer_of(&top) else {
            unknown.push(format!("{} (module `{top}`)", f.display()));
            continue;
        };
        for to in imports(&module, &text) {
            if to == top || to == "petsc_call" || to == "log0" {
                continue;
            }
            let Some(theirs) = layer_of(&to) else {
                unknown.push(format!("{} imports `{to}`", f.display()));
                continue;
            };
            graph.entry(top.clone()).or_default().insert(to.clone());
            let allowed = ALLOWED_UPWARD
                .iter()
                .any(|(a, b, _)| *a == top.as_str() && *b == to.as_str());
            if theirs > own && !allowed {
                upward.push(format!(
                    "{} ({}) imports {to} ({})",
                    f.strip_prefix(&src).unwrap().display(),
                    LAYERS[own].0,
                    LAYERS[theirs].0
                ));
            }
        }
    }
    assert!(
        unknown.is_empty(),
        "modules without a layer (add them to LAYERS): {unknown:#?}"
    );
    assert!(
        upward.is_empty(),
        "{} upward imports:\n{}",
        upward.len(),
        upward.join("\n")
    );
    // Loops between top-level modules: depth-first search for a back edge.
    fn visit(
        m: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(m.to_string(), 1);
        path.push(m.to_string());
        for n in graph.get(m).into_iter().flatten() {
            match state.get(n.as_str()) {
                Some(1) => {
                    let start = path.iter().position(|p| p == n).unwrap();
                    let mut cycle = path[start..].to_vec();
                    cycle.push(n.clone());
                    return Some(cycle);
                }
                Some(_) => {}
                None => {
                    if let Some(c) = visit(n, graph, state, path) {
                        return Some(c);
                    }
                }
            }
        }
        path.pop();
        state.insert(m.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for m in graph.keys() {
        if !state.contains_key(m.as_str()) {
            let cycle = visit(m, &graph, &mut state, &mut Vec::new());
            assert!(
                cycle.is_none(),
                "import loop: {}",
                cycle.unwrap().join(" -> ")
            );
        }
    }
}
