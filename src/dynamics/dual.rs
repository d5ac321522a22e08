//! Models written once over a number type, differentiated by dual numbers.

use nalgebra::{DVectorView, DVectorViewMut, Scalar};
use num_dual::{Dual64, DualNum};

use super::{Dynamics, JacobianMut, ModelError, ModelErrorKind, Vector, VectorMut};

/// The numbers a `DualModel` computes with: `f64` and num-dual's dual numbers (the
/// arithmetic and functions of `DualNum`, and what nalgebra asks of a matrix entry).
pub trait Number: DualNum<Primitive = f64> + Copy + Scalar {}

impl<D: DualNum<Primitive = f64> + Copy + Scalar> Number for D {}

/// A model written once, generic over the number type: `f64` to simulate, dual
/// numbers to differentiate.
pub trait DualModel: Send + Sync {
    /// The model's name.
    fn name(&self) -> &str;
    /// Names of the state components (their count is n).
    fn state_names(&self) -> Vec<String>;
    /// Names of the control components (their count is m).
    fn control_names(&self) -> Vec<String>;
    /// `next = f(x, u)` over any number type, on nalgebra views.
    fn step<D: Number>(&self, x: DVectorView<'_, D>, u: DVectorView<'_, D>, next: DVectorViewMut<'_, D>);
}

/// Largest state or control dimension `Differentiated` handles: its scratch lives on
/// the stack, so the planner's loop does not allocate.
pub const MAX_DUAL_DIM: usize = 16;

/// A `DualModel` with Jacobians by forward-mode differentiation, one pass per input.
///
/// ```
/// use specc::nalgebra::{DMatrix, DVector, DVectorView, DVectorViewMut};
/// use specc::dynamics::{Differentiated, DualModel, Dynamics, Number};
///
/// /// x' = x + dt * u * x, a model nobody wants to differentiate by hand.
/// struct Growth;
///
/// impl DualModel for Growth {
///     fn name(&self) -> &str { "growth" }
///     fn state_names(&self) -> Vec<String> { vec!["x".into()] }
///     fn control_names(&self) -> Vec<String> { vec!["u".into()] }
///     fn step<D: Number>(&self, x: DVectorView<D>, u: DVectorView<D>, mut next: DVectorViewMut<D>) {
///         next[0] = x[0] + u[0] * x[0] * 0.1;
///     }
/// }
///
/// let model = Differentiated::new(Growth)?;
/// let (x, u) = (DVector::from_element(1, 2.0), DVector::from_element(1, 3.0));
/// let (mut fx, mut fu) = (DMatrix::zeros(1, 1), DMatrix::zeros(1, 1));
/// model.jacobians(x.as_view(), u.as_view(), fx.as_view_mut(), fu.as_view_mut());
/// assert!((fx[(0, 0)] - 1.3).abs() < 1e-12 && (fu[(0, 0)] - 0.2).abs() < 1e-12);
/// # Ok::<(), specc::dynamics::ModelError>(())
/// ```
#[derive(Clone, Debug)]
pub struct Differentiated<M> {
    model: M,
    n: usize,
    m: usize,
}

impl<M: DualModel> Differentiated<M> {
    /// Fails when a dimension exceeds `MAX_DUAL_DIM`.
    pub fn new(model: M) -> Result<Differentiated<M>, ModelError> {
        let (n, m) = (model.state_names().len(), model.control_names().len());
        if n > MAX_DUAL_DIM || m > MAX_DUAL_DIM {
            return Err(ModelError {
                kind: ModelErrorKind::TooLarge { model: model.name().to_string(), states: n, controls: m },
            });
        }
        Ok(Differentiated { model, n, m })
    }
}

impl<M: DualModel> Dynamics for Differentiated<M> {
    fn name(&self) -> &str {
        self.model.name()
    }
    fn state_names(&self) -> Vec<String> {
        self.model.state_names()
    }
    fn control_names(&self) -> Vec<String> {
        self.model.control_names()
    }
    fn state_dim(&self) -> usize {
        self.n
    }
    fn control_dim(&self) -> usize {
        self.m
    }
    fn step(&self, x: Vector<'_>, u: Vector<'_>, next: VectorMut<'_>) {
        self.model.step(x, u, next);
    }
    fn jacobians(&self, x: Vector<'_>, u: Vector<'_>, mut fx: JacobianMut<'_>, mut fu: JacobianMut<'_>) {
        let (n, m) = (self.n, self.m);
        let zero = Dual64::from_re(0.0);
        let mut dx = [zero; MAX_DUAL_DIM];
        let mut du = [zero; MAX_DUAL_DIM];
        let mut out = [zero; MAX_DUAL_DIM];
        for j in 0..n + m {
            for i in 0..n {
                dx[i] = Dual64::new(x[i], if i == j { 1.0 } else { 0.0 });
            }
            for k in 0..m {
                du[k] = Dual64::new(u[k], if n + k == j { 1.0 } else { 0.0 });
            }
            self.model.step(
                DVectorView::from_slice(&dx[..n], n),
                DVectorView::from_slice(&du[..m], m),
                DVectorViewMut::from_slice(&mut out[..n], n),
            );
            for i in 0..n {
                if j < n {
                    fx[(i, j)] = out[i].eps;
                } else {
                    fu[(i, j - n)] = out[i].eps;
                }
            }
        }
    }
}
