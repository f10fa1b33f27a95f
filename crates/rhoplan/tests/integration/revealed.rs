//! Obstacles revealed from outside (`Simulation::reveal_obstacle`): a host environment whose
//! map the robots discover tells the simulation of each obstacle they find; robots whose
//! paths cross it go round, the trace says so, and the validator accepts the obstacles added.

use rhoplan::config::Settings;
use rhoplan::map::{Grid, Position};
use rhoplan::motion::Motion;
use rhoplan::validation::{validate, ViolationKind};
use rhoplan::{RevealError, Scenario, Simulation};

/// A 7 × 3 open map, one robot from (0, 1) to (6, 1), static, under `settings`.
fn corridor(settings: Settings) -> Simulation {
    let config = Settings {
        robots: 1,
        steps: 30,
        change_rate: 0.0,
        ..settings
    }
    .config()
    .unwrap();
    let grid = Grid::new(7, 3).unwrap();
    let pairs = [(Position::new(0, 1), Position::new(6, 1))];
    let scenario = Scenario::from_map(grid, &config, Some(&pairs)).unwrap();
    Simulation::new(&config, scenario)
        .unwrap()
        .with_trace()
        .with_revealed_obstacles()
}

#[test]
fn a_robot_goes_round_an_obstacle_found_on_its_way() {
    for (name, settings) in [
        ("global", Settings::default()),
        (
            "limited view, unseen cells free",
            Settings {
                visibility: rhoplan::belief::Radius::Cells(2.0),
                communication: rhoplan::belief::Radius::Cells(2.0),
                unseen_cells: rhoplan::belief::UnseenCells::Free,
                ..Settings::default()
            },
        ),
        (
            "pibt",
            Settings {
                motion: Motion::Pibt,
                ..Settings::default()
            },
        ),
    ] {
        let mut sim = corridor(settings);
        sim.step();
        let wall = Position::new(3, 1);
        sim.reveal_obstacle(wall).unwrap();
        // Revealed twice: the same obstacle.
        sim.reveal_obstacle(wall).unwrap();
        let cell = sim.grid().cell_at(wall).unwrap();
        assert!(sim.grid().is_blocked(cell), "{name}: on the map at once");
        let outcome = sim.run();
        assert_eq!(outcome.metrics.arrived, 1, "{name}");
        let trace = outcome.trace.expect("a trace");
        assert!(trace.info.as_ref().unwrap().revealed);
        assert_eq!(
            trace.steps[1].added,
            vec![[3, 1]],
            "{name}: step 2's change"
        );
        assert!(trace.steps.iter().all(|s| s.positions[0] != [3, 1]));
        let report = validate(&trace);
        assert!(report.is_valid(), "{name}: {report}");
        // Without the mark the added obstacle breaks the count of the paper's model.
        let mut unmarked = trace.clone();
        unmarked.info.as_mut().unwrap().revealed = false;
        let report = validate(&unmarked);
        assert!(
            report
                .violations
                .iter()
                .any(|v| matches!(v.kind, ViolationKind::ObstacleCountChanged { .. })),
            "{name}: {report}"
        );
    }
}

#[test]
fn an_obstacle_that_cannot_be_revealed_is_an_error_that_names_it() {
    let config = Settings {
        robots: 2,
        change_rate: 0.0,
        ..Settings::default()
    }
    .config()
    .unwrap();
    let mut plain = Simulation::new(&config, Scenario::generate(&config).unwrap()).unwrap();
    assert_eq!(
        plain.reveal_obstacle(Position::new(0, 0)),
        Err(RevealError::NotEnabled)
    );
    let changing = Settings::default().config().unwrap();
    let mut sim = Simulation::new(&changing, Scenario::generate(&changing).unwrap())
        .unwrap()
        .with_revealed_obstacles();
    assert_eq!(
        sim.reveal_obstacle(Position::new(0, 0)),
        Err(RevealError::ChangingMap)
    );
    let mut sim = corridor(Settings::default());
    let off = Position::new(7, 0);
    assert_eq!(
        sim.reveal_obstacle(off),
        Err(RevealError::OffMap { cell: off })
    );
    let e = sim.reveal_obstacle(Position::new(0, 1)).unwrap_err();
    assert_eq!(e.to_string(), "cell (0, 1) is robot 0's cell");
    let e = sim.reveal_obstacle(Position::new(6, 1)).unwrap_err();
    assert_eq!(e.to_string(), "cell (6, 1) is robot 0's target");
}

#[test]
fn a_target_walled_off_is_cut_off_not_stalled() {
    // A wall across the corridor at x = 4 closes robot 0's target (6, 1) off; the robot waits
    // and retries. The end state reads that from the map: cut off, never stalled.
    for motion in [Motion::Hold, Motion::Pibt, Motion::Lacam, Motion::Joint] {
        let mut sim = corridor(Settings {
            motion,
            ..Settings::default()
        });
        sim.step();
        assert!(sim.cut_off_robots().is_empty(), "{motion:?}: a way exists");
        for y in 0..3 {
            sim.reveal_obstacle(Position::new(4, y)).unwrap();
        }
        // Past the stall watch's bound: a robot with a way home would count as stalled now.
        for _ in 0..rhoplan::motion::joint::STALL_STEPS + 8 {
            sim.step();
        }
        assert_eq!(sim.cut_off_robots(), vec![0], "{motion:?}");
        assert!(sim.stalled_robots().is_empty(), "{motion:?}");
        assert_ne!(sim.positions()[0], sim.targets()[0], "{motion:?}");
    }
}

#[test]
fn a_way_closed_past_the_joint_plans_window_counts_as_no_path_at_once() {
    // A 40 × 3 corridor, the joint layer's window 4 steps: a wall across x = 30 closes the
    // robot's target off far past the window, where no repair looks yet. Each step's
    // metrics read the robots' ways from the map, so the robot counts as having no path
    // from the step of the change on.
    let config = Settings {
        robots: 1,
        steps: 60,
        change_rate: 0.0,
        motion: Motion::Joint,
        plan_window: rhoplan::motion::joint::PlanWindow::Steps(4),
        ..Settings::default()
    }
    .config()
    .unwrap();
    let grid = Grid::new(40, 3).unwrap();
    let pairs = [(Position::new(0, 1), Position::new(39, 1))];
    let scenario = Scenario::from_map(grid, &config, Some(&pairs)).unwrap();
    let mut sim = Simulation::new(&config, scenario)
        .unwrap()
        .with_revealed_obstacles();
    assert_eq!(sim.step().no_path, 0);
    for y in 0..3 {
        sim.reveal_obstacle(Position::new(30, y)).unwrap();
    }
    assert_eq!(sim.step().no_path, 1, "the step of the change");
    assert_eq!(sim.step().no_path, 1, "the step after");
}
