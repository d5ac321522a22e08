//! Parse and check arbitrary bytes (as text), then compile what checks, under small
//! limits: nothing may panic, overflow the stack or hang. Run with
//! `RUSTC_BOOTSTRAP=1 cargo fuzz run parse_check -- -max_total_time=600`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use specc::automaton::{compile_program, CompileOptions};
use specc::logic::{check, CheckOptions};
use specc::syntax::{parse, Limits};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(file) = parse(text, Limits::default()) else { return };
    let Ok(program) = check(&file, text, &CheckOptions::default()) else { return };
    let options = CompileOptions { max_states: 2_000, max_nodes: 2_000_000, ..CompileOptions::default() };
    let _ = compile_program(&program, &options);
});
