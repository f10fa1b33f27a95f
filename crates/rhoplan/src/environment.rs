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
}

const UNTOUCHED: u8 = 2;
const TELEPORT_TRIES: usize = 64;

impl DynamicEnvironment {
    /// The environment of `grid` whose obstacles at `dynamic` (cells, each an obstacle) move at
    /// rate `change_rate` (ω, %) in `mode`.
    pub fn new(grid: &Grid, dynamic: Vec<Cell>, change_rate: f64, mode: ChangeMode) -> Self {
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
            let to = if teleport {
                None
            } else {
                random_free_neighbour(grid, forbidden, from, fx, fy, rng)
            };
            let to =
                to.or_else(|| random_free_cell(grid, forbidden, rng).map(|c| (c, c % w, c / w)));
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
        let env = DynamicEnvironment::new(&grid, dynamic, rate, mode);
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
            let mut env = DynamicEnvironment::new(&grid, dynamic, rate, ChangeMode::Mixed);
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
        let mut env = DynamicEnvironment::new(&grid, vec![c], 100.0, ChangeMode::Move);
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
        let mut env = DynamicEnvironment::new(&grid, dynamic, 0.04, ChangeMode::Move);
        let forbidden = vec![false; grid.len()];
        let steps = 4000;
        let changes: usize = (0..steps)
            .map(|_| env.step(&mut grid, &forbidden, &mut rng).added.len())
            .sum();
        let share = changes as f64 / steps as f64;
        assert!((0.2..0.3).contains(&share), "share {share}");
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
