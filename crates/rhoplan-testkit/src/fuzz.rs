//! The checks behind rhoplan's fuzz targets (issue 5), one function per target.
//!
//! Each function takes arbitrary bytes and panics only when rhoplan breaks a promise: a reader
//! that panics or hangs, an error that points outside the text, a map past its cell limit, a
//! simulation whose trace does not validate or that executes a collision. The same functions
//! run in the normal test suite: `crates/rhoplan/tests/integration/readers.rs` calls them and feeds
//! it bounded random inputs, the fuzz corpus and every input the fuzzer ever flagged
//! (`fuzz/regressions/<target>/`). See `docs/hardening.md` for the commands.

use rhoplan::avoidance::YieldRule;
use rhoplan::config::{Config, MotionSettings, Settings};
use rhoplan::distribution::Assignment;
use rhoplan::environment::ChangeMode;
use rhoplan::map::formats::{
    check_scen, parse_movingai_map, parse_scen, parse_text_grid, write_movingai_map, FormatError,
};
use rhoplan::map::{Cell, Grid, Position};
use rhoplan::motion::Motion;
use rhoplan::planning::PlannerKind;
use rhoplan::range::RangePolicy;
use rhoplan::scenario::Scenario;
use rhoplan::simulation::{RunOutcome, Simulation};
use rhoplan::tasks::Tasks;
use rhoplan::trace::Trace;
use rhoplan::validation::validate;

/// The cell limit of the `map` target: small, so that a header may claim more.
pub const MAP_LIMIT: u64 = 4096;

/// The map name the `scen` target checks entries against.
pub const SCEN_MAP: &str = "fuzz.map";

/// Largest generated map (cells) the `config` target simulates.
const CONFIG_RUN_CELLS: u64 = 1024;

/// Steps the `config` target simulates at most.
const CONFIG_RUN_STEPS: u32 = 5;

/// Check that `error` points inside `text`: its line exists (or is the line just past the end,
/// for an unexpected end of file) and its column is at most one past the end of that line.
fn assert_location_inside(text: &str, error: &FormatError) {
    let message = error.to_string();
    assert!(!message.is_empty(), "an error without a message");
    let Some((line, column)) = error.location() else {
        return;
    };
    let lines: Vec<&str> = text.split('\n').collect();
    assert!(
        line <= lines.len() + 1,
        "error on line {line} of a text of {} lines: {message}",
        lines.len()
    );
    if column > 0 {
        let width = lines
            .get(line - 1)
            .map_or(0, |l| l.strip_suffix('\r').unwrap_or(l).chars().count());
        assert!(
            column <= width + 1,
            "error at column {column} of a line of {width} characters: {message}"
        );
    }
}

/// Target `map`: [`parse_movingai_map`] and [`parse_text_grid`] with a limit of [`MAP_LIMIT`]
/// cells. A map read is within the limit and a written `.map` reads back to the same grid; an
/// error points inside the text.
pub fn map(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    for parse in [parse_movingai_map, parse_text_grid] {
        match parse(&text, MAP_LIMIT) {
            Ok(grid) => {
                assert!(grid.len() as u64 <= MAP_LIMIT, "a map past the limit");
                assert!(grid.width() >= 1 && grid.height() >= 1, "an empty map");
                let again = parse_movingai_map(&write_movingai_map(&grid), MAP_LIMIT)
                    .expect("a written map reads back");
                assert_eq!(again, grid, "a written map reads back to another grid");
            }
            Err(e) => assert_location_inside(&text, &e),
        }
    }
}

/// The fixed 8×8 map of the `scen` target: a wall at x = 3, y = 1..=6.
fn scen_grid() -> Grid {
    let mut grid = Grid::new(8, 8).expect("an 8×8 grid");
    for y in 1..=6 {
        let cell = grid.cell(3, y);
        grid.set_blocked(cell, true);
    }
    grid
}

/// Target `scen`: [`parse_scen`], then [`check_scen`] against a fixed 8×8 map named
/// [`SCEN_MAP`]. Errors point inside the text; entries that pass the check make a scenario.
pub fn scen(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let entries = match parse_scen(&text) {
        Ok(entries) => entries,
        Err(e) => return assert_location_inside(&text, &e),
    };
    assert!(!entries.is_empty(), "a scenario without entries");
    let grid = scen_grid();
    if let Some(e) = rhoplan::map::formats::scen_map_mismatch(&entries, SCEN_MAP) {
        assert_location_inside(&text, &e);
    }
    {
        match check_scen(&entries, &grid) {
            Err(e) => assert_location_inside(&text, &e),
            Ok(()) => {
                for e in &entries {
                    for p in [e.start, e.goal] {
                        let cell = grid.cell_at(p).expect("a checked cell lies on the map");
                        assert!(!grid.is_blocked(cell), "a checked cell is an obstacle");
                    }
                }
                let pairs: Vec<(Position, Position)> =
                    entries.iter().map(|e| (e.start, e.goal)).collect();
                let config = Settings {
                    robots: pairs.len(),
                    ..Settings::default()
                }
                .config()
                .unwrap();
                Scenario::from_map(grid.clone(), &config, Some(&pairs))
                    .expect("checked entries make a scenario");
            }
        }
    }
}

/// Target `config`: `toml::from_str::<Settings>` then [`Settings::resolve`]; a valid config of a
/// small map is simulated for a few steps with the checks of [`simulation`].
pub fn config(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(settings) = toml::from_str::<Settings>(text) else {
        return;
    };
    if settings.resolve().is_err() {
        return;
    }
    let cells = u64::from(settings.width) * u64::from(settings.height);
    if cells > CONFIG_RUN_CELLS || settings.robots > 16 {
        return;
    }
    let config = Settings {
        steps: settings.steps.min(CONFIG_RUN_STEPS),
        ..settings
    }
    .config()
    .expect("fewer steps keep a valid config valid");
    if let Ok(scenario) = Scenario::generate(&config) {
        run_and_check(&config, scenario);
    }
}

/// Target `trace`: `serde_json::from_slice::<Trace>` then [`validate`], whatever sizes the
/// trace claims; the report displays.
pub fn trace(data: &[u8]) {
    if let Ok(trace) = serde_json::from_slice::<Trace>(data) {
        let report = validate(&trace);
        assert_eq!(report.robots, trace.robots.len());
        assert_eq!(report.steps, trace.steps.len());
        let shown = report.to_string();
        assert_eq!(shown.starts_with("valid:"), report.is_valid(), "{shown}");
    }
}

/// Reads settings from the fuzzer's bytes; past the end every byte is 0.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn byte(&mut self) -> u8 {
        match self.0.split_first() {
            Some((&b, rest)) => {
                self.0 = rest;
                b
            }
            None => 0,
        }
    }

    /// A number from `lo` to `hi`, both included.
    fn within(&mut self, lo: u32, hi: u32) -> u32 {
        lo + u32::from(self.byte()) % (hi - lo + 1)
    }

    fn pick<T: Clone>(&mut self, options: &[T]) -> T {
        options[usize::from(self.byte()) % options.len()].clone()
    }

    fn u64(&mut self) -> u64 {
        (0..8).fold(0, |v, _| (v << 8) | u64::from(self.byte()))
    }
}

/// The range policies the `simulation` target draws from (every form).
const POLICIES: [&str; 10] = [
    "none",
    "fixed:1",
    "fixed:2",
    "fixed:5",
    "adaptive",
    "adaptive:oracle",
    "window:1",
    "window:4",
    "window:adaptive",
    "window:adaptive:oracle",
];

/// A tiny config from the fuzzer's bytes: 4–16 cells a side, 1–8 robots, any α below 70 %,
/// any ω, every policy, change mode (with and without keep_connected), planner, assignment and yield rule, at most 30 steps.
fn tiny_config(bytes: &mut Bytes<'_>) -> Settings {
    let area_radius = bytes.within(1, 3);
    let policy: RangePolicy = bytes.pick(&POLICIES).parse().expect("a listed policy");
    let config = Settings {
        width: bytes.within(4, 16),
        height: bytes.within(4, 16),
        robots: bytes.within(1, 8) as usize,
        obstacle_share: f64::from(bytes.within(0, 69)),
        change_rate: f64::from(bytes.within(0, 100)),
        change_mode: bytes.pick(&[ChangeMode::Move, ChangeMode::Teleport, ChangeMode::Mixed]),
        keep_connected: bytes.pick(&[false, true]),
        dynamic_share: bytes.pick(&[100.0, 50.0, 0.0]),
        steps: bytes.within(1, 30),
        seed: bytes.u64(),
        policy,
        estimate_window: bytes.within(1, 20) as usize,
        planner: bytes.pick(&[PlannerKind::Bfs, PlannerKind::AStar]),
        assignment: bytes.pick(&[
            None,
            Some(Assignment::Random),
            Some(Assignment::Optimal),
            Some(Assignment::InOrder),
        ]),
        yield_rule: bytes.pick(&[YieldRule::Cheaper, YieldRule::Priority]),
        area_radius,
        max_area_radius: area_radius + bytes.within(0, 1),
        resolution: bytes.byte() % 8 != 0,
        record_plans: bytes.byte() % 2 == 0,
        max_calls_per_robot: bytes.pick(&[8, 1, 2]),
        ..Settings::default()
    };
    // The motion layer and the tasks from the seed's lowest bits, so that the bytes of the
    // corpus and of the regression inputs still make the settings they were found with: PIBT
    // on an odd seed (it needs resolution on; the joint plan where the fourth bit is set too),
    // lifelong tasks when the seed's second bit is set.
    let motion = if config.resolution && config.seed & 1 == 1 {
        // And the joint plan on an odd seed whose fourth bit is set too.
        if config.seed & 8 == 8 {
            Motion::Joint
        } else {
            Motion::Pibt
        }
    } else {
        Motion::Hold
    };
    let tasks = if config.seed & 2 == 2 {
        Tasks::Lifelong
    } else {
        Tasks::Once
    };
    Settings {
        motion,
        tasks,
        ..config
    }
}

/// Target `simulation`: a tiny config from the bytes (see `tiny_config`) on a generated map,
/// or on a map whose cells are the remaining bits; the scenario may be refused, but a run must
/// give a trace that validates, no executed collision, and metrics that add up.
pub fn simulation(data: &[u8]) {
    let mut bytes = Bytes(data);
    let settings = tiny_config(&mut bytes);
    let config = settings.config().expect("a tiny config is valid");
    let scenario = if bytes.byte() % 2 == 0 {
        Scenario::generate(&config)
    } else {
        let mut grid =
            Grid::new(u64::from(settings.width), u64::from(settings.height)).expect("a tiny grid");
        for cell in 0..grid.len() as u32 {
            // One byte per cell: an obstacle with probability 1/4.
            if bytes.byte() % 4 == 3 {
                grid.set_blocked(cell, true);
            }
        }
        Scenario::from_map(grid, &config, None)
    };
    if let Ok(scenario) = scenario {
        run_and_check(&config, scenario);
    }
}

/// Run `scenario` under `config` with a trace and check the outcome; returns it.
///
/// # Panics
/// When the trace does not validate (with resolution on), a collision was executed, or the
/// per-step metrics do not add up to the totals.
pub fn run_and_check(config: &Config, scenario: Scenario) -> RunOutcome {
    let robots = scenario.starts.len();
    let outcome = Simulation::new(config, scenario)
        .expect("a validated config makes a simulation")
        .with_trace()
        .run();
    let trace = outcome.trace.as_ref().expect("a recorded trace");
    // The trace names the following rule, so that the validator checks the moves against it.
    let rule = config.motion.following();
    assert_eq!(
        trace.info.as_ref().and_then(|i| i.following.as_deref()),
        (!rule.is_any()).then(|| rule.name()),
        "the trace's following rule"
    );
    // Robots that turn leave their headings in the trace, so that the validator checks them.
    assert_eq!(
        trace.headings.is_some(),
        config.scenario.moves == rhoplan::turning::Moves::Turn,
        "the trace's headings"
    );
    let report = validate(trace);
    if config.avoidance.is_some() {
        assert!(report.is_valid(), "{config:?}\n{report}");
        assert_eq!(outcome.metrics.executed_collisions, 0, "{config:?}");
    }
    assert_metrics_add_up(config, robots, &outcome);
    outcome
}

/// [`run_and_check`] on `grid` with the robots' `starts` and `targets` (no dynamic obstacle):
/// the run's totals.
///
/// # Panics
/// As [`run_and_check`].
pub fn run_on(
    config: &Config,
    grid: &Grid,
    starts: &[Cell],
    targets: &[Cell],
) -> rhoplan::metrics::RunMetrics {
    let scenario = Scenario {
        grid: grid.clone(),
        dynamic: Vec::new(),
        starts: starts.to_vec(),
        targets: targets.to_vec(),
    };
    run_and_check(config, scenario).metrics
}

/// The totals of `outcome` are the sums of its per-step metrics, and agree with its trace.
///
/// # Panics
/// At the first total that does not add up.
pub fn assert_metrics_add_up(config: &Config, robots: usize, outcome: &RunOutcome) {
    let m = &outcome.metrics;
    let steps = &outcome.per_step;
    let sum = |f: fn(&rhoplan::metrics::StepMetrics) -> u32| -> u64 {
        steps.iter().map(|s| u64::from(f(s))).sum()
    };
    assert_eq!(m.steps, config.scenario.steps, "steps");
    assert_eq!(steps.len(), config.scenario.steps as usize, "per-step rows");
    assert_eq!(m.robots as usize, robots, "robots");
    assert_eq!(m.cs, sum(|s| s.cs), "cs");
    assert_eq!(m.cf, sum(|s| s.cf), "cf");
    assert_eq!(m.collisions_found, sum(|s| s.collisions_found), "found");
    assert_eq!(
        m.collisions_repeated,
        sum(|s| s.collisions_repeated),
        "repeated"
    );
    assert_eq!(
        m.collisions_unresolved,
        sum(|s| s.collisions_unresolved),
        "unresolved"
    );
    assert_eq!(m.replans, sum(|s| s.replans), "replans");
    assert_eq!(m.no_path, sum(|s| s.no_path), "no path");
    assert_eq!(m.safety_waits, sum(|s| s.safety_waits), "safety waits");
    assert_eq!(m.diversions, sum(|s| s.diversions), "diversions");
    if config.motion == MotionSettings::Hold {
        assert_eq!(m.diversions, 0, "hold diverts nobody");
    }
    assert_eq!(
        m.executed_collisions,
        sum(|s| s.executed_collisions),
        "executed collisions"
    );
    assert_eq!(m.sum_of_path_lengths, sum(|s| s.moves), "path lengths");
    assert_eq!(
        m.tasks_finished,
        sum(|s| s.tasks_finished),
        "tasks finished"
    );
    match config.tasks {
        Tasks::Once => assert!(m.tasks_finished == 0 && m.throughput.is_none(), "{m:?}"),
        Tasks::Lifelong => {
            let expected = m.tasks_finished as f64 / f64::from(config.scenario.steps.max(1));
            assert_eq!(m.throughput, Some(expected), "throughput");
        }
    }
    assert!(
        m.detours + m.space_time_replans + m.failed_resolutions == m.cs,
        "every cs is a detour, a replan or a failure: {m:?}"
    );
    for s in steps {
        assert!(s.collisions_repeated <= s.collisions_found, "step {}", s.t);
        assert!(s.arrived as usize <= robots, "step {}", s.t);
        assert!(
            s.cs as usize
                <= config
                    .avoidance
                    .as_ref()
                    .map_or(1, |a| a.max_calls_per_robot) as usize
                    * robots.max(1)
        );
    }
    assert_eq!(m.arrived as usize + m.not_arrived.len(), robots, "arrivals");
    assert_eq!(
        steps.last().map(|s| s.arrived),
        Some(m.arrived),
        "last step's arrivals"
    );
    assert!(m.sum_of_costs <= robots as u64 * u64::from(config.scenario.steps));
    if let Some(trace) = &outcome.trace {
        assert_eq!(trace.steps.len(), steps.len(), "trace steps");
        assert_eq!(trace.robots.len(), robots, "trace robots");
        for (t, s) in trace.steps.iter().zip(steps) {
            assert_eq!(t.cs, Some(u64::from(s.cs)), "trace cs of step {}", s.t);
            assert_eq!(t.cf, Some(u64::from(s.cf)), "trace cf of step {}", s.t);
            assert_eq!(t.added.len() as u32, s.changed_obstacles, "step {}", s.t);
            assert_eq!(t.safety_waits.len() as u32, s.safety_waits, "step {}", s.t);
            assert_eq!(t.diversions.len() as u32, s.diversions, "step {}", s.t);
            assert_eq!(t.replans.len() as u32, s.replans, "step {}", s.t);
            assert_eq!(
                t.collisions.len() as u32,
                s.collisions_found,
                "step {}",
                s.t
            );
            assert_eq!(t.plans.is_some(), config.record_plans, "step {}", s.t);
            assert_eq!(t.tasks.len() as u32, s.tasks_finished, "step {}", s.t);
        }
        // From the executed motion alone: a robot listed as held back stayed on its cell,
        // one listed as diverted moved, and none is both.
        let mut before: Vec<_> = trace.robots.iter().map(|r| r.start).collect();
        for t in &trace.steps {
            for &k in &t.safety_waits {
                let k = k as usize;
                assert_eq!(t.positions[k], before[k], "held robot {k} at step {}", t.t);
            }
            for &k in &t.diversions {
                let k = k as usize;
                assert_ne!(
                    t.positions[k], before[k],
                    "diverted robot {k} at step {}",
                    t.t
                );
            }
            before.clone_from(&t.positions);
        }
    }
}
