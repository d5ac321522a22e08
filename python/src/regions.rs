//! The regions a spec's preds describe, as Python dicts for `specc.plot` and for
//! anyone drawing a scene: `{"name", "kind": "box", "bounds": {component: (lo, hi)}}`
//! or `{"name", "kind": "ball", "centre": {component: c}, "radius": r}`.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use specc::automaton::CompiledSpec;
use specc::logic::region::Region;

pub(crate) fn regions<'py>(py: Python<'py>, spec: &CompiledSpec) -> PyResult<Bound<'py, PyList>> {
    let name = |i: usize| spec.state.get(i).cloned().unwrap_or_else(|| format!("x{i}"));
    let list = PyList::empty(py);
    for (pred, region) in spec.regions() {
        let d = PyDict::new(py);
        d.set_item("name", pred)?;
        let parts = PyDict::new(py);
        match region {
            Region::Box { bounds } => {
                d.set_item("kind", "box")?;
                for (i, lo, hi) in bounds {
                    parts.set_item(name(i), (lo, hi))?;
                }
                d.set_item("bounds", parts)?;
            }
            Region::Ball { centre, radius } => {
                d.set_item("kind", "ball")?;
                for (i, c) in centre {
                    parts.set_item(name(i), c)?;
                }
                d.set_item("centre", parts)?;
                d.set_item("radius", radius)?;
            }
        }
        list.append(d)?;
    }
    Ok(list)
}
