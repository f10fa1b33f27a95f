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
//! The joint step itself is `mapf/pibt.rs`'s, the one PIBT that LaCAM's search uses too.
//!
//! Distances: per robot, a breadth-first distance field from its target over the current map,
//! made only when the robot needs more than its path's next cell, kept in the distance table
//! (`mapf/distances.rs`: grown only as far as it is read, repaired after a map change).

use crate::map::{Cell, Grid};
use crate::mapf::distances::DistanceTable;
pub use crate::mapf::distances::FIELD_BUDGET;
pub(crate) use crate::mapf::pibt::{tie, UNDECIDED};

/// The PIBT motion layer with its per-cell and per-robot state.
#[derive(Debug, Clone)]
pub(crate) struct Pibt {
    step: crate::mapf::pibt::Pibt,
    /// Per robot: steps since it last stood on its target (its priority).
    elapsed: Vec<u32>,
    order: Vec<u32>,
    fields: DistanceTable,
}

impl Pibt {
    /// The layer for a map of `cells` cells, its distance fields within [`FIELD_BUDGET`].
    pub fn new(cells: usize) -> Self {
        Self::with_field_budget(cells, FIELD_BUDGET)
    }

    /// The layer for a map of `cells` cells, its distance fields within `budget` bytes.
    pub fn with_field_budget(cells: usize, budget: usize) -> Self {
        Self {
            step: crate::mapf::pibt::Pibt::new(cells),
            elapsed: Vec::new(),
            order: Vec::new(),
            fields: DistanceTable::with_budget(budget),
        }
    }

    /// Obey the following rule `rule` from the next step on ([`crate::motion::Following`]).
    pub fn set_following(&mut self, rule: crate::motion::Following) {
        self.step.set_following(rule);
    }

    /// The map changed in the cells `changed` (obstacles added and removed): distance fields
    /// made before are out of date.
    pub fn map_changed(&mut self, changed: impl Iterator<Item = Cell>) {
        self.fields.map_changed(changed);
    }

    /// How many distance fields were computed so far.
    pub fn fields_computed(&self) -> u64 {
        self.fields.computed()
    }

    /// How many out-of-date distance fields were repaired so far (instead of made again).
    #[cfg(test)]
    pub fn fields_repaired(&self) -> u64 {
        self.fields.repaired()
    }

    /// The bytes the layer holds (its per-cell arrays and distance fields).
    pub fn bytes(&self) -> usize {
        self.step.bytes() + self.fields.bytes()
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
        let mut world = World {
            grid,
            t,
            current,
            preferred,
            targets,
            fields: &mut self.fields,
        };
        self.step
            .choose_all(&mut world, current, next, &self.elapsed, &mut self.order);
        self.step.clear(current);
        for k in 0..n {
            self.elapsed[k] = if next[k] == targets[k] {
                0
            } else {
                self.elapsed[k].saturating_add(1)
            };
        }
    }
}

/// What a step's choices read: a robot's candidates are its path's next cell where that is a
/// legal move, then its cell and passable neighbours, nearest to its target first (ties by a
/// hash of the step, the robot and the cell).
struct World<'a> {
    grid: &'a Grid,
    t: u32,
    current: &'a [Cell],
    preferred: &'a [Cell],
    targets: &'a [Cell],
    fields: &'a mut DistanceTable,
}

impl crate::mapf::pibt::Candidates for World<'_> {
    fn first(&mut self, robot: u32) -> Option<Cell> {
        let r = robot as usize;
        let p = self.preferred[r];
        (p != UNDECIDED
            && (p as usize) < self.grid.len()
            && self.grid.is_passable(p)
            && self.grid.is_unit_move(self.current[r], p))
        .then_some(p)
    }

    fn rest(&mut self, robot: u32, first: Option<Cell>, out: &mut Vec<Cell>) {
        let r = robot as usize;
        let c = self.current[r];
        let from = out.len();
        for v in std::iter::once(c).chain(self.grid.passable_neighbours(c)) {
            if Some(v) != first {
                out.push(v);
            }
        }
        let dist = self
            .fields
            .field(self.grid, r, self.targets[r], &out[from..]);
        let t = self.t;
        out[from..].sort_unstable_by_key(|&v| (dist[v as usize], tie(t, robot, v)));
    }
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

    #[test]
    fn a_following_rule_keeps_robots_out_of_the_cells_it_forbids() {
        use crate::motion::Following;
        // A 1-wide corridor of 6 cells, robots on cells 1, 2, 3 all bound east (targets 3, 4,
        // 5, each robot's path one cell on): robot k on cell k + 1 wants cell k + 2.
        let g = Grid::new(6, 1).unwrap();
        let current = [1, 2, 3];
        let step = |rule: Following, order: [u32; 3]| {
            let mut pibt = Pibt::new(g.len());
            pibt.set_following(rule);
            // Robot order[i] on cell i + 1: its path asks for the cell east.
            let mut cur = [0; 3];
            for (i, &k) in order.iter().enumerate() {
                cur[k as usize] = current[i];
            }
            let preferred: Vec<Cell> = cur.iter().map(|&c| c + 1).collect();
            let targets: Vec<Cell> = cur.iter().map(|&c| c + 2).collect();
            let mut next = vec![0; 3];
            pibt.choose(&g, 1, &cur, &preferred, &targets, &mut next);
            assert!(executed_collisions(&cur, &next) == 0, "{rule:?} {order:?}");
            (0..3)
                .filter(|&k| next[k] != cur[k])
                .map(|k| k as u32)
                .collect::<Vec<_>>()
        };
        // The robots west to east 0, 1, 2: each follows a lower index under index_order.
        assert_eq!(step(Following::Any, [0, 1, 2]), vec![0, 1, 2]);
        assert_eq!(step(Following::IndexOrder, [2, 1, 0]), vec![0, 1, 2]);
        // West to east 0, 1, 2: every follower has the lower index, only the front moves.
        assert_eq!(step(Following::IndexOrder, [0, 1, 2]), vec![2]);
        // West to east 1, 0, 2: robot 0 follows 2 (no), robot 1 follows 0 (yes, if 0 moves).
        assert_eq!(step(Following::IndexOrder, [1, 0, 2]), vec![2]);
        assert_eq!(step(Following::IndexOrder, [0, 2, 1]), vec![1, 2]);
        for order in [[0, 1, 2], [2, 1, 0], [1, 0, 2]] {
            assert_eq!(step(Following::Never, order), vec![order[2]], "{order:?}");
        }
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
        assert_eq!(tight.fields.live(), 1);
    }
}
