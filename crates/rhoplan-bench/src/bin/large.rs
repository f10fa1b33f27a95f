//! A whole-process benchmark of one large step: n robots on a W×H map with α = 25 % at
//! ω = 1 %; prints the median and mean wall time per simulated step and the run's counts.
//! `cargo run --release -p rhoplan-bench --bin large -- [ROBOTS] [SIDE] [STEPS] [bfs|astar] [POLICY] [full|repair] [HORIZON] [bounded]`
//! (defaults: 1000 256 100 bfs adaptive full, whole-path replanning, whole-path collision
//! search; `bounded` sets `bounded_search`), or `… [ROBOTS] [SIDE] [STEPS] scale [full|repair]
//! [MOTION]`: `--profile scale` (its settings, the motion layer `joint` among them, or MOTION:
//! `lacam`, `pibt`), with full replanning or local repair. `RAYON_NUM_THREADS=1` keeps it on
//! one core.

use std::time::Instant;

use rhoplan::config::Settings;
use rhoplan::scenario::Scenario;
use rhoplan::simulation::Simulation;

fn main() {
    let arg = |i: usize, default: u64| -> u64 {
        std::env::args()
            .nth(i)
            .and_then(|s| s.parse().ok())
            .unwrap_or(default)
    };
    let (robots, side, steps) = (arg(1, 1000), arg(2, 256), arg(3, 100));
    let scale = std::env::args().nth(4).as_deref() == Some("scale");
    let config = if scale {
        rhoplan::config::Profile::Scale
            .apply(Settings {
                width: side as u32,
                height: side as u32,
                robots: robots as usize,
                change_rate: 1.0,
                steps: steps as u32,
                replanning: match std::env::args().nth(5).as_deref() {
                    Some("repair") => rhoplan::repair::Replanning::Repair,
                    _ => rhoplan::repair::Replanning::Full,
                },
                ..Settings::default()
            })
            .with_motion(std::env::args().nth(6).as_deref())
    } else {
        Settings {
            width: side as u32,
            height: side as u32,
            robots: robots as usize,
            change_rate: 1.0,
            steps: steps as u32,
            planner: match std::env::args().nth(4).as_deref() {
                Some("astar") => rhoplan::planning::PlannerKind::AStar,
                _ => rhoplan::planning::PlannerKind::Bfs,
            },
            policy: std::env::args()
                .nth(5)
                .map_or(Ok(rhoplan::range::RangePolicy::default()), |s| s.parse())
                .expect("a range policy"),
            replanning: match std::env::args().nth(6).as_deref() {
                Some("repair") => rhoplan::repair::Replanning::Repair,
                _ => rhoplan::repair::Replanning::Full,
            },
            replan_horizon: std::env::args().nth(7).and_then(|s| s.parse().ok()),
            bounded_search: std::env::args().nth(8).as_deref() == Some("bounded"),
            ..Settings::default()
        }
    };
    let config = config.config().expect("valid settings");
    let t0 = Instant::now();
    let scenario = Scenario::generate(&config).expect("a valid scenario");
    let mut sim = Simulation::new(&config, scenario).expect("valid settings");
    let setup = t0.elapsed();
    let mut times = Vec::new();
    for _ in 0..steps {
        let t = Instant::now();
        sim.step();
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let m = sim.finish().metrics;
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    times.sort_by(f64::total_cmp);
    println!(
        "{robots} robots, {side}×{side}, {steps} steps: setup {:.1} ms, step median {:.2} ms, mean {mean:.2} ms, max {:.2} ms",
        setup.as_secs_f64() * 1e3,
        times[times.len() / 2],
        times[times.len() - 1]
    );
    let peak = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .map(|l| l["VmHWM:".len()..].trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    println!("peak memory (VmHWM) {peak}");
    println!(
        "sum of path lengths {} sum of costs {}",
        m.sum_of_path_lengths, m.sum_of_costs
    );
    if m.joint_repairs > 0 {
        println!(
            "joint repairs {}, of them rejoining an old path {}",
            m.joint_repairs, m.joint_rejoined
        );
    }
    println!(
        "cs {} cf {} detours {} space-time replans {} failed {} replans {} no-path steps {} safety waits {} executed collisions {} arrived {}/{}",
        m.cs, m.cf, m.detours, m.space_time_replans, m.failed_resolutions, m.replans, m.no_path, m.safety_waits, m.executed_collisions, m.arrived, m.robots
    );
}

/// The profile's config with the motion layer `motion` instead of its own, if given.
trait WithMotion {
    fn with_motion(self, motion: Option<&str>) -> Self;
}

impl WithMotion for Settings {
    fn with_motion(self, motion: Option<&str>) -> Self {
        match motion {
            Some(m) => Settings {
                motion: match m {
                    "hold" => rhoplan::motion::Motion::Hold,
                    "pibt" => rhoplan::motion::Motion::Pibt,
                    "lacam" => rhoplan::motion::Motion::Lacam,
                    "joint" => rhoplan::motion::Motion::Joint,
                    _ => panic!("a motion layer: hold, pibt, lacam or joint"),
                },
                ..self
            },
            None => self,
        }
    }
}
