//! Expressions as the compiled format writes them, with what they share written once.
//! The checker builds each expression node once, so a chain of `def`s that each use
//! the one before twice is a DAG of one node per line; written as a tree it would be
//! 2^n nodes. A node a spec's predicates reach more than once, and whose tree is larger
//! than `SHARE_ABOVE`, goes into the spec's `shared` list and is named by `["ref", k]`
//! (specc-compiled/2); the rest is written as trees, as in specc-compiled/1, so a file
//! without such nodes is byte for byte what it was.

use rustc_hash::FxHashMap as HashMap;
use std::sync::Arc;

use super::record::{ExprTree, Operator};
use crate::logic::{Expr, Operand};

/// Tree size (nodes) at or below which a repeated node is written out at each use:
/// small repeats (`x` in `x in [a, b]`) read better inline, and cost little.
pub const SHARE_ABOVE: u64 = 32;

/// The trees of one spec's predicates (`roots`, in order) and the `shared` list they
/// name.
pub fn write(roots: &[&Expr]) -> (Vec<ExprTree>, Vec<ExprTree>) {
    let mut census = Census::default();
    for root in roots {
        census.visit(root);
    }
    let mut writer = Writer { census, entry: HashMap::default(), shared: Vec::new() };
    let trees = roots.iter().map(|root| writer.tree(root)).collect();
    (trees, writer.shared)
}

/// How often each shared node is reached (by distinct parents) and its tree size.
#[derive(Default)]
struct Census {
    uses: HashMap<usize, u32>,
    size: HashMap<usize, u64>,
}

impl Census {
    /// The tree size of `e`, counting each node the first time it is reached.
    fn visit(&mut self, e: &Expr) -> u64 {
        let mut size = 1u64;
        e.for_each_operand(|operand| {
            let n = match operand {
                Operand::Shared(a) => self.reach(a),
                Operand::Inline(e) => self.visit(e),
            };
            size = size.saturating_add(n);
        });
        size
    }

    fn reach(&mut self, a: &Arc<Expr>) -> u64 {
        let at = address(a);
        let uses = self.uses.entry(at).or_insert(0);
        *uses += 1;
        if *uses > 1 {
            return self.size[&at];
        }
        let size = self.visit(a);
        self.size.insert(at, size);
        size
    }

    fn is_shared(&self, a: &Arc<Expr>) -> bool {
        let at = address(a);
        self.uses.get(&at).is_some_and(|&u| u > 1) && self.size.get(&at).is_some_and(|&s| s > SHARE_ABOVE)
    }
}

struct Writer {
    census: Census,
    /// The `shared` entry of each node written there.
    entry: HashMap<usize, u64>,
    shared: Vec<ExprTree>,
}

impl Writer {
    fn tree(&mut self, e: &Expr) -> ExprTree {
        let op = match e {
            Expr::Const(c) => return ExprTree::Const(c.get()),
            Expr::Var(i) => return ExprTree::Var(*i as u64),
            Expr::Neg(_) => Operator::Neg,
            Expr::Add(..) => Operator::Add,
            Expr::Sub(..) => Operator::Sub,
            Expr::Mul(..) => Operator::Mul,
            Expr::Div(..) => Operator::Div,
            Expr::Abs(_) => Operator::Abs,
            Expr::Sqrt(_) => Operator::Sqrt,
            Expr::Exp(_) => Operator::Exp,
            Expr::Sin(_) => Operator::Sin,
            Expr::Cos(_) => Operator::Cos,
            Expr::Min(_) => Operator::Min,
            Expr::Max(_) => Operator::Max,
            Expr::Norm(_) => Operator::Norm,
        };
        let mut operands = Vec::new();
        e.for_each_operand(|operand| {
            operands.push(match operand {
                Operand::Shared(a) => self.operand(a),
                Operand::Inline(e) => self.tree(e),
            })
        });
        ExprTree::Op(op, operands)
    }

    fn operand(&mut self, a: &Arc<Expr>) -> ExprTree {
        if !self.census.is_shared(a) {
            return self.tree(a);
        }
        if let Some(&k) = self.entry.get(&address(a)) {
            return ExprTree::Ref(k);
        }
        // Its operands' entries are pushed while its tree is built, so every `ref`
        // names an earlier entry.
        let tree = self.tree(a);
        let k = self.shared.len() as u64;
        self.shared.push(tree);
        self.entry.insert(address(a), k);
        ExprTree::Ref(k)
    }
}

fn address(a: &Arc<Expr>) -> usize {
    Arc::as_ptr(a) as usize
}

/// Why a tree could not be read: the operand trail to the problem (operand i of a tree
/// is item i + 1 of its array) and what is wrong there.
pub struct Unreadable {
    pub trail: Vec<usize>,
    pub message: String,
}

/// The expression a tree stands for over `dim` state components, `ref`s naming
/// entries of `shared` (those read so far).
pub fn read(tree: ExprTree, shared: &[Arc<Expr>], dim: usize) -> Result<Expr, Unreadable> {
    let mut trail = Vec::new();
    match read_at(tree, shared, dim, &mut trail) {
        Ok(e) => Ok(Arc::unwrap_or_clone(e)),
        Err(message) => Err(Unreadable { trail, message }),
    }
}

/// The node a tree stands for: a `ref` is the entry's own node, so what the file
/// shares stays shared.
fn read_at(tree: ExprTree, shared: &[Arc<Expr>], dim: usize, trail: &mut Vec<usize>) -> Result<Arc<Expr>, String> {
    let (op, operands) = match tree {
        ExprTree::Const(c) => return Ok(Arc::new(Expr::constant(c))),
        ExprTree::Var(i) if i < dim as u64 => return Ok(Arc::new(Expr::Var(i as usize))),
        ExprTree::Var(i) => return Err(format!("state component {i} does not exist (there are {dim})")),
        ExprTree::Ref(k) => {
            return match shared.get(k as usize) {
                Some(e) => Ok(Arc::clone(e)),
                None => Err(format!("`ref` {k} names no earlier entry of `shared` ({} before it)", shared.len())),
            }
        }
        ExprTree::Op(op, operands) => (op, operands),
    };
    let mut read = Vec::with_capacity(operands.len());
    for (i, operand) in operands.into_iter().enumerate() {
        trail.push(i + 1);
        read.push(read_at(operand, shared, dim, trail)?);
        trail.pop();
    }
    let mut next = read.into_iter();
    // The record's reader checked the operand counts against the tags.
    let mut one = || next.next().expect("the reader checked the operand count");
    let list = |next: std::vec::IntoIter<Arc<Expr>>| next.map(Arc::unwrap_or_clone).collect();
    Ok(Arc::new(match op {
        Operator::Neg => Expr::Neg(one()),
        Operator::Abs => Expr::Abs(one()),
        Operator::Sqrt => Expr::Sqrt(one()),
        Operator::Exp => Expr::Exp(one()),
        Operator::Sin => Expr::Sin(one()),
        Operator::Cos => Expr::Cos(one()),
        Operator::Add => Expr::Add(one(), one()),
        Operator::Sub => Expr::Sub(one(), one()),
        Operator::Mul => Expr::Mul(one(), one()),
        Operator::Div => Expr::Div(one(), one()),
        Operator::Min => Expr::Min(list(next)),
        Operator::Max => Expr::Max(list(next)),
        Operator::Norm => Expr::Norm(list(next)),
    }))
}
