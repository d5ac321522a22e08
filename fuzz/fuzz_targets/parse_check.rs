//! Parse and check arbitrary bytes (as text), then compile what checks, under small
//! limits, and monitor each spec over a three-step trace, batch and backward (the
//! formulas are DAGs, and every walk must visit a shared node once): nothing may
//! panic, overflow the stack or hang. Run with
//! `RUSTC_BOOTSTRAP=1 cargo fuzz run parse_check -- -max_total_time=600`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use specc::automaton::{compile_program, CompileOptions};
use specc::logic::{check, CheckOptions};
use specc::monitor::{robustness, Backward};
use specc::syntax::{parse, Limits};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(file) = parse(text, Limits::default()) else { return };
    let Ok(program) = check(&file, text, &CheckOptions::default()) else { return };
    let options = CompileOptions { max_states: 2_000, max_nodes: 2_000_000, ..CompileOptions::default() };
    let _ = compile_program(&program, &options);
    let trace = [0.5, -0.5, 1.0].map(|v| vec![v; program.state.len()]);
    for spec in &program.specs {
        let mu: Vec<Vec<f64>> = spec.predicates.iter().map(|p| trace.iter().map(|x| p.mu.eval(x)).collect()).collect();
        let nnf = spec.nnf();
        let _ = robustness(&nnf, &mu, trace.len());
        let mut backward = Backward::new(&nnf);
        for t in (0..trace.len()).rev() {
            let _ = backward.step(&mu.iter().map(|m| m[t]).collect::<Vec<f64>>());
        }
    }
});
