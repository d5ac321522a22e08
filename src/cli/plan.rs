//! `specc plan` (open loop, paper Alg. 1) and `specc mpc` (closed loop, Alg. 2) on a
//! scenario file.

use std::io::IsTerminal as _;
use std::path::Path;

use super::{print_stdout, report, Reported};
use crate::automaton::Alphabet;
use crate::planner::After;
use crate::scenario::{rho, Setup};

/// Reads a scenario and everything it names, and shows the spec's warnings on stderr.
pub(crate) fn setup(path: &Path, alphabet: Option<crate::automaton::Alphabet>) -> Result<Setup, Reported> {
    let setup = crate::scenario::setup(path, alphabet).map_err(report)?;
    for w in &setup.warnings {
        eprint!("{w}");
    }
    Ok(setup)
}

/// A progress bar on stderr (indicatif) when asked to; the caller asks only when
/// stderr is a terminal, so pipes and `--json` output stay clean. indicatif limits how
/// often it redraws, so updating it at every control step costs next to nothing.
pub(crate) fn progress_printer(show: bool, total: usize) -> impl FnMut(usize) {
    let bar = show.then(|| progress_bar(total, "steps"));
    move |done: usize| {
        if let Some(bar) = &bar {
            bar.set_position(done as u64);
            if done == total {
                bar.finish_and_clear();
            }
        }
    }
}

/// indicatif's bar on stderr over `total` things called `unit`.
pub(crate) fn progress_bar(total: usize, unit: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::with_draw_target(Some(total as u64), indicatif::ProgressDrawTarget::stderr());
    let template = format!("  {{bar:40}} {{pos}}/{{len}} {unit}, {{elapsed}} ({{eta}} left)");
    let style =
        indicatif::ProgressStyle::with_template(&template).unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar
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
            (
                "distance (m)",
                vec![("d_lead", col(2)), ("d_follow", follow), ("d_safe", vec![d_safe; states.len() / n])],
            ),
            ("u (m/s^2)", vec![("u", controls.to_vec())]),
        ];
        super::picture::series(&panels, setup.dt, title)
    } else {
        super::picture::scene(&setup.program, states, n, title, setup.dynamics.position_dim(), setup.dt)
    }
}

/// trajectory.csv and trajectory.svg in `dir`, both or neither (`output::write_all`).
fn write_out(
    dir: &Path,
    scenario: &Path,
    setup: &Setup,
    states: &[f64],
    controls: &[f64],
    title: &str,
) -> Result<(), Reported> {
    let spec = scenario.parent().unwrap_or(Path::new(".")).join(&setup.scenario.spec.file);
    let files = [
        (dir.join("trajectory.csv"), trajectory_csv(setup, states, controls).into_bytes()),
        (dir.join("trajectory.svg"), picture(setup, states, controls, title).into_bytes()),
    ];
    super::output::write_all(&files, &[scenario, &spec]).map_err(|e| {
        eprintln!("error: {e}");
        Reported
    })
}

pub(crate) fn plan(path: &Path, json: bool, out: Option<&Path>, alphabet: Option<Alphabet>) -> Result<(), Reported> {
    let setup = setup(path, alphabet)?;
    let (outcome, starts) = crate::scenario::open(&setup).map_err(|e| {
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
        write_out(dir, path, &setup, &p.states, &p.controls, &title)?;
    }
    if json {
        let j = crate::scenario::open_summary(&setup, &outcome, &starts, r);
        print_stdout(&format!("{j}\n"))
    } else {
        let t = p.t_star.map_or("never within the iterations".to_string(), |t| t.to_string());
        let mut text = format!(
            "{} open loop ({}, {} alphabet, {}, {} steps of {}): {}\n  t* {t}, {} updates ({}), {:.3} ms per iteration, {:.1} ms in all\n  weight {}, robustness {}\n  start: {} (of {} run, {} in the portfolio)\n",
            setup.spec.name,
            setup.semiring.as_str(),
            setup.spec.automaton.alphabet().name(),
            setup.method.as_str(),
            setup.scenario.plan.horizon,
            setup.dynamics.name(),
            if p.satisfied { "satisfied" } else { "not satisfied" },
            p.iterations,
            match p.after {
                _ if p.t_star.is_none() => "no t* to stop at".to_string(),
                After::Stop => "stopped at t*".to_string(),
                After::Margin(m) => format!("went on for margin {m} after t*"),
                After::Effort(c) => format!("went on for less control effort (weight {c}) after t*"),
                After::Robustness => "went on for robustness after t*".to_string(),
                After::RunAll => "ran every iteration".to_string(),
            },
            per_iteration,
            outcome.wall_ms,
            rounded(p.weight),
            rounded(r),
            starts.winner.label(),
            starts.ran,
            starts.starts
        );
        if !p.satisfied {
            text.push_str(&why_not(p, setup.scenario.plan.horizon));
        }
        print_stdout(&text)
    }
}

/// `specc plan --milp SECONDS`: the scenario planned by the MILP baseline (big-M STL
/// robustness, maximised; docs/baselines.md) instead of the portfolio, for affine
/// models and piecewise-linear predicates (disks as polygons), with at most that much
/// solver time; the same outputs as `plan`, judged by the same automaton and monitor.
pub(crate) fn plan_milp(
    path: &Path,
    json: bool,
    out: Option<&Path>,
    alphabet: Option<Alphabet>,
    limit_s: f64,
) -> Result<(), Reported> {
    let setup = setup(path, alphabet)?;
    if !(limit_s.is_finite() && limit_s > 0.0) {
        eprintln!("error: --milp {limit_s}: the solver's time limit must be a positive number of seconds");
        return Err(Reported);
    }
    let limit = std::time::Duration::from_secs_f64(limit_s.min(1e6));
    let config = super::bench_milp::milp_config(&setup, setup.scenario.plan.horizon, limit);
    let started = std::time::Instant::now();
    let x0 = &setup.scenario.model.x0;
    let plan =
        crate::baselines::milp::plan_milp(&setup.spec, &setup.checked.nnf(), setup.dynamics.as_ref(), &[], x0, &config)
            .map_err(|e| {
                eprintln!("error: {}: the MILP baseline: {e}", path.display());
                Reported
            })?;
    let wall_ms = started.elapsed().as_secs_f64() * 1e3;
    let n = setup.dynamics.state_dim();
    let satisfied =
        crate::planner::Acceptance::once(&setup.spec, Some(setup.spec.automaton.initial()), n, &plan.states);
    let r = rho(&setup.checked, &setup.spec, &plan.states, n);
    let note = super::bench_milp::milp_note(&setup, &plan);
    // cli.md's JSON keys include the weight: the max-plus weight of the MILP's plan.
    let weight =
        setup.operator.weight(&setup.operator.initial_weights(), &plan.states, &mut setup.operator.workspace());
    if let Some(dir) = out {
        let title = format!("{} by the MILP ({}): rho = {r:.3}", setup.spec.name, config.solver.name());
        write_out(dir, path, &setup, &plan.states, &plan.controls, &title)?;
    }
    let finite = |v: f64| if v.is_finite() { serde_json::json!(v) } else { serde_json::Value::Null };
    if json {
        let j = serde_json::json!({
            "spec": setup.spec.name,
            "planner": "milp",
            "solver": config.solver.name(),
            "satisfied": satisfied,
            "t_star": serde_json::Value::Null,
            "iterations": 0,
            "weight": finite(weight),
            "robustness": finite(r),
            "objective": finite(plan.objective),
            "optimal": plan.optimal,
            "gap": plan.gap,
            "status": plan.status,
            "wall_ms": wall_ms,
            "build_ms": plan.build_ms,
            "solve_ms": plan.solve_ms,
            "binaries": plan.binaries,
            "model": note,
            "horizon": setup.scenario.plan.horizon,
            "trajectory": crate::scenario::trajectory(&setup, &plan.states, &plan.controls),
        });
        print_stdout(&format!("{j}\n"))
    } else {
        print_stdout(&format!(
            "{} by the MILP ({}, {} steps of {}): {}\n  robustness {}, encoding's objective {} ({}{}), {:.1} ms in all ({:.1} ms solving)\n  {}\n",
            setup.spec.name,
            config.solver.name(),
            setup.scenario.plan.horizon,
            setup.dynamics.name(),
            if satisfied { "satisfied" } else { "not satisfied" },
            rounded(r),
            rounded(plan.objective),
            if plan.optimal { "optimal" } else { "not proved optimal" },
            plan.gap.map_or(String::new(), |g| format!(", gap {g:.3}")),
            wall_ms,
            plan.solve_ms,
            note
        ))
    }
}

/// What a failed plan went through, and the one change most likely to help.
fn why_not(p: &crate::planner::Plan, horizon: usize) -> String {
    let updates = p.weights.len().saturating_sub(1).max(1);
    let best = p.weights.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let at = p.weights.iter().position(|&w| w == best).unwrap_or(0);
    // Still improving: the last tenth of the run raised the best weight.
    let tail = p.weights.len() - (p.weights.len() / 10).max(1);
    let before = p.weights[..tail].iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let improving = best > before + 1e-9 * before.abs().max(1.0);
    let plateau = p.plateau_steps as f64 / updates as f64;
    let hint = if plateau > 0.5 {
        format!("most updates found no gradient: the task may need more than {horizon} steps (`[plan] horizon`), or a start nearer the regions (`[optimizer] starts`, `init`)")
    } else if improving {
        "the weight was still rising: more iterations (`[optimizer] iterations`)".to_string()
    } else {
        format!("the weight had stopped rising: a longer horizon than {horizon} (`[plan] horizon`) or more starts (`[optimizer] starts`)")
    };
    format!(
        "  best weight {} at update {at}; {} of {updates} updates were plateau steps ({:.0}%); {}\n  try: {hint}\n",
        rounded(best),
        p.plateau_steps,
        100.0 * plateau,
        if improving { "still improving at the end" } else { "not improving at the end" },
    )
}

/// A weight or robustness as the tolerance reads it: four decimals, trailing zeros
/// dropped (`0.1176`, `0.0006`, `-2`); the JSON keeps every digit.
pub(crate) fn rounded(v: f64) -> String {
    if !v.is_finite() {
        return v.to_string();
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

pub(crate) fn closed(path: &Path, json: bool, out: Option<&Path>, alphabet: Option<Alphabet>) -> Result<(), Reported> {
    let setup = setup(path, alphabet)?;
    let show = !json && std::io::stderr().is_terminal();
    let mut progress = progress_printer(show, setup.scenario.mpc.steps);
    let (run, wall_ms) = crate::scenario::closed(&setup, &mut progress).map_err(|e| {
        eprintln!("error: {}: {e}", path.display());
        Reported
    })?;
    let n = setup.dynamics.state_dim();
    let r = rho(&setup.checked, &setup.spec, &run.states, n);
    let mean = run.step_ms.iter().sum::<f64>() / run.step_ms.len().max(1) as f64;
    let max = run.step_ms.iter().cloned().fold(0.0, f64::max);
    let real_time = setup.scenario.mpc.steps as f64 * setup.dt * 1e3;
    if let Some(dir) = out {
        let title = format!(
            "{} closed loop, {}: {} steps, rho = {r:.3}",
            setup.spec.name,
            setup.semiring.as_str(),
            setup.scenario.mpc.steps
        );
        write_out(dir, path, &setup, &run.states, &run.controls, &title)?;
    }
    if json {
        let j = crate::scenario::closed_summary(&setup, &run, wall_ms, r);
        print_stdout(&format!("{j}\n"))
    } else {
        print_stdout(&format!(
            "{} closed loop ({}, {} alphabet, {} steps, horizon {}, {} updates a step): {}\n  robustness {}, weight {}\n  {:.3} ms per control step (max {:.3}), {:.1} ms in all for {:.1} s of motion ({:.1}x real time)\n{}",
            setup.spec.name,
            setup.semiring.as_str(),
            setup.spec.automaton.alphabet().name(),
            setup.scenario.mpc.steps,
            setup.scenario.mpc.horizon,
            setup.scenario.mpc.iterations,
            if run.satisfied { "satisfied" } else { "not satisfied" },
            rounded(r),
            rounded(run.weight),
            mean,
            max,
            wall_ms,
            real_time / 1e3,
            real_time / wall_ms.max(1e-9),
            if run.held > 0 { format!("  held at rest for {} steps, the spec satisfied (`[mpc] satisfied`)\n", run.held) } else { String::new() }
        ))
    }
}
