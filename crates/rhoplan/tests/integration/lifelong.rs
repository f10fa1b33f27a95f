//! Lifelong tasks (issue 15) end to end: a robot that reaches its target gets the next one. Every
//! run's trace passes the independent validator, whose task rules check from the trace alone
//! that a task ends only on its robot's target and that a new target is free and nobody else's;
//! the throughput is the tasks finished per step and stays below its bound n / d̄.

use rhoplan::config::{Config, Profile, Settings};
use rhoplan::map::Grid;
use rhoplan::motion::Motion;
use rhoplan::scenario::Scenario;
use rhoplan::simulation::Simulation;
use rhoplan::tasks::Tasks;
use rhoplan_testkit::fuzz::run_and_check;

fn lifelong(motion: Motion, robots: usize, steps: u32, seed: u64) -> Config {
    Settings {
        robots,
        steps,
        seed,
        motion,
        tasks: Tasks::Lifelong,
        ..Settings::default()
    }
    .config()
    .unwrap()
}

#[test]
fn lifelong_runs_are_valid_and_keep_finishing_tasks() {
    for motion in [Motion::Hold, Motion::Pibt] {
        for seed in [1, 2] {
            let c = lifelong(motion, 20, 300, seed);
            let out = run_and_check(&c, Scenario::generate(&c).unwrap());
            let m = &out.metrics;
            // Every robot finishes several tasks in 300 steps on a 50×50 map.
            assert!(m.tasks_finished > 3 * 20, "{motion:?} seed {seed}: {m:?}");
            let (throughput, bound) = (m.throughput.unwrap(), m.throughput_bound.unwrap());
            assert!(throughput < bound, "{throughput} ≥ bound {bound}");
            // The last third of the run finishes tasks as the first does (no decline into a
            // jam): at least half as many.
            let third = |i: usize| -> u32 {
                out.per_step[i * 100..(i + 1) * 100]
                    .iter()
                    .map(|s| s.tasks_finished)
                    .sum()
            };
            assert!(
                2 * third(2) >= third(0),
                "{motion:?}: {} then {}",
                third(0),
                third(2)
            );
            // Each finished task is a robot on its target, which then changes.
            let trace = out.trace.as_ref().unwrap();
            let mut targets: Vec<_> = trace.robots.iter().map(|r| r.target).collect();
            for step in &trace.steps {
                for task in &step.tasks {
                    let k = task.robot as usize;
                    assert_eq!(step.positions[k], targets[k], "step {}", step.t);
                    assert_ne!(task.target, targets[k]);
                    targets[k] = task.target;
                }
            }
        }
    }
}

#[test]
fn once_is_the_paper_and_records_no_task() {
    let c = Settings {
        robots: 20,
        steps: 100,
        ..Settings::default()
    }
    .config()
    .unwrap();
    let out = run_and_check(&c, Scenario::generate(&c).unwrap());
    assert_eq!(out.metrics.tasks_finished, 0);
    assert!(out.metrics.throughput.is_none() && out.metrics.throughput_bound.is_none());
    let trace = out.trace.unwrap();
    assert!(trace.steps.iter().all(|s| s.tasks.is_empty()));
    assert_eq!(trace.info.unwrap().tasks, None);
}

#[test]
fn a_task_list_is_taken_in_order_by_whoever_finishes() {
    // An open 8×8 map, ω = 0: every list cell is free, and a cell is skipped only while it is
    // another robot's target or the finishing robot's own cell.
    let grid = Grid::new(8, 8).unwrap();
    let c = Settings {
        robots: 3,
        steps: 120,
        change_rate: 0.0,
        tasks: Tasks::Lifelong,
        ..Settings::default()
    }
    .config()
    .unwrap();
    let scenario = Scenario {
        grid: grid.clone(),
        dynamic: Vec::new(),
        starts: vec![0, 7, 56],
        targets: vec![9, 14, 49],
    };
    let list: Vec<u32> = vec![63, 0, 27, 36, 7, 56, 18, 45];
    let out = Simulation::new(&c, scenario)
        .unwrap()
        .with_trace()
        .with_task_list(list.clone())
        .run();
    let trace = out.trace.unwrap();
    assert!(rhoplan::validation::validate(&trace).is_valid());
    let given: Vec<u32> = trace
        .steps
        .iter()
        .flat_map(|s| &s.tasks)
        .map(|t| grid.cell(t.target[0], t.target[1]))
        .collect();
    assert!(given.len() >= 10, "{given:?}");
    // The first round: the list in order, none taken yet (the initial targets are not in it).
    assert_eq!(given[..3], list[..3]);
    // The cursor only moves on: each cell given is the list cell after the one before it, or
    // one of the next four (a cell is skipped only while it is one of the 3 robots' targets,
    // the finishing robot's own among them), so never a cell out of order or a draw.
    let place = |c: u32| list.iter().position(|&l| l == c).expect("a list cell");
    for pair in given.windows(2) {
        let step = (place(pair[1]) + list.len() - place(pair[0])) % list.len();
        assert!((1..=4).contains(&step), "{pair:?} in {given:?}");
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
fn lifelong_on_a_warehouse_with_the_scale_profile() {
    // The peers' warehouse-10-20-10-2-1 with 200 robots, seeded tasks: the crowd keeps moving.
    let text = include_str!("../../../../tests/data/maps/warehouse-10-20-10-2-1.map");
    let grid =
        rhoplan::map::formats::parse_movingai_map(text, rhoplan::map::DEFAULT_MAX_CELLS).unwrap();
    let c = Profile::Scale
        .apply(Settings {
            robots: 200,
            steps: 300,
            change_rate: 0.0,
            tasks: Tasks::Lifelong,
            ..Settings::default()
        })
        .config()
        .unwrap();
    let out = run_and_check(&c, Scenario::from_map(grid, &c, None).unwrap());
    let m = &out.metrics;
    let (throughput, bound) = (m.throughput.unwrap(), m.throughput_bound.unwrap());
    assert!(
        throughput > 0.5 * bound,
        "{throughput} against {bound}: {m:?}"
    );
}

#[test]
fn a_list_of_only_the_robots_own_goals_falls_back_to_draws() {
    // A `.scen` with no rows beyond the robots': its goals are all robots' targets, so no list
    // cell ever fits and the seeded draw hands out the tasks.
    let c = lifelong(Motion::Pibt, 20, 200, 3);
    let scenario = Scenario::generate(&c).unwrap();
    let own = scenario.targets.clone();
    let out = Simulation::new(&c, scenario)
        .unwrap()
        .with_task_list(own)
        .run();
    assert!(out.metrics.tasks_finished > 20, "{:?}", out.metrics);
}

/// The cells of `grid` in a fixed, scattered order (a deterministic task list).
fn scattered_cells(grid: &Grid, count: usize) -> Vec<u32> {
    let free: Vec<u32> = (0..grid.len() as u32)
        .filter(|&c| grid.is_passable(c))
        .collect();
    (0..count).map(|i| free[(i * 7919) % free.len()]).collect()
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 17 s unoptimised")]
fn tasks_given_from_outside_are_the_streams_own() {
    // The same task list handed out by the simulation's stream, and by a caller through
    // `give_task` after each step (the same rule: the next list cell that fits): the same
    // run, byte for byte, and a trace the validator passes.
    for motion in [Motion::Pibt, Motion::Joint] {
        let c = lifelong(motion, 12, 200, 4);
        let scenario = Scenario::generate(&c).unwrap();
        let cells = scattered_cells(&scenario.grid, 400);
        let inside = Simulation::new(&c, scenario.clone())
            .unwrap()
            .with_trace()
            .with_task_list(cells.clone())
            .run();
        let mut sim = Simulation::new(&c, scenario)
            .unwrap()
            .with_trace()
            .with_external_tasks();
        let mut next = 0;
        for _ in 0..200 {
            sim.step();
            for k in 0..sim.positions().len() {
                let at = sim.positions()[k];
                if at != sim.targets()[k] {
                    continue;
                }
                let taken: Vec<u32> = sim.targets().to_vec();
                let fit = (0..cells.len()).find_map(|_| {
                    let c = cells[next];
                    next = (next + 1) % cells.len();
                    let fits = c != at && sim.grid().is_passable(c) && !taken.contains(&c);
                    fits.then_some(c)
                });
                let cell = fit.expect("a list of 400 cells always has one that fits");
                let target = sim.grid().position(cell);
                sim.give_task(k, target).unwrap();
            }
        }
        let outside = sim.finish();
        assert!(inside.metrics.tasks_finished > 12, "{:?}", inside.metrics);
        assert_eq!(outside.metrics, inside.metrics, "{motion:?}");
        for (a, b) in outside.per_step.iter().zip(&inside.per_step) {
            assert_eq!(a, b, "{motion:?}");
        }
        assert_eq!(outside.trace, inside.trace, "{motion:?}");
        let report = rhoplan::validation::validate(outside.trace.as_ref().unwrap());
        assert!(report.is_valid(), "{report}");
    }
}

#[test]
fn a_task_that_cannot_be_given_is_an_error_that_names_it() {
    use rhoplan::map::Position;
    use rhoplan::TaskError;
    let once = Settings {
        robots: 2,
        ..Settings::default()
    }
    .config()
    .unwrap();
    let mut sim = Simulation::new(&once, Scenario::generate(&once).unwrap()).unwrap();
    assert_eq!(
        sim.give_task(0, Position::new(0, 0)),
        Err(TaskError::NotLifelong)
    );
    let c = lifelong(Motion::Pibt, 2, 400, 1);
    let mut sim = Simulation::new(&c, Scenario::generate(&c).unwrap())
        .unwrap()
        .with_external_tasks();
    assert_eq!(
        sim.give_task(0, Position::new(0, 0)),
        Err(TaskError::BeforeFirstStep)
    );
    sim.step();
    let e = sim.give_task(5, Position::new(0, 0)).unwrap_err();
    assert_eq!(e.to_string(), "robot 5: there are 2 robots");
    // A robot still on its way has not finished its task.
    let k = (0..2)
        .find(|&k| sim.positions()[k] != sim.targets()[k])
        .unwrap();
    let e = sim.give_task(k, Position::new(0, 0)).unwrap_err();
    assert!(matches!(e, TaskError::NotOnTarget { .. }), "{e}");
    assert!(e.to_string().contains("its task is not finished"), "{e}");
    // Run until robot 0 stands on its target, then ask for bad targets.
    while sim.positions()[0] != sim.targets()[0] {
        sim.step();
        assert!(sim.time() < 400, "robot 0 never arrived");
    }
    let grid = sim.grid().clone();
    let other = grid.position(sim.targets()[1]);
    let off = Position::new(grid.width(), 0);
    assert!(matches!(
        sim.give_task(0, off),
        Err(TaskError::OffMap { .. })
    ));
    assert_eq!(
        sim.give_task(0, other),
        Err(TaskError::Taken {
            robot: 0,
            target: other,
            other: 1
        })
    );
    let own = grid.position(sim.positions()[0]);
    assert!(matches!(
        sim.give_task(0, own),
        Err(TaskError::NotFree { .. })
    ));
    if let Some(wall) = (0..grid.len() as u32).find(|&c| !grid.is_passable(c)) {
        assert!(matches!(
            sim.give_task(0, grid.position(wall)),
            Err(TaskError::NotFree { .. })
        ));
    }
}
