//! The `specc` command line (README.md, docs/scenarios.md): argument parsing with clap,
//! one function per subcommand, diagnostics on stderr, exit status 0 (job done),
//! 1 (bad input) or 2 (bad command line).

mod bench;
mod bench_milp;
mod bench_run;
mod bench_table;
mod compile;
mod monitor;
mod output;
mod picture;
mod plan;
mod sweep;
mod trace;

pub use crate::syntax::{emit, render};

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::automaton::{Alphabet, CompileOptions};
use crate::logic::{CheckOptions, Program};
use crate::semiring::SemiringName;

// clap turns doc comments into help text, and the help text is a contract (cli.md),
// so the argument types below keep theirs to what `--help` shows.
// The command line, as clap parses it.
#[allow(missing_docs)]
#[derive(Parser, Debug)]
#[command(name = "specc", version, about = "Compile temporal-logic specs into automata and plan with them")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// How a spec file is checked: `--param`, `--max-expanded` and `--max-depth`, for
/// every command that reads one.
#[derive(clap::Args, Debug)]
pub struct CheckArgs {
    /// Override a `param` of the file: NAME=VALUE.
    #[arg(long = "param", value_name = "NAME=VALUE", value_parser = parse_param)]
    params: Vec<(String, f64)>,
    /// Nodes checking may build: the text's, each name one node, and what it writes
    /// out per pred and spec (E0403).
    #[arg(long, value_name = "NODES", default_value_t = crate::logic::DEFAULT_MAX_EXPANDED)]
    max_expanded: u64,
    /// Levels an item may nest with every name replaced by its definition (E0404).
    #[arg(long, value_name = "LEVELS", default_value_t = crate::logic::DEFAULT_MAX_DEPTH)]
    max_depth: u64,
}

impl CheckArgs {
    fn options(self) -> CheckOptions {
        CheckOptions { params: self.params, max_expanded: self.max_expanded, max_depth: self.max_depth }
    }
}

#[allow(missing_docs)]
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Parse and check a spec file (exit 0 when it is well formed, 1 otherwise).
    #[command(after_help = "Example:\n  specc check examples/phi1.spec --param r=0.3")]
    Check {
        /// The spec file (docs/language.md).
        file: PathBuf,
        #[command(flatten)]
        check: CheckArgs,
        /// Print a JSON summary on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Compile specs into minimal symbolic automata.
    #[command(
        after_help = "Examples:\n  specc compile examples/phi1.spec                      # the listing, guards by name\n  specc compile examples/phi1.spec -o phi1.json         # what a planner loads\n  specc compile examples/phi2.spec --emit dot | dot -Tsvg > phi2.svg"
    )]
    Compile {
        /// The spec file (docs/language.md).
        file: PathBuf,
        /// Compile only this spec (default: every spec of the file).
        #[arg(long)]
        spec: Option<String>,
        #[command(flatten)]
        check: CheckArgs,
        /// Output format (default: json when -o ends in .json or with --json, else text).
        #[arg(long, value_enum)]
        emit: Option<Emit>,
        /// The same as `--emit json`.
        #[arg(long)]
        json: bool,
        /// Write here instead of stdout.
        #[arg(short = 'o', long = "output", value_name = "OUT")]
        output: Option<PathBuf>,
        /// Stop the construction beyond this many states.
        #[arg(long, default_value_t = 100_000)]
        max_states: usize,
        /// Stop the construction beyond this many transitions.
        #[arg(long, default_value_t = 2_000_000)]
        max_transitions: usize,
        /// Stop beyond this many decision-diagram nodes (what bounds the memory).
        #[arg(long, value_name = "NODES", default_value_t = 5_000_000)]
        max_nodes: usize,
        /// List a guard's prime implicants up to this many; past it the guard is kept
        /// factored (an and/or tree).
        #[arg(long, value_name = "PRIMES", default_value_t = crate::automaton::FACTOR_PAST_PRIMES)]
        max_primes: usize,
        /// Refuse a spec with more atomic predicates than this.
        #[arg(long, value_name = "PREDICATES", default_value_t = 10_000)]
        max_predicates: usize,
        /// Refuse an output longer than this many bytes (E0702), before writing it.
        #[arg(long, value_name = "BYTES", default_value_t = compile::DEFAULT_MAX_OUTPUT_BYTES)]
        max_output_bytes: usize,
        /// `realisable`: letters no state can give are left out (default);
        /// `independent`: predicates are independent propositions, as in the paper.
        #[arg(long, value_name = "ALPHABET", value_parser = parse_alphabet)]
        alphabet: Option<Alphabet>,
    },
    /// Monitor a trace: verdict, STL robustness and automaton weight.
    #[command(
        after_help = "Example:\n  specc plan examples/phi1.toml --out out/phi1\n  specc monitor examples/phi1.spec --trace out/phi1/trajectory.csv --explain"
    )]
    Monitor {
        /// The spec file (docs/language.md).
        file: PathBuf,
        /// The spec to monitor (may be left out when the file has one).
        #[arg(long)]
        spec: Option<String>,
        /// CSV: a header naming state components, then one row per step.
        #[arg(long)]
        trace: PathBuf,
        #[command(flatten)]
        check: CheckArgs,
        /// boolean, max-min, max-plus or soft-max-plus.
        #[arg(long, default_value = "max-plus", value_parser = parse_semiring)]
        semiring: SemiringName,
        /// Count a predicate as holding only where mu >= MARGIN (the weight's margin).
        #[arg(long, default_value_t = 0.0)]
        margin: f64,
        /// Temperature of soft-max-plus.
        #[arg(long, default_value_t = 0.05)]
        tau: f64,
        /// Print one JSON object on stdout (with --explain, the run's states).
        #[arg(long)]
        json: bool,
        /// Show the run through the automaton step by step.
        #[arg(long)]
        explain: bool,
        /// realisable (default) or independent.
        #[arg(long, value_name = "ALPHABET", value_parser = parse_alphabet)]
        alphabet: Option<Alphabet>,
    },
    /// Plan open loop on a scenario (paper Alg. 1).
    #[command(
        after_help = "Example:\n  specc plan examples/phi2.toml --out out/phi2   # t*, plan, trajectory.csv and .svg"
    )]
    Plan {
        /// The scenario file (docs/scenarios.md): spec, model, horizon, optimiser.
        scenario: PathBuf,
        /// Print one JSON object on stdout: the outcome, the weights, the trajectory.
        #[arg(long)]
        json: bool,
        /// Write trajectory.csv and trajectory.svg here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// realisable or independent (default: the scenario's `objective.alphabet`,
        /// else realisable).
        #[arg(long, value_name = "ALPHABET", value_parser = parse_alphabet)]
        alphabet: Option<Alphabet>,
        /// Plan with the MILP baseline instead (affine models, piecewise-linear
        /// predicates), giving its solver at most SECONDS (docs/baselines.md).
        #[arg(long, value_name = "SECONDS")]
        milp: Option<f64>,
    },
    /// Run receding-horizon control on a scenario (paper Alg. 2).
    #[command(after_help = "Example:\n  specc mpc examples/phi1-mpc.toml --out out/phi1-mpc")]
    Mpc {
        /// The scenario file (docs/scenarios.md) with its `[mpc]` table.
        scenario: PathBuf,
        /// Print one JSON object on stdout: the outcome, step times, the trajectory.
        #[arg(long)]
        json: bool,
        /// Write trajectory.csv and trajectory.svg here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// realisable or independent (default: the scenario's `objective.alphabet`,
        /// else realisable).
        #[arg(long, value_name = "ALPHABET", value_parser = parse_alphabet)]
        alphabet: Option<Alphabet>,
    },
    /// Plan one scenario from a grid of initial states, in parallel, and summarise.
    #[command(
        after_help = "Example:\n  specc sweep examples/phi1.toml --x0-grid x=-2:2:20 --x0-grid y=-2:2:20 --out out/sweep"
    )]
    Sweep {
        /// The scenario file (docs/scenarios.md) whose x0 the grid replaces.
        scenario: PathBuf,
        /// A grid axis over one state component: NAME=LO:HI:COUNT (repeat for more axes;
        /// the other components keep the scenario's x0).
        #[arg(long = "x0-grid", value_name = "NAME=LO:HI:COUNT", value_parser = sweep::parse_axis, required = true)]
        axes: Vec<sweep::Axis>,
        /// Print the summary and every point as one JSON object.
        #[arg(long)]
        json: bool,
        /// Write sweep.svg, the grid coloured by outcome, here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// realisable or independent (default: the scenario's `objective.alphabet`).
        #[arg(long, value_name = "ALPHABET", value_parser = parse_alphabet)]
        alphabet: Option<Alphabet>,
    },
    /// Reproduce the paper's Table I: every method on every benchmark scene.
    #[command(after_help = "Examples:\n  specc bench --quick\n  specc bench --filter phi1/open --json")]
    Bench {
        /// Print every cell as one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// Shorter closed loops and solver budgets (under a minute).
        #[arg(long)]
        quick: bool,
        /// Run only the cells whose SCENE/LOOP/METHOD contains this, e.g. `phi1/open/milp`.
        #[arg(long)]
        filter: Option<String>,
        /// One alphabet for both tables (default: independent at the paper's
        /// settings, realisable at specc's).
        #[arg(long, value_name = "ALPHABET", value_parser = parse_alphabet)]
        alphabet: Option<Alphabet>,
    },
}

fn parse_alphabet(s: &str) -> Result<Alphabet, crate::automaton::UnknownAlphabet> {
    s.parse()
}

fn parse_semiring(s: &str) -> Result<SemiringName, crate::semiring::UnknownSemiring> {
    s.parse()
}

#[allow(missing_docs)]
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Emit {
    Json,
    Dot,
    Hoa,
    Text,
}

pub(crate) fn parse_param(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s.split_once('=').ok_or_else(|| format!("`{s}` is not NAME=VALUE"))?;
    let v: f64 = value.trim().parse().map_err(|_| format!("`{value}` is not a number"))?;
    if !v.is_finite() {
        return Err(format!("`{value}` is not a finite number"));
    }
    Ok((name.trim().to_string(), v))
}

/// Bad input, already reported on stderr: the command exits with status 1.
#[derive(Debug)]
pub struct Reported;

/// Runs one command line; the exit status follows cli.md.
pub fn run(cli: Cli) -> ExitCode {
    let result = match cli.command {
        Command::Check { file, check, json } => cmd_check(&file, check.options(), json),
        Command::Compile {
            file,
            spec,
            check,
            emit,
            json,
            output,
            max_states,
            max_transitions,
            max_nodes,
            max_primes,
            max_predicates,
            max_output_bytes,
            alphabet,
        } => {
            let emit = if json && emit.is_none() { Some(Emit::Json) } else { emit };
            let options = CompileOptions {
                max_states,
                max_transitions,
                max_nodes,
                max_primes,
                max_predicates,
                alphabet: alphabet.unwrap_or_default(),
            };
            let out = compile::Output { path: output.as_deref(), emit, max_bytes: max_output_bytes };
            compile::run(&file, spec.as_deref(), check.options(), out, &options)
        }
        Command::Monitor { file, spec, trace, check, semiring, margin, tau, json, explain, alphabet } => {
            monitor::run(monitor::MonitorArgs {
                file: &file,
                spec: spec.as_deref(),
                trace: &trace,
                check: check.options(),
                semiring,
                margin,
                tau,
                json,
                explain,
                alphabet: alphabet.unwrap_or_default(),
            })
        }
        Command::Plan { scenario, json, out, alphabet, milp: None } => {
            plan::plan(&scenario, json, out.as_deref(), alphabet)
        }
        Command::Plan { scenario, json, out, alphabet, milp: Some(limit) } => {
            plan::plan_milp(&scenario, json, out.as_deref(), alphabet, limit)
        }
        Command::Mpc { scenario, json, out, alphabet } => plan::closed(&scenario, json, out.as_deref(), alphabet),
        Command::Sweep { scenario, axes, json, out, alphabet } => {
            sweep::run(&scenario, &axes, json, out.as_deref(), alphabet)
        }
        Command::Bench { json, quick, filter, alphabet } => bench::run(json, quick, filter.as_deref(), alphabet),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Reported) => ExitCode::from(1),
    }
}

/// Writes to stdout; a closed pipe (`specc ... | head`) ends the output quietly.
pub(crate) fn print_stdout(text: &str) -> Result<(), Reported> {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => {
            eprintln!("error: cannot write to stdout: {e}");
            Err(Reported)
        }
    }
}

/// Bytes read of a trace at most: ten million rows fit.
pub(crate) const MAX_TRACE_BYTES: u64 = 1 << 30;

impl From<crate::scenario::ScenarioError> for Reported {
    fn from(e: crate::scenario::ScenarioError) -> Reported {
        report(e)
    }
}

/// Prints a scenario-layer error (spec diagnostics in colour on a terminal).
pub(crate) fn report(e: crate::scenario::ScenarioError) -> Reported {
    match e.diagnostics() {
        Some((file, source, diagnostics)) => emit(file, source, diagnostics),
        None => eprintln!("{e}"),
    }
    Reported
}

/// Reads a spec or scenario file as UTF-8 text (`scenario::read_text`).
pub(crate) fn read_text(path: &Path) -> Result<String, Reported> {
    crate::scenario::read_text(path).map_err(report)
}

/// A spec file's name and text, kept so that later stages can point into it.
pub(crate) struct SpecSource<'a> {
    pub name: &'a str,
    pub text: &'a str,
}

/// A checked spec file with the text it was checked from.
pub(crate) struct LoadedFile {
    pub name: String,
    pub text: String,
    pub program: Program,
}

impl LoadedFile {
    pub fn source(&self) -> SpecSource<'_> {
        SpecSource { name: &self.name, text: &self.text }
    }
}

/// Parses and checks a spec file, reporting every diagnostic.
pub(crate) fn load_program(path: &Path, options: &CheckOptions) -> Result<LoadedFile, Reported> {
    let text = read_text(path)?;
    let name = path.display().to_string();
    let program = program_from_source(&name, &text, options)?;
    Ok(LoadedFile { name, text, program })
}

/// Parses and checks `source`, reporting diagnostics against the file `name`.
pub(crate) fn program_from_source(name: &str, source: &str, options: &CheckOptions) -> Result<Program, Reported> {
    crate::scenario::check_source(name, source, options).map_err(report)
}

fn cmd_check(path: &Path, options: CheckOptions, json: bool) -> Result<(), Reported> {
    let program = load_program(path, &options)?.program;
    if json {
        let specs: Vec<serde_json::Value> = program
            .specs
            .iter()
            .map(|s| serde_json::json!({"name": s.name, "predicates": s.predicates.len()}))
            .collect();
        print_stdout(&format!("{}\n", serde_json::json!({"ok": true, "state": program.state, "specs": specs})))
    } else {
        let mut text = String::new();
        for s in &program.specs {
            text.push_str(&format!("spec {}: {} predicate(s)\n", s.name, s.predicates.len()));
        }
        text.push_str(&format!("{}: ok\n", path.display()));
        print_stdout(&text)
    }
}

#[cfg(test)]
mod help_tests {
    use clap::CommandFactory;

    /// `--help` teaches: every argument says what it is, every subcommand shows a use.
    #[test]
    fn every_argument_is_described_and_every_subcommand_has_an_example() {
        for sub in super::Cli::command().get_subcommands() {
            let example = sub.get_after_help().map(|h| h.to_string()).unwrap_or_default();
            assert!(example.contains(&format!("specc {}", sub.get_name())), "{}: no example", sub.get_name());
            for arg in sub.get_arguments().filter(|a| !matches!(a.get_id().as_str(), "help" | "version")) {
                assert!(arg.get_help().is_some(), "{} {}: no description", sub.get_name(), arg.get_id());
            }
        }
    }
}
