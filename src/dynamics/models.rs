//! The wheeled models (the paper's unicycle, the kinematic bicycle) and the paper's
//! car-following model, with hand-derived Jacobians (checked against finite
//! differences and dual numbers in `dynamics`' tests). The hot methods first view
//! their vectors at the model's fixed sizes (`fixed_rows`): one length check per
//! vector instead of one per component.

use super::{names, AdjointStep, Dynamics, JacobianMut, Vector, VectorMut};

/// The paper's second-order unicycle: state (x, y, theta, v, omega), control
/// (u_a, u_omega); p_{t+1} = p_t + dt [v cos theta, v sin theta, omega, u_a, u_omega].
#[derive(Clone, Debug)]
pub struct Unicycle {
    /// Time step, seconds.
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
    fn rest(&self, p: Vector<'_>, mut u: VectorMut<'_>) -> bool {
        u[0] = -p[3] / self.dt;
        u[1] = -p[4] / self.dt;
        true
    }
    fn step(&self, p: Vector<'_>, u: Vector<'_>, mut next: VectorMut<'_>) {
        let (p, u, mut next) = (p.fixed_rows::<5>(0), u.fixed_rows::<2>(0), next.fixed_rows_mut::<5>(0));
        let (s, c) = p[2].sin_cos();
        next[0] = p[0] + self.dt * p[3] * c;
        next[1] = p[1] + self.dt * p[3] * s;
        next[2] = p[2] + self.dt * p[4];
        next[3] = p[3] + self.dt * u[0];
        next[4] = p[4] + self.dt * u[1];
    }
    fn jacobians(&self, p: Vector<'_>, _: Vector<'_>, mut fx: JacobianMut<'_>, mut fu: JacobianMut<'_>) {
        let (s, c) = p[2].sin_cos();
        let dt = self.dt;
        fx.fill_with_identity();
        fx[(0, 2)] = -dt * p[3] * s;
        fx[(0, 3)] = dt * c;
        fx[(1, 2)] = dt * p[3] * c;
        fx[(1, 3)] = dt * s;
        fx[(2, 4)] = dt;
        fu.fill(0.0);
        fu[(3, 0)] = dt;
        fu[(4, 1)] = dt;
    }
    fn adjoint_step(&self, step: AdjointStep<'_>) {
        let AdjointStep { x: p, lambda: l, mut lx, mut lu, .. } = step;
        let (p, l) = (p.fixed_rows::<5>(0), l.fixed_rows::<5>(0));
        let (mut lx, mut lu) = (lx.fixed_rows_mut::<5>(0), lu.fixed_rows_mut::<2>(0));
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

/// The kinematic bicycle: state (x, y, theta, v), control (a, delta), delta the
/// steering angle of the front wheel; theta turns at v tan(delta) / L for a wheelbase
/// L. Steering is unbounded unless `u_min` / `u_max` bound it: tan grows without
/// limit towards +-pi/2, where no car steers.
#[derive(Clone, Debug)]
pub struct Bicycle {
    /// Time step, seconds.
    pub dt: f64,
    /// L, the distance between the axles, metres.
    pub wheelbase: f64,
}

impl Dynamics for Bicycle {
    fn name(&self) -> &str {
        "bicycle"
    }
    fn state_names(&self) -> Vec<String> {
        names(&["x", "y", "theta", "v"])
    }
    fn control_names(&self) -> Vec<String> {
        names(&["a", "delta"])
    }
    fn state_dim(&self) -> usize {
        4
    }
    fn control_dim(&self) -> usize {
        2
    }
    /// Braking to a stop in one step, wheels straight.
    fn rest(&self, p: Vector<'_>, mut u: VectorMut<'_>) -> bool {
        u[0] = -p[3] / self.dt;
        u[1] = 0.0;
        true
    }
    fn step(&self, p: Vector<'_>, u: Vector<'_>, mut next: VectorMut<'_>) {
        let (p, u, mut next) = (p.fixed_rows::<4>(0), u.fixed_rows::<2>(0), next.fixed_rows_mut::<4>(0));
        let (s, c) = p[2].sin_cos();
        let dt = self.dt;
        next[0] = p[0] + dt * p[3] * c;
        next[1] = p[1] + dt * p[3] * s;
        next[2] = p[2] + dt * p[3] * u[1].tan() / self.wheelbase;
        next[3] = p[3] + dt * u[0];
    }
    fn jacobians(&self, p: Vector<'_>, u: Vector<'_>, mut fx: JacobianMut<'_>, mut fu: JacobianMut<'_>) {
        let (s, c) = p[2].sin_cos();
        let (dt, l) = (self.dt, self.wheelbase);
        let tan = u[1].tan();
        fx.fill_with_identity();
        fx[(0, 2)] = -dt * p[3] * s;
        fx[(0, 3)] = dt * c;
        fx[(1, 2)] = dt * p[3] * c;
        fx[(1, 3)] = dt * s;
        fx[(2, 3)] = dt * tan / l;
        fu.fill(0.0);
        fu[(2, 1)] = dt * p[3] * (1.0 + tan * tan) / l;
        fu[(3, 0)] = dt;
    }
    fn adjoint_step(&self, step: AdjointStep<'_>) {
        let AdjointStep { x: p, u, lambda: l, mut lx, mut lu, .. } = step;
        let (p, l) = (p.fixed_rows::<4>(0), l.fixed_rows::<4>(0));
        let (mut lx, mut lu) = (lx.fixed_rows_mut::<4>(0), lu.fixed_rows_mut::<2>(0));
        let (s, c) = p[2].sin_cos();
        let (dt, wheelbase) = (self.dt, self.wheelbase);
        let tan = u[1].tan();
        lx[0] = l[0];
        lx[1] = l[1];
        lx[2] = -dt * p[3] * s * l[0] + dt * p[3] * c * l[1] + l[2];
        lx[3] = dt * c * l[0] + dt * s * l[1] + dt * tan / wheelbase * l[2] + l[3];
        lu[0] = dt * l[3];
        lu[1] = dt * p[3] * (1.0 + tan * tan) / wheelbase * l[2];
    }
}

/// The paper's car-following model (equation car-dynamics): state (p_ego, v_ego,
/// d_lead, v_rel), control the ego's acceleration; it assumes the lead car keeps its
/// speed, which the MPC environment does not.
#[derive(Clone, Debug)]
pub struct CarFollowing {
    /// Time step, seconds.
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
    fn step(&self, x: Vector<'_>, u: Vector<'_>, mut next: VectorMut<'_>) {
        let (x, mut next) = (x.fixed_rows::<4>(0), next.fixed_rows_mut::<4>(0));
        let (dt, a) = (self.dt, u[0]);
        next[0] = x[0] + x[1] * dt + 0.5 * a * dt * dt;
        next[1] = x[1] + a * dt;
        next[2] = x[2] + x[3] * dt - 0.5 * a * dt * dt;
        next[3] = x[3] - a * dt;
    }
    fn jacobians(&self, _: Vector<'_>, _: Vector<'_>, mut fx: JacobianMut<'_>, mut fu: JacobianMut<'_>) {
        let dt = self.dt;
        fx.fill_with_identity();
        fx[(0, 1)] = dt;
        fx[(2, 3)] = dt;
        fu.copy_from_slice(&[0.5 * dt * dt, dt, -0.5 * dt * dt, -dt]);
    }
    fn adjoint_step(&self, step: AdjointStep<'_>) {
        let AdjointStep { lambda: l, mut lx, mut lu, .. } = step;
        let (l, mut lx) = (l.fixed_rows::<4>(0), lx.fixed_rows_mut::<4>(0));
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
