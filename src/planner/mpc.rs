//! Receding-horizon control (paper Alg. 2, semantics.md section 4): at step t solve
//! the open-loop problem from the observed x_t and the memoised weight vector q_t,
//! apply the first control, observe x_{t+1} from the environment, and update
//! q_{t+1} = q_t^T A(x_t). No part of the history but q_t enters the planning; the
//! executed trajectory is kept only to report it.

use std::time::Instant;

use super::environment::Environment;
use super::{open_loop, After, Init, Method, Objective, OpenLoopConfig};
use crate::semiring::Semiring;

/// Settings of a closed loop.
#[derive(Clone, Debug)]
pub struct MpcConfig {
    pub steps: usize,
    pub horizon: usize,
    /// Updates per control step.
    pub iterations: usize,
    pub method: Method,
    pub learning_rate: f64,
    /// Controls of the first solve; later solves start from the previous solution
    /// shifted by one step.
    pub init: Init,
    pub u_min: Vec<f64>,
    pub u_max: Vec<f64>,
}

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
    pub satisfied: bool,
    /// Updates applied over all solves.
    pub updates: usize,
}

/// Runs the closed loop from `x0`; `progress` is told of each finished step.
pub fn mpc<S: Semiring>(
    objective: &mut Objective<'_, S>,
    x0: &[f64],
    env: &mut dyn Environment,
    config: &MpcConfig,
    progress: &mut dyn FnMut(usize),
) -> ClosedLoop {
    let (n, m) = (objective.dynamics.state_dim(), objective.dynamics.control_dim());
    let mut q = objective.operator.initial_weights();
    let mut q_next = q.clone();
    let mut ws = objective.operator.workspace();
    let mut x = x0.to_vec();
    let mut x_next = vec![0.0; n];
    let mut states = Vec::with_capacity((config.steps + 1) * n);
    states.extend_from_slice(x0);
    let mut controls = Vec::with_capacity(config.steps * m);
    let mut step_ms = Vec::with_capacity(config.steps);
    let mut warm = super::initial_controls(&config.init, config.horizon, m);
    let mut updates = 0;
    let mut discrete = Some(objective.spec.automaton.initial());
    // One solver setting for every step; only the warm start changes.
    let mut solve = OpenLoopConfig {
        horizon: config.horizon,
        iterations: config.iterations,
        method: config.method,
        learning_rate: config.learning_rate,
        init: Init::Zero,
        after: After::RunAll,
        u_min: config.u_min.clone(),
        u_max: config.u_max.clone(),
        plateau_tau: None,
    };
    for t in 0..config.steps {
        let started = Instant::now();
        solve.init = Init::Warm(std::mem::take(&mut warm));
        let plan = open_loop(objective, &x, &q, None, &solve);
        updates += plan.iterations;
        let u0 = &plan.controls[..m];
        objective.operator.step(&q, &x, &mut ws, &mut q_next);
        std::mem::swap(&mut q, &mut q_next);
        discrete = discrete.and_then(|s| objective.spec.automaton.step(s, &|i| objective.spec.predicates[i].mu.eval(&x) >= 0.0));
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
    // The last state is read too: the trajectory has steps + 1 states.
    objective.operator.step(&q, &x, &mut ws, &mut q_next);
    let weight = objective.operator.final_weight(&q_next);
    discrete = discrete.and_then(|s| objective.spec.automaton.step(s, &|i| objective.spec.predicates[i].mu.eval(&x) >= 0.0));
    let satisfied = discrete.is_some_and(|s| objective.spec.automaton.is_accepting(s));
    ClosedLoop { states, controls, step_ms, weight, satisfied, updates }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::automaton::CompileOptions;
    use crate::dynamics::SingleIntegrator;
    use crate::logic::CheckOptions;
    use crate::planner::environment::ModelEnvironment;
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
        let d = SingleIntegrator { dt: 0.1 };
        let mut obj = Objective::new(&spec, MaxPlus, 0.0, &d).unwrap();
        let config = MpcConfig {
            steps: 30,
            horizon: 10,
            iterations: 20,
            method: Method::Adam,
            learning_rate: 0.05,
            init: Init::Zero,
            u_min: vec![-2.0; 2],
            u_max: vec![2.0; 2],
        };
        let mut env = ModelEnvironment { dynamics: &d };
        let run = mpc(&mut obj, &[-1.0, -1.0], &mut env, &config, &mut |_| {});
        assert_eq!(run.states.len(), 31 * 2);
        let whole = obj.operator.weight(&obj.operator.initial_weights(), &run.states, &mut obj.operator.workspace());
        assert_eq!(run.weight, whole);
        assert_eq!(run.satisfied, obj.accepts_from(Some(spec.automaton.initial()), &run.states));
    }
}
