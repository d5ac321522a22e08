//! Temporal formulas after checking: names resolved and expanded, bounds resolved to
//! step counts, `X[n]` rewritten, every atom a numbered predicate. `Formula` keeps the
//! user's operators (for printing and explanation); `Nnf` is the normal form the
//! compiler and the monitor consume: negations on literals only, every derived
//! operator expanded, every bound explicit.

use std::fmt;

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
/// is lowered).
#[derive(Clone, Debug, PartialEq)]
pub enum Formula<A> {
    /// `true`.
    True,
    /// `false`.
    False,
    /// A predicate.
    Atom(A),
    /// `!f`.
    Not(Box<Formula<A>>),
    /// `a & b & ...`.
    And(Vec<Formula<A>>),
    /// `a | b | ...`.
    Or(Vec<Formula<A>>),
    /// `a -> b`.
    Implies(Box<Formula<A>>, Box<Formula<A>>),
    /// `a <-> b`.
    Iff(Box<Formula<A>>, Box<Formula<A>>),
    /// `X f` (strong: there is a next step).
    Next(Box<Formula<A>>),
    /// `WX f` (weak: true at the last step).
    WeakNext(Box<Formula<A>>),
    /// `F[lo,hi] f`.
    Eventually(Window, Box<Formula<A>>),
    /// `G[lo,hi] f`.
    Always(Window, Box<Formula<A>>),
    /// `G![lo,hi]`: the window must fit in the trace.
    StrongAlways(u32, u32, Box<Formula<A>>),
    /// `a U[lo,hi] b`.
    Until(Window, Box<Formula<A>>, Box<Formula<A>>),
    /// `a R[lo,hi] b`.
    Release(Window, Box<Formula<A>>, Box<Formula<A>>),
    /// `a W b`: `(a U b) | G a`.
    WeakUntil(Box<Formula<A>>, Box<Formula<A>>),
    /// `a M b`: `b U (a & b)`.
    StrongRelease(Box<Formula<A>>, Box<Formula<A>>),
}

impl<A> Formula<A> {
    /// Moves the atoms out, left to right, into `out`, dropping the structure.
    pub fn into_atoms(self, out: &mut Vec<A>) {
        use Formula::*;
        match self {
            True | False => {}
            Atom(a) => out.push(a),
            Not(a) | Next(a) | WeakNext(a) | Eventually(_, a) | Always(_, a) | StrongAlways(_, _, a) => {
                a.into_atoms(out)
            }
            And(v) | Or(v) => v.into_iter().for_each(|g| g.into_atoms(out)),
            Implies(a, b) | Iff(a, b) | Until(_, a, b) | Release(_, a, b) | WeakUntil(a, b) | StrongRelease(a, b) => {
                a.into_atoms(out);
                b.into_atoms(out);
            }
        }
    }

    /// Rewrites every atom, keeping the structure; `f` sees atoms left to right.
    pub fn map_atoms<B>(self, f: &mut dyn FnMut(A) -> B) -> Formula<B> {
        use Formula::*;
        let bx = |g: Box<Formula<A>>, f: &mut dyn FnMut(A) -> B| Box::new(g.map_atoms(f));
        match self {
            True => True,
            False => False,
            Atom(a) => Atom(f(a)),
            Not(a) => Not(bx(a, f)),
            And(v) => And(v.into_iter().map(|g| g.map_atoms(f)).collect()),
            Or(v) => Or(v.into_iter().map(|g| g.map_atoms(f)).collect()),
            Implies(a, b) => {
                let a = bx(a, f);
                Implies(a, bx(b, f))
            }
            Iff(a, b) => {
                let a = bx(a, f);
                Iff(a, bx(b, f))
            }
            Next(a) => Next(bx(a, f)),
            WeakNext(a) => WeakNext(bx(a, f)),
            Eventually(w, a) => Eventually(w, bx(a, f)),
            Always(w, a) => Always(w, bx(a, f)),
            StrongAlways(l, h, a) => StrongAlways(l, h, bx(a, f)),
            Until(w, a, b) => {
                let a = bx(a, f);
                Until(w, a, bx(b, f))
            }
            Release(w, a, b) => {
                let a = bx(a, f);
                Release(w, a, bx(b, f))
            }
            WeakUntil(a, b) => {
                let a = bx(a, f);
                WeakUntil(a, bx(b, f))
            }
            StrongRelease(a, b) => {
                let a = bx(a, f);
                StrongRelease(a, bx(b, f))
            }
        }
    }
}

/// Negation normal form over predicate numbers: the compiler's and the monitor's input.
/// `F[a,b] p` is `true U[a,b] p` and `G[a,b] p` is `false R[a,b] p`.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Nnf {
    /// `true`.
    True,
    /// `false`.
    False,
    /// `p_i` when the flag is true, `!p_i` when false.
    Lit(usize, bool),
    /// Conjunction.
    And(Vec<Nnf>),
    /// Disjunction.
    Or(Vec<Nnf>),
    /// Strong next.
    Next(Box<Nnf>),
    /// Weak next.
    WeakNext(Box<Nnf>),
    /// `a U[lo,hi] b`.
    Until(Window, Box<Nnf>, Box<Nnf>),
    /// `a R[lo,hi] b`, the dual of `U`.
    Release(Window, Box<Nnf>, Box<Nnf>),
}

impl Formula<usize> {
    /// The negation normal form of this formula (spec-language.md, "Meaning").
    pub fn to_nnf(&self) -> Nnf {
        nnf(self, true)
    }
}

fn b(n: Nnf) -> Box<Nnf> {
    Box::new(n)
}

fn nnf(f: &Formula<usize>, positive: bool) -> Nnf {
    use Formula as F;
    let pos = positive;
    match f {
        F::True => {
            if pos {
                Nnf::True
            } else {
                Nnf::False
            }
        }
        F::False => {
            if pos {
                Nnf::False
            } else {
                Nnf::True
            }
        }
        F::Atom(i) => Nnf::Lit(*i, pos),
        F::Not(a) => nnf(a, !pos),
        F::And(v) | F::Or(v) => {
            let parts = v.iter().map(|g| nnf(g, pos)).collect();
            if matches!(f, F::And(_)) == pos {
                Nnf::And(parts)
            } else {
                Nnf::Or(parts)
            }
        }
        F::Implies(a, c) => {
            // a -> c = !a | c
            let parts = vec![nnf(a, !pos), nnf(c, pos)];
            if pos {
                Nnf::Or(parts)
            } else {
                Nnf::And(parts)
            }
        }
        F::Iff(a, c) => {
            // (a -> c) & (c -> a)
            let fwd = F::Implies(a.clone(), c.clone());
            let back = F::Implies(c.clone(), a.clone());
            nnf(&F::And(vec![fwd, back]), pos)
        }
        F::Next(a) => {
            if pos {
                Nnf::Next(b(nnf(a, true)))
            } else {
                Nnf::WeakNext(b(nnf(a, false)))
            }
        }
        F::WeakNext(a) => {
            if pos {
                Nnf::WeakNext(b(nnf(a, true)))
            } else {
                Nnf::Next(b(nnf(a, false)))
            }
        }
        F::Eventually(w, a) => temporal(*w, true, &F::True, a, pos),
        F::Always(w, a) => temporal(*w, false, &F::False, a, pos),
        F::StrongAlways(lo, hi, a) => {
            let g = F::Always(Window::new(*lo, Some(*hi)), a.clone());
            let fits = F::Eventually(Window::new(*hi, Some(*hi)), Box::new(F::True));
            nnf(&F::And(vec![g, fits]), pos)
        }
        F::Until(w, a, c) => temporal(*w, true, a, c, pos),
        F::Release(w, a, c) => temporal(*w, false, a, c, pos),
        F::WeakUntil(a, c) => {
            // (a U c) | G a
            let u = F::Until(Window::ALL, a.clone(), c.clone());
            let g = F::Always(Window::ALL, a.clone());
            nnf(&F::Or(vec![u, g]), pos)
        }
        F::StrongRelease(a, c) => {
            // c U (a & c)
            let both = F::And(vec![(**a).clone(), (**c).clone()]);
            nnf(&F::Until(Window::ALL, c.clone(), Box::new(both)), pos)
        }
    }
}

/// `l U[w] r` (until = true) or `l R[w] r`, under the given polarity: a negated until
/// is the release of the negations, and the other way round.
fn temporal(w: Window, until: bool, l: &Formula<usize>, r: &Formula<usize>, pos: bool) -> Nnf {
    let (lhs, rhs) = (b(nnf(l, pos)), b(nnf(r, pos)));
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
    fn windows_union_only_when_they_touch() {
        let w = |l, h| Window::new(l, Some(h));
        assert_eq!(w(0, 3).union(w(4, 6)), Some(w(0, 6)));
        assert_eq!(w(0, 3).union(w(5, 6)), None);
        assert_eq!(w(2, 3).union(Window::new(0, None)), Some(Window::new(0, None)));
        assert!(w(0, 5).contains(w(1, 4)));
        assert!(!w(1, 4).contains(w(0, 5)));
    }

    #[test]
    fn negation_dualises_temporal_operators() {
        let f: Formula<usize> =
            Formula::Not(Box::new(Formula::Eventually(Window::new(1, Some(2)), Box::new(Formula::Atom(0)))));
        assert_eq!(f.to_nnf(), Nnf::Release(Window::new(1, Some(2)), b(Nnf::False), b(Nnf::Lit(0, false))));
        let x: Formula<usize> = Formula::Not(Box::new(Formula::Next(Box::new(Formula::Atom(3)))));
        assert_eq!(x.to_nnf(), Nnf::WeakNext(b(Nnf::Lit(3, false))));
    }
}
