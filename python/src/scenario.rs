//! `specc.plan` and `specc.mpc`: a scenario (a TOML file, or a dict given as JSON) run
//! as the command line runs it, the GIL released while it plans.

use std::path::{Path, PathBuf};

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use specc::automaton::Alphabet;
use specc::scenario::{self, Scenario, ScenarioError, Setup};

use crate::SpecError;

fn raise(e: ScenarioError) -> PyErr {
    match e.diagnostics() {
        Some(_) => SpecError::new_err(e.to_string()),
        None => PyValueError::new_err(e.to_string()),
    }
}

fn resolve(
    path: Option<&str>,
    document: Option<&str>,
    base: &str,
    alphabet: Option<Alphabet>,
) -> Result<Setup, ScenarioError> {
    match (path, document) {
        (Some(path), _) => scenario::setup(Path::new(path), alphabet),
        (None, Some(text)) => {
            let mut parsed: Scenario = serde_json::from_str(text)
                .map_err(|e| ScenarioError::message(format!("error[E0601]: scenario dict: {e}")))?;
            if let Some(a) = alphabet {
                parsed.objective.alphabet = Some(a.name().to_string());
            }
            // Files the dict names are found from `base`, as a file's are from its folder.
            let place = PathBuf::from(base).join("<dict>");
            scenario::setup_from(&place, parsed, text, &|p| scenario::read_text(p))
        }
        (None, None) => Err(ScenarioError::message("error: a scenario needs a path or a dict".into())),
    }
}

/// Runs a scenario: `(summary JSON, states, n, controls, m)`, the summary being what
/// `specc plan --json` (or `specc mpc --json` with `closed_loop`) prints.
/// What a scenario run hands Python: the summary JSON, the states (rows of n) and the
/// controls (rows of m).
type RunOutcome = (String, Vec<f64>, usize, Vec<f64>, usize);

#[pyfunction]
#[pyo3(signature = (path = None, document = None, base = ".", alphabet = None, closed_loop = false))]
pub(crate) fn run_scenario(
    py: Python<'_>,
    path: Option<&str>,
    document: Option<&str>,
    base: &str,
    alphabet: Option<&str>,
    closed_loop: bool,
) -> PyResult<RunOutcome> {
    let alphabet =
        alphabet.map(str::parse::<Alphabet>).transpose().map_err(|e| PyValueError::new_err(e.to_string()))?;
    let setup = py.detach(|| resolve(path, document, base, alphabet)).map_err(raise)?;
    crate::warn_all(py, &setup.warnings)?;
    py.detach(|| {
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
            Ok((summary, plan.states, n, plan.controls, m))
        }
    })
}
