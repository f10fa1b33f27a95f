//! Robot motion control: the last one-step safety check before the moves are executed (the
//! paper's "robot motion control module").
//!
//! Given every robot's cell now and the cell its path asks for next, a robot waits where the
//! move would meet another robot — two robots bound for one cell (the lower index, the higher
//! priority, goes), a robot bound for the cell of a robot that stays, or two robots swapping
//! cells — or where the next cell is an obstacle. A waiting robot can force the robot behind it
//! to wait; the check repeats until no conflict is left, so the executed motion never holds a
//! collision. Each held robot is one safety wait.
//!
//! That is the motion layer `hold` (the paper's, the default). The layer `pibt` ([`Motion`])
//! replaces it by priority inheritance with backtracking ([`pibt`]): instead of holding a
//! robot whose move would collide, the robots choose their next cells in priority order, and a
//! robot in the way is asked to move elsewhere. The layer `lacam` is `pibt` with an escape from
//! the loops PIBT alone can fall into: where the crowd stalls, a search over joint
//! configurations ([`lacam`]) plans the robots there to their targets. The layer `joint`
//! ([`joint`]) keeps a joint plan free of conflicts over a window ([`plan_window`]).

pub mod joint;
pub mod lacam;
pub mod pibt;
pub mod plan_window;
pub mod turn;
pub mod turn_window;

use serde::{Deserialize, Serialize};

use crate::map::{Cell, Grid};

/// The motion layer: what happens to a robot whose next move would collide.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Motion {
    /// The paper's safety check: the robot is held on its cell (a safety wait).
    #[default]
    Hold,
    /// Priority inheritance with backtracking (Okumura et al., AIJ 2022): robots in priority
    /// order take their preferred next cell, and a robot in the way inherits the priority and
    /// must move elsewhere, or the request backtracks ([`pibt`]).
    Pibt,
    /// PIBT, and where the crowd stalls (no robot newly on its target and no task finished for
    /// [`lacam::STALL_STEPS`] steps), LaCAM's search over joint configurations from the robots'
    /// cells on the current map, with PIBT as its successor generator ([`lacam`]); the plan it
    /// finds becomes the robots' paths.
    Lacam,
    /// One planner for crowds ([`joint`]): a joint plan free of conflicts over a window W (the
    /// whole plan on a static map), repaired by SIPP where the map changes, refined each step
    /// within a budget, LaCAM's search of the whole crowd where robots stall, and executed by
    /// PIBT.
    Joint,
}

impl Motion {
    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Hold => "hold",
            Self::Pibt => "pibt",
            Self::Lacam => "lacam",
            Self::Joint => "joint",
        }
    }

    /// Whether this is the paper's layer, `hold` (a config file that does not name the key).
    pub fn is_hold(&self) -> bool {
        *self == Self::Hold
    }

    /// Whether the layer moves robots by PIBT (`pibt`, `lacam` and `joint`).
    pub fn uses_pibt(self) -> bool {
        self != Self::Hold
    }
}

/// The following rule: whether a robot may move into a cell that another robot leaves at the
/// same step. The paper's model allows it (two robots in a row move together); simulators
/// that execute moves one robot at a time forbid some of it, and a plan made for them must
/// forbid the same (POGEMA's collision systems: `soft` = [`Following::Any`], `priority` =
/// [`Following::IndexOrder`], `block_both` = [`Following::Never`]). The layers `pibt` and
/// `lacam` honour it; the others need [`Following::Any`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Following {
    /// A robot may move into any cell its robot leaves at the same step (the paper's model).
    #[default]
    Any,
    /// Only into the cell of a robot of lower index: as if the robots moved one after another
    /// in index order, each into a cell free at its turn (POGEMA's `priority`). No rotation
    /// of robots in a cycle is possible then.
    IndexOrder,
    /// Never into a cell a robot stands on at the step's start (POGEMA's `block_both`).
    Never,
}

impl Following {
    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Any => "any",
            Self::IndexOrder => "index_order",
            Self::Never => "never",
        }
    }

    /// Whether this is the paper's rule, `any` (a config file that does not name the key).
    pub fn is_any(&self) -> bool {
        *self == Self::Any
    }

    /// Whether robot `follower` may move into the cell that robot `leader` (another robot)
    /// stands on at the step's start and leaves.
    #[inline]
    pub fn allows(self, leader: u32, follower: u32) -> bool {
        match self {
            Self::Any => true,
            Self::IndexOrder => leader < follower,
            Self::Never => false,
        }
    }
}

const NONE: u32 = u32::MAX;

/// The safety check with its per-cell scratch arrays.
#[derive(Debug, Clone)]
pub(crate) struct MotionControl {
    /// Robot standing on each cell now.
    here: Vec<u32>,
    /// Robot claiming each cell next.
    claim: Vec<u32>,
    touched: Vec<Cell>,
    /// Per robot: held at this check.
    held: Vec<bool>,
}

impl MotionControl {
    /// A safety check for a map of `cells` cells.
    pub fn new(cells: usize) -> Self {
        Self {
            here: vec![NONE; cells],
            claim: vec![NONE; cells],
            touched: Vec::new(),
            held: Vec::new(),
        }
    }

    /// Hold back the robots whose moves would collide: `next[k]` becomes `current[k]` for each
    /// of them. Returns the held robots in index order. `current` must be collision-free.
    pub fn check(&mut self, grid: &Grid, current: &[Cell], next: &mut [Cell]) -> Vec<u32> {
        let n = current.len();
        let mut held = std::mem::take(&mut self.held);
        held.clear();
        held.resize(n, false);
        for (k, (&c, nx)) in current.iter().zip(next.iter_mut()).enumerate() {
            self.here[c as usize] = k as u32;
            if grid.is_blocked(*nx) || !grid.is_unit_move(c, *nx) {
                *nx = c;
                held[k] = true;
            }
        }
        loop {
            let mut changed = false;
            // Claims in robot order: a staying robot's claim on its own cell beats any mover.
            for k in 0..n {
                if next[k] == current[k] {
                    self.claim_cell(next[k], k as u32);
                }
            }
            for k in 0..n {
                if next[k] == current[k] {
                    continue;
                }
                let cell = next[k];
                let owner = self.claim[cell as usize];
                let swap = {
                    let other = self.here[cell as usize];
                    other != NONE && next[other as usize] == current[k]
                };
                if owner != NONE || swap {
                    next[k] = current[k];
                    held[k] = true;
                    changed = true;
                } else {
                    self.claim_cell(cell, k as u32);
                }
            }
            for &c in &self.touched {
                self.claim[c as usize] = NONE;
            }
            self.touched.clear();
            if !changed {
                break;
            }
        }
        for &c in current {
            self.here[c as usize] = NONE;
        }
        let out = (0..n as u32).filter(|&k| held[k as usize]).collect();
        self.held = held;
        out
    }

    fn claim_cell(&mut self, cell: Cell, robot: u32) {
        if self.claim[cell as usize] == NONE {
            self.claim[cell as usize] = robot;
            self.touched.push(cell);
        }
    }
}

/// Count the collisions in one executed step, from the cells before and after it alone:
/// vertex (two robots on one cell after) and swap (two robots exchanging cells).
pub fn executed_collisions(before: &[Cell], after: &[Cell]) -> usize {
    let mut pairs: Vec<(Cell, usize)> = after.iter().copied().zip(0..).collect();
    pairs.sort_unstable();
    let vertex = pairs.windows(2).filter(|w| w[0].0 == w[1].0).count();
    let mut moves: Vec<(Cell, Cell)> = before
        .iter()
        .zip(after)
        .filter(|(b, a)| b != a)
        .map(|(&b, &a)| (b, a))
        .collect();
    moves.sort_unstable();
    let swap = moves
        .iter()
        .filter(|&&(b, a)| b < a && moves.binary_search(&(a, b)).is_ok())
        .count();
    vertex + swap
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_robots_bound_for_one_cell_lower_index_goes() {
        let grid = Grid::new(3, 1).unwrap();
        let mut mc = MotionControl::new(grid.len());
        let mut next = vec![1, 1];
        let held = mc.check(&grid, &[0, 2], &mut next);
        assert_eq!(held, vec![1]);
        assert_eq!(next, vec![1, 2]);
    }

    #[test]
    fn swaps_are_held() {
        let grid = Grid::new(2, 1).unwrap();
        let mut mc = MotionControl::new(grid.len());
        let mut next = vec![1, 0];
        let held = mc.check(&grid, &[0, 1], &mut next);
        assert_eq!(next, vec![0, 1]);
        assert!(!held.is_empty());
    }

    #[test]
    fn a_wait_propagates_down_a_queue() {
        // 0 → 1 → 2 → 3 → (3 stays): a train where the head is blocked by a staying robot.
        let grid = Grid::new(5, 1).unwrap();
        let mut mc = MotionControl::new(grid.len());
        let current = [0, 1, 2, 4];
        // Robot 3 stays on 4; robot 2 wants 3, robot 1 wants 2, robot 0 wants 1; and a fourth
        // claim: robot 3's neighbour... robot 2 → 3 is free, so the train moves.
        let mut next = vec![1, 2, 3, 4];
        assert!(mc.check(&grid, &current, &mut next).is_empty());
        // Now robot 2 wants 4 (held by staying robot 3): 2 waits, so 1 and 0 wait too.
        let mut next = vec![1, 2, 4, 4];
        let held = mc.check(&grid, &current, &mut next);
        assert_eq!(held, vec![0, 1, 2]);
        assert_eq!(next, current.to_vec());
        assert_eq!(executed_collisions(&current, &next), 0);
    }

    #[test]
    fn obstacles_and_long_moves_are_held() {
        let mut grid = Grid::new(3, 1).unwrap();
        grid.set_blocked(1, true);
        let mut mc = MotionControl::new(grid.len());
        let mut next = vec![1];
        assert_eq!(mc.check(&grid, &[0], &mut next), vec![0]);
        let mut next = vec![2];
        assert_eq!(mc.check(&grid, &[0], &mut next), vec![0]);
    }

    #[test]
    fn counts_executed_collisions_from_positions_alone() {
        assert_eq!(executed_collisions(&[0, 2], &[1, 1]), 1);
        assert_eq!(executed_collisions(&[0, 1], &[1, 0]), 1);
        assert_eq!(executed_collisions(&[0, 1, 5], &[1, 2, 6]), 0);
    }
}
