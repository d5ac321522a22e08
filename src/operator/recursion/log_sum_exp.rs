//! The step for a log-sum-exp (+) (soft-max-plus) in split form. A weight v is kept
//! as e^(v/tau) = m 2^e (`semiring::split_exp`): there (+) is a plain sum and (x) a
//! product, so a step takes no exp and no log. A sum of k terms is brought to the
//! largest term's exponent (a power of two built from bits), added, and its mantissa
//! normalised; each term's share of its sum is its softmax weight, which the forward
//! pass keeps, so the backward pass only multiplies. The exponent carries the range
//! one float lacks: a state far behind the best (e^(-800) at tau 0.01) keeps its
//! weight and its gradient, which e^(v/tau) as one float would lose to underflow.
//! Mathematically this is the pairwise fold's value; the rounding differs by a few
//! ulp of e^(v/tau), that is a few ulp of tau, not of v.

use super::Recursion;
use crate::operator::grow;
use crate::operator::index::GateId;
use crate::semiring::{align, normalize, ZERO_EXPONENT};
#[cfg(target_arch = "x86_64")]
use crate::simd_dispatch::has_avx2;

/// Values in split form, mantissas and exponents side by side.
#[derive(Clone, Copy)]
pub(crate) struct Split<'a> {
    pub m: &'a [f64],
    pub e: &'a [f64],
}

/// `Split` for writing.
pub(crate) struct SplitMut<'a> {
    pub m: &'a mut [f64],
    pub e: &'a mut [f64],
}

/// Scratch for `advance_split`, sized by `Recursion::lse_scratch`.
#[derive(Clone, Debug, Default)]
pub(crate) struct LseScratch {
    mantissas: Vec<f64>,
    exponents: Vec<f64>,
    shift: Vec<f64>,
    top: Vec<f64>,
    total: Vec<f64>,
}

impl Recursion {
    /// Softmax weights a step keeps: one per group, then one per set operand.
    pub fn lse_weights_per_step(&self) -> usize {
        self.operands.len() + self.set_operands.len()
    }

    pub fn lse_scratch(&self, scratch: &mut LseScratch) {
        let n = self.operands.len().max(self.max_set);
        for v in [&mut scratch.mantissas, &mut scratch.exponents, &mut scratch.shift] {
            grow(v, n);
        }
        grow(&mut scratch.top, self.states);
        grow(&mut scratch.total, self.states);
    }

    /// `advance` for (+) = tau ln(e^(a/tau) + e^(b/tau)) and (x) = + in split form:
    /// `row` holds f (each entry e^(f/tau), split) in its first `states` entries and
    /// receives the set sums after them, `a` is the step's guard weights (split),
    /// `next` receives f^T A, and `softmax` each term's softmax weight
    /// (`lse_weights_per_step` entries).
    pub fn advance_split(
        &self,
        row: SplitMut<'_>,
        a: Split<'_>,
        next: SplitMut<'_>,
        softmax: &mut [f64],
        scratch: &mut LseScratch,
    ) {
        #[cfg(target_arch = "x86_64")]
        if has_avx2() {
            // SAFETY: the CPU has AVX2 (checked), all that the copy requires.
            return unsafe { self.advance_split_avx2(row, a, next, softmax, scratch) };
        }
        self.advance_split_body(row, a, next, softmax, scratch)
    }

    /// `advance_split_body` compiled for AVX2 (`crate::simd_dispatch`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn advance_split_avx2(
        &self,
        row: SplitMut<'_>,
        a: Split<'_>,
        next: SplitMut<'_>,
        softmax: &mut [f64],
        scratch: &mut LseScratch,
    ) {
        self.advance_split_body(row, a, next, softmax, scratch)
    }

    #[inline(always)]
    fn advance_split_body(
        &self,
        row: SplitMut<'_>,
        a: Split<'_>,
        next: SplitMut<'_>,
        softmax: &mut [f64],
        scratch: &mut LseScratch,
    ) {
        let (group_weights, set_weights) = softmax.split_at_mut(self.operands.len());
        // Sets in order: a set's operands are states or sets before it.
        for (i, span) in self.set_start.windows(2).enumerate() {
            let range = span[0] as usize..span[1] as usize;
            let operands = &self.set_operands[range.clone()];
            let (m, e) = (&mut scratch.mantissas[..operands.len()], &mut scratch.exponents[..operands.len()]);
            for ((m, e), o) in m.iter_mut().zip(e.iter_mut()).zip(operands) {
                (*m, *e) = (row.m[o.index()], row.e[o.index()]);
            }
            let top = largest(e);
            let weights = &mut set_weights[range];
            for ((w, &m), &e) in weights.iter_mut().zip(m.iter()).zip(e.iter()) {
                *w = align(m, e, top);
            }
            let total: f64 = weights.iter().sum();
            share(weights, total);
            (row.m[self.states + i], row.e[self.states + i]) = normalize(total, top);
        }
        let groups = self.operands.len();
        let (m, e) = (&mut scratch.mantissas[..groups], &mut scratch.exponents[..groups]);
        for (k, (o, g)) in self.operands.iter().zip(&self.guards).enumerate() {
            m[k] = row.m[o.index()] * a.m[g.index()];
            e[k] = row.e[o.index()] + a.e[g.index()];
        }
        // Each target's largest exponent, spread over its groups.
        let (shift, top, total) =
            (&mut scratch.shift[..groups], &mut scratch.top[..self.states], &mut scratch.total[..self.states]);
        for (j, t) in top.iter_mut().enumerate().take(self.reachable) {
            let range = self.groups(j);
            *t = largest(&e[range.clone()]);
            shift[range].fill(*t);
        }
        let weights = &mut group_weights[..groups];
        for (((w, &m), &e), &to) in weights.iter_mut().zip(m.iter()).zip(e.iter()).zip(shift.iter()) {
            *w = align(m, e, to);
        }
        for (j, sum) in total.iter_mut().enumerate().take(self.reachable) {
            *sum = weights[self.groups(j)].iter().sum();
        }
        let targets = next.m.iter_mut().zip(next.e.iter_mut()).zip(top.iter()).zip(total.iter());
        for (((m, e), &t), &sum) in targets.take(self.reachable) {
            (*m, *e) = normalize(sum, t);
        }
        for (j, &sum) in total.iter().enumerate().take(self.reachable) {
            share(&mut weights[self.groups(j)], sum);
        }
        next.m[self.reachable..self.states].fill(0.0);
        next.e[self.reachable..self.states].fill(ZERO_EXPONENT);
    }

    /// Reverse mode of `advance_split` from the weights it kept: adds the adjoint of
    /// f into `grad_u[..states]` (zero on the set part on entry) and reports each
    /// guard's adjoint to `guard`; `seed` is zeroed as it is read, as in `backward`.
    /// Adjoints are of the weights v, not of e^(v/tau): the softmax weights are the
    /// derivatives of a log-sum-exp.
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

/// Terms aligned to their sum's scale, divided by the sum: their softmax weights
/// (all 0 when every term was 0~).
#[inline(always)]
fn share(weights: &mut [f64], total: f64) {
    let scale = if total > 0.0 { 1.0 / total } else { 0.0 };
    for w in weights {
        *w *= scale;
    }
}

/// The largest of `exponents`, -inf for none (0~ terms carry `ZERO_EXPONENT`, so a
/// sum of only them has that exponent, and `normalize` keeps it).
#[inline(always)]
fn largest(exponents: &[f64]) -> f64 {
    exponents.iter().fold(f64::NEG_INFINITY, |m, &t| if t > m { t } else { m })
}
