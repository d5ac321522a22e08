//! Many trajectories of one length at once. For max-plus and max-min (and, for the
//! weight alone, every semiring but soft-max-plus) the trajectories go through in
//! groups of `LANES`: the tape and the guard circuit run over the group's steps end to
//! end (they are per-step, so the group is one longer trace to them), and the
//! recursion steps all lanes together, each row entry a vector of one value per
//! trajectory (`Recursion::advance_lanes`). Each trajectory's backward pass then walks
//! its own lane, as `weight_gradient` walks its one row. The operations and their
//! order per lane are the single-trajectory ones: the weights and gradients equal
//! `weight` and `weight_gradient` to the bit. Soft-max-plus loops over the trajectories
//! (its own step already vectorises over a step's terms).

use super::index::GateId;
use super::recursion::{backprop_fold, LaneView, Lanes, Recursion, LANES};
use super::{grow, has_nan, MatrixOperator, Workspace};
use crate::logic::BatchAdjoint;
use crate::semiring::Semiring;

/// Trajectories `weight_batch` and `weight_gradient_batch` step together.
pub const BATCH_LANES: usize = LANES;

/// Reusable scratch for the batch forms; see `MatrixOperator::batch_workspace`.
#[derive(Clone, Debug, Default)]
pub struct BatchWorkspace {
    slots: Vec<f64>,
    gates: Vec<f64>,
    weights: Vec<Lanes>,
    forward: Vec<Lanes>,
    tape_adjoint: BatchAdjoint,
    grad_next: Vec<f64>,
    grad_here: Vec<f64>,
    active: Vec<super::index::Row>,
    reached: Vec<super::index::Row>,
    final_terms: Vec<f64>,
    final_prefix: Vec<f64>,
    final_grads: Vec<f64>,
    /// For the semirings that go one trajectory at a time.
    single: Workspace,
}

impl<S: Semiring> MatrixOperator<S> {
    /// A workspace for the batch forms, empty until first used.
    pub fn batch_workspace(&self) -> BatchWorkspace {
        BatchWorkspace::default()
    }

    /// Whether the batch forms step trajectories in lanes (else one at a time).
    fn in_lanes(&self, gradient: bool) -> bool {
        let s = &self.semiring;
        s.log_sum_exp_temperature().is_none() && (!gradient || s.is_selective())
    }

    /// `weights[b]` = `weight(q0, trajectory b)` for the trajectories in `xs`, each
    /// `steps` rows of `dim`, one after another; NaN for a trajectory where a
    /// predicate is NaN, as `weight`.
    #[track_caller]
    pub fn weight_batch(&self, q0: &[f64], xs: &[f64], steps: usize, ws: &mut BatchWorkspace, weights: &mut [f64]) {
        let len = steps * self.dim;
        assert!(
            q0.len() == self.states && len > 0 && xs.len() == weights.len() * len,
            "weight_batch: dimensions do not match the operator"
        );
        if !self.in_lanes(false) {
            for (w, x) in weights.iter_mut().zip(xs.chunks(len)) {
                *w = self.weight(q0, x, &mut ws.single);
            }
            return;
        }
        for (out, x) in weights.chunks_mut(LANES).zip(xs.chunks(LANES * len)) {
            let defined = self.lanes_forward(q0, x, out.len(), steps, ws);
            let last = &ws.forward[steps * self.recursion.width()..];
            for (l, w) in out.iter_mut().enumerate() {
                *w = if defined[l] { self.lane_final_weight(last, l) } else { f64::NAN };
            }
        }
    }

    /// `weight_batch` with each trajectory's dw/dx added into its part of `grad`
    /// (the layout of `xs`), as `weight_gradient` adds it.
    #[track_caller]
    pub fn weight_gradient_batch(
        &self,
        q0: &[f64],
        xs: &[f64],
        steps: usize,
        ws: &mut BatchWorkspace,
        weights: &mut [f64],
        grad: &mut [f64],
    ) {
        let len = steps * self.dim;
        assert!(
            q0.len() == self.states && len > 0 && xs.len() == weights.len() * len && grad.len() == xs.len(),
            "weight_gradient_batch: dimensions do not match the operator"
        );
        if !self.in_lanes(true) {
            for ((w, x), g) in weights.iter_mut().zip(xs.chunks(len)).zip(grad.chunks_mut(len)) {
                *w = self.weight_gradient(q0, x, &mut ws.single, g);
            }
            return;
        }
        for ((out, x), g) in weights.chunks_mut(LANES).zip(xs.chunks(LANES * len)).zip(grad.chunks_mut(LANES * len)) {
            let count = out.len();
            let defined = self.lanes_forward(q0, x, count, steps, ws);
            ws.tape_adjoint.prepare(&self.tape, count * steps);
            for (l, w) in out.iter_mut().enumerate() {
                *w = if defined[l] { self.lane_backward(l, count, steps, ws) } else { f64::NAN };
            }
            self.tape.backward_batch(&ws.slots, count * steps, &mut ws.tape_adjoint, g);
        }
    }

    /// The forward pass of `count` <= LANES trajectories (`xs`, `steps` rows each):
    /// rows u_0..u_steps of lanes in `ws.forward`. Says which lanes have a weight (no
    /// predicate NaN); lanes past `count` carry 0~.
    fn lanes_forward(
        &self,
        q0: &[f64],
        xs: &[f64],
        count: usize,
        steps: usize,
        ws: &mut BatchWorkspace,
    ) -> [bool; LANES] {
        let s = &self.semiring;
        let m = count * steps;
        let width = self.recursion.width();
        let g_count = Recursion::guard_width(self.guard_gates.len());
        grow(&mut ws.slots, m * self.tape.slots());
        grow(&mut ws.gates, m * self.circuit.gates.len());
        for (v, n) in [(&mut ws.weights, steps * g_count), (&mut ws.forward, (steps + 1) * width)] {
            if v.len() < n {
                v.resize(n, [0.0; LANES]);
            }
        }
        self.tape.eval_batch(xs, m, &mut ws.slots);
        let mut defined = [false; LANES];
        for (l, d) in defined.iter_mut().enumerate().take(count) {
            let rows =
                (0..self.tape.outputs()).map(|k| &self.tape.output_row(&ws.slots, m, k)[l * steps..(l + 1) * steps]);
            *d = !rows.into_iter().any(has_nan);
        }
        self.circuit.eval_batch(s, self.margin, &ws.slots, m, &mut ws.gates);
        let weights = &mut ws.weights[..steps * g_count];
        weights.fill([s.zero(); LANES]);
        for (k, &g) in self.guard_gates.iter().enumerate() {
            let source = &ws.gates[g.index() * m..(g.index() + 1) * m];
            for (l, lane) in source.chunks(steps).enumerate() {
                for (t, &v) in lane.iter().enumerate() {
                    weights[t * g_count + k][l] = v;
                }
            }
        }
        self.recursion.load_as(q0, &mut ws.forward[..width], |v| [v; LANES]);
        for t in 0..steps {
            let (before, after) = ws.forward.split_at_mut((t + 1) * width);
            let a = &ws.weights[t * g_count..(t + 1) * g_count];
            self.recursion.advance_lanes(s, &mut before[t * width..], a, &mut after[..self.states]);
        }
        defined
    }

    /// `row_final_weight` of lane `l` of a row of lanes.
    fn lane_final_weight(&self, row: &[Lanes], l: usize) -> f64 {
        let s = &self.semiring;
        self.accepting_rows.iter().fold(s.zero(), |acc, &i| s.add(acc, row[i.index()][l]))
    }

    /// `weight_gradient`'s backward pass for lane `l` of the group `lanes_forward`
    /// left in `ws` (a selective semiring): seeds the tape's adjoint and returns the
    /// lane's weight.
    fn lane_backward(&self, l: usize, count: usize, steps: usize, ws: &mut BatchWorkspace) -> f64 {
        let s = &self.semiring;
        let (q, width) = (self.states, self.recursion.width());
        let g_count = Recursion::guard_width(self.guard_gates.len());
        let m = count * steps;
        grow(&mut ws.grad_next, width);
        grow(&mut ws.grad_here, width);
        let acc = self.accepting.len();
        for v in [&mut ws.final_terms, &mut ws.final_prefix, &mut ws.final_grads] {
            grow(v, acc);
        }
        let last = &ws.forward[steps * width..(steps + 1) * width];
        for (i, &j) in self.accepting_rows.iter().enumerate() {
            ws.final_terms[i] = last[j.index()][l];
        }
        let w = self.lane_final_weight(last, l);
        backprop_fold(s, &ws.final_terms[..acc], &mut ws.final_prefix[..acc], &mut ws.final_grads[..acc], 1.0);
        ws.grad_next[..width].fill(0.0);
        for (i, &j) in self.accepting_rows.iter().enumerate() {
            ws.grad_next[j.index()] += ws.final_grads[i];
        }
        ws.grad_here[..width].fill(0.0);
        ws.active.clear();
        ws.active.extend(self.accepting_rows.iter().copied().filter(|&j| ws.grad_next[j.index()] != 0.0));
        for t in (0..steps).rev() {
            let row = LaneView { values: &ws.forward[t * width..(t + 1) * width], lane: l };
            let a = LaneView { values: &ws.weights[t * g_count..(t + 1) * g_count], lane: l };
            let (slots, gates, tape_adjoint) = (&ws.slots, &ws.gates, &mut ws.tape_adjoint);
            let step = l * steps + t;
            let on_guard = |gate: GateId, seed: f64| {
                self.circuit.backward_sparse(s, self.margin, slots, m, step, gates, gate, seed, tape_adjoint);
            };
            let (seed, grad_u) = (&mut ws.grad_next[..q], &mut ws.grad_here[..width]);
            ws.reached.clear();
            self.recursion.backward_selective(s, row, a, seed, &ws.active, grad_u, &mut ws.reached, on_guard);
            std::mem::swap(&mut ws.active, &mut ws.reached);
            std::mem::swap(&mut ws.grad_next, &mut ws.grad_here);
        }
        w
    }
}
