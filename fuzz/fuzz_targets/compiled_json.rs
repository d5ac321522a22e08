//! Read arbitrary bytes as a compiled-JSON file; whatever loads must also build an
//! operator and weigh a short trace: nothing may panic, overflow the stack or hang.
//! Run with `RUSTC_BOOTSTRAP=1 cargo fuzz run compiled_json -- -max_total_time=600`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use specc::automaton::export::from_json;
use specc::operator::MatrixOperator;
use specc::semiring::MaxPlus;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(specs) = from_json(text) else { return };
    for spec in &specs {
        if spec.state.len() > 64 || spec.automaton.num_states() > 10_000 {
            continue;
        }
        let operator = MatrixOperator::new(spec, MaxPlus, 0.0);
        let trace = vec![0.5; 3 * spec.state.len()];
        let mut ws = operator.workspace();
        let _ = operator.weight(&operator.initial_weights(), &trace, &mut ws);
        let _ = specc::automaton::export::to_json_text(std::slice::from_ref(spec));
    }
});
