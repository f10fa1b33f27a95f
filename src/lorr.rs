//! `rhoplan lorr`: the League of Robot Runners' problems and output files (2023 and 2024
//! rules).

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use clap::{Args, Subcommand};
use rhoplan::lorr::{
    replay, replay_2024, Output, Output2024, OutputFile, Problem, ProblemFile, Rules, Session,
};
use rhoplan::map::{Cell, Grid};
use rhoplan::motion::turn::TurnPibt;
use rhoplan::motion::turn_window::{TurnWindow, WindowSettings};
use rhoplan::turning::{Heading, TurnAction, TurnState};

use crate::error::{CliError, CliResult};
use crate::files::{check_output, parse_json, read_text, write_atomic};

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
    /// Replay a solution (the competition's output JSON, 2023 or 2024) on its problem under
    /// the competition's rules, recompute its score, costs and events, and compare them with
    /// the file's (a 2024 file without a schedule: its moves only). Exit 0 when they agree, 1
    /// when they do not.
    Check(CheckArgs),
    /// Run a problem: rhoplan's planner for robots that turn (a window of PIBT's rollouts
    /// refined by large-neighbourhood search) plans every step, under the rules of the problem's edition (2023, or 2024
    /// with rhoplan's scheduler), for the problem's simulation time; write the competition's
    /// output JSON of that edition, field for field as its start kit writes it (PlanViz reads
    /// both).
    Run(RunArgs),
}

/// Flags of `rhoplan lorr run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The problem: the competition's JSON (paths relative to its folder).
    #[arg(value_name = "PROBLEM")]
    pub problem: PathBuf,
    /// Write the output JSON here [default: PROBLEM's name with .out.json, in the current
    /// folder].
    #[arg(short = 'o', long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Steps to simulate [default: the problem's simulation time, from the archive's
    /// `simulation_time.json` beside the problem or one folder up, keyed by the problem's
    /// name (`RANDOM-01` for `RANDOM-01.json`) or the name without its round prefix (`I-04`
    /// for `MR23-I-04.json`)].
    #[arg(long, value_name = "N")]
    pub steps: Option<u32>,
    /// The competition's time limit per step, in milliseconds: a step planned for longer is
    /// refused (every robot waits; under the 2024 rules a timeout, no task updated), as the
    /// competition does; the output then depends on the machine's speed [default: none, the
    /// output is reproducible].
    #[arg(long, value_name = "MS")]
    pub plan_time_limit: Option<u64>,
    /// How the robots move: turn (the competition's MAPF_T) or grid (to any neighbour at
    /// once, to measure what turning costs: its errands are not comparable with the
    /// competition's, and no output file is written) [default: turn].
    #[arg(long, value_name = "HOW", value_parser = crate::settings::parse_moves)]
    pub moves: Option<rhoplan::turning::Moves>,
    /// The planner: window (a joint plan over the next W steps, PIBT's rollouts refined by
    /// large-neighbourhood search within a work budget per step) or pibt (one PIBT step at a
    /// time, no look-ahead) [default: window].
    #[arg(long, value_name = "NAME", value_parser = ["window", "pibt"])]
    pub planner: Option<String>,
    /// The window planner's W, the steps each plan looks ahead (1–100) [default: 20].
    #[arg(long, value_name = "STEPS")]
    pub window: Option<usize>,
    /// The window planner's rounds of refinement per step, its work budget (0: PIBT's
    /// rollouts alone; at most 100000) [default: 200].
    #[arg(long, value_name = "N")]
    pub rounds: Option<usize>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The motion planner of `lorr run`.
enum Planner {
    Pibt(Box<TurnPibt>),
    Window(Box<TurnWindow>),
}

impl Planner {
    /// The planner `args` name, for `robots` robots on `cells` cells (`grid`: robots that
    /// move to any neighbour at once).
    fn of(args: &RunArgs, cells: usize, robots: usize, grid: bool) -> Result<Self, CliError> {
        let window = args.planner.as_deref() != Some("pibt");
        if !window {
            for (flag, given) in [
                ("--window", args.window.is_some()),
                ("--rounds", args.rounds.is_some()),
            ] {
                if given {
                    errln!("warning: {flag} has no effect with --planner pibt; it is ignored")?;
                }
            }
            return Ok(Self::Pibt(Box::new(if grid {
                TurnPibt::on_grid(cells, robots)
            } else {
                TurnPibt::new(cells, robots)
            })));
        }
        let mut settings = WindowSettings::default();
        if let Some(w) = args.window {
            if !(1..=100).contains(&w) {
                return Err(CliError::input(anyhow!(
                    "--window {w}: the window is 1 to 100 steps"
                )));
            }
            settings.window = w;
        }
        if let Some(r) = args.rounds {
            if r > 100_000 {
                return Err(CliError::input(anyhow!(
                    "--rounds {r}: at most 100000 rounds of refinement a step"
                )));
            }
            settings.rounds = r;
        }
        Ok(Self::Window(Box::new(if grid {
            TurnWindow::on_grid(cells, robots, settings)
        } else {
            TurnWindow::new(cells, robots, settings)
        })))
    }

    /// The actions of robots that turn.
    fn actions(
        &mut self,
        grid: &Grid,
        t: u32,
        states: &[TurnState],
        goals: &[Option<Cell>],
    ) -> Vec<TurnAction> {
        match self {
            Self::Pibt(p) => p.actions(grid, t, states, goals),
            Self::Window(w) => w.actions(grid, t, states, goals),
        }
    }

    /// What the window planner's refinement did, as a line for the summary.
    fn summary(&self) -> Option<String> {
        let Self::Window(w) = self else {
            return None;
        };
        let s = w.stats();
        Some(format!(
            "window planner: {} of {} rounds of refinement kept a cheaper plan, {} robot-steps \
             saved in all",
            s.improved, s.rounds, s.saved
        ))
    }

    /// The next cells of robots on the grid.
    fn cells(
        &mut self,
        grid: &Grid,
        t: u32,
        states: &[TurnState],
        goals: &[Option<Cell>],
    ) -> Vec<Cell> {
        match self {
            Self::Pibt(p) => p.cells(grid, t, states, goals).to_vec(),
            Self::Window(w) => w.cells(grid, t, states, goals),
        }
    }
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
        LorrCommand::Run(a) => run(a),
    }
}

fn json<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<T, CliError> {
    parse_json(path, &read_text(path)?, what)
}

/// Read a problem file and the files it names.
pub fn read_problem(path: &Path) -> Result<Problem, CliError> {
    let file: ProblemFile = json(path, "a LoRR problem file")?;
    let is_2024 = file
        .is_2024()
        .map_err(|e| CliError::input(anyhow!("{}: {e}", path.display())))?;
    if is_2024 && file.task_assignment_strategy.is_some() {
        errln!(
            "warning: {}: taskAssignmentStrategy has no effect under the 2024 rules (the \
             planner schedules the tasks)",
            path.display()
        )?;
    }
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

/// The edition a solution file says it is of: its `version` key (`2024 LoRR`), else 2023.
#[derive(serde::Deserialize)]
struct Edition {
    #[serde(default)]
    version: Option<String>,
}

/// A row of `check`'s table: the field, the file's value, the replay's.
type Row = (&'static str, String, String);

/// A row comparing a count of the file's with the replay's.
fn row(name: &'static str, theirs: impl ToString, ours: impl ToString) -> Row {
    (name, theirs.to_string(), ours.to_string())
}

/// The actions a replay used, for its heading.
fn actions_replayed(planned: bool) -> &'static str {
    if planned {
        "planned actions (plannerPaths)"
    } else {
        "executed actions (actualPaths)"
    }
}

fn differ<T: PartialEq>(theirs: &[T], ours: &[T]) -> String {
    (0..ours.len().max(theirs.len()))
        .find(|&k| theirs.get(k) != ours.get(k))
        .map_or_else(|| "same".to_string(), |k| format!("robot {k} differs"))
}

fn check(args: CheckArgs) -> CliResult {
    let problem = read_problem(&args.problem)?;
    let text = read_text(&args.solution)?;
    let edition: Edition = parse_json(&args.solution, &text, "a LoRR output file")?;
    let solution_2024 = edition.version.as_deref() == Some(rhoplan::lorr::VERSION_2024);
    let problem_2024 = matches!(problem.rules, Rules::Lorr2024 { .. });
    if solution_2024 != problem_2024 {
        let name = |y: bool| if y { "2024" } else { "2023" };
        return Err(CliError::input(anyhow!(
            "{}: a solution under the {} rules, for a problem under the {} rules ({})",
            args.solution.display(),
            name(solution_2024),
            name(problem_2024),
            args.problem.display()
        )));
    }
    let at =
        |e: rhoplan::lorr::LorrError| CliError::input(anyhow!("{}: {e}", args.solution.display()));
    let (rows, head, note) = if solution_2024 {
        let solution: Output2024 = parse_json(&args.solution, &text, "a LoRR 2024 output file")?;
        let ours = replay_2024(problem, &solution).map_err(at)?;
        let o = &ours.output;
        let mut rows: Vec<Row> = Vec::new();
        if let Some(v) = &solution.all_valid {
            rows.push(row(
                "AllValid",
                v,
                o.all_valid.as_deref().unwrap_or_default(),
            ));
        }
        rows.push(row(
            "numPlannerErrors",
            solution.num_planner_errors,
            o.num_planner_errors,
        ));
        if ours.planned {
            rows.push((
                "actualPaths",
                "as in the file".into(),
                differ(&solution.actual_paths, &o.actual_paths),
            ));
        }
        if ours.schedule.is_some() {
            rows.push(row(
                "numTaskFinished",
                solution.num_task_finished,
                o.num_task_finished,
            ));
            rows.push(row("makespan", solution.makespan, o.makespan));
            rows.push(row(
                "numScheduleErrors",
                solution.num_schedule_errors,
                o.num_schedule_errors,
            ));
            if let Some(cost) = solution.sum_of_cost {
                rows.push(row("sumOfCost", cost, o.sum_of_cost.unwrap_or(0)));
            }
            if !solution.events.is_empty() {
                let same = if solution.events == o.events {
                    "same".to_string()
                } else {
                    let i = solution
                        .events
                        .iter()
                        .zip(&o.events)
                        .take_while(|(a, b)| a == b)
                        .count();
                    format!("differ from event {i}")
                };
                rows.push(("events", "as in the file".into(), same));
            }
        }
        let head = format!(
            "replayed {} steps of {} robots' {} and {} under the 2024 rules",
            ours.steps,
            o.team_size,
            actions_replayed(ours.planned),
            ours.schedule
                .map_or_else(|| "no schedule".to_string(), |s| format!("schedule ({s})")),
        );
        let note = ours.schedule.is_none().then(|| {
            format!(
                "the file has no schedule (plannerSchedule or actualSchedule): its moves are \
                 checked, its {} tasks finished and makespan {} cannot be recomputed",
                solution.num_task_finished, solution.makespan
            )
        });
        (rows, head, note)
    } else {
        let solution: Output = parse_json(&args.solution, &text, "a LoRR output file")?;
        let ours = replay(problem, &solution).map_err(at)?;
        let o = &ours.output;
        let mut rows: Vec<Row> = vec![
            row("AllValid", &solution.all_valid, &o.all_valid),
            row(
                "numTaskFinished",
                solution.num_task_finished,
                o.num_task_finished,
            ),
            row("sumOfCost", solution.sum_of_cost, o.sum_of_cost),
            row("makespan", solution.makespan, o.makespan),
        ];
        if ours.planned {
            rows.push((
                "actualPaths",
                "as in the file".into(),
                differ(&solution.actual_paths, &o.actual_paths),
            ));
        }
        if !solution.events.is_empty() {
            rows.push((
                "events",
                "as in the file".into(),
                differ(&solution.events, &o.events),
            ));
        }
        let head = format!(
            "replayed {} steps of {} robots' {} under the competition's rules",
            ours.steps,
            o.team_size,
            actions_replayed(ours.planned)
        );
        (rows, head, None)
    };
    let agree = rows
        .iter()
        .all(|(_, theirs, mine)| theirs == mine || mine == "same");
    if !args.quiet {
        outln!("{head}")?;
        outln!("{:<18} {:>16} {:>16}", "", "the file", "replayed")?;
        for (name, theirs, mine) in &rows {
            outln!("{name:<18} {theirs:>16} {mine:>16}")?;
        }
        if let Some(note) = &note {
            outln!("{note}")?;
        }
        outln!(
            "{}",
            match (agree, note.is_some()) {
                (true, false) => "the solution's score holds",
                (true, true) => "the solution's moves hold",
                (false, _) => "the solution's score does NOT hold",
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

/// The problem's simulation time from `simulation_time.json` beside it or one folder up.
fn simulation_time(problem: &Path) -> Result<u32, CliError> {
    let stem = problem
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    // The archive keys the 2023 times by the name without its round (`MR23-I-04` → `I-04`)
    // and the 2024 ones by the file's name (`RANDOM-01`).
    let key = stem.split_once('-').map_or(stem.as_str(), |(_, rest)| rest);
    let folder = problem.parent().unwrap_or(Path::new("."));
    let candidates = [
        folder.join("simulation_time.json"),
        folder.join("..").join("simulation_time.json"),
    ];
    // The nearest file decides: a time missing from it is an error, not a search on.
    if let Some(file) = candidates.iter().find(|f| f.is_file()) {
        let times: std::collections::BTreeMap<String, u32> = json(file, "a simulation time file")?;
        return match times.get(&stem).or_else(|| times.get(key)) {
            Some(&steps) => Ok(steps),
            None => Err(CliError::input(anyhow!(
                "{}: no simulation time for {stem} or {key}; give --steps",
                file.display()
            ))),
        };
    }
    Err(CliError::input(anyhow!(
        "{}: no simulation_time.json beside it or one folder up; give --steps",
        problem.display()
    )))
}

fn run(args: RunArgs) -> CliResult {
    let problem = read_problem(&args.problem)?;
    let steps = match args.steps {
        Some(n) => n,
        None => simulation_time(&args.problem)?,
    };
    if steps == 0 {
        return Err(CliError::input(anyhow!(
            "{}: a simulation time of 0 steps; at least 1 (--steps)",
            args.problem.display()
        )));
    }
    let out = args.out.clone().unwrap_or_else(|| {
        let stem = args
            .problem
            .file_stem()
            .map_or_else(|| "lorr".into(), |s| s.to_string_lossy().to_string());
        PathBuf::from(format!("{stem}.out.json"))
    });
    let on_grid = args.moves == Some(rhoplan::turning::Moves::Grid);
    if on_grid && args.out.is_some() {
        return Err(CliError::input(anyhow!(
            "--out needs robots that turn: the competition's output is of MAPF_T actions, and \
             --moves grid is a comparison, not an entry (drop --out, or --moves grid)"
        )));
    }
    if !on_grid {
        check_output(&out)?;
    }
    let limit = args.plan_time_limit.map(std::time::Duration::from_millis);
    let (cells, robots) = (problem.grid.len(), problem.starts.len());
    let mut layer = Planner::of(&args, cells, robots, on_grid)?;
    let mut session = Session::new(problem);
    let mut times = Vec::with_capacity(steps as usize);
    let (mut late, started) = (0u32, std::time::Instant::now());
    for t in 0..steps {
        let clock = std::time::Instant::now();
        let goals = session.goals();
        let actions = if on_grid {
            // Each robot faces its next cell first, in no time, and drives there.
            let grid = &session.problem().grid;
            let next = layer.cells(grid, t, session.states(), &goals);
            let faces: Vec<Option<Heading>> = (0..next.len())
                .map(|k| Heading::between(grid, session.states()[k].cell, next[k]))
                .collect();
            for (k, face) in faces.iter().enumerate() {
                if let Some(h) = *face {
                    session.face(k, h);
                }
            }
            faces
                .iter()
                .map(|f| match f {
                    Some(_) => TurnAction::Forward,
                    None => TurnAction::Wait,
                })
                .collect()
        } else {
            layer.actions(&session.problem().grid, t, session.states(), &goals)
        };
        let spent = clock.elapsed();
        times.push(spent.as_secs_f64());
        if limit.is_some_and(|l| spent > l) {
            late += 1;
            session.step_late();
        } else {
            session.step(&actions);
        }
        if session.is_done() {
            break;
        }
    }
    let scheduled = matches!(session, Session::Scheduled(..));
    let unit = if scheduled { "tasks" } else { "errands" };
    if on_grid {
        if !args.quiet {
            outln!(
                "{}: {} {unit} finished in {} steps by {} robots on the grid (moves in any \
                 direction: not comparable with the competition's), planned in {:.2} s",
                args.problem.display(),
                session.finished(),
                session.time(),
                robots,
                started.elapsed().as_secs_f64()
            )?;
            if let Some(line) = layer.summary() {
                outln!("{line}")?;
            }
        }
        return Ok(());
    }
    let output = session.output(times);
    write_atomic(&out, |w| {
        serde_json::to_writer(&mut *w, &output)?;
        Ok(())
    })?;
    if !args.quiet {
        let (valid, rules) = match &output {
            OutputFile::Lorr2023(o) => (
                format!("AllValid {}, sum of costs {}", o.all_valid, o.sum_of_cost),
                "2023 rules",
            ),
            OutputFile::Lorr2024(o) => (
                format!(
                    "{} errands, {} refused steps, {} refused schedules",
                    o.events.len(),
                    o.num_planner_errors,
                    o.num_schedule_errors
                ),
                "2024 rules, rhoplan's greedy scheduler",
            ),
        };
        outln!(
            "{}: {} {unit} finished in {} steps by {robots} robots ({rules}; {valid}), \
             planned in {:.2} s{}",
            args.problem.display(),
            session.finished(),
            session.time(),
            started.elapsed().as_secs_f64(),
            if late > 0 {
                let what = if scheduled { "timed out" } else { "refused" };
                format!("; {late} steps over --plan-time-limit {what}")
            } else {
                String::new()
            }
        )?;
        if let Some(line) = layer.summary() {
            outln!("{line}")?;
        }
        outln!("rhoplan lorr run: wrote {}", out.display())?;
    }
    Ok(())
}
