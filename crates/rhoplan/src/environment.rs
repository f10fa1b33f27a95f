//! The dynamic environment: ω % of the obstacles change every step (the paper's "dynamic
//! environment change module").
//!
//! At each step m = ω/100 × (dynamic obstacles) obstacles change, the fractional part of m
//! drawn as a Bernoulli trial (ω = 0.04 % of 625 obstacles changes one obstacle with
//! probability 0.25). The m obstacles are drawn without replacement. A changed obstacle, by
//! [`ChangeMode`]:
//! - `move`: steps to a random free 4-neighbour; with none, it teleports;
//! - `teleport`: disappears and reappears on a random free cell;
//! - `mixed`: moves or teleports with probability ½ each.
//!
//! "Free" means passable, not under a robot and not a robot's target: obstacles never appear
//! there. The obstacle count stays constant. Static obstacles (walls of a file map kept in
//! place) never change. An obstacle with no free cell anywhere stays where it is.
//!
//! With `keep_connected` (an option beyond the paper), a changed obstacle also never takes a
//! cell that would cut the passable cells apart: it may take cell c only if the passable
//! 4-neighbours of c (after it left its own cell) stay connected to one another without c, so
//! no change ever splits a connected part of the map and every target stays reachable. A
//! move then draws among the free neighbours that cut nothing (teleporting where none does),
//! a teleport among the free cells that cut nothing. Whether c cuts is decided exactly, by
//! two breadth-first searches grown in turn from two of its neighbours until they meet (c
//! cuts nothing) or one runs out of cells (c would cut its part off): the work is bounded by
//! twice the smaller side.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::map::{Cell, Grid};

/// How a changed obstacle changes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ChangeMode {
    /// Move to a random free 4-neighbour (teleport where there is none).
    #[default]
    Move,
    /// Disappear and reappear on a random free cell of the map.
    Teleport,
    /// Move or teleport, with probability ½ each.
    Mixed,
}

/// The difference between the map before and after one step's change.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct MapChange {
    /// Cells that stopped being obstacles, in index order.
    pub removed: Vec<Cell>,
    /// Cells that became obstacles, in index order.
    pub added: Vec<Cell>,
}

/// The dynamic environment: the movable obstacles and the rate ω.
#[derive(Debug, Clone)]
pub(crate) struct DynamicEnvironment {
    change_rate: f64,
    mode: ChangeMode,
    /// The dynamic obstacles (cell, column, row), in a fixed order (changed in place as they
    /// move).
    dynamic: Vec<(Cell, u32, u32)>,
    /// First state of each cell touched this step and the touched list (for the difference
    /// when there are few changes), or the passable bits before the step (when many).
    before: Vec<u8>,
    touched: Vec<Cell>,
    snapshot: Vec<u64>,
    /// The test of the `keep_connected` rule, or `None` without it.
    cut: Option<CutTest>,
}

const UNTOUCHED: u8 = 2;
const TELEPORT_TRIES: usize = 64;

impl DynamicEnvironment {
    /// The environment of `grid` whose obstacles at `dynamic` (cells, each an obstacle) move at
    /// rate `change_rate` (ω, %) in `mode`; with `keep_connected`, no change cuts the passable
    /// cells apart.
    pub fn new(
        grid: &Grid,
        dynamic: Vec<Cell>,
        change_rate: f64,
        mode: ChangeMode,
        keep_connected: bool,
    ) -> Self {
        debug_assert!(dynamic.iter().all(|&c| grid.is_blocked(c)));
        Self {
            change_rate,
            mode,
            dynamic: dynamic
                .into_iter()
                .map(|c| (c, c % grid.width(), c / grid.width()))
                .collect(),
            before: vec![UNTOUCHED; grid.len()],
            touched: Vec::new(),
            snapshot: Vec::new(),
            cut: keep_connected.then(|| CutTest::new(grid.len())),
        }
    }

    /// Number of dynamic obstacles.
    pub fn dynamic_count(&self) -> usize {
        self.dynamic.len()
    }

    /// Change the map for one step. `forbidden[c]` marks the cells no obstacle may appear on
    /// (robots' cells and targets). Returns the difference.
    pub fn step<R: Rng>(&mut self, grid: &mut Grid, forbidden: &[bool], rng: &mut R) -> MapChange {
        let expected = self.change_rate / 100.0 * self.dynamic.len() as f64;
        let whole = expected.floor();
        let mut m = whole as usize;
        let frac = expected - whole;
        if frac > 0.0 && rng.random_bool(frac.clamp(0.0, 1.0)) {
            m += 1;
        }
        let m = m.min(self.dynamic.len());
        if m == 0 {
            return MapChange::default();
        }
        // The m changed obstacles: a partial Fisher–Yates shuffle of the obstacle order (the
        // first m after the shuffle), without replacement.
        let len = self.dynamic.len();
        for k in 0..m {
            let j = rng.random_range(k..len);
            self.dynamic.swap(k, j);
        }
        // The difference, in index order, is found one of two ways: with few changes for the
        // map's size, from the touched cells (their first state, sorted); else from a copy of
        // the passable bits taken now, compared word by word at the end.
        let sparse = 2 * m * 16 < grid.passable_bits().len();
        if !sparse {
            self.snapshot.clear();
            self.snapshot.extend_from_slice(grid.passable_bits());
        }
        let w = grid.width();
        for i in 0..m {
            let (from, fx, fy) = self.dynamic[i];
            let teleport = match self.mode {
                ChangeMode::Move => false,
                ChangeMode::Teleport => true,
                ChangeMode::Mixed => rng.random_bool(0.5),
            };
            let to = match &mut self.cut {
                None => if teleport {
                    None
                } else {
                    random_free_neighbour(grid, forbidden, from, fx, fy, rng)
                }
                .or_else(|| random_free_cell(grid, forbidden, rng).map(|c| (c, c % w, c / w))),
                Some(cut) => {
                    // The obstacle leaves its cell first: the cells it may take are judged on
                    // the map without it.
                    grid.set_blocked_at(from, fx, fy, false);
                    let to = if teleport {
                        None
                    } else {
                        cut.free_neighbour(grid, forbidden, from, rng)
                    }
                    .or_else(|| cut.free_cell(grid, forbidden, from, rng));
                    grid.set_blocked_at(from, fx, fy, true);
                    to.map(|c| (c, c % w, c / w))
                }
            };
            if let Some((to, tx, ty)) = to {
                if sparse {
                    self.mark(grid, from);
                    self.mark(grid, to);
                }
                grid.set_blocked_at(from, fx, fy, false);
                grid.set_blocked_at(to, tx, ty, true);
                self.dynamic[i] = (to, tx, ty);
            }
        }
        // Each change removes at most one obstacle and adds at most one.
        let mut change = MapChange {
            removed: Vec::with_capacity(m),
            added: Vec::with_capacity(m),
        };
        if sparse {
            self.touched.sort_unstable();
            for &c in &self.touched {
                let before = &mut self.before[c as usize];
                let (was, is) = (*before == 1, grid.is_blocked(c));
                if was && !is {
                    change.removed.push(c);
                } else if !was && is {
                    change.added.push(c);
                }
                *before = UNTOUCHED;
            }
            self.touched.clear();
        } else {
            // Two passes (removed, then added), so that no branch depends on the flips.
            let (before, now) = (&self.snapshot, grid.passable_bits());
            let words = grid.row_words();
            read_flips(before, now, words, w, &mut change.removed, |was, is| {
                is & !was
            });
            read_flips(before, now, words, w, &mut change.added, |was, is| {
                was & !is
            });
        }
        change
    }

    fn mark(&mut self, grid: &Grid, c: Cell) {
        let slot = &mut self.before[c as usize];
        if *slot == UNTOUCHED {
            *slot = u8::from(grid.is_blocked(c));
            self.touched.push(c);
        }
    }
}

/// Push onto `out`, in index order, the cells whose bit is set in `became(before, now)` of
/// two passable bitmaps (`words` words per row, `width` cells).
#[inline]
fn read_flips(
    before: &[u64],
    now: &[u64],
    words: usize,
    width: u32,
    out: &mut Vec<Cell>,
    became: impl Fn(u64, u64) -> u64,
) {
    let rows = before.chunks_exact(words).zip(now.chunks_exact(words));
    for (y, (was, is)) in rows.enumerate() {
        for (k, (&was, &is)) in was.iter().zip(is).enumerate() {
            let mut bits = became(was, is);
            while bits != 0 {
                out.push(y as Cell * width + k as Cell * 64 + bits.trailing_zeros());
                bits &= bits - 1;
            }
        }
    }
}

#[inline]
fn is_free(grid: &Grid, forbidden: &[bool], c: Cell) -> bool {
    grid.is_passable(c) & !forbidden[c as usize]
}

/// A random free neighbour of `from` (at column `x`, row `y`), with its column and row.
fn random_free_neighbour<R: Rng>(
    grid: &Grid,
    forbidden: &[bool],
    from: Cell,
    x: u32,
    y: u32,
    rng: &mut R,
) -> Option<(Cell, u32, u32)> {
    // The free ones of the neighbours N, E, S, W, in that order. Branch-free (which
    // neighbours are free is a coin toss for the predictor): a neighbour off the map is
    // replaced by `from` itself, an obstacle, and every candidate is written, the count
    // advancing only past free ones.
    let (w, h) = (grid.width(), grid.height());
    let candidates = [
        (y > 0, from.wrapping_sub(w), x, y.wrapping_sub(1)),
        (x + 1 < w, from + 1, x + 1, y),
        (y + 1 < h, from + w, x, y + 1),
        (x > 0, from.wrapping_sub(1), x.wrapping_sub(1), y),
    ];
    let mut options = [(0 as Cell, 0, 0); 4];
    let mut k = 0;
    for (on_map, n, nx, ny) in candidates {
        let n = if on_map { n } else { from };
        options[k] = (n, nx, ny);
        k += usize::from(is_free(grid, forbidden, n));
    }
    (k > 0).then(|| options[rng.random_range(0..k)])
}

fn random_free_cell<R: Rng>(grid: &Grid, forbidden: &[bool], rng: &mut R) -> Option<Cell> {
    let len = grid.len();
    for _ in 0..TELEPORT_TRIES {
        let c = rng.random_range(0..len) as Cell;
        if is_free(grid, forbidden, c) {
            return Some(c);
        }
    }
    // A crowded map: draw among all free cells.
    let free = (0..len as Cell)
        .filter(|&c| is_free(grid, forbidden, c))
        .count();
    if free == 0 {
        return None;
    }
    let pick = rng.random_range(0..free);
    (0..len as Cell)
        .filter(|&c| is_free(grid, forbidden, c))
        .nth(pick)
}

/// The `keep_connected` rule: the exact test of whether an obstacle on a passable cell c cuts
/// the passable cells apart, and the draws of cells that cut nothing. Its scratch (visit
/// stamps and the two queues) is kept between calls.
#[derive(Debug, Clone)]
struct CutTest {
    /// Per cell, the stamp of the search that reached it (two stamps per test).
    seen: Vec<u32>,
    stamp: u32,
    from_a: Vec<Cell>,
    from_b: Vec<Cell>,
}

impl CutTest {
    fn new(cells: usize) -> Self {
        Self {
            seen: vec![0; cells],
            stamp: 0,
            from_a: Vec::new(),
            from_b: Vec::new(),
        }
    }

    /// Whether the passable 4-neighbours of the passable cell `c` stay connected to one
    /// another through passable cells other than `c`.
    fn keeps_connected(&mut self, grid: &Grid, c: Cell) -> bool {
        let mut around = [0 as Cell; 4];
        let mut k = 0;
        for n in grid.passable_neighbours(c) {
            around[k] = n;
            k += 1;
        }
        (1..k).all(|j| self.joined(grid, c, around[0], around[j]))
    }

    /// Whether `a` and `b` are connected through passable cells other than `c`: two
    /// breadth-first searches, one from each, grown one cell at a time in turn until one
    /// reaches a cell of the other (connected) or runs out of cells (not).
    fn joined(&mut self, grid: &Grid, c: Cell, a: Cell, b: Cell) -> bool {
        if self.stamp >= u32::MAX - 2 {
            self.seen.fill(0);
            self.stamp = 0;
        }
        let (mark_a, mark_b) = (self.stamp + 1, self.stamp + 2);
        self.stamp += 2;
        self.seen[a as usize] = mark_a;
        self.seen[b as usize] = mark_b;
        self.from_a.clear();
        self.from_b.clear();
        self.from_a.push(a);
        self.from_b.push(b);
        let (mut next_a, mut next_b) = (0, 0);
        loop {
            for (queue, next, own, other) in [
                (&mut self.from_a, &mut next_a, mark_a, mark_b),
                (&mut self.from_b, &mut next_b, mark_b, mark_a),
            ] {
                let Some(&cell) = queue.get(*next) else {
                    return false;
                };
                *next += 1;
                for n in grid.passable_neighbours(cell) {
                    if n == c {
                        continue;
                    }
                    let seen = &mut self.seen[n as usize];
                    if *seen == other {
                        return true;
                    }
                    if *seen != own {
                        *seen = own;
                        queue.push(n);
                    }
                }
            }
        }
    }

    /// A free neighbour of `from` (passable, the obstacle having left `from`) that cuts
    /// nothing, drawn uniformly among those that do not.
    fn free_neighbour<R: Rng>(
        &mut self,
        grid: &Grid,
        forbidden: &[bool],
        from: Cell,
        rng: &mut R,
    ) -> Option<Cell> {
        let mut options = [0 as Cell; 4];
        let mut k = 0;
        for n in grid.passable_neighbours(from) {
            if !forbidden[n as usize] {
                options[k] = n;
                k += 1;
            }
        }
        self.draw_connected(grid, &mut options[..k], rng)
    }

    /// A free cell other than `from` that cuts nothing, drawn uniformly: [`TELEPORT_TRIES`]
    /// rejection tries, then a draw without replacement among all free cells.
    fn free_cell<R: Rng>(
        &mut self,
        grid: &Grid,
        forbidden: &[bool],
        from: Cell,
        rng: &mut R,
    ) -> Option<Cell> {
        let len = grid.len();
        let fits = |c: Cell| c != from && is_free(grid, forbidden, c);
        for _ in 0..TELEPORT_TRIES {
            let c = rng.random_range(0..len) as Cell;
            if fits(c) && self.keeps_connected(grid, c) {
                return Some(c);
            }
        }
        let mut free: Vec<Cell> = (0..len as Cell).filter(|&c| fits(c)).collect();
        self.draw_connected(grid, &mut free, rng)
    }

    /// One of `cells` that cuts nothing, drawn uniformly among those that do not: draws
    /// without replacement (the drawn cell's place taken by the last one left) until one
    /// cuts nothing. `cells` is reordered.
    fn draw_connected<R: Rng>(
        &mut self,
        grid: &Grid,
        cells: &mut [Cell],
        rng: &mut R,
    ) -> Option<Cell> {
        let mut k = cells.len();
        while k > 0 {
            let j = rng.random_range(0..k);
            if self.keeps_connected(grid, cells[j]) {
                return Some(cells[j]);
            }
            k -= 1;
            cells.swap(j, k);
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::{generate, DEFAULT_MAX_CELLS};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn setup(rate: f64, mode: ChangeMode) -> (Grid, DynamicEnvironment, Vec<bool>) {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let grid = generate(30, 30, 25.0, DEFAULT_MAX_CELLS, &mut rng).unwrap();
        let dynamic: Vec<Cell> = grid.obstacles().collect();
        let env = DynamicEnvironment::new(&grid, dynamic, rate, mode, false);
        let mut forbidden = vec![false; grid.len()];
        for c in (0..grid.len() as Cell)
            .filter(|&c| grid.is_passable(c))
            .step_by(7)
        {
            forbidden[c as usize] = true;
        }
        (grid, env, forbidden)
    }

    #[test]
    fn count_is_constant_and_forbidden_cells_stay_free() {
        for mode in [ChangeMode::Move, ChangeMode::Teleport, ChangeMode::Mixed] {
            let (mut grid, mut env, forbidden) = setup(20.0, mode);
            let count = grid.obstacle_count();
            let mut rng = ChaCha8Rng::seed_from_u64(9);
            for _ in 0..50 {
                let before = grid.clone();
                let change = env.step(&mut grid, &forbidden, &mut rng);
                assert_eq!(grid.obstacle_count(), count);
                assert_eq!(change.added.len(), change.removed.len());
                for &c in &change.added {
                    assert!(!forbidden[c as usize]);
                    assert!(!before.is_blocked(c) && grid.is_blocked(c));
                }
                for &c in &change.removed {
                    assert!(before.is_blocked(c) && !grid.is_blocked(c));
                }
                let diff = (0..grid.len() as Cell)
                    .filter(|&c| before.is_blocked(c) != grid.is_blocked(c))
                    .count();
                assert_eq!(diff, change.added.len() + change.removed.len());
            }
        }
    }

    #[test]
    fn difference_is_exact_and_in_index_order() {
        // Few changes on a large map (the touched cells are sorted) and many (read off bits).
        for (side, rate) in [(200, 0.05), (200, 30.0), (70, 2.0)] {
            let mut rng = ChaCha8Rng::seed_from_u64(4);
            let mut grid = generate(side, side, 25.0, DEFAULT_MAX_CELLS, &mut rng).unwrap();
            let dynamic: Vec<Cell> = grid.obstacles().collect();
            let mut env = DynamicEnvironment::new(&grid, dynamic, rate, ChangeMode::Mixed, false);
            let forbidden = vec![false; grid.len()];
            for _ in 0..20 {
                let before = grid.clone();
                let change = env.step(&mut grid, &forbidden, &mut rng);
                let cells = 0..grid.len() as Cell;
                let added: Vec<Cell> = cells
                    .clone()
                    .filter(|&c| !before.is_blocked(c) && grid.is_blocked(c))
                    .collect();
                let removed: Vec<Cell> = cells
                    .filter(|&c| before.is_blocked(c) && !grid.is_blocked(c))
                    .collect();
                assert_eq!((change.added, change.removed), (added, removed));
            }
        }
    }

    #[test]
    fn move_mode_moves_to_neighbours_when_it_can() {
        let mut grid = Grid::new(5, 5).unwrap();
        let c = grid.cell(2, 2);
        grid.set_blocked(c, true);
        let mut env = DynamicEnvironment::new(&grid, vec![c], 100.0, ChangeMode::Move, false);
        let forbidden = vec![false; grid.len()];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let change = env.step(&mut grid, &forbidden, &mut rng);
        assert_eq!(change.removed, vec![c]);
        assert_eq!(grid.manhattan(change.added[0], c), 1);
    }

    #[test]
    fn fractional_rate_is_a_bernoulli_draw() {
        // 0.04 % of 625 obstacles: one change with probability 0.25.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut grid = generate(50, 50, 25.0, DEFAULT_MAX_CELLS, &mut rng).unwrap();
        let dynamic: Vec<Cell> = grid.obstacles().collect();
        assert_eq!(dynamic.len(), 625);
        let mut env = DynamicEnvironment::new(&grid, dynamic, 0.04, ChangeMode::Move, false);
        let forbidden = vec![false; grid.len()];
        let steps = 4000;
        let changes: usize = (0..steps)
            .map(|_| env.step(&mut grid, &forbidden, &mut rng).added.len())
            .sum();
        let share = changes as f64 / steps as f64;
        assert!((0.2..0.3).contains(&share), "share {share}");
    }

    /// A warehouse floor: 2×4 shelf blocks with one-cell aisles between them, in a ring of
    /// free cells.
    fn aisles(blocks_x: u32, blocks_y: u32) -> Grid {
        let (w, h) = (2 + blocks_x * 5, 2 + blocks_y * 3);
        let mut grid = Grid::new(u64::from(w), u64::from(h)).unwrap();
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                if (x - 1) % 5 != 4 && (y - 1) % 3 != 2 {
                    let c = grid.cell(x, y);
                    grid.set_blocked(c, true);
                }
            }
        }
        grid
    }

    /// The label of each passable cell's 4-connected part (`u32::MAX` on obstacles), by a
    /// plain breadth-first search.
    fn parts(grid: &Grid) -> Vec<u32> {
        let mut label = vec![u32::MAX; grid.len()];
        let mut next = 0;
        for s in 0..grid.len() as Cell {
            if grid.is_blocked(s) || label[s as usize] != u32::MAX {
                continue;
            }
            label[s as usize] = next;
            let mut queue = std::collections::VecDeque::from([s]);
            while let Some(c) = queue.pop_front() {
                for n in grid.neighbours(c) {
                    if grid.is_passable(n) && label[n as usize] == u32::MAX {
                        label[n as usize] = next;
                        queue.push_back(n);
                    }
                }
            }
            next += 1;
        }
        label
    }

    /// Number of steps in which a part of the map was cut in two: two cells passable before
    /// and after the step, connected before, are not connected after.
    fn steps_that_cut(keep_connected: bool, mode: ChangeMode, rate: f64) -> usize {
        let mut grid = aisles(6, 6);
        let dynamic: Vec<Cell> = grid.obstacles().collect();
        let count = grid.obstacle_count();
        let mut env = DynamicEnvironment::new(&grid, dynamic, rate, mode, keep_connected);
        let mut forbidden = vec![false; grid.len()];
        for c in (0..grid.len() as Cell)
            .filter(|&c| grid.is_passable(c))
            .step_by(11)
        {
            forbidden[c as usize] = true;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let mut cuts = 0;
        for _ in 0..150 {
            let before = parts(&grid);
            let change = env.step(&mut grid, &forbidden, &mut rng);
            assert_eq!(grid.obstacle_count(), count);
            assert!(change.added.iter().all(|&c| !forbidden[c as usize]));
            let after = parts(&grid);
            // Each part before must lie in one part after.
            let mut image = vec![u32::MAX; grid.len()];
            let split = (0..grid.len()).any(|c| {
                let (b, a) = (before[c], after[c]);
                if b == u32::MAX || a == u32::MAX {
                    return false;
                }
                let seen = &mut image[b as usize];
                let split = *seen != u32::MAX && *seen != a;
                *seen = a;
                split
            });
            cuts += usize::from(split);
        }
        cuts
    }

    #[test]
    #[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
    fn keep_connected_never_cuts_the_map() {
        for mode in [ChangeMode::Move, ChangeMode::Teleport, ChangeMode::Mixed] {
            for rate in [2.0, 20.0] {
                assert_eq!(steps_that_cut(true, mode, rate), 0, "{mode:?} at {rate} %");
                // Without the rule the same floor is cut: the check can fail.
                assert!(
                    steps_that_cut(false, mode, rate) > 0,
                    "{mode:?} at {rate} %"
                );
            }
        }
    }

    #[test]
    fn keep_connected_still_changes_obstacles() {
        // The rule refuses cells, not changes: a changed obstacle finds a cell that cuts
        // nothing (here, the ring around the floor or a block's own neighbours), so the
        // change count is that of the free rule.
        let mut grid = aisles(4, 4);
        let dynamic: Vec<Cell> = grid.obstacles().collect();
        let m = dynamic.len();
        let mut env = DynamicEnvironment::new(&grid, dynamic, 10.0, ChangeMode::Move, true);
        let forbidden = vec![false; grid.len()];
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let moved: usize = (0..50)
            .map(|_| env.step(&mut grid, &forbidden, &mut rng).added.len())
            .sum();
        // 10 % of m obstacles a step; a few land where another left in the same step.
        let expected = m as f64 * 0.1 * 50.0;
        assert!(moved as f64 > 0.9 * expected, "{moved} of {expected}");
    }

    #[test]
    fn a_cut_cell_is_refused_and_a_loop_cell_taken() {
        // A 1-wide corridor: blocking its middle cuts it; on a ring it does not.
        let mut corridor = Grid::new(5, 3).unwrap();
        for x in 0..5 {
            for y in [0, 2] {
                let c = corridor.cell(x, y);
                corridor.set_blocked(c, true);
            }
        }
        let mut cut = CutTest::new(corridor.len());
        assert!(!cut.keeps_connected(&corridor, corridor.cell(2, 1)));
        // Its end cells are dead ends: taking one cuts nothing.
        assert!(cut.keeps_connected(&corridor, corridor.cell(0, 1)));
        let mut ring = Grid::new(3, 3).unwrap();
        let centre = ring.cell(1, 1);
        ring.set_blocked(centre, true);
        for c in 0..ring.len() as Cell {
            if c != centre {
                assert!(cut.keeps_connected(&ring, c), "ring cell {c}");
            }
        }
    }

    #[test]
    fn zero_rate_changes_nothing() {
        let (mut grid, mut env, forbidden) = setup(0.0, ChangeMode::Mixed);
        let before = grid.clone();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for _ in 0..10 {
            assert_eq!(
                env.step(&mut grid, &forbidden, &mut rng),
                MapChange::default()
            );
        }
        assert_eq!(grid, before);
    }
}
