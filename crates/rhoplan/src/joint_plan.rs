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
use crate::mapf::distances::DistanceTable;
use crate::mapf::sipp::{sipp, Query, View};
use crate::path::Path;
use crate::planning::Reservations;
use crate::reservations::SpaceTimeIndex;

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

/// The planner's state: the grid, the robots, the distances to each target (kept while they
/// fit a budget, otherwise computed again when needed) and the table.
struct Planner<'a> {
    grid: &'a Grid,
    starts: &'a [Cell],
    targets: &'a [Cell],
    settings: JointPlanSettings,
    /// The distances to each robot's target, kept within [`FIELD_BUDGET`].
    fields: DistanceTable,
    /// Whether every robot's field fits the budget (so that all are kept at once).
    keep_fields: bool,
    /// The reservation table of the joint paths: a robot is in it once it has one.
    index: SpaceTimeIndex,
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
            fields: DistanceTable::with_budget(FIELD_BUDGET),
            keep_fields,
            index: SpaceTimeIndex::empty(grid.len(), n),
            shortest: vec![u32::MAX; n],
        };
        for (k, &start) in starts.iter().enumerate() {
            p.shortest[k] = steps(p.field(k)[start as usize]);
        }
        p
    }

    /// Robot `k`'s distances to its target.
    fn field(&mut self, k: usize) -> &[u16] {
        self.fields.complete(self.grid, k, self.targets[k])
    }

    /// Robot `k`'s distances where [`Planner::field`] left them, read beside the rest of the
    /// planner.
    fn field_made(&self, k: usize) -> &[u16] {
        self.fields
            .kept_complete(k, self.targets[k])
            .expect("made by Planner::field")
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
        let view = View {
            index: &self.index,
            robot: k as u32,
            until: u32::MAX,
        };
        let query = Query {
            from,
            to,
            start: 0,
            deadline: max_duration,
            max_expansions,
        };
        match sipp(&view, grid, h, query).cells {
            Some(path) => {
                self.index.set_path(k as u32, Path::new(0, path));
                true
            }
            None => false,
        }
    }

    fn unplan(&mut self, k: usize) -> Option<Path> {
        self.index
            .is_present(k as u32)
            .then(|| self.index.remove(k as u32))
    }

    fn cost(&self, k: usize) -> u64 {
        let k = k as u32;
        if self.index.is_present(k) {
            u64::from(self.index.path(k).end())
        } else {
            0
        }
    }

    fn is_planned(&self, k: usize) -> bool {
        self.index.is_present(k as u32)
    }

    /// Whether `path` (from time 0, staying on its last cell for ever) meets a robot of the
    /// table: on a cell at a time, by a swap, or where it stays.
    fn meets(&self, path: &[Cell]) -> bool {
        let view = self.index.without(u32::MAX);
        let last = path.len() - 1;
        path.iter()
            .enumerate()
            .any(|(t, &c)| !view.is_free(c, t as u32))
            || path
                .windows(2)
                .enumerate()
                .any(|(t, w)| !view.edge_free(w[0], w[1], t as u32))
            || !view.free_from(path[last], last as u32)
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
                self.index.hold(k as u32, self.starts[k], 0, START_HOLD);
            }
            let mut failed = Vec::new();
            for &k in &order {
                self.index.release(k as u32, self.starts[k], 0, START_HOLD);
                if !self.plan_one(k, u32::MAX) {
                    self.index.hold(k as u32, self.starts[k], 0, START_HOLD);
                    failed.push(k);
                }
            }
            for &k in &failed {
                self.index.release(k as u32, self.starts[k], 0, START_HOLD);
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
        let all_planned = (0..n).all(|k| self.is_planned(k));
        if all_planned || !self.keep_fields || self.shortest.contains(&u32::MAX) {
            return false;
        }
        // Kept fields were all made by `Planner::new`.
        let fields: Vec<&[u16]> = (0..n)
            .map(|k| self.fields.kept_complete(k, self.targets[k]).expect("kept"))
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
            self.index.set_path(k as u32, Path::new(0, cells));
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
                for &(t, r) in self.index.visits(self.targets[a]).iter().rev() {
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
                        if let Some(r) = self.index.occupants(c, u).next() {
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
                    let mut here: Vec<u32> =
                        self.index.visits(cell).iter().map(|&(_, r)| r).collect();
                    here.extend(self.index.parked(cell).iter().map(|&(r, _)| r));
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
            .filter(|&k| self.is_planned(k))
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
            let old: Vec<(usize, Path)> = group
                .iter()
                .map(|&k| (k, self.unplan(k).expect("planned")))
                .collect();
            let old_cost: u64 = old.iter().map(|(_, p)| u64::from(p.end())).sum();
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
                    self.index.set_path(k as u32, path);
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
        let n = self.starts.len();
        let report = JointPlanReport {
            planned: (0..n).filter(|&k| self.is_planned(k)).count() as u32,
            initial_cost,
            final_cost: total(&self),
            improved_rounds,
            ..report
        };
        let paths = (0..n)
            .map(|k| {
                self.is_planned(k)
                    .then(|| self.index.path(k as u32).cells().to_vec())
            })
            .collect();
        (paths, report)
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
        if let Some(path) = path.filter(|p| fits(p) && !planner.meets(p)) {
            planner.index.set_path(k as u32, Path::new(0, path));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::{generate, DEFAULT_MAX_CELLS};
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
