//! Point masses of any dimension d: the single integrator (velocity control) and the
//! double integrator (acceleration control, exact zero-order hold). Both are affine,
//! so the MILP baseline takes them, and their Jacobians are constants written out.

use super::{AdjointStep, Dynamics, JacobianMut, Vector, VectorMut};

/// Names of d position components: x, y, z up to three, else p1..pd; `prefix` is
/// put before them (`v` for velocities, `u` for controls).
fn axes(d: usize, prefix: &str) -> Vec<String> {
    const XYZ: [&str; 3] = ["x", "y", "z"];
    if d <= 3 {
        XYZ[..d].iter().map(|a| format!("{prefix}{a}")).collect()
    } else {
        let stem = if prefix.is_empty() { "p" } else { prefix };
        (1..=d).map(|i| format!("{stem}{i}")).collect()
    }
}

/// x_{t+1} = x_t + dt u_t in d dimensions: state the position, control its velocity.
#[derive(Clone, Debug)]
pub struct SingleIntegrator {
    /// Time step, seconds.
    pub dt: f64,
    /// d, the number of position components (2 in the paper).
    pub dim: usize,
}

impl SingleIntegrator {
    /// The paper's planar integrator: state (x, y), control (ux, uy).
    pub fn planar(dt: f64) -> SingleIntegrator {
        SingleIntegrator { dt, dim: 2 }
    }
}

impl Dynamics for SingleIntegrator {
    fn name(&self) -> &str {
        "single-integrator"
    }
    fn state_names(&self) -> Vec<String> {
        axes(self.dim, "")
    }
    fn control_names(&self) -> Vec<String> {
        axes(self.dim, "u")
    }
    fn state_dim(&self) -> usize {
        self.dim
    }
    fn control_dim(&self) -> usize {
        self.dim
    }
    fn position_dim(&self) -> usize {
        self.dim.min(3)
    }
    /// Zero velocity is rest.
    fn rest(&self, _x: Vector<'_>, mut u: VectorMut<'_>) -> bool {
        u.fill(0.0);
        true
    }
    fn step(&self, x: Vector<'_>, u: Vector<'_>, mut next: VectorMut<'_>) {
        for i in 0..self.dim {
            next[i] = x[i] + self.dt * u[i];
        }
    }
    fn jacobians(&self, _: Vector<'_>, _: Vector<'_>, mut fx: JacobianMut<'_>, mut fu: JacobianMut<'_>) {
        fx.fill_with_identity();
        fu.fill_with_identity();
        fu *= self.dt;
    }
    fn adjoint_step(&self, step: AdjointStep<'_>) {
        let AdjointStep { lambda, mut lx, mut lu, .. } = step;
        for i in 0..self.dim {
            lx[i] = lambda[i];
            lu[i] = self.dt * lambda[i];
        }
    }
    fn is_affine(&self) -> bool {
        true
    }
}

/// A point mass pushed by its acceleration in d dimensions: state (p_1..p_d,
/// v_1..v_d), control (a_1..a_d); the control held over the step (zero-order hold)
/// gives p+ = p + dt v + dt^2/2 a, v+ = v + dt a, exactly.
#[derive(Clone, Debug)]
pub struct DoubleIntegrator {
    /// Time step, seconds.
    pub dt: f64,
    /// d, the number of position components.
    pub dim: usize,
}

impl Dynamics for DoubleIntegrator {
    fn name(&self) -> &str {
        "double-integrator"
    }
    fn state_names(&self) -> Vec<String> {
        let mut names = axes(self.dim, "");
        names.extend(axes(self.dim, "v"));
        names
    }
    fn control_names(&self) -> Vec<String> {
        axes(self.dim, "a")
    }
    fn state_dim(&self) -> usize {
        2 * self.dim
    }
    fn control_dim(&self) -> usize {
        self.dim
    }
    fn position_dim(&self) -> usize {
        self.dim.min(3)
    }
    /// The deceleration that stops it in one step.
    fn rest(&self, x: Vector<'_>, mut u: VectorMut<'_>) -> bool {
        for i in 0..self.dim {
            u[i] = -x[self.dim + i] / self.dt;
        }
        true
    }
    fn step(&self, x: Vector<'_>, u: Vector<'_>, mut next: VectorMut<'_>) {
        let (d, dt) = (self.dim, self.dt);
        for i in 0..d {
            next[i] = x[i] + dt * x[d + i] + 0.5 * dt * dt * u[i];
            next[d + i] = x[d + i] + dt * u[i];
        }
    }
    fn jacobians(&self, _: Vector<'_>, _: Vector<'_>, mut fx: JacobianMut<'_>, mut fu: JacobianMut<'_>) {
        let (d, dt) = (self.dim, self.dt);
        fx.fill_with_identity();
        fu.fill(0.0);
        for i in 0..d {
            fx[(i, d + i)] = dt;
            fu[(i, i)] = 0.5 * dt * dt;
            fu[(d + i, i)] = dt;
        }
    }
    fn adjoint_step(&self, step: AdjointStep<'_>) {
        let AdjointStep { lambda: l, mut lx, mut lu, .. } = step;
        let (d, dt) = (self.dim, self.dt);
        for i in 0..d {
            lx[i] = l[i];
            lx[d + i] = dt * l[i] + l[d + i];
            lu[i] = 0.5 * dt * dt * l[i] + dt * l[d + i];
        }
    }
    fn is_affine(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{vector, vector_mut};

    #[test]
    fn names_follow_the_dimension() {
        assert_eq!(SingleIntegrator { dt: 0.1, dim: 3 }.state_names(), ["x", "y", "z"]);
        assert_eq!(SingleIntegrator { dt: 0.1, dim: 3 }.control_names(), ["ux", "uy", "uz"]);
        assert_eq!(SingleIntegrator { dt: 0.1, dim: 4 }.state_names(), ["p1", "p2", "p3", "p4"]);
        let di = DoubleIntegrator { dt: 0.1, dim: 2 };
        assert_eq!(di.state_names(), ["x", "y", "vx", "vy"]);
        assert_eq!(di.control_names(), ["ax", "ay"]);
    }

    /// One step by hand: from rest at the origin, a = (2, -4) for 0.5 s moves the
    /// mass by a t^2 / 2 = (0.25, -0.5) and leaves it at a t = (1, -2).
    #[test]
    fn the_double_integrator_holds_its_acceleration_over_the_step() {
        let di = DoubleIntegrator { dt: 0.5, dim: 2 };
        let mut next = [0.0; 4];
        di.step(vector(&[0.0, 0.0, 0.0, 0.0]), vector(&[2.0, -4.0]), vector_mut(&mut next));
        assert_eq!(next, [0.25, -0.5, 1.0, -2.0]);
        di.step(vector(&[1.0, 1.0, 1.0, 0.0]), vector(&[0.0, 0.0]), vector_mut(&mut next));
        assert_eq!(next, [1.5, 1.0, 1.0, 0.0]);
    }

    /// Many small steps of the continuous dynamics land where one exact step does.
    #[test]
    fn the_exact_hold_agrees_with_a_fine_simulation() {
        let (dt, a, v0) = (0.3, 1.7, -0.4);
        let di = DoubleIntegrator { dt, dim: 1 };
        let mut next = [0.0; 2];
        di.step(vector(&[0.2, v0]), vector(&[a]), vector_mut(&mut next));
        let (mut p, mut v, k) = (0.2, v0, 100_000);
        let h = dt / k as f64;
        for _ in 0..k {
            p += h * v + 0.5 * h * h * a;
            v += h * a;
        }
        assert!((next[0] - p).abs() < 1e-9 && (next[1] - v).abs() < 1e-9, "{next:?} vs ({p}, {v})");
    }
}
