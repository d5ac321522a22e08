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

    // A unicycle trace (x, y, theta, v, omega): through RED, GREEN, then ORANGE,
    // around BLUE at the origin.
    let waypoints = [(-1.0, -1.0), (0.45, -0.75), (0.8, 0.2), (0.45, 1.0), (-0.5, 0.6), (-0.85, 0.1)];
    let mut xs = Vec::new();
    for w in waypoints.windows(2) {
        for k in 0..10 {
            let s = k as f64 / 10.0;
            xs.extend_from_slice(&[w[0].0 + s * (w[1].0 - w[0].0), w[0].1 + s * (w[1].1 - w[0].1), 0.0, 0.0, 0.0]);
        }
    }
    xs.extend_from_slice(&[-0.85, 0.1, 0.0, 0.0, 0.0]);
    let steps = xs.len() / 5;

    let letters: Vec<Vec<bool>> = xs.chunks(5).map(|x| spec.predicates.iter().map(|p| p.mu.eval(x) >= 0.0).collect()).collect();
    println!("accepted: {}", spec.automaton.accepts(&letters));

    let op = MatrixOperator::new(&spec, MaxPlus, 0.0);
    let mut workspace = op.workspace();
    let mut grad = vec![0.0; xs.len()];
    let w = op.weight_gradient(&op.initial_weights(), &xs, &mut workspace, &mut grad);
    let norm = grad.iter().map(|g| g * g).sum::<f64>().sqrt();
    println!("max-plus weight over {steps} steps: {w} (gradient norm {norm})");
    Ok(())
}
