//! The simulator: one step of the model, and a run of many.
//!
//! [`Simulation::step`] is the whole model in the order `docs/model.md` gives, six calls that
//! read like the paper's Fig. 3; data flows one way:
//! 1. change the environment ([`crate::environment`]);
//! 2. analyse it: the difference and ω̂ ([`crate::analysis`]); with limited visibility, each
//!    robot's observation, its group's sharing and its own ω̂ ([`crate::belief`]);
//! 3. replan the robots whose remaining path is blocked ([`crate::planning`]);
//! 4. search collisions ([`crate::collision_search`]) and avoid them
//!    ([`crate::avoidance`]) within the range ρ ([`crate::range`]);
//! 5. check the motion: the real map refuses moves into obstacles (surprises), then the
//!    motion-control safety check ([`crate::motion`]);
//! 6. advance: the moves, arrivals and the step's metrics ([`crate::metrics`],
//!    [`crate::trace`]).
//!
//! The stages live in files of their own: `step.rs` (the six calls), `replanning.rs`, the
//! avoidance loop (`resolution.rs`), stage 1's observation (`research.rs`) and the trace
//! (`recording.rs`).

mod host;
mod recording;
mod replanning;
mod research;
mod resolution;
mod step;
mod turns;

use std::time::Instant;

use rand_chacha::ChaCha8Rng;

use crate::analysis::EnvironmentAnalysis;
use crate::avoidance::YieldRule;
use crate::avoidance::{AvoidanceSettings, CollisionAvoidance};
use crate::belief::Radius;
use crate::belief::{Knowledge, KnowledgeSettings};
use crate::collision_search::{Collision, CollisionSearch};
use crate::config::{Config, FirstPlan, InitialPlan, MotionSettings, Perception, Settings};
use crate::environment::ChangeMode;
use crate::environment::DynamicEnvironment;
use crate::joint_plan::{JointPaths, JointPlanReport, JointPlanSettings};
use crate::map::{Cell, Grid};
use crate::metrics::{RunMetrics, StepMetrics, Timings};
use crate::path::Path;
use crate::range::{Range, Slots};
use crate::scenario::{rng, Scenario, ScenarioError, Stream};
use crate::tasks::{TaskStream, TaskTally, Tasks};
use crate::trace::Trace;

pub use self::host::{RevealError, TaskError};
use self::replanning::{Mode, ReplanJob, Replanned, Replanners};
use self::research::Research;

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
///
/// # Example
/// ```
/// use rhoplan::{Scenario, Settings, Simulation};
/// // The flat keys, as a config file writes them, resolved into the settings by stage.
/// let config = Settings { robots: 5, steps: 10, ..Settings::default() }.config().unwrap();
/// let mut sim = Simulation::new(&config, Scenario::generate(&config).unwrap()).unwrap();
/// let step = sim.step();
/// assert_eq!(step.t, 1);
/// assert_eq!(sim.positions().len(), 5);
/// ```
#[derive(Debug, Clone)]
pub struct Simulation {
    config: Config,
    // The world.
    grid: Grid,
    environment: DynamicEnvironment,
    dynamics: ChaCha8Rng,
    targets: Vec<Cell>,
    positions: Vec<Cell>,
    now: u32,
    // The model's modules.
    analysis: EnvironmentAnalysis,
    /// What each robot knows, with limited visibility (`None`: global knowledge).
    knowledge: Option<Knowledge>,
    replanners: Replanners,
    search: CollisionSearch,
    avoidance: CollisionAvoidance,
    /// The scratch buffers of the avoidance calls made ahead on a second thread.
    avoidance_ahead: CollisionAvoidance,
    /// How many of those calls' answers were used (a measure of the parallel work).
    calls_ahead: u64,
    /// The last avoidance loop's failed calls and calls (whether calls ahead pay).
    last_calls: (u64, u64),
    motion: crate::motion::MotionControl,
    /// The motion layer `pibt`, when configured.
    pibt: Option<crate::motion::pibt::Pibt>,
    /// The motion layer `lacam`'s stall watch and search, when configured.
    escape: Option<crate::motion::lacam::Escape>,
    /// The motion layer `joint`'s plan, when configured.
    joint: Option<crate::motion::joint::JointLayer>,
    /// The collision avoidance resolves only collisions later than this (under `joint`, the
    /// end of the joint plan's window: inside it the layer keeps the paths apart itself).
    avoid_after: u32,
    /// Per robot: its range, slots, plan and arrival.
    robots: Robots,
    /// Stage 1's observation of the predictions.
    research: Research,
    /// With `tasks = "lifelong"`: where the robots' next targets come from.
    tasks: Option<TaskStream>,
    /// Whether obstacles come from outside ([`Simulation::with_revealed_obstacles`]).
    revealing: bool,
    /// The obstacles revealed since the last step: the next step's change of the map.
    revealed: Vec<Cell>,
    /// With `tasks = "lifelong"`: the tasks' shortest distances so far (for the bound).
    task_tally: TaskTally,
    // What the run measures.
    totals: RunMetrics,
    per_step: Vec<StepMetrics>,
    timings: Timings,
    trace: Option<Trace>,
    /// The collisions found at the last step (for the repeated ones).
    previous_found: Vec<Collision>,
    /// With `moves = "turn"`: the robots' headings and the execution of their moves.
    turning: Option<turns::Turning>,
    /// Scratch space of the step, kept only to spare allocations.
    buffers: Buffers,
}

/// What the simulator keeps per robot besides its cell and target.
#[derive(Debug, Clone)]
struct Robots {
    /// The resolutions each robot holds (its kept resolutions, the slots of its range).
    slots: Slots,
    /// Each robot's range at this step.
    ranges: Vec<Range>,
    /// Whether the robot has no path to its target (it waits and retries every step).
    no_path: Vec<bool>,
    /// Its arrival time on its last fully planned path; a repair may arrive at most
    /// `repair_slack` steps later, or a full search replaces it (repairs cannot pile up).
    planned_end: Vec<u32>,
    /// Whether its path changed since its last collision search.
    dirty: Vec<bool>,
    /// When it last reached its target, while it stands there.
    arrived_at: Vec<Option<u32>>,
    /// The avoidance function does not try its full space-time replan before this time (set
    /// when one found no path; see `resolution.rs`).
    replan_after: Vec<u32>,
    /// Its full replans that found no path in a row.
    replan_failures: Vec<u32>,
    /// Whether it got a new task at the last step (it is planned at the next).
    new_task: Vec<bool>,
    /// Whether its task's shortest distance is still to be measured (by its first full plan).
    task_unmeasured: Vec<bool>,
    /// Its closest approach to its target so far (Manhattan distance), and when: a robot that
    /// comes no closer for [`crate::motion::joint::STALL_STEPS`] steps is stalled.
    progress: Vec<(u32, u32)>,
}

/// Scratch buffers of a step.
#[derive(Debug, Clone, Default)]
struct Buffers {
    /// Targets marked, plus robots' cells during the environment change.
    forbidden: Vec<bool>,
    /// The next cell of every robot (then its cell after the moves).
    next: Vec<Cell>,
    /// With `motion = "pibt"` or `"lacam"`: the next cell of every robot's path.
    preferred: Vec<Cell>,
    /// The collisions found at this step.
    found: Vec<Collision>,
    /// The collisions whose resolution failed at this step (sorted).
    failed: Vec<Collision>,
    /// The avoidance loop's collisions to take up again (behind its scan's frontier).
    recheck: std::collections::BTreeSet<Collision>,
    /// The robots a resolution affects.
    affected: Vec<u32>,
    /// The robots to replan.
    jobs: Vec<ReplanJob>,
    /// The robots whose path is searched at this step.
    dirty: Vec<u32>,
    /// The robots replanned at this step because their path was blocked.
    replanned: Vec<u32>,
    /// With lifelong tasks: the robots that finished a task at this step, and their next
    /// targets.
    finished: Vec<(u32, Cell)>,
}

impl Simulation {
    /// A simulation of `scenario` under `config`, its robots' paths planned at t = 0.
    ///
    /// # Errors
    /// A setting out of range.
    pub fn new(config: &Config, scenario: Scenario) -> Result<Self, ScenarioError> {
        Self::new_until(config, scenario, None)
    }

    /// [`Simulation::new`], with the refinement of the first plan of `motion = "joint"`
    /// stopped at `until` if its rounds are not done by then: a caller's time limit (as
    /// `rhoplan solve` has), so the outcome may depend on the machine's speed. Without a
    /// limit, the same as `new`.
    ///
    /// # Errors
    /// A setting out of range.
    pub fn new_until(
        config: &Config,
        scenario: Scenario,
        until: Option<Instant>,
    ) -> Result<Self, ScenarioError> {
        config.check()?;
        let Scenario {
            grid,
            dynamic,
            starts,
            targets,
        } = scenario;
        let n = starts.len();
        let mut replanners = Replanners::new(config.planning.planner);
        let mut no_path = vec![false; n];
        let knowledge = match config.perception {
            Perception::Global => None,
            Perception::Limited(view) => Some(Knowledge::new(
                &grid,
                &starts,
                KnowledgeSettings {
                    visibility: Radius::Cells(view.visibility),
                    communication: view.communication,
                    unseen: view.unseen_cells,
                    estimate_window: config.analysis.estimate_window,
                },
            )),
        };
        let turning = (config.scenario.moves == crate::turning::Moves::Turn)
            .then(|| turns::Turning::new(n, grid.len()));
        let jobs: Vec<ReplanJob> = (0..n)
            .map(|k| ReplanJob {
                robot: k as u32,
                from: starts[k],
                heading: turning.as_ref().map(|t| t.headings[k]),
                repair_until: None,
            })
            .collect();
        let maps = |k: u32| knowledge.as_ref().map_or(&grid, |kn| kn.belief(k as usize));
        // The motion layer `joint` plans the first paths itself (below).
        let jointly = match &config.motion {
            MotionSettings::Joint(layer) => Some(layer),
            _ => None,
        };
        let independent = if jointly.is_some() {
            Vec::new()
        } else {
            replanners.replan(maps, None, &targets, &jobs, 0, Mode::FULL)
        };
        let mut paths: Vec<Path> = independent
            .into_iter()
            .enumerate()
            .map(|(k, planned)| match planned {
                Replanned::Planned(cells) | Replanned::Repaired(cells) => Path::new(0, cells),
                Replanned::NoPath => {
                    no_path[k] = true;
                    Path::stay(0, starts[k])
                }
            })
            .collect();
        // The tasks' shortest distances, from the independent paths (a joint path may wait).
        let lifelong = config.tasks == Tasks::Lifelong;
        let mut task_tally = TaskTally::default();
        if lifelong {
            for (path, &missing) in paths.iter().zip(&no_path) {
                if !missing {
                    task_tally.distance_sum += u64::from(path.end());
                    task_tally.measured += 1;
                }
            }
        }
        let mut joint_report = None;
        let mut joint_seconds = 0.0;
        let mut first_plan_seconds = 0.0;
        let mut joint = None;
        if let Some(settings) = jointly {
            let clock = Instant::now();
            // A path may go on past the run's end (a short run of a large crowd), up to as
            // many steps as the map has cells.
            let longest = config
                .scenario
                .steps
                .max(u32::try_from(grid.len()).unwrap_or(u32::MAX));
            let mut layer = crate::motion::joint::JointLayer::new(
                grid.len(),
                &starts,
                &targets,
                longest,
                rng(config.scenario.seed, Stream::JointPlan),
            );
            layer.wait_for_obstacles = settings.wait_for_obstacles;
            let window = settings.window.steps(0.0, config.environment.change_rate);
            let work = crate::motion::joint::FIRST_PLAN_WORK;
            let (passes, by_lacam, too_large) = layer.first_plan(&grid, window, work);
            let mut report = JointPlanReport {
                passes,
                by_lacam,
                ..JointPlanReport::default()
            };
            if too_large {
                // A crowd too large for prioritized planning: the first plan from the run
                // rehearsed by PIBT and LaCAM's escape on the map at t = 0.
                let rehearsal =
                    rehearse(&rehearsal_layers(config, &grid)?, &grid, &starts, &targets)?;
                layer.seed(&grid, rehearsal.paths);
                report.rehearsed = true;
                report.rehearsal_steps = rehearsal.steps;
            }
            first_plan_seconds = clock.elapsed().as_secs_f64();
            layer.refine_first(&grid, settings.first_refine_rounds, until, &mut report);
            joint_report = Some(report);
            for k in 0..n {
                paths.push(layer.path_of(&grid, k, 0, starts[k]));
                no_path[k] = layer.cut_off(&grid, k);
                if lifelong && !no_path[k] {
                    task_tally.distance_sum += u64::from(layer.distance(&grid, k));
                    task_tally.measured += 1;
                }
            }
            joint = Some(layer);
            joint_seconds = clock.elapsed().as_secs_f64();
        }
        if config.first_plan != FirstPlan::Independent {
            let clock = Instant::now();
            let (joint, report) = joint_initial_plan(config, &grid, &starts, &targets)?;
            for (k, cells) in joint.into_iter().enumerate() {
                if let Some(cells) = cells {
                    paths[k] = Path::new(0, cells);
                }
            }
            joint_report = Some(report);
            joint_seconds = clock.elapsed().as_secs_f64();
        }
        let planned_end = paths.iter().map(Path::end).collect();
        let task_unmeasured = if lifelong {
            no_path.clone()
        } else {
            vec![false; n]
        };
        let mut forbidden = vec![false; grid.len()];
        for &g in &targets {
            forbidden[g as usize] = true;
        }
        let arrived_at = starts
            .iter()
            .zip(&targets)
            .map(|(s, g)| (s == g).then_some(0))
            .collect();
        let avoidance_settings = config.avoidance.as_ref().map_or(
            AvoidanceSettings {
                radius: 1,
                max_radius: 1,
                yield_rule: YieldRule::Cheaper,
                space_time_replan: false,
            },
            |a| AvoidanceSettings {
                radius: a.area_radius,
                max_radius: a.max_area_radius,
                yield_rule: a.yield_rule,
                space_time_replan: a.space_time_replan,
            },
        );
        Ok(Self {
            environment: DynamicEnvironment::new(
                &grid,
                dynamic,
                config.environment.change_rate,
                config
                    .environment
                    .change
                    .map_or(ChangeMode::Move, |c| c.mode),
                config.environment.change.is_some_and(|c| c.keep_connected),
            ),
            analysis: EnvironmentAnalysis::new(config.analysis.estimate_window),
            search: {
                let mut search = CollisionSearch::new(grid.len(), paths);
                if config.search.bounded {
                    search = search.bounded();
                }
                if let Some(h) = config.search.index_horizon {
                    search.limit_index(h + 1);
                }
                search
            },
            avoidance: CollisionAvoidance::new(avoidance_settings),
            avoidance_ahead: CollisionAvoidance::new(avoidance_settings),
            calls_ahead: 0,
            last_calls: (0, 0),
            motion: crate::motion::MotionControl::new(grid.len()),
            pibt: config.motion.kind().uses_pibt().then(|| {
                let mut pibt = crate::motion::pibt::Pibt::new(grid.len());
                pibt.set_following(config.motion.following());
                pibt
            }),
            escape: matches!(config.motion, MotionSettings::Lacam(_)).then(|| {
                let mut escape = crate::motion::lacam::Escape::default();
                escape.set_following(config.motion.following());
                escape
            }),
            joint,
            avoid_after: 0,
            knowledge,
            dynamics: rng(config.scenario.seed, Stream::Dynamics),
            robots: Robots {
                slots: Slots::new(n),
                ranges: vec![Range::Unlimited; n],
                no_path,
                planned_end,
                dirty: vec![true; n],
                arrived_at,
                replan_after: vec![0; n],
                replan_failures: vec![0; n],
                new_task: vec![false; n],
                task_unmeasured,
                progress: vec![(u32::MAX, 0); n],
            },
            research: Research::new(n),
            tasks: lifelong
                .then(|| TaskStream::uniform(&grid, rng(config.scenario.seed, Stream::Tasks))),
            revealing: false,
            revealed: Vec::new(),
            task_tally,
            now: 0,
            previous_found: Vec::new(),
            totals: RunMetrics {
                robots: n as u32,
                joint_plan: joint_report,
                ..RunMetrics::default()
            },
            per_step: Vec::new(),
            timings: Timings {
                joint_plan_seconds: joint_seconds,
                first_plan_seconds,
                ..Timings::default()
            },
            trace: None,
            turning,
            buffers: Buffers {
                forbidden,
                next: vec![0; n],
                ..Buffers::default()
            },
            replanners,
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

    /// The current time (steps done).
    pub fn time(&self) -> u32 {
        self.now
    }

    /// The settings of the run.
    pub fn config(&self) -> &Config {
        &self.config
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

    /// The collisions known on the current paths, as of the step's collision search: paths
    /// changed after it (held and diverted robots, a LaCAM plan's robots, surprised robots)
    /// are searched at the next step ([`Simulation::known_collisions_are_current`]).
    pub fn known_collisions(&self) -> impl Iterator<Item = &Collision> {
        self.search.known().iter()
    }

    /// Whether no path changed since the last collision search, so that
    /// [`Simulation::known_collisions`] are those among the current paths (up to the bound,
    /// with `bounded_search`). False before the first step and after a step in which the
    /// motion check or layer changed a path.
    pub fn known_collisions_are_current(&self) -> bool {
        !self.robots.dirty.contains(&true)
    }

    /// Robot `robot`'s kept resolutions (their times) that lie ahead.
    pub fn kept_resolutions(&self, robot: usize) -> impl Iterator<Item = u32> + '_ {
        let now = self.now;
        self.robots
            .slots
            .times(robot as u32)
            .filter(move |&t| t > now)
    }

    /// What each robot knows, with limited visibility (`None`: global knowledge).
    pub fn knowledge(&self) -> Option<&crate::belief::Knowledge> {
        self.knowledge.as_ref()
    }

    /// How many calls of the collision avoidance function were made ahead on a second thread
    /// and their answers used (see the avoidance loop; 0 on one thread). A measure of the
    /// parallel work only: the outcome is the same on any number of threads.
    pub fn avoidance_calls_ahead(&self) -> u64 {
        self.calls_ahead
    }

    /// With `motion = "pibt"` or `"lacam"`: how many distance fields the motion layer has
    /// computed so far, and the bytes it holds now (its per-cell arrays, the kept fields and
    /// with `lacam` the last search's nodes); `None` with `hold`.
    pub fn pibt_usage(&self) -> Option<(u64, usize)> {
        let search = self.escape.as_ref().map_or(0, |e| e.bytes());
        self.pibt
            .as_ref()
            .map(|p| (p.fields_computed(), p.bytes() + search))
    }

    /// Take the next targets of lifelong tasks from `cells` in order (whoever finishes next
    /// takes the next cell, wrapping around; [`TaskStream::with_list`]) before seeded draws of
    /// free cells, e.g. a MovingAI `.scen`'s goals; a draw gives a task only where no list cell
    /// fits. No effect with `tasks = "once"`.
    pub fn with_task_list(mut self, cells: Vec<Cell>) -> Self {
        self.tasks = self.tasks.take().map(|s| s.with_list(cells));
        self
    }

    /// The robots stalled now, in robot order: off their targets, with a way to them on the
    /// map as it is now, and no closer to them (Manhattan distance) for the last
    /// [`crate::motion::joint::STALL_STEPS`] steps — in a livelock (cycling) or a jam. Under
    /// `motion = "joint"`, a robot whose path is part of a whole plan free of conflicts is on
    /// its way, not stalled (it arrives as planned however long it waits).
    pub fn stalled_robots(&self) -> Vec<u32> {
        let bound = crate::motion::joint::STALL_STEPS;
        let joined = self.ways_home();
        (0..self.positions.len())
            .filter(|&k| {
                let (at, target) = (self.positions[k], self.targets[k]);
                let since = self.robots.progress[k].1;
                let stuck = at != target && joined[k] && self.now >= since + bound;
                stuck
                    && self
                        .joint
                        .as_ref()
                        .is_none_or(|j| j.is_stalled(self.now, k, at))
            })
            .map(|k| k as u32)
            .collect()
    }

    /// The robots off their targets that no path on the map as it is now joins to them
    /// (obstacles close them off), in robot order: read from the map's components, not from
    /// the planners' own flags.
    pub fn cut_off_robots(&self) -> Vec<u32> {
        let joined = self.ways_home();
        (0..self.positions.len() as u32)
            .filter(|&k| !joined[k as usize])
            .collect()
    }

    /// Per robot: whether the map as it is now joins its cell to its target.
    fn ways_home(&self) -> Vec<bool> {
        crate::mapf::lacam::reachable(&self.grid, &self.positions, &self.targets)
    }

    /// The wall-clock times so far (not deterministic).
    pub fn timings(&self) -> &Timings {
        &self.timings
    }

    /// The totals so far.
    pub fn metrics(&self) -> &RunMetrics {
        &self.totals
    }

    /// Run the configured number of steps and return the outcome.
    pub fn run(mut self) -> RunOutcome {
        let start = Instant::now();
        for _ in 0..self.config.scenario.steps {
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
        let arrived_at = &self.robots.arrived_at;
        let mut m = self.totals.clone();
        m.arrived = arrived_at.iter().filter(|a| a.is_some()).count() as u32;
        m.arrival_rate = if m.robots == 0 {
            1.0
        } else {
            f64::from(m.arrived) / f64::from(m.robots)
        };
        m.makespan = if m.arrived == m.robots {
            Some(arrived_at.iter().flatten().copied().max().unwrap_or(0))
        } else {
            None
        };
        m.sum_of_costs = arrived_at
            .iter()
            .map(|a| u64::from(a.unwrap_or(steps)))
            .sum();
        m.not_arrived = (0..arrived_at.len() as u32)
            .filter(|&k| arrived_at[k as usize].is_none())
            .collect();
        if self.tasks.is_some() {
            let tally = &self.task_tally;
            m.throughput = Some(if steps == 0 {
                0.0
            } else {
                m.tasks_finished as f64 / f64::from(steps)
            });
            m.throughput_bound = (tally.distance_sum > 0)
                .then(|| f64::from(m.robots) * tally.measured as f64 / tally.distance_sum as f64);
        }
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
}

/// The joint initial plan of `config` (`joint` or `rehearsed`): per robot, its joint path or
/// `None` (it keeps its independent one), and the plan's report.
fn joint_initial_plan(
    config: &Config,
    grid: &Grid,
    starts: &[Cell],
    targets: &[Cell],
) -> Result<(JointPaths, JointPlanReport), ScenarioError> {
    let refine = match config.first_plan {
        FirstPlan::Joint { refine_rounds } | FirstPlan::Rehearsed { refine_rounds, .. } => {
            refine_rounds
        }
        FirstPlan::Independent => 0,
    };
    let settings = JointPlanSettings {
        refine,
        neighbourhood: crate::joint_plan::NEIGHBOURHOOD,
        max_duration: config.scenario.steps,
    };
    let mut stream = rng(config.scenario.seed, Stream::JointPlan);
    if !matches!(config.first_plan, FirstPlan::Rehearsed { .. }) {
        return Ok(crate::joint_plan::joint_plan(
            grid,
            starts,
            targets,
            settings,
            &mut stream,
        ));
    }
    let rehearsal = rehearse(config, grid, starts, targets)?;
    let (paths, report) = crate::joint_plan::refine_joint_plan(
        grid,
        starts,
        targets,
        rehearsal.paths,
        settings,
        &mut stream,
    );
    Ok((
        paths,
        JointPlanReport {
            rehearsal_steps: rehearsal.steps,
            ..report
        },
    ))
}

/// The first solution of `InitialPlan::Rehearsed`: the run rehearsed on `grid` as it is at
/// t = 0 (no change, independent first paths, each robot's first task, collisions resolved
/// even where the run observes stage 1 without resolution), until every robot with a way
/// home is there or the run's steps are done. Per robot, its executed cells from t = 0 to its
/// last arrival, or `None` if it is not home at the end; and the steps rehearsed. The
/// executed motion never meets (the motion control's guarantee, which the joint plan's check
/// confirms), so the paths are a joint plan.
fn rehearse(
    config: &Config,
    grid: &Grid,
    starts: &[Cell],
    targets: &[Cell],
) -> Result<Rehearsal, ScenarioError> {
    let rehearsal = Settings {
        change_rate: 0.0,
        resolution: true,
        initial_plan: InitialPlan::Independent,
        tasks: Tasks::Once,
        refine_rounds: crate::config::DEFAULT_REFINE_ROUNDS,
        ..config.settings()
    }
    .config()?;
    let scenario = Scenario {
        grid: grid.clone(),
        dynamic: Vec::new(),
        starts: starts.to_vec(),
        targets: targets.to_vec(),
    };
    let mut sim = Simulation::new(&rehearsal, scenario)?;
    // Per robot, its cells up to its last step off its target, and the steps it has stood on
    // its target since (written out only if it leaves again): a robot at home takes no
    // memory while the others finish.
    let mut cells: Vec<Vec<Cell>> = starts.iter().map(|&s| vec![s]).collect();
    let mut at_home = vec![0usize; starts.len()];
    // Until the robots that have a way home are there (on a map that does not change, a
    // robot without one never gets one).
    let away = |sim: &Simulation| {
        (0..starts.len()).any(|k| sim.robots.arrived_at[k].is_none() && !sim.robots.no_path[k])
    };
    while sim.now < rehearsal.scenario.steps && away(&sim) {
        sim.step();
        for (k, &c) in sim.positions.iter().enumerate() {
            if c == targets[k] {
                at_home[k] += 1;
            } else {
                let waited = cells[k].len() + std::mem::take(&mut at_home[k]);
                cells[k].resize(waited, targets[k]);
                cells[k].push(c);
            }
        }
    }
    let paths = cells
        .into_iter()
        .zip(&sim.robots.arrived_at)
        .zip(targets)
        .map(|((mut path, arrived), &target)| {
            arrived.map(|a| {
                // On its target from time a on: its cells at 0 ..= a.
                path.resize(a as usize + 1, target);
                path
            })
        })
        .collect();
    Ok(Rehearsal {
        paths,
        steps: sim.now,
    })
}

/// The online layers that rehearse a crowd too large for the joint layer's prioritized
/// planning: `config`'s run with PIBT and LaCAM's escape (`motion = "lacam"`), a 3-step
/// collision window searched only that far, no full space-time replan in the avoidance,
/// replanning by local repair for obstacles on the next 16 steps, A*, and the index of the
/// paths' next 32 steps (the settings that bring 10,000 warehouse robots home fastest). It
/// rehearses at least twice the map's width and height in steps, even for a shorter run, so
/// that the robots a short run leaves on their way are seeded too.
fn rehearsal_layers(config: &Config, grid: &Grid) -> Result<Config, ScenarioError> {
    let across = 2 * (grid.width() + grid.height());
    Ok(Settings {
        steps: config
            .scenario
            .steps
            .max(across)
            .min(crate::config::MAX_STEPS),
        motion: crate::motion::Motion::Lacam,
        policy: crate::range::RangePolicy::Window(crate::range::WindowSize::Fixed(3)),
        space_time_replan: false,
        ..crate::config::Profile::Scale.apply(config.settings())
    }
    .config()?)
}

/// The replanning of the paths a new obstacle blocks (a full search, the paper's, where the
/// joint layer plans the paths itself).
pub(super) fn replanning(config: &Config) -> crate::config::ReplanSettings {
    config
        .planning
        .replanning
        .unwrap_or(crate::config::ReplanSettings {
            rule: crate::config::Replan::Full,
            horizon: None,
        })
}

/// Whether a replan frees its partners' slots at once.
pub(super) fn frees_partners(config: &Config) -> bool {
    config
        .avoidance
        .as_ref()
        .is_some_and(|a| a.free_partner_slots)
}

/// What [`rehearse`] gives.
struct Rehearsal {
    /// Per robot, its executed cells to its last arrival, or `None` if it is not home.
    paths: JointPaths,
    /// The steps rehearsed.
    steps: u32,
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
    use super::resolution::REPLAN_BACKOFF_CAP;
    use super::*;

    #[test]
    fn summary_reads_the_totals_of_a_run_ending_now() {
        let config = Settings {
            steps: 60,
            ..Settings::default()
        }
        .config()
        .unwrap();
        let whole = run(&config).unwrap().metrics;
        let mut sim = Simulation::new(&config, Scenario::generate(&config).unwrap()).unwrap();
        let mut halfway = None;
        for t in 1..=config.scenario.steps {
            sim.step();
            if t == 1 {
                let m = sim.summary();
                // After one step the robots still on their way count the step limit (1).
                assert_eq!(m.steps, 1);
                assert!(m.arrived < m.robots && m.makespan.is_none());
                let on_way = m.not_arrived.len() as u64;
                assert!(m.sum_of_costs >= on_way, "{m:?}");
            }
            if t == config.scenario.steps / 2 {
                halfway = Some(sim.summary());
            }
        }
        let halfway = halfway.unwrap();
        assert_eq!(halfway.steps, config.scenario.steps / 2);
        assert!(halfway.arrived <= whole.arrived && halfway.cs <= whole.cs);
        // At the end it is what a whole run reports, and reading it changes nothing.
        assert_eq!(sim.summary(), whole);
        assert_eq!(sim.summary(), sim.finish().metrics);
    }

    #[test]
    fn a_crowd_too_large_for_prioritized_planning_is_planned_from_its_rehearsal() {
        // With no work for prioritized planning, the joint layer's first plan is the run
        // rehearsed by the online layers, refined; its paths never meet (checked on the cells
        // alone) and every robot the rehearsal brought home is in it.
        let config = Settings {
            width: 14,
            height: 14,
            robots: 40,
            obstacle_share: 15.0,
            change_rate: 0.0,
            steps: 200,
            motion: crate::motion::Motion::Joint,
            ..Settings::default()
        }
        .config()
        .unwrap();
        let scenario = Scenario::generate(&config).unwrap();
        let (grid, starts, targets) = (&scenario.grid, &scenario.starts, &scenario.targets);
        let mut layer = crate::motion::joint::JointLayer::new(
            grid.len(),
            starts,
            targets,
            config.scenario.steps,
            rng(config.scenario.seed, Stream::JointPlan),
        );
        let (_, by_lacam, too_large) = layer.first_plan(grid, None, 1);
        assert!(too_large && !by_lacam);
        let rehearsal = rehearse(
            &rehearsal_layers(&config, grid).unwrap(),
            grid,
            starts,
            targets,
        )
        .unwrap();
        let home = rehearsal.paths.iter().filter(|p| p.is_some()).count();
        layer.seed(grid, rehearsal.paths);
        let mut report = JointPlanReport {
            rehearsed: true,
            ..JointPlanReport::default()
        };
        layer.refine_first(grid, 50, None, &mut report);
        assert_eq!(
            (home, report.planned),
            (40, 40),
            "all home in the rehearsal, all planned"
        );
        assert!(report.final_cost <= report.initial_cost);
        let paths: Vec<Path> = (0..40)
            .map(|k| layer.path_of(grid, k, 0, starts[k]))
            .collect();
        let horizon = paths.iter().map(Path::end).max().unwrap() + 1;
        for t in 0..horizon {
            for a in 0..40 {
                for b in a + 1..40 {
                    let (pa, pb) = (&paths[a], &paths[b]);
                    assert_ne!(pa.at(t), pb.at(t), "{a} and {b} meet at {t}");
                    let swap = pa.at(t) == pb.at(t + 1) && pa.at(t + 1) == pb.at(t);
                    assert!(!swap, "{a} and {b} swap at {t}");
                }
            }
        }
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
        let config = Settings {
            width: 5,
            height: 1,
            robots: 2,
            change_rate: 0.0,
            steps: 20,
            ..Settings::default()
        }
        .config()
        .unwrap();
        let mut sim = Simulation::new(&config, scenario).unwrap();
        // The steps (by `now`) at which a robot's full replan was tried again and failed.
        let mut tried = Vec::new();
        for now in 0..20 {
            let before = sim.robots.replan_failures.clone();
            sim.step();
            if sim.robots.replan_failures != before {
                tried.push(now);
            }
        }
        assert_eq!(
            tried,
            [0, 1, 3, 7, 15],
            "waits of 1, 2, 4 and 8 steps in between"
        );
        assert_eq!(sim.robots.replan_failures, [REPLAN_BACKOFF_CAP; 2]);
        assert_eq!(
            sim.robots.replan_after,
            [15 + (1 << (REPLAN_BACKOFF_CAP - 1)); 2]
        );
        assert!(
            sim.metrics().failed_resolutions >= 20,
            "the collision fails every step"
        );
    }
}
