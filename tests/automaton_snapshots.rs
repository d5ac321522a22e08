//! insta snapshots of generated automata (the `--emit text` listing): every example
//! and a gallery of specification patterns (Dwyer et al.'s response, precedence and
//! absence, bounded response, nested bounded windows, the next operators).

use specc::automaton::{export, CompileOptions};
use specc::logic::CheckOptions;

fn listing(source: &str) -> String {
    let specs =
        specc::compile_str(source, &CheckOptions::default(), &CompileOptions::default()).unwrap_or_else(|e| panic!("{source}: {e}"));
    specs.iter().map(export::to_text).collect::<Vec<_>>().join("\n")
}

#[test]
fn examples() {
    for name in ["phi1", "phi2", "acc"] {
        let path = format!("{}/examples/{name}.spec", env!("CARGO_MANIFEST_DIR"));
        let source = std::fs::read_to_string(&path).unwrap();
        insta::assert_snapshot!(format!("example_{name}"), listing(&source));
    }
}

const PATTERNS: &[(&str, &str)] = &[
    ("absence", "G !a"),
    ("existence", "F a"),
    ("universality_after", "G (b -> G a)"),
    ("response", "G (a -> F b)"),
    ("response_chain", "G (a -> F (b & F c))"),
    ("precedence", "(!b) W a"),
    ("precedence_strong", "!b U a"),
    ("bounded_response", "G (a -> F[0,3] b)"),
    ("bounded_response_delayed", "G (a -> F[2,4] b)"),
    ("bounded_invariance", "G (a -> G[0,2] b)"),
    ("strong_invariance_visit", "F G![0,3] a"),
    ("weak_invariance_visit", "F G[0,3] a"),
    ("nested_windows", "F[0,4] G[0,2] a"),
    ("nested_strong_windows", "G[0,5] F[1,2] a"),
    ("bounded_until", "a U[1,3] b"),
    ("bounded_release", "a R[0,3] b"),
    ("strong_next", "X a"),
    ("weak_next", "WX a"),
    ("next_chain", "X[3] a"),
    ("last_step", "F (a & WX false)"),
    ("recurrence_like", "G (F a)"),
    ("sequence_avoid", "F (a & F (b & F c)) & G !d"),
    ("strong_release", "a M b"),
    ("iff", "G (a <-> X b)"),
    ("empty_language", "F a & G !a"),
    ("universal", "a | !a"),
];

#[test]
fn patterns() {
    let mut header = String::from("state va, vb, vc, vd\n");
    for p in ["a", "b", "c", "d"] {
        header.push_str(&format!("pred {p} = v{p} >= 0.5\n"));
    }
    for (name, formula) in PATTERNS {
        let source = format!("{header}spec p_{name} = {formula}\n");
        insta::assert_snapshot!(format!("pattern_{name}"), listing(&source), formula);
    }
}
