//! Resolving `[a,b]` and `X[n]` bounds to step counts: literals, params and `inf`,
//! with the errors the language defines (E03xx).

use super::{Checker, Kind, MAX_BOUND};
use crate::logic::formula::Window;
use crate::syntax::ast::{Bound, BoundValue, Bounds};
use crate::syntax::{Diagnostic, Span};

impl Checker<'_> {
    pub(super) fn window(&mut self, b: Option<&Bounds>, allow_inf: bool) -> Option<Window> {
        let Some(b) = b else { return Some(Window::ALL) };
        if b.colon {
            let sep = Span { start: b.lo.span.end, end: b.hi.span.start };
            self.error(
                Diagnostic::new("E0302", "bounds are written `[a,b]`, not `[a:b]`", sep, "`:` here")
                    .with_help("write `[a,b]` (rtamt's `[a:b]` is in time units; specc counts steps)"),
            );
            return None;
        }
        if matches!(b.lo.value, BoundValue::Inf) && !b.lo.negative {
            self.error(
                Diagnostic::new("E0303", "a window cannot start at `inf`", b.lo.span, "`inf` here")
                    .with_help("the lower bound is a step count"),
            );
            return None;
        }
        let lo = self.bound(&b.lo, false);
        let hi = self.bound(&b.hi, allow_inf);
        let (lo, hi) = (lo?.expect("lower bound is finite"), hi?);
        if let Some(h) = hi {
            if lo > h {
                self.error(
                    Diagnostic::new(
                        "E0304",
                        format!("the window [{lo},{h}] is empty: its start is after its end"),
                        b.span,
                        "start after end",
                    )
                    .with_help(format!("write `[{h},{lo}]`")),
                );
                return None;
            }
        }
        Some(Window::new(lo, hi))
    }

    /// Resolves one bound to a step count (`None` for `inf`).
    pub(super) fn bound(&mut self, b: &Bound, allow_inf: bool) -> Option<Option<u32>> {
        let value = match &b.value {
            BoundValue::Inf => {
                if b.negative || !allow_inf {
                    self.error(
                        Diagnostic::new("E0305", "`inf` is not allowed here", b.span, "`inf` here")
                            .with_help("use a finite step count"),
                    );
                    return None;
                }
                return Some(None);
            }
            BoundValue::Number { value, integer } => {
                if !integer {
                    self.error(
                        Diagnostic::new(
                            "E0307",
                            "bounds are whole numbers of time steps",
                            b.span,
                            "not an integer literal",
                        )
                        .with_help(format!("write an integer such as `{}`", value.round().max(0.0))),
                    );
                    return None;
                }
                *value
            }
            BoundValue::Name(n) => {
                let sym = self.lookup(n, b.span)?;
                if sym.kind != Kind::Param {
                    self.error(
                        Diagnostic::new(
                            "E0308",
                            format!("a bound may name a param, but `{n}` is {}", sym.kind.describe()),
                            b.span,
                            "not a param",
                        )
                        .with_secondary(sym.span, "defined here"),
                    );
                    return None;
                }
                let v = self.params[sym.index].value;
                if v.fract() != 0.0 || !v.is_finite() {
                    self.error(
                        Diagnostic::new(
                            "E0307",
                            format!("the bound `{n}` is {v}, not a whole number of steps"),
                            b.span,
                            "not an integer",
                        )
                        .with_secondary(sym.span, "set here"),
                    );
                    return None;
                }
                v
            }
        };
        let value = if b.negative { -value } else { value };
        if value < 0.0 {
            self.error(
                Diagnostic::new("E0309", format!("the bound {value} is negative"), b.span, "negative bound")
                    .with_help("windows look forward: bounds are step counts >= 0"),
            );
            return None;
        }
        if value > MAX_BOUND as f64 {
            self.error(Diagnostic::new(
                "E0310",
                format!("the bound {value} exceeds the limit of {MAX_BOUND} steps"),
                b.span,
                "too large",
            ));
            return None;
        }
        Some(Some(value as u32))
    }
}
