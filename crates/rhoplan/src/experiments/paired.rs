//! Stage 2's runs paired by simulation: with common random numbers simulation s is the same
//! instance (map, robots, targets, change stream) at every ω and under every policy, so two
//! policies are compared on the same instances: per-simulation differences, and reduction
//! factors with a bootstrap over the simulations.

use super::motions::MotionRuns;
use super::statistics::{bootstrap_ratio, Bounds, Interval, BOOTSTRAP_RESAMPLES};
use super::{Band, RunKey, RunRecord, Study};
use crate::metrics::RunMetrics;

/// A metric of one run by its name (one of [`super::STAGE2_METRICS`], `surprises` or
/// `overdrawn`): the run's count; the arrival rate as arrived / robots; the makespan only when
/// every robot arrived. `None` for an unknown name or an undefined makespan.
pub fn run_metric(m: &RunMetrics, name: &str) -> Option<f64> {
    Some(match name {
        "cs" => m.cs as f64,
        "cf" => m.cf as f64,
        "collisions_found" => m.collisions_found as f64,
        "collisions_unresolved" => m.collisions_unresolved as f64,
        "failed_resolutions" => m.failed_resolutions as f64,
        "replans" => m.replans as f64,
        "safety_waits" => m.safety_waits as f64,
        "diversions" => m.diversions as f64,
        "executed_collisions" => m.executed_collisions as f64,
        "arrival_rate" => f64::from(m.arrived) / f64::from(m.robots.max(1)),
        "makespan" => f64::from(m.makespan?),
        "sum_of_path_lengths" => m.sum_of_path_lengths as f64,
        "sum_of_costs" => m.sum_of_costs as f64,
        "surprises" => m.surprises as f64,
        "overdrawn" => m.overdrawn as f64,
        _ => return None,
    })
}

/// A reduction factor against `none` on paired simulations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairedReduction {
    /// Σ_s Σ_ω metric(none) / Σ_s Σ_ω metric(policy) over the simulations that have both
    /// policies at every ω of the band: the ratio of totals ([`super::Reduction`]) on those
    /// simulations. `None` when the policy's total is 0 or no simulation is complete.
    pub ratio: Option<f64>,
    /// Its percentile bootstrap 95 % interval, the simulations resampled with replacement.
    pub bounds: Option<Bounds>,
    /// Simulations used.
    pub sims: usize,
}

/// Stage 2's run metrics by rate, policy and simulation (the grid of [`MotionRuns`] with
/// the first motion layer alone).
#[derive(Debug, Clone)]
pub struct PairedRuns {
    runs: MotionRuns,
    seed: u64,
}

impl PairedRuns {
    /// The stage-2 records of `study` under its first motion layer (others are ignored; the
    /// layers are compared in [`super::MotionRuns`]), by rate, policy and simulation.
    pub fn from_records<'a>(
        study: &Study,
        records: impl IntoIterator<Item = (RunKey, &'a RunRecord)>,
    ) -> Self {
        Self {
            runs: MotionRuns::with_layers(study, 1, records),
            seed: study.seed,
        }
    }

    /// The metrics of one run, if it is done.
    pub fn metrics(&self, rate: usize, policy: usize, sim: usize) -> Option<&RunMetrics> {
        self.runs.metrics(rate, policy, 0, sim)
    }

    /// A metric of one run ([`run_metric`]).
    pub fn value(&self, rate: usize, policy: usize, sim: usize, metric: &str) -> Option<f64> {
        run_metric(self.metrics(rate, policy, sim)?, metric)
    }

    /// The per-simulation differences metric(policy) − metric(baseline) at one rate, over
    /// the simulations where both are defined: their mean and 95 % t-interval (a paired
    /// interval).
    pub fn difference(
        &self,
        rate: usize,
        policy: usize,
        baseline: usize,
        metric: &str,
    ) -> Interval {
        let diffs: Vec<f64> = (0..self.runs.sims)
            .filter_map(|s| {
                Some(self.value(rate, policy, s, metric)? - self.value(rate, baseline, s, metric)?)
            })
            .collect();
        Interval::of(&diffs)
    }

    /// The reduction factor of `policy` against the study's `none` for `metric` over the rates
    /// of `band`, with its paired bootstrap interval ([`BOOTSTRAP_RESAMPLES`] resamples, the
    /// generator seeded by the study's seed, so every policy is resampled alike). `None`
    /// without a `none` policy.
    pub fn reduction(
        &self,
        study: &Study,
        policy: usize,
        metric: &str,
        band: Band,
    ) -> Option<PairedReduction> {
        let baseline = study.baseline()?;
        let rates: Vec<usize> = (0..self.runs.rates)
            .filter(|&r| band.contains(study.rates[r]))
            .collect();
        let units: Vec<(f64, f64)> = (0..self.runs.sims)
            .filter_map(|s| {
                let (mut a, mut b) = (0.0, 0.0);
                for &r in &rates {
                    a += self.value(r, baseline, s, metric)?;
                    b += self.value(r, policy, s, metric)?;
                }
                Some((a, b))
            })
            .filter(|_| !rates.is_empty())
            .collect();
        let (a, b) = units
            .iter()
            .fold((0.0, 0.0), |(x, y), &(a, b)| (x + a, y + b));
        Some(PairedReduction {
            ratio: (!units.is_empty() && b > 0.0).then(|| a / b),
            bounds: bootstrap_ratio(&units, BOOTSTRAP_RESAMPLES, self.seed),
            sims: units.len(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::{Stage, StudyPolicy};
    use crate::range::RangePolicy;

    fn record(cs: u64, waits: u64) -> RunRecord {
        RunRecord {
            stage: 2,
            policy: None,
            motion: None,
            omega: 0.0,
            sim: 0,
            seed: 0,
            metrics: RunMetrics {
                cs,
                safety_waits: waits,
                robots: 2,
                arrived: 1,
                ..RunMetrics::default()
            },
            steps: None,
        }
    }

    #[test]
    fn pairs_are_taken_by_simulation() {
        let study = Study {
            rates: vec![0.0, 10.0],
            sims: 3,
            policies: vec![
                StudyPolicy::range(RangePolicy::None),
                StudyPolicy::range(RangePolicy::Fixed(1)),
            ],
            ..Study::default()
        };
        // none makes 10·(s + 1) calls, fixed:1 half of them plus one; sim 2 of fixed:1 at
        // ω = 10 is missing.
        let mut records = Vec::new();
        for rate in 0..2 {
            for policy in 0..2 {
                for sim in 0..3u32 {
                    if (rate, policy, sim) == (1, 1, 2) {
                        continue;
                    }
                    let cs = 10 * (u64::from(sim) + 1);
                    let cs = if policy == 0 { cs } else { cs / 2 + 1 };
                    let key = RunKey {
                        stage: Stage::Algorithm,
                        rate,
                        policy,
                        motion: 0,
                        sim,
                    };
                    records.push((key, record(cs, policy as u64)));
                }
            }
        }
        let paired = PairedRuns::from_records(&study, records.iter().map(|(k, r)| (*k, r)));
        assert_eq!(paired.value(0, 1, 2, "cs"), Some(16.0));
        assert_eq!(paired.value(0, 1, 2, "arrival_rate"), Some(0.5));
        assert_eq!(paired.value(1, 1, 2, "cs"), None);
        // Paired differences at ω = 0: −4, −9, −14.
        let d = paired.difference(0, 1, 0, "cs");
        assert_eq!((d.n, d.mean), (3, Some(-9.0)));
        assert_eq!(paired.difference(0, 1, 0, "safety_waits").mean, Some(1.0));
        // Over both rates only sims 0 and 1 are complete: (10 + 10 + 20 + 20) / (6 + 6 + 11 + 11).
        let r = paired.reduction(&study, 1, "cs", Band::All).unwrap();
        assert_eq!(r.sims, 2);
        assert!((r.ratio.unwrap() - 60.0 / 34.0).abs() < 1e-12);
        let b = r.bounds.unwrap();
        assert!(b.low <= r.ratio.unwrap() && r.ratio.unwrap() <= b.high);
        assert!(b.low >= 20.0 / 12.0 - 1e-12 && b.high <= 40.0 / 22.0 + 1e-12);
        // The baseline against itself is 1 exactly.
        let one = paired.reduction(&study, 0, "cs", Band::Low).unwrap();
        assert_eq!((one.ratio, one.sims), (Some(1.0), 3));
    }
}
