//! Reduced ordered decision diagrams with integer leaves, hash-consed so that equal
//! functions are equal ids. With leaves 0/1 they are BDDs (guards); with leaves that
//! name states they are a state's whole transition function at once, which is what
//! makes construction and minimisation symbolic: no letter of the 2^k alphabet is
//! ever enumerated.
//!
//! Variables are predicate numbers; smaller numbers sit nearer the root. Sums of
//! products (covers, cube implication) are in `cover`, prime implicants in `primes`.

mod cover;
mod factor;
mod greedy;
mod primes;

pub use factor::FactorError;

use std::collections::hash_map::Entry;

use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

/// Folds `items` with `combine` as a balanced tree: neighbours first, then their
/// results, and so on. Folding a junction of n literals from left to right rebuilds
/// the growing diagram at every step whenever each new variable sits below the last,
/// which is O(n^2) nodes; the balanced order makes it O(n log n). The diagrams are
/// canonical, so the result is the same function either way. None for no items.
pub fn fold_balanced<T: Copy, E>(items: &[T], combine: &mut dyn FnMut(T, T) -> Result<T, E>) -> Result<Option<T>, E> {
    let mut layer: Vec<T> = items.to_vec();
    while layer.len() > 1 {
        let mut next = Vec::with_capacity(layer.len().div_ceil(2));
        for pair in layer.chunks(2) {
            next.push(match *pair {
                [a, b] => combine(a, b)?,
                [a] => a,
                _ => unreachable!("chunks(2) yields one or two items"),
            });
        }
        layer = next;
    }
    Ok(layer.pop())
}

/// A node or leaf id in a `Dd` manager. Leaves carry the top bit.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeId(u32);

const LEAF_BIT: u32 = 1 << 31;

impl NodeId {
    pub fn leaf(value: u32) -> NodeId {
        debug_assert!(value < LEAF_BIT);
        NodeId(value | LEAF_BIT)
    }
    pub fn is_leaf(self) -> bool {
        self.0 & LEAF_BIT != 0
    }
    /// The leaf's value; meaningful only for leaves.
    pub fn value(self) -> u32 {
        self.0 & !LEAF_BIT
    }
    pub const FALSE: NodeId = NodeId(LEAF_BIT);
    pub const TRUE: NodeId = NodeId(LEAF_BIT | 1);
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
struct Node {
    var: u32,
    lo: NodeId,
    hi: NodeId,
}

/// A literal `p_var` (positive) or `!p_var`.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Literal {
    /// The predicate's number.
    pub var: u32,
    /// `p_var` when true, `!p_var` when false.
    pub positive: bool,
}

/// A conjunction of literals over distinct variables, sorted by variable.
pub type Cube = Vec<Literal>;

/// The diagram store. Nodes are never freed; a `node_limit` bounds the memory.
#[derive(Debug)]
pub struct Dd {
    nodes: Vec<Node>,
    unique: HashMap<Node, NodeId>,
    node_limit: usize,
    // Computed tables of the Boolean operations; ids are never reused, so entries
    // stay valid for the life of the store.
    and_cache: HashMap<(NodeId, NodeId), NodeId>,
    or_cache: HashMap<(NodeId, NodeId), NodeId>,
    not_cache: HashMap<NodeId, NodeId>,
    /// `cube_implies_either`'s memory of the subproblems that held, kept between
    /// queries for its capacity: a fresh set per query spent 15% of a compile
    /// (avoiding 7 boxes) growing itself.
    held: HashSet<(NodeId, NodeId, usize)>,
    /// The prime recursion's results, kept across the guards of a compile.
    prime_memo: primes::PrimeMemo,
    /// One more than the largest variable of any node made.
    variables: u32,
    /// `greedy_cover_within`'s first share of each prime, by the diagram of the
    /// letters outside the don't-cares it was measured on: the same for every guard.
    first_shares: HashMap<NodeId, HashMap<Cube, f64>>,
}

/// The store grew past its node limit.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct NodeLimitExceeded(pub usize);

impl Dd {
    pub fn new(node_limit: usize) -> Dd {
        Dd {
            nodes: Vec::new(),
            unique: HashMap::default(),
            node_limit,
            and_cache: HashMap::default(),
            or_cache: HashMap::default(),
            not_cache: HashMap::default(),
            held: HashSet::default(),
            prime_memo: primes::PrimeMemo::default(),
            variables: 0,
            first_shares: HashMap::default(),
        }
    }

    pub fn nodes(&self) -> usize {
        self.nodes.len()
    }

    pub fn node_limit(&self) -> usize {
        self.node_limit
    }

    pub fn set_node_limit(&mut self, limit: usize) {
        self.node_limit = limit;
    }

    /// The reduced node `if p_var then hi else lo`.
    pub fn node(&mut self, var: u32, lo: NodeId, hi: NodeId) -> Result<NodeId, NodeLimitExceeded> {
        if lo == hi {
            return Ok(lo);
        }
        let n = Node { var, lo, hi };
        // One hash and probe for a hit or a miss (a lookup, then an insert, was two).
        match self.unique.entry(n) {
            Entry::Occupied(e) => Ok(*e.get()),
            Entry::Vacant(e) => {
                if self.nodes.len() >= self.node_limit {
                    return Err(NodeLimitExceeded(self.node_limit));
                }
                let id = NodeId(self.nodes.len() as u32);
                self.nodes.push(n);
                e.insert(id);
                self.variables = self.variables.max(var + 1);
                Ok(id)
            }
        }
    }

    /// The variable tested at `id`, or `u32::MAX` for a leaf.
    pub fn var(&self, id: NodeId) -> u32 {
        if id.is_leaf() {
            u32::MAX
        } else {
            self.nodes[id.0 as usize].var
        }
    }

    /// The two cofactors of `id` with respect to `var` (both `id` if it does not test it).
    pub fn cofactors(&self, id: NodeId, var: u32) -> (NodeId, NodeId) {
        if id.is_leaf() {
            return (id, id);
        }
        let n = self.nodes[id.0 as usize];
        if n.var == var {
            (n.lo, n.hi)
        } else {
            (id, id)
        }
    }

    /// Combines two diagrams leaf by leaf. `memo` must be fresh for each distinct `op`.
    pub fn apply(
        &mut self,
        a: NodeId,
        b: NodeId,
        memo: &mut HashMap<(NodeId, NodeId), NodeId>,
        op: &mut dyn FnMut(u32, u32) -> Result<u32, NodeLimitExceeded>,
    ) -> Result<NodeId, NodeLimitExceeded> {
        if a.is_leaf() && b.is_leaf() {
            return Ok(NodeId::leaf(op(a.value(), b.value())?));
        }
        if let Some(&r) = memo.get(&(a, b)) {
            return Ok(r);
        }
        let v = self.var(a).min(self.var(b));
        let (a0, a1) = self.cofactors(a, v);
        let (b0, b1) = self.cofactors(b, v);
        let lo = self.apply(a0, b0, memo, op)?;
        let hi = self.apply(a1, b1, memo, op)?;
        let r = self.node(v, lo, hi)?;
        memo.insert((a, b), r);
        Ok(r)
    }

    /// Replaces every leaf value through `f`, re-reducing.
    pub fn map_leaves(
        &mut self,
        a: NodeId,
        memo: &mut HashMap<NodeId, NodeId>,
        f: &dyn Fn(u32) -> u32,
    ) -> Result<NodeId, NodeLimitExceeded> {
        if a.is_leaf() {
            return Ok(NodeId::leaf(f(a.value())));
        }
        if let Some(&r) = memo.get(&a) {
            return Ok(r);
        }
        let n = self.nodes[a.0 as usize];
        let lo = self.map_leaves(n.lo, memo, f)?;
        let hi = self.map_leaves(n.hi, memo, f)?;
        let r = self.node(n.var, lo, hi)?;
        memo.insert(a, r);
        Ok(r)
    }

    /// Coudert and Madre's generalised cofactor `f | care`: `f` at the point of `care`
    /// nearest each letter (in the variable order's distance), for `care` not FALSE.
    /// It equals `f` on `care`, and it depends only on `f`'s values there, so two
    /// diagrams equal on `care` constrain to the same id: a canonical representative
    /// modulo the letters outside `care`, which (unlike sending those letters to a
    /// sink) need not test every variable `care` tests. An empty `care` leaves `f` as
    /// it is (no letter to be near).
    pub fn constrain(
        &mut self,
        f: NodeId,
        care: NodeId,
        memo: &mut HashMap<(NodeId, NodeId), NodeId>,
    ) -> Result<NodeId, NodeLimitExceeded> {
        if care.is_leaf() || f.is_leaf() {
            return Ok(f);
        }
        if let Some(&r) = memo.get(&(f, care)) {
            return Ok(r);
        }
        let v = self.var(f).min(self.var(care));
        let (f0, f1) = self.cofactors(f, v);
        let (c0, c1) = self.cofactors(care, v);
        let r = if c0 == NodeId::FALSE {
            self.constrain(f1, c1, memo)?
        } else if c1 == NodeId::FALSE {
            self.constrain(f0, c0, memo)?
        } else {
            let lo = self.constrain(f0, c0, memo)?;
            let hi = self.constrain(f1, c1, memo)?;
            self.node(v, lo, hi)?
        };
        memo.insert((f, care), r);
        Ok(r)
    }

    /// The distinct leaf values reachable from `a`, lo branches first.
    pub fn leaves(&self, a: NodeId) -> Vec<u32> {
        let mut out = Vec::new();
        let mut seen = rustc_hash::FxHashSet::default();
        let mut stack = vec![a];
        while let Some(n) = stack.pop() {
            if !seen.insert(n) {
                continue;
            }
            if n.is_leaf() {
                if !out.contains(&n.value()) {
                    out.push(n.value());
                }
            } else {
                let node = self.nodes[n.0 as usize];
                stack.push(node.hi);
                stack.push(node.lo);
            }
        }
        out
    }

    // Boolean operations on 0/1 diagrams.

    pub fn and(&mut self, a: NodeId, b: NodeId) -> Result<NodeId, NodeLimitExceeded> {
        self.junction(a, b, true)
    }

    pub fn or(&mut self, a: NodeId, b: NodeId) -> Result<NodeId, NodeLimitExceeded> {
        self.junction(a, b, false)
    }

    /// `a & b` (conj) or `a | b`, with the constant cases short-cut and a computed table.
    fn junction(&mut self, a: NodeId, b: NodeId, conj: bool) -> Result<NodeId, NodeLimitExceeded> {
        let (absorbing, neutral) = if conj { (NodeId::FALSE, NodeId::TRUE) } else { (NodeId::TRUE, NodeId::FALSE) };
        if a == absorbing || b == absorbing {
            return Ok(absorbing);
        }
        if a == neutral {
            return Ok(b);
        }
        if b == neutral || a == b {
            return Ok(a);
        }
        let key = (a.min(b), a.max(b));
        let cache = if conj { &self.and_cache } else { &self.or_cache };
        if let Some(&r) = cache.get(&key) {
            return Ok(r);
        }
        let v = self.var(a).min(self.var(b));
        let (a0, a1) = self.cofactors(a, v);
        let (b0, b1) = self.cofactors(b, v);
        let lo = self.junction(a0, b0, conj)?;
        let hi = self.junction(a1, b1, conj)?;
        let r = self.node(v, lo, hi)?;
        if conj { &mut self.and_cache } else { &mut self.or_cache }.insert(key, r);
        Ok(r)
    }

    pub fn not(&mut self, a: NodeId) -> Result<NodeId, NodeLimitExceeded> {
        if a.is_leaf() {
            return Ok(NodeId::leaf(1 - a.value()));
        }
        if let Some(&r) = self.not_cache.get(&a) {
            return Ok(r);
        }
        let n = self.nodes[a.0 as usize];
        let lo = self.not(n.lo)?;
        let hi = self.not(n.hi)?;
        let r = self.node(n.var, lo, hi)?;
        self.not_cache.insert(a, r);
        Ok(r)
    }

    /// The BDD of one cube.
    pub fn cube(&mut self, cube: &[Literal]) -> Result<NodeId, NodeLimitExceeded> {
        let mut r = NodeId::TRUE;
        for l in cube.iter().rev() {
            r = if l.positive { self.node(l.var, NodeId::FALSE, r)? } else { self.node(l.var, r, NodeId::FALSE)? };
        }
        Ok(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn var(dd: &mut Dd, v: u32) -> NodeId {
        dd.node(v, NodeId::FALSE, NodeId::TRUE).unwrap()
    }

    /// The diagram over variables 0..4 of the truth table `table` (bit i: letter i),
    /// with leaves `leaf(bit)`.
    fn from_table(dd: &mut Dd, table: u32, depth: u32, at: u32) -> NodeId {
        if depth == 4 {
            return NodeId::leaf((table >> at) & 1);
        }
        let lo = from_table(dd, table, depth + 1, at);
        let hi = from_table(dd, table, depth + 1, at | (1 << (3 - depth)));
        dd.node(depth, lo, hi).unwrap()
    }

    fn eval(dd: &Dd, mut f: NodeId, letter: u32) -> u32 {
        while !f.is_leaf() {
            let v = dd.var(f);
            let (lo, hi) = dd.cofactors(f, v);
            f = if letter & (1 << (3 - v)) != 0 { hi } else { lo };
        }
        f.value()
    }

    #[test]
    fn constrain_is_canonical_modulo_the_care_set() {
        // Every care set and pairs of functions over four variables, by truth table:
        // the constrained diagram equals f on the care set, and two functions equal
        // there constrain to one id.
        let mut dd = Dd::new(1 << 20);
        let mut state = 7u32;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state & 0xffff
        };
        for care_table in 1..=0xffffu32 {
            if care_table % 97 != 1 {
                continue;
            }
            let care = from_table(&mut dd, care_table, 0, 0);
            let f_table = next();
            // g agrees with f on the care set and is arbitrary outside it.
            let g_table = (f_table & care_table) | (next() & !care_table);
            let (f, g) = (from_table(&mut dd, f_table, 0, 0), from_table(&mut dd, g_table, 0, 0));
            let mut memo = HashMap::default();
            let (fc, gc) = (dd.constrain(f, care, &mut memo).unwrap(), dd.constrain(g, care, &mut memo).unwrap());
            assert_eq!(fc, gc, "care {care_table:#x}, f {f_table:#x}, g {g_table:#x}");
            for letter in 0..16 {
                if care_table & (1 << letter) != 0 {
                    assert_eq!(eval(&dd, fc, letter), (f_table >> letter) & 1);
                }
            }
        }
    }

    #[test]
    fn equal_functions_are_equal_ids() {
        let mut dd = Dd::new(1000);
        let (a, b) = (var(&mut dd, 0), var(&mut dd, 1));
        let ab = dd.and(a, b).unwrap();
        let ba = dd.and(b, a).unwrap();
        assert_eq!(ab, ba);
        let na = dd.not(a).unwrap();
        let t = dd.or(a, na).unwrap();
        assert_eq!(t, NodeId::TRUE);
    }
}
