//! The scenario file's TOML layout (docs/scenarios.md), read with serde. Unknown keys
//! are errors that name the key; every error names the file, line and column.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::{read_text, ScenarioError};

/// A scenario file as written: one field per TOML table, defaults filled in.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// `[spec]`: which spec to plan for.
    pub spec: SpecSection,
    /// `[model]`: the robot and where it starts.
    pub model: ModelSection,
    /// `[objective]`: the semiring and its settings.
    #[serde(default)]
    pub objective: ObjectiveSection,
    /// `[optimizer]`: the gradient method and the portfolio of starts.
    #[serde(default)]
    pub optimizer: OptimizerSection,
    /// `[plan]`: the open loop (`specc plan`).
    #[serde(default)]
    pub plan: PlanSection,
    /// `[mpc]`: the closed loop (`specc mpc`).
    #[serde(default)]
    pub mpc: MpcSection,
    /// `[environment]`: what really moves in closed loop (the ACC lead car).
    #[serde(default)]
    pub environment: Option<EnvironmentSection>,
}

/// `[spec]`.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct SpecSection {
    /// The spec file, relative to the scenario file.
    pub file: PathBuf,
    /// The spec to plan for; needed when the file has several.
    pub name: Option<String>,
    /// Values for the file's `param`s, as `--param` would give them.
    #[serde(default)]
    pub params: std::collections::BTreeMap<String, f64>,
}

/// `[model]`.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct ModelSection {
    /// A built-in model's name (`dynamics::BUILTIN`).
    pub dynamics: String,
    /// The time step in seconds; 0.1 when absent (0.01 for `acc`).
    pub dt: Option<f64>,
    /// The initial state.
    pub x0: Vec<f64>,
    /// Lower control bounds, one per control; unbounded when absent.
    #[serde(default, deserialize_with = "bounds")]
    pub u_min: Option<Vec<f64>>,
    /// Upper control bounds, one per control.
    #[serde(default, deserialize_with = "bounds")]
    pub u_max: Option<Vec<f64>>,
    /// The workspace: `G (x_min <= x <= x_max)` joins the spec (docs/planning.md).
    #[serde(default, deserialize_with = "bounds")]
    pub x_min: Option<Vec<f64>>,
    /// The workspace's upper corner (with `x_min`).
    #[serde(default, deserialize_with = "bounds")]
    pub x_max: Option<Vec<f64>>,
    /// The bicycle's wheelbase, metres (`dynamics::DEFAULT_WHEELBASE` when absent).
    pub wheelbase: Option<f64>,
    /// The linear model's A (n x n), as rows.
    #[serde(rename = "A")]
    pub a: Option<Vec<Vec<f64>>>,
    /// The linear model's B (n x m), as rows.
    #[serde(rename = "B")]
    pub b: Option<Vec<Vec<f64>>>,
    /// The linear model's drift c (n entries).
    pub c: Option<Vec<f64>>,
}

/// A bound as TOML writes it (a float, `inf` and `-inf` included) or as JSON must (a
/// number, or the text "inf", "-inf", "+inf": JSON has no infinity, and a Python
/// scenario dict says `float("inf")`).
#[derive(Deserialize)]
#[serde(untagged)]
enum Bound {
    Number(f64),
    Text(String),
}

fn bounds<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Vec<f64>>, D::Error> {
    let Some(list) = Option::<Vec<Bound>>::deserialize(d)? else { return Ok(None) };
    list.into_iter()
        .map(|b| match b {
            Bound::Number(v) => Ok(v),
            Bound::Text(t) => match t.trim() {
                "inf" | "+inf" | "Infinity" => Ok(f64::INFINITY),
                "-inf" | "-Infinity" => Ok(f64::NEG_INFINITY),
                other => Err(serde::de::Error::custom(format!(
                    "`{other}` is not a bound: a number, or \"inf\" / \"-inf\" for no bound on that side"
                ))),
            },
        })
        .collect::<Result<Vec<f64>, D::Error>>()
        .map(Some)
}

fn default_semiring() -> String {
    "max-plus".into()
}
fn default_tau() -> f64 {
    0.05
}

/// `[objective]`.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct ObjectiveSection {
    /// "max-plus" (default), "soft-max-plus", "max-min" or "boolean".
    #[serde(default = "default_semiring")]
    pub semiring: String,
    /// Soft-max-plus temperature.
    #[serde(default = "default_tau")]
    pub tau: f64,
    /// The margin m >= 0 of semantics.md section 2.
    #[serde(default)]
    pub margin: f64,
    /// "realisable" (default) or "independent" (semantics.md section 1).
    pub alphabet: Option<String>,
}

impl Default for ObjectiveSection {
    fn default() -> Self {
        ObjectiveSection { semiring: default_semiring(), tau: default_tau(), margin: 0.0, alphabet: None }
    }
}

fn default_method() -> String {
    "adam".into()
}
fn default_lr() -> f64 {
    0.05
}
fn default_iterations() -> usize {
    1400
}
fn default_init() -> String {
    "zero".into()
}

/// `[optimizer]`.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct OptimizerSection {
    /// "adam" (default), "adam-normalized" or "gradient".
    #[serde(default = "default_method")]
    pub method: String,
    /// The step size.
    #[serde(default = "default_lr")]
    pub learning_rate: f64,
    /// Iterations of one open-loop solve at most.
    #[serde(default = "default_iterations")]
    pub iterations: usize,
    /// The first start's controls: "zero" or "noise" (from `seed`).
    #[serde(default = "default_init")]
    pub init: String,
    /// Seed of the random starts.
    #[serde(default)]
    pub seed: u64,
    /// `specc plan`: starts of the portfolio (1: the paper's Alg. 1, `init` alone).
    #[serde(default = "default_starts")]
    pub starts: usize,
    /// Worker threads of the portfolio; 0 for one per core.
    #[serde(default)]
    pub threads: usize,
    /// Seconds after which the portfolio begins no further start.
    #[serde(default = "default_budget_s")]
    pub budget_s: f64,
}

fn default_starts() -> usize {
    8
}
fn default_budget_s() -> f64 {
    10.0
}

impl Default for OptimizerSection {
    fn default() -> Self {
        OptimizerSection {
            method: default_method(),
            learning_rate: default_lr(),
            iterations: default_iterations(),
            init: default_init(),
            seed: 0,
            starts: default_starts(),
            threads: 0,
            budget_s: default_budget_s(),
        }
    }
}

fn default_horizon() -> usize {
    50
}
fn default_after() -> String {
    "stop".into()
}
fn default_after_margin() -> f64 {
    0.05
}
fn default_effort() -> f64 {
    0.01
}
fn default_plateau_tau() -> f64 {
    0.05
}

/// `[plan]`.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct PlanSection {
    /// Steps H of the open-loop plan.
    #[serde(default = "default_horizon")]
    pub horizon: usize,
    /// "stop", "margin", "effort" or "robustness": what to do after the first accepted
    /// rollout.
    #[serde(default = "default_after")]
    pub after: String,
    /// The margin `after = "margin"` climbs to.
    #[serde(default = "default_after_margin")]
    pub after_margin: f64,
    /// Weight of the control effort `after = "effort"` lowers.
    #[serde(default = "default_effort")]
    pub effort_weight: f64,
    /// Leave a zero-gradient plateau with soft-max-plus steps at this temperature;
    /// 0 turns it off (the paper's plain Alg. 1).
    #[serde(default = "default_plateau_tau")]
    pub plateau_tau: f64,
}

impl Default for PlanSection {
    fn default() -> Self {
        PlanSection {
            horizon: default_horizon(),
            after: default_after(),
            after_margin: default_after_margin(),
            effort_weight: default_effort(),
            plateau_tau: default_plateau_tau(),
        }
    }
}

fn default_steps() -> usize {
    50
}
fn default_mpc_horizon() -> usize {
    15
}
fn default_mpc_iterations() -> usize {
    30
}

/// `[mpc]`.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct MpcSection {
    /// Closed-loop steps.
    #[serde(default = "default_steps")]
    pub steps: usize,
    /// Steps each solve looks ahead.
    #[serde(default = "default_mpc_horizon")]
    pub horizon: usize,
    /// Iterations of each solve.
    #[serde(default = "default_mpc_iterations")]
    pub iterations: usize,
    /// "run-all" (every iteration of each solve, the paper's Alg. 2) or "robustness".
    #[serde(default = "default_mpc_after")]
    pub after: String,
    /// "hold" (the model's rest once the spec stays satisfied) or "continue".
    #[serde(default = "default_mpc_satisfied")]
    pub satisfied: String,
}

fn default_mpc_satisfied() -> String {
    "hold".into()
}

fn default_mpc_after() -> String {
    "run-all".into()
}

impl Default for MpcSection {
    fn default() -> Self {
        MpcSection {
            steps: default_steps(),
            horizon: default_mpc_horizon(),
            iterations: default_mpc_iterations(),
            after: default_mpc_after(),
            satisfied: default_mpc_satisfied(),
        }
    }
}

/// `[environment]`.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentSection {
    /// (time s, speed m/s) points of the lead car's speed.
    pub lead_speed: Vec<(f64, f64)>,
}

/// Line and column (1-based) of a byte offset.
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
    (line, column)
}

/// Reads and parses a scenario; `Ok((scenario, text))`.
pub fn load(path: &Path) -> Result<(Scenario, String), ScenarioError> {
    let text = read_text(path)?;
    Ok((parse(path, &text)?, text))
}

/// Reads the TOML `text` of the scenario file `path` (named in its errors).
pub fn parse(path: &Path, text: &str) -> Result<Scenario, ScenarioError> {
    toml::from_str::<Scenario>(text).map_err(|e| {
        let (line, column) = e.span().map(|s| line_column(text, s.start)).unwrap_or((1, 1));
        ScenarioError::message(format!("error[E0601]: {}:{line}:{column}: {}", path.display(), e.message()))
    })
}

/// Reports a bad value at the line of `key` (the first line that starts with it).
pub fn bad_value(path: &Path, text: &str, key: &str, message: String) -> ScenarioError {
    // `mpc.horizon` is `horizon` under `[mpc]`; a plain key is the first of its name.
    let (table, leaf) = match key.split_once('.') {
        Some((table, leaf)) => (Some(table), leaf),
        None => (None, key),
    };
    let mut current: Option<&str> = None;
    let mut offset = None;
    let mut start = 0;
    // Lines with their endings, so that CRLF files count every byte.
    for line in text.split_inclusive('\n') {
        let body = line.trim_start();
        if let Some(header) = body.strip_prefix('[') {
            current = header.split(']').next().map(str::trim);
        } else if (table.is_none() || current == table)
            && body.starts_with(leaf)
            && body[leaf.len()..].trim_start().starts_with('=')
        {
            offset = Some(start + (line.len() - body.len()));
            break;
        }
        start += line.len();
    }
    let (line, column) = line_column(text, offset.unwrap_or(0));
    ScenarioError::message(format!("error[E0602]: {}:{line}:{column}: `{leaf}`: {message}", path.display()))
}
