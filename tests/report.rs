//! The results pages of docs/results/ are generated from the committed JSON
//! (`meniscus report`), so that they cannot go stale.

mod common;
use common::*;

/// Goal: every committed page under docs/results/ is what `meniscus report` writes from
/// the committed validation*.json and *_study.json (re-run `meniscus report` after a
/// validation or study to update them).
#[test]
fn committed_results_pages_match_their_json() {
    let stale = meniscus::report::stale(&root()).unwrap();
    assert!(
        stale.is_empty(),
        "pages differ from their JSON, run `meniscus report`: {stale:?}"
    );
}

/// Goal: the check can fail: a result changed in a copy of a family's JSON makes its
/// page stale, and `meniscus report --check` exits non-zero naming the page, while the
/// other pages stay current.
#[test]
fn a_changed_result_makes_its_page_stale() {
    let d = tmpdir("report");
    let family = d.join("cases/zick-homsy");
    std::fs::create_dir_all(&family).unwrap();
    let json = root().join("cases/zick-homsy/validation.json");
    std::fs::copy(&json, family.join("validation.json")).unwrap();
    let out = meniscus(&["report", "--root", s(&d)]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(meniscus::report::stale(&d).unwrap().is_empty());
    let text = std::fs::read_to_string(&json).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let first = v["rows"][0]["value"].as_f64().unwrap();
    let edited = text.replacen(&format!("{first}"), &format!("{}", first * 1.01), 1);
    assert_ne!(edited, text);
    std::fs::write(family.join("validation.json"), edited).unwrap();
    let stale = meniscus::report::stale(&d).unwrap();
    assert_eq!(
        stale,
        vec![std::path::PathBuf::from("docs/results/zick-homsy.md")]
    );
    let out = meniscus(&["report", "--check", "--root", s(&d)]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("zick-homsy.md"), "{}", stderr(&out));
}
