//! Parallelism inside a step (issue 6): replanning and collision search split over the rayon
//! pool when many robots need them, with results applied in robot order; and (issue 15) the
//! avoidance loop's calls made ahead on a second thread, used only where the loop takes them
//! up. The same seed must give the same bytes on one thread and on several.

use rhoplan::belief::Radius;
use rhoplan::config::{Config, Profile, Settings};
use rhoplan::planning::PlannerKind;
use rhoplan::range::RangePolicy;
use rhoplan::repair::Replanning;
use rhoplan::simulation::RunOutcome;
use rhoplan::tasks::Tasks;

/// A scenario busy enough that some steps replan and search more robots than the
/// single-thread thresholds (32 replans, 64 searches).
fn busy(replanning: Replanning, planner: PlannerKind) -> Config {
    Settings {
        width: 96,
        height: 96,
        robots: 400,
        change_rate: 5.0,
        steps: 40,
        seed: 3,
        policy: "window:adaptive".parse::<RangePolicy>().expect("a policy"),
        planner,
        replanning,
        ..Settings::default()
    }
    .config()
    .unwrap()
}

/// A thread pool of `threads`.
fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
}

fn on_threads(threads: usize, config: &Config) -> RunOutcome {
    pool(threads).install(|| {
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
#[cfg_attr(debug_assertions, ignore = "long tier: about 16 s unoptimised")]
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

/// A dense crowd under `--profile scale`, where most calls of the avoidance function fail:
/// the avoidance loop makes calls ahead on a second thread (issue 15). `tasks`, `visibility`
/// and `space_time_replan` vary the inputs of a call (the replan back-off; the beliefs and
/// local indexes of limited knowledge).
fn crowd(lifelong: bool, visibility: Radius, space_time_replan: bool) -> Config {
    let base = Settings {
        width: 32,
        height: 32,
        obstacle_share: 20.0,
        robots: 260,
        change_rate: 1.0,
        steps: 60,
        seed: 6,
        tasks: if lifelong {
            Tasks::Lifelong
        } else {
            Tasks::Once
        },
        visibility,
        communication: visibility,
        ..Settings::default()
    }
    .config()
    .unwrap();
    // The avoidance's calls ahead: a layer that avoids collisions in its window (`joint`
    // leaves those to its plan).
    Settings {
        space_time_replan,
        motion: rhoplan::motion::Motion::Lacam,
        ..Profile::Scale.apply(base.settings())
    }
    .config()
    .unwrap()
}

/// The run on a pool of `threads`, step by step: its trace, and how many calls of the
/// avoidance function were made ahead and used.
fn crowd_on(threads: usize, config: &Config) -> (String, u64) {
    pool(threads).install(|| {
        let scenario = rhoplan::scenario::Scenario::generate(config).expect("a crowd that fits");
        let mut sim = rhoplan::simulation::Simulation::new(config, scenario)
            .expect("valid settings")
            .with_trace();
        for _ in 0..config.scenario.steps {
            sim.step();
        }
        let ahead = sim.avoidance_calls_ahead();
        let outcome = sim.finish();
        assert_eq!(outcome.metrics.executed_collisions, 0);
        (bytes(&outcome), ahead)
    })
}

#[test]
#[ignore = "long tier: about 14 s of CPU (nine runs of a 260-robot crowd)"]
fn calls_made_ahead_change_nothing() {
    for (lifelong, visibility, space_time_replan) in [
        (false, Radius::Global, true),
        (true, Radius::Global, false),
        (true, Radius::Cells(6.0), true),
    ] {
        let config = crowd(lifelong, visibility, space_time_replan);
        let what = format!("lifelong {lifelong}, {visibility:?}, replan {space_time_replan}");
        let (one, none_ahead) = crowd_on(1, &config);
        assert_eq!(none_ahead, 0, "{what}: one thread makes no call ahead");
        for threads in [2, 3] {
            let (many, ahead) = crowd_on(threads, &config);
            assert!(ahead > 0, "{what}: the calls ahead must really be used");
            assert_eq!(one, many, "{what}, {threads} threads");
        }
    }
}
