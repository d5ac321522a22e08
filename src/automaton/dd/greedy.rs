//! The cover of a guard picked from its Blake form modulo don't-cares, greedily: the
//! prime holding the largest share of the letters not yet covered first. Where
//! don't-cares exist this reads as the regions a person wrote, where the ISOP of
//! `cover` splits along the variable order.

use super::{Cube, Dd, Literal, NodeId, NodeLimitExceeded};

/// A prime waiting to be picked by `greedy_cover_within`: its share of the uncovered
/// letters as measured after `picks` picks. The heap's top is the largest share, then
/// the fewest literals, then the first prime.
struct Candidate {
    share: f64,
    literals: usize,
    index: usize,
    picks: usize,
}

/// `share_from`'s memory of one walk: the share below each node reached. A walk
/// along a cube reaches a node of variable v with every literal before v consumed, so
/// the node alone is the key; a stamp per node says which walk wrote it, so a walk
/// starts without clearing anything (a hash map cleared per prime was most of the
/// walks' time: drone.spec).
#[derive(Default)]
struct ShareMemo {
    stamp: Vec<u32>,
    share: Vec<f64>,
    walk: u32,
}

impl ShareMemo {
    /// A new walk over a store of `nodes` nodes.
    fn start(&mut self, nodes: usize) {
        if self.walk == u32::MAX {
            self.stamp.fill(0);
            self.walk = 0;
        }
        self.walk += 1;
        if self.stamp.len() < nodes {
            self.stamp.resize(nodes, 0);
            self.share.resize(nodes, 0.0);
        }
    }

    fn get(&self, f: NodeId) -> Option<f64> {
        let i = f.0 as usize;
        (self.stamp[i] == self.walk).then(|| self.share[i])
    }

    fn insert(&mut self, f: NodeId, share: f64) {
        let i = f.0 as usize;
        self.stamp[i] = self.walk;
        self.share[i] = share;
    }
}

impl Ord for Candidate {
    fn cmp(&self, other: &Candidate) -> std::cmp::Ordering {
        self.share.total_cmp(&other.share).then(other.literals.cmp(&self.literals)).then(other.index.cmp(&self.index))
    }
}

impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Candidate) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for Candidate {
    fn eq(&self, other: &Candidate) -> bool {
        self.cmp(other) == std::cmp::Ordering::Equal
    }
}

impl Eq for Candidate {}

impl Dd {
    /// An irredundant cover of `f` with the letters of `absent` as don't-cares, picked
    /// from its primes (`prime_implicants_within`) greedily: the prime holding the
    /// largest share of the letters of `f` not yet covered first, the shorter on a
    /// tie, then the redundancy pass of `irredundant_cover`. Where don't-cares exist
    /// the ISOP's split follows the variable order (`red & !green` over two boxes
    /// came out as two products of four literals each rather than `red`), while the
    /// largest prime is the region a person wrote.
    ///
    /// A prime's share only shrinks as letters get covered, so a share measured
    /// before the last pick bounds it from above: the primes wait in a heap by the
    /// share last measured, and only the top one is measured again. It is picked
    /// when its fresh share still heads the heap, which is the prime a scan of all
    /// of them would pick (drone.spec: 54% of its compile went to those scans).
    pub fn greedy_cover_within(
        &mut self,
        f: NodeId,
        absent: NodeId,
        primes: &[Cube],
    ) -> Result<Vec<Cube>, NodeLimitExceeded> {
        let mut memo = ShareMemo::default();
        // Where f holds no letter of `absent`, a prime p of f | absent meets f exactly
        // where it meets not-absent, one diagram for every guard of a compile: the
        // first shares are measured on it and kept (the guards of drone.spec list 1 247
        // primes, 513 of them distinct). Every share is a count of letters over 2^n,
        // exact in a float for n <= 53 variables, so it is the share measured on f to
        // the bit; past that the first shares are measured on f, as before.
        let exact = self.variables <= 53;
        let on_s = if exact && self.and(f, absent)? == NodeId::FALSE { Some(self.not(absent)?) } else { None };
        let mut waiting = std::collections::BinaryHeap::with_capacity(primes.len());
        for (index, prime) in primes.iter().enumerate() {
            let known = on_s.and_then(|s| self.first_shares.get(&s).and_then(|shares| shares.get(&prime[..])).copied());
            let share = match (known, on_s) {
                (Some(share), _) => share,
                (None, Some(s)) => {
                    let share = self.share_within(prime, s, &mut memo);
                    self.first_shares.entry(s).or_default().insert(prime.clone(), share);
                    share
                }
                (None, None) => self.share_within(prime, f, &mut memo),
            };
            waiting.push(Candidate { share, literals: prime.len(), index, picks: 0 });
        }
        let mut uncovered = f;
        let mut picked: Vec<Cube> = Vec::new();
        while uncovered != NodeId::FALSE {
            let Some(mut top) = waiting.pop() else { break };
            if top.share <= 0.0 {
                break;
            }
            if top.picks < picked.len() {
                top.share = self.share_within(&primes[top.index], uncovered, &mut memo);
                top.picks = picked.len();
                waiting.push(top);
                continue;
            }
            let d = self.cube(&primes[top.index])?;
            let not_d = self.not(d)?;
            uncovered = self.and(uncovered, not_d)?;
            picked.push(primes[top.index].clone());
        }
        picked.sort();
        self.drop_redundant(picked, absent)
    }

    /// The fraction of all letters at which both the cube (literals in increasing
    /// variable order) and the 0/1 diagram `f` hold: the share of `cube & f`, walked
    /// along the cube instead of built (building it for every prime the greedy cover
    /// measures was most of that cover's time). `memo` is scratch.
    fn share_within(&self, cube: &[Literal], f: NodeId, memo: &mut ShareMemo) -> f64 {
        memo.start(self.nodes.len());
        self.share_from(cube, 0, f, memo)
    }

    fn share_from(&self, cube: &[Literal], mut at: usize, f: NodeId, memo: &mut ShareMemo) -> f64 {
        // Each literal of the cube halves the letters, wherever it sits.
        let v = if f.is_leaf() { u32::MAX } else { self.nodes[f.0 as usize].var };
        let mut scale = 1.0;
        while at < cube.len() && cube[at].var < v {
            scale /= 2.0;
            at += 1;
        }
        if f.is_leaf() {
            return scale * f.value() as f64;
        }
        if let Some(s) = memo.get(f) {
            return scale * s;
        }
        let n = self.nodes[f.0 as usize];
        let s = match cube.get(at) {
            Some(l) if l.var == v => self.share_from(cube, at + 1, if l.positive { n.hi } else { n.lo }, memo) / 2.0,
            _ => (self.share_from(cube, at, n.lo, memo) + self.share_from(cube, at, n.hi, memo)) / 2.0,
        };
        memo.insert(f, s);
        scale * s
    }
}

#[cfg(test)]
mod tests {
    use super::super::cover::tests::{from_table, random_bits};
    use super::*;

    /// The greedy pick as a scan of every prime at every step, the oracle of the
    /// heap-driven `greedy_cover_within`.
    fn greedy_by_scans(dd: &mut Dd, f: NodeId, absent: NodeId, primes: &[Cube]) -> Vec<Cube> {
        let (mut uncovered, mut picked) = (f, Vec::new());
        while uncovered != NodeId::FALSE {
            let mut best: Option<(f64, usize)> = None;
            for (i, p) in primes.iter().enumerate() {
                let d = dd.cube(p).unwrap();
                let part = dd.and(d, uncovered).unwrap();
                let share = dd.share_within(&[], part, &mut ShareMemo::default());
                let better = match best {
                    None => share > 0.0,
                    Some((s, j)) => share > s || (share == s && p.len() < primes[j].len()),
                };
                if better {
                    best = Some((share, i));
                }
            }
            let Some((_, i)) = best else { break };
            let d = dd.cube(&primes[i]).unwrap();
            let not_d = dd.not(d).unwrap();
            uncovered = dd.and(uncovered, not_d).unwrap();
            picked.push(primes[i].clone());
        }
        picked.sort();
        dd.drop_redundant(picked, absent).unwrap()
    }

    #[test]
    fn the_greedy_cover_picks_what_scanning_every_prime_picks() {
        const VARS: u32 = 6;
        let mut dd = Dd::new(1 << 20);
        let mut next = random_bits(0x9e37_79b9_7f4a_7c15);
        let function = |dd: &mut Dd, table: u64| from_table(dd, table, VARS);
        let mut picks = 0;
        for _ in 0..200 {
            let table = next() << 32 | next();
            let dont_care = next() & next() & (next() << 32 | next()) & !table;
            let (f, absent) = (function(&mut dd, table), function(&mut dd, dont_care));
            let primes = dd.prime_implicants_within(f, absent, usize::MAX).unwrap().unwrap();
            let cover = dd.greedy_cover_within(f, absent, &primes).unwrap();
            assert_eq!(cover, greedy_by_scans(&mut dd, f, absent, &primes), "tables {table:#x}, {dont_care:#x}");
            let union = cover.iter().fold(NodeId::FALSE, |u, c| {
                let c = dd.cube(c).unwrap();
                dd.or(u, c).unwrap()
            });
            let upper = dd.or(f, absent).unwrap();
            assert!(dd.implies(f, union) && dd.implies(union, upper), "a cover of {table:#x} within {dont_care:#x}");
            picks += cover.len();
        }
        assert!(picks > 400, "covers of several products each: {picks} in all");
    }
}
