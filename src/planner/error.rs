//! Why a planning problem cannot be set up or solved: one opaque error with a kind,
//! as regex-automata's errors are, so new causes do not break callers.

use std::fmt;
use std::sync::Arc;

/// Why a problem cannot be set up. `Display` says everything; `source()` gives the
/// underlying error where there is one (a baseline's objective, the thread pool).
#[derive(Clone, Debug)]
pub struct PlanError {
    kind: PlanErrorKind,
}

#[derive(Clone, Debug)]
enum PlanErrorKind {
    StateMismatch { spec: String, spec_state: Vec<String>, model: String, model_state: Vec<String> },
    Workers(Arc<rayon::ThreadPoolBuildError>),
    Objective(Arc<dyn std::error::Error + Send + Sync>),
}

impl PlanError {
    pub(crate) fn state_mismatch(
        spec: &str,
        spec_state: &[String],
        model: &str,
        model_state: Vec<String>,
    ) -> PlanError {
        let (spec, spec_state, model) = (spec.to_string(), spec_state.to_vec(), model.to_string());
        PlanError { kind: PlanErrorKind::StateMismatch { spec, spec_state, model, model_state } }
    }

    pub(crate) fn workers(e: rayon::ThreadPoolBuildError) -> PlanError {
        PlanError { kind: PlanErrorKind::Workers(Arc::new(e)) }
    }

    /// An objective other than the automaton's (a baseline's) that cannot be built.
    pub fn objective(e: impl std::error::Error + Send + Sync + 'static) -> PlanError {
        PlanError { kind: PlanErrorKind::Objective(Arc::new(e)) }
    }

    /// Whether the model's state does not match the spec's.
    pub fn is_state_mismatch(&self) -> bool {
        matches!(self.kind, PlanErrorKind::StateMismatch { .. })
    }
}

impl fmt::Display for PlanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            PlanErrorKind::StateMismatch { spec, spec_state, model, model_state } => write!(
                f,
                "spec `{spec}` has {} state components ({}) but the {model} model has {} ({})",
                spec_state.len(),
                spec_state.join(", "),
                model_state.len(),
                model_state.join(", ")
            ),
            PlanErrorKind::Workers(e) => write!(f, "cannot start the planner's worker threads: {e}"),
            PlanErrorKind::Objective(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for PlanError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            PlanErrorKind::StateMismatch { .. } => None,
            PlanErrorKind::Workers(e) => Some(e.as_ref()),
            PlanErrorKind::Objective(e) => Some(e.as_ref()),
        }
    }
}
