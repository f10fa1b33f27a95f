//! Fuzz target `trace`: see [`rhoplan_testkit::fuzz::trace`] for what it checks.

#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| rhoplan_testkit::fuzz::trace(data));
