//! The command's end-to-end tests, as one test binary (one link instead of five): each module
//! runs the `rhoplan` binary (or, for `large`, the warehouse run of `rhoplan-bench`) on one
//! theme. `cargo test --test commands [MODULE::]` runs them.

mod bad_input;
mod cli;
mod common;
mod display;
mod large;
mod lorr;
mod lorr_2024;
mod paper;
mod solve;
