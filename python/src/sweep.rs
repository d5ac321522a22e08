//! `specc.sweep`'s native half: a scenario turned into a task that any process can run
//! without the files it names and without compiling again, the starts of a task planned
//! (the GIL released, over the task's threads), and the summary of every start, which
//! `specc sweep --json` prints too.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyList;

use specc::automaton::export;
use specc::scenario::sweep::{self, PointOutcome, SweepPoint};
use specc::scenario::{self, Scenario, ScenarioError, Setup};

use crate::scenario::{alphabet, from_dict, parse, raise};

/// What crosses to a worker, all text: how the scenario is written (`"toml"` or
/// `"json"`), its text, the place its names start from, the alphabet asked for, the
/// spec file's path and source, the compiled spec (JSON).
type Task = (String, String, String, Option<String>, String, String, String);

/// A task with the spec's name, its state's names, the scenario's threads and the
/// spec's regions.
type Prepared<'py> = (Task, String, Vec<String>, usize, Bound<'py, PyList>);

/// Sets a scenario up once, as `specc.plan` does, and returns it as a task with the
/// spec's name, its state's names, the scenario's threads and the spec's regions.
#[pyfunction]
#[pyo3(signature = (path = None, document = None, base = ".", alphabet = None))]
pub(crate) fn sweep_task<'py>(
    py: Python<'py>,
    path: Option<&str>,
    document: Option<&str>,
    base: &str,
    alphabet: Option<&str>,
) -> PyResult<Prepared<'py>> {
    let chosen = self::alphabet(alphabet)?;
    let read: Mutex<Option<(PathBuf, String)>> = Mutex::new(None);
    let (setup, text, place) = crate::detach(py, || {
        let (parsed, text, place) = parse(path, document, base, chosen)?;
        let reader = |p: &Path| {
            let source = scenario::read_text(p)?;
            *read.lock().unwrap_or_else(|e| e.into_inner()) = Some((p.to_path_buf(), source.clone()));
            Ok(source)
        };
        Ok::<_, ScenarioError>((scenario::setup_from(&place, parsed, &text, &reader)?, text, place))
    })?
    .map_err(raise)?;
    crate::warn_all(py, &setup.warnings)?;
    let (spec_path, spec_source) =
        read.into_inner().unwrap_or_else(|e| e.into_inner()).expect("a scenario that set up has read its spec file");
    let compiled = export::to_json_text(std::slice::from_ref(&setup.spec));
    let kind = if path.is_some() { "toml" } else { "json" };
    let task = (
        kind.to_string(),
        text,
        place.display().to_string(),
        alphabet.map(str::to_string),
        spec_path.display().to_string(),
        spec_source,
        compiled,
    );
    let regions = crate::regions::regions(py, &setup.spec)?;
    Ok((task, setup.spec.name.clone(), setup.spec.state.clone(), setup.scenario.optimizer.threads, regions))
}

/// The task's scenario set up again, from its texts alone.
fn restore(task: &Task) -> Result<Setup, ScenarioError> {
    let (kind, text, place, alphabet, spec_path, spec_source, compiled) = task;
    let place = PathBuf::from(place);
    let mut parsed: Scenario = match kind.as_str() {
        "toml" => scenario::parse(&place, text)?,
        "json" => from_dict(text)?,
        other => {
            return Err(ScenarioError::message(format!("error: a sweep task's scenario is toml or json, not {other}")))
        }
    };
    if let Some(a) = alphabet {
        parsed.objective.alphabet = Some(a.clone());
    }
    let mut specs = export::from_json(compiled)
        .map_err(|e| ScenarioError::message(format!("error: a sweep task's compiled spec: {e}")))?;
    if specs.len() != 1 {
        return Err(ScenarioError::message(format!(
            "error: a sweep task holds one compiled spec, not {}",
            specs.len()
        )));
    }
    let reader = |p: &Path| {
        if p == Path::new(spec_path) {
            Ok(spec_source.clone())
        } else {
            Err(ScenarioError::message(format!("error: a sweep task carries {spec_path}, not {}", p.display())))
        }
    };
    scenario::setup_precompiled(&place, parsed, text, &reader, Some(specs.remove(0)))
}

/// Per start, in order: satisfied, t* (-1 when never accepted), robustness, the
/// winning start ("" when it could not be planned), wall ms, and why it could not be
/// planned (None when it was).
type Planned = (Vec<bool>, Vec<i64>, Vec<f64>, Vec<String>, Vec<f64>, Vec<Option<String>>);

fn columns(points: &[SweepPoint]) -> Planned {
    let mut out: Planned = Default::default();
    for p in points {
        let (satisfied, t, rho, start, error) = match &p.outcome {
            Ok(o) => (o.satisfied, o.t_star.map_or(-1, |t| t as i64), o.robustness, o.start.clone(), None),
            Err(e) => (false, -1, f64::NAN, String::new(), Some(e.clone())),
        };
        out.0.push(satisfied);
        out.1.push(t);
        out.2.push(rho);
        out.3.push(start);
        out.4.push(p.wall_ms);
        out.5.push(error);
    }
    out
}

fn starts(flat: &[f64], n: usize) -> PyResult<Vec<Vec<f64>>> {
    if n == 0 || flat.len() % n != 0 {
        return Err(PyValueError::new_err(format!("{} values do not make starts of {n} components", flat.len())));
    }
    Ok(flat.chunks(n).map(<[f64]>::to_vec).collect())
}

/// Plans the starts (`flat`, rows of `n`) of a task on `threads` workers (0: every core).
#[pyfunction]
pub(crate) fn sweep_run(py: Python<'_>, task: Task, flat: Vec<f64>, n: usize, threads: usize) -> PyResult<Planned> {
    let starts = starts(&flat, n)?;
    let cancel = specc::planner::Cancel::new();
    crate::interruptible(py, &cancel, || {
        let mut setup = restore(&task)?;
        setup.cancel = cancel.clone();
        sweep::plan_points(&setup, &starts, threads, &|| {})
    })?
    .map(|points| columns(&points))
    .map_err(|e| match e.diagnostics() {
        Some(_) => raise(e),
        None => PyValueError::new_err(e.to_string()),
    })
}

/// The summary `specc sweep --json` prints, of starts planned anywhere.
#[pyfunction]
pub(crate) fn sweep_summary(spec: &str, flat: Vec<f64>, n: usize, planned: Planned, wall_ms: f64) -> PyResult<String> {
    let starts = starts(&flat, n)?;
    let (satisfied, t_star, rho, start, wall, errors) = planned;
    let lengths = [satisfied.len(), t_star.len(), rho.len(), start.len(), wall.len(), errors.len()];
    if lengths.iter().any(|&l| l != starts.len()) {
        return Err(PyValueError::new_err(format!("{} starts but columns of lengths {lengths:?}", starts.len())));
    }
    let points: Vec<SweepPoint> = (0..starts.len())
        .map(|i| SweepPoint {
            x0: starts[i].clone(),
            outcome: match &errors[i] {
                Some(e) => Err(e.clone()),
                None => Ok(PointOutcome {
                    satisfied: satisfied[i],
                    t_star: usize::try_from(t_star[i]).ok(),
                    robustness: rho[i],
                    start: start[i].clone(),
                }),
            },
            wall_ms: wall[i],
        })
        .collect();
    Ok(sweep::summary(spec, &points, wall_ms).to_string())
}
