//! `specc monitor`: a trace's verdict, STL robustness and automaton weight.

use std::path::Path;

use serde_json::json;

use super::compile::{compile_one, select, warn};
use super::plan::rounded;
use super::trace::read_trace;
use super::{load_program, print_stdout, Reported};
use crate::automaton::{CompiledSpec, StateId};
use crate::monitor::robustness;
use crate::operator::NamedOperator;
use crate::semiring::SemiringName;

pub(crate) struct MonitorArgs<'a> {
    pub file: &'a Path,
    pub spec: Option<&'a str>,
    pub trace: &'a Path,
    pub check: crate::logic::CheckOptions,
    pub semiring: SemiringName,
    pub margin: f64,
    pub tau: f64,
    pub json: bool,
    pub explain: bool,
    pub alphabet: crate::automaton::Alphabet,
}

/// The weight of a trace under a semiring chosen by name.
pub(crate) fn weight_by_name(spec: &CompiledSpec, name: SemiringName, tau: f64, margin: f64, xs: &[f64]) -> f64 {
    let op = NamedOperator::new(spec, name, tau, margin);
    op.weight(&op.initial_weights(), xs, &mut op.workspace())
}

fn finite(v: f64) -> serde_json::Value {
    if v.is_finite() {
        json!(v)
    } else {
        serde_json::Value::Null
    }
}

pub(crate) fn run(args: MonitorArgs) -> Result<(), Reported> {
    if !(args.margin.is_finite() && args.margin >= 0.0 && args.tau.is_finite() && args.tau > 0.0) {
        eprintln!("error: --margin must be a finite number >= 0 and --tau a finite number > 0");
        return Err(Reported);
    }
    let file = load_program(args.file, &args.check)?;
    let program = &file.program;
    let selected = select(program, args.file, args.spec)?;
    if selected.is_empty() {
        eprintln!("error: {} has no spec to monitor (a `spec NAME = ...` item)", args.file.display());
        return Err(Reported);
    }
    if selected.len() != 1 {
        let names: Vec<&str> = selected.iter().map(|s| s.name.as_str()).collect();
        eprintln!("error: {} has several specs ({}); name one with --spec", args.file.display(), names.join(", "));
        return Err(Reported);
    }
    let checked = selected[0];
    let options = crate::automaton::CompileOptions { alphabet: args.alphabet, ..Default::default() };
    let spec = compile_one(&file.source(), program, checked, &options)?;
    warn(&file.source(), program, &[(checked, &spec)]);
    let trace = read_trace(args.trace, &spec.state)?;
    let dim = spec.state.len();
    let n = trace.steps;
    if let Some(u) = spec.undefined_value(&trace.values) {
        eprintln!("error: {}: {u} (docs/runtime.md)", args.trace.display());
        return Err(Reported);
    }
    let mu: Vec<Vec<f64>> =
        spec.predicates.iter().map(|p| (0..n).map(|t| p.mu.eval(&trace.values[t * dim..(t + 1) * dim])).collect()).collect();
    let rho = robustness(&checked.nnf(), &mu, n)[0];
    let weight = weight_by_name(&spec, args.semiring, args.tau, args.margin, &trace.values);
    // The run, step by step: the state after reading x_t (None = rejecting sink).
    let mut run: Vec<Option<u32>> = Vec::with_capacity(n);
    let mut state = Some(spec.automaton.initial());
    #[allow(clippy::needless_range_loop)] // t picks a column of every predicate's row
    for t in 0..n {
        state = state.and_then(|s| spec.automaton.step(s, &|i| mu[i][t] >= 0.0));
        run.push(state.map(|s| s.0));
    }
    let accepted = state.is_some_and(|s| spec.automaton.is_accepting(s));
    if args.json {
        let mut out = json!({
            "spec": spec.name,
            "accepted": accepted,
            "robustness": finite(rho),
            "weight": finite(weight),
            "semiring": args.semiring.as_str(),
            "margin": args.margin,
            "tau": args.tau,
            "steps": n,
        });
        if args.explain {
            out["run"] = json!(run);
        }
        print_stdout(&format!("{out}\n"))
    } else {
        let mut text = format!(
            "spec {}: {} after {n} steps\n  robustness {}\n  weight ({}, margin {}) {}\n",
            spec.name,
            if accepted { "accepted" } else { "rejected" },
            rounded(rho),
            args.semiring.as_str(),
            args.margin,
            rounded(weight)
        );
        if args.explain {
            text.push_str(&explain(&spec, &mu, &run));
        }
        print_stdout(&text)
    }
}

/// The run step by step in the spec's words: where the sample is (the preds that hold)
/// and the product of the guard that took the automaton on.
fn explain(spec: &CompiledSpec, mu: &[Vec<f64>], run: &[Option<u32>]) -> String {
    let reader = spec.reader();
    let transitions = spec.automaton.transitions();
    let mut text = String::from("  step  state  holds  (guard taken)\n");
    let mut from = Some(spec.automaton.initial());
    for (t, to) in run.iter().enumerate() {
        let holds = |i: usize| mu[i][t] >= 0.0;
        let on = reader.holding(&holds);
        let taken = from.and_then(|f| {
            let (_, _, guard) = transitions.iter().find(|(a, b, _)| *a == f && Some(b.0) == *to)?;
            guard.cover.iter().find(|c| c.iter().all(|l| holds(l.var as usize) == l.positive))
        });
        let why = match (from, taken) {
            (None, _) => "already rejected".to_string(),
            (Some(_), Some(cube)) => reader.product(cube),
            (Some(_), None) => "no guard holds: rejected".to_string(),
        };
        let shown = |s: Option<u32>| s.map_or("sink".to_string(), |s| s.to_string());
        let holds = if on.is_empty() { "-".to_string() } else { on.join(", ") };
        text.push_str(&format!("  {t:>4}  {} -> {}  {holds}  ({why})\n", shown(from.map(|s| s.0)), shown(*to)));
        from = to.map(StateId);
    }
    text
}
