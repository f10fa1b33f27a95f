//! Fuzz target `config`: see [`rhoplan_testkit::fuzz::config`] for what it checks.

#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| rhoplan_testkit::fuzz::config(data));
