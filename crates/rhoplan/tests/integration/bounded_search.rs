//! The bounded collision search (`bounded_search`): under a time-window policy the robots move
//! exactly as with the search of whole paths, step for step, while the known set holds fewer
//! collisions; and the setting is refused where the range reaches past a window.

use rhoplan::config::{Config, Settings};
use rhoplan::repair::Replanning;
use rhoplan::scenario::Scenario;
use rhoplan::simulation::Simulation;
use rhoplan::validation::validate;

/// Every step's positions and counts of a run, its trace's validity, and the collisions found.
fn run(config: &Config) -> (Vec<String>, u64) {
    let scenario = Scenario::generate(config).expect("a valid scenario");
    let mut sim = Simulation::new(config, scenario)
        .expect("valid settings")
        .with_trace();
    let mut steps = Vec::new();
    for _ in 0..config.scenario.steps {
        let m = sim.step();
        steps.push(format!(
            "t {} cs {} cf {} replans {} waits {} moves {} unresolved {} executed {} at {:?}",
            m.t,
            m.cs,
            m.cf,
            m.replans,
            m.safety_waits,
            m.moves,
            m.collisions_unresolved,
            m.executed_collisions,
            sim.positions()
        ));
    }
    let outcome = sim.finish();
    let report = validate(outcome.trace.as_ref().expect("a trace"));
    assert!(report.is_valid(), "{report}");
    (steps, outcome.metrics.collisions_found)
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 2 s unoptimised")]
fn a_bounded_search_moves_the_robots_as_the_whole_search() {
    let mut fewer = 0;
    for (seed, policy, robots, change_rate, replanning, horizon) in [
        (1, "window:5", 30, 5.0, Replanning::Full, None),
        (2, "window:adaptive", 40, 1.0, Replanning::Full, Some(8)),
        (3, "window:1", 60, 20.0, Replanning::Repair, None),
        (
            4,
            "window:adaptive:oracle",
            80,
            0.4,
            Replanning::Repair,
            Some(4),
        ),
        (5, "window:10", 120, 2.0, Replanning::Full, None),
    ] {
        let whole = Settings {
            width: 40,
            height: 40,
            robots,
            change_rate,
            steps: 80,
            seed,
            policy: policy.parse().unwrap(),
            replanning,
            replan_horizon: horizon,
            ..Settings::default()
        }
        .config()
        .unwrap();
        let bounded = Settings {
            bounded_search: true,
            ..whole.clone().settings()
        }
        .config()
        .unwrap();
        let (a, found_whole) = run(&whole);
        let (b, found_bounded) = run(&bounded);
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x, y, "{policy}, seed {seed}");
        }
        assert!(found_bounded <= found_whole, "{policy}");
        fewer += usize::from(found_bounded < found_whole);
    }
    assert!(
        fewer >= 3,
        "the bound leaves collisions beyond the window unsearched"
    );
}

#[test]
fn a_bounded_search_needs_a_time_window() {
    for policy in ["none", "fixed:2", "adaptive"] {
        let config = Settings {
            policy: policy.parse().unwrap(),
            bounded_search: true,
            ..Settings::default()
        };
        let e = config.resolve().unwrap_err().to_string();
        assert!(
            e.contains("bounded_search") && e.contains("time-window"),
            "{e}"
        );
    }
    // In stage 1 (no resolution) there is no range to bound the search by: the setting has
    // no effect, a warning and not an error (a sweep over `resolution` must not die on it).
    let stage_one = Settings {
        policy: "window:5".parse().unwrap(),
        bounded_search: true,
        resolution: false,
        ..Settings::default()
    };
    let resolved = stage_one.resolve().unwrap();
    assert!(resolved.moot.iter().any(|m| m.key == "bounded_search"));
    assert!(!resolved.config.search.bounded);
}
