//! Validation of a trace: the proof that an executed run is collision-free.
//!
//! [`validate`] replays a [`Trace`] from its own contents alone and reports every rule it
//! breaks (up to [`MAX_VIOLATIONS`], then a count of the rest):
//!
//! - the header: the `format` string, the version, a map with at least one cell;
//! - t = 0: every obstacle, start and target inside the map, no obstacle listed twice, no start
//!   or target on an obstacle, no two robots with the same start or the same target;
//! - each step t = 1, 2, …: the step number; its obstacle changes (every removed cell was an
//!   obstacle, every added cell was not, no cell listed twice or both removed and added, as many
//!   obstacles added as removed, no obstacle added where a robot stood before the step's moves
//!   or on a robot's target); one position per robot, inside the map and off the obstacles
//!   after the change; moves of at most one cell (N, E, S, W or wait); no vertex collision
//!   (two robots on one cell) and no swap collision (two robots exchanging cells);
//! - the optional fields when present: one range per robot, one planned path per robot that
//!   starts at the robot's position, stays in the map and moves at most one cell at a time,
//!   robot indices in `safety_waits`, `replans`, `surprises`, `groups` and `collisions` below
//!   the robot count (the two robots of a collision distinct), one group and one view per
//!   robot, and view spans `[y, x_first, x_last]` inside the map with `x_first ≤ x_last`.
//!
//! The validator shares no code and no bookkeeping with the planner or the simulator: it uses
//! only the [`crate::trace`] types and rebuilds the map and the robots' cells with its own
//! plain arrays (a `Vec<bool>` of obstacles, per-cell lists of the robots standing there). Each
//! step costs time linear in the number of robots and listed cells, so large runs validate
//! quickly.

use std::fmt;

use crate::trace::{Trace, Xy, FORMAT, VERSION};

/// At most this many violations are kept in a [`Report`]; the rest are only counted
/// ([`Report::omitted`]).
pub const MAX_VIOLATIONS: usize = 1000;

/// The largest map (width × height, in cells) the validator accepts. Larger maps are reported
/// as [`ViolationKind::MapTooLarge`] and not checked further, so that a corrupt size cannot make
/// the validator allocate gigabytes.
pub const MAX_CELLS: u64 = 1 << 24;

/// No robot (an empty slot of the per-cell and per-robot lists).
const NONE: usize = usize::MAX;

/// The result of [`validate`]: every violation found, in trace order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Report {
    /// The violations found, at most [`MAX_VIOLATIONS`], in the order of the trace.
    pub violations: Vec<Violation>,
    /// How many further violations were found but not kept.
    pub omitted: usize,
    /// The number of steps of the trace.
    pub steps: usize,
    /// The number of robots of the trace.
    pub robots: usize,
}

impl Report {
    /// Whether the trace broke no rule at all.
    pub fn is_valid(&self) -> bool {
        self.violations.is_empty() && self.omitted == 0
    }
}

impl fmt::Display for Report {
    /// `valid: …` for a valid trace, else one violation per line and, if some were left off,
    /// a last line `and N more violations`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_valid() {
            return write!(
                f,
                "valid: {} robots, {} steps, no violations",
                self.robots, self.steps
            );
        }
        for (i, v) in self.violations.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{v}")?;
        }
        if self.omitted > 0 {
            if !self.violations.is_empty() {
                writeln!(f)?;
            }
            write!(f, "and {} more violations", self.omitted)?;
        }
        Ok(())
    }
}

/// One broken rule: where (step and robot, when they apply) and what.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Violation {
    /// The step t (its place in `steps`, counted from 1, whatever its `t` field says), or
    /// `None` for the header and t = 0.
    pub step: Option<u32>,
    /// The robot concerned (the lower index for a rule that names two robots), if any.
    pub robot: Option<usize>,
    /// What is wrong.
    pub kind: ViolationKind,
}

impl fmt::Display for Violation {
    /// `step 12, robot 3: moves from (4, 5) to (6, 5), more than one cell`; `step 12: …`,
    /// `robot 3: …` or `trace: …` when the step or robot does not apply.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.step, self.robot) {
            (Some(t), Some(k)) => write!(f, "step {t}, robot {k}: ")?,
            (Some(t), None) => write!(f, "step {t}: ")?,
            (None, Some(k)) => write!(f, "robot {k}: ")?,
            (None, None) => write!(f, "trace: ")?,
        }
        write!(f, "{}", self.kind)
    }
}

impl std::error::Error for Violation {}

/// Which field of the trace holds a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CellField {
    /// `obstacles` (t = 0).
    Obstacle,
    /// A robot's `start`.
    Start,
    /// A robot's `target`.
    Target,
    /// A step's `removed`.
    Removed,
    /// A step's `added`.
    Added,
    /// A step's `positions`.
    Position,
    /// A step's `plans`.
    Plan,
    /// The `cell` of one of a step's `collisions`.
    Collision,
    /// A span of a step's `views` (the span's first and last cell).
    View,
}

impl fmt::Display for CellField {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Obstacle => "obstacle",
            Self::Start => "start",
            Self::Target => "target",
            Self::Removed => "removed",
            Self::Added => "added",
            Self::Position => "position",
            Self::Plan => "plan",
            Self::Collision => "collision",
            Self::View => "view",
        })
    }
}

/// Which per-step list names a robot by index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RobotList {
    /// `safety_waits`.
    SafetyWaits,
    /// `replans`.
    Replans,
    /// `collisions` (its `robots` pair).
    Collisions,
    /// `surprises`.
    Surprises,
    /// `groups` (a group id).
    Groups,
}

impl fmt::Display for RobotList {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::SafetyWaits => "safety_waits",
            Self::Replans => "replans",
            Self::Collisions => "collisions",
            Self::Surprises => "surprises",
            Self::Groups => "groups",
        })
    }
}

/// What rule a [`Violation`] breaks. Each variant says when it occurs and which step and
/// robot its violation names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ViolationKind {
    /// The `format` field is not [`FORMAT`] (`rhoplan-trace`). No step, no robot.
    WrongFormat {
        /// The value found.
        found: String,
    },
    /// The `version` field is not [`VERSION`] (1). No step, no robot.
    UnsupportedVersion {
        /// The value found.
        found: u32,
    },
    /// The width or the height is 0, so every cell is out of bounds. No step, no robot.
    EmptyMap {
        /// The map width.
        width: u32,
        /// The map height.
        height: u32,
    },
    /// The map has more than [`MAX_CELLS`] cells; nothing after the header is checked.
    /// No step, no robot.
    MapTooLarge {
        /// The map width.
        width: u32,
        /// The map height.
        height: u32,
    },
    /// A cell lies outside the map. The step is the step of a removed, added, position, plan
    /// or collision cell; the robot is that of a start, target, position or plan.
    OutOfBounds {
        /// The field that holds the cell.
        field: CellField,
        /// The cell.
        cell: Xy,
    },
    /// An obstacle is listed twice in `obstacles` (t = 0). No step, no robot.
    DuplicateObstacle {
        /// The cell.
        cell: Xy,
    },
    /// The robot's start is an obstacle at t = 0. No step.
    StartOnObstacle {
        /// The start cell.
        cell: Xy,
    },
    /// The robot's target is an obstacle at t = 0. No step.
    TargetOnObstacle {
        /// The target cell.
        cell: Xy,
    },
    /// The robot (the lower index) and `other` have the same start. No step.
    SharedStart {
        /// The robot with the higher index.
        other: usize,
        /// The shared start.
        cell: Xy,
    },
    /// The robot (the lower index) and `other` have the same target. No step.
    SharedTarget {
        /// The robot with the higher index.
        other: usize,
        /// The shared target.
        cell: Xy,
    },
    /// The step's `t` is not its place in `steps` (steps must be numbered 1, 2, 3, … in
    /// order). No robot.
    StepNumber {
        /// The number expected (the step's place, from 1).
        expected: u32,
        /// The `t` found.
        found: u32,
    },
    /// A `removed` cell was not an obstacle before the step. No robot.
    RemovedNotObstacle {
        /// The cell.
        cell: Xy,
    },
    /// An `added` cell was already an obstacle before the step (and not removed by it).
    /// No robot.
    AddedAlreadyObstacle {
        /// The cell.
        cell: Xy,
    },
    /// A cell is in both `removed` and `added` of one step. No robot.
    RemovedAndAdded {
        /// The cell.
        cell: Xy,
    },
    /// A cell is listed twice in the step's `removed` or twice in its `added`. No robot.
    DuplicateChange {
        /// [`CellField::Removed`] or [`CellField::Added`].
        field: CellField,
        /// The cell.
        cell: Xy,
    },
    /// An obstacle is added on the cell where the robot stood before the step's moves (its
    /// previous position).
    AddedOnRobot {
        /// The cell.
        cell: Xy,
    },
    /// An obstacle is added on the robot's target.
    AddedOnTarget {
        /// The target cell.
        cell: Xy,
    },
    /// The step adds a different number of obstacles than it removes, so the obstacle count
    /// changes. No robot.
    ObstacleCountChanged {
        /// The number of `removed` cells.
        removed: usize,
        /// The number of `added` cells.
        added: usize,
    },
    /// The step's `positions` do not have one entry per robot. Robots without a position are
    /// taken to wait; extra positions are ignored. No robot.
    PositionCount {
        /// The robot count.
        expected: usize,
        /// The number of positions.
        found: usize,
    },
    /// The robot stands on an obstacle after the step's obstacle change and moves.
    OnObstacle {
        /// The cell.
        cell: Xy,
    },
    /// The robot moves more than one cell (Manhattan distance > 1) in one step.
    TooLongMove {
        /// Its cell before the step.
        from: Xy,
        /// Its cell after the step.
        to: Xy,
    },
    /// The robot (the lower index) and `other` stand on the same cell after the step's moves.
    /// With three or more robots on a cell, the lowest is paired with each of the others.
    VertexCollision {
        /// The robot with the higher index.
        other: usize,
        /// The shared cell.
        cell: Xy,
    },
    /// The robot (the lower index) moves from `from` to `to` while `other` moves from `to`
    /// to `from`: they swap cells.
    SwapCollision {
        /// The robot with the higher index.
        other: usize,
        /// The robot's cell before the step (`other`'s after).
        from: Xy,
        /// The robot's cell after the step (`other`'s before).
        to: Xy,
    },
    /// The step's `range` does not have one entry per robot. No robot.
    RangeCount {
        /// The robot count.
        expected: usize,
        /// The number of entries.
        found: usize,
    },
    /// The step's `groups` or `views` do not have one entry per robot. No robot.
    ViewCount {
        /// `groups` or `views`.
        list: &'static str,
        /// The robot count.
        expected: usize,
        /// The number of entries.
        found: usize,
    },
    /// The step's `plans` do not have one path per robot. No robot.
    PlanCount {
        /// The robot count.
        expected: usize,
        /// The number of paths.
        found: usize,
    },
    /// The robot's planned path is empty (it must start at the robot's position).
    EmptyPlan,
    /// The robot's planned path does not start at its position after the step.
    PlanStart {
        /// The robot's position after the step.
        position: Xy,
        /// The path's first cell.
        first: Xy,
    },
    /// Two consecutive cells of the robot's planned path are more than one cell apart.
    PlanJump {
        /// The index in the path of the second cell.
        index: usize,
        /// The cell before the jump.
        from: Xy,
        /// The cell after the jump.
        to: Xy,
    },
    /// A robot index in `safety_waits`, `replans` or a collision is not below the robot
    /// count. No robot.
    RobotIndex {
        /// The list that holds the index.
        list: RobotList,
        /// The index.
        index: u32,
    },
    /// A collision names the same robot twice. No robot.
    CollisionSameRobot {
        /// The robot named twice.
        index: u32,
    },
}

/// A cell written as `(x, y)`.
struct Cell(Xy);

impl fmt::Display for Cell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({}, {})", self.0[0], self.0[1])
    }
}

impl fmt::Display for ViolationKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::WrongFormat { found } => {
                write!(f, "format is {found:?}, expected {FORMAT:?}")
            }
            Self::UnsupportedVersion { found } => {
                write!(f, "version {found} is not supported (expected {VERSION})")
            }
            Self::EmptyMap { width, height } => {
                write!(f, "map size {width}x{height} has no cells")
            }
            Self::MapTooLarge { width, height } => write!(
                f,
                "map size {width}x{height} exceeds the validator's limit of {MAX_CELLS} cells"
            ),
            Self::OutOfBounds { field, cell } => {
                write!(f, "{field} cell {} is outside the map", Cell(*cell))
            }
            Self::DuplicateObstacle { cell } => {
                write!(f, "obstacle {} is listed twice", Cell(*cell))
            }
            Self::StartOnObstacle { cell } => {
                write!(f, "starts on obstacle {}", Cell(*cell))
            }
            Self::TargetOnObstacle { cell } => {
                write!(f, "target {} is an obstacle at t = 0", Cell(*cell))
            }
            Self::SharedStart { other, cell } => {
                write!(f, "has the same start {} as robot {other}", Cell(*cell))
            }
            Self::SharedTarget { other, cell } => {
                write!(f, "has the same target {} as robot {other}", Cell(*cell))
            }
            Self::StepNumber { expected, found } => {
                write!(f, "step number is {found}, expected {expected}")
            }
            Self::RemovedNotObstacle { cell } => {
                write!(f, "removed cell {} was not an obstacle", Cell(*cell))
            }
            Self::AddedAlreadyObstacle { cell } => {
                write!(f, "added cell {} was already an obstacle", Cell(*cell))
            }
            Self::RemovedAndAdded { cell } => {
                write!(f, "cell {} is both removed and added", Cell(*cell))
            }
            Self::DuplicateChange { field, cell } => {
                write!(f, "{field} cell {} is listed twice", Cell(*cell))
            }
            Self::AddedOnRobot { cell } => write!(
                f,
                "obstacle added on {}, where the robot stood before the moves",
                Cell(*cell)
            ),
            Self::AddedOnTarget { cell } => {
                write!(f, "obstacle added on its target {}", Cell(*cell))
            }
            Self::ObstacleCountChanged { removed, added } => write!(
                f,
                "removes {removed} obstacles but adds {added}: the obstacle count changes"
            ),
            Self::PositionCount { expected, found } => {
                write!(f, "has {found} positions for {expected} robots")
            }
            Self::OnObstacle { cell } => {
                write!(f, "stands on obstacle {} after the moves", Cell(*cell))
            }
            Self::TooLongMove { from, to } => write!(
                f,
                "moves from {} to {}, more than one cell",
                Cell(*from),
                Cell(*to)
            ),
            Self::VertexCollision { other, cell } => {
                write!(f, "vertex collision with robot {other} on {}", Cell(*cell))
            }
            Self::SwapCollision { other, from, to } => write!(
                f,
                "swap collision with robot {other}: moves from {} to {} while robot {other} \
                 moves back",
                Cell(*from),
                Cell(*to)
            ),
            Self::RangeCount { expected, found } => {
                write!(f, "range has {found} entries for {expected} robots")
            }
            Self::ViewCount {
                list,
                expected,
                found,
            } => {
                write!(f, "{list} has {found} entries for {expected} robots")
            }
            Self::PlanCount { expected, found } => {
                write!(f, "plans has {found} paths for {expected} robots")
            }
            Self::EmptyPlan => write!(f, "planned path is empty"),
            Self::PlanStart { position, first } => write!(
                f,
                "planned path starts at {}, not at the robot's position {}",
                Cell(*first),
                Cell(*position)
            ),
            Self::PlanJump { index, from, to } => write!(
                f,
                "planned path jumps from {} to {} at index {index}",
                Cell(*from),
                Cell(*to)
            ),
            Self::RobotIndex { list, index } => {
                write!(f, "{list} names robot {index}, beyond the robot count")
            }
            Self::CollisionSameRobot { index } => {
                write!(f, "a collision names robot {index} twice")
            }
        }
    }
}

/// Checks `trace` against every rule of the module documentation and returns all violations
/// found (at most [`MAX_VIOLATIONS`] kept, the rest counted).
pub fn validate(trace: &Trace) -> Report {
    let mut out = Collector::default();
    check(trace, &mut out);
    Report {
        violations: out.violations,
        omitted: out.omitted,
        steps: trace.steps.len(),
        robots: trace.robots.len(),
    }
}

/// Gathers violations up to the cap.
#[derive(Default)]
struct Collector {
    violations: Vec<Violation>,
    omitted: usize,
}

impl Collector {
    fn push(&mut self, step: Option<u32>, robot: Option<usize>, kind: ViolationKind) {
        if self.violations.len() < MAX_VIOLATIONS {
            self.violations.push(Violation { step, robot, kind });
        } else {
            self.omitted += 1;
        }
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

/// Mark of a cell in the current step's `removed`.
const REMOVED: u8 = 1;
/// Mark of a cell in the current step's `added`.
const ADDED: u8 = 2;

fn check(trace: &Trace, out: &mut Collector) {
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
        return;
    }
    // At most MAX_CELLS, so it fits in usize.
    let cell_count = cell_count as usize;
    let bounds = Bounds { width, height };
    let n = trace.robots.len();

    // t = 0: obstacles.
    let mut obstacle = vec![false; cell_count];
    for &c in &trace.obstacles {
        match bounds.index(c) {
            None => out.push(
                None,
                None,
                ViolationKind::OutOfBounds {
                    field: CellField::Obstacle,
                    cell: c,
                },
            ),
            Some(i) if obstacle[i] => {
                out.push(None, None, ViolationKind::DuplicateObstacle { cell: c });
            }
            Some(i) => obstacle[i] = true,
        }
    }

    // t = 0: starts and targets.
    let mut target_owner = vec![NONE; cell_count];
    for (k, robot) in trace.robots.iter().enumerate() {
        match bounds.index(robot.start) {
            None => out.push(
                None,
                Some(k),
                ViolationKind::OutOfBounds {
                    field: CellField::Start,
                    cell: robot.start,
                },
            ),
            Some(i) if obstacle[i] => out.push(
                None,
                Some(k),
                ViolationKind::StartOnObstacle { cell: robot.start },
            ),
            Some(_) => {}
        }
        match bounds.index(robot.target) {
            None => out.push(
                None,
                Some(k),
                ViolationKind::OutOfBounds {
                    field: CellField::Target,
                    cell: robot.target,
                },
            ),
            Some(i) => {
                if obstacle[i] {
                    out.push(
                        None,
                        Some(k),
                        ViolationKind::TargetOnObstacle { cell: robot.target },
                    );
                }
                if target_owner[i] == NONE {
                    target_owner[i] = k;
                } else {
                    out.push(
                        None,
                        Some(target_owner[i]),
                        ViolationKind::SharedTarget {
                            other: k,
                            cell: robot.target,
                        },
                    );
                }
            }
        }
    }

    let mut pos: Vec<Xy> = trace.robots.iter().map(|r| r.start).collect();
    let mut new_pos = pos.clone();
    let mut head_old = vec![NONE; cell_count];
    let mut next_old = vec![NONE; n];
    let mut head_new = vec![NONE; cell_count];
    let mut next_new = vec![NONE; n];
    build_lists(&bounds, &pos, &mut head_old, &mut next_old);
    report_shared(&bounds, &pos, &head_old, &next_old, |k, other, cell| {
        out.push(None, Some(k), ViolationKind::SharedStart { other, cell });
    });

    let mut mark = vec![0u8; cell_count];
    for (s, step) in trace.steps.iter().enumerate() {
        let t = u32::try_from(s + 1).unwrap_or(u32::MAX);
        let at = Some(t);
        if step.t != t {
            out.push(
                at,
                None,
                ViolationKind::StepNumber {
                    expected: t,
                    found: step.t,
                },
            );
        }

        // The obstacle change: removals first, then additions.
        for &c in &step.removed {
            let Some(i) = bounds.index(c) else {
                out.push(
                    at,
                    None,
                    ViolationKind::OutOfBounds {
                        field: CellField::Removed,
                        cell: c,
                    },
                );
                continue;
            };
            if mark[i] & REMOVED != 0 {
                out.push(
                    at,
                    None,
                    ViolationKind::DuplicateChange {
                        field: CellField::Removed,
                        cell: c,
                    },
                );
                continue;
            }
            mark[i] |= REMOVED;
            if obstacle[i] {
                obstacle[i] = false;
            } else {
                out.push(at, None, ViolationKind::RemovedNotObstacle { cell: c });
            }
        }
        for &c in &step.added {
            let Some(i) = bounds.index(c) else {
                out.push(
                    at,
                    None,
                    ViolationKind::OutOfBounds {
                        field: CellField::Added,
                        cell: c,
                    },
                );
                continue;
            };
            if mark[i] & ADDED != 0 {
                out.push(
                    at,
                    None,
                    ViolationKind::DuplicateChange {
                        field: CellField::Added,
                        cell: c,
                    },
                );
                continue;
            }
            mark[i] |= ADDED;
            if mark[i] & REMOVED != 0 {
                out.push(at, None, ViolationKind::RemovedAndAdded { cell: c });
            } else if obstacle[i] {
                out.push(at, None, ViolationKind::AddedAlreadyObstacle { cell: c });
            }
            obstacle[i] = true;
            let mut j = head_old[i];
            while j != NONE {
                out.push(at, Some(j), ViolationKind::AddedOnRobot { cell: c });
                j = next_old[j];
            }
            if target_owner[i] != NONE {
                out.push(
                    at,
                    Some(target_owner[i]),
                    ViolationKind::AddedOnTarget { cell: c },
                );
            }
        }
        for &c in step.removed.iter().chain(&step.added) {
            if let Some(i) = bounds.index(c) {
                mark[i] = 0;
            }
        }
        if step.removed.len() != step.added.len() {
            out.push(
                at,
                None,
                ViolationKind::ObstacleCountChanged {
                    removed: step.removed.len(),
                    added: step.added.len(),
                },
            );
        }

        // The moves.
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
            let p = step.positions.get(k).copied().unwrap_or(pos[k]);
            new_pos[k] = p;
            match bounds.index(p) {
                None => out.push(
                    at,
                    Some(k),
                    ViolationKind::OutOfBounds {
                        field: CellField::Position,
                        cell: p,
                    },
                ),
                Some(i) if obstacle[i] => {
                    out.push(at, Some(k), ViolationKind::OnObstacle { cell: p });
                }
                Some(_) => {}
            }
            if distance(pos[k], p) > 1 {
                out.push(
                    at,
                    Some(k),
                    ViolationKind::TooLongMove {
                        from: pos[k],
                        to: p,
                    },
                );
            }
        }
        build_lists(&bounds, &new_pos, &mut head_new, &mut next_new);
        report_shared(&bounds, &new_pos, &head_new, &next_new, |k, other, cell| {
            out.push(at, Some(k), ViolationKind::VertexCollision { other, cell });
        });
        // Swaps: robot k moves a → b; any robot j that stood on b and now stands on a.
        for k in 0..n {
            let (a, b) = (pos[k], new_pos[k]);
            if a == b || bounds.index(a).is_none() {
                continue;
            }
            let Some(bi) = bounds.index(b) else { continue };
            let mut j = head_old[bi];
            while j != NONE {
                if j > k && new_pos[j] == a {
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
                j = next_old[j];
            }
        }

        check_optional(trace, s, &bounds, &new_pos, out);

        clear_lists(&bounds, &pos, &mut head_old);
        std::mem::swap(&mut head_old, &mut head_new);
        std::mem::swap(&mut next_old, &mut next_new);
        std::mem::swap(&mut pos, &mut new_pos);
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

/// Checks the optional fields of step `s` (its place in `steps`); `positions` are the robots'
/// cells after its moves.
fn check_optional(trace: &Trace, s: usize, bounds: &Bounds, positions: &[Xy], out: &mut Collector) {
    let step = &trace.steps[s];
    let at = Some(u32::try_from(s + 1).unwrap_or(u32::MAX));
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
    for &r in &step.safety_waits {
        index_check(RobotList::SafetyWaits, r);
    }
    for &r in &step.replans {
        index_check(RobotList::Replans, r);
    }
    for &r in &step.surprises {
        index_check(RobotList::Surprises, r);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::{TraceCollision, TraceRobot, TraceStep};

    /// A valid trace on a 5x4 map:
    ///
    /// ```text
    ///    x 0 1 2 3 4
    /// y 0  . . . . .
    ///   1  . # . . .
    ///   2  . . . # .
    ///   3  . . . . .
    /// ```
    ///
    /// Robots (start → target): 0 (0,0)→(2,0), 1 (4,3)→(4,1), 2 (0,3)→(0,1), 3 (4,0)→(3,0).
    /// Step 1 removes (1,1) and adds (2,2); step 2 changes nothing and carries every optional
    /// field; step 3 removes (3,2) and adds (1,1), all robots waiting on their targets.
    fn valid() -> Trace {
        let mut trace = Trace::new(5, 4);
        trace.obstacles = vec![[1, 1], [3, 2]];
        trace.robots = [
            ([0, 0], [2, 0]),
            ([4, 3], [4, 1]),
            ([0, 3], [0, 1]),
            ([4, 0], [3, 0]),
        ]
        .into_iter()
        .map(|(start, target)| TraceRobot { start, target })
        .collect();
        let mut step2 = TraceStep::new(2, vec![], vec![], vec![[2, 0], [4, 1], [0, 1], [3, 0]]);
        step2.omega_hat = Some(0.5);
        step2.range = Some(vec![Some(2), None, Some(3), Some(1)]);
        step2.cs = Some(1);
        step2.cf = Some(2);
        step2.collisions = vec![TraceCollision {
            robots: [0, 3],
            kind: "vertex".to_string(),
            cell: [3, 0],
            time: 3,
            resolved: true,
        }];
        step2.safety_waits = vec![1];
        step2.replans = vec![3];
        step2.plans = Some(vec![
            vec![[2, 0]],
            vec![[4, 1], [4, 0], [4, 1]],
            vec![[0, 1], [0, 1]],
            vec![[3, 0], [3, 1]],
        ]);
        trace.steps = vec![
            TraceStep::new(
                1,
                vec![[1, 1]],
                vec![[2, 2]],
                vec![[1, 0], [4, 2], [0, 2], [4, 0]],
            ),
            step2,
            TraceStep::new(
                3,
                vec![[3, 2]],
                vec![[1, 1]],
                vec![[2, 0], [4, 1], [0, 1], [3, 0]],
            ),
        ];
        trace
    }

    fn v(step: Option<u32>, robot: Option<usize>, kind: ViolationKind) -> Violation {
        Violation { step, robot, kind }
    }

    /// Asserts that `trace` has exactly the one violation `expected`.
    fn assert_only(trace: &Trace, expected: Violation) {
        let report = validate(trace);
        assert_eq!(report.violations, vec![expected], "report:\n{report}");
        assert_eq!(report.omitted, 0);
        assert!(!report.is_valid());
    }

    fn oob(field: CellField, cell: Xy) -> ViolationKind {
        ViolationKind::OutOfBounds { field, cell }
    }

    #[test]
    fn valid_trace_passes() {
        let trace = valid();
        let report = validate(&trace);
        assert!(report.is_valid(), "{report}");
        assert_eq!((report.steps, report.robots), (3, 4));
        assert_eq!(
            report.to_string(),
            "valid: 4 robots, 3 steps, no violations"
        );
    }

    #[test]
    fn valid_trace_survives_json() {
        let trace = valid();
        let json = serde_json::to_string(&trace).unwrap();
        let back: Trace = serde_json::from_str(&json).unwrap();
        assert!(validate(&back).is_valid());
    }

    #[test]
    fn wrong_format() {
        let mut t = valid();
        t.format = "other".to_string();
        assert_only(
            &t,
            v(
                None,
                None,
                ViolationKind::WrongFormat {
                    found: "other".to_string(),
                },
            ),
        );
    }

    #[test]
    fn unsupported_version() {
        let mut t = valid();
        t.version = 2;
        assert_only(
            &t,
            v(None, None, ViolationKind::UnsupportedVersion { found: 2 }),
        );
    }

    #[test]
    fn empty_map() {
        let mut t = valid();
        t.width = 0;
        let report = validate(&t);
        assert_eq!(
            report.violations[0],
            v(
                None,
                None,
                ViolationKind::EmptyMap {
                    width: 0,
                    height: 4
                }
            )
        );
        // Every cell is then out of bounds.
        assert!(report.violations[1..].iter().all(|x| matches!(
            x.kind,
            ViolationKind::OutOfBounds { .. } | ViolationKind::ObstacleCountChanged { .. }
        )));
        assert!(report.violations.len() > 10);
    }

    #[test]
    fn map_too_large() {
        let mut t = valid();
        t.width = 1 << 16;
        t.height = 1 << 16;
        assert_only(
            &t,
            v(
                None,
                None,
                ViolationKind::MapTooLarge {
                    width: 1 << 16,
                    height: 1 << 16,
                },
            ),
        );
    }

    #[test]
    fn obstacle_out_of_bounds() {
        let mut t = valid();
        t.obstacles.push([5, 0]);
        assert_only(&t, v(None, None, oob(CellField::Obstacle, [5, 0])));
    }

    #[test]
    fn start_out_of_bounds() {
        let mut t = valid();
        t.robots[1].start = [5, 2];
        assert_only(&t, v(None, Some(1), oob(CellField::Start, [5, 2])));
    }

    #[test]
    fn target_out_of_bounds() {
        let mut t = valid();
        t.robots[1].target = [4, 4];
        assert_only(&t, v(None, Some(1), oob(CellField::Target, [4, 4])));
    }

    #[test]
    fn removed_out_of_bounds() {
        let mut t = valid();
        t.steps[2].removed = vec![[9, 9]];
        assert_only(&t, v(Some(3), None, oob(CellField::Removed, [9, 9])));
    }

    #[test]
    fn added_out_of_bounds() {
        let mut t = valid();
        t.steps[2].added = vec![[0, 9]];
        assert_only(&t, v(Some(3), None, oob(CellField::Added, [0, 9])));
    }

    #[test]
    fn position_out_of_bounds() {
        let mut t = valid();
        t.steps[2].positions[1] = [5, 1];
        assert_only(&t, v(Some(3), Some(1), oob(CellField::Position, [5, 1])));
    }

    #[test]
    fn plan_out_of_bounds() {
        let mut t = valid();
        t.steps[1].plans.as_mut().unwrap()[1] = vec![[4, 1], [5, 1]];
        assert_only(&t, v(Some(2), Some(1), oob(CellField::Plan, [5, 1])));
    }

    #[test]
    fn collision_cell_out_of_bounds() {
        let mut t = valid();
        t.steps[1].collisions[0].cell = [3, 4];
        assert_only(&t, v(Some(2), None, oob(CellField::Collision, [3, 4])));
    }

    #[test]
    fn duplicate_obstacle() {
        let mut t = valid();
        t.obstacles.push([1, 1]);
        assert_only(
            &t,
            v(
                None,
                None,
                ViolationKind::DuplicateObstacle { cell: [1, 1] },
            ),
        );
    }

    #[test]
    fn start_on_obstacle() {
        let mut t = valid();
        t.robots[0].start = [1, 1];
        assert_only(
            &t,
            v(
                None,
                Some(0),
                ViolationKind::StartOnObstacle { cell: [1, 1] },
            ),
        );
    }

    #[test]
    fn target_on_obstacle() {
        let mut t = valid();
        t.robots[2].target = [3, 2];
        assert_only(
            &t,
            v(
                None,
                Some(2),
                ViolationKind::TargetOnObstacle { cell: [3, 2] },
            ),
        );
    }

    #[test]
    fn shared_start() {
        let mut t = valid();
        t.robots[2].start = [0, 0];
        t.steps[0].positions[2] = [0, 1];
        assert_only(
            &t,
            v(
                None,
                Some(0),
                ViolationKind::SharedStart {
                    other: 2,
                    cell: [0, 0],
                },
            ),
        );
    }

    #[test]
    fn shared_target() {
        let mut t = valid();
        t.robots[2].target = [2, 0];
        assert_only(
            &t,
            v(
                None,
                Some(0),
                ViolationKind::SharedTarget {
                    other: 2,
                    cell: [2, 0],
                },
            ),
        );
    }

    #[test]
    fn step_number() {
        let mut t = valid();
        t.steps[1].t = 5;
        assert_only(
            &t,
            v(
                Some(2),
                None,
                ViolationKind::StepNumber {
                    expected: 2,
                    found: 5,
                },
            ),
        );
        // Two steps swapped: both are reported.
        let mut t = valid();
        t.steps[0].t = 2;
        t.steps[1].t = 1;
        let report = validate(&t);
        let numbered: Vec<_> = report
            .violations
            .iter()
            .filter(|x| matches!(x.kind, ViolationKind::StepNumber { .. }))
            .map(|x| x.step)
            .collect();
        assert_eq!(numbered, vec![Some(1), Some(2)]);
    }

    #[test]
    fn removed_not_obstacle() {
        let mut t = valid();
        t.steps[2].removed = vec![[4, 0]];
        assert_only(
            &t,
            v(
                Some(3),
                None,
                ViolationKind::RemovedNotObstacle { cell: [4, 0] },
            ),
        );
    }

    #[test]
    fn added_already_obstacle() {
        let mut t = valid();
        t.steps[2].added = vec![[2, 2]];
        assert_only(
            &t,
            v(
                Some(3),
                None,
                ViolationKind::AddedAlreadyObstacle { cell: [2, 2] },
            ),
        );
    }

    #[test]
    fn removed_and_added() {
        let mut t = valid();
        t.steps[2].added = vec![[3, 2]];
        assert_only(
            &t,
            v(
                Some(3),
                None,
                ViolationKind::RemovedAndAdded { cell: [3, 2] },
            ),
        );
    }

    #[test]
    fn removed_twice() {
        let mut t = valid();
        t.steps[2].removed = vec![[3, 2], [3, 2]];
        t.steps[2].added = vec![[1, 1], [1, 3]];
        assert_only(
            &t,
            v(
                Some(3),
                None,
                ViolationKind::DuplicateChange {
                    field: CellField::Removed,
                    cell: [3, 2],
                },
            ),
        );
    }

    #[test]
    fn added_twice() {
        let mut t = valid();
        t.steps[2].removed = vec![[3, 2], [2, 2]];
        t.steps[2].added = vec![[1, 1], [1, 1]];
        assert_only(
            &t,
            v(
                Some(3),
                None,
                ViolationKind::DuplicateChange {
                    field: CellField::Added,
                    cell: [1, 1],
                },
            ),
        );
    }

    #[test]
    fn added_on_robot() {
        let mut t = valid();
        // Robot 1 stands on (4, 3) before step 1's moves.
        t.steps[0].added = vec![[4, 3]];
        assert_only(
            &t,
            v(
                Some(1),
                Some(1),
                ViolationKind::AddedOnRobot { cell: [4, 3] },
            ),
        );
    }

    #[test]
    fn added_on_target() {
        let mut t = valid();
        // Robot 2's target becomes an obstacle at step 1 and is freed again at step 2.
        t.steps[0].added = vec![[0, 1]];
        t.steps[1].removed = vec![[0, 1]];
        t.steps[1].added = vec![[2, 2]];
        assert_only(
            &t,
            v(
                Some(1),
                Some(2),
                ViolationKind::AddedOnTarget { cell: [0, 1] },
            ),
        );
    }

    #[test]
    fn obstacle_count_changed() {
        let mut t = valid();
        t.steps[1].added = vec![[1, 3]];
        assert_only(
            &t,
            v(
                Some(2),
                None,
                ViolationKind::ObstacleCountChanged {
                    removed: 0,
                    added: 1,
                },
            ),
        );
    }

    #[test]
    fn position_count() {
        let mut t = valid();
        t.steps[2].positions.pop();
        assert_only(
            &t,
            v(
                Some(3),
                None,
                ViolationKind::PositionCount {
                    expected: 4,
                    found: 3,
                },
            ),
        );
    }

    #[test]
    fn on_obstacle() {
        let mut t = valid();
        t.steps[2].positions[2] = [1, 1];
        assert_only(
            &t,
            v(Some(3), Some(2), ViolationKind::OnObstacle { cell: [1, 1] }),
        );
    }

    #[test]
    fn too_long_move() {
        let mut t = valid();
        t.steps[2].positions[2] = [0, 3];
        assert_only(
            &t,
            v(
                Some(3),
                Some(2),
                ViolationKind::TooLongMove {
                    from: [0, 1],
                    to: [0, 3],
                },
            ),
        );
        // A diagonal move is two cells too.
        let mut t = valid();
        t.steps[2].positions[2] = [1, 2];
        assert_only(
            &t,
            v(
                Some(3),
                Some(2),
                ViolationKind::TooLongMove {
                    from: [0, 1],
                    to: [1, 2],
                },
            ),
        );
    }

    #[test]
    fn vertex_collision() {
        let mut t = valid();
        t.steps[2].positions[3] = [2, 0];
        assert_only(
            &t,
            v(
                Some(3),
                Some(0),
                ViolationKind::VertexCollision {
                    other: 3,
                    cell: [2, 0],
                },
            ),
        );
    }

    #[test]
    fn vertex_collision_of_three() {
        let mut t = valid();
        t.steps.truncate(2);
        // Step 3: robot 0 moves east onto robot 3's cell while robot 1 moves north; step 4:
        // robot 1 moves west onto the same cell, making three robots on (3, 0).
        t.steps.push(TraceStep::new(
            3,
            vec![],
            vec![],
            vec![[3, 0], [4, 0], [0, 1], [3, 0]],
        ));
        t.steps.push(TraceStep::new(
            4,
            vec![],
            vec![],
            vec![[3, 0], [3, 0], [0, 1], [3, 0]],
        ));
        let report = validate(&t);
        assert_eq!(
            report.violations,
            vec![
                v(
                    Some(3),
                    Some(0),
                    ViolationKind::VertexCollision {
                        other: 3,
                        cell: [3, 0]
                    }
                ),
                v(
                    Some(4),
                    Some(0),
                    ViolationKind::VertexCollision {
                        other: 1,
                        cell: [3, 0]
                    }
                ),
                v(
                    Some(4),
                    Some(0),
                    ViolationKind::VertexCollision {
                        other: 3,
                        cell: [3, 0]
                    }
                ),
            ],
            "{report}"
        );
    }

    #[test]
    fn swap_collision() {
        let mut t = valid();
        t.steps[2].positions[0] = [3, 0];
        t.steps[2].positions[3] = [2, 0];
        assert_only(
            &t,
            v(
                Some(3),
                Some(0),
                ViolationKind::SwapCollision {
                    other: 3,
                    from: [2, 0],
                    to: [3, 0],
                },
            ),
        );
    }

    #[test]
    fn following_is_not_a_swap() {
        let mut t = valid();
        // Robot 3 moves west onto (2, 0) while robot 0 moves south off it: allowed.
        t.steps[2].positions[0] = [2, 1];
        t.steps[2].positions[3] = [2, 0];
        assert!(validate(&t).is_valid());
    }

    #[test]
    fn range_count() {
        let mut t = valid();
        t.steps[1].range.as_mut().unwrap().pop();
        assert_only(
            &t,
            v(
                Some(2),
                None,
                ViolationKind::RangeCount {
                    expected: 4,
                    found: 3,
                },
            ),
        );
    }

    #[test]
    fn plan_count() {
        let mut t = valid();
        t.steps[1].plans.as_mut().unwrap().pop();
        assert_only(
            &t,
            v(
                Some(2),
                None,
                ViolationKind::PlanCount {
                    expected: 4,
                    found: 3,
                },
            ),
        );
    }

    #[test]
    fn empty_plan() {
        let mut t = valid();
        t.steps[1].plans.as_mut().unwrap()[0].clear();
        assert_only(&t, v(Some(2), Some(0), ViolationKind::EmptyPlan));
    }

    #[test]
    fn plan_start() {
        let mut t = valid();
        t.steps[1].plans.as_mut().unwrap()[1][0] = [4, 0];
        assert_only(
            &t,
            v(
                Some(2),
                Some(1),
                ViolationKind::PlanStart {
                    position: [4, 1],
                    first: [4, 0],
                },
            ),
        );
    }

    #[test]
    fn plan_jump() {
        let mut t = valid();
        t.steps[1].plans.as_mut().unwrap()[1] = vec![[4, 1], [4, 3]];
        assert_only(
            &t,
            v(
                Some(2),
                Some(1),
                ViolationKind::PlanJump {
                    index: 1,
                    from: [4, 1],
                    to: [4, 3],
                },
            ),
        );
    }

    #[test]
    fn views_and_groups() {
        let mut t = valid();
        t.steps[1].groups = Some(vec![0, 0, 2, 2]);
        t.steps[1].views = Some(vec![vec![[0, 0, 2], [1, 0, 4]], vec![], vec![], vec![]]);
        assert!(validate(&t).is_valid());
        t.steps[1].groups = Some(vec![0]);
        assert_only(
            &t,
            v(
                Some(2),
                None,
                ViolationKind::ViewCount {
                    list: "groups",
                    expected: 4,
                    found: 1,
                },
            ),
        );
        let mut t = valid();
        t.steps[1].views = Some(vec![vec![[3, 2, 5]], vec![[0, 3, 1]], vec![], vec![]]);
        let report = validate(&t);
        assert_eq!(report.violations.len(), 2, "{report}");
        assert!(report.violations.iter().all(|x| matches!(
            x.kind,
            ViolationKind::OutOfBounds {
                field: CellField::View,
                ..
            }
        )));
    }

    #[test]
    fn robot_index() {
        let mut t = valid();
        t.steps[1].safety_waits = vec![4];
        assert_only(
            &t,
            v(
                Some(2),
                None,
                ViolationKind::RobotIndex {
                    list: RobotList::SafetyWaits,
                    index: 4,
                },
            ),
        );
        let mut t = valid();
        t.steps[1].replans = vec![7];
        assert_only(
            &t,
            v(
                Some(2),
                None,
                ViolationKind::RobotIndex {
                    list: RobotList::Replans,
                    index: 7,
                },
            ),
        );
        let mut t = valid();
        t.steps[1].surprises = vec![4];
        assert_only(
            &t,
            v(
                Some(2),
                None,
                ViolationKind::RobotIndex {
                    list: RobotList::Surprises,
                    index: 4,
                },
            ),
        );
        let mut t = valid();
        t.steps[1].groups = Some(vec![0, 0, 2, 9]);
        assert_only(
            &t,
            v(
                Some(2),
                None,
                ViolationKind::RobotIndex {
                    list: RobotList::Groups,
                    index: 9,
                },
            ),
        );
        let mut t = valid();
        t.steps[1].collisions[0].robots = [0, 4];
        assert_only(
            &t,
            v(
                Some(2),
                None,
                ViolationKind::RobotIndex {
                    list: RobotList::Collisions,
                    index: 4,
                },
            ),
        );
    }

    #[test]
    fn collision_same_robot() {
        let mut t = valid();
        t.steps[1].collisions[0].robots = [3, 3];
        assert_only(
            &t,
            v(
                Some(2),
                None,
                ViolationKind::CollisionSameRobot { index: 3 },
            ),
        );
    }

    #[test]
    fn violation_display() {
        let x = v(
            Some(12),
            Some(3),
            ViolationKind::TooLongMove {
                from: [4, 5],
                to: [6, 5],
            },
        );
        assert_eq!(
            x.to_string(),
            "step 12, robot 3: moves from (4, 5) to (6, 5), more than one cell"
        );
        let y = v(None, None, ViolationKind::UnsupportedVersion { found: 2 });
        assert_eq!(
            y.to_string(),
            "trace: version 2 is not supported (expected 1)"
        );
        let mut t = valid();
        t.steps[2].positions[0] = [3, 0];
        t.steps[2].positions[3] = [2, 0];
        t.version = 2;
        assert_eq!(
            validate(&t).to_string(),
            "trace: version 2 is not supported (expected 1)\n\
             step 3, robot 0: swap collision with robot 3: moves from (2, 0) to (3, 0) while \
             robot 3 moves back"
        );
    }

    #[test]
    fn all_violations_collected_and_capped() {
        let mut t = valid();
        // Robot 0 jumps back and forth between (0, 3) and (2, 0) every step.
        t.steps.truncate(3);
        for s in 4..=1503 {
            let p = if s % 2 == 0 { [0, 3] } else { [2, 0] };
            t.steps.push(TraceStep::new(
                s,
                vec![],
                vec![],
                vec![p, [4, 1], [0, 1], [3, 0]],
            ));
        }
        let report = validate(&t);
        assert_eq!(report.violations.len(), MAX_VIOLATIONS);
        assert_eq!(report.omitted, 1500 - MAX_VIOLATIONS);
        assert_eq!(report.violations[0].step, Some(4));
        assert!(report
            .to_string()
            .ends_with(&format!("\nand {} more violations", 1500 - MAX_VIOLATIONS)));
    }

    /// 2,000 robots in 40 rows of 50 move east in lockstep for 50 steps on a 100x100 map,
    /// each following the robot ahead of it, while obstacles on the last row move.
    #[test]
    fn many_robots_in_lockstep() {
        let (w, h) = (100u32, 100u32);
        let mut t = Trace::new(w, h);
        let rows: Vec<u32> = (0..40).map(|r| 2 * r).collect();
        let mut cells = Vec::new();
        for &y in &rows {
            for x in 0..50 {
                cells.push([x, y]);
            }
        }
        t.robots = cells
            .iter()
            .map(|&[x, y]| TraceRobot {
                start: [x, y],
                target: [x + 50, y],
            })
            .collect();
        t.obstacles = (0..w).step_by(2).map(|x| [x, h - 1]).collect();
        for s in 1..=50u32 {
            // Shift the obstacle pattern of the last row by one cell each step.
            let (old, new) = if s % 2 == 1 { (0, 1) } else { (1, 0) };
            let removed = (old..w).step_by(2).map(|x| [x, h - 1]).collect();
            let added = (new..w).step_by(2).map(|x| [x, h - 1]).collect();
            let positions = cells.iter().map(|&[x, y]| [x + s, y]).collect();
            t.steps.push(TraceStep::new(s, removed, added, positions));
        }
        assert_eq!(t.robots.len(), 2000);
        let report = validate(&t);
        assert!(report.is_valid(), "{report}");
        assert_eq!((report.robots, report.steps), (2000, 50));

        // The same run with robot 0 jumping two cells onto robot 1 at step 25 is caught.
        t.steps[24].positions[0] = [26, 0];
        let report = validate(&t);
        assert_eq!(
            report.violations,
            vec![
                v(
                    Some(25),
                    Some(0),
                    ViolationKind::TooLongMove {
                        from: [24, 0],
                        to: [26, 0]
                    }
                ),
                v(
                    Some(25),
                    Some(0),
                    ViolationKind::VertexCollision {
                        other: 1,
                        cell: [26, 0]
                    }
                ),
            ]
        );
    }
}
