//! The trace of a run ([`crate::trace`]): its header, and one step after every step.

use super::step::Stopped;
use super::Simulation;
use crate::config::Perception;
use crate::environment::MapChange;
use crate::map::Cell;
use crate::metrics::StepMetrics;
use crate::trace::{xy, Trace, TraceCollision, TraceInfo, TraceRobot, TraceStep, TraceTask};

impl Simulation {
    /// Record a trace of the run (see [`crate::trace`]).
    pub fn with_trace(mut self) -> Self {
        let xy = |c: Cell| xy(&self.grid, c);
        let mut trace = Trace::new(self.grid.width(), self.grid.height());
        trace.obstacles = self.grid.obstacles().map(xy).collect();
        trace.robots = self
            .positions
            .iter()
            .zip(&self.targets)
            .map(|(&s, &g)| TraceRobot {
                start: xy(s),
                target: xy(g),
            })
            .collect();
        trace.info = Some(TraceInfo {
            policy: self.config.range_policy().to_string(),
            change_rate: self.config.environment.change_rate,
            seed: self.config.scenario.seed,
            resolution: self.config.avoidance.is_some(),
            visibility: self.config.visibility().cells(),
            communication: match self.config.perception {
                Perception::Limited(view) => view.communication.cells(),
                Perception::Global => None,
            },
            motion: (self.config.motion.kind() != crate::motion::Motion::Hold)
                .then(|| self.config.motion.kind().name().to_string()),
            tasks: (!self.config.tasks.is_once()).then(|| self.config.tasks.name().to_string()),
            following: {
                let rule = self.config.motion.following();
                (!rule.is_any()).then(|| rule.name().to_string())
            },
            revealed: self.revealing,
        });
        trace.headings = self.headings().map(letters);
        self.trace = Some(trace);
        self
    }

    /// Append the step just done to the trace.
    pub(super) fn record(&mut self, m: &StepMetrics, change: &MapChange, stopped: &Stopped) {
        let grid = &self.grid;
        let xy = |c: Cell| xy(grid, c);
        let mut step = TraceStep::new(
            m.t,
            change.removed.iter().map(|&c| xy(c)).collect(),
            change.added.iter().map(|&c| xy(c)).collect(),
            self.positions.iter().map(|&c| xy(c)).collect(),
        );
        step.headings = self.headings().map(letters);
        step.omega_hat = Some(m.omega_hat);
        step.range = Some(self.robots.ranges.iter().map(|r| r.value()).collect());
        step.cs = Some(u64::from(m.cs));
        step.cf = Some(u64::from(m.cf));
        step.collisions = self
            .buffers
            .found
            .iter()
            .map(|c| TraceCollision {
                robots: [c.robots.0, c.robots.1],
                kind: c.kind.into(),
                cell: xy(c.cells.0),
                time: c.time,
                resolved: self.config.avoidance.is_some() && !self.search.known().contains(c),
            })
            .collect();
        step.safety_waits = stopped.held.clone();
        step.diversions = stopped.diverted.clone();
        step.replans = self.buffers.replanned.clone();
        step.surprises = stopped.surprised.clone();
        step.tasks = self
            .buffers
            .finished
            .iter()
            .map(|&(robot, target)| TraceTask {
                robot,
                target: xy(target),
            })
            .collect();
        let record_views =
            matches!(self.config.perception, Perception::Limited(v) if v.record_views);
        if let (Some(kn), true) = (&self.knowledge, record_views) {
            step.groups = Some(kn.groups().to_vec());
            step.views = Some(
                (0..self.positions.len())
                    .map(|k| kn.view(k).to_vec())
                    .collect(),
            );
        }
        if self.config.record_plans {
            let now = self.now;
            step.plans = Some(
                self.search
                    .index()
                    .paths()
                    .iter()
                    .map(|p| p.remaining(now).iter().map(|&c| xy(c)).collect())
                    .collect(),
            );
        }
        if let Some(trace) = &mut self.trace {
            trace.steps.push(step);
        }
    }
}

/// Headings as a trace writes them: one letter per robot.
fn letters(headings: &[crate::turning::Heading]) -> String {
    headings.iter().map(|h| h.letter()).collect()
}
