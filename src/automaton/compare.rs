//! Language comparison and re-minimisation of finished automata, for tests and for
//! users who load automata from elsewhere: guards become diagrams again, with the
//! trimmed sink put back as the complement of a state's guards.

use rustc_hash::FxHashMap as HashMap;

use super::dd::{Dd, NodeId, NodeLimitExceeded};
use super::trim::ClassGraph;
use super::{minimize, Automaton, Guard, StateId};

fn guard_bdd(dd: &mut Dd, cubes: &[super::Cube]) -> Result<NodeId, NodeLimitExceeded> {
    let mut f = NodeId::FALSE;
    for c in cubes {
        let b = dd.cube(c)?;
        f = dd.or(f, b)?;
    }
    Ok(f)
}

/// Each state's transitions as one diagram whose leaves are states, `sink` where no
/// guard holds and on the letters outside the automaton's alphabet S (where guards
/// may overlap). Later transitions win where guards overlap (on S they never do in a
/// deterministic automaton).
fn transition_diagrams(dd: &mut Dd, a: &Automaton, sink: u32) -> Result<Vec<NodeId>, NodeLimitExceeded> {
    let mut out = vec![NodeId::leaf(sink); a.num_states()];
    let outside = guard_bdd(dd, a.exclusions())?;
    for (from, to, g) in a.transitions() {
        let b = match g {
            Guard::Products { cover, .. } => guard_bdd(dd, cover)?,
            Guard::Factored(tree) => dd.tree(tree)?,
        };
        let current = out[from.index()];
        let target = to.0;
        out[from.index()] =
            dd.apply(b, current, &mut HashMap::default(), &mut |bit, old| Ok(if bit == 1 { target } else { old }))?;
    }
    if outside != NodeId::FALSE {
        let mut memo = HashMap::default();
        for t in &mut out {
            *t = dd.apply(outside, *t, &mut memo, &mut |bit, old| Ok(if bit == 1 { sink } else { old }))?;
        }
    }
    Ok(out)
}

/// Whether two automata over the same predicates agree on every trace of length >= 1
/// (the empty trace is never asked about) whose letters lie in both alphabets. A breadth-first walk of the product.
pub fn equivalent(a: &Automaton, b: &Automaton) -> bool {
    let mut dd = Dd::new(10_000_000);
    let (sa, sb) = (a.num_states() as u32, b.num_states() as u32);
    let (Ok(ta), Ok(tb)) = (transition_diagrams(&mut dd, a, sa), transition_diagrams(&mut dd, b, sb)) else {
        return false;
    };
    let accepts = |aut: &Automaton, s: u32, sink: u32| s != sink && aut.is_accepting(StateId::from_index(s as usize));
    let step = |t: &[NodeId], s: u32, sink: u32| if s == sink { NodeId::leaf(sink) } else { t[s as usize] };
    let mut seen = std::collections::HashSet::new();
    let mut queue = vec![(0u32, 0u32)];
    let mut first = true;
    while let Some((x, y)) = queue.pop() {
        if !first && accepts(a, x, sa) != accepts(b, y, sb) {
            return false;
        }
        first = false;
        let (dx, dy) = (step(&ta, x, sa), step(&tb, y, sb));
        // Pairs of successors that some letter reaches together.
        let mut pairs = Vec::new();
        let pack = |p: u32, q: u32| p * (sb + 1) + q;
        let Ok(joint) = dd.apply(dx, dy, &mut HashMap::default(), &mut |p, q| Ok(pack(p, q))) else { return false };
        for v in dd.leaves(joint) {
            pairs.push((v / (sb + 1), v % (sb + 1)));
        }
        for p in pairs {
            if seen.insert(p) {
                queue.push(p);
            }
        }
    }
    true
}

/// The number of states of the minimal trimmed automaton for `a`'s language (on
/// traces of length >= 1, initial acceptance free): `a.num_states()` when `a` is
/// already minimal.
pub fn minimal_size(a: &Automaton) -> usize {
    let mut dd = Dd::new(10_000_000);
    let n = a.num_states();
    let sink = n as u32;
    let Ok(mut t) = transition_diagrams(&mut dd, a, sink) else { return n };
    t.push(NodeId::leaf(sink));
    let mut best = usize::MAX;
    for initial_accepts in [false, true] {
        let mut accepting: Vec<bool> = (0..n).map(|s| a.is_accepting(StateId::from_index(s))).collect();
        accepting.push(false);
        // A fresh copy of the initial state carries the free acceptance.
        let mut ts = t.clone();
        ts.insert(0, t[0]);
        let mut memo = HashMap::default();
        let shifted: Vec<NodeId> =
            ts.iter().map(|&d| dd.map_leaves(d, &mut memo, &|s| s + 1).expect("within the node limit")).collect();
        accepting.insert(0, initial_accepts);
        let Ok(q) = minimize::minimize(&mut dd, &shifted, &accepting) else { return n };
        let classes = ClassGraph::new(&dd, &q);
        let live = classes.co_reachable(&q.accepting);
        // The old initial state may now be unreachable; count only reachable classes.
        let reached = classes.reachable();
        best = best.min((0..live.len()).filter(|&c| live[c] && reached[c]).count().max(1));
    }
    best
}
