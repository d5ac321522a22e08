//! specc: a spec-language compiler and runtime for robot motion planning with
//! temporal-logic objectives.
//!
//! The modules follow the data: `syntax` (text to AST) -> `logic` (checked formulas)
//! -> `automaton` (minimal symbolic DFA) -> `semiring` and `operator` (differentiable
//! weights) -> `monitor` (robustness) -> `dynamics`, `planner` (open loop, MPC) ->
//! `baselines` (STL gradient, MILP) -> `scenario` (files that run a planner) -> `cli`.
//! Lower layers never import higher ones.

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
pub mod syntax;
mod wide;

use automaton::{CompileError, CompileOptions, CompiledSpec};
use logic::{CheckError, CheckOptions, Program};
use syntax::{Diagnostic, Limits};

/// Why a spec source did not compile.
#[derive(Debug)]
pub enum Error {
    /// Syntax errors (and input over the front end's limits).
    Parse(Vec<Diagnostic>),
    Check(CheckError),
    Compile(CompileError),
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Error::Parse(d) => match d.first() {
                Some(first) => write!(f, "{}", first.message),
                None => write!(f, "syntax error"),
            },
            Error::Check(CheckError::Source(d)) => match d.first() {
                Some(first) => write!(f, "{}", first.message),
                None => write!(f, "check error"),
            },
            Error::Check(e) => write!(f, "{e}"),
            Error::Compile(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for Error {}

/// What checking an item and freeing its syntax tree cost, as a fraction of parsing it:
/// callgrind on the generated 10 000-line file of `benches/front_end.rs`, 93M
/// instructions for `FileChecker::items` and 33M for the drops against 820M for the
/// parse. It sizes the first piece of a large file (`syntax::parse_into`); wall-clock
/// times barely change between 0.1 and 0.25.
const CHECK_LEAD: f64 = 0.15;

/// Parses and checks spec source text. A large file's first piece is checked while the
/// rest still parses; the result is `logic::check` of `syntax::parse`'s file.
pub fn check_str(source: &str, options: &CheckOptions) -> Result<Program, Error> {
    let mut start = || logic::FileChecker::new(source, options);
    let mut visit = |checker: &mut logic::FileChecker<'_>, items: Vec<syntax::ast::Item>| checker.items(&items);
    let checker = syntax::parse_into(source, Limits::default(), CHECK_LEAD, &mut start, &mut visit).map_err(Error::Parse)?;
    checker.finish().map_err(Error::Check)
}

/// Parses, checks and compiles every spec of a source text: the planner's entry point.
pub fn compile_str(source: &str, check: &CheckOptions, compile: &CompileOptions) -> Result<Vec<CompiledSpec>, Error> {
    let program = check_str(source, check)?;
    automaton::compile_program(&program, compile).map_err(Error::Compile)
}
