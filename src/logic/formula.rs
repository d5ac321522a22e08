//! Temporal formulas after checking: names resolved and expanded, bounds resolved to
//! step counts, `X[n]` rewritten, every atom a numbered predicate. `Formula` keeps the
//! user's operators (for printing and explanation); `Nnf` is the normal form the
//! compiler and the monitor consume: negations on literals only, every derived
//! operator expanded, every bound explicit. Both are DAGs: a name used twice is one
//! node.

use super::Memo;
use std::fmt;
use std::sync::Arc;

/// A time window `[lo, hi]` in steps; `hi == None` is `inf`.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Window {
    /// The first step, counted from now.
    pub lo: u32,
    /// The last step, or `None` for no end.
    pub hi: Option<u32>,
}

impl Window {
    /// `[0,inf]`: the unbounded operators' window.
    pub const ALL: Window = Window { lo: 0, hi: None };

    /// `[lo, hi]`.
    pub fn new(lo: u32, hi: Option<u32>) -> Window {
        Window { lo, hi }
    }

    /// Whether every step of `other` lies in `self`.
    pub fn contains(self, other: Window) -> bool {
        self.lo <= other.lo
            && match (self.hi, other.hi) {
                (None, _) => true,
                (Some(_), None) => false,
                (Some(a), Some(b)) => b <= a,
            }
    }

    /// The steps `s + t` for `s` in `self` and `t` in `then`: the window of a window
    /// inside another (`F[a,b] F[c,d]` is `F[a+c,b+d]`); `None` past `u32::MAX`.
    pub fn then(self, then: Window) -> Option<Window> {
        let hi = match (self.hi, then.hi) {
            (Some(a), Some(b)) => Some(a.checked_add(b)?),
            _ => None,
        };
        Some(Window { lo: self.lo.checked_add(then.lo)?, hi })
    }

    /// The union of two windows when it is one window (they overlap or touch).
    pub fn union(self, other: Window) -> Option<Window> {
        let (first, second) = if self.lo <= other.lo { (self, other) } else { (other, self) };
        match first.hi {
            None => Some(first),
            Some(h) if (second.lo as u64) <= h as u64 + 1 => {
                Some(Window { lo: first.lo, hi: second.hi.map(|h2| h.max(h2)) })
            }
            Some(_) => None,
        }
    }
}

impl fmt::Display for Window {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.hi {
            Some(h) => write!(f, "[{},{}]", self.lo, h),
            None => write!(f, "[{},inf]", self.lo),
        }
    }
}

/// A checked temporal formula over atoms of type `A` (predicate numbers once a spec
/// is lowered). Operands are shared (`Arc`): a `pred` or `spec` named twice is one node
/// with two parents, so a formula is a DAG whose expanded tree may be exponentially
/// larger, and every walk below visits a shared node once (`Memo`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Formula<A> {
    /// `true`.
    True,
    /// `false`.
    False,
    /// A predicate.
    Atom(A),
    /// `!f`.
    Not(Arc<Formula<A>>),
    /// `a & b & ...`.
    And(Vec<Arc<Formula<A>>>),
    /// `a | b | ...`.
    Or(Vec<Arc<Formula<A>>>),
    /// `a -> b`.
    Implies(Arc<Formula<A>>, Arc<Formula<A>>),
    /// `a <-> b`.
    Iff(Arc<Formula<A>>, Arc<Formula<A>>),
    /// `X f` (strong: there is a next step).
    Next(Arc<Formula<A>>),
    /// `WX f` (weak: true at the last step).
    WeakNext(Arc<Formula<A>>),
    /// `F[lo,hi] f`.
    Eventually(Window, Arc<Formula<A>>),
    /// `G[lo,hi] f`.
    Always(Window, Arc<Formula<A>>),
    /// `G![lo,hi]`: the window must fit in the trace.
    StrongAlways(u32, u32, Arc<Formula<A>>),
    /// `a U[lo,hi] b`.
    Until(Window, Arc<Formula<A>>, Arc<Formula<A>>),
    /// `a R[lo,hi] b`.
    Release(Window, Arc<Formula<A>>, Arc<Formula<A>>),
    /// `a W b`: `(a U b) | G a`.
    WeakUntil(Arc<Formula<A>>, Arc<Formula<A>>),
    /// `a M b`: `b U (a & b)`.
    StrongRelease(Arc<Formula<A>>, Arc<Formula<A>>),
}

impl<A> Formula<A> {
    /// Calls `f` on each operand, left to right.
    pub fn for_each_operand<'a>(&'a self, mut f: impl FnMut(&'a Arc<Formula<A>>)) {
        use Formula::*;
        match self {
            True | False | Atom(_) => {}
            Not(a) | Next(a) | WeakNext(a) | Eventually(_, a) | Always(_, a) | StrongAlways(_, _, a) => f(a),
            And(v) | Or(v) => v.iter().for_each(f),
            Implies(a, b) | Iff(a, b) | Until(_, a, b) | Release(_, a, b) | WeakUntil(a, b) | StrongRelease(a, b) => {
                f(a);
                f(b)
            }
        }
    }

    /// The atoms, left to right, those of a shared node once (where it is first met).
    pub fn atoms(&self) -> Vec<&A> {
        let mut out = Vec::new();
        self.each_node_once(&mut |g| {
            if let Formula::Atom(a) = g {
                out.push(a);
            }
            true
        });
        out
    }

    /// Nodes of the formula, a shared node once; the count stops once it passes
    /// `limit`, so the walk does too.
    pub fn nodes_up_to(&self, limit: u64) -> u64 {
        let mut n = 0;
        self.each_node_once(&mut |_| {
            n += 1;
            n <= limit
        });
        n
    }

    /// Calls `visit` on each node, a node before its operands and those left to right,
    /// a shared node once (where it is first met); the walk ends where `visit` says
    /// false.
    fn each_node_once<'a>(&'a self, visit: &mut dyn FnMut(&'a Formula<A>) -> bool) {
        self.visit_in(visit, &mut Memo::new());
    }

    /// `each_node_once` from this node: whether the walk is to go on.
    fn visit_in<'a>(&'a self, visit: &mut dyn FnMut(&'a Formula<A>) -> bool, seen: &mut Memo<bool>) -> bool {
        let mut go_on = visit(self);
        self.for_each_operand(|g| {
            if go_on {
                go_on = seen.once(g, |seen, g| g.visit_in(visit, seen));
            }
        });
        go_on
    }

    /// The same formula with every atom rewritten; `f` sees atoms left to right, those
    /// of a shared node once, and the result shares what this formula shares.
    pub fn map_atoms<B>(&self, f: &mut dyn FnMut(&A) -> B) -> Formula<B> {
        self.map_in(f, &mut Memo::new())
    }

    fn map_in<B>(&self, f: &mut dyn FnMut(&A) -> B, memo: &mut Memo<Arc<Formula<B>>>) -> Formula<B> {
        use Formula::*;
        let mut m = |g: &Arc<Formula<A>>| memo.once(g, |memo, g| Arc::new(g.map_in(f, memo)));
        match self {
            True => True,
            False => False,
            Atom(a) => Atom(f(a)),
            Not(a) => Not(m(a)),
            And(v) => And(v.iter().map(m).collect()),
            Or(v) => Or(v.iter().map(m).collect()),
            Implies(a, b) => Implies(m(a), m(b)),
            Iff(a, b) => Iff(m(a), m(b)),
            Next(a) => Next(m(a)),
            WeakNext(a) => WeakNext(m(a)),
            Eventually(w, a) => Eventually(*w, m(a)),
            Always(w, a) => Always(*w, m(a)),
            StrongAlways(l, h, a) => StrongAlways(*l, *h, m(a)),
            Until(w, a, b) => Until(*w, m(a), m(b)),
            Release(w, a, b) => Release(*w, m(a), m(b)),
            WeakUntil(a, b) => WeakUntil(m(a), m(b)),
            StrongRelease(a, b) => StrongRelease(m(a), m(b)),
        }
    }
}

/// Negation normal form over predicate numbers: the compiler's and the monitor's input.
/// `F[a,b] p` is `true U[a,b] p` and `G[a,b] p` is `false R[a,b] p`. Operands are
/// shared as in `Formula`: what a walk computes for a node it should compute once
/// (`Memo`), or a formula built by doubling costs the size of its tree.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Nnf {
    /// `true`.
    True,
    /// `false`.
    False,
    /// `p_i` when the flag is true, `!p_i` when false.
    Lit(usize, bool),
    /// Conjunction.
    And(Vec<Arc<Nnf>>),
    /// Disjunction.
    Or(Vec<Arc<Nnf>>),
    /// Strong next.
    Next(Arc<Nnf>),
    /// Weak next.
    WeakNext(Arc<Nnf>),
    /// `a U[lo,hi] b`.
    Until(Window, Arc<Nnf>, Arc<Nnf>),
    /// `a R[lo,hi] b`, the dual of `U`.
    Release(Window, Arc<Nnf>, Arc<Nnf>),
}

impl Nnf {
    /// Calls `f` on each operand, left to right.
    pub fn for_each_operand<'a>(&'a self, f: impl FnMut(&'a Arc<Nnf>)) {
        match self {
            Nnf::True | Nnf::False | Nnf::Lit(..) => {}
            Nnf::And(v) | Nnf::Or(v) => v.iter().for_each(f),
            Nnf::Next(a) | Nnf::WeakNext(a) => std::iter::once(a).for_each(f),
            Nnf::Until(_, a, b) | Nnf::Release(_, a, b) => [a, b].into_iter().for_each(f),
        }
    }

    /// Nodes below and including this one, a shared operand once: how many signals a
    /// walk that computes each node once (the monitor) keeps.
    pub fn distinct_nodes(&self) -> usize {
        let mut seen = std::collections::HashSet::new();
        let mut stack: Vec<&Nnf> = vec![self];
        let mut count = 1;
        while let Some(node) = stack.pop() {
            node.for_each_operand(|a| {
                if seen.insert(Arc::as_ptr(a)) {
                    count += 1;
                    stack.push(a);
                }
            });
        }
        count
    }
}

impl Formula<usize> {
    /// The negation normal form of this formula (spec-language.md, "Meaning"). A node
    /// shared here is converted once under each polarity, and shared in the result.
    pub fn to_nnf(&self) -> Nnf {
        nnf(self, true, &mut Memo::new())
    }
}

/// `f` under the polarity, as an operand: computed once per shared node and polarity.
fn sub(f: &Arc<Formula<usize>>, positive: bool, done: &mut Memo<Arc<Nnf>>) -> Arc<Nnf> {
    done.once_under(f, positive, |done, g| Arc::new(nnf(g, positive, done)))
}

fn nnf(f: &Formula<usize>, positive: bool, done: &mut Memo<Arc<Nnf>>) -> Nnf {
    use Formula as F;
    let pos = positive;
    match f {
        F::True | F::False => {
            if matches!(f, F::True) == pos {
                Nnf::True
            } else {
                Nnf::False
            }
        }
        F::Atom(i) => Nnf::Lit(*i, pos),
        F::Not(a) => Arc::unwrap_or_clone(sub(a, !pos, done)),
        F::And(v) | F::Or(v) => {
            let parts = v.iter().map(|g| sub(g, pos, done)).collect();
            if matches!(f, F::And(_)) == pos {
                Nnf::And(parts)
            } else {
                Nnf::Or(parts)
            }
        }
        F::Implies(a, c) => {
            // a -> c = !a | c
            let parts = vec![sub(a, !pos, done), sub(c, pos, done)];
            if pos {
                Nnf::Or(parts)
            } else {
                Nnf::And(parts)
            }
        }
        F::Iff(a, c) => {
            // (a -> c) & (c -> a)
            let fwd = Arc::new(F::Implies(a.clone(), c.clone()));
            let back = Arc::new(F::Implies(c.clone(), a.clone()));
            nnf(&F::And(vec![fwd, back]), pos, done)
        }
        F::Next(a) | F::WeakNext(a) => {
            let inner = sub(a, pos, done);
            // The negation of a strong next is the weak next of the negation.
            if matches!(f, F::Next(_)) == pos {
                Nnf::Next(inner)
            } else {
                Nnf::WeakNext(inner)
            }
        }
        F::Eventually(w, a) => temporal(*w, true, &Arc::new(F::True), a, pos, done),
        F::Always(w, a) => temporal(*w, false, &Arc::new(F::False), a, pos, done),
        F::StrongAlways(lo, hi, a) => {
            let g = Arc::new(F::Always(Window::new(*lo, Some(*hi)), a.clone()));
            let fits = Arc::new(F::Eventually(Window::new(*hi, Some(*hi)), Arc::new(F::True)));
            nnf(&F::And(vec![g, fits]), pos, done)
        }
        F::Until(w, a, c) => temporal(*w, true, a, c, pos, done),
        F::Release(w, a, c) => temporal(*w, false, a, c, pos, done),
        F::WeakUntil(a, c) => {
            // (a U c) | G a
            let u = Arc::new(F::Until(Window::ALL, a.clone(), c.clone()));
            let g = Arc::new(F::Always(Window::ALL, a.clone()));
            nnf(&F::Or(vec![u, g]), pos, done)
        }
        F::StrongRelease(a, c) => {
            // c U (a & c)
            let both = Arc::new(F::And(vec![a.clone(), c.clone()]));
            nnf(&F::Until(Window::ALL, c.clone(), both), pos, done)
        }
    }
}

/// `l U[w] r` (until = true) or `l R[w] r`, under the given polarity: a negated
/// until is the release of the negations, and the other way round.
fn temporal(
    w: Window,
    until: bool,
    l: &Arc<Formula<usize>>,
    r: &Arc<Formula<usize>>,
    pos: bool,
    done: &mut Memo<Arc<Nnf>>,
) -> Nnf {
    let (lhs, rhs) = (sub(l, pos, done), sub(r, pos, done));
    if until == pos {
        Nnf::Until(w, lhs, rhs)
    } else {
        Nnf::Release(w, lhs, rhs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distinct_nodes_count_a_shared_operand_once() {
        let p = Arc::new(Nnf::Lit(0, true));
        let both = Arc::new(Nnf::And(vec![p.clone(), Arc::new(Nnf::Lit(1, false))]));
        let f = Nnf::Or(vec![both.clone(), both, p]);
        // Or, And, p0, !p1: the second And and the second p0 are the same nodes.
        assert_eq!(f.distinct_nodes(), 4);
        assert_eq!(Nnf::True.distinct_nodes(), 1);
    }

    #[test]
    fn windows_union_only_when_they_touch() {
        let w = |l, h| Window::new(l, Some(h));
        assert_eq!(w(0, 3).union(w(4, 6)), Some(w(0, 6)));
        assert_eq!(w(0, 3).union(w(5, 6)), None);
        assert_eq!(w(2, 3).union(Window::new(0, None)), Some(Window::new(0, None)));
        assert!(w(0, 5).contains(w(1, 4)));
        assert_eq!(w(1, 3).then(w(2, 4)), Some(w(3, 7)));
        assert_eq!(w(1, 3).then(Window::new(2, None)), Some(Window::new(3, None)));
        assert_eq!(w(u32::MAX, u32::MAX).then(w(1, 1)), None);
        assert!(!w(1, 4).contains(w(0, 5)));
    }

    #[test]
    fn negation_dualises_temporal_operators() {
        let b = Arc::new;
        let f: Formula<usize> = Formula::Not(b(Formula::Eventually(Window::new(1, Some(2)), b(Formula::Atom(0)))));
        let want = Nnf::Release(Window::new(1, Some(2)), Arc::new(Nnf::False), Arc::new(Nnf::Lit(0, false)));
        assert_eq!(f.to_nnf(), want);
        let x: Formula<usize> = Formula::Not(b(Formula::Next(b(Formula::Atom(3)))));
        assert_eq!(x.to_nnf(), Nnf::WeakNext(Arc::new(Nnf::Lit(3, false))));
    }

    /// Nodes of the tree, every shared node counted once per parent, saturating: what
    /// a walk that does not memoise would visit.
    fn tree_size(n: &Nnf) -> u64 {
        fn walk(n: &Nnf, memo: &mut Memo<u64>) -> u64 {
            let mut size = 1u64;
            n.for_each_operand(|g| size = size.saturating_add(memo.once(g, |memo, g| walk(g, memo))));
            size
        }
        walk(n, &mut Memo::new())
    }

    /// `p_i = p_(i-1) <-> X p_(i-1)` for `n` levels over `p_0 = atom 0`: each level one
    /// node used twice, and `<->` needs each operand under both polarities.
    fn doubling(n: usize) -> Formula<usize> {
        let mut f = Arc::new(Formula::Atom(0));
        for _ in 0..n {
            f = Arc::new(Formula::Iff(f.clone(), Arc::new(Formula::Next(f.clone()))));
        }
        Arc::unwrap_or_clone(f)
    }

    #[test]
    fn a_shared_formula_is_walked_once_per_node_and_stays_shared() {
        // 2^200 paths from the root: a walk per path would never end.
        let f = doubling(200);
        assert_eq!(f.atoms(), vec![&0]);
        let renamed = f.map_atoms(&mut |a| a + 1);
        assert_eq!(renamed.atoms(), vec![&1]);
        // Two nodes a level (`<->` and `X`), and the atom; a count stops at its limit.
        assert_eq!((f.nodes_up_to(u64::MAX), f.nodes_up_to(10)), (401, 11));
        let nnf = f.to_nnf();
        assert_eq!(tree_size(&nnf), u64::MAX);
        // One level: (!p | X p) & (!X p | p), negations pushed to the literals.
        let lit = |pos| Arc::new(Nnf::Lit(0, pos));
        let or = |a: Arc<Nnf>, b: Arc<Nnf>| Arc::new(Nnf::Or(vec![a, b]));
        let one = Nnf::And(vec![
            or(lit(false), Arc::new(Nnf::Next(lit(true)))),
            or(Arc::new(Nnf::WeakNext(lit(false))), lit(true)),
        ]);
        assert_eq!(doubling(1).to_nnf(), one);
        // Five nodes a level, and four uses of the level below: 5 + 4 * 9.
        assert_eq!((tree_size(&one), tree_size(&doubling(2).to_nnf())), (9, 41));
    }
}
