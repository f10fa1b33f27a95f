//! The simulator's invariants at scale (issue 5): dense crowds (robots on at least 30 % of the
//! free cells), ω up to 100 %, long runs of 300 steps and more, every range policy and change
//! mode, under both motion layers (the safety check and PIBT). Every executed trace must pass `validation::validate`, no collision may be executed,
//! every step's avoidance calls stay within the budget `max_calls_per_robot × n`, and the
//! metrics must add up (per-step sums = totals, and the trace agrees with both).
//!
//! The checks are those of the fuzz target `simulation` (`rhoplan_testkit::fuzz`).
//! The whole file runs in well under a minute at the test profile's opt-level 2; the proptest
//! runs 24 cases by default, `PROPTEST_CASES=N` overrides the count.

use rhoplan_testkit::fuzz as harness;

use proptest::prelude::*;
use rhoplan::avoidance::YieldRule;
use rhoplan::config::{Config, Settings};
use rhoplan::environment::ChangeMode;
use rhoplan::map::{generate, DEFAULT_MAX_CELLS};
use rhoplan::motion::Motion;
use rhoplan::planning::PlannerKind;
use rhoplan::range::RangePolicy;
use rhoplan::scenario::{rng, Scenario, Stream};
use rhoplan_testkit::proptest_config;

/// Every form of range policy.
const POLICIES: [&str; 10] = [
    "none",
    "fixed:1",
    "fixed:3",
    "adaptive",
    "adaptive:oracle",
    "window:1",
    "window:8",
    "window:adaptive",
    "window:adaptive:oracle",
    "fixed:1000",
];

/// Every change mode.
const MODES: [ChangeMode; 3] = [ChangeMode::Move, ChangeMode::Teleport, ChangeMode::Mixed];

/// `config` with its robot count set to `crowd` (a share) of the free cells of its generated
/// map, as far as the largest free area allows (2n cells); `None` when that is below 30 %.
fn crowded(config: Config, crowd: f64) -> Option<Config> {
    let grid = generate(
        u64::from(config.scenario.width),
        u64::from(config.scenario.height),
        config.scenario.obstacle_share,
        DEFAULT_MAX_CELLS,
        &mut rng(config.scenario.seed, Stream::Map),
    )
    .expect("a small map");
    let free = grid.len() - grid.obstacle_count();
    let room = grid.largest_component().len() / 2;
    let robots = ((crowd * free as f64).ceil() as usize).min(room);
    (robots as f64 >= 0.3 * free as f64).then_some(
        Settings {
            robots,
            ..config.settings()
        }
        .config()
        .unwrap(),
    )
}

/// Run `config` on its generated map and check every invariant; returns the outcome.
fn check(config: &Config) -> rhoplan::simulation::RunOutcome {
    let scenario = Scenario::generate(config).expect("a crowd that fits its map");
    harness::run_and_check(config, scenario)
}

#[test]
#[ignore = "long tier: about 14 s of CPU (120 dense-crowd runs)"]
fn every_policy_and_change_mode_in_a_dense_crowd() {
    let rates = [0.0, 5.0, 20.0, 60.0, 100.0];
    let mut runs = 0;
    for (p, policy) in POLICIES.iter().enumerate() {
        for (m, mode) in MODES.iter().enumerate() {
            let i = p * MODES.len() + m;
            let base = Settings {
                width: 14,
                height: 14,
                obstacle_share: 20.0,
                change_rate: rates[i % rates.len()],
                change_mode: *mode,
                policy: policy.parse().expect("a listed policy"),
                steps: 100,
                seed: 1000 + i as u64,
                planner: if i % 2 == 0 {
                    PlannerKind::Bfs
                } else {
                    PlannerKind::AStar
                },
                yield_rule: if i % 3 == 0 {
                    YieldRule::Priority
                } else {
                    YieldRule::Cheaper
                },
                ..Settings::default()
            }
            .config()
            .unwrap();
            let config = crowded(base, 0.35).expect("room for a 35 % crowd");
            // Every motion layer: the paper's safety check, PIBT, PIBT with LaCAM's search, and
            // the joint plan.
            for motion in [Motion::Hold, Motion::Pibt, Motion::Lacam, Motion::Joint] {
                check(
                    &Settings {
                        motion,
                        ..config.clone().settings()
                    }
                    .config()
                    .unwrap(),
                );
                runs += 1;
            }
        }
    }
    assert_eq!(runs, 4 * POLICIES.len() * MODES.len());
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 9 s unoptimised")]
fn long_runs_at_high_change_rates_stay_valid() {
    for (seed, change_rate, mode, policy, steps) in [
        (7, 100.0, ChangeMode::Teleport, "adaptive", 400),
        (8, 50.0, ChangeMode::Mixed, "none", 320),
        (9, 10.0, ChangeMode::Move, "window:adaptive", 300),
    ] {
        let base = Settings {
            width: 20,
            height: 20,
            obstacle_share: 25.0,
            change_rate,
            change_mode: mode,
            policy: policy.parse().expect("a policy"),
            steps,
            seed,
            ..Settings::default()
        }
        .config()
        .unwrap();
        let config = crowded(base, 0.30).expect("room for a 30 % crowd");
        let outcome = check(&config);
        assert_eq!(outcome.per_step.len(), steps as usize);
    }
}

#[test]
fn the_fullest_crowd_and_the_smallest_call_budget_stay_valid() {
    // 2n = the whole largest free area: every free cell there is a start or a target.
    let base = Settings {
        width: 10,
        height: 10,
        obstacle_share: 10.0,
        change_rate: 30.0,
        change_mode: ChangeMode::Mixed,
        steps: 150,
        seed: 3,
        max_calls_per_robot: 1,
        ..Settings::default()
    }
    .config()
    .unwrap();
    let config = crowded(base, 1.0).expect("a full crowd");
    let outcome = check(&config);
    let n = config.scenario.robots as u32;
    assert!(
        outcome.per_step.iter().all(|s| s.cs <= n),
        "a step spent more than its budget of n calls"
    );
}

#[test]
fn stage_one_runs_in_a_crowd_keep_their_metrics_consistent() {
    // Without resolution, robots pass through each other: the trace may hold collisions, but
    // validation must finish and the metrics still add up.
    for (i, mode) in MODES.iter().enumerate() {
        let base = Settings {
            width: 16,
            height: 16,
            obstacle_share: 25.0,
            change_rate: 40.0,
            change_mode: *mode,
            steps: 120,
            seed: 50 + i as u64,
            resolution: false,
            ..Settings::default()
        }
        .config()
        .unwrap();
        let config = crowded(base, 0.4).expect("room for a 40 % crowd");
        let outcome = check(&config);
        assert!(
            outcome.metrics.executed_collisions > 0,
            "a dense stage-1 crowd with no avoidance never collided"
        );
    }
}

/// A random dense crowd: 10–16 cells a side, α 0–30 %, robots on 30–45 % of the free cells,
/// ω 0–100, any policy, change mode, planner and yield rule, 60–120 steps.
fn dense_config() -> impl Strategy<Value = Config> {
    (
        (10u32..=16, 10u32..=16, 0.0..=30.0f64, 0.30..=0.45f64),
        prop_oneof![Just(100.0), Just(0.0), 0.0..=100.0f64],
        prop::sample::select(POLICIES.to_vec()),
        prop::sample::select(MODES.to_vec()),
        prop::sample::select(vec![PlannerKind::Bfs, PlannerKind::AStar]),
        prop::sample::select(vec![YieldRule::Cheaper, YieldRule::Priority]),
        60u32..=120,
        any::<u64>(),
        prop::sample::select(vec![
            Motion::Hold,
            Motion::Pibt,
            Motion::Lacam,
            Motion::Joint,
        ]),
    )
        .prop_filter_map(
            "no room for a 30 % crowd",
            |(
                (width, height, obstacle_share, crowd),
                change_rate,
                policy,
                mode,
                planner,
                yr,
                steps,
                seed,
                motion,
            )| {
                let policy: RangePolicy = policy.parse().expect("a listed policy");
                let base = Settings {
                    width,
                    height,
                    obstacle_share,
                    change_rate,
                    change_mode: mode,
                    policy,
                    planner,
                    yield_rule: yr,
                    steps,
                    seed,
                    motion,
                    ..Settings::default()
                }
                .config()
                .unwrap();
                crowded(base, crowd)
            },
        )
}

proptest! {
    #![proptest_config(proptest_config(24))]

    #[test]
    #[cfg_attr(debug_assertions, ignore = "long tier: about 7 s unoptimised")]
    fn dense_crowds_validate_and_add_up(config in dense_config()) {
        check(&config);
    }
}
