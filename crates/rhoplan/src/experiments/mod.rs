//! The experiments: the paper's two-stage study as data.
//!
//! A [`Study`] is the list of settings of the paper's study (Table I by default). From it come
//! the canonical run list ([`Study::runs`]), the seed of every run ([`run_seed`]: from the
//! master seed and the simulation number only, so that simulation s sees the same map,
//! robots, targets and change stream at every ω and under every policy — common random
//! numbers, which make every comparison paired — and the result does not depend on the order
//! or the machine the runs are done on), and the
//! [`Config`](crate::config::Config) of each run. A finished run is a [`RunRecord`]; from the records come the
//! statistics of both stages:
//!
//! - stage 1, collision research ([`Stage1::from_records`]): per ω and step the mean
//!   collisions per robot (the paper's Fig. 4) and the repeated collisions (Fig. 5), the
//!   realised share p_r(ω) of predicted collisions by rank r ([`RankShares`]) and the
//!   derived ρ table ([`derive_range`], [`derived_table`]);
//! - stage 2, the algorithm ([`Stage2Row::from_records`]): per ω and policy, the means and
//!   95 % intervals ([`Interval`]) of cs, cf and the price of laziness, and the reduction
//!   factors against `none` ([`reduction`]);
//! - with [`Study::motions`], stage 2 under each motion layer side by side, paired by
//!   simulation ([`MotionRuns`]); the statistics above are those of the first layer.
//!
//! A study may run on a given map ([`StudyMap`], e.g. a MovingAI benchmark map) instead of a
//! generated map per run: its starts and targets then come from a scenario file (the rows of
//! [`ScenRows`]) or are drawn per run from the run's seed, and `dynamic_share` % of its
//! obstacles are dynamic.
//!
//! Everything here is pure: no files, no threads, no printing. The `rhoplan paper` command
//! runs the list in parallel and writes the files.
//!
//! # Example
//! ```
//! use rhoplan::experiments::{Stage, Study};
//! let study = Study { rates: vec![0.0, 10.0], sims: 2, steps: 20, robots: 5,
//!                     width: 16, height: 16, ..Study::default() };
//! let runs = study.runs();
//! // Stage 1: 2 rates × 2 sims; stage 2: 2 rates × 12 policies × 2 sims.
//! assert_eq!(runs.len(), 4 + 48);
//! assert_eq!(runs[0].stage, Stage::Research);
//! let (record, _timings) = study.simulate(&runs[0], &Default::default()).unwrap();
//! assert_eq!(record.stage, 1);
//! ```

mod empirical;
mod motions;
mod paired;
mod policy;
mod premise;
mod records;
mod runs;
mod stage1;
mod stage2;
mod statistics;
mod study;
mod study_map;
#[cfg(test)]
mod tests;

pub use empirical::{empirical_table, Candidate, Empirical, EmpiricalRow, Tolerance};
pub use motions::{MotionRuns, MOTION_METRICS};
pub use paired::{run_metric, PairedReduction, PairedRuns};
pub use policy::{PolicyKind, StudyPolicy, ADAPTIVE_DERIVED, ADAPTIVE_EMPIRICAL, WINDOW_DERIVED};
pub use premise::{
    derive_window, MeanTtc, Premise, PremiseBand, PremiseRow, Share, BANDS, MAX_DERIVED_WINDOW,
    MIN_REPORTED,
};
pub use records::{RunRecord, StepSeries};
pub use runs::{run_seed, RunKey, Shard, Stage};
pub use stage1::{
    derive_range, derive_range_first_rule, derived_table, repeat_threshold, DerivedBy, DerivedRow,
    RankShares, RepeatLevel, Stage1, Stage1Row,
};
pub use stage2::{policy_reduction, reduction, Band, Reduction, Stage2Row, STAGE2_METRICS};
pub use statistics::{bootstrap_ratio, t_quantile_95, Bounds, Interval, BOOTSTRAP_RESAMPLES};
pub use study::{ModelChoices, SimulateError, Study, StudyError, Tables};
pub use study_map::{MapData, ScenRows, StudyMap};

/// The rates of map change ω of the paper's Table I, in % per step.
pub const PAPER_RATES: [f64; 14] = [
    0.0, 0.04, 0.4, 1.0, 2.0, 3.0, 4.0, 5.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0,
];

/// The fixed time window W of the study's `window:W` policy, in steps (our choice: the
/// window the default adaptive window table gives for 2.5 < ω̂ ≤ 7.5, i.e. ω = 3, 4, 5, the
/// middle of the study).
pub const STUDY_WINDOW: u32 = 5;

/// The largest range the derived table gives (the paper's Table II tops out at 5).
pub const MAX_DERIVED_RANGE: u32 = 5;

/// The default threshold θ of the derived-table rule.
pub const DEFAULT_THETA: f64 = 0.5;

/// The boundary between the low and the high rates: low is ω < 5 (the paper's ω ≤ 4, its
/// Fig. 4a/5a), high is ω ≥ 5 (Fig. 4b/5b).
pub const HIGH_RATE: f64 = 5.0;

/// The upper bound of the last row of a derived table (ω is a percentage).
pub const LAST_BOUND: f64 = 100.0;

/// Whether two rates are the same ω (up to a rounding in a file).
fn same_rate(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}
