//! The built-in models' hand-derived Jacobians against dual numbers: each model written
//! once more, generically, its Jacobians from num-dual compared entry by entry.

use nalgebra::{DMatrix, DVector, DVectorView, DVectorViewMut};

use super::{Bicycle, Differentiated, DoubleIntegrator, DualModel, Dynamics, Linear, Number, SingleIntegrator};

struct DualSingle(usize);

impl DualModel for DualSingle {
    fn name(&self) -> &str {
        "dual-single-integrator"
    }
    fn state_names(&self) -> Vec<String> {
        (0..self.0).map(|i| format!("p{i}")).collect()
    }
    fn control_names(&self) -> Vec<String> {
        (0..self.0).map(|i| format!("u{i}")).collect()
    }
    fn step<D: Number>(&self, x: DVectorView<'_, D>, u: DVectorView<'_, D>, mut next: DVectorViewMut<'_, D>) {
        for i in 0..self.0 {
            next[i] = x[i] + u[i] * 0.1;
        }
    }
}

struct DualDouble(usize);

impl DualModel for DualDouble {
    fn name(&self) -> &str {
        "dual-double-integrator"
    }
    fn state_names(&self) -> Vec<String> {
        (0..2 * self.0).map(|i| format!("s{i}")).collect()
    }
    fn control_names(&self) -> Vec<String> {
        (0..self.0).map(|i| format!("a{i}")).collect()
    }
    fn step<D: Number>(&self, x: DVectorView<'_, D>, u: DVectorView<'_, D>, mut next: DVectorViewMut<'_, D>) {
        let d = self.0;
        for i in 0..d {
            next[i] = x[i] + x[d + i] * 0.1 + u[i] * 0.005;
            next[d + i] = x[d + i] + u[i] * 0.1;
        }
    }
}

struct DualBicycle;

impl DualModel for DualBicycle {
    fn name(&self) -> &str {
        "dual-bicycle"
    }
    fn state_names(&self) -> Vec<String> {
        ["x", "y", "theta", "v"].map(String::from).to_vec()
    }
    fn control_names(&self) -> Vec<String> {
        ["a", "delta"].map(String::from).to_vec()
    }
    fn step<D: Number>(&self, p: DVectorView<'_, D>, u: DVectorView<'_, D>, mut next: DVectorViewMut<'_, D>) {
        next[0] = p[0] + p[3] * p[2].cos() * 0.1;
        next[1] = p[1] + p[3] * p[2].sin() * 0.1;
        next[2] = p[2] + p[3] * u[1].tan() * (0.1 / 0.7);
        next[3] = p[3] + u[0] * 0.1;
    }
}

struct DualLinear {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DVector<f64>,
}

impl DualModel for DualLinear {
    fn name(&self) -> &str {
        "dual-linear"
    }
    fn state_names(&self) -> Vec<String> {
        (0..self.a.nrows()).map(|i| format!("x{i}")).collect()
    }
    fn control_names(&self) -> Vec<String> {
        (0..self.b.ncols()).map(|i| format!("u{i}")).collect()
    }
    fn step<D: Number>(&self, x: DVectorView<'_, D>, u: DVectorView<'_, D>, mut next: DVectorViewMut<'_, D>) {
        for i in 0..self.a.nrows() {
            let mut v = D::from(self.c[i]);
            for j in 0..self.a.ncols() {
                v += x[j] * self.a[(i, j)];
            }
            for k in 0..self.b.ncols() {
                v += u[k] * self.b[(i, k)];
            }
            next[i] = v;
        }
    }
}

fn jacobians(d: &dyn Dynamics, x: &[f64], u: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, m) = (d.state_dim(), d.control_dim());
    let (x, u) = (DVector::from_column_slice(x), DVector::from_column_slice(u));
    let (mut fx, mut fu) = (DMatrix::zeros(n, n), DMatrix::zeros(n, m));
    d.jacobians(x.as_view(), u.as_view(), fx.as_view_mut(), fu.as_view_mut());
    (fx, fu)
}

fn agree(hand: &dyn Dynamics, dual: &dyn Dynamics, x: &[f64], u: &[f64]) {
    let (a, b) = jacobians(hand, x, u);
    let (c, d) = jacobians(dual, x, u);
    for (p, q) in a.iter().zip(c.iter()).chain(b.iter().zip(d.iter())) {
        assert!((p - q).abs() < 1e-13, "{}: {p} by hand, {q} by dual numbers\n{a}{c}{b}{d}", hand.name());
    }
    let (mut one, mut two) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    let (xv, uv) = (super::vector(x), super::vector(u));
    hand.step(xv, uv, super::vector_mut(&mut one));
    dual.step(xv, uv, super::vector_mut(&mut two));
    for (p, q) in one.iter().zip(&two) {
        assert!((p - q).abs() < 1e-13, "{}: step {one:?} vs {two:?}", hand.name());
    }
}

#[test]
fn point_masses_match_dual_numbers_in_every_dimension() {
    for d in 1..=4 {
        let x: Vec<f64> = (0..2 * d).map(|i| 0.3 - 0.2 * i as f64).collect();
        let u: Vec<f64> = (0..d).map(|i| 1.0 - 0.7 * i as f64).collect();
        let single = Differentiated::new(DualSingle(d)).unwrap();
        agree(&SingleIntegrator { dt: 0.1, dim: d }, &single, &x[..d], &u);
        let double = Differentiated::new(DualDouble(d)).unwrap();
        agree(&DoubleIntegrator { dt: 0.1, dim: d }, &double, &x, &u);
    }
}

#[test]
fn the_bicycle_matches_dual_numbers() {
    let dual = Differentiated::new(DualBicycle).unwrap();
    let bicycle = Bicycle { dt: 0.1, wheelbase: 0.7 };
    agree(&bicycle, &dual, &[0.3, -0.2, 0.7, 1.3], &[0.5, 0.25]);
    agree(&bicycle, &dual, &[0.0, 0.0, -2.0, -0.4], &[-1.0, -1.1]);
}

#[test]
fn the_linear_model_matches_dual_numbers() {
    let rows = [vec![0.9, 0.1, 0.0], vec![-0.2, 1.0, 0.3], vec![0.0, 0.5, 0.7]];
    let cols = [vec![0.0, 1.0], vec![0.1, 0.0], vec![1.0, -1.0]];
    let hand = Linear::from_rows(&rows, &cols, Some(&[0.1, 0.0, -0.3])).unwrap();
    let dual = Differentiated::new(DualLinear {
        a: DMatrix::from_fn(3, 3, |i, j| rows[i][j]),
        b: DMatrix::from_fn(3, 2, |i, j| cols[i][j]),
        c: DVector::from_column_slice(&[0.1, 0.0, -0.3]),
    })
    .unwrap();
    agree(&hand, &dual, &[1.0, -2.0, 0.5], &[0.3, 0.9]);
}
