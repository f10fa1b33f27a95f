//! The motion layer `joint`: one planner for crowds that keeps a joint plan while the map
//! changes (beyond the paper).
//!
//! At every step the robots hold a joint plan whose next W steps are free of conflicts
//! (no two robots on one cell, none swapping cells, none entering a cell where a robot stays
//! for ever): the plan's window. W is the paper's idea as a horizon: with
//! `plan_window = "adaptive"` it is read from `plan_window_table` at ω̂, the whole plan on a
//! map that does not change and a few steps where it changes fast, since far conflicts on a
//! changing map are seldom the ones that come true. Past the window each robot's path goes on
//! along its shortest way, and conflicts there are repaired when the window reaches them.
//!
//! - **The first plan** (t = 0) is made together: prioritized planning by SIPP, LaCAM's search
//!   over joint configurations where that leaves robots out, then `refine_rounds` rounds of
//!   large-neighbourhood refinement (`crate::mapf`).
//! - **Repaired, not rebuilt.** At each step only the robots concerned are planned again by
//!   SIPP around the others' reservations: those whose path within the window crosses a new
//!   obstacle, those in a conflict the window's end has come to, those with a new task, and
//!   those whose path another layer changed (a wait or a move of the motion's PIBT, a detour
//!   of the collision avoidance). A robot that finds no path is planned again first, with
//!   the robots in its way taken out and planned after it; if that fails too it is left out
//!   of the plan for the step (it follows its shortest way, and PIBT moves it). Where the
//!   window is short beside the map and the robot's distance field out of date, a repair
//!   rejoins the robot's old path past the window instead (`mapf/rejoin.rs`): a small
//!   ball of the map searched, not the whole map; a robot in a conflict only where the
//!   window's end has come keeps its path until shortly before it.
//! - **Refined in the time that is left**: each step, refinement rounds within a work budget
//!   (`refine_work`, SIPP states: the same on every machine) or, with `refine_ms`, a time
//!   budget on the clock (not reproducible).
//! - **Complete where a plan exists**: a robot off its target that has come no closer to it
//!   (Manhattan distance) nor to its arrival (its remaining plan shorter than ever) for
//!   [`STALL_STEPS`] steps, outside a whole plan free of conflicts (a livelock or a jam), or
//!   a crowd in which for as long no robot came closer to its target than ever and no more
//!   robots stood on their targets at once (robots taking turns at their targets), makes the
//!   layer run LaCAM's
//!   search over the joint configurations of the whole crowd on the current map, with PIBT as
//!   its successor generator; its plan replaces every path. On a map that does not change the
//!   search is complete: given its budget it finds a plan whenever one exists, and after a
//!   search without one the next waits twice as long and gets twice the budget (up to
//!   [`MAX_SEARCH_DOUBLINGS`] times the first, `4,000,000 / n` low-level nodes).
//! - The executed motion is PIBT's ([`crate::motion::pibt`]) with each robot's planned next
//!   cell first, so a conflict-free plan is executed exactly and any conflict left (a robot
//!   out of the plan) never becomes a collision.

pub use super::plan_window::{default_window_table, PlanWindow, PlanWindowError, WHOLE};
use std::time::{Duration, Instant};

use rand_chacha::ChaCha8Rng;

use crate::environment::MapChange;
use crate::map::{Cell, Grid};
use crate::mapf::planner::{Planner, START_HOLD};
use crate::mapf::refine::{Budget, Refiner};
use crate::path::Path;

/// Steps without progress (a robot off its target whose remaining plan came no closer to its
/// arrival) after which the layer searches the whole crowd by LaCAM.
pub const STALL_STEPS: u32 = 32;

/// Robots replanned in one round of refinement.
pub const NEIGHBOURHOOD: usize = 8;

/// The largest multiple of its first budget that a search of stalled robots may have: each
/// search that finds no plan doubles the next one's budget, up to this.
pub const MAX_SEARCH_DOUBLINGS: usize = 16;

/// The SIPP states the first plan's prioritized planning may expand (about 10 s): past it
/// (or where a tenth of its first pass says it would get past it), prioritized planning gives
/// way to another first solution (a crowd of thousands in a warehouse). The refinement of such
/// a first plan may expand as many.
pub const FIRST_PLAN_WORK: u64 = 20_000_000;

/// The SIPP states the refinement of a first plan by prioritized planning may expand (at most
/// `refine_rounds` rounds; 10–25 s on the crowds of 500–600 robots that use it all).
pub const FIRST_REFINE_WORK: u64 = 50_000_000;

/// The crowd up to which a rehearsed first plan's refinement gets all of [`FIRST_PLAN_WORK`]
/// (a larger one gets `FIRST_PLAN_WORK × (REHEARSED_CROWD / n)²`): on 10,000 warehouse robots
/// a round took about 5 s and lowered the sum of costs by about 0.01 %, which the refinement
/// at each step outdoes within the first steps; a round's states grow with the crowd, and so
/// does each state's cost (longer visit lists), hence the square.
pub const REHEARSED_CROWD: u64 = 4_000;

/// Doublings of the wait of a robot out of the plan before it tries again (at most 2^4 = 16
/// steps).
pub const RETRY_CAP: u32 = 5;

/// The distance table's budget (bytes) of the joint layer.
pub const FIELD_BUDGET: usize = 768 << 20;

/// What the layer does with its work, for the run's metrics.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct JointStats {
    /// Robots planned again at a step (repairs).
    pub repairs: u64,
    /// Repairs that rejoined the robot's old path past the window (`mapf/rejoin.rs`).
    pub rejoined: u64,
    /// Repairs that found no path (the robot left out for the step).
    pub left_out: u64,
    /// Refinement rounds kept (they lowered the cost).
    pub improved_rounds: u64,
    /// LaCAM searches of the whole crowd, and those that found a plan.
    pub searches: u64,
    /// The searches that found a plan.
    pub plans: u64,
}

/// What one step's planning may do (from the run's config and ω̂).
#[derive(Debug, Clone, Copy)]
pub(crate) struct JointStep {
    /// The plan's window W: steps, `None` for the whole plan.
    pub window: Option<u32>,
    /// The refinement's budget: SIPP states expanded, or milliseconds (not reproducible).
    pub refine: crate::config::Refinement,
    /// The steps a moving obstacle is expected to stay on a cell ([`obstacle_stay`]).
    pub obstacle_stay: u32,
}

/// The longest expected stay of a moving obstacle on a cell, in steps.
pub(crate) const MAX_STAY: u32 = 1000;

/// The steps a moving obstacle is expected to stay on a cell at ω̂ (% of the dynamic
/// obstacles changing each step): each changes with probability ω̂ / 100 a step, so it
/// stays 100 / ω̂ steps (at most [`MAX_STAY`]).
pub(crate) fn obstacle_stay(omega_hat: f64) -> u32 {
    if omega_hat > 0.0 {
        (100.0 / omega_hat).round().min(f64::from(MAX_STAY)) as u32
    } else {
        MAX_STAY
    }
}

/// The layer: the plan, its refinement and the stall watch.
#[derive(Debug, Clone)]
pub(crate) struct JointLayer {
    planner: Planner,
    refiner: Refiner,
    rng: ChaCha8Rng,
    /// The last time up to which the plan was checked free of conflicts (`u32::MAX`: all).
    covered: u32,
    /// Per robot: to be planned again at the next step.
    pending: Vec<bool>,
    /// Per robot: out of the plan now (no path found).
    out: Vec<bool>,
    /// Per robot out of the plan: its failures in a row, and when it tries again (after
    /// 2^(f − 1) steps, at most [`RETRY_CAP`] doublings).
    failures: Vec<(u32, u32)>,
    /// Per robot: its progress, the stall watch's.
    progress: Vec<Progress>,
    /// The crowd's progress, the stall watch's: the most robots on their targets at once so
    /// far, and the last step that raised it or brought any robot closer to its target than
    /// ever.
    crowd: (usize, u32),
    /// No LaCAM search before this time; the wait, and the next search's budget as a
    /// multiple of the first's.
    search_after: u32,
    wait: u32,
    budget: usize,
    /// Whether the map changed since the last step's planning (every field out of date).
    map_moved: bool,
    /// Distances on the map of the cells ever seen free, waiting for a moving obstacle
    /// weighed against the detour (`wait_for_obstacles`; set before the first change).
    pub wait_for_obstacles: bool,
    /// Per robot: the time of the conflict that the window's end found it in, where its
    /// path stays in the table until its repair (`u32::MAX`: none; scratch).
    late: Vec<u32>,
    /// Per robot: its path before this step's repair (scratch).
    old: Vec<Option<Path>>,
    /// The ball of a repair that rejoins an old path (scratch).
    local: crate::mapf::rejoin::LocalField,
    /// What the layer did.
    pub stats: JointStats,
}

impl JointLayer {
    /// The layer over a map of `cells` cells, for robots on `starts` bound for `targets`,
    /// none planned yet.
    pub fn new(
        cells: usize,
        starts: &[Cell],
        targets: &[Cell],
        max_duration: u32,
        rng: ChaCha8Rng,
    ) -> Self {
        let n = starts.len();
        Self {
            planner: Planner::new(
                cells,
                starts.to_vec(),
                targets.to_vec(),
                0,
                max_duration,
                FIELD_BUDGET,
            ),
            refiner: Refiner::new(NEIGHBOURHOOD),
            rng,
            covered: 0,
            pending: vec![true; n],
            out: vec![false; n],
            failures: vec![(0, 0); n],
            progress: vec![Progress::default(); n],
            crowd: (0, 0),
            search_after: STALL_STEPS,
            wait: STALL_STEPS,
            budget: 1,
            map_moved: false,
            wait_for_obstacles: false,
            old: Vec::new(),
            late: Vec::new(),
            local: Default::default(),
            stats: JointStats::default(),
        }
    }

    /// The first plan on `grid` at t = 0 (within the window of ω̂ = 0), before its refinement:
    /// prioritized planning within `work` SIPP states ([`FIRST_PLAN_WORK`]), LaCAM's search of the whole crowd
    /// where that leaves robots out and every field fits the distance table. Returns the
    /// passes of prioritized planning, whether LaCAM's plan replaced them, and whether
    /// prioritized planning ran out of work (the crowd is too large for it: the first plan is
    /// then to come from another first solution, [`JointLayer::seed`]).
    pub fn first_plan(&mut self, grid: &Grid, window: Option<u32>, work: u64) -> (u32, bool, bool) {
        let p = &mut self.planner;
        p.until = window.unwrap_or(u32::MAX);
        let n = p.robots();
        let (passes, finished) = p.prioritized_within(grid, work);
        if !finished {
            // The fields of a prioritized planning given up on: their memory is the first
            // solution's that comes instead.
            p.fields = crate::mapf::distances::DistanceTable::with_budget(FIELD_BUDGET);
        }
        let fits = n.saturating_mul(grid.len()).saturating_mul(2) <= FIELD_BUDGET;
        // LaCAM's completion gets four times the work of the layer lacam's search (nodes ×
        // robots), so that its nodes stay within some hundred MB.
        let nodes =
            (4 * crate::motion::lacam::WORK / n.max(1)).max(crate::motion::lacam::MIN_NODES);
        let by_lacam = finished && p.complete_by_lacam_within(grid, fits, nodes);
        (passes, by_lacam, !finished)
    }

    /// A first solution from elsewhere (a rehearsal of the run): per robot, its path from
    /// time 0 to its arrival, or `None`. A path that is not a legal path from the robot's
    /// start to its target, or meets one taken before, is left out (the robot plans online).
    pub fn seed(&mut self, grid: &Grid, paths: crate::joint_plan::JointPaths) {
        let p = &mut self.planner;
        for k in 0..p.robots() {
            p.unplan(k);
        }
        for (k, cells) in paths.into_iter().enumerate() {
            let (from, to) = (p.from[k], p.targets[k]);
            let fits = |c: &Vec<Cell>| {
                c.first() == Some(&from)
                    && c.last() == Some(&to)
                    && c.iter().all(|&x| grid.is_passable(x))
                    && c.windows(2)
                        .all(|w| w[0] == w[1] || grid.is_unit_move(w[0], w[1]))
            };
            if let Some(path) = cells.filter(fits).map(|c| Path::new(0, c)) {
                if !p.meets(&path) {
                    p.index.set_path(k as u32, path);
                }
            }
        }
    }

    /// Refine the first plan for `rounds` rounds within [`FIRST_PLAN_WORK`], and not past
    /// `until` where one is given (a caller's time limit: the outcome then depends on the
    /// machine's speed), and complete `report` (robots planned, costs, rounds kept).
    pub fn refine_first(
        &mut self,
        grid: &Grid,
        rounds: u32,
        until: Option<Instant>,
        report: &mut crate::joint_plan::JointPlanReport,
    ) {
        let p = &mut self.planner;
        let n = p.robots();
        report.initial_cost = p.total_cost();
        // A crowd too large for prioritized planning makes rounds expensive too, and its
        // states dearer the larger it is (longer visit lists): beyond REHEARSED_CROWD robots
        // the budget shrinks as (REHEARSED_CROWD / n)².
        let work = if report.rehearsed {
            let (few, n) = (REHEARSED_CROWD.min(n as u64), (n as u64).max(1));
            FIRST_PLAN_WORK * few / n * few / n
        } else {
            FIRST_REFINE_WORK
        };
        let budget = Budget {
            rounds,
            work,
            fields: false,
            until,
        };
        report.improved_rounds = self.refiner.refine(p, grid, &mut self.rng, budget);
        report.rounds = self.refiner.rounds_run;
        report.final_cost = p.total_cost();
        report.planned = (0..n).filter(|&k| p.is_planned(k)).count() as u32;
        self.covered = p.until;
        for k in 0..n {
            self.pending[k] = !p.is_planned(k);
        }
    }

    /// The map became `grid` by the dynamic environment's `change`, and `revealed` are walls
    /// found on cells thought free ([`Planner::obstacles_changed`], the seen map kept with
    /// `wait_for_obstacles`).
    pub fn obstacles_changed(&mut self, grid: &Grid, change: &MapChange, revealed: &[Cell]) {
        self.planner
            .obstacles_changed(grid, change, revealed, self.wait_for_obstacles);
        self.map_moved = true;
    }

    /// Robot `k` must be planned again at the next step (its path changed elsewhere, or it
    /// has a new target).
    pub fn touch(&mut self, k: usize) {
        self.pending[k] = true;
    }

    /// Robot `k`'s path became `path` elsewhere (a detour of the collision avoidance past
    /// the window): where `k` is in the plan, the path joins it as it is.
    pub fn adopt(&mut self, k: usize, path: &Path) {
        if self.planner.is_planned(k) {
            self.planner.index.set_path(k as u32, path.clone());
        }
    }

    /// Robot `k`'s new target (a lifelong task).
    pub fn set_target(&mut self, k: usize, target: Cell) {
        self.planner.set_target(k, target);
        self.pending[k] = true;
        self.progress[k] = Progress::default();
    }

    /// Robot `k`'s path: its planned one, or its shortest way from `at` at `now` where it is
    /// out of the plan (only its cell where its target is out of reach).
    pub fn path_of(&mut self, grid: &Grid, k: usize, now: u32, at: Cell) -> Path {
        if self.planner.is_planned(k) {
            self.planner.index.path(k as u32).clone()
        } else {
            Path::new(now, self.planner.shortest_way(grid, k, at))
        }
    }

    /// Robot `k`'s shortest distance to its target from where it stood at the last planning
    /// (`u32::MAX`: out of reach).
    pub fn distance(&mut self, grid: &Grid, k: usize) -> u32 {
        let start = self.planner.start;
        self.planner.shortest(grid, k).saturating_sub(start)
    }

    /// Whether robot `k`'s target is out of reach from where it stood at the last planning.
    /// A robot planned to its target is not: its path there may cross a cell that became an
    /// obstacle past the window, found when the window reaches it.
    pub fn cut_off(&mut self, grid: &Grid, k: usize) -> bool {
        let p = &self.planner;
        if p.is_planned(k) && p.index.path(k as u32).last() == p.targets[k] {
            return false;
        }
        self.planner.shortest(grid, k) == u32::MAX
    }

    /// Whether robot `k`, on `at`, is stalled now: off its target, no closer to it nor to its
    /// arrival for [`STALL_STEPS`] steps.
    pub fn is_stalled(&self, now: u32, k: usize, at: Cell) -> bool {
        at != self.planner.targets[k] && now >= self.progress[k].since + STALL_STEPS
    }

    /// Bring the plan up to date at time `now` on `grid` (the map after this step's change,
    /// with `added` its new obstacles), the robots on `positions`, within `settings` (the
    /// window at this step's ω̂ and the refinement's budget). Writes into `changed` the robots
    /// whose paths may have changed (sorted).
    pub fn plan(
        &mut self,
        grid: &Grid,
        now: u32,
        positions: &[Cell],
        added: &[Cell],
        settings: &JointStep,
        changed: &mut Vec<u32>,
    ) {
        changed.clear();
        let n = positions.len();
        let p = &mut self.planner;
        p.index.forget_before(now);
        p.restart(now, positions);
        let end = settings.window.map_or(u32::MAX, |w| now.saturating_add(w));
        p.until = end;
        p.obstacle_stay = settings.obstacle_stay;
        // A repair rejoins the old path where the ball it searches is small beside the map
        // (there an exact field would cost a search of the whole map, and the refinement's
        // rounds are few). There the table holds no visits past the window, which are in no
        // search's way (a repair takes out and puts in a window's stretch, not a whole
        // path); elsewhere it holds them for the refinement's choice of robots.
        let rejoins = settings
            .window
            .is_some_and(|w| crate::mapf::rejoin::pays(grid, w));
        p.index.set_horizon(if rejoins {
            end.saturating_add(1)
        } else {
            u32::MAX
        });
        // Paths that a new obstacle blocks within the window.
        let mut crossing = Vec::new();
        p.index.robots_crossing(added, now, &mut crossing);
        for &k in &crossing {
            let path = p.index.path(k);
            let blocked = added.iter().any(|&c| {
                (now + 1..=path.end().min(end)).any(|t| path.at(t) == c)
                    || (path.last() == c && path.end() <= end)
            });
            if blocked {
                self.pending[k as usize] = true;
            }
        }
        // The window's end has come further: conflicts (and obstacles) on the times newly
        // covered. A robot found so, on its path now, keeps its path in the table while the
        // others are planned (where repairs rejoin): its repair then searches only the end
        // of the window.
        let mut late = std::mem::take(&mut self.late);
        late.clear();
        late.resize(n, u32::MAX);
        if end > self.covered {
            let last = (0..n as u32)
                .filter(|&k| p.index.is_present(k))
                .map(|k| p.index.path(k).end())
                .max()
                .unwrap_or(now);
            let from = self.covered.max(now) + 1;
            for t in from..=end.min(last + 1) {
                for k in 0..n as u32 {
                    if !p.index.is_present(k) || self.pending[k as usize] {
                        continue;
                    }
                    let path = p.index.path(k);
                    let (a, b) = (path.at(t - 1), path.at(t));
                    let clash = grid.is_blocked(b)
                        || p.index
                            .occupants(b, t)
                            .any(|o| o != k && !self.pending[o as usize])
                        || (a != b
                            && p.index
                                .occupants(b, t - 1)
                                .any(|o| o != k && p.index.path(o).at(t) == a));
                    if clash {
                        self.pending[k as usize] = true;
                        if rejoins && path.at(now) == positions[k as usize] {
                            late[k as usize] = t;
                        }
                    }
                }
            }
        }
        self.covered = end;
        // Plan the robots concerned again: those out of the plan first, then by decreasing
        // shortest distance (ties by robot number).
        let mut order: Vec<usize> = (0..n)
            .filter(|&k| self.pending[k] && !(self.out[k] && now < self.failures[k].1))
            .collect();
        let mut old = std::mem::take(&mut self.old);
        old.resize(n, None);
        for &k in order.iter().filter(|&&k| late[k] == u32::MAX) {
            old[k] = p.unplan(k);
            p.index.hold(k as u32, positions[k], now, now + START_HOLD);
        }
        // Robots in the plan first, the farthest first (a key per robot repaired, not per
        // robot of the crowd; the sort is stable, so ties stay in robot order).
        let mut keyed: Vec<((bool, u32), usize)> = order
            .iter()
            .map(|&k| {
                // Where repairs rejoin, the distance as last known (no field remade for it).
                let d = if rejoins {
                    p.shortest_estimate(grid, k)
                } else {
                    p.shortest(grid, k)
                };
                ((!self.out[k], u32::MAX - d), k)
            })
            .collect();
        keyed.sort_by_key(|&(key, _)| key);
        order.clear();
        order.extend(keyed.iter().map(|&(_, k)| k));
        let max_expansions = Planner::default_expansions(grid);
        let mut failed = Vec::new();
        for &k in &order {
            if late[k] == u32::MAX {
                p.index
                    .release(k as u32, positions[k], now, now + START_HOLD);
            } else {
                old[k] = p.unplan(k);
            }
            self.stats.repairs += 1;
            let stale = p.fields.kept_complete(k, p.targets[k]).is_none();
            if let Some(path) = old[k]
                .take()
                .filter(|_| rejoins && (stale || late[k] != u32::MAX))
            {
                let kept = late[k].saturating_sub(crate::mapf::rejoin::BACK);
                if (late[k] != u32::MAX && p.rejoin_from(grid, k, &path, kept, &mut self.local))
                    || p.rejoin(grid, k, &path, &mut self.local)
                {
                    self.stats.rejoined += 1;
                    continue;
                }
            }
            if p.shortest(grid, k) == u32::MAX || !p.plan_one(grid, k, u32::MAX, max_expansions) {
                p.index.hold(k as u32, positions[k], now, now + START_HOLD);
                failed.push(k);
            }
        }
        self.old = old;
        self.late = late;
        for &k in &failed {
            if self.planner.shortest(grid, k) != u32::MAX
                && self.plan_around(grid, k, positions, changed)
            {
                continue;
            }
            self.stats.left_out += 1;
        }
        let p = &mut self.planner;
        for &k in &order {
            let planned = p.is_planned(k);
            self.out[k] = !planned;
            let (f, _) = self.failures[k];
            self.failures[k] = if planned {
                (0, 0)
            } else {
                let f = (f + 1).min(RETRY_CAP);
                (f, now + (1 << (f - 1)))
            };
            changed.push(k as u32);
        }
        for k in 0..n {
            self.pending[k] = self.out[k];
        }
        // Refinement in the time that is left.
        let (work, time) = match settings.refine {
            crate::config::Refinement::Work(w) => (w, None),
            crate::config::Refinement::Time(ms) => {
                (u64::MAX, Some(Duration::from_secs_f64(ms / 1000.0)))
            }
        };
        let budget = Budget {
            rounds: u32::MAX,
            work,
            fields: true,
            until: time.map(|d| Instant::now() + d),
        };
        // Where the map changed, a round may remake the fields of its whole group: one that
        // could cost more than the whole budget is not started.
        let round = (NEIGHBOURHOOD * grid.len()) as u64 / crate::mapf::planner::CELLS_PER_STATE;
        let affordable = !std::mem::take(&mut self.map_moved) || round <= budget.work;
        if affordable && budget.work > 0 && time != Some(Duration::ZERO) {
            self.refiner.candidates = 64;
            let kept = self.refiner.refine(p, grid, &mut self.rng, budget);
            self.stats.improved_rounds += u64::from(kept);
            // A path the refinement lengthened (for the crowd's sake) is its new measure.
            for &k in &self.refiner.accepted {
                let end = p.index.path(k).end();
                self.progress[k as usize].remaining = end.saturating_sub(now);
            }
        }
        changed.extend_from_slice(&p.touched);
        // Robots out of the plan keep their cells only for the first step, and follow their
        // shortest way from where they are.
        for (k, &at) in positions.iter().enumerate() {
            if self.out[k] {
                p.index.release(k as u32, at, now, now + START_HOLD);
                changed.push(k as u32);
            }
        }
        // The stall watch: a robot's new closest approach to its target (Manhattan distance)
        // is progress, so is a remaining plan shorter than ever (steps to its arrival), and so
        // is a path of the whole plan, which is free of conflicts to its end (on a map that
        // does not change it arrives as planned).
        let mut home = 0;
        for (k, &at) in positions.iter().enumerate() {
            let d = grid.manhattan(at, p.targets[k]);
            home += usize::from(d == 0);
            if d < self.progress[k].manhattan {
                self.crowd.1 = now;
            }
            let planned = p.is_planned(k);
            let left = if planned {
                p.index.path(k as u32).end().saturating_sub(now)
            } else {
                u32::MAX
            };
            let sure = p.until == u32::MAX && planned;
            // A robot whose plan waits on its cell for a moving obstacle to leave the next
            // cell of its way waits on the map, not on the crowd.
            let waits = planned
                && p.obstacles_moved()
                && p.index
                    .path(k as u32)
                    .remaining(now)
                    .iter()
                    .find(|&&c| c != at)
                    .is_some_and(|&c| grid.is_blocked(c));
            let g = &mut self.progress[k];
            if sure || waits || d < g.manhattan || left < g.remaining {
                *g = Progress {
                    manhattan: g.manhattan.min(d),
                    remaining: g.remaining.min(left),
                    since: now,
                };
            }
        }
        if home > self.crowd.0 {
            self.crowd = (home, now);
        }
        self.search_stalled(grid, now, positions, settings.window.is_none(), changed);
        changed.sort_unstable();
        changed.dedup();
    }

    /// Robot `k`, which found no path: the robots in its way (on its shortest way around the
    /// times it would be there, or staying there) taken out, it planned first and they after
    /// it. Keeps the new paths where all are found, else puts the old ones back. Whether `k`
    /// has a path now.
    fn plan_around(
        &mut self,
        grid: &Grid,
        k: usize,
        positions: &[Cell],
        changed: &mut Vec<u32>,
    ) -> bool {
        let p = &mut self.planner;
        let now = p.start;
        let way = p.shortest_way(grid, k, positions[k]);
        let mut group: Vec<usize> = Vec::new();
        for (i, &c) in way.iter().enumerate().skip(1) {
            let t = now + i as u32;
            for o in p.index.occupants(c, t).chain(p.index.occupants(c, t + 1)) {
                let o = o as usize;
                // Only robots with a path (a hold is a robot left out, as `k` is).
                if o != k
                    && p.is_planned(o)
                    && !group.contains(&o)
                    && group.len() + 1 < NEIGHBOURHOOD
                {
                    group.push(o);
                }
            }
        }
        group.sort_by_key(|&o| std::cmp::Reverse(p.cost(o)));
        let old: Vec<(usize, Path)> = group
            .iter()
            .map(|&o| (o, p.unplan(o).expect("in the table")))
            .collect();
        for &o in &group {
            p.index.hold(o as u32, positions[o], now, now + START_HOLD);
        }
        p.index
            .release(k as u32, positions[k], now, now + START_HOLD);
        let max_expansions = Planner::default_expansions(grid);
        let mut ok = p.plan_one(grid, k, u32::MAX, max_expansions);
        for &o in &group {
            p.index
                .release(o as u32, positions[o], now, now + START_HOLD);
            ok = ok && p.plan_one(grid, o, u32::MAX, max_expansions);
            if !ok {
                p.index.hold(o as u32, positions[o], now, now + START_HOLD);
            }
        }
        if ok {
            changed.extend(group.iter().map(|&o| o as u32));
            return true;
        }
        for &o in &group {
            if p.unplan(o).is_none() {
                p.index
                    .release(o as u32, positions[o], now, now + START_HOLD);
            }
        }
        p.unplan(k);
        p.index.hold(k as u32, positions[k], now, now + START_HOLD);
        for (o, path) in old {
            p.index.set_path(o as u32, path);
        }
        false
    }

    /// Where robots have stalled, LaCAM's search over the whole crowd's joint configurations
    /// on `grid`; its plan, each robot's path cut at its last arrival, replaces every path.
    /// A search without a plan doubles the next one's budget only where the plan is whole
    /// (`whole`: a map that does not change, where a larger budget is what completeness
    /// needs); where the map changes, the map the search ran on is gone by the next one.
    fn search_stalled(
        &mut self,
        grid: &Grid,
        now: u32,
        positions: &[Cell],
        whole: bool,
        changed: &mut Vec<u32>,
    ) {
        let n = positions.len();
        if now < self.search_after {
            return;
        }
        let p = &mut self.planner;
        // A robot stalled, or the crowd: none closer to its target than ever and no more of
        // them home at once for STALL_STEPS steps, some not home (robots that take turns at
        // a target, each pushing the other off it, each with a plan home every step).
        let crowd = now >= self.crowd.1 + STALL_STEPS;
        let stalled = (0..n).any(|k| {
            positions[k] != p.targets[k]
                && (crowd || now >= self.progress[k].since + STALL_STEPS)
                && p.shortest(grid, k) != u32::MAX
        });
        if !stalled {
            return;
        }
        self.stats.searches += 1;
        // Low-level nodes: the layer lacam's work a search, times the doublings so far.
        let nodes = (crate::motion::lacam::WORK / n.max(1)).max(crate::motion::lacam::MIN_NODES);
        let found = p.lacam(grid, positions, nodes.saturating_mul(self.budget));
        let Some(configs) = found else {
            self.wait = self.wait.saturating_mul(2);
            if whole {
                self.budget = (self.budget * 2).min(MAX_SEARCH_DOUBLINGS);
            }
            self.search_after = now + self.wait;
            return;
        };
        self.stats.plans += 1;
        for k in 0..n {
            p.unplan(k);
        }
        for k in 0..n {
            let mut cells: Vec<Cell> = configs.iter().map(|q| q[k]).collect();
            while cells.len() > 1 && cells[cells.len() - 2] == cells[cells.len() - 1] {
                cells.pop();
            }
            p.index.set_path(k as u32, Path::new(now, cells));
            self.out[k] = false;
            self.pending[k] = false;
            self.progress[k] = Progress {
                since: now,
                ..Progress::default()
            };
            changed.push(k as u32);
        }
        self.covered = u32::MAX;
        self.wait = STALL_STEPS;
        self.search_after = now + configs.len() as u32;
        self.crowd.1 = now;
    }
}

/// A robot's progress towards its target, as the stall watch sees it.
#[derive(Debug, Clone, Copy)]
struct Progress {
    /// Its closest approach to its target so far (Manhattan distance).
    manhattan: u32,
    /// Its shortest remaining plan so far (steps to its arrival), or since the refinement
    /// lengthened it.
    remaining: u32,
    /// The last step either came closer.
    since: u32,
}

impl Default for Progress {
    fn default() -> Self {
        Self {
            manhattan: u32::MAX,
            remaining: u32::MAX,
            since: 0,
        }
    }
}
