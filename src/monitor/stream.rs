//! Robustness at step 0 by one backward pass that holds no trace: the steps arrive
//! last first, and each operator keeps only what its window needs (a running value for
//! the unbounded ones, the last `b + 1` steps for a bound `b`). It computes exactly what
//! `robustness` does, operator for operator, so `specc monitor` can read a trace of any
//! length back to front in blocks instead of keeping k values a step.

use std::collections::VecDeque;

use crate::logic::{Memo, Nnf, Window};
use std::sync::Arc;

/// The robustness of a formula, fed the predicates' values one step at a time from the
/// last step to the first.
///
/// ```
/// use specc::logic::CheckOptions;
/// use specc::monitor::{robustness, Backward};
///
/// let program = specc::check_str("state x\nspec reach = F[1,2] x >= 1\n", &CheckOptions::default())?;
/// let nnf = program.specs[0].nnf();
/// let xs = [0.0, 0.5, 1.25, 0.75];
/// let mut backward = Backward::new(&nnf);
/// let mut rho = f64::NAN;
/// for &x in xs.iter().rev() {
///     rho = backward.step(&[x - 1.0]);
/// }
/// let mu = vec![xs.iter().map(|x| x - 1.0).collect::<Vec<f64>>()];
/// assert_eq!(rho, robustness(&nnf, &mu, xs.len())[0]);
/// # Ok::<(), specc::Error>(())
/// ```
#[derive(Clone, Debug)]
pub struct Backward {
    /// Children before parents; the root is last.
    nodes: Vec<Node>,
    /// Each node's value at the step being fed.
    values: Vec<f64>,
    /// Steps fed so far: the step being fed is this many before the last.
    fed: usize,
}

#[derive(Clone, Debug)]
enum Node {
    Constant(f64),
    Literal(usize, bool),
    And(Vec<usize>),
    Or(Vec<usize>),
    /// `X` (`strong`) or `WX`: the child's value one step later, kept from the step fed
    /// before.
    Next {
        child: usize,
        strong: bool,
        later: Option<f64>,
    },
    /// `l U[w] r`, or `l R[w] r` as the negated until of the negated operands.
    Until {
        l: usize,
        r: usize,
        negated: bool,
        until: Until,
    },
}

/// What an until keeps between steps; `s` counts steps from the last (the reverse
/// index), so the window's indices need no trace length.
#[derive(Clone, Debug)]
enum Until {
    /// `F[lo,inf]`: r over the last `lo` steps, and the best r beyond them.
    Suffix { lo: usize, recent: VecDeque<f64>, beyond: f64 },
    /// `F[lo,hi]`: r over the last `lo` steps, and a monotone deque `(s, r)` of the
    /// window, oldest (latest step) at the back.
    Window { lo: usize, hi: usize, recent: VecDeque<f64>, window: VecDeque<(usize, f64)> },
    /// `U[a,inf]`: u0 = r U l from each step, the last `a + 1` of them, and a monotone
    /// deque for the least l over the `a` steps from now.
    Unbounded { a: usize, u0: f64, delayed: VecDeque<f64>, lmin: VecDeque<(usize, f64)> },
    /// `U[a,b]`: l and r over the last `b + 1` steps, as `robustness` scans them.
    Bounded { a: usize, b: usize, ls: VecDeque<f64>, rs: VecDeque<f64> },
}

impl Backward {
    /// The evaluator of `formula`, before any step.
    pub fn new(formula: &Nnf) -> Backward {
        let mut nodes = Vec::new();
        flatten(formula, &mut nodes, &mut Memo::new());
        let values = vec![0.0; nodes.len()];
        Backward { nodes, values, fed: 0 }
    }

    /// Feeds the step before the ones fed so far (`mu[i]` is predicate i's value
    /// there) and returns the formula's robustness at it.
    pub fn step(&mut self, mu: &[f64]) -> f64 {
        let s = self.fed;
        for k in 0..self.nodes.len() {
            let values = &self.values;
            let v = match &mut self.nodes[k] {
                Node::Constant(c) => *c,
                Node::Literal(i, positive) => {
                    if *positive {
                        mu[*i]
                    } else {
                        -mu[*i]
                    }
                }
                Node::And(parts) => parts.iter().fold(f64::INFINITY, |acc, &p| acc.min(values[p])),
                Node::Or(parts) => parts.iter().fold(f64::NEG_INFINITY, |acc, &p| acc.max(values[p])),
                Node::Next { child, strong, later } => {
                    let end = if *strong { f64::NEG_INFINITY } else { f64::INFINITY };
                    let v = later.unwrap_or(end);
                    *later = Some(values[*child]);
                    v
                }
                Node::Until { l, r, negated, until } => {
                    let sign = if *negated { -1.0 } else { 1.0 };
                    sign * until.step(s, sign * values[*l], sign * values[*r])
                }
            };
            self.values[k] = v;
        }
        self.fed += 1;
        *self.values.last().expect("a formula has at least one node")
    }
}

impl Until {
    fn new(w: Window, eventually: bool) -> Until {
        let lo = w.lo as usize;
        match (eventually, w.hi) {
            (true, None) => Until::Suffix { lo, recent: VecDeque::new(), beyond: f64::NEG_INFINITY },
            (true, Some(hi)) => Until::Window { lo, hi: hi as usize, recent: VecDeque::new(), window: VecDeque::new() },
            (false, None) => {
                Until::Unbounded { a: lo, u0: f64::NEG_INFINITY, delayed: VecDeque::new(), lmin: VecDeque::new() }
            }
            (false, Some(b)) => Until::Bounded { a: lo, b: b as usize, ls: VecDeque::new(), rs: VecDeque::new() },
        }
    }

    /// The until at the step `s` steps before the last, given l and r there.
    fn step(&mut self, s: usize, l: f64, r: f64) -> f64 {
        match self {
            Until::Suffix { lo, recent, beyond } => {
                recent.push_front(r);
                if recent.len() > *lo {
                    let entering = recent.pop_back().expect("longer than lo >= 0");
                    *beyond = beyond.max(entering);
                }
                *beyond
            }
            Until::Window { lo, hi, recent, window } => {
                recent.push_front(r);
                if recent.len() > *lo {
                    // r at lo steps from now joins the window, which ends hi steps on.
                    let entering = recent.pop_back().expect("longer than lo >= 0");
                    while window.front().is_some_and(|&(_, v)| v <= entering) {
                        window.pop_front();
                    }
                    window.push_front((s - *lo, entering));
                }
                while window.back().is_some_and(|&(at, _)| at + *hi < s) {
                    window.pop_back();
                }
                window.back().map_or(f64::NEG_INFINITY, |&(_, v)| v)
            }
            Until::Unbounded { a, u0, delayed, lmin } => {
                *u0 = r.max(l.min(*u0));
                if *a == 0 {
                    return *u0;
                }
                delayed.push_front(*u0);
                if delayed.len() > *a + 1 {
                    delayed.pop_back();
                }
                while lmin.front().is_some_and(|&(_, v)| v >= l) {
                    lmin.pop_front();
                }
                lmin.push_front((s, l));
                while lmin.back().is_some_and(|&(at, _)| at + *a <= s) {
                    lmin.pop_back();
                }
                if delayed.len() == *a + 1 {
                    let least = lmin.back().map_or(f64::INFINITY, |&(_, v)| v);
                    least.min(*delayed.back().expect("a + 1 values"))
                } else {
                    f64::NEG_INFINITY
                }
            }
            Until::Bounded { a, b, ls, rs } => {
                ls.push_front(l);
                rs.push_front(r);
                if ls.len() > *b + 1 {
                    ls.pop_back();
                    rs.pop_back();
                }
                let (mut best, mut run) = (f64::NEG_INFINITY, f64::INFINITY);
                for (j, (&lj, &rj)) in ls.iter().zip(rs.iter()).enumerate() {
                    if j >= *a {
                        best = best.max(rj.min(run));
                    }
                    run = run.min(lj);
                }
                best
            }
        }
    }
}

/// Pushes the nodes of `f`, children first, and returns the index of its root. A
/// shared node is pushed once, where it is first met, and every parent reads it there.
fn flatten(f: &Nnf, nodes: &mut Vec<Node>, memo: &mut Memo<usize>) -> usize {
    let mut sub = |g: &Arc<Nnf>| memo.once(g, |memo, g| flatten(g, nodes, memo));
    let node = match f {
        Nnf::True => Node::Constant(f64::INFINITY),
        Nnf::False => Node::Constant(f64::NEG_INFINITY),
        Nnf::Lit(i, positive) => Node::Literal(*i, *positive),
        Nnf::And(parts) => Node::And(parts.iter().map(sub).collect()),
        Nnf::Or(parts) => Node::Or(parts.iter().map(sub).collect()),
        Nnf::Next(a) | Nnf::WeakNext(a) => Node::Next { child: sub(a), strong: matches!(f, Nnf::Next(_)), later: None },
        Nnf::Until(w, l, r) | Nnf::Release(w, l, r) => {
            let negated = matches!(f, Nnf::Release(..));
            // As `robustness` does: an until from `true` is a window maximum, and so is
            // a release from `false` (the until of its negations).
            let eventually = **l == if negated { Nnf::False } else { Nnf::True };
            let (l, r) = (sub(l), sub(r));
            Node::Until { l, r, negated, until: Until::new(*w, eventually) }
        }
    };
    nodes.push(node);
    nodes.len() - 1
}
