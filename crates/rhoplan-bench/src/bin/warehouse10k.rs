//! The 10,000-agent warehouse scenario with dynamic obstacles: the MovingAI map
//! `warehouse-20-40-10-2-2` (340×164) and the first n rows of its 10,000-agent scenario
//! (`tests/data/large/`), a share of the map's obstacles dynamic, ≥ 500 steps, tasks once or
//! lifelong (`--tasks`). Reports steps per second, the median step, the arrival rate (lifelong:
//! the tasks finished) over time (`steps.csv`, `arrivals.svg`/`.png`), the peak memory
//! (VmHWM) and checks the executed motion with the independent trace validator: any collision
//! (or other violation) is printed and the exit code is 1.
//!
//! `cargo run --release -p rhoplan-bench --bin warehouse10k -- [--agents N] [--steps N] [--out DIR] …`
//! (`--help` lists the flags). The test `tests/commands/large.rs` runs it (ignored by default).

use rhoplan_bench::warehouse as harness;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use rhoplan::tasks::Tasks;

/// The 10,000-agent warehouse run.
#[derive(Debug, Parser)]
struct Args {
    /// Robots: the first N rows of the scenario.
    #[arg(long, default_value_t = 10_000)]
    agents: usize,
    /// Steps to simulate.
    #[arg(long, default_value_t = 500)]
    steps: u32,
    /// % of the map's obstacles that are dynamic (the others stay as shelves and walls).
    #[arg(long, default_value_t = 5.0)]
    dynamic_share: f64,
    /// ω: % of the dynamic obstacles changed per step.
    #[arg(long, default_value_t = 1.0)]
    change_rate: f64,
    /// Policy, planner (default astar), seed, replanning.
    #[command(flatten)]
    planning: rhoplan_bench::Planning,
    /// The map and the scenario.
    #[command(flatten)]
    files: rhoplan_bench::WarehouseFiles,
    /// Tasks: once (each robot to its row's goal) or lifelong (a robot that arrives gets the
    /// next goal of the scenario's rows after the robots' own, in order).
    #[arg(long, default_value = "once", value_parser = rhoplan_bench::parse_tasks)]
    tasks: Tasks,
    /// Output folder (steps.csv, arrivals.svg/.png, summary.txt).
    #[arg(long, default_value = "results/warehouse10k")]
    out: PathBuf,
    /// A progress line on stderr every N steps (0: none).
    #[arg(long, default_value_t = 10)]
    progress: u32,
}

fn main() -> ExitCode {
    let a = Args::parse();
    let options = harness::Options {
        map: a.files.map,
        scen: a.files.scen,
        agents: a.agents,
        steps: a.steps,
        dynamic_share: a.dynamic_share,
        change_rate: a.change_rate,
        planning: a.planning,
        tasks: a.tasks,
        out: Some(a.out.clone()),
        progress: a.progress,
    };
    match harness::run(&options) {
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
        Ok(s) => {
            print!("{}", s.text());
            println!("→ {}", a.out.display());
            if s.violations > 0 || s.executed_collisions > 0 {
                eprintln!("error: the executed motion is not collision-free (see above)");
                ExitCode::from(1)
            } else {
                ExitCode::SUCCESS
            }
        }
    }
}
