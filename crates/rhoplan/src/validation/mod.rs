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
//!   obstacles added as removed (at least as many with obstacles revealed from outside,
//!   `info.revealed`), no obstacle added where a robot stood before the step's moves
//!   or on a robot's target); one position per robot, inside the map and off the obstacles
//!   after the change; moves of at most one cell (N, E, S, W or wait); no vertex collision
//!   (two robots on one cell) and no swap collision (two robots exchanging cells); under the
//!   following rule `info.following` names, no move into the cell another robot stood on
//!   (`never`) or one of a higher index (`index_order`);
//! - with lifelong tasks, each step's `tasks`: in increasing robot order, each robot on its
//!   target after the moves, its next target inside the map, off the obstacles and no other
//!   robot's target (the rules on targets above then hold for the new targets);
//! - the optional fields when present: one range per robot, one planned path per robot that
//!   starts at the robot's position, stays in the map and moves at most one cell at a time,
//!   robot indices in `safety_waits`, `diversions`, `replans`, `surprises`, `groups` and `collisions` below
//!   the robot count (the two robots of a collision distinct), one group and one view per
//!   robot, and view spans `[y, x_first, x_last]` inside the map with `x_first ≤ x_last`;
//! - with robots that turn (`headings` at t = 0 and at every step, one letter `E`, `S`, `W`,
//!   `N` per robot): a robot that changes cell drives to the cell ahead of its heading and
//!   keeps it; one that stays keeps its heading or turns it 90°, never 180°.
//!
//! [`arrival_bound`] reads a valid trace's maps for what their changes alone cost: each
//! robot's earliest arrival, alone and knowing every change in advance.
//!
//! The validator shares no code and no bookkeeping with the planner or the simulator: it uses
//! only the [`crate::trace`] types and rebuilds the map and the robots' cells with its own
//! plain arrays (a `Vec<bool>` of obstacles, per-cell lists of the robots standing there). Each
//! step costs time linear in the number of robots and listed cells, so large runs validate
//! quickly.

mod bound;
mod headings;
mod replay;
#[cfg(test)]
mod tests;
mod violations;

use std::fmt;

use crate::trace::Trace;

pub use bound::{arrival_bound, ArrivalBound};
pub use violations::{CellField, RobotList, Violation, ViolationKind};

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

/// Checks `trace` against every rule of the module documentation and returns all violations
/// found (at most [`MAX_VIOLATIONS`] kept, the rest counted).
pub fn validate(trace: &Trace) -> Report {
    check_with(trace, Collector::default())
}

/// Checks `trace` against every rule except those of the executed motion
/// ([`ViolationKind::is_motion`]): the trace is well-formed and its map changes replay, but
/// robots may jump, stand on obstacles or collide, as in a stage-1 run (no avoidance) or a
/// hand-edited trace one still wants to draw.
pub fn validate_without_motion(trace: &Trace) -> Report {
    check_with(
        trace,
        Collector {
            skip_motion: true,
            ..Collector::default()
        },
    )
}

fn check_with(trace: &Trace, mut out: Collector) -> Report {
    replay::check(trace, &mut out);
    if trace.headings.is_some() || trace.steps.iter().any(|s| s.headings.is_some()) {
        headings::check(trace, &mut out);
        // In trace order again: t = 0 first, then by step (stable within one).
        out.violations.sort_by_key(|v| v.step);
    }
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
    /// Whether motion violations are left out (not kept, not counted).
    skip_motion: bool,
}

impl Collector {
    fn push(&mut self, step: Option<u32>, robot: Option<usize>, kind: ViolationKind) {
        if self.skip_motion && kind.is_motion() {
            return;
        }
        if self.violations.len() < MAX_VIOLATIONS {
            self.violations.push(Violation { step, robot, kind });
        } else {
            self.omitted += 1;
        }
    }
}
