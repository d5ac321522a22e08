//! A portfolio of open-loop solves (issue 19): the configured start, guided starts
//! along accepting paths (`guided`) and seeded noise starts, climbed in parallel on a
//! rayon pool. With `after = stop` the result is the accepted plan of the earliest
//! start in the list, and starts after an accepted one are not begun. When `after`
//! goes on past acceptance for a quality (robustness, a margin, less effort), every
//! start runs and the accepted plan that quality ranks best wins: the earliest
//! accepted one can sit a millimetre from a wall where a later start, routed through
//! the wider gap, keeps 0.2 (maze_6001). When none is accepted, the plan of greatest
//! weight wins. Ties go to the earliest start, so the result is the same for any
//! thread count; a wall-clock budget stops starting new ones (the only thing that
//! depends on timing).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use rayon::prelude::*;

use super::guided::{guide_paths, guided_start, Path};
use super::objective::{check_state, Objective};
use super::open_loop::{open_loop, After, Init, OpenLoopConfig, Plan};
use crate::automaton::CompiledSpec;
use crate::dynamics::Dynamics;
use crate::operator::MatrixOperator;
use crate::semiring::Semiring;

/// Guided starts tried at most (accepting paths, shortest first).
const GUIDED: usize = 4;

/// Settings of a portfolio.
#[derive(Clone, Debug, PartialEq)]
pub struct PortfolioConfig {
    /// Starts in all; 1 is the paper's Alg. 1 exactly (the configured start alone).
    pub starts: usize,
    /// Worker threads; 0 for one per core.
    pub threads: usize,
    /// No start begins after this much wall-clock time.
    pub budget: Option<Duration>,
    /// Seeds of the noise starts: seed, seed + 1, ...
    pub seed: u64,
}

impl Default for PortfolioConfig {
    fn default() -> Self {
        PortfolioConfig { starts: 8, threads: 0, budget: Some(Duration::from_secs(10)), seed: 1 }
    }
}

/// Where a start's controls came from.
#[derive(Clone, Debug, PartialEq)]
pub enum StartKind {
    /// The open-loop configuration's own `init`.
    Configured,
    /// Along the k-th accepting path (0 the shortest).
    Guided(usize),
    /// Normal noise, standard deviation 0.01, from this seed.
    Noise(u64),
}

impl StartKind {
    /// How reports name the start (`configured`, `guided 2`, `noise 7`).
    pub fn label(&self) -> String {
        match self {
            StartKind::Configured => "configured".into(),
            StartKind::Guided(k) => format!("guided {k}"),
            StartKind::Noise(seed) => format!("noise {seed}"),
        }
    }
}

/// The outcome of a portfolio.
#[derive(Clone, Debug)]
pub struct PortfolioPlan {
    /// The best plan the starts gave.
    pub plan: Plan,
    /// The start whose plan this is.
    pub winner: StartKind,
    /// Starts climbed (the others were not begun, or their start could not be built).
    pub ran: usize,
    /// Starts in the list.
    pub starts: usize,
    /// Each start, and what it gave if it ran.
    pub outcomes: Vec<(StartKind, Option<Tried>)>,
}

/// What a start that ran gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tried {
    /// Updates before its first accepted rollout, if one was.
    pub t_star: Option<usize>,
    /// The weight of its plan.
    pub weight: f64,
    /// How `after` ranked its plan (`Plan::score`).
    pub score: Option<f64>,
}

/// The list of starts: the configured one first, then guided (each with its path,
/// its controls built by the worker that climbs it), then noise.
fn starts(spec: &CompiledSpec, x0: &[f64], portfolio: &PortfolioConfig) -> Vec<(StartKind, Option<Path>)> {
    let mut list = vec![(StartKind::Configured, None)];
    if portfolio.starts > 1 {
        let paths = guide_paths(spec, x0, GUIDED.min(portfolio.starts - 1));
        list.extend(paths.into_iter().enumerate().map(|(k, p)| (StartKind::Guided(k), Some(p))));
    }
    let mut seed = portfolio.seed;
    while list.len() < portfolio.starts {
        list.push((StartKind::Noise(seed), None));
        seed += 1;
    }
    list.truncate(portfolio.starts.max(1));
    list
}

/// Runs the portfolio of `semiring`'s objective from `x0` at the automaton's initial
/// state.
pub fn portfolio<S: Semiring + Send + Sync>(
    spec: &CompiledSpec,
    semiring: S,
    margin: f64,
    dynamics: &dyn Dynamics,
    x0: &[f64],
    config: &OpenLoopConfig,
    portfolio: &PortfolioConfig,
) -> Result<PortfolioPlan, super::PlanError> {
    let operator = Objective::new(spec, semiring, margin, dynamics)?.operator;
    portfolio_with(spec, &operator, dynamics, x0, config, portfolio)
}

/// `portfolio` on an operator already built for `spec`: each worker climbs a copy
/// of it (a long task's operator takes a second to build, a copy milliseconds).
pub fn portfolio_with<S: Semiring + Send + Sync>(
    spec: &CompiledSpec,
    operator: &MatrixOperator<S>,
    dynamics: &dyn Dynamics,
    x0: &[f64],
    config: &OpenLoopConfig,
    portfolio: &PortfolioConfig,
) -> Result<PortfolioPlan, super::PlanError> {
    // Checked once here, so the workers' objectives cannot fail.
    check_state(spec, dynamics)?;
    let started = Instant::now();
    let list = starts(spec, x0, portfolio);
    // Whether accepted plans are ranked by what `after` climbs, so every start runs.
    let by_score = matches!(config.after, After::Margin(_) | After::Robustness | After::Effort(_));
    let first_accepted = AtomicUsize::new(usize::MAX);
    let solve = |(i, (kind, path)): (usize, &(StartKind, Option<Path>))| -> Option<Plan> {
        let late = portfolio.budget.is_some_and(|b| i > 0 && started.elapsed() > b);
        // The first start always runs (its climb stops at once when cancelled).
        let cancelled = i > 0 && config.cancel.is_cancelled();
        if (!by_score && i > first_accepted.load(Ordering::Acquire)) || late || cancelled {
            return None;
        }
        let init = match (kind, path) {
            (StartKind::Configured, _) => config.init.clone(),
            (StartKind::Noise(seed), _) => Init::Noise(*seed),
            (StartKind::Guided(_), Some(path)) => Init::Warm(guided_start(spec, dynamics, x0, path, config)?),
            (StartKind::Guided(_), None) => return None,
        };
        let mut objective = Objective::from_operator(spec, operator.clone(), dynamics);
        let q = objective.operator.initial_weights();
        let one = OpenLoopConfig { init, ..config.clone() };
        let plan = open_loop(&mut objective, x0, &q, Some(spec.automaton.initial()), &one);
        if plan.satisfied {
            first_accepted.fetch_min(i, Ordering::AcqRel);
        }
        Some(plan)
    };
    let plans: Vec<Option<Plan>> = if portfolio.threads == 1 || list.len() == 1 {
        list.iter().enumerate().map(solve).collect()
    } else {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(portfolio.threads)
            .build()
            .map_err(super::PlanError::workers)?;
        pool.install(|| list.par_iter().enumerate().map(solve).collect())
    };
    let accepted_score = |i: usize| plans[i].as_ref().filter(|p| p.satisfied).map(|p| p.score.unwrap_or(p.weight));
    let best_accepted = if by_score {
        // The greatest score, the earliest on a tie.
        (0..plans.len())
            .filter_map(|i| Some((i, accepted_score(i)?)))
            .reduce(|best, next| if next.1 > best.1 { next } else { best })
            .map(|(i, _)| i)
    } else {
        plans.iter().position(|p| p.as_ref().is_some_and(|p| p.satisfied))
    };
    let chosen = best_accepted
        .or_else(|| {
            // A plan that met a NaN predicate (weight NaN) ranks below every weight.
            let weight = |i: usize| match plans[i].as_ref().map(|p| p.weight) {
                Some(w) if !w.is_nan() => (1u8, w),
                _ => (0, f64::NEG_INFINITY),
            };
            (0..plans.len())
                .filter(|&i| plans[i].is_some())
                .reduce(|best, i| if weight(i) > weight(best) { i } else { best })
        })
        .expect("the first start always runs");
    // Starts after the chosen accepted one may have run on other threads before they
    // knew; drop them, so the outcome does not depend on the thread count. (Ranked by
    // score, every start ran and is kept.)
    let accepted = !by_score && plans[chosen].as_ref().is_some_and(|p| p.satisfied);
    let outcomes: Vec<(StartKind, Option<Tried>)> = list
        .iter()
        .zip(&plans)
        .enumerate()
        .map(|(i, ((kind, _), p))| {
            let kept = !(accepted && i > chosen);
            (
                kind.clone(),
                p.as_ref().filter(|_| kept).map(|p| Tried { t_star: p.t_star, weight: p.weight, score: p.score }),
            )
        })
        .collect();
    let ran = outcomes.iter().filter(|(_, o)| o.is_some()).count();
    let winner = list[chosen].0.clone();
    let plan = plans.into_iter().nth(chosen).flatten().expect("the chosen start ran");
    Ok(PortfolioPlan { plan, winner, ran, starts: list.len(), outcomes })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::automaton::CompileOptions;
    use crate::dynamics::builtin;
    use crate::logic::CheckOptions;
    use crate::semiring::MaxPlus;

    /// Issue 18's patrol, over the independent alphabet: from zero controls max-plus
    /// parks between the boxes; another start gets through.
    fn patrol() -> CompiledSpec {
        let src =
            "state x, y\npred a = x in [0.8, 1.2] & y in [0.8, 1.2]\npred b = x in [-1.2, -0.8] & y in [0.8, 1.2]\n\
                   spec patrol = F (a & F (b & F (a & F b)))\n";
        let options = CompileOptions { alphabet: crate::automaton::Alphabet::Independent, ..CompileOptions::default() };
        crate::compile_str(src, &CheckOptions::default(), &options).expect("the patrol compiles").remove(0)
    }

    fn config() -> OpenLoopConfig {
        OpenLoopConfig::paper(80, 2000)
    }

    #[test]
    fn the_result_is_the_same_for_one_and_two_threads() {
        let spec = patrol();
        let model = builtin("single-integrator", 0.1).expect("a built-in model");
        let run = |threads| {
            let pf = PortfolioConfig { starts: 6, threads, budget: None, seed: 1 };
            portfolio(&spec, MaxPlus, 0.0, model.as_ref(), &[0.0, 0.0], &config(), &pf).expect("the portfolio runs")
        };
        let (one, two) = (run(1), run(2));
        assert!(one.plan.satisfied, "some start satisfies the patrol: {:?}", one.outcomes);
        assert_ne!(one.winner, StartKind::Configured, "the zero start alone parks: {:?}", one.outcomes);
        assert_eq!((&one.winner, one.plan.t_star, one.plan.weight), (&two.winner, two.plan.t_star, two.plan.weight));
        assert_eq!(one.plan.controls, two.plan.controls);
        assert_eq!(one.outcomes, two.outcomes);
    }

    #[test]
    fn going_on_for_robustness_every_start_runs_and_the_most_robust_wins() {
        // A goal past a box: every kind of start gets there, each as deep as its climb.
        let src = "state x, y\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\npred wall = x in [0.3, 0.6] & y in [0.2, 0.7]\n\
                   spec reach = F goal & G !wall\n";
        let spec = crate::compile_str(src, &CheckOptions::default(), &CompileOptions::default()).expect("it compiles");
        let spec = spec.into_iter().next().expect("one spec");
        let model = builtin("single-integrator", 0.1).expect("a built-in model");
        let config = OpenLoopConfig { after: After::Robustness, ..OpenLoopConfig::paper(40, 300) };
        let run = |threads| {
            let pf = PortfolioConfig { starts: 6, threads, budget: None, seed: 1 };
            portfolio(&spec, MaxPlus, 0.0, model.as_ref(), &[0.0, 0.0], &config, &pf).expect("the portfolio runs")
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one.ran, 6, "every start runs: {:?}", one.outcomes);
        let accepted: Vec<f64> = one.outcomes.iter().filter_map(|(_, t)| t.as_ref()?.score).collect();
        assert!(accepted.len() >= 2, "two starts are accepted: {:?}", one.outcomes);
        let best = accepted.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert!(one.plan.satisfied && one.plan.score == Some(best), "{:?} of {accepted:?}", one.plan.score);
        assert_eq!((&one.winner, &one.plan.controls, &one.outcomes), (&two.winner, &two.plan.controls, &two.outcomes));
    }

    #[test]
    fn one_start_is_the_plain_open_loop() {
        let spec = patrol();
        let model = builtin("single-integrator", 0.1).expect("a built-in model");
        let pf = PortfolioConfig { starts: 1, ..PortfolioConfig::default() };
        let got =
            portfolio(&spec, MaxPlus, 0.0, model.as_ref(), &[0.0, 0.0], &config(), &pf).expect("the portfolio runs");
        let mut objective = Objective::new(&spec, MaxPlus, 0.0, model.as_ref()).expect("same model");
        let q = objective.operator.initial_weights();
        let alone = open_loop(&mut objective, &[0.0, 0.0], &q, Some(spec.automaton.initial()), &config());
        assert_eq!((got.ran, got.starts, &got.winner), (1, 1, &StartKind::Configured));
        assert_eq!(
            (got.plan.t_star, got.plan.weight, &got.plan.controls),
            (alone.t_star, alone.weight, &alone.controls)
        );
    }
}
