//! Step 5'', with `moves = "turn"`: the step's moves executed by robots that turn
//! ([`crate::turning`]). After motion control has given every robot its next cell, a robot
//! facing that cell drives forward; one that does not turns towards it and waits on its path,
//! and so does, in turn, a robot whose next cell stays occupied ([`TurnExecution`]; not in
//! stage 1, which holds no robot back). A robot
//! that waits turns towards its path's next other cell, so that a planned turn (a repeated
//! cell of a path planned over headings) is taken then.

use crate::map::Cell;
use crate::motion::turn::TurnExecution;
use crate::turning::{Heading, TurnAction};

/// The headings of the robots and the execution's buffers.
#[derive(Debug, Clone)]
pub(super) struct Turning {
    /// Where each robot faces.
    pub headings: Vec<Heading>,
    execution: TurnExecution,
    /// The step's actions, one per robot.
    actions: Vec<TurnAction>,
    /// The step's next cells as motion control gave them.
    intended: Vec<Cell>,
}

impl Turning {
    /// `robots` robots facing east on a map of `cells` cells.
    pub fn new(robots: usize, cells: usize) -> Self {
        Self {
            headings: vec![Heading::East; robots],
            execution: TurnExecution::new(cells),
            actions: Vec::new(),
            intended: Vec::new(),
        }
    }
}

impl super::Simulation {
    /// With `moves = "turn"`, the step's moves `self.buffers.next` executed with turns: the
    /// robots held by a turn (their own or one ahead of them) wait on their paths. Returns
    /// the robots that stayed against their next cell, in index order, each with whether it
    /// turned (else it waits behind a robot that stays: held back, a safety wait); counts the
    /// turns.
    pub(super) fn execute_turns(
        &mut self,
        m: &mut crate::metrics::StepMetrics,
    ) -> Vec<(u32, bool)> {
        let Some(turning) = &mut self.turning else {
            return Vec::new();
        };
        let now = self.now;
        let next = &mut self.buffers.next;
        turning.intended.clear();
        turning.intended.extend_from_slice(next);
        let (positions, index) = (&self.positions, self.search.index());
        let towards = |k: usize| {
            let here = positions[k];
            index
                .path(k as u32)
                .remaining(now)
                .iter()
                .copied()
                .find(|&c| c != here)
        };
        // Without collision avoidance (stage 1) nothing is held back: a robot drives on into
        // one that turns, and the collision is observed.
        let stop_behind = self.config.avoidance.is_some();
        turning.actions = turning.execution.execute(
            &self.grid,
            &turning.headings,
            positions,
            next,
            towards,
            stop_behind,
        );
        let mut waiting = Vec::new();
        for (k, action) in turning.actions.iter().enumerate() {
            let turned = matches!(action, TurnAction::Clockwise | TurnAction::CounterClockwise);
            m.turns += u32::from(turned);
            if turning.intended[k] != next[k] {
                waiting.push((k as u32, turned));
            }
        }
        for &(k, _) in &waiting {
            let mut path = self.search.index().path(k).clone();
            path.wait_at(now);
            self.search.set_path(k, path);
            self.robots.dirty[k as usize] = true;
            // The joint layer plans it again at the next step, from its cell.
            if let Some(joint) = &mut self.joint {
                joint.touch(k as usize);
            }
        }
        waiting
    }

    /// With `moves = "turn"`, after the moves: every robot's heading after its action.
    pub(super) fn turn_headings(&mut self) {
        let Some(turning) = &mut self.turning else {
            return;
        };
        for (h, action) in turning.headings.iter_mut().zip(&turning.actions) {
            *h = match action {
                TurnAction::Clockwise => h.clockwise(),
                TurnAction::CounterClockwise => h.counter_clockwise(),
                TurnAction::Forward | TurnAction::Wait => *h,
            };
        }
    }

    /// The robots' headings now, with `moves = "turn"`.
    pub fn headings(&self) -> Option<&[Heading]> {
        self.turning.as_ref().map(|t| t.headings.as_slice())
    }
}
