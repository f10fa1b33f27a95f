//! Step 4's avoidance loop: the known collisions in range, earliest first, handed to the
//! collision avoidance function (one cs each), under the range rule; the full space-time
//! replan's back-off; and the resolution of a collision with limited knowledge.

use std::time::Instant;

use super::Simulation;
use crate::avoidance::{CollisionAvoidance, Method, Resolution, Unresolved};
use crate::belief::Knowledge;
use crate::collision_search::{Collision, KnownFrom, SpaceTimeIndex};
use crate::map::Cell;
use crate::metrics::StepMetrics;
use crate::range::{horizon, latest_horizon, Range, RangeRule};

/// A robot whose full replan found no path f times in a row tries again only after
/// 2^(f − 1) steps, f at most this.
pub(super) const REPLAN_BACKOFF_CAP: u32 = 5;

/// Debug builds check the avoidance loop's resumed scan against a whole scan of the known
/// collisions up to this many of them.
const CHECKED_SCAN: usize = 4096;

impl Simulation {
    /// Resolve, earliest first, every known collision in range.
    pub(super) fn avoid(&mut self, now: u32, m: &mut StepMetrics) {
        let n = self.positions.len();
        let budget = self.config.max_calls_per_robot as usize * n.max(1);
        let mut failed = std::mem::take(&mut self.buffers.failed);
        failed.clear();
        let started = Instant::now();
        let mut search_time = 0.0;
        // The scan goes forward through the known set, ordered by time: every collision up to
        // `frontier` was failed, unknown or out of range when the scan passed it, and stays so
        // unless a resolution affects one of its robots. A resolution changes the yielding
        // robot's path from some time a on: collisions of that robot can be new, and the ranges
        // of the pair and of the robots whose collisions with it came or went can change (a
        // robot's range depends on its collisions and resolutions before a collision only),
        // from min(a, τ) on. Those robots' collisions from then up to the frontier are taken up
        // again (`recheck`), the rest are not scanned twice; a failure changes nothing.
        let mut frontier: Option<Collision> = None;
        let mut recheck = std::mem::take(&mut self.buffers.recheck);
        recheck.clear();
        // No robot's range reaches past `last` (a time window's end), and the known set is
        // ordered by time: the scan stops there.
        let last = self.latest_horizon(now);
        loop {
            let mut candidate = None;
            while let Some(c) = recheck.pop_first() {
                if self.search.known().contains(&c) && self.to_resolve(now, &failed, &c) {
                    candidate = Some(c);
                    break;
                }
            }
            if candidate.is_none() {
                let from = frontier.map_or(KnownFrom::Start, KnownFrom::After);
                candidate = self
                    .search
                    .known_from(from)
                    .take_while(|c| c.time <= last)
                    .find(|c| self.to_resolve(now, &failed, c))
                    .copied();
                frontier = candidate.or(frontier);
            }
            // Debug builds check the scan against a whole one (on small known sets only: the
            // whole scan is what the frontier saves).
            if cfg!(debug_assertions) && self.search.known().len() <= CHECKED_SCAN {
                let whole = self
                    .search
                    .known()
                    .iter()
                    .find(|c| self.to_resolve(now, &failed, c));
                assert_eq!(
                    candidate.as_ref(),
                    whole,
                    "the scan must find the earliest candidate of a whole scan"
                );
            }
            let Some(c) = candidate else { break };
            if m.cs as usize >= budget {
                break;
            }
            m.cs += 1;
            let pair = [c.robots.0, c.robots.1];
            let skip = pair.map(|k| now < self.robots.replan_after[k as usize]);
            let resolution = match &self.knowledge {
                None => self.avoidance.resolve(
                    &self.grid,
                    self.search.index(),
                    &self.targets,
                    &c,
                    now,
                    skip,
                ),
                Some(kn) => resolve_known(
                    &mut self.avoidance,
                    kn,
                    self.search.index(),
                    &self.targets,
                    &c,
                    now,
                    skip,
                ),
            };
            match resolution {
                Ok(res) => {
                    match res.method {
                        Method::Detour { .. } => self.totals.detours += 1,
                        Method::Replan => {
                            self.totals.space_time_replans += 1;
                            self.robots.replan_failures[res.robot as usize] = 0;
                        }
                    }
                    let s = Instant::now();
                    // The robots it affects: the pair, and the partners of the yielding
                    // robot's collisions before and after its new path is searched.
                    let y = res.robot;
                    let mut affected = std::mem::take(&mut self.buffers.affected);
                    affected.clear();
                    affected.extend(pair);
                    affected.extend(self.search.collisions_of(y).iter().map(|f| f.other(y)));
                    let changed = self.search.set_path(y, res.path);
                    self.search.search(y, now);
                    affected.extend(self.search.collisions_of(y).iter().map(|f| f.other(y)));
                    search_time += s.elapsed().as_secs_f64();
                    m.cf += 1;
                    let ranges = pair.map(|k| self.robots.ranges[k as usize]);
                    m.overdrawn += self.robots.slots.record(c.robots, c.time, now, ranges);
                    if let Some(edge) = frontier {
                        let since = changed.min(c.time);
                        affected.sort_unstable();
                        affected.dedup();
                        for &k in &affected {
                            // A robot's collisions are in the known set's order.
                            let list = self.search.collisions_of(k);
                            let first = list.partition_point(|f| f.time < since);
                            recheck.extend(list[first..].iter().take_while(|f| **f <= edge));
                        }
                    }
                    self.buffers.affected = affected;
                }
                Err(unresolved) => {
                    for (k, failed) in pair.into_iter().zip(unresolved.replan_failed) {
                        if failed {
                            let k = k as usize;
                            let f = &mut self.robots.replan_failures[k];
                            *f = (*f + 1).min(REPLAN_BACKOFF_CAP);
                            self.robots.replan_after[k] = now + (1 << (*f - 1));
                        }
                    }
                    self.totals.failed_resolutions += 1;
                    let at = failed.binary_search(&c).unwrap_or_else(|i| i);
                    failed.insert(at, c);
                }
            }
        }
        m.collisions_unresolved = self
            .search
            .known()
            .iter()
            .take_while(|c| c.time <= last)
            .filter(|c| self.to_resolve(now, &[], c))
            .count() as u32;
        self.buffers.failed = failed;
        self.buffers.recheck = recheck;
        self.timings.search_seconds += search_time;
        self.timings.avoidance_seconds += started.elapsed().as_secs_f64() - search_time;
    }

    /// Whether the avoidance loop takes up known collision `c`: its robots know each other, it
    /// is in range, and it has not `failed` (sorted) at this step.
    fn to_resolve(&self, now: u32, failed: &[Collision], c: &Collision) -> bool {
        failed.binary_search(c).is_err() && self.knows(c) && self.in_range(now, c)
    }

    /// The latest time any robot's range reaches at this step (a time window's end, or
    /// `u32::MAX`).
    pub(super) fn latest_horizon(&self, now: u32) -> u32 {
        self.robots
            .ranges
            .iter()
            .map(|&r| latest_horizon(r, now))
            .max()
            .unwrap_or(now)
    }

    /// Whether collision `c` is in range under the configured [`RangeRule`]: for `both`, it
    /// takes a free slot of each of its two robots ([`crate::range::Slots::has_slot`]); for
    /// `either`, it lies within the horizon h_k of one of them ([`horizon`]). Both count the
    /// collisions each robot knows of.
    fn in_range(&self, now: u32, c: &Collision) -> bool {
        let known = |k: u32| {
            self.search
                .collisions_of(k)
                .iter()
                .filter(move |f| self.knows(f))
        };
        let pair = [c.robots.0, c.robots.1];
        let slots = &self.robots.slots;
        match self.config.range_rule {
            RangeRule::Both => pair.into_iter().all(|k| {
                let range = self.robots.ranges[k as usize];
                let cap = match range {
                    Range::Collisions(rho) => rho as usize,
                    Range::Unlimited | Range::Window(_) => 0,
                };
                let before = known(k).take(cap).take_while(|f| *f < c).count();
                slots.has_slot(k, range, now, c.time, before)
            }),
            RangeRule::Either => pair.into_iter().any(|k| {
                let found = known(k).map(|f| f.time);
                let range = self.robots.ranges[k as usize];
                c.time <= horizon(range, now, slots.times(k), found)
            }),
        }
    }

    /// Whether the robots of collision `c` know each other (always, with global knowledge):
    /// a collision with a robot one does not know of is invisible to the collision search.
    pub(super) fn knows(&self, c: &Collision) -> bool {
        known_pair(self.knowledge.as_ref(), c)
    }
}

/// Whether the robots of collision `c` know each other (always, with global knowledge).
pub(super) fn known_pair(knowledge: Option<&Knowledge>, c: &Collision) -> bool {
    knowledge.is_none_or(|kn| kn.knows(c.robots.0, c.robots.1))
}

/// One call of the avoidance function with limited knowledge: the collision of robots i and j
/// is resolved on the belief of i (both hold it when they are in one group) and against the
/// paths of the robots either of them knows, and of no other. The avoidance function is given
/// a space-time index of just those robots, numbered in their order (so the yield rules, which
/// look at robot indices, decide as they would), and its answer is mapped back.
fn resolve_known(
    avoidance: &mut CollisionAvoidance,
    knowledge: &Knowledge,
    index: &SpaceTimeIndex,
    targets: &[Cell],
    c: &Collision,
    now: u32,
    skip_replan: [bool; 2],
) -> Result<Resolution, Unresolved> {
    let (i, j) = c.robots;
    let known: Vec<u32> = (0..index.robots() as u32)
        .filter(|&r| knowledge.knows(i, r) || knowledge.knows(j, r))
        .collect();
    let local = |r: u32| known.partition_point(|&k| k < r) as u32;
    let belief = knowledge.belief(i as usize);
    let view = SpaceTimeIndex::new(
        belief.len(),
        known.iter().map(|&r| index.path(r).clone()).collect(),
    );
    let local_targets: Vec<Cell> = known.iter().map(|&r| targets[r as usize]).collect();
    let local_collision = Collision {
        robots: (local(i), local(j)),
        ..*c
    };
    avoidance
        .resolve(
            belief,
            &view,
            &local_targets,
            &local_collision,
            now,
            skip_replan,
        )
        .map(|mut res| {
            res.robot = known[res.robot as usize];
            res
        })
}
