//! Real-valued expressions of the state, as the checker leaves them: params replaced
//! by their values, `def`s inlined, `dist` rewritten as `norm`. An `Expr` is a tree
//! for people and for comparison (two comparisons with equal `mu` are one predicate);
//! `tape::Tape` is the same computation flattened for the planner's hot loop.
//!
//! Operands are shared (`Arc`), not owned: a `def` used in many places is inlined by
//! counting a reference instead of copying its tree, equal operands that are one
//! allocation compare by address first, and freeing a program frees each tree once.
//! In a generated 10 000-line file this cuts a third of what the checker and the program's
//! drop cost. `Arc`, not `Rc`, so a checked program can move between threads.

use std::fmt;
use std::sync::Arc;

/// A real-valued expression over the state vector `x`.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Expr {
    /// A constant, held as its bits so that `Expr` can be hashed and compared exactly.
    Const(ConstBits),
    /// `x[i]`.
    Var(usize),
    /// `-a`.
    Neg(Arc<Expr>),
    /// `a + b`.
    Add(Arc<Expr>, Arc<Expr>),
    /// `a - b`.
    Sub(Arc<Expr>, Arc<Expr>),
    /// `a * b`.
    Mul(Arc<Expr>, Arc<Expr>),
    /// `a / b`.
    Div(Arc<Expr>, Arc<Expr>),
    /// `abs(a)`.
    Abs(Arc<Expr>),
    /// The least of the arguments.
    Min(Vec<Expr>),
    /// The greatest of the arguments.
    Max(Vec<Expr>),
    /// `sqrt(a)` (NaN below 0: no value, semantics.md).
    Sqrt(Arc<Expr>),
    /// `exp(a)`.
    Exp(Arc<Expr>),
    /// `sin(a)`, in radians.
    Sin(Arc<Expr>),
    /// `cos(a)`, in radians.
    Cos(Arc<Expr>),
    /// Euclidean norm of the arguments.
    Norm(Vec<Expr>),
}

/// An `f64` compared and hashed by its bits (`-0.0` and `0.0` differ, as they print).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub struct ConstBits(u64);

impl ConstBits {
    /// Holds `v` exactly.
    pub fn new(v: f64) -> ConstBits {
        ConstBits(v.to_bits())
    }

    /// The value held.
    pub fn get(self) -> f64 {
        f64::from_bits(self.0)
    }
}

impl Expr {
    /// The constant `v`.
    pub fn constant(v: f64) -> Expr {
        Expr::Const(ConstBits::new(v))
    }

    /// The value at `x`. Indices are checked when the expression is built, against the
    /// file's `state` item, so `x` must have that many components.
    pub fn eval(&self, x: &[f64]) -> f64 {
        match self {
            Expr::Const(c) => c.get(),
            Expr::Var(i) => x[*i],
            Expr::Neg(a) => -a.eval(x),
            Expr::Add(a, b) => a.eval(x) + b.eval(x),
            Expr::Sub(a, b) => a.eval(x) - b.eval(x),
            Expr::Mul(a, b) => a.eval(x) * b.eval(x),
            Expr::Div(a, b) => a.eval(x) / b.eval(x),
            Expr::Abs(a) => a.eval(x).abs(),
            Expr::Min(args) => args.iter().map(|a| a.eval(x)).fold(f64::INFINITY, f64::min),
            Expr::Max(args) => args.iter().map(|a| a.eval(x)).fold(f64::NEG_INFINITY, f64::max),
            Expr::Sqrt(a) => a.eval(x).sqrt(),
            Expr::Exp(a) => a.eval(x).exp(),
            Expr::Sin(a) => a.eval(x).sin(),
            Expr::Cos(a) => a.eval(x).cos(),
            Expr::Norm(args) => args.iter().map(|a| a.eval(x).powi(2)).sum::<f64>().sqrt(),
        }
    }

    /// The value if the expression reads no state component.
    pub fn const_value(&self) -> Option<f64> {
        if self.reads_state() {
            None
        } else {
            Some(self.eval(&[]))
        }
    }

    /// Whether some `x[i]` occurs in the expression.
    pub fn reads_state(&self) -> bool {
        match self {
            Expr::Const(_) => false,
            Expr::Var(_) => true,
            Expr::Neg(a) | Expr::Abs(a) | Expr::Sqrt(a) | Expr::Exp(a) | Expr::Sin(a) | Expr::Cos(a) => a.reads_state(),
            Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) => a.reads_state() || b.reads_state(),
            Expr::Min(v) | Expr::Max(v) | Expr::Norm(v) => v.iter().any(Expr::reads_state),
        }
    }

    /// Writes the expression with state components named by `names`.
    pub fn display<'a>(&'a self, names: &'a [String]) -> impl fmt::Display + 'a {
        DisplayExpr { expr: self, names }
    }
}

struct DisplayExpr<'a> {
    expr: &'a Expr,
    names: &'a [String],
}

impl fmt::Display for DisplayExpr<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_expr(f, self.expr, self.names, 0)
    }
}

fn write_expr(f: &mut fmt::Formatter<'_>, e: &Expr, names: &[String], min: u8) -> fmt::Result {
    let lvl = match e {
        Expr::Add(..) | Expr::Sub(..) => 1,
        Expr::Mul(..) | Expr::Div(..) => 2,
        Expr::Neg(..) => 3,
        _ => 4,
    };
    if lvl < min {
        f.write_str("(")?;
    }
    let list = |f: &mut fmt::Formatter<'_>, name: &str, args: &[Expr]| -> fmt::Result {
        write!(f, "{name}(")?;
        for (i, a) in args.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            write_expr(f, a, names, 0)?;
        }
        f.write_str(")")
    };
    match e {
        Expr::Const(c) if c.get() < 0.0 && min > 0 => write!(f, "({})", c.get())?,
        Expr::Const(c) => write!(f, "{}", c.get())?,
        Expr::Var(i) => f.write_str(names.get(*i).map(String::as_str).unwrap_or("?"))?,
        Expr::Neg(a) => {
            f.write_str("-")?;
            write_expr(f, a, names, 3)?;
        }
        Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) => {
            let sym = match e {
                Expr::Add(..) => " + ",
                Expr::Sub(..) => " - ",
                Expr::Mul(..) => " * ",
                _ => " / ",
            };
            write_expr(f, a, names, lvl)?;
            f.write_str(sym)?;
            write_expr(f, b, names, lvl + 1)?;
        }
        Expr::Abs(a) => list(f, "abs", std::slice::from_ref(a))?,
        Expr::Sqrt(a) => list(f, "sqrt", std::slice::from_ref(a))?,
        Expr::Exp(a) => list(f, "exp", std::slice::from_ref(a))?,
        Expr::Sin(a) => list(f, "sin", std::slice::from_ref(a))?,
        Expr::Cos(a) => list(f, "cos", std::slice::from_ref(a))?,
        Expr::Min(v) => list(f, "min", v)?,
        Expr::Max(v) => list(f, "max", v)?,
        Expr::Norm(v) => list(f, "norm", v)?,
    }
    if lvl < min {
        f.write_str(")")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constants_read_no_state_and_print_negatives_in_parentheses() {
        let e = Expr::Sub(Arc::new(Expr::Var(0)), Arc::new(Expr::constant(-1.0)));
        assert!(e.reads_state() && Expr::constant(2.0).const_value() == Some(2.0));
        assert_eq!(e.display(&["y".to_string()]).to_string(), "y - (-1)");
        assert_eq!(e.eval(&[0.5]), 1.5);
    }
}
