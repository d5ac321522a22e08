//! Robot models x_{t+1} = f(x_t, u_t) with their Jacobians, for the planner's adjoint.
//!
//! The built-in models (point masses of any dimension, the paper's unicycle and
//! car-following model, the kinematic bicycle, a general linear model; by name in
//! `catalogue`) have hand-derived Jacobians, checked against finite differences and
//! against dual numbers in the tests. A user-defined model is written once, as a
//! step function generic over a dual-number type (`DualModel`), and `Differentiated`
//! gets its Jacobians by forward-mode automatic differentiation (num-dual), so nobody
//! writes Jacobians by hand; see `examples/custom_model.rs`.

mod adjoint;
mod catalogue;
mod dual;
#[cfg(test)]
mod dual_checks;
mod linear;
mod models;
mod point_mass;

pub use adjoint::{rollout, Adjoint};
pub use catalogue::{build, builtin, sized_by_x0, ModelParams, BUILTIN, DEFAULT_WHEELBASE};
pub use dual::{Differentiated, DualModel, Number, MAX_DUAL_DIM};
pub use linear::Linear;
pub use models::{Bicycle, CarFollowing, Unicycle};
/// The number trait a `DualModel` is generic over (num-dual's), so that a model needs
/// no dependency of its own.
pub use num_dual::DualNum;
pub use point_mass::{DoubleIntegrator, SingleIntegrator};

use nalgebra::{DMatrixViewMut, DVectorView, DVectorViewMut};

/// A state, a control or an adjoint as a model reads it: an nalgebra view over the
/// planner's buffer (no copy).
pub type Vector<'a> = DVectorView<'a, f64>;
/// A vector a model writes: a view over the planner's buffer.
pub type VectorMut<'a> = DVectorViewMut<'a, f64>;
/// A Jacobian a model writes: an n x n or n x m column-major view over the adjoint's
/// scratch, `fx[(i, j)]` = d f_i / d x_j.
pub type JacobianMut<'a> = DMatrixViewMut<'a, f64>;

/// `x` as a model's input.
pub fn vector(x: &[f64]) -> Vector<'_> {
    Vector::from_slice(x, x.len())
}

/// `x` as a model's output.
pub fn vector_mut(x: &mut [f64]) -> VectorMut<'_> {
    let n = x.len();
    VectorMut::from_slice(x, n)
}

/// `buffer` (at least rows x cols, column-major) as a Jacobian to write.
pub fn jacobian_mut(buffer: &mut [f64], rows: usize, cols: usize) -> JacobianMut<'_> {
    JacobianMut::from_slice(&mut buffer[..rows * cols], rows, cols)
}

/// One step of the discrete adjoint, as `Dynamics::adjoint_step` receives it: views over
/// the planner's buffers.
#[derive(Debug)]
pub struct AdjointStep<'a> {
    /// The state x_t.
    pub x: Vector<'a>,
    /// The control u_t.
    pub u: Vector<'a>,
    /// lambda_{t+1}, the adjoint after the step.
    pub lambda: Vector<'a>,
    /// Receives f_x^T lambda.
    pub lx: VectorMut<'a>,
    /// Receives f_u^T lambda.
    pub lu: VectorMut<'a>,
    /// Scratch of `jacobians`' n x n shape.
    pub fx: JacobianMut<'a>,
    /// Scratch of `jacobians`' n x m shape.
    pub fu: JacobianMut<'a>,
}

/// A discrete-time model.
///
/// States, controls and Jacobians are nalgebra views over the planner's buffers: a
/// model indexes them (`x[0]`, `fx[(i, j)]`) or uses nalgebra's algebra on them, and
/// the planner's loops keep their flat layout.
///
/// ```
/// use specc::dynamics::{vector, vector_mut, Dynamics, SingleIntegrator};
///
/// let model = SingleIntegrator::planar(0.1);
/// let mut next = [0.0; 2];
/// model.step(vector(&[1.0, 2.0]), vector(&[10.0, -10.0]), vector_mut(&mut next));
/// assert_eq!(next, [2.0, 1.0]);
/// ```
pub trait Dynamics: Send + Sync {
    /// The model's name, as scenarios write it.
    fn name(&self) -> &str;
    /// Names of the state components, in order.
    fn state_names(&self) -> Vec<String>;
    /// Names of the control components, in order.
    fn control_names(&self) -> Vec<String>;
    /// n, the state's length.
    fn state_dim(&self) -> usize;
    /// m, the control's length.
    fn control_dim(&self) -> usize;
    /// How many leading state components are a position in space (1 to 3), what a
    /// picture draws and guided starts route over; the default says the first two
    /// when there are two.
    fn position_dim(&self) -> usize {
        self.state_dim().min(2)
    }
    /// The control that brings the model to rest soonest from `x` (before the caller
    /// clamps it to the bounds), written into `u`; false when the model has no rest to
    /// come to (a car following a lead), which is the default. What a closed loop
    /// applies once its spec is satisfied (`[mpc] satisfied = "hold"`).
    fn rest(&self, _x: Vector<'_>, _u: VectorMut<'_>) -> bool {
        false
    }
    /// `next = f(x, u)`.
    fn step(&self, x: Vector<'_>, u: Vector<'_>, next: VectorMut<'_>);
    /// `fx = df/dx` (n x n) and `fu = df/du` (n x m).
    fn jacobians(&self, x: Vector<'_>, u: Vector<'_>, fx: JacobianMut<'_>, fu: JacobianMut<'_>);
    /// One step of the discrete adjoint at (x, u): `lx = f_x^T lambda` and
    /// `lu = f_u^T lambda` (see [`AdjointStep`]). The default multiplies the Jacobians
    /// out; the built-in models, whose Jacobians are mostly zeros and ones, write the
    /// few products that remain (a sixth of an ACC MPC's time went to the dense form).
    fn adjoint_step(&self, step: AdjointStep<'_>) {
        let AdjointStep { x, u, lambda, mut lx, mut lu, mut fx, mut fu } = step;
        self.jacobians(x, u, fx.as_view_mut(), fu.as_view_mut());
        lx.gemv_tr(1.0, &fx, &lambda, 0.0);
        lu.gemv_tr(1.0, &fu, &lambda, 0.0);
    }
    /// Whether f is affine in (x, u), so its Jacobians are the same everywhere (what
    /// the MILP baseline needs). Say true only when it is.
    fn is_affine(&self) -> bool {
        false
    }
}

fn names(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

/// Why a model cannot be built: regex-automata's style, an opaque value with
/// predicates, whose `Display` says everything.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelError {
    kind: ModelErrorKind,
}

#[derive(Clone, Debug, PartialEq)]
enum ModelErrorKind {
    TooLarge {
        model: String,
        states: usize,
        controls: usize,
    },
    Invalid(String),
    /// A scenario key whose value does not make the model.
    Key {
        key: &'static str,
        why: String,
    },
}

impl ModelError {
    /// A model's input (a profile, an initial state) that does not make sense.
    pub fn invalid(why: impl Into<String>) -> ModelError {
        ModelError { kind: ModelErrorKind::Invalid(why.into()) }
    }

    /// The `[model]` key `key` holds a value that does not make a model, `why`.
    pub fn at(key: &'static str, why: String) -> ModelError {
        ModelError { kind: ModelErrorKind::Key { key, why } }
    }

    /// The scenario key at fault, when there is one.
    pub fn key(&self) -> Option<&'static str> {
        match &self.kind {
            ModelErrorKind::Key { key, .. } => Some(key),
            _ => None,
        }
    }

    /// Whether the model has more states or controls than `MAX_DUAL_DIM`.
    pub fn is_too_large(&self) -> bool {
        matches!(self.kind, ModelErrorKind::TooLarge { .. })
    }
}

impl std::fmt::Display for ModelError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.kind {
            ModelErrorKind::TooLarge { model, states, controls } => {
                write!(f, "model `{model}` has {states} states and {controls} controls; at most {MAX_DUAL_DIM} of each are supported")
            }
            ModelErrorKind::Invalid(why) | ModelErrorKind::Key { why, .. } => f.write_str(why),
        }
    }
}

impl std::error::Error for ModelError {}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    /// The unicycle once more, written generically: its dual Jacobians must equal the
    /// hand-derived ones.
    struct DualUnicycle;

    impl DualModel for DualUnicycle {
        fn name(&self) -> &str {
            "dual-unicycle"
        }
        fn state_names(&self) -> Vec<String> {
            Unicycle { dt: 0.1 }.state_names()
        }
        fn control_names(&self) -> Vec<String> {
            Unicycle { dt: 0.1 }.control_names()
        }
        fn step<D: Number>(&self, p: DVectorView<'_, D>, u: DVectorView<'_, D>, mut next: DVectorViewMut<'_, D>) {
            let dt = 0.1;
            next[0] = p[0] + p[3] * p[2].cos() * dt;
            next[1] = p[1] + p[3] * p[2].sin() * dt;
            next[2] = p[2] + p[4] * dt;
            next[3] = p[3] + u[0] * dt;
            next[4] = p[4] + u[1] * dt;
        }
    }

    fn step(d: &dyn Dynamics, x: &DVector<f64>, u: &DVector<f64>) -> DVector<f64> {
        let mut next = DVector::zeros(d.state_dim());
        d.step(x.as_view(), u.as_view(), next.as_view_mut());
        next
    }

    fn jacobians(d: &dyn Dynamics, x: &DVector<f64>, u: &DVector<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
        let (n, m) = (d.state_dim(), d.control_dim());
        let (mut fx, mut fu) = (DMatrix::zeros(n, n), DMatrix::zeros(n, m));
        d.jacobians(x.as_view(), u.as_view(), fx.as_view_mut(), fu.as_view_mut());
        (fx, fu)
    }

    /// Central differences, one column per input.
    fn finite_difference(d: &dyn Dynamics, x: &DVector<f64>, u: &DVector<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
        let (n, m) = (d.state_dim(), d.control_dim());
        let h = 1e-6;
        let (mut fx, mut fu) = (DMatrix::zeros(n, n), DMatrix::zeros(n, m));
        for j in 0..n + m {
            let (mut xp, mut up, mut xm, mut um) = (x.clone(), u.clone(), x.clone(), u.clone());
            if j < n {
                xp[j] += h;
                xm[j] -= h;
            } else {
                up[j - n] += h;
                um[j - n] -= h;
            }
            let column = (step(d, &xp, &up) - step(d, &xm, &um)) / (2.0 * h);
            if j < n {
                fx.set_column(j, &column);
            } else {
                fu.set_column(j - n, &column);
            }
        }
        (fx, fu)
    }

    fn check(d: &dyn Dynamics, x: &[f64], u: &[f64]) {
        let (n, m) = (d.state_dim(), d.control_dim());
        let (x, u) = (DVector::from_column_slice(x), DVector::from_column_slice(u));
        let (fx, fu) = jacobians(d, &x, &u);
        let (gx, gu) = finite_difference(d, &x, &u);
        for (a, b) in fx.iter().zip(gx.iter()).chain(fu.iter().zip(gu.iter())) {
            assert!((a - b).abs() < 1e-7, "{}: analytic {a} vs finite difference {b}", d.name());
        }
        // The adjoint step against the transposed products of those Jacobians.
        let lambda = DVector::from_fn(n, |i, _| 0.7 - 0.45 * i as f64);
        let (mut lx, mut lu) = (DVector::from_element(n, f64::NAN), DVector::from_element(m, f64::NAN));
        let (mut sx, mut su) = (DMatrix::zeros(n, n), DMatrix::zeros(n, m));
        d.adjoint_step(AdjointStep {
            x: x.as_view(),
            u: u.as_view(),
            lambda: lambda.as_view(),
            lx: lx.as_view_mut(),
            lu: lu.as_view_mut(),
            fx: sx.as_view_mut(),
            fu: su.as_view_mut(),
        });
        let (want_x, want_u) = (fx.transpose() * &lambda, fu.transpose() * &lambda);
        for (j, (got, want)) in lx.iter().zip(want_x.iter()).enumerate() {
            assert!((got - want).abs() < 1e-12, "{}: (f_x^T lambda)_{j} = {got} vs {want}", d.name());
        }
        for (k, (got, want)) in lu.iter().zip(want_u.iter()).enumerate() {
            assert!((got - want).abs() < 1e-12, "{}: (f_u^T lambda)_{k} = {got} vs {want}", d.name());
        }
    }

    #[test]
    fn jacobians_match_finite_differences() {
        check(&SingleIntegrator::planar(0.1), &[0.3, -0.2], &[1.0, -2.0]);
        check(&SingleIntegrator { dt: 0.1, dim: 3 }, &[0.3, -0.2, 0.5], &[1.0, -2.0, 0.1]);
        check(&DoubleIntegrator { dt: 0.1, dim: 3 }, &[0.3, -0.2, 0.5, 1.0, 0.0, -1.0], &[1.0, -2.0, 0.1]);
        check(&Bicycle { dt: 0.1, wheelbase: 0.5 }, &[0.3, -0.2, 0.7, 1.3], &[0.5, 0.3]);
        let linear = Linear::from_rows(&[vec![0.9, 0.2], vec![-0.1, 1.0]], &[vec![0.5], vec![0.1]], None).unwrap();
        check(&linear, &[0.3, -0.2], &[1.0]);
        check(&Unicycle { dt: 0.1 }, &[0.3, -0.2, 0.7, 1.3, -0.4], &[0.5, 0.1]);
        check(&CarFollowing { dt: 0.01 }, &[0.0, 15.0, 40.0, -1.0], &[-2.0]);
        check(&Differentiated::new(DualUnicycle).unwrap(), &[0.3, -0.2, 0.7, 1.3, -0.4], &[0.5, 0.1]);
    }

    #[test]
    fn dual_numbers_reproduce_the_hand_derived_jacobian() {
        let (x, u) =
            (DVector::from_column_slice(&[0.3, -0.2, 0.7, 1.3, -0.4]), DVector::from_column_slice(&[0.5, 0.1]));
        let (a, b) = jacobians(&Unicycle { dt: 0.1 }, &x, &u);
        let (c, d) = jacobians(&Differentiated::new(DualUnicycle).unwrap(), &x, &u);
        for (p, q) in a.iter().zip(c.iter()).chain(b.iter().zip(d.iter())) {
            assert!((p - q).abs() < 1e-15);
        }
    }
}
