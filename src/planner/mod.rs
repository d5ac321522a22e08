//! Planning with automaton objectives (semantics.md section 4): the objective and its
//! exact control gradient (`objective`), open loop (paper Alg. 1, `open_loop`) and
//! receding horizon (Alg. 2, `mpc`).
//!
//! The objective is the operator's weight of the rollout x_0..x_H from a memoised
//! weight vector q; its gradient with respect to the controls is the runtime's
//! dw/dx_t pulled back through the dynamics (the discrete adjoint), exact.
//! Acceptance (and so t*) is always decided by the Boolean run of the automaton.

mod cancel;
pub mod environment;
pub mod guided;
pub mod mpc;
mod objective;
mod open_loop;
mod optimizer;
pub mod portfolio;
pub mod route;
mod track;

mod error;

pub use cancel::Cancel;
pub use error::PlanError;
pub use objective::{check_state, Acceptance, ControlObjective, Memoised, Objective};
pub use open_loop::{climb, effort, open_loop, After, Climb, Init, OpenLoopConfig, Plan};
pub use optimizer::{project, Method};

pub(crate) use open_loop::initial_controls;
