//! The scheduler's search for a robot's cheapest task ([`super::GreedyScheduler`]): the tasks
//! of a step in square buckets of the map by their next errand, searched ring by ring around
//! the robot and stopped once no bucket left can hold a task as cheap as the best found. The
//! answer is the same as a scan of every task (ties included); at 10,000 robots and 15,000
//! tasks the scan made the first step take seconds.

/// A bucket's side, in cells.
const SIDE: u32 = 16;

/// A task as the search sees it: its next errand's column and row, and the Manhattan length
/// between its errands (`own`), added to the distance from the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Spot {
    pub at: (u32, u32),
    pub own: u64,
}

/// The tasks of a step in buckets: each bucket's tasks (indices into the step's list, in
/// increasing order) and their least `own`.
#[derive(Debug, Clone, Default)]
pub(super) struct Buckets {
    columns: u32,
    rows: u32,
    /// Bucket b's tasks are `items[starts[b]..starts[b + 1]]`.
    starts: Vec<u32>,
    items: Vec<u32>,
    least_own: Vec<u64>,
    /// The least `own` of all.
    least: u64,
}

fn manhattan(a: (u32, u32), b: (u32, u32)) -> u64 {
    u64::from(a.0.abs_diff(b.0)) + u64::from(a.1.abs_diff(b.1))
}

impl Buckets {
    /// The buckets of `spots` on a map `width` × `height`.
    pub fn fill(&mut self, width: u32, height: u32, spots: impl Iterator<Item = Spot> + Clone) {
        self.columns = width.div_ceil(SIDE).max(1);
        self.rows = height.div_ceil(SIDE).max(1);
        let count = (self.columns * self.rows) as usize;
        self.starts.clear();
        self.starts.resize(count + 1, 0);
        self.least_own.clear();
        self.least_own.resize(count, u64::MAX);
        self.least = u64::MAX;
        for s in spots.clone() {
            let b = self.bucket(s.at);
            self.starts[b + 1] += 1;
            self.least_own[b] = self.least_own[b].min(s.own);
            self.least = self.least.min(s.own);
        }
        for b in 0..count {
            self.starts[b + 1] += self.starts[b];
        }
        self.items.clear();
        self.items.resize(self.starts[count] as usize, 0);
        let mut next = self.starts.clone();
        for (i, s) in spots.enumerate() {
            let b = self.bucket(s.at);
            self.items[next[b] as usize] = i as u32;
            next[b] += 1;
        }
    }

    fn bucket(&self, at: (u32, u32)) -> usize {
        let (x, y) = (
            (at.0 / SIDE).min(self.columns - 1),
            (at.1 / SIDE).min(self.rows - 1),
        );
        (y * self.columns + x) as usize
    }

    /// The least `(cost, key(i), i)` over the tasks i with `cost = Manhattan(here, at) + own`
    /// that `eligible(i, cost)` lets through, `spot(i)` the task's place; `None` if none.
    pub fn cheapest(
        &self,
        here: (u32, u32),
        spot: impl Fn(usize) -> Spot,
        key: impl Fn(usize) -> u64,
        eligible: impl Fn(usize, u64) -> bool,
    ) -> Option<(u64, u64, usize)> {
        let mut best: Option<(u64, u64, usize)> = None;
        let (hx, hy) = (
            (here.0 / SIDE).min(self.columns - 1),
            (here.1 / SIDE).min(self.rows - 1),
        );
        let rings = self.columns.max(self.rows);
        for r in 0..rings {
            // Every cell of a bucket r rings out is at least (r − 1) × SIDE + 1 away.
            let near = if r == 0 {
                0
            } else {
                u64::from((r - 1) * SIDE + 1)
            };
            if best.is_some_and(|b| near.saturating_add(self.least) > b.0) {
                break;
            }
            let mut visit = |bx: u32, by: u32| {
                let b = (by * self.columns + bx) as usize;
                let (x0, y0) = (bx * SIDE, by * SIDE);
                let dx = here.0.saturating_sub(x0 + SIDE - 1) + x0.saturating_sub(here.0);
                let dy = here.1.saturating_sub(y0 + SIDE - 1) + y0.saturating_sub(here.1);
                let bound = u64::from(dx + dy).saturating_add(self.least_own[b]);
                if best.is_some_and(|b| bound > b.0) {
                    return;
                }
                for &i in &self.items[self.starts[b] as usize..self.starts[b + 1] as usize] {
                    let i = i as usize;
                    let s = spot(i);
                    let cost = manhattan(here, s.at) + s.own;
                    if !eligible(i, cost) {
                        continue;
                    }
                    let candidate = (cost, key(i), i);
                    if best.is_none_or(|b| candidate < b) {
                        best = Some(candidate);
                    }
                }
            };
            // The ring's buckets: its top and bottom rows, then its sides between them.
            let (x0, x1) = (hx.saturating_sub(r), (hx + r).min(self.columns - 1));
            let top = hy.checked_sub(r);
            let bottom = Some(hy + r).filter(|&y| y < self.rows && r > 0);
            for by in top.into_iter().chain(bottom) {
                for bx in x0..=x1 {
                    visit(bx, by);
                }
            }
            if r > 0 {
                let (y0, y1) = ((hy + 1).saturating_sub(r), (hy + r - 1).min(self.rows - 1));
                let left = hx.checked_sub(r);
                let right = Some(hx + r).filter(|&x| x < self.columns);
                for bx in left.into_iter().chain(right) {
                    for by in y0..=y1 {
                        visit(bx, by);
                    }
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_cheapest_task_is_the_scans() {
        // Random maps, tasks (several on a cell, equal costs), robots anywhere and a random
        // half of the tasks not eligible at a cost: the buckets give what a scan of all gives.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut buckets = Buckets::default();
        let mut found = 0;
        for _ in 0..200 {
            let (w, h) = (rng.random_range(1..90u32), rng.random_range(1..90u32));
            let n = rng.random_range(0..60usize);
            let spots: Vec<Spot> = (0..n)
                .map(|_| Spot {
                    at: (rng.random_range(0..w), rng.random_range(0..h)),
                    own: rng.random_range(0..20),
                })
                .collect();
            let keys: Vec<u64> = (0..n).map(|_| rng.random_range(0..8)).collect();
            let limits: Vec<u64> = (0..n)
                .map(|_| {
                    if rng.random_bool(0.5) {
                        u64::MAX
                    } else {
                        rng.random_range(0..120)
                    }
                })
                .collect();
            buckets.fill(w, h, spots.iter().copied());
            for _ in 0..20 {
                let here = (rng.random_range(0..w), rng.random_range(0..h));
                let eligible = |i: usize, cost: u64| cost < limits[i];
                let scan = (0..n)
                    .map(|i| (manhattan(here, spots[i].at) + spots[i].own, keys[i], i))
                    .filter(|&(cost, _, i)| eligible(i, cost))
                    .min();
                let got = buckets.cheapest(here, |i| spots[i], |i| keys[i], eligible);
                assert_eq!(got, scan, "{w}×{h}, {n} tasks, robot at {here:?}");
                found += usize::from(got.is_some());
            }
        }
        assert!(found > 1000, "only {found} queries found a task");
    }

    #[test]
    fn a_tie_across_a_bucket_edge_goes_to_the_lower_key() {
        // The robot on the last column of its bucket; a task one cell left of it (key 9) and
        // one a cell right, in the next bucket (key 1): both cost 1, and the next bucket's
        // lower bound equals that cost, so it must still be searched.
        let spots = [
            Spot {
                at: (14, 0),
                own: 0,
            },
            Spot {
                at: (16, 0),
                own: 0,
            },
        ];
        let keys = [9, 1];
        let mut buckets = Buckets::default();
        buckets.fill(40, 20, spots.iter().copied());
        let got = buckets.cheapest((15, 0), |i| spots[i], |i| keys[i], |_, _| true);
        assert_eq!(got, Some((1, 1, 1)));
    }
}
