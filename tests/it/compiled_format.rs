//! The compiled JSON (docs/compiled-format.md): what is written loads back to the same
//! automaton and the same objective, and every kind of damage is a typed error.

use crate::common;

use common::formulas::{formula, render};
use proptest::prelude::*;
use std::sync::Arc;

use specc::automaton::export::{from_json, to_json, to_json_text, SHARE_PRIMES_ABOVE};
use specc::automaton::{CompileOptions, Guard};
use specc::logic::CheckOptions;
use specc::operator::MatrixOperator;
use specc::semiring::SoftMaxPlus;

fn phi1_json() -> String {
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/phi1.spec")).unwrap();
    let specs = specc::compile_str(&src, &CheckOptions::default(), &CompileOptions::default()).unwrap();
    serde_json::to_string(&to_json(&specs)).unwrap()
}

#[test]
fn written_json_loads_back_to_the_same_objective() {
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/phi1.spec")).unwrap();
    let original = specc::compile_str(&src, &CheckOptions::default(), &CompileOptions::default()).unwrap().remove(0);
    let loaded = from_json(&phi1_json()).unwrap().remove(0);
    assert_eq!(loaded.name, "phi1");
    assert_eq!(loaded.state, original.state);
    assert_eq!(loaded.predicates, original.predicates);
    assert_eq!(loaded.automaton.num_states(), original.automaton.num_states());
    let (a, b) = (original.automaton.transitions(), loaded.automaton.transitions());
    assert_eq!(a.len(), b.len());
    for ((f1, t1, g1), (f2, t2, g2)) in a.iter().zip(&b) {
        assert_eq!((f1, t1, *g1), (f2, t2, *g2));
    }
    let xs: Vec<f64> = (0..40).flat_map(|t| [-1.0 + 0.05 * t as f64, -1.0 + 0.02 * t as f64]).collect();
    let w = |spec| {
        let op = MatrixOperator::new(spec, SoftMaxPlus { tau: 0.1 }, 0.05);
        op.weight(&op.initial_weights(), &xs, &mut op.workspace())
    };
    assert_eq!(w(&original), w(&loaded));
}

fn damaged(find: &str, replace: &str) -> String {
    let j = phi1_json();
    assert!(j.contains(find), "the document contains {find}");
    j.replacen(find, replace, 1)
}

#[test]
fn damage_is_a_typed_error_with_its_place() {
    let cases: Vec<(String, &str, &str)> = vec![
        (damaged("specc-compiled/1", "specc-compiled/9"), "format", "unsupported format"),
        (damaged(r#""format":"specc-compiled/1","#, ""), "", "missing field `format`"),
        (damaged(r#""to":1}"#, r#""to":4000}"#), "specs[0].automaton.transitions[", "state 4000 does not exist"),
        (damaged(r#""from":0,"#, r#""from":-1,"#), "specs[0].automaton.transitions[0].from", "expected a state index"),
        (
            damaged(r#""guard":[["#, r#""guard":[[77,"#),
            "specs[0].automaton.transitions[0].guard[0][0]",
            "names predicate p77",
        ),
        (damaged(r#""initial":0"#, r#""initial":"zero""#), "specs[0].automaton.initial", "expected a state index"),
        (damaged(r#"["var",0]"#, r#"["var",9]"#), "specs[0].predicates[0].expr", "state component 9 does not exist"),
        (damaged(r#"["var",0]"#, r#"["pow",0]"#), "specs[0].predicates[0].expr", "unknown expression tag `pow`"),
        (damaged(r#""accepting":["#, r#""accepting":[99999,"#), "specs[0].automaton.accepting[0]", "does not exist"),
        (
            damaged(r#"{"accepting":false,"id":1}"#, r#"{"accepting":false,"id":7}"#),
            "specs[0].automaton.states[1].id",
            "ids are the indices",
        ),
        (
            damaged(r#"{"accepting":false,"id":0}"#, r#"{"accepting":true,"id":0}"#),
            "specs[0].automaton.states[0].accepting",
            "disagrees with `accepting`",
        ),
        (damaged(r#"["var",0]"#, r#"["add",["var",0]]"#), "specs[0].predicates[0].expr", "`add` needs 2 operand(s)"),
        (damaged(r#""from":0,"#, ""), "specs[0].automaton.transitions[0]", "missing field `from`"),
        // Issue 36: what the file says must be what it is read as.
        (
            damaged(r#"["var",0]"#, r#"["sub",["var",0],["const",1],["const",2]]"#),
            "specs[0].predicates[0].expr",
            "`sub` takes 2 operand(s); the expression has more",
        ),
        (damaged(r#"["var",0]"#, r#"["var",0,1]"#), "specs[0].predicates[0].expr", "`var` takes 1 operand(s)"),
        (
            damaged(r#""transitions":["#, r#""transitions":[{"from":0,"guard":[[]],"to":1},"#),
            "specs[0].automaton.transitions[1]",
            "state 0 has two transitions some letter satisfies",
        ),
        (
            damaged(r#""primes":[[-2,6,7,9],[1,6,7,8],[6,7,8,9]]"#, r#""primes":[[-2,6,7,9],[6,7,8]]"#),
            "specs[0].automaton.transitions[1]",
            "primes[1] holds on a letter of the alphabet the guard does not",
        ),
        (
            damaged(r#""primes":[[-2,6,7,9],[1,6,7,8],[6,7,8,9]]"#, r#""primes":[[-2,6,7,9]]"#),
            "specs[0].automaton.transitions[1]",
            "the primes do not cover the guard",
        ),
    ];
    for (text, path, says) in cases {
        let e = from_json(&text).unwrap_err();
        assert!(e.path().starts_with(path) && e.to_string().contains(says), "{path} / {says}: got {e}");
    }
    let j = phi1_json();
    let truncated = &j[..j.len() / 2];
    let e = from_json(truncated).unwrap_err();
    assert!(e.is_not_json() && e.message().starts_with("not valid JSON"), "{e}");
    assert!(from_json(&damaged("specc-compiled/1", "specc-compiled/9")).unwrap_err().is_unsupported_format());
    assert!(from_json("").is_err());
    assert!(from_json("[1, 2]").is_err());
}

/// Compiles `source`, writes it as `compile -o x.json` does, reads it back, and checks
/// that the predicates, the automaton and the weight of `trace` are the same.
fn round_trips(source: &str, check: &CheckOptions, trace: &[f64]) {
    let specs = specc::compile_str(source, check, &CompileOptions::default()).expect("the source compiles");
    let loaded = from_json(&to_json_text(&specs)).unwrap_or_else(|e| panic!("specc's own output loads: {e}"));
    assert_eq!(loaded.len(), specs.len());
    for (original, loaded) in specs.iter().zip(&loaded) {
        assert_eq!((&loaded.name, &loaded.state), (&original.name, &original.state));
        assert_eq!(loaded.predicates, original.predicates);
        assert_eq!(loaded.automaton.transitions(), original.automaton.transitions());
        let w = |spec| {
            let op = MatrixOperator::new(spec, SoftMaxPlus { tau: 0.1 }, 0.0);
            op.weight(&op.initial_weights(), trace, &mut op.workspace())
        };
        let (a, b) = (w(original), w(loaded));
        assert!(a == b || (a.is_nan() && b.is_nan()), "weights differ: {a} and {b}");
    }
}

/// Arithmetic over state components x and y, as the spec language writes it.
fn arith() -> impl Strategy<Value = String> {
    let leaf =
        prop_oneof![Just("x".to_string()), Just("y".to_string()), (-3.0f64..3.0).prop_map(|c| format!("{c:.3}"))];
    leaf.prop_recursive(5, 24, 3, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} + {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} - {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} * {b})")),
            inner.clone().prop_map(|a| format!("-({a})")),
            inner.clone().prop_map(|a| format!("abs({a})")),
            inner.clone().prop_map(|a| format!("sin({a})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("min({a}, {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("max({a}, {b})")),
            (inner.clone(), inner).prop_map(|(a, b)| format!("dist(({a}, {b}), (0.5, -0.5))")),
        ]
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn random_specs_round_trip(p in arith(), q in arith(), f in formula(2, 4), xs in proptest::collection::vec(-2.0f64..2.0, 2..24)) {
        let body = render(&f, &["p", "q"]);
        let source = format!("state x, y\npred p = {p} > 0\npred q = {q} <= 0.5\nspec s = {body}\n");
        let trace: Vec<f64> = xs[..xs.len() / 2 * 2].to_vec();
        round_trips(&source, &CheckOptions::default(), &trace);
    }
}

#[test]
fn deep_expressions_round_trip() {
    let trace = [0.9, 1.1, 0.5];
    // One product of 122 factors: 121 levels of `mul`.
    let product = vec!["x"; 122].join(" * ");
    round_trips(&format!("state x\nspec s = F x > {product}\n"), &CheckOptions::default(), &trace);
    // A chain of defs nests as deep as it is long.
    let chain = |n: usize| {
        let defs: String = (1..n).map(|i| format!("def d{i} = d{} + 0.001\n", i - 1)).collect();
        format!("state x\ndef d0 = x\n{defs}spec s = F d{} > 1\n", n - 1)
    };
    round_trips(&chain(300), &CheckOptions::default(), &trace);
    // 20 000 levels, past the default --max-depth, on a stack the size of a main
    // thread's: what compile writes there must load there.
    let deep = chain(20_000);
    let check = CheckOptions { max_depth: u64::MAX, ..CheckOptions::default() };
    std::thread::Builder::new()
        .stack_size(8 << 20)
        .spawn(move || round_trips(&deep, &check, &trace))
        .expect("a thread starts")
        .join()
        .expect("the deep round trip passes");
}

/// A chain of defs that each use the one before twice: 2^64 nodes as a tree, 64 as the
/// DAG the checker builds, which the file keeps in its `shared` list.
fn doubling_chain(lines: usize) -> String {
    let defs: String = (1..lines).map(|i| format!("def d{i} = d{} + d{}\n", i - 1, i - 1)).collect();
    format!("state x, y\ndef d0 = x - 0.5 * y\n{defs}spec s = F d{} > 1 & G y < 3\n", lines - 1)
}

#[test]
fn shared_expressions_are_written_once_and_load_back_shared() {
    let source = doubling_chain(64);
    let specs = specc::compile_str(&source, &CheckOptions::default(), &CompileOptions::default()).unwrap();
    let text = to_json_text(&specs);
    assert!(text.contains("\"specc-compiled/2\"") && text.contains("\"shared\""), "{text}");
    assert!(text.len() < 20_000, "{} bytes", text.len());
    round_trips(&source, &CheckOptions::default(), &[1.0, 0.5, -1.0, 2.0]);
    let loaded = from_json(&text).unwrap().remove(0);
    // 2^63 (x - 0.5 y) - 1 at (1, 0.5), computed on the loaded DAG and on its tape.
    assert_eq!(loaded.predicates[0].mu.eval(&[1.0, 0.5]), 2f64.powi(63) * 0.75 - 1.0);
    let tape = specc::logic::Tape::new(&[loaded.predicates[0].mu.clone()], 2);
    assert!(tape.slots() < 200, "{} slots", tape.slots());
    // Without repeated large nodes, the file is specc-compiled/1 as before.
    assert!(phi1_json().contains("specc-compiled/1") && !phi1_json().contains("\"shared\""));
}

#[test]
fn a_ref_to_no_earlier_entry_is_an_error_with_its_place() {
    let specs = specc::compile_str(&doubling_chain(12), &CheckOptions::default(), &CompileOptions::default()).unwrap();
    let text = serde_json::to_string(&to_json(&specs)).unwrap();
    assert!(text.contains(r#"["ref",0]"#), "{text}");
    // Entry 0 names itself; a predicate names an entry past the list.
    let e = from_json(&text.replacen(r#"["ref",0]"#, r#"["ref",99]"#, 1)).unwrap_err();
    assert!(e.path().starts_with("specs[0].shared[1]") && e.message().contains("`ref` 99"), "{e}");
    let first = text.find(r#""shared":[["#).expect("the file has a shared list") + r#""shared":["#.len();
    let mut damaged = text.clone();
    damaged.replace_range(first..first, r#"["ref",0],"#);
    let e = from_json(&damaged).unwrap_err();
    assert!(e.path() == "specs[0].shared[0]" && e.message().contains("no earlier entry"), "{e}");
}

/// Two deadlines and three boxes to avoid: the counters' states repeat a few guards
/// whose Blake forms (modulo the realisable alphabet's don't-cares) are long.
const DEADLINES: &str = "state x, y
pred a = x in [0, 1] & y in [0, 1]
pred b = x in [-2, -1] & y in [0, 1]
pred o1 = x in [2, 3] & y in [0, 1]
pred o2 = x in [0, 1] & y in [2, 3]
pred o3 = x in [-3, -2] & y in [-3, -2]
spec s = F[0,20] a & F[0,10] b & G !(o1 | o2 | o3)
";

#[test]
fn repeated_blake_forms_are_written_once_and_load_back_shared() {
    let specs = specc::compile_str(DEADLINES, &CheckOptions::default(), &CompileOptions::default()).unwrap();
    let text = to_json_text(&specs);
    assert!(text.contains("\"specc-compiled/4\"") && text.contains("\"shared_primes\""), "{text}");
    round_trips(DEADLINES, &CheckOptions::default(), &[0.5, 0.5, -1.5, 0.5, 0.5, 0.5]);
    // Equal Blake forms are one list in memory after loading, as the file has them.
    let loaded = from_json(&text).unwrap().remove(0);
    let primes: Vec<_> = loaded
        .automaton
        .transitions()
        .into_iter()
        .filter_map(|(_, _, g)| match g {
            Guard::Products { primes, .. } if primes.iter().map(Vec::len).sum::<usize>() > SHARE_PRIMES_ABOVE => {
                Some(primes.clone())
            }
            _ => None,
        })
        .collect();
    let shared = primes.iter().enumerate().any(|(i, p)| primes[..i].iter().any(|q| Arc::ptr_eq(p, q)));
    assert!(shared, "no two transitions share a Blake form");
}

#[test]
fn a_primes_index_past_the_shared_list_is_an_error_with_its_place() {
    let specs = specc::compile_str(DEADLINES, &CheckOptions::default(), &CompileOptions::default()).unwrap();
    let text = serde_json::to_string(&to_json(&specs)).unwrap();
    let at = text.find(r#""primes":0"#).expect("a transition names shared entry 0");
    let damaged = format!("{}\"primes\":99{}", &text[..at], &text[at + r#""primes":0"#.len()..]);
    let e = from_json(&damaged).unwrap_err();
    assert!(e.path().starts_with("specs[0].automaton.transitions[") && e.path().ends_with("].primes"), "{e}");
    assert!(e.message().contains("entry 99 of `shared_primes`"), "{e}");
    let e = from_json(&text.replacen(r#""primes":0"#, r#""primes":"zero""#, 1)).unwrap_err();
    assert!(e.message().contains("index of an entry of `shared_primes`"), "{e}");
}

/// A random DAG of defs over x and y: each def combines the one before with an
/// earlier one, so uses repeat and the trees grow much faster than the file.
fn def_dag() -> impl Strategy<Value = String> {
    proptest::collection::vec((0usize..1000, 0usize..5, -2.0f64..2.0), 1..40).prop_map(|steps| {
        let mut text = String::from("def d0 = 0.7 * x - y\n");
        for (i, (earlier, op, c)) in steps.iter().enumerate() {
            let (a, b) = (format!("d{i}"), format!("d{}", earlier % (i + 1)));
            let body = match op {
                0 => format!("{a} + {b}"),
                1 => format!("{a} - {c:.3} * {b}"),
                2 => format!("min({a}, {b} + {c:.3})"),
                3 => format!("max({a}, -{b})"),
                _ => format!("abs({a}) - {b}"),
            };
            text += &format!("def d{} = {body}\n", i + 1);
        }
        format!("{text}pred p = d{} > 0\npred q = d{} <= 1\n", steps.len(), steps.len() / 2)
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn random_def_dags_round_trip(defs in def_dag(), f in formula(2, 3), xs in proptest::collection::vec(-2.0f64..2.0, 2..16)) {
        let body = render(&f, &["p", "q"]);
        let source = format!("state x, y\n{defs}spec s = {body}\n");
        let trace: Vec<f64> = xs[..xs.len() / 2 * 2].to_vec();
        round_trips(&source, &CheckOptions::default(), &trace);
    }
}

#[test]
fn nesting_past_the_limit_is_an_error_not_a_crash() {
    let depth = specc::automaton::export::MAX_JSON_DEPTH + 1;
    let text = "[".repeat(depth) + &"]".repeat(depth);
    let e = from_json(&text).unwrap_err();
    assert!(e.is_too_deep() && e.message().contains("levels deep"), "{e}");
    // Brackets inside strings are not nesting.
    let quoted = format!("{{\"format\": \"{}\"}}", "[".repeat(depth));
    assert!(!from_json(&quoted).unwrap_err().is_too_deep());
}
