//! The space-time reservation table: which robot holds which cell at which time, along the
//! robots' planned paths. One table serves every search that must keep clear of the other
//! robots: the collision search (cf) looks a path's (cell, time) pairs up in it, the collision
//! avoidance reads its free space from it, the space-time replans and the safe-interval
//! planner ([`crate::mapf::sipp`]) plan around it.
//!
//! Per cell it keeps the visits (time, robot) of every path before its end, sorted, and the
//! robots whose paths end there (parked from their end on, for ever). A robot may be absent
//! (no path in the table: a joint planner takes a robot out while it plans it again) or hold a
//! cell for a few steps without a path ([`SpaceTimeIndex::hold`]: a robot not yet planned
//! keeps its cell for the first step).

use crate::map::Cell;
use crate::path::Path;
use crate::planning::Reservations;

/// Which robots hold which cell at which time.
#[derive(Debug, Clone)]
pub(crate) struct SpaceTimeIndex {
    /// Per cell: (time, robot) for every time a robot's path is there before its end, sorted.
    visits: Vec<Vec<(u32, u32)>>,
    /// Per cell: (robot, time) of each robot whose path ends there, from that time on.
    parked: Vec<Vec<(u32, u32)>>,
    paths: Vec<Path>,
    /// Per robot: whether its path is in the table ([`SpaceTimeIndex::remove`] takes it out).
    present: Vec<bool>,
    /// Visits are indexed at times before this one only (`u32::MAX`: the whole paths; see
    /// [`SpaceTimeIndex::limit`]).
    until: u32,
    /// Visits are indexed at this time and later only: the past is forgotten
    /// ([`SpaceTimeIndex::forget_before`]).
    since: u32,
    /// One bit a cell: set where the cell has visits or parked robots (a search reads the
    /// bitmap, a few KB, before the cell's lists, which are elsewhere in memory).
    busy: Vec<u64>,
}

impl SpaceTimeIndex {
    /// An index over a map of `cells` cells holding `paths` (robot k's at index k).
    pub fn new(cells: usize, paths: Vec<Path>) -> Self {
        let mut index = Self {
            visits: vec![Vec::new(); cells],
            parked: vec![Vec::new(); cells],
            paths: Vec::new(),
            present: vec![true; paths.len()],
            until: u32::MAX,
            since: 0,
            busy: vec![0; cells.div_ceil(64)],
        };
        for (k, p) in paths.iter().enumerate() {
            index.insert(k as u32, p);
        }
        index.paths = paths;
        index
    }

    /// A table over a map of `cells` cells for `robots` robots, none of them in it yet.
    pub fn empty(cells: usize, robots: usize) -> Self {
        Self {
            visits: vec![Vec::new(); cells],
            parked: vec![Vec::new(); cells],
            paths: vec![Path::stay(0, 0); robots],
            present: vec![false; robots],
            until: u32::MAX,
            since: 0,
            busy: vec![0; cells.div_ceil(64)],
        }
    }

    /// Number of cells of the map.
    #[cfg(test)]
    pub fn cells(&self) -> usize {
        self.visits.len()
    }

    /// Whether robot `robot`'s path is in the table.
    pub fn is_present(&self, robot: u32) -> bool {
        self.present[robot as usize]
    }

    /// The visits of `cell`: (time, robot) of every path there before its end, sorted (from
    /// the time the past was forgotten up to the index horizon).
    #[inline]
    pub fn visits(&self, cell: Cell) -> &[(u32, u32)] {
        &self.visits[cell as usize]
    }

    /// Whether `cell` has visits or parked robots (else no robot of the table is ever there).
    #[inline]
    pub fn is_busy(&self, cell: Cell) -> bool {
        self.busy[cell as usize / 64] & (1 << (cell % 64)) != 0
    }

    /// Bring `cell`'s bit of `busy` up to date (after a change of its lists).
    #[inline]
    fn update_busy(&mut self, cell: usize) {
        let bit = 1u64 << (cell % 64);
        if self.visits[cell].is_empty() && self.parked[cell].is_empty() {
            self.busy[cell / 64] &= !bit;
        } else {
            self.busy[cell / 64] |= bit;
        }
    }

    /// The robots parked on `cell`: (robot, time) of every path that ends there.
    #[inline]
    pub fn parked(&self, cell: Cell) -> &[(u32, u32)] {
        &self.parked[cell as usize]
    }

    /// Take robot `robot`'s path out of the table (it keeps no cell at any time until
    /// [`SpaceTimeIndex::set_path`] puts a path in again); gives the path.
    pub fn remove(&mut self, robot: u32) -> Path {
        let k = robot as usize;
        let path = std::mem::replace(&mut self.paths[k], Path::stay(0, 0));
        if self.present[k] {
            self.remove_visits(robot, &path, path.start(), path.end());
            self.parked[path.last() as usize].retain(|&(r, _)| r != robot);
            self.update_busy(path.last() as usize);
            self.present[k] = false;
        }
        path
    }

    /// Robot `robot`, absent, holds `cell` at times `from..=until` (visits without a path: a
    /// robot not yet planned keeps its cell while the others are planned around it).
    pub fn hold(&mut self, robot: u32, cell: Cell, from: u32, until: u32) {
        debug_assert!(!self.present[robot as usize]);
        let visits = &mut self.visits[cell as usize];
        for t in from.max(self.since)..=until.min(self.until.saturating_sub(1)) {
            let entry = (t, robot);
            let at = visits.partition_point(|&v| v < entry);
            visits.insert(at, entry);
        }
        self.update_busy(cell as usize);
    }

    /// Drop what [`SpaceTimeIndex::hold`] held.
    pub fn release(&mut self, robot: u32, cell: Cell, from: u32, until: u32) {
        let visits = &mut self.visits[cell as usize];
        for t in from..=until {
            if let Ok(at) = visits.binary_search(&(t, robot)) {
                visits.remove(at);
            }
        }
        self.update_busy(cell as usize);
    }

    /// Number of robots.
    pub fn robots(&self) -> usize {
        self.paths.len()
    }

    /// Robot `robot`'s indexed path.
    pub fn path(&self, robot: u32) -> &Path {
        &self.paths[robot as usize]
    }

    /// All indexed paths, in robot order.
    pub fn paths(&self) -> &[Path] {
        &self.paths
    }

    /// Robot `robot`'s cell at time `t`.
    #[inline]
    pub fn position(&self, robot: u32, t: u32) -> Cell {
        self.paths[robot as usize].at(t)
    }

    fn insert(&mut self, robot: u32, path: &Path) {
        self.insert_visits(robot, path, path.start(), path.end());
        self.parked[path.last() as usize].push((robot, path.end()));
        self.update_busy(path.last() as usize);
    }

    /// Index only the visits at times before `until` from now on (the index horizon): the
    /// visits at `until` and later are dropped, and [`SpaceTimeIndex::extend`] adds them as
    /// time goes on. What lies beyond is unknown to every query of visits (the robots parked
    /// at their paths' ends stay known at any time).
    pub fn limit(&mut self, until: u32) {
        self.until = until;
        for visits in &mut self.visits {
            visits.truncate(visits.partition_point(|&(t, _)| t < until));
        }
        for c in 0..self.visits.len() {
            self.update_busy(c);
        }
    }

    /// With an index horizon: index every path's visits at times up to `until` (exclusive).
    /// Does nothing without a horizon or where `until` is indexed already.
    pub fn extend(&mut self, until: u32) {
        while self.until < until {
            let t = self.until;
            for (k, path) in self.paths.iter().enumerate() {
                if self.present[k] && path.start() <= t && t < path.end() {
                    // Every indexed time is earlier, and robots come in order: it goes last.
                    let c = path.at(t) as usize;
                    self.visits[c].push((t, k as u32));
                    self.busy[c / 64] |= 1 << (c % 64);
                }
            }
            self.until = t + 1;
        }
    }

    /// Move the index horizon to `until` (`u32::MAX`: none, the whole paths), shorter or
    /// longer: [`SpaceTimeIndex::limit`] or [`SpaceTimeIndex::extend`], and without a
    /// horizon every path's visits beyond the old one indexed again.
    pub fn set_horizon(&mut self, until: u32) {
        if until < self.until {
            self.limit(until);
        } else if until == u32::MAX {
            let from = self.until;
            self.until = u32::MAX;
            for k in 0..self.paths.len() {
                if self.present[k] {
                    let path = std::mem::replace(&mut self.paths[k], Path::stay(0, 0));
                    self.insert_visits(k as u32, &path, from, path.end());
                    self.paths[k] = path;
                }
            }
        } else {
            self.extend(until);
        }
    }

    /// Forget the visits at times before `t` (time has passed them: every query of the index
    /// is at the present or later). Each cell then holds only the visits still to come, which
    /// keeps its lookups short and spares the removal of a path's past when it is replaced.
    pub fn forget_before(&mut self, t: u32) {
        for x in self.since..t.min(self.until) {
            for (k, path) in self.paths.iter().enumerate() {
                if self.present[k] && path.start() <= x && x < path.end() {
                    // Earlier visits are gone: the entry is among the cell's first.
                    let c = path.at(x) as usize;
                    let visits = &mut self.visits[c];
                    if let Some(i) = visits.iter().position(|&e| e == (x, k as u32)) {
                        visits.remove(i);
                        if visits.is_empty() && self.parked[c].is_empty() {
                            self.busy[c / 64] &= !(1 << (c % 64));
                        }
                    }
                }
            }
        }
        self.since = self.since.max(t);
    }

    /// Index robot `robot`'s visits of `path` at times `from..to` (within the path's visits).
    fn insert_visits(&mut self, robot: u32, path: &Path, from: u32, to: u32) {
        let from = from.max(path.start()).max(self.since);
        for t in from..to.min(path.end()).min(self.until) {
            let c = path.at(t) as usize;
            let visits = &mut self.visits[c];
            let entry = (t, robot);
            // Most paths are indexed in time order, so the entry usually goes last.
            let at = match visits.last() {
                Some(&last) if last > entry => visits.partition_point(|&v| v < entry),
                _ => visits.len(),
            };
            visits.insert(at, entry);
            self.busy[c / 64] |= 1 << (c % 64);
        }
    }

    /// Drop robot `robot`'s visits of `path` at times `from..to` from the index.
    fn remove_visits(&mut self, robot: u32, path: &Path, from: u32, to: u32) {
        let from = from.max(path.start()).max(self.since);
        for t in from..to.min(path.end()).min(self.until) {
            let c = path.at(t) as usize;
            let visits = &mut self.visits[c];
            if let Ok(at) = visits.binary_search(&(t, robot)) {
                visits.remove(at);
                if visits.is_empty() && self.parked[c].is_empty() {
                    self.busy[c / 64] &= !(1 << (c % 64));
                }
            }
        }
    }

    /// The robots whose paths are on `cell` at time `t` before their ends.
    #[inline]
    fn moving(&self, cell: Cell, t: u32) -> impl Iterator<Item = u32> + '_ {
        let visits = &self.visits[cell as usize];
        let from = visits.partition_point(|&(u, _)| u < t);
        visits[from..]
            .iter()
            .take_while(move |&&(u, _)| u == t)
            .map(|&(_, r)| r)
    }

    /// Replace robot `robot`'s path. Only the entries of the times where the two paths differ
    /// are touched: a detour or a repair keeps the path before it, and where it adds no
    /// delay, after it too.
    pub fn set_path(&mut self, robot: u32, path: Path) {
        if !self.present[robot as usize] {
            self.insert(robot, &path);
            self.present[robot as usize] = true;
            self.paths[robot as usize] = path;
            return;
        }
        let old = std::mem::replace(&mut self.paths[robot as usize], Path::stay(0, 0));
        // Both paths hold visits (times before their ends) on s0..lo, and the same cells there.
        let s0 = old.start().max(path.start());
        let both = old.end().min(path.end());
        let mut lo = s0;
        while lo < both && old.at(lo) == path.at(lo) {
            lo += 1;
        }
        // Where both end on the same cell at the same time, they also agree on hi..end.
        let same_end = old.end() == path.end() && old.last() == path.last();
        let (old_hi, new_hi) = if same_end {
            let mut hi = path.end();
            while hi > lo && old.at(hi - 1) == path.at(hi - 1) {
                hi -= 1;
            }
            (hi, hi)
        } else {
            (old.end(), path.end())
        };
        self.remove_visits(robot, &old, old.start(), s0);
        self.remove_visits(robot, &old, lo, old_hi);
        self.insert_visits(robot, &path, path.start(), s0);
        self.insert_visits(robot, &path, lo, new_hi);
        if !same_end {
            self.parked[old.last() as usize].retain(|&(r, _)| r != robot);
            self.update_busy(old.last() as usize);
            self.parked[path.last() as usize].push((robot, path.end()));
            self.update_busy(path.last() as usize);
        }
        self.paths[robot as usize] = path;
    }

    /// The robots on `cell` at time `t`.
    #[inline]
    pub fn occupants(&self, cell: Cell, t: u32) -> impl Iterator<Item = u32> + '_ {
        let moving = self.moving(cell, t);
        let parked = self.parked[cell as usize]
            .iter()
            .filter(move |&&(_, from)| from <= t)
            .map(|&(r, _)| r);
        moving.chain(parked)
    }

    /// The robots whose paths hold one of `cells` at some time after `now`, in robot order,
    /// written into `out`: the robots whose remaining paths these cells block. Reads only the
    /// index entries of those cells, not every path.
    pub fn robots_crossing(&self, cells: &[Cell], now: u32, out: &mut Vec<u32>) {
        out.clear();
        for &c in cells {
            let visits = &self.visits[c as usize];
            let later = &visits[visits.partition_point(|&(t, _)| t <= now)..];
            out.extend(later.iter().map(|&(_, r)| r));
            let parked = self.parked[c as usize].iter();
            out.extend(parked.filter(|&&(_, end)| end > now).map(|&(r, _)| r));
        }
        out.sort_unstable();
        out.dedup();
    }

    /// A view of the index without robot `robot`: what `robot` must avoid.
    pub fn without(&self, robot: u32) -> IndexView<'_> {
        IndexView {
            index: self,
            exclude: robot,
        }
    }
}

/// The index seen by one robot: every other robot's (cell, time) pairs are reserved.
#[derive(Debug, Clone, Copy)]
pub(crate) struct IndexView<'a> {
    index: &'a SpaceTimeIndex,
    exclude: u32,
}

impl Reservations for IndexView<'_> {
    fn is_free(&self, cell: Cell, t: u32) -> bool {
        self.index.occupants(cell, t).all(|r| r == self.exclude)
    }

    fn edge_free(&self, from: Cell, to: Cell, t: u32) -> bool {
        self.index
            .occupants(to, t)
            .all(|r| r == self.exclude || self.index.position(r, t + 1) != from)
    }

    fn free_from(&self, cell: Cell, t: u32) -> bool {
        let i = self.index;
        i.visits[cell as usize]
            .iter()
            .all(|&(u, r)| r == self.exclude || u < t)
            && i.parked[cell as usize]
                .iter()
                .all(|&(r, _)| r == self.exclude)
    }

    fn free_for_ever_from(&self, cell: Cell) -> Option<u32> {
        let i = self.index;
        if i.parked[cell as usize]
            .iter()
            .any(|&(r, _)| r != self.exclude)
        {
            return None;
        }
        Some(
            i.visits[cell as usize]
                .iter()
                .filter(|&&(_, r)| r != self.exclude)
                .map(|&(u, _)| u + 1)
                .max()
                .unwrap_or(0),
        )
    }
}
