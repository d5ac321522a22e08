//! Factored guards (docs/compiler.md section 5): a guard kept as an and/or
//! tree weighs, in every semiring, what its full expansion weighs, with gradients equal
//! to finite differences; verdicts over the realisable alphabet agree with the monitor's; the
//! compiled JSON carries the tree and reads back the same.

use proptest::prelude::*;
use specc::automaton::{export, Alphabet, CompileOptions, CompiledSpec, Factored, Guard, Literal};
use specc::logic::CheckOptions;
use specc::operator::{dense, MatrixOperator};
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

fn close(a: f64, b: f64, tol: f64) -> bool {
    a == b || (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

/// Every product of the tree's expansion, as its operands multiply out (contradictory
/// and repeated products kept: they are terms of the expansion too).
fn expand(tree: &Factored) -> Vec<Vec<Literal>> {
    match tree {
        Factored::Literal(l) => vec![vec![*l]],
        Factored::And(parts) => parts.iter().fold(vec![Vec::new()], |acc, p| {
            let terms = expand(p);
            acc.iter().flat_map(|a| terms.iter().map(move |t| [a.clone(), t.clone()].concat())).collect()
        }),
        Factored::Or(parts) => parts.iter().flat_map(expand).collect(),
    }
}

fn literal_weight<S: Semiring>(s: &S, margin: f64, mu: &[f64], l: &Literal) -> f64 {
    let v = mu[l.var as usize];
    s.literal(if l.positive { v - margin } else { -v - margin })
}

fn tree_weight<S: Semiring>(s: &S, margin: f64, mu: &[f64], tree: &Factored) -> f64 {
    match tree {
        Factored::Literal(l) => literal_weight(s, margin, mu, l),
        Factored::And(parts) => parts.iter().fold(s.one(), |w, p| s.mul(w, tree_weight(s, margin, mu, p))),
        Factored::Or(parts) => parts.iter().fold(s.zero(), |w, p| s.add(w, tree_weight(s, margin, mu, p))),
    }
}

/// The factored spec's guards weigh their expansions at each state of `xs`; the
/// operator weighs the trace as the dense oracle does.
fn weighs_as_expanded<S: Semiring + Copy>(
    spec: &CompiledSpec,
    s: S,
    margin: f64,
    xs: &[f64],
) -> Result<f64, TestCaseError> {
    for x in xs.chunks(2) {
        let mu: Vec<f64> = spec.predicates.iter().map(|p| p.mu.eval(x)).collect();
        for (_, _, g) in spec.automaton.transitions() {
            let Guard::Factored(tree) = g else { continue };
            let expanded = expand(tree)
                .iter()
                .map(|c| c.iter().fold(s.one(), |w, l| s.mul(w, literal_weight(&s, margin, &mu, l))))
                .fold(s.zero(), |w, p| s.add(w, p));
            let as_tree = tree_weight(&s, margin, &mu, tree);
            prop_assert!(close(as_tree, expanded, 1e-9), "tree {} and expansion {}", as_tree, expanded);
        }
    }
    let op = MatrixOperator::new(spec, s, margin);
    let w = op.weight(&op.initial_weights(), xs, &mut op.workspace());
    let oracle = dense::weight(spec, s, margin, xs);
    prop_assert!(close(w, oracle, 1e-9), "operator {} and dense oracle {}", w, oracle);
    Ok(w)
}

/// The gradient of the factored spec's weight against central differences, at every
/// coordinate where the weight is smooth (both one-sided differences agree).
fn gradient_is_the_difference<S: Semiring + Copy>(
    spec: &CompiledSpec,
    s: S,
    margin: f64,
    xs: &[f64],
) -> Result<(), TestCaseError> {
    let op = MatrixOperator::new(spec, s, margin);
    let mut ws = op.workspace();
    let q0 = op.initial_weights();
    let mut grad = vec![0.0; xs.len()];
    let w = op.weight_gradient(&q0, xs, &mut ws, &mut grad);
    if !w.is_finite() {
        return Ok(());
    }
    let h = 1e-6;
    for i in 0..xs.len() {
        let mut at = xs.to_vec();
        at[i] = xs[i] + h;
        let up = op.weight(&q0, &at, &mut ws);
        at[i] = xs[i] - h;
        let down = op.weight(&q0, &at, &mut ws);
        let (right, left) = ((up - w) / h, (w - down) / h);
        if (right - left).abs() < 1e-4 {
            let central = (up - down) / (2.0 * h);
            prop_assert!(
                close(grad[i], central, 1e-4),
                "coordinate {}: gradient {} and difference {}",
                i,
                grad[i],
                central
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// A factored guard weighs its full expansion in every semiring (semantics.md: the
    /// tree as it stands equals the expansion by distributivity), the operator agrees
    /// with the dense oracle, and soft-max-plus gradients are the differences. At
    /// margin 0 in max-plus and max-min every cover weighs the same, so the factored
    /// automaton weighs what the listed one (its Blake forms) weighs.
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
        weighs_as_expanded(&factored, MaxPlus, margin, xs)?;
        weighs_as_expanded(&factored, MaxMin, margin, xs)?;
        weighs_as_expanded(&factored, Boolean, margin, xs)?;
        weighs_as_expanded(&factored, SoftMaxPlus { tau }, margin, xs)?;
        gradient_is_the_difference(&factored, SoftMaxPlus { tau }, margin, xs)?;
        gradient_is_the_difference(&factored, MaxPlus, margin, xs)?;
        for (w_listed, w_factored) in [
            (weighs_as_expanded(&listed, MaxPlus, 0.0, xs)?, weighs_as_expanded(&factored, MaxPlus, 0.0, xs)?),
            (weighs_as_expanded(&listed, MaxMin, 0.0, xs)?, weighs_as_expanded(&factored, MaxMin, 0.0, xs)?),
        ] {
            prop_assert!(close(w_listed, w_factored, 1e-9), "listed {} and factored {}", w_listed, w_factored);
        }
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

/// Five 3-D boxes: the guard of the accepting self-loop, `!o0 & ... & !o4`, has 1 707
/// primes modulo not-S, within the limit. The recursion over (guard | not-S, not-S)
/// pairs passes its question budget there (one function with many don't-cares is many
/// pairs), and the primes of `guard | not-S`, filtered, are within it: the guard is
/// listed, as it was before the pair recursion, and so are the two guards that only
/// the pairs list (factored before: their `guard | not-S` has more than 4 096 primes).
#[test]
fn a_guard_within_the_limit_is_listed_where_the_pairs_pass_their_budget() {
    let src = "state x, y, z
pred r1 = x in [-1.845, -1.700] & y in [0.039, 0.184] & z in [1.137, 1.283]
pred r2 = x in [1.251, 1.369] & y in [0.964, 1.081] & z in [-0.596, -0.479]
pred o0 = x in [-0.284, 0.006] & y in [-1.595, -1.306] & z in [1.472, 1.762]
pred o1 = x in [-0.103, 0.211] & y in [-0.759, -0.445] & z in [-1.718, -1.404]
pred o2 = x in [-0.484, -0.136] & y in [0.532, 0.881] & z in [-0.880, -0.531]
pred o3 = x in [-1.078, -0.758] & y in [-0.097, 0.223] & z in [-1.418, -1.098]
pred o4 = x in [-0.899, -0.551] & y in [1.055, 1.404] & z in [-1.237, -0.889]
spec s = F (r1 & F r2) & G !(o0 | o1 | o2 | o3 | o4)
";
    let spec = compile(src, Alphabet::Realisable, specc::automaton::FACTOR_PAST_PRIMES);
    let listed: Vec<usize> = spec
        .automaton
        .transitions()
        .iter()
        .filter_map(|(_, _, g)| match g {
            Guard::Products { primes, .. } => Some(primes.len()),
            Guard::Factored(_) => None,
        })
        .collect();
    assert!(listed.contains(&1707), "the accepting self-loop is listed: {listed:?}");
    assert_eq!(factored_guards(&spec), 2, "listed: {listed:?}");
}
