//! Robot models x_{t+1} = f(x_t, u_t) with their Jacobians, for the planner's adjoint.
//!
//! The built-in models (the paper's single integrator, unicycle and car-following
//! model) have hand-derived Jacobians, checked against finite differences and against
//! their dual-number versions in the tests. A user-defined model is written once, as a
//! step function generic over a dual-number type (`DualModel`), and `Differentiated`
//! gets its Jacobians by forward-mode automatic differentiation (num-dual), so nobody
//! writes Jacobians by hand; see `examples/custom_model.rs`.

mod adjoint;
mod dual;
mod models;

pub use adjoint::{rollout, Adjoint};
pub use dual::{Differentiated, DualModel, MAX_DUAL_DIM};
pub use models::{CarFollowing, SingleIntegrator, Unicycle};
/// The number trait a `DualModel` is generic over (num-dual's), so that a model needs
/// no dependency of its own.
pub use num_dual::DualNum;

/// A discrete-time model.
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
    /// The control that brings the model to rest soonest from `x` (before the caller
    /// clamps it to the bounds), written into `u`; false when the model has no rest to
    /// come to (a car following a lead), which is the default. What a closed loop
    /// applies once its spec is satisfied (`[mpc] satisfied = "hold"`).
    fn rest(&self, _x: &[f64], _u: &mut [f64]) -> bool {
        false
    }
    /// `next = f(x, u)`.
    fn step(&self, x: &[f64], u: &[f64], next: &mut [f64]);
    /// `fx = df/dx` (n x n) and `fu = df/du` (n x m), row-major.
    fn jacobians(&self, x: &[f64], u: &[f64], fx: &mut [f64], fu: &mut [f64]);
    /// One step of the discrete adjoint at (x, u): `lx = f_x^T lambda` and
    /// `lu = f_u^T lambda`. `fx` and `fu` are scratch of `jacobians`' shapes. The
    /// default multiplies the Jacobians out; the built-in models, whose Jacobians are
    /// mostly zeros and ones, write the few products that remain (a sixth of an ACC
    /// MPC's time went to the dense form).
    #[allow(clippy::too_many_arguments)]
    fn adjoint_step(
        &self,
        x: &[f64],
        u: &[f64],
        lambda: &[f64],
        lx: &mut [f64],
        lu: &mut [f64],
        fx: &mut [f64],
        fu: &mut [f64],
    ) {
        self.jacobians(x, u, fx, fu);
        transposed_products((self.state_dim(), self.control_dim()), fx, fu, lambda, lx, lu);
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

/// `lx = fx^T lambda` and `lu = fu^T lambda` for row-major `fx` (n x n) and `fu`
/// (n x m): the dense adjoint step.
pub fn transposed_products(
    (n, m): (usize, usize),
    fx: &[f64],
    fu: &[f64],
    lambda: &[f64],
    lx: &mut [f64],
    lu: &mut [f64],
) {
    for (k, out) in lu[..m].iter_mut().enumerate() {
        *out = (0..n).map(|i| fu[i * m + k] * lambda[i]).sum();
    }
    for (j, out) in lx[..n].iter_mut().enumerate() {
        *out = (0..n).map(|i| fx[i * n + j] * lambda[i]).sum();
    }
}

/// Why a model cannot be built: regex-automata's style, an opaque value with
/// predicates, whose `Display` says everything.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelError {
    kind: ModelErrorKind,
}

#[derive(Clone, Debug, PartialEq)]
enum ModelErrorKind {
    TooLarge { model: String, states: usize, controls: usize },
    Invalid(String),
}

impl ModelError {
    /// A model's input (a profile, an initial state) that does not make sense.
    pub fn invalid(why: impl Into<String>) -> ModelError {
        ModelError { kind: ModelErrorKind::Invalid(why.into()) }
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
            ModelErrorKind::Invalid(why) => f.write_str(why),
        }
    }
}

impl std::error::Error for ModelError {}

/// The built-in models by scenario name.
pub fn builtin(name: &str, dt: f64) -> Option<Box<dyn Dynamics>> {
    Some(match name {
        "single-integrator" => Box::new(SingleIntegrator { dt }),
        "unicycle" => Box::new(Unicycle { dt }),
        "acc" => Box::new(CarFollowing { dt }),
        _ => return None,
    })
}

/// Names `builtin` knows.
pub const BUILTIN: [&str; 3] = ["single-integrator", "unicycle", "acc"];

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::DualNum;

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
        fn step<D: DualNum<Primitive = f64> + Copy>(&self, p: &[D], u: &[D], next: &mut [D]) {
            let dt = 0.1;
            next[0] = p[0] + p[3] * p[2].cos() * dt;
            next[1] = p[1] + p[3] * p[2].sin() * dt;
            next[2] = p[2] + p[4] * dt;
            next[3] = p[3] + u[0] * dt;
            next[4] = p[4] + u[1] * dt;
        }
    }

    fn finite_difference(d: &dyn Dynamics, x: &[f64], u: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let (n, m) = (d.state_dim(), d.control_dim());
        let h = 1e-6;
        let (mut fx, mut fu) = (vec![0.0; n * n], vec![0.0; n * m]);
        let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
        for j in 0..n + m {
            let (mut xp, mut up, mut xm, mut um) = (x.to_vec(), u.to_vec(), x.to_vec(), u.to_vec());
            if j < n {
                xp[j] += h;
                xm[j] -= h;
            } else {
                up[j - n] += h;
                um[j - n] -= h;
            }
            d.step(&xp, &up, &mut a);
            d.step(&xm, &um, &mut b);
            for i in 0..n {
                let v = (a[i] - b[i]) / (2.0 * h);
                if j < n {
                    fx[i * n + j] = v;
                } else {
                    fu[i * m + j - n] = v;
                }
            }
        }
        (fx, fu)
    }

    fn check(d: &dyn Dynamics, x: &[f64], u: &[f64]) {
        let (n, m) = (d.state_dim(), d.control_dim());
        let (mut fx, mut fu) = (vec![0.0; n * n], vec![0.0; n * m]);
        d.jacobians(x, u, &mut fx, &mut fu);
        let (gx, gu) = finite_difference(d, x, u);
        for (a, b) in fx.iter().zip(&gx).chain(fu.iter().zip(&gu)) {
            assert!((a - b).abs() < 1e-7, "{}: analytic {a} vs finite difference {b}", d.name());
        }
        // The adjoint step against the transposed products of those Jacobians.
        let lambda: Vec<f64> = (0..n).map(|i| 0.7 - 0.45 * i as f64).collect();
        let (mut lx, mut lu) = (vec![f64::NAN; n], vec![f64::NAN; m]);
        d.adjoint_step(x, u, &lambda, &mut lx, &mut lu, &mut vec![0.0; n * n], &mut vec![0.0; n * m]);
        let (mut want_x, mut want_u) = (vec![0.0; n], vec![0.0; m]);
        transposed_products((n, m), &fx, &fu, &lambda, &mut want_x, &mut want_u);
        for (j, (got, want)) in lx.iter().zip(&want_x).enumerate() {
            assert!((got - want).abs() < 1e-12, "{}: (f_x^T lambda)_{j} = {got} vs {want}", d.name());
        }
        for (k, (got, want)) in lu.iter().zip(&want_u).enumerate() {
            assert!((got - want).abs() < 1e-12, "{}: (f_u^T lambda)_{k} = {got} vs {want}", d.name());
        }
    }

    #[test]
    fn jacobians_match_finite_differences() {
        check(&SingleIntegrator { dt: 0.1 }, &[0.3, -0.2], &[1.0, -2.0]);
        check(&Unicycle { dt: 0.1 }, &[0.3, -0.2, 0.7, 1.3, -0.4], &[0.5, 0.1]);
        check(&CarFollowing { dt: 0.01 }, &[0.0, 15.0, 40.0, -1.0], &[-2.0]);
        check(&Differentiated::new(DualUnicycle).unwrap(), &[0.3, -0.2, 0.7, 1.3, -0.4], &[0.5, 0.1]);
    }

    #[test]
    fn dual_numbers_reproduce_the_hand_derived_jacobian() {
        let (x, u) = ([0.3, -0.2, 0.7, 1.3, -0.4], [0.5, 0.1]);
        let (mut a, mut b) = ([0.0; 25], [0.0; 10]);
        let (mut c, mut d) = ([0.0; 25], [0.0; 10]);
        Unicycle { dt: 0.1 }.jacobians(&x, &u, &mut a, &mut b);
        Differentiated::new(DualUnicycle).unwrap().jacobians(&x, &u, &mut c, &mut d);
        for (p, q) in a.iter().zip(&c).chain(b.iter().zip(&d)) {
            assert!((p - q).abs() < 1e-15);
        }
    }
}
