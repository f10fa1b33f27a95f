//! The replay of a trace: the map and the robots' cells rebuilt step by step from the trace
//! alone, with one method per group of rules (the header, t = 0, a step's obstacle change, its
//! moves and collisions, its optional fields).

use super::{CellField, Collector, RobotList, ViolationKind, MAX_CELLS, NONE};
use crate::trace::{Trace, TraceStep, Xy, FORMAT, VERSION};

/// Check every rule on `trace`, pushing what is broken onto `out`.
pub(super) fn check(trace: &Trace, out: &mut Collector) {
    let Some(mut replay) = Replay::start(trace, out) else {
        return;
    };
    replay.initial(out);
    for (s, step) in trace.steps.iter().enumerate() {
        let t = u32::try_from(s + 1).unwrap_or(u32::MAX);
        if step.t != t {
            out.push(
                Some(t),
                None,
                ViolationKind::StepNumber {
                    expected: t,
                    found: step.t,
                },
            );
        }
        replay.change(step, t, out);
        replay.moves(step, t, out);
        replay.tasks(step, t, out);
        check_optional(step, t, &replay.bounds, &replay.new_pos, out);
        replay.advance();
    }
}

/// The map size, to turn cells into indices of the per-cell arrays.
struct Bounds {
    width: u32,
    height: u32,
}

impl Bounds {
    /// The index of `c` in row-major order, or `None` outside the map.
    fn index(&self, c: Xy) -> Option<usize> {
        if c[0] < self.width && c[1] < self.height {
            Some(c[1] as usize * self.width as usize + c[0] as usize)
        } else {
            None
        }
    }
}

/// Mark of a cell in the current step's `removed`.
const REMOVED: u8 = 1;
/// Mark of a cell in the current step's `added`.
const ADDED: u8 = 2;

/// The state the rules are checked against: obstacles, targets and the robots' cells, in
/// plain arrays of the replay's own.
struct Replay<'t> {
    trace: &'t Trace,
    bounds: Bounds,
    obstacle: Vec<bool>,
    /// Per cell: the robot whose target it is (`NONE`: nobody's).
    target_owner: Vec<usize>,
    /// Per robot: its target now (it changes with lifelong tasks).
    targets: Vec<Xy>,
    /// The robots' cells before the step's moves, and after.
    pos: Vec<Xy>,
    new_pos: Vec<Xy>,
    /// Per cell, the robots on it before the moves (`head_old`, then `next_old` per robot), and
    /// after.
    head_old: Vec<usize>,
    next_old: Vec<usize>,
    head_new: Vec<usize>,
    next_new: Vec<usize>,
    /// Per cell: its marks in the current step's changes.
    mark: Vec<u8>,
    /// The following rule of `info.following`.
    following: Follow,
}

/// Which cells of robots a robot may move into, as a trace's `info.following` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Follow {
    /// Any (`any`, or no rule named).
    Any,
    /// Only a lower index's (`index_order`).
    Lower,
    /// None (`never`).
    Never,
}

impl<'t> Replay<'t> {
    /// Check the header (format, version, a map of at least one cell, not too large) and set
    /// the replay up; `None` when the map is too large to replay.
    fn start(trace: &'t Trace, out: &mut Collector) -> Option<Self> {
        if trace.format != FORMAT {
            out.push(
                None,
                None,
                ViolationKind::WrongFormat {
                    found: trace.format.clone(),
                },
            );
        }
        if trace.version != VERSION {
            out.push(
                None,
                None,
                ViolationKind::UnsupportedVersion {
                    found: trace.version,
                },
            );
        }
        let (width, height) = (trace.width, trace.height);
        if width == 0 || height == 0 {
            out.push(None, None, ViolationKind::EmptyMap { width, height });
        }
        let cell_count = u64::from(width) * u64::from(height);
        if cell_count > MAX_CELLS {
            out.push(None, None, ViolationKind::MapTooLarge { width, height });
            return None;
        }
        let following = match trace.info.as_ref().and_then(|i| i.following.as_deref()) {
            None | Some("any") => Follow::Any,
            Some("index_order") => Follow::Lower,
            Some("never") => Follow::Never,
            Some(other) => {
                out.push(
                    None,
                    None,
                    ViolationKind::UnknownFollowing {
                        found: other.to_string(),
                    },
                );
                Follow::Any
            }
        };
        // At most MAX_CELLS, so it fits in usize.
        let cells = cell_count as usize;
        let n = trace.robots.len();
        let pos: Vec<Xy> = trace.robots.iter().map(|r| r.start).collect();
        Some(Self {
            trace,
            bounds: Bounds { width, height },
            obstacle: vec![false; cells],
            target_owner: vec![NONE; cells],
            targets: trace.robots.iter().map(|r| r.target).collect(),
            new_pos: pos.clone(),
            pos,
            head_old: vec![NONE; cells],
            next_old: vec![NONE; n],
            head_new: vec![NONE; cells],
            next_new: vec![NONE; n],
            mark: vec![0; cells],
            following,
        })
    }

    /// t = 0: obstacles inside the map and listed once; starts and targets inside the map, off
    /// the obstacles, and no two robots on one start or one target.
    fn initial(&mut self, out: &mut Collector) {
        for &c in &self.trace.obstacles {
            match self.bounds.index(c) {
                None => out.push(
                    None,
                    None,
                    ViolationKind::OutOfBounds {
                        field: CellField::Obstacle,
                        cell: c,
                    },
                ),
                Some(i) if self.obstacle[i] => {
                    out.push(None, None, ViolationKind::DuplicateObstacle { cell: c });
                }
                Some(i) => self.obstacle[i] = true,
            }
        }
        for (k, robot) in self.trace.robots.iter().enumerate() {
            match self.bounds.index(robot.start) {
                None => out.push(
                    None,
                    Some(k),
                    ViolationKind::OutOfBounds {
                        field: CellField::Start,
                        cell: robot.start,
                    },
                ),
                Some(i) if self.obstacle[i] => out.push(
                    None,
                    Some(k),
                    ViolationKind::StartOnObstacle { cell: robot.start },
                ),
                Some(_) => {}
            }
            match self.bounds.index(robot.target) {
                None => out.push(
                    None,
                    Some(k),
                    ViolationKind::OutOfBounds {
                        field: CellField::Target,
                        cell: robot.target,
                    },
                ),
                Some(i) => {
                    if self.obstacle[i] {
                        out.push(
                            None,
                            Some(k),
                            ViolationKind::TargetOnObstacle { cell: robot.target },
                        );
                    }
                    if self.target_owner[i] == NONE {
                        self.target_owner[i] = k;
                    } else {
                        out.push(
                            None,
                            Some(self.target_owner[i]),
                            ViolationKind::SharedTarget {
                                other: k,
                                cell: robot.target,
                            },
                        );
                    }
                }
            }
        }
        build_lists(
            &self.bounds,
            &self.pos,
            &mut self.head_old,
            &mut self.next_old,
        );
        report_shared(
            &self.bounds,
            &self.pos,
            &self.head_old,
            &self.next_old,
            |k, other, cell| {
                out.push(None, Some(k), ViolationKind::SharedStart { other, cell });
            },
        );
    }

    /// Step t's obstacle change, removals first, then additions: every listed cell inside the
    /// map and listed once per list; a removed cell was an obstacle, an added one was not and
    /// was not removed too, and is no robot's cell before the moves nor a robot's target; as
    /// many added as removed.
    fn change(&mut self, step: &TraceStep, t: u32, out: &mut Collector) {
        let at = Some(t);
        for (field, cells) in [
            (CellField::Removed, &step.removed),
            (CellField::Added, &step.added),
        ] {
            let bit = if field == CellField::Removed {
                REMOVED
            } else {
                ADDED
            };
            for &c in cells {
                let Some(i) = self.bounds.index(c) else {
                    out.push(at, None, ViolationKind::OutOfBounds { field, cell: c });
                    continue;
                };
                if self.mark[i] & bit != 0 {
                    out.push(at, None, ViolationKind::DuplicateChange { field, cell: c });
                    continue;
                }
                self.mark[i] |= bit;
                if bit == REMOVED {
                    if self.obstacle[i] {
                        self.obstacle[i] = false;
                    } else {
                        out.push(at, None, ViolationKind::RemovedNotObstacle { cell: c });
                    }
                } else {
                    self.add(i, c, at, out);
                }
            }
        }
        for &c in step.removed.iter().chain(&step.added) {
            if let Some(i) = self.bounds.index(c) {
                self.mark[i] = 0;
            }
        }
        // Obstacles revealed from outside (`info.revealed`) add to the map's count.
        let revealed = self.trace.info.as_ref().is_some_and(|i| i.revealed);
        if step.removed.len() != step.added.len()
            && !(revealed && step.removed.len() < step.added.len())
        {
            out.push(
                at,
                None,
                ViolationKind::ObstacleCountChanged {
                    removed: step.removed.len(),
                    added: step.added.len(),
                },
            );
        }
    }

    /// Cell `c` (index `i`) becomes an obstacle.
    fn add(&mut self, i: usize, c: Xy, at: Option<u32>, out: &mut Collector) {
        if self.mark[i] & REMOVED != 0 {
            out.push(at, None, ViolationKind::RemovedAndAdded { cell: c });
        } else if self.obstacle[i] {
            out.push(at, None, ViolationKind::AddedAlreadyObstacle { cell: c });
        }
        self.obstacle[i] = true;
        let mut j = self.head_old[i];
        while j != NONE {
            out.push(at, Some(j), ViolationKind::AddedOnRobot { cell: c });
            j = self.next_old[j];
        }
        if self.target_owner[i] != NONE {
            out.push(
                at,
                Some(self.target_owner[i]),
                ViolationKind::AddedOnTarget { cell: c },
            );
        }
    }

    /// Step t's moves: one position per robot, inside the map and off the obstacles, at most
    /// one cell from the last; no two robots on one cell, none exchanging cells.
    fn moves(&mut self, step: &TraceStep, t: u32, out: &mut Collector) {
        let at = Some(t);
        let n = self.pos.len();
        if step.positions.len() != n {
            out.push(
                at,
                None,
                ViolationKind::PositionCount {
                    expected: n,
                    found: step.positions.len(),
                },
            );
        }
        for k in 0..n {
            let from = self.pos[k];
            let p = step.positions.get(k).copied().unwrap_or(from);
            self.new_pos[k] = p;
            match self.bounds.index(p) {
                None => out.push(
                    at,
                    Some(k),
                    ViolationKind::OutOfBounds {
                        field: CellField::Position,
                        cell: p,
                    },
                ),
                Some(i) if self.obstacle[i] => {
                    out.push(at, Some(k), ViolationKind::OnObstacle { cell: p });
                }
                Some(_) => {}
            }
            if distance(from, p) > 1 {
                out.push(at, Some(k), ViolationKind::TooLongMove { from, to: p });
            }
        }
        build_lists(
            &self.bounds,
            &self.new_pos,
            &mut self.head_new,
            &mut self.next_new,
        );
        report_shared(
            &self.bounds,
            &self.new_pos,
            &self.head_new,
            &self.next_new,
            |k, other, cell| {
                out.push(at, Some(k), ViolationKind::VertexCollision { other, cell });
            },
        );
        // Swaps: robot k moves a → b; any robot j that stood on b and now stands on a.
        for k in 0..n {
            let (a, b) = (self.pos[k], self.new_pos[k]);
            if a == b || self.bounds.index(a).is_none() {
                continue;
            }
            let Some(bi) = self.bounds.index(b) else {
                continue;
            };
            let mut j = self.head_old[bi];
            while j != NONE {
                let forbidden = match self.following {
                    Follow::Any => false,
                    Follow::Lower => j > k,
                    Follow::Never => true,
                };
                if forbidden && j != k {
                    out.push(
                        at,
                        Some(k),
                        ViolationKind::ForbiddenFollowing {
                            other: j,
                            from: a,
                            to: b,
                            rule: self.trace_following().to_string(),
                        },
                    );
                }
                if j > k && self.new_pos[j] == a {
                    out.push(
                        at,
                        Some(k),
                        ViolationKind::SwapCollision {
                            other: j,
                            from: a,
                            to: b,
                        },
                    );
                }
                j = self.next_old[j];
            }
        }
    }

    /// The following rule's name, as the trace gives it.
    fn trace_following(&self) -> &'t str {
        self.trace
            .info
            .as_ref()
            .and_then(|i| i.following.as_deref())
            .unwrap_or("any")
    }

    /// Step t's finished tasks (lifelong tasks): in increasing robot order, each robot on its
    /// target after the moves; its next target inside the map, off the obstacles after the
    /// change, and no other robot's target. The new targets hold from the next step on.
    fn tasks(&mut self, step: &TraceStep, t: u32, out: &mut Collector) {
        let at = Some(t);
        let n = self.pos.len();
        let mut last: Option<usize> = None;
        for task in &step.tasks {
            let k = task.robot as usize;
            if k >= n {
                out.push(
                    at,
                    None,
                    ViolationKind::RobotIndex {
                        list: RobotList::Tasks,
                        index: task.robot,
                    },
                );
                continue;
            }
            if last.is_some_and(|j| j >= k) {
                out.push(at, Some(k), ViolationKind::TaskOrder);
            }
            last = Some(k);
            let (target, position) = (self.targets[k], self.new_pos[k]);
            if position != target {
                out.push(
                    at,
                    Some(k),
                    ViolationKind::TaskNotFinished { target, position },
                );
            }
            let cell = task.target;
            let Some(i) = self.bounds.index(cell) else {
                out.push(
                    at,
                    Some(k),
                    ViolationKind::OutOfBounds {
                        field: CellField::Task,
                        cell,
                    },
                );
                continue;
            };
            if self.obstacle[i] {
                out.push(at, Some(k), ViolationKind::TargetOnObstacle { cell });
            }
            let owner = self.target_owner[i];
            if owner != NONE && owner != k {
                out.push(
                    at,
                    Some(k.min(owner)),
                    ViolationKind::SharedTarget {
                        other: k.max(owner),
                        cell,
                    },
                );
                continue;
            }
            if let Some(old) = self.bounds.index(target) {
                if self.target_owner[old] == k {
                    self.target_owner[old] = NONE;
                }
            }
            self.target_owner[i] = k;
            self.targets[k] = cell;
        }
    }

    /// The step is over: its cells after the moves are the next step's cells before.
    fn advance(&mut self) {
        clear_lists(&self.bounds, &self.pos, &mut self.head_old);
        std::mem::swap(&mut self.head_old, &mut self.head_new);
        std::mem::swap(&mut self.next_old, &mut self.next_new);
        std::mem::swap(&mut self.pos, &mut self.new_pos);
    }
}

/// The Manhattan distance between two cells.
fn distance(a: Xy, b: Xy) -> u64 {
    u64::from(a[0].abs_diff(b[0])) + u64::from(a[1].abs_diff(b[1]))
}

/// Fills `head` (per cell) and `next` (per robot) with, for each cell, the list of the robots
/// standing on it in increasing index order. `head` must be all `NONE` on entry.
fn build_lists(bounds: &Bounds, cells: &[Xy], head: &mut [usize], next: &mut [usize]) {
    for k in (0..cells.len()).rev() {
        next[k] = NONE;
        if let Some(i) = bounds.index(cells[k]) {
            next[k] = head[i];
            head[i] = k;
        }
    }
}

/// Sets `head` back to all `NONE` after [`build_lists`] with the same `cells`.
fn clear_lists(bounds: &Bounds, cells: &[Xy], head: &mut [usize]) {
    for &c in cells {
        if let Some(i) = bounds.index(c) {
            head[i] = NONE;
        }
    }
}

/// Calls `report(first, other, cell)` for every cell with two or more robots: `first` the
/// lowest robot on it, `other` each of the others.
fn report_shared(
    bounds: &Bounds,
    cells: &[Xy],
    head: &[usize],
    next: &[usize],
    mut report: impl FnMut(usize, usize, Xy),
) {
    for (k, &c) in cells.iter().enumerate() {
        if let Some(i) = bounds.index(c) {
            if head[i] == k {
                let mut j = next[k];
                while j != NONE {
                    report(k, j, c);
                    j = next[j];
                }
            }
        }
    }
}

/// Checks the optional fields of step t; `positions` are the robots' cells after its moves.
fn check_optional(
    step: &TraceStep,
    t: u32,
    bounds: &Bounds,
    positions: &[Xy],
    out: &mut Collector,
) {
    let at = Some(t);
    let n = positions.len();
    if let Some(range) = &step.range {
        if range.len() != n {
            out.push(
                at,
                None,
                ViolationKind::RangeCount {
                    expected: n,
                    found: range.len(),
                },
            );
        }
    }
    for (list, len) in [
        ("groups", step.groups.as_ref().map(Vec::len)),
        ("views", step.views.as_ref().map(Vec::len)),
    ] {
        if let Some(found) = len.filter(|&l| l != n) {
            out.push(
                at,
                None,
                ViolationKind::ViewCount {
                    list,
                    expected: n,
                    found,
                },
            );
        }
    }
    for (k, view) in step.views.iter().flatten().enumerate().take(n) {
        for &[y, x0, x1] in view {
            for cell in [[x0, y], [x1, y]] {
                if bounds.index(cell).is_none() || x0 > x1 {
                    out.push(
                        at,
                        Some(k),
                        ViolationKind::OutOfBounds {
                            field: CellField::View,
                            cell,
                        },
                    );
                    break;
                }
            }
        }
    }
    if let Some(plans) = &step.plans {
        if plans.len() != n {
            out.push(
                at,
                None,
                ViolationKind::PlanCount {
                    expected: n,
                    found: plans.len(),
                },
            );
        }
        for (k, path) in plans.iter().enumerate().take(n) {
            match path.first() {
                None => out.push(at, Some(k), ViolationKind::EmptyPlan),
                Some(&first) if first != positions[k] => out.push(
                    at,
                    Some(k),
                    ViolationKind::PlanStart {
                        position: positions[k],
                        first,
                    },
                ),
                Some(_) => {}
            }
            for &c in path {
                if bounds.index(c).is_none() {
                    out.push(
                        at,
                        Some(k),
                        ViolationKind::OutOfBounds {
                            field: CellField::Plan,
                            cell: c,
                        },
                    );
                }
            }
            for (i, w) in path.windows(2).enumerate() {
                if distance(w[0], w[1]) > 1 {
                    out.push(
                        at,
                        Some(k),
                        ViolationKind::PlanJump {
                            index: i + 1,
                            from: w[0],
                            to: w[1],
                        },
                    );
                }
            }
        }
    }
    let mut index_check = |list: RobotList, index: u32| {
        if usize::try_from(index).map_or(true, |i| i >= n) {
            out.push(at, None, ViolationKind::RobotIndex { list, index });
        }
    };
    let lists = [
        (RobotList::SafetyWaits, &step.safety_waits),
        (RobotList::Diversions, &step.diversions),
        (RobotList::Replans, &step.replans),
        (RobotList::Surprises, &step.surprises),
    ];
    for (list, robots) in lists {
        for &r in robots {
            index_check(list, r);
        }
    }
    for &r in step.groups.iter().flatten() {
        index_check(RobotList::Groups, r);
    }
    for c in &step.collisions {
        for &r in &c.robots {
            index_check(RobotList::Collisions, r);
        }
    }
    for c in &step.collisions {
        if c.robots[0] == c.robots[1] {
            out.push(
                at,
                None,
                ViolationKind::CollisionSameRobot { index: c.robots[0] },
            );
        }
        if bounds.index(c.cell).is_none() {
            out.push(
                at,
                None,
                ViolationKind::OutOfBounds {
                    field: CellField::Collision,
                    cell: c.cell,
                },
            );
        }
    }
}
