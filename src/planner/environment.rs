//! What really happens in closed loop, as opposed to what the planner predicts.

use crate::dynamics::{vector, vector_mut, Dynamics, ModelError};

/// The world a closed loop acts on.
pub trait Environment {
    /// The state after applying `u` at step `t` in state `x`.
    fn step(&mut self, t: usize, x: &[f64], u: &[f64], next: &mut [f64]);
}

/// The world is the model.
pub struct ModelEnvironment<'a> {
    /// The model that moves the world.
    pub dynamics: &'a dyn Dynamics,
}

impl Environment for ModelEnvironment<'_> {
    fn step(&mut self, _: usize, x: &[f64], u: &[f64], next: &mut [f64]) {
        self.dynamics.step(vector(x), vector(u), vector_mut(next));
    }
}

/// The ACC scene (benchmarks README): the lead car's speed follows a profile, linear
/// between its points and constant after the last, and its position integrates that
/// speed exactly; the ego car moves by the model's equations under the applied
/// acceleration; d_lead and v_rel are measured from the two. State
/// (p_ego, v_ego, d_lead, v_rel).
#[derive(Clone, Debug)]
pub struct LeadCar {
    /// (time s, speed m/s), times increasing.
    profile: Vec<(f64, f64)>,
    dt: f64,
    lead_start: f64,
}

impl LeadCar {
    /// `x0` fixes where the lead car starts: p_ego + d_lead.
    pub fn new(profile: Vec<(f64, f64)>, dt: f64, x0: &[f64]) -> Result<LeadCar, ModelError> {
        if profile.is_empty() {
            return Err(ModelError::invalid("the lead-car speed profile has no points"));
        }
        if profile.windows(2).any(|w| w[1].0 <= w[0].0) {
            return Err(ModelError::invalid("the lead-car speed profile's times must increase"));
        }
        if x0.len() < 4 {
            return Err(ModelError::invalid(format!(
                "the lead car needs the state (p_ego, v_ego, d_lead, v_rel); x0 has {} components",
                x0.len()
            )));
        }
        Ok(LeadCar { profile, dt, lead_start: x0[0] + x0[2] })
    }

    /// The lead car's speed at time `s`.
    pub fn speed(&self, s: f64) -> f64 {
        let p = &self.profile;
        if s <= p[0].0 {
            return p[0].1;
        }
        for w in p.windows(2) {
            let ((t0, v0), (t1, v1)) = (w[0], w[1]);
            if s <= t1 {
                return v0 + (v1 - v0) * (s - t0) / (t1 - t0);
            }
        }
        p[p.len() - 1].1
    }

    /// Distance the lead car has covered by time `s`: the exact integral of the
    /// piecewise-linear speed.
    pub fn distance(&self, s: f64) -> f64 {
        let p = &self.profile;
        let mut total = 0.0;
        let mut t = 0.0f64;
        // Before the first point the speed is constant.
        if s <= p[0].0 {
            return p[0].1 * s;
        }
        total += p[0].1 * (p[0].0 - t);
        t = p[0].0;
        for w in p.windows(2) {
            let (t1, _) = w[1];
            let end = s.min(t1);
            if end > t {
                total += 0.5 * (self.speed(t) + self.speed(end)) * (end - t);
                t = end;
            }
            if s <= t1 {
                return total;
            }
        }
        total + p[p.len() - 1].1 * (s - t)
    }
}

impl Environment for LeadCar {
    fn step(&mut self, t: usize, x: &[f64], u: &[f64], next: &mut [f64]) {
        let (dt, a) = (self.dt, u[0]);
        let p_ego = x[0] + x[1] * dt + 0.5 * a * dt * dt;
        let v_ego = x[1] + a * dt;
        let when = (t + 1) as f64 * dt;
        next[0] = p_ego;
        next[1] = v_ego;
        next[2] = self.lead_start + self.distance(when) - p_ego;
        next[3] = self.speed(when) - v_ego;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lead_car_position_integrates_the_profile() {
        let car = LeadCar::new(vec![(0.0, 15.0), (8.0, 15.0), (11.5, 8.0), (18.0, 8.0)], 0.01, &[0.0, 15.0, 40.0, 0.0])
            .unwrap();
        assert_eq!(car.speed(9.75), 11.5);
        // 8 s at 15, then a ramp 15 -> 8 over 3.5 s (average 11.5), then 8 m/s.
        assert!((car.distance(8.0) - 120.0).abs() < 1e-12);
        assert!((car.distance(11.5) - (120.0 + 11.5 * 3.5)).abs() < 1e-12);
        assert!((car.distance(20.0) - (120.0 + 40.25 + 8.0 * 8.5)).abs() < 1e-9);
    }

    #[test]
    fn at_constant_lead_speed_the_environment_is_the_model() {
        use crate::dynamics::{CarFollowing, Dynamics};
        let mut env = LeadCar::new(vec![(0.0, 15.0)], 0.01, &[0.0, 14.0, 40.0, 1.0]).unwrap();
        let model = CarFollowing { dt: 0.01 };
        let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
        let mut x = [0.0, 14.0, 40.0, 1.0];
        for t in 0..100 {
            env.step(t, &x, &[0.7], &mut a);
            model.step(vector(&x), vector(&[0.7]), vector_mut(&mut b));
            for i in 0..4 {
                assert!((a[i] - b[i]).abs() < 1e-9, "step {t}: {a:?} vs {b:?}");
            }
            x = a;
        }
    }
}
