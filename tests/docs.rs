//! The front door and the docs stay true: their links lead somewhere, the README keeps
//! its two commands, and what they call not built yet is not in the case schema.

mod common;
use common::*;

/// The relative link targets of a Markdown text (`](target)`, anchors dropped).
fn links(text: &str) -> Vec<String> {
    text.split("](")
        .skip(1)
        .filter_map(|rest| rest.split(')').next())
        .map(|t| t.split('#').next().unwrap_or("").to_string())
        .filter(|t| !t.is_empty() && !t.contains("://"))
        .collect()
}

/// Goal: every relative link (and image) in README.md and docs/**/*.md names a file or
/// folder of the repository.
#[test]
fn every_link_of_the_docs_leads_to_a_file() {
    let mut pages = vec![root().join("README.md")];
    let mut dirs = vec![root().join("docs")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "md") {
                pages.push(p);
            }
        }
    }
    let mut broken = Vec::new();
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap();
        for l in links(&text) {
            let target = page.parent().unwrap().join(&l);
            if !target.exists() {
                broken.push(format!("{}: {l}", page.display()));
            }
        }
    }
    assert!(broken.is_empty(), "broken links: {broken:#?}");
}

/// Goal: the README opens with the two commands for a fresh machine (a real case end to
/// end, the test suite) and stays a front door (at most about 200 lines).
#[test]
fn readme_is_a_front_door_with_the_two_commands() {
    let text = std::fs::read_to_string(root().join("README.md")).unwrap();
    assert!(
        text.lines().count() <= 200,
        "README has {} lines",
        text.lines().count()
    );
    for cmd in [
        "bash ci/setup.sh && cargo run --release -- run cases/poisson-mms/case.toml",
        "bash ci/setup.sh && bash ci/test.sh",
    ] {
        assert!(text.contains(cmd), "README lacks `{cmd}`");
    }
    let first_run = text.find("cargo run --release -- run").unwrap();
    assert!(first_run < 2000, "the commands are not near the top");
    assert!(root().join("cases/poisson-mms/case.toml").is_file());
}

/// Goal: what the README and docs/equations.md say is not built yet is indeed absent:
/// no key of the case reference and no command names it (when one is built, this fails
/// until the sentence is updated).
#[test]
fn what_the_docs_call_not_built_is_not_in_the_schema() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let line = readme
        .lines()
        .skip_while(|l| !l.starts_with("Not built yet"))
        .take_while(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ");
    let reference = std::fs::read_to_string(root().join("docs/case-reference.md")).unwrap();
    let help = meniscus(&["--help"]);
    let help = String::from_utf8_lossy(&help.stdout).to_lowercase();
    for (said, key) in [("restart", "restart"), ("dynamic refinement", "adapt")] {
        assert!(
            line.contains(said),
            "README's not-built list lacks `{said}`: {line}"
        );
        assert!(
            !reference.contains(&format!("`{key}")) && !help.contains(key),
            "`{key}` exists now: update the README's and docs/equations.md's not-built lists"
        );
    }
}
