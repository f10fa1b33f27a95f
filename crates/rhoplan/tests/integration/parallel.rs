//! Parallelism inside a step (issue 6): replanning and collision search split over the rayon
//! pool when many robots need them, with results applied in robot order. The same seed must
//! give the same bytes on one thread and on several.

use rhoplan::config::Config;
use rhoplan::planning::PlannerKind;
use rhoplan::range::RangePolicy;
use rhoplan::repair::Replanning;
use rhoplan::simulation::RunOutcome;

/// A scenario busy enough that some steps replan and search more robots than the
/// single-thread thresholds (32 replans, 64 searches).
fn busy(replanning: Replanning, planner: PlannerKind) -> Config {
    Config {
        width: 96,
        height: 96,
        robots: 400,
        change_rate: 5.0,
        steps: 40,
        seed: 3,
        policy: "window:adaptive".parse::<RangePolicy>().expect("a policy"),
        planner,
        replanning,
        ..Config::default()
    }
}

fn on_threads(threads: usize, config: &Config) -> RunOutcome {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool");
    pool.install(|| {
        let scenario = rhoplan::scenario::Scenario::generate(config).expect("a valid scenario");
        rhoplan::simulation::Simulation::new(config, scenario)
            .expect("valid settings")
            .with_trace()
            .run()
    })
}

fn bytes(o: &RunOutcome) -> String {
    serde_json::to_string(o.trace.as_ref().expect("a trace was recorded")).expect("serializes")
}

#[test]
fn one_thread_and_several_give_the_same_bytes() {
    for (replanning, planner) in [
        (Replanning::Full, PlannerKind::Bfs),
        (Replanning::Repair, PlannerKind::AStar),
    ] {
        let config = busy(replanning, planner);
        let one = on_threads(1, &config);
        // The parallel paths must really run: some step replans and searches many robots.
        assert!(
            one.per_step.iter().any(|s| s.replans >= 32 && s.cf >= 64),
            "the scenario is too calm to exercise the parallel step"
        );
        for threads in [2, 3] {
            let many = on_threads(threads, &config);
            assert_eq!(
                bytes(&one),
                bytes(&many),
                "{replanning:?}, {threads} threads"
            );
            assert_eq!(one.per_step, many.per_step);
            assert_eq!(one.metrics, many.metrics);
        }
        assert_eq!(one.metrics.executed_collisions, 0);
    }
}
