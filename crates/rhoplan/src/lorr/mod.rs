//! The League of Robot Runners (LoRR): its problem files, its rules of tasks and errands for
//! robots that turn ([`crate::turning`]), and its output files (the formats of the archive's
//! solutions, which the competition's visualiser PlanViz reads).
//!
//! A problem names a map, the robots' start cells (all facing east) and a list of tasks. Two
//! editions of the rules are read, told apart by the problem file's `version` key:
//!
//! - **2023** (no `version`): a task is one cell, and the system assigns them
//!   ([`Errands`]). A robot holds `numTasksReveal` tasks; it finishes its first when it stands
//!   on that task's cell after a step, and then gets the next: under `roundrobin` robot k takes
//!   the task cells k, k + n, k + 2n, … of the list (wrapping around its end), under `greedy`
//!   the next unassigned task of the list, whoever asks. Task ids count the assignments. The
//!   score is the number of errands (tasks) finished.
//! - **2024** (`"version": "2024 LoRR"`): a task is a sequence of errand cells to visit in
//!   order, and the planner schedules them ([`TaskPool`]). The system keeps
//!   ⌊`numTasksReveal` × team size⌋ tasks revealed in a pool (the list read cyclically); each
//!   step the planner proposes a task per robot (a robot whose task is under way keeps it), a
//!   robot standing on its task's next errand after a step finishes that errand, and the
//!   score is the number of tasks whose every errand is finished. [`GreedyScheduler`] is
//!   rhoplan's scheduler.
//!
//! Under both, a joint step that is not allowed (a conflict, or a move off the map or into an
//! obstacle) makes every robot wait instead, and the solution is no longer "all valid".
//!
//! The library parses text and builds values; the command reads the files and resolves the
//! problem's paths relative to its folder.

mod errands;
mod nearest;
mod pool;

pub use errands::{replay, Errands, Event, Output, Replay, StepOutcome};
pub use pool::{
    replay_2024, GreedyScheduler, Output2024, PoolEvent, Replay2024, ScheduleError, TaskPool,
};

use serde::{Deserialize, Serialize};

use crate::map::formats::{parse_lorr_map, FormatError};
use crate::map::{Cell, Grid};
use crate::turning::{TurnAction, TurnConflict};

/// The problem file's `version` of the 2024 rules (and of their output files).
pub const VERSION_2024: &str = "2024 LoRR";

/// How tasks go to robots under the 2023 rules.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Assignment {
    /// Robot k takes the task cells k, k + n, k + 2n, … of the list, wrapping around.
    #[serde(rename = "roundrobin")]
    RoundRobin,
    /// The next unassigned task of the list goes to the robot that asks (robots in index
    /// order); no task is assigned twice, so the list can run out.
    #[serde(rename = "greedy")]
    Greedy,
}

fn one() -> f64 {
    1.0
}

/// A problem file (JSON), as the competition writes it (2023 or 2024).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct ProblemFile {
    /// The map, relative to the problem's folder.
    pub map_file: String,
    /// The robots' start cells.
    pub agent_file: String,
    /// The robots: the first `teamSize` cells of the agent file.
    pub team_size: usize,
    /// The tasks.
    pub task_file: String,
    /// 2023: tasks a robot holds at once (a whole number); 2024: the pool's size as a multiple
    /// of the team [default: 1].
    #[serde(default = "one")]
    pub num_tasks_reveal: f64,
    /// 2023: how tasks go to robots [default: roundrobin]; not read under the 2024 rules.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task_assignment_strategy: Option<Assignment>,
    /// The edition of the rules: absent for 2023, `2024 LoRR` for 2024.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub version: Option<String>,
}

impl ProblemFile {
    /// A problem file for the unit tests: `team_size` robots, `reveal` tasks revealed, the
    /// 2024 rules when `version_2024`, the other keys at their defaults (the files' names
    /// unused: the tests give the texts).
    #[cfg(test)]
    pub(crate) fn for_tests(team_size: usize, reveal: f64, version_2024: bool) -> ProblemFile {
        ProblemFile {
            map_file: "m.map".into(),
            agent_file: "a".into(),
            team_size,
            task_file: "t".into(),
            num_tasks_reveal: reveal,
            task_assignment_strategy: None,
            version: version_2024.then(|| VERSION_2024.into()),
        }
    }

    /// Whether the file asks for the 2024 rules.
    ///
    /// # Errors
    /// [`LorrError::Problem`] for a `version` that is neither absent nor `2024 LoRR` (the
    /// 2025–26 editions, with delays and other keys, are not read).
    pub fn is_2024(&self) -> Result<bool, LorrError> {
        match self.version.as_deref() {
            None => Ok(false),
            Some(VERSION_2024) => Ok(true),
            Some(other) => Err(LorrError::Problem(format!(
                "version {other:?}: rhoplan reads the 2023 rules (no version) and \
                 {VERSION_2024:?}"
            ))),
        }
    }
}

/// Why a problem or a solution cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum LorrError {
    /// The map does not parse.
    #[error("map: {0}")]
    Map(#[from] FormatError),
    /// A list of locations is malformed.
    #[error("{file}: line {line}: {problem}")]
    Locations {
        /// `agents` or `tasks`.
        file: &'static str,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        problem: String,
    },
    /// The problem cannot be run as given.
    #[error("{0}")]
    Problem(String),
    /// A solution does not fit the problem.
    #[error("solution: {0}")]
    Solution(String),
}

/// Parse a list of locations: a first line with their number, then one item per line, each
/// a comma-separated list of locations (lines starting with `#` are comments). `take`: read
/// only the first that many (the team size). `per_line`: the most locations a line may hold
/// (1 for agents and 2023 tasks). Returns each item with its 1-based line.
///
/// # Errors
/// [`LorrError::Locations`] for a missing or malformed count or location, a line with no
/// location or more than `per_line`, or fewer lines than the count (or than `take`).
pub fn parse_locations(
    file: &'static str,
    text: &str,
    take: Option<usize>,
    per_line: usize,
) -> Result<Vec<(usize, Vec<Cell>)>, LorrError> {
    let bad = |line: usize, problem: String| LorrError::Locations {
        file,
        line,
        problem,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (line, first) = lines
        .next()
        .ok_or_else(|| bad(1, "empty: expected the number of locations".into()))?;
    let count: usize = first
        .split(',')
        .next()
        .unwrap_or("")
        .trim()
        .parse()
        .map_err(|_| {
            bad(
                line,
                format!("expected the number of locations, found {first:?}"),
            )
        })?;
    let want = take.unwrap_or(count);
    if want > count {
        return Err(bad(
            line,
            format!("{want} locations needed, the file has {count}"),
        ));
    }
    let mut out = Vec::with_capacity(want.min(text.len()));
    for (line, text) in lines.take(want) {
        let cells = text
            .split(',')
            .map(|c| c.trim())
            .filter(|c| !c.is_empty())
            .map(|c| c.parse::<Cell>())
            .collect::<Result<Vec<Cell>, _>>()
            .map_err(|_| {
                bad(
                    line,
                    format!("expected a location (a cell number), found {text:?}"),
                )
            })?;
        if cells.is_empty() || cells.len() > per_line {
            return Err(bad(
                line,
                if per_line == 1 {
                    format!("expected one location (a cell number), found {text:?}")
                } else {
                    format!("expected 1 to {per_line} locations, found {text:?}")
                },
            ));
        }
        out.push((line, cells));
    }
    if out.len() < want {
        return Err(bad(
            text.lines().count(),
            format!("{want} locations needed, found {}", out.len()),
        ));
    }
    Ok(out)
}

/// The rules a problem runs under.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rules {
    /// 2023: the system assigns one-cell tasks.
    Lorr2023 {
        /// Tasks a robot holds at once (≥ 1).
        reveal: usize,
        /// How tasks go to robots.
        assignment: Assignment,
    },
    /// 2024: the planner schedules tasks of several errands from a pool.
    Lorr2024 {
        /// The tasks kept revealed (≥ 1).
        pool: usize,
    },
}

/// The most tasks revealed at once (2024: the pool; 2023: held by all robots together), a
/// bound against nonsense files (the archive's largest: 15,000).
pub const MAX_REVEALED: usize = 1_000_000;

/// The most errands a 2024 task may list (a bound against nonsense files; the archive's have
/// at most 5).
pub const MAX_ERRANDS: usize = 1_000;

/// A problem ready to run: the map, the robots' starts (facing east), the tasks, and the
/// rules.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The map.
    pub grid: Grid,
    /// Start cells, one per robot.
    pub starts: Vec<Cell>,
    /// The tasks in the file's order, each its errand cells in order (one under the 2023
    /// rules).
    pub tasks: Vec<Vec<Cell>>,
    /// The rules.
    pub rules: Rules,
}

impl Problem {
    /// The robots' states at step 0: on their starts, facing east.
    pub fn start_states(&self) -> Vec<crate::turning::TurnState> {
        self.starts
            .iter()
            .map(|&cell| crate::turning::TurnState {
                cell,
                heading: crate::turning::Heading::East,
            })
            .collect()
    }

    /// The problem of `file`, its map, agents and tasks given as text.
    ///
    /// # Errors
    /// [`LorrError`] when a file does not parse, the team is empty, no task is given, a
    /// start or an errand lies off the map or on an obstacle, two robots start on one cell
    /// (these name the file and line), or
    /// `numTasksReveal` does not fit the rules (2023: a whole number ≥ 1; 2024: a pool of at
    /// least one task).
    pub fn new(
        file: &ProblemFile,
        map: &str,
        agents: &str,
        tasks: &str,
    ) -> Result<Problem, LorrError> {
        let is_2024 = file.is_2024()?;
        let grid = parse_lorr_map(map, crate::map::DEFAULT_MAX_CELLS)?;
        if file.team_size == 0 {
            return Err(LorrError::Problem("teamSize is 0: no robot".into()));
        }
        let reveal = file.num_tasks_reveal;
        let rules = if is_2024 {
            // The start kit keeps ⌊numTasksReveal × teamSize⌋ tasks (a float stored in an int).
            let pool = reveal * file.team_size as f64;
            if !pool.is_finite() || pool < 1.0 {
                return Err(LorrError::Problem(format!(
                    "numTasksReveal {reveal}: a pool of {pool} tasks for {} robots; at least \
                     one task must be revealed",
                    file.team_size
                )));
            }
            if pool > MAX_REVEALED as f64 {
                return Err(LorrError::Problem(format!(
                    "numTasksReveal {reveal}: a pool of {pool} tasks for {} robots; at most \
                     {MAX_REVEALED} tasks revealed at once",
                    file.team_size
                )));
            }
            Rules::Lorr2024 {
                pool: pool as usize,
            }
        } else {
            if !(reveal >= 1.0 && reveal.fract() == 0.0) {
                return Err(LorrError::Problem(format!(
                    "numTasksReveal {reveal}: the 2023 rules take a whole number of tasks a \
                     robot holds, at least 1 (a 2024 problem says \"version\": \
                     \"{VERSION_2024}\")"
                )));
            }
            if reveal * file.team_size as f64 > MAX_REVEALED as f64 {
                return Err(LorrError::Problem(format!(
                    "numTasksReveal {reveal}: {reveal} tasks for each of {} robots; at most \
                     {MAX_REVEALED} tasks held at once",
                    file.team_size
                )));
            }
            Rules::Lorr2023 {
                reveal: reveal as usize,
                assignment: file
                    .task_assignment_strategy
                    .unwrap_or(Assignment::RoundRobin),
            }
        };
        let starts = parse_locations("agents", agents, Some(file.team_size), 1)?;
        let per_line = if is_2024 { MAX_ERRANDS } else { 1 };
        let tasks = parse_locations("tasks", tasks, None, per_line)?;
        if tasks.is_empty() {
            return Err(LorrError::Problem("the task file lists no task".into()));
        }
        let on_map = |file: &'static str, line: usize, what: &str, i: usize, c: Cell| {
            if (c as usize) >= grid.len() || grid.is_blocked(c) {
                Err(LorrError::Locations {
                    file,
                    line,
                    problem: format!(
                        "{what} {i}: location {c} is {} ({} × {} map)",
                        if (c as usize) >= grid.len() {
                            "off the map"
                        } else {
                            "an obstacle"
                        },
                        grid.width(),
                        grid.height()
                    ),
                })
            } else {
                Ok(())
            }
        };
        let mut taken = vec![false; grid.len()];
        for (i, (line, cells)) in starts.iter().enumerate() {
            let c = cells[0];
            on_map("agents", *line, "robot", i, c)?;
            if std::mem::replace(&mut taken[c as usize], true) {
                return Err(LorrError::Locations {
                    file: "agents",
                    line: *line,
                    problem: format!("robot {i}: location {c} is another robot's start"),
                });
            }
        }
        for (i, (line, task)) in tasks.iter().enumerate() {
            for &c in task {
                on_map("tasks", *line, "task", i, c)?;
            }
        }
        let starts = starts.into_iter().map(|(_, c)| c[0]).collect();
        let tasks = tasks.into_iter().map(|(_, c)| c).collect();
        Ok(Problem {
            grid,
            starts,
            tasks,
            rules,
        })
    }
}

/// A problem being run under its rules, with rhoplan's scheduler under the 2024 rules: what
/// a planner sees each step (the robots' states and goals) and what it does (a step).
#[derive(Debug, Clone)]
pub enum Session {
    /// The 2023 rules.
    Assigned(Box<Errands>),
    /// The 2024 rules, the scheduler, and this step's proposal.
    Scheduled(Box<TaskPool>, GreedyScheduler, Vec<Option<u64>>),
}

/// A run's output file, of its rules' edition.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum OutputFile {
    /// 2023.
    Lorr2023(Output),
    /// 2024.
    Lorr2024(Output2024),
}

impl Session {
    /// The problem at step 0, under its rules.
    pub fn new(problem: Problem) -> Session {
        match problem.rules {
            Rules::Lorr2023 { reveal, assignment } => {
                Session::Assigned(Box::new(Errands::with_rules(problem, reveal, assignment)))
            }
            Rules::Lorr2024 { pool } => Session::Scheduled(
                Box::new(TaskPool::with_pool(problem, pool)),
                GreedyScheduler::new(),
                Vec::new(),
            ),
        }
    }

    /// The problem.
    pub fn problem(&self) -> &Problem {
        match self {
            Session::Assigned(e) => e.problem(),
            Session::Scheduled(p, ..) => p.problem(),
        }
    }

    /// The robots' states now.
    pub fn states(&self) -> &[crate::turning::TurnState] {
        match self {
            Session::Assigned(e) => e.states(),
            Session::Scheduled(p, ..) => p.states(),
        }
    }

    /// Each robot's goal for this step (2024: the scheduler proposes first, and the goal is
    /// the next errand of the task proposed).
    pub fn goals(&mut self) -> Vec<Option<Cell>> {
        match self {
            Session::Assigned(e) => e.goals(),
            Session::Scheduled(pool, scheduler, proposal) => {
                proposal.clear();
                proposal.extend_from_slice(scheduler.propose(pool));
                pool.goals(proposal)
            }
        }
    }

    /// One step of the planner's `actions` (with this step's proposal under the 2024 rules).
    pub fn step(&mut self, actions: &[TurnAction]) -> StepOutcome {
        let given: Vec<Option<TurnAction>> = actions.iter().copied().map(Some).collect();
        match self {
            Session::Assigned(e) => e.step(&given),
            Session::Scheduled(pool, _, proposal) => pool.step(&given, proposal),
        }
    }

    /// A step the planner took too long for: under the 2023 rules a step without actions,
    /// refused; under the 2024 rules a timeout (every robot waits, no task is updated).
    pub fn step_late(&mut self) -> StepOutcome {
        match self {
            Session::Assigned(e) => e.step(&[]),
            Session::Scheduled(pool, _, proposal) => {
                let none = vec![None; pool.states().len()];
                pool.step(&none, proposal)
            }
        }
    }

    /// Turn robot `robot` to `heading` in no time (the comparison on the grid only).
    pub fn face(&mut self, robot: usize, heading: crate::turning::Heading) {
        match self {
            Session::Assigned(e) => e.face(robot, heading),
            Session::Scheduled(p, ..) => p.face(robot, heading),
        }
    }

    /// The steps done.
    pub fn time(&self) -> u32 {
        match self {
            Session::Assigned(e) => e.time(),
            Session::Scheduled(p, ..) => p.time(),
        }
    }

    /// The score so far: errands finished (2023), tasks finished (2024).
    pub fn finished(&self) -> u64 {
        match self {
            Session::Assigned(e) => e.finished(),
            Session::Scheduled(p, ..) => p.finished(),
        }
    }

    /// Whether the run is over before its time (2023 `greedy`, once the list runs out).
    pub fn is_done(&self) -> bool {
        match self {
            Session::Assigned(e) => e.is_done(),
            Session::Scheduled(..) => false,
        }
    }

    /// The output file, with the planner's time per step in seconds.
    pub fn output(&self, planner_times: Vec<f64>) -> OutputFile {
        match self {
            Session::Assigned(e) => OutputFile::Lorr2023(e.output(planner_times)),
            Session::Scheduled(p, ..) => OutputFile::Lorr2024(p.output(planner_times)),
        }
    }
}

/// The output's `start`: per robot its row, column and heading at step 0 (east).
pub fn start_record(grid: &Grid, starts: &[Cell]) -> Vec<(u32, u32, String)> {
    let east = crate::turning::Heading::East.letter().to_string();
    starts
        .iter()
        .map(|&c| (grid.position(c).y, grid.position(c).x, east.clone()))
        .collect()
}

/// The competition's filter of one joint step: `actions` (one per robot, `None` for a robot
/// given none) executed from `states` if they are allowed, else every robot waits and the
/// conflict is logged in `errors` at step `time`. Returns the executed actions and the
/// conflict.
fn filter_step(
    grid: &Grid,
    states: &mut Vec<crate::turning::TurnState>,
    actions: &[Option<TurnAction>],
    time: u32,
    errors: &mut Vec<(i64, i64, u32, String)>,
) -> (Vec<TurnAction>, Option<TurnConflict>) {
    let n = states.len();
    let given: Option<Vec<TurnAction>> = (actions.len() == n)
        .then(|| actions.iter().copied().collect())
        .flatten();
    let result = match &given {
        Some(a) => crate::turning::joint_step(grid, states, a),
        None => Err(TurnConflict::Count {
            actions: actions.iter().flatten().count(),
            robots: n,
        }),
    };
    match result {
        Ok(next) => {
            *states = next;
            (given.unwrap_or_default(), None)
        }
        Err(conflict) => {
            errors.push(error_record(&conflict, time));
            (vec![TurnAction::Wait; n], Some(conflict))
        }
    }
}

/// Per robot, its actions step by step (`None`: none given).
type RobotActions = Vec<Vec<Option<TurnAction>>>;

/// A solution's actions to replay, checked against the problem: its team size and starts
/// must be the problem's; its `plannerPaths` when it has one per robot (then `true`), else
/// its `actualPaths`.
fn solution_actions(
    problem: &Problem,
    team_size: usize,
    start: &[(u32, u32, String)],
    actual: &[String],
    planned: &[String],
) -> Result<(RobotActions, bool), LorrError> {
    let n = problem.starts.len();
    if team_size != n || actual.len() != n {
        return Err(LorrError::Solution(format!(
            "{} robots (teamSize {team_size}), the problem has {n}",
            actual.len()
        )));
    }
    let ours = start_record(&problem.grid, &problem.starts);
    if let Some(k) = (0..n).find(|&k| !start.is_empty() && start.get(k) != ours.get(k)) {
        return Err(LorrError::Solution(format!(
            "robot {k} starts at {:?}, the problem says {:?}",
            start.get(k),
            ours.get(k)
        )));
    }
    let is_planned = planned.len() == n;
    let source = if is_planned { planned } else { actual };
    let paths = source
        .iter()
        .enumerate()
        .map(|(k, p)| parse_actions(k, p))
        .collect::<Result<_, _>>()?;
    Ok((paths, is_planned))
}

/// Letters joined by commas, as the output's paths: `F,R,W`.
fn comma_letters(letters: impl Iterator<Item = char>) -> String {
    let mut out = String::new();
    for (i, c) in letters.enumerate() {
        if i > 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

fn error_record(conflict: &TurnConflict, time: u32) -> (i64, i64, u32, String) {
    match *conflict {
        TurnConflict::Count { .. } => (-1, -1, time, "incorrect vector size".into()),
        TurnConflict::Blocked { robot } => (robot as i64, -1, time, "unallowed move".into()),
        TurnConflict::Vertex { first, second, .. } => {
            (second as i64, first as i64, time, "vertex conflict".into())
        }
        TurnConflict::Edge { first, second } => {
            (second as i64, first as i64, time, "edge conflict".into())
        }
    }
}

/// Parse one robot's actions of an output's `plannerPaths` or `actualPaths` (`F,R,C,W`,
/// commas between; `T`, a step the planner gave nothing, reads as `None`).
///
/// # Errors
/// [`LorrError::Solution`] naming the robot and the step of an unknown letter.
pub fn parse_actions(robot: usize, text: &str) -> Result<Vec<Option<TurnAction>>, LorrError> {
    if text.trim().is_empty() {
        return Ok(Vec::new());
    }
    text.split(',')
        .enumerate()
        .map(|(t, a)| match a.trim() {
            "T" => Ok(None),
            other => TurnAction::from_letter(other).map(Some).ok_or_else(|| {
                LorrError::Solution(format!(
                    "robot {robot}, step {}: unknown action {other:?} (expected F, R, C, W or T)",
                    t + 1
                ))
            }),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_problems_name_their_fault() {
        let file = ProblemFile {
            task_assignment_strategy: Some(Assignment::Greedy),
            ..ProblemFile::for_tests(2, 1.0, false)
        };
        let map = "type octile\nheight 1\nwidth 3\nmap\n..@\n";
        let err = |agents: &str, tasks: &str| {
            Problem::new(&file, map, agents, tasks)
                .unwrap_err()
                .to_string()
        };
        assert!(err("2\n0\n2\n", "1\n1\n").contains("obstacle"));
        assert!(err("2\n0\n0\n", "1\n1\n").contains("another robot's start"));
        assert!(err("1\n0\n", "1\n1\n").contains("2 locations needed"));
        assert!(err("2\n0\nx\n", "1\n1\n").contains("line 3"));
        assert!(err("2\n0\n1\n", "0\n").contains("no task"));
        assert!(err("2\n0\n1\n", "1\n9\n").contains("off the map"));
        // A nonsense number of tasks revealed is refused before any is made.
        let mut huge = file.clone();
        huge.num_tasks_reveal = 1e9;
        let e = Problem::new(&huge, map, "2\n0\n1\n", "1\n1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("at most 1000000 tasks held"), "{e}");
        huge.version = Some(VERSION_2024.into());
        let e = Problem::new(&huge, map, "2\n0\n1\n", "1\n1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("at most 1000000 tasks revealed"), "{e}");
        // Faults found after parsing name their file and line too.
        let located = |agents: &str, tasks: &str| match Problem::new(&file, map, agents, tasks) {
            Err(LorrError::Locations { file, line, .. }) => Some((file, line)),
            _ => None,
        };
        assert_eq!(located("2\n0\n2\n", "1\n1\n"), Some(("agents", 3)));
        assert_eq!(located("2\n0\n1\n", "# c\n2\n1\n7\n"), Some(("tasks", 4)));
    }
}
