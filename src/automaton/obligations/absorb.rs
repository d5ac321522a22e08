//! Absorption with implication inside a junction of obligations: in a disjunction a
//! child that implies another is dropped (`x | (x & y) = x`), in a conjunction a child
//! implied by another. Only keeps the construction small; minimisation reaches the same
//! automaton without it.

use super::{Term, TermId, Terms, FALSE, TRUE};

/// Junctions with more children than this are not searched for absorption, which
/// compares every pair: a conjunction of a million atoms would take hours. Absorption
/// only keeps the construction small; minimisation reaches the same automaton.
const ABSORB_MAX_CHILDREN: usize = 2_000;

/// Junctions with at least this many children filter `absorb`'s pairs by family.
const ABSORB_FILTER_MIN_CHILDREN: usize = 16;

type Family = (u8, TermId, TermId);

/// The families of a junction child's parts, for `absorb`'s filter: sorted, with a
/// 64-bit signature for a quick first test. A constant part (which `implies` relates
/// to everything) turns the filter off for the child.
struct Families {
    sorted: Vec<Family>,
    signature: u64,
    constant: bool,
}

impl Families {
    fn of(terms: &Terms, parts: &[TermId]) -> Families {
        let mut sorted: Vec<Family> = parts.iter().map(|&t| terms.family(t)).collect();
        sorted.sort_unstable();
        sorted.dedup();
        let bit = |&(kind, l, r): &Family| {
            let h = (u64::from(kind) << 58) ^ (u64::from(l) << 29) ^ u64::from(r);
            1u64 << (h.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 58)
        };
        let signature = sorted.iter().fold(0, |s, f| s | bit(f));
        Families { sorted, signature, constant: parts.iter().any(|&t| t == TRUE || t == FALSE) }
    }

    /// Whether every family of `self` is one of `other`'s (or a constant forbids
    /// the conclusion that a pair cannot relate).
    fn within(&self, other: &Families) -> bool {
        if self.constant || other.constant {
            return true;
        }
        if self.signature & !other.signature != 0 {
            return false;
        }
        let mut rest = other.sorted.iter();
        self.sorted.iter().all(|f| rest.any(|g| g == f))
    }
}

impl Terms {
    /// What `implies` looks at to tell two different terms apart: a window operator's
    /// kind and operands, or else the term itself. For a != b, `implies(a, b)` holds
    /// only if both have one family or one of them is a constant.
    fn family(&self, t: TermId) -> Family {
        match *self.get(t) {
            Term::Until(_, l, r) => (1, l, r),
            Term::Release(_, l, r) => (2, l, r),
            _ => (0, t, t),
        }
    }

    /// Whether obligation `a` implies obligation `b`, by rules that are cheap and
    /// sound (never complete): equal terms, constants, and windows of one operator
    /// over the same operands.
    fn implies(&self, a: TermId, b: TermId) -> bool {
        if a == b || b == TRUE || a == FALSE {
            return true;
        }
        match (self.get(a), self.get(b)) {
            (Term::Until(wa, la, ra), Term::Until(wb, lb, rb)) if la == lb && ra == rb => {
                if *la == TRUE && *ra == TRUE {
                    wa.lo >= wb.lo
                } else {
                    wb.contains(*wa)
                }
            }
            (Term::Release(wa, la, ra), Term::Release(wb, lb, rb)) if la == lb && ra == rb => {
                if *la == FALSE && *ra == FALSE {
                    wa.lo <= wb.lo
                } else {
                    wa.contains(*wb)
                }
            }
            _ => false,
        }
    }

    /// The parts of a junction child: its conjuncts inside a disjunction, its
    /// disjuncts inside a conjunction, else itself alone.
    fn parts<'a>(&'a self, t: &'a TermId, conj: bool) -> &'a [TermId] {
        match self.get(*t) {
            Term::And(c) if !conj => c,
            Term::Or(c) if conj => c,
            _ => std::slice::from_ref(t),
        }
    }

    /// Absorption with implication: in a disjunction a child that implies another is
    /// dropped (`x | (x & y) = x`, `F G![0,3] a | F G![0,4] a`-style candidates), in a
    /// conjunction a child implied by another.
    pub(super) fn absorb(&mut self, children: Vec<TermId>, conj: bool) -> Vec<TermId> {
        if children.len() < 2 || children.len() > ABSORB_MAX_CHILDREN {
            return children;
        }
        let dropped = self.absorbed(&children, conj);
        children.into_iter().zip(dropped).filter(|(_, d)| !d).map(|(c, _)| c).collect()
    }

    /// Which of `children` absorption drops.
    fn absorbed(&self, children: &[TermId], conj: bool) -> Vec<bool> {
        let parts: Vec<&[TermId]> = children.iter().map(|c| self.parts(c, conj)).collect();
        // `implies` only holds within a family, so in a wide junction the family sets
        // filter out almost every pair before the part-by-part test (a disjunction of
        // 2 187 conjunctions spent three quarters of its compile time on that test).
        // Narrow ones, the usual kind, are faster without the filter's allocations.
        let families: Option<Vec<Families>> = (children.len() >= ABSORB_FILTER_MIN_CHILDREN)
            .then(|| parts.iter().map(|p| Families::of(self, p)).collect());
        // stronger(i, j): child i implies child j.
        let stronger = |i: usize, j: usize| -> bool {
            if let Some(f) = &families {
                let possible = if conj { f[i].within(&f[j]) } else { f[j].within(&f[i]) };
                if !possible {
                    return false;
                }
            }
            if conj {
                // disjunction sets: every disjunct of i implies some disjunct of j
                parts[i].iter().all(|&a| parts[j].iter().any(|&b| self.implies(a, b)))
            } else {
                // conjunction sets: every conjunct of j is implied by some conjunct of i
                parts[j].iter().all(|&b| parts[i].iter().any(|&a| self.implies(a, b)))
            }
        };
        let mut dropped = vec![false; children.len()];
        for group in self.absorption_groups(children, &parts) {
            for &i in &group {
                for &j in &group {
                    if i == j || dropped[j] || dropped[i] {
                        continue;
                    }
                    // In a conjunction drop the weaker j; in a disjunction the stronger.
                    let (drop, keep) = if conj { (j, i) } else { (i, j) };
                    if stronger(i, j) && !(stronger(j, i) && drop < keep) {
                        dropped[drop] = true;
                    }
                }
            }
        }
        dropped
    }

    /// The children `absorbed` compares pairwise, in groups (each in order): all of
    /// them, unless every child is its own single part. Then `implies` can relate two
    /// only if they are windows of one until or release over the same operands (equal
    /// children are merged and constants gone before), so each such family is a group
    /// and the rest need no test: a disjunction of n `X F^k a` compared n^2 pairs to drop
    /// none, and a chain of nested `F`s made that n^3 per spec.
    fn absorption_groups(&self, children: &[TermId], parts: &[&[TermId]]) -> Vec<Vec<usize>> {
        if parts.iter().any(|p| p.len() != 1) {
            return vec![(0..children.len()).collect()];
        }
        let mut by_family: Vec<(Family, usize)> = children
            .iter()
            .enumerate()
            .map(|(i, &c)| (self.family(c), i))
            .filter(|((kind, ..), _)| *kind != 0)
            .collect();
        by_family.sort_unstable();
        by_family
            .chunk_by(|a, b| a.0 == b.0)
            .filter(|g| g.len() > 1)
            .map(|g| g.iter().map(|&(_, i)| i).collect())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logic::Window;

    fn w(lo: u32, hi: u32) -> Window {
        Window::new(lo, Some(hi))
    }

    #[test]
    fn wide_absorption_still_finds_implications_within_families() {
        let mut t = Terms::new(1000);
        let (a, c) = (t.lit(0, true), t.lit(1, true));
        let f3 = t.until(w(0, 3), TRUE, c);
        let f5 = t.until(w(0, 5), TRUE, c);
        let others: Vec<TermId> = (2..2 + ABSORB_FILTER_MIN_CHILDREN as u32).map(|i| t.lit(i, true)).collect();
        // Each a & b_i & F[0,3] c implies a & F[0,5] c: the windows differ, the
        // families agree, so the filter lets every pair through to `implies`.
        let weak = t.and(vec![a, f5]);
        let mut children: Vec<TermId> = others.iter().map(|&b| t.and(vec![a, b, f3])).collect();
        children.push(weak);
        assert_eq!(t.or(children), weak);
        // a & b_i share a family with each other, and none implies another.
        let pairs: Vec<TermId> = others.iter().map(|&b| t.and(vec![a, b])).collect();
        let either = t.or(pairs);
        assert!(matches!(t.get(either), Term::Or(children) if children.len() == ABSORB_FILTER_MIN_CHILDREN));
    }

    #[test]
    fn families_filter_only_pairs_that_cannot_relate() {
        let mut t = Terms::new(1000);
        let (a, b, c) = (t.lit(0, true), t.lit(1, true), t.lit(2, true));
        let f3 = t.until(w(0, 3), TRUE, c);
        let f5 = t.until(w(0, 5), TRUE, c);
        let small = Families::of(&t, &[a, f3]);
        let large = Families::of(&t, &[a, b, f5]);
        assert!(small.within(&large));
        assert!(!large.within(&small));
        assert!(Families::of(&t, &[b, TRUE]).within(&small), "a constant turns the filter off");
    }
}
