//! Safe-interval path planning (SIPP; Phillips and Likhachev, "SIPP: safe interval path planning
//! for dynamic environments", ICRA 2011): space-time A* whose states are a cell and one of its
//! safe intervals (a maximal stretch of times no other robot holds it), each reached as early as
//! possible, so that waiting adds no states.
//!
//! It plans one robot around the others' paths in the reservation table
//! ([`SpaceTimeIndex`]), seen through a [`View`]: every robot but the one planned, up to the
//! end of a time window. Past the window nothing is reserved: the robot's path goes on along
//! its shortest way (a windowed plan, as in rolling-horizon planning; the joint planners keep
//! the window's stretch free of conflicts and repair the rest as the window reaches it). The
//! heuristic is the robot's breadth-first distance to its target on the map, exact where no
//! robot is in the way, so the tail past the window is read off it.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::map::{Cell, Grid};
use crate::mapf::planner::steps;
use crate::reservations::SpaceTimeIndex;

/// The reservation table as one robot sees it while it is planned: the other robots' visits
/// and parked paths, at times up to `until` only.
#[derive(Debug, Clone, Copy)]
pub(crate) struct View<'a> {
    /// The table.
    pub index: &'a SpaceTimeIndex,
    /// The robot planned: its own entries are not in its way.
    pub robot: u32,
    /// The last time whose reservations count (`u32::MAX`: every time, the whole plan).
    pub until: u32,
}

impl View<'_> {
    /// Whether visit `e` of the table is in the way.
    #[inline]
    fn counts(&self, e: (u32, u32)) -> bool {
        e.1 != self.robot && e.0 <= self.until
    }

    /// The first time from which another robot stays on `cell` for ever (`u32::MAX`: none
    /// within the window).
    #[inline]
    fn parked_from(&self, cell: Cell) -> u32 {
        self.index
            .parked(cell)
            .iter()
            .filter(|&&(r, from)| r != self.robot && from <= self.until)
            .map(|&(_, from)| from)
            .min()
            .unwrap_or(u32::MAX)
    }

    /// The first visit at or after index `i` of `cell`'s visits at time `t` or later that is
    /// in the way: its time and index (`u32::MAX` and the list's length where none is).
    #[inline]
    fn next_busy(&self, visits: &[(u32, u32)], mut i: usize, t: u32) -> (u32, usize) {
        while i < visits.len() {
            let e = visits[i];
            if e.0 >= t && self.counts(e) {
                return (e.0, i);
            }
            if e.0 > self.until {
                break;
            }
            i += 1;
        }
        (u32::MAX, visits.len())
    }

    /// Whether robot `other` is on `cell` at time `t` (in the way of the robot planned).
    fn holds(&self, other: u32, cell: Cell, t: u32) -> bool {
        if other == self.robot || t > self.until {
            return false;
        }
        let visits = self.index.visits(cell);
        let i = visits.partition_point(|&(u, _)| u < t);
        visits[i..]
            .iter()
            .take_while(|&&(u, _)| u == t)
            .any(|&(_, r)| r == other)
            || self
                .index
                .parked(cell)
                .iter()
                .any(|&(r, from)| r == other && from <= t)
    }

    /// Whether a move from `a` at `t - 1` to `b` at `t` swaps cells with no robot in the way.
    pub fn edge_free(&self, a: Cell, b: Cell, t: u32) -> bool {
        if a == b || t == 0 {
            return true;
        }
        let visits = self.index.visits(b);
        let i = visits.partition_point(|&(u, _)| u < t - 1);
        !visits[i..]
            .iter()
            .take_while(|&&(u, _)| u == t - 1)
            .any(|&(u, r)| self.counts((u, r)) && self.holds(r, a, t))
    }

    /// Whether `cell` is in no one's way at time `t`.
    pub fn is_free(&self, cell: Cell, t: u32) -> bool {
        let visits = self.index.visits(cell);
        let i = visits.partition_point(|&(u, _)| u < t);
        self.next_busy(visits, i, t).0 != t && self.parked_from(cell) > t
    }

    /// The first time from which `cell` stays free for ever, or `None` where another robot
    /// parks there within the window.
    pub fn free_for_ever_from(&self, cell: Cell) -> Option<u32> {
        if self.parked_from(cell) != u32::MAX {
            return None;
        }
        Some(
            self.index
                .visits(cell)
                .iter()
                .filter(|&&e| self.counts(e))
                .map(|&(u, _)| u + 1)
                .max()
                .unwrap_or(0),
        )
    }

    /// The safe interval of `cell` that holds free time `t`, given `i`, an index of its visits
    /// before which every visit in the way is earlier than `t` and from which every one is at
    /// `t` or later: its first and last time (`u32::MAX`: free for ever).
    /// `parked` is [`View::parked_from`] of the cell.
    fn interval(&self, visits: &[(u32, u32)], parked: u32, i: usize, t: u32) -> (u32, u32) {
        let first = visits[..i]
            .iter()
            .rev()
            .find(|&&e| e.0 < t && self.counts(e))
            .map_or(0, |&(u, _)| u + 1);
        // The next time in the way is later than t, which is free.
        let next = self.next_busy(visits, i, t).0.min(parked);
        let last = if next == u32::MAX { u32::MAX } else { next - 1 };
        (first, last)
    }
}

/// A SIPP state: a cell and the first time of one of its safe intervals.
type State = (Cell, u32);

/// Per SIPP state reached: its earliest arrival and the state before it.
type Arrivals = rustc_hash::FxHashMap<State, (u32, State)>;

/// Moving obstacles that hold cells of the map `h` is measured on
/// ([`crate::mapf::planner::Planner::obstacles_changed`]): when they are expected to have
/// left, and the robot's distances on the map as it is (`u16::MAX`: unreachable).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Obstacles<'a> {
    /// The time by which the obstacles are expected to have left.
    pub leave: u32,
    /// The robot's distances to its target on the map as it is.
    pub now: &'a [u16],
}

/// What one search is asked.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Query<'a> {
    /// The robot's cell at `start`.
    pub from: Cell,
    /// Its target.
    pub to: Cell,
    /// The time it leaves from.
    pub start: u32,
    /// It must arrive (and be able to stay) by this time.
    pub deadline: u32,
    /// The search gives up after this many expansions.
    pub max_expansions: usize,
    /// Where `h` is measured on a map with cells that moving obstacles hold for now: the
    /// obstacles. The robot may then also wait where it is until the window's end and go
    /// on along `h`; a way past the window that crosses an obstacle now counts as arriving
    /// later by the wait there (from when it would come there until the obstacles leave),
    /// or where the way round on the map as it is arrives sooner, goes round. So waiting
    /// for an obstacle to leave is weighed against the detour.
    pub obstacles: Option<Obstacles<'a>>,
}

/// The interval key of the state "waited on its cell until the window's end"
/// ([`Query::obstacles`]).
const WAITED: u32 = u32::MAX;

/// What a search found, with the work it did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Found {
    /// The cells at times `start, start + 1, …`, the target last (`None`: no path).
    pub cells: Option<Vec<Cell>>,
    /// The states expanded.
    pub expansions: usize,
}

/// A search's open list entry: f, the later arrival first, the order of insertion, the state.
type Open = std::cmp::Reverse<(u32, std::cmp::Reverse<u32>, u64, State)>;

/// The states whose memory [`Scratch`] keeps for the next search.
const SCRATCH_STATES: usize = 1 << 14;

/// The memory of a search, kept between searches (a repair of a few hundred states spent a
/// good part of its time growing a new map and heap).
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch {
    best: Arrivals,
    open: BinaryHeap<Open>,
}

/// [`sipp_in`] with memory of its own.
#[cfg(test)]
pub(crate) fn sipp(view: &View, grid: &Grid, h: impl Fn(Cell) -> u32, query: Query) -> Found {
    sipp_in(&mut Scratch::default(), view, grid, h, query)
}

/// Plan one robot by SIPP around `view` on `grid`: the earliest arrival on `query.to` from
/// which it can stay there for ever (within the window), by `query.deadline`; where the window
/// ends first, the earliest arrival of a path that leaves the window's last time from some
/// cell and goes on along the shortest way (`h` read downhill). `h` is the robot's
/// breadth-first distance to its target on `grid` (`u32::MAX`: unreachable).
/// `scratch` is the search's memory.
pub(crate) fn sipp_in(
    scratch: &mut Scratch,
    view: &View,
    grid: &Grid,
    h: impl Fn(Cell) -> u32,
    query: Query,
) -> Found {
    let Query {
        from,
        to,
        start,
        deadline,
        max_expansions,
        obstacles,
    } = query;
    // The states past the window whose way on was found to cross an obstacle, their f
    // raised once: whether they go round it (on the map as it is) or wait for it.
    let mut delayed: rustc_hash::FxHashMap<State, bool> = Default::default();
    let none = |expansions| Found {
        cells: None,
        expansions,
    };
    // The robot cannot stay on its target before the last robot in the way has passed there:
    // no arrival is earlier, so f is at least that time too. Without this bound a robot whose
    // target is passed late searched every state of lower f first (in a crowd, most of them).
    let ready = match view.free_for_ever_from(to) {
        Some(t) if t.max(start) <= deadline && view.is_free(from, start) => t,
        _ => return none(0),
    };
    if h(from) == u32::MAX {
        return none(0);
    }
    let Scratch { best, open } = scratch;
    // Clearing a map costs its capacity: one grown by a long search is let go.
    if best.capacity() > SCRATCH_STATES {
        *best = Arrivals::default();
        *open = BinaryHeap::new();
    }
    best.clear();
    // Open: f, then the later arrival first (deeper), then the order of insertion.
    open.clear();
    let first_of = |cell: Cell, t: u32| {
        if !view.index.is_busy(cell) {
            return (0, u32::MAX);
        }
        let visits = view.index.visits(cell);
        let i = visits.partition_point(|&(u, _)| u < t);
        view.interval(visits, view.parked_from(cell), i, t)
    };
    let start_state = (from, first_of(from, start).0);
    best.insert(start_state, (start, start_state));
    open.push(Reverse((
        h(from).saturating_add(start).max(ready),
        Reverse(start),
        0u64,
        start_state,
    )));
    let mut pushed = 1u64;
    let mut expansions = 0usize;
    while let Some(Reverse((f, Reverse(g), _, state))) = open.pop() {
        if best[&state].0 < g {
            continue;
        }
        let (c, _) = state;
        let (_, last) = first_of(c, g);
        // Past the window nothing is reserved: the rest of the way is the shortest one.
        if (c == to && last == u32::MAX) || g > view.until {
            let mut cells = reconstruct(best, state, start, g);
            let ob = obstacles.filter(|_| g > view.until);
            let now = |x: Cell| steps(ob.map_or(u16::MAX, |o| o.now[x as usize]));
            match (ob, delayed.get(&state)) {
                (Some(o), None) => {
                    follow_downhill(grid, &h, &mut cells);
                    let wait = obstacle_wait(&cells, start, g, o.leave, |x| grid.is_blocked(x));
                    if wait > 0 {
                        let (through, round) = (f.saturating_add(wait), g.saturating_add(now(c)));
                        delayed.insert(state, round <= through);
                        let f = through.min(round).max(ready);
                        open.push(Reverse((f, Reverse(g), pushed, state)));
                        pushed += 1;
                        continue;
                    }
                }
                (Some(_), Some(true)) => follow_downhill(grid, &now, &mut cells),
                _ => follow_downhill(grid, &h, &mut cells),
            }
            return Found {
                cells: Some(cells),
                expansions,
            };
        }
        expansions += 1;
        if expansions > max_expansions {
            return none(expansions);
        }
        // Wait on c until the window's end, then go on along the shortest way.
        if obstacles.is_some() && last > view.until {
            let (u, key) = (view.until + 1, (c, WAITED));
            let f = u.saturating_add(h(c));
            if f <= deadline && !best.contains_key(&key) {
                best.insert(key, (u, state));
                open.push(Reverse((f.max(ready), Reverse(u), pushed, key)));
                pushed += 1;
            }
        }
        // Leave c at any time from g to its interval's end: into each safe interval of a
        // neighbour that opens by then, as early as the edge allows.
        let hi = last.saturating_add(1).min(deadline);
        for n in grid.passable_neighbours(c) {
            let hn = h(n);
            if hn == u32::MAX {
                continue;
            }
            if !view.index.is_busy(n) {
                // No robot is ever on n: one safe interval, from 0 on, entered at g + 1.
                let u = g + 1;
                let key = (n, 0);
                if u <= hi
                    && u.saturating_add(hn) <= deadline
                    && best.get(&key).is_none_or(|&(b, _)| u < b)
                {
                    best.insert(key, (u, state));
                    let f = u.saturating_add(hn).max(ready);
                    open.push(Reverse((f, Reverse(u), pushed, key)));
                    pushed += 1;
                }
                continue;
            }
            // n's safe intervals from time g + 1 on, walked along its visits (sorted by
            // time): `i` is the first visit at or after `t`.
            let visits = view.index.visits(n);
            let parked = view.parked_from(n);
            let mut t = g + 1;
            let mut i = visits.partition_point(|&(u, _)| u < t);
            while t <= hi {
                // The first free time from t; none once a robot parks on n.
                loop {
                    let (busy, j) = view.next_busy(visits, i, t);
                    if busy != t {
                        break;
                    }
                    t += 1;
                    i = j + 1;
                }
                if t >= parked {
                    break;
                }
                let free = t;
                if free > hi || free.saturating_add(hn) > deadline {
                    break;
                }
                // Every visit from `i` on that is in the way is at `free` or later.
                let (first, end) = view.interval(visits, parked, i, free);
                let end_here = end.min(hi);
                // Only at the interval's first time can the robot there come into c (a swap):
                // a robot on n just before, if it is on c then.
                let mut u = free;
                if free > 0 && first == free {
                    let before = &visits[..i];
                    let swap = before
                        .iter()
                        .rev()
                        .take_while(|&&(v, _)| v + 1 >= free)
                        .filter(|&&e| e.0 + 1 == free && view.counts(e))
                        .any(|&(_, r)| view.holds(r, c, free));
                    if swap {
                        u += 1;
                    }
                }
                if u <= end_here {
                    let key = (n, first);
                    if best.get(&key).is_none_or(|&(b, _)| u < b) {
                        best.insert(key, (u, state));
                        let f = u.saturating_add(hn).max(ready);
                        open.push(Reverse((f, Reverse(u), pushed, key)));
                        pushed += 1;
                    }
                }
                if end == u32::MAX {
                    break;
                }
                t = end + 2;
                while i < visits.len() && visits[i].0 < t {
                    i += 1;
                }
            }
        }
    }
    none(expansions)
}

/// The wait for a moving obstacle on the way past the window of a path of `cells` at times
/// `start, start + 1, …`: where a cell from time `from` on is blocked now (`blocked`), the
/// time from when the path comes there to `leave`, when the obstacles are expected to have
/// left (0 where it comes later or no cell is blocked).
pub(crate) fn obstacle_wait(
    cells: &[Cell],
    start: u32,
    from: u32,
    leave: u32,
    blocked: impl Fn(Cell) -> bool,
) -> u32 {
    let skip = from.saturating_sub(start) as usize;
    cells
        .iter()
        .skip(skip)
        .position(|&x| blocked(x))
        .map_or(0, |i| leave.saturating_sub(from.max(start) + i as u32))
}

/// The cells at times `start` … `g` of the SIPP path that reaches `state` at `g`.
fn reconstruct(best: &Arrivals, mut state: State, start: u32, g: u32) -> Vec<Cell> {
    let mut cells = vec![0; (g - start) as usize + 1];
    let mut arrival = g;
    let mut fill_to = (g - start) as usize;
    loop {
        let (_, parent) = best[&state];
        // The robot is on state's cell from its arrival until the next state's arrival.
        for slot in &mut cells[(arrival - start) as usize..=fill_to] {
            *slot = state.0;
        }
        if arrival == start {
            return cells;
        }
        fill_to = (arrival - start) as usize - 1;
        state = parent;
        arrival = best[&state].0;
    }
}

/// Extend `cells` from its last cell along the shortest way to the target: to a neighbour one
/// closer by `h` (the first in N, E, S, W order) until `h` is 0. The way is `h`'s: on the map
/// its distances were measured on, which may hold cells that are obstacles now (moving
/// obstacles that may leave; the window's end repairs the path when it reaches them).
fn follow_downhill(grid: &Grid, h: &impl Fn(Cell) -> u32, cells: &mut Vec<Cell>) {
    let mut c = *cells.last().expect("a path holds its first cell");
    while h(c) > 0 && h(c) != u32::MAX {
        let d = h(c);
        match grid.neighbours(c).find(|&n| h(n) == d - 1) {
            Some(n) => {
                cells.push(n);
                c = n;
            }
            None => break,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::joint_plan::{joint_plan, JointPlanSettings};
    use crate::map::{generate, DEFAULT_MAX_CELLS};
    use crate::path::Path;
    use crate::planning::{distances_into, space_time_plan, Reservations};
    use rand::seq::SliceRandom;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// A random map and a joint plan of 12 robots on it; robot 0 left out of the table.
    fn around_a_joint_plan(seed: u64) -> (Grid, SpaceTimeIndex, Cell, Cell, Vec<u32>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let grid = generate(10, 10, 20.0, DEFAULT_MAX_CELLS, &mut rng).unwrap();
        let mut cells = grid.largest_component();
        cells.shuffle(&mut rng);
        let n = 12.min(cells.len() / 2);
        let (starts, targets) = (&cells[..n], &cells[n..2 * n]);
        let settings = JointPlanSettings {
            refine: 0,
            neighbourhood: 4,
            max_duration: 200,
        };
        let (paths, _) = joint_plan(&grid, starts, targets, settings, &mut rng);
        let mut index = SpaceTimeIndex::empty(grid.len(), n);
        for (k, p) in paths.into_iter().enumerate().skip(1) {
            if let Some(p) = p {
                index.set_path(k as u32, Path::new(0, p));
            }
        }
        let mut field = Vec::new();
        distances_into::<u32>(&grid, targets[0], &mut field, &mut Vec::new());
        (grid, index, starts[0], targets[0], field)
    }

    fn query(from: Cell, to: Cell) -> Query<'static> {
        Query {
            from,
            to,
            start: 0,
            deadline: 60,
            max_expansions: 1 << 20,
            obstacles: None,
        }
    }

    #[test]
    fn safe_interval_search_arrives_when_space_time_astar_does() {
        // Around random joint plans, SIPP's arrival is space-time A*'s (both are earliest),
        // and its path keeps clear of every reservation.
        let mut found = 0;
        for seed in 0..40 {
            let (grid, index, from, to, field) = around_a_joint_plan(seed);
            let h = |c: Cell| field[c as usize];
            let view = View {
                index: &index,
                robot: 0,
                until: u32::MAX,
            };
            let a = sipp(&view, &grid, h, query(from, to)).cells;
            let others = index.without(0);
            let b = space_time_plan(&grid, &others, h, from, to, 0, 60, 1 << 20);
            assert_eq!(
                a.as_ref().map(Vec::len),
                b.as_ref().map(Vec::len),
                "seed {seed}"
            );
            if let Some(p) = a {
                found += 1;
                for t in 0..p.len() {
                    assert!(others.is_free(p[t], t as u32), "seed {seed}, time {t}");
                    if t > 0 {
                        assert!(
                            others.edge_free(p[t - 1], p[t], t as u32 - 1),
                            "seed {seed}"
                        );
                    }
                }
                assert!(others.free_from(*p.last().unwrap(), p.len() as u32 - 1));
            }
        }
        assert!(found > 30, "{found} of 40 found a path");
    }

    #[test]
    fn a_windowed_plan_keeps_clear_inside_its_window_and_goes_the_shortest_way_after() {
        // With reservations seen up to time W only, the path is free of them up to W, from
        // then on a shortest way (each step one closer), and it arrives no later than the
        // whole plan's and no sooner than the shortest distance.
        let mut windowed = 0;
        for seed in 0..40 {
            let (grid, index, from, to, field) = around_a_joint_plan(seed);
            let h = |c: Cell| field[c as usize];
            let whole = View {
                index: &index,
                robot: 0,
                until: u32::MAX,
            };
            let full = sipp(&whole, &grid, h, query(from, to)).cells;
            for w in [0, 1, 3, 6] {
                let view = View { until: w, ..whole };
                let Some(p) = sipp(&view, &grid, h, query(from, to)).cells else {
                    continue;
                };
                let others = index.without(0);
                let arrival = p.len() as u32 - 1;
                assert!(arrival >= field[from as usize], "seed {seed}");
                if let Some(full) = &full {
                    assert!(p.len() <= full.len(), "seed {seed}, W = {w}");
                }
                assert_eq!((p[0], *p.last().unwrap()), (from, to));
                for t in 1..p.len() {
                    let (a, b) = (p[t - 1], p[t]);
                    assert!(a == b || grid.is_unit_move(a, b));
                    let t = t as u32;
                    if t <= w {
                        assert!(others.is_free(b, t), "seed {seed}, W = {w}, time {t}");
                        assert!(others.edge_free(a, b, t - 1), "seed {seed}");
                    } else if t > w + 1 {
                        assert_eq!(field[b as usize] + 1, field[a as usize], "seed {seed}");
                    }
                }
                windowed += 1;
            }
        }
        assert!(windowed > 120, "{windowed} windowed paths of 160");
    }

    /// A corridor from (0, 6) to (9, 6) whose cell (4, 6) a moving obstacle holds, beside a
    /// detour of 21 steps over the top; the map, the distances on it with the obstacle's cell
    /// passable and as it is, the ends and the obstacle's cell.
    fn a_corridor_held_by_an_obstacle() -> (Grid, Vec<u32>, Vec<u16>, Cell, Cell, Cell) {
        let mut rows = vec!["..........".to_string()];
        rows.extend((0..5).map(|_| ".########.".to_string()));
        rows.push("..........".to_string());
        let mut grid = crate::map::formats::parse_text_grid(&rows.join("\n"), DEFAULT_MAX_CELLS)
            .expect("a map");
        let (from, to, held) = (grid.cell(0, 6), grid.cell(9, 6), grid.cell(4, 6));
        let mut field = Vec::new();
        distances_into::<u32>(&grid, to, &mut field, &mut Vec::new());
        grid.set_blocked(held, true);
        let mut now = Vec::new();
        distances_into::<u16>(&grid, to, &mut now, &mut Vec::new());
        (grid, field, now, from, to, held)
    }

    #[test]
    fn a_robot_waits_for_an_obstacle_that_leaves_soon_and_detours_round_one_that_stays() {
        let (grid, field, now, from, to, held) = a_corridor_held_by_an_obstacle();
        let index = SpaceTimeIndex::empty(grid.len(), 1);
        let view = View {
            index: &index,
            robot: 0,
            until: 4,
        };
        let h = |c: Cell| field[c as usize];
        let plan = |leave: u32| {
            let q = Query {
                obstacles: Some(Obstacles { leave, now: &now }),
                ..query(from, to)
            };
            sipp(&view, &grid, h, q).cells.expect("a path")
        };
        // Leaving at 8: the robot waits in the corridor to the window's end and goes on
        // through it, there at 8 and home at 13 (the window's end repairs the path if the
        // obstacle is still there).
        let soon = plan(8);
        assert_eq!(soon.iter().position(|&c| c == held), Some(8), "{soon:?}");
        assert_eq!(soon.len(), 14, "{soon:?}");
        // Staying for 100 steps: the detour (21 steps) is shorter than the wait.
        let late = plan(100);
        assert!(!late.contains(&held), "{late:?}");
        assert_eq!(late.len(), 22, "{late:?}");
    }

    #[test]
    fn the_wait_for_an_obstacle_counts_from_when_the_path_comes_there() {
        let cells = [10, 11, 12, 13, 14];
        let blocked = |c: Cell| c == 13;
        // The path comes to cell 13 at time 3 + 3 = 6: from 6 to 9.
        assert_eq!(obstacle_wait(&cells, 3, 4, 9, blocked), 3);
        // Coming there after the obstacle has left, or from a time after the cell: none.
        assert_eq!(obstacle_wait(&cells, 3, 4, 5, blocked), 0);
        assert_eq!(obstacle_wait(&cells, 3, 7, 20, blocked), 0);
        assert_eq!(obstacle_wait(&cells, 3, 4, 9, |_| false), 0);
    }
}
