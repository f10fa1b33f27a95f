//! The joint initial plan (`initial_plan = "joint"` or `"rehearsed"`), end to end: on a map that does not
//! change, the robots' paths never meet, so no collision is found, none is avoided and the
//! motion layer never steps in; the crowd arrives sooner than with independent paths. On a
//! changing map the other layers take over from the plan. Every trace passes the independent
//! validator.

use rhoplan::config::{Config, InitialPlan, Profile, Settings};
use rhoplan::motion::Motion;
use rhoplan::scenario::Scenario;
use rhoplan::simulation::Simulation;
use rhoplan_testkit::fuzz::run_and_check;

/// The metrics of `c`'s generated scenario, its trace checked by the validator.
fn metrics(c: &Config) -> rhoplan::metrics::RunMetrics {
    run_and_check(c, Scenario::generate(c).expect("a scenario")).metrics
}

fn crowd(seed: u64, change_rate: f64, initial_plan: InitialPlan, motion: Motion) -> Config {
    Settings {
        width: 24,
        height: 24,
        robots: 90,
        obstacle_share: 20.0,
        change_rate,
        dynamic_share: 30.0,
        steps: 200,
        seed,
        initial_plan,
        refine_rounds: 200,
        motion,
        ..Profile::Scale.apply(Settings::default())
    }
    .config()
    .unwrap()
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 2 s unoptimised")]
fn on_a_map_that_does_not_change_joint_paths_never_meet() {
    for (seed, motion) in [(1, Motion::Lacam), (2, Motion::Hold), (3, Motion::Pibt)] {
        let run = |plan| metrics(&crowd(seed, 0.0, plan, motion));
        let (alone, joint) = (run(InitialPlan::Independent), run(InitialPlan::Joint));
        let report = joint.joint_plan.expect("a joint plan's report");
        assert_eq!(report.planned, 90, "seed {seed}: {report:?}");
        assert_eq!(
            (
                joint.collisions_found,
                joint.cs,
                joint.safety_waits,
                joint.diversions
            ),
            (0, 0, 0, 0),
            "seed {seed}: {joint:?}"
        );
        assert_eq!(joint.arrived, 90, "seed {seed}");
        // The executed cost is the plan's.
        assert_eq!(joint.sum_of_costs, report.final_cost, "seed {seed}");
        assert!(alone.joint_plan.is_none());
        assert!(
            joint.sum_of_costs < alone.sum_of_costs,
            "seed {seed}: joint {} against independent {}",
            joint.sum_of_costs,
            alone.sum_of_costs
        );
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
fn a_rehearsed_plan_starts_from_the_independent_run_and_moves_as_refined() {
    // At ω = 0 the rehearsal is the independent run itself: the refinement starts from its
    // sum of costs, and the run then executes the refined plan and no collision is found.
    for (seed, motion) in [(7, Motion::Lacam), (8, Motion::Pibt)] {
        let run = |plan| metrics(&crowd(seed, 0.0, plan, motion));
        let (alone, rehearsed) = (run(InitialPlan::Independent), run(InitialPlan::Rehearsed));
        let report = rehearsed.joint_plan.expect("a joint plan's report");
        assert_eq!(alone.arrived, 90, "seed {seed}: {alone:?}");
        assert!(report.rehearsed && report.passes == 0, "{report:?}");
        assert_eq!(report.planned, 90, "seed {seed}: {report:?}");
        assert_eq!(report.initial_cost, alone.sum_of_costs, "seed {seed}");
        assert!(
            report.final_cost < report.initial_cost,
            "seed {seed}: {report:?}"
        );
        assert_eq!(
            (rehearsed.collisions_found, rehearsed.cs, rehearsed.arrived),
            (0, 0, 90),
            "seed {seed}: {rehearsed:?}"
        );
        assert_eq!(rehearsed.sum_of_costs, report.final_cost, "seed {seed}");
    }
}

#[test]
fn a_rehearsal_ends_when_every_robot_with_a_way_home_is_there() {
    // Robot 0 is walled in, so it never arrives: the rehearsal stops when robot 1 is home
    // (time 4), not after the run's 1,000 steps, and robot 0 is left out of the plan.
    let grid = rhoplan::map::formats::parse_text_grid(
        ".#.....\n##.....\n.......\n",
        rhoplan::map::DEFAULT_MAX_CELLS,
    )
    .expect("a grid");
    let scenario = Scenario {
        starts: vec![grid.cell(0, 0), grid.cell(2, 0)],
        targets: vec![grid.cell(6, 2), grid.cell(6, 0)],
        dynamic: Vec::new(),
        grid,
    };
    let c = Settings {
        robots: 2,
        steps: 1000,
        change_rate: 0.0,
        initial_plan: InitialPlan::Rehearsed,
        motion: Motion::Lacam,
        ..Profile::Scale.apply(Settings::default())
    }
    .config()
    .unwrap();
    let m = run_and_check(&c, scenario).metrics;
    let report = m.joint_plan.expect("a joint plan's report");
    assert_eq!(
        (report.rehearsal_steps, report.planned),
        (4, 1),
        "{report:?}"
    );
    assert_eq!(m.arrived, 1, "{m:?}");
}

#[test]
fn a_stage_one_run_is_rehearsed_with_resolution_on() {
    // Without resolution robots pass through each other; the rehearsal resolves collisions
    // all the same, so its motion is a joint plan of every robot.
    let c = Settings {
        resolution: false,
        bounded_search: false,
        ..crowd(10, 0.0, InitialPlan::Rehearsed, Motion::Hold).settings()
    }
    .config()
    .unwrap();
    let report = metrics(&c).joint_plan.expect("a joint plan's report");
    assert_eq!(report.planned, 90, "{report:?}");
}

#[test]
fn on_a_changing_map_the_other_layers_take_over_from_a_rehearsed_plan() {
    let c = crowd(9, 5.0, InitialPlan::Rehearsed, Motion::Lacam);
    let m = metrics(&c);
    assert!(m.joint_plan.is_some_and(|r| r.rehearsed), "{m:?}");
    assert!(m.replans > 0, "the map changed ({m:?})");
    assert!(m.arrived >= 85, "{m:?}");
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
fn on_a_changing_map_the_other_layers_take_over_from_a_joint_plan() {
    for seed in [4, 5] {
        let c = crowd(seed, 5.0, InitialPlan::Joint, Motion::Lacam);
        let m = metrics(&c);
        assert!(m.replans > 0, "seed {seed}: the map changed ({m:?})");
        assert!(m.arrived >= 85, "seed {seed}: {m:?}");
    }
}

#[test]
fn a_dense_crowd_planned_by_lacam_moves_as_planned() {
    // About 45 % of the free cells taken: prioritized planning leaves robots out of some of
    // these crowds, and LaCAM plans them whole; the executed motion is the plan's, which the
    // validator checks on its own.
    let mut by_lacam = 0;
    for seed in 1..=6 {
        let c = Settings {
            width: 10,
            height: 10,
            robots: 36,
            obstacle_share: 20.0,
            change_rate: 0.0,
            steps: 150,
            seed,
            initial_plan: InitialPlan::Joint,
            refine_rounds: 50,
            motion: Motion::Lacam,
            ..Profile::Scale.apply(Settings::default())
        }
        .config()
        .unwrap();
        let Ok(scenario) = Scenario::generate(&c) else {
            continue;
        };
        let m = run_and_check(&c, scenario).metrics;
        let report = m.joint_plan.expect("a joint plan's report");
        if report.by_lacam {
            by_lacam += 1;
            assert_eq!(report.planned, 36, "seed {seed}: {report:?}");
            assert_eq!(
                (m.arrived, m.collisions_found, m.cs),
                (36, 0, 0),
                "seed {seed}: {m:?}"
            );
            assert_eq!(m.sum_of_costs, report.final_cost, "seed {seed}");
        }
    }
    assert!(by_lacam >= 2, "LaCAM planned {by_lacam} of 6 crowds");
}

#[test]
fn a_joint_plan_leaves_the_lifelong_bound_on_shortest_distances() {
    // The bound n / d̄ reads the tasks' shortest distances. After one step only the first
    // tasks are measured, so it is the same with or without a joint plan (whose paths wait).
    let after_one_step = |initial_plan| {
        let c = Settings {
            tasks: rhoplan::tasks::Tasks::Lifelong,
            ..crowd(6, 0.0, initial_plan, Motion::Lacam).settings()
        }
        .config()
        .unwrap();
        let mut sim = Simulation::new(&c, Scenario::generate(&c).expect("a scenario"))
            .expect("a valid config");
        sim.step();
        sim.summary()
    };
    let alone = after_one_step(InitialPlan::Independent);
    let joint = after_one_step(InitialPlan::Joint);
    let report = joint.joint_plan.expect("a joint plan's report");
    assert_eq!(report.planned, 90, "{report:?}");
    assert!(alone.throughput_bound.is_some());
    assert_eq!(joint.throughput_bound, alone.throughput_bound);
}
