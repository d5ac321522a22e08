//! How a call on trajectories runs: its memory probed before any work, its
//! trajectories spread over threads, a long batch made interruptible, its results
//! handed back as a float or an array.

use numpy::PyArray1;
use pyo3::exceptions::{PyMemoryError, PyValueError};
use pyo3::prelude::*;
use rayon::prelude::*;

use specc::automaton::CompiledSpec;
use specc::logic::Nnf;
use specc::operator::{NamedOperator, BATCH_LANES};
use specc::planner::Cancel;

use crate::arrays::{on_threads, Trajectories};

/// A float for one trajectory, an array of `B` for a batch.
/// A NaN weight means a predicate had no value on that trajectory: a ValueError that
/// names the trajectory (in a batch), the predicate, the step and the state.
pub(crate) fn defined(spec: &CompiledSpec, weights: &[f64], t: &Trajectories) -> PyResult<()> {
    let Some(k) = weights.iter().position(|w| w.is_nan()) else { return Ok(()) };
    let which = if t.batch.is_some() { format!("trajectory {k}: ") } else { String::new() };
    let undefined = t.data.chunks(t.len().max(1)).nth(k).and_then(|xs| spec.undefined_value(xs));
    Err(PyValueError::new_err(match undefined {
        Some(u) => format!("{which}{u}"),
        None => format!("{which}the weight is NaN"),
    }))
}

/// Whether `bytes` can be allocated now: asked of the allocator (and freed at once),
/// since Rust aborts the process on a failed allocation and a Python caller should get
/// a MemoryError it can handle instead.
fn can_allocate(bytes: u128) -> bool {
    usize::try_from(bytes).is_ok_and(|b| Vec::<u8>::new().try_reserve_exact(b).is_ok())
}

/// Raises MemoryError, before any work, when the scratch a call needs cannot be had:
/// `in_flight` trajectories of `steps` steps at once (lane groups on every worker),
/// besides `output` result values (`can_allocate`). The probe asks for twice the
/// operator's estimate (the tape's adjoint rows and the allocator's rounding are not
/// in it) and frees it at once.
pub(crate) fn room_for(op: &NamedOperator, steps: usize, in_flight: usize, output: usize) -> PyResult<()> {
    let bytes = 2 * op.workspace_bytes_per_step() as u128 * steps as u128 * in_flight as u128 + 8 * output as u128;
    if can_allocate(bytes) {
        return Ok(());
    }
    Err(PyMemoryError::new_err(format!(
        "weighing trajectories of {steps} steps needs about {:.1} GB of scratch ({in_flight} at once), which cannot \
         be allocated: use shorter trajectories, smaller batches or fewer threads",
        bytes as f64 / 1e9
    )))
}

/// The monitor keeps a signal of `steps` values per predicate and per formula node
/// (each shared node once) while it walks a trajectory; `in_flight` trajectories at
/// once. Probed as `room_for` does, so that a trace too long raises MemoryError.
pub(crate) fn signals_fit(formula: &Nnf, predicates: usize, steps: usize, in_flight: usize) -> PyResult<()> {
    let signals = predicates as u128 + formula.distinct_nodes() as u128;
    let bytes = 8 * signals * steps as u128 * in_flight as u128;
    if can_allocate(bytes) {
        return Ok(());
    }
    Err(PyMemoryError::new_err(format!(
        "the robustness of trajectories of {steps} steps needs about {:.1} GB of signals ({in_flight} at once, \
         {signals} signals each), which cannot be allocated: use shorter trajectories or fewer threads",
        bytes as f64 / 1e9
    )))
}

/// Trajectories in flight at once in a batch call: a lane group per worker.
pub(crate) fn in_flight(t: &Trajectories, threads: Option<usize>) -> usize {
    match t.batch {
        None => 1,
        Some(b) => {
            let workers = threads.filter(|&k| k > 0).unwrap_or_else(rayon::current_num_threads);
            b.min(BATCH_LANES * workers)
        }
    }
}

pub(crate) fn scalar_or_batch<'py>(py: Python<'py>, values: Vec<f64>, batched: bool) -> PyResult<Bound<'py, PyAny>> {
    if batched {
        Ok(PyArray1::from_vec(py, values).into_any())
    } else {
        Ok(values[0].into_pyobject(py)?.into_any())
    }
}

/// Samples (trajectories x steps) past which a call may be interrupted: about 10 ms of
/// weighing phi1; a call shorter than that does not pay for the watching thread.
const LONG_CALL: usize = 200_000;

/// `interruptible` for a batch of `t` worth watching, plain `detach` otherwise.
pub(crate) fn long_or_short<T: Send>(
    py: Python<'_>,
    t: &Trajectories,
    cancel: &Cancel,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    if t.batch.is_some() && t.data.len() / t.dim.max(1) > LONG_CALL {
        crate::interruptible(py, cancel, work)
    } else {
        crate::detach(py, work)
    }
}

/// Runs `each` on every trajectory of `t` in parallel, results in order. A single
/// trajectory runs on the calling thread: handing it to a pool costs a wake-up, which
/// is more than weighing it.
pub(crate) fn per_trajectory<T: Send>(
    t: &Trajectories,
    threads: Option<usize>,
    each: impl Fn(&[f64]) -> T + Sync + Send,
) -> PyResult<Vec<T>> {
    if t.batch.is_none() {
        return Ok(vec![each(t.data)]);
    }
    on_threads(threads, || t.data.par_chunks(t.len()).map(each).collect())
}
