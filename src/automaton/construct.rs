//! Formula progression, symbolically. A state is a pair (accept-if-the-trace-ends-here,
//! obligation for the next step): every positive Boolean combination of `X a` and
//! `WX b` terms equals one such pair, since `X a & WX b = X (a & b)` and
//! `X a | WX b = WX (a | b)`. A state's whole transition function is one decision
//! diagram over the predicates whose leaves are successor states: the expansion of its
//! obligation, computed once per obligation and shared by every state that owes it.

use rustc_hash::FxHashMap as HashMap;

use super::dd::{fold_balanced, Dd, NodeId, NodeLimitExceeded};
use super::obligations::{Term, TermId, Terms, FALSE, TRUE};
use super::CompileOptions;
use crate::logic::{Nnf, Window};

/// A deterministic automaton with symbolic transitions, before minimisation.
/// State 0 is the initial state, whose acceptance (of the empty trace) is free.
#[derive(Debug)]
pub struct Dfa {
    /// Per state, a diagram over predicates whose leaves are state indices.
    pub transitions: Vec<NodeId>,
    /// Per state, acceptance if the trace ends after it; state 0's entry is unused.
    pub accepting: Vec<bool>,
    /// Per state, its transitions before they were constrained to S
    /// (leaves: the construction's own leaf numbers), when some letters are: factored
    /// guards are read from these, where the alphabet's tests do not tangle with the
    /// formula's. Empty when every letter is in S.
    pub unrestricted: Vec<NodeId>,
    /// The state each leaf of `transitions` became; the leaves of `unrestricted`
    /// missing here are reached only outside S.
    pub state_of_leaf: HashMap<u32, u32>,
}

/// Why the construction stopped.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum ConstructionLimit {
    States(usize),
    Nodes(usize),
    /// Transitions, counted as each state's diagram is made.
    Transitions(usize),
    /// Distinct successor obligations made while expanding (candidate states):
    /// `F v0 & ... & F v63` names 2^64 at its first step, so this is met within a
    /// second and long before the node limit.
    Successors(usize),
}

impl From<NodeLimitExceeded> for ConstructionLimit {
    fn from(e: NodeLimitExceeded) -> Self {
        ConstructionLimit::Nodes(e.0)
    }
}

struct Builder<'a> {
    dd: &'a mut Dd,
    terms: Terms,
    /// Leaf value -> (accepting if the trace ends, obligation).
    leaves: Vec<(bool, TermId)>,
    leaf_index: HashMap<(bool, TermId), u32>,
    expansions: HashMap<TermId, NodeId>,
    and_memo: HashMap<(NodeId, NodeId), NodeId>,
    or_memo: HashMap<(NodeId, NodeId), NodeId>,
    /// The leaf two leaves combine into, by (leaf, leaf, conjunction): the diagrams'
    /// memos are by node pairs, and the same two successors meet under many of them
    /// (long_6013: a junction of obligations built again for each).
    leaf_pairs: HashMap<(u32, u32, bool), u32>,
    /// Leaves (candidate successors) allowed: four per state allowed, at most
    /// `max_transitions`.
    max_leaves: usize,
    /// What passing `max_leaves` is: the transition limit when that is the smaller
    /// bound (its message names `--max-transitions`), else the candidate states.
    past_leaves: ConstructionLimit,
}

fn intern_leaf(leaves: &mut Vec<(bool, TermId)>, index: &mut HashMap<(bool, TermId), u32>, key: (bool, TermId)) -> u32 {
    *index.entry(key).or_insert_with(|| {
        leaves.push(key);
        (leaves.len() - 1) as u32
    })
}

impl Builder<'_> {
    fn leaf(&mut self, accepting: bool, term: TermId) -> NodeId {
        NodeId::leaf(intern_leaf(&mut self.leaves, &mut self.leaf_index, (accepting, term)))
    }

    /// The one-step expansion of an obligation held at the current step.
    fn expand(&mut self, t: TermId) -> Result<NodeId, ConstructionLimit> {
        if let Some(&e) = self.expansions.get(&t) {
            return Ok(e);
        }
        let e = match self.terms.get(t).clone() {
            Term::True => self.leaf(true, TRUE),
            Term::False => self.leaf(false, FALSE),
            Term::Lit(p, positive) => {
                let (yes, no) = (self.leaf(true, TRUE), self.leaf(false, FALSE));
                if positive {
                    self.dd.node(p, no, yes)?
                } else {
                    self.dd.node(p, yes, no)?
                }
            }
            Term::Next(a) => self.leaf(false, a),
            Term::WeakNext(a) => self.leaf(true, a),
            Term::And(parts) | Term::Or(parts) => {
                let conj = matches!(self.terms.get(t), Term::And(_));
                let expanded = parts.iter().map(|&p| self.expand(p)).collect::<Result<Vec<NodeId>, _>>()?;
                fold_balanced(&expanded, &mut |a, b| self.combine(a, b, conj))?
                    .expect("a junction has two or more parts")
            }
            Term::Until(w, l, r) => {
                let u = self.unfold_until(w, l, r);
                self.expand(u)?
            }
            Term::Release(w, l, r) => {
                let u = self.unfold_release(w, l, r);
                self.expand(u)?
            }
        };
        self.expansions.insert(t, e);
        Ok(e)
    }

    fn combine(&mut self, a: NodeId, b: NodeId, conj: bool) -> Result<NodeId, ConstructionLimit> {
        let Builder { dd, terms, leaves, leaf_index, and_memo, or_memo, leaf_pairs, max_leaves, past_leaves, .. } =
            self;
        let memo = if conj { and_memo } else { or_memo };
        let mut too_many = false;
        let mut op = |x: u32, y: u32| -> Result<u32, NodeLimitExceeded> {
            if let Some(&known) = leaf_pairs.get(&(x, y, conj)) {
                return Ok(known);
            }
            let ((bx, tx), (by, ty)) = (leaves[x as usize], leaves[y as usize]);
            let key = if conj { (bx && by, terms.and(vec![tx, ty])) } else { (bx || by, terms.or(vec![tx, ty])) };
            if leaves.len() >= *max_leaves {
                // Stops `apply` at once; told apart from a node limit below.
                too_many = true;
                return Err(NodeLimitExceeded(0));
            }
            let leaf = intern_leaf(leaves, leaf_index, key);
            leaf_pairs.insert((x, y, conj), leaf);
            Ok(leaf)
        };
        let combined = dd.apply(a, b, memo, &mut op);
        combined.map_err(|e| if too_many { *past_leaves } else { e.into() })
    }

    /// `l U[a,b] r` = `l & X (l U[a-1,b-1] r)` for a > 0, else `r | (l & X (l U[0,b-1] r))`.
    fn unfold_until(&mut self, w: Window, l: TermId, r: TermId) -> TermId {
        let shifted = Window::new(w.lo.saturating_sub(1), w.hi.map(|h| h.saturating_sub(1)));
        if w.lo > 0 {
            let rest = self.terms.until(shifted, l, r);
            let x = self.terms.next(rest);
            self.terms.and(vec![l, x])
        } else if w.hi == Some(0) {
            r
        } else {
            let rest = self.terms.until(shifted, l, r);
            let x = self.terms.next(rest);
            let keep = self.terms.and(vec![l, x]);
            self.terms.or(vec![r, keep])
        }
    }

    /// The dual: `l | WX (l R[a-1,b-1] r)` for a > 0, else `r & (l | WX (l R[0,b-1] r))`.
    fn unfold_release(&mut self, w: Window, l: TermId, r: TermId) -> TermId {
        let shifted = Window::new(w.lo.saturating_sub(1), w.hi.map(|h| h.saturating_sub(1)));
        if w.lo > 0 {
            let rest = self.terms.release(shifted, l, r);
            let x = self.terms.weak_next(rest);
            self.terms.or(vec![l, x])
        } else if w.hi == Some(0) {
            r
        } else {
            let rest = self.terms.release(shifted, l, r);
            let x = self.terms.weak_next(rest);
            let keep = self.terms.or(vec![l, x]);
            self.terms.and(vec![r, keep])
        }
    }
}

/// Explores the reachable states of `formula`'s automaton, breadth first, over the
/// letters of `inside` (a nonempty 0/1 diagram: the alphabet S). Each state's diagram
/// is constrained to S (`Dd::constrain`): a letter outside S goes where the nearest
/// letter of S goes, so the states reachable only outside S are never made, and two
/// states equal on S get equal diagrams, which makes minimisation over S. Sending the
/// letters outside S to the sink did that too, but tied every diagram to every test
/// of S (long_6013: 2.3 million nodes and the limit passed, 1.5 million now).
pub fn construct(
    dd: &mut Dd,
    formula: &Nnf,
    inside: NodeId,
    options: &CompileOptions,
) -> Result<Dfa, ConstructionLimit> {
    let (max_states, max_transitions) = (options.max_states, options.max_transitions);
    let mut b = Builder {
        dd,
        terms: Terms::new(options.max_nodes),
        max_leaves: max_transitions.min(max_states.saturating_mul(4)),
        past_leaves: if max_transitions < max_states.saturating_mul(4) {
            ConstructionLimit::Transitions(max_transitions)
        } else {
            ConstructionLimit::Successors(max_states.saturating_mul(4))
        },
        leaves: Vec::new(),
        leaf_index: HashMap::default(),
        expansions: HashMap::default(),
        and_memo: HashMap::default(),
        or_memo: HashMap::default(),
        leaf_pairs: HashMap::default(),
    };
    let root = b.terms.add_nnf(formula);
    // State 0 is the fresh initial state; the others are leaves, by leaf value.
    let mut obligations: Vec<Option<u32>> = vec![None];
    let mut state_of_leaf: HashMap<u32, u32> = HashMap::default();
    let mut state_of_key: HashMap<(bool, TermId), u32> = HashMap::default();
    let mut transitions = Vec::new();
    let mut accepting = vec![false];
    let mut next = 0usize;
    let mut successors = 0usize;
    let mut constrain_memo = HashMap::default();
    let mut unrestricted = Vec::new();
    while next < obligations.len() {
        let term = match obligations[next] {
            None => root,
            Some(leaf) => b.leaves[leaf as usize].1,
        };
        let mut e = b.expand(term)?;
        if inside != NodeId::TRUE {
            unrestricted.push(e);
            e = b.dd.constrain(e, inside, &mut constrain_memo)?;
        }
        let targets = b.dd.leaves(e);
        successors += targets.len();
        if successors > max_transitions {
            return Err(ConstructionLimit::Transitions(max_transitions));
        }
        for leaf in targets {
            if state_of_leaf.contains_key(&leaf) {
                continue;
            }
            let (acc, term) = b.leaves[leaf as usize];
            let key = (acc, b.terms.canonical(term)?);
            let state = match state_of_key.get(&key) {
                Some(&s) => s,
                None => {
                    if obligations.len() >= max_states {
                        return Err(ConstructionLimit::States(max_states));
                    }
                    let s = obligations.len() as u32;
                    let canonical_leaf = intern_leaf(&mut b.leaves, &mut b.leaf_index, key);
                    obligations.push(Some(canonical_leaf));
                    accepting.push(acc);
                    state_of_key.insert(key, s);
                    s
                }
            };
            state_of_leaf.insert(leaf, state);
        }
        let mapped = b.dd.map_leaves(e, &mut HashMap::default(), &|leaf| state_of_leaf[&leaf])?;
        transitions.push(mapped);
        next += 1;
    }
    Ok(Dfa { transitions, accepting, unrestricted, state_of_leaf })
}
