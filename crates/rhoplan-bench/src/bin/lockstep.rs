//! Two runs of one lifelong warehouse scenario in lockstep, one step each in turn, each on a
//! thread pool of its own size and with its own range policy: by default the same policy on
//! one thread and on two, whose outcomes must then be the same (checked at every step). The
//! time each run spends per part (avoidance, collision search, planning, the whole step) is
//! summed over the steps, so that the machine's drift, which moves whole-process timings by
//! 10–25 % between runs, weighs on both alike.
//!
//! `cargo run --release -p rhoplan-bench --bin lockstep -- [--agents N] [--steps N]
//! [--threads 1,2] [--policies window:3,window:3]` (warehouse-20-40-10-2-2, ω = 0,
//! `--profile scale --motion lacam --space-time-replan false`, lifelong tasks from the
//! scenario's goals: the collision avoidance's calls made ahead are what it measures, and the
//! layer `joint` makes none inside its plan's window).

use std::time::Instant;

use clap::Parser;
use rhoplan::config::{Profile, Settings};
use rhoplan::range::RangePolicy;
use rhoplan::scenario::Scenario;
use rhoplan::simulation::Simulation;
use rhoplan::tasks::{scen_task_list, Tasks};

/// The lockstep comparison.
#[derive(Debug, Parser)]
struct Args {
    /// Robots: the first N rows of the scenario.
    #[arg(long, default_value_t = 10_000)]
    agents: usize,
    /// Steps to simulate.
    #[arg(long, default_value_t = 300)]
    steps: u32,
    /// The map and the scenario.
    #[command(flatten)]
    files: rhoplan_bench::WarehouseFiles,
    /// The two runs' thread pools.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    threads: Vec<usize>,
    /// The two runs' range policies.
    #[arg(long, value_delimiter = ',', default_value = "window:3,window:3")]
    policies: Vec<String>,
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    anyhow::ensure!(
        a.threads.len() == 2 && a.policies.len() == 2,
        "--threads and --policies take two values each, for the two runs (e.g. 1,2)"
    );
    let (grid, pairs) = rhoplan_bench::warehouse::read_instance(&a.files.map, &a.files.scen)?;
    let configs = a
        .policies
        .iter()
        .map(|policy| -> anyhow::Result<Settings> {
            Ok(Settings {
                robots: a.agents,
                steps: a.steps,
                change_rate: 0.0,
                tasks: Tasks::Lifelong,
                policy: policy.parse::<RangePolicy>().map_err(anyhow::Error::msg)?,
                space_time_replan: false,
                motion: rhoplan::motion::Motion::Lacam,
                ..Profile::Scale.apply(Settings::default())
            })
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let n = a.agents.min(pairs.len());
    let make = |config: &Settings| -> anyhow::Result<Simulation> {
        let robots = config.robots;
        let config = config.config()?;
        let scenario = Scenario::from_map(grid.clone(), &config, Some(&pairs[..n]))?;
        Ok(Simulation::new(&config, scenario)?
            .with_task_list(scen_task_list(&grid, &pairs, robots)))
    };
    let pools = a
        .threads
        .iter()
        .map(|&threads| rayon::ThreadPoolBuilder::new().num_threads(threads).build())
        .collect::<Result<Vec<_>, _>>()?;
    let same = configs[0] == configs[1];
    let mut sims = [make(&configs[0])?, make(&configs[1])?];
    let mut step_seconds = [0.0; 2];
    for t in 1..=a.steps {
        let mut metrics = Vec::new();
        for (k, sim) in sims.iter_mut().enumerate() {
            let started = Instant::now();
            metrics.push(pools[k].install(|| sim.step()));
            step_seconds[k] += started.elapsed().as_secs_f64();
        }
        anyhow::ensure!(
            !same || metrics[0] == metrics[1],
            "step {t}: the two runs differ"
        );
    }
    for (k, sim) in sims.into_iter().enumerate() {
        let ahead = sim.avoidance_calls_ahead();
        let (fields, bytes) = sim.pibt_usage().unwrap_or_default();
        let o = sim.finish();
        let t = o.timings;
        println!(
            "{}, {} thread(s): step {:.2} s, avoidance {:.2} s, search {:.2} s, planning \
             {:.2} s, calls made ahead and used {ahead} of {}, tasks finished {}, distance fields made {fields}, motion layer {} MiB",
            a.policies[k],
            a.threads[k],
            step_seconds[k],
            t.avoidance_seconds,
            t.search_seconds,
            t.planning_seconds,
            o.metrics.cs,
            o.metrics.tasks_finished,
            bytes >> 20
        );
    }
    Ok(())
}
