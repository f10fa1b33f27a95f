//! The 10,000-agent warehouse run (`rhoplan-bench`'s `warehouse10k`): the same harness, in the test
//! process. The full run (10,000 agents, 500 steps) is ignored by default — `cargo test
//! --release --test commands large:: -- --ignored` runs it (about 25 minutes); a small run of the same
//! harness is part of the default tests.

use rhoplan_bench::warehouse as harness;

use std::path::{Path, PathBuf};

use rhoplan::planning::PlannerKind;
use rhoplan::range::RangePolicy;

fn options(agents: usize, steps: u32, out: Option<PathBuf>) -> harness::Options {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/large");
    harness::Options {
        map: data.join("warehouse-20-40-10-2-2.map"),
        scen: data.join("warehouse-20-40-10-2-2-10000agents-1.scen"),
        agents,
        steps,
        dynamic_share: 5.0,
        change_rate: 1.0,
        planning: rhoplan_bench::Planning {
            policy: RangePolicy::Adaptive(rhoplan::range::OmegaSource::Estimated),
            planner: Some(PlannerKind::AStar),
            seed: 1,
            replan_horizon: None,
            replanning: rhoplan::repair::Replanning::Full,
            bounded_search: false,
            motion: rhoplan::motion::Motion::Hold,
            no_space_time_replan: false,
            index_horizon: None,
            profile_scale: false,
        },
        tasks: rhoplan::tasks::Tasks::Once,
        out,
        progress: 0,
    }
}

fn check(s: &harness::Summary) {
    assert_eq!(s.violations, 0, "{}", s.text());
    assert_eq!(s.executed_collisions, 0, "{}", s.text());
    assert!(s.dynamic > 0, "some obstacles are dynamic");
}

#[test]
fn the_warehouse_harness_runs_a_small_case_and_writes_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let s = harness::run(&options(200, 40, Some(dir.path().to_path_buf()))).unwrap();
    check(&s);
    assert_eq!(s.steps, 40);
    let csv = std::fs::read_to_string(dir.path().join("steps.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 40, "a header and a row per step");
    let last: Vec<&str> = csv.lines().last().unwrap().split(',').collect();
    assert_eq!(last[2].parse::<usize>().unwrap(), s.arrived);
    for name in ["arrivals.svg", "arrivals.png", "summary.txt"] {
        assert!(dir.path().join(name).is_file(), "{name}");
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 2 s unoptimised")]
fn the_warehouse_harness_runs_the_motion_layers_it_is_given() {
    // The flags of BENCHMARKS.md's 10,000-agent step time, on 2,000 agents at ω = 0: the
    // layer is the one asked for, and the motion is valid.
    let mut o = options(2_000, 60, None);
    o.change_rate = 0.0;
    o.planning.policy = "window:3".parse().unwrap();
    o.planning.bounded_search = true;
    o.planning.no_space_time_replan = true;
    let mut waits = Vec::new();
    for motion in [
        rhoplan::motion::Motion::Hold,
        rhoplan::motion::Motion::Lacam,
    ] {
        o.planning.motion = motion;
        let s = harness::run(&o).unwrap();
        check(&s);
        assert_eq!(s.motion, motion);
        assert!(
            s.text().contains(&format!("motion {}", motion.name())),
            "{}",
            s.text()
        );
        waits.push(s.safety_waits);
    }
    assert_ne!(waits[0], waits[1], "the layers ran differently");
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
fn the_warehouse_harness_runs_lifelong_tasks_and_counts_them_per_step() {
    // The 10,000-robot lifelong settings of BENCHMARKS.md on 300 robots: tasks are finished,
    // the CSV's per-step counts add up to the summary's total, and the motion is valid
    // (the validator also checks every new target from the trace).
    let dir = tempfile::tempdir().unwrap();
    let mut o = options(300, 80, Some(dir.path().to_path_buf()));
    o.change_rate = 0.0;
    o.tasks = rhoplan::tasks::Tasks::Lifelong;
    o.planning.policy = "window:1".parse().unwrap();
    o.planning.bounded_search = true;
    o.planning.no_space_time_replan = true;
    o.planning.motion = rhoplan::motion::Motion::Lacam;
    let s = harness::run(&o).unwrap();
    check(&s);
    assert!(s.tasks_finished > 0, "{}", s.text());
    assert!(s.text().contains("lifelong tasks finished"), "{}", s.text());
    let csv = std::fs::read_to_string(dir.path().join("steps.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|&h| h == "tasks_finished").unwrap();
    let per_step: u64 = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(col).unwrap().parse::<u64>().unwrap())
        .sum();
    assert_eq!(per_step, s.tasks_finished);
    // The next targets are the scenario's goals after the robots' rows: the same simulation
    // built here with that list finishes the same tasks, and with seeded draws instead others.
    let (grid, pairs) = harness::read_instance(&o.map, &o.scen).unwrap();
    let config = o
        .planning
        .apply(
            rhoplan::config::Settings {
                robots: o.agents,
                steps: o.steps,
                dynamic_share: o.dynamic_share,
                change_rate: o.change_rate,
                tasks: o.tasks,
                ..rhoplan::config::Settings::default()
            },
            harness::PLANNER,
        )
        .config()
        .unwrap();
    let finished = |list: bool| {
        let scenario =
            rhoplan::scenario::Scenario::from_map(grid.clone(), &config, Some(&pairs[..o.agents]))
                .unwrap();
        let mut sim = rhoplan::simulation::Simulation::new(&config, scenario).unwrap();
        if list {
            sim = sim.with_task_list(rhoplan::tasks::scen_task_list(&grid, &pairs, o.agents));
        }
        (0..o.steps).for_each(|_| {
            sim.step();
        });
        sim.finish().metrics.tasks_finished
    };
    assert_eq!(finished(true), s.tasks_finished);
    assert_ne!(
        finished(false),
        s.tasks_finished,
        "the list must matter here"
    );
}

#[test]
fn the_warehouse_harness_refuses_more_agents_than_rows() {
    let e = harness::run(&options(10_001, 1, None))
        .unwrap_err()
        .to_string();
    assert!(e.contains("fewer than the 10001 agents"), "{e}");
}

#[test]
#[ignore = "the full 10,000-agent run, about 25 minutes: cargo test --release --test commands large:: -- --ignored"]
fn ten_thousand_agents_for_500_steps_without_a_collision() {
    // The scale settings (BENCHMARKS.md): a time window, a 16-step replanning horizon and the
    // collision search bounded by the window.
    let mut o = options(10_000, 500, None);
    o.planning.policy = "window:adaptive".parse().unwrap();
    o.planning.replan_horizon = Some(16);
    o.planning.bounded_search = true;
    let s = harness::run(&o).unwrap();
    eprint!("{}", s.text());
    check(&s);
    assert_eq!(s.steps, 500);
}
