//! Factored forms of 0/1 diagrams: the and/or trees a guard is kept as when its sum of
//! products is too large to list (docs/compiler.md, "Factored guards").
//!
//! The diagram is split where its own structure allows. A node that every path to `true` passes
//! through (a 1-dominator, found with petgraph's dominator tree) splits it into a
//! conjunction: `f = f[d := true] & d`. Likewise a node on every path to `false` splits
//! it into a disjunction. What is left is split on its top variable: as `f1 & (v | f0')`
//! when f is unate in it (f0' is f0 restricted to where f1 holds, so what both share is
//! written once), else as `v & f1 | !v & f0`. For a product of
//! n clauses over disjoint variables the diagram is a chain of n clause diagrams, each
//! entry a 1-dominator, so the tree is the product of sums itself, linear in n.

use petgraph::algo::dominators;
use petgraph::graph::{DiGraph, NodeIndex};
use rustc_hash::FxHashMap as HashMap;

use super::{Dd, Literal, NodeId, NodeLimitExceeded};
use crate::automaton::Factored;

/// Why a factored form was not made.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum FactorError {
    /// The diagram store's node limit.
    Nodes(NodeLimitExceeded),
    /// The tree would hold more literals than allowed.
    Literals(usize),
}

impl From<NodeLimitExceeded> for FactorError {
    fn from(e: NodeLimitExceeded) -> Self {
        FactorError::Nodes(e)
    }
}

impl Dd {
    /// A diagram equal to `f` wherever `care` holds, usually smaller: Coudert and
    /// Madre's restrict, which drops every test `care` already decides.
    pub fn restrict(&mut self, f: NodeId, care: NodeId) -> Result<NodeId, NodeLimitExceeded> {
        self.restrict_memo(f, care, &mut HashMap::default())
    }

    fn restrict_memo(
        &mut self,
        f: NodeId,
        care: NodeId,
        memo: &mut HashMap<(NodeId, NodeId), NodeId>,
    ) -> Result<NodeId, NodeLimitExceeded> {
        if care == NodeId::FALSE {
            return Ok(NodeId::FALSE);
        }
        if care == NodeId::TRUE || f.is_leaf() {
            return Ok(f);
        }
        if let Some(&r) = memo.get(&(f, care)) {
            return Ok(r);
        }
        let (vf, vc) = (self.var(f), self.var(care));
        let r = if vc < vf {
            // f does not read the care set's top variable: either branch of it will do.
            let (c0, c1) = self.cofactors(care, vc);
            let either = self.or(c0, c1)?;
            self.restrict_memo(f, either, memo)?
        } else {
            let (f0, f1) = self.cofactors(f, vf);
            let (c0, c1) = self.cofactors(care, vf);
            if c0 == NodeId::FALSE {
                self.restrict_memo(f1, c1, memo)?
            } else if c1 == NodeId::FALSE {
                self.restrict_memo(f0, c0, memo)?
            } else {
                let lo = self.restrict_memo(f0, c0, memo)?;
                let hi = self.restrict_memo(f1, c1, memo)?;
                self.node(vf, lo, hi)?
            }
        };
        memo.insert((f, care), r);
        Ok(r)
    }

    /// An and/or tree equal to the 0/1 diagram `f`, holding at most `max_literals`
    /// literals.
    pub fn factor(&mut self, f: NodeId, max_literals: usize) -> Result<Factored, FactorError> {
        let mut work = Factoring {
            memo: HashMap::default(),
            literals_left: max_literals,
            visits_left: max_literals.saturating_mul(VISITS_PER_LITERAL),
            limit: max_literals,
        };
        work.factor(self, f)
    }

    /// The 0/1 diagram of an and/or tree.
    pub fn tree(&mut self, tree: &Factored) -> Result<NodeId, NodeLimitExceeded> {
        match tree {
            Factored::Literal(l) => {
                if l.positive {
                    self.node(l.var, NodeId::FALSE, NodeId::TRUE)
                } else {
                    self.node(l.var, NodeId::TRUE, NodeId::FALSE)
                }
            }
            Factored::And(parts) | Factored::Or(parts) => {
                let conj = matches!(tree, Factored::And(_));
                let parts = parts.iter().map(|p| self.tree(p)).collect::<Result<Vec<_>, _>>()?;
                let folded =
                    super::fold_balanced(&parts, &mut |a, b| if conj { self.and(a, b) } else { self.or(a, b) })?;
                Ok(folded.unwrap_or(if conj { NodeId::TRUE } else { NodeId::FALSE }))
            }
        }
    }

    /// `f` with the node `at` replaced by the leaf `by`, re-reduced.
    fn replace(
        &mut self,
        f: NodeId,
        at: NodeId,
        by: NodeId,
        memo: &mut HashMap<NodeId, NodeId>,
    ) -> Result<NodeId, NodeLimitExceeded> {
        if f == at {
            return Ok(by);
        }
        if f.is_leaf() {
            return Ok(f);
        }
        if let Some(&r) = memo.get(&f) {
            return Ok(r);
        }
        let n = self.nodes[f.0 as usize];
        // Below `at`'s variable nothing can be `at`.
        if n.var > self.var(at) {
            return Ok(f);
        }
        let lo = self.replace(n.lo, at, by, memo)?;
        let hi = self.replace(n.hi, at, by, memo)?;
        let r = self.node(n.var, lo, hi)?;
        memo.insert(f, r);
        Ok(r)
    }

    /// The nodes other than `f` that lie on every path from `f` to the leaf `to`,
    /// nearest `f` first (edges into the other leaf are left out), and how many nodes
    /// the search visited.
    fn dominators_of(&self, f: NodeId, to: NodeId) -> (Vec<NodeId>, usize) {
        let mut graph: DiGraph<NodeId, (), u32> = DiGraph::new();
        let mut index: HashMap<NodeId, NodeIndex<u32>> = HashMap::default();
        let root = graph.add_node(f);
        index.insert(f, root);
        let mut stack = vec![f];
        while let Some(n) = stack.pop() {
            if n.is_leaf() {
                continue;
            }
            let from = index[&n];
            let node = self.nodes[n.0 as usize];
            for child in [node.lo, node.hi] {
                if child.is_leaf() && child != to {
                    continue;
                }
                let target = *index.entry(child).or_insert_with(|| {
                    stack.push(child);
                    graph.add_node(child)
                });
                graph.add_edge(from, target, ());
            }
        }
        let visited = graph.node_count();
        let Some(&sink) = index.get(&to) else { return (Vec::new(), visited) };
        let tree = dominators::simple_fast(&graph, root);
        let mut chain: Vec<NodeId> = match tree.dominators(sink) {
            Some(up) => up.map(|i| graph[i]).filter(|&n| n != f && n != to).collect(),
            None => Vec::new(),
        };
        chain.reverse();
        (chain, visited)
    }
}

/// Diagram nodes the dominator searches may visit per literal allowed: each split looks
/// at the whole sub-diagram it splits, so a diagram that splits only by Shannon, node
/// by node, costs the square of its size; this bounds that time as the literals bound
/// the tree.
const VISITS_PER_LITERAL: usize = 4;

/// One factoring: finished trees by diagram node, the literals still allowed, and the
/// nodes the dominator searches may still visit.
struct Factoring {
    memo: HashMap<NodeId, Factored>,
    literals_left: usize,
    visits_left: usize,
    limit: usize,
}

impl Factoring {
    fn factor(&mut self, dd: &mut Dd, f: NodeId) -> Result<Factored, FactorError> {
        if f == NodeId::TRUE {
            return Ok(Factored::And(Vec::new()));
        }
        if f == NodeId::FALSE {
            return Ok(Factored::Or(Vec::new()));
        }
        if let Some(t) = self.memo.get(&f) {
            let t = t.clone();
            self.spend(t.literals())?;
            return Ok(t);
        }
        let t = self.split(dd, f)?;
        self.memo.insert(f, t.clone());
        Ok(t)
    }

    fn spend(&mut self, literals: usize) -> Result<(), FactorError> {
        self.literals_left = self.literals_left.checked_sub(literals).ok_or(FactorError::Literals(self.limit))?;
        Ok(())
    }

    fn split(&mut self, dd: &mut Dd, f: NodeId) -> Result<Factored, FactorError> {
        for (to, conj) in [(NodeId::TRUE, true), (NodeId::FALSE, false)] {
            let (chain, visited) = dd.dominators_of(f, to);
            self.visits_left = self.visits_left.checked_sub(visited).ok_or(FactorError::Literals(self.limit))?;
            if chain.is_empty() {
                continue;
            }
            // f = f[d1 := to] op d1[d2 := to] op ... op dk, with op `&` for paths to
            // true and `|` for paths to false.
            let mut parts = Vec::with_capacity(chain.len() + 1);
            let mut above = f;
            for &d in &chain {
                let part = dd.replace(above, d, to, &mut HashMap::default())?;
                parts.push(self.factor(dd, part)?);
                above = d;
            }
            parts.push(self.factor(dd, above)?);
            return Ok(junction(parts, conj));
        }
        let v = dd.var(f);
        let (lo, hi) = dd.cofactors(f, v);
        let literal = |positive: bool| Factored::Literal(Literal { var: v, positive });
        self.spend(1)?;
        Ok(if lo == NodeId::FALSE {
            junction(vec![literal(true), self.factor(dd, hi)?], true)
        } else if hi == NodeId::FALSE {
            junction(vec![literal(false), self.factor(dd, lo)?], true)
        } else if lo == NodeId::TRUE {
            junction(vec![literal(false), self.factor(dd, hi)?], false)
        } else if hi == NodeId::TRUE {
            junction(vec![literal(true), self.factor(dd, lo)?], false)
        } else if dd.implies(lo, hi) || dd.implies(hi, lo) {
            // Unate in v (a predicate two boxes share: one clause holds it, the others
            // not): f = f1 & (v | f0) when f0 implies f1, where f0 = f1 & (what the
            // clauses with v need besides v); restricting f0 to where f1 holds leaves
            // just that, so the rest is not written twice.
            let positive = dd.implies(lo, hi);
            let (wider, narrower) = if positive { (hi, lo) } else { (lo, hi) };
            let rest = dd.restrict(narrower, wider)?;
            let either = junction(vec![literal(positive), self.factor(dd, rest)?], false);
            junction(vec![self.factor(dd, wider)?, either], true)
        } else {
            self.spend(1)?;
            let high = junction(vec![literal(true), self.factor(dd, hi)?], true);
            let low = junction(vec![literal(false), self.factor(dd, lo)?], true);
            junction(vec![high, low], false)
        })
    }
}

/// `And` or `Or` of `parts`, with nested junctions of the same kind flattened and
/// neutral operands dropped; a single operand stands alone.
fn junction(parts: Vec<Factored>, conj: bool) -> Factored {
    let mut flat = Vec::with_capacity(parts.len());
    for p in parts {
        match p {
            Factored::And(inner) if conj => flat.extend(inner),
            Factored::Or(inner) if !conj => flat.extend(inner),
            p => flat.push(p),
        }
    }
    if flat.len() == 1 {
        return flat.pop().expect("one operand");
    }
    if conj {
        Factored::And(flat)
    } else {
        Factored::Or(flat)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn var(dd: &mut Dd, v: u32) -> NodeId {
        dd.node(v, NodeId::FALSE, NodeId::TRUE).expect("a small store")
    }

    fn eval(dd: &Dd, mut f: NodeId, letter: u64) -> bool {
        while !f.is_leaf() {
            let n = dd.nodes[f.0 as usize];
            f = if letter >> n.var & 1 == 1 { n.hi } else { n.lo };
        }
        f == NodeId::TRUE
    }

    /// `!(box_0) & ... & !(box_{n-1})`, each box four variables.
    fn outside_boxes(dd: &mut Dd, n: u32) -> NodeId {
        let mut f = NodeId::TRUE;
        for b in 0..n {
            let mut inside = NodeId::TRUE;
            for side in 0..4 {
                let v = var(dd, 4 * b + side);
                inside = dd.and(inside, v).unwrap();
            }
            let outside = dd.not(inside).unwrap();
            f = dd.and(f, outside).unwrap();
        }
        f
    }

    #[test]
    fn a_product_of_clauses_factors_back_into_itself() {
        let mut dd = Dd::new(100_000);
        let f = outside_boxes(&mut dd, 12);
        let t = dd.factor(f, 10_000).unwrap();
        assert_eq!(t.literals(), 48, "{t:?}");
        let Factored::And(clauses) = &t else { panic!("a product: {t:?}") };
        assert_eq!(clauses.len(), 12);
        assert!(clauses.iter().all(|c| matches!(c, Factored::Or(l) if l.len() == 4)));
    }

    #[test]
    fn clauses_that_share_a_variable_stay_linear() {
        // Box b's first side is box 0's first side, for every b: the diagram carries
        // that variable's value past every box in between.
        let mut dd = Dd::new(1_000_000);
        let mut f = NodeId::TRUE;
        for b in 0..16u32 {
            let sides = [0, 4 * b + 1, 4 * b + 2, 4 * b + 3];
            let mut inside = NodeId::TRUE;
            for v in sides {
                let x = var(&mut dd, v);
                inside = dd.and(inside, x).unwrap();
            }
            let outside = dd.not(inside).unwrap();
            f = dd.and(f, outside).unwrap();
        }
        let t = dd.factor(f, 100_000).unwrap();
        assert!(t.literals() <= 64, "{} literals", t.literals());
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..2000 {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            assert_eq!(t.holds(&|i| seed >> i & 1 == 1), eval(&dd, f, seed));
        }
    }

    #[test]
    fn every_factored_form_equals_its_diagram() {
        // Random functions of 6 variables, as truth tables.
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..200 {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            let table = seed;
            let mut dd = Dd::new(100_000);
            let mut f = NodeId::FALSE;
            for letter in 0..64u64 {
                if table >> letter & 1 == 1 {
                    let cube: Vec<Literal> =
                        (0..6).map(|v| Literal { var: v, positive: letter >> v & 1 == 1 }).collect();
                    let c = dd.cube(&cube).unwrap();
                    f = dd.or(f, c).unwrap();
                }
            }
            let t = dd.factor(f, 100_000).unwrap();
            for letter in 0..64u64 {
                assert_eq!(t.holds(&|i| letter >> i & 1 == 1), eval(&dd, f, letter), "{table:#x} at {letter}");
            }
        }
    }

    #[test]
    fn a_tree_past_its_literal_budget_is_refused() {
        let mut dd = Dd::new(100_000);
        let f = outside_boxes(&mut dd, 12);
        assert_eq!(dd.factor(f, 47), Err(FactorError::Literals(47)));
    }
}
