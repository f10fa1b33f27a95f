//! What rhoplan's tests and fuzz targets share, so that none includes another's file: the
//! checks behind the fuzz targets ([`fuzz`]), which the library's tests also feed with bounded
//! random inputs, and the proptest set-up of every property test ([`proptest_config`]).

pub mod fuzz;

use proptest::test_runner::Config;

/// The proptest configuration of a property test: `PROPTEST_CASES` cases if set, else
/// `default_cases`, and no regression files in the source tree (a failure prints its minimal
/// input; a reader's goes to `fuzz/regressions/<target>/`).
pub fn proptest_config(default_cases: u32) -> Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default_cases);
    Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    }
}
