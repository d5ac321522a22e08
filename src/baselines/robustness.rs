//! STL robustness at t = 0 as a differentiable circuit, for the STL-gradient baseline
//! (what STLCG computes): the monitor's recursion unrolled over a trace of fixed
//! length into max/min nodes over predicate values, evaluated forward and
//! differentiated in reverse.
//!
//! The circuit follows `monitor::robustness` operator by operator, so its exact value
//! is the monitor's rho(0) (a property test checks it on random formulas). Only the
//! nodes that t = 0 depends on are kept. With `Smoothing::LogSumExp(tau)` every max
//! becomes tau ln sum exp(x / tau) and every min its mirror, which is smooth and
//! over-approximates max by at most tau ln k; the exact circuit takes the subgradient
//! that sends each seed to the first maximising (minimising) operand.

use crate::logic::{Memo, Nnf, Window};
use std::sync::Arc;

/// How max and min are taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Smoothing {
    /// Exact max and min (rtamt's robustness), with a subgradient.
    Exact,
    /// `tau log sum exp(x / tau)` for max (and its dual for min) at temperature tau.
    LogSumExp(f64),
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Node {
    /// +-mu_pred(t).
    Leaf {
        pred: u32,
        t: u32,
        positive: bool,
    },
    Const(f64),
    /// Max or min of `children[start..start + len]`.
    Max {
        start: u32,
        len: u32,
    },
    Min {
        start: u32,
        len: u32,
    },
}

/// An operand's nodes at every step, shared by the parents that read them.
type Row = Result<Arc<Vec<u32>>, CircuitTooLarge>;

/// Why a circuit was not built.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CircuitTooLarge {
    /// Nodes built when the limit was passed.
    pub nodes: usize,
    /// The limit asked for.
    pub limit: usize,
}

impl std::fmt::Display for CircuitTooLarge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the robustness circuit passed {} nodes (limit {}); use a shorter trace", self.nodes, self.limit)
    }
}

impl std::error::Error for CircuitTooLarge {}

/// One node of a circuit, for encoders that read its structure (the MILP).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CircuitNode<'c> {
    /// +-mu_pred(t): `mu` of predicate `pred` at sample `t`, negated unless `positive`.
    #[allow(missing_docs)]
    Leaf { pred: usize, t: usize, positive: bool },
    /// A constant (+-inf for `true`/`false` and windows past the trace).
    Const(f64),
    /// Max of the listed earlier nodes.
    Max(&'c [u32]),
    /// Min of the listed earlier nodes.
    Min(&'c [u32]),
}

/// rho(formula, trace, 0) over traces of `steps` samples of `preds` predicates.
#[derive(Clone, Debug)]
pub struct RobustnessCircuit {
    nodes: Vec<Node>,
    children: Vec<u32>,
    root: u32,
    preds: usize,
    steps: usize,
}

/// Scratch for evaluating and differentiating one circuit.
#[derive(Clone, Debug, Default)]
pub struct CircuitScratch {
    values: Vec<f64>,
    adjoint: Vec<f64>,
}

impl RobustnessCircuit {
    /// Unrolls `formula` over `steps` >= 1 samples; gives up past `max_nodes`.
    pub fn new(
        formula: &Nnf,
        preds: usize,
        steps: usize,
        max_nodes: usize,
    ) -> Result<RobustnessCircuit, CircuitTooLarge> {
        let mut b = Builder {
            nodes: vec![Node::Const(f64::NEG_INFINITY), Node::Const(f64::INFINITY)],
            children: Vec::new(),
            max_nodes,
        };
        let row = b.row(formula, steps.max(1), &mut Memo::new())?;
        Ok(b.finish(row[0], preds, steps.max(1)))
    }

    /// Samples of the trace it reads.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Nodes in the circuit.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether it has no node (never: the constants are always there).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Edges from nodes to their operands: the cost of one pass.
    pub fn edges(&self) -> usize {
        self.children.len()
    }

    /// Node `i`; operands come before the nodes that use them.
    pub fn node(&self, i: usize) -> CircuitNode<'_> {
        match self.nodes[i] {
            Node::Leaf { pred, t, positive } => CircuitNode::Leaf { pred: pred as usize, t: t as usize, positive },
            Node::Const(c) => CircuitNode::Const(c),
            Node::Max { start, len } => CircuitNode::Max(self.operands(start, len)),
            Node::Min { start, len } => CircuitNode::Min(self.operands(start, len)),
        }
    }

    /// The node of rho(0).
    pub fn root(&self) -> usize {
        self.root as usize
    }

    /// rho(0) given `mu[pred * steps + t]`.
    #[track_caller]
    pub fn eval(&self, smoothing: Smoothing, mu: &[f64], scratch: &mut CircuitScratch) -> f64 {
        assert!(
            mu.len() >= self.preds * self.steps,
            "robustness circuit: mu has {} values, needs {}",
            mu.len(),
            self.preds * self.steps
        );
        scratch.values.resize(self.nodes.len(), 0.0);
        for i in 0..self.nodes.len() {
            let v = match self.nodes[i] {
                Node::Leaf { pred, t, positive } => {
                    let m = mu[pred as usize * self.steps + t as usize];
                    if positive {
                        m
                    } else {
                        -m
                    }
                }
                Node::Const(c) => c,
                Node::Max { start, len } => fold(smoothing, true, self.operands(start, len), &scratch.values),
                Node::Min { start, len } => fold(smoothing, false, self.operands(start, len), &scratch.values),
            };
            scratch.values[i] = v;
        }
        scratch.values[self.root as usize]
    }

    /// rho(0) as `eval`, with d rho / d mu added into `d_mu` (same layout as `mu`).
    pub fn eval_gradient(
        &self,
        smoothing: Smoothing,
        mu: &[f64],
        scratch: &mut CircuitScratch,
        d_mu: &mut [f64],
    ) -> f64 {
        let rho = self.eval(smoothing, mu, scratch);
        scratch.adjoint.clear();
        scratch.adjoint.resize(self.nodes.len(), 0.0);
        scratch.adjoint[self.root as usize] = 1.0;
        let values = &scratch.values;
        for i in (0..self.nodes.len()).rev() {
            let g = scratch.adjoint[i];
            if g == 0.0 {
                continue;
            }
            match self.nodes[i] {
                Node::Leaf { pred, t, positive } => {
                    d_mu[pred as usize * self.steps + t as usize] += if positive { g } else { -g };
                }
                Node::Const(_) => {}
                Node::Max { start, len } | Node::Min { start, len } => {
                    let ops = self.operands(start, len);
                    let is_max = matches!(self.nodes[i], Node::Max { .. });
                    spread(smoothing, is_max, ops, values, values[i], g, &mut scratch.adjoint);
                }
            }
        }
        rho
    }

    fn operands(&self, start: u32, len: u32) -> &[u32] {
        &self.children[start as usize..(start + len) as usize]
    }
}

/// max (or min) of the operands' values, exact or log-sum-exp.
fn fold(smoothing: Smoothing, is_max: bool, ops: &[u32], values: &[f64]) -> f64 {
    let sign = if is_max { 1.0 } else { -1.0 };
    let best = ops.iter().map(|&c| sign * values[c as usize]).fold(f64::NEG_INFINITY, f64::max);
    match smoothing {
        Smoothing::Exact => sign * best,
        Smoothing::LogSumExp(_) if !best.is_finite() => sign * best,
        Smoothing::LogSumExp(tau) => {
            let sum: f64 = ops.iter().map(|&c| ((sign * values[c as usize] - best) / tau).exp()).sum();
            sign * (best + tau * sum.ln())
        }
    }
}

/// Sends the seed `g` of a max (min) node with value `me` to its operands.
fn spread(smoothing: Smoothing, is_max: bool, ops: &[u32], values: &[f64], me: f64, g: f64, adjoint: &mut [f64]) {
    let sign = if is_max { 1.0 } else { -1.0 };
    match smoothing {
        Smoothing::LogSumExp(tau) if me.is_finite() => {
            // d/dx_i of tau ln sum exp(x / tau) is the softmax weight of x_i.
            for &c in ops {
                adjoint[c as usize] += g * ((sign * (values[c as usize] - me)) / tau).exp();
            }
        }
        _ => {
            let first = ops.iter().copied().find(|&c| values[c as usize] == me);
            if let Some(c) = first {
                adjoint[c as usize] += g;
            }
        }
    }
}

struct Builder {
    nodes: Vec<Node>,
    children: Vec<u32>,
    max_nodes: usize,
}

const BOTTOM: u32 = 0; // -inf
const TOP: u32 = 1; // +inf

/// The lattice an until works in: an until joins with max and meets with min; a
/// release is the same recursion with the two swapped (rho(l R r) = -rho(!l U !r)).
#[derive(Clone, Copy)]
struct Lattice {
    dual: bool,
}

impl Lattice {
    fn bottom(self) -> u32 {
        if self.dual {
            TOP
        } else {
            BOTTOM
        }
    }
}

impl Builder {
    fn push(&mut self, node: Node) -> Result<u32, CircuitTooLarge> {
        if self.nodes.len() >= self.max_nodes {
            return Err(CircuitTooLarge { nodes: self.nodes.len(), limit: self.max_nodes });
        }
        self.nodes.push(node);
        Ok(self.nodes.len() as u32 - 1)
    }

    /// max (`is_max`) or min of the operands, with the constants folded away.
    fn extremum(&mut self, is_max: bool, ops: &[u32]) -> Result<u32, CircuitTooLarge> {
        let (identity, absorbing) = if is_max { (BOTTOM, TOP) } else { (TOP, BOTTOM) };
        if ops.contains(&absorbing) {
            return Ok(absorbing);
        }
        let start = self.children.len();
        self.children.extend(ops.iter().copied().filter(|&c| c != identity));
        let len = self.children.len() - start;
        match len {
            0 => Ok(identity),
            1 => Ok(self.children.pop().expect("one operand was just pushed")),
            _ => {
                let (start, len) = (start as u32, len as u32);
                self.push(if is_max { Node::Max { start, len } } else { Node::Min { start, len } })
            }
        }
    }

    fn join(&mut self, l: Lattice, ops: &[u32]) -> Result<u32, CircuitTooLarge> {
        self.extremum(!l.dual, ops)
    }

    fn meet(&mut self, l: Lattice, ops: &[u32]) -> Result<u32, CircuitTooLarge> {
        self.extremum(l.dual, ops)
    }

    /// `row` of an operand, once per shared node: a node's row is its nodes, and
    /// every parent reads them.
    fn operand(&mut self, g: &Arc<Nnf>, n: usize, memo: &mut Memo<Row>) -> Row {
        memo.once(g, |memo, g| self.row(g, n, memo).map(Arc::new))
    }

    /// The node of rho(f, t) for every t < n.
    fn row(&mut self, f: &Nnf, n: usize, memo: &mut Memo<Row>) -> Result<Vec<u32>, CircuitTooLarge> {
        Ok(match f {
            Nnf::True => vec![TOP; n],
            Nnf::False => vec![BOTTOM; n],
            Nnf::Lit(i, positive) => (0..n)
                .map(|t| self.push(Node::Leaf { pred: *i as u32, t: t as u32, positive: *positive }))
                .collect::<Result<_, _>>()?,
            Nnf::And(parts) | Nnf::Or(parts) => {
                let rows = parts.iter().map(|p| self.operand(p, n, memo)).collect::<Result<Vec<_>, _>>()?;
                let is_max = matches!(f, Nnf::Or(_));
                let mut ops = Vec::with_capacity(rows.len());
                let mut out = Vec::with_capacity(n);
                for t in 0..n {
                    ops.clear();
                    ops.extend(rows.iter().map(|r| r[t]));
                    out.push(self.extremum(is_max, &ops)?);
                }
                out
            }
            Nnf::Next(a) | Nnf::WeakNext(a) => {
                let end = if matches!(f, Nnf::Next(_)) { BOTTOM } else { TOP };
                let r = self.operand(a, n, memo)?;
                (0..n).map(|t| if t + 1 < n { r[t + 1] } else { end }).collect()
            }
            Nnf::Until(w, l, r) => {
                let (lr, rr) = (self.operand(l, n, memo)?, self.operand(r, n, memo)?);
                self.until(Lattice { dual: false }, *w, &lr, &rr, **l == Nnf::True)?
            }
            Nnf::Release(w, l, r) => {
                let (lr, rr) = (self.operand(l, n, memo)?, self.operand(r, n, memo)?);
                self.until(Lattice { dual: true }, *w, &lr, &rr, **l == Nnf::False)?
            }
        })
    }

    /// `monitor::until` in the lattice `lat`; `window` says l holds everywhere.
    fn until(
        &mut self,
        lat: Lattice,
        w: Window,
        l: &[u32],
        r: &[u32],
        window: bool,
    ) -> Result<Vec<u32>, CircuitTooLarge> {
        let n = r.len();
        let lo = w.lo as usize;
        let mut out = vec![lat.bottom(); n];
        if window {
            match w.hi {
                // The unbounded window as a suffix recursion: O(n) in all.
                None => {
                    let mut suffix = lat.bottom();
                    let mut sm = vec![lat.bottom(); n];
                    for t in (0..n).rev() {
                        suffix = self.join(lat, &[r[t], suffix])?;
                        sm[t] = suffix;
                    }
                    for (t, o) in out.iter_mut().enumerate() {
                        if t + lo < n {
                            *o = sm[t + lo];
                        }
                    }
                }
                Some(hi) => {
                    for (t, o) in out.iter_mut().enumerate() {
                        let (start, end) =
                            (t.saturating_add(lo), t.saturating_add(hi as usize).min(n.saturating_sub(1)));
                        if start < n {
                            *o = self.join(lat, &r[start..=end])?;
                        }
                    }
                }
            }
            return Ok(out);
        }
        match w.hi {
            None => {
                // U0(t) = join(r(t), meet(l(t), U0(t + 1))), then the first lo steps need l.
                let mut u0 = vec![lat.bottom(); n + 1];
                for t in (0..n).rev() {
                    let held = self.meet(lat, &[l[t], u0[t + 1]])?;
                    u0[t] = self.join(lat, &[r[t], held])?;
                }
                for (t, o) in out.iter_mut().enumerate() {
                    if t + lo < n {
                        let mut ops = l[t..t + lo].to_vec();
                        ops.push(u0[t + lo]);
                        *o = self.meet(lat, &ops)?;
                    }
                }
            }
            Some(hi) => {
                let mut terms = Vec::new();
                for (t, o) in out.iter_mut().enumerate() {
                    terms.clear();
                    // run = meet of l over [t, t'), built up one step at a time.
                    let mut run = if lat.dual { BOTTOM } else { TOP };
                    for tp in t..n.min(t.saturating_add(hi as usize) + 1) {
                        if tp >= t + lo {
                            terms.push(self.meet(lat, &[r[tp], run])?);
                        }
                        run = self.meet(lat, &[run, l[tp]])?;
                    }
                    *o = self.join(lat, &terms)?;
                }
            }
        }
        Ok(out)
    }

    /// Keeps the nodes that `root` depends on, in the same (topological) order.
    fn finish(self, root: u32, preds: usize, steps: usize) -> RobustnessCircuit {
        let mut live = vec![false; self.nodes.len()];
        live[root as usize] = true;
        for i in (0..self.nodes.len()).rev() {
            if !live[i] {
                continue;
            }
            if let Node::Max { start, len } | Node::Min { start, len } = self.nodes[i] {
                for &c in &self.children[start as usize..(start + len) as usize] {
                    live[c as usize] = true;
                }
            }
        }
        let mut index = vec![u32::MAX; self.nodes.len()];
        let (mut nodes, mut children) = (Vec::new(), Vec::new());
        for (i, node) in self.nodes.iter().enumerate() {
            if !live[i] {
                continue;
            }
            let kept = match *node {
                Node::Max { start, len } | Node::Min { start, len } => {
                    let new_start = children.len() as u32;
                    children.extend(
                        self.children[start as usize..(start + len) as usize].iter().map(|&c| index[c as usize]),
                    );
                    if matches!(node, Node::Max { .. }) {
                        Node::Max { start: new_start, len }
                    } else {
                        Node::Min { start: new_start, len }
                    }
                }
                other => other,
            };
            index[i] = nodes.len() as u32;
            nodes.push(kept);
        }
        RobustnessCircuit { nodes, children, root: index[root as usize], preds, steps }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::monitor::robustness;

    fn mu_rows(rows: &[Vec<f64>]) -> Vec<f64> {
        rows.iter().flatten().copied().collect()
    }

    #[test]
    fn windows_and_untils_match_the_monitor() {
        let a = Arc::new(Nnf::Lit(0, true));
        let b = Arc::new(Nnf::Lit(1, false));
        let formulas = [
            Nnf::Until(Window::new(0, Some(3)), Arc::new(Nnf::True), a.clone()),
            Nnf::Release(Window::new(1, Some(4)), Arc::new(Nnf::False), a.clone()),
            Nnf::Until(Window::new(2, None), b.clone(), a.clone()),
            Nnf::Until(Window::new(1, Some(3)), b.clone(), a.clone()),
            Nnf::Release(Window::new(0, None), b.clone(), a.clone()),
            Nnf::Release(Window::new(2, Some(5)), a.clone(), b.clone()),
            Nnf::And(vec![Arc::new(Nnf::Next(a.clone())), Arc::new(Nnf::WeakNext(b.clone()))]),
        ];
        let rows = vec![
            (0..9).map(|t| ((t * 7 % 5) as f64 - 2.0) * 0.3).collect::<Vec<f64>>(),
            (0..9).map(|t| ((t * 3 % 4) as f64 - 1.5) * 0.2).collect::<Vec<f64>>(),
        ];
        for f in &formulas {
            for n in 1..=9 {
                let want = robustness(f, &rows, n)[0];
                let short: Vec<Vec<f64>> = rows.iter().map(|r| r[..n].to_vec()).collect();
                let c = RobustnessCircuit::new(f, 2, n, 1 << 20).unwrap();
                let got = c.eval(Smoothing::Exact, &mu_rows(&short), &mut CircuitScratch::default());
                assert_eq!(got, want, "{f:?} over {n} steps");
            }
        }
    }

    #[test]
    fn the_exact_gradient_picks_the_binding_sample_and_lse_spreads_it() {
        // G[0,3] p0 at t = 0 binds at the minimum sample.
        let f = Nnf::Release(Window::new(0, Some(3)), Arc::new(Nnf::False), Arc::new(Nnf::Lit(0, true)));
        let mu = vec![0.5, 0.2, 0.9, 0.4];
        let c = RobustnessCircuit::new(&f, 1, 4, 100).unwrap();
        let mut d = vec![0.0; 4];
        let rho = c.eval_gradient(Smoothing::Exact, &mu, &mut CircuitScratch::default(), &mut d);
        assert_eq!((rho, d.clone()), (0.2, vec![0.0, 1.0, 0.0, 0.0]));
        d.fill(0.0);
        let soft = c.eval_gradient(Smoothing::LogSumExp(0.1), &mu, &mut CircuitScratch::default(), &mut d);
        assert!(soft < 0.2 && soft > 0.2 - 0.1 * 4f64.ln(), "{soft}");
        assert!((d.iter().sum::<f64>() - 1.0).abs() < 1e-12 && d[1] > d[3] && d[3] > d[0]);
    }

    #[test]
    fn only_what_time_zero_needs_is_kept_and_size_is_bounded() {
        let f = Nnf::And(vec![
            Arc::new(Nnf::Lit(0, true)),
            Arc::new(Nnf::Until(Window::new(0, None), Arc::new(Nnf::True), Arc::new(Nnf::Lit(1, true)))),
        ]);
        let c = RobustnessCircuit::new(&f, 2, 100, 1 << 20).unwrap();
        // p0 once, p1 at every step, the suffix chain, the conjunction.
        assert!(c.len() <= 1 + 100 + 100 + 1, "{}", c.len());
        let err = RobustnessCircuit::new(&f, 2, 100_000, 1000).unwrap_err();
        assert_eq!(err.limit, 1000);
    }
}
