//! Random temporal formulas for property tests, with a direct evaluator of the
//! finite-trace meaning of spec-language.md written from its table, independent of
//! the library's normal form and automata.

use proptest::prelude::*;

#[derive(Clone, Debug)]
pub enum F {
    True,
    False,
    Prop(usize),
    Not(Box<F>),
    And(Box<F>, Box<F>),
    Or(Box<F>, Box<F>),
    Implies(Box<F>, Box<F>),
    Iff(Box<F>, Box<F>),
    X(Box<F>),
    WX(Box<F>),
    XN(u32, Box<F>),
    Ev(u32, Option<u32>, Box<F>),
    Alw(u32, Option<u32>, Box<F>),
    StrongAlw(u32, u32, Box<F>),
    U(u32, Option<u32>, Box<F>, Box<F>),
    R(u32, Option<u32>, Box<F>, Box<F>),
    W(Box<F>, Box<F>),
    M(Box<F>, Box<F>),
}

fn window() -> impl Strategy<Value = (u32, Option<u32>)> {
    prop_oneof![
        Just((0, None)),
        (0u32..3).prop_map(|a| (a, None)),
        (0u32..3, 0u32..4).prop_map(|(a, d)| (a, Some(a + d))),
    ]
}

/// Formulas over `props` propositions, at most about `depth` operators deep.
pub fn formula(props: usize, depth: u32) -> impl Strategy<Value = F> {
    let leaf = prop_oneof![1 => Just(F::True), 1 => Just(F::False), 6 => (0..props).prop_map(F::Prop)];
    leaf.prop_recursive(depth, 24, 2, |inner| {
        let b = |f: F| Box::new(f);
        prop_oneof![
            inner.clone().prop_map(move |f| F::Not(b(f))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| F::And(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| F::Or(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| F::Implies(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| F::Iff(b(x), b(y))),
            inner.clone().prop_map(move |f| F::X(b(f))),
            inner.clone().prop_map(move |f| F::WX(b(f))),
            (0u32..3, inner.clone()).prop_map(move |(n, f)| F::XN(n, b(f))),
            (window(), inner.clone()).prop_map(move |((lo, hi), f)| F::Ev(lo, hi, b(f))),
            (window(), inner.clone()).prop_map(move |((lo, hi), f)| F::Alw(lo, hi, b(f))),
            (0u32..3, 0u32..3, inner.clone()).prop_map(move |(lo, d, f)| F::StrongAlw(lo, lo + d, b(f))),
            (window(), inner.clone(), inner.clone()).prop_map(move |((lo, hi), x, y)| F::U(lo, hi, b(x), b(y))),
            (window(), inner.clone(), inner.clone()).prop_map(move |((lo, hi), x, y)| F::R(lo, hi, b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| F::W(b(x), b(y))),
            (inner.clone(), inner).prop_map(move |(x, y)| F::M(b(x), b(y))),
        ]
    })
}

fn bounds(lo: u32, hi: Option<u32>) -> String {
    match hi {
        Some(h) => format!("[{lo},{h}]"),
        None => format!("[{lo},inf]"),
    }
}

/// Source text, fully parenthesised, with propositions named `names[i]`.
pub fn render(f: &F, names: &[&str]) -> String {
    let r = |g: &F| render(g, names);
    match f {
        F::True => "true".into(),
        F::False => "false".into(),
        F::Prop(i) => names[*i].into(),
        F::Not(a) => format!("!({})", r(a)),
        F::And(a, b) => format!("({}) & ({})", r(a), r(b)),
        F::Or(a, b) => format!("({}) | ({})", r(a), r(b)),
        F::Implies(a, b) => format!("({}) -> ({})", r(a), r(b)),
        F::Iff(a, b) => format!("({}) <-> ({})", r(a), r(b)),
        F::X(a) => format!("X ({})", r(a)),
        F::WX(a) => format!("WX ({})", r(a)),
        F::XN(n, a) => format!("X[{n}] ({})", r(a)),
        F::Ev(lo, hi, a) => format!("F{} ({})", bounds(*lo, *hi), r(a)),
        F::Alw(lo, hi, a) => format!("G{} ({})", bounds(*lo, *hi), r(a)),
        F::StrongAlw(lo, hi, a) => format!("G![{lo},{hi}] ({})", r(a)),
        F::U(lo, hi, a, b) => format!("({}) U{} ({})", r(a), bounds(*lo, *hi), r(b)),
        F::R(lo, hi, a, b) => format!("({}) R{} ({})", r(a), bounds(*lo, *hi), r(b)),
        F::W(a, b) => format!("({}) W ({})", r(a), r(b)),
        F::M(a, b) => format!("({}) M ({})", r(a), r(b)),
    }
}

fn window_steps(t: usize, lo: u32, hi: Option<u32>, n: usize) -> std::ops::Range<usize> {
    let start = t + lo as usize;
    let end = match hi {
        Some(h) => (t + h as usize + 1).min(n),
        None => n,
    };
    start..end.max(start)
}

/// Whether `trace, t |= f` (trace[t][i] is proposition i at step t).
pub fn holds(f: &F, trace: &[Vec<bool>], t: usize) -> bool {
    let n = trace.len();
    let h = |g: &F, s: usize| holds(g, trace, s);
    match f {
        F::True => true,
        F::False => false,
        F::Prop(i) => trace[t][*i],
        F::Not(a) => !h(a, t),
        F::And(a, b) => h(a, t) && h(b, t),
        F::Or(a, b) => h(a, t) || h(b, t),
        F::Implies(a, b) => !h(a, t) || h(b, t),
        F::Iff(a, b) => h(a, t) == h(b, t),
        F::X(a) => t + 1 < n && h(a, t + 1),
        F::WX(a) => t + 1 >= n || h(a, t + 1),
        F::XN(k, a) => t + (*k as usize) < n && h(a, t + *k as usize),
        F::Ev(lo, hi, a) => window_steps(t, *lo, *hi, n).any(|s| h(a, s)),
        F::Alw(lo, hi, a) => window_steps(t, *lo, *hi, n).all(|s| h(a, s)),
        F::StrongAlw(lo, hi, a) => t + (*hi as usize) < n && window_steps(t, *lo, Some(*hi), n).all(|s| h(a, s)),
        F::U(lo, hi, a, b) => window_steps(t, *lo, *hi, n).any(|s| h(b, s) && (t..s).all(|u| h(a, u))),
        F::R(lo, hi, a, b) => !window_steps(t, *lo, *hi, n).any(|s| !h(b, s) && (t..s).all(|u| !h(a, u))),
        F::W(a, b) => {
            window_steps(t, 0, None, n).any(|s| h(b, s) && (t..s).all(|u| h(a, u))) || (t..n).all(|u| h(a, u))
        }
        F::M(a, b) => window_steps(t, 0, None, n).any(|s| h(a, s) && h(b, s) && (t..s).all(|u| h(b, u))),
    }
}

/// Traces of 1..=max_len steps over `props` propositions.
pub fn trace(props: usize, max_len: usize) -> impl Strategy<Value = Vec<Vec<bool>>> {
    prop::collection::vec(prop::collection::vec(any::<bool>(), props), 1..=max_len)
}
