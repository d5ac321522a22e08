//! How large an item is, and the limits that keep every later pass bounded: E0403 on
//! the nodes the checker builds (the text's, each name one shared node, and what
//! lowering writes out per pred and spec, which sharing does not make linear: each
//! spec is numbered on its own) and E0404 on an item's nesting depth with every name
//! replaced by its definition (what the recursive passes, and the compiled JSON,
//! descend: sharing does not make a chain shallower).

use super::{Atom, Checker, Use};
use crate::logic::Formula;
use crate::syntax::ast::{self, ExprKind};
use crate::syntax::Diagnostic;
use rustc_hash::FxHashSet;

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
    /// The size of the item `name = body`, if the file's node total stays within
    /// `max_expanded` and the body's depth within `max_depth`; otherwise E0403 or E0404
    /// (once per file) and `None`, and the body is not lowered.
    pub(super) fn admit(&mut self, name: &ast::Ident, body: &ast::Expr) -> Option<Size> {
        let size = Size { expanded: self.expanded(body), depth: self.depth(body) };
        if size.depth > self.max_depth {
            if !std::mem::replace(&mut self.expansion_refused, true) {
                let shown = |n: u64| if n == u64::MAX { "more than 2^64".to_string() } else { n.to_string() };
                self.error(
                    Diagnostic::new(
                        "E0404",
                        format!("`{}` nests {} levels deep with every name replaced by its definition", name.text, shown(size.depth)),
                        name.span,
                        format!("deeper than the limit of {} levels", self.max_depth),
                    )
                    .with_help("each def, pred or spec that uses the one before adds its own depth; split the chain, or raise the limit with --max-depth (past 99 990 levels the compiled JSON is deeper than from_json reads)"),
                );
            }
            return None;
        }
        self.spend(name, size.expanded).then_some(size)
    }

    /// Whether the lowered pred or spec `f` fits the file's node budget with what
    /// lowering writes out for it once checking ends: each spec its own numbered copy
    /// of the formula it reaches, and each pred the list of its comparisons (a shared
    /// node once per item, but once for every item that reaches it); for a spec also
    /// the formulas of the preds it reaches, which name its predicates. `pred_nodes`
    /// holds that count for each pred so far; `spec` says whether `f` is a spec, whose
    /// names are `self.uses`. The count, or E0403 (once per file) and `None`.
    pub(super) fn admit_lowered(&mut self, name: &ast::Ident, f: &Formula<Atom>, spec: bool) -> Option<u64> {
        let left = self.max_expanded.saturating_sub(self.expanded_total);
        let mut nodes = f.nodes_up_to(left);
        if spec {
            nodes = nodes.saturating_add(self.reached_preds(left));
        }
        self.spend(name, nodes).then_some(nodes)
    }

    /// The nodes of the preds the current item reaches through the names it uses,
    /// directly or not, summed; the walk stops once the sum passes `limit`.
    fn reached_preds(&self, limit: u64) -> u64 {
        let (mut seen, mut stack, mut sum) = (FxHashSet::default(), self.uses.clone(), 0u64);
        while let Some(u) = stack.pop() {
            if sum > limit || !seen.insert(u) {
                continue;
            }
            let named = match u {
                Use::Pred(p) => {
                    sum = sum.saturating_add(self.pred_nodes[p]);
                    &self.pred_uses[p]
                }
                Use::Spec(s) => &self.spec_uses[s],
            };
            stack.extend(named.iter().copied());
        }
        sum
    }

    /// Adds `nodes` to the file's total if it stays within `max_expanded`; otherwise
    /// E0403 (once per file) and false.
    fn spend(&mut self, name: &ast::Ident, nodes: u64) -> bool {
        let total = self.expanded_total.saturating_add(nodes);
        if total <= self.max_expanded {
            self.expanded_total = total;
            return true;
        }
        if !std::mem::replace(&mut self.expansion_refused, true) {
            self.error(
                Diagnostic::new(
                    "E0403",
                    format!("`{}` brings the program past {} nodes", name.text, self.max_expanded),
                    name.span,
                    format!("the file passes the limit of {} nodes here", self.max_expanded),
                )
                .with_help("a name used twice is one shared node, but each spec gets its own copy of all it names (a chain of specs that each name the one before grows with the square of its length), and each pred the list of its comparisons; name less from each item, split the file, or raise the limit with --max-expanded"),
            );
        }
        false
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
