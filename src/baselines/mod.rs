//! The planners the paper compares against (its Table I): gradient ascent on STL
//! robustness (`stl_gradient`, what STLCG does) and a mixed-integer encoding of STL
//! robustness (`milp`). They use the same specs, models and optimiser loops as the
//! automaton planner, and their rollouts are judged by the same automaton.

pub mod linear;
#[cfg(feature = "milp")]
pub mod milp;
pub mod robustness;
pub mod stl_gradient;

#[cfg(feature = "milp")]
pub use milp::{plan_milp, MilpConfig, MilpError, MilpPlan, MilpSolver};
pub use robustness::{CircuitNode, CircuitScratch, RobustnessCircuit, Smoothing};
pub use stl_gradient::{closed_loop_objective, stl_open_loop, StlObjective, StlReplanner};

#[cfg(test)]
pub(crate) mod tests {
    use crate::automaton::{CompileOptions, CompiledSpec};
    use crate::logic::{CheckOptions, Nnf};

    /// The first spec of `src`, compiled, with its normal form.
    pub(crate) fn setup(src: &str) -> (CompiledSpec, Nnf) {
        let program = crate::check_str(src, &CheckOptions::default()).unwrap();
        let spec = crate::automaton::compile_spec(&program, &program.specs[0], &CompileOptions::default()).unwrap();
        (spec, program.specs[0].nnf())
    }
}
