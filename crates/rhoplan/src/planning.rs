//! Trajectory planning: a path from a robot's cell to its target on the current map (the
//! paper's "trajectory algorithm", breadth-first search), A* as an alternative, and a
//! space-time A* that avoids other robots' reserved (cell, time) pairs, used by collision
//! avoidance as its last escalation.
//!
//! The grid planners ignore other robots, as in the paper. Their buffers are reused across
//! calls (visit stamps instead of clearing), so a search allocates only its result.
//! Ties are broken in the fixed neighbour order N, E, S, W, so results are deterministic.

use rustc_hash::FxHashMap;

use serde::{Deserialize, Serialize};

use crate::map::{for_each_neighbour, Cell, Grid};
use crate::stamps::Stamps;

mod layered;
pub mod turning;
use layered::LayeredBfs;

/// Which grid search plans trajectories.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlannerKind {
    /// Breadth-first search (the paper's).
    #[default]
    Bfs,
    /// A* with the Manhattan heuristic; among equal f, the most recently reached cell first
    /// (last in, first out). That is not a strict order by g: the children of the cell just
    /// expanded come out first, which is the larger g as a rule, but an older cell of the same
    /// f and a larger g may wait (about one expansion in five on the paper's 50×50 map).
    #[serde(rename = "astar")]
    AStar,
}

/// A shortest-path planner on the grid with reusable buffers.
#[derive(Debug, Clone)]
pub struct TrajectoryPlanner {
    kind: PlannerKind,
    /// The cells the current search reached.
    reached: Stamps,
    parent: Vec<Cell>,
    g: Vec<u32>,
    queue: Vec<Cell>,
    /// A*'s open list: one stack of (cell, g) per f − f(start).
    buckets: Vec<Vec<(Cell, u32)>>,
    /// Per cell: which of the neighbours N, E, S, W lie on the map (bits 0–3), and the index
    /// offsets of those directions; computed once per map size so the search loop needs no
    /// division or bounds test.
    sides: Vec<u8>,
    width: u32,
    layered: LayeredBfs,
}

/// Bits of [`TrajectoryPlanner::sides`], in the neighbour order N, E, S, W.
const SIDE_BITS: [u8; 4] = [1, 2, 4, 8];

impl TrajectoryPlanner {
    /// A planner of the given kind for grids of `cells` cells.
    pub fn new(kind: PlannerKind, cells: usize) -> Self {
        Self {
            kind,
            reached: Stamps::default(),
            parent: vec![0; cells],
            g: vec![0; cells],
            queue: Vec::new(),
            buckets: Vec::new(),
            sides: Vec::new(),
            width: 0,
            layered: LayeredBfs::default(),
        }
    }

    /// Fit the buffers to `grid` and start a new search (no cell reached).
    fn prepare(&mut self, grid: &Grid) {
        if self.sides.len() != grid.len() || self.width != grid.width() {
            let (w, h) = (grid.width(), grid.height());
            self.width = w;
            self.sides = (0..grid.len() as u32)
                .map(|c| {
                    let (x, y) = (c % w, c / w);
                    u8::from(y > 0)
                        | u8::from(x + 1 < w) << 1
                        | u8::from(y + 1 < h) << 2
                        | u8::from(x > 0) << 3
                })
                .collect();
            self.parent = vec![0; grid.len()];
            self.g = vec![0; grid.len()];
        }
        self.reached.clear(grid.len());
    }

    /// The kind of search.
    pub fn kind(&self) -> PlannerKind {
        self.kind
    }

    /// A shortest 4-connected path from `from` to `to` over passable cells, both ends
    /// included (`[from]` when they are equal), or `None` when `to` cannot be reached.
    ///
    /// # Example
    /// ```
    /// use rhoplan::map::Grid;
    /// use rhoplan::planning::{PlannerKind, TrajectoryPlanner};
    /// let grid = Grid::new(3, 1).unwrap();
    /// let mut p = TrajectoryPlanner::new(PlannerKind::Bfs, grid.len());
    /// assert_eq!(p.plan(&grid, 0, 2), Some(vec![0, 1, 2]));
    /// ```
    pub fn plan(&mut self, grid: &Grid, from: Cell, to: Cell) -> Option<Vec<Cell>> {
        if grid.is_blocked(from) || grid.is_blocked(to) {
            return None;
        }
        if from == to {
            return Some(vec![from]);
        }
        match self.kind {
            PlannerKind::Bfs => self.layered.search(grid, from, to),
            PlannerKind::AStar => self
                .astar(grid, from, to)
                .then(|| self.reconstruct(from, to)),
        }
    }

    /// The same search with a FIFO queue of cells (one cell at a time): the textbook
    /// breadth-first search, kept as the reference of the bit-parallel one that
    /// [`TrajectoryPlanner::plan`] uses. Shortest, like it, though ties may go another way.
    pub fn plan_with_queue(&mut self, grid: &Grid, from: Cell, to: Cell) -> Option<Vec<Cell>> {
        if grid.is_blocked(from) || grid.is_blocked(to) {
            return None;
        }
        if from == to {
            return Some(vec![from]);
        }
        self.bfs(grid, from, to).then(|| self.reconstruct(from, to))
    }

    fn reconstruct(&self, from: Cell, to: Cell) -> Vec<Cell> {
        let mut path = vec![to];
        let mut c = to;
        while c != from {
            c = self.parent[c as usize];
            path.push(c);
        }
        path.reverse();
        path
    }

    fn bfs(&mut self, grid: &Grid, from: Cell, to: Cell) -> bool {
        self.prepare(grid);
        let blocked = grid.blocked_cells();
        let w = self.width as i64;
        let offsets = [-w, 1, w, -1];
        self.queue.clear();
        self.reached.mark(from);
        self.queue.push(from);
        let mut head = 0;
        while head < self.queue.len() {
            let c = self.queue[head];
            head += 1;
            let sides = self.sides[c as usize];
            for (bit, off) in SIDE_BITS.iter().zip(offsets) {
                if sides & bit == 0 {
                    continue;
                }
                let n = (i64::from(c) + off) as usize;
                if self.reached.is_marked(n as Cell) || blocked[n] {
                    continue;
                }
                self.reached.mark(n as Cell);
                self.parent[n] = c;
                if n as Cell == to {
                    return true;
                }
                self.queue.push(n as Cell);
            }
        }
        false
    }

    /// A* with a bucket queue: with unit steps and the (consistent) Manhattan heuristic, f
    /// takes whole values that never decrease, so the open list is one stack per f; popping
    /// the last pushed breaks ties (see [`PlannerKind::AStar`]: not strictly toward larger g).
    fn astar(&mut self, grid: &Grid, from: Cell, to: Cell) -> bool {
        self.prepare(grid);
        let blocked = grid.blocked_cells();
        let w = self.width;
        let (tx, ty) = (to % w, to / w);
        let h = |x: u32, y: u32| x.abs_diff(tx) + y.abs_diff(ty);
        let f0 = h(from % w, from / w);
        for bucket in &mut self.buckets {
            bucket.clear();
        }
        if self.buckets.is_empty() {
            self.buckets.push(Vec::new());
        }
        self.reached.mark(from);
        self.g[from as usize] = 0;
        self.buckets[0].push((from, 0));
        let mut fi = 0;
        loop {
            while fi < self.buckets.len() && self.buckets[fi].is_empty() {
                fi += 1;
            }
            let Some((c, g)) = self.buckets.get_mut(fi).and_then(Vec::pop) else {
                return false;
            };
            if g > self.g[c as usize] {
                continue;
            }
            if c == to {
                return true;
            }
            let (x, y) = (c % w, c / w);
            let sides = self.sides[c as usize];
            let steps = [
                (c.wrapping_sub(w), x, y.wrapping_sub(1)),
                (c + 1, x + 1, y),
                (c + w, x, y + 1),
                (c.wrapping_sub(1), x.wrapping_sub(1), y),
            ];
            for (bit, (n, nx, ny)) in SIDE_BITS.iter().zip(steps) {
                let slot = n as usize;
                if sides & bit == 0 || blocked[slot] {
                    continue;
                }
                let ng = g + 1;
                if !self.reached.is_marked(n) || ng < self.g[slot] {
                    self.reached.mark(n);
                    self.g[slot] = ng;
                    self.parent[slot] = c;
                    let f = (ng + h(nx, ny) - f0) as usize;
                    if f >= self.buckets.len() {
                        self.buckets.resize_with(f + 1, Vec::new);
                    }
                    self.buckets[f].push((n, ng));
                }
            }
        }
    }

    /// Breadth-first distances from `from` to every cell (`u32::MAX` where unreachable).
    pub fn distances(&mut self, grid: &Grid, from: Cell) -> Vec<u32> {
        let mut dist = Vec::new();
        distances_into(grid, from, &mut dist, &mut self.queue);
        dist
    }
}

/// A breadth-first distance: `u32` for the planners, `u16` for the motion layer's per-robot
/// fields (half the memory; distances saturate one below [`Distance::UNREACHABLE`]).
pub(crate) trait Distance: Copy + Eq {
    /// The distance of an unreachable cell.
    const UNREACHABLE: Self;
    /// The distance of the start.
    const ZERO: Self;
    /// One step further.
    fn plus_one(self) -> Self;
}

impl Distance for u32 {
    const UNREACHABLE: Self = u32::MAX;
    const ZERO: Self = 0;
    fn plus_one(self) -> Self {
        self + 1
    }
}

impl Distance for u16 {
    const UNREACHABLE: Self = u16::MAX;
    const ZERO: Self = 0;
    fn plus_one(self) -> Self {
        self.saturating_add(1).min(u16::MAX - 1)
    }
}

/// Breadth-first distances from `from` to every cell, written into `dist`
/// ([`Distance::UNREACHABLE`] where unreachable); `queue` is scratch space. Both buffers are
/// reused, so a call allocates nothing once they have grown to the map's size.
pub(crate) fn distances_into<D: Distance>(
    grid: &Grid,
    from: Cell,
    dist: &mut Vec<D>,
    queue: &mut Vec<Cell>,
) {
    dist.clear();
    dist.resize(grid.len(), D::UNREACHABLE);
    if grid.is_blocked(from) {
        return;
    }
    queue.clear();
    dist[from as usize] = D::ZERO;
    queue.push(from);
    // The hot loop of the LaCAM search's and the space-time replan's distances: the four
    // neighbours as four tests (`for_each_neighbour`; through `Grid::passable_neighbours`'
    // iterator adapters a search took twice the instructions, measured with callgrind when
    // this was written), a visited one rejected before its passability is read.
    let (w, h) = (grid.width(), grid.height());
    let mut head = 0;
    while head < queue.len() {
        let c = queue[head];
        head += 1;
        let d = dist[c as usize].plus_one();
        for_each_neighbour(c, w, h, |n| {
            let slot = &mut dist[n as usize];
            if *slot == D::UNREACHABLE && grid.is_passable(n) {
                *slot = d;
                queue.push(n);
            }
        });
    }
}

/// The (cell, time) pairs other robots hold, as space-time search sees them.
pub(crate) trait Reservations {
    /// Whether no other robot is on `cell` at time `t`.
    fn is_free(&self, cell: Cell, t: u32) -> bool;
    /// Whether moving from `from` (time `t`) to `to` (time `t + 1`) crosses no other robot
    /// moving the other way.
    fn edge_free(&self, from: Cell, to: Cell, t: u32) -> bool;
    /// Whether no other robot is on `cell` at any time ≥ `t` (a robot may stay there for ever).
    fn free_from(&self, cell: Cell, t: u32) -> bool;
    /// A lower bound on the first time from which `cell` stays free for ever, or `None` when
    /// it never does (another robot ends its path there). The default, `Some(0)`, knows
    /// nothing; implementations that can tell let [`space_time_plan`] give up at once on a
    /// target it could never keep.
    fn free_for_ever_from(&self, cell: Cell) -> Option<u32> {
        let _ = cell;
        Some(0)
    }
}

/// Space-time A*: a path from `from` at time `start` to `to`, waits allowed, through (cell,
/// time) pairs that `reserved` leaves free, ending on `to` at a time from which it is free for
/// ever. Gives up after `max_expansions` states or past time `start + max_duration`.
///
/// `heuristic` bounds the number of steps from a cell to `to` from below and must be
/// consistent (it may drop by at most one per step); `u32::MAX` marks cells that cannot reach
/// `to`. The Manhattan distance is one such bound, the grid's breadth-first distance to `to`
/// ([`TrajectoryPlanner::distances`]) the tightest: it ignores only the other robots.
///
/// Returns the cells at times `start, start + 1, …`, arrival last.
#[expect(
    clippy::too_many_arguments,
    reason = "a search's inputs, each one distinct"
)]
pub(crate) fn space_time_plan<R: Reservations, H: Fn(Cell) -> u32>(
    grid: &Grid,
    reserved: &R,
    heuristic: H,
    from: Cell,
    to: Cell,
    start: u32,
    max_duration: u32,
    max_expansions: usize,
) -> Option<Vec<Cell>> {
    if grid.is_blocked(from) || grid.is_blocked(to) {
        return None;
    }
    // A target taken for ever, or not free before the time limit: no search can end.
    match reserved.free_for_ever_from(to) {
        Some(t) if t <= start.saturating_add(max_duration) => {}
        _ => return None,
    }
    let f0 = heuristic(from);
    if f0 == u32::MAX {
        return None;
    }
    // State (cell, time); parents keyed by state. Only looked up, never iterated.
    let mut parent: FxHashMap<(Cell, u32), (Cell, u32)> = FxHashMap::default();
    // Open list as a bucket queue: one stack of (cell, g) per f − f(start); a step or a wait
    // costs 1 and the heuristic is consistent, so f is whole and never decreases.
    let mut buckets: Vec<Vec<(Cell, u32)>> = vec![vec![(from, 0)]];
    parent.insert((from, start), (from, start));
    let mut expansions = 0usize;
    let mut fi = 0;
    loop {
        while fi < buckets.len() && buckets[fi].is_empty() {
            fi += 1;
        }
        let (c, g) = buckets.get_mut(fi).and_then(Vec::pop)?;
        let t = start + g;
        if c == to && reserved.free_from(c, t) {
            let mut path = vec![c];
            let mut state = (c, t);
            while state.1 > start {
                state = parent[&state];
                path.push(state.0);
            }
            path.reverse();
            return Some(path);
        }
        expansions += 1;
        if expansions > max_expansions {
            return None;
        }
        if g >= max_duration {
            continue;
        }
        let nt = t + 1;
        for n in std::iter::once(c).chain(grid.passable_neighbours(c)) {
            if parent.contains_key(&(n, nt)) {
                continue;
            }
            if !reserved.is_free(n, nt) || (n != c && !reserved.edge_free(c, n, t)) {
                continue;
            }
            let hn = heuristic(n);
            if hn == u32::MAX {
                continue;
            }
            parent.insert((n, nt), (c, t));
            let f = (g + 1 + hn - f0) as usize;
            if f >= buckets.len() {
                buckets.resize_with(f + 1, Vec::new);
            }
            buckets[f].push((n, g + 1));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::{generate, DEFAULT_MAX_CELLS};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    #[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
    fn bfs_and_astar_agree_with_the_pathfinding_crate() {
        // One word per row, and several (with carries between words).
        agree_on(40, 30, 11);
        agree_on(150, 23, 12);
        agree_on(64, 9, 13);
        agree_on(65, 9, 14);
        // One row or one column, exact multiples of 64, a tiny map.
        agree_on(130, 1, 15);
        agree_on(1, 70, 16);
        agree_on(128, 6, 17);
        agree_on(2, 2, 18);
    }

    #[test]
    #[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
    fn distances_agree_with_the_pathfinding_crate() {
        // Maps of one row, one column, and wider ones, obstacles at 30 %; distances from
        // several cells, in both widths (u16 as the motion layer keeps them).
        for (w, h, seed) in [
            (40, 30, 21),
            (1, 50, 22),
            (77, 1, 23),
            (65, 17, 24),
            (2, 2, 25),
        ] {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let grid = generate(w, h, 30.0, DEFAULT_MAX_CELLS, &mut rng).unwrap();
            let (mut wide, mut narrow, mut queue) = (Vec::<u32>::new(), Vec::<u16>::new(), vec![]);
            for from in (0..grid.len() as Cell).step_by(7) {
                distances_into(&grid, from, &mut wide, &mut queue);
                distances_into(&grid, from, &mut narrow, &mut queue);
                let mut oracle = vec![u32::MAX; grid.len()];
                if grid.is_passable(from) {
                    oracle[from as usize] = 0;
                    let all = pathfinding::prelude::dijkstra_all(&from, |&c| {
                        grid.passable_neighbours(c)
                            .map(|n| (n, 1u32))
                            .collect::<Vec<_>>()
                    });
                    for (c, (_, d)) in all {
                        oracle[c as usize] = d;
                    }
                }
                assert_eq!(wide, oracle, "{w}x{h} from {from}");
                let narrowed: Vec<u16> = oracle
                    .iter()
                    .map(|&d| if d == u32::MAX { u16::MAX } else { d as u16 })
                    .collect();
                assert_eq!(narrow, narrowed, "{w}x{h} from {from}");
            }
        }
    }

    /// The path the layered search must give: from the target back, the first neighbour (N,
    /// E, S, W) one step nearer the start, by the queue search's distances.
    fn readback(grid: &Grid, a: Cell, b: Cell) -> Option<Vec<Cell>> {
        let mut planner = TrajectoryPlanner::new(PlannerKind::Bfs, grid.len());
        let dist = planner.distances(grid, a);
        let mut d = dist[b as usize];
        if d == u32::MAX {
            return None;
        }
        let mut path = vec![b];
        let mut c = b;
        while d > 0 {
            c = grid
                .neighbours(c)
                .find(|&n| dist[n as usize] == d - 1)
                .expect("a nearer neighbour");
            path.push(c);
            d -= 1;
        }
        path.reverse();
        Some(path)
    }

    fn agree_on(width: u64, height: u64, seed: u64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let grid = generate(width, height, 30.0, DEFAULT_MAX_CELLS, &mut rng).unwrap();
        let mut bfs = TrajectoryPlanner::new(PlannerKind::Bfs, grid.len());
        let mut astar = TrajectoryPlanner::new(PlannerKind::AStar, grid.len());
        let free: Vec<Cell> = (0..grid.len() as Cell)
            .filter(|&c| grid.is_passable(c))
            .collect();
        for k in 0..200 {
            let (a, b) = (
                free[(k * 37) % free.len()],
                free[(k * 101 + 5) % free.len()],
            );
            let oracle = pathfinding::prelude::bfs(
                &a,
                |&c| grid.passable_neighbours(c).collect::<Vec<_>>(),
                |&c| c == b,
            );
            let p1 = bfs.plan(&grid, a, b);
            let p2 = astar.plan(&grid, a, b);
            let p3 = bfs.plan_with_queue(&grid, a, b);
            assert_eq!(p1, readback(&grid, a, b), "{a} to {b}");
            for p in [&p1, &p2, &p3] {
                assert_eq!(p.as_ref().map(Vec::len), oracle.as_ref().map(Vec::len));
            }
            for p in [p1, p2, p3].into_iter().flatten() {
                assert_eq!((p[0], *p.last().unwrap()), (a, b));
                assert!(p.windows(2).all(|w| grid.manhattan(w[0], w[1]) == 1));
                assert!(p.iter().all(|&c| grid.is_passable(c)));
            }
        }
    }

    #[test]
    fn astar_breaks_ties_last_in_first_out() {
        // On an open grid every monotone path is shortest. The neighbours are pushed N, E, S,
        // W, and the last pushed of the lowest f comes out first: south (S) before east, so
        // A* goes down the first column, then along the last row. (A first-in-first-out
        // order would expand east first; the layered BFS reads its path back from the
        // target, N first, so it goes east first.)
        let grid = Grid::new(4, 4).unwrap();
        let mut astar = TrajectoryPlanner::new(PlannerKind::AStar, grid.len());
        let mut bfs = TrajectoryPlanner::new(PlannerKind::Bfs, grid.len());
        assert_eq!(
            astar.plan(&grid, 0, 15),
            Some(vec![0, 4, 8, 12, 13, 14, 15])
        );
        assert_eq!(bfs.plan(&grid, 0, 15), Some(vec![0, 1, 2, 3, 7, 11, 15]));
    }

    #[test]
    fn unreachable_target_gives_none() {
        let mut grid = Grid::new(3, 3).unwrap();
        for c in [1, 3, 4] {
            grid.set_blocked(c, true);
        }
        let mut p = TrajectoryPlanner::new(PlannerKind::Bfs, grid.len());
        assert_eq!(p.plan(&grid, 0, 8), None);
        assert_eq!(p.distances(&grid, 0)[8], u32::MAX);
        assert_eq!(p.plan(&grid, 0, 0), Some(vec![0]));
    }

    struct Blocked(Vec<(Cell, u32)>);
    impl Reservations for Blocked {
        fn is_free(&self, cell: Cell, t: u32) -> bool {
            !self.0.contains(&(cell, t))
        }
        fn edge_free(&self, _: Cell, _: Cell, _: u32) -> bool {
            true
        }
        fn free_from(&self, cell: Cell, t: u32) -> bool {
            self.0.iter().all(|&(c, u)| c != cell || u < t)
        }
    }

    #[test]
    fn space_time_plan_waits_for_a_reserved_cell() {
        // A 3×1 corridor: the middle cell is taken at time 1, so the robot waits once.
        let grid = Grid::new(3, 1).unwrap();
        let h = |c: Cell| grid.manhattan(c, 2);
        let path = space_time_plan(&grid, &Blocked(vec![(1, 1)]), h, 0, 2, 0, 10, 1000).unwrap();
        assert_eq!(path, vec![0, 0, 1, 2]);
        // The target is taken at time 5: arrival must come after it.
        let path = space_time_plan(&grid, &Blocked(vec![(2, 5)]), h, 0, 2, 0, 10, 1000).unwrap();
        assert_eq!(path.len(), 7);
    }
}
