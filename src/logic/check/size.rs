//! How large an item is, and the limits that keep every later pass bounded: E0403 on
//! the program's nodes (a def, pred or spec is one shared node wherever it is named,
//! so this is the size of what was written, however often names repeat) and E0404 on
//! an item's nesting depth with every name replaced by its definition (what the
//! recursive passes, and the compiled JSON, descend: sharing does not make a chain
//! shallower).

use super::Checker;
use crate::syntax::ast::{self, ExprKind};
use crate::syntax::Diagnostic;

/// An item's nodes and depth, each saturating.
#[derive(Clone, Copy, Debug)]
pub(super) struct Size {
    pub(super) expanded: u64,
    pub(super) depth: u64,
}

impl Size {
    /// What a use of the item adds to the item that names it: one shared node,
    /// however large the item, and its whole depth.
    pub(super) fn shared(self) -> Size {
        Size { expanded: 1, ..self }
    }
}

impl Checker<'_> {
    /// The size of the item `name = body`, if the file's expanded total stays within
    /// `max_expanded` and the body's depth within `max_depth`; otherwise E0403 or E0404
    /// (once per file) and `None`, and the body is not lowered.
    pub(super) fn admit(&mut self, name: &ast::Ident, body: &ast::Expr) -> Option<Size> {
        let size = Size { expanded: self.expanded(body), depth: self.depth(body) };
        let total = self.expanded_total.saturating_add(size.expanded);
        if total <= self.max_expanded && size.depth <= self.max_depth {
            self.expanded_total = total;
            return Some(size);
        }
        if self.expansion_refused {
            return None;
        }
        self.expansion_refused = true;
        let shown = |n: u64| if n == u64::MAX { "more than 2^64".to_string() } else { n.to_string() };
        let d = if size.depth > self.max_depth {
            Diagnostic::new(
                "E0404",
                format!("`{}` nests {} levels deep with every name replaced by its definition", name.text, shown(size.depth)),
                name.span,
                format!("deeper than the limit of {} levels", self.max_depth),
            )
            .with_help("each def, pred or spec that uses the one before adds its own depth; split the chain, or raise the limit with --max-depth (past 99 990 levels the compiled JSON is deeper than from_json reads)")
        } else {
            Diagnostic::new(
                "E0403",
                format!("`{}` brings the program to more than {} nodes", name.text, self.max_expanded),
                name.span,
                format!("the file passes the limit of {} nodes here", self.max_expanded),
            )
            .with_help("every name counts once wherever it is used, so only the text itself is this large; split the file, or raise the limit with --max-expanded")
        };
        self.error(d);
        None
    }

    /// Nodes of `e`, each name one node (the item it names is shared), saturating.
    fn expanded(&self, e: &ast::Expr) -> u64 {
        match &e.kind {
            ExprKind::Name(n) => self.symbols.get(n).map_or(1, |s| s.expanded),
            // `x in [lo, hi]` compares x twice.
            ExprKind::In(x, lo, hi) => {
                let x = self.expanded(x);
                [x, x, self.expanded(lo), self.expanded(hi)].into_iter().fold(3, u64::saturating_add)
            }
            _ => {
                let mut n = 1u64;
                e.for_each_child(|c| n = n.saturating_add(self.expanded(c)));
                n
            }
        }
    }

    /// Levels of `e` with every name replaced by its definition, saturating. Lowering
    /// adds no level to an expression (a comparison is its `mu`'s root), and at most
    /// doubles a formula's (`<->` as two implications).
    fn depth(&self, e: &ast::Expr) -> u64 {
        match &e.kind {
            ExprKind::Name(n) => self.symbols.get(n).map_or(1, |s| s.depth),
            _ => {
                let mut deepest = 0u64;
                e.for_each_child(|c| deepest = deepest.max(self.depth(c)));
                deepest.saturating_add(1)
            }
        }
    }
}
