//! Local repair: mending a trajectory that new obstacles block, around the blocked cells only.
//!
//! The paper replans a blocked robot from scratch (a full breadth-first search to its target,
//! [`crate::planning`]). On large maps most blocked cells lie far ahead on long paths, and a
//! full search per blocked path dominates the step. Local repair keeps the path and bridges
//! each blocked stretch: a breadth-first search from the last free cell before it, bounded to
//! `RepairBudget` cells, that ends on the first layer reaching a free cell of the old path
//! beyond the stretch (the latest such cell on that layer). The rest of the old path follows.
//! Where the bound is hit first, the caller falls back to a full search.
//!
//! A repaired path is as long as the old one plus the bridge's excess, so it can be longer
//! than a shortest path: `rhoplan-bench --bin repair_cost` measures the cost against full
//! replanning.

use serde::{Deserialize, Serialize};

use crate::map::{Cell, Grid};
use crate::stamps::Stamps;

/// How a robot whose path is blocked gets a new one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Replanning {
    /// A full search from the robot's cell to its target (the paper's).
    #[default]
    Full,
    /// Local repair around the blocked cells, a full search only where repair fails.
    Repair,
}

impl Replanning {
    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Full => "full",
            Self::Repair => "repair",
        }
    }
}

/// Largest number of cells one bridge search may reach before repair gives up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct RepairBudget(pub usize);

impl Default for RepairBudget {
    fn default() -> Self {
        Self(4096)
    }
}

/// The repair search with its reusable buffers (stamps instead of clearing).
#[derive(Debug, Clone, Default)]
pub(crate) struct LocalRepair {
    budget: RepairBudget,
    /// The cells the current bridge search reached, and each one's parent then.
    reached: Stamps,
    parent: Vec<Cell>,
    /// The free cells of the old path after the entry, and each one's latest index there.
    on_path: Stamps,
    index_on_path: Vec<u32>,
    layer: Vec<Cell>,
    next: Vec<Cell>,
}

impl LocalRepair {
    /// A repair search that reaches at most `budget` cells per bridge.
    pub fn new(budget: RepairBudget) -> Self {
        Self {
            budget,
            ..Self::default()
        }
    }

    /// Fit the buffers to a map of `cells` cells and start a new bridge search.
    fn start(&mut self, cells: usize) {
        if self.parent.len() != cells {
            self.parent = vec![0; cells];
            self.index_on_path = vec![0; cells];
        }
        self.reached.clear(cells);
        self.on_path.clear(cells);
    }

    /// The path `cells` (the robot's cell first) with every blocked stretch bridged, or `None`
    /// when a bridge is not found within the budget (or the first cell is blocked). A path
    /// with no blocked cell comes back unchanged. (The simulator repairs within a horizon,
    /// [`LocalRepair::repair_within`]; this whole-path form is the tests' reference.)
    #[cfg(test)]
    pub fn repair(&mut self, grid: &Grid, cells: &[Cell]) -> Option<Vec<Cell>> {
        self.repair_within(grid, cells, usize::MAX)
    }

    /// [`LocalRepair::repair`] of the blocked cells among the first `within` steps of the
    /// path only (cells at indices 1..=within); blocked cells further on stay as they are.
    pub fn repair_within(
        &mut self,
        grid: &Grid,
        cells: &[Cell],
        within: usize,
    ) -> Option<Vec<Cell>> {
        let mut path = cells.to_vec();
        if path.first().is_none_or(|&c| grid.is_blocked(c)) {
            return None;
        }
        // Each bridge ends past the stretch it mends, so this loop ends.
        let mut from = 1;
        while let Some(i) = path[from..].iter().position(|&c| grid.is_blocked(c)) {
            let blocked = from + i;
            if blocked > within {
                break;
            }
            let (bridge, rejoin) = self.bridge(grid, &path, blocked - 1)?;
            let tail = path.split_off(rejoin);
            path.truncate(blocked - 1);
            from = path.len() + bridge.len();
            path.extend(bridge);
            path.extend(tail);
        }
        Some(path)
    }

    /// A shortest bridge from `path[entry]` to a free cell of `path` after `entry + 1`:
    /// the bridge's cells from `path[entry]` on (rejoin cell excluded), and the index of the
    /// rejoin cell in `path`.
    fn bridge(&mut self, grid: &Grid, path: &[Cell], entry: usize) -> Option<(Vec<Cell>, usize)> {
        self.start(grid.len());
        for (j, &c) in path.iter().enumerate().skip(entry + 2) {
            if grid.is_passable(c) {
                self.on_path.mark(c);
                self.index_on_path[c as usize] = j as u32;
            }
        }
        let start = path[entry];
        self.layer.clear();
        self.layer.push(start);
        self.reached.mark(start);
        let mut count = 1;
        while !self.layer.is_empty() {
            // The latest rejoin on this layer.
            let best = self
                .layer
                .iter()
                .filter(|&&c| self.on_path.is_marked(c))
                .max_by_key(|&&c| self.index_on_path[c as usize])
                .copied();
            if let Some(end) = best {
                let mut bridge = Vec::new();
                let mut c = end;
                while c != start {
                    c = self.parent[c as usize];
                    bridge.push(c);
                }
                bridge.reverse();
                return Some((bridge, self.index_on_path[end as usize] as usize));
            }
            self.next.clear();
            for k in 0..self.layer.len() {
                let c = self.layer[k];
                for n in grid.passable_neighbours(c) {
                    if !self.reached.is_marked(n) {
                        self.reached.mark(n);
                        self.parent[n as usize] = c;
                        self.next.push(n);
                    }
                }
            }
            count += self.next.len();
            if count > self.budget.0 {
                return None;
            }
            std::mem::swap(&mut self.layer, &mut self.next);
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::{generate, DEFAULT_MAX_CELLS};
    use crate::planning::{PlannerKind, TrajectoryPlanner};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn is_walk(grid: &Grid, path: &[Cell]) -> bool {
        path.windows(2).all(|w| grid.manhattan(w[0], w[1]) == 1)
            && path.iter().all(|&c| grid.is_passable(c))
    }

    #[test]
    fn an_unblocked_path_comes_back_unchanged() {
        let grid = Grid::new(4, 1).unwrap();
        let mut r = LocalRepair::default();
        assert_eq!(r.repair(&grid, &[0, 1, 2, 3]), Some(vec![0, 1, 2, 3]));
        assert_eq!(r.repair(&grid, &[2]), Some(vec![2]));
    }

    #[test]
    fn repair_within_leaves_later_blocks() {
        // 5×2: the top row is the path; cells 1 and 3 are blocked.
        let mut grid = Grid::new(5, 2).unwrap();
        grid.set_blocked(1, true);
        grid.set_blocked(3, true);
        let mut r = LocalRepair::default();
        let near = r.repair_within(&grid, &[0, 1, 2, 3, 4], 1).unwrap();
        assert_eq!(near, vec![0, 5, 6, 7, 2, 3, 4]);
        let all = r.repair(&grid, &[0, 1, 2, 3, 4]).unwrap();
        assert!(all.iter().all(|&c| grid.is_passable(c)));
        assert_eq!((all[0], *all.last().unwrap()), (0, 4));
    }

    #[test]
    fn a_walled_corridor_cannot_be_repaired() {
        // 5×1: the middle cell blocked, nothing around it.
        let mut grid = Grid::new(5, 1).unwrap();
        grid.set_blocked(2, true);
        let mut r = LocalRepair::default();
        assert_eq!(r.repair(&grid, &[0, 1, 2, 3, 4]), None);
        // Nor can a path whose first cell is blocked.
        assert_eq!(r.repair(&grid, &[2, 3]), None);
    }

    #[test]
    fn a_blocked_target_cannot_be_rejoined() {
        let mut grid = Grid::new(3, 3).unwrap();
        grid.set_blocked(2, true);
        let mut r = LocalRepair::default();
        assert_eq!(r.repair(&grid, &[0, 1, 2]), None);
    }

    #[test]
    fn the_budget_bounds_the_search() {
        // A detour exists but needs more cells than the budget allows.
        let mut grid = Grid::new(9, 9).unwrap();
        for y in 0..8 {
            grid.set_blocked(grid.cell(4, y), true);
        }
        let old: Vec<Cell> = (0..9).map(|x| grid.cell(x, 0)).collect();
        assert_eq!(LocalRepair::new(RepairBudget(10)).repair(&grid, &old), None);
        let repaired = LocalRepair::default().repair(&grid, &old).unwrap();
        assert!(is_walk(&grid, &repaired));
        assert_eq!(repaired.len(), old.len() + 16);
    }

    #[test]
    fn repairs_random_blockages_into_valid_paths() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut grid = generate(40, 30, 20.0, DEFAULT_MAX_CELLS, &mut rng).unwrap();
        let mut planner = TrajectoryPlanner::new(PlannerKind::Bfs, grid.len());
        let mut repair = LocalRepair::default();
        let free: Vec<Cell> = (0..grid.len() as Cell)
            .filter(|&c| grid.is_passable(c))
            .collect();
        let (mut repaired, mut longer) = (0, 0u64);
        for _ in 0..300 {
            let (a, b) = (
                free[rng.random_range(0..free.len())],
                free[rng.random_range(0..free.len())],
            );
            let Some(old) = planner.plan(&grid, a, b) else {
                continue;
            };
            // Block up to three cells strictly inside the path.
            let mut blocked = Vec::new();
            if old.len() > 3 {
                for _ in 0..3 {
                    let c = old[rng.random_range(1..old.len() - 1)];
                    if !grid.is_blocked(c) {
                        grid.set_blocked(c, true);
                        blocked.push(c);
                    }
                }
            }
            let fresh = planner.plan(&grid, a, b);
            match repair.repair(&grid, &old) {
                Some(p) => {
                    assert!(
                        is_walk(&grid, &p),
                        "a repaired path is a walk on free cells"
                    );
                    assert_eq!((p[0], *p.last().unwrap()), (a, b));
                    let best = fresh.expect("a repair proves the target reachable");
                    assert!(p.len() >= best.len());
                    repaired += 1;
                    longer += (p.len() - best.len()) as u64;
                }
                None => {
                    // Only where a bridge was impossible within the budget; the default
                    // budget covers this whole map, so the target must be unreachable.
                    assert!(fresh.is_none(), "repair failed on a reachable target");
                }
            }
            for c in blocked {
                grid.set_blocked(c, false);
            }
        }
        assert!(
            repaired > 200,
            "most random blockages are repairable: {repaired}"
        );
        // Bridges are short: on average a few cells over the optimum.
        assert!(longer < 10 * repaired as u64);
    }
}
