//! Arbitrary text as a scenario file: parsing, validation and `helicoid solve` never
//! panic; a successful answer is finite.
#![no_main]

use helicoid_solve::scenario::Scenario;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(s) = Scenario::from_yaml(text) else { return };
    if let Ok(out) = helicoid_solve::solve::solve(&s) {
        assert!(out.forces.iter().flatten().all(|x| x.is_finite()));
        assert!(out.utilization.iter().all(|x| x.is_finite()));
    }
});
