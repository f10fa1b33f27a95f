//! `rhoplan lorr`: the League of Robot Runners' problems and output files (2023 rules).

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use clap::{Args, Subcommand};
use rhoplan::lorr::{replay, Output, Problem, ProblemFile};

use crate::error::{CliError, CliResult};
use crate::files::read_text;

/// Flags of `rhoplan lorr`.
#[derive(Debug, Args)]
pub struct LorrArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: LorrCommand,
}

/// The subcommands of `rhoplan lorr`.
#[derive(Debug, Subcommand)]
pub enum LorrCommand {
    /// Replay a solution (the competition's output JSON) on its problem under the
    /// competition's rules, recompute its errands finished, sum of costs, makespan and events,
    /// and compare them with the file's. Exit 0 when they agree, 1 when they do not.
    Check(CheckArgs),
}

/// Flags of `rhoplan lorr check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The problem: the competition's JSON (`mapFile`, `agentFile`, `taskFile`, …; paths
    /// relative to its folder).
    #[arg(value_name = "PROBLEM")]
    pub problem: PathBuf,
    /// The solution: an output JSON of the competition (unzipped). Its `plannerPaths` are
    /// replayed through the competition's filter (its `actualPaths` when it has none).
    #[arg(value_name = "SOLUTION")]
    pub solution: PathBuf,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Run `rhoplan lorr`.
pub fn lorr(args: LorrArgs) -> CliResult {
    match args.command {
        LorrCommand::Check(a) => check(a),
    }
}

fn json<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<T, CliError> {
    let text = read_text(path)?;
    serde_json::from_str(&text).map_err(|e| {
        CliError::input(anyhow!(
            "{}:{}:{}: not a {what}: {e}",
            path.display(),
            e.line(),
            e.column()
        ))
    })
}

/// Read a problem file and the files it names.
pub fn read_problem(path: &Path) -> Result<Problem, CliError> {
    let file: ProblemFile = json(path, "LoRR problem file")?;
    let folder = path.parent().unwrap_or(Path::new("."));
    let named = |name: &str| folder.join(name);
    let (map, agents, tasks) = (
        named(&file.map_file),
        named(&file.agent_file),
        named(&file.task_file),
    );
    let problem = Problem::new(
        &file,
        &read_text(&map)?,
        &read_text(&agents)?,
        &read_text(&tasks)?,
    );
    problem.map_err(|e| {
        let at = match &e {
            rhoplan::lorr::LorrError::Map(_) => map.display().to_string(),
            rhoplan::lorr::LorrError::Locations { file: "agents", .. } => {
                agents.display().to_string()
            }
            rhoplan::lorr::LorrError::Locations { .. } => tasks.display().to_string(),
            _ => path.display().to_string(),
        };
        CliError::input(anyhow!("{at}: {e}"))
    })
}

fn check(args: CheckArgs) -> CliResult {
    let problem = read_problem(&args.problem)?;
    let solution: Output = json(&args.solution, "LoRR output file")?;
    let ours = replay(problem, &solution)
        .map_err(|e| CliError::input(anyhow!("{}: {e}", args.solution.display())))?;
    let o = &ours.output;
    let mut rows = vec![
        ("AllValid", solution.all_valid.clone(), o.all_valid.clone()),
        (
            "numTaskFinished",
            solution.num_task_finished.to_string(),
            o.num_task_finished.to_string(),
        ),
        (
            "sumOfCost",
            solution.sum_of_cost.to_string(),
            o.sum_of_cost.to_string(),
        ),
        (
            "makespan",
            solution.makespan.to_string(),
            o.makespan.to_string(),
        ),
    ];
    if ours.planned {
        let differ = (0..o.actual_paths.len())
            .find(|&k| solution.actual_paths.get(k) != o.actual_paths.get(k))
            .map_or_else(|| "same".to_string(), |k| format!("robot {k} differs"));
        rows.push(("actualPaths", "as in the file".into(), differ));
    }
    if !solution.events.is_empty() {
        let differ = (0..o.events.len())
            .find(|&k| solution.events.get(k) != o.events.get(k))
            .map_or_else(|| "same".to_string(), |k| format!("robot {k} differs"));
        rows.push(("events", "as in the file".into(), differ));
    }
    let agree = rows
        .iter()
        .all(|(_, theirs, mine)| theirs == mine || mine == "same");
    if !args.quiet {
        outln!(
            "replayed {} steps of {} robots' {} under the competition's rules",
            ours.steps,
            o.team_size,
            if ours.planned {
                "planned actions (plannerPaths)"
            } else {
                "executed actions (actualPaths)"
            }
        )?;
        outln!("{:<16} {:>16} {:>16}", "", "the file", "replayed")?;
        for (name, theirs, mine) in &rows {
            outln!("{name:<16} {theirs:>16} {mine:>16}")?;
        }
        outln!(
            "{}",
            if agree {
                "the solution's score holds"
            } else {
                "the solution's score does NOT hold"
            }
        )?;
    }
    if agree {
        Ok(())
    } else {
        Err(CliError::failure(anyhow!(
            "{}: the replayed score differs from the file's",
            args.solution.display()
        )))
    }
}
