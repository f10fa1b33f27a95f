//! The static case (ω = 0) of the paper's scenario: Table I's 50×50 map, α = 25 %, 150 steps,
//! adaptive policy, on the 50 seeds `rhoplan paper` uses at ω = 0 (`run_seed(1, sim)`,
//! sim 0…49), for each robot count given (default 20 and 100). Prints per instance the sum of
//! costs, the makespan, the robots arrived and the time (setup + run), then a summary; checks
//! every executed motion with the independent trace validator (exit 1 on a violation).
//!
//! `cargo run --release -p rhoplan-bench --bin static -- [ROBOTS...]`

use std::time::Instant;

use rhoplan::experiments::{RunKey, Stage, Study, StudyPolicy};
use rhoplan::range::{OmegaSource, RangePolicy};
use rhoplan::simulation::Simulation;
use rhoplan::validation::validate;

fn main() {
    let counts: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("a robot count"))
        .collect();
    let counts = if counts.is_empty() {
        vec![20, 100]
    } else {
        counts
    };
    let mut failed = false;
    for robots in counts {
        let study = Study {
            rates: vec![0.0],
            robots,
            policies: vec![StudyPolicy::range(RangePolicy::Adaptive(
                OmegaSource::Estimated,
            ))],
            ..Study::default()
        };
        println!("robots,sim,seed,arrived,all_arrived,sum_of_costs,makespan,cs,safety_waits,ms");
        let mut rows = Vec::new();
        for sim in 0..study.sims {
            let key = RunKey {
                stage: Stage::Algorithm,
                rate: 0,
                policy: 0,
                motion: 0,
                sim,
            };
            let t = Instant::now();
            let config = study
                .config(&key, &Default::default())
                .expect("a valid study");
            let scenario = study.scenario(&key, &config).expect("a valid scenario");
            let outcome = Simulation::new(&config, scenario)
                .expect("valid settings")
                .with_trace()
                .run();
            let ms = t.elapsed().as_secs_f64() * 1e3;
            let report = validate(outcome.trace.as_ref().expect("a trace"));
            if !report.is_valid() {
                eprintln!("robots {robots}, sim {sim}: invalid motion:\n{report}");
                failed = true;
            }
            let m = &outcome.metrics;
            println!(
                "{robots},{sim},{},{},{},{},{},{},{},{ms:.1}",
                config.scenario.seed,
                m.arrived,
                m.arrived == m.robots,
                m.sum_of_costs,
                m.makespan.map_or_else(String::new, |v| v.to_string()),
                m.cs,
                m.safety_waits
            );
            rows.push((m.arrived == m.robots, m.sum_of_costs as f64, ms));
        }
        let n = rows.len() as f64;
        let all = rows.iter().filter(|r| r.0).count();
        let soc: Vec<f64> = rows.iter().map(|r| r.1).collect();
        let ms: Vec<f64> = rows.iter().map(|r| r.2).collect();
        let (lo, hi) = min_max(&soc);
        let (tlo, thi) = min_max(&ms);
        println!(
            "# {robots} robots: {all}/{} instances with every robot arrived; sum of costs mean \
             {:.1}, min {lo}, max {hi}; time per instance mean {:.1} ms, min {tlo:.1}, max \
             {thi:.1} (setup, run and trace; validation apart)",
            rows.len(),
            soc.iter().sum::<f64>() / n,
            ms.iter().sum::<f64>() / n
        );
    }
    if failed {
        std::process::exit(1);
    }
}

fn min_max(v: &[f64]) -> (f64, f64) {
    (
        v.iter().copied().fold(f64::INFINITY, f64::min),
        v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    )
}
