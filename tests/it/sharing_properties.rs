//! A spec that names other specs is a DAG (each name one shared node), and everything
//! after checking walks it once per node. Property: on random chains of specs, each
//! naming earlier ones (often twice), the last spec means what the same formula with
//! every name written out in full means: the same automaton verdicts, the same
//! robustness at every step, batch and backward.

use crate::common;

use common::formulas::{formula, render, trace, F};
use proptest::prelude::*;
use specc::automaton::CompileOptions;
use specc::logic::CheckOptions;
use specc::monitor::{robustness, Backward};

const PROPS: [&str; 3] = ["a", "b", "c"];
const ITEMS: usize = 4;

/// The file with the chain as named specs, and the last spec written out in full.
/// Proposition `3 + j` of item `i` names item `j` when `j < i` (otherwise it is a
/// proposition again).
fn sources(items: &[F]) -> (String, String) {
    let header = "state va, vb, vc\npred a = va >= 0.5\npred b = vb >= 0.5\npred c = vc >= 0.5\n";
    let (mut shared, mut inlined) = (header.to_string(), Vec::<String>::new());
    for (i, f) in items.iter().enumerate() {
        let names = |refs: &[String]| -> Vec<String> {
            let mut names: Vec<String> = PROPS.iter().map(|p| p.to_string()).collect();
            names.extend((0..ITEMS).map(|j| if j < i { refs[j].clone() } else { PROPS[j % 3].to_string() }));
            names
        };
        let by_name: Vec<String> = (0..i).map(|j| format!("s{j}")).collect();
        let named = names(&by_name);
        shared.push_str(&format!("spec s{i} = {}\n", render(f, &named.iter().map(String::as_str).collect::<Vec<_>>())));
        let written = names(&inlined.iter().map(|t| format!("({t})")).collect::<Vec<_>>());
        inlined.push(render(f, &written.iter().map(String::as_str).collect::<Vec<_>>()));
    }
    (shared, format!("{header}spec s = {}\n", inlined.last().expect("ITEMS > 0")))
}

fn state_of(step: &[bool]) -> Vec<f64> {
    step.iter().map(|&b| if b { 1.0 } else { 0.0 }).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn a_chain_of_named_specs_means_its_formula_written_out(
        items in prop::collection::vec(formula(3 + ITEMS, 3), ITEMS),
        traces in prop::collection::vec(trace(3, 8), 6),
        signal in prop::collection::vec((0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0), 1..12),
    ) {
        let (shared, inlined) = sources(&items);
        let check = CheckOptions::default();
        let compile = CompileOptions::default();
        let (a, b) = (specc::check_str(&shared, &check).unwrap(), specc::check_str(&inlined, &check).unwrap());
        let last = format!("s{}", ITEMS - 1);
        let (sa, sb) = (a.spec(&last).unwrap(), b.specs.last().unwrap());
        // Numbered in the same order: a shared node's atoms are met where it is first met.
        let texts = |s: &specc::logic::Spec| s.predicates.iter().map(|p| p.text.clone()).collect::<Vec<_>>();
        prop_assert_eq!(texts(sa), texts(sb), "{}", shared);

        // Both compile, or both meet the same limit: the construction interns terms by
        // structure, so the DAG and the tree give it the same obligations.
        let (ca, cb) = (specc::automaton::compile_spec(&a, sa, &compile), specc::automaton::compile_spec(&b, sb, &compile));
        prop_assert_eq!(ca.is_ok(), cb.is_ok(), "{}", shared);
        for t in traces.iter().filter(|_| ca.is_ok()) {
            let (ca, cb) = (ca.as_ref().unwrap(), cb.as_ref().unwrap());
            let letters: Vec<Vec<bool>> = t
                .iter()
                .map(|step| sa.predicates.iter().map(|p| p.mu.eval(&state_of(step)) >= 0.0).collect())
                .collect();
            prop_assert_eq!(ca.automaton.accepts(&letters), cb.automaton.accepts(&letters), "{} on {:?}", shared, t);
        }

        let n = signal.len();
        let mu: Vec<Vec<f64>> = sa
            .predicates
            .iter()
            .map(|p| signal.iter().map(|&(x, y, z)| p.mu.eval(&[x, y, z])).collect())
            .collect();
        let want = robustness(&sb.nnf(), &mu, n);
        let dag = sa.nnf();
        prop_assert_eq!(&robustness(&dag, &mu, n), &want, "{}", shared);
        let mut backward = Backward::new(&dag);
        for t in (0..n).rev() {
            let at: Vec<f64> = mu.iter().map(|m| m[t]).collect();
            prop_assert_eq!(backward.step(&at), want[t], "{} at {}", shared, t);
        }
    }
}
