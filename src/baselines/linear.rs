//! Predicates as piecewise-linear functions of the state, for the MILP encoding: a
//! tree of affine leaves under min, max and sums. `abs` is a max of two pieces; a
//! 2-D Euclidean norm (`dist`, `norm`) is the max of its projections on `sides`
//! directions, which turns a disk `dist(p, c) <= r` into its circumscribed polygon
//! (exact on the polygon's faces, conservative outside it). Anything else that reads
//! the state nonlinearly (products of state terms, sqrt, exp, sin, cos, 3-D norms)
//! is refused with the reason.

use std::sync::Arc;

use crate::logic::{Expr, Memo};

/// c + sum_i coeffs\[i\] x_i.
#[derive(Clone, Debug, PartialEq)]
pub struct Affine {
    /// One per state component.
    pub coeffs: Vec<f64>,
    /// c.
    pub constant: f64,
}

impl Affine {
    fn constant(dim: usize, c: f64) -> Affine {
        Affine { coeffs: vec![0.0; dim], constant: c }
    }

    fn is_constant(&self) -> bool {
        self.coeffs.iter().all(|&c| c == 0.0)
    }

    /// The value at `x`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.constant + self.coeffs.iter().zip(x).map(|(a, b)| a * b).sum::<f64>()
    }

    fn scale(&self, k: f64) -> Affine {
        Affine { coeffs: self.coeffs.iter().map(|c| c * k).collect(), constant: self.constant * k }
    }

    fn plus(&self, other: &Affine) -> Affine {
        Affine {
            coeffs: self.coeffs.iter().zip(&other.coeffs).map(|(a, b)| a + b).collect(),
            constant: self.constant + other.constant,
        }
    }
}

/// A piecewise-linear function of the state.
#[derive(Clone, Debug, PartialEq)]
pub enum Piecewise {
    /// One affine piece.
    Affine(Affine),
    /// The least of the parts (an intersection of half-spaces when >= 0).
    Min(Vec<Piecewise>),
    /// The greatest of the parts (a choice: one binary variable each in the MILP).
    Max(Vec<Piecewise>),
    /// The sum of the parts.
    Sum(Vec<Piecewise>),
}

impl Piecewise {
    /// The value at `x`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        match self {
            Piecewise::Affine(a) => a.eval(x),
            Piecewise::Min(v) => v.iter().map(|p| p.eval(x)).fold(f64::INFINITY, f64::min),
            Piecewise::Max(v) => v.iter().map(|p| p.eval(x)).fold(f64::NEG_INFINITY, f64::max),
            Piecewise::Sum(v) => v.iter().map(|p| p.eval(x)).sum(),
        }
    }

    /// `-self`, with min and max exchanged.
    pub fn negate(&self) -> Piecewise {
        match self {
            Piecewise::Affine(a) => Piecewise::Affine(a.scale(-1.0)),
            Piecewise::Min(v) => Piecewise::Max(v.iter().map(Piecewise::negate).collect()),
            Piecewise::Max(v) => Piecewise::Min(v.iter().map(Piecewise::negate).collect()),
            Piecewise::Sum(v) => Piecewise::Sum(v.iter().map(Piecewise::negate).collect()),
        }
    }

    fn scale(&self, k: f64) -> Piecewise {
        if k < 0.0 {
            return self.scale(-k).negate();
        }
        match self {
            Piecewise::Affine(a) => Piecewise::Affine(a.scale(k)),
            Piecewise::Min(v) => Piecewise::Min(v.iter().map(|p| p.scale(k)).collect()),
            Piecewise::Max(v) => Piecewise::Max(v.iter().map(|p| p.scale(k)).collect()),
            Piecewise::Sum(v) => Piecewise::Sum(v.iter().map(|p| p.scale(k)).collect()),
        }
    }

    fn add(self, other: Piecewise) -> Piecewise {
        match (self, other) {
            (Piecewise::Affine(a), Piecewise::Affine(b)) => Piecewise::Affine(a.plus(&b)),
            // An affine term moves inside a min or max: min(a_i) + b = min(a_i + b).
            (Piecewise::Affine(a), Piecewise::Min(v)) | (Piecewise::Min(v), Piecewise::Affine(a)) => {
                Piecewise::Min(v.into_iter().map(|p| p.add(Piecewise::Affine(a.clone()))).collect())
            }
            (Piecewise::Affine(a), Piecewise::Max(v)) | (Piecewise::Max(v), Piecewise::Affine(a)) => {
                Piecewise::Max(v.into_iter().map(|p| p.add(Piecewise::Affine(a.clone()))).collect())
            }
            (Piecewise::Sum(mut v), other) | (other, Piecewise::Sum(mut v)) => {
                v.push(other);
                Piecewise::Sum(v)
            }
            (a, b) => Piecewise::Sum(vec![a, b]),
        }
    }

    fn as_constant(&self) -> Option<f64> {
        match self {
            Piecewise::Affine(a) if a.is_constant() => Some(a.constant),
            _ => None,
        }
    }

    /// Pieces that need a choice (a binary variable each) when maximised over.
    pub fn max_pieces(&self) -> usize {
        match self {
            Piecewise::Affine(_) => 0,
            Piecewise::Min(v) | Piecewise::Sum(v) => v.iter().map(Piecewise::max_pieces).sum(),
            Piecewise::Max(v) => v.len() + v.iter().map(Piecewise::max_pieces).sum::<usize>(),
        }
    }
}

/// How a predicate was made linear, for the report.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Approximations {
    /// Euclidean norms replaced by polygons.
    pub polygons: usize,
}

/// Why an expression has no piecewise-linear form (what the MILP needs).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NotLinear(Why);

#[derive(Clone, Debug, PartialEq, Eq)]
enum Why {
    Product,
    Division,
    Norm(usize),
    NonlinearNorm,
    Sqrt,
    Exp,
    Trig,
}

impl std::fmt::Display for NotLinear {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Why::Product => f.write_str("it multiplies two terms that depend on the state"),
            Why::Division => f.write_str("it divides by a term that depends on the state"),
            Why::Norm(n) => {
                write!(f, "it takes a Euclidean norm in {n} dimensions (only 1 and 2 have a polygon form here)")
            }
            Why::NonlinearNorm => f.write_str("it takes the norm of a nonlinear term"),
            Why::Sqrt => f.write_str("it takes a square root of the state"),
            Why::Exp => f.write_str("it takes exp of the state"),
            Why::Trig => f.write_str("it takes sin or cos of the state"),
        }
    }
}

impl std::error::Error for NotLinear {}

/// `e` over a state of `dim` components as a piecewise-linear function, norms as
/// `sides`-gons; `Err` says why it cannot be.
pub fn piecewise(e: &Expr, dim: usize, sides: usize, notes: &mut Approximations) -> Result<Piecewise, NotLinear> {
    piecewise_in(e, dim, sides, notes, &mut Memo::new())
}

type Memoised = Memo<Result<Piecewise, NotLinear>>;

/// `piecewise` with the shared nodes' answers kept, so that a DAG is walked once.
fn piecewise_in(
    e: &Expr,
    dim: usize,
    sides: usize,
    notes: &mut Approximations,
    memo: &mut Memoised,
) -> Result<Piecewise, NotLinear> {
    if let Some(c) = e.const_value() {
        return Ok(Piecewise::Affine(Affine::constant(dim, c)));
    }
    let arc = |a: &Arc<Expr>, notes: &mut Approximations, memo: &mut Memoised| {
        memo.once(a, |memo, e| piecewise_in(e, dim, sides, notes, memo))
    };
    let inline = |a: &Expr, notes: &mut Approximations, memo: &mut Memoised| piecewise_in(a, dim, sides, notes, memo);
    Ok(match e {
        Expr::Const(c) => Piecewise::Affine(Affine::constant(dim, c.get())),
        Expr::Var(i) => {
            let mut a = Affine::constant(dim, 0.0);
            a.coeffs[*i] = 1.0;
            Piecewise::Affine(a)
        }
        Expr::Neg(a) => arc(a, notes, memo)?.negate(),
        Expr::Add(a, b) => arc(a, notes, memo)?.add(arc(b, notes, memo)?),
        Expr::Sub(a, b) => arc(a, notes, memo)?.add(arc(b, notes, memo)?.negate()),
        Expr::Mul(a, b) => {
            let (pa, pb) = (arc(a, notes, memo)?, arc(b, notes, memo)?);
            match (pa.as_constant(), pb.as_constant()) {
                (Some(k), _) => pb.scale(k),
                (_, Some(k)) => pa.scale(k),
                _ => return Err(NotLinear(Why::Product)),
            }
        }
        Expr::Div(a, b) => match arc(b, notes, memo)?.as_constant() {
            Some(k) if k != 0.0 => arc(a, notes, memo)?.scale(1.0 / k),
            _ => return Err(NotLinear(Why::Division)),
        },
        Expr::Abs(a) => {
            let p = arc(a, notes, memo)?;
            Piecewise::Max(vec![p.negate(), p])
        }
        Expr::Min(v) => Piecewise::Min(v.iter().map(|a| inline(a, notes, memo)).collect::<Result<_, _>>()?),
        Expr::Max(v) => Piecewise::Max(v.iter().map(|a| inline(a, notes, memo)).collect::<Result<_, _>>()?),
        Expr::Norm(v) => {
            let parts: Vec<Piecewise> = v.iter().map(|a| inline(a, notes, memo)).collect::<Result<_, _>>()?;
            let affine: Option<Vec<Affine>> = parts
                .iter()
                .map(|p| match p {
                    Piecewise::Affine(a) => Some(a.clone()),
                    _ => None,
                })
                .collect();
            match (affine, parts.len()) {
                (Some(_), 1) => Piecewise::Max(vec![parts[0].negate(), parts[0].clone()]),
                (Some(a), 2) => {
                    notes.polygons += 1;
                    // ||d|| >= max_k <n_k, d>, equal on the sides directions n_k.
                    let faces = (0..sides)
                        .map(|k| {
                            let theta = 2.0 * std::f64::consts::PI * k as f64 / sides as f64;
                            Piecewise::Affine(a[0].scale(theta.cos()).plus(&a[1].scale(theta.sin())))
                        })
                        .collect();
                    Piecewise::Max(faces)
                }
                (Some(_), n) => return Err(NotLinear(Why::Norm(n))),
                (None, _) => return Err(NotLinear(Why::NonlinearNorm)),
            }
        }
        Expr::Sqrt(_) => return Err(NotLinear(Why::Sqrt)),
        Expr::Exp(_) => return Err(NotLinear(Why::Exp)),
        Expr::Sin(_) | Expr::Cos(_) => return Err(NotLinear(Why::Trig)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logic::CheckOptions;

    fn mu(src: &str) -> Vec<Expr> {
        let p = crate::check_str(&format!("state x, y\n{src}"), &CheckOptions::default()).unwrap();
        p.specs[0].predicates.iter().map(|p| p.mu.clone()).collect()
    }

    #[test]
    fn linear_predicates_are_exact_and_disks_become_circumscribed_polygons() {
        let exprs = mu("spec s = F (2 * x - y / 4 > 1 & abs(x - 0.5) < 0.2 & max(x, -y) >= min(y, 3)) & G dist((x, y), (0.1, 0)) > 0.4\n");
        let mut notes = Approximations::default();
        let pw: Vec<Piecewise> = exprs.iter().map(|e| piecewise(e, 2, 16, &mut notes).unwrap()).collect();
        assert_eq!(notes.polygons, 1);
        for i in 0..40 {
            let x = [(i as f64 * 0.37).sin(), (i as f64 * 0.91).cos()];
            for (e, p) in exprs.iter().zip(&pw).take(exprs.len() - 1) {
                assert!((e.eval(&x) - p.eval(&x)).abs() < 1e-12);
            }
            // dist - 0.4 >= polygon form: outside the polygon implies outside the disk.
            let (e, p) = (&exprs[exprs.len() - 1], &pw[pw.len() - 1]);
            let norm = e.eval(&x) + 0.4;
            let lowest = norm * (std::f64::consts::PI / 16.0).cos() - 0.4;
            assert!(p.eval(&x) <= e.eval(&x) + 1e-12 && p.eval(&x) >= lowest - 1e-12, "{x:?}");
        }
    }

    #[test]
    fn nonlinear_predicates_are_refused_with_the_reason() {
        let exprs = mu("spec s = F x * y > 1 & F sin(x) > 0 & F norm(x, y, x) < 1\n");
        let reasons: Vec<String> = exprs
            .iter()
            .map(|e| piecewise(e, 2, 16, &mut Approximations::default()).unwrap_err().to_string())
            .collect();
        assert!(
            reasons[0].contains("multiplies") && reasons[1].contains("sin") && reasons[2].contains("3 dimensions"),
            "{reasons:?}"
        );
    }
}
