//! `specc plan` (open loop, paper Alg. 1) and `specc mpc` (closed loop, Alg. 2) on a
//! scenario file.

use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde_json::json;

use super::compile::{compile_one, select};
use super::scenario::{bad_value, load, Scenario};
use super::{print_stdout, program_from_source, Reported, SpecSource};
use crate::automaton::{Alphabet, CompileOptions, CompiledSpec};
use crate::dynamics::{builtin, Dynamics, BUILTIN};
use crate::logic::{Program, Spec};
use crate::monitor::robustness;
use crate::planner::environment::{Environment, LeadCar, ModelEnvironment};
use crate::planner::mpc::{mpc, MpcConfig};
use crate::planner::portfolio::{portfolio, PortfolioConfig, PortfolioPlan};
use crate::planner::{open_loop, After, Init, Method, Objective, OpenLoopConfig};
use crate::semiring::{Boolean, MaxMin, MaxPlus, Semiring, SemiringName, SoftMaxPlus};

/// Joins `G (x_min <= x <= x_max)` to the spec, one predicate per finite bound. The
/// workspace is then part of the task: the automaton weight counts every sample's
/// distance outside it (so the gradient pulls a wandering plan back), and a plan
/// that leaves it is not satisfied. Projecting instead would need states the controls
/// cannot give; a separate penalty would weigh the workspace against the task.
fn keep_in_workspace(spec: &mut Spec, lo: Option<&[f64]>, hi: Option<&[f64]>) {
    use crate::logic::{Expr, Formula, Predicate, Window};
    use std::sync::Arc;
    let mut atoms = Vec::new();
    for (bounds, below) in [(lo, false), (hi, true)] {
        for (i, &b) in bounds.unwrap_or(&[]).iter().enumerate().filter(|(_, b)| b.is_finite()) {
            let (var, c) = (Arc::new(Expr::Var(i)), Arc::new(Expr::constant(b)));
            let mu = if below { Expr::Sub(c, var) } else { Expr::Sub(var, c) };
            let text = format!("workspace: x[{i}] {} {b}", if below { "<=" } else { ">=" });
            let index = match spec.predicates.iter().position(|p| p.mu == mu) {
                Some(k) => k,
                None => {
                    spec.predicates.push(Predicate { mu, text });
                    spec.predicates.len() - 1
                }
            };
            atoms.push(Formula::Atom(index));
        }
    }
    if !atoms.is_empty() {
        let task = std::mem::replace(&mut spec.formula, Formula::True);
        spec.formula = Formula::And(vec![task, Formula::Always(Window::ALL, Box::new(Formula::And(atoms)))]);
    }
}

/// Bytes a scenario's solves may hold (estimated before they start): 4 GiB.
const MEMORY_LIMIT: u128 = 4 << 30;

/// Everything a scenario resolves to.
pub(crate) struct Setup {
    pub scenario: Scenario,
    pub program: Program,
    pub checked: Spec,
    pub spec: CompiledSpec,
    pub dynamics: Box<dyn Dynamics>,
    pub semiring: SemiringName,
    pub method: Method,
    pub init: Init,
    pub after: After,
    /// What each MPC solve does (`[mpc] after`).
    pub mpc_after: After,
    pub u_min: Vec<f64>,
    pub u_max: Vec<f64>,
    pub dt: f64,
}

/// Reads a scenario and everything it names, validating each value.
/// `alphabet` from the command line wins over the scenario's `objective.alphabet`.
pub(crate) fn setup(path: &Path, alphabet: Option<Alphabet>) -> Result<Setup, Reported> {
    let (mut scenario, text) = load(path)?;
    if let Some(a) = alphabet {
        scenario.objective.alphabet = Some(a.name().to_string());
    }
    setup_from(path, scenario, &text, &|spec_path| super::read_text(spec_path))
}

/// `setup` of a scenario already read from `path` (its `text`), with the spec file
/// read by `read_spec` (the bench reads the examples built into the binary).
pub(crate) fn setup_from(
    path: &Path,
    scenario: Scenario,
    text: &str,
    read_spec: &dyn Fn(&Path) -> Result<String, Reported>,
) -> Result<Setup, Reported> {
    let text = text.to_string();
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("."));
    let spec_path = dir.join(&scenario.spec.file);
    let params: Vec<(String, f64)> = scenario.spec.params.iter().map(|(k, v)| (k.clone(), *v)).collect();
    let source = read_spec(&spec_path)?;
    let spec_name = spec_path.display().to_string();
    let program = program_from_source(&spec_name, &source, params)?;
    let selected = select(&program, &spec_path, scenario.spec.name.as_deref())?;
    if selected.len() != 1 {
        return Err(bad_value(path, &text, "file", format!("{} has several specs; name one with `name`", spec_path.display())));
    }
    let mut checked = selected[0].clone();
    let m = &scenario.model;
    for (key, bound) in [("x_min", &m.x_min), ("x_max", &m.x_max)] {
        if let Some(b) = bound {
            if b.len() != program.state.len() || b.iter().any(|v| v.is_nan()) {
                let message = format!("needs one number per state component ({}), none NaN", program.state.join(", "));
                return Err(bad_value(path, &text, key, message));
            }
        }
    }
    keep_in_workspace(&mut checked, m.x_min.as_deref(), m.x_max.as_deref());
    let alphabet = match &scenario.objective.alphabet {
        None => Alphabet::default(),
        Some(name) => name.parse().map_err(|e| bad_value(path, &text, "alphabet", e))?,
    };
    let options = CompileOptions { alphabet, ..CompileOptions::default() };
    let spec = compile_one(&SpecSource { name: &spec_name, text: &source }, &program, &checked, &options)?;
    let m = &scenario.model;
    let default_dt = if m.dynamics == "acc" { 0.01 } else { 0.1 };
    let dt = m.dt.unwrap_or(default_dt);
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(bad_value(path, &text, "dt", format!("{dt} is not a positive time step")));
    }
    let dynamics = builtin(&m.dynamics, dt).ok_or_else(|| {
        bad_value(path, &text, "dynamics", format!("unknown model `{}`; the models are {}", m.dynamics, BUILTIN.join(", ")))
    })?;
    if let Some(v) = m.x0.iter().find(|v| !v.is_finite()) {
        return Err(bad_value(path, &text, "x0", format!("{v} is not a finite number")));
    }
    if m.x0.len() != dynamics.state_dim() {
        return Err(bad_value(
            path,
            &text,
            "x0",
            format!("has {} components; the {} model's state is ({})", m.x0.len(), dynamics.name(), dynamics.state_names().join(", ")),
        ));
    }
    if spec.state.len() != dynamics.state_dim() {
        return Err(bad_value(
            path,
            &text,
            "dynamics",
            format!(
                "the spec's state ({}) and the {} model's state ({}) differ in length",
                spec.state.join(", "),
                dynamics.name(),
                dynamics.state_names().join(", ")
            ),
        ));
    }
    let cdim = dynamics.control_dim();
    let bound = |key: &str, v: &Option<Vec<f64>>, default: f64| -> Result<Vec<f64>, Reported> {
        match v {
            None => Ok(vec![default; cdim]),
            Some(b) if b.len() == cdim => Ok(b.clone()),
            Some(b) => Err(bad_value(
                path,
                &text,
                key,
                format!(
                    "has {} entries; the {} model has {cdim} controls ({})",
                    b.len(),
                    dynamics.name(),
                    dynamics.control_names().join(", ")
                ),
            )),
        }
    };
    let u_min = bound("u_min", &m.u_min, f64::NEG_INFINITY)?;
    let u_max = bound("u_max", &m.u_max, f64::INFINITY)?;
    // Clamping to a NaN bound panics (f64::clamp); +-inf means no bound on that side.
    for (key, b) in [("u_min", &u_min), ("u_max", &u_max)] {
        if b.iter().any(|v| v.is_nan()) {
            return Err(bad_value(path, &text, key, "NaN is not a bound (leave the key out for none)".into()));
        }
    }
    if u_min.iter().zip(&u_max).any(|(a, b)| a > b) {
        return Err(bad_value(path, &text, "u_min", "is above u_max".into()));
    }
    let o = &scenario.objective;
    let semiring = SemiringName::parse(&o.semiring).ok_or_else(|| {
        let names: Vec<&str> = SemiringName::ALL.iter().map(|n| n.as_str()).collect();
        bad_value(path, &text, "semiring", format!("unknown semiring `{}`; the semirings are {}", o.semiring, names.join(", ")))
    })?;
    if !(o.tau.is_finite() && o.tau > 0.0) {
        return Err(bad_value(path, &text, "tau", "must be a finite number > 0".into()));
    }
    if !(o.margin.is_finite() && o.margin >= 0.0) {
        return Err(bad_value(path, &text, "margin", "must be a finite number >= 0".into()));
    }
    let opt = &scenario.optimizer;
    let method = Method::parse(&opt.method).ok_or_else(|| {
        bad_value(path, &text, "method", format!("unknown method `{}`; use \"adam\", \"adam-normalized\" or \"gradient\"", opt.method))
    })?;
    if !(opt.learning_rate.is_finite() && opt.learning_rate > 0.0) {
        return Err(bad_value(path, &text, "learning_rate", "must be a finite number > 0".into()));
    }
    if opt.starts == 0 {
        return Err(bad_value(path, &text, "starts", "must be at least 1 (1 is the configured start alone)".into()));
    }
    if !(opt.budget_s.is_finite() && opt.budget_s > 0.0) {
        return Err(bad_value(path, &text, "budget_s", "must be a positive number of seconds".into()));
    }
    let init = match opt.init.as_str() {
        "zero" => Init::Zero,
        "noise" => Init::Noise(opt.seed),
        other => return Err(bad_value(path, &text, "init", format!("unknown initialisation `{other}`; use \"zero\" or \"noise\""))),
    };
    let p = &scenario.plan;
    let after = match p.after.as_str() {
        "stop" => After::Stop,
        "margin" => After::Margin(p.after_margin),
        "effort" => After::Effort(p.effort_weight),
        "robustness" => After::Robustness,
        other => {
            let message = format!("unknown `{other}`; use \"stop\", \"margin\", \"effort\" or \"robustness\"");
            return Err(bad_value(path, &text, "after", message));
        }
    };
    let mpc_after = match scenario.mpc.after.as_str() {
        "run-all" => After::RunAll,
        "robustness" => After::Robustness,
        other => return Err(bad_value(path, &text, "after", format!("unknown `{other}`; use \"run-all\" or \"robustness\""))),
    };
    if p.plateau_tau.is_nan() || p.plateau_tau < 0.0 {
        return Err(bad_value(path, &text, "plateau_tau", "must be >= 0 (0 turns plateau escape off)".into()));
    }
    if let Some(env) = &scenario.environment {
        if env.lead_speed.iter().any(|(t, v)| !t.is_finite() || !v.is_finite()) {
            return Err(bad_value(path, &text, "lead_speed", "every (time, speed) point must be finite".into()));
        }
    }
    if p.horizon == 0 || scenario.mpc.horizon == 0 {
        return Err(bad_value(path, &text, "horizon", "must be at least 1".into()));
    }
    // What the solves will hold, estimated before anything is allocated: states,
    // controls and the operator's rows per sample, a weight per iteration and step.
    let per_sample = 8 * (dynamics.state_dim() + cdim + 2 * spec.automaton.num_states()) as u128;
    let needs = [
        ("iterations", scenario.optimizer.iterations as u128 * 8),
        ("horizon", p.horizon as u128 * per_sample),
        ("steps", scenario.mpc.steps as u128 * (per_sample + scenario.mpc.iterations as u128 * 8)),
        ("horizon", scenario.mpc.horizon as u128 * per_sample),
    ];
    if let Some((key, bytes)) = needs.into_iter().find(|(_, b)| *b > MEMORY_LIMIT) {
        return Err(bad_value(
            path,
            &text,
            key,
            format!("would need about {} MB, more than the {} MB specc plans in", bytes >> 20, MEMORY_LIMIT >> 20),
        ));
    }
    Ok(Setup { scenario, program, checked, spec, dynamics, semiring, method, init, after, mpc_after, u_min, u_max, dt })
}

fn finite(v: f64) -> serde_json::Value {
    if v.is_finite() {
        json!(v)
    } else {
        serde_json::Value::Null
    }
}

/// rho at t = 0 of a trajectory (rows of n).
pub(crate) fn rho(checked: &Spec, spec: &CompiledSpec, states: &[f64], n: usize) -> f64 {
    let steps = states.len() / n;
    let mu: Vec<Vec<f64>> = spec.predicates.iter().map(|p| states.chunks(n).map(|x| p.mu.eval(x)).collect()).collect();
    robustness(&checked.nnf(), &mu, steps)[0]
}

/// The open-loop result the CLI reports.
pub(crate) struct OpenOutcome {
    pub plan: crate::planner::Plan,
    pub wall_ms: f64,
}

/// The open-loop solver settings a scenario asks for.
pub(crate) fn open_config(setup: &Setup) -> OpenLoopConfig {
    OpenLoopConfig {
        horizon: setup.scenario.plan.horizon,
        iterations: setup.scenario.optimizer.iterations,
        method: setup.method,
        learning_rate: setup.scenario.optimizer.learning_rate,
        init: setup.init.clone(),
        after: setup.after,
        u_min: setup.u_min.clone(),
        u_max: setup.u_max.clone(),
        plateau_tau: Some(setup.scenario.plan.plateau_tau).filter(|&t| t > 0.0),
    }
}

/// The open loop as `specc plan` runs it: the scenario's portfolio of starts
/// (`[optimizer] starts = 1` is `run_open`'s single solve, exactly).
pub(crate) fn run_portfolio<S: Semiring>(setup: &Setup, s: S) -> Result<(OpenOutcome, PortfolioPlan), String> {
    portfolio_from(setup, s, &setup.scenario.model.x0, setup.scenario.optimizer.threads)
}

/// `run_portfolio` from another initial state, on `threads` workers.
pub(crate) fn portfolio_from<S: Semiring>(setup: &Setup, s: S, x0: &[f64], threads: usize) -> Result<(OpenOutcome, PortfolioPlan), String> {
    let opt = &setup.scenario.optimizer;
    let pf = PortfolioConfig {
        starts: opt.starts,
        threads,
        budget: Some(Duration::from_secs_f64(opt.budget_s)),
        seed: opt.seed.wrapping_add(1),
    };
    let config = open_config(setup);
    let started = Instant::now();
    let margin = setup.scenario.objective.margin;
    let result = portfolio(&setup.spec, s, margin, setup.dynamics.as_ref(), x0, &config, &pf).map_err(|e| e.0)?;
    let outcome = OpenOutcome { plan: result.plan.clone(), wall_ms: started.elapsed().as_secs_f64() * 1e3 };
    Ok((outcome, result))
}

pub(crate) fn run_open<S: Semiring>(setup: &Setup, s: S) -> Result<OpenOutcome, String> {
    let mut objective = Objective::new(&setup.spec, s, setup.scenario.objective.margin, setup.dynamics.as_ref()).map_err(|e| e.0)?;
    let q = objective.operator.initial_weights();
    let config = open_config(setup);
    let started = Instant::now();
    let plan = open_loop(&mut objective, &setup.scenario.model.x0, &q, Some(setup.spec.automaton.initial()), &config);
    Ok(OpenOutcome { plan, wall_ms: started.elapsed().as_secs_f64() * 1e3 })
}

/// What really moves the robot in a closed loop: the lead car for ACC, else the model.
pub(crate) fn environment<'s>(setup: &'s Setup) -> Result<Box<dyn Environment + 's>, String> {
    let x0 = &setup.scenario.model.x0;
    Ok(match (&setup.scenario.environment, setup.scenario.model.dynamics.as_str()) {
        (Some(e), "acc") => Box::new(LeadCar::new(e.lead_speed.clone(), setup.dt, x0)?),
        (Some(_), other) => return Err(format!("[environment] applies to the acc model only, not {other}")),
        (None, _) => Box::new(ModelEnvironment { dynamics: setup.dynamics.as_ref() }),
    })
}

/// The closed-loop settings a scenario asks for.
pub(crate) fn mpc_config(setup: &Setup) -> MpcConfig {
    let mc = &setup.scenario.mpc;
    MpcConfig {
        steps: mc.steps,
        horizon: mc.horizon,
        iterations: mc.iterations,
        method: setup.method,
        learning_rate: setup.scenario.optimizer.learning_rate,
        init: setup.init.clone(),
        u_min: setup.u_min.clone(),
        u_max: setup.u_max.clone(),
        after: setup.mpc_after,
    }
}

/// A progress bar on stderr (indicatif) when asked to; the caller asks only when
/// stderr is a terminal, so pipes and `--json` output stay clean. indicatif limits how
/// often it redraws, so updating it at every control step costs next to nothing.
pub(crate) fn progress_printer(show: bool, total: usize) -> impl FnMut(usize) {
    let bar = show.then(|| {
        let bar = indicatif::ProgressBar::with_draw_target(Some(total as u64), indicatif::ProgressDrawTarget::stderr());
        let style = indicatif::ProgressStyle::with_template("  {bar:40} {pos}/{len} steps, {elapsed} ({eta} left)")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
        bar.set_style(style);
        bar
    });
    move |done: usize| {
        if let Some(bar) = &bar {
            bar.set_position(done as u64);
            if done == total {
                bar.finish_and_clear();
            }
        }
    }
}

pub(crate) fn run_closed<S: Semiring>(setup: &Setup, s: S, show_progress: bool) -> Result<(crate::planner::mpc::ClosedLoop, f64), String> {
    let mut objective = Objective::new(&setup.spec, s, setup.scenario.objective.margin, setup.dynamics.as_ref()).map_err(|e| e.0)?;
    let mut env = environment(setup)?;
    let config = mpc_config(setup);
    let started = Instant::now();
    let mut progress = progress_printer(show_progress, config.steps);
    let run = mpc(&mut objective, &setup.scenario.model.x0, env.as_mut(), &config, &mut progress);
    Ok((run, started.elapsed().as_secs_f64() * 1e3))
}

fn dispatch_open(setup: &Setup) -> Result<(OpenOutcome, PortfolioPlan), String> {
    let tau = setup.scenario.objective.tau;
    match setup.semiring {
        SemiringName::Boolean => run_portfolio(setup, Boolean),
        SemiringName::MaxMin => run_portfolio(setup, MaxMin),
        SemiringName::MaxPlus => run_portfolio(setup, MaxPlus),
        SemiringName::SoftMaxPlus => run_portfolio(setup, SoftMaxPlus { tau }),
    }
}

fn dispatch_closed(setup: &Setup, progress: bool) -> Result<(crate::planner::mpc::ClosedLoop, f64), String> {
    let tau = setup.scenario.objective.tau;
    match setup.semiring {
        SemiringName::Boolean => run_closed(setup, Boolean, progress),
        SemiringName::MaxMin => run_closed(setup, MaxMin, progress),
        SemiringName::MaxPlus => run_closed(setup, MaxPlus, progress),
        SemiringName::SoftMaxPlus => run_closed(setup, SoftMaxPlus { tau }, progress),
    }
}

/// The trajectory as CSV: state columns, then controls (empty on the last row).
pub(crate) fn trajectory_csv(setup: &Setup, states: &[f64], controls: &[f64]) -> String {
    let (n, m) = (setup.dynamics.state_dim(), setup.dynamics.control_dim());
    let mut header: Vec<String> = setup.spec.state.clone();
    header.extend(setup.dynamics.control_names());
    let mut out = header.join(",") + "\n";
    for (t, x) in states.chunks(n).enumerate() {
        let mut cells: Vec<String> = x.iter().map(|v| format!("{v}")).collect();
        for k in 0..m {
            cells.push(controls.get(t * m + k).map(|v| format!("{v}")).unwrap_or_default());
        }
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

fn picture(setup: &Setup, states: &[f64], controls: &[f64], title: &str) -> String {
    let n = setup.dynamics.state_dim();
    if setup.scenario.model.dynamics == "acc" {
        let col = |i: usize| states.chunks(n).map(|x| x[i]).collect::<Vec<f64>>();
        let p = |name: &str| setup.program.params.iter().find(|q| q.name == name).map(|q| q.value);
        let (d_safe, t_safe) = (p("d_safe").unwrap_or(5.0), p("t_safe").unwrap_or(1.4));
        let follow: Vec<f64> = col(1).iter().map(|v| d_safe + t_safe * v).collect();
        let panels = vec![
            ("v_ego (m/s)", vec![("v_ego", col(1))]),
            ("distance (m)", vec![("d_lead", col(2)), ("d_follow", follow), ("d_safe", vec![d_safe; states.len() / n])]),
            ("u (m/s^2)", vec![("u", controls.to_vec())]),
        ];
        super::picture::series(&panels, setup.dt, title)
    } else {
        super::picture::planar(&setup.program, states, n, title)
    }
}

fn write_out(dir: &Path, setup: &Setup, states: &[f64], controls: &[f64], title: &str) -> Result<(), Reported> {
    let fail = |e: std::io::Error| {
        eprintln!("error: cannot write to {}: {e}", dir.display());
        Reported
    };
    std::fs::create_dir_all(dir).map_err(fail)?;
    std::fs::write(dir.join("trajectory.csv"), trajectory_csv(setup, states, controls)).map_err(fail)?;
    std::fs::write(dir.join("trajectory.svg"), picture(setup, states, controls, title)).map_err(fail)?;
    Ok(())
}

pub(crate) fn plan(path: &Path, json: bool, out: Option<&Path>, alphabet: Option<Alphabet>) -> Result<(), Reported> {
    let setup = setup(path, alphabet)?;
    let (outcome, starts) = dispatch_open(&setup).map_err(|e| {
        eprintln!("error: {}: {e}", path.display());
        Reported
    })?;
    let p = &outcome.plan;
    let n = setup.dynamics.state_dim();
    let r = rho(&setup.checked, &setup.spec, &p.states, n);
    let per_iteration = outcome.wall_ms / (p.weights.len().max(1)) as f64;
    if let Some(dir) = out {
        let title = format!(
            "{} open loop, {}: t* = {}, rho = {r:.3}",
            setup.spec.name,
            setup.semiring.as_str(),
            p.t_star.map_or("none".into(), |t| t.to_string())
        );
        write_out(dir, &setup, &p.states, &p.controls, &title)?;
    }
    if json {
        let j = json!({
            "spec": setup.spec.name,
            "semiring": setup.semiring.as_str(),
            "alphabet": setup.spec.automaton.alphabet().name(),
            "optimizer": setup.method.as_str(),
            "satisfied": p.satisfied,
            "t_star": p.t_star,
            "iterations": p.iterations,
            "weight": finite(p.weight),
            "robustness": finite(r),
            "wall_ms": outcome.wall_ms,
            "ms_per_iteration": per_iteration,
            "after": p.after.as_str(),
            "plateau_steps": p.plateau_steps,
            "start": starts.winner.label(),
            "starts_run": starts.ran,
            "starts": starts.starts,
            "horizon": setup.scenario.plan.horizon,
            "controls": p.controls,
            "weights": p.weights.iter().map(|w| finite(*w)).collect::<Vec<_>>(),
        });
        print_stdout(&format!("{j}\n"))
    } else {
        let t = p.t_star.map_or("never within the iterations".to_string(), |t| t.to_string());
        print_stdout(&format!(
            "{} open loop ({}, {} alphabet, {}, {} steps of {}): {}\n  t* {t}, {} updates ({}), {:.3} ms per iteration, {:.1} ms in all\n  weight {}, robustness {r}\n  start: {} (of {} run, {} in the portfolio)\n",
            setup.spec.name,
            setup.semiring.as_str(),
            setup.spec.automaton.alphabet().name(),
            setup.method.as_str(),
            setup.scenario.plan.horizon,
            setup.dynamics.name(),
            if p.satisfied { "satisfied" } else { "not satisfied" },
            p.iterations,
            match p.after {
                After::Stop => "stopped at t*".to_string(),
                After::Margin(m) => format!("went on for margin {m} after t*"),
                After::Effort(c) => format!("went on for less control effort (weight {c}) after t*"),
                After::Robustness => "went on for robustness after t*".to_string(),
                After::RunAll => "ran every iteration".to_string(),
            },
            per_iteration,
            outcome.wall_ms,
            p.weight,
            starts.winner.label(),
            starts.ran,
            starts.starts
        ))
    }
}

pub(crate) fn closed(path: &Path, json: bool, out: Option<&Path>, alphabet: Option<Alphabet>) -> Result<(), Reported> {
    let setup = setup(path, alphabet)?;
    let progress = !json && std::io::stderr().is_terminal();
    let (run, wall_ms) = dispatch_closed(&setup, progress).map_err(|e| {
        eprintln!("error: {}: {e}", path.display());
        Reported
    })?;
    let n = setup.dynamics.state_dim();
    let r = rho(&setup.checked, &setup.spec, &run.states, n);
    let mean = run.step_ms.iter().sum::<f64>() / run.step_ms.len().max(1) as f64;
    let max = run.step_ms.iter().cloned().fold(0.0, f64::max);
    let real_time = setup.scenario.mpc.steps as f64 * setup.dt * 1e3;
    if let Some(dir) = out {
        let title =
            format!("{} closed loop, {}: {} steps, rho = {r:.3}", setup.spec.name, setup.semiring.as_str(), setup.scenario.mpc.steps);
        write_out(dir, &setup, &run.states, &run.controls, &title)?;
    }
    if json {
        let j = json!({
            "spec": setup.spec.name,
            "semiring": setup.semiring.as_str(),
            "alphabet": setup.spec.automaton.alphabet().name(),
            "satisfied": run.satisfied,
            "t_star": serde_json::Value::Null,
            "iterations": run.updates,
            "weight": finite(run.weight),
            "robustness": finite(r),
            "wall_ms": wall_ms,
            "steps": setup.scenario.mpc.steps,
            "ms_per_step": mean,
            "max_ms_per_step": max,
            "real_time_ms": real_time,
            "step_ms": run.step_ms,
        });
        print_stdout(&format!("{j}\n"))
    } else {
        print_stdout(&format!(
            "{} closed loop ({}, {} alphabet, {} steps, horizon {}, {} updates a step): {}\n  robustness {r}, weight {}\n  {:.3} ms per control step (max {:.3}), {:.1} ms in all for {:.1} s of motion ({:.1}x real time)\n",
            setup.spec.name,
            setup.semiring.as_str(),
            setup.spec.automaton.alphabet().name(),
            setup.scenario.mpc.steps,
            setup.scenario.mpc.horizon,
            setup.scenario.mpc.iterations,
            if run.satisfied { "satisfied" } else { "not satisfied" },
            run.weight,
            mean,
            max,
            wall_ms,
            real_time / 1e3,
            real_time / wall_ms.max(1e-9)
        ))
    }
}
