//! What a run measures, per step and in total.
//!
//! Counts ([`StepMetrics`], [`RunMetrics`]) are exact and part of a run's deterministic
//! output: the same seed and settings give the same counts. Timings ([`Timings`]) differ from
//! run to run and are kept apart, so that determinism checks can leave them out.

use serde::{Deserialize, Serialize};

/// Number of ranks r tracked for the realised share p_r of predicted collisions (stage 1).
pub const RANKS: usize = 8;

/// Number of bins of the time to collision τ in [`PremiseCounts`]: τ = 1, 2, 3–4, 5–8, …,
/// 65–128 and > 128 steps (powers of two; [`ttc_bin`]).
pub const TTC_BINS: usize = 9;

/// The bin of a time to collision τ ≥ 1 (steps from a prediction's first sighting to the
/// collision's time): 0 for τ = 1, then b for 2^(b−1) < τ ≤ 2^b, the last bin open above.
pub fn ttc_bin(ttc: u32) -> usize {
    if ttc > 1 << (TTC_BINS - 2) {
        return TTC_BINS - 1;
    }
    ttc.max(1).next_power_of_two().trailing_zeros() as usize
}

/// The times to collision of bin `bin`, `(from, to)` inclusive (`to = None`: open above).
pub fn ttc_bin_range(bin: usize) -> (u32, Option<u32>) {
    match bin {
        0 => (1, Some(1)),
        b if b + 1 >= TTC_BINS => ((1 << (TTC_BINS - 2)) + 1, None),
        b => ((1 << (b - 1)) + 1, Some(1 << b)),
    }
}

/// Stage 1's test of the paper's premise: the predictions (each counted once per robot, at
/// its first sighting, as [`RunMetrics::rank_predicted`]) by their time to collision τ, and by
/// rank within robots of equal prediction count (so that crowding is held fixed), with how
/// many of them happened when their time came.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PremiseCounts {
    /// Per bin of τ ([`ttc_bin`]): predictions.
    pub ttc_predicted: [u64; TTC_BINS],
    /// Per bin of τ: of those, the ones that happened.
    pub ttc_realized: [u64; TTC_BINS],
    /// Per rank r = 1…[`RANKS`] (index r − 1): Σ τ of its predictions (their mean τ is this
    /// over [`RunMetrics::rank_predicted`]).
    pub rank_ttc_sum: [u64; RANKS],
    /// Per count k and rank r ≤ k (`[k − 1][r − 1]`): predictions at rank r of a robot with k
    /// known predictions at that step (the last row: [`RANKS`] or more).
    pub crowd_predicted: [[u64; RANKS]; RANKS],
    /// Per count and rank: of those, the ones that happened.
    pub crowd_realized: [[u64; RANKS]; RANKS],
}

impl PremiseCounts {
    /// No prediction.
    pub const EMPTY: PremiseCounts = PremiseCounts {
        ttc_predicted: [0; TTC_BINS],
        ttc_realized: [0; TTC_BINS],
        rank_ttc_sum: [0; RANKS],
        crowd_predicted: [[0; RANKS]; RANKS],
        crowd_realized: [[0; RANKS]; RANKS],
    };
}

/// The measures of one step t.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StepMetrics {
    /// The step number t.
    pub t: u32,
    /// Obstacles that changed (cells that became obstacles).
    pub changed_obstacles: u32,
    /// ω̂ after this step's analysis, in %.
    pub omega_hat: f64,
    /// Collisions found on the planned paths before avoidance (each pair once).
    pub collisions_found: u32,
    /// Of those, the ones also found at the last step (same pair, cells and time).
    pub collisions_repeated: u32,
    /// Collisions in range that were left unresolved (their resolution failed, or the step's
    /// call budget ran out): the safety check has to catch them.
    pub collisions_unresolved: u32,
    /// cs: calls of the collision avoidance function.
    pub cs: u32,
    /// cf: calls of the collision search function.
    pub cf: u32,
    /// Slots overdrawn by this step's resolutions: a robot party to a resolution that already
    /// held ρ resolutions at or before its time (possible only under the range rule
    /// `either`; always 0 under `both`, the paper's).
    #[serde(default)]
    pub overdrawn: u32,
    /// Robots that replanned because their path was blocked.
    pub replans: u32,
    /// Robots with no path to their target (waiting and retrying).
    pub no_path: u32,
    /// Robots held back: by the motion-control safety check (`hold`), or stopped on their
    /// cells by the motion layer while their paths moved on (`pibt`, `lacam`).
    pub safety_waits: u32,
    /// Robots the motion layer (`pibt`, `lacam`) moved to another cell than their path's next
    /// one (each then gets a new path from there); always 0 under `hold`.
    #[serde(default)]
    pub diversions: u32,
    /// Robots that reached their target at this step.
    pub arrivals: u32,
    /// Robots on their target after this step.
    pub arrived: u32,
    /// Robots that moved (did not wait) at this step.
    pub moves: u32,
    /// Collisions in the executed motion (must be 0 with resolution on).
    pub executed_collisions: u32,
    /// Surprises: robots whose next cell turned out to be an obstacle they did not know of
    /// (the move is refused; the robot waits and replans). Always 0 with global knowledge.
    pub surprises: u32,
    /// With lifelong tasks: the robots that finished a task at this step and got the next
    /// one (the step's throughput; 0 with `tasks = "once"`).
    #[serde(default)]
    pub tasks_finished: u32,
    /// With `moves = "turn"`: the robots that turned in place at this step (a move their
    /// heading did not allow became a turn towards it, or a wait a turn towards the path's
    /// next cell); written only when not 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub turns: u32,
}

/// The totals of one run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunMetrics {
    /// Number of robots n.
    pub robots: u32,
    /// Steps simulated.
    pub steps: u32,
    /// Σ cs: calls of the collision avoidance function.
    pub cs: u64,
    /// Σ cf: calls of the collision search function.
    pub cf: u64,
    /// Σ collisions found before avoidance.
    pub collisions_found: u64,
    /// Σ repeated collisions.
    pub collisions_repeated: u64,
    /// Σ collisions in range left unresolved.
    pub collisions_unresolved: u64,
    /// Successful resolutions by a detour inside the collision area.
    pub detours: u64,
    /// Successful resolutions by a full space-time replan.
    pub space_time_replans: u64,
    /// Calls of the avoidance function that found no resolution.
    pub failed_resolutions: u64,
    /// Σ slots overdrawn (see [`StepMetrics::overdrawn`]; 0 under the range rule `both`).
    #[serde(default)]
    pub overdrawn: u64,
    /// Σ replans because a path was blocked.
    pub replans: u64,
    /// Σ robot-steps with no path to the target.
    pub no_path: u64,
    /// Σ safety waits.
    pub safety_waits: u64,
    /// Σ diversions (see [`StepMetrics::diversions`]); written only when not 0, so that the
    /// outputs of `hold` stay as they were.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub diversions: u64,
    /// Σ collisions in the executed motion (must be 0 with resolution on).
    pub executed_collisions: u64,
    /// Σ surprises (moves refused by an obstacle the robot did not know of); written only
    /// when not 0, so that outputs with global knowledge stay as they were.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub surprises: u64,
    /// Σ turns in place (see [`StepMetrics::turns`]); written only when not 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub turns: u64,
    /// Robots on their target at the end.
    pub arrived: u32,
    /// arrived / robots.
    pub arrival_rate: f64,
    /// The step after which every robot stayed on its target, if all arrived.
    pub makespan: Option<u32>,
    /// Σ over robots of the moves executed (waits excluded).
    pub sum_of_path_lengths: u64,
    /// Σ over robots of the time of its last arrival at its target (the step limit for a
    /// robot not on its target at the end).
    pub sum_of_costs: u64,
    /// Robots not on their target at the end.
    pub not_arrived: Vec<u32>,
    /// Stage 1: predictions of collisions at rank r = 1… (index r − 1) on a robot's path,
    /// each counted once, at the step it was first seen (one trial per prediction and robot).
    pub rank_predicted: [u64; RANKS],
    /// Stage 1: of those, the ones that happened in the executed motion when their time came.
    pub rank_realized: [u64; RANKS],
    /// Stage 1: the same predictions by time to collision, and by rank within equal counts
    /// (`None` until the first prediction: written only in stage 1, where there are
    /// predictions; boxed, as the other runs of a study have none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub premise: Option<Box<PremiseCounts>>,
    /// With lifelong tasks: the tasks finished (a robot reached its target and got the next).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub tasks_finished: u64,
    /// With lifelong tasks: the throughput, tasks finished per step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub throughput: Option<f64>,
    /// With lifelong tasks: the bound n / d̄ on the throughput, d̄ the mean length of the
    /// tasks' first shortest paths (`None` before any task's path is known).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub throughput_bound: Option<f64>,
    /// With `motion = "lacam"`: the searches over joint configurations run (the crowd had
    /// stalled), and the ones that found a plan.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub lacam_searches: u64,
    /// With `motion = "lacam"`: the searches that found a plan (it became the paths).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub lacam_plans: u64,
    /// With `motion = "joint"`: robots planned again at a step (repairs of the kept plan).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub joint_repairs: u64,
    /// With `motion = "joint"`: the repairs that rejoined the robot's old path past the
    /// plan's window (on a map large beside the window; the others planned the whole way).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub joint_rejoined: u64,
    /// With `initial_plan = "joint"` or `"rehearsed"`: what the joint initial plan did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_plan: Option<crate::joint_plan::JointPlanReport>,
}

impl RunMetrics {
    /// Stage 1's counts of the premise ([`PremiseCounts::EMPTY`] without a prediction).
    pub fn premise(&self) -> &PremiseCounts {
        self.premise.as_deref().unwrap_or(&PremiseCounts::EMPTY)
    }

    /// p_r: the realised share of predicted collisions at rank r (1-based); `None` with no
    /// prediction at that rank.
    pub fn realized_share(&self, rank: usize) -> Option<f64> {
        let (p, r) = (self.rank_predicted[rank - 1], self.rank_realized[rank - 1]);
        (p > 0).then(|| r as f64 / p as f64)
    }

    /// Add one step's counts.
    pub fn add_step(&mut self, s: &StepMetrics) {
        self.steps += 1;
        self.cs += u64::from(s.cs);
        self.cf += u64::from(s.cf);
        self.overdrawn += u64::from(s.overdrawn);
        self.collisions_found += u64::from(s.collisions_found);
        self.collisions_repeated += u64::from(s.collisions_repeated);
        self.collisions_unresolved += u64::from(s.collisions_unresolved);
        self.replans += u64::from(s.replans);
        self.no_path += u64::from(s.no_path);
        self.safety_waits += u64::from(s.safety_waits);
        self.diversions += u64::from(s.diversions);
        self.executed_collisions += u64::from(s.executed_collisions);
        self.surprises += u64::from(s.surprises);
        self.turns += u64::from(s.turns);
        self.tasks_finished += u64::from(s.tasks_finished);
        self.sum_of_path_lengths += u64::from(s.moves);
    }
}

/// Whether a count is 0 (for `skip_serializing_if`).
pub(crate) fn is_zero<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

fn is_zero_seconds(v: &f64) -> bool {
    *v == 0.0
}

/// Wall-clock time spent in the parts of a run, in seconds (not deterministic).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    /// In the environment change (step 1: the obstacles that move, with `keep_connected` the
    /// test that no change cuts the map apart).
    #[serde(default)]
    pub environment_seconds: f64,
    /// With `initial_plan = "joint"` or `"rehearsed"`: in the joint initial plan (before the
    /// first step; with `"rehearsed"`, the rehearsal included).
    #[serde(default, skip_serializing_if = "is_zero_seconds")]
    pub joint_plan_seconds: f64,
    /// With `motion = "joint"`: to the first plan, before its refinement (the time to a first
    /// solution, where the first plan brings every robot home).
    #[serde(default, skip_serializing_if = "is_zero_seconds")]
    pub first_plan_seconds: f64,
    /// In the collision search function.
    pub search_seconds: f64,
    /// In the collision avoidance function.
    pub avoidance_seconds: f64,
    /// In trajectory planning (replans).
    pub planning_seconds: f64,
    /// The whole run.
    pub total_seconds: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn totals_add_up_steps() {
        let mut run = RunMetrics::default();
        let s = StepMetrics {
            cs: 2,
            cf: 3,
            moves: 4,
            safety_waits: 1,
            ..StepMetrics::default()
        };
        run.add_step(&s);
        run.add_step(&s);
        assert_eq!(
            (
                run.steps,
                run.cs,
                run.cf,
                run.sum_of_path_lengths,
                run.safety_waits
            ),
            (2, 4, 6, 8, 2)
        );
    }

    #[test]
    fn realized_share_is_a_ratio() {
        let mut run = RunMetrics::default();
        run.rank_predicted[0] = 4;
        run.rank_realized[0] = 1;
        assert_eq!(run.realized_share(1), Some(0.25));
        assert_eq!(run.realized_share(2), None);
    }

    #[test]
    fn ttc_bins_cover_every_time_once() {
        for ttc in 1..=400u32 {
            let bin = ttc_bin(ttc);
            let (from, to) = ttc_bin_range(bin);
            assert!(
                from <= ttc && to.is_none_or(|to| ttc <= to),
                "{ttc} in bin {bin}"
            );
        }
        assert_eq!(
            (ttc_bin(1), ttc_bin(2), ttc_bin(3), ttc_bin(4), ttc_bin(5)),
            (0, 1, 2, 2, 3)
        );
        assert_eq!(ttc_bin(u32::MAX), TTC_BINS - 1);
        for bin in 1..TTC_BINS {
            assert_eq!(ttc_bin_range(bin).0, ttc_bin_range(bin - 1).1.unwrap() + 1);
        }
    }
}
