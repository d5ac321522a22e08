//! The MILP under construction: node values as affine expressions with interval
//! bounds, and the big-M constraints of min and max nodes.

use good_lp::{variable, Constraint, Expression, ProblemVariables, Variable};

use super::super::linear::Piecewise;

/// A node's value in the model: an affine expression with interval bounds.
#[derive(Clone)]
pub(super) struct Value {
    pub(super) expr: Expression,
    pub(super) lo: f64,
    pub(super) hi: f64,
}

impl Value {
    pub(super) fn constant(c: f64) -> Value {
        Value { expr: Expression::from(c), lo: c, hi: c }
    }
    pub(super) fn is_constant(&self) -> bool {
        self.lo == self.hi
    }
}

/// The model under construction: variables in creation order (microlp reports values
/// in that order), constraints, counts.
pub(super) struct Model {
    pub(super) vars: ProblemVariables,
    pub(super) count: usize,
    pub(super) constraints: Vec<Constraint>,
    pub(super) binaries: usize,
}

impl Model {
    pub(super) fn continuous(&mut self, lo: f64, hi: f64) -> (Variable, usize) {
        self.count += 1;
        (self.vars.add(variable().min(lo).max(hi)), self.count - 1)
    }
    pub(super) fn binary(&mut self) -> Variable {
        self.count += 1;
        self.binaries += 1;
        self.vars.add(variable().binary())
    }

    /// min (`is_max` false) or max of the operands as a new value.
    pub(super) fn extremum(&mut self, is_max: bool, ops: Vec<Value>) -> Value {
        // Operands that can never be the extremum go; constants fold into one.
        let sign = if is_max { 1.0 } else { -1.0 };
        let (mut kept, mut best_const): (Vec<Value>, Option<f64>) = (Vec::new(), None);
        for v in ops {
            if v.is_constant() {
                let c = v.lo;
                best_const = Some(best_const.map_or(c, |b| if sign * c > sign * b { c } else { b }));
            } else {
                kept.push(v);
            }
        }
        if let Some(c) = best_const {
            kept.push(Value::constant(c));
        }
        // For a max, an operand whose upper end is below another's lower end never wins.
        let floor = kept.iter().map(|v| if is_max { v.lo } else { -v.hi }).fold(f64::NEG_INFINITY, f64::max);
        let mut i = 0;
        while kept.len() > 1 && i < kept.len() {
            let top = if is_max { kept[i].hi } else { -kept[i].lo };
            let own = if is_max { kept[i].lo } else { -kept[i].hi };
            if top < floor || (top == floor && own < floor) {
                kept.swap_remove(i);
            } else {
                i += 1;
            }
        }
        if kept.len() == 1 {
            return kept.pop().expect("one operand is left");
        }
        let lo = kept.iter().map(|v| v.lo).fold(if is_max { f64::NEG_INFINITY } else { f64::INFINITY }, |a, b| {
            if is_max {
                a.max(b)
            } else {
                a.min(b)
            }
        });
        let hi = kept.iter().map(|v| v.hi).fold(if is_max { f64::NEG_INFINITY } else { f64::INFINITY }, |a, b| {
            if is_max {
                a.max(b)
            } else {
                a.min(b)
            }
        });
        let (z, _) = self.continuous(lo, hi);
        if is_max {
            let mut choice = Expression::from(0.0);
            for v in &kept {
                let b = self.binary();
                choice += b;
                // z <= v + (hi - v.lo) (1 - b)
                let m = hi - v.lo;
                self.constraints.push((Expression::from(z) - v.expr.clone() + m * b).leq(m));
            }
            self.constraints.push(choice.eq(1.0));
        } else {
            for v in &kept {
                self.constraints.push((Expression::from(z) - v.expr.clone()).leq(0.0));
            }
        }
        Value { expr: Expression::from(z), lo, hi }
    }
}

/// A state in the model: a known vector (x_0, the history) or variables, with bounds.
pub(super) struct StateBox {
    pub(super) vars: Option<Vec<Variable>>,
    pub(super) value: Vec<f64>,
    pub(super) lo: Vec<f64>,
    pub(super) hi: Vec<f64>,
}

/// A piecewise-linear predicate at one state.
pub(super) fn encode_piecewise(model: &mut Model, p: &Piecewise, x: &StateBox) -> Value {
    match p {
        Piecewise::Affine(a) => {
            let Some(vars) = &x.vars else {
                return Value::constant(a.eval(&x.value));
            };
            let (mut lo, mut hi, mut expr) = (a.constant, a.constant, Expression::from(a.constant));
            for (j, &coef) in a.coeffs.iter().enumerate() {
                if coef != 0.0 {
                    expr += coef * vars[j];
                    lo += (coef * x.lo[j]).min(coef * x.hi[j]);
                    hi += (coef * x.lo[j]).max(coef * x.hi[j]);
                }
            }
            Value { expr, lo, hi }
        }
        Piecewise::Sum(parts) => {
            let vals: Vec<Value> = parts.iter().map(|q| encode_piecewise(model, q, x)).collect();
            let mut out = Value::constant(0.0);
            for v in vals {
                out.expr += v.expr;
                out.lo += v.lo;
                out.hi += v.hi;
            }
            out
        }
        Piecewise::Min(parts) | Piecewise::Max(parts) => {
            let vals = parts.iter().map(|q| encode_piecewise(model, q, x)).collect();
            model.extremum(matches!(p, Piecewise::Max(_)), vals)
        }
    }
}
