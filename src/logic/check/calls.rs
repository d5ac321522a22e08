//! Lowering function calls: arity, and `dist` of two points of one dimension.

use super::Checker;
use crate::logic::expr::Expr;
use crate::syntax::ast::{self, ExprKind, Function};
use crate::syntax::{Diagnostic, Span};

impl Checker<'_> {
    pub(super) fn call(&mut self, f: Function, args: &[ast::Expr], span: Span) -> Option<Expr> {
        let arity_error = |c: &mut Self, want: &str| {
            c.error(
                Diagnostic::new(
                    "E0205",
                    format!(
                        "`{}` takes {want}, but {} {} given",
                        f.name(),
                        args.len(),
                        if args.len() == 1 { "was" } else { "were" }
                    ),
                    span,
                    "wrong number of arguments",
                )
                .with_help(match f {
                    Function::Dist => "write `dist((x, y), (x0, y0))`".to_string(),
                    Function::Min | Function::Max => format!("write `{}(a, b)`", f.name()),
                    _ => format!("write `{}(e)`", f.name()),
                }),
            );
            None
        };
        match f {
            Function::Abs | Function::Sqrt | Function::Exp | Function::Sin | Function::Cos => {
                if args.len() != 1 {
                    return arity_error(self, "1 argument");
                }
                let a = self.real(&args[0])?;
                let a = self.interner.share(a);
                Some(match f {
                    Function::Abs => Expr::Abs(a),
                    Function::Sqrt => Expr::Sqrt(a),
                    Function::Exp => Expr::Exp(a),
                    Function::Sin => Expr::Sin(a),
                    _ => Expr::Cos(a),
                })
            }
            Function::Min | Function::Max | Function::Norm => {
                let min_args = if f == Function::Norm { 1 } else { 2 };
                if args.len() < min_args {
                    return arity_error(
                        self,
                        if min_args == 1 { "at least 1 argument" } else { "at least 2 arguments" },
                    );
                }
                let lowered: Vec<Option<Expr>> = args.iter().map(|a| self.real(a)).collect();
                let lowered: Option<Vec<Expr>> = lowered.into_iter().collect();
                let lowered = lowered?;
                Some(match f {
                    Function::Min => Expr::Min(lowered),
                    Function::Max => Expr::Max(lowered),
                    _ => Expr::Norm(lowered),
                })
            }
            Function::Dist => {
                if args.len() != 2 {
                    return arity_error(self, "2 points");
                }
                let point = |c: &mut Self, a: &ast::Expr| -> Option<Vec<Expr>> {
                    match &a.kind {
                        ExprKind::Tuple(items) => {
                            let v: Vec<Option<Expr>> = items.iter().map(|i| c.real(i)).collect();
                            v.into_iter().collect()
                        }
                        _ => c.real(a).map(|e| vec![e]),
                    }
                };
                let (p, q) = (point(self, &args[0]), point(self, &args[1]));
                let (p, q) = (p?, q?);
                if p.len() != q.len() {
                    self.error(
                        Diagnostic::new(
                            "E0206",
                            format!("`dist` of a {}-point and a {}-point", p.len(), q.len()),
                            span,
                            "points of different dimension",
                        )
                        .with_secondary(args[0].span, format!("{} components", p.len()))
                        .with_secondary(args[1].span, format!("{} components", q.len())),
                    );
                    return None;
                }
                let mut share = |e: Expr| self.interner.share(e);
                Some(Expr::Norm(p.into_iter().zip(q).map(|(a, b)| Expr::Sub(share(a), share(b))).collect()))
            }
        }
    }
}
