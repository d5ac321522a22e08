//! The layouts the factored recursion is built from: how source sets are summed
//! (`SetPlan`) and how the groups' folds are laid out column by column (`FoldOrder`).

use rustc_hash::FxHashMap;

use crate::operator::index::{GuardColumn, Row};

/// How the source sets are summed. A set that contains smaller sets is the sum of a
/// partition into them (largest first, greedily) and the states left over: phi1's two
/// 36-state sets are each six of its 6-state sets, six operands instead of 36. The
/// parts are disjoint, so the value is the same in every commutative semiring, not
/// only idempotent ones.
pub(super) struct SetPlan<'a> {
    /// Each set's number: it is stored at row place `states + number`.
    pub ids: FxHashMap<&'a [Row], u32>,
    pub operands: Vec<Row>,
    pub start: Vec<u32>,
}

/// An operand of a set's sum: a smaller set (by its index in `sets`) or a state.
#[derive(Clone, Copy)]
enum Part {
    Set(usize),
    State(Row),
}

impl<'a> SetPlan<'a> {
    /// `sets`: distinct, each sorted, of two or more states (by row place).
    pub fn new(states: usize, sets: &[&'a [Row]]) -> SetPlan<'a> {
        let mut by_size: Vec<usize> = (0..sets.len()).collect();
        by_size.sort_by_key(|&i| sets[i].len());
        // parts[i]: operands of set i; level[i]: its depth.
        let mut parts: Vec<Vec<Part>> = vec![Vec::new(); sets.len()];
        let mut level = vec![0usize; sets.len()];
        // Candidate parts of a set are the smaller sets whose first member it holds
        // (sets are sorted): found through `by_first`, not by trying every earlier set,
        // so that large automata do not make this quadratic.
        let mut by_first: Vec<Vec<usize>> = vec![Vec::new(); states];
        let mut left = vec![false; states];
        let mut candidates: Vec<usize> = Vec::new();
        for &i in &by_size {
            for &m in sets[i] {
                left[m.index()] = true;
            }
            candidates.clear();
            for &m in sets[i] {
                candidates.extend(by_first[m.index()].iter().copied().filter(|&d| sets[d].len() < sets[i].len()));
            }
            // Largest first; among equals, the one built first.
            candidates.sort_by_key(|&d| (std::cmp::Reverse(sets[d].len()), d));
            for &d in &candidates {
                if sets[d].iter().all(|&m| left[m.index()]) {
                    for &m in sets[d] {
                        left[m.index()] = false;
                    }
                    parts[i].push(Part::Set(d));
                    level[i] = level[i].max(level[d] + 1);
                }
            }
            for &m in sets[i] {
                if std::mem::take(&mut left[m.index()]) {
                    parts[i].push(Part::State(m));
                }
            }
            by_first[sets[i][0].index()].push(i);
        }
        // Ids by level, and within a level by operand count (longest first) so that
        // loop lengths repeat.
        let mut order: Vec<usize> = (0..sets.len()).collect();
        order.sort_by_key(|&i| (level[i], std::cmp::Reverse(parts[i].len())));
        let mut id = vec![0u32; sets.len()];
        for (k, &i) in order.iter().enumerate() {
            id[i] = k as u32;
        }
        let (mut operands, mut start) = (Vec::new(), vec![0u32]);
        for &i in &order {
            operands.extend(parts[i].iter().map(|&part| match part {
                Part::Set(d) => Row::new(states + id[d] as usize),
                Part::State(m) => m,
            }));
            start.push(operands.len() as u32);
        }
        let ids = (0..sets.len()).map(|i| (sets[i], id[i])).collect();
        SetPlan { ids, operands, start }
    }
}

/// The order in which a step folds the groups into their targets, as flat lists:
/// the first group of each target is in `runs` or in `first`, and `more` holds every
/// other group as (target, operand, guard), the
/// second groups of all targets that have one, then the third groups, and so on.
/// A target's fold keeps its order (the order `backward` assumes), the whole step
/// is two loops whatever the in-degrees (per-target loops of 1, 2, 4 or 8 trips
/// defeat the branch predictor), and successive entries of `more` mostly write
/// different targets, so their read-modify-writes do not wait on each other.
///
/// A selective (+) (max) may be reassociated without changing a bit, so for it the
/// groups after the first are also listed two at a time: `pairs` holds (target, two
/// groups), whose maximum is formed in registers and meets the target once, and
/// `singles` the odd ones left. That halves the chain of read-modify-writes through
/// a target with many groups (phi1 has one with eight), which the next step waits on.
///
/// Where chains of states pass their weights along, first groups come in runs:
/// targets i, i+1, ... whose first groups read operands o, o+1, ... on one guard (a
/// deadline counter: ACC's 50 states are one run). A run is one vectorised loop over
/// two slices instead of a gather per target. When runs cover most targets they go
/// in `runs` and the other first groups in `gathers` as (target, operand, guard);
/// otherwise `first[i]` is the (operand, guard) of target i's first group, which
/// costs less per target than an explicit target index (phi1's ten runs of four or
/// five `G![0,5]` samples cover under half its targets: 5% more instructions as runs).
#[derive(Clone, Debug, Default)]
pub(super) struct FoldOrder {
    pub first: Vec<Group>,
    pub runs: Vec<Run>,
    pub gathers: Vec<(Row, Group)>,
    pub more: Vec<(Row, Group)>,
    pub pairs: Vec<(Row, [Group; 2])>,
    pub singles: Vec<(Row, Group)>,
}

/// A group of transitions into one target: u[operand] (x) a[guard].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Group {
    pub operand: Row,
    pub guard: GuardColumn,
}

impl FoldOrder {
    /// `targets[i]`: the groups into the target at row place i, in fold order, every
    /// target with at least one.
    pub fn new(targets: &[Vec<Group>]) -> FoldOrder {
        let mut spans: Vec<(usize, usize)> = Vec::new();
        let mut i = 0;
        while i < targets.len() {
            let Group { operand, guard } = targets[i][0];
            let len = targets[i..]
                .iter()
                .zip(0..)
                .take_while(|(groups, k)| groups[0] == Group { operand: operand.offset(*k), guard })
                .count();
            spans.push((i, len));
            i += len;
        }
        let in_runs: usize = spans.iter().map(|&(_, len)| len).filter(|&len| len >= MIN_RUN).sum();
        let (mut first, mut runs, mut gathers) = (Vec::new(), Vec::new(), Vec::new());
        if 4 * in_runs >= 3 * targets.len() {
            for (i, len) in spans {
                let Group { operand, guard } = targets[i][0];
                if len >= MIN_RUN {
                    runs.push(Run { target: Row::new(i), operand, guard, len: len as u32 });
                } else {
                    gathers.extend((i..i + len).map(|t| (Row::new(t), targets[t][0])));
                }
            }
        } else {
            first = targets.iter().map(|groups| groups[0]).collect();
        }
        let longest = targets.iter().map(Vec::len).max().unwrap_or(0);
        let (mut more, mut pairs, mut singles) = (Vec::new(), Vec::new(), Vec::new());
        for c in 1..longest {
            for (i, groups) in targets.iter().enumerate() {
                if let Some(&group) = groups.get(c) {
                    more.push((Row::new(i), group));
                }
            }
        }
        for c in (1..longest).step_by(2) {
            for (i, groups) in targets.iter().enumerate() {
                match (groups.get(c), groups.get(c + 1)) {
                    (Some(&one), Some(&two)) => pairs.push((Row::new(i), [one, two])),
                    (Some(&group), None) => singles.push((Row::new(i), group)),
                    _ => {}
                }
            }
        }
        FoldOrder { first, runs, gathers, more, pairs, singles }
    }
}

/// Shorter chains are cheaper as gathers than as a loop of their own.
const MIN_RUN: usize = 4;

/// First groups of the targets `target..target + len`: target `target + k` is
/// u[operand + k] (x) a[guard].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Run {
    pub target: Row,
    pub operand: Row,
    pub guard: GuardColumn,
    pub len: u32,
}
