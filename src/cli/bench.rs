//! `specc bench`: the paper's Table I, every method on every scene of
//! docs/baselines.md where it applies, measured in one run, twice: at
//! the paper's settings (margin 0, no plateau escape, plain Adam) and at specc's own (the
//! examples as shipped). The scenes are the example scenarios built into the binary,
//! so the command runs from anywhere.

use std::path::Path;
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use super::bench_milp::{milp_closed, milp_open};
use super::bench_run::{finite, Budget, Ran};
use super::{print_stdout, Reported};
use crate::automaton::Alphabet;
use crate::baselines::{closed_loop_objective, stl_open_loop, Smoothing, StlObjective, StlReplanner};
use crate::planner::mpc::{receding_horizon, ClosedLoop};
use crate::planner::{Acceptance, After, OpenLoopConfig, Plan};
use crate::scenario::{environment, mpc_config, open_config, rho, run_closed, run_open, setup_from, Setup};
use crate::scenario::{Scenario, ScenarioError};
use crate::semiring::{MaxMin, MaxPlus, SoftMaxPlus};

const EXAMPLES: &[(&str, &str)] = &[
    ("phi1.spec", include_str!("../../examples/phi1.spec")),
    ("phi2.spec", include_str!("../../examples/phi2.spec")),
    ("acc.spec", include_str!("../../examples/acc.spec")),
    ("phi1.toml", include_str!("../../examples/phi1.toml")),
    ("phi1-mpc.toml", include_str!("../../examples/phi1-mpc.toml")),
    ("phi2.toml", include_str!("../../examples/phi2.toml")),
    ("phi2-mpc.toml", include_str!("../../examples/phi2-mpc.toml")),
    ("acc-mpc.toml", include_str!("../../examples/acc-mpc.toml")),
];

/// The rows of the table: a scene, open or closed loop, and its scenario.
const TASKS: &[(&str, bool, &str)] = &[
    ("phi1", false, "phi1.toml"),
    ("phi1", true, "phi1-mpc.toml"),
    ("phi2", false, "phi2.toml"),
    ("phi2", true, "phi2-mpc.toml"),
    ("acc", true, "acc-mpc.toml"),
];

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Method {
    MaxMin,
    MaxPlus,
    SoftMaxPlus,
    StlExact,
    StlSmooth,
    Milp,
}

const METHODS: [Method; 6] =
    [Method::MaxMin, Method::MaxPlus, Method::SoftMaxPlus, Method::StlExact, Method::StlSmooth, Method::Milp];

impl Method {
    fn name(self) -> &'static str {
        match self {
            Method::MaxMin => "max-min",
            Method::MaxPlus => "max-plus",
            Method::SoftMaxPlus => "soft-max-plus",
            Method::StlExact => "stl-gradient",
            Method::StlSmooth => "stl-gradient-lse",
            Method::Milp => "milp",
        }
    }
    /// Whether the two settings differ for it: margin and plateau escape are the
    /// automaton planner's, the optimiser (when the scene's differs from the paper's
    /// Adam) every gradient method's. The others run once and are reported under both.
    fn uses_settings(self, optimiser_differs: bool) -> bool {
        match self {
            Method::MaxMin | Method::MaxPlus | Method::SoftMaxPlus => true,
            Method::StlExact | Method::StlSmooth => optimiser_differs,
            Method::Milp => false,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Settings {
    Paper,
    Specc,
}

impl Settings {
    fn name(self) -> &'static str {
        match self {
            Settings::Paper => "paper",
            Settings::Specc => "specc",
        }
    }
}

/// One cell of the table.
#[derive(Clone, Debug)]
struct Cell {
    scene: &'static str,
    closed: bool,
    method: Method,
    /// `None`: the method does not apply; the reason is in `note`.
    ran: Option<Ran>,
    note: Option<String>,
}

fn read_embedded(path: &Path) -> Result<String, ScenarioError> {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
    match EXAMPLES.iter().find(|(f, _)| *f == name) {
        Some((_, text)) => Ok(text.to_string()),
        None => Err(ScenarioError::message(format!("error: the bench has no built-in file {name}"))),
    }
}

/// The optimiser of the paper's settings (issue 5's figures: Adam, gamma 0.05).
const PAPER_OPTIMISER: &str = "adam";
/// Updates per control step at the paper's settings (its k = 30).
const PAPER_MPC_ITERATIONS: usize = 30;

/// The scenario of a task at the given settings.
/// The alphabet of each table unless `--alphabet` gives one: the paper's automata treat
/// predicates as independent propositions; specc's own settings use the realisable one.
fn settings_alphabet(settings: Settings) -> Alphabet {
    match settings {
        Settings::Paper => Alphabet::Independent,
        Settings::Specc => Alphabet::Realisable,
    }
}

fn scene_setup(
    file: &str,
    settings: Settings,
    alphabet: Alphabet,
    budget: &Budget,
) -> Result<(Setup, Option<String>), Reported> {
    let text = read_embedded(Path::new(file))?;
    let mut scenario: Scenario = toml::from_str(&text).map_err(|e| {
        eprintln!("error: built-in examples/{file}: {}", e.message());
        Reported
    })?;
    if settings == Settings::Paper {
        scenario.objective.margin = 0.0;
        scenario.plan.plateau_tau = 0.0;
        scenario.plan.after = "stop".into();
        scenario.optimizer.method = PAPER_OPTIMISER.into();
        scenario.mpc.iterations = PAPER_MPC_ITERATIONS;
    }
    // Every closed loop solves at every step, as the STL baselines do, so that the
    // time per step compares like with like (holding after success would skip solves).
    scenario.mpc.satisfied = "continue".into();
    scenario.objective.alphabet = Some(alphabet.name().into());
    let mut note = None;
    if scenario.mpc.steps > budget.max_steps {
        note = Some(format!("--quick: {} of {} closed-loop steps", budget.max_steps, scenario.mpc.steps));
        scenario.mpc.steps = budget.max_steps;
    }
    let path = Path::new("examples").join(file);
    Ok((setup_from(&path, scenario, &text, &read_embedded)?, note))
}

fn run_cell(setup: &Setup, closed: bool, method: Method, budget: &Budget) -> Result<Ran, String> {
    let n = setup.dynamics.state_dim();
    let tau = setup.scenario.objective.tau;
    if closed {
        let (run, wall_ms, extra) = match method {
            Method::MaxMin => with_empty(run_closed(setup, MaxMin, &mut |_| {}).map_err(|e| e.to_string())?),
            Method::MaxPlus => with_empty(run_closed(setup, MaxPlus, &mut |_| {}).map_err(|e| e.to_string())?),
            Method::SoftMaxPlus => {
                with_empty(run_closed(setup, SoftMaxPlus { tau }, &mut |_| {}).map_err(|e| e.to_string())?)
            }
            Method::StlExact => stl_closed(setup, Smoothing::Exact)?,
            Method::StlSmooth => stl_closed(setup, Smoothing::LogSumExp(tau))?,
            Method::Milp => milp_closed(setup, budget)?,
        };
        // A MILP loop cut short by its budget ran its tail on stale plans: its rho would
        // be no method's result, so none is reported.
        let cut_short = extra["steps_without_solve"].as_u64().is_some_and(|k| k > 0);
        let r = if cut_short { f64::NAN } else { rho(&setup.checked, &setup.spec, &run.states, n) };
        // A MILP step that kept a stale plan took no time worth reporting: per solve.
        let ms_each = match extra["ms_per_solve"].as_f64() {
            Some(per_solve) => per_solve,
            None => run.step_ms.iter().sum::<f64>() / run.step_ms.len().max(1) as f64,
        };
        let satisfied = Acceptance::once(&setup.spec, Some(setup.spec.automaton.initial()), n, &run.states);
        let satisfied = satisfied && !cut_short;
        return Ok(Ran { t_star: None, iterations: run.updates, satisfied, robustness: r, ms_each, wall_ms, extra });
    }
    let started = Instant::now();
    let plan = match method {
        Method::MaxMin => run_open(setup, MaxMin).map_err(|e| e.to_string())?.plan,
        Method::MaxPlus => run_open(setup, MaxPlus).map_err(|e| e.to_string())?.plan,
        Method::SoftMaxPlus => run_open(setup, SoftMaxPlus { tau }).map_err(|e| e.to_string())?.plan,
        Method::StlExact | Method::StlSmooth => {
            let smoothing = if method == Method::StlExact { Smoothing::Exact } else { Smoothing::LogSumExp(tau) };
            stl_open(setup, smoothing)?
        }
        Method::Milp => return milp_open(setup, budget),
    };
    let wall_ms = started.elapsed().as_secs_f64() * 1e3;
    Ok(Ran {
        t_star: plan.t_star,
        iterations: plan.iterations,
        satisfied: plan.satisfied,
        robustness: rho(&setup.checked, &setup.spec, &plan.states, n),
        ms_each: wall_ms / plan.weights.len().max(1) as f64,
        wall_ms,
        extra: json!({ "plateau_steps": plan.plateau_steps }),
    })
}

fn with_empty((run, ms): (ClosedLoop, f64)) -> (ClosedLoop, f64, Value) {
    (run, ms, json!({}))
}

fn stl_open(setup: &Setup, smoothing: Smoothing) -> Result<Plan, String> {
    let config = OpenLoopConfig { after: After::Stop, ..open_config(setup) };
    let mut objective =
        StlObjective::new(&setup.spec, setup.checked.nnf(), setup.dynamics.as_ref(), smoothing, config.horizon)
            .map_err(|e| e.to_string())?;
    let n = setup.dynamics.state_dim();
    let acceptance = Acceptance::new(&setup.spec, Some(setup.spec.automaton.initial()), n);
    let judge = |xs: &[f64]| acceptance.accepts(xs);
    Ok(stl_open_loop(&mut objective, &setup.scenario.model.x0, &judge, &config))
}

fn stl_closed(setup: &Setup, smoothing: Smoothing) -> Result<(ClosedLoop, f64, Value), String> {
    let config = mpc_config(setup);
    let mut objective = closed_loop_objective(
        &setup.spec,
        setup.checked.nnf(),
        setup.dynamics.as_ref(),
        smoothing,
        config.solve.horizon,
        config.steps,
    )
    .map_err(|e| e.to_string())?;
    let first_nodes = objective.circuit().edges();
    let mut env = environment(setup).map_err(|e| e.to_string())?;
    let started = Instant::now();
    let mut planner = StlReplanner { objective: &mut objective };
    let run = receding_horizon(&mut planner, &setup.scenario.model.x0, env.as_mut(), &config, &mut |_| {})
        .map_err(|e| e.to_string())?;
    let wall = started.elapsed().as_secs_f64() * 1e3;
    // The cost grows with the history: compare the first and last tenth of the steps.
    let tenth = (run.step_ms.len() / 10).max(1);
    let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len().max(1) as f64;
    let extra = json!({
        "first_circuit_edges": first_nodes,
        "last_circuit_edges": objective.circuit().edges(),
        "ms_per_step_first_tenth": mean(&run.step_ms[..tenth.min(run.step_ms.len())]),
        "ms_per_step_last_tenth": mean(&run.step_ms[run.step_ms.len().saturating_sub(tenth)..]),
    });
    Ok((run, wall, extra))
}

/// Why `method` does not apply to the scene, if it does not.
fn not_applicable(setup: &Setup, method: Method) -> Option<String> {
    (method == Method::Milp && !setup.dynamics.is_affine())
        .then(|| format!("the {} model is nonlinear: no MILP encoding", setup.dynamics.name()))
}

fn cell_note(cell: &Ran, method: Method, closed: bool) -> Option<String> {
    let e = &cell.extra;
    match (method, closed) {
        (Method::Milp, false) => {
            let count = |v: &Value, what: &str| v.as_u64().map_or(format!("{what} not reported"), |c| format!("{c} {what}"));
            let num = |v: &Value| v.as_f64().map_or("not reported".to_string(), |x| format!("{x:.4}"));
            Some(format!(
                "{}: {} in {:.0} ms ({}, {}, gap {}), objective {}; {}",
                e["solver"].as_str().unwrap_or_default(),
                e["status"].as_str().unwrap_or_default(),
                e["solve_ms"].as_f64().unwrap_or(f64::NAN),
                count(&e["nodes"], "nodes"),
                count(&e["simplex_iterations"], "simplex iterations"),
                num(&e["gap"]),
                num(&e["objective"]),
                e["model"].as_str().unwrap_or_default()
            ))
        }
        (Method::Milp, true) => Some(format!(
            "{}: {} solves ({} found nothing in {} s and kept the previous plan{}), {:.0} ms per solve; {} steps after the {} s budget kept the last plan; {}",
            e["solver"].as_str().unwrap_or_default(),
            e["solves"],
            e["failed_solves"],
            e["time_limit_per_solve_s"],
            e["last_error"].as_str().map_or(String::new(), |err| format!(": {err}")),
            e["ms_per_solve"].as_f64().unwrap_or(f64::NAN),
            e["steps_without_solve"],
            e["budget_s"],
            e["model"].as_str().unwrap_or("no model solved")
        )),
        (Method::StlExact | Method::StlSmooth, true) => Some(format!(
            "robustness over history + prediction: {:.3} ms per step over the first tenth of the steps, {:.3} over the last (circuit {} -> {} edges)",
            e["ms_per_step_first_tenth"].as_f64().unwrap_or(f64::NAN),
            e["ms_per_step_last_tenth"].as_f64().unwrap_or(f64::NAN),
            e["first_circuit_edges"],
            e["last_circuit_edges"]
        )),
        _ => None,
    }
}

/// `filter`: run only the cells whose `scene/loop/method` contains it.
pub(crate) fn run(
    json_out: bool,
    quick: bool,
    filter: Option<&str>,
    alphabet: Option<Alphabet>,
) -> Result<(), Reported> {
    let budget = if quick {
        Budget {
            quick,
            max_steps: 100,
            milp_open: Duration::from_secs(3),
            milp_step: Duration::from_millis(500),
            milp_closed_total: Duration::from_secs(3),
        }
    } else {
        Budget {
            quick,
            max_steps: usize::MAX,
            milp_open: Duration::from_secs(120),
            milp_step: Duration::from_secs(5),
            milp_closed_total: Duration::from_secs(120),
        }
    };
    let keys: Vec<String> = TASKS
        .iter()
        .flat_map(|&(scene, closed, _)| {
            METHODS.iter().map(move |m| format!("{scene}/{}/{}", if closed { "closed" } else { "open" }, m.name()))
        })
        .collect();
    if let Some(f) = filter.filter(|f| !keys.iter().any(|k| k.contains(f))) {
        let scenes: Vec<&str> =
            TASKS.iter().map(|t| t.0).collect::<std::collections::BTreeSet<_>>().into_iter().collect();
        let methods: Vec<&str> = METHODS.iter().map(|m| m.name()).collect();
        eprintln!(
            "error: --filter `{f}` matches no cell; cells are SCENE/LOOP/METHOD with SCENE one of {}, LOOP open or closed, METHOD one of {}",
            scenes.join(", "),
            methods.join(", ")
        );
        return Err(Reported);
    }
    let started = Instant::now();
    let mut tables: Vec<(Settings, Alphabet, Vec<Cell>)> = Vec::new();
    // Per table, per block: scene, loop, H, k, gamma.
    let mut block_settings: Vec<Vec<super::bench_table::Block>> = Vec::new();
    for settings in [Settings::Paper, Settings::Specc] {
        let mut blocks = Vec::new();
        let mut cells = Vec::new();
        for &(scene, closed, file) in TASKS {
            let table_alphabet = alphabet.unwrap_or(settings_alphabet(settings));
            let (setup, quick_note) = scene_setup(file, settings, table_alphabet, &budget)?;
            let sc = &setup.scenario;
            let (h, k) =
                if closed { (sc.mpc.horizon, sc.mpc.iterations) } else { (sc.plan.horizon, sc.optimizer.iterations) };
            blocks.push((scene, closed, h, k, sc.optimizer.learning_rate));
            for method in METHODS {
                let key = format!("{scene}/{}/{}", if closed { "closed" } else { "open" }, method.name());
                if filter.is_some_and(|f| !key.contains(f)) {
                    continue;
                }
                // Methods the settings do not touch ran already: report the same run.
                let optimiser_differs = setup.scenario.optimizer.method != PAPER_OPTIMISER
                    || (closed && setup.scenario.mpc.iterations != PAPER_MPC_ITERATIONS);
                if settings == Settings::Specc && !method.uses_settings(optimiser_differs) {
                    let earlier =
                        tables[0].2.iter().find(|c| c.scene == scene && c.closed == closed && c.method == method);
                    if let Some(c) = earlier {
                        cells.push(c.clone());
                        continue;
                    }
                }
                let label = format!(
                    "{} {} {} ({})",
                    scene,
                    if closed { "closed" } else { "open" },
                    method.name(),
                    settings.name()
                );
                if !json_out {
                    eprintln!("  {label}");
                }
                let cell = match not_applicable(&setup, method) {
                    Some(why) => Cell { scene, closed, method, ran: None, note: Some(why) },
                    None => match run_cell(&setup, closed, method, &budget) {
                        Ok(r) => {
                            let mut note = cell_note(&r, method, closed);
                            if let Some(q) = &quick_note {
                                note = Some(match note {
                                    Some(n) => format!("{q}; {n}"),
                                    None => q.clone(),
                                });
                            }
                            Cell { scene, closed, method, ran: Some(r), note }
                        }
                        Err(e) => Cell { scene, closed, method, ran: None, note: Some(format!("failed: {e}")) },
                    },
                };
                cells.push(cell);
            }
        }
        tables.push((settings, alphabet.unwrap_or(settings_alphabet(settings)), cells));
        block_settings.push(blocks);
    }
    let wall_s = started.elapsed().as_secs_f64();
    if json_out {
        let mut j = to_json(&tables, &budget, wall_s, filter);
        let blocks: Vec<Value> = tables
            .iter()
            .zip(&block_settings)
            .flat_map(|((settings, _, _), blocks)| {
                blocks.iter().map(move |&(scene, closed, h, k, gamma)| {
                    json!({"settings": settings.name(), "scene": scene, "loop": if closed { "closed" } else { "open" }, "horizon": h, "iterations": k, "learning_rate": gamma})
                })
            })
            .collect();
        j["blocks"] = json!(blocks);
        print_stdout(&format!("{j}\n"))
    } else {
        print_stdout(&super::bench_table::render(
            &tables_view(&tables, &block_settings),
            &machine(),
            wall_s,
            budget.quick,
        ))
    }
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    format!("{cpu}, {cores} cores")
}

fn cell_json(settings: Settings, alphabet: Alphabet, c: &Cell) -> Value {
    let mut v = json!({
        "settings": settings.name(),
        "alphabet": alphabet.name(),
        "scene": c.scene,
        "loop": if c.closed { "closed" } else { "open" },
        "method": c.method.name(),
        "applies": c.ran.is_some() || c.note.as_deref().is_some_and(|n| n.starts_with("failed")),
        "ran": c.ran.is_some(),
        "note": c.note,
    });
    if let Some(r) = &c.ran {
        let m = v.as_object_mut().expect("built as an object");
        m.insert("t_star".into(), json!(r.t_star));
        m.insert("iterations".into(), json!(r.iterations));
        m.insert("satisfied".into(), json!(r.satisfied));
        m.insert("robustness".into(), finite(r.robustness));
        m.insert(if c.closed { "ms_per_step" } else { "ms_per_iteration" }.into(), json!(r.ms_each));
        m.insert("wall_ms".into(), json!(r.wall_ms));
        m.insert("detail".into(), r.extra.clone());
    }
    v
}

fn to_json(tables: &[(Settings, Alphabet, Vec<Cell>)], budget: &Budget, wall_s: f64, filter: Option<&str>) -> Value {
    let cells: Vec<Value> =
        tables.iter().flat_map(|(s, a, cells)| cells.iter().map(move |c| cell_json(*s, *a, c))).collect();
    json!({
        "machine": machine(),
        "quick": budget.quick,
        "filter": filter,
        "wall_s": wall_s,
        "methods": METHODS.iter().map(|m| m.name()).collect::<Vec<_>>(),
        "cells": cells,
    })
}

/// What the text renderer needs of the cells.
fn tables_view(
    tables: &[(Settings, Alphabet, Vec<Cell>)],
    settings: &[Vec<super::bench_table::Block>],
) -> Vec<super::bench_table::Table> {
    use super::bench_table::{Entry, Table};
    tables
        .iter()
        .zip(settings)
        .map(|((s, alphabet, cells), settings)| Table {
            title: match s {
                Settings::Paper => format!("at the paper's settings (margin 0, no plateau escape, Adam, {alphabet} alphabet)"),
                Settings::Specc => {
                    format!("at specc's settings (the examples as shipped: margins, plateau escape, optimiser; {alphabet} alphabet)")
                }
            },
            methods: METHODS.iter().map(|m| m.name()).collect(),
            settings: settings.to_vec(),
            entries: cells
                .iter()
                .map(|c| Entry {
                    scene: c.scene,
                    closed: c.closed,
                    method: c.method.name(),
                    t_star: c.ran.as_ref().map(|r| r.t_star),
                    satisfied: c.ran.as_ref().map(|r| r.satisfied),
                    robustness: c.ran.as_ref().map(|r| r.robustness),
                    ms_each: c.ran.as_ref().map(|r| r.ms_each),
                    once: c.method == Method::Milp && !c.closed,
                    note: c.note.clone(),
                })
                .collect(),
        })
        .collect()
}
