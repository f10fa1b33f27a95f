//! Fuzz target `scen`: see [`rhoplan_testkit::fuzz::scen`] for what it checks.

#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| rhoplan_testkit::fuzz::scen(data));
