//! Receding-horizon control (paper Alg. 2, semantics.md section 4): at step t solve
//! the open-loop problem from the observed x_t and the memoised weight vector q_t,
//! apply the first control, observe x_{t+1} from the environment, and update
//! q_{t+1} = q_t^T A(x_t). No part of the history but q_t enters the planning; the
//! executed trajectory is kept only to report it.

use std::time::Instant;

use super::environment::Environment;
use super::{open_loop, Acceptance, Init, Objective, OpenLoopConfig, Plan, PlanError};
use crate::automaton::StateId;
use crate::dynamics::{vector, vector_mut, Dynamics};
use crate::operator::Workspace;
use crate::semiring::Semiring;

/// Settings of a closed loop.
#[derive(Clone, Debug)]
pub struct MpcConfig {
    /// Control steps applied.
    pub steps: usize,
    /// Every solve's settings, `horizon` steps ahead: `init` gives the first solve's
    /// controls (later solves start from the previous solution shifted by one step),
    /// and `after` is `RunAll` (every iteration, the last plan: the paper's Alg. 2) or
    /// `Robustness` (once the predicted rollout is accepted from the automaton state
    /// reached so far, climb its robustness and keep the most robust accepted plan).
    pub solve: OpenLoopConfig,
    /// What the loop does once its spec is satisfied.
    pub satisfied: WhenSatisfied,
}

/// What a closed loop does at a step where the spec would stay satisfied.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum WhenSatisfied {
    /// Apply the model's rest control (`Dynamics::rest`, clamped to the bounds) when
    /// the run so far followed by the predicted next state is accepted; solve as usual
    /// otherwise, and always for a model with no rest. A robot that has done its task
    /// stops instead of drifting on with its last control.
    Hold,
    /// Solve at every step (the paper's Alg. 2); with `after = "robustness"` the solves
    /// keep climbing the margin.
    Continue,
}

impl WhenSatisfied {
    /// The name a scenario writes.
    pub fn as_str(self) -> &'static str {
        match self {
            WhenSatisfied::Hold => "hold",
            WhenSatisfied::Continue => "continue",
        }
    }
}

impl std::str::FromStr for WhenSatisfied {
    type Err = UnknownWhenSatisfied;
    fn from_str(s: &str) -> Result<Self, UnknownWhenSatisfied> {
        match s {
            "hold" => Ok(WhenSatisfied::Hold),
            "continue" => Ok(WhenSatisfied::Continue),
            other => Err(UnknownWhenSatisfied(other.to_string())),
        }
    }
}

/// A `[mpc] satisfied` value that is neither `hold` nor `continue`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownWhenSatisfied(String);

impl std::fmt::Display for UnknownWhenSatisfied {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "`{}` is not `hold` or `continue`", self.0)
    }
}

impl std::error::Error for UnknownWhenSatisfied {}

/// A closed-loop run.
#[derive(Clone, Debug)]
pub struct ClosedLoop {
    /// x_0 .. x_steps, rows of n.
    pub states: Vec<f64>,
    /// u_0 .. u_{steps-1}, rows of m.
    pub controls: Vec<f64>,
    /// Wall time of each control step (solve, apply, memoise), milliseconds.
    pub step_ms: Vec<f64>,
    /// The weight of the whole trajectory from the memoised vector: q_T read x_T.
    pub weight: f64,
    /// Whether the automaton accepts the trajectory driven.
    pub satisfied: bool,
    /// Updates applied over all solves.
    pub updates: usize,
    /// Steps that applied the rest control instead of solving (`WhenSatisfied::Hold`).
    pub held: usize,
}

/// What a receding-horizon loop asks of a planner at each control step.
pub trait Replanner {
    /// The model the planner predicts with.
    fn dynamics(&self) -> &dyn Dynamics;
    /// Plans from the observed `x` (the warm start is `solve.init`).
    fn solve(&mut self, x: &[f64], solve: &OpenLoopConfig) -> Plan;
    /// `x` has been reached and is now history: remember what later solves need, or
    /// say why the planner cannot go on.
    fn observe(&mut self, x: &[f64]) -> Result<(), PlanError>;
    /// Whether the history followed by `x` and then `next` is accepted; a planner that
    /// cannot tell says no, and the loop never holds.
    fn accepted_after(&self, _x: &[f64], _next: &[f64]) -> bool {
        false
    }
}

/// The automaton planner of Alg. 2: all it keeps of the past is q_t.
struct MemoisedReplanner<'o, 'a, S: Semiring> {
    objective: &'o mut Objective<'a, S>,
    q: Vec<f64>,
    q_next: Vec<f64>,
    ws: Workspace,
    /// The automaton state the history has led to (None: the rejecting sink), from
    /// which a solve judges its predicted rollout.
    state: Option<StateId>,
}

impl<S: Semiring> Replanner for MemoisedReplanner<'_, '_, S> {
    fn dynamics(&self) -> &dyn Dynamics {
        self.objective.dynamics
    }
    fn solve(&mut self, x: &[f64], solve: &OpenLoopConfig) -> Plan {
        open_loop(self.objective, x, &self.q, self.state, solve)
    }
    fn accepted_after(&self, x: &[f64], next: &[f64]) -> bool {
        let spec = self.objective.spec;
        let step = |s: Option<StateId>, x: &[f64]| {
            s.and_then(|s| spec.automaton.step(s, &|i| spec.predicates[i].mu.eval(x) >= 0.0))
        };
        step(step(self.state, x), next).is_some_and(|s| spec.automaton.is_accepting(s))
    }
    fn observe(&mut self, x: &[f64]) -> Result<(), PlanError> {
        let spec = self.objective.spec;
        self.state = self.state.and_then(|s| spec.automaton.step(s, &|i| spec.predicates[i].mu.eval(x) >= 0.0));
        self.objective.operator.step(&self.q, x, &mut self.ws, &mut self.q_next);
        std::mem::swap(&mut self.q, &mut self.q_next);
        Ok(())
    }
}

/// Runs the automaton closed loop from `x0`; `progress` is told of each finished step.
pub fn mpc<S: Semiring>(
    objective: &mut Objective<'_, S>,
    x0: &[f64],
    env: &mut dyn Environment,
    config: &MpcConfig,
    progress: &mut dyn FnMut(usize),
) -> ClosedLoop {
    let q = objective.operator.initial_weights();
    let ws = objective.operator.workspace();
    let state = Some(objective.spec.automaton.initial());
    let mut planner = MemoisedReplanner { q_next: q.clone(), q, ws, objective, state };
    let mut run = receding_horizon(&mut planner, x0, env, config, progress).expect("memoising q never fails");
    // q_T has read every state, x_T included.
    run.weight = planner.objective.operator.final_weight(&planner.q);
    run.satisfied = {
        let (spec, n) = (planner.objective.spec, planner.objective.dynamics.state_dim());
        Acceptance::once(spec, Some(spec.automaton.initial()), n, &run.states)
    };
    run
}

/// Alg. 2's loop around any planner: solve, apply the first control, let the
/// environment move, warm-start the next solve from the plan shifted by one step.
/// `weight` and `satisfied` of the result are left for the caller to judge.
pub fn receding_horizon(
    planner: &mut dyn Replanner,
    x0: &[f64],
    env: &mut dyn Environment,
    config: &MpcConfig,
    progress: &mut dyn FnMut(usize),
) -> Result<ClosedLoop, PlanError> {
    let (n, m) = (planner.dynamics().state_dim(), planner.dynamics().control_dim());
    let mut x = x0.to_vec();
    let mut x_next = vec![0.0; n];
    let mut states = Vec::with_capacity(config.steps.saturating_add(1).saturating_mul(n).min(1 << 20));
    states.extend_from_slice(x0);
    let mut controls = Vec::with_capacity(config.steps.saturating_mul(m).min(1 << 20));
    let mut step_ms = Vec::with_capacity(config.steps.min(1 << 20));
    let mut warm = super::initial_controls(&config.solve.init, config.solve.horizon, m);
    let mut updates = 0;
    let mut held = 0;
    let (mut rest, mut predicted) = (vec![0.0; m], vec![0.0; n]);
    // One solver setting for every step; only the warm start changes.
    let mut solve = OpenLoopConfig { init: Init::Zero, ..config.solve.clone() };
    let (u_min, u_max, horizon) = (&solve.u_min, &solve.u_max, solve.horizon);
    for t in 0..config.steps {
        if config.solve.cancel.is_cancelled() {
            break;
        }
        let started = Instant::now();
        if config.satisfied == WhenSatisfied::Hold && planner.dynamics().rest(vector(&x), vector_mut(&mut rest)) {
            super::project(&mut rest, u_min, u_max);
            planner.dynamics().step(vector(&x), vector(&rest), vector_mut(&mut predicted));
            if planner.accepted_after(&x, &predicted) {
                planner.observe(&x)?;
                env.step(t, &x, &rest, &mut x_next);
                controls.extend_from_slice(&rest);
                // Should the spec need solving again, start from the rest control.
                warm = rest.repeat(horizon);
                std::mem::swap(&mut x, &mut x_next);
                states.extend_from_slice(&x);
                step_ms.push(started.elapsed().as_secs_f64() * 1e3);
                held += 1;
                progress(t + 1);
                continue;
            }
        }
        solve.init = Init::Warm(std::mem::take(&mut warm));
        let plan = planner.solve(&x, &solve);
        updates += plan.iterations;
        let u0 = &plan.controls[..m];
        planner.observe(&x)?;
        env.step(t, &x, u0, &mut x_next);
        controls.extend_from_slice(u0);
        // Warm start: the plan shifted by one step, its last control repeated.
        warm = plan.controls[m..].to_vec();
        warm.extend_from_slice(&plan.controls[plan.controls.len() - m..]);
        std::mem::swap(&mut x, &mut x_next);
        states.extend_from_slice(&x);
        step_ms.push(started.elapsed().as_secs_f64() * 1e3);
        progress(t + 1);
    }
    planner.observe(&x)?;
    Ok(ClosedLoop { states, controls, step_ms, weight: f64::NAN, satisfied: false, updates, held })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::automaton::CompileOptions;
    use crate::dynamics::SingleIntegrator;
    use crate::logic::CheckOptions;
    use crate::planner::environment::ModelEnvironment;
    use crate::planner::After;
    use crate::semiring::MaxPlus;

    #[test]
    fn memoised_weight_equals_the_weight_of_the_executed_trajectory() {
        let spec = crate::compile_str(
            "state x, y\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\npred blue = dist((x, y), (0, 0)) <= 0.4\nspec s = F goal & G !blue\n",
            &CheckOptions::default(),
            &CompileOptions::default(),
        )
        .unwrap()
        .remove(0);
        let d = SingleIntegrator::planar(0.1);
        let mut obj = Objective::new(&spec, MaxPlus, 0.0, &d).unwrap();
        let solve = OpenLoopConfig {
            u_min: vec![-2.0; 2],
            u_max: vec![2.0; 2],
            after: After::RunAll,
            ..OpenLoopConfig::paper(10, 20)
        };
        let config = MpcConfig { steps: 30, solve, satisfied: WhenSatisfied::Continue };
        let mut env = ModelEnvironment { dynamics: &d };
        let run = mpc(&mut obj, &[-1.0, -1.0], &mut env, &config, &mut |_| {});
        assert_eq!(run.states.len(), 31 * 2);
        let whole = obj.operator.weight(&obj.operator.initial_weights(), &run.states, &mut obj.operator.workspace());
        assert_eq!(run.weight, whole);
        assert_eq!(run.satisfied, Acceptance::once(&spec, Some(spec.automaton.initial()), 2, &run.states));
    }
}
