//! Tasks: what a robot does once it reaches its target.
//!
//! With [`Tasks::Once`] (the paper's, the default) a robot that reaches its target stays there
//! and the run measures arrivals. With [`Tasks::Lifelong`] (warehouses), a robot that stands on
//! its target after a step's moves has finished a task and at once gets the next one: its next
//! target comes from a [`TaskStream`]: a seeded draw of free cells ([`TaskStream::uniform`]),
//! or first a list of cells taken in order by whoever finishes next (a MovingAI `.scen`'s
//! goals, [`TaskStream::with_list`]). Either way a new target is never an obstacle of the
//! current map, never another robot's target and never the robot's own cell; a list entry that
//! is any of these is skipped (and stays in the list for the next round), and where no list
//! entry fits (a `.scen` with no rows beyond the robots' own: every entry is a robot's target)
//! the draw gives the target.
//!
//! The run then measures throughput, the tasks finished per step, against the bound
//! n / d̄, where d̄ is the mean length of the tasks' first shortest paths (a robot cannot finish
//! more than one task per d̄ steps on average).

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::map::{Cell, Grid, Position};

/// What a robot does once it reaches its target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Tasks {
    /// One task per robot: it reaches its target and stays (the paper's).
    #[default]
    Once,
    /// Lifelong tasks: a robot that reaches its target gets the next one at once.
    Lifelong,
}

impl Tasks {
    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Once => "once",
            Self::Lifelong => "lifelong",
        }
    }

    /// Whether this is the paper's setting, `once` (a config file that does not name the key).
    pub fn is_once(&self) -> bool {
        *self == Self::Once
    }
}

/// Draws of a uniform stream before it scans the map for a cell.
const UNIFORM_TRIES: usize = 64;

/// Where the next targets of lifelong tasks come from.
#[derive(Debug, Clone)]
pub struct TaskStream {
    /// Cells taken in order, from `next` on, wrapping around (empty: none).
    list: Vec<Cell>,
    next: usize,
    /// The cells drawn from (the free cells of the largest connected area at t = 0).
    area: Vec<Cell>,
    rng: Box<ChaCha8Rng>,
}

impl TaskStream {
    /// Tasks drawn uniformly by `rng` from the passable cells of `grid`'s largest connected
    /// free area (the area generated targets come from).
    pub fn uniform(grid: &Grid, rng: ChaCha8Rng) -> Self {
        Self {
            list: Vec::new(),
            next: 0,
            area: grid.largest_component(),
            rng: Box::new(rng),
        }
    }

    /// This stream taking its tasks from `cells` first, in order, whoever finishes first taking
    /// the next; after the last the list starts again from its first cell. A draw gives the
    /// task only where no list cell fits.
    #[must_use]
    pub fn with_list(self, cells: Vec<Cell>) -> Self {
        Self {
            list: cells,
            next: 0,
            ..self
        }
    }

    /// This stream giving no task of its own: the tasks come from outside the simulation
    /// ([`crate::simulation::Simulation::give_task`]), and a robot that finishes one keeps its
    /// target until it is given the next.
    #[must_use]
    pub fn external(self) -> Self {
        Self {
            list: Vec::new(),
            next: 0,
            area: Vec::new(),
            ..self
        }
    }

    /// The next target for a robot standing on `at`: a cell passable on `grid` that is not
    /// `at` and not marked in `taken` (the other robots' targets). `None` when the stream has
    /// no such cell now (the robot keeps its target and asks again at the next step).
    pub(crate) fn next(&mut self, grid: &Grid, taken: &[bool], at: Cell) -> Option<Cell> {
        let fits = |c: Cell| c != at && grid.is_passable(c) && !taken[c as usize];
        for _ in 0..self.list.len() {
            let c = self.list[self.next];
            self.next = (self.next + 1) % self.list.len();
            if fits(c) {
                return Some(c);
            }
        }
        let cells = &self.area;
        if cells.is_empty() {
            return None;
        }
        for _ in 0..UNIFORM_TRIES {
            let c = cells[self.rng.random_range(0..cells.len())];
            if fits(c) {
                return Some(c);
            }
        }
        // Crowded: the first fitting cell from a drawn place on.
        let from = self.rng.random_range(0..cells.len());
        (0..cells.len())
            .map(|i| cells[(from + i) % cells.len()])
            .find(|&c| fits(c))
    }
}

/// The task list a MovingAI `.scen`'s `(start, goal)` rows give `robots` robots: the goals of
/// the rows after the robots' own, in order, then of the robots' own rows (their first
/// targets, which come free as the robots move on), as cells of `grid` (a goal off the map is
/// left out). The list [`TaskStream::with_list`] takes.
pub fn scen_task_list(grid: &Grid, pairs: &[(Position, Position)], robots: usize) -> Vec<Cell> {
    let n = robots.min(pairs.len());
    pairs[n..]
        .iter()
        .chain(&pairs[..n])
        .filter_map(|&(_, goal)| grid.cell_at(goal))
        .collect()
}

/// What the lifelong tasks of a run measure.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct TaskTally {
    /// The lengths of the tasks' first shortest paths, summed.
    pub distance_sum: u64,
    /// The tasks whose first shortest path was found (the terms of `distance_sum`).
    pub measured: u64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{rng, Stream};

    #[test]
    fn a_list_skips_taken_blocked_and_own_cells_and_wraps() {
        let mut grid = Grid::new(5, 1).unwrap();
        let uniform = TaskStream::uniform(&grid, rng(1, Stream::Tasks));
        grid.set_blocked(2, true);
        let mut s = uniform.with_list(vec![0, 1, 2, 3]);
        let mut taken = vec![false; 5];
        taken[1] = true;
        // 0 is the robot's own cell, 1 is taken, 2 blocked: 3.
        assert_eq!(s.next(&grid, &taken, 0), Some(3));
        // The list starts again: 0 fits a robot on 3.
        assert_eq!(s.next(&grid, &taken, 3), Some(0));
        // No list cell fits: the draw gives the only fitting cell of the area, 4.
        taken[0] = true;
        taken[3] = true;
        assert_eq!(s.next(&grid, &taken, 1), Some(4));
        taken[4] = true;
        assert_eq!(s.next(&grid, &taken, 1), None);
    }

    #[test]
    fn uniform_draws_fit_and_repeat_with_the_seed() {
        let grid = Grid::new(6, 6).unwrap();
        let draw = || {
            let mut s = TaskStream::uniform(&grid, rng(3, Stream::Tasks));
            let mut taken = vec![false; grid.len()];
            let mut got = Vec::new();
            for k in 0..30u32 {
                let c = s.next(&grid, &taken, k % 36).unwrap();
                assert!(!taken[c as usize] && c != k % 36);
                taken[c as usize] = true;
                got.push(c);
            }
            got
        };
        let a = draw();
        assert_eq!(a, draw());
        // Crowded (30 of 36 cells taken), the scan still finds the free ones.
        assert_eq!(a.len(), 30);
    }

    #[test]
    fn a_scen_lists_the_goals_after_the_robots_rows_first() {
        let grid = Grid::new(4, 1).unwrap();
        let p = |x| Position::new(x, 0);
        let rows = [(p(0), p(3)), (p(1), p(2)), (p(2), p(1)), (p(3), p(0))];
        assert_eq!(scen_task_list(&grid, &rows, 1), vec![2, 1, 0, 3]);
        assert_eq!(scen_task_list(&grid, &rows, 4), vec![3, 2, 1, 0]);
        // A goal off the map is left out; more robots than rows take every row.
        let off = [(p(0), p(9)), (p(1), p(2))];
        assert_eq!(scen_task_list(&grid, &off, 5), vec![2]);
    }

    #[test]
    fn uniform_finds_nothing_when_every_cell_is_taken() {
        let grid = Grid::new(2, 1).unwrap();
        let mut s = TaskStream::uniform(&grid, rng(1, Stream::Tasks));
        assert_eq!(s.next(&grid, &[false, true], 0), None);
    }
}
