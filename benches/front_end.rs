//! Parse and check (docs/performance.md): phi1, and a generated 10 000-line file.

use criterion::{criterion_group, criterion_main, Criterion};
use specc::logic::CheckOptions;
use std::hint::black_box;

fn generated(lines: usize) -> String {
    let mut s = String::from("state x, y, theta\nparam r = 0.4\n");
    for i in 0..lines {
        match i % 4 {
            0 => s.push_str(&format!("pred box{i} = x in [{}, {}] & y in [-1.0, {}]\n", i % 7, i % 7 + 1, i % 5)),
            1 => s.push_str(&format!("def d{i} = dist((x, y), ({}, -{})) - r * {}\n", i % 3, i % 11, i % 2 + 1)),
            2 => s.push_str(&format!("pred near{i} = d{} <= 0.5 | abs(theta - {}) < 0.1\n", i - 1, i % 6)),
            _ => s.push_str(&format!(
                "spec s{i} = F[0,{}] (box{} & F near{}) & G !near{} // line {i}\n",
                i % 40 + 1,
                i - 3,
                i - 1,
                i - 1
            )),
        }
    }
    s
}

fn front_end(c: &mut Criterion) {
    let phi1 = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/phi1.spec")).unwrap();
    c.bench_function("check/phi1", |b| {
        b.iter(|| specc::check_str(black_box(&phi1), &CheckOptions::default()).unwrap())
    });
    let big = generated(10_000);
    assert!(specc::check_str(&big, &CheckOptions::default()).is_ok());
    let mut g = c.benchmark_group("check");
    g.sample_size(10);
    g.bench_function("generated/10000 lines", |b| {
        b.iter(|| specc::check_str(black_box(&big), &CheckOptions::default()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, front_end);
criterion_main!(benches);
