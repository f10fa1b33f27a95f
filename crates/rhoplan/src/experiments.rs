//! The experiments: the paper's two-stage study as data.
//!
//! A [`Study`] is the list of settings of the paper's study (Table I by default). From it come
//! the canonical run list ([`Study::runs`]), the seed of every run ([`run_seed`]: from the
//! master seed and the simulation number only, so that simulation s sees the same map,
//! robots, targets and change stream at every ω and under every policy — common random
//! numbers, which make every comparison paired — and the result does not depend on the order
//! or the machine the runs are done on), and the
//! [`Config`] of each run. A finished run is a [`RunRecord`]; from the records come the
//! statistics of both stages:
//!
//! - stage 1, collision research ([`Stage1::from_records`]): per ω and step the mean
//!   collisions per robot (the paper's Fig. 4) and the repeated collisions (Fig. 5), the
//!   realised share p_r(ω) of predicted collisions by rank r ([`RankShares`]) and the
//!   derived ρ table ([`derive_range`], [`derived_table`]);
//! - stage 2, the algorithm ([`Stage2Row::from_records`]): per ω and policy, the means and
//!   95 % intervals ([`Interval`]) of cs, cf and the price of laziness, and the reduction
//!   factors against `none` ([`reduction`]).
//!
//! A study may run on a given map ([`StudyMap`], e.g. a MovingAI benchmark map) instead of a
//! generated map per run: its starts and targets then come from a scenario file (the rows of
//! [`ScenRows`]) or are drawn per run from the run's seed, and `dynamic_share` % of its
//! obstacles are dynamic.
//!
//! Everything here is pure: no files, no threads, no printing. The `rhoplan paper` command
//! runs the list in parallel and writes the files.
//!
//! # Example
//! ```
//! use rhoplan::experiments::{Stage, Study};
//! let study = Study { rates: vec![0.0, 10.0], sims: 2, steps: 20, robots: 5,
//!                     width: 16, height: 16, ..Study::default() };
//! let runs = study.runs();
//! // Stage 1: 2 rates × 2 sims; stage 2: 2 rates × 12 policies × 2 sims.
//! assert_eq!(runs.len(), 4 + 48);
//! assert_eq!(runs[0].stage, Stage::Research);
//! let (record, _timings) = study.simulate(&runs[0], &Default::default()).unwrap();
//! assert_eq!(record.stage, 1);
//! ```

mod empirical;
mod paired;
mod statistics;

use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::avoidance::YieldRule;
use crate::belief::Radius;
use crate::config::Config;
use crate::environment::ChangeMode;
use crate::map::{Grid, Position};
use crate::metrics::{RunMetrics, Timings, RANKS};
use crate::range::{OmegaSource, RangeError, RangePolicy, RangeRule, RangeTable, WindowSize};
use crate::scenario::{Scenario, ScenarioError};
use crate::simulation::Simulation;

pub use empirical::{empirical_table, Candidate, Empirical, EmpiricalRow, Tolerance};
pub use paired::{run_metric, PairedReduction, PairedRuns};
pub use statistics::{bootstrap_ratio, t_quantile_95, Bounds, Interval, BOOTSTRAP_RESAMPLES};

/// The rates of map change ω of the paper's Table I, in % per step.
pub const PAPER_RATES: [f64; 14] = [
    0.0, 0.04, 0.4, 1.0, 2.0, 3.0, 4.0, 5.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0,
];

/// The fixed time window W of the study's `window:W` policy, in steps (our choice: the
/// window the default adaptive window table gives for 2.5 < ω̂ ≤ 7.5, i.e. ω = 3, 4, 5, the
/// middle of the study).
pub const STUDY_WINDOW: u32 = 5;

/// The largest range the derived table gives (the paper's Table II tops out at 5).
pub const MAX_DERIVED_RANGE: u32 = 5;

/// The default threshold θ of the derived-table rule.
pub const DEFAULT_THETA: f64 = 0.5;

/// The boundary between the low and the high rates: low is ω < 5 (the paper's ω ≤ 4, its
/// Fig. 4a/5a), high is ω ≥ 5 (Fig. 4b/5b).
pub const HIGH_RATE: f64 = 5.0;

/// The upper bound of the last row of a derived table (ω is a percentage).
pub const LAST_BOUND: f64 = 100.0;

/// What ρ a policy of the study sets: a range policy of the simulator, or the adaptive policy
/// with a table known only once other runs are done (derived from stage 1, or chosen from the
/// stage-2 sweep of fixed ranges).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolicyKind {
    /// A range policy of the simulator, with the paper's Table II for `adaptive`.
    Range(RangePolicy),
    /// `adaptive` (ω̂ estimated online) with the ρ table derived from stage 1.
    AdaptiveDerived,
    /// `adaptive` (ω̂ estimated online) with the empirical table: per ω the smallest fixed ρ
    /// whose price stays within the study's tolerance of `none` ([`empirical_table`]).
    AdaptiveEmpirical,
}

/// A policy of the study: what ρ it sets, and the range rule of its runs.
///
/// Written `none`, `fixed:N`, `adaptive`, `adaptive:oracle`, `window:W`, `window:adaptive`,
/// `window:adaptive:oracle` (as [`RangePolicy`]), `adaptive-derived` or `adaptive-empirical`,
/// optionally followed by `@both` or `@either` to run it under that range rule instead of the
/// study's ([`Study::range_rule`]): `fixed:1@either`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct StudyPolicy {
    /// What ρ the policy sets.
    pub kind: PolicyKind,
    /// The range rule of its runs; `None`: the study's.
    pub rule: Option<RangeRule>,
}

/// The name of the derived-table policy.
pub const ADAPTIVE_DERIVED: &str = "adaptive-derived";

/// The name of the empirical-table policy.
pub const ADAPTIVE_EMPIRICAL: &str = "adaptive-empirical";

impl StudyPolicy {
    /// A range policy of the simulator under the study's range rule.
    pub const fn range(policy: RangePolicy) -> Self {
        Self {
            kind: PolicyKind::Range(policy),
            rule: None,
        }
    }

    /// A policy of `kind` under the study's range rule.
    pub const fn of(kind: PolicyKind) -> Self {
        Self { kind, rule: None }
    }

    /// The study's default policies, in the order of its tables and figures: none, fixed:1 …
    /// fixed:5 (the sweep the empirical table chooses from), adaptive (Table II),
    /// adaptive-derived, adaptive-empirical, adaptive:oracle, window:5 ([`STUDY_WINDOW`]) and
    /// window:adaptive.
    pub fn defaults() -> Vec<StudyPolicy> {
        use RangePolicy as P;
        let mut policies = vec![StudyPolicy::range(P::None)];
        policies.extend((1..=MAX_DERIVED_RANGE).map(|n| StudyPolicy::range(P::Fixed(n))));
        policies.extend([
            StudyPolicy::range(P::Adaptive(OmegaSource::Estimated)),
            StudyPolicy::of(PolicyKind::AdaptiveDerived),
            StudyPolicy::of(PolicyKind::AdaptiveEmpirical),
            StudyPolicy::range(P::Adaptive(OmegaSource::Oracle)),
            StudyPolicy::range(P::Window(WindowSize::Fixed(STUDY_WINDOW))),
            StudyPolicy::range(P::Window(WindowSize::Adaptive(OmegaSource::Estimated))),
        ]);
        policies
    }

    /// The range policy of the simulator this policy runs (`None` for the tables known only
    /// later).
    pub fn range_policy(self) -> Option<RangePolicy> {
        match self.kind {
            PolicyKind::Range(p) => Some(p),
            PolicyKind::AdaptiveDerived | PolicyKind::AdaptiveEmpirical => None,
        }
    }

    /// Whether the policy needs the derived table (and so all of stage 1) to run.
    pub fn needs_derived_table(self) -> bool {
        self.kind == PolicyKind::AdaptiveDerived
    }

    /// Whether the policy needs the empirical table (and so the stage-2 runs of `none` and the
    /// fixed ranges) to run.
    pub fn needs_empirical_table(self) -> bool {
        self.kind == PolicyKind::AdaptiveEmpirical
    }

    /// Whether the policy is the baseline `none` under the study's rule.
    pub fn is_baseline(self) -> bool {
        self == StudyPolicy::range(RangePolicy::None)
    }

    /// A human label for legends and tables, e.g. `fixed ρ = 2` or `adaptive, Table II`, with
    /// the range rule when the policy has its own (`fixed ρ = 1, rule either`).
    pub fn label(self) -> String {
        let base: String = match self.kind {
            PolicyKind::AdaptiveDerived => "adaptive, derived table".into(),
            PolicyKind::AdaptiveEmpirical => "adaptive, empirical table".into(),
            PolicyKind::Range(p) => match p {
                RangePolicy::None => "none (ρ = ∞)".into(),
                RangePolicy::Fixed(n) => format!("fixed ρ = {n}"),
                RangePolicy::Adaptive(OmegaSource::Estimated) => "adaptive, Table II".into(),
                RangePolicy::Adaptive(OmegaSource::Oracle) => "adaptive, Table II, oracle ω".into(),
                RangePolicy::Window(WindowSize::Fixed(w)) => format!("window W = {w}"),
                RangePolicy::Window(WindowSize::Adaptive(OmegaSource::Estimated)) => {
                    "adaptive window".into()
                }
                RangePolicy::Window(WindowSize::Adaptive(OmegaSource::Oracle)) => {
                    "adaptive window, oracle ω".into()
                }
            },
        };
        match self.rule {
            Some(rule) => format!("{base}, rule {rule}"),
            None => base,
        }
    }
}

impl FromStr for StudyPolicy {
    type Err = RangeError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (name, rule) = match s.split_once('@') {
            Some((name, rule)) => (name, Some(rule.parse::<RangeRule>()?)),
            None => (s, None),
        };
        let kind = if name.trim().eq_ignore_ascii_case(ADAPTIVE_DERIVED) {
            PolicyKind::AdaptiveDerived
        } else if name.trim().eq_ignore_ascii_case(ADAPTIVE_EMPIRICAL) {
            PolicyKind::AdaptiveEmpirical
        } else {
            PolicyKind::Range(name.parse().map_err(|e| match e {
                RangeError::UnknownPolicy(s) => RangeError::UnknownPolicy(format!(
                    "{s}' (or adaptive-derived, the adaptive policy with the table derived from \
                     stage 1, or adaptive-empirical, with the table chosen from the fixed ranges \
                     of stage 2; any of them may end in @both or @either"
                )),
                other => other,
            })?)
        };
        Ok(StudyPolicy { kind, rule })
    }
}

impl fmt::Display for StudyPolicy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.kind {
            PolicyKind::Range(p) => p.fmt(f)?,
            PolicyKind::AdaptiveDerived => f.write_str(ADAPTIVE_DERIVED)?,
            PolicyKind::AdaptiveEmpirical => f.write_str(ADAPTIVE_EMPIRICAL)?,
        }
        match self.rule {
            Some(rule) => write!(f, "@{rule}"),
            None => Ok(()),
        }
    }
}

impl TryFrom<String> for StudyPolicy {
    type Error = RangeError;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl From<StudyPolicy> for String {
    fn from(p: StudyPolicy) -> Self {
        p.to_string()
    }
}

/// The two stages of the paper's study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Stage {
    /// Stage 1, collision research: resolution off, collisions only observed.
    Research,
    /// Stage 2, the algorithm: every policy, resolution on.
    Algorithm,
}

impl Stage {
    /// 1 or 2, as in the paper and in `runs.jsonl`.
    pub fn number(self) -> u8 {
        match self {
            Stage::Research => 1,
            Stage::Algorithm => 2,
        }
    }
}

/// One run of the study: its stage, its rate (index into [`Study::rates`]), its policy
/// (index into [`Study::policies`]; 0 in stage 1, which has no policy) and its simulation
/// number. The derived order (stage, ω, policy, sim) is the canonical order of the run list
/// and of `runs.jsonl`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RunKey {
    /// The stage.
    pub stage: Stage,
    /// Index of ω in [`Study::rates`].
    pub rate: usize,
    /// Index of the policy in [`Study::policies`] (0 in stage 1).
    pub policy: usize,
    /// Simulation number, from 0.
    pub sim: u32,
}

/// A slice of the run list: shard `index` (1-based) of `count`.
///
/// Written `K/N`. Shard K runs the runs at the positions ≡ K − 1 (mod N) of the list of
/// shardable runs ([`Study::shard_runs`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// K, from 1 to `count`.
    pub index: u32,
    /// N ≥ 1.
    pub count: u32,
}

impl Shard {
    /// Whether the run at position `position` of the canonical list belongs to this shard.
    pub fn contains(self, position: usize) -> bool {
        position as u64 % u64::from(self.count) == u64::from(self.index - 1)
    }
}

impl FromStr for Shard {
    type Err = StudyError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || StudyError::BadShard(s.to_string());
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let k: u32 = k.trim().parse().map_err(|_| bad())?;
        let n: u32 = n.trim().parse().map_err(|_| bad())?;
        if n == 0 || k == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { index: k, count: n })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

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
    #[error("policy adaptive-derived needs the ρ table derived from all of stage 1")]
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
}

/// The modelling choices the paper leaves open that a study may change for all its runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelChoices {
    /// How a changed obstacle changes ([`Config::change_mode`]).
    pub change_mode: ChangeMode,
    /// Who yields in a collision ([`Config::yield_rule`]).
    pub yield_rule: YieldRule,
    /// The first radius of the collision area ([`Config::area_radius`]).
    pub area_radius: u32,
    /// Whether a replan frees the partners' slots too ([`Config::free_partner_slots`]).
    pub free_partner_slots: bool,
}

impl Default for ModelChoices {
    fn default() -> Self {
        let c = Config::default();
        Self {
            change_mode: c.change_mode,
            yield_rule: c.yield_rule,
            area_radius: c.area_radius,
            free_partner_slots: c.free_partner_slots,
        }
    }
}

impl ModelChoices {
    /// Whether these are the simulator's defaults.
    pub fn is_default(&self) -> bool {
        *self == ModelChoices::default()
    }
}

/// How the simulations of a study on a given map take their robots from a scenario file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ScenRows {
    /// Simulation s takes the n rows from row s·n on (0-based, wrapping around the file):
    /// every simulation a different instance, and the same instance at every ω.
    Blocks,
    /// Every simulation takes the first n rows (the benchmark's usual reading of a scenario
    /// file); simulations then differ only in their dynamic obstacles and their motion.
    First,
}

impl ScenRows {
    /// The row indices (0-based) of simulation `sim` with `robots` robots and `rows` rows.
    pub fn rows(self, sim: u32, robots: usize, rows: usize) -> impl Iterator<Item = usize> {
        let rows = rows.max(1) as u64;
        let start = match self {
            ScenRows::Blocks => (u64::from(sim) * robots as u64) % rows,
            ScenRows::First => 0,
        };
        (0..robots as u64).map(move |i| ((start + i) % rows) as usize)
    }
}

impl fmt::Display for ScenRows {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ScenRows::Blocks => "blocks",
            ScenRows::First => "first",
        })
    }
}

/// A given map of a study, with its starts and targets from a scenario file or drawn per run.
///
/// The description (file names, size, dynamic share, how rows are taken, and a digest of the
/// contents) is what `study.json` holds; the map itself ([`MapData`]) is read by the caller and
/// attached with [`StudyMap::new`] or [`StudyMap::attach`] (the library reads no file). Two
/// studies on a map are the same when the digests, the dynamic share and the rows agree, not
/// the paths (a folder may be resumed or merged from another working directory).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyMap {
    /// The map file, as given.
    pub file: String,
    /// The scenario file, as given (`None`: starts and targets drawn per run from its seed,
    /// in the largest connected free area, targets assigned at random).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scen: Option<String>,
    /// How the simulations take their rows of the scenario file (`None` without one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scen_rows: Option<ScenRows>,
    /// Rows of the scenario file (0 without one).
    pub scen_len: usize,
    /// Obstacles of the map.
    pub obstacles: usize,
    /// Share of the map's obstacles that are dynamic, in % (the others stay as walls); ω is a
    /// share of the dynamic ones.
    pub dynamic_share: f64,
    /// FNV-1a (64 bits) of the map's cells and the scenario's pairs, as `fnv1a64:` and 16 hex
    /// digits.
    pub digest: String,
    /// The map and pairs the runs use (not in `study.json`).
    #[serde(skip)]
    pub data: Option<Arc<MapData>>,
}

/// The contents of a study's map: the grid and the scenario's (start, goal) pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct MapData {
    /// The map at t = 0.
    pub grid: Grid,
    /// Every row of the scenario file, in order (`None` without one).
    pub pairs: Option<Vec<(Position, Position)>>,
}

/// FNV-1a over the map's size and cells and the pairs: a stable digest of a study's input.
fn digest(data: &MapData) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    eat(&data.grid.width().to_le_bytes());
    eat(&data.grid.height().to_le_bytes());
    for &blocked in data.grid.blocked_cells() {
        eat(&[u8::from(blocked)]);
    }
    if let Some(pairs) = &data.pairs {
        eat(&(pairs.len() as u64).to_le_bytes());
        for (s, g) in pairs {
            for v in [s.x, s.y, g.x, g.y] {
                eat(&v.to_le_bytes());
            }
        }
    }
    format!("fnv1a64:{h:016x}")
}

impl StudyMap {
    /// The description of `data`, read from `file` (and `scen`), with the map's contents
    /// attached. `scen_rows` is kept only with pairs (default [`ScenRows::Blocks`]).
    pub fn new(
        file: String,
        scen: Option<String>,
        scen_rows: Option<ScenRows>,
        dynamic_share: f64,
        data: MapData,
    ) -> StudyMap {
        let scen_len = data.pairs.as_ref().map_or(0, Vec::len);
        let has_pairs = data.pairs.is_some();
        StudyMap {
            file,
            scen: scen.filter(|_| has_pairs),
            scen_rows: has_pairs.then(|| scen_rows.unwrap_or(ScenRows::Blocks)),
            scen_len,
            obstacles: data.grid.obstacle_count(),
            dynamic_share,
            digest: digest(&data),
            data: Some(Arc::new(data)),
        }
    }

    /// Attach the map's contents to a description read from `study.json`, checking them
    /// against its digest.
    ///
    /// # Errors
    /// [`StudyError::MapMismatch`] when `data` is not the map the study was made on.
    pub fn attach(&mut self, data: MapData) -> Result<(), StudyError> {
        let found = digest(&data);
        if found != self.digest {
            return Err(StudyError::MapMismatch {
                expected: self.digest.clone(),
                found,
            });
        }
        self.data = Some(Arc::new(data));
        Ok(())
    }

    /// The map's obstacle share α, in %.
    pub fn obstacle_share(&self, width: u32, height: u32) -> f64 {
        let cells = u64::from(width) * u64::from(height);
        if cells == 0 {
            0.0
        } else {
            self.obstacles as f64 * 100.0 / cells as f64
        }
    }

    /// The (start, target) pairs of simulation `sim` with `robots` robots (`None` without a
    /// scenario file), by [`ScenRows`].
    pub fn pairs_of(&self, sim: u32, robots: usize) -> Option<Vec<(Position, Position)>> {
        let data = self.data.as_ref()?;
        let pairs = data.pairs.as_ref()?;
        let how = self.scen_rows.unwrap_or(ScenRows::Blocks);
        Some(
            how.rows(sim, robots, pairs.len())
                .map(|i| pairs[i])
                .collect(),
        )
    }

    /// Whether two descriptions are of the same study map (digest, dynamic share, rows).
    fn same_as(&self, other: &StudyMap) -> bool {
        self.digest == other.digest
            && same_rate(self.dynamic_share, other.dynamic_share)
            && self.scen_rows == other.scen_rows
            && self.scen_len == other.scen_len
    }
}

impl Default for Study {
    fn default() -> Self {
        let c = Config::default();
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
        }
    }
}

/// splitmix64: a stateless 64-bit mix (Steele, Lea & Flood 2014), stable across platforms.
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of simulation `sim` of a study with master seed `master`: splitmix64 chained over
/// the master seed and `sim`. It depends neither on ω nor on the stage or the policy (common
/// random numbers): simulation s has the same map, starts, targets and obstacle-change stream
/// at every ω and under every policy, only the amount of change differs, so comparisons across
/// ω and between policies are paired.
pub fn run_seed(master: u64, sim: u32) -> u64 {
    splitmix64(splitmix64(master) ^ u64::from(sim))
}

/// Whether two rates are the same ω (up to a rounding in a file).
fn same_rate(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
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
        config.validate().map_err(|e| StudyError::Setting {
            key: e.key,
            message: e.message,
        })
    }

    fn base_config(&self, omega: f64, seed: u64) -> Config {
        Config {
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
                .map_or(Config::default().dynamic_share, |m| m.dynamic_share),
            visibility: self.visibility,
            communication: self.communication,
            change_mode: self.model.change_mode,
            yield_rule: self.model.yield_rule,
            area_radius: self.model.area_radius,
            free_partner_slots: self.model.free_partner_slots,
            ..Config::default()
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

    /// The canonical run list: stage 1 (for each ω, each sim), then stage 2 (for each ω,
    /// each policy, each sim).
    pub fn runs(&self) -> Vec<RunKey> {
        let rates = self.rates.len();
        let mut runs = Vec::with_capacity(rates * self.sims as usize * (1 + self.policies.len()));
        for rate in 0..rates {
            for sim in 0..self.sims {
                runs.push(RunKey {
                    stage: Stage::Research,
                    rate,
                    policy: 0,
                    sim,
                });
            }
        }
        for rate in 0..rates {
            for policy in 0..self.policies.len() {
                for sim in 0..self.sims {
                    runs.push(RunKey {
                        stage: Stage::Algorithm,
                        rate,
                        policy,
                        sim,
                    });
                }
            }
        }
        runs
    }

    /// Whether `key` is a run of the derived-table policy (needs all of stage 1).
    pub fn needs_derived_table(&self, key: &RunKey) -> bool {
        key.stage == Stage::Algorithm
            && self
                .policies
                .get(key.policy)
                .is_some_and(|p| p.needs_derived_table())
    }

    /// Whether `key` is a run of the empirical-table policy (needs the stage-2 runs of `none`
    /// and the fixed ranges).
    pub fn needs_empirical_table(&self, key: &RunKey) -> bool {
        key.stage == Stage::Algorithm
            && self
                .policies
                .get(key.policy)
                .is_some_and(|p| p.needs_empirical_table())
    }

    /// Whether `key` waits for a table made of other runs (derived or empirical): no shard can
    /// run it on its own.
    pub fn needs_table(&self, key: &RunKey) -> bool {
        self.needs_derived_table(key) || self.needs_empirical_table(key)
    }

    /// The runs of shard `shard` (all runs with `None`). The shards split the canonical list
    /// without the runs that wait for a table ([`Study::needs_table`]), which no shard can do
    /// on its own and which are left to the merge: shard K of N takes the runs at the
    /// positions ≡ K − 1 (mod N) of that list.
    pub fn shard_runs(&self, shard: Option<Shard>) -> Vec<RunKey> {
        let runs = self.runs();
        match shard {
            None => runs,
            Some(s) => runs
                .into_iter()
                .filter(|k| !self.needs_table(k))
                .enumerate()
                .filter(|&(i, _)| s.contains(i))
                .map(|(_, k)| k)
                .collect(),
        }
    }

    /// ω of a run.
    pub fn omega(&self, key: &RunKey) -> f64 {
        self.rates[key.rate]
    }

    /// The policy name of a run (`None` in stage 1).
    pub fn policy_name(&self, key: &RunKey) -> Option<String> {
        match key.stage {
            Stage::Research => None,
            Stage::Algorithm => self.policies.get(key.policy).map(|p| p.to_string()),
        }
    }

    /// The seed of a run ([`run_seed`] of the master seed and sim: the same at every ω, stage
    /// and policy).
    pub fn seed_of(&self, key: &RunKey) -> u64 {
        run_seed(self.seed, key.sim)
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
                config.policy = RangePolicy::None;
            }
            Stage::Algorithm => {
                let policy = self.policies[key.policy];
                config.range_rule = policy.rule.unwrap_or(self.range_rule);
                match policy.kind {
                    PolicyKind::Range(p) => config.policy = p,
                    PolicyKind::AdaptiveDerived => {
                        config.policy = RangePolicy::Adaptive(OmegaSource::Estimated);
                        config.range_table =
                            tables.derived.clone().ok_or(StudyError::NoDerivedTable)?;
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
        Ok(config)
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
            omega: self.omega(key),
            sim: key.sim,
            seed: config.seed,
            metrics: outcome.metrics,
            steps,
        };
        Ok((record, outcome.timings))
    }

    /// The run a record belongs to, checked against the study (its ω, policy, sim and seed).
    ///
    /// # Errors
    /// [`StudyError::ForeignRecord`] when the record is not a run of this study.
    pub fn key_of(&self, record: &RunRecord) -> Result<RunKey, StudyError> {
        let key = self.locate(
            record.stage,
            record.policy.as_deref(),
            record.omega,
            record.sim,
        )?;
        let expected = self.seed_of(&key);
        if record.seed != expected {
            return Err(self.foreign(
                record.stage,
                record.policy.as_deref(),
                record.omega,
                record.sim,
                format!("seed {} is not the study's seed {expected}", record.seed),
            ));
        }
        if record.metrics.steps != self.steps || record.metrics.robots as usize != self.robots {
            return Err(self.foreign(
                record.stage,
                record.policy.as_deref(),
                record.omega,
                record.sim,
                format!(
                    "{} steps and {} robots, not the study's {} and {}",
                    record.metrics.steps, record.metrics.robots, self.steps, self.robots
                ),
            ));
        }
        if (key.stage == Stage::Research)
            && record.steps.as_ref().is_none_or(|s| {
                s.collisions_found.len() != self.steps as usize
                    || s.collisions_repeated.len() != self.steps as usize
            })
        {
            return Err(self.foreign(
                record.stage,
                record.policy.as_deref(),
                record.omega,
                record.sim,
                format!("a stage-1 record needs its {} per-step counts", self.steps),
            ));
        }
        Ok(key)
    }

    /// The run named by stage, policy name, ω and sim (as in `runs.jsonl` and
    /// `timings.jsonl`).
    ///
    /// # Errors
    /// [`StudyError::ForeignRecord`] when the study has no such run.
    pub fn locate(
        &self,
        stage: u8,
        policy: Option<&str>,
        omega: f64,
        sim: u32,
    ) -> Result<RunKey, StudyError> {
        let fail = |m: String| Err(self.foreign(stage, policy, omega, sim, m));
        let stage_value = match stage {
            1 => Stage::Research,
            2 => Stage::Algorithm,
            _ => return fail("the stage is 1 or 2".into()),
        };
        let Some(rate) = self.rates.iter().position(|&w| same_rate(w, omega)) else {
            return fail("the study has no such rate ω".into());
        };
        if sim >= self.sims {
            return fail(format!(
                "the study has {} simulations per setting",
                self.sims
            ));
        }
        let policy_index = match (stage_value, policy) {
            (Stage::Research, None) => 0,
            (Stage::Research, Some(_)) => return fail("a stage-1 run has no policy".into()),
            (Stage::Algorithm, None) => return fail("a stage-2 run needs a policy".into()),
            (Stage::Algorithm, Some(name)) => {
                let parsed: Result<StudyPolicy, _> = name.parse();
                match parsed
                    .ok()
                    .and_then(|p| self.policies.iter().position(|&q| q == p))
                {
                    Some(i) => i,
                    None => return fail("the study has no such policy".into()),
                }
            }
        };
        Ok(RunKey {
            stage: stage_value,
            rate,
            policy: policy_index,
            sim,
        })
    }

    fn foreign(
        &self,
        stage: u8,
        policy: Option<&str>,
        omega: f64,
        sim: u32,
        message: String,
    ) -> StudyError {
        StudyError::ForeignRecord {
            stage,
            policy: policy.unwrap_or("-").to_string(),
            omega,
            sim,
            message,
        }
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
    }

    /// The index of the `none` policy (the baseline of the reduction factors), if studied.
    pub fn baseline(&self) -> Option<usize> {
        self.policies.iter().position(|p| p.is_baseline())
    }
}

/// The ρ tables made of other runs, for the policies that wait for them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tables {
    /// The table derived from stage 1 ([`Stage1::table`]), for `adaptive-derived`.
    pub derived: Option<RangeTable>,
    /// The empirical table ([`empirical_table`]), for `adaptive-empirical`.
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

/// Stage 1's per-step counts of one run (for the paper's Fig. 4 and 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepSeries {
    /// Collisions found at each step t = 1… (pairs).
    pub collisions_found: Vec<u32>,
    /// Of those, the ones found at the step before too.
    pub collisions_repeated: Vec<u32>,
}

/// One finished run, as a line of `runs.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// 1 or 2.
    pub stage: u8,
    /// The policy name (`None` in stage 1).
    pub policy: Option<String>,
    /// ω, in % per step.
    pub omega: f64,
    /// Simulation number, from 0.
    pub sim: u32,
    /// The run's seed ([`run_seed`]).
    pub seed: u64,
    /// The run's totals.
    pub metrics: RunMetrics,
    /// Stage 1 only: the per-step collision counts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<StepSeries>,
}

/// The realised share of stage 1's predictions at one rate: per rank r = 1…[`RANKS`], the
/// predictions summed over the rate's runs (each counted once, at its first sighting), how
/// many of them happened, and the 95 % interval of the share over the simulations.
#[derive(Debug, Clone, PartialEq)]
pub struct RankShares {
    /// ω.
    pub omega: f64,
    /// Σ predicted collisions at rank r (index r − 1).
    pub predicted: [u64; RANKS],
    /// Σ of those that happened.
    pub realized: [u64; RANKS],
    /// The percentile bootstrap 95 % interval of p_r, the simulations resampled (`None` with
    /// no prediction at r).
    pub bounds: [Option<Bounds>; RANKS],
}

impl RankShares {
    /// The shares of the runs `per_sim` (one run per simulation) at rate ω, the bootstrap
    /// seeded by `seed`.
    pub fn of<'a>(
        omega: f64,
        per_sim: impl IntoIterator<Item = &'a RunMetrics>,
        seed: u64,
    ) -> Self {
        let runs: Vec<&RunMetrics> = per_sim.into_iter().collect();
        let mut shares = RankShares {
            omega,
            predicted: [0; RANKS],
            realized: [0; RANKS],
            bounds: [None; RANKS],
        };
        for r in &runs {
            for i in 0..RANKS {
                shares.predicted[i] += r.rank_predicted[i];
                shares.realized[i] += r.rank_realized[i];
            }
        }
        for i in 0..RANKS {
            let units: Vec<(f64, f64)> = runs
                .iter()
                .map(|r| (r.rank_realized[i] as f64, r.rank_predicted[i] as f64))
                .collect();
            if shares.predicted[i] > 0 {
                shares.bounds[i] = bootstrap_ratio(&units, BOOTSTRAP_RESAMPLES, seed);
            }
        }
        shares
    }

    /// p_r(ω) = Σ realised / Σ predicted at rank r (1-based), `None` with no prediction at r
    /// (or r outside 1…[`RANKS`]).
    pub fn share(&self, rank: usize) -> Option<f64> {
        if rank == 0 || rank > RANKS {
            return None;
        }
        let (p, r) = (self.predicted[rank - 1], self.realized[rank - 1]);
        (p > 0).then(|| r as f64 / p as f64)
    }

    /// The lower end of p_r's 95 % interval (`None` with no prediction at r).
    pub fn low(&self, rank: usize) -> Option<f64> {
        self.bounds.get(rank.checked_sub(1)?)?.map(|b| b.low)
    }

    /// The upper end of p_r's 95 % interval.
    pub fn high(&self, rank: usize) -> Option<f64> {
        self.bounds.get(rank.checked_sub(1)?)?.map(|b| b.high)
    }
}

/// How a derived ρ came about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DerivedBy {
    /// The largest r ≤ 5 whose ranks 1…r all have the lower bound of p_j ≥ θ.
    Threshold,
    /// Rank 1 already fails: the floor ρ = 1 (the nearest collision is always resolved).
    Floor,
    /// No prediction at any rank (no collision seen): ρ = 5, resolve all.
    NoPredictions,
    /// Lowered to the ρ of a smaller ω: a faster-changing map never earns a longer range.
    Monotone,
}

impl DerivedBy {
    /// A short name for tables: `threshold`, `floor`, `no-predictions` or `monotone`.
    pub fn name(self) -> &'static str {
        match self {
            DerivedBy::Threshold => "threshold",
            DerivedBy::Floor => "floor",
            DerivedBy::NoPredictions => "no-predictions",
            DerivedBy::Monotone => "monotone",
        }
    }
}

/// The derived-table rule at one rate: ρ(ω) = the largest r in 1…[`MAX_DERIVED_RANGE`] such
/// that for every rank j ≤ r the lower end of the 95 % interval of p_j(ω) is ≥ θ (ρ = r
/// resolves ranks 1…r, so all of them must be likely to come true); ranks without predictions
/// pass; 1 if rank 1 fails (the nearest collision is always resolved);
/// [`MAX_DERIVED_RANGE`] if there is no prediction at all (nothing says far collisions vanish,
/// so nothing is left out: the paper's value at ω = 0). [`Stage1::from_records`] then makes
/// the rates' values non-increasing in ω ([`DerivedBy::Monotone`]).
pub fn derive_range(shares: &RankShares, theta: f64) -> (u32, DerivedBy) {
    let max = MAX_DERIVED_RANGE as usize;
    if (1..=max).all(|r| shares.share(r).is_none()) {
        return (MAX_DERIVED_RANGE, DerivedBy::NoPredictions);
    }
    let mut rho = 0;
    for r in 1..=max {
        if shares.share(r).is_some() && shares.low(r).is_none_or(|low| low < theta) {
            break;
        }
        rho = r as u32;
    }
    if rho == 0 {
        (1, DerivedBy::Floor)
    } else {
        (rho, DerivedBy::Threshold)
    }
}

/// The first rule of the model, for comparison: the largest r ≤ [`MAX_DERIVED_RANGE`] with the
/// point share p_r ≥ θ, ranks below r not looked at; 1 if none, 5 without predictions.
pub fn derive_range_first_rule(shares: &RankShares, theta: f64) -> u32 {
    let max = MAX_DERIVED_RANGE as usize;
    if (1..=max).all(|r| shares.share(r).is_none()) {
        return MAX_DERIVED_RANGE;
    }
    (1..=max)
        .rev()
        .find(|&r| shares.share(r).is_some_and(|p| p >= theta))
        .map_or(1, |r| r as u32)
}

/// The derived ρ table as upper bounds: the bound of ω_i is the midpoint between ω_i and
/// ω_{i+1} (the last one [`LAST_BOUND`]); neighbouring rows with the same ρ are joined.
/// `rates` must be strictly increasing and as long as `ranges`.
///
/// # Errors
/// As [`RangeTable::new`] (empty, or rates not increasing).
pub fn derived_table(rates: &[f64], ranges: &[u32]) -> Result<RangeTable, RangeError> {
    let mut rows: Vec<(f64, u32)> = Vec::new();
    for (i, (&omega, &rho)) in rates.iter().zip(ranges).enumerate() {
        let bound = match rates.get(i + 1) {
            Some(next) => (omega + next) / 2.0,
            None => LAST_BOUND.max(omega),
        };
        match rows.last_mut() {
            Some(last) if last.1 == rho => last.0 = bound,
            _ => rows.push((bound, rho)),
        }
    }
    RangeTable::new(rows)
}

/// Stage 1 per rate and step: the mean collisions per robot (2 × pairs / n) and the mean
/// repeated collisions (pairs), over the rate's simulations.
#[derive(Debug, Clone, PartialEq)]
pub struct Stage1Row {
    /// Index of ω in the study's rates.
    pub rate: usize,
    /// ω.
    pub omega: f64,
    /// The step t, from 1.
    pub t: u32,
    /// Collisions per robot at step t.
    pub collisions_per_robot: Interval,
    /// Repeated collisions at step t.
    pub repeated: Interval,
}

/// One row of the derived table beside the paper's Table II.
#[derive(Debug, Clone, PartialEq)]
pub struct DerivedRow {
    /// ω.
    pub omega: f64,
    /// The realised shares at ω.
    pub shares: RankShares,
    /// The derived ρ.
    pub rho: u32,
    /// How it came about.
    pub by: DerivedBy,
    /// The paper's ρ at ω (Table II as upper bounds, [`RangeTable::paper`]).
    pub paper: u32,
}

/// The results of stage 1.
#[derive(Debug, Clone)]
pub struct Stage1 {
    /// Per rate and step, in order (ω, t).
    pub steps: Vec<Stage1Row>,
    /// Per rate: p_r, the derived ρ and the paper's.
    pub derived: Vec<DerivedRow>,
    /// The derived table, as upper bounds.
    pub table: RangeTable,
}

impl Stage1 {
    /// Stage 1's results from its records (`(key, record)` pairs of stage 1; others are
    /// ignored). Rates without a record give no step rows and ρ = 5 (no predictions).
    pub fn from_records<'a>(
        study: &Study,
        records: impl IntoIterator<Item = (RunKey, &'a RunRecord)>,
    ) -> Stage1 {
        let mut by_rate: Vec<Vec<&RunRecord>> = vec![Vec::new(); study.rates.len()];
        for (key, record) in records {
            if key.stage == Stage::Research && key.rate < by_rate.len() {
                by_rate[key.rate].push(record);
            }
        }
        let robots = study.robots.max(1) as f64;
        let mut steps = Vec::new();
        let mut derived = Vec::new();
        for (rate, runs) in by_rate.iter().enumerate() {
            let omega = study.rates[rate];
            let series: Vec<&StepSeries> = runs.iter().filter_map(|r| r.steps.as_ref()).collect();
            let len = series
                .iter()
                .map(|s| s.collisions_found.len().min(s.collisions_repeated.len()))
                .min()
                .unwrap_or(0);
            for i in 0..len {
                let per_robot: Vec<f64> = series
                    .iter()
                    .map(|s| 2.0 * f64::from(s.collisions_found[i]) / robots)
                    .collect();
                let repeated: Vec<f64> = series
                    .iter()
                    .map(|s| f64::from(s.collisions_repeated[i]))
                    .collect();
                steps.push(Stage1Row {
                    rate,
                    omega,
                    t: i as u32 + 1,
                    collisions_per_robot: Interval::of(&per_robot),
                    repeated: Interval::of(&repeated),
                });
            }
            let shares = RankShares::of(omega, runs.iter().map(|r| &r.metrics), study.seed);
            let (mut rho, mut by) = derive_range(&shares, study.theta);
            if let Some(last) = derived.last() {
                let last: &DerivedRow = last;
                if rho > last.rho {
                    (rho, by) = (last.rho, DerivedBy::Monotone);
                }
            }
            derived.push(DerivedRow {
                omega,
                shares,
                rho,
                by,
                paper: RangeTable::paper().lookup(omega),
            });
        }
        let ranges: Vec<u32> = derived.iter().map(|d| d.rho).collect();
        // The study's rates are validated increasing, so the table is well formed; a study
        // that is not falls back to a one-row table.
        let table = derived_table(&study.rates, &ranges).unwrap_or_else(|_| {
            RangeTable::new(vec![(LAST_BOUND, ranges.first().copied().unwrap_or(1))])
                .unwrap_or_else(|_| RangeTable::paper())
        });
        Stage1 {
            steps,
            derived,
            table,
        }
    }

    /// Per rate: the mean over steps (and simulations) of the repeated collisions per step,
    /// and the peak over steps of the mean curve.
    pub fn repeat_levels(&self, study: &Study) -> Vec<RepeatLevel> {
        (0..study.rates.len())
            .filter_map(|rate| {
                let means: Vec<f64> = self
                    .steps
                    .iter()
                    .filter(|s| s.rate == rate)
                    .filter_map(|s| s.repeated.mean)
                    .collect();
                (!means.is_empty()).then(|| RepeatLevel {
                    omega: study.rates[rate],
                    mean: means.iter().sum::<f64>() / means.len() as f64,
                    peak: means.iter().copied().fold(0.0, f64::max),
                })
            })
            .collect()
    }
}

/// The level of the repeated collisions per step at one rate (the paper's Fig. 5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RepeatLevel {
    /// ω.
    pub omega: f64,
    /// Mean over all steps of the mean repeated collisions per step.
    pub mean: f64,
    /// Largest mean repeated collisions at any one step.
    pub peak: f64,
}

/// The smallest ω of `levels` from which on (for it and every larger ω) `level` is below 1
/// (the paper: "at higher frequencies less than one collision recurs", ω ≈ 5). `None` when
/// even the largest ω repeats one collision per step or more.
pub fn repeat_threshold(
    levels: &[RepeatLevel],
    level: impl Fn(&RepeatLevel) -> f64,
) -> Option<f64> {
    let mut threshold = None;
    for l in levels.iter().rev() {
        if level(l) < 1.0 {
            threshold = Some(l.omega);
        } else {
            break;
        }
    }
    threshold
}

/// Stage 2 per rate and policy: means and 95 % intervals over the simulations.
#[derive(Debug, Clone, PartialEq)]
pub struct Stage2Row {
    /// Index of ω in the study's rates.
    pub rate: usize,
    /// ω.
    pub omega: f64,
    /// Index of the policy in the study's policies.
    pub policy: usize,
    /// Runs aggregated.
    pub runs: usize,
    /// cs: calls of the collision avoidance function.
    pub cs: Interval,
    /// cf: calls of the collision search function.
    pub cf: Interval,
    /// Collisions found before avoidance.
    pub collisions_found: Interval,
    /// Collisions in range left unresolved.
    pub collisions_unresolved: Interval,
    /// Avoidance calls that found no resolution.
    pub failed_resolutions: Interval,
    /// Replans because a path was blocked.
    pub replans: Interval,
    /// Safety waits of the motion-control check.
    pub safety_waits: Interval,
    /// Collisions in the executed motion (must be 0).
    pub executed_collisions: Interval,
    /// Arrival rate arrived / n, computed from the counts.
    pub arrival_rate: Interval,
    /// Makespan, over the runs where every robot arrived (its `n` says how many).
    pub makespan: Interval,
    /// Sum of path lengths (moves).
    pub sum_of_path_lengths: Interval,
    /// Sum of costs (arrival times).
    pub sum_of_costs: Interval,
    /// Surprises: moves refused by an obstacle the robot did not know of (0 with global
    /// knowledge; not among [`STAGE2_METRICS`], so that `stage2.csv` keeps its columns).
    pub surprises: Interval,
    /// Slots overdrawn per run (0 under the range rule `both`).
    pub overdrawn: Interval,
}

/// The metric columns of [`Stage2Row`], in the order of `stage2.csv`.
pub const STAGE2_METRICS: [&str; 13] = [
    "cs",
    "cf",
    "collisions_found",
    "collisions_unresolved",
    "failed_resolutions",
    "replans",
    "safety_waits",
    "executed_collisions",
    "arrival_rate",
    "makespan",
    "sum_of_path_lengths",
    "sum_of_costs",
    "overdrawn",
];

impl Stage2Row {
    /// The interval of a metric by its name in [`STAGE2_METRICS`].
    pub fn metric(&self, name: &str) -> Option<&Interval> {
        Some(match name {
            "cs" => &self.cs,
            "cf" => &self.cf,
            "collisions_found" => &self.collisions_found,
            "collisions_unresolved" => &self.collisions_unresolved,
            "failed_resolutions" => &self.failed_resolutions,
            "replans" => &self.replans,
            "safety_waits" => &self.safety_waits,
            "executed_collisions" => &self.executed_collisions,
            "arrival_rate" => &self.arrival_rate,
            "makespan" => &self.makespan,
            "sum_of_path_lengths" => &self.sum_of_path_lengths,
            "sum_of_costs" => &self.sum_of_costs,
            "surprises" => &self.surprises,
            "overdrawn" => &self.overdrawn,
            _ => return None,
        })
    }

    /// Stage 2's rows from its records, in order (ω, policy); settings without records are
    /// left out. Only counts are read from the records (arrival rate = arrived / robots), so
    /// the result does not depend on how floats were rounded in a file.
    pub fn from_records<'a>(
        study: &Study,
        records: impl IntoIterator<Item = (RunKey, &'a RunRecord)>,
    ) -> Vec<Stage2Row> {
        let np = study.policies.len();
        let mut cells: Vec<Vec<&RunMetrics>> = vec![Vec::new(); study.rates.len() * np];
        for (key, record) in records {
            if key.stage == Stage::Algorithm && key.rate < study.rates.len() && key.policy < np {
                cells[key.rate * np + key.policy].push(&record.metrics);
            }
        }
        let mut rows = Vec::new();
        for (i, runs) in cells.iter().enumerate() {
            if runs.is_empty() {
                continue;
            }
            let of = |name: &str| {
                Interval::of(
                    &runs
                        .iter()
                        .filter_map(|m| run_metric(m, name))
                        .collect::<Vec<_>>(),
                )
            };
            let (rate, policy) = (i / np, i % np);
            rows.push(Stage2Row {
                rate,
                omega: study.rates[rate],
                policy,
                runs: runs.len(),
                cs: of("cs"),
                cf: of("cf"),
                collisions_found: of("collisions_found"),
                collisions_unresolved: of("collisions_unresolved"),
                failed_resolutions: of("failed_resolutions"),
                replans: of("replans"),
                safety_waits: of("safety_waits"),
                executed_collisions: of("executed_collisions"),
                arrival_rate: of("arrival_rate"),
                makespan: of("makespan"),
                sum_of_path_lengths: of("sum_of_path_lengths"),
                sum_of_costs: of("sum_of_costs"),
                surprises: of("surprises"),
                overdrawn: of("overdrawn"),
            });
        }
        rows
    }
}

/// A band of rates for the reduction factors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Band {
    /// Every ω.
    All,
    /// ω < 5 (the paper's ω ≤ 4).
    Low,
    /// ω ≥ 5.
    High,
}

impl Band {
    /// The three bands, in report order.
    pub const ALL: [Band; 3] = [Band::All, Band::Low, Band::High];

    /// Whether ω is in the band.
    pub fn contains(self, omega: f64) -> bool {
        match self {
            Band::All => true,
            Band::Low => omega < HIGH_RATE,
            Band::High => omega >= HIGH_RATE,
        }
    }

    /// `all`, `low` or `high`.
    pub fn name(self) -> &'static str {
        match self {
            Band::All => "all",
            Band::Low => "low",
            Band::High => "high",
        }
    }
}

/// A reduction factor of a policy against the baseline `none`, in two readings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reduction {
    /// Σ_ω mean(baseline) / Σ_ω mean(policy): the ratio of the total computation over the
    /// band (the headline reading). `None` when the policy's total is 0 or the band is empty.
    pub ratio_of_totals: Option<f64>,
    /// The mean over ω of mean(baseline) / mean(policy), over the rates where the policy's
    /// mean is above 0. `None` with no such rate.
    pub mean_of_ratios: Option<f64>,
    /// Rates in the band.
    pub rates: usize,
    /// Rates left out of the mean of ratios (policy mean 0).
    pub skipped: usize,
}

/// The reduction factor from per-rate `(baseline mean, policy mean)` pairs.
pub fn reduction(pairs: &[(f64, f64)]) -> Reduction {
    let base: f64 = pairs.iter().map(|p| p.0).sum();
    let pol: f64 = pairs.iter().map(|p| p.1).sum();
    let ratios: Vec<f64> = pairs
        .iter()
        .filter(|p| p.1 > 0.0)
        .map(|p| p.0 / p.1)
        .collect();
    Reduction {
        ratio_of_totals: (!pairs.is_empty() && pol > 0.0).then(|| base / pol),
        mean_of_ratios: (!ratios.is_empty())
            .then(|| ratios.iter().sum::<f64>() / ratios.len() as f64),
        rates: pairs.len(),
        skipped: pairs.len() - ratios.len(),
    }
}

/// The reduction factor of `policy` against the study's `none` for `metric` (a name of
/// [`STAGE2_METRICS`], e.g. `cs`) over the rates of `band` where both have results. `None`
/// without a `none` policy.
pub fn policy_reduction(
    study: &Study,
    rows: &[Stage2Row],
    policy: usize,
    metric: &str,
    band: Band,
) -> Option<Reduction> {
    let baseline = study.baseline()?;
    let mean = |rate: usize, p: usize| {
        rows.iter()
            .find(|r| r.rate == rate && r.policy == p)
            .and_then(|r| r.metric(metric))
            .and_then(|i| i.mean)
    };
    let pairs: Vec<(f64, f64)> = (0..study.rates.len())
        .filter(|&rate| band.contains(study.rates[rate]))
        .filter_map(|rate| Some((mean(rate, baseline)?, mean(rate, policy)?)))
        .collect();
    Some(reduction(&pairs))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> Study {
        Study {
            width: 16,
            height: 16,
            robots: 6,
            rates: vec![0.0, 5.0, 30.0],
            steps: 25,
            sims: 2,
            ..Study::default()
        }
    }

    #[test]
    fn seeds_are_stable_and_distinct() {
        // Pinned: a change of the derivation changes every published result.
        const PINNED: u64 = 0x5e41_ab08_7439_611e; // splitmix64(splitmix64(1) ^ 0)
        assert_eq!(run_seed(1, 0), PINNED);
        let mut seen = std::collections::HashSet::new();
        for master in [0, 1, 2] {
            for sim in 0..500 {
                assert!(seen.insert(run_seed(master, sim)), "{master} {sim}");
            }
        }
        // Common random numbers: the same seed for a simulation at every ω, in both stages
        // and under every policy.
        let s = small();
        let runs = s.runs();
        for sim in 0..s.sims {
            let seeds: std::collections::BTreeSet<u64> = runs
                .iter()
                .filter(|k| k.sim == sim)
                .map(|k| s.seed_of(k))
                .collect();
            assert_eq!(seeds.len(), 1, "sim {sim}: {seeds:?}");
        }
        let of_sim = |sim| s.seed_of(runs.iter().find(|k| k.sim == sim).unwrap());
        assert_ne!(of_sim(0), of_sim(1));
    }

    #[test]
    fn splitmix_matches_the_reference() {
        // First outputs of the reference splitmix64 seeded with 0 (state advanced by the
        // golden gamma before mixing).
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(0x9E37_79B9_7F4A_7C15), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn run_list_is_canonical_and_shards_partition_it() {
        let s = small();
        let runs = s.runs();
        assert_eq!(runs.len(), 3 * 2 + 3 * 12 * 2);
        assert!(
            runs.windows(2).all(|w| w[0] < w[1]),
            "sorted, no duplicates"
        );
        for n in 1..5 {
            let mut all: Vec<RunKey> = (1..=n)
                .flat_map(|k| s.shard_runs(Some(Shard { index: k, count: n })))
                .collect();
            all.sort();
            let expected: Vec<RunKey> = runs
                .iter()
                .copied()
                .filter(|k| !s.needs_derived_table(k) && !s.needs_empirical_table(k))
                .collect();
            assert_eq!(all, expected, "{n} shards");
            let sizes: Vec<usize> = (1..=n)
                .map(|k| s.shard_runs(Some(Shard { index: k, count: n })).len())
                .collect();
            let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
            assert!(hi - lo <= 1, "balanced: {sizes:?}");
        }
        assert_eq!(s.shard_runs(None), runs);
    }

    #[test]
    fn shards_parse() {
        assert_eq!(
            "2/3".parse::<Shard>().unwrap(),
            Shard { index: 2, count: 3 }
        );
        for bad in ["3/2", "0/2", "1/0", "1", "a/b", "-1/2", ""] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn policies_parse_with_the_derived_one() {
        for s in [
            "none",
            "fixed:2",
            "adaptive",
            "adaptive-derived",
            "window:5",
            "window:adaptive",
            "adaptive-empirical",
            "fixed:1@either",
            "adaptive-derived@both",
            "window:5@either",
        ] {
            assert_eq!(s.parse::<StudyPolicy>().unwrap().to_string(), s);
        }
        let e = "lazy".parse::<StudyPolicy>().unwrap_err().to_string();
        assert!(e.contains("adaptive-derived"), "{e}");
        assert!("fixed:0".parse::<StudyPolicy>().is_err());
        assert!("fixed:1@any".parse::<StudyPolicy>().is_err());
        let p: StudyPolicy = "fixed:1@either".parse().unwrap();
        assert_eq!(p.rule, Some(RangeRule::Either));
        assert_eq!(p.label(), "fixed ρ = 1, rule either");
    }

    #[test]
    fn a_policy_runs_under_its_own_rule_or_the_studys() {
        let s = Study {
            policies: vec![
                "none".parse().unwrap(),
                "fixed:1".parse().unwrap(),
                "fixed:1@either".parse().unwrap(),
            ],
            range_rule: RangeRule::Both,
            ..small()
        };
        let rule_of = |policy| {
            let key = RunKey {
                stage: Stage::Algorithm,
                rate: 0,
                policy,
                sim: 0,
            };
            s.config(&key, &Tables::default()).unwrap().range_rule
        };
        assert_eq!(
            [rule_of(0), rule_of(1), rule_of(2)],
            [RangeRule::Both, RangeRule::Both, RangeRule::Either]
        );
        let either = Study {
            range_rule: RangeRule::Either,
            ..s.clone()
        };
        let key = RunKey {
            stage: Stage::Algorithm,
            rate: 0,
            policy: 1,
            sim: 0,
        };
        assert_eq!(
            either.config(&key, &Tables::default()).unwrap().range_rule,
            RangeRule::Either
        );
        assert!(!s.same_as(&either));
        // The empirical table needs none and a fixed range.
        let lone = Study {
            policies: vec!["adaptive-empirical".parse().unwrap()],
            ..small()
        };
        assert!(lone.validate().is_err());
    }

    #[test]
    fn the_empirical_table_takes_the_smallest_range_within_the_tolerance() {
        // none, fixed:1, fixed:2 at two rates; per sim the safety waits and sum of costs.
        let s = Study {
            rates: vec![0.0, 10.0],
            sims: 4,
            policies: vec![
                "none".parse().unwrap(),
                "fixed:1".parse().unwrap(),
                "fixed:2".parse().unwrap(),
            ],
            tolerance: Tolerance {
                safety_waits: 1.0,
                sum_of_costs: 0.5,
            },
            ..small()
        };
        // (rate, policy) → (safety waits, sum of costs) in every simulation.
        let price = |rate: usize, policy: usize| match (rate, policy) {
            (_, 0) => (0, 1000),
            (0, 1) => (1, 1004), // within: +1 wait, +0.4 %
            (0, 2) => (0, 1000),
            (1, 1) => (3, 1000), // +3 waits: out
            (1, 2) => (0, 1010), // +1 %: out
            _ => unreachable!(),
        };
        let mut records = Vec::new();
        for rate in 0..2 {
            for policy in 0..3 {
                for sim in 0..4 {
                    let (waits, cost) = price(rate, policy);
                    let key = RunKey {
                        stage: Stage::Algorithm,
                        rate,
                        policy,
                        sim,
                    };
                    let metrics = RunMetrics {
                        safety_waits: waits,
                        sum_of_costs: cost,
                        ..RunMetrics::default()
                    };
                    let record = RunRecord {
                        stage: 2,
                        policy: Some(s.policies[policy].to_string()),
                        omega: s.rates[rate],
                        sim,
                        seed: s.seed_of(&key),
                        metrics,
                        steps: None,
                    };
                    records.push((key, record));
                }
            }
        }
        let paired = PairedRuns::from_records(&s, records.iter().map(|(k, r)| (*k, r)));
        let e = empirical_table(&s, &paired).unwrap();
        let chosen: Vec<(u32, bool)> = e.rows.iter().map(|r| (r.rho, r.within)).collect();
        assert_eq!(chosen, [(1, true), (2, false)]);
        assert_eq!(e.table.rows(), &[(5.0, 1), (100.0, 2)]);
        let c = &e.rows[1].candidates[1];
        assert_eq!((c.rho, c.sum_of_costs.mean), (2, Some(1.0)));
        // A tighter tolerance moves ω = 0 to ρ = 2.
        let strict = Study {
            tolerance: Tolerance {
                safety_waits: 0.5,
                sum_of_costs: 0.5,
            },
            ..s.clone()
        };
        assert_eq!(empirical_table(&strict, &paired).unwrap().rows[0].rho, 2);
    }

    #[test]
    fn t_quantiles() {
        assert!((t_quantile_95(1) - 12.7062).abs() < 1e-4);
        assert!((t_quantile_95(30) - 2.0423).abs() < 1e-4);
        // df 49 (50 sims): 2.0096; df 120: 1.9799; large: 1.96.
        assert!((t_quantile_95(49) - 2.0096).abs() < 1e-3);
        assert!((t_quantile_95(120) - 1.9799).abs() < 1e-3);
        assert!((t_quantile_95(1_000_000) - 1.96).abs() < 1e-3);
        assert!(t_quantile_95(0).is_infinite());
    }

    #[test]
    fn intervals() {
        let i = Interval::of(&[1.0, 2.0, 3.0]);
        assert_eq!(i.mean, Some(2.0));
        // s = 1, n = 3: 4.3027 / √3.
        let hw = i.half_width.unwrap();
        assert!((hw - 4.3027 / 3f64.sqrt()).abs() < 1e-9);
        assert!((i.low().unwrap() - (2.0 - hw)).abs() < 1e-12);
        let one = Interval::of(&[5.0]);
        assert_eq!(
            (one.mean, one.half_width, one.low()),
            (Some(5.0), None, None)
        );
        let none = Interval::of(&[]);
        assert_eq!((none.n, none.mean), (0, None));
        let flat = Interval::of(&[4.0; 10]);
        assert_eq!(flat.half_width, Some(0.0));
    }

    /// Shares at one rate from `sims` simulations that each predicted and realised, rank by
    /// rank, what `pairs` says (so the bootstrap over the simulations has no spread).
    fn shares_over(sims: usize, pairs: &[(u64, u64)]) -> RankShares {
        let runs: Vec<RunMetrics> = (0..sims)
            .map(|_| {
                let mut m = RunMetrics::default();
                for (i, &(p, r)) in pairs.iter().enumerate() {
                    m.rank_predicted[i] = p;
                    m.rank_realized[i] = r;
                }
                m
            })
            .collect();
        RankShares::of(1.0, &runs, 7)
    }

    fn shares(pairs: &[(u64, u64)]) -> RankShares {
        shares_over(10, pairs)
    }

    #[test]
    fn derived_rule_needs_every_rank_up_to_rho() {
        // The largest r such that every rank j ≤ r has p_j ≥ θ (here each p_j is the same in
        // every simulation, so its lower bound is p_j itself).
        let s = shares(&[(10, 9), (10, 6), (10, 4), (10, 1)]);
        assert_eq!(derive_range(&s, 0.5), (2, DerivedBy::Threshold));
        assert_eq!(derive_range(&s, 0.4), (3, DerivedBy::Threshold));
        assert_eq!(
            derive_range(&s, 0.6),
            (2, DerivedBy::Threshold),
            "θ is inclusive"
        );
        // A far rank that comes true more often than a near one does not count: ρ = 2 would
        // resolve rank 1 too, which rarely comes true.
        let s = shares(&[(10, 4), (10, 6)]);
        assert_eq!(derive_range(&s, 0.5), (1, DerivedBy::Floor));
        assert_eq!(
            derive_range_first_rule(&s, 0.5),
            2,
            "the first rule looked at rank 2 alone"
        );
        let s = shares(&[(10, 9), (10, 4), (10, 6)]);
        assert_eq!(derive_range(&s, 0.5).0, 1);
        assert_eq!(derive_range_first_rule(&s, 0.5), 3);
        // No predictions at all: 5.
        assert_eq!(
            derive_range(&shares(&[]), 0.5),
            (5, DerivedBy::NoPredictions)
        );
        // Capped at 5 even when ranks 6–8 qualify.
        let s = shares(&[(1, 1); 8]);
        assert_eq!(derive_range(&s, 1.0), (5, DerivedBy::Threshold));
        // Ranks without predictions pass.
        let s = shares(&[(10, 10), (0, 0)]);
        assert_eq!(derive_range(&s, 0.5), (5, DerivedBy::Threshold));
    }

    #[test]
    fn derived_rule_reads_the_lower_bound_over_simulations() {
        // p_1 = 0.6 pooled, but the simulations disagree (one realises all, one none): the
        // lower end of its interval is below θ = 0.5, so even rank 1 does not qualify.
        let runs: Vec<RunMetrics> = [(10, 10), (10, 2), (10, 0), (10, 10)]
            .iter()
            .map(|&(p, r)| {
                let mut m = RunMetrics::default();
                m.rank_predicted[0] = p;
                m.rank_realized[0] = r;
                m
            })
            .collect();
        let s = RankShares::of(1.0, &runs, 7);
        assert_eq!(s.share(1), Some(0.55));
        assert!(s.low(1).unwrap() < 0.5 && s.high(1).unwrap() > 0.55);
        assert_eq!(derive_range(&s, 0.5), (1, DerivedBy::Floor));
        assert_eq!(derive_range_first_rule(&s, 0.5), 1);
        // The same shares with no spread qualify.
        assert_eq!(
            derive_range(&shares(&[(10, 6)]), 0.5),
            (5, DerivedBy::Threshold)
        );
    }

    #[test]
    fn derived_table_never_grows_with_omega() {
        // Stage-1 records whose shares rise again at a high rate: the derived ρ stays at the
        // lower value of the rate before (monotone).
        let s = Study {
            rates: vec![0.0, 5.0, 30.0],
            sims: 3,
            ..small()
        };
        let p_at = [(10, 9), (10, 2), (10, 9)];
        let mut records = Vec::new();
        for (rate, &(p, r)) in p_at.iter().enumerate() {
            for sim in 0..3 {
                let mut m = RunMetrics::default();
                for k in 0..RANKS {
                    m.rank_predicted[k] = p;
                    m.rank_realized[k] = r;
                }
                let key = RunKey {
                    stage: Stage::Research,
                    rate,
                    policy: 0,
                    sim,
                };
                let record = RunRecord {
                    stage: 1,
                    policy: None,
                    omega: s.rates[rate],
                    sim,
                    seed: s.seed_of(&key),
                    metrics: m,
                    steps: None,
                };
                records.push((key, record));
            }
        }
        let stage1 = Stage1::from_records(&s, records.iter().map(|(k, r)| (*k, r)));
        let rhos: Vec<(u32, DerivedBy)> = stage1.derived.iter().map(|d| (d.rho, d.by)).collect();
        assert_eq!(
            rhos,
            [
                (5, DerivedBy::Threshold),
                (1, DerivedBy::Floor),
                (1, DerivedBy::Monotone)
            ]
        );
    }

    #[test]
    fn derived_table_uses_midpoints_and_joins_rows() {
        let t = derived_table(&PAPER_RATES, &[5, 4, 4, 3, 3, 2, 2, 2, 1, 1, 1, 1, 1, 1]).unwrap();
        assert_eq!(
            t.rows(),
            &[(0.02, 5), (0.7, 4), (2.5, 3), (7.5, 2), (100.0, 1)],
            "Table II comes out as the paper's table"
        );
        for (&w, &rho) in PAPER_RATES
            .iter()
            .zip(&[5, 4, 4, 3, 3, 2, 2, 2, 1, 1, 1, 1, 1, 1])
        {
            assert_eq!(t.lookup(w), rho);
        }
        assert_eq!(derived_table(&[3.0], &[2]).unwrap().rows(), &[(100.0, 2)]);
        assert_eq!(
            derived_table(&[0.0, 10.0], &[1, 3]).unwrap().rows(),
            &[(5.0, 1), (100.0, 3)]
        );
        assert!(derived_table(&[], &[]).is_err());
    }

    #[test]
    fn reductions() {
        let r = reduction(&[(10.0, 5.0), (30.0, 10.0)]);
        assert_eq!(r.ratio_of_totals, Some(40.0 / 15.0));
        assert_eq!(r.mean_of_ratios, Some(2.5));
        assert_eq!((r.rates, r.skipped), (2, 0));
        let r = reduction(&[(0.0, 0.0), (8.0, 4.0)]);
        assert_eq!(r.ratio_of_totals, Some(2.0));
        assert_eq!(r.mean_of_ratios, Some(2.0));
        assert_eq!(r.skipped, 1);
        let r = reduction(&[]);
        assert_eq!((r.ratio_of_totals, r.mean_of_ratios), (None, None));
        assert!(Band::Low.contains(4.0) && !Band::Low.contains(5.0) && Band::High.contains(5.0));
    }

    #[test]
    fn repeat_threshold_is_from_which_on() {
        let l = |omega, mean| RepeatLevel {
            omega,
            mean,
            peak: mean,
        };
        let levels = [
            l(0.0, 3.0),
            l(1.0, 0.5),
            l(5.0, 1.2),
            l(10.0, 0.8),
            l(20.0, 0.1),
        ];
        assert_eq!(repeat_threshold(&levels, |l| l.mean), Some(10.0));
        assert_eq!(repeat_threshold(&levels[..3], |l| l.mean), None);
        assert_eq!(repeat_threshold(&[l(0.0, 0.2)], |l| l.mean), Some(0.0));
    }

    #[test]
    fn validation_names_the_setting() {
        let key = |s: Study| match s.validate() {
            Err(StudyError::Setting { key, .. }) => key,
            other => panic!("{other:?}"),
        };
        assert!(small().validate().is_ok());
        assert_eq!(key(Study { sims: 0, ..small() }), "sims");
        assert_eq!(
            key(Study {
                rates: vec![],
                ..small()
            }),
            "rates"
        );
        assert_eq!(
            key(Study {
                rates: vec![5.0, 1.0],
                ..small()
            }),
            "rates"
        );
        assert_eq!(
            key(Study {
                rates: vec![-1.0],
                ..small()
            }),
            "rates"
        );
        assert_eq!(
            key(Study {
                rates: vec![101.0],
                ..small()
            }),
            "rates"
        );
        assert_eq!(
            key(Study {
                theta: 0.0,
                ..small()
            }),
            "theta"
        );
        assert_eq!(
            key(Study {
                theta: 1.5,
                ..small()
            }),
            "theta"
        );
        assert_eq!(
            key(Study {
                robots: 0,
                ..small()
            }),
            "robots"
        );
        let derived = StudyPolicy::of(PolicyKind::AdaptiveDerived);
        let twice = vec![derived, derived];
        assert_eq!(
            key(Study {
                policies: twice,
                ..small()
            }),
            "policies"
        );
    }

    #[test]
    fn records_round_trip_and_aggregate() {
        let s = Study { sims: 3, ..small() };
        let mut records: Vec<(RunKey, RunRecord)> = Vec::new();
        let mut tables = Tables::default();
        // In the order the command runs them: stage 1; stage 2 but the empirical table's
        // runs, which need the fixed ranges' runs first.
        let (later, first): (Vec<RunKey>, Vec<RunKey>) = s
            .runs()
            .into_iter()
            .partition(|k| s.needs_empirical_table(k));
        for key in first.into_iter().chain(later) {
            if key.stage == Stage::Algorithm && tables.derived.is_none() {
                let stage1 = Stage1::from_records(&s, records.iter().map(|(k, r)| (*k, r)));
                tables.derived = Some(stage1.table);
            }
            if s.needs_derived_table(&key) {
                assert!(matches!(
                    s.simulate(&key, &Tables::default()),
                    Err(SimulateError::Study(StudyError::NoDerivedTable))
                ));
            }
            if s.needs_empirical_table(&key) {
                assert!(
                    matches!(
                        s.simulate(&key, &tables),
                        Err(SimulateError::Study(StudyError::NoEmpiricalTable))
                    ) || tables.empirical.is_some()
                );
                if tables.empirical.is_none() {
                    let paired = PairedRuns::from_records(&s, records.iter().map(|(k, r)| (*k, r)));
                    tables.empirical = Some(empirical_table(&s, &paired).unwrap().table);
                }
            }
            let (record, _) = s.simulate(&key, &tables).unwrap();
            let text = serde_json::to_string(&record).unwrap();
            let back: RunRecord = serde_json::from_str(&text).unwrap();
            assert_eq!(s.key_of(&back).unwrap(), key);
            if key.stage == Stage::Algorithm {
                assert_eq!(back.metrics.executed_collisions, 0);
                assert_eq!(back.metrics.overdrawn, 0, "the rule both never overdraws");
            }
            records.push((key, back));
        }
        records.sort_by_key(|(k, _)| *k);
        let stage1 = Stage1::from_records(&s, records.iter().map(|(k, r)| (*k, r)));
        assert_eq!(stage1.steps.len(), 3 * 25);
        assert_eq!(stage1.derived.len(), 3);
        assert!(stage1.derived.iter().all(|d| (1..=5).contains(&d.rho)));
        let rows = Stage2Row::from_records(&s, records.iter().map(|(k, r)| (*k, r)));
        assert_eq!(rows.len(), 3 * s.policies.len());
        // The aggregate is the mean of the records.
        let (k0, _) = records
            .iter()
            .find(|(k, _)| k.stage == Stage::Algorithm)
            .unwrap();
        let cs: Vec<f64> = records
            .iter()
            .filter(|(k, _)| {
                k.stage == Stage::Algorithm && k.rate == k0.rate && k.policy == k0.policy
            })
            .map(|(_, r)| r.metrics.cs as f64)
            .collect();
        let row = rows
            .iter()
            .find(|r| r.rate == k0.rate && r.policy == k0.policy)
            .unwrap();
        assert_eq!(row.cs.mean, Some(cs.iter().sum::<f64>() / 3.0));
        // none against itself is 1 wherever it calls at all.
        let none = s.baseline().unwrap();
        let r = policy_reduction(&s, &rows, none, "cs", Band::All).unwrap();
        if let Some(x) = r.ratio_of_totals {
            assert!((x - 1.0).abs() < 1e-12);
        }
        // A record of another study is refused.
        let mut foreign = records[0].1.clone();
        foreign.seed ^= 1;
        assert!(s.key_of(&foreign).is_err());
        foreign = records[0].1.clone();
        foreign.omega = 7.0;
        assert!(s.key_of(&foreign).is_err());
    }

    /// A 16×16 map with a wall line and a scenario of `rows` distinct rows (row i: start
    /// (i, 0), goal (15 − i, 15)).
    fn map_data(rows: u32) -> MapData {
        let mut grid = Grid::new(16, 16).unwrap();
        for x in 2..14 {
            grid.set_blocked(8 * 16 + x, true);
        }
        let pairs = (0..rows)
            .map(|i| (Position::new(i, 0), Position::new(15 - i, 15)))
            .collect();
        MapData {
            grid,
            pairs: Some(pairs),
        }
    }

    #[test]
    fn scenario_rows_are_blocks_per_simulation_or_the_first_rows() {
        let rows = |how: ScenRows, sim| how.rows(sim, 3, 7).collect::<Vec<_>>();
        assert_eq!(rows(ScenRows::Blocks, 0), [0, 1, 2]);
        assert_eq!(rows(ScenRows::Blocks, 1), [3, 4, 5]);
        assert_eq!(
            rows(ScenRows::Blocks, 2),
            [6, 0, 1],
            "wraps around the file"
        );
        assert_eq!(rows(ScenRows::First, 2), [0, 1, 2]);
    }

    #[test]
    fn a_study_on_a_given_map_runs_there_and_keeps_its_rows_per_simulation() {
        let map = StudyMap::new(
            "m.map".into(),
            Some("m.scen".into()),
            None,
            50.0,
            map_data(10),
        );
        assert_eq!(map.scen_rows, Some(ScenRows::Blocks));
        assert_eq!(map.obstacles, 12);
        let s = Study {
            robots: 4,
            ..small()
        }
        .on_map(map.clone());
        assert_eq!((s.width, s.height), (16, 16));
        assert!((s.obstacle_share - 1200.0 / 256.0).abs() < 1e-12);
        s.validate().unwrap();
        let runs = s.runs();
        let key = runs[1]; // stage 1, first rate, sim 1: rows 4…7
        let config = s.config(&key, &Tables::default()).unwrap();
        assert_eq!(config.dynamic_share, 50.0);
        let scenario = s.scenario(&key, &config).unwrap();
        assert_eq!(scenario.grid, map.data.as_ref().unwrap().grid);
        assert_eq!(scenario.dynamic.len(), 6, "half of the 12 obstacles");
        assert_eq!(scenario.starts, [4, 5, 6, 7]);
        let (record, _) = s
            .simulate(&runs[runs.len() - 1], &Tables::default())
            .unwrap();
        assert_eq!(record.metrics.executed_collisions, 0);
        assert_eq!(s.key_of(&record).unwrap(), runs[runs.len() - 1]);
        // Too many robots for the scenario's rows.
        let e = Study {
            robots: 11,
            ..s.clone()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("only 10 rows"), "{e}");
    }

    #[test]
    fn a_study_map_is_compared_by_contents_and_reattached_only_to_the_same_map() {
        let plain_map = || MapData {
            pairs: None,
            ..map_data(0)
        };
        let map = StudyMap::new("a/m.map".into(), None, None, 10.0, plain_map());
        let s = small().on_map(map);
        let json = serde_json::to_string(&s).unwrap();
        assert!(
            !json.contains("data"),
            "the contents stay out of study.json"
        );
        let mut back: Study = serde_json::from_str(&json).unwrap();
        assert!(back.same_as(&s));
        let key = back.runs()[0];
        let config = back.config(&key, &Tables::default()).unwrap();
        assert!(matches!(
            back.scenario(&key, &config),
            Err(SimulateError::Study(StudyError::MapNotLoaded(_)))
        ));
        let mut other = plain_map();
        other.grid.set_blocked(0, true);
        let slot = back.map.as_mut().unwrap();
        assert!(matches!(
            slot.attach(other),
            Err(StudyError::MapMismatch { .. })
        ));
        slot.attach(plain_map()).unwrap();
        slot.file = "elsewhere/m.map".into();
        assert!(back.same_as(&s), "the path does not matter");
        back.scenario(&key, &config).unwrap();
        let mut shares = back.clone();
        shares.map.as_mut().unwrap().dynamic_share = 20.0;
        assert!(!shares.same_as(&s));
        assert!(!small().same_as(&s));
        // The paper's study has no map key at all.
        let plain = serde_json::to_value(Study::default()).unwrap();
        assert!(plain.get("map").is_none());
    }
}
