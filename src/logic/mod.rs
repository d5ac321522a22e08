//! The checked program: what a parsed file means. `check` resolves names (one
//! namespace, definition before use), assigns every node its type (real-valued or
//! formula), refuses what the language forbids with precise diagnostics, and lowers
//! each `spec` to a `Formula` over numbered predicates `mu_i(x) >= 0`, every name
//! expanded. `Formula::to_nnf` gives the normal form the compiler consumes.

mod check;
mod expr;
mod formula;
mod tape;

pub use check::{check, CheckError, CheckOptions, FileChecker};
pub use expr::{ConstBits, Expr};
pub use formula::{Formula, Nnf, Window};
pub use tape::{BatchAdjoint, Tape};

use crate::syntax::Span;

/// A checked file.
#[derive(Clone, Debug)]
pub struct Program {
    /// Names of the state components, in order.
    pub state: Vec<String>,
    pub params: Vec<Param>,
    /// Every spec of the file, in order.
    pub specs: Vec<Spec>,
    /// Every `pred` of the file with the `mu` of each comparison it makes, in order:
    /// what pictures use to draw regions.
    pub preds: Vec<NamedPred>,
}

/// A `pred` item and the comparisons of its body.
#[derive(Clone, Debug)]
pub struct NamedPred {
    pub name: String,
    pub atoms: Vec<Expr>,
}

/// A `param` with its value after `--param` overrides.
#[derive(Clone, Debug)]
pub struct Param {
    pub name: String,
    pub value: f64,
    pub span: Span,
}

/// One atomic predicate `mu(x) >= 0` of a spec.
#[derive(Clone, Debug, PartialEq)]
pub struct Predicate {
    pub mu: Expr,
    /// The comparison as first written, for people.
    pub text: String,
}

/// A checked, lowered spec.
#[derive(Clone, Debug)]
pub struct Spec {
    pub name: String,
    pub span: Span,
    /// p_0, p_1, ... in order of first occurrence, names expanded.
    pub predicates: Vec<Predicate>,
    pub formula: Formula<usize>,
}

impl Program {
    pub fn spec(&self, name: &str) -> Option<&Spec> {
        self.specs.iter().find(|s| s.name == name)
    }
}

impl Spec {
    /// The negation normal form the compiler and monitor work on.
    pub fn nnf(&self) -> Nnf {
        self.formula.to_nnf()
    }
}
