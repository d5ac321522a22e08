//! Planning with automaton objectives (semantics.md section 4): open loop (paper
//! Alg. 1) in this file, receding horizon (Alg. 2) in `mpc`.
//!
//! The objective is the operator's weight of the rollout x_0..x_H from a memoised
//! weight vector q; its gradient with respect to the controls is the runtime's
//! dw/dx_t pulled back through the dynamics (the discrete adjoint
//! lambda_t = dw/dx_t + f_x^T lambda_{t+1}, dw/du_t = f_u^T lambda_{t+1}), exact.
//! Acceptance (and so t*) is always decided by the Boolean run of the automaton.

pub mod environment;
pub mod mpc;
mod optimizer;

pub use optimizer::{project, Method, Optimizer, SplitMix64};

use crate::automaton::{CompiledSpec, StateId};
use crate::dynamics::Dynamics;
use crate::operator::{MatrixOperator, Workspace};
use crate::semiring::{Semiring, SoftMaxPlus};

/// How the controls start.
#[derive(Clone, Debug, PartialEq)]
pub enum Init {
    Zero,
    /// Independent normal, standard deviation 0.01, from the seed.
    Noise(u64),
    /// Given controls (H x m, row after row).
    Warm(Vec<f64>),
}

/// What to do once a rollout is accepted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum After {
    /// Stop at t* (the paper's Alg. 1 run to its first success).
    Stop,
    /// Keep optimising the weight at this margin, keeping the best accepted plan.
    Margin(f64),
    /// Keep optimising w - c * mean ||u_t||^2 (the paper's Problem 1 minimises
    /// ||u||), keeping the accepted plan of least effort.
    Effort(f64),
    /// Run every iteration and return the last plan (what MPC does each step).
    RunAll,
}

impl After {
    pub fn as_str(self) -> &'static str {
        match self {
            After::Stop => "stop",
            After::Margin(_) => "margin",
            After::Effort(_) => "effort",
            After::RunAll => "run-all",
        }
    }
}

/// Settings of one open-loop solve.
#[derive(Clone, Debug)]
pub struct OpenLoopConfig {
    pub horizon: usize,
    pub iterations: usize,
    pub method: Method,
    pub learning_rate: f64,
    pub init: Init,
    pub after: After,
    /// Control bounds, one entry per control component; empty for none.
    pub u_min: Vec<f64>,
    pub u_max: Vec<f64>,
    /// When the gradient vanishes before any rollout is accepted (a plateau: for
    /// max-plus, typically every violation of the best run sits at the fixed x_0),
    /// take that step on the soft-max-plus weight at this temperature instead, which
    /// weighs every run. `None` keeps to the chosen semiring (the paper's setting).
    pub plateau_tau: Option<f64>,
}

/// The result of an open-loop solve.
#[derive(Clone, Debug)]
pub struct Plan {
    /// H x m, row after row.
    pub controls: Vec<f64>,
    /// (H + 1) x n: x_0 .. x_H.
    pub states: Vec<f64>,
    /// The weight of each iteration's rollout, before its update.
    pub weights: Vec<f64>,
    /// Updates applied before the first accepted rollout.
    pub t_star: Option<usize>,
    /// Updates applied in all.
    pub iterations: usize,
    /// Weight of the returned plan (at margin 0 for `After::Margin`/`Effort`).
    pub weight: f64,
    pub satisfied: bool,
    /// What was done after t*.
    pub after: After,
    /// Updates taken on the soft-max-plus weight to leave a plateau.
    pub plateau_steps: usize,
}

/// The objective and its gradient for one spec, semiring and model, with all scratch.
pub struct Objective<'a, S: Semiring> {
    pub spec: &'a CompiledSpec,
    pub operator: MatrixOperator<S>,
    pub dynamics: &'a dyn Dynamics,
    ws: Workspace,
    xs: Vec<f64>,
    gx: Vec<f64>,
    fx: Vec<f64>,
    fu: Vec<f64>,
    lambda: Vec<f64>,
    lambda_next: Vec<f64>,
}

/// Why a problem cannot be set up.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlanError(pub String);

impl std::fmt::Display for PlanError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for PlanError {}

impl<'a, S: Semiring> Objective<'a, S> {
    pub fn new(spec: &'a CompiledSpec, semiring: S, margin: f64, dynamics: &'a dyn Dynamics) -> Result<Objective<'a, S>, PlanError> {
        if spec.state.len() != dynamics.state_dim() {
            return Err(PlanError(format!(
                "spec `{}` has {} state components ({}) but the {} model has {} ({})",
                spec.name,
                spec.state.len(),
                spec.state.join(", "),
                dynamics.name(),
                dynamics.state_dim(),
                dynamics.state_names().join(", ")
            )));
        }
        let n = dynamics.state_dim();
        let operator = MatrixOperator::new(spec, semiring, margin);
        let ws = operator.workspace();
        Ok(Objective {
            spec,
            operator,
            dynamics,
            ws,
            xs: Vec::new(),
            gx: Vec::new(),
            fx: vec![0.0; n * n],
            fu: vec![0.0; n * dynamics.control_dim()],
            lambda: vec![0.0; n],
            lambda_next: vec![0.0; n],
        })
    }

    /// Rolls `controls` out from `x0` into `states` ((H + 1) x n).
    pub fn rollout(&self, x0: &[f64], controls: &[f64], states: &mut Vec<f64>) {
        let (n, m) = (self.dynamics.state_dim(), self.dynamics.control_dim());
        let h = controls.len() / m.max(1);
        states.resize((h + 1) * n, 0.0);
        states[..n].copy_from_slice(x0);
        for t in 0..h {
            let (done, rest) = states.split_at_mut((t + 1) * n);
            self.dynamics.step(&done[t * n..], &controls[t * m..(t + 1) * m], &mut rest[..n]);
        }
    }

    /// The weight of the rollout from `x0` and `q`, and its gradient with respect to
    /// the controls, added into `grad` (zeroed first).
    pub fn weight_gradient(&mut self, x0: &[f64], q: &[f64], controls: &[f64], grad: &mut [f64]) -> f64 {
        let (n, m) = (self.dynamics.state_dim(), self.dynamics.control_dim());
        let h = controls.len() / m.max(1);
        let mut xs = std::mem::take(&mut self.xs);
        self.rollout(x0, controls, &mut xs);
        self.gx.resize(xs.len(), 0.0);
        self.gx.fill(0.0);
        let w = self.operator.weight_gradient(q, &xs, &mut self.ws, &mut self.gx);
        grad.fill(0.0);
        self.lambda.copy_from_slice(&self.gx[h * n..(h + 1) * n]);
        for t in (0..h).rev() {
            let (x, u) = (&xs[t * n..(t + 1) * n], &controls[t * m..(t + 1) * m]);
            self.dynamics.jacobians(x, u, &mut self.fx, &mut self.fu);
            for k in 0..m {
                grad[t * m + k] = (0..n).map(|i| self.fu[i * m + k] * self.lambda[i]).sum();
            }
            for j in 0..n {
                self.lambda_next[j] = self.gx[t * n + j] + (0..n).map(|i| self.fx[i * n + j] * self.lambda[i]).sum::<f64>();
            }
            std::mem::swap(&mut self.lambda, &mut self.lambda_next);
        }
        self.xs = xs;
        w
    }

    /// The states of the last rollout `weight_gradient` or `weight` made.
    pub fn last_rollout(&self) -> &[f64] {
        &self.xs
    }

    /// The weight alone.
    pub fn weight(&mut self, x0: &[f64], q: &[f64], controls: &[f64]) -> f64 {
        let mut xs = std::mem::take(&mut self.xs);
        self.rollout(x0, controls, &mut xs);
        let w = self.operator.weight(q, &xs, &mut self.ws);
        self.xs = xs;
        w
    }

    /// Whether the automaton, started in `from`, accepts the states (rows of n).
    pub fn accepts_from(&self, from: Option<StateId>, states: &[f64]) -> bool {
        let n = self.dynamics.state_dim();
        let a = &self.spec.automaton;
        let mut s = from;
        for x in states.chunks(n) {
            s = s.and_then(|q| a.step(q, &|i| self.spec.predicates[i].mu.eval(x) >= 0.0));
            if s.is_none() {
                return false;
            }
        }
        s.is_some_and(|q| a.is_accepting(q))
    }
}

/// The initial controls of a solve.
pub fn initial_controls(init: &Init, horizon: usize, m: usize) -> Vec<f64> {
    match init {
        Init::Zero => vec![0.0; horizon * m],
        Init::Noise(seed) => {
            let mut rng = SplitMix64::new(*seed);
            (0..horizon * m).map(|_| 0.01 * rng.normal()).collect()
        }
        Init::Warm(u) => {
            let mut u = u.clone();
            u.resize(horizon * m, 0.0);
            u
        }
    }
}

/// Paper Alg. 1: gradient ascent on the weight from `x0` and the memoised `q`
/// (with `from`, the automaton state `q` stands for, for acceptance).
pub fn open_loop<S: Semiring>(
    objective: &mut Objective<'_, S>,
    x0: &[f64],
    q: &[f64],
    from: Option<StateId>,
    config: &OpenLoopConfig,
) -> Plan {
    let m = objective.dynamics.control_dim();
    let len = config.horizon * m;
    let mut u = initial_controls(&config.init, config.horizon, m);
    if !config.u_min.is_empty() {
        project(&mut u, &config.u_min, &config.u_max);
    }
    let mut grad = vec![0.0; len];
    let mut optimizer = Optimizer::new(config.method, config.learning_rate, len);
    let mut weights = Vec::with_capacity(config.iterations + 1);
    let mut states = Vec::new();
    let mut t_star = None;
    let mut best: Option<(f64, Vec<f64>)> = None;
    let mut escape: Option<Objective<'_, SoftMaxPlus>> = None;
    let mut escapes = 0usize;
    let mut post: Option<Objective<'_, S>> = match config.after {
        After::Margin(margin) => Objective::new(objective.spec, *objective.operator.semiring(), margin, objective.dynamics).ok(),
        _ => None,
    };
    let mut applied = 0;
    loop {
        if config.after == After::RunAll && applied >= config.iterations {
            break;
        }
        let in_post = t_star.is_some();
        let w = match (&mut post, in_post) {
            (Some(p), true) => p.weight_gradient(x0, q, &u, &mut grad),
            _ => objective.weight_gradient(x0, q, &u, &mut grad),
        };
        // MPC runs every iteration and never asks; skipping the check saves a rollout.
        let accepted = config.after != After::RunAll && {
            // The rollout the gradient was taken on: the same controls, the same model.
            let xs = match (&post, in_post) {
                (Some(p), true) => p.last_rollout(),
                _ => objective.last_rollout(),
            };
            objective.accepts_from(from, xs)
        };
        let w0 = if in_post && post.is_some() { objective.weight(x0, q, &u) } else { w };
        weights.push(w0);
        if accepted && t_star.is_none() {
            t_star = Some(applied);
        }
        if accepted {
            let score = match config.after {
                After::Margin(_) => w,
                After::Effort(_) => -effort(&u, m),
                _ => w0,
            };
            if best.as_ref().is_none_or(|(b, _)| score >= *b) {
                best = Some((score, u.clone()));
            }
            if config.after == After::Stop {
                break;
            }
        }
        if applied >= config.iterations {
            break;
        }
        if let (Some(tau), None) = (config.plateau_tau, t_star) {
            if grad.iter().all(|&g| g == 0.0) {
                let e = escape.get_or_insert_with(|| {
                    Objective::new(objective.spec, SoftMaxPlus { tau }, objective.operator.margin(), objective.dynamics)
                        .expect("same spec and model as the objective")
                });
                e.weight_gradient(x0, q, &u, &mut grad);
                escapes += 1;
            }
        }
        if let After::Effort(c) = config.after {
            if t_star.is_some() {
                let scale = 2.0 * c / config.horizon.max(1) as f64;
                for (g, x) in grad.iter_mut().zip(&u) {
                    *g -= scale * x;
                }
            }
        }
        optimizer.ascend(&mut u, &grad);
        if !config.u_min.is_empty() {
            project(&mut u, &config.u_min, &config.u_max);
        }
        applied += 1;
    }
    let controls = match (config.after, best) {
        (After::RunAll, _) | (_, None) => u,
        (_, Some((_, b))) => b,
    };
    objective.rollout(x0, &controls, &mut states);
    let satisfied = from.is_some() && objective.accepts_from(from, &states);
    let weight = objective.weight(x0, q, &controls);
    Plan { controls, states, weights, t_star, iterations: applied, weight, satisfied, after: config.after, plateau_steps: escapes }
}

/// Mean squared control norm per step.
pub fn effort(u: &[f64], m: usize) -> f64 {
    let steps = (u.len() / m.max(1)).max(1);
    u.iter().map(|x| x * x).sum::<f64>() / steps as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::automaton::CompileOptions;
    use crate::dynamics::{SingleIntegrator, Unicycle};
    use crate::logic::CheckOptions;
    use crate::semiring::{MaxPlus, SoftMaxPlus};

    fn spec(src: &str) -> CompiledSpec {
        crate::compile_str(src, &CheckOptions::default(), &CompileOptions::default()).unwrap().remove(0)
    }

    fn check_control_gradient<S: Semiring>(spec: &CompiledSpec, s: S, d: &dyn Dynamics, x0: &[f64], u: &[f64]) {
        let mut obj = Objective::new(spec, s, 0.0, d).unwrap();
        let q = obj.operator.initial_weights();
        let mut g = vec![0.0; u.len()];
        let w = obj.weight_gradient(x0, &q, u, &mut g);
        assert!(w.is_finite());
        let h = 1e-6;
        let mut compared = 0;
        for i in 0..u.len() {
            let mut p = u.to_vec();
            p[i] += h;
            let wp = obj.weight(x0, &q, &p);
            p[i] -= 2.0 * h;
            let wm = obj.weight(x0, &q, &p);
            if ((wp - w) / h - (w - wm) / h).abs() > 1e-4 {
                continue; // a kink
            }
            let fd = (wp - wm) / (2.0 * h);
            assert!((fd - g[i]).abs() < 1e-5 * (1.0 + fd.abs()), "du[{i}]: {} vs {fd}", g[i]);
            compared += usize::from(fd != 0.0);
        }
        assert!(compared > 0, "some control has a slope");
    }

    #[test]
    fn control_gradient_equals_finite_differences_for_each_model() {
        let planar = spec("state x, y\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\npred blue = dist((x, y), (0, 0)) <= 0.4\nspec s = F goal & G !blue\n");
        let u: Vec<f64> = (0..20).map(|i| 0.3 + 0.05 * (i as f64).sin()).collect();
        check_control_gradient(&planar, SoftMaxPlus { tau: 0.1 }, &SingleIntegrator { dt: 0.1 }, &[-1.0, -1.0], &u);
        check_control_gradient(&planar, MaxPlus, &SingleIntegrator { dt: 0.1 }, &[-1.0, -1.0], &u);
        let uni = spec("state x, y, theta, v, omega\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\nspec s = F goal\n");
        check_control_gradient(&uni, SoftMaxPlus { tau: 0.1 }, &Unicycle { dt: 0.1 }, &[-1.0, -1.0, 0.6, 0.5, 0.0], &u);
        let acc = spec("state p, v, d, vr\npred ok = abs(v - 15) < 1\nspec s = F[0,30] ok\n");
        let ua: Vec<f64> = (0..40).map(|i| -1.0 + 0.1 * (i as f64).cos()).collect();
        check_control_gradient(&acc, SoftMaxPlus { tau: 0.1 }, &crate::dynamics::CarFollowing { dt: 0.01 }, &[0.0, 12.0, 40.0, 0.0], &ua);
    }

    #[test]
    fn open_loop_reaches_a_goal_and_reports_t_star() {
        let s = spec("state x, y\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\nspec s = F goal\n");
        let d = SingleIntegrator { dt: 0.1 };
        let mut obj = Objective::new(&s, MaxPlus, 0.0, &d).unwrap();
        let q = obj.operator.initial_weights();
        let config = OpenLoopConfig {
            horizon: 20,
            iterations: 500,
            method: Method::Adam,
            learning_rate: 0.05,
            init: Init::Zero,
            after: After::Stop,
            u_min: vec![-2.0; 2],
            u_max: vec![2.0; 2],
            plateau_tau: None,
        };
        let plan = open_loop(&mut obj, &[-1.0, -1.0], &q, Some(StateId(0)), &config);
        assert!(plan.satisfied && plan.t_star == Some(plan.iterations) && plan.weight == 0.0, "{:?} {:?}", plan.t_star, plan.weight);
        assert!(plan.controls.iter().all(|u| (-2.0..=2.0).contains(u)));
    }
}
