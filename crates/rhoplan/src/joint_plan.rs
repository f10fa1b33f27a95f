//! Beyond the paper: a joint initial plan. Before the first step, the robots' paths are
//! planned together in space-time so that they never meet, instead of each alone on the map
//! (the paper's trajectory algorithm), which leaves the meetings to collision avoidance and
//! the motion layer.
//!
//! Three stages, all seeded and single-threaded, so a plan is the same on every machine:
//! 1. **Prioritized planning**: robots in order of decreasing shortest distance, each by
//!    safe-interval path planning (SIPP, Phillips and Likhachev, ICRA 2011: space-time A*
//!    whose states are a cell and one of its free intervals) around the (cell, time) pairs of
//!    those before it; a robot on its target stays there for ever, so the ones after it pass
//!    elsewhere and none arrives where a robot still has to pass; a robot not yet planned
//!    holds its start for the first step. A robot that finds no path moves to the front and
//!    the pass starts again, a few times.
//! 2. **Completion by LaCAM**: where robots are still left out, LaCAM's search over joint
//!    configurations ([`crate::motion::lacam`]) plans the whole crowd instead, and the next
//!    stage refines its plan (as lacam3 refines its first solution). Robots neither could plan
//!    keep their independent paths (the simulation's other layers resolve their meetings);
//!    the next stage refines only the others.
//! 3. **Large-neighbourhood refinement** (as in MAPF-LNS, Li et al., IJCAI 2021): for a
//!    number of rounds, the paths of a few robots are removed and planned again, in a random
//!    order, around all the others, none arriving after the plan's makespan; the new paths
//!    are kept when their sum of costs is no larger. The robots are chosen by one of four
//!    rules, taken by adaptive weights: the most delayed robot, those that pass its target
//!    late and those on its shortest way; the same from the last robot to arrive; the robots
//!    through one junction; robots at random.
//!
//! Another first solution may take the place of stages 1 and 2 ([`refine_joint_plan`]): the
//! run rehearsed by the online layers, for crowds too large for prioritized planning.

use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::map::{Cell, Grid};
use crate::planning::{distances_into, Reservations};

/// How a joint initial plan is made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JointPlanSettings {
    /// Rounds of large-neighbourhood refinement after prioritized planning (0: none).
    pub refine: u32,
    /// Robots replanned in one round.
    pub neighbourhood: usize,
    /// No path may be longer (in steps) than this: the run's length.
    pub max_duration: u32,
}

/// What a joint plan did, for the run's metrics.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct JointPlanReport {
    /// Robots in the joint plan (the others keep their independent paths).
    pub planned: u32,
    /// Passes of prioritized planning (1 when the first pass planned every robot).
    pub passes: u32,
    /// The sum of costs (arrival times) of the planned robots before refinement: after
    /// prioritized planning, or of LaCAM's plan where that replaced it.
    pub initial_cost: u64,
    /// The same after refinement.
    pub final_cost: u64,
    /// Refinement rounds whose paths were kept.
    pub improved_rounds: u32,
    /// Whether prioritized planning left robots out and LaCAM's search planned the whole
    /// crowd instead (the plan refined is then LaCAM's).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub by_lacam: bool,
    /// Whether the plan refined is the online layers' rehearsal of the run
    /// ([`refine_joint_plan`]; no prioritized planning then).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub rehearsed: bool,
    /// With a rehearsal: the steps it ran (until every robot with a way home was there, or
    /// the run's steps).
    #[serde(default, skip_serializing_if = "crate::metrics::is_zero")]
    pub rehearsal_steps: u32,
}

/// A joint plan: per robot, its path from time 0 to its last arrival on its target, or
/// `None` for a robot left out (it keeps its independent path).
pub type JointPaths = Vec<Option<Vec<Cell>>>;

/// Robots replanned in one round of refinement (the simulation's [`JointPlanSettings`]).
pub const NEIGHBOURHOOD: usize = 8;

/// Passes of prioritized planning before robots are left out.
const MAX_PASSES: u32 = 5;

/// The last time at which a robot not yet planned holds its start (from time 0).
const START_HOLD: u32 = 1;

/// Robot on no cell.
const NONE: u32 = u32::MAX;

/// The (cell, time) pairs the planned robots hold: per cell, the visits as (time, robot)
/// sorted by time, and the robot that stays there for ever from some time on.
#[derive(Debug, Clone)]
struct Table {
    visits: Vec<Vec<(u32, u32)>>,
    /// Per cell: (robot, from) of the robot parked there for ever, or (NONE, _).
    parked: Vec<(u32, u32)>,
}

impl Table {
    fn new(cells: usize) -> Self {
        Self {
            visits: vec![Vec::new(); cells],
            parked: vec![(NONE, 0); cells],
        }
    }

    /// The robot on `cell` at time `t`, if any.
    fn occupant(&self, cell: Cell, t: u32) -> Option<u32> {
        let (p, from) = self.parked[cell as usize];
        if p != NONE && t >= from {
            return Some(p);
        }
        let v = &self.visits[cell as usize];
        let i = v.partition_point(|&(u, _)| u < t);
        v.get(i).filter(|&&(u, _)| u == t).map(|&(_, r)| r)
    }

    /// Whether `cell` can take a robot parked there for ever (no one else parks there).
    fn can_park(&self, cell: Cell) -> bool {
        self.parked[cell as usize].0 == NONE
    }

    /// The safe interval of free cell `cell` around free time `t`: its first and last time
    /// (`u32::MAX`: free for ever).
    fn interval(&self, cell: Cell, t: u32) -> (u32, u32) {
        let i = self.visits[cell as usize].partition_point(|&(u, _)| u < t);
        self.interval_at(cell, i)
    }

    /// The safe interval of `cell` between its visits `i - 1` and `i` (by time).
    fn interval_at(&self, cell: Cell, i: usize) -> (u32, u32) {
        let v = &self.visits[cell as usize];
        let first = if i > 0 { v[i - 1].0 + 1 } else { 0 };
        let (p, from) = self.parked[cell as usize];
        let last = match v.get(i) {
            Some(&(u, _)) => u - 1,
            None if p != NONE => from - 1,
            None => u32::MAX,
        };
        (first, last)
    }

    /// Hold `cell` for `robot` at times 0 ..= `until` (a robot not yet planned, on its start).
    fn hold(&mut self, robot: u32, cell: Cell, until: u32) {
        let v = &mut self.visits[cell as usize];
        for t in 0..=until {
            let i = v.partition_point(|&(u, _)| u < t);
            v.insert(i, (t, robot));
        }
    }

    /// Release what [`Table::hold`] held.
    fn release(&mut self, robot: u32, cell: Cell) {
        self.visits[cell as usize].retain(|&(_, r)| r != robot);
    }

    fn insert(&mut self, robot: u32, path: &[Cell]) {
        let last = path.len() - 1;
        for (t, &c) in path[..last].iter().enumerate() {
            let v = &mut self.visits[c as usize];
            let t = t as u32;
            let i = v.partition_point(|&(u, _)| u < t);
            v.insert(i, (t, robot));
        }
        self.parked[path[last] as usize] = (robot, last as u32);
    }

    /// Whether `path` (from time 0, staying on its last cell for ever) meets a robot of the
    /// table: on a cell at a time, by a swap, or where it stays.
    fn meets(&self, path: &[Cell]) -> bool {
        let last = path.len() - 1;
        path.iter()
            .enumerate()
            .any(|(t, &c)| !self.is_free(c, t as u32))
            || path
                .windows(2)
                .enumerate()
                .any(|(t, w)| !self.edge_free(w[0], w[1], t as u32))
            || !self.free_from(path[last], last as u32)
    }

    fn remove(&mut self, robot: u32, path: &[Cell]) {
        let last = path.len() - 1;
        for (t, &c) in path[..last].iter().enumerate() {
            let v = &mut self.visits[c as usize];
            let t = t as u32;
            let i = v.partition_point(|&(u, _)| u < t);
            debug_assert_eq!(v.get(i), Some(&(t, robot)));
            v.remove(i);
        }
        self.parked[path[last] as usize] = (NONE, 0);
    }
}

impl Reservations for Table {
    fn is_free(&self, cell: Cell, t: u32) -> bool {
        self.occupant(cell, t).is_none()
    }

    fn edge_free(&self, from: Cell, to: Cell, t: u32) -> bool {
        match self.occupant(to, t) {
            Some(r) => self.occupant(from, t + 1) != Some(r),
            None => true,
        }
    }

    fn free_from(&self, cell: Cell, t: u32) -> bool {
        self.can_park(cell)
            && self.visits[cell as usize]
                .last()
                .is_none_or(|&(u, _)| u < t)
    }

    fn free_for_ever_from(&self, cell: Cell) -> Option<u32> {
        if !self.can_park(cell) {
            return None;
        }
        Some(self.visits[cell as usize].last().map_or(0, |&(u, _)| u + 1))
    }
}

/// The planner's state: the grid, the robots, the distances to each target (kept while they
/// fit a budget, otherwise computed again when needed) and the table.
struct Planner<'a> {
    grid: &'a Grid,
    starts: &'a [Cell],
    targets: &'a [Cell],
    settings: JointPlanSettings,
    /// Per robot, the distances to its target, if kept.
    fields: Vec<Option<Vec<u16>>>,
    keep_fields: bool,
    scratch: Vec<u16>,
    queue: Vec<Cell>,
    table: Table,
    /// Per robot: its joint path, if it has one.
    paths: JointPaths,
    /// Per robot: the shortest distance to its target on the map (u32::MAX: unreachable).
    shortest: Vec<u32>,
}

/// A field's distance as steps (`u32::MAX`: unreachable).
fn steps(d: u16) -> u32 {
    if d == u16::MAX {
        u32::MAX
    } else {
        u32::from(d)
    }
}

/// The bytes the kept distance fields may take.
const FIELD_BUDGET: usize = 256 << 20;

impl<'a> Planner<'a> {
    fn new(
        grid: &'a Grid,
        starts: &'a [Cell],
        targets: &'a [Cell],
        settings: JointPlanSettings,
    ) -> Self {
        let n = starts.len();
        let keep_fields = n.saturating_mul(grid.len()).saturating_mul(2) <= FIELD_BUDGET;
        let mut p = Self {
            grid,
            starts,
            targets,
            settings,
            fields: vec![None; n],
            keep_fields,
            scratch: Vec::new(),
            queue: Vec::new(),
            table: Table::new(grid.len()),
            paths: vec![None; n],
            shortest: vec![u32::MAX; n],
        };
        for (k, &start) in starts.iter().enumerate() {
            p.shortest[k] = steps(p.field(k)[start as usize]);
        }
        p
    }

    /// Robot `k`'s distances to its target.
    fn field(&mut self, k: usize) -> &[u16] {
        if self.keep_fields {
            if self.fields[k].is_none() {
                let mut f = Vec::new();
                distances_into(self.grid, self.targets[k], &mut f, &mut self.queue);
                self.fields[k] = Some(f);
            }
            self.fields[k].as_deref().expect("just made")
        } else {
            distances_into(
                self.grid,
                self.targets[k],
                &mut self.scratch,
                &mut self.queue,
            );
            &self.scratch
        }
    }

    /// Robot `k`'s distances where [`Planner::field`] last left them (kept, or in the
    /// scratch field), read beside the rest of the planner.
    fn field_made(&self, k: usize) -> &[u16] {
        self.fields[k].as_deref().unwrap_or(&self.scratch)
    }

    /// Plan robot `k` around the table, arriving by time `deadline` at the latest; on
    /// success its path is inserted.
    fn plan_one(&mut self, k: usize, deadline: u32) -> bool {
        if self.shortest[k] > deadline {
            return false;
        }
        let max_expansions = (self.grid.len() * 64).max(1 << 20);
        let (grid, from, to, max_duration) = (
            self.grid,
            self.starts[k],
            self.targets[k],
            deadline.min(self.settings.max_duration),
        );
        self.field(k);
        let field = self.field_made(k);
        let h = |c: Cell| steps(field[c as usize]);
        let found = sipp(&self.table, grid, h, from, to, max_duration, max_expansions);
        match found {
            Some(path) => {
                self.table.insert(k as u32, &path);
                self.paths[k] = Some(path);
                true
            }
            None => false,
        }
    }

    fn unplan(&mut self, k: usize) -> Option<Vec<Cell>> {
        let path = self.paths[k].take()?;
        self.table.remove(k as u32, &path);
        Some(path)
    }

    fn cost(&self, k: usize) -> u64 {
        self.paths[k].as_ref().map_or(0, |p| p.len() as u64 - 1)
    }

    /// Prioritized planning: returns the passes made.
    fn prioritized(&mut self) -> u32 {
        let n = self.starts.len();
        let mut order: Vec<usize> = (0..n).filter(|&k| self.shortest[k] != u32::MAX).collect();
        // Longest first; ties by robot number (stable sort).
        order.sort_by_key(|&k| std::cmp::Reverse(self.shortest[k]));
        let mut passes = 0;
        loop {
            passes += 1;
            // A robot not yet planned holds its start for the first steps, so that the robots
            // before it do not step onto it before it can move away.
            for &k in &order {
                self.table.hold(k as u32, self.starts[k], START_HOLD);
            }
            let mut failed = Vec::new();
            for &k in &order {
                self.table.release(k as u32, self.starts[k]);
                if !self.plan_one(k, u32::MAX) {
                    self.table.hold(k as u32, self.starts[k], START_HOLD);
                    failed.push(k);
                }
            }
            for &k in &failed {
                self.table.release(k as u32, self.starts[k]);
            }
            if failed.is_empty() || passes == MAX_PASSES {
                return passes;
            }
            for k in 0..n {
                self.unplan(k);
            }
            order.retain(|k| !failed.contains(k));
            failed.extend(order);
            order = failed;
        }
    }

    /// Where prioritized planning left robots out: LaCAM's search over joint configurations
    /// for the whole crowd ([`crate::motion::lacam`], complete on a static map), within its
    /// budget; its plan, each robot's path cut at its last arrival, replaces the prioritized
    /// one (refinement then shortens it). Only when every target is reachable and the
    /// distances are kept. Returns whether it did.
    fn complete_by_lacam(&mut self) -> bool {
        let n = self.starts.len();
        let all_planned = self.paths.iter().all(Option::is_some);
        if all_planned || !self.keep_fields || self.shortest.contains(&u32::MAX) {
            return false;
        }
        // Kept fields were all made by `Planner::new`.
        let fields: Vec<&[u16]> = self
            .fields
            .iter()
            .map(|f| f.as_deref().expect("kept"))
            .collect();
        let problem = crate::motion::lacam::Problem {
            grid: self.grid,
            targets: self.targets,
            fields: &fields,
        };
        let mut search = crate::motion::lacam::Lacam::default();
        let crate::motion::lacam::Search::Found(configs) =
            search.solve(&problem, self.starts, crate::motion::lacam::WORK)
        else {
            return false;
        };
        if configs.len() as u64 > u64::from(self.settings.max_duration) + 1 {
            return false;
        }
        for k in 0..n {
            self.unplan(k);
        }
        for k in 0..n {
            let mut cells: Vec<Cell> = configs.iter().map(|q| q[k]).collect();
            while cells.len() > 1 && cells[cells.len() - 2] == self.targets[k] {
                cells.pop();
            }
            self.table.insert(k as u32, &cells);
            self.paths[k] = Some(cells);
        }
        true
    }

    /// Choose a neighbourhood by `rule` (0: delayed robot, 1: junction, 2: random, 3: last
    /// robot).
    fn neighbourhood(
        &mut self,
        rule: usize,
        rng: &mut ChaCha8Rng,
        planned: &[usize],
    ) -> Vec<usize> {
        let size = self.settings.neighbourhood.min(planned.len());
        let mut chosen: Vec<usize> = Vec::with_capacity(size);
        let add = |k: usize, chosen: &mut Vec<usize>| {
            if chosen.len() < size && !chosen.contains(&k) {
                chosen.push(k);
            }
        };
        match rule {
            0 | 3 => {
                // The most delayed robot (rule 0) or the last to arrive (rule 3), ties at
                // random, those that pass its target late, and those on its shortest way.
                let key = |k: usize| {
                    if rule == 0 {
                        self.cost(k) - u64::from(self.shortest[k])
                    } else {
                        self.cost(k)
                    }
                };
                let worst = planned.iter().map(|&k| key(k)).max().unwrap_or(0);
                let candidates: Vec<usize> = planned
                    .iter()
                    .copied()
                    .filter(|&k| key(k) == worst)
                    .collect();
                let a = candidates[rng.random_range(0..candidates.len())];
                add(a, &mut chosen);
                // The robots that pass its target after it could be there, latest first (up
                // to half the group): they keep it from staying there sooner.
                let soonest = self.shortest[a];
                for &(t, r) in self.table.visits[self.targets[a] as usize].iter().rev() {
                    if t < soonest || chosen.len() >= size.div_ceil(2) {
                        break;
                    }
                    add(r as usize, &mut chosen);
                }
                // Walk its shortest way by the field (ties at random), taking the robots
                // that hold its cells around the time it would be there.
                self.field(a);
                let field = self.field_made(a);
                let mut c = self.starts[a];
                let mut t = 0u32;
                while chosen.len() < size && c != self.targets[a] {
                    let d = field[c as usize];
                    let next: Vec<Cell> = self
                        .grid
                        .passable_neighbours(c)
                        .filter(|&n| field[n as usize] < d)
                        .collect();
                    c = next[rng.random_range(0..next.len())];
                    t += 1;
                    for u in t.saturating_sub(1)..=t + 1 {
                        if let Some(r) = self.table.occupant(c, u) {
                            add(r as usize, &mut chosen);
                        }
                    }
                }
            }
            1 => {
                // A random junction (three or more ways) and the robots through it and around.
                let cells = self.grid.len() as u32;
                let mut c = rng.random_range(0..cells);
                for _ in 0..64 {
                    if self.grid.is_passable(c) && self.grid.passable_neighbours(c).count() >= 3 {
                        break;
                    }
                    c = rng.random_range(0..cells);
                }
                let mut ring = vec![c];
                let mut seen = vec![c];
                let mut i = 0;
                while chosen.len() < size && i < ring.len() && i < 64 {
                    let cell = ring[i];
                    i += 1;
                    let mut here: Vec<u32> = self.table.visits[cell as usize]
                        .iter()
                        .map(|&(_, r)| r)
                        .collect();
                    let (p, _) = self.table.parked[cell as usize];
                    if p != NONE {
                        here.push(p);
                    }
                    here.shuffle(rng);
                    for r in here {
                        add(r as usize, &mut chosen);
                    }
                    for n in self.grid.passable_neighbours(cell) {
                        if !seen.contains(&n) {
                            seen.push(n);
                            ring.push(n);
                        }
                    }
                }
            }
            _ => {}
        }
        // Fill up at random.
        while chosen.len() < size {
            add(planned[rng.random_range(0..planned.len())], &mut chosen);
        }
        chosen
    }

    /// Large-neighbourhood refinement: returns the rounds whose paths were kept.
    fn refine(&mut self, rng: &mut ChaCha8Rng) -> u32 {
        let planned: Vec<usize> = (0..self.starts.len())
            .filter(|&k| self.paths[k].is_some())
            .collect();
        if planned.len() < 2 || self.settings.neighbourhood < 2 {
            return 0;
        }
        let mut weights = [1.0f64; 4];
        let mut kept = 0;
        // The plan's makespan: no new path may end later, so it never grows.
        let makespan = |p: &Self| planned.iter().map(|&k| p.cost(k)).max().unwrap_or(0);
        let mut span = makespan(self);
        for _ in 0..self.settings.refine {
            let total: f64 = weights.iter().sum();
            let mut x = rng.random::<f64>() * total;
            let mut rule = 2;
            for (i, w) in weights.iter().enumerate() {
                if x < *w {
                    rule = i;
                    break;
                }
                x -= w;
            }
            let mut group = self.neighbourhood(rule, rng, &planned);
            let old: Vec<(usize, Vec<Cell>)> = group
                .iter()
                .map(|&k| (k, self.unplan(k).expect("planned")))
                .collect();
            let old_cost: u64 = old.iter().map(|(_, p)| p.len() as u64 - 1).sum();
            group.shuffle(rng);
            // Each robot may take what the group's old cost leaves after the others' new
            // costs and the shortest distances of those still to plan (a round that could
            // only cost more stops early), and arrive by the makespan.
            let mut left: u64 = old_cost
                - group
                    .iter()
                    .map(|&k| u64::from(self.shortest[k]))
                    .sum::<u64>();
            let mut ok = true;
            for &k in &group {
                let deadline = (u64::from(self.shortest[k]) + left).min(span);
                if !self.plan_one(k, deadline.min(u64::from(u32::MAX)) as u32) {
                    ok = false;
                    break;
                }
                left -= self.cost(k) - u64::from(self.shortest[k]);
            }
            let new_cost: u64 = group.iter().map(|&k| self.cost(k)).sum();
            let better = ok && new_cost <= old_cost;
            if better {
                if new_cost < old_cost {
                    kept += 1;
                }
                span = makespan(self);
                weights[rule] = 0.9 * weights[rule] + 0.1 * (old_cost - new_cost) as f64;
            } else {
                weights[rule] *= 0.9;
                for &k in &group {
                    self.unplan(k);
                }
                for (k, path) in old {
                    self.table.insert(k as u32, &path);
                    self.paths[k] = Some(path);
                }
            }
            for w in &mut weights {
                *w = w.max(0.01);
            }
        }
        kept
    }

    /// Refine the first solution in the table and give the paths with `report` completed
    /// (its robots planned, costs and rounds).
    fn refined(
        mut self,
        rng: &mut ChaCha8Rng,
        report: JointPlanReport,
    ) -> (JointPaths, JointPlanReport) {
        let total = |p: &Self| (0..p.starts.len()).map(|k| p.cost(k)).sum::<u64>();
        let initial_cost = total(&self);
        let improved_rounds = self.refine(rng);
        let report = JointPlanReport {
            planned: self.paths.iter().filter(|p| p.is_some()).count() as u32,
            initial_cost,
            final_cost: total(&self),
            improved_rounds,
            ..report
        };
        (self.paths, report)
    }
}

/// A joint plan of the robots from `starts` to `targets` on `grid`: per robot, its path from
/// time 0 (arrival last), or `None` for a robot left out (no joint path found). The planned
/// paths never meet: no two robots on one cell at one time, none swapping cells, none
/// passing through a robot that stays on its target.
pub fn joint_plan(
    grid: &Grid,
    starts: &[Cell],
    targets: &[Cell],
    settings: JointPlanSettings,
    rng: &mut ChaCha8Rng,
) -> (JointPaths, JointPlanReport) {
    let mut planner = Planner::new(grid, starts, targets, settings);
    let passes = planner.prioritized();
    let by_lacam = planner.complete_by_lacam();
    planner.refined(
        rng,
        JointPlanReport {
            passes,
            by_lacam,
            ..JointPlanReport::default()
        },
    )
}

/// A joint plan refined from `seed` (per robot, its path from time 0 to its last arrival on
/// its target, or `None` for a robot left out): stage 3 alone, from another first solution
/// (the online layers' rehearsal of the run, see [`crate::config::InitialPlan::Rehearsed`]).
/// A seed path that is not a path from the robot's start to its target on `grid`, or that
/// meets one before it (which a seed from collision-free motion never does), is left out
/// too. The report's `passes` is 0.
pub fn refine_joint_plan(
    grid: &Grid,
    starts: &[Cell],
    targets: &[Cell],
    seed: JointPaths,
    settings: JointPlanSettings,
    rng: &mut ChaCha8Rng,
) -> (JointPaths, JointPlanReport) {
    let mut planner = Planner::new(grid, starts, targets, settings);
    for (k, path) in seed.into_iter().enumerate() {
        let fits = |p: &Vec<Cell>| {
            p.first() == Some(&starts[k])
                && p.last() == Some(&targets[k])
                && p.iter().all(|&c| grid.is_passable(c))
                && p.windows(2)
                    .all(|w| w[0] == w[1] || grid.is_unit_move(w[0], w[1]))
        };
        if let Some(path) = path.filter(|p| fits(p) && !planner.table.meets(p)) {
            planner.table.insert(k as u32, &path);
            planner.paths[k] = Some(path);
        }
    }
    planner.refined(
        rng,
        JointPlanReport {
            rehearsed: true,
            ..JointPlanReport::default()
        },
    )
}

/// A SIPP state: a cell and the first time of one of its safe intervals.
type State = (Cell, u32);

/// Per SIPP state reached: its earliest arrival and the state before it.
type Arrivals = rustc_hash::FxHashMap<State, (u32, State)>;

/// Safe-interval path planning (SIPP, Phillips and Likhachev, ICRA 2011): space-time A* whose
/// states are a cell and one of its safe intervals (a maximal stretch of times no planned
/// robot holds it), reached as early as possible, so that waiting adds no states. Finds the
/// earliest arrival on `to` from which it stays free for ever, by `deadline`, from `from` at
/// time 0; the cells at times 0, 1, …, arrival last. Gives up after `max_expansions` states.
fn sipp(
    table: &Table,
    grid: &Grid,
    h: impl Fn(Cell) -> u32,
    from: Cell,
    to: Cell,
    deadline: u32,
    max_expansions: usize,
) -> Option<Vec<Cell>> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    // The robot cannot stay on its target before the last planned robot has passed there:
    // no arrival is earlier, so f is at least that time too. Without this bound a robot whose
    // target is passed late searched every state of lower f first (in a crowd, most of them).
    let ready = match table.free_for_ever_from(to) {
        Some(t) if t <= deadline && table.is_free(from, 0) => t,
        _ => return None,
    };
    // Per state (cell, its interval's first time): the earliest arrival and the state before.
    let mut best: Arrivals = Default::default();
    // Open: f, then the later arrival first (deeper), then the order of insertion.
    let mut open = BinaryHeap::new();
    let start = (from, table.interval(from, 0).0);
    best.insert(start, (0, start));
    open.push(Reverse((h(from).max(ready), Reverse(0u32), 0u64, start)));
    let mut pushed = 1u64;
    let mut expansions = 0usize;
    while let Some(Reverse((_, Reverse(g), _, state))) = open.pop() {
        if best[&state].0 < g {
            continue;
        }
        let (c, _) = state;
        let (_, last) = table.interval(c, g);
        if c == to && last == u32::MAX {
            return Some(reconstruct(&best, state, g));
        }
        expansions += 1;
        if expansions > max_expansions {
            return None;
        }
        // Leave c at any time from g to its interval's end: into each safe interval of a
        // neighbour that opens by then, as early as the edge allows.
        let hi = last.saturating_add(1).min(deadline);
        for n in grid.passable_neighbours(c) {
            let hn = h(n);
            if hn == u32::MAX {
                continue;
            }
            // n's safe intervals from time g + 1 on, walked along its visits (sorted by
            // time): `i` is the first visit at or after `t`.
            let visits = &table.visits[n as usize];
            let (parked, parked_from) = table.parked[n as usize];
            let mut t = g + 1;
            let mut i = visits.partition_point(|&(u, _)| u < t);
            while t <= hi {
                // The first free time from t; none once a robot parks on n.
                while i < visits.len() && visits[i].0 == t {
                    t += 1;
                    i += 1;
                }
                if parked != NONE && t >= parked_from {
                    break;
                }
                let free = t;
                if free > hi || free.saturating_add(hn) > deadline {
                    break;
                }
                let (first, end) = table.interval_at(n, i);
                let end_here = end.min(hi);
                // Only at the interval's first time can the robot there come into c (a swap):
                // the robot on n just before, if it is on c then.
                let mut u = free;
                if i > 0
                    && visits[i - 1].0 == free - 1
                    && table.occupant(c, free) == Some(visits[i - 1].1)
                {
                    u += 1;
                }
                if u <= end_here {
                    let key = (n, first);
                    if best.get(&key).is_none_or(|&(b, _)| u < b) {
                        best.insert(key, (u, state));
                        open.push(Reverse(((u + hn).max(ready), Reverse(u), pushed, key)));
                        pushed += 1;
                    }
                }
                if end == u32::MAX {
                    break;
                }
                t = end + 2;
                while i < visits.len() && visits[i].0 < t {
                    i += 1;
                }
            }
        }
    }
    None
}

/// The cells at times 0 … `g` of the SIPP path that reaches `state` at `g`.
fn reconstruct(best: &Arrivals, mut state: State, g: u32) -> Vec<Cell> {
    let mut cells = vec![0; g as usize + 1];
    let mut arrival = g;
    let mut fill_to = g as usize;
    loop {
        let (_, parent) = best[&state];
        // The robot is on state's cell from its arrival until the next state's arrival.
        for slot in &mut cells[arrival as usize..=fill_to] {
            *slot = state.0;
        }
        if arrival == 0 {
            return cells;
        }
        fill_to = arrival as usize - 1;
        state = parent;
        arrival = best[&state].0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::{generate, DEFAULT_MAX_CELLS};
    use crate::planning::space_time_plan;
    use rand::SeedableRng;

    /// A random map, and `n` robots with distinct starts and distinct targets on its largest
    /// component.
    fn instance(seed: u64, side: u64, alpha: f64, n: usize) -> (Grid, Vec<Cell>, Vec<Cell>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let grid = generate(side, side, alpha, DEFAULT_MAX_CELLS, &mut rng).unwrap();
        let mut cells = grid.largest_component();
        cells.shuffle(&mut rng);
        let n = n.min(cells.len() / 2);
        let starts = cells[..n].to_vec();
        let mut targets = cells[n..2 * n].to_vec();
        // Some robots start on their target, some target another's start.
        if n > 2 {
            targets[0] = starts[0];
            targets[1] = starts[2];
        }
        (grid, starts, targets)
    }

    /// Checks a joint plan on its own, from the cells alone: each path starts on its start,
    /// ends on its target, moves one cell or waits on passable cells; no two robots on one
    /// cell at one time (a robot stays on its last cell for ever), none swap.
    fn assert_never_meet(grid: &Grid, starts: &[Cell], targets: &[Cell], paths: &[Vec<Cell>]) {
        let horizon = paths.iter().map(Vec::len).max().unwrap_or(1) + 1;
        let at = |p: &Vec<Cell>, t: usize| p[t.min(p.len() - 1)];
        for (k, p) in paths.iter().enumerate() {
            assert_eq!(
                (p[0], *p.last().unwrap()),
                (starts[k], targets[k]),
                "robot {k}"
            );
            for w in p.windows(2) {
                assert!(grid.is_passable(w[1]));
                assert!(
                    w[0] == w[1] || grid.is_unit_move(w[0], w[1]),
                    "robot {k} jumps"
                );
            }
        }
        for t in 0..horizon {
            let mut seen = std::collections::HashMap::new();
            for (k, p) in paths.iter().enumerate() {
                if let Some(j) = seen.insert(at(p, t), k) {
                    panic!("robots {j} and {k} on cell {} at time {t}", at(p, t));
                }
            }
            for (a, p) in paths.iter().enumerate() {
                for (b, q) in paths.iter().enumerate().skip(a + 1) {
                    let swap = at(p, t) == at(q, t + 1) && at(p, t + 1) == at(q, t);
                    assert!(!swap || at(p, t) == at(p, t + 1), "{a} and {b} swap at {t}");
                }
            }
        }
    }

    fn settings(refine: u32) -> JointPlanSettings {
        JointPlanSettings {
            refine,
            neighbourhood: 4,
            max_duration: 200,
        }
    }

    /// The plan of `joint_plan` checked against its report: its planned robots never meet,
    /// their cost is the report's, and refinement did not raise it.
    fn assert_sound(
        grid: &Grid,
        starts: &[Cell],
        targets: &[Cell],
        paths: &[Option<Vec<Cell>>],
        report: &JointPlanReport,
    ) {
        let planned: Vec<usize> = (0..starts.len()).filter(|&k| paths[k].is_some()).collect();
        assert_eq!(planned.len() as u32, report.planned);
        let cells: Vec<Vec<Cell>> = planned.iter().map(|&k| paths[k].clone().unwrap()).collect();
        let sub = |v: &[Cell]| planned.iter().map(|&k| v[k]).collect::<Vec<_>>();
        assert_never_meet(grid, &sub(starts), &sub(targets), &cells);
        let cost: u64 = cells.iter().map(|p| p.len() as u64 - 1).sum();
        assert_eq!(cost, report.final_cost);
        assert!(report.final_cost <= report.initial_cost, "{report:?}");
    }

    #[test]
    fn joint_plans_never_meet_and_refinement_never_costs_more() {
        let mut refined = 0;
        for seed in 0..30 {
            let (grid, starts, targets) = instance(seed, 12, 20.0, 24);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let (paths, report) = joint_plan(&grid, &starts, &targets, settings(100), &mut rng);
            assert_sound(&grid, &starts, &targets, &paths, &report);
            refined += u32::from(report.final_cost < report.initial_cost);
            // Same seed, same plan.
            let again = joint_plan(
                &grid,
                &starts,
                &targets,
                settings(100),
                &mut ChaCha8Rng::seed_from_u64(seed),
            );
            assert_eq!(again.0, paths);
        }
        assert!(
            refined > 5,
            "refinement lowered the cost on {refined} of 30"
        );
    }

    #[test]
    fn where_prioritized_planning_leaves_robots_out_lacam_plans_the_whole_crowd() {
        // Dense crowds (25 robots on about 51 free cells): prioritized planning leaves robots
        // out of some, and LaCAM's plan, refined, takes every robot in; in all, every robot.
        let mut completed = 0;
        for seed in 0..3 {
            let (grid, starts, targets) = instance(seed, 8, 20.0, 25);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let (paths, report) = joint_plan(&grid, &starts, &targets, settings(50), &mut rng);
            assert_eq!(
                report.planned as usize,
                starts.len(),
                "seed {seed}: {report:?}"
            );
            completed += u32::from(report.by_lacam);
            assert_sound(&grid, &starts, &targets, &paths, &report);
        }
        assert!(
            completed >= 1,
            "LaCAM completed {completed} of 3 dense crowds"
        );
    }

    #[test]
    fn safe_interval_search_arrives_when_space_time_astar_does() {
        // Around random joint plans, SIPP's arrival is space-time A*'s (both are earliest),
        // and its path keeps clear of every reservation.
        let mut found = 0;
        for seed in 0..40 {
            let (grid, starts, targets) = instance(seed, 10, 20.0, 12);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let (paths, _) = joint_plan(&grid, &starts, &targets, settings(0), &mut rng);
            let mut table = Table::new(grid.len());
            for (k, p) in paths.iter().enumerate().skip(1) {
                if let Some(p) = p {
                    table.insert(k as u32, p);
                }
            }
            let mut field = Vec::new();
            distances_into::<u32>(&grid, targets[0], &mut field, &mut Vec::new());
            let h = |c: Cell| field[c as usize];
            let a = sipp(&table, &grid, h, starts[0], targets[0], 60, 1 << 20);
            let b = space_time_plan(&grid, &table, h, starts[0], targets[0], 0, 60, 1 << 20);
            assert_eq!(
                a.as_ref().map(Vec::len),
                b.as_ref().map(Vec::len),
                "seed {seed}"
            );
            if let Some(p) = a {
                found += 1;
                for t in 0..p.len() {
                    assert!(table.is_free(p[t], t as u32), "seed {seed}, time {t}");
                    if t > 0 {
                        assert!(table.edge_free(p[t - 1], p[t], t as u32 - 1), "seed {seed}");
                    }
                }
                assert!(table.free_from(*p.last().unwrap(), p.len() as u32 - 1));
            }
        }
        assert!(found > 30, "{found} of 40 found a path");
    }

    /// Refinement from a given first solution (as the rehearsal gives it): the seed's left-out
    /// robot stays out, the others never meet, cost no more and end no later; no rounds keep
    /// the seed.
    #[test]
    fn a_seed_plan_is_refined_and_its_left_out_robots_stay_out() {
        let mut refined = 0;
        for seed in 0..20 {
            let (grid, starts, targets) = instance(seed, 12, 20.0, 24);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let (mut first, _) = joint_plan(&grid, &starts, &targets, settings(0), &mut rng);
            first[3] = None;
            let seed_cost: u64 = first.iter().flatten().map(|p| p.len() as u64 - 1).sum();
            let (kept, report) = refine_joint_plan(
                &grid,
                &starts,
                &targets,
                first.clone(),
                settings(0),
                &mut rng,
            );
            assert_eq!(kept, first);
            assert_eq!(
                (report.initial_cost, report.final_cost),
                (seed_cost, seed_cost)
            );
            let (paths, report) = refine_joint_plan(
                &grid,
                &starts,
                &targets,
                first.clone(),
                settings(100),
                &mut rng,
            );
            assert!(paths[3].is_none());
            // Refinement never raises the makespan either.
            let span = |p: &[Option<Vec<Cell>>]| p.iter().flatten().map(Vec::len).max();
            assert!(span(&paths) <= span(&first), "seed {seed}");
            assert!(report.rehearsed && report.passes == 0 && !report.by_lacam);
            assert_eq!(report.initial_cost, seed_cost);
            assert_sound(&grid, &starts, &targets, &paths, &report);
            refined += u32::from(report.final_cost < seed_cost);
        }
        assert!(
            refined > 3,
            "refinement lowered the cost on {refined} of 20"
        );
    }

    #[test]
    fn a_seed_path_that_meets_one_before_it_is_left_out() {
        // Corridor seeds (x per time) where the second meets the first: a swap, one cell at
        // one time, staying where the first passes later. The second is left out each time;
        // a second that enters the first's start after it has left is kept.
        let grid =
            crate::map::formats::parse_text_grid("#.###\n.....\n", DEFAULT_MAX_CELLS).unwrap();
        let cells = |xs: &[u32]| -> Vec<Cell> { xs.iter().map(|&x| grid.cell(x, 1)).collect() };
        for (first, second, kept) in [
            (&[0, 1, 2, 3][..], &[3, 2, 1, 0][..], false),
            (&[0, 1, 2, 3, 4], &[4, 3, 2, 1, 0], false),
            (&[0, 1, 2, 3, 4], &[2][..], false),
            (&[1, 2, 3, 4], &[0, 0, 1], true),
        ] {
            let (a, b) = (cells(first), cells(second));
            let (starts, targets) = ([a[0], b[0]], [*a.last().unwrap(), *b.last().unwrap()]);
            let (paths, report) = refine_joint_plan(
                &grid,
                &starts,
                &targets,
                vec![Some(a.clone()), Some(b.clone())],
                settings(0),
                &mut ChaCha8Rng::seed_from_u64(1),
            );
            let expected = vec![Some(a), kept.then_some(b)];
            assert_eq!(paths, expected, "{first:?} {second:?}");
            assert_eq!(report.planned, 1 + u32::from(kept));
        }
    }

    #[test]
    fn a_corridor_swap_is_planned_through_the_side_pocket() {
        // Two robots swap ends of a corridor with a one-cell pocket: one steps aside.
        let grid =
            crate::map::formats::parse_text_grid("#.###\n.....\n", DEFAULT_MAX_CELLS).unwrap();
        let (a, b) = (grid.cell(0, 1), grid.cell(4, 1));
        let (paths, report) = joint_plan(
            &grid,
            &[a, b],
            &[b, a],
            settings(10),
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        assert_eq!(report.planned, 2);
        let paths: Vec<Vec<Cell>> = paths.into_iter().map(Option::unwrap).collect();
        assert_never_meet(&grid, &[a, b], &[b, a], &paths);
        assert!(
            paths.iter().flatten().any(|&c| c == grid.cell(1, 0)),
            "{paths:?}"
        );
    }

    #[test]
    fn a_robot_with_no_way_is_left_out_and_the_others_planned() {
        // Robot 1's target is walled off; robots 0 and 2 are planned.
        let grid =
            crate::map::formats::parse_text_grid("....#.\n....#.\n", DEFAULT_MAX_CELLS).unwrap();
        let starts = [grid.cell(0, 0), grid.cell(1, 0), grid.cell(2, 0)];
        let targets = [grid.cell(3, 1), grid.cell(5, 0), grid.cell(0, 1)];
        let (paths, report) = joint_plan(
            &grid,
            &starts,
            &targets,
            settings(10),
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        assert!(paths[1].is_none());
        assert!(paths[0].is_some() && paths[2].is_some());
        assert_eq!(report.planned, 2);
    }
}
