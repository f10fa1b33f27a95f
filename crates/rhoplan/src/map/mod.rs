//! The map E: a W×H grid of passable cells (E^P) and obstacles (E^W), 4-connected.
//!
//! Cells are addressed by a flat index [`Cell`] (`y * width + x`); a [`Position`] gives the
//! column `x` and row `y`, origin top-left, as in the MovingAI formats. A robot moves to one of
//! the four neighbours (N, E, S, W) or waits.
//!
//! Reading maps from text (MovingAI `.map` and `.scen`, a plain text grid) lives in
//! [`formats`]; generating a random map of obstacle share α lives in [`generate`].

pub mod formats;

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::union_find::MinUnionFind;

/// A cell of the map, as the flat index `y * width + x`.
pub type Cell = u32;

/// Default limit on the number of cells of a map (W × H), checked before any allocation.
///
/// 2^26 cells (for example 8192 × 8192) take 64 MiB for the grid alone; the per-step buffers
/// of the planners take a few times that. [`Grid::with_limit`] sets another limit.
pub const DEFAULT_MAX_CELLS: u64 = 1 << 26;

/// A cell as column `x` and row `y`, origin top-left (as MovingAI).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Position {
    /// Column, 0 at the left edge.
    pub x: u32,
    /// Row, 0 at the top edge.
    pub y: u32,
}

impl Position {
    /// The position at column `x`, row `y`.
    pub fn new(x: u32, y: u32) -> Self {
        Self { x, y }
    }
}

impl std::fmt::Display for Position {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "({}, {})", self.x, self.y)
    }
}

/// Why a grid cannot be made.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GridError {
    /// Width or height is zero.
    #[error("the map is empty: {width}×{height} (width and height must be at least 1)")]
    Empty {
        /// Requested width.
        width: u64,
        /// Requested height.
        height: u64,
    },
    /// W × H exceeds the cell limit; refused before allocation.
    #[error("the map is too large: {width}×{height} = {cells} cells, the limit is {limit} cells")]
    TooLarge {
        /// Requested width.
        width: u64,
        /// Requested height.
        height: u64,
        /// W × H.
        cells: u64,
        /// The limit in force.
        limit: u64,
    },
    /// The machine could not give the memory for a map within the limit.
    #[error(
        "not enough memory for a {width}×{height} map ({cells} cells); lower the size or max_cells"
    )]
    OutOfMemory {
        /// Requested width.
        width: u64,
        /// Requested height.
        height: u64,
        /// W × H.
        cells: u64,
    },
}

/// The map E: which cells are obstacles.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Grid {
    width: u32,
    height: u32,
    blocked: Vec<bool>,
    obstacles: usize,
    /// Words of 64 bits per row in [`Grid::passable_bits`].
    row_words: usize,
    /// The passable cells as bits, row by row (bit x % 64 of word x / 64 of the row), kept in
    /// step with `blocked` for the bit-parallel breadth-first search.
    passable: Vec<u64>,
}

/// The 4-neighbours of cell `cell`, at column `x` and row `y` of a `width` × `height` grid
/// (row-major), in the fixed order N, E, S, W; `None` where the neighbour is off the grid. For
/// callers that know `x` and `y` already, or that walk a sub-rectangle in its own coordinates.
#[inline]
pub(crate) fn neighbour_slots(
    cell: u32,
    x: u32,
    y: u32,
    width: u32,
    height: u32,
) -> [Option<u32>; 4] {
    [
        (y > 0).then(|| cell - width),
        (x + 1 < width).then(|| cell + 1),
        (y + 1 < height).then(|| cell + width),
        (x > 0).then(|| cell - 1),
    ]
}

/// Call `visit` with each 4-neighbour of cell `cell` of a `width` × `height` grid (row-major),
/// in the order N, E, S, W: [`neighbour_slots`] as four tests, the form of the breadth-first
/// searches' hot loops (through the neighbour array's iterator adapters the growing field
/// search took about twice the instructions).
#[inline(always)]
pub(crate) fn for_each_neighbour(cell: Cell, width: u32, height: u32, mut visit: impl FnMut(Cell)) {
    let (x, y) = (cell % width, cell / width);
    if y > 0 {
        visit(cell - width);
    }
    if x + 1 < width {
        visit(cell + 1);
    }
    if y + 1 < height {
        visit(cell + width);
    }
    if x > 0 {
        visit(cell - 1);
    }
}

impl Grid {
    /// An all-passable grid of `width` × `height` cells, within [`DEFAULT_MAX_CELLS`].
    ///
    /// # Errors
    /// [`GridError::Empty`] for a zero side, [`GridError::TooLarge`] past the limit.
    ///
    /// # Example
    /// ```
    /// let grid = rhoplan::map::Grid::new(4, 3).unwrap();
    /// assert_eq!(grid.len(), 12);
    /// ```
    pub fn new(width: u64, height: u64) -> Result<Self, GridError> {
        Self::with_limit(width, height, DEFAULT_MAX_CELLS)
    }

    /// An all-passable grid with an explicit cell limit (`limit` cells at most).
    ///
    /// # Errors
    /// As [`Grid::new`], with `limit` in place of the default.
    pub fn with_limit(width: u64, height: u64, limit: u64) -> Result<Self, GridError> {
        if width == 0 || height == 0 {
            return Err(GridError::Empty { width, height });
        }
        let cells = width.saturating_mul(height);
        if cells > limit || width > u64::from(u32::MAX) || height > u64::from(u32::MAX) {
            return Err(GridError::TooLarge {
                width,
                height,
                cells,
                limit,
            });
        }
        let row_words = (width as usize).div_ceil(64);
        let refused = || GridError::OutOfMemory {
            width,
            height,
            cells,
        };
        // Ask for the memory first: a limit raised past what the machine has is an error, not
        // an abort.
        let mut blocked = Vec::new();
        blocked
            .try_reserve_exact(cells as usize)
            .map_err(|_| refused())?;
        blocked.resize(cells as usize, false);
        let mut passable = Vec::new();
        passable
            .try_reserve_exact(row_words * height as usize)
            .map_err(|_| refused())?;
        passable.resize(row_words * height as usize, 0u64);
        for row in passable.chunks_mut(row_words) {
            for x in 0..width as usize {
                row[x / 64] |= 1 << (x % 64);
            }
        }
        Ok(Self {
            width: width as u32,
            height: height as u32,
            blocked,
            obstacles: 0,
            row_words,
            passable,
        })
    }

    /// Width W (number of columns).
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height H (number of rows).
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Number of cells, W × H.
    pub fn len(&self) -> usize {
        self.blocked.len()
    }

    /// Always false: a grid has at least one cell.
    pub fn is_empty(&self) -> bool {
        self.blocked.is_empty()
    }

    /// Number of obstacles |E^W|.
    pub fn obstacle_count(&self) -> usize {
        self.obstacles
    }

    /// Whether column `x`, row `y` lies on the map.
    pub fn contains(&self, x: i64, y: i64) -> bool {
        x >= 0 && y >= 0 && x < i64::from(self.width) && y < i64::from(self.height)
    }

    /// The cell at column `x`, row `y` (which must lie on the map).
    pub fn cell(&self, x: u32, y: u32) -> Cell {
        debug_assert!(x < self.width && y < self.height);
        y * self.width + x
    }

    /// The cell at `p`, or `None` off the map.
    pub fn cell_at(&self, p: Position) -> Option<Cell> {
        (p.x < self.width && p.y < self.height).then(|| self.cell(p.x, p.y))
    }

    /// The position (column, row) of `cell`.
    pub fn position(&self, cell: Cell) -> Position {
        Position {
            x: cell % self.width,
            y: cell / self.width,
        }
    }

    /// Whether `cell` is an obstacle (in E^W).
    #[inline]
    pub fn is_blocked(&self, cell: Cell) -> bool {
        self.blocked[cell as usize]
    }

    /// Whether `cell` is passable (in E^P).
    #[inline]
    pub fn is_passable(&self, cell: Cell) -> bool {
        !self.blocked[cell as usize]
    }

    /// Make `cell` an obstacle (`true`) or passable (`false`).
    pub fn set_blocked(&mut self, cell: Cell, blocked: bool) {
        self.set_blocked_at(cell, cell % self.width, cell / self.width, blocked);
    }

    /// [`Grid::set_blocked`] of `cell` at column `x`, row `y` (known to the caller: no division).
    #[inline]
    pub(crate) fn set_blocked_at(&mut self, cell: Cell, x: u32, y: u32, blocked: bool) {
        debug_assert_eq!(cell, self.cell(x, y));
        let slot = &mut self.blocked[cell as usize];
        if *slot != blocked {
            *slot = blocked;
            let (x, y) = (x as usize, y as usize);
            let word = &mut self.passable[y * self.row_words + x / 64];
            if blocked {
                self.obstacles += 1;
                *word &= !(1 << (x % 64));
            } else {
                self.obstacles -= 1;
                *word |= 1 << (x % 64);
            }
        }
    }

    /// Words of 64 bits per row of [`Grid::passable_bits`]: ⌈W / 64⌉.
    pub fn row_words(&self) -> usize {
        self.row_words
    }

    /// The passable cells as a bitmap, [`Grid::row_words`] words per row, row after row; bit
    /// `x % 64` of word `x / 64` of row y is set when cell (x, y) is passable.
    pub fn passable_bits(&self) -> &[u64] {
        &self.passable
    }

    /// The obstacle flags, one per cell in index order.
    pub fn blocked_cells(&self) -> &[bool] {
        &self.blocked
    }

    /// All obstacles in index order.
    pub fn obstacles(&self) -> impl Iterator<Item = Cell> + '_ {
        self.blocked
            .iter()
            .enumerate()
            .filter(|(_, b)| **b)
            .map(|(c, _)| c as Cell)
    }

    /// The on-map 4-neighbours of `cell`, in the fixed order N, E, S, W (passable or not).
    #[inline]
    pub fn neighbours(&self, cell: Cell) -> impl Iterator<Item = Cell> + use<> {
        let (w, h) = (self.width, self.height);
        neighbour_slots(cell, cell % w, cell / w, w, h)
            .into_iter()
            .flatten()
    }

    /// The passable 4-neighbours of `cell`, in the order N, E, S, W.
    #[inline]
    pub fn passable_neighbours(&self, cell: Cell) -> impl Iterator<Item = Cell> + '_ {
        self.neighbours(cell).filter(|&c| self.is_passable(c))
    }

    /// Manhattan distance |dx| + |dy| between two cells.
    pub fn manhattan(&self, a: Cell, b: Cell) -> u32 {
        let (pa, pb) = (self.position(a), self.position(b));
        pa.x.abs_diff(pb.x) + pa.y.abs_diff(pb.y)
    }

    /// Whether two cells are equal or 4-neighbours (a legal move or wait).
    pub fn is_unit_move(&self, a: Cell, b: Cell) -> bool {
        self.manhattan(a, b) <= 1
    }

    /// The 4-connected passable component of every cell, in index order: components are
    /// numbered 0, 1, … in the order of their smallest cell; an obstacle has `u32::MAX`.
    /// Two cells are joined by a path on this map exactly when their labels are equal.
    pub fn component_labels(&self) -> Vec<u32> {
        let mut label = vec![u32::MAX; self.len()];
        let mut queue: Vec<Cell> = Vec::new();
        let mut next = 0;
        for start in 0..self.len() as Cell {
            if self.is_blocked(start) || label[start as usize] != u32::MAX {
                continue;
            }
            label[start as usize] = next;
            queue.clear();
            queue.push(start);
            while let Some(c) = queue.pop() {
                for n in self.passable_neighbours(c) {
                    if label[n as usize] == u32::MAX {
                        label[n as usize] = next;
                        queue.push(n);
                    }
                }
            }
            next += 1;
        }
        label
    }

    /// The cells of the largest 4-connected passable component, in index order.
    ///
    /// Ties between components of equal size go to the one holding the smallest cell index.
    pub fn largest_component(&self) -> Vec<Cell> {
        // Union–find over the runs of passable cells of each row (numbered in index order),
        // a run joined to the runs of the row above that it touches; every root is its
        // component's first run (the later root goes under the earlier), so the component
        // holding the smallest cell has the smallest root, and ties go to it.
        let w = self.width as usize;
        // (row start cell + first column, one past the last column) per run; per row, the
        // range of its runs.
        let mut runs: Vec<(u32, u32)> = Vec::new();
        let mut rows: Vec<(usize, usize)> = Vec::with_capacity(self.height as usize);
        // Runs from the passable bits: a run starts at a passable cell whose west neighbour is
        // not, and ends at one whose east neighbour is not (carries between words).
        let words = self.row_words;
        let mut ends: Vec<u32> = Vec::new();
        for row in self.passable.chunks_exact(words) {
            let first = runs.len();
            ends.clear();
            for k in 0..words {
                let p = row[k];
                let west = (p << 1) | if k > 0 { row[k - 1] >> 63 } else { 0 };
                let east = (p >> 1) | if k + 1 < words { row[k + 1] << 63 } else { 0 };
                let (mut starts, mut stops) = (p & !west, p & !east);
                let base = k as u32 * 64;
                while starts != 0 {
                    runs.push((base + starts.trailing_zeros(), 0));
                    starts &= starts - 1;
                }
                while stops != 0 {
                    ends.push(base + stops.trailing_zeros() + 1);
                    stops &= stops - 1;
                }
            }
            for (run, &end) in runs[first..].iter_mut().zip(&ends) {
                run.1 = end;
            }
            rows.push((first, runs.len()));
        }
        let mut sets = MinUnionFind::default();
        sets.reset(runs.len());
        for pair in rows.windows(2) {
            let ((a, a_end), (b, b_end)) = (pair[0], pair[1]);
            let (mut i, mut j) = (a, b);
            while i < a_end && j < b_end {
                let (up, down) = (runs[i], runs[j]);
                if up.0 < down.1 && down.0 < up.1 {
                    sets.union(i as u32, j as u32);
                }
                // Step past the run that ends first.
                if up.1 <= down.1 {
                    i += 1;
                } else {
                    j += 1;
                }
            }
        }
        let mut size = vec![0u32; runs.len()];
        let root: Vec<u32> = (0..runs.len() as u32).map(|r| sets.find(r)).collect();
        for (r, &top) in root.iter().enumerate() {
            size[top as usize] += runs[r].1 - runs[r].0;
        }
        // The first root of the largest size.
        let mut best: (u32, u32) = (0, 0);
        for (r, &s) in size.iter().enumerate() {
            if s > best.0 {
                best = (s, r as u32);
            }
        }
        let mut cells = Vec::with_capacity(best.0 as usize);
        for (y, &(first, end)) in rows.iter().enumerate() {
            for r in first..end {
                if root[r] == best.1 && best.0 > 0 {
                    let base = (y * w) as Cell;
                    cells.extend(base + runs[r].0..base + runs[r].1);
                }
            }
        }
        cells
    }
}

/// Generate a random map: exactly `round(α/100 × W × H)` obstacles, drawn uniformly without
/// replacement.
///
/// `obstacle_share` is α in percent (0–100). The result is fully determined by `rng`.
///
/// # Errors
/// As [`Grid::with_limit`].
pub fn generate<R: Rng>(
    width: u64,
    height: u64,
    obstacle_share: f64,
    limit: u64,
    rng: &mut R,
) -> Result<Grid, GridError> {
    let mut grid = Grid::with_limit(width, height, limit)?;
    let cells = grid.len();
    let count = ((obstacle_share / 100.0) * cells as f64).round() as usize;
    let count = count.min(cells);
    for c in rand::seq::index::sample(rng, cells, count) {
        grid.set_blocked(c as Cell, true);
    }
    Ok(grid)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn zero_and_huge_sizes_are_refused() {
        assert!(matches!(Grid::new(0, 5), Err(GridError::Empty { .. })));
        assert!(matches!(
            Grid::new(100_000, 100_000),
            Err(GridError::TooLarge { .. })
        ));
        assert!(Grid::with_limit(10, 10, 100).is_ok());
        assert!(Grid::with_limit(10, 11, 100).is_err());
    }

    #[test]
    fn cells_and_positions_round_trip() {
        let g = Grid::new(7, 5).unwrap();
        for c in 0..g.len() as Cell {
            let p = g.position(c);
            assert_eq!(g.cell(p.x, p.y), c);
            assert_eq!(g.cell_at(p), Some(c));
        }
        assert_eq!(g.cell_at(Position::new(7, 0)), None);
    }

    #[test]
    fn neighbours_are_in_bounds_and_ordered() {
        let g = Grid::new(3, 3).unwrap();
        assert_eq!(g.neighbours(0).collect::<Vec<_>>(), vec![1, 3]);
        assert_eq!(g.neighbours(4).collect::<Vec<_>>(), vec![1, 5, 7, 3]);
        assert_eq!(g.neighbours(8).collect::<Vec<_>>(), vec![5, 7]);
    }

    #[test]
    fn obstacle_count_follows_changes() {
        let mut g = Grid::new(4, 4).unwrap();
        g.set_blocked(3, true);
        g.set_blocked(3, true);
        g.set_blocked(5, true);
        assert_eq!(g.obstacle_count(), 2);
        g.set_blocked(3, false);
        assert_eq!(g.obstacle_count(), 1);
        // The bitmap follows: only cell 5 = (1, 1) is clear in its row.
        assert_eq!(g.row_words(), 1);
        assert_eq!(g.passable_bits(), &[0b1111, 0b1101, 0b1111, 0b1111]);
        assert_eq!(g.obstacles().collect::<Vec<_>>(), vec![5]);
    }

    #[test]
    fn largest_component_picks_the_bigger_side() {
        // A wall in column 1 splits a 4×3 grid into a 1-wide and a 2-wide part.
        let mut g = Grid::new(4, 3).unwrap();
        for y in 0..3 {
            let c = g.cell(1, y);
            g.set_blocked(c, true);
        }
        let comp = g.largest_component();
        assert_eq!(comp.len(), 6);
        assert!(comp.iter().all(|&c| g.position(c).x >= 2));
        // A map of obstacles only has no component.
        for c in 0..g.len() as Cell {
            g.set_blocked(c, true);
        }
        assert!(g.largest_component().is_empty());
    }

    /// The largest component from the flood fill of [`Grid::component_labels`] (ties to the
    /// lower label, whose smallest cell comes first).
    fn largest_by_flood(g: &Grid) -> Vec<Cell> {
        let label = g.component_labels();
        let mut size = vec![0usize; g.len() + 1];
        for &l in label.iter().filter(|&&l| l != u32::MAX) {
            size[l as usize] += 1;
        }
        let best = (0..size.len()).rev().max_by_key(|&l| size[l]).unwrap_or(0) as u32;
        (0..g.len() as Cell)
            .filter(|&c| label[c as usize] == best && size[best as usize] > 0)
            .collect()
    }

    #[test]
    fn component_labels_join_exactly_the_cells_a_path_joins() {
        // A wall splits the map; a gap in it joins the halves.
        let mut g = Grid::new(5, 3).unwrap();
        for y in 0..3 {
            g.set_blocked(g.cell(2, y), true);
        }
        let label = g.component_labels();
        assert_eq!(label[g.cell(0, 0) as usize], 0);
        assert_eq!(label[g.cell(4, 2) as usize], 1);
        assert_eq!(label[g.cell(2, 1) as usize], u32::MAX);
        assert_eq!(label[g.cell(1, 2) as usize], label[g.cell(0, 0) as usize]);
        g.set_blocked(g.cell(2, 1), false);
        let label = g.component_labels();
        assert!(label.iter().all(|&l| l == 0 || l == u32::MAX));
        assert_eq!(label[g.cell(2, 1) as usize], 0);
    }

    #[test]
    fn largest_component_matches_a_flood_fill() {
        // One and several words per row (carries), one column, many small components.
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let sizes = [
            (30, 20, 40.0),
            (130, 9, 45.0),
            (1, 40, 30.0),
            (64, 64, 55.0),
        ];
        for (w, h, share) in sizes {
            for _ in 0..20 {
                let g = generate(w, h, share, DEFAULT_MAX_CELLS, &mut rng).unwrap();
                assert_eq!(g.largest_component(), largest_by_flood(&g), "{w}x{h}");
            }
        }
        // Ties go to the component with the smallest cell: three single cells.
        let mut g = Grid::new(5, 1).unwrap();
        g.set_blocked(1, true);
        g.set_blocked(3, true);
        assert_eq!(g.largest_component(), vec![0]);
        // Two equal halves of a 130-wide map split by a wall at column 65: the left one.
        let mut g = Grid::new(131, 2).unwrap();
        g.set_blocked(g.cell(65, 0), true);
        g.set_blocked(g.cell(65, 1), true);
        let left: Vec<Cell> = (0..g.len() as Cell)
            .filter(|&c| g.position(c).x < 65)
            .collect();
        assert_eq!(g.largest_component(), left);
    }

    #[test]
    fn generation_hits_the_share_and_repeats() {
        let mut a = ChaCha8Rng::seed_from_u64(7);
        let mut b = ChaCha8Rng::seed_from_u64(7);
        let ga = generate(50, 50, 25.0, DEFAULT_MAX_CELLS, &mut a).unwrap();
        let gb = generate(50, 50, 25.0, DEFAULT_MAX_CELLS, &mut b).unwrap();
        assert_eq!(ga.obstacle_count(), 625);
        assert_eq!(ga, gb);
    }
}
