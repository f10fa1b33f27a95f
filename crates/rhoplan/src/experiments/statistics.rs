//! The statistics of the study: t-intervals of means, percentile bootstrap intervals of
//! ratios of sums, and paired comparisons of policies on common random numbers.
//!
//! Every interval is a 95 % interval. A bootstrap resamples the study's simulations (the units
//! that common random numbers pair across ω and policies) with a generator seeded by the
//! caller, so the intervals are part of the study's deterministic output.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Two-sided 95 % quantile of Student's t distribution with `df` degrees of freedom
/// (exact to 4 decimals up to 30, a Cornish–Fisher expansion above; `df` = 0 gives ∞).
pub fn t_quantile_95(df: u64) -> f64 {
    const TABLE: [f64; 30] = [
        12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060, 2.2622, 2.2281, 2.2010,
        2.1788, 2.1604, 2.1448, 2.1314, 2.1199, 2.1098, 2.1009, 2.0930, 2.0860, 2.0796, 2.0739,
        2.0687, 2.0639, 2.0595, 2.0555, 2.0518, 2.0484, 2.0452, 2.0423,
    ];
    match df {
        0 => f64::INFINITY,
        1..=30 => TABLE[df as usize - 1],
        _ => {
            let z = 1.959_963_984_540_054_f64;
            let v = df as f64;
            let (z3, z5, z7) = (z.powi(3), z.powi(5), z.powi(7));
            z + (z3 + z) / (4.0 * v)
                + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * v * v)
                + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * v * v * v)
        }
    }
}

/// A sample mean with its 95 % confidence interval, t-based: mean ± t(0.975, n − 1) · s/√n,
/// s the sample standard deviation (n − 1 in the denominator).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Sample size n.
    pub n: usize,
    /// The mean (`None` for n = 0).
    pub mean: Option<f64>,
    /// The half-width of the 95 % interval (`None` for n < 2).
    pub half_width: Option<f64>,
}

impl Interval {
    /// The mean and interval of `values`.
    pub fn of(values: &[f64]) -> Interval {
        let n = values.len();
        if n == 0 {
            return Interval {
                n,
                mean: None,
                half_width: None,
            };
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let half_width = (n >= 2).then(|| {
            let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            t_quantile_95(n as u64 - 1) * (var / n as f64).sqrt()
        });
        Interval {
            n,
            mean: Some(mean),
            half_width,
        }
    }

    /// The lower end of the interval.
    pub fn low(&self) -> Option<f64> {
        Some(self.mean? - self.half_width?)
    }

    /// The upper end of the interval.
    pub fn high(&self) -> Option<f64> {
        Some(self.mean? + self.half_width?)
    }
}

/// Resamples of the study's bootstrap intervals.
pub const BOOTSTRAP_RESAMPLES: usize = 2000;

/// The two ends of an interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// The lower end.
    pub low: f64,
    /// The upper end.
    pub high: f64,
}

/// The percentile bootstrap 95 % interval of the ratio Σ numerator / Σ denominator over the
/// `units` (one `(numerator, denominator)` pair per unit, e.g. per simulation), resampled
/// with replacement `resamples` times with a ChaCha8 generator seeded by `seed`. A resample
/// whose denominator is 0 gives +∞ (or is left out when its numerator is 0 too). `None` with
/// no unit, or when no resample gives a ratio.
pub fn bootstrap_ratio(units: &[(f64, f64)], resamples: usize, seed: u64) -> Option<Bounds> {
    let n = units.len();
    if n == 0 || resamples == 0 {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut ratios = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        let (mut num, mut den) = (0.0, 0.0);
        for _ in 0..n {
            let (a, b) = units[rng.random_range(0..n)];
            num += a;
            den += b;
        }
        if den > 0.0 {
            ratios.push(num / den);
        } else if num > 0.0 {
            ratios.push(f64::INFINITY);
        }
    }
    if ratios.is_empty() {
        return None;
    }
    ratios.sort_by(f64::total_cmp);
    Some(Bounds {
        low: percentile(&ratios, 0.025),
        high: percentile(&ratios, 0.975),
    })
}

/// The `q` quantile of sorted `values` by the nearest rank (the ⌈q·n⌉-th smallest).
fn percentile(sorted: &[f64], q: f64) -> f64 {
    let rank = (q * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_follow_the_t_distribution() {
        let i = Interval::of(&[1.0, 2.0, 3.0]);
        assert_eq!(i.mean, Some(2.0));
        // s = 1, t(0.975, 2) = 4.3027: half-width 4.3027 / √3.
        let hw = i.half_width.unwrap();
        assert!((hw - 4.3027 / 3f64.sqrt()).abs() < 1e-9, "{hw}");
        assert_eq!(Interval::of(&[5.0]).half_width, None);
        assert_eq!(Interval::of(&[]).mean, None);
        assert!((t_quantile_95(1000) - 1.9623).abs() < 1e-3);
    }

    #[test]
    fn a_bootstrap_interval_holds_the_ratio_and_narrows_with_data() {
        // Units with ratio 2 ± noise: the interval holds 2 and is narrower for more units.
        let units = |n: usize| -> Vec<(f64, f64)> {
            (0..n)
                .map(|i| {
                    let b = 10.0 + (i % 7) as f64;
                    (2.0 * b + if i % 2 == 0 { 3.0 } else { -3.0 }, b)
                })
                .collect()
        };
        let small = bootstrap_ratio(&units(10), 2000, 7).unwrap();
        let large = bootstrap_ratio(&units(1000), 2000, 7).unwrap();
        for b in [small, large] {
            assert!(b.low <= 2.0 && 2.0 <= b.high, "{b:?}");
        }
        assert!(large.high - large.low < (small.high - small.low) / 4.0);
        // Deterministic for a seed; constant units give a point.
        assert_eq!(
            bootstrap_ratio(&units(10), 500, 3),
            bootstrap_ratio(&units(10), 500, 3)
        );
        let point = bootstrap_ratio(&[(3.0, 1.5); 5], 100, 1).unwrap();
        assert_eq!((point.low, point.high), (2.0, 2.0));
        assert_eq!(bootstrap_ratio(&[], 100, 1), None);
        assert_eq!(bootstrap_ratio(&[(0.0, 0.0)], 100, 1), None);
        assert_eq!(
            bootstrap_ratio(&[(1.0, 0.0)], 10, 1).unwrap().low,
            f64::INFINITY
        );
    }
}
