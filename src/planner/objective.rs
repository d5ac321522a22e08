//! What a gradient planner climbs: a differentiable function of the controls,
//! through a rollout of the model. `Objective` is the automaton weight from a memoised
//! vector q (semantics.md section 4); other objectives (the STL baselines) implement
//! `ControlObjective` too and reuse the same adjoint pass and the same optimiser loop.

use std::cell::RefCell;

use crate::automaton::{CompiledSpec, StateId};
use crate::dynamics::Dynamics;
use crate::logic::{Expr, Tape};
use crate::operator::{FactoredRun, MatrixOperator, Workspace};
use crate::semiring::Semiring;

/// A differentiable score of the controls, through a rollout from x_0.
pub trait ControlObjective {
    fn dynamics(&self) -> &dyn Dynamics;
    /// The score of `controls` (H x m) from `x0`, with its gradient written into
    /// `grad` (same layout; overwritten).
    fn value_gradient(&mut self, x0: &[f64], controls: &[f64], grad: &mut [f64]) -> f64;
    /// The score alone.
    fn value(&mut self, x0: &[f64], controls: &[f64]) -> f64;
    /// The states x_0..x_H of the last rollout `value` or `value_gradient` made.
    fn last_rollout(&self) -> &[f64];
}

/// Rolls `controls` (H x m) out from `x0` into `states` ((H + 1) x n).
pub fn rollout(dynamics: &dyn Dynamics, x0: &[f64], controls: &[f64], states: &mut Vec<f64>) {
    let (n, m) = (dynamics.state_dim(), dynamics.control_dim());
    let h = controls.len() / m.max(1);
    states.resize((h + 1) * n, 0.0);
    states[..n].copy_from_slice(x0);
    for t in 0..h {
        let (done, rest) = states.split_at_mut((t + 1) * n);
        dynamics.step(&done[t * n..], &controls[t * m..(t + 1) * m], &mut rest[..n]);
    }
}

/// Whether the automaton, started in `from`, accepts `states` (rows of n).
pub fn accepts(spec: &CompiledSpec, from: Option<StateId>, n: usize, states: &[f64]) -> bool {
    let n = n.max(1);
    let a = &spec.automaton;
    let mu = |t: usize, i: usize| spec.predicates[i].mu.eval(&states[t * n..(t + 1) * n]);
    run(from, states.len() / n, |q, t| a.step(q, &|i| mu(t, i) >= 0.0), |q| a.is_accepting(q))
}

/// The Boolean run over `steps` letters from `from`: `step(q, t)` reads letter t in
/// state q (None is the rejecting sink).
fn run(
    from: Option<StateId>,
    steps: usize,
    mut step: impl FnMut(StateId, usize) -> Option<StateId>,
    accepting: impl Fn(StateId) -> bool,
) -> bool {
    let mut s = from;
    for t in 0..steps {
        s = s.and_then(|q| step(q, t));
        if s.is_none() {
            return false;
        }
    }
    s.is_some_and(accepting)
}

/// `accepts` for a loop that asks after every iteration (the planners' t*): the
/// predicates are one `Tape`, evaluated over the whole rollout at once, instead of one
/// expression tree per predicate and state (which was 40% of an open-loop iteration on
/// phi1), and the guards are factored (`FactoredRun`), not scanned product by product
/// (avoiding six boxes: 85% of an iteration). Both compute what `accepts` does.
pub struct Acceptance {
    from: Option<StateId>,
    n: usize,
    tape: Tape,
    guards: FactoredRun,
    rows: RefCell<Vec<f64>>,
    values: RefCell<Vec<bool>>,
}

impl Acceptance {
    /// For rollouts of rows of n components (the spec's state comes first in each).
    pub fn new(spec: &CompiledSpec, from: Option<StateId>, n: usize) -> Acceptance {
        let mus: Vec<Expr> = spec.predicates.iter().map(|p| p.mu.clone()).collect();
        Acceptance {
            from,
            n,
            tape: Tape::new(&mus, n),
            guards: FactoredRun::new(&spec.automaton),
            rows: RefCell::new(Vec::new()),
            values: RefCell::new(Vec::new()),
        }
    }

    pub fn accepts(&self, states: &[f64]) -> bool {
        let steps = states.len() / self.n.max(1);
        let mut rows = self.rows.borrow_mut();
        rows.resize(self.tape.slots() * steps, 0.0);
        self.tape.eval_batch(states, steps, &mut rows);
        let values = &mut *self.values.borrow_mut();
        let letter = |t: usize, i: usize| self.tape.output_row(&rows, steps, i)[t] >= 0.0;
        run(self.from, steps, |q, t| self.guards.step(q, |i| letter(t, i), values), |q| self.guards.is_accepting(q))
    }
}

/// The discrete adjoint of a rollout, with its scratch: it pulls dJ/dx_t back to
/// dJ/du_t (lambda_t = dJ/dx_t + f_x^T lambda_{t+1}, dJ/du_t = f_u^T lambda_{t+1}).
#[derive(Clone, Debug)]
pub struct Adjoint {
    fx: Vec<f64>,
    fu: Vec<f64>,
    lambda: Vec<f64>,
    lambda_next: Vec<f64>,
}

impl Adjoint {
    pub fn new(dynamics: &dyn Dynamics) -> Adjoint {
        let (n, m) = (dynamics.state_dim(), dynamics.control_dim());
        Adjoint { fx: vec![0.0; n * n], fu: vec![0.0; n * m], lambda: vec![0.0; n], lambda_next: vec![0.0; n] }
    }

    /// `xs` are the (H + 1) x n states of the rollout of `controls`, `gx` the gradient
    /// with respect to each of them; the control gradient is written into `grad`.
    pub fn pull_back(&mut self, dynamics: &dyn Dynamics, xs: &[f64], controls: &[f64], gx: &[f64], grad: &mut [f64]) {
        let (n, m) = (dynamics.state_dim(), dynamics.control_dim());
        let h = controls.len() / m.max(1);
        self.lambda.copy_from_slice(&gx[h * n..(h + 1) * n]);
        for t in (0..h).rev() {
            let (x, u) = (&xs[t * n..(t + 1) * n], &controls[t * m..(t + 1) * m]);
            let lu = &mut grad[t * m..(t + 1) * m];
            dynamics.adjoint_step(x, u, &self.lambda, &mut self.lambda_next, lu, &mut self.fx, &mut self.fu);
            for (l, g) in self.lambda_next.iter_mut().zip(&gx[t * n..(t + 1) * n]) {
                *l += g;
            }
            std::mem::swap(&mut self.lambda, &mut self.lambda_next);
        }
    }
}

/// The automaton objective for one spec, semiring and model, with all scratch.
pub struct Objective<'a, S: Semiring> {
    pub spec: &'a CompiledSpec,
    pub operator: MatrixOperator<S>,
    pub dynamics: &'a dyn Dynamics,
    ws: Workspace,
    xs: Vec<f64>,
    gx: Vec<f64>,
    adjoint: Adjoint,
}

/// Why a problem cannot be set up.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlanError(pub String);

impl std::fmt::Display for PlanError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for PlanError {}

/// Refuses a model whose state does not match the spec's.
pub fn check_state(spec: &CompiledSpec, dynamics: &dyn Dynamics) -> Result<(), PlanError> {
    if spec.state.len() == dynamics.state_dim() {
        return Ok(());
    }
    Err(PlanError(format!(
        "spec `{}` has {} state components ({}) but the {} model has {} ({})",
        spec.name,
        spec.state.len(),
        spec.state.join(", "),
        dynamics.name(),
        dynamics.state_dim(),
        dynamics.state_names().join(", ")
    )))
}

impl<'a, S: Semiring> Objective<'a, S> {
    pub fn new(spec: &'a CompiledSpec, semiring: S, margin: f64, dynamics: &'a dyn Dynamics) -> Result<Objective<'a, S>, PlanError> {
        check_state(spec, dynamics)?;
        let operator = MatrixOperator::new(spec, semiring, margin);
        let ws = operator.workspace();
        Ok(Objective { spec, operator, dynamics, ws, xs: Vec::new(), gx: Vec::new(), adjoint: Adjoint::new(dynamics) })
    }

    /// Rolls `controls` out from `x0` into `states` ((H + 1) x n).
    pub fn rollout(&self, x0: &[f64], controls: &[f64], states: &mut Vec<f64>) {
        rollout(self.dynamics, x0, controls, states);
    }

    /// The weight of the rollout from `x0` and `q`, and its gradient with respect to
    /// the controls, written into `grad`.
    pub fn weight_gradient(&mut self, x0: &[f64], q: &[f64], controls: &[f64], grad: &mut [f64]) -> f64 {
        let mut xs = std::mem::take(&mut self.xs);
        rollout(self.dynamics, x0, controls, &mut xs);
        self.gx.resize(xs.len(), 0.0);
        self.gx.fill(0.0);
        let w = self.operator.weight_gradient(q, &xs, &mut self.ws, &mut self.gx);
        self.adjoint.pull_back(self.dynamics, &xs, controls, &self.gx, grad);
        self.xs = xs;
        w
    }

    /// The states of the last rollout `weight_gradient` or `weight` made.
    pub fn last_rollout(&self) -> &[f64] {
        &self.xs
    }

    /// The weight alone.
    pub fn weight(&mut self, x0: &[f64], q: &[f64], controls: &[f64]) -> f64 {
        let mut xs = std::mem::take(&mut self.xs);
        rollout(self.dynamics, x0, controls, &mut xs);
        let w = self.operator.weight(q, &xs, &mut self.ws);
        self.xs = xs;
        w
    }

    /// Whether the automaton, started in `from`, accepts the states (rows of n).
    pub fn accepts_from(&self, from: Option<StateId>, states: &[f64]) -> bool {
        accepts(self.spec, from, self.dynamics.state_dim(), states)
    }

    /// This objective read from the memoised vector `q`.
    pub fn from_memory<'o>(&'o mut self, q: &'o [f64]) -> Memoised<'o, 'a, S> {
        Memoised { objective: self, q }
    }
}

/// An `Objective` together with the weight vector it starts from.
pub struct Memoised<'o, 'a, S: Semiring> {
    pub objective: &'o mut Objective<'a, S>,
    pub q: &'o [f64],
}

impl<S: Semiring> ControlObjective for Memoised<'_, '_, S> {
    fn dynamics(&self) -> &dyn Dynamics {
        self.objective.dynamics
    }
    fn value_gradient(&mut self, x0: &[f64], controls: &[f64], grad: &mut [f64]) -> f64 {
        self.objective.weight_gradient(x0, self.q, controls, grad)
    }
    fn value(&mut self, x0: &[f64], controls: &[f64]) -> f64 {
        self.objective.weight(x0, self.q, controls)
    }
    fn last_rollout(&self) -> &[f64] {
        &self.objective.xs
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::automaton::CompileOptions;
    use crate::dynamics::Unicycle;
    use crate::logic::CheckOptions;
    use crate::planner::SplitMix64;

    #[test]
    fn acceptance_on_a_tape_agrees_with_the_expression_trees() {
        let phi2 = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/phi2.spec")).expect("the example exists");
        // phi2 itself, and easier specs over its regions that random rollouts meet.
        let sources = [phi2.clone(), format!("{phi2}\nspec near_red = F red & G !blue\n"), format!("{phi2}\nspec keep_off = G !blue\n")];
        let d = Unicycle { dt: 0.1 };
        let mut rng = SplitMix64::new(7);
        let (mut accepted, mut rejected, mut states) = (0, 0, Vec::new());
        for src in &sources {
            for spec in crate::compile_str(src, &CheckOptions::default(), &CompileOptions::default()).expect("the specs compile") {
                let start = Some(spec.automaton.initial());
                let acceptance = Acceptance::new(&spec, start, 5);
                for _ in 0..100 {
                    // Wandering rollouts of 80 steps from (-1, -1).
                    let u: Vec<f64> = (0..160).map(|_| 3.0 * rng.normal()).collect();
                    rollout(&d, &[-1.0, -1.0, 0.7, 1.0, 0.0], &u, &mut states);
                    let verdict = accepts(&spec, start, 5, &states);
                    assert_eq!(acceptance.accepts(&states), verdict, "{}", spec.name);
                    if verdict {
                        accepted += 1;
                    } else {
                        rejected += 1;
                    }
                }
            }
        }
        assert!(accepted > 0 && rejected > 0, "both verdicts are compared: {accepted} accepted, {rejected} rejected");
    }
}
