//! Sweeps: one scenario planned from many initial states, each by the open-loop
//! portfolio on one thread, and the summary of all of them. `specc sweep` and Python's
//! `specc.sweep` (whose starts may be planned in other processes, then summed up here)
//! share it, so that both report the same fields the same way.

use std::time::Instant;

use rayon::prelude::*;
use serde_json::{json, Value};

use super::{open_from, rho, ScenarioError, Setup};

/// What one start of a sweep came to.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPoint {
    /// The initial state planned from.
    pub x0: Vec<f64>,
    /// The plan's outcome, or why this start could not be planned (a predicate with no
    /// value where the plan went, a state that overflowed): the other starts go on.
    pub outcome: Result<PointOutcome, String>,
    /// Wall time of this start's portfolio, milliseconds.
    pub wall_ms: f64,
}

/// A planned start.
#[derive(Clone, Debug, PartialEq)]
pub struct PointOutcome {
    /// Whether the plan's trajectory is accepted.
    pub satisfied: bool,
    /// The first step at which the plan is accepted (semantics.md section 4).
    pub t_star: Option<usize>,
    /// STL robustness of the plan's trajectory; infinite when no bounded sub-formula
    /// decides it.
    pub robustness: f64,
    /// The portfolio's winning start (`configured`, `guided 2`, ...).
    pub start: String,
}

impl SweepPoint {
    /// Planned and satisfied; a start that could not be planned is not.
    pub fn satisfied(&self) -> bool {
        matches!(&self.outcome, Ok(o) if o.satisfied)
    }
}

/// Why a start cannot be planned at all: the wrong number of components or a value
/// that is not a finite number. Checked for every start before any is planned.
pub fn check_x0(setup: &Setup, index: usize, x0: &[f64]) -> Result<(), ScenarioError> {
    let n = setup.dynamics.state_dim();
    if x0.len() != n {
        return Err(ScenarioError::message(format!(
            "start {index} has {} components; the {} model's state is ({})",
            x0.len(),
            setup.dynamics.name(),
            setup.dynamics.state_names().join(", ")
        )));
    }
    if let Some((k, v)) = x0.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        let name = setup.dynamics.state_names().get(k).cloned().unwrap_or_default();
        return Err(ScenarioError::message(format!("start {index}: {name} = {v} is not a finite number")));
    }
    Ok(())
}

/// Plans one start with the scenario's portfolio on one thread.
pub fn plan_point(setup: &Setup, x0: &[f64]) -> SweepPoint {
    let started = Instant::now();
    let outcome = open_from(setup, x0, 1).map(|(outcome, portfolio)| {
        let robustness = rho(&setup.checked, &setup.spec, &outcome.plan.states, setup.dynamics.state_dim());
        PointOutcome {
            satisfied: outcome.plan.satisfied,
            t_star: outcome.plan.t_star,
            robustness,
            start: portfolio.winner.label(),
        }
    });
    SweepPoint {
        x0: x0.to_vec(),
        outcome: outcome.map_err(|e| e.to_string()),
        wall_ms: started.elapsed().as_secs_f64() * 1e3,
    }
}

/// Plans every start, spread over `threads` workers (0: every core), in the order
/// given; `done` is told after each start. The starts are checked first, so a wrong
/// one plans none.
pub fn plan_points(
    setup: &Setup,
    starts: &[Vec<f64>],
    threads: usize,
    done: &(dyn Fn() + Sync),
) -> Result<Vec<SweepPoint>, ScenarioError> {
    for (i, x0) in starts.iter().enumerate() {
        check_x0(setup, i, x0)?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| ScenarioError::message(format!("error: cannot start {threads} threads: {e}")))?;
    Ok(pool.install(|| {
        starts
            .par_iter()
            .map(|x0| {
                // Cancelled: the starts not begun are not planned (their error says
                // so); the caller throws the sweep away.
                if setup.cancel.is_cancelled() {
                    return SweepPoint { x0: x0.clone(), outcome: Err("cancelled".into()), wall_ms: 0.0 };
                }
                let point = plan_point(setup, x0);
                done();
                point
            })
            .collect()
    }))
}

/// The q-quantile (nearest rank) of sorted values.
fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    Some(sorted[i])
}

/// min, p10, median, p90, max and count of the finite values (null when none).
pub fn quantiles(mut values: Vec<f64>) -> Value {
    values.retain(|x| x.is_finite());
    values.sort_by(f64::total_cmp);
    let q = |p| quantile(&values, p).map_or(Value::Null, |x| json!(x));
    json!({"min": q(0.0), "p10": q(0.1), "median": q(0.5), "p90": q(0.9), "max": q(1.0), "count": values.len()})
}

/// What `specc sweep --json` prints: the spec, counts, t* and robustness quantiles
/// over the planned starts, the sweep's wall time and every start's row. A start that
/// could not be planned counts as not satisfied and its row says why (`"error"`).
pub fn summary(spec: &str, points: &[SweepPoint], wall_ms: f64) -> Value {
    let satisfied = points.iter().filter(|p| p.satisfied()).count();
    let failed = points.iter().filter(|p| p.outcome.is_err()).count();
    let planned = || points.iter().filter_map(|p| p.outcome.as_ref().ok());
    let finite = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
    let rows: Vec<Value> = points
        .iter()
        .map(|p| match &p.outcome {
            Ok(o) => json!({
                "x0": p.x0, "satisfied": o.satisfied, "t_star": o.t_star, "robustness": finite(o.robustness),
                "start": o.start, "wall_ms": p.wall_ms,
            }),
            Err(e) => json!({
                "x0": p.x0, "satisfied": false, "t_star": null, "robustness": null, "start": null,
                "wall_ms": p.wall_ms, "error": e,
            }),
        })
        .collect();
    json!({
        "spec": spec,
        "points": points.len(),
        "satisfied": satisfied,
        "satisfied_fraction": satisfied as f64 / points.len().max(1) as f64,
        "failed": failed,
        "t_star": quantiles(planned().filter_map(|o| o.t_star.map(|t| t as f64)).collect()),
        "robustness": quantiles(planned().map(|o| o.robustness).collect()),
        "wall_ms": wall_ms,
        "results": rows,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_by_nearest_rank() {
        let v: Vec<f64> = (0..=10).map(f64::from).collect();
        assert_eq!((quantile(&v, 0.0), quantile(&v, 0.5), quantile(&v, 0.9)), (Some(0.0), Some(5.0), Some(9.0)));
        assert_eq!(quantile(&[], 0.5), None);
        let q = quantiles(vec![f64::INFINITY, 3.0, f64::NAN, 1.0]);
        assert_eq!((q["min"].as_f64(), q["max"].as_f64(), q["count"].as_u64()), (Some(1.0), Some(3.0), Some(2)));
    }

    #[test]
    fn a_failed_start_counts_as_not_satisfied_and_says_why() {
        let planned = PointOutcome { satisfied: true, t_star: Some(4), robustness: 0.25, start: "configured".into() };
        let points = vec![
            SweepPoint { x0: vec![0.0], outcome: Ok(planned), wall_ms: 2.0 },
            SweepPoint { x0: vec![1.0], outcome: Err("no value".into()), wall_ms: 1.0 },
        ];
        let s = summary("reach", &points, 3.0);
        assert_eq!((s["points"].as_u64(), s["satisfied"].as_u64(), s["failed"].as_u64()), (Some(2), Some(1), Some(1)));
        assert_eq!(s["t_star"]["count"].as_u64(), Some(1));
        assert_eq!(s["results"][1]["error"], "no value");
        assert_eq!(s["results"][0]["wall_ms"].as_f64(), Some(2.0));
    }
}
