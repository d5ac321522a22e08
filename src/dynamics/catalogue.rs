//! The built-in models by scenario name, built from what a scenario's `[model]`
//! table gives (docs/scenarios.md, "Models"): the dimension from x0's length, the
//! bicycle's wheelbase, the linear model's matrices.

use super::{Bicycle, CarFollowing, DoubleIntegrator, Dynamics, Linear, ModelError, SingleIntegrator, Unicycle};

/// Names the scenario's `dynamics` key takes.
pub const BUILTIN: [&str; 6] = ["single-integrator", "double-integrator", "unicycle", "bicycle", "linear", "acc"];

/// The bicycle's wheelbase when the scenario gives none, metres.
pub const DEFAULT_WHEELBASE: f64 = 0.5;

/// What a built-in model is made from: the `[model]` keys that shape it.
#[derive(Clone, Debug, Default)]
pub struct ModelParams<'a> {
    /// The `dynamics` name.
    pub name: &'a str,
    /// The time step, seconds (checked positive by the caller).
    pub dt: f64,
    /// The length of x0: the dimension of the integrators.
    pub state_len: usize,
    /// The bicycle's `wheelbase`.
    pub wheelbase: Option<f64>,
    /// The linear model's `A`, as rows.
    pub a: Option<&'a [Vec<f64>]>,
    /// The linear model's `B`, as rows.
    pub b: Option<&'a [Vec<f64>]>,
    /// The linear model's drift `c`.
    pub c: Option<&'a [f64]>,
}

/// The model `params` describe; an error naming the key at fault (`dynamics`, `x0`,
/// `wheelbase`, `A`, `B`, `c`) when it cannot be built. Keys a model does not read
/// are refused rather than ignored: a wheelbase given to a unicycle is a mistake.
pub fn build(params: &ModelParams<'_>) -> Result<Box<dyn Dynamics>, ModelError> {
    let ModelParams { name, dt, state_len, .. } = *params;
    let unread = [
        ("wheelbase", params.wheelbase.is_some() && name != "bicycle", "bicycle"),
        ("A", params.a.is_some() && name != "linear", "linear"),
        ("B", params.b.is_some() && name != "linear", "linear"),
        ("c", params.c.is_some() && name != "linear", "linear"),
    ];
    if let Some((key, _, reader)) = unread.iter().find(|(_, given, _)| *given) {
        return Err(ModelError::at(key, format!("only the `{reader}` model reads `{key}`; this is `{name}`")));
    }
    Ok(match name {
        "single-integrator" => {
            if state_len == 0 {
                return Err(ModelError::at("x0", "needs at least one component (the dimension is its length)".into()));
            }
            Box::new(SingleIntegrator { dt, dim: state_len })
        }
        "double-integrator" => {
            if state_len == 0 || state_len % 2 != 0 {
                let message = format!(
                    "has {state_len} components; the double integrator's state is d positions then d velocities, an even length of at least 2"
                );
                return Err(ModelError::at("x0", message));
            }
            Box::new(DoubleIntegrator { dt, dim: state_len / 2 })
        }
        "unicycle" => Box::new(Unicycle { dt }),
        "bicycle" => {
            let wheelbase = params.wheelbase.unwrap_or(DEFAULT_WHEELBASE);
            if !(wheelbase.is_finite() && wheelbase > 0.0) {
                return Err(ModelError::at("wheelbase", format!("{wheelbase} is not a positive length")));
            }
            Box::new(Bicycle { dt, wheelbase })
        }
        "linear" => {
            let (Some(a), Some(b)) = (params.a, params.b) else {
                let missing = if params.a.is_none() { "A" } else { "B" };
                let message = format!("the linear model needs `A` (n x n) and `B` (n x m); `{missing}` is missing");
                return Err(ModelError::at("dynamics", message));
            };
            Box::new(Linear::from_rows(a, b, params.c)?)
        }
        "acc" => Box::new(CarFollowing { dt }),
        _ => {
            let message = format!("unknown model `{name}`; the models are {}", BUILTIN.join(", "));
            return Err(ModelError::at("dynamics", message));
        }
    })
}

/// Whether the model's state length comes from x0 (the integrators) or from the
/// scenario's matrices sized to it (`linear`), rather than being fixed by the model.
pub fn sized_by_x0(name: &str) -> bool {
    matches!(name, "single-integrator" | "double-integrator" | "linear")
}

/// A built-in model at its paper dimensions (the planar integrators), for code that
/// names a model without a scenario; None for an unknown name or for `linear`, which
/// needs matrices.
pub fn builtin(name: &str, dt: f64) -> Option<Box<dyn Dynamics>> {
    let state_len = match name {
        "single-integrator" => 2,
        "double-integrator" | "bicycle" | "acc" => 4,
        "unicycle" => 5,
        _ => return None,
    };
    build(&ModelParams { name, dt, state_len, ..ModelParams::default() }).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(p: ModelParams<'_>) -> Option<&'static str> {
        build(&p).err().and_then(|e| e.key())
    }

    #[test]
    fn the_dimension_comes_from_x0() {
        let p = |name, state_len| ModelParams { name, dt: 0.1, state_len, ..ModelParams::default() };
        let si = build(&p("single-integrator", 3)).unwrap();
        assert_eq!((si.state_dim(), si.control_dim()), (3, 3));
        let di = build(&p("double-integrator", 6)).unwrap();
        assert_eq!((di.state_dim(), di.control_dim()), (6, 3));
        assert_eq!(key(p("double-integrator", 5)), Some("x0"));
        assert_eq!(key(p("single-integrator", 0)), Some("x0"));
        assert_eq!(key(p("hovercraft", 2)), Some("dynamics"));
    }

    #[test]
    fn keys_a_model_does_not_read_are_refused() {
        let rows = [vec![1.0]];
        let p = ModelParams { name: "unicycle", dt: 0.1, state_len: 5, wheelbase: Some(1.0), ..Default::default() };
        assert_eq!(key(p), Some("wheelbase"));
        let p = ModelParams { name: "bicycle", dt: 0.1, state_len: 4, a: Some(&rows), ..Default::default() };
        assert_eq!(key(p), Some("A"));
        let p = ModelParams { name: "bicycle", dt: 0.1, state_len: 4, wheelbase: Some(-1.0), ..Default::default() };
        assert_eq!(key(p), Some("wheelbase"));
        let p = ModelParams { name: "linear", dt: 0.1, state_len: 1, a: Some(&rows), ..Default::default() };
        assert_eq!(key(p), Some("dynamics"));
    }
}
