//! The automaton matrix operator (semantics.md section 3): a compiled spec as a
//! differentiable objective.
//!
//! `MatrixOperator` holds the predicates as one `Tape`, the guard weights as one shared
//! `Circuit`, and only the transitions that exist, grouped by target (a 98-state
//! automaton has a few hundred entries, not 9 604). `weight` computes
//! w = q^T A(x_0) ... A(x_{n-1}) beta; `weight_gradient` adds dw/dx_t for every t by
//! reverse-mode differentiation of exactly that computation (the forward-backward
//! recursion), generic over the semiring; `step` is the one-step memoisation
//! q' = q^T A(x) that MPC keeps. All scratch lives in a `Workspace` that grows to the
//! longest trace seen and is then reused: the per-iteration loop never allocates.

mod batch;
mod circuit;
pub mod dense;
mod index;
mod named;
mod recursion;
mod split;
mod verdict;

use crate::automaton::{CompiledSpec, Cube, StateId};
use crate::logic::{BatchAdjoint, Tape};
use crate::semiring::Semiring;
pub use batch::{BatchWorkspace, BATCH_LANES};
use circuit::{Circuit, SoftAdjoint};
use index::{GateId, GuardColumn, Row, Slot, SlotLiteral};
pub use named::NamedOperator;
use recursion::{backprop_fold, Incoming, LseScratch, Recursion, StepScratch};
pub use verdict::FactoredRun;

/// A compiled spec's weight under a semiring and a margin.
#[derive(Clone, Debug)]
pub struct MatrixOperator<S: Semiring> {
    semiring: S,
    margin: f64,
    tape: Tape,
    circuit: Circuit,
    dim: usize,
    states: usize,
    accepting: Vec<StateId>,
    /// The accepting states' places in the recursion's rows (see `Recursion::position`).
    accepting_rows: Vec<Row>,
    transitions: usize,
    recursion: Recursion,
    /// The distinct gates that weigh transitions: the recursion reads one small row of
    /// their values per step.
    guard_gates: Vec<GateId>,
}

/// Reusable scratch for one operator; see `MatrixOperator::workspace`.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    slots: Vec<f64>,
    mu: Vec<f64>,
    gate_values: Vec<f64>,
    /// Rows u_0..u_n of the recursion (f_t, then its source-set sums), (n + 1) x width.
    forward: Vec<f64>,
    /// Whole-trajectory rows (one row of n values per tape slot, gate, predicate).
    batch_slots: Vec<f64>,
    tape_adjoint: BatchAdjoint,
    batch_gates: Vec<f64>,
    batch_gate_adjoint: Vec<f64>,
    /// Log-sum-exp semirings only, whose weights are kept in split form (mantissas
    /// where the others keep weights, `split`): the gates' exponents, each sum gate's
    /// first softmax weight per step (`Circuit::eval_batch_split`), and the
    /// exponents of `weights` and `forward`.
    batch_gate_exponents: Vec<f64>,
    batch_sum_weights: Vec<f64>,
    weight_exponents: Vec<f64>,
    forward_exponents: Vec<f64>,
    /// The guards' adjoints per step (n x guard columns), gathered by the backward
    /// pass and added into the gate rows at its end.
    guard_adjoint: Vec<f64>,
    /// Whether the last split circuit pass had no 0~ weight (`SplitPass`).
    zero_free: bool,
    /// Guard weights per step, n x |guard gates|: the recursion reads one row a step.
    weights: Vec<f64>,
    grad_next: Vec<f64>,
    grad_here: Vec<f64>,
    step_scratch: StepScratch,
    /// Log-sum-exp semirings only: each step's softmax weights, and scratch.
    softmax: Vec<f64>,
    lse_scratch: LseScratch,
    /// States (by row place) holding a seed in the selective backward pass, this
    /// step and the next.
    active: Vec<Row>,
    reached: Vec<Row>,
    final_terms: Vec<f64>,
    final_prefix: Vec<f64>,
    final_grads: Vec<f64>,
}

impl<S: Semiring> MatrixOperator<S> {
    /// The operator of a compiled spec. `margin` is m >= 0 of semantics.md section 2.
    ///
    /// ```
    /// use specc::automaton::CompileOptions;
    /// use specc::logic::CheckOptions;
    /// use specc::operator::MatrixOperator;
    /// use specc::semiring::MaxPlus;
    ///
    /// let source = "state x\nspec reach = F x >= 1\n";
    /// let spec = specc::compile_str(source, &CheckOptions::default(), &CompileOptions::default())?.remove(0);
    /// let op = MatrixOperator::new(&spec, MaxPlus, 0.0);
    /// let mut ws = op.workspace();
    /// let xs = [0.0, 0.5, 0.8];
    /// let mut grad = [0.0; 3];
    /// // Max-plus: the best run's summed violation, here 1 - 0.8 at the last step.
    /// let w = op.weight_gradient(&op.initial_weights(), &xs, &mut ws, &mut grad);
    /// assert!((w + 0.2).abs() < 1e-12);
    /// assert_eq!(grad, [0.0, 0.0, 1.0]);
    /// # Ok::<(), specc::Error>(())
    /// ```
    pub fn new(spec: &CompiledSpec, semiring: S, margin: f64) -> MatrixOperator<S> {
        let a = &spec.automaton;
        let tape = spec.tape();
        let mut circuit = Circuit::default();
        let mut by_target: Vec<Vec<(StateId, GateId)>> = vec![Vec::new(); a.num_states()];
        let mut transitions = 0;
        // The circuit's literals name the tape slots that hold their predicates.
        let on_slots = |cube: &Cube| {
            let slot = |var: u32| Slot::new(tape.output_slot(var as usize));
            cube.iter().map(|l| SlotLiteral { slot: slot(l.var), positive: l.positive }).collect()
        };
        let transitions_listed = a.transitions();
        let edges: Vec<(StateId, usize, Vec<Vec<SlotLiteral>>)> = transitions_listed
            .iter()
            .filter_map(|(from, to, guard)| Some((*from, to.index(), guard.primes()?.iter().map(on_slots).collect())))
            .filter(|(_, _, primes): &(_, _, Vec<_>)| !primes.is_empty())
            .collect();
        let guards: Vec<&[Vec<SlotLiteral>]> = edges.iter().map(|(_, _, primes)| primes.as_slice()).collect();
        for ((from, to, _), gate) in edges.iter().zip(circuit.add_guards(&guards)) {
            by_target[*to].push((*from, gate));
            transitions += 1;
        }
        let literal_slot = |l: crate::automaton::Literal| SlotLiteral {
            slot: Slot::new(tape.output_slot(l.var as usize)),
            positive: l.positive,
        };
        for (from, to, guard) in &transitions_listed {
            if let Some(tree) = guard.factored() {
                by_target[to.index()].push((*from, circuit.add_tree(tree, &literal_slot)));
                transitions += 1;
            }
        }
        // Sources in order within each target, as the transitions list them: the fold
        // order, which decides where a selective (+) sends the gradient on a tie.
        for list in &mut by_target {
            list.sort_by_key(|&(from, _)| from);
        }
        let mut guard_gates: Vec<GateId> = by_target.iter().flatten().map(|&(_, g)| g).collect();
        guard_gates.sort_unstable();
        guard_gates.dedup();
        let column = |g: GateId| GuardColumn::new(guard_gates.binary_search(&g).expect("every gate is listed"));
        let by_target: Vec<Vec<Incoming>> =
            by_target.iter().map(|list| list.iter().map(|&(from, g)| (from, g, column(g))).collect()).collect();
        let recursion = Recursion::new(a.num_states(), &by_target);
        let accepting: Vec<StateId> = a.accepting().collect();
        let accepting_rows = accepting.iter().map(|&j| recursion.position(j)).collect();
        MatrixOperator {
            semiring,
            margin,
            tape,
            circuit,
            dim: spec.state.len(),
            states: a.num_states(),
            accepting,
            accepting_rows,
            transitions,
            recursion,
            guard_gates,
        }
    }

    /// The same operator under another semiring and margin: the circuit and the
    /// recursion do not depend on either, so this is a copy, not a second build (a
    /// long task's circuit takes a second to build).
    pub fn with_semiring<T: Semiring>(&self, semiring: T, margin: f64) -> MatrixOperator<T> {
        MatrixOperator {
            semiring,
            margin,
            tape: self.tape.clone(),
            circuit: self.circuit.clone(),
            dim: self.dim,
            states: self.states,
            accepting: self.accepting.clone(),
            accepting_rows: self.accepting_rows.clone(),
            transitions: self.transitions,
            recursion: self.recursion.clone(),
            guard_gates: self.guard_gates.clone(),
        }
    }

    /// The semiring the weights are in.
    pub fn semiring(&self) -> &S {
        &self.semiring
    }

    /// The margin m the literals are weighed at.
    pub fn margin(&self) -> f64 {
        self.margin
    }

    /// States of the automaton: the weight vector's length.
    pub fn num_states(&self) -> usize {
        self.states
    }

    /// Stored transitions (matrix entries that are not 0~).
    pub fn num_entries(&self) -> usize {
        self.transitions
    }

    /// Products computed per step once transitions into the same target on the same
    /// guard are merged (at most `num_entries`).
    pub fn num_groups(&self) -> usize {
        self.recursion.num_groups()
    }

    /// Gates of the shared guard circuit.
    pub fn num_gates(&self) -> usize {
        self.circuit.gates.len()
    }

    /// Components of the state vector x.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Bytes a workspace holds per step of a trace once `weight_gradient` has run on
    /// it: what a caller checks before asking for a long horizon.
    pub fn workspace_bytes_per_step(&self) -> usize {
        let per_step = self.tape.slots()
            + 2 * self.circuit.gates.len()
            + Recursion::guard_width(self.guard_gates.len())
            + self.recursion.width()
            + if self.semiring.log_sum_exp_temperature().is_some() {
                self.recursion.lse_weights_per_step()
                    + 2 * self.circuit.gates.len()
                    + 2 * Recursion::guard_width(self.guard_gates.len())
                    + self.recursion.width()
            } else {
                0
            };
        per_step * std::mem::size_of::<f64>()
    }

    /// A workspace for this operator, empty until first used.
    pub fn workspace(&self) -> Workspace {
        Workspace::default()
    }

    /// alpha: 1~ at the initial state, 0~ elsewhere.
    pub fn initial_weights(&self) -> Vec<f64> {
        let mut q = vec![self.semiring.zero(); self.states];
        q[0] = self.semiring.one();
        q
    }

    /// q^T beta: the weight of ending now.
    pub fn final_weight(&self, q: &[f64]) -> f64 {
        let s = &self.semiring;
        self.accepting.iter().fold(s.zero(), |acc, &j| s.add(acc, q[j.index()]))
    }

    fn ensure(&self, ws: &mut Workspace, steps: usize) {
        grow(&mut ws.slots, self.tape.slots());
        grow(&mut ws.mu, self.tape.outputs());
        grow(&mut ws.gate_values, self.circuit.gates.len());
        // `step` asks for one step: two rows, its input and its output.
        grow(&mut ws.forward, (steps + 1) * self.recursion.width());
        grow(&mut ws.batch_slots, steps * self.tape.slots());
        grow(&mut ws.batch_gates, steps * self.circuit.gates.len());
        grow(&mut ws.batch_gate_adjoint, steps * self.circuit.gates.len());
        if self.semiring.log_sum_exp_temperature().is_some() {
            grow(&mut ws.batch_sum_weights, steps * self.circuit.gates.len());
            grow(&mut ws.batch_gate_exponents, steps * self.circuit.gates.len());
            grow(&mut ws.weight_exponents, steps.max(1) * Recursion::guard_width(self.guard_gates.len()));
            grow(&mut ws.forward_exponents, (steps + 1) * self.recursion.width());
            grow(&mut ws.guard_adjoint, steps * Recursion::guard_width(self.guard_gates.len()));
        }
        grow(&mut ws.weights, steps.max(1) * Recursion::guard_width(self.guard_gates.len()));
        grow(&mut ws.grad_next, self.recursion.width());
        grow(&mut ws.grad_here, self.recursion.width());
        self.recursion.scratch(&mut ws.step_scratch);
        if self.semiring.log_sum_exp_temperature().is_some() {
            grow(&mut ws.softmax, steps.max(1) * self.recursion.lse_weights_per_step());
            self.recursion.lse_scratch(&mut ws.lse_scratch);
        }
        for v in [&mut ws.active, &mut ws.reached] {
            v.reserve(self.states.saturating_sub(v.len()));
        }
        grow(&mut ws.final_terms, self.accepting.len());
        grow(&mut ws.final_prefix, self.accepting.len());
        grow(&mut ws.final_grads, self.accepting.len());
    }

    /// Predicate values and gate values at x, into the workspace.
    fn eval_state(&self, x: &[f64], ws: &mut Workspace) {
        self.tape.eval(x, &mut ws.slots, &mut ws.mu);
        self.circuit.eval(&self.semiring, self.margin, &ws.slots, &mut ws.gate_values);
    }

    /// `out = q^T A(x)`; all NaN where a predicate is NaN at x.
    #[track_caller]
    pub fn step(&self, q: &[f64], x: &[f64], ws: &mut Workspace, out: &mut [f64]) {
        assert!(
            q.len() == self.states && out.len() == self.states && x.len() >= self.dim,
            "step: dimensions do not match the operator"
        );
        if let Some(tau) = self.semiring.log_sum_exp_temperature() {
            return self.step_split(tau, q, &x[..self.dim], ws, out);
        }
        self.ensure(ws, 1);
        self.eval_state(x, ws);
        if ws.mu[..self.tape.outputs()].iter().any(|v| v.is_nan()) {
            // No letter at x (CompiledSpec::undefined_value says which predicate).
            out.fill(f64::NAN);
            return;
        }
        let a = &mut ws.weights[..Recursion::guard_width(self.guard_gates.len())];
        for (slot, &g) in a.iter_mut().zip(&self.guard_gates) {
            *slot = ws.gate_values[g.index()];
        }
        let (row, next) = ws.forward.split_at_mut(self.recursion.width());
        self.recursion.load(q, row);
        let next = &mut next[..self.states];
        self.recursion.advance(&self.semiring, row, a, next);
        self.recursion.unload(next, out);
    }

    /// Runs the forward recursion over `xs` (n states of `dim` components each, row
    /// after row) from `q0`, keeping every row u_t. Predicates and guard weights are
    /// first computed for all n steps at once (row per slot, vectorised over time);
    /// only the recursion itself, which is small, runs step by step.
    /// `None` when a predicate is NaN at some step: the trace has no weight.
    /// A log-sum-exp semiring's rows are in split form (`split`): `forward` holds
    /// their mantissas and `forward_exponents` their exponents.
    fn forward(&self, q0: &[f64], xs: &[f64], n: usize, ws: &mut Workspace) -> Option<usize> {
        self.ensure(ws, n);
        let (q, width) = (self.states, self.recursion.width());
        let s = &self.semiring;
        self.tape.eval_batch(xs, n, &mut ws.batch_slots);
        // One pass over the predicate rows, n values each: the semirings' min and max
        // would read a NaN as the other operand and give the trace a weight.
        if (0..self.tape.outputs()).any(|k| has_nan(self.tape.output_row(&ws.batch_slots, n, k))) {
            return None;
        }
        if let Some(tau) = s.log_sum_exp_temperature() {
            self.forward_split(tau, q0, n, ws);
            return Some(n);
        }
        self.recursion.load(q0, &mut ws.forward[..width]);
        self.circuit.eval_batch(s, self.margin, &ws.batch_slots, n, &mut ws.batch_gates);
        let g_count = Recursion::guard_width(self.guard_gates.len());
        // Transposed gate by gate: each source row is read once, in order.
        let weights = &mut ws.weights[..n * g_count];
        for (k, &g) in self.guard_gates.iter().enumerate() {
            let source = &ws.batch_gates[g.index() * n..(g.index() + 1) * n];
            for (t, &v) in source.iter().enumerate() {
                weights[t * g_count + k] = v;
            }
        }
        for t in 0..n {
            let (before, after) = ws.forward.split_at_mut((t + 1) * width);
            let a = &ws.weights[t * g_count..(t + 1) * g_count];
            self.recursion.advance(s, &mut before[t * width..], a, &mut after[..q]);
        }
        Some(n)
    }

    /// w = q0^T A(x_0) ... A(x_{n-1}) beta for the trace `xs` (rows of `dim`); NaN,
    /// never a number, where a predicate is NaN at some step.
    #[track_caller]
    pub fn weight(&self, q0: &[f64], xs: &[f64], ws: &mut Workspace) -> f64 {
        assert!(
            q0.len() == self.states && xs.len() % self.dim.max(1) == 0,
            "weight: dimensions do not match the operator"
        );
        let n = xs.len() / self.dim.max(1);
        let Some(n) = self.forward(q0, xs, n, ws) else { return f64::NAN };
        match self.semiring.log_sum_exp_temperature() {
            Some(tau) => self.split_final_weight(tau, n, ws, false),
            None => self.row_final_weight(&ws.forward[n * self.recursion.width()..]),
        }
    }

    /// `final_weight` of a recursion row (states in row order).
    fn row_final_weight(&self, row: &[f64]) -> f64 {
        let s = &self.semiring;
        self.accepting_rows.iter().fold(s.zero(), |acc, &i| s.add(acc, row[i.index()]))
    }

    /// The weight, with dw/dx_t added into `grad` (same layout as `xs`); NaN with
    /// `grad` untouched where a predicate is NaN at some step.
    #[track_caller]
    pub fn weight_gradient(&self, q0: &[f64], xs: &[f64], ws: &mut Workspace, grad: &mut [f64]) -> f64 {
        assert!(
            q0.len() == self.states && xs.len() % self.dim.max(1) == 0 && grad.len() == xs.len(),
            "weight_gradient: dimensions do not match the operator"
        );
        let n = xs.len() / self.dim.max(1);
        let Some(n) = self.forward(q0, xs, n, ws) else { return f64::NAN };
        let (q, width) = (self.states, self.recursion.width());
        let s = &self.semiring;
        // w = fold over accepting states of f_n[j].
        let f_n = n * width;
        let acc = self.accepting.len();
        let w = match s.log_sum_exp_temperature() {
            // The accepting states' softmax weights, into `final_grads`.
            Some(tau) => self.split_final_weight(tau, n, ws, true),
            None => {
                for (i, &j) in self.accepting_rows.iter().enumerate() {
                    ws.final_terms[i] = ws.forward[f_n + j.index()];
                }
                backprop_fold(s, &ws.final_terms[..acc], &mut ws.final_prefix[..acc], &mut ws.final_grads[..acc], 1.0);
                self.row_final_weight(&ws.forward[f_n..])
            }
        };
        ws.grad_next[..width].fill(0.0);
        for (i, &j) in self.accepting_rows.iter().enumerate() {
            ws.grad_next[j.index()] += ws.final_grads[i];
        }
        let g_count = Recursion::guard_width(self.guard_gates.len());
        // Idempotent semirings route each seed down few operands: walk those paths
        // sparsely. Others spread it everywhere: one dense pass over the rows.
        let sparse = s.is_idempotent();
        ws.tape_adjoint.prepare(&self.tape, n);
        if !sparse {
            ws.batch_gate_adjoint[..self.circuit.gates.len() * n].fill(0.0);
        }
        ws.grad_here[..width].fill(0.0);
        if s.log_sum_exp_temperature().is_some() {
            self.backward_split(n, ws);
        } else {
            let selective = s.is_selective();
            ws.active.clear();
            ws.active.extend(self.accepting_rows.iter().copied().filter(|&j| ws.grad_next[j.index()] != 0.0));
            for t in (0..n).rev() {
                let row = &ws.forward[t * width..(t + 1) * width];
                let a = &ws.weights[t * g_count..(t + 1) * g_count];
                let (rows, gate_rows) = (&ws.batch_slots, &ws.batch_gates);
                let (tape_adjoint, gate_adjoint) = (&mut ws.tape_adjoint, &mut ws.batch_gate_adjoint);
                let on_guard = |gate: GateId, seed: f64| {
                    if sparse {
                        self.circuit.backward_sparse(s, self.margin, rows, n, t, gate_rows, gate, seed, tape_adjoint);
                    } else {
                        gate_adjoint[gate.index() * n + t] += seed;
                    }
                };
                let (seed, grad_u) = (&mut ws.grad_next[..q], &mut ws.grad_here[..width]);
                if selective {
                    ws.reached.clear();
                    self.recursion.backward_selective(s, row, a, seed, &ws.active, grad_u, &mut ws.reached, on_guard);
                    std::mem::swap(&mut ws.active, &mut ws.reached);
                } else {
                    self.recursion.backward(s, row, a, seed, grad_u, &mut ws.step_scratch, on_guard);
                }
                // grad_here now holds df_t (and zeros after it): the next seed. The seed
                // was zeroed as it was read, ready to collect the step before.
                std::mem::swap(&mut ws.grad_next, &mut ws.grad_here);
            }
        }
        if !sparse {
            let gates = &ws.batch_gates;
            let soft = s
                .log_sum_exp_temperature()
                .map(|_| SoftAdjoint { sum_weights: &ws.batch_sum_weights, zero_free: ws.zero_free });
            self.circuit.backward_batch(
                s,
                self.margin,
                &ws.batch_slots,
                n,
                gates,
                soft,
                &mut ws.batch_gate_adjoint,
                &mut ws.tape_adjoint,
            );
        }
        // Consumes the adjoint (leaving it zero for the next call); free when no seed
        // reached a predicate.
        self.tape.backward_batch(&ws.batch_slots, n, &mut ws.tape_adjoint, grad);
        w
    }
}

/// Whether a row holds a NaN: a fold over all of it, not `any`, which stops early
/// and so runs one value at a time where the fold vectorises.
pub(crate) fn has_nan(row: &[f64]) -> bool {
    row.iter().fold(false, |nan, v| nan | v.is_nan())
}

/// Grows a scratch vector to at least `n` entries, never shrinking it: workspaces keep
/// the room of the longest trace seen.
pub(crate) fn grow(v: &mut Vec<f64>, n: usize) {
    if v.len() < n {
        v.resize(n, 0.0);
    }
}
