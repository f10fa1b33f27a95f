//! The empirical ρ table, beyond the paper: from the stage-2 sweep of fixed ranges ρ = 1…5,
//! per ω the smallest ρ whose price (safety waits and sum of costs, paired against `none` on
//! the same simulations) stays within a stated tolerance. Where stage 1's derived table
//! predicts which collisions come true, this one measures what leaving them out costs.

use serde::{Deserialize, Serialize};

use super::paired::PairedRuns;
use super::statistics::Interval;
use super::{derived_table, Study, StudyPolicy, MAX_DERIVED_RANGE};
use crate::range::{RangePolicy, RangeTable};

/// How far a range's price may exceed that of `none` for the empirical table to take it:
/// the mean, over the paired simulations, of the increase per run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerance {
    /// Safety waits, per run (all robots): at most this many more than `none`.
    pub safety_waits: f64,
    /// Sum of costs: at most this many % more than `none`'s mean.
    pub sum_of_costs: f64,
}

impl Default for Tolerance {
    /// One safety wait more per run (20 robots × 150 steps in the paper's study) and 0.5 %
    /// more sum of costs.
    fn default() -> Self {
        Self {
            safety_waits: 1.0,
            sum_of_costs: 0.5,
        }
    }
}

/// One fixed range weighed at one rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// ρ.
    pub rho: u32,
    /// Paired increase of the safety waits per run against `none` (mean, 95 % interval).
    pub safety_waits: Interval,
    /// Paired increase of the sum of costs per run against `none`, in % of `none`'s mean.
    pub sum_of_costs: Interval,
    /// Whether both means are within the tolerance.
    pub within: bool,
}

/// The empirical choice at one rate.
#[derive(Debug, Clone, PartialEq)]
pub struct EmpiricalRow {
    /// ω.
    pub omega: f64,
    /// The chosen ρ: the smallest within the tolerance, or the largest weighed when none is.
    pub rho: u32,
    /// Whether some ρ is within the tolerance.
    pub within: bool,
    /// Every fixed range the study ran at this rate, by ρ.
    pub candidates: Vec<Candidate>,
}

/// The empirical table and how it was chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct Empirical {
    /// Per rate of the study.
    pub rows: Vec<EmpiricalRow>,
    /// As upper bounds, like the derived table ([`derived_table`]).
    pub table: RangeTable,
}

/// The empirical table of `study` from its paired stage-2 runs: per ω, among the fixed ranges
/// ρ = 1…[`MAX_DERIVED_RANGE`] the study ran (under its own range rule), the smallest whose
/// mean paired increases of safety waits and sum of costs against `none` stay within
/// [`Study::tolerance`]. `None` when the study has no `none` or no fixed range, or a rate has
/// no paired run of either.
pub fn empirical_table(study: &Study, paired: &PairedRuns) -> Option<Empirical> {
    let baseline = study.baseline()?;
    let fixed: Vec<(u32, usize)> = (1..=MAX_DERIVED_RANGE)
        .filter_map(|rho| {
            let p = StudyPolicy::range(RangePolicy::Fixed(rho));
            Some((rho, study.policies.iter().position(|&q| q == p)?))
        })
        .collect();
    if fixed.is_empty() {
        return None;
    }
    let tol = study.tolerance;
    let mut rows = Vec::with_capacity(study.rates.len());
    for (rate, &omega) in study.rates.iter().enumerate() {
        let none_cost = Interval::of(
            &(0..study.sims as usize)
                .filter_map(|s| paired.value(rate, baseline, s, "sum_of_costs"))
                .collect::<Vec<_>>(),
        )
        .mean?;
        let mut candidates = Vec::new();
        for &(rho, policy) in &fixed {
            let waits = paired.difference(rate, policy, baseline, "safety_waits");
            let cost = paired.difference(rate, policy, baseline, "sum_of_costs");
            let (Some(w), Some(c)) = (waits.mean, cost.mean) else {
                continue;
            };
            let percent = |v: f64| 100.0 * v / none_cost.max(1.0);
            let cost = Interval {
                n: cost.n,
                mean: Some(percent(c)),
                half_width: cost.half_width.map(percent),
            };
            candidates.push(Candidate {
                rho,
                safety_waits: waits,
                sum_of_costs: cost,
                within: w <= tol.safety_waits && percent(c) <= tol.sum_of_costs,
            });
        }
        let last = candidates.last()?.rho;
        let chosen = candidates.iter().find(|c| c.within).map(|c| c.rho);
        rows.push(EmpiricalRow {
            omega,
            rho: chosen.unwrap_or(last),
            within: chosen.is_some(),
            candidates,
        });
    }
    let ranges: Vec<u32> = rows.iter().map(|r| r.rho).collect();
    let table = derived_table(&study.rates, &ranges).ok()?;
    Some(Empirical { rows, table })
}
