//! A joint plan in the making: every robot's path in one reservation table, planned one robot
//! at a time by SIPP around the others, with what prioritized planning, LaCAM's completion
//! and the refinement ([`crate::mapf::refine`]) share.
//!
//! The plan starts at a time (`start`: 0 for a first plan, the present for a plan kept
//! online) from the robots' cells then, and its reservations count up to a window's end
//! (`until`; `u32::MAX`: the whole plan). A robot is planned (its path in the table) or not.

use crate::environment::MapChange;
use crate::map::{Cell, Grid};
use crate::mapf::distances::DistanceTable;
use crate::mapf::sipp::{sipp_in, Obstacles, Query, View};
use crate::path::Path;
use crate::planning::Reservations;
use crate::reservations::SpaceTimeIndex;

/// Passes of prioritized planning before robots are left out.
const MAX_PASSES: u32 = 5;

/// Cells of a distance field's search or repair that count as one SIPP state in
/// [`Planner::work`] (a state is a heap operation and five moves' interval checks; a cell a
/// few reads and writes).
pub const CELLS_PER_STATE: u64 = 32;

/// The last step (after the start) at which a robot not yet planned holds its cell.
pub(crate) const START_HOLD: u32 = 1;

/// A field's distance as steps (`u32::MAX`: unreachable).
pub(crate) fn steps(d: u16) -> u32 {
    if d == u16::MAX {
        u32::MAX
    } else {
        u32::from(d)
    }
}

/// The bytes LaCAM's completion of a first plan may hold in nodes (about 16 bytes a robot a
/// node): a bound on its memory and, with it, on its time.
pub const LACAM_BYTES: usize = 128 << 20;

/// The state of a joint plan: the robots, their paths in the reservation table and their
/// distances.
#[derive(Debug, Clone)]
pub(crate) struct Planner {
    /// Each robot's cell at `start`.
    pub from: Vec<Cell>,
    /// Each robot's target.
    pub targets: Vec<Cell>,
    /// The time the paths planned now leave from.
    pub start: u32,
    /// The last time whose reservations count (`u32::MAX`: the whole plan).
    pub until: u32,
    /// No path planned now may arrive later than `start + max_duration`.
    pub max_duration: u32,
    /// The distances to each robot's target, measured on `seen` where it is set, else on the map.
    pub fields: DistanceTable,
    /// The map of the cells seen passable at some time: the map now, with the cells that
    /// moving obstacles have taken since still passable (`None` until an obstacle has moved
    /// onto a free cell). Distances are measured on it, so a way that such an obstacle
    /// blocks for now still counts, and SIPP, which moves on the map as it is, weighs
    /// waiting for it against the detour.
    seen: Option<Grid>,
    /// The steps a moving obstacle is expected to stay on a cell (from ω̂; set online).
    pub obstacle_stay: u32,
    /// Where `seen` is set: the distances to each robot's target on the map as it is (the
    /// way round the obstacles, which SIPP weighs against waiting for them).
    now_fields: Option<DistanceTable>,
    /// Per cell, where `seen` is set: whether a moving obstacle holds it now (passable on
    /// `seen`, an obstacle on the map); and how many do.
    held: Vec<bool>,
    held_count: usize,
    /// The reservation table: a robot is in it while it has a path.
    pub index: SpaceTimeIndex,
    /// Per robot: its earliest arrival from `from` at `start` (`start` + its distance;
    /// `u32::MAX`: unreachable), once [`Planner::shortest`] found it for this start.
    shortest: Vec<u32>,
    /// Per robot: the start `shortest` was found for (`u32::MAX`: not yet).
    shortest_at: Vec<u32>,
    /// SIPP states expanded so far (the planner's work).
    pub expansions: u64,
    /// The robots planned since the last [`Planner::restart`] (repeats possible).
    pub touched: Vec<u32>,
    /// SIPP's memory between searches.
    pub scratch: crate::mapf::sipp::Scratch,
}

impl Planner {
    /// A planner of the robots at `from` at time `start` towards `targets` on a map of `cells`
    /// cells, none planned yet; distance fields within `field_budget` bytes.
    pub fn new(
        cells: usize,
        from: Vec<Cell>,
        targets: Vec<Cell>,
        start: u32,
        max_duration: u32,
        field_budget: usize,
    ) -> Self {
        let n = from.len();
        Self {
            from,
            targets,
            start,
            until: u32::MAX,
            max_duration,
            fields: DistanceTable::with_budget(field_budget),
            seen: None,
            obstacle_stay: 0,
            now_fields: None,
            held: Vec::new(),
            held_count: 0,
            index: SpaceTimeIndex::empty(cells, n),
            shortest: vec![u32::MAX; n],
            shortest_at: vec![u32::MAX; n],
            expansions: 0,
            touched: Vec::new(),
            scratch: Default::default(),
        }
    }

    /// The number of robots.
    pub fn robots(&self) -> usize {
        self.from.len()
    }

    /// Plan from time `start` on, from the cells `from` (the robots' cells then).
    pub fn restart(&mut self, start: u32, from: &[Cell]) {
        self.start = start;
        self.from.clear();
        self.from.extend_from_slice(from);
        self.shortest_at.fill(u32::MAX);
        self.touched.clear();
    }

    /// The map changed in `changed` (fields and shortest distances are out of date).
    pub fn map_changed(&mut self, changed: impl Iterator<Item = Cell>) {
        self.fields.map_changed(changed);
        self.shortest_at.fill(u32::MAX);
    }

    /// The map became `grid`: the dynamic environment's obstacles took the cells
    /// `change.added` (free before) and left `change.removed`; `revealed` are obstacles found
    /// on cells thought free (walls all along, never seen free). With `keep_seen`, the map
    /// the distances are measured on keeps the cells obstacles took passable (from the first
    /// such change on); without, it is the map.
    pub fn obstacles_changed(
        &mut self,
        grid: &Grid,
        change: &MapChange,
        revealed: &[Cell],
        keep_seen: bool,
    ) {
        let (moved, removed) = (&change.added, &change.removed);
        if !keep_seen {
            let changed = moved.iter().chain(removed).chain(revealed).copied();
            self.map_changed(changed);
            return;
        }
        if self.seen.is_none() && !moved.is_empty() {
            // Until now the distances were measured on the map itself: the map before this
            // change.
            let mut before = grid.clone();
            for &c in moved.iter().chain(revealed) {
                before.set_blocked(c, false);
            }
            for &c in removed {
                before.set_blocked(c, true);
            }
            self.seen = Some(before);
            self.now_fields = Some(DistanceTable::with_budget(self.fields.budget()));
            self.held = vec![false; grid.len()];
        }
        match &mut self.seen {
            // A cell opens on the seen map where an obstacle left it for the first time, and
            // closes where a wall is found; cells that obstacles take stay as they were.
            Some(seen) => {
                let opened = removed.iter().filter(|&&c| seen.is_blocked(c));
                let closed = revealed.iter().filter(|&&c| seen.is_passable(c));
                self.fields.map_changed(opened.chain(closed).copied());
                for &c in removed.iter().chain(revealed) {
                    seen.set_blocked(c, grid.is_blocked(c));
                }
                let now = self.now_fields.as_mut().expect("made with the seen map");
                now.map_changed(moved.iter().chain(removed).chain(revealed).copied());
                for &c in moved.iter().chain(removed) {
                    let now = grid.is_blocked(c);
                    let was = std::mem::replace(&mut self.held[c as usize], now);
                    self.held_count = self.held_count + usize::from(now) - usize::from(was);
                }
            }
            None => self
                .fields
                .map_changed(removed.iter().chain(revealed).copied()),
        }
        self.shortest_at.fill(u32::MAX);
    }

    /// The wait for a moving obstacle that the path `path` of a robot planned now crosses
    /// past the window (0 where it crosses none): the time from when it comes there until
    /// the obstacles are expected to have left (`start` + [`Planner::obstacle_stay`]).
    pub fn obstacle_wait(&self, path: &Path) -> u32 {
        if self.held_count == 0 || self.until == u32::MAX {
            return 0;
        }
        let from = self.until.saturating_add(1).max(path.start());
        let leave = self.start.saturating_add(self.obstacle_stay);
        crate::mapf::sipp::obstacle_wait(path.cells(), path.start(), from, leave, |c| {
            self.held[c as usize]
        })
    }

    /// Whether the distances are measured on the map of the cells ever seen free (a moving
    /// obstacle has taken a free cell since the start).
    pub fn obstacles_moved(&self) -> bool {
        self.seen.is_some()
    }

    /// Robot `k` has a new target.
    pub fn set_target(&mut self, k: usize, target: Cell) {
        self.targets[k] = target;
        self.shortest_at[k] = u32::MAX;
    }

    /// Robot `k`'s shortest way from cell `from` at time `start` on `grid`, waits and other
    /// robots aside (downhill along its field; only `from` where its target is out of reach).
    pub fn shortest_way(&mut self, grid: &Grid, k: usize, from: Cell) -> Vec<Cell> {
        let field = self.field(grid, k);
        let mut cells = vec![from];
        let mut c = from;
        while field[c as usize] != 0 && field[c as usize] != u16::MAX {
            let d = field[c as usize];
            // A cell with a distance is passable on the distances' map.
            match grid.neighbours(c).find(|&n| field[n as usize] < d) {
                Some(n) => {
                    cells.push(n);
                    c = n;
                }
                None => break,
            }
        }
        cells
    }

    /// Robot `k`'s distances to its target on `grid`.
    pub fn field(&mut self, grid: &Grid, k: usize) -> &[u16] {
        let on = self.seen.as_ref().unwrap_or(grid);
        self.fields.complete(on, k, self.targets[k])
    }

    /// Robot `k`'s distances where [`Planner::field`] left them.
    pub fn field_made(&self, k: usize) -> &[u16] {
        self.fields
            .kept_complete(k, self.targets[k])
            .expect("made by Planner::field")
    }

    /// The planner's work so far, in SIPP states: those expanded, and the distance table's
    /// work of bringing fields up to date ([`DistanceTable::work`]), [`CELLS_PER_STATE`]
    /// cells to a state (on a map that changes, the fields' repairs can cost more than the searches).
    pub fn work(&self) -> u64 {
        let now = self.now_fields.as_ref().map_or(0, DistanceTable::work);
        self.expansions + (self.fields.work() + now) / CELLS_PER_STATE
    }

    /// Robot `k`'s earliest arrival: [`Planner::shortest`] where its field is of the current
    /// map (no search needed), else as last found (at an earlier start, on an earlier map),
    /// or found now if never: a cheap estimate where the map changes (the refinement's
    /// choice of robots reads it, so that choosing repairs no field).
    pub fn shortest_estimate(&mut self, grid: &Grid, k: usize) -> u32 {
        let known = self.shortest_at[k] != u32::MAX || self.shortest[k] != u32::MAX;
        if !known || self.fields.kept_complete(k, self.targets[k]).is_some() {
            return self.shortest(grid, k);
        }
        self.shortest[k]
    }

    /// Robot `k`'s earliest arrival from its cell at the start, as if alone (`u32::MAX`:
    /// its target is out of reach).
    pub fn shortest(&mut self, grid: &Grid, k: usize) -> u32 {
        if self.shortest_at[k] != self.start {
            let at = self.from[k] as usize;
            let d = steps(self.field(grid, k)[at]);
            self.shortest[k] = d.saturating_add(self.start);
            self.shortest_at[k] = self.start;
        }
        self.shortest[k]
    }

    /// Plan robot `k` from its cell at the start around the table, arriving by time
    /// `deadline` at the latest (and by `start + max_duration`); on success its path is
    /// in the table. At most `max_expansions` SIPP states.
    pub fn plan_one(
        &mut self,
        grid: &Grid,
        k: usize,
        deadline: u32,
        max_expansions: usize,
    ) -> bool {
        if self.shortest(grid, k) > deadline {
            return false;
        }
        let deadline = deadline.min(self.start.saturating_add(self.max_duration));
        let (from, to, start) = (self.from[k], self.targets[k], self.start);
        self.field(grid, k);
        let field = self
            .fields
            .kept_complete(k, to)
            .expect("made by Planner::field");
        let windowed = self.until != u32::MAX;
        let obstacles = match &mut self.now_fields {
            Some(now) if windowed => Some(Obstacles {
                leave: start.saturating_add(self.obstacle_stay),
                now: now.complete(grid, k, to),
            }),
            _ => None,
        };
        let h = |c: Cell| steps(field[c as usize]);
        let view = View {
            index: &self.index,
            robot: k as u32,
            until: self.until,
        };
        let query = Query {
            from,
            to,
            start,
            deadline,
            max_expansions,
            obstacles,
        };
        let found = sipp_in(&mut self.scratch, &view, grid, h, query);
        self.expansions += found.expansions as u64;
        match found.cells {
            Some(cells) => {
                self.index.set_path(k as u32, Path::new(start, cells));
                self.touched.push(k as u32);
                true
            }
            None => false,
        }
    }

    /// The SIPP states a search of robot `k` may expand on `grid` by default.
    pub fn default_expansions(grid: &Grid) -> usize {
        (grid.len() * 64).max(1 << 20)
    }

    /// Take robot `k`'s path out of the table; its path, if it had one.
    pub fn unplan(&mut self, k: usize) -> Option<Path> {
        self.index
            .is_present(k as u32)
            .then(|| self.index.remove(k as u32))
    }

    /// Robot `k`'s arrival time on its path (0 if it has none), later by the wait for a
    /// moving obstacle that its path crosses past the window ([`Planner::obstacle_wait`]).
    pub fn cost(&self, k: usize) -> u64 {
        let k = k as u32;
        if self.index.is_present(k) {
            let path = self.index.path(k);
            u64::from(path.end()) + u64::from(self.obstacle_wait(path))
        } else {
            0
        }
    }

    /// Whether robot `k` has a path in the table.
    pub fn is_planned(&self, k: usize) -> bool {
        self.index.is_present(k as u32)
    }

    /// Whether `path` (staying on its last cell for ever) meets a robot of the table: on a
    /// cell at a time, by a swap, or where it stays.
    pub fn meets(&self, path: &Path) -> bool {
        let view = self.index.without(u32::MAX);
        let cells = path.cells();
        let t0 = path.start();
        cells.iter().zip(t0..).any(|(&c, t)| !view.is_free(c, t))
            || cells
                .windows(2)
                .zip(t0..)
                .any(|(w, t)| !view.edge_free(w[0], w[1], t))
            || !view.free_from(path.last(), path.end())
    }

    /// Prioritized planning of the robots not planned yet, in order of decreasing shortest
    /// distance (ties by robot number); a robot not yet planned holds its cell for the first
    /// step; the robots that find no path go first in the next pass, at most [`MAX_PASSES`]
    /// passes. Returns the passes made; robots still without a path are left out.
    pub fn prioritized(&mut self, grid: &Grid) -> u32 {
        self.prioritized_within(grid, u64::MAX).0
    }

    /// [`Planner::prioritized`] within `max_work` SIPP states: where the first pass would do
    /// more (or, at its tenth, would at its rate so far), it stops and takes out the paths it
    /// planned; where a later pass would, it stops and keeps the pass that left the fewest
    /// robots out. Every pass ends the same way: the kept plan is the best pass's. Returns the
    /// passes made and whether the first pass finished.
    pub fn prioritized_within(&mut self, grid: &Grid, max_work: u64) -> (u32, bool) {
        let n = self.robots();
        let work_start = self.expansions;
        let (start, hold) = (self.start, self.start + START_HOLD);
        let mut order: Vec<usize> = (0..n)
            .filter(|&k| !self.is_planned(k) && self.shortest(grid, k) != u32::MAX)
            .collect();
        order.sort_by_key(|&k| std::cmp::Reverse(self.shortest[k]));
        let max_expansions = Self::default_expansions(grid);
        let mut passes = 0;
        // The pass that left the fewest robots out: their number and its paths.
        let mut best: (usize, Vec<(usize, Path)>) = (usize::MAX, Vec::new());
        loop {
            passes += 1;
            for &k in &order {
                self.index.hold(k as u32, self.from[k], start, hold);
            }
            let mut failed = Vec::new();
            let mut over = false;
            let tenth = order.len().div_ceil(10);
            for (i, &k) in order.iter().enumerate() {
                let spent = self.expansions - work_start;
                // At a tenth of the first pass, what the pass would take at that rate: the
                // later robots plan around more, so they cost more.
                let bound = if passes == 1 && i == tenth {
                    spent.saturating_mul(order.len() as u64) / (i as u64).max(1)
                } else {
                    spent
                };
                if bound > max_work {
                    // Out of work: the robots not reached yet hold nothing any more.
                    for &j in &order[i..] {
                        self.index.release(j as u32, self.from[j], start, hold);
                    }
                    over = true;
                    break;
                }
                self.index.release(k as u32, self.from[k], start, hold);
                let left = usize::try_from(max_work - spent).unwrap_or(usize::MAX);
                if !self.plan_one(grid, k, u32::MAX, max_expansions.min(left.max(1))) {
                    self.index.hold(k as u32, self.from[k], start, hold);
                    failed.push(k);
                }
            }
            for &k in &failed {
                self.index.release(k as u32, self.from[k], start, hold);
            }
            if over {
                for &k in &order {
                    self.unplan(k);
                }
                if passes == 1 {
                    return (passes, false);
                }
                for (k, path) in std::mem::take(&mut best.1) {
                    self.index.set_path(k as u32, path);
                }
                return (passes, true);
            }
            if failed.is_empty() {
                return (passes, true);
            }
            let better = failed.len() < best.0;
            if better {
                best.0 = failed.len();
                best.1.clear();
            }
            for &k in &order {
                let path = self.unplan(k);
                if let (true, Some(path)) = (better, path) {
                    best.1.push((k, path));
                }
            }
            if passes == MAX_PASSES {
                for (k, path) in std::mem::take(&mut best.1) {
                    self.index.set_path(k as u32, path);
                }
                return (passes, true);
            }
            order.retain(|k| !failed.contains(k));
            failed.extend(order);
            order = failed;
        }
    }

    /// Where prioritized planning left robots out: LaCAM's search over joint configurations
    /// for the whole crowd ([`crate::motion::lacam`], complete on a static map), within its
    /// budget; its plan, each robot's path cut at its last arrival, replaces every path
    /// (refinement then shortens it). Only when every target is reachable and every field
    /// fits the distance table's budget at once. Returns whether it did.
    pub fn complete_by_lacam(&mut self, grid: &Grid, fields_fit: bool) -> bool {
        self.complete_by_lacam_within(grid, fields_fit, crate::motion::lacam::WORK)
    }

    /// [`Planner::complete_by_lacam`] within `nodes` low-level nodes, and within
    /// [`LACAM_BYTES`] of nodes.
    pub fn complete_by_lacam_within(
        &mut self,
        grid: &Grid,
        fields_fit: bool,
        nodes: usize,
    ) -> bool {
        let n = self.robots();
        let all_planned = (0..n).all(|k| self.is_planned(k));
        // A robot farther from its target than the plan may last: no plan LaCAM finds could
        // be kept (a short run), so none is searched for.
        let too_far = |p: &mut Self, k| {
            let d = p.shortest(grid, k);
            d == u32::MAX || d > p.max_duration
        };
        if all_planned || !fields_fit || (0..n).any(|k| too_far(self, k)) {
            return false;
        }
        // Its memory: a node holds a configuration and its lazy constraint tree.
        let nodes = nodes.min(LACAM_BYTES / (16 * n + 64)).max(1);
        let Some(configs) = self.lacam(grid, &self.from.clone(), nodes) else {
            return false;
        };
        if configs.len() as u64 > u64::from(self.max_duration) + 1 {
            return false;
        }
        for k in 0..n {
            self.unplan(k);
        }
        for k in 0..n {
            let mut cells: Vec<Cell> = configs.iter().map(|q| q[k]).collect();
            while cells.len() > 1 && cells[cells.len() - 2] == self.targets[k] {
                cells.pop();
            }
            self.index.set_path(k as u32, Path::new(self.start, cells));
        }
        true
    }

    /// LaCAM's search of the whole crowd from `from` on `grid` within `budget` low-level nodes
    /// (robots that cannot reach their targets count as arrived); its configurations, if it
    /// found a plan.
    pub fn lacam(&mut self, grid: &Grid, from: &[Cell], budget: usize) -> Option<Vec<Vec<Cell>>> {
        use crate::mapf::lacam::{reachable, Lacam, Problem, Search};
        let can = reachable(grid, from, &self.targets);
        let problem = Problem {
            grid,
            targets: &self.targets,
            reachable: &can,
        };
        // LaCAM plans every robot home on the map as it is: its distances are those, where
        // the plan's own are measured on the map of the cells ever seen free.
        let fields = self.now_fields.as_mut().unwrap_or(&mut self.fields);
        match Lacam::default().solve(&problem, fields, from, budget) {
            Search::Found(configs) => Some(configs),
            Search::Exhausted => None,
        }
    }

    /// The sum of the planned robots' arrival times.
    pub fn total_cost(&self) -> u64 {
        (0..self.robots()).map(|k| self.cost(k)).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::formats::parse_text_grid;
    use crate::map::DEFAULT_MAX_CELLS;

    #[test]
    fn a_cell_a_moving_obstacle_takes_stays_on_the_distances_map_and_a_wall_found_does_not() {
        let mut grid = parse_text_grid("....\n.##.\n....", DEFAULT_MAX_CELLS).expect("a map");
        let (from, to) = (grid.cell(0, 0), grid.cell(3, 0));
        let mut p = Planner::new(grid.len(), vec![from], vec![to], 0, 100, 1 << 20);
        assert_eq!(p.shortest(&grid, 0), 3);
        // An obstacle moves from (1, 1) onto (1, 0): the way along the top still counts, and
        // a path through (1, 0) past the window waits for it.
        let (moved, left) = (grid.cell(1, 0), grid.cell(1, 1));
        grid.set_blocked(moved, true);
        grid.set_blocked(left, false);
        let change = |added: Vec<Cell>, removed: Vec<Cell>| MapChange { removed, added };
        p.obstacles_changed(&grid, &change(vec![moved], vec![left]), &[], true);
        p.restart(0, &[from]);
        assert_eq!(p.shortest(&grid, 0), 3);
        assert!(p.obstacles_moved());
        (p.until, p.obstacle_stay) = (0, 10);
        let through = Path::new(0, vec![from, moved, grid.cell(2, 0), to]);
        assert_eq!(p.obstacle_wait(&through), 9);
        let round = Path::new(0, vec![from, grid.cell(0, 1), left, grid.cell(2, 1)]);
        assert_eq!(p.obstacle_wait(&round), 0);
        // It leaves again: no wait. A wall found on (2, 0) is a wall: the way goes round.
        grid.set_blocked(moved, false);
        p.obstacles_changed(&grid, &change(vec![], vec![moved]), &[], true);
        assert_eq!(p.obstacle_wait(&through), 0);
        let wall = grid.cell(2, 0);
        grid.set_blocked(wall, true);
        p.obstacles_changed(&grid, &change(vec![], vec![]), &[wall], true);
        p.restart(0, &[from]);
        assert_eq!(p.shortest(&grid, 0), 7);
        // LaCAM, which plans on the map as it is, reads the distances on it.
        let before = p.now_fields.as_ref().expect("kept").computed();
        assert!(p.lacam(&grid, &[from], 1 << 10).is_some());
        assert!(p.now_fields.as_ref().expect("kept").computed() > before);
    }

    #[test]
    fn without_keeping_the_seen_map_the_distances_are_the_maps() {
        let mut grid = parse_text_grid("....\n.##.\n....", DEFAULT_MAX_CELLS).expect("a map");
        let (from, to) = (grid.cell(0, 0), grid.cell(3, 0));
        let mut p = Planner::new(grid.len(), vec![from], vec![to], 0, 100, 1 << 20);
        let (moved, left) = (grid.cell(1, 0), grid.cell(1, 1));
        grid.set_blocked(moved, true);
        grid.set_blocked(left, false);
        let change = MapChange {
            removed: vec![left],
            added: vec![moved],
        };
        p.obstacles_changed(&grid, &change, &[], false);
        p.restart(0, &[from]);
        // Round the walls by the bottom row: the way along the top is closed.
        assert_eq!(p.shortest(&grid, 0), 7);
        assert!(!p.obstacles_moved());
    }
}
