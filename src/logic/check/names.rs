//! Name lookup at a use: unknown names (with a "did you mean"), uses before the
//! definition, self-reference, reserved words where a name should be.

use rustc_hash::FxHashMap as HashMap;

use super::{Checker, Symbol, RESERVED};
use crate::syntax::{closest, Diagnostic, Span};

impl Checker<'_> {
    /// Looks a name up for use at `span`; reports unknown names and uses before the
    /// definition.
    pub(super) fn lookup(&mut self, name: &str, span: Span) -> Option<Symbol> {
        if let Some(sym) = self.symbols.get(name) {
            return Some(*sym);
        }
        if RESERVED.contains(&name) {
            self.error(
                Diagnostic::new(
                    "E0107",
                    format!("`{name}` is a reserved word, not a name"),
                    span,
                    "reserved word here",
                )
                .with_help("an operator or keyword stands where an operand is expected; check what comes before it"),
            );
            return None;
        }
        let mut d = Diagnostic::new("E0105", format!("unknown name `{name}`"), span, "not defined in this file");
        let names: Vec<&str> = self.symbols.keys().map(String::as_str).collect();
        if let Some(s) = closest(name, names) {
            d = d.with_help(format!("did you mean `{s}`?"));
        }
        // Whether a later item defines it is known only once the whole file is read
        // (a large file arrives piece by piece): `defined_later` may replace this.
        self.undefined.push(Undefined {
            name: name.to_string(),
            diagnostic: self.diags.len(),
            item: self.current_item,
        });
        self.error(d);
        None
    }

    /// Turns each "unknown name" whose name the file defines after all into the
    /// diagnostic that says so: used in its own definition, or before it.
    /// `first_definitions` holds, for every name, its first defining item and span.
    pub(super) fn defined_later(&mut self, first_definitions: &HashMap<String, (usize, Span)>) {
        for u in std::mem::take(&mut self.undefined) {
            let Some(&(item, def_span)) = first_definitions.get(&u.name) else { continue };
            let (name, span) = (&u.name, self.diags[u.diagnostic].primary.span);
            self.diags[u.diagnostic] = if item == u.item {
                Diagnostic::new("E0103", format!("`{name}` is used in its own definition"), span, "refers to itself")
                    .with_help("a definition may use only names defined before it")
            } else {
                let line = self.line_of(def_span);
                Diagnostic::new("E0104", format!("`{name}` is used before its definition"), span, "used here")
                    .with_secondary(def_span, format!("defined later, on line {line}"))
                    .with_help("move the definition above its first use")
            };
        }
    }
}

/// A use of a name that was not defined when the use was checked.
#[derive(Clone, Debug)]
pub(super) struct Undefined {
    pub(super) name: String,
    /// Index of its "unknown name" diagnostic.
    pub(super) diagnostic: usize,
    /// The item that uses it.
    pub(super) item: usize,
}

#[cfg(test)]
mod tests {
    /// docs/language.md lists exactly the words the checker refuses.
    #[test]
    fn the_language_docs_list_every_reserved_word() {
        let docs = include_str!("../../../docs/language.md");
        let section =
            docs.split("## Reserved words").nth(1).and_then(|s| s.split("\n## ").next()).expect("the section");
        let listed: Vec<&str> = section
            .lines()
            .filter(|l| l.starts_with('`'))
            .flat_map(|l| l.split_whitespace())
            .map(|w| w.trim_matches('`'))
            .collect();
        assert_eq!(listed, super::super::RESERVED, "docs/language.md's list, in the checker's order");
    }
}
