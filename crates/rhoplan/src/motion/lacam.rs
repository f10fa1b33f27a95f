//! The escape of the motion layer `lacam`: where the crowd stalls, LaCAM's search over joint
//! configurations (`mapf/lacam.rs`: Okumura, "LaCAM: search-based algorithm for quick
//! multi-agent pathfinding", AAAI 2023) of the robots near those off their targets.
//!
//! The search is complete on a static map given its budget; here a search covers an area of
//! the map around the robots that stalled, within a work budget, and its plan (an escape, not
//! an optimum) becomes the searched robots' paths.
//!
//! The stall watch (`Escape`) decides when to search (the crowd has stalled) and whom: the
//! robots near those off their targets, in the areas of [`AREAS`], the others standing still
//! as obstacles.
//!
use crate::map::{Cell, Grid};
use crate::mapf::distances::DistanceTable;
use crate::mapf::lacam::reachable;
pub(crate) use crate::mapf::lacam::{Lacam, Problem, Search};

/// Steps with no robot newly on its target (above the most so far) and no task finished after
/// which the crowd counts as stalled and the layer `lacam` searches.
pub const STALL_STEPS: u32 = 32;

/// The areas searched, one after another: the robots within `radius` cells (on the map) of a
/// robot off its target that can reach it are searched, and they move within `radius` plus
/// `extra` percent of it; the others stand still, as obstacles. `u32::MAX`: the whole map. Of
/// the plans, the one that brings the most robots home is taken, then the shortest (one
/// search's plan is far from optimal, and which area gives the shortest varies); a plan that
/// brings every such robot home ends the tries.
pub const AREAS: [(u32, u32); 7] = [
    (8, 0),
    (8, 50),
    (16, 0),
    (16, 50),
    (32, 0),
    (32, 50),
    (u32::MAX, 0),
];

/// The work one search may do: low-level nodes × robots searched (each node's successor costs
/// a pass over the robots); at least [`MIN_NODES`] nodes.
pub const WORK: usize = 4_000_000;

/// The fewest low-level nodes a search may try.
pub const MIN_NODES: usize = 1_000;

/// An escape plan: the robots it moves and their configurations, step by step.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Plan {
    /// The robots searched, in index order; the others stand still on their cells.
    pub robots: Vec<u32>,
    /// `configs[s][i]`: robot `robots[i]`'s cell `s` steps from now (`configs[0]`: now).
    pub configs: Vec<Vec<Cell>>,
}

/// When the layer `lacam` searches: the stall watch, and the search with its counts.
#[derive(Debug, Clone)]
pub(crate) struct Escape {
    search: Lacam,
    /// The most robots on their targets at once so far, and the tasks finished so far.
    best: usize,
    tasks: u64,
    /// The step of the last progress, or the end of the last search's plan.
    since: u32,
    /// The steps without progress before the next search: doubled after a search that found
    /// no plan, back to [`STALL_STEPS`] at progress.
    wait: u32,
    /// Searches run.
    pub searches: u64,
    /// Searches that found a plan.
    pub plans: u64,
}

impl Default for Escape {
    fn default() -> Self {
        Self {
            search: Lacam::default(),
            best: 0,
            tasks: 0,
            since: 0,
            wait: STALL_STEPS,
            searches: 0,
            plans: 0,
        }
    }
}

impl Escape {
    /// Whether to search at step `t`, with `on_target` robots on their targets and `tasks`
    /// tasks finished so far, of `n` robots.
    pub fn stalled(&mut self, t: u32, on_target: usize, n: usize, tasks: u64) -> bool {
        if on_target > self.best || tasks > self.tasks {
            self.best = self.best.max(on_target);
            self.tasks = tasks;
            self.since = self.since.max(t);
            self.wait = STALL_STEPS;
            return false;
        }
        on_target < n && t >= self.since.saturating_add(self.wait)
    }

    /// Obey the following rule `rule` in every plan from now on (robots in index order).
    pub fn set_following(&mut self, rule: crate::motion::Following) {
        self.search.set_following(rule);
    }

    /// Search at step `t` on `grid` (the current map) from the robots' cells `positions` to
    /// their `targets`: among the robots within each of the [`AREAS`] of the robots off their
    /// targets that can reach them (the others stand still, as obstacles), until a plan brings
    /// all of those home; an area that gives the same problem as the one before is not
    /// searched again. `moving` marks the robots whose paths still move: they
    /// are always searched (standing still is not their plan).
    pub fn search(
        &mut self,
        t: u32,
        grid: &Grid,
        positions: &[Cell],
        targets: &[Cell],
        moving: &[bool],
    ) -> Option<Plan> {
        let n = positions.len();
        // The robots off their targets that can reach them on the map (robots aside): with
        // none, no plan can bring anyone home, and no search runs.
        let can = reachable(grid, positions, targets);
        let off: Vec<usize> = (0..n)
            .filter(|&k| positions[k] != targets[k] && can[k])
            .collect();
        if off.is_empty() {
            self.since = t;
            self.wait = self.wait.saturating_mul(2);
            return None;
        }
        self.searches += 1;
        // Every cell's distance from the nearest of those robots (`u32::MAX`: unreachable):
        // each area is a threshold of it.
        let mut reach = vec![u32::MAX; grid.len()];
        let mut queue = Vec::new();
        for &k in &off {
            reach[positions[k] as usize] = 0;
            queue.push(positions[k]);
        }
        let mut head = 0;
        while head < queue.len() {
            let c = queue[head];
            head += 1;
            let d = reach[c as usize] + 1;
            for v in grid.passable_neighbours(c) {
                if reach[v as usize] == u32::MAX {
                    reach[v as usize] = d;
                    queue.push(v);
                }
            }
        }
        let mut best: Option<((std::cmp::Reverse<usize>, usize), Plan)> = None;
        let mut previous: Option<(Vec<u32>, u32)> = None;
        for (radius, extra) in AREAS {
            // The robots within `radius` are searched, and they move within `margin`.
            let margin = radius.saturating_add((u64::from(radius) * u64::from(extra) / 100) as u32);
            let robots: Vec<u32> = (0..n as u32)
                .filter(|&k| moving[k as usize] || reach[positions[k as usize] as usize] <= radius)
                .collect();
            // The same robots within the same cells as the area before: the same search.
            if let Some((before, before_margin)) = &previous {
                let same_cells = !reach
                    .iter()
                    .any(|&d| d != u32::MAX && d > *before_margin && d <= margin);
                if *before == robots && same_cells {
                    continue;
                }
            }
            previous = Some((robots.clone(), margin));
            let mut local = grid.clone();
            for (c, &d) in reach.iter().enumerate() {
                if d == u32::MAX || d > margin {
                    local.set_blocked(c as Cell, true);
                }
            }
            for (k, &at) in positions.iter().enumerate() {
                let searched = robots.binary_search(&(k as u32)).is_ok();
                local.set_blocked(at, !searched);
            }
            let start: Vec<Cell> = robots.iter().map(|&k| positions[k as usize]).collect();
            let goals: Vec<Cell> = robots.iter().map(|&k| targets[k as usize]).collect();
            let can = reachable(&local, &start, &goals);
            let problem = Problem {
                grid: &local,
                targets: &goals,
                reachable: &can,
            };
            // The searched robots' fields on this area's map, made as far as they are read.
            let mut fields = DistanceTable::default();
            let budget = (WORK / robots.len().max(1)).max(MIN_NODES);
            let found = self.search.solve(&problem, &mut fields, &start, budget);
            if let Search::Found(configs) = found {
                let last = &configs[configs.len() - 1];
                // Reaching a target counts, not being unable to (walled in by the others).
                let arrivals = robots
                    .iter()
                    .zip(last)
                    .filter(|&(&k, &c)| {
                        let k = k as usize;
                        positions[k] != targets[k] && c == targets[k]
                    })
                    .count();
                // More robots home first, then fewer steps.
                let score = (std::cmp::Reverse(arrivals), configs.len());
                if arrivals > 0 && best.as_ref().is_none_or(|(s, _)| score < *s) {
                    best = Some((score, Plan { robots, configs }));
                }
                if arrivals == off.len() {
                    break; // everyone who can is home: no larger area is tried
                }
            }
        }
        match best {
            Some((_, plan)) => {
                self.plans += 1;
                self.since = t + plan.configs.len() as u32 - 1;
                Some(plan)
            }
            None => {
                self.since = t;
                self.wait = self.wait.saturating_mul(2);
                None
            }
        }
    }

    /// The bytes the last search held at its end (configurations, nodes, constraints).
    pub fn bytes(&self) -> usize {
        self.search.bytes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_of(rows: &[&str]) -> Grid {
        let mut g = Grid::new(rows[0].len() as u64, rows.len() as u64).unwrap();
        for (y, row) in rows.iter().enumerate() {
            for (x, ch) in row.chars().enumerate() {
                g.set_blocked(g.cell(x as u32, y as u32), ch == '#');
            }
        }
        g
    }

    #[test]
    fn no_search_where_no_robot_off_its_target_can_reach_it() {
        // Robot 0's target is walled off; robot 1 stands on its own.
        let g = grid_of(&["..#.", "..#."]);
        let mut esc = Escape::default();
        assert!(
            !esc.stalled(8, 1, 2, 0),
            "one robot newly on its target: progress"
        );
        assert!(!esc.stalled(39, 1, 2, 0));
        assert!(esc.stalled(40, 1, 2, 0), "32 steps without progress");
        let none = esc.search(40, &g, &[0, 4], &[3, 4], &[false, false]);
        assert_eq!((none, esc.searches, esc.plans), (None, 0, 0));
        // Not again before twice the wait, then a reachable target is searched and planned.
        assert!(!esc.stalled(40 + STALL_STEPS, 1, 2, 0));
        assert!(esc.stalled(40 + 2 * STALL_STEPS, 1, 2, 0));
        let plan = esc
            .search(104, &g, &[0, 4], &[1, 4], &[false, false])
            .expect("a plan");
        assert_eq!((esc.searches, esc.plans), (1, 1));
        assert_eq!(plan.robots, vec![0, 1]);
        assert_eq!(plan.configs.first(), Some(&vec![0, 4]));
        assert_eq!(plan.configs.last(), Some(&vec![1, 4]));
        // No new search while the plan runs: the watch counts from its end.
        assert_eq!(esc.since, 104 + plan.configs.len() as u32 - 1);
    }
}
