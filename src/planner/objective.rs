//! What a gradient planner climbs: a differentiable function of the controls,
//! through a rollout of the model. `Objective` is the automaton weight from a memoised
//! vector q (semantics.md section 4); other objectives (the STL baselines) implement
//! `ControlObjective` too and reuse the same adjoint pass and the same optimiser loop.

use std::cell::RefCell;

use super::PlanError;
use crate::automaton::{CompiledSpec, StateId};
use crate::dynamics::{rollout, Adjoint, Dynamics};
use crate::logic::Tape;
use crate::operator::{FactoredRun, MatrixOperator, Workspace};
use crate::semiring::Semiring;

/// A differentiable score of the controls, through a rollout from x_0.
pub trait ControlObjective {
    /// The model the controls drive.
    fn dynamics(&self) -> &dyn Dynamics;
    /// The score of `controls` (H x m) from `x0`, with its gradient written into
    /// `grad` (same layout; overwritten).
    fn value_gradient(&mut self, x0: &[f64], controls: &[f64], grad: &mut [f64]) -> f64;
    /// The score alone.
    fn value(&mut self, x0: &[f64], controls: &[f64]) -> f64;
    /// The states x_0..x_H of the last rollout `value` or `value_gradient` made.
    fn last_rollout(&self) -> &[f64];
}

/// Whether the automaton, started in `from`, accepts `states` (rows of n), by one
/// tree walk per predicate and step: `Acceptance::once`.
fn accepts_once(spec: &CompiledSpec, from: Option<StateId>, n: usize, states: &[f64]) -> bool {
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

/// Whether a trajectory satisfies a spec: the automaton's Boolean run over the
/// letters its predicates read, the one verdict every planner and baseline is judged
/// by. `Acceptance::once` asks once; an `Acceptance` built for a loop that asks after
/// every iteration (the planners' t*) evaluates the predicates as one `Tape` over the
/// whole rollout, instead of one expression tree per predicate and state (which was
/// 40% of an open-loop iteration on phi1), and reads the guards factored
/// (`FactoredRun`), not product by product (avoiding six boxes: 85% of an iteration).
/// Both give the same verdict (tested).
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
        Acceptance {
            from,
            n,
            tape: spec.tape_over(n),
            guards: FactoredRun::new(&spec.automaton),
            rows: RefCell::new(Vec::new()),
            values: RefCell::new(Vec::new()),
        }
    }

    /// The verdict on one trajectory, without building anything to reuse.
    ///
    /// ```
    /// use specc::automaton::CompileOptions;
    /// use specc::logic::CheckOptions;
    /// use specc::planner::Acceptance;
    ///
    /// let source = "state x\nspec reach = F x >= 1\n";
    /// let spec = specc::compile_str(source, &CheckOptions::default(), &CompileOptions::default())?.remove(0);
    /// let from = Some(spec.automaton.initial());
    /// assert!(Acceptance::once(&spec, from, 1, &[0.0, 0.6, 1.1]));
    /// // Built once, it judges many rollouts with the same verdicts.
    /// let judge = Acceptance::new(&spec, from, 1);
    /// assert!(judge.accepts(&[0.0, 0.6, 1.1]) && !judge.accepts(&[0.0, 0.6]));
    /// # Ok::<(), specc::Error>(())
    /// ```
    pub fn once(spec: &CompiledSpec, from: Option<StateId>, n: usize, states: &[f64]) -> bool {
        accepts_once(spec, from, n, states)
    }

    /// Whether the automaton, started where this was built for, accepts `states`.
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

/// The automaton objective for one spec, semiring and model, with all scratch.
///
/// Planning "reach x, y >= 1" for a single integrator, open loop:
///
/// ```
/// use specc::automaton::CompileOptions;
/// use specc::dynamics::SingleIntegrator;
/// use specc::logic::CheckOptions;
/// use specc::planner::{open_loop, After, Cancel, Init, Method, Objective, OpenLoopConfig};
/// use specc::semiring::MaxPlus;
///
/// let source = "state x, y\nspec reach = F (x >= 1 & y >= 1)\n";
/// let spec = specc::compile_str(source, &CheckOptions::default(), &CompileOptions::default())?.remove(0);
/// let model = SingleIntegrator::planar(0.1);
/// let mut objective = Objective::new(&spec, MaxPlus, 0.0, &model)?;
/// let q = objective.operator.initial_weights();
/// let config = OpenLoopConfig {
///     horizon: 20,
///     iterations: 500,
///     method: Method::Adam,
///     learning_rate: 0.05,
///     init: Init::Zero,
///     after: After::Stop,
///     u_min: vec![-1.0; 2],
///     u_max: vec![1.0; 2],
///     plateau_tau: None,
///     cancel: Cancel::never(),
/// };
/// let plan = open_loop(&mut objective, &[0.0, 0.0], &q, Some(spec.automaton.initial()), &config);
/// assert!(plan.satisfied);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct Objective<'a, S: Semiring> {
    /// The spec whose automaton weighs the rollouts.
    pub spec: &'a CompiledSpec,
    /// Its weights under the semiring.
    pub operator: MatrixOperator<S>,
    /// The model the controls drive.
    pub dynamics: &'a dyn Dynamics,
    ws: Workspace,
    xs: Vec<f64>,
    gx: Vec<f64>,
    adjoint: Adjoint,
}

/// Refuses a model whose state does not match the spec's.
pub fn check_state(spec: &CompiledSpec, dynamics: &dyn Dynamics) -> Result<(), PlanError> {
    if spec.state.len() == dynamics.state_dim() {
        return Ok(());
    }
    Err(PlanError::state_mismatch(&spec.name, &spec.state, dynamics.name(), dynamics.state_names()))
}

impl<'a, S: Semiring> Objective<'a, S> {
    /// The weight of `spec` under `semiring` at `margin`, through `dynamics`; refused
    /// when the model's state is not the spec's.
    pub fn new(
        spec: &'a CompiledSpec,
        semiring: S,
        margin: f64,
        dynamics: &'a dyn Dynamics,
    ) -> Result<Objective<'a, S>, PlanError> {
        check_state(spec, dynamics)?;
        Ok(Objective::from_operator(spec, MatrixOperator::new(spec, semiring, margin), dynamics))
    }

    /// The objective of an operator already built for `spec` (`MatrixOperator::new`,
    /// or `with_semiring` of one), through `dynamics`, whose state the caller has
    /// checked is the spec's (`check_state`).
    pub fn from_operator(
        spec: &'a CompiledSpec,
        operator: MatrixOperator<S>,
        dynamics: &'a dyn Dynamics,
    ) -> Objective<'a, S> {
        let ws = operator.workspace();
        Objective { spec, operator, dynamics, ws, xs: Vec::new(), gx: Vec::new(), adjoint: Adjoint::new(dynamics) }
    }

    /// This objective under another semiring and margin, sharing nothing mutable.
    pub fn with_semiring<T: Semiring>(&self, semiring: T, margin: f64) -> Objective<'a, T> {
        Objective::from_operator(self.spec, self.operator.with_semiring(semiring, margin), self.dynamics)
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

    /// This objective read from the memoised vector `q`.
    pub fn from_memory<'o>(&'o mut self, q: &'o [f64]) -> Memoised<'o, 'a, S> {
        Memoised { objective: self, q }
    }
}

/// An `Objective` together with the weight vector it starts from.
pub struct Memoised<'o, 'a, S: Semiring> {
    /// The objective.
    pub objective: &'o mut Objective<'a, S>,
    /// The weight vector of the automaton's states the rollout starts from.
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
    use crate::planner::optimizer::SplitMix64;

    #[test]
    fn acceptance_on_a_tape_agrees_with_the_expression_trees() {
        let phi2 = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/phi2.spec"))
            .expect("the example exists");
        // phi2 itself, and easier specs over its regions that random rollouts meet.
        let sources = [
            phi2.clone(),
            format!("{phi2}\nspec near_red = F red & G !blue\n"),
            format!("{phi2}\nspec keep_off = G !blue\n"),
        ];
        let d = Unicycle { dt: 0.1 };
        let mut rng = SplitMix64::new(7);
        let (mut accepted, mut rejected, mut states) = (0, 0, Vec::new());
        for src in &sources {
            for spec in crate::compile_str(src, &CheckOptions::default(), &CompileOptions::default())
                .expect("the specs compile")
            {
                let start = Some(spec.automaton.initial());
                let acceptance = Acceptance::new(&spec, start, 5);
                for _ in 0..100 {
                    // Wandering rollouts of 80 steps from (-1, -1).
                    let u: Vec<f64> = (0..160).map(|_| 3.0 * rng.normal()).collect();
                    rollout(&d, &[-1.0, -1.0, 0.7, 1.0, 0.0], &u, &mut states);
                    let verdict = accepts_once(&spec, start, 5, &states);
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
