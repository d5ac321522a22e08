//! The integration tests, one crate: through the public API and the `specc` binary.
//! One test binary, not one per file: each binary is linked with the release
//! profile's thin LTO, and twenty of them took most of a cold `cargo test --release`.

mod common;

mod alphabet_properties;
mod automaton_properties;
mod automaton_snapshots;
mod baseline_properties;
mod cli;
mod compiled_format;
mod conformance_ltlf;
mod conformance_stl;
mod diagnostics;
mod factored_guards;
mod front_end_properties;
mod hoa;
mod hostile;
mod monitor_properties;
mod operator_properties;
mod planning;
mod sharing_properties;
mod sweep;
