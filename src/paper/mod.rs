//! `rhoplan paper` and `rhoplan merge`: the paper's two-stage study in one command, and the
//! combination of the shards of a study.
//!
//! The experiment logic (run list, seeds, statistics, the derived ρ table, the reduction
//! factors) is the library's [`rhoplan::experiments`]; this module runs the list in parallel
//! ([`exec`]), keeps `runs.jsonl` ([`store`]) and writes the tables ([`tables`]), the
//! figures ([`plots`]) and the report ([`report`]). See `docs/paper-study.md`.

mod ablation;
mod exec;
mod plots;
mod report;
mod store;
mod sweep;
mod tables;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::anyhow;
use clap::Args;
use rhoplan::avoidance::YieldRule;
use rhoplan::environment::ChangeMode;
use rhoplan::experiments::{
    empirical_table, Empirical, Interval, MapData, ModelChoices, MotionRuns, PairedRuns,
    PolicyKind, Premise, RunKey, ScenRows, Shard, Stage, Stage1, Stage2Row, Study, StudyMap,
    StudyPolicy, Tables, Tolerance, DEFAULT_THETA, PAPER_RATES,
};
use rhoplan::range::RangeRule;

use crate::error::{CliError, CliResult};
use crate::files::{check_distinct, Named};
use crate::settings::{parse_radius, parse_size, read_map, read_scen};
use rhoplan::belief::Radius;

use self::exec::Runner;
use self::store::{Line, RunLog};

/// The comma-separated rates of `--rates`.
#[derive(Debug, Clone)]
pub struct Rates(pub Vec<f64>);

/// The comma-separated motion layers of `--motions`.
#[derive(Debug, Clone)]
pub struct Motions(pub Vec<rhoplan::motion::Motion>);

/// The comma-separated policies of `--policies`.
#[derive(Debug, Clone)]
pub struct Policies(pub Vec<StudyPolicy>);

/// Flags of `rhoplan paper`.
#[derive(Debug, Args)]
pub struct PaperArgs {
    /// Simulations per rate (and per policy in stage 2).
    #[arg(long, value_name = "N", default_value_t = 50, value_parser = parse_sims)]
    pub sims: u32,
    /// Steps (simulation cycles) per run.
    #[arg(long, value_name = "N", default_value_t = 150, value_parser = parse_steps)]
    pub steps: u32,
    /// Rates of map change ω, in % per step, comma-separated [default: Table I's
    /// 0,0.04,0.4,1,2,3,4,5,10,20,30,40,50,60].
    #[arg(long, value_name = "LIST", value_parser = parse_rates)]
    pub rates: Option<Rates>,
    /// Number of robots n.
    #[arg(long, value_name = "N", default_value_t = 20)]
    pub robots: usize,
    /// Map size W×H.
    #[arg(long, value_name = "WxH", default_value = "50x50", value_parser = parse_size)]
    pub size: (u32, u32),
    /// α: obstacle share of the map, in % (0 to < 100).
    #[arg(long, value_name = "PCT", default_value_t = 25.0)]
    pub obstacles: f64,
    /// Run the whole study on this map (MovingAI `.map`, or a plain text grid for any other
    /// extension) instead of a generated map per run; its size and α replace --size and
    /// --obstacles.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["size", "obstacles"])]
    pub map: Option<PathBuf>,
    /// MovingAI `.scen` file of --map with the robots' starts and goals (without it, they are
    /// drawn per run from its seed, in the largest connected free area).
    #[arg(long, value_name = "FILE", requires = "map")]
    pub scen: Option<PathBuf>,
    /// Which rows of --scen each simulation takes: blocks (simulation s takes rows s·n to
    /// s·n + n − 1, wrapping around the file) or first (every simulation the first n rows)
    /// [default: blocks].
    #[arg(long, value_name = "HOW", requires = "scen", value_parser = parse_scen_rows)]
    pub scen_rows: Option<ScenRows>,
    /// Share of --map's obstacles that are dynamic, in % (the others stay as walls; ω is a
    /// share of the dynamic ones) [default: 100].
    #[arg(long, value_name = "PCT", requires = "map", value_parser = parse_share)]
    pub dynamic_share: Option<f64>,
    /// Stage-2 policies, comma-separated: none, fixed:N, adaptive (Table II), adaptive-derived
    /// (the table derived from stage 1), adaptive-empirical (the table chosen from the fixed
    /// ranges of stage 2), adaptive:oracle, window:W, window:adaptive, window:adaptive:oracle,
    /// window-derived (the adaptive window with the window table derived from stage 1); each
    /// may end in @both or @either to run under that range rule [default: none, fixed:1
    /// to fixed:5, adaptive, adaptive-derived, adaptive-empirical, adaptive:oracle, window:5,
    /// window:adaptive].
    #[arg(long, value_name = "LIST", value_parser = parse_policies)]
    pub policies: Option<Policies>,
    /// Range rule of the stage-2 runs (a policy ending in @both or @either has its own): both
    /// (a resolution takes a slot of each of its two robots, the paper's) or either.
    #[arg(long, value_name = "RULE", default_value = "both", value_parser = crate::settings::parse_range_rule)]
    pub range_rule: RangeRule,
    /// How obstacles change in every run: move, teleport or mixed.
    #[arg(long, value_name = "MODE", default_value = "move", value_parser = crate::settings::parse_change_mode)]
    pub change_mode: ChangeMode,
    /// In every run, a changed obstacle never takes a cell that would cut the map apart, so
    /// every target stays reachable (beyond the paper; e.g. for maps with one-cell aisles).
    #[arg(long)]
    pub keep_connected: bool,
    /// Who yields in a collision: cheaper (the cheaper detour) or priority (the higher index).
    #[arg(long, value_name = "RULE", default_value = "cheaper", value_parser = crate::settings::parse_yield_rule)]
    pub yield_rule: YieldRule,
    /// Motion layer of stage 2's runs: hold (the paper's safety check), pibt, lacam or joint (the
    /// same as --motions LAYER).
    #[arg(long, value_name = "LAYER", default_value = "hold", value_parser = crate::settings::parse_motion, conflicts_with = "motions")]
    pub motion: rhoplan::motion::Motion,
    /// Motion layers of stage 2, comma-separated (hold, pibt, lacam, joint): every stage-2 run is done
    /// under each, with the same seed (paired); the study's tables and figures are the first
    /// layer's, and motions.csv and the report set the layers side by side [default: hold].
    #[arg(long, value_name = "LIST", value_parser = parse_motions)]
    pub motions: Option<Motions>,
    /// First radius of the collision area, in cells (1 to 3).
    #[arg(long, value_name = "R", default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=3))]
    pub area_radius: u32,
    /// A robot that replans frees its partners' slots of its void resolutions too (default:
    /// they keep them until time passes them).
    #[arg(long)]
    pub free_partner_slots: bool,
    /// After the study, rerun it once per modelling choice that may explain a gap to the
    /// paper's numbers (range rule, partner slots, robots, change mode, yield rule, area
    /// radius), each into DIR/ablation/NAME with the paper's policies, and add the ablation
    /// table to the report (docs/paper-study.md lists the variants).
    #[arg(long, conflicts_with_all = ["shard", "radius_sweep"])]
    pub ablation: bool,
    /// Master seed: each run's seed comes from it and the simulation number (the same at
    /// every ω and under every policy: common random numbers).
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,
    /// θ of the derived table: ρ(ω) = the largest r ≤ 5 such that the lower 95 % bound of
    /// every realised share p_1 … p_r is ≥ θ, made non-increasing in ω.
    #[arg(long, value_name = "SHARE", default_value_t = DEFAULT_THETA, value_parser = parse_theta)]
    pub theta: f64,
    /// Tolerance of the empirical table: a fixed ρ is taken at ω when its mean paired increase
    /// of safety waits per run against none is at most this.
    #[arg(long, value_name = "N", default_value_t = Tolerance::default().safety_waits, value_parser = parse_tolerance)]
    pub tolerance_waits: f64,
    /// Tolerance of the empirical table: … and its mean paired increase of the sum of costs is
    /// at most this many % of none's.
    #[arg(long, value_name = "PCT", default_value_t = Tolerance::default().sum_of_costs, value_parser = parse_tolerance)]
    pub tolerance_cost: f64,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "N", value_parser = parse_threads)]
    pub threads: Option<usize>,
    /// Output folder (created if missing; without --resume its runs.jsonl is replaced).
    #[arg(long, value_name = "DIR", default_value = "results/paper")]
    pub out: PathBuf,
    /// Continue a killed study from the folder's runs.jsonl (same settings needed).
    #[arg(long)]
    pub resume: bool,
    /// Run only shard K of N of the run list; combine the shards with `rhoplan merge`.
    #[arg(long, value_name = "K/N", value_parser = parse_shard)]
    pub shard: Option<Shard>,
    /// Visibility radius of the robots in every run, in cells, or global [default: global,
    /// Table I's 80 cells on 50×50]. Limited, each robot plans on its own belief of the map.
    #[arg(long, value_name = "R", allow_negative_numbers = true, value_parser = parse_radius)]
    pub visibility: Option<Radius>,
    /// Communication radius of the robots in every run, in cells, or global [default: global].
    #[arg(long, value_name = "R", allow_negative_numbers = true, value_parser = parse_radius)]
    pub communication: Option<Radius>,
    /// Rerun the study once per radius, comma-separated (cells ≥ 0 or global), each into
    /// DIR/radius-R, then write DIR/radius-sweep.csv and the figure radius-sweep.svg/.png
    /// (cs, safety waits and surprises against the radius, one line per policy). The radius
    /// applies to visibility and communication alike, except one fixed by its own flag.
    #[arg(long, value_name = "LIST", value_parser = sweep::parse_radii, conflicts_with = "shard")]
    pub radius_sweep: Option<sweep::Radii>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
    /// Testing aid: stop starting runs once N runs are finished, leaving the folder as a
    /// killed study would (continue with --resume).
    #[arg(long, value_name = "N", hide = true)]
    pub stop_after: Option<u64>,
}

/// Flags of `rhoplan merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shards' result folders (`rhoplan paper --shard K/N --out DIR`).
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// Output folder of the whole study.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Worker threads for the derived-table runs (default: one per core).
    #[arg(long, value_name = "N", value_parser = parse_threads)]
    pub threads: Option<usize>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

fn parse_sims(s: &str) -> Result<u32, String> {
    match s.trim().parse::<u32>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("'{s}' is not a number of simulations ≥ 1")),
    }
}

fn parse_steps(s: &str) -> Result<u32, String> {
    let max = rhoplan::config::MAX_STEPS;
    match s.trim().parse::<u32>() {
        Ok(n) if (1..=max).contains(&n) => Ok(n),
        _ => Err(format!("'{s}' is not a number of steps from 1 to {max}")),
    }
}

fn parse_threads(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if (1..=4096).contains(&n) => Ok(n),
        _ => Err(format!("'{s}' is not a number of threads from 1 to 4096")),
    }
}

fn parse_theta(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v > 0.0 && v <= 1.0 => Ok(v),
        _ => Err(format!("'{s}' is not a share θ in (0, 1]")),
    }
}

fn parse_tolerance(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("'{s}' is not a tolerance ≥ 0")),
    }
}

fn parse_scen_rows(s: &str) -> Result<ScenRows, String> {
    match s.trim() {
        "blocks" => Ok(ScenRows::Blocks),
        "first" => Ok(ScenRows::First),
        _ => Err(format!("unknown rows '{s}' (expected blocks or first)")),
    }
}

fn parse_share(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && (0.0..=100.0).contains(&v) => Ok(v),
        _ => Err(format!("'{s}' is not a share in % from 0 to 100")),
    }
}

fn parse_shard(s: &str) -> Result<Shard, String> {
    s.parse()
        .map_err(|e: rhoplan::experiments::StudyError| e.to_string())
}

/// Parse `--rates`: numbers in % from 0 to 100, distinct; sorted increasing.
fn parse_rates(s: &str) -> Result<Rates, String> {
    let mut rates = Vec::new();
    for part in s.split(',') {
        let part = part.trim();
        let v: f64 = part
            .parse()
            .map_err(|_| format!("'{part}' is not a number (rates are in % per step)"))?;
        if !(v.is_finite() && (0.0..=100.0).contains(&v)) {
            return Err(format!("rate {part} is not from 0 to 100 (% per step)"));
        }
        if rates.contains(&v) {
            return Err(format!("rate {part} is given twice"));
        }
        rates.push(v);
    }
    rates.sort_by(f64::total_cmp);
    Ok(Rates(rates))
}

/// Parse `--motions`: motion layers, distinct, in the given order.
fn parse_motions(s: &str) -> Result<Motions, String> {
    let mut layers = Vec::new();
    for part in s.split(',') {
        let m = crate::settings::parse_motion(part.trim())?;
        if layers.contains(&m) {
            return Err(format!("motion layer {} is given twice", m.name()));
        }
        layers.push(m);
    }
    Ok(Motions(layers))
}

/// Parse `--policies`: study policy names, distinct, in the given order.
fn parse_policies(s: &str) -> Result<Policies, String> {
    let mut policies = Vec::new();
    for part in s.split(',') {
        let p: StudyPolicy = part
            .parse()
            .map_err(|e: rhoplan::range::RangeError| e.to_string())?;
        if policies.contains(&p) {
            return Err(format!("policy {p} is given twice"));
        }
        policies.push(p);
    }
    Ok(Policies(policies))
}

/// The study the flags describe, validated.
fn study_of(args: &PaperArgs) -> CliResult<Study> {
    // --motions with one layer is --motion; with more, the first is the study's layer.
    let (motion, motions) = match &args.motions {
        Some(m) if m.0.len() > 1 => (m.0[0], m.0.clone()),
        Some(m) => (m.0[0], Vec::new()),
        None => (args.motion, Vec::new()),
    };
    let study = Study {
        width: args.size.0,
        height: args.size.1,
        robots: args.robots,
        obstacle_share: args.obstacles,
        rates: args
            .rates
            .as_ref()
            .map_or_else(|| PAPER_RATES.to_vec(), |r| r.0.clone()),
        steps: args.steps,
        sims: args.sims,
        seed: args.seed,
        theta: args.theta,
        range_rule: args.range_rule,
        tolerance: Tolerance {
            safety_waits: args.tolerance_waits,
            sum_of_costs: args.tolerance_cost,
        },
        policies: args
            .policies
            .as_ref()
            .map_or_else(StudyPolicy::defaults, |p| p.0.clone()),
        map: None,
        visibility: args.visibility.unwrap_or_default(),
        communication: args.communication.unwrap_or_default(),
        model: ModelChoices {
            change_mode: args.change_mode,
            keep_connected: args.keep_connected,
            yield_rule: args.yield_rule,
            area_radius: args.area_radius,
            free_partner_slots: args.free_partner_slots,
            motion,
        },
        motions,
    };
    let study = match &args.map {
        None => study,
        Some(path) => study.on_map(read_study_map(args, path)?),
    };
    study
        .validate()
        .map_err(|e| CliError::input(anyhow!("invalid setting {e}")))?;
    // The first run's scenario, before any file is touched: most impossible settings (too
    // many robots for the map) show here.
    if let Some(first) = study.runs().first() {
        let config = study
            .config(first, &Tables::default())
            .map_err(|e| CliError::input(anyhow!("invalid setting {e}")))?;
        let on = study
            .map
            .as_ref()
            .map(|m| format!("{}: ", m.file))
            .unwrap_or_default();
        study
            .scenario(first, &config)
            .map_err(|e| CliError::input(anyhow!("impossible setting: {on}{e}")))?;
    }
    Ok(study)
}

/// Read `--map` (and `--scen`) into the study's map.
fn read_study_map(args: &PaperArgs, path: &Path) -> CliResult<StudyMap> {
    let grid = read_map(path, rhoplan::map::DEFAULT_MAX_CELLS)?;
    let pairs = match &args.scen {
        Some(scen) => {
            let pairs = read_scen(scen, &grid, path)?;
            if pairs.len() < args.robots {
                return Err(CliError::input(anyhow!(
                    "{}: {} rows, fewer than the {} robots of --robots (each robot takes a row)",
                    scen.display(),
                    pairs.len(),
                    args.robots
                )));
            }
            Some(pairs)
        }
        None => None,
    };
    Ok(StudyMap::new(
        path.display().to_string(),
        args.scen.as_ref().map(|p| p.display().to_string()),
        args.scen_rows,
        args.dynamic_share.unwrap_or(100.0),
        MapData { grid, pairs },
    ))
}

/// Read the map of a study made with `--map` from the path its `study.json` names, and check
/// it against the study's digest (for `merge`, whose folders hold no map).
fn attach_map(study: &mut Study) -> CliResult {
    let Some(map) = &mut study.map else {
        return Ok(());
    };
    if map.data.is_some() {
        return Ok(());
    }
    let path = PathBuf::from(&map.file);
    let grid = read_map(&path, rhoplan::map::DEFAULT_MAX_CELLS)
        .map_err(|e| CliError::input(anyhow!("the study's map (study.json): {e}")))?;
    let pairs = match &map.scen {
        Some(scen) => Some(
            read_scen(Path::new(scen), &grid, &path)
                .map_err(|e| CliError::input(anyhow!("the study's scenario (study.json): {e}")))?,
        ),
        None => None,
    };
    map.attach(MapData { grid, pairs }).map_err(|e| {
        CliError::input(anyhow!(
            "{}: not the map the study was run on: {e}",
            path.display()
        ))
    })
}

/// Everything the tables, figures and report are made of: the study and its statistics.
pub struct Results<'a> {
    /// The study.
    pub study: &'a Study,
    /// Stage 1's statistics and the derived table.
    pub stage1: Stage1,
    /// Stage 1's test of the paper's premise: the shares by time to collision and by rank
    /// within equal counts, and the derived window table.
    pub premise: Premise,
    /// Stage 2's means and intervals per rate and policy.
    pub stage2: Vec<Stage2Row>,
    /// Stage 2's runs paired by simulation (the first motion layer's).
    pub paired: PairedRuns,
    /// Stage 2's runs under every motion layer, when the study compares layers.
    pub motions: Option<MotionRuns>,
    /// The empirical table, when the study has `none` and fixed ranges.
    pub empirical: Option<Empirical>,
    /// Stage 1: per simulation, the mean over ω of the collisions per robot on the initial
    /// plans (2 × pairs / n at t = 1); their mean and interval over the simulations.
    pub initial_per_robot: Interval,
    /// Stage 1: per simulation, the mean over ω of the distinct collisions ever predicted per
    /// robot (first sightings at ranks 1…8, / n); mean and interval over the simulations.
    pub distinct_per_robot: Interval,
    /// Executed collisions in all stage-2 runs (must be 0).
    pub executed: u64,
    /// Stage-2 runs (under every motion layer).
    pub stage2_runs: usize,
}

impl<'a> Results<'a> {
    /// The statistics of the finished runs `done` of `study`.
    pub fn of(study: &'a Study, done: &[Line]) -> Self {
        let records: Vec<_> = done.iter().map(|l| (l.key, &l.record)).collect();
        let paired = PairedRuns::from_records(study, records.iter().copied());
        let robots = study.robots.max(1) as f64;
        let per_sim = |value: &dyn Fn(&Line) -> Option<f64>| {
            let sims: Vec<f64> = (0..study.sims)
                .filter_map(|sim| {
                    let v: Vec<f64> = done
                        .iter()
                        .filter(|l| l.key.stage == Stage::Research && l.key.sim == sim)
                        .filter_map(value)
                        .collect();
                    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
                })
                .collect();
            Interval::of(&sims)
        };
        let initial_per_robot = per_sim(&|l| {
            let first = l.record.steps.as_ref()?.collisions_found.first()?;
            Some(2.0 * f64::from(*first) / robots)
        });
        let distinct_per_robot =
            per_sim(&|l| Some(l.record.metrics.rank_predicted.iter().sum::<u64>() as f64 / robots));
        let algorithm = || done.iter().filter(|l| l.key.stage == Stage::Algorithm);
        Results {
            study,
            stage1: Stage1::from_records(study, records.iter().copied()),
            premise: Premise::from_records(study, records.iter().copied()),
            stage2: Stage2Row::from_records(study, records.iter().copied()),
            empirical: empirical_table(study, &paired),
            paired,
            motions: study
                .compares_motions()
                .then(|| MotionRuns::from_records(study, records.iter().copied())),
            initial_per_robot,
            distinct_per_robot,
            executed: algorithm()
                .map(|l| l.record.metrics.executed_collisions)
                .sum(),
            stage2_runs: algorithm().count(),
        }
    }
}

/// What the command says as it goes, and how it runs.
#[derive(Debug, Clone, Copy)]
struct Options {
    command: &'static str,
    threads: Option<usize>,
    quiet: bool,
    stop_after: Option<u64>,
}

impl Options {
    /// The options of `rhoplan paper` (and of each study of `--radius-sweep`).
    fn paper(args: &PaperArgs) -> Self {
        Self {
            command: "paper",
            threads: args.threads,
            quiet: args.quiet,
            stop_after: args.stop_after,
        }
    }
}

/// Refuse, before any work, an input of `paper` (`--map`, `--scen`) that is one of the files
/// the study would write or remove in `--out` (its sub-studies' folders included).
fn check_files(args: &PaperArgs) -> CliResult {
    let mut files: Vec<Named> = Vec::new();
    files.extend(args.map.iter().map(|p| Named::input("--map", p)));
    files.extend(args.scen.iter().map(|p| Named::input("--scen", p)));
    if files.is_empty() {
        return Ok(());
    }
    let mut outputs = store::study_files(&args.out);
    if let Some(radii) = &args.radius_sweep {
        for name in &store::TOP_RESULTS[..3] {
            outputs.push(args.out.join(name));
        }
        for &r in &radii.0 {
            outputs.extend(store::study_files(
                &args.out.join(format!("radius-{}", sweep::label(r))),
            ));
        }
    }
    if args.ablation {
        outputs.push(args.out.join(store::TOP_RESULTS[3]));
        for v in &ablation::VARIANTS {
            outputs.extend(store::study_files(&args.out.join("ablation").join(v.name)));
        }
    }
    let by = format!("--out {}:", args.out.display());
    files.extend(outputs.iter().map(|p| Named::output(by.as_str(), p)));
    check_distinct(&files)
}

/// Warn of the paper flags that have no effect on the study's runs (the library's rules,
/// [`Study::moot`]); the run goes on.
fn check_effect(args: &PaperArgs, study: &Study) -> CliResult {
    for m in study.moot() {
        let flag = match m.key {
            "communication" => args.communication.map(|c| format!("--communication {c}")),
            "keep_connected" => args.keep_connected.then(|| "--keep-connected".to_string()),
            _ => None,
        };
        if let Some(flag) = flag {
            let hint = if m.key == "communication" && args.visibility.is_none() {
                " (the default; give --visibility R)"
            } else {
                ""
            };
            errln!(
                "warning: {flag} has no effect {}{hint}; it is ignored",
                m.why
            )?;
        }
    }
    Ok(())
}

/// The radius sweep's one contradiction: the visibility fixed at global.
fn check_sweep(args: &PaperArgs) -> CliResult {
    // Not a setting without effect but a contradiction: the sweep asked for cannot be run.
    if args.radius_sweep.is_some() && args.visibility.is_some_and(|v| v.is_global()) {
        return Err(CliError::input(anyhow!(
            "--radius-sweep with --visibility global sweeps only the communication radius, which \
             has no effect with a global visibility: leave out --visibility global"
        )));
    }
    Ok(())
}

/// `rhoplan paper`.
pub fn paper(args: PaperArgs) -> CliResult {
    check_files(&args)?;
    if let Some(radii) = &args.radius_sweep {
        check_sweep(&args)?;
        return sweep::sweep(&args, radii);
    }
    let started = Instant::now();
    let study = study_of(&args)?;
    check_effect(&args, &study)?;
    // The ablation's studies are checked before any file is touched.
    let variants = if args.ablation {
        ablation::studies(&study)?
    } else {
        Vec::new()
    };
    let options = Options::paper(&args);
    store::prepare_dir(&args.out)?;
    let done = if args.resume {
        store::resume(&args.out, &study, args.shard)?
    } else {
        store::start(&args.out, &study, args.shard)?;
        Vec::new()
    };
    let done = execute(&args.out, &study, args.shard, done, options, started)?;
    if args.ablation {
        let results = Results::of(&study, &done);
        let rows = ablation::run(&args.out, args.resume, &results, &variants, options)?;
        report::write(&args.out, &results, done.len(), Some(&rows))?;
        if !args.quiet {
            outln!(
                "rhoplan paper: ablation of {} variants in {:.1} s → {} (report.md updated)",
                variants.len(),
                started.elapsed().as_secs_f64(),
                args.out.join("ablation.csv").display()
            )?;
        }
    }
    Ok(())
}

/// `rhoplan merge`.
pub fn merge(args: MergeArgs) -> CliResult {
    let started = Instant::now();
    // The output folder is rewritten: it may not be one of the shards' folders.
    let mut folders: Vec<Named> = args
        .dirs
        .iter()
        .map(|d| Named::input("shard folder", d))
        .collect();
    folders.push(Named::output("--out", &args.out));
    check_distinct(&folders)?;
    let (mut study, lines) = store::gather(&args.dirs)?;
    attach_map(&mut study)?;
    let options = Options {
        command: "merge",
        threads: args.threads,
        quiet: args.quiet,
        stop_after: None,
    };
    store::prepare_dir(&args.out)?;
    store::start(&args.out, &study, None)?;
    store::rewrite(&args.out, &lines)?;
    execute(&args.out, &study, None, lines, options, started).map(drop)
}

/// Run what is left of the study (or shard) in `out`, then write its files; returns every
/// finished run.
fn execute(
    out: &Path,
    study: &Study,
    shard: Option<Shard>,
    mut done: Vec<Line>,
    options: Options,
    started: Instant,
) -> CliResult<Vec<Line>> {
    let runner = Runner::new(options.threads, options.quiet, options.stop_after)?;
    let before = done.len();
    let planned = study.shard_runs(shard);
    let have: std::collections::HashSet<_> = done.iter().map(|l| l.key).collect();
    let pending = |stage: Stage| -> Vec<_> {
        planned
            .iter()
            .copied()
            .filter(|k| k.stage == stage && !have.contains(k))
            .collect()
    };
    let (pending1, pending2) = (pending(Stage::Research), pending(Stage::Algorithm));
    let simulating = Instant::now();
    {
        let log = RunLog::append(out)?;
        let mut tables = Tables::default();
        done.extend(runner.run(study, "stage 1", &pending1, &tables, &log)?);
        // The runs that wait for a table made of other runs: the derived table needs all of
        // stage 1, the empirical table the stage-2 runs of none and the fixed ranges. A shard
        // leaves them to the merge (`Study::shard_runs`).
        let whole = shard.is_none();
        if whole && !runner.stopped() {
            let records = done.iter().map(|l| (l.key, &l.record));
            tables.derived = Some(Stage1::from_records(study, records).table);
            if study
                .policies
                .iter()
                .any(|p| p.kind == PolicyKind::WindowDerived)
            {
                let records = done.iter().map(|l| (l.key, &l.record));
                tables.derived_window = Some(Premise::from_records(study, records).window_table);
            }
        }
        let (later, first): (Vec<RunKey>, Vec<RunKey>) = pending2
            .iter()
            .partition(|k| study.needs_empirical_table(k));
        done.extend(runner.run(study, "stage 2", &first, &tables, &log)?);
        if whole && !runner.stopped() && !later.is_empty() {
            let paired = PairedRuns::from_records(study, done.iter().map(|l| (l.key, &l.record)));
            tables.empirical = empirical_table(study, &paired).map(|e| e.table);
        }
        done.extend(runner.run(study, "stage 2, empirical table", &later, &tables, &log)?);
    }
    let simulation_time = simulating.elapsed();
    if runner.stopped() {
        return Err(CliError::failure(anyhow!(
            "stopped after {} runs (--stop-after); continue with --resume --out {}",
            runner.finished(),
            out.display()
        )));
    }
    done.sort_by_key(|l| l.key);
    store::rewrite(out, &done)?;
    let new = done.len() - before;
    let writing = Instant::now();
    if let Some(s) = shard {
        if !options.quiet {
            outln!(
                "rhoplan paper: shard {s} done, {} runs ({new} of them now) in {:.1} s → {}",
                done.len(),
                started.elapsed().as_secs_f64(),
                out.display()
            )?;
            outln!(
                "  combine the shards with: rhoplan merge DIR... --out DIR (it also runs the \
                 adaptive-derived and adaptive-empirical policies, which need the other runs)"
            )?;
        }
        return Ok(done);
    }
    let results = Results::of(study, &done);
    let aggregation_time = writing.elapsed();
    let figures = Instant::now();
    tables::write_all(out, &results)?;
    let tables_time = figures.elapsed();
    let drawing = Instant::now();
    plots::write_all(out, &results)?;
    let plots_time = drawing.elapsed();
    let reporting = Instant::now();
    let executed = results.executed;
    report::write(out, &results, done.len(), None)?;
    let report_time = reporting.elapsed();
    if !options.quiet {
        let s1 = done
            .iter()
            .filter(|l| l.key.stage == Stage::Research)
            .count();
        outln!(
            "rhoplan {}: {s1} stage-1 and {} stage-2 runs ({new} of them now) in {:.1} s → {}",
            options.command,
            done.len() - s1,
            started.elapsed().as_secs_f64(),
            out.display()
        )?;
        outln!(
            "  time: simulation {:.2} s, aggregation {:.3} s, tables {:.3} s, figures {:.2} s, \
             report {:.3} s",
            simulation_time.as_secs_f64(),
            aggregation_time.as_secs_f64(),
            tables_time.as_secs_f64(),
            plots_time.as_secs_f64(),
            report_time.as_secs_f64()
        )?;
        outln!("  executed collisions in stage 2: {executed} (must be 0); see report.md")?;
    }
    if executed > 0 {
        return Err(CliError::failure(anyhow!(
            "{executed} executed collisions in stage 2 (must be 0): see runs.jsonl"
        )));
    }
    Ok(done)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn list_flags_parse() {
        assert_eq!(parse_rates("5, 0,0.4").unwrap().0, vec![0.0, 0.4, 5.0]);
        for bad in ["-1", "101", "x", "1,,2", "1,1", "nan", "inf"] {
            assert!(parse_rates(bad).is_err(), "{bad}");
        }
        let p = parse_policies("none,adaptive-derived,fixed:2").unwrap().0;
        assert_eq!(p.len(), 3);
        assert!(parse_policies("none,lazy").is_err());
        assert!(parse_policies("none,none").is_err());
        assert!(parse_theta("0").is_err() && parse_theta("1.1").is_err());
        assert_eq!(parse_theta("1"), Ok(1.0));
        assert!(parse_sims("0").is_err());
        assert!(parse_shard("3/2").is_err());
    }
}
