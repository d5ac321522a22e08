//! Moore's partition refinement on symbolic transitions. A state's signature is its
//! current class together with its transition diagram with every leaf replaced by the
//! leaf's class; diagrams are canonical, so equal signatures are equal ids and no
//! letter is ever enumerated. Refinement stops when a round splits no class.

use rustc_hash::FxHashMap as HashMap;

use super::dd::{Dd, NodeId, NodeLimitExceeded};

/// The minimal automaton: one entry per class of the input's states; class 0 holds
/// the initial state.
#[derive(Debug)]
pub struct Quotient {
    /// Per class, its transitions with leaves naming classes.
    pub transitions: Vec<NodeId>,
    pub accepting: Vec<bool>,
}

/// Minimises the automaton whose state `s` has `transitions[s]` (leaves are states)
/// and `accepting[s]`.
pub fn minimize(dd: &mut Dd, transitions: &[NodeId], accepting: &[bool]) -> Result<Quotient, NodeLimitExceeded> {
    let n = transitions.len();
    let mut class_of: Vec<u32> = number_by_first_appearance(accepting.iter().map(|&a| (a as u32, NodeId::leaf(0))));
    let mut count = class_of.iter().max().map_or(0, |&m| m as usize + 1);
    let mut mapped: Vec<NodeId> = Vec::with_capacity(n);
    loop {
        let mut memo = HashMap::default();
        mapped.clear();
        for &t in transitions {
            mapped.push(dd.map_leaves(t, &mut memo, &|s| class_of[s as usize])?);
        }
        let refined = number_by_first_appearance(class_of.iter().copied().zip(mapped.iter().copied()));
        let refined_count = refined.iter().max().map_or(0, |&m| m as usize + 1);
        class_of = refined;
        if refined_count == count {
            break;
        }
        count = refined_count;
    }
    // One more relabelling so that leaves name the final classes.
    let mut memo = HashMap::default();
    let mut class_transitions = vec![NodeId::FALSE; count];
    let mut class_accepting = vec![false; count];
    for s in 0..n {
        let c = class_of[s] as usize;
        class_transitions[c] = dd.map_leaves(transitions[s], &mut memo, &|t| class_of[t as usize])?;
        class_accepting[c] = accepting[s];
    }
    Ok(Quotient { transitions: class_transitions, accepting: class_accepting })
}

fn number_by_first_appearance(signatures: impl Iterator<Item = (u32, NodeId)>) -> Vec<u32> {
    let mut ids: HashMap<(u32, NodeId), u32> = HashMap::default();
    signatures
        .map(|sig| {
            let next = ids.len() as u32;
            *ids.entry(sig).or_insert(next)
        })
        .collect()
}
