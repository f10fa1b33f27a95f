//! The trace: the public record of one run (format `rhoplan-trace`, version 1).
//!
//! A trace holds the map at t = 0, each robot's start and target, and per step the obstacle
//! changes (which happen before the step's moves) and every robot's cell after the moves.
//! That is enough to check a run on its own ([`crate::validation`]) and to replay it. Optional
//! fields carry what a display needs: ω̂, ρ, the collisions found, the safety waits and the
//! planned remaining paths, and with limited visibility the surprises, each robot's group and
//! the cells it saw. `docs/trace-format.md` documents the format for other tools.
//!
//! Coordinates are `[x, y]`: x the column, y the row, origin top-left (as MovingAI).

use serde::{Deserialize, Serialize};

/// The value of the `format` field.
pub const FORMAT: &str = "rhoplan-trace";
/// The version this crate writes and reads.
pub const VERSION: u32 = 1;

/// A cell as `[x, y]`.
pub type Xy = [u32; 2];

/// Cell `c` of `grid` as the trace writes it, `[x, y]`.
pub fn xy(grid: &crate::map::Grid, c: crate::map::Cell) -> Xy {
    let p = grid.position(c);
    [p.x, p.y]
}

/// The record of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Trace {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`] for traces this crate writes.
    pub version: u32,
    /// Map width W.
    pub width: u32,
    /// Map height H.
    pub height: u32,
    /// The obstacles at t = 0.
    pub obstacles: Vec<Xy>,
    /// Robots in index order: start cell and assigned target.
    pub robots: Vec<TraceRobot>,
    /// What produced the run (optional, for the display's header).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub info: Option<TraceInfo>,
    /// With robots that turn (`moves = "turn"`): each robot's heading at t = 0, one letter
    /// per robot in robot order (`E`, `S`, `W`, `N`). Absent: robots move on the grid, in
    /// any direction, and no step has headings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub headings: Option<String>,
    /// One entry per simulated step, t = 1, 2, …
    pub steps: Vec<TraceStep>,
}

/// One robot of a trace.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TraceRobot {
    /// Its cell at t = 0.
    pub start: Xy,
    /// Its target point Z.
    pub target: Xy,
}

/// The settings of the run that wrote the trace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TraceInfo {
    /// The range policy, as written in a config (`adaptive`, `fixed:2`, …).
    pub policy: String,
    /// ω, the configured rate of map change in % of obstacles per step.
    pub change_rate: f64,
    /// The master seed.
    pub seed: u64,
    /// Whether collision avoidance and the safety check were on (off in stage 1).
    pub resolution: bool,
    /// The visibility radius R_v in cells, when limited (absent: global knowledge).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub visibility: Option<f64>,
    /// The communication radius R_c in cells, when limited.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub communication: Option<f64>,
    /// The motion layer, when not the paper's safety check (`"pibt"`; absent: `hold`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion: Option<String>,
    /// The tasks, when not the paper's one per robot (`"lifelong"`; absent: `once`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tasks: Option<String>,
    /// The following rule the moves obey, when not the paper's (`"index_order"` or
    /// `"never"`; absent: `any`); the validator checks it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub following: Option<String>,
    /// Whether obstacles were revealed from outside (a host environment whose map the robots
    /// discover): a step may then add obstacles without removing as many.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub revealed: bool,
}

/// One step t: obstacle changes, then moves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TraceStep {
    /// The step number, starting at 1.
    pub t: u32,
    /// Cells that stopped being obstacles at this step.
    pub removed: Vec<Xy>,
    /// Cells that became obstacles at this step.
    pub added: Vec<Xy>,
    /// Every robot's cell after the moves of step t, in robot order.
    pub positions: Vec<Xy>,
    /// With robots that turn: every robot's heading after the moves of step t, one letter
    /// per robot (as [`Trace::headings`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub headings: Option<String>,
    /// ω̂, the online estimate of the rate of change after this step's analysis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub omega_hat: Option<f64>,
    /// Each robot's range ρ at this step (`null` for an unlimited range).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<Vec<Option<u32>>>,
    /// Calls of the collision avoidance function (cs) at this step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cs: Option<u64>,
    /// Calls of the collision search function (cf) at this step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cf: Option<u64>,
    /// The collisions found on the planned paths at this step, before avoidance.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub collisions: Vec<TraceCollision>,
    /// Robots held back at this step: by the motion-control safety check (`hold`), or stopped
    /// on their cells by the motion layer while their paths moved on (`pibt`, `lacam`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub safety_waits: Vec<u32>,
    /// Robots the motion layer (`pibt`, `lacam`) moved to another cell than their path's next
    /// one at this step (never under `hold`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub diversions: Vec<u32>,
    /// Robots that replanned at this step because their path was blocked.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub replans: Vec<u32>,
    /// Each robot's planned remaining path after the moves, starting at its position
    /// (recorded only when asked for: it makes traces large).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plans: Option<Vec<Vec<Xy>>>,
    /// Robots whose move was refused at this step because their next cell was an obstacle
    /// they did not know of (limited visibility only).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub surprises: Vec<u32>,
    /// Each robot's communication group at this step: the smallest robot index of its group
    /// (recorded on request, limited visibility only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub groups: Option<Vec<u32>>,
    /// The cells each robot saw at this step, before its move, as row spans
    /// `[y, x_first, x_last]` (recorded on request, limited visibility only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub views: Option<Vec<Vec<[u32; 3]>>>,
    /// With lifelong tasks: the robots that finished a task at this step (each stands on its
    /// target after the moves) and the next target each got, in robot order. The new target
    /// holds from the next step on.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tasks: Vec<TraceTask>,
}

/// A finished task and the robot's next target (lifelong tasks).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TraceTask {
    /// The robot.
    pub robot: u32,
    /// Its next target.
    pub target: Xy,
}

/// A collision found on the planned paths.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TraceCollision {
    /// The two robots, lower index first.
    pub robots: [u32; 2],
    /// `vertex` or `swap`.
    pub kind: TraceCollisionKind,
    /// The shared cell (vertex) or the first robot's cell before the swap.
    pub cell: Xy,
    /// The absolute time at which the robots would meet.
    pub time: u32,
    /// Whether a call of the avoidance function removed it at this step.
    pub resolved: bool,
}

/// The kind of a recorded collision, written `vertex` or `swap`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TraceCollisionKind {
    /// Both robots on one cell at one time.
    Vertex,
    /// The robots exchange cells in one step.
    Swap,
}

impl From<crate::collision_search::CollisionKind> for TraceCollisionKind {
    fn from(kind: crate::collision_search::CollisionKind) -> Self {
        match kind {
            crate::collision_search::CollisionKind::Vertex => TraceCollisionKind::Vertex,
            crate::collision_search::CollisionKind::Swap => TraceCollisionKind::Swap,
        }
    }
}

impl Trace {
    /// An empty trace of the given map size with no robots, obstacles or steps.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            format: FORMAT.to_string(),
            version: VERSION,
            width,
            height,
            obstacles: Vec::new(),
            robots: Vec::new(),
            info: None,
            headings: None,
            steps: Vec::new(),
        }
    }
}

impl TraceStep {
    /// A step with only the required fields set.
    pub fn new(t: u32, removed: Vec<Xy>, added: Vec<Xy>, positions: Vec<Xy>) -> Self {
        Self {
            t,
            removed,
            added,
            positions,
            headings: None,
            omega_hat: None,
            range: None,
            cs: None,
            cf: None,
            collisions: Vec::new(),
            safety_waits: Vec::new(),
            diversions: Vec::new(),
            replans: Vec::new(),
            plans: None,
            surprises: Vec::new(),
            groups: None,
            views: None,
            tasks: Vec::new(),
        }
    }
}
