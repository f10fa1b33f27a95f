//! Disjoint sets whose representative is always their smallest element, so that a set's id
//! does not depend on the order of the unions (the map's components and the robots'
//! communication groups both number a set by its first member).

/// Disjoint sets over `0..n`, with path halving.
#[derive(Debug, Clone, Default)]
pub(crate) struct MinUnionFind {
    root: Vec<u32>,
}

impl MinUnionFind {
    /// `n` singletons, reusing the buffer.
    pub(crate) fn reset(&mut self, n: usize) {
        self.root.clear();
        self.root.extend(0..n as u32);
    }

    /// The smallest element of `x`'s set.
    pub(crate) fn find(&mut self, mut x: u32) -> u32 {
        while self.root[x as usize] != x {
            let up = self.root[self.root[x as usize] as usize];
            self.root[x as usize] = up;
            x = up;
        }
        x
    }

    /// Join the sets of `a` and `b` (the larger representative goes under the smaller).
    pub(crate) fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        self.root[ra.max(rb) as usize] = ra.min(rb);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_set_is_named_by_its_smallest_element_whatever_the_order() {
        let mut u = MinUnionFind::default();
        u.reset(6);
        u.union(5, 3);
        u.union(3, 4);
        u.union(4, 1);
        for x in [1, 3, 4, 5] {
            assert_eq!(u.find(x), 1);
        }
        assert_eq!((u.find(0), u.find(2)), (0, 2));
        u.reset(2);
        assert_eq!((u.find(0), u.find(1)), (0, 1));
    }
}
