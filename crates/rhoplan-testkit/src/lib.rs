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

use proptest::test_runner::{Config, RngSeed};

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
/// random cases in the long tier, the same ones at every run of the first (`PROPTEST_RNG_SEED`
/// overrides its seed), so that it is reproducible and takes the same time; and no
/// regression files in the source tree (a failure prints its minimal input; a reader's goes
/// to `fuzz/regressions/<target>/`).
pub fn proptest_config(cases: u32) -> Config {
    let var = |key: &str| std::env::var(key).ok();
    let cases = var("PROPTEST_CASES")
        .and_then(|v| v.parse().ok())
        .unwrap_or(scaled((cases / 8).max(2), cases));
    let seed = var("PROPTEST_RNG_SEED")
        .and_then(|v| v.parse().ok())
        .map(RngSeed::Fixed);
    Config {
        cases,
        failure_persistence: None,
        rng_seed: seed.unwrap_or(scaled(RngSeed::Fixed(FIRST_TIER_SEED), RngSeed::Random)),
        ..Config::default()
    }
}

/// The seed of the first tier's property cases.
const FIRST_TIER_SEED: u64 = 1;
