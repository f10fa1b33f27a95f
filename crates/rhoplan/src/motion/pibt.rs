//! The motion layer `pibt`: priority inheritance with backtracking (Okumura et al., "Priority
//! inheritance with backtracking for iterative multi-agent path finding", AIJ 2022).
//!
//! Each step, the robots choose their next cells one after another in priority order. A robot's
//! candidates are, first, the next cell of its planned path (so the avoidance's detours and
//! waits stand), then its other passable neighbours and its own cell, ordered by the distance to
//! its target on the current map (ties by a hash of step, robot and cell). A robot takes the
//! first candidate that no robot has claimed yet and that is not the cell of the robot that asked
//! it to move (no swap). If a robot that has not chosen yet stands on the chosen cell, it
//! inherits the priority and must move elsewhere; if it cannot, the request backtracks and the
//! asking robot tries its next candidate. A robot with no candidate left stays (and tells the
//! robot that asked it to move to try elsewhere).
//!
//! Priority is the number of steps since a robot last stood on its target (0 there; the
//! higher, the earlier it chooses); ties go to the lower robot index.
//!
//! Why the executed motion is collision-free: a cell is claimed by at most one robot (a robot
//! that stays re-claims its own cell, which only the robot that asked it to move can have
//! claimed, and that robot then chooses again); and a robot moves into an occupied cell only
//! after the occupant has chosen — the occupant either chose before (so it is not moving into
//! the mover's cell, which it would have claimed and so made the mover choose first) or chose
//! now with the mover's cell excluded. The tests check it on the executed moves themselves.
//!
//! Distances: per robot, a breadth-first distance field from its target over the current map,
//! made only when the robot needs more than its path's next cell, and brought up to date only
//! when the map has changed since (or the target did). A field is `cells × 2` bytes (u16;
//! distances from 65,534 up count as equal). The search of a new field stops two layers past
//! the first whole layer that holds every cell read ([`grow`]: on the 10,000-robot warehouse
//! about 39 % of the cells on average), and goes on from there when a cell beyond is read on
//! the same map. An out-of-date field is repaired rather than made
//! again where few cells changed since it was made ([`repair_field`]: the distances that the
//! changed cells held up are invalidated and found again from their neighbours, the exact
//! breadth-first distances on the current map either way), and read as it is where no change
//! since can alter the distances of the cells read ([`exact_up_to`]).

use crate::map::{for_each_neighbour, Cell, Grid};
use crate::planning::Distance;
use crate::stamps::Stamps;

const NONE: u32 = u32::MAX;
/// A robot's next cell before it has chosen.
pub(crate) const UNDECIDED: Cell = Cell::MAX;

/// The bytes the kept distance fields may take together (768 MiB): beyond it, the field used
/// least recently is dropped and made again when next needed (the same field: only time is
/// spent). At 10,000 robots on the 340×164 warehouse (55,760 cells, 111.5 KB a field) that is
/// 7,221 fields.
pub const FIELD_BUDGET: usize = 768 << 20;

/// How many map versions of changes the layer keeps: a field older than that is made again.
const CHANGE_LOG: usize = 64;

/// Per robot: a breadth-first distance field from its target, kept while the map is unchanged
/// and repaired after a small change, the fields together within a byte budget (least recently
/// used dropped first).
#[derive(Debug, Clone)]
pub(crate) struct DistanceFields {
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
    /// How many fields of the current map were grown further (a cell beyond their reach read).
    grown: u64,
    /// The bytes the fields may take.
    budget: usize,
    /// Fields kept now, and a use counter (for the least recently used).
    live: usize,
    clock: u64,
}

impl Default for DistanceFields {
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
    dist: Vec<u16>,
}

/// The `reach` of a whole field.
const COMPLETE: u16 = u16::MAX;

impl DistanceFields {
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
            grown: 0,
            budget,
            live: 0,
            clock: 0,
        }
    }

    /// The map's version `version` differs from the one before in `changed` cells.
    fn map_changed(&mut self, version: u64, changed: impl Iterator<Item = Cell>) {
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
    fn field(
        &mut self,
        grid: &Grid,
        version: u64,
        robot: usize,
        target: Cell,
        query: &[Cell],
    ) -> &[u16] {
        if self.fields.len() <= robot {
            self.fields.resize(robot + 1, None);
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
        let repairable = grid.len() < usize::from(u16::MAX - 1);
        let mut remake = !fresh;
        if let Some(old) = stale.filter(|&v| repairable && self.changed_since(v, grid.len())) {
            if let Some(f) = &mut self.fields[robot] {
                let bound = exact_up_to(grid, &f.dist, &self.since).min(f.reach);
                if query.iter().all(|&v| f.dist[v as usize] <= bound) {
                    // Exact where it is read: kept as it is, the changes stay pending.
                    self.kept += 1;
                    remake = false;
                } else {
                    repair_field(grid, &mut f.dist, f.reach, &self.since, &mut self.repair);
                    f.version = version;
                    self.repaired += 1;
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
                );
                reach
            } else {
                distances_to(grid, target, &mut dist, &mut self.queue);
                COMPLETE
            };
            self.computed += 1;
            self.fields[robot] = Some(Field {
                target,
                version,
                used: clock,
                reach,
                dist,
            });
        }
        if let Some(f) = self.fields[robot].as_mut().filter(|f| {
            f.version == version
                && f.reach != COMPLETE
                && query.iter().any(|&v| f.dist[v as usize] == FAR)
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
    fn bytes(&self) -> usize {
        self.fields
            .iter()
            .flatten()
            .map(|f| f.dist.capacity() * 2)
            .sum()
    }
}

/// A field's distance not found (yet): beyond its reach, or unreachable.
const FAR: u16 = u16::MAX;

/// A new field towards `target` in `dist`, before [`grow`]: the target at 0, every other cell
/// [`FAR`]; `queue` holds the target (the layer at distance 0).
fn start_field(grid: &Grid, target: Cell, dist: &mut Vec<u16>, queue: &mut Vec<Cell>) {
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
const GROW_MARGIN: u16 = 2;

/// Grow the breadth-first field `dist` layer by layer until every cell of `query` has its
/// distance and [`GROW_MARGIN`] layers more are done, or the search runs out of cells
/// ([`COMPLETE`]). On entry `queue` holds the cells
/// at distance `reach` (set, not yet expanded) and every cell within `reach` is set; on return
/// the same holds for the new `reach`. `layer` is scratch space.
fn grow(
    grid: &Grid,
    dist: &mut [u16],
    queue: &mut Vec<Cell>,
    layer: &mut Vec<Cell>,
    reach: &mut u16,
    query: &[Cell],
) {
    let (w, h) = (grid.width(), grid.height());
    let beyond = |dist: &[u16], c: Cell| {
        let mut any = false;
        for_each_neighbour(c, w, h, |n| {
            any |= dist[n as usize] == FAR && grid.is_passable(n);
        });
        any
    };
    let mut until = None;
    loop {
        if until.is_none() && query.iter().all(|&v| dist[v as usize] != FAR) {
            until = Some(reach.saturating_add(GROW_MARGIN));
        }
        if until.is_some_and(|u| *reach >= u) {
            if !queue.iter().any(|&c| beyond(dist, c)) {
                *reach = COMPLETE; // nothing left beyond this layer
            }
            return;
        }
        if queue.is_empty() {
            *reach = COMPLETE;
            return;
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
        std::mem::swap(queue, layer);
        *reach = d;
    }
}

/// Breadth-first distances to `target` over the passable cells of `grid`, written into `dist`
/// (the grid is undirected: the distances from the target).
fn distances_to(grid: &Grid, target: Cell, dist: &mut Vec<u16>, queue: &mut Vec<Cell>) {
    crate::planning::distances_into(grid, target, dist, queue);
}

/// Scratch of [`repair_field`]: the cells it invalidated and its queues.
#[derive(Debug, Clone, Default)]
struct Repair {
    invalid: Stamps,
    cells: Vec<Cell>,
    queue: ByDistance,
}

/// A queue of cells that gives them in increasing distance when the cells pushed after the
/// start are each one further than the cell taken last: the starting cells, sorted, merged with
/// a first-in first-out queue of the later ones (a breadth-first search from many sources at
/// different distances).
#[derive(Debug, Clone, Default)]
struct ByDistance {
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
fn exact_up_to(grid: &Grid, dist: &[u16], changed: &[Cell]) -> u16 {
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
fn repair_field(grid: &Grid, dist: &mut [u16], reach: u16, changed: &[Cell], r: &mut Repair) {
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

/// One robot's choice in progress: its candidates are `cands[start..start + len]`, the next to
/// try at `idx`.
#[derive(Debug, Clone, Copy)]
struct Frame {
    robot: u32,
    /// The robot that asked it to move (`NONE`: it chooses in its own turn).
    parent: u32,
    start: u32,
    len: u32,
    idx: u32,
    /// Whether the candidates beyond the path's next cell are listed.
    expanded: bool,
}

/// What trying a robot's candidates gave.
enum Outcome {
    /// It chose (`true`), or has to stay (`false`).
    Done(bool),
    /// It claimed a cell whose robot has not chosen yet: that robot chooses first.
    Ask(u32),
}

/// The PIBT motion layer with its per-cell and per-robot state.
#[derive(Debug, Clone)]
pub(crate) struct Pibt {
    /// Robot standing on each cell now.
    here: Vec<u32>,
    /// Robot that claimed each cell for the next step.
    claim: Vec<u32>,
    touched: Vec<Cell>,
    /// Per robot: steps since it last stood on its target (its priority).
    elapsed: Vec<u32>,
    order: Vec<u32>,
    /// The candidates of the robots on the stack, one stretch each.
    cands: Vec<Cell>,
    /// The robots choosing, the one asked last on top (priority inheritance as a loop).
    stack: Vec<Frame>,
    fields: DistanceFields,
    /// Counts the map's changes: a field of an older version is made again.
    version: u64,
}

impl Pibt {
    /// The layer for a map of `cells` cells, its distance fields within [`FIELD_BUDGET`].
    pub fn new(cells: usize) -> Self {
        Self::with_field_budget(cells, FIELD_BUDGET)
    }

    /// The layer for a map of `cells` cells, its distance fields within `budget` bytes.
    pub fn with_field_budget(cells: usize, budget: usize) -> Self {
        Self {
            here: vec![NONE; cells],
            claim: vec![NONE; cells],
            touched: Vec::new(),
            elapsed: Vec::new(),
            order: Vec::new(),
            cands: Vec::new(),
            stack: Vec::new(),
            fields: DistanceFields::with_budget(budget),
            version: 0,
        }
    }

    /// The map changed in the cells `changed` (obstacles added and removed): distance fields
    /// made before are out of date.
    pub fn map_changed(&mut self, changed: impl Iterator<Item = Cell>) {
        self.version += 1;
        self.fields.map_changed(self.version, changed);
    }

    /// How many distance fields were computed so far.
    pub fn fields_computed(&self) -> u64 {
        self.fields.computed
    }

    /// How many out-of-date distance fields were repaired so far (instead of made again).
    #[cfg(test)]
    pub fn fields_repaired(&self) -> u64 {
        self.fields.repaired
    }

    /// The bytes the layer holds (its per-cell arrays and distance fields).
    pub fn bytes(&self) -> usize {
        (self.here.capacity() + self.claim.capacity()) * 4 + self.fields.bytes()
    }

    /// Choose every robot's cell at step `t`: `current` the cells now (collision-free, off the
    /// obstacles of `grid`), `preferred` the cells the planned paths ask for, `targets` the
    /// targets. Writes the chosen cells into `next`: each is the robot's cell or a passable
    /// neighbour, no two are equal, no two robots exchange cells.
    pub fn choose(
        &mut self,
        grid: &Grid,
        t: u32,
        current: &[Cell],
        preferred: &[Cell],
        targets: &[Cell],
        next: &mut [Cell],
    ) {
        let n = current.len();
        self.elapsed.resize(n, 0);
        for (k, &c) in current.iter().enumerate() {
            self.here[c as usize] = k as u32;
        }
        next.fill(UNDECIDED);
        let mut order = std::mem::take(&mut self.order);
        order.clear();
        order.extend(0..n as u32);
        let elapsed = &self.elapsed;
        order.sort_unstable_by_key(|&k| (std::cmp::Reverse(elapsed[k as usize]), k));
        let world = World {
            grid,
            t,
            current,
            preferred,
            targets,
        };
        for &k in &order {
            if next[k as usize] == UNDECIDED {
                self.choose_from(&world, k, next);
            }
        }
        self.order = order;
        for &c in current {
            self.here[c as usize] = NONE;
        }
        for &c in &self.touched {
            self.claim[c as usize] = NONE;
        }
        self.touched.clear();
        for k in 0..n {
            self.elapsed[k] = if next[k] == targets[k] {
                0
            } else {
                self.elapsed[k].saturating_add(1)
            };
        }
    }

    /// Robot `root` chooses in its turn, and every robot it asks to move, and so on.
    fn choose_from(&mut self, world: &World, root: u32, next: &mut [Cell]) {
        self.push(world, root, NONE);
        let mut answer: Option<bool> = None;
        while let Some(&top) = self.stack.last() {
            let mut f = top;
            if answer.take() == Some(true) {
                // The robot it asked moved away: its choice stands.
                self.stack.pop();
                self.cands.truncate(f.start as usize);
                answer = Some(true);
                continue;
            }
            let outcome = self.try_candidates(world, &mut f, next);
            if let Some(last) = self.stack.last_mut() {
                *last = f;
            }
            match outcome {
                Outcome::Done(ok) => {
                    self.stack.pop();
                    self.cands.truncate(f.start as usize);
                    answer = Some(ok);
                }
                Outcome::Ask(k) => self.push(world, k, f.robot),
            }
        }
    }

    /// Put robot `robot` (asked by `parent`) on the stack with its first candidate: its path's
    /// next cell where that is a legal move, else all of them.
    fn push(&mut self, world: &World, robot: u32, parent: u32) {
        let start = self.cands.len() as u32;
        let r = robot as usize;
        let p = world.preferred[r];
        if p != UNDECIDED
            && (p as usize) < world.grid.len()
            && world.grid.is_passable(p)
            && world.grid.is_unit_move(world.current[r], p)
        {
            self.cands.push(p);
        }
        let mut f = Frame {
            robot,
            parent,
            start,
            len: self.cands.len() as u32 - start,
            idx: 0,
            expanded: false,
        };
        if f.len == 0 {
            self.expand(world, &mut f);
        }
        self.stack.push(f);
    }

    /// List the rest of `f`'s candidates: its cell and passable neighbours other than the
    /// first, nearest to its target first.
    fn expand(&mut self, world: &World, f: &mut Frame) {
        let r = f.robot as usize;
        debug_assert_eq!(self.cands.len(), (f.start + f.len) as usize);
        let c = world.current[r];
        let first = (f.len > 0).then(|| self.cands[f.start as usize]);
        let from = self.cands.len();
        for v in std::iter::once(c).chain(world.grid.passable_neighbours(c)) {
            if Some(v) != first {
                self.cands.push(v);
            }
        }
        let dist = self.fields.field(
            world.grid,
            self.version,
            r,
            world.targets[r],
            &self.cands[from..],
        );
        let t = world.t;
        self.cands[from..].sort_unstable_by_key(|&v| (dist[v as usize], tie(t, f.robot, v)));
        f.len = self.cands.len() as u32 - f.start;
        f.expanded = true;
    }

    /// Try `f`'s candidates from the next one on.
    fn try_candidates(&mut self, world: &World, f: &mut Frame, next: &mut [Cell]) -> Outcome {
        let r = f.robot as usize;
        loop {
            if f.idx == f.len {
                if !f.expanded {
                    self.expand(world, f);
                    continue;
                }
                // Nothing left: it stays (only its asker can have claimed its cell).
                let c = world.current[r];
                next[r] = c;
                self.set_claim(c, f.robot);
                return Outcome::Done(false);
            }
            let v = self.cands[(f.start + f.idx) as usize];
            f.idx += 1;
            if self.claim[v as usize] != NONE {
                continue;
            }
            if f.parent != NONE && v == world.current[f.parent as usize] {
                continue; // no swap with the robot that asked
            }
            self.set_claim(v, f.robot);
            next[r] = v;
            let k = self.here[v as usize];
            if k != NONE && k != f.robot && next[k as usize] == UNDECIDED {
                return Outcome::Ask(k);
            }
            return Outcome::Done(true);
        }
    }

    fn set_claim(&mut self, cell: Cell, robot: u32) {
        if self.claim[cell as usize] == NONE {
            self.touched.push(cell);
        }
        self.claim[cell as usize] = robot;
    }
}

/// What a step's choices read.
struct World<'a> {
    grid: &'a Grid,
    t: u32,
    current: &'a [Cell],
    preferred: &'a [Cell],
    targets: &'a [Cell],
}

/// A deterministic tie-break between cells of equal distance (a hash of step, robot and cell),
/// so that equal choices do not always lean the same way.
pub(crate) fn tie(t: u32, robot: u32, cell: Cell) -> u64 {
    let mut x = (u64::from(t) << 32 | u64::from(robot))
        ^ u64::from(cell).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    x ^= x >> 30;
    x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x ^= x >> 27;
    x = x.wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::executed_collisions;

    /// Step the layer alone on `grid` with paths that are just "go to the target" (preferred:
    /// none, so every robot follows its distance field) until all arrive or `steps` pass;
    /// checks every step's moves. Returns the steps taken (None: not all arrived).
    fn run_alone(grid: &Grid, starts: &[Cell], targets: &[Cell], steps: u32) -> Option<u32> {
        let mut pibt = Pibt::new(grid.len());
        let mut cur = starts.to_vec();
        let mut next = vec![0; cur.len()];
        let none = vec![UNDECIDED; cur.len()];
        for t in 1..=steps {
            pibt.choose(grid, t, &cur, &none, targets, &mut next);
            check_moves(grid, &cur, &next);
            std::mem::swap(&mut cur, &mut next);
            if cur == targets {
                return Some(t);
            }
        }
        None
    }

    fn check_moves(grid: &Grid, cur: &[Cell], next: &[Cell]) {
        assert_eq!(executed_collisions(cur, next), 0, "{cur:?} → {next:?}");
        for (&a, &b) in cur.iter().zip(next) {
            assert!(grid.is_passable(b) && grid.is_unit_move(a, b), "{a} → {b}");
        }
    }

    fn grid_of(rows: &[&str]) -> Grid {
        let mut g = Grid::new(rows[0].len() as u64, rows.len() as u64).unwrap();
        for (y, row) in rows.iter().enumerate() {
            for (x, ch) in row.chars().enumerate() {
                g.set_blocked(g.cell(x as u32, y as u32), ch == '#');
            }
        }
        g
    }

    #[test]
    fn alone_it_loops_in_a_corridor_with_a_dead_end() {
        // The known limit of PIBT (its guarantee needs every pair of neighbours on a cycle):
        // head-on in a 1-wide corridor with one side pocket, following distances alone, the
        // robot of higher priority keeps pushing the other into the dead end at its target.
        // In the simulator the planned paths and the avoidance route one robot into the
        // pocket (the integration test `corridor_swap_with_a_side_pocket`).
        let g = grid_of(&[".....", "##.##"]);
        assert_eq!(run_alone(&g, &[0, 4], &[4, 0], 50), None);
        // With the pocket at the meeting point's side and the planned paths' next cells
        // leading one robot in, it passes.
        let mut pibt = Pibt::new(g.len());
        let mut next = vec![0; 2];
        pibt.choose(&g, 1, &[1, 3], &[2, 2], &[4, 0], &mut next);
        assert_eq!(next[0], 2, "the first robot takes the middle");
    }

    #[test]
    fn a_blocked_request_backtracks_and_the_robot_stays() {
        // 0 ← 1 in a 2-cell corridor: robot 0 (higher priority) wants cell 1, robot 1 can only
        // go to 0 (a swap): the request backtracks, both stay.
        let g = Grid::new(2, 1).unwrap();
        let mut pibt = Pibt::new(g.len());
        let mut next = vec![0; 2];
        pibt.choose(&g, 1, &[0, 1], &[1, 0], &[1, 0], &mut next);
        assert_eq!(next, vec![0, 1]);
    }

    #[test]
    fn the_asked_robot_moves_out_of_the_way() {
        // 0 1 _ in a row: robot 0 wants cell 1 where robot 1 sits on its target: it is pushed
        // on to cell 2.
        let g = Grid::new(3, 1).unwrap();
        let mut pibt = Pibt::new(g.len());
        let mut next = vec![0; 2];
        pibt.choose(&g, 1, &[0, 1], &[1, 1], &[2, 1], &mut next);
        assert_eq!(next, vec![1, 2]);
        // The safety check `hold` holds the mover instead.
        let mut hold = crate::motion::MotionControl::new(g.len());
        let mut next = vec![1, 1];
        assert_eq!(hold.check(&g, &[0, 1], &mut next), vec![0]);
    }

    /// The 8 cells round the wall of a 3×3 map with its centre walled, in order.
    fn ring_of_eight(g: &Grid) -> Vec<Cell> {
        [
            (0, 0),
            (1, 0),
            (2, 0),
            (2, 1),
            (2, 2),
            (1, 2),
            (0, 2),
            (0, 1),
        ]
        .iter()
        .map(|&(x, y)| g.cell(x, y))
        .collect()
    }

    #[test]
    fn a_full_cycle_rotates() {
        // A ring of 8 cells round a wall, full: each robot's target is two cells on.
        let g = grid_of(&["...", ".#.", "..."]);
        let ring = ring_of_eight(&g);
        let targets: Vec<Cell> = (0..8).map(|i| ring[(i + 2) % 8]).collect();
        assert!(run_alone(&g, &ring, &targets, 50).is_some());
    }

    #[test]
    fn a_two_by_two_block_rotates() {
        let g = Grid::new(4, 4).unwrap();
        let block = [g.cell(1, 1), g.cell(2, 1), g.cell(2, 2), g.cell(1, 2)];
        let targets: Vec<Cell> = (0..4).map(|i| block[(i + 1) % 4]).collect();
        assert!(run_alone(&g, &block, &targets, 30).is_some());
    }

    #[test]
    fn a_walled_in_robot_stays_and_the_others_pass() {
        // Robot 0 is walled in at the left; its target is outside. Robot 1 crosses the map.
        let g = grid_of(&[".#....", "##....", "......"]);
        let starts = [g.cell(0, 0), g.cell(2, 0)];
        let targets = [g.cell(5, 2), g.cell(5, 0)];
        let mut pibt = Pibt::new(g.len());
        let mut cur = starts.to_vec();
        let mut next = vec![0; 2];
        for t in 1..=20 {
            pibt.choose(&g, t, &cur, &[UNDECIDED; 2], &targets, &mut next);
            check_moves(&g, &cur, &next);
            std::mem::swap(&mut cur, &mut next);
        }
        assert_eq!(cur, vec![starts[0], targets[1]]);
    }

    #[test]
    fn fields_are_remade_only_after_a_change() {
        let mut g = Grid::new(5, 1).unwrap();
        let mut pibt = Pibt::new(g.len());
        let mut next = vec![0; 2];
        // Robot 1 sits on cell 2 (its target); robot 0 pushes it each step via its path.
        for t in 1..=3 {
            pibt.choose(&g, t, &[1, 2], &[2, 2], &[3, 2], &mut next);
        }
        assert_eq!(pibt.fields_computed(), 1, "one field, kept");
        g.set_blocked(4, true);
        pibt.map_changed([4].into_iter());
        pibt.choose(&g, 4, &[1, 2], &[2, 2], &[3, 2], &mut next);
        // One cell of five changed: more than a 32nd of the map, so the field is made again.
        assert_eq!((pibt.fields_computed(), pibt.fields_repaired()), (2, 0));
        assert_eq!(next, vec![2, 3]);
        assert!(pibt.bytes() >= 5 * 2);
    }

    #[test]
    fn a_field_budget_changes_the_work_not_the_moves() {
        // A ring of 8 round a wall, full; room for one field only: fields are dropped and
        // made again, the choices are those of an unbounded layer.
        let g = grid_of(&["...", ".#.", "..."]);
        let ring = ring_of_eight(&g);
        let targets: Vec<Cell> = (0..8).map(|i| ring[(i + 3) % 8]).collect();
        let moves = |pibt: &mut Pibt| {
            let (mut cur, mut next) = (ring.clone(), vec![0; 8]);
            let mut all = Vec::new();
            for t in 1..=30 {
                pibt.choose(&g, t, &cur, &[UNDECIDED; 8], &targets, &mut next);
                std::mem::swap(&mut cur, &mut next);
                all.push(cur.clone());
            }
            all
        };
        let mut wide = Pibt::new(g.len());
        let mut tight = Pibt::with_field_budget(g.len(), g.len() * 2);
        assert_eq!(moves(&mut tight), moves(&mut wide));
        assert!(tight.fields_computed() > wide.fields_computed());
        assert!(tight.bytes() <= wide.bytes());
        assert_eq!(tight.fields.live, 1);
    }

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

    /// 1, 2 or 3: how many flips a batch has at most, times 4.
    fn batches(seed: u64) -> usize {
        (seed % 3) as usize
    }

    #[test]
    fn fields_are_kept_repaired_or_made_again_by_what_changed() {
        let mut g = Grid::new(10, 10).unwrap();
        let mut fields = DistanceFields::default();
        let (mut fresh, mut q) = (Vec::new(), Vec::new());
        let target = g.cell(2, 2);
        let all: Vec<Cell> = (0..g.len() as Cell).collect();
        let _ = fields.field(&g, 0, 0, target, &all);
        // One wall cell of 100 (at most a 32nd of the map): repaired.
        g.set_blocked(g.cell(3, 2), true);
        fields.map_changed(1, [g.cell(3, 2)].into_iter());
        let repaired = fields.field(&g, 1, 0, target, &all).to_vec();
        distances_to(&g, target, &mut fresh, &mut q);
        assert_eq!(repaired, fresh);
        assert_eq!((fields.computed, fields.repaired), (1, 1));
        // A far wall cell (old distance 14), read only next to the target (distance 1): read
        // as it is, and exact there.
        g.set_blocked(g.cell(9, 9), true);
        fields.map_changed(2, [g.cell(9, 9)].into_iter());
        let near = [g.cell(2, 3)];
        let read = fields.field(&g, 2, 0, target, &near)[near[0] as usize];
        distances_to(&g, target, &mut fresh, &mut q);
        assert_eq!(read, fresh[near[0] as usize]);
        assert_eq!((fields.computed, fields.repaired, fields.kept), (1, 1, 1));
        // Four more cells over two versions: more than a 32nd with the pending one, made
        // again.
        let more = [g.cell(5, 5), g.cell(5, 6), g.cell(6, 5), g.cell(6, 6)];
        for (v, pair) in (3..).zip(more.chunks(2)) {
            for &c in pair {
                g.set_blocked(c, true);
            }
            fields.map_changed(v, pair.iter().copied());
        }
        let made = fields.field(&g, 4, 0, target, &all).to_vec();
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
            let mut fields = DistanceFields::default();
            let (mut fresh, mut q) = (Vec::new(), Vec::new());
            let mut version = 0;
            for _ in 0..20 {
                if rng.random_bool(0.3) {
                    let c = rng.random_range(0..g.len() as Cell);
                    if c != target {
                        g.set_blocked(c, !g.is_blocked(c));
                        version += 1;
                        fields.map_changed(version, [c].into_iter());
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
                let dist = fields.field(&g, version, 0, target, &query);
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
    fn distances_avoid_obstacles() {
        let g = grid_of(&["...", ".#.", "..."]);
        let (mut dist, mut q) = (Vec::new(), Vec::new());
        distances_to(&g, g.cell(0, 1), &mut dist, &mut q);
        assert_eq!(dist[g.cell(2, 1) as usize], 4);
        assert_eq!(dist[g.cell(1, 1) as usize], u16::MAX);
    }
}
