//! The general linear model x+ = A x + B u + c, its matrices from the user.

use nalgebra::{DMatrix, DVector};

use super::{AdjointStep, Dynamics, JacobianMut, ModelError, Vector, VectorMut};

/// x_{t+1} = A x_t + B u_t + c: n states, m controls (B's columns), an optional drift
/// c. Its Jacobians are A and B everywhere.
#[derive(Clone, Debug)]
pub struct Linear {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DVector<f64>,
}

impl Linear {
    /// The model of `a` (n x n), `b` (n x m, m >= 1) and `c` (n; zeros when None),
    /// given as rows; an error naming the matrix (`A`, `B` or `c`) when a shape is
    /// wrong or an entry is not finite.
    pub fn from_rows(a: &[Vec<f64>], b: &[Vec<f64>], c: Option<&[f64]>) -> Result<Linear, ModelError> {
        let n = a.len();
        if n == 0 {
            return Err(ModelError::at("A", "must have at least one row".into()));
        }
        let a = matrix("A", a, n, "A is square: as many columns as rows")?;
        if b.len() != n {
            return Err(ModelError::at("B", format!("has {} rows; A has {n} (one per state component)", b.len())));
        }
        let m = b[0].len();
        if m == 0 {
            return Err(ModelError::at("B", "needs at least one column (one per control)".into()));
        }
        let b = matrix("B", b, m, "as many as row 1")?;
        let c = match c {
            None => DVector::zeros(n),
            Some(c) if c.len() != n => {
                return Err(ModelError::at("c", format!("has {} entries; A has {n} rows", c.len())));
            }
            Some(c) => {
                if let Some(v) = c.iter().find(|v| !v.is_finite()) {
                    return Err(ModelError::at("c", format!("{v} is not a finite number")));
                }
                DVector::from_column_slice(c)
            }
        };
        Ok(Linear { a, b, c })
    }
}

/// `rows` as a matrix of `cols` columns (`why` says why that many), every row that
/// long and every entry finite.
fn matrix(key: &'static str, rows: &[Vec<f64>], cols: usize, why: &str) -> Result<DMatrix<f64>, ModelError> {
    for (i, row) in rows.iter().enumerate() {
        if row.len() != cols {
            let message = format!("row {} has {} entries; it needs {cols} ({why})", i + 1, row.len());
            return Err(ModelError::at(key, message));
        }
        if let Some(v) = row.iter().find(|v| !v.is_finite()) {
            return Err(ModelError::at(key, format!("row {} holds {v}, not a finite number", i + 1)));
        }
    }
    Ok(DMatrix::from_fn(rows.len(), cols, |i, j| rows[i][j]))
}

impl Dynamics for Linear {
    fn name(&self) -> &str {
        "linear"
    }
    fn state_names(&self) -> Vec<String> {
        (1..=self.a.nrows()).map(|i| format!("x{i}")).collect()
    }
    fn control_names(&self) -> Vec<String> {
        (1..=self.b.ncols()).map(|i| format!("u{i}")).collect()
    }
    fn state_dim(&self) -> usize {
        self.a.nrows()
    }
    fn control_dim(&self) -> usize {
        self.b.ncols()
    }
    fn step(&self, x: Vector<'_>, u: Vector<'_>, mut next: VectorMut<'_>) {
        next.copy_from(&self.c);
        next.gemv(1.0, &self.a, &x, 1.0);
        next.gemv(1.0, &self.b, &u, 1.0);
    }
    fn jacobians(&self, _: Vector<'_>, _: Vector<'_>, mut fx: JacobianMut<'_>, mut fu: JacobianMut<'_>) {
        fx.copy_from(&self.a);
        fu.copy_from(&self.b);
    }
    fn adjoint_step(&self, step: AdjointStep<'_>) {
        let AdjointStep { lambda, mut lx, mut lu, .. } = step;
        lx.gemv_tr(1.0, &self.a, &lambda, 0.0);
        lu.gemv_tr(1.0, &self.b, &lambda, 0.0);
    }
    fn is_affine(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{vector, vector_mut};

    #[test]
    fn a_step_is_the_affine_map() {
        let model =
            Linear::from_rows(&[vec![1.0, 0.1], vec![0.0, 0.9]], &[vec![0.0], vec![0.1]], Some(&[0.0, -0.05])).unwrap();
        let mut next = [0.0; 2];
        model.step(vector(&[2.0, 1.0]), vector(&[3.0]), vector_mut(&mut next));
        // [2 + 0.1, 0.9 + 0.3 - 0.05]
        assert!((next[0] - 2.1).abs() < 1e-15 && (next[1] - 1.15).abs() < 1e-15, "{next:?}");
        assert_eq!((model.state_dim(), model.control_dim()), (2, 1));
    }

    #[test]
    fn bad_shapes_name_their_matrix() {
        let key = |r: Result<Linear, ModelError>| r.unwrap_err().key();
        assert_eq!(key(Linear::from_rows(&[vec![1.0, 0.0]], &[vec![1.0]], None)), Some("A"));
        assert_eq!(key(Linear::from_rows(&[vec![1.0]], &[vec![1.0], vec![2.0]], None)), Some("B"));
        assert_eq!(key(Linear::from_rows(&[vec![1.0]], &[vec![]], None)), Some("B"));
        assert_eq!(key(Linear::from_rows(&[vec![f64::NAN]], &[vec![1.0]], None)), Some("A"));
        assert_eq!(key(Linear::from_rows(&[vec![1.0]], &[vec![1.0]], Some(&[1.0, 2.0]))), Some("c"));
        assert_eq!(key(Linear::from_rows(&[], &[], None)), Some("A"));
    }
}
