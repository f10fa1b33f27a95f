//! `report.md`: the setup, every headline number of the paper beside ours with its interval,
//! the range rule, the three ρ tables, the price of laziness and, with `--ablation`, the
//! modelling choices that measure the cause of each gap. Every number is computed from the
//! runs; the sentences that compare choose their words from the numbers.

use std::fmt::Write as _;
use std::path::Path;

use rhoplan::experiments::{
    bootstrap_ratio, repeat_threshold, Band, Bounds, Interval, PairedReduction, PolicyKind,
    RepeatLevel, ScenRows, Stage2Row, Study, StudyMap, StudyPolicy, BOOTSTRAP_RESAMPLES, HIGH_RATE,
};
use rhoplan::range::{OmegaSource, RangePolicy, WindowSize};

use super::ablation::{AblationRow, Variant};
use super::Results;
use crate::error::CliResult;
use crate::files::write_atomic;

/// The paper's reduction factors of cs against "without algorithm", in the order of
/// [`Claims::FACTORS`].
mod gaps;
mod motions;
mod premise;
mod setup;
mod stages;

use gaps::ablation_section;
use motions::motions_section;
use premise::premise_section;
use setup::{figures_section, setup_section};
use stages::{price_section, rule_section, stage1_section, stage2_section, tables_section};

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
    premise_section(r, results)?;
    price_section(r, results)?;
    motions_section(r, results)?;
    ablation_section(r, results, &claims, ablation)?;
    figures_section(r, study)?;
    writeln!(r, "## Files")?;
    writeln!(r)?;
    writeln!(
        r,
        "`runs.jsonl` (every run), `stage1.csv`, `stage1-ranks.csv`, `stage1-ttc.csv`, \
         `stage1-crowding.csv`, `stage1-window.csv`, `table2.csv`, `table2.md`, `stage2.csv`, \
         `stage2-paired.csv`, `reductions.csv`, `empirical.csv`, `fig4`, `fig4c`, `fig5`, \
         `fig6`, `fig6-cf`, `fig6-paired` (`.svg` and `.png`), `study.json` (the settings), \
         `timings.jsonl` (not deterministic){}{}.",
        if results.motions.is_some() {
            ", `motions.csv` (every motion layer side by side, per ω)"
        } else {
            ""
        },
        if ablation.is_some() {
            ", `ablation.csv` and `ablation/NAME/` (one complete result folder per variant)"
        } else {
            ""
        }
    )?;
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
