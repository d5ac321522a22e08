//! Partition refinement on symbolic transitions. A state's signature is its
//! transition diagram with every leaf replaced by the leaf's class; diagrams are
//! canonical, so equal signatures are equal ids and no letter is ever enumerated.
//! States of one class with different signatures are split apart until no class
//! splits.

use rustc_hash::FxHashMap as HashMap;

use super::dd::{Dd, NodeId, NodeLimitExceeded};

/// The minimal automaton: one entry per class of the input's states; class 0 holds
/// the initial state.
#[derive(Debug)]
pub struct Quotient {
    /// Per class, its transitions with leaves naming classes.
    pub transitions: Vec<NodeId>,
    pub accepting: Vec<bool>,
    /// Per state of the minimised automaton, its class.
    pub class_of: Vec<u32>,
}

/// Minimises the automaton whose state `s` has `transitions[s]` (leaves are states)
/// and `accepting[s]`.
///
/// Signatures hash-consed apart from the diagram store: a signature is only compared,
/// never operated on, and making each one a diagram grew the store (and its unique
/// table, where 40% of long_uni_6008's compile went) by every round's relabelling.
#[derive(Default)]
struct Signatures {
    unique: HashMap<(u32, u32, u32), u32>,
}

impl Signatures {
    /// Leaves are classes; a node is (variable, lo, hi), reduced as diagrams are, so
    /// equal relabelled functions get equal numbers.
    const LEAF: u32 = 1 << 31;

    fn sign(&mut self, dd: &Dd, f: NodeId, class_of: &[u32], memo: &mut HashMap<NodeId, u32>) -> u32 {
        if f.is_leaf() {
            return Self::LEAF | class_of[f.value() as usize];
        }
        if let Some(&r) = memo.get(&f) {
            return r;
        }
        let v = dd.var(f);
        let (lo, hi) = dd.cofactors(f, v);
        let (l, h) = (self.sign(dd, lo, class_of, memo), self.sign(dd, hi, class_of, memo));
        let r = if l == h {
            l
        } else {
            let next = self.unique.len() as u32;
            *self.unique.entry((v, l, h)).or_insert(next)
        };
        memo.insert(f, r);
        r
    }
}

/// Partition refinement with a worklist: a state's signature is its transition
/// diagram with every leaf replaced by the leaf's class, and only the states with a
/// successor whose class changed are signed again. Classes keep their number when
/// they split (the largest part keeps it), so a signature stays valid until one of its
/// leaves moves. Moore's rounds re-signed every state: a deadline counter of 196
/// steps made 196 rounds over 1 750 diagrams (23 s of long_6003's 24). The result is
/// the coarsest stable partition, the same as Moore's, numbered as Moore's is (by
/// first appearance in state order).
pub fn minimize(dd: &mut Dd, transitions: &[NodeId], accepting: &[bool]) -> Result<Quotient, NodeLimitExceeded> {
    let n = transitions.len();
    let mut class_of: Vec<u32> = accepting.iter().map(|&a| u32::from(a)).collect();
    let mut members: Vec<Vec<u32>> = vec![Vec::new(), Vec::new()];
    for (s, &c) in class_of.iter().enumerate() {
        members[c as usize].push(s as u32);
    }
    // Each state's successors, reversed: who must be signed again when a state moves.
    let mut predecessors: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (s, &t) in transitions.iter().enumerate() {
        for target in dd.leaves(t) {
            if let Some(p) = predecessors.get_mut(target as usize) {
                p.push(s as u32);
            }
        }
    }
    let mut signature: Vec<u32> = vec![0; n];
    let mut signs = Signatures::default();
    let mut dirty: Vec<u32> = (0..n as u32).collect();
    let mut is_dirty = vec![true; n];
    while !dirty.is_empty() {
        let mut memo = HashMap::default();
        let mut touched: Vec<u32> = Vec::new();
        for &s in &dirty {
            signature[s as usize] = signs.sign(dd, transitions[s as usize], &class_of, &mut memo);
            is_dirty[s as usize] = false;
            touched.push(class_of[s as usize]);
        }
        touched.sort_unstable();
        touched.dedup();
        let mut moved: Vec<u32> = Vec::new();
        for c in touched {
            let list = std::mem::take(&mut members[c as usize]);
            let mut parts: Vec<(u32, Vec<u32>)> = Vec::new();
            let mut part_of: HashMap<u32, usize> = HashMap::default();
            for &s in &list {
                let sig = signature[s as usize];
                let k = *part_of.entry(sig).or_insert_with(|| {
                    parts.push((sig, Vec::new()));
                    parts.len() - 1
                });
                parts[k].1.push(s);
            }
            // The largest part keeps the number (Hopcroft's rule): only the states of
            // the others move, and only their predecessors are signed again.
            let largest = (0..parts.len()).max_by_key(|&k| (parts[k].1.len(), std::cmp::Reverse(k)));
            let largest = largest.expect("a class has members");
            let mut parts: Vec<Vec<u32>> = parts.into_iter().map(|(_, p)| p).collect();
            members[c as usize] = std::mem::take(&mut parts[largest]);
            for part in parts.into_iter().filter(|p| !p.is_empty()) {
                let id = members.len() as u32;
                for &s in &part {
                    class_of[s as usize] = id;
                    moved.push(s);
                }
                members.push(part);
            }
        }
        dirty.clear();
        for s in moved {
            for &p in &predecessors[s as usize] {
                if !std::mem::replace(&mut is_dirty[p as usize], true) {
                    dirty.push(p);
                }
            }
        }
    }
    // Moore's numbering: classes by first appearance in state order.
    let mut renumber: HashMap<u32, u32> = HashMap::default();
    for c in class_of.iter_mut() {
        let next = renumber.len() as u32;
        *c = *renumber.entry(*c).or_insert(next);
    }
    let count = renumber.len();
    let mut memo = HashMap::default();
    let mut class_transitions = vec![NodeId::FALSE; count];
    let mut class_accepting = vec![false; count];
    for s in 0..n {
        let c = class_of[s] as usize;
        class_transitions[c] = dd.map_leaves(transitions[s], &mut memo, &|t| class_of[t as usize])?;
        class_accepting[c] = accepting[s];
    }
    Ok(Quotient { transitions: class_transitions, accepting: class_accepting, class_of })
}
