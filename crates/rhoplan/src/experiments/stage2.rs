//! Stage 2, the algorithm: per ω and policy the means and intervals of every measure, and the
//! reduction factors against `none`.

use super::paired::run_metric;
use super::statistics::Interval;
use super::{RunKey, RunRecord, Stage, Study, HIGH_RATE};
use crate::metrics::RunMetrics;

/// Stage 2 per rate and policy: means and 95 % intervals over the simulations.
#[derive(Debug, Clone, PartialEq)]
pub struct Stage2Row {
    /// Index of ω in the study's rates.
    pub rate: usize,
    /// ω.
    pub omega: f64,
    /// Index of the policy in the study's policies.
    pub policy: usize,
    /// Runs aggregated.
    pub runs: usize,
    /// cs: calls of the collision avoidance function.
    pub cs: Interval,
    /// cf: calls of the collision search function.
    pub cf: Interval,
    /// Collisions found before avoidance.
    pub collisions_found: Interval,
    /// Collisions in range left unresolved.
    pub collisions_unresolved: Interval,
    /// Avoidance calls that found no resolution.
    pub failed_resolutions: Interval,
    /// Replans because a path was blocked.
    pub replans: Interval,
    /// Safety waits of the motion-control check.
    pub safety_waits: Interval,
    /// Collisions in the executed motion (must be 0).
    pub executed_collisions: Interval,
    /// Arrival rate arrived / n, computed from the counts.
    pub arrival_rate: Interval,
    /// Makespan, over the runs where every robot arrived (its `n` says how many).
    pub makespan: Interval,
    /// Sum of path lengths (moves).
    pub sum_of_path_lengths: Interval,
    /// Sum of costs (arrival times).
    pub sum_of_costs: Interval,
    /// Surprises: moves refused by an obstacle the robot did not know of (0 with global
    /// knowledge; not among [`STAGE2_METRICS`], so that `stage2.csv` keeps its columns).
    pub surprises: Interval,
    /// Slots overdrawn per run (0 under the range rule `both`).
    pub overdrawn: Interval,
}

/// The metric columns of [`Stage2Row`], in the order of `stage2.csv`.
pub const STAGE2_METRICS: [&str; 13] = [
    "cs",
    "cf",
    "collisions_found",
    "collisions_unresolved",
    "failed_resolutions",
    "replans",
    "safety_waits",
    "executed_collisions",
    "arrival_rate",
    "makespan",
    "sum_of_path_lengths",
    "sum_of_costs",
    "overdrawn",
];

impl Stage2Row {
    /// The interval of a metric by its name in [`STAGE2_METRICS`].
    pub fn metric(&self, name: &str) -> Option<&Interval> {
        Some(match name {
            "cs" => &self.cs,
            "cf" => &self.cf,
            "collisions_found" => &self.collisions_found,
            "collisions_unresolved" => &self.collisions_unresolved,
            "failed_resolutions" => &self.failed_resolutions,
            "replans" => &self.replans,
            "safety_waits" => &self.safety_waits,
            "executed_collisions" => &self.executed_collisions,
            "arrival_rate" => &self.arrival_rate,
            "makespan" => &self.makespan,
            "sum_of_path_lengths" => &self.sum_of_path_lengths,
            "sum_of_costs" => &self.sum_of_costs,
            "surprises" => &self.surprises,
            "overdrawn" => &self.overdrawn,
            _ => return None,
        })
    }

    /// Stage 2's rows from its records, in order (ω, policy); settings without records are
    /// left out. Only counts are read from the records (arrival rate = arrived / robots), so
    /// the result does not depend on how floats were rounded in a file. Only the runs of the
    /// study's first motion layer count (the others are compared in [`super::MotionRuns`]).
    pub fn from_records<'a>(
        study: &Study,
        records: impl IntoIterator<Item = (RunKey, &'a RunRecord)>,
    ) -> Vec<Stage2Row> {
        let np = study.policies.len();
        let mut cells: Vec<Vec<&RunMetrics>> = vec![Vec::new(); study.rates.len() * np];
        for (key, record) in records {
            if key.stage == Stage::Algorithm
                && key.motion == 0
                && key.rate < study.rates.len()
                && key.policy < np
            {
                cells[key.rate * np + key.policy].push(&record.metrics);
            }
        }
        let mut rows = Vec::new();
        for (i, runs) in cells.iter().enumerate() {
            if runs.is_empty() {
                continue;
            }
            let of = |name: &str| {
                Interval::of(
                    &runs
                        .iter()
                        .filter_map(|m| run_metric(m, name))
                        .collect::<Vec<_>>(),
                )
            };
            let (rate, policy) = (i / np, i % np);
            rows.push(Stage2Row {
                rate,
                omega: study.rates[rate],
                policy,
                runs: runs.len(),
                cs: of("cs"),
                cf: of("cf"),
                collisions_found: of("collisions_found"),
                collisions_unresolved: of("collisions_unresolved"),
                failed_resolutions: of("failed_resolutions"),
                replans: of("replans"),
                safety_waits: of("safety_waits"),
                executed_collisions: of("executed_collisions"),
                arrival_rate: of("arrival_rate"),
                makespan: of("makespan"),
                sum_of_path_lengths: of("sum_of_path_lengths"),
                sum_of_costs: of("sum_of_costs"),
                surprises: of("surprises"),
                overdrawn: of("overdrawn"),
            });
        }
        rows
    }
}

/// A band of rates for the reduction factors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Band {
    /// Every ω.
    All,
    /// ω < 5 (the paper's ω ≤ 4).
    Low,
    /// ω ≥ 5.
    High,
}

impl Band {
    /// The three bands, in report order.
    pub const ALL: [Band; 3] = [Band::All, Band::Low, Band::High];

    /// Whether ω is in the band.
    pub fn contains(self, omega: f64) -> bool {
        match self {
            Band::All => true,
            Band::Low => omega < HIGH_RATE,
            Band::High => omega >= HIGH_RATE,
        }
    }

    /// `all`, `low` or `high`.
    pub fn name(self) -> &'static str {
        match self {
            Band::All => "all",
            Band::Low => "low",
            Band::High => "high",
        }
    }
}

/// A reduction factor of a policy against the baseline `none`, in two readings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reduction {
    /// Σ_ω mean(baseline) / Σ_ω mean(policy): the ratio of the total computation over the
    /// band (the headline reading). `None` when the policy's total is 0 or the band is empty.
    pub ratio_of_totals: Option<f64>,
    /// The mean over ω of mean(baseline) / mean(policy), over the rates where the policy's
    /// mean is above 0. `None` with no such rate.
    pub mean_of_ratios: Option<f64>,
    /// Rates in the band.
    pub rates: usize,
    /// Rates left out of the mean of ratios (policy mean 0).
    pub skipped: usize,
}

/// The reduction factor from per-rate `(baseline mean, policy mean)` pairs.
pub fn reduction(pairs: &[(f64, f64)]) -> Reduction {
    let base: f64 = pairs.iter().map(|p| p.0).sum();
    let pol: f64 = pairs.iter().map(|p| p.1).sum();
    let ratios: Vec<f64> = pairs
        .iter()
        .filter(|p| p.1 > 0.0)
        .map(|p| p.0 / p.1)
        .collect();
    Reduction {
        ratio_of_totals: (!pairs.is_empty() && pol > 0.0).then(|| base / pol),
        mean_of_ratios: (!ratios.is_empty())
            .then(|| ratios.iter().sum::<f64>() / ratios.len() as f64),
        rates: pairs.len(),
        skipped: pairs.len() - ratios.len(),
    }
}

/// The reduction factor of `policy` against the study's `none` for `metric` (a name of
/// [`STAGE2_METRICS`], e.g. `cs`) over the rates of `band` where both have results. `None`
/// without a `none` policy.
pub fn policy_reduction(
    study: &Study,
    rows: &[Stage2Row],
    policy: usize,
    metric: &str,
    band: Band,
) -> Option<Reduction> {
    let baseline = study.baseline()?;
    let mean = |rate: usize, p: usize| {
        rows.iter()
            .find(|r| r.rate == rate && r.policy == p)
            .and_then(|r| r.metric(metric))
            .and_then(|i| i.mean)
    };
    let pairs: Vec<(f64, f64)> = (0..study.rates.len())
        .filter(|&rate| band.contains(study.rates[rate]))
        .filter_map(|rate| Some((mean(rate, baseline)?, mean(rate, policy)?)))
        .collect();
    Some(reduction(&pairs))
}
