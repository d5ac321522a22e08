//! The weight vector and the automaton's run stepped together, for a batch of robots
//! at once: what an RL environment keeps of the task per step (`specc.gym`).

use specc::automaton::CompiledSpec;
use specc::operator::NamedOperator;

/// A run that has left the automaton (the rejecting sink): no accepting path is left.
pub(crate) const DEAD: i64 = -1;

/// Steps rows of `q` (each of the operator's states) and `runs` (a state's index, or
/// `DEAD`) on rows of `xs` (each of the spec's state components), into `q_out` and
/// `runs_out`. Errors name the row: a run outside the automaton, a weight of +inf, a
/// predicate with no value at x.
pub(crate) fn track(
    compiled: &CompiledSpec,
    op: &NamedOperator,
    q: &[f64],
    runs: &[i64],
    xs: &[f64],
    q_out: &mut [f64],
    runs_out: &mut [i64],
) -> Result<(), String> {
    let (states, n) = (op.num_states(), op.dim());
    let automaton = &compiled.automaton;
    let mut ws = op.workspace();
    let mut letter = vec![false; compiled.predicates.len()];
    for (b, &run) in runs.iter().enumerate() {
        let (row, x) = (&q[b * states..(b + 1) * states], &xs[b * n..(b + 1) * n]);
        if let Some(at) = row.iter().position(|v| *v == f64::INFINITY) {
            return Err(format!("q[{b}, {at}] is inf: a weight vector holds finite numbers or -inf"));
        }
        let out = &mut q_out[b * states..(b + 1) * states];
        op.step(row, x, &mut ws, out);
        if out.iter().any(|v| v.is_nan()) {
            return Err(match compiled.undefined_value(x) {
                Some(u) => format!("row {b}: {u}"),
                None => format!("row {b}: the step's weights are NaN"),
            });
        }
        runs_out[b] = if run == DEAD {
            DEAD
        } else {
            let from = usize::try_from(run).ok().and_then(|r| automaton.state(r)).ok_or_else(|| {
                format!("run[{b}] is {run}: a run is a state of the automaton (0..{states}) or -1 (left it)")
            })?;
            for (holds, p) in letter.iter_mut().zip(&compiled.predicates) {
                *holds = p.mu.eval(x) >= 0.0;
            }
            automaton.step(from, &|i| letter[i]).map_or(DEAD, |s| s.index() as i64)
        };
    }
    Ok(())
}
