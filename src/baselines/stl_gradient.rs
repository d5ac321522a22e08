//! The STL-gradient baseline (STLCG's approach): maximise the spec's robustness at
//! t = 0, read as STL, by the same optimiser over the same rollout as the automaton
//! planner. The gradient is exact reverse mode through the robustness circuit, the
//! predicates' tape and the dynamics' adjoint.
//!
//! Closed loop, robustness needs the whole executed history: `StlReplanner` keeps it
//! and recomputes rho over history + prediction at every step, so a step costs time
//! linear in the history (the paper calls this infeasible; it is what one can do).

use crate::automaton::CompiledSpec;
use crate::dynamics::Dynamics;
use crate::dynamics::{rollout, Adjoint};
use crate::logic::{BatchAdjoint, Nnf, Tape};
use crate::planner::mpc::Replanner;
use crate::planner::{check_state, climb, Climb, ControlObjective, OpenLoopConfig, Plan, PlanError};

use super::robustness::{CircuitScratch, RobustnessCircuit, Smoothing};

/// A circuit of more nodes than this is refused (about 100 MB of scratch).
pub const MAX_CIRCUIT_NODES: usize = 4_000_000;

/// rho(0) of the executed history followed by the rollout, as a control objective.
pub struct StlObjective<'a> {
    formula: Nnf,
    tape: Tape,
    preds: usize,
    dynamics: &'a dyn Dynamics,
    /// How max and min are taken.
    pub smoothing: Smoothing,
    /// Predicate values of the states before the rollout's x_0, a row per predicate
    /// (empty open loop): fixed, so computed once when each state is pushed.
    history_mu: Vec<Vec<f64>>,
    past: usize,
    circuit: RobustnessCircuit,
    horizon: usize,
    rollout: Vec<f64>,
    slots: Vec<f64>,
    outputs: Vec<f64>,
    mu: Vec<f64>,
    d_mu: Vec<f64>,
    tape_adjoint: BatchAdjoint,
    gx: Vec<f64>,
    scratch: CircuitScratch,
    adjoint: Adjoint,
}

impl<'a> StlObjective<'a> {
    /// The objective over rollouts of `horizon` controls; `formula` is the spec's
    /// normal form (`logic::Spec::nnf`), its predicates those of `spec`.
    pub fn new(
        spec: &CompiledSpec,
        formula: Nnf,
        dynamics: &'a dyn Dynamics,
        smoothing: Smoothing,
        horizon: usize,
    ) -> Result<StlObjective<'a>, PlanError> {
        check_state(spec, dynamics)?;
        let tape = spec.tape();
        let circuit = RobustnessCircuit::new(&formula, spec.predicates.len(), horizon + 1, MAX_CIRCUIT_NODES)
            .map_err(PlanError::objective)?;
        Ok(StlObjective {
            formula,
            tape,
            preds: spec.predicates.len(),
            dynamics,
            smoothing,
            history_mu: vec![Vec::new(); spec.predicates.len()],
            past: 0,
            circuit,
            horizon,
            rollout: Vec::new(),
            slots: Vec::new(),
            outputs: Vec::new(),
            mu: Vec::new(),
            d_mu: Vec::new(),
            tape_adjoint: BatchAdjoint::default(),
            gx: Vec::new(),
            scratch: CircuitScratch::default(),
            adjoint: Adjoint::new(dynamics),
        })
    }

    /// The robustness circuit in use (its size is the cost of one evaluation).
    pub fn circuit(&self) -> &RobustnessCircuit {
        &self.circuit
    }

    /// Appends an executed state; the next rollouts are judged after it.
    pub fn push_history(&mut self, x: &[f64]) -> Result<(), PlanError> {
        self.slots.resize(self.tape.slots(), 0.0);
        self.outputs.resize(self.preds, 0.0);
        self.tape.eval(x, &mut self.slots, &mut self.outputs);
        for (row, &m) in self.history_mu.iter_mut().zip(&self.outputs) {
            row.push(m);
        }
        self.past += 1;
        let steps = self.past + self.horizon + 1;
        self.circuit = RobustnessCircuit::new(&self.formula, self.preds, steps, MAX_CIRCUIT_NODES)
            .map_err(PlanError::objective)?;
        Ok(())
    }

    /// rho(0) of history + rollout, and (if `grad`) its control gradient. The controls
    /// must be `horizon` steps long, the length the circuit was built for.
    #[track_caller]
    fn evaluate(&mut self, x0: &[f64], controls: &[f64], grad: Option<&mut [f64]>) -> f64 {
        let n = self.dynamics.state_dim();
        let h = controls.len() / self.dynamics.control_dim().max(1);
        assert_eq!(h, self.horizon, "StlObjective: built for {} controls a rollout, given {h}", self.horizon);
        let mut xs = std::mem::take(&mut self.rollout);
        rollout(self.dynamics, x0, controls, &mut xs);
        // Only the rollout's predicates are computed; the history's are kept.
        let (m, past) = (xs.len() / n, self.past);
        let steps = past + m;
        self.slots.resize(self.tape.slots() * m, 0.0);
        self.tape.eval_batch(&xs, m, &mut self.slots);
        self.mu.resize(self.preds * steps, 0.0);
        for k in 0..self.preds {
            let row = &mut self.mu[k * steps..(k + 1) * steps];
            row[..past].copy_from_slice(&self.history_mu[k]);
            row[past..].copy_from_slice(self.tape.output_row(&self.slots, m, k));
        }
        let rho = match grad {
            None => self.circuit.eval(self.smoothing, &self.mu, &mut self.scratch),
            Some(grad) => {
                self.d_mu.clear();
                self.d_mu.resize(self.mu.len(), 0.0);
                let rho = self.circuit.eval_gradient(self.smoothing, &self.mu, &mut self.scratch, &mut self.d_mu);
                self.tape_adjoint.prepare(&self.tape, m);
                for k in 0..self.preds {
                    let o = self.tape.output_slot(k);
                    let seeds = &self.d_mu[k * steps + past..(k + 1) * steps];
                    for (a, &d) in self.tape_adjoint.row_mut(o).iter_mut().zip(seeds) {
                        *a += d;
                    }
                }
                self.gx.clear();
                self.gx.resize(xs.len(), 0.0);
                self.tape.backward_batch(&self.slots, m, &mut self.tape_adjoint, &mut self.gx);
                self.adjoint.pull_back(self.dynamics, &xs, controls, &self.gx, grad);
                rho
            }
        };
        self.rollout = xs;
        rho
    }
}

impl ControlObjective for StlObjective<'_> {
    fn dynamics(&self) -> &dyn Dynamics {
        self.dynamics
    }
    fn value_gradient(&mut self, x0: &[f64], controls: &[f64], grad: &mut [f64]) -> f64 {
        self.evaluate(x0, controls, Some(grad))
    }
    fn value(&mut self, x0: &[f64], controls: &[f64]) -> f64 {
        self.evaluate(x0, controls, None)
    }
    fn last_rollout(&self) -> &[f64] {
        &self.rollout
    }
}

/// Open-loop gradient ascent on rho(0); t* is still the automaton's first acceptance
/// of a rollout (`accepts`), so both planners are judged alike.
pub fn stl_open_loop(
    objective: &mut StlObjective<'_>,
    x0: &[f64],
    accepts: &dyn Fn(&[f64]) -> bool,
    config: &OpenLoopConfig,
) -> Plan {
    climb(Climb { objective, post: None, escape: None, accepts }, x0, config)
}

/// The STL closed loop: each solve climbs rho(0) of the whole history + prediction.
pub struct StlReplanner<'o, 'a> {
    /// The objective each solve climbs.
    pub objective: &'o mut StlObjective<'a>,
}

impl Replanner for StlReplanner<'_, '_> {
    fn dynamics(&self) -> &dyn Dynamics {
        self.objective.dynamics
    }
    fn solve(&mut self, x: &[f64], solve: &OpenLoopConfig) -> Plan {
        let never = |_: &[f64]| false;
        climb(Climb { objective: self.objective, post: None, escape: None, accepts: &never }, x, solve)
    }
    fn observe(&mut self, x: &[f64]) -> Result<(), PlanError> {
        self.objective.push_history(x)
    }
}

/// Builds the objective for a closed loop of `steps` control steps, checking up front
/// that the circuit of the longest trace (all steps and a full prediction) fits, so
/// that the loop does not stop half-way on the node limit.
pub fn closed_loop_objective<'a>(
    spec: &CompiledSpec,
    formula: Nnf,
    dynamics: &'a dyn Dynamics,
    smoothing: Smoothing,
    horizon: usize,
    steps: usize,
) -> Result<StlObjective<'a>, PlanError> {
    RobustnessCircuit::new(&formula, spec.predicates.len(), steps + horizon + 2, MAX_CIRCUIT_NODES)
        .map_err(PlanError::objective)?;
    StlObjective::new(spec, formula, dynamics, smoothing, horizon)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::tests::setup;
    use crate::dynamics::{SingleIntegrator, Unicycle};

    fn check_gradient(src: &str, d: &dyn Dynamics, x0: &[f64], u: &[f64], smoothing: Smoothing, history: &[f64]) {
        let (spec, nnf) = setup(src);
        let h = u.len() / d.control_dim();
        let mut obj = StlObjective::new(&spec, nnf, d, smoothing, h).unwrap();
        for x in history.chunks(d.state_dim()) {
            obj.push_history(x).unwrap();
        }
        let mut g = vec![0.0; u.len()];
        let rho = obj.value_gradient(x0, u, &mut g);
        assert!(rho.is_finite());
        assert_eq!(rho, obj.value(x0, u));
        let eps = 1e-6;
        let mut compared = 0;
        for i in 0..u.len() {
            let mut p = u.to_vec();
            p[i] += eps;
            let up = obj.value(x0, &p);
            p[i] -= 2.0 * eps;
            let down = obj.value(x0, &p);
            if ((up - rho) - (rho - down)).abs() > 1e-4 * eps {
                continue; // a kink of the exact max/min
            }
            let fd = (up - down) / (2.0 * eps);
            assert!((fd - g[i]).abs() < 1e-5 * (1.0 + fd.abs()), "du[{i}]: {} vs {fd}", g[i]);
            compared += usize::from(fd != 0.0);
        }
        assert!(compared > 0, "some control has a slope");
    }

    const PLANAR: &str = "state x, y\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\npred blue = dist((x, y), (0, 0)) <= 0.4\nspec s = F goal & G !blue & F G![0,3] x > 0.1\n";

    #[test]
    fn control_gradient_equals_finite_differences() {
        let u: Vec<f64> = (0..30).map(|i| 0.4 + 0.3 * (i as f64 * 0.7).sin()).collect();
        let si = SingleIntegrator::planar(0.1);
        check_gradient(PLANAR, &si, &[-1.0, -1.0], &u, Smoothing::Exact, &[]);
        check_gradient(PLANAR, &si, &[-1.0, -1.0], &u, Smoothing::LogSumExp(0.05), &[]);
        check_gradient(PLANAR, &si, &[-0.5, -0.9], &u, Smoothing::LogSumExp(0.05), &[-1.0, -1.0, -0.8, -0.95]);
        let uni =
            "state x, y, theta, v, omega\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\nspec s = F goal & G v < 2\n";
        check_gradient(uni, &Unicycle { dt: 0.1 }, &[-1.0, -1.0, 0.6, 0.5, 0.0], &u, Smoothing::LogSumExp(0.1), &[]);
    }

    #[test]
    fn climbing_robustness_reaches_a_goal() {
        let (spec, nnf) = setup("state x, y\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\nspec s = F goal\n");
        let d = SingleIntegrator::planar(0.1);
        // At zero controls every sample ties, the exact subgradient picks x_0 (fixed),
        // and nothing moves: the stall seen outside the project. Smoothing spreads it.
        let mut exact = StlObjective::new(&spec, nnf.clone(), &d, Smoothing::Exact, 20).unwrap();
        let mut g = vec![1.0; 40];
        exact.value_gradient(&[-1.0, -1.0], &[0.0; 40], &mut g);
        assert!(g.iter().all(|&x| x == 0.0));
        let mut obj = StlObjective::new(&spec, nnf, &d, Smoothing::LogSumExp(0.05), 20).unwrap();
        let accepts = |xs: &[f64]| crate::planner::Acceptance::once(&spec, Some(spec.automaton.initial()), 2, xs);
        let config = OpenLoopConfig {
            horizon: 20,
            iterations: 500,
            method: crate::planner::Method::Adam,
            learning_rate: 0.05,
            init: crate::planner::Init::Zero,
            after: crate::planner::After::Stop,
            u_min: vec![-2.0; 2],
            u_max: vec![2.0; 2],
            plateau_tau: None,
            cancel: crate::planner::Cancel::never(),
        };
        let plan = stl_open_loop(&mut obj, &[-1.0, -1.0], &accepts, &config);
        assert!(plan.satisfied && plan.t_star.is_some(), "{:?}", plan.t_star);
    }
}
