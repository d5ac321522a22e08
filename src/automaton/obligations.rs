//! Obligations: hash-consed formulas in negation normal form, built only through
//! smart constructors that keep them in a canonical shape, so that equal obligations
//! usually get equal ids and the construction stays finite and small.
//!
//! The shape: `&`/`|` flattened, sorted and deduplicated; constants absorbed;
//! `p & !p` is false; and windows of one operator over the same operands merged or
//! subsumed: in a conjunction `F[0,3] c & F[0,5] c` is `F[0,3] c` and
//! `G[0,3] b & G[2,6] b` is `G[0,6] b`, in a disjunction the duals. Without those
//! rules `G (a -> F[0,b] c)` would reach 2^b obligations before minimisation; with
//! them it reaches b + 2.

use rustc_hash::FxHashMap as HashMap;

use super::dd::{fold_balanced, Dd, NodeId, NodeLimitExceeded};
use crate::logic::{Memo, Nnf, Window};
use std::sync::Arc;

mod absorb;

/// An obligation id; ids are only meaningful within their `Terms`.
pub type TermId = u32;

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Term {
    True,
    False,
    Lit(u32, bool),
    And(Box<[TermId]>),
    Or(Box<[TermId]>),
    Next(TermId),
    WeakNext(TermId),
    Until(Window, TermId, TermId),
    Release(Window, TermId, TermId),
}

/// The obligation store.
#[derive(Debug)]
pub struct Terms {
    nodes: Vec<Term>,
    index: HashMap<Term, TermId>,
    /// Boolean functions over temporal atoms (variables are atom term ids), for
    /// `canonical`.
    atoms: Dd,
    to_bdd: HashMap<TermId, NodeId>,
    canonical: HashMap<TermId, TermId>,
    by_function: HashMap<NodeId, TermId>,
}

/// Decision-diagram nodes one obligation's canonical form may add.
const CANONICAL_BUDGET: usize = 200_000;

/// Literals the covers made for one obligation's class may hold (about 8 bytes each):
/// a chain such as `s_i = s_(i-1) U !s_(i-1)` has diagrams within the budget above
/// whose covers need gigabytes.
const CANONICAL_COVER_LITERALS: usize = 1 << 20;

pub const TRUE: TermId = 0;
pub const FALSE: TermId = 1;

impl Terms {
    pub fn new(node_limit: usize) -> Terms {
        let mut t = Terms {
            nodes: Vec::new(),
            index: HashMap::default(),
            atoms: Dd::new(node_limit),
            to_bdd: HashMap::default(),
            canonical: HashMap::default(),
            by_function: HashMap::default(),
        };
        t.intern(Term::True);
        t.intern(Term::False);
        t
    }

    pub fn get(&self, id: TermId) -> &Term {
        &self.nodes[id as usize]
    }

    fn intern(&mut self, t: Term) -> TermId {
        if let Some(&id) = self.index.get(&t) {
            return id;
        }
        let id = self.nodes.len() as TermId;
        self.nodes.push(t.clone());
        self.index.insert(t, id);
        id
    }

    /// Interns a normal-form formula, each of its shared nodes once.
    pub fn add_nnf(&mut self, f: &Nnf) -> TermId {
        self.add_nnf_in(f, &mut Memo::new())
    }

    fn add_nnf_in(&mut self, f: &Nnf, memo: &mut Memo<TermId>) -> TermId {
        let mut add = |g: &Arc<Nnf>| memo.once(g, |memo, g| self.add_nnf_in(g, memo));
        match f {
            Nnf::True => TRUE,
            Nnf::False => FALSE,
            Nnf::Lit(i, pos) => self.lit(*i as u32, *pos),
            Nnf::And(v) => {
                let parts = v.iter().map(add).collect();
                self.and(parts)
            }
            Nnf::Or(v) => {
                let parts = v.iter().map(add).collect();
                self.or(parts)
            }
            Nnf::Next(a) => {
                let a = add(a);
                self.next(a)
            }
            Nnf::WeakNext(a) => {
                let a = add(a);
                self.weak_next(a)
            }
            Nnf::Until(w, l, r) => {
                let (l, r) = (add(l), add(r));
                self.until(*w, l, r)
            }
            Nnf::Release(w, l, r) => {
                let (l, r) = (add(l), add(r));
                self.release(*w, l, r)
            }
        }
    }

    /// A representative of the obligation's class under propositional equivalence of
    /// its `&`/`|` structure over temporal atoms: the irredundant sum of products of
    /// its Boolean function, rebuilt with the smart constructors. Syntactic rules alone
    /// do not make progression finite (`(G a) U (G b)` grows without bound under
    /// distribution); classes of Boolean functions over the finitely many atoms do.
    pub fn canonical(&mut self, t: TermId) -> Result<TermId, NodeLimitExceeded> {
        if let Some(&c) = self.canonical.get(&t) {
            return Ok(c);
        }
        // A bad atom order can make the diagram exponential; past a budget the
        // syntactic form stands (the state limit still bounds the construction).
        let limit = self.atoms.node_limit();
        self.atoms.set_node_limit(limit.min(self.atoms.nodes() + CANONICAL_BUDGET));
        let f = self.bdd(t);
        self.atoms.set_node_limit(limit);
        let f = match f {
            Ok(f) => f,
            Err(_) if self.atoms.nodes() < limit => {
                self.canonical.insert(t, t);
                return Ok(t);
            }
            Err(e) => return Err(e),
        };
        if let Some(&c) = self.by_function.get(&f) {
            self.canonical.insert(t, c);
            return Ok(c);
        }
        let Some(cover) = self.atoms.irredundant_cover_bounded(f, CANONICAL_COVER_LITERALS)? else {
            // As past the node budget, the syntactic form stands, and it represents its
            // class: a term of the same function is not tried again.
            self.by_function.insert(f, t);
            self.canonical.insert(t, t);
            return Ok(t);
        };
        let products: Vec<TermId> = cover
            .into_iter()
            .map(|cube| {
                // A monotone function's primes are positive.
                let parts = cube.iter().map(|l| l.var).collect();
                self.and(parts)
            })
            .collect();
        let c = self.or(products);
        self.by_function.insert(f, c);
        self.canonical.insert(t, c);
        self.canonical.insert(c, c);
        Ok(c)
    }

    fn bdd(&mut self, t: TermId) -> Result<NodeId, NodeLimitExceeded> {
        if let Some(&f) = self.to_bdd.get(&t) {
            return Ok(f);
        }
        let f = match self.get(t).clone() {
            Term::True => NodeId::TRUE,
            Term::False => NodeId::FALSE,
            Term::And(parts) | Term::Or(parts) => {
                let conj = matches!(self.get(t), Term::And(_));
                let functions = parts.iter().map(|&p| self.bdd(p)).collect::<Result<Vec<NodeId>, _>>()?;
                let atoms = &mut self.atoms;
                let folded =
                    fold_balanced(&functions, &mut |a, b| if conj { atoms.and(a, b) } else { atoms.or(a, b) })?;
                folded.unwrap_or(if conj { NodeId::TRUE } else { NodeId::FALSE })
            }
            _ => self.atoms.node(t, NodeId::FALSE, NodeId::TRUE)?,
        };
        self.to_bdd.insert(t, f);
        Ok(f)
    }

    pub fn lit(&mut self, p: u32, positive: bool) -> TermId {
        self.intern(Term::Lit(p, positive))
    }

    pub fn next(&mut self, a: TermId) -> TermId {
        if a == FALSE {
            return FALSE;
        }
        self.intern(Term::Next(a))
    }

    pub fn weak_next(&mut self, a: TermId) -> TermId {
        if a == TRUE {
            return TRUE;
        }
        self.intern(Term::WeakNext(a))
    }

    pub fn until(&mut self, w: Window, l: TermId, r: TermId) -> TermId {
        if r == FALSE {
            return FALSE;
        }
        if w.lo == 0 && r == TRUE {
            return TRUE;
        }
        if l == FALSE {
            // No step before the witness may exist, so the witness is now.
            return if w.lo == 0 { r } else { FALSE };
        }
        if l == TRUE && r == TRUE {
            // `F[a,b] true` only asks for a step t + a.
            return self.intern(Term::Until(Window::new(w.lo, Some(w.lo)), l, r));
        }
        if l == TRUE {
            // `F[a,b] F[c,d] p = F[a+c,b+d] p`: the inner witness's steps are the
            // sums. A chain of specs that each say `F` of the one before is then one
            // term, where the nested form cost the construction n^2.
            if let Term::Until(inner, TRUE, p) = *self.get(r) {
                if let Some(sum) = w.then(inner) {
                    return self.until(sum, TRUE, p);
                }
            }
        }
        self.intern(Term::Until(w, l, r))
    }

    pub fn release(&mut self, w: Window, l: TermId, r: TermId) -> TermId {
        if r == TRUE {
            return TRUE;
        }
        if w.lo == 0 && r == FALSE {
            return FALSE;
        }
        if l == TRUE {
            return if w.lo == 0 { r } else { TRUE };
        }
        if l == FALSE && r == FALSE {
            // `G[a,b] false` only says that step t + a does not exist.
            return self.intern(Term::Release(Window::new(w.lo, Some(w.lo)), l, r));
        }
        if l == FALSE {
            // `G[a,b] G[c,d] p = G[a+c,b+d] p`, the dual.
            if let Term::Release(inner, FALSE, p) = *self.get(r) {
                if let Some(sum) = w.then(inner) {
                    return self.release(sum, FALSE, p);
                }
            }
        }
        self.intern(Term::Release(w, l, r))
    }

    pub fn and(&mut self, parts: Vec<TermId>) -> TermId {
        self.junction(parts, true)
    }

    pub fn or(&mut self, parts: Vec<TermId>) -> TermId {
        self.junction(parts, false)
    }

    fn junction(&mut self, parts: Vec<TermId>, conj: bool) -> TermId {
        let (unit, zero) = if conj { (TRUE, FALSE) } else { (FALSE, TRUE) };
        let mut flat: Vec<TermId> = Vec::with_capacity(parts.len());
        for p in parts {
            match self.get(p) {
                Term::And(children) if conj => flat.extend(children.iter().copied()),
                Term::Or(children) if !conj => flat.extend(children.iter().copied()),
                _ if p == unit => {}
                _ if p == zero => return zero,
                _ => flat.push(p),
            }
        }
        flat.sort_unstable();
        flat.dedup();
        for &p in &flat {
            if let Term::Lit(i, pos) = *self.get(p) {
                if self.index.get(&Term::Lit(i, !pos)).is_some_and(|q| flat.binary_search(q).is_ok()) {
                    return zero;
                }
            }
        }
        let flat = self.merge_windows(flat, conj);
        let flat = self.absorb(flat, conj);
        match flat.len() {
            0 => unit,
            1 => flat[0],
            _ => self.intern(if conj { Term::And(flat.into()) } else { Term::Or(flat.into()) }),
        }
    }

    /// Merges or drops bounded operators over the same operands (see the module doc).
    /// Until distributes over the union of its windows in a disjunction, release in a
    /// conjunction; the other way round only containment is sound.
    fn merge_windows(&mut self, parts: Vec<TermId>, conj: bool) -> Vec<TermId> {
        // Usually no two parts share their operands (each `F v_i` of a conjunction is
        // its own): one sorted list tells, where grouping made a list per part.
        let mut operands: Vec<(bool, TermId, TermId)> = parts
            .iter()
            .filter_map(|&p| match *self.get(p) {
                Term::Until(_, l, r) => Some((true, l, r)),
                Term::Release(_, l, r) => Some((false, l, r)),
                _ => None,
            })
            .collect();
        operands.sort_unstable();
        if operands.windows(2).all(|pair| pair[0] != pair[1]) {
            return parts;
        }
        let mut groups: HashMap<(bool, TermId, TermId), Vec<Window>> = HashMap::default();
        let mut rest = Vec::new();
        for &p in &parts {
            match *self.get(p) {
                Term::Until(w, l, r) => groups.entry((true, l, r)).or_default().push(w),
                Term::Release(w, l, r) => groups.entry((false, l, r)).or_default().push(w),
                _ => rest.push(p),
            }
        }
        let mut keys: Vec<_> = groups.keys().copied().collect();
        keys.sort_unstable();
        for key in keys {
            let (is_until, l, r) = key;
            let mut windows = groups.remove(&key).expect("key from the map");
            windows.sort_unstable();
            let unions = is_until != conj;
            let kept: Vec<Window> = if unions {
                let mut merged: Vec<Window> = Vec::new();
                for w in windows {
                    match merged.last().and_then(|m| m.union(w)) {
                        Some(u) => *merged.last_mut().expect("checked") = u,
                        None => merged.push(w),
                    }
                }
                merged
            } else {
                // Keep the strongest: for until in a conjunction the narrowest windows
                // (a window inside another implies it), for release in a disjunction
                // likewise the narrowest (weakest release).
                windows.iter().copied().filter(|w| !windows.iter().any(|o| o != w && w.contains(*o))).collect()
            };
            for w in kept {
                rest.push(if is_until { self.until(w, l, r) } else { self.release(w, l, r) });
            }
        }
        rest.sort_unstable();
        rest.dedup();
        rest
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn w(lo: u32, hi: u32) -> Window {
        Window::new(lo, Some(hi))
    }

    #[test]
    fn nested_eventually_and_always_are_one_window() {
        let mut t = Terms::new(1000);
        let p = t.lit(0, true);
        let inner = t.until(w(0, 3), TRUE, p);
        assert_eq!(t.until(w(1, 2), TRUE, inner), t.until(w(1, 5), TRUE, p));
        let inner = t.release(Window::new(2, None), FALSE, p);
        assert_eq!(t.release(w(1, 2), FALSE, inner), t.release(Window::new(3, None), FALSE, p));
        // Only `true U` and `false R` nest so: `q U (F p)` stays.
        let q = t.lit(1, true);
        let f = t.until(Window::ALL, TRUE, p);
        let until = t.until(Window::ALL, q, f);
        assert!(matches!(t.get(until), Term::Until(_, l, _) if *l == q));
    }

    #[test]
    fn conjunction_of_deadlines_keeps_the_tightest() {
        let mut t = Terms::new(1000);
        let c = t.lit(0, true);
        let f3 = t.until(w(0, 3), TRUE, c);
        let f5 = t.until(w(0, 5), TRUE, c);
        assert_eq!(t.and(vec![f5, f3]), f3);
        assert_eq!(t.or(vec![f5, f3]), f5);
    }

    #[test]
    fn overlapping_always_windows_merge() {
        let mut t = Terms::new(1000);
        let b = t.lit(1, true);
        let g1 = t.release(w(0, 3), FALSE, b);
        let g2 = t.release(w(2, 6), FALSE, b);
        let g = t.release(w(0, 6), FALSE, b);
        assert_eq!(t.and(vec![g1, g2]), g);
    }

    #[test]
    fn complementary_literals_cancel() {
        let mut t = Terms::new(1000);
        let (a, na) = (t.lit(0, true), t.lit(0, false));
        assert_eq!(t.and(vec![a, na]), FALSE);
        assert_eq!(t.or(vec![na, a]), TRUE);
        let x = t.next(a);
        assert_eq!(t.and(vec![x, TRUE, x]), x);
    }
}
