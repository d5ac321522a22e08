//! Hash-consing of the checked expressions: every node is built once, so a name used
//! twice is one node and two comparisons with the same `mu` are the same allocation.
//! A chain of `def`s that each use the one before twice is then a DAG of one node per
//! line instead of a tree of 2^n, and a predicate's identity is an address, not a walk.

use rustc_hash::FxHashMap as HashMap;
use std::sync::Arc;

use crate::logic::expr::Expr;

/// The expressions built so far, by their shape one level deep: the kind of node,
/// its number (a constant's bits, a component's index) and its operands' addresses.
/// Operands are interned before their parent, so equal shapes are equal trees.
#[derive(Default)]
pub(super) struct Interner {
    nodes: HashMap<Vec<u64>, Arc<Expr>>,
}

impl Interner {
    /// The one node equal to `e`, whose operands must have come from this interner.
    pub(super) fn share(&mut self, e: Expr) -> Arc<Expr> {
        let key = shape(&e);
        self.nodes.entry(key).or_insert_with(|| Arc::new(e)).clone()
    }
}

fn shape(e: &Expr) -> Vec<u64> {
    let at = |a: &Arc<Expr>| Arc::as_ptr(a) as usize as u64;
    match e {
        Expr::Const(c) => vec![0, c.get().to_bits()],
        Expr::Var(i) => vec![1, *i as u64],
        Expr::Neg(a) => vec![2, at(a)],
        Expr::Add(a, b) => vec![3, at(a), at(b)],
        Expr::Sub(a, b) => vec![4, at(a), at(b)],
        Expr::Mul(a, b) => vec![5, at(a), at(b)],
        Expr::Div(a, b) => vec![6, at(a), at(b)],
        Expr::Abs(a) => vec![7, at(a)],
        Expr::Sqrt(a) => vec![8, at(a)],
        Expr::Exp(a) => vec![9, at(a)],
        Expr::Sin(a) => vec![10, at(a)],
        Expr::Cos(a) => vec![11, at(a)],
        Expr::Min(v) | Expr::Max(v) | Expr::Norm(v) => {
            let tag = match e {
                Expr::Min(_) => 12,
                Expr::Max(_) => 13,
                _ => 14,
            };
            // An operand of a list is held inline, its own operands interned: its shape
            // stands for it, with its length first so that the shapes do not run together.
            let mut key = vec![tag, v.len() as u64];
            for operand in v {
                let inner = shape(operand);
                key.push(inner.len() as u64);
                key.extend(inner);
            }
            key
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::logic::{CheckOptions, Expr, Tape};

    fn predicates(src: &str) -> Vec<Expr> {
        let program = crate::check_str(src, &CheckOptions::default()).expect("the test spec checks");
        program.specs[0].predicates.iter().map(|p| p.mu.clone()).collect()
    }

    #[test]
    fn equal_expressions_are_one_node_written_or_named() {
        let mu = predicates("state x, y\ndef m = x * y\nspec s = F x * y > 1 & G m < 2\n");
        let (Expr::Sub(written, _), Expr::Sub(_, named)) = (&mu[0], &mu[1]) else { panic!("{mu:?}") };
        assert!(std::sync::Arc::ptr_eq(written, named));
    }

    #[test]
    fn a_doubling_def_chain_is_one_node_per_def() {
        let defs: String = (1..64).map(|i| format!("def d{i} = d{} + d{}\n", i - 1, i - 1)).collect();
        let mu = predicates(&format!("state x\ndef d0 = x\n{defs}spec s = F d63 > 0\n"));
        let Expr::Sub(d63, _) = &mu[0] else { panic!("{mu:?}") };
        let Expr::Add(a, b) = &**d63 else { panic!("{d63:?}") };
        assert!(std::sync::Arc::ptr_eq(a, b));
        assert_eq!(mu[0].eval(&[1.0]), 2f64.powi(63));
        // One slot per def, and the state and the constant.
        assert!(Tape::new(&mu, 1).slots() <= 66, "{}", Tape::new(&mu, 1).slots());
    }
}
