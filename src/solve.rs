//! `rhoplan solve`: one-shot MAPF on a MovingAI map, shaped like lacam3's command line.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::anyhow;
use clap::Args;
use rhoplan::solve::{solve as solve_instance, Solution, SolveSettings};

use crate::error::{CliError, CliResult};
use crate::files::{check_distinct, check_output, write_atomic, Named};
use crate::plan::{write_plan, PlanFormat, PlanSummary};
use crate::settings::{parse_robots, read_map, read_scen, RobotCount};

fn parse_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 1e7 => Ok(v),
        Ok(_) => Err(format!(
            "{s}: the time limit is a number of seconds above 0"
        )),
        Err(_) => Err(format!("'{s}' is not a number of seconds")),
    }
}

/// Flags of `rhoplan solve`.
#[derive(Debug, Args)]
pub struct SolveArgs {
    /// The map: MovingAI `.map` (or a plain text grid). Its obstacles stand still.
    #[arg(value_name = "MAP")]
    pub map: PathBuf,
    /// The scenario: MovingAI `.scen`, agent k going from the start to the goal of row k.
    #[arg(value_name = "SCEN")]
    pub scen: PathBuf,
    /// How many agents: the scenario's first N rows, or all of them.
    #[arg(short = 'N', long, value_name = "N|all", default_value = "all", value_parser = parse_robots)]
    pub agents: RobotCount,
    /// Seconds for the solve: no refinement round starts and no step is executed after it
    /// (the first plan itself is bounded by its work budget, not by the clock). The
    /// refinement stops at its rounds or at the limit, whichever comes first (at the limit the
    /// plan depends on the machine's speed; the summary says so).
    #[arg(short = 't', long, value_name = "SECONDS", default_value = "60", value_parser = parse_seconds)]
    pub time_limit: f64,
    /// Rounds of large-neighbourhood refinement of the first plan, 0 to 1000000.
    #[arg(long, value_name = "N", default_value_t = rhoplan::config::DEFAULT_REFINE_ROUNDS)]
    pub refine_rounds: u32,
    /// Write the plan here [default: SCEN's name with .plan.txt (.json, .csv for --format),
    /// in the current folder].
    #[arg(short = 'o', long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// The plan file's format: lacam (lacam3's result file, which mapf-visualizer reads), json
    /// or csv [default: from --out's extension, else lacam].
    #[arg(long, value_name = "FORMAT")]
    pub format: Option<PlanFormat>,
    /// The seed of the refinement's random choices.
    #[arg(short = 's', long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Run `rhoplan solve`: exit 0 solved, 1 not solved in time (the partial plan is written,
/// marked unsolved), 2 bad input.
pub fn solve(args: SolveArgs) -> CliResult {
    if args.refine_rounds > 1_000_000 {
        return Err(CliError::input(anyhow!(
            "--refine-rounds {}: at most 1000000",
            args.refine_rounds
        )));
    }
    let format = args
        .format
        .or_else(|| args.out.as_deref().map(PlanFormat::of_file_name))
        .unwrap_or(PlanFormat::Lacam);
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&args.scen, format));
    check_output(&out)?;
    check_distinct(&[
        Named::input("MAP", &args.map),
        Named::input("SCEN", &args.scen),
        Named::output("--out", &out),
    ])?;
    let grid = read_map(&args.map, rhoplan::map::DEFAULT_MAX_CELLS)?;
    let rows = read_scen(&args.scen, &grid, &args.map)?;
    let n = match args.agents {
        RobotCount::All => rows.len(),
        RobotCount::Count(0) => {
            return Err(CliError::input(anyhow!(
                "-N 0: give at least 1 agent, or `all`"
            )))
        }
        RobotCount::Count(n) if n <= rows.len() => n,
        RobotCount::Count(n) => {
            return Err(CliError::input(anyhow!(
                "-N {n}: {} has only {} agents (rows); give at most {} or `all`",
                args.scen.display(),
                rows.len(),
                rows.len()
            )))
        }
    };
    let started = Instant::now();
    let settings = SolveSettings {
        seed: args.seed,
        refine_rounds: args.refine_rounds,
        until: Some(started + Duration::from_secs_f64(args.time_limit)),
        ..SolveSettings::for_grid(&grid)
    };
    // Either kind of SolveError is the scenario's fault: an input error.
    let solution = solve_instance(&grid, &rows[..n], &settings)
        .map_err(|e| CliError::input(anyhow!("{}: {e}", args.scen.display())))?;
    // The plan's own check, independent of the planner's bookkeeping.
    let report = rhoplan::validation::validate(&solution.to_trace(&grid));
    if !report.is_valid() {
        return Err(CliError::failure(anyhow!(
            "the plan found is not valid (a bug; please report it):\n{report}"
        )));
    }
    let map_file = args
        .map
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    let summary = PlanSummary {
        map_file,
        solved: solution.solved,
        soc: solution.sum_of_costs,
        soc_lb: solution.sum_of_costs_lower_bound,
        makespan: solution.makespan,
        makespan_lb: solution.makespan_lower_bound,
        sum_of_loss: solution.sum_of_loss,
        comp_time_ms: solution.seconds * 1000.0,
        seed: args.seed,
    };
    write_atomic(&out, |w| {
        write_plan(
            w,
            format,
            &grid,
            &summary,
            &solution.configurations,
            &solution.targets,
        )
    })?;
    if !args.quiet {
        print_summary(&args, &grid, rows.len(), &solution, &out, format)?;
    }
    if solution.solved {
        Ok(())
    } else {
        Err(CliError::failure(anyhow!(
            "not solved: {} of {n} agents on their goals after {} steps, in {:.1} s{}; the \
             partial plan is in {} (solved=0)",
            solution.configurations.last().map_or(0, |c| c
                .iter()
                .zip(&solution.targets)
                .filter(|(a, b)| a == b)
                .count()),
            solution.makespan,
            solution.seconds,
            if solution.stopped_by_time {
                format!(" (the time limit, {} s)", args.time_limit)
            } else {
                String::new()
            },
            out.display()
        )))
    }
}

/// `SCEN`'s stem with `.plan.txt` (or `.plan.json`, `.plan.csv`), in the current folder.
fn default_out(scen: &Path, format: PlanFormat) -> PathBuf {
    let stem = scen
        .file_stem()
        .map_or_else(|| "plan".into(), |s| s.to_string_lossy().into_owned());
    PathBuf::from(format!("{stem}.plan.{}", format.extension()))
}

fn ratio(value: u64, bound: u64) -> String {
    if bound == 0 {
        "-".to_string()
    } else {
        format!("{:.3}", value as f64 / bound as f64)
    }
}

fn print_summary(
    args: &SolveArgs,
    grid: &rhoplan::map::Grid,
    rows: usize,
    s: &Solution,
    out: &Path,
    format: PlanFormat,
) -> CliResult {
    let n = s.targets.len();
    outln!(
        "rhoplan solve: {} ({}×{}), {n} of {rows} agents, seed {}",
        args.map.display(),
        grid.width(),
        grid.height(),
        args.seed
    )?;
    let first = if s.first_plan_robots as usize == n {
        format!("first solution in {:.2} s", s.first_plan_seconds)
    } else {
        format!(
            "first plan in {:.2} s with {} of {n} agents (the rest planned as it ran)",
            s.first_plan_seconds, s.first_plan_robots
        )
    };
    outln!(
        "  solved {}: {:.2} s in all, {first}, {} refinement rounds{}",
        if s.solved { "yes" } else { "no" },
        s.seconds,
        s.refine_rounds,
        if s.stopped_by_time {
            " (stopped by the time limit: the plan depends on the machine's speed)"
        } else {
            ""
        }
    )?;
    outln!(
        "  sum of costs {} (lower bound {}, ratio {}); makespan {} (lower bound {}, ratio {}); \
         sum of loss {}",
        s.sum_of_costs,
        s.sum_of_costs_lower_bound,
        ratio(s.sum_of_costs, s.sum_of_costs_lower_bound),
        s.makespan,
        s.makespan_lower_bound,
        ratio(u64::from(s.makespan), u64::from(s.makespan_lower_bound)),
        s.sum_of_loss
    )?;
    let what = match format {
        PlanFormat::Lacam => "lacam3's format; mapf-visualizer reads it with the map",
        PlanFormat::Json => "JSON",
        PlanFormat::Csv => "CSV",
    };
    outln!("  wrote {} ({what})", out.display())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_limits_are_positive_seconds() {
        assert_eq!(parse_seconds("2.5"), Ok(2.5));
        for bad in ["0", "-1", "nan", "inf", "x"] {
            assert!(parse_seconds(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_default_plan_file_is_named_after_the_scenario() {
        let p = default_out(Path::new("a/b/random-1.scen"), PlanFormat::Lacam);
        assert_eq!(p, PathBuf::from("random-1.plan.txt"));
        let p = default_out(Path::new("x.scen"), PlanFormat::Json);
        assert_eq!(p, PathBuf::from("x.plan.json"));
    }
}
