//! What the bench's methods share: the budgets `--quick` shrinks, and what one run of
//! a method on a scene gave. Both the automaton and STL rows (`bench`) and the MILP
//! rows (`bench_milp`) produce it; the table is made from it.

use std::time::Duration;

use serde_json::{json, Value};

/// Budgets that `--quick` shrinks.
pub(crate) struct Budget {
    pub(crate) quick: bool,
    /// Closed loops are cut to this many steps.
    pub(crate) max_steps: usize,
    pub(crate) milp_open: Duration,
    pub(crate) milp_step: Duration,
    /// Wall time one MILP closed loop may take before it stops re-solving.
    pub(crate) milp_closed_total: Duration,
}

/// What one method did on one scene.
#[derive(Clone, Debug)]
pub(crate) struct Ran {
    pub(crate) t_star: Option<usize>,
    pub(crate) iterations: usize,
    pub(crate) satisfied: bool,
    pub(crate) robustness: f64,
    /// Per iteration (open loop) or per control step (closed loop), or per solve.
    pub(crate) ms_each: f64,
    pub(crate) wall_ms: f64,
    pub(crate) extra: Value,
}

pub(crate) fn finite(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}
