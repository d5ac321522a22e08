//! Shared helpers of the integration tests: the conformance corpus, kept in the
//! repository (`tests/data/conformance/`, a copy of the trusted tools' corpus (`.ci/run` checks the copy against the original) that
//! `.ci/run` checks), so that a plain clone tests itself.
#![allow(dead_code)]

pub mod formulas;

use std::path::PathBuf;

/// `tests/data/conformance/NAME`, relative to the crate root.
pub fn conformance(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/conformance").join(name)
}

/// Every record of a JSON Lines file of the corpus.
pub fn records(name: &str) -> Vec<serde_json::Value> {
    let path = conformance(name);
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("the conformance corpus must be at {}: {e}", path.display()));
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).expect("corpus lines are JSON"))
        .collect()
}

/// The `.spec` encoding of an LTLf case (conformance README section 4): one state
/// component per proposition, `pred a = va >= 0.5`.
pub fn ltlf_source(formula: &str) -> String {
    let mut s = String::from("state va, vb, vc, vd\n");
    for p in ["a", "b", "c", "d"] {
        s.push_str(&format!("pred {p} = v{p} >= 0.5\n"));
    }
    s.push_str(&format!("spec s = {formula}\n"));
    s
}

/// A trace step (the propositions true there) as a state vector.
pub fn ltlf_state(step: &serde_json::Value) -> Vec<f64> {
    let on: Vec<&str> =
        step.as_array().expect("a step is a list").iter().map(|p| p.as_str().expect("props are strings")).collect();
    ["a", "b", "c", "d"].iter().map(|p| if on.contains(p) { 1.0 } else { 0.0 }).collect()
}
