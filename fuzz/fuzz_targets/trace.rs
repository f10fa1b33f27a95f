//! Fuzz target `trace`: see [`rhoplan_fuzz::trace`] for what it checks.

#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| rhoplan_fuzz::trace(data));
