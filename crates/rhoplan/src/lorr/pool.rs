//! The 2024 rules: a pool of revealed tasks of several errands, scheduled by the planner
//! ([`TaskPool`]), rhoplan's scheduler ([`GreedyScheduler`]), and the 2024 output file
//! ([`Output2024`]).
//!
//! As the 2024 start kit (v2.1.2) runs them: at step 0 the pool is filled to its size with the
//! task list read cyclically (task id i is line i mod m); the robots hold no task. Each step
//! the planner proposes a task per robot (or none) and the actions; the actions are executed
//! (or every robot waits, as under the 2023 rules); then the proposal is checked and, if
//! valid, becomes the assignment — a task proposed must be in the pool and proposed once, and
//! a robot whose task is opened (its first errand done) must keep it, else the whole proposal
//! is refused and the assignment stays; then every robot on its task's next errand finishes
//! that errand (at most one a step), a task whose errands are all finished leaves the pool,
//! and the pool is topped up. A step on which the planner gives no action at all (its time
//! ran out) is a timeout: every robot waits and no task is updated.

use std::collections::{BTreeSet, HashMap};

use serde::{Deserialize, Serialize};

use super::nearest::Spot;
use super::{
    comma_letters, filter_step, solution_actions, start_record, LorrError, Problem, Rules,
    StepOutcome, VERSION_2024,
};
use crate::map::Cell;
use crate::turning::{Heading, TurnAction, TurnState};

/// A task revealed into the pool.
#[derive(Debug, Clone)]
struct Revealed {
    /// Its line in the task list.
    line: usize,
    /// The step it was revealed at.
    released: u32,
    /// Errands finished (the next errand's index).
    done: usize,
    /// The robot it is assigned to.
    robot: Option<usize>,
}

/// A task event of the 2024 output: `[step, robot, task id, errands finished]`, one per
/// errand finished.
pub type PoolEvent = (u32, usize, u64, usize);

/// A refused proposal of the 2024 output: `[task id, robot, other robot, step, message]`
/// (−1 where none).
pub type ScheduleError = (i64, i64, i64, u32, String);

/// The competition's simulation of a 2024 problem: the robots' states, the pool of revealed
/// tasks, the assignment, the tasks finished, and the record that becomes the output file.
#[derive(Debug, Clone)]
pub struct TaskPool {
    problem: Problem,
    size: usize,
    states: Vec<TurnState>,
    /// Every task revealed, by id.
    tasks: Vec<Revealed>,
    /// The ids of the tasks in the pool (revealed, not finished).
    ongoing: BTreeSet<u64>,
    assigned: Vec<Option<u64>>,
    time: u32,
    finished: u64,
    costs: Vec<u64>,
    all_valid: bool,
    timeouts: u64,
    errors: Vec<(i64, i64, u32, String)>,
    schedule_errors: Vec<ScheduleError>,
    /// Executed actions; `None`: a timeout step.
    actual: Vec<Vec<Option<TurnAction>>>,
    planned: Vec<Vec<Option<TurnAction>>>,
    actual_schedule: Vec<Vec<(u32, i64)>>,
    planner_schedule: Vec<Vec<(u32, i64)>>,
    events: Vec<PoolEvent>,
    /// A proposal's tasks seen so far, with their robot (scratch of each step's check).
    seen: HashMap<u64, usize>,
}

fn code(task: Option<u64>) -> i64 {
    task.map_or(-1, |t| t as i64)
}

impl TaskPool {
    /// The problem at step 0: robots on their starts facing east, no task assigned, the pool
    /// filled.
    ///
    /// # Errors
    /// [`LorrError::Problem`] for a problem under the 2023 rules ([`super::Errands`] runs
    /// those).
    pub fn new(problem: Problem) -> Result<TaskPool, LorrError> {
        let Rules::Lorr2024 { pool } = problem.rules else {
            return Err(LorrError::Problem(
                "a problem under the 2023 rules: its tasks are assigned, not scheduled".into(),
            ));
        };
        Ok(TaskPool::with_pool(problem, pool))
    }

    /// [`TaskPool::new`] with the pool's size given (the problem's own).
    pub(super) fn with_pool(problem: Problem, pool: usize) -> TaskPool {
        let n = problem.starts.len();
        let states = problem.start_states();
        let mut p = TaskPool {
            size: pool,
            states,
            tasks: Vec::new(),
            ongoing: BTreeSet::new(),
            assigned: vec![None; n],
            time: 0,
            finished: 0,
            costs: vec![0; n],
            all_valid: true,
            timeouts: 0,
            errors: Vec::new(),
            schedule_errors: Vec::new(),
            actual: vec![Vec::new(); n],
            planned: vec![Vec::new(); n],
            actual_schedule: vec![Vec::new(); n],
            planner_schedule: vec![Vec::new(); n],
            events: Vec::new(),
            seen: HashMap::new(),
            problem,
        };
        p.reveal();
        p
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

    /// The tasks finished so far (every errand of each).
    pub fn finished(&self) -> u64 {
        self.finished
    }

    /// Each robot's assigned task (the last valid proposal, less the tasks finished since).
    pub fn assigned(&self) -> &[Option<u64>] {
        &self.assigned
    }

    /// The tasks in the pool, by increasing id.
    pub fn ongoing(&self) -> impl Iterator<Item = u64> + '_ {
        self.ongoing.iter().copied()
    }

    /// The robot task `task` is assigned to, if it is.
    pub fn robot_of(&self, task: u64) -> Option<usize> {
        self.tasks.get(task as usize).and_then(|t| t.robot)
    }

    /// Whether `task`'s first errand is finished (its robot must then keep it).
    pub fn is_opened(&self, task: u64) -> bool {
        self.tasks.get(task as usize).is_some_and(|t| t.done > 0)
    }

    /// The errands of `task` not yet finished, in order (empty for an unknown or finished
    /// task).
    pub fn errands_left(&self, task: u64) -> &[Cell] {
        match self.tasks.get(task as usize) {
            Some(t) => &self.problem.tasks[t.line][t.done..],
            None => &[],
        }
    }

    /// Turn robot `robot` to `heading` in no time: for the comparison with robots on the
    /// grid only ([`super::Errands::face`]), never in a run for the competition.
    pub fn face(&mut self, robot: usize, heading: Heading) {
        self.states[robot].heading = heading;
    }

    /// Each robot's goal under `proposal`: the next errand of the task proposed for it
    /// (`None`: no task, or one not in the pool).
    pub fn goals(&self, proposal: &[Option<u64>]) -> Vec<Option<Cell>> {
        (0..self.states.len())
            .map(|k| {
                let task = proposal.get(k).copied().flatten()?;
                if !self.ongoing.contains(&task) {
                    return None;
                }
                self.errands_left(task).first().copied()
            })
            .collect()
    }

    /// One step: the planner's `actions` (all `None`: a timeout, every robot waits and no
    /// task is updated; some `None`: the step is refused), executed if they are allowed, else
    /// every robot waits; then `proposal` (a task per robot or none) checked and assigned,
    /// errands finished, the pool topped up.
    pub fn step(
        &mut self,
        actions: &[Option<TurnAction>],
        proposal: &[Option<u64>],
    ) -> StepOutcome {
        let n = self.states.len();
        for (k, plan) in self.planned.iter_mut().enumerate() {
            plan.push(actions.get(k).copied().flatten());
        }
        let timeout = actions.len() == n && actions.iter().all(Option::is_none);
        for (k, cost) in self.costs.iter_mut().enumerate() {
            // A timeout's proposal never reaches the system: the assignment counts then.
            let held = if timeout {
                self.assigned[k]
            } else {
                proposal.get(k).copied().flatten()
            };
            if held.is_some() {
                *cost += 1;
            }
        }
        self.time += 1;
        if timeout {
            self.timeouts += 1;
            for path in &mut self.actual {
                path.push(None);
            }
            return StepOutcome {
                refused: None,
                finished: Vec::new(),
            };
        }
        let (executed, refused) = filter_step(
            &self.problem.grid,
            &mut self.states,
            actions,
            self.time,
            &mut self.errors,
        );
        self.all_valid &= refused.is_none();
        for (path, &a) in self.actual.iter_mut().zip(&executed) {
            path.push(Some(a));
        }
        self.set_assignment(proposal);
        let finished = self.finish_errands();
        self.reveal();
        StepOutcome { refused, finished }
    }

    fn refuse(&mut self, task: i64, robot: i64, other: i64, message: &str) {
        self.schedule_errors
            .push((task, robot, other, self.time, message.into()));
    }

    fn set_assignment(&mut self, proposal: &[Option<u64>]) {
        let (n, t) = (self.states.len(), self.time);
        for (log, &p) in self.planner_schedule.iter_mut().zip(proposal) {
            if log.last().map(|e| e.1) != Some(code(p)) {
                log.push((t, code(p)));
            }
        }
        if proposal.len() != n {
            self.refuse(-1, -1, -1, "Invalid schedule size");
            return;
        }
        if !self.check_proposal(proposal) {
            return;
        }
        for a in 0..n {
            if let Some(current) = self.assigned[a] {
                self.tasks[current as usize].robot = None;
            }
        }
        for (a, &p) in proposal.iter().enumerate() {
            self.assigned[a] = p;
            if let Some(task) = p {
                self.tasks[task as usize].robot = Some(a);
            }
        }
        for (log, &p) in self.actual_schedule.iter_mut().zip(&self.assigned) {
            if log.last().map(|e| e.1) != Some(code(p)) {
                log.push((t, code(p)));
            }
        }
    }

    /// Whether `proposal` (one per robot) may be assigned: every task proposed in the pool
    /// and proposed once, every robot with an opened task keeping it; else the first fault is
    /// logged, with the kit's message.
    fn check_proposal(&mut self, proposal: &[Option<u64>]) -> bool {
        self.seen.clear();
        for (a, &p) in proposal.iter().enumerate() {
            if let Some(task) = p {
                if !self.ongoing.contains(&task) {
                    self.refuse(task as i64, a as i64, -1, "task already finished");
                    return false;
                }
                if let Some(&b) = self.seen.get(&task) {
                    let message = "task is already assigned by the second agent at the same time";
                    self.refuse(task as i64, a as i64, b as i64, message);
                    return false;
                }
                self.seen.insert(task, a);
            }
            if let Some(current) = self.assigned[a] {
                let held = &self.tasks[current as usize];
                if held.done > 0 && p != Some(current) {
                    let holder = held.robot.map_or(-1, |r| r as i64);
                    let message = "task is already opened by the second agent";
                    self.refuse(code(p), a as i64, holder, message);
                    return false;
                }
            }
        }
        true
    }

    fn finish_errands(&mut self) -> Vec<usize> {
        let mut finished = Vec::new();
        for k in 0..self.states.len() {
            let Some(id) = self.assigned[k] else { continue };
            let task = &mut self.tasks[id as usize];
            let errands = &self.problem.tasks[task.line];
            if self.states[k].cell != errands[task.done] {
                continue;
            }
            task.done += 1;
            if task.done == errands.len() {
                self.assigned[k] = None;
                self.ongoing.remove(&id);
                self.finished += 1;
                finished.push(k);
            }
            self.events.push((self.time, k, id, task.done));
        }
        finished
    }

    fn reveal(&mut self) {
        while self.ongoing.len() < self.size {
            let id = self.tasks.len();
            self.tasks.push(Revealed {
                line: id % self.problem.tasks.len(),
                released: self.time,
                done: 0,
                robot: None,
            });
            self.ongoing.insert(id as u64);
        }
    }

    /// The output file's contents, with the planner's time per step in seconds.
    pub fn output(&self, planner_times: Vec<f64>) -> Output2024 {
        let grid = &self.problem.grid;
        let schedule = |log: &Vec<Vec<(u32, i64)>>| -> Vec<String> {
            log.iter()
                .map(|l| {
                    l.iter()
                        .map(|(t, id)| format!("{t}:{id}"))
                        .collect::<Vec<_>>()
                        .join(",")
                })
                .collect()
        };
        Output2024 {
            action_model: "MAPF_T".into(),
            all_valid: Some(if self.all_valid { "Yes" } else { "No" }.into()),
            version: VERSION_2024.into(),
            team_size: self.states.len(),
            start: start_record(grid, &self.problem.starts),
            num_task_finished: self.finished,
            sum_of_cost: Some(self.costs.iter().sum()),
            makespan: self.costs.iter().copied().max().unwrap_or(0),
            num_planner_errors: self.errors.len() as u64,
            num_schedule_errors: self.schedule_errors.len() as u64,
            num_entry_timeouts: self.timeouts,
            actual_paths: self
                .actual
                .iter()
                .map(|p| comma_letters(p.iter().map(|a| a.map_or('T', TurnAction::letter))))
                .collect(),
            planner_paths: self
                .planned
                .iter()
                .map(|p| comma_letters(p.iter().map(|a| a.map_or('T', TurnAction::letter))))
                .collect(),
            planner_times,
            errors: self.errors.clone(),
            actual_schedule: schedule(&self.actual_schedule),
            planner_schedule: schedule(&self.planner_schedule),
            schedule_errors: self.schedule_errors.clone(),
            events: self.events.clone(),
            tasks: self
                .tasks
                .iter()
                .enumerate()
                .map(|(id, t)| {
                    let cells = self.problem.tasks[t.line]
                        .iter()
                        .flat_map(|&c| [grid.position(c).y, grid.position(c).x])
                        .collect();
                    (id as u64, t.released, cells)
                })
                .collect(),
        }
    }
}

/// rhoplan's scheduler for the 2024 rules, greedy on estimates: a task's cost to a robot is
/// the Manhattan distance from the robot's cell to the task's next errand plus those between
/// the task's errands (no search). A robot keeps a task it has opened. Each robot without a
/// task, in index order, takes the task of the pool it would finish soonest, ties to the lower
/// id: an unassigned one, or one whose robot has not opened it and would take longer to finish
/// it — that robot is then without a task and chooses in its turn. A step gives at most twice as
/// many turns as robots were without a task at its start (and 16 more): a robot left over
/// chooses at the next step. (The start kit's default
/// scheduler hands out unassigned tasks the same way, with distances on the map; the 2024
/// winners' schedules take unopened tasks back too.)
#[derive(Debug, Clone, Default)]
pub struct GreedyScheduler {
    /// This step's tasks to hand out: unassigned, or assigned and not opened.
    candidates: Vec<Candidate>,
    proposal: Vec<Option<u64>>,
    queue: std::collections::VecDeque<usize>,
    /// The candidates by their next errand, for the search of a robot's cheapest.
    buckets: super::nearest::Buckets,
}

/// A task the scheduler may hand out this step.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    task: u64,
    /// Its next errand's column and row, and the Manhattan length between its errands.
    spot: Spot,
    /// Its robot in this step's proposal, and that robot's cost; `u64::MAX` while none.
    holder: Option<usize>,
    cost: u64,
}

impl GreedyScheduler {
    /// A scheduler.
    pub fn new() -> Self {
        Self::default()
    }

    /// This step's proposal: a task (or none) per robot.
    pub fn propose(&mut self, pool: &TaskPool) -> &[Option<u64>] {
        let grid = &pool.problem.grid;
        let at = |c: Cell| {
            let p = grid.position(c);
            (p.x, p.y)
        };
        let manhattan = |a: Cell, b: Cell| u64::from(grid.manhattan(a, b));
        let states = pool.states();
        self.candidates.clear();
        for task in pool.ongoing() {
            let holder = pool.robot_of(task);
            if holder.is_some() && pool.is_opened(task) {
                continue;
            }
            let errands = pool.errands_left(task);
            let Some(&first) = errands.first() else {
                continue;
            };
            let own = errands.windows(2).map(|w| manhattan(w[0], w[1])).sum();
            // A task nobody holds is taken by any robot: its cost is the most.
            let cost = holder.map_or(u64::MAX, |h| manhattan(states[h].cell, first) + own);
            self.candidates.push(Candidate {
                task,
                spot: Spot { at: at(first), own },
                holder,
                cost,
            });
        }
        let spots = self.candidates.iter().map(|c| c.spot);
        self.buckets.fill(grid.width(), grid.height(), spots);
        self.proposal.clear();
        self.proposal.extend_from_slice(pool.assigned());
        self.queue.clear();
        self.queue
            .extend((0..states.len()).filter(|&k| self.proposal[k].is_none()));
        // Each hand-over lowers a task's cost, so the queue ends; the turns are bounded so
        // that a step's work is bounded too. A robot left over chooses at the next step
        // (taking an unassigned task at once instead was tried: MR24-SORTATION 47,616 tasks
        // against 81,755, single runs).
        let mut turns = 2 * self.queue.len() + 16;
        while let Some(k) = self.queue.pop_front() {
            if turns == 0 {
                break;
            }
            turns -= 1;
            let here = at(states[k].cell);
            let candidates = &self.candidates;
            let best = self.buckets.cheapest(
                here,
                |i| candidates[i].spot,
                |i| candidates[i].task,
                |i, cost| cost < candidates[i].cost,
            );
            if let Some((cost, task, i)) = best {
                let c = &mut self.candidates[i];
                if let Some(h) = c.holder.replace(k) {
                    self.proposal[h] = None;
                    self.queue.push_back(h);
                }
                c.cost = cost;
                self.proposal[k] = Some(task);
            }
        }
        &self.proposal
    }
}

/// The competition's 2024 output file (JSON), the fields in the start kit's order. Fields the
/// archive's trimmed solutions leave out read as empty.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Output2024 {
    /// `MAPF_T`.
    pub action_model: String,
    /// `Yes` when every joint step was allowed, else `No` (the 2024 start kit v2.0 wrote it;
    /// PlanViz's 2024 example has it).
    #[serde(rename = "AllValid", default, skip_serializing_if = "Option::is_none")]
    pub all_valid: Option<String>,
    /// `2024 LoRR`.
    pub version: String,
    /// The robots.
    pub team_size: usize,
    /// Per robot: start row, column and heading letter.
    pub start: Vec<(u32, u32, String)>,
    /// The score: tasks finished (all their errands).
    pub num_task_finished: u64,
    /// Σ over robots of the steps at which a task was proposed for it (on a timeout step:
    /// assigned to it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sum_of_cost: Option<u64>,
    /// The largest of those.
    pub makespan: u64,
    /// Refused steps (conflicts, blocked moves, missing actions).
    #[serde(default)]
    pub num_planner_errors: u64,
    /// Refused proposals.
    #[serde(default)]
    pub num_schedule_errors: u64,
    /// Steps the planner gave no action at all.
    #[serde(default)]
    pub num_entry_timeouts: u64,
    /// Per robot: the executed actions, `F,R,C,W` letters (`T`: a timeout step).
    pub actual_paths: Vec<String>,
    /// Per robot: the planner's actions (`T`: none given).
    #[serde(default)]
    pub planner_paths: Vec<String>,
    /// Per step: the planner's time, in seconds.
    #[serde(default)]
    pub planner_times: Vec<f64>,
    /// Refused steps: `[robot, other robot or −1, step, message]`.
    #[serde(default)]
    pub errors: Vec<(i64, i64, u32, String)>,
    /// Per robot: `step:task` whenever its assignment changed (−1: none).
    #[serde(default)]
    pub actual_schedule: Vec<String>,
    /// Per robot: `step:task` whenever the planner's proposal for it changed.
    #[serde(default)]
    pub planner_schedule: Vec<String>,
    /// Refused proposals.
    #[serde(default)]
    pub schedule_errors: Vec<ScheduleError>,
    /// One per errand finished.
    #[serde(default)]
    pub events: Vec<PoolEvent>,
    /// Every task revealed: `[id, step revealed, [row, column, row, column, …]]`.
    #[serde(default)]
    pub tasks: Vec<(u64, u32, Vec<u32>)>,
}

/// A 2024 solution replayed under the competition's rules ([`replay_2024`]).
#[derive(Debug, Clone)]
pub struct Replay2024 {
    /// Our output for the solution's actions and schedule.
    pub output: Output2024,
    /// The steps replayed.
    pub steps: u32,
    /// Whether the planner's actions were replayed (`plannerPaths`), rather than the
    /// executed `actualPaths`.
    pub planned: bool,
    /// The schedule replayed: `plannerSchedule`, `actualSchedule`, or `None` when the file
    /// has neither (the archive's best-known solutions): then no task is assigned, and the
    /// errands, sum of costs and makespan cannot be recomputed — only the moves.
    pub schedule: Option<&'static str>,
}

fn parse_schedule(robot: usize, text: &str) -> Result<Vec<(u32, Option<u64>)>, LorrError> {
    let bad = |item: &str| {
        LorrError::Solution(format!(
            "robot {robot}: schedule entry {item:?} is not STEP:TASK"
        ))
    };
    text.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|item| {
            let (t, id) = item.split_once(':').ok_or_else(|| bad(item))?;
            let t: u32 = t.trim().parse().map_err(|_| bad(item))?;
            let id: i64 = id.trim().parse().map_err(|_| bad(item))?;
            Ok((t, u64::try_from(id).ok()))
        })
        .collect()
}

/// Replay a 2024 solution on `problem` from step 0: its actions (`plannerPaths` when it has
/// them, through the competition's filter; else `actualPaths`) and its schedule (the planner's
/// proposals, `plannerSchedule`, through the competition's checks; else `actualSchedule`;
/// else none), and recompute its score.
///
/// # Errors
/// [`LorrError::Solution`] when its team size or starts are not the problem's, an action
/// letter is unknown, or a schedule entry is malformed.
pub fn replay_2024(problem: Problem, solution: &Output2024) -> Result<Replay2024, LorrError> {
    let n = problem.starts.len();
    let (paths, planned) = solution_actions(
        &problem,
        solution.team_size,
        &solution.start,
        &solution.actual_paths,
        &solution.planner_paths,
    )?;
    let mut pool = TaskPool::new(problem)?;
    let (schedule, logs) = if solution.planner_schedule.len() == n {
        (Some("plannerSchedule"), &solution.planner_schedule)
    } else if solution.actual_schedule.len() == n {
        (Some("actualSchedule"), &solution.actual_schedule)
    } else {
        (None, &solution.planner_schedule)
    };
    let logs: Vec<Vec<(u32, Option<u64>)>> = match schedule {
        Some(_) => logs
            .iter()
            .enumerate()
            .map(|(k, l)| parse_schedule(k, l))
            .collect::<Result<_, _>>()?,
        None => vec![Vec::new(); n],
    };
    let steps = paths.iter().map(Vec::len).max().unwrap_or(0);
    let mut proposal = vec![None; n];
    let mut at = vec![0usize; n];
    for t in 0..steps {
        // The proposal made at step t is logged at the update after it, t + 1.
        for k in 0..n {
            while let Some(&(when, task)) = logs[k].get(at[k]) {
                if when > t as u32 + 1 {
                    break;
                }
                proposal[k] = task;
                at[k] += 1;
            }
        }
        let actions: Vec<Option<TurnAction>> =
            paths.iter().map(|p| p.get(t).copied().flatten()).collect();
        pool.step(&actions, &proposal);
    }
    Ok(Replay2024 {
        steps: pool.time(),
        output: pool.output(Vec::new()),
        planned,
        schedule,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lorr::ProblemFile;
    use TurnAction::{Clockwise as R, Forward as F, Wait as W};

    /// A 4 × 2 map (cells 0–3 on top, 4–7 below, 6 an obstacle), two robots at 0 and 4,
    /// `reveal` × 2 tasks in the pool.
    fn problem(reveal: f64, tasks: &str) -> Problem {
        let file = ProblemFile::for_tests(2, reveal, true);
        let map = "type octile\nheight 2\nwidth 4\nmap\n.E.S\n..T.\n";
        Problem::new(&file, map, "2\n0\n4\n", tasks).unwrap()
    }

    #[test]
    fn tasks_of_several_errands_finish_in_order_and_the_pool_is_topped_up() {
        // Task 0: cells 1 then 2; task 1: cell 5; task 2: cell 3 (then the list repeats).
        let mut pool = TaskPool::new(problem(1.5, "# v\n3\n1,2\n5\n3\n")).unwrap();
        assert_eq!(pool.ongoing().collect::<Vec<_>>(), [0, 1, 2]);
        let mut s = GreedyScheduler::new();
        // Robot 0 at (0, 0): task 0 costs 1 + 1, task 1 costs 2 (a tie: the lower id);
        // robot 1 at (0, 1): task 1 costs 1.
        let proposal = s.propose(&pool).to_vec();
        assert_eq!(proposal, [Some(0), Some(1)]);
        assert_eq!(pool.goals(&proposal), [Some(1), Some(5)]);
        // Step 1: both drive east; robot 0 opens task 0, robot 1 finishes task 1.
        let out = pool.step(&[Some(F), Some(F)], &proposal);
        assert_eq!(out.finished, [1]);
        assert_eq!(pool.assigned(), [Some(0), None]);
        assert_eq!(pool.errands_left(0), [2]);
        assert_eq!(
            pool.ongoing().collect::<Vec<_>>(),
            [0, 2, 3],
            "task 3 revealed"
        );
        assert_eq!(pool.errands_left(3), [1, 2], "task 3 is line 0 again");
        // Robot 0 keeps its opened task; robot 1 at (1, 1) takes task 3 (1 + 1) over task
        // 2 (2 + 1).
        let proposal = s.propose(&pool).to_vec();
        assert_eq!(proposal, [Some(0), Some(3)]);
        assert_eq!(pool.goals(&proposal), [Some(2), Some(1)]);
        let out = pool.step(&[Some(F), Some(W)], &proposal);
        assert_eq!((out.finished, pool.finished()), (vec![0], 2));
        let o = pool.output(vec![0.0; 2]);
        assert_eq!(o.version, VERSION_2024);
        assert_eq!(o.num_task_finished, 2);
        assert_eq!(o.events, [(1, 0, 0, 1), (1, 1, 1, 1), (2, 0, 0, 2)]);
        assert_eq!(o.actual_paths, ["F,F", "F,W"]);
        assert_eq!(
            o.actual_schedule,
            ["1:0", "1:1,2:3"],
            "logged when a proposal is accepted"
        );
        assert_eq!(o.planner_schedule, ["1:0", "1:1,2:3"]);
        assert_eq!(o.tasks[0], (0, 0, vec![0, 1, 0, 2]));
        assert_eq!(o.tasks[3].1, 1, "task 3 released at step 1");
        assert_eq!((o.sum_of_cost, o.makespan), (Some(4), 2));
        assert_eq!((o.num_planner_errors, o.num_schedule_errors), (0, 0));
    }

    #[test]
    fn a_closer_robot_takes_over_an_unopened_task() {
        // A 6 × 2 open map; robot 0 at (0, 0), robot 1 at (2, 1). Task 0: (2, 0) then (5, 0);
        // task 1: (2, 1), where robot 1 stands; task 2 is line 0 again.
        let file = ProblemFile::for_tests(2, 1.0, true);
        let map = "type octile\nheight 2\nwidth 6\nmap\n......\n......\n";
        let p = Problem::new(&file, map, "2\n0\n8\n", "2\n2,5\n8\n").unwrap();
        let mut pool = TaskPool::new(p).unwrap();
        let mut s = GreedyScheduler::new();
        // Robot 0 first takes task 1 (cost 3 against 5); robot 1, on it (cost 0), takes it
        // over, and robot 0 chooses again: task 0.
        let proposal = s.propose(&pool).to_vec();
        assert_eq!(proposal, [Some(0), Some(1)]);
        // Robot 1 finishes task 1 where it stands; task 2 is revealed.
        pool.step(&[Some(W), Some(W)], &proposal);
        assert_eq!(pool.assigned(), [Some(0), None]);
        // Robot 1 is closer to task 0 (1 + 3) than robot 0 (2 + 3), which has not opened it:
        // robot 1 takes it, robot 0 takes task 2.
        let proposal = s.propose(&pool).to_vec();
        assert_eq!(proposal, [Some(2), Some(0)]);
        pool.step(&[Some(F), Some(TurnAction::CounterClockwise)], &proposal);
        // Robot 1 opens task 0 at (2, 0), and keeps it; every proposal was valid.
        pool.step(&[Some(W), Some(F)], &proposal);
        assert!(pool.is_opened(0));
        assert_eq!(s.propose(&pool), [Some(2), Some(0)]);
        assert_eq!(pool.output(Vec::new()).num_schedule_errors, 0);
    }

    #[test]
    fn invalid_proposals_are_refused_whole_and_the_assignment_stays() {
        let mut pool = TaskPool::new(problem(1.0, "2\n2,1\n3\n")).unwrap();
        // A task not in the pool.
        pool.step(&[Some(W), Some(W)], &[Some(7), None]);
        assert_eq!(pool.assigned(), [None, None]);
        // One task twice.
        pool.step(&[Some(W), Some(W)], &[Some(0), Some(0)]);
        assert_eq!(pool.assigned(), [None, None]);
        // Valid: robot 0 takes task 0 and opens it at cell 2 two steps later.
        pool.step(&[Some(F), Some(W)], &[Some(0), None]);
        pool.step(&[Some(F), Some(W)], &[Some(0), None]);
        assert_eq!(pool.errands_left(0), [1]);
        // An opened task cannot be taken away, nor handed to another robot.
        pool.step(&[Some(W), Some(W)], &[Some(1), None]);
        pool.step(&[Some(W), Some(W)], &[None, Some(0)]);
        assert_eq!(pool.assigned(), [Some(0), None]);
        // A wrong count.
        pool.step(&[Some(W), Some(W)], &[Some(0)]);
        let o = pool.output(Vec::new());
        let messages: Vec<&str> = o.schedule_errors.iter().map(|e| e.4.as_str()).collect();
        assert_eq!(
            messages,
            [
                "task already finished",
                "task is already assigned by the second agent at the same time",
                "task is already opened by the second agent",
                "task is already opened by the second agent",
                "Invalid schedule size",
            ]
        );
        assert_eq!(o.schedule_errors[1], (0, 1, 0, 2, messages[1].to_string()));
        assert_eq!(o.num_schedule_errors, 5);
        assert_eq!(o.planner_schedule[0], "1:7,2:0,5:1,6:-1,7:0");
        // The kit logs the assignment only when a proposal is accepted.
        assert_eq!(o.actual_schedule[0], "3:0");
    }

    #[test]
    fn a_timeout_waits_without_an_update_and_a_refused_step_is_an_error() {
        let mut pool = TaskPool::new(problem(1.0, "1\n1\n")).unwrap();
        pool.step(&[None, None], &[Some(0), None]);
        assert_eq!(pool.assigned(), [None, None], "no update on a timeout");
        // Robot 1, on the bottom row, turns south and drives off the map: refused.
        pool.step(&[Some(W), Some(R)], &[Some(0), None]);
        pool.step(&[Some(F), Some(F)], &[Some(0), None]);
        let o = pool.output(Vec::new());
        assert_eq!(o.num_entry_timeouts, 1);
        assert_eq!(o.actual_paths, ["T,W,W", "T,R,W"]);
        assert_eq!(o.errors, [(1, -1, 3, "unallowed move".to_string())]);
        assert_eq!(o.all_valid.as_deref(), Some("No"));
        assert_eq!(o.num_task_finished, 0);
        // The costs of a timeout step count the assignment (none yet), not the proposal that
        // never reached the system, so a replay recomputes them.
        assert_eq!(o.sum_of_cost, Some(2));
        let again = replay_2024(pool.problem().clone(), &o).unwrap();
        assert_eq!(
            (again.output.sum_of_cost, again.output.makespan),
            (Some(2), 2)
        );
    }

    #[test]
    fn replays_recompute_the_score_with_a_schedule_and_the_moves_without() {
        let p = problem(1.5, "3\n1,2\n5\n3\n");
        let mut pool = TaskPool::new(p.clone()).unwrap();
        let mut s = GreedyScheduler::new();
        for a in [[F, F], [F, W], [R, W], [R, W], [F, W]] {
            let proposal = s.propose(&pool).to_vec();
            pool.step(&[Some(a[0]), Some(a[1])], &proposal);
        }
        let ours = pool.output(vec![0.0; 5]);
        let again = replay_2024(p.clone(), &ours).unwrap();
        assert_eq!(again.schedule, Some("plannerSchedule"));
        assert_eq!(again.output.num_task_finished, 2);
        assert_eq!(again.output.events, ours.events);
        assert_eq!(again.output.actual_schedule, ours.actual_schedule);
        // The executed schedule alone gives the same score.
        let mut actual_only = ours.clone();
        actual_only.planner_schedule.clear();
        let again = replay_2024(p.clone(), &actual_only).unwrap();
        assert_eq!(again.schedule, Some("actualSchedule"));
        assert_eq!(again.output.events, ours.events);
        // No schedule: the moves replay, no task is done.
        let mut trimmed = actual_only.clone();
        trimmed.actual_schedule.clear();
        trimmed.planner_paths.clear();
        let again = replay_2024(p.clone(), &trimmed).unwrap();
        assert_eq!((again.schedule, again.planned), (None, false));
        assert_eq!(again.output.num_task_finished, 0);
        assert_eq!(again.output.num_planner_errors, 0);
        // A malformed schedule names the robot.
        let mut bad = ours.clone();
        bad.planner_schedule[1] = "1:1,x".into();
        let e = replay_2024(p, &bad).unwrap_err().to_string();
        assert!(e.contains("robot 1") && e.contains("\"x\""), "{e}");
    }

    #[test]
    fn the_pool_size_and_the_rules_come_from_the_file() {
        let p = problem(2.5, "1\n1,2,3\n");
        assert_eq!(p.rules, Rules::Lorr2024 { pool: 5 });
        assert_eq!(p.tasks, [vec![1, 2, 3]]);
        assert!(TaskPool::new(problem(1.0, "1\n1\n")).is_ok());
        assert!(
            crate::lorr::Errands::new(p).is_err(),
            "2024 problems are not assigned"
        );
    }
}
