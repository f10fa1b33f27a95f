//! Breadth-first search by layers of bits.
//!
//! Each layer L_d (the cells at distance d from the start) is a bitmap, 64 cells per word.
//! A 4-connected grid is bipartite, so the neighbours of L_d lie on L_{d−1} or L_{d+1}, and
//!
//! L_{d+1} = spread(L_d) ∧ passable ∧ ¬L_{d−1}
//!
//! where spread is the union of L_d shifted one cell N, E, S and W (shifts within and across
//! words, and the rows above and below). No "reached" bitmap is needed: the search keeps the
//! last two layers over the whole map and computes the next one in place of the older one.
//! Each layer is swept only over the rows its predecessor spans (plus one on each side), and
//! every layer is also stored over those rows so that the path can be read back from the
//! target, taking at each step the first neighbour (in the order N, E, S, W) that lies on the
//! layer before. The path is a function of the start's distances alone, so it is the same
//! whatever the sweep covers.
//!
//! Layout of the whole-map bitmaps: one empty row above and below the map; for rows of one
//! word (maps up to 64 wide) the rows follow each other (no carries are needed: the bits past
//! the width are never passable); for rows of several words each row is followed by one empty
//! word, which is also the left neighbour of the next row's first word, and one empty word
//! leads the whole. So the sweep needs no bounds tests and runs over one contiguous range.

use crate::map::{Cell, Grid};

/// The buffers of the search, reused across calls.
#[derive(Debug, Clone, Default)]
pub(super) struct LayeredBfs {
    /// Words per padded row.
    stride: usize,
    /// The passable bits in the padded layout (rows of several words only: one-word rows use
    /// the grid's own bitmap).
    free: Vec<u64>,
    /// The last layer over the whole map (padded), empty outside its band.
    last: Vec<u64>,
    /// The layer before it, likewise; overwritten by the next layer.
    before: Vec<u64>,
    /// The stored layers' rows, one layer after the other, `stride` words per row: the first
    /// `used` words (the buffer keeps its largest length, so it is not filled per search).
    layers: Vec<u64>,
    used: usize,
    /// Per layer: first row, last row, offset in `layers`.
    bands: Vec<Band>,
}

/// Rows `lo..=hi` of a layer, stored at `off` in [`LayeredBfs::layers`].
#[derive(Debug, Clone, Copy)]
struct Band {
    lo: u32,
    hi: u32,
    off: usize,
}

impl LayeredBfs {
    /// Index of word `k` of row `y` in the padded whole-map layout.
    #[inline]
    fn index(&self, y: u32, k: usize) -> usize {
        index(self.stride, y, k)
    }

    /// Whether cell (`x`, `y`) lies on layer `layer` (`stride`: as `self.stride`, a constant
    /// where the caller knows it).
    #[inline]
    fn bit(&self, stride: usize, layer: usize, x: u32, y: u32) -> bool {
        let band = self.bands[layer];
        if y < band.lo || y > band.hi {
            return false;
        }
        let word = self.layers[band.off + (y - band.lo) as usize * stride + x as usize / 64];
        word >> (x % 64) & 1 == 1
    }

    /// Fit the buffers to `grid` (all whole-map layers empty afterwards).
    fn prepare(&mut self, grid: &Grid) {
        let words = grid.row_words();
        let stride = if words == 1 { 1 } else { words + 1 };
        let len = 1 + (grid.height() as usize + 2) * stride + 1;
        if self.stride != stride || self.last.len() != len {
            self.stride = stride;
            self.last = vec![0; len];
            self.before = vec![0; len];
            self.free = if words == 1 { Vec::new() } else { vec![0; len] };
        }
        if words > 1 {
            let bits = grid.passable_bits();
            for (y, row) in bits.chunks_exact(words).enumerate() {
                let at = self.index(y as u32, 0);
                self.free[at..at + words].copy_from_slice(row);
            }
        }
    }

    /// Make `layers` at least `len` words long.
    fn reserve(&mut self, len: usize) {
        if self.layers.len() < len {
            self.layers.resize(len.max(2 * self.layers.len()), 0);
        }
    }

    /// Empty the whole-map rows `lo..=hi` of `last` (`before` when `older`).
    fn clear(&mut self, band: Option<(u32, u32)>, older: bool) {
        if let Some((lo, hi)) = band {
            let (a, b) = (self.index(lo, 0), self.index(hi + 1, 0));
            let target = if older {
                &mut self.before
            } else {
                &mut self.last
            };
            target[a..b].iter_mut().for_each(|w| *w = 0);
        }
    }

    /// A shortest path from `from` to `to` (both passable and distinct), or `None`.
    pub(super) fn search(&mut self, grid: &Grid, from: Cell, to: Cell) -> Option<Vec<Cell>> {
        self.prepare(grid);
        if grid.row_words() == 1 {
            self.run::<true>(grid, from, to)
        } else {
            self.run::<false>(grid, from, to)
        }
    }

    /// [`LayeredBfs::search`] for one-word rows (`ONE`, stride 1) or rows of several words.
    fn run<const ONE: bool>(&mut self, grid: &Grid, from: Cell, to: Cell) -> Option<Vec<Cell>> {
        let (w, h) = (grid.width(), grid.height());
        let stride = if ONE { 1 } else { self.stride };
        let (f, t) = (grid.position(from), grid.position(to));
        let target = (index(stride, t.y, t.x as usize / 64), 1u64 << (t.x % 64));
        self.bands.clear();
        self.reserve(stride);
        self.layers[..stride].iter_mut().for_each(|w| *w = 0);
        self.layers[f.x as usize / 64] = 1 << (f.x % 64);
        self.used = stride;
        let at = index(stride, f.y, f.x as usize / 64);
        self.last[at] = 1 << (f.x % 64);
        self.bands.push(Band {
            lo: f.y,
            hi: f.y,
            off: 0,
        });
        // Rows of `last` and `before` that may hold bits.
        let mut last_rows = Some((f.y, f.y));
        let mut before_rows: Option<(u32, u32)> = None;
        let found = loop {
            let (lo, hi) = last_rows.expect("the last layer is not empty");
            // Sweep the rows next to the last layer, and every row the older layer spans (it
            // is overwritten).
            let (mut nlo, mut nhi) = (lo.saturating_sub(1), (hi + 1).min(h - 1));
            if let Some((blo, bhi)) = before_rows {
                (nlo, nhi) = (nlo.min(blo), nhi.max(bhi));
            }
            let rows = (nhi - nlo + 1) as usize;
            let n = rows * stride;
            let noff = self.used;
            self.reserve(noff + n);
            let start = index(stride, nlo, 0);
            let out = &mut self.layers[noff..noff + n];
            if ONE {
                let free = &grid.passable_bits()[nlo as usize..=nhi as usize];
                sweep_one_word(
                    &self.last[start - 1..start + n + 1],
                    &mut self.before[start..start + n],
                    free,
                    out,
                );
            } else {
                sweep_words(
                    &self.last[start - stride..start + n + stride],
                    &mut self.before[start..start + n],
                    &self.free[start..start + n],
                    out,
                    stride,
                );
            }
            std::mem::swap(&mut self.last, &mut self.before);
            before_rows = last_rows;
            // The rows the new layer really spans (none: the search is over).
            let out = &self.layers[noff..noff + n];
            let is_set = |row: &[u64]| row.iter().any(|&x| x != 0);
            let Some(first) = out.chunks_exact(stride).position(is_set) else {
                last_rows = None;
                break false;
            };
            let end = out
                .chunks_exact(stride)
                .rposition(is_set)
                .expect("the layer is not empty");
            let (tlo, thi) = (nlo + first as u32, nlo + end as u32);
            self.used = noff + (thi - nlo + 1) as usize * stride;
            self.bands.push(Band {
                lo: tlo,
                hi: thi,
                off: noff + first * stride,
            });
            last_rows = Some((tlo, thi));
            if self.last[target.0] & target.1 != 0 {
                break true;
            }
        };
        self.clear(last_rows, false);
        self.clear(before_rows, true);
        if !found {
            return None;
        }
        let last = self.bands.len() - 1;
        let mut path = vec![0; last + 1];
        path[last] = to;
        let (mut x, mut y) = (t.x, t.y);
        for layer in (0..last).rev() {
            let on = |x, y| self.bit(stride, layer, x, y);
            (x, y) = if y > 0 && on(x, y - 1) {
                (x, y - 1)
            } else if x + 1 < w && on(x + 1, y) {
                (x + 1, y)
            } else if y + 1 < h && on(x, y + 1) {
                (x, y + 1)
            } else if x > 0 && on(x - 1, y) {
                (x - 1, y)
            } else {
                unreachable!("every cell of layer d + 1 has a neighbour on layer d")
            };
            path[layer] = grid.cell(x, y);
        }
        Some(path)
    }
}

/// Index of word `k` of row `y` in the padded whole-map layout of `stride` words per row.
#[inline]
fn index(stride: usize, y: u32, k: usize) -> usize {
    1 + (y as usize + 1) * stride + k
}

/// One layer for one-word rows: `last` holds the rows of the sweep with one row on each side,
/// `before` (overwritten with the result), `free` and `out` the rows of the sweep.
#[inline]
fn sweep_one_word(last: &[u64], before: &mut [u64], free: &[u64], out: &mut [u64]) {
    let n = before.len();
    let (up, mid, down) = (&last[..n], &last[1..n + 1], &last[2..n + 2]);
    let (free, out) = (&free[..n], &mut out[..n]);
    for i in 0..n {
        let c = mid[i];
        let new = ((c << 1) | (c >> 1) | up[i] | down[i]) & free[i] & !before[i];
        before[i] = new;
        out[i] = new;
    }
}

/// One layer for rows of several words (padded layout, `stride` words per row): `last` holds
/// the words of the sweep with one row on each side, the others the words of the sweep.
#[inline]
fn sweep_words(last: &[u64], before: &mut [u64], free: &[u64], out: &mut [u64], stride: usize) {
    let n = before.len();
    let (up, mid, down) = (
        &last[..n],
        &last[stride - 1..stride + n + 1],
        &last[2 * stride..2 * stride + n],
    );
    let (free, out) = (&free[..n], &mut out[..n]);
    for i in 0..n {
        let (l, c, r) = (mid[i], mid[i + 1], mid[i + 2]);
        let east = (c << 1) | (l >> 63);
        let west = (c >> 1) | (r << 63);
        let new = (east | west | up[i] | down[i]) & free[i] & !before[i];
        before[i] = new;
        out[i] = new;
    }
}
