//! `specc._specc`: the native half of the Python package. It turns Python values into
//! the core's types and back, releases the GIL around every computation, and spreads
//! batches of trajectories over cores; the pure-Python `specc` package above it holds
//! the documented API.

mod arrays;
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
    m.add_function(wrap_pyfunction!(spec::compile_source, m)?)?;
    m.add_function(wrap_pyfunction!(spec::load_json, m)?)?;
    m.add_function(wrap_pyfunction!(spec::restore, m)?)?;
    m.add_function(wrap_pyfunction!(arrays::default_threads, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_task, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_run, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_summary, m)?)?;
    m.add("SpecError", m.py().get_type::<SpecError>())?;
    m.add("SpecWarning", m.py().get_type::<SpecWarning>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
