//! Priority inheritance with backtracking (PIBT; Okumura, Machida, Défago and Tamura, "Priority
//! inheritance with backtracking for iterative multi-agent path finding", AIJ 2022): one joint
//! step of many robots, the one implementation that the motion layers ([`crate::motion::pibt`])
//! and LaCAM's successor generator ([`crate::mapf::lacam`]) share.
//!
//! Robots choose their next cells one after another. A robot tries its candidates in order
//! (given by the caller: a preferred cell first, then the rest, listed only when needed) and
//! takes the first that no robot has claimed and that is not the cell of a robot moving into
//! its own (no swap). If a robot that has not chosen yet stands on the chosen cell, it inherits
//! the priority and must move elsewhere; if it cannot, the request backtracks and the asking
//! robot tries its next candidate. A robot with no candidate left stays.
//!
//! Why the moves never collide: a cell is claimed by at most one robot (a robot that stays
//! claims its own cell, which only the robot that asked it to move can have claimed, and that
//! robot then chooses again); and a robot moves into an occupied cell only after the occupant
//! has chosen, not to the mover's cell.
//!
//! The swap (Okumura, "Improving LaCAM for scalable eventually optimal multi-agent
//! pathfinding", IJCAI 2023), where the candidates ask for it ([`Candidates::swap_partner`]):
//! two robots that must pass each other in a corridor too narrow for it would push each other
//! back and forth for ever. When the robot ahead stands on the best cell of a robot, and the
//! corridor has no room to step aside before a junction that the pair can reach by backing up,
//! the robot tries its candidates in reverse order (backing away) and, where it takes the first
//! of them, pulls the other into its cell; at the junction the two change places.
//!
//! Under a following rule other than [`Following::Any`], a robot takes no cell whose robot the
//! rule does not let it follow (with [`Following::Never`], no occupied cell: no robot is then
//! asked to move); every move into an occupied cell then obeys the rule.

use crate::map::Cell;
use crate::motion::Following;

const NONE: u32 = u32::MAX;

/// A robot's next cell before it has chosen.
pub(crate) const UNDECIDED: Cell = Cell::MAX;

/// Where each robot may go, in the order it tries.
pub(crate) trait Candidates {
    /// The robot's preferred cell, tried before the others are listed (`None`: none).
    fn first(&mut self, robot: u32) -> Option<Cell>;
    /// Append the robot's other candidates to `out`, in the order to try (not `first`).
    fn rest(&mut self, robot: u32, first: Option<Cell>, out: &mut Vec<Cell>);
    /// The swap (see the module): given `robot`'s whole candidate list `cands` (best first,
    /// listed at once because `first` gave none) and the step so far (`pibt`'s occupants,
    /// `next`'s choices), the robot it must change places with, if any. The default: none.
    fn swap_partner(
        &mut self,
        _robot: u32,
        _cands: &[Cell],
        _pibt: &Pibt,
        _next: &[Cell],
    ) -> Option<u32> {
        None
    }
}

/// One robot's choice in progress: its candidates are `cands[start..start + len]`, the next to
/// try at `idx`.
#[derive(Debug, Clone, Copy)]
struct Frame {
    robot: u32,
    start: u32,
    len: u32,
    idx: u32,
    /// Whether the candidates after the first are listed.
    expanded: bool,
    /// A root robot's best candidate that the following rule kept it from (its robot not
    /// chosen yet), and that robot: asked to vacate it if the root stays (`NONE`: none).
    wait_cell: Cell,
    wait_robot: u32,
    /// Whether the root stays and has asked `wait_robot` to vacate `wait_cell`; its outcome.
    vacating: Option<bool>,
    /// The robot it changes places with (its candidates then reversed; `NONE`: none).
    swap: u32,
}

/// What trying a robot's candidates gave.
enum Outcome {
    /// It chose a cell (`true`), or has to stay (`false`).
    Done(bool),
    /// It claimed a cell whose robot has not chosen yet: that robot chooses first.
    Ask(u32),
}

/// PIBT's per-cell state and scratch space, kept between steps.
#[derive(Debug, Clone, Default)]
pub(crate) struct Pibt {
    /// The robot on each cell now.
    here: Vec<u32>,
    /// The robot that claimed each cell for the next step.
    claim: Vec<u32>,
    touched: Vec<Cell>,
    /// The candidates of the robots on the stack, one stretch each.
    cands: Vec<Cell>,
    /// The robots choosing, the one asked last on top (priority inheritance as a loop).
    stack: Vec<Frame>,
    /// Which occupied cells a robot may move into.
    following: Following,
}

impl Pibt {
    /// PIBT on a map of `cells` cells.
    pub fn new(cells: usize) -> Self {
        Self {
            here: vec![NONE; cells],
            claim: vec![NONE; cells],
            ..Self::default()
        }
    }

    /// Obey `rule` in the choices from now on.
    pub fn set_following(&mut self, rule: Following) {
        self.following = rule;
    }

    /// The bytes of its per-cell arrays.
    pub fn bytes(&self) -> usize {
        (self.here.capacity() + self.claim.capacity()) * 4
    }

    /// The robots stand on `current` (collision-free) for the next choices; no cell claimed.
    pub fn place(&mut self, current: &[Cell]) {
        for (k, &c) in current.iter().enumerate() {
            self.here[c as usize] = k as u32;
        }
    }

    /// Forget the robots placed on `current` and every claim.
    pub fn clear(&mut self, current: &[Cell]) {
        for &c in current {
            self.here[c as usize] = NONE;
        }
        for &c in &self.touched {
            self.claim[c as usize] = NONE;
        }
        self.touched.clear();
    }

    /// The robot on `cell` now (`u32::MAX`: none).
    pub fn occupant(&self, cell: Cell) -> u32 {
        self.here[cell as usize]
    }

    /// Whether a robot claimed `cell` for the next step.
    pub fn is_claimed(&self, cell: Cell) -> bool {
        self.claim[cell as usize] != NONE
    }

    /// Robot `robot` claims `cell` (over any claim before).
    pub fn claim(&mut self, cell: Cell, robot: u32) {
        if self.claim[cell as usize] == NONE {
            self.touched.push(cell);
        }
        self.claim[cell as usize] = robot;
    }

    /// One joint step: every robot's next cell into `next`, PIBT run from each robot that has
    /// not chosen yet, in priority order — the longest `elapsed` first (steps since the robot
    /// last stood on its target), ties by index. The robots stay placed on `current` until
    /// [`Self::clear`]. `order` is scratch space the caller keeps between steps.
    pub fn choose_all(
        &mut self,
        cands: &mut impl Candidates,
        current: &[Cell],
        next: &mut [Cell],
        elapsed: &[u32],
        order: &mut Vec<u32>,
    ) {
        self.place(current);
        next.fill(UNDECIDED);
        order.clear();
        order.extend(0..current.len() as u32);
        order.sort_unstable_by_key(|&k| (std::cmp::Reverse(elapsed[k as usize]), k));
        for &k in order.iter() {
            if next[k as usize] == UNDECIDED {
                self.choose(cands, current, next, k);
            }
        }
    }

    /// Robot `root` chooses its next cell in its turn, and every robot it asks to move, and
    /// so on; their cells go into `next` (`UNDECIDED` for a robot that has not chosen).
    /// Whether `root` took a candidate (not staying for want of one).
    pub fn choose(
        &mut self,
        cands: &mut impl Candidates,
        current: &[Cell],
        next: &mut [Cell],
        root: u32,
    ) -> bool {
        self.push(cands, current, next, root);
        let mut answer: Option<bool> = None;
        while let Some(&top) = self.stack.last() {
            let mut f = top;
            if let Some(stayed) = f.vacating {
                // The robot asked to vacate answered: the root's stay stands either way.
                if answer.take().is_some() {
                    self.stack.pop();
                    self.cands.truncate(f.start as usize);
                    answer = Some(stayed);
                    continue;
                }
            }
            if answer.take() == Some(true) {
                // The robot it asked moved away: its choice stands.
                self.stack.pop();
                self.cands.truncate(f.start as usize);
                self.pull(&f, current, next);
                answer = Some(true);
                continue;
            }
            let outcome = self.try_candidates(cands, &mut f, current, next);
            if let Some(last) = self.stack.last_mut() {
                *last = f;
            }
            match outcome {
                Outcome::Done(ok) => {
                    self.stack.pop();
                    self.cands.truncate(f.start as usize);
                    if ok {
                        self.pull(&f, current, next);
                    }
                    answer = Some(ok);
                }
                Outcome::Ask(k) => self.push(cands, current, next, k),
            }
        }
        answer == Some(true)
    }

    /// Put `robot` on the stack with its first candidate, or all of them (then reversed where
    /// it swaps).
    fn push(&mut self, cands: &mut impl Candidates, current: &[Cell], next: &[Cell], robot: u32) {
        let start = self.cands.len() as u32;
        let first = cands.first(robot);
        let mut f = Frame {
            robot,
            start,
            len: 0,
            idx: 0,
            expanded: first.is_none(),
            wait_cell: 0,
            wait_robot: NONE,
            vacating: None,
            swap: NONE,
        };
        match first {
            Some(c) => self.cands.push(c),
            None => cands.rest(robot, None, &mut self.cands),
        }
        f.len = self.cands.len() as u32 - start;
        let listed = &self.cands[start as usize..];
        if first.is_none()
            && listed
                .first()
                .is_some_and(|&c| c != current[robot as usize])
        {
            // Only where the partner may follow it into the cell it leaves.
            let partner = cands.swap_partner(robot, listed, self, next);
            if let Some(j) = partner.filter(|&j| self.following.allows(robot, j)) {
                self.cands[start as usize..].reverse();
                f.swap = j;
            }
        }
        self.stack.push(f);
    }

    /// Robot `f` chose its cell: where it swaps and took the first of its reversed candidates,
    /// its partner (not chosen yet) takes the cell it leaves, if no robot claimed it (the
    /// following rule allows it: a swap is only begun where it does).
    fn pull(&mut self, f: &Frame, current: &[Cell], next: &mut [Cell]) {
        let (r, j) = (f.robot, f.swap);
        if j == NONE || f.idx != 1 || next[j as usize] != UNDECIDED {
            return;
        }
        let from = current[r as usize];
        if self.is_claimed(from) || next[r as usize] == current[j as usize] {
            return;
        }
        next[j as usize] = from;
        self.claim(from, j);
    }

    /// Try `f`'s candidates from the next one on.
    fn try_candidates(
        &mut self,
        cands: &mut impl Candidates,
        f: &mut Frame,
        current: &[Cell],
        next: &mut [Cell],
    ) -> Outcome {
        let r = f.robot as usize;
        loop {
            if f.idx == f.len {
                if !f.expanded {
                    let first = (f.len > 0).then(|| self.cands[f.start as usize]);
                    cands.rest(f.robot, first, &mut self.cands);
                    f.len = self.cands.len() as u32 - f.start;
                    f.expanded = true;
                    continue;
                }
                // Nothing left: it stays (only its asker can have claimed its cell).
                let c = current[r];
                next[r] = c;
                self.claim(c, f.robot);
                return self.stay(f, next, false);
            }
            let v = self.cands[(f.start + f.idx) as usize];
            f.idx += 1;
            if self.is_claimed(v) {
                continue;
            }
            let k = self.here[v as usize];
            if k != NONE && k != f.robot && next[k as usize] == current[r] {
                continue; // a swap with the robot moving into its cell
            }
            if k != NONE && k != f.robot && !self.following.allows(k, f.robot) {
                // A robot it may not follow: a root remembers its best such cell.
                if self.stack.len() == 1 && f.wait_robot == NONE && next[k as usize] == UNDECIDED {
                    f.wait_cell = v;
                    f.wait_robot = k;
                }
                continue;
            }
            self.claim(v, f.robot);
            next[r] = v;
            if k != NONE && k != f.robot && next[k as usize] == UNDECIDED {
                return Outcome::Ask(k);
            }
            if v == current[r] {
                return self.stay(f, next, true);
            }
            return Outcome::Done(true);
        }
    }

    /// Robot `f` stays (`chose`: by choice, not for want of a candidate). A root kept by the
    /// following rule from a better cell asks that cell's robot to vacate it for the next step
    /// (the cell held for it meanwhile, so no robot takes it now): under [`Following::Never`]
    /// a crowd then moves up one step behind its head, as POGEMA lets it.
    fn stay(&mut self, f: &mut Frame, next: &[Cell], chose: bool) -> Outcome {
        let (v, k) = (f.wait_cell, f.wait_robot);
        if k != NONE && next[k as usize] == UNDECIDED && !self.is_claimed(v) {
            self.claim(v, f.robot);
            f.vacating = Some(chose);
            return Outcome::Ask(k);
        }
        Outcome::Done(chose)
    }
}

/// A deterministic tie-break between cells of equal distance (a hash of a seed, robot and
/// cell), so that equal choices do not always lean the same way.
pub(crate) fn tie(seed: u32, robot: u32, cell: Cell) -> u64 {
    let mut x = (u64::from(seed) << 32 | u64::from(robot))
        ^ u64::from(cell).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    x ^= x >> 30;
    x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x ^= x >> 27;
    x = x.wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}
