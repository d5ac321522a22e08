//! `specc monitor`: a trace's verdict, STL robustness and automaton weight.

use std::path::Path;

use serde_json::json;

use super::compile::{compile_one, select, warn};
use super::plan::rounded;
use super::trace::{for_each_row, for_each_row_backward};
use super::{load_program, print_stdout, Reported};
use crate::automaton::{CompiledSpec, StateId};
use crate::monitor::{robustness, Backward};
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

fn finite(v: f64) -> serde_json::Value {
    if v.is_finite() {
        json!(v)
    } else {
        serde_json::Value::Null
    }
}

/// What --explain may keep of a trace's predicate values, bytes.
const EXPLAIN_BYTES: usize = 2 << 30;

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
    // One pass over the rows, the trace never held: the automaton's state and the
    // operator's weight vector (its memoised step). Robustness goes backward in time,
    // so a second pass reads the rows again, last block first, through the monitor's
    // backward evaluator: memory bounded whatever the trace's length. A trace that
    // cannot be read twice (a pipe) is copied to a temporary file as it is read, and
    // the second pass reads the copy. --explain (which prints every step) keeps each
    // predicate's value per step instead, k numbers a step, within EXPLAIN_BYTES.
    let keep = args.explain;
    let piped = !keep && !std::fs::metadata(args.trace).is_ok_and(|m| m.is_file());
    let (spool, copy) = if piped {
        let (spool, file) = super::trace::Spool::new()?;
        (Some(spool), Some(file))
    } else {
        (None, None)
    };
    let operator = NamedOperator::new(&spec, args.semiring, args.tau, args.margin);
    let mut ws = operator.workspace();
    let (mut q, mut next) = (operator.initial_weights(), vec![0.0; operator.num_states()]);
    let mut kept: Vec<Vec<f64>> = vec![Vec::new(); if keep { spec.predicates.len() } else { 0 }];
    let mut now = vec![0.0; spec.predicates.len()];
    let tape = spec.tape();
    let mut slots = vec![0.0; tape.slots()];
    let mut run: Vec<Option<u32>> = Vec::new();
    let mut state = Some(spec.automaton.initial());
    let k = spec.predicates.len().max(1);
    let (n, marks) = for_each_row(args.trace, &spec.state, copy, |t, x| {
        if keep && (t + 1).saturating_mul(k).saturating_mul(8) > EXPLAIN_BYTES {
            eprintln!(
                "error[E0501]: {}: --explain keeps every step's {k} predicate values, and past step {t} they pass {} MB; monitor without --explain (memory then stays bounded) or a shorter trace",
                args.trace.display(),
                EXPLAIN_BYTES >> 20
            );
            return Err(Reported);
        }
        tape.eval(x, &mut slots, &mut now);
        if now.iter().any(|v| v.is_nan()) {
            let mut u = spec.undefined_value(x).expect("a predicate is NaN at x, so one has no value");
            u.step = t;
            eprintln!("error: {}: {u} (docs/runtime.md)", args.trace.display());
            return Err(Reported);
        }
        for (row, &v) in kept.iter_mut().zip(&now) {
            row.push(v);
        }
        state = state.and_then(|s| spec.automaton.step(s, &|i| now[i] >= 0.0));
        if args.explain {
            run.push(state.map(StateId::as_u32));
        }
        operator.step(&q, x, &mut ws, &mut next);
        std::mem::swap(&mut q, &mut next);
        Ok(())
    })?;
    let nnf = checked.nnf();
    let rho = if keep {
        robustness(&nnf, &kept, n)[0]
    } else {
        let mut backward = Backward::new(&nnf);
        let mut rho = f64::NAN;
        let again = spool.as_ref().map_or(args.trace, |s| s.path());
        for_each_row_backward(again, &marks, |x| {
            tape.eval(x, &mut slots, &mut now);
            rho = backward.step(&now);
            Ok(())
        })?;
        rho
    };
    let weight = operator.final_weight(&q);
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
            text.push_str(&explain(&spec, &kept, &run));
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
            let (_, _, guard) = transitions.iter().find(|(a, b, _)| *a == f && Some(b.as_u32()) == *to)?;
            guard.product_holding(&holds)
        });
        let why = match (from, taken) {
            (None, _) => "already rejected".to_string(),
            (Some(_), Some(cube)) => reader.product(&cube),
            (Some(_), None) => "no guard holds: rejected".to_string(),
        };
        let shown = |s: Option<u32>| s.map_or("sink".to_string(), |s| s.to_string());
        let holds = if on.is_empty() { "-".to_string() } else { on.join(", ") };
        text.push_str(&format!("  {t:>4}  {} -> {}  {holds}  ({why})\n", shown(from.map(StateId::as_u32)), shown(*to)));
        from = to.and_then(|s| spec.automaton.state(s as usize));
    }
    text
}
