//! The motion layer `joint` end to end: a joint plan kept online. On small maps built to be
//! hard for robots that plan alone (a corridor swap, a dead end whose targets must be entered
//! in order, a full ring that must rotate, a 2×2 block whose robots go to the opposite corner)
//! and in dense crowds (40 % and more of the free cells), every robot arrives wherever a plan
//! exists; every run's trace passes the independent validator (so the executed motion never
//! meets), on a map that does not change the executed cost is at most the first plan's (the
//! refinement never costs more), and the thread count changes nothing.

use rhoplan::config::{Config, JointWindow, MotionSettings, Settings};
use rhoplan::map::formats::parse_text_grid;
use rhoplan::map::{Cell, Grid, DEFAULT_MAX_CELLS};
use rhoplan::metrics::RunMetrics;
use rhoplan::motion::Motion;
use rhoplan::scenario::{rng, Scenario, Stream};
use rhoplan_testkit::fuzz::{run_and_check, run_on};

/// A map from rows of `.` (free) and `#` (wall).
fn grid(rows: &[&str]) -> Grid {
    parse_text_grid(&rows.join("\n"), DEFAULT_MAX_CELLS).expect("a map")
}

fn joint(robots: usize, steps: u32, change_rate: f64) -> Config {
    Settings {
        robots,
        steps,
        change_rate,
        motion: Motion::Joint,
        ..Settings::default()
    }
    .config()
    .unwrap()
}

/// Every robot home, and on a static map, as the joint plan said (no collision found, none
/// avoided, no robot stopped or moved off its path by PIBT).
fn assert_planned_and_home(m: &RunMetrics, what: &str) {
    assert_eq!(m.arrived, m.robots, "{what}: not home {:?}", m.not_arrived);
    assert_eq!(
        (m.collisions_found, m.cs, m.safety_waits, m.diversions),
        (0, 0, 0, 0),
        "{what}: {m:?}"
    );
}

#[test]
fn a_corridor_swap_goes_through_the_side_pocket() {
    let g = grid(&["#.###", "....."]);
    let (a, b) = (g.cell(0, 1), g.cell(4, 1));
    let m = run_on(&joint(2, 30, 0.0), &g, &[a, b], &[b, a]);
    assert_planned_and_home(&m, "swap");
    // One of them steps into the pocket: the pair needs more than the four steps of each.
    assert!(m.makespan.is_some_and(|t| t > 4), "{m:?}");
}

#[test]
fn a_dead_end_is_filled_from_its_far_end() {
    // Four targets in a one-cell dead end below the corridor; the robot bound for the
    // deepest comes last along the corridor, so the others must leave room for it.
    let g = grid(&["........", "###.####", "###.####", "###.####", "###.####"]);
    let deep: Vec<Cell> = (1..=4).map(|y| g.cell(3, y)).collect();
    let starts = [g.cell(0, 0), g.cell(1, 0), g.cell(6, 0), g.cell(7, 0)];
    // Robot 3 (farthest right) is bound for the deepest cell, robot 0 for the shallowest.
    let targets = [deep[0], deep[1], deep[2], deep[3]];
    let m = run_on(&joint(4, 60, 0.0), &g, &starts, &targets);
    assert_planned_and_home(&m, "dead end");
}

/// A MovingAI map and scenario (the files' texts): the map, the starts and the goals.
fn movingai(map: &str, scen: &str) -> (rhoplan::map::Grid, Vec<Cell>, Vec<Cell>) {
    let g = rhoplan::map::formats::parse_movingai_map(map, DEFAULT_MAX_CELLS).expect("the map");
    let scen = rhoplan::map::formats::parse_scen(scen).expect("the scenario");
    let starts = scen.iter().map(|e| g.cell_at(e.start).unwrap()).collect();
    let targets = scen.iter().map(|e| g.cell_at(e.goal).unwrap()).collect();
    (g, starts, targets)
}

#[test]
fn robots_that_take_turns_at_their_targets_are_searched_as_a_crowd() {
    // The POGEMA benchmark's maze 7 with 48 agents: two robots end up side by side in a
    // corridor, each bound for the other's cell. Each in turn reaches its target and is
    // pushed off it by the other's plan, so neither stays off its target for long: only the
    // crowd's watch (no robot closer than ever, no more of them home) calls LaCAM's search.
    let (g, starts, targets) = movingai(
        include_str!("../../../../tests/data/maps/pogema-mazes-007.map"),
        include_str!("../../../../tests/data/maps/pogema-mazes-007-48.scen"),
    );
    let m = run_on(&joint(48, 300, 0.0), &g, &starts, &targets);
    assert_eq!(m.arrived, 48, "not home {:?}", m.not_arrived);
}

#[test]
fn two_robots_that_must_pass_in_a_long_corridor_swap_at_its_junction() {
    // The POGEMA benchmark's Milan_0_256_12 with 64 agents: robots 34 and 48 must pass each
    // other in a diagonal corridor one cell wide. Without PIBT's swap, LaCAM's search of the
    // crowd ran out of 4 million nodes and the run ended 62/64 at step 256 (LaCAM's published
    // makespan there: 141, the lower bound).
    let (g, starts, targets) = movingai(
        include_str!("../../../../tests/data/maps/pogema-milan-0-256-12.map"),
        include_str!("../../../../tests/data/maps/pogema-milan-0-256-12-64.scen"),
    );
    let m = run_on(&joint(64, 256, 0.0), &g, &starts, &targets);
    assert_eq!(m.arrived, 64, "not home {:?}", m.not_arrived);
    assert!(m.makespan.is_some_and(|t| t <= 150), "{:?}", m.makespan);
}

#[test]
fn a_full_ring_rotates() {
    // Eight robots on the eight cells around a wall, each bound for the next cell: the whole
    // ring moves at once (a robot may follow another into the cell it leaves).
    let g = grid(&["...", ".#.", "..."]);
    let ring: Vec<Cell> = [
        (0, 0),
        (1, 0),
        (2, 0),
        (2, 1),
        (2, 2),
        (1, 2),
        (0, 2),
        (0, 1),
    ]
    .iter()
    .map(|&(x, y)| g.cell(x, y))
    .collect();
    for shift in [1, 3] {
        let targets: Vec<Cell> = (0..8).map(|i| ring[(i + shift) % 8]).collect();
        let m = run_on(&joint(8, 40, 0.0), &g, &ring, &targets);
        assert_planned_and_home(&m, &format!("ring, shift {shift}"));
    }
}

#[test]
fn a_two_by_two_block_goes_to_the_opposite_corners() {
    // Four robots filling a 2×2 map, each bound for the opposite corner: only rotations move.
    let g = grid(&["..", ".."]);
    let cells = [g.cell(0, 0), g.cell(1, 0), g.cell(1, 1), g.cell(0, 1)];
    let targets = [cells[2], cells[3], cells[0], cells[1]];
    let m = run_on(&joint(4, 20, 0.0), &g, &cells, &targets);
    assert_planned_and_home(&m, "2×2");
    assert_eq!(m.makespan, Some(2), "two quarter turns");
}

/// A generated map of `side`² with α = 20 % and a crowd of `share` % of its largest area's
/// cells, ω as given (30 % of the walls dynamic, the map kept connected).
fn crowd(seed: u64, side: u32, share: f64, change_rate: f64) -> (Config, Scenario) {
    let probe = Settings {
        width: side,
        height: side,
        obstacle_share: 20.0,
        seed,
        ..Settings::default()
    }
    .config()
    .unwrap();
    let map = rhoplan::map::generate(
        u64::from(side),
        u64::from(side),
        20.0,
        DEFAULT_MAX_CELLS,
        &mut rng(seed, Stream::Map),
    )
    .expect("a map");
    let free = map.largest_component().len();
    let robots = ((free as f64 * share / 100.0) as usize).max(2);
    let config = Settings {
        robots,
        steps: 300,
        change_rate,
        dynamic_share: 30.0,
        keep_connected: change_rate > 0.0,
        motion: Motion::Joint,
        refine_rounds: 200,
        ..probe.settings()
    }
    .config()
    .unwrap();
    let scenario = Scenario::from_map(map, &config, None).expect("a scenario");
    (config, scenario)
}

/// The rounds of refinement of the joint layer's first plan.
fn first_rounds(config: &Config) -> u32 {
    match &config.motion {
        MotionSettings::Joint(layer) => layer.first_refine_rounds,
        _ => 0,
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 13 s unoptimised")]
fn dense_crowds_all_arrive_on_static_and_changing_maps() {
    for seed in 0..6 {
        for share in [40.0, 45.0] {
            let (config, scenario) = crowd(seed, 10, share, 0.0);
            let m = run_and_check(&config, scenario).metrics;
            assert_eq!(
                m.arrived, m.robots,
                "seed {seed}, {share} %: not home {:?}",
                m.not_arrived
            );
            let plan = m.joint_plan.expect("the first plan's report");
            assert!(m.sum_of_costs <= plan.final_cost, "seed {seed}: {m:?}");
            assert!(
                (plan.improved_rounds.max(1)..=first_rounds(&config)).contains(&plan.rounds),
                "seed {seed}: rounds run {plan:?}"
            );
        }
        let (config, scenario) = crowd(seed, 16, 20.0, 1.0);
        let m = run_and_check(&config, scenario).metrics;
        assert_eq!(
            m.arrived, m.robots,
            "seed {seed}, changing: {:?}",
            m.not_arrived
        );
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 6 s unoptimised")]
fn refinement_at_each_step_never_costs_more_on_a_static_map() {
    let mut lower = 0;
    for seed in 0..5 {
        let (config, scenario) = crowd(seed, 16, 25.0, 0.0);
        let without = Settings {
            refine_work: 0,
            ..config.clone().settings()
        }
        .config()
        .unwrap();
        let a = run_and_check(&config, scenario.clone()).metrics;
        let b = run_and_check(&without, scenario).metrics;
        assert_eq!(b.sum_of_costs, b.joint_plan.expect("a report").final_cost);
        assert!(a.sum_of_costs <= b.sum_of_costs, "seed {seed}: {a:?} {b:?}");
        lower += u32::from(a.sum_of_costs < b.sum_of_costs);
    }
    assert!(lower >= 1, "the refinement at each step lowered no cost");
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 3 s unoptimised")]
fn a_changing_map_is_the_same_on_one_thread_as_on_two() {
    let (config, scenario) = crowd(3, 24, 20.0, 2.0);
    for wait_for_obstacles in [false, true] {
        let config = Settings {
            wait_for_obstacles,
            ..config.clone().settings()
        }
        .config()
        .unwrap();
        let on = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("a pool")
                .install(|| run_and_check(&config, scenario.clone()))
        };
        let (one, two) = (on(1), on(2));
        assert_eq!(one.metrics, two.metrics, "waiting {wait_for_obstacles}");
        assert_eq!(one.per_step, two.per_step);
        assert_eq!(one.trace, two.trace);
        assert!(one.metrics.replans > 0, "the map's changes made no repair");
    }
}

#[test]
fn a_walled_off_target_is_a_robot_with_no_path_and_the_others_arrive() {
    // Robot 1's target lies behind a wall: it has no path and waits; the others arrive.
    let g = grid(&["....#.", "....#."]);
    let starts = [g.cell(0, 0), g.cell(1, 0), g.cell(2, 0)];
    let targets = [g.cell(3, 1), g.cell(5, 0), g.cell(0, 1)];
    let config = joint(3, 30, 0.0);
    let scenario = Scenario {
        grid: g,
        dynamic: Vec::new(),
        starts: starts.to_vec(),
        targets: targets.to_vec(),
    };
    let outcome = run_and_check(&config, scenario);
    assert_eq!(outcome.metrics.not_arrived, vec![1]);
    assert_eq!(
        outcome.metrics.no_path, 30,
        "robot 1 has no path at every step"
    );
}

#[test]
fn a_run_shorter_than_the_paths_plans_every_robot_past_its_end() {
    // 30 robots across a 24² map, a run of 3 steps: each path is longer than the run, and
    // each robot is planned together with the others all the same (a short look at a large
    // crowd plans it as the long run would), on a static map and on a changing one.
    for change_rate in [0.0, 1.0] {
        let (mut config, scenario) = crowd(3, 24, 8.0, change_rate);
        config.scenario.steps = 3;
        let longest = scenario
            .starts
            .iter()
            .zip(&scenario.targets)
            .map(|(&s, &t)| scenario.grid.manhattan(s, t))
            .max()
            .expect("robots");
        assert!(longest > 3, "paths longer than the run");
        let m = run_and_check(&config, scenario).metrics;
        let plan = m.joint_plan.expect("the first plan's report");
        assert_eq!(plan.planned, m.robots, "ω {change_rate}: planned {plan:?}");
        assert!(plan.final_cost > 3 * u64::from(m.robots) / 2, "{plan:?}");
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 19 s unoptimised")]
fn on_a_large_changing_map_repairs_rejoin_their_old_paths_and_all_arrive() {
    // 96² with every wall dynamic and a window of 8 steps: a repair's ball (the window and
    // its slack) is small beside the map, so repairs rejoin the old paths past the window
    // instead of planning the whole way. The trace passes the validator (no executed
    // collision, every move legal on the map of its step) and every robot arrives.
    for seed in 0..3 {
        let (mut config, scenario) = crowd(seed, 96, 1.0, 2.0);
        config.environment.dynamic_share = 100.0;
        if let MotionSettings::Joint(layer) = &mut config.motion {
            layer.window = JointWindow::Steps(8);
        }
        config.scenario.steps = 600;
        let scenario = Scenario::from_map(scenario.grid, &config, None).expect("a scenario");
        let m = run_and_check(&config, scenario).metrics;
        assert_eq!(m.arrived, m.robots, "seed {seed}: {:?}", m.not_arrived);
        assert!(
            m.joint_rejoined > 0 && m.joint_rejoined <= m.joint_repairs,
            "seed {seed}: {} of {} repairs rejoined",
            m.joint_rejoined,
            m.joint_repairs
        );
    }
}

/// warehouse-10-20-10-2-1 with the first `robots` of its scenario, ω = 1 % (30 % of the
/// shelves dynamic, the map kept connected), the `scale` profile, with or without waiting
/// for moving obstacles: the run's totals (its trace checked by the validator).
fn changing_warehouse(robots: usize, seed: u64, wait_for_obstacles: bool) -> RunMetrics {
    let map = include_str!("../../../../tests/data/maps/warehouse-10-20-10-2-1.map");
    let scen = include_str!("../../../../tests/data/maps/warehouse-10-20-10-2-1-gen-1-500.scen");
    let grid = rhoplan::map::formats::parse_movingai_map(map, DEFAULT_MAX_CELLS).expect("a map");
    let pairs: Vec<_> = rhoplan::map::formats::parse_scen(scen)
        .expect("a scenario")
        .iter()
        .map(|e| (e.start, e.goal))
        .collect();
    let config = Settings {
        robots,
        steps: 1000,
        change_rate: 1.0,
        dynamic_share: 30.0,
        keep_connected: true,
        seed,
        wait_for_obstacles,
        ..rhoplan::config::Profile::Scale.apply(Settings::default())
    }
    .config()
    .unwrap();
    let scenario = Scenario::from_map(grid, &config, Some(&pairs)).expect("a scenario");
    run_and_check(&config, scenario).metrics
}

#[test]
fn robots_that_wait_for_moving_obstacles_arrive_and_never_meet() {
    // On small changing maps the runs differ with the option (it is in effect), every
    // robot arrives and every trace passes the validator.
    let mut differ = 0;
    for seed in 0..3 {
        let (config, scenario) = crowd(seed, 16, 20.0, 1.0);
        let waiting = Settings {
            wait_for_obstacles: true,
            ..config.clone().settings()
        }
        .config()
        .unwrap();
        let a = run_and_check(&waiting, scenario.clone()).metrics;
        let b = run_and_check(&config, scenario).metrics;
        assert_eq!(a.arrived, a.robots, "seed {seed}: {:?}", a.not_arrived);
        differ += usize::from(a != b);
    }
    assert!(differ > 0, "waiting for obstacles changed no run");
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 20 s unoptimised")]
fn waiting_for_moving_obstacles_beats_the_detours_in_a_changing_warehouse() {
    // Where moving shelves close one-wide aisles, waiting for one to move is often shorter
    // than the way round the block: over three seeds, 20 robots come home sooner in sum
    // (measured 12,415 against 15,065 steps) and every one arrives.
    let (mut waiting, mut detouring) = (0, 0);
    for seed in 1..=3 {
        let a = changing_warehouse(20, seed, true);
        let b = changing_warehouse(20, seed, false);
        assert_eq!(a.arrived, a.robots, "seed {seed}: {:?}", a.not_arrived);
        waiting += a.sum_of_costs;
        detouring += b.sum_of_costs;
    }
    assert!(waiting < detouring, "{waiting} against {detouring}");
}
