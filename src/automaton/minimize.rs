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
    // Where each state sits in its class's member list, so that a state leaves its
    // class in O(1) (swap_remove) and a round costs its dirty states, not the classes
    // they are in: a counter of n states splits one state off per round, and walking
    // the whole class each time made F[0,99000] quadratic (39 s).
    let mut slot: Vec<u32> = vec![0; n];
    for list in &members {
        for (i, &s) in list.iter().enumerate() {
            slot[s as usize] = i as u32;
        }
    }
    let mut dirty: Vec<u32> = (0..n as u32).collect();
    let mut is_dirty = vec![true; n];
    while !dirty.is_empty() {
        let mut memo = HashMap::default();
        for &s in &dirty {
            signature[s as usize] = signs.sign(dd, transitions[s as usize], &class_of, &mut memo);
        }
        // The dirty states class by class (classes as they were before this round's
        // splits, which give the moving states new ones).
        let mut by_class: Vec<(u32, u32)> = dirty.iter().map(|&s| (class_of[s as usize], s)).collect();
        by_class.sort_unstable();
        let mut moved: Vec<u32> = Vec::new();
        let mut group: Vec<u32> = Vec::new();
        for run in by_class.chunk_by(|a, b| a.0 == b.0) {
            group.clear();
            group.extend(run.iter().map(|&(_, s)| s));
            split(run[0].0 as usize, &group, &signature, &is_dirty, &mut class_of, &mut members, &mut slot, &mut moved);
        }
        for &s in &dirty {
            is_dirty[s as usize] = false;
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

/// Splits class `c` by signature, given its members that were signed this round
/// (`dirty`, flagged in `is_dirty`). The others were not: their successors kept their
/// classes, so their signatures still hold and, being one class, are all equal. The
/// largest part keeps the number (Hopcroft's rule); the states of the other parts get
/// new classes and are listed in `moved`. The work is O(|dirty|): when the clean
/// members must move, they are fewer than the largest dirty part.
#[allow(clippy::too_many_arguments)]
fn split(
    c: usize,
    dirty: &[u32],
    signature: &[u32],
    is_dirty: &[bool],
    class_of: &mut [u32],
    members: &mut Vec<Vec<u32>>,
    slot: &mut [u32],
    moved: &mut Vec<u32>,
) {
    let size = members[c].len();
    // Among the first |dirty| + 1 members at least one is clean, if any is.
    let clean_signature =
        members[c].iter().take(dirty.len() + 1).find(|&&s| !is_dirty[s as usize]).map(|&s| signature[s as usize]);
    // Parts among the dirty states, in order of first appearance; the part with the
    // clean members' signature is theirs too.
    let mut parts: Vec<(u32, Vec<u32>)> = Vec::new();
    let mut part_of: HashMap<u32, usize> = HashMap::default();
    for &s in dirty {
        let sig = signature[s as usize];
        let k = *part_of.entry(sig).or_insert_with(|| {
            parts.push((sig, Vec::new()));
            parts.len() - 1
        });
        parts[k].1.push(s);
    }
    let clean = size - dirty.len();
    let part_size = |k: usize| parts[k].1.len() + if Some(parts[k].0) == clean_signature { clean } else { 0 };
    let clean_alone = clean > 0 && !part_of.contains_key(&clean_signature.expect("clean members have a signature"));
    let largest_dirty = (0..parts.len()).max_by_key(|&k| (part_size(k), std::cmp::Reverse(k)));
    let keeps_clean = match largest_dirty {
        None => return,
        Some(k) => clean_alone && clean >= part_size(k),
    };
    let stays = |sig: u32| {
        if keeps_clean {
            Some(sig) == clean_signature
        } else {
            sig == parts[largest_dirty.expect("a dirty part exists")].0
        }
    };
    if parts.len() == 1 && !clean_alone {
        return; // one signature for the whole class: nothing splits
    }
    // New classes for every part but the one that stays, in order of first appearance.
    let mut new_class: HashMap<u32, u32> = HashMap::default();
    let mut leave = |s: u32, members: &mut Vec<Vec<u32>>, class_of: &mut [u32], slot: &mut [u32]| {
        let sig = signature[s as usize];
        let id = *new_class.entry(sig).or_insert_with(|| {
            members.push(Vec::new());
            (members.len() - 1) as u32
        });
        let i = slot[s as usize] as usize;
        members[c].swap_remove(i);
        if let Some(&other) = members[c].get(i) {
            slot[other as usize] = i as u32;
        }
        slot[s as usize] = members[id as usize].len() as u32;
        members[id as usize].push(s);
        class_of[s as usize] = id;
        moved.push(s);
    };
    if stays(clean_signature.unwrap_or(u32::MAX)) || clean == 0 {
        for &s in dirty {
            if !stays(signature[s as usize]) {
                leave(s, members, class_of, slot);
            }
        }
    } else {
        // The clean members leave too: fewer than the part that stays, so walking
        // the class costs O(|dirty|).
        let list = members[c].clone();
        for s in list {
            if !stays(signature[s as usize]) {
                leave(s, members, class_of, slot);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Moore's rounds, the textbook algorithm, on explicit tables: `next[s][letter]`.
    fn moore(next: &[Vec<u32>], accepting: &[bool]) -> Vec<u32> {
        let mut class: Vec<u32> = accepting.iter().map(|&a| u32::from(a)).collect();
        loop {
            let mut ids: HashMap<(u32, Vec<u32>), u32> = HashMap::default();
            let refined: Vec<u32> = (0..next.len())
                .map(|s| {
                    let key = (class[s], next[s].iter().map(|&t| class[t as usize]).collect());
                    let id = ids.len() as u32;
                    *ids.entry(key).or_insert(id)
                })
                .collect();
            let count = |c: &[u32]| c.iter().collect::<std::collections::HashSet<_>>().len();
            if count(&refined) == count(&class) {
                return refined;
            }
            class = refined;
        }
    }

    /// Two partitions are the same when they put the same states together.
    fn same_partition(a: &[u32], b: &[u32]) -> bool {
        let mut pairs: HashMap<u32, u32> = HashMap::default();
        let mut back: HashMap<u32, u32> = HashMap::default();
        a.iter().zip(b).all(|(&x, &y)| *pairs.entry(x).or_insert(y) == y && *back.entry(y).or_insert(x) == x)
    }

    /// Random tables over two letter variables, among them counters (a chain that
    /// splits one state per round, the case that was quadratic) and tables with many
    /// equal states: the worklist refinement gives Moore's partition.
    #[test]
    fn the_worklist_refinement_is_moores_partition() {
        let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next_random = |bound: u64| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed % bound
        };
        for case in 0..300 {
            let n = 1 + next_random(40) as usize;
            let targets = if case % 3 == 0 { 2 } else { n as u64 };
            let mut table: Vec<Vec<u32>> =
                (0..n).map(|_| (0..4).map(|_| next_random(targets) as u32).collect()).collect();
            let mut accepting: Vec<bool> = (0..n).map(|_| next_random(3) == 0).collect();
            if case == 1 {
                // States 0..10 go to X (4), 10..12 to Y, X to the accepting F, Y and
                // F to the sink G. Once X splits off, its ten predecessors are signed
                // again and outnumber their class's clean members (Y, G and the two
                // states into Y), which then must move.
                let (x, y, f, g) = (12u32, 13, 14, 15);
                table = (0..16)
                    .map(|s| {
                        let t = match s {
                            0..=9 => x,
                            10 | 11 => y,
                            12 => f,
                            _ => g,
                        };
                        vec![t; 4]
                    })
                    .collect();
                accepting = (0..16).map(|s| s == f as usize).collect();
            } else if case % 5 == 0 {
                // A counter: state k moves to k + 1 on every letter, the last accepts.
                table = (0..n).map(|k| vec![(k + 1).min(n - 1) as u32; 4]).collect();
                accepting = (0..n).map(|k| k == n - 1).collect();
            }
            let mut dd = Dd::new(1 << 20);
            let transitions: Vec<NodeId> = table
                .iter()
                .map(|row| {
                    let lo = dd.node(1, NodeId::leaf(row[0]), NodeId::leaf(row[1])).unwrap();
                    let hi = dd.node(1, NodeId::leaf(row[2]), NodeId::leaf(row[3])).unwrap();
                    dd.node(0, lo, hi).unwrap()
                })
                .collect();
            let q = minimize(&mut dd, &transitions, &accepting).unwrap();
            let expected = moore(&table, &accepting);
            assert!(same_partition(&q.class_of, &expected), "case {case}: {:?} vs Moore's {expected:?}", q.class_of);
            // Numbered by first appearance in state order.
            let mut seen = 0;
            for &c in &q.class_of {
                assert!(c <= seen, "case {case}: class {c} before {seen}");
                seen = seen.max(c + 1);
            }
        }
    }
}
