//! specc: a spec-language compiler and runtime for robot motion planning with
//! temporal-logic objectives.
//!
//! The modules follow the data: `syntax` (text to AST) -> `logic` (checked formulas)
//! -> `automaton` (minimal symbolic DFA) -> `semiring` and `operator` (differentiable
//! weights) -> `monitor` (robustness). Lower layers never import higher ones.

pub mod logic;
pub mod syntax;
pub mod cli;
