//! The MILP cells of `specc bench`: open loop as one solve, closed loop re-solving
//! over the executed history at every step within a wall budget.

use std::time::{Duration, Instant};

use serde_json::{json, Value};

use super::bench_run::{finite, Budget, Ran};
use crate::baselines::milp::{plan_milp, MilpConfig, MilpPlan, MilpSolver};
use crate::planner::mpc::{receding_horizon, ClosedLoop, Replanner};
use crate::planner::{Acceptance, After, Init, OpenLoopConfig, Plan};
use crate::scenario::{environment, mpc_config, rho, Setup};

/// The MILP's control bounds: the scenario's, or +-2 where it has none (big-M needs
/// a bound; the gradient planners' plans on these scenes stay well inside it).
fn milp_bounds(setup: &Setup) -> (Vec<f64>, Vec<f64>, bool) {
    let defaulted = setup.u_min.iter().chain(&setup.u_max).any(|b| !b.is_finite());
    let lo = setup.u_min.iter().map(|&b| if b.is_finite() { b } else { -2.0 }).collect();
    let hi = setup.u_max.iter().map(|&b| if b.is_finite() { b } else { 2.0 }).collect();
    (lo, hi, defaulted)
}

pub(super) fn milp_config(setup: &Setup, horizon: usize, limit: Duration) -> MilpConfig {
    let (u_min, u_max, _) = milp_bounds(setup);
    MilpConfig {
        horizon,
        u_min,
        u_max,
        time_limit: Some(limit),
        mip_gap: 0.0,
        polygon_sides: 16,
        solver: MilpSolver::best_available(),
    }
}

pub(super) fn milp_note(setup: &Setup, plan: &MilpPlan) -> String {
    let (.., defaulted) = milp_bounds(setup);
    let mut parts =
        vec![format!("{} binaries, {} continuous, {} constraints", plan.binaries, plan.continuous, plan.constraints)];
    if plan.approximations.polygons > 0 {
        parts.push("disk as its circumscribed 16-gon".into());
    }
    if defaulted {
        parts.push("controls bounded at +-2 (big-M needs a bound)".into());
    }
    parts.join("; ")
}

pub(super) fn milp_open(setup: &Setup, budget: &Budget) -> Result<Ran, String> {
    let n = setup.dynamics.state_dim();
    let config = milp_config(setup, setup.scenario.plan.horizon, budget.milp_open);
    let plan =
        plan_milp(&setup.spec, &setup.checked.nnf(), setup.dynamics.as_ref(), &[], &setup.scenario.model.x0, &config)
            .map_err(|e| e.to_string())?;
    let satisfied = Acceptance::once(&setup.spec, Some(setup.spec.automaton.initial()), n, &plan.states);
    Ok(Ran {
        t_star: None,
        iterations: 0,
        satisfied,
        robustness: rho(&setup.checked, &setup.spec, &plan.states, n),
        ms_each: plan.build_ms + plan.solve_ms,
        wall_ms: plan.build_ms + plan.solve_ms,
        extra: json!({
            "solver": config.solver.name(),
            "objective": finite(plan.objective),
            "bound": plan.bound,
            "gap": plan.gap,
            "optimal": plan.optimal,
            "status": plan.status,
            "nodes": plan.nodes,
            "simplex_iterations": plan.simplex_iterations,
            "build_ms": plan.build_ms,
            "solve_ms": plan.solve_ms,
            "time_limit_s": budget.milp_open.as_secs_f64(),
            "model": milp_note(setup, &plan),
        }),
    })
}

/// The MILP closed loop: every step solves over the executed history (constants) and
/// the prediction; a solve that finds nothing in time keeps the previous plan.
struct MilpReplanner<'s> {
    setup: &'s Setup,
    formula: crate::logic::Nnf,
    config: MilpConfig,
    history: Vec<f64>,
    deadline: Instant,
    solves: usize,
    failures: usize,
    skipped: usize,
    nodes: u64,
    iterations: u64,
    last_note: Option<String>,
    last_error: Option<String>,
}

impl Replanner for MilpReplanner<'_> {
    fn dynamics(&self) -> &dyn crate::dynamics::Dynamics {
        self.setup.dynamics.as_ref()
    }
    fn solve(&mut self, x: &[f64], solve: &OpenLoopConfig) -> Plan {
        let warm = match &solve.init {
            Init::Warm(u) => u.clone(),
            _ => vec![0.0; solve.horizon * self.setup.dynamics.control_dim()],
        };
        let mut controls = warm;
        if Instant::now() < self.deadline {
            let spec = &self.setup.spec;
            match plan_milp(spec, &self.formula, self.setup.dynamics.as_ref(), &self.history, x, &self.config) {
                Ok(p) => {
                    self.solves += 1;
                    self.nodes += p.nodes.unwrap_or(0);
                    self.iterations += p.simplex_iterations.unwrap_or(0);
                    self.last_note = Some(milp_note(self.setup, &p));
                    controls = p.controls;
                }
                Err(e) => {
                    self.failures += 1;
                    self.last_error = Some(e.to_string());
                }
            }
        } else {
            self.skipped += 1;
        }
        Plan {
            controls,
            states: Vec::new(),
            weights: Vec::new(),
            t_star: None,
            iterations: 0,
            weight: f64::NAN,
            satisfied: false,
            after: After::RunAll,
            plateau_steps: 0,
            score: None,
        }
    }
    fn observe(&mut self, x: &[f64]) -> Result<(), crate::planner::PlanError> {
        self.history.extend_from_slice(x);
        Ok(())
    }
}

pub(super) fn milp_closed(setup: &Setup, budget: &Budget) -> Result<(ClosedLoop, f64, Value), String> {
    if !setup.dynamics.is_affine() {
        return Err(format!("the {} model is not affine, so it has no MILP encoding", setup.dynamics.name()));
    }
    let config = mpc_config(setup);
    let mut env = environment(setup).map_err(|e| e.to_string())?;
    let started = Instant::now();
    let mut planner = MilpReplanner {
        setup,
        formula: setup.checked.nnf(),
        config: milp_config(setup, config.solve.horizon, budget.milp_step),
        history: Vec::new(),
        deadline: started + budget.milp_closed_total,
        solves: 0,
        failures: 0,
        skipped: 0,
        nodes: 0,
        iterations: 0,
        last_note: None,
        last_error: None,
    };
    let run = receding_horizon(&mut planner, &setup.scenario.model.x0, env.as_mut(), &config, &mut |_| {})
        .map_err(|e| e.to_string())?;
    let wall = started.elapsed().as_secs_f64() * 1e3;
    let solved_ms: f64 = run.step_ms.iter().take(planner.solves + planner.failures).sum();
    let extra = json!({
        "solver": planner.config.solver.name(),
        "solves": planner.solves,
        "failed_solves": planner.failures,
        "steps_without_solve": planner.skipped,
        "nodes": planner.nodes,
        "simplex_iterations": planner.iterations,
        "ms_per_solve": solved_ms / (planner.solves + planner.failures).max(1) as f64,
        "time_limit_per_solve_s": budget.milp_step.as_secs_f64(),
        "budget_s": budget.milp_closed_total.as_secs_f64(),
        "model": planner.last_note,
        "last_error": planner.last_error,
    });
    Ok((run, wall, extra))
}
