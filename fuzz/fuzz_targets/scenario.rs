//! Read arbitrary bytes as a scenario file over a fixed spec and resolve it as
//! `specc plan` does (every value validated, memory estimated): nothing may panic,
//! overflow the stack or hang. Planning itself is left out: a valid scenario may ask
//! for minutes of work. Run with
//! `RUSTC_BOOTSTRAP=1 cargo fuzz run scenario -- -max_total_time=600`.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use specc::scenario::{setup_from, Scenario};

const SPEC: &str = "state x, y\nparam r = 0.4\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\n\
                    pred blue = dist((x, y), (0, 0)) <= r\nspec reach = F goal & G !blue\n";

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(scenario) = toml::from_str::<Scenario>(text) else { return };
    let read_spec = |_: &Path| Ok(SPEC.to_string());
    let _ = setup_from(Path::new("fuzz.toml"), scenario, text, &read_spec);
});
