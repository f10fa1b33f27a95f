//! The path L_k of a robot in time: `cells[i]` is the robot's cell at absolute time
//! `start + i`. A robot whose path has ended stays on its last cell for ever.

use crate::map::Cell;

/// A robot's planned path, anchored in absolute time.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Path {
    start: u32,
    cells: Vec<Cell>,
}

impl Path {
    /// The path whose first cell is at time `start`. `cells` must not be empty.
    pub fn new(start: u32, cells: Vec<Cell>) -> Self {
        assert!(!cells.is_empty(), "a path holds at least its first cell");
        Self { start, cells }
    }

    /// A robot standing on `cell` from time `start` on.
    pub fn stay(start: u32, cell: Cell) -> Self {
        Self::new(start, vec![cell])
    }

    /// The time of the first cell.
    pub fn start(&self) -> u32 {
        self.start
    }

    /// The time of the last cell: from then on the robot stays there.
    pub fn end(&self) -> u32 {
        self.start + self.cells.len() as u32 - 1
    }

    /// The cells, first at [`Path::start`].
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    /// The last cell (the target, where the path reaches it).
    pub fn last(&self) -> Cell {
        *self.cells.last().expect("a path is never empty")
    }

    /// The robot's cell at time `t` (its first cell before the start, its last after the end).
    #[inline]
    pub fn at(&self, t: u32) -> Cell {
        let i = t.saturating_sub(self.start) as usize;
        self.cells[i.min(self.cells.len() - 1)]
    }

    /// The cells from time `now` to the end (at least one).
    pub fn remaining(&self, now: u32) -> &[Cell] {
        let i = (now.saturating_sub(self.start) as usize).min(self.cells.len() - 1);
        &self.cells[i..]
    }

    /// The path from `now` on only: drops the cells before `now` (memory stays bounded).
    pub fn rebase(&mut self, now: u32) {
        if now > self.start {
            let drop = ((now - self.start) as usize).min(self.cells.len() - 1);
            self.cells.drain(..drop);
            // A path that has ended is its last cell from now on.
            self.start = now;
        }
    }

    /// Replace the stretch of times `a..=b` by `stretch` (cells at times `a, a + 1, …`); the
    /// cells after `b` follow, shifted by `stretch.len() − (b − a + 1)`.
    pub fn splice(&mut self, a: u32, b: u32, stretch: &[Cell]) {
        debug_assert!(a >= self.start && a <= b);
        let end = self.end();
        let ia = (a - self.start) as usize;
        let ib = (b.min(end) - self.start) as usize;
        self.cells.splice(ia..=ib, stretch.iter().copied());
    }

    /// Hold the robot on its cell of time `now` for one more step (a wait inserted at `now`).
    pub fn wait_at(&mut self, now: u32) {
        self.rebase(now);
        let c = self.at(now);
        self.cells.insert(0, c);
    }

    /// Whether any cell of times `now + 1 ..= now + steps` satisfies `blocked` (`usize::MAX`
    /// steps: the whole remaining path).
    pub fn crosses(&self, now: u32, steps: usize, mut blocked: impl FnMut(Cell) -> bool) -> bool {
        self.remaining(now)
            .iter()
            .skip(1)
            .take(steps)
            .any(|&c| blocked(c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn at_clamps_to_both_ends() {
        let p = Path::new(3, vec![10, 11, 12]);
        assert_eq!(
            (p.at(0), p.at(3), p.at(4), p.at(5), p.at(99)),
            (10, 10, 11, 12, 12)
        );
        assert_eq!(p.end(), 5);
        assert_eq!(p.remaining(4), &[11, 12]);
        assert_eq!(p.remaining(50), &[12]);
    }

    #[test]
    fn splice_shifts_the_rest() {
        let mut p = Path::new(0, vec![0, 1, 2, 3, 4]);
        p.splice(1, 2, &[1, 1, 7, 2]);
        assert_eq!(p.cells(), &[0, 1, 1, 7, 2, 3, 4]);
        assert_eq!(p.end(), 6);
    }

    #[test]
    fn wait_and_rebase() {
        let mut p = Path::new(0, vec![0, 1, 2]);
        p.wait_at(1);
        assert_eq!((p.start(), p.cells()), (1, &[1, 1, 2][..]));
        p.rebase(9);
        assert_eq!((p.start(), p.cells()), (9, &[2][..]));
        assert!(!p.crosses(9, usize::MAX, |_| true));
        let q = Path::new(0, vec![0, 1, 2]);
        assert!(q.crosses(0, usize::MAX, |c| c == 2));
        assert!(!q.crosses(0, 1, |c| c == 2));
        assert!(q.crosses(0, 2, |c| c == 2));
        assert!(!q.crosses(0, usize::MAX, |c| c == 0));
    }
}
