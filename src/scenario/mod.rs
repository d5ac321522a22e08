//! Scenario files (docs/scenarios.md): a spec, a model and planner settings in TOML,
//! read, validated against each other, and run as an open-loop portfolio or a closed
//! loop. The command line (`specc plan`, `specc mpc`, `sweep`, `bench`) and the Python
//! package both run scenarios through here (feature `scenario`).

mod file;
mod run;
mod setup;
pub mod sweep;

use std::fmt;
use std::path::Path;

pub use file::{
    bad_value, line_column, load, parse, EnvironmentSection, ModelSection, MpcSection, ObjectiveSection,
    OptimizerSection, PlanSection, Scenario, SpecSection,
};
pub use run::{
    closed, closed_summary, environment, mpc_config, open, open_config, open_from, open_summary, portfolio_from, rho,
    run_closed, run_open, run_portfolio, trajectory, OpenOutcome,
};
pub use setup::{check_source, compile_checked, select, setup, setup_from, setup_precompiled, Setup};

use crate::automaton::UndefinedValue;
use crate::dynamics::ModelError;
use crate::planner::PlanError;
use crate::syntax::Diagnostic;

/// Bytes read of a spec or scenario file at most (the parser's own limit).
pub const MAX_SOURCE_BYTES: u64 = 16 << 20;

/// Why a scenario (or a file it names) cannot be run. `Display` gives the whole
/// report as the command line prints it, `FILE:LINE:COLUMN` included.
#[derive(Debug, Clone)]
pub struct ScenarioError {
    kind: Kind,
}

#[derive(Debug, Clone)]
enum Kind {
    /// One line, already saying where.
    Message(String),
    /// Diagnostics against a spec file's text.
    Spec { file: String, source: String, diagnostics: Vec<Diagnostic> },
    /// The planner refused the problem.
    Plan(PlanError),
    /// The model or the environment cannot be built.
    Model(ModelError),
    /// A plan met a predicate with no value (semantics.md: no letter, no weight).
    Undefined(UndefinedValue),
    /// A plan's state overflowed: `dt`, the bounds or the model are too large.
    Overflow { value: f64, step: usize, component: String },
}

impl ScenarioError {
    /// An error of one line, which says where itself.
    pub fn message(text: String) -> ScenarioError {
        ScenarioError { kind: Kind::Message(text) }
    }

    pub(crate) fn overflow(value: f64, step: usize, component: String) -> ScenarioError {
        ScenarioError { kind: Kind::Overflow { value, step, component } }
    }

    pub(crate) fn spec(file: &str, source: &str, diagnostics: Vec<Diagnostic>) -> ScenarioError {
        ScenarioError { kind: Kind::Spec { file: file.to_string(), source: source.to_string(), diagnostics } }
    }

    /// The spec file's name, text and diagnostics, when the error is in a spec (so a
    /// terminal can show them in colour).
    pub fn diagnostics(&self) -> Option<(&str, &str, &[Diagnostic])> {
        match &self.kind {
            Kind::Spec { file, source, diagnostics } => Some((file, source, diagnostics)),
            _ => None,
        }
    }

    /// Whether a plan met a predicate with no value (NaN) where the robot went.
    pub fn is_undefined_value(&self) -> bool {
        matches!(self.kind, Kind::Undefined(_))
    }

    /// Whether the planner refused the problem (the model's state does not match the
    /// spec's, or its workers could not start).
    pub fn plan_error(&self) -> Option<&PlanError> {
        match &self.kind {
            Kind::Plan(e) => Some(e),
            _ => None,
        }
    }
}

impl From<PlanError> for ScenarioError {
    fn from(e: PlanError) -> ScenarioError {
        ScenarioError { kind: Kind::Plan(e) }
    }
}

impl From<ModelError> for ScenarioError {
    fn from(e: ModelError) -> ScenarioError {
        ScenarioError { kind: Kind::Model(e) }
    }
}

impl From<UndefinedValue> for ScenarioError {
    fn from(e: UndefinedValue) -> ScenarioError {
        ScenarioError { kind: Kind::Undefined(e) }
    }
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            Kind::Message(text) => f.write_str(text),
            Kind::Spec { file, source, diagnostics } => f.write_str(crate::syntax::render(file, source, diagnostics).trim_end()),
            Kind::Plan(e) => write!(f, "{e}"),
            Kind::Model(e) => write!(f, "{e}"),
            Kind::Undefined(u) => {
                write!(f, "{u}; the planner stopped there (a predicate needs a value wherever the robot may go: docs/runtime.md)")
            }
            Kind::Overflow { value, step, component } => write!(
                f,
                "the model's state is {value} at step {step} (component {component}): `dt`, the control bounds or the model overflow the numbers a plan can hold"
            ),
        }
    }
}

impl std::error::Error for ScenarioError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            Kind::Plan(e) => Some(e),
            Kind::Model(e) => Some(e),
            Kind::Undefined(e) => Some(e),
            _ => None,
        }
    }
}

/// Reads a spec or scenario file as UTF-8 text (`read_text_within`).
pub fn read_text(path: &Path) -> Result<String, ScenarioError> {
    read_text_within(path, MAX_SOURCE_BYTES)
}

/// Reads a file as UTF-8 text. At most `limit` bytes are read: a longer file (or
/// `/dev/zero`) is refused without reading the rest.
pub fn read_text_within(path: &Path, limit: u64) -> Result<String, ScenarioError> {
    use std::io::Read as _;
    let cannot = |e: std::io::Error| ScenarioError::message(format!("error: cannot read {}: {e}", path.display()));
    let mut bytes = Vec::new();
    std::fs::File::open(path).and_then(|f| f.take(limit + 1).read_to_end(&mut bytes)).map_err(cannot)?;
    if bytes.len() as u64 > limit {
        return Err(ScenarioError::message(format!(
            "error[E0003]: {}: the file is longer than {limit} bytes, the most specc reads from a file of this kind",
            path.display()
        )));
    }
    String::from_utf8(bytes).map_err(|e| {
        let offset = e.utf8_error().valid_up_to();
        let before = &e.as_bytes()[..offset];
        let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
        let column = offset - before.iter().rposition(|&b| b == b'\n').map(|p| p + 1).unwrap_or(0) + 1;
        ScenarioError::message(format!(
            "error[E0004]: {}:{line}:{column}: the file is not UTF-8 text (invalid byte at offset {offset})",
            path.display()
        ))
    })
}
