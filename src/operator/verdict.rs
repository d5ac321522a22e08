//! The automaton's Boolean run through factored guards, for verdicts asked at every
//! iteration (the planners' t*). A guard's cover can hold tens of thousands of
//! products (avoiding k boxes that share no face: 4^k), and `Guard::holds` scans them
//! at every step. The factoring that makes the weights fast makes the verdict fast
//! too: every state evaluates, in Boolean logic, only the gates its own outgoing
//! guards read. Distributivity holds in Boolean logic, so a factored cover is true
//! exactly when the cover is. Small covers, the usual kind, are still scanned:
//! factoring all of phi1's guards cost more than 200 of its verdicts.

use super::circuit::{Circuit, Gate};
use super::index::{GateId, Slot, SlotLiteral};
use crate::automaton::{cover_holds, Automaton, Cube, Literal, StateId};

/// Covers with more products than this are factored.
const FACTOR_FROM_PRODUCTS: usize = 32;

/// How one transition's guard is decided.
#[derive(Clone, Debug)]
enum Check {
    /// Scan this cover.
    Scan(Vec<Cube>),
    /// Read this gate.
    Gate(GateId),
}

/// An automaton's transitions, the large guards as one Boolean circuit over the
/// predicates.
#[derive(Clone, Debug)]
pub struct FactoredRun {
    gates: Vec<Gate>,
    /// Per state: the gates its outgoing guards read, in evaluation order.
    schedules: Vec<Vec<GateId>>,
    /// Per state: each outgoing transition's check and target.
    edges: Vec<Vec<(Check, StateId)>>,
    accepting: Vec<bool>,
}

impl FactoredRun {
    /// The factored guards of `automaton`.
    pub fn new(automaton: &Automaton) -> FactoredRun {
        let listed = automaton.transitions();
        let transitions: Vec<(StateId, StateId, &[Cube])> = listed
            .iter()
            .filter_map(|&(from, to, guard)| Some((from, to, guard.cover()?)))
            .filter(|(_, _, cover)| !cover.is_empty())
            .collect();
        // The circuit's slots are the predicates' numbers: `step` asks `letter` by them.
        let literal = |l: &Literal| SlotLiteral { slot: Slot::new(l.var as usize), positive: l.positive };
        let on_slots = |cover: &[Cube]| -> Vec<Vec<SlotLiteral>> {
            cover.iter().map(|cube| cube.iter().map(literal).collect()).collect()
        };
        let mut circuit = Circuit::default();
        let large: Vec<Vec<Vec<SlotLiteral>>> =
            transitions.iter().map(|&(_, _, c)| c).filter(|c| c.len() > FACTOR_FROM_PRODUCTS).map(on_slots).collect();
        let large: Vec<&[Vec<SlotLiteral>]> = large.iter().map(Vec::as_slice).collect();
        let mut large_gates = circuit.add_guards(&large).into_iter();
        let states = automaton.num_states();
        let mut edges: Vec<Vec<(Check, StateId)>> = vec![Vec::new(); states];
        for &(from, to, cover) in &transitions {
            let check = if cover.len() > FACTOR_FROM_PRODUCTS {
                Check::Gate(large_gates.next().expect("add_guards returns one gate per guard"))
            } else {
                Check::Scan(cover.to_vec())
            };
            edges[from.index()].push((check, to));
        }
        // Guards the compiler kept factored are circuits as they stand.
        for &(from, to, guard) in &listed {
            if let Some(tree) = guard.factored() {
                let gate = circuit.add_tree(tree, &|l| literal(&l));
                edges[from.index()].push((Check::Gate(gate), to));
            }
        }
        let gates = circuit.gates;
        let schedules = edges
            .iter()
            .map(|out| {
                let roots = out.iter().filter_map(|(check, _)| match check {
                    Check::Gate(g) => Some(*g),
                    Check::Scan(_) => None,
                });
                schedule(&gates, roots)
            })
            .collect();
        let accepting = (0..states).map(|s| automaton.is_accepting(StateId::from_index(s))).collect();
        FactoredRun { gates, schedules, edges, accepting }
    }

    /// The state after reading one letter (`letter(i)` is the truth of p_i) in
    /// `from`, or None for the rejecting sink. `values` is scratch, grown as needed.
    pub fn step(&self, from: StateId, letter: impl Fn(usize) -> bool, values: &mut Vec<bool>) -> Option<StateId> {
        values.resize(self.gates.len(), false);
        for &g in &self.schedules[from.index()] {
            values[g.index()] = match self.gates[g.index()] {
                Gate::One => true,
                Gate::Literal { slot, positive } => letter(slot.index()) == positive,
                Gate::Sum(a, b) => values[a.index()] || values[b.index()],
                Gate::Product(a, b) => values[a.index()] && values[b.index()],
            };
        }
        let holds = |check: &Check| match check {
            Check::Gate(g) => values[g.index()],
            Check::Scan(cover) => cover_holds(cover, &letter),
        };
        self.edges[from.index()].iter().find(|(check, _)| holds(check)).map(|(_, to)| *to)
    }

    /// Whether `s` accepts.
    pub fn is_accepting(&self, s: StateId) -> bool {
        self.accepting[s.index()]
    }
}

/// The gates that `roots` read, directly or through others, in increasing order:
/// operands come before the gates that use them, so that is an evaluation order.
fn schedule(gates: &[Gate], roots: impl Iterator<Item = GateId>) -> Vec<GateId> {
    let mut seen = vec![false; gates.len()];
    let mut stack: Vec<GateId> = roots.collect();
    let mut order = Vec::new();
    while let Some(g) = stack.pop() {
        if std::mem::replace(&mut seen[g.index()], true) {
            continue;
        }
        order.push(g);
        if let Gate::Sum(a, b) | Gate::Product(a, b) = gates[g.index()] {
            stack.extend([a, b]);
        }
    }
    order.sort_unstable();
    order
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::automaton::CompileOptions;
    use crate::logic::CheckOptions;

    /// Every state and every letter over the predicates: the factored step is the
    /// automaton's own step (which scans the covers).
    #[test]
    fn factored_steps_are_the_automaton_steps() {
        let src = "state x, y\n\
                   pred a = x in [0, 1] & y in [0, 1]\n\
                   pred b = x in [2, 3] & y in [2, 3]\n\
                   pred c = x in [4, 5] & y in [4, 5]\n\
                   spec s = F (x > 5) & G !(a | b | c) & (x < 9 U y > 4)\n";
        // Over the independent alphabet: the realisable one knows the boxes are
        // disjoint, and the large guards it would factor shrink to a few products.
        let options = CompileOptions { alphabet: crate::automaton::Alphabet::Independent, ..CompileOptions::default() };
        let spec =
            crate::compile_str(src, &CheckOptions::default(), &options).expect("the test spec compiles").remove(0);
        let a = &spec.automaton;
        let run = FactoredRun::new(a);
        let p = spec.predicates.len();
        assert!(p <= 16, "letters are enumerated");
        let largest = a.transitions().iter().map(|(_, _, g)| g.cover().map_or(0, <[_]>::len)).max().unwrap_or(0);
        assert!(largest > FACTOR_FROM_PRODUCTS, "some guard is factored, not scanned: {largest} products at most");
        let mut values = Vec::new();
        let mut moves = 0;
        for s in 0..a.num_states() {
            let s = StateId::from_index(s);
            for letter in 0..1u32 << p {
                let truth = |i: usize| letter >> i & 1 == 1;
                let expected = a.step(s, &truth);
                assert_eq!(run.step(s, truth, &mut values), expected, "state {s:?}, letter {letter:#b}");
                moves += expected.is_some() as usize;
            }
            assert_eq!(run.is_accepting(s), a.is_accepting(s));
        }
        assert!(moves > 0 && moves < a.num_states() << p, "both the sink and real moves occur");
    }
}
