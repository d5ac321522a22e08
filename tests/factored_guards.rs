//! Factored guards (docs/semantics.md, "Factored guards"): a guard kept as an and/or
//! tree weighs, in every semiring, what its full expansion weighs, with the same
//! gradient; verdicts over the realisable alphabet agree with the monitor's; the
//! compiled JSON carries the tree and reads back the same.

use proptest::prelude::*;
use specc::automaton::{export, Alphabet, CompileOptions, CompiledSpec, Guard};
use specc::logic::CheckOptions;
use specc::operator::MatrixOperator;
use specc::semiring::{Boolean, MaxMin, MaxPlus, Semiring, SoftMaxPlus};

/// Two targets and `n` box obstacles at seeded places in [-2, 2]^2.
fn clutter(n: usize, seed: u64) -> String {
    let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    let mut next = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut boxed = || {
        let (cx, cy) = (-1.8 + 3.6 * next(), -1.8 + 3.6 * next());
        let (hx, hy) = (0.1 + 0.3 * next(), 0.1 + 0.3 * next());
        format!("x in [{:.3}, {:.3}] & y in [{:.3}, {:.3}]", cx - hx, cx + hx, cy - hy, cy + hy)
    };
    let mut src = String::from("state x, y\n");
    src.push_str(&format!("pred r1 = {}\npred r2 = {}\n", boxed(), boxed()));
    for i in 0..n {
        src.push_str(&format!("pred o{i} = {}\n", boxed()));
    }
    let obstacles: Vec<String> = (0..n).map(|i| format!("o{i}")).collect();
    src.push_str(&format!("spec s = F (r1 & F r2) & G !({})\n", obstacles.join(" | ")));
    src
}

fn compile(src: &str, alphabet: Alphabet, max_primes: usize) -> CompiledSpec {
    let options = CompileOptions { alphabet, max_primes, ..CompileOptions::default() };
    specc::compile_str(src, &CheckOptions::default(), &options).expect("the clutter spec compiles").remove(0)
}

fn factored_guards(spec: &CompiledSpec) -> usize {
    spec.automaton.transitions().iter().filter(|(_, _, g)| matches!(g, Guard::Factored(_))).count()
}

/// Weight and gradient of `xs` under both specs, which must agree to rounding.
fn same_weight<S: Semiring + Copy>(
    listed: &CompiledSpec,
    factored: &CompiledSpec,
    s: S,
    margin: f64,
    xs: &[f64],
) -> Result<(), TestCaseError> {
    let run = |spec: &CompiledSpec| {
        let op = MatrixOperator::new(spec, s, margin);
        let mut ws = op.workspace();
        let mut grad = vec![0.0; xs.len()];
        let w = op.weight_gradient(&op.initial_weights(), xs, &mut ws, &mut grad);
        (w, grad)
    };
    let ((w1, g1), (w2, g2)) = (run(listed), run(factored));
    let close = |a: f64, b: f64| a == b || (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()));
    prop_assert!(close(w1, w2), "weights {} (expanded) and {} (factored)", w1, w2);
    for (i, (a, b)) in g1.iter().zip(&g2).enumerate() {
        prop_assert!(close(*a, *b), "gradient {}: {} (expanded) and {} (factored)", i, a, b);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Over independent propositions the Blake form of "outside n boxes" is its full
    /// expansion: the factored tree must weigh the same in every semiring.
    #[test]
    fn a_factored_guard_weighs_its_expansion_in_every_semiring(
        n in 1usize..=4,
        seed in any::<u64>(),
        xs in prop::collection::vec(-2.0f64..2.0, 2..=24),
        margin in prop_oneof![Just(0.0), 0.0f64..0.2],
        tau in 0.01f64..1.0,
    ) {
        let src = clutter(n, seed);
        let listed = compile(&src, Alphabet::Independent, specc::automaton::FACTOR_PAST_PRIMES);
        let factored = compile(&src, Alphabet::Independent, 1);
        prop_assert_eq!(factored_guards(&listed), 0);
        prop_assert!(factored_guards(&factored) > 0);
        let xs = &xs[..xs.len() / 2 * 2];
        same_weight(&listed, &factored, MaxPlus, margin, xs)?;
        same_weight(&listed, &factored, MaxMin, margin, xs)?;
        same_weight(&listed, &factored, Boolean, margin, xs)?;
        same_weight(&listed, &factored, SoftMaxPlus { tau }, margin, xs)?;
    }

    /// Over the realisable alphabet the factored automaton accepts exactly what the
    /// monitor's robustness says, and what the listed automaton accepts.
    #[test]
    fn factored_verdicts_agree_with_the_monitor(
        n in 2usize..=6,
        seed in any::<u64>(),
        xs in prop::collection::vec(-2.0f64..2.0, 2..=40),
    ) {
        let src = clutter(n, seed);
        let listed = compile(&src, Alphabet::Realisable, specc::automaton::FACTOR_PAST_PRIMES);
        let factored = compile(&src, Alphabet::Realisable, 1);
        // Over the realisable letters two boxes may leave every guard a single
        // product: such a case says nothing of factored guards.
        prop_assume!(factored_guards(&factored) > 0);
        let xs = &xs[..xs.len() / 2 * 2];
        let letters: Vec<Vec<bool>> =
            xs.chunks(2).map(|x| factored.predicates.iter().map(|p| p.mu.eval(x) >= 0.0).collect()).collect();
        let on_boundary = xs.chunks(2).any(|x| factored.predicates.iter().any(|p| p.mu.eval(x) == 0.0));
        prop_assume!(!on_boundary);
        let verdict = factored.automaton.accepts(&letters);
        prop_assert_eq!(verdict, listed.automaton.accepts(&letters));
        let program = specc::check_str(&src, &CheckOptions::default()).expect("the clutter spec checks");
        let mu: Vec<Vec<f64>> =
            factored.predicates.iter().map(|p| xs.chunks(2).map(|x| p.mu.eval(x)).collect()).collect();
        let rho = specc::monitor::robustness(&program.specs[0].nnf(), &mu, xs.len() / 2)[0];
        prop_assert_eq!(verdict, rho > 0.0, "robustness {}", rho);
        // Max-plus at margin 0: weight 0 exactly on accepted traces.
        let op = MatrixOperator::new(&factored, MaxPlus, 0.0);
        let w = op.weight(&op.initial_weights(), xs, &mut op.workspace());
        prop_assert_eq!(w == 0.0, verdict, "weight {}", w);
    }
}

#[test]
fn outside_many_boxes_is_a_product_of_sums_in_linear_size() {
    for n in [8, 30, 100] {
        let spec = compile(&clutter(n, 7), Alphabet::Realisable, specc::automaton::FACTOR_PAST_PRIMES);
        let largest = spec.automaton.transitions().iter().map(|(_, _, g)| g.size()).max().unwrap_or(0);
        assert!(factored_guards(&spec) > 0, "n = {n}: nothing factored");
        // Each box is four literals once; the target regions add theirs.
        assert!(largest <= 4 * n + 8, "n = {n}: a guard of {largest} literals");
    }
}

#[test]
fn a_factored_guard_survives_the_json_round_trip() {
    let spec = compile(&clutter(10, 3), Alphabet::Realisable, specc::automaton::FACTOR_PAST_PRIMES);
    assert!(factored_guards(&spec) > 0);
    let text = export::to_json_text(std::slice::from_ref(&spec));
    assert!(text.contains("\"format\": \"specc-compiled/3\""), "{}", &text[..200]);
    let back = export::from_json(&text).expect("the file reads back").remove(0);
    assert_eq!(spec.automaton.transitions(), back.automaton.transitions());
    assert_eq!(export::to_json_text(&[back]), text);
}

#[test]
fn a_damaged_tree_names_its_place() {
    let spec = compile(&clutter(10, 3), Alphabet::Realisable, specc::automaton::FACTOR_PAST_PRIMES);
    let text = export::to_json_text(std::slice::from_ref(&spec));
    let k = spec.predicates.len();
    let mut doc: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
    let transitions = doc["specs"][0]["automaton"]["transitions"].as_array_mut().expect("transitions");
    let at = transitions.iter().position(|t| t["guard"].is_object()).expect("a factored guard");
    // A literal past the predicates, as the first operand of the tree.
    let mut bad = doc.clone();
    bad["specs"][0]["automaton"]["transitions"][at]["guard"]["and"]
        .as_array_mut()
        .expect("an and")
        .insert(0, (k + 5).into());
    let e = export::from_json(&bad.to_string()).unwrap_err().to_string();
    assert!(e.contains(&format!("transitions[{at}].guard.and[0]")) && e.contains(&format!("p{}", k + 5)), "{e}");
    // A junction named otherwise.
    let tree = doc["specs"][0]["automaton"]["transitions"][at]["guard"]["and"].take();
    doc["specs"][0]["automaton"]["transitions"][at]["guard"] = serde_json::json!({ "nand": tree });
    let damaged = doc.to_string();
    let e = export::from_json(&damaged).unwrap_err().to_string();
    assert!(e.contains("nand"), "{e}");
}
