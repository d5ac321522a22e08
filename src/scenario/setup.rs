//! A scenario resolved: its spec checked and compiled (with the workspace joined), its
//! model built, and every number validated before anything runs.

use std::path::{Path, PathBuf};

use super::{bad_value, load, Scenario, ScenarioError};
use crate::automaton::{compile_spec, warnings, Alphabet, CompileOptions, CompiledSpec, UnknownAlphabet};
use crate::dynamics::{build, sized_by_x0, vector, vector_mut, Dynamics, ModelParams};
use crate::logic::{CheckOptions, Program, Spec};
use crate::operator::MatrixOperator;
use crate::planner::mpc::{UnknownWhenSatisfied, WhenSatisfied};
use crate::planner::{After, Cancel, Init, Method};
use crate::semiring::{MaxPlus, SemiringName};
use crate::syntax::Diagnostic;

/// Parses and checks `source` (the file `name`) with `options`.
pub fn check_source(name: &str, source: &str, options: &CheckOptions) -> Result<Program, ScenarioError> {
    // `check_str`, not parse then check: a large file's first piece is checked while
    // the rest still parses, and the diagnostics are the same.
    crate::check_str(source, options).map_err(|e| match e.diagnostics() {
        [] => ScenarioError::message(format!("error: {e}")),
        d => ScenarioError::spec(name, source, d.to_vec()),
    })
}

/// The specs called `name` (one), or all of them; `path` names the file in the error.
pub fn select<'a>(program: &'a Program, path: &Path, name: Option<&str>) -> Result<Vec<&'a Spec>, ScenarioError> {
    match name {
        None => Ok(program.specs.iter().collect()),
        Some(n) => match program.spec(n) {
            Some(s) => Ok(vec![s]),
            None => {
                let names: Vec<&str> = program.specs.iter().map(|s| s.name.as_str()).collect();
                let hint = crate::syntax::closest(n, names.iter().copied())
                    .map(|c| format!(" (did you mean `{c}`?)"))
                    .unwrap_or_default();
                Err(ScenarioError::message(format!(
                    "error: {} has no spec `{n}`{hint}; its specs are: {}",
                    path.display(),
                    names.join(", ")
                )))
            }
        },
    }
}

/// Compiles one checked spec of the file `name` (text `source`); a limit is reported at
/// the spec's item, so the message reads `FILE:LINE:COLUMN` like every other.
pub fn compile_checked(
    name: &str,
    source: &str,
    program: &Program,
    spec: &Spec,
    options: &CompileOptions,
) -> Result<CompiledSpec, ScenarioError> {
    compile_spec(program, spec, options).map_err(|e| {
        let diagnostic = Diagnostic::new("E0701", e.to_string(), spec.span, "the spec compiled here");
        ScenarioError::spec(name, source, vec![diagnostic])
    })
}

/// Joins `G (x_min <= x <= x_max)` to the spec, one predicate per finite bound. The
/// workspace is then part of the task: the automaton weight counts every sample's
/// distance outside it (so the gradient pulls a wandering plan back), and a plan
/// that leaves it is not satisfied. Projecting instead would need states the controls
/// cannot give; a separate penalty would weigh the workspace against the task.
fn keep_in_workspace(spec: &mut Spec, state: &[String], lo: Option<&[f64]>, hi: Option<&[f64]>) {
    use crate::logic::{Expr, Formula, NamedProduct, Predicate, Window};
    use std::sync::Arc;
    let mut atoms = Vec::new();
    for (bounds, below) in [(lo, false), (hi, true)] {
        for (i, &b) in bounds.unwrap_or(&[]).iter().enumerate().filter(|(_, b)| b.is_finite()) {
            let (var, c) = (Arc::new(Expr::Var(i)), Arc::new(Expr::constant(b)));
            let mu = if below { Expr::Sub(c, var) } else { Expr::Sub(var, c) };
            let (holds, fails) = if below { ("<=", ">") } else { (">=", "<") };
            let text = format!("workspace: {} {holds} {b}", state[i]);
            let index = match spec.predicates.iter().position(|p| p.mu == mu) {
                Some(k) => k,
                None => {
                    let (holds, fails) = (format!("{} {holds} {b}", state[i]), format!("{} {fails} {b}", state[i]));
                    spec.predicates.push(Predicate { mu, text, holds, fails, preds: vec!["workspace".into()] });
                    spec.predicates.len() - 1
                }
            };
            atoms.push(Arc::new(Formula::Atom(index)));
        }
    }
    if !atoms.is_empty() {
        let mut literals: Vec<(usize, bool)> =
            atoms.iter().filter_map(|a| if let Formula::Atom(i) = **a { Some((i, true)) } else { None }).collect();
        literals.sort_unstable();
        literals.dedup();
        spec.names.push(NamedProduct { name: "workspace".into(), literals });
        let task = std::mem::replace(&mut spec.formula, Formula::True);
        let always = Formula::Always(Window::ALL, Arc::new(Formula::And(atoms)));
        spec.formula = Formula::And(vec![Arc::new(task), Arc::new(always)]);
    }
}

/// Bytes the portfolio keeps per start besides the workers' buffers: its place in the
/// start list and its outcome (measured: 10^7 starts of a 10-step plan, 2.1 GB).
const BYTES_PER_START: u128 = 256;

/// Bytes a scenario's solves may hold (estimated before they start): 4 GiB.
const MEMORY_LIMIT: u128 = 4 << 30;

/// Everything a scenario resolves to.
pub struct Setup {
    /// The file as read.
    pub scenario: Scenario,
    /// The spec file, checked.
    pub program: Program,
    /// The spec planned for, the workspace joined.
    pub checked: Spec,
    /// It compiled.
    pub spec: CompiledSpec,
    /// The model, at the scenario's `dt`.
    pub dynamics: Box<dyn Dynamics>,
    /// `[objective] semiring`.
    pub semiring: SemiringName,
    /// `[optimizer] method`.
    pub method: Method,
    /// `[optimizer] init` with its seed.
    pub init: Init,
    /// `[plan] after`, with its margin or effort weight.
    pub after: After,
    /// What each MPC solve does (`[mpc] after`).
    pub mpc_after: After,
    /// What the closed loop does once its spec stays satisfied (`[mpc] satisfied`).
    pub mpc_satisfied: WhenSatisfied,
    /// Lower control bounds (-inf where the file gives none).
    pub u_min: Vec<f64>,
    /// Upper control bounds (inf where the file gives none).
    pub u_max: Vec<f64>,
    /// The time step the model runs at.
    pub dt: f64,
    /// The spec's warnings (docs/language.md's W codes), rendered with their place:
    /// the caller shows them (stderr, Python's `warnings`); the run goes on.
    pub warnings: Vec<String>,
    /// The spec's operator under max-plus, built once (for the memory estimate) and
    /// copied under the run's semiring (`MatrixOperator::with_semiring`).
    pub operator: MatrixOperator<MaxPlus>,
    /// Set to stop the scenario's planners early (`planner::Cancel`); never by default.
    pub cancel: Cancel,
}

/// Reads a scenario and everything it names, validating each value.
/// `alphabet` from the command line wins over the scenario's `objective.alphabet`.
pub fn setup(path: &Path, alphabet: Option<Alphabet>) -> Result<Setup, ScenarioError> {
    let (mut scenario, text) = load(path)?;
    if let Some(a) = alphabet {
        scenario.objective.alphabet = Some(a.name().to_string());
    }
    setup_from(path, scenario, &text, &|spec_path| super::read_text(spec_path))
}

/// `setup` of a scenario already read from `path` (its `text`), with the spec file
/// read by `read_spec` (the bench reads the examples built into the binary).
pub fn setup_from(
    path: &Path,
    scenario: Scenario,
    text: &str,
    read_spec: &dyn Fn(&Path) -> Result<String, ScenarioError>,
) -> Result<Setup, ScenarioError> {
    setup_precompiled(path, scenario, text, read_spec, None)
}

/// `setup_from` with the spec's automaton already compiled (by a `Setup` of the same
/// scenario elsewhere: `Setup::spec`, sent as compiled JSON to the processes of a
/// sweep), so that only the cheap checks run again. The compiled spec must be the one
/// this scenario compiles to: same name, state and predicates, or it is refused.
pub fn setup_precompiled(
    path: &Path,
    scenario: Scenario,
    text: &str,
    read_spec: &dyn Fn(&Path) -> Result<String, ScenarioError>,
    compiled: Option<CompiledSpec>,
) -> Result<Setup, ScenarioError> {
    let text = text.to_string();
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("."));
    let spec_path = dir.join(&scenario.spec.file);
    let params: Vec<(String, f64)> = scenario.spec.params.iter().map(|(k, v)| (k.clone(), *v)).collect();
    let source = read_spec(&spec_path)?;
    let spec_name = spec_path.display().to_string();
    let program = check_source(&spec_name, &source, &CheckOptions { params, ..CheckOptions::default() })?;
    let selected = select(&program, &spec_path, scenario.spec.name.as_deref())?;
    if selected.len() != 1 {
        return Err(bad_value(
            path,
            &text,
            "file",
            format!("{} has several specs; name one with `name`", spec_path.display()),
        ));
    }
    let mut checked = selected[0].clone();
    // Every value a user can get wrong is checked before the (possibly long) compile,
    // and every mistake found is reported at once, each at its key and line, as
    // `specc check` reports every error of a spec. Checks that need a value an earlier
    // one refused are skipped.
    let mut errors: Vec<ScenarioError> = Vec::new();
    let mut bad = |key: &str, message: String| errors.push(bad_value(path, &text, key, message));
    let m = &scenario.model;
    let state = &program.state;
    for (key, bound) in [("x_min", &m.x_min), ("x_max", &m.x_max)] {
        if let Some(b) = bound {
            if b.len() != state.len() || b.iter().any(|v| v.is_nan()) {
                bad(key, format!("needs one number per state component ({}), none NaN", state.join(", ")));
            }
        }
    }
    if let (Some(lo), Some(hi)) = (&m.x_min, &m.x_max) {
        let shared = lo.len().min(hi.len()).min(state.len());
        if let Some(i) = (0..shared).find(|&i| lo[i] > hi[i]) {
            bad(
                "x_min",
                format!("is above x_max for `{}` ({} > {}): the workspace would be empty", state[i], lo[i], hi[i]),
            );
        }
    }
    let alphabet = match &scenario.objective.alphabet {
        None => Alphabet::default(),
        Some(name) => name.parse().unwrap_or_else(|e: UnknownAlphabet| {
            bad("alphabet", e.to_string());
            Alphabet::default()
        }),
    };
    let default_dt = if m.dynamics == "acc" { 0.01 } else { 0.1 };
    let dt = m.dt.unwrap_or(default_dt);
    let dt_ok = dt > 0.0 && dt.is_finite();
    if !dt_ok {
        bad("dt", format!("{dt} is not a positive time step"));
    }
    let params = ModelParams {
        name: &m.dynamics,
        dt,
        state_len: m.x0.len(),
        wheelbase: m.wheelbase,
        a: m.a.as_deref(),
        b: m.b.as_deref(),
        c: m.c.as_deref(),
    };
    let dynamics = match build(&params) {
        Ok(d) => Some(d),
        Err(e) => {
            bad(&format!("model.{}", e.key().unwrap_or("dynamics")), e.to_string());
            None
        }
    };
    let x0_finite = m.x0.iter().all(|v| v.is_finite());
    if let Some(v) = m.x0.iter().find(|v| !v.is_finite()) {
        bad("x0", format!("{v} is not a finite number"));
    }
    let (mut u_min, mut u_max) = (Vec::new(), Vec::new());
    let mut model_ok = dynamics.is_some();
    if let Some(dynamics) = &dynamics {
        if m.x0.len() != dynamics.state_dim() {
            let names = dynamics.state_names().join(", ");
            bad("x0", format!("has {} components; the {} model's state is ({names})", m.x0.len(), dynamics.name()));
            model_ok = false;
        } else if state.len() != dynamics.state_dim() {
            // A model sized by x0 (the integrators, `linear`) has the state x0 gives
            // it: the mistake is x0's. A fixed model's state is what it is: the
            // mistake is the choice of model.
            let names = dynamics.state_names().join(", ");
            if sized_by_x0(&m.dynamics) {
                let message = format!(
                    "has {} components, so the {} model's state is ({names}); the spec's state is ({})",
                    m.x0.len(),
                    dynamics.name(),
                    state.join(", ")
                );
                bad("x0", message);
            } else {
                let message = format!(
                    "the spec's state ({}) and the {} model's state ({names}) differ in length",
                    state.join(", "),
                    dynamics.name(),
                );
                bad("dynamics", message);
            }
            model_ok = false;
        }
        let cdim = dynamics.control_dim();
        let mut bound = |key: &str, v: &Option<Vec<f64>>, default: f64| -> Vec<f64> {
            match v {
                None => vec![default; cdim],
                Some(b) if b.len() == cdim => b.clone(),
                Some(b) => {
                    let names = dynamics.control_names().join(", ");
                    bad(
                        key,
                        format!("has {} entries; the {} model has {cdim} controls ({names})", b.len(), dynamics.name()),
                    );
                    model_ok = false;
                    vec![default; cdim]
                }
            }
        };
        u_min = bound("u_min", &m.u_min, f64::NEG_INFINITY);
        u_max = bound("u_max", &m.u_max, f64::INFINITY);
        // Clamping to a NaN bound panics (f64::clamp); +-inf means no bound on that side.
        for (key, b) in [("u_min", &u_min), ("u_max", &u_max)] {
            if b.iter().any(|v| v.is_nan()) {
                bad(key, "NaN is not a bound (leave the key out for none)".into());
                model_ok = false;
            }
        }
        if u_min.iter().zip(&u_max).any(|(a, b)| a > b) {
            bad("u_min", "is above u_max".into());
            model_ok = false;
        }
    }
    let o = &scenario.objective;
    let semiring: SemiringName = o.semiring.parse().unwrap_or_else(|e| {
        bad("semiring", format!("{e}"));
        SemiringName::MaxPlus
    });
    if !(o.tau.is_finite() && o.tau > 0.0) {
        bad("tau", "must be a finite number > 0".into());
    }
    if !(o.margin.is_finite() && o.margin >= 0.0) {
        bad("margin", "must be a finite number >= 0".into());
    }
    let opt = &scenario.optimizer;
    let method = Method::parse(&opt.method).unwrap_or_else(|| {
        let message = format!("unknown method `{}`; use \"adam\", \"adam-normalized\" or \"gradient\"", opt.method);
        bad("method", message);
        Method::Adam
    });
    if !(opt.learning_rate.is_finite() && opt.learning_rate > 0.0) {
        bad("learning_rate", "must be a finite number > 0".into());
    }
    if opt.starts == 0 {
        bad("starts", "must be at least 1 (1 is the configured start alone)".into());
    }
    if !(opt.budget_s.is_finite() && opt.budget_s > 0.0) {
        bad("budget_s", "must be a positive number of seconds".into());
    }
    let init = match opt.init.as_str() {
        "zero" => Init::Zero,
        "noise" => Init::Noise(opt.seed),
        other => {
            bad("init", format!("unknown initialisation `{other}`; use \"zero\" or \"noise\""));
            Init::Zero
        }
    };
    let p = &scenario.plan;
    if !(p.after_margin.is_finite() && p.after_margin >= 0.0) {
        bad("after_margin", "must be a finite number >= 0".into());
    }
    let after = match p.after.as_str() {
        "stop" => After::Stop,
        "margin" => After::Margin(p.after_margin),
        "effort" => After::Effort(p.effort_weight),
        "robustness" => After::Robustness,
        other => {
            bad("plan.after", format!("unknown `{other}`; use \"stop\", \"margin\", \"effort\" or \"robustness\""));
            After::Stop
        }
    };
    let mpc_after = match scenario.mpc.after.as_str() {
        "run-all" => After::RunAll,
        "robustness" => After::Robustness,
        other => {
            bad("mpc.after", format!("unknown `{other}`; use \"run-all\" or \"robustness\""));
            After::RunAll
        }
    };
    let mpc_satisfied: WhenSatisfied = scenario.mpc.satisfied.parse().unwrap_or_else(|e: UnknownWhenSatisfied| {
        bad("mpc.satisfied", e.to_string());
        WhenSatisfied::Hold
    });
    if p.plateau_tau.is_nan() || p.plateau_tau < 0.0 {
        bad("plateau_tau", "must be >= 0 (0 turns plateau escape off)".into());
    }
    if let Some(env) = &scenario.environment {
        if env.lead_speed.iter().any(|(t, v)| !t.is_finite() || !v.is_finite()) {
            bad("lead_speed", "every (time, speed) point must be finite".into());
        }
    }
    for (key, horizon) in [("plan.horizon", p.horizon), ("mpc.horizon", scenario.mpc.horizon)] {
        if horizon == 0 {
            bad(key, "must be at least 1".into());
        }
    }
    // A step so long that the model leaves the numbers within the horizon (`dt =
    // 1e308`): the plan's states would be infinite whatever its weight said.
    if let (Some(dynamics), true, true, true) = (&dynamics, model_ok, dt_ok, x0_finite) {
        'signs: for sign in [1.0, -1.0] {
            let u: Vec<f64> = u_min.iter().zip(&u_max).map(|(lo, hi)| f64::clamp(sign, *lo, *hi)).collect();
            let (mut x, mut next) = (m.x0.clone(), vec![0.0; m.x0.len()]);
            for _ in 0..p.horizon.min(100_000) {
                dynamics.step(vector(&x), vector(&u), vector_mut(&mut next));
                std::mem::swap(&mut x, &mut next);
                if x.iter().any(|v| !v.is_finite()) {
                    let message = format!(
                        "a control of {sign} held for the horizon ({} steps of {dt:e} s) takes the {} model's state past the largest number; a shorter step",
                        p.horizon,
                        dynamics.name()
                    );
                    bad("model.dt", message);
                    break 'signs;
                }
            }
        }
    }
    match errors.len() {
        0 => {}
        1 => return Err(errors.remove(0)),
        _ => {
            let all: Vec<String> = errors.iter().map(|e| e.to_string()).collect();
            return Err(ScenarioError::message(all.join("\n")));
        }
    }
    let dynamics = dynamics.expect("a model that failed to build is an error above");
    let cdim = dynamics.control_dim();
    keep_in_workspace(&mut checked, &program.state, m.x_min.as_deref(), m.x_max.as_deref());
    let options = CompileOptions { alphabet, ..CompileOptions::default() };
    let spec = match compiled {
        None => compile_checked(&spec_name, &source, &program, &checked, &options)?,
        Some(given) => {
            let same = given.name == checked.name
                && given.state == program.state
                && given.predicates.len() == checked.predicates.len()
                && given.predicates.iter().zip(&checked.predicates).all(|(a, b)| a.mu == b.mu)
                && given.automaton.alphabet() == alphabet;
            if !same {
                return Err(ScenarioError::message(format!(
                    "error: the compiled spec `{}` given with the scenario is not what {} compiles to",
                    given.name, spec_name
                )));
            }
            given
        }
    };
    // What the solves will hold, estimated before anything is allocated: per sample,
    // the operator's workspace rows and, for states and controls, the rollout, its
    // adjoint, Adam's two moments and the best plan so far; each portfolio worker
    // holds its own. A weight per iteration and step besides.
    let operator = MatrixOperator::new(&spec, MaxPlus, 0.0);
    let per_sample = (operator.workspace_bytes_per_step() + 8 * 5 * (dynamics.state_dim() + cdim)) as u128;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = if scenario.optimizer.threads == 0 { cores } else { scenario.optimizer.threads };
    let workers = threads.min(scenario.optimizer.starts).max(1) as u128;
    let needs = [
        ("optimizer.iterations", scenario.optimizer.iterations as u128 * 8),
        // The start list and each start's outcome (10^7 starts held 2.1 GB).
        ("optimizer.starts", scenario.optimizer.starts as u128 * BYTES_PER_START),
        ("plan.horizon", p.horizon as u128 * per_sample * workers),
        ("mpc.steps", scenario.mpc.steps as u128 * per_sample),
        // A weight per update of every step's solve.
        ("mpc.iterations", scenario.mpc.steps as u128 * scenario.mpc.iterations as u128 * 8),
        ("mpc.horizon", scenario.mpc.horizon as u128 * per_sample),
    ];
    if let Some((key, bytes)) = needs.into_iter().find(|(_, b)| *b > MEMORY_LIMIT) {
        return Err(bad_value(
            path,
            &text,
            key,
            format!("would need about {} MB, more than the {} MB specc plans in", bytes >> 20, MEMORY_LIMIT >> 20),
        ));
    }
    let found = warnings(&program, &checked, &spec);
    let warnings = if found.is_empty() { Vec::new() } else { vec![crate::syntax::render(&spec_name, &source, &found)] };
    Ok(Setup {
        scenario,
        program,
        checked,
        spec,
        dynamics,
        semiring,
        method,
        init,
        after,
        mpc_after,
        mpc_satisfied,
        u_min,
        u_max,
        dt,
        warnings,
        operator,
        cancel: Cancel::never(),
    })
}
