//! The forward pass of a log-sum-exp semiring (soft-max-plus) in split form: every
//! weight v is kept as e^(v/tau) = m 2^e (`semiring::split_exp`), so the circuit's
//! sums and the recursion's folds are plain sums and products (no exp or log per
//! operation), and a weight far below the best keeps its value and its gradient,
//! which e^(v/tau) as one float would lose to underflow. Weights leave the split
//! form only where the caller reads them: the final weight, and `step`'s vector.
//! The backward pass is the one of every semiring, fed with the softmax weights
//! this pass keeps (`Recursion::backward_lse`, `Circuit::backward_batch`).

use super::circuit::SplitRows;
use super::recursion::{Recursion, Split, SplitMut};
use super::{MatrixOperator, Workspace};
use crate::semiring::{align, normalize, split_exp, split_ln, Semiring};

impl<S: Semiring> MatrixOperator<S> {
    /// `forward` from the circuit on, for (+) a log-sum-exp at temperature `tau`:
    /// the tape's rows are in `ws.batch_slots` and have no NaN.
    pub(super) fn forward_split(&self, tau: f64, q0: &[f64], n: usize, ws: &mut Workspace) {
        let (q, width) = (self.states, self.recursion.width());
        let out = SplitRows {
            mantissas: &mut ws.batch_gates,
            exponents: &mut ws.batch_gate_exponents,
            sum_weights: &mut ws.batch_sum_weights,
        };
        let pass = self.circuit.eval_batch_split(&self.semiring, tau, self.margin, &ws.batch_slots, n, out);
        ws.zero_free = pass.zero_free;
        let g_count = Recursion::guard_width(self.guard_gates.len());
        // Transposed gate by gate, as `forward` does; a plain pass's weights are
        // brought into split form here.
        let (weights, exponents) = (&mut ws.weights[..n * g_count], &mut ws.weight_exponents[..n * g_count]);
        for (k, &g) in self.guard_gates.iter().enumerate() {
            let rows = g.index() * n..(g.index() + 1) * n;
            if pass.plain {
                for (t, &v) in ws.batch_gates[rows].iter().enumerate() {
                    (weights[t * g_count + k], exponents[t * g_count + k]) = normalize(v, 0.0);
                }
            } else {
                let sources = ws.batch_gates[rows.clone()].iter().zip(&ws.batch_gate_exponents[rows]);
                for (t, (&m, &e)) in sources.enumerate() {
                    weights[t * g_count + k] = m;
                    exponents[t * g_count + k] = e;
                }
            }
        }
        let inverse = 1.0 / tau;
        self.recursion.load(q0, &mut ws.forward[..width]);
        for (m, e) in ws.forward[..q].iter_mut().zip(&mut ws.forward_exponents[..q]) {
            (*m, *e) = split_exp(*m * inverse);
        }
        // Steps go plain (`Recursion::advance_plain`: row t at the one exponent
        // `scale`) for as long as they can, then in split form to the end.
        let mut scale = self.plain_first_row(ws);
        let per_step = self.recursion.lse_weights_per_step();
        for t in 0..n {
            let (m_before, m_after) = ws.forward.split_at_mut((t + 1) * width);
            let (e_before, e_after) = ws.forward_exponents.split_at_mut((t + 1) * width);
            let steps = t * g_count..(t + 1) * g_count;
            let a = Split { m: &ws.weights[steps.clone()], e: &ws.weight_exponents[steps] };
            let softmax = &mut ws.softmax[t * per_step..(t + 1) * per_step];
            if let Some(e) = scale {
                let (row, next) = (&mut m_before[t * width..], &mut m_after[..q]);
                let guards = self.guard_gates.len();
                match self.recursion.advance_plain(row, a, guards, next, softmax, &mut ws.lse_scratch) {
                    Some(more) => {
                        scale = Some(e + more);
                        continue;
                    }
                    None => {
                        to_split(&mut row[..q], &mut e_before[t * width..t * width + q], e);
                        scale = None;
                    }
                }
            }
            let row = SplitMut { m: &mut m_before[t * width..], e: &mut e_before[t * width..] };
            let next = SplitMut { m: &mut m_after[..q], e: &mut e_after[..q] };
            self.recursion.advance_split(row, a, next, softmax, &mut ws.lse_scratch);
        }
        if let Some(e) = scale {
            let last = n * width..n * width + q;
            to_split(&mut ws.forward[last.clone()], &mut ws.forward_exponents[last], e);
        }
    }

    /// The first row (split form) at one exponent, in place, if every weight stays
    /// a normal float there: that exponent.
    fn plain_first_row(&self, ws: &mut Workspace) -> Option<f64> {
        let (m, e) = (&mut ws.forward[..self.states], &ws.forward_exponents[..self.states]);
        let scale = e.iter().fold(f64::NEG_INFINITY, |t, &x| t.max(x));
        if m.iter().zip(e).any(|(&m, &x)| m > 0.0 && align(m, x, scale) == 0.0) {
            return None;
        }
        for (m, &x) in m.iter_mut().zip(e) {
            *m = align(*m, x, scale);
        }
        Some(scale)
    }

    /// The weight of ending after `n` steps, from `forward_split`'s last row; with
    /// `seeds`, each accepting state's softmax weight (its derivative) goes into
    /// `ws.final_grads`.
    pub(super) fn split_final_weight(&self, tau: f64, n: usize, ws: &mut Workspace, seeds: bool) -> f64 {
        let last = n * self.recursion.width();
        let (m, e) = (&ws.forward[last..], &ws.forward_exponents[last..]);
        let top = self.accepting_rows.iter().fold(f64::NEG_INFINITY, |t, r| t.max(e[r.index()]));
        let total: f64 = self.accepting_rows.iter().map(|r| align(m[r.index()], e[r.index()], top)).sum();
        if seeds {
            let scale = if total > 0.0 { 1.0 / total } else { 0.0 };
            for (g, r) in ws.final_grads.iter_mut().zip(&self.accepting_rows) {
                *g = align(m[r.index()], e[r.index()], top) * scale;
            }
        }
        let (m, e) = normalize(total, top);
        tau * split_ln(m, e)
    }

    /// The backward pass through the recursion, from the seeds in `ws.grad_next`:
    /// each step's guard adjoints go into a row of guard columns (one write each,
    /// in order), added into the gate rows once at the end.
    pub(super) fn backward_split(&self, n: usize, ws: &mut Workspace) {
        let (q, width) = (self.states, self.recursion.width());
        let g_count = Recursion::guard_width(self.guard_gates.len());
        let per_step = self.recursion.lse_weights_per_step();
        let guard_rows = &mut ws.guard_adjoint[..n * g_count];
        guard_rows.fill(0.0);
        for t in (0..n).rev() {
            let softmax = &ws.softmax[t * per_step..(t + 1) * per_step];
            let (seed, grad_u) = (&mut ws.grad_next[..q], &mut ws.grad_here[..width]);
            self.recursion.backward_lse(softmax, seed, grad_u, &mut guard_rows[t * g_count..(t + 1) * g_count]);
            // grad_here now holds df_t: the next seed; the seed was zeroed as read.
            std::mem::swap(&mut ws.grad_next, &mut ws.grad_here);
        }
        for (k, &g) in self.guard_gates.iter().enumerate() {
            let gate_row = &mut ws.batch_gate_adjoint[g.index() * n..(g.index() + 1) * n];
            for (t, d) in gate_row.iter_mut().enumerate() {
                *d += guard_rows[t * g_count + k];
            }
        }
    }

    /// `step` for a log-sum-exp (+): the one-step forward pass, its row read back as
    /// weights.
    pub(super) fn step_split(&self, tau: f64, q: &[f64], x: &[f64], ws: &mut Workspace, out: &mut [f64]) {
        if self.forward(q, x, 1, ws).is_none() {
            // No letter at x (CompiledSpec::undefined_value says which predicate).
            out.fill(f64::NAN);
            return;
        }
        // The row read back as weights in place (the pass is over), then by state.
        let next = self.recursion.width()..self.recursion.width() + self.states;
        for (m, &e) in ws.forward[next.clone()].iter_mut().zip(&ws.forward_exponents[next.clone()]) {
            *m = tau * split_ln(*m, e);
        }
        self.recursion.unload(&ws.forward[next], out);
    }
}

/// A plain row at exponent `scale` brought back to split form, in place.
fn to_split(mantissas: &mut [f64], exponents: &mut [f64], scale: f64) {
    for (m, e) in mantissas.iter_mut().zip(exponents) {
        (*m, *e) = normalize(*m, scale);
    }
}
