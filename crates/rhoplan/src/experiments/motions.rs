//! Stage 2 under more than one motion layer ([`Study::motions`]): every stage-2 run (ω,
//! policy, sim) is done under each layer with the same seed, so simulation s is the same
//! instance under every layer (common random numbers) and a layer's difference to the first
//! is measured on the same instances, simulation by simulation.

use super::paired::run_metric;
use super::statistics::Interval;
use super::{RunKey, RunRecord, Stage, Study};
use crate::metrics::RunMetrics;

/// The metrics the motion comparison reports, in the order of `motions.csv`: the avoidance's
/// calls, the robots held back (under `pibt` and `lacam` the robots the layer stopped), the
/// robots the layer moved off their paths (0 under `hold`), the sum of costs, the makespan
/// (only where every robot arrived) and the arrival rate.
pub const MOTION_METRICS: [&str; 6] = [
    "cs",
    "safety_waits",
    "diversions",
    "sum_of_costs",
    "makespan",
    "arrival_rate",
];

/// Stage 2's run metrics by rate, policy, motion layer ([`Study::layers`]) and simulation.
#[derive(Debug, Clone)]
pub struct MotionRuns {
    pub(super) rates: usize,
    policies: usize,
    layers: usize,
    pub(super) sims: usize,
    cells: Vec<Option<RunMetrics>>,
}

impl MotionRuns {
    /// The stage-2 records of `study` (others are ignored), by rate, policy, layer and
    /// simulation.
    pub fn from_records<'a>(
        study: &Study,
        records: impl IntoIterator<Item = (RunKey, &'a RunRecord)>,
    ) -> Self {
        Self::with_layers(study, study.layers().len(), records)
    }

    /// The same grid with the first `layers` layers only (records of the others ignored).
    pub(super) fn with_layers<'a>(
        study: &Study,
        layers: usize,
        records: impl IntoIterator<Item = (RunKey, &'a RunRecord)>,
    ) -> Self {
        let (rates, policies, sims) =
            (study.rates.len(), study.policies.len(), study.sims as usize);
        let mut runs = Self {
            rates,
            policies,
            layers,
            sims,
            cells: vec![None; rates * policies * layers * sims],
        };
        for (key, record) in records {
            if key.stage == Stage::Algorithm {
                if let Some(i) = runs.index(key.rate, key.policy, key.motion, key.sim as usize) {
                    runs.cells[i] = Some(record.metrics.clone());
                }
            }
        }
        runs
    }

    fn index(&self, rate: usize, policy: usize, layer: usize, sim: usize) -> Option<usize> {
        (rate < self.rates && policy < self.policies && layer < self.layers && sim < self.sims)
            .then(|| ((rate * self.policies + policy) * self.layers + layer) * self.sims + sim)
    }

    /// The number of layers.
    pub fn layers(&self) -> usize {
        self.layers
    }

    /// The metrics of one run, if it is done.
    pub fn metrics(
        &self,
        rate: usize,
        policy: usize,
        layer: usize,
        sim: usize,
    ) -> Option<&RunMetrics> {
        self.cells[self.index(rate, policy, layer, sim)?].as_ref()
    }

    /// A metric of one run ([`run_metric`]; the makespan only where every robot arrived).
    pub fn value(
        &self,
        rate: usize,
        policy: usize,
        layer: usize,
        sim: usize,
        metric: &str,
    ) -> Option<f64> {
        run_metric(self.metrics(rate, policy, layer, sim)?, metric)
    }

    /// The runs done at the rates `rates` (indices) of a policy under a layer.
    pub fn runs(&self, rates: &[usize], policy: usize, layer: usize) -> usize {
        self.count(rates, |s, r| self.metrics(r, policy, layer, s).is_some())
    }

    /// Of those runs, the ones where `metric` is defined (for the makespan: every robot
    /// arrived).
    pub fn defined(&self, rates: &[usize], policy: usize, layer: usize, metric: &str) -> usize {
        self.count(rates, |s, r| {
            self.value(r, policy, layer, s, metric).is_some()
        })
    }

    fn count(&self, rates: &[usize], done: impl Fn(usize, usize) -> bool) -> usize {
        (0..self.sims)
            .map(|s| rates.iter().filter(|&&r| done(s, r)).count())
            .sum()
    }

    /// `metric` per run of a policy under a layer over the rates `rates`: per simulation the
    /// mean over those rates where it is defined, then the mean and 95 % t-interval of those
    /// per-simulation means (a simulation, the unit common random numbers pair, counts once
    /// however many rates it has). For one rate, the mean and interval over its runs.
    pub fn mean(&self, rates: &[usize], policy: usize, layer: usize, metric: &str) -> Interval {
        self.per_sim(rates, |r, s| self.value(r, policy, layer, s, metric))
    }

    /// The paired difference metric(`layer`) − metric(`base`) of a policy over the rates
    /// `rates`: per simulation the mean over those rates of the differences where both runs
    /// define the metric, then the mean and 95 % t-interval over the simulations.
    pub fn difference(
        &self,
        rates: &[usize],
        policy: usize,
        layer: usize,
        base: usize,
        metric: &str,
    ) -> Interval {
        self.per_sim(rates, |r, s| {
            Some(
                self.value(r, policy, layer, s, metric)?
                    - self.value(r, policy, base, s, metric)?,
            )
        })
    }

    fn per_sim(&self, rates: &[usize], value: impl Fn(usize, usize) -> Option<f64>) -> Interval {
        let means: Vec<f64> = (0..self.sims)
            .filter_map(|s| {
                let v: Vec<f64> = rates.iter().filter_map(|&r| value(r, s)).collect();
                (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
            })
            .collect();
        Interval::of(&means)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::StudyPolicy;
    use crate::motion::Motion;
    use crate::range::RangePolicy;

    fn study() -> Study {
        let mut s = Study {
            rates: vec![0.0, 10.0],
            sims: 3,
            policies: vec![
                StudyPolicy::range(RangePolicy::None),
                StudyPolicy::range(RangePolicy::Fixed(1)),
            ],
            motions: vec![Motion::Hold, Motion::Pibt],
            ..Study::default()
        };
        s.model.motion = Motion::Hold;
        s
    }

    fn record(cs: u64, waits: u64, arrived: u32, makespan: Option<u32>) -> RunRecord {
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
                robots: 4,
                arrived,
                makespan,
                ..RunMetrics::default()
            },
            steps: None,
        }
    }

    fn key(stage: Stage, rate: usize, policy: usize, motion: usize, sim: u32) -> RunKey {
        RunKey {
            stage,
            rate,
            policy,
            motion,
            sim,
        }
    }

    #[test]
    fn layers_are_paired_by_simulation() {
        let s = study();
        assert!(s.validate().is_ok());
        // Under hold (layer 0) cs = 10 (s + 1) + 5 rate, waits 2; under pibt (layer 1) cs − 1
        // and no waits, but at ω = 10 sim 2 not every robot arrives. Policy 1's pibt run at
        // ω = 0, sim 0 is missing; a stage-1 record is ignored.
        let mut records = Vec::new();
        for rate in 0..2 {
            for policy in 0..2 {
                for layer in 0..2 {
                    for sim in 0..3u32 {
                        if (rate, policy, layer, sim) == (0, 1, 1, 0) {
                            continue;
                        }
                        let cs = 10 * (u64::from(sim) + 1) + 5 * rate as u64 - layer as u64;
                        let waits = if layer == 0 { 2 } else { 0 };
                        let short = layer == 1 && rate == 1 && sim == 2;
                        let (arrived, makespan) = if short { (3, None) } else { (4, Some(40)) };
                        let k = key(Stage::Algorithm, rate, policy, layer, sim);
                        records.push((k, record(cs, waits, arrived, makespan)));
                    }
                }
            }
        }
        records.push((key(Stage::Research, 0, 0, 0, 0), record(999, 0, 4, None)));
        let runs = MotionRuns::from_records(&s, records.iter().map(|(k, r)| (*k, r)));
        assert_eq!(runs.layers(), 2);
        assert_eq!(runs.value(0, 0, 0, 0, "cs"), Some(10.0));
        assert_eq!(runs.value(1, 0, 1, 2, "cs"), Some(34.0));
        assert_eq!(runs.value(0, 1, 1, 0, "cs"), None);
        // One rate: the mean over its runs. Both rates: per sim the mean over the rates,
        // (12.5, 22.5, 32.5) under hold.
        let one = runs.mean(&[0], 0, 0, "cs");
        assert_eq!((one.n, one.mean), (3, Some(20.0)));
        let both = runs.mean(&[0, 1], 0, 0, "cs");
        assert_eq!((both.n, both.mean), (3, Some(22.5)));
        assert_eq!(runs.runs(&[0, 1], 0, 0), 6);
        assert_eq!(runs.runs(&[0, 1], 1, 1), 5);
        // pibt − hold: −1 cs and −2 waits on every simulation (an interval of zero width).
        let d = runs.difference(&[0, 1], 0, 1, 0, "cs");
        assert_eq!((d.n, d.mean, d.half_width), (3, Some(-1.0), Some(0.0)));
        assert_eq!(
            runs.difference(&[0, 1], 0, 1, 0, "safety_waits").mean,
            Some(-2.0)
        );
        // The missing run leaves sim 0 of policy 1 with ω = 10 alone: still −1.
        assert_eq!(runs.difference(&[0], 1, 1, 0, "cs").n, 2);
        assert_eq!(runs.difference(&[0, 1], 1, 1, 0, "cs").n, 3);
        // The makespan is undefined where not all arrived: sim 2 at ω = 10 under pibt.
        assert_eq!(runs.defined(&[0, 1], 0, 1, "makespan"), 5);
        assert_eq!(runs.defined(&[0, 1], 0, 0, "makespan"), 6);
        assert_eq!(runs.difference(&[1], 0, 1, 0, "makespan").n, 2);
        let arrival = runs.mean(&[1], 0, 1, "arrival_rate");
        assert!((arrival.mean.unwrap() - (1.0 + 1.0 + 0.75) / 3.0).abs() < 1e-12);
        // A layer against itself is 0.
        assert_eq!(runs.difference(&[0, 1], 0, 0, 0, "cs").mean, Some(0.0));
    }

    #[test]
    fn a_comparison_names_distinct_layers_first_the_models() {
        let mut s = study();
        assert_eq!(s.layers(), vec![Motion::Hold, Motion::Pibt]);
        assert_eq!(s.runs().len(), 2 * 3 + 2 * 2 * 2 * 3);
        s.motions = vec![Motion::Pibt, Motion::Hold];
        assert!(s.validate().is_err(), "the first layer is model.motion");
        s.motions = vec![Motion::Hold, Motion::Hold];
        assert!(s.validate().is_err(), "twice");
        s.motions = vec![Motion::Hold];
        assert!(s.validate().is_err(), "one layer is model.motion");
        s.motions.clear();
        assert_eq!(s.layers(), vec![Motion::Hold]);
        assert_eq!(s.runs().len(), 2 * 3 + 2 * 2 * 3);
    }
}
