//! The factored step against the sum over transitions, and its backward passes
//! against each other and finite differences.

use super::*;
use crate::semiring::{MaxPlus, SoftMaxPlus};

/// Six states; sets {0,1}, {2,3}, {0,1,2,3}, {0,1,2,3,4} (nested, so two levels of
/// partition), shared by groups of different targets, and an unreachable state.
/// A transition from `source` whose guard is gate `gate`, weighed in column `gate`.
fn incoming(source: usize, gate: usize) -> Incoming {
    (StateId::from_index(source), GateId::new(gate), GuardColumn::new(gate))
}

fn transitions() -> Vec<Vec<Incoming>> {
    let t = |sources: &[usize], gate: usize| sources.iter().map(|&s| incoming(s, gate)).collect::<Vec<_>>();
    vec![
        [t(&[0, 1], 0), t(&[5], 1)].concat(),
        [t(&[0, 1, 2, 3], 2), t(&[4], 0)].concat(),
        [t(&[2, 3], 1), t(&[0, 1, 2, 3, 4], 3), t(&[5], 2)].concat(),
        t(&[0, 1, 2, 3, 4], 1),
        Vec::new(),
        [t(&[2, 3], 0), t(&[0, 1], 3)].concat(),
    ]
}

fn direct<S: Semiring>(s: &S, by_target: &[Vec<Incoming>], f: &[f64], a: &[f64]) -> Vec<f64> {
    by_target
        .iter()
        .map(|list| list.iter().fold(s.zero(), |acc, &(src, _, g)| s.add(acc, s.mul(f[src.index()], a[g.index()]))))
        .collect()
}

fn step<S: Semiring>(r: &Recursion, s: &S, f: &[f64], a: &[f64]) -> Vec<f64> {
    let mut row = vec![0.0; r.width()];
    r.load(f, &mut row);
    let mut next = vec![0.0; f.len()];
    r.advance(s, &mut row, a, &mut next);
    let mut out = vec![0.0; f.len()];
    r.unload(&next, &mut out);
    out
}

/// `v` (one value per automaton state) in row order.
fn in_rows(r: &Recursion, v: &[f64]) -> Vec<f64> {
    let mut row = vec![0.0; v.len()];
    r.load(v, &mut row);
    row
}

#[test]
fn factored_step_equals_the_sum_over_transitions() {
    let by_target = transitions();
    let r = Recursion::new(6, &by_target);
    assert!(r.set_operands.iter().any(|&o| o.index() >= 6), "nested sets are partitioned into smaller ones");
    assert!(!r.folds.more.is_empty(), "some target folds several groups");
    assert!(!r.folds.pairs.is_empty(), "some target takes two groups at once");
    let f = [-0.3, -1.2, -0.1, -0.7, -2.0, -0.4];
    let a = [-0.5, -0.05, -0.9, -0.2];
    assert_eq!(step(&r, &MaxPlus, &f, &a), direct(&MaxPlus, &by_target, &f, &a));
    let soft = SoftMaxPlus { tau: 0.3 };
    for (x, y) in step(&r, &soft, &f, &a).iter().zip(direct(&soft, &by_target, &f, &a)) {
        assert!((x - y).abs() < 1e-12 || (x.is_infinite() && y.is_infinite()), "{x} vs {y}");
    }
}

/// A deadline counter of nine states: state k moves to k + 1 on guard 1 and every
/// state back to 0 on guard 0 (ACC's shape).
fn chain() -> Vec<Vec<Incoming>> {
    let mut by_target = vec![(0..9).map(|k| incoming(k, 0)).collect::<Vec<_>>()];
    by_target.extend((0..8).map(|k| vec![incoming(k, 1)]));
    by_target
}

/// Targets 1..8 of the chain are one run.
#[test]
fn a_chain_of_states_is_one_run_with_the_same_step() {
    let by_target = chain();
    let r = Recursion::new(9, &by_target);
    assert_eq!(r.folds.runs.len(), 1, "{:?}", r.folds);
    assert!(r.folds.first.is_empty() && r.folds.gathers.len() == 1, "{:?}", r.folds);
    let f = [-0.3, -1.2, -0.1, -0.7, -2.0, -0.4, -0.05, -0.6, -1.5];
    let a = [-0.5, -0.25];
    assert_eq!(step(&r, &MaxPlus, &f, &a), direct(&MaxPlus, &by_target, &f, &a));
    let soft = SoftMaxPlus { tau: 0.3 };
    for (x, y) in step(&r, &soft, &f, &a).iter().zip(direct(&soft, &by_target, &f, &a)) {
        assert!((x - y).abs() < 1e-12, "{x} vs {y}");
    }
    // The six-state case has no chain: its first groups stay in the dense list.
    let six = Recursion::new(6, &transitions());
    assert!(six.folds.runs.is_empty() && six.folds.first.len() == 5, "{:?}", six.folds);
}

/// The selective backward step against the general one, from `seed` (one value
/// per state) at f, a.
fn assert_selective_matches_general(by_target: &[Vec<Incoming>], f: &[f64], a: &[f64], seed: &[f64]) {
    let n = f.len();
    let r = Recursion::new(n, by_target);
    let seed = in_rows(&r, seed);
    let mut row = vec![0.0; r.width()];
    r.load(f, &mut row);
    let mut next = vec![0.0; n];
    r.advance(&MaxPlus, &mut row, a, &mut next);
    let mut scratch = StepScratch::default();
    r.scratch(&mut scratch);
    let (mut general, mut general_a) = (vec![0.0; r.width()], vec![0.0; a.len()]);
    r.backward(&MaxPlus, &row, a, &mut seed.clone(), &mut general, &mut scratch, |g, v| general_a[g.index()] += v);
    let (mut sparse, mut sparse_a, mut reached) = (vec![0.0; r.width()], vec![0.0; a.len()], Vec::new());
    let active: Vec<Row> = (0..n).map(Row::new).collect();
    let mut seed_left = seed;
    r.backward_selective(&MaxPlus, row.as_slice(), a, &mut seed_left, &active, &mut sparse, &mut reached, |g, v| {
        sparse_a[g.index()] += v
    });
    // The same contributions, summed in another order.
    let close = |x: &[f64], y: &[f64]| x.iter().zip(y).all(|(p, q)| (p - q).abs() < 1e-12);
    assert!(close(&general, &sparse), "{general:?} vs {sparse:?}");
    assert!(close(&general_a, &sparse_a), "{general_a:?} vs {sparse_a:?}");
    assert_eq!(seed_left, vec![0.0; n], "every seed is consumed");
    let mut nonzero: Vec<Row> = (0..n).filter(|&i| sparse[i] != 0.0).map(Row::new).collect();
    reached.sort_unstable();
    nonzero.sort_unstable();
    assert_eq!(reached, nonzero, "reached lists exactly the states that hold an adjoint");
}

#[test]
fn selective_backward_follows_the_same_winners_as_the_general_one() {
    let (f, a) = ([-0.3, -1.2, -0.1, -0.7, -2.0, -0.4], [-0.5, -0.05, -0.9, -0.2]);
    assert_selective_matches_general(&transitions(), &f, &a, &[0.7, -0.2, 1.1, 0.4, 0.0, 0.9]);
    // The chain, whose nine-state set has two maximal members (2 and 6): both
    // backward steps take the first.
    let f = [-0.3, -1.2, -0.05, -0.7, -2.0, -0.4, -0.05, -0.6, -1.5];
    assert_selective_matches_general(&chain(), &f, &[-0.5, -0.25], &[0.7, -0.2, 1.1, 0.4, 0.0, 0.9, 0.3, -0.6, 0.2]);
}

#[test]
fn backward_equals_finite_differences() {
    let by_target = transitions();
    let r = Recursion::new(6, &by_target);
    let s = SoftMaxPlus { tau: 0.3 };
    let f = [-0.3, -1.2, -0.1, -0.7, -2.0, -0.4];
    let a = [-0.5, -0.05, -0.9, -0.2];
    let seed = [0.7, -0.2, 1.1, 0.4, 0.0, 0.9];
    let objective = |f: &[f64], a: &[f64]| {
        step(&r, &s, f, a).iter().zip(&seed).filter(|(v, _)| v.is_finite()).map(|(v, w)| v * w).sum::<f64>()
    };
    let mut row = vec![0.0; r.width()];
    r.load(&f, &mut row);
    let mut next = vec![0.0; 6];
    r.advance(&s, &mut row, &a, &mut next);
    let mut grad_u = vec![0.0; r.width()];
    let mut grad_a = [0.0; 4];
    let mut scratch = StepScratch::default();
    r.scratch(&mut scratch);
    r.backward(&s, &row, &a, &mut in_rows(&r, &seed), &mut grad_u, &mut scratch, |gate, v| grad_a[gate.index()] += v);
    let h = 1e-6;
    for i in 0..6 {
        let (mut up, mut down) = (f, f);
        up[i] += h;
        down[i] -= h;
        let fd = (objective(&up, &a) - objective(&down, &a)) / (2.0 * h);
        let g = grad_u[r.position(StateId::from_index(i)).index()];
        assert!((fd - g).abs() < 1e-6, "df[{i}]: {fd} vs {g}");
    }
    for k in 0..4 {
        let (mut up, mut down) = (a, a);
        up[k] += h;
        down[k] -= h;
        let fd = (objective(&f, &up) - objective(&f, &down)) / (2.0 * h);
        assert!((fd - grad_a[k]).abs() < 1e-6, "da[{k}]: {fd} vs {}", grad_a[k]);
    }
}

/// `advance_split` on weights given as weights: into split form, one step, back.
fn split_step(
    r: &Recursion,
    tau: f64,
    f: &[f64],
    a: &[f64],
    softmax: &mut [f64],
    scratch: &mut LseScratch,
) -> Vec<f64> {
    use crate::semiring::{split_exp, split_ln};
    let (mut row_m, mut row_e) = (vec![0.0; r.width()], vec![0.0; r.width()]);
    let split = |v: &[f64]| v.iter().map(|&v| split_exp(v / tau)).unzip::<f64, f64, Vec<f64>, Vec<f64>>();
    let (fm, fe) = split(f);
    r.load(&fm, &mut row_m);
    r.load(&fe, &mut row_e);
    let (am, ae) = split(a);
    let (mut next_m, mut next_e) = (vec![0.0; f.len()], vec![0.0; f.len()]);
    r.advance_split(
        SplitMut { m: &mut row_m, e: &mut row_e },
        Split { m: &am, e: &ae },
        SplitMut { m: &mut next_m, e: &mut next_e },
        softmax,
        scratch,
    );
    let (mut out_m, mut out_e) = (vec![0.0; f.len()], vec![0.0; f.len()]);
    r.unload(&next_m, &mut out_m);
    r.unload(&next_e, &mut out_e);
    out_m.iter().zip(&out_e).map(|(&m, &e)| tau * split_ln(m, e)).collect()
}

/// The split step (no exp or log per sum) against the pairwise fold, with a 0~
/// source and a target whose every term is 0~, and weights far beyond one float's
/// exponent range at tau = 1e-4 (e^(-2 / 1e-4)).
#[test]
fn split_step_equals_the_pairwise_fold() {
    let by_target = transitions();
    let r = Recursion::new(6, &by_target);
    let mut scratch = LseScratch::default();
    r.lse_scratch(&mut scratch);
    for tau in [1e-4, 0.01, 0.3, 1.0] {
        let s = SoftMaxPlus { tau };
        for f in [[-0.3, -1.2, -0.1, -0.7, -2.0, -0.4], [f64::NEG_INFINITY, -1.2, -0.1, -0.7, -2.0, f64::NEG_INFINITY]]
        {
            let a = [-0.5, -0.05, -0.9, -0.2];
            let mut softmax = vec![0.0; r.lse_weights_per_step()];
            let out = split_step(&r, tau, &f, &a, &mut softmax, &mut scratch);
            for (x, y) in out.iter().zip(direct(&s, &by_target, &f, &a)) {
                assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()) || x == &y, "tau {tau}: {x} vs {y}");
            }
            assert!(softmax.iter().all(|w| (0.0..=1.0).contains(w)), "softmax weights are in [0, 1]: {softmax:?}");
        }
    }
    // Every source 0~: every target 0~, weights 0, no NaN.
    let mut softmax = vec![1.0; r.lse_weights_per_step()];
    let out = split_step(&r, 0.1, &[f64::NEG_INFINITY; 6], &[-0.5, -0.05, -0.9, -0.2], &mut softmax, &mut scratch);
    assert!(out.iter().all(|&v| v == f64::NEG_INFINITY), "{out:?}");
    assert!(softmax.iter().all(|&w| w == 0.0), "{softmax:?}");
}

#[test]
fn split_backward_equals_finite_differences() {
    let by_target = transitions();
    let r = Recursion::new(6, &by_target);
    let mut scratch = LseScratch::default();
    r.lse_scratch(&mut scratch);
    let tau = 0.3;
    let f = [-0.3, -1.2, -0.1, -0.7, -2.0, -0.4];
    let a = [-0.5, -0.05, -0.9, -0.2];
    let seed = [0.7, -0.2, 1.1, 0.4, 0.0, 0.9];
    let objective = |f: &[f64], a: &[f64], scratch: &mut LseScratch| {
        let out = split_step(&r, tau, f, a, &mut vec![0.0; r.lse_weights_per_step()], scratch);
        out.iter().zip(&seed).filter(|(v, _)| v.is_finite()).map(|(v, w)| v * w).sum::<f64>()
    };
    let mut softmax = vec![0.0; r.lse_weights_per_step()];
    split_step(&r, tau, &f, &a, &mut softmax, &mut scratch);
    let (mut grad_u, mut grad_a) = (vec![0.0; r.width()], [0.0; 4]);
    r.backward_lse(&softmax, &mut in_rows(&r, &seed), &mut grad_u, &mut grad_a);
    let h = 1e-6;
    for i in 0..6 {
        let (mut up, mut down) = (f, f);
        up[i] += h;
        down[i] -= h;
        let fd = (objective(&up, &a, &mut scratch) - objective(&down, &a, &mut scratch)) / (2.0 * h);
        let g = grad_u[r.position(StateId::from_index(i)).index()];
        assert!((fd - g).abs() < 1e-6, "df[{i}]: {fd} vs {g}");
    }
    for k in 0..4 {
        let (mut up, mut down) = (a, a);
        up[k] += h;
        down[k] -= h;
        let fd = (objective(&f, &up, &mut scratch) - objective(&f, &down, &mut scratch)) / (2.0 * h);
        assert!((fd - grad_a[k]).abs() < 1e-6, "da[{k}]: {fd} vs {}", grad_a[k]);
    }
}

/// The plain step is the split step to the bit (mantissas, exponents, softmax
/// weights), and refuses where a weight would leave the normal floats.
#[test]
fn plain_step_is_the_split_step_to_the_bit() {
    use crate::semiring::{align, normalize, split_exp};
    let by_target = transitions();
    let r = Recursion::new(6, &by_target);
    let mut scratch = LseScratch::default();
    r.lse_scratch(&mut scratch);
    let tau = 0.07;
    let split = |v: &[f64]| v.iter().map(|&v| split_exp(v / tau)).unzip::<f64, f64, Vec<f64>, Vec<f64>>();
    let (am, ae) = split(&[-0.5, -0.05, -0.9, -0.2]);
    for f in [[-0.3, -1.2, -0.1, -0.7, -2.0, -0.4], [f64::NEG_INFINITY, -1.2, -0.1, -40.0, -2.0, f64::NEG_INFINITY]] {
        let (fm, fe) = split(&f);
        let (mut row_m, mut row_e) = (vec![0.0; r.width()], vec![0.0; r.width()]);
        r.load(&fm, &mut row_m);
        r.load(&fe, &mut row_e);
        let (mut next_m, mut next_e) = (vec![0.0; 6], vec![0.0; 6]);
        let mut softmax = vec![0.0; r.lse_weights_per_step()];
        let (row_m0, row_e0) = (row_m.clone(), row_e.clone());
        r.advance_split(
            SplitMut { m: &mut row_m, e: &mut row_e },
            Split { m: &am, e: &ae },
            SplitMut { m: &mut next_m, e: &mut next_e },
            &mut softmax,
            &mut scratch,
        );
        let scale = row_e0[..6].iter().fold(f64::NEG_INFINITY, |t, &x| t.max(x));
        let mut plain: Vec<f64> =
            (0..r.width()).map(|i| if i < 6 { align(row_m0[i], row_e0[i], scale) } else { 0.0 }).collect();
        let (mut next, mut plain_softmax) = (vec![0.0; 6], vec![0.0; r.lse_weights_per_step()]);
        let more =
            r.advance_plain(&mut plain, Split { m: &am, e: &ae }, 4, &mut next, &mut plain_softmax, &mut scratch);
        let more = more.expect("every weight is a normal float");
        for j in 0..6 {
            assert_eq!(normalize(next[j], scale + more), (next_m[j], next_e[j]), "state {j} of {f:?}");
        }
        assert_eq!(plain_softmax, softmax, "{f:?}");
    }
    // State 4 at the bottom of the normal floats, entering target 1 on a guard of
    // 2^-30: their product is subnormal, which the split step would keep exact.
    let (fm, _) = split(&[-0.3, -1.2, -0.1, -0.7, -2.0, -0.4]);
    let mut plain = vec![0.0; r.width()];
    r.load(&fm, &mut plain);
    let p = r.position(StateId::from_index(4)).index();
    plain[p] = f64::MIN_POSITIVE;
    let (mut next, mut softmax) = (vec![0.0; 6], vec![0.0; r.lse_weights_per_step()]);
    let (am_small, ae_small) = (vec![1.0, 1.0, 1.0, 1.0], vec![-30.0, 0.0, 0.0, 0.0]);
    let refused =
        r.advance_plain(&mut plain, Split { m: &am_small, e: &ae_small }, 4, &mut next, &mut softmax, &mut scratch);
    assert_eq!(refused, None);
}
