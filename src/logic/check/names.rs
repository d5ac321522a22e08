//! Name lookup at a use: unknown names (with a "did you mean"), uses before the
//! definition, self-reference, reserved words where a name should be.

use rustc_hash::FxHashMap as HashMap;

use super::{Checker, Symbol, RESERVED};
use crate::syntax::{closest, Diagnostic, Span};

impl Checker<'_> {
    /// Looks a name up for use at `span`; reports unknown names and uses before the
    /// definition.
    pub(super) fn lookup(&mut self, name: &str, span: Span, later: &HashMap<&str, (usize, Span)>) -> Option<Symbol> {
        if let Some(sym) = self.symbols.get(name) {
            return Some(*sym);
        }
        if RESERVED.contains(&name) {
            self.error(
                Diagnostic::new("E0107", format!("`{name}` is a reserved word, not a name"), span, "reserved word here")
                    .with_help("an operator or keyword stands where an operand is expected; check what comes before it"),
            );
            return None;
        }
        if let Some(&(item, def_span)) = later.get(name) {
            let d = if item == self.current_item {
                Diagnostic::new("E0103", format!("`{name}` is used in its own definition"), span, "refers to itself")
                    .with_help("a definition may use only names defined before it")
            } else {
                let line = self.line_of(def_span);
                Diagnostic::new("E0104", format!("`{name}` is used before its definition"), span, "used here")
                    .with_secondary(def_span, format!("defined later, on line {line}"))
                    .with_help("move the definition above its first use")
            };
            self.error(d);
            return None;
        }
        let mut d = Diagnostic::new("E0105", format!("unknown name `{name}`"), span, "not defined in this file");
        let names: Vec<&str> = self.symbols.keys().map(String::as_str).collect();
        if let Some(s) = closest(name, names) {
            d = d.with_help(format!("did you mean `{s}`?"));
        }
        self.error(d);
        None
    }
}
