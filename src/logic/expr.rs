//! Real-valued expressions of the state, as the checker leaves them: params replaced
//! by their values, `def`s inlined, `dist` rewritten as `norm`. An `Expr` is a tree
//! for people and for comparison (two comparisons with equal `mu` are one predicate);
//! `Tape` is the same computation flattened for the planner's hot loop, with value and
//! gradient in one pass each and no allocation.

use std::collections::HashMap;
use std::fmt;

/// A real-valued expression over the state vector `x`.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Expr {
    /// A constant, held as its bits so that `Expr` can be hashed and compared exactly.
    Const(ConstBits),
    /// `x[i]`.
    Var(usize),
    Neg(Box<Expr>),
    Add(Box<Expr>, Box<Expr>),
    Sub(Box<Expr>, Box<Expr>),
    Mul(Box<Expr>, Box<Expr>),
    Div(Box<Expr>, Box<Expr>),
    Abs(Box<Expr>),
    Min(Vec<Expr>),
    Max(Vec<Expr>),
    Sqrt(Box<Expr>),
    Exp(Box<Expr>),
    Sin(Box<Expr>),
    Cos(Box<Expr>),
    /// Euclidean norm of the arguments.
    Norm(Vec<Expr>),
}

/// An `f64` compared and hashed by its bits (`-0.0` and `0.0` differ, as they print).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub struct ConstBits(u64);

impl ConstBits {
    pub fn new(v: f64) -> ConstBits {
        ConstBits(v.to_bits())
    }
    pub fn get(self) -> f64 {
        f64::from_bits(self.0)
    }
}

impl Expr {
    pub fn constant(v: f64) -> Expr {
        Expr::Const(ConstBits::new(v))
    }

    /// The value at `x`. Indices are checked when the expression is built, against the
    /// file's `state` item, so `x` must have that many components.
    pub fn eval(&self, x: &[f64]) -> f64 {
        match self {
            Expr::Const(c) => c.get(),
            Expr::Var(i) => x[*i],
            Expr::Neg(a) => -a.eval(x),
            Expr::Add(a, b) => a.eval(x) + b.eval(x),
            Expr::Sub(a, b) => a.eval(x) - b.eval(x),
            Expr::Mul(a, b) => a.eval(x) * b.eval(x),
            Expr::Div(a, b) => a.eval(x) / b.eval(x),
            Expr::Abs(a) => a.eval(x).abs(),
            Expr::Min(args) => args.iter().map(|a| a.eval(x)).fold(f64::INFINITY, f64::min),
            Expr::Max(args) => args.iter().map(|a| a.eval(x)).fold(f64::NEG_INFINITY, f64::max),
            Expr::Sqrt(a) => a.eval(x).sqrt(),
            Expr::Exp(a) => a.eval(x).exp(),
            Expr::Sin(a) => a.eval(x).sin(),
            Expr::Cos(a) => a.eval(x).cos(),
            Expr::Norm(args) => args.iter().map(|a| a.eval(x).powi(2)).sum::<f64>().sqrt(),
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

    pub fn reads_state(&self) -> bool {
        match self {
            Expr::Const(_) => false,
            Expr::Var(_) => true,
            Expr::Neg(a) | Expr::Abs(a) | Expr::Sqrt(a) | Expr::Exp(a) | Expr::Sin(a) | Expr::Cos(a) => a.reads_state(),
            Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) => a.reads_state() || b.reads_state(),
            Expr::Min(v) | Expr::Max(v) | Expr::Norm(v) => v.iter().any(Expr::reads_state),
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

impl fmt::Display for DisplayExpr<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_expr(f, self.expr, self.names, 0)
    }
}

fn write_expr(f: &mut fmt::Formatter<'_>, e: &Expr, names: &[String], min: u8) -> fmt::Result {
    let lvl = match e {
        Expr::Add(..) | Expr::Sub(..) => 1,
        Expr::Mul(..) | Expr::Div(..) => 2,
        Expr::Neg(..) => 3,
        _ => 4,
    };
    if lvl < min {
        f.write_str("(")?;
    }
    let list = |f: &mut fmt::Formatter<'_>, name: &str, args: &[Expr]| -> fmt::Result {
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
        Expr::Const(c) if c.get() < 0.0 && min > 0 => write!(f, "({})", c.get())?,
        Expr::Const(c) => write!(f, "{}", c.get())?,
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

/// One instruction of a `Tape`; operands are indices of earlier slots.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
enum Op {
    Const(ConstBits),
    Var(u32),
    Neg(u32),
    Add(u32, u32),
    Sub(u32, u32),
    Mul(u32, u32),
    Div(u32, u32),
    Abs(u32),
    Min(u32, u32),
    Max(u32, u32),
    Sqrt(u32),
    Exp(u32),
    Sin(u32),
    Cos(u32),
    /// Squared, to build `norm` from sums; its square root is an `Sqrt`.
    Square(u32),
}

/// Several expressions flattened into one straight-line program with shared
/// sub-expressions computed once. `eval` fills one value per slot; `backward` turns
/// seeds on the outputs into the gradient with respect to `x`.
#[derive(Clone, Debug, Default)]
pub struct Tape {
    ops: Vec<Op>,
    outputs: Vec<u32>,
    dim: usize,
}

impl Tape {
    /// Builds the tape of `exprs` over a state of `dim` components.
    pub fn new(exprs: &[Expr], dim: usize) -> Tape {
        let mut builder = TapeBuilder { ops: Vec::new(), index: HashMap::new() };
        let outputs = exprs.iter().map(|e| builder.push_expr(e)).collect();
        Tape { ops: builder.ops, outputs, dim }
    }

    /// Slots of scratch that `eval` and `backward` need.
    pub fn slots(&self) -> usize {
        self.ops.len()
    }

    pub fn outputs(&self) -> usize {
        self.outputs.len()
    }

    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Evaluates every slot at `x`; output k's value is `out[k]`.
    #[track_caller]
    pub fn eval(&self, x: &[f64], slots: &mut [f64], out: &mut [f64]) {
        assert!(x.len() >= self.dim && slots.len() >= self.ops.len() && out.len() >= self.outputs.len(), "tape workspace too small");
        for (i, op) in self.ops.iter().enumerate() {
            let v = |j: u32| slots[j as usize];
            slots[i] = match *op {
                Op::Const(c) => c.get(),
                Op::Var(k) => x[k as usize],
                Op::Neg(a) => -v(a),
                Op::Add(a, b) => v(a) + v(b),
                Op::Sub(a, b) => v(a) - v(b),
                Op::Mul(a, b) => v(a) * v(b),
                Op::Div(a, b) => v(a) / v(b),
                Op::Abs(a) => v(a).abs(),
                Op::Min(a, b) => v(a).min(v(b)),
                Op::Max(a, b) => v(a).max(v(b)),
                Op::Sqrt(a) => v(a).sqrt(),
                Op::Exp(a) => v(a).exp(),
                Op::Sin(a) => v(a).sin(),
                Op::Cos(a) => v(a).cos(),
                Op::Square(a) => v(a) * v(a),
            };
        }
        for (k, &o) in self.outputs.iter().enumerate() {
            out[k] = slots[o as usize];
        }
    }

    /// Adds `sum_k seed[k] * d out_k / dx` to `grad`. `slots` must hold the values
    /// from `eval` at the same `x`; `adjoint` is scratch of `slots()` length.
    /// Kinks take one side (`abs'(0) = 0`, `min` the first operand on ties,
    /// `sqrt'(0) = 0`), so the result is a subgradient and never NaN at them.
    #[track_caller]
    pub fn backward(&self, slots: &[f64], seed: &[f64], adjoint: &mut [f64], grad: &mut [f64]) {
        assert!(adjoint.len() >= self.ops.len() && grad.len() >= self.dim, "tape workspace too small");
        adjoint[..self.ops.len()].fill(0.0);
        for (k, &o) in self.outputs.iter().enumerate() {
            adjoint[o as usize] += seed[k];
        }
        for i in (0..self.ops.len()).rev() {
            let g = adjoint[i];
            if g == 0.0 {
                continue;
            }
            let v = |j: u32| slots[j as usize];
            let mut add = |j: u32, d: f64| adjoint[j as usize] += g * d;
            match self.ops[i] {
                Op::Const(_) => {}
                Op::Var(k) => grad[k as usize] += g,
                Op::Neg(a) => add(a, -1.0),
                Op::Add(a, b) => {
                    add(a, 1.0);
                    add(b, 1.0);
                }
                Op::Sub(a, b) => {
                    add(a, 1.0);
                    add(b, -1.0);
                }
                Op::Mul(a, b) => {
                    let (va, vb) = (v(a), v(b));
                    add(a, vb);
                    add(b, va);
                }
                Op::Div(a, b) => {
                    let (va, vb) = (v(a), v(b));
                    add(a, 1.0 / vb);
                    add(b, -va / (vb * vb));
                }
                Op::Abs(a) => {
                    let va = v(a);
                    add(a, if va > 0.0 { 1.0 } else if va < 0.0 { -1.0 } else { 0.0 });
                }
                Op::Min(a, b) => {
                    if v(a) <= v(b) {
                        add(a, 1.0)
                    } else {
                        add(b, 1.0)
                    }
                }
                Op::Max(a, b) => {
                    if v(a) >= v(b) {
                        add(a, 1.0)
                    } else {
                        add(b, 1.0)
                    }
                }
                Op::Sqrt(a) => {
                    let s = slots[i];
                    add(a, if s > 0.0 { 0.5 / s } else { 0.0 });
                }
                Op::Exp(a) => {
                    let s = slots[i];
                    add(a, s);
                }
                Op::Sin(a) => add(a, v(a).cos()),
                Op::Cos(a) => add(a, -v(a).sin()),
                Op::Square(a) => add(a, 2.0 * v(a)),
            }
        }
    }
}

struct TapeBuilder {
    ops: Vec<Op>,
    index: HashMap<Op, u32>,
}

impl TapeBuilder {
    fn push(&mut self, op: Op) -> u32 {
        if let Some(&i) = self.index.get(&op) {
            return i;
        }
        let i = self.ops.len() as u32;
        self.ops.push(op);
        self.index.insert(op, i);
        i
    }

    fn fold(&mut self, args: &[Expr], combine: fn(u32, u32) -> Op) -> u32 {
        let mut acc = self.push_expr(&args[0]);
        for a in &args[1..] {
            let b = self.push_expr(a);
            acc = self.push(combine(acc, b));
        }
        acc
    }

    fn push_expr(&mut self, e: &Expr) -> u32 {
        match e {
            Expr::Const(c) => self.push(Op::Const(*c)),
            Expr::Var(i) => self.push(Op::Var(*i as u32)),
            Expr::Neg(a) => {
                let a = self.push_expr(a);
                self.push(Op::Neg(a))
            }
            Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) => {
                let (ia, ib) = (self.push_expr(a), self.push_expr(b));
                self.push(match e {
                    Expr::Add(..) => Op::Add(ia, ib),
                    Expr::Sub(..) => Op::Sub(ia, ib),
                    Expr::Mul(..) => Op::Mul(ia, ib),
                    _ => Op::Div(ia, ib),
                })
            }
            Expr::Abs(a) | Expr::Sqrt(a) | Expr::Exp(a) | Expr::Sin(a) | Expr::Cos(a) => {
                let ia = self.push_expr(a);
                self.push(match e {
                    Expr::Abs(_) => Op::Abs(ia),
                    Expr::Sqrt(_) => Op::Sqrt(ia),
                    Expr::Exp(_) => Op::Exp(ia),
                    Expr::Sin(_) => Op::Sin(ia),
                    _ => Op::Cos(ia),
                })
            }
            Expr::Min(args) => self.fold(args, Op::Min),
            Expr::Max(args) => self.fold(args, Op::Max),
            Expr::Norm(args) => {
                let mut acc = {
                    let a = self.push_expr(&args[0]);
                    self.push(Op::Square(a))
                };
                for a in &args[1..] {
                    let ia = self.push_expr(a);
                    let sq = self.push(Op::Square(ia));
                    acc = self.push(Op::Add(acc, sq));
                }
                self.push(Op::Sqrt(acc))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(i: usize) -> Box<Expr> {
        Box::new(Expr::Var(i))
    }

    #[test]
    fn tape_matches_tree_and_finite_differences() {
        // dist((x, y), (1, 2)) - sin(x) * y + max(x, y) / 3
        let e = Expr::Add(
            Box::new(Expr::Sub(
                Box::new(Expr::Norm(vec![Expr::Sub(v(0), Box::new(Expr::constant(1.0))), Expr::Sub(v(1), Box::new(Expr::constant(2.0)))])),
                Box::new(Expr::Mul(Box::new(Expr::Sin(v(0))), v(1))),
            )),
            Box::new(Expr::Div(Box::new(Expr::Max(vec![Expr::Var(0), Expr::Var(1)])), Box::new(Expr::constant(3.0)))),
        );
        let tape = Tape::new(std::slice::from_ref(&e), 2);
        let x = [0.3, -0.7];
        let mut slots = vec![0.0; tape.slots()];
        let mut out = [0.0];
        tape.eval(&x, &mut slots, &mut out);
        assert!((out[0] - e.eval(&x)).abs() < 1e-15);
        let mut adj = vec![0.0; tape.slots()];
        let mut grad = [0.0; 2];
        tape.backward(&slots, &[1.0], &mut adj, &mut grad);
        for k in 0..2 {
            let h = 1e-6;
            let (mut xp, mut xm) = (x, x);
            xp[k] += h;
            xm[k] -= h;
            let fd = (e.eval(&xp) - e.eval(&xm)) / (2.0 * h);
            assert!((fd - grad[k]).abs() < 1e-6, "component {k}: {fd} vs {}", grad[k]);
        }
    }

    #[test]
    fn shared_subexpressions_are_computed_once() {
        let a = Expr::Sub(v(0), Box::new(Expr::constant(1.0)));
        let tape = Tape::new(&[a.clone(), Expr::Neg(Box::new(a))], 1);
        // x, 1, x - 1, -(x - 1)
        assert_eq!(tape.slots(), 4);
    }
}
