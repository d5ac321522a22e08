//! One iteration (objective + control gradient through the rollout) of the automaton
//! planner against the STL-gradient baseline on phi1, at H = 50, 200, 1000, 5000, in
//! the same run (docs/performance.md). Both go through `ControlObjective`, so both
//! include the rollout, the predicates' tape and the adjoint.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use specc::automaton::{CompileOptions, CompiledSpec};
use specc::baselines::{Smoothing, StlObjective};
use specc::dynamics::SingleIntegrator;
use specc::logic::CheckOptions;
use specc::planner::{ControlObjective, Objective};
use specc::semiring::MaxPlus;
use std::hint::black_box;

fn phi1() -> (specc::logic::Nnf, CompiledSpec) {
    let src = std::fs::read_to_string(format!("{}/examples/phi1.spec", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let program = specc::check_str(&src, &CheckOptions::default()).unwrap();
    let spec = specc::automaton::compile_program(&program, &CompileOptions::default()).unwrap().remove(0);
    (program.specs[0].nnf(), spec)
}

/// Controls that wander over the scene, so no objective sits on a flat start.
fn controls(h: usize) -> Vec<f64> {
    (0..h).flat_map(|t| [1.5 * (t as f64 * 0.11).cos() + 0.3, 1.5 * (t as f64 * 0.07).sin() + 0.2]).collect()
}

fn iteration(c: &mut Criterion) {
    let (nnf, spec) = phi1();
    let d = SingleIntegrator::planar(0.1);
    let x0 = [-1.0, -1.0];
    let mut g = c.benchmark_group("iteration");
    for h in [50usize, 200, 1000, 5000] {
        let u = controls(h);
        let mut grad = vec![0.0; u.len()];
        let mut automaton = Objective::new(&spec, MaxPlus, 0.0, &d).unwrap();
        let q = automaton.operator.initial_weights();
        let mut memo = automaton.from_memory(&q);
        g.bench_with_input(BenchmarkId::new("phi1/max-plus", h), &h, |b, _| {
            b.iter(|| memo.value_gradient(&x0, black_box(&u), &mut grad))
        });
        for (name, s) in [("stl-gradient", Smoothing::Exact), ("stl-gradient-lse", Smoothing::LogSumExp(0.05))] {
            let mut stl = StlObjective::new(&spec, nnf.clone(), &d, s, h).unwrap();
            g.bench_with_input(BenchmarkId::new(format!("phi1/{name}"), h), &h, |b, _| {
                b.iter(|| stl.value_gradient(&x0, black_box(&u), &mut grad))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, iteration);
criterion_main!(benches);
