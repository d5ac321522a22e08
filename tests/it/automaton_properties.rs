//! Property tests of the compiler: on random formulas, the automaton's verdict equals
//! the direct finite-trace semantics; the automaton is minimal (minimising again
//! changes nothing) and accepts what the unminimised one accepts; guards of a state
//! are disjoint, and each cover is an irredundant sum of primes equal to the primes'
//! sum.

use crate::common;

use common::formulas::{formula, holds, render, trace, F};
use proptest::prelude::*;
use specc::automaton::{construct_unminimized, equivalent, minimal_size, Alphabet, CompileOptions, Cube};
use specc::logic::CheckOptions;

const NAMES: [&str; 3] = ["a", "b", "c"];

fn source(f: &F) -> String {
    format!(
        "state va, vb, vc\npred a = va >= 0.5\npred b = vb >= 0.5\npred c = vc >= 0.5\nspec s = {}\n",
        render(f, &NAMES)
    )
}

/// The spec's letters for a trace of propositions: predicate i is the i-th
/// proposition the spec mentions, so go through the state vector.
fn letters(spec: &specc::automaton::CompiledSpec, trace: &[Vec<bool>]) -> Vec<Vec<bool>> {
    trace
        .iter()
        .map(|step| {
            let x: Vec<f64> = step.iter().map(|&b| if b { 1.0 } else { 0.0 }).collect();
            spec.predicates.iter().map(|p| p.mu.eval(&x) >= 0.0).collect()
        })
        .collect()
}

fn cube_holds(c: &Cube, letter: u32) -> bool {
    c.iter().all(|l| ((letter >> l.var) & 1 == 1) == l.positive)
}

fn sop_holds(cubes: &[Cube], letter: u32) -> bool {
    cubes.iter().any(|c| cube_holds(c, letter))
}

/// Every implicant of f that is prime, by brute force over all cubes.
fn brute_primes(k: u32, f: &dyn Fn(u32) -> bool) -> Vec<Cube> {
    let mut implicants: Vec<Cube> = Vec::new();
    for code in 0..3u32.pow(k) {
        let mut cube = Vec::new();
        let mut c = code;
        for var in 0..k {
            match c % 3 {
                1 => cube.push(specc::automaton::Literal { var, positive: true }),
                2 => cube.push(specc::automaton::Literal { var, positive: false }),
                _ => {}
            }
            c /= 3;
        }
        if (0..1 << k).all(|l| !cube_holds(&cube, l) || f(l)) {
            implicants.push(cube);
        }
    }
    let mut primes: Vec<Cube> = implicants
        .iter()
        .filter(|c| !implicants.iter().any(|d| d.len() < c.len() && d.iter().all(|l| c.contains(l))))
        .cloned()
        .collect();
    primes.sort();
    primes
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn automaton_verdict_equals_the_finite_trace_semantics(f in formula(3, 4), traces in prop::collection::vec(trace(3, 10), 12)) {
        let src = source(&f);
        let specs = specc::compile_str(&src, &CheckOptions::default(), &CompileOptions::default()).map_err(|e| TestCaseError::fail(format!("{src}: {e}")))?;
        let spec = &specs[0];
        for t in &traces {
            prop_assert_eq!(spec.automaton.accepts(&letters(spec, t)), holds(&f, t, 0), "{} on {:?}", src, t);
        }
    }

    /// `F[a,b] F[c,d] p` and `G[a,b] G[c,d] p` become one window in the construction;
    /// the verdicts say it is sound at the trace's end too.
    #[test]
    fn nested_windows_mean_what_they_say(
        (lo1, d1, lo2, d2) in (0u32..3, prop::option::of(0u32..3), 0u32..3, prop::option::of(0u32..3)),
        always in any::<bool>(),
        traces in prop::collection::vec(trace(3, 9), 12),
    ) {
        let (hi1, hi2) = (d1.map(|d| lo1 + d), d2.map(|d| lo2 + d));
        let inner = Box::new(F::Prop(0));
        let f = if always {
            F::Alw(lo1, hi1, Box::new(F::Alw(lo2, hi2, inner)))
        } else {
            F::Ev(lo1, hi1, Box::new(F::Ev(lo2, hi2, inner)))
        };
        let src = source(&f);
        let specs = specc::compile_str(&src, &CheckOptions::default(), &CompileOptions::default()).unwrap();
        for t in &traces {
            prop_assert_eq!(specs[0].automaton.accepts(&letters(&specs[0], t)), holds(&f, t, 0), "{} on {:?}", src, t);
        }
    }

    #[test]
    fn automata_are_minimal_and_equal_to_the_unminimised_construction(f in formula(3, 4)) {
        let src = source(&f);
        let program = specc::check_str(&src, &CheckOptions::default()).unwrap();
        let spec = &program.specs[0];
        let compiled = specc::automaton::compile_spec(&program, spec, &CompileOptions::default()).unwrap();
        prop_assert_eq!(minimal_size(&compiled.automaton), compiled.automaton.num_states(), "{}", src);
        let raw = construct_unminimized(&program, spec, &CompileOptions::default()).unwrap();
        prop_assert!(equivalent(&raw, &compiled.automaton), "{}", src);
    }

    #[test]
    fn guards_are_disjoint_irredundant_and_prime(f in formula(3, 4)) {
        let src = source(&f);
        let specs = specc::compile_str(&src, &CheckOptions::default(), &CompileOptions::default()).unwrap();
        let a = &specs[0].automaton;
        let k = specs[0].predicates.len() as u32;
        let transitions = a.transitions();
        // Three predicates: every guard is listed, none past the factoring bound.
        let listed = |g: &specc::automaton::Guard| (g.cover().expect("listed").to_vec(), g.primes().expect("listed").to_vec());
        for (i, (from, _, g)) in transitions.iter().enumerate() {
            let (cover, blake) = listed(g);
            for (from2, _, g2) in &transitions[i + 1..] {
                if from == from2 {
                    let cover2 = listed(g2).0;
                    for l in 0..1u32 << k {
                        prop_assert!(!(sop_holds(&cover, l) && sop_holds(&cover2, l)), "{}: overlapping guards", src);
                    }
                }
            }
            let f = |l: u32| sop_holds(&cover, l);
            let primes = brute_primes(k, &f);
            prop_assert_eq!(&blake, &primes, "{}: primes", src);
            for c in &cover {
                prop_assert!(primes.contains(c), "{}: cover cube {:?} is not prime", src, c);
                let others: Vec<Cube> = cover.iter().filter(|d| *d != c).cloned().collect();
                prop_assert!((0..1u32 << k).any(|l| cube_holds(c, l) && !sop_holds(&others, l)), "{}: redundant cube", src);
            }
        }
    }
}

#[test]
fn bounded_response_grows_linearly() {
    for b in [5u32, 10, 50] {
        let src = format!("state va, vc\npred a = va >= 0.5\npred c = vc >= 0.5\nspec s = G (a -> F[0,{b}] c)\n");
        let specs = specc::compile_str(&src, &CheckOptions::default(), &CompileOptions::default()).unwrap();
        assert_eq!(specs[0].automaton.num_states(), b as usize + 1, "G (a -> F[0,{b}] c)");
    }
}

#[test]
fn the_state_limit_stops_the_construction_with_a_message() {
    let src = "state va\npred a = va >= 0.5\nspec s = F G![0,5000] a\n";
    let options = CompileOptions { max_states: 1000, ..CompileOptions::default() };
    let err = specc::compile_str(src, &CheckOptions::default(), &options).unwrap_err();
    assert_eq!(
        err.to_string(),
        "spec `s`: the automaton exceeds the limit of 1000 states (raise it with --max-states, or shorten the windows)"
    );
    let e = err.compile_error().expect("a compile limit is a compile error");
    assert!(std::error::Error::source(&err).is_some(), "the compile error is the source");
    assert_eq!((e.limit(), e.spec(), e.is_state_limit()), ((specc::automaton::LimitKind::States, 1000), "s", true));
    // Sixty-four independent eventualities pass the candidate states, a state limit too.
    let state = (0..64).map(|i| format!("v{i}")).collect::<Vec<_>>().join(", ");
    let spec = (0..64).map(|i| format!("F v{i} > 0")).collect::<Vec<_>>().join(" & ");
    let wide = format!("state {state}\nspec w = {spec}\n");
    let err = specc::compile_str(&wide, &CheckOptions::default(), &options).expect_err("2^64 successors");
    let e = err.compile_error().expect("a compile limit is a compile error");
    assert_eq!((e.limit().0, e.spec(), e.is_state_limit()), (specc::automaton::LimitKind::Successors, "w", true));
}

/// Wide junctions stay cheap: a conjunction is folded as a balanced tree (left to
/// right, each new literal below the growing diagram rebuilt it, n^2 / 2 nodes), and
/// the cover of a wide disjunction is made irredundant with O(n) disjunctions (it
/// was O(n^2) of them: over 20M nodes for these 1000 literals, now 1M to 2M).
#[test]
fn wide_junctions_compile_in_few_nodes() {
    let n = 1000;
    for (op, max_nodes) in [(" & ", 20_000), (" | ", 2_000_000)] {
        let atoms: Vec<String> = (0..n).map(|i| format!("x > {i}")).collect();
        let src = format!("state x\nspec s = G ({})\n", atoms.join(op));
        // Independent: the realisable alphabet knows `x > i` for all i is `x > 999`.
        let options = CompileOptions { max_nodes, alphabet: Alphabet::Independent, ..CompileOptions::default() };
        let specs =
            specc::compile_str(&src, &CheckOptions::default(), &options).unwrap_or_else(|e| panic!("{op}: {e}"));
        assert_eq!(specs[0].predicates.len(), n);
        assert_eq!(specs[0].automaton.num_states(), 1, "{op}");
    }
}

#[test]
fn too_many_predicates_stop_before_the_construction() {
    let src = "state x\nspec s = F (x > 0 & x > 1 & x > 2 & x > 1) & G x < 9\n";
    let options = CompileOptions { max_predicates: 3, ..CompileOptions::default() };
    let err = specc::compile_str(src, &CheckOptions::default(), &options).unwrap_err();
    assert_eq!(
        err.to_string(),
        "spec `s` has 4 distinct atomic predicates, more than the 3 specc compiles in one spec; split the task into smaller specs, or raise the limit with --max-predicates"
    );
    let options = CompileOptions { max_predicates: 4, ..CompileOptions::default() };
    assert!(specc::compile_str(src, &CheckOptions::default(), &options).is_ok());
}

/// A guard past the prime-implicant bound is kept factored before its irredundant
/// cover is made: the cover of a parity guard builds many more diagram nodes than its
/// primes (the parity of 20 atoms spent 18 s and 0.9 GB on it before the bound).
#[test]
fn a_guard_past_the_prime_bound_is_factored_before_its_cover() {
    let mut parity = String::from("x > 0");
    for i in 1..10 {
        parity = format!("({parity} <-> x > {i})");
    }
    let src = format!("state x\nspec s = G ({parity} | x > 99)\n");
    // Independent: over the realisable letters (thresholds on one x) the parity is
    // a threshold function with few primes. Making the cover ran past 20 000 nodes.
    let options = CompileOptions {
        max_primes: 100,
        max_nodes: 20_000,
        alphabet: Alphabet::Independent,
        ..CompileOptions::default()
    };
    let spec = specc::compile_str(&src, &CheckOptions::default(), &options).unwrap().remove(0);
    let (_, _, g) = spec.automaton.transitions().into_iter().find(|(f, t, _)| f == t).expect("a self-loop");
    assert!(g.factored().is_some(), "{g:?}");
    let k = spec.predicates.len();
    for letter in 0..1u32 << k {
        let truth = |i: usize| letter >> i & 1 == 1;
        let parity = (1..10).fold(truth(0), |v, i| v == truth(i));
        assert_eq!(g.holds(&truth), parity || truth(10), "letter {letter:#b}");
    }
}

/// A spec whose construction over the realisable letters passes the node limit is
/// compiled over every letter instead (sound, S then holds every letter): the
/// realisable alphabet never refuses on nodes what the independent one compiles.
#[test]
fn the_node_limit_falls_back_to_every_letter_before_refusing() {
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/phi2.spec")).unwrap();
    let at = |alphabet: Alphabet, max_nodes: usize| {
        let options = CompileOptions { alphabet, max_nodes, ..CompileOptions::default() };
        specc::compile_str(&src, &CheckOptions::default(), &options)
    };
    // The fewest nodes the independent construction needs.
    let (mut lo, mut hi) = (1usize, 1usize << 20);
    assert!(at(Alphabet::Independent, hi).is_ok());
    while lo < hi {
        let mid = (lo + hi) / 2;
        if at(Alphabet::Independent, mid).is_ok() {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    let realisable = at(Alphabet::Realisable, lo).expect("compiles over every letter at the same limit");
    let a = &realisable[0].automaton;
    assert_eq!(a.alphabet(), Alphabet::Realisable);
    // phi2 over its proved exclusions needs more nodes than this, so they were dropped.
    assert!(a.exclusions().is_empty(), "{} exclusions at {lo} nodes", a.exclusions().len());
    assert!(!at(Alphabet::Realisable, 1 << 20).unwrap()[0].automaton.exclusions().is_empty());
}
