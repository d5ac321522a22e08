//! The STL-gradient baseline on random formulas and real-valued traces: its circuit's
//! exact value is the monitor's rho(0), and the smoothed circuit's gradient with
//! respect to every predicate sample equals central finite differences.

use crate::common;

use common::formulas::{formula, render, F};
use proptest::prelude::*;
use specc::baselines::{CircuitScratch, RobustnessCircuit, Smoothing};
use specc::logic::CheckOptions;

/// The formula's normal form and mu[pred * n + t] on the signal.
fn setup(f: &F, xy: &[(f64, f64)]) -> (specc::logic::Nnf, usize, Vec<f64>) {
    let source = format!("state x, y\nspec s = {}\n", render(f, &["x > 0", "y > 0", "x + y > 0.5"]));
    let program = specc::check_str(&source, &CheckOptions::default()).expect("rendered formulas check");
    let spec = &program.specs[0];
    let mu = spec.predicates.iter().flat_map(|p| xy.iter().map(move |&(x, y)| p.mu.eval(&[x, y]))).collect();
    (spec.nnf(), spec.predicates.len(), mu)
}

fn signal(len: usize) -> impl Strategy<Value = Vec<(f64, f64)>> {
    prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 1..len)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn the_circuit_computes_the_monitors_robustness(f in formula(3, 4), xy in signal(12)) {
        let (nnf, preds, flat) = setup(&f, &xy);
        let n = xy.len();
        let rows: Vec<Vec<f64>> = flat.chunks(n.max(1)).map(<[f64]>::to_vec).collect();
        let want = specc::monitor::robustness(&nnf, &rows, n)[0];
        let c = RobustnessCircuit::new(&nnf, preds, n, 1 << 20).unwrap();
        let got = c.eval(Smoothing::Exact, &flat, &mut CircuitScratch::default());
        prop_assert!(got == want, "{} over {n} steps: circuit {got}, monitor {want}", render(&f, &["a", "b", "c"]));
    }

    #[test]
    fn the_smoothed_gradient_equals_finite_differences(f in formula(3, 4), xy in signal(10)) {
        let (nnf, preds, flat) = setup(&f, &xy);
        let n = xy.len();
        let c = RobustnessCircuit::new(&nnf, preds, n, 1 << 20).unwrap();
        let s = Smoothing::LogSumExp(0.2);
        let mut scratch = CircuitScratch::default();
        let mut d = vec![0.0; flat.len()];
        let rho = c.eval_gradient(s, &flat, &mut scratch, &mut d);
        prop_assume!(rho.is_finite());
        let h = 1e-6;
        for i in 0..flat.len() {
            let mut p = flat.clone();
            p[i] += h;
            let up = c.eval(s, &p, &mut scratch);
            p[i] -= 2.0 * h;
            let down = c.eval(s, &p, &mut scratch);
            let fd = (up - down) / (2.0 * h);
            prop_assert!((fd - d[i]).abs() < 1e-5 * (1.0 + fd.abs()), "mu[{i}]: {} vs {fd} in {}", d[i], render(&f, &["a", "b", "c"]));
        }
    }
}
