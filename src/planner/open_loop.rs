//! The open-loop planner (paper Alg. 1): gradient ascent on a `ControlObjective`
//! from fixed initial controls, with acceptance (and so t*) always decided by the
//! Boolean run of the automaton, whatever the objective is.

use super::objective::{Acceptance, ControlObjective, Objective};
use super::optimizer::{project, Method, Optimizer, SplitMix64};
use crate::automaton::StateId;
use crate::semiring::{MaxMin, Semiring, SoftMaxPlus};

/// How the controls start.
#[derive(Clone, Debug, PartialEq)]
pub enum Init {
    /// All zero (the paper's start).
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
    /// Keep maximising the automaton's max-min robustness (the max-min weight at
    /// `ROBUSTNESS_CEILING`, which is that robustness minus the ceiling), keeping the
    /// most robust accepted plan, until the iterations run out.
    Robustness,
    /// Run every iteration and return the last plan (what MPC does each step).
    RunAll,
}

/// The margin at which the max-min weight reads the automaton's robustness: with m
/// above every predicate value a plan reaches, clip(mu - m) = mu - m on every literal,
/// so the weight is max over accepting runs of min over their literals of mu, minus m.
/// 1e6 is past any scene's distances and keeps 1e-10 of resolution in f64.
pub const ROBUSTNESS_CEILING: f64 = 1e6;

impl After {
    /// The name a scenario writes.
    pub fn as_str(self) -> &'static str {
        match self {
            After::Stop => "stop",
            After::Margin(_) => "margin",
            After::Effort(_) => "effort",
            After::Robustness => "robustness",
            After::RunAll => "run-all",
        }
    }
}

/// Settings of one open-loop solve.
#[derive(Clone, Debug)]
pub struct OpenLoopConfig {
    /// Steps H: the plan has H controls and H + 1 states.
    pub horizon: usize,
    /// Updates at most.
    pub iterations: usize,
    /// The gradient step's rule.
    pub method: Method,
    /// Its step size.
    pub learning_rate: f64,
    /// The starting controls.
    pub init: Init,
    /// What to do once a rollout is accepted.
    pub after: After,
    /// Control bounds, one entry per control component; empty for none.
    pub u_min: Vec<f64>,
    /// Upper control bounds, like `u_min`.
    pub u_max: Vec<f64>,
    /// When the gradient vanishes before any rollout is accepted (a plateau: for
    /// max-plus, typically every violation of the best run sits at the fixed x_0),
    /// take that step on the soft-max-plus weight at this temperature instead, which
    /// weighs every run. `None` keeps to the chosen semiring (the paper's setting).
    pub plateau_tau: Option<f64>,
    /// Stops the climb between updates when set (Ctrl-C in Python); the plan so far
    /// is returned and is not a result.
    pub cancel: super::Cancel,
}

impl OpenLoopConfig {
    /// The paper's Alg. 1 settings: Adam at gamma 0.05 from zero controls, stopping at
    /// t*, no control bounds, no plateau escape.
    pub fn paper(horizon: usize, iterations: usize) -> OpenLoopConfig {
        OpenLoopConfig {
            horizon,
            iterations,
            method: Method::Adam,
            learning_rate: 0.05,
            init: Init::Zero,
            after: After::Stop,
            u_min: Vec::new(),
            u_max: Vec::new(),
            plateau_tau: None,
            cancel: super::Cancel::never(),
        }
    }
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
    /// Weight of the returned plan (at the objective's own margin whatever `after` is).
    pub weight: f64,
    /// Whether the automaton accepts the returned plan's rollout.
    pub satisfied: bool,
    /// What was done after t*.
    pub after: After,
    /// Updates taken on the soft-max-plus weight to leave a plateau.
    pub plateau_steps: usize,
    /// How `after` ranks the returned plan among accepted ones, higher better: the
    /// weight at the margin (`Margin`), the robustness less `ROBUSTNESS_CEILING`
    /// (`Robustness`), minus the effort (`Effort`), the weight otherwise. `None` when
    /// no rollout was accepted.
    pub score: Option<f64>,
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
    let (spec, dynamics) = (objective.spec, objective.dynamics);
    let (semiring, margin) = (*objective.operator.semiring(), objective.operator.margin());
    let mut at_margin = match config.after {
        After::Margin(m) => Some(objective.with_semiring(semiring, m)),
        _ => None,
    };
    let mut robust = (config.after == After::Robustness).then(|| objective.with_semiring(MaxMin, ROBUSTNESS_CEILING));
    // The robustness climb starts from the states `q` can be in, not from its weights:
    // what is past is fixed, and max-min reads another semiring's numbers.
    let reachable: Vec<f64> = match robust {
        Some(_) => q.iter().map(|&v| if v == semiring.zero() { MaxMin.zero() } else { MaxMin.one() }).collect(),
        None => Vec::new(),
    };
    // Built on the first plateau only: most solves never meet one.
    let mut escape = config.plateau_tau.map(|tau| LazyEscape {
        spec,
        dynamics,
        base: objective.operator.clone(),
        tau,
        margin,
        q,
        built: None,
    });
    let n = dynamics.state_dim();
    // A tape for the verdicts pays off when every iteration asks; MPC's solves
    // (`RunAll`) ask once, at the end.
    let acceptance = (config.after != After::RunAll).then(|| Acceptance::new(spec, from, n));
    let accepts = |xs: &[f64]| match &acceptance {
        Some(a) => a.accepts(xs),
        None => Acceptance::once(spec, from, n, xs),
    };
    let mut main = objective.from_memory(q);
    let mut at_margin = at_margin.as_mut().map(|p| p.from_memory(q));
    let mut robust = robust.as_mut().map(|p| p.from_memory(&reachable));
    let post = match (&mut at_margin, &mut robust) {
        (Some(p), _) => Some(p as &mut dyn ControlObjective),
        (None, Some(p)) => Some(p as &mut dyn ControlObjective),
        (None, None) => None,
    };
    climb(
        Climb {
            objective: &mut main,
            post,
            escape: escape.as_mut().map(|e| e as &mut dyn ControlObjective),
            accepts: &accepts,
        },
        x0,
        config,
    )
}

/// The soft-max-plus objective of a plateau escape, made when first asked.
struct LazyEscape<'a, S: Semiring> {
    spec: &'a crate::automaton::CompiledSpec,
    dynamics: &'a dyn crate::dynamics::Dynamics,
    /// The objective's operator, to copy under soft-max-plus (not to build again).
    base: crate::operator::MatrixOperator<S>,
    tau: f64,
    margin: f64,
    q: &'a [f64],
    built: Option<Objective<'a, SoftMaxPlus>>,
}

impl<'a, S: Semiring> LazyEscape<'a, S> {
    fn get(&mut self) -> &mut Objective<'a, SoftMaxPlus> {
        let (spec, dynamics, base, tau, margin) = (self.spec, self.dynamics, &self.base, self.tau, self.margin);
        self.built.get_or_insert_with(|| {
            Objective::from_operator(spec, base.with_semiring(SoftMaxPlus { tau }, margin), dynamics)
        })
    }
}

impl<S: Semiring> ControlObjective for LazyEscape<'_, S> {
    fn dynamics(&self) -> &dyn crate::dynamics::Dynamics {
        self.dynamics
    }
    fn value_gradient(&mut self, x0: &[f64], controls: &[f64], grad: &mut [f64]) -> f64 {
        let q = self.q;
        self.get().weight_gradient(x0, q, controls, grad)
    }
    fn value(&mut self, x0: &[f64], controls: &[f64]) -> f64 {
        let q = self.q;
        self.get().weight(x0, q, controls)
    }
    fn last_rollout(&self) -> &[f64] {
        self.built.as_ref().map_or(&[], |b| b.last_rollout())
    }
}

/// What one gradient ascent climbs and how it judges its rollouts.
pub struct Climb<'c> {
    /// What is climbed until a rollout is accepted.
    pub objective: &'c mut dyn ControlObjective,
    /// Climbed instead once a rollout is accepted (`After::Margin`, `Robustness`).
    pub post: Option<&'c mut dyn ControlObjective>,
    /// Its gradient replaces a vanishing one before t* (`plateau_tau`).
    pub escape: Option<&'c mut dyn ControlObjective>,
    /// The automaton's verdict on a rollout (rows of n).
    pub accepts: &'c dyn Fn(&[f64]) -> bool,
}

/// Gradient ascent on any objective: the loop behind `open_loop` and the baselines.
/// `config.plateau_tau` is ignored here; an `escape` objective stands for it.
pub fn climb(c: Climb<'_>, x0: &[f64], config: &OpenLoopConfig) -> Plan {
    let Climb { objective, mut post, mut escape, accepts } = c;
    let m = objective.dynamics().control_dim();
    let len = config.horizon * m;
    let mut u = initial_controls(&config.init, config.horizon, m);
    if !config.u_min.is_empty() {
        project(&mut u, &config.u_min, &config.u_max);
    }
    let mut grad = vec![0.0; len];
    let mut optimizer = Optimizer::new(config.method, config.learning_rate, len);
    // Grown as it goes: a huge `iterations` is refused by the CLI, not by the allocator.
    let mut weights = Vec::with_capacity(config.iterations.saturating_add(1).min(1 << 16));
    let mut states = Vec::new();
    let mut t_star = None;
    let mut best: Option<(f64, Vec<f64>)> = None;
    let mut escapes = 0usize;
    let mut applied = 0;
    loop {
        if (config.after == After::RunAll && applied >= config.iterations) || config.cancel.is_cancelled() {
            break;
        }
        let in_post = t_star.is_some() && post.is_some();
        let w = match (&mut post, in_post) {
            (Some(p), true) => p.value_gradient(x0, &u, &mut grad),
            _ => objective.value_gradient(x0, &u, &mut grad),
        };
        if w.is_nan() {
            // A predicate has no value on this rollout: no weight, no gradient. The
            // plan ends here and its NaN weight says so (`CompiledSpec::undefined_value`).
            break;
        }
        // MPC runs every iteration and never asks; skipping the check saves a rollout.
        let accepted = config.after != After::RunAll && {
            // The rollout the gradient was taken on: the same controls, the same model.
            let xs = match (&post, in_post) {
                (Some(p), true) => p.last_rollout(),
                _ => objective.last_rollout(),
            };
            accepts(xs)
        };
        let w0 = if in_post { objective.value(x0, &u) } else { w };
        weights.push(w0);
        if accepted && t_star.is_none() {
            t_star = Some(applied);
        }
        if accepted {
            let score = match config.after {
                // The first accepted rollout was weighed by the main objective: score
                // it as the later ones will be.
                After::Margin(_) | After::Robustness if !in_post => post.as_mut().map_or(w, |p| p.value(x0, &u)),
                After::Margin(_) | After::Robustness => w,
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
        if let (Some(e), None) = (&mut escape, t_star) {
            if grad.iter().all(|&g| g == 0.0) {
                e.value_gradient(x0, &u, &mut grad);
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
        if config.after == After::RunAll && optimizer.at_rest(&grad) {
            // Every remaining update is the zero update at this same point (most MPC
            // solves: the shifted plan already scores 1~ with its gradient zero, as in
            // 2971 of ACC's 3000 steps). They count as applied and weigh the same.
            weights.resize(config.iterations, w0);
            applied = config.iterations;
            break;
        }
        optimizer.ascend(&mut u, &grad);
        if !config.u_min.is_empty() {
            project(&mut u, &config.u_min, &config.u_max);
        }
        applied += 1;
    }
    let score = best.as_ref().map(|(s, _)| *s);
    let controls = match (config.after, best) {
        (After::RunAll, _) | (_, None) => u,
        (_, Some((_, b))) => b,
    };
    let weight = objective.value(x0, &controls);
    states.extend_from_slice(objective.last_rollout());
    let satisfied = accepts(&states);
    Plan {
        controls,
        states,
        weights,
        t_star,
        iterations: applied,
        weight,
        satisfied,
        after: config.after,
        plateau_steps: escapes,
        score: if config.after == After::RunAll { None } else { score },
    }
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
    use crate::automaton::CompiledSpec;
    use crate::dynamics::Dynamics;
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
        check_control_gradient(&planar, SoftMaxPlus { tau: 0.1 }, &SingleIntegrator::planar(0.1), &[-1.0, -1.0], &u);
        check_control_gradient(&planar, MaxPlus, &SingleIntegrator::planar(0.1), &[-1.0, -1.0], &u);
        let uni = spec("state x, y, theta, v, omega\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\nspec s = F goal\n");
        check_control_gradient(&uni, SoftMaxPlus { tau: 0.1 }, &Unicycle { dt: 0.1 }, &[-1.0, -1.0, 0.6, 0.5, 0.0], &u);
        let acc = spec("state p, v, d, vr\npred ok = abs(v - 15) < 1\nspec s = F[0,30] ok\n");
        let ua: Vec<f64> = (0..40).map(|i| -1.0 + 0.1 * (i as f64).cos()).collect();
        check_control_gradient(
            &acc,
            SoftMaxPlus { tau: 0.1 },
            &crate::dynamics::CarFollowing { dt: 0.01 },
            &[0.0, 12.0, 40.0, 0.0],
            &ua,
        );
    }

    const REACH_GOAL: &str = "state x, y\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\nspec s = F goal\n";

    /// Adam at 0.05, unbounded, no plateau escape.
    fn adam(horizon: usize, iterations: usize, init: Init, after: After) -> OpenLoopConfig {
        OpenLoopConfig { init, after, ..OpenLoopConfig::paper(horizon, iterations) }
    }

    #[test]
    fn open_loop_reaches_a_goal_and_reports_t_star() {
        let s = spec(REACH_GOAL);
        let d = SingleIntegrator::planar(0.1);
        let mut obj = Objective::new(&s, MaxPlus, 0.0, &d).unwrap();
        let q = obj.operator.initial_weights();
        let config =
            OpenLoopConfig { u_min: vec![-2.0; 2], u_max: vec![2.0; 2], ..adam(20, 500, Init::Zero, After::Stop) };
        let plan = open_loop(&mut obj, &[-1.0, -1.0], &q, Some(StateId::from_index(0)), &config);
        assert!(
            plan.satisfied && plan.t_star == Some(plan.iterations) && plan.weight == 0.0,
            "{:?} {:?}",
            plan.t_star,
            plan.weight
        );
        assert!(plan.controls.iter().all(|u| (-2.0..=2.0).contains(u)));
    }

    #[test]
    fn a_solve_at_rest_returns_its_warm_start_after_all_its_updates() {
        // MPC's case: the warm start already scores 1~ with a zero gradient, so each
        // of the k updates is the zero update (and is skipped, not computed).
        let s = spec(REACH_GOAL);
        let d = SingleIntegrator::planar(0.1);
        let mut obj = Objective::new(&s, MaxPlus, 0.0, &d).unwrap();
        let q = obj.operator.initial_weights();
        let warm: Vec<f64> = (0..20).map(|i| 0.1 * (i as f64).sin()).collect();
        let config = adam(10, 30, Init::Warm(warm.clone()), After::RunAll);
        let plan = open_loop(&mut obj, &[1.0, 1.0], &q, Some(StateId::from_index(0)), &config);
        assert_eq!((plan.iterations, plan.weights.len()), (30, 30));
        assert!(plan.weights.iter().all(|&w| w == 0.0) && plan.satisfied);
        assert_eq!(plan.controls, warm);
        // Skipped, not computed: one gradient for the 30 updates.
        struct Flat {
            dynamics: SingleIntegrator,
            states: Vec<f64>,
            calls: usize,
        }
        impl ControlObjective for Flat {
            fn dynamics(&self) -> &dyn crate::dynamics::Dynamics {
                &self.dynamics
            }
            fn value_gradient(&mut self, _: &[f64], _: &[f64], grad: &mut [f64]) -> f64 {
                self.calls += 1;
                grad.fill(0.0);
                0.0
            }
            fn value(&mut self, _: &[f64], _: &[f64]) -> f64 {
                0.0
            }
            fn last_rollout(&self) -> &[f64] {
                &self.states
            }
        }
        let mut flat = Flat { dynamics: SingleIntegrator::planar(0.1), states: vec![0.0; 22], calls: 0 };
        let plan =
            climb(Climb { objective: &mut flat, post: None, escape: None, accepts: &|_| true }, &[0.0, 0.0], &config);
        assert_eq!((flat.calls, plan.iterations, plan.controls == warm), (1, 30, true));
        // From outside the goal the gradient is not zero: the solve moves.
        let moved = open_loop(&mut obj, &[0.0, 0.0], &q, Some(StateId::from_index(0)), &config);
        assert_eq!(moved.iterations, 30);
        assert_ne!(moved.controls, warm);
    }
}

#[cfg(test)]
mod robustness_tests {
    use super::*;
    use crate::automaton::CompileOptions;
    use crate::dynamics::SingleIntegrator;
    use crate::logic::CheckOptions;
    use crate::semiring::MaxPlus;

    /// Going on for robustness keeps an accepted plan and leaves it deeper inside GOAL
    /// and further from BLUE than the plan at t*, by the monitor's own measure.
    #[test]
    fn the_robustness_climb_keeps_acceptance_and_raises_rho() {
        let source = "state x, y\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\npred blue = dist((x, y), (0, 0)) <= 0.4\nspec s = F goal & G !blue\n";
        let program = crate::check_str(source, &CheckOptions::default()).unwrap();
        let spec = crate::automaton::compile_spec(&program, &program.specs[0], &CompileOptions::default()).unwrap();
        let d = SingleIntegrator::planar(0.1);
        let rho = |states: &[f64]| {
            let mu: Vec<Vec<f64>> =
                spec.predicates.iter().map(|p| states.chunks(2).map(|x| p.mu.eval(x)).collect()).collect();
            crate::monitor::robustness(&program.specs[0].nnf(), &mu, states.len() / 2)[0]
        };
        let plan = |after| {
            let mut obj = Objective::new(&spec, MaxPlus, 0.0, &d).unwrap();
            let q = obj.operator.initial_weights();
            let config = OpenLoopConfig { after, ..OpenLoopConfig::paper(20, 400) };
            open_loop(&mut obj, &[-1.0, 0.5], &q, Some(spec.automaton.initial()), &config)
        };
        let (stop, robust) = (plan(After::Stop), plan(After::Robustness));
        assert!(stop.satisfied && robust.satisfied);
        assert_eq!(robust.t_star, stop.t_star, "the climb starts where Alg. 1 stops");
        assert_eq!(robust.iterations, 400, "it runs until the iterations are spent");
        let (before, after) = (rho(&stop.states), rho(&robust.states));
        assert!(after > before + 0.05, "rho {before} at t*, {after} after the climb");
    }
}
