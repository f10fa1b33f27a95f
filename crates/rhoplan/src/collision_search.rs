//! Collision search: finding where planned paths meet, over a space-time index.
//!
//! A collision of robots i and j at a future time τ is a *vertex* collision (`L_i[τ] = L_j[τ]`)
//! or a *swap* collision (the two exchange cells between τ − 1 and τ; its time is τ, the step in
//! which they would crash). A robot whose path has ended stays on its last cell and collides with
//! whoever comes there later. Consecutive vertex collisions of the same pair on the same cell
//! (two robots waiting together) are one collision, at its first time.
//!
//! One call of the search (one cf) takes one robot's path and finds all its collisions with all
//! other paths by looking them up in the space-time index (`reservations::SpaceTimeIndex`) — which cells each robot holds at
//! which time — not by comparing paths cell by cell. The set of known collisions is kept up to
//! date from those calls: after a path changes it is searched again, and its old collisions are
//! replaced by the new ones. So the known set always equals the set of collisions among the
//! current paths, and a range slot that comes free needs no new search.

use std::collections::BTreeSet;

use crate::map::Cell;
use crate::path::Path;
pub(crate) use crate::reservations::SpaceTimeIndex;

/// The kind of a collision.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum CollisionKind {
    /// Both robots on one cell at one time.
    Vertex,
    /// The robots exchange cells in one step.
    Swap,
}

impl CollisionKind {
    /// `vertex` or `swap`.
    pub fn name(self) -> &'static str {
        match self {
            CollisionKind::Vertex => "vertex",
            CollisionKind::Swap => "swap",
        }
    }
}

/// A collision on the planned paths; its identity (for "repeated" collisions) is the whole
/// value: pair, kind, cells and absolute time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Collision {
    /// The time τ at which the robots would meet.
    pub time: u32,
    /// The two robots, lower index first.
    pub robots: (u32, u32),
    /// Vertex or swap.
    pub kind: CollisionKind,
    /// Vertex: the shared cell twice. Swap: the first robot's cell at τ − 1, then at τ.
    pub cells: (Cell, Cell),
}

/// Where a scan of the known collisions starts ([`CollisionSearch::known_from`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum KnownFrom {
    /// The first known collision.
    Start,
    /// The first collision after this one (in the known set's order).
    After(Collision),
}

impl Collision {
    /// The other robot of the pair.
    pub fn other(&self, robot: u32) -> u32 {
        if self.robots.0 == robot {
            self.robots.1
        } else {
            self.robots.0
        }
    }
}

/// The collision search function and the set of known collisions.
#[derive(Debug, Clone)]
pub(crate) struct CollisionSearch {
    index: SpaceTimeIndex,
    known: BTreeSet<Collision>,
    /// The known collisions of each robot, sorted (each collision is in both robots' lists;
    /// a robot has few, so a sorted vector beats a tree).
    by_robot: Vec<Vec<Collision>>,
    raw: Vec<(u32, CollisionKind, u32, Cell, Cell)>,
    found: Vec<Collision>,
    /// Per robot: the first time at which its path changed since its last search (`u32::MAX`:
    /// unchanged). Its known collisions before that time still hold, so a search starts there.
    changed_from: Vec<u32>,
    /// With a bounded search ([`CollisionSearch::bounded`]): the known set holds the
    /// collisions up to this time only (`u32::MAX`: the whole paths).
    covered: u32,
}

impl CollisionSearch {
    /// A search over `paths` (robot k's at index k) on a map of `cells` cells; nothing is
    /// known until the paths are searched.
    pub fn new(cells: usize, paths: Vec<Path>) -> Self {
        let robots = paths.len();
        Self {
            index: SpaceTimeIndex::new(cells, paths),
            known: BTreeSet::new(),
            by_robot: vec![Vec::new(); robots],
            raw: Vec::new(),
            found: Vec::new(),
            changed_from: vec![0; robots],
            covered: u32::MAX,
        }
    }

    /// The same search, bounded: the known set holds only the collisions up to the time
    /// [`CollisionSearch::advance`] last reached, and a search looks no further. For a range
    /// that never reaches past a time window this is all the avoidance uses, at a fraction of
    /// the cost (the collisions on whole paths grow as the square of the robots).
    pub fn bounded(mut self) -> Self {
        self.covered = 0;
        self
    }

    /// With a bounded search: extend the known set to the collisions up to time `until`,
    /// searching every robot's path at each newly covered time (each collision is found at
    /// the first time of its run, as a whole search finds it). Does nothing unbounded, or
    /// when `until` is covered already.
    pub fn advance(&mut self, now: u32, until: u32) {
        let robots = self.index.robots() as u32;
        let parallel = robots as usize >= PARALLEL_ADVANCE && rayon::current_num_threads() >= 2;
        while self.covered < until {
            let t = self.covered + 1;
            self.covered = t;
            if parallel {
                // The searches only read the index: on the pool, their finds added in robot
                // order as below.
                use rayon::prelude::*;
                let index = &self.index;
                let found: Vec<Vec<Collision>> = (0..robots)
                    .into_par_iter()
                    .with_min_len(PARALLEL_ADVANCE / 4)
                    .map_init(
                        || (Vec::new(), Vec::new()),
                        |(raw, out), r| {
                            find_collisions_from(index, r, now, t, t, raw, out);
                            out.iter().filter(|c| c.time == t).copied().collect()
                        },
                    )
                    .collect();
                for c in found.iter().flatten() {
                    self.add_known(*c);
                }
            } else {
                let mut found = std::mem::take(&mut self.found);
                for r in 0..robots {
                    find_collisions_from(&self.index, r, now, t, t, &mut self.raw, &mut found);
                    for &c in found.iter().filter(|c| c.time == t) {
                        self.add_known(c);
                    }
                }
                self.found = found;
            }
        }
    }

    /// Add collision `c` to the known set and to its robots' lists, unless it is known.
    fn add_known(&mut self, c: Collision) {
        if self.known.insert(c) {
            insert_sorted(&mut self.by_robot[c.robots.0 as usize], c);
            insert_sorted(&mut self.by_robot[c.robots.1 as usize], c);
        }
    }

    /// Give the index a horizon: visits at `until` and later are not indexed
    /// ([`SpaceTimeIndex::limit`]) until [`CollisionSearch::extend_index`] reaches them.
    pub fn limit_index(&mut self, until: u32) {
        self.index.limit(until);
    }

    /// With an index horizon: index the visits up to time `until` (exclusive).
    pub fn extend_index(&mut self, until: u32) {
        self.index.extend(until);
    }

    /// The space-time index of the current paths.
    pub fn index(&self) -> &SpaceTimeIndex {
        &self.index
    }

    /// Replace robot `robot`'s path in the index (its collisions are stale until it is
    /// searched again). Returns the first time at which the new path differs from the old
    /// (`u32::MAX`: nowhere): the robot's collisions before it stay as they were.
    pub fn set_path(&mut self, robot: u32, path: Path) -> u32 {
        let from = first_difference(self.index.path(robot), &path);
        let changed = &mut self.changed_from[robot as usize];
        *changed = (*changed).min(from);
        self.index.set_path(robot, path);
        from
    }

    /// The known collisions, ordered by time, then pair.
    pub fn known(&self) -> &BTreeSet<Collision> {
        &self.known
    }

    /// The known collisions from `from` on, in order.
    pub fn known_from(&self, from: KnownFrom) -> std::collections::btree_set::Range<'_, Collision> {
        use std::ops::Bound;
        let lower = match from {
            KnownFrom::Start => Bound::Unbounded,
            KnownFrom::After(c) => Bound::Excluded(c),
        };
        self.known.range((lower, Bound::Unbounded))
    }

    /// The known collisions of robot `robot`, ordered by time.
    pub fn collisions_of(&self, robot: u32) -> &[Collision] {
        &self.by_robot[robot as usize]
    }

    /// Forget the collisions at or before `now` (time has passed them).
    pub fn forget_past(&mut self, now: u32) {
        self.index.forget_before(now);
        while let Some(first) = self.known.first() {
            if first.time > now {
                break;
            }
            if let Some(c) = self.known.pop_first() {
                remove_sorted(&mut self.by_robot[c.robots.0 as usize], &c);
                remove_sorted(&mut self.by_robot[c.robots.1 as usize], &c);
            }
        }
    }

    /// One call of the collision search function (one cf): find every collision of robot
    /// `robot`'s path with the other paths after time `now`, and replace its known collisions
    /// by them. Only the times from the first change of the path since its last search are
    /// searched again: before it, the path and (since every other path's change is searched
    /// too) its collisions are as they were. Returns how many collisions the robot has.
    pub fn search(&mut self, robot: u32, now: u32) -> usize {
        let from = self.take_changed_from(robot, now);
        find_collisions_from(
            &self.index,
            robot,
            now,
            from,
            self.covered,
            &mut self.raw,
            &mut self.found,
        );
        let found = std::mem::take(&mut self.found);
        self.replace_known(robot, from, &found);
        self.found = found;
        self.by_robot[robot as usize].len()
    }

    /// [`CollisionSearch::search`] of the whole path, as if all of it had changed.
    #[cfg(test)]
    fn search_whole(&mut self, robot: u32, now: u32) -> usize {
        self.changed_from[robot as usize] = 0;
        self.search(robot, now)
    }

    /// Where the next search of `robot` starts, and mark it searched.
    fn take_changed_from(&mut self, robot: u32, now: u32) -> u32 {
        std::mem::replace(&mut self.changed_from[robot as usize], u32::MAX).max(now + 1)
    }

    /// [`CollisionSearch::search`] for each of `robots` (one cf each), in that order. The
    /// searches only read the index, so many of them run on the rayon pool; their results
    /// are applied in the given order, so the known set is the same on any number of threads.
    pub fn search_all(&mut self, robots: &[u32], now: u32) {
        if robots.len() < PARALLEL_SEARCHES || rayon::current_num_threads() < 2 {
            for &r in robots {
                self.search(r, now);
            }
            return;
        }
        use rayon::prelude::*;
        let starts: Vec<u32> = robots
            .iter()
            .map(|&r| self.take_changed_from(r, now))
            .collect();
        let index = &self.index;
        let until = self.covered;
        let found: Vec<Vec<Collision>> = robots
            .par_iter()
            .zip(&starts)
            .map_init(
                || (Vec::new(), Vec::new()),
                |(raw, out), (&r, &from)| {
                    find_collisions_from(index, r, now, from, until, raw, out);
                    out.clone()
                },
            )
            .collect();
        for ((&r, &from), f) in robots.iter().zip(&starts).zip(&found) {
            self.replace_known(r, from, f);
        }
    }

    /// Robot `robot`'s known collisions from time `from` on become `found` (sorted; those
    /// before `from` are added where not known yet).
    fn replace_known(&mut self, robot: u32, from: u32, found: &[Collision]) {
        let old = std::mem::take(&mut self.by_robot[robot as usize]);
        let keep = old.partition_point(|c| c.time < from);
        // A collision both before and after the search stays where it is (a detour that
        // rejoins the old path keeps the collisions after it).
        for c in &old[keep..] {
            if found.binary_search(c).is_ok() {
                continue;
            }
            self.known.remove(c);
            remove_sorted(&mut self.by_robot[c.other(robot) as usize], c);
        }
        let mut list = Vec::with_capacity(keep + found.len());
        list.extend_from_slice(&old[..keep]);
        let mut added = false;
        for &c in found {
            if c.time < from {
                if old[..keep].binary_search(&c).is_ok() {
                    continue;
                }
                added = true;
            } else if old[keep..].binary_search(&c).is_ok() {
                list.push(c);
                continue;
            }
            self.known.insert(c);
            insert_sorted(&mut self.by_robot[c.other(robot) as usize], c);
            list.push(c);
        }
        if added {
            list.sort_unstable();
        }
        self.by_robot[robot as usize] = list;
    }
}

/// Put `c` into the sorted `list` where it is not there yet.
fn insert_sorted(list: &mut Vec<Collision>, c: Collision) {
    if let Err(at) = list.binary_search(&c) {
        list.insert(at, c);
    }
}

/// Take `c` out of the sorted `list` where it is there.
fn remove_sorted(list: &mut Vec<Collision>, c: &Collision) {
    if let Ok(at) = list.binary_search(c) {
        list.remove(at);
    }
}

/// Below this many paths to search, [`CollisionSearch::search_all`] stays on one thread.
const PARALLEL_SEARCHES: usize = 64;

/// Below this many robots, [`CollisionSearch::advance`] stays on one thread (its searches
/// cover one time each, a fraction of a microsecond).
const PARALLEL_ADVANCE: usize = 2048;

/// The first time at which `new` puts the robot elsewhere than `old` (from the later start of
/// the two on), or `u32::MAX` where they agree for ever.
fn first_difference(old: &Path, new: &Path) -> u32 {
    let last = old.end().max(new.end());
    let mut t = old.start().max(new.start());
    while t <= last && old.at(t) == new.at(t) {
        t += 1;
    }
    if t > last {
        u32::MAX
    } else {
        t
    }
}

/// Every collision of robot `robot`'s path with the other indexed paths after time `now`, at
/// time `from` or later only (`from` > `now`) and up to time `until`: those a full search
/// would report with such a time, written into `out` (sorted); `raw` is scratch space. A run of vertex
/// conflicts that began before `from` is a collision of that earlier time, so it is left out.
fn find_collisions_from(
    index: &SpaceTimeIndex,
    robot: u32,
    now: u32,
    from: u32,
    until: u32,
    raw: &mut Vec<(u32, CollisionKind, u32, Cell, Cell)>,
    out: &mut Vec<Collision>,
) {
    raw.clear();
    out.clear();
    let path = index.path(robot);
    let end = path.end();
    let after = end.max(now) + 1;
    // Vertex collisions while the path moves (parked robots included by `occupants`).
    for t in from..=end.min(until) {
        let c = path.at(t);
        for o in index.occupants(c, t) {
            if o != robot {
                raw.push((o, CollisionKind::Vertex, t, c, c));
            }
        }
    }
    // Swap collisions: moving u → v while another robot moves v → u.
    for t in now.max(from - 1)..end.min(until) {
        let (u, v) = (path.at(t), path.at(t + 1));
        if u == v {
            continue;
        }
        for o in index.occupants(v, t) {
            if o != robot && index.position(o, t + 1) == u {
                raw.push((o, CollisionKind::Swap, t + 1, u, v));
            }
        }
    }
    // After its end the robot stays on its last cell: whoever comes there later collides.
    let p = path.last();
    let visits = index.visits(p);
    let first = after.max(from);
    for &(t, o) in &visits[visits.partition_point(|&(t, _)| t < first)..] {
        if t > until {
            break;
        }
        if o != robot {
            raw.push((o, CollisionKind::Vertex, t, p, p));
        }
    }
    for &(o, parked) in index.parked(p) {
        // Both parked from this time on: one collision, if it is not an earlier one.
        let t = parked.max(after);
        if o != robot && t >= from && t <= until {
            raw.push((o, CollisionKind::Vertex, t, p, p));
        }
    }
    // A full search reports a run going on since `now` or earlier at `now + 1` (time has
    // forgotten its start); so must a search from later on.
    let next = now + 1;
    if from > next && path.at(now) == path.at(next) {
        let c = path.at(next);
        for o in index.occupants(c, next) {
            if o != robot && index.position(o, now) == c {
                raw.push((o, CollisionKind::Vertex, next, c, c));
            }
        }
    }
    raw.sort_unstable();
    raw.dedup();
    let mut last: Option<(u32, CollisionKind, u32, Cell)> = None;
    for &(o, kind, t, a, b) in raw.iter() {
        if kind == CollisionKind::Vertex {
            if let Some((lo, CollisionKind::Vertex, lt, lc)) = last {
                if lo == o && lc == a && lt + 1 == t {
                    last = Some((o, kind, t, a));
                    continue;
                }
            }
        }
        last = Some((o, kind, t, a));
        // A run of vertex conflicts going on at `from − 1` began before `from` (and is a
        // known collision, or the one just found at `now + 1`).
        if kind == CollisionKind::Vertex
            && t == from
            && from > now + 1
            && path.at(t - 1) == a
            && index.position(o, t - 1) == a
        {
            continue;
        }
        let (robots, cells) = if robot < o {
            ((robot, o), (a, b))
        } else {
            ((o, robot), (b, a))
        };
        out.push(Collision {
            time: t,
            robots,
            kind,
            cells,
        });
    }
    out.sort_unstable();
    out.dedup();
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: compare every pair of paths cell by cell over a long horizon; every
    /// conflicting (time, pair, kind), unmerged.
    fn brute_force(paths: &[Path], now: u32) -> BTreeSet<(u32, u32, u32, CollisionKind)> {
        let horizon = paths.iter().map(Path::end).max().unwrap_or(0) + 2;
        let mut out = BTreeSet::new();
        for i in 0..paths.len() {
            for j in i + 1..paths.len() {
                let (a, b) = (&paths[i], &paths[j]);
                for t in now + 1..=horizon {
                    if a.at(t) == b.at(t) {
                        out.insert((t, i as u32, j as u32, CollisionKind::Vertex));
                    }
                    if a.at(t - 1) == b.at(t) && a.at(t) == b.at(t - 1) && a.at(t) != a.at(t - 1) {
                        out.insert((t, i as u32, j as u32, CollisionKind::Swap));
                    }
                }
            }
        }
        out
    }

    fn pairs(set: &BTreeSet<(u32, u32, u32, CollisionKind)>) -> BTreeSet<(u32, u32)> {
        set.iter().map(|&(_, i, j, _)| (i, j)).collect()
    }

    /// The first conflict time of each pair.
    fn firsts(set: &BTreeSet<(u32, u32, u32, CollisionKind)>) -> BTreeSet<(u32, u32, u32)> {
        let mut seen = BTreeSet::new();
        let mut out = BTreeSet::new();
        for &(t, i, j, _) in set {
            if seen.insert((i, j)) {
                out.insert((i, j, t));
            }
        }
        out
    }

    fn found(search: &CollisionSearch) -> BTreeSet<(u32, u32, u32, CollisionKind)> {
        search
            .known()
            .iter()
            .map(|c| (c.time, c.robots.0, c.robots.1, c.kind))
            .collect()
    }

    #[test]
    fn finds_vertex_swap_and_parked_collisions() {
        // Cells on a 10-wide row: robot 0 goes 0→4, robot 1 goes 4→0 (head-on),
        // robot 2 is parked on 6, robot 3 goes 5→7 across robot 2.
        let paths = vec![
            Path::new(0, vec![0, 1, 2, 3, 4]),
            Path::new(0, vec![4, 3, 2, 1, 0]),
            Path::stay(0, 6),
            Path::new(0, vec![5, 6, 7]),
        ];
        let mut s = CollisionSearch::new(10, paths.clone());
        for r in 0..4 {
            s.search(r, 0);
        }
        let f = found(&s);
        assert!(f.contains(&(2, 0, 1, CollisionKind::Vertex)));
        assert!(f.contains(&(1, 2, 3, CollisionKind::Vertex)));
        let brute = brute_force(&paths, 0);
        assert!(f.is_subset(&brute));
        assert_eq!(firsts(&f), firsts(&brute));
    }

    #[test]
    fn detects_a_swap_between_neighbours() {
        let paths = vec![Path::new(0, vec![0, 1]), Path::new(0, vec![1, 0])];
        let mut s = CollisionSearch::new(4, paths);
        s.search(0, 0);
        let c = *s.known().first().unwrap();
        assert_eq!(c.kind, CollisionKind::Swap);
        assert_eq!((c.time, c.cells), (1, (0, 1)));
        // Searching from the other side yields the same identity.
        s.search(1, 0);
        assert_eq!(s.known().len(), 1);
    }

    #[test]
    fn waiting_together_is_one_collision() {
        let paths = vec![
            Path::new(0, vec![0, 1, 1, 1, 2]),
            Path::new(0, vec![3, 1, 1, 1, 4]),
        ];
        let mut s = CollisionSearch::new(5, paths);
        s.search(0, 0);
        assert_eq!(s.known().len(), 1);
        assert_eq!(s.known().first().unwrap().time, 1);
    }

    #[test]
    fn matches_brute_force_on_random_paths() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let (w, h) = (6u32, 6u32);
        for _ in 0..200 {
            let n = rng.random_range(2..6);
            let mut paths = Vec::new();
            for _ in 0..n {
                let mut c = rng.random_range(0..w * h);
                let mut cells = vec![c];
                for _ in 0..rng.random_range(0..12) {
                    let (x, y) = (c % w, c / w);
                    let options: Vec<u32> = [
                        (y > 0).then(|| c - w),
                        (x + 1 < w).then(|| c + 1),
                        (y + 1 < h).then(|| c + w),
                        (x > 0).then(|| c - 1),
                        Some(c),
                    ]
                    .into_iter()
                    .flatten()
                    .collect();
                    c = options[rng.random_range(0..options.len())];
                    cells.push(c);
                }
                paths.push(Path::new(0, cells));
            }
            let mut s = CollisionSearch::new((w * h) as usize, paths.clone());
            for r in 0..n {
                s.search(r, 0);
            }
            let expected = brute_force(&paths, 0);
            let ours = found(&s);
            assert!(ours.is_subset(&expected));
            assert_eq!(pairs(&ours), pairs(&expected));
            assert_eq!(firsts(&ours), firsts(&expected));
        }
    }

    /// (cell, and the two numbers of an entry).
    type Entry = (usize, u32, u32);

    /// Every index entry (visits, then parked robots), in a canonical order.
    fn entries(index: &SpaceTimeIndex) -> (Vec<Entry>, Vec<Entry>) {
        let mut visits = Vec::new();
        let mut parked = Vec::new();
        for c in 0..index.cells() {
            let any = !index.visits(c as Cell).is_empty() || !index.parked(c as Cell).is_empty();
            assert_eq!(index.is_busy(c as Cell), any, "the busy bit of cell {c}");
            visits.extend(index.visits(c as Cell).iter().map(|&(t, r)| (c, t, r)));
            let mut p: Vec<_> = index
                .parked(c as Cell)
                .iter()
                .map(|&(r, t)| (c, r, t))
                .collect();
            p.sort_unstable();
            parked.extend(p);
        }
        (visits, parked)
    }

    #[test]
    fn changing_paths_leaves_the_index_as_built_from_scratch() {
        // The whole paths, and an index horizon of 3 steps past now.
        for horizon in [None, Some(3)] {
            for forget in [false, true] {
                paths_changed_at_random(|_| horizon, forget);
            }
        }
    }

    #[test]
    fn a_moving_horizon_leaves_the_index_as_built_from_scratch() {
        // The horizon shrinks, grows and goes (a joint plan's window as ω̂ moves).
        let horizon = |now: u32| [None, Some(1), Some(5), Some(2), None][now as usize % 5];
        for forget in [false, true] {
            paths_changed_at_random(horizon, forget);
        }
    }

    /// Random changes of four paths; after each, the index equals one built from scratch
    /// (limited to `horizon` steps past now, as a simulation does; with `forget`, the past
    /// forgotten at each time, as a simulation does too).
    fn paths_changed_at_random(horizon: impl Fn(u32) -> Option<u32>, forget: bool) {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        let cells = 12u32;
        let walk = |rng: &mut rand_chacha::ChaCha8Rng, len: usize| -> Vec<Cell> {
            (0..len).map(|_| rng.random_range(0..cells)).collect()
        };
        let mut paths: Vec<Path> = (0..4)
            .map(|_| {
                let len = rng.random_range(1..10);
                Path::new(0, walk(&mut rng, len))
            })
            .collect();
        let until = |now: u32| horizon(now).map_or(u32::MAX, |h| now + h + 1);
        let mut index = SpaceTimeIndex::new(cells as usize, paths.clone());
        index.limit(until(0));
        for step in 0..2000u32 {
            let k = rng.random_range(0..paths.len());
            let now = step / 50;
            index.set_horizon(until(now));
            if forget {
                index.forget_before(now);
            }
            let mut p = paths[k].clone();
            match rng.random_range(0..5) {
                // A detour: a stretch replaced by one as long, or longer.
                0 | 1 => {
                    p.rebase(now.min(p.end()));
                    let a = rng.random_range(p.start()..=p.end());
                    let b = rng.random_range(a..=p.end());
                    let extra = rng.random_range(0..3) * usize::from(rng.random_bool(0.5));
                    let stretch = walk(&mut rng, (b - a + 1) as usize + extra);
                    p.splice(a, b, &stretch);
                }
                2 => p.wait_at(now.max(p.start())),
                3 => {
                    let len = rng.random_range(1..10);
                    p = Path::new(now, walk(&mut rng, len));
                }
                _ => p.rebase(now),
            }
            index.set_path(k as u32, p.clone());
            paths[k] = p;
            let mut fresh = SpaceTimeIndex::new(cells as usize, paths.clone());
            fresh.limit(until(now));
            if forget {
                fresh.forget_before(now);
            }
            assert_eq!(
                entries(&index),
                entries(&fresh),
                "step {step}, {:?}, forget {forget}",
                horizon(now)
            );
        }
    }

    /// Cells of the 4×4 grid of the random walks.
    const WALK_CELLS: u32 = 16;

    /// A random walk of `len` cells from `from` on that grid; it waits at least one move in three.
    fn walk(rng: &mut rand_chacha::ChaCha8Rng, from: Cell, len: usize) -> Vec<Cell> {
        walk_on(rng, 4, from, len)
    }

    /// A random walk of `len` cells from `from` on a `w` × `w` grid, as [`walk`].
    fn walk_on(rng: &mut rand_chacha::ChaCha8Rng, w: u32, from: Cell, len: usize) -> Vec<Cell> {
        use rand::Rng;
        let cells = w * w;
        let mut c = from;
        let mut out = vec![c];
        for _ in 1..len {
            let options: Vec<Cell> = [
                (c >= w).then(|| c - w),
                (c % w + 1 < w).then(|| c + 1),
                (c + w < cells).then(|| c + w),
                (c % w > 0).then(|| c - 1),
                Some(c),
                Some(c),
            ]
            .into_iter()
            .flatten()
            .collect();
            c = options[rng.random_range(0..options.len())];
            out.push(c);
        }
        out
    }

    #[test]
    fn advancing_on_several_threads_knows_what_one_thread_knows() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let w = 48u32;
        let n = PARALLEL_ADVANCE + 52;
        let paths: Vec<Path> = (0..n)
            .map(|_| {
                let (from, len) = (rng.random_range(0..w * w), rng.random_range(1..20));
                Path::new(0, walk_on(&mut rng, w, from, len))
            })
            .collect();
        let known_on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("a pool");
            pool.install(|| {
                let mut s = CollisionSearch::new((w * w) as usize, paths.clone()).bounded();
                for now in 0..12 {
                    s.forget_past(now);
                    s.advance(now, now + 3);
                }
                let lists: Vec<Vec<Collision>> =
                    (0..n as u32).map(|r| s.collisions_of(r).to_vec()).collect();
                (s.known().clone(), lists)
            })
        };
        let one = known_on(1);
        assert!(one.0.len() > 1000, "a crowd with many collisions");
        assert_eq!(one, known_on(2));
    }

    #[test]
    fn searching_from_the_first_change_equals_searching_everything() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        let cells = WALK_CELLS;
        for case in 0..1000 {
            let n = rng.random_range(2..6);
            let mut paths: Vec<Path> = (0..n)
                .map(|_| {
                    let (from, len) = (rng.random_range(0..cells), rng.random_range(1..14));
                    Path::new(0, walk(&mut rng, from, len))
                })
                .collect();
            // The reference searches every changed path whole (the search before paths were
            // searched from their first change only).
            let mut s = CollisionSearch::new(cells as usize, paths.clone());
            let mut whole = CollisionSearch::new(cells as usize, paths.clone());
            for r in 0..n as u32 {
                s.search(r, 0);
                whole.search(r, 0);
            }
            for now in 0..30u32 {
                s.forget_past(now);
                whole.forget_past(now);
                // Change some paths from a random time on, keeping what came before.
                for _ in 0..rng.random_range(0..3) {
                    let k = rng.random_range(0..n);
                    let mut p = paths[k].clone();
                    p.rebase(now);
                    let cut = rng.random_range(now..=p.end() + 2);
                    let keep: Vec<Cell> = (now..cut).map(|t| p.at(t)).collect();
                    let at = p.at(cut);
                    let len = rng.random_range(1..12);
                    let mut cells_new = keep;
                    cells_new.extend(walk(&mut rng, at, len));
                    if rng.random_bool(0.3) {
                        // A wait inserted now, as the safety check does.
                        p.wait_at(now);
                    } else {
                        p = Path::new(now, cells_new);
                    }
                    s.set_path(k as u32, p.clone());
                    whole.set_path(k as u32, p.clone());
                    paths[k] = p;
                    s.search(k as u32, now);
                    whole.search_whole(k as u32, now);
                }
                assert_eq!(s.known(), whole.known(), "case {case}, now {now}");
                for r in 0..n as u32 {
                    assert_eq!(s.collisions_of(r), whole.collisions_of(r), "robot {r}");
                }
            }
        }
    }

    #[test]
    fn a_bounded_search_knows_what_a_whole_one_knows_up_to_its_bound() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(33);
        let cells = WALK_CELLS;
        let mut compared = 0usize;
        for case in 0..1000 {
            let n = rng.random_range(2..7);
            let mut paths: Vec<Path> = (0..n)
                .map(|_| {
                    let (from, len) = (rng.random_range(0..cells), rng.random_range(1..16));
                    Path::new(0, walk(&mut rng, from, len))
                })
                .collect();
            let mut whole = CollisionSearch::new(cells as usize, paths.clone());
            let mut bounded = CollisionSearch::new(cells as usize, paths.clone()).bounded();
            bounded.advance(0, rng.random_range(2..6));
            for r in 0..n as u32 {
                whole.search(r, 0);
                bounded.search(r, 0);
            }
            for now in 0..30u32 {
                whole.forget_past(now);
                bounded.forget_past(now);
                // As in a step: the bound moves on before the changed paths are searched.
                bounded.advance(now, now + rng.random_range(2..6));
                for _ in 0..rng.random_range(0..3) {
                    let k = rng.random_range(0..n);
                    let mut p = paths[k].clone();
                    p.rebase(now);
                    if rng.random_bool(0.3) {
                        p.wait_at(now);
                    } else {
                        let cut = rng.random_range(now..=p.end() + 2);
                        let mut cells_new: Vec<Cell> = (now..cut).map(|t| p.at(t)).collect();
                        let len = rng.random_range(1..12);
                        cells_new.extend(walk(&mut rng, p.at(cut), len));
                        p = Path::new(now, cells_new);
                    }
                    whole.set_path(k as u32, p.clone());
                    bounded.set_path(k as u32, p.clone());
                    paths[k] = p;
                    whole.search(k as u32, now);
                    bounded.search(k as u32, now);
                }
                let until = bounded.covered;
                let expected: BTreeSet<Collision> = whole
                    .known()
                    .iter()
                    .filter(|c| c.time <= until)
                    .copied()
                    .collect();
                assert_eq!(bounded.known(), &expected, "case {case}, now {now}");
                for r in 0..n as u32 {
                    let mine: Vec<Collision> = whole
                        .collisions_of(r)
                        .iter()
                        .filter(|c| c.time <= until)
                        .copied()
                        .collect();
                    assert_eq!(bounded.collisions_of(r), &mine[..], "robot {r}");
                }
                compared += expected.len();
            }
        }
        assert!(compared > 10_000, "the cases meet often enough: {compared}");
    }

    #[test]
    fn a_changed_path_replaces_its_collisions() {
        let paths = vec![Path::new(0, vec![0, 1, 2]), Path::new(0, vec![2, 1, 0])];
        let mut s = CollisionSearch::new(9, paths);
        s.search(0, 0);
        assert_eq!(s.known().len(), 1);
        s.set_path(1, Path::new(0, vec![2, 5, 8]));
        s.search(1, 0);
        assert!(s.known().is_empty());
        s.forget_past(10);
        assert!(s.known().is_empty());
    }
}
