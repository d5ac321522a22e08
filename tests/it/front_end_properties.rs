//! Property tests of the front end: printing a parsed file and parsing it again gives
//! the same tree; random bytes and random token soups never panic, overflow the stack
//! or hang the parser and checker; files large enough to be parsed in pieces keep
//! their spans and report errors where they are.

use crate::common;

use common::formulas::{formula, render};
use proptest::prelude::*;
use specc::logic::{check, CheckError, CheckOptions};
use specc::syntax::{parse, print_file, Limits};

/// The Debug form of a tree with every `Span { .. }` blanked, for comparing trees
/// that came from different texts.
fn shape(file: &specc::syntax::ast::File) -> String {
    let debug = format!("{file:?}");
    let mut out = String::with_capacity(debug.len());
    let mut rest = debug.as_str();
    while let Some(i) = rest.find("Span {") {
        out.push_str(&rest[..i]);
        let close = rest[i..].find('}').expect("a span closes") + i + 1;
        out.push_str("Span");
        rest = &rest[close..];
    }
    out.push_str(rest);
    out
}

fn expr() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        Just("x".to_string()),
        Just("y".to_string()),
        Just("k".to_string()),
        (0u32..100).prop_map(|n| n.to_string()),
        (0.0f64..10.0).prop_map(|v| format!("{v}")),
    ];
    leaf.prop_recursive(3, 12, 2, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone(), prop::sample::select(vec!["+", "-", "*", "/"]))
                .prop_map(|(a, b, op)| format!("{a} {op} {b}")),
            inner.clone().prop_map(|a| format!("-{a}")),
            inner.clone().prop_map(|a| format!("({a})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("max({a}, {b})")),
            inner.clone().prop_map(|a| format!("abs({a})")),
            (inner.clone(), inner).prop_map(|(a, b)| format!("dist((x, {a}), (y, {b}))")),
        ]
    })
}

fn comparison() -> impl Strategy<Value = String> {
    (expr(), expr(), prop::sample::select(vec![">=", ">", "<=", "<"])).prop_map(|(a, b, op)| format!("{a} {op} {b}"))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn print_then_parse_gives_the_same_tree(f in formula(3, 4), cmp in comparison(), lo in comparison()) {
        // Atoms: a named pred, a spec name, and comparisons written inline.
        let body = render(&f, &["p", &format!("({cmp})"), "q"]);
        let src = format!("state x, y\nparam k = 2\npred p = {lo}\nspec q = F p\nspec s = {body}\n");
        let first = parse(&src, Limits::default()).map_err(|d| TestCaseError::fail(format!("{src}: {}", d[0].message)))?;
        let printed = print_file(&first);
        let second = parse(&printed, Limits::default()).map_err(|d| TestCaseError::fail(format!("{printed}: {}", d[0].message)))?;
        prop_assert_eq!(shape(&first), shape(&second), "{}\n--- printed ---\n{}", src, printed);
        prop_assert_eq!(print_file(&second), printed.clone());
        // And the printed text means the same: it checks to the same formulas.
        let (a, b) = (check(&first, &src, &CheckOptions::default()), check(&second, &printed, &CheckOptions::default()));
        prop_assert!(a.is_ok() && b.is_ok());
        let (a, b) = (a.unwrap(), b.unwrap());
        for (sa, sb) in a.specs.iter().zip(&b.specs) {
            prop_assert_eq!(&sa.formula, &sb.formula);
            prop_assert_eq!(&sa.predicates.iter().map(|p| &p.mu).collect::<Vec<_>>(), &sb.predicates.iter().map(|p| &p.mu).collect::<Vec<_>>());
        }
    }

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        if let Ok(file) = parse(&text, Limits::default()) {
            let _ = check(&file, &text, &CheckOptions::default());
        }
    }

    #[test]
    fn token_soups_never_panic(tokens in prop::collection::vec(prop::sample::select(vec![
        "state", "param", "def", "pred", "spec", "x", "y", "a", "=", "(", ")", "[", "]", ",", ":", ";", "F", "G", "G!", "X", "WX", "U", "R",
        "W", "M", "!", "&", "|", "->", "<->", ">=", "<", "==", "in", "inf", "1", "2.5", "-", "+", "*", "/", "dist", "abs", "min", "true",
        "always!", "until", "/*", "*/", "//", "\n", "1e999",
    ]), 0..60)) {
        let text = tokens.join(" ");
        if let Ok(file) = parse(&text, Limits::default()) {
            if let Ok(program) = check(&file, &text, &CheckOptions::default()) {
                let options = specc::automaton::CompileOptions { max_states: 2000, ..Default::default() };
                let _ = specc::automaton::compile_program(&program, &options);
            }
        }
    }
}

#[test]
fn every_conformance_formula_parses() {
    for case in common::records("ltlf_dfa.jsonl") {
        let src = common::ltlf_source(case["specc"].as_str().unwrap());
        specc::check_str(&src, &CheckOptions::default()).unwrap_or_else(|e| panic!("{src}: {e}"));
    }
    for case in common::records("stl_robustness.jsonl") {
        let src = format!("state x, y\nspec s = {}\n", case["formula"].as_str().unwrap());
        specc::check_str(&src, &CheckOptions::default()).unwrap_or_else(|e| panic!("{src}: {e}"));
    }
}

#[test]
fn hostile_inputs_fail_cleanly() {
    let deep = format!("state x\nspec s = {}x > 0{}\n", "(".repeat(100_000), ")".repeat(100_000));
    assert!(parse(&deep, Limits::default()).is_err());
    let prefix_chain = format!("state x\nspec s = {}x > 0\n", "! ".repeat(100_000));
    assert!(parse(&prefix_chain, Limits::default()).is_err());
    // Chains of binary operators build deep spines too (to the right for `->`, to the
    // left for `+`); refused for their depth, they must still be freed without recursion.
    let implications = format!("state x\nspec s = {}x > 0\n", "x > 0 -> ".repeat(200_000));
    assert!(parse(&implications, Limits::default()).is_err());
    let sum = format!("state x\nspec s = x{} > 0\n", " + x".repeat(200_000));
    assert!(parse(&sum, Limits::default()).is_err());
    let long_line = format!("state x\nspec s = {}x > 0\n", "x > 0 & ".repeat(1_250_000));
    let parsed = parse(&long_line, Limits::default());
    assert!(parsed.is_ok(), "a 10 MB conjunction is legal and parses");
    let garbage: String = (0..10_000_000u32).map(|i| char::from(b'!' + (i % 90) as u8)).collect();
    assert!(parse(&garbage, Limits::default()).is_err());
}

#[test]
fn fuzzer_findings_stay_fixed() {
    // A word after a multi-byte character at a syntax error sliced a string inside
    // a character (cargo fuzz, parse_check, first minutes).
    let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/fuzz-crash-1.bin")).unwrap();
    let text = String::from_utf8_lossy(&bytes);
    assert!(parse(&text, Limits::default()).is_err());
    assert!(parse("state x\nspec s = é(x)\n", Limits::default()).is_err());
}

/// The lines of a file large enough to be parsed in pieces (64 KiB and more).
fn large_file() -> Vec<String> {
    let mut lines = vec!["state x, y".to_string(), "param r = 0.4".to_string()];
    for i in 0..3000 {
        lines.push(format!("pred p{i} = x in [0, {i}] & y < r // item {i}"));
        lines.push(format!("spec s{i} = F[0, 5] (p{i} U !p{i})"));
    }
    lines
}

/// Where line k starts in the lines joined by newlines.
fn offset_of_line(lines: &[String], k: usize) -> usize {
    lines[..k].iter().map(|l| l.len() + 1).sum()
}

#[test]
fn large_files_keep_every_span() {
    let lines = large_file();
    let source = lines.join("\n") + "\n";
    assert!(source.len() > 128 << 10, "large enough to be cut");
    let file = parse(&source, Limits::default()).expect("the large file parses");
    assert_eq!(file.items.len(), lines.len(), "one item a line");
    for item in &file.items {
        let text = &source[item.span().range()];
        assert!(
            ["state", "param", "pred", "spec"].iter().any(|k| text.starts_with(k)),
            "an item's span starts at its keyword: {text:?}"
        );
        if let specc::syntax::ast::Item::Pred { name, .. } | specc::syntax::ast::Item::Spec { name, .. } = item {
            assert_eq!(&source[name.span.range()], name.text, "a name's span holds the name");
        }
    }
}

#[test]
fn large_files_report_errors_where_they_are() {
    let lines = large_file();
    // Early, around the middle (where the file is cut), and late.
    for k in [5, lines.len() / 2 - 1, lines.len() / 2, lines.len() / 2 + 1, lines.len() - 2] {
        let mut broken = lines.clone();
        broken[k] = broken[k].replacen(" & ", " & & ", 1).replacen(" U ", " U U ", 1);
        let source = broken.join("\n") + "\n";
        let small = format!("{}\n{}\n", lines[0], broken[k]);
        let big_error = parse(&source, Limits::default()).expect_err("a broken line");
        let small_error = parse(&small, Limits::default()).expect_err("the same line alone");
        let (big, small_d) = (&big_error[0], &small_error[0]);
        assert_eq!((big.code, &big.message), (small_d.code, &small_d.message), "line {k}");
        let shift = offset_of_line(&broken, k) - (lines[0].len() + 1);
        assert_eq!(big.primary.span.start as usize, small_d.primary.span.start as usize + shift, "line {k}");
    }
}

/// `check_str` of a large file, which checks the first piece while the rest parses,
/// against `check` of the whole parsed file: programs alike, or the same errors.
fn checked_both_ways(source: &str, options: &CheckOptions) -> (Result<String, CheckError>, Result<String, CheckError>) {
    let whole =
        check(&parse(source, Limits::default()).expect("the file parses"), source, options).map(|p| format!("{p:?}"));
    let pieces = match specc::check_str(source, options) {
        Ok(p) => Ok(format!("{p:?}")),
        Err(e) => Err(e.check_error().cloned().unwrap_or_else(|| panic!("not a check error: {e}"))),
    };
    (pieces, whole)
}

#[test]
fn large_files_check_in_pieces_as_in_one() {
    let lines = large_file();
    let source = lines.join("\n") + "\n";
    let (pieces, whole) = checked_both_ways(&source, &CheckOptions::default());
    assert!(pieces.is_ok());
    assert_eq!(pieces, whole);

    // Names used before a definition that lies in the other piece, in their own
    // definition, unknown with a suggestion, in both pieces; then an unknown --param.
    let mut broken = lines.clone();
    let last = lines.len() - 1;
    broken[5] = "spec early = F p2999 & G nowhere".to_string();
    broken[last - 4] = "pred late = x > 0 & late".to_string();
    broken[last - 2] = "spec later = F p2998 & F q2999 & F tail".to_string();
    broken.push("pred tail = y > 0".to_string());
    let source = broken.join("\n") + "\n";
    let (pieces, whole) = checked_both_ways(&source, &CheckOptions::default());
    let Some(diagnostics) = pieces.as_ref().err().map(CheckError::diagnostics).filter(|d| !d.is_empty()) else {
        panic!("errors expected: {pieces:?}")
    };
    let codes: Vec<&str> = diagnostics.iter().map(|d| d.code).collect();
    assert_eq!(codes, ["E0104", "E0105", "E0103", "E0105", "E0104"], "{diagnostics:#?}");
    assert_eq!(pieces, whole);
    let options = CheckOptions { params: vec![("R".to_string(), 1.0)], ..CheckOptions::default() };
    let (pieces, whole) = checked_both_ways(&source, &options);
    assert!(matches!(&pieces, Err(e) if e.unknown_param_name().is_some() && e.suggestion() == Some("r")), "{pieces:?}");
    assert_eq!(pieces, whole);
}
