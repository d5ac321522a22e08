//! `specc.plan` and `specc.mpc`: a scenario (a TOML file, or a dict given as JSON) run
//! as the command line runs it, the GIL released while it plans.

use std::path::{Path, PathBuf};

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyList;

use specc::automaton::Alphabet;
use specc::scenario::{self, Scenario, ScenarioError, Setup};

use crate::SpecError;

pub(crate) fn raise(e: ScenarioError) -> PyErr {
    match e.diagnostics() {
        Some(_) => SpecError::new_err(e.to_string()),
        None => PyValueError::new_err(e.to_string()),
    }
}

/// Reads a spec file a scenario names.
pub(crate) type ReadSpec<'a> = dyn Fn(&Path) -> Result<String, ScenarioError> + 'a;

/// A scenario dict, as `specc.plan` sends it: JSON of the TOML file's tables.
pub(crate) fn from_dict(text: &str) -> Result<Scenario, ScenarioError> {
    serde_json::from_str(text).map_err(|e| ScenarioError::message(format!("error[E0601]: scenario dict: {e}")))
}

/// The scenario a path (TOML) or a document (JSON of the same tables) gives, its text,
/// and the place its relative file names start from.
pub(crate) fn parse(
    path: Option<&str>,
    document: Option<&str>,
    base: &str,
    alphabet: Option<Alphabet>,
) -> Result<(Scenario, String, PathBuf), ScenarioError> {
    let (mut parsed, text, place) = match (path, document) {
        (Some(path), _) => {
            let (parsed, text) = scenario::load(Path::new(path))?;
            (parsed, text, PathBuf::from(path))
        }
        (None, Some(text)) => {
            let parsed = from_dict(text)?;
            // Files the dict names are found from `base`, as a file's are from its folder.
            (parsed, text.to_string(), PathBuf::from(base).join("<dict>"))
        }
        (None, None) => return Err(ScenarioError::message("error: a scenario needs a path or a dict".into())),
    };
    if let Some(a) = alphabet {
        parsed.objective.alphabet = Some(a.name().to_string());
    }
    Ok((parsed, text, place))
}

pub(crate) fn resolve(
    path: Option<&str>,
    document: Option<&str>,
    base: &str,
    alphabet: Option<Alphabet>,
    read_spec: &ReadSpec<'_>,
) -> Result<Setup, ScenarioError> {
    let (parsed, text, place) = parse(path, document, base, alphabet)?;
    scenario::setup_from(&place, parsed, &text, read_spec)
}

pub(crate) fn alphabet(name: Option<&str>) -> PyResult<Option<Alphabet>> {
    name.map(str::parse::<Alphabet>).transpose().map_err(|e| PyValueError::new_err(e.to_string()))
}

/// Runs a scenario: `(summary JSON, states, n, controls, m)`, the summary being what
/// `specc plan --json` (or `specc mpc --json` with `closed_loop`) prints.
/// What a scenario run hands Python: the summary JSON, the states (rows of n) and the
/// controls (rows of m).
/// What a scenario run hands Python besides: the spec's state names and its regions.
type RunOutcome<'py> = (String, Vec<f64>, usize, Vec<f64>, usize, Vec<String>, Bound<'py, PyList>);

#[pyfunction]
#[pyo3(signature = (path = None, document = None, base = ".", alphabet = None, closed_loop = false))]
pub(crate) fn run_scenario<'py>(
    py: Python<'py>,
    path: Option<&str>,
    document: Option<&str>,
    base: &str,
    alphabet: Option<&str>,
    closed_loop: bool,
) -> PyResult<RunOutcome<'py>> {
    let alphabet = self::alphabet(alphabet)?;
    let mut setup =
        crate::detach(py, || resolve(path, document, base, alphabet, &|p| scenario::read_text(p)))?.map_err(raise)?;
    crate::warn_all(py, &setup.warnings)?;
    let cancel = specc::planner::Cancel::new();
    setup.cancel = cancel.clone();
    let (summary, states, n, controls, m) = crate::interruptible(py, &cancel, || {
        let (n, m) = (setup.dynamics.state_dim(), setup.dynamics.control_dim());
        let failed = |e: scenario::ScenarioError| PyValueError::new_err(format!("error: {e}"));
        if closed_loop {
            let (run, wall_ms) = scenario::closed(&setup, &mut |_| {}).map_err(failed)?;
            let rho = scenario::rho(&setup.checked, &setup.spec, &run.states, n);
            let summary = scenario::closed_summary(&setup, &run, wall_ms, rho).to_string();
            Ok((summary, run.states, n, run.controls, m))
        } else {
            let (outcome, starts) = scenario::open(&setup).map_err(failed)?;
            let rho = scenario::rho(&setup.checked, &setup.spec, &outcome.plan.states, n);
            let summary = scenario::open_summary(&setup, &outcome, &starts, rho).to_string();
            let plan = outcome.plan;
            Ok::<_, PyErr>((summary, plan.states, n, plan.controls, m))
        }
    })??;
    let regions = crate::regions::regions(py, &setup.spec)?;
    Ok((summary, states, n, controls, m, setup.spec.state.clone(), regions))
}
