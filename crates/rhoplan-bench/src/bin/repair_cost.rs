//! What local repair costs against full replanning: the same scenarios run in both modes, with
//! the paths' lengths, the sum of costs, arrivals, replans and CPU time side by side (repair
//! with `repair_slack` 8, the default, and 32; and both with a replanning horizon of 16 steps).
//! `cargo run --release -p rhoplan-bench --bin repair_cost -- [SEEDS]`
//!
//! Scenarios: the paper's (50×50, 20 robots, ω = 5 %, 150 steps), and a large one (256×256,
//! 500 robots, ω = 1 %, 600 steps, A*, `window:adaptive`), each over seeds 1..=SEEDS (5).

use std::time::Instant;

use rhoplan::config::Settings;
use rhoplan::planning::PlannerKind;
use rhoplan::repair::Replanning;
use rhoplan::simulation::run;

fn main() {
    let seeds: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let paper = Settings::default();
    let large = Settings {
        width: 256,
        height: 256,
        robots: 500,
        change_rate: 1.0,
        steps: 600,
        planner: PlannerKind::AStar,
        policy: "window:adaptive".parse().expect("a policy"),
        ..Settings::default()
    };
    println!(
        "scenario | mode | arrived | sum of path lengths | sum of costs | replans | cs | CPU s"
    );
    for (name, base) in [("paper 50x50 n=20", paper), ("256x256 n=500", large)] {
        for (mode, slack, horizon) in [
            (Replanning::Full, 0, None),
            (Replanning::Repair, 8, None),
            (Replanning::Repair, 32, None),
            (Replanning::Full, 0, Some(16)),
            (Replanning::Repair, 8, Some(16)),
        ] {
            let (mut arrived, mut robots, mut lengths, mut costs, mut replans, mut cs) =
                (0, 0, 0, 0, 0, 0);
            let t = Instant::now();
            for seed in 1..=seeds {
                let config = Settings {
                    seed,
                    replanning: mode,
                    repair_slack: slack,
                    replan_horizon: horizon,
                    ..base.clone()
                };
                let config = config.config().expect("valid settings");
                let m = run(&config).expect("a valid scenario").metrics;
                assert_eq!(m.executed_collisions, 0, "seed {seed}");
                arrived += m.arrived;
                robots += m.robots;
                lengths += m.sum_of_path_lengths;
                costs += m.sum_of_costs;
                replans += m.replans;
                cs += m.cs;
            }
            println!(
                "{name} | {}{} | {arrived}/{robots} | {lengths} | {costs} | {replans} | {cs} | {:.2}",
                mode.name(),
                match (mode, horizon) {
                    (Replanning::Repair, None) => format!(" (slack {slack})"),
                    (Replanning::Repair, Some(h)) => format!(" (slack {slack}, horizon {h})"),
                    (_, Some(h)) => format!(" (horizon {h})"),
                    _ => String::new(),
                },
                t.elapsed().as_secs_f64()
            );
        }
    }
}
