//! specc: a spec-language compiler and runtime for robot motion planning with
//! temporal-logic objectives.
//!
//! The modules follow the data: `syntax` (text to AST) -> `logic` (checked formulas)
//! -> `automaton` (minimal symbolic DFA) -> `semiring` and `operator` (differentiable
//! weights) -> `monitor` (robustness) -> `dynamics`, `planner` (open loop, MPC) ->
//! `baselines` (STL gradient, MILP) -> `scenario` (files that run a planner) -> `cli`.
//! Lower layers never import higher ones.
//!
//! Compiling a spec and asking its automaton about a trace:
//!
//! ```
//! use specc::automaton::CompileOptions;
//! use specc::logic::CheckOptions;
//!
//! let source = "state x\npred goal = x >= 1\nspec reach = F goal\n";
//! let spec = specc::compile_str(source, &CheckOptions::default(), &CompileOptions::default())?.remove(0);
//! assert_eq!(spec.name, "reach");
//! // One letter per step: which predicates hold there.
//! let letters = |xs: &[f64]| xs.iter().map(|&x| vec![spec.predicates[0].mu.eval(&[x]) >= 0.0]).collect::<Vec<_>>();
//! assert!(spec.automaton.accepts(&letters(&[0.0, 0.5, 1.2])));
//! assert!(!spec.automaton.accepts(&letters(&[0.0, 0.5])));
//! # Ok::<(), specc::Error>(())
//! ```

pub mod automaton;
pub mod baselines;
#[cfg(feature = "cli")]
pub mod cli;
pub mod dynamics;
pub mod logic;
pub mod monitor;
pub mod operator;
pub mod planner;
#[cfg(feature = "scenario")]
pub mod scenario;
pub mod semiring;
mod simd_dispatch;
pub mod syntax;

/// The nalgebra the models' views and the operator's dense view are made of, so that
/// a user's matrices are of the same version.
pub use nalgebra;

use automaton::{CompileError, CompileOptions, CompiledSpec};
use logic::{CheckError, CheckOptions, Program};
use syntax::{Diagnostic, Limits};

/// Why a spec source did not compile: its syntax, its checking, or a compile limit.
/// An opaque value with predicates (regex-automata's style), so that new causes do
/// not break callers. `Display` says everything (each diagnostic with its code and
/// byte offset); `render` gives the report the command line prints, with
/// `FILE:LINE:COLUMN` and the source lines; `source()` is the checking or compile
/// error underneath.
///
/// ```
/// use specc::automaton::CompileOptions;
/// use specc::logic::CheckOptions;
///
/// let source = "state x\nspec s = F y > 0\n";
/// let err = specc::compile_str(source, &CheckOptions::default(), &CompileOptions::default()).unwrap_err();
/// assert!(!err.is_syntax() && err.compile_error().is_none());
/// assert_eq!(err.diagnostics()[0].code, "E0105");
/// assert!(err.render("s.spec", source).contains("s.spec:2:"));
/// ```
#[derive(Debug)]
pub struct Error {
    kind: ErrorKind,
}

#[derive(Debug)]
enum ErrorKind {
    Parse(Vec<Diagnostic>),
    Check(CheckError),
    Compile(CompileError),
}

impl Error {
    /// The diagnostics of a syntax or checking error, in source order; empty for a
    /// compile limit or an unknown `--param`.
    pub fn diagnostics(&self) -> &[Diagnostic] {
        match &self.kind {
            ErrorKind::Parse(d) => d,
            ErrorKind::Check(e) => e.diagnostics(),
            ErrorKind::Compile(_) => &[],
        }
    }

    /// Whether the text is not in the language (or over the front end's limits).
    pub fn is_syntax(&self) -> bool {
        matches!(self.kind, ErrorKind::Parse(_))
    }

    /// The checker's error, when the text parsed but does not check.
    pub fn check_error(&self) -> Option<&CheckError> {
        match &self.kind {
            ErrorKind::Check(e) => Some(e),
            _ => None,
        }
    }

    /// The compiler's error (a limit it hit), when the text checked.
    pub fn compile_error(&self) -> Option<&CompileError> {
        match &self.kind {
            ErrorKind::Compile(e) => Some(e),
            _ => None,
        }
    }

    /// The report as `specc` prints it for the file `file_name` holding `source`: each
    /// diagnostic with `FILE:LINE:COLUMN` and its source line, or one `error:` line.
    pub fn render(&self, file_name: &str, source: &str) -> String {
        match self.diagnostics() {
            [] => format!("error: {file_name}: {self}"),
            d => syntax::render(file_name, source, d),
        }
    }
}

impl From<CompileError> for Error {
    fn from(e: CompileError) -> Error {
        Error { kind: ErrorKind::Compile(e) }
    }
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.kind {
            ErrorKind::Parse(d) => syntax::write_diagnostics(f, d),
            ErrorKind::Check(e) => write!(f, "{e}"),
            ErrorKind::Compile(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            ErrorKind::Parse(_) => None,
            ErrorKind::Check(e) => Some(e),
            ErrorKind::Compile(e) => Some(e),
        }
    }
}

/// Parses and checks spec source text: `logic::check` of `syntax::parse`'s file.
pub fn check_str(source: &str, options: &CheckOptions) -> Result<Program, Error> {
    let file = syntax::parse(source, Limits::default()).map_err(|d| Error { kind: ErrorKind::Parse(d) })?;
    let mut checker = logic::FileChecker::new(source, options);
    checker.items(&file.items);
    checker.finish().map_err(|e| Error { kind: ErrorKind::Check(e) })
}

/// Parses, checks and compiles every spec of a source text: the planner's entry point.
pub fn compile_str(source: &str, check: &CheckOptions, compile: &CompileOptions) -> Result<Vec<CompiledSpec>, Error> {
    let program = check_str(source, check)?;
    Ok(automaton::compile_program(&program, compile)?)
}
