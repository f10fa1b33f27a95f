//! Robots that turn (`moves = "turn"`) end to end: a robot that must turn twice before it
//! drives, a U-turn out of a dead end, a head-on meeting in a corridor with a side pocket,
//! and random crowds under every motion layer. Every run's trace passes the independent
//! validator, which checks the headings too (a move only forward, a turn only 90°), and the
//! thread count changes nothing.

use rhoplan::config::{Config, Settings};
use rhoplan::map::formats::parse_text_grid;
use rhoplan::map::{Grid, DEFAULT_MAX_CELLS};
use rhoplan::motion::Motion;
use rhoplan::scenario::Scenario;
use rhoplan::simulation::Simulation;
use rhoplan::turning::Moves;
use rhoplan_testkit::fuzz::{run_and_check, run_on};
use rhoplan_testkit::scaled;

fn grid(rows: &[&str]) -> Grid {
    parse_text_grid(&rows.join("\n"), DEFAULT_MAX_CELLS).expect("a map")
}

fn settings(motion: Motion, robots: usize, steps: u32, change_rate: f64) -> Settings {
    Settings {
        robots,
        steps,
        change_rate,
        motion,
        moves: Moves::Turn,
        ..Settings::default()
    }
}

fn turning(motion: Motion, robots: usize, steps: u32, change_rate: f64) -> Config {
    settings(motion, robots, steps, change_rate)
        .config()
        .unwrap()
}

#[test]
fn a_robot_facing_away_turns_twice_then_drives() {
    // Facing east (as every robot starts) on (3, 0) of a row, to (0, 0): two turns, then
    // three moves.
    let g = grid(&["....."]);
    for motion in [Motion::Hold, Motion::Pibt, Motion::Lacam, Motion::Joint] {
        let m = run_on(&turning(motion, 1, 20, 0.0), &g, &[3], &[0]);
        assert_eq!(m.arrived, 1, "{motion:?}");
        assert_eq!(m.makespan, Some(5), "{motion:?}");
        assert_eq!(m.turns, 2, "{motion:?}");
    }
}

#[test]
fn a_dead_end_is_left_by_a_u_turn() {
    // Every robot starts facing east; this one stands at the end of a dead end that opens to
    // the west: two turns, then three moves out, under every layer.
    let g = grid(&["#####", "....#", "#####"]);
    for motion in [Motion::Hold, Motion::Pibt, Motion::Lacam, Motion::Joint] {
        let m = run_on(
            &turning(motion, 1, 20, 0.0),
            &g,
            &[g.cell(3, 1)],
            &[g.cell(0, 1)],
        );
        assert_eq!((m.makespan, m.turns), (Some(5), 2), "{motion:?}");
    }
    // Facing its way already, it drives straight: the path planned over headings at t = 0.
    let config = turning(Motion::Hold, 1, 20, 0.0);
    let scenario = Scenario {
        grid: g.clone(),
        dynamic: Vec::new(),
        starts: vec![g.cell(0, 1)],
        targets: vec![g.cell(3, 1)],
    };
    let sim = Simulation::new(&config, scenario).unwrap();
    assert_eq!(sim.paths()[0].cells(), &[5, 6, 7, 8][..]);
}

#[test]
fn two_robots_meeting_head_on_pass_by_the_side_pocket() {
    let g = grid(&["#.###", "....."]);
    let (a, b) = (g.cell(0, 1), g.cell(4, 1));
    for motion in [Motion::Pibt, Motion::Lacam, Motion::Joint] {
        let m = run_on(&turning(motion, 2, 60, 0.0), &g, &[a, b], &[b, a]);
        assert_eq!(m.arrived, 2, "{motion:?}: {m:?}");
        assert_eq!(m.executed_collisions, 0);
        assert!(
            m.turns >= 2,
            "{motion:?}: one of them turns into the pocket and out"
        );
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 4 s unoptimised")]
fn random_crowds_that_turn_never_collide_and_arrive_on_a_static_map() {
    // The first tier: two layers on one static map; the long tier: all, and a changing map.
    let motions = scaled(
        vec![Motion::Pibt, Motion::Joint],
        vec![Motion::Hold, Motion::Pibt, Motion::Lacam, Motion::Joint],
    );
    let cases = scaled(vec![(1, 0.0)], vec![(1, 0.0), (2, 0.0), (3, 5.0)]);
    for motion in motions {
        for &(seed, change_rate) in &cases {
            let config = Settings {
                seed,
                ..settings(motion, scaled(20, 30), 200, change_rate)
            }
            .config()
            .unwrap();
            let scenario = Scenario::generate(&config).unwrap();
            let m = run_and_check(&config, scenario).metrics;
            assert_eq!(m.executed_collisions, 0);
            assert!(m.turns > 0, "{motion:?} seed {seed}");
            if change_rate == 0.0 && motion != Motion::Hold {
                assert_eq!(
                    m.arrived, m.robots,
                    "{motion:?} seed {seed}: {:?}",
                    m.not_arrived
                );
            }
        }
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
fn turning_runs_are_the_same_on_one_thread_and_two() {
    let config = turning(Motion::Pibt, 60, 80, 5.0);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let scenario = Scenario::generate(&config).unwrap();
            let outcome = Simulation::new(&config, scenario)
                .unwrap()
                .with_trace()
                .run();
            serde_json::to_string(&outcome.trace).unwrap()
        })
    };
    assert_eq!(run(1), run(2));
}
