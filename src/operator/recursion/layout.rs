//! The layouts the factored recursion is built from: how source sets are summed
//! (`SetPlan`) and how the groups' folds are laid out column by column (`Columns`).

use rustc_hash::FxHashMap;

/// How the source sets are summed. A set that contains smaller sets is the sum of a
/// partition into them (largest first, greedily) and the states left over: phi1's two
/// 36-state sets are each six of its 6-state sets, six operands instead of 36. The
/// parts are disjoint, so the value is the same in every commutative semiring, not
/// only idempotent ones.
pub(super) struct SetPlan<'a> {
    pub ids: FxHashMap<&'a [u32], u32>,
    pub operands: Vec<u32>,
    pub start: Vec<u32>,
}

impl<'a> SetPlan<'a> {
    /// `sets`: distinct, each sorted, of two or more states.
    pub fn new(states: usize, sets: &[&'a [u32]]) -> SetPlan<'a> {
        let mut by_size: Vec<usize> = (0..sets.len()).collect();
        by_size.sort_by_key(|&i| sets[i].len());
        // parts[i]: operands of set i, as ("is a set", index); level[i]: its depth.
        let mut parts: Vec<Vec<(bool, u32)>> = vec![Vec::new(); sets.len()];
        let mut level = vec![0usize; sets.len()];
        // Candidate parts of a set are the smaller sets whose first member it holds
        // (sets are sorted): found through `by_first`, not by trying every earlier set,
        // so that large automata do not make this quadratic.
        let mut by_first: Vec<Vec<usize>> = vec![Vec::new(); states];
        let mut left = vec![false; states];
        let mut candidates: Vec<usize> = Vec::new();
        for &i in &by_size {
            for &m in sets[i] {
                left[m as usize] = true;
            }
            candidates.clear();
            for &m in sets[i] {
                candidates.extend(by_first[m as usize].iter().copied().filter(|&d| sets[d].len() < sets[i].len()));
            }
            // Largest first; among equals, the one built first.
            candidates.sort_by_key(|&d| (std::cmp::Reverse(sets[d].len()), d));
            for &d in &candidates {
                if sets[d].iter().all(|&m| left[m as usize]) {
                    for &m in sets[d] {
                        left[m as usize] = false;
                    }
                    parts[i].push((true, d as u32));
                    level[i] = level[i].max(level[d] + 1);
                }
            }
            for &m in sets[i] {
                if std::mem::take(&mut left[m as usize]) {
                    parts[i].push((false, m));
                }
            }
            by_first[sets[i][0] as usize].push(i);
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
            operands.extend(parts[i].iter().map(|&(is_set, x)| if is_set { states as u32 + id[x as usize] } else { x }));
            start.push(operands.len() as u32);
        }
        let ids = (0..sets.len()).map(|i| (sets[i], id[i])).collect();
        SetPlan { ids, operands, start }
    }
}

/// Operands column by column: column c is `entries[start[c]..start[c + 1]]` and its
/// i-th entry belongs to the i-th item (items are sorted by length, longest first, so
/// every column covers a prefix of them). Columns stop where they would hold fewer
/// than `MIN_COLUMN` entries: a column costs a loop, and a long tail of nearly empty
/// ones (phi1 has one target with eight groups) costs more than it saves. What is
/// left of the longer items is in `tails`: (item, range of `entries`), folded item by
/// item.
#[derive(Clone, Debug, Default)]
pub(super) struct Columns {
    pub entries: Vec<u32>,
    pub start: Vec<u32>,
    pub tails: Vec<(u32, u32, u32)>,
}

const MIN_COLUMN: usize = 4;

impl Columns {
    /// `items` sorted by length, longest first.
    pub fn new<'a>(items: impl Iterator<Item = &'a [u32]> + Clone) -> Columns {
        let longest = items.clone().map(<[u32]>::len).max().unwrap_or(0);
        let mut columns = Columns { entries: Vec::new(), start: vec![0], tails: Vec::new() };
        let mut c = 0;
        while c < longest {
            let height = items.clone().take_while(|item| item.len() > c).count();
            if c > 0 && height < MIN_COLUMN {
                break;
            }
            columns.entries.extend(items.clone().map_while(|item| item.get(c).copied()));
            columns.start.push(columns.entries.len() as u32);
            c += 1;
        }
        for (i, item) in items.enumerate().take_while(|(_, item)| item.len() > c) {
            let from = columns.entries.len() as u32;
            columns.entries.extend_from_slice(&item[c..]);
            columns.tails.push((i as u32, from, columns.entries.len() as u32));
        }
        columns
    }

    pub fn range(&self, c: usize) -> std::ops::Range<usize> {
        self.start[c] as usize..self.start[c + 1] as usize
    }

    pub fn count(&self) -> usize {
        self.start.len() - 1
    }
}
