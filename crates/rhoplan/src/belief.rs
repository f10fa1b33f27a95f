//! Limited visibility and communication (the last two parameters of the paper's Table I):
//! what each robot knows of the map and of the other robots.
//!
//! The paper's robots see the whole map and every other path (visibility and communication
//! radius 80 cells on a 50×50 map). With a limited radius each robot holds its own *belief*
//! of the map ([`Knowledge`]):
//! - every step, after the environment change, robot k observes the true state of every cell
//!   within its visibility radius R_v (Euclidean distance between cell centres, in cells) and
//!   writes it into its belief, with the time of the observation;
//! - cells it never saw are as they were at t = 0, or free ([`UnseenCells`]);
//! - robots within the communication radius R_c of each other, and transitively their whole
//!   connected *group*, share their beliefs: for each cell the most recent observation in the
//!   group wins; every member then holds the merged belief. A group's id is its smallest robot
//!   index;
//! - robot k *knows* robot j (its planned path, and so its collisions with j) when both are in
//!   one group or j is within k's visibility radius. Both relations are symmetric, so a
//!   collision is known to both of its robots or to neither;
//! - ω̂ is estimated per robot from the cells it watched: cells it saw at this step and at its
//!   previous one (see [`Knowledge::observe`]).
//!
//! With both radii at least the map's diagonal, every belief equals the true map, there is one
//! group and every robot knows every other: the model is the paper's global one, bit for bit
//! (a test in `tests/integration/visibility.rs` runs both).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::analysis::EnvironmentAnalysis;
use crate::map::{Cell, Grid};
use crate::union_find::MinUnionFind;

/// A visibility or communication radius, in cells.
///
/// Written in configs and on the command line as a number of cells ≥ 0 (`10`, `2.5`) or as
/// `global` (also `inf`, `unlimited`): no limit, the paper's global knowledge (the default).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Radius {
    /// No limit: every cell and every robot is within reach.
    #[default]
    Global,
    /// Cells whose centre is at most this Euclidean distance away (finite, ≥ 0).
    Cells(f64),
}

/// Why a radius does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("radius '{0}' is not a number of cells ≥ 0 or 'global'")]
pub struct RadiusError(pub String);

impl Radius {
    /// Whether this is the unlimited radius.
    pub fn is_global(&self) -> bool {
        matches!(self, Radius::Global)
    }

    /// The radius in cells, or `None` when global.
    pub fn cells(self) -> Option<f64> {
        match self {
            Radius::Global => None,
            Radius::Cells(v) => Some(v),
        }
    }

    /// A radius of `cells` cells: `+∞` is [`Radius::Global`].
    ///
    /// # Errors
    /// [`RadiusError`] for a negative number or NaN.
    pub fn of(cells: f64) -> Result<Radius, RadiusError> {
        if cells == f64::INFINITY {
            Ok(Radius::Global)
        } else if cells.is_finite() && cells >= 0.0 {
            Ok(Radius::Cells(cells))
        } else {
            Err(RadiusError(cells.to_string()))
        }
    }

    /// Whether a cell at offset (dx, dy) from the centre is within the radius.
    #[inline]
    pub fn reaches(self, dx: i64, dy: i64) -> bool {
        match self {
            Radius::Global => true,
            Radius::Cells(r) => {
                // In floating point: exact below 2^53 (any map that fits in memory), and no
                // overflow on absurd sizes.
                let (x, y) = (dx as f64, dy as f64);
                x * x + y * y <= r * r
            }
        }
    }

    /// Whether cells `a` and `b` of `grid` are within the radius of each other.
    #[inline]
    pub fn links(self, grid: &Grid, a: Cell, b: Cell) -> bool {
        let (p, q) = (grid.position(a), grid.position(b));
        self.reaches(
            i64::from(p.x) - i64::from(q.x),
            i64::from(p.y) - i64::from(q.y),
        )
    }
}

impl FromStr for Radius {
    type Err = RadiusError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let text = s.trim().to_ascii_lowercase();
        match text.as_str() {
            "global" | "inf" | "infinity" | "unlimited" => Ok(Radius::Global),
            _ => text
                .parse::<f64>()
                .ok()
                .and_then(|v| Radius::of(v).ok())
                .ok_or_else(|| RadiusError(s.to_string())),
        }
    }
}

impl fmt::Display for Radius {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Radius::Global => write!(f, "global"),
            Radius::Cells(r) => write!(f, "{r}"),
        }
    }
}

impl Serialize for Radius {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Radius::Global => s.serialize_str("global"),
            Radius::Cells(r) => s.serialize_f64(*r),
        }
    }
}

impl<'de> Deserialize<'de> for Radius {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = Radius;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "a radius: a number of cells ≥ 0, or \"global\"")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Radius, E> {
                Radius::of(v).map_err(E::custom)
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Radius, E> {
                Radius::of(v as f64).map_err(E::custom)
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Radius, E> {
                Radius::of(v as f64).map_err(E::custom)
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Radius, E> {
                v.parse().map_err(E::custom)
            }
        }
        d.deserialize_any(Visitor)
    }
}

/// What a robot believes of a cell it has never seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UnseenCells {
    /// As it was at t = 0 (the robots are given the initial map).
    #[default]
    Initial,
    /// Free (the robots start with an empty map).
    Free,
}

impl UnseenCells {
    /// Whether this is the default, [`UnseenCells::Initial`].
    pub fn is_initial(&self) -> bool {
        matches!(self, UnseenCells::Initial)
    }
}

/// The settings of limited knowledge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KnowledgeSettings {
    /// The visibility radius R_v.
    pub visibility: Radius,
    /// The communication radius R_c.
    pub communication: Radius,
    /// What an unseen cell is believed to be.
    pub unseen: UnseenCells,
    /// Steps in the sliding window of each robot's ω̂.
    pub estimate_window: usize,
}

/// One row span of observed cells: `[y, x_first, x_last]` (both ends included).
pub type Span = [u32; 3];

/// What each robot knows: its belief of the map, its group and the robots it knows, and its
/// own estimate ω̂.
#[derive(Debug, Clone)]
pub struct Knowledge {
    settings: KnowledgeSettings,
    /// Per robot: the believed map.
    beliefs: Vec<Grid>,
    /// Per robot and cell: 1 + the time of the latest observation it holds (0: never seen).
    seen: Vec<Vec<u32>>,
    /// Per robot: its group's id (the smallest robot index in the group).
    groups: Vec<u32>,
    /// Per robot: its cell at the last observation, as (x, y).
    at: Vec<(i64, i64)>,
    /// Per robot: where it made its last observation.
    observed_from: Vec<Cell>,
    analysis: Vec<EnvironmentAnalysis>,
    omega_hat: Vec<f64>,
    spans: Vec<Span>,
    /// Per robot: the cells it saw at its last observation.
    views: Vec<Vec<Span>>,
    members: Vec<Vec<usize>>,
    /// Scratch of the merge: per cell, the newest stamp in the group and what it saw.
    best: Vec<(u32, bool)>,
    /// Scratch of the grouping.
    sets: MinUnionFind,
}

impl Knowledge {
    /// The robots' knowledge at t = 0: each robot observes from its start `positions[k]` on
    /// the true map `truth`, then the groups share.
    pub fn new(truth: &Grid, positions: &[Cell], settings: KnowledgeSettings) -> Self {
        let n = positions.len();
        let (prior, seen) = match settings.unseen {
            UnseenCells::Initial => (truth.clone(), 1),
            UnseenCells::Free => {
                let mut free = truth.clone();
                let obstacles: Vec<Cell> = truth.obstacles().collect();
                for c in obstacles {
                    free.set_blocked(c, false);
                }
                (free, 0)
            }
        };
        let mut k = Self {
            settings,
            beliefs: vec![prior; n],
            seen: vec![vec![seen; truth.len()]; n],
            groups: (0..n as u32).collect(),
            at: vec![(0, 0); n],
            observed_from: positions.to_vec(),
            analysis: vec![EnvironmentAnalysis::new(settings.estimate_window); n],
            omega_hat: vec![0.0; n],
            spans: Vec::new(),
            views: vec![Vec::new(); n],
            members: Vec::new(),
            best: Vec::new(),
            sets: MinUnionFind::default(),
        };
        for (robot, &start) in positions.iter().enumerate() {
            k.look(robot, truth, start, 0, None);
        }
        k.share(truth, positions);
        k
    }

    /// The settings.
    pub fn settings(&self) -> &KnowledgeSettings {
        &self.settings
    }

    /// Robot `robot`'s belief of the map.
    pub fn belief(&self, robot: usize) -> &Grid {
        &self.beliefs[robot]
    }

    /// Whether robot `i` knows robot `j` (same group, or within `i`'s visibility radius).
    #[inline]
    pub fn knows(&self, i: u32, j: u32) -> bool {
        let (i, j) = (i as usize, j as usize);
        self.groups[i] == self.groups[j] || {
            let (a, b) = (self.at[i], self.at[j]);
            self.settings.visibility.reaches(a.0 - b.0, a.1 - b.1)
        }
    }

    /// Every robot's group id (the smallest robot index of its group), in robot order.
    pub fn groups(&self) -> &[u32] {
        &self.groups
    }

    /// Robot `robot`'s estimate ω̂, in %.
    pub fn omega_hat(&self, robot: usize) -> f64 {
        self.omega_hat[robot]
    }

    /// The robots' mean ω̂ (exactly their common value when they all agree).
    pub fn mean_omega_hat(&self) -> f64 {
        let first = self.omega_hat.first().copied().unwrap_or(0.0);
        if self.omega_hat.iter().all(|&w| w == first) {
            first
        } else {
            self.omega_hat.iter().sum::<f64>() / self.omega_hat.len() as f64
        }
    }

    /// Step t's observation, after the environment change: every robot looks from its cell
    /// `positions[k]` at the true map, updates its belief and its ω̂, then each group shares.
    ///
    /// Robot k's observed rate of change is
    /// |cells it watched that became obstacles| / (D × |watched| / |E|) × 100, where the
    /// watched cells are those within its radius both now and at its previous observation (a
    /// change there happened during this step), D the number of dynamic obstacles and |E|
    /// the number of cells: the share of the dynamic obstacles expected in the watched area.
    /// Watching the whole map, this is the global rate of [`crate::analysis`] exactly. A step
    /// with no watched cell adds nothing to the window. `added` are the cells that became
    /// obstacles at this step.
    pub fn observe(
        &mut self,
        t: u32,
        truth: &Grid,
        positions: &[Cell],
        added: &[Cell],
        dynamic: usize,
    ) {
        for (robot, &here) in positions.iter().enumerate() {
            let before = self.observed_from[robot];
            let watched = self.look(robot, truth, here, t, Some(before));
            let v = self.settings.visibility;
            let appeared = added
                .iter()
                .filter(|&&c| v.links(truth, here, c) && v.links(truth, before, c))
                .count();
            if watched > 0 {
                let rate = if dynamic == 0 {
                    0.0
                } else {
                    let expected = dynamic as f64 * watched as f64 / truth.len() as f64;
                    appeared as f64 / expected * 100.0
                };
                self.omega_hat[robot] = self.analysis[robot].observe_rate(rate);
            }
            self.observed_from[robot] = here;
        }
        self.share(truth, positions);
    }

    /// Robot `robot` ran into `cell` at time `t` (its move was refused): it now knows the
    /// cell is an obstacle.
    pub fn bump(&mut self, robot: usize, cell: Cell, t: u32) {
        self.beliefs[robot].set_blocked(cell, true);
        self.seen[robot][cell as usize] = t + 1;
    }

    /// The cells robot `robot` saw at its last observation, as row spans in row order.
    pub fn view(&self, robot: usize) -> &[Span] {
        &self.views[robot]
    }

    /// Robot `robot` observes from `here` at time `t`; returns how many of the cells it saw
    /// were also within its radius of `before` (its previous observation point).
    fn look(
        &mut self,
        robot: usize,
        truth: &Grid,
        here: Cell,
        t: u32,
        before: Option<Cell>,
    ) -> u64 {
        let v = self.settings.visibility;
        // The disk seen from `before` is the robot's last view (`before` is where it was
        // observed from): reuse it, and keep the new one in its place.
        let mut spans = std::mem::take(&mut self.spans);
        disk(v, truth, here, &mut spans);
        let mut old = std::mem::replace(&mut self.views[robot], spans);
        if before.is_none() {
            old.clear();
        }
        let spans = &self.views[robot];
        let belief = &mut self.beliefs[robot];
        let seen = &mut self.seen[robot];
        let mut watched = 0;
        for &[y, x0, x1] in spans {
            let row = truth.cell(0, y) as usize;
            let (a, b) = (row + x0 as usize, row + x1 as usize);
            seen[a..=b].fill(t + 1);
            // Only the cells whose state differs from the belief are written, found 64 at a
            // time in the passable bitmaps.
            let words = truth.row_words();
            for w in x0 as usize / 64..=x1 as usize / 64 {
                let at = y as usize * words + w;
                let lo = (x0 as usize).max(w * 64) - w * 64;
                let hi = (x1 as usize).min(w * 64 + 63) - w * 64;
                let mask = (u64::MAX >> (63 - hi)) & (u64::MAX << lo);
                let mut diff = (truth.passable_bits()[at] ^ belief.passable_bits()[at]) & mask;
                while diff != 0 {
                    let bit = diff.trailing_zeros() as usize;
                    diff &= diff - 1;
                    let c = (row + w * 64 + bit) as Cell;
                    belief.set_blocked(c, truth.is_blocked(c));
                }
            }
            // The cells of this row also seen from `before`: the overlap of the two spans (the
            // old disk's rows are consecutive).
            let old_row = old
                .first()
                .and_then(|first| y.checked_sub(first[0]))
                .and_then(|i| old.get(i as usize));
            if let Some(&[_, p0, p1]) = old_row {
                let (lo, hi) = (x0.max(p0), x1.min(p1));
                if lo <= hi {
                    watched += u64::from(hi - lo + 1);
                }
            }
        }
        self.spans = old;
        watched
    }

    /// Form the groups (connected components of the communication graph), the known
    /// relation, and merge each group's beliefs.
    fn share(&mut self, grid: &Grid, positions: &[Cell]) {
        let n = positions.len();
        let c = self.settings.communication;
        // A group's id is its smallest robot.
        let sets = &mut self.sets;
        sets.reset(n);
        for i in 0..n {
            for j in i + 1..n {
                if c.links(grid, positions[i], positions[j]) {
                    sets.union(i as u32, j as u32);
                }
            }
        }
        self.members.iter_mut().for_each(Vec::clear);
        self.members.resize(n, Vec::new());
        for k in 0..n {
            let g = self.sets.find(k as u32) as usize;
            self.groups[k] = g as u32;
            self.members[g].push(k);
        }
        for (at, &c) in self.at.iter_mut().zip(positions) {
            let p = grid.position(c);
            *at = (i64::from(p.x), i64::from(p.y));
        }
        // Per cell, the group's newest observation (the first member holding it, in index
        // order: observations of one time agree, they saw the same true map), then every
        // member takes it where its own is older.
        let mut best = std::mem::take(&mut self.best);
        for members in &self.members {
            if members.len() < 2 {
                continue;
            }
            best.clear();
            best.resize(grid.len(), (0, false));
            for &k in members {
                let (seen, belief) = (&self.seen[k], &self.beliefs[k]);
                for ((b, &stamp), &blocked) in best.iter_mut().zip(seen).zip(belief.blocked_cells())
                {
                    if stamp > b.0 {
                        *b = (stamp, blocked);
                    }
                }
            }
            for &k in members {
                let (seen, belief) = (&mut self.seen[k], &mut self.beliefs[k]);
                for (cell, (&(stamp, blocked), own)) in best.iter().zip(seen.iter_mut()).enumerate()
                {
                    if *own < stamp {
                        *own = stamp;
                        belief.set_blocked(cell as Cell, blocked);
                    }
                }
            }
        }
        self.best = best;
    }
}

/// The cells of `grid` within radius `r` of `centre`, as row spans.
fn disk(r: Radius, grid: &Grid, centre: Cell, out: &mut Vec<Span>) {
    let (width, height) = (grid.width(), grid.height());
    out.clear();
    let p = grid.position(centre);
    let (cx, cy) = (i64::from(p.x), i64::from(p.y));
    let (w, h) = (i64::from(width), i64::from(height));
    let reach = match r {
        Radius::Global => w.max(h),
        Radius::Cells(r) => (r.floor() as i64).min(w.max(h)),
    };
    for y in (cy - reach).max(0)..=(cy + reach).min(h - 1) {
        let dy = y - cy;
        // The widest half-width dx with (dx, dy) inside, found from the root then checked with
        // the same test as everywhere else.
        let mut dx = match r {
            Radius::Global => w,
            Radius::Cells(r) => ((r * r - (dy * dy) as f64).max(0.0).sqrt().floor() as i64).min(w),
        };
        while dx > 0 && !r.reaches(dx, dy) {
            dx -= 1;
        }
        while dx < w && r.reaches(dx + 1, dy) {
            dx += 1;
        }
        let x0 = (cx - dx).max(0);
        let x1 = (cx + dx).min(w - 1);
        out.push([y as u32, x0 as u32, x1 as u32]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(v: Radius, c: Radius) -> KnowledgeSettings {
        KnowledgeSettings {
            visibility: v,
            communication: c,
            unseen: UnseenCells::Initial,
            estimate_window: 20,
        }
    }

    #[test]
    fn radii_parse_and_print() {
        assert_eq!("global".parse(), Ok(Radius::Global));
        assert_eq!("inf".parse(), Ok(Radius::Global));
        assert_eq!(" 2.5 ".parse(), Ok(Radius::Cells(2.5)));
        assert_eq!("0".parse(), Ok(Radius::Cells(0.0)));
        for bad in ["-1", "nan", "x", ""] {
            assert!(bad.parse::<Radius>().is_err(), "{bad}");
        }
        assert_eq!(Radius::Cells(80.0).to_string(), "80");
        let r: Radius = serde_json::from_str("3").unwrap();
        assert_eq!(r, Radius::Cells(3.0));
        assert!(serde_json::from_str::<Radius>("-3").is_err());
        assert_eq!(
            serde_json::to_string(&Radius::Global).unwrap(),
            "\"global\""
        );
    }

    #[test]
    fn the_disk_is_euclidean_and_clipped() {
        let grid = Grid::new(9, 9).unwrap();
        let mut spans = Vec::new();
        disk(Radius::Cells(2.0), &grid, grid.cell(4, 4), &mut spans);
        let widths: Vec<u32> = spans.iter().map(|s| s[2] - s[1] + 1).collect();
        // dy = ±2: only dx = 0; dy = ±1: dx ≤ 1 (1 + 1 ≤ 4, 4 + 1 > 4); dy = 0: dx ≤ 2.
        assert_eq!(widths, vec![1, 3, 5, 3, 1]);
        disk(Radius::Cells(1.5), &grid, grid.cell(0, 0), &mut spans);
        assert_eq!(spans, vec![[0, 0, 1], [1, 0, 1]]);
        disk(Radius::Cells(0.0), &grid, grid.cell(3, 5), &mut spans);
        assert_eq!(spans, vec![[5, 3, 3]]);
        disk(Radius::Global, &grid, grid.cell(3, 5), &mut spans);
        assert_eq!(spans.len(), 9);
        assert!(spans.iter().all(|s| s[1] == 0 && s[2] == 8));
    }

    #[test]
    fn a_robot_sees_only_its_surroundings_and_groups_share() {
        // 20×1 corridor; robots at x = 0, 2 and 15; visibility 1, communication 3.
        let mut truth = Grid::new(20, 1).unwrap();
        let r = [0, 2, 15];
        let mut k = Knowledge::new(&truth, &r, settings(Radius::Cells(1.0), Radius::Cells(3.0)));
        assert_eq!(k.groups(), &[0, 0, 2]);
        assert!(k.knows(0, 1) && k.knows(1, 0));
        assert!(!k.knows(0, 2) && !k.knows(2, 1));
        // Obstacles appear at 3 (seen by robot 1 only) and 10 (seen by nobody).
        truth.set_blocked(3, true);
        truth.set_blocked(10, true);
        k.observe(1, &truth, &r, &[3, 10], 2);
        // Robot 0 learns of 3 from robot 1; robot 2 does not; nobody knows of 10.
        assert!(k.belief(0).is_blocked(3) && k.belief(1).is_blocked(3));
        assert!(!k.belief(2).is_blocked(3));
        assert!((0..3).all(|i| !k.belief(i).is_blocked(10)));
        // Robot 1 watched cells 1, 2, 3 (3 of 20), one of them changed, 2 dynamic obstacles:
        // rate = 1 / (2 × 3 / 20) × 100.
        assert_eq!(k.omega_hat(1), 1.0 / (2.0 * 3.0 / 20.0) * 100.0);
        assert_eq!(k.omega_hat(0), 0.0);
        assert_eq!(k.view(2), vec![[0, 14, 16]]);
    }

    #[test]
    fn global_radii_know_everything() {
        let mut truth = Grid::new(6, 6).unwrap();
        let r = [0, 35];
        let mut k = Knowledge::new(&truth, &r, settings(Radius::Cells(80.0), Radius::Global));
        truth.set_blocked(20, true);
        k.observe(1, &truth, &r, &[20], 4);
        assert_eq!(k.belief(0), &truth);
        assert_eq!(k.belief(1), &truth);
        assert_eq!(k.groups(), &[0, 0]);
        // The global rate: 1 of 4 dynamic obstacles.
        assert_eq!(k.omega_hat(0), 25.0);
        assert_eq!(k.mean_omega_hat(), 25.0);
    }

    #[test]
    fn observation_finds_changes_across_the_words_of_wide_rows() {
        let mut truth = Grid::new(130, 3).unwrap();
        for c in [5, 63, 64, 200, 300, 389] {
            truth.set_blocked(c, true);
        }
        let r = [truth.cell(65, 1), truth.cell(0, 0)];
        for v in [Radius::Global, Radius::Cells(200.0), Radius::Cells(64.5)] {
            let mut k = Knowledge::new(&truth, &r, settings(v, Radius::Cells(0.0)));
            let mut now = truth.clone();
            for c in [5, 63, 64, 389] {
                now.set_blocked(c, false);
            }
            for c in [0, 62, 127, 128, 129, 259, 260] {
                now.set_blocked(c, true);
            }
            k.observe(1, &now, &r, &[], 6);
            // Robot 0 sees every cell within its radius of (65, 1), and those only.
            for c in 0..now.len() as Cell {
                let p = now.position(c);
                let inside = v.reaches(i64::from(p.x) - 65, i64::from(p.y) - 1);
                let expected = if inside {
                    now.is_blocked(c)
                } else {
                    truth.is_blocked(c)
                };
                assert_eq!(k.belief(0).is_blocked(c), expected, "{v} cell {c}");
            }
        }
    }

    #[test]
    fn unseen_cells_may_start_free_and_the_newest_observation_wins() {
        let mut truth = Grid::new(10, 1).unwrap();
        truth.set_blocked(9, true);
        let s = KnowledgeSettings {
            unseen: UnseenCells::Free,
            ..settings(Radius::Cells(1.0), Radius::Cells(9.0))
        };
        let mut k = Knowledge::new(&truth, &[0, 8], s);
        // Robot 1 sees 9; robot 0 learns it through the group; cell 5 was never seen.
        assert!(k.belief(0).is_blocked(9));
        truth.set_blocked(9, false);
        truth.set_blocked(5, true);
        k.observe(1, &truth, &[0, 8], &[5], 1);
        assert!(!k.belief(0).is_blocked(9), "the newer observation wins");
        assert!(!k.belief(0).is_blocked(5));
        k.bump(0, 5, 1);
        assert!(k.belief(0).is_blocked(5));
    }
}
