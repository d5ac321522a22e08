//! The abstract syntax tree of a `.spec` file, exactly as written: names unresolved,
//! word forms and symbols alike, parentheses dropped (the printer puts back the ones
//! precedence needs). Every node carries its byte span for diagnostics.

use super::Span;

/// A parsed file: its items in source order.
#[derive(Clone, Debug, PartialEq)]
pub struct File {
    /// `state`, `param`, `def`, `pred` and `spec` items, in source order.
    pub items: Vec<Item>,
}

/// A name as written, with where it was written.
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    /// The name, exactly as written.
    pub text: String,
    /// Where it was written.
    pub span: Span,
}

/// One top-level item; each `span` covers the whole item.
#[derive(Clone, Debug, PartialEq)]
#[allow(missing_docs)] // the fields are the item's parts, named as spec-language.md names them
pub enum Item {
    /// `state x, y`: the components of the robot's state, in order.
    State { names: Vec<Ident>, span: Span },
    /// `param r = 0.5`: a constant a `--param` may override.
    Param { name: Ident, value: f64, span: Span },
    /// `def d = ...`: a named real-valued expression.
    Def { name: Ident, body: Expr, span: Span },
    /// `pred p = ...`: a named Boolean formula over the state.
    Pred { name: Ident, body: Expr, span: Span },
    /// `spec s = ...`: a temporal formula to compile.
    Spec { name: Ident, body: Expr, span: Span },
}

impl Item {
    /// Where the whole item was written.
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
    /// What the node is.
    pub kind: ExprKind,
    /// Where it was written, parentheses excluded.
    pub span: Span,
}

/// The kinds of expression nodes, in the grammar's terms.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A number literal.
    Number(f64),
    /// `true` or `false`.
    Bool(bool),
    /// A state component, `param`, `def` or `pred` name, unresolved.
    Name(String),
    /// `-e`.
    Neg(Box<Expr>),
    /// `a + b`, `a - b`, `a * b`, `a / b`.
    Arith(ArithOp, Box<Expr>, Box<Expr>),
    /// `abs(e)`, `min(a, b)`, `dist((x, y), (a, b))` and the other functions.
    Call(Function, Vec<Expr>),
    /// `(e1, ..., ek)` with k >= 2; only `dist` takes them.
    Tuple(Vec<Expr>),
    /// `a >= b` and the other comparisons: a predicate.
    Compare(CompareOp, Box<Expr>, Box<Expr>),
    /// `e in [lo, hi]`.
    In(Box<Expr>, Box<Expr>, Box<Expr>),
    /// `!f` (or `not f`).
    Not(Box<Expr>),
    /// `a & b & c` as one node: a flat chain keeps long conjunctions shallow.
    And(Vec<Expr>),
    /// `a | b | c` as one node.
    Or(Vec<Expr>),
    /// `a -> b`.
    Implies(Box<Expr>, Box<Expr>),
    /// `a <-> b`.
    Iff(Box<Expr>, Box<Expr>),
    /// A unary temporal operator (`X`, `F[a,b]`, `G`, ...) and its operand.
    Prefix(TemporalPrefix, Box<Expr>),
    /// A binary temporal operator (`U`, `R`, ...) and its operands.
    Binary(TemporalBinary, Box<Expr>, Box<Expr>),
}

/// `+`, `-`, `*`, `/`.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
#[allow(missing_docs)] // the variants are the four operators
pub enum ArithOp {
    Add,
    Sub,
    Mul,
    Div,
}

/// `>=`, `>`, `<=`, `<`, and the refused `==`, `!=`.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum CompareOp {
    /// `>=`.
    Ge,
    /// `>`.
    Gt,
    /// `<=`.
    Le,
    /// `<`.
    Lt,
    /// `==`: parsed so that the checker can explain why it is refused.
    Eq,
    /// `!=`: refused like `==`.
    Ne,
}

/// The built-in functions (spec-language.md lists what each takes).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
#[allow(missing_docs)] // each variant is the function of its name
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
    /// The name a spec writes.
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

    /// The function a spec names, if it is one.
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
    /// Written with a leading `-`.
    pub negative: bool,
    /// The number, `inf` or name.
    pub value: BoundValue,
    /// Where it was written.
    pub span: Span,
}

/// What a bound is written as.
#[derive(Clone, Debug, PartialEq)]
pub enum BoundValue {
    /// The literal and whether it was written as an integer (no `.` or exponent).
    #[allow(missing_docs)]
    Number { value: f64, integer: bool },
    /// `inf`.
    Inf,
    /// A `param`'s name.
    Name(String),
}

/// An interval `[lo, hi]` after a temporal operator.
#[derive(Clone, Debug, PartialEq)]
pub struct Bounds {
    /// The lower end.
    pub lo: Bound,
    /// The upper end.
    pub hi: Bound,
    /// True when written `[a:b]`, which the checker refuses with a hint.
    pub colon: bool,
    /// From `[` to `]`.
    pub span: Span,
}

/// The unary temporal operators (semantics.md section 2 defines each).
#[derive(Clone, Debug, PartialEq)]
pub enum TemporalPrefix {
    /// `X`: strong next (there is a next step).
    Next,
    /// `WX`: weak next (true at the last step).
    WeakNext,
    /// `X[n]`: n strong nexts.
    NextN(Bound),
    /// `F` or `F[a,b]`.
    Eventually(Option<Bounds>),
    /// `G` or `G[a,b]` (weak: the window may run past the trace).
    Always(Option<Bounds>),
    /// `G![a,b]`: the whole window must lie in the trace.
    StrongAlways(Bounds),
}

/// The binary temporal operators (semantics.md section 2 defines each).
#[derive(Clone, Debug, PartialEq)]
pub enum TemporalBinary {
    /// `U` or `U[a,b]`.
    Until(Option<Bounds>),
    /// `R` or `R[a,b]`.
    Release(Option<Bounds>),
    /// `W`; bounds here are refused by the checker, kept so it can point at them.
    WeakUntil(Option<Bounds>),
    /// `M` (strong release); bounds refused like `W`'s.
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
