//! `report.md`: the setup, every headline number of the paper beside ours with its interval,
//! the range rule, the three ρ tables, the price of laziness and, with `--ablation`, the
//! modelling choices that measure the cause of each gap. Every number is computed from the
//! runs; the sentences that compare choose their words from the numbers.

use std::fmt::Write as _;
use std::path::Path;

use rhoplan::experiments::{
    bootstrap_ratio, derive_range_first_rule, policy_reduction, repeat_threshold, Band, Bounds,
    Interval, PairedReduction, PolicyKind, RepeatLevel, ScenRows, Stage2Row, Study, StudyMap,
    StudyPolicy, BOOTSTRAP_RESAMPLES, HIGH_RATE, MAX_DERIVED_RANGE,
};
use rhoplan::range::{OmegaSource, RangePolicy, RangeRule, RangeTable, WindowSize};

use super::ablation::{AblationRow, Variant};
use super::tables::toml_table;
use super::Results;
use crate::error::CliResult;
use crate::files::write_atomic;

/// The paper's reduction factors of cs against "without algorithm", in the order of
/// [`Claims::FACTORS`].
const PAPER_FACTORS: [f64; 6] = [1.97, 2.25, 1.68, 1.30, 1.21, 1.44];

/// The paper's order of the policies by their saving, largest first.
const PAPER_ORDER: [&str; 5] = ["fixed:1", "adaptive", "fixed:2", "fixed:3", "none"];

/// The headline numbers of a study that the paper gives numbers for, computed the same way for
/// the study and each ablation variant.
pub struct Claims {
    /// The reduction factors of cs against `none`, by [`Claims::FACTORS`], with their paired
    /// bootstrap intervals.
    pub factors: Vec<Option<PairedReduction>>,
    /// cs of `none` per run at ω = 5.
    pub none_cs_at_5: Option<Interval>,
    /// cs of `none` per run at ω = 0.
    pub none_cs_at_0: Option<Interval>,
    /// Σ cs(none, ω = 5) / Σ cs(none, ω = 0) over the simulations, with its bootstrap interval.
    pub static_ratio: Option<(f64, Option<Bounds>)>,
    /// Collisions per robot on the initial plans (2 × pairs / n at t = 1), mean over ω.
    pub initial_per_robot: Interval,
    /// Distinct collisions ever predicted per robot in a run, mean over ω.
    pub distinct_per_robot: Interval,
    /// The smallest ω from which on fewer than one collision repeats per step (mean reading).
    pub repeat_limit: Option<f64>,
    /// The same per robot at the worst step (peak ÷ n).
    pub repeat_limit_per_robot: Option<f64>,
    /// Fig. 5a's "ω = 0 is the upper limit": of the (low ω > 0, step) points, how many have
    /// the ω = 0 curve on or above the other's, and how many there are.
    pub upper_limit: Option<(usize, usize)>,
    /// Slots overdrawn per run under `fixed:1` (mean over ω).
    pub overdrawn: Option<f64>,
    /// Safety waits per run under `fixed:1` (mean over ω).
    pub safety_waits: Option<f64>,
}

impl Claims {
    /// The reduction factors the paper gives: policy and band.
    pub const FACTORS: [(&'static str, Band); 6] = [
        ("fixed:1", Band::All),
        ("fixed:1", Band::Low),
        ("fixed:1", Band::High),
        ("fixed:2", Band::All),
        ("fixed:3", Band::All),
        ("adaptive", Band::All),
    ];

    /// The claims of a finished study.
    pub fn of(results: &Results) -> Claims {
        let study = results.study;
        let factors = Self::FACTORS
            .iter()
            .map(|&(name, band)| {
                let p = named(study, name)?;
                results.paired.reduction(study, p, "cs", band)
            })
            .collect();
        let none = study.baseline();
        let cs_at = |omega: f64| -> Option<Interval> {
            let (rate, none) = (rate_index(study, omega)?, none?);
            results
                .stage2
                .iter()
                .find(|r| r.rate == rate && r.policy == none)
                .map(|r| r.cs)
        };
        let static_ratio = (|| {
            let (five, zero, none) = (rate_index(study, 5.0)?, rate_index(study, 0.0)?, none?);
            let units: Vec<(f64, f64)> = (0..study.sims as usize)
                .filter_map(|s| {
                    Some((
                        results.paired.value(five, none, s, "cs")?,
                        results.paired.value(zero, none, s, "cs")?,
                    ))
                })
                .collect();
            let (a, b) = units
                .iter()
                .fold((0.0, 0.0), |(x, y), &(a, b)| (x + a, y + b));
            (b > 0.0).then(|| {
                (
                    a / b,
                    bootstrap_ratio(&units, BOOTSTRAP_RESAMPLES, study.seed),
                )
            })
        })();
        let levels = results.stage1.repeat_levels(study);
        let n = study.robots.max(1) as f64;
        let fixed1 = named(study, "fixed:1");
        let across =
            |metric: &str| fixed1.and_then(|p| across_rates(study, &results.stage2, p, metric));
        Claims {
            factors,
            none_cs_at_5: cs_at(5.0),
            none_cs_at_0: cs_at(0.0),
            static_ratio,
            initial_per_robot: results.initial_per_robot,
            distinct_per_robot: results.distinct_per_robot,
            repeat_limit: repeat_threshold(&levels, |l: &RepeatLevel| l.mean),
            repeat_limit_per_robot: repeat_threshold(&levels, |l: &RepeatLevel| l.peak / n),
            upper_limit: upper_limit(results),
            overdrawn: across("overdrawn"),
            safety_waits: across("safety_waits"),
        }
    }

    /// The factor of the policy's name and band, if the study has it.
    fn factor(&self, name: &str, band: Band) -> Option<PairedReduction> {
        let i = Self::FACTORS
            .iter()
            .position(|&(n, b)| n == name && b == band)?;
        self.factors[i]
    }
}

/// Fig. 5a's upper limit: at how many (ω, t) points of the low rates (ω > 0) the mean repeated
/// collisions at ω = 0 are at least those at ω.
fn upper_limit(results: &Results) -> Option<(usize, usize)> {
    let study = results.study;
    let zero = rate_index(study, 0.0)?;
    let curve = |rate: usize| -> Vec<f64> {
        results
            .stage1
            .steps
            .iter()
            .filter(|s| s.rate == rate)
            .filter_map(|s| s.repeated.mean)
            .collect()
    };
    let base = curve(zero);
    let (mut above, mut total) = (0, 0);
    for (rate, &omega) in study.rates.iter().enumerate() {
        if omega == 0.0 || omega >= HIGH_RATE {
            continue;
        }
        for (a, b) in base.iter().zip(curve(rate)) {
            total += 1;
            if *a >= b {
                above += 1;
            }
        }
    }
    (total > 0).then_some((above, total))
}

fn f(v: Option<f64>, decimals: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.decimals$}"),
        _ => "–".into(),
    }
}

/// A factor with its interval: `1.89 [1.78, 2.01]`.
fn factor_text(r: Option<PairedReduction>) -> String {
    match r {
        Some(PairedReduction {
            ratio: Some(x),
            bounds: Some(b),
            ..
        }) => format!("{x:.2} [{:.2}, {:.2}]", b.low, b.high),
        Some(PairedReduction { ratio: Some(x), .. }) => format!("{x:.2}"),
        _ => "–".into(),
    }
}

/// A mean with its interval: `83.6 [80.1, 87.0]`.
fn interval_text(i: Option<Interval>, decimals: usize) -> String {
    match i {
        Some(i) => match (i.mean, i.low(), i.high()) {
            (Some(m), Some(lo), Some(hi)) => {
                format!("{m:.decimals$} [{lo:.decimals$}, {hi:.decimals$}]")
            }
            (Some(m), _, _) => format!("{m:.decimals$}"),
            _ => "–".into(),
        },
        None => "–".into(),
    }
}

/// Whether the paper's value lies inside our interval (`Some(true)`), outside (`Some(false)`).
fn holds(r: Option<PairedReduction>, paper: f64) -> Option<bool> {
    let b = r?.bounds?;
    Some(b.low <= paper && paper <= b.high)
}

/// Write `report.md` (with the ablation table when `ablation` is given).
pub fn write(
    out: &Path,
    results: &Results,
    runs: usize,
    ablation: Option<&[AblationRow]>,
) -> CliResult {
    let mut r = String::new();
    // Writing into a String cannot fail.
    let _ = report(&mut r, results, runs, ablation);
    write_atomic(&out.join("report.md"), |w| {
        w.write_all(r.as_bytes())?;
        Ok(())
    })
}

fn mean_of(rows: &[Stage2Row], rate: usize, policy: usize, metric: &str) -> Option<f64> {
    rows.iter()
        .find(|r| r.rate == rate && r.policy == policy)?
        .metric(metric)?
        .mean
}

fn rate_index(study: &Study, omega: f64) -> Option<usize> {
    study.rates.iter().position(|&w| w == omega)
}

fn named(study: &Study, name: &str) -> Option<usize> {
    let p: StudyPolicy = name.parse().ok()?;
    study.policies.iter().position(|&q| q == p)
}

/// The mean over the study's rates of a per-rate mean (rates without a value left out).
fn across_rates(study: &Study, rows: &[Stage2Row], policy: usize, metric: &str) -> Option<f64> {
    let v: Vec<f64> = (0..study.rates.len())
        .filter_map(|rate| mean_of(rows, rate, policy, metric))
        .collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn report(
    r: &mut String,
    results: &Results,
    runs: usize,
    ablation: Option<&[AblationRow]>,
) -> std::fmt::Result {
    let study = results.study;
    match &study.map {
        None => writeln!(r, "# The paper's study, reproduced")?,
        Some(map) => writeln!(r, "# The paper's study, on the map `{}`", map.file)?,
    }
    writeln!(r)?;
    writeln!(
        r,
        "Generated by `rhoplan paper` from `runs.jsonl` ({runs} runs). Every number below is \
         computed from those runs; the paper's numbers are quoted from its text. Intervals in \
         brackets are 95 % intervals. Definitions and file formats: `docs/paper-study.md`; \
         the model's choices: `docs/model.md`."
    )?;
    writeln!(r)?;
    setup_section(r, study)?;
    let claims = Claims::of(results);
    summary_section(r, results, &claims, ablation)?;
    stage1_section(r, results, &claims)?;
    rule_section(r, results, &claims)?;
    stage2_section(r, results)?;
    tables_section(r, results)?;
    price_section(r, results)?;
    ablation_section(r, results, &claims, ablation)?;
    figures_section(r, study)?;
    writeln!(r, "## Files")?;
    writeln!(r)?;
    writeln!(
        r,
        "`runs.jsonl` (every run), `stage1.csv`, `stage1-ranks.csv`, `table2.csv`, `table2.md`, \
         `stage2.csv`, `stage2-paired.csv`, `reductions.csv`, `empirical.csv`, `fig4`, `fig5`, \
         `fig6`, `fig6-cf`, `fig6-paired` (`.svg` and `.png`), `study.json` (the settings), \
         `timings.jsonl` (not deterministic){}.",
        if ablation.is_some() {
            ", `ablation.csv` and `ablation/NAME/` (one complete result folder per variant)"
        } else {
            ""
        }
    )?;
    Ok(())
}

fn setup_section(r: &mut String, study: &Study) -> std::fmt::Result {
    let rates: Vec<String> = study.rates.iter().map(|w| w.to_string()).collect();
    writeln!(r, "## Setup")?;
    writeln!(r)?;
    writeln!(r, "| setting | value | paper (Table I) |")?;
    writeln!(r, "|---|---|---|")?;
    match &study.map {
        None => {
            writeln!(
                r,
                "| map | {}×{} cells, 4-connected | 50×50 |",
                study.width, study.height
            )?;
            writeln!(r, "| robots n | {} | 20 |", study.robots)?;
            writeln!(r, "| obstacles α | {} % | 25 % |", study.obstacle_share)?;
        }
        Some(map) => map_rows(r, study, map)?,
    }
    writeln!(
        r,
        "| rates ω (% of obstacles per step) | {} | 0; 0.04; 0.4; 1; 2; 3; 4; 5; 10; 20; 30; 40; 50; 60 |",
        rates.join("; ")
    )?;
    writeln!(r, "| steps per run | {} | 150 |", study.steps)?;
    writeln!(r, "| simulations per setting | {} | 50 |", study.sims)?;
    writeln!(r, "| master seed | {} | – |", study.seed)?;
    writeln!(
        r,
        "| range rule | `{}` | \"no more than ρ resolved collisions\" per robot |",
        study.range_rule
    )?;
    writeln!(r, "| θ of the derived table | {} | – |", study.theta)?;
    let limited = !study.visibility.is_global();
    if limited {
        writeln!(r, "| visibility radius | {} cells | 80 |", study.visibility)?;
        writeln!(r, "| communication radius | {} | 80 |", study.communication)?;
    }
    if !study.model.is_default() {
        let m = study.model;
        writeln!(
            r,
            "| model choices | change mode `{:?}`, yield rule `{:?}`, area radius {}, partner slots {} on a replan | – |",
            m.change_mode,
            m.yield_rule,
            m.area_radius,
            if m.free_partner_slots { "freed" } else { "kept" }
        )?;
    }
    writeln!(r)?;
    if limited {
        writeln!(
            r,
            "Knowledge is limited: each robot plans on its own belief of the map (the cells \
             within its visibility radius, shared in its communication group) and acts only on \
             collisions with robots it knows (docs/visibility.md). `surprises` counts the moves \
             the real map refused; stage2.csv has their columns at the end."
        )?;
        writeln!(r)?;
    }
    writeln!(
        r,
        "{}Common random numbers: simulation s has the same map, robots, targets and obstacle \
         change stream at every ω and under every policy (its seed comes from the master seed \
         and s only), so every comparison across ω or between policies is paired. Intervals of \
         means are 95 % t-intervals over the simulations; intervals of ratios (reduction \
         factors, realised shares) are percentile bootstrap intervals ({BOOTSTRAP_RESAMPLES} \
         resamples of the simulations, the same resamples for every policy). Low rates are ω < \
         {HIGH_RATE} (the paper's ω ≤ 4), high rates ω ≥ {HIGH_RATE}.",
        if limited {
            ""
        } else {
            "Visibility and communication cover the whole map (radius 80 in the paper). "
        }
    )?;
    writeln!(r)?;
    writeln!(r, "Stage-2 policies:")?;
    writeln!(r)?;
    for p in &study.policies {
        let what = match p.kind {
            PolicyKind::Range(RangePolicy::None) => {
                "resolve every collision found (the paper's \"without algorithm\")".to_string()
            }
            PolicyKind::Range(RangePolicy::Fixed(n)) => format!(
                "each robot holds at most {n} resolution{}: a collision is resolved when it \
                 takes a free slot of its robots' ranges",
                if n == 1 { "" } else { "s" }
            ),
            PolicyKind::Range(RangePolicy::Adaptive(OmegaSource::Estimated)) => {
                "ρ = Table II(ω̂), ω̂ estimated online (sliding window of observed changes)".into()
            }
            PolicyKind::Range(RangePolicy::Adaptive(OmegaSource::Oracle)) => {
                "ρ = Table II(ω), the configured ω (as if robots knew it)".into()
            }
            PolicyKind::AdaptiveDerived => {
                "ρ = derived table(ω̂), the table derived from stage 1".into()
            }
            PolicyKind::AdaptiveEmpirical => {
                "ρ = empirical table(ω̂), the table chosen from the fixed ranges of stage 2".into()
            }
            PolicyKind::Range(RangePolicy::Window(WindowSize::Fixed(w))) => format!(
                "beyond the paper: resolve the collisions within the next {w} steps (as RHCR)"
            ),
            PolicyKind::Range(RangePolicy::Window(_)) => {
                "beyond the paper: a time window W(ω̂) from the default window table".into()
            }
        };
        let rule = match p.rule {
            Some(rule) => format!(" (under the range rule `{rule}`)"),
            None => String::new(),
        };
        writeln!(r, "- `{p}` ({}): {what}{rule}", p.label())?;
    }
    writeln!(r)?;
    Ok(())
}

/// The setup rows of a study on a given map: which map, its obstacles, the dynamic share and
/// where the robots come from.
fn map_rows(r: &mut String, study: &Study, map: &StudyMap) -> std::fmt::Result {
    writeln!(
        r,
        "| map | `{}` ({}×{} cells, 4-connected; the same map in every run) | 50×50, generated per run |",
        map.file, study.width, study.height
    )?;
    writeln!(r, "| robots n | {} | 20 |", study.robots)?;
    writeln!(
        r,
        "| obstacles α | {:.2} % ({} obstacles, the map's) | 25 % |",
        study.obstacle_share, map.obstacles
    )?;
    let dynamic = ((map.dynamic_share / 100.0) * map.obstacles as f64).round();
    writeln!(
        r,
        "| dynamic obstacles | {} % of the map's obstacles ({dynamic}), drawn per run; the others \
         stay as walls; ω is a share of the dynamic ones | all |",
        map.dynamic_share
    )?;
    match (&map.scen, map.scen_rows) {
        (Some(scen), Some(rows)) => {
            let how = match rows {
                ScenRows::Blocks => format!(
                    "simulation s takes rows s·{n} + 1 to (s + 1)·{n} (wrapping around its {} \
                     rows), the same at every ω",
                    map.scen_len,
                    n = study.robots
                ),
                ScenRows::First => format!(
                    "every simulation takes its first {} rows (of {})",
                    study.robots, map.scen_len
                ),
            };
            writeln!(
                r,
                "| starts and targets | `{scen}`: {how}; robot k gets its row's goal | random |"
            )?;
        }
        _ => writeln!(
            r,
            "| starts and targets | drawn per run from its seed in the largest connected free \
             area; targets assigned at random | random |"
        )?,
    }
    Ok(())
}

/// The order of the paper's policies by our factors (largest first), as names.
fn our_order(claims: &Claims, study: &Study) -> Option<Vec<&'static str>> {
    let mut scored: Vec<(&'static str, f64)> = Vec::new();
    for name in PAPER_ORDER {
        named(study, name)?;
        let v = if name == "none" {
            1.0
        } else {
            claims.factor(name, Band::All)?.ratio?
        };
        scored.push((name, v));
    }
    scored.sort_by(|a, b| b.1.total_cmp(&a.1));
    Some(scored.into_iter().map(|s| s.0).collect())
}

fn summary_section(
    r: &mut String,
    results: &Results,
    claims: &Claims,
    ablation: Option<&[AblationRow]>,
) -> std::fmt::Result {
    let study = results.study;
    writeln!(r, "## The paper's numbers beside ours")?;
    writeln!(r)?;
    writeln!(
        r,
        "Reduction factors are Σ_ω cs(none) / Σ_ω cs(policy) over the band, on the same \
         simulations (the ratio of totals). \"agrees\" says whether the paper's value lies in \
         our 95 % interval. {}",
        if ablation.is_some() {
            "The ablation at the end measures the cause of each gap."
        } else {
            "`rhoplan paper --ablation` measures the cause of each gap (see the ablation \
             section at the end)."
        }
    )?;
    writeln!(r)?;
    writeln!(r, "| the paper's claim | paper | ours | agrees |")?;
    writeln!(r, "|---|---:|---:|---|")?;
    for (i, &(name, band)) in Claims::FACTORS.iter().enumerate() {
        let what = match band {
            Band::All => format!("`{name}` cuts cs, all ω"),
            Band::Low => format!("`{name}` cuts cs, ω < {HIGH_RATE}"),
            Band::High => format!("`{name}` cuts cs, ω ≥ {HIGH_RATE}"),
        };
        let ours = claims.factors[i];
        let agrees = match holds(ours, PAPER_FACTORS[i]) {
            Some(true) => "yes",
            Some(false) => match ours.and_then(|o| o.ratio) {
                Some(x) if x < PAPER_FACTORS[i] => "no, ours smaller",
                Some(_) => "no, ours larger",
                None => "–",
            },
            None => "–",
        };
        writeln!(
            r,
            "| {what} | {:.2}× | {}× | {agrees} |",
            PAPER_FACTORS[i],
            factor_text(ours)
        )?;
    }
    let order = our_order(claims, study);
    writeln!(
        r,
        "| order of the savings | {} | {} | {} |",
        PAPER_ORDER.join(" > "),
        order.as_ref().map_or("–".into(), |o| o.join(" > ")),
        match &order {
            Some(o) if o.iter().copied().eq(PAPER_ORDER) => "yes",
            Some(_) => "no",
            None => "–",
        }
    )?;
    let cs5 = claims.none_cs_at_5.and_then(|i| i.mean);
    writeln!(
        r,
        "| `none` at ω = 5 exceeds 100 calls per run | > 100 | {} | {} |",
        interval_text(claims.none_cs_at_5, 1),
        match cs5 {
            Some(v) if v > 100.0 => "yes",
            Some(_) => "no, fewer",
            None => "–",
        }
    )?;
    writeln!(
        r,
        "| … twenty times the static map's (ω = 0: ours {} calls) | 20× | {} | {} |",
        interval_text(claims.none_cs_at_0, 1),
        match claims.static_ratio {
            Some((x, Some(b))) => format!("{x:.1}× [{:.1}, {:.1}]", b.low, b.high),
            Some((x, None)) => format!("{x:.1}×"),
            None => "–".into(),
        },
        match claims.static_ratio {
            Some((_, Some(b))) if b.low <= 20.0 && 20.0 <= b.high => "yes",
            Some((x, _)) if x < 20.0 => "no, smaller",
            Some(_) => "no, larger",
            None => "–",
        }
    )?;
    writeln!(
        r,
        "| fewer than 1 repeated collision per step from ω ≈ | 5 % | {} | {} |",
        claims
            .repeat_limit
            .map_or("never".into(), |w| format!("{w} %")),
        match claims.repeat_limit {
            Some(w) if (w - 5.0).abs() < 1e-9 => "yes",
            Some(w) if w > 5.0 => "no, later",
            Some(_) => "no, sooner",
            None => "no",
        }
    )?;
    writeln!(
        r,
        "| collisions per robot (initial plans, 2 × pairs / n) | slightly > 2 | {} | {} |",
        interval_text(Some(claims.initial_per_robot), 2),
        match claims.initial_per_robot.mean {
            Some(v) if (2.0..=2.6).contains(&v) => "yes",
            Some(v) if v < 2.0 => "no, fewer",
            Some(_) => "no, more",
            None => "–",
        }
    )?;
    if let Some((above, total)) = claims.upper_limit {
        writeln!(
            r,
            "| Fig. 5a: ω = 0 is the upper limit of the repeated collisions | always | at {above} of {total} (ω, t) points ({:.0} %) | {} |",
            100.0 * above as f64 / total.max(1) as f64,
            if above == total {
                "yes"
            } else if 20 * above >= 19 * total {
                "almost always"
            } else {
                "no"
            }
        )?;
    }
    writeln!(
        r,
        "| executed collisions (not in the paper) | – | {} in {} stage-2 runs | {} |",
        results.executed,
        results.stage2_runs,
        if results.executed == 0 {
            "0, as it must be"
        } else {
            "a bug: there must be none"
        }
    )?;
    writeln!(r)?;
    Ok(())
}

fn stage1_section(r: &mut String, results: &Results, claims: &Claims) -> std::fmt::Result {
    let (study, stage1) = (results.study, &results.stage1);
    writeln!(r, "## Stage 1: collision research (Fig. 4, Fig. 5)")?;
    writeln!(r)?;
    writeln!(
        r,
        "Resolution off: robots follow their breadth-first paths through each other, replanning \
         only when an obstacle blocks them; collisions are counted, never resolved."
    )?;
    writeln!(r)?;
    let levels = stage1.repeat_levels(study);
    writeln!(
        r,
        "| ω (%) | collisions per robot at t = 1 | mean over steps | peak | repeated per step, mean | repeated, peak step |"
    )?;
    writeln!(r, "|---:|---:|---:|---:|---:|---:|")?;
    for (rate, &omega) in study.rates.iter().enumerate() {
        let rows: Vec<_> = stage1.steps.iter().filter(|s| s.rate == rate).collect();
        let per: Vec<f64> = rows
            .iter()
            .filter_map(|s| s.collisions_per_robot.mean)
            .collect();
        let first = rows.first().map(|s| s.collisions_per_robot);
        let mean = (!per.is_empty()).then(|| per.iter().sum::<f64>() / per.len() as f64);
        let peak = per.iter().copied().reduce(f64::max);
        let level = levels.iter().find(|l| l.omega == omega);
        writeln!(
            r,
            "| {omega} | {} | {} | {} | {} | {} |",
            interval_text(first, 2),
            f(mean, 2),
            f(peak, 2),
            f(level.map(|l| l.mean), 2),
            f(level.map(|l| l.peak), 2)
        )?;
    }
    writeln!(r)?;
    writeln!(
        r,
        "**Collisions per robot, three counting conventions** (the paper: \"the average number \
         of collisions per robot is slightly higher than 2\", without saying how it counts): on \
         the initial plans, 2 × pairs / n (each collision counts for both its robots, as in our \
         Fig. 4): {}; the same as pairs / n: {}; the distinct collisions a robot is ever \
         predicted to have over a run (each counted once, at its first sighting): {}. Means over \
         ω, 95 % intervals over the simulations.",
        interval_text(Some(claims.initial_per_robot), 2),
        f(claims.initial_per_robot.mean.map(|v| v / 2.0), 2),
        interval_text(Some(claims.distinct_per_robot), 2),
    )?;
    writeln!(r)?;
    let by_peak = repeat_threshold(&levels, |l: &RepeatLevel| l.peak);
    let say = |t: Option<f64>| match t {
        Some(w) => format!("from ω = {w} % on"),
        None => "at no rate of the study".into(),
    };
    writeln!(
        r,
        "**Less than one repeated collision per step** (the paper: \"the frequency of 5 % can be \
         considered as a limit value\"): ours {} reading the mean over the steps of a run, {} \
         reading the worst step (the peak of the mean curve), and {} per robot at the worst step \
         (peak ÷ n, in case the paper's Fig. 5 counts per robot like its Fig. 4). A repeated \
         collision is one found at two consecutive steps (same pair, cell and time); the mean \
         over the steps includes the steps after the robots have arrived, where nothing is left \
         to repeat.",
        say(claims.repeat_limit),
        say(by_peak),
        say(claims.repeat_limit_per_robot)
    )?;
    writeln!(r)?;
    if let Some((above, total)) = claims.upper_limit {
        writeln!(
            r,
            "**ω = 0 as the upper limit** (Fig. 5a): with common random numbers every ω starts \
             from the same instances, so the static curve is an upper limit where change only \
             removes repeats. Ours lies on or above the other low rates' curves at {above} of \
             {total} (ω, t) points. Where it does not, change adds repeats: a replan moves a path \
             onto new collisions, which then repeat from step to step until they happen (stage 1 \
             resolves nothing), so the repeats of a low ω can exceed the static map's."
        )?;
        writeln!(r)?;
    }
    Ok(())
}

fn rule_section(r: &mut String, results: &Results, claims: &Claims) -> std::fmt::Result {
    let study = results.study;
    writeln!(r, "## The range rule: at most ρ resolutions per robot")?;
    writeln!(r)?;
    writeln!(
        r,
        "The paper: \"Robot at the time of motion has no more than ρ resolved collisions\" \
         (CS_k ≤ ρ). A resolution involves two robots, so it takes a slot of each: under the \
         rule `both` (this study's {}) a collision is resolved when it takes a free slot of both \
         robots' ranges, and no robot ever holds more than ρ. The looser reading `either` \
         resolves a collision that lies in either robot's range and overdraws the partner.",
        if study.range_rule == RangeRule::Both {
            "rule, the default"
        } else {
            "rule is `either`; the default is `both`"
        }
    )?;
    writeln!(r)?;
    writeln!(
        r,
        "Slots overdrawn per run under `fixed:1`: {} (0 under `both` by construction; \
         `stage2.csv`, column `overdrawn`). Safety waits per run under `fixed:1`: {}. With \
         `--ablation`, the variant `rule-either` measures what the looser reading costs the \
         saving.",
        f(claims.overdrawn, 2),
        f(claims.safety_waits, 2)
    )?;
    writeln!(r)?;
    Ok(())
}

fn stage2_section(r: &mut String, results: &Results) -> std::fmt::Result {
    let (study, rows) = (results.study, &results.stage2[..]);
    writeln!(r, "## Stage 2: the adaptive algorithm (Fig. 6)")?;
    writeln!(r)?;
    for (metric, what) in [
        ("cs", "cs, calls of the collision avoidance function"),
        ("cf", "cf, calls of the collision search function"),
    ] {
        writeln!(r, "Mean {what}, per run (all {} robots):", study.robots)?;
        writeln!(r)?;
        write!(r, "| ω (%) |")?;
        for p in &study.policies {
            write!(r, " `{p}` |")?;
        }
        writeln!(r)?;
        write!(r, "|---:|")?;
        for _ in &study.policies {
            write!(r, "---:|")?;
        }
        writeln!(r)?;
        for (rate, omega) in study.rates.iter().enumerate() {
            write!(r, "| {omega} |")?;
            for p in 0..study.policies.len() {
                write!(r, " {} |", f(mean_of(rows, rate, p, metric), 1))?;
            }
            writeln!(r)?;
        }
        writeln!(r)?;
    }
    let Some(none) = study.baseline() else {
        writeln!(
            r,
            "The study has no `none` policy, so there are no reduction factors and no \
             comparison with the static map."
        )?;
        writeln!(r)?;
        return Ok(());
    };
    writeln!(r, "### Reduction factors against `none` (cs)")?;
    writeln!(r)?;
    writeln!(
        r,
        "Two readings, as the paper does not say which it uses: **ratio of totals** = Σ_ω \
         mean cs(none) / Σ_ω mean cs(policy), the reduction of the whole computation over the \
         band (our headline), with its paired bootstrap interval; **mean of ratios** = the mean \
         over ω of mean cs(none) / mean cs(policy) (rates where the policy makes no call are \
         left out)."
    )?;
    writeln!(r)?;
    writeln!(
        r,
        "| policy | all ω: totals [95 %] | mean of ratios | ω < {HIGH_RATE}: totals [95 %] | ω ≥ {HIGH_RATE}: totals [95 %] |"
    )?;
    writeln!(r, "|---|---:|---:|---:|---:|")?;
    for (p, policy) in study.policies.iter().enumerate() {
        if p == none {
            continue;
        }
        let mor = policy_reduction(study, rows, p, "cs", Band::All).and_then(|x| x.mean_of_ratios);
        writeln!(
            r,
            "| `{policy}` | {} | {} | {} | {} |",
            factor_text(results.paired.reduction(study, p, "cs", Band::All)),
            f(mor, 2),
            factor_text(results.paired.reduction(study, p, "cs", Band::Low)),
            factor_text(results.paired.reduction(study, p, "cs", Band::High)),
        )?;
    }
    writeln!(r)?;
    Ok(())
}

fn tables_section(r: &mut String, results: &Results) -> std::fmt::Result {
    let (study, stage1) = (results.study, &results.stage1);
    writeln!(r, "## Table II three ways: the paper's, derived, empirical")?;
    writeln!(r)?;
    writeln!(
        r,
        "- **derived** from stage 1: ρ(ω) = the largest r ≤ {MAX_DERIVED_RANGE} such that the \
         lower 95 % bound of every realised share p_1 … p_r is ≥ θ = {} (p_j: of the \
         collisions predicted at rank j on a robot's path, each counted once at its first \
         sighting, the share that happened when its time came; ρ = r resolves ranks 1 … r, so \
         all of them must be likely to come true), at least 1, made non-increasing in ω;",
        study.theta
    )?;
    writeln!(
        r,
        "- **empirical** from stage 2: per ω the smallest fixed ρ whose mean paired increase \
         against `none` is at most {} safety waits per run and {} % sum of costs (`†`: none is \
         within, the largest ρ run is taken). It is chosen on the study's own simulations (in \
         sample).",
        study.tolerance.safety_waits, study.tolerance.sum_of_costs
    )?;
    writeln!(r)?;
    writeln!(
        r,
        "| ω (%) | paper | derived | empirical | first rule (largest r with p_r ≥ θ) | p1 | p2 | p3 | p4 | p5 |"
    )?;
    writeln!(r, "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")?;
    for d in &stage1.derived {
        let e = results
            .empirical
            .as_ref()
            .and_then(|e| e.rows.iter().find(|x| x.omega == d.omega))
            .map_or("–".into(), |e| {
                format!("{}{}", e.rho, if e.within { "" } else { " †" })
            });
        write!(
            r,
            "| {} | {} | {} | {e} | {} |",
            d.omega,
            d.paper,
            d.rho,
            derive_range_first_rule(&d.shares, study.theta)
        )?;
        for k in 1..=5 {
            match (d.shares.share(k), d.shares.low(k), d.shares.high(k)) {
                (Some(p), Some(lo), Some(hi)) => write!(r, " {p:.2} [{lo:.2}, {hi:.2}] |")?,
                (p, _, _) => write!(r, " {} |", f(p, 2))?,
            }
        }
        writeln!(r)?;
    }
    writeln!(r)?;
    writeln!(
        r,
        "As upper bounds: paper `{}`; derived `{}`{}.",
        toml_table(&RangeTable::paper()),
        toml_table(&stage1.table),
        results
            .empirical
            .as_ref()
            .map_or(String::new(), |e| format!(
                "; empirical `{}`",
                toml_table(&e.table)
            ))
    )?;
    writeln!(r)?;
    let agree = stage1.derived.iter().filter(|d| d.rho == d.paper).count();
    let higher = stage1.derived.iter().filter(|d| d.rho > d.paper).count();
    let lower = stage1.derived.iter().filter(|d| d.rho < d.paper).count();
    writeln!(
        r,
        "The derived ρ equals the paper's at {agree} of {} rates, is larger at {higher} and \
         smaller at {lower}.",
        stage1.derived.len()
    )?;
    writeln!(r)?;
    let Some(none) = study.baseline() else {
        return Ok(());
    };
    writeln!(r, "`adaptive` with each table (cs factor against `none`, all ω; safety waits and sum of costs per run, mean over ω; paired increase against `none` in brackets):")?;
    writeln!(r)?;
    writeln!(
        r,
        "| table | policy | cs factor [95 %] | safety waits | sum of costs |"
    )?;
    writeln!(r, "|---|---|---:|---:|---:|")?;
    for (label, name) in [
        ("paper's Table II", "adaptive"),
        ("derived", "adaptive-derived"),
        ("empirical", "adaptive-empirical"),
    ] {
        let Some(p) = named(study, name) else {
            continue;
        };
        let mean_diff = |metric: &str| -> Option<f64> {
            let v: Vec<f64> = (0..study.rates.len())
                .filter_map(|rate| results.paired.difference(rate, p, none, metric).mean)
                .collect();
            (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
        };
        writeln!(
            r,
            "| {label} | `{name}` | {} | {} ({:+.2}) | {} ({:+.1}) |",
            factor_text(results.paired.reduction(study, p, "cs", Band::All)),
            f(across_rates(study, &results.stage2, p, "safety_waits"), 2),
            mean_diff("safety_waits").unwrap_or(f64::NAN),
            f(across_rates(study, &results.stage2, p, "sum_of_costs"), 1),
            mean_diff("sum_of_costs").unwrap_or(f64::NAN),
        )?;
    }
    writeln!(r)?;
    Ok(())
}

fn price_section(r: &mut String, results: &Results) -> std::fmt::Result {
    let (study, rows) = (results.study, &results.stage2[..]);
    writeln!(
        r,
        "## What the paper did not measure: the price of laziness"
    )?;
    writeln!(r)?;
    if results.executed == 0 {
        writeln!(
            r,
            "**Executed collisions: 0 in all {} stage-2 runs**: the motion-control safety check \
             catches whatever a lazy range leaves unresolved, at the price of waits.",
            results.stage2_runs
        )?;
    } else {
        writeln!(
            r,
            "**Executed collisions: {} in the {} stage-2 runs — a bug: there must be none.** See \
             `stage2.csv`, column `executed_collisions_mean`.",
            results.executed, results.stage2_runs
        )?;
    }
    writeln!(r)?;
    writeln!(
        r,
        "Means over the study's rates of the per-rate means (per run); in brackets the mean \
         paired change against `none` (the same simulations). Makespan over the runs where \
         every robot arrived."
    )?;
    writeln!(r)?;
    writeln!(
        r,
        "| policy | cs | cf | safety waits | unresolved in range | arrival rate | makespan | sum of path lengths | sum of costs |"
    )?;
    writeln!(r, "|---|---:|---:|---:|---:|---:|---:|---:|---:|")?;
    let none = study.baseline();
    for (p, policy) in study.policies.iter().enumerate() {
        write!(r, "| `{policy}` |")?;
        for (metric, decimals) in [
            ("cs", 1),
            ("cf", 1),
            ("safety_waits", 2),
            ("collisions_unresolved", 2),
            ("arrival_rate", 3),
            ("makespan", 1),
            ("sum_of_path_lengths", 1),
            ("sum_of_costs", 1),
        ] {
            let v = across_rates(study, rows, p, metric);
            let change = match none {
                Some(b) if b != p => {
                    let d: Vec<f64> = (0..study.rates.len())
                        .filter_map(|rate| results.paired.difference(rate, p, b, metric).mean)
                        .collect();
                    if d.is_empty() {
                        String::new()
                    } else {
                        format!(
                            " ({:+.*})",
                            decimals,
                            d.iter().sum::<f64>() / d.len() as f64
                        )
                    }
                }
                _ => String::new(),
            };
            write!(r, " {}{change} |", f(v, decimals))?;
        }
        writeln!(r)?;
    }
    writeln!(r)?;
    writeln!(
        r,
        "A lazy range leaves collisions for later; most vanish or are resolved on the way, and \
         the ones still unresolved when their time comes are caught by the safety check as \
         waits, so the price shows in waits, if anywhere, rather than in the paths. \
         `stage2-paired.csv` gives every paired difference per ω with its interval."
    )?;
    writeln!(r)?;
    Ok(())
}

/// A headline number the ablation explains, as one row's claims give it.
struct Gauge {
    /// What it is.
    name: String,
    /// The paper's value.
    paper: f64,
    /// Ours.
    value: Option<f64>,
    /// Whether ours agrees with the paper's (its interval holds the paper's factor; counts
    /// within 10 %).
    agrees: bool,
}

/// The headline numbers the ablation explains, from one row's claims.
fn gauges(c: &Claims) -> Vec<Gauge> {
    let mut out: Vec<Gauge> = Claims::FACTORS
        .iter()
        .zip(PAPER_FACTORS)
        .zip(&c.factors)
        .map(|((&(name, band), paper), factor)| {
            let label = match band {
                Band::All => format!("`{name}`, all ω"),
                Band::Low => format!("`{name}`, ω < {HIGH_RATE}"),
                Band::High => format!("`{name}`, ω ≥ {HIGH_RATE}"),
            };
            Gauge {
                name: label,
                paper,
                value: factor.and_then(|f| f.ratio),
                agrees: holds(*factor, paper).unwrap_or(false),
            }
        })
        .collect();
    for (label, paper, value) in [
        (
            "`none` cs at ω = 5",
            100.0,
            c.none_cs_at_5.and_then(|i| i.mean),
        ),
        (
            "cs(ω = 5) / cs(ω = 0) of `none`",
            20.0,
            c.static_ratio.map(|s| s.0),
        ),
        (
            "collisions per robot (initial plans)",
            2.0,
            c.initial_per_robot.mean,
        ),
    ] {
        out.push(Gauge {
            name: label.to_string(),
            paper,
            value,
            agrees: value.is_some_and(|v| (v / paper - 1.0).abs() <= 0.1),
        });
    }
    out
}

fn ablation_section(
    r: &mut String,
    results: &Results,
    claims: &Claims,
    ablation: Option<&[AblationRow]>,
) -> std::fmt::Result {
    writeln!(r, "## Where ours differ, and why: the ablation")?;
    writeln!(r)?;
    let Some(rows) = ablation else {
        writeln!(
            r,
            "Not run. `rhoplan paper --ablation` reruns the study once per modelling choice \
             that may explain a gap (range rule, partner slots on a replan, robots, change mode, \
             yield rule, area radius), each changing one choice on the same seeds, and fills \
             this section with the measured effect of each on every number above."
        )?;
        writeln!(r)?;
        return Ok(());
    };
    writeln!(
        r,
        "Each variant reruns the study ({} simulations per ω, the same seeds) with one choice \
         changed and the paper's policies; its folder `ablation/NAME/` holds its whole result. \
         Factors are ratios of totals with their paired bootstrap intervals.",
        results.study.sims
    )?;
    writeln!(r)?;
    writeln!(
        r,
        "| variant | `fixed:1` | `fixed:1` ω < 5 | `fixed:1` ω ≥ 5 | `fixed:2` | `fixed:3` | `adaptive` | `none` cs at ω = 5 | ÷ ω = 0 | collisions per robot |"
    )?;
    writeln!(r, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")?;
    writeln!(
        r,
        "| paper | 1.97 | 2.25 | 1.68 | 1.30 | 1.21 | 1.44 | > 100 | 20 | slightly > 2 |"
    )?;
    for row in rows {
        let c = &row.claims;
        write!(
            r,
            "| {} |",
            row.variant.map_or("**this study**", |v| v.name)
        )?;
        for &(name, band) in &Claims::FACTORS {
            write!(r, " {} |", factor_text(c.factor(name, band)))?;
        }
        writeln!(
            r,
            " {} | {} | {} |",
            f(c.none_cs_at_5.and_then(|i| i.mean), 1),
            f(c.static_ratio.map(|s| s.0), 1),
            f(c.initial_per_robot.mean, 2)
        )?;
    }
    writeln!(r)?;
    for row in rows.iter().filter_map(|row| row.variant) {
        writeln!(r, "- `{}`: {}.", row.name, row.what)?;
    }
    writeln!(r)?;
    writeln!(
        r,
        "**Which choice accounts for each gap.** For each number where the paper's value lies \
         outside our interval (or, for counts, differs by more than 10 %): the variant nearest \
         the paper's value among those on its far side (the paper's value then lies between \
         ours and the variant's: that choice, taken part way, accounts for the gap); and the \
         variant short of it that closes the largest share of the gap ((variant − ours) / \
         (paper − ours)), where nothing brackets it or it closes half or more:"
    )?;
    writeln!(r)?;
    let variants: Vec<(&Variant, Vec<Gauge>)> = rows
        .iter()
        .filter_map(|row| Some((row.variant?, gauges(&row.claims))))
        .collect();
    for (i, gauge) in gauges(claims).into_iter().enumerate() {
        let Gauge {
            name,
            paper,
            value: Some(ours),
            agrees: inside,
        } = gauge
        else {
            continue;
        };
        let gap = paper - ours;
        if inside {
            writeln!(
                r,
                "- {name}: ours {} agrees with the paper's {paper} — no gap to explain.",
                f(Some(ours), 2),
            )?;
            continue;
        }
        let values: Vec<(&Variant, f64)> = variants
            .iter()
            .filter_map(|(v, g)| Some((*v, g[i].value?)))
            .collect();
        // A variant on the far side of the paper's value brackets it: that choice, taken part
        // way, accounts for the gap (the nearest such one). And the variant on our side that
        // closes the largest share of the gap (shown when nothing brackets it, or when it
        // closes at least half).
        let bracketing = values
            .iter()
            .filter(|(_, x)| (x - paper).signum() != (ours - paper).signum())
            .min_by(|a, b| (a.1 - paper).abs().total_cmp(&(b.1 - paper).abs()));
        let closing = values
            .iter()
            .map(|&(v, x)| (v, x, (x - ours) / gap))
            .filter(|c| c.2 > 0.0 && c.2 <= 1.0)
            .max_by(|a, b| a.2.total_cmp(&b.2));
        let ours_text = f(Some(ours), 2);
        let mut parts = Vec::new();
        if let Some((v, x)) = bracketing {
            parts.push(format!(
                "the paper's value lies between ours and `{}`'s ({}): that choice accounts for \
                 the gap, taken part way",
                v.name,
                f(Some(*x), 2)
            ));
        }
        match closing {
            Some((v, x, closed)) if bracketing.is_none() || closed >= 0.5 => {
                parts.push(format!(
                    "`{}` moves it furthest toward the paper's ({}), closing {:.0} % of the \
                     gap{}",
                    v.name,
                    f(Some(x), 2),
                    100.0 * closed,
                    if closed < 0.5 && bracketing.is_none() {
                        "; most of it stays unexplained by the choices tried"
                    } else {
                        ""
                    }
                ));
            }
            _ => {}
        }
        if parts.is_empty() {
            parts.push(
                "no variant moves it toward the paper's; the gap comes from something the \
                 ablation does not vary (the paper's map generator, collision search and \
                 avoidance of [11], or how it counts), not from these choices"
                    .to_string(),
            );
        }
        writeln!(
            r,
            "- {name}: ours {ours_text}, paper {paper}: {}.",
            parts.join("; ")
        )?;
    }
    writeln!(r)?;
    Ok(())
}

fn figures_section(r: &mut String, study: &Study) -> std::fmt::Result {
    writeln!(r, "## Figures")?;
    writeln!(r)?;
    let runs = study.sims;
    for (file, caption) in [
        (
            "fig4",
            format!(
                "**Fig. 4** — mean collisions per robot (2 × pairs / n) at each step of stage 1 \
                 (no avoidance; {runs} runs per ω); (a) ω < {HIGH_RATE} %, (b) ω ≥ {HIGH_RATE} \
                 %; the lowest and the highest ω bold."
            ),
        ),
        (
            "fig5",
            format!(
                "**Fig. 5** — repeated collisions per step (pairs found again from the step \
                 before; stage 1, {runs} runs per ω); panels as Fig. 4."
            ),
        ),
        (
            "fig6",
            format!(
                "**Fig. 6** — cs, calls of the collision avoidance function per run, against ω; \
                 mean of {runs} runs with its 95 % interval, one line per policy (colour, dash \
                 and marker together tell them apart)."
            ),
        ),
        (
            "fig6-paired",
            "**Fig. 6, paired** — cs(policy) − cs(none) per run against ω on the same \
             simulations: the mean paired difference with its 95 % interval; below 0 the policy \
             saves calls. Unlike the bars of Fig. 6, these intervals do not carry the spread \
             between instances."
                .to_string(),
        ),
        (
            "fig6-cf",
            format!("**Fig. 6 (cf)** — the same as Fig. 6 for cf, calls of the collision search function ({runs} runs per point)."),
        ),
    ] {
        writeln!(r, "![{file}]({file}.svg)")?;
        writeln!(r)?;
        writeln!(r, "{caption}")?;
        writeln!(r)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texts_of_numbers() {
        assert_eq!(f(Some(1.234), 2), "1.23");
        assert_eq!(f(None, 2), "–");
        let r = PairedReduction {
            ratio: Some(1.5),
            bounds: Some(Bounds {
                low: 1.4,
                high: 1.61,
            }),
            sims: 3,
        };
        assert_eq!(factor_text(Some(r)), "1.50 [1.40, 1.61]");
        assert_eq!(holds(Some(r), 1.44), Some(true));
        assert_eq!(holds(Some(r), 1.97), Some(false));
        assert_eq!(
            interval_text(
                Some(Interval {
                    n: 2,
                    mean: Some(2.0),
                    half_width: Some(0.5)
                }),
                1
            ),
            "2.0 [1.5, 2.5]"
        );
    }
}
