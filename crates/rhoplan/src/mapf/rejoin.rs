//! Repair by rejoining: a robot's path planned again only over the plan's window, back onto
//! its own old path just past the window's end, the old tail kept after it — the paper's
//! "minimal change to the path" in space-time.
//!
//! On a map that changes, a robot's distance field is out of date at nearly every step, and
//! bringing it up to date costs about as much as a breadth-first search of the whole map
//! ([`crate::mapf::distances`]). A robot whose path a new obstacle blocks inside the window,
//! or that meets another where the window's end has come, needs no new way to its target: only
//! a new stretch to where its path leaves the window. So the repair searches a small ball of
//! the current map: a breadth-first field from the rejoin cell (the old path's cell just past
//! the window, or the target where the path ends inside it), as deep as the old path took to
//! get there plus [`SLACK`], and SIPP towards that cell around the others' reservations, that
//! field its heuristic. The robot then waits on the rejoin cell until its old path was due
//! there (free, since SIPP's goal is a cell it may stay on to the window's end) and goes on
//! along the old tail. Past the window nothing is reserved, so the tail may meet others or
//! cross a cell that became an obstacle: like any conflict past the window, that is repaired
//! when the window reaches it.

use crate::map::{Cell, Grid};
use crate::mapf::planner::Planner;
use crate::mapf::sipp::{sipp_in, Query, View};
use crate::path::Path;

/// Steps beyond the old path's time to the rejoin cell that the ball of a repair reaches:
/// room for a detour around a new obstacle or a robot in the way. Where that ball holds no
/// way, a second search has [`WIDE_SLACK`].
pub const SLACK: u32 = 4;

/// The slack of a repair's second ball.
pub const WIDE_SLACK: u32 = 32;

/// Steps before a conflict where the window's end has just come up to which its repair keeps
/// the old path ([`Planner::rejoin_from`]).
pub const BACK: u32 = 4;

/// Steps further along the old path of a second rejoin cell, where the first is walled in
/// or taken for good.
pub const FURTHER: u32 = 4;

/// SIPP states a repair may expand per cell of its ball.
const STATES_PER_CELL: usize = 16;

/// Whether repairs over a window of `window` steps rejoin old paths on `grid`: where its
/// free cells are at least 8 (W + [`SLACK`])², so that a repair's ball is small beside the
/// map (an exact field costs a search of the whole map).
pub fn pays(grid: &Grid, window: u32) -> bool {
    let free = (grid.len() - grid.obstacle_count()) as u64;
    let d = u64::from(window) + u64::from(SLACK);
    8 * d * d <= free
}

/// A breadth-first field from one cell over a ball of the map, kept in the ball's bounding
/// box (a few hundred cells that stay in the cache; scratch kept between repairs, so that a
/// repair allocates nothing once its largest box is known).
#[derive(Debug, Clone, Default)]
pub(crate) struct LocalField {
    /// Per cell of the box, row by row: its distance, valid where `seen` holds `search`.
    dist: Vec<u16>,
    seen: Vec<u32>,
    /// The current search (`seen` entries of earlier ones are stale).
    search: u32,
    /// The box: its first column and row, its width and height, and the map's width.
    x0: u32,
    y0: u32,
    bw: u32,
    bh: u32,
    width: u32,
    /// The breadth-first queue: columns and rows.
    queue: Vec<(u32, u32)>,
    /// Cells the last search reached.
    pub cells: usize,
}

impl LocalField {
    /// The distances to `to` on `grid` over the passable cells of the ball between `from`
    /// and `to`: the cells whose Manhattan distances to both add up to at most `depth` (no
    /// way of at most `depth` steps leaves it).
    fn search(&mut self, grid: &Grid, from: Cell, to: Cell, depth: u32) {
        let (a, b) = (grid.position(from), grid.position(to));
        // A cell's Manhattan distances to both ends, added; outside the ends' box by more
        // than half the slack, it is over `depth`.
        let span =
            |x: u32, y: u32| x.abs_diff(a.x) + y.abs_diff(a.y) + x.abs_diff(b.x) + y.abs_diff(b.y);
        let e = depth.saturating_sub(grid.manhattan(from, to)) / 2;
        let (w, h) = (grid.width(), grid.height());
        self.x0 = a.x.min(b.x).saturating_sub(e);
        self.y0 = a.y.min(b.y).saturating_sub(e);
        self.bw = (a.x.max(b.x) + e).min(w - 1) - self.x0 + 1;
        self.bh = (a.y.max(b.y) + e).min(h - 1) - self.y0 + 1;
        self.width = w;
        let size = (self.bw * self.bh) as usize;
        if self.seen.len() < size {
            self.seen.resize(size, 0);
            self.dist.resize(size, 0);
        }
        self.search = self.search.wrapping_add(1);
        if self.search == 0 {
            self.seen.fill(0);
            self.search = 1;
        }
        let (x0, y0, bw, bh, now) = (self.x0, self.y0, self.bw, self.bh, self.search);
        let slot = |x: u32, y: u32| ((y - y0) * bw + (x - x0)) as usize;
        self.queue.clear();
        self.queue.push((b.x, b.y));
        self.seen[slot(b.x, b.y)] = now;
        self.dist[slot(b.x, b.y)] = 0;
        let mut i = 0;
        while i < self.queue.len() {
            let (x, y) = self.queue[i];
            i += 1;
            let d = self.dist[slot(x, y)];
            // N, E, S, W within the box (a step off it is a step off the ball).
            let steps = [
                (y > y0, x, y.wrapping_sub(1)),
                (x + 1 < x0 + bw, x + 1, y),
                (y + 1 < y0 + bh, x, y + 1),
                (x > x0, x.wrapping_sub(1), y),
            ];
            for (inside, nx, ny) in steps {
                if !inside {
                    continue;
                }
                let s = slot(nx, ny);
                if self.seen[s] != now && span(nx, ny) <= depth && grid.is_passable(ny * w + nx) {
                    self.seen[s] = now;
                    self.dist[s] = d + 1;
                    self.queue.push((nx, ny));
                }
            }
        }
        self.cells = self.queue.len();
    }

    /// The distance of `c` (`u32::MAX`: outside the ball).
    #[inline]
    fn get(&self, c: Cell) -> u32 {
        let (x, y) = (c % self.width, c / self.width);
        if x < self.x0 || y < self.y0 || x >= self.x0 + self.bw || y >= self.y0 + self.bh {
            return u32::MAX;
        }
        let s = ((y - self.y0) * self.bw + (x - self.x0)) as usize;
        if self.seen[s] == self.search {
            u32::from(self.dist[s])
        } else {
            u32::MAX
        }
    }
}

impl Planner {
    /// Plan robot `k` again from its cell at the start by rejoining `old`, its path before
    /// (bound for its target): SIPP within the window over a ball of the map
    /// ([`LocalField`]) to the old path's cell just past the window's end (or its target
    /// where it ends inside the window), the old tail after it. On success the new path is
    /// in the table; where the ball, and a wider one, hold no way there (a wall off the old
    /// path's side, a crowd), or the window is the whole plan, nothing changes and the
    /// caller plans the robot as a whole.
    pub fn rejoin(&mut self, grid: &Grid, k: usize, old: &Path, local: &mut LocalField) -> bool {
        self.rejoin_from(grid, k, old, self.start, local)
    }

    /// [`Planner::rejoin`] keeping the old path up to time `kept` (its stretch from the
    /// start, which the others were planned around, on the robot's cell now): only the rest
    /// of the window is searched. For a robot whose path meets another only where the
    /// window's end has just come.
    pub fn rejoin_from(
        &mut self,
        grid: &Grid,
        k: usize,
        old: &Path,
        kept: u32,
        local: &mut LocalField,
    ) -> bool {
        let (start, target) = (self.start, self.targets[k]);
        if self.until == u32::MAX || old.last() != target {
            return false;
        }
        let t0 = kept.clamp(start, self.until);
        let from = if t0 == start {
            self.from[k]
        } else {
            old.at(t0)
        };
        // The stretch kept must still be clear of the others (a robot planned before it
        // planned around it; one held on its cell for the step may not have).
        let view = View {
            index: &self.index,
            robot: k as u32,
            until: self.until,
        };
        let clear = (start + 1..=t0).all(|t| {
            let (a, b) = (old.at(t - 1), old.at(t));
            grid.is_passable(b) && view.is_free(b, t) && view.edge_free(a, b, t)
        });
        if !clear {
            return false;
        }
        // The rejoin cell: the target where the old path ends inside the window, else the
        // old path's first passable cell past it.
        let first = if old.end() <= self.until {
            old.end().max(t0)
        } else {
            match (self.until + 1..=old.end()).find(|&t| grid.is_passable(old.at(t))) {
                Some(t) => t,
                None => return false,
            }
        };
        // Where that cell is walled in or another robot stays on it, the old path's cell
        // [`FURTHER`] steps on is tried too.
        let further = (first + FURTHER..=old.end()).find(|&t| grid.is_passable(old.at(t)));
        let mut found = None;
        'dues: for due in std::iter::once(first).chain(further) {
            let to = old.at(due);
            if !grid.is_passable(to) {
                continue;
            }
            let deadline = start
                .saturating_add(self.max_duration)
                .saturating_sub(old.end().saturating_sub(due));
            // The old path took `due - t0` steps to the rejoin cell: the ball gives room
            // beyond it, a wider one where that holds no way (u16 distances suffice).
            for slack in [SLACK, WIDE_SLACK] {
                let depth = (due - t0).saturating_add(slack);
                if depth >= u32::from(u16::MAX) {
                    return false;
                }
                local.search(grid, from, to, depth);
                let query = Query {
                    from,
                    to,
                    start: t0,
                    deadline,
                    max_expansions: local.cells.saturating_mul(STATES_PER_CELL),
                    obstacles: None,
                };
                let f = sipp_in(&mut self.scratch, &view, grid, |c| local.get(c), query);
                self.expansions += f.expansions as u64;
                if let Some(cells) = f.cells.filter(|c| c.last() == Some(&to)) {
                    found = Some((cells, due, to));
                    break 'dues;
                }
            }
        }
        let Some((found, due, to)) = found else {
            return false;
        };
        // The old path up to t0, the new stretch from there.
        let mut cells: Vec<Cell> = (start..t0).map(|t| old.at(t)).collect();
        cells.extend(found);
        // Short of the target: wait on the rejoin cell until the old path was due there
        // (free: SIPP's goal is a cell the robot may stay on to the window's end), then its
        // old tail.
        if to != target || due < old.end() {
            let arrival = start + cells.len() as u32 - 1;
            cells.extend(std::iter::repeat_n(
                to,
                due.saturating_sub(arrival) as usize,
            ));
            cells.extend((due + 1..=old.end()).map(|t| old.at(t)));
        }
        debug_assert!(
            cells.windows(2).all(|w| grid.is_unit_move(w[0], w[1])),
            "a rejoined path moves one cell a step"
        );
        self.index.set_path(k as u32, Path::new(start, cells));
        self.touched.push(k as u32);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::Grid;

    /// An open 12×5 map with robot 0 going along row 2 from west to east.
    fn corridor() -> (Grid, Planner, Path) {
        let grid = Grid::new(12, 5).expect("a small map");
        let row = |x: u32| 2 * 12 + x;
        let old = Path::new(0, (0..12).map(row).collect());
        let mut p = Planner::new(grid.len(), vec![row(0)], vec![row(11)], 0, 1000, 1 << 20);
        p.until = 6;
        (grid, p, old)
    }

    #[test]
    fn a_blocked_path_rejoins_its_old_tail_past_the_window() {
        let (mut grid, mut p, old) = corridor();
        grid.set_blocked(2 * 12 + 3, true);
        let mut local = LocalField::default();
        assert!(p.rejoin(&grid, 0, &old, &mut local));
        let path = p.index.path(0).clone();
        assert!(path.cells().iter().all(|&c| grid.is_passable(c)));
        assert!(path
            .cells()
            .windows(2)
            .all(|w| grid.is_unit_move(w[0], w[1])));
        // Two steps more around the obstacle, then the old tail unchanged (delayed by two).
        assert_eq!(path.end(), old.end() + 2);
        assert_eq!(path.at(path.end() - 3), old.at(old.end() - 3));
        assert_eq!(path.last(), old.last());
    }

    #[test]
    fn the_ball_holds_the_cells_of_short_ways_between_its_ends() {
        // From (0, 0) to (20, 0) within 24 steps: rows 0–2 of columns 0–20, then 2 cells of
        // column 21 and 1 of column 22.
        let grid = Grid::new(40, 40).expect("a map");
        let mut local = LocalField::default();
        local.search(&grid, grid.cell(0, 0), grid.cell(20, 0), 24);
        assert_eq!(local.cells, 21 * 3 + 2 + 1);
        assert_eq!(local.get(grid.cell(10, 2)), 12);
        assert_eq!(local.get(grid.cell(10, 3)), u32::MAX);
        assert_eq!(local.get(grid.cell(0, 0)), 20);
    }

    #[test]
    fn a_conflict_at_the_windows_end_keeps_the_path_before_it() {
        // Robot 1 stays on (6, 2), where robot 0's path is at time 6, the window's end.
        let (grid, mut p, old) = corridor();
        let row = |x: u32| 2 * 12 + x;
        p.from.push(row(6));
        p.targets.push(row(6));
        p.index = crate::reservations::SpaceTimeIndex::empty(grid.len(), 2);
        p.index.set_path(1, Path::new(0, vec![row(6)]));
        let mut local = LocalField::default();
        assert!(p.rejoin_from(&grid, 0, &old, 2, &mut local));
        let path = p.index.path(0).clone();
        assert!((0..=2).all(|t| path.at(t) == old.at(t)), "{path:?}");
        assert!((0..=p.until).all(|t| path.at(t) != row(6)), "{path:?}");
        assert!(path
            .cells()
            .windows(2)
            .all(|w| grid.is_unit_move(w[0], w[1])));
        assert_eq!(path.last(), old.last());
        // The ball spans the last steps of the window only: fewer cells than the whole
        // window's repair searches.
        let near = local.cells;
        p.index.remove(0);
        assert!(p.rejoin(&grid, 0, &old, &mut local));
        assert!(near < local.cells, "{near} against {}", local.cells);
    }

    #[test]
    fn no_rejoin_over_the_whole_plan_or_where_the_ball_holds_no_way() {
        let (mut grid, mut p, old) = corridor();
        let mut local = LocalField::default();
        p.until = u32::MAX;
        assert!(!p.rejoin(&grid, 0, &old, &mut local));
        // A wall across the map between the robot and the rejoin cell.
        p.until = 6;
        for y in 0..5 {
            grid.set_blocked(y * 12 + 4, true);
        }
        assert!(!p.rejoin(&grid, 0, &old, &mut local));
        assert!(!p.is_planned(0));
    }
}
