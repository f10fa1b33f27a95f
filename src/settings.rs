//! From flags and files to the library's settings: the TOML config, the flags that override
//! it, and the map and scenario files.
//!
//! Argument handling has two stages: clap reads raw flags, then [`load`] validates them
//! together with the config file into a [`Setup`] the library can run.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use clap::Args;
use rhoplan::belief::{Radius, UnseenCells};
use rhoplan::config::{Moot, Settings};
use rhoplan::distribution::Assignment;
use rhoplan::environment::ChangeMode;
use rhoplan::map::formats::{check_scen, parse_scen, scen_map_mismatch, FormatError, MapFormat};
use rhoplan::map::{Grid, GridError, Position};
use rhoplan::planning::PlannerKind;
use rhoplan::range::{RangePolicy, RangeRule};
use rhoplan::repair::Replanning;
use rhoplan::scenario::{Scenario, ScenarioError};
use serde::Deserialize;

use rhoplan::config::parse_name as parse_enum;

use crate::error::{CliError, CliResult};
use crate::files::{check_distinct, read_text, Named};
use rhoplan_config_text::{self as config_text, Places};

/// The flags that describe one scenario (shared by `run`; each overrides the config file).
#[derive(Debug, Clone, Default, Args)]
pub struct ScenarioFlags {
    /// Map file: MovingAI `.map`, or a plain text grid
    ///
    /// Map file: MovingAI `.map`, or a plain text grid (any other extension).
    #[arg(help_heading = "Input", long, value_name = "FILE")]
    pub map: Option<PathBuf>,
    /// MovingAI `.scen`: the robots' starts and goals, a row each (needs --map)
    ///
    /// MovingAI `.scen` file with the robots' starts and goals (needs --map).
    #[arg(help_heading = "Input", long, value_name = "FILE", requires = "map")]
    pub scen: Option<PathBuf>,
    /// TOML config file: `[simulation]` settings, `[map]` file and scen
    ///
    /// TOML config file: a `[simulation]` table of settings and an optional `[map]` table (`file`,
    /// `scen`, relative to the config file). Unknown keys are an error. The flags below override
    /// it; a flag not given takes the file's value, else the default shown. Keys with no flag, set
    /// in the file only (tables, and fine settings of the avoidance and its limits that a study
    /// rarely changes; docs/model.md): range_table, window_table, plan_window_table,
    /// estimate_window, free_partner_slots, yield_rule, area_radius, max_area_radius,
    /// max_calls_per_robot, repair_slack, max_cells.
    #[arg(help_heading = "Input", long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// A named set of settings: paper or scale [default: paper]
    ///
    /// A named set of settings, applied over the config file, under the flags below: paper (the
    /// defaults, the paper's rules) or scale (for big maps and dense crowds: --motion joint,
    /// --policy window:adaptive, --bounded-search, --index-horizon 32; with --tasks lifelong
    /// --motion lacam, --policy window:1 and --space-time-replan false instead; for another
    /// --motion than joint also --planner astar, --replan-horizon 16, --replanning repair)
    /// [default: paper].
    #[arg(help_heading = "Input", long, value_name = "PROFILE", value_parser = parse_profile)]
    pub profile: Option<rhoplan::config::Profile>,
    /// Number of robots n, or all (one per row of --scen) [default: 20]
    ///
    /// Number of robots n, or `all` for one per row of --scen [default: 20].
    #[arg(help_heading = "Scenario", long, value_name = "N|all", allow_negative_numbers = true, value_parser = parse_robots)]
    pub robots: Option<RobotCount>,
    /// Size of a generated map, W×H [default: 50x50]
    ///
    /// Size of a generated map, W×H (e.g. 64x64) [default: 50x50].
    #[arg(help_heading = "Scenario", long, value_name = "WxH", value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// α: obstacle share of a generated map, in % [default: 25]
    ///
    /// α: obstacle share of a generated map, in % (0 to < 100) [default: 25].
    #[arg(
        help_heading = "Scenario",
        long,
        value_name = "PCT",
        allow_negative_numbers = true
    )]
    pub obstacles: Option<f64>,
    /// Number of simulation steps [default: 150]
    ///
    /// Number of simulation steps [default: 150].
    #[arg(
        help_heading = "Scenario",
        long,
        value_name = "N",
        allow_negative_numbers = true
    )]
    pub steps: Option<u32>,
    /// Master seed [default: 1]
    ///
    /// Master seed [default: 1].
    #[arg(
        help_heading = "Scenario",
        long,
        value_name = "S",
        allow_negative_numbers = true
    )]
    pub seed: Option<u64>,
    /// Target distribution: random, optimal or in-order [default: random; in-order with --scen]
    ///
    /// Target distribution: random, optimal or in-order [default: random; in-order with --scen].
    #[arg(help_heading = "Scenario", long, value_name = "HOW", value_parser = parse_assignment)]
    pub assignment: Option<Assignment>,
    /// Tasks: once or lifelong [default: once]
    ///
    /// Tasks: once (a robot reaches its target and stays, the paper's) or lifelong (a robot that
    /// reaches its target gets the next one at once: the next goal of --scen's rows after the
    /// robots' own, in order, else, or where none fits, a seeded free cell) [default: once].
    #[arg(help_heading = "Scenario", long, value_name = "HOW", value_parser = parse_tasks)]
    pub tasks: Option<rhoplan::tasks::Tasks>,
    /// How robots move: grid or turn [default: grid]
    ///
    /// How robots move: grid (any of four neighbours each step, the paper's) or turn (a robot
    /// faces a heading and each step drives forward, turns 90° or waits, as the League of
    /// Robot Runners' MAPF_T; all start facing east) [default: grid].
    #[arg(help_heading = "Scenario", long, value_name = "HOW", value_parser = parse_moves)]
    pub moves: Option<rhoplan::turning::Moves>,
    /// ω: rate of map change, in % of the dynamic obstacles per step [default: 5]
    ///
    /// ω: rate of map change, in % of the dynamic obstacles per step (0–100) [default: 5].
    #[arg(
        help_heading = "The changing map",
        long,
        value_name = "PCT",
        allow_negative_numbers = true
    )]
    pub change_rate: Option<f64>,
    /// Share of the map's obstacles that move, in % [default: 100]
    ///
    /// Share of a map's obstacles that are dynamic, in % (the rest stay as static walls) [default:
    /// 100].
    #[arg(
        help_heading = "The changing map",
        long,
        value_name = "PCT",
        allow_negative_numbers = true
    )]
    pub dynamic_share: Option<f64>,
    /// How obstacles change: move, teleport or mixed [default: move]
    ///
    /// How obstacles change: move, teleport or mixed [default: move].
    #[arg(help_heading = "The changing map", long, value_name = "MODE", value_parser = parse_change_mode)]
    pub change_mode: Option<ChangeMode>,
    /// No change may cut the free cells apart (every target stays reachable)
    ///
    /// A changed obstacle never takes a cell that would cut the passable cells apart, so every
    /// target stays reachable (beyond the paper, whose obstacles move anywhere free; e.g. for maps
    /// with one-cell aisles).
    #[arg(help_heading = "The changing map", long)]
    pub keep_connected: bool,
    /// Range policy ρ: none, fixed:N, adaptive, window:W, window:adaptive, … [default: adaptive]
    ///
    /// Range policy: none, fixed:N, adaptive, adaptive:oracle, window:W, window:adaptive,
    /// window:adaptive:oracle [default: adaptive].
    #[arg(help_heading = "The paper's method", long, value_name = "POLICY", value_parser = parse_policy)]
    pub policy: Option<RangePolicy>,
    /// Range rule: both (the paper's) or either [default: both]
    ///
    /// Range rule: both (a collision is resolved when it lies in the range of both its robots, so
    /// none holds more than ρ resolutions: the paper's) or either (the looser reading, for
    /// comparison) [default: both].
    #[arg(help_heading = "The paper's method", long, value_name = "RULE", value_parser = parse_range_rule)]
    pub range_rule: Option<RangeRule>,
    /// Trajectory planner: bfs (the paper's) or astar [default: bfs]
    ///
    /// Trajectory planner: bfs (the paper's) or astar [default: bfs].
    #[arg(help_heading = "The paper's method", long, value_name = "KIND", value_parser = parse_planner)]
    pub planner: Option<PlannerKind>,
    /// Replanning of blocked paths: full (the paper's) or repair [default: full]
    ///
    /// Replanning of blocked paths: full (a new search to the target, the paper's) or repair
    /// (local repair around the blocked cells, for large maps) [default: full].
    #[arg(help_heading = "The paper's method", long, value_name = "HOW", value_parser = parse_replanning)]
    pub replanning: Option<Replanning>,
    /// Replan only for obstacles on the next N steps of a path [default: the whole path, the
    /// paper's rule]
    ///
    /// Replan only for obstacles on the next N steps of a path [default: the whole path, the
    /// paper's rule].
    #[arg(
        help_heading = "The paper's method",
        long,
        value_name = "N",
        allow_negative_numbers = true
    )]
    pub replan_horizon: Option<u32>,
    /// The avoidance's last escalation, a space-time replan: true or false [default: true]
    ///
    /// The avoidance function's last escalation, a full space-time replan of the yielding robot
    /// where no local detour exists: true or false (leave the collision to the motion layer)
    /// [default: true; false with --profile scale --tasks lifelong].
    #[arg(help_heading = "The paper's method", long, value_name = "BOOL")]
    pub space_time_replan: Option<bool>,
    /// Stage 1: no avoidance and no safety check, collisions only observed
    ///
    /// Stage-1 mode: no collision avoidance and no safety check; collisions are only observed.
    #[arg(help_heading = "The paper's method", long)]
    pub no_resolution: bool,
    /// Visibility radius R_v in cells, or global [default: global, the paper's 80 cells on 50×50]
    ///
    /// Visibility radius in cells (Euclidean), or global [default: global, the paper's 80 cells on
    /// 50×50]. Limited, each robot plans on its own belief of the map.
    #[arg(help_heading = "The paper's method", long, value_name = "R", allow_negative_numbers = true, value_parser = parse_radius)]
    pub visibility: Option<Radius>,
    /// Communication radius R_c in cells, or global [default: global]
    ///
    /// Communication radius in cells, or global [default: global]: robots within it, and their
    /// whole connected group, share beliefs and paths (matters with a limited visibility).
    #[arg(help_heading = "The paper's method", long, value_name = "R", allow_negative_numbers = true, value_parser = parse_radius)]
    pub communication: Option<Radius>,
    /// What a robot believes of a cell it never saw: initial or free [default: initial]
    ///
    /// What a robot believes of a cell it never saw: initial (as at t = 0) or free [default:
    /// initial].
    #[arg(help_heading = "The paper's method", long, value_name = "HOW", value_parser = parse_unseen)]
    pub unseen_cells: Option<UnseenCells>,
    /// Motion layer: hold (the paper's), pibt, lacam or joint [default: hold]
    ///
    /// Motion layer: hold (the paper's safety check holds a robot whose move would collide), pibt
    /// (priority inheritance with backtracking moves the robot in the way elsewhere), lacam (pibt,
    /// and where the crowd stalls for 32 steps a search over joint configurations plans the robots
    /// there to their targets) or joint (a joint plan free of conflicts over the next --plan-
    /// window steps, planned together at t = 0, repaired by safe-interval search where the map
    /// changes, refined each step, LaCAM's search of the whole crowd where robots stall; executed
    /// by pibt) [default: hold].
    #[arg(help_heading = "Crowds", long, value_name = "LAYER", value_parser = parse_motion)]
    pub motion: Option<rhoplan::motion::Motion>,
    /// With --motion pibt or lacam: any, index_order or never [default: any]
    ///
    /// With --motion pibt or lacam: whether a robot may move into the cell another robot leaves
    /// at the same step: any (the paper's model), index_order (only a lower index's, as if the
    /// robots moved one by one in index order: POGEMA's collision system priority) or never (no
    /// cell a robot stands on: POGEMA's block_both) [default: any].
    #[arg(help_heading = "Crowds", long, value_name = "RULE", value_parser = parse_following)]
    pub following: Option<rhoplan::motion::Following>,
    /// The first paths: independent (the paper's), joint or rehearsed [default: independent]
    ///
    /// How the robots' first paths are planned: independent (each alone on the map, the paper's),
    /// joint (together in space-time, so that they never meet: prioritized planning, LaCAM's
    /// search where that leaves robots out, then --refine-rounds rounds of large-neighbourhood
    /// refinement) or rehearsed (together as well, for crowds too large for prioritized planning:
    /// the run rehearsed by the online layers on the map at t = 0, then refined the same way).
    /// Both are made on the map known at t = 0, global visibility only [default: independent].
    #[arg(help_heading = "Crowds", long, value_name = "HOW", value_parser = parse_initial_plan)]
    pub initial_plan: Option<rhoplan::config::InitialPlan>,
    /// Rounds of refinement of a joint first plan, 0 to 1000000 [default: 2000]
    ///
    /// With --initial-plan joint or rehearsed, or --motion joint: rounds of refinement of the
    /// first plan, 0 (none) to 1000000 (a round takes milliseconds with a few hundred robots, 1-2
    /// s with 10,000 in a warehouse, where 50 rounds take the makespan within 1.2x lacam3's)
    /// [default: 2000].
    #[arg(
        help_heading = "Crowds",
        long,
        value_name = "N",
        allow_negative_numbers = true
    )]
    pub refine_rounds: Option<u32>,
    /// With --motion joint: the steps kept free of conflicts [default: adaptive]
    ///
    /// With --motion joint: the steps ahead the joint plan keeps free of conflicts: adaptive (from
    /// ω̂: the whole plan on a map that does not change, 64, 32, 16 or 8 steps as it changes
    /// faster), adaptive:oracle (from the configured ω), whole, or a number of steps [default:
    /// adaptive].
    #[arg(help_heading = "Crowds", long, value_name = "W", value_parser = parse_plan_window)]
    pub plan_window: Option<rhoplan::motion::joint::PlanWindow>,
    /// With --motion joint: the refinement's work per step, in search states [default: 10000]
    ///
    /// With --motion joint: the refinement's work at each step, in states of the safe-interval
    /// search (0: none after the first plan; 10,000 take a few milliseconds), the same on every
    /// machine [default: 10000].
    #[arg(help_heading = "Crowds", long, value_name = "STATES")]
    pub refine_work: Option<u64>,
    /// With --motion joint: the refinement's milliseconds per step instead [default: the work
    /// budget]
    ///
    /// With --motion joint: instead of --refine-work, the milliseconds each step's refinement may
    /// take, 0 to 60000 (not reproducible: the outcome depends on the machine's speed) [default:
    /// the work budget].
    #[arg(
        help_heading = "Crowds",
        long,
        value_name = "MS",
        allow_negative_numbers = true
    )]
    pub refine_ms: Option<f64>,
    /// With --motion joint on a changing map: wait for moving obstacles where that beats the
    /// detour
    ///
    /// With --motion joint on a map that changes: distances are measured on the map of the
    /// cells ever seen free, so a way that a moving obstacle blocks for now still counts, and
    /// each robot weighs waiting for the obstacle to leave (100 / ω̂ steps expected) against
    /// the detour. Off: plan on the map as it is. Pays where obstacles close long aisles (the
    /// warehouse maps), costs a few per cent where detours are short (docs/model.md).
    #[arg(help_heading = "Crowds", long)]
    pub wait_for_obstacles: bool,
    /// Search collisions only up to the end of the time window
    ///
    /// Search collisions only up to the end of the time window (window policies; the same motion,
    /// far less work for large groups).
    #[arg(help_heading = "Performance", long)]
    pub bounded_search: bool,
    /// The space-time index holds only the paths' next N steps [default: the whole paths; 32 with
    /// --profile scale]
    ///
    /// With --bounded-search, a motion layer and --replan-horizon (or a limited visibility): the
    /// space-time index holds the paths' next N steps only (a change of a path touches N entries,
    /// not all; detours see no reservation beyond); 0: the whole paths [default: the whole paths;
    /// 32 with --profile scale].
    #[arg(
        help_heading = "Performance",
        long,
        value_name = "N",
        allow_negative_numbers = true
    )]
    pub index_horizon: Option<u32>,
}

/// A number of robots as `--robots` gives it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotCount {
    /// One per row of the scenario file.
    All,
    /// n robots.
    Count(usize),
}

/// `all` or a count of robots.
pub fn parse_robots(s: &str) -> Result<RobotCount, String> {
    if s.eq_ignore_ascii_case("all") {
        return Ok(RobotCount::All);
    }
    s.parse()
        .map(RobotCount::Count)
        .map_err(|_| format!("'{s}' is not a number of robots (a count, or `all`)"))
}

/// Parse `WxH`.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X', '×'])
        .ok_or_else(|| format!("'{s}' is not a size W×H such as 50x50"))?;
    let side = |v: &str| -> Result<u32, String> {
        match v.trim().parse::<u32>() {
            Ok(n) if n > 0 => Ok(n),
            _ => Err(format!("'{s}': each side must be a whole number ≥ 1")),
        }
    };
    Ok((side(w)?, side(h)?))
}

/// Parse a visibility or communication radius: cells ≥ 0, or `global`.
pub fn parse_radius(s: &str) -> Result<Radius, String> {
    s.parse()
        .map_err(|e: rhoplan::belief::RadiusError| e.to_string())
}

fn parse_unseen(s: &str) -> Result<UnseenCells, String> {
    parse_enum(s, "unseen-cells rule", "initial or free")
}

/// Parse a range policy.
pub fn parse_policy(s: &str) -> Result<RangePolicy, String> {
    s.parse()
        .map_err(|e: rhoplan::range::RangeError| e.to_string())
}

/// Parse a range rule: `both` or `either`.
pub fn parse_range_rule(s: &str) -> Result<RangeRule, String> {
    s.parse()
        .map_err(|e: rhoplan::range::RangeError| e.to_string())
}

/// Parse a change mode: `move`, `teleport` or `mixed`.
pub fn parse_change_mode(s: &str) -> Result<ChangeMode, String> {
    parse_enum(s, "change mode", "move, teleport or mixed")
}

/// Parse a yield rule: `cheaper` or `priority`.
pub fn parse_yield_rule(s: &str) -> Result<rhoplan::avoidance::YieldRule, String> {
    parse_enum(s, "yield rule", "cheaper or priority")
}

fn parse_planner(s: &str) -> Result<PlannerKind, String> {
    parse_enum(s, "planner", "bfs or astar")
}

fn parse_replanning(s: &str) -> Result<Replanning, String> {
    parse_enum(s, "replanning", "full or repair")
}

/// Parse a plan window: `adaptive`, `adaptive:oracle`, `whole` or a number of steps.
pub fn parse_plan_window(s: &str) -> Result<rhoplan::motion::joint::PlanWindow, String> {
    s.parse()
        .map_err(|e: rhoplan::motion::joint::PlanWindowError| e.to_string())
}

/// Parse a profile: `paper` or `scale`.
pub fn parse_profile(s: &str) -> Result<rhoplan::config::Profile, String> {
    parse_enum(s, "profile", "paper or scale")
}

/// Parse a following rule: `any`, `index_order` or `never`.
pub fn parse_following(s: &str) -> Result<rhoplan::motion::Following, String> {
    parse_enum(s, "following rule", "any, index_order or never")
}

/// Parse a motion layer: `hold` or `pibt`.
pub fn parse_motion(s: &str) -> Result<rhoplan::motion::Motion, String> {
    parse_enum(s, "motion layer", "hold, pibt, lacam or joint")
}

/// Parse the robots' moves: `grid` or `turn`.
pub fn parse_moves(s: &str) -> Result<rhoplan::turning::Moves, String> {
    parse_enum(s, "moves", "grid or turn")
}

/// Parse the tasks: `once` or `lifelong`.
pub fn parse_tasks(s: &str) -> Result<rhoplan::tasks::Tasks, String> {
    parse_enum(s, "tasks", "once or lifelong")
}

fn parse_initial_plan(s: &str) -> Result<rhoplan::config::InitialPlan, String> {
    parse_enum(s, "initial plan", "independent, joint or rehearsed")
}

fn parse_assignment(s: &str) -> Result<Assignment, String> {
    parse_enum(s, "assignment", "random, optimal or in-order")
}

/// A config file: the library's settings and where the map comes from.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    #[serde(default)]
    simulation: Settings,
    #[serde(default)]
    map: MapSection,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct MapSection {
    file: Option<PathBuf>,
    scen: Option<PathBuf>,
}

/// A validated setup, ready to simulate.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The flat keys as the config file and the flags gave them (echoed in metrics.json).
    pub settings: Settings,
    /// The scenario (map, dynamic obstacles, starts, targets).
    pub scenario: Scenario,
    /// Where the map came from, for the summary.
    pub source: String,
    /// With lifelong tasks and a `.scen`: the goals of its rows after the robots' own, then
    /// of the robots' rows, in order (the task list; empty otherwise).
    pub task_list: Vec<rhoplan::map::Cell>,
    /// With a `.scen`: its rows (the robots are its first `config.robots`).
    pub scen_rows: Option<usize>,
    /// Whether the map was read from a file (not generated).
    pub map_file: bool,
}

/// The keys of the struct `T` as its `Deserialize` names them (its serde field names), taken
/// from the derive itself so that the list never drifts from the struct.
fn struct_keys<T: for<'de> Deserialize<'de>>() -> &'static [&'static str] {
    use serde::de::{self, Visitor};
    use std::cell::Cell;

    /// A deserializer that only notes the fields a struct asks for.
    struct Keys<'a>(&'a Cell<&'static [&'static str]>);

    impl<'de> de::Deserializer<'de> for Keys<'_> {
        type Error = de::value::Error;

        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Self::Error> {
            Err(de::Error::custom("not a struct"))
        }

        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _: &'static str,
            fields: &'static [&'static str],
            _: V,
        ) -> Result<V::Value, Self::Error> {
            self.0.set(fields);
            Err(de::Error::custom("keys noted"))
        }

        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
            option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
            ignored_any
        }
    }

    let keys = Cell::new(&[][..]);
    let _ = T::deserialize(Keys(&keys));
    keys.get()
}

/// Read a TOML config file into settings, map paths (relative to the file) and the places of
/// its keys.
fn read_config(path: &Path) -> CliResult<(Settings, MapSection, Places)> {
    let text = read_text(path)?;
    let places = config_text::check_keys(path, &text, struct_keys::<Settings>())
        .map_err(|e| CliError::input(anyhow!(e)))?;
    let file: ConfigFile = toml::from_str(&text)
        .map_err(|e| CliError::input(anyhow!(config_text::type_error(path, &text, &places, &e))))?;
    let base = path.parent().unwrap_or(Path::new(""));
    for (key, value) in [("file", &file.map.file), ("scen", &file.map.scen)] {
        if value.as_ref().is_some_and(|p| p.as_os_str().is_empty()) {
            return Err(CliError::input(anyhow!(
                "{}`{key}` in [map] is empty: give the {} file, relative to the config file",
                places.prefix("map", key),
                if key == "file" { "map" } else { "scenario" }
            )));
        }
    }
    let map = MapSection {
        file: file.map.file.map(|p| base.join(p)),
        scen: file.map.scen.map(|p| base.join(p)),
    };
    Ok((file.simulation, map, places))
}

/// Read a map file: MovingAI `.map` by extension, a plain text grid otherwise.
pub fn read_map(path: &Path, limit: u64) -> CliResult<Grid> {
    let text = read_text(path)?;
    let format = MapFormat::of_file_name(&path.to_string_lossy());
    format.parse(&text, limit).map_err(|e| {
        // The setting that raises the limit, so that the message names it.
        let hint = if e.is_too_large() { " (max_cells)" } else { "" };
        CliError::input(anyhow!("{}{hint}", located(path, &e)))
    })
}

/// `file:line:column: message`, or `file: message` for an error of the whole file.
fn located(path: &Path, e: &FormatError) -> String {
    match e.location() {
        Some(_) => format!("{}:{e}", path.display()),
        None => format!("{}: {e}", path.display()),
    }
}

/// Read a `.scen` file and check it against its map; returns the start/goal pairs.
pub fn read_scen(
    path: &Path,
    grid: &Grid,
    map_path: &Path,
) -> CliResult<Vec<(Position, Position)>> {
    let text = read_text(path)?;
    let entries = parse_scen(&text).map_err(|e| CliError::input(anyhow!(located(path, &e))))?;
    check_scen(&entries, grid).map_err(|e| CliError::input(anyhow!(located(path, &e))))?;
    let map_name = map_path.file_name().and_then(|n| n.to_str());
    if let Some(e) = map_name.and_then(|name| scen_map_mismatch(&entries, name)) {
        errln!(
            "warning: {} (the map column is ignored: the map is {})",
            located(path, &e),
            map_path.display()
        )?;
    }
    Ok(entries.iter().map(|e| (e.start, e.goal)).collect())
}

/// The flag that set config key `key` on this command line, if one did.
fn flag_of(flags: &ScenarioFlags, key: &str) -> Option<&'static str> {
    let (flag, given) = match key {
        "width" | "height" | "width/height" => ("--size", flags.size.is_some()),
        "robots" => ("--robots", flags.robots.is_some()),
        "obstacle_share" => ("--obstacles", flags.obstacles.is_some()),
        "change_rate" => ("--change-rate", flags.change_rate.is_some()),
        "change_mode" => ("--change-mode", flags.change_mode.is_some()),
        "keep_connected" => ("--keep-connected", flags.keep_connected),
        "policy" => ("--policy", flags.policy.is_some()),
        "range_rule" => ("--range-rule", flags.range_rule.is_some()),
        "steps" => ("--steps", flags.steps.is_some()),
        "seed" => ("--seed", flags.seed.is_some()),
        "planner" => ("--planner", flags.planner.is_some()),
        "replanning" => ("--replanning", flags.replanning.is_some()),
        "replan_horizon" => ("--replan-horizon", flags.replan_horizon.is_some()),
        "bounded_search" => ("--bounded-search", flags.bounded_search),
        "index_horizon" => ("--index-horizon", flags.index_horizon.is_some()),
        "initial_plan" => ("--initial-plan", flags.initial_plan.is_some()),
        "refine_rounds" => ("--refine-rounds", flags.refine_rounds.is_some()),
        "plan_window" => ("--plan-window", flags.plan_window.is_some()),
        "refine_work" => ("--refine-work", flags.refine_work.is_some()),
        "refine_ms" => ("--refine-ms", flags.refine_ms.is_some()),
        "wait_for_obstacles" => ("--wait-for-obstacles", flags.wait_for_obstacles),
        "assignment" => ("--assignment", flags.assignment.is_some()),
        "dynamic_share" => ("--dynamic-share", flags.dynamic_share.is_some()),
        "resolution" => ("--no-resolution", flags.no_resolution),
        "visibility" => ("--visibility", flags.visibility.is_some()),
        "communication" => ("--communication", flags.communication.is_some()),
        "unseen_cells" => ("--unseen-cells", flags.unseen_cells.is_some()),
        "motion" => ("--motion", flags.motion.is_some()),
        "following" => ("--following", flags.following.is_some()),
        "tasks" => ("--tasks", flags.tasks.is_some()),
        "moves" => ("--moves", flags.moves.is_some()),
        "space_time_replan" => ("--space-time-replan", flags.space_time_replan.is_some()),
        _ => return None,
    };
    given.then_some(flag)
}

/// Where a setting's value came from.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Source {
    /// Its default.
    Default,
    /// A flag, as written (`--size`).
    Flag(String),
    /// The config file: `file:line:column: ` of its key.
    Config(String),
}

/// Where config key `key` of this run came from.
fn source(flags: &ScenarioFlags, places: &Places, key: &str) -> Source {
    if let Some(flag) = flag_of(flags, key) {
        return Source::Flag(flag.to_string());
    }
    match places.place("simulation", key) {
        Some(_) => Source::Config(places.prefix("simulation", key)),
        None => Source::Default,
    }
}

/// The settings that have no effect given the others (docs/hardening.md, "Settings without
/// effect"): one warning each (a line for stderr; the run goes on, so that a script sweeping
/// one parameter never dies on another) when given explicitly, none for a config key made
/// moot by a flag (a flag overrides the config file, so a config file stays usable as a base).
fn check_effect(
    flags: &ScenarioFlags,
    resolved: &[Moot],
    places: &Places,
    map: Option<Source>,
) -> Vec<String> {
    let mut warnings = Vec::new();
    // (a key without effect, what makes it so, as `with …`, and the cause's source).
    let mut moot: Vec<(&str, String, Source)> = Vec::new();
    if let Some(map) = map {
        let with = match &map {
            Source::Flag(f) => format!("with {f} (the map file gives the map)"),
            _ => "with a map file (`file` in [map]: the map file gives the map)".to_string(),
        };
        for key in ["width/height", "obstacle_share"] {
            moot.push((key, with.clone(), map.clone()));
        }
    }
    // The library's rules (from [`Settings::resolve`]), the same for the study and Python;
    // `record_views` is the run's to say (its flag is the run's, not the scenario's).
    for m in resolved.iter().filter(|m| m.key != "record_views") {
        moot.push((m.key, m.why.clone(), source(flags, places, m.cause)));
    }
    for (key, with, cause) in moot {
        // Where the cause was set, when not at its default: its flag or its place.
        let cause_at = match &cause {
            Source::Config(at) => format!(" ({})", at.trim_end_matches(": ")),
            Source::Flag(f) if !with.contains(f.as_str()) => format!(" ({f})"),
            _ => String::new(),
        };
        let message = match source(flags, places, key) {
            Source::Default => continue,
            // A flag overrides the config file: its key made moot is not an error.
            Source::Config(_) if matches!(cause, Source::Flag(_)) => continue,
            Source::Flag(flag) => {
                format!("{flag} has no effect {with}{cause_at}; it is ignored")
            }
            Source::Config(place) => {
                let names: Vec<String> = key.split('/').map(|k| format!("`{k}`")).collect();
                format!(
                    "{place}{} in [simulation] has no effect {with}{cause_at}; it is \
                     ignored",
                    names.join("/")
                )
            }
        };
        warnings.push(message);
    }
    warnings
}

/// Combine the config file and the flags into a validated setup. Before the map is read, the
/// inputs (the config, the map and the scenario, from the flags or the config's `[map]`) and
/// the command's `outputs` are checked to be distinct files ([`check_distinct`]).
pub fn load(flags: &ScenarioFlags, outputs: &[Named]) -> CliResult<Setup> {
    let (mut config, mut map, places) = match &flags.config {
        Some(path) => read_config(path)?,
        None => (
            Settings::default(),
            MapSection::default(),
            Places::default(),
        ),
    };
    // Where a setting came from, for its messages: `file:line:column: ` of its key in the
    // config file (`file: ` when the file leaves it at its default), nothing when a flag gave
    // it (the message names the setting) or without a config file.
    let place = |key: &str| -> String {
        if flags.config.is_none() || flag_of(flags, key).is_some() {
            return String::new();
        }
        places.prefix("simulation", key)
    };
    // The same, only for a key the config file sets.
    let set_at = |key: &str| -> String {
        if places.place("simulation", key).is_some() {
            place(key)
        } else {
            String::new()
        }
    };
    // The tasks first: what the scale profile sets depends on them.
    if let Some(tasks) = flags.tasks {
        config.tasks = tasks;
    }
    if let Some(profile) = flags.profile {
        config = profile.apply(config);
    }
    if let Some((w, h)) = flags.size {
        config.width = w;
        config.height = h;
    }
    macro_rules! take {
        ($flag:ident => $field:ident) => {
            if let Some(v) = flags.$flag {
                config.$field = v;
            }
        };
    }
    if let Some(RobotCount::Count(n)) = flags.robots {
        config.robots = n;
    }
    take!(obstacles => obstacle_share);
    take!(change_rate => change_rate);
    take!(change_mode => change_mode);
    if flags.keep_connected {
        config.keep_connected = true;
    }
    take!(policy => policy);
    take!(range_rule => range_rule);
    take!(steps => steps);
    take!(seed => seed);
    take!(planner => planner);
    take!(replanning => replanning);
    take!(motion => motion);
    take!(following => following);
    take!(moves => moves);
    take!(space_time_replan => space_time_replan);
    take!(initial_plan => initial_plan);
    take!(refine_rounds => refine_rounds);
    take!(plan_window => plan_window);
    take!(refine_work => refine_work);
    if flags.refine_ms.is_some() {
        config.refine_ms = flags.refine_ms;
    }
    if flags.replan_horizon.is_some() {
        config.replan_horizon = flags.replan_horizon;
    }
    if flags.bounded_search {
        config.bounded_search = true;
    }
    if flags.wait_for_obstacles {
        config.wait_for_obstacles = true;
    }
    if flags.index_horizon.is_some() {
        config.index_horizon = flags.index_horizon;
    }
    take!(dynamic_share => dynamic_share);
    take!(visibility => visibility);
    take!(communication => communication);
    take!(unseen_cells => unseen_cells);
    if flags.assignment.is_some() {
        config.assignment = flags.assignment;
    }
    if flags.no_resolution {
        config.resolution = false;
    }
    let mut inputs: Vec<Named> = flags
        .config
        .iter()
        .map(|c| Named::input("--config", c))
        .collect();
    if flags.map.is_some() {
        map.file.clone_from(&flags.map);
        map.scen.clone_from(&flags.scen);
        inputs.extend(flags.map.iter().map(|p| Named::input("--map", p)));
        inputs.extend(flags.scen.iter().map(|p| Named::input("--scen", p)));
    } else if let Some(config) = &flags.config {
        let of = |key: &str| format!("[map] {key} of {}", config.display());
        inputs.extend(map.file.iter().map(|p| Named::input(of("file"), p)));
        inputs.extend(map.scen.iter().map(|p| Named::input(of("scen"), p)));
    }
    inputs.extend_from_slice(outputs);
    check_distinct(&inputs)?;
    let resolved = config
        .resolve()
        .map_err(|e| CliError::input(anyhow!("{}invalid setting {e}", place(e.key))))?;
    let map_from = if flags.map.is_some() {
        Some(Source::Flag("--map".to_string()))
    } else {
        map.file
            .as_ref()
            .map(|_| Source::Config(places.prefix("map", "file")))
    };
    for warning in check_effect(flags, &resolved.moot, &places, map_from) {
        errln!("warning: {warning}")?;
    }
    // A map or scenario file named by the config's [map] says so.
    let from_config = flags.map.is_none() && flags.config.is_some();
    let places = &places;
    let named = |key: &'static str| {
        move |e: CliError| {
            if from_config {
                CliError {
                    code: e.code,
                    error: anyhow!("{}`{key}` in [map]: {e}", places.prefix("map", key)),
                }
            } else {
                e
            }
        }
    };
    let mut task_list = Vec::new();
    let mut scen_rows = None;
    let (scenario, source) = match &map.file {
        None => {
            if map.scen.is_some() {
                return Err(named("scen")(CliError::input(anyhow!(
                    "a scenario file needs a map file (`file` in [map], or --map)"
                ))));
            }
            if flags.robots == Some(RobotCount::All) {
                return Err(CliError::input(anyhow!(
                    "--robots all needs a scenario (--scen FILE): one robot per row"
                )));
            }
            let s = Scenario::generate(&resolved.config).map_err(|e| {
                let (key, hint) = match e {
                    ScenarioError::Grid(GridError::TooLarge { .. }) => {
                        ("width/height", " (max_cells)")
                    }
                    ScenarioError::TooManyRobots { .. } => ("robots", ""),
                    _ => ("", ""),
                };
                let at = set_at(key);
                let named = if at.is_empty() {
                    String::new()
                } else {
                    let keys: Vec<String> = key.split('/').map(|k| format!("`{k}`")).collect();
                    format!("{} in [simulation]: ", keys.join("/"))
                };
                CliError::input(anyhow!("{at}{named}{e}{hint}"))
            })?;
            let source = format!(
                "generated {}×{} map, α {} %",
                config.width, config.height, config.obstacle_share
            );
            (s, source)
        }
        Some(path) => {
            let grid = read_map(path, config.max_cells).map_err(named("file"))?;
            // The run's config (echoed in metrics.json) gives the size of the map it ran on.
            config.width = grid.width();
            config.height = grid.height();
            let pairs = match &map.scen {
                Some(scen) => Some(read_scen(scen, &grid, path).map_err(named("scen"))?),
                None => None,
            };
            scen_rows = pairs.as_ref().map(Vec::len);
            if flags.robots == Some(RobotCount::All) {
                let Some(rows) = scen_rows else {
                    return Err(CliError::input(anyhow!(
                        "--robots all needs a scenario (--scen FILE): one robot per row"
                    )));
                };
                config.robots = rows;
            }
            let source = format!("{} ({}×{})", path.display(), grid.width(), grid.height());
            if let (Some(pairs), rhoplan::tasks::Tasks::Lifelong) = (&pairs, config.tasks) {
                task_list = rhoplan::tasks::scen_task_list(&grid, pairs, config.robots);
            }
            let typed = config
                .config()
                .map_err(|e| CliError::input(anyhow!("{}invalid setting {e}", place(e.key))))?;
            let s = Scenario::from_map(grid, &typed, pairs.as_deref())
                .map_err(|e| CliError::input(anyhow!("{}: {e}", path.display())))?;
            (s, source)
        }
    };
    Ok(Setup {
        settings: config,
        scenario,
        source,
        task_list,
        scen_rows,
        map_file: map.file.is_some(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_flag_is_known_as_the_source_of_its_config_key() {
        use clap::{Args as _, FromArgMatches as _};
        // A sample value of each flag; a flag added without one here fails the test.
        let sample = |id: &str| -> Option<&str> {
            Some(match id {
                "size" => "4x4",
                "robots" | "steps" | "seed" | "refine_rounds" | "refine_work" | "refine_ms" => "2",
                "replan_horizon" | "index_horizon" | "visibility" | "communication" => "3",
                "obstacles" | "change_rate" | "dynamic_share" => "10",
                "change_mode" => "move",
                "policy" => "fixed:1",
                "range_rule" => "both",
                "planner" => "bfs",
                "replanning" => "full",
                "motion" => "hold",
                "following" => "any",
                "tasks" => "once",
                "moves" => "turn",
                "initial_plan" => "independent",
                "plan_window" => "8",
                "space_time_replan" => "true",
                "assignment" => "random",
                "unseen_cells" => "free",
                "keep_connected" | "bounded_search" | "no_resolution" | "wait_for_obstacles" => {
                    return None;
                }
                other => panic!("no sample value for --{other}"),
            })
        };
        let command = ScenarioFlags::augment_args(clap::Command::new("run"));
        let mut checked = 0;
        for arg in command.get_arguments() {
            let id = arg.get_id().as_str();
            if ["config", "profile", "map", "scen"].contains(&id) {
                continue;
            }
            let long = format!("--{}", arg.get_long().unwrap());
            let mut argv = vec!["run".to_string(), long.clone()];
            argv.extend(sample(id).map(String::from));
            let matches = command.clone().try_get_matches_from(&argv).unwrap();
            let flags = ScenarioFlags::from_arg_matches(&matches).unwrap();
            let key = match id {
                "size" => "width",
                "obstacles" => "obstacle_share",
                "no_resolution" => "resolution",
                other => other,
            };
            assert_eq!(flag_of(&flags, key), Some(long.as_str()), "{long}");
            checked += 1;
        }
        assert!(checked > 25, "{checked}");
    }

    #[test]
    fn robot_counts_parse_as_a_count_or_all() {
        assert_eq!(parse_robots("all"), Ok(RobotCount::All));
        assert_eq!(parse_robots("ALL"), Ok(RobotCount::All));
        assert_eq!(parse_robots("200"), Ok(RobotCount::Count(200)));
        assert!(parse_robots("-3")
            .unwrap_err()
            .contains("not a number of robots"));
        assert!(parse_robots("2.5").is_err());
    }

    #[test]
    fn sizes_parse() {
        assert_eq!(parse_size("50x40"), Ok((50, 40)));
        assert_eq!(parse_size("7×3"), Ok((7, 3)));
        assert!(parse_size("0x5").is_err());
        assert!(parse_size("50").is_err());
        assert!(parse_size("ax5").is_err());
    }

    #[test]
    fn enums_parse_with_clear_errors() {
        assert_eq!(parse_change_mode("mixed"), Ok(ChangeMode::Mixed));
        assert_eq!(parse_planner("astar"), Ok(PlannerKind::AStar));
        assert_eq!(parse_assignment("in-order"), Ok(Assignment::InOrder));
        assert!(parse_planner("dijkstra")
            .unwrap_err()
            .contains("bfs or astar"));
    }

    /// A value's name as the config file spells it (its serde string).
    fn serde_name(v: impl serde::Serialize) -> String {
        serde_json::to_value(v)
            .unwrap()
            .as_str()
            .unwrap()
            .to_string()
    }

    #[test]
    fn run_help_shows_the_defaults_of_config() {
        use clap::Args as _;
        let d = Settings::default();
        let expected = [
            ("size", format!("{}x{}", d.width, d.height)),
            ("robots", d.robots.to_string()),
            ("obstacles", d.obstacle_share.to_string()),
            ("change_rate", d.change_rate.to_string()),
            ("change_mode", serde_name(d.change_mode)),
            ("policy", d.policy.to_string()),
            ("range_rule", d.range_rule.to_string()),
            ("steps", d.steps.to_string()),
            ("seed", d.seed.to_string()),
            ("planner", serde_name(d.planner)),
            ("replanning", serde_name(d.replanning)),
            ("dynamic_share", d.dynamic_share.to_string()),
            ("tasks", d.tasks.name().to_string()),
            ("moves", d.moves.name().to_string()),
            ("space_time_replan", d.space_time_replan.to_string()),
            ("initial_plan", serde_name(d.initial_plan)),
            ("refine_rounds", d.refine_rounds.to_string()),
            ("motion", d.motion.name().to_string()),
            ("following", d.following.name().to_string()),
            ("visibility", d.visibility.to_string()),
            ("communication", d.communication.to_string()),
            ("unseen_cells", serde_name(d.unseen_cells)),
        ];
        let command = ScenarioFlags::augment_args(clap::Command::new("run"));
        for (id, value) in expected {
            let arg = command
                .get_arguments()
                .find(|a| a.get_id() == id)
                .unwrap_or_else(|| panic!("no flag {id}"));
            let help = arg.get_help().map(|h| h.to_string()).unwrap_or_default();
            let help = help.split_whitespace().collect::<Vec<_>>().join(" ");
            assert!(
                help.contains(&format!("[default: {value}")),
                "--{id}: {help}"
            );
            // A default the profile does not change is said plainly, with no exception.
            if id == "tasks" {
                assert!(
                    help.contains(&format!("[default: {value}]")),
                    "--{id}: {help}"
                );
            }
        }
        assert!(d.replan_horizon.is_none() && d.assignment.is_none());
    }

    #[test]
    fn the_config_keys_are_the_structs_fields() {
        let keys = struct_keys::<Settings>();
        let json = serde_json::to_value(Settings {
            visibility: Radius::Cells(3.0),
            communication: Radius::Cells(3.0),
            unseen_cells: UnseenCells::Free,
            record_views: true,
            // Written only when not the default (the paper's outputs stay as they were).
            motion: rhoplan::motion::Motion::Pibt,
            following: rhoplan::motion::Following::Never,
            tasks: rhoplan::tasks::Tasks::Lifelong,
            space_time_replan: false,
            index_horizon: Some(32),
            keep_connected: true,
            initial_plan: rhoplan::config::InitialPlan::Joint,
            refine_rounds: 5,
            plan_window: rhoplan::motion::joint::PlanWindow::Steps(16),
            plan_window_table: rhoplan::range::RangeTable::default_window(),
            refine_work: 7,
            refine_ms: Some(2.0),
            wait_for_obstacles: true,
            moves: rhoplan::turning::Moves::Turn,
            ..Settings::default()
        })
        .unwrap();
        let fields: Vec<&str> = json
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        let mut sorted = keys.to_vec();
        sorted.sort_unstable();
        let mut expected = fields.clone();
        expected.sort_unstable();
        assert_eq!(sorted, expected);
    }

    #[test]
    fn config_errors_carry_file_line_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.toml");
        std::fs::write(&p, "[simulation]\nrobots = 5\nrobts = 3\n").unwrap();
        let e = read_config(&p).unwrap_err();
        assert_eq!(e.code, 2);
        let msg = e.to_string();
        assert!(msg.contains("c.toml:3:1"), "{msg}");
        assert!(msg.contains("robts"), "{msg}");
    }
}
