//! Trajectory planning for robots that turn ([`crate::turning`]): A* over states (cell,
//! heading), each action one step — forward, a 90° turn either way, or a wait (never useful
//! alone), with the Manhattan distance plus the fewest turns the goal's direction needs as its
//! (consistent) heuristic. The path it returns is the robot's cells step by step, a turn a step
//! on the same cell, so that the collision search reads it as any other path; and the
//! distance of every state to a goal cell, the table with headings that a motion layer
//! orders its moves by.
//!
//! Among states of equal f the one reached last is expanded first, and successors come in
//! the fixed action order forward, clockwise, counter-clockwise, so results are
//! deterministic.

use std::collections::VecDeque;

use crate::map::{Cell, Grid};
use crate::turning::{Heading, TurnAction, TurnState};

/// States are numbered `cell × 4 + heading`.
fn state_index(s: TurnState) -> usize {
    s.cell as usize * 4 + s.heading.index()
}

fn state_of(i: usize) -> TurnState {
    TurnState {
        cell: (i / 4) as Cell,
        heading: Heading::ALL[i % 4],
    }
}

/// Not reached.
const UNREACHED: u32 = u32::MAX;

/// A shortest-time planner over (cell, heading) with reusable buffers.
#[derive(Debug, Clone, Default)]
pub struct TurnPlanner {
    /// Per state: the state it was reached from (`UNREACHED`: not reached this search).
    parent: Vec<u32>,
    /// Per state reached: the steps to it.
    g: Vec<u32>,
    /// The states reached this search, to reset `parent` after it.
    touched: Vec<u32>,
    /// The open list: one stack of (state, g) per f − f(start).
    buckets: Vec<Vec<(u32, u32)>>,
}

/// The fewest steps from `s` to `to` on a map without obstacles: the Manhattan distance and
/// the turns needed to face each direction the goal lies in (0 ahead, 1 to a side or for a
/// second direction, 2 behind or for two directions not faced).
fn lower_bound(grid: &Grid, s: TurnState, to: Cell) -> u32 {
    let (a, b) = (grid.position(s.cell), grid.position(to));
    let (dx, dy) = (
        i64::from(b.x) - i64::from(a.x),
        i64::from(b.y) - i64::from(a.y),
    );
    let wanted = [
        (dx > 0).then_some(Heading::East),
        (dx < 0).then_some(Heading::West),
        (dy > 0).then_some(Heading::South),
        (dy < 0).then_some(Heading::North),
    ];
    let count = wanted.iter().flatten().count() as u32;
    let faced = wanted.contains(&Some(s.heading));
    let turns = match (count, faced) {
        (0, _) | (1, true) => 0,
        (2, true) => 1,
        (2, false) => 2,
        // One direction, not faced: to a side, or behind.
        _ if wanted.contains(&Some(s.heading.clockwise().clockwise())) => 2,
        _ => 1,
    };
    (dx.unsigned_abs() + dy.unsigned_abs()) as u32 + turns
}

impl TurnPlanner {
    /// A planner (its buffers grow to the map at the first search).
    pub fn new() -> Self {
        Self::default()
    }

    /// A quickest path of a robot on `from` facing `heading` to the cell `to` over passable
    /// cells (any heading on arrival): its cell at each step, both ends included, a turn a
    /// repeated cell (`[from]` when `from == to`); `None` when `to` cannot be reached.
    ///
    /// # Example
    /// ```
    /// use rhoplan::map::Grid;
    /// use rhoplan::planning::turning::TurnPlanner;
    /// use rhoplan::turning::Heading;
    /// let grid = Grid::new(2, 2).unwrap();
    /// // Facing east on (0, 0), to (0, 1) below: a turn, then a step south.
    /// let path = TurnPlanner::new().plan(&grid, 0, Heading::East, 2);
    /// assert_eq!(path, Some(vec![0, 0, 2]));
    /// ```
    pub fn plan(
        &mut self,
        grid: &Grid,
        from: Cell,
        heading: Heading,
        to: Cell,
    ) -> Option<Vec<Cell>> {
        if grid.is_blocked(from) || grid.is_blocked(to) {
            return None;
        }
        if from == to {
            return Some(vec![from]);
        }
        let states = grid.len() * 4;
        if self.parent.len() != states {
            self.parent = vec![UNREACHED; states];
            self.g = vec![0; states];
            self.touched.clear();
        }
        let first = TurnState {
            cell: from,
            heading,
        };
        let start = state_index(first);
        let f0 = lower_bound(grid, first, to);
        for bucket in &mut self.buckets {
            bucket.clear();
        }
        self.parent[start] = start as u32;
        self.g[start] = 0;
        self.touched.push(start as u32);
        push(&mut self.buckets, 0, start as u32, 0);
        let mut found = None;
        let mut f = 0;
        'search: while f < self.buckets.len() {
            let Some((i, gi)) = self.buckets[f].pop() else {
                f += 1;
                continue;
            };
            if gi != self.g[i as usize] {
                continue;
            }
            let s = state_of(i as usize);
            if s.cell == to {
                found = Some(i as usize);
                break 'search;
            }
            for action in [
                TurnAction::Forward,
                TurnAction::Clockwise,
                TurnAction::CounterClockwise,
            ] {
                let Some(n) = s.after(action, grid) else {
                    continue;
                };
                let j = state_index(n);
                let gj = gi + 1;
                if self.parent[j] != UNREACHED && self.g[j] <= gj {
                    continue;
                }
                if self.parent[j] == UNREACHED {
                    self.touched.push(j as u32);
                }
                self.parent[j] = i;
                self.g[j] = gj;
                let fj = (gj + lower_bound(grid, n, to) - f0) as usize;
                push(&mut self.buckets, fj, j as u32, gj);
                // A consistent heuristic: f never drops below the bucket being expanded.
                f = f.min(fj);
            }
        }
        let path = found.map(|mut j| {
            let mut cells = vec![state_of(j).cell];
            while j != start {
                j = self.parent[j] as usize;
                cells.push(state_of(j).cell);
            }
            cells.reverse();
            cells
        });
        for &i in &self.touched {
            self.parent[i as usize] = UNREACHED;
        }
        self.touched.clear();
        path
    }
}

/// Push (state, g) on the stack of f − f(start) = `f`.
fn push(buckets: &mut Vec<Vec<(u32, u32)>>, f: usize, state: u32, g: u32) {
    if buckets.len() <= f {
        buckets.resize_with(f + 1, Vec::new);
    }
    buckets[f].push((state, g));
}

/// The distance with headings to `goal`: for every state (cell, heading), numbered
/// `cell × 4 + heading`, the fewest steps to stand on `goal` (any heading), `u32::MAX` where
/// it cannot be reached. A reverse breadth-first search from the four goal states.
pub fn distances_to(grid: &Grid, goal: Cell) -> Vec<u32> {
    let mut dist = vec![UNREACHED; grid.len() * 4];
    if grid.is_blocked(goal) {
        return dist;
    }
    let mut queue = VecDeque::new();
    for h in Heading::ALL {
        let i = state_index(TurnState {
            cell: goal,
            heading: h,
        });
        dist[i] = 0;
        queue.push_back(i);
    }
    while let Some(i) = queue.pop_front() {
        let s = state_of(i);
        let d = dist[i] + 1;
        // The states one action before s: the same cell, turned either way; and the cell
        // behind it with the same heading, which drives forward onto s.
        let mut before = [None; 3];
        before[0] = Some(TurnState {
            heading: s.heading.clockwise(),
            ..s
        });
        before[1] = Some(TurnState {
            heading: s.heading.counter_clockwise(),
            ..s
        });
        before[2] = s
            .heading
            .clockwise()
            .clockwise()
            .ahead(grid, s.cell)
            .filter(|&c| grid.is_passable(c))
            .map(|cell| TurnState { cell, ..s });
        for p in before.into_iter().flatten() {
            let j = state_index(p);
            if dist[j] == UNREACHED {
                dist[j] = d;
                queue.push_back(j);
            }
        }
    }
    dist
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The steps a path of cells takes from `heading`, checked move by move: each change of
    /// cell must be to a neighbour, and the robot must have turned to face it on repeated
    /// cells before (at most one 90° turn per repeat).
    fn follow(grid: &Grid, path: &[Cell], mut heading: Heading) -> Heading {
        let mut i = 0;
        while i + 1 < path.len() {
            let (a, b) = (path[i], path[i + 1]);
            if a == b {
                // A turn: towards the next other cell.
                let next = path[i + 1..].iter().find(|&&c| c != a).copied().unwrap();
                let cw = heading.clockwise();
                heading = if cw.ahead(grid, a) == Some(next)
                    || cw.clockwise().ahead(grid, a) == Some(next)
                {
                    cw
                } else {
                    heading.counter_clockwise()
                };
            } else {
                assert_eq!(heading.ahead(grid, a), Some(b), "step {i} of {path:?}");
            }
            i += 1;
        }
        heading
    }

    #[test]
    fn a_robot_turns_twice_before_it_drives_back() {
        let g = Grid::new(3, 1).unwrap();
        let path = TurnPlanner::new().plan(&g, 1, Heading::East, 0).unwrap();
        assert_eq!(path, vec![1, 1, 1, 0]);
        assert_eq!(follow(&g, &path, Heading::East), Heading::West);
    }

    #[test]
    fn a_straight_route_beats_a_shorter_one_with_turns() {
        // 4 × 3, from (0, 0) east to (3, 1): a turn either way costs as much as two moves;
        // the quickest takes one turn: 3 east, turn, 1 south = 5 steps.
        let g = Grid::new(4, 3).unwrap();
        let path = TurnPlanner::new()
            .plan(&g, 0, Heading::East, g.cell(3, 1))
            .unwrap();
        assert_eq!(path.len() - 1, 5);
        follow(&g, &path, Heading::East);
    }

    #[test]
    fn plans_and_distances_agree_and_paths_obey_the_headings() {
        let mut g = Grid::new(9, 7).unwrap();
        for c in [10, 11, 12, 21, 30, 31, 40, 47, 48, 49, 50] {
            g.set_blocked(c, true);
        }
        let mut planner = TurnPlanner::new();
        for goal in [0, 22, 62, 44] {
            let dist = distances_to(&g, goal);
            for from in 0..g.len() as Cell {
                for h in Heading::ALL {
                    let d = dist[from as usize * 4 + h.index()];
                    match planner.plan(&g, from, h, goal) {
                        Some(p) => {
                            assert_eq!((p.len() - 1) as u32, d, "{from} {h:?} → {goal}");
                            assert_eq!(*p.last().unwrap(), goal);
                            follow(&g, &p, h);
                            assert!(p.iter().all(|&c| g.is_passable(c)));
                        }
                        None => assert_eq!(d, UNREACHED, "{from} {h:?} → {goal}"),
                    }
                }
            }
        }
    }

    #[test]
    fn the_heuristic_is_exact_on_an_open_map_and_never_too_high_elsewhere() {
        let open = Grid::new(6, 5).unwrap();
        let mut walled = open.clone();
        for c in [7, 8, 9, 20, 21, 15] {
            walled.set_blocked(c, true);
        }
        for (g, exact) in [(&open, true), (&walled, false)] {
            for goal in [0, 14, 29] {
                if g.is_blocked(goal) {
                    continue;
                }
                let dist = distances_to(g, goal);
                for (i, &d) in dist.iter().enumerate() {
                    let s = state_of(i);
                    if g.is_blocked(s.cell) {
                        continue;
                    }
                    let h = lower_bound(g, s, goal);
                    assert!(h <= d, "{s:?} → {goal}: h {h} > {d}");
                    if exact {
                        assert_eq!(h, d, "{s:?} → {goal}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_dead_end_needs_a_u_turn() {
        // A corridor closed at x = 0: in facing west on (1, 0), out to (3, 0).
        let g = Grid::new(4, 1).unwrap();
        let path = TurnPlanner::new().plan(&g, 0, Heading::West, 3).unwrap();
        assert_eq!(path, vec![0, 0, 0, 1, 2, 3]);
        assert_eq!(
            TurnPlanner::new().plan(&g, 0, Heading::West, 0),
            Some(vec![0])
        );
    }
}
