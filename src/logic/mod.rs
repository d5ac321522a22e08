//! The checked program: what a parsed file means. `check` resolves names (one
//! namespace, definition before use), assigns every node its type (real-valued or
//! formula), refuses what the language forbids with precise diagnostics, and lowers
//! each `spec` to a `Formula` over numbered predicates `mu_i(x) >= 0`, every name
//! expanded (shared, not copied). `Formula::to_nnf` gives the normal form the
//! compiler consumes.

mod check;
mod expr;
mod formula;
pub mod region;
mod tape;

pub use check::{check, CheckError, CheckOptions, FileChecker, DEFAULT_MAX_DEPTH, DEFAULT_MAX_EXPANDED};
pub use expr::{ConstBits, Expr, Memo, Operand, DISPLAY_LIMIT};
pub use formula::{Formula, Nnf, Window};
pub use tape::{BatchAdjoint, Tape};

use crate::syntax::Span;

/// A checked file.
#[derive(Clone, Debug)]
pub struct Program {
    /// Names of the state components, in order.
    pub state: Vec<String>,
    /// The file's `param`s, in order.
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
    /// The `pred`'s name.
    pub name: String,
    /// Where its name is written.
    pub span: Span,
    /// The `mu` of each comparison in its body (expanded), in order.
    pub atoms: Vec<Expr>,
}

/// A `param` with its value after `--param` overrides.
#[derive(Clone, Debug)]
pub struct Param {
    /// The `param`'s name.
    pub name: String,
    /// Its value: the file's, or the `--param` that overrides it.
    pub value: f64,
    /// Where the item is written.
    pub span: Span,
}

/// One atomic predicate `mu(x) >= 0` of a spec.
#[derive(Clone, Debug, PartialEq)]
pub struct Predicate {
    /// The predicate holds where `mu(x) >= 0` (semantics.md section 1).
    pub mu: Expr,
    /// The comparison as first written, for people.
    pub text: String,
    /// How a person reads `mu >= 0` in the spec's own terms (`x >= 0.0`), and `mu < 0`
    /// (`x < 0.0`): one side of `x in [0.0, 0.9]` is not the whole interval.
    pub holds: String,
    /// How a person reads `mu < 0`.
    pub fails: String,
    /// The `pred`s whose body makes this comparison, in file order, among those the
    /// spec names (directly or through the preds and specs it names).
    pub preds: Vec<String>,
}

impl Predicate {
    /// A predicate known only by its `mu` (one built by a program, not written in a
    /// spec): read as `mu >= 0`.
    pub fn from_mu(mu: Expr, text: String, state: &[String]) -> Predicate {
        let shown = mu.display(state).to_string();
        Predicate { holds: format!("{shown} >= 0"), fails: format!("{shown} < 0"), mu, text, preds: Vec::new() }
    }
}

/// A `pred` that is a product of a spec's predicates (comparisons and negated
/// comparisons joined by `&`), so that a guard holding that product can say its name.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedProduct {
    /// The `pred`'s name.
    pub name: String,
    /// `(i, true)` for `p_i`, `(i, false)` for `!p_i`, sorted by `i`.
    pub literals: Vec<(usize, bool)>,
}

/// A checked, lowered spec.
#[derive(Clone, Debug)]
pub struct Spec {
    /// The `spec`'s name.
    pub name: String,
    /// Where the name is written.
    pub span: Span,
    /// p_0, p_1, ... in order of first occurrence, names expanded.
    pub predicates: Vec<Predicate>,
    /// The `pred`s the spec names that are products of these predicates, in file order.
    pub names: Vec<NamedProduct>,
    /// The formula over the predicates' numbers, the user's operators kept.
    pub formula: Formula<usize>,
}

impl Program {
    /// The spec called `name`.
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
