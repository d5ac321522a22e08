//! Property tests of the matrix operator on random specs over planar regions and
//! random trajectories: the gradient equals central finite differences in every
//! semiring (where the weight is differentiable); for max-plus and max-min at margin
//! 0 the weight is 0 exactly when the automaton accepts; soft-max-plus tends to
//! max-plus as tau -> 0; n memoised steps give the weight of the whole trace; the
//! factored recursion gives the weight of semantics.md's dense product
//! alpha^T A(x_0) ... A(x_{n-1}) beta (`operator::dense`) in every semiring.

use crate::common;

use common::formulas::{formula, render};
use proptest::prelude::*;
use specc::automaton::{CompileOptions, CompiledSpec};
use specc::logic::CheckOptions;
use specc::operator::{dense, MatrixOperator};
use specc::semiring::{Boolean, MaxMin, MaxPlus, Semiring, SoftMaxPlus};

/// Three regions: a box, a disk and a half-plane with a curved edge.
const PREDS: &str = "state x, y\n\
pred a = x in [-0.5, 0.5] & y in [0.0, 1.0]\n\
pred b = dist((x, y), (0.5, -0.5)) <= 0.6\n\
pred c = y - 0.3 * sin(3 * x) >= 0.2\n";

fn compile(f: &common::formulas::F) -> CompiledSpec {
    let src = format!("{PREDS}spec s = {}\n", render(f, &["a", "b", "c"]));
    specc::compile_str(&src, &CheckOptions::default(), &CompileOptions::default()).unwrap().remove(0)
}

fn trajectory(max_len: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(-1.5f64..1.5, 2..=2 * max_len).prop_map(|mut v| {
        if v.len() % 2 == 1 {
            v.pop();
        }
        v
    })
}

fn letters(spec: &CompiledSpec, xs: &[f64]) -> Vec<Vec<bool>> {
    xs.chunks(2).map(|x| spec.predicates.iter().map(|p| p.mu.eval(x) >= 0.0).collect()).collect()
}

fn min_abs_mu(spec: &CompiledSpec, xs: &[f64]) -> f64 {
    xs.chunks(2).flat_map(|x| spec.predicates.iter().map(move |p| p.mu.eval(x).abs())).fold(f64::INFINITY, f64::min)
}

/// Checks dw/dx against central differences at every coordinate where the weight is
/// differentiable (both one-sided differences agree).
fn check_gradient<S: Semiring>(spec: &CompiledSpec, s: S, margin: f64, xs: &[f64]) -> Result<usize, TestCaseError> {
    let op = MatrixOperator::new(spec, s, margin);
    let mut ws = op.workspace();
    let q0 = op.initial_weights();
    let mut grad = vec![0.0; xs.len()];
    let w = op.weight_gradient(&q0, xs, &mut ws, &mut grad);
    prop_assert!(!w.is_nan());
    prop_assert!(grad.iter().all(|g| g.is_finite()), "gradient has a non-finite entry: {:?}", grad);
    prop_assert_eq!(w, op.weight(&q0, xs, &mut ws));
    if !w.is_finite() {
        prop_assert!(grad.iter().all(|&g| g == 0.0), "a 0~ weight has a zero gradient");
        return Ok(0);
    }
    let h = 1e-6;
    let mut compared = 0;
    for i in 0..xs.len() {
        let mut p = xs.to_vec();
        p[i] += h;
        let wp = op.weight(&q0, &p, &mut ws);
        p[i] -= 2.0 * h;
        let wm = op.weight(&q0, &p, &mut ws);
        let (fwd, bwd) = ((wp - w) / h, (w - wm) / h);
        if !wp.is_finite() || !wm.is_finite() || (fwd - bwd).abs() > 1e-4 * (1.0 + fwd.abs()) {
            continue; // a kink of max/min/clip: no derivative to compare with
        }
        let fd = (wp - wm) / (2.0 * h);
        prop_assert!(
            (fd - grad[i]).abs() <= 1e-5 * (1.0 + fd.abs()),
            "{}: d/dx[{}]: analytic {} vs finite difference {}",
            s.name(),
            i,
            grad[i],
            fd
        );
        compared += usize::from(fd != 0.0);
    }
    Ok(compared)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 150, ..ProptestConfig::default() })]

    #[test]
    fn gradient_equals_finite_differences(f in formula(3, 3), xs in trajectory(7), margin in prop::sample::select(vec![0.0, 0.1])) {
        let spec = compile(&f);
        check_gradient(&spec, MaxPlus, margin, &xs)?;
        check_gradient(&spec, MaxMin, margin, &xs)?;
        check_gradient(&spec, SoftMaxPlus { tau: 0.3 }, margin, &xs)?;
        check_gradient(&spec, SoftMaxPlus { tau: 0.05 }, margin, &xs)?;
    }

    #[test]
    fn zero_weight_exactly_when_accepted(f in formula(3, 3), xs in trajectory(8)) {
        let spec = compile(&f);
        prop_assume!(min_abs_mu(&spec, &xs) > 1e-6);
        let accepted = spec.automaton.accepts(&letters(&spec, &xs));
        for w in [weight(&spec, MaxPlus, &xs), weight(&spec, MaxMin, &xs)] {
            prop_assert_eq!(w == 0.0, accepted, "w = {}", w);
            prop_assert!(w <= 0.0);
        }
    }

    #[test]
    fn soft_max_plus_tends_to_max_plus(f in formula(3, 3), xs in trajectory(6)) {
        let spec = compile(&f);
        let hard = weight(&spec, MaxPlus, &xs);
        let n = (xs.len() / 2) as f64;
        let paths = (spec.automaton.num_transitions().max(2) as f64) * 64.0;
        for tau in [1e-2, 1e-4, 1e-6] {
            let soft = weight(&spec, SoftMaxPlus { tau }, &xs);
            if hard == f64::NEG_INFINITY {
                prop_assert_eq!(soft, f64::NEG_INFINITY);
            } else {
                // hard <= soft <= hard + tau ln(number of weighted paths)
                prop_assert!(soft >= hard - 1e-12 && soft <= hard + tau * n * paths.ln() + 1e-12, "tau {}: soft {} hard {}", tau, soft, hard);
            }
        }
    }

    #[test]
    fn the_recursion_computes_the_dense_product(f in formula(3, 3), xs in trajectory(6), margin in prop::sample::select(vec![0.0, 0.1])) {
        let spec = compile(&f);
        agrees_with_dense(&spec, Boolean, margin, &xs)?;
        agrees_with_dense(&spec, MaxMin, margin, &xs)?;
        agrees_with_dense(&spec, MaxPlus, margin, &xs)?;
        agrees_with_dense(&spec, SoftMaxPlus { tau: 0.2 }, margin, &xs)?;
    }

    #[test]
    fn memoised_steps_give_the_whole_trace_weight(f in formula(3, 3), xs in trajectory(8)) {
        let spec = compile(&f);
        for s in [MaxPlus.name(), SoftMaxPlus { tau: 0.2 }.name()] {
            let (whole, stepped) = if s == "max-plus" { memo(&spec, MaxPlus, &xs) } else { memo(&spec, SoftMaxPlus { tau: 0.2 }, &xs) };
            prop_assert!(whole == stepped || (whole - stepped).abs() < 1e-12, "{}: {} vs {}", s, whole, stepped);
        }
    }
}

/// The factored recursion against the dense definition, to rounding: factoring
/// reorders the sums of max-plus and soft-max-plus (max-min and boolean only pick
/// operands, so they agree exactly).
fn agrees_with_dense<S: Semiring>(spec: &CompiledSpec, s: S, margin: f64, xs: &[f64]) -> Result<(), TestCaseError> {
    let op = MatrixOperator::new(spec, s, margin);
    let factored = op.weight(&op.initial_weights(), xs, &mut op.workspace());
    let defined = dense::weight(spec, s, margin, xs);
    let close = factored == defined || (factored - defined).abs() <= 1e-9 * (1.0 + defined.abs());
    prop_assert!(close, "{}: recursion {} vs dense {}", s.name(), factored, defined);
    Ok(())
}

fn weight<S: Semiring>(spec: &CompiledSpec, s: S, xs: &[f64]) -> f64 {
    let op = MatrixOperator::new(spec, s, 0.0);
    let mut ws = op.workspace();
    op.weight(&op.initial_weights(), xs, &mut ws)
}

fn memo<S: Semiring>(spec: &CompiledSpec, s: S, xs: &[f64]) -> (f64, f64) {
    let op = MatrixOperator::new(spec, s, 0.0);
    let mut ws = op.workspace();
    let whole = op.weight(&op.initial_weights(), xs, &mut ws);
    let mut q = op.initial_weights();
    let mut next = q.clone();
    for x in xs.chunks(2) {
        op.step(&q, x, &mut ws, &mut next);
        std::mem::swap(&mut q, &mut next);
    }
    (whole, op.final_weight(&q))
}

#[test]
fn gradients_are_compared_on_a_case_with_slopes() {
    // Never reaching `a`: every coordinate of the closest sample has a slope.
    let f = common::formulas::F::Ev(0, None, Box::new(common::formulas::F::Prop(0)));
    let spec = compile(&f);
    let xs = [1.2, -1.0, 1.0, -0.8, 0.9, -0.7];
    // max-plus sums the two violations of the closest sample, max-min keeps the worse.
    assert_eq!(check_gradient(&spec, MaxPlus, 0.0, &xs).unwrap(), 2);
    assert_eq!(check_gradient(&spec, MaxMin, 0.0, &xs).unwrap(), 1);
    assert!(check_gradient(&spec, SoftMaxPlus { tau: 0.3 }, 0.0, &xs).unwrap() >= 4);
}

#[test]
fn phi1_operator_stores_only_existing_transitions() {
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/phi1.spec")).unwrap();
    let spec = specc::compile_str(&src, &CheckOptions::default(), &CompileOptions::default()).unwrap().remove(0);
    let op = MatrixOperator::new(&spec, MaxPlus, 0.0);
    assert_eq!(op.num_states(), 48);
    assert_eq!(op.num_entries(), spec.automaton.num_transitions());
    assert!(op.num_entries() < 48 * 48 / 10);
}

/// Soft-max-plus on phi1 over a long horizon (H = 500) at temperatures from 0.01 to
/// 1: no NaN anywhere in the gradient, and the gradient equals central differences
/// where the weight is differentiable (a wandering trace through every region).
#[test]
fn soft_max_plus_gradient_at_a_long_horizon_equals_finite_differences() {
    let source = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/phi1.spec")).unwrap();
    let spec = specc::compile_str(&source, &CheckOptions::default(), &CompileOptions::default()).unwrap().remove(0);
    let h = 500;
    let xs: Vec<f64> = (0..h)
        .flat_map(|t| {
            let s = t as f64 / h as f64;
            [
                -1.0 + 2.1 * s + 0.3 * (t as f64 * 0.21).sin(),
                -1.0 + 2.0 * (3.0 * s).sin().abs() + 0.2 * (t as f64 * 0.13).cos(),
            ]
        })
        .collect();
    let mut checked = 0;
    for tau in [0.01, 0.1, 1.0] {
        checked += check_gradient(&spec, SoftMaxPlus { tau }, 0.0, &xs).unwrap();
    }
    assert!(checked > 100, "the gradient was compared at {checked} coordinates");
}

/// `weight_batch` and `weight_gradient_batch` against one `weight_gradient` per
/// trajectory, to the bit, in every semiring.
fn batch_equals_one_at_a_time<S: Semiring>(
    spec: &CompiledSpec,
    s: S,
    xs: &[f64],
    steps: usize,
) -> Result<(), TestCaseError> {
    let op = MatrixOperator::new(spec, s, 0.1);
    let q0 = op.initial_weights();
    let count = xs.len() / (2 * steps);
    let (mut weights, mut grad) = (vec![0.0; count], vec![0.0; xs.len()]);
    let mut bws = op.batch_workspace();
    op.weight_gradient_batch(&q0, xs, steps, &mut bws, &mut weights, &mut grad);
    let mut only = vec![0.0; count];
    op.weight_batch(&q0, xs, steps, &mut bws, &mut only);
    let mut ws = op.workspace();
    for (b, x) in xs.chunks(2 * steps).enumerate() {
        let mut g = vec![0.0; x.len()];
        let w = op.weight_gradient(&q0, x, &mut ws, &mut g);
        prop_assert_eq!(weights[b].to_bits(), w.to_bits(), "{}: weight of trajectory {} of {}", s.name(), b, count);
        prop_assert_eq!(only[b].to_bits(), w.to_bits(), "{}: weight_batch of trajectory {}", s.name(), b);
        let bits = |v: &[f64]| v.iter().map(|g| g.to_bits()).collect::<Vec<_>>();
        prop_assert_eq!(
            bits(&grad[b * 2 * steps..(b + 1) * 2 * steps]),
            bits(&g),
            "{}: gradient of trajectory {}",
            s.name(),
            b
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 60, ..ProptestConfig::default() })]

    /// Batch sizes from 1 to 11, so that the last lane group is often part full.
    #[test]
    fn every_lane_of_a_batch_equals_the_one_trajectory_path(
        f in formula(3, 3),
        steps in 1usize..9,
        count in 1usize..12,
        seed in prop::collection::vec(-1.5f64..1.5, 2 * 8 * 11),
    ) {
        let spec = compile(&f);
        let xs = &seed[..2 * steps * count];
        batch_equals_one_at_a_time(&spec, MaxPlus, xs, steps)?;
        batch_equals_one_at_a_time(&spec, MaxMin, xs, steps)?;
        batch_equals_one_at_a_time(&spec, Boolean, xs, steps)?;
        batch_equals_one_at_a_time(&spec, SoftMaxPlus { tau: 0.2 }, xs, steps)?;
    }
}

/// A NaN predicate in one trajectory of a batch gives that trajectory a NaN weight
/// and leaves its gradient untouched; its lane neighbours are weighed as alone.
#[test]
fn a_nan_in_one_trajectory_of_a_batch_is_that_rows_alone() {
    let src = "state x, y\npred a = sqrt(x) >= 0.5\npred b = y >= 0.2\nspec s = F a & G b\n";
    let spec = specc::compile_str(src, &CheckOptions::default(), &CompileOptions::default()).unwrap().remove(0);
    let op = MatrixOperator::new(&spec, MaxPlus, 0.0);
    let steps = 6;
    let count = 7;
    let mut xs: Vec<f64> =
        (0..count * steps).flat_map(|i| [0.1 + 0.05 * (i % 9) as f64, 0.3 - 0.02 * (i % 5) as f64]).collect();
    xs[2 * (2 * steps + 3)] = -1.0; // trajectory 2, step 3: sqrt(-1)
    let (mut weights, mut grad) = (vec![0.0; count], vec![0.0; xs.len()]);
    op.weight_gradient_batch(&op.initial_weights(), &xs, steps, &mut op.batch_workspace(), &mut weights, &mut grad);
    for b in 0..count {
        let x = &xs[b * 2 * steps..(b + 1) * 2 * steps];
        let mut g = vec![0.0; x.len()];
        let w = op.weight_gradient(&op.initial_weights(), x, &mut op.workspace(), &mut g);
        if b == 2 {
            assert!(weights[b].is_nan() && w.is_nan());
            assert!(grad[b * 2 * steps..(b + 1) * 2 * steps].iter().all(|&v| v == 0.0), "gradient untouched");
        } else {
            assert_eq!(weights[b].to_bits(), w.to_bits(), "trajectory {b}");
            assert!(weights[b].is_finite());
            assert_eq!(&grad[b * 2 * steps..(b + 1) * 2 * steps], &g[..], "trajectory {b}");
        }
    }
}

/// An empty trace weighs q0's final weight, and one step from q0 is `step`, in every
/// semiring; soft-max-plus also from weights far apart at a small tau (e^(-32.9 / 1e-3)
/// between the first state and the last), which its split form keeps.
#[test]
fn an_empty_trace_weighs_the_final_weight_and_one_step_is_step() {
    let source = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/phi1.spec")).unwrap();
    let spec = specc::compile_str(&source, &CheckOptions::default(), &CompileOptions::default()).unwrap().remove(0);
    fn check<S: Semiring>(spec: &CompiledSpec, s: S) {
        let op = MatrixOperator::new(spec, s, 0.0);
        let mut ws = op.workspace();
        let n = op.num_states();
        let q0: Vec<f64> = (0..n).map(|j| if j % 3 == 2 { f64::NEG_INFINITY } else { -(j as f64) * 0.7 }).collect();
        let (empty, expected) = (op.weight(&q0, &[], &mut ws), op.final_weight(&q0));
        assert!(
            empty == expected || (empty - expected).abs() <= 1e-12 * expected.abs(),
            "{}: {empty} vs {expected}",
            s.name()
        );
        let x = [0.45, -0.7];
        let mut next = vec![0.0; n];
        op.step(&q0, &x, &mut ws, &mut next);
        let (one, stepped) = (op.weight(&q0, &x, &mut ws), op.final_weight(&next));
        assert!(one == stepped || (one - stepped).abs() <= 1e-12 * stepped.abs(), "{}: {one} vs {stepped}", s.name());
    }
    check(&spec, MaxPlus);
    check(&spec, MaxMin);
    check(&spec, SoftMaxPlus { tau: 0.3 });
    check(&spec, SoftMaxPlus { tau: 1e-3 });
}
