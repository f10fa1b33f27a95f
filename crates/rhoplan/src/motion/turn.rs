//! Motion layer for robots that turn ([`crate::turning`], MAPF_T): PIBT on cells, executed
//! with turns.
//!
//! Each step PIBT (`mapf/pibt.rs`) gives every robot a next cell, the candidates of a
//! robot ordered by the distance to its goal plus the turns the move needs (none to go
//! ahead, one to go left or right, two to go back; a wait counts as one). A robot facing its
//! next cell moves forward; one that does not turns towards it and stays. A robot whose next
//! cell stays occupied (its robot does not move out) stays too, and turns towards it if it
//! does not face it, until no moving robot is left with an occupied next cell. The executed
//! step is then free of vertex and edge conflicts: PIBT gives distinct cells and no swaps, and
//! every robot moving into an occupied cell follows a robot that leaves it. (A PIBT over the
//! turning robot's own moves, forward or stay, deadlocks: a robot asked to make way can then
//! only drive forward. Here a robot asked to make way turns to a free side and leaves a step
//! later.)

use crate::map::{Cell, Grid};
use crate::mapf::distances::{DistanceTable, FIELD_BUDGET};
use crate::mapf::pibt::{tie, Candidates, Pibt, UNDECIDED};
use crate::turning::{Heading, TurnAction, TurnState};

const NONE: u32 = u32::MAX;

/// The cells the new distance fields of a step may set together (2^27, about 134 million; a
/// new buffer counts a quarter of the map's cells): at the first step every robot needs a
/// field — on the League of Robot Runners' 10,000-robot warehouse 196 million cells set and
/// 1.4 GB of new buffers, 1.9 s on one core — so the last robots' fields wait a step or two
/// and each step stays within the competition's second; later steps need a few fields.
pub const FIELD_CELLS_PER_STEP: u64 = 1 << 27;

/// The new fields made together between two looks at [`FIELD_CELLS_PER_STEP`].
const FIELD_BATCH: usize = 256;

/// PIBT for robots that turn, with its distance fields and per-cell state kept between
/// steps.
#[derive(Debug, Clone)]
pub struct TurnPibt {
    step: Pibt,
    fields: DistanceTable,
    /// Steps since each robot last stood on its goal (PIBT's priority).
    elapsed: Vec<u32>,
    order: Vec<u32>,
    /// Per robot, this step: its cell, its goal (its cell without one), PIBT's next cell,
    /// whether it drives forward.
    current: Vec<Cell>,
    targets: Vec<Cell>,
    next: Vec<Cell>,
    execution: TurnExecution,
    /// Per robot, this step: its heading.
    headings: Vec<Heading>,
    /// The cells each robot's field is read at this step (its cell and neighbours), robot
    /// k's ending at `query_ends[k]`.
    queries: Vec<Cell>,
    query_ends: Vec<u32>,
    /// Per robot (robot, goal) for the distance table's prefetch, and the robots whose new
    /// field the step's budget left for the next step.
    requests: Vec<(usize, Cell)>,
    deferred: Vec<usize>,
    /// Per robot, this step: whether its field waits for the next step's budget (its
    /// candidates are then ordered as if its goal were its own cell).
    waiting: Vec<bool>,
    /// The new fields' cells per step and their batch ([`FIELD_CELLS_PER_STEP`],
    /// [`FIELD_BATCH`]).
    field_budget: (u64, usize),
    /// Whether a move's turns count in the order of a robot's candidates (false: robots on
    /// the grid, the comparison without turning).
    turning: bool,
    /// Whether the calls make no new fields (a planner running the layer ahead of time,
    /// after its step's first call: [`TurnPibt::hold_fields`]).
    held: bool,
}

impl TurnPibt {
    /// The layer for `robots` robots on a map of `cells` cells. It keeps every robot's
    /// distance field (2 bytes a cell) when they fit in 4.5 × [`FIELD_BUDGET`] (3.375 GiB, so
    /// that the League of Robot Runners' largest, 6,500 robots on the 254,930 cells of
    /// brc202d, fit within its 4 GB): a field dropped is searched again at the robot's next
    /// step, and at 10,000 robots on a 70,000-cell warehouse the default budget made a step ten
    /// times slower, on brc202d 3 GiB made it 40 times slower. Never less than
    /// [`FIELD_BUDGET`].
    pub fn new(cells: usize, robots: usize) -> Self {
        let all = robots.saturating_mul(cells).saturating_mul(2);
        Self {
            step: Pibt::new(cells),
            fields: DistanceTable::with_budget(all.clamp(FIELD_BUDGET, 9 * FIELD_BUDGET / 2)),
            elapsed: Vec::new(),
            order: Vec::new(),
            current: Vec::new(),
            targets: Vec::new(),
            next: Vec::new(),
            execution: TurnExecution::new(cells),
            headings: Vec::new(),
            queries: Vec::new(),
            query_ends: Vec::new(),
            requests: Vec::new(),
            deferred: Vec::new(),
            waiting: Vec::new(),
            field_budget: (FIELD_CELLS_PER_STEP, FIELD_BATCH),
            turning: true,
            held: false,
        }
    }

    /// The same PIBT for robots on the grid, which move to any neighbour at once: the
    /// candidates by distance alone, and [`TurnPibt::cells`] instead of actions (to measure
    /// what turning costs, not to enter the competition).
    pub fn on_grid(cells: usize, robots: usize) -> Self {
        Self {
            turning: false,
            ..Self::new(cells, robots)
        }
    }

    /// How many robots waited at the last step for a distance field that the step's budget
    /// ([`FIELD_CELLS_PER_STEP`]) left for the next (their candidates ordered as if they had
    /// no goal).
    pub fn waiting_for_fields(&self) -> usize {
        self.deferred.len()
    }

    /// Every robot's next cell for step `t` (no vertex conflict, no swap), PIBT's choice
    /// with the candidates as this layer orders them.
    pub fn cells(
        &mut self,
        grid: &Grid,
        t: u32,
        states: &[TurnState],
        goals: &[Option<Cell>],
    ) -> &[Cell] {
        self.choose(grid, t, states, goals);
        self.age();
        &self.next
    }

    /// The robots' actions for step `t` from `states` (collision-free), each towards its
    /// goal (`None`: it has none and may be pushed aside). The actions are free of vertex and
    /// edge conflicts and never move a robot into an obstacle or off the map.
    pub fn actions(
        &mut self,
        grid: &Grid,
        t: u32,
        states: &[TurnState],
        goals: &[Option<Cell>],
    ) -> Vec<TurnAction> {
        self.choose(grid, t, states, goals);
        self.headings.clear();
        self.headings.extend(states.iter().map(|s| s.heading));
        let actions = self.execution.execute(
            grid,
            &self.headings,
            &self.current,
            &mut self.next,
            |_| None,
            true,
        );
        self.age();
        actions
    }

    /// PIBT's next cells into `self.next`.
    fn choose(&mut self, grid: &Grid, t: u32, states: &[TurnState], goals: &[Option<Cell>]) {
        let n = states.len();
        self.current.clear();
        self.current.extend(states.iter().map(|s| s.cell));
        self.targets.clear();
        self.targets
            .extend((0..n).map(|k| goals[k].unwrap_or(self.current[k])));
        self.next.resize(n, UNDECIDED);
        self.elapsed.resize(n, 0);
        // Each robot reads its field at its cell and neighbours: the new fields (every
        // robot's at the first step, a few after each errand) made on all threads first, as
        // many as the step's budget allows; a robot left without one waits for it as if it
        // had no goal this step (it may be pushed aside), its priority still growing.
        // Ahead of time (`held`), the fields of the step's first call serve, and the robots
        // that wait for theirs keep waiting.
        if !(self.held && self.waiting.len() == n) {
            self.queries.clear();
            self.query_ends.clear();
            self.requests.clear();
            for (k, &c) in self.current.iter().enumerate() {
                self.queries.push(c);
                self.queries.extend(grid.passable_neighbours(c));
                self.query_ends.push(self.queries.len() as u32);
                self.requests.push((k, self.targets[k]));
            }
            let (queries, ends) = (&self.queries, &self.query_ends);
            self.deferred.clear();
            self.fields.prefetch(
                grid,
                &self.requests,
                |k| {
                    let start = if k == 0 { 0 } else { ends[k - 1] as usize };
                    &queries[start..ends[k] as usize]
                },
                self.field_budget,
                &mut self.deferred,
            );
            self.waiting.clear();
            self.waiting.resize(n, false);
            for &k in &self.deferred {
                self.waiting[k] = true;
            }
        }
        let mut world = World {
            grid,
            t,
            states,
            targets: &self.targets,
            waiting: &self.waiting,
            fields: &mut self.fields,
            turning: self.turning,
        };
        self.step.choose_all(
            &mut world,
            &self.current,
            &mut self.next,
            &self.elapsed,
            &mut self.order,
        );
        self.step.clear(&self.current);
    }

    /// PIBT's priorities: per robot, the steps since it last stood on its goal.
    pub fn priorities(&self) -> &[u32] {
        &self.elapsed
    }

    /// Sets PIBT's priorities (as [`TurnPibt::priorities`] gave them), so that a planner
    /// that runs the layer ahead of time can put them back.
    pub fn set_priorities(&mut self, elapsed: &[u32]) {
        self.elapsed.clear();
        self.elapsed.extend_from_slice(elapsed);
    }

    /// With `held`, the next calls make no new distance fields: a robot that waited for its
    /// field at the last call keeps waiting (for a planner that runs the layer several steps
    /// ahead within one step's budget of new fields).
    pub fn hold_fields(&mut self, held: bool) {
        self.held = held;
    }

    /// Whether robot `robot` waited at the last call for a distance field that the step's
    /// budget left for the next.
    pub fn waits_for_field(&self, robot: usize) -> bool {
        self.waiting.get(robot).copied().unwrap_or(false)
    }

    /// The robots' distance fields, shared with a planner built on this layer.
    pub(crate) fn fields_mut(&mut self) -> &mut DistanceTable {
        &mut self.fields
    }

    /// PIBT's priorities after the step: the steps since each robot last stood on its goal.
    fn age(&mut self) {
        for k in 0..self.next.len() {
            self.elapsed[k] = if self.next[k] == self.targets[k] {
                0
            } else {
                self.elapsed[k].saturating_add(1)
            };
        }
    }
}

/// The execution of a step of cell moves by robots that turn: a robot facing its next cell
/// drives forward; one that does not turns towards it and stays. A robot whose next cell
/// stays occupied (its robot does not move out) stays too, and so on down the queue, until no
/// moving robot is left with an occupied next cell. A robot that stays may turn towards a
/// cell it will want next (its path's next other cell), so that a wait is not lost.
///
/// Given next cells that are distinct, free of swaps and each the robot's own cell or a
/// neighbour, the executed step is free of vertex and edge conflicts: the robots that still
/// move are a subset of the given ones, and each enters a cell that is free or left.
#[derive(Debug, Clone)]
pub struct TurnExecution {
    moving: Vec<bool>,
    /// The robot whose next cell each cell is, if it is not its own (`NONE` elsewhere).
    wanted: Vec<u32>,
    /// The robots found to stay whose cell another robot wants: its stop to pass on.
    stopped: Vec<u32>,
}

impl TurnExecution {
    /// The execution on a map of `cells` cells.
    pub fn new(cells: usize) -> Self {
        Self {
            moving: Vec::new(),
            wanted: vec![NONE; cells],
            stopped: Vec::new(),
        }
    }

    /// The actions that execute the moves `current → next` of robots facing `headings`, with
    /// `next` rewritten to the cells the robots end on. `towards(k)` names the cell a robot
    /// that stays should face, if any. With `stop_behind` false the robots behind a robot
    /// that stays drive on regardless (the paper's stage 1, which observes collisions and
    /// avoids none: the step may then have vertex conflicts).
    pub fn execute(
        &mut self,
        grid: &Grid,
        headings: &[Heading],
        current: &[Cell],
        next: &mut [Cell],
        towards: impl Fn(usize) -> Option<Cell>,
        stop_behind: bool,
    ) -> Vec<TurnAction> {
        let n = current.len();
        self.moving.clear();
        self.stopped.clear();
        for k in 0..n {
            let moves = next[k] != current[k];
            self.moving
                .push(moves && headings[k].ahead(grid, current[k]) == Some(next[k]));
            if moves {
                self.wanted[next[k] as usize] = k as u32;
            }
            if !self.moving[k] && stop_behind {
                self.stopped.push(k as u32);
            }
        }
        while let Some(o) = self.stopped.pop() {
            let k = self.wanted[current[o as usize] as usize];
            if k != NONE && self.moving[k as usize] {
                self.moving[k as usize] = false;
                self.stopped.push(k);
            }
        }
        for k in 0..n {
            if next[k] != current[k] {
                self.wanted[next[k] as usize] = NONE;
            }
        }
        (0..n)
            .map(|k| {
                let state = TurnState {
                    cell: current[k],
                    heading: headings[k],
                };
                if self.moving[k] {
                    TurnAction::Forward
                } else {
                    let face = if next[k] == current[k] {
                        towards(k)
                    } else {
                        Some(next[k])
                    };
                    next[k] = current[k];
                    face.map_or(TurnAction::Wait, |c| turn_towards(grid, state, c))
                }
            })
            .collect()
    }
}

/// The turns from `heading` to face the neighbour `to` of `from`: 0, 1 (left or right) or 2.
fn turns(grid: &Grid, heading: Heading, from: Cell, to: Cell) -> u32 {
    if heading.ahead(grid, from) == Some(to) {
        0
    } else if heading.clockwise().ahead(grid, from) == Some(to)
        || heading.counter_clockwise().ahead(grid, from) == Some(to)
    {
        1
    } else {
        2
    }
}

/// The turn that brings `state` closer to facing its neighbour `to` (a wait if it faces it,
/// or if `to` is not a neighbour).
pub fn turn_towards(grid: &Grid, state: TurnState, to: Cell) -> TurnAction {
    let h = state.heading;
    if h.ahead(grid, state.cell) == Some(to) {
        TurnAction::Wait
    } else if h.counter_clockwise().ahead(grid, state.cell) == Some(to) {
        TurnAction::CounterClockwise
    } else if h.clockwise().ahead(grid, state.cell) == Some(to)
        || h.clockwise().clockwise().ahead(grid, state.cell) == Some(to)
    {
        TurnAction::Clockwise
    } else {
        TurnAction::Wait
    }
}

struct World<'a> {
    grid: &'a Grid,
    t: u32,
    states: &'a [TurnState],
    targets: &'a [Cell],
    waiting: &'a [bool],
    fields: &'a mut DistanceTable,
    turning: bool,
}

impl Candidates for World<'_> {
    fn first(&mut self, _robot: u32) -> Option<Cell> {
        None
    }

    fn rest(&mut self, robot: u32, _first: Option<Cell>, out: &mut Vec<Cell>) {
        let r = robot as usize;
        let s = self.states[r];
        let from = out.len();
        out.push(s.cell);
        out.extend(self.grid.passable_neighbours(s.cell));
        // A robot whose field waits: its own cell at 0, its neighbours at 1 (no field read).
        let dist = (!self.waiting[r]).then(|| {
            self.fields
                .field(self.grid, r, self.targets[r], &out[from..])
        });
        let (grid, t, turning) = (self.grid, self.t, self.turning);
        out[from..].sort_unstable_by_key(|&v| {
            let d = dist.map_or(u32::from(v != s.cell), |dist| u32::from(dist[v as usize]));
            let cost = if v == s.cell {
                // A wait costs a step more than a turn would; on the grid, as PIBT has it.
                d + u32::from(turning)
            } else if turning {
                d + turns(grid, s.heading, s.cell, v)
            } else {
                d
            };
            (cost, tie(t, robot, v))
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::turning::joint_step;
    use rand::{Rng, SeedableRng};

    #[test]
    fn a_robot_turns_then_drives_to_its_goal() {
        let g = Grid::new(3, 3).unwrap();
        let mut layer = TurnPibt::new(g.len(), 1);
        // From (0, 0) facing east to (0, 2): turn right once, then two steps south.
        let mut s = vec![TurnState {
            cell: 0,
            heading: Heading::East,
        }];
        let goal = [Some(g.cell(0, 2))];
        let mut taken = Vec::new();
        for t in 0..5 {
            let a = layer.actions(&g, t, &s, &goal);
            taken.push(a[0]);
            s = joint_step(&g, &s, &a).unwrap();
        }
        assert_eq!(s[0].cell, g.cell(0, 2));
        assert_eq!(
            taken[..3],
            [
                TurnAction::Clockwise,
                TurnAction::Forward,
                TurnAction::Forward
            ]
        );
    }

    #[test]
    fn a_robot_not_facing_its_next_cell_turns_and_the_one_behind_waits() {
        // A row of three: robot 0 on x = 1 facing north wants x = 2; robot 1 on x = 0 facing
        // east follows it onto x = 1 and must wait; robot 2 on x = 3 facing north waits and
        // turns towards x = 2, the cell its path goes to next.
        let g = Grid::new(4, 1).unwrap();
        let mut ex = TurnExecution::new(g.len());
        let headings = [Heading::North, Heading::East, Heading::North];
        let current = [1, 0, 3];
        let mut next = [2, 1, 3];
        let towards = |k| (k == 2).then_some(2);
        let actions = ex.execute(&g, &headings, &current, &mut next, towards, true);
        assert_eq!(
            actions,
            [
                TurnAction::Clockwise,
                TurnAction::Wait,
                TurnAction::CounterClockwise
            ]
        );
        assert_eq!(next, current);
    }

    #[test]
    fn a_queue_facing_its_way_drives_and_a_rotation_behind_a_turn_stops() {
        // Robots 0 → 1 → 2 in a row facing east, each into the next one's cell: all drive.
        let g = Grid::new(5, 1).unwrap();
        let mut ex = TurnExecution::new(g.len());
        let east = [Heading::East; 3];
        let mut next = [1, 2, 3];
        let a = ex.execute(&g, &east, &[0, 1, 2], &mut next, |_| None, true);
        assert_eq!(a, [TurnAction::Forward; 3]);
        assert_eq!(next, [1, 2, 3]);
        // The head of the queue faces south: it turns, and the whole queue waits.
        let mut next = [1, 2, 3];
        let heads = [Heading::East, Heading::East, Heading::West];
        let a = ex.execute(&g, &heads, &[0, 1, 2], &mut next, |_| None, true);
        assert_eq!(a[2], TurnAction::Clockwise);
        assert_eq!(a[..2], [TurnAction::Wait, TurnAction::Wait]);
        assert_eq!(next, [0, 1, 2]);
    }

    /// `n` robots in rows from the top left of the open map `g`, all facing `heading`, each
    /// with the goal mirrored through the map's centre.
    fn rows_across(g: &Grid, n: usize, heading: Heading) -> (Vec<TurnState>, Vec<Option<Cell>>) {
        let (w, h) = (g.width(), g.height());
        let at = |k: usize| (k as u32 % w, k as u32 / w);
        let states = (0..n)
            .map(|k| TurnState {
                cell: g.cell(at(k).0, at(k).1),
                heading,
            })
            .collect();
        let goals = (0..n)
            .map(|k| Some(g.cell(w - 1 - at(k).0, h - 1 - at(k).1)))
            .collect();
        (states, goals)
    }

    #[test]
    fn robots_over_the_field_budget_wait_a_step_for_their_fields() {
        // 30 robots in a 12×12 room, their goals across it; a budget of one cell a step served
        // 4 fields at a time: 4 robots get their field at each step, the others wait (and may
        // be pushed), and yet no step collides and every robot comes to its goal.
        let g = Grid::new(12, 12).unwrap();
        let n = 30;
        let (mut s, goals) = rows_across(&g, n, Heading::East);
        let mut layer = TurnPibt::new(g.len(), n);
        layer.field_budget = (1, 4);
        let (mut waiting, mut reached) = (Vec::new(), vec![false; n]);
        for t in 0..200 {
            let a = layer.actions(&g, t, &s, &goals);
            waiting.push(layer.waiting_for_fields());
            s = joint_step(&g, &s, &a).unwrap_or_else(|e| panic!("step {t}: {e}"));
            for k in 0..n {
                reached[k] |= Some(s[k].cell) == goals[k];
            }
        }
        assert_eq!(waiting[..8], [26, 22, 18, 14, 10, 6, 2, 0]);
        assert!(waiting[8..].iter().all(|&w| w == 0));
        assert!(reached.iter().all(|&r| r), "{reached:?}");
    }

    #[test]
    fn the_field_budget_keeps_small_crowds_as_they_were() {
        // Under the default budget nobody waits on a small map: the same actions as with an
        // unbounded one.
        let g = Grid::new(16, 16).unwrap();
        let n = 40;
        let (start, goals) = rows_across(&g, n, Heading::South);
        let run = |budget: (u64, usize)| {
            let mut layer = TurnPibt::new(g.len(), n);
            layer.field_budget = budget;
            let mut s = start.clone();
            let mut all = Vec::new();
            for t in 0..60 {
                let a = layer.actions(&g, t, &s, &goals);
                assert_eq!(layer.waiting_for_fields(), 0);
                s = joint_step(&g, &s, &a).unwrap();
                all.push(a);
            }
            all
        };
        assert_eq!(run((FIELD_CELLS_PER_STEP, FIELD_BATCH)), run((u64::MAX, n)));
    }

    #[test]
    fn crowds_of_turning_robots_never_collide_and_finish_errands() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for seed in 0..6u64 {
            let mut g = Grid::new(12, 12).unwrap();
            for c in 0..g.len() as Cell {
                if rng.random_bool(0.15) {
                    g.set_blocked(c, true);
                }
            }
            let free = g.largest_component();
            let n = 10 + 6 * seed as usize;
            let mut cells = free.clone();
            for i in 0..n {
                let j = rng.random_range(i..cells.len());
                cells.swap(i, j);
            }
            let mut s: Vec<TurnState> = cells[..n]
                .iter()
                .map(|&cell| TurnState {
                    cell,
                    heading: Heading::ALL[rng.random_range(0..4)],
                })
                .collect();
            let mut goals: Vec<Option<Cell>> = (0..n)
                .map(|_| Some(free[rng.random_range(0..free.len())]))
                .collect();
            let mut layer = TurnPibt::new(g.len(), n);
            let mut reached = 0;
            for t in 0..300 {
                let a = layer.actions(&g, t, &s, &goals);
                s = joint_step(&g, &s, &a).unwrap_or_else(|e| panic!("seed {seed}, step {t}: {e}"));
                for k in 0..n {
                    if goals[k] == Some(s[k].cell) {
                        reached += 1;
                        goals[k] = Some(free[rng.random_range(0..free.len())]);
                    }
                }
            }
            assert!(
                reached >= n,
                "seed {seed}: {reached} errands for {n} robots"
            );
        }
    }
}
