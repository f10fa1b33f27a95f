//! The violations a trace can show: what rule was broken, where and by whom.

use std::fmt;

use super::MAX_CELLS;
use crate::trace::{Xy, FORMAT, VERSION};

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
    /// The next `target` of one of a step's `tasks`.
    Task,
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
            Self::Task => "task target",
        })
    }
}

/// Which per-step list names a robot by index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RobotList {
    /// `safety_waits`.
    SafetyWaits,
    /// `diversions`.
    Diversions,
    /// `replans`.
    Replans,
    /// `collisions` (its `robots` pair).
    Collisions,
    /// `surprises`.
    Surprises,
    /// `groups` (a group id).
    Groups,
    /// `tasks`.
    Tasks,
}

impl fmt::Display for RobotList {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::SafetyWaits => "safety_waits",
            Self::Diversions => "diversions",
            Self::Replans => "replans",
            Self::Collisions => "collisions",
            Self::Surprises => "surprises",
            Self::Groups => "groups",
            Self::Tasks => "tasks",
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
    /// The robot's target is an obstacle at t = 0 (no step), or the next target of one of a
    /// step's `tasks` is an obstacle after that step's change.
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
    /// The robot (the lower index) and `other` have the same target at t = 0 (no step), or
    /// one of a step's `tasks` gives the robot the target `other` holds (the step's).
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
    /// The robot moves from `from` into `to`, the cell `other` stood on before the step,
    /// which the trace's following rule (`info.following`) does not allow: `never` allows no
    /// move into a cell a robot stood on, `index_order` only into a lower index's.
    ForbiddenFollowing {
        /// The robot that stood on `to`.
        other: usize,
        /// The robot's cell before the step.
        from: Xy,
        /// The robot's cell after the step (`other`'s before).
        to: Xy,
        /// The rule, as the trace names it.
        rule: String,
    },
    /// The trace's `info.following` names no rule the validator knows (`any`, `index_order`,
    /// `never`). No step, no robot.
    UnknownFollowing {
        /// The value found.
        found: String,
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
    /// One of a step's `tasks` names a robot that does not stand on its target after the
    /// step's moves (a robot finishes a task only there).
    TaskNotFinished {
        /// The robot's target.
        target: Xy,
        /// Where it stands.
        position: Xy,
    },
    /// A step's `tasks` name the robot twice, or not in increasing robot order.
    TaskOrder,
    /// The trace has headings at t = 0 (robots that turn) but not at this step. No robot.
    HeadingsMissing,
    /// A step has headings but the trace none at t = 0. No robot.
    HeadingsWithoutStart,
    /// The headings at t = 0 (no step) or at a step are not one letter per robot. No robot.
    HeadingCount {
        /// The robot count.
        expected: usize,
        /// The letters found.
        found: usize,
    },
    /// A heading letter is not `E`, `S`, `W` or `N`.
    BadHeading {
        /// The character found.
        found: char,
    },
    /// A robot that turns changed cell other than by driving forward: to a cell not ahead of
    /// its heading before the step, or turning as it moved.
    MoveAgainstHeading {
        /// Its cell before the step.
        from: Xy,
        /// Its cell after.
        to: Xy,
        /// Its heading before the step.
        heading: char,
    },
    /// A robot that turns turned 180° in one step (a turn is 90°).
    TurnTooFar {
        /// Its heading before the step.
        from: char,
        /// Its heading after.
        to: char,
    },
}

/// A cell written as `(x, y)`.
struct Cell(Xy);

impl fmt::Display for Cell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({}, {})", self.0[0], self.0[1])
    }
}

impl ViolationKind {
    /// Whether the violation is one of the executed motion, not of the trace's form or of its
    /// map changes: a robot on an obstacle, a move of more than one cell, a vertex or a swap
    /// collision, a move the following rule forbids, a move or turn a turning robot cannot
    /// make. A run without avoidance (stage 1) breaks these rules by design.
    pub fn is_motion(&self) -> bool {
        matches!(
            self,
            Self::OnObstacle { .. }
                | Self::TooLongMove { .. }
                | Self::VertexCollision { .. }
                | Self::SwapCollision { .. }
                | Self::ForbiddenFollowing { .. }
                | Self::MoveAgainstHeading { .. }
                | Self::TurnTooFar { .. }
        )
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
                write!(f, "target {} is an obstacle", Cell(*cell))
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
            Self::ForbiddenFollowing {
                other,
                from,
                to,
                rule,
            } => write!(
                f,
                "moves from {} to {}, the cell robot {other} left at the same step, which the \
                 following rule {rule} forbids",
                Cell(*from),
                Cell(*to)
            ),
            Self::UnknownFollowing { found } => write!(
                f,
                "info.following is {found:?}, not a following rule (any, index_order or never)"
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
            Self::TaskNotFinished { target, position } => write!(
                f,
                "finishes a task at {}, but its target is {}",
                Cell(*position),
                Cell(*target)
            ),
            Self::TaskOrder => write!(
                f,
                "tasks name this robot out of increasing robot order (or twice)"
            ),
            Self::HeadingsMissing => {
                write!(f, "no headings, though the robots turn (headings at t = 0)")
            }
            Self::HeadingsWithoutStart => {
                write!(f, "headings, though the trace has none at t = 0")
            }
            Self::HeadingCount { expected, found } => {
                write!(f, "{found} headings for {expected} robots")
            }
            Self::BadHeading { found } => {
                write!(f, "heading {found:?} is not one of E, S, W, N")
            }
            Self::MoveAgainstHeading { from, to, heading } => write!(
                f,
                "moves from {} to {} facing {heading}: a robot that turns only drives forward",
                Cell(*from),
                Cell(*to)
            ),
            Self::TurnTooFar { from, to } => {
                write!(f, "turns from {from} to {to} in one step (a turn is 90°)")
            }
        }
    }
}
