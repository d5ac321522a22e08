//! The abstract syntax tree of a `.spec` file, exactly as written: names unresolved,
//! word forms and symbols alike, parentheses dropped (the printer puts back the ones
//! precedence needs). Every node carries its byte span for diagnostics.

use super::Span;

/// A parsed file: its items in source order.
#[derive(Clone, Debug, PartialEq)]
pub struct File {
    pub items: Vec<Item>,
}

/// A name as written, with where it was written.
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    pub text: String,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    State { names: Vec<Ident>, span: Span },
    Param { name: Ident, value: f64, span: Span },
    Def { name: Ident, body: Expr, span: Span },
    Pred { name: Ident, body: Expr, span: Span },
    Spec { name: Ident, body: Expr, span: Span },
}

impl Item {
    pub fn span(&self) -> Span {
        match self {
            Item::State { span, .. }
            | Item::Param { span, .. }
            | Item::Def { span, .. }
            | Item::Pred { span, .. }
            | Item::Spec { span, .. } => *span,
        }
    }
}

/// One node of the unified expression grammar: real-valued expressions, comparisons,
/// Boolean and temporal formulas share it, and the checker assigns each node its type.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    Number(f64),
    Bool(bool),
    Name(String),
    Neg(Box<Expr>),
    Arith(ArithOp, Box<Expr>, Box<Expr>),
    Call(Function, Vec<Expr>),
    /// `(e1, ..., ek)` with k >= 2; only `dist` takes them.
    Tuple(Vec<Expr>),
    Compare(CompareOp, Box<Expr>, Box<Expr>),
    /// `e in [lo, hi]`.
    In(Box<Expr>, Box<Expr>, Box<Expr>),
    Not(Box<Expr>),
    /// `a & b & c` as one node: a flat chain keeps long conjunctions shallow.
    And(Vec<Expr>),
    Or(Vec<Expr>),
    Implies(Box<Expr>, Box<Expr>),
    Iff(Box<Expr>, Box<Expr>),
    Prefix(TemporalPrefix, Box<Expr>),
    Binary(TemporalBinary, Box<Expr>, Box<Expr>),
}

#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum ArithOp {
    Add,
    Sub,
    Mul,
    Div,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum CompareOp {
    Ge,
    Gt,
    Le,
    Lt,
    /// Parsed so that the checker can explain why it is refused.
    Eq,
    Ne,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Function {
    Abs,
    Min,
    Max,
    Sqrt,
    Exp,
    Sin,
    Cos,
    Norm,
    Dist,
}

impl Function {
    pub fn name(self) -> &'static str {
        match self {
            Function::Abs => "abs",
            Function::Min => "min",
            Function::Max => "max",
            Function::Sqrt => "sqrt",
            Function::Exp => "exp",
            Function::Sin => "sin",
            Function::Cos => "cos",
            Function::Norm => "norm",
            Function::Dist => "dist",
        }
    }

    pub fn from_name(name: &str) -> Option<Function> {
        Some(match name {
            "abs" => Function::Abs,
            "min" => Function::Min,
            "max" => Function::Max,
            "sqrt" => Function::Sqrt,
            "exp" => Function::Exp,
            "sin" => Function::Sin,
            "cos" => Function::Cos,
            "norm" => Function::Norm,
            "dist" => Function::Dist,
            _ => return None,
        })
    }
}

/// A bound inside `[a,b]` or `X[n]` as written; the checker resolves and validates it.
#[derive(Clone, Debug, PartialEq)]
pub struct Bound {
    pub negative: bool,
    pub value: BoundValue,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum BoundValue {
    /// The literal and whether it was written as an integer (no `.` or exponent).
    Number {
        value: f64,
        integer: bool,
    },
    Inf,
    Name(String),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Bounds {
    pub lo: Bound,
    pub hi: Bound,
    /// True when written `[a:b]`, which the checker refuses with a hint.
    pub colon: bool,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum TemporalPrefix {
    Next,
    WeakNext,
    NextN(Bound),
    Eventually(Option<Bounds>),
    Always(Option<Bounds>),
    StrongAlways(Bounds),
}

#[derive(Clone, Debug, PartialEq)]
pub enum TemporalBinary {
    Until(Option<Bounds>),
    Release(Option<Bounds>),
    /// Bounds here are refused by the checker; kept so it can point at them.
    WeakUntil(Option<Bounds>),
    StrongRelease(Option<Bounds>),
}

impl Expr {
    fn placeholder() -> Expr {
        Expr { kind: ExprKind::Bool(false), span: Span::default() }
    }

    fn is_leaf(&self) -> bool {
        matches!(self.kind, ExprKind::Number(_) | ExprKind::Bool(_) | ExprKind::Name(_))
    }

    /// Calls `f` on the direct sub-expressions, in source order.
    pub fn for_each_child<'e>(&'e self, mut f: impl FnMut(&'e Expr)) {
        match &self.kind {
            ExprKind::Number(_) | ExprKind::Bool(_) | ExprKind::Name(_) => {}
            ExprKind::Neg(a) | ExprKind::Not(a) | ExprKind::Prefix(_, a) => f(a),
            ExprKind::Arith(_, a, b)
            | ExprKind::Compare(_, a, b)
            | ExprKind::Implies(a, b)
            | ExprKind::Iff(a, b)
            | ExprKind::Binary(_, a, b) => {
                f(a);
                f(b);
            }
            ExprKind::In(a, b, c) => {
                f(a);
                f(b);
                f(c);
            }
            ExprKind::Call(_, v) | ExprKind::Tuple(v) | ExprKind::And(v) | ExprKind::Or(v) => v.iter().for_each(f),
        }
    }

    /// `for_each_child` for changing them.
    pub fn for_each_child_mut<'e>(&'e mut self, mut f: impl FnMut(&'e mut Expr)) {
        match &mut self.kind {
            ExprKind::Number(_) | ExprKind::Bool(_) | ExprKind::Name(_) => {}
            ExprKind::Neg(a) | ExprKind::Not(a) | ExprKind::Prefix(_, a) => f(a),
            ExprKind::Arith(_, a, b)
            | ExprKind::Compare(_, a, b)
            | ExprKind::Implies(a, b)
            | ExprKind::Iff(a, b)
            | ExprKind::Binary(_, a, b) => {
                f(a);
                f(b);
            }
            ExprKind::In(a, b, c) => {
                f(a);
                f(b);
                f(c);
            }
            ExprKind::Call(_, v) | ExprKind::Tuple(v) | ExprKind::And(v) | ExprKind::Or(v) => v.iter_mut().for_each(f),
        }
    }
}

/// Drops deep trees without recursion: a prefix chain of 100 000 `!` is a legal parse
/// (refused later for its depth) and must not overflow the stack when it is freed.
/// Children that are leaves are left to the compiler's drop glue (one level of
/// recursion); only subtrees move to the explicit stack, which spares most nodes of
/// a bushy tree the move.
impl Drop for Expr {
    fn drop(&mut self) {
        let mut stack: Vec<Expr> = Vec::new();
        let take = |e: &mut Expr, stack: &mut Vec<Expr>| {
            e.for_each_child_mut(|child| {
                if !child.is_leaf() {
                    stack.push(std::mem::replace(child, Expr::placeholder()));
                }
            })
        };
        take(self, &mut stack);
        while let Some(mut e) = stack.pop() {
            take(&mut e, &mut stack);
        }
    }
}
