//! A whole-process benchmark of the core: the paper's scenario at every ω of Table I under
//! several policies, single-threaded. `cargo run --release -p rhoplan-bench --bin sweep -- [SIMS] [bfs|astar]`

use std::time::Instant;

use rhoplan::config::Settings;
use rhoplan::simulation::run;

fn main() {
    let sims: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let rates = [
        0.0, 0.04, 0.4, 1.0, 2.0, 3.0, 4.0, 5.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0,
    ];
    let planner = match std::env::args().nth(2).as_deref() {
        Some("astar") => rhoplan::planning::PlannerKind::AStar,
        _ => rhoplan::planning::PlannerKind::Bfs,
    };
    let policies = ["none", "fixed:1", "fixed:2", "fixed:3", "adaptive"];
    let start = Instant::now();
    let mut runs = 0;
    for &omega in &rates {
        let t = Instant::now();
        let mut cs = 0;
        for policy in policies {
            for seed in 0..sims {
                let config = Settings {
                    change_rate: omega,
                    policy: policy.parse().expect("a policy"),
                    seed,
                    planner,
                    ..Settings::default()
                };
                let config = config.config().expect("valid settings");
                cs += run(&config).expect("a valid scenario").metrics.cs;
                runs += 1;
            }
        }
        println!(
            "ω = {omega:5}: {:7.2} ms per run, mean cs {:.1}",
            t.elapsed().as_secs_f64() * 1e3 / (sims as f64 * policies.len() as f64),
            cs as f64 / (sims as f64 * policies.len() as f64)
        );
    }
    let total = start.elapsed().as_secs_f64();
    println!(
        "{runs} runs in {total:.2} s: {:.2} ms per run",
        total * 1e3 / runs as f64
    );
}
