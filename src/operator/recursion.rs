//! One step of the forward recursion f' = f^T A(x), factored by distributivity.
//!
//! A deterministic automaton often enters a state from several sources on the same
//! guard (phi1: 507 transitions, but only 192 distinct (target, guard) pairs and 27
//! distinct guards). For such a group, (f_1 (x) a) (+) (f_2 (x) a) = (f_1 (+) f_2) (x) a:
//! the sources are summed first and the guard weight applied once. Groups that sum the
//! same set of sources share that sum. A step therefore computes, from f, a row
//! u = [f, sums of the source sets], and then each target as a fold over its groups of
//! u[operand] (x) a[guard]. Like the circuit's factoring, this changes the order of
//! evaluation only, never the value (in (max, +) not even the rounding: `+` is
//! monotone).

mod lanes;
mod layout;
mod log_sum_exp;

use rustc_hash::FxHashMap;

use super::index::{GateId, GuardColumn, Row};
use crate::automaton::StateId;
use crate::semiring::Semiring;
pub(crate) use lanes::{Lanes, LANES};
use layout::{FoldOrder, Group, SetPlan};

use log_sum_exp::SplitLayout;
pub(crate) use log_sum_exp::{LseScratch, Split, SplitMut};

/// A transition into a target: its source, the gate of its guard's weight and that
/// weight's column in a step's row of guard weights.
pub(crate) type Incoming = (StateId, GateId, GuardColumn);

/// The factored layout of one step.
#[derive(Clone, Debug)]
pub(crate) struct Recursion {
    states: usize,
    /// `width() - 1`: every index into a row u is below it.
    u_mask: usize,
    /// Source sets of two or more states; set i is the sum of the row entries
    /// `set_operands[set_start[i]..set_start[i + 1]]` (states, or smaller sets that
    /// partition part of it) and is stored at u[states + i].
    set_operands: Vec<Row>,
    set_start: Vec<u32>,
    /// Groups by target (states by row position, like every index here): the groups
    /// into the state at position i are `incoming[i]..incoming[i + 1]`;
    /// group k multiplies u[operands[k]] by the guard weight a[guards[k]], and that
    /// weight is circuit gate `gates[k]`. The backward pass reads this layout.
    operands: Vec<Row>,
    guards: Vec<GuardColumn>,
    gates: Vec<GateId>,
    incoming: Vec<u32>,
    max_groups: usize,
    max_set: usize,
    /// The groups in the order the forward pass folds them (see `FoldOrder`). Sets
    /// need no such layout: they are sorted by size, so their loop lengths repeat.
    folds: FoldOrder,
    /// How a log-sum-exp step adds up in split form.
    split: SplitLayout,
    /// Rows hold the states in their own order, most groups first: the reachable
    /// states are a prefix of the row, and the c-th groups of all targets that have
    /// one are a prefix of it too. `position[j]` is where automaton state j sits;
    /// the states from `reachable` on have no transition in (0~).
    position: Vec<Row>,
    reachable: usize,
}

/// Scratch for the backward step, sized by `Recursion::scratch`.
#[derive(Clone, Debug, Default)]
pub(crate) struct StepScratch {
    terms: Vec<f64>,
    prefix: Vec<f64>,
    grads: Vec<f64>,
}

impl Recursion {
    /// `by_target[j]` lists the transitions into automaton state j, sources
    /// ascending.
    pub fn new(states: usize, by_target: &[Vec<Incoming>]) -> Recursion {
        // A target's groups in the order of their first transition: the fold order,
        // which decides where a selective (+) sends the gradient on a tie.
        let grouped: Vec<Vec<(GateId, GuardColumn, Vec<StateId>)>> = by_target
            .iter()
            .map(|list| {
                let mut groups: Vec<(GateId, GuardColumn, Vec<StateId>)> = Vec::new();
                let mut index: FxHashMap<GateId, usize> = FxHashMap::default();
                for &(source, gate, guard) in list {
                    match index.get(&gate) {
                        Some(&k) => groups[k].2.push(source),
                        None => {
                            index.insert(gate, groups.len());
                            groups.push((gate, guard, vec![source]));
                        }
                    }
                }
                groups
            })
            .collect();
        // Renumber: states with more groups first (stable, so ties keep their order).
        let mut order: Vec<usize> = (0..states).collect();
        order.sort_by_key(|&j| std::cmp::Reverse(grouped[j].len()));
        let mut position = vec![Row::default(); states];
        for (i, &j) in order.iter().enumerate() {
            position[j] = Row::new(i);
        }
        // Sources relabelled to row positions and sorted, so that equal sets compare
        // equal and can be partitioned.
        let relabel = |sources: &[StateId]| {
            let mut rows: Vec<Row> = sources.iter().map(|&src| position[src.index()]).collect();
            rows.sort_unstable();
            rows
        };
        let grouped: Vec<Vec<(GateId, GuardColumn, Vec<Row>)>> = order
            .iter()
            .map(|&j| grouped[j].iter().map(|(gate, guard, sources)| (*gate, *guard, relabel(sources))).collect())
            .collect();
        let reachable = grouped.iter().position(Vec::is_empty).unwrap_or(states);
        let mut sets: Vec<&[Row]> = grouped.iter().flatten().map(|g| g.2.as_slice()).filter(|s| s.len() > 1).collect();
        sets.sort_unstable();
        sets.dedup();
        let plan = SetPlan::new(states, &sets);
        let set_ids = &plan.ids;
        let (mut operands, mut guards, mut gates, mut incoming) = (Vec::new(), Vec::new(), Vec::new(), vec![0u32]);
        for groups in &grouped {
            for (gate, guard, sources) in groups {
                operands.push(match sources[..] {
                    [single] => single,
                    _ => Row::new(states + set_ids[sources.as_slice()] as usize),
                });
                guards.push(*guard);
                gates.push(*gate);
            }
            incoming.push(operands.len() as u32);
        }
        let width = (states + plan.start.len() - 1).next_power_of_two();
        let groups_of = |i: usize| incoming[i] as usize..incoming[i + 1] as usize;
        let folds = FoldOrder::new(
            &(0..reachable)
                .map(|i| groups_of(i).map(|k| Group { operand: operands[k], guard: guards[k] }).collect::<Vec<_>>())
                .collect::<Vec<_>>(),
        );
        let split = SplitLayout::new(states, reachable, &plan.operands, &plan.start, &incoming);
        Recursion {
            split,
            states,
            u_mask: width - 1,
            max_set: plan.start.windows(2).map(|w| (w[1] - w[0]) as usize).max().unwrap_or(0),
            max_groups: if states > 0 { groups_of(0).len() } else { 0 },
            folds,
            position,
            reachable,
            set_operands: plan.operands,
            set_start: plan.start,
            operands,
            guards,
            gates,
            incoming,
        }
    }

    /// Entries of the row u: the states, then the source sets, then padding to a
    /// power of two. Indices into a row are masked with `width - 1` instead of
    /// bounds-checked, which the compiler can prove in range (all are, by
    /// construction): the inner loops are then gathers and `max` only.
    pub fn width(&self) -> usize {
        self.u_mask + 1
    }

    /// Entries of a row of guard weights, padded likewise.
    pub fn guard_width(guards: usize) -> usize {
        guards.next_power_of_two()
    }

    pub fn num_groups(&self) -> usize {
        self.operands.len()
    }

    /// Where automaton state j sits in a row.
    pub fn position(&self, j: StateId) -> Row {
        self.position[j.index()]
    }

    /// `row[position(j)] = q[j]` for every state.
    pub fn load(&self, q: &[f64], row: &mut [f64]) {
        self.load_as(q, row, |v| v);
    }

    /// `load` into a row of other entries (lanes): `row[position(j)] = make(q[j])`.
    pub fn load_as<T>(&self, q: &[f64], row: &mut [T], make: impl Fn(f64) -> T) {
        for (&p, &v) in self.position.iter().zip(q) {
            row[p.index()] = make(v);
        }
    }

    /// `q[j] = row[position(j)]` for every state.
    pub fn unload(&self, row: &[f64], q: &mut [f64]) {
        for (&p, v) in self.position.iter().zip(q) {
            *v = row[p.index()];
        }
    }

    pub fn scratch(&self, scratch: &mut StepScratch) {
        let n = self.max_groups.max(self.max_set);
        for v in [&mut scratch.terms, &mut scratch.prefix, &mut scratch.grads] {
            if v.len() < n {
                v.resize(n, 0.0);
            }
        }
    }

    #[inline]
    fn set(&self, i: usize) -> &[Row] {
        &self.set_operands[self.set_start[i] as usize..self.set_start[i + 1] as usize]
    }

    fn groups(&self, j: usize) -> std::ops::Range<usize> {
        self.incoming[j] as usize..self.incoming[j + 1] as usize
    }

    /// `row` holds f in its first `states` entries (in row order, see `load`); fills
    /// the set sums after them and writes f^T A into `next` (row order too), with `a`
    /// the guard weights of this step. Each sum is the left fold of its operands in
    /// their listed order, as `backward` assumes; for a selective (+) the targets'
    /// folds take their groups two at a time (`FoldOrder`), the same value to the bit.
    #[inline]
    pub fn advance<S: Semiring>(&self, s: &S, row: &mut [f64], a: &[f64], next: &mut [f64]) {
        self.advance_lanes_body(s, lanes::one_lane_mut(row), lanes::one_lane(a), lanes::one_lane_mut(next));
    }

    /// Reverse mode of `advance`: from the adjoint of `next` (`seed`, zeroed as it is
    /// read, so that the caller can reuse it without clearing), adds the adjoint of f
    /// into `grad_u[..states]` (`grad_u` has `width` entries and must be zero on the
    /// set part) and reports each guard's adjoint as (gate, value) to `guard`. Every
    /// fold is backpropagated through the semiring's partial derivatives, which is
    /// right for any semiring; `backward_selective` gets the same result for `max`
    /// while visiting only the states that hold a seed.
    #[allow(clippy::too_many_arguments)]
    pub fn backward<S: Semiring>(
        &self,
        s: &S,
        row: &[f64],
        a: &[f64],
        seed: &mut [f64],
        grad_u: &mut [f64],
        scratch: &mut StepScratch,
        mut guard: impl FnMut(GateId, f64),
    ) {
        for (j, g) in seed.iter_mut().enumerate() {
            let g = std::mem::take(g);
            if g == 0.0 {
                continue;
            }
            let range = self.groups(j);
            let lo = range.start;
            let m = range.len();
            let (operands, guards) = (&self.operands[range.clone()], &self.guards[range]);
            for i in 0..m {
                scratch.terms[i] = s.mul(row[operands[i].index()], a[guards[i].index()]);
            }
            backprop_fold(s, &scratch.terms[..m], &mut scratch.prefix[..m], &mut scratch.grads[..m], g);
            for i in 0..m {
                let ge = scratch.grads[i];
                if ge == 0.0 {
                    continue;
                }
                let o = operands[i].index();
                let (d_u, d_a) = s.d_mul(row[o], a[guards[i].index()]);
                grad_u[o] += ge * d_u;
                if d_a != 0.0 {
                    guard(self.gates[lo + i], ge * d_a);
                }
            }
        }
        // A set's operands come before it, so in reverse every set has its whole
        // adjoint when it is reached.
        for i in (0..self.set_start.len() - 1).rev() {
            let g = std::mem::take(&mut grad_u[self.states + i]);
            if g == 0.0 {
                continue;
            }
            let operands = self.set(i);
            let m = operands.len();
            for k in 0..m {
                scratch.terms[k] = row[operands[k].index()];
            }
            backprop_fold(s, &scratch.terms[..m], &mut scratch.prefix[..m], &mut scratch.grads[..m], g);
            for (k, &o) in operands.iter().enumerate() {
                grad_u[o.index()] += scratch.grads[k];
            }
        }
    }
}

impl Recursion {
    /// `backward` for a selective (+), where each seed follows one winning operand:
    /// only the targets listed in `active` can hold a seed, and the states that
    /// receive one are appended to `reached` (each once, unless its adjoint cancels
    /// to zero and is reached again). A selective fold passes its whole adjoint to
    /// its first maximum with derivative 1, so a seed goes down through nested sets
    /// to one state without visiting the others: the step costs the seeds' paths,
    /// not the automaton's size.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn backward_selective<S: Semiring>(
        &self,
        s: &S,
        row: impl Values,
        a: impl Values,
        seed: &mut [f64],
        active: &[Row],
        grad_u: &mut [f64],
        reached: &mut Vec<Row>,
        mut guard: impl FnMut(GateId, f64),
    ) {
        debug_assert!(s.is_selective(), "backward_selective needs a selective (+)");
        for &j in active {
            let g = std::mem::take(&mut seed[j.index()]);
            if g == 0.0 {
                continue;
            }
            let range = self.groups(j.index());
            let (operands, guards) = (&self.operands[range.clone()], &self.guards[range.clone()]);
            let term = |i: usize| s.mul(row.at(operands[i].index()), a.at(guards[i].index()));
            let Some(best) = first_maximum(s, operands.len(), term) else { continue };
            let mut o = operands[best].index();
            let (d_u, d_a) = s.d_mul(row.at(o), a.at(guards[best].index()));
            if d_a != 0.0 {
                guard(self.gates[range.start + best], g * d_a);
            }
            let ge = g * d_u;
            if ge == 0.0 {
                continue;
            }
            // A selective (+) returns one of its operands exactly, so the set's sum,
            // kept in the row by `advance`, is its members' maximum: the first member
            // equal to it is the first maximum, found without comparing the rest.
            while o >= self.states {
                let total = row.at(o);
                if total == s.zero() {
                    break;
                }
                let members = self.set(o - self.states);
                match members.iter().position(|&m| row.at(m.index()) == total) {
                    Some(k) => o = members[k].index(),
                    None => break,
                }
            }
            if o < self.states {
                if grad_u[o] == 0.0 {
                    reached.push(Row::new(o));
                }
                grad_u[o] += ge;
            }
        }
    }
}

/// A row's values as `backward_selective` reads them: a slice, or one lane of a
/// row of lanes (`LaneView`).
pub(crate) trait Values: Copy {
    fn at(self, i: usize) -> f64;
}

impl Values for &[f64] {
    #[inline(always)]
    fn at(self, i: usize) -> f64 {
        self[i]
    }
}

/// Lane `lane` of a row of lanes.
#[derive(Clone, Copy)]
pub(crate) struct LaneView<'a> {
    pub values: &'a [Lanes],
    pub lane: usize,
}

impl Values for LaneView<'_> {
    #[inline(always)]
    fn at(self, i: usize) -> f64 {
        self.values[i][self.lane]
    }
}

/// A row of guard weights (`Recursion::guard_width` long) and its index mask.
#[track_caller]
#[inline(always)]
fn masked<T>(a: &[T]) -> (&[T], usize) {
    assert!(a.len().is_power_of_two(), "a row of guard weights is padded to a power of two");
    let mask = a.len() - 1;
    // Sliced with `..=mask` so that the compiler sees `i & mask` is in range.
    (&a[..=mask], mask)
}

/// The first index of the largest of `m` values, or `None` when that is 0~ (nothing
/// to differentiate).
fn first_maximum<S: Semiring>(s: &S, m: usize, value: impl Fn(usize) -> f64) -> Option<usize> {
    let (mut best, mut best_value) = (0, s.zero());
    for i in 0..m {
        let v = value(i);
        if i == 0 || v > best_value {
            best = i;
            best_value = v;
        }
    }
    (m > 0 && best_value != s.zero()).then_some(best)
}

/// Backpropagates through the left fold `terms[0] (+) terms[1] (+) ...`, as evaluated:
/// `grads[i]` becomes `g * d(fold)/d terms[i]`. `prefix` is scratch of the same length.
pub(crate) fn backprop_fold<S: Semiring>(s: &S, terms: &[f64], prefix: &mut [f64], grads: &mut [f64], g: f64) {
    let m = terms.len();
    if m == 0 {
        return;
    }
    prefix[0] = terms[0];
    for i in 1..m {
        prefix[i] = s.add(prefix[i - 1], terms[i]);
    }
    let mut acc = g;
    for i in (1..m).rev() {
        let (d_prev, d_term) = s.d_add(prefix[i - 1], terms[i]);
        grads[i] = acc * d_term;
        acc *= d_prev;
    }
    grads[0] = acc;
}

#[cfg(test)]
mod tests;
