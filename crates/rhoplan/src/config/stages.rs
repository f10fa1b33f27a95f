//! The settings of a simulation by the stage of the step they belong to (environment →
//! analysis → planning → collision search → avoidance → motion), each parameter inside the
//! variant that reads it: a repair's slack inside [`Replan::Repair`], the refinement inside
//! [`MotionSettings::Joint`], the communication radius inside [`Perception::Limited`]. A
//! setting that the others make moot has no field to be written in.
//!
//! A [`Config`] comes from the flat keys of a config file, the command line or Python (a
//! [`Settings`]) through [`Settings::resolve`], the one function every front end calls; it
//! refuses a value that cannot be honoured and lists the keys without effect.

use super::{ConfigError, InitialPlan, Moot, Settings};
use crate::avoidance::YieldRule;
use crate::belief::{Radius, UnseenCells};
use crate::distribution::Assignment;
use crate::environment::ChangeMode;
use crate::motion::joint::PlanWindow;
use crate::motion::{Following, Motion};
use crate::planning::PlannerKind;
use crate::range::{OmegaSource, Range, RangePolicy, RangeRule, RangeTable, WindowSize};
use crate::repair::Replanning;
use crate::tasks::Tasks;

/// The settings of one simulation, by stage. [`Config::default`] is the paper's scenario
/// (Table I) at ω = 5 % with the adaptive range.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// The scenario of the paper's Table I: the map, the robots, the run's length and seed.
    pub scenario: ScenarioSettings,
    /// The dynamic environment: how the obstacles change.
    pub environment: EnvironmentSettings,
    /// What the robots know of the map and of each other.
    pub perception: Perception,
    /// Environment analysis: the online estimate ω̂.
    pub analysis: AnalysisSettings,
    /// Trajectory planning: the planner, and how a blocked path is planned again.
    pub planning: PlanningSettings,
    /// Collision search.
    pub search: SearchSettings,
    /// Collision avoidance within the range ρ; `None`: off (the paper's stage 1, where
    /// collisions are only observed).
    pub avoidance: Option<AvoidanceSettings>,
    /// Motion control.
    pub motion: MotionSettings,
    /// What a robot does at its target.
    pub tasks: Tasks,
    /// How the first paths are planned (the joint motion layer plans its own: then
    /// [`FirstPlan::Independent`]).
    pub first_plan: FirstPlan,
    /// Record every robot's planned remaining path in the trace (large).
    pub record_plans: bool,
}

/// The scenario: the map, the robots, the run's length and seed.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioSettings {
    /// Map width W of a generated map.
    pub width: u32,
    /// Map height H of a generated map.
    pub height: u32,
    /// Number of robots n.
    pub robots: usize,
    /// α: obstacle share of a generated map, in %.
    pub obstacle_share: f64,
    /// Number of steps.
    pub steps: u32,
    /// The master seed.
    pub seed: u64,
    /// Largest map accepted, in cells.
    pub max_cells: u64,
    /// Target distribution (unset: by the scenario, see [`Settings::assignment`]).
    pub assignment: Option<Assignment>,
    /// How the robots move: grid moves or turning robots ([`crate::turning`]).
    pub moves: crate::turning::Moves,
}

/// The dynamic environment.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvironmentSettings {
    /// ω: rate of map change, in % of the dynamic obstacles per step.
    pub change_rate: f64,
    /// Share of a map's obstacles that are dynamic, in %.
    pub dynamic_share: f64,
    /// How a changed obstacle changes; `None` when none changes (ω or the dynamic share 0).
    pub change: Option<ObstacleChange>,
}

/// How a changed obstacle changes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ObstacleChange {
    /// `move`, `teleport` or `mixed`.
    pub mode: ChangeMode,
    /// No change cuts the passable cells apart.
    pub keep_connected: bool,
}

/// What the robots know.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Perception {
    /// Every robot sees the whole map and every robot (the paper's 80 cells on 50×50).
    Global,
    /// Each robot plans on its own belief of the map ([`crate::belief`]).
    Limited(LimitedView),
}

/// A limited visibility and what goes with it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitedView {
    /// The visibility radius R_v, in cells (finite, ≥ 0).
    pub visibility: f64,
    /// The communication radius R_c.
    pub communication: Radius,
    /// What a robot believes of a cell it never saw.
    pub unseen_cells: UnseenCells,
    /// Record each robot's group and the cells it saw in the trace.
    pub record_views: bool,
}

/// Environment analysis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AnalysisSettings {
    /// Steps in the sliding window of the ω̂ estimate.
    pub estimate_window: usize,
}

/// Trajectory planning.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlanningSettings {
    /// The planner: BFS (the paper's) or A*.
    pub planner: PlannerKind,
    /// How a robot whose path a new obstacle blocks gets a new one; `None` under the joint
    /// motion layer, which repairs its plan itself.
    pub replanning: Option<ReplanSettings>,
}

/// How a blocked path is planned again.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReplanSettings {
    /// A full search or a local repair.
    pub rule: Replan,
    /// Replan only for obstacles on the next this many steps of a path (`None`: anywhere on
    /// the remaining path, the paper's rule).
    pub horizon: Option<u32>,
}

/// A full search or a local repair.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Replan {
    /// A full search to the target (the paper's).
    Full,
    /// Local repair around the blocked cells ([`crate::repair`]).
    Repair {
        /// How many steps later than its last fully planned path a repaired path may arrive.
        slack: u32,
    },
}

impl Replan {
    /// The replanning rule as the planner module names it.
    pub fn how(self) -> Replanning {
        match self {
            Self::Full => Replanning::Full,
            Self::Repair { .. } => Replanning::Repair,
        }
    }

    /// The steps a repaired path may arrive later than the last fully planned one (0 for a
    /// full search, which is never late).
    pub fn slack(self) -> u32 {
        match self {
            Self::Full => 0,
            Self::Repair { slack } => slack,
        }
    }
}

/// Collision search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SearchSettings {
    /// Search only as far ahead as the time window of the range reaches.
    pub bounded: bool,
    /// With a bounded search under a motion layer: the space-time index holds the paths'
    /// next this many steps only (`None`: the whole paths).
    pub index_horizon: Option<u32>,
}

/// Collision avoidance within the range ρ.
#[derive(Debug, Clone, PartialEq)]
pub struct AvoidanceSettings {
    /// The range policy ρ, with the table it reads.
    pub range: RangeSettings,
    /// Which robots' ranges a collision must lie in.
    pub range_rule: RangeRule,
    /// A replan frees its partners' slots at once.
    pub free_partner_slots: bool,
    /// Who yields.
    pub yield_rule: YieldRule,
    /// First radius of the collision area A_r.
    pub area_radius: u32,
    /// Largest radius of the area.
    pub max_area_radius: u32,
    /// The last escalation: a full space-time replan of the yielding robot.
    pub space_time_replan: bool,
    /// Calls of the avoidance function per step, per robot.
    pub max_calls_per_robot: u32,
}

/// The range policy ρ with the table that the adaptive ones read.
#[derive(Debug, Clone, PartialEq)]
pub enum RangeSettings {
    /// ρ = ∞.
    None,
    /// ρ = N.
    Fixed(u32),
    /// ρ = table(ω).
    Adaptive {
        /// ω̂ or the configured ω.
        omega: OmegaSource,
        /// ω → ρ.
        table: RangeTable,
    },
    /// The collisions within the next W steps.
    Window(u32),
    /// The collisions within the next table(ω) steps.
    AdaptiveWindow {
        /// ω̂ or the configured ω.
        omega: OmegaSource,
        /// ω → W.
        table: RangeTable,
    },
}

impl RangeSettings {
    /// The policy, as a config names it.
    pub fn policy(&self) -> RangePolicy {
        match *self {
            Self::None => RangePolicy::None,
            Self::Fixed(n) => RangePolicy::Fixed(n),
            Self::Adaptive { omega, .. } => RangePolicy::Adaptive(omega),
            Self::Window(w) => RangePolicy::Window(WindowSize::Fixed(w)),
            Self::AdaptiveWindow { omega, .. } => RangePolicy::Window(WindowSize::Adaptive(omega)),
        }
    }

    /// The range at ω̂ `estimated` (the configured ω is `oracle`).
    pub fn range(&self, estimated: f64, oracle: f64) -> Range {
        let at = |s: OmegaSource| match s {
            OmegaSource::Estimated => estimated,
            OmegaSource::Oracle => oracle,
        };
        match self {
            Self::None => Range::Unlimited,
            Self::Fixed(n) => Range::Collisions(*n),
            Self::Adaptive { omega, table } => Range::Collisions(table.lookup(at(*omega))),
            Self::Window(w) => Range::Window(*w),
            Self::AdaptiveWindow { omega, table } => Range::Window(table.lookup(at(*omega))),
        }
    }
}

/// Motion control.
#[derive(Debug, Clone, PartialEq)]
pub enum MotionSettings {
    /// The paper's safety check holds a robot whose move would collide.
    Hold,
    /// PIBT moves the robot in the way elsewhere ([`crate::motion::pibt`]), under a
    /// following rule.
    Pibt(Following),
    /// PIBT with LaCAM's stall escape ([`crate::motion::lacam`]), under a following rule.
    Lacam(Following),
    /// A joint plan kept over a window ([`crate::motion::joint`]).
    Joint(JointSettings),
}

impl MotionSettings {
    /// The layer, as a config names it.
    pub fn kind(&self) -> Motion {
        match self {
            Self::Hold => Motion::Hold,
            Self::Pibt(_) => Motion::Pibt,
            Self::Lacam(_) => Motion::Lacam,
            Self::Joint(_) => Motion::Joint,
        }
    }

    /// The following rule the executed moves obey ([`Following::Any`] but for `pibt` and
    /// `lacam`, which hold their own).
    pub fn following(&self) -> Following {
        match self {
            Self::Pibt(f) | Self::Lacam(f) => *f,
            Self::Hold | Self::Joint(_) => Following::Any,
        }
    }
}

/// The joint motion layer's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSettings {
    /// The window W the plan keeps free of conflicts.
    pub window: JointWindow,
    /// The refinement at each step.
    pub refine: Refinement,
    /// Rounds of refinement of the first plan.
    pub first_refine_rounds: u32,
    /// Distances on the map of the cells ever seen free, waiting for a moving obstacle
    /// weighed against the detour ([`Settings::wait_for_obstacles`]).
    pub wait_for_obstacles: bool,
}

/// The joint plan's window W.
#[derive(Debug, Clone, PartialEq)]
pub enum JointWindow {
    /// W = table(ω).
    Adaptive {
        /// ω̂ or the configured ω.
        omega: OmegaSource,
        /// ω → W, in steps ([`crate::motion::joint::WHOLE`]: the whole plan).
        table: RangeTable,
    },
    /// W steps ([`crate::motion::joint::WHOLE`] or more: the whole plan).
    Steps(u32),
}

impl JointWindow {
    /// The window as a config writes it.
    pub fn plan_window(&self) -> PlanWindow {
        match self {
            Self::Adaptive { omega, .. } => PlanWindow::Adaptive(*omega),
            Self::Steps(w) => PlanWindow::Steps(*w),
        }
    }

    /// The window at ω̂ `estimated` (configured ω `oracle`): steps, or `None` for the whole
    /// plan.
    pub fn steps(&self, estimated: f64, oracle: f64) -> Option<u32> {
        match self {
            Self::Adaptive { table, .. } => self.plan_window().steps(estimated, oracle, table),
            Self::Steps(w) => (*w < crate::motion::joint::WHOLE).then_some(*w),
        }
    }
}

/// The joint layer's refinement at each step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Refinement {
    /// SIPP states expanded (reproducible).
    Work(u64),
    /// Milliseconds (depends on the machine).
    Time(f64),
}

/// How the first paths are planned.
#[derive(Debug, Clone, PartialEq)]
pub enum FirstPlan {
    /// Each robot alone (the paper's).
    Independent,
    /// Together in space-time ([`crate::joint_plan`]).
    Joint {
        /// Rounds of refinement.
        refine_rounds: u32,
    },
    /// The run rehearsed on the map at t = 0, then refined.
    Rehearsed {
        /// Rounds of refinement.
        refine_rounds: u32,
        /// The rehearsal's collision avoidance (the run's, or the keys' where the run itself
        /// observes stage 1).
        avoidance: AvoidanceSettings,
    },
}

impl FirstPlan {
    /// The first plan as a config names it.
    pub fn kind(&self) -> InitialPlan {
        match self {
            Self::Independent => InitialPlan::Independent,
            Self::Joint { .. } => InitialPlan::Joint,
            Self::Rehearsed { .. } => InitialPlan::Rehearsed,
        }
    }
}

/// A [`Settings`] made a [`Config`]: the config and the keys without effect.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    /// The settings by stage.
    pub config: Config,
    /// Every key whose value has no effect given the others ([`Settings::moot`]): a front end
    /// warns of those its user gave.
    pub moot: Vec<Moot>,
}

impl Settings {
    /// The one way from the flat keys to a [`Config`]: every value checked against its range
    /// and the others ([`Settings::validate`]), each kept in the stage that reads it, and the
    /// keys the others make moot listed.
    ///
    /// # Errors
    /// The first value out of range or in contradiction with another, naming its key.
    pub fn resolve(&self) -> Result<Resolved, ConfigError> {
        self.validate()?;
        let s = self;
        let avoidance = AvoidanceSettings {
            range: match s.policy {
                RangePolicy::None => RangeSettings::None,
                RangePolicy::Fixed(n) => RangeSettings::Fixed(n),
                RangePolicy::Adaptive(omega) => RangeSettings::Adaptive {
                    omega,
                    table: s.range_table.clone(),
                },
                RangePolicy::Window(WindowSize::Fixed(w)) => RangeSettings::Window(w),
                RangePolicy::Window(WindowSize::Adaptive(omega)) => RangeSettings::AdaptiveWindow {
                    omega,
                    table: s.window_table.clone(),
                },
            },
            range_rule: s.range_rule,
            free_partner_slots: s.free_partner_slots,
            yield_rule: s.yield_rule,
            area_radius: s.area_radius,
            max_area_radius: s.max_area_radius,
            space_time_replan: s.space_time_replan,
            max_calls_per_robot: s.max_calls_per_robot,
        };
        let motion = match s.motion {
            Motion::Hold => MotionSettings::Hold,
            Motion::Pibt => MotionSettings::Pibt(s.following),
            Motion::Lacam => MotionSettings::Lacam(s.following),
            Motion::Joint => MotionSettings::Joint(JointSettings {
                window: match s.plan_window {
                    PlanWindow::Adaptive(omega) => JointWindow::Adaptive {
                        omega,
                        table: s.plan_window_table.clone(),
                    },
                    PlanWindow::Steps(w) => JointWindow::Steps(w),
                },
                refine: s
                    .refine_ms
                    .map_or(Refinement::Work(s.refine_work), Refinement::Time),
                first_refine_rounds: s.refine_rounds,
                wait_for_obstacles: s.wait_for_obstacles,
            }),
        };
        let changes = s.change_rate > 0.0 && s.dynamic_share > 0.0;
        let config = Config {
            scenario: ScenarioSettings {
                width: s.width,
                height: s.height,
                robots: s.robots,
                obstacle_share: s.obstacle_share,
                steps: s.steps,
                seed: s.seed,
                max_cells: s.max_cells,
                assignment: s.assignment,
                moves: s.moves,
            },
            environment: EnvironmentSettings {
                change_rate: s.change_rate,
                dynamic_share: s.dynamic_share,
                change: changes.then_some(ObstacleChange {
                    mode: s.change_mode,
                    keep_connected: s.keep_connected,
                }),
            },
            perception: match s.visibility {
                Radius::Cells(v) if !s.visibility.is_global() => Perception::Limited(LimitedView {
                    visibility: v,
                    communication: s.communication,
                    unseen_cells: s.unseen_cells,
                    record_views: s.record_views,
                }),
                _ => Perception::Global,
            },
            analysis: AnalysisSettings {
                estimate_window: s.estimate_window,
            },
            planning: PlanningSettings {
                planner: s.planner,
                replanning: (s.motion != Motion::Joint).then_some(ReplanSettings {
                    rule: match s.replanning {
                        Replanning::Full => Replan::Full,
                        Replanning::Repair => Replan::Repair {
                            slack: s.repair_slack,
                        },
                    },
                    horizon: s.replan_horizon,
                }),
            },
            search: SearchSettings {
                bounded: s.bounded_search_in_effect(),
                index_horizon: s.index_horizon_in_effect(),
            },
            first_plan: match s.initial_plan {
                InitialPlan::Independent => FirstPlan::Independent,
                InitialPlan::Joint => FirstPlan::Joint {
                    refine_rounds: s.refine_rounds,
                },
                InitialPlan::Rehearsed => FirstPlan::Rehearsed {
                    refine_rounds: s.refine_rounds,
                    avoidance: avoidance.clone(),
                },
            },
            avoidance: s.resolution.then_some(avoidance),
            motion,
            tasks: s.tasks,
            record_plans: s.record_plans,
        };
        Ok(Resolved {
            config,
            moot: self.moot(),
        })
    }

    /// [`Settings::resolve`]'s config, its warnings left out.
    ///
    /// # Errors
    /// As [`Settings::resolve`].
    pub fn config(&self) -> Result<Config, ConfigError> {
        self.resolve().map(|r| r.config)
    }
}

impl Default for Config {
    fn default() -> Self {
        Settings::default()
            .config()
            .expect("the default settings are valid")
    }
}

impl Config {
    /// The flat keys of this config (the keys without effect at their defaults): what a
    /// config file would say. [`Settings::resolve`] of them gives this config back.
    pub fn settings(&self) -> Settings {
        let d = Settings::default();
        let sc = &self.scenario;
        let env = &self.environment;
        let mut s = Settings {
            width: sc.width,
            height: sc.height,
            robots: sc.robots,
            obstacle_share: sc.obstacle_share,
            steps: sc.steps,
            seed: sc.seed,
            max_cells: sc.max_cells,
            assignment: sc.assignment,
            moves: sc.moves,
            change_rate: env.change_rate,
            dynamic_share: env.dynamic_share,
            change_mode: env.change.map_or(d.change_mode, |c| c.mode),
            keep_connected: env.change.is_some_and(|c| c.keep_connected),
            estimate_window: self.analysis.estimate_window,
            planner: self.planning.planner,
            bounded_search: self.search.bounded,
            index_horizon: self.search.index_horizon,
            resolution: self.avoidance.is_some(),
            motion: self.motion.kind(),
            following: self.motion.following(),
            tasks: self.tasks,
            initial_plan: self.first_plan.kind(),
            record_plans: self.record_plans,
            ..d.clone()
        };
        if let Perception::Limited(v) = self.perception {
            s.visibility = Radius::Cells(v.visibility);
            s.communication = v.communication;
            s.unseen_cells = v.unseen_cells;
            s.record_views = v.record_views;
        }
        if let Some(r) = self.planning.replanning {
            s.replanning = r.rule.how();
            if let Replan::Repair { slack } = r.rule {
                s.repair_slack = slack;
            }
            s.replan_horizon = r.horizon;
        }
        let avoidance = match &self.first_plan {
            FirstPlan::Rehearsed { avoidance, .. } => Some(avoidance),
            _ => self.avoidance.as_ref(),
        };
        if let Some(a) = avoidance {
            s.policy = a.range.policy();
            match &a.range {
                RangeSettings::Adaptive { table, .. } => s.range_table = table.clone(),
                RangeSettings::AdaptiveWindow { table, .. } => s.window_table = table.clone(),
                _ => {}
            }
            s.range_rule = a.range_rule;
            s.free_partner_slots = a.free_partner_slots;
            s.yield_rule = a.yield_rule;
            s.area_radius = a.area_radius;
            s.max_area_radius = a.max_area_radius;
            s.space_time_replan = a.space_time_replan;
            s.max_calls_per_robot = a.max_calls_per_robot;
        }
        match &self.first_plan {
            FirstPlan::Joint { refine_rounds } | FirstPlan::Rehearsed { refine_rounds, .. } => {
                s.refine_rounds = *refine_rounds;
            }
            FirstPlan::Independent => {}
        }
        if let MotionSettings::Joint(j) = &self.motion {
            s.plan_window = j.window.plan_window();
            if let JointWindow::Adaptive { table, .. } = &j.window {
                s.plan_window_table = table.clone();
            }
            match j.refine {
                Refinement::Work(w) => s.refine_work = w,
                Refinement::Time(ms) => s.refine_ms = Some(ms),
            }
            s.refine_rounds = j.first_refine_rounds;
            s.wait_for_obstacles = j.wait_for_obstacles;
        }
        s
    }

    /// Check a config written in Rust as [`Settings::resolve`] checks the keys: every value
    /// in its range, none in contradiction with another, none without effect (a config from
    /// `resolve` always passes).
    ///
    /// # Errors
    /// The first value at fault, naming its key.
    pub fn check(&self) -> Result<(), ConfigError> {
        let again = self.settings().config()?;
        if again == *self {
            return Ok(());
        }
        let key = if again.environment != self.environment {
            "environment.change"
        } else if again.search != self.search {
            "search.index_horizon"
        } else if again.first_plan != self.first_plan {
            "first_plan.avoidance"
        } else {
            "config"
        };
        Err(ConfigError {
            key,
            message: "a value without effect, or two values for one setting (build the \
                      config with Settings::resolve)"
                .into(),
        })
    }

    /// The range policy ρ of the run's avoidance (`none` with avoidance off).
    pub fn range_policy(&self) -> RangePolicy {
        self.avoidance
            .as_ref()
            .map_or(RangePolicy::None, |a| a.range.policy())
    }

    /// The visibility radius R_v.
    pub fn visibility(&self) -> Radius {
        match self.perception {
            Perception::Global => Radius::Global,
            Perception::Limited(v) => Radius::Cells(v.visibility),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Profile;

    /// Settings that cover each stage's variants.
    fn bases() -> Vec<Settings> {
        let d = Settings::default();
        let scale = Profile::Scale.apply(d.clone());
        vec![
            d.clone(),
            scale.clone(),
            Settings {
                motion: Motion::Lacam,
                ..scale.clone()
            },
            Settings {
                motion: Motion::Pibt,
                following: Following::IndexOrder,
                ..scale.clone()
            },
            Settings {
                resolution: false,
                policy: RangePolicy::None,
                ..d.clone()
            },
            Settings {
                resolution: false,
                initial_plan: InitialPlan::Rehearsed,
                ..d.clone()
            },
            Settings {
                visibility: Radius::Cells(6.0),
                communication: Radius::Cells(3.0),
                ..d.clone()
            },
            Settings {
                change_rate: 0.0,
                initial_plan: InitialPlan::Joint,
                ..d.clone()
            },
            Settings {
                replanning: Replanning::Repair,
                replan_horizon: Some(8),
                policy: RangePolicy::Window(WindowSize::Adaptive(OmegaSource::Oracle)),
                ..d.clone()
            },
            Settings {
                refine_ms: Some(5.0),
                plan_window: PlanWindow::Steps(12),
                tasks: Tasks::Lifelong,
                ..scale
            },
        ]
    }

    /// Each key set to another valid value than `s` has (where the key allows one).
    fn perturbed(s: &Settings) -> Vec<(&'static str, Settings)> {
        let table = RangeTable::new(vec![(1.0, 7), (100.0, 2)]).unwrap();
        let mut out = Vec::new();
        let mut with = |key: &'static str, f: &dyn Fn(&mut Settings)| {
            let mut t = s.clone();
            f(&mut t);
            if t != *s && t.validate().is_ok() {
                out.push((key, t));
            }
        };
        with("width", &|t| t.width += 1);
        with("robots", &|t| t.robots += 1);
        with("steps", &|t| t.steps += 1);
        with("seed", &|t| t.seed += 1);
        with("change_mode", &|t| t.change_mode = ChangeMode::Teleport);
        with("keep_connected", &|t| t.keep_connected = !t.keep_connected);
        with("policy", &|t| t.policy = RangePolicy::Fixed(3));
        with("range_rule", &|t| t.range_rule = RangeRule::Either);
        with("free_partner_slots", &|t| {
            t.free_partner_slots = !t.free_partner_slots;
        });
        with("range_table", &|t| t.range_table = table.clone());
        with("window_table", &|t| t.window_table = table.clone());
        with("estimate_window", &|t| t.estimate_window += 1);
        with("planner", &|t| t.planner = PlannerKind::AStar);
        with("replanning", &|t| t.replanning = Replanning::Repair);
        with("repair_slack", &|t| t.repair_slack += 1);
        with("replan_horizon", &|t| t.replan_horizon = Some(5));
        with("index_horizon", &|t| t.index_horizon = Some(7));
        with("yield_rule", &|t| t.yield_rule = YieldRule::Priority);
        with("max_area_radius", &|t| t.max_area_radius += 1);
        with("space_time_replan", &|t| {
            t.space_time_replan = !t.space_time_replan;
        });
        with("max_calls_per_robot", &|t| t.max_calls_per_robot += 1);
        with("refine_rounds", &|t| t.refine_rounds += 1);
        with("plan_window", &|t| t.plan_window = PlanWindow::Steps(5));
        with("plan_window_table", &|t| {
            t.plan_window_table = table.clone()
        });
        with("refine_work", &|t| t.refine_work += 1);
        with("refine_ms", &|t| t.refine_ms = Some(2.0));
        with("wait_for_obstacles", &|t| {
            t.wait_for_obstacles = !t.wait_for_obstacles;
        });
        with("communication", &|t| t.communication = Radius::Cells(1.0));
        with("unseen_cells", &|t| t.unseen_cells = UnseenCells::Free);
        with("record_views", &|t| t.record_views = !t.record_views);
        with("record_plans", &|t| t.record_plans = !t.record_plans);
        with("moves", &|t| t.moves = crate::turning::Moves::Turn);
        with("bounded_search", &|t| t.bounded_search = !t.bounded_search);
        with("following", &|t| t.following = Following::Never);
        out
    }

    #[test]
    fn a_key_is_moot_exactly_when_the_config_does_not_hold_it() {
        for base in bases() {
            let resolved = base.resolve().unwrap();
            for (key, changed) in perturbed(&base) {
                let moot = resolved.moot.iter().any(|m| m.key == key);
                let same = changed.config().unwrap() == resolved.config;
                assert_eq!(
                    moot, same,
                    "{key}: listed moot {moot}, config unchanged {same}, on {base:?}"
                );
            }
        }
    }

    #[test]
    fn the_flat_keys_of_a_config_give_it_back() {
        for base in bases() {
            let config = base.config().unwrap();
            assert_eq!(config.settings().config().unwrap(), config);
            config.check().unwrap();
            // The keys that have an effect come back as they were.
            let moot: Vec<_> = base.resolve().unwrap().moot;
            let back = config.settings();
            for (key, changed) in perturbed(&base) {
                if !moot.iter().any(|m| m.key == key) {
                    assert_ne!(changed.config().unwrap().settings(), back, "{key}");
                }
            }
        }
        assert_eq!(Config::default().settings(), Settings::default());
    }

    #[test]
    fn a_value_without_effect_written_in_rust_is_refused() {
        let mut c = Settings {
            change_rate: 0.0,
            ..Settings::default()
        }
        .config()
        .unwrap();
        assert!(c.environment.change.is_none());
        c.environment.change = Some(ObstacleChange {
            mode: ChangeMode::Teleport,
            keep_connected: false,
        });
        assert_eq!(c.check().unwrap_err().key, "environment.change");
    }
}
