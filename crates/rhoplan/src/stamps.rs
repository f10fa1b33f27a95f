//! Per-cell marks of one search that a new search clears in constant time: each cell holds the
//! number of the search that marked it, and a new search takes the next number (the array is
//! zeroed only when the map size changes or the counter wraps). The breadth-first and A*
//! searches, the local repair and the motion layer's field repair keep one between calls, so
//! a search allocates nothing once the map's size is known.

use crate::map::Cell;

/// The marks of the current search over a map's cells.
#[derive(Debug, Clone, Default)]
pub(crate) struct Stamps {
    /// Per cell: the search that marked it last.
    marks: Vec<u32>,
    /// The current search (0: none yet).
    current: u32,
}

impl Stamps {
    /// Start a new search over a map of `cells` cells: no cell is marked.
    pub fn clear(&mut self, cells: usize) {
        if self.marks.len() != cells {
            self.marks = vec![0; cells];
            self.current = 0;
        }
        self.current = self.current.wrapping_add(1);
        if self.current == 0 {
            self.marks.fill(0);
            self.current = 1;
        }
    }

    /// Mark `cell` in the current search.
    #[inline]
    pub fn mark(&mut self, cell: Cell) {
        self.marks[cell as usize] = self.current;
    }

    /// Whether the current search marked `cell`.
    #[inline]
    pub fn is_marked(&self, cell: Cell) -> bool {
        self.marks[cell as usize] == self.current
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_new_search_starts_with_no_cell_marked_also_after_the_counter_wraps() {
        let mut s = Stamps::default();
        s.clear(4);
        s.mark(1);
        assert!(s.is_marked(1) && !s.is_marked(0));
        s.clear(4);
        assert!(!s.is_marked(1));
        // Just before the wrap: a mark of the last number must not survive it.
        s.current = u32::MAX;
        s.mark(2);
        s.clear(4);
        assert!((0..4).all(|c| !s.is_marked(c)), "{:?}", s.marks);
        // A new map size starts afresh.
        s.mark(3);
        s.clear(6);
        assert!((0..6).all(|c| !s.is_marked(c)));
    }
}
