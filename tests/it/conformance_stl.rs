//! Every case of tests/data/conformance/stl_robustness.jsonl (rtamt; a copy of
//! the trusted tools' corpus): the monitor's
//! robustness at every step (and the STL-gradient baseline's circuit at t = 0) equals
//! rtamt's to 1e-9 (infinities as flagged), the automaton's verdict equals `accepted`
//! under both alphabets, and the automaton over independent propositions has the
//! corpus's minimal state count (which the corpus computes treating predicates as
//! independent). Many cases compare one component twice (`x >= 0.3`, `x <= 0.0`):
//! there the realisable automaton is minimal over fewer letters (semantics.md section
//! 1) and may have fewer states, never more. None is skipped.

use crate::common;

use serde_json::Value;
use specc::automaton::{Alphabet, CompileOptions};
use specc::logic::CheckOptions;

fn number(v: &Value) -> f64 {
    match v {
        Value::String(s) if s == "inf" => f64::INFINITY,
        Value::String(s) if s == "-inf" => f64::NEG_INFINITY,
        other => other.as_f64().expect("robustness is a number or an infinity flag"),
    }
}

fn same(a: f64, b: f64) -> bool {
    if a.is_infinite() || b.is_infinite() {
        a == b
    } else {
        (a - b).abs() <= 1e-9
    }
}

#[test]
fn every_stl_case_has_rtamts_robustness_and_the_labelled_verdict() {
    let cases = common::records("stl_robustness.jsonl");
    assert_eq!(cases.len(), 100, "the public corpus has 100 cases");
    let mut failures = Vec::new();
    let mut fewer = 0;
    for case in &cases {
        let id = case["id"].as_str().unwrap();
        let formula = case["formula"].as_str().unwrap();
        let source = format!("state x, y\nspec s = {formula}\n");
        let independent = CompileOptions { alphabet: Alphabet::Independent, ..CompileOptions::default() };
        let (specs, realisable) = match (
            specc::compile_str(&source, &CheckOptions::default(), &independent),
            specc::compile_str(&source, &CheckOptions::default(), &CompileOptions::default()),
        ) {
            (Ok(s), Ok(r)) => (s, r.into_iter().next().expect("one spec")),
            (Err(e), _) | (_, Err(e)) => {
                failures.push(format!("{id}: `{formula}` does not compile: {e}"));
                continue;
            }
        };
        let program = specc::check_str(&source, &CheckOptions::default()).unwrap();
        let nnf = program.specs[0].nnf();
        let spec = &specs[0];
        let xs: Vec<f64> = case["signal"]["x"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let ys: Vec<f64> = case["signal"]["y"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let n = xs.len();
        assert_eq!(n as u64, case["length"].as_u64().unwrap());
        let mu: Vec<Vec<f64>> =
            spec.predicates.iter().map(|p| (0..n).map(|t| p.mu.eval(&[xs[t], ys[t]])).collect()).collect();
        let rho = specc::monitor::robustness(&nnf, &mu, n);
        let want0 = number(&case["robustness"]);
        if !same(rho[0], want0) {
            failures.push(format!("{id}: `{formula}`: rho = {}, rtamt {want0}", rho[0]));
        }
        for (t, w) in case["robustness_trace"].as_array().unwrap().iter().enumerate() {
            if !same(rho[t], number(w)) {
                failures.push(format!("{id}: `{formula}` at t = {t}: rho = {}, rtamt {}", rho[t], number(w)));
                break;
            }
        }
        // The backward pass `specc monitor` streams a trace with gives rho(0) too.
        let mut backward = specc::monitor::Backward::new(&nnf);
        let mut streamed = f64::NAN;
        for t in (0..n).rev() {
            let at: Vec<f64> = mu.iter().map(|m| m[t]).collect();
            streamed = backward.step(&at);
        }
        if !same(streamed, want0) {
            failures.push(format!("{id}: `{formula}`: backward pass {streamed}, rtamt {want0}"));
        }
        // The STL-gradient baseline's circuit computes the same rho(0).
        let circuit = specc::baselines::RobustnessCircuit::new(&nnf, mu.len(), n, 1 << 22).unwrap();
        let flat: Vec<f64> = mu.iter().flatten().copied().collect();
        let c0 = circuit.eval(specc::baselines::Smoothing::Exact, &flat, &mut Default::default());
        if !same(c0, want0) {
            failures.push(format!("{id}: `{formula}`: robustness circuit {c0}, rtamt {want0}"));
        }
        let letters: Vec<Vec<bool>> = (0..n).map(|t| mu.iter().map(|m| m[t] >= 0.0).collect()).collect();
        let accepted = case["accepted"].as_bool().unwrap();
        for (alphabet, automaton) in [("independent", &spec.automaton), ("realisable", &realisable.automaton)] {
            if automaton.accepts(&letters) != accepted {
                failures.push(format!(
                    "{id}: `{formula}`: {alphabet} automaton verdict differs from accepted = {accepted}"
                ));
            }
        }
        let want_states = case["automaton"]["min_states_eps_dontcare_trim"].as_u64().unwrap().max(1) as usize;
        if spec.automaton.num_states() != want_states {
            failures.push(format!("{id}: `{formula}`: {} states, minimum {want_states}", spec.automaton.num_states()));
        }
        if realisable.automaton.num_states() > want_states {
            failures.push(format!(
                "{id}: `{formula}`: realisable {} states, more than {want_states}",
                realisable.automaton.num_states()
            ));
        }
        if realisable.automaton.num_states() < want_states {
            fewer += 1;
        }
        let want_preds = case["automaton"]["predicates"].as_array().unwrap().len();
        if spec.predicates.len() != want_preds {
            failures.push(format!("{id}: `{formula}`: {} predicates, corpus {want_preds}", spec.predicates.len()));
        }
    }
    assert!(failures.is_empty(), "{} failure(s):\n{}", failures.len(), failures.join("\n"));
    eprintln!("{fewer} of {} cases have fewer states over the realisable alphabet", cases.len());
}
