//! Expressions flattened for the hot loop: a `Tape` is a straight-line program with
//! shared sub-expressions computed once. It evaluates at one state (`eval`,
//! `backward`) or at every step of a trajectory at once (`eval_batch`,
//! `backward_batch`): slot-major rows of n values, so each instruction is one tight
//! loop over time that the compiler vectorises, and dispatch costs once per
//! instruction instead of once per instruction and step (those live in `batch`).

use std::collections::HashMap;

use super::expr::{ConstBits, Expr};

mod batch;
pub use batch::BatchAdjoint;

/// One instruction of a `Tape`; operands are indices of earlier slots.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
enum Op {
    Const(ConstBits),
    Var(u32),
    Neg(u32),
    /// `a + c`: a constant operand is folded into the instruction (no row of copies
    /// of it in the batch forms); `a - c` is `a + (-c)`, the same number in IEEE 754.
    AddConst(u32, ConstBits),
    /// `c - a`.
    ConstSub(ConstBits, u32),
    /// `a * c`.
    MulConst(u32, ConstBits),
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
        let mut builder = TapeBuilder { ops: Vec::new(), index: HashMap::new(), done: HashMap::new() };
        let outputs = exprs.iter().map(|e| builder.push_expr(e)).collect();
        Tape { ops: builder.ops, outputs, dim }
    }

    /// Slots of scratch that `eval` and `backward` need.
    pub fn slots(&self) -> usize {
        self.ops.len()
    }

    /// Expressions the tape computes (one per predicate).
    pub fn outputs(&self) -> usize {
        self.outputs.len()
    }

    /// Components of the state it reads.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Evaluates every slot at `x`; output k's value is `out[k]`.
    #[track_caller]
    pub fn eval(&self, x: &[f64], slots: &mut [f64], out: &mut [f64]) {
        assert!(
            x.len() >= self.dim && slots.len() >= self.ops.len() && out.len() >= self.outputs.len(),
            "tape workspace too small"
        );
        for (i, op) in self.ops.iter().enumerate() {
            let v = |j: u32| slots[j as usize];
            slots[i] = match *op {
                Op::Const(c) => c.get(),
                Op::Var(k) => x[k as usize],
                Op::Neg(a) => -v(a),
                Op::AddConst(a, c) => v(a) + c.get(),
                Op::ConstSub(c, a) => c.get() - v(a),
                Op::MulConst(a, c) => v(a) * c.get(),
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
                Op::AddConst(a, _) => add(a, 1.0),
                Op::ConstSub(_, a) => add(a, -1.0),
                Op::MulConst(a, c) => add(a, c.get()),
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
                    add(
                        a,
                        if va > 0.0 {
                            1.0
                        } else if va < 0.0 {
                            -1.0
                        } else {
                            0.0
                        },
                    );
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
    /// The slot of each node already pushed, by address: a node shared by several
    /// parents (the checker builds each expression once) is walked once, so a chain of
    /// defs that each use the one before twice costs one walk per def, not 2^n.
    done: HashMap<usize, u32>,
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

    /// `a + c`, `c + a`, `a - c`, `c - a`, `a * c` and `c * a` as one instruction with
    /// the constant inside; `None` for the other forms. Each rewrite gives the same
    /// number in IEEE 754 (`+` and `*` commute, `a - c` is `a + (-c)`), and adding
    /// -0 is dropped (`a + (-0) = a` for every a, signed zeros included).
    fn push_with_constant(&mut self, e: &Expr, a: &Expr, b: &Expr) -> Option<u32> {
        let constant = |x: &Expr| if let Expr::Const(c) = x { Some(c.get()) } else { None };
        let (other, c, constant_first) = match (constant(a), constant(b)) {
            _ if matches!(e, Expr::Div(..)) => return None,
            (Some(c), None) => (b, c, true),
            (None, Some(c)) => (a, c, false),
            _ => return None,
        };
        let i = self.push_expr(other);
        let op = match e {
            Expr::Add(..) => Op::AddConst(i, ConstBits::new(c)),
            Expr::Sub(..) if constant_first => Op::ConstSub(ConstBits::new(c), i),
            Expr::Sub(..) => Op::AddConst(i, ConstBits::new(-c)),
            Expr::Mul(..) => Op::MulConst(i, ConstBits::new(c)),
            _ => return None,
        };
        match op {
            Op::AddConst(i, c) if c.get().to_bits() == (-0.0f64).to_bits() => Some(i),
            _ => Some(self.push(op)),
        }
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
        let at = e as *const Expr as usize;
        if let Some(&i) = self.done.get(&at) {
            return i;
        }
        let i = self.push_node(e);
        self.done.insert(at, i);
        i
    }

    fn push_node(&mut self, e: &Expr) -> u32 {
        match e {
            Expr::Const(c) => self.push(Op::Const(*c)),
            Expr::Var(i) => self.push(Op::Var(*i as u32)),
            Expr::Neg(a) => {
                let a = self.push_expr(a);
                self.push(Op::Neg(a))
            }
            Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) => {
                if let Some(i) = self.push_with_constant(e, a, b) {
                    return i;
                }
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
    use std::sync::Arc;

    /// `x[i]`, shared: the operand the tests build expressions from.
    pub(super) fn v(i: usize) -> Arc<Expr> {
        Arc::new(Expr::Var(i))
    }

    #[test]
    fn tape_matches_tree_and_finite_differences() {
        // dist((x, y), (1, 2)) - sin(x) * y + max(x, y) / 3
        let e = Expr::Add(
            Arc::new(Expr::Sub(
                Arc::new(Expr::Norm(vec![
                    Expr::Sub(v(0), Arc::new(Expr::constant(1.0))),
                    Expr::Sub(v(1), Arc::new(Expr::constant(2.0))),
                ])),
                Arc::new(Expr::Mul(Arc::new(Expr::Sin(v(0))), v(1))),
            )),
            Arc::new(Expr::Div(Arc::new(Expr::Max(vec![Expr::Var(0), Expr::Var(1)])), Arc::new(Expr::constant(3.0)))),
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
        let a = Expr::Sub(v(0), Arc::new(Expr::constant(1.0)));
        let tape = Tape::new(&[a.clone(), Expr::Neg(Arc::new(a))], 1);
        // x, x + (-1), -(x + (-1)): the constant lives in its instruction.
        assert_eq!(tape.slots(), 3);
    }

    #[test]
    fn constants_folded_into_instructions_give_the_same_numbers() {
        let c = |v: f64| Arc::new(Expr::constant(v));
        let exprs = [
            Expr::Sub(v(0), c(0.0)),
            Expr::Sub(v(0), c(0.3)),
            Expr::Sub(c(0.7), v(1)),
            Expr::Add(c(-0.1), v(1)),
            Expr::Mul(v(0), c(3.0)),
            Expr::Mul(c(-2.5), v(1)),
            Expr::Add(v(0), c(0.0)),
        ];
        let tape = Tape::new(&exprs, 2);
        // x - 0 is x itself; x + 0 is not (-0 + 0 = +0), so it keeps its instruction.
        assert_eq!(tape.output_slot(0), 0);
        let mut slots = vec![0.0; tape.slots()];
        let mut out = vec![0.0; exprs.len()];
        for x in [[0.1, -0.2], [-0.0, 0.0], [1e300, -3.7e-310], [-1.25, 7.5]] {
            tape.eval(&x, &mut slots, &mut out);
            for (e, &o) in exprs.iter().zip(&out) {
                assert_eq!(o.to_bits(), e.eval(&x).to_bits(), "{e:?} at {x:?}");
            }
        }
    }
}
