//! The gallery of bad inputs: each renders its diagnostics exactly as `specc check`
//! prints them, kept as an insta snapshot (tests/snapshots/diagnostics__*.snap).

use specc::logic::{check, CheckOptions};
use specc::syntax::{parse, Limits};

fn render(name: &str, source: &str) -> String {
    let file_name = format!("gallery/{name}.spec");
    let diagnostics = match parse(source, Limits::default()) {
        Err(d) => d,
        Ok(file) => match check(&file, source, &CheckOptions::default()) {
            Err(e) if !e.diagnostics().is_empty() => e.diagnostics().to_vec(),
            Err(other) => panic!("{name}: unexpected {other}"),
            Ok(_) => panic!("{name}: expected an error"),
        },
    };
    assert!(!diagnostics.is_empty());
    specc::syntax::render(&file_name, source, &diagnostics)
}

const GALLERY: &[(&str, &str)] = &[
    ("missing_state", "pred a = x >= 1\n"),
    ("repeated_state", "state x, y\nstate z\n"),
    ("unknown_name_typo", "state x, y\npred green = x > 0\nspec s = F gren\n"),
    ("used_before_definition", "state x\nspec s = F red\npred red = x > 1\n"),
    ("self_reference", "state x\npred a = a & x > 0\n"),
    ("redefinition", "state x\npred a = x > 0\nspec a = F a\n"),
    ("reserved_word_as_name", "state x\npred F = x > 0\n"),
    ("reserved_word_in_state", "state x, in\n"),
    ("equality_refused", "state x\nspec s = F x == 1\n"),
    ("inequality_refused", "state x\nspec s = G x != 0\n"),
    ("temporal_in_pred", "state x\npred p = F x > 0\n"),
    ("formula_in_def", "state x\ndef d = x > 0\n"),
    ("spec_in_pred", "state x\nspec s = F x > 0\npred p = s & x < 1\n"),
    ("window_reversed", "state x\nspec s = F[5,2] x > 0\n"),
    ("negative_bound", "state x\nspec s = F[-1,2] x > 0\n"),
    ("non_integer_bound", "state x\nspec s = G[0,2.5] x > 0\n"),
    ("colon_bounds", "state x\nspec s = F[0:3] x > 0\n"),
    ("inf_in_strong_always", "state x\nspec s = F G![0,inf] x > 0\n"),
    ("inf_as_lower_bound", "state x\nspec s = F[inf,inf] x > 0\n"),
    ("param_bound_not_integer", "state x\nparam k = 2.5\nspec s = F[0,k] x > 0\n"),
    ("bound_names_a_state_component", "state x\nspec s = F[0,x] x > 0\n"),
    ("inf_in_next", "state x\nspec s = X[inf] x > 0\n"),
    ("unknown_function", "state x\npred p = foo(x) > 0\n"),
    ("wrong_arity", "state x, y\npred p = abs(x, y) > 0\n"),
    ("min_needs_two", "state x\npred p = min(x) > 0\n"),
    ("dist_dimension_mismatch", "state x, y\npred p = dist((x, y), (0, 0, 1)) < 1\n"),
    ("tuple_outside_dist", "state x, y\npred p = (x, y) > 0\n"),
    ("formula_where_number", "state x\npred p = (x > 0) + 1 > 2\n"),
    ("number_where_formula", "state x\nspec s = F (x + 1)\n"),
    ("state_where_formula", "state x, y\nspec s = G x\n"),
    ("bounds_on_weak_until", "state x\npred a = x > 0\npred b = x < 1\nspec s = a W[0,3] b\n"),
    ("empty_interval", "state x\npred p = x in [1, 0]\n"),
    ("missing_operand", "state x\nspec s = F (x >= 1 &\n"),
    ("unclosed_parenthesis", "state x\nspec s = F (x >= 1\nspec t = G x < 2\n"),
    ("stray_character", "state x\nspec s = F x >= 1 $ 2\n"),
    ("chained_comparison", "state x\nspec s = G 0 < x < 1\n"),
    ("prefix_inside_arithmetic", "state x\nspec s = x > F x\n"),
    ("arithmetic_after_in", "state x\nspec s = G x in [0, 1] + 1\n"),
    ("single_equals", "state x\nspec s = F x = 1\n"),
    ("missing_item_equals", "state x\npred a x > 0\n"),
    ("misspelled_item_keyword", "state x\npreed a = x > 0\n"),
    ("number_too_large", "state x\npred p = x > 1e999\n"),
    ("pred_used_as_number", "state x\npred red = x > 0\ndef d = red + 1\n"),
    ("several_errors_at_once", "state x, y\npred a = x >= 1\nspec s = F[3,1] a & G b & y == 2\nspec s = F a\n"),
    ("deep_nesting", ""),
];

#[test]
fn every_bad_input_renders_a_diagnostic() {
    for (name, source) in GALLERY {
        let source = if *name == "deep_nesting" {
            format!("state x\nspec s = {}x > 0{}\n", "(".repeat(300), ")".repeat(300))
        } else {
            source.to_string()
        };
        let rendered = render(name, &source);
        assert!(
            rendered.contains(&format!("gallery/{name}.spec:")),
            "{name}: the location reads FILE:LINE:COLUMN:\n{rendered}"
        );
        insta::assert_snapshot!(*name, rendered);
    }
}
