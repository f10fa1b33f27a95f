//! What a trace's map changes alone cost: each robot's earliest arrival had it been alone on
//! the map and known every change in advance.
//!
//! On a map that changes, a planner's sum of costs mixes two causes: the robots' meetings and
//! the walls that close and open their ways. [`arrival_bound`] separates the second: for each
//! robot it finds the first step at which a robot alone could stand on its target, moving one
//! cell (N, E, S, W) or waiting each step, never on an obstacle of that step, on the trace's own
//! sequence of maps (the obstacles of step t hold for the cells after its moves). The sum over
//! the robots bounds from below the sum of costs of any plan that would have met the same map
//! sequence (the environment of a run avoids the cells robots stand on, so another plan could
//! have met other changes: the bound describes this run's maps, not every run's). Like the
//! rest of the validator it reads the trace alone.

use crate::trace::{Trace, Xy};

/// Each robot's earliest arrival on a trace's maps (see the module).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ArrivalBound {
    /// Per robot, in robot order: the first step t at which it could stand on its target
    /// (0: it starts there), or `None` when no step of the trace allows it.
    pub earliest: Vec<Option<u32>>,
    /// Per robot: the step after which it stayed on its target to the end of the trace, as
    /// the run's sum of costs counts it (0: it never left its start on its target), or
    /// `None` when it is off its target at the end.
    pub arrived: Vec<Option<u32>>,
}

impl ArrivalBound {
    /// The sum of the earliest arrivals of the robots that both the bound and the run bring
    /// home, their sum of costs in the run, and how many they are.
    pub fn sums(&self) -> (u64, u64, usize) {
        let both = self
            .earliest
            .iter()
            .zip(&self.arrived)
            .filter_map(|(e, a)| e.zip(*a));
        both.fold((0, 0, 0), |(b, r, n), (e, a)| {
            (b + u64::from(e), r + u64::from(a), n + 1)
        })
    }
}

/// The earliest arrivals of `trace`'s robots alone on its maps, or `None` where the question
/// does not apply: lifelong tasks (a robot's target changes) or a map larger than the
/// validator's [`super::MAX_CELLS`]. Meant for a trace that [`super::validate`] accepts: cells
/// off the map are skipped, so a malformed trace gives a meaningless bound, not a panic. Robots
/// that turn are bounded as if they moved on the grid (turning only adds steps).
pub fn arrival_bound(trace: &Trace) -> Option<ArrivalBound> {
    let lifelong = trace.steps.iter().any(|s| !s.tasks.is_empty())
        || trace.info.as_ref().is_some_and(|i| i.tasks.is_some());
    let (w, h) = (trace.width as usize, trace.height as usize);
    if lifelong || w == 0 || h == 0 || (w as u64) * (h as u64) > super::MAX_CELLS {
        return None;
    }
    let map = Bits::new(w, h);
    let mut free = map.full();
    for &c in &trace.obstacles {
        map.set(&mut free, c, false);
    }
    let n = trace.robots.len();
    let mut reach: Vec<Vec<u64>> = trace
        .robots
        .iter()
        .map(|r| {
            let mut b = map.empty();
            map.set(&mut b, r.start, true);
            b
        })
        .collect();
    let mut earliest: Vec<Option<u32>> = trace
        .robots
        .iter()
        .map(|r| (r.start == r.target).then_some(0))
        .collect();
    let mut open: Vec<usize> = (0..n).filter(|&k| earliest[k].is_none()).collect();
    let mut next = map.empty();
    for step in &trace.steps {
        if open.is_empty() {
            break;
        }
        for &c in &step.removed {
            map.set(&mut free, c, true);
        }
        for &c in &step.added {
            map.set(&mut free, c, false);
        }
        open.retain(|&k| {
            map.dilate(&reach[k], &free, &mut next);
            std::mem::swap(&mut reach[k], &mut next);
            if map.get(&reach[k], trace.robots[k].target) {
                earliest[k] = Some(step.t);
                reach[k] = Vec::new();
                false
            } else {
                true
            }
        });
    }
    // The run's arrivals: one past the last time it stood off its target (time 0 the start).
    let arrived = trace
        .robots
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let cells = std::iter::once(r.start).chain(
                trace
                    .steps
                    .iter()
                    .map(|s| s.positions.get(k).copied().unwrap_or(r.start)),
            );
            match cells.enumerate().filter(|&(_, c)| c != r.target).last() {
                None => Some(0),
                Some((t, _)) if t == trace.steps.len() => None,
                Some((t, _)) => Some(t as u32 + 1),
            }
        })
        .collect();
    Some(ArrivalBound { earliest, arrived })
}

/// Cell sets of a W × H map as bits, each row in whole words (bit x of word x / 64).
struct Bits {
    width: usize,
    height: usize,
    words: usize,
}

impl Bits {
    fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            words: width.div_ceil(64),
        }
    }

    fn empty(&self) -> Vec<u64> {
        vec![0; self.words * self.height]
    }

    /// Every cell of the map (the padding bits past the last column stay clear).
    fn full(&self) -> Vec<u64> {
        let mut b = self.empty();
        for row in b.chunks_exact_mut(self.words) {
            for (k, word) in row.iter_mut().enumerate() {
                let left = self.width - 64 * k;
                *word = if left >= 64 {
                    u64::MAX
                } else {
                    (1 << left) - 1
                };
            }
        }
        b
    }

    fn slot(&self, c: Xy) -> Option<(usize, u64)> {
        let (x, y) = (c[0] as usize, c[1] as usize);
        (x < self.width && y < self.height).then(|| (y * self.words + x / 64, 1 << (x % 64)))
    }

    fn set(&self, b: &mut [u64], c: Xy, on: bool) {
        if let Some((i, bit)) = self.slot(c) {
            if on {
                b[i] |= bit;
            } else {
                b[i] &= !bit;
            }
        }
    }

    fn get(&self, b: &[u64], c: Xy) -> bool {
        self.slot(c).is_some_and(|(i, bit)| b[i] & bit != 0)
    }

    /// `out` = the cells of `b` and their 4-neighbours, within `free`.
    fn dilate(&self, b: &[u64], free: &[u64], out: &mut [u64]) {
        let words = self.words;
        for y in 0..self.height {
            let row = &b[y * words..(y + 1) * words];
            for k in 0..words {
                let p = row[k];
                // West and east neighbours: shifts with the carries between words.
                let from_west = (p << 1) | if k > 0 { row[k - 1] >> 63 } else { 0 };
                let from_east = (p >> 1) | if k + 1 < words { row[k + 1] << 63 } else { 0 };
                let up = if y > 0 { b[(y - 1) * words + k] } else { 0 };
                let down = if y + 1 < self.height {
                    b[(y + 1) * words + k]
                } else {
                    0
                };
                let i = y * words + k;
                out[i] = (p | from_west | from_east | up | down) & free[i];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::{TraceRobot, TraceStep};

    fn trace(width: u32, height: u32, obstacles: Vec<Xy>, robots: &[(Xy, Xy)]) -> Trace {
        let mut t = Trace::new(width, height);
        t.obstacles = obstacles;
        t.robots = robots
            .iter()
            .map(|&(start, target)| TraceRobot { start, target })
            .collect();
        t
    }

    #[test]
    fn a_robot_alone_on_a_still_map_arrives_after_its_distance() {
        // 70 columns (two words a row): the way round a wall at x = 3 is 2 longer.
        let wall: Vec<Xy> = (0..2).map(|y| [3, y]).collect();
        let mut t = trace(70, 3, wall, &[([0, 0], [68, 0]), ([5, 1], [5, 1])]);
        for s in 1..=80 {
            t.steps
                .push(TraceStep::new(s, vec![], vec![], vec![[0, 0], [5, 1]]));
        }
        let b = arrival_bound(&t).unwrap();
        assert_eq!(b.earliest, vec![Some(68 + 4), Some(0)]);
        assert_eq!(b.arrived, vec![None, Some(0)]);
    }

    #[test]
    fn a_wall_that_opens_later_is_waited_for_and_one_that_closes_is_not_crossed() {
        // A 5 × 1 corridor closed at x = 2 until step 6 (the change comes before the step's
        // moves): the earliest arrival at x = 4 is step 8, though the distance is 4.
        let mut t = trace(5, 1, vec![[2, 0]], &[([0, 0], [4, 0])]);
        for s in 1..=10 {
            let removed = if s == 6 { vec![[2, 0]] } else { vec![] };
            let x = match s {
                ..=5 => 1,
                6.. => (s - 4).min(4),
            };
            t.steps
                .push(TraceStep::new(s, removed, vec![], vec![[x, 0]]));
        }
        let b = arrival_bound(&t).unwrap();
        assert_eq!(b.earliest, vec![Some(8)]);
        // The run waited at the wall and went on at once: it arrived as early.
        assert_eq!(b.arrived, vec![Some(8)]);
        assert_eq!(b.sums(), (8, 8, 1));
        // Closed again at step 2 (before the robot gets there) and never reopened.
        let mut t = trace(5, 1, vec![], &[([0, 0], [4, 0])]);
        for s in 1..=10 {
            let added = if s == 2 { vec![[3, 0]] } else { vec![] };
            t.steps.push(TraceStep::new(s, vec![], added, vec![[0, 0]]));
        }
        assert_eq!(arrival_bound(&t).unwrap().earliest, vec![None]);
    }

    #[test]
    fn a_robot_that_leaves_its_target_counts_from_its_last_arrival() {
        let mut t = trace(3, 1, vec![], &[([0, 0], [1, 0])]);
        for (s, x) in [(1, 1), (2, 2), (3, 1), (4, 1)] {
            t.steps
                .push(TraceStep::new(s, vec![], vec![], vec![[x, 0]]));
        }
        let b = arrival_bound(&t).unwrap();
        assert_eq!((b.earliest[0], b.arrived[0]), (Some(1), Some(3)));
    }
}
