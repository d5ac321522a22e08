//! Sums of products on top of the diagram store: cubes, the question "does this cube
//! imply f" that widening and the redundancy pass ask, and the irredundant cover by
//! ISOP (what people and the JSON read). The Blake canonical form is in `primes`, the
//! cover picked greedily from it in `greedy`.

use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

use super::{Cube, Dd, Literal, NodeId, NodeLimitExceeded};

/// ISOP's results per (lower, upper) pair, and the literals its covers may still hold
/// (each result is kept, so they add up).
struct IsopMemo {
    done: HashMap<(NodeId, NodeId), (Vec<Cube>, NodeId)>,
    literals_left: usize,
    exhausted: bool,
}

impl IsopMemo {
    fn new(max_literals: usize) -> IsopMemo {
        IsopMemo { done: HashMap::default(), literals_left: max_literals, exhausted: false }
    }
}

impl Dd {
    /// Whether the cube (literals in increasing variable order) implies the 0/1
    /// diagram `f`.
    pub fn cube_implies(&mut self, cube: &[Literal], f: NodeId) -> bool {
        self.cube_implies_either(cube, f, NodeId::FALSE)
    }

    /// Whether the cube implies `a | b`, without building the disjunction.
    ///
    /// A depth-first search for an assignment within the cube that falsifies both:
    /// it stops at the first one, so every subproblem it finished before then held.
    /// Remembering those bounds the search by the (node, node, cube position) triples
    /// it meets, not by the paths through them, which grow exponentially in a
    /// product of clauses (`G !(box1 | ... | box6)` spent 80% of its compile time
    /// walking the same sub-diagrams again).
    pub fn cube_implies_either(&mut self, cube: &[Literal], a: NodeId, b: NodeId) -> bool {
        let mut held = std::mem::take(&mut self.held);
        // Most queries end before remembering anything; clearing costs the capacity.
        if !held.is_empty() {
            held.clear();
        }
        let holds = self.implies_either(cube, 0, a, b, &mut held);
        self.held = held;
        holds
    }

    fn implies_either(
        &self,
        cube: &[Literal],
        mut at: usize,
        mut a: NodeId,
        mut b: NodeId,
        held: &mut HashSet<(NodeId, NodeId, usize)>,
    ) -> bool {
        // Down the literals the cube fixes without recursion: one path, nothing to
        // remember (remembering every step cost more than walking: parity guards +44%).
        loop {
            if a == NodeId::TRUE || b == NodeId::TRUE {
                return true;
            }
            if a == NodeId::FALSE && b == NodeId::FALSE {
                return false;
            }
            // Leaves sort after nodes, so `a` is a node and `b` a node or FALSE.
            if a > b {
                std::mem::swap(&mut a, &mut b);
            }
            let node_a = self.nodes[a.0 as usize];
            let v = if b.is_leaf() { node_a.var } else { node_a.var.min(self.nodes[b.0 as usize].var) };
            // Literals over variables above `v` constrain nothing either diagram reads.
            while at < cube.len() && cube[at].var < v {
                at += 1;
            }
            let (a0, a1) = if node_a.var == v { (node_a.lo, node_a.hi) } else { (a, a) };
            let (b0, b1) = self.cofactors(b, v);
            match cube.get(at) {
                Some(l) if l.var == v => {
                    (a, b) = if l.positive { (a1, b1) } else { (a0, b0) };
                    at += 1;
                }
                _ => {
                    let key = (a, b, at);
                    if !held.is_empty() && held.contains(&key) {
                        return true;
                    }
                    let holds =
                        self.implies_either(cube, at, a0, b0, held) && self.implies_either(cube, at, a1, b1, held);
                    if holds {
                        held.insert(key);
                    }
                    return holds;
                }
            }
        }
    }

    /// An irredundant sum of prime implicants of the 0/1 diagram `f`: Minato-Morreale
    /// ISOP, then each cube widened to a prime and redundant cubes dropped, so that
    /// no product and no literal can be removed.
    #[cfg(test)]
    pub fn irredundant_cover(&mut self, f: NodeId) -> Result<Vec<Cube>, NodeLimitExceeded> {
        self.irredundant_cover_within(f, NodeId::FALSE)
    }

    /// `irredundant_cover`, or `None` once the covers it makes on the way pass
    /// `max_literals` literals (a cube counting one more): a diagram of a few thousand
    /// nodes can have a cover of millions of cubes, which no node limit sees.
    pub fn irredundant_cover_bounded(
        &mut self,
        f: NodeId,
        max_literals: usize,
    ) -> Result<Option<Vec<Cube>>, NodeLimitExceeded> {
        self.cover(f, NodeId::FALSE, max_literals)
    }

    /// An irredundant cover of `f` where the letters of `absent` are don't-cares: its
    /// products are primes of `f | absent`, together they hold on every letter of
    /// `f`, and none can lose a product or a literal and keep that (semantics.md
    /// section 1). Every product holds a letter of `f`. For `absent` FALSE this is
    /// `irredundant_cover`.
    pub fn irredundant_cover_within(&mut self, f: NodeId, absent: NodeId) -> Result<Vec<Cube>, NodeLimitExceeded> {
        Ok(self.cover(f, absent, usize::MAX)?.expect("no literal budget to pass"))
    }

    fn cover(
        &mut self,
        f: NodeId,
        absent: NodeId,
        max_literals: usize,
    ) -> Result<Option<Vec<Cube>>, NodeLimitExceeded> {
        let upper = self.or(f, absent)?;
        let mut memo = IsopMemo::new(max_literals);
        let mut cubes = match self.isop(f, upper, &mut memo) {
            Ok((cubes, _)) => cubes,
            Err(_) if memo.exhausted => return Ok(None),
            Err(e) => return Err(e),
        };
        let mut widened = false;
        for cube in cubes.iter_mut() {
            let mut i = 0;
            while i < cube.len() {
                let mut wider = cube.clone();
                wider.remove(i);
                if self.cube_implies(&wider, upper) {
                    *cube = wider;
                    widened = true;
                } else {
                    i += 1;
                }
            }
        }
        cubes.sort();
        cubes.dedup();
        // The ISOP is irredundant: each cube holds a letter of f that no other cube
        // holds (Minato). Where no cube was widened and f holds no don't-care, that
        // letter is outside `absent` too, so the redundancy pass would keep every cube:
        // no cover of the 47 specs' 23 840 was widened or lost a cube there, and
        // anyorder_6007 spent 50 of its 130 ms on the pass.
        if !widened && self.and(f, absent)? == NodeId::FALSE {
            return Ok(Some(cubes));
        }
        self.drop_redundant(cubes, absent).map(Some)
    }

    /// Drops, in order, each cube that the kept ones before it, those after it and
    /// `absent` cover.
    pub(super) fn drop_redundant(&mut self, cubes: Vec<Cube>, absent: NodeId) -> Result<Vec<Cube>, NodeLimitExceeded> {
        // Greedy, in order: a cube goes if the cubes kept before it and all those after
        // it cover it. Those after are one suffix disjunction each, built once from the
        // end, and those kept grow by one; so n cubes cost O(n) disjunctions, not n^2,
        // and the two are tested without building their union (for n single literals
        // that union is a new chain of i nodes at every step i).
        let mut after = vec![absent; cubes.len() + 1];
        for i in (0..cubes.len()).rev() {
            let c = self.cube(&cubes[i])?;
            after[i] = self.or(c, after[i + 1])?;
        }
        let mut kept_before = NodeId::FALSE;
        let mut kept = Vec::with_capacity(cubes.len());
        for (i, cube) in cubes.into_iter().enumerate() {
            if !self.cube_implies_either(&cube, kept_before, after[i + 1]) {
                let c = self.cube(&cube)?;
                kept_before = self.or(kept_before, c)?;
                kept.push(cube);
            }
        }
        Ok(kept)
    }

    /// `isop(lower & !other, upper)`: the part of one cofactor's lower bound that the
    /// other cofactor's upper bound does not cover. When `upper` is true that call
    /// only asks whether the part is empty, which needs no diagram: a disjunction of n
    /// atoms built the negation of every suffix, n^2 / 2 nodes, to learn that.
    fn isop_branch(
        &mut self,
        lower: NodeId,
        other: NodeId,
        upper: NodeId,
        memo: &mut IsopMemo,
    ) -> Result<(Vec<Cube>, NodeId), NodeLimitExceeded> {
        if upper == NodeId::TRUE {
            return Ok(if self.implies(lower, other) {
                (Vec::new(), NodeId::FALSE)
            } else {
                (vec![Vec::new()], NodeId::TRUE)
            });
        }
        let not_other = self.not(other)?;
        let part = self.and(lower, not_other)?;
        self.isop(part, upper, memo)
    }

    /// Whether `a` implies `b`, without building `a & !b`: as in `implies_either`,
    /// the search ends at the first counterexample, so the pairs it finished held.
    pub fn implies(&self, a: NodeId, b: NodeId) -> bool {
        self.implies_pair(a, b, &mut HashSet::default())
    }

    fn implies_pair(&self, a: NodeId, b: NodeId, held: &mut HashSet<(NodeId, NodeId)>) -> bool {
        if a == NodeId::FALSE || b == NodeId::TRUE || a == b {
            return true;
        }
        // Canonical diagrams: only the TRUE leaf is a tautology, only FALSE is empty.
        if a == NodeId::TRUE || b == NodeId::FALSE {
            return false;
        }
        if held.contains(&(a, b)) {
            return true;
        }
        let v = self.var(a).min(self.var(b));
        let (a0, a1) = self.cofactors(a, v);
        let (b0, b1) = self.cofactors(b, v);
        let holds = self.implies_pair(a0, b0, held) && self.implies_pair(a1, b1, held);
        if holds {
            held.insert((a, b));
        }
        holds
    }

    fn isop(
        &mut self,
        lower: NodeId,
        upper: NodeId,
        memo: &mut IsopMemo,
    ) -> Result<(Vec<Cube>, NodeId), NodeLimitExceeded> {
        if lower == NodeId::FALSE {
            return Ok((Vec::new(), NodeId::FALSE));
        }
        if upper == NodeId::TRUE {
            return Ok((vec![Vec::new()], NodeId::TRUE));
        }
        if let Some(r) = memo.done.get(&(lower, upper)) {
            return Ok(r.clone());
        }
        let v = self.var(lower).min(self.var(upper));
        let (l0, l1) = self.cofactors(lower, v);
        let (u0, u1) = self.cofactors(upper, v);
        let (c0, r0) = self.isop_branch(l0, u1, u0, memo)?;
        let (c1, r1) = self.isop_branch(l1, u0, u1, memo)?;
        let nr0 = self.not(r0)?;
        let nr1 = self.not(r1)?;
        let rest0 = self.and(l0, nr0)?;
        let rest1 = self.and(l1, nr1)?;
        let lstar = self.or(rest0, rest1)?;
        let ustar = self.and(u0, u1)?;
        let (cs, rs) = self.isop(lstar, ustar, memo)?;
        let mut cubes = Vec::with_capacity(c0.len() + c1.len() + cs.len());
        for (branch, positive) in [(c0, false), (c1, true)] {
            for mut c in branch {
                c.insert(0, Literal { var: v, positive });
                cubes.push(c);
            }
        }
        cubes.extend(cs);
        let literals = cubes.iter().map(|c| c.len() + 1).sum::<usize>();
        if literals > memo.literals_left {
            // Stops the recursion at once; `cover` tells it from a node limit.
            memo.exhausted = true;
            return Err(NodeLimitExceeded(0));
        }
        memo.literals_left -= literals;
        let ite = self.node(v, r0, r1)?;
        let r = self.or(ite, rs)?;
        memo.done.insert((lower, upper), (cubes.clone(), r));
        Ok((cubes, r))
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    fn lit(var: u32, positive: bool) -> Literal {
        Literal { var, positive }
    }

    fn var(dd: &mut Dd, v: u32) -> NodeId {
        dd.node(v, NodeId::FALSE, NodeId::TRUE).unwrap()
    }

    #[test]
    fn consensus_term_is_a_prime_but_not_in_the_cover() {
        // a b | !a c has primes {a b, !a c, b c}; b c is redundant.
        let mut dd = Dd::new(1000);
        let (a, b, c) = (var(&mut dd, 0), var(&mut dd, 1), var(&mut dd, 2));
        let na = dd.not(a).unwrap();
        let ab = dd.and(a, b).unwrap();
        let nac = dd.and(na, c).unwrap();
        let f = dd.or(ab, nac).unwrap();
        let primes = dd.prime_implicants(f, 100).unwrap().unwrap();
        assert_eq!(primes.len(), 3);
        assert!(primes.contains(&vec![lit(1, true), lit(2, true)]));
        let cover = dd.irredundant_cover(f).unwrap();
        assert_eq!(cover.len(), 2);
    }

    /// The function over variables 0..vars (at most 6) whose truth table is `table`:
    /// bit x is its value at the assignment x (bit v of x is variable v).
    pub(in crate::automaton::dd) fn from_table(dd: &mut Dd, table: u64, vars: u32) -> NodeId {
        let mut f = NodeId::FALSE;
        for x in (0..1u64 << vars).filter(|x| table >> x & 1 == 1) {
            let minterm: Vec<Literal> = (0..vars).map(|v| lit(v, x >> v & 1 == 1)).collect();
            let c = dd.cube(&minterm).unwrap();
            f = dd.or(f, c).unwrap();
        }
        f
    }

    /// f at one assignment (bit v of `x` is variable v), by walking the diagram.
    fn eval(dd: &Dd, mut f: NodeId, x: u32) -> bool {
        while !f.is_leaf() {
            let n = dd.nodes[f.0 as usize];
            f = if x >> n.var & 1 == 1 { n.hi } else { n.lo };
        }
        f == NodeId::TRUE
    }

    /// A reproducible stream of 32 random bits per call: the high half of a 64-bit
    /// linear congruential generator's state.
    pub(in crate::automaton::dd) fn random_bits(mut seed: u64) -> impl FnMut() -> u64 {
        move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            seed >> 32
        }
    }

    #[test]
    fn cube_implies_either_agrees_with_every_assignment() {
        const VARS: u32 = 5;
        let mut dd = Dd::new(100_000);
        let mut bits = random_bits(0x2545_f491_4f6c_dd1d);
        let mut next = move || (bits() >> 1) as u32;
        let function = |dd: &mut Dd, table: u32| from_table(dd, table.into(), VARS);
        let (mut held, mut failed, mut implications) = (0, 0, 0);
        for _ in 0..300 {
            // One dense table and one sparse, so that both answers occur often.
            let (ta, tb) = (next() | next(), next() & next());
            let (a, b) = (function(&mut dd, ta), function(&mut dd, tb));
            let (fixed, signs) = (next(), next());
            let cube: Vec<Literal> =
                (0..VARS).filter(|v| fixed >> v & 1 == 0).map(|v| lit(v, signs >> v & 1 == 1)).collect();
            let within = |x: u32| cube.iter().all(|l| (x >> l.var & 1 == 1) == l.positive);
            let expected = (0..1u32 << VARS).filter(|&x| within(x)).all(|x| eval(&dd, a, x) || eval(&dd, b, x));
            assert_eq!(dd.cube_implies_either(&cube, a, b), expected, "cube {cube:?}, tables {ta:#x} {tb:#x}");
            assert_eq!(dd.cube_implies_either(&cube, b, a), expected);
            for (p, q) in [(a, b), (b, a)] {
                let implied = (0..1u32 << VARS).all(|x| !eval(&dd, p, x) || eval(&dd, q, x));
                assert_eq!(dd.implies(p, q), implied, "tables {ta:#x} {tb:#x}");
                implications += implied as usize;
            }
            if expected {
                held += 1
            } else {
                failed += 1
            }
        }
        assert!(held > 30 && failed > 30, "both answers occur: {held} held, {failed} failed");
        assert!(implications > 10 && implications < 590, "both answers occur: {implications} of 600 implications");
    }

    #[test]
    fn an_unwidened_isop_cover_is_one_the_redundancy_pass_keeps_whole() {
        const VARS: u32 = 6;
        let mut dd = Dd::new(1 << 20);
        let mut next = random_bits(0x2545_f491_4f6c_dd1d);
        let mut whole = 0;
        for round in 0..300 {
            let table = next() << 32 | next();
            let dont_care = match round % 3 {
                0 => 0,
                _ => next() & next() & (next() << 32 | next()) & !table,
            };
            let (f, absent) = (from_table(&mut dd, table, VARS), from_table(&mut dd, dont_care, VARS));
            let upper = dd.or(f, absent).unwrap();
            let (mut isop, _) = dd.isop(f, upper, &mut IsopMemo::new(usize::MAX)).unwrap();
            isop.sort();
            let cover = dd.irredundant_cover_within(f, absent).unwrap();
            // Whether widening changed a cube shows in the cover itself.
            if cover == isop {
                whole += 1;
                assert_eq!(dd.drop_redundant(isop.clone(), absent).unwrap(), isop, "{table:#x} within {dont_care:#x}");
            }
            let union = cover.iter().fold(NodeId::FALSE, |u, c| {
                let c = dd.cube(c).unwrap();
                dd.or(u, c).unwrap()
            });
            assert!(dd.implies(f, union) && dd.implies(union, upper), "a cover of {table:#x} within {dont_care:#x}");
        }
        assert!(whole > 30, "some covers are their ISOPs: {whole}");
    }

    /// The ISOP of x_0 | ... | x_1999 adds one node per atom (its cube, then shared
    /// with the chain); negating every suffix, as it once did, took n^2 / 2.
    #[test]
    fn a_wide_disjunction_has_its_isop_in_linearly_many_nodes() {
        let n = 2000;
        let mut dd = Dd::new(2 * n);
        let f = (0..n as u32).rev().fold(NodeId::FALSE, |rest, v| dd.node(v, rest, NodeId::TRUE).unwrap());
        let (cubes, r) = dd.isop(f, f, &mut IsopMemo::new(usize::MAX)).expect("the ISOP fits in 2n nodes");
        assert_eq!(r, f);
        assert_eq!(cubes.len(), n);
        assert!(cubes.iter().enumerate().all(|(i, c)| c == &vec![lit(i as u32, true)]));
        assert!(dd.implies(f, f) && !dd.implies(f, NodeId::FALSE) && dd.implies(NodeId::FALSE, f));
    }

    /// Parity of 10 atoms: a diagram of 19 nodes whose only cover is its 512 minterms.
    #[test]
    fn a_cover_past_its_literal_budget_is_refused_not_built() {
        let mut dd = Dd::new(1 << 20);
        let (mut even, mut odd) = (NodeId::TRUE, NodeId::FALSE);
        for v in (0..10).rev() {
            let (e, o) = (dd.node(v, even, odd).unwrap(), dd.node(v, odd, even).unwrap());
            (even, odd) = (e, o);
        }
        assert_eq!(dd.irredundant_cover_bounded(odd, 1000).unwrap(), None);
        let cover = dd.irredundant_cover_bounded(odd, usize::MAX).unwrap().expect("no budget to pass");
        assert_eq!(cover.len(), 512);
        assert!(cover.iter().all(|c| c.len() == 10));
    }

    #[test]
    fn negated_box_has_one_prime_per_face() {
        let mut dd = Dd::new(1000);
        let mut f = NodeId::TRUE;
        for v in 0..4 {
            let x = var(&mut dd, v);
            f = dd.and(f, x).unwrap();
        }
        let nf = dd.not(f).unwrap();
        assert_eq!(dd.prime_implicants(nf, 100).unwrap().unwrap().len(), 4);
        assert_eq!(dd.irredundant_cover(nf).unwrap().len(), 4);
    }
}
