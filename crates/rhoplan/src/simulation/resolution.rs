//! Step 4's avoidance loop: the known collisions in range, earliest first, handed to the
//! collision avoidance function (one cs each), under the range rule; the full space-time
//! replan's back-off; and the resolution of a collision with limited knowledge.

use std::collections::{BTreeSet, VecDeque};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use super::Simulation;
use crate::avoidance::{CollisionAvoidance, Method, Resolution, Unresolved};
use crate::belief::Knowledge;
use crate::collision_search::{Collision, KnownFrom, SpaceTimeIndex};
use crate::map::{Cell, Grid};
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
    ///
    /// With two threads or more, a busy known set and at least half of the last step's calls
    /// failed, calls are made ahead, two at a time: a call that fails changes nothing the
    /// next one reads but the failed list (and most fail in a crowd), so the collisions the
    /// loop would take up one after another while calls fail are known in advance, a chain
    /// ([`Simulation::chain`]). Its calls are shared by two threads ([`Calls::round`]) up to
    /// the first that succeeds; the loop then takes up its collisions one by one as before
    /// and uses a call's answer only where it takes up exactly that collision with the same
    /// replan back-off. The outcome is that of the calls one after another, on any number of
    /// threads.
    pub(super) fn avoid(&mut self, now: u32, m: &mut StepMetrics) {
        // Calls ahead pay only where most calls fail (at 4,000 lifelong robots nearly all
        // succeed, and the second thread's work would be thrown away): the last step's
        // calls decide.
        let (failed, calls) = self.last_calls;
        let ahead = rayon::current_num_threads() >= 2
            && self.search.known().len() >= AHEAD_MIN
            && failed * 2 >= calls
            && calls > 0;
        let (failed_before, calls_before) = (self.totals.failed_resolutions, m.cs);
        if ahead {
            // The loop runs on a worker of the pool, where `rayon::join` hands work to the
            // other workers at little cost (from outside the pool each join would wait for
            // a worker). While it runs, a second worker looks for that work without pause:
            // the calls take microseconds, less than a sleeping worker takes to wake.
            let done = AtomicBool::new(false);
            rayon::scope(|s| {
                s.spawn(|_| {
                    while !done.load(Ordering::Acquire) {
                        if rayon::yield_now() != Some(rayon::Yield::Executed) {
                            std::hint::spin_loop();
                        }
                    }
                });
                self.avoid_loop(now, m, true);
                done.store(true, Ordering::Release);
            });
        } else {
            self.avoid_loop(now, m, false);
        }
        self.last_calls = (
            self.totals.failed_resolutions - failed_before,
            u64::from(m.cs - calls_before),
        );
    }

    /// The avoidance loop of [`Simulation::avoid`]; with `ahead`, calls are made ahead in
    /// chains.
    fn avoid_loop(&mut self, now: u32, m: &mut StepMetrics, ahead: bool) {
        let n = self.positions.len();
        let calls = self
            .config
            .avoidance
            .as_ref()
            .map_or(1, |a| a.max_calls_per_robot);
        let budget = calls as usize * n.max(1);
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
        // The call made ahead for the collision to take up next should this one fail.
        let mut pending: VecDeque<Ahead> = VecDeque::new();
        // The chain of collisions whose calls are made side by side (reused).
        let mut chain = Vec::with_capacity(AHEAD_CHAIN);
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
            // A call made ahead is for the collision the loop now takes up (its one before
            // failed).
            debug_assert!(
                pending
                    .front()
                    .is_none_or(|p| Some(p.collision) == candidate),
                "the call made ahead must be for the next candidate"
            );
            let Some(c) = candidate else { break };
            if m.cs as usize >= budget {
                break;
            }
            m.cs += 1;
            let pair = [c.robots.0, c.robots.1];
            let skip = self.skip_replan(now, &c);
            let made = match pending.pop_front() {
                Some(p) if p.collision == c && p.skip == skip => Some(p.result),
                Some(_) => {
                    // Not the call the loop takes up (a failed replan changed a back-off).
                    pending.clear();
                    None
                }
                None => None,
            };
            if made.is_none() && ahead {
                let room = budget - m.cs as usize;
                self.chain(
                    now,
                    &failed,
                    &recheck,
                    frontier,
                    last,
                    (c, skip),
                    room,
                    &mut chain,
                );
            }
            let calls = Calls {
                grid: &self.grid,
                knowledge: self.knowledge.as_ref(),
                index: self.search.index(),
                targets: &self.targets,
                now,
            };
            let resolution = if let Some(result) = made {
                self.calls_ahead += 1;
                result
            } else if ahead {
                let mut results =
                    calls.round([&mut self.avoidance, &mut self.avoidance_ahead], &chain);
                let first = results.remove(0);
                pending.extend(chain[1..].iter().zip(results).map(
                    |(&(collision, skip), result)| Ahead {
                        collision,
                        skip,
                        result,
                    },
                ));
                first
            } else {
                calls.call(&mut self.avoidance, &c, skip, &NEVER)
            };
            match resolution {
                Ok(res) => {
                    // The index changes: an answer made ahead may no longer hold.
                    pending.clear();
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
                    if let Some(joint) = &mut self.joint {
                        // Past the joint plan's window: the detour joins the plan as it is.
                        joint.adopt(y as usize, &res.path);
                    }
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

    /// For collision `c`'s two robots (lower index, higher index): whether the avoidance
    /// function is not to try the full replan (the back-off after failed ones).
    fn skip_replan(&self, now: u32, c: &Collision) -> [bool; 2] {
        pair_skip(&self.robots.replan_after, now, c)
    }

    /// The collisions the avoidance loop takes up from `first` on should each call before
    /// fail (a failure changes nothing but the failed list, and the replan back-offs of its
    /// pair), with their replan back-offs now: `first`, then the collisions to take up
    /// again that are still known and to resolve, then the scan's next ones after
    /// `frontier` up to time `last` (the collisions taken up again all lie before the
    /// frontier, the scan's after it); at most [`AHEAD_CHAIN`], and `room` after `first`
    /// (the calls left in the step's budget).
    /// The chain is written into `chain`.
    #[expect(clippy::too_many_arguments, reason = "the loop's state, each named")]
    fn chain(
        &self,
        now: u32,
        failed: &[Collision],
        recheck: &BTreeSet<Collision>,
        frontier: Option<Collision>,
        last: u32,
        first: (Collision, [bool; 2]),
        room: usize,
        chain: &mut Vec<(Collision, [bool; 2])>,
    ) {
        let take_up = |d: &&Collision| **d != first.0 && self.to_resolve(now, failed, d);
        let again = recheck
            .iter()
            .filter(|d| self.search.known().contains(d))
            .filter(take_up);
        let from = frontier.map_or(KnownFrom::Start, KnownFrom::After);
        let scan = self
            .search
            .known_from(from)
            .take_while(|d| d.time <= last)
            .filter(take_up);
        chain.clear();
        chain.extend(
            std::iter::once(first)
                .chain(again.chain(scan).map(|d| (*d, self.skip_replan(now, d))))
                .take(AHEAD_CHAIN.min(room.saturating_add(1))),
        );
    }

    /// Whether the avoidance loop takes up known collision `c`: its robots know each other, it
    /// is in range, and it has not `failed` (sorted) at this step.
    fn to_resolve(&self, now: u32, failed: &[Collision], c: &Collision) -> bool {
        failed.binary_search(c).is_err()
            && c.time > self.avoid_after
            && self.knows(c)
            && self.in_range(now, c)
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
        let rule = self
            .config
            .avoidance
            .as_ref()
            .map_or(RangeRule::Both, |a| a.range_rule);
        match rule {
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

/// The longest chain of calls made side by side (see [`Calls::round`]): in a crowd about
/// three calls in four fail, so a chain seldom runs this long before one succeeds.
const AHEAD_CHAIN: usize = 8;

/// The avoidance loop makes the next call ahead only where the known set holds this many
/// collisions (below, a step's few calls are not worth the second thread's hand-over).
const AHEAD_MIN: usize = 16;

/// For collision `c`'s two robots (lower index, higher index): whether the full replan is
/// backed off at `now` (`replan_after`, per robot).
fn pair_skip(replan_after: &[u32], now: u32, c: &Collision) -> [bool; 2] {
    [c.robots.0, c.robots.1].map(|k| now < replan_after[k as usize])
}

/// A call of the avoidance function made ahead: its collision, its replan back-off and its
/// answer.
struct Ahead {
    collision: Collision,
    skip: [bool; 2],
    result: Result<Resolution, Unresolved>,
}

/// A call that is never given up.
static NEVER: AtomicBool = AtomicBool::new(false);

/// What a call of the avoidance function reads (shared by the calls made side by side).
struct Calls<'a> {
    grid: &'a Grid,
    knowledge: Option<&'a Knowledge>,
    index: &'a SpaceTimeIndex,
    targets: &'a [Cell],
    now: u32,
}

impl Calls<'_> {
    /// The calls of a `chain` of collisions (each to be taken up should the calls before it
    /// fail), on two threads, each with its scratch buffers: each thread takes the next call
    /// of the chain when free; a call that succeeds gives up the calls after it. The answers
    /// of the calls up to and including the first that succeeds, in chain order (all of
    /// them where none does): each one what the call alone would answer.
    fn round(
        &self,
        scratch: [&mut CollisionAvoidance; 2],
        chain: &[(Collision, [bool; 2])],
    ) -> Vec<Result<Resolution, Unresolved>> {
        debug_assert!(chain.len() <= AHEAD_CHAIN);
        let next = AtomicUsize::new(0);
        let stops: [AtomicBool; AHEAD_CHAIN] = std::array::from_fn(|_| AtomicBool::new(false));
        let stops = &stops[..chain.len()];
        let work = |avoidance: &mut CollisionAvoidance| {
            let mut answers = Vec::new();
            loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= chain.len() || stops[i].load(Ordering::Relaxed) {
                    return answers;
                }
                let (c, skip) = &chain[i];
                let answer = self.call(avoidance, c, *skip, &stops[i]);
                if answer.is_ok() {
                    for stop in &stops[i + 1..] {
                        stop.store(true, Ordering::Relaxed);
                    }
                }
                answers.push((i, answer));
            }
        };
        let [one, two] = scratch;
        let (mut answers, more) = rayon::join(|| work(one), || work(two));
        answers.extend(more);
        answers.sort_unstable_by_key(|&(i, _)| i);
        // Calls after a success were given up or are of no use; before it, none is missing
        // (calls are taken in order and only later ones are given up).
        let kept = answers
            .iter()
            .position(|(_, answer)| answer.is_ok())
            .map_or(answers.len(), |ok| ok + 1);
        answers.truncate(kept);
        debug_assert!(
            answers.iter().enumerate().all(|(k, &(i, _))| i == k),
            "the chain's calls up to a success are all made"
        );
        answers.into_iter().map(|(_, answer)| answer).collect()
    }

    /// One call (one cs) for collision `c` with these scratch buffers, given up once `stop`
    /// is set.
    fn call(
        &self,
        avoidance: &mut CollisionAvoidance,
        c: &Collision,
        skip: [bool; 2],
        stop: &AtomicBool,
    ) -> Result<Resolution, Unresolved> {
        match self.knowledge {
            None => avoidance.resolve(self.grid, self.index, self.targets, c, self.now, skip, stop),
            Some(kn) => self.call_known(avoidance, kn, c, skip, stop),
        }
    }

    /// One call of the avoidance function with limited knowledge: the collision of robots i
    /// and j is resolved on the belief of i (both hold it when they are in one group) and
    /// against the paths of the robots either of them knows, and of no other. The avoidance
    /// function is given a space-time index of just those robots, numbered in their order
    /// (so the yield rules, which look at robot indices, decide as they would), and its
    /// answer is mapped back.
    fn call_known(
        &self,
        avoidance: &mut CollisionAvoidance,
        knowledge: &Knowledge,
        c: &Collision,
        skip_replan: [bool; 2],
        stop: &AtomicBool,
    ) -> Result<Resolution, Unresolved> {
        let (index, targets, now) = (self.index, self.targets, self.now);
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
                stop,
            )
            .map(|mut res| {
                res.robot = known[res.robot as usize];
                res
            })
    }
}
