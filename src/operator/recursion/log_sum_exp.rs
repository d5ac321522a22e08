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

mod plain;

use super::{masked, Recursion};
use crate::operator::grow;
use crate::operator::index::Row;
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

/// Sums over consecutive runs of terms, laid out for flat loops: sum j adds the
/// terms `first[j]..first[j + 1]`. Each pass over the terms or the sums is one loop,
/// whatever the sums' lengths (per-sum loops of one to eight trips cost more in
/// branches than in arithmetic), and the passes that fold a sum's terms go through
/// `more` column by column (every sum's second term, then every third, ...), so a
/// sum still adds its terms in their order.
#[derive(Clone, Debug, Default)]
pub(super) struct Sums {
    first: Vec<u32>,
    /// The sum each term belongs to, and how many terms the sums of two or more
    /// have (the first `lead`).
    owner: Vec<u32>,
    lead: usize,
    /// (sum, term) for every term but its sum's first, column by column.
    more: Vec<(u32, u32)>,
    /// Scratch rows are padded to powers of two; indices are masked with these, which
    /// the compiler can prove in range.
    term_mask: usize,
    sum_mask: usize,
    /// Sums of two or more terms come first (`first` lists only them); the `singles`
    /// after them have one term each, the terms from `lead` on, in order: such a sum
    /// is its term, normalised, with weight 1 (0 for 0~), and skips the passes above.
    singles: usize,
}

impl Sums {
    /// `starts`: the first term of each sum, then the number of terms.
    fn new(starts: &[u32]) -> Sums {
        let sums = starts.len() - 1;
        let span = |j: usize| starts[j] as usize..starts[j + 1] as usize;
        let owner: Vec<u32> = (0..sums).flat_map(|j| span(j).map(move |_| j as u32)).collect();
        let longest = (0..sums).map(|j| span(j).len()).max().unwrap_or(0);
        let mut more = Vec::new();
        for c in 1..longest {
            more.extend((0..sums).filter(|&j| span(j).len() > c).map(|j| (j as u32, starts[j] + c as u32)));
        }
        let terms = *starts.last().expect("a sum layout has its end") as usize;
        let singles = (0..sums).rev().take_while(|&j| span(j).len() == 1).count();
        let (multi, singles) = match (0..sums - singles).all(|j| span(j).len() >= 2) {
            true => (sums - singles, singles),
            false => (sums, 0),
        };
        let lead = starts[multi] as usize;
        Sums {
            singles,
            owner,
            lead,
            first: starts[..multi].to_vec(),
            more,
            term_mask: terms.next_power_of_two() - 1,
            sum_mask: multi.next_power_of_two() - 1,
        }
    }

    /// Adds up the terms (`m`, `e`: split form, `term_mask + 1` entries) into
    /// `out_m`, `out_e` (one per sum), each term's share of its sum into `weights`.
    #[inline(always)]
    fn add_up(&self, m: &[f64], e: &[f64], weights: &mut [f64], scratch: &mut SumScratch, out: SplitMut<'_>) {
        let (terms, sums) = (self.lead, self.first.len());
        let (tm, sm) = (self.term_mask, self.sum_mask);
        let (m, e) = (&m[..=tm], &e[..=tm]);
        let singles = terms..terms + self.singles;
        let outputs = out.m[sums..sums + self.singles].iter_mut().zip(out.e[sums..sums + self.singles].iter_mut());
        let ones = m[singles.clone()].iter().zip(&e[singles.clone()]).zip(weights[singles].iter_mut());
        for ((om, oe), ((&m, &e), w)) in outputs.zip(ones) {
            (*om, *oe) = normalize(m, e);
            *w = if m > 0.0 { 1.0 } else { 0.0 };
        }
        let (top, total) = (&mut scratch.top[..=sm], &mut scratch.total[..=sm]);
        for (t, &k) in top.iter_mut().zip(&self.first) {
            *t = e[k as usize & tm];
        }
        for &(j, k) in &self.more {
            let (t, x) = (&mut top[j as usize & sm], e[k as usize & tm]);
            *t = if x > *t { x } else { *t };
        }
        let weights = &mut weights[..terms];
        for (k, (w, &j)) in weights.iter_mut().zip(&self.owner).enumerate() {
            *w = align(m[k & tm], e[k & tm], top[j as usize & sm]);
        }
        for (s, &k) in total.iter_mut().zip(&self.first) {
            *s = weights[k as usize];
        }
        for &(j, k) in &self.more {
            total[j as usize & sm] += weights[k as usize];
        }
        let outputs = out.m[..sums].iter_mut().zip(out.e[..sums].iter_mut());
        for ((om, oe), (&s, &t)) in outputs.zip(total.iter().zip(top.iter())) {
            (*om, *oe) = normalize(s, t);
        }
        for s in total.iter_mut() {
            *s = if *s > 0.0 { 1.0 / *s } else { 0.0 };
        }
        for (w, &j) in weights.iter_mut().zip(&self.owner) {
            *w *= total[j as usize & sm];
        }
    }
}

/// How `advance_split` adds up a step: the source sets level by level (a set's
/// operands are states or sets of lower levels), then the targets.
#[derive(Clone, Debug, Default)]
pub(super) struct SplitLayout {
    /// The sets of each level (a range of set numbers) and their sums.
    levels: Vec<(std::ops::Range<usize>, Sums)>,
    targets: Sums,
}

impl SplitLayout {
    /// From the recursion's layout: `set_start` over `set_operands` (row places;
    /// from `states` on, sets), and `incoming` over the groups of the `reachable`
    /// targets.
    pub fn new(
        states: usize,
        reachable: usize,
        set_operands: &[Row],
        set_start: &[u32],
        incoming: &[u32],
    ) -> SplitLayout {
        let sets = set_start.len() - 1;
        let mut level = vec![0usize; sets];
        for i in 0..sets {
            let operands = &set_operands[set_start[i] as usize..set_start[i + 1] as usize];
            level[i] = operands
                .iter()
                .filter(|o| o.index() >= states)
                .map(|o| level[o.index() - states] + 1)
                .max()
                .unwrap_or(0);
        }
        let mut levels = Vec::new();
        let mut lo = 0;
        while lo < sets {
            let hi = lo + level[lo..].iter().take_while(|&&l| l == level[lo]).count();
            let base = set_start[lo];
            let starts: Vec<u32> = set_start[lo..=hi].iter().map(|&s| s - base).collect();
            levels.push((lo..hi, Sums::new(&starts)));
            lo = hi;
        }
        SplitLayout { levels, targets: Sums::new(&incoming[..=reachable]) }
    }

    fn scratch(&self, scratch: &mut LseScratch) {
        let sums = self.levels.iter().map(|(_, s)| s).chain([&self.targets]);
        let (terms, count) = sums.fold((0, 0), |(t, c), s| (t.max(s.term_mask + 1), c.max(s.sum_mask + 1)));
        grow(&mut scratch.mantissas, terms);
        grow(&mut scratch.exponents, terms);
        grow(&mut scratch.sums.top, count);
        grow(&mut scratch.sums.total, count);
    }
}

/// Per-sum scratch of `Sums::add_up`.
#[derive(Clone, Debug, Default)]
struct SumScratch {
    top: Vec<f64>,
    total: Vec<f64>,
}

/// Scratch for `advance_split`, sized by `Recursion::lse_scratch`.
#[derive(Clone, Debug, Default)]
pub(crate) struct LseScratch {
    mantissas: Vec<f64>,
    exponents: Vec<f64>,
    sums: SumScratch,
    /// A step's guard weights at one exponent (`advance_plain`).
    guards: Vec<f64>,
}

impl Recursion {
    /// Softmax weights a step keeps: one per group, then one per set operand.
    pub fn lse_weights_per_step(&self) -> usize {
        self.operands.len() + self.set_operands.len()
    }

    pub fn lse_scratch(&self, scratch: &mut LseScratch) {
        self.split.scratch(scratch);
        let columns = self.guards.iter().map(|g| g.index() + 1).max().unwrap_or(0);
        grow(&mut scratch.guards, Recursion::guard_width(columns));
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
        let mask = self.u_mask;
        let (row_m, row_e) = (&mut row.m[..=mask], &mut row.e[..=mask]);
        let LseScratch { mantissas, exponents, sums, .. } = scratch;
        for (range, layout) in &self.split.levels {
            let operands = self.set_start[range.start] as usize..self.set_start[range.end] as usize;
            for (k, o) in self.set_operands[operands.clone()].iter().enumerate() {
                mantissas[k] = row_m[o.index() & mask];
                exponents[k] = row_e[o.index() & mask];
            }
            let places = self.states + range.start..self.states + range.end;
            let out = SplitMut { m: &mut row_m[places.clone()], e: &mut row_e[places] };
            layout.add_up(mantissas, exponents, &mut set_weights[operands], sums, out);
        }
        let (a_m, a_mask) = masked(a.m);
        let a_e = &a.e[..=a_mask];
        let groups = self.operands.len();
        let (m, e) = (&mut mantissas[..groups], &mut exponents[..groups]);
        for (k, (o, g)) in self.operands.iter().zip(&self.guards).enumerate() {
            m[k] = row_m[o.index() & mask] * a_m[g.index() & a_mask];
            e[k] = row_e[o.index() & mask] + a_e[g.index() & a_mask];
        }
        let targets = SplitMut { m: &mut next.m[..self.reachable], e: &mut next.e[..self.reachable] };
        self.split.targets.add_up(mantissas, exponents, group_weights, sums, targets);
        next.m[self.reachable..self.states].fill(0.0);
        next.e[self.reachable..self.states].fill(ZERO_EXPONENT);
    }

    /// Reverse mode of `advance_split` from the weights it kept: adds the adjoint of
    /// f into `grad_u[..states]` (zero on the set part on entry and on return) and
    /// each guard's adjoint into `grad_a` (by guard column); `seed` is zeroed, as in
    /// `backward`. Adjoints are of the weights v, not of e^(v/tau): the softmax
    /// weights are the derivatives of a log-sum-exp. Flat like the forward pass: one
    /// loop over the groups, then one over each level's set operands.
    pub fn backward_lse(&self, softmax: &[f64], seed: &mut [f64], grad_u: &mut [f64], grad_a: &mut [f64]) {
        let (group_weights, set_weights) = softmax.split_at(self.operands.len());
        let targets = &self.split.targets.owner;
        let (seed, mask) = (&mut seed[..self.states], self.u_mask);
        let grad_u = &mut grad_u[..=mask];
        for (((&j, &w), o), g) in targets.iter().zip(group_weights).zip(&self.operands).zip(&self.guards) {
            let ge = seed[j as usize] * w;
            grad_u[o.index() & mask] += ge;
            grad_a[g.index()] += ge;
        }
        seed.fill(0.0);
        for (range, layout) in self.split.levels.iter().rev() {
            let operands = self.set_start[range.start] as usize..self.set_start[range.end] as usize;
            let members = self.set_operands[operands.clone()].iter().zip(&set_weights[operands]);
            for ((o, &w), &i) in members.zip(&layout.owner) {
                let g = grad_u[(self.states + range.start + i as usize) & mask];
                grad_u[o.index() & mask] += g * w;
            }
            grad_u[self.states + range.start..self.states + range.end].fill(0.0);
        }
    }
}
