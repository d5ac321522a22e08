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

use rustc_hash::FxHashMap;

use crate::semiring::Semiring;

/// The factored layout of one step.
#[derive(Clone, Debug)]
pub(crate) struct Recursion {
    states: usize,
    /// `width() - 1`: every index into a row u is below it.
    u_mask: usize,
    /// Source sets of two or more states, largest first, members flat; set i spans
    /// `set_start[i]..set_start[i + 1]` and its sum is u[states + i].
    set_members: Vec<u32>,
    set_start: Vec<u32>,
    /// Groups by target: the groups into state j are `incoming[j]..incoming[j + 1]`;
    /// group k multiplies u[operands[k]] by the guard weight a[guards[k]], and that
    /// weight is circuit gate `gates[k]`. The backward pass reads this layout.
    operands: Vec<u32>,
    guards: Vec<u32>,
    gates: Vec<u32>,
    incoming: Vec<u32>,
    max_groups: usize,
    max_set: usize,
    /// The same sums column by column, for the forward pass: column c holds the c-th
    /// operand of every set or group that has one. A fold then runs as a few long
    /// loops of equal trip count rather than one short loop per target whose length
    /// the branch predictor cannot guess (that cost more than the arithmetic).
    set_columns: Columns,
    group_columns: Columns,
    group_guards: Vec<u32>,
    /// Targets in the order the group columns list them (most groups first), and the
    /// targets that nothing enters (they stay 0~).
    target_order: Vec<u32>,
    unreachable: Vec<u32>,
}

/// Operands column by column: column c is `entries[start[c]..start[c + 1]]` and its
/// i-th entry belongs to the i-th item (items are sorted by length, longest first, so
/// every column covers a prefix of them).
#[derive(Clone, Debug, Default)]
struct Columns {
    entries: Vec<u32>,
    start: Vec<u32>,
}

impl Columns {
    /// `items` sorted by length, longest first.
    fn new<'a>(items: impl Iterator<Item = &'a [u32]> + Clone) -> Columns {
        let longest = items.clone().map(<[u32]>::len).max().unwrap_or(0);
        let mut columns = Columns { entries: Vec::new(), start: vec![0] };
        for c in 0..longest {
            columns.entries.extend(items.clone().map_while(|item| item.get(c).copied()));
            columns.start.push(columns.entries.len() as u32);
        }
        columns
    }

    fn column(&self, c: usize) -> &[u32] {
        &self.entries[self.start[c] as usize..self.start[c + 1] as usize]
    }

    fn count(&self) -> usize {
        self.start.len() - 1
    }
}

/// Scratch for the backward step, sized by `Recursion::scratch`.
#[derive(Clone, Debug, Default)]
pub(crate) struct StepScratch {
    terms: Vec<f64>,
    prefix: Vec<f64>,
    grads: Vec<f64>,
}

impl Recursion {
    /// `by_target[j]` lists the transitions into j as (source, gate, guard index),
    /// sources ascending.
    pub fn new(states: usize, by_target: &[Vec<(u32, u32, u32)>]) -> Recursion {
        // Groups in the order of their first transition, so that ties between equal
        // terms go where they went before factoring whenever they can.
        let grouped: Vec<Vec<(u32, u32, Vec<u32>)>> = by_target
            .iter()
            .map(|list| {
                let mut groups: Vec<(u32, u32, Vec<u32>)> = Vec::new();
                for &(source, gate, guard) in list {
                    match groups.iter_mut().find(|g| g.0 == gate) {
                        Some(g) => g.2.push(source),
                        None => groups.push((gate, guard, vec![source])),
                    }
                }
                groups
            })
            .collect();
        let mut sets: Vec<&Vec<u32>> = grouped.iter().flatten().map(|g| &g.2).filter(|s| s.len() > 1).collect();
        sets.sort_by_key(|s| std::cmp::Reverse(s.len()));
        sets.dedup_by(|a, b| a == b);
        let mut set_ids: FxHashMap<&[u32], u32> = FxHashMap::default();
        let (mut set_members, mut set_start) = (Vec::new(), vec![0u32]);
        for set in &sets {
            if !set_ids.contains_key(set.as_slice()) {
                set_ids.insert(set.as_slice(), set_ids.len() as u32);
                set_members.extend_from_slice(set);
                set_start.push(set_members.len() as u32);
            }
        }
        let (mut operands, mut guards, mut gates, mut incoming) = (Vec::new(), Vec::new(), Vec::new(), vec![0u32]);
        for groups in &grouped {
            for (gate, guard, sources) in groups {
                operands.push(match sources[..] {
                    [single] => single,
                    _ => states as u32 + set_ids[sources.as_slice()],
                });
                guards.push(*guard);
                gates.push(*gate);
            }
            incoming.push(operands.len() as u32);
        }
        let width = (states + set_start.len() - 1).next_power_of_two();
        let sets_of = |i: usize| &set_members[set_start[i] as usize..set_start[i + 1] as usize];
        let set_columns = Columns::new((0..set_start.len() - 1).map(sets_of));
        let mut target_order: Vec<u32> = (0..states as u32).collect();
        let groups_of = |j: u32| incoming[j as usize] as usize..incoming[j as usize + 1] as usize;
        target_order.sort_by_key(|&j| std::cmp::Reverse(groups_of(j).len()));
        let split = target_order.iter().position(|&j| groups_of(j).is_empty()).unwrap_or(states);
        let unreachable = target_order.split_off(split);
        let group_columns = Columns::new(target_order.iter().map(|&j| &operands[groups_of(j)]));
        let group_guards = Columns::new(target_order.iter().map(|&j| &guards[groups_of(j)])).entries;
        Recursion {
            states,
            u_mask: width - 1,
            max_set: (0..set_start.len() - 1).map(|i| sets_of(i).len()).max().unwrap_or(0),
            max_groups: target_order.first().map_or(0, |&j| groups_of(j).len()),
            set_columns,
            group_columns,
            group_guards,
            target_order,
            unreachable,
            set_members,
            set_start,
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

    pub fn scratch(&self, scratch: &mut StepScratch) {
        let n = self.max_groups.max(self.max_set);
        for v in [&mut scratch.terms, &mut scratch.prefix, &mut scratch.grads] {
            if v.len() < n {
                v.resize(n, 0.0);
            }
        }
    }

    fn sets(&self) -> impl Iterator<Item = &[u32]> {
        self.set_start.windows(2).map(|w| &self.set_members[w[0] as usize..w[1] as usize])
    }

    fn groups(&self, j: usize) -> std::ops::Range<usize> {
        self.incoming[j] as usize..self.incoming[j + 1] as usize
    }

    /// `row` holds f in its first `states` entries; fills the set sums after them and
    /// writes f^T A into `next`, with `a` the guard weights of this step. Each sum is
    /// the left fold of its operands in their listed order, as `backward` assumes.
    pub fn advance<S: Semiring>(&self, s: &S, row: &mut [f64], a: &[f64], next: &mut [f64]) {
        let mask = self.u_mask;
        let row = &mut row[..=mask];
        let (a, a_mask) = masked(a);
        let sums_at = self.states;
        for c in 0..self.set_columns.count() {
            let column = self.set_columns.column(c);
            for (i, &m) in column.iter().enumerate() {
                let v = row[m as usize & mask];
                let slot = &mut row[(sums_at + i) & mask];
                *slot = if c == 0 { v } else { s.add(*slot, v) };
            }
        }
        let u = &*row;
        let next = &mut next[..self.states];
        for c in 0..self.group_columns.count() {
            let range = self.group_columns.start[c] as usize..self.group_columns.start[c + 1] as usize;
            let (operands, guards) = (&self.group_columns.entries[range.clone()], &self.group_guards[range]);
            let targets = &self.target_order[..operands.len()];
            for ((&o, &g), &j) in operands.iter().zip(guards).zip(targets) {
                let term = s.mul(u[o as usize & mask], a[g as usize & a_mask]);
                let slot = &mut next[j as usize];
                *slot = if c == 0 { term } else { s.add(*slot, term) };
            }
        }
        for &j in &self.unreachable {
            next[j as usize] = s.zero();
        }
    }

    /// Reverse mode of `advance`: from the adjoint of `next` (`seed`), adds the adjoint
    /// of f into `grad_u[..states]` (`grad_u` has `width` entries and must be zero on
    /// the set part) and reports each guard's adjoint as (gate, value) to `guard`.
    /// A selective (+) passes each seed to its first maximum only.
    #[allow(clippy::too_many_arguments)]
    pub fn backward<S: Semiring>(
        &self,
        s: &S,
        row: &[f64],
        a: &[f64],
        seed: &[f64],
        grad_u: &mut [f64],
        scratch: &mut StepScratch,
        mut guard: impl FnMut(u32, f64),
    ) {
        let selective = s.is_selective();
        for (j, &g) in seed.iter().enumerate() {
            if g == 0.0 {
                continue;
            }
            let range = self.groups(j);
            let lo = range.start;
            let m = range.len();
            let (operands, guards) = (&self.operands[range.clone()], &self.guards[range]);
            let term = |i: usize| s.mul(row[operands[i] as usize], a[guards[i] as usize]);
            let receivers = if selective {
                match first_maximum(s, m, term) {
                    Some(best) => {
                        scratch.grads[best] = g;
                        best..best + 1
                    }
                    None => 0..0,
                }
            } else {
                for i in 0..m {
                    scratch.terms[i] = term(i);
                }
                backprop_fold(s, &scratch.terms[..m], &mut scratch.prefix[..m], &mut scratch.grads[..m], g);
                0..m
            };
            for i in receivers {
                let ge = scratch.grads[i];
                if ge == 0.0 {
                    continue;
                }
                let o = operands[i] as usize;
                let (d_u, d_a) = s.d_mul(row[o], a[guards[i] as usize]);
                grad_u[o] += ge * d_u;
                if d_a != 0.0 {
                    guard(self.gates[lo + i], ge * d_a);
                }
            }
        }
        let (grad_f, grad_sums) = grad_u.split_at_mut(self.states);
        for (g_sum, members) in grad_sums.iter_mut().zip(self.sets()) {
            let g = std::mem::take(g_sum);
            if g == 0.0 {
                continue;
            }
            let value = |i: usize| row[members[i] as usize];
            if selective {
                if let Some(best) = first_maximum(s, members.len(), value) {
                    grad_f[members[best] as usize] += g;
                }
            } else {
                let m = members.len();
                for i in 0..m {
                    scratch.terms[i] = value(i);
                }
                backprop_fold(s, &scratch.terms[..m], &mut scratch.prefix[..m], &mut scratch.grads[..m], g);
                for (i, &member) in members.iter().enumerate() {
                    grad_f[member as usize] += scratch.grads[i];
                }
            }
        }
    }
}

/// A row of guard weights (`Recursion::guard_width` long) and its index mask.
#[track_caller]
#[inline(always)]
fn masked(a: &[f64]) -> (&[f64], usize) {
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
