//! The minimal quotient's class graph, in petgraph: which classes can still reach
//! acceptance (the trim) and the breadth-first order that numbers the states, both
//! petgraph traversals rather than hand-written worklists.

use petgraph::graph::{DiGraph, NodeIndex};
use petgraph::visit::{Bfs, Dfs, NodeFiltered, Reversed};

use super::dd::Dd;
use super::minimize::Quotient;

/// Class `c` has an edge to every class a letter takes it to.
pub(super) struct ClassGraph {
    graph: DiGraph<(), (), u32>,
}

impl ClassGraph {
    pub(super) fn new(dd: &Dd, quotient: &Quotient) -> ClassGraph {
        let n = quotient.transitions.len();
        let mut graph = DiGraph::with_capacity(n, n);
        for _ in 0..n {
            graph.add_node(());
        }
        for (c, &t) in quotient.transitions.iter().enumerate() {
            // petgraph lists a node's successors newest first: adding them in reverse
            // keeps the diagram's leaf order, which the numbering (and so every
            // output) follows.
            for s in dd.leaves(t).into_iter().rev() {
                graph.add_edge(NodeIndex::new(c), NodeIndex::new(s as usize), ());
            }
        }
        ClassGraph { graph }
    }

    /// Classes from which an accepting class can be reached: one depth-first search
    /// over the reversed edges, restarted at each accepting class.
    pub(super) fn co_reachable(&self, accepting: &[bool]) -> Vec<bool> {
        let reversed = Reversed(&self.graph);
        let mut live = vec![false; self.graph.node_count()];
        let mut dfs = Dfs::empty(reversed);
        for c in (0..accepting.len()).filter(|&c| accepting[c]) {
            dfs.move_to(NodeIndex::new(c));
            while let Some(v) = dfs.next(reversed) {
                live[v.index()] = true;
            }
        }
        live
    }

    /// Classes reachable from class 0 (the initial class).
    pub(super) fn reachable(&self) -> Vec<bool> {
        let mut reached = vec![false; self.graph.node_count()];
        let mut dfs = Dfs::new(&self.graph, NodeIndex::new(0));
        while let Some(v) = dfs.next(&self.graph) {
            reached[v.index()] = true;
        }
        reached
    }

    /// Class 0 (the initial class) and then the live classes breadth-first from it,
    /// the dead ones (the sink) left out.
    pub(super) fn breadth_first(&self, live: &[bool]) -> Vec<u32> {
        let start = NodeIndex::new(0);
        let live_only = NodeFiltered::from_fn(&self.graph, |v: NodeIndex<u32>| v == start || live[v.index()]);
        let mut bfs = Bfs::new(&live_only, start);
        let mut order = Vec::new();
        while let Some(v) = bfs.next(&live_only) {
            order.push(v.index() as u32);
        }
        order
    }
}
