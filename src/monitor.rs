//! STL space robustness (spec-language.md, "Quantitative meaning"), as rtamt computes
//! it in discrete time: rho at every step of a finite trace.
//!
//! It works on the normal form: `!` moves onto literals exactly (rho(!f) = -rho(f)),
//! so a release is computed as the negated until of the negated operands and every
//! derived operator takes the robustness of its definition. `F[a,b]`/`G[a,b]` windows
//! use a monotone deque, O(n) per operator whatever the window; a general bounded
//! until costs O(n (b - a + 1)) plus one prefix scan.

use std::collections::VecDeque;

use crate::logic::{Memo, Nnf, Window};
use std::sync::Arc;

mod stream;
pub use stream::Backward;

/// Robustness of `formula` at every step, given `mu[i][t]`, predicate i at step t,
/// over a trace of `n` steps (n >= 1).
///
/// ```
/// use specc::logic::CheckOptions;
/// use specc::monitor::robustness;
///
/// let program = specc::check_str("state x\nspec reach = F x >= 1\n", &CheckOptions::default())?;
/// let spec = &program.specs[0];
/// let xs = [0.0, 0.5, 1.25];
/// let mu: Vec<Vec<f64>> = spec.predicates.iter().map(|p| xs.iter().map(|&x| p.mu.eval(&[x])).collect()).collect();
/// // F: the best margin over the rest of the trace, at each step.
/// assert_eq!(robustness(&spec.nnf(), &mu, xs.len()), [0.25, 0.25, 0.25]);
/// # Ok::<(), specc::Error>(())
/// ```
pub fn robustness(formula: &Nnf, mu: &[Vec<f64>], n: usize) -> Vec<f64> {
    robustness_in(formula, mu, n, &mut Memo::new())
}

/// `robustness`, each shared node's signal computed once and kept while the walk lasts.
fn robustness_in(formula: &Nnf, mu: &[Vec<f64>], n: usize, memo: &mut Memo<Arc<Vec<f64>>>) -> Vec<f64> {
    let mut rho = |g: &Arc<Nnf>| memo.once(g, |memo, g| Arc::new(robustness_in(g, mu, n, memo)));
    match formula {
        Nnf::True => vec![f64::INFINITY; n],
        Nnf::False => vec![f64::NEG_INFINITY; n],
        Nnf::Lit(i, positive) => mu[*i][..n].iter().map(|&v| if *positive { v } else { -v }).collect(),
        Nnf::And(parts) | Nnf::Or(parts) => {
            let conj = matches!(formula, Nnf::And(_));
            let mut acc = vec![if conj { f64::INFINITY } else { f64::NEG_INFINITY }; n];
            for p in parts {
                let r = rho(p);
                for (a, &b) in acc.iter_mut().zip(r.iter()) {
                    *a = if conj { a.min(b) } else { a.max(b) };
                }
            }
            acc
        }
        Nnf::Next(a) | Nnf::WeakNext(a) => {
            let end = if matches!(formula, Nnf::Next(_)) { f64::NEG_INFINITY } else { f64::INFINITY };
            let r = rho(a);
            (0..n).map(|t| if t + 1 < n { r[t + 1] } else { end }).collect()
        }
        Nnf::Until(w, l, r) => {
            let (lr, rr) = (rho(l), rho(r));
            until(*w, &lr, &rr, **l == Nnf::True)
        }
        Nnf::Release(w, l, r) => {
            let neg = |v: Arc<Vec<f64>>| v.iter().map(|x| -x).collect::<Vec<f64>>();
            let (lr, rr) = (neg(rho(l)), neg(rho(r)));
            let u = until(*w, &lr, &rr, **l == Nnf::False);
            u.into_iter().map(|x| -x).collect()
        }
    }
}

/// rho(l U[w] r) at every step; `eventually` says l is true everywhere (so the until
/// is a window maximum).
fn until(w: Window, l: &[f64], r: &[f64], eventually: bool) -> Vec<f64> {
    let n = r.len();
    if eventually {
        return window_max(w, r);
    }
    match w.hi {
        None => {
            // U0(t) = max(r(t), min(l(t), U0(t + 1))), then the first a steps need l.
            let mut u0 = vec![f64::NEG_INFINITY; n + 1];
            for t in (0..n).rev() {
                u0[t] = r[t].max(l[t].min(u0[t + 1]));
            }
            let a = w.lo as usize;
            if a == 0 {
                u0.truncate(n);
                return u0;
            }
            let lmin = window_min_before(l, a);
            (0..n).map(|t| if t + a < n { lmin[t].min(u0[t + a]) } else { f64::NEG_INFINITY }).collect()
        }
        Some(b) => {
            let (a, b) = (w.lo as usize, b as usize);
            (0..n)
                .map(|t| {
                    let mut best = f64::NEG_INFINITY;
                    let mut run = f64::INFINITY; // min of l over [t, t')
                    for tp in t..n.min(t.saturating_add(b) + 1) {
                        if tp >= t + a {
                            best = best.max(r[tp].min(run));
                        }
                        run = run.min(l[tp]);
                    }
                    best
                })
                .collect()
        }
    }
}

/// min of l over [t, t + a) for every t with t + a <= n (others unused).
fn window_min_before(l: &[f64], a: usize) -> Vec<f64> {
    let neg: Vec<f64> = l.iter().map(|x| -x).collect();
    let w = Window::new(0, Some(a as u32 - 1));
    window_max(w, &neg).into_iter().map(|x| -x).collect()
}

/// max of r over [t + lo, t + hi] inside the trace, -inf when that is empty: a
/// monotone deque over the window, which only ever moves right.
pub fn window_max(w: Window, r: &[f64]) -> Vec<f64> {
    let n = r.len();
    let lo = w.lo as usize;
    let mut out = vec![f64::NEG_INFINITY; n];
    match w.hi {
        None => {
            let mut suffix = f64::NEG_INFINITY;
            let mut sm = vec![f64::NEG_INFINITY; n + 1];
            for t in (0..n).rev() {
                suffix = suffix.max(r[t]);
                sm[t] = suffix;
            }
            for (t, o) in out.iter_mut().enumerate() {
                if t + lo < n {
                    *o = sm[t + lo];
                }
            }
        }
        Some(hi) => {
            let hi = hi as usize;
            let mut deque: VecDeque<usize> = VecDeque::new();
            let mut next = 0usize; // next sample to push
            for (t, o) in out.iter_mut().enumerate() {
                let (start, end) = (t.saturating_add(lo), t.saturating_add(hi).min(n.saturating_sub(1)));
                if start >= n {
                    continue;
                }
                while next <= end {
                    while deque.back().is_some_and(|&j| r[j] <= r[next]) {
                        deque.pop_back();
                    }
                    deque.push_back(next);
                    next += 1;
                }
                while deque.front().is_some_and(|&j| j < start) {
                    deque.pop_front();
                }
                if let Some(&j) = deque.front() {
                    *o = r[j];
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_max_matches_a_scan() {
        let r = [0.3, -1.0, 2.0, 0.5, -0.2, 1.1, 0.0];
        for (lo, hi) in [(0, 0), (0, 2), (1, 3), (2, 10), (6, 6), (7, 9)] {
            let got = window_max(Window::new(lo, Some(hi)), &r);
            for (t, &got) in got.iter().enumerate() {
                let want = (t + lo as usize..=(t + hi as usize).min(r.len() - 1))
                    .map(|i| r[i])
                    .fold(f64::NEG_INFINITY, f64::max);
                let want = if t + lo as usize >= r.len() { f64::NEG_INFINITY } else { want };
                assert_eq!(got, want, "[{lo},{hi}] at {t}");
            }
        }
    }
}
