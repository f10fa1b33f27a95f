//! The distance table: per robot, the breadth-first distances from its target over the
//! current map (a field), the one store of distances the planners share — the motion layers'
//! PIBT, LaCAM's search, SIPP's heuristic and the refinement's walks.
//!
//! A field is `cells × 2` bytes (u16; distances from 65,534 up count as equal). It is made only
//! when a robot needs it, and brought up to date only when the map has changed since (or the
//! target did). The search of a new field stops two layers past the first whole layer that
//! holds every cell read ([`grow`](super::field::grow): on the 10,000-robot warehouse about 39 % of the cells on
//! average), and goes on from there when a cell beyond is read on the same map; a caller that
//! reads everywhere (a search's heuristic) asks for the whole field
//! ([`DistanceTable::complete`]). An out-of-date field is repaired rather than made again
//! where few cells changed since it was made ([`repair_field`](super::field::repair_field): the distances that the
//! changed cells held up are invalidated and found again from their neighbours, the exact
//! breadth-first distances on the current map either way), and read as it is where no change
//! since can alter the distances of the cells read ([`exact_up_to`](super::field::exact_up_to)). The fields together stay
//! within a byte budget: beyond it, the field used least recently is dropped and made again
//! when next needed (the same field: only time is spent).

use super::field::{
    distances_to, exact_up_to, grow, repair_field, start_field, Repair, COMPLETE, FAR,
};
use crate::map::{Cell, Grid};

/// The bytes the kept distance fields may take together (768 MiB): beyond it, the field used
/// least recently is dropped and made again when next needed (the same field: only time is
/// spent). At 10,000 robots on the 340×164 warehouse (55,760 cells, 111.5 KB a field) that is
/// 7,221 fields.
pub const FIELD_BUDGET: usize = 768 << 20;

/// A field [`DistanceTable::prefetch`] makes: its request, robot and target, the search's
/// distances and reach, and the cells it set.
struct Ahead {
    request: usize,
    robot: usize,
    target: Cell,
    dist: Vec<u16>,
    reach: u16,
    set: u64,
}

/// How many map versions of changes the table keeps: a field older than that is made again.
const CHANGE_LOG: usize = 64;

/// Per robot: a breadth-first distance field from its target, kept while the map is unchanged
/// and repaired after a small change, the fields together within a byte budget (least recently
/// used dropped first).
#[derive(Debug, Clone)]
pub(crate) struct DistanceTable {
    fields: Vec<Option<Field>>,
    queue: Vec<Cell>,
    /// The map's changed cells of the last [`CHANGE_LOG`] versions (version, cells), oldest
    /// first.
    log: std::collections::VecDeque<(u64, Vec<Cell>)>,
    /// The changed cells since a field's version, gathered from `log`.
    since: Vec<Cell>,
    /// The next layer of a growing field (scratch).
    layer: Vec<Cell>,
    repair: Repair,
    /// How many fields were computed (a measure of the layer's work).
    computed: u64,
    /// How many out-of-date fields were repaired instead.
    repaired: u64,
    /// How many out-of-date fields were read as they were (exact at the cells read).
    kept: u64,
    /// The cells gone over so far to bring out-of-date fields up to date (repaired, or made
    /// again after the map or the target changed or the budget dropped the field), in cells.
    work: u64,
    /// Per robot: whether a field of it was ever made.
    made: Vec<bool>,
    /// How many fields of the current map were grown further (a cell beyond their reach read).
    grown: u64,
    /// The bytes the fields may take.
    budget: usize,
    /// Fields kept now, and a use counter (for the least recently used).
    live: usize,
    clock: u64,
    /// Counts the map's changes: a field of an older version is out of date.
    version: u64,
}

impl Default for DistanceTable {
    fn default() -> Self {
        Self::with_budget(FIELD_BUDGET)
    }
}

#[derive(Debug, Clone)]
struct Field {
    target: Cell,
    /// The map version the field was computed on.
    version: u64,
    /// The use counter at its last use.
    used: u64,
    /// Every cell within this distance of the target has its distance in `dist`, the cells
    /// beyond have none yet ([`COMPLETE`]: the whole field).
    reach: u16,
    /// Whether every distance was below the u16 cap when it was made (the map had fewer free
    /// cells than the cap), so that a repair may start from it.
    exact: bool,
    dist: Vec<u16>,
}

impl DistanceTable {
    /// The byte budget of the fields kept.
    pub fn budget(&self) -> usize {
        self.budget
    }

    /// Fields kept within `budget` bytes (at least one field).
    pub fn with_budget(budget: usize) -> Self {
        Self {
            fields: Vec::new(),
            queue: Vec::new(),
            log: std::collections::VecDeque::new(),
            since: Vec::new(),
            layer: Vec::new(),
            repair: Repair::default(),
            computed: 0,
            repaired: 0,
            kept: 0,
            work: 0,
            made: Vec::new(),
            grown: 0,
            budget,
            live: 0,
            clock: 0,
            version: 0,
        }
    }

    /// The map changed in the cells `changed` (obstacles added and removed): fields made
    /// before are out of date.
    pub fn map_changed(&mut self, changed: impl Iterator<Item = Cell>) {
        self.version += 1;
        let version = self.version;
        let mut cells = if self.log.len() == CHANGE_LOG {
            self.log.pop_front().map(|(_, c)| c).unwrap_or_default()
        } else {
            Vec::new()
        };
        cells.clear();
        cells.extend(changed);
        self.log.push_back((version, cells));
    }

    /// The cells changed since `version` into `self.since`, if the log holds them all and they
    /// are few enough for a repair to beat a new search (at most a 32nd of the map).
    fn changed_since(&mut self, version: u64, cells: usize) -> bool {
        let Some(&(first, _)) = self.log.front() else {
            return false;
        };
        if version + 1 < first {
            return false;
        }
        self.since.clear();
        for (v, changed) in &self.log {
            if *v > version {
                self.since.extend_from_slice(changed);
                if self.since.len() > cells / 32 {
                    return false;
                }
            }
        }
        true
    }

    /// Robot `robot`'s field towards `target` on `grid` (whose version is `version`), exact
    /// at least at the cells `query`: the kept one if it is of that target and version (grown
    /// further if it does not reach a cell of `query` yet), or if no cell changed since is
    /// near enough to the target to alter the distances of `query` ([`exact_up_to`]); the kept
    /// one repaired if only a few cells changed since; else a new breadth-first search, as far
    /// as `query` needs.
    pub fn field(&mut self, grid: &Grid, robot: usize, target: Cell, query: &[Cell]) -> &[u16] {
        self.field_of(grid, robot, target, query, false)
    }

    /// Robot `robot`'s whole field towards `target` on `grid`: every cell's distance (for a
    /// search that reads anywhere, as a heuristic does).
    pub fn complete(&mut self, grid: &Grid, robot: usize, target: Cell) -> &[u16] {
        self.field_of(grid, robot, target, &[], true)
    }

    /// Robot `robot`'s field as kept now, if it is of `target` and the current map and whole
    /// (as [`DistanceTable::complete`] left it).
    pub fn kept_complete(&self, robot: usize, target: Cell) -> Option<&[u16]> {
        self.fields.get(robot)?.as_ref().and_then(|f| {
            (f.target == target && f.version == self.version && f.reach == COMPLETE)
                .then_some(f.dist.as_slice())
        })
    }

    /// [`DistanceTable::field`], or with `whole` [`DistanceTable::complete`].
    fn field_of(
        &mut self,
        grid: &Grid,
        robot: usize,
        target: Cell,
        query: &[Cell],
        whole: bool,
    ) -> &[u16] {
        let version = self.version;
        if self.fields.len() <= robot {
            self.fields.resize(robot + 1, None);
            self.made.resize(robot + 1, false);
        }
        self.clock += 1;
        let clock = self.clock;
        let fresh =
            matches!(&self.fields[robot], Some(f) if f.target == target && f.version == version);
        let stale = match &self.fields[robot] {
            Some(f) if !fresh && f.target == target => Some(f.version),
            _ => None,
        };
        // Distances below the u16 cap are exact, so a repair gives the search's field, and a
        // field may stop growing at a layer (beyond the cap, layers would merge).
        // (A distance is below the number of free cells.)
        let free = grid.len() - grid.obstacle_count();
        let repairable = free < usize::from(u16::MAX - 1);
        let exact = matches!(&self.fields[robot], Some(f) if f.exact);
        let mut remake = !fresh;
        if let Some(old) =
            stale.filter(|&v| repairable && exact && self.changed_since(v, grid.len()))
        {
            if let Some(f) = &mut self.fields[robot] {
                let bound = exact_up_to(grid, &f.dist, &self.since).min(f.reach);
                if !whole && query.iter().all(|&v| f.dist[v as usize] <= bound) {
                    // Exact where it is read: kept as it is, the changes stay pending.
                    self.kept += 1;
                    remake = false;
                } else {
                    repair_field(grid, &mut f.dist, f.reach, &self.since, &mut self.repair);
                    f.version = version;
                    self.repaired += 1;
                    // Each invalidated cell is read with its neighbours twice.
                    self.work += (self.since.len() + 8 * self.repair.cells.len()) as u64;
                    remake = false;
                }
            }
            debug_assert!(old < version);
        }
        if remake {
            let mut dist = match self.fields[robot].take() {
                Some(f) => f.dist,
                None => {
                    let cap = (self.budget / (grid.len().max(1) * 2)).max(1);
                    if self.live >= cap {
                        self.evict()
                    } else {
                        self.live += 1;
                        Vec::new()
                    }
                }
            };
            let reach = if repairable {
                start_field(grid, target, &mut dist, &mut self.queue);
                let mut reach = 0;
                grow(
                    grid,
                    &mut dist,
                    &mut self.queue,
                    &mut self.layer,
                    &mut reach,
                    query,
                    whole,
                );
                reach
            } else {
                distances_to(grid, target, &mut dist, &mut self.queue);
                COMPLETE
            };
            self.computed += 1;
            // Counted unless it is the robot's first field (on a map that never changes, a
            // search made once).
            if std::mem::replace(&mut self.made[robot], true) {
                self.work += grid.len() as u64;
            }
            self.fields[robot] = Some(Field {
                target,
                version,
                used: clock,
                reach,
                exact: repairable,
                dist,
            });
        }
        if let Some(f) = self.fields[robot].as_mut().filter(|f| {
            f.version == version
                && f.reach != COMPLETE
                && (whole || query.iter().any(|&v| f.dist[v as usize] == FAR))
        }) {
            // Of this map (kept or repaired), but not that far yet: on from its last layer.
            self.queue.clear();
            self.queue
                .extend((0..f.dist.len() as Cell).filter(|&c| f.dist[c as usize] == f.reach));
            grow(
                grid,
                &mut f.dist,
                &mut self.queue,
                &mut self.layer,
                &mut f.reach,
                query,
                whole,
            );
            self.grown += 1;
        }
        match &mut self.fields[robot] {
            Some(f) => {
                f.used = clock;
                &f.dist
            }
            None => unreachable!("the field was just made"),
        }
    }

    /// Make ahead, on every thread of the pool, the fields that [`DistanceTable::field`] would
    /// have to search anew for the requests `(robot, target)` (in increasing robot order, each
    /// robot once), each read at the cells `query(k)`: those of a robot with no field yet or a
    /// field of another target (a field of the same target is kept, grown or repaired by
    /// `field`, as before). Each is the same breadth-first search `field` makes, so the
    /// fields, the counters and every later answer are those of the same calls without this
    /// one, whatever the number of threads.
    ///
    /// The searches stop once they have set `budget` cells together (a new buffer counting a
    /// quarter of the map's cells more), counted after each `batch` of requests (so the same
    /// requests are served on any machine and any number of threads); the robots of the
    /// requests left over are pushed to `deferred`, and the caller decides what they do
    /// without a field this step. Nothing is made ahead, and
    /// nothing deferred, where the new fields would not all fit in the byte budget beside the
    /// kept ones (`field` then drops the least recently used, in the order of its calls), nor
    /// where the map has too many free cells for a field that stops at a layer.
    pub fn prefetch<'q>(
        &mut self,
        grid: &Grid,
        requests: &[(usize, Cell)],
        query: impl Fn(usize) -> &'q [Cell] + Sync,
        (budget, batch): (u64, usize),
        deferred: &mut Vec<usize>,
    ) {
        use rayon::prelude::*;
        let free = grid.len() - grid.obstacle_count();
        if free >= usize::from(u16::MAX - 1) {
            return;
        }
        debug_assert!(requests.windows(2).all(|w| w[0].0 < w[1].0));
        let mut wanted = Vec::new();
        let mut growing = 0;
        for (k, &(robot, target)) in requests.iter().enumerate() {
            if self.fields.len() <= robot {
                self.fields.resize(robot + 1, None);
                self.made.resize(robot + 1, false);
            }
            match &self.fields[robot] {
                Some(f) if f.target == target => continue,
                Some(_) => {}
                None => growing += 1,
            }
            wanted.push((k, robot, target));
        }
        let cap = (self.budget / (grid.len().max(1) * 2)).max(1);
        if wanted.is_empty() || self.live + growing > cap {
            return;
        }
        let mut spent = 0;
        let mut batches = wanted.chunks(batch.max(1));
        for batch in batches.by_ref() {
            let mut jobs: Vec<Ahead> = batch
                .iter()
                .map(|&(request, robot, target)| {
                    let dist = match self.fields[robot].take() {
                        Some(f) => f.dist,
                        None => {
                            // A new buffer's first writes are the system's page faults: a
                            // quarter of its cells counted as work (measured on brc202d).
                            self.live += 1;
                            spent += grid.len() as u64 / 4;
                            Vec::new()
                        }
                    };
                    Ahead {
                        request,
                        robot,
                        target,
                        dist,
                        reach: 0,
                        set: 0,
                    }
                })
                .collect();
            jobs.par_iter_mut().for_each_init(
                || (Vec::new(), Vec::new()),
                |(queue, layer), j| {
                    start_field(grid, j.target, &mut j.dist, queue);
                    let cells = query(j.request);
                    j.set = grow(grid, &mut j.dist, queue, layer, &mut j.reach, cells, false);
                },
            );
            for Ahead {
                robot,
                target,
                dist,
                reach,
                set,
                ..
            } in jobs
            {
                spent += set;
                self.clock += 1;
                self.computed += 1;
                if std::mem::replace(&mut self.made[robot], true) {
                    self.work += grid.len() as u64;
                }
                self.fields[robot] = Some(Field {
                    target,
                    version: self.version,
                    used: self.clock,
                    reach,
                    exact: true,
                    dist,
                });
            }
            if spent >= budget {
                break;
            }
        }
        deferred.extend(batches.flatten().map(|w| w.1));
    }

    /// How many fields are kept now.
    #[cfg(test)]
    pub fn live(&self) -> usize {
        self.live
    }

    /// How many fields were computed so far (a measure of the work).
    pub fn computed(&self) -> u64 {
        self.computed
    }

    /// The cells gone over so far to bring fields up to date (repairs, and searches made
    /// again after the map or the robot's target changed or the budget dropped the field),
    /// for the budgets of the planners that read the table. A robot's first field is not
    /// counted: it is searched once on a map that never changes.
    pub fn work(&self) -> u64 {
        self.work
    }

    /// How many out-of-date fields were repaired so far (instead of made again).
    #[cfg(test)]
    pub fn repaired(&self) -> u64 {
        self.repaired
    }

    /// Drop the field used least recently; its buffer, for reuse.
    fn evict(&mut self) -> Vec<u16> {
        let oldest = self
            .fields
            .iter()
            .enumerate()
            .filter_map(|(k, f)| f.as_ref().map(|f| (f.used, k)))
            .min()
            .map(|(_, k)| k);
        oldest
            .and_then(|k| self.fields[k].take())
            .map(|f| f.dist)
            .unwrap_or_default()
    }

    /// The bytes the kept fields take.
    pub fn bytes(&self) -> usize {
        self.fields
            .iter()
            .flatten()
            .map(|f| f.dist.capacity() * 2)
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_repaired_field_is_the_new_search() {
        use rand::{Rng, SeedableRng};
        // Random maps, random batches of flipped cells (a field left stale over several
        // batches sees them all at once, repeats included): the repair gives exactly the
        // breadth-first distances of the new map, unreachable cells and obstacles included.
        let (mut within, mut beyond) = (0, 0);
        for seed in 0..40u64 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let (w, h) = (rng.random_range(2..24u64), rng.random_range(2..24u64));
            let mut g = Grid::new(w, h).unwrap();
            let share = rng.random_range(0.0..0.45);
            for c in 0..g.len() as Cell {
                if rng.random_bool(share) {
                    g.set_blocked(c, true);
                }
            }
            let target = rng.random_range(0..g.len() as Cell);
            g.set_blocked(target, false);
            let (mut dist, mut fresh, mut q) = (Vec::new(), Vec::new(), Vec::new());
            distances_to(&g, target, &mut dist, &mut q);
            let mut repair = Repair::default();
            for _ in 0..30 {
                let mut changed = Vec::new();
                for _ in 0..rng.random_range(1..4 * (batches(seed) + 1)) {
                    let c = rng.random_range(0..g.len() as Cell);
                    if c != target {
                        g.set_blocked(c, !g.is_blocked(c));
                        changed.push(c);
                    }
                }
                let (before, bound) = (dist.clone(), exact_up_to(&g, &dist, &changed));
                repair_field(&g, &mut dist, COMPLETE, &changed, &mut repair);
                distances_to(&g, target, &mut fresh, &mut q);
                assert_eq!(dist, fresh, "seed {seed}, {w}×{h}");
                // Up to the bound the old field is already the new one (on passable cells).
                for (c, (&old, &new)) in before.iter().zip(&fresh).enumerate() {
                    if old <= bound && g.is_passable(c as Cell) {
                        assert_eq!(old, new, "seed {seed}: cell {c} under the bound {bound}");
                        within += 1;
                    } else if old != new {
                        beyond += 1;
                    }
                }
            }
        }
        // The bound spares cells, and the changes did move distances beyond it.
        assert!(
            within > 0 && beyond > 0,
            "{within} within, {beyond} changed beyond"
        );
    }

    #[test]
    fn fields_made_ahead_are_those_made_one_by_one() {
        use rand::{Rng, SeedableRng};
        // Random walled maps, 60 robots with targets, some changed between rounds: the fields
        // made ahead on the pool's threads, then read, equal the fields read without it, with
        // the same counters; a budget of one cell a round serves one batch and defers the rest
        // in robot order.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for seed in 0..6 {
            let mut g = Grid::new(20, 14).unwrap();
            for c in 0..g.len() as Cell {
                if rng.random_bool(0.2) {
                    g.set_blocked(c, true);
                }
            }
            let free = g.largest_component();
            let n = 60;
            let cells: Vec<Cell> = (0..n)
                .map(|_| free[rng.random_range(0..free.len())])
                .collect();
            let mut targets: Vec<Cell> = (0..n)
                .map(|_| free[rng.random_range(0..free.len())])
                .collect();
            let queries: Vec<Vec<Cell>> = cells
                .iter()
                .map(|&c| std::iter::once(c).chain(g.passable_neighbours(c)).collect())
                .collect();
            let (mut ahead, mut alone) = (DistanceTable::default(), DistanceTable::default());
            for round in 0..4 {
                let before = targets.clone();
                for t in targets.iter_mut().take(10 * round) {
                    *t = free[rng.random_range(0..free.len())];
                }
                let requests: Vec<(usize, Cell)> = targets.iter().copied().enumerate().collect();
                let mut deferred = Vec::new();
                let budget = if round == 3 { (1, 7) } else { (u64::MAX, 16) };
                ahead.prefetch(&g, &requests, |k| &queries[k], budget, &mut deferred);
                if round == 3 {
                    // The first batch of the robots with a new target is served.
                    let new: Vec<usize> = (0..n).filter(|&k| targets[k] != before[k]).collect();
                    assert_eq!(deferred, new[7..], "seed {seed}");
                } else {
                    assert!(deferred.is_empty());
                }
                for k in 0..n {
                    let a = ahead.field(&g, k, targets[k], &queries[k]).to_vec();
                    let b = alone.field(&g, k, targets[k], &queries[k]);
                    assert_eq!(a, b, "seed {seed}, round {round}, robot {k}");
                }
                assert_eq!(ahead.computed(), alone.computed());
                assert_eq!(ahead.work(), alone.work());
            }
        }
    }

    /// 1, 2 or 3: how many flips a batch has at most, times 4.
    fn batches(seed: u64) -> usize {
        (seed % 3) as usize
    }

    #[test]
    fn fields_are_kept_repaired_or_made_again_by_what_changed() {
        let mut g = Grid::new(10, 10).unwrap();
        let mut fields = DistanceTable::default();
        let (mut fresh, mut q) = (Vec::new(), Vec::new());
        let target = g.cell(2, 2);
        let all: Vec<Cell> = (0..g.len() as Cell).collect();
        let _ = fields.field(&g, 0, target, &all);
        // One wall cell of 100 (at most a 32nd of the map): repaired.
        g.set_blocked(g.cell(3, 2), true);
        fields.map_changed([g.cell(3, 2)].into_iter());
        let repaired = fields.field(&g, 0, target, &all).to_vec();
        distances_to(&g, target, &mut fresh, &mut q);
        assert_eq!(repaired, fresh);
        assert_eq!((fields.computed, fields.repaired), (1, 1));
        // A far wall cell (old distance 14), read only next to the target (distance 1): read
        // as it is, and exact there.
        g.set_blocked(g.cell(9, 9), true);
        fields.map_changed([g.cell(9, 9)].into_iter());
        let near = [g.cell(2, 3)];
        let read = fields.field(&g, 0, target, &near)[near[0] as usize];
        distances_to(&g, target, &mut fresh, &mut q);
        assert_eq!(read, fresh[near[0] as usize]);
        assert_eq!((fields.computed, fields.repaired, fields.kept), (1, 1, 1));
        // Four more cells over two versions: more than a 32nd with the pending one, made
        // again.
        let more = [g.cell(5, 5), g.cell(5, 6), g.cell(6, 5), g.cell(6, 6)];
        for pair in more.chunks(2) {
            for &c in pair {
                g.set_blocked(c, true);
            }
            fields.map_changed(pair.iter().copied());
        }
        let made = fields.field(&g, 0, target, &all).to_vec();
        distances_to(&g, target, &mut fresh, &mut q);
        assert_eq!(made, fresh);
        assert_eq!((fields.computed, fields.repaired, fields.kept), (2, 1, 1));
    }

    #[test]
    fn a_field_grows_only_as_far_as_it_is_read_and_is_exact_there() {
        use rand::{Rng, SeedableRng};
        // Random maps, random reads of a few cells now and then a map change: every distance
        // read is the breadth-first one of the current map; a near read leaves the far cells
        // unsearched, a far read on the same map grows the field on, and a repaired field is
        // exact within its reach.
        let (mut partial, mut grown, mut repaired) = (0, 0, 0);
        for seed in 0..40u64 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let (w, h) = (rng.random_range(2..30u64), rng.random_range(2..30u64));
            let mut g = Grid::new(w, h).unwrap();
            for c in 0..g.len() as Cell {
                if rng.random_bool(0.25) {
                    g.set_blocked(c, true);
                }
            }
            let target = rng.random_range(0..g.len() as Cell);
            g.set_blocked(target, false);
            let mut fields = DistanceTable::default();
            let (mut fresh, mut q) = (Vec::new(), Vec::new());
            let mut version = 0;
            for _ in 0..20 {
                if rng.random_bool(0.3) {
                    let c = rng.random_range(0..g.len() as Cell);
                    if c != target {
                        g.set_blocked(c, !g.is_blocked(c));
                        version += 1;
                        fields.map_changed([c].into_iter());
                    }
                }
                distances_to(&g, target, &mut fresh, &mut q);
                let query: Vec<Cell> = (0..rng.random_range(1..5))
                    .map(|_| rng.random_range(0..g.len() as Cell))
                    .filter(|&c| g.is_passable(c))
                    .collect();
                let (before, repairs) = (fields.grown, fields.repaired);
                let was_partial = fields
                    .fields
                    .first()
                    .and_then(Option::as_ref)
                    .is_some_and(|f| f.reach != COMPLETE);
                let dist = fields.field(&g, 0, target, &query);
                for &v in &query {
                    assert_eq!(dist[v as usize], fresh[v as usize], "seed {seed}: cell {v}");
                }
                let f = fields.fields[0].as_ref().unwrap();
                let reach = f.reach;
                if reach != COMPLETE && f.version == version {
                    partial += 1;
                    // Of this map (not one kept from before): everything within the reach
                    // is there.
                    let dist = &f.dist;
                    for (c, &d) in fresh.iter().enumerate() {
                        if d <= reach && g.is_passable(c as Cell) {
                            assert_eq!(dist[c], d, "seed {seed}: cell {c} within {reach}");
                        }
                    }
                }
                grown += fields.grown - before;
                if was_partial {
                    repaired += fields.repaired - repairs;
                }
            }
        }
        assert!(
            partial > 0 && grown > 0 && repaired > 0,
            "{partial} partial fields, {grown} grown, {repaired} repaired"
        );
    }

    #[test]
    fn a_complete_field_holds_every_distance_after_a_partial_read_and_a_change() {
        let mut g = Grid::new(12, 12).unwrap();
        let mut table = DistanceTable::default();
        let target = g.cell(1, 1);
        let (mut fresh, mut q) = (Vec::new(), Vec::new());
        // A near read leaves the far corner unsearched; the whole field has it.
        let near = table.field(&g, 0, target, &[g.cell(2, 1)]).to_vec();
        assert_eq!(near[g.cell(11, 11) as usize], FAR);
        assert!(table.kept_complete(0, target).is_none());
        distances_to(&g, target, &mut fresh, &mut q);
        assert_eq!(table.complete(&g, 0, target), &fresh[..]);
        assert_eq!(table.kept_complete(0, target), Some(&fresh[..]));
        // After a change, the kept one is out of date until it is asked for again.
        g.set_blocked(g.cell(2, 1), true);
        table.map_changed([g.cell(2, 1)].into_iter());
        assert!(table.kept_complete(0, target).is_none());
        distances_to(&g, target, &mut fresh, &mut q);
        assert_eq!(table.complete(&g, 0, target), &fresh[..]);
        // Another target for the same robot is another field.
        assert!(table.kept_complete(0, g.cell(5, 5)).is_none());
    }

    #[test]
    fn distances_avoid_obstacles() {
        let mut g = Grid::new(3, 3).unwrap();
        g.set_blocked(g.cell(1, 1), true);
        let (mut dist, mut q) = (Vec::new(), Vec::new());
        distances_to(&g, g.cell(0, 1), &mut dist, &mut q);
        assert_eq!(dist[g.cell(2, 1) as usize], 4);
        assert_eq!(dist[g.cell(1, 1) as usize], u16::MAX);
    }
}
