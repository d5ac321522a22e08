//! Every case of tests/data/conformance/ltlf_dfa.jsonl (MONA via ltlf2dfa; a copy of
//! the trusted tools' corpus): the minimal
//! trimmed automaton has the corpus's state count, and every labelled trace gets its
//! label. None is skipped.

use crate::common;

use specc::automaton::CompileOptions;
use specc::logic::CheckOptions;

#[test]
fn every_ltlf_case_has_the_minimal_state_count_and_the_labelled_verdicts() {
    let cases = common::records("ltlf_dfa.jsonl");
    assert_eq!(cases.len(), 200, "the public corpus has 200 cases");
    let mut failures = Vec::new();
    let mut traces = 0;
    for case in &cases {
        let id = case["id"].as_str().unwrap();
        let formula = case["specc"].as_str().unwrap();
        let source = common::ltlf_source(formula);
        let specs = match specc::compile_str(&source, &CheckOptions::default(), &CompileOptions::default()) {
            Ok(s) => s,
            Err(e) => {
                failures.push(format!("{id}: `{formula}` does not compile: {e}"));
                continue;
            }
        };
        let spec = &specs[0];
        let want = case["min_states_eps_dontcare_trim"].as_u64().unwrap().max(1) as usize;
        if spec.automaton.num_states() != want {
            failures.push(format!(
                "{id}: `{formula}` has {} states, MONA's minimum is {want}",
                spec.automaton.num_states()
            ));
        }
        for t in case["traces"].as_array().unwrap() {
            traces += 1;
            let letters: Vec<Vec<bool>> = t["trace"]
                .as_array()
                .unwrap()
                .iter()
                .map(|step| {
                    let x = common::ltlf_state(step);
                    spec.predicates.iter().map(|p| p.mu.eval(&x) >= 0.0).collect()
                })
                .collect();
            let want = t["accepted"].as_bool().unwrap();
            if spec.automaton.accepts(&letters) != want {
                failures.push(format!("{id}: `{formula}` on {}: expected accepted = {want}", t["trace"]));
            }
        }
    }
    assert!(traces > 5000, "the corpus labels 5,940 traces");
    assert!(failures.is_empty(), "{} failure(s):\n{}", failures.len(), failures.join("\n"));
}
