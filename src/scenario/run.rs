//! Running a resolved scenario: the open-loop portfolio, the single solve, and the
//! closed loop, with the semiring picked by name once.

use std::time::{Duration, Instant};

use super::{ScenarioError, Setup};
use crate::automaton::CompiledSpec;
use crate::logic::Spec;
use crate::monitor::robustness;
use crate::planner::environment::{Environment, LeadCar, ModelEnvironment};
use crate::planner::mpc::{mpc, ClosedLoop, MpcConfig};
use crate::planner::portfolio::{portfolio_with, PortfolioConfig, PortfolioPlan};
use crate::planner::{check_state, open_loop, Objective, OpenLoopConfig};
use crate::semiring::{Semiring, WithSemiring};

/// rho at t = 0 of a trajectory (rows of n).
pub fn rho(checked: &Spec, spec: &CompiledSpec, states: &[f64], n: usize) -> f64 {
    let steps = states.len() / n;
    let mu: Vec<Vec<f64>> = spec.predicates.iter().map(|p| states.chunks(n).map(|x| p.mu.eval(x)).collect()).collect();
    robustness(&checked.nnf(), &mu, steps)[0]
}

/// An open-loop plan with its wall time.
pub struct OpenOutcome {
    /// The plan.
    pub plan: crate::planner::Plan,
    /// Wall time of the solve, milliseconds.
    pub wall_ms: f64,
}

/// The open-loop solver settings a scenario asks for.
pub fn open_config(setup: &Setup) -> OpenLoopConfig {
    OpenLoopConfig {
        horizon: setup.scenario.plan.horizon,
        iterations: setup.scenario.optimizer.iterations,
        method: setup.method,
        learning_rate: setup.scenario.optimizer.learning_rate,
        init: setup.init.clone(),
        after: setup.after,
        u_min: setup.u_min.clone(),
        u_max: setup.u_max.clone(),
        plateau_tau: Some(setup.scenario.plan.plateau_tau).filter(|&t| t > 0.0),
        cancel: setup.cancel.clone(),
    }
}

/// The open loop as `specc plan` runs it: the scenario's portfolio of starts
/// (`[optimizer] starts = 1` is `run_open`'s single solve, exactly).
pub fn run_portfolio<S: Semiring>(setup: &Setup, s: S) -> Result<(OpenOutcome, PortfolioPlan), ScenarioError> {
    portfolio_from(setup, s, &setup.scenario.model.x0, setup.scenario.optimizer.threads)
}

/// `run_portfolio` from another initial state, on `threads` workers.
pub fn portfolio_from<S: Semiring>(
    setup: &Setup,
    s: S,
    x0: &[f64],
    threads: usize,
) -> Result<(OpenOutcome, PortfolioPlan), ScenarioError> {
    let opt = &setup.scenario.optimizer;
    let pf = PortfolioConfig {
        starts: opt.starts,
        threads,
        budget: Some(Duration::from_secs_f64(opt.budget_s)),
        seed: opt.seed.wrapping_add(1),
    };
    let config = open_config(setup);
    let started = Instant::now();
    let margin = setup.scenario.objective.margin;
    let operator = setup.operator.with_semiring(s, margin);
    let result = portfolio_with(&setup.spec, &operator, setup.dynamics.as_ref(), x0, &config, &pf)?;
    let outcome = OpenOutcome { plan: result.plan.clone(), wall_ms: started.elapsed().as_secs_f64() * 1e3 };
    Ok((outcome, result))
}

/// The scenario's objective under `s`, from the operator the set-up built.
fn objective<S: Semiring>(setup: &Setup, s: S) -> Result<Objective<'_, S>, ScenarioError> {
    check_state(&setup.spec, setup.dynamics.as_ref())?;
    let operator = setup.operator.with_semiring(s, setup.scenario.objective.margin);
    Ok(Objective::from_operator(&setup.spec, operator, setup.dynamics.as_ref()))
}

/// One open-loop solve from the scenario's `x0` and `init`, without the portfolio.
pub fn run_open<S: Semiring>(setup: &Setup, s: S) -> Result<OpenOutcome, ScenarioError> {
    let mut objective = objective(setup, s)?;
    let q = objective.operator.initial_weights();
    let config = open_config(setup);
    let started = Instant::now();
    let plan = open_loop(&mut objective, &setup.scenario.model.x0, &q, Some(setup.spec.automaton.initial()), &config);
    Ok(OpenOutcome { plan, wall_ms: started.elapsed().as_secs_f64() * 1e3 })
}

/// What really moves the robot in a closed loop: the lead car for ACC, else the model.
pub fn environment<'s>(setup: &'s Setup) -> Result<Box<dyn Environment + 's>, ScenarioError> {
    let x0 = &setup.scenario.model.x0;
    Ok(match (&setup.scenario.environment, setup.scenario.model.dynamics.as_str()) {
        (Some(e), "acc") => Box::new(LeadCar::new(e.lead_speed.clone(), setup.dt, x0)?),
        (Some(_), other) => {
            return Err(ScenarioError::message(format!("[environment] applies to the acc model only, not {other}")))
        }
        (None, _) => Box::new(ModelEnvironment { dynamics: setup.dynamics.as_ref() }),
    })
}

/// The closed-loop settings a scenario asks for.
pub fn mpc_config(setup: &Setup) -> MpcConfig {
    let mc = &setup.scenario.mpc;
    let solve = OpenLoopConfig {
        horizon: mc.horizon,
        iterations: mc.iterations,
        method: setup.method,
        learning_rate: setup.scenario.optimizer.learning_rate,
        init: setup.init.clone(),
        after: setup.mpc_after,
        u_min: setup.u_min.clone(),
        u_max: setup.u_max.clone(),
        // The closed loop keeps to its semiring: [mpc] has no plateau escape.
        plateau_tau: None,
        cancel: setup.cancel.clone(),
    };
    MpcConfig { steps: mc.steps, solve, satisfied: setup.mpc_satisfied }
}

/// The closed loop of `setup` under semiring `s`; `progress` hears of each step done.
pub fn run_closed<S: Semiring>(
    setup: &Setup,
    s: S,
    progress: &mut dyn FnMut(usize),
) -> Result<(ClosedLoop, f64), ScenarioError> {
    let mut objective = objective(setup, s)?;
    let mut env = environment(setup)?;
    let config = mpc_config(setup);
    let started = Instant::now();
    let run = mpc(&mut objective, &setup.scenario.model.x0, env.as_mut(), &config, progress);
    Ok((run, started.elapsed().as_secs_f64() * 1e3))
}

/// The open loop as `specc plan` runs it, under the scenario's semiring.
/// A plan whose trajectory meets a NaN predicate is an error, not a weight.
pub fn open(setup: &Setup) -> Result<(OpenOutcome, PortfolioPlan), ScenarioError> {
    open_from(setup, &setup.scenario.model.x0, setup.scenario.optimizer.threads)
}

/// `open` from another initial state, on `threads` workers (`specc sweep`).
pub fn open_from(setup: &Setup, x0: &[f64], threads: usize) -> Result<(OpenOutcome, PortfolioPlan), ScenarioError> {
    struct Open<'a>(&'a Setup, &'a [f64], usize);
    impl WithSemiring for Open<'_> {
        type Output = Result<(OpenOutcome, PortfolioPlan), ScenarioError>;
        fn run<S: Semiring>(self, s: S) -> Self::Output {
            portfolio_from(self.0, s, self.1, self.2)
        }
    }
    let result = setup.semiring.run(setup.scenario.objective.tau, Open(setup, x0, threads))?;
    defined(setup, &result.0.plan.states)?;
    Ok(result)
}

/// `Err` naming the first NaN predicate value of `states`, if there is one.
fn defined(setup: &Setup, states: &[f64]) -> Result<(), ScenarioError> {
    let dim = setup.dynamics.state_dim().max(1);
    if let Some(i) = states.iter().position(|v| !v.is_finite()) {
        // A time step or bound so large that the model's state overflows: the plan's
        // numbers would mean nothing, whatever its weight says.
        let component = setup.spec.state.get(i % dim).map_or("?", String::as_str).to_string();
        return Err(ScenarioError::overflow(states[i], i / dim, component));
    }
    match setup.spec.undefined_value(states) {
        Some(u) => Err(u.into()),
        None => Ok(()),
    }
}

/// The closed loop as `specc mpc` runs it, under the scenario's semiring, with its
/// wall time in milliseconds.
pub fn closed(setup: &Setup, progress: &mut dyn FnMut(usize)) -> Result<(ClosedLoop, f64), ScenarioError> {
    struct Closed<'a>(&'a Setup, &'a mut dyn FnMut(usize));
    impl WithSemiring for Closed<'_> {
        type Output = Result<(ClosedLoop, f64), ScenarioError>;
        fn run<S: Semiring>(self, s: S) -> Self::Output {
            run_closed(self.0, s, self.1)
        }
    }
    let result = setup.semiring.run(setup.scenario.objective.tau, Closed(setup, progress))?;
    defined(setup, &result.0.states)?;
    Ok(result)
}

fn finite(v: f64) -> serde_json::Value {
    if v.is_finite() {
        serde_json::json!(v)
    } else {
        serde_json::Value::Null
    }
}

/// What `specc plan --json` prints of an open-loop plan whose robustness is `rho`.
pub fn open_summary(setup: &Setup, outcome: &OpenOutcome, starts: &PortfolioPlan, rho: f64) -> serde_json::Value {
    let p = &outcome.plan;
    serde_json::json!({
        "spec": setup.spec.name,
        "semiring": setup.semiring.as_str(),
        "alphabet": setup.spec.automaton.alphabet().name(),
        "optimizer": setup.method.as_str(),
        "satisfied": p.satisfied,
        "t_star": p.t_star,
        "iterations": p.iterations,
        "weight": finite(p.weight),
        "robustness": finite(rho),
        "wall_ms": outcome.wall_ms,
        "ms_per_iteration": outcome.wall_ms / (p.weights.len().max(1)) as f64,
        "after": p.after.as_str(),
        "plateau_steps": p.plateau_steps,
        "start": starts.winner.label(),
        "starts_run": starts.ran,
        "starts": starts.starts,
        "horizon": setup.scenario.plan.horizon,
        "controls": p.controls,
        "weights": p.weights.iter().map(|w| finite(*w)).collect::<Vec<_>>(),
        "trajectory": trajectory(setup, &p.states, &p.controls),
    })
}

/// The states and controls as rows under named columns: `states` has one row per
/// sample (the start first), `controls` one per step.
pub fn trajectory(setup: &Setup, states: &[f64], controls: &[f64]) -> serde_json::Value {
    let (n, m) = (setup.dynamics.state_dim().max(1), setup.dynamics.control_dim().max(1));
    let rows = |v: &[f64], width: usize| {
        v.chunks(width).map(|r| r.iter().map(|x| finite(*x)).collect::<Vec<_>>()).collect::<Vec<_>>()
    };
    serde_json::json!({
        "state": setup.spec.state,
        "control": setup.dynamics.control_names(),
        "states": rows(states, n),
        "controls": rows(controls, m),
    })
}

/// What `specc mpc --json` prints of a closed loop of `wall_ms` whose robustness is `rho`.
pub fn closed_summary(setup: &Setup, run: &ClosedLoop, wall_ms: f64, rho: f64) -> serde_json::Value {
    let mean = run.step_ms.iter().sum::<f64>() / run.step_ms.len().max(1) as f64;
    let max = run.step_ms.iter().cloned().fold(0.0, f64::max);
    serde_json::json!({
        "spec": setup.spec.name,
        "semiring": setup.semiring.as_str(),
        "alphabet": setup.spec.automaton.alphabet().name(),
        "satisfied": run.satisfied,
        "t_star": serde_json::Value::Null,
        "iterations": run.updates,
        "weight": finite(run.weight),
        "robustness": finite(rho),
        "wall_ms": wall_ms,
        "steps": setup.scenario.mpc.steps,
        "ms_per_step": mean,
        "max_ms_per_step": max,
        "real_time_ms": setup.scenario.mpc.steps as f64 * setup.dt * 1e3,
        "step_ms": run.step_ms,
        "satisfied_then": setup.mpc_satisfied.as_str(),
        "held_steps": run.held,
        "trajectory": trajectory(setup, &run.states, &run.controls),
    })
}
