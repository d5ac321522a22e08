//! Trajectory arrays from numpy: shape and value checks that name the offending
//! index, and the thread pools batches run on.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use numpy::{PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// `value` as a C-contiguous float64 array: numpy float64 arrays pass through without a
/// copy; float32 arrays, other layouts and nested lists are converted by numpy.
pub(crate) fn float_array<'py>(value: &Bound<'py, PyAny>, what: &str) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    if let Ok(array) = value.extract::<PyReadonlyArrayDyn<'py, f64>>() {
        if array.is_c_contiguous() {
            return Ok(array);
        }
    }
    let py = value.py();
    let converted = py
        .import("numpy")?
        .call_method1("ascontiguousarray", (value, "float64"))
        .map_err(|e| PyValueError::new_err(format!("{what} must be an array of numbers: {e}")))?;
    converted.extract::<PyReadonlyArrayDyn<'py, f64>>()
}

/// One trajectory `(T, n)` or a batch `(B, T, n)`, row-major, every value finite.
pub(crate) struct Trajectories<'a> {
    pub data: &'a [f64],
    /// `None` for a single trajectory (the result is a scalar, not an array).
    pub batch: Option<usize>,
    pub steps: usize,
    pub dim: usize,
}

impl Trajectories<'_> {
    /// Values of one trajectory.
    pub fn len(&self) -> usize {
        self.steps * self.dim
    }

    /// The array's shape, to give results of the same shape back.
    pub fn shape(&self) -> Vec<usize> {
        match self.batch {
            Some(b) => vec![b, self.steps, self.dim],
            None => vec![self.steps, self.dim],
        }
    }
}

/// Checks `array` as trajectories of `dim`-component states (`names` for messages).
pub(crate) fn trajectories<'a>(array: &'a PyReadonlyArrayDyn<'_, f64>, names: &[String]) -> PyResult<Trajectories<'a>> {
    let shape = array.shape();
    let dim = names.len();
    let (batch, steps, n) = match *shape {
        [t, n] => (None, t, n),
        [b, t, n] => (Some(b), t, n),
        _ => {
            let expected = format!("(T, {dim}) or (B, T, {dim}), one row per time step with the components {names:?}");
            return Err(PyValueError::new_err(format!("states must have shape {expected}; got shape {shape:?}")));
        }
    };
    if n != dim {
        return Err(PyValueError::new_err(format!(
            "states have {n} components per row but the spec's state has {dim} ({names:?}); got shape {shape:?}"
        )));
    }
    if dim == 0 {
        return Err(PyValueError::new_err("the spec reads no state component, so it has no trajectories to weigh"));
    }
    if steps == 0 {
        return Err(PyValueError::new_err(format!(
            "states hold no time step (shape {shape:?}); a trajectory has T >= 1 rows"
        )));
    }
    let data = array
        .as_slice()
        .map_err(|_| PyValueError::new_err("states must be a C-contiguous float64 array (numpy.ascontiguousarray)"))?;
    if let Some(at) = data.iter().position(|v| !v.is_finite()) {
        let (k, t) = (at % dim.max(1), at / dim.max(1));
        let place = match batch {
            Some(_) => format!("[{}, {}, {k}]", t / steps, t % steps),
            None => format!("[{t}, {k}]"),
        };
        return Err(PyValueError::new_err(format!(
            "states{place} ({}) is {}: every state value must be finite",
            names[k], data[at]
        )));
    }
    Ok(Trajectories { data, batch, steps, dim })
}

/// Checks a single state or weight vector's length and values.
pub(crate) fn vector<'a>(
    array: &'a PyReadonlyArrayDyn<'_, f64>,
    what: &str,
    len: usize,
    finite: bool,
) -> PyResult<&'a [f64]> {
    let shape = array.shape();
    if shape != [len] {
        return Err(PyValueError::new_err(format!("{what} must have shape ({len},); got shape {shape:?}")));
    }
    let data =
        array.as_slice().map_err(|_| PyValueError::new_err(format!("{what} must be a contiguous float64 array")))?;
    if finite {
        if let Some(at) = data.iter().position(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!("{what}[{at}] is {}: every value must be finite", data[at])));
        }
    } else if let Some(at) = data.iter().position(|v| v.is_nan()) {
        return Err(PyValueError::new_err(format!("{what}[{at}] is NaN")));
    }
    Ok(data)
}

/// Pools of a fixed size, built once per size and kept: building one costs more than
/// a small batch.
fn pools() -> &'static Mutex<HashMap<usize, Arc<rayon::ThreadPool>>> {
    static POOLS: OnceLock<Mutex<HashMap<usize, Arc<rayon::ThreadPool>>>> = OnceLock::new();
    POOLS.get_or_init(Default::default)
}

/// Runs `work` on `threads` threads (`None` or 0: rayon's global pool, one per core).
/// The results never depend on the count: every trajectory is computed alone.
pub(crate) fn on_threads<R: Send>(threads: Option<usize>, work: impl FnOnce() -> R + Send) -> PyResult<R> {
    let Some(k) = threads.filter(|&k| k > 0) else { return Ok(work()) };
    if k > 1024 {
        return Err(PyValueError::new_err(format!("threads = {k}: at most 1024")));
    }
    let pool = {
        let mut pools = pools().lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        match pools.get(&k) {
            Some(pool) => pool.clone(),
            None => {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(k)
                    .build()
                    .map_err(|e| PyValueError::new_err(format!("cannot start {k} threads: {e}")))?;
                pools.entry(k).or_insert(Arc::new(pool)).clone()
            }
        }
    };
    Ok(pool.install(work))
}

/// The number of threads a batch uses by default (one per core).
#[pyfunction]
pub(crate) fn default_threads() -> usize {
    rayon::current_num_threads()
}
