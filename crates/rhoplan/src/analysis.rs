//! Environment analysis: the difference between this step's map and the last one, and the
//! online estimate ω̂ of the rate of change (the paper's "environmental analysis module").
//!
//! The robots do not know ω: they see the map. One step's observed rate is
//! |cells that became obstacles| / |obstacles| × 100 — an obstacle that moves shows as one cell
//! freed and one cell taken — and ω̂ is the mean of that rate over a sliding window of the last
//! `window` steps (fewer at the start). Before the first step ω̂ = 0.
//!
//! The estimate counts dynamic and static obstacles alike in the denominator only when the
//! caller says so: `EnvironmentAnalysis::observe` takes the denominator, and the simulator
//! passes the number of dynamic obstacles, so that ω̂ estimates the configured ω.

use std::collections::VecDeque;

use crate::environment::MapChange;

/// The sliding-window estimate of ω.
#[derive(Debug, Clone)]
pub(crate) struct EnvironmentAnalysis {
    window: usize,
    rates: VecDeque<f64>,
}

impl EnvironmentAnalysis {
    /// An estimator over the last `window` steps (at least 1).
    pub fn new(window: usize) -> Self {
        Self {
            window: window.max(1),
            rates: VecDeque::with_capacity(window.max(1)),
        }
    }

    /// Take in one step's difference, with `obstacles` the number of obstacles that could have
    /// changed; returns the new ω̂ in %.
    pub fn observe(&mut self, change: &MapChange, obstacles: usize) -> f64 {
        let rate = if obstacles == 0 {
            0.0
        } else {
            change.added.len() as f64 / obstacles as f64 * 100.0
        };
        self.observe_rate(rate)
    }

    /// Take in one step's observed rate of change, in %; returns the new ω̂ in %. (A robot
    /// that sees only part of the map computes its rate itself: [`crate::belief`].)
    pub fn observe_rate(&mut self, rate: f64) -> f64 {
        if self.rates.len() == self.window {
            self.rates.pop_front();
        }
        self.rates.push_back(rate);
        self.estimate()
    }

    /// ω̂: the mean observed rate over the window, in % (0 before any observation).
    ///
    /// The mean is recomputed from the window, so it carries no rounding drift over long runs.
    pub fn estimate(&self) -> f64 {
        if self.rates.is_empty() {
            0.0
        } else {
            self.rates.iter().sum::<f64>() / self.rates.len() as f64
        }
    }
}

/// The difference between two maps of equal size: (cells freed, cells that became
/// obstacles), each in index order.
#[cfg(test)]
pub(crate) fn difference(before: &[bool], after: &[bool]) -> MapChange {
    let mut change = MapChange::default();
    for (c, (&b, &a)) in before.iter().zip(after).enumerate() {
        match (b, a) {
            (true, false) => change.removed.push(c as u32),
            (false, true) => change.added.push(c as u32),
            _ => {}
        }
    }
    change
}

#[cfg(test)]
mod tests {
    use super::*;

    fn change(n: usize) -> MapChange {
        MapChange {
            removed: (0..n as u32).collect(),
            added: (100..100 + n as u32).collect(),
        }
    }

    #[test]
    fn estimate_is_a_sliding_mean() {
        let mut a = EnvironmentAnalysis::new(2);
        assert_eq!(a.estimate(), 0.0);
        assert_eq!(a.observe(&change(10), 100), 10.0);
        assert_eq!(a.observe(&change(20), 100), 15.0);
        // The first observation leaves the window.
        assert_eq!(a.observe(&change(0), 100), 10.0);
        assert_eq!(a.observe(&change(0), 0), 0.0);
    }

    #[test]
    fn difference_lists_both_sides() {
        let before = [true, false, true, false];
        let after = [false, false, true, true];
        let d = difference(&before, &after);
        assert_eq!(d.removed, vec![0]);
        assert_eq!(d.added, vec![3]);
    }
}
