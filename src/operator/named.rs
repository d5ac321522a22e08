//! The operator under a semiring chosen at run time (`SemiringName`): the one place a
//! name becomes a type. Front ends (the command line, the Python package) hold a
//! `NamedOperator` and never match on semiring names themselves.

use super::{BatchWorkspace, MatrixOperator, Workspace};
use crate::automaton::CompiledSpec;
use crate::semiring::{Boolean, MaxMin, MaxPlus, SemiringName, SoftMaxPlus};

/// A `MatrixOperator` whose semiring was picked by name.
#[derive(Clone, Debug)]
pub enum NamedOperator {
    /// Under `boolean`.
    Boolean(MatrixOperator<Boolean>),
    /// Under `max-min`.
    MaxMin(MatrixOperator<MaxMin>),
    /// Under `max-plus`.
    MaxPlus(MatrixOperator<MaxPlus>),
    /// Under `soft-max-plus`.
    SoftMaxPlus(MatrixOperator<SoftMaxPlus>),
}

/// Runs `$body` with `$op` bound to the inner operator, whatever its semiring.
macro_rules! each {
    ($self:expr, $op:ident => $body:expr) => {
        match $self {
            NamedOperator::Boolean($op) => $body,
            NamedOperator::MaxMin($op) => $body,
            NamedOperator::MaxPlus($op) => $body,
            NamedOperator::SoftMaxPlus($op) => $body,
        }
    };
}

impl NamedOperator {
    /// The operator of `spec` under the semiring `name`; `tau` is the soft-max-plus
    /// temperature (ignored by the others), `margin` is m >= 0 of semantics.md section 2.
    pub fn new(spec: &CompiledSpec, name: SemiringName, tau: f64, margin: f64) -> NamedOperator {
        match name {
            SemiringName::Boolean => NamedOperator::Boolean(MatrixOperator::new(spec, Boolean, margin)),
            SemiringName::MaxMin => NamedOperator::MaxMin(MatrixOperator::new(spec, MaxMin, margin)),
            SemiringName::MaxPlus => NamedOperator::MaxPlus(MatrixOperator::new(spec, MaxPlus, margin)),
            SemiringName::SoftMaxPlus => {
                NamedOperator::SoftMaxPlus(MatrixOperator::new(spec, SoftMaxPlus { tau }, margin))
            }
        }
    }

    /// The semiring's name.
    pub fn name(&self) -> SemiringName {
        match self {
            NamedOperator::Boolean(_) => SemiringName::Boolean,
            NamedOperator::MaxMin(_) => SemiringName::MaxMin,
            NamedOperator::MaxPlus(_) => SemiringName::MaxPlus,
            NamedOperator::SoftMaxPlus(_) => SemiringName::SoftMaxPlus,
        }
    }

    /// Automaton states: the length of a weight vector.
    pub fn num_states(&self) -> usize {
        each!(self, op => op.num_states())
    }

    /// State components a trace row holds.
    pub fn dim(&self) -> usize {
        each!(self, op => op.dim())
    }

    /// Scratch for this operator (`MatrixOperator::workspace`).
    pub fn workspace(&self) -> Workspace {
        each!(self, op => op.workspace())
    }

    /// alpha: one at the initial state, zero elsewhere.
    pub fn initial_weights(&self) -> Vec<f64> {
        each!(self, op => op.initial_weights())
    }

    /// q^T beta: the weight of ending now.
    pub fn final_weight(&self, q: &[f64]) -> f64 {
        each!(self, op => op.final_weight(q))
    }

    /// `out = q^T A(x)` (`MatrixOperator::step`).
    #[track_caller]
    pub fn step(&self, q: &[f64], x: &[f64], ws: &mut Workspace, out: &mut [f64]) {
        each!(self, op => op.step(q, x, ws, out))
    }

    /// The weight of the trace `xs` from `q0` (`MatrixOperator::weight`).
    #[track_caller]
    pub fn weight(&self, q0: &[f64], xs: &[f64], ws: &mut Workspace) -> f64 {
        each!(self, op => op.weight(q0, xs, ws))
    }

    /// The weight with dw/dx added into `grad` (`MatrixOperator::weight_gradient`).
    #[track_caller]
    pub fn weight_gradient(&self, q0: &[f64], xs: &[f64], ws: &mut Workspace, grad: &mut [f64]) -> f64 {
        each!(self, op => op.weight_gradient(q0, xs, ws, grad))
    }

    /// Bytes of scratch per step of a trace (`MatrixOperator::workspace_bytes_per_step`).
    pub fn workspace_bytes_per_step(&self) -> usize {
        each!(self, op => op.workspace_bytes_per_step())
    }

    /// Scratch for the batch forms (`MatrixOperator::batch_workspace`).
    pub fn batch_workspace(&self) -> BatchWorkspace {
        each!(self, op => op.batch_workspace())
    }

    /// The weights of many trajectories of `steps` rows (`MatrixOperator::weight_batch`).
    #[track_caller]
    pub fn weight_batch(&self, q0: &[f64], xs: &[f64], steps: usize, ws: &mut BatchWorkspace, weights: &mut [f64]) {
        each!(self, op => op.weight_batch(q0, xs, steps, ws, weights))
    }

    /// Their weights and gradients (`MatrixOperator::weight_gradient_batch`).
    #[track_caller]
    pub fn weight_gradient_batch(
        &self,
        q0: &[f64],
        xs: &[f64],
        steps: usize,
        ws: &mut BatchWorkspace,
        weights: &mut [f64],
        grad: &mut [f64],
    ) {
        each!(self, op => op.weight_gradient_batch(q0, xs, steps, ws, weights, grad))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::automaton::CompileOptions;
    use crate::logic::CheckOptions;

    /// Each name reaches the operator of its own semiring: the same trace weighs what
    /// the typed operator gives.
    #[test]
    fn a_name_weighs_as_its_semiring() {
        let specs =
            crate::compile_str("state x\nspec s = F (x > 1)", &CheckOptions::default(), &CompileOptions::default())
                .unwrap();
        let xs = [0.0, 0.5, 1.75];
        for name in SemiringName::ALL {
            let named = NamedOperator::new(&specs[0], name, 0.3, 0.0);
            assert_eq!(named.name(), name);
            let mut ws = named.workspace();
            let w = named.weight(&named.initial_weights(), &xs, &mut ws);
            let typed = match name {
                SemiringName::Boolean => MatrixOperator::new(&specs[0], Boolean, 0.0).weight_of(&xs),
                SemiringName::MaxMin => MatrixOperator::new(&specs[0], MaxMin, 0.0).weight_of(&xs),
                SemiringName::MaxPlus => MatrixOperator::new(&specs[0], MaxPlus, 0.0).weight_of(&xs),
                SemiringName::SoftMaxPlus => {
                    MatrixOperator::new(&specs[0], SoftMaxPlus { tau: 0.3 }, 0.0).weight_of(&xs)
                }
            };
            assert_eq!(w.to_bits(), typed.to_bits(), "{}", name.as_str());
        }
    }

    impl<S: crate::semiring::Semiring> MatrixOperator<S> {
        fn weight_of(&self, xs: &[f64]) -> f64 {
            self.weight(&self.initial_weights(), xs, &mut self.workspace())
        }
    }
}
