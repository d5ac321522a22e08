//! The Blake canonical form, all prime implicants of a 0/1 diagram (what weights are
//! defined on, semantics.md section 2), by the Coudert-Madre recursion
//! `primes(f) = primes(f0 & f1) + !v primes(f0) + v primes(f1)`, and its form modulo
//! don't-cares, by the same recursion over pairs (see `kept`).
//!
//! Each product the recursion makes is its top literal put before a product of a
//! cofactor, so products are kept as hash-consed lists in an arena: making one costs a
//! cell, equal products are equal ids, and a node's primes are a list of ids. Cloning
//! vectors of literals at every level was most of the work (anyorder_6002: malloc and
//! free 50% of the compile).

use std::rc::Rc;

use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

use super::{Cube, Dd, Literal, NodeId, NodeLimitExceeded};

/// Implication questions the prime recursion may ask per prime it may return.
const PRIME_QUESTIONS_PER_PRIME: usize = 16;

/// A product in the arena; `EMPTY` is the empty product (`true`).
type ProductId = u32;

const EMPTY: ProductId = u32::MAX;

/// Products as lists: a cell is a literal and the rest of its product, whose variables
/// all come after the literal's. Hash-consed, so a product is one id however it was made.
#[derive(Default)]
struct Products {
    cells: Vec<(Literal, ProductId)>,
    index: HashMap<(Literal, ProductId), ProductId>,
}

impl Products {
    fn cons(&mut self, first: Literal, rest: ProductId) -> ProductId {
        let cells = &mut self.cells;
        *self.index.entry((first, rest)).or_insert_with(|| {
            cells.push((first, rest));
            (cells.len() - 1) as ProductId
        })
    }

    fn cube(&self, mut p: ProductId) -> Cube {
        let mut cube = Vec::new();
        while p != EMPTY {
            let (l, rest) = self.cells[p as usize];
            cube.push(l);
            p = rest;
        }
        cube
    }
}

/// A function u and don't-cares d within it (d implies u): the recursion's subproblem,
/// the primes of u that do not imply d. With d `false`, all of u's primes.
type Pair = (NodeId, NodeId);

/// The bound a prime recursion passed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Passed {
    /// More primes than the limit.
    Limit,
    /// More questions than the budget.
    Budget,
}

/// A pair's primes, or `None` where a bound was passed.
type Primes = Option<Rc<Vec<ProductId>>>;

/// A pair's primes and the questions its own level asked, or `None` past a bound.
type Level = Option<(Rc<Vec<ProductId>>, usize)>;

/// A pair's primes as one recursion made them, what making them asked, and the pairs
/// it recursed into.
struct Made {
    primes: Rc<Vec<ProductId>>,
    questions: usize,
    parts: [Pair; 3],
}

/// The recursion's results, kept in the store across the guards of a compile: the
/// guards of one spec are the diagrams `guard | not-S` of many guards, which share
/// most of their nodes (the exclusions'), and each made them again. Only results are
/// kept, never a `None`: a bound passed depends on the call.
#[derive(Debug, Default)]
pub(super) struct PrimeMemo {
    products: Products,
    made: HashMap<Pair, Made>,
    /// The `limit` the results were made under (each passed it).
    limit: usize,
}

impl std::fmt::Debug for Products {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} product cells", self.cells.len())
    }
}

impl std::fmt::Debug for Made {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} primes", self.primes.len())
    }
}

/// One call's bounds and the pairs it has reached. A pair made in an earlier call is
/// reused, and the questions making it asked are counted again for every pair of its
/// recursion this call has not reached yet: so a call passes its question budget
/// exactly where a call with a fresh memo would, and the same guards are factored.
struct Recursion {
    memo: PrimeMemo,
    in_both: Marks,
    reached: HashSet<Pair>,
    /// `count_reused`'s scratch, kept so that a memo hit allocates nothing.
    stack: Vec<Pair>,
    limit: usize,
    questions: usize,
    /// Whether the call ended on its question budget (not on the limit).
    over_budget: bool,
}

impl Recursion {
    /// Counts the questions of `pair`'s recursion not yet counted in this call; false
    /// when the budget runs out.
    fn count_reused(&mut self, pair: Pair) -> bool {
        self.stack.clear();
        self.stack.push(pair);
        while let Some(n) = self.stack.pop() {
            let Some(made) = self.memo.made.get(&n) else { continue };
            if !self.reached.insert(n) {
                continue;
            }
            let Some(left) = self.questions.checked_sub(made.questions) else {
                self.over_budget = true;
                return false;
            };
            self.questions = left;
            self.stack.extend(made.parts);
        }
        true
    }
}

impl Dd {
    /// The Blake canonical form of `f` with the letters of `absent` as don't-cares
    /// (semantics.md section 2): the primes of `f | absent` that hold a letter of
    /// `f` outside `absent`. `None` if there are more than `limit`, or past
    /// `PRIME_QUESTIONS_PER_PRIME * limit` questions: the recursion asks, for every
    /// product of every cofactor, whether it implies the other cofactor, and a guard
    /// whose every cofactor has hundreds of primes (outside 13 boxes) would otherwise
    /// spend seconds before its count passes the limit.
    pub fn prime_implicants_within(
        &mut self,
        f: NodeId,
        absent: NodeId,
        limit: usize,
    ) -> Result<Option<Vec<Cube>>, NodeLimitExceeded> {
        let upper = self.or(f, absent)?;
        match self.prime_ids((upper, absent), limit)? {
            Ok(ids) => Ok(Some(self.sorted_cubes(&ids))),
            // A part of the pair's primes is past the limit, so all of them are.
            Err(Passed::Limit) => Ok(None),
            Err(Passed::Budget) if absent == NodeId::FALSE => Ok(None),
            // The pairs can ask more than the primes of `upper` alone do (one function
            // with many don't-cares is many pairs): where those are within the bounds,
            // the form is those that do not imply `absent` (a 3-D room of 5 boxes: a
            // guard of 1 707 primes).
            Err(Passed::Budget) => {
                let Ok(ids) = self.prime_ids((upper, NodeId::FALSE), limit)? else { return Ok(None) };
                let mut cubes = self.sorted_cubes(&ids);
                cubes.retain(|c| !self.cube_implies(c, absent));
                Ok(Some(cubes))
            }
        }
    }

    /// Product ids as cubes, sorted.
    fn sorted_cubes(&self, ids: &[ProductId]) -> Vec<Cube> {
        let mut cubes: Vec<Cube> = ids.iter().map(|&p| self.prime_memo.products.cube(p)).collect();
        // Distinct products: the unstable sort's order is the stable one's.
        cubes.sort_unstable();
        cubes
    }

    /// All prime implicants of the 0/1 diagram `f` (its Blake canonical form), sorted,
    /// or `None` past the bounds of `prime_implicants_within`, whose form with no
    /// don't-cares this is.
    #[cfg(test)]
    pub fn prime_implicants(&mut self, f: NodeId, limit: usize) -> Result<Option<Vec<Cube>>, NodeLimitExceeded> {
        self.prime_implicants_within(f, NodeId::FALSE, limit)
    }

    /// `prime_implicants_within` of a pair, as ids of the memo's products, or which
    /// bound was passed.
    fn prime_ids(&mut self, pair: Pair, limit: usize) -> Result<Result<Rc<Vec<ProductId>>, Passed>, NodeLimitExceeded> {
        let mut memo = std::mem::take(&mut self.prime_memo);
        if memo.limit != limit {
            memo = PrimeMemo { limit, ..PrimeMemo::default() };
        }
        let questions = limit.saturating_mul(PRIME_QUESTIONS_PER_PRIME);
        let mut r = Recursion {
            memo,
            in_both: Marks::default(),
            reached: HashSet::default(),
            stack: Vec::new(),
            limit,
            questions,
            over_budget: false,
        };
        let found = self.kept(pair, &mut r);
        self.prime_memo = r.memo;
        Ok(found?.ok_or(if r.over_budget { Passed::Budget } else { Passed::Limit }))
    }

    /// The primes of u that do not imply d, for d within u. With v the top variable
    /// of either and 0, 1 its cofactors, a prime of u is a prime of u0 & u1, or !v p
    /// for a prime p of u0 that does not imply u1, or v p likewise; it does not imply
    /// d when p does not imply d0 & d1, d0 or d1. So the recursion is the primes' own
    /// on the pairs (u0 & u1, d0 & d1), (u0, d0), (u1, d1), and never makes the
    /// primes that lie in the don't-cares: the Blake form of `guard | not-S` can have
    /// thousands where the guard's form modulo not-S has tens (3-D boxes).
    fn kept(&mut self, (u, d): Pair, r: &mut Recursion) -> Result<Primes, NodeLimitExceeded> {
        if u == d {
            return Ok(Some(Rc::new(Vec::new())));
        }
        if u == NodeId::TRUE {
            return Ok(Some(Rc::new(vec![EMPTY])));
        }
        if let Some(made) = r.memo.made.get(&(u, d)) {
            let primes = made.primes.clone();
            return Ok(r.count_reused((u, d)).then_some(primes));
        }
        let v = self.var(u).min(self.var(d));
        let ((u0, u1), (d0, d1)) = (self.cofactors(u, v), self.cofactors(d, v));
        let d_both = self.and(d0, d1)?;
        let Some((primes, questions, parts)) = (if u0 == u1 {
            // Every prime of u leaves v free: it does not imply d when it does not
            // imply d's part that holds for both values of v.
            let pair = (u, d_both);
            let primes = self.kept(pair, r)?;
            primes.map(|p| (p, 0, [pair; 3]))
        } else {
            let parts = [(self.and(u0, u1)?, d_both), (u0, d0), (u1, d1)];
            self.extend_primes(v, parts, r)?.map(|(p, q)| (p, q, parts))
        }) else {
            return Ok(None);
        };
        r.reached.insert((u, d));
        r.memo.made.insert((u, d), Made { primes: primes.clone(), questions, parts });
        Ok(Some(primes))
    }

    /// `kept(u0 & u1, d0 & d1)`, then each prime of (u0, d0) that does not imply u1
    /// after `!v`, and each of (u1, d1) that does not imply u0 after `v`; and the
    /// questions this level asked.
    fn extend_primes(
        &mut self,
        v: u32,
        [both, zero, one]: [Pair; 3],
        r: &mut Recursion,
    ) -> Result<Level, NodeLimitExceeded> {
        let Some(of_both) = self.kept(both, r)? else { return Ok(None) };
        let Some(of_f0) = self.kept(zero, r)? else { return Ok(None) };
        let Some(of_f1) = self.kept(one, r)? else { return Ok(None) };
        let asked = of_f0.len() + of_f1.len();
        let Some(left) = r.questions.checked_sub(asked) else {
            r.over_budget = true;
            return Ok(None);
        };
        r.questions = left;
        // A prime p of u0 implies u1 exactly when it is a prime of u0 & u1 (it implies
        // both; a larger implicant of u0 & u1 would be one of u0); p does not imply d0,
        // so not d0 & d1 either, and then it is a prime of u0 & u1 exactly when it is
        // one of the pair (u0 & u1, d0 & d1). So the question is a lookup among the
        // primes just made, not a walk of u1. The three recursions come first, so
        // that the marks of `of_both` stay while they are read.
        let in_both = r.in_both.mark(&of_both, r.memo.products.cells.len());
        let mut out: Vec<ProductId> = of_both.as_ref().clone();
        for (ps, positive) in [(&of_f0, false), (&of_f1, true)] {
            for &p in ps.iter() {
                if !r.in_both.holds(in_both, p) {
                    out.push(r.memo.products.cons(Literal { var: v, positive }, p));
                }
            }
            if out.len() > r.limit {
                return Ok(None);
            }
        }
        Ok(Some((Rc::new(out), asked)))
    }
}

/// Membership in one list of products at a time, by marking them: a set built and
/// dropped at every level of the recursion cost anyorder_6007 a fifth of its compile.
#[derive(Default)]
struct Marks {
    /// The mark of each product (`EMPTY` at 0, product `p` at `p + 1`).
    of: Vec<u32>,
    last: u32,
}

impl Marks {
    /// Marks `products` (ids below `count`, or `EMPTY`) with a new mark, returned.
    fn mark(&mut self, products: &[ProductId], count: usize) -> u32 {
        if self.last == u32::MAX {
            self.of.fill(0);
            self.last = 0;
        }
        self.last += 1;
        if self.of.len() < count + 1 {
            self.of.resize(count + 1, 0);
        }
        for &p in products {
            self.of[p.wrapping_add(1) as usize] = self.last;
        }
        self.last
    }

    /// Whether `p` carries `mark`.
    fn holds(&self, mark: u32, p: ProductId) -> bool {
        self.of.get(p.wrapping_add(1) as usize) == Some(&mark)
    }
}

#[cfg(test)]
mod tests {
    use super::super::cover::tests::{from_table, random_bits};
    use super::*;

    const VARS: u32 = 5;

    fn table(dd: &mut Dd, bits: u32) -> NodeId {
        from_table(dd, bits.into(), VARS)
    }

    /// The letters of a cube as a truth table.
    fn letters(cube: &[Literal]) -> u32 {
        (0..1u32 << VARS)
            .filter(|m| cube.iter().all(|l| (m >> l.var & 1 == 1) == l.positive))
            .fold(0, |t, m| t | 1 << m)
    }

    /// semantics.md section 2 by enumeration: the cubes that imply f | absent, that no
    /// literal can leave and still do so, and that hold a letter of f outside absent.
    fn blake_within(f: u32, absent: u32) -> Vec<Cube> {
        let upper = f | absent;
        let mut out = Vec::new();
        for code in 0..3u32.pow(VARS) {
            let cube: Cube = (0..VARS)
                .filter_map(|v| match code / 3u32.pow(v) % 3 {
                    0 => None,
                    k => Some(Literal { var: v, positive: k == 2 }),
                })
                .collect();
            let implies = |c: &[Literal]| letters(c) & !upper == 0;
            let prime = implies(&cube)
                && (0..cube.len()).all(|i| {
                    let mut wider = cube.clone();
                    wider.remove(i);
                    !implies(&wider)
                });
            if prime && letters(&cube) & f & !absent != 0 {
                out.push(cube);
            }
        }
        out.sort();
        out
    }

    #[test]
    fn primes_within_dont_cares_are_those_the_definition_lists() {
        let mut dd = Dd::new(1 << 20);
        let mut bits = random_bits(0x853c_49e6_748f_ea9b);
        let mut next = move || bits() as u32;
        let mut kept = 0;
        for round in 0..300 {
            // Some rounds let f and the don't-cares overlap: f's letters there are don't-cares too.
            let (t, d) = (next(), next() & next());
            let dont_care = if round % 3 == 0 { d } else { d & !t };
            let (f, absent) = (table(&mut dd, t), table(&mut dd, dont_care));
            let want = blake_within(t, dont_care);
            let got = dd.prime_implicants_within(f, absent, usize::MAX).unwrap().expect("no limit to pass");
            assert_eq!(got, want, "f {t:#x}, don't-cares {dont_care:#x}");
            kept += got.len();
        }
        assert!(kept > 300, "the functions must have primes to keep: {kept}");
    }

    #[test]
    fn the_limit_counts_the_primes_kept_not_those_in_the_dont_cares() {
        // The don't-cares are parity (16 primes, past a limit of 8) and f is every other
        // letter: f | absent is true, one prime, kept. Then the don't-cares are the
        // parity of x1..x4 and f is x0 outside them: f | absent has 9 primes (8 in the
        // don't-cares), past the limit, and the form modulo the don't-cares is x0.
        let mut dd = Dd::new(1 << 16);
        let parity = (0..1u32 << VARS).filter(|m| m.count_ones() % 2 == 1).fold(0, |t, m| t | 1 << m);
        let (f, absent) = (table(&mut dd, !parity), table(&mut dd, parity));
        assert_eq!(dd.prime_implicants(absent, 8).unwrap(), None);
        assert_eq!(dd.prime_implicants_within(f, absent, 8).unwrap(), Some(vec![Vec::new()]));
        assert_eq!(dd.prime_implicants_within(f, absent, 8).unwrap(), Some(blake_within(!parity, parity)));
        let x0 = (0..1u32 << VARS).filter(|m| m & 1 == 1).fold(0, |t, m| t | 1 << m);
        let high = (0..1u32 << VARS).filter(|m| (m >> 1).count_ones() % 2 == 1).fold(0, |t, m| t | 1 << m);
        let (f, absent) = (table(&mut dd, x0 & !high), table(&mut dd, high));
        let upper = table(&mut dd, x0 | high);
        assert_eq!(dd.prime_implicants(upper, 9).unwrap().map(|p| p.len()), Some(9));
        assert_eq!(dd.prime_implicants(upper, 8).unwrap(), None);
        let want = vec![vec![Literal { var: 0, positive: true }]];
        assert_eq!(blake_within(x0 & !high, high), want);
        assert_eq!(dd.prime_implicants_within(f, absent, 8).unwrap(), Some(want));
    }
}
