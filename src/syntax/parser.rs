//! Text to AST. pest does the recognising; this file walks its pairs into `ast` nodes
//! and turns pest's failures into diagnostics that say what was expected in words.
//!
//! Two guards run before pest so that no input can exhaust the stack or the memory:
//! a size limit, and a scan that bounds how deeply brackets nest (the grammar nests
//! only through brackets). After parsing, the AST's depth is bounded as well, since
//! prefix chains such as `!!!!a` are read flat but build a deep tree.

use pest::iterators::Pair;
use pest::Parser as _;

use super::ast::*;
use super::grammar::{Rule, SpecParser};
use super::syntax_error::pest_error;
use super::{Diagnostic, Span};

/// Bounds on what the front end accepts, so that hostile input fails fast.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Longest source accepted, in bytes.
    pub max_bytes: usize,
    /// Deepest nesting of `(`/`[` the parser descends into.
    pub max_bracket_depth: usize,
    /// Deepest AST the later, recursive passes walk.
    pub max_ast_depth: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits { max_bytes: 16 << 20, max_bracket_depth: 256, max_ast_depth: 1000 }
    }
}

/// Parses a whole file. On failure the diagnostics say where and what was expected.
pub fn parse(source: &str, limits: Limits) -> Result<File, Vec<Diagnostic>> {
    if source.len() > limits.max_bytes {
        return Err(vec![Diagnostic::new(
            "E0003",
            format!("the file is {} bytes; specc reads spec files of at most {} bytes", source.len(), limits.max_bytes),
            Span::new(0, 0),
            "file starts here",
        )]);
    }
    if let Some((offset, depth)) = bracket_depth_exceeded(source, limits.max_bracket_depth) {
        return Err(vec![Diagnostic::new(
            "E0002",
            format!("brackets nest more than {depth} levels deep"),
            Span::new(offset, offset + 1),
            format!("nesting level {} starts here", depth + 1),
        )
        .with_help("name inner parts with `pred` or `spec` items to keep formulas shallow")]);
    }
    let items = items_of(source, limits.max_ast_depth).map_err(|e| match e {
        // Parsed again with pest's attempt tracking on; see pest_error.
        ItemsError::Syntax(e) => vec![pest_error(*e, source)],
        ItemsError::Walk(d) => vec![*d],
    })?;
    Ok(File { items })
}

/// Why a text has no items: pest refused it, or the walk over its pairs did (or
/// found an item nested too deeply).
pub(super) enum ItemsError {
    Syntax(Box<pest::error::Error<Rule>>),
    Walk(Box<Diagnostic>),
}

/// The items of a file.
pub(super) fn items_of(text: &str, max_ast_depth: usize) -> Result<Vec<Item>, ItemsError> {
    let mut pairs = SpecParser::parse(Rule::file, text).map_err(|e| ItemsError::Syntax(Box::new(e)))?;
    let file_pair = pairs.next().expect("pest returns the `file` pair for a successful parse");
    let mut items = Vec::new();
    for pair in file_pair.into_inner() {
        if pair.as_rule() == Rule::EOI {
            break;
        }
        items.push(item(pair).map_err(ItemsError::Walk)?);
    }
    check_depth(&items, max_ast_depth).map_err(ItemsError::Walk)?;
    Ok(items)
}

/// The pair's span without trailing white space: pest leaves the white space it
/// skipped before a failed optional tail inside the pair. Expression nodes take their
/// spans from their children instead (see `expr`), which also drops trailing comments.
fn span_of(pair: &Pair<Rule>) -> Span {
    let s = pair.as_span();
    let trimmed = s.as_str().trim_end();
    Span::new(s.start(), s.start() + trimmed.len())
}

fn ident(pair: Pair<Rule>) -> Ident {
    Ident { text: pair.as_str().to_string(), span: span_of(&pair) }
}

fn item(pair: Pair<Rule>) -> Result<Item, Box<Diagnostic>> {
    let span = span_of(&pair);
    let rule = pair.as_rule();
    let mut inner = pair.into_inner();
    let _keyword = inner.next();
    match rule {
        Rule::state_item => Ok(Item::State { names: inner.map(ident).collect(), span }),
        Rule::param_item => {
            let name = ident(inner.next().expect("grammar: param has a name"));
            let value_pair = inner.next().expect("grammar: param has a value");
            let negative = value_pair.as_str().trim_start().starts_with('-');
            let number = value_pair
                .into_inner()
                .find(|p| p.as_rule() == Rule::number)
                .expect("grammar: param value has a number");
            let magnitude = parse_number(number.as_str());
            Ok(Item::Param { name, value: if negative { -magnitude } else { magnitude }, span })
        }
        Rule::def_item | Rule::pred_item | Rule::spec_item => {
            let name = ident(inner.next().expect("grammar: item has a name"));
            let body = expr(inner.next().expect("grammar: item has a body"))?;
            Ok(match rule {
                Rule::def_item => Item::Def { name, body, span },
                Rule::pred_item => Item::Pred { name, body, span },
                _ => Item::Spec { name, body, span },
            })
        }
        _ => unreachable!("grammar: `item` has five alternatives"),
    }
}

fn parse_number(text: &str) -> f64 {
    // The grammar admits only digit strings with an optional fraction and exponent,
    // which `f64::from_str` always accepts (overflow gives inf, refused by the checker).
    text.parse().unwrap_or(f64::INFINITY)
}

fn boxed(e: Expr) -> Box<Expr> {
    Box::new(e)
}

/// One operand of a formula's flat run: its prefix operators, its minus signs and
/// its primary, in source order.
struct Term<'i> {
    prefixes: Vec<Pair<'i, Rule>>,
    minuses: Vec<Pair<'i, Rule>>,
    primary: Pair<'i, Rule>,
}

/// A formula's run: operands, and what stands between them.
enum Token<'i> {
    Term(Term<'i>),
    /// An infix operator and its binding power (`level`).
    Op(Pair<'i, Rule>, u8),
    In(Pair<'i, Rule>),
}

/// Binding power of an infix operator, loosest first; prefix operators sit at
/// `PREFIX`, between the temporal binaries and the comparisons.
fn level(op: &Pair<Rule>) -> u8 {
    match (op.as_rule(), op.as_str()) {
        (Rule::binary_temporal, _) => 5,
        (Rule::logic_op, "<->" | "iff") => 1,
        (Rule::logic_op, "->" | "implies") => 2,
        (Rule::logic_op, "|" | "or") => 3,
        (Rule::logic_op, _) => 4, // `&`, `and`
        (_, "+" | "-") => 8,
        (_, "*" | "/") => 9,
        _ => 7, // the comparisons
    }
}

const PREFIX: u8 = 6;
const COMPARISON: u8 = 7;

/// Walks an expression pair: a `formula` by precedence climbing over its flat run,
/// anything else as the primary it is.
/// (Errors are boxed: the result moves through every precedence level.)
fn expr(pair: Pair<Rule>) -> Result<Expr, Box<Diagnostic>> {
    let span = span_of(&pair);
    Ok(match pair.as_rule() {
        Rule::formula => {
            let mut tokens = Vec::new();
            let mut prefixes = Vec::new();
            for p in pair.into_inner() {
                match p.as_rule() {
                    Rule::prefix => prefixes.push(p),
                    Rule::in_range => tokens.push(Token::In(p)),
                    Rule::operand => {
                        // Its minus signs, then its primary.
                        let mut minuses = Vec::new();
                        let mut primary = None;
                        for q in p.into_inner() {
                            if q.as_rule() == Rule::minus {
                                minuses.push(q);
                            } else {
                                primary = Some(q);
                            }
                        }
                        let primary = primary.expect("grammar: an operand ends in a primary");
                        tokens.push(Token::Term(Term { prefixes: std::mem::take(&mut prefixes), minuses, primary }));
                    }
                    r if is_infix(r) => {
                        let at = level(&p);
                        tokens.push(Token::Op(p, at));
                    }
                    r => unreachable!("grammar: {r:?} in a formula's run"),
                }
            }
            let mut climb = Climb { tokens: tokens.into_iter().peekable() };
            let e = climb.level(1)?;
            // The grammar lets arithmetic follow `in [a, b]`, which no level takes.
            if let Some(Token::Op(op, _) | Token::In(op)) = climb.tokens.next() {
                let op_span = span_of(&op);
                return Err(Box::new(
                    Diagnostic::new(
                        "E0001",
                        format!("syntax error: `{}` cannot follow a comparison", op.as_str().trim()),
                        op_span,
                        "after a comparison",
                    )
                    .with_secondary(e.span, "this ends in a comparison")
                    .with_help("a comparison is true or false; to compare a sum, write it first: `x + 1 in [0, 2]`"),
                ));
            }
            e
        }
        Rule::number => Expr { kind: ExprKind::Number(parse_number(pair.as_str())), span },
        Rule::kw_true => Expr { kind: ExprKind::Bool(true), span },
        Rule::kw_false => Expr { kind: ExprKind::Bool(false), span },
        Rule::name => Expr { kind: ExprKind::Name(pair.as_str().to_string()), span },
        Rule::call => {
            let mut inner = pair.into_inner();
            let f = Function::from_name(inner.next().expect("grammar: call has a function").as_str())
                .expect("grammar: function names match Function");
            Expr { kind: ExprKind::Call(f, inner.map(expr).collect::<Result<_, _>>()?), span }
        }
        Rule::group => {
            let mut elements: Vec<Expr> = pair.into_inner().map(expr).collect::<Result<_, _>>()?;
            if elements.len() == 1 {
                elements.pop().expect("length checked")
            } else {
                Expr { kind: ExprKind::Tuple(elements), span }
            }
        }
        r => unreachable!("grammar: {r:?} is not an expression rule"),
    })
}

fn is_infix(rule: Rule) -> bool {
    matches!(rule, Rule::logic_op | Rule::binary_temporal | Rule::arith_op)
}

/// Precedence climbing over a formula's run. It recurses once per precedence level
/// (ten), never once per operator or prefix, so long chains cost no stack.
struct Climb<'i> {
    tokens: std::iter::Peekable<std::vec::IntoIter<Token<'i>>>,
}

impl<'i> Climb<'i> {
    /// The rule of the next operator if it binds at exactly `at`.
    fn op_at(&mut self, at: u8) -> bool {
        match self.tokens.peek() {
            Some(Token::Op(_, level)) => *level == at,
            Some(Token::In(_)) => at == COMPARISON,
            _ => false,
        }
    }

    fn level(&mut self, at: u8) -> Result<Expr, Box<Diagnostic>> {
        match at {
            1..=5 => {
                let first = self.level(at + 1)?;
                // Most operands stand alone at most levels: no lists for them.
                if !self.op_at(at) {
                    return Ok(first);
                }
                let mut operands = vec![first];
                let mut ops = Vec::new();
                while self.op_at(at) {
                    let Some(Token::Op(op, _)) = self.tokens.next() else { unreachable!("op_at saw an operator") };
                    ops.push(op);
                    operands.push(self.level(at + 1)?);
                }
                Ok(fold(at, operands, ops))
            }
            PREFIX => {
                let prefixes = match self.tokens.peek_mut() {
                    Some(Token::Term(t)) => std::mem::take(&mut t.prefixes),
                    _ => Vec::new(),
                };
                let mut e = self.level(COMPARISON)?;
                for p in prefixes.into_iter().rev() {
                    let full = Span { start: span_of(&p).start, end: e.span.end };
                    e = prefix(p, e, full);
                }
                Ok(e)
            }
            COMPARISON => {
                let lhs = self.level(COMPARISON + 1)?;
                let e = match self.tokens.peek() {
                    Some(Token::In(_)) => {
                        let Some(Token::In(range)) = self.tokens.next() else { unreachable!("peeked `in`") };
                        let range = range.into_inner().nth(1).expect("grammar: `in` has a range");
                        let span = lhs.span.join(span_of(&range));
                        let mut bounds = range.into_inner();
                        let lo = expr(bounds.next().expect("grammar: range has lo"))?;
                        let hi = expr(bounds.next().expect("grammar: range has hi"))?;
                        Expr { kind: ExprKind::In(boxed(lhs), boxed(lo), boxed(hi)), span }
                    }
                    Some(Token::Op(_, COMPARISON)) => {
                        let Some(Token::Op(op, _)) = self.tokens.next() else { unreachable!("peeked a comparison") };
                        let cmp = match op.as_str() {
                            ">=" => CompareOp::Ge,
                            ">" => CompareOp::Gt,
                            "<=" => CompareOp::Le,
                            "==" => CompareOp::Eq,
                            "!=" => CompareOp::Ne,
                            _ => CompareOp::Lt,
                        };
                        let rhs = self.level(COMPARISON + 1)?;
                        let span = lhs.span.join(rhs.span);
                        Expr { kind: ExprKind::Compare(cmp, boxed(lhs), boxed(rhs)), span }
                    }
                    _ => return Ok(lhs),
                };
                if self.op_at(COMPARISON) {
                    let at = match self.tokens.peek() {
                        Some(Token::Op(p, _)) | Some(Token::In(p)) => span_of(p),
                        _ => unreachable!("op_at saw an operator"),
                    };
                    return Err(Box::new(
                        Diagnostic::new("E0001", "comparisons do not chain", at, "a second comparison")
                            .with_secondary(e.span, "this is already a comparison")
                            .with_help("join two comparisons with `&`: `a < b & b < c`"),
                    ));
                }
                Ok(e)
            }
            8 | 9 => {
                let mut e = self.level(at + 1)?;
                while self.op_at(at) {
                    let Some(Token::Op(op, _)) = self.tokens.next() else { unreachable!("op_at saw an operator") };
                    let op = match op.as_str() {
                        "+" => ArithOp::Add,
                        "-" => ArithOp::Sub,
                        "*" => ArithOp::Mul,
                        _ => ArithOp::Div,
                    };
                    let rhs = self.level(at + 1)?;
                    let s = e.span.join(rhs.span);
                    e = Expr { kind: ExprKind::Arith(op, boxed(e), boxed(rhs)), span: s };
                }
                Ok(e)
            }
            _ => {
                let Some(Token::Term(term)) = self.tokens.next() else {
                    unreachable!("grammar: operators stand between operands")
                };
                debug_assert!(term.prefixes.is_empty(), "prefixes are taken at their level");
                let mut e = expr(term.primary)?;
                for m in term.minuses.into_iter().rev() {
                    let s = Span { start: span_of(&m).start, end: e.span.end };
                    e = Expr { kind: ExprKind::Neg(boxed(e)), span: s };
                }
                Ok(e)
            }
        }
    }
}

/// The operands of one loose level joined by its operators: `&` and `|` into one
/// n-ary node, `->`, `<->` and the temporal binaries folded from the right
/// (`a -> b -> c` is `a -> (b -> c)`, `a U b U c` is `a U (b U c)`).
fn fold(at: u8, operands: Vec<Expr>, ops: Vec<Pair<Rule>>) -> Expr {
    if operands.len() == 1 {
        return operands.into_iter().next().expect("length checked");
    }
    if at == 3 || at == 4 {
        let span = operands[0].span.join(operands[operands.len() - 1].span);
        return Expr { kind: if at == 4 { ExprKind::And(operands) } else { ExprKind::Or(operands) }, span };
    }
    let mut operands = operands;
    let mut ops = ops;
    let mut e = operands.pop().expect("length checked");
    while let Some(lhs) = operands.pop() {
        let op = ops.pop().expect("one operator between operands");
        let span = lhs.span.join(e.span);
        let kind = match at {
            1 => ExprKind::Iff(boxed(lhs), boxed(e)),
            2 => ExprKind::Implies(boxed(lhs), boxed(e)),
            _ => {
                let mut inner = op.into_inner();
                let word = inner.next().expect("grammar: binary temporal has its word");
                let bounds = inner.next().map(bounds);
                let kind = match word.as_str() {
                    "U" | "until" => TemporalBinary::Until(bounds),
                    "R" | "release" => TemporalBinary::Release(bounds),
                    "W" | "weak_until" => TemporalBinary::WeakUntil(bounds),
                    _ => TemporalBinary::StrongRelease(bounds),
                };
                ExprKind::Binary(kind, boxed(lhs), boxed(e))
            }
        };
        e = Expr { kind, span };
    }
    e
}

fn prefix(pair: Pair<Rule>, operand: Expr, span: Span) -> Expr {
    let mut inner = pair.into_inner();
    let word = inner.next().expect("grammar: prefix has its operator");
    let rest = inner.next();
    let kind = match word.as_rule() {
        Rule::op_not => return Expr { kind: ExprKind::Not(boxed(operand)), span },
        Rule::op_weak_next => TemporalPrefix::WeakNext,
        Rule::op_next => match rest {
            None => TemporalPrefix::Next,
            Some(count) => TemporalPrefix::NextN(bound(count.into_inner().next().expect("grammar: X[n] has n"))),
        },
        Rule::op_eventually => TemporalPrefix::Eventually(rest.map(bounds)),
        Rule::op_always => TemporalPrefix::Always(rest.map(bounds)),
        _ => TemporalPrefix::StrongAlways(bounds(rest.expect("grammar: G! has bounds"))),
    };
    Expr { kind: ExprKind::Prefix(kind, boxed(operand)), span }
}

fn bounds(pair: Pair<Rule>) -> Bounds {
    let span = span_of(&pair);
    let mut inner = pair.into_inner();
    let lo = bound(inner.next().expect("grammar: bounds have lo"));
    let colon = inner.next().expect("grammar: bounds have a separator").as_str() == ":";
    let hi = bound(inner.next().expect("grammar: bounds have hi"));
    Bounds { lo, hi, colon, span }
}

fn bound(pair: Pair<Rule>) -> Bound {
    let span = span_of(&pair);
    let mut negative = false;
    let mut value = BoundValue::Inf;
    for p in pair.into_inner() {
        match p.as_rule() {
            Rule::minus => negative = true,
            Rule::number => {
                let text = p.as_str();
                let integer = text.bytes().all(|b| b.is_ascii_digit());
                value = BoundValue::Number { value: parse_number(text), integer };
            }
            Rule::name => value = BoundValue::Name(p.as_str().to_string()),
            _ => value = BoundValue::Inf,
        }
    }
    Bound { negative, value, span }
}

/// Where bracket nesting first exceeds `limit`, skipping comments.
fn bracket_depth_exceeded(source: &str, limit: usize) -> Option<(usize, usize)> {
    let bytes = source.as_bytes();
    let mut depth = 0usize;
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if bytes.get(i + 1) == Some(&b'*') => {
                i += 2;
                while i < bytes.len() && !(bytes[i] == b'*' && bytes.get(i + 1) == Some(&b'/')) {
                    i += 1;
                }
                i += 1;
            }
            b'(' | b'[' => {
                depth += 1;
                if depth > limit {
                    return Some((i, limit));
                }
            }
            b')' | b']' => depth = depth.saturating_sub(1),
            _ => {}
        }
        i += 1;
    }
    None
}

/// Refuses ASTs deeper than `limit`, walking with an explicit stack.
fn check_depth(items: &[Item], limit: usize) -> Result<(), Box<Diagnostic>> {
    let mut stack: Vec<(&Expr, usize)> = Vec::new();
    for item in items {
        match item {
            Item::Def { body, .. } | Item::Pred { body, .. } | Item::Spec { body, .. } => stack.push((body, 1)),
            _ => {}
        }
        while let Some((e, depth)) = stack.pop() {
            if depth > limit {
                return Err(Box::new(
                    Diagnostic::new(
                        "E0002",
                        format!("this formula nests more than {limit} operators deep"),
                        Span {
                            start: e.span.start,
                            end: e.span.start.saturating_add(1).min(e.span.end.max(e.span.start + 1)),
                        },
                        format!("nesting level {} starts here", limit + 1),
                    )
                    .with_help("name inner parts with `pred` or `spec` items to keep formulas shallow"),
                ));
            }
            e.for_each_child(|child| stack.push((child, depth + 1)));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The body of the first spec as an s-expression, to read precedence off.
    fn tree(src: &str) -> String {
        fn sx(e: &Expr) -> String {
            match &e.kind {
                ExprKind::Name(n) => n.clone(),
                ExprKind::Number(v) => format!("{v}"),
                ExprKind::Neg(a) => format!("(neg {})", sx(a)),
                ExprKind::Not(a) => format!("(! {})", sx(a)),
                ExprKind::Prefix(_, a) => format!("(pre {})", sx(a)),
                ExprKind::Arith(op, a, b) => format!("({op:?} {} {})", sx(a), sx(b)),
                ExprKind::Compare(op, a, b) => format!("({op:?} {} {})", sx(a), sx(b)),
                ExprKind::In(a, _, _) => format!("(in {})", sx(a)),
                ExprKind::And(v) => format!("(& {})", v.iter().map(sx).collect::<Vec<_>>().join(" ")),
                ExprKind::Or(v) => format!("(| {})", v.iter().map(sx).collect::<Vec<_>>().join(" ")),
                ExprKind::Implies(a, b) => format!("(-> {} {})", sx(a), sx(b)),
                ExprKind::Iff(a, b) => format!("(<-> {} {})", sx(a), sx(b)),
                ExprKind::Binary(_, a, b) => format!("(U {} {})", sx(a), sx(b)),
                other => format!("{other:?}"),
            }
        }
        let file = parse(&format!("state x\nspec s = {src}\n"), Limits::default()).unwrap();
        match &file.items[1] {
            Item::Spec { body, .. } => sx(body),
            _ => unreachable!(),
        }
    }

    #[test]
    fn precedence_and_associativity() {
        assert_eq!(tree("F x > 0 & y"), "(& (pre (Gt x 0)) y)");
        assert_eq!(tree("-x * y + 1 < 2"), "(Lt (Add (Mul (neg x) y) 1) 2)");
        assert_eq!(tree("a -> b -> c <-> d"), "(<-> (-> a (-> b c)) d)");
        assert_eq!(tree("!a U b U c | d & e"), "(| (U (! a) (U b c)) (& d e))");
        assert_eq!(tree("G !x + 1 in [0, 2]"), "(pre (! (in (Add x 1))))");
        assert_eq!(tree("a & (b & c) & d"), "(& a (& b c) d)");
    }
}
