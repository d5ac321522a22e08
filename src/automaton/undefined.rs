//! Where a trace gives a predicate no value: `mu(x)` NaN (`sqrt(x)` at x < 0, `0/0`).
//! semantics.md defines a letter by `mu_i(x) >= 0`, and the weight and robustness
//! from the values; a NaN is neither side of 0, so no letter, weight or robustness
//! exists for such a trace. Runtimes find the first such sample here to say so.

use std::fmt;

use super::CompiledSpec;

/// The first sample, in time and then in predicate order, whose value is NaN.
#[derive(Clone, Debug, PartialEq)]
pub struct UndefinedValue {
    /// The spec's name.
    pub spec: String,
    /// Index of the predicate, and how it was written.
    pub predicate: usize,
    /// The predicate as written.
    pub text: String,
    /// The step (row of the trace, from 0) and the state there.
    pub step: usize,
    /// Each state component by name, with its value.
    pub state: Vec<(String, f64)>,
}

impl fmt::Display for UndefinedValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let at: Vec<String> = self.state.iter().map(|(n, v)| format!("{n} = {v}")).collect();
        write!(
            f,
            "spec `{}`: the predicate `{}` has no value (NaN) at step {} ({}), so the trace has no letter there and no weight",
            self.spec,
            self.text,
            self.step,
            at.join(", ")
        )
    }
}

impl std::error::Error for UndefinedValue {}

impl CompiledSpec {
    /// The first NaN predicate value of `xs` (rows of `state.len()` values), if any.
    pub fn undefined_value(&self, xs: &[f64]) -> Option<UndefinedValue> {
        let dim = self.state.len().max(1);
        for (step, x) in xs.chunks_exact(dim).enumerate() {
            if let Some(i) = self.predicates.iter().position(|p| p.mu.eval(x).is_nan()) {
                return Some(UndefinedValue {
                    spec: self.name.clone(),
                    predicate: i,
                    text: self.predicates[i].text.clone(),
                    step,
                    state: self.state.iter().cloned().zip(x.iter().copied()).collect(),
                });
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use crate::automaton::{compile_program, CompileOptions};

    #[test]
    fn the_first_nan_sample_is_named() {
        let program =
            crate::check_str("state x, y\nspec s = F (y > 0 & sqrt(x) > 0.5)\n", &Default::default()).unwrap();
        let spec = &compile_program(&program, &CompileOptions::default()).unwrap()[0];
        assert_eq!(spec.undefined_value(&[1.0, 0.0, 4.0, 1.0]), None);
        let u = spec.undefined_value(&[1.0, 0.0, -1.0, 1.0, -2.0, 0.0]).expect("x = -1 at step 1");
        assert_eq!((u.step, u.text.as_str()), (1, "sqrt(x) > 0.5"));
        assert!(u.to_string().contains("at step 1 (x = -1, y = 1)"), "{u}");
    }
}
