//! A breadth-first distance field towards one target, the cells' distances in u16: made
//! ([`start_field`]), grown layer by layer as far as the cells read ([`grow`]), repaired after
//! a change of a few cells ([`repair_field`]), and read as it is up to the distance that no
//! change since can alter ([`exact_up_to`]). The distance table ([`super::distances`]) keeps
//! one per robot.

use crate::map::{for_each_neighbour, Cell, Grid};
use crate::planning::Distance;
use crate::stamps::Stamps;

/// The `reach` of a whole field.
pub(super) const COMPLETE: u16 = u16::MAX;

/// A field's distance not found (yet): beyond its reach, or unreachable.
pub(super) const FAR: u16 = u16::MAX;

/// A new field towards `target` in `dist`, before [`grow`]: the target at 0, every other cell
/// [`FAR`]; `queue` holds the target (the layer at distance 0).
pub(super) fn start_field(grid: &Grid, target: Cell, dist: &mut Vec<u16>, queue: &mut Vec<Cell>) {
    dist.clear();
    dist.resize(grid.len(), FAR);
    queue.clear();
    if grid.is_passable(target) {
        dist[target as usize] = 0;
        queue.push(target);
    }
}

/// Layers a field grows past the one that holds the last cell read: a robot pushed one step
/// away from its target reads cells two further than before (on 300 lifelong steps at 10,000
/// robots, 4,828 fields grown again without a margin, 569 with this one).
pub(super) const GROW_MARGIN: u16 = 2;

/// Grow the breadth-first field `dist` layer by layer until every cell of `query` has its
/// distance and [`GROW_MARGIN`] layers more are done (with `whole`, on), or the search runs
/// out of cells ([`COMPLETE`]). On entry `queue` holds the cells
/// at distance `reach` (set, not yet expanded) and every cell within `reach` is set; on return
/// the same holds for the new `reach`. `layer` is scratch space. Returns how many cells it
/// set (its work).
pub(super) fn grow(
    grid: &Grid,
    dist: &mut [u16],
    queue: &mut Vec<Cell>,
    layer: &mut Vec<Cell>,
    reach: &mut u16,
    query: &[Cell],
    whole: bool,
) -> u64 {
    let (w, h) = (grid.width(), grid.height());
    let mut set = 0;
    let beyond = |dist: &[u16], c: Cell| {
        let mut any = false;
        for_each_neighbour(c, w, h, |n| {
            any |= dist[n as usize] == FAR && grid.is_passable(n);
        });
        any
    };
    let mut until = None;
    loop {
        if !whole && until.is_none() && query.iter().all(|&v| dist[v as usize] != FAR) {
            until = Some(reach.saturating_add(GROW_MARGIN));
        }
        if until.is_some_and(|u| *reach >= u) {
            if !queue.iter().any(|&c| beyond(dist, c)) {
                *reach = COMPLETE; // nothing left beyond this layer
            }
            return set;
        }
        if queue.is_empty() {
            *reach = COMPLETE;
            return set;
        }
        let d = *reach + 1;
        layer.clear();
        for &c in queue.iter() {
            for_each_neighbour(c, w, h, |n| {
                let slot = &mut dist[n as usize];
                if *slot == FAR && grid.is_passable(n) {
                    *slot = d;
                    layer.push(n);
                }
            });
        }
        set += layer.len() as u64;
        std::mem::swap(queue, layer);
        *reach = d;
    }
}

/// Breadth-first distances to `target` over the passable cells of `grid`, written into `dist`
/// (the grid is undirected: the distances from the target).
pub(super) fn distances_to(grid: &Grid, target: Cell, dist: &mut Vec<u16>, queue: &mut Vec<Cell>) {
    crate::planning::distances_into(grid, target, dist, queue);
}

/// Scratch of [`repair_field`]: the cells it invalidated and its queues.
#[derive(Debug, Clone, Default)]
pub(super) struct Repair {
    invalid: Stamps,
    /// The cells the last repair invalidated (its work).
    pub(super) cells: Vec<Cell>,
    queue: ByDistance,
}

/// A queue of cells that gives them in increasing distance when the cells pushed after the
/// start are each one further than the cell taken last: the starting cells, sorted, merged with
/// a first-in first-out queue of the later ones (a breadth-first search from many sources at
/// different distances).
#[derive(Debug, Clone, Default)]
pub(super) struct ByDistance {
    sources: Vec<(u16, Cell)>,
    next_source: usize,
    later: Vec<(u16, Cell)>,
    next_later: usize,
}

impl ByDistance {
    fn clear(&mut self) {
        self.sources.clear();
        self.later.clear();
        self.next_source = 0;
        self.next_later = 0;
    }

    /// Sort the starting cells (pushed with `source`) before the first `pop`.
    fn start(&mut self) {
        self.sources.sort_unstable();
    }

    fn source(&mut self, d: u16, c: Cell) {
        self.sources.push((d, c));
    }

    fn push(&mut self, d: u16, c: Cell) {
        self.later.push((d, c));
    }

    fn pop(&mut self) -> Option<(u16, Cell)> {
        let a = self.sources.get(self.next_source);
        let b = self.later.get(self.next_later);
        match (a, b) {
            (Some(&a), Some(&b)) if b.0 < a.0 => {
                self.next_later += 1;
                Some(b)
            }
            (Some(&a), _) => {
                self.next_source += 1;
                Some(a)
            }
            (None, Some(&b)) => {
                self.next_later += 1;
                Some(b)
            }
            (None, None) => None,
        }
    }
}

/// The old distance up to which the breadth-first field `dist`, made before the cells
/// `changed` changed (obstacles added or removed), is still exact: a cell passable now whose
/// old distance is at most that keeps its distance.
///
/// A cell c that was reachable at distance d_c and may now be an obstacle lengthens only
/// distances beyond d_c: a cell at d ≤ d_c has a shortest path through cells nearer than d, so
/// not through c. A freed cell r can shorten only distances beyond e_r + 1, where e_r is one
/// more than the old distance of its nearest neighbour: a path through freed cells reaches the
/// first of them along old cells, so no sooner than e_r.
pub(super) fn exact_up_to(grid: &Grid, dist: &[u16], changed: &[Cell]) -> u16 {
    changed
        .iter()
        .map(|&c| {
            let d = dist[c as usize];
            if d < FAR {
                d
            } else {
                grid.neighbours(c)
                    .map(|n| dist[n as usize])
                    .min()
                    .unwrap_or(FAR)
                    .saturating_add(2)
            }
        })
        .min()
        .unwrap_or(FAR)
}

/// Bring the breadth-first distance field `dist` (towards a target, made on an earlier map, as
/// far as `reach`) up to date on `grid`, where the cells `changed` (obstacles added or removed;
/// repeats allowed, never the target) changed since. The result equals a new search on `grid`
/// within `reach` (the cells of a new distance up to it have it, the others none), while
/// distances stay below the u16 cap.
///
/// 1. Invalidate what the changed cells held up: a changed cell, and, in increasing order of
///    the old distance, every cell whose old distance came only through invalidated cells (no
///    neighbour one closer is left). The cells kept have their old distance along a path of
///    kept cells, all passable now: an upper bound of the new one.
/// 2. Find the invalidated cells' distances again from their kept neighbours, a breadth-first
///    search from them at their distances, which also carries decreases through freed cells
///    into the kept ones, up to `reach` (a distance beyond it comes only from cells beyond it).
pub(super) fn repair_field(
    grid: &Grid,
    dist: &mut [u16],
    reach: u16,
    changed: &[Cell],
    r: &mut Repair,
) {
    r.invalid.clear(grid.len());
    let neighbours = |c: Cell| grid.neighbours(c);
    r.cells.clear();
    r.queue.clear();
    for &c in changed {
        if !r.invalid.is_marked(c) {
            r.invalid.mark(c);
            r.cells.push(c);
            r.queue.source(dist[c as usize], c);
        }
    }
    // 1. Invalidation, in increasing old distance.
    r.queue.start();
    while let Some((d, x)) = r.queue.pop() {
        if d >= FAR - 1 {
            continue; // no cell's distance came through it
        }
        for n in neighbours(x) {
            if r.invalid.is_marked(n) || dist[n as usize] != d + 1 {
                continue;
            }
            let held = neighbours(n)
                .any(|p| !r.invalid.is_marked(p) && dist[p as usize] == d && grid.is_passable(p));
            if !held {
                r.invalid.mark(n);
                r.cells.push(n);
                r.queue.push(d + 1, n);
            }
        }
    }
    // 2. The invalidated cells from their kept neighbours.
    for &x in &r.cells {
        dist[x as usize] = FAR;
    }
    r.queue.clear();
    for &x in &r.cells {
        for u in neighbours(x) {
            let d = dist[u as usize];
            if !r.invalid.is_marked(u) && d < FAR && grid.is_passable(u) {
                r.queue.source(d, u);
            }
        }
    }
    r.queue.start();
    while let Some((d, c)) = r.queue.pop() {
        if d != dist[c as usize] {
            continue;
        }
        let next = d.plus_one();
        for n in neighbours(c) {
            if next < dist[n as usize] && next <= reach && grid.is_passable(n) {
                dist[n as usize] = next;
                r.queue.push(next, n);
            }
        }
    }
}
