//! `advance_split` without the per-sum alignment, where a step allows it: the row
//! at one exponent E (entry j is e^(f_j/tau) / 2^E, a plain float) and the guard
//! weights at one exponent A, every product u (x) a is a normal float, and sums
//! are sums of floats. Scaling by powers of two is exact for normal floats, so
//! this computes the split step's mantissas and softmax weights to the bit, each
//! times a power of two; it only refuses (`None`) where a weight would leave the
//! normal floats (a state or guard below 2^-1022 of the step's best), which the
//! split step keeps.

use super::{LseScratch, SumScratch, Sums};
use crate::operator::recursion::{masked, Recursion, Split};
use crate::semiring::{align, normalize};
#[cfg(target_arch = "x86_64")]
use crate::simd_dispatch::has_avx2;

impl Sums {
    /// `add_up` for plain terms `t` (`term_mask + 1` entries): sums into `out`.
    #[inline(always)]
    fn add_up_plain(&self, t: &[f64], weights: &mut [f64], scratch: &mut SumScratch, out: &mut [f64]) {
        let (terms, sums) = (self.lead, self.first.len());
        let (tm, sm) = (self.term_mask, self.sum_mask);
        let t = &t[..=tm];
        let singles = terms..terms + self.singles;
        let ones = t[singles.clone()].iter().zip(weights[singles].iter_mut());
        for (o, (&x, w)) in out[sums..sums + self.singles].iter_mut().zip(ones) {
            *o = x;
            *w = if x > 0.0 { 1.0 } else { 0.0 };
        }
        let total = &mut scratch.total[..=sm];
        for (s, &k) in total.iter_mut().zip(&self.first) {
            *s = t[k as usize & tm];
        }
        for &(j, k) in &self.more {
            total[j as usize & sm] += t[k as usize & tm];
        }
        out[..sums].copy_from_slice(&total[..sums]);
        for s in total.iter_mut() {
            *s = if *s > 0.0 { 1.0 / *s } else { 0.0 };
        }
        for (k, (w, &j)) in weights[..terms].iter_mut().zip(&self.owner).enumerate() {
            *w = t[k & tm] * total[j as usize & sm];
        }
    }
}

impl Recursion {
    /// One step with `row` (f, one entry per state, at one exponent) plain: `a` is
    /// the step's guard weights in split form (the first `guards` columns), `next`
    /// receives f^T A at one exponent, brought to a largest entry in [1, 2), and
    /// `softmax` the softmax weights. Returns how much `next`'s exponent exceeds
    /// `row`'s, or `None` (and `next` and `softmax` in no useful state) where some
    /// weight would not be a normal float.
    pub fn advance_plain(
        &self,
        row: &mut [f64],
        a: Split<'_>,
        guards: usize,
        next: &mut [f64],
        softmax: &mut [f64],
        scratch: &mut LseScratch,
    ) -> Option<f64> {
        #[cfg(target_arch = "x86_64")]
        if has_avx2() {
            // SAFETY: the CPU has AVX2 (checked), all that the copy requires.
            return unsafe { self.advance_plain_avx2(row, a, guards, next, softmax, scratch) };
        }
        self.advance_plain_body(row, a, guards, next, softmax, scratch)
    }

    /// `advance_plain_body` compiled for AVX2 (`crate::simd_dispatch`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn advance_plain_avx2(
        &self,
        row: &mut [f64],
        a: Split<'_>,
        guards: usize,
        next: &mut [f64],
        softmax: &mut [f64],
        scratch: &mut LseScratch,
    ) -> Option<f64> {
        self.advance_plain_body(row, a, guards, next, softmax, scratch)
    }

    #[inline(always)]
    fn advance_plain_body(
        &self,
        row: &mut [f64],
        a: Split<'_>,
        guards: usize,
        next: &mut [f64],
        softmax: &mut [f64],
        scratch: &mut LseScratch,
    ) -> Option<f64> {
        let LseScratch { mantissas: terms, guards: plain, sums, .. } = scratch;
        // The guards at the largest exponent; one below 2^-1022 of it would be lost.
        let scale = a.e[..guards].iter().fold(f64::NEG_INFINITY, |t, &e| if e > t { e } else { t });
        let mut lost = false;
        for ((p, &m), &e) in plain[..guards].iter_mut().zip(&a.m[..guards]).zip(&a.e[..guards]) {
            *p = align(m, e, scale);
            lost |= (m > 0.0) & (*p == 0.0);
        }
        let (group_weights, set_weights) = softmax.split_at_mut(self.operands.len());
        let mask = self.u_mask;
        let row = &mut row[..=mask];
        for (range, layout) in &self.split.levels {
            let operands = self.set_start[range.start] as usize..self.set_start[range.end] as usize;
            for (t, o) in terms.iter_mut().zip(&self.set_operands[operands.clone()]) {
                *t = row[o.index() & mask];
            }
            let places = self.states + range.start..self.states + range.end;
            layout.add_up_plain(terms, &mut set_weights[operands], sums, &mut row[places]);
        }
        let (plain, a_mask) = masked(&plain[..]);
        let groups = self.operands.len();
        for (t, (o, g)) in terms[..groups].iter_mut().zip(self.operands.iter().zip(&self.guards)) {
            let (u, w) = (row[o.index() & mask], plain[g.index() & a_mask]);
            *t = u * w;
            // `&`, not `&&`: no branch, so the loop vectorises.
            lost |= (*t < f64::MIN_POSITIVE) & (u > 0.0) & (w > 0.0);
        }
        self.split.targets.add_up_plain(terms, group_weights, sums, &mut next[..self.reachable]);
        next[self.reachable..self.states].fill(0.0);
        let next = &mut next[..self.states];
        let largest = next.iter().fold(0.0f64, |t, &v| if v > t { v } else { t });
        if largest == 0.0 {
            return (!lost).then_some(scale);
        }
        // Brought to a largest entry in [1, 2): exact unless an entry falls below
        // the normal floats.
        let (_, k) = normalize(largest, 0.0);
        let factor = align(1.0, -k, 0.0);
        for v in next.iter_mut() {
            let before = *v;
            *v *= factor;
            lost |= (before > 0.0) & (*v < f64::MIN_POSITIVE);
        }
        (!lost).then_some(scale + k)
    }
}
