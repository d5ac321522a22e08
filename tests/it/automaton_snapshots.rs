//! insta snapshots of generated automata (the `--emit text` listing, and the DOT of
//! the examples): every example
//! under both alphabets, a patrol between two disjoint boxes, and a gallery of
//! specification patterns (Dwyer et al.'s response, precedence and absence, bounded
//! response, nested bounded windows, the next operators).

use specc::automaton::{export, Alphabet, CompileOptions};
use specc::logic::CheckOptions;

fn listing_over(source: &str, alphabet: Alphabet) -> String {
    let options = CompileOptions { alphabet, ..CompileOptions::default() };
    let specs =
        specc::compile_str(source, &CheckOptions::default(), &options).unwrap_or_else(|e| panic!("{source}: {e}"));
    specs.iter().map(export::to_text).collect::<Vec<_>>().join("\n")
}

fn listing(source: &str) -> String {
    listing_over(source, Alphabet::Realisable)
}

/// The paper's scenes as the paper builds them (independent propositions) and as
/// specc does by default.
#[test]
fn examples() {
    for name in ["phi1", "phi2", "acc"] {
        let path = format!("{}/examples/{name}.spec", env!("CARGO_MANIFEST_DIR"));
        let source = std::fs::read_to_string(&path).unwrap();
        insta::assert_snapshot!(format!("example_{name}"), listing_over(&source, Alphabet::Independent));
        insta::assert_snapshot!(format!("example_{name}_realisable"), listing(&source));
    }
}

/// The examples' DOT: guards read by name, one product per line, and a legend.
#[test]
fn examples_dot() {
    for name in ["phi1", "phi2", "acc"] {
        let path = format!("{}/examples/{name}.spec", env!("CARGO_MANIFEST_DIR"));
        let source = std::fs::read_to_string(&path).unwrap();
        let specs = specc::compile_str(&source, &CheckOptions::default(), &CompileOptions::default()).unwrap();
        let dot = export::to_dot(&specs[0]);
        assert!(
            !dot.contains("label=\"p") && !dot.contains("!p") && dot.contains("legend"),
            "{name}: guards by name, with a legend"
        );
        insta::assert_snapshot!(format!("dot_{name}"), dot);
    }
}

/// Over the independent alphabet the automaton keeps `a & b` for two disjoint boxes;
/// over the realisable one every guard is a region or its complement.
#[test]
fn patrol_between_two_boxes() {
    let source = "state x, y\n\
                  pred a = x in [0.8, 1.2] & y in [0.8, 1.2]\n\
                  pred b = x in [-1.2, -0.8] & y in [0.8, 1.2]\n\
                  spec patrol = F (a & F (b & F (a & F b)))\n";
    insta::assert_snapshot!("patrol_independent", listing_over(source, Alphabet::Independent));
    insta::assert_snapshot!("patrol_realisable", listing(source));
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
