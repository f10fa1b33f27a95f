//! Fuzz target `map`: see [`rhoplan_testkit::fuzz::map`] for what it checks.

#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| rhoplan_testkit::fuzz::map(data));
