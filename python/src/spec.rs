//! `Spec`: one compiled spec with its weights, gradients, verdicts and robustness over
//! numpy trajectories, its exports, and pickling through the compiled JSON.

use std::sync::{Arc, Mutex};

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use rayon::prelude::*;

use specc::automaton::{export, CompiledSpec};
use specc::logic::Nnf;
use specc::operator::{NamedOperator, BATCH_LANES};
use specc::planner::Cancel;
use specc::semiring::SemiringName;

use crate::arrays::{float_array, on_threads, trajectories, vector};
use crate::calls::{defined, in_flight, long_or_short, per_trajectory, room_for, scalar_or_batch, signals_fit};
use crate::load::{load_json, Origin};
use crate::SpecError;

/// An operator's cache key: the semiring, then tau's and the margin's bits.
type OperatorKey = (SemiringName, u64, u64);

pub(crate) struct Inner {
    pub(crate) compiled: CompiledSpec,
    /// The formula's normal form, for `robustness`; `None` for a spec loaded from
    /// compiled JSON, which holds the automaton only.
    pub(crate) formula: Option<Nnf>,
    pub(crate) origin: Option<Origin>,
    /// Operators built so far, by (semiring, tau bits, margin bits): building one
    /// costs more than weighing a short trajectory.
    pub(crate) operators: Mutex<Vec<(OperatorKey, Arc<NamedOperator>)>>,
}

/// A compiled spec. Made by `specc.compile` or `Spec.from_json`; immutable, shared
/// freely between threads, and picklable.
#[pyclass(frozen, module = "specc._specc", name = "Spec")]
pub(crate) struct Spec {
    pub(crate) inner: Arc<Inner>,
}

pub(crate) fn spec_error(message: String) -> PyErr {
    SpecError::new_err(message)
}

pub(crate) fn wrap(inner: Inner) -> Spec {
    Spec { inner: Arc::new(inner) }
}

fn semiring(name: &str, tau: f64, margin: f64) -> PyResult<SemiringName> {
    let parsed: SemiringName = name.parse().map_err(|e| PyValueError::new_err(format!("{e}")))?;
    if !(tau.is_finite() && tau > 0.0) {
        return Err(PyValueError::new_err(format!("tau = {tau}: the temperature must be a finite number > 0")));
    }
    if !(margin.is_finite() && margin >= 0.0) {
        return Err(PyValueError::new_err(format!("margin = {margin}: the margin must be a finite number >= 0")));
    }
    Ok(parsed)
}

impl Inner {
    fn operator(&self, name: SemiringName, tau: f64, margin: f64) -> Arc<NamedOperator> {
        // Soft-max-plus alone reads tau.
        let tau = if name == SemiringName::SoftMaxPlus { tau } else { 0.0 };
        let key = (name, tau.to_bits(), margin.to_bits());
        let mut cache = self.operators.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        if let Some((_, op)) = cache.iter().find(|(k, _)| *k == key) {
            return op.clone();
        }
        let op = Arc::new(NamedOperator::new(&self.compiled, name, tau, margin));
        cache.push((key, op.clone()));
        op
    }

    /// The states as float64 and the operator the options name, both checked.
    fn weighing<'py>(
        &self,
        states: &Bound<'py, PyAny>,
        semiring: &str,
        tau: f64,
        margin: f64,
    ) -> PyResult<(PyReadonlyArrayDyn<'py, f64>, Arc<NamedOperator>)> {
        let name = self::semiring(semiring, tau, margin)?;
        Ok((float_array(states, "states")?, self.operator(name, tau, margin)))
    }

    fn accepts(&self, xs: &[f64]) -> bool {
        let from = Some(self.compiled.automaton.initial());
        specc::planner::Acceptance::once(&self.compiled, from, self.compiled.state.len(), xs)
    }

    fn robustness(&self, formula: &Nnf, xs: &[f64]) -> f64 {
        let dim = self.compiled.state.len().max(1);
        let mu: Vec<Vec<f64>> =
            self.compiled.predicates.iter().map(|p| xs.chunks(dim).map(|x| p.mu.eval(x)).collect()).collect();
        if mu.iter().flatten().any(|v| v.is_nan()) {
            return f64::NAN; // no robustness: `defined` says where
        }
        specc::monitor::robustness(formula, &mu, xs.len() / dim)[0]
    }
}

#[pymethods]
impl Spec {
    /// The spec's name (`spec NAME = ...`).
    #[getter]
    fn name(&self) -> &str {
        &self.inner.compiled.name
    }

    /// Names of the state components, the columns of a trajectory.
    #[getter]
    fn state(&self) -> Vec<String> {
        self.inner.compiled.state.clone()
    }

    /// The atomic predicates p0, p1, ... in order, each in the spec's words (`x >= 0.0`:
    /// one side of `x in [0.0, 0.9]`).
    #[getter]
    fn predicates(&self) -> Vec<String> {
        self.inner.compiled.predicates.iter().map(|p| p.holds.clone()).collect()
    }

    /// Automaton states (the rejecting sink left out).
    #[getter]
    fn num_states(&self) -> usize {
        self.inner.compiled.automaton.num_states()
    }

    /// Automaton transitions with a guard.
    #[getter]
    fn num_transitions(&self) -> usize {
        self.inner.compiled.automaton.num_transitions()
    }

    /// "realisable" or "independent" (semantics.md section 1).
    #[getter]
    fn alphabet(&self) -> &'static str {
        self.inner.compiled.automaton.alphabet().name()
    }

    /// Products of predicate literals no state satisfies, read by name (`x < 0.0 & x > 0.9`,
    /// `y >= 0.8 & blue`).
    #[getter]
    fn exclusions(&self) -> Vec<String> {
        let reader = self.inner.compiled.reader();
        self.inner.compiled.automaton.exclusions().iter().map(|c| reader.product(c)).collect()
    }

    /// Whether `robustness` is available: specs loaded from compiled JSON carry the
    /// automaton, not the formula.
    #[getter]
    fn has_formula(&self) -> bool {
        self.inner.formula.is_some()
    }

    /// The compiled JSON document of this spec alone (`specc-compiled/1`; `/2` when
    /// its predicates share large expressions, `/3` when a guard is factored, `/4`
    /// when transitions share long Blake forms; docs/compiled-format.md).
    fn to_json(&self) -> String {
        export::to_json_text(std::slice::from_ref(&self.inner.compiled))
    }

    /// The regions its preds describe, to draw the scene: a dict per box
    /// (`bounds`: component -> (lo, hi)) or ball (`centre`: component -> c, `radius`).
    fn regions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyList>> {
        crate::regions::regions(py, &self.inner.compiled)
    }

    /// Graphviz DOT of the automaton.
    fn to_dot(&self) -> String {
        export::to_dot(&self.inner.compiled)
    }

    /// The HOA format of the automaton.
    fn to_hoa(&self) -> String {
        export::to_hoa(&self.inner.compiled)
    }

    /// The listing of `specc compile --emit text`.
    fn to_text(&self) -> String {
        export::to_text(&self.inner.compiled)
    }

    /// The automaton weight of each trajectory.
    ///
    /// Under `max-plus` (and `max-min`) a weight of 0 means accepted, below 0 how far
    /// from it. Under `soft-max-plus` the sign means nothing: max-plus <= soft <=
    /// max-plus + tau ln(number of accepting paths), and that count grows with the
    /// horizon (a rejected trajectory of 500 steps can weigh +80 at tau 0.1). Use
    /// `accepts` for the verdict.
    #[pyo3(signature = (states, semiring = "max-plus", tau = 0.05, margin = 0.0, threads = None))]
    fn weight<'py>(
        &self,
        py: Python<'py>,
        states: &Bound<'py, PyAny>,
        semiring: &str,
        tau: f64,
        margin: f64,
        threads: Option<usize>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (states, op) = self.inner.weighing(states, semiring, tau, margin)?;
        let t = trajectories(&states, &self.inner.compiled.state)?;
        room_for(&op, t.steps, in_flight(&t, threads), t.data.len() / t.len())?;
        let q0 = op.initial_weights();
        let cancel = Cancel::new();
        let weights = long_or_short(py, &t, &cancel, || {
            if t.batch.is_none() {
                return Ok(vec![op.weight(&q0, t.data, &mut op.workspace())]);
            }
            // Threads take groups of BATCH_LANES trajectories, which step together.
            let group = BATCH_LANES * t.len();
            on_threads(threads, || {
                let mut weights = vec![0.0; t.data.len() / t.len()];
                weights.par_chunks_mut(BATCH_LANES).zip(t.data.par_chunks(group)).for_each_init(
                    || op.batch_workspace(),
                    |ws, (w, xs)| {
                        if !cancel.is_cancelled() {
                            op.weight_batch(&q0, xs, t.steps, ws, w)
                        }
                    },
                );
                weights
            })
        })??;
        defined(&self.inner.compiled, &weights, &t)?;
        scalar_or_batch(py, weights, t.batch.is_some())
    }

    /// The weight and its gradient with respect to every state value (same shape).
    ///
    /// As for `weight`: under `soft-max-plus` the weight's sign says nothing about
    /// acceptance (it lies between max-plus and max-plus + tau ln(accepting paths)).
    #[pyo3(signature = (states, semiring = "max-plus", tau = 0.05, margin = 0.0, threads = None))]
    fn weight_and_grad<'py>(
        &self,
        py: Python<'py>,
        states: &Bound<'py, PyAny>,
        semiring: &str,
        tau: f64,
        margin: f64,
        threads: Option<usize>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let (states, op) = self.inner.weighing(states, semiring, tau, margin)?;
        let t = trajectories(&states, &self.inner.compiled.state)?;
        room_for(&op, t.steps, in_flight(&t, threads), t.data.len())?;
        let q0 = op.initial_weights();
        let cancel = Cancel::new();
        let (weights, grad) = long_or_short(py, &t, &cancel, || {
            if t.batch.is_none() {
                let mut grad = vec![0.0; t.data.len()];
                let w = op.weight_gradient(&q0, t.data, &mut op.workspace(), &mut grad);
                return Ok((vec![w], grad));
            }
            let group = BATCH_LANES * t.len();
            on_threads(threads, || {
                let mut grad = vec![0.0; t.data.len()];
                let mut weights = vec![0.0; t.data.len() / t.len()];
                weights
                    .par_chunks_mut(BATCH_LANES)
                    .zip(grad.par_chunks_mut(group))
                    .zip(t.data.par_chunks(group))
                    .for_each_init(
                        || op.batch_workspace(),
                        |ws, ((w, g), xs)| {
                            if !cancel.is_cancelled() {
                                op.weight_gradient_batch(&q0, xs, t.steps, ws, w, g)
                            }
                        },
                    );
                (weights, grad)
            })
        })??;
        defined(&self.inner.compiled, &weights, &t)?;
        let grad = ArrayD::from_shape_vec(IxDyn(&t.shape()), grad)
            .expect("the gradient has the states' shape")
            .into_pyarray(py);
        PyTuple::new(py, [scalar_or_batch(py, weights, t.batch.is_some())?, grad.into_any()])
    }

    /// The automaton's verdict on each trajectory (a predicate holds where mu >= 0).
    #[pyo3(signature = (states, threads = None))]
    fn accepts<'py>(
        &self,
        py: Python<'py>,
        states: &Bound<'py, PyAny>,
        threads: Option<usize>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let states = float_array(states, "states")?;
        let t = trajectories(&states, &self.inner.compiled.state)?;
        let inner = &*self.inner;
        let verdicts = crate::detach(py, || per_trajectory(&t, threads, |xs| inner.accepts(xs)))??;
        if t.batch.is_some() {
            Ok(PyArray1::from_vec(py, verdicts).into_any())
        } else {
            Ok(pyo3::types::PyBool::new(py, verdicts[0]).to_owned().into_any())
        }
    }

    /// STL robustness at time 0 of each trajectory (the monitor, rtamt's semantics).
    #[pyo3(signature = (states, threads = None))]
    fn robustness<'py>(
        &self,
        py: Python<'py>,
        states: &Bound<'py, PyAny>,
        threads: Option<usize>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let formula = self.inner.formula.as_ref().ok_or_else(|| {
            PyValueError::new_err(format!(
                "spec {} was loaded from compiled JSON, which holds the automaton and not the formula: compile it from source for robustness",
                self.inner.compiled.name
            ))
        })?;
        let states = float_array(states, "states")?;
        let t = trajectories(&states, &self.inner.compiled.state)?;
        signals_fit(formula, self.inner.compiled.predicates.len(), t.steps, in_flight(&t, threads))?;
        let inner = &*self.inner;
        let rho = crate::detach(py, || per_trajectory(&t, threads, |xs| inner.robustness(formula, xs)))??;
        defined(&self.inner.compiled, &rho, &t)?;
        scalar_or_batch(py, rho, t.batch.is_some())
    }

    /// The weight vector before any step: one at the initial state, zero elsewhere.
    #[pyo3(signature = (semiring = "max-plus", tau = 0.05, margin = 0.0))]
    fn start<'py>(
        &self,
        py: Python<'py>,
        semiring: &str,
        tau: f64,
        margin: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let op = self.inner.operator(self::semiring(semiring, tau, margin)?, tau, margin);
        Ok(PyArray1::from_vec(py, op.initial_weights()))
    }

    /// One step of the memoised recursion, q' = q^T A(x): all that MPC keeps.
    #[pyo3(signature = (q, x, semiring = "max-plus", tau = 0.05, margin = 0.0))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        x: &Bound<'py, PyAny>,
        semiring: &str,
        tau: f64,
        margin: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let op = self.inner.operator(self::semiring(semiring, tau, margin)?, tau, margin);
        let (q, x) = (float_array(q, "q")?, float_array(x, "x")?);
        let q = vector(&q, "q", op.num_states(), false)?;
        // A weight is at most what the semiring's sums can reach, never +inf; -inf
        // (a state the run cannot be in) is a weight.
        if let Some(at) = q.iter().position(|v| *v == f64::INFINITY) {
            return Err(PyValueError::new_err(format!("q[{at}] is inf: a weight vector holds finite numbers or -inf")));
        }
        let x = vector(&x, "x", op.dim(), true)?;
        let mut out = vec![0.0; q.len()];
        op.step(q, x, &mut op.workspace(), &mut out);
        // As `weight` does: a predicate with no value at x is an error naming it.
        if out.iter().any(|v| v.is_nan()) {
            let compiled = &self.inner.compiled;
            return Err(PyValueError::new_err(match compiled.undefined_value(x) {
                Some(u) => u.to_string(),
                None => "the step's weights are NaN".to_string(),
            }));
        }
        Ok(PyArray1::from_vec(py, out))
    }

    /// The weight vector and the automaton's run stepped together on x: q' = q^T A(x)
    /// and the run's next state (-1 once it has left the automaton: no accepting path
    /// is left). One robot (`q` (S,), `run` an int, `x` (n,)) or a batch (`q` (B, S),
    /// `run` (B,), `x` (B, n)) in one call.
    #[pyo3(signature = (q, run, x, semiring = "max-plus", tau = 0.05, margin = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn track<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        run: &Bound<'py, PyAny>,
        x: &Bound<'py, PyAny>,
        semiring: &str,
        tau: f64,
        margin: f64,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let op = self.inner.operator(self::semiring(semiring, tau, margin)?, tau, margin);
        let (q, x) = (float_array(q, "q")?, float_array(x, "x")?);
        let (states, n) = (op.num_states(), op.dim());
        let single = q.shape().len() == 1;
        let batch = if single { 1 } else { q.shape().first().copied().unwrap_or(0) };
        let (q_shape, x_shape) = if single { (vec![states], vec![n]) } else { (vec![batch, states], vec![batch, n]) };
        if q.shape() != q_shape.as_slice() || x.shape() != x_shape.as_slice() {
            return Err(PyValueError::new_err(format!(
                "q and x must have shapes ({states},) and ({n},), or (B, {states}) and (B, {n}); got {:?} and {:?}",
                q.shape(),
                x.shape()
            )));
        }
        let runs: Vec<i64> = if single {
            vec![run.extract::<i64>().map_err(|_| PyValueError::new_err("run must be an int for one robot"))?]
        } else {
            run.extract::<Vec<i64>>().map_err(|_| PyValueError::new_err(format!("run must be {batch} ints")))?
        };
        if runs.len() != batch {
            return Err(PyValueError::new_err(format!("run has {} entries for a batch of {batch}", runs.len())));
        }
        let (q, x) = (q.as_slice()?, x.as_slice()?);
        if let Some(at) = x.iter().position(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "x holds {} at flat index {at}: every value must be finite",
                x[at]
            )));
        }
        let mut q_out = vec![0.0; batch * states];
        let mut runs_out = vec![0i64; batch];
        let compiled = &self.inner.compiled;
        crate::detach(py, || crate::track::track(compiled, &op, q, &runs, x, &mut q_out, &mut runs_out))?
            .map_err(PyValueError::new_err)?;
        let q_out = ArrayD::from_shape_vec(IxDyn(&q_shape), q_out).expect("the shape holds batch * states values");
        if single {
            (q_out.into_pyarray(py), runs_out[0]).into_pyobject(py)
        } else {
            (q_out.into_pyarray(py), PyArray1::from_vec(py, runs_out)).into_pyobject(py)
        }
    }

    /// The fewest transitions from each automaton state to an accepting one (0 at an
    /// accepting state; None where none is reachable).
    fn steps_to_accept(&self) -> Vec<Option<usize>> {
        self.inner.compiled.automaton.steps_to_accepting()
    }

    /// q^T beta: the weight of stopping with weight vector q.
    #[pyo3(signature = (q, semiring = "max-plus", tau = 0.05, margin = 0.0))]
    fn final_weight(&self, q: &Bound<'_, PyAny>, semiring: &str, tau: f64, margin: f64) -> PyResult<f64> {
        let op = self.inner.operator(self::semiring(semiring, tau, margin)?, tau, margin);
        let q = float_array(q, "q")?;
        Ok(op.final_weight(vector(&q, "q", op.num_states(), false)?))
    }

    /// Loads the one spec of a compiled JSON document (or the one called `name`).
    #[staticmethod]
    #[pyo3(signature = (text, name = None))]
    fn from_json(py: Python<'_>, text: &str, name: Option<&str>) -> PyResult<Spec> {
        let mut specs = load_json(py, text)?;
        let names: Vec<String> = specs.iter().map(|s| s.inner.compiled.name.clone()).collect();
        match name {
            Some(wanted) => match names.iter().position(|n| n == wanted) {
                Some(i) => Ok(specs.swap_remove(i)),
                None => Err(spec_error(format!("the document has no spec `{wanted}` (it has {})", names.join(", ")))),
            },
            None if specs.len() == 1 => Ok(specs.remove(0)),
            None => {
                Err(spec_error(format!("the document holds {} specs ({}); pass name=", specs.len(), names.join(", "))))
            }
        }
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let restore = py.import("specc._specc")?.getattr("restore")?;
        let origin = self.inner.origin.as_ref().map(|o| (o.file_name.clone(), o.source.clone(), o.params.clone()));
        let args = (self.to_json(), origin).into_pyobject(py)?;
        PyTuple::new(py, [restore, args.into_any()])
    }

    /// The automaton as SVG for notebooks, drawn by Graphviz when `dot` is installed;
    /// None otherwise, so that the next display (`_repr_html_`'s text) is used.
    fn _repr_svg_(&self, py: Python<'_>) -> Option<String> {
        let drawn =
            py.import("specc._display").and_then(|m| m.call_method1("svg", (self.to_dot(), self.num_transitions())));
        drawn.and_then(|v| v.extract::<Option<String>>()).ok().flatten()
    }

    /// The automaton for notebooks: the picture inline, or its text form when it cannot
    /// be drawn (no `dot`, too many transitions); never an error.
    fn _repr_html_(slf: &Bound<'_, Self>) -> String {
        let shown = slf.py().import("specc._display").and_then(|m| m.call_method1("show_html", (slf,)));
        shown.and_then(|v| v.extract::<String>()).unwrap_or_else(|e| {
            let text = e.to_string().replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
            format!("<pre>{text}</pre>")
        })
    }

    fn __repr__(&self) -> String {
        let c = &self.inner.compiled;
        format!(
            "Spec(name={:?}, state={:?}, predicates={}, states={}, transitions={}, alphabet={:?})",
            c.name,
            c.state,
            c.predicates.len(),
            c.automaton.num_states(),
            c.automaton.num_transitions(),
            c.automaton.alphabet().name()
        )
    }
}
