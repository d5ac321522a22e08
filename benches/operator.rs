//! Weight plus gradient of the matrix operator (docs/performance.md): phi1 at H = 50,
//! phi2 at H = 80 (under both alphabets), ACC at H = 250, phi1 as H grows to 5000,
//! rooms of n box obstacles at H = 100 (factored guards: linear in n), and the monitor
//! on 10^6 samples of phi1; and batches of 1 024 random walks of phi1 (H = 50) in
//! lanes, one thread.

#[path = "common/rooms.rs"]
mod rooms;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use specc::automaton::{Alphabet, CompileOptions, CompiledSpec};
use specc::logic::CheckOptions;
use specc::operator::MatrixOperator;
use specc::semiring::{MaxPlus, SoftMaxPlus};
use std::hint::black_box;

fn load(name: &str) -> (specc::logic::Program, CompiledSpec) {
    load_over(name, Alphabet::Realisable)
}

fn load_over(name: &str, alphabet: Alphabet) -> (specc::logic::Program, CompiledSpec) {
    let src = std::fs::read_to_string(format!("{}/examples/{name}.spec", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let program = specc::check_str(&src, &CheckOptions::default()).unwrap();
    let options = CompileOptions { alphabet, ..CompileOptions::default() };
    let spec = specc::automaton::compile_program(&program, &options).unwrap().remove(0);
    (program, spec)
}

/// A wandering trajectory of `n` states with `dim` components.
fn trajectory(n: usize, dim: usize) -> Vec<f64> {
    (0..n)
        .flat_map(|t| {
            (0..dim).map(move |k| {
                -1.0 + 2.0 * ((t as f64 * 0.37 + k as f64 * 1.3).sin() * 0.5 + 0.5) * (t as f64 / n as f64)
            })
        })
        .collect()
}

fn weight_gradient(c: &mut Criterion) {
    let mut g = c.benchmark_group("weight_gradient");
    for ((name, h), alphabet) in
        [("phi1", 50), ("phi2", 80)].into_iter().flat_map(|s| [(s, Alphabet::Realisable), (s, Alphabet::Independent)])
    {
        let (_, spec) = load_over(name, alphabet);
        let name = match alphabet {
            Alphabet::Realisable => name.to_string(),
            Alphabet::Independent => format!("{name}-independent"),
        };
        let dim = spec.state.len();
        let xs = trajectory(h + 1, dim);
        let op = MatrixOperator::new(&spec, MaxPlus, 0.0);
        let mut ws = op.workspace();
        let q = op.initial_weights();
        let mut grad = vec![0.0; xs.len()];
        g.bench_function(format!("{name}/max-plus/H={h}"), |b| {
            b.iter(|| op.weight_gradient(&q, black_box(&xs), &mut ws, &mut grad))
        });
        let soft = MatrixOperator::new(&spec, SoftMaxPlus { tau: 0.05 }, 0.0);
        g.bench_function(format!("{name}/soft-max-plus/H={h}"), |b| {
            b.iter(|| soft.weight_gradient(&q, black_box(&xs), &mut ws, &mut grad))
        });
    }
    let (_, acc) = load("acc");
    let xs: Vec<f64> =
        (0..251).flat_map(|t| [t as f64 * 0.15, 15.0 - 0.01 * t as f64, 40.0 - 0.05 * t as f64, 0.0]).collect();
    let op = MatrixOperator::new(&acc, MaxPlus, 0.0);
    let mut ws = op.workspace();
    let mut grad = vec![0.0; xs.len()];
    g.bench_function("acc/max-plus/H=250", |b| {
        b.iter(|| op.weight_gradient(&op.initial_weights(), black_box(&xs), &mut ws, &mut grad))
    });
    g.finish();

    let mut g = c.benchmark_group("horizon");
    let (_, phi1) = load("phi1");
    let op = MatrixOperator::new(&phi1, MaxPlus, 0.0);
    for h in [50usize, 200, 1000, 5000] {
        let xs = trajectory(h + 1, 2);
        let mut ws = op.workspace();
        let mut grad = vec![0.0; xs.len()];
        g.bench_with_input(BenchmarkId::new("phi1/max-plus", h), &h, |b, _| {
            b.iter(|| op.weight_gradient(&op.initial_weights(), black_box(&xs), &mut ws, &mut grad))
        });
    }
    g.finish();
}

fn monitor(c: &mut Criterion) {
    let (program, phi1) = load("phi1");
    let n = 1_000_000;
    let xs = trajectory(n, 2);
    let nnf = program.specs[0].nnf();
    let mu: Vec<Vec<f64>> = phi1.predicates.iter().map(|p| xs.chunks(2).map(|x| p.mu.eval(x)).collect()).collect();
    let mut g = c.benchmark_group("monitor");
    g.sample_size(10);
    g.bench_function("phi1/1e6 samples", |b| b.iter(|| specc::monitor::robustness(black_box(&nnf), &mu, n)));
    g.finish();
}

/// A room's weight plus gradient per planner iteration, H = 100: "outside n boxes" is
/// a factored guard of 4n literals, so the cost grows with n linearly.
fn rooms(c: &mut Criterion) {
    let mut g = c.benchmark_group("room_weight_gradient");
    for n in [4usize, 8, 13, 30, 100] {
        let spec = specc::compile_str(&rooms::room(n), &CheckOptions::default(), &CompileOptions::default())
            .unwrap()
            .remove(0);
        let xs = trajectory(101, 2);
        let op = MatrixOperator::new(&spec, MaxPlus, 0.0);
        let (mut ws, q) = (op.workspace(), op.initial_weights());
        let mut grad = vec![0.0; xs.len()];
        g.bench_with_input(BenchmarkId::new("boxes", n), &n, |b, _| {
            b.iter(|| op.weight_gradient(&q, black_box(&xs), &mut ws, &mut grad))
        });
    }
    g.finish();
}

/// `n` random walks of `steps` states in the plane, one after another: a seeded start in
/// [-1.5, 1.5]^2 and steps of about 0.1, as the Python benchmark draws them.
fn walks(n: usize, steps: usize) -> Vec<f64> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut uniform = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut xs = Vec::with_capacity(n * steps * 2);
    for _ in 0..n {
        let mut at = [-1.5 + 3.0 * uniform(), -1.5 + 3.0 * uniform()];
        for _ in 0..steps {
            for a in &mut at {
                *a += 0.1 * (uniform() + uniform() + uniform() - 1.5) * 2.0;
            }
            xs.extend_from_slice(&at);
        }
    }
    xs
}

fn batches(c: &mut Criterion) {
    let mut g = c.benchmark_group("batch");
    let (_, phi1) = load("phi1");
    let (n, steps) = (1024, 51);
    let xs = walks(n, steps);
    let (mut weights, mut grad) = (vec![0.0; n], vec![0.0; xs.len()]);
    let op = MatrixOperator::new(&phi1, MaxPlus, 0.0);
    let mut ws = op.batch_workspace();
    let q = op.initial_weights();
    g.bench_function("phi1/max-plus/1024xH=50", |b| {
        b.iter(|| op.weight_gradient_batch(&q, black_box(&xs), steps, &mut ws, &mut weights, &mut grad))
    });
    let soft = MatrixOperator::new(&phi1, SoftMaxPlus { tau: 0.1 }, 0.0);
    let mut ws = soft.batch_workspace();
    g.bench_function("phi1/soft-max-plus/1024xH=50", |b| {
        b.iter(|| soft.weight_gradient_batch(&q, black_box(&xs), steps, &mut ws, &mut weights, &mut grad))
    });
    g.finish();
}

criterion_group!(benches, weight_gradient, rooms, monitor, batches);
criterion_main!(benches);
