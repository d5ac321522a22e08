//! The operator as semantics.md section 3 writes it: A(x) a dense |Q| x |Q| nalgebra
//! matrix with A(x)_ij = lambda(x, Delta(q_i, q_j)) on the guard's Blake form, and the
//! weight alpha^T A(x_0) ... A(x_{n-1}) beta with the products taken in the semiring.
//! Computed straight from the definitions, every prime of every guard at every step:
//! for inspection, and as the test oracle of the factored recursion
//! (`MatrixOperator`), which must give the same weights.

use nalgebra::{DMatrix, DVector};

use crate::automaton::{CompiledSpec, Factored, Guard};
use crate::semiring::Semiring;

/// A(x) at margin `margin`: row i, column j weighs the transition from state i to
/// state j (0~ where there is none, the rejecting sink left out).
///
/// ```
/// use specc::automaton::CompileOptions;
/// use specc::logic::CheckOptions;
/// use specc::operator::dense;
/// use specc::semiring::MaxPlus;
///
/// let source = "state x\nspec reach = F x >= 1\n";
/// let spec = specc::compile_str(source, &CheckOptions::default(), &CompileOptions::default())?.remove(0);
/// let a = dense::matrix(&spec, MaxPlus, 0.0, &[0.75]);
/// // From the initial state: staying costs nothing, reaching costs the violation 0.25.
/// assert_eq!((a[(0, 0)], a[(0, 1)]), (0.0, -0.25));
/// # Ok::<(), specc::Error>(())
/// ```
pub fn matrix<S: Semiring>(spec: &CompiledSpec, semiring: S, margin: f64, x: &[f64]) -> DMatrix<f64> {
    let n = spec.automaton.num_states();
    let mu: Vec<f64> = spec.predicates.iter().map(|p| p.mu.eval(x)).collect();
    let mut a = DMatrix::from_element(n, n, semiring.zero());
    for (from, to, guard) in spec.automaton.transitions() {
        let product = |cube: &crate::automaton::Cube| {
            cube.iter().fold(semiring.one(), |w, l| {
                let v = mu[l.var as usize];
                let slack = if l.positive { v - margin } else { -v - margin };
                semiring.mul(w, semiring.literal(slack))
            })
        };
        a[(from.index(), to.index())] = match guard {
            Guard::Products { primes, .. } => {
                primes.iter().map(product).fold(semiring.zero(), |sum, w| semiring.add(sum, w))
            }
            Guard::Factored(tree) => weigh_tree(semiring, margin, &mu, tree),
        };
    }
    a
}

/// A factored guard's weight, (x) at each `And` and (+) at each `Or`.
fn weigh_tree<S: Semiring>(semiring: S, margin: f64, mu: &[f64], tree: &Factored) -> f64 {
    match tree {
        Factored::Literal(l) => {
            let v = mu[l.var as usize];
            semiring.literal(if l.positive { v - margin } else { -v - margin })
        }
        Factored::And(parts) => {
            parts.iter().fold(semiring.one(), |w, p| semiring.mul(w, weigh_tree(semiring, margin, mu, p)))
        }
        Factored::Or(parts) => {
            parts.iter().fold(semiring.zero(), |w, p| semiring.add(w, weigh_tree(semiring, margin, mu, p)))
        }
    }
}

/// alpha^T A(x_0) ... A(x_{n-1}) beta over the rows of `xs` (each as long as the
/// spec's state): the weight of the trace.
pub fn weight<S: Semiring>(spec: &CompiledSpec, semiring: S, margin: f64, xs: &[f64]) -> f64 {
    let states = spec.automaton.num_states();
    let mut row = DVector::from_element(states, semiring.zero());
    row[spec.automaton.initial().index()] = semiring.one();
    for x in xs.chunks(spec.state.len().max(1)) {
        row = times(semiring, &row, &matrix(spec, semiring, margin, x));
    }
    spec.automaton.accepting().fold(semiring.zero(), |sum, q| semiring.add(sum, row[q.index()]))
}

/// The row vector `v` times `a`, in the semiring.
fn times<S: Semiring>(semiring: S, v: &DVector<f64>, a: &DMatrix<f64>) -> DVector<f64> {
    DVector::from_fn(a.ncols(), |j, _| {
        (0..a.nrows()).fold(semiring.zero(), |sum, i| semiring.add(sum, semiring.mul(v[i], a[(i, j)])))
    })
}
