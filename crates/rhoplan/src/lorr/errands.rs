//! The 2023 rules: the system assigns one-cell tasks to robots ([`Errands`]), and the 2023
//! output file ([`Output`]).

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use super::{
    comma_letters, filter_step, solution_actions, start_record, Assignment, LorrError, Problem,
    Rules,
};
use crate::map::Cell;
use crate::turning::{Heading, TurnAction, TurnConflict, TurnState};

/// A task assigned: its id (0, 1, … in the order tasks were assigned; under `greedy` its
/// place in the list) and its cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Task {
    id: u64,
    cell: Cell,
}

/// What happened to a task, in the output's `events`: `[task id, step, "assigned" |
/// "finished"]`.
pub type Event = (u64, u32, String);

/// The competition's simulation of one problem: the robots' states, their tasks, the
/// errands finished, and the record that becomes the output file.
#[derive(Debug, Clone)]
pub struct Errands {
    problem: Problem,
    states: Vec<TurnState>,
    held: Vec<VecDeque<Task>>,
    /// Roundrobin: tasks taken per robot; greedy: unused.
    taken: Vec<usize>,
    /// The next task id (roundrobin) or list index (greedy).
    next: usize,
    time: u32,
    finished: u64,
    costs: Vec<u64>,
    all_valid: bool,
    errors: Vec<(i64, i64, u32, String)>,
    actual: Vec<Vec<TurnAction>>,
    planned: Vec<Vec<Option<TurnAction>>>,
    events: Vec<Vec<Event>>,
    listed: Vec<Task>,
    reveal: usize,
    assignment: Assignment,
}

/// What one step did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StepOutcome {
    /// The conflict that made every robot wait instead (`None`: the actions were executed).
    pub refused: Option<TurnConflict>,
    /// The robots that finished a task at this step.
    pub finished: Vec<usize>,
}

impl Errands {
    /// The problem at step 0: robots on their starts facing east, holding their first tasks.
    ///
    /// # Errors
    /// [`LorrError::Problem`] for a problem under the 2024 rules ([`super::TaskPool`] runs
    /// those).
    pub fn new(problem: Problem) -> Result<Errands, LorrError> {
        let Rules::Lorr2023 { reveal, assignment } = problem.rules else {
            return Err(LorrError::Problem(
                "a problem under the 2024 rules: its tasks are scheduled, not assigned".into(),
            ));
        };
        Ok(Errands::with_rules(problem, reveal, assignment))
    }

    /// [`Errands::new`] with the 2023 rules' values given (the problem's own).
    pub(super) fn with_rules(problem: Problem, reveal: usize, assignment: Assignment) -> Errands {
        let n = problem.starts.len();
        let states = problem.start_states();
        let mut e = Errands {
            states,
            held: vec![VecDeque::new(); n],
            taken: vec![0; n],
            next: 0,
            time: 0,
            finished: 0,
            costs: vec![0; n],
            all_valid: true,
            errors: Vec::new(),
            actual: vec![Vec::new(); n],
            planned: vec![Vec::new(); n],
            events: vec![Vec::new(); n],
            listed: Vec::new(),
            reveal,
            assignment,
            problem,
        };
        e.assign();
        e
    }

    /// The problem.
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The robots' states now.
    pub fn states(&self) -> &[TurnState] {
        &self.states
    }

    /// The steps done.
    pub fn time(&self) -> u32 {
        self.time
    }

    /// The errands finished so far.
    pub fn finished(&self) -> u64 {
        self.finished
    }

    /// Each robot's current goal: the cell of its first held task (`None`: it holds none).
    pub fn goals(&self) -> Vec<Option<Cell>> {
        self.held
            .iter()
            .map(|q| q.front().map(|t| t.cell))
            .collect()
    }

    /// Each robot's held tasks' cells, first to last.
    pub fn held(&self, robot: usize) -> impl Iterator<Item = Cell> + '_ {
        self.held[robot].iter().map(|t| t.cell)
    }

    /// Whether every robot is out of tasks (only under `greedy`, once the list runs out): the
    /// competition then ends the run.
    pub fn is_done(&self) -> bool {
        self.held.iter().all(VecDeque::is_empty)
    }

    fn assign(&mut self) {
        let (n, size) = (self.states.len(), self.problem.tasks.len());
        for k in 0..n {
            while self.held[k].len() < self.reveal {
                let (id, cell) = match self.assignment {
                    Assignment::RoundRobin => {
                        let i = self.taken[k] * n + k;
                        self.taken[k] += 1;
                        let id = self.next as u64;
                        self.next += 1;
                        (id, self.problem.tasks[i % size][0])
                    }
                    Assignment::Greedy => {
                        if self.next >= size {
                            break;
                        }
                        let id = self.next as u64;
                        self.next += 1;
                        (id, self.problem.tasks[id as usize][0])
                    }
                };
                let task = Task { id, cell };
                self.held[k].push_back(task);
                self.events[k].push((id, self.time, "assigned".into()));
                self.listed.push(task);
            }
        }
    }

    /// Turn robot `robot` to `heading` in no time: for the comparison with robots on the
    /// grid only (a robot that faces its next cell before each step moves as one on the grid
    /// does), never in a run for the competition.
    pub fn face(&mut self, robot: usize, heading: Heading) {
        self.states[robot].heading = heading;
    }

    /// One step: the planner's `actions` (`None` for a robot it gave none, the competition's
    /// timeout), executed if they are allowed, else every robot waits; then the robots on
    /// their first task's cell finish it, and the tasks are topped up.
    pub fn step(&mut self, actions: &[Option<TurnAction>]) -> StepOutcome {
        for (k, plan) in self.planned.iter_mut().enumerate() {
            plan.push(actions.get(k).copied().flatten());
        }
        self.time += 1;
        for (k, cost) in self.costs.iter_mut().enumerate() {
            if !self.held[k].is_empty() {
                *cost += 1;
            }
        }
        let (executed, refused) = filter_step(
            &self.problem.grid,
            &mut self.states,
            actions,
            self.time,
            &mut self.errors,
        );
        self.all_valid &= refused.is_none();
        let mut finished = Vec::new();
        for (k, &action) in executed.iter().enumerate() {
            if self.held[k].front().map(|t| t.cell) == Some(self.states[k].cell) {
                let task = self.held[k].pop_front().map_or(0, |t| t.id);
                self.events[k].push((task, self.time, "finished".into()));
                self.finished += 1;
                finished.push(k);
            }
            self.actual[k].push(action);
        }
        self.assign();
        StepOutcome { refused, finished }
    }

    /// The output's `start`: per robot its row, column and heading at step 0 (east).
    pub fn start(&self) -> Vec<(u32, u32, String)> {
        start_record(&self.problem.grid, &self.problem.starts)
    }

    /// The output file's contents, with the planner's time per step in seconds.
    pub fn output(&self, planner_times: Vec<f64>) -> Output {
        let grid = &self.problem.grid;
        Output {
            action_model: "MAPF_T".into(),
            all_valid: if self.all_valid { "Yes" } else { "No" }.into(),
            team_size: self.states.len(),
            start: self.start(),
            num_task_finished: self.finished,
            sum_of_cost: self.costs.iter().sum(),
            makespan: self.costs.iter().copied().max().unwrap_or(0),
            actual_paths: self
                .actual
                .iter()
                .map(|p| comma_letters(p.iter().map(|a| a.letter())))
                .collect(),
            planner_paths: self
                .planned
                .iter()
                .map(|p| comma_letters(p.iter().map(|a| a.map_or('T', TurnAction::letter))))
                .collect(),
            planner_times,
            errors: self.errors.clone(),
            events: self.events.clone(),
            tasks: self
                .listed
                .iter()
                .map(|t| (t.id, grid.position(t.cell).y, grid.position(t.cell).x))
                .collect(),
        }
    }
}

/// The competition's output file (JSON), the fields in its order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Output {
    /// `MAPF_T`.
    pub action_model: String,
    /// `Yes` when every joint step was allowed, else `No`.
    #[serde(rename = "AllValid")]
    pub all_valid: String,
    /// The robots.
    pub team_size: usize,
    /// Per robot: start row, column and heading letter.
    pub start: Vec<(u32, u32, String)>,
    /// The score: errands finished.
    pub num_task_finished: u64,
    /// Σ over robots of the steps they held a task.
    pub sum_of_cost: u64,
    /// The largest of those.
    pub makespan: u64,
    /// Per robot: the executed actions, `F,R,C,W` letters separated by commas.
    pub actual_paths: Vec<String>,
    /// Per robot: the planner's actions (`T`: none given in time).
    #[serde(default)]
    pub planner_paths: Vec<String>,
    /// Per step: the planner's time, in seconds.
    #[serde(default)]
    pub planner_times: Vec<f64>,
    /// Refused steps: `[robot, other robot or −1, step, message]`.
    #[serde(default)]
    pub errors: Vec<(i64, i64, u32, String)>,
    /// Per robot: `[task id, step, "assigned" | "finished"]`.
    #[serde(default)]
    pub events: Vec<Vec<Event>>,
    /// The tasks assigned: `[id, row, column]`.
    #[serde(default)]
    pub tasks: Vec<(u64, u32, u32)>,
}

/// A solution replayed under the competition's rules ([`replay`]).
#[derive(Debug, Clone)]
pub struct Replay {
    /// Our output for the solution's actions.
    pub output: Output,
    /// The steps replayed (the longest robot's actions).
    pub steps: u32,
    /// Whether the planner's actions were replayed (`plannerPaths`, which the competition
    /// filtered into the executed ones), rather than the executed `actualPaths`.
    pub planned: bool,
}

/// Replay a solution on `problem` from step 0 and recompute its score: the planner's actions
/// (`plannerPaths`) when the file has them, through the competition's filter (a step that is
/// not allowed, or that lacks an action, makes every robot wait), so that `AllValid`, the
/// errors and the executed actions are recomputed too; else the executed `actualPaths`.
///
/// # Errors
/// [`LorrError::Solution`] when its team size or starts are not the problem's, or an action
/// letter is unknown.
pub fn replay(problem: Problem, solution: &Output) -> Result<Replay, LorrError> {
    let (paths, planned) = solution_actions(
        &problem,
        solution.team_size,
        &solution.start,
        &solution.actual_paths,
        &solution.planner_paths,
    )?;
    let mut errands = Errands::new(problem)?;
    let steps = paths.iter().map(Vec::len).max().unwrap_or(0);
    for t in 0..steps {
        // A robot whose actions end before the others' has none: the competition's timeout.
        let actions: Vec<Option<TurnAction>> =
            paths.iter().map(|p| p.get(t).copied().flatten()).collect();
        errands.step(&actions);
        if errands.is_done() {
            break;
        }
    }
    Ok(Replay {
        steps: errands.time(),
        output: errands.output(Vec::new()),
        planned,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lorr::ProblemFile;

    fn problem(assignment: Assignment, reveal: usize) -> Problem {
        let file = ProblemFile {
            task_assignment_strategy: Some(assignment),
            ..ProblemFile::for_tests(2, reveal as f64, false)
        };
        // A 4 × 2 map; E and S cells are free.
        let map = "type octile\nheight 2\nwidth 4\nmap\n.E.S\n..T.\n";
        Problem::new(&file, map, "3\n0\n4\n7\n", "4\n1\n5\n2\n3\n").unwrap()
    }

    #[test]
    fn roundrobin_takes_every_nth_task_and_ids_count_assignments() {
        let mut e = Errands::new(problem(Assignment::RoundRobin, 1)).unwrap();
        // Robot 0 at cell 0 gets task cell 1, robot 1 at cell 4 gets 5.
        assert_eq!(e.goals(), [Some(1), Some(5)]);
        use TurnAction::{Forward as F, Wait as W};
        let out = e.step(&[Some(F), Some(F)]);
        assert_eq!((out.refused, out.finished), (None, vec![0, 1]));
        // Robot 0's next: list index 2 (cell 2), id 2; robot 1: index 3 (cell 3), id 3.
        assert_eq!(e.goals(), [Some(2), Some(3)]);
        assert_eq!(e.finished(), 2);
        // Robot 1 cannot go forward into the obstacle at (2, 1): every robot waits.
        let out = e.step(&[Some(F), Some(F)]);
        assert_eq!(out.refused, Some(TurnConflict::Blocked { robot: 1 }));
        let o = e.output(vec![0.0, 0.0]);
        assert_eq!(o.all_valid, "No");
        assert_eq!(o.actual_paths, ["F,W", "F,W"]);
        assert_eq!(o.planner_paths, ["F,F", "F,F"]);
        assert_eq!(o.errors, [(1, -1, 2, "unallowed move".to_string())]);
        assert_eq!(
            o.events[0][..2],
            [(0, 0, "assigned".into()), (0, 1, "finished".into())]
        );
        assert_eq!(o.events[1][2], (3, 1, "assigned".into()));
        assert_eq!(o.tasks[..2], [(0, 0, 1), (1, 1, 1)]);
        assert_eq!((o.sum_of_cost, o.makespan), (4, 2));
        // A missing action is the competition's timeout: all wait, recorded as T.
        e.step(&[Some(W)]);
        assert_eq!(e.output(Vec::new()).planner_paths[1], "F,F,T");
    }

    #[test]
    fn greedy_hands_out_the_list_once_and_the_run_ends_with_it() {
        let mut e = Errands::new(problem(Assignment::Greedy, 2)).unwrap();
        assert_eq!(e.held(0).collect::<Vec<_>>(), [1, 5]);
        assert_eq!(e.held(1).collect::<Vec<_>>(), [2, 3]);
        use TurnAction::Forward as F;
        e.step(&[Some(F), Some(TurnAction::Wait)]);
        assert_eq!(e.finished(), 1);
        assert_eq!(e.held(0).collect::<Vec<_>>(), [5], "the list ran out");
        assert!(!e.is_done());
    }

    #[test]
    fn replays_recompute_the_score_and_refuse_foreign_solutions() {
        let p = problem(Assignment::RoundRobin, 1);
        let mut e = Errands::new(p.clone()).unwrap();
        e.step(&[Some(TurnAction::Forward), Some(TurnAction::Forward)]);
        let ours = e.output(vec![0.0]);
        let again = replay(p.clone(), &ours).unwrap();
        assert_eq!(again.output.num_task_finished, 2);
        assert_eq!(again.output.events, ours.events);
        let mut foreign = ours.clone();
        foreign.start[1].2 = "N".into();
        assert!(matches!(
            replay(p.clone(), &foreign),
            Err(LorrError::Solution(_))
        ));
        foreign = ours.clone();
        foreign.planner_paths[0] = "F,X".into();
        let e = replay(p.clone(), &foreign).unwrap_err().to_string();
        assert!(e.contains("robot 0, step 2"), "{e}");
        // The planner's actions are replayed through the filter: a step without an action
        // for every robot is refused, and the executed actions are recomputed.
        let mut late = ours.clone();
        late.planner_paths = vec!["T".into(), "F".into()];
        let again = replay(p.clone(), &late).unwrap();
        assert!(again.planned);
        assert_eq!(
            (
                again.output.all_valid.as_str(),
                again.output.num_task_finished
            ),
            ("No", 0)
        );
        assert_eq!(again.output.actual_paths, ["W", "W"]);
        // Without planner paths, the executed ones are replayed.
        late.planner_paths.clear();
        let again = replay(p, &late).unwrap();
        assert!(!again.planned);
        assert_eq!(again.output.num_task_finished, 2);
    }
}
