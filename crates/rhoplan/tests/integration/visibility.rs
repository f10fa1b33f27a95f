//! Limited visibility and communication (issue 7): the belief model reduces to the global one
//! when the radii cover the map, keeps the executed motion collision-free and deterministic at
//! small radii, and surprises a robot that cannot see a change on its way.
//!
//! The property tests run 32 cases each by default; `PROPTEST_CASES=N` overrides the count.

use proptest::prelude::*;
use rhoplan::belief::{Radius, UnseenCells};
use rhoplan::config::{Config, Settings};
use rhoplan::environment::ChangeMode;
use rhoplan::map::Grid;
use rhoplan::range::RangePolicy;
use rhoplan::scenario::Scenario;
use rhoplan::simulation::{RunOutcome, Simulation};
use rhoplan::validation::{validate, ViolationKind};
use rhoplan_testkit::proptest_config;

fn run(config: &Config) -> (RunOutcome, bool) {
    let scenario = Scenario::generate(config).expect("a valid scenario");
    let sim = Simulation::new(config, scenario)
        .expect("a valid config")
        .with_trace();
    let limited = sim.knowledge().is_some();
    (sim.run(), limited)
}

/// The trace without its header (which names the radii), as JSON.
fn steps_json(o: &RunOutcome) -> String {
    let mut trace = o.trace.clone().expect("the trace was asked for");
    trace.info = None;
    serde_json::to_string(&trace).expect("a trace serializes")
}

/// With both radii at least the map's diagonal (80 cells on the paper's 50×50 map, whose
/// diagonal is 70.7), the belief code runs and gives the global model's results bit for bit.
#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 5 s unoptimised")]
fn radii_covering_the_map_give_the_global_results() {
    let cases: Vec<(f64, &str, bool, Radius)> = vec![
        (0.0, "adaptive", true, Radius::Cells(80.0)),
        (5.0, "adaptive", true, Radius::Cells(80.0)),
        (20.0, "none", true, Radius::Cells(80.0)),
        (2.0, "fixed:1", true, Radius::Cells(80.0)),
        (10.0, "window:adaptive", true, Radius::Cells(80.0)),
        (40.0, "adaptive", true, Radius::Cells(71.0)),
        // Seeing everything, robots know every path without talking.
        (5.0, "fixed:2", true, Radius::Cells(0.0)),
        // Stage 1, observation only.
        (5.0, "none", false, Radius::Cells(80.0)),
    ];
    for (omega, policy, resolution, communication) in cases {
        for seed in [1, 7] {
            let global = Settings {
                change_rate: omega,
                policy: policy.parse().unwrap(),
                resolution,
                seed,
                steps: 100,
                record_plans: true,
                ..Settings::default()
            }
            .config()
            .unwrap();
            let limited = Settings {
                visibility: Radius::Cells(80.0),
                communication,
                ..global.clone().settings()
            }
            .config()
            .unwrap();
            let (a, a_limited) = run(&global);
            let (b, b_limited) = run(&limited);
            assert!(!a_limited && b_limited, "the belief code must run");
            let what = format!("ω {omega} {policy} resolution {resolution} seed {seed}");
            assert_eq!(a.metrics, b.metrics, "{what}");
            assert_eq!(a.per_step, b.per_step, "{what}");
            assert_eq!(steps_json(&a), steps_json(&b), "{what}");
            assert_eq!(b.metrics.surprises, 0);
        }
    }
}

/// A 10×3 corridor between static walls, with one dynamic obstacle in a pocket above the
/// corridor at x = 5: at step 1 it can only move down into the corridor, and then it wanders.
/// A robot at the west end bound for the east end cannot see it when its visibility is below
/// one cell, walks into it and is surprised; seeing it, the robot never is.
fn corridor(visibility: Radius) -> RunOutcome {
    let mut grid = Grid::new(10, 3).unwrap();
    for x in 0..10 {
        if x != 5 {
            grid.set_blocked(grid.cell(x, 0), true);
        }
        grid.set_blocked(grid.cell(x, 2), true);
    }
    let pocket = grid.cell(5, 0);
    grid.set_blocked(pocket, true);
    let scenario = Scenario {
        starts: vec![grid.cell(0, 1)],
        targets: vec![grid.cell(9, 1)],
        dynamic: vec![pocket],
        grid,
    };
    let config = Settings {
        robots: 1,
        change_rate: 100.0,
        change_mode: ChangeMode::Move,
        steps: 40,
        seed: 3,
        visibility,
        ..Settings::default()
    }
    .config()
    .unwrap();
    Simulation::new(&config, scenario)
        .unwrap()
        .with_trace()
        .run()
}

#[test]
fn a_robot_that_cannot_see_a_change_on_its_way_is_surprised() {
    let blind = corridor(Radius::Cells(0.5));
    assert!(
        blind.metrics.surprises >= 1,
        "surprises {}",
        blind.metrics.surprises
    );
    let steps = &blind.trace.as_ref().unwrap().steps;
    assert!(steps.iter().any(|s| s.surprises == vec![0]));
    assert!(validate(blind.trace.as_ref().unwrap()).is_valid());
    assert_eq!(blind.metrics.executed_collisions, 0);
    for sighted in [Radius::Global, Radius::Cells(1.0), Radius::Cells(3.0)] {
        let o = corridor(sighted);
        assert_eq!(o.metrics.surprises, 0, "{sighted}");
        assert!(validate(o.trace.as_ref().unwrap()).is_valid());
    }
}

/// Two robots in a corridor 30 cells long, seeing one cell around them: an obstacle appears
/// next to the east robot, on the west robot's path. Talking (communication 40), the west robot
/// learns of it at once and replans at step 1; alone (communication 0), it does not.
#[test]
fn a_group_shares_what_its_members_see() {
    let first_replan = |communication: Radius| {
        let mut grid = Grid::new(30, 3).unwrap();
        for x in 0..30 {
            if x != 20 {
                grid.set_blocked(grid.cell(x, 0), true);
            }
            grid.set_blocked(grid.cell(x, 2), true);
        }
        let pocket = grid.cell(20, 0);
        grid.set_blocked(pocket, true);
        let scenario = Scenario {
            // Robot 0 goes east through x = 20; robot 1 stands on its target beside it.
            starts: vec![grid.cell(0, 1), grid.cell(19, 1)],
            targets: vec![grid.cell(29, 1), grid.cell(19, 1)],
            dynamic: vec![pocket],
            grid,
        };
        let config = Settings {
            robots: 2,
            change_rate: 100.0,
            steps: 3,
            seed: 5,
            visibility: Radius::Cells(1.0),
            communication,
            record_views: true,
            ..Settings::default()
        }
        .config()
        .unwrap();
        let o = Simulation::new(&config, scenario)
            .unwrap()
            .with_trace()
            .run();
        let trace = o.trace.unwrap();
        let step1 = &trace.steps[0];
        assert_eq!(
            step1.added,
            vec![[20, 1]],
            "the obstacle comes down at step 1"
        );
        assert_eq!(
            step1.views.as_ref().unwrap()[1],
            vec![[0, 19, 19], [1, 18, 20], [2, 19, 19]]
        );
        (step1.replans.clone(), step1.groups.clone().unwrap())
    };
    assert_eq!(first_replan(Radius::Cells(40.0)), (vec![0], vec![0, 0]));
    assert_eq!(first_replan(Radius::Cells(0.0)), (vec![], vec![0, 1]));
}

fn small_limited_config() -> impl Strategy<Value = Config> {
    (
        (8u32..=20, 8u32..=20, 0.0..=30.0f64, 2usize..=10),
        prop::sample::select(vec![0.0, 1.0, 5.0, 20.0, 60.0]),
        prop::sample::select(vec![
            "none",
            "fixed:1",
            "fixed:3",
            "adaptive",
            "window:adaptive",
        ]),
        prop::sample::select(vec![0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 5.0]),
        prop::sample::select(vec![Some(0.0), Some(2.0), Some(6.0), None]),
        any::<bool>(),
        10u32..=50,
        any::<u64>(),
    )
        .prop_map(
            |((width, height, obstacle_share, robots), omega, policy, v, c, free, steps, seed)| {
                Settings {
                    width,
                    height,
                    robots,
                    obstacle_share,
                    change_rate: omega,
                    policy: policy.parse::<RangePolicy>().unwrap(),
                    visibility: Radius::Cells(v),
                    communication: c.map_or(Radius::Global, Radius::Cells),
                    unseen_cells: if free {
                        UnseenCells::Free
                    } else {
                        UnseenCells::Initial
                    },
                    record_views: true,
                    steps,
                    seed,
                    ..Settings::default()
                }
                .config()
                .unwrap()
            },
        )
}

proptest! {
    #![proptest_config(proptest_config(32))]

    /// At small radii the executed motion holds no collision, never enters an obstacle (the
    /// validator checks both), and the same seed gives the same bytes.
    #[test]
    fn small_radii_stay_collision_free_and_deterministic(config in small_limited_config()) {
        let Ok(scenario) = Scenario::generate(&config) else { return Ok(()) };
        let a = Simulation::new(&config, scenario.clone()).unwrap().with_trace().run();
        let b = Simulation::new(&config, scenario).unwrap().with_trace().run();
        let trace = a.trace.as_ref().unwrap();
        let report = validate(trace);
        prop_assert!(report.is_valid(), "{}", report);
        prop_assert_eq!(a.metrics.executed_collisions, 0);
        prop_assert_eq!(
            a.metrics.surprises,
            trace.steps.iter().map(|s| s.surprises.len() as u64).sum::<u64>()
        );
        prop_assert_eq!(
            serde_json::to_string(trace).unwrap(),
            serde_json::to_string(b.trace.as_ref().unwrap()).unwrap()
        );
        prop_assert_eq!(&a.metrics, &b.metrics);
    }

    /// Stage 1 with limited knowledge: robots pass through each other but never through an
    /// obstacle.
    #[test]
    fn stage_one_never_enters_an_obstacle(config in small_limited_config()) {
        let config = Settings { resolution: false, ..config.settings()}.config().unwrap();
        let Ok(scenario) = Scenario::generate(&config) else { return Ok(()) };
        let o = Simulation::new(&config, scenario).unwrap().with_trace().run();
        let report = validate(o.trace.as_ref().unwrap());
        prop_assert!(
            report.violations.iter().all(|v| matches!(
                v.kind,
                ViolationKind::VertexCollision { .. } | ViolationKind::SwapCollision { .. }
            )),
            "{}",
            report
        );
    }
}
