//! Fuzz target `scen`: see [`rhoplan_fuzz::scen`] for what it checks.

#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| rhoplan_fuzz::scen(data));
