//! Windowed planning for robots that turn ([`crate::turning`], MAPF_T): a joint plan over the
//! next W steps, made by PIBT ([`TurnPibt`]) and refined by large-neighbourhood search, of
//! which each step executes the first action.
//!
//! Each step the plan is the better of two, free of vertex and edge conflicts: the last step's
//! plan, shifted by the step executed and extended by one PIBT step, and a new PIBT rollout of
//! W steps from the robots' states. A robot's cost in a plan is the step it first stands on its
//! goal within the window, else W plus its estimate of the steps left from its state at the
//! window's end (its distance to the goal plus the turns to face a cell nearer it). A robot
//! whose goal changed since its plan was made (a new task) is planned again at once, alone,
//! against the others (at most [`REPAIRS`] robots a step, the rest at the next steps, round the
//! robots in order). Then, for a work budget of rounds, a group of robots — one whose cost
//! exceeds its estimate from its state now (a delayed robot), and the robots whose plans cross
//! the cells of its plan — is planned again one robot after the other, each by A* over (cell,
//! heading, step) within the window against the plans of all the others; the group's new plans
//! are kept when their costs add up to less than the old ones'. The output depends on the step,
//! the states and the goals only, never on the clock.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rustc_hash::FxHashMap;

use crate::map::{Cell, Grid};
use crate::motion::turn::TurnPibt;
use crate::turning::{Heading, TurnAction, TurnState};

const NONE: u32 = u32::MAX;

/// The default window W: the steps each plan looks ahead.
pub const WINDOW: usize = 20;

/// The default rounds of refinement per step (the work budget).
pub const ROUNDS: usize = 200;

/// The default largest group planned again in one round.
pub const GROUP: usize = 8;

/// The default most robots with a new goal planned again alone in one step (the rest wait for
/// a later step, taken round the robots in order): a scheduler that hands thousands of robots new
/// tasks at once would otherwise make one step last seconds (on the League of Robot Runners'
/// 2024 instances with 10,000 robots, 2–3 s at each of the first dozen steps).
pub const REPAIRS: usize = 256;

/// The cells of whole distance fields that a step's repairs and refinement may complete
/// together (2^25, about 34 million: 130 fields of brc202d's 254,930 cells). A robot's field
/// is made only as far as PIBT reads it, and a search over the window needs it whole; at the
/// first steps, before the fields are whole, a round whose robots would need more waits for
/// a later step (on the League of Robot Runners' 2024 GAME, 6,500 robots, the first steps took
/// 3–5 s without it).
pub const COMPLETIONS_PER_STEP: u64 = 1 << 25;

/// Up to this many robots a new rollout is made at every step; above, every W steps (a
/// rollout is W steps of PIBT for every robot: 0.24 s a step at 10,000 robots).
pub const FRESH_ROBOTS: usize = 1000;

/// The windowed planner's settings: the window, its rounds of refinement per step and the
/// largest group planned again in a round.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WindowSettings {
    /// The steps each plan looks ahead (W, at least 1).
    pub window: usize,
    /// Rounds of refinement per step (the work budget; 0: PIBT's rollouts alone).
    pub rounds: usize,
    /// The largest group of robots planned again in one round (at least 1).
    pub group: usize,
    /// The most robots with a new goal planned again alone in one step ([`REPAIRS`]).
    pub repairs: usize,
    /// The cells of whole distance fields a step's repairs and refinement may complete
    /// together ([`COMPLETIONS_PER_STEP`]).
    pub completions: u64,
}

impl Default for WindowSettings {
    fn default() -> Self {
        Self {
            window: WINDOW,
            rounds: ROUNDS,
            group: GROUP,
            repairs: REPAIRS,
            completions: COMPLETIONS_PER_STEP,
        }
    }
}

/// A distance that stands for "unreachable" in a robot's cost (beyond any window).
const FAR: u32 = 1 << 20;

/// What the windowed planner did: its plans, rollouts and refinement, over all steps.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WindowStats {
    /// Steps at which the shifted plan was kept over the new rollout.
    pub kept: u64,
    /// Rounds of refinement run.
    pub rounds: u64,
    /// Rounds whose new plans were kept (cheaper).
    pub improved: u64,
    /// Robots with a new goal planned again at once, their new plan kept (cheaper).
    pub repaired: u64,
    /// The cost saved by the kept rounds, in robot-steps.
    pub saved: u64,
}

/// The windowed planner for robots that turn: PIBT rollouts refined by large-neighbourhood
/// search, one joint plan of W steps kept between steps.
#[derive(Debug, Clone)]
pub struct TurnWindow {
    layer: TurnPibt,
    window: usize,
    rounds: usize,
    group: usize,
    /// A new rollout every this many steps.
    fresh_every: usize,
    /// Whether the robots turn (false: they move to any neighbour at once, and every state's
    /// heading is east).
    turning: bool,
    rng: ChaCha8Rng,
    cells: usize,
    /// Per robot, its plan: states at the steps t, t + 1, …, t + W.
    plans: Vec<Vec<TurnState>>,
    /// The robot on each cell at each step of the window (`(step × cells) + cell`).
    occ: Vec<u32>,
    /// Per cell and heading, the passable cell ahead ([`ahead_table`]; the map does not
    /// change under this planner).
    ahead: Vec<[Cell; 4]>,
    search: Search,
    stats: WindowStats,
    /// The last step's plan's cost, all robots' added up.
    planned: u64,
    /// The most robots with a new goal planned again alone in one step.
    repairs: usize,
    /// Per robot, the goal its plan was last made or planned again for (its cell without
    /// one): a robot whose goal differs waits for its repair.
    planned_for: Vec<Cell>,
    /// The robot the next step's repairs start from (they go round the robots in order).
    next_repair: u32,
    /// The robots with a new goal left for a later step's repairs at the last step.
    awaiting: usize,
    /// The cells of whole fields a step may complete, and those this step may still.
    completions_per_step: u64,
    completions: u64,
}

impl TurnWindow {
    /// The planner for `robots` turning robots on a map of `cells` cells.
    pub fn new(cells: usize, robots: usize, settings: WindowSettings) -> Self {
        let window = settings.window.max(1);
        Self {
            layer: TurnPibt::new(cells, robots),
            window,
            rounds: settings.rounds,
            group: settings.group.max(1),
            fresh_every: if robots <= FRESH_ROBOTS { 1 } else { window },
            turning: true,
            rng: ChaCha8Rng::seed_from_u64(0x7e11),
            cells,
            plans: Vec::new(),
            occ: Vec::new(),
            ahead: Vec::new(),
            search: Search::default(),
            stats: WindowStats::default(),
            planned: 0,
            repairs: settings.repairs,
            planned_for: Vec::new(),
            next_repair: 0,
            awaiting: 0,
            completions_per_step: settings.completions,
            completions: 0,
        }
    }

    /// The same planner for robots on the grid, which move to any neighbour at once (to
    /// measure what turning costs): [`TurnWindow::cells`] instead of actions.
    pub fn on_grid(cells: usize, robots: usize, settings: WindowSettings) -> Self {
        Self {
            layer: TurnPibt::on_grid(cells, robots),
            turning: false,
            ..Self::new(cells, robots, settings)
        }
    }

    /// What the planner did so far.
    pub fn stats(&self) -> WindowStats {
        self.stats
    }

    /// The cost of the plan the last step executed the first action of: per robot the step
    /// it first stands on its goal within the window, else W plus its estimate from the
    /// window's end, all robots' added up (a robot whose field waited counts 0).
    pub fn planned_cost(&self) -> u64 {
        self.planned
    }

    /// How many robots with a new goal the last step left for a later step's repairs (beyond
    /// its [`WindowSettings::repairs`], or waiting for their distance field).
    pub fn awaiting_repair(&self) -> usize {
        self.awaiting
    }

    /// The robots' actions for step `t` from `states`, each towards its goal (`None`: it has
    /// none and may be pushed aside): the first step of the refined joint plan, free of vertex
    /// and edge conflicts, never into an obstacle or off the map.
    pub fn actions(
        &mut self,
        grid: &Grid,
        t: u32,
        states: &[TurnState],
        goals: &[Option<Cell>],
    ) -> Vec<TurnAction> {
        debug_assert!(self.turning);
        self.plan_step(grid, t, states, goals);
        self.plans.iter().map(|p| action(p[0], p[1])).collect()
    }

    /// Every robot's next cell for step `t` (no vertex conflict, no swap), robots on the
    /// grid ([`TurnWindow::on_grid`]; their headings are not read).
    pub fn cells(
        &mut self,
        grid: &Grid,
        t: u32,
        states: &[TurnState],
        goals: &[Option<Cell>],
    ) -> Vec<Cell> {
        debug_assert!(!self.turning);
        let east: Vec<TurnState> = states
            .iter()
            .map(|s| TurnState {
                heading: Heading::East,
                ..*s
            })
            .collect();
        self.plan_step(grid, t, &east, goals);
        self.plans.iter().map(|p| p[1].cell).collect()
    }

    /// The refined joint plan for step `t` into `self.plans`.
    fn plan_step(&mut self, grid: &Grid, t: u32, states: &[TurnState], goals: &[Option<Cell>]) {
        let n = states.len();
        if self.ahead.len() != grid.len() {
            self.ahead = ahead_table(grid);
        }
        let w = self.window;
        let targets: Vec<Cell> = (0..n).map(|k| goals[k].unwrap_or(states[k].cell)).collect();
        let priorities = self.layer.priorities().to_vec();
        // The last plan, shifted and extended, where it starts from the states now.
        let shifted = (self.plans.len() == n
            && self
                .plans
                .iter()
                .zip(states)
                .all(|(p, s)| p.len() == w + 1 && p[1] == *s))
        .then(|| {
            let mut plans = std::mem::take(&mut self.plans);
            let ends: Vec<TurnState> = plans.iter().map(|p| p[w]).collect();
            let next = self.rollout(grid, t + w as u32, &ends, goals, 1);
            for (p, e) in plans.iter_mut().zip(next) {
                p.remove(0);
                p.push(e[1]);
            }
            plans
        });
        self.layer.set_priorities(&priorities);
        let roll = t as usize % self.fresh_every == 0;
        self.plans = match shifted {
            Some(plans) if !roll => plans,
            Some(plans) => {
                let fresh = self.rollout(grid, t, states, goals, w);
                self.layer.set_priorities(&priorities);
                if self.total(grid, &plans, &targets) <= self.total(grid, &fresh, &targets) {
                    self.stats.kept += 1;
                    plans
                } else {
                    fresh
                }
            }
            None => {
                let fresh = self.rollout(grid, t, states, goals, w);
                self.layer.set_priorities(&priorities);
                fresh
            }
        };
        if self.planned_for.len() != n {
            // The first step: its rollout plans every robot towards its goal.
            self.planned_for.clone_from(&targets);
        }
        // The robots whose goal changed since their plan was made (a new task or errand),
        // from the one the last step's repairs stopped at, round the robots in order.
        let start = self.next_repair.min(n as u32);
        let changed: Vec<u32> = (start..n as u32)
            .chain(0..start)
            .filter(|&k| self.planned_for[k as usize] != targets[k as usize])
            .collect();
        self.refine(grid, states, &targets, &changed);
        // The real priorities: aged by the step executed.
        let mut aged = priorities;
        aged.resize(n, 0);
        for k in 0..n {
            aged[k] = if self.plans[k][1].cell == targets[k] {
                0
            } else {
                aged[k].saturating_add(1)
            };
        }
        self.layer.set_priorities(&aged);
        self.layer.hold_fields(false);
    }

    /// PIBT's joint plan of `steps` steps from `states` (each robot's states, `steps + 1`).
    fn rollout(
        &mut self,
        grid: &Grid,
        t: u32,
        states: &[TurnState],
        goals: &[Option<Cell>],
        steps: usize,
    ) -> Vec<Vec<TurnState>> {
        let mut plans: Vec<Vec<TurnState>> = states
            .iter()
            .map(|&s| {
                let mut p = Vec::with_capacity(self.window + 1);
                p.push(s);
                p
            })
            .collect();
        let mut now = states.to_vec();
        for i in 0..steps {
            if self.turning {
                let actions = self.layer.actions(grid, t + i as u32, &now, goals);
                for (k, a) in actions.into_iter().enumerate() {
                    now[k] = now[k].after(a, grid).unwrap_or(now[k]);
                }
            } else {
                let next = self.layer.cells(grid, t + i as u32, &now, goals);
                for (s, &c) in now.iter_mut().zip(next) {
                    s.cell = c;
                }
            }
            // The step's first call made the new fields its budget allows; the rest wait.
            self.layer.hold_fields(true);
            for (p, &s) in plans.iter_mut().zip(&now) {
                p.push(s);
            }
        }
        plans
    }

    /// The plans' costs added up.
    fn total(&mut self, grid: &Grid, plans: &[Vec<TurnState>], targets: &[Cell]) -> u64 {
        (0..plans.len())
            .map(|k| u64::from(self.cost(grid, k, &plans[k], targets[k])))
            .sum()
    }

    /// Robot `robot`'s cost of `plan` towards `target`: the first step on the target, else
    /// the window plus the estimate from the plan's last state.
    /// A robot whose field waits for a later step's budget costs 0 in every plan.
    fn cost(&mut self, grid: &Grid, robot: usize, plan: &[TurnState], target: Cell) -> u32 {
        if self.layer.waits_for_field(robot) {
            return 0;
        }
        if let Some(i) = plan.iter().position(|s| s.cell == target) {
            return i as u32;
        }
        let end = plan[plan.len() - 1];
        let mut query = [end.cell; 5];
        let mut len = 1;
        for &c in &self.ahead[end.cell as usize] {
            if c != NONE {
                query[len] = c;
                len += 1;
            }
        }
        let dist = self
            .layer
            .fields_mut()
            .field(grid, robot, target, &query[..len]);
        (plan.len() - 1) as u32 + estimate(&self.ahead, dist, end, self.turning)
    }

    /// Rounds of large-neighbourhood search on `self.plans`.
    fn refine(&mut self, grid: &Grid, states: &[TurnState], targets: &[Cell], changed: &[u32]) {
        let n = states.len();
        let (w, cells) = (self.window, self.cells);
        self.occ.clear();
        self.occ.resize((w + 1) * cells, NONE);
        for (k, p) in self.plans.iter().enumerate() {
            for (i, s) in p.iter().enumerate() {
                self.occ[i * cells + s.cell as usize] = k as u32;
            }
        }
        // The delayed robots: a cost above the estimate from the state now.
        let mut costs = vec![0u32; n];
        let mut delayed = Vec::new();
        for k in 0..n {
            let plan = std::mem::take(&mut self.plans[k]);
            costs[k] = self.cost(grid, k, &plan, targets[k]);
            let now = self.cost(grid, k, &plan[..1], targets[k]);
            self.plans[k] = plan;
            if costs[k] > now {
                delayed.push(k as u32);
            }
        }
        self.planned = costs.iter().map(|&c| u64::from(c)).sum();
        let mut group = Vec::with_capacity(self.group);
        // Repaired first: each robot with a new goal, whose plan still leads to the old one,
        // up to the step's number of repairs (the rest, and those whose field waits, at a
        // later step). A plan kept because the old one costs no more is as good a plan
        // towards the new goal.
        let mut tried = 0;
        self.awaiting = changed.len();
        self.completions = self.completions_per_step;
        for &k in changed {
            if tried == self.repairs {
                self.next_repair = k;
                break;
            }
            if !self.layer.waits_for_field(k as usize) {
                tried += 1;
                group.clear();
                group.push(k);
                let Some(kept) = self.try_group(grid, states, targets, &group, &mut costs) else {
                    continue; // its field is not whole yet, nor within the step's budget
                };
                if kept {
                    self.stats.repaired += 1;
                }
                self.planned_for[k as usize] = targets[k as usize];
                self.awaiting -= 1;
            }
        }
        if delayed.is_empty() {
            return;
        }
        for _ in 0..self.rounds {
            self.stats.rounds += 1;
            let seed = delayed[self.rng.random_range(0..delayed.len())];
            self.gather(grid, seed, &mut group);
            // Shuffle the group's order of planning.
            for i in (1..group.len()).rev() {
                let j = self.rng.random_range(0..=i);
                group.swap(i, j);
            }
            if self.try_group(grid, states, targets, &group, &mut costs) == Some(true) {
                self.stats.improved += 1;
            }
        }
    }

    /// Plans `group` again, one robot after the other in its order, against every other
    /// robot's plan, and keeps the new plans if their costs add up to less than `costs` of
    /// the old ones (then `costs` is brought up to date); whether it kept them, or `None`
    /// when the fields of the group that are not whole yet would cost more cells than the
    /// step has left to complete ([`COMPLETIONS_PER_STEP`]): then nothing changes.
    fn try_group(
        &mut self,
        grid: &Grid,
        states: &[TurnState],
        targets: &[Cell],
        group: &[u32],
        costs: &mut [u32],
    ) -> Option<bool> {
        let (w, cells) = (self.window, self.cells);
        let partial = group
            .iter()
            .filter(|&&k| {
                let r = k as usize;
                self.layer
                    .fields_mut()
                    .kept_complete(r, targets[r])
                    .is_none()
            })
            .count() as u64;
        let need = partial * grid.len() as u64;
        if need > self.completions {
            return None;
        }
        self.completions -= need;
        let before: u32 = group.iter().map(|&k| costs[k as usize]).sum();
        let mut old = Vec::with_capacity(group.len());
        for &k in group {
            let plan = std::mem::take(&mut self.plans[k as usize]);
            self.unmark(k, &plan);
            old.push(plan);
        }
        let mut after = 0u32;
        let mut planned = 0;
        for &k in group {
            let r = k as usize;
            let dist = self.layer.fields_mut().complete(grid, r, targets[r]);
            let within = Within {
                ahead: &self.ahead,
                occ: &self.occ,
                cells,
                window: w,
                turning: self.turning,
            };
            match self.search.plan(within, states[r], targets[r], dist) {
                Some(plan) => {
                    after += self.cost(grid, r, &plan, targets[r]);
                    self.mark(k, &plan);
                    self.plans[r] = plan;
                    planned += 1;
                }
                None => break,
            }
        }
        if planned == group.len() && after < before {
            self.stats.saved += u64::from(before - after);
            self.planned -= u64::from(before - after);
            for &k in group {
                let r = k as usize;
                let plan = std::mem::take(&mut self.plans[r]);
                costs[r] = self.cost(grid, r, &plan, targets[r]);
                self.plans[r] = plan;
            }
            Some(true)
        } else {
            for &k in &group[..planned] {
                let plan = std::mem::take(&mut self.plans[k as usize]);
                self.unmark(k, &plan);
            }
            for (&k, plan) in group.iter().zip(old) {
                self.mark(k, &plan);
                self.plans[k as usize] = plan;
            }
            Some(false)
        }
    }

    /// The group around robot `seed`: it, then the robots on the cells of its plan at any
    /// step of the window, then those of the cells next to them, breadth first, up to the
    /// group's size (never a robot whose field waits: its plan stays PIBT's).
    fn gather(&self, grid: &Grid, seed: u32, group: &mut Vec<u32>) {
        group.clear();
        group.push(seed);
        let (w, cells) = (self.window, self.cells);
        let mut seen: Vec<Cell> = Vec::new();
        let mut queue: std::collections::VecDeque<Cell> = std::collections::VecDeque::new();
        for s in &self.plans[seed as usize] {
            if !seen.contains(&s.cell) {
                seen.push(s.cell);
                queue.push_back(s.cell);
            }
        }
        while let Some(c) = queue.pop_front() {
            for i in 0..=w {
                let k = self.occ[i * cells + c as usize];
                if k != NONE && !group.contains(&k) && !self.layer.waits_for_field(k as usize) {
                    group.push(k);
                    if group.len() == self.group {
                        return;
                    }
                }
            }
            if seen.len() < 16 * self.group {
                for v in grid.passable_neighbours(c) {
                    if !seen.contains(&v) {
                        seen.push(v);
                        queue.push_back(v);
                    }
                }
            }
        }
    }

    fn mark(&mut self, robot: u32, plan: &[TurnState]) {
        for (i, s) in plan.iter().enumerate() {
            self.occ[i * self.cells + s.cell as usize] = robot;
        }
    }

    fn unmark(&mut self, robot: u32, plan: &[TurnState]) {
        for (i, s) in plan.iter().enumerate() {
            let slot = &mut self.occ[i * self.cells + s.cell as usize];
            if *slot == robot {
                *slot = NONE;
            }
        }
    }
}

/// The action from `from` to `to`, one step apart in a plan.
fn action(from: TurnState, to: TurnState) -> TurnAction {
    if from.cell != to.cell {
        TurnAction::Forward
    } else if to.heading == from.heading.clockwise() {
        TurnAction::Clockwise
    } else if to.heading == from.heading.counter_clockwise() {
        TurnAction::CounterClockwise
    } else {
        TurnAction::Wait
    }
}

/// Per cell and heading (the competition's orientation order), the passable cell ahead
/// (`NONE`: off the map or an obstacle).
fn ahead_table(grid: &Grid) -> Vec<[Cell; 4]> {
    (0..grid.len() as Cell)
        .map(|c| {
            Heading::ALL.map(|h| {
                h.ahead(grid, c)
                    .filter(|&a| grid.is_passable(a))
                    .unwrap_or(NONE)
            })
        })
        .collect()
}

/// The steps a robot in `state` needs at least to reach the target of `dist`: its distance,
/// plus the turns to face a neighbour one nearer (a grid's neighbours differ by one, so a
/// first move away costs two more). Never above the true steps left, and changes by at most
/// one a step (A*'s heuristic). On the grid (`turning` false), the distance alone.
fn estimate(ahead: &[[Cell; 4]], dist: &[u16], state: TurnState, turning: bool) -> u32 {
    let d = u32::from(dist[state.cell as usize]);
    if d >= u32::from(u16::MAX - 1) {
        return FAR;
    }
    if d == 0 || !turning {
        return d;
    }
    let nearer = |h: Heading| {
        let c = ahead[state.cell as usize][h.index()];
        c != NONE && u32::from(dist[c as usize]) + 1 == d
    };
    let h = state.heading;
    if nearer(h) {
        d
    } else if nearer(h.clockwise()) || nearer(h.counter_clockwise()) {
        d + 1
    } else {
        d + 2
    }
}

/// A* over (cell, heading, step) within the window, against the other robots' plans: a
/// bucket queue over the estimate of a whole plan's cost (which grows by at most four a
/// step), deepest first within a bucket.
#[derive(Debug, Clone, Default)]
struct Search {
    parent: FxHashMap<u32, u32>,
    buckets: Vec<Vec<u32>>,
}

/// What a search plans within: the map's moves, the other robots' plans (the robot on each
/// cell at each step of the window), the map's cells, the window, and whether the robots
/// turn.
#[derive(Clone, Copy)]
struct Within<'a> {
    ahead: &'a [[Cell; 4]],
    occ: &'a [u32],
    cells: usize,
    window: usize,
    turning: bool,
}

impl Search {
    /// The cheapest plan of the window's steps from `start` towards `target` that meets no
    /// other robot's plan (no shared cell at a step, no swap); `None` when every way
    /// collides (a robot bound to enter the start cell).
    fn plan(
        &mut self,
        within: Within<'_>,
        start: TurnState,
        target: Cell,
        dist: &[u16],
    ) -> Option<Vec<TurnState>> {
        let Within {
            ahead,
            occ,
            cells,
            window,
            turning,
        } = within;
        let id =
            |i: usize, s: TurnState| ((i * cells + s.cell as usize) * 4 + s.heading.index()) as u32;
        let state = |id: u32| {
            let slot = id as usize / 4;
            (
                slot / cells,
                TurnState {
                    cell: (slot % cells) as Cell,
                    heading: Heading::ALL[id as usize % 4],
                },
            )
        };
        self.parent.clear();
        for b in &mut self.buckets {
            b.clear();
        }
        let s0 = id(0, start);
        self.parent.insert(s0, s0);
        let f0 = estimate(ahead, dist, start, turning);
        let mut at = 0usize;
        self.push(0, s0);
        let mut next = Vec::with_capacity(5);
        loop {
            while at < self.buckets.len() && self.buckets[at].is_empty() {
                at += 1;
            }
            let node = self.buckets.get_mut(at)?.pop()?;
            let (i, s) = state(node);
            let terminal = i == window
                || (s.cell == target
                    && (i + 1..=window).all(|j| occ[j * cells + s.cell as usize] == NONE));
            if terminal {
                let mut plan = vec![s; window + 1];
                let (mut back, mut j) = (node, i);
                while j > 0 {
                    back = self.parent[&back];
                    j -= 1;
                    plan[j] = state(back).1;
                }
                return Some(plan);
            }
            next.clear();
            next.push(s);
            let around = &ahead[s.cell as usize];
            if turning {
                let forward = around[s.heading.index()];
                if forward != NONE {
                    next.push(TurnState { cell: forward, ..s });
                }
                next.push(TurnState {
                    heading: s.heading.clockwise(),
                    ..s
                });
                next.push(TurnState {
                    heading: s.heading.counter_clockwise(),
                    ..s
                });
            } else {
                next.extend(
                    around
                        .iter()
                        .filter(|&&c| c != NONE)
                        .map(|&cell| TurnState { cell, ..s }),
                );
            }
            for &n in &next {
                if occ[(i + 1) * cells + n.cell as usize] != NONE {
                    continue;
                }
                if n.cell != s.cell {
                    let there = occ[i * cells + n.cell as usize];
                    if there != NONE && occ[(i + 1) * cells + s.cell as usize] == there {
                        continue;
                    }
                }
                let nid = id(i + 1, n);
                if self.parent.contains_key(&nid) {
                    continue;
                }
                self.parent.insert(nid, node);
                let h = if n.cell == target {
                    0
                } else {
                    estimate(ahead, dist, n, turning)
                };
                // f never falls below f0 (a consistent estimate).
                let f = ((i + 1) as u32 + h).max(f0);
                self.push((f - f0) as usize, nid);
            }
        }
    }

    fn push(&mut self, bucket: usize, node: u32) {
        if self.buckets.len() <= bucket {
            self.buckets.resize_with(bucket + 1, Vec::new);
        }
        self.buckets[bucket].push(node);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::turning::joint_step;
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_estimate_counts_the_turns_to_face_a_nearer_cell() {
        let g = Grid::new(5, 1).unwrap();
        let g = &ahead_table(&g);
        let dist: Vec<u16> = vec![4, 3, 2, 1, 0];
        let at = |heading| TurnState { cell: 0, heading };
        assert_eq!(estimate(g, &dist, at(Heading::East), true), 4);
        assert_eq!(estimate(g, &dist, at(Heading::North), true), 5);
        assert_eq!(estimate(g, &dist, at(Heading::South), true), 5);
        assert_eq!(estimate(g, &dist, at(Heading::West), true), 6);
        assert_eq!(estimate(g, &dist, at(Heading::West), false), 4);
        let there = TurnState {
            cell: 4,
            heading: Heading::West,
        };
        assert_eq!(estimate(g, &dist, there, true), 0);
    }

    /// Runs `planner` from `states` towards fixed `goals` for `steps` steps, every joint step
    /// checked by the competition's rules; the states after each step.
    fn drive(
        planner: &mut TurnWindow,
        g: &Grid,
        mut states: Vec<TurnState>,
        goals: &[Option<Cell>],
        steps: u32,
    ) -> (Vec<Vec<TurnAction>>, Vec<TurnState>) {
        let mut taken = Vec::new();
        for t in 0..steps {
            let a = planner.actions(g, t, &states, goals);
            states = joint_step(g, &states, &a).unwrap_or_else(|e| panic!("step {t}: {e}"));
            taken.push(a);
        }
        (taken, states)
    }

    /// A short window and budget for the tests' crowds (the first tier is unoptimised).
    const SMALL: WindowSettings = WindowSettings {
        window: 8,
        rounds: 30,
        group: 4,
        repairs: REPAIRS,
        completions: COMPLETIONS_PER_STEP,
    };

    fn at(cell: Cell, heading: Heading) -> TurnState {
        TurnState { cell, heading }
    }

    #[test]
    fn a_robot_facing_away_turns_twice_then_drives() {
        let g = Grid::new(5, 1).unwrap();
        let mut p = TurnWindow::new(g.len(), 1, WindowSettings::default());
        let (taken, end) = drive(&mut p, &g, vec![at(0, Heading::West)], &[Some(4)], 7);
        let first: Vec<TurnAction> = taken.iter().map(|a| a[0]).collect();
        assert!(
            first[..2] == [TurnAction::Clockwise; 2]
                || first[..2] == [TurnAction::CounterClockwise; 2],
            "{first:?}"
        );
        assert_eq!(first[2..6], [TurnAction::Forward; 4]);
        assert_eq!(end[0].cell, 4);
    }

    #[test]
    fn robots_head_on_in_a_corridor_pass_at_its_bay() {
        // A corridor of 7 cells with one bay below its middle; the robots face each other
        // from its ends and must swap ends: one waits in the bay, turning there.
        let mut g = Grid::new(7, 2).unwrap();
        for x in (0..7).filter(|&x| x != 3) {
            g.set_blocked(g.cell(x, 1), true);
        }
        let starts = vec![at(0, Heading::East), at(6, Heading::West)];
        let goals = [Some(6), Some(0)];
        let mut p = TurnWindow::new(g.len(), 2, WindowSettings::default());
        let (_, end) = drive(&mut p, &g, starts, &goals, 40);
        assert_eq!((end[0].cell, end[1].cell), (6, 0));
    }

    #[test]
    fn a_robot_in_a_dead_end_makes_a_u_turn_and_leaves() {
        // A corridor (row 1 of 5 × 2) with a one-cell pocket above its middle: robot 0 in the
        // pocket faces its closed end and must turn about and leave east, while robot 1
        // drives west along the corridor past the pocket's mouth.
        let mut g = Grid::new(5, 2).unwrap();
        for x in (0..5).filter(|&x| x != 2) {
            g.set_blocked(g.cell(x, 0), true);
        }
        let starts = vec![
            at(g.cell(2, 0), Heading::North),
            at(g.cell(4, 1), Heading::West),
        ];
        let goals = [Some(g.cell(4, 1)), Some(g.cell(0, 1))];
        let mut p = TurnWindow::new(g.len(), 2, WindowSettings::default());
        let (taken, end) = drive(&mut p, &g, starts, &goals, 16);
        assert_eq!((end[0].cell, end[1].cell), (g.cell(4, 1), g.cell(0, 1)));
        let turns = taken
            .iter()
            .filter(|a| matches!(a[0], TurnAction::Clockwise | TurnAction::CounterClockwise))
            .count();
        assert!(turns >= 3, "{taken:?}");
    }

    /// A random 12 × 12 map with 15 % obstacles, `n` robots on its largest component with
    /// random headings, and goals on it; and the component's cells.
    fn crowd(seed: u64, n: usize) -> (Grid, Vec<TurnState>, Vec<Cell>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut g = Grid::new(12, 12).unwrap();
        for c in 0..g.len() as Cell {
            if rng.random_bool(0.15) {
                g.set_blocked(c, true);
            }
        }
        let mut free = g.largest_component();
        for i in 0..n {
            let j = rng.random_range(i..free.len());
            free.swap(i, j);
        }
        let states = free[..n]
            .iter()
            .map(|&c| at(c, Heading::ALL[rng.random_range(0..4)]))
            .collect();
        (g, states, free)
    }

    #[test]
    fn a_step_repairs_at_most_its_share_of_new_goals_and_the_rest_later() {
        let n = 30;
        let (g, start, free) = crowd(1, n);
        let settings = WindowSettings {
            repairs: 4,
            ..SMALL
        };
        let mut p = TurnWindow::new(g.len(), n, settings);
        let first: Vec<Option<Cell>> = (0..n).map(|k| Some(free[n + k])).collect();
        let mut s = joint_step(&g, &start, &p.actions(&g, 0, &start, &first)).unwrap();
        assert_eq!(p.awaiting_repair(), 0);
        // Every robot is handed a new goal at once: 4 are planned again a step.
        let second: Vec<Option<Cell>> = (0..n).map(|k| Some(free[2 * n + k])).collect();
        let mut left = Vec::new();
        for t in 1..12 {
            let a = p.actions(&g, t, &s, &second);
            s = joint_step(&g, &s, &a).unwrap_or_else(|e| panic!("step {t}: {e}"));
            left.push(p.awaiting_repair());
        }
        let expected: Vec<usize> = (1..12).map(|t| n.saturating_sub(4 * t)).collect();
        assert_eq!(left, expected);
        // Without a limit, all at the first step.
        let mut q = TurnWindow::new(g.len(), n, SMALL);
        let s = joint_step(&g, &start, &q.actions(&g, 0, &start, &first)).unwrap();
        q.actions(&g, 1, &s, &second);
        assert_eq!(q.awaiting_repair(), 0);
    }

    #[test]
    fn repairs_and_rounds_wait_for_the_fields_a_step_may_complete() {
        // A 40 × 40 map: PIBT reads each field only near its robot, so a repair or a round
        // needs whole fields, 1,600 cells each.
        let n = 30;
        let g = Grid::new(40, 40).unwrap();
        let start: Vec<TurnState> = (0..n as Cell)
            .map(|k| at(g.cell(5 + k, 2), Heading::East))
            .collect();
        let first: Vec<Option<Cell>> = (0..n as u32).map(|k| Some(g.cell(5 + k, 10))).collect();
        let second: Vec<Option<Cell>> = (0..n as u32).map(|k| Some(g.cell(5 + k, 37))).collect();
        let run = |completions: u64| {
            let settings = WindowSettings {
                completions,
                ..SMALL
            };
            let mut p = TurnWindow::new(g.len(), n, settings);
            let mut s = start.clone();
            let mut left = Vec::new();
            for t in 0..6 {
                let goals = if t == 0 { &first } else { &second };
                let a = p.actions(&g, t, &s, goals);
                s = joint_step(&g, &s, &a).unwrap_or_else(|e| panic!("step {t}: {e}"));
                left.push(p.awaiting_repair());
            }
            (left, p.stats())
        };
        // No whole field allowed: no repair, no round kept, every new goal left waiting.
        let (left, stats) = run(0);
        assert_eq!(left, [0, n, n, n, n, n]);
        assert_eq!((stats.repaired, stats.improved), (0, 0), "{stats:?}");
        // Room for 5 whole fields a step: at most 5 repairs a step.
        let (left, _) = run(5 * g.len() as u64);
        assert!(left[1] >= n - 5, "{left:?}");
        assert!(left[5] < left[1], "{left:?}");
        // The default: every repair at the step of the change.
        let (left, _) = run(COMPLETIONS_PER_STEP);
        assert_eq!(left[1..], [0; 5]);
    }

    #[test]
    fn crowds_never_collide_finish_errands_and_repeat() {
        for seed in 0..4u64 {
            let n = 20 + 10 * seed as usize;
            let (g, start, free) = crowd(seed, n);
            let run = || {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed + 100);
                let mut goals: Vec<Option<Cell>> = (0..n)
                    .map(|_| Some(free[rng.random_range(0..free.len())]))
                    .collect();
                let mut p = TurnWindow::new(g.len(), n, SMALL);
                let (mut s, mut done, mut all) = (start.clone(), 0, Vec::new());
                for t in 0..120 {
                    let a = p.actions(&g, t, &s, &goals);
                    s = joint_step(&g, &s, &a).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
                    for k in 0..n {
                        if goals[k] == Some(s[k].cell) {
                            done += 1;
                            goals[k] = Some(free[rng.random_range(0..free.len())]);
                        }
                    }
                    all.push(a);
                }
                (done, all, p.stats())
            };
            let (done, first, stats) = run();
            assert!(done >= 2 * n, "seed {seed}: {done} errands for {n} robots");
            assert!(stats.improved > 0, "seed {seed}: {stats:?}");
            // Robots given a new goal were planned again at once, cheaper than their plans.
            assert!(stats.repaired > 0, "seed {seed}: {stats:?}");
            assert_eq!(run().1, first, "seed {seed}: the same run twice");
        }
    }

    #[test]
    fn refinement_never_makes_a_plan_worse() {
        for seed in 0..6u64 {
            let n = 30 + 5 * seed as usize;
            let (g, start, free) = crowd(seed, n);
            let goals: Vec<Option<Cell>> = (0..n).map(|k| Some(free[n + k])).collect();
            let planned = |rounds| {
                let settings = WindowSettings {
                    window: 10,
                    rounds,
                    group: 6,
                    repairs: REPAIRS,
                    completions: COMPLETIONS_PER_STEP,
                };
                let mut p = TurnWindow::new(g.len(), n, settings);
                p.actions(&g, 0, &start, &goals);
                p.planned_cost()
            };
            let (alone, refined) = (planned(0), planned(100));
            assert!(
                refined <= alone,
                "seed {seed}: {refined} after refinement, {alone} before"
            );
            assert!(
                refined < alone,
                "seed {seed}: nothing to refine in a crowd of {n}?"
            );
        }
    }

    #[test]
    fn on_the_grid_the_cells_are_distinct_and_never_swapped() {
        for seed in 0..3u64 {
            let n = 30;
            let (g, start, free) = crowd(seed, n);
            let goals: Vec<Option<Cell>> = (0..n).map(|k| Some(free[n + k])).collect();
            let mut p = TurnWindow::on_grid(g.len(), n, SMALL);
            let (mut s, mut reached) = (start.clone(), vec![false; n]);
            for t in 0..100 {
                let next = p.cells(&g, t, &s, &goals);
                for i in 0..n {
                    assert!(
                        next[i] == s[i].cell
                            || g.passable_neighbours(s[i].cell).any(|c| c == next[i]),
                        "seed {seed}, step {t}: robot {i} jumps"
                    );
                    for j in i + 1..n {
                        assert_ne!(next[i], next[j], "seed {seed}, step {t}: {i} and {j} meet");
                        let swap = next[i] == s[j].cell && next[j] == s[i].cell;
                        assert!(!swap, "seed {seed}, step {t}: {i} and {j} swap");
                    }
                }
                for (k, (st, &c)) in s.iter_mut().zip(&next).enumerate() {
                    st.cell = c;
                    reached[k] |= goals[k] == Some(c);
                }
            }
            // Every robot comes to its goal (a lifelong planner: it may be pushed off again).
            let home = reached.iter().filter(|&&r| r).count();
            assert_eq!(
                home, n,
                "seed {seed}: {home} of {n} robots came to their goals"
            );
        }
    }

    #[test]
    fn the_plan_is_the_same_on_one_thread_and_two() {
        let n = 40;
        let (g, start, free) = crowd(9, n);
        let goals: Vec<Option<Cell>> = (0..n).map(|k| Some(free[n + k])).collect();
        let on = |threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut p = TurnWindow::new(g.len(), n, SMALL);
                drive(&mut p, &g, start.clone(), &goals, 30).0
            })
        };
        assert_eq!(on(1), on(2));
    }
}
