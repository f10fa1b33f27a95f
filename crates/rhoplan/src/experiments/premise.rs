//! Stage 1's test of the paper's premise: on a changing map, does a collision predicted far
//! ahead come true less often? The realised share of the predictions by their time to
//! collision τ (steps from the first sighting to the collision's time), and by rank within
//! robots of equal prediction count (so that crowding is held fixed), with the time window
//! W(ω) that the shares by τ support.

use std::collections::BTreeMap;

use super::stage1::{derived_table_or, DerivedBy};
use super::statistics::{bootstrap_ratio, Bounds, BOOTSTRAP_RESAMPLES};
use super::{RunKey, RunRecord, Stage, Study};
use crate::metrics::{ttc_bin_range, RunMetrics, RANKS, TTC_BINS};
use crate::range::RangeTable;

/// The largest time window the derived window table gives, in steps: the upper end of the
/// τ bin 17–32 (a window that long already takes in most of a path on the study's map).
pub const MAX_DERIVED_WINDOW: u32 = 32;

/// Fewer predictions than this in a cell (a bin of τ, or a count and rank): the report's
/// tables, verdicts and Fig. 4c leave the cell out, as its interval says little (the CSV
/// files keep it).
pub const MIN_REPORTED: u64 = 20;

/// A realised share: predictions, how many of them happened, and the percentile bootstrap
/// 95 % interval of the share with the simulations resampled.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Share {
    /// Σ predictions.
    pub predicted: u64,
    /// Σ of those that happened.
    pub realized: u64,
    /// The 95 % interval of realised / predicted (`None` without predictions).
    pub bounds: Option<Bounds>,
}

impl Share {
    /// The share of `units`, one `(realized, predicted)` pair per simulation, the bootstrap
    /// seeded by `seed`.
    pub fn of(units: &[(u64, u64)], seed: u64) -> Share {
        let realized = units.iter().map(|u| u.0).sum();
        let predicted = units.iter().map(|u| u.1).sum();
        let bounds = (predicted > 0)
            .then(|| {
                let units: Vec<(f64, f64)> =
                    units.iter().map(|&(r, p)| (r as f64, p as f64)).collect();
                bootstrap_ratio(&units, BOOTSTRAP_RESAMPLES, seed)
            })
            .flatten();
        Share {
            predicted,
            realized,
            bounds,
        }
    }

    /// realised / predicted, `None` without predictions.
    pub fn share(&self) -> Option<f64> {
        (self.predicted > 0).then(|| self.realized as f64 / self.predicted as f64)
    }

    /// The lower end of the interval.
    pub fn low(&self) -> Option<f64> {
        self.bounds.map(|b| b.low)
    }

    /// The upper end of the interval.
    pub fn high(&self) -> Option<f64> {
        self.bounds.map(|b| b.high)
    }
}

/// The mean time to collision of a set of predictions (Σ τ / their number), with the
/// percentile bootstrap 95 % interval, the simulations resampled.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MeanTtc {
    /// The mean τ, in steps (`None` without predictions).
    pub mean: Option<f64>,
    /// Its 95 % interval.
    pub bounds: Option<Bounds>,
}

/// The premise at one rate ω.
#[derive(Debug, Clone, PartialEq)]
pub struct PremiseRow {
    /// ω.
    pub omega: f64,
    /// Per bin of τ ([`crate::metrics::ttc_bin`]): the realised share.
    pub ttc: [Share; TTC_BINS],
    /// Per count k = 1…[`RANKS`] (index k − 1; the last: [`RANKS`] or more) the realised
    /// share at each rank r = 1…k (index r − 1): predictions of robots with k known
    /// predictions at the sighting.
    pub crowd: Vec<Vec<Share>>,
    /// Per rank r (index r − 1): the mean τ of its predictions.
    pub mean_ttc: [MeanTtc; RANKS],
    /// The derived time window W(ω) ([`derive_window`], then made non-increasing in ω).
    pub window: u32,
    /// How W came about.
    pub by: DerivedBy,
}

/// The shares by τ of a band of rates, the simulations' counts summed over its rates
/// (common random numbers: simulation s is the same map and robots at every ω).
#[derive(Debug, Clone, PartialEq)]
pub struct PremiseBand {
    /// The band, e.g. `1 ≤ ω < 5`.
    pub label: &'static str,
    /// The indices of its rates in the study's.
    pub rates: Vec<usize>,
    /// Per bin of τ: the realised share.
    pub ttc: [Share; TTC_BINS],
}

/// Stage 1's premise test over all rates.
#[derive(Debug, Clone, PartialEq)]
pub struct Premise {
    /// Per rate of the study, in order.
    pub rows: Vec<PremiseRow>,
    /// The bands of rates of Fig. 4c ([`BANDS`]; bands without a rate left out).
    pub bands: Vec<PremiseBand>,
    /// The derived window table W(ω), as upper bounds (as the derived ρ table).
    pub window_table: RangeTable,
    /// Per rank r (index r − 1): the mean τ of its predictions over every rate with ω > 0
    /// (the simulations' counts summed over those rates).
    pub changing_mean_ttc: [MeanTtc; RANKS],
}

/// The bands of rates that Fig. 4c draws a curve for: `(label, lowest ω, highest ω
/// excluded)`; ω = 0 alone, since nothing on a still map fails to happen.
pub const BANDS: [(&str, f64, f64); 5] = [
    ("ω = 0", 0.0, f64::MIN_POSITIVE),
    ("0 < ω < 1", f64::MIN_POSITIVE, 1.0),
    ("1 ≤ ω < 5", 1.0, 5.0),
    ("5 ≤ ω < 20", 5.0, 20.0),
    ("ω ≥ 20", 20.0, f64::INFINITY),
];

/// The derived window at one rate: W = the upper end τ of the longest run of bins from τ = 1
/// whose every bin has the lower end of its 95 % interval ≥ θ (a window W resolves every
/// collision within W steps, so all of them must be likely to come true), bins without
/// predictions passing, at most [`MAX_DERIVED_WINDOW`]; 1 if τ = 1 already fails (the
/// collision of the next move is always resolved); [`MAX_DERIVED_WINDOW`] without any
/// prediction. The window analogue of [`super::derive_range`].
pub fn derive_window(ttc: &[Share; TTC_BINS], theta: f64) -> (u32, DerivedBy) {
    if ttc.iter().all(|s| s.predicted == 0) {
        return (MAX_DERIVED_WINDOW, DerivedBy::NoPredictions);
    }
    let mut window = 0;
    for (bin, share) in ttc.iter().enumerate() {
        let Some(to) = ttc_bin_range(bin).1.filter(|&to| to <= MAX_DERIVED_WINDOW) else {
            break;
        };
        if share.predicted > 0 && share.low().is_none_or(|low| low < theta) {
            break;
        }
        window = to;
    }
    if window == 0 {
        (1, DerivedBy::Floor)
    } else {
        (window, DerivedBy::Threshold)
    }
}

impl Premise {
    /// The premise test from stage 1's records (`(key, record)` pairs; other stages are
    /// ignored), the bootstraps seeded by the study's seed.
    pub fn from_records<'a>(
        study: &Study,
        records: impl IntoIterator<Item = (RunKey, &'a RunRecord)>,
    ) -> Premise {
        // Per rate, per simulation: the run's totals (one run per simulation in stage 1).
        let mut metrics: Vec<BTreeMap<u32, &RunMetrics>> = vec![BTreeMap::new(); study.rates.len()];
        for (key, record) in records {
            if key.stage == Stage::Research && key.rate < metrics.len() {
                metrics[key.rate].insert(key.sim, &record.metrics);
            }
        }
        let seed = study.seed;
        // A ratio of sums over the rates `rates`: per simulation, (numerator, denominator)
        // summed over those rates (common random numbers: simulation s is one instance).
        let ratio = |rates: &[usize], unit: &dyn Fn(&RunMetrics) -> (u64, u64)| -> Share {
            let mut sims: BTreeMap<u32, (u64, u64)> = BTreeMap::new();
            for &rate in rates {
                for (&sim, m) in &metrics[rate] {
                    let (a, b) = unit(m);
                    let sum = sims.entry(sim).or_default();
                    *sum = (sum.0 + a, sum.1 + b);
                }
            }
            Share::of(&sims.into_values().collect::<Vec<_>>(), seed)
        };
        let ttc_of = |rates: &[usize]| -> [Share; TTC_BINS] {
            std::array::from_fn(|b| {
                ratio(rates, &|m| {
                    (m.premise().ttc_realized[b], m.premise().ttc_predicted[b])
                })
            })
        };
        let mean_ttc_of = |rates: &[usize]| -> [MeanTtc; RANKS] {
            std::array::from_fn(|r| {
                // Σ τ / predictions: a ratio of sums, as a share is.
                let s = ratio(rates, &|m| {
                    (m.premise().rank_ttc_sum[r], m.rank_predicted[r])
                });
                MeanTtc {
                    mean: s.share(),
                    bounds: s.bounds,
                }
            })
        };
        let mut rows: Vec<PremiseRow> = Vec::new();
        for (rate, &omega) in study.rates.iter().enumerate() {
            let ttc = ttc_of(&[rate]);
            let crowd = (0..RANKS)
                .map(|k| {
                    (0..=k)
                        .map(|r| {
                            ratio(&[rate], &|m| {
                                let p = m.premise();
                                (p.crowd_realized[k][r], p.crowd_predicted[k][r])
                            })
                        })
                        .collect()
                })
                .collect();
            let (mut window, mut by) = derive_window(&ttc, study.theta);
            if let Some(last) = rows.last() {
                if window > last.window {
                    (window, by) = (last.window, DerivedBy::Monotone);
                }
            }
            rows.push(PremiseRow {
                omega,
                ttc,
                crowd,
                mean_ttc: mean_ttc_of(&[rate]),
                window,
                by,
            });
        }
        let rates_in = |from: f64, below: f64| -> Vec<usize> {
            (0..study.rates.len())
                .filter(|&i| study.rates[i] >= from && study.rates[i] < below)
                .collect()
        };
        let bands = BANDS
            .iter()
            .filter_map(|&(label, from, below)| {
                let rates = rates_in(from, below);
                (!rates.is_empty()).then(|| PremiseBand {
                    label,
                    ttc: ttc_of(&rates),
                    rates,
                })
            })
            .collect();
        let windows: Vec<u32> = rows.iter().map(|r| r.window).collect();
        Premise {
            rows,
            bands,
            window_table: derived_table_or(&study.rates, &windows, MAX_DERIVED_WINDOW),
            changing_mean_ttc: mean_ttc_of(&rates_in(f64::MIN_POSITIVE, f64::INFINITY)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::{ttc_bin, PremiseCounts};

    /// Shares by τ bin, each the same in every one of ten simulations (so that the bootstrap
    /// has no spread and a share's lower bound is the share itself).
    fn bins(pairs: &[(u64, u64)]) -> [Share; TTC_BINS] {
        std::array::from_fn(|b| {
            let (predicted, realized) = pairs.get(b).copied().unwrap_or((0, 0));
            Share::of(&[(realized, predicted); 10], 3)
        })
    }

    #[test]
    fn derived_window_needs_every_bin_up_to_it() {
        // τ = 1, 2, 3–4 pass at θ = 0.5, 5–8 fails: W = 4, the upper end of the last bin kept.
        let s = bins(&[(10, 10), (10, 8), (10, 6), (10, 4), (10, 9)]);
        assert_eq!(derive_window(&s, 0.5), (4, DerivedBy::Threshold));
        assert_eq!(derive_window(&s, 0.4), (32, DerivedBy::Threshold));
        assert_eq!(
            derive_window(&s, 0.6),
            (4, DerivedBy::Threshold),
            "θ is inclusive"
        );
        // A bin without predictions passes; a failing τ = 1 gives the floor W = 1.
        let s = bins(&[(10, 10), (0, 0), (10, 7)]);
        assert_eq!(
            derive_window(&s, 0.5),
            (MAX_DERIVED_WINDOW, DerivedBy::Threshold)
        );
        let s = bins(&[(10, 2), (10, 10)]);
        assert_eq!(derive_window(&s, 0.5), (1, DerivedBy::Floor));
        assert_eq!(
            derive_window(&bins(&[]), 0.5),
            (MAX_DERIVED_WINDOW, DerivedBy::NoPredictions)
        );
        // Never beyond the cap, however long the predictions that come true.
        let s = bins(&[(10, 10); TTC_BINS]);
        assert_eq!(derive_window(&s, 0.5).0, MAX_DERIVED_WINDOW);
        assert!(ttc_bin(MAX_DERIVED_WINDOW) < TTC_BINS - 1);
    }

    fn record(omega: f64, sim: u32, counts: &[(u32, u64, u64)]) -> RunRecord {
        let mut m = crate::metrics::RunMetrics::default();
        let mut premise = PremiseCounts::default();
        for &(ttc, predicted, realized) in counts {
            premise.ttc_predicted[ttc_bin(ttc)] += predicted;
            premise.ttc_realized[ttc_bin(ttc)] += realized;
            m.rank_predicted[0] += predicted;
            premise.rank_ttc_sum[0] += u64::from(ttc) * predicted;
            premise.crowd_predicted[0][0] += predicted;
            premise.crowd_realized[0][0] += realized;
        }
        m.premise = Some(Box::new(premise));
        RunRecord {
            stage: 1,
            policy: None,
            motion: None,
            omega,
            sim,
            seed: 0,
            metrics: m,
            steps: None,
        }
    }

    #[test]
    fn the_premise_sums_simulations_per_rate_and_band() {
        let study = Study {
            rates: vec![0.0, 2.0, 3.0, 30.0],
            sims: 2,
            ..Study::default()
        };
        let records = [
            (0, record(0.0, 0, &[(1, 4, 4), (10, 6, 6)])),
            (1, record(2.0, 0, &[(1, 5, 5), (3, 10, 9), (20, 10, 1)])),
            (1, record(2.0, 1, &[(1, 5, 5), (3, 10, 9), (20, 10, 1)])),
            (2, record(3.0, 0, &[(1, 2, 2), (3, 10, 2)])),
            (3, record(30.0, 1, &[(1, 3, 3), (2, 10, 1)])),
        ];
        let keyed = records.iter().map(|(rate, r)| {
            let key = RunKey {
                stage: Stage::Research,
                rate: *rate,
                policy: 0,
                motion: 0,
                sim: r.sim,
            };
            (key, r)
        });
        let premise = Premise::from_records(&study, keyed);
        assert_eq!(premise.rows.len(), 4);
        let at2 = &premise.rows[1];
        assert_eq!((at2.ttc[0].predicted, at2.ttc[0].realized), (10, 10));
        assert_eq!((at2.ttc[2].predicted, at2.ttc[2].realized), (20, 18));
        assert_eq!(at2.mean_ttc[0].mean, Some((5.0 + 30.0 + 200.0) / 25.0));
        // Over ω > 0: ω = 2 (twice), 3 and 30.
        let (sum, n) = (2.0 * 235.0 + 2.0 + 30.0 + 3.0 + 20.0, 50.0 + 12.0 + 13.0);
        assert_eq!(premise.changing_mean_ttc[0].mean, Some(sum / n));
        assert!(premise.changing_mean_ttc[1].mean.is_none());
        // At ω = 2, τ = 1 and 3–4 pass, 17–32 fails, the bins between have no prediction and
        // pass: W = 16.
        assert_eq!((at2.window, at2.by), (16, DerivedBy::Threshold));
        // ω = 3 fails at 3–4: W = 2; ω = 30 fails at τ = 2: W = 1.
        assert_eq!(premise.rows[2].window, 2);
        assert_eq!(
            (premise.rows[3].window, premise.rows[3].by),
            (1, DerivedBy::Threshold)
        );
        assert_eq!(premise.rows[0].window, MAX_DERIVED_WINDOW);
        // Bands: ω = 0 alone; 1 ≤ ω < 5 sums ω = 2 and 3 per simulation; no rate in 0 < ω < 1
        // nor 5 ≤ ω < 20.
        let labels: Vec<&str> = premise.bands.iter().map(|b| b.label).collect();
        assert_eq!(labels, ["ω = 0", "1 ≤ ω < 5", "ω ≥ 20"]);
        let mid = &premise.bands[1];
        assert_eq!(mid.rates, [1, 2]);
        assert_eq!((mid.ttc[2].predicted, mid.ttc[2].realized), (30, 20));
        // The window table as upper bounds, rows of equal W joined.
        assert_eq!(
            premise.window_table.rows(),
            [(1.0, 32), (2.5, 16), (16.5, 2), (100.0, 1)]
        );
    }

    #[test]
    fn a_faster_changing_map_never_earns_a_longer_window() {
        let study = Study {
            rates: vec![1.0, 2.0],
            sims: 1,
            ..Study::default()
        };
        let records = [
            record(1.0, 0, &[(1, 5, 5), (3, 10, 2)]),
            record(2.0, 0, &[(1, 5, 5), (3, 10, 9)]),
        ];
        let keyed = records.iter().enumerate().map(|(rate, r)| {
            let key = RunKey {
                stage: Stage::Research,
                rate,
                policy: 0,
                motion: 0,
                sim: 0,
            };
            (key, r)
        });
        let premise = Premise::from_records(&study, keyed);
        assert_eq!(
            (premise.rows[0].window, premise.rows[0].by),
            (2, DerivedBy::Threshold)
        );
        assert_eq!(
            (premise.rows[1].window, premise.rows[1].by),
            (2, DerivedBy::Monotone)
        );
    }

    #[test]
    fn stage_one_counts_every_prediction_once_in_each_view() {
        let study = Study {
            width: 20,
            height: 20,
            robots: 12,
            rates: vec![0.0, 5.0, 30.0],
            steps: 40,
            sims: 4,
            ..Study::default()
        };
        let mut seen = 0;
        for key in study
            .runs()
            .into_iter()
            .filter(|k| k.stage == Stage::Research)
        {
            let (record, _) = study
                .simulate(&key, &super::super::Tables::default())
                .unwrap();
            let (m, p) = (&record.metrics, record.metrics.premise());
            let ranked: u64 = m.rank_predicted.iter().sum();
            assert_eq!(p.ttc_predicted.iter().sum::<u64>(), ranked, "{key:?}");
            assert_eq!(
                p.ttc_realized.iter().sum::<u64>(),
                m.rank_realized.iter().sum::<u64>()
            );
            let crowd: u64 = p.crowd_predicted.iter().flatten().sum();
            assert_eq!(crowd, ranked);
            for k in 0..RANKS {
                for r in 0..RANKS {
                    assert!(p.crowd_realized[k][r] <= p.crowd_predicted[k][r]);
                    if r > k {
                        assert_eq!(
                            p.crowd_predicted[k][r],
                            0,
                            "rank {} of count {}",
                            r + 1,
                            k + 1
                        );
                    }
                }
            }
            for r in 0..RANKS {
                let count: u64 = (0..RANKS).map(|k| p.crowd_predicted[k][r]).sum();
                assert_eq!(count, m.rank_predicted[r], "rank {}", r + 1);
                // τ ≥ 1 for every prediction.
                assert!(p.rank_ttc_sum[r] >= m.rank_predicted[r]);
            }
            // The next move's collision: nothing can change before it happens (robots know
            // the whole map and follow their paths in stage 1).
            assert_eq!(p.ttc_realized[0], p.ttc_predicted[0], "{key:?}");
            if study.rates[key.rate] == 0.0 {
                assert_eq!(p.ttc_realized, p.ttc_predicted, "a still map: all happen");
            }
            seen += ranked;
        }
        assert!(seen > 0, "the study predicts collisions");
    }
}
