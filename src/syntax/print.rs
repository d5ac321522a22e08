//! AST back to source text, with exactly the parentheses precedence needs, so that
//! parsing the output gives back the same tree (spans aside).

use super::ast::*;
use std::fmt::Write as _;

/// Prints a whole file, one item per line.
pub fn print_file(file: &File) -> String {
    let mut out = String::new();
    for item in &file.items {
        match item {
            Item::State { names, .. } => {
                let names: Vec<&str> = names.iter().map(|n| n.text.as_str()).collect();
                let _ = writeln!(out, "state {}", names.join(", "));
            }
            Item::Param { name, value, .. } => {
                let _ = writeln!(out, "param {} = {}", name.text, number(*value));
            }
            Item::Def { name, body, .. } => {
                let _ = writeln!(out, "def {} = {}", name.text, print_expr(body));
            }
            Item::Pred { name, body, .. } => {
                let _ = writeln!(out, "pred {} = {}", name.text, print_expr(body));
            }
            Item::Spec { name, body, .. } => {
                let _ = writeln!(out, "spec {} = {}", name.text, print_expr(body));
            }
        }
    }
    out
}

/// Prints one expression or formula.
pub fn print_expr(e: &Expr) -> String {
    let mut out = String::new();
    write_expr(&mut out, e, 0);
    out
}

// Binding levels, loosest first; a child printed where a tighter level is required
// gets parentheses.
const IFF: u8 = 0;
const IMPLIES: u8 = 1;
const OR: u8 = 2;
const AND: u8 = 3;
const UNTIL: u8 = 4;
const PREFIX: u8 = 5;
const COMPARE: u8 = 6;
const SUM: u8 = 7;
const PRODUCT: u8 = 8;
const NEG: u8 = 9;
const PRIMARY: u8 = 10;

fn level(e: &Expr) -> u8 {
    match &e.kind {
        ExprKind::Iff(..) => IFF,
        ExprKind::Implies(..) => IMPLIES,
        ExprKind::Or(..) => OR,
        ExprKind::And(..) => AND,
        ExprKind::Binary(..) => UNTIL,
        ExprKind::Not(..) | ExprKind::Prefix(..) => PREFIX,
        ExprKind::Compare(..) | ExprKind::In(..) => COMPARE,
        ExprKind::Arith(ArithOp::Add | ArithOp::Sub, ..) => SUM,
        ExprKind::Arith(..) => PRODUCT,
        ExprKind::Neg(..) => NEG,
        _ => PRIMARY,
    }
}

/// A number as specc prints it everywhere (listings, diagnostics, the `mu` texts of
/// compiled files): Rust's shortest text that reads back to the same bits, in
/// exponent form where the plain one would be long (`1e300`, not 301 digits; `2.5e-7`,
/// not `0.00000025`).
pub fn number(v: f64) -> String {
    let size = v.abs();
    if v != 0.0 && size.is_finite() && !(1e-5..1e16).contains(&size) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn write_expr(out: &mut String, e: &Expr, min_level: u8) {
    let paren = level(e) < min_level;
    if paren {
        out.push('(');
    }
    match &e.kind {
        ExprKind::Number(v) => out.push_str(&number(*v)),
        ExprKind::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
        ExprKind::Name(n) => out.push_str(n),
        ExprKind::Neg(a) => {
            out.push('-');
            write_expr(out, a, NEG);
        }
        ExprKind::Arith(op, a, b) => {
            let (sym, lvl) = match op {
                ArithOp::Add => (" + ", SUM),
                ArithOp::Sub => (" - ", SUM),
                ArithOp::Mul => (" * ", PRODUCT),
                ArithOp::Div => (" / ", PRODUCT),
            };
            write_expr(out, a, lvl);
            out.push_str(sym);
            write_expr(out, b, lvl + 1);
        }
        ExprKind::Call(f, args) => {
            out.push_str(f.name());
            out.push('(');
            write_list(out, args);
            out.push(')');
        }
        ExprKind::Tuple(items) => {
            out.push('(');
            write_list(out, items);
            out.push(')');
        }
        ExprKind::Compare(op, a, b) => {
            let sym = match op {
                CompareOp::Ge => " >= ",
                CompareOp::Gt => " > ",
                CompareOp::Le => " <= ",
                CompareOp::Lt => " < ",
                CompareOp::Eq => " == ",
                CompareOp::Ne => " != ",
            };
            write_expr(out, a, SUM);
            out.push_str(sym);
            write_expr(out, b, SUM);
        }
        ExprKind::In(a, lo, hi) => {
            write_expr(out, a, SUM);
            out.push_str(" in [");
            write_expr(out, lo, 0);
            out.push_str(", ");
            write_expr(out, hi, 0);
            out.push(']');
        }
        ExprKind::Not(a) => {
            out.push('!');
            write_expr(out, a, PREFIX);
        }
        ExprKind::And(items) | ExprKind::Or(items) => {
            let (sym, lvl) = if matches!(e.kind, ExprKind::And(_)) { (" & ", AND) } else { (" | ", OR) };
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push_str(sym);
                }
                write_expr(out, item, lvl + 1);
            }
        }
        ExprKind::Implies(a, b) => {
            write_expr(out, a, IMPLIES + 1);
            out.push_str(" -> ");
            write_expr(out, b, IMPLIES);
        }
        ExprKind::Iff(a, b) => {
            write_expr(out, a, IFF + 1);
            out.push_str(" <-> ");
            write_expr(out, b, IFF);
        }
        ExprKind::Prefix(p, a) => {
            match p {
                TemporalPrefix::Next => out.push_str("X "),
                TemporalPrefix::WeakNext => out.push_str("WX "),
                TemporalPrefix::NextN(n) => {
                    out.push_str("X[");
                    write_bound(out, n);
                    out.push_str("] ");
                }
                TemporalPrefix::Eventually(b) => write_op(out, "F", b.as_ref()),
                TemporalPrefix::Always(b) => write_op(out, "G", b.as_ref()),
                TemporalPrefix::StrongAlways(b) => write_op(out, "G!", Some(b)),
            }
            write_expr(out, a, PREFIX);
        }
        ExprKind::Binary(op, a, b) => {
            write_expr(out, a, UNTIL + 1);
            out.push(' ');
            match op {
                TemporalBinary::Until(bounds) => write_op(out, "U", bounds.as_ref()),
                TemporalBinary::Release(bounds) => write_op(out, "R", bounds.as_ref()),
                TemporalBinary::WeakUntil(bounds) => write_op(out, "W", bounds.as_ref()),
                TemporalBinary::StrongRelease(bounds) => write_op(out, "M", bounds.as_ref()),
            }
            write_expr(out, b, UNTIL);
        }
    }
    if paren {
        out.push(')');
    }
}

fn write_list(out: &mut String, items: &[Expr]) {
    for (i, item) in items.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        write_expr(out, item, 0);
    }
}

fn write_op(out: &mut String, word: &str, bounds: Option<&Bounds>) {
    out.push_str(word);
    if let Some(b) = bounds {
        out.push('[');
        write_bound(out, &b.lo);
        out.push_str(if b.colon { ":" } else { "," });
        write_bound(out, &b.hi);
        out.push(']');
    }
    out.push(' ');
}

fn write_bound(out: &mut String, b: &Bound) {
    if b.negative {
        out.push('-');
    }
    match &b.value {
        BoundValue::Number { value, integer } => {
            let text = number(*value);
            out.push_str(&text);
            if !*integer && !text.contains(['.', 'e']) {
                out.push_str(".0");
            }
        }
        BoundValue::Inf => out.push_str("inf"),
        BoundValue::Name(n) => out.push_str(n),
    }
}

#[cfg(test)]
mod tests {
    use super::number;

    #[test]
    fn numbers_print_short_and_read_back_exactly() {
        for (v, text) in [
            (0.1, "0.1"),
            (123456.0, "123456"),
            (1e300, "1e300"),
            (-1e300, "-1e300"),
            (2.5e-7, "2.5e-7"),
            (0.0, "0"),
            (1e15, "1000000000000000"),
            (1e16, "1e16"),
        ] {
            assert_eq!(number(v), text);
            assert_eq!(number(v).parse::<f64>().unwrap().to_bits(), v.to_bits(), "{text} reads back");
        }
        let parsed = crate::syntax::parse(&format!("state x\nspec s = F x > {}\n", number(2.5e-7)), Default::default());
        assert!(parsed.is_ok(), "the grammar reads the exponent form");
    }
}
