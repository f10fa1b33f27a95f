//! What a host environment gives a running simulation between steps (a simulator that embeds
//! rhoplan as its planner, such as POGEMA): the next task of a robot that finished one
//! ([`Simulation::give_task`]), and obstacles its robots have just found
//! ([`Simulation::reveal_obstacle`]), where the host holds the true map and the simulation
//! only what the robots have seen of it.

use super::Simulation;
use crate::map::Position;
use crate::tasks::TaskStream;

/// A task [`Simulation::give_task`] cannot give.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TaskError {
    /// The run's tasks are `once`.
    #[error("a task can be given only with lifelong tasks (tasks = \"lifelong\")")]
    NotLifelong,
    /// No step has run: the first targets are the scenario's.
    #[error("a task can be given only after a step (the first targets are the scenario's)")]
    BeforeFirstStep,
    /// No such robot.
    #[error("robot {robot}: there are {robots} robots")]
    NoRobot {
        /// The robot asked for.
        robot: usize,
        /// How many there are.
        robots: usize,
    },
    /// The robot has not finished its task.
    #[error(
        "robot {robot}: it stands on {at} and its target is {target}: its task is not finished"
    )]
    NotOnTarget {
        /// The robot.
        robot: usize,
        /// Where it stands.
        at: Position,
        /// Its target.
        target: Position,
    },
    /// The target is off the map.
    #[error("robot {robot}: target {target} is off the map")]
    OffMap {
        /// The robot.
        robot: usize,
        /// The target asked for.
        target: Position,
    },
    /// The target is an obstacle, or where the robot stands.
    #[error("robot {robot}: target {target} is an obstacle or the robot's own cell")]
    NotFree {
        /// The robot.
        robot: usize,
        /// The target asked for.
        target: Position,
    },
    /// Another robot has that target.
    #[error("robot {robot}: target {target} is robot {other}'s target")]
    Taken {
        /// The robot.
        robot: usize,
        /// The target asked for.
        target: Position,
        /// The robot whose target it is.
        other: usize,
    },
}

/// An obstacle [`Simulation::reveal_obstacle`] cannot reveal.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RevealError {
    /// The simulation was not made to take obstacles from outside.
    #[error(
        "obstacles can be revealed only to a simulation made for it (with_revealed_obstacles)"
    )]
    NotEnabled,
    /// The map changes by itself (a change rate and dynamic obstacles): the obstacles the
    /// environment moves and those revealed would mix.
    #[error(
        "obstacles can be revealed only on a map that does not change by itself (change rate \
         or dynamic share 0)"
    )]
    ChangingMap,
    /// The cell is off the map.
    #[error("cell {cell} is off the map")]
    OffMap {
        /// The cell asked for.
        cell: Position,
    },
    /// A robot stands on the cell, or has it as its target.
    #[error("cell {cell} is robot {robot}'s {what}")]
    Occupied {
        /// The cell asked for.
        cell: Position,
        /// The robot.
        robot: usize,
        /// `"cell"` or `"target"`.
        what: &'static str,
    },
}

impl Simulation {
    /// Lifelong tasks from outside: the simulation draws no task of its own, a robot that
    /// finishes one keeps its target until [`Simulation::give_task`] gives it the next (e.g.
    /// a host environment that draws the tasks itself). No effect with `tasks = "once"`.
    pub fn with_external_tasks(mut self) -> Self {
        self.tasks = self.tasks.take().map(TaskStream::external);
        self
    }

    /// Give robot `robot`, which stands on its target after the last step (its task
    /// finished), its next target `target`, as if the task stream had given it at that step:
    /// that step's metrics count the finished task and the trace lists it there (so the
    /// validator checks it as any other). `target` must be inside the map, passable, not
    /// where the robot stands and no other robot's target.
    pub fn give_task(&mut self, robot: usize, target: Position) -> Result<(), TaskError> {
        if self.tasks.is_none() {
            return Err(TaskError::NotLifelong);
        }
        if self.now == 0 {
            return Err(TaskError::BeforeFirstStep);
        }
        let n = self.positions.len();
        if robot >= n {
            return Err(TaskError::NoRobot { robot, robots: n });
        }
        let at = self.positions[robot];
        if at != self.targets[robot] {
            return Err(TaskError::NotOnTarget {
                robot,
                at: self.grid.position(at),
                target: self.grid.position(self.targets[robot]),
            });
        }
        let cell = self
            .grid
            .cell_at(target)
            .ok_or(TaskError::OffMap { robot, target })?;
        if !self.grid.is_passable(cell) || cell == at {
            return Err(TaskError::NotFree { robot, target });
        }
        // Between steps the forbidden cells are the targets (the stream's own rule).
        if self.buffers.forbidden[cell as usize] {
            let other = (0..n)
                .find(|&o| self.targets[o] == cell)
                .expect("a forbidden cell is a robot's target");
            return Err(TaskError::Taken {
                robot,
                target,
                other,
            });
        }
        let t = self.now;
        // The step's count of robots on their targets is taken after its new tasks.
        let counted = self.robots.arrived_at[robot].is_some();
        self.take_task(robot, cell, t);
        self.totals.tasks_finished += 1;
        if let Some(last) = self.per_step.last_mut() {
            last.tasks_finished += 1;
            last.arrived -= u32::from(counted);
        }
        if let Some(step) = self.trace.as_mut().and_then(|tr| tr.steps.last_mut()) {
            let at = step.tasks.partition_point(|task| task.robot < robot as u32);
            step.tasks.insert(
                at,
                crate::trace::TraceTask {
                    robot: robot as u32,
                    target: [target.x, target.y],
                },
            );
        }
        Ok(())
    }

    /// Obstacles from outside: the simulation's map holds what the robots know of the true
    /// map, and [`Simulation::reveal_obstacle`] adds the obstacles they find (a host
    /// environment whose map the robots discover). The trace says so (`info.revealed`), and its
    /// steps then add obstacles without removing as many.
    pub fn with_revealed_obstacles(mut self) -> Self {
        self.revealing = true;
        if let Some(info) = self.trace.as_mut().and_then(|t| t.info.as_mut()) {
            info.revealed = true;
        }
        self
    }

    /// Cell `cell` is an obstacle, found after the last step: it is one on the map at once,
    /// and the next step takes it as that step's change of the map (robots whose paths cross
    /// it replan; with a limited visibility, robots learn of it as they see it). A cell that
    /// is an obstacle already is left as it is.
    ///
    /// # Errors
    /// [`RevealError`]: the simulation was not made for it, its map changes by itself, the
    /// cell is off the map, or a robot stands on it or has it as its target.
    pub fn reveal_obstacle(&mut self, cell: Position) -> Result<(), RevealError> {
        if !self.revealing {
            return Err(RevealError::NotEnabled);
        }
        if self.config.environment.change.is_some() {
            return Err(RevealError::ChangingMap);
        }
        let c = self
            .grid
            .cell_at(cell)
            .ok_or(RevealError::OffMap { cell })?;
        if self.grid.is_blocked(c) {
            return Ok(());
        }
        for (what, cells) in [("cell", &self.positions), ("target", &self.targets)] {
            if let Some(robot) = cells.iter().position(|&p| p == c) {
                return Err(RevealError::Occupied { cell, robot, what });
            }
        }
        self.grid.set_blocked(c, true);
        self.revealed.push(c);
        Ok(())
    }
}
