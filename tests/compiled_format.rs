//! The compiled JSON (docs/compiled-format.md): what is written loads back to the same
//! automaton and the same objective, and every kind of damage is a typed error.

use specc::automaton::export::{from_json, to_json};
use specc::automaton::CompileOptions;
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
        (damaged(r#""guard":[["#, r#""guard":[[77,"#), "specs[0].automaton.transitions[0].guard[0][0]", "names predicate p77"),
        (damaged(r#""initial":0"#, r#""initial":"zero""#), "specs[0].automaton.initial", "expected a state index"),
        (damaged(r#"["var",0]"#, r#"["var",9]"#), "specs[0].predicates[0].expr", "state component 9 does not exist"),
        (damaged(r#"["var",0]"#, r#"["pow",0]"#), "specs[0].predicates[0].expr", "unknown expression tag `pow`"),
        (damaged(r#""accepting":["#, r#""accepting":[99999,"#), "specs[0].automaton.accepting[0]", "does not exist"),
    ];
    for (text, path, says) in cases {
        let e = from_json(&text).unwrap_err();
        assert!(e.path.starts_with(path) && e.to_string().contains(says), "{path} / {says}: got {e}");
    }
    let j = phi1_json();
    let truncated = &j[..j.len() / 2];
    assert!(from_json(truncated).unwrap_err().message.starts_with("not valid JSON"));
    assert!(from_json("").is_err());
    assert!(from_json("[1, 2]").is_err());
}
