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

mod circuit;

use crate::automaton::{CompiledSpec, StateId};
use crate::logic::Tape;
use crate::semiring::Semiring;
use circuit::Circuit;

/// A compiled spec's weight under a semiring and a margin.
#[derive(Clone, Debug)]
pub struct MatrixOperator<S: Semiring> {
    semiring: S,
    margin: f64,
    tape: Tape,
    circuit: Circuit,
    dim: usize,
    states: usize,
    accepting: Vec<u32>,
    /// Transitions grouped by target: `sources[k]` -> target, weight gate `gates[k]`;
    /// the transitions into state j are `incoming[j]..incoming[j + 1]`.
    sources: Vec<u32>,
    gates: Vec<u32>,
    incoming: Vec<u32>,
    max_in_degree: usize,
    /// The distinct gates that weigh transitions, and for each transition its index
    /// among them: the recursion reads one small row of guard weights per step.
    guard_gates: Vec<u32>,
    guard_of: Vec<u32>,
}

/// Reusable scratch for one operator; see `MatrixOperator::workspace`.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    slots: Vec<f64>,
    mu: Vec<f64>,
    gate_values: Vec<f64>,
    /// Forward vectors f_0..f_n, (n + 1) x |Q|.
    forward: Vec<f64>,
    /// Whole-trajectory rows (one row of n values per tape slot, gate, predicate).
    batch_slots: Vec<f64>,
    batch_tape_adjoint: Vec<f64>,
    batch_gates: Vec<f64>,
    batch_gate_adjoint: Vec<f64>,
    batch_d_mu: Vec<f64>,
    /// Guard weights per step, n x |guard gates|: the recursion reads one row a step.
    weights: Vec<f64>,
    grad_next: Vec<f64>,
    grad_here: Vec<f64>,
    terms: Vec<f64>,
    prefix: Vec<f64>,
    term_grads: Vec<f64>,
    final_terms: Vec<f64>,
    final_prefix: Vec<f64>,
    final_grads: Vec<f64>,
}

impl<S: Semiring> MatrixOperator<S> {
    /// The operator of a compiled spec. `margin` is m >= 0 of semantics.md section 2.
    pub fn new(spec: &CompiledSpec, semiring: S, margin: f64) -> MatrixOperator<S> {
        let a = &spec.automaton;
        let mus: Vec<_> = spec.predicates.iter().map(|p| p.mu.clone()).collect();
        let tape = Tape::new(&mus, spec.state.len());
        let mut circuit = Circuit::default();
        let mut by_target: Vec<Vec<(u32, u32)>> = vec![Vec::new(); a.num_states()];
        for (from, to, guard) in a.transitions() {
            if guard.primes.is_empty() {
                continue;
            }
            let gate = circuit.add_sum_of_products(&guard.primes);
            by_target[to.index()].push((from.0, gate));
        }
        let mut sources = Vec::new();
        let mut gates = Vec::new();
        let mut incoming = vec![0u32];
        for list in &by_target {
            for &(s, g) in list {
                sources.push(s);
                gates.push(g);
            }
            incoming.push(sources.len() as u32);
        }
        let max_in_degree = by_target.iter().map(Vec::len).max().unwrap_or(0);
        let mut guard_gates: Vec<u32> = gates.clone();
        guard_gates.sort_unstable();
        guard_gates.dedup();
        let guard_of = gates.iter().map(|g| guard_gates.binary_search(g).expect("every gate is listed") as u32).collect();
        MatrixOperator {
            semiring,
            margin,
            tape,
            circuit,
            dim: spec.state.len(),
            states: a.num_states(),
            accepting: a.accepting().map(|s: StateId| s.0).collect(),
            sources,
            gates,
            incoming,
            max_in_degree,
            guard_gates,
            guard_of,
        }
    }

    pub fn semiring(&self) -> &S {
        &self.semiring
    }

    pub fn margin(&self) -> f64 {
        self.margin
    }

    pub fn num_states(&self) -> usize {
        self.states
    }

    /// Stored transitions (matrix entries that are not 0~).
    pub fn num_entries(&self) -> usize {
        self.sources.len()
    }

    /// Gates of the shared guard circuit.
    pub fn num_gates(&self) -> usize {
        self.circuit.gates.len()
    }

    /// Components of the state vector x.
    pub fn dim(&self) -> usize {
        self.dim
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
        self.accepting.iter().fold(s.zero(), |acc, &j| s.add(acc, q[j as usize]))
    }

    fn ensure(&self, ws: &mut Workspace, steps: usize) {
        let grow = |v: &mut Vec<f64>, n: usize| {
            if v.len() < n {
                v.resize(n, 0.0);
            }
        };
        grow(&mut ws.slots, self.tape.slots());
        grow(&mut ws.mu, self.tape.outputs());
        grow(&mut ws.gate_values, self.circuit.gates.len());
        grow(&mut ws.forward, (steps + 1) * self.states);
        grow(&mut ws.batch_slots, steps * self.tape.slots());
        grow(&mut ws.batch_tape_adjoint, steps * self.tape.slots());
        grow(&mut ws.batch_gates, steps * self.circuit.gates.len());
        grow(&mut ws.batch_gate_adjoint, steps * self.circuit.gates.len());
        grow(&mut ws.batch_d_mu, steps * self.tape.outputs());
        grow(&mut ws.weights, steps * self.guard_gates.len());
        grow(&mut ws.grad_next, self.states);
        grow(&mut ws.grad_here, self.states);
        grow(&mut ws.terms, self.max_in_degree);
        grow(&mut ws.prefix, self.max_in_degree);
        grow(&mut ws.term_grads, self.max_in_degree);
        grow(&mut ws.final_terms, self.accepting.len());
        grow(&mut ws.final_prefix, self.accepting.len());
        grow(&mut ws.final_grads, self.accepting.len());
    }

    /// Predicate values and gate values at x, into the workspace.
    fn eval_state(&self, x: &[f64], ws: &mut Workspace) {
        self.tape.eval(x, &mut ws.slots, &mut ws.mu);
        self.circuit.eval(&self.semiring, self.margin, &ws.mu, &mut ws.gate_values);
    }

    /// `out = q^T A(x)`.
    #[track_caller]
    pub fn step(&self, q: &[f64], x: &[f64], ws: &mut Workspace, out: &mut [f64]) {
        assert!(q.len() == self.states && out.len() == self.states && x.len() >= self.dim, "step: dimensions do not match the operator");
        self.ensure(ws, 0);
        self.eval_state(x, ws);
        let s = &self.semiring;
        for j in 0..self.states {
            let (lo, hi) = (self.incoming[j] as usize, self.incoming[j + 1] as usize);
            let mut acc = s.zero();
            for k in lo..hi {
                let term = s.mul(q[self.sources[k] as usize], ws.gate_values[self.gates[k] as usize]);
                acc = if k == lo { term } else { s.add(acc, term) };
            }
            out[j] = acc;
        }
    }

    /// Runs the forward recursion over `xs` (n states of `dim` components each, row
    /// after row) from `q0`, keeping every f_t. Predicates and guard weights are first
    /// computed for all n steps at once (row per slot, vectorised over time); only the
    /// recursion itself, which is small, runs step by step.
    fn forward(&self, q0: &[f64], xs: &[f64], ws: &mut Workspace) -> usize {
        let n = xs.len() / self.dim.max(1);
        self.ensure(ws, n);
        let q = self.states;
        ws.forward[..q].copy_from_slice(q0);
        let s = &self.semiring;
        let selective = s.is_selective();
        self.tape.eval_batch(xs, n, &mut ws.batch_slots);
        {
            let slots = &ws.batch_slots;
            let mu = |i: usize| self.tape.output_row(slots, n, i);
            self.circuit.eval_batch(s, self.margin, &mu, n, &mut ws.batch_gates);
        }
        let g_count = self.guard_gates.len();
        for (t, row) in ws.weights.chunks_exact_mut(g_count.max(1)).take(n).enumerate() {
            for (slot, &g) in row.iter_mut().zip(&self.guard_gates) {
                *slot = ws.batch_gates[g as usize * n + t];
            }
        }
        for t in 0..n {
            let (before, after) = ws.forward.split_at_mut((t + 1) * q);
            let f = &before[t * q..];
            let next = &mut after[..q];
            let a = &ws.weights[t * g_count..(t + 1) * g_count];
            for (slot, range) in next.iter_mut().zip(self.incoming.windows(2)) {
                let (lo, hi) = (range[0] as usize, range[1] as usize);
                let (sources, guards) = (&self.sources[lo..hi], &self.guard_of[lo..hi]);
                let term = |src: u32, guard: u32| s.mul(f[src as usize], a[guard as usize]);
                *slot = if selective && hi - lo >= 8 {
                    // A long maximum in four independent chains: the same value in any
                    // order for a selective (+), and four times less waiting.
                    let mut acc = [s.zero(); 4];
                    let (src4, guard4) = (sources.chunks_exact(4), guards.chunks_exact(4));
                    let (src_rest, guard_rest) = (src4.remainder(), guard4.remainder());
                    for (sc, gc) in src4.zip(guard4) {
                        for lane in 0..4 {
                            acc[lane] = s.add(acc[lane], term(sc[lane], gc[lane]));
                        }
                    }
                    let mut total = s.add(s.add(acc[0], acc[1]), s.add(acc[2], acc[3]));
                    for (&src, &guard) in src_rest.iter().zip(guard_rest) {
                        total = s.add(total, term(src, guard));
                    }
                    total
                } else {
                    let mut acc = s.zero();
                    for (&src, &guard) in sources.iter().zip(guards) {
                        acc = s.add(acc, term(src, guard));
                    }
                    acc
                };
            }
        }
        n
    }

    /// w = q0^T A(x_0) ... A(x_{n-1}) beta for the trace `xs` (rows of `dim`).
    #[track_caller]
    pub fn weight(&self, q0: &[f64], xs: &[f64], ws: &mut Workspace) -> f64 {
        assert!(q0.len() == self.states && xs.len() % self.dim.max(1) == 0, "weight: dimensions do not match the operator");
        let n = self.forward(q0, xs, ws);
        self.final_weight(&ws.forward[n * self.states..(n + 1) * self.states])
    }

    /// The weight, with dw/dx_t added into `grad` (same layout as `xs`).
    #[track_caller]
    pub fn weight_gradient(&self, q0: &[f64], xs: &[f64], ws: &mut Workspace, grad: &mut [f64]) -> f64 {
        assert!(
            q0.len() == self.states && xs.len() % self.dim.max(1) == 0 && grad.len() == xs.len(),
            "weight_gradient: dimensions do not match the operator"
        );
        let n = self.forward(q0, xs, ws);
        let q = self.states;
        let s = &self.semiring;
        // w = fold over accepting states of f_n[j].
        let f_n = n * q;
        let acc = self.accepting.len();
        for (i, &j) in self.accepting.iter().enumerate() {
            ws.final_terms[i] = ws.forward[f_n + j as usize];
        }
        let w = self.final_weight(&ws.forward[f_n..f_n + q]);
        backprop_fold(s, &ws.final_terms[..acc], &mut ws.final_prefix[..acc], &mut ws.final_grads[..acc], 1.0);
        ws.grad_next[..q].fill(0.0);
        for (i, &j) in self.accepting.iter().enumerate() {
            ws.grad_next[j as usize] += ws.final_grads[i];
        }
        let g_count = self.guard_gates.len();
        // Selective semirings route each seed down one winning operand: walk those
        // paths sparsely. Others spread it everywhere: one dense pass over the rows.
        let sparse = s.is_idempotent();
        let selective = s.is_selective();
        let outputs = self.tape.outputs();
        ws.batch_d_mu[..outputs * n].fill(0.0);
        if !sparse {
            ws.batch_gate_adjoint[..self.circuit.gates.len() * n].fill(0.0);
        }
        let mut any = false;
        for t in (0..n).rev() {
            ws.grad_here[..q].fill(0.0);
            let f = t * q;
            for j in 0..q {
                let g = ws.grad_next[j];
                if g == 0.0 {
                    continue;
                }
                let (lo, hi) = (self.incoming[j] as usize, self.incoming[j + 1] as usize);
                let m = hi - lo;
                let a = &ws.weights[t * g_count..(t + 1) * g_count];
                let before = &ws.forward[f..f + q];
                let (sources, guards) = (&self.sources[lo..hi], &self.guard_of[lo..hi]);
                // Which terms receive gradient, and how much: a selective fold sends all
                // of it to its first maximum; others spread it by backpropagation.
                let receivers = if selective {
                    let (mut best, mut best_value) = (0, s.zero());
                    for (i, (&src, &guard)) in sources.iter().zip(guards).enumerate() {
                        let v = s.mul(before[src as usize], a[guard as usize]);
                        if i == 0 || v > best_value {
                            best = i;
                            best_value = v;
                        }
                    }
                    if best_value == s.zero() {
                        0..0
                    } else {
                        ws.term_grads[best] = g;
                        best..best + 1
                    }
                } else {
                    let terms = &mut ws.terms[..m];
                    for (term, (&src, &guard)) in terms.iter_mut().zip(sources.iter().zip(guards)) {
                        *term = s.mul(before[src as usize], a[guard as usize]);
                    }
                    backprop_fold(s, terms, &mut ws.prefix[..m], &mut ws.term_grads[..m], g);
                    0..m
                };
                for i in receivers {
                    let k = lo + i;
                    let ge = ws.term_grads[i];
                    if ge == 0.0 {
                        continue;
                    }
                    let src = self.sources[k] as usize;
                    let (d_f, d_a) = s.d_mul(ws.forward[f + src], ws.weights[t * g_count + self.guard_of[k] as usize]);
                    ws.grad_here[src] += ge * d_f;
                    if d_a != 0.0 {
                        any = true;
                        if sparse {
                            let slots = &ws.batch_slots;
                            let mu = |i: usize| self.tape.output_row(slots, n, i);
                            self.circuit.backward_sparse(
                                s,
                                self.margin,
                                &mu,
                                n,
                                t,
                                &ws.batch_gates,
                                self.gates[k],
                                ge * d_a,
                                &mut ws.batch_d_mu,
                            );
                        } else {
                            ws.batch_gate_adjoint[self.gates[k] as usize * n + t] += ge * d_a;
                        }
                    }
                }
            }
            std::mem::swap(&mut ws.grad_next, &mut ws.grad_here);
        }
        if any {
            if !sparse {
                let slots = &ws.batch_slots;
                let mu = |i: usize| self.tape.output_row(slots, n, i);
                self.circuit.backward_batch(s, self.margin, &mu, n, &ws.batch_gates, &mut ws.batch_gate_adjoint, &mut ws.batch_d_mu);
            }
            let tape_rows = self.tape.slots() * n;
            ws.batch_tape_adjoint[..tape_rows].fill(0.0);
            for k in 0..outputs {
                let o = self.tape.output_slot(k);
                for t in 0..n {
                    ws.batch_tape_adjoint[o * n + t] += ws.batch_d_mu[k * n + t];
                }
            }
            self.tape.backward_batch(&ws.batch_slots, n, &mut ws.batch_tape_adjoint, grad);
        }
        w
    }
}

/// Backpropagates through the left fold `terms[0] (+) terms[1] (+) ...`, as evaluated:
/// `grads[i]` becomes `g * d(fold)/d terms[i]`. `prefix` is scratch of the same length.
fn backprop_fold<S: Semiring>(s: &S, terms: &[f64], prefix: &mut [f64], grads: &mut [f64], g: f64) {
    let m = terms.len();
    if m == 0 {
        return;
    }
    prefix[0] = terms[0];
    for i in 1..m {
        prefix[i] = s.add(prefix[i - 1], terms[i]);
    }
    let mut acc = g;
    for i in (1..m).rev() {
        let (d_prev, d_term) = s.d_add(prefix[i - 1], terms[i]);
        grads[i] = acc * d_term;
        acc *= d_prev;
    }
    grads[0] = acc;
}
