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

use crate::map::{Cell, Grid};
use crate::mapf::distances::DistanceTable;
pub use crate::mapf::distances::FIELD_BUDGET;

const NONE: u32 = u32::MAX;
/// A robot's next cell before it has chosen.
pub(crate) const UNDECIDED: Cell = Cell::MAX;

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
            here: vec![NONE; cells],
            claim: vec![NONE; cells],
            touched: Vec::new(),
            elapsed: Vec::new(),
            order: Vec::new(),
            cands: Vec::new(),
            stack: Vec::new(),
            fields: DistanceTable::with_budget(budget),
        }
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
        let dist = self
            .fields
            .field(world.grid, r, world.targets[r], &self.cands[from..]);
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
        assert_eq!(tight.fields.live(), 1);
    }
}
