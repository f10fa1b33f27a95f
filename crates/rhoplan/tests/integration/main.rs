//! The library's integration tests, as one test binary (one link instead of nine): each module
//! is one theme, run with `cargo test -p rhoplan --test integration [MODULE::]`.

mod bounded_search;
mod connected;
mod joint_motion;
mod joint_plan;
mod lacam;
mod lifelong;
mod movingai;
mod parallel;
mod pibt;
mod properties;
mod readers;
mod replanning;
mod revealed;
mod static_case;
mod stress;
mod turning;
mod visibility;
