//! What the display shows at step t, replayed from a trace.
//!
//! [`check`] makes sure a trace is consistent enough to draw: the library's validation without
//! the rules of the executed motion, because a stage-1 run, where robots pass through each
//! other, is still a run one wants to watch. [`Replay`] then walks the map from step to step, and
//! [`Scene`] answers what a frame at step t holds.

use anyhow::{bail, Result};
use rhoplan::trace::{Trace, TraceCollision, TraceTask, Xy};
use rhoplan::validation::validate_without_motion;

/// Check that `trace` can be drawn: every rule of `rhoplan validate` except those of the
/// executed motion holds (the library's [`validate_without_motion`]). The error names the
/// first problem and where it is, and how many more there are.
pub fn check(trace: &Trace) -> Result<()> {
    let report = validate_without_motion(trace);
    let Some(first) = report.violations.first() else {
        return Ok(());
    };
    let more = report.violations.len() - 1 + report.omitted;
    if more == 0 {
        bail!("{first}");
    }
    bail!("{first} (and {more} more problems; `rhoplan validate` lists them)");
}

/// Whether `trace` is of a run with lifelong tasks: its `info` says so, or some step lists
/// finished tasks. Only such traces show the tasks (a once-run is drawn as it always was).
pub fn lifelong(trace: &Trace) -> bool {
    trace.info.as_ref().and_then(|i| i.tasks.as_deref()) == Some("lifelong")
        || trace.steps.iter().any(|s| !s.tasks.is_empty())
}

/// The obstacles of the map and the robots' targets, walked step by step (forwards and
/// backwards), so that a frame costs the changes since the last one, not the whole trace.
#[derive(Debug, Clone)]
pub struct Replay<'a> {
    trace: &'a Trace,
    t: usize,
    blocked: Vec<bool>,
    /// Every robot's target at step t (see [`Scene::targets`]).
    targets: Vec<Xy>,
    /// The steps whose finished tasks `targets` holds: the first t − 1.
    tasks_applied: usize,
}

impl<'a> Replay<'a> {
    /// The map at t = 0 of a trace that passed [`check`].
    pub fn new(trace: &'a Trace) -> Self {
        let mut blocked = vec![false; trace.width as usize * trace.height as usize];
        for c in &trace.obstacles {
            if let Some(b) = blocked.get_mut(cell_index(trace, c)) {
                *b = true;
            }
        }
        Self {
            trace,
            t: 0,
            blocked,
            targets: trace.robots.iter().map(|r| r.target).collect(),
            tasks_applied: 0,
        }
    }

    /// What a frame at the current step shows.
    pub fn scene(&self) -> Scene<'_> {
        Scene {
            trace: self.trace,
            t: self.t,
            targets: &self.targets,
        }
    }

    /// The step the map is at.
    #[cfg(test)]
    pub fn step(&self) -> usize {
        self.t
    }

    /// Whether the cell `[x, y]` is an obstacle at the current step.
    #[cfg(test)]
    pub fn is_blocked(&self, x: u32, y: u32) -> bool {
        self.blocked
            .get(y as usize * self.trace.width as usize + x as usize)
            .copied()
            .unwrap_or(false)
    }

    /// The obstacle flags, row by row.
    pub fn blocked(&self) -> &[bool] {
        &self.blocked
    }

    /// Move the map to step `t` (at most the trace's last step).
    pub fn seek(&mut self, t: usize) {
        let t = t.min(self.trace.steps.len());
        while self.t < t {
            let step = &self.trace.steps[self.t];
            self.set(&step.removed, false);
            self.set(&step.added, true);
            self.t += 1;
        }
        while self.t > t {
            let step = &self.trace.steps[self.t - 1];
            self.set(&step.added, false);
            self.set(&step.removed, true);
            self.t -= 1;
        }
        // A task finished at step s gives its robot the next target from step s + 1 on.
        let applied = self.t.saturating_sub(1);
        if applied < self.tasks_applied {
            for (target, robot) in self.targets.iter_mut().zip(&self.trace.robots) {
                *target = robot.target;
            }
            self.tasks_applied = 0;
        }
        for step in &self.trace.steps[self.tasks_applied..applied] {
            for task in &step.tasks {
                if let Some(target) = self.targets.get_mut(task.robot as usize) {
                    *target = task.target;
                }
            }
        }
        self.tasks_applied = applied;
    }

    fn set(&mut self, cells: &[Xy], value: bool) {
        for c in cells {
            let i = cell_index(self.trace, c);
            if let Some(b) = self.blocked.get_mut(i) {
                *b = value;
            }
        }
    }
}

fn cell_index(trace: &Trace, c: &Xy) -> usize {
    c[1] as usize * trace.width as usize + c[0] as usize
}

/// What a frame at step t shows, besides the map (read from a checked trace; made by
/// [`Replay::scene`]).
#[derive(Debug, Clone, Copy)]
pub struct Scene<'a> {
    /// The trace.
    pub trace: &'a Trace,
    /// The step shown: 0 is the initial state, t ≥ 1 the state after step t's moves.
    pub t: usize,
    targets: &'a [Xy],
}

impl<'a> Scene<'a> {
    /// The number of steps of the trace.
    pub fn last(&self) -> usize {
        self.trace.steps.len()
    }

    /// Robot `k`'s cell at step `t` (its start at t = 0).
    pub fn position_at(&self, t: usize, k: usize) -> Xy {
        match t {
            0 => self.trace.robots[k].start,
            _ => self.trace.steps[t - 1].positions[k],
        }
    }

    /// Every robot's cell at the shown step.
    pub fn positions(&self) -> Vec<Xy> {
        (0..self.trace.robots.len())
            .map(|k| self.position_at(self.t, k))
            .collect()
    }

    /// Every robot's heading at the shown step (robots that turn: the trace's heading
    /// letters), `None` for robots on the grid.
    pub fn headings(&self) -> Option<&'a str> {
        match self.t {
            0 => self.trace.headings.as_deref(),
            t => self.trace.steps[t - 1].headings.as_deref(),
        }
    }

    /// Every robot's target at the shown step: the one it was heading for during step t, on
    /// which a task finished at step t ends. That is the trace's `robots[k].target` with the
    /// tasks of steps 1 … t − 1 applied (a task's next target holds from the next step on);
    /// at t = 0 and t = 1 the first targets. Kept by the [`Replay`] the scene came from.
    pub fn targets(&self) -> &'a [Xy] {
        self.targets
    }

    /// The tasks finished at the shown step (none at t = 0): each robot stands on its target
    /// of [`Self::targets`], and `target` is the one it has from step t + 1 on.
    pub fn finished(&self) -> &'a [TraceTask] {
        self.step_data().map_or(&[], |s| &s.tasks)
    }

    /// The cells that became obstacles at the shown step (none at t = 0).
    pub fn appeared(&self) -> &'a [Xy] {
        self.step_data().map_or(&[], |s| &s.added)
    }

    /// The cells that stopped being obstacles at the shown step (none at t = 0).
    pub fn vanished(&self) -> &'a [Xy] {
        self.step_data().map_or(&[], |s| &s.removed)
    }

    /// The collisions found at the shown step.
    pub fn collisions(&self) -> &'a [TraceCollision] {
        self.step_data().map_or(&[], |s| &s.collisions)
    }

    /// The robots held back by the safety check at the shown step.
    pub fn safety_waits(&self) -> &'a [u32] {
        self.step_data().map_or(&[], |s| &s.safety_waits)
    }

    /// The robots a motion layer (`pibt`, `lacam`, `joint`) moved off their paths at the shown step.
    pub fn diversions(&self) -> &'a [u32] {
        self.step_data().map_or(&[], |s| &s.diversions)
    }

    /// Whether the run's motion layer moves robots off their paths (`pibt`, `lacam`, `joint`), so that
    /// its diversions are counted apart from its safety waits.
    fn diverts(&self) -> bool {
        let motion = self.trace.info.as_ref().and_then(|i| i.motion.as_deref());
        motion.is_some_and(|m| m != "hold")
    }

    /// The cells robot `k` saw at the shown step, as row spans `[y, x_first, x_last]`, when
    /// the trace has them (recorded with `--record-views`; none at t = 0).
    pub fn view(&self, k: usize) -> &'a [[u32; 3]] {
        self.step_data()
            .and_then(|s| s.views.as_ref())
            .and_then(|v| v.get(k))
            .map_or(&[], Vec::as_slice)
    }

    /// Each robot's planned remaining path after the shown step, when the trace has them.
    pub fn plans(&self) -> Option<&'a [Vec<Xy>]> {
        self.step_data().and_then(|s| s.plans.as_deref())
    }

    /// Robot `k`'s executed trail up to the shown step: at most `len` moves back (all when
    /// `None`), oldest cell first.
    pub fn trail(&self, k: usize, len: Option<usize>) -> Vec<Xy> {
        let from = len.map_or(0, |l| self.t.saturating_sub(l));
        (from..=self.t).map(|t| self.position_at(t, k)).collect()
    }

    fn step_data(&self) -> Option<&'a rhoplan::trace::TraceStep> {
        self.t.checked_sub(1).and_then(|i| self.trace.steps.get(i))
    }

    /// The header's figures at the shown step.
    pub fn header(&self) -> Header {
        let steps = &self.trace.steps[..self.t];
        let sum = |f: fn(&rhoplan::trace::TraceStep) -> Option<u64>| -> Option<u64> {
            if self.trace.steps.iter().any(|s| f(s).is_some()) {
                Some(steps.iter().filter_map(f).sum())
            } else {
                None
            }
        };
        let step = self.step_data();
        let collisions = self.collisions();
        let positions = self.positions();
        let arrived = positions
            .iter()
            .zip(self.targets())
            .filter(|(p, g)| *p == *g)
            .count();
        let tasks = lifelong(self.trace).then(|| TaskCount {
            total: steps.iter().map(|s| s.tasks.len()).sum(),
            now: self.finished().len(),
        });
        Header {
            t: self.t,
            last: self.last(),
            change_rate: self.trace.info.as_ref().map(|i| i.change_rate),
            omega_hat: step.and_then(|s| s.omega_hat),
            policy: self.trace.info.as_ref().map(|i| i.policy.clone()),
            range: step.and_then(|s| s.range.as_deref()).map(RangeSummary::of),
            cs_total: sum(|s| s.cs),
            cf_total: sum(|s| s.cf),
            collisions: collisions.len(),
            resolved: collisions.iter().filter(|c| c.resolved).count(),
            safety_waits: self.safety_waits().len(),
            diversions: self.diverts().then(|| self.diversions().len()),
            arrived,
            robots: self.trace.robots.len(),
            tasks,
        }
    }
}

/// The robots' ranges ρ at one step, summarised for a header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RangeSummary {
    /// No robot.
    Empty,
    /// Every robot has this range (`None`: unlimited).
    All(Option<u32>),
    /// The ranges differ: the least and the greatest (`None`: unlimited).
    Spread(u32, Option<u32>),
}

impl RangeSummary {
    /// Summarise one step's ranges.
    pub fn of(range: &[Option<u32>]) -> Self {
        let Some(first) = range.first() else {
            return Self::Empty;
        };
        if range.iter().all(|r| r == first) {
            return Self::All(*first);
        }
        // Unlimited is the greatest; the least is finite since the ranges differ.
        let min = range.iter().flatten().min().copied().unwrap_or(0);
        let max = if range.iter().any(Option::is_none) {
            None
        } else {
            range.iter().flatten().max().copied()
        };
        Self::Spread(min, max)
    }
}

impl std::fmt::Display for RangeSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let show = |r: Option<u32>| r.map_or("∞".to_string(), |r| r.to_string());
        match self {
            Self::Empty => write!(f, "–"),
            Self::All(r) => write!(f, "{}", show(*r)),
            Self::Spread(a, b) => write!(f, "{a}…{}", show(*b)),
        }
    }
}

/// The figures of a frame's header.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// The step shown.
    pub t: usize,
    /// The last step of the trace.
    pub last: usize,
    /// ω, the configured rate of change (%), when the trace says.
    pub change_rate: Option<f64>,
    /// ω̂ at this step, when recorded.
    pub omega_hat: Option<f64>,
    /// The range policy, when the trace says.
    pub policy: Option<String>,
    /// ρ at this step, when recorded.
    pub range: Option<RangeSummary>,
    /// cs summed over steps 1..=t, when recorded.
    pub cs_total: Option<u64>,
    /// cf summed over steps 1..=t, when recorded.
    pub cf_total: Option<u64>,
    /// Collisions found at this step.
    pub collisions: usize,
    /// Of those, how many were resolved.
    pub resolved: usize,
    /// Safety waits at this step.
    pub safety_waits: usize,
    /// Under a motion layer that moves robots off their paths (`pibt`, `lacam`, `joint`): the robots it
    /// moved at this step (`None` under `hold`, which only stops robots).
    pub diversions: Option<usize>,
    /// Robots standing on their targets.
    pub arrived: usize,
    /// Number of robots.
    pub robots: usize,
    /// With lifelong tasks: the tasks finished so far (`None` for a once-run).
    pub tasks: Option<TaskCount>,
}

/// The throughput of a lifelong run at one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TaskCount {
    /// Tasks finished over steps 1 … t.
    pub total: usize,
    /// Tasks finished at step t.
    pub now: usize,
}

impl Header {
    /// The header as two lines of text.
    pub fn lines(&self) -> [String; 2] {
        let dash = || "–".to_string();
        let pct = |v: Option<f64>| v.map_or_else(dash, |v| format!("{} %", round(v)));
        let count = |v: Option<u64>| v.map_or_else(dash, |v| v.to_string());
        // With lifelong tasks a robot stands on its target only at the step it finishes, so
        // the throughput takes the place of the arrivals.
        let last = match self.tasks {
            Some(TaskCount { total, now }) => format!("tasks done {total} (+{now})"),
            None => format!("arrived {} / {}", self.arrived, self.robots),
        };
        [
            format!(
                "step {} / {}  ·  ω {}  ·  est. ω {}  ·  policy {}  ·  ρ {}",
                self.t,
                self.last,
                pct(self.change_rate),
                pct(self.omega_hat),
                self.policy.clone().unwrap_or_else(dash),
                self.range.map_or_else(dash, |r| r.to_string()),
            ),
            format!(
                "cs {}  ·  cf {}  ·  collisions {} ({} resolved)  ·  safety waits {}{}  ·  {last}",
                count(self.cs_total),
                count(self.cf_total),
                self.collisions,
                self.resolved,
                self.safety_waits,
                self.diversions
                    .map_or_else(String::new, |d| format!("  ·  diversions {d}")),
            ),
        ]
    }
}

/// `v` with at most three decimals and no trailing zeros.
fn round(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rhoplan::trace::{TraceRobot, TraceStep};

    /// A fresh replay of `trace` moved to step `t`.
    fn replay_at(trace: &Trace, t: usize) -> Replay<'_> {
        let mut r = Replay::new(trace);
        r.seek(t);
        r
    }

    /// A 6×5 map, two robots, two steps; an obstacle moves from (2,1) to (2,2) at step 1.
    pub(crate) fn small() -> Trace {
        let mut t = Trace::new(6, 5);
        t.obstacles = vec![[1, 1], [2, 1]];
        t.robots = vec![
            TraceRobot {
                start: [0, 0],
                target: [4, 4],
            },
            TraceRobot {
                start: [5, 0],
                target: [0, 4],
            },
        ];
        let mut s1 = TraceStep::new(1, vec![[2, 1]], vec![[2, 2]], vec![[1, 0], [5, 1]]);
        s1.cs = Some(2);
        s1.cf = Some(3);
        s1.range = Some(vec![Some(2), None]);
        t.steps.push(s1);
        let mut s2 = TraceStep::new(2, vec![], vec![], vec![[2, 0], [5, 2]]);
        s2.cs = Some(1);
        t.steps.push(s2);
        t
    }

    #[test]
    fn replay_walks_both_ways() {
        let t = small();
        check(&t).unwrap();
        let mut r = Replay::new(&t);
        assert!(r.is_blocked(2, 1) && !r.is_blocked(2, 2));
        r.seek(2);
        assert!(!r.is_blocked(2, 1) && r.is_blocked(2, 2));
        r.seek(0);
        assert!(r.is_blocked(2, 1) && !r.is_blocked(2, 2));
        assert_eq!(r.step(), 0);
    }

    #[test]
    fn check_names_the_problem() {
        let mut t = small();
        t.steps[1].positions.pop();
        let e = check(&t).unwrap_err().to_string();
        assert_eq!(e, "step 2: has 1 positions for 2 robots");
        let mut t = small();
        t.steps[0].removed = vec![[3, 3]];
        let e = check(&t).unwrap_err().to_string();
        assert_eq!(e, "step 1: removed cell (3, 3) was not an obstacle");
        let mut t = small();
        t.robots[1].target = [6, 0];
        let e = check(&t).unwrap_err().to_string();
        assert_eq!(e, "robot 1: target cell (6, 0) is outside the map");
        // Two problems: the first is named and the rest counted.
        t.robots[0].target = [9, 9];
        let e = check(&t).unwrap_err().to_string();
        assert!(
            e.ends_with("(and 1 more problems; `rhoplan validate` lists them)"),
            "{e}"
        );
    }

    #[test]
    fn motion_violations_still_draw() {
        // Both robots on one cell, and a jump: a stage-1 run's kind of trace.
        let mut t = small();
        let p = t.steps[0].positions[0];
        t.steps[0].positions[1] = p;
        check(&t).unwrap();
        assert!(!rhoplan::validate(&t).is_valid());
    }

    #[test]
    fn header_sums_cs_and_cf_up_to_the_step() {
        let t = small();
        let h = replay_at(&t, 2).scene().header();
        assert_eq!((h.cs_total, h.cf_total), (Some(3), Some(3)));
        let h = replay_at(&t, 1).scene().header();
        assert_eq!(h.range, Some(RangeSummary::Spread(2, None)));
        assert!(h.lines()[0].contains("ρ 2…∞"), "{}", h.lines()[0]);
        let h = replay_at(&t, 0).scene().header();
        assert_eq!(h.cs_total, Some(0));
        assert_eq!(round(4.0), "4");
        assert_eq!(round(0.04), "0.04");
    }

    /// `small()` with lifelong tasks: robot 0's first target is (1,0), reached at step 1,
    /// and its next one (3,3); robot 1 reaches its second target (5,2) at step 2.
    pub(crate) fn lifelong_small() -> Trace {
        let mut t = small();
        t.robots[0].target = [1, 0];
        t.steps[0].tasks = vec![TraceTask {
            robot: 0,
            target: [3, 3],
        }];
        t.robots[1].target = [5, 1];
        t.steps[0].tasks.push(TraceTask {
            robot: 1,
            target: [5, 2],
        });
        t.steps[1].tasks = vec![TraceTask {
            robot: 1,
            target: [0, 4],
        }];
        t
    }

    #[test]
    fn targets_follow_the_tasks_from_the_next_step_on() {
        let t = lifelong_small();
        check(&t).unwrap();
        assert!(lifelong(&t) && !lifelong(&small()));
        let targets = |step| replay_at(&t, step).scene().targets().to_vec();
        // Steps 0 and 1: the first targets; robots 0 and 1 stand on theirs after step 1.
        assert_eq!(targets(0), vec![[1, 0], [5, 1]]);
        assert_eq!(targets(1), vec![[1, 0], [5, 1]]);
        assert_eq!(replay_at(&t, 1).scene().positions(), targets(1));
        let robots = |step| {
            let r = replay_at(&t, step);
            let finished = r.scene().finished();
            finished.iter().map(|k| k.robot).collect::<Vec<_>>()
        };
        assert_eq!(robots(1), vec![0, 1]);
        // Step 2: the next targets of step 1's tasks; robot 1 finishes its second one.
        assert_eq!(targets(2), vec![[3, 3], [5, 2]]);
        assert_eq!(robots(2), vec![1]);
        assert!(robots(0).is_empty());
        // Past the end: the last step.
        assert_eq!(targets(9), targets(2));
    }

    #[test]
    fn targets_walk_backwards_as_forwards() {
        let t = lifelong_small();
        let mut walked = Replay::new(&t);
        for step in [2, 0, 2, 1, 2, 1, 0, 1] {
            walked.seek(step);
            assert_eq!(walked.scene().t, step);
            assert_eq!(
                walked.scene().targets(),
                replay_at(&t, step).scene().targets(),
                "step {step}"
            );
        }
    }

    /// A trace's info with this motion layer and these tasks.
    fn info(motion: Option<&str>, tasks: Option<&str>) -> rhoplan::trace::TraceInfo {
        rhoplan::trace::TraceInfo {
            policy: "adaptive".to_string(),
            change_rate: 5.0,
            seed: 1,
            resolution: true,
            visibility: None,
            communication: None,
            motion: motion.map(str::to_string),
            tasks: tasks.map(str::to_string),
            following: None,
            revealed: false,
        }
    }

    #[test]
    fn the_header_counts_diversions_under_a_motion_layer() {
        let mut t = small();
        t.steps[0].diversions = vec![1];
        let line = |t: &Trace| replay_at(t, 1).scene().header().lines()[1].clone();
        // No motion layer named (or `hold`): no diversions in the header.
        assert_eq!(replay_at(&t, 1).scene().header().diversions, None);
        assert!(!line(&t).contains("diversions"), "{}", line(&t));
        t.info = Some(info(Some("pibt"), None));
        assert_eq!(replay_at(&t, 1).scene().header().diversions, Some(1));
        assert!(
            line(&t).contains("safety waits 0  ·  diversions 1  ·  arrived"),
            "{}",
            line(&t)
        );
        assert_eq!(replay_at(&t, 0).scene().header().diversions, Some(0));
        t.info.as_mut().expect("info").motion = Some("hold".into());
        assert!(!line(&t).contains("diversions"));
    }

    #[test]
    fn the_header_counts_tasks_instead_of_arrivals() {
        let t = lifelong_small();
        let h = replay_at(&t, 1).scene().header();
        assert_eq!(h.tasks, Some(TaskCount { total: 2, now: 2 }));
        assert_eq!(h.arrived, 2);
        assert!(h.lines()[1].ends_with("safety waits 0  ·  tasks done 2 (+2)"));
        let h = replay_at(&t, 2).scene().header();
        assert_eq!(h.tasks, Some(TaskCount { total: 3, now: 1 }));
        assert!(
            h.lines()[1].ends_with("tasks done 3 (+1)"),
            "{}",
            h.lines()[1]
        );
        let h = replay_at(&t, 0).scene().header();
        assert!(h.lines()[1].ends_with("tasks done 0 (+0)"));
        // A lifelong run that has not finished a task yet still counts (from its info).
        let mut none = small();
        none.info = Some(info(None, Some("lifelong")));
        let h = replay_at(&none, 2).scene().header();
        assert_eq!(h.tasks, Some(TaskCount { total: 0, now: 0 }));
        // A once-run keeps its arrivals.
        let t = small();
        let h = replay_at(&t, 2).scene().header();
        assert_eq!(h.tasks, None);
        assert!(h.lines()[1].ends_with("arrived 0 / 2"), "{}", h.lines()[1]);
    }

    #[test]
    fn trail_is_cut_to_its_length() {
        let t = small();
        let r = replay_at(&t, 2);
        let s = r.scene();
        assert_eq!(s.trail(0, None), vec![[0, 0], [1, 0], [2, 0]]);
        assert_eq!(s.trail(0, Some(1)), vec![[1, 0], [2, 0]]);
    }
}
