//! Robot models x_{t+1} = f(x_t, u_t) with their Jacobians, for the planner's adjoint.
//!
//! The built-in models (the paper's single integrator, unicycle and car-following
//! model) have hand-derived Jacobians, checked against finite differences and against
//! their dual-number versions in the tests. A user-defined model is written once, as a
//! step function generic over a dual-number type (`DualModel`), and `Differentiated`
//! gets its Jacobians by forward-mode automatic differentiation (num-dual), so nobody
//! writes Jacobians by hand; see `examples/custom_model.rs`.

use num_dual::{Dual64, DualNum};

/// A discrete-time model.
pub trait Dynamics: Send + Sync {
    fn name(&self) -> &str;
    fn state_names(&self) -> Vec<String>;
    fn control_names(&self) -> Vec<String>;
    fn state_dim(&self) -> usize;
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
    fn adjoint_step(&self, x: &[f64], u: &[f64], lambda: &[f64], lx: &mut [f64], lu: &mut [f64], fx: &mut [f64], fu: &mut [f64]) {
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
pub fn transposed_products((n, m): (usize, usize), fx: &[f64], fu: &[f64], lambda: &[f64], lx: &mut [f64], lu: &mut [f64]) {
    for (k, out) in lu[..m].iter_mut().enumerate() {
        *out = (0..n).map(|i| fu[i * m + k] * lambda[i]).sum();
    }
    for (j, out) in lx[..n].iter_mut().enumerate() {
        *out = (0..n).map(|i| fx[i * n + j] * lambda[i]).sum();
    }
}

/// x_{t+1} = x_t + dt u_t in the plane: state (x, y), control (ux, uy).
#[derive(Clone, Debug)]
pub struct SingleIntegrator {
    pub dt: f64,
}

impl Dynamics for SingleIntegrator {
    fn name(&self) -> &str {
        "single-integrator"
    }
    fn state_names(&self) -> Vec<String> {
        names(&["x", "y"])
    }
    fn control_names(&self) -> Vec<String> {
        names(&["ux", "uy"])
    }
    fn state_dim(&self) -> usize {
        2
    }
    fn control_dim(&self) -> usize {
        2
    }
    /// Zero velocity is rest.
    fn rest(&self, _x: &[f64], u: &mut [f64]) -> bool {
        u.fill(0.0);
        true
    }
    fn step(&self, x: &[f64], u: &[f64], next: &mut [f64]) {
        next[0] = x[0] + self.dt * u[0];
        next[1] = x[1] + self.dt * u[1];
    }
    fn jacobians(&self, _: &[f64], _: &[f64], fx: &mut [f64], fu: &mut [f64]) {
        fx.copy_from_slice(&[1.0, 0.0, 0.0, 1.0]);
        fu.copy_from_slice(&[self.dt, 0.0, 0.0, self.dt]);
    }
    fn adjoint_step(&self, _: &[f64], _: &[f64], lambda: &[f64], lx: &mut [f64], lu: &mut [f64], _: &mut [f64], _: &mut [f64]) {
        lx[..2].copy_from_slice(&lambda[..2]);
        lu[0] = self.dt * lambda[0];
        lu[1] = self.dt * lambda[1];
    }
    fn is_affine(&self) -> bool {
        true
    }
}

/// The paper's second-order unicycle: state (x, y, theta, v, omega), control
/// (u_a, u_omega); p_{t+1} = p_t + dt [v cos theta, v sin theta, omega, u_a, u_omega].
#[derive(Clone, Debug)]
pub struct Unicycle {
    pub dt: f64,
}

impl Dynamics for Unicycle {
    fn name(&self) -> &str {
        "unicycle"
    }
    fn state_names(&self) -> Vec<String> {
        names(&["x", "y", "theta", "v", "omega"])
    }
    fn control_names(&self) -> Vec<String> {
        names(&["u_a", "u_omega"])
    }
    fn state_dim(&self) -> usize {
        5
    }
    fn control_dim(&self) -> usize {
        2
    }
    /// Braking: the accelerations that take v and omega to zero in one step.
    fn rest(&self, p: &[f64], u: &mut [f64]) -> bool {
        u[0] = -p[3] / self.dt;
        u[1] = -p[4] / self.dt;
        true
    }
    fn step(&self, p: &[f64], u: &[f64], next: &mut [f64]) {
        let (s, c) = p[2].sin_cos();
        next[0] = p[0] + self.dt * p[3] * c;
        next[1] = p[1] + self.dt * p[3] * s;
        next[2] = p[2] + self.dt * p[4];
        next[3] = p[3] + self.dt * u[0];
        next[4] = p[4] + self.dt * u[1];
    }
    fn jacobians(&self, p: &[f64], _: &[f64], fx: &mut [f64], fu: &mut [f64]) {
        let (s, c) = p[2].sin_cos();
        let dt = self.dt;
        fx.fill(0.0);
        for i in 0..5 {
            fx[i * 5 + i] = 1.0;
        }
        fx[2] = -dt * p[3] * s;
        fx[3] = dt * c;
        fx[5 + 2] = dt * p[3] * c;
        fx[5 + 3] = dt * s;
        fx[2 * 5 + 4] = dt;
        fu.fill(0.0);
        fu[3 * 2] = dt;
        fu[4 * 2 + 1] = dt;
    }
    fn adjoint_step(&self, p: &[f64], _: &[f64], l: &[f64], lx: &mut [f64], lu: &mut [f64], _: &mut [f64], _: &mut [f64]) {
        let (s, c) = p[2].sin_cos();
        let dt = self.dt;
        lx[0] = l[0];
        lx[1] = l[1];
        lx[2] = -dt * p[3] * s * l[0] + dt * p[3] * c * l[1] + l[2];
        lx[3] = dt * c * l[0] + dt * s * l[1] + l[3];
        lx[4] = dt * l[2] + l[4];
        lu[0] = dt * l[3];
        lu[1] = dt * l[4];
    }
}

/// The paper's car-following model (equation car-dynamics): state (p_ego, v_ego,
/// d_lead, v_rel), control the ego's acceleration; it assumes the lead car keeps its
/// speed, which the MPC environment does not.
#[derive(Clone, Debug)]
pub struct CarFollowing {
    pub dt: f64,
}

impl Dynamics for CarFollowing {
    fn name(&self) -> &str {
        "acc"
    }
    fn state_names(&self) -> Vec<String> {
        names(&["p_ego", "v_ego", "d_lead", "v_rel"])
    }
    fn control_names(&self) -> Vec<String> {
        names(&["u"])
    }
    fn state_dim(&self) -> usize {
        4
    }
    fn control_dim(&self) -> usize {
        1
    }
    fn step(&self, x: &[f64], u: &[f64], next: &mut [f64]) {
        let (dt, a) = (self.dt, u[0]);
        next[0] = x[0] + x[1] * dt + 0.5 * a * dt * dt;
        next[1] = x[1] + a * dt;
        next[2] = x[2] + x[3] * dt - 0.5 * a * dt * dt;
        next[3] = x[3] - a * dt;
    }
    fn jacobians(&self, _: &[f64], _: &[f64], fx: &mut [f64], fu: &mut [f64]) {
        let dt = self.dt;
        fx.copy_from_slice(&[1.0, dt, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, dt, 0.0, 0.0, 0.0, 1.0]);
        fu.copy_from_slice(&[0.5 * dt * dt, dt, -0.5 * dt * dt, -dt]);
    }
    fn adjoint_step(&self, _: &[f64], _: &[f64], l: &[f64], lx: &mut [f64], lu: &mut [f64], _: &mut [f64], _: &mut [f64]) {
        let dt = self.dt;
        let half = 0.5 * dt * dt;
        lx[0] = l[0];
        lx[1] = dt * l[0] + l[1];
        lx[2] = l[2];
        lx[3] = dt * l[2] + l[3];
        lu[0] = half * l[0] + dt * l[1] - half * l[2] - dt * l[3];
    }
    fn is_affine(&self) -> bool {
        true
    }
}

/// A model written once, generic over the number type: `f64` to simulate, dual
/// numbers to differentiate.
pub trait DualModel: Send + Sync {
    fn name(&self) -> &str;
    fn state_names(&self) -> Vec<String>;
    fn control_names(&self) -> Vec<String>;
    fn step<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], u: &[D], next: &mut [D]);
}

/// Largest state or control dimension `Differentiated` handles: its scratch lives on
/// the stack, so the planner's loop does not allocate.
pub const MAX_DUAL_DIM: usize = 16;

/// A `DualModel` with Jacobians by forward-mode differentiation, one pass per input.
#[derive(Clone, Debug)]
pub struct Differentiated<M> {
    model: M,
    n: usize,
    m: usize,
}

impl<M: DualModel> Differentiated<M> {
    /// Fails when a dimension exceeds `MAX_DUAL_DIM`.
    pub fn new(model: M) -> Result<Differentiated<M>, String> {
        let (n, m) = (model.state_names().len(), model.control_names().len());
        if n > MAX_DUAL_DIM || m > MAX_DUAL_DIM {
            return Err(format!("model `{}` has {n} states and {m} controls; at most {MAX_DUAL_DIM} of each are supported", model.name()));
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
