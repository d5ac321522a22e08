//! `specc._specc`: the native half of the Python package. It turns Python values into
//! the core's types and back, releases the GIL around every computation, and spreads
//! batches of trajectories over cores; the pure-Python `specc` package above it holds
//! the documented API.

mod arrays;
mod calls;
mod load;
mod regions;
mod scenario;
mod spec;
mod sweep;
mod track;

use pyo3::prelude::*;

pyo3::create_exception!(
    _specc,
    SpecError,
    pyo3::exceptions::PyValueError,
    "A spec source that does not parse, check or compile, or a compiled document that does not load. \
     The message is the full diagnostic, with FILE:LINE:COLUMN where the error has a place."
);

pyo3::create_exception!(
    _specc,
    SpecWarning,
    pyo3::exceptions::PyUserWarning,
    "A spec that compiles but is almost surely not what was meant (docs/language.md's W codes: \
     a spec no trace or every trace satisfies, a pred no state or every state satisfies)."
);

pyo3::create_exception!(
    _specc,
    InternalError,
    pyo3::exceptions::PyRuntimeError,
    "A bug in specc: the native code failed an invariant it relies on (a Rust panic). The message \
     names the invariant; the call's inputs were left as they were. Please report it."
);

/// `py.detach(work)` with the last line of defence: a panic in `work` (a bug in specc)
/// becomes an `InternalError` naming it, an `Exception`, not pyo3's `PanicException`,
/// which `except Exception` does not catch. The work holds no Python objects, so
/// nothing it leaves half done is seen again.
pub(crate) fn detach<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    F: FnOnce() -> T + Send,
    T: Send,
{
    py.detach(|| std::panic::catch_unwind(std::panic::AssertUnwindSafe(work))).map_err(internal)
}

fn internal(payload: Box<dyn std::any::Any + Send>) -> PyErr {
    let what = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".to_string());
    InternalError::new_err(format!("internal error in specc (please report it): {what}"))
}

/// How often a long call looks for Ctrl-C.
const SIGNAL_POLL: std::time::Duration = std::time::Duration::from_millis(50);

/// `detach` for long work (plans, sweeps, big batches), which can be interrupted: the
/// work runs on a thread of its own while this thread, the GIL released, wakes every
/// 50 ms to let Python look for signals. On Ctrl-C (any signal whose handler raises)
/// `cancel` is set, the work stops at its next look at it (an update, a start, a lane
/// group), its result is dropped and the handler's exception (`KeyboardInterrupt`) is
/// raised. Python runs signal handlers on the main thread only; called elsewhere, the
/// work runs to its end.
pub(crate) fn interruptible<T, F>(py: Python<'_>, cancel: &specc::planner::Cancel, work: F) -> PyResult<T>
where
    F: FnOnce() -> T + Send,
    T: Send,
{
    use std::sync::mpsc;
    let (tx, mut rx) = mpsc::channel();
    std::thread::scope(|scope| {
        scope.spawn(move || {
            // The receiver outlives the scope's threads, so the send cannot fail.
            let _ = tx.send(std::panic::catch_unwind(std::panic::AssertUnwindSafe(work)));
        });
        let mut interrupted: Option<PyErr> = None;
        loop {
            // The receiver goes to the wait and back: it may cross threads, not be shared.
            let (got, back) = py.detach(move || (rx.recv_timeout(SIGNAL_POLL), rx));
            rx = back;
            match got {
                Ok(outcome) => {
                    return match (interrupted, outcome) {
                        (Some(e), _) => Err(e),
                        (None, Ok(value)) => Ok(value),
                        (None, Err(payload)) => Err(internal(payload)),
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if interrupted.is_none() {
                        if let Err(e) = py.check_signals() {
                            cancel.cancel();
                            interrupted = Some(e);
                        }
                    }
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(interrupted.unwrap_or_else(|| {
                        InternalError::new_err("internal error in specc: the worker ended without a result")
                    }))
                }
            }
        }
    })
}

/// Panics inside `detach` with `message`: there so that the tests can check that a
/// panic reaches Python as `InternalError` (specc has no known panic to reach it with).
#[pyfunction]
fn _panic(py: Python<'_>, message: String) -> PyResult<()> {
    detach(py, move || -> () { panic!("{message}") })
}

/// Issues each rendered warning as a `SpecWarning` (shown once per place by Python's
/// default filter).
pub(crate) fn warn_all(py: Python<'_>, warnings: &[String]) -> PyResult<()> {
    let category = py.get_type::<SpecWarning>();
    for w in warnings {
        let text = std::ffi::CString::new(w.replace('\0', "?")).expect("NULs were replaced");
        PyErr::warn(py, &category, &text, 2)?;
    }
    Ok(())
}

#[pymodule]
fn _specc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<spec::Spec>()?;
    m.add_function(wrap_pyfunction!(load::compile_source, m)?)?;
    m.add_function(wrap_pyfunction!(load::load_json, m)?)?;
    m.add_function(wrap_pyfunction!(load::restore, m)?)?;
    m.add_function(wrap_pyfunction!(arrays::default_threads, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_task, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_run, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_summary, m)?)?;
    m.add_function(wrap_pyfunction!(_panic, m)?)?;
    m.add("SpecError", m.py().get_type::<SpecError>())?;
    m.add("SpecWarning", m.py().get_type::<SpecWarning>())?;
    m.add("InternalError", m.py().get_type::<InternalError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
