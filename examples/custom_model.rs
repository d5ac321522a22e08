//! A user-defined robot model: written once, generic over the number type, and
//! differentiated by specc with dual numbers. Here a kinematic car with a steering
//! angle, planned to reach GOAL while avoiding BLUE.
//!
//! Run with `cargo run --release --example custom_model`.

use specc::automaton::CompileOptions;
use specc::dynamics::{Differentiated, DualModel, Number};
use specc::logic::CheckOptions;
use specc::nalgebra::{DVectorView, DVectorViewMut};
use specc::planner::{open_loop, After, Cancel, Init, Method, Objective, OpenLoopConfig};
use specc::semiring::MaxPlus;

/// x, y, heading; controls: speed and steering angle (wheelbase 0.3 m).
struct KinematicCar {
    dt: f64,
}

impl DualModel for KinematicCar {
    fn name(&self) -> &str {
        "kinematic-car"
    }
    fn state_names(&self) -> Vec<String> {
        vec!["x".into(), "y".into(), "theta".into()]
    }
    fn control_names(&self) -> Vec<String> {
        vec!["speed".into(), "steer".into()]
    }
    fn step<D: Number>(&self, x: DVectorView<D>, u: DVectorView<D>, mut next: DVectorViewMut<D>) {
        next[0] = x[0] + u[0] * x[2].cos() * self.dt;
        next[1] = x[1] + u[0] * x[2].sin() * self.dt;
        next[2] = x[2] + u[0] * u[1].tan() * (self.dt / 0.3);
    }
}

const SPEC: &str = "state x, y, theta
pred goal = x in [0.8, 1.2] & y in [0.8, 1.2]
pred blue = dist((x, y), (0, 0)) <= 0.4
spec reach = F goal & G !blue
";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let spec = specc::compile_str(SPEC, &CheckOptions::default(), &CompileOptions::default())?.remove(0);
    let car = Differentiated::new(KinematicCar { dt: 0.1 })?;
    let mut objective = Objective::new(&spec, MaxPlus, 0.0, &car)?;
    let q = objective.operator.initial_weights();
    let config = OpenLoopConfig {
        horizon: 40,
        iterations: 2000,
        method: Method::Adam,
        learning_rate: 0.05,
        init: Init::Noise(1),
        after: After::Stop,
        u_min: vec![0.0, -0.6],
        u_max: vec![1.5, 0.6],
        plateau_tau: None,
        cancel: Cancel::never(),
    };
    let plan = open_loop(&mut objective, &[-1.0, -1.0, 0.0], &q, Some(spec.automaton.initial()), &config);
    let last = &plan.states[plan.states.len() - 3..];
    println!(
        "satisfied: {} (t* {}); weight {:.3}; final pose ({:.2}, {:.2}, {:.2})",
        plan.satisfied,
        plan.t_star.map_or("never".to_string(), |t| format!("{t} updates")),
        plan.weight,
        last[0],
        last[1],
        last[2]
    );
    Ok(())
}
