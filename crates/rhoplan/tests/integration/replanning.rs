//! What the replanning horizon promises (issue 6): after every step, no robot's path meets an
//! obstacle within the next `horizon − 1` steps (the paper's rule: nowhere), while further on a
//! path may still cross one; and it replans less than the paper's rule.

use rhoplan::config::{Config, Settings};
use rhoplan::repair::Replanning;
use rhoplan::scenario::Scenario;
use rhoplan::simulation::Simulation;

/// Runs `config` and returns (replans, whether some path crossed an obstacle beyond the
/// promised stretch at some step), checking the promise after every step.
fn run(config: &Config) -> (u64, bool) {
    let scenario = Scenario::generate(config).expect("a valid scenario");
    let mut sim = Simulation::new(config, scenario).expect("valid settings");
    let promised = config
        .planning
        .replanning
        .and_then(|r| r.horizon)
        .map_or(usize::MAX, |h| h as usize - 1);
    let mut lazy = false;
    for _ in 0..config.scenario.steps {
        sim.step();
        let now = sim.time();
        for (k, path) in sim.paths().iter().enumerate() {
            let ahead = &path.remaining(now)[1..];
            let (near, far) = ahead.split_at(ahead.len().min(promised));
            assert!(
                near.iter().all(|&c| sim.grid().is_passable(c)),
                "robot {k} at step {now}: an obstacle within the promised steps"
            );
            lazy |= far.iter().any(|&c| sim.grid().is_blocked(c));
        }
    }
    (sim.metrics().replans, lazy)
}

#[test]
fn a_horizon_replans_only_for_near_obstacles() {
    for replanning in [Replanning::Full, Replanning::Repair] {
        let base = Settings {
            width: 60,
            height: 60,
            robots: 40,
            change_rate: 5.0,
            steps: 60,
            seed: 5,
            replanning,
            ..Settings::default()
        }
        .config()
        .unwrap();
        let (whole, whole_lazy) = run(&base);
        assert!(!whole_lazy, "the paper's rule leaves no obstacle on a path");
        let near = Settings {
            replan_horizon: Some(4),
            ..base.settings()
        }
        .config()
        .unwrap();
        let (lazy_replans, lazy) = run(&near);
        assert!(lazy, "with a horizon, far obstacles stay on some path");
        assert!(
            lazy_replans < whole,
            "{replanning:?}: {lazy_replans} replans with a horizon, {whole} without"
        );
    }
}
