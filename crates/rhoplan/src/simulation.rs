//! The simulator: one step of the model, and a run of many.
//!
//! [`Simulation::step`] is the whole model in the order `docs/model.md` gives; data flows one way:
//! 1. environment change ([`crate::environment`]);
//! 2. environment analysis: the difference and ω̂ ([`crate::analysis`]); with limited
//!    visibility, each robot's observation, its group's sharing and its own ω̂
//!    ([`crate::belief`]);
//! 3. replanning of the robots whose remaining path is blocked ([`crate::planning`]);
//! 4. collision search ([`crate::collision_search`]) and avoidance
//!    ([`crate::avoidance`]) limited by the range ρ ([`crate::range`]);
//! 5. the real map refuses moves into obstacles (surprises), then the motion-control safety
//!    check ([`crate::motion`]);
//! 6. the moves, arrivals and the step's metrics ([`crate::metrics`], [`crate::trace`]).

use std::collections::{BTreeMap, BTreeSet};
use std::ops::Bound;
use std::time::Instant;

use rand_chacha::ChaCha8Rng;

use crate::analysis::EnvironmentAnalysis;
use crate::avoidance::{AvoidanceSettings, CollisionAvoidance, Method};
use crate::belief::{Knowledge, KnowledgeSettings};
use crate::collision_search::{Collision, CollisionKind, CollisionSearch, SpaceTimeIndex};
use crate::config::Config;
use crate::environment::DynamicEnvironment;
use crate::map::{Cell, Grid};
use crate::metrics::{RunMetrics, StepMetrics, Timings, RANKS};
use crate::motion::{executed_collisions, MotionControl};
use crate::path::Path;
use crate::planning::TrajectoryPlanner;
use crate::range::{horizon, latest_horizon, Range, RangeRule, Slots};
use crate::repair::{LocalRepair, RepairBudget, Replanning};
use crate::scenario::{rng, Scenario, ScenarioError, Stream};
use crate::trace::{Trace, TraceCollision, TraceInfo, TraceRobot, TraceStep, Xy};

/// The result of a whole run.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// The totals.
    pub metrics: RunMetrics,
    /// One entry per step.
    pub per_step: Vec<StepMetrics>,
    /// Time spent (not deterministic).
    pub timings: Timings,
    /// The trace, if it was recorded.
    pub trace: Option<Trace>,
}

/// A simulation of a robot group on a dynamic map.
#[derive(Debug, Clone)]
pub struct Simulation {
    config: Config,
    grid: Grid,
    environment: DynamicEnvironment,
    analysis: EnvironmentAnalysis,
    search: CollisionSearch,
    avoidance: CollisionAvoidance,
    motion: MotionControl,
    /// What each robot knows, with limited visibility (`None`: global knowledge).
    knowledge: Option<Knowledge>,
    dynamics: ChaCha8Rng,
    targets: Vec<Cell>,
    positions: Vec<Cell>,
    /// The resolutions each robot holds (its kept resolutions, the slots of its range).
    slots: Slots,
    no_path: Vec<bool>,
    dirty: Vec<bool>,
    arrived_at: Vec<Option<u32>>,
    /// Targets marked, plus robots' cells during the environment change.
    forbidden: Vec<bool>,
    now: u32,
    previous_found: Vec<Collision>,
    /// Stage 1: predictions awaiting their time, by time: (collision, rank).
    pending: BTreeMap<u32, Vec<(Collision, usize)>>,
    /// Stage 1: the predicted collisions seen so far whose time lies ahead; a prediction is
    /// one trial, counted at its first sighting only.
    sighted: BTreeSet<Collision>,
    totals: RunMetrics,
    per_step: Vec<StepMetrics>,
    timings: Timings,
    trace: Option<Trace>,
    // Scratch buffers of the step.
    next: Vec<Cell>,
    found: Vec<Collision>,
    failed: Vec<Collision>,
    ranks: Vec<usize>,
    /// Robots to replan: (robot, its cell, the latest arrival a repair may give, if any).
    todo: Vec<(u32, Cell, Option<u32>)>,
    /// Per robot: its arrival time on its last fully planned path; a repair may arrive at most
    /// `repair_slack` steps later, or a full search replaces it (repairs cannot pile up).
    planned_end: Vec<u32>,
    dirty_list: Vec<u32>,
    /// The robots replanned at this step because their path was blocked.
    replanned: Vec<u32>,
    workers: Replanners,
    /// Each robot's range at this step.
    ranges: Vec<Range>,
    /// Per robot: the avoidance function does not try its full space-time replan before this
    /// time (set when one found no path; see [`Simulation::avoid`]).
    replan_after: Vec<u32>,
    /// Per robot: its full replans that found no path in a row.
    replan_failures: Vec<u32>,
}

/// A robot whose full replan found no path f times in a row tries again only after
/// 2^(f − 1) steps, f at most this.
const REPLAN_BACKOFF_CAP: u32 = 5;

/// Debug builds check the avoidance loop's resumed scan against a whole scan of the known
/// collisions up to this many of them.
const CHECKED_SCAN: usize = 4096;

/// Below this many robots to replan, a step replans on one thread.
const PARALLEL_REPLANS: usize = 32;

/// The replanning searches of a step, one set of buffers per worker thread.
#[derive(Debug, Clone)]
struct Replanners {
    kind: crate::planning::PlannerKind,
    workers: Vec<(TrajectoryPlanner, LocalRepair)>,
}

impl Replanners {
    fn new(kind: crate::planning::PlannerKind) -> Self {
        Self {
            kind,
            workers: Vec::new(),
        }
    }

    /// A new path for each robot of `todo`, in its order, on the map `maps` gives for it (the
    /// true map, or the robot's belief). Each one depends only on that map, the robot's old
    /// path and its target, so splitting the work over threads changes nothing in the result.
    fn replan<'g>(
        &mut self,
        maps: impl Fn(u32) -> &'g Grid + Sync,
        index: Option<&crate::collision_search::SpaceTimeIndex>,
        targets: &[Cell],
        todo: &[(u32, Cell, Option<u32>)],
        now: u32,
        (how, horizon): (Replanning, Option<u32>),
    ) -> Vec<(Option<Vec<Cell>>, bool)> {
        // A repair mends the blocks that made the robot replan: within the horizon, if any.
        let within = horizon.map_or(usize::MAX, |h| h as usize);
        let threads = if todo.len() < PARALLEL_REPLANS {
            1
        } else {
            rayon::current_num_threads().max(1)
        };
        while self.workers.len() < threads {
            self.workers.push((
                TrajectoryPlanner::new(self.kind, maps(0).len()),
                LocalRepair::new(RepairBudget::default()),
            ));
        }
        // (the new cells, whether they are a repair)
        let one = |(planner, repair): &mut (TrajectoryPlanner, LocalRepair),
                   &(k, here, until): &(u32, Cell, Option<u32>)| {
            let grid = maps(k);
            let repaired = match (how, until, index) {
                (Replanning::Repair, Some(until), Some(index)) => repair
                    .repair_within(grid, index.path(k).remaining(now), within)
                    .filter(|cells| now + cells.len() as u32 - 1 <= until),
                _ => None,
            };
            match repaired {
                Some(cells) => (Some(cells), true),
                None => (planner.plan(grid, here, targets[k as usize]), false),
            }
        };
        if threads == 1 {
            let worker = &mut self.workers[0];
            return todo.iter().map(|job| one(worker, job)).collect();
        }
        use rayon::prelude::*;
        let chunk = todo.len().div_ceil(threads);
        let parts: Vec<Vec<_>> = self.workers[..threads]
            .par_iter_mut()
            .zip(todo.par_chunks(chunk))
            .map(|(worker, jobs)| jobs.iter().map(|job| one(worker, job)).collect())
            .collect();
        parts.into_iter().flatten().collect()
    }
}

impl Simulation {
    /// A simulation of `scenario` under `config`, its robots' paths planned at t = 0.
    ///
    /// # Errors
    /// A setting out of range.
    pub fn new(config: &Config, scenario: Scenario) -> Result<Self, ScenarioError> {
        config.validate()?;
        let Scenario {
            grid,
            dynamic,
            starts,
            targets,
        } = scenario;
        let n = starts.len();
        let mut workers = Replanners::new(config.planner);
        let mut no_path = vec![false; n];
        let knowledge = config.limited_knowledge().then(|| {
            Knowledge::new(
                &grid,
                &starts,
                KnowledgeSettings {
                    visibility: config.visibility,
                    communication: config.communication,
                    unseen: config.unseen_cells,
                    estimate_window: config.estimate_window,
                },
            )
        });
        let todo: Vec<_> = (0..n).map(|k| (k as u32, starts[k], None)).collect();
        let maps = |k: u32| knowledge.as_ref().map_or(&grid, |kn| kn.belief(k as usize));
        let paths: Vec<Path> = workers
            .replan(maps, None, &targets, &todo, 0, (Replanning::Full, None))
            .into_iter()
            .enumerate()
            .map(|(k, (cells, _))| match cells {
                Some(cells) => Path::new(0, cells),
                None => {
                    no_path[k] = true;
                    Path::stay(0, starts[k])
                }
            })
            .collect();
        let planned_end = paths.iter().map(Path::end).collect();
        let mut forbidden = vec![false; grid.len()];
        for &g in &targets {
            forbidden[g as usize] = true;
        }
        let arrived_at = starts
            .iter()
            .zip(&targets)
            .map(|(s, g)| (s == g).then_some(0))
            .collect();
        Ok(Self {
            environment: DynamicEnvironment::new(
                &grid,
                dynamic,
                config.change_rate,
                config.change_mode,
            ),
            analysis: EnvironmentAnalysis::new(config.estimate_window),
            search: if config.bounded_search {
                CollisionSearch::new(grid.len(), paths).bounded()
            } else {
                CollisionSearch::new(grid.len(), paths)
            },
            avoidance: CollisionAvoidance::new(AvoidanceSettings {
                radius: config.area_radius,
                max_radius: config.max_area_radius,
                yield_rule: config.yield_rule,
            }),
            motion: MotionControl::new(grid.len()),
            knowledge,
            dynamics: rng(config.seed, Stream::Dynamics),
            slots: Slots::new(n),
            no_path,
            planned_end,
            dirty: vec![true; n],
            arrived_at,
            forbidden,
            now: 0,
            previous_found: Vec::new(),
            pending: BTreeMap::new(),
            sighted: BTreeSet::new(),
            totals: RunMetrics {
                robots: n as u32,
                ..RunMetrics::default()
            },
            per_step: Vec::new(),
            timings: Timings::default(),
            trace: None,
            next: vec![0; n],
            found: Vec::new(),
            failed: Vec::new(),
            ranks: vec![0; n],
            todo: Vec::new(),
            dirty_list: Vec::new(),
            replanned: Vec::new(),
            workers,
            ranges: vec![Range::Unlimited; n],
            replan_after: vec![0; n],
            replan_failures: vec![0; n],
            positions: starts,
            targets,
            grid,
            config: config.clone(),
        })
    }

    /// The trace recorded so far, if one is (see [`Simulation::with_trace`]): a long run may
    /// thin out its steps as they come, keeping only what it needs.
    pub fn trace_mut(&mut self) -> Option<&mut Trace> {
        self.trace.as_mut()
    }

    /// Record a trace of the run (see [`crate::trace`]).
    pub fn with_trace(mut self) -> Self {
        let xy = |c: Cell| xy(&self.grid, c);
        let mut trace = Trace::new(self.grid.width(), self.grid.height());
        trace.obstacles = self.grid.obstacles().map(xy).collect();
        trace.robots = self
            .positions
            .iter()
            .zip(&self.targets)
            .map(|(&s, &g)| TraceRobot {
                start: xy(s),
                target: xy(g),
            })
            .collect();
        trace.info = Some(TraceInfo {
            policy: self.config.policy.to_string(),
            change_rate: self.config.change_rate,
            seed: self.config.seed,
            resolution: self.config.resolution,
            visibility: self.config.visibility.cells(),
            communication: self
                .config
                .limited_knowledge()
                .then(|| self.config.communication.cells())
                .flatten(),
        });
        self.trace = Some(trace);
        self
    }

    /// The current time (steps done).
    pub fn time(&self) -> u32 {
        self.now
    }

    /// The map now.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Every robot's cell now.
    pub fn positions(&self) -> &[Cell] {
        &self.positions
    }

    /// Every robot's target.
    pub fn targets(&self) -> &[Cell] {
        &self.targets
    }

    /// Every robot's planned path.
    pub fn paths(&self) -> &[Path] {
        self.search.index().paths()
    }

    /// The collisions known on the current paths.
    pub fn known_collisions(&self) -> impl Iterator<Item = &Collision> {
        self.search.known().iter()
    }

    /// Robot `robot`'s kept resolutions (their times) that lie ahead.
    pub fn kept_resolutions(&self, robot: usize) -> impl Iterator<Item = u32> + '_ {
        let now = self.now;
        self.slots.times(robot as u32).filter(move |&t| t > now)
    }

    /// What each robot knows, with limited visibility (`None`: global knowledge).
    pub fn knowledge(&self) -> Option<&Knowledge> {
        self.knowledge.as_ref()
    }

    /// The totals so far.
    pub fn metrics(&self) -> &RunMetrics {
        &self.totals
    }

    /// Run the configured number of steps and return the outcome.
    pub fn run(mut self) -> RunOutcome {
        let start = Instant::now();
        for _ in 0..self.config.steps {
            self.step();
        }
        self.timings.total_seconds = start.elapsed().as_secs_f64();
        self.finish()
    }

    /// The run's totals as [`Simulation::finish`] would give them if the run ended now: the
    /// counts so far, and the robots on their target, arrival rate, makespan, sum of costs and
    /// the robots not arrived at the current time. For callers that read the totals while they
    /// keep stepping (the Python package's `Simulation.metrics`).
    pub fn summary(&self) -> RunMetrics {
        let steps = self.now;
        let mut m = self.totals.clone();
        m.arrived = self.arrived_at.iter().filter(|a| a.is_some()).count() as u32;
        m.arrival_rate = if m.robots == 0 {
            1.0
        } else {
            f64::from(m.arrived) / f64::from(m.robots)
        };
        m.makespan = if m.arrived == m.robots {
            Some(self.arrived_at.iter().flatten().copied().max().unwrap_or(0))
        } else {
            None
        };
        m.sum_of_costs = self
            .arrived_at
            .iter()
            .map(|a| u64::from(a.unwrap_or(steps)))
            .sum();
        m.not_arrived = (0..self.arrived_at.len() as u32)
            .filter(|&k| self.arrived_at[k as usize].is_none())
            .collect();
        m
    }

    /// End the run: final totals ([`Simulation::summary`]), trace and timings.
    pub fn finish(self) -> RunOutcome {
        RunOutcome {
            metrics: self.summary(),
            per_step: self.per_step,
            timings: self.timings,
            trace: self.trace,
        }
    }

    /// One simulation step t = now + 1.
    pub fn step(&mut self) -> StepMetrics {
        let now = self.now;
        let t = now + 1;
        let n = self.positions.len();
        let mut m = StepMetrics {
            t,
            ..StepMetrics::default()
        };

        // 1. Environment change: never onto a robot or a target.
        for &c in &self.positions {
            self.forbidden[c as usize] = true;
        }
        let change = self
            .environment
            .step(&mut self.grid, &self.forbidden, &mut self.dynamics);
        for &c in &self.positions {
            self.forbidden[c as usize] = false;
        }
        for &g in &self.targets {
            self.forbidden[g as usize] = true;
        }
        m.changed_obstacles = change.added.len() as u32;

        // 2. Environment analysis; with limited visibility each robot observes its
        // surroundings, its group shares, and it estimates ω̂ itself.
        m.omega_hat = self
            .analysis
            .observe(&change, self.environment.dynamic_count());
        if let Some(kn) = &mut self.knowledge {
            kn.observe(
                t,
                &self.grid,
                &self.positions,
                &change.added,
                self.environment.dynamic_count(),
            );
            m.omega_hat = kn.mean_omega_hat();
        }

        // 3. Replanning of blocked paths, and retries of robots without one.
        let planning = Instant::now();
        let mut replanned = std::mem::take(&mut self.replanned);
        replanned.clear();
        let knowledge = self.knowledge.as_ref();
        let grid = &self.grid;
        let maps = |k: u32| knowledge.map_or(grid, |kn| kn.belief(k as usize));
        if knowledge.is_some() || self.config.replan_horizon.is_some() {
            // Beliefs change by observation too, and a horizon counts old obstacles that come
            // near: each path's next steps (all of them, or the horizon's) against its map.
            let steps = self
                .config
                .replan_horizon
                .map_or(usize::MAX, |h| h as usize);
            let index = self.search.index();
            replanned.extend((0..n as u32).filter(|&k| {
                let map = maps(k);
                index.path(k).crosses(now, steps, |c| map.is_blocked(c))
            }));
        } else if !change.added.is_empty() {
            self.search
                .index()
                .robots_crossing(&change.added, now, &mut replanned);
        }
        m.replans = replanned.len() as u32;
        let mut todo = std::mem::take(&mut self.todo);
        todo.clear();
        todo.extend(replanned.iter().map(|&k| {
            let k = k as usize;
            let old = self.search.index().path(k as u32).remaining(now);
            let repairable = !self.no_path[k] && old.last() == Some(&self.targets[k]);
            let until = self.planned_end[k].max(now) + self.config.repair_slack;
            (k as u32, self.positions[k], repairable.then_some(until))
        }));
        for k in 0..n {
            if self.no_path[k] && replanned.binary_search(&(k as u32)).is_err() {
                todo.push((k as u32, self.positions[k], None));
            }
        }
        todo.sort_unstable();
        let paths = self.workers.replan(
            maps,
            Some(self.search.index()),
            &self.targets,
            &todo,
            now,
            (self.config.replanning, self.config.replan_horizon),
        );
        for (&(k, here, _), (cells, repaired)) in todo.iter().zip(paths) {
            let k = k as usize;
            let path = match cells {
                Some(cells) => {
                    self.no_path[k] = false;
                    if !repaired {
                        self.planned_end[k] = now + cells.len() as u32 - 1;
                    }
                    Path::new(now, cells)
                }
                None => {
                    self.no_path[k] = true;
                    m.no_path += 1;
                    Path::stay(now, here)
                }
            };
            self.slots.void(k as u32, self.config.free_partner_slots);
            self.search.set_path(k as u32, path);
            self.dirty[k] = true;
        }
        self.todo = todo;
        self.timings.planning_seconds += planning.elapsed().as_secs_f64();

        // 4. Collision search of the changed paths, then avoidance within the range.
        let c = &self.config;
        for k in 0..n {
            let omega_hat = self
                .knowledge
                .as_ref()
                .map_or(m.omega_hat, |kn| kn.omega_hat(k));
            self.ranges[k] =
                c.policy
                    .range(omega_hat, c.change_rate, &c.range_table, &c.window_table);
        }
        let searching = Instant::now();
        self.search.forget_past(now);
        if self.config.bounded_search {
            // Every range ends by a window's end: the search covers that far (and a step
            // more than now, so a run going on since now is never taken for a new one).
            let until = self.latest_horizon(now).max(now + 2);
            self.search.advance(now, until);
        }
        let mut dirty = std::mem::take(&mut self.dirty_list);
        dirty.clear();
        for k in 0..n {
            if self.dirty[k] {
                dirty.push(k as u32);
                self.dirty[k] = false;
            }
        }
        m.cf += dirty.len() as u32;
        self.search.search_all(&dirty, now);
        self.dirty_list = dirty;
        self.timings.search_seconds += searching.elapsed().as_secs_f64();
        let mut found = std::mem::take(&mut self.found);
        found.clear();
        found.extend(
            self.search
                .known()
                .iter()
                .filter(|c| self.knows(c))
                .copied(),
        );
        m.collisions_found = found.len() as u32;
        m.collisions_repeated = found
            .iter()
            .filter(|c| self.previous_found.binary_search(c).is_ok())
            .count() as u32;
        self.slots.advance(now, &self.ranges);
        if self.config.resolution {
            self.avoid(now, &mut m);
        } else {
            self.predict(now);
        }

        // 5. The real map refuses a move into an obstacle the robot did not know of (a
        // surprise: it waits, learns the cell, and replans at the next step); then motion
        // control, the one-step safety check.
        let mut surprised = Vec::new();
        for k in 0..n {
            self.next[k] = self.search.index().position(k as u32, t);
            if self.grid.is_blocked(self.next[k]) {
                if let Some(kn) = &mut self.knowledge {
                    kn.bump(k, self.next[k], t);
                }
                self.next[k] = self.positions[k];
                let mut path = self.search.index().path(k as u32).clone();
                path.wait_at(now);
                self.search.set_path(k as u32, path);
                self.dirty[k] = true;
                surprised.push(k as u32);
            }
        }
        m.surprises = surprised.len() as u32;
        let held = if self.config.resolution {
            let held = self
                .motion
                .check(&self.grid, &self.positions, &mut self.next);
            for &k in &held {
                let mut path = self.search.index().path(k).clone();
                path.wait_at(now);
                self.search.set_path(k, path);
                self.dirty[k as usize] = true;
            }
            held
        } else {
            Vec::new()
        };
        m.safety_waits = held.len() as u32;

        // 6. The moves.
        m.executed_collisions = executed_collisions(&self.positions, &self.next) as u32;
        if !self.config.resolution {
            self.realize(t);
        }
        for k in 0..n {
            if self.next[k] != self.positions[k] {
                m.moves += 1;
            }
            if self.next[k] == self.targets[k] {
                if self.arrived_at[k].is_none() {
                    self.arrived_at[k] = Some(t);
                    m.arrivals += 1;
                }
            } else {
                self.arrived_at[k] = None;
            }
        }
        m.arrived = self.arrived_at.iter().filter(|a| a.is_some()).count() as u32;
        std::mem::swap(&mut self.positions, &mut self.next);
        self.now = t;

        if self.trace.is_some() {
            self.record(&m, &change, &found, &held, &replanned, &surprised);
        }
        self.replanned = replanned;
        std::mem::swap(&mut self.previous_found, &mut found);
        self.found = found;
        self.totals.add_step(&m);
        self.per_step.push(m.clone());
        m
    }

    /// Resolve, earliest first, every known collision inside some party's range.
    fn avoid(&mut self, now: u32, m: &mut StepMetrics) {
        let n = self.positions.len();
        let budget = self.config.max_calls_per_robot as usize * n.max(1);
        let mut failed = std::mem::take(&mut self.failed);
        failed.clear();
        let started = Instant::now();
        let mut search_time = 0.0;
        // The scan resumes where the last one stopped: every known collision before `from`
        // was failed, unknown or out of range, and stays so. A resolution changes the yielding
        // robot's path from some time a on, so only collisions from min(a, τ) on can be new
        // or come into range (a robot's horizon depends on its collisions and resolutions
        // before it only); a failure changes nothing, and the scan goes on past it.
        let mut from = Bound::Unbounded;
        // No robot's horizon reaches past `last` (a time window's end), and the known set is
        // ordered by time: the scan stops there.
        let last = self.latest_horizon(now);
        loop {
            let candidate = self
                .search
                .known()
                .range((from, Bound::Unbounded))
                .take_while(|c| c.time <= last)
                .find(|c| self.to_resolve(now, &failed, c))
                .copied();
            // Debug builds check the resumed scan against a whole one (on small known sets
            // only: the whole scan is what the resumption saves).
            if cfg!(debug_assertions) && self.search.known().len() <= CHECKED_SCAN {
                let whole = self
                    .search
                    .known()
                    .iter()
                    .find(|c| self.to_resolve(now, &failed, c));
                assert_eq!(
                    candidate.as_ref(),
                    whole,
                    "the resumed scan must find the earliest candidate of a whole scan"
                );
            }
            let Some(c) = candidate else { break };
            if m.cs as usize >= budget {
                break;
            }
            m.cs += 1;
            let pair = [c.robots.0, c.robots.1];
            let skip = pair.map(|k| now < self.replan_after[k as usize]);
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
                            self.replan_failures[res.robot as usize] = 0;
                        }
                    }
                    let s = Instant::now();
                    let changed = self.search.set_path(res.robot, res.path);
                    from = Bound::Included(Collision {
                        time: changed.min(c.time),
                        robots: (0, 0),
                        kind: CollisionKind::Vertex,
                        cells: (0, 0),
                    });
                    self.search.search(res.robot, now);
                    search_time += s.elapsed().as_secs_f64();
                    m.cf += 1;
                    let ranges = pair.map(|k| self.ranges[k as usize]);
                    m.overdrawn += self.slots.record(c.robots, c.time, now, ranges);
                }
                Err(unresolved) => {
                    for (k, failed) in pair.into_iter().zip(unresolved.replan_failed) {
                        if failed {
                            let k = k as usize;
                            let f = &mut self.replan_failures[k];
                            *f = (*f + 1).min(REPLAN_BACKOFF_CAP);
                            self.replan_after[k] = now + (1 << (*f - 1));
                        }
                    }
                    self.totals.failed_resolutions += 1;
                    let at = failed.binary_search(&c).unwrap_or_else(|i| i);
                    failed.insert(at, c);
                    from = Bound::Excluded(c);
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
        self.failed = failed;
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
    fn latest_horizon(&self, now: u32) -> u32 {
        self.ranges
            .iter()
            .map(|&r| latest_horizon(r, now))
            .max()
            .unwrap_or(now)
    }

    /// Whether collision `c` is in range under the configured [`RangeRule`]: for `both`, it
    /// takes a free slot of each of its two robots ([`Slots::has_slot`]); for `either`, it lies
    /// within the horizon h_k of one of them ([`horizon`]). Both count the collisions each
    /// robot knows of.
    fn in_range(&self, now: u32, c: &Collision) -> bool {
        let known = |k: u32| {
            self.search
                .collisions_of(k)
                .iter()
                .filter(move |f| self.knows(f))
        };
        let pair = [c.robots.0, c.robots.1];
        match self.config.range_rule {
            RangeRule::Both => pair.into_iter().all(|k| {
                let range = self.ranges[k as usize];
                let cap = match range {
                    Range::Collisions(rho) => rho as usize,
                    Range::Unlimited | Range::Window(_) => 0,
                };
                let before = known(k).take(cap).take_while(|f| *f < c).count();
                self.slots.has_slot(k, range, now, c.time, before)
            }),
            RangeRule::Either => pair.into_iter().any(|k| {
                let found = known(k).map(|f| f.time);
                let range = self.ranges[k as usize];
                c.time <= horizon(range, now, self.slots.times(k), found)
            }),
        }
    }

    /// Whether the robots of collision `c` know each other (always, with global knowledge):
    /// a collision with a robot one does not know of is invisible to the collision search.
    fn knows(&self, c: &Collision) -> bool {
        known_pair(self.knowledge.as_ref(), c)
    }

    /// Stage 1: record each robot's predicted collisions with their rank on its path (1 = the
    /// nearest of its known collisions now). A prediction is counted once, at the step it is
    /// first seen, with its rank then: seen again at later steps it is the same trial.
    fn predict(&mut self, now: u32) {
        let ranks = &mut self.ranks;
        ranks.iter_mut().for_each(|r| *r = 0);
        self.sighted.retain(|c| c.time > now);
        // The known set is ordered by time, so ranks come in order.
        let knowledge = self.knowledge.as_ref();
        for c in self.search.known() {
            if !known_pair(knowledge, c) {
                continue;
            }
            let first = self.sighted.insert(*c);
            for r in [c.robots.0, c.robots.1] {
                let k = r as usize;
                ranks[k] += 1;
                if first && ranks[k] <= RANKS {
                    self.totals.rank_predicted[ranks[k] - 1] += 1;
                    self.pending.entry(c.time).or_default().push((*c, ranks[k]));
                }
            }
        }
    }

    /// Stage 1: which predictions due at time `t` happened in the moves now executed.
    fn realize(&mut self, t: u32) {
        let Some(due) = self.pending.remove(&t) else {
            return;
        };
        for (c, rank) in due {
            let (i, j) = (c.robots.0 as usize, c.robots.1 as usize);
            let happened = match c.kind {
                CollisionKind::Vertex => self.next[i] == c.cells.0 && self.next[j] == c.cells.0,
                CollisionKind::Swap => {
                    self.positions[i] == c.cells.0
                        && self.next[i] == c.cells.1
                        && self.positions[j] == c.cells.1
                        && self.next[j] == c.cells.0
                }
            };
            if happened {
                self.totals.rank_realized[rank - 1] += 1;
            }
        }
    }

    fn record(
        &mut self,
        m: &StepMetrics,
        change: &crate::environment::MapChange,
        found: &[Collision],
        held: &[u32],
        replanned: &[u32],
        surprised: &[u32],
    ) {
        let grid = &self.grid;
        let xy = |c: Cell| xy(grid, c);
        let mut step = TraceStep::new(
            m.t,
            change.removed.iter().map(|&c| xy(c)).collect(),
            change.added.iter().map(|&c| xy(c)).collect(),
            self.positions.iter().map(|&c| xy(c)).collect(),
        );
        step.omega_hat = Some(m.omega_hat);
        step.range = Some(self.ranges.iter().map(|r| r.rho()).collect());
        step.cs = Some(u64::from(m.cs));
        step.cf = Some(u64::from(m.cf));
        step.collisions = found
            .iter()
            .map(|c| TraceCollision {
                robots: [c.robots.0, c.robots.1],
                kind: c.kind.name().to_string(),
                cell: xy(c.cells.0),
                time: c.time,
                resolved: self.config.resolution && !self.search.known().contains(c),
            })
            .collect();
        step.safety_waits = held.to_vec();
        step.replans = replanned.to_vec();
        step.surprises = surprised.to_vec();
        if let (Some(kn), true) = (&self.knowledge, self.config.record_views) {
            step.groups = Some(kn.groups().to_vec());
            step.views = Some(
                (0..self.positions.len())
                    .map(|k| kn.view(k).to_vec())
                    .collect(),
            );
        }
        if self.config.record_plans {
            let now = self.now;
            step.plans = Some(
                self.search
                    .index()
                    .paths()
                    .iter()
                    .map(|p| p.remaining(now).iter().map(|&c| xy(c)).collect())
                    .collect(),
            );
        }
        if let Some(trace) = &mut self.trace {
            trace.steps.push(step);
        }
    }
}

/// Whether the robots of collision `c` know each other (always, with global knowledge).
fn known_pair(knowledge: Option<&Knowledge>, c: &Collision) -> bool {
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
) -> Result<crate::avoidance::Resolution, crate::avoidance::Unresolved> {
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

fn xy(grid: &Grid, c: Cell) -> Xy {
    let p = grid.position(c);
    [p.x, p.y]
}

/// Generate the scenario of `config` and run it: the common case in one call.
///
/// # Errors
/// As [`Scenario::generate`].
pub fn run(config: &Config) -> Result<RunOutcome, ScenarioError> {
    let scenario = Scenario::generate(config)?;
    Ok(Simulation::new(config, scenario)?.run())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_reads_the_totals_of_a_run_ending_now() {
        let config = Config {
            steps: 60,
            ..Config::default()
        };
        let whole = run(&config).unwrap().metrics;
        let mut sim = Simulation::new(&config, Scenario::generate(&config).unwrap()).unwrap();
        let mut halfway = None;
        for t in 1..=config.steps {
            sim.step();
            if t == 1 {
                let m = sim.summary();
                // After one step the robots still on their way count the step limit (1).
                assert_eq!(m.steps, 1);
                assert!(m.arrived < m.robots && m.makespan.is_none());
                let on_way = m.not_arrived.len() as u64;
                assert!(m.sum_of_costs >= on_way, "{m:?}");
            }
            if t == config.steps / 2 {
                halfway = Some(sim.summary());
            }
        }
        let halfway = halfway.unwrap();
        assert_eq!(halfway.steps, config.steps / 2);
        assert!(halfway.arrived <= whole.arrived && halfway.cs <= whole.cs);
        // At the end it is what a whole run reports, and reading it changes nothing.
        assert_eq!(sim.summary(), whole);
        assert_eq!(sim.summary(), sim.finish().metrics);
    }

    #[test]
    fn a_robot_whose_full_replan_keeps_failing_backs_off() {
        // Two robots head-on in a 5×1 corridor, each target behind the other: no detour and
        // no replan can ever work, so every step's collision fails.
        let scenario = Scenario {
            grid: Grid::new(5, 1).unwrap(),
            dynamic: Vec::new(),
            starts: vec![0, 4],
            targets: vec![4, 0],
        };
        let config = Config {
            width: 5,
            height: 1,
            robots: 2,
            change_rate: 0.0,
            steps: 20,
            ..Config::default()
        };
        let mut sim = Simulation::new(&config, scenario).unwrap();
        // The steps (by `now`) at which a robot's full replan was tried again and failed.
        let mut tried = Vec::new();
        for now in 0..20 {
            let before = sim.replan_failures.clone();
            sim.step();
            if sim.replan_failures != before {
                tried.push(now);
            }
        }
        assert_eq!(
            tried,
            [0, 1, 3, 7, 15],
            "waits of 1, 2, 4 and 8 steps in between"
        );
        assert_eq!(sim.replan_failures, [REPLAN_BACKOFF_CAP; 2]);
        assert_eq!(sim.replan_after, [15 + (1 << (REPLAN_BACKOFF_CAP - 1)); 2]);
        assert!(
            sim.metrics().failed_resolutions >= 20,
            "the collision fails every step"
        );
    }
}
