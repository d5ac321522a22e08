//! Models written once over a number type, differentiated by dual numbers.

use num_dual::{Dual64, DualNum};

use super::{Dynamics, ModelError, ModelErrorKind};

/// A model written once, generic over the number type: `f64` to simulate, dual
/// numbers to differentiate.
pub trait DualModel: Send + Sync {
    /// The model's name.
    fn name(&self) -> &str;
    /// Names of the state components (their count is n).
    fn state_names(&self) -> Vec<String>;
    /// Names of the control components (their count is m).
    fn control_names(&self) -> Vec<String>;
    /// `next = f(x, u)` over any number type.
    fn step<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], u: &[D], next: &mut [D]);
}

/// Largest state or control dimension `Differentiated` handles: its scratch lives on
/// the stack, so the planner's loop does not allocate.
pub const MAX_DUAL_DIM: usize = 16;

/// A `DualModel` with Jacobians by forward-mode differentiation, one pass per input.
///
/// ```
/// use specc::dynamics::{Differentiated, DualModel, DualNum, Dynamics};
///
/// /// x' = x + dt * u * x, a model nobody wants to differentiate by hand.
/// struct Growth;
///
/// impl DualModel for Growth {
///     fn name(&self) -> &str { "growth" }
///     fn state_names(&self) -> Vec<String> { vec!["x".into()] }
///     fn control_names(&self) -> Vec<String> { vec!["u".into()] }
///     fn step<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], u: &[D], next: &mut [D]) {
///         next[0] = x[0] + u[0] * x[0] * 0.1;
///     }
/// }
///
/// let model = Differentiated::new(Growth)?;
/// let (mut fx, mut fu) = ([0.0], [0.0]);
/// model.jacobians(&[2.0], &[3.0], &mut fx, &mut fu);
/// assert!((fx[0] - 1.3).abs() < 1e-12 && (fu[0] - 0.2).abs() < 1e-12);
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
    fn step(&self, x: &[f64], u: &[f64], next: &mut [f64]) {
        self.model.step(x, u, next);
    }
    fn jacobians(&self, x: &[f64], u: &[f64], fx: &mut [f64], fu: &mut [f64]) {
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
            self.model.step(&dx[..n], &du[..m], &mut out[..n]);
            for i in 0..n {
                if j < n {
                    fx[i * n + j] = out[i].eps;
                } else {
                    fu[i * m + (j - n)] = out[i].eps;
                }
            }
        }
    }
}
