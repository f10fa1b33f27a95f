//! The static case (ω = 0) of the paper's scenario: Table I's 50×50 map, α = 25 %, 150 steps,
//! the adaptive policy, on the 50 seeds `rhoplan paper` uses at ω = 0. With 20 robots every
//! robot of every seed reaches its target; with 100 robots on the same maps, every robot does in
//! at least 45 of the 50. Every executed motion is checked by the independent trace validator,
//! which shares nothing with the planner. The measurement: `crates/rhoplan-bench/src/bin/static.rs`.

use rhoplan::experiments::{RunKey, Stage, Study, StudyPolicy};
use rhoplan::range::{OmegaSource, RangePolicy};
use rhoplan::simulation::Simulation;
use rhoplan::validation::validate;

/// For each of the study's 50 simulations at ω = 0 with `robots` robots: whether every robot
/// arrived. Panics on an invalid executed motion.
fn static_case(robots: usize) -> Vec<bool> {
    let study = Study {
        rates: vec![0.0],
        robots,
        policies: vec![StudyPolicy::range(RangePolicy::Adaptive(
            OmegaSource::Estimated,
        ))],
        ..Study::default()
    };
    assert_eq!(study.sims, 50, "the paper's 50 simulations");
    (0..study.sims)
        .map(|sim| {
            let key = RunKey {
                stage: Stage::Algorithm,
                rate: 0,
                policy: 0,
                motion: 0,
                sim,
            };
            let config = study.config(&key, &Default::default()).unwrap();
            assert_eq!(config.environment.change_rate, 0.0);
            let scenario = study.scenario(&key, &config).unwrap();
            let outcome = Simulation::new(&config, scenario)
                .unwrap()
                .with_trace()
                .run();
            let report = validate(outcome.trace.as_ref().unwrap());
            assert!(
                report.is_valid(),
                "{robots} robots, sim {sim} (seed {}): {report}",
                config.scenario.seed
            );
            assert_eq!(report.steps, 150);
            assert_eq!(outcome.metrics.executed_collisions, 0);
            outcome.metrics.arrived as usize == robots
        })
        .collect()
}

#[test]
fn at_omega_0_twenty_robots_always_arrive() {
    let arrived = static_case(20);
    let failed: Vec<usize> = (0..arrived.len()).filter(|&i| !arrived[i]).collect();
    assert!(failed.is_empty(), "sims where not all arrived: {failed:?}");
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 4 s unoptimised")]
fn at_omega_0_a_hundred_robots_arrive_in_at_least_45_of_50() {
    let arrived = static_case(100);
    let all = arrived.iter().filter(|&&a| a).count();
    assert!(all >= 45, "every robot arrived in only {all} of 50 sims");
}
