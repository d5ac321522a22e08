//! First-order ascent on the controls: Adam or plain gradient steps, each followed by
//! projection onto the control bounds, and the seeded initialisations of
//! semantics.md section 4.

/// Which update rule.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Adam (Kingma and Ba), the paper's choice.
    Adam,
    /// Adam fed the gradient divided by its Euclidean norm (a zero gradient stays
    /// zero): Adam's update with the normalised-gradient idea of Yu et al. (2017).
    ///
    /// Why: a max-plus weight sums violations, so its gradient shrinks by one or two
    /// orders of magnitude between the first iterations and the last; Adam's second
    /// moment (beta2 = 0.999 averages about 1 000 squared gradients) remembers the
    /// early ones and shrinks the late steps by that ratio, just where the last small
    /// violations need them. Normalising leaves Adam only the directions to average,
    /// so a step's size no longer depends on how far from acceptance the plan started.
    AdamNormalized,
    /// Plain gradient ascent at the learning rate.
    Gradient,
}

impl Method {
    /// The rule a scenario names, if any.
    pub fn parse(s: &str) -> Option<Method> {
        match s {
            "adam" => Some(Method::Adam),
            "adam-normalized" => Some(Method::AdamNormalized),
            "gradient" => Some(Method::Gradient),
            _ => None,
        }
    }

    /// The name a scenario writes.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Adam => "adam",
            Method::AdamNormalized => "adam-normalized",
            Method::Gradient => "gradient",
        }
    }
}

/// Ascent state for one control vector.
#[derive(Clone, Debug)]
pub struct Optimizer {
    method: Method,
    learning_rate: f64,
    m: Vec<f64>,
    v: Vec<f64>,
    t: i32,
}

const BETA1: f64 = 0.9;
const BETA2: f64 = 0.999;
const EPSILON: f64 = 1e-8;

impl Optimizer {
    pub fn new(method: Method, learning_rate: f64, len: usize) -> Optimizer {
        Optimizer { method, learning_rate, m: vec![0.0; len], v: vec![0.0; len], t: 0 }
    }

    /// Whether `ascend(u, grad)` would leave `u` as it is (up to the sign of a zero)
    /// and the optimiser in the same state: a zero gradient, and (Adam) no momentum. Then the
    /// next gradient is this one again, and so is every later step: `u` is a fixed
    /// point of the iteration.
    pub fn at_rest(&self, grad: &[f64]) -> bool {
        grad.iter().all(|&g| g == 0.0)
            && match self.method {
                Method::Gradient => true,
                // m = 0 and g = 0 keep m = 0, and the step lr * m_hat / (sqrt(v_hat) + eps)
                // is then exactly 0 whatever v is.
                Method::Adam | Method::AdamNormalized => self.m.iter().all(|&m| m == 0.0),
            }
    }

    /// One ascent step `u += step(grad)`.
    pub fn ascend(&mut self, u: &mut [f64], grad: &[f64]) {
        match self.method {
            Method::Gradient => {
                for (x, g) in u.iter_mut().zip(grad) {
                    *x += self.learning_rate * g;
                }
            }
            Method::Adam | Method::AdamNormalized => {
                let norm = match self.method {
                    Method::AdamNormalized => grad.iter().map(|g| g * g).sum::<f64>().sqrt(),
                    _ => 1.0,
                };
                // A zero (or non-finite) norm leaves the gradient as it is.
                let scale = if norm > 0.0 && norm.is_finite() { 1.0 / norm } else { 1.0 };
                self.t += 1;
                let c1 = 1.0 - BETA1.powi(self.t);
                let c2 = 1.0 - BETA2.powi(self.t);
                for i in 0..u.len() {
                    let g = grad[i] * scale;
                    self.m[i] = BETA1 * self.m[i] + (1.0 - BETA1) * g;
                    self.v[i] = BETA2 * self.v[i] + (1.0 - BETA2) * g * g;
                    let (mh, vh) = (self.m[i] / c1, self.v[i] / c2);
                    u[i] += self.learning_rate * mh / (vh.sqrt() + EPSILON);
                }
            }
        }
    }
}

/// Clamps every control (rows of `lo.len()`) into `[lo, hi]`.
pub fn project(u: &mut [f64], lo: &[f64], hi: &[f64]) {
    let m = lo.len();
    if m == 0 {
        return;
    }
    for (i, x) in u.iter_mut().enumerate() {
        *x = x.clamp(lo[i % m], hi[i % m]);
    }
}

/// A small deterministic generator (SplitMix64) for seeded initial controls, so that
/// a seed gives the same plan on every machine.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1].
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    /// Standard normal, by Box-Muller.
    pub fn normal(&mut self) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 500 steps of ascent on -|u - (1, -0.5)|^2 from `u`: where they end.
    fn climb_bowl(opt: &mut Optimizer, mut u: [f64; 2]) -> [f64; 2] {
        for _ in 0..500 {
            let g = [-2.0 * (u[0] - 1.0), -2.0 * (u[1] + 0.5)];
            opt.ascend(&mut u, &g);
        }
        u
    }

    #[test]
    fn adam_climbs_a_concave_bowl() {
        let u = climb_bowl(&mut Optimizer::new(Method::Adam, 0.1, 2), [3.0, -2.0]);
        assert!((u[0] - 1.0).abs() < 1e-2 && (u[1] + 0.5).abs() < 1e-2, "{u:?}");
    }

    #[test]
    fn normalized_adam_ignores_the_gradients_scale_and_plain_adam_does_not() {
        // Ascent on -|u - c|^2 whose gradient is scaled by 100 for the first ten
        // iterations, as a max-plus weight's is while the plan is far from acceptance.
        let run = |method, early_scale: f64| {
            let mut u = [0.0, 0.0];
            let mut opt = Optimizer::new(method, 0.05, 2);
            for k in 0..40 {
                let s = if k < 10 { early_scale } else { 1.0 };
                let g = [-2.0 * s * (u[0] - 3.0), -2.0 * s * (u[1] + 1.0)];
                opt.ascend(&mut u, &g);
            }
            u
        };
        let (a, b) = (run(Method::AdamNormalized, 100.0), run(Method::AdamNormalized, 1.0));
        assert!((a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12, "{a:?} {b:?}");
        let (scaled, unscaled) = (run(Method::Adam, 100.0), run(Method::Adam, 1.0));
        assert!((scaled[0] - 3.0).abs() > (unscaled[0] - 3.0).abs() + 0.1, "{scaled:?} {unscaled:?}");
    }

    #[test]
    fn normalized_adam_keeps_a_zero_gradient_still_and_climbs() {
        let mut u = [0.5, 0.5];
        let mut opt = Optimizer::new(Method::AdamNormalized, 0.1, 2);
        opt.ascend(&mut u, &[0.0, 0.0]);
        assert_eq!(u, [0.5, 0.5]);
        let u = climb_bowl(&mut opt, u);
        assert!((u[0] - 1.0).abs() < 2e-2 && (u[1] + 0.5).abs() < 2e-2, "{u:?}");
    }

    #[test]
    fn at_rest_means_the_step_changes_nothing() {
        for method in [Method::Adam, Method::AdamNormalized, Method::Gradient] {
            let mut opt = Optimizer::new(method, 0.1, 2);
            let mut u = [0.25, -1.5];
            assert!(opt.at_rest(&[0.0, 0.0]) && !opt.at_rest(&[0.0, 1e-300]));
            for _ in 0..3 {
                opt.ascend(&mut u, &[0.0, 0.0]);
            }
            assert_eq!(u, [0.25, -1.5], "{method:?}");
            opt.ascend(&mut u, &[1.0, 0.0]);
            let moved = u;
            // Adam's momentum keeps moving u after the gradient vanishes.
            assert_eq!(opt.at_rest(&[0.0, 0.0]), method == Method::Gradient, "{method:?}");
            opt.ascend(&mut u, &[0.0, 0.0]);
            assert_eq!(u == moved, method == Method::Gradient, "{method:?}");
        }
    }

    #[test]
    fn seeded_noise_is_reproducible_and_standard() {
        let draw = |seed| {
            let mut r = SplitMix64::new(seed);
            (0..20_000).map(|_| r.normal()).collect::<Vec<f64>>()
        };
        assert_eq!(draw(7), draw(7));
        let v = draw(3);
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64;
        assert!(mean.abs() < 0.03 && (var - 1.0).abs() < 0.05, "{mean} {var}");
    }
}
