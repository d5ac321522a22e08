//! What an atomic predicate's region looks like, as far as the realisability oracle can
//! use it: a half-space (mu affine in x), a ball (mu = r - |rows| or |rows| - r with
//! affine rows: `dist` is a disk, `abs` a slab), or nothing it can reason about.

use std::sync::Arc;

use crate::logic::{Expr, Memo};

/// Coefficients of an affine form, inline up to six state components.
pub type Coefficients = smallvec::SmallVec<[f64; 6]>;

/// An affine function a . x + b of the state.
#[derive(Clone, Debug, PartialEq)]
pub struct Affine {
    /// One coefficient per state component.
    pub a: Coefficients,
    /// The constant.
    pub b: f64,
}

impl Affine {
    fn constant(n: usize, b: f64) -> Affine {
        Affine { a: smallvec::smallvec![0.0; n], b }
    }

    /// The value at `x`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.a.iter().zip(x).map(|(a, x)| a * x).sum::<f64>() + self.b
    }

    /// The one component read, where exactly one is.
    pub fn single_component(&self) -> Option<usize> {
        let mut read = self.a.iter().enumerate().filter(|(_, a)| **a != 0.0);
        let (i, _) = read.next()?;
        read.next().is_none().then_some(i)
    }

    /// Whether component `i` has a nonzero coefficient.
    pub fn reads(&self, i: usize) -> bool {
        self.a[i] != 0.0
    }

    fn combine(mut self, other: &Affine, k: f64) -> Affine {
        for (a, o) in self.a.iter_mut().zip(&other.a) {
            *a += k * o;
        }
        self.b += k * other.b;
        self
    }

    fn scale(mut self, k: f64) -> Affine {
        self.a.iter_mut().for_each(|a| *a *= k);
        self.b *= k;
        self
    }

    fn is_finite(&self) -> bool {
        self.b.is_finite() && self.a.iter().all(|a| a.is_finite())
    }
}

/// The region `mu >= 0` of one predicate.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// `mu = a . x + b`.
    HalfSpace(Affine),
    /// `mu = sign * (radius - |rows(x)|)`: the closed ball when `inside`, its complement's
    /// closure otherwise.
    Ball {
        /// The affine map whose Euclidean norm is taken.
        rows: Vec<Affine>,
        /// The ball's radius.
        radius: f64,
        /// Whether the predicate holds inside the ball.
        inside: bool,
    },
    /// Anything else: the oracle never uses it to prove a product empty.
    Opaque,
}

/// Nesting beyond which an expression is left opaque rather than walked further.
const MAX_DEPTH: usize = 256;

impl Shape {
    /// The shape of `mu >= 0` over `n` state components.
    pub fn of(mu: &Expr, n: usize) -> Shape {
        if let Some(f) = affine(mu, n, 0) {
            return if f.is_finite() { Shape::HalfSpace(f) } else { Shape::Opaque };
        }
        let ball = |r: &Expr, norm: &Expr, inside: bool| -> Option<Shape> {
            let radius = r.const_value()?;
            let rows = match norm {
                Expr::Norm(args) => args.iter().map(|a| affine(a, n, 0)).collect::<Option<Vec<_>>>()?,
                Expr::Abs(arg) => vec![affine(arg, n, 0)?],
                _ => return None,
            };
            let finite = radius.is_finite() && rows.iter().all(Affine::is_finite);
            finite.then_some(Shape::Ball { rows, radius, inside })
        };
        let found = match mu {
            Expr::Sub(r, norm) => ball(r, norm, true).or_else(|| ball(norm, r, false)),
            _ => None,
        };
        found.unwrap_or(Shape::Opaque)
    }

    /// Whether the region's membership depends on component `i`.
    pub fn reads(&self, i: usize) -> bool {
        match self {
            Shape::HalfSpace(f) => f.reads(i),
            Shape::Ball { rows, .. } => rows.iter().any(|r| r.reads(i)),
            Shape::Opaque => false,
        }
    }
}

/// `e` as an affine function of the state, if it is one.
fn affine(e: &Expr, n: usize, depth: usize) -> Option<Affine> {
    affine_in(e, n, depth, &mut Memo::new())
}

/// `affine` with the shared nodes' answers kept, so that a DAG is walked once. An answer
/// cut short by the depth limit is kept too: it only makes a shape opaque.
fn affine_in(e: &Expr, n: usize, depth: usize, memo: &mut Memo<Option<Affine>>) -> Option<Affine> {
    if depth > MAX_DEPTH {
        return None;
    }
    let d = depth + 1;
    let mut of = |a: &Arc<Expr>| memo.once(a, |memo, e| affine_in(e, n, d, memo));
    Some(match e {
        Expr::Const(c) => Affine::constant(n, c.get()),
        Expr::Var(i) => {
            let mut f = Affine::constant(n, 0.0);
            *f.a.get_mut(*i)? = 1.0;
            f
        }
        Expr::Neg(a) => of(a)?.scale(-1.0),
        Expr::Add(a, b) => of(a)?.combine(&of(b)?, 1.0),
        Expr::Sub(a, b) => of(a)?.combine(&of(b)?, -1.0),
        Expr::Mul(a, b) => match (a.const_value(), b.const_value()) {
            (Some(k), _) => of(b)?.scale(k),
            (_, Some(k)) => of(a)?.scale(k),
            _ => return None,
        },
        Expr::Div(a, b) => {
            let k = b.const_value()?;
            if k == 0.0 {
                return None;
            }
            of(a)?.scale(1.0 / k)
        }
        _ => {
            let v = e.const_value()?;
            Affine::constant(n, v)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logic::CheckOptions;

    fn shapes(src: &str) -> Vec<Shape> {
        let program = crate::check_str(src, &CheckOptions::default()).expect("the test spec checks");
        let n = program.state.len();
        program.specs[0].predicates.iter().map(|p| Shape::of(&p.mu, n)).collect()
    }

    #[test]
    fn boxes_are_half_planes_on_one_component() {
        let s = shapes("state x, y\npred a = x in [0.5, 1] & y > 2\nspec s = F a\n");
        assert_eq!(s[0], Shape::HalfSpace(Affine { a: smallvec::smallvec![1.0, 0.0], b: -0.5 }));
        assert_eq!(s[1], Shape::HalfSpace(Affine { a: smallvec::smallvec![-1.0, 0.0], b: 1.0 }));
        assert_eq!(s[2], Shape::HalfSpace(Affine { a: smallvec::smallvec![0.0, 1.0], b: -2.0 }));
    }

    #[test]
    fn disks_slabs_and_the_rest() {
        let s = shapes(
            "state x, y\ndef d = 2 * x - y\npred a = dist((x, y), (1, 2)) <= 0.5\npred b = dist((x, y), (0, 0)) >= 1\n\
             pred c = abs(d - 1) < 0.1\npred e = x * y > 1\nspec s = F (a & b & c & e & x > d / 4)\n",
        );
        let disk = vec![
            Affine { a: smallvec::smallvec![1.0, 0.0], b: -1.0 },
            Affine { a: smallvec::smallvec![0.0, 1.0], b: -2.0 },
        ];
        assert_eq!(s[0], Shape::Ball { rows: disk, radius: 0.5, inside: true });
        assert!(matches!(&s[1], Shape::Ball { radius, inside: false, .. } if *radius == 1.0));
        assert_eq!(
            s[2],
            Shape::Ball {
                rows: vec![Affine { a: smallvec::smallvec![2.0, -1.0], b: -1.0 }],
                radius: 0.1,
                inside: true
            }
        );
        assert_eq!(s[3], Shape::Opaque);
        assert_eq!(s[4], Shape::HalfSpace(Affine { a: smallvec::smallvec![0.5, 0.25], b: 0.0 }));
    }
}
