//! Real-valued expressions of the state, as the checker leaves them: params replaced
//! by their values, `def`s inlined, `dist` rewritten as `norm`. An `Expr` is a tree
//! for people and for comparison (two comparisons with equal `mu` are one predicate);
//! `tape::Tape` is the same computation flattened for the planner's hot loop.
//!
//! Operands are shared (`Arc`), not owned: a `def` used in many places is inlined by
//! counting a reference instead of copying its tree, equal operands that are one
//! allocation compare by address first, and freeing a program frees each tree once.
//! In a generated 10 000-line file this cuts a third of what the checker and the program's
//! drop cost. `Arc`, not `Rc`, so a checked program can move between threads.

use rustc_hash::{FxHashMap, FxHashSet};
use std::fmt;
use std::sync::Arc;

/// A real-valued expression over the state vector `x`. Equality is structural, and
/// linear in the nodes of the two DAGs (a pair of shared nodes is compared once).
#[derive(Clone, Debug)]
pub enum Expr {
    /// A constant, held as its bits so that `Expr` can be hashed and compared exactly.
    Const(ConstBits),
    /// `x[i]`.
    Var(usize),
    /// `-a`.
    Neg(Arc<Expr>),
    /// `a + b`.
    Add(Arc<Expr>, Arc<Expr>),
    /// `a - b`.
    Sub(Arc<Expr>, Arc<Expr>),
    /// `a * b`.
    Mul(Arc<Expr>, Arc<Expr>),
    /// `a / b`.
    Div(Arc<Expr>, Arc<Expr>),
    /// `abs(a)`.
    Abs(Arc<Expr>),
    /// The least of the arguments.
    Min(Vec<Expr>),
    /// The greatest of the arguments.
    Max(Vec<Expr>),
    /// `sqrt(a)` (NaN below 0: no value, semantics.md).
    Sqrt(Arc<Expr>),
    /// `exp(a)`.
    Exp(Arc<Expr>),
    /// `sin(a)`, in radians.
    Sin(Arc<Expr>),
    /// `cos(a)`, in radians.
    Cos(Arc<Expr>),
    /// Euclidean norm of the arguments.
    Norm(Vec<Expr>),
}

/// An `f64` compared and hashed by its bits (`-0.0` and `0.0` differ, as they print).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub struct ConstBits(u64);

impl ConstBits {
    /// Holds `v` exactly.
    pub fn new(v: f64) -> ConstBits {
        ConstBits(v.to_bits())
    }

    /// The value held.
    pub fn get(self) -> f64 {
        f64::from_bits(self.0)
    }
}

impl PartialEq for Expr {
    fn eq(&self, other: &Expr) -> bool {
        self.same(other, &mut FxHashSet::default())
    }
}

impl Eq for Expr {}

impl Expr {
    /// Structural equality; `equal` holds the pairs of shared nodes found equal so far
    /// (a pair found different ends the walk, so it needs no entry).
    fn same(&self, other: &Expr, equal: &mut FxHashSet<(usize, usize)>) -> bool {
        let mut pair = |a: &Arc<Expr>, b: &Arc<Expr>| {
            if Arc::ptr_eq(a, b) {
                return true;
            }
            let shared = Arc::strong_count(a) > 1 || Arc::strong_count(b) > 1;
            let key = (Arc::as_ptr(a) as usize, Arc::as_ptr(b) as usize);
            if shared && equal.contains(&key) {
                return true;
            }
            let same = a.same(b, equal);
            if same && shared {
                equal.insert(key);
            }
            same
        };
        match (self, other) {
            (Expr::Const(a), Expr::Const(b)) => a == b,
            (Expr::Var(a), Expr::Var(b)) => a == b,
            (Expr::Neg(a), Expr::Neg(b))
            | (Expr::Abs(a), Expr::Abs(b))
            | (Expr::Sqrt(a), Expr::Sqrt(b))
            | (Expr::Exp(a), Expr::Exp(b))
            | (Expr::Sin(a), Expr::Sin(b))
            | (Expr::Cos(a), Expr::Cos(b)) => pair(a, b),
            (Expr::Add(a, b), Expr::Add(c, d))
            | (Expr::Sub(a, b), Expr::Sub(c, d))
            | (Expr::Mul(a, b), Expr::Mul(c, d))
            | (Expr::Div(a, b), Expr::Div(c, d)) => pair(a, c) && pair(b, d),
            (Expr::Min(a), Expr::Min(b)) | (Expr::Max(a), Expr::Max(b)) | (Expr::Norm(a), Expr::Norm(b)) => {
                a.len() == b.len() && a.iter().zip(b).all(|(a, b)| a.same(b, equal))
            }
            _ => false,
        }
    }

    /// The constant `v`.
    pub fn constant(v: f64) -> Expr {
        Expr::Const(ConstBits::new(v))
    }

    /// The value at `x`. Indices are checked when the expression is built, against the
    /// file's `state` item, so `x` must have that many components. A node shared by
    /// several parents (a `def` used twice) is computed once.
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.eval_in(x, &mut Memo::new())
    }

    fn eval_in(&self, x: &[f64], memo: &mut Memo<f64>) -> f64 {
        let mut v = |a: &Arc<Expr>| memo.once(a, |memo, e| e.eval_in(x, memo));
        match self {
            Expr::Const(c) => c.get(),
            Expr::Var(i) => x[*i],
            Expr::Neg(a) => -v(a),
            Expr::Add(a, b) => v(a) + v(b),
            Expr::Sub(a, b) => v(a) - v(b),
            Expr::Mul(a, b) => v(a) * v(b),
            Expr::Div(a, b) => v(a) / v(b),
            Expr::Abs(a) => v(a).abs(),
            Expr::Sqrt(a) => v(a).sqrt(),
            Expr::Exp(a) => v(a).exp(),
            Expr::Sin(a) => v(a).sin(),
            Expr::Cos(a) => v(a).cos(),
            Expr::Min(args) => args.iter().map(|a| a.eval_in(x, memo)).fold(f64::INFINITY, f64::min),
            Expr::Max(args) => args.iter().map(|a| a.eval_in(x, memo)).fold(f64::NEG_INFINITY, f64::max),
            Expr::Norm(args) => args.iter().map(|a| a.eval_in(x, memo).powi(2)).sum::<f64>().sqrt(),
        }
    }

    /// The value if the expression reads no state component.
    pub fn const_value(&self) -> Option<f64> {
        if self.reads_state() {
            None
        } else {
            Some(self.eval(&[]))
        }
    }

    /// Whether some `x[i]` occurs in the expression.
    pub fn reads_state(&self) -> bool {
        self.reads_state_in(&mut Memo::new())
    }

    fn reads_state_in(&self, memo: &mut Memo<bool>) -> bool {
        if let Expr::Var(_) = self {
            return true;
        }
        let mut reads = false;
        self.for_each_operand(|o| reads = reads || memo.operand(o, |memo, e| e.reads_state_in(memo)));
        reads
    }

    /// Nodes of the tree the expression stands for, every shared node counted as often
    /// as it is reached, saturating: what writing it out in full would cost.
    pub fn tree_size(&self) -> u64 {
        self.tree_size_in(&mut Memo::new())
    }

    fn tree_size_in(&self, memo: &mut Memo<u64>) -> u64 {
        let mut size = 1u64;
        self.for_each_operand(|o| size = size.saturating_add(memo.operand(o, |memo, e| e.tree_size_in(memo))));
        size
    }

    /// Hands each operand to `f`, left to right: what a walk that treats every operator
    /// alike (sizes, sharing, state reads) needs instead of a match of its own.
    pub fn for_each_operand<'a>(&'a self, mut f: impl FnMut(Operand<'a>)) {
        match self {
            Expr::Const(_) | Expr::Var(_) => {}
            Expr::Neg(a) | Expr::Abs(a) | Expr::Sqrt(a) | Expr::Exp(a) | Expr::Sin(a) | Expr::Cos(a) => {
                f(Operand::Shared(a))
            }
            Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) => {
                f(Operand::Shared(a));
                f(Operand::Shared(b));
            }
            Expr::Min(v) | Expr::Max(v) | Expr::Norm(v) => v.iter().for_each(|e| f(Operand::Inline(e))),
        }
    }

    /// Writes the expression with state components named by `names`.
    pub fn display<'a>(&'a self, names: &'a [String]) -> impl fmt::Display + 'a {
        DisplayExpr { expr: self, names }
    }
}

struct DisplayExpr<'a> {
    expr: &'a Expr,
    names: &'a [String],
}

/// Longest text `Expr::display` writes: an expression whose names share nodes (a
/// `def` used twice) is a DAG, and its text, which repeats every shared node, can be
/// exponentially long. Past this many bytes the text ends with `…`.
pub const DISPLAY_LIMIT: usize = 1024;

impl fmt::Display for DisplayExpr<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut text = Bounded { text: String::new(), room: DISPLAY_LIMIT };
        let complete = write_expr(&mut text, self.expr, self.names, 0).is_ok();
        f.write_str(&text.text)?;
        if !complete {
            f.write_str("…")?;
        }
        Ok(())
    }
}

/// A `String` that refuses to grow past `room` bytes (cut at a character boundary).
struct Bounded {
    text: String,
    room: usize,
}

impl fmt::Write for Bounded {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        if s.len() <= self.room {
            self.room -= s.len();
            self.text.push_str(s);
            return Ok(());
        }
        let mut cut = self.room;
        while !s.is_char_boundary(cut) {
            cut -= 1;
        }
        self.text.push_str(&s[..cut]);
        self.room = 0;
        Err(fmt::Error)
    }
}

fn write_expr(f: &mut dyn fmt::Write, e: &Expr, names: &[String], min: u8) -> fmt::Result {
    let lvl = match e {
        Expr::Add(..) | Expr::Sub(..) => 1,
        Expr::Mul(..) | Expr::Div(..) => 2,
        Expr::Neg(..) => 3,
        _ => 4,
    };
    if lvl < min {
        f.write_str("(")?;
    }
    let list = |f: &mut dyn fmt::Write, name: &str, args: &[Expr]| -> fmt::Result {
        write!(f, "{name}(")?;
        for (i, a) in args.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            write_expr(f, a, names, 0)?;
        }
        f.write_str(")")
    };
    match e {
        Expr::Const(c) if c.get() < 0.0 && min > 0 => write!(f, "({})", crate::syntax::number(c.get()))?,
        Expr::Const(c) => f.write_str(&crate::syntax::number(c.get()))?,
        Expr::Var(i) => f.write_str(names.get(*i).map(String::as_str).unwrap_or("?"))?,
        Expr::Neg(a) => {
            f.write_str("-")?;
            write_expr(f, a, names, 3)?;
        }
        Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) => {
            let sym = match e {
                Expr::Add(..) => " + ",
                Expr::Sub(..) => " - ",
                Expr::Mul(..) => " * ",
                _ => " / ",
            };
            write_expr(f, a, names, lvl)?;
            f.write_str(sym)?;
            write_expr(f, b, names, lvl + 1)?;
        }
        Expr::Abs(a) => list(f, "abs", std::slice::from_ref(a))?,
        Expr::Sqrt(a) => list(f, "sqrt", std::slice::from_ref(a))?,
        Expr::Exp(a) => list(f, "exp", std::slice::from_ref(a))?,
        Expr::Sin(a) => list(f, "sin", std::slice::from_ref(a))?,
        Expr::Cos(a) => list(f, "cos", std::slice::from_ref(a))?,
        Expr::Min(v) => list(f, "min", v)?,
        Expr::Max(v) => list(f, "max", v)?,
        Expr::Norm(v) => list(f, "norm", v)?,
    }
    if lvl < min {
        f.write_str(")")?;
    }
    Ok(())
}

/// What a walk over an expression or a formula found at each node that has more than
/// one owner, so that the walk visits every node once however many parents share it:
/// checking makes a `def` (or a `pred`, or a `spec`) used twice one node, and a chain
/// of them that each use the one before twice would otherwise cost 2^n. A node with
/// one owner is reached through one parent only, so it needs no entry, and a tree is
/// walked without a lookup.
pub struct Memo<T> {
    done: FxHashMap<(usize, bool), T>,
}

/// An operand of an expression node (`Expr::for_each_operand`).
pub enum Operand<'a> {
    /// Behind its own pointer, which other parents may hold too.
    Shared(&'a Arc<Expr>),
    /// An argument of `min`, `max` or `norm`, held in its parent's list.
    Inline(&'a Expr),
}

impl<T: Clone> Memo<T> {
    /// `walk(operand)`, computed once if the operand is a shared node.
    pub fn operand(&mut self, o: Operand<'_>, walk: impl FnOnce(&mut Memo<T>, &Expr) -> T) -> T {
        match o {
            Operand::Shared(a) => self.once(a, walk),
            Operand::Inline(e) => walk(self, e),
        }
    }

    /// A memo with nothing in it (no allocation until a shared node is met).
    pub fn new() -> Memo<T> {
        Memo { done: FxHashMap::default() }
    }

    /// `walk(node)` for the node `a` points to, computed once if `a` is shared. Any
    /// node type will do (expressions, formulas): the key is the node's address, and
    /// every node a memo sees outlives the walk.
    pub fn once<'a, N>(&mut self, a: &'a Arc<N>, walk: impl FnOnce(&mut Memo<T>, &'a N) -> T) -> T {
        self.once_under(a, true, walk)
    }

    /// `once` for walks that meet a node under either polarity (negation normal form,
    /// where `<->` needs an operand and its negation): one entry per node and polarity.
    pub fn once_under<'a, N>(
        &mut self,
        a: &'a Arc<N>,
        positive: bool,
        walk: impl FnOnce(&mut Memo<T>, &'a N) -> T,
    ) -> T {
        if Arc::strong_count(a) == 1 {
            return walk(self, a);
        }
        let key = (Arc::as_ptr(a) as *const u8 as usize, positive);
        if let Some(v) = self.done.get(&key) {
            return v.clone();
        }
        let v = walk(self, a);
        self.done.insert(key, v.clone());
        v
    }
}

impl<T: Clone> Default for Memo<T> {
    fn default() -> Memo<T> {
        Memo::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constants_read_no_state_and_print_negatives_in_parentheses() {
        let e = Expr::Sub(Arc::new(Expr::Var(0)), Arc::new(Expr::constant(-1.0)));
        assert!(e.reads_state() && Expr::constant(2.0).const_value() == Some(2.0));
        assert_eq!(e.display(&["y".to_string()]).to_string(), "y - (-1)");
        assert_eq!(e.eval(&[0.5]), 1.5);
    }

    /// x doubled `n` times, each level one node used twice.
    fn doubling(n: usize) -> Expr {
        let mut e = Arc::new(Expr::Var(0));
        for _ in 0..n {
            e = Arc::new(Expr::Add(e.clone(), e.clone()));
        }
        Arc::unwrap_or_clone(e)
    }

    #[test]
    fn a_dag_is_walked_once_per_node() {
        // 2^200 paths: each walk would never end if shared nodes were walked per path.
        let e = doubling(200);
        assert_eq!(e.eval(&[1.0]), 2f64.powi(200));
        assert!(e.reads_state() && e.tree_size() == u64::MAX);
        assert_eq!(doubling(3).tree_size(), 15);
        assert_eq!(e, doubling(200));
        assert_ne!(e, doubling(199));
    }

    #[test]
    fn the_text_of_a_dag_is_cut_at_the_limit() {
        let names = ["x".to_string()];
        let text = doubling(200).display(&names).to_string();
        assert!(text.len() <= DISPLAY_LIMIT + '…'.len_utf8() && text.ends_with('…'), "{} bytes", text.len());
        assert_eq!(doubling(2).display(&names).to_string(), "x + x + (x + x)");
    }
}
