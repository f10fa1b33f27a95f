//! The motion layer `pibt` (issue 15) end to end: the simulator with `motion = "pibt"` on the
//! small cases where the safety check `hold` jams — a head-on meeting in a corridor with a side
//! pocket, a full cycle of robots, a 2×2 block, a robot walled in — and dense random crowds on
//! small dynamic maps. Every run's trace passes the independent validator, no collision is
//! executed, every path starts where its robot stands, and the collision search's known set
//! stays that of the paths (a brute force). The small cases are solved under `hold` too (the
//! avoidance finds the detours there): they check that `pibt` keeps them solved and safe. Where
//! the layer matters — a crowd that jams under `hold` — the peers' instance random-32-32-20
//! with 200 agents shows it.

use std::collections::BTreeSet;

use proptest::prelude::*;
use rhoplan::config::{Config, Settings};
use rhoplan::environment::ChangeMode;
use rhoplan::map::formats::{parse_movingai_map, parse_scen};
use rhoplan::map::{Cell, Grid, DEFAULT_MAX_CELLS};
use rhoplan::motion::Motion;
use rhoplan::planning::PlannerKind;
use rhoplan::range::RangePolicy;
use rhoplan::scenario::{rng, Scenario, Stream};
use rhoplan::simulation::{RunOutcome, Simulation};
use rhoplan_testkit::fuzz::run_and_check;
use rhoplan_testkit::proptest_config;

use super::properties::{brute_force, key, Key};

/// A static map from rows of `.` (free) and `#` (wall).
fn grid_of(rows: &[&str]) -> Grid {
    let mut g = Grid::new(rows[0].len() as u64, rows.len() as u64).unwrap();
    for (y, row) in rows.iter().enumerate() {
        for (x, ch) in row.chars().enumerate() {
            g.set_blocked(g.cell(x as u32, y as u32), ch == '#');
        }
    }
    g
}

fn config(motion: Motion, robots: usize, steps: u32) -> Config {
    Settings {
        robots,
        steps,
        change_rate: 0.0,
        motion,
        ..Settings::default()
    }
    .config()
    .unwrap()
}

/// Run `starts → targets` on the static `grid` with every check of the fuzz harness (the
/// validator, no executed collision, metrics that add up).
fn run_static(grid: &Grid, starts: Vec<Cell>, targets: Vec<Cell>, c: &Config) -> RunOutcome {
    let scenario = Scenario {
        grid: grid.clone(),
        dynamic: Vec::new(),
        starts,
        targets,
    };
    run_and_check(c, scenario)
}

#[test]
fn corridor_swap_with_a_side_pocket() {
    // Two robots head-on in a 1-wide corridor; one cell of pocket below its middle.
    let g = grid_of(&[".......", "###.###"]);
    let (starts, targets) = (vec![0, 6], vec![6, 0]);
    let pibt = run_static(
        &g,
        starts.clone(),
        targets.clone(),
        &config(Motion::Pibt, 2, 40),
    );
    assert_eq!(pibt.metrics.arrived, 2, "{:?}", pibt.metrics);
    let hold = run_static(&g, starts, targets, &config(Motion::Hold, 2, 40));
    assert_eq!(hold.metrics.executed_collisions, 0);
}

#[test]
fn a_full_cycle_of_robots_rotates() {
    // A ring of 8 cells round a wall, every cell taken: each robot's target is 3 cells on.
    let g = grid_of(&["...", ".#.", "..."]);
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
    let targets = (0..8).map(|i| ring[(i + 3) % 8]).collect();
    let out = run_static(&g, ring, targets, &config(Motion::Pibt, 8, 60));
    assert_eq!(out.metrics.arrived, 8, "{:?}", out.metrics);
}

#[test]
fn a_two_by_two_block_rotates() {
    // Four robots in a 2×2 block in a 4×4 room, each bound for the next cell clockwise.
    let g = Grid::new(4, 4).unwrap();
    let block = vec![g.cell(1, 1), g.cell(2, 1), g.cell(2, 2), g.cell(1, 2)];
    let targets = (0..4).map(|i| block[(i + 1) % 4]).collect();
    let out = run_static(&g, block, targets, &config(Motion::Pibt, 4, 40));
    assert_eq!(out.metrics.arrived, 4, "{:?}", out.metrics);
}

#[test]
fn a_two_by_two_room_full_of_robots_rotates() {
    // The whole map is the block: the four must rotate as one cycle.
    let g = Grid::new(2, 2).unwrap();
    let block = vec![0, 1, 3, 2];
    let targets = vec![3, 2, 0, 1];
    let out = run_static(&g, block, targets, &config(Motion::Pibt, 4, 40));
    assert_eq!(out.metrics.arrived, 4, "{:?}", out.metrics);
}

#[test]
fn a_walled_in_robot_stays_and_the_others_arrive() {
    // Robot 0 is walled in top left (static walls); its target lies outside.
    let g = grid_of(&[".#......", "##......", "........", "........"]);
    let starts = vec![g.cell(0, 0), g.cell(2, 0), g.cell(7, 3), g.cell(3, 2)];
    let targets = vec![g.cell(5, 2), g.cell(7, 0), g.cell(2, 3), g.cell(6, 1)];
    let out = run_static(&g, starts.clone(), targets, &config(Motion::Pibt, 4, 40));
    assert_eq!(out.metrics.not_arrived, vec![0], "{:?}", out.metrics);
    let trace = out.trace.expect("a trace");
    let last = trace.steps.last().expect("steps");
    assert_eq!(last.positions[0], [0, 0], "the walled-in robot never moved");
}

/// A crowd of `share` of the free cells (as far as 2n cells of the largest area allow).
fn crowd(config: Config, share: f64) -> Config {
    let grid = rhoplan::map::generate(
        u64::from(config.scenario.width),
        u64::from(config.scenario.height),
        config.scenario.obstacle_share,
        DEFAULT_MAX_CELLS,
        &mut rng(config.scenario.seed, Stream::Map),
    )
    .expect("a small map");
    let free = grid.len() - grid.obstacle_count();
    let room = grid.largest_component().len() / 2;
    let robots = ((share * free as f64).ceil() as usize).clamp(2, room.max(2));
    Settings {
        robots,
        ..config.settings()
    }
    .config()
    .unwrap()
}

fn crowd_config() -> impl Strategy<Value = Config> {
    (
        (6u32..=14, 6u32..=14, 0.0..=30.0f64),
        0.1..=0.5f64,
        prop_oneof![Just(0.0), 0.0..=20.0f64],
        prop::sample::select(vec![ChangeMode::Move, ChangeMode::Teleport]),
        prop::sample::select(vec!["none", "adaptive", "window:adaptive", "fixed:2"]),
        prop::sample::select(vec![PlannerKind::Bfs, PlannerKind::AStar]),
        any::<u64>(),
    )
        .prop_map(
            |(
                (width, height, obstacle_share),
                share,
                change_rate,
                change_mode,
                policy,
                planner,
                seed,
            )| {
                let policy: RangePolicy = policy.parse().expect("a policy");
                crowd(
                    Settings {
                        width,
                        height,
                        obstacle_share,
                        change_rate,
                        change_mode,
                        policy,
                        planner,
                        seed,
                        steps: 60,
                        motion: Motion::Pibt,
                        ..Settings::default()
                    }
                    .config()
                    .unwrap(),
                    share,
                )
            },
        )
}

proptest! {
    #![proptest_config(proptest_config(32))]

    /// Dense crowds on small random maps, ω 0–20 %: every trace validates (no executed
    /// collision, no move onto an obstacle, no long move), the metrics add up.
    #[test]
    #[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
    fn dense_crowds_run_collision_free(config in crowd_config()) {
        let Ok(scenario) = Scenario::generate(&config) else { return Ok(()) };
        let out = run_and_check(&config, scenario);
        prop_assert_eq!(out.metrics.executed_collisions, 0);
    }

    /// The bookkeeping stays exact under pibt: after every step each robot's path is on the
    /// robot's cell, and after a step that diverted nobody the known collisions are exactly
    /// those of the current paths.
    #[test]
    fn paths_and_known_collisions_stay_exact(config in crowd_config()) {
        let Ok(scenario) = Scenario::generate(&config) else { return Ok(()) };
        let mut sim = Simulation::new(&config, scenario).expect("a valid config");
        for _ in 0..config.scenario.steps {
            let m = sim.step();
            let now = sim.time();
            for (k, (p, &c)) in sim.paths().iter().zip(sim.positions()).enumerate() {
                prop_assert_eq!(p.at(now), c, "robot {} at step {}", k, now);
                prop_assert!(p.start() <= now, "robot {}", k);
            }
            if m.safety_waits > 0 || m.diversions > 0 {
                continue;
            }
            let known: BTreeSet<Key> = sim.known_collisions().map(key).collect();
            prop_assert_eq!(&known, &brute_force(sim.paths(), now - 1), "step {}", m.t);
        }
    }
}

proptest! {
    #![proptest_config(proptest_config(24))]

    /// The scale settings (a time window, the bounded search, a replanning horizon) with a
    /// short index horizon, 1–8 steps past now, under both motion layers: dense crowds still
    /// run collision-free, the validator and the harness's checks pass.
    #[test]
    fn short_index_horizons_keep_crowds_collision_free(
        config in crowd_config(),
        horizon in 1u32..=8,
        window in 1u32..=6,
        lacam in any::<bool>(),
    ) {
        let config = Settings {
            policy: format!("window:{window}").parse().expect("a policy"),
            bounded_search: true,
            replan_horizon: Some(8),
            index_horizon: Some(horizon),
            motion: if lacam { Motion::Lacam } else { Motion::Pibt },
            ..config.settings()}.config().unwrap();
        prop_assert_eq!(config.search.index_horizon, Some(horizon));
        let Ok(scenario) = Scenario::generate(&config) else { return Ok(()) };
        let out = run_and_check(&config, scenario);
        prop_assert_eq!(out.metrics.executed_collisions, 0);
    }
}

#[test]
fn pibt_runs_are_deterministic_whatever_the_thread_count() {
    let config = crowd(
        Settings {
            width: 12,
            height: 12,
            obstacle_share: 15.0,
            change_rate: 10.0,
            steps: 80,
            motion: Motion::Pibt,
            ..Settings::default()
        }
        .config()
        .unwrap(),
        0.4,
    );
    let run_on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a pool");
        pool.install(|| {
            let scenario = Scenario::generate(&config).expect("a crowd that fits");
            let out = Simulation::new(&config, scenario)
                .expect("valid")
                .with_trace()
                .run();
            serde_json::to_string(&out.trace).expect("json")
        })
    };
    assert_eq!(run_on(1), run_on(2));
}

/// The peers' instance random-32-32-20 (`tests/data/maps/random-32-32-20-gen-1.scen`), its
/// first 200 agents, ω = 0, with the settings for large maps (A*, a time window, the
/// replanning horizon, the bounded search): under `hold` the crowd jams (193 of 200 arrive);
/// under `pibt` all arrive, with no executed collision.
#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 4 s unoptimised")]
fn random_32_32_20_with_200_agents_all_arrive_under_pibt_not_under_hold() {
    let grid = parse_movingai_map(
        include_str!("../../../../tests/data/maps/random-32-32-20.map"),
        DEFAULT_MAX_CELLS,
    )
    .expect("the map");
    let entries = parse_scen(include_str!(
        "../../../../tests/data/maps/random-32-32-20-gen-1.scen"
    ))
    .expect("the scenario");
    let pairs: Vec<_> = entries
        .iter()
        .take(200)
        .map(|e| (e.start, e.goal))
        .collect();
    let run = |motion: Motion| {
        let config = Settings {
            robots: 200,
            steps: 300,
            change_rate: 0.0,
            planner: PlannerKind::AStar,
            policy: "window:adaptive".parse().expect("a policy"),
            replan_horizon: Some(16),
            bounded_search: true,
            motion,
            ..Settings::default()
        }
        .config()
        .unwrap();
        let scenario =
            Scenario::from_map(grid.clone(), &config, Some(&pairs)).expect("the instance");
        run_and_check(&config, scenario).metrics
    };
    let pibt = run(Motion::Pibt);
    assert_eq!(pibt.arrived, 200, "not arrived: {:?}", pibt.not_arrived);
    assert_eq!(pibt.executed_collisions, 0);
    let hold = run(Motion::Hold);
    assert!(hold.arrived < 200, "hold jams here: {hold:?}");
}

/// `space_time_replan = false`: the avoidance function stops at the local detours (no full
/// space-time replan is ever counted), the collisions it leaves go to the motion layer, and
/// the run stays valid and collision-free; with the default the same crowd does use replans.
#[test]
fn without_space_time_replans_the_motion_layer_takes_the_rest() {
    for space_time_replan in [true, false] {
        let c = Settings {
            robots: 150,
            steps: 120,
            change_rate: 1.0,
            motion: Motion::Pibt,
            space_time_replan,
            ..Settings::default()
        }
        .config()
        .unwrap();
        let out = run_and_check(&c, Scenario::generate(&c).unwrap());
        let m = &out.metrics;
        if space_time_replan {
            assert!(m.space_time_replans > 0, "{m:?}");
        } else {
            assert_eq!(m.space_time_replans, 0, "{m:?}");
            assert!(m.detours > 0 && m.arrived > 100, "{m:?}");
        }
    }
}
