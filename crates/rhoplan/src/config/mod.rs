//! The settings of one simulation: the scenario of the paper's Table I and every modelling
//! choice of the model (`docs/model.md`) the paper leaves open.
//!
//! Two forms: [`Settings`], the flat keys that a config file, the command line and Python
//! write (one per parameter, each with its default: the paper's scenario, 50×50, 20 robots,
//! α = 25 %, 150 steps, at ω = 5 % with the adaptive policy; unknown keys are an error), and
//! [`Config`], the same settings by the stage of the step that reads them, which a simulation
//! runs on. [`Settings::resolve`] turns the one into the other and lists the keys without
//! effect ([`Moot`]).

mod effect;
mod stages;
pub use effect::Moot;
pub use stages::{
    AnalysisSettings, AvoidanceSettings, Config, EnvironmentSettings, FirstPlan, JointSettings,
    JointWindow, LimitedView, MotionSettings, ObstacleChange, Perception, PlanningSettings,
    RangeSettings, Refinement, Replan, ReplanSettings, Resolved, ScenarioSettings, SearchSettings,
};

use serde::{Deserialize, Serialize};

use crate::avoidance::YieldRule;
use crate::belief::{Radius, UnseenCells};
use crate::distribution::Assignment;
use crate::environment::ChangeMode;
use crate::map::DEFAULT_MAX_CELLS;
use crate::motion::joint::PlanWindow;
use crate::motion::{Following, Motion};
use crate::planning::PlannerKind;
use crate::range::{RangePolicy, RangeRule, RangeTable};
use crate::repair::Replanning;
use crate::tasks::Tasks;
use crate::turning::Moves;

/// The settings of one simulation as flat keys ([`Config`] holds them by stage).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// Map width W of a generated map (ignored when a map is given).
    pub width: u32,
    /// Map height H of a generated map (ignored when a map is given).
    pub height: u32,
    /// Number of robots n.
    pub robots: usize,
    /// α: obstacle share of all cells of a generated map, in % (0 ≤ α < 100).
    pub obstacle_share: f64,
    /// ω: rate of map change, in % of the dynamic obstacles changed per step (0–100).
    pub change_rate: f64,
    /// How a changed obstacle changes: `move`, `teleport` or `mixed`.
    pub change_mode: ChangeMode,
    /// A changed obstacle never takes a cell that would cut the passable cells apart (beyond
    /// the paper, whose obstacles move anywhere free): every target stays reachable, however
    /// long the obstacles move. See [`crate::environment`].
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub keep_connected: bool,
    /// Share of a map's obstacles that are dynamic, in % (the rest are static walls). The
    /// paper's obstacles are all dynamic (100); for a benchmark map, a smaller share keeps its
    /// walls in place. The dynamic ones are drawn from the map stream.
    pub dynamic_share: f64,
    /// Number of simulation steps (cycles).
    pub steps: u32,
    /// The master seed: map, dynamics and assignment draw from separate streams of it.
    pub seed: u64,
    /// The range policy ρ.
    pub policy: RangePolicy,
    /// Which robots' ranges a collision must lie in to be resolved: `both` (the paper's: a
    /// resolution takes a slot of each of its two robots, so none holds more than ρ) or
    /// `either` (the looser reading, for comparison).
    pub range_rule: RangeRule,
    /// When a robot replans, its resolutions are void and its slots free; its partners keep
    /// their slots of those resolutions until time passes them (`false`, the model's reading:
    /// a slot comes free when time passes it) or free them at once (`true`).
    pub free_partner_slots: bool,
    /// ω̂ → ρ for the adaptive policy (default: the paper's Table II).
    pub range_table: RangeTable,
    /// ω̂ → W for the adaptive time window.
    pub window_table: RangeTable,
    /// Number of steps in the sliding window of the ω̂ estimate.
    pub estimate_window: usize,
    /// The trajectory planner: `bfs` (the paper's) or `astar`.
    pub planner: PlannerKind,
    /// How a robot whose path a new obstacle blocks gets a new one: `full` (a full search to
    /// its target, the paper's) or `repair` (local repair around the blocked cells, for large
    /// maps; see [`crate::repair`]).
    pub replanning: Replanning,
    /// With `replanning = "repair"`: how many steps later than on its last fully planned path a
    /// repaired path may arrive; a repair that would arrive later gives way to a full search.
    pub repair_slack: u32,
    /// Replan only for obstacles on the next `replan_horizon` steps of a path (the path's
    /// stretch beyond may cross obstacles, which often move away before the robot comes);
    /// unset, the paper's rule: any obstacle anywhere on the remaining path. Global
    /// visibility only (with a limited one, a robot replans on what its belief shows).
    pub replan_horizon: Option<u32>,
    /// Search collisions only as far ahead as the range reaches (the end of its time window),
    /// not on the whole paths: the robots move exactly as with the whole search, and the
    /// collisions found (in metrics and traces) are those up to the window's end. Time-window
    /// policies only; for large groups, whose collisions on whole paths grow as n².
    pub bounded_search: bool,
    /// With `bounded_search`, a motion layer (`pibt`, `lacam`) and `replan_horizon` (or a
    /// limited visibility): the space-time index holds the paths' next `index_horizon` steps
    /// only (and always past the window the bounded search covers), and learns a step more of
    /// every path at each step. A path's change then touches that many index entries at most,
    /// not its whole remaining length; detours and space-time replans see no reservation
    /// beyond the horizon (a collision there is found when the window reaches it, and the
    /// motion layer keeps the executed motion collision-free). Without those three settings
    /// it has no effect ([`Settings::index_horizon_in_effect`]). Unset or 0: the whole paths
    /// (0 turns off the horizon `--profile scale` sets).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub index_horizon: Option<u32>,
    /// Target distribution: `random` (the paper's), `optimal` (min sum of distances) or
    /// `in-order` (robot k gets target k, as a scenario file pairs them). Unset: `in-order`
    /// when the scenario fixes the pairs, `random` otherwise.
    pub assignment: Option<Assignment>,
    /// Who yields in a collision: `cheaper` (the cheaper detour; ties to the higher index) or
    /// `priority` (the higher index first).
    pub yield_rule: YieldRule,
    /// First radius r of the collision area A_r (Chebyshev, in cells).
    pub area_radius: u32,
    /// Largest radius the area may grow to before a full space-time replan.
    pub max_area_radius: u32,
    /// The avoidance function's last escalation: where no detour up to `max_area_radius`
    /// exists, a full space-time replan of the yielding robot to its target (`true`, the
    /// default). `false` leaves such a collision unresolved at this step, to the motion layer
    /// (with `pibt`, the robot in the way moves elsewhere): far less work in dense crowds.
    #[serde(skip_serializing_if = "is_true")]
    pub space_time_replan: bool,
    /// Collision avoidance and the motion-control safety check on (`true`), or off for the
    /// paper's stage 1, where robots follow their paths through each other and collisions are
    /// only observed.
    pub resolution: bool,
    /// The motion layer: `hold` (the paper's safety check holds a robot whose move would
    /// collide) or `pibt` (priority inheritance with backtracking moves the robot in the way
    /// elsewhere; [`crate::motion::pibt`]). Needs `resolution` on.
    #[serde(skip_serializing_if = "Motion::is_hold")]
    pub motion: Motion,
    /// With `motion = "pibt"` or `"lacam"`: which cells a robot may move into that another
    /// robot leaves at the same step: `any` (the paper's model), `index_order` (only a lower
    /// index's, as if the robots moved one by one in index order: POGEMA's `priority`) or
    /// `never` (POGEMA's `block_both`); [`Following`].
    #[serde(skip_serializing_if = "Following::is_any")]
    pub following: Following,
    /// What a robot does once it reaches its target: `once` (it stays, the paper's) or
    /// `lifelong` (it gets the next task at once; [`crate::tasks`]).
    #[serde(skip_serializing_if = "Tasks::is_once")]
    pub tasks: Tasks,
    /// How the robots' first paths are planned: `independent` (each alone on the map, the
    /// paper's), `joint` (together in space-time so that they never meet: prioritized
    /// planning, LaCAM's search where that leaves robots out, then `refine_rounds` rounds of
    /// large-neighbourhood refinement; [`crate::joint_plan`]) or `rehearsed` (the run
    /// rehearsed by the online layers on the map at t = 0, then refined the same way;
    /// [`InitialPlan::Rehearsed`]). Global visibility only.
    #[serde(skip_serializing_if = "InitialPlan::is_independent")]
    pub initial_plan: InitialPlan,
    /// With `initial_plan = "joint"` or `"rehearsed"`, or `motion = "joint"` (its first
    /// plan): the rounds of refinement (0: none), at most [`MAX_REFINE_ROUNDS`].
    #[serde(skip_serializing_if = "is_default_refine")]
    pub refine_rounds: u32,
    /// With `motion = "joint"`: the window W of the joint plan, the steps ahead that it keeps
    /// free of conflicts: `adaptive` (the default: `plan_window_table` at ω̂),
    /// `adaptive:oracle` (at the configured ω), `whole` (the whole plan) or a number of steps.
    #[serde(default, skip_serializing_if = "PlanWindow::is_default")]
    pub plan_window: PlanWindow,
    /// ω̂ → W for `plan_window = "adaptive"`, in steps; a value of 1000000 (the longest run)
    /// is the whole plan. Default: ω̂ ≤ 0.02 → whole, ≤ 0.7 → 64, ≤ 2.5 → 32, ≤ 7.5 → 16,
    /// above → 8.
    #[serde(skip_serializing_if = "is_default_plan_table")]
    pub plan_window_table: RangeTable,
    /// With `motion = "joint"`: the refinement's work at each step, in SIPP states expanded
    /// (0: no refinement after the first plan), at most [`MAX_REFINE_WORK`]. Reproducible: the
    /// same on every machine.
    #[serde(skip_serializing_if = "is_default_refine_work")]
    pub refine_work: u64,
    /// With `motion = "joint"`: instead of `refine_work`, the milliseconds each step's
    /// refinement may take (0 to 60000; unset: the work budget). Not reproducible: how much
    /// is refined depends on the machine and its load.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refine_ms: Option<f64>,
    /// With `motion = "joint"` on a map that changes: measure distances on the map of the
    /// cells ever seen free, so that a way a moving obstacle blocks for now still counts,
    /// and weigh waiting for the obstacle to leave (100 / ω̂ steps expected) against the
    /// detour. Off (default): plan on the map as it is.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub wait_for_obstacles: bool,
    /// Record every robot's planned remaining path in the trace (large).
    pub record_plans: bool,
    /// How the robots move: `grid` (the paper's: any of four neighbours each step) or `turn`
    /// (robots that face a heading and turn in place, MAPF_T: forward, a 90° turn or a wait
    /// each step; every robot starts facing east). See [`crate::turning`].
    #[serde(skip_serializing_if = "Moves::is_grid")]
    pub moves: Moves,
    /// Largest map accepted, in cells; checked before allocation.
    pub max_cells: u64,
    /// Calls of the avoidance function allowed per step, as a multiple of the robot count
    /// (bounds the work of a step; what is left goes to the motion-control safety check).
    pub max_calls_per_robot: u32,
    /// Visibility radius R_v, in cells (Euclidean), or `global` (the default: every robot sees
    /// the whole map and every robot, as the paper's 80 cells do on its 50×50 map). Limited,
    /// each robot plans on its own belief of the map ([`crate::belief`]).
    #[serde(skip_serializing_if = "Radius::is_global")]
    pub visibility: Radius,
    /// Communication radius R_c, in cells (Euclidean), or `global` (the default): robots
    /// within it, and transitively their group, share beliefs and paths. It matters only
    /// with a limited visibility.
    #[serde(skip_serializing_if = "Radius::is_global")]
    pub communication: Radius,
    /// What a robot believes of a cell it never saw: `initial` (as at t = 0, the default) or
    /// `free`.
    #[serde(skip_serializing_if = "UnseenCells::is_initial")]
    pub unseen_cells: UnseenCells,
    /// Record each robot's group and the cells it saw in the trace (limited visibility only).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub record_views: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            width: 50,
            height: 50,
            robots: 20,
            obstacle_share: 25.0,
            change_rate: 5.0,
            change_mode: ChangeMode::Move,
            keep_connected: false,
            dynamic_share: 100.0,
            steps: 150,
            seed: 1,
            policy: RangePolicy::default(),
            range_rule: RangeRule::Both,
            free_partner_slots: false,
            range_table: RangeTable::paper(),
            window_table: RangeTable::default_window(),
            estimate_window: 20,
            planner: PlannerKind::Bfs,
            replanning: Replanning::Full,
            repair_slack: 8,
            replan_horizon: None,
            bounded_search: false,
            index_horizon: None,
            assignment: None,
            yield_rule: YieldRule::Cheaper,
            area_radius: 1,
            max_area_radius: 3,
            space_time_replan: true,
            resolution: true,
            motion: Motion::Hold,
            following: Following::Any,
            tasks: Tasks::Once,
            initial_plan: InitialPlan::Independent,
            refine_rounds: DEFAULT_REFINE_ROUNDS,
            plan_window: PlanWindow::default(),
            plan_window_table: crate::motion::joint::default_window_table(),
            refine_work: DEFAULT_REFINE_WORK,
            refine_ms: None,
            wait_for_obstacles: false,
            record_plans: false,
            moves: Moves::Grid,
            max_cells: DEFAULT_MAX_CELLS,
            max_calls_per_robot: 8,
            visibility: Radius::Global,
            communication: Radius::Global,
            unseen_cells: UnseenCells::Initial,
            record_views: false,
        }
    }
}

/// How the robots' first paths are planned ([`Settings::initial_plan`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InitialPlan {
    /// Each robot alone on the map, by the trajectory planner (the paper's).
    #[default]
    Independent,
    /// Together in space-time, so that the paths never meet ([`crate::joint_plan`]):
    /// prioritized planning, LaCAM's search where that leaves robots out, then refinement.
    Joint,
    /// Together in space-time as well, from another first solution: the run rehearsed by the
    /// online layers on the map as it is at t = 0 (no change, the other settings the run's),
    /// its executed motion cut at each robot's last arrival, then refined as `Joint` refines
    /// ([`crate::joint_plan::refine_joint_plan`]). For crowds too large for prioritized
    /// planning; robots the rehearsal does not bring home keep their independent paths.
    Rehearsed,
}

impl InitialPlan {
    /// Whether it is the paper's (for `skip_serializing_if`).
    pub fn is_independent(&self) -> bool {
        *self == Self::Independent
    }

    /// Whether the first paths are a joint plan (`Joint` or `Rehearsed`).
    pub fn is_joint(&self) -> bool {
        !self.is_independent()
    }

    /// Its name in configs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Independent => "independent",
            Self::Joint => "joint",
            Self::Rehearsed => "rehearsed",
        }
    }
}

/// The default of [`Settings::refine_rounds`].
pub const DEFAULT_REFINE_ROUNDS: u32 = 2000;

/// Upper bound on [`Settings::refine_rounds`] (a round takes about a millisecond on a few
/// hundred robots, so a million is a quarter of an hour or more).
pub const MAX_REFINE_ROUNDS: u32 = 1_000_000;

fn is_default_refine(v: &u32) -> bool {
    *v == DEFAULT_REFINE_ROUNDS
}

/// The default of [`Settings::refine_work`]: SIPP states a step (a few milliseconds).
pub const DEFAULT_REFINE_WORK: u64 = 10_000;

/// Upper bound on [`Settings::refine_work`].
pub const MAX_REFINE_WORK: u64 = 1_000_000_000;

fn is_default_refine_work(v: &u64) -> bool {
    *v == DEFAULT_REFINE_WORK
}

fn is_default_plan_table(t: &RangeTable) -> bool {
    *t == crate::motion::joint::default_window_table()
}

/// A setting out of its range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct ConfigError {
    /// The config key at fault.
    pub key: &'static str,
    /// What is wrong with its value.
    pub message: String,
}

/// Upper bound on `steps` (a run records per-step metrics).
pub const MAX_STEPS: u32 = 1_000_000;
/// Upper bound on the area radii.
pub const MAX_AREA_RADIUS: u32 = 16;

impl Settings {
    /// Check every value against its range.
    ///
    /// # Errors
    /// The first [`ConfigError`] found, naming the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let err = |key: &'static str, message: String| Err(ConfigError { key, message });
        let pct = |v: f64| v.is_finite() && (0.0..=100.0).contains(&v);
        if self.width == 0 || self.height == 0 {
            return err(
                "width/height",
                format!(
                    "the map must be at least 1×1, not {}×{}",
                    self.width, self.height
                ),
            );
        }
        // The size of a generated map is checked against `max_cells` when it is made
        // (`map::generate`), not here: a map read from a file ignores width and height.
        if self.robots == 0 {
            return err("robots", "at least one robot is needed".into());
        }
        if self.robots as u64 > self.max_cells {
            return err(
                "robots",
                format!(
                    "{} robots cannot fit on a map of at most {} cells (max_cells)",
                    self.robots, self.max_cells
                ),
            );
        }
        if !pct(self.obstacle_share) || self.obstacle_share >= 100.0 {
            return err(
                "obstacle_share",
                format!(
                    "{} is not a share in % from 0 up to (not including) 100",
                    self.obstacle_share
                ),
            );
        }
        if !pct(self.change_rate) {
            return err(
                "change_rate",
                format!("{} is not a rate in % from 0 to 100", self.change_rate),
            );
        }
        if !pct(self.dynamic_share) {
            return err(
                "dynamic_share",
                format!("{} is not a share in % from 0 to 100", self.dynamic_share),
            );
        }
        if self.steps == 0 || self.steps > MAX_STEPS {
            return err(
                "steps",
                format!("{} is not from 1 to {MAX_STEPS}", self.steps),
            );
        }
        if self.estimate_window == 0 || self.estimate_window > 100_000 {
            return err(
                "estimate_window",
                format!("{} is not from 1 to 100000", self.estimate_window),
            );
        }
        if self.area_radius == 0 || self.area_radius > MAX_AREA_RADIUS {
            return err(
                "area_radius",
                format!("{} is not from 1 to {MAX_AREA_RADIUS}", self.area_radius),
            );
        }
        if self.max_area_radius < self.area_radius || self.max_area_radius > MAX_AREA_RADIUS {
            return err(
                "max_area_radius",
                format!(
                    "{} is not from area_radius ({}) to {MAX_AREA_RADIUS}",
                    self.max_area_radius, self.area_radius
                ),
            );
        }
        if self.replan_horizon == Some(0) {
            return err(
                "replan_horizon",
                "must be at least 1 (leave it unset for the whole path)".into(),
            );
        }
        if self.bounded_search_in_effect() && !(self.resolution && self.policy.is_window()) {
            return err(
                "bounded_search",
                format!(
                    "needs a time-window policy (window:W or window:adaptive) and collision \
                     avoidance on, not {}{}",
                    self.policy,
                    if self.resolution {
                        ""
                    } else {
                        " without avoidance"
                    }
                ),
            );
        }
        if self.motion.uses_pibt() && !self.resolution {
            return err(
                "motion",
                "pibt, lacam and joint need collision avoidance on (resolution = true): without \
                 it robots pass through each other (the paper's stage 1)"
                    .into(),
            );
        }
        if !self.following.is_any() && !matches!(self.motion, Motion::Pibt | Motion::Lacam) {
            return err(
                "following",
                format!(
                    "{} needs the motion layer pibt or lacam (motion = {} moves robots \
                     together into the cells others leave)",
                    self.following.name(),
                    self.motion.name()
                ),
            );
        }
        if self.refine_rounds > MAX_REFINE_ROUNDS {
            return err(
                "refine_rounds",
                format!(
                    "{} is not from 0 to {MAX_REFINE_ROUNDS}",
                    self.refine_rounds
                ),
            );
        }
        if self.refine_work > MAX_REFINE_WORK {
            return err(
                "refine_work",
                format!("{} is not from 0 to {MAX_REFINE_WORK}", self.refine_work),
            );
        }
        if let Some(ms) = self.refine_ms {
            if !(ms.is_finite() && (0.0..=60_000.0).contains(&ms)) {
                return err(
                    "refine_ms",
                    format!("{ms} is not a number of milliseconds from 0 to 60000"),
                );
            }
        }
        if self.motion == Motion::Joint && self.initial_plan.is_joint() {
            return err(
                "initial_plan",
                format!(
                    "{} does not go with motion = joint, which makes its own first plan \
                     together (leave initial_plan out)",
                    self.initial_plan.name()
                ),
            );
        }
        if self.motion == Motion::Joint && self.limited_knowledge() {
            return err(
                "motion",
                "joint needs a global visibility: the joint plan is made on the whole map, \
                 which robots with a limited visibility do not know"
                    .into(),
            );
        }
        if self.initial_plan.is_joint() && self.limited_knowledge() {
            return err(
                "initial_plan",
                format!(
                    "{} needs a global visibility: a joint plan is made on the whole map, \
                     which robots with a limited visibility do not know",
                    self.initial_plan.name()
                ),
            );
        }
        if self.max_calls_per_robot == 0 {
            return err("max_calls_per_robot", "must be at least 1".into());
        }
        for (key, r) in [
            ("visibility", self.visibility),
            ("communication", self.communication),
        ] {
            if let Radius::Cells(v) = r {
                if !(v.is_finite() && v >= 0.0) {
                    return err(
                        key,
                        format!("{v} is not a radius in cells ≥ 0 (or \"global\")"),
                    );
                }
            }
        }
        Ok(())
    }

    /// Whether the robots' knowledge is limited (a limited visibility radius): then each one
    /// plans on its own belief of the map ([`crate::belief`]).
    pub fn limited_knowledge(&self) -> bool {
        !self.visibility.is_global()
    }

    /// The index horizon the simulation uses: `index_horizon` where the collision search is
    /// bounded, a motion layer keeps the executed motion collision-free and obstacles are
    /// looked up on the paths themselves (a replanning horizon or a limited visibility), not
    /// through the index; else `None` (the whole paths are indexed).
    pub fn index_horizon_in_effect(&self) -> Option<u32> {
        self.index_horizon
            .filter(|&h| self.index_horizon_applies() && h > 0)
    }

    /// Whether the collision search is bounded by the time window: `bounded_search`, where
    /// collisions are resolved (in the run, or in a rehearsed first plan). In the paper's
    /// stage 1 (no resolution) there is no range to bound it by, and it has no effect.
    pub fn bounded_search_in_effect(&self) -> bool {
        self.bounded_search && (self.resolution || self.initial_plan == InitialPlan::Rehearsed)
    }

    /// Whether an index horizon can take effect with the other settings (0, the whole paths,
    /// included): the search bounded, a motion layer, and obstacles looked up on the paths.
    pub fn index_horizon_applies(&self) -> bool {
        self.bounded_search_in_effect()
            && self.motion.uses_pibt()
            && (self.replan_horizon.is_some()
                || self.limited_knowledge()
                || self.motion == Motion::Joint)
    }
}

/// A named set of settings, applied over a config before its own flags (`--profile`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// The defaults: the paper's Table I rules (breadth-first search, the adaptive range,
    /// whole-path replanning and collision search, the safety check holding robots).
    #[default]
    Paper,
    /// What a big map and a dense crowd want: the motion layer `joint` ([`Motion::Joint`]: a
    /// joint plan free of conflicts over a window, repaired, refined and completed online;
    /// [`crate::motion::joint`]), the adaptive time window (`window:adaptive`) with the
    /// collision search bounded by it, and the space-time index limited to the paths' next
    /// [`Profile::SCALE_INDEX_HORIZON`] steps (`index_horizon`). For the other motion layers
    /// (`--profile scale --motion lacam`, say) it also sets A* ([`PlannerKind::AStar`]),
    /// replanning only for obstacles on the next [`Profile::SCALE_HORIZON`] steps of a path and
    /// by local repair ([`Replanning::Repair`]), which `joint` does not read (it repairs the
    /// paths itself).
    ///
    /// With lifelong tasks ([`Tasks::Lifelong`], set before the profile is
    /// applied) it sets the motion layer `lacam` instead ([`Motion::Lacam`]: PIBT each step,
    /// LaCAM's escape where robots stall), only the next step's collisions to the avoidance
    /// (`window:1`) and replanning on the map only (`space_time_replan = false`): a robot's
    /// next task is known only when it arrives, so a plan kept far ahead is mostly undone, and
    /// the joint plan's whole-path repairs of every new task cost seconds a step in a crowd of
    /// thousands (docs/model.md, "Tasks: once or lifelong").
    Scale,
}

impl Profile {
    /// The replanning horizon of [`Profile::Scale`], in steps.
    pub const SCALE_HORIZON: u32 = 16;

    /// The index horizon of [`Profile::Scale`], in steps.
    pub const SCALE_INDEX_HORIZON: u32 = 32;

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::Scale => "scale",
        }
    }

    /// `config` with this profile's settings (every other setting kept). What
    /// [`Profile::Scale`] sets depends on `config.tasks`: set the tasks first.
    #[must_use]
    pub fn apply(self, config: Settings) -> Settings {
        use crate::range::{OmegaSource, WindowSize};
        match self {
            Self::Paper => config,
            Self::Scale => {
                let lifelong = config.tasks == Tasks::Lifelong;
                Settings {
                    planner: PlannerKind::AStar,
                    policy: RangePolicy::Window(if lifelong {
                        WindowSize::Fixed(1)
                    } else {
                        WindowSize::Adaptive(OmegaSource::Estimated)
                    }),
                    replan_horizon: Some(Self::SCALE_HORIZON),
                    replanning: Replanning::Repair,
                    space_time_replan: config.space_time_replan && !lifelong,
                    bounded_search: true,
                    motion: if lifelong {
                        Motion::Lacam
                    } else {
                        Motion::Joint
                    },
                    index_horizon: Some(Self::SCALE_INDEX_HORIZON),
                    ..config
                }
            }
        }
    }
}

/// Whether a setting is `true` (a config file leaves a key that is `true` by default out).
fn is_true(v: &bool) -> bool {
    *v
}

/// The setting `T` spelled `s` as a config file spells it (its serde name: `astar` for
/// [`PlannerKind::AStar`], `in-order` for [`Assignment::InOrder`], …), or a message naming
/// `what` was asked for and its `options`; the command line and the measurement programs read
/// names with it.
pub fn parse_name<T: for<'de> Deserialize<'de>>(
    s: &str,
    what: &str,
    options: &str,
) -> Result<T, String> {
    T::deserialize(serde::de::value::StrDeserializer::<serde::de::value::Error>::new(s))
        .map_err(|_| format!("unknown {what} '{s}' (expected {options})"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scale_profile_sets_its_seven_settings_and_keeps_the_rest() {
        let base = Settings {
            robots: 300,
            seed: 9,
            ..Settings::default()
        };
        assert_eq!(Profile::Paper.apply(base.clone()), base);
        let scale = Profile::Scale.apply(base.clone());
        assert_eq!(scale.planner, PlannerKind::AStar);
        assert_eq!(scale.policy.to_string(), "window:adaptive");
        assert_eq!(scale.replan_horizon, Some(16));
        assert_eq!(scale.replanning, Replanning::Repair);
        assert!(scale.bounded_search);
        assert_eq!(scale.motion, Motion::Joint);
        assert_eq!(scale.index_horizon, Some(32));
        assert_eq!(scale.index_horizon_in_effect(), Some(32));
        assert_eq!((scale.robots, scale.seed), (300, 9));
        scale.validate().unwrap();
        // Under hold, or without the bounded search, the horizon has no effect.
        let hold = Settings {
            motion: Motion::Hold,
            ..scale.clone()
        };
        assert_eq!(hold.index_horizon_in_effect(), None);
        let whole = Settings {
            bounded_search: false,
            ..scale.clone()
        };
        assert_eq!(whole.index_horizon_in_effect(), None);
        // Under joint the horizon needs no replanning horizon; under lacam it does.
        let no_replan_horizon = Settings {
            replan_horizon: None,
            ..scale.clone()
        };
        assert_eq!(no_replan_horizon.index_horizon_in_effect(), Some(32));
        let lacam = Settings {
            motion: Motion::Lacam,
            ..no_replan_horizon
        };
        assert_eq!(lacam.index_horizon_in_effect(), None);
    }

    #[test]
    fn the_scale_profile_with_lifelong_tasks_runs_the_lacam_layer() {
        let base = Settings {
            tasks: Tasks::Lifelong,
            robots: 300,
            ..Settings::default()
        };
        let scale = Profile::Scale.apply(base.clone());
        assert_eq!(scale.motion, Motion::Lacam);
        assert_eq!(scale.policy.to_string(), "window:1");
        assert!(!scale.space_time_replan);
        assert_eq!(scale.planner, PlannerKind::AStar);
        assert_eq!(scale.replan_horizon, Some(16));
        assert_eq!(scale.index_horizon_in_effect(), Some(32));
        assert_eq!((scale.tasks, scale.robots), (Tasks::Lifelong, 300));
        scale.validate().unwrap();
        // Tasks once keep the file's replanning on the map and in space-time as it was.
        let once = Settings {
            space_time_replan: false,
            ..Settings::default()
        };
        assert!(!Profile::Scale.apply(once).space_time_replan);
        assert!(Profile::Scale.apply(Settings::default()).space_time_replan);
    }

    #[test]
    fn names_parse_as_config_files_spell_them() {
        assert_eq!(
            parse_name::<PlannerKind>("astar", "planner", "bfs or astar"),
            Ok(PlannerKind::AStar)
        );
        assert_eq!(
            parse_name::<Assignment>("in-order", "assignment", "…"),
            Ok(Assignment::InOrder)
        );
        assert_eq!(
            parse_name::<PlannerKind>("dijkstra", "planner", "bfs or astar"),
            Err("unknown planner 'dijkstra' (expected bfs or astar)".to_string())
        );
    }

    #[test]
    fn default_is_the_papers_scenario() {
        let c = Settings::default();
        assert_eq!((c.width, c.height, c.robots, c.steps), (50, 50, 20, 150));
        assert_eq!(c.obstacle_share, 25.0);
        assert_eq!(c.change_rate, 5.0);
        assert_eq!(c.policy.to_string(), "adaptive");
        assert!(c.validate().is_ok());
    }

    #[test]
    fn out_of_range_values_name_their_key() {
        let cases: Vec<(Settings, &str)> = vec![
            (
                Settings {
                    change_rate: 101.0,
                    ..Settings::default()
                },
                "change_rate",
            ),
            (
                Settings {
                    change_rate: -1.0,
                    ..Settings::default()
                },
                "change_rate",
            ),
            (
                Settings {
                    obstacle_share: 100.0,
                    ..Settings::default()
                },
                "obstacle_share",
            ),
            (
                Settings {
                    robots: 0,
                    ..Settings::default()
                },
                "robots",
            ),
            (
                Settings {
                    width: 0,
                    ..Settings::default()
                },
                "width/height",
            ),
            (
                Settings {
                    robots: usize::MAX,
                    ..Settings::default()
                },
                "robots",
            ),
            (
                Settings {
                    steps: 0,
                    ..Settings::default()
                },
                "steps",
            ),
            (
                Settings {
                    max_area_radius: 0,
                    ..Settings::default()
                },
                "max_area_radius",
            ),
            (
                Settings {
                    visibility: Radius::Cells(f64::NAN),
                    ..Settings::default()
                },
                "visibility",
            ),
            (
                Settings {
                    communication: Radius::Cells(-1.0),
                    ..Settings::default()
                },
                "communication",
            ),
            (
                Settings {
                    motion: Motion::Pibt,
                    resolution: false,
                    ..Settings::default()
                },
                "motion",
            ),
        ];
        for (c, key) in cases {
            assert_eq!(c.validate().unwrap_err().key, key);
        }
    }

    #[test]
    fn toml_with_unknown_key_is_refused() {
        let e = toml::from_str::<Settings>("robots = 5\nrobts = 3\n").unwrap_err();
        assert!(e.to_string().contains("robts"), "{e}");
        let c: Settings = toml::from_str("robots = 5\npolicy = \"fixed:2\"\n").unwrap();
        assert_eq!(c.robots, 5);
        assert_eq!(c.policy.to_string(), "fixed:2");
        assert!(toml::from_str::<Settings>("policy = \"fixed:0\"\n").is_err());
    }

    #[test]
    fn radii_read_from_toml() {
        let c: Settings = toml::from_str("visibility = 5\ncommunication = \"global\"\n").unwrap();
        assert_eq!(c.visibility, Radius::Cells(5.0));
        assert!(c.communication.is_global() && c.limited_knowledge());
        let c: Settings = toml::from_str("visibility = inf\nunseen_cells = \"free\"\n").unwrap();
        assert!(!c.limited_knowledge());
        assert_eq!(c.unseen_cells, UnseenCells::Free);
        for bad in [
            "visibility = -2",
            "visibility = nan",
            "communication = \"far\"",
        ] {
            let e = toml::from_str::<Settings>(bad).unwrap_err();
            assert!(e.to_string().contains("radius"), "{bad}: {e}");
        }
        // The default writes no new key, so old outputs stay as they were.
        let text = serde_json::to_string(&Settings::default()).unwrap();
        assert!(!text.contains("visibility") && !text.contains("record_views"));
    }

    #[test]
    fn motion_reads_from_toml_and_hold_writes_nothing() {
        let c: Settings = toml::from_str("motion = \"pibt\"\n").unwrap();
        assert_eq!(c.motion, Motion::Pibt);
        assert!(c.validate().is_ok());
        let c: Settings = toml::from_str("motion = \"hold\"\n").unwrap();
        assert_eq!(c, Settings::default());
        assert!(toml::from_str::<Settings>("motion = \"push\"\n").is_err());
        assert_eq!(
            parse_name::<Motion>("pibt", "motion", "hold, pibt or lacam"),
            Ok(Motion::Pibt)
        );
        let c: Settings = toml::from_str("motion = \"lacam\"\n").unwrap();
        assert_eq!(c.motion, Motion::Lacam);
        assert!(Settings {
            resolution: false,
            ..c
        }
        .validate()
        .is_err());
        let text = serde_json::to_string(&Settings::default()).unwrap();
        assert!(!text.contains("motion"), "{text}");
        let pibt = Settings {
            motion: Motion::Pibt,
            ..Settings::default()
        };
        assert!(serde_json::to_string(&pibt)
            .unwrap()
            .contains("\"motion\":\"pibt\""));
    }
}
