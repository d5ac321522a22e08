//! Making specs: compiled from source text, loaded from compiled JSON, unpickled (the
//! JSON with the source it came from, checked against each other).

use std::sync::{Arc, Mutex};

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use specc::automaton::{export, Alphabet, CompileOptions, CompiledSpec};
use specc::logic::CheckOptions;

use crate::spec::{spec_error, wrap, Inner, Spec};

/// The text a spec was checked from: a pickle carries it so that the robustness
/// monitor, which reads the formula rather than the automaton, survives the trip.
#[derive(Clone)]
pub(crate) struct Origin {
    pub(crate) file_name: String,
    pub(crate) source: String,
    pub(crate) params: Vec<(String, f64)>,
}

/// A spec's origin as pickled: file name, source, `--param` overrides.
pub(crate) type PickledOrigin = (String, String, Vec<(String, f64)>);

/// Parses, checks and compiles every spec of `source` (named `file_name` in messages).
/// Returns the specs with the file's warnings, rendered.
fn compile_all(
    source: &str,
    file_name: &str,
    params: Vec<(String, f64)>,
    alphabet: Alphabet,
) -> Result<(Vec<Inner>, Vec<String>), String> {
    let check = CheckOptions { params: params.clone(), ..CheckOptions::default() };
    let render = |e: specc::Error| e.render(file_name, source);
    let program = specc::check_str(source, &check).map_err(render)?;
    let options = CompileOptions { alphabet, ..CompileOptions::default() };
    let compiled = specc::automaton::compile_program(&program, &options).map_err(|e| render(e.into()))?;
    let mut seen = std::collections::HashSet::new();
    let warnings: Vec<_> = program
        .specs
        .iter()
        .zip(&compiled)
        .flat_map(|(checked, c)| specc::automaton::warnings(&program, checked, c))
        .filter(|d| seen.insert((d.code, d.primary.span)))
        .collect();
    let rendered =
        if warnings.is_empty() { Vec::new() } else { vec![specc::syntax::render(file_name, source, &warnings)] };
    let origin = Origin { file_name: file_name.to_string(), source: source.to_string(), params };
    let specs = program
        .specs
        .iter()
        .zip(compiled)
        .map(|(checked, compiled)| Inner {
            compiled,
            formula: Some(checked.nnf()),
            origin: Some(origin.clone()),
            operators: Mutex::default(),
        })
        .collect();
    Ok((specs, rendered))
}

/// `compile(source, file_name, params, alphabet)`: the specs of a source text.
#[pyfunction]
#[pyo3(signature = (source, file_name = "<string>", params = Vec::new(), alphabet = "realisable"))]
pub(crate) fn compile_source(
    py: Python<'_>,
    source: &str,
    file_name: &str,
    params: Vec<(String, f64)>,
    alphabet: &str,
) -> PyResult<Vec<Spec>> {
    let alphabet: Alphabet =
        alphabet.parse().map_err(|e: specc::automaton::UnknownAlphabet| PyValueError::new_err(e.to_string()))?;
    if let Some((name, value)) = params.iter().find(|(_, v)| !v.is_finite()) {
        return Err(PyValueError::new_err(format!("param {name} = {value}: every param must be finite")));
    }
    let (specs, warnings) =
        crate::detach(py, || compile_all(source, file_name, params, alphabet))?.map_err(spec_error)?;
    crate::warn_all(py, &warnings)?;
    Ok(specs.into_iter().map(wrap).collect())
}

pub(crate) fn loaded(compiled: CompiledSpec) -> Inner {
    Inner { compiled, formula: None, origin: None, operators: Mutex::default() }
}

/// The specs of a compiled JSON document (`specc compile -o`, `Spec.to_json`).
#[pyfunction]
pub(crate) fn load_json(py: Python<'_>, text: &str) -> PyResult<Vec<Spec>> {
    let specs =
        crate::detach(py, || export::from_json(text))?.map_err(|e| spec_error(format!("compiled JSON: {e}")))?;
    Ok(specs.into_iter().map(|c| wrap(loaded(c))).collect())
}

/// Unpickles a spec: its compiled JSON, and the source it came from when there was one.
#[pyfunction]
#[pyo3(signature = (json, origin = None))]
pub(crate) fn restore(py: Python<'_>, json: &str, origin: Option<PickledOrigin>) -> PyResult<Spec> {
    let mut specs = load_json(py, json)?;
    if specs.len() != 1 {
        return Err(spec_error(format!("a pickled spec holds one spec, not {}", specs.len())));
    }
    let compiled = Arc::try_unwrap(specs.remove(0).inner).ok().expect("a spec just loaded is not shared").compiled;
    let Some((file_name, source, params)) = origin else { return Ok(wrap(loaded(compiled))) };
    let origin = Origin { file_name, source, params };
    let check = CheckOptions { params: origin.params.clone(), ..CheckOptions::default() };
    let program = crate::detach(py, || specc::check_str(&origin.source, &check))?
        .map_err(|e| spec_error(format!("pickled source: {e}")))?;
    let Some(checked) = program.specs.iter().find(|s| s.name == compiled.name) else {
        return Err(spec_error(format!(
            "pickled source has no spec `{}`, which the pickled automaton is",
            compiled.name
        )));
    };
    // The monitor reads the formula's predicates by index from the compiled spec's: a
    // source that does not give the same predicates (and state) belongs to another
    // automaton, and its robustness would be another spec's, or out of bounds.
    let same = program.state == compiled.state
        && checked.predicates.len() == compiled.predicates.len()
        && checked.predicates.iter().zip(&compiled.predicates).all(|(a, b)| a.mu == b.mu);
    if !same {
        return Err(spec_error(format!(
            "pickled source and automaton disagree: the source's `{}` reads other predicates or another state than the automaton",
            compiled.name
        )));
    }
    let formula = Some(checked.nnf());
    Ok(wrap(Inner { compiled, formula, origin: Some(origin), operators: Mutex::default() }))
}
