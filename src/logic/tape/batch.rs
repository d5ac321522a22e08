//! The tape's batch forms: every instruction evaluated, and differentiated, at every
//! step of a trajectory at once, as slot-major rows of n values (one loop over time
//! per instruction, vectorised), with the adjoint rows a selective semiring leaves
//! mostly empty (`BatchAdjoint`).

use super::{Op, Tape};
#[cfg(target_arch = "x86_64")]
use crate::simd_dispatch::has_avx2;

impl Tape {
    /// The row of output `k` (predicate k's value at every step) in batch slots.
    #[inline]
    pub fn output_row<'s>(&self, slots: &'s [f64], n: usize, k: usize) -> &'s [f64] {
        let o = self.outputs[k] as usize;
        &slots[o * n..(o + 1) * n]
    }

    /// Slot index of output `k`, for callers that lay out their own seeds.
    pub fn output_slot(&self, k: usize) -> usize {
        self.outputs[k] as usize
    }

    /// Evaluates every instruction at every step: `xs` holds n states of `dim`
    /// components row after row; `slots` (at least `slots() * n`) receives one row of
    /// n values per instruction.
    #[track_caller]
    pub fn eval_batch(&self, xs: &[f64], n: usize, slots: &mut [f64]) {
        assert!(xs.len() >= n * self.dim && slots.len() >= self.ops.len() * n, "tape batch workspace too small");
        #[cfg(target_arch = "x86_64")]
        if has_avx2() {
            // SAFETY: the CPU has AVX2 (checked), all that `eval_rows_avx2` requires.
            return unsafe { self.eval_rows_avx2(xs, n, slots) };
        }
        self.eval_rows(xs, n, slots)
    }

    /// `eval_rows` compiled for AVX2 (see `crate::wide`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn eval_rows_avx2(&self, xs: &[f64], n: usize, slots: &mut [f64]) {
        self.eval_rows(xs, n, slots)
    }

    #[inline(always)]
    fn eval_rows(&self, xs: &[f64], n: usize, slots: &mut [f64]) {
        for (i, op) in self.ops.iter().enumerate() {
            let (before, rest) = slots.split_at_mut(i * n);
            let out = &mut rest[..n];
            let row = |j: u32| &before[j as usize * n..(j as usize + 1) * n];
            match *op {
                Op::Const(c) => out.fill(c.get()),
                Op::Var(k) => {
                    for (t, o) in out.iter_mut().enumerate() {
                        *o = xs[t * self.dim + k as usize];
                    }
                }
                Op::Neg(a) => unary(out, row(a), |x| -x),
                Op::AddConst(a, c) => {
                    let c = c.get();
                    unary(out, row(a), |x| x + c)
                }
                Op::ConstSub(c, a) => {
                    let c = c.get();
                    unary(out, row(a), |x| c - x)
                }
                Op::MulConst(a, c) => {
                    let c = c.get();
                    unary(out, row(a), |x| x * c)
                }
                Op::Abs(a) => unary(out, row(a), f64::abs),
                Op::Sqrt(a) => unary(out, row(a), f64::sqrt),
                Op::Exp(a) => unary(out, row(a), f64::exp),
                Op::Sin(a) => unary(out, row(a), f64::sin),
                Op::Cos(a) => unary(out, row(a), f64::cos),
                Op::Square(a) => unary(out, row(a), |x| x * x),
                Op::Add(a, b) => binary(out, row(a), row(b), |x, y| x + y),
                Op::Sub(a, b) => binary(out, row(a), row(b), |x, y| x - y),
                Op::Mul(a, b) => binary(out, row(a), row(b), |x, y| x * y),
                Op::Div(a, b) => binary(out, row(a), row(b), |x, y| x / y),
                Op::Min(a, b) => binary(out, row(a), row(b), f64::min),
                Op::Max(a, b) => binary(out, row(a), row(b), f64::max),
            }
        }
    }

    /// The batch form of `backward`: seeds are in `adjoint` (see `BatchAdjoint`),
    /// which this consumes, leaving it zero. The gradient with respect to every state
    /// is added into `grad` (n x dim). Rows that no seed reaches are skipped.
    #[track_caller]
    pub fn backward_batch(&self, slots: &[f64], n: usize, adjoint: &mut BatchAdjoint, grad: &mut [f64]) {
        assert!(
            adjoint.n == n && adjoint.live.len() >= self.ops.len() && grad.len() >= n * self.dim,
            "tape batch workspace too small"
        );
        #[cfg(target_arch = "x86_64")]
        if has_avx2() {
            // SAFETY: the CPU has AVX2 (checked), all that `backward_rows_avx2` requires.
            return unsafe { self.backward_rows_avx2(slots, n, adjoint, grad) };
        }
        self.backward_rows(slots, n, adjoint, grad)
    }

    /// `backward_rows` compiled for AVX2 (see `crate::wide`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn backward_rows_avx2(&self, slots: &[f64], n: usize, adjoint: &mut BatchAdjoint, grad: &mut [f64]) {
        self.backward_rows(slots, n, adjoint, grad)
    }

    #[inline(always)]
    // Each op states its local derivative; `-1.0` reads as one and compiles to a negation.
    #[allow(clippy::neg_multiply)]
    fn backward_rows(&self, slots: &[f64], n: usize, adjoint: &mut BatchAdjoint, grad: &mut [f64]) {
        let BatchAdjoint { rows, live, .. } = adjoint;
        for i in (0..self.ops.len()).rev() {
            let steps = std::mem::take(&mut live[i]);
            if steps.is_empty() {
                continue;
            }
            // Only the steps that may hold a seed: with a selective semiring a
            // predicate's seeds sit at the few steps where its literal decided the
            // weight, so most rows are a short run, not n values.
            let (lo, hi) = (steps.lo as usize, steps.hi as usize);
            let (before, rest) = rows.split_at_mut(i * n);
            let g = &mut rest[lo..hi];
            let val = |j: u32| &slots[j as usize * n + lo..j as usize * n + hi];
            let me = &slots[i * n + lo..i * n + hi];
            // Operand rows are earlier than row i, so they live in `before`.
            macro_rules! acc {
                ($j:expr, |$t:ident| $d:expr) => {{
                    live[$j as usize].join(steps);
                    let r = &mut before[$j as usize * n + lo..$j as usize * n + hi];
                    // A zero adjoint adds nothing, even where the local derivative
                    // is infinite (exp of 1000, 1/0): 0 * inf would be NaN. A
                    // select, not a branch, so the loop stays vectorised.
                    for $t in 0..hi - lo {
                        let gt = g[$t];
                        r[$t] += if gt == 0.0 { 0.0 } else { gt * $d };
                    }
                }};
            }
            match self.ops[i] {
                Op::Const(_) => {}
                Op::Var(k) => {
                    for (t, &v) in (lo..hi).zip(g.iter()) {
                        grad[t * self.dim + k as usize] += v;
                    }
                }
                Op::Neg(a) => acc!(a, |t| -1.0),
                Op::AddConst(a, _) => acc!(a, |t| 1.0),
                Op::ConstSub(_, a) => acc!(a, |t| -1.0),
                Op::MulConst(a, c) => {
                    let c = c.get();
                    acc!(a, |t| c)
                }
                Op::Add(a, b) => {
                    acc!(a, |t| 1.0);
                    acc!(b, |t| 1.0);
                }
                Op::Sub(a, b) => {
                    acc!(a, |t| 1.0);
                    acc!(b, |t| -1.0);
                }
                Op::Mul(a, b) => {
                    let (va, vb) = (val(a), val(b));
                    acc!(a, |t| vb[t]);
                    acc!(b, |t| va[t]);
                }
                Op::Div(a, b) => {
                    let (va, vb) = (val(a), val(b));
                    acc!(a, |t| 1.0 / vb[t]);
                    acc!(b, |t| -va[t] / (vb[t] * vb[t]));
                }
                Op::Abs(a) => {
                    let va = val(a);
                    acc!(a, |t| if va[t] > 0.0 {
                        1.0
                    } else if va[t] < 0.0 {
                        -1.0
                    } else {
                        0.0
                    });
                }
                Op::Min(a, b) => {
                    let (va, vb) = (val(a), val(b));
                    acc!(a, |t| if va[t] <= vb[t] { 1.0 } else { 0.0 });
                    acc!(b, |t| if va[t] <= vb[t] { 0.0 } else { 1.0 });
                }
                Op::Max(a, b) => {
                    let (va, vb) = (val(a), val(b));
                    acc!(a, |t| if va[t] >= vb[t] { 1.0 } else { 0.0 });
                    acc!(b, |t| if va[t] >= vb[t] { 0.0 } else { 1.0 });
                }
                Op::Sqrt(a) => acc!(a, |t| if me[t] > 0.0 { 0.5 / me[t] } else { 0.0 }),
                Op::Exp(a) => acc!(a, |t| me[t]),
                Op::Sin(a) => {
                    let va = val(a);
                    acc!(a, |t| va[t].cos());
                }
                Op::Cos(a) => {
                    let va = val(a);
                    acc!(a, |t| -va[t].sin());
                }
                Op::Square(a) => {
                    let va = val(a);
                    acc!(a, |t| 2.0 * va[t]);
                }
            }
            g.fill(0.0);
        }
    }
}

/// Seeds for `Tape::backward_batch`: one row of n values per slot, and for each row
/// the steps that may be nonzero. It is all zero between uses (the backward pass
/// zeroes what it reads), so a caller never clears the whole of it, and rows that no
/// seed reaches cost nothing: with a selective semiring most predicates get no seed at
/// most steps.
#[derive(Clone, Debug, Default)]
pub struct BatchAdjoint {
    rows: Vec<f64>,
    live: Vec<Steps>,
    n: usize,
}

/// Steps lo..hi of a row; empty when lo >= hi.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Steps {
    lo: u32,
    hi: u32,
}

impl Default for Steps {
    fn default() -> Steps {
        Steps { lo: u32::MAX, hi: 0 }
    }
}

impl Steps {
    fn is_empty(self) -> bool {
        self.lo >= self.hi
    }

    fn join(&mut self, other: Steps) {
        self.lo = self.lo.min(other.lo);
        self.hi = self.hi.max(other.hi);
    }
}

impl BatchAdjoint {
    /// Ready for a trace of n steps of `tape`: grows if needed, and is then all zero.
    pub fn prepare(&mut self, tape: &Tape, n: usize) {
        // Seeds that no backward pass consumed (a caller that stopped half-way) are
        // cleared here, so that they cannot leak into this use.
        let old = self.n;
        for (slot, live) in self.live.iter_mut().enumerate() {
            let steps = std::mem::take(live);
            if !steps.is_empty() {
                self.rows[slot * old + steps.lo as usize..slot * old + steps.hi as usize].fill(0.0);
            }
        }
        let len = tape.slots() * n;
        if self.rows.len() < len {
            self.rows.resize(len, 0.0);
        }
        if self.live.len() < tape.slots() {
            self.live.resize(tape.slots(), Steps::default());
        }
        self.n = n;
    }

    /// Adds `seed` to slot `slot` at step t.
    #[inline]
    pub fn add(&mut self, slot: usize, t: usize, seed: f64) {
        self.live[slot].join(Steps { lo: t as u32, hi: t as u32 + 1 });
        self.rows[slot * self.n + t] += seed;
    }

    /// Slot `slot`'s row, to add seeds into.
    pub fn row_mut(&mut self, slot: usize) -> &mut [f64] {
        self.live[slot].join(Steps { lo: 0, hi: self.n as u32 });
        &mut self.rows[slot * self.n..(slot + 1) * self.n]
    }
}

#[inline(always)]
fn unary(out: &mut [f64], a: &[f64], f: impl Fn(f64) -> f64) {
    for (o, &x) in out.iter_mut().zip(a) {
        *o = f(x);
    }
}

#[inline(always)]
fn binary(out: &mut [f64], a: &[f64], b: &[f64], f: impl Fn(f64, f64) -> f64) {
    for ((o, &x), &y) in out.iter_mut().zip(a).zip(b) {
        *o = f(x, y);
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::v;
    use super::*;
    use crate::logic::Expr;
    use std::sync::Arc;

    #[test]
    fn batch_evaluation_and_gradient_match_the_one_state_forms() {
        let e = Expr::Add(
            Arc::new(Expr::Mul(Arc::new(Expr::Sin(v(0))), v(1))),
            Arc::new(Expr::Div(
                Arc::new(Expr::Norm(vec![Expr::Var(0), Expr::Var(1)])),
                Arc::new(Expr::Abs(Arc::new(Expr::Max(vec![Expr::Var(0), Expr::constant(0.5)])))),
            )),
        );
        let f = Expr::Sqrt(Arc::new(Expr::Exp(Arc::new(Expr::Min(vec![Expr::Var(1), Expr::Neg(v(0))])))));
        let tape = Tape::new(&[e, f], 2);
        let xs = [0.3, -0.7, 1.1, 0.4, -0.2, 0.9];
        let n = 3;
        let mut slots = vec![0.0; tape.slots() * n];
        tape.eval_batch(&xs, n, &mut slots);
        // The copy chosen at run time (AVX2 here, if the CPU has it) and the plain
        // loops give the same numbers.
        let mut plain = vec![0.0; tape.slots() * n];
        tape.eval_rows(&xs, n, &mut plain);
        assert_eq!(
            slots.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            plain.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        let mut adjoint = BatchAdjoint::default();
        adjoint.prepare(&tape, n);
        let seeds = [[1.0, 0.5, -2.0], [0.25, 1.0, 3.0]];
        for (k, seed) in seeds.iter().enumerate() {
            let o = tape.output_slot(k);
            adjoint.row_mut(o).iter_mut().zip(seed).for_each(|(a, s)| *a += s);
        }
        let mut grad = vec![0.0; 6];
        tape.backward_batch(&slots, n, &mut adjoint, &mut grad);
        assert!(
            adjoint.rows.iter().all(|&a| a == 0.0) && adjoint.live.iter().all(|s| s.is_empty()),
            "the adjoint is consumed"
        );
        for t in 0..n {
            let x = &xs[2 * t..2 * t + 2];
            let mut one = vec![0.0; tape.slots()];
            let mut out = [0.0; 2];
            tape.eval(x, &mut one, &mut out);
            for (k, want) in out.iter().enumerate() {
                assert_eq!(tape.output_row(&slots, n, k)[t], *want);
            }
            let mut adj = vec![0.0; tape.slots()];
            let mut g = [0.0; 2];
            tape.backward(&one, &[seeds[0][t], seeds[1][t]], &mut adj, &mut g);
            for k in 0..2 {
                assert!((g[k] - grad[2 * t + k]).abs() < 1e-12, "t {t} k {k}: {} vs {}", g[k], grad[2 * t + k]);
            }
        }
    }

    #[test]
    fn seeds_left_unconsumed_are_cleared_by_the_next_prepare() {
        let tape = Tape::new(&[Expr::Sub(v(0), Arc::new(Expr::constant(1.0)))], 1);
        let mut adjoint = BatchAdjoint::default();
        adjoint.prepare(&tape, 4);
        adjoint.add(tape.output_slot(0), 2, 5.0);
        // Not consumed: a shorter trace next.
        adjoint.prepare(&tape, 3);
        assert!(adjoint.rows.iter().all(|&a| a == 0.0) && adjoint.live.iter().all(|s| s.is_empty()));
    }
}
