//! The MILP baseline: STL robustness maximised exactly by mixed-integer programming,
//! the big-M encoding of Raman et al. (2014) and Belta et al. (2019), for affine
//! dynamics and piecewise-linear predicates (`linear`), under control bounds.
//!
//! The encoding walks the robustness circuit. Because every node of the normal form
//! is monotone in its operands and the objective maximises the root, a min needs only
//! z <= a_i (no binary), and a max needs z <= a_i + M_i (1 - b_i) with one binary per
//! operand and sum b_i = 1 (z may not exceed the chosen operand). So the root is at
//! most rho of the trajectory, and equal to it at the optimum. Each M_i is the node's
//! own interval width, from interval arithmetic over the states reachable under the
//! bounds, and operands that can never be the max (or min) are dropped. States of an
//! executed history are constants, so a closed-loop solve folds the past into numbers.
//!
//! Models are built with good_lp. The default solver is microlp (pure Rust), solved
//! through its own interface to read nodes, simplex iterations, the bound and the
//! gap; `--features highs` adds HiGHS.

mod model;
mod solve;

use std::time::{Duration, Instant};

use good_lp::{Expression, ProblemVariables, Variable};

use super::linear::{piecewise, Approximations, Piecewise};
use super::robustness::{CircuitNode, RobustnessCircuit};
use super::stl_gradient::MAX_CIRCUIT_NODES;
use crate::automaton::CompiledSpec;
use crate::dynamics::Dynamics;
use crate::logic::Nnf;
use model::{encode_piecewise, Model, StateBox, Value};
use nalgebra::{DMatrix, DVector, DVectorView};
use solve::solve;

/// Which MILP solver runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MilpSolver {
    /// microlp: pure Rust, always built.
    MicroLp,
    /// HiGHS (C++), with `--features highs`.
    #[cfg(feature = "highs")]
    Highs,
}

impl MilpSolver {
    /// HiGHS when it is built in, else microlp.
    pub fn best_available() -> MilpSolver {
        #[cfg(feature = "highs")]
        return MilpSolver::Highs;
        #[cfg(not(feature = "highs"))]
        MilpSolver::MicroLp
    }

    /// The solver's name, as reports print it.
    pub fn name(self) -> &'static str {
        match self {
            MilpSolver::MicroLp => "microlp",
            #[cfg(feature = "highs")]
            MilpSolver::Highs => "highs",
        }
    }
}

/// Settings of one MILP solve.
#[derive(Clone, Debug)]
pub struct MilpConfig {
    /// Steps H of the plan.
    pub horizon: usize,
    /// Finite control bounds, one per control component (big-M needs them).
    pub u_min: Vec<f64>,
    /// Upper control bounds, finite.
    pub u_max: Vec<f64>,
    /// Wall-clock budget of the solver.
    pub time_limit: Option<Duration>,
    /// Relative gap at which the solver may stop (0: prove optimality).
    pub mip_gap: f64,
    /// Sides of the polygon that stands for a 2-D norm.
    pub polygon_sides: usize,
    /// Which solver runs.
    pub solver: MilpSolver,
}

/// Why there is no MILP plan: an opaque value with predicates (regex-automata's
/// style); `Display` says everything, `source()` gives the predicate's reason.
#[derive(Clone, Debug, PartialEq)]
pub struct MilpError {
    kind: MilpErrorKind,
}

#[derive(Clone, Debug, PartialEq)]
enum MilpErrorKind {
    /// The model (by name) is not affine.
    NotAffine(String),
    /// A predicate is not piecewise linear: its text and why.
    Predicate { text: String, why: super::linear::NotLinear },
    /// Control bounds missing or infinite.
    Bounds(String),
    /// The robustness circuit the encoding walks is over its limit.
    Circuit(super::robustness::CircuitTooLarge),
    /// The solver failed, or stopped before it found any feasible plan.
    Solver(String),
}

impl MilpError {
    fn new(kind: MilpErrorKind) -> MilpError {
        MilpError { kind }
    }

    pub(crate) fn solver(message: String) -> MilpError {
        MilpError::new(MilpErrorKind::Solver(message))
    }

    /// Whether the model is not affine (only affine models have an encoding).
    pub fn is_not_affine(&self) -> bool {
        matches!(self.kind, MilpErrorKind::NotAffine(_))
    }

    /// Whether a predicate has no piecewise-linear form.
    pub fn is_not_linear(&self) -> bool {
        matches!(self.kind, MilpErrorKind::Predicate { .. })
    }

    /// Whether the control bounds are missing or infinite (big-M needs them).
    pub fn is_unbounded(&self) -> bool {
        matches!(self.kind, MilpErrorKind::Bounds(_))
    }

    /// Whether the solver failed or found no feasible plan in its budget.
    pub fn is_solver(&self) -> bool {
        matches!(self.kind, MilpErrorKind::Solver(_))
    }
}

impl std::fmt::Display for MilpError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.kind {
            MilpErrorKind::NotAffine(m) => write!(f, "the {m} model is not affine, so it has no MILP encoding"),
            MilpErrorKind::Predicate { text, why } => write!(f, "predicate `{text}` has no MILP encoding: {why}"),
            MilpErrorKind::Circuit(e) => write!(f, "{e}"),
            MilpErrorKind::Bounds(s) | MilpErrorKind::Solver(s) => f.write_str(s),
        }
    }
}

impl std::error::Error for MilpError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            MilpErrorKind::Predicate { why, .. } => Some(why),
            MilpErrorKind::Circuit(e) => Some(e),
            _ => None,
        }
    }
}

/// A solved MILP and what the solver said about it.
#[derive(Clone, Debug)]
pub struct MilpPlan {
    /// H x m.
    pub controls: Vec<f64>,
    /// x_0..x_H by the model (not the solver's state variables).
    pub states: Vec<f64>,
    /// The encoding's rho(0) at the returned plan (polygons for disks).
    pub objective: f64,
    /// Best proven bound on it, and the relative gap, where the solver tells them.
    pub bound: Option<f64>,
    /// (bound - objective) / |objective|, where the solver tells it.
    pub gap: Option<f64>,
    /// Whether the solver proved the plan optimal.
    pub optimal: bool,
    /// Why the solver stopped.
    pub status: String,
    /// Branch-and-bound nodes, where the solver counts them.
    pub nodes: Option<u64>,
    /// Simplex iterations, where the solver counts them.
    pub simplex_iterations: Option<u64>,
    /// Time in the solver.
    pub solve_ms: f64,
    /// Time to build the model.
    pub build_ms: f64,
    /// Binary variables of the model.
    pub binaries: usize,
    /// Continuous variables.
    pub continuous: usize,
    /// Constraints.
    pub constraints: usize,
    /// How the predicates were made linear.
    pub approximations: Approximations,
}

/// Plans `config.horizon` controls from `x0`, after the executed `history` (states
/// before x_0, rows of n; empty open loop), maximising rho(0) of history + plan.
pub fn plan_milp(
    spec: &CompiledSpec,
    formula: &Nnf,
    dynamics: &dyn Dynamics,
    history: &[f64],
    x0: &[f64],
    config: &MilpConfig,
) -> Result<MilpPlan, MilpError> {
    let started = Instant::now();
    let (n, m, h) = (dynamics.state_dim(), dynamics.control_dim(), config.horizon);
    if !dynamics.is_affine() {
        return Err(MilpError::new(MilpErrorKind::NotAffine(dynamics.name().to_string())));
    }
    if config.u_min.len() != m
        || config.u_max.len() != m
        || config.u_min.iter().chain(&config.u_max).any(|b| !b.is_finite())
    {
        return Err(MilpError::new(MilpErrorKind::Bounds(format!(
            "the MILP needs finite bounds on all {m} controls (big-M comes from them)"
        ))));
    }
    let mut notes = Approximations::default();
    let pieces: Vec<Piecewise> = spec
        .predicates
        .iter()
        .map(|p| {
            piecewise(&p.mu, n, config.polygon_sides, &mut notes)
                .map_err(|why| MilpError::new(MilpErrorKind::Predicate { text: p.text.clone(), why }))
        })
        .collect::<Result<_, _>>()?;
    let past = history.len() / n.max(1);
    let steps = past + h + 1;
    let circuit = RobustnessCircuit::new(formula, pieces.len(), steps, MAX_CIRCUIT_NODES)
        .map_err(|e| MilpError::new(MilpErrorKind::Circuit(e)))?;
    // x_{t+1} = A x_t + B u_t + c, read off the affine model: its Jacobians anywhere,
    // and c = f(0, 0).
    let (mut a, mut b) = (DMatrix::<f64>::zeros(n, n), DMatrix::<f64>::zeros(n, m));
    let (x_zero, u_zero) = (DVector::<f64>::zeros(n), DVector::<f64>::zeros(m));
    dynamics.jacobians(DVectorView::from_slice(x0, n), u_zero.as_view(), a.as_view_mut(), b.as_view_mut());
    let mut c = DVector::<f64>::zeros(n);
    dynamics.step(x_zero.as_view(), u_zero.as_view(), c.as_view_mut());

    let mut model = Model { vars: ProblemVariables::new(), count: 0, constraints: Vec::new(), binaries: 0 };
    let mut u_index = Vec::with_capacity(h * m);
    let mut u_vars = Vec::with_capacity(h * m);
    for _ in 0..h {
        for k in 0..m {
            let (v, i) = model.continuous(config.u_min[k], config.u_max[k]);
            u_vars.push(v);
            u_index.push(i);
        }
    }
    let mut states: Vec<StateBox> = history
        .chunks(n)
        .chain(std::iter::once(x0))
        .map(|x| StateBox { vars: None, value: x.to_vec(), lo: x.to_vec(), hi: x.to_vec() })
        .collect();
    for t in 0..h {
        let prev = &states[past + t];
        let (mut lo, mut hi) = (c.as_slice().to_vec(), c.as_slice().to_vec());
        for i in 0..n {
            for j in 0..n {
                let (p, q) = (a[(i, j)] * prev.lo[j], a[(i, j)] * prev.hi[j]);
                lo[i] += p.min(q);
                hi[i] += p.max(q);
            }
            for k in 0..m {
                let (p, q) = (b[(i, k)] * config.u_min[k], b[(i, k)] * config.u_max[k]);
                lo[i] += p.min(q);
                hi[i] += p.max(q);
            }
        }
        let vars: Vec<Variable> = (0..n).map(|i| model.continuous(lo[i], hi[i]).0).collect();
        for i in 0..n {
            let mut e = Expression::from(vars[i]) - c[i];
            for j in 0..n {
                let coef = a[(i, j)];
                if coef != 0.0 {
                    match &prev.vars {
                        Some(pv) => e -= coef * pv[j],
                        None => e -= coef * prev.value[j],
                    }
                }
            }
            for k in 0..m {
                let coef = b[(i, k)];
                if coef != 0.0 {
                    e -= coef * u_vars[t * m + k];
                }
            }
            model.constraints.push(e.eq(0.0));
        }
        states.push(StateBox { vars: Some(vars), value: vec![0.0; n], lo, hi });
    }

    // A max whose only user is a max merges into it (likewise min): a suffix chain
    // max(r_t, max(r_t+1, ...)) becomes one max of n operands, n binaries instead of 2n.
    let kind = |i: usize| match circuit.node(i) {
        CircuitNode::Max(_) => Some(true),
        CircuitNode::Min(_) => Some(false),
        _ => None,
    };
    let mut users = vec![0u32; circuit.len()];
    let mut same_kind_user = vec![false; circuit.len()];
    for i in 0..circuit.len() {
        if let CircuitNode::Max(ops) | CircuitNode::Min(ops) = circuit.node(i) {
            for &o in ops {
                users[o as usize] += 1;
                same_kind_user[o as usize] = kind(o as usize) == kind(i);
            }
        }
    }
    let merged = |i: usize| users[i] == 1 && same_kind_user[i];
    let mut values: Vec<Option<Value>> = vec![None; circuit.len()];
    let mut pending: Vec<Vec<Value>> = vec![Vec::new(); circuit.len()];
    for i in 0..circuit.len() {
        let v = match circuit.node(i) {
            CircuitNode::Const(c) => Value::constant(c),
            CircuitNode::Leaf { pred, t, positive } => {
                let p = if positive { pieces[pred].clone() } else { pieces[pred].negate() };
                encode_piecewise(&mut model, &p, &states[t])
            }
            CircuitNode::Max(ops) | CircuitNode::Min(ops) => {
                let mut operands = Vec::with_capacity(ops.len());
                for &o in ops {
                    let o = o as usize;
                    if merged(o) {
                        operands.append(&mut pending[o]);
                    } else {
                        operands.push(values[o].clone().expect("operands come first"));
                    }
                }
                if merged(i) {
                    pending[i] = operands;
                    continue;
                }
                model.extremum(kind(i) == Some(true), operands)
            }
        };
        values[i] = Some(v);
    }
    let root = values[circuit.root()].take().expect("the root was encoded");
    if !root.lo.is_finite() && root.is_constant() {
        // rho is +-inf whatever the controls do: any plan is optimal.
        let controls = vec![0.0; h * m];
        let mut xs = Vec::new();
        crate::dynamics::rollout(dynamics, x0, &controls, &mut xs);
        return Ok(trivial(controls, xs, root.lo, notes, started));
    }
    // Maximise a variable r <= root: solvers drop an objective's constant term.
    let (r, _) = model.continuous(root.lo, root.hi);
    model.constraints.push((Expression::from(r) - root.expr).leq(0.0));
    let build_ms = started.elapsed().as_secs_f64() * 1e3;
    let (binaries, continuous, constraints) = (model.binaries, model.count - model.binaries, model.constraints.len());
    let solved = solve(model, Expression::from(r), &u_index, config)?;
    let mut xs = Vec::new();
    crate::dynamics::rollout(dynamics, x0, &solved.controls, &mut xs);
    Ok(MilpPlan {
        controls: solved.controls,
        states: xs,
        objective: solved.objective,
        bound: solved.bound,
        gap: solved.gap,
        optimal: solved.optimal,
        status: solved.status,
        nodes: solved.nodes,
        simplex_iterations: solved.iterations,
        solve_ms: solved.ms,
        build_ms,
        binaries,
        continuous,
        constraints,
        approximations: notes,
    })
}

fn trivial(controls: Vec<f64>, states: Vec<f64>, rho: f64, notes: Approximations, started: Instant) -> MilpPlan {
    MilpPlan {
        controls,
        states,
        objective: rho,
        bound: Some(rho),
        gap: Some(0.0),
        optimal: true,
        status: "trivial: rho does not depend on the controls".into(),
        nodes: Some(0),
        simplex_iterations: Some(0),
        solve_ms: 0.0,
        build_ms: started.elapsed().as_secs_f64() * 1e3,
        binaries: 0,
        continuous: 0,
        constraints: 0,
        approximations: notes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::tests::setup;
    use crate::dynamics::{SingleIntegrator, Unicycle};

    fn config(h: usize) -> MilpConfig {
        MilpConfig {
            horizon: h,
            u_min: vec![-2.0; 2],
            u_max: vec![2.0; 2],
            time_limit: Some(Duration::from_secs(60)),
            mip_gap: 0.0,
            polygon_sides: 16,
            solver: MilpSolver::MicroLp,
        }
    }

    fn rho(spec: &CompiledSpec, nnf: &Nnf, xs: &[f64], n: usize) -> f64 {
        let mu: Vec<Vec<f64>> = spec.predicates.iter().map(|p| xs.chunks(n).map(|x| p.mu.eval(x)).collect()).collect();
        crate::monitor::robustness(nnf, &mu, xs.len() / n)[0]
    }

    #[test]
    fn the_optimum_is_the_monitors_robustness_of_its_own_trajectory() {
        let (spec, nnf) = setup(
            "state x, y\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\npred left = x in [-1.2, -0.6]\nspec s = F goal & G x > -1.5 & (left U goal)\n",
        );
        let d = SingleIntegrator::planar(0.1);
        let plan = plan_milp(&spec, &nnf, &d, &[], &[-1.0, -1.0], &config(12)).unwrap();
        assert!(plan.optimal, "{}", plan.status);
        let r = rho(&spec, &nnf, &plan.states, 2);
        assert!((plan.objective - r).abs() < 1e-6, "MILP {} vs monitor {r}", plan.objective);
        assert!(plan.binaries > 0 && plan.controls.iter().all(|u| u.abs() <= 2.0 + 1e-9));
    }

    #[cfg(feature = "highs")]
    #[test]
    fn highs_reaches_the_same_optimum_as_microlp() {
        let (spec, nnf) = setup("state x, y\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\npred blue = dist((x, y), (0, 0)) <= 0.4\nspec s = F goal & G !blue\n");
        let d = SingleIntegrator::planar(0.1);
        let micro = plan_milp(&spec, &nnf, &d, &[], &[-1.0, -1.0], &config(12)).unwrap();
        let highs =
            plan_milp(&spec, &nnf, &d, &[], &[-1.0, -1.0], &MilpConfig { solver: MilpSolver::Highs, ..config(12) })
                .unwrap();
        assert!(micro.optimal && highs.optimal, "{} / {}", micro.status, highs.status);
        assert!((micro.objective - highs.objective).abs() < 1e-6, "{} vs {}", micro.objective, highs.objective);
    }

    #[test]
    fn a_disk_becomes_a_polygon_whose_robustness_is_conservative() {
        let (spec, nnf) = setup(
            "state x, y\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\npred blue = dist((x, y), (0, 0)) <= 0.4\nspec s = F goal & G !blue\n",
        );
        let d = SingleIntegrator::planar(0.1);
        let plan = plan_milp(&spec, &nnf, &d, &[], &[-1.0, -1.0], &config(15)).unwrap();
        assert_eq!(plan.approximations.polygons, 1);
        let r = rho(&spec, &nnf, &plan.states, 2);
        assert!(plan.objective > 0.0 && plan.objective <= r + 1e-6, "MILP {} vs monitor {r}", plan.objective);
    }

    #[test]
    fn history_is_constant_and_what_cannot_be_encoded_is_refused() {
        let (spec, nnf) = setup("state x, y\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\nspec s = F goal\n");
        let d = SingleIntegrator::planar(0.1);
        // The goal was already visited: any plan keeps rho at that visit's margin.
        let history = [1.0, 1.0, 0.5, 0.5];
        let plan = plan_milp(&spec, &nnf, &d, &history, &[0.0, 0.0], &config(5)).unwrap();
        assert!((plan.objective - 0.2).abs() < 1e-9, "{}", plan.objective);
        let uni = Unicycle { dt: 0.1 };
        let (s5, n5) = setup("state x, y, theta, v, omega\nspec s = F x > 1\n");
        let not_affine = plan_milp(&s5, &n5, &uni, &[], &[0.0; 5], &config(5)).unwrap_err();
        assert!(not_affine.is_not_affine(), "{not_affine}");
        assert_eq!(not_affine.to_string(), "the unicycle model is not affine, so it has no MILP encoding");
        let (sq, nq) = setup("state x, y\nspec s = F x * y > 1\n");
        assert!(plan_milp(&sq, &nq, &d, &[], &[0.0; 2], &config(5)).unwrap_err().is_not_linear());
        let mut unbounded = config(5);
        unbounded.u_max = vec![f64::INFINITY; 2];
        assert!(plan_milp(&spec, &nnf, &d, &[], &[0.0; 2], &unbounded).unwrap_err().is_unbounded());
    }
}
