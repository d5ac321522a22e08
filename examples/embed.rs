//! Embedding a compiled spec in one's own program: the automaton and its predicates
//! travel as JSON (`specc compile examples/phi2.spec -o examples/phi2.compiled.json`),
//! built into the binary with `include_str!`; no spec parser is needed at run time.
//!
//! Run with `cargo run --release --example embed`.

use specc::automaton::export;
use specc::operator::MatrixOperator;
use specc::semiring::MaxPlus;

const COMPILED: &str = include_str!("phi2.compiled.json");

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let spec = export::from_json(COMPILED)?.remove(0);
    println!(
        "{}: {} states over {} predicates of ({})",
        spec.name,
        spec.automaton.num_states(),
        spec.predicates.len(),
        spec.state.join(", ")
    );

    let op = MatrixOperator::new(&spec, MaxPlus, 0.0);
    let mut workspace = op.workspace();
    // A unicycle trace (x, y, theta, v, omega) through RED and GREEN around BLUE at the
    // origin, once stopping short of ORANGE and once reaching it: the first is
    // rejected, and its gradient says which way the samples should move; the second
    // is accepted with weight 0, where max-plus has nothing left to climb.
    for (what, last) in [("short of ORANGE", (-0.45, 0.45)), ("into ORANGE", (-0.85, 0.1))] {
        let xs = through(&[(-1.0, -1.0), (0.45, -0.75), (0.8, 0.2), (0.45, 1.0), (-0.5, 0.6), last]);
        let letters: Vec<Vec<bool>> =
            xs.chunks(5).map(|x| spec.predicates.iter().map(|p| p.mu.eval(x) >= 0.0).collect()).collect();
        let mut grad = vec![0.0; xs.len()];
        let w = op.weight_gradient(&op.initial_weights(), &xs, &mut workspace, &mut grad);
        let (steepest, g) =
            grad.chunks(5).enumerate().max_by(|a, b| norm(a.1).total_cmp(&norm(b.1))).expect("the trace has samples");
        println!(
            "{what}: accepted {}, max-plus weight {w:.3} over {} steps; steepest at step {steepest}: dw/d(x, y) = ({:.3}, {:.3})",
            spec.automaton.accepts(&letters),
            xs.len() / 5,
            g[0],
            g[1]
        );
    }
    Ok(())
}

/// Ten samples per leg between waypoints, then the last: heading and speeds left at 0.
fn through(waypoints: &[(f64, f64)]) -> Vec<f64> {
    let mut xs = Vec::new();
    for w in waypoints.windows(2) {
        for k in 0..10 {
            let s = k as f64 / 10.0;
            xs.extend_from_slice(&[w[0].0 + s * (w[1].0 - w[0].0), w[0].1 + s * (w[1].1 - w[0].1), 0.0, 0.0, 0.0]);
        }
    }
    let (x, y) = waypoints[waypoints.len() - 1];
    xs.extend_from_slice(&[x, y, 0.0, 0.0, 0.0]);
    xs
}

fn norm(g: &[f64]) -> f64 {
    g.iter().map(|v| v * v).sum::<f64>().sqrt()
}
