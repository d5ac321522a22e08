//! The step for a log-sum-exp (+) (soft-max-plus): each sum of m terms is formed at
//! once, tau ln(sum_k e^((t_k - max)/tau)) + max, one exp per term and one log per
//! sum, instead of m - 1 pairwise sums of an exp and a log each. The softmax weights
//! e^((t_k - sum)/tau) a sum's terms receive are its derivatives; the forward pass
//! keeps them, so the backward pass multiplies and never takes an exp. The exps of a
//! step are one loop over all its groups, which vectorises (`semiring::exp_log`).
//! Mathematically this is the pairwise fold's value (the log semiring's (+) is
//! associative); the rounding differs by a few ulp.

use super::Recursion;
use crate::operator::grow;
use crate::operator::index::GateId;
use crate::semiring::{exp, ln_1p};
#[cfg(target_arch = "x86_64")]
use crate::simd_dispatch::has_avx2;

/// Scratch for `advance_lse`, sized by `Recursion::lse_scratch`.
#[derive(Clone, Debug, Default)]
pub(crate) struct LseScratch {
    terms: Vec<f64>,
    shift: Vec<f64>,
    maxima: Vec<f64>,
    total: Vec<f64>,
}

impl Recursion {
    /// Softmax weights a step keeps: one per group, then one per set operand.
    pub fn lse_weights_per_step(&self) -> usize {
        self.operands.len() + self.set_operands.len()
    }

    pub fn lse_scratch(&self, scratch: &mut LseScratch) {
        grow(&mut scratch.terms, self.operands.len().max(self.max_set));
        grow(&mut scratch.shift, self.operands.len().max(self.max_set));
        grow(&mut scratch.maxima, self.states);
        grow(&mut scratch.total, self.states);
    }

    /// `advance` for (+) = tau ln(e^(a/tau) + e^(b/tau)) and (x) = +, writing each
    /// term's softmax weight into `softmax` (`lse_weights_per_step` entries).
    pub fn advance_lse(
        &self,
        tau: f64,
        row: &mut [f64],
        a: &[f64],
        next: &mut [f64],
        softmax: &mut [f64],
        scratch: &mut LseScratch,
    ) {
        #[cfg(target_arch = "x86_64")]
        if has_avx2() {
            // SAFETY: the CPU has AVX2 (checked), all that the copy requires.
            return unsafe { self.advance_lse_avx2(tau, row, a, next, softmax, scratch) };
        }
        self.advance_lse_body(tau, row, a, next, softmax, scratch)
    }

    /// `advance_lse_body` compiled for AVX2 (`crate::simd_dispatch`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn advance_lse_avx2(
        &self,
        tau: f64,
        row: &mut [f64],
        a: &[f64],
        next: &mut [f64],
        softmax: &mut [f64],
        scratch: &mut LseScratch,
    ) {
        self.advance_lse_body(tau, row, a, next, softmax, scratch)
    }

    #[inline(always)]
    fn advance_lse_body(
        &self,
        tau: f64,
        row: &mut [f64],
        a: &[f64],
        next: &mut [f64],
        softmax: &mut [f64],
        scratch: &mut LseScratch,
    ) {
        let (group_weights, set_weights) = softmax.split_at_mut(self.operands.len());
        // Sets in order: a set's operands are states or sets before it.
        for (i, span) in self.set_start.windows(2).enumerate() {
            let range = span[0] as usize..span[1] as usize;
            let operands = &self.set_operands[range.clone()];
            let terms = &mut scratch.terms[..operands.len()];
            for (t, o) in terms.iter_mut().zip(operands) {
                *t = row[o.index()];
            }
            row[self.states + i] = sum_one(tau, terms, &mut set_weights[range]);
        }
        let groups = self.operands.len();
        let terms = &mut scratch.terms[..groups];
        for ((t, o), g) in terms.iter_mut().zip(&self.operands).zip(&self.guards) {
            *t = row[o.index()] + a[g.index()];
        }
        // Each target's largest term, spread over its groups.
        let (shift, maxima, total) =
            (&mut scratch.shift[..groups], &mut scratch.maxima[..self.states], &mut scratch.total[..self.states]);
        for (j, m) in maxima.iter_mut().enumerate().take(self.reachable) {
            let range = self.groups(j);
            *m = largest(&terms[range.clone()]);
            shift[range].fill(*m);
        }
        let weights = &mut group_weights[..groups];
        for ((w, &t), &m) in weights.iter_mut().zip(terms.iter()).zip(shift.iter()) {
            *w = scaled_exp(tau, t, m);
        }
        for (j, sum) in total.iter_mut().enumerate().take(self.reachable) {
            *sum = weights[self.groups(j)].iter().sum();
        }
        for ((v, &m), &sum) in next[..self.reachable].iter_mut().zip(maxima.iter()).zip(total.iter()) {
            *v = finish(tau, m, sum);
        }
        for (j, &sum) in total.iter().enumerate().take(self.reachable) {
            let scale = if sum > 0.0 { 1.0 / sum } else { 0.0 };
            for w in &mut weights[self.groups(j)] {
                *w *= scale;
            }
        }
        next[self.reachable..self.states].fill(f64::NEG_INFINITY);
    }

    /// Reverse mode of `advance_lse` from the weights it kept: adds the adjoint of f
    /// into `grad_u[..states]` (zero on the set part on entry) and reports each
    /// guard's adjoint to `guard`; `seed` is zeroed as it is read, as in `backward`.
    pub fn backward_lse(
        &self,
        softmax: &[f64],
        seed: &mut [f64],
        grad_u: &mut [f64],
        mut guard: impl FnMut(GateId, f64),
    ) {
        let (group_weights, set_weights) = softmax.split_at(self.operands.len());
        for (j, g) in seed.iter_mut().enumerate().take(self.reachable) {
            let g = std::mem::take(g);
            if g == 0.0 {
                continue;
            }
            for k in self.groups(j) {
                let ge = g * group_weights[k];
                if ge != 0.0 {
                    grad_u[self.operands[k].index()] += ge;
                    guard(self.gates[k], ge);
                }
            }
        }
        seed[self.reachable..].fill(0.0);
        for i in (0..self.set_start.len() - 1).rev() {
            let g = std::mem::take(&mut grad_u[self.states + i]);
            if g == 0.0 {
                continue;
            }
            let range = self.set_start[i] as usize..self.set_start[i + 1] as usize;
            for (o, &w) in self.set_operands[range.clone()].iter().zip(&set_weights[range]) {
                grad_u[o.index()] += g * w;
            }
        }
    }
}

/// e^((t - m)/tau), 0 for a 0~ term (and when every term is 0~, m = -inf).
#[inline(always)]
fn scaled_exp(tau: f64, t: f64, m: f64) -> f64 {
    let e = exp((t - m) * (1.0 / tau));
    if t == f64::NEG_INFINITY {
        0.0
    } else {
        e
    }
}

/// m + tau ln(total), 0~ when every term was 0~ (m = -inf, total 0). `total` >= 1
/// otherwise: the largest term contributes e^0.
#[inline(always)]
fn finish(tau: f64, m: f64, total: f64) -> f64 {
    let sum = m + tau * ln_1p(total - 1.0);
    if m == f64::NEG_INFINITY {
        m
    } else {
        sum
    }
}

/// One log-sum-exp of `terms`, its softmax weights into `weights`.
#[inline(always)]
fn sum_one(tau: f64, terms: &[f64], weights: &mut [f64]) -> f64 {
    let m = largest(terms);
    for (w, &t) in weights.iter_mut().zip(terms) {
        *w = scaled_exp(tau, t, m);
    }
    let total: f64 = weights.iter().sum();
    let scale = if total > 0.0 { 1.0 / total } else { 0.0 };
    for w in weights.iter_mut() {
        *w *= scale;
    }
    finish(tau, m, total)
}

/// The largest of `terms`, -inf for none.
#[inline(always)]
fn largest(terms: &[f64]) -> f64 {
    terms.iter().fold(f64::NEG_INFINITY, |m, &t| if t > m { t } else { m })
}
