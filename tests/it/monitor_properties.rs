//! The monitor's backward pass (what `specc monitor` streams a trace through) against
//! its batch robustness, on random formulas and signals: the same value at every step,
//! exactly, for every operator and window.

use crate::common;

use common::formulas::{formula, render};
use proptest::prelude::*;
use specc::logic::CheckOptions;
use specc::monitor::{robustness, Backward};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn the_backward_pass_is_the_batch_robustness_at_every_step(
        f in formula(3, 4),
        xy in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 1..30),
    ) {
        let source = format!("state x, y\nspec s = {}\n", render(&f, &["x > 0", "y > 0", "x + y > 0.5"]));
        let program = specc::check_str(&source, &CheckOptions::default()).expect("rendered formulas check");
        let spec = &program.specs[0];
        let n = xy.len();
        let mu: Vec<Vec<f64>> =
            spec.predicates.iter().map(|p| xy.iter().map(|&(x, y)| p.mu.eval(&[x, y])).collect()).collect();
        let nnf = spec.nnf();
        let want = robustness(&nnf, &mu, n);
        let mut backward = Backward::new(&nnf);
        for t in (0..n).rev() {
            let at: Vec<f64> = mu.iter().map(|m| m[t]).collect();
            let got = backward.step(&at);
            prop_assert!(got == want[t], "{} at {t} of {n}: backward {got}, batch {}", render(&f, &["a", "b", "c"]), want[t]);
        }
    }
}
