//! What rhoplan's tests and fuzz targets share, so that none includes another's file: the
//! checks behind the fuzz targets ([`fuzz`]), which the library's tests also feed with bounded
//! random inputs, the proptest set-up of every property test ([`proptest_config`]), and the
//! size of a test in each tier ([`scaled`]).
//!
//! Two tiers run the same tests: the first, `cargo test --workspace`, unoptimised and quick
//! to build; the long one, `cargo test --release --workspace -- --include-ignored`, built
//! optimised, with every property's full number of cases, the full size of the scale tests
//! and the tests ignored in the first.

pub mod fuzz;

use proptest::test_runner::Config;

/// Whether this is the long tier: an optimised build (no debug assertions).
pub const LONG_TIER: bool = !cfg!(debug_assertions);

/// `first` in the first tier, `long` in the long tier ([`LONG_TIER`]).
pub fn scaled<T>(first: T, long: T) -> T {
    if LONG_TIER {
        long
    } else {
        first
    }
}

/// The proptest configuration of a property test: `PROPTEST_CASES` cases if set, else
/// `cases` in the long tier and an eighth of them (at least 2) in the first ([`scaled`]);
/// and no regression files in the source tree (a failure prints its minimal input; a
/// reader's goes to `fuzz/regressions/<target>/`).
pub fn proptest_config(cases: u32) -> Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(scaled((cases / 8).max(2), cases));
    Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    }
}
