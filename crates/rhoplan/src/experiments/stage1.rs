//! Stage 1, collision research: collisions and repeats per step (Fig. 4, 5), the realised share
//! of predictions by rank, and the derived ρ table.

use super::statistics::{bootstrap_ratio, Bounds, Interval, BOOTSTRAP_RESAMPLES};
use super::{RunKey, RunRecord, Stage, StepSeries, Study, LAST_BOUND, MAX_DERIVED_RANGE};
use crate::metrics::{RunMetrics, RANKS};
use crate::range::{RangeError, RangeTable};

/// The realised share of stage 1's predictions at one rate: per rank r = 1…[`RANKS`], the
/// predictions summed over the rate's runs (each counted once, at its first sighting), how
/// many of them happened, and the 95 % interval of the share over the simulations.
#[derive(Debug, Clone, PartialEq)]
pub struct RankShares {
    /// ω.
    pub omega: f64,
    /// Σ predicted collisions at rank r (index r − 1).
    pub predicted: [u64; RANKS],
    /// Σ of those that happened.
    pub realized: [u64; RANKS],
    /// The percentile bootstrap 95 % interval of p_r, the simulations resampled (`None` with
    /// no prediction at r).
    pub bounds: [Option<Bounds>; RANKS],
}

impl RankShares {
    /// The shares of the runs `per_sim` (one run per simulation) at rate ω, the bootstrap
    /// seeded by `seed`.
    pub fn of<'a>(
        omega: f64,
        per_sim: impl IntoIterator<Item = &'a RunMetrics>,
        seed: u64,
    ) -> Self {
        let runs: Vec<&RunMetrics> = per_sim.into_iter().collect();
        let mut shares = RankShares {
            omega,
            predicted: [0; RANKS],
            realized: [0; RANKS],
            bounds: [None; RANKS],
        };
        for r in &runs {
            for i in 0..RANKS {
                shares.predicted[i] += r.rank_predicted[i];
                shares.realized[i] += r.rank_realized[i];
            }
        }
        for i in 0..RANKS {
            let units: Vec<(f64, f64)> = runs
                .iter()
                .map(|r| (r.rank_realized[i] as f64, r.rank_predicted[i] as f64))
                .collect();
            if shares.predicted[i] > 0 {
                shares.bounds[i] = bootstrap_ratio(&units, BOOTSTRAP_RESAMPLES, seed);
            }
        }
        shares
    }

    /// p_r(ω) = Σ realised / Σ predicted at rank r (1-based), `None` with no prediction at r
    /// (or r outside 1…[`RANKS`]).
    pub fn share(&self, rank: usize) -> Option<f64> {
        if rank == 0 || rank > RANKS {
            return None;
        }
        let (p, r) = (self.predicted[rank - 1], self.realized[rank - 1]);
        (p > 0).then(|| r as f64 / p as f64)
    }

    /// The lower end of p_r's 95 % interval (`None` with no prediction at r).
    pub fn low(&self, rank: usize) -> Option<f64> {
        self.bounds.get(rank.checked_sub(1)?)?.map(|b| b.low)
    }

    /// The upper end of p_r's 95 % interval.
    pub fn high(&self, rank: usize) -> Option<f64> {
        self.bounds.get(rank.checked_sub(1)?)?.map(|b| b.high)
    }
}

/// How a derived ρ came about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DerivedBy {
    /// The largest r ≤ 5 whose ranks 1…r all have the lower bound of p_j ≥ θ.
    Threshold,
    /// Rank 1 already fails: the floor ρ = 1 (the nearest collision is always resolved).
    Floor,
    /// No prediction at any rank (no collision seen): ρ = 5, resolve all.
    NoPredictions,
    /// Lowered to the ρ of a smaller ω: a faster-changing map never earns a longer range.
    Monotone,
}

impl DerivedBy {
    /// A short name for tables: `threshold`, `floor`, `no-predictions` or `monotone`.
    pub fn name(self) -> &'static str {
        match self {
            DerivedBy::Threshold => "threshold",
            DerivedBy::Floor => "floor",
            DerivedBy::NoPredictions => "no-predictions",
            DerivedBy::Monotone => "monotone",
        }
    }
}

/// The derived-table rule at one rate: ρ(ω) = the largest r in 1…[`MAX_DERIVED_RANGE`] such
/// that for every rank j ≤ r the lower end of the 95 % interval of p_j(ω) is ≥ θ (ρ = r
/// resolves ranks 1…r, so all of them must be likely to come true); ranks without predictions
/// pass; 1 if rank 1 fails (the nearest collision is always resolved);
/// [`MAX_DERIVED_RANGE`] if there is no prediction at all (nothing says far collisions vanish,
/// so nothing is left out: the paper's value at ω = 0). [`Stage1::from_records`] then makes
/// the rates' values non-increasing in ω ([`DerivedBy::Monotone`]).
pub fn derive_range(shares: &RankShares, theta: f64) -> (u32, DerivedBy) {
    let max = MAX_DERIVED_RANGE as usize;
    if (1..=max).all(|r| shares.share(r).is_none()) {
        return (MAX_DERIVED_RANGE, DerivedBy::NoPredictions);
    }
    let mut rho = 0;
    for r in 1..=max {
        if shares.share(r).is_some() && shares.low(r).is_none_or(|low| low < theta) {
            break;
        }
        rho = r as u32;
    }
    if rho == 0 {
        (1, DerivedBy::Floor)
    } else {
        (rho, DerivedBy::Threshold)
    }
}

/// The first rule of the model, for comparison: the largest r ≤ [`MAX_DERIVED_RANGE`] with the
/// point share p_r ≥ θ, ranks below r not looked at; 1 if none, 5 without predictions.
pub fn derive_range_first_rule(shares: &RankShares, theta: f64) -> u32 {
    let max = MAX_DERIVED_RANGE as usize;
    if (1..=max).all(|r| shares.share(r).is_none()) {
        return MAX_DERIVED_RANGE;
    }
    (1..=max)
        .rev()
        .find(|&r| shares.share(r).is_some_and(|p| p >= theta))
        .map_or(1, |r| r as u32)
}

/// The derived ρ table as upper bounds: the bound of ω_i is the midpoint between ω_i and
/// ω_{i+1} (the last one [`LAST_BOUND`]); neighbouring rows with the same ρ are joined.
/// `rates` must be strictly increasing and as long as `ranges`.
///
/// # Errors
/// As [`RangeTable::new`] (empty, or rates not increasing).
pub fn derived_table(rates: &[f64], ranges: &[u32]) -> Result<RangeTable, RangeError> {
    let mut rows: Vec<(f64, u32)> = Vec::new();
    for (i, (&omega, &rho)) in rates.iter().zip(ranges).enumerate() {
        let bound = match rates.get(i + 1) {
            Some(next) => (omega + next) / 2.0,
            None => LAST_BOUND.max(omega),
        };
        match rows.last_mut() {
            Some(last) if last.1 == rho => last.0 = bound,
            _ => rows.push((bound, rho)),
        }
    }
    RangeTable::new(rows)
}

/// [`derived_table`] of a study's rates, which it validates increasing; for rates that are
/// not, one row of the first value (`empty` without any) up to [`LAST_BOUND`].
pub(super) fn derived_table_or(rates: &[f64], values: &[u32], empty: u32) -> RangeTable {
    derived_table(rates, values).unwrap_or_else(|_| {
        let value = values.first().copied().unwrap_or(empty).max(1);
        RangeTable::new(vec![(LAST_BOUND, value)]).unwrap_or_else(|_| RangeTable::paper())
    })
}

/// Stage 1 per rate and step: the mean collisions per robot (2 × pairs / n) and the mean
/// repeated collisions (pairs), over the rate's simulations.
#[derive(Debug, Clone, PartialEq)]
pub struct Stage1Row {
    /// Index of ω in the study's rates.
    pub rate: usize,
    /// ω.
    pub omega: f64,
    /// The step t, from 1.
    pub t: u32,
    /// Collisions per robot at step t.
    pub collisions_per_robot: Interval,
    /// Repeated collisions at step t.
    pub repeated: Interval,
}

/// One row of the derived table beside the paper's Table II.
#[derive(Debug, Clone, PartialEq)]
pub struct DerivedRow {
    /// ω.
    pub omega: f64,
    /// The realised shares at ω.
    pub shares: RankShares,
    /// The derived ρ.
    pub rho: u32,
    /// How it came about.
    pub by: DerivedBy,
    /// The paper's ρ at ω (Table II as upper bounds, [`RangeTable::paper`]).
    pub paper: u32,
}

/// The results of stage 1.
#[derive(Debug, Clone)]
pub struct Stage1 {
    /// Per rate and step, in order (ω, t).
    pub steps: Vec<Stage1Row>,
    /// Per rate: p_r, the derived ρ and the paper's.
    pub derived: Vec<DerivedRow>,
    /// The derived table, as upper bounds.
    pub table: RangeTable,
}

impl Stage1 {
    /// Stage 1's results from its records (`(key, record)` pairs of stage 1; others are
    /// ignored). Rates without a record give no step rows and ρ = 5 (no predictions).
    pub fn from_records<'a>(
        study: &Study,
        records: impl IntoIterator<Item = (RunKey, &'a RunRecord)>,
    ) -> Stage1 {
        let mut by_rate: Vec<Vec<&RunRecord>> = vec![Vec::new(); study.rates.len()];
        for (key, record) in records {
            if key.stage == Stage::Research && key.rate < by_rate.len() {
                by_rate[key.rate].push(record);
            }
        }
        let robots = study.robots.max(1) as f64;
        let mut steps = Vec::new();
        let mut derived = Vec::new();
        for (rate, runs) in by_rate.iter().enumerate() {
            let omega = study.rates[rate];
            let series: Vec<&StepSeries> = runs.iter().filter_map(|r| r.steps.as_ref()).collect();
            let len = series
                .iter()
                .map(|s| s.collisions_found.len().min(s.collisions_repeated.len()))
                .min()
                .unwrap_or(0);
            for i in 0..len {
                let per_robot: Vec<f64> = series
                    .iter()
                    .map(|s| 2.0 * f64::from(s.collisions_found[i]) / robots)
                    .collect();
                let repeated: Vec<f64> = series
                    .iter()
                    .map(|s| f64::from(s.collisions_repeated[i]))
                    .collect();
                steps.push(Stage1Row {
                    rate,
                    omega,
                    t: i as u32 + 1,
                    collisions_per_robot: Interval::of(&per_robot),
                    repeated: Interval::of(&repeated),
                });
            }
            let shares = RankShares::of(omega, runs.iter().map(|r| &r.metrics), study.seed);
            let (mut rho, mut by) = derive_range(&shares, study.theta);
            if let Some(last) = derived.last() {
                let last: &DerivedRow = last;
                if rho > last.rho {
                    (rho, by) = (last.rho, DerivedBy::Monotone);
                }
            }
            derived.push(DerivedRow {
                omega,
                shares,
                rho,
                by,
                paper: RangeTable::paper().lookup(omega),
            });
        }
        let ranges: Vec<u32> = derived.iter().map(|d| d.rho).collect();
        let table = derived_table_or(&study.rates, &ranges, 1);
        Stage1 {
            steps,
            derived,
            table,
        }
    }

    /// Per rate: the mean over steps (and simulations) of the repeated collisions per step,
    /// and the peak over steps of the mean curve.
    pub fn repeat_levels(&self, study: &Study) -> Vec<RepeatLevel> {
        (0..study.rates.len())
            .filter_map(|rate| {
                let means: Vec<f64> = self
                    .steps
                    .iter()
                    .filter(|s| s.rate == rate)
                    .filter_map(|s| s.repeated.mean)
                    .collect();
                (!means.is_empty()).then(|| RepeatLevel {
                    omega: study.rates[rate],
                    mean: means.iter().sum::<f64>() / means.len() as f64,
                    peak: means.iter().copied().fold(0.0, f64::max),
                })
            })
            .collect()
    }
}

/// The level of the repeated collisions per step at one rate (the paper's Fig. 5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RepeatLevel {
    /// ω.
    pub omega: f64,
    /// Mean over all steps of the mean repeated collisions per step.
    pub mean: f64,
    /// Largest mean repeated collisions at any one step.
    pub peak: f64,
}

/// The smallest ω of `levels` from which on (for it and every larger ω) `level` is below 1
/// (the paper: "at higher frequencies less than one collision recurs", ω ≈ 5). `None` when
/// even the largest ω repeats one collision per step or more.
pub fn repeat_threshold(
    levels: &[RepeatLevel],
    level: impl Fn(&RepeatLevel) -> f64,
) -> Option<f64> {
    let mut threshold = None;
    for l in levels.iter().rev() {
        if level(l) < 1.0 {
            threshold = Some(l.omega);
        } else {
            break;
        }
    }
    threshold
}
