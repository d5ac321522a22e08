//! The step for N trajectories at once: every row entry is an array of one value per
//! trajectory, so each gather becomes a contiguous load and each (+) and (x) one
//! vector operation. `advance` is this step with one lane; the batch forms take
//! `LANES`. The operations and their order are the same for every lane count, so each
//! lane's row is the one a single trajectory's step computes, to the bit.

use super::layout::Group;
use super::{masked, Recursion};
use crate::semiring::Semiring;
#[cfg(target_arch = "x86_64")]
use crate::simd_dispatch::has_avx2;

/// Trajectories a lane group holds: four f64 fill an AVX2 register.
pub(crate) const LANES: usize = 4;

/// One value per lane.
pub(crate) type Lanes = [f64; LANES];

#[inline(always)]
fn add<S: Semiring, const N: usize>(s: &S, x: [f64; N], y: [f64; N]) -> [f64; N] {
    std::array::from_fn(|l| s.add(x[l], y[l]))
}

#[inline(always)]
fn mul<S: Semiring, const N: usize>(s: &S, x: [f64; N], y: [f64; N]) -> [f64; N] {
    std::array::from_fn(|l| s.mul(x[l], y[l]))
}

/// A row of values as a row of one-lane entries.
#[inline(always)]
pub(super) fn one_lane(values: &[f64]) -> &[[f64; 1]] {
    // SAFETY: [f64; 1] has the size, alignment and validity of f64, so the slice of
    // len values is a slice of len one-lane arrays.
    unsafe { std::slice::from_raw_parts(values.as_ptr().cast(), values.len()) }
}

/// `one_lane` for writing.
#[inline(always)]
pub(super) fn one_lane_mut(values: &mut [f64]) -> &mut [[f64; 1]] {
    // SAFETY: as in `one_lane`; the borrow is the input's, exclusive.
    unsafe { std::slice::from_raw_parts_mut(values.as_mut_ptr().cast(), values.len()) }
}

impl Recursion {
    /// `advance` lane by lane: `row` holds f in its first `states` entries, `a` a
    /// step's guard weights (padded to a power of two), `next` receives f^T A.
    pub fn advance_lanes<S: Semiring>(&self, s: &S, row: &mut [Lanes], a: &[Lanes], next: &mut [Lanes]) {
        #[cfg(target_arch = "x86_64")]
        if has_avx2() {
            // SAFETY: the CPU has AVX2 (checked), all that the copy requires.
            return unsafe { self.advance_lanes_avx2(s, row, a, next) };
        }
        self.advance_lanes_body(s, row, a, next)
    }

    /// `advance_lanes_body` compiled for AVX2 (`crate::simd_dispatch`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn advance_lanes_avx2<S: Semiring>(&self, s: &S, row: &mut [Lanes], a: &[Lanes], next: &mut [Lanes]) {
        self.advance_lanes_body(s, row, a, next)
    }

    /// The step over rows of N-lane entries (see `Recursion::advance`).
    #[inline(always)]
    pub(super) fn advance_lanes_body<S: Semiring, const N: usize>(
        &self,
        s: &S,
        row: &mut [[f64; N]],
        a: &[[f64; N]],
        next: &mut [[f64; N]],
    ) {
        let mask = self.u_mask;
        let row = &mut row[..=mask];
        let (a, a_mask) = masked(a);
        for (i, span) in self.set_start.windows(2).enumerate() {
            let operands = &self.set_operands[span[0] as usize..span[1] as usize];
            let (first, rest) = operands.split_first().expect("a source set has two or more operands");
            let sum = rest.iter().fold(row[first.index() & mask], |acc, &m| add(s, acc, row[m.index() & mask]));
            row[(self.states + i) & mask] = sum;
        }
        let u = &*row;
        let next = &mut next[..self.states];
        let term = |g: Group| mul(s, u[g.operand.index() & mask], a[g.guard.index() & a_mask]);
        for (slot, &g) in next.iter_mut().zip(&self.folds.first) {
            *slot = term(g);
        }
        for run in &self.folds.runs {
            let (t, o, len) = (run.target.index(), run.operand.index(), run.len as usize);
            let weight = a[run.guard.index() & a_mask];
            for (slot, &x) in next[t..t + len].iter_mut().zip(&u[o..o + len]) {
                *slot = mul(s, x, weight);
            }
        }
        for &(t, g) in &self.folds.gathers {
            next[t.index()] = term(g);
        }
        if s.is_selective() {
            for &(i, [one, two]) in &self.folds.pairs {
                let slot = &mut next[i.index()];
                *slot = add(s, *slot, add(s, term(one), term(two)));
            }
            for &(i, g) in &self.folds.singles {
                let slot = &mut next[i.index()];
                *slot = add(s, *slot, term(g));
            }
        } else {
            for &(i, g) in &self.folds.more {
                let slot = &mut next[i.index()];
                *slot = add(s, *slot, term(g));
            }
        }
        next[self.reachable..].fill([s.zero(); N]);
    }
}
