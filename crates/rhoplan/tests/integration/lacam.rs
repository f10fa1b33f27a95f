//! The motion layer `lacam` (issue 15) end to end: PIBT, plus a search over joint
//! configurations where the crowd stalls. Every run goes through the fuzz harness's checks (the
//! independent validator on the trace, no executed collision, metrics that add up). The peers'
//! instance warehouse-10-20-10-2-1 with 500 agents is the case PIBT alone does not finish (two
//! robots in a 1-wide aisle with their targets in the opposite order), on one thread as on
//! two; dense crowds on small static maps check that everyone arrives wherever the map lets
//! them.

use rhoplan::config::{Profile, Settings};
use rhoplan::map::formats::{parse_movingai_map, parse_scen};
use rhoplan::map::DEFAULT_MAX_CELLS;
use rhoplan::motion::{Following, Motion};
use rhoplan::scenario::{rng, Scenario, Stream};
use rhoplan_testkit::fuzz::run_and_check;

/// warehouse-10-20-10-2-1, the peers' first 500 agents, ω = 0, `--profile scale` with the
/// whole paths indexed (`index_horizon = 0`, the profile before 2026-12-20): under `pibt`
/// three robots never arrive (a livelock in a 1-wide aisle); under `lacam` the stall is
/// searched and everyone arrives. With the profile's index horizon everyone arrives too.
#[test]
#[ignore = "long tier: about 12 s of CPU (500 agents, four runs of 600 steps)"]
fn warehouse_10_20_with_500_agents_all_arrive_under_lacam_not_under_pibt() {
    let grid = parse_movingai_map(
        include_str!("../../../../tests/data/maps/warehouse-10-20-10-2-1.map"),
        DEFAULT_MAX_CELLS,
    )
    .expect("the map");
    let entries = parse_scen(include_str!(
        "../../../../tests/data/maps/warehouse-10-20-10-2-1-gen-1-500.scen"
    ))
    .expect("the scenario");
    let pairs: Vec<_> = entries.iter().map(|e| (e.start, e.goal)).collect();
    let run_with = |motion: Motion, steps: u32, index_horizon: u32| {
        let config = Settings {
            motion,
            index_horizon: Some(index_horizon),
            ..Profile::Scale.apply(Settings {
                robots: 500,
                steps,
                change_rate: 0.0,
                ..Settings::default()
            })
        }
        .config()
        .unwrap();
        let scenario =
            Scenario::from_map(grid.clone(), &config, Some(&pairs)).expect("the instance");
        run_and_check(&config, scenario).metrics
    };
    let run = |motion: Motion, steps: u32| run_with(motion, steps, 0);
    let lacam = run(Motion::Lacam, 600);
    assert_eq!(lacam.arrived, 500, "not arrived: {:?}", lacam.not_arrived);
    assert!(lacam.lacam_plans >= 1, "{lacam:?}");
    assert_eq!(lacam.executed_collisions, 0);
    // The same on one thread (the replans run on the pool; the search on the caller's).
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a pool")
        .install(|| run(Motion::Lacam, 600));
    assert_eq!(one, lacam, "the thread count changed the run");
    let pibt = run(Motion::Pibt, 600);
    assert!(pibt.arrived < 500, "pibt alone stalls here: {pibt:?}");
    assert_eq!(pibt.lacam_searches, 0);
    let profile = run_with(Motion::Lacam, 600, Profile::SCALE_INDEX_HORIZON);
    assert_eq!(
        profile.arrived, 500,
        "not arrived: {:?}",
        profile.not_arrived
    );
    assert_ne!(profile, lacam, "the index horizon changed nothing");
}

/// Dense crowds (40 % of the free cells) on small static random maps with 25 % obstacles:
/// with `lacam` every robot arrives (the targets are in the largest connected area, where every
/// robot starts); with `pibt` alone some of the same crowds stall.
#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 7 s unoptimised")]
fn dense_static_crowds_all_arrive_under_lacam_not_all_under_pibt() {
    let mut pibt_stalled = 0;
    for seed in 0..12 {
        let robots = crowd(seed, 4);
        let run = |motion: Motion| small_static_run(seed, robots, motion, Following::Any);
        let lacam = run(Motion::Lacam);
        assert_eq!(
            lacam.arrived as usize, robots,
            "seed {seed}: not arrived {:?}",
            lacam.not_arrived
        );
        pibt_stalled += usize::from(run(Motion::Pibt).arrived as usize != robots);
    }
    assert!(
        pibt_stalled > 0,
        "no crowd stalled under pibt: the test shows nothing"
    );
}

/// Crowds of 20 % and 30 % of the free cells on the same maps under each following rule
/// (POGEMA's collision systems): the validator checks every move against the rule the trace
/// names (`run_and_check`). At 20 % every robot arrives under every rule; at 30 % (and at
/// 40 %, not run here: 1 and 8 of 12 stall) the rules that forbid following cost some crowds
/// their last robots within 400 steps: 1 of 12 under `index_order`, 3 under `never`.
#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 38 s unoptimised")]
fn static_crowds_arrive_under_every_following_rule() {
    for (tenths, rule, at_most_stalled) in [
        (2, Following::IndexOrder, 0),
        (2, Following::Never, 0),
        (3, Following::Any, 0),
        (3, Following::IndexOrder, 1),
        (3, Following::Never, 3),
    ] {
        let mut stalled = 0;
        for seed in 0..12 {
            let robots = crowd(seed, tenths);
            let m = small_static_run(seed, robots, Motion::Lacam, rule);
            stalled += usize::from(m.arrived as usize != robots);
        }
        assert!(
            stalled <= at_most_stalled,
            "{rule:?} at {tenths}0 %: {stalled} of 12 crowds stalled"
        );
    }
}

/// The crowd of `tenths` tenths of the free cells on the 10 × 10 map of `seed` (25 %
/// obstacles), at most half its largest connected area.
fn crowd(seed: u64, tenths: usize) -> usize {
    let grid = rhoplan::map::generate(10, 10, 25.0, DEFAULT_MAX_CELLS, &mut rng(seed, Stream::Map))
        .expect("a small map");
    let free = grid.len() - grid.obstacle_count();
    (free * tenths / 10).min(grid.largest_component().len() / 2)
}

/// `robots` robots on that map for 400 steps at ω = 0, checked by `run_and_check`.
fn small_static_run(
    seed: u64,
    robots: usize,
    motion: Motion,
    following: Following,
) -> rhoplan::metrics::RunMetrics {
    let config = Settings {
        width: 10,
        height: 10,
        obstacle_share: 25.0,
        change_rate: 0.0,
        steps: 400,
        seed,
        robots,
        motion,
        following,
        ..Settings::default()
    }
    .config()
    .unwrap();
    let scenario = Scenario::generate(&config).expect("a crowd that fits");
    run_and_check(&config, scenario).metrics
}
