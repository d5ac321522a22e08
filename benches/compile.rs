//! Compile times (docs/performance.md): the examples and the small specs of the suites
//! where the realisable alphabet costs most, under both alphabets, the growth of
//! `G (a -> F[0,b] c)` and `F G![0,b] a` with b, and rooms of n box obstacles
//! (`F (r1 & F r2) & G !(o1 | ... | on)`, factored guards).

#[path = "common/rooms.rs"]
mod rooms;
use rooms::room;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use specc::automaton::{Alphabet, CompileOptions};
use specc::logic::CheckOptions;
use std::hint::black_box;

fn examples(c: &mut Criterion) {
    let mut g = c.benchmark_group("compile");
    for name in ["phi1", "phi2", "acc"] {
        let src = std::fs::read_to_string(format!("{}/examples/{name}.spec", env!("CARGO_MANIFEST_DIR"))).unwrap();
        for alphabet in [Alphabet::Realisable, Alphabet::Independent] {
            let options = CompileOptions { alphabet, ..CompileOptions::default() };
            g.bench_function(format!("{name}/{alphabet}"), |b| {
                b.iter(|| specc::compile_str(black_box(&src), &CheckOptions::default(), &options).unwrap())
            });
        }
    }
    g.finish();
    // The suites' specs where the realisable alphabet's own work is most of the compile
    // (docs/performance.md, "The small specs"): in process, both alphabets.
    let mut g = c.benchmark_group("small");
    for path in [
        "examples/drone.spec",
        "benches/suites/tier1/passage_5013.spec",
        "benches/suites/tier2/clutter_6015.spec",
        "benches/suites/tier2/space_di3_6019.spec",
    ] {
        let src = std::fs::read_to_string(format!("{}/{path}", env!("CARGO_MANIFEST_DIR"))).unwrap();
        let name = path.rsplit('/').next().and_then(|f| f.strip_suffix(".spec")).unwrap();
        for alphabet in [Alphabet::Realisable, Alphabet::Independent] {
            let options = CompileOptions { alphabet, ..CompileOptions::default() };
            g.bench_function(format!("{name}/{alphabet}"), |b| {
                b.iter(|| specc::compile_str(black_box(&src), &CheckOptions::default(), &options).unwrap())
            });
        }
    }
    g.finish();
    let mut g = c.benchmark_group("growth");
    for b_val in [5u32, 10, 50, 100, 500] {
        for (pattern, formula) in
            [("response", format!("G (a -> F[0,{b_val}] c)")), ("strong-visit", format!("F G![0,{b_val}] a"))]
        {
            let src = format!("state va, vc\npred a = va >= 0.5\npred c = vc >= 0.5\nspec s = {formula}\n");
            g.bench_with_input(BenchmarkId::new(pattern, b_val), &src, |b, src| {
                b.iter(|| {
                    specc::compile_str(black_box(src), &CheckOptions::default(), &CompileOptions::default()).unwrap()
                })
            });
        }
    }
    g.finish();
}

fn rooms(c: &mut Criterion) {
    let mut g = c.benchmark_group("room");
    g.sample_size(10);
    for n in [4usize, 8, 13, 30, 100] {
        let src = room(n);
        g.bench_with_input(BenchmarkId::new("boxes", n), &src, |b, src| {
            b.iter(|| specc::compile_str(black_box(src), &CheckOptions::default(), &CompileOptions::default()).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, examples, rooms);
criterion_main!(benches);
