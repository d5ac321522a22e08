//! Guard weights as one shared arithmetic circuit over the semiring. Literals that
//! always occur together, across all guards, are multiplied out once as a block;
//! each guard's Blake canonical form (semantics.md section 2 defines the weight on
//! it) is then factored by distributivity, pulling out the block most products
//! share, and every gate is hash-consed, so a sub-formula shared by several guards
//! is computed once per state `x`. This changes the order of evaluation only, never
//! the value (up to rounding), in any commutative semiring. Literals read the
//! predicate values where the operator's `Tape` leaves them, and their adjoints go
//! straight back there.

use rustc_hash::FxHashMap;

use super::index::{GateId, Slot, SlotLiteral};
use crate::automaton::{Factored, Literal};
use crate::logic::BatchAdjoint;
use crate::semiring::Semiring;
#[cfg(target_arch = "x86_64")]
use crate::simd_dispatch::has_avx2;

mod split;
pub(crate) use split::{SoftAdjoint, SplitRows};

/// A gate; operands are indices of earlier gates.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Gate {
    One,
    /// The predicate whose value is in tape slot `slot`, or its negation.
    Literal {
        slot: Slot,
        positive: bool,
    },
    Sum(GateId, GateId),
    Product(GateId, GateId),
}

/// Gates in topological order.
#[derive(Clone, Debug, Default)]
pub(crate) struct Circuit {
    pub gates: Vec<Gate>,
    index: FxHashMap<Gate, GateId>,
    /// The most literals a product of the weights has, counted with multiplicity:
    /// a weight lies within e^(-degree L / tau) .. e^(degree L / tau) of 1~ times
    /// the number of its products, for literal weights of magnitude at most L.
    degree: u32,
    degrees: Vec<u32>,
}

impl Circuit {
    fn push(&mut self, g: Gate) -> GateId {
        let g = match g {
            Gate::Sum(a, b) if a > b => Gate::Sum(b, a),
            Gate::Product(a, b) if a > b => Gate::Product(b, a),
            g => g,
        };
        if let Some(&i) = self.index.get(&g) {
            return i;
        }
        let i = GateId::new(self.gates.len());
        let degree = match g {
            Gate::One => 0,
            Gate::Literal { .. } => 1,
            Gate::Sum(a, b) => self.degrees[a.index()].max(self.degrees[b.index()]),
            Gate::Product(a, b) => self.degrees[a.index()] + self.degrees[b.index()],
        };
        self.degree = self.degree.max(degree);
        self.degrees.push(degree);
        self.gates.push(g);
        self.index.insert(g, i);
        i
    }

    fn literal(&mut self, l: SlotLiteral) -> GateId {
        self.push(Gate::Literal { slot: l.slot, positive: l.positive })
    }

    /// Adds the weight of a sum of products (non-empty, no product inside another)
    /// and returns its gate.
    #[cfg(test)]
    pub fn add_sum_of_products(&mut self, cubes: &[Vec<SlotLiteral>]) -> GateId {
        self.add_guards(&[cubes])[0]
    }

    /// Adds the weights of several guards, each a sum of products as above, and
    /// returns their gates. Literals that occur in exactly the same products of all
    /// the guards (phi2: the four sides of a box) form a block, multiplied out once
    /// and then used like a single literal; so "in RED" is one gate wherever RED's
    /// sides appear, which per-guard factoring could not share.
    pub fn add_guards(&mut self, guards: &[&[Vec<SlotLiteral>]]) -> Vec<GateId> {
        let mut occurrences: FxHashMap<SlotLiteral, Vec<(u32, u32)>> = FxHashMap::default();
        for (g, cubes) in guards.iter().enumerate() {
            for (c, cube) in cubes.iter().enumerate() {
                for l in cube {
                    occurrences.entry(*l).or_default().push((g as u32, c as u32));
                }
            }
        }
        let mut by_occurrence: FxHashMap<&[(u32, u32)], Vec<SlotLiteral>> = FxHashMap::default();
        for (l, places) in &occurrences {
            by_occurrence.entry(places.as_slice()).or_default().push(*l);
        }
        let mut blocks: Vec<Vec<SlotLiteral>> = by_occurrence.into_values().collect();
        for b in blocks.iter_mut() {
            b.sort();
        }
        blocks.sort();
        let mut block_of: FxHashMap<SlotLiteral, u32> = FxHashMap::default();
        for (i, b) in blocks.iter().enumerate() {
            block_of.extend(b.iter().map(|&l| (l, i as u32)));
        }
        let block_gates: Vec<GateId> = blocks
            .iter()
            .map(|b| {
                let literals = b.iter().map(|&l| self.literal(l)).collect();
                self.product(literals)
            })
            .collect();
        guards
            .iter()
            .map(|cubes| {
                let mut products: Vec<Vec<u32>> = cubes
                    .iter()
                    .map(|cube| {
                        let mut items: Vec<u32> = cube.iter().map(|l| block_of[l]).collect();
                        items.sort_unstable();
                        items.dedup();
                        items
                    })
                    .collect();
                products.sort();
                self.factor(products, &block_gates)
            })
            .collect()
    }

    /// Adds a factored guard's tree as it stands, (x) at each `And` and (+) at each
    /// `Or` (docs/compiler.md section 5), and returns its gate. Operands nest
    /// from the right, as `product` does, so trees that end alike ("outside every
    /// obstacle" after "in RED" or "not in RED") share their inner gates.
    pub fn add_tree(&mut self, tree: &Factored, slot: &dyn Fn(Literal) -> SlotLiteral) -> GateId {
        match tree {
            Factored::Literal(l) => self.literal(slot(*l)),
            Factored::And(parts) => {
                let gates = parts.iter().map(|p| self.add_tree(p, slot)).collect();
                self.product(gates)
            }
            Factored::Or(parts) => {
                let gates: Vec<GateId> = parts.iter().map(|p| self.add_tree(p, slot)).collect();
                match gates.split_last() {
                    // The empty sum, 0~: a product holding a literal and its negation
                    // would do, but the compiler never writes one (a false guard is no
                    // transition).
                    None => panic!("a factored guard holds no empty `Or`: the compiler writes false as no transition"),
                    Some((&last, rest)) => rest.iter().rev().fold(last, |acc, &g| self.push(Gate::Sum(g, acc))),
                }
            }
        }
    }

    /// A product nested from the right, g_0 (x) (g_1 (x) (... (x) g_k)), as `factor`
    /// nests the operands it pulls out: products that end alike (phi2's "in GREEN,
    /// in ORANGE, not BLUE" inside "in RED, in GREEN, ...") then share their inner
    /// gates with each other and with factored guards.
    fn product(&mut self, gates: Vec<GateId>) -> GateId {
        match gates.split_last() {
            None => self.push(Gate::One),
            Some((&last, rest)) => rest.iter().rev().fold(last, |acc, &g| self.push(Gate::Product(g, acc))),
        }
    }

    /// The sum of `products`, each a sorted list of blocks (`block_gates[i]` is block
    /// i's gate), factored by pulling out the block that most products share.
    fn factor(&mut self, products: Vec<Vec<u32>>, block_gates: &[GateId]) -> GateId {
        let gates_of = |items: &[u32]| items.iter().map(|&i| block_gates[i as usize]).collect::<Vec<GateId>>();
        if products.len() == 1 {
            return self.product(gates_of(&products[0]));
        }
        let mut counts: FxHashMap<u32, usize> = FxHashMap::default();
        for p in &products {
            for &i in p {
                *counts.entry(i).or_default() += 1;
            }
        }
        let best =
            counts.iter().filter(|(_, &n)| n >= 2).max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0))).map(|(&i, _)| i);
        let Some(item) = best else {
            let mut gates = products.iter().map(|p| self.product(gates_of(p)));
            let first = gates.next().expect("at least two products");
            let rest: Vec<GateId> = gates.collect();
            return rest.into_iter().fold(first, |acc, g| self.push(Gate::Sum(acc, g)));
        };
        let (with, without): (Vec<Vec<u32>>, Vec<Vec<u32>>) = products.into_iter().partition(|p| p.contains(&item));
        let quotient: Vec<Vec<u32>> =
            with.into_iter().map(|p| p.into_iter().filter(|&x| x != item).collect()).collect();
        let pulled = block_gates[item as usize];
        let inner = self.factor(quotient, block_gates);
        let factored = if matches!(self.gates[inner.index()], Gate::One) {
            pulled
        } else {
            self.push(Gate::Product(pulled, inner))
        };
        if without.is_empty() {
            factored
        } else {
            let rest = self.factor(without, block_gates);
            self.push(Gate::Sum(factored, rest))
        }
    }

    /// Gate values at one state: `slots` are the tape's values there.
    pub fn eval<S: Semiring>(&self, s: &S, margin: f64, slots: &[f64], values: &mut [f64]) {
        for (i, g) in self.gates.iter().enumerate() {
            values[i] = match *g {
                Gate::One => s.one(),
                Gate::Literal { slot, positive } => {
                    let m = slots[slot.index()];
                    s.literal(if positive { m - margin } else { -m - margin })
                }
                Gate::Sum(a, b) => s.add(values[a.index()], values[b.index()]),
                Gate::Product(a, b) => s.mul(values[a.index()], values[b.index()]),
            };
        }
    }
}

impl Circuit {
    /// Sparse backward at one step `t` from one seeded gate: follows only operands
    /// with a nonzero partial derivative. For max-plus and max-min a sum passes its
    /// seed to the winning operand alone, so this touches one product's literals
    /// instead of every gate of every step. Exact in any semiring (it is the chain
    /// rule along every path); `backward_batch` is the dense alternative. `rows` are
    /// the tape's batch rows (n values per slot), `values` the gates' (`eval_batch`).
    #[allow(clippy::too_many_arguments)]
    pub fn backward_sparse<S: Semiring>(
        &self,
        s: &S,
        margin: f64,
        rows: &[f64],
        n: usize,
        t: usize,
        values: &[f64],
        gate: GateId,
        seed: f64,
        adjoint: &mut BatchAdjoint,
    ) {
        let mut g = gate;
        let mut seed = seed;
        // Walk the winning chain iteratively. A product passes its seed to both
        // operands: a literal operand is finished on the spot, so the walk recurses
        // only where both operands are inner gates (rare: guards are products of
        // literals and sums).
        loop {
            match self.gates[g.index()] {
                Gate::One => return,
                Gate::Literal { slot, positive } => {
                    return Self::seed_literal(s, margin, rows, n, t, slot, positive, seed, adjoint)
                }
                Gate::Sum(a, b) => {
                    let (da, db) = s.d_add(values[a.index() * n + t], values[b.index() * n + t]);
                    match (da != 0.0, db != 0.0) {
                        (false, false) => return,
                        (true, false) => (seed, g) = (seed * da, a),
                        (false, true) => (seed, g) = (seed * db, b),
                        (true, true) => {
                            self.backward_sparse(s, margin, rows, n, t, values, a, seed * da, adjoint);
                            (seed, g) = (seed * db, b);
                        }
                    }
                }
                Gate::Product(a, b) => {
                    let (da, db) = s.d_mul(values[a.index() * n + t], values[b.index() * n + t]);
                    if da == 0.0 && db == 0.0 {
                        return;
                    }
                    let (first, second) = match (self.gates[a.index()], self.gates[b.index()]) {
                        (_, Gate::Literal { .. }) => ((b, db), (a, da)),
                        _ => ((a, da), (b, db)),
                    };
                    match (self.gates[first.0.index()], first.1 != 0.0) {
                        (_, false) => {}
                        (Gate::Literal { slot, positive }, true) => {
                            Self::seed_literal(s, margin, rows, n, t, slot, positive, seed * first.1, adjoint)
                        }
                        (_, true) => {
                            self.backward_sparse(s, margin, rows, n, t, values, first.0, seed * first.1, adjoint)
                        }
                    }
                    if second.1 == 0.0 {
                        return;
                    }
                    (seed, g) = (seed * second.1, second.0);
                }
            }
        }
    }

    /// Adds a literal's adjoint into its predicate's tape row.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn seed_literal<S: Semiring>(
        s: &S,
        margin: f64,
        rows: &[f64],
        n: usize,
        t: usize,
        slot: Slot,
        positive: bool,
        seed: f64,
        adjoint: &mut BatchAdjoint,
    ) {
        let m = rows[slot.index() * n + t];
        let d = if positive { s.d_literal(m - margin) } else { -s.d_literal(-m - margin) };
        if d != 0.0 {
            adjoint.add(slot.index(), t, seed * d);
        }
    }
}

impl Circuit {
    /// Gate values at every step: `rows` are the tape's batch rows (n values per
    /// slot); `out` receives one row per gate (at least `gates.len() * n` values).
    /// A log-sum-exp (+) goes through `eval_batch_split` instead, which keeps what
    /// the backward pass needs without an exp per sum.
    pub fn eval_batch<S: Semiring>(&self, s: &S, margin: f64, rows: &[f64], n: usize, out: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if has_avx2() {
            // SAFETY: the CPU has AVX2 (checked), all that `eval_rows_avx2` requires.
            return unsafe { self.eval_rows_avx2(s, margin, rows, n, out) };
        }
        self.eval_rows(s, margin, rows, n, out)
    }

    /// `eval_rows` compiled for AVX2 (`crate::simd_dispatch`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn eval_rows_avx2<S: Semiring>(&self, s: &S, margin: f64, rows: &[f64], n: usize, out: &mut [f64]) {
        self.eval_rows(s, margin, rows, n, out)
    }

    #[inline(always)]
    fn eval_rows<S: Semiring>(&self, s: &S, margin: f64, rows: &[f64], n: usize, values: &mut [f64]) {
        for (i, g) in self.gates.iter().enumerate() {
            let (before, rest) = values.split_at_mut(i * n);
            let out = &mut rest[..n];
            let row = |j: GateId| &before[j.index() * n..(j.index() + 1) * n];
            match *g {
                Gate::One => out.fill(s.one()),
                Gate::Literal { slot, positive } => {
                    let m = &rows[slot.index() * n..(slot.index() + 1) * n];
                    if positive {
                        for (o, &v) in out.iter_mut().zip(m) {
                            *o = s.literal(v - margin);
                        }
                    } else {
                        for (o, &v) in out.iter_mut().zip(m) {
                            *o = s.literal(-v - margin);
                        }
                    }
                }
                Gate::Sum(a, b) => {
                    for ((o, &x), &y) in out.iter_mut().zip(row(a)).zip(row(b)) {
                        *o = s.add(x, y);
                    }
                }
                Gate::Product(a, b) => {
                    for ((o, &x), &y) in out.iter_mut().zip(row(a)).zip(row(b)) {
                        *o = s.mul(x, y);
                    }
                }
            }
        }
    }

    /// The batch form of `backward`: `gate_adjoint` holds seeds per gate row and is
    /// consumed; each literal's adjoint at every step is added into its tape row.
    /// With `soft` (a log-sum-exp (+), `eval_batch_split`), `values` are the split
    /// form's mantissas, 0 exactly where a weight is 0~.
    #[allow(clippy::too_many_arguments)]
    pub fn backward_batch<S: Semiring>(
        &self,
        s: &S,
        margin: f64,
        rows: &[f64],
        n: usize,
        values: &[f64],
        soft: Option<SoftAdjoint<'_>>,
        gate_adjoint: &mut [f64],
        adjoint: &mut BatchAdjoint,
    ) {
        #[cfg(target_arch = "x86_64")]
        if has_avx2() {
            // SAFETY: the CPU has AVX2 (checked), all that the copy requires.
            return unsafe { self.backward_rows_avx2(s, margin, rows, n, values, soft, gate_adjoint, adjoint) };
        }
        self.backward_rows(s, margin, rows, n, values, soft, gate_adjoint, adjoint)
    }

    /// `backward_rows` compiled for AVX2 (`crate::simd_dispatch`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn backward_rows_avx2<S: Semiring>(
        &self,
        s: &S,
        margin: f64,
        rows: &[f64],
        n: usize,
        values: &[f64],
        soft: Option<SoftAdjoint<'_>>,
        gate_adjoint: &mut [f64],
        adjoint: &mut BatchAdjoint,
    ) {
        self.backward_rows(s, margin, rows, n, values, soft, gate_adjoint, adjoint)
    }

    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn backward_rows<S: Semiring>(
        &self,
        s: &S,
        margin: f64,
        rows: &[f64],
        n: usize,
        values: &[f64],
        soft: Option<SoftAdjoint<'_>>,
        gate_adjoint: &mut [f64],
        adjoint: &mut BatchAdjoint,
    ) {
        for i in (0..self.gates.len()).rev() {
            let (before, rest) = gate_adjoint.split_at_mut(i * n);
            let g = &rest[..n];
            if g.iter().all(|&x| x == 0.0) {
                continue;
            }
            let val = |j: GateId| &values[j.index() * n..(j.index() + 1) * n];
            match self.gates[i] {
                Gate::One => {}
                Gate::Literal { slot, positive } => {
                    let m = &rows[slot.index() * n..(slot.index() + 1) * n];
                    let d = adjoint.row_mut(slot.index());
                    for t in 0..n {
                        d[t] += if positive {
                            g[t] * s.d_literal(m[t] - margin)
                        } else {
                            -g[t] * s.d_literal(-m[t] - margin)
                        };
                    }
                }
                Gate::Sum(a, b) | Gate::Product(a, b) => {
                    let sum = matches!(self.gates[i], Gate::Sum(..));
                    let (va, vb) = (val(a), val(b));
                    // Both operands are earlier rows; split so that both can be written.
                    let (lo_row, hi_row) = (a.min(b).index(), a.max(b).index());
                    let (first, second) = before.split_at_mut(hi_row * n);
                    let r_lo = &mut first[lo_row * n..(lo_row + 1) * n];
                    let r_hi = &mut second[..n];
                    let a_is_lo = a.index() == lo_row;
                    if let Some(soft) = soft {
                        let (w, v) = (&soft.sum_weights[i * n..(i + 1) * n], &values[i * n..(i + 1) * n]);
                        let (ra, rb) = if a_is_lo { (r_lo, r_hi) } else { (r_hi, r_lo) };
                        split::soft_adjoint(sum, a == b, soft.zero_free, (w, v, va, vb), g, ra, rb);
                    } else if a == b {
                        for t in 0..n {
                            let (da, db) = if sum { s.d_add(va[t], vb[t]) } else { s.d_mul(va[t], vb[t]) };
                            r_hi[t] += g[t] * (da + db);
                        }
                    } else {
                        for t in 0..n {
                            let (da, db) = if sum { s.d_add(va[t], vb[t]) } else { s.d_mul(va[t], vb[t]) };
                            let (dl, dh) = if a_is_lo { (da, db) } else { (db, da) };
                            r_lo[t] += g[t] * dl;
                            r_hi[t] += g[t] * dh;
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::semiring::{MaxPlus, SoftMaxPlus};

    fn lit(slot: usize, positive: bool) -> SlotLiteral {
        SlotLiteral { slot: Slot::new(slot), positive }
    }

    fn direct<S: Semiring>(s: &S, cubes: &[Vec<SlotLiteral>], mu: &[f64]) -> f64 {
        cubes
            .iter()
            .map(|c| {
                c.iter().fold(s.one(), |acc, l| {
                    s.mul(acc, s.literal(if l.positive { mu[l.slot.index()] } else { -mu[l.slot.index()] }))
                })
            })
            .fold(s.zero(), |acc, v| s.add(acc, v))
    }

    #[test]
    fn factored_value_equals_the_sum_of_products() {
        // (!p0 | !p1 | !p2 | !p3) & (!p4 | !p5): 8 products sharing literals.
        let mut cubes = Vec::new();
        for a in 0..4 {
            for b in 4..6 {
                cubes.push(vec![lit(a, false), lit(b, false)]);
            }
        }
        let mut c = Circuit::default();
        let out = c.add_sum_of_products(&cubes);
        assert!(c.gates.len() < 8 * 3, "factoring shares gates: {}", c.gates.len());
        let mu = [0.3, -0.2, 0.5, 0.1, 0.7, -0.4];
        let soft = SoftMaxPlus { tau: 0.2 };
        let mut v = vec![0.0; c.gates.len()];
        c.eval(&soft, 0.0, &mu, &mut v);
        assert!((v[out.index()] - direct(&soft, &cubes, &mu)).abs() < 1e-12);
        let mut v = vec![0.0; c.gates.len()];
        c.eval(&MaxPlus, 0.0, &mu, &mut v);
        assert_eq!(v[out.index()], direct(&MaxPlus, &cubes, &mu));
    }

    #[test]
    fn literals_that_always_occur_together_are_multiplied_once_for_all_guards() {
        // a b c always together: G1 = a b c x, G2 = a b c !d + a b c !e, G3 = !a x.
        let (a, b, c, x) = (lit(0, true), lit(1, true), lit(2, true), lit(3, true));
        let g1 = vec![vec![a, b, c, x]];
        let g2 = vec![vec![a, b, c, lit(4, false)], vec![a, b, c, lit(5, false)]];
        let g3 = vec![vec![lit(0, false), x]];
        let mut circuit = Circuit::default();
        let outs = circuit.add_guards(&[&g1, &g2, &g3]);
        // 7 literals, a (b c) once, then one product each for G1 and G3 and
        // (a b c) (!d + !e) for G2; per-guard chains would repeat a b c: 15 gates.
        assert_eq!(circuit.gates.len(), 13);
        let mu = [0.3, -0.2, 0.5, 0.1, 0.7, -0.4];
        let mut v = vec![0.0; circuit.gates.len()];
        circuit.eval(&MaxPlus, 0.0, &mu, &mut v);
        for (cubes, out) in [&g1, &g2, &g3].into_iter().zip(outs) {
            assert_eq!(v[out.index()], direct(&MaxPlus, cubes, &mu));
        }
    }
}
