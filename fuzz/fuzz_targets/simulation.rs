//! Fuzz target `simulation`: see [`rhoplan_testkit::fuzz::simulation`] for what it checks.

#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| rhoplan_testkit::fuzz::simulation(data));
