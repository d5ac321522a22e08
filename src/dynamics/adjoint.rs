//! Rollouts of a model and their discrete adjoint: how a gradient with respect to the
//! states becomes one with respect to the controls.

use nalgebra::{DMatrix, DMatrixView, DMatrixViewMut, DVector};

use super::{vector, vector_mut, AdjointStep, Dynamics};

/// Rolls `controls` (H x m) out from `x0` into `states` ((H + 1) x n).
pub fn rollout(dynamics: &dyn Dynamics, x0: &[f64], controls: &[f64], states: &mut Vec<f64>) {
    let (n, m) = (dynamics.state_dim(), dynamics.control_dim());
    let h = controls.len() / m.max(1);
    states.resize((h + 1) * n, 0.0);
    states[..n].copy_from_slice(x0);
    // Each x_t, u_t is a column: the views are made once, not at every step.
    let u = DMatrixView::from_slice(&controls[..h * m], m, h);
    for t in 0..h {
        let (done, rest) = states.split_at_mut((t + 1) * n);
        dynamics.step(vector(&done[t * n..]), u.column(t), vector_mut(&mut rest[..n]));
    }
}

/// The discrete adjoint of a rollout, with its scratch: it pulls dJ/dx_t back to
/// dJ/du_t (lambda_t = dJ/dx_t + f_x^T lambda_{t+1}, dJ/du_t = f_u^T lambda_{t+1}).
#[derive(Clone, Debug)]
pub struct Adjoint {
    fx: DMatrix<f64>,
    fu: DMatrix<f64>,
    lambda: DVector<f64>,
    lambda_next: DVector<f64>,
}

impl Adjoint {
    /// Scratch sized for `dynamics`.
    pub fn new(dynamics: &dyn Dynamics) -> Adjoint {
        let (n, m) = (dynamics.state_dim(), dynamics.control_dim());
        Adjoint {
            fx: DMatrix::zeros(n, n),
            fu: DMatrix::zeros(n, m),
            lambda: DVector::zeros(n),
            lambda_next: DVector::zeros(n),
        }
    }

    /// `xs` are the (H + 1) x n states of the rollout of `controls`, `gx` the gradient
    /// with respect to each of them; the control gradient is written into `grad`.
    pub fn pull_back(&mut self, dynamics: &dyn Dynamics, xs: &[f64], controls: &[f64], gx: &[f64], grad: &mut [f64]) {
        let (n, m) = (dynamics.state_dim(), dynamics.control_dim());
        let h = controls.len() / m.max(1);
        // Rows of the caller's buffers are columns here: x_t is xs.column(t).
        let xs = DMatrixView::from_slice(&xs[..(h + 1) * n], n, h + 1);
        let gx = DMatrixView::from_slice(&gx[..(h + 1) * n], n, h + 1);
        let us = DMatrixView::from_slice(&controls[..h * m], m, h);
        let mut grad = DMatrixViewMut::from_slice(&mut grad[..h * m], m, h);
        self.lambda.copy_from(&gx.column(h));
        for t in (0..h).rev() {
            dynamics.adjoint_step(AdjointStep {
                x: xs.column(t),
                u: us.column(t),
                lambda: self.lambda.as_view(),
                lx: self.lambda_next.as_view_mut(),
                lu: grad.column_mut(t),
                fx: self.fx.as_view_mut(),
                fu: self.fu.as_view_mut(),
            });
            self.lambda_next += gx.column(t);
            std::mem::swap(&mut self.lambda, &mut self.lambda_next);
        }
    }
}
