//! The settings of a study ([`Study`]), the settings of each of its runs, and simulating one.

use serde::{Deserialize, Serialize};

use super::{
    same_rate, PolicyKind, RunKey, RunRecord, Stage, StepSeries, StudyMap, StudyPolicy, Tolerance,
    ADAPTIVE_EMPIRICAL, DEFAULT_THETA, MAX_DERIVED_RANGE, PAPER_RATES,
};
use crate::avoidance::YieldRule;
use crate::belief::Radius;
use crate::config::{Config, ConfigError, Settings};
use crate::environment::ChangeMode;
use crate::metrics::Timings;
use crate::motion::Motion;
use crate::range::{OmegaSource, RangePolicy, RangeRule, RangeTable, WindowSize};
use crate::scenario::{Scenario, ScenarioError};
use crate::simulation::Simulation;

/// Why a study's settings, a shard or a run record do not fit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StudyError {
    /// A setting is out of range.
    #[error("{key}: {message}")]
    Setting {
        /// The setting at fault.
        key: &'static str,
        /// What is wrong with it.
        message: String,
    },
    /// A shard is not `K/N` with 1 ≤ K ≤ N.
    #[error("shard '{0}' is not K/N with 1 ≤ K ≤ N (e.g. 1/4)")]
    BadShard(String),
    /// The derived table was asked for before stage 1 was complete.
    #[error(
        "policies adaptive-derived and window-derived need the tables derived from all of stage 1"
    )]
    NoDerivedTable,
    /// The empirical table was asked for before the runs it is chosen from were complete.
    #[error(
        "policy adaptive-empirical needs the ρ table chosen from the stage-2 runs of none and \
         the fixed ranges"
    )]
    NoEmpiricalTable,
    /// A study on a given map was asked to run before its map was attached.
    #[error("the study's map {0} is not loaded (attach it with StudyMap::attach)")]
    MapNotLoaded(String),
    /// The map attached to a study is not the one it was made on.
    #[error("the map's contents ({found}) are not those the study was made on ({expected})")]
    MapMismatch {
        /// The study's digest.
        expected: String,
        /// The digest of the map given.
        found: String,
    },
    /// A run record names a run that is not in the study.
    #[error("run record (stage {stage}, policy {policy}, ω {omega}, sim {sim}): {message}")]
    ForeignRecord {
        /// The record's stage.
        stage: u8,
        /// The record's policy.
        policy: String,
        /// The record's ω.
        omega: f64,
        /// The record's simulation number.
        sim: u32,
        /// Why it does not fit.
        message: String,
    },
}

impl From<ConfigError> for StudyError {
    fn from(e: ConfigError) -> Self {
        StudyError::Setting {
            key: e.key,
            message: e.message,
        }
    }
}

/// The settings of the paper's study. [`Study::default`] is the paper's Table I with every
/// policy of [`StudyPolicy::defaults`], 50 simulations, master seed 1 and θ = 0.5.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Study {
    /// Map width W.
    pub width: u32,
    /// Map height H.
    pub height: u32,
    /// Number of robots n.
    pub robots: usize,
    /// α: obstacle share, in %.
    pub obstacle_share: f64,
    /// The rates ω, in % per step, strictly increasing.
    pub rates: Vec<f64>,
    /// Steps per run.
    pub steps: u32,
    /// Simulations per rate (and per policy in stage 2).
    pub sims: u32,
    /// The master seed.
    pub seed: u64,
    /// θ of the derived-table rule, in (0, 1].
    pub theta: f64,
    /// The range rule of the stage-2 runs (a policy may name its own: `fixed:1@either`).
    #[serde(default)]
    pub range_rule: RangeRule,
    /// How far above `none` the empirical table lets a range's price go.
    #[serde(default)]
    pub tolerance: Tolerance,
    /// The stage-2 policies, in the order of the tables.
    pub policies: Vec<StudyPolicy>,
    /// A given map (a MovingAI benchmark map, say) in place of a generated map per run;
    /// `None`, the paper's study, leaves it out of `study.json`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map: Option<StudyMap>,
    /// The robots' visibility radius in every run (default global: the paper's Table I, 80
    /// cells on 50×50; see [`crate::belief`]).
    #[serde(default, skip_serializing_if = "Radius::is_global")]
    pub visibility: Radius,
    /// The robots' communication radius in every run (default global).
    #[serde(default, skip_serializing_if = "Radius::is_global")]
    pub communication: Radius,
    /// The model's open choices in every run (default: the simulator's defaults); a study that
    /// changes one measures what it does (`rhoplan paper --ablation`).
    #[serde(default, skip_serializing_if = "ModelChoices::is_default")]
    pub model: ModelChoices,
    /// The motion layers stage 2 compares side by side (`rhoplan paper --motions hold,pibt`).
    /// Empty (the default, left out of `study.json`): every stage-2 run under `model.motion`
    /// alone. Otherwise at least two distinct layers, the first `model.motion`: every stage-2
    /// run (ω, policy, sim) is done under each, with the same seed (paired), and the study's
    /// tables are those of the first layer ([`Study::layers`], [`MotionRuns`](super::MotionRuns)).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub motions: Vec<Motion>,
}

/// The modelling choices the paper leaves open that a study may change for all its runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelChoices {
    /// How a changed obstacle changes ([`Settings::change_mode`]).
    pub change_mode: ChangeMode,
    /// Whether no change cuts the map apart ([`Settings::keep_connected`]).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub keep_connected: bool,
    /// Who yields in a collision ([`Settings::yield_rule`]).
    pub yield_rule: YieldRule,
    /// The first radius of the collision area ([`Settings::area_radius`]).
    pub area_radius: u32,
    /// Whether a replan frees the partners' slots too ([`Settings::free_partner_slots`]).
    pub free_partner_slots: bool,
    /// The motion layer of stage 2's runs ([`Settings::motion`]; stage 1 has none).
    #[serde(skip_serializing_if = "Motion::is_hold")]
    pub motion: Motion,
}

impl Default for ModelChoices {
    fn default() -> Self {
        let c = Settings::default();
        Self {
            change_mode: c.change_mode,
            keep_connected: c.keep_connected,
            yield_rule: c.yield_rule,
            area_radius: c.area_radius,
            free_partner_slots: c.free_partner_slots,
            motion: c.motion,
        }
    }
}

impl ModelChoices {
    /// Whether these are the simulator's defaults.
    pub fn is_default(&self) -> bool {
        *self == ModelChoices::default()
    }
}

impl Default for Study {
    fn default() -> Self {
        let c = Settings::default();
        Self {
            width: c.width,
            height: c.height,
            robots: c.robots,
            obstacle_share: c.obstacle_share,
            rates: PAPER_RATES.to_vec(),
            steps: c.steps,
            sims: 50,
            seed: 1,
            theta: DEFAULT_THETA,
            range_rule: RangeRule::Both,
            tolerance: Tolerance::default(),
            policies: StudyPolicy::defaults(),
            map: None,
            visibility: c.visibility,
            communication: c.communication,
            model: ModelChoices::default(),
            motions: Vec::new(),
        }
    }
}

impl Study {
    /// Check the settings: at least one rate and one policy, rates strictly increasing in
    /// [0, 100], policies distinct, sims ≥ 1, θ in (0, 1], and a valid [`Config`] for a run.
    ///
    /// # Errors
    /// [`StudyError::Setting`] naming the setting.
    pub fn validate(&self) -> Result<(), StudyError> {
        let err = |key: &'static str, message: String| Err(StudyError::Setting { key, message });
        if self.rates.is_empty() {
            return err("rates", "at least one rate ω is needed".into());
        }
        for (i, &w) in self.rates.iter().enumerate() {
            if !(w.is_finite() && (0.0..=100.0).contains(&w)) {
                return err("rates", format!("{w} is not a rate in % from 0 to 100"));
            }
            if i > 0 && w <= self.rates[i - 1] {
                return err(
                    "rates",
                    format!(
                        "rates must be distinct and increasing ({} then {w})",
                        self.rates[i - 1]
                    ),
                );
            }
        }
        if self.sims == 0 {
            return err("sims", "at least one simulation is needed".into());
        }
        if !(self.theta > 0.0 && self.theta <= 1.0) {
            return err("theta", format!("{} is not a share in (0, 1]", self.theta));
        }
        if self.policies.is_empty() {
            return err("policies", "at least one policy is needed".into());
        }
        for (i, p) in self.policies.iter().enumerate() {
            if self.policies[..i].contains(p) {
                return err("policies", format!("{p} is listed twice"));
            }
        }
        let tol = self.tolerance;
        for (key, v) in [
            ("tolerance.safety_waits", tol.safety_waits),
            ("tolerance.sum_of_costs", tol.sum_of_costs),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return err(key, format!("{v} is not a number ≥ 0"));
            }
        }
        if self.policies.iter().any(|p| p.needs_empirical_table()) {
            let fixed = (1..=MAX_DERIVED_RANGE).any(|r| {
                self.policies
                    .contains(&StudyPolicy::range(RangePolicy::Fixed(r)))
            });
            if self.baseline().is_none() || !fixed {
                return err(
                    "policies",
                    format!(
                        "{ADAPTIVE_EMPIRICAL} chooses among the fixed ranges fixed:1…fixed:{} \
                         against none: list none and at least one of them",
                        MAX_DERIVED_RANGE
                    ),
                );
            }
        }
        if !self.motions.is_empty() {
            if self.motions.len() < 2 {
                return err(
                    "motions",
                    "a comparison needs at least two motion layers (one layer: model.motion)"
                        .into(),
                );
            }
            for (i, m) in self.motions.iter().enumerate() {
                if self.motions[..i].contains(m) {
                    return err("motions", format!("{} is listed twice", m.name()));
                }
            }
            if self.motions[0] != self.model.motion {
                return err(
                    "motions",
                    format!(
                        "the first layer ({}) must be model.motion ({})",
                        self.motions[0].name(),
                        self.model.motion.name()
                    ),
                );
            }
        }
        if let Some(map) = &self.map {
            if !(map.dynamic_share.is_finite() && (0.0..=100.0).contains(&map.dynamic_share)) {
                return err(
                    "dynamic_share",
                    format!("{} is not a share in % from 0 to 100", map.dynamic_share),
                );
            }
            if map.scen_rows.is_some() && self.robots > map.scen_len {
                return err(
                    "robots",
                    format!(
                        "{} robots but the scenario file {} has only {} rows",
                        self.robots,
                        map.scen.as_deref().unwrap_or("-"),
                        map.scen_len
                    ),
                );
            }
            if let Some(data) = &map.data {
                if (data.grid.width(), data.grid.height()) != (self.width, self.height) {
                    return err(
                        "width/height",
                        format!(
                            "{}×{} is not the size of the map {} ({}×{})",
                            self.width,
                            self.height,
                            map.file,
                            data.grid.width(),
                            data.grid.height()
                        ),
                    );
                }
            }
        }
        let config = self.base_config(self.rates[0], self.seed);
        config.validate().map_err(StudyError::from)
    }

    /// The settings of the study's runs that have no effect in any of them (resolved by
    /// [`Settings::resolve`], as every front end does): a key moot at some rates only (the
    /// change mode at ω = 0) is not listed.
    pub fn moot(&self) -> Vec<crate::config::Moot> {
        let at = |omega: f64| {
            self.base_config(omega, self.seed)
                .resolve()
                .map(|r| r.moot)
                .unwrap_or_default()
        };
        let mut moot = at(self.rates.first().copied().unwrap_or(0.0));
        for &omega in self.rates.iter().skip(1) {
            let there = at(omega);
            moot.retain(|m| there.iter().any(|t| t.key == m.key));
        }
        moot
    }

    fn base_config(&self, omega: f64, seed: u64) -> Settings {
        Settings {
            width: self.width,
            height: self.height,
            robots: self.robots,
            obstacle_share: self.obstacle_share,
            change_rate: omega,
            steps: self.steps,
            seed,
            dynamic_share: self
                .map
                .as_ref()
                .map_or(Settings::default().dynamic_share, |m| m.dynamic_share),
            visibility: self.visibility,
            communication: self.communication,
            change_mode: self.model.change_mode,
            keep_connected: self.model.keep_connected,
            yield_rule: self.model.yield_rule,
            area_radius: self.model.area_radius,
            free_partner_slots: self.model.free_partner_slots,
            motion: self.model.motion,
            ..Settings::default()
        }
    }

    /// A study on the map `map` (its size and obstacle share become the study's).
    pub fn on_map(self, map: StudyMap) -> Study {
        let (width, height) = map.data.as_ref().map_or((self.width, self.height), |d| {
            (d.grid.width(), d.grid.height())
        });
        Study {
            width,
            height,
            obstacle_share: map.obstacle_share(width, height),
            map: Some(map),
            ..self
        }
    }

    /// The scenario of a run with settings `config`: a generated map, or the study's map with
    /// the run's rows of the scenario file (or starts and targets drawn from the run's seed).
    ///
    /// # Errors
    /// [`SimulateError::Study`] when the study's map is not attached; [`SimulateError::Scenario`]
    /// when the scenario cannot be made (e.g. too many robots for the free area).
    pub fn scenario(&self, key: &RunKey, config: &Config) -> Result<Scenario, SimulateError> {
        match &self.map {
            None => Ok(Scenario::generate(config)?),
            Some(map) => {
                let data = map
                    .data
                    .as_ref()
                    .ok_or_else(|| StudyError::MapNotLoaded(map.file.clone()))?;
                let pairs = map.pairs_of(key.sim, self.robots);
                Ok(Scenario::from_map(
                    data.grid.clone(),
                    config,
                    pairs.as_deref(),
                )?)
            }
        }
    }

    /// The settings of a run. Stage 1 turns resolution off (policy `none`, which does not
    /// matter there); stage 2 sets the run's policy and range rule, with the `tables` of
    /// `adaptive-derived` and `adaptive-empirical`.
    ///
    /// # Errors
    /// [`StudyError::NoDerivedTable`] or [`StudyError::NoEmpiricalTable`] for a run whose
    /// table is not in `tables`.
    pub fn config(&self, key: &RunKey, tables: &Tables) -> Result<Config, StudyError> {
        let mut config = self.base_config(self.omega(key), self.seed_of(key));
        match key.stage {
            Stage::Research => {
                config.resolution = false;
                config.motion = Motion::Hold;
                config.policy = RangePolicy::None;
            }
            Stage::Algorithm => {
                config.motion = self.layer(key.motion);
                let policy = self.policies[key.policy];
                config.range_rule = policy.rule.unwrap_or(self.range_rule);
                match policy.kind {
                    PolicyKind::Range(p) => config.policy = p,
                    PolicyKind::AdaptiveDerived => {
                        config.policy = RangePolicy::Adaptive(OmegaSource::Estimated);
                        config.range_table =
                            tables.derived.clone().ok_or(StudyError::NoDerivedTable)?;
                    }
                    PolicyKind::WindowDerived => {
                        config.policy =
                            RangePolicy::Window(WindowSize::Adaptive(OmegaSource::Estimated));
                        config.window_table = tables
                            .derived_window
                            .clone()
                            .ok_or(StudyError::NoDerivedTable)?;
                    }
                    PolicyKind::AdaptiveEmpirical => {
                        config.policy = RangePolicy::Adaptive(OmegaSource::Estimated);
                        config.range_table = tables
                            .empirical
                            .clone()
                            .ok_or(StudyError::NoEmpiricalTable)?;
                    }
                }
            }
        }
        Ok(config.config()?)
    }

    /// Simulate one run: its record and its timings (kept apart: they are not deterministic).
    ///
    /// # Errors
    /// [`SimulateError`] when the run cannot be set up (e.g. too many robots for the map).
    pub fn simulate(
        &self,
        key: &RunKey,
        tables: &Tables,
    ) -> Result<(RunRecord, Timings), SimulateError> {
        let config = self.config(key, tables)?;
        let scenario = self.scenario(key, &config)?;
        let outcome = Simulation::new(&config, scenario)?.run();
        let steps = (key.stage == Stage::Research).then(|| StepSeries {
            collisions_found: outcome
                .per_step
                .iter()
                .map(|s| s.collisions_found)
                .collect(),
            collisions_repeated: outcome
                .per_step
                .iter()
                .map(|s| s.collisions_repeated)
                .collect(),
        });
        let record = RunRecord {
            stage: key.stage.number(),
            policy: self.policy_name(key),
            motion: self.record_motion(key),
            omega: self.omega(key),
            sim: key.sim,
            seed: config.scenario.seed,
            metrics: outcome.metrics,
            steps,
        };
        Ok((record, outcome.timings))
    }

    /// Whether `other` is the same study (same settings; rates compared up to a rounding).
    pub fn same_as(&self, other: &Study) -> bool {
        let Study {
            width,
            height,
            robots,
            obstacle_share,
            rates,
            steps,
            sims,
            seed,
            theta,
            range_rule,
            tolerance,
            policies,
            map,
            visibility,
            communication,
            model,
            motions,
        } = other;
        self.width == *width
            && self.height == *height
            && self.robots == *robots
            && same_rate(self.obstacle_share, *obstacle_share)
            && self.rates.len() == rates.len()
            && self.rates.iter().zip(rates).all(|(&a, &b)| same_rate(a, b))
            && self.steps == *steps
            && self.sims == *sims
            && self.seed == *seed
            && same_rate(self.theta, *theta)
            && self.range_rule == *range_rule
            && same_rate(self.tolerance.safety_waits, tolerance.safety_waits)
            && same_rate(self.tolerance.sum_of_costs, tolerance.sum_of_costs)
            && self.policies == *policies
            && match (&self.map, map) {
                (None, None) => true,
                (Some(a), Some(b)) => a.same_as(b),
                _ => false,
            }
            && self.visibility == *visibility
            && self.communication == *communication
            && self.model == *model
            && self.motions == *motions
    }

    /// The motion layers of stage 2, in order: `motions`, or `model.motion` alone when the
    /// study compares none. A run's [`RunKey::motion`] indexes this list.
    pub fn layers(&self) -> Vec<Motion> {
        if self.motions.is_empty() {
            vec![self.model.motion]
        } else {
            self.motions.clone()
        }
    }

    /// The motion layer of index `index` in [`Study::layers`] (`model.motion` for index 0).
    pub fn layer(&self, index: usize) -> Motion {
        if index == 0 {
            self.model.motion
        } else {
            self.motions[index]
        }
    }

    /// Whether the study runs stage 2 under more than one motion layer.
    pub fn compares_motions(&self) -> bool {
        self.motions.len() > 1
    }

    /// The index of the `none` policy (the baseline of the reduction factors), if studied.
    pub fn baseline(&self) -> Option<usize> {
        self.policies.iter().position(|p| p.is_baseline())
    }
}

/// The ρ tables made of other runs, for the policies that wait for them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tables {
    /// The table derived from stage 1 ([`Stage1::table`](super::Stage1::table)), for `adaptive-derived`.
    pub derived: Option<RangeTable>,
    /// The window table derived from stage 1 ([`Premise::window_table`](super::Premise::window_table)),
    /// for `window-derived`.
    pub derived_window: Option<RangeTable>,
    /// The empirical table ([`empirical_table`](super::empirical_table)), for `adaptive-empirical`.
    pub empirical: Option<RangeTable>,
}

/// Why a run could not be simulated.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    /// The study cannot make the run's settings.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// The scenario cannot be made (e.g. not enough free cells for the robots).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
}
