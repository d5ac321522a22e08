//! Controls that follow a reference: iterative LQR (Gauss-Newton on the tracking
//! cost, the model linearised along the current rollout by its own Jacobians), for
//! guided starts. A first-order climb from zero controls follows a zig-zag poorly
//! on a model with inertia (a double integrator cuts a maze's corners into its
//! walls); one iLQR iteration solves a linear model's tracking exactly, a few solve
//! the unicycle's and the bicycle's.
//!
//! Cost: sum over t = 1..H of ||x_t - r_t||^2 on the tracked components, plus
//! `EFFORT` ||u_t||^2. Control bounds are kept by clamping in the forward pass
//! (the usual clamped iLQR); a step is taken only when it lowers the cost.

use nalgebra::{DMatrix, DVector};

use crate::dynamics::{rollout, vector, Dynamics};

/// Weight of the control effort against the squared tracking error: small, only to
/// keep Q_uu invertible where the state does not depend on a control yet.
const EFFORT: f64 = 1e-4;
/// Gauss-Newton iterations at most.
const ITERATIONS: usize = 40;
/// Step lengths the forward pass tries, longest first.
const STEPS: [f64; 6] = [1.0, 0.5, 0.25, 0.1, 0.03, 0.01];

/// A tracking problem: follow `reference` (rows of n for x_1..x_H) on the `tracked`
/// components, controls within [u_min, u_max].
pub struct Tracker<'a> {
    /// The model, linearised by its own Jacobians.
    pub dynamics: &'a dyn Dynamics,
    /// r_1..r_H, rows of n.
    pub reference: &'a [f64],
    /// Per state component: whether its error counts.
    pub tracked: &'a [bool],
    /// Lower control bounds, one per control, or none at all (`project`'s layout).
    pub u_min: &'a [f64],
    /// Upper control bounds.
    pub u_max: &'a [f64],
}

impl Tracker<'_> {
    fn cost(&self, xs: &[f64], us: &[f64]) -> f64 {
        let n = self.tracked.len();
        let h = self.reference.len() / n.max(1);
        let mut total = EFFORT * us.iter().map(|u| u * u).sum::<f64>();
        for t in 1..=h {
            for i in (0..n).filter(|&i| self.tracked[i]) {
                total += (xs[t * n + i] - self.reference[(t - 1) * n + i]).powi(2);
            }
        }
        total
    }

    fn clamp(&self, u: &mut [f64]) {
        crate::planner::project(u, self.u_min, self.u_max);
    }

    /// Controls (H x m) from `x0`, starting from zero controls; None when the
    /// iterations give nothing finite.
    pub fn solve(&self, x0: &[f64]) -> Option<Vec<f64>> {
        let d = self.dynamics;
        let (n, m) = (d.state_dim(), d.control_dim());
        let h = self.reference.len() / n.max(1);
        let mut us = vec![0.0; h * m];
        self.clamp(&mut us);
        let mut xs = Vec::new();
        rollout(d, x0, &us, &mut xs);
        let mut cost = self.cost(&xs, &us);
        let (mut fx, mut fu) = (DMatrix::zeros(n, n), DMatrix::zeros(n, m));
        let mut gains: Vec<(DMatrix<f64>, DVector<f64>)> = vec![(DMatrix::zeros(m, n), DVector::zeros(m)); h];
        let (mut trial_x, mut trial_u) = (Vec::new(), vec![0.0; h * m]);
        let weight = DVector::from_iterator(n, self.tracked.iter().map(|&t| if t { 2.0 } else { 0.0 }));
        for _ in 0..ITERATIONS {
            // Backward pass: the value function's gradient and Hessian at x_{t+1}.
            let mut vx = DVector::zeros(n);
            let mut vxx = DMatrix::zeros(n, n);
            for t in (0..h).rev() {
                let next = DVector::from_column_slice(&xs[(t + 1) * n..(t + 2) * n]);
                let r = DVector::from_column_slice(&self.reference[t * n..(t + 1) * n]);
                vx += weight.component_mul(&(next - r));
                for i in 0..n {
                    vxx[(i, i)] += weight[i];
                }
                let (x, u) = (&xs[t * n..(t + 1) * n], &us[t * m..(t + 1) * m]);
                d.jacobians(vector(x), vector(u), fx.as_view_mut(), fu.as_view_mut());
                let u = DVector::from_column_slice(u);
                let qu = &u * (2.0 * EFFORT) + fu.tr_mul(&vx);
                let qx = fx.tr_mul(&vx);
                let vxx_fu = &vxx * &fu;
                let mut quu = fu.tr_mul(&vxx_fu);
                for k in 0..m {
                    quu[(k, k)] += 2.0 * EFFORT;
                }
                let qux = vxx_fu.tr_mul(&fx);
                let qxx = fx.tr_mul(&(&vxx * &fx));
                let chol = quu.clone().cholesky()?;
                let gain = -chol.solve(&qux);
                let feed = -chol.solve(&qu);
                vx = qx + gain.tr_mul(&(&quu * &feed)) + gain.tr_mul(&qu) + qux.tr_mul(&feed);
                vxx = qxx + gain.tr_mul(&(&quu * &gain)) + gain.tr_mul(&qux) + qux.tr_mul(&gain);
                vxx = (&vxx + vxx.transpose()) * 0.5;
                gains[t] = (gain, feed);
            }
            // Forward pass: the longest step that lowers the cost.
            let mut improved = false;
            for alpha in STEPS {
                trial_x.resize((h + 1) * n, 0.0);
                trial_x[..n].copy_from_slice(x0);
                for t in 0..h {
                    let (gain, feed) = &gains[t];
                    let dx = DVector::from_iterator(n, (0..n).map(|i| trial_x[t * n + i] - xs[t * n + i]));
                    let du = feed * alpha + gain * dx;
                    for k in 0..m {
                        trial_u[t * m + k] = us[t * m + k] + du[k];
                    }
                    self.clamp(&mut trial_u[t * m..(t + 1) * m]);
                    let (done, rest) = trial_x.split_at_mut((t + 1) * n);
                    d.step(
                        vector(&done[t * n..]),
                        vector(&trial_u[t * m..(t + 1) * m]),
                        crate::dynamics::vector_mut(&mut rest[..n]),
                    );
                }
                let c = self.cost(&trial_x, &trial_u);
                if c.is_finite() && c < cost {
                    std::mem::swap(&mut xs, &mut trial_x);
                    std::mem::swap(&mut us, &mut trial_u);
                    improved = cost - c > 1e-9 * cost.max(1e-12);
                    cost = c;
                    break;
                }
            }
            if !improved {
                break;
            }
        }
        us.iter().all(|u| u.is_finite()).then_some(us)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{DoubleIntegrator, Unicycle};

    fn track(d: &dyn Dynamics, x0: &[f64], reference: &[f64], tracked: &[bool], bound: f64) -> (Vec<f64>, f64) {
        let m = d.control_dim();
        let (lo, hi) = (vec![-bound; m], vec![bound; m]);
        let t = Tracker { dynamics: d, reference, tracked, u_min: &lo, u_max: &hi };
        let us = t.solve(x0).expect("finite controls");
        let mut xs = Vec::new();
        rollout(d, x0, &us, &mut xs);
        let c = t.cost(&xs, &us);
        (us, c)
    }

    /// A double integrator follows a corner it can reach: the error is what the
    /// effort term costs, far below a step's worth.
    #[test]
    fn a_double_integrator_follows_a_reachable_corner() {
        let d = DoubleIntegrator { dt: 0.1, dim: 2 };
        let h = 40;
        let mut reference = Vec::new();
        for t in 1..=h {
            let s = t as f64 / 20.0;
            let (x, y) = if s <= 1.0 { (s, 0.0) } else { (1.0, s - 1.0) };
            reference.extend([x, y, 0.0, 0.0]);
        }
        let (_, cost) = track(&d, &[0.0; 4], &reference, &[true, true, false, false], 10.0);
        assert!(cost < 0.05, "tracking cost {cost}");
        let (us, bounded) = track(&d, &[0.0; 4], &reference, &[true, true, false, false], 1.0);
        assert!(us.iter().all(|u| u.abs() <= 1.0), "controls within the bounds");
        assert!(bounded > cost, "a tighter bound tracks worse: {bounded} vs {cost}");
    }

    /// A unicycle at rest, facing 0.3 rad off the x axis, asked to move up the y
    /// axis: it lags while it turns, then keeps within a few centimetres of the line
    /// (Gauss-Newton finds a local optimum of a non-convex cost: here one that swings
    /// its heading rather than one that holds it).
    #[test]
    fn a_unicycle_turns_to_follow_a_line() {
        let d = Unicycle { dt: 0.1 };
        let (h, n) = (60, 5);
        let reference: Vec<f64> = (1..=h).flat_map(|t| [0.0, 0.02 * t as f64, 0.0, 0.0, 0.0]).collect();
        let x0 = [0.0, 0.0, 0.3, 0.0, 0.0];
        let (us, _) = track(&d, &x0, &reference, &[true, true, false, false, false], 20.0);
        let mut xs = Vec::new();
        rollout(&d, &x0, &us, &mut xs);
        let late: f64 = (h / 2..=h)
            .map(|t| {
                (xs[t * n] - reference[(t - 1) * n]).powi(2) + (xs[t * n + 1] - reference[(t - 1) * n + 1]).powi(2)
            })
            .sum::<f64>()
            / (h / 2 + 1) as f64;
        let path: Vec<String> =
            xs.chunks(n).step_by(6).map(|p| format!("({:.3},{:.3},{:.2})", p[0], p[1], p[2])).collect();
        assert!(late.sqrt() < 0.03, "RMS error over the second half {}: {}", late.sqrt(), path.join(" "));
        let zero: f64 = (h / 2..=h).map(|t| (0.02 * t as f64).powi(2)).sum::<f64>() / (h / 2 + 1) as f64;
        assert!(late < zero / 100.0, "far better than standing still ({zero})");
    }
}
