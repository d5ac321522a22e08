//! Name resolution, typing and lowering of a parsed file, collecting every error of
//! the file in one run. Error codes: E01xx names, E02xx types, E03xx bounds and
//! windows, E04xx items.

use rustc_hash::FxHashMap as HashMap;
use std::sync::Arc;

use super::expr::Expr;
use super::formula::{Formula, Window};
use super::{Param, Program};
use crate::syntax::ast::{self, ArithOp, BoundValue, CompareOp, ExprKind, Item, TemporalBinary, TemporalPrefix};
use crate::syntax::{Diagnostic, Span};

mod bounds;
mod calls;
mod file;

use file::one_line;
mod names;
mod options;
mod share;
mod size;

pub use file::FileChecker;
pub use options::{CheckError, CheckOptions, DEFAULT_MAX_DEPTH, DEFAULT_MAX_EXPANDED};

const RESERVED: &[&str] = &[
    "state",
    "param",
    "def",
    "pred",
    "spec",
    "true",
    "false",
    "inf",
    "in",
    "X",
    "WX",
    "F",
    "G",
    "U",
    "R",
    "W",
    "M",
    "not",
    "and",
    "or",
    "implies",
    "iff",
    "next",
    "weak_next",
    "eventually",
    "always",
    "until",
    "release",
    "weak_until",
    "strong_release",
    "abs",
    "min",
    "max",
    "sqrt",
    "exp",
    "sin",
    "cos",
    "norm",
    "dist",
];

/// Largest step count a bound may name; larger windows could never be compiled.
const MAX_BOUND: u64 = 1 << 30;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    State,
    Param,
    Def,
    Pred,
    Spec,
}

impl Kind {
    fn describe(self) -> &'static str {
        match self {
            Kind::State => "a state component",
            Kind::Param => "a param",
            Kind::Def => "a def",
            Kind::Pred => "a pred",
            Kind::Spec => "a spec",
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Symbol {
    kind: Kind,
    /// Index into the table of its kind.
    index: usize,
    span: Span,
    /// Nodes a use of it adds to what names it: 1, as every item is one shared node,
    /// or `u64::MAX` once a limit refused it (so that what grows from it is skipped).
    expanded: u64,
    /// How deeply its body nests with every name replaced by its definition (1 for a
    /// state component or a param): what the recursive passes descend.
    depth: u64,
}

/// A comparison before numbering: its `mu`, how it was written, and how a person
/// reads it holding and failing.
#[derive(Clone, Debug, PartialEq)]
struct Atom {
    mu: Arc<Expr>,
    span: Span,
    holds: String,
    fails: String,
}

/// A pred's or spec's formula, shared by every item that names it; `None` where
/// lowering reported an error.
type Lowered = Option<Arc<Formula<Atom>>>;

/// A pred or spec named in an item's body, by its index among its kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Use {
    Pred(usize),
    Spec(usize),
}

struct Checker<'a> {
    source: &'a str,
    diags: Vec<Diagnostic>,
    symbols: HashMap<String, Symbol>,
    state: Vec<String>,
    state_span: Option<Span>,
    params: Vec<Param>,
    defs: Vec<Option<Arc<Expr>>>,
    /// Every expression node built, so that each is built once.
    interner: share::Interner,
    preds: Vec<Lowered>,
    pred_names: Vec<(String, Span)>,
    specs: Vec<(String, Span, Lowered)>,
    /// The preds and specs the item being lowered names, then each pred's and each
    /// spec's (parallel to `preds` and `specs`): what names a spec's predicates.
    uses: Vec<Use>,
    pred_uses: Vec<Vec<Use>>,
    spec_uses: Vec<Vec<Use>>,
    /// What lowering writes out for each pred (`size::admit_lowered`), parallel to
    /// `preds`.
    pred_nodes: Vec<u64>,
    /// The item being checked (between items, the next one): its index in the file.
    current_item: usize,
    undefined: Vec<names::Undefined>,
    /// Expanded nodes of the items lowered so far, against `max_expanded`.
    expanded_total: u64,
    max_expanded: u64,
    /// Deepest nesting an item may have with every name replaced (`max_depth`).
    max_depth: u64,
    /// Whether an item was refused for its expanded size or depth: the later ones that
    /// grow from it are skipped without saying so again.
    expansion_refused: bool,
}

/// Checks a parsed file and lowers its specs; see the module documentation.
pub fn check(file: &ast::File, source: &str, options: &CheckOptions) -> Result<Program, CheckError> {
    let mut checker = FileChecker::new(source, options);
    checker.items(&file.items);
    checker.finish()
}

impl<'a> Checker<'a> {
    fn error(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    fn line_of(&self, span: Span) -> usize {
        self.source.get(..span.start as usize).map(|s| s.matches('\n').count() + 1).unwrap_or(1)
    }

    /// Declares a name; false if it is refused (reserved or taken).
    fn declare(&mut self, name: &ast::Ident, kind: Kind, index: usize) -> bool {
        self.declare_sized(name, kind, index, Some(size::Size { expanded: 1, depth: 1 }))
    }

    /// Declares an item's name with its size; `None` (refused by a limit) makes every
    /// item that uses it too large as well, without saying so again.
    fn declare_sized(&mut self, name: &ast::Ident, kind: Kind, index: usize, size: Option<size::Size>) -> bool {
        let size::Size { expanded, depth } = size.unwrap_or(size::Size { expanded: u64::MAX, depth: u64::MAX });
        if RESERVED.contains(&name.text.as_str()) {
            self.error(
                Diagnostic::new(
                    "E0101",
                    format!("`{}` is a reserved word and cannot name {}", name.text, kind.describe()),
                    name.span,
                    "reserved word",
                )
                .with_help(format!("choose another name, such as `{}_`", name.text)),
            );
            return false;
        }
        if let Some(prev) = self.symbols.get(&name.text) {
            let prev = *prev;
            self.error(
                Diagnostic::new("E0102", format!("`{}` is defined twice", name.text), name.span, "defined again here")
                    .with_secondary(prev.span, format!("first defined here, as {}", prev.kind.describe()))
                    .with_help("items share one namespace; rename one of them"),
            );
            return false;
        }
        self.symbols.insert(name.text.clone(), Symbol { kind, index, span: name.span, expanded, depth });
        true
    }

    fn item(&mut self, item: &Item, overrides: &HashMap<&str, f64>) {
        match item {
            Item::State { names, span } => {
                if let Some(first) = self.state_span {
                    self.error(
                        Diagnostic::new("E0402", "the file has a second `state` item", *span, "second `state` item")
                            .with_secondary(first, "the first `state` item")
                            .with_help("list every component in one `state` item"),
                    );
                    return;
                }
                self.state_span = Some(*span);
                for n in names {
                    let idx = self.state.len();
                    if self.declare(n, Kind::State, idx) {
                        self.state.push(n.text.clone());
                    } else {
                        // Keep indices aligned with the declared order.
                        self.state.push(format!("{}#{idx}", n.text));
                    }
                }
            }
            Item::Param { name, value, span } => {
                let value = overrides.get(name.text.as_str()).copied().unwrap_or(*value);
                if !value.is_finite() {
                    self.error(Diagnostic::new(
                        "E0201",
                        "this number is too large to represent",
                        *span,
                        "not a finite number",
                    ));
                }
                let idx = self.params.len();
                if self.declare(name, Kind::Param, idx) {
                    self.params.push(Param { name: name.text.clone(), value, span: *span });
                }
            }
            Item::Def { name, body, .. } => {
                let size = self.admit(name, body);
                let lowered = if size.is_some() { self.real(body) } else { None };
                let lowered = lowered.map(|e| self.interner.share(e));
                let idx = self.defs.len();
                if self.declare_sized(name, Kind::Def, idx, size.map(size::Size::shared)) {
                    self.defs.push(lowered);
                }
            }
            Item::Pred { name, body, .. } => {
                let size = self.admit(name, body);
                self.uses.clear();
                let lowered = if size.is_some() { self.formula(body, false) } else { None };
                let (lowered, size, nodes) = self.admit_lowered_item(name, lowered, size, false);
                let idx = self.preds.len();
                if self.declare_sized(name, Kind::Pred, idx, size.map(size::Size::shared)) {
                    self.preds.push(lowered);
                    self.pred_nodes.push(nodes);
                    self.pred_names.push((name.text.clone(), name.span));
                    self.pred_uses.push(std::mem::take(&mut self.uses));
                }
            }
            Item::Spec { name, body, span } => {
                let size = self.admit(name, body);
                self.uses.clear();
                let lowered = if size.is_some() { self.formula(body, true) } else { None };
                let (lowered, size, _) = self.admit_lowered_item(name, lowered, size, true);
                let idx = self.specs.len();
                if self.declare_sized(name, Kind::Spec, idx, size.map(size::Size::shared)) {
                    self.specs.push((name.text.clone(), *span, lowered));
                    self.spec_uses.push(std::mem::take(&mut self.uses));
                }
            }
        }
    }

    /// A lowered pred or spec checked against what lowering will write out for it
    /// (`size::admit_lowered`): refused, it is not lowered and has no size (so what
    /// names it is skipped), and counts no nodes.
    fn admit_lowered_item(
        &mut self,
        name: &ast::Ident,
        lowered: Lowered,
        size: Option<size::Size>,
        spec: bool,
    ) -> (Lowered, Option<size::Size>, u64) {
        let Some(f) = lowered else { return (None, size, 0) };
        match self.admit_lowered(name, &f, spec) {
            Some(nodes) => (Some(f), size, nodes),
            None => (None, None, 0),
        }
    }

    /// Lowers a real-valued expression.
    fn real(&mut self, e: &ast::Expr) -> Option<Expr> {
        match &e.kind {
            ExprKind::Number(v) => {
                if v.is_finite() {
                    Some(Expr::constant(*v))
                } else {
                    self.error(Diagnostic::new(
                        "E0201",
                        "this number is too large to represent",
                        e.span,
                        "not a finite number",
                    ));
                    None
                }
            }
            ExprKind::Name(n) => {
                let sym = self.lookup(n, e.span)?;
                match sym.kind {
                    Kind::State => Some(Expr::Var(sym.index)),
                    Kind::Param => Some(Expr::constant(self.params[sym.index].value)),
                    Kind::Def => self.defs[sym.index].as_deref().cloned(),
                    Kind::Pred | Kind::Spec => {
                        self.error(
                            Diagnostic::new(
                                "E0202",
                                format!("`{n}` is {}, a formula, where a number is needed", sym.kind.describe()),
                                e.span,
                                "a formula, not a number",
                            )
                            .with_secondary(sym.span, "defined here"),
                        );
                        None
                    }
                }
            }
            // `-` of a literal is folded (exactly, in IEEE arithmetic): `-1.0` is the
            // constant -1, as a reader expects in a printed predicate.
            ExprKind::Neg(a) => Some(match self.real(a)? {
                Expr::Const(c) => Expr::constant(-c.get()),
                other => Expr::Neg(self.interner.share(other)),
            }),
            ExprKind::Arith(op, a, b) => {
                let (a, b) = (self.real(a), self.real(b));
                let (a, b) = (self.interner.share(a?), self.interner.share(b?));
                Some(match op {
                    ArithOp::Add => Expr::Add(a, b),
                    ArithOp::Sub => Expr::Sub(a, b),
                    ArithOp::Mul => Expr::Mul(a, b),
                    ArithOp::Div => Expr::Div(a, b),
                })
            }
            ExprKind::Call(f, args) => self.call(*f, args, e.span),
            ExprKind::Tuple(_) => {
                self.error(
                    Diagnostic::new("E0203", "a tuple is not a number", e.span, "tuple")
                        .with_help("tuples are the arguments of `dist((a1, a2), (b1, b2))`"),
                );
                None
            }
            _ => {
                self.error(
                    Diagnostic::new("E0204", "expected a real-valued expression, found a formula", e.span, "a formula")
                        .with_help(
                            "arithmetic and functions take numbers: state components, params, defs and literals",
                        ),
                );
                None
            }
        }
    }

    /// The atom `mu >= 0` written at `span`, read as `left >= right` (or `<=` when not
    /// `ge`) in the source's words. Semantics reads `>` as `>=` (a predicate holds where
    /// `mu >= 0`), so the reading says `>=` and its failure `<`.
    fn atom(&mut self, mu: Expr, span: Span, left: Span, ge: bool, right: Span) -> Atom {
        let mu = self.interner.share(mu);
        let words = |s: Span| one_line(self.source.get(s.range()).unwrap_or(""));
        let (l, r) = (words(left), words(right));
        let (holds, fails) = if ge { (">=", "<") } else { ("<=", ">") };
        Atom { mu, span, holds: format!("{l} {holds} {r}"), fails: format!("{l} {fails} {r}") }
    }

    /// Lowers a formula; `temporal` is false inside `pred` items. A pred or spec it
    /// names is shared, not copied.
    fn formula(&mut self, e: &ast::Expr, temporal: bool) -> Lowered {
        let f = match &e.kind {
            ExprKind::Bool(true) => Formula::True,
            ExprKind::Bool(false) => Formula::False,
            ExprKind::Name(n) => {
                let sym = self.lookup(n, e.span)?;
                match sym.kind {
                    Kind::Pred => {
                        self.uses.push(Use::Pred(sym.index));
                        return self.preds[sym.index].clone();
                    }
                    Kind::Spec if temporal => {
                        self.uses.push(Use::Spec(sym.index));
                        return self.specs[sym.index].2.clone();
                    }
                    Kind::Spec => {
                        self.error(
                            Diagnostic::new(
                                "E0207",
                                format!("a pred cannot use the spec `{n}`"),
                                e.span,
                                "a temporal formula",
                            )
                            .with_secondary(sym.span, "defined here as a spec")
                            .with_help("preds are about one state; make this item a `spec`"),
                        );
                        return None;
                    }
                    _ => {
                        self.error(
                            Diagnostic::new(
                                "E0208",
                                format!("expected a formula, found `{n}`, {}", sym.kind.describe()),
                                e.span,
                                "a number, not a formula",
                            )
                            .with_help(format!("compare it, for example `{n} >= 0`")),
                        );
                        return None;
                    }
                }
            }
            ExprKind::Compare(op, a, b) => {
                let (la, lb) = (self.real(a), self.real(b));
                let (ge, strict_name) = match op {
                    CompareOp::Ge | CompareOp::Gt => (true, ""),
                    CompareOp::Le | CompareOp::Lt => (false, ""),
                    CompareOp::Eq | CompareOp::Ne => (true, if *op == CompareOp::Eq { "==" } else { "!=" }),
                };
                if !strict_name.is_empty() {
                    self.error(
                        Diagnostic::new("E0209", format!("`{strict_name}` is not a predicate specc can plan with"), e.span, format!("`{strict_name}` here"))
                            .with_help("equality of real numbers holds on a set of measure zero, so it gives no gradient and no robustness; write a tolerance such as `abs(a - b) <= 0.01` (or its negation)"),
                    );
                    return None;
                }
                let (la, lb) = (la?, lb?);
                let (la, lb) = (self.interner.share(la), self.interner.share(lb));
                let mu = if ge { Expr::Sub(la, lb) } else { Expr::Sub(lb, la) };
                Formula::Atom(self.atom(mu, e.span, a.span, ge, b.span))
            }
            ExprKind::In(x, lo, hi) => {
                let (lx, llo, lhi) = (self.real(x), self.real(lo), self.real(hi));
                let (lx, llo, lhi) = (lx?, llo?, lhi?);
                if let (Some(a), Some(b)) = (llo.const_value(), lhi.const_value()) {
                    if a > b {
                        self.error(
                            Diagnostic::new(
                                "E0301",
                                format!("the interval [{a}, {b}] is empty"),
                                lo.span.join(hi.span),
                                "lower end above upper end",
                            )
                            .with_help("write the lower end first"),
                        );
                        return None;
                    }
                }
                let (lx, llo, lhi) = (self.interner.share(lx), self.interner.share(llo), self.interner.share(lhi));
                let above = self.atom(Expr::Sub(lx.clone(), llo), e.span, x.span, true, lo.span);
                let below = self.atom(Expr::Sub(lhi, lx), e.span, x.span, false, hi.span);
                Formula::And(vec![Arc::new(Formula::Atom(above)), Arc::new(Formula::Atom(below))])
            }
            ExprKind::Not(a) => Formula::Not(self.formula(a, temporal)?),
            ExprKind::And(v) | ExprKind::Or(v) => {
                let parts: Vec<Option<Arc<Formula<Atom>>>> = v.iter().map(|p| self.formula(p, temporal)).collect();
                let parts: Vec<Arc<Formula<Atom>>> = parts.into_iter().collect::<Option<_>>()?;
                if matches!(e.kind, ExprKind::And(_)) {
                    Formula::And(parts)
                } else {
                    Formula::Or(parts)
                }
            }
            ExprKind::Implies(a, b) | ExprKind::Iff(a, b) => {
                let (fa, fb) = (self.formula(a, temporal), self.formula(b, temporal));
                let (fa, fb) = (fa?, fb?);
                if matches!(e.kind, ExprKind::Implies(..)) {
                    Formula::Implies(fa, fb)
                } else {
                    Formula::Iff(fa, fb)
                }
            }
            ExprKind::Prefix(p, a) => {
                if !temporal {
                    return self.no_temporal(e.span);
                }
                let inner = self.formula(a, temporal);
                match p {
                    TemporalPrefix::Next => Formula::Next(inner?),
                    TemporalPrefix::WeakNext => Formula::WeakNext(inner?),
                    TemporalPrefix::NextN(n) => {
                        let n = self.bound(n, false);
                        let (n, inner) = (n?, inner?);
                        let n = n.expect("bound() refuses inf here");
                        match n {
                            0 => return Some(inner),
                            1 => Formula::Next(inner),
                            _ => Formula::Eventually(Window::new(n, Some(n)), inner),
                        }
                    }
                    TemporalPrefix::Eventually(b) => {
                        let w = self.window(b.as_ref(), true);
                        Formula::Eventually(w?, inner?)
                    }
                    TemporalPrefix::Always(b) => {
                        let w = self.window(b.as_ref(), true);
                        Formula::Always(w?, inner?)
                    }
                    TemporalPrefix::StrongAlways(b) => {
                        if matches!(b.hi.value, BoundValue::Inf) {
                            self.error(
                                Diagnostic::new("E0305", "`G!` needs a finite window", b.hi.span, "`inf` here")
                                    .with_help(
                                    "`G!` asks the whole window to fit in the trace; for an unbounded window use `G`",
                                ),
                            );
                            return None;
                        }
                        let w = self.window(Some(b), false);
                        let (w, inner) = (w?, inner?);
                        Formula::StrongAlways(w.lo, w.hi.expect("inf refused above"), inner)
                    }
                }
            }
            ExprKind::Binary(op, a, b) => {
                if !temporal {
                    return self.no_temporal(e.span);
                }
                let (fa, fb) = (self.formula(a, temporal), self.formula(b, temporal));
                let (bounds, word, boundable) = match op {
                    TemporalBinary::Until(bd) => (bd, "U", true),
                    TemporalBinary::Release(bd) => (bd, "R", true),
                    TemporalBinary::WeakUntil(bd) => (bd, "W", false),
                    TemporalBinary::StrongRelease(bd) => (bd, "M", false),
                };
                if !boundable {
                    if let Some(bd) = bounds {
                        self.error(
                            Diagnostic::new("E0306", format!("`{word}` takes no bounds"), bd.span, "bounds here")
                                .with_help(format!("`{word}` is unbounded; for a window use `U[a,b]` or `R[a,b]`")),
                        );
                        return None;
                    }
                }
                let w = self.window(bounds.as_ref(), true);
                let (w, fa, fb) = (w?, fa?, fb?);
                match op {
                    TemporalBinary::Until(_) => Formula::Until(w, fa, fb),
                    TemporalBinary::Release(_) => Formula::Release(w, fa, fb),
                    TemporalBinary::WeakUntil(_) => Formula::WeakUntil(fa, fb),
                    TemporalBinary::StrongRelease(_) => Formula::StrongRelease(fa, fb),
                }
            }
            _ => {
                self.error(
                    Diagnostic::new(
                        "E0210",
                        "expected a formula, found a real-valued expression",
                        e.span,
                        "a number, not a formula",
                    )
                    .with_help("compare it with something, for example `... >= 0`"),
                );
                return None;
            }
        };
        Some(Arc::new(f))
    }

    fn no_temporal(&mut self, span: Span) -> Lowered {
        self.error(
            Diagnostic::new("E0211", "a temporal operator inside a `pred` or `def`", span, "temporal formula here")
                .with_help("preds are about one state; put temporal operators in a `spec`"),
        );
        None
    }
}
