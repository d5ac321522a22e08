//! The automaton a spec compiles to: a petgraph graph whose nodes say acceptance and
//! whose edges carry guards, with the questions asked of it (a state's successor on a
//! letter, a trace's verdict, the distance to acceptance). `compile` builds it; the
//! JSON loader rebuilds it from its parts.

use petgraph::graph::{DiGraph, NodeIndex};
use petgraph::visit::EdgeRef;

use super::{cover_holds, Alphabet, Cube, Guard};

/// A state of an automaton, numbered from 0 in breadth-first order from the initial
/// state. Only an automaton makes one (`Automaton::state` checks the number), so a
/// `StateId` in hand names a state that exists.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct StateId(pub(super) u32);

impl StateId {
    /// The state's number, from 0.
    pub fn index(self) -> usize {
        self.0 as usize
    }

    /// The state's number as written in the compiled formats.
    pub fn as_u32(self) -> u32 {
        self.0
    }

    /// For numbers the crate has already checked against its automaton.
    pub(crate) fn from_index(index: usize) -> StateId {
        debug_assert!(index <= u32::MAX as usize, "state numbers fit u32: the state limit is far below");
        StateId(index as u32)
    }
}

/// A deterministic, minimal, trimmed automaton over a spec's predicates. Moving along
/// no transition means moving into the (omitted) rejecting sink.
#[derive(Clone, Debug)]
pub struct Automaton {
    graph: DiGraph<bool, Guard, u32>,
    predicates: usize,
    alphabet: Alphabet,
    /// Products no state satisfies; the letters outside S are those meeting one.
    exclusions: Vec<Cube>,
}

impl Automaton {
    /// Builds an automaton from its parts; used by the JSON loader after validation.
    pub(crate) fn from_parts(
        accepting: Vec<bool>,
        transitions: Vec<(StateId, StateId, Guard)>,
        predicates: usize,
        alphabet: Alphabet,
        exclusions: Vec<Cube>,
    ) -> Automaton {
        let mut graph = DiGraph::with_capacity(accepting.len(), transitions.len());
        for a in accepting {
            graph.add_node(a);
        }
        for (from, to, g) in transitions {
            graph.add_edge(NodeIndex::new(from.index()), NodeIndex::new(to.index()), g);
        }
        Automaton { graph, predicates, alphabet, exclusions }
    }

    /// The alphabet the automaton is minimal over (semantics.md section 1).
    pub fn alphabet(&self) -> Alphabet {
        self.alphabet
    }

    /// The products the compiler proved no state satisfies: a letter is in S exactly
    /// when it satisfies none of them. Empty for the independent alphabet.
    pub fn exclusions(&self) -> &[Cube] {
        &self.exclusions
    }

    /// Whether a letter (`letter(i)` is p_i) is in the alphabet S.
    pub fn in_alphabet(&self, letter: &dyn Fn(usize) -> bool) -> bool {
        !cover_holds(&self.exclusions, letter)
    }

    /// The automaton as a petgraph graph: node weights are acceptance, edges guards.
    pub fn graph(&self) -> &DiGraph<bool, Guard, u32> {
        &self.graph
    }

    /// How many states the automaton has (the rejecting sink is not one).
    pub fn num_states(&self) -> usize {
        self.graph.node_count()
    }

    /// State number `index`, if the automaton has that many.
    pub fn state(&self, index: usize) -> Option<StateId> {
        (index < self.num_states()).then(|| StateId::from_index(index))
    }

    /// Every state, in order.
    pub fn states(&self) -> impl Iterator<Item = StateId> + '_ {
        (0..self.num_states()).map(StateId::from_index)
    }

    /// How many transitions (guarded edges) it has.
    pub fn num_transitions(&self) -> usize {
        self.graph.edge_count()
    }

    /// Number of predicates p_0..p_{k-1} the guards range over.
    pub fn num_predicates(&self) -> usize {
        self.predicates
    }

    /// The initial state is always state 0.
    pub fn initial(&self) -> StateId {
        StateId::from_index(0)
    }

    /// Whether a word may end in `s`.
    pub fn is_accepting(&self, s: StateId) -> bool {
        self.graph[NodeIndex::new(s.index())]
    }

    /// The accepting states, in order.
    pub fn accepting(&self) -> impl Iterator<Item = StateId> + '_ {
        self.graph.node_indices().filter(|&n| self.graph[n]).map(|n| StateId::from_index(n.index()))
    }

    /// The fewest transitions from each state to an accepting one (0 at an accepting
    /// state), `None` where none is reachable: breadth first over the edges reversed,
    /// from every accepting state at once. Guards are not read: a transition counts
    /// whatever letter it needs.
    pub fn steps_to_accepting(&self) -> Vec<Option<usize>> {
        let mut steps = vec![None; self.num_states()];
        let mut queue: std::collections::VecDeque<NodeIndex<u32>> =
            self.graph.node_indices().filter(|&n| self.graph[n]).collect();
        for n in &queue {
            steps[n.index()] = Some(0);
        }
        while let Some(n) = queue.pop_front() {
            let next = steps[n.index()].map(|d| d + 1);
            for before in self.graph.neighbors_directed(n, petgraph::Direction::Incoming) {
                if steps[before.index()].is_none() {
                    steps[before.index()] = next;
                    queue.push_back(before);
                }
            }
        }
        steps
    }

    /// Every transition as (from, to, guard), ordered by source then target.
    pub fn transitions(&self) -> Vec<(StateId, StateId, &Guard)> {
        let mut v: Vec<_> = self
            .graph
            .edge_references()
            .map(|e| (StateId::from_index(e.source().index()), StateId::from_index(e.target().index()), e.weight()))
            .collect();
        v.sort_by_key(|(f, t, _)| (*f, *t));
        v
    }

    /// The successor of `s` on a letter, or `None` for the rejecting sink.
    pub fn step(&self, s: StateId, letter: &dyn Fn(usize) -> bool) -> Option<StateId> {
        self.graph
            .edges(NodeIndex::new(s.index()))
            .find(|e| e.weight().holds(letter))
            .map(|e| StateId::from_index(e.target().index()))
    }

    /// Whether the automaton accepts a trace of letters (`trace[t][i]` is p_i at t).
    pub fn accepts(&self, trace: &[Vec<bool>]) -> bool {
        let mut s = self.initial();
        for letter in trace {
            match self.step(s, &|i| letter.get(i).copied().unwrap_or(false)) {
                Some(next) => s = next,
                None => return false,
            }
        }
        self.is_accepting(s)
    }
}

#[cfg(test)]
mod tests {
    use crate::automaton::{export, CompileOptions};
    use crate::logic::CheckOptions;

    #[test]
    fn steps_to_accepting_count_the_transitions_still_missing() {
        let source = "state x\npred a = x >= 1\npred b = x <= -1\nspec s = F (a & F b) & G x < 5\n";
        let spec = crate::compile_str(source, &CheckOptions::default(), &CompileOptions::default()).unwrap().remove(0);
        let automaton = &spec.automaton;
        let steps = automaton.steps_to_accepting();
        assert_eq!(steps[automaton.initial().index()], Some(2), "{}", export::to_text(&spec));
        for s in automaton.states() {
            let d = steps[s.index()];
            assert_eq!(d == Some(0), automaton.is_accepting(s));
            // One fewer than the best successor, or none at all.
            let best = automaton
                .transitions()
                .iter()
                .filter(|(f, _, _)| *f == s)
                .filter_map(|(_, t, _)| steps[t.index()])
                .min();
            assert_eq!(d, if automaton.is_accepting(s) { Some(0) } else { best.map(|b| b + 1) });
        }
    }
}
