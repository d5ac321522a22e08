//! Rollouts of a model and their discrete adjoint: how a gradient with respect to the
//! states becomes one with respect to the controls.

use super::Dynamics;

/// Rolls `controls` (H x m) out from `x0` into `states` ((H + 1) x n).
pub fn rollout(dynamics: &dyn Dynamics, x0: &[f64], controls: &[f64], states: &mut Vec<f64>) {
    let (n, m) = (dynamics.state_dim(), dynamics.control_dim());
    let h = controls.len() / m.max(1);
    states.resize((h + 1) * n, 0.0);
    states[..n].copy_from_slice(x0);
    for t in 0..h {
        let (done, rest) = states.split_at_mut((t + 1) * n);
        dynamics.step(&done[t * n..], &controls[t * m..(t + 1) * m], &mut rest[..n]);
    }
}

/// The discrete adjoint of a rollout, with its scratch: it pulls dJ/dx_t back to
/// dJ/du_t (lambda_t = dJ/dx_t + f_x^T lambda_{t+1}, dJ/du_t = f_u^T lambda_{t+1}).
#[derive(Clone, Debug)]
pub struct Adjoint {
    fx: Vec<f64>,
    fu: Vec<f64>,
    lambda: Vec<f64>,
    lambda_next: Vec<f64>,
}

impl Adjoint {
    /// Scratch sized for `dynamics`.
    pub fn new(dynamics: &dyn Dynamics) -> Adjoint {
        let (n, m) = (dynamics.state_dim(), dynamics.control_dim());
        Adjoint { fx: vec![0.0; n * n], fu: vec![0.0; n * m], lambda: vec![0.0; n], lambda_next: vec![0.0; n] }
    }

    /// `xs` are the (H + 1) x n states of the rollout of `controls`, `gx` the gradient
    /// with respect to each of them; the control gradient is written into `grad`.
    pub fn pull_back(&mut self, dynamics: &dyn Dynamics, xs: &[f64], controls: &[f64], gx: &[f64], grad: &mut [f64]) {
        let (n, m) = (dynamics.state_dim(), dynamics.control_dim());
        let h = controls.len() / m.max(1);
        self.lambda.copy_from_slice(&gx[h * n..(h + 1) * n]);
        for t in (0..h).rev() {
            let (x, u) = (&xs[t * n..(t + 1) * n], &controls[t * m..(t + 1) * m]);
            let lu = &mut grad[t * m..(t + 1) * m];
            dynamics.adjoint_step(x, u, &self.lambda, &mut self.lambda_next, lu, &mut self.fx, &mut self.fu);
            for (l, g) in self.lambda_next.iter_mut().zip(&gx[t * n..(t + 1) * n]) {
                *l += g;
            }
            std::mem::swap(&mut self.lambda, &mut self.lambda_next);
        }
    }
}
