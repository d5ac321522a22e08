//! The solver back ends: microlp through its own interface (for its counters), HiGHS
//! through its own model with `--features highs`.

use std::time::Instant;

use good_lp::{Constraint, Expression, ProblemVariables};

use super::model::Model;
use super::{MilpConfig, MilpError, MilpSolver};

pub(super) struct Solved {
    pub(super) controls: Vec<f64>,
    pub(super) objective: f64,
    pub(super) bound: Option<f64>,
    pub(super) gap: Option<f64>,
    pub(super) optimal: bool,
    pub(super) status: String,
    pub(super) nodes: Option<u64>,
    pub(super) iterations: Option<u64>,
    pub(super) ms: f64,
}

/// Both solvers report values by the variables' creation index (`u_index`).
pub(super) fn solve(
    model: Model,
    objective: Expression,
    u_index: &[usize],
    config: &MilpConfig,
) -> Result<Solved, MilpError> {
    let Model { vars, constraints, .. } = model;
    match config.solver {
        MilpSolver::MicroLp => solve_microlp(vars, constraints, objective, u_index, config),
        #[cfg(feature = "highs")]
        MilpSolver::Highs => solve_highs(vars, constraints, objective, u_index, config),
    }
}

fn with_constraints<M: good_lp::SolverModel>(mut model: M, constraints: Vec<Constraint>) -> M {
    for c in constraints {
        model.add_constraint(c);
    }
    model
}

fn solve_microlp(
    vars: ProblemVariables,
    constraints: Vec<Constraint>,
    objective: Expression,
    u_index: &[usize],
    config: &MilpConfig,
) -> Result<Solved, MilpError> {
    let problem = with_constraints(vars.maximise(objective).using(good_lp::microlp), constraints);
    let mut options = microlp::SolveOptions::default();
    options.time_limit = config.time_limit;
    options.mip_gap = config.mip_gap;
    let started = Instant::now();
    let outcome = problem.as_inner().solve_with(options).map_err(|e| MilpError::solver(format!("microlp: {e}")))?;
    let ms = started.elapsed().as_secs_f64() * 1e3;
    let stats = outcome.stats();
    let reason = format!("{:?}", outcome.termination_reason());
    let optimal = outcome.is_optimal();
    let solution = outcome.into_solution().map_err(|_| {
        MilpError::solver(format!("microlp stopped ({reason}) after {ms:.0} ms before it found any feasible plan"))
    })?;
    let values: Vec<f64> = solution.iter().map(|(_, v)| v).collect();
    Ok(Solved {
        controls: u_index.iter().map(|&i| values[i]).collect(),
        objective: solution.objective(),
        bound: stats.best_bound,
        gap: stats.gap,
        optimal,
        status: reason,
        nodes: Some(stats.nodes_solved),
        iterations: Some(stats.lp_iterations),
        ms,
    })
}

#[cfg(feature = "highs")]
fn solve_highs(
    vars: ProblemVariables,
    constraints: Vec<Constraint>,
    objective: Expression,
    u_index: &[usize],
    config: &MilpConfig,
) -> Result<Solved, MilpError> {
    use highs::HighsModelStatus as Status;
    let problem = with_constraints(vars.maximise(objective).using(good_lp::highs), constraints);
    // Solved through HiGHS's own model so that its counters can be read.
    let mut model = problem.try_into_inner().map_err(|e| MilpError::solver(format!("highs: {e}")))?;
    model.make_quiet();
    if let Some(t) = config.time_limit {
        model.set_option("time_limit", t.as_secs_f64());
    }
    model.set_option("mip_rel_gap", config.mip_gap);
    model.set_option("threads", 1);
    let started = Instant::now();
    let solved = model.try_solve().map_err(|e| MilpError::solver(format!("highs: {e:?}")))?;
    let ms = started.elapsed().as_secs_f64() * 1e3;
    let status = solved.status();
    let found =
        matches!(status, Status::Optimal | Status::ReachedTimeLimit | Status::ObjectiveBound | Status::ObjectiveTarget)
            && solved.int_info_value(c"primal_solution_status").is_ok_and(|s| s == 2);
    if !found {
        return Err(MilpError::solver(format!("highs stopped ({status:?}) after {ms:.0} ms without a feasible plan")));
    }
    let values = solved.get_solution();
    let columns = values.columns();
    Ok(Solved {
        controls: u_index.iter().map(|&i| columns[i]).collect(),
        objective: solved.objective_value(),
        bound: solved.double_info_value(c"mip_dual_bound").ok(),
        gap: Some(solved.mip_gap()),
        optimal: matches!(status, Status::Optimal),
        status: format!("{status:?}"),
        nodes: None,
        iterations: Some(solved.simplex_iteration_count().max(0) as u64),
        ms,
    })
}
