//! The study's tables: `stage1.csv`, `stage1-ranks.csv`, the premise's `stage1-ttc.csv`,
//! `stage1-crowding.csv` and `stage1-window.csv`, `stage2.csv`, `stage2-paired.csv`,
//! `reductions.csv`, `empirical.csv`, `table2.csv`, `table2.md` and, when the study compares
//! motion layers, `motions.csv` (columns in `docs/paper-study.md`).

use std::path::Path;

use rhoplan::experiments::{
    policy_reduction, Band, Interval, Premise, Share, Stage1, Stage2Row, Study, MAX_DERIVED_RANGE,
    MOTION_METRICS, STAGE2_METRICS,
};
use rhoplan::metrics::{ttc_bin_range, RANKS};
use rhoplan::range::RangeTable;

use super::Results;
use crate::error::CliResult;
use crate::files::write_atomic;

/// A derived statistic as written in the tables: six significant digits
/// ([`crate::numbers`]), empty when undefined.
pub fn num(v: Option<f64>) -> String {
    v.map_or_else(String::new, crate::numbers::decimal)
}

/// A rate ω as the user gave it.
fn omega_text(omega: f64) -> String {
    crate::numbers::given(omega)
}

/// The three columns of an interval: mean, low, high.
fn interval(i: &Interval) -> [String; 3] {
    [num(i.mean), num(i.low()), num(i.high())]
}

/// The metrics `reductions.csv` gives factors for.
pub const REDUCED: [&str; 2] = ["cs", "cf"];

/// The metrics `stage2-paired.csv` gives paired differences against `none` for.
pub const PAIRED: [&str; 6] = [
    "cs",
    "cf",
    "safety_waits",
    "sum_of_costs",
    "makespan",
    "arrival_rate",
];

/// Write every table.
pub fn write_all(out: &Path, results: &Results) -> CliResult {
    let (study, stage1, stage2) = (results.study, &results.stage1, &results.stage2[..]);
    write_stage1(out, stage1)?;
    write_ranks(out, stage1)?;
    write_premise(out, &results.premise)?;
    write_stage2(out, study, stage2)?;
    write_paired(out, results)?;
    write_reductions(out, results)?;
    write_empirical(out, results)?;
    write_motions(out, results)?;
    write_table2(out, results)
}

/// `motions.csv` (only when the study compares motion layers): per ω, policy and layer, the
/// mean and interval of each of [`MOTION_METRICS`] and its paired difference to the first
/// layer over the simulations (empty for the first layer), then the runs where every robot
/// arrived (those the makespan is over).
fn write_motions(out: &Path, results: &Results) -> CliResult {
    let Some(runs) = &results.motions else {
        return Ok(());
    };
    let study = results.study;
    let layers = study.layers();
    let mut header = strings(&["omega", "policy", "motion", "runs"]);
    for m in MOTION_METRICS {
        for part in ["mean", "lo", "hi", "diff_mean", "diff_lo", "diff_hi"] {
            header.push(format!("{m}_{part}"));
        }
    }
    header.push("makespan_runs".into());
    let mut rows = Vec::new();
    for (rate, &omega) in study.rates.iter().enumerate() {
        for (policy, name) in study.policies.iter().enumerate() {
            for (layer, motion) in layers.iter().enumerate() {
                let done = runs.runs(&[rate], policy, layer);
                if done == 0 {
                    continue;
                }
                let mut r = vec![
                    omega_text(omega),
                    name.to_string(),
                    motion.name().to_string(),
                    done.to_string(),
                ];
                for m in MOTION_METRICS {
                    r.extend(interval(&runs.mean(&[rate], policy, layer, m)));
                    if layer == 0 {
                        r.extend([String::new(), String::new(), String::new()]);
                    } else {
                        r.extend(interval(&runs.difference(&[rate], policy, layer, 0, m)));
                    }
                }
                r.push(runs.defined(&[rate], policy, layer, "makespan").to_string());
                rows.push(r);
            }
        }
    }
    csv_file(&out.join("motions.csv"), &header, rows.into_iter())
}

fn csv_file(path: &Path, header: &[String], rows: impl Iterator<Item = Vec<String>>) -> CliResult {
    write_atomic(path, |w| {
        let mut csv = csv::Writer::from_writer(w);
        csv.write_record(header)?;
        for r in rows {
            csv.write_record(&r)?;
        }
        csv.flush()?;
        Ok(())
    })
}

fn strings(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}

fn write_stage1(out: &Path, stage1: &Stage1) -> CliResult {
    let header = strings(&[
        "omega",
        "t",
        "runs",
        "collisions_per_robot_mean",
        "collisions_per_robot_lo",
        "collisions_per_robot_hi",
        "repeated_mean",
        "repeated_lo",
        "repeated_hi",
    ]);
    csv_file(
        &out.join("stage1.csv"),
        &header,
        stage1.steps.iter().map(|s| {
            let mut r = vec![
                omega_text(s.omega),
                s.t.to_string(),
                s.collisions_per_robot.n.to_string(),
            ];
            r.extend(interval(&s.collisions_per_robot));
            r.extend(interval(&s.repeated));
            r
        }),
    )
}

fn write_ranks(out: &Path, stage1: &Stage1) -> CliResult {
    let header = strings(&[
        "omega",
        "rank",
        "predicted",
        "realized",
        "share",
        "share_lo",
        "share_hi",
    ]);
    csv_file(
        &out.join("stage1-ranks.csv"),
        &header,
        stage1.derived.iter().flat_map(|d| {
            (1..=RANKS).map(move |r| {
                vec![
                    omega_text(d.omega),
                    r.to_string(),
                    d.shares.predicted[r - 1].to_string(),
                    d.shares.realized[r - 1].to_string(),
                    num(d.shares.share(r)),
                    num(d.shares.low(r)),
                    num(d.shares.high(r)),
                ]
            })
        }),
    )
}

/// The label of a bin of the time to collision: `1`, `3–4`, `> 128`.
pub fn ttc_label(bin: usize) -> String {
    match ttc_bin_range(bin) {
        (from, Some(to)) if from == to => from.to_string(),
        (from, Some(to)) => format!("{from}–{to}"),
        (from, None) => format!("> {}", from - 1),
    }
}

/// The columns of a realised share: predicted, realized, share, share_lo, share_hi.
fn share_columns(s: &Share) -> [String; 5] {
    [
        s.predicted.to_string(),
        s.realized.to_string(),
        num(s.share()),
        num(s.low()),
        num(s.high()),
    ]
}

/// The premise's three tables: `stage1-ttc.csv` (per ω and bin of the time to collision),
/// `stage1-crowding.csv` (per ω, prediction count and rank) and `stage1-window.csv` (per ω
/// the derived window beside the default window table's).
fn write_premise(out: &Path, premise: &Premise) -> CliResult {
    let header = |keys: [&str; 3]| -> Vec<String> {
        let share = ["predicted", "realized", "share", "share_lo", "share_hi"];
        keys.iter().chain(&share).map(|s| s.to_string()).collect()
    };
    csv_file(
        &out.join("stage1-ttc.csv"),
        &header(["omega", "ttc_from", "ttc_to"]),
        premise.rows.iter().flat_map(|row| {
            row.ttc.iter().enumerate().map(|(bin, s)| {
                let (from, to) = ttc_bin_range(bin);
                let mut line = vec![
                    omega_text(row.omega),
                    from.to_string(),
                    to.map_or_else(String::new, |t| t.to_string()),
                ];
                line.extend(share_columns(s));
                line
            })
        }),
    )?;
    csv_file(
        &out.join("stage1-crowding.csv"),
        &header(["omega", "count", "rank"]),
        premise.rows.iter().flat_map(|row| {
            row.crowd.iter().enumerate().flat_map(move |(k, ranks)| {
                ranks.iter().enumerate().map(move |(r, s)| {
                    let mut line = vec![
                        omega_text(row.omega),
                        (k + 1).to_string(),
                        (r + 1).to_string(),
                    ];
                    line.extend(share_columns(s));
                    line
                })
            })
        }),
    )?;
    let default = RangeTable::default_window();
    csv_file(
        &out.join("stage1-window.csv"),
        &strings(&["omega", "window_default", "window_derived", "rule"]),
        premise.rows.iter().map(|row| {
            vec![
                omega_text(row.omega),
                default.lookup(row.omega).to_string(),
                row.window.to_string(),
                row.by.name().to_string(),
            ]
        }),
    )
}

fn write_stage2(out: &Path, study: &Study, rows: &[Stage2Row]) -> CliResult {
    let mut header = strings(&["omega", "policy", "runs"]);
    for m in STAGE2_METRICS {
        header.extend([format!("{m}_mean"), format!("{m}_lo"), format!("{m}_hi")]);
    }
    header.push("makespan_runs".into());
    // With limited knowledge, the surprises too (global knowledge has none: the file keeps
    // the columns it always had).
    let limited = !study.visibility.is_global();
    if limited {
        header.extend(strings(&["surprises_mean", "surprises_lo", "surprises_hi"]));
    }
    csv_file(
        &out.join("stage2.csv"),
        &header,
        rows.iter().map(|row| {
            let mut r = vec![
                omega_text(row.omega),
                study.policies[row.policy].to_string(),
                row.runs.to_string(),
            ];
            for m in STAGE2_METRICS {
                if let Some(i) = row.metric(m) {
                    r.extend(interval(i));
                }
            }
            r.push(row.makespan.n.to_string());
            if limited {
                r.extend(interval(&row.surprises));
            }
            r
        }),
    )
}

fn write_paired(out: &Path, results: &Results) -> CliResult {
    let study = results.study;
    let mut header = strings(&["omega", "policy", "sims"]);
    for m in PAIRED {
        header.extend([
            format!("{m}_diff_mean"),
            format!("{m}_diff_lo"),
            format!("{m}_diff_hi"),
        ]);
    }
    let Some(none) = study.baseline() else {
        return csv_file(&out.join("stage2-paired.csv"), &header, std::iter::empty());
    };
    let mut lines = Vec::new();
    for rate in 0..study.rates.len() {
        for (p, policy) in study.policies.iter().enumerate() {
            let diffs: Vec<Interval> = PAIRED
                .iter()
                .map(|m| results.paired.difference(rate, p, none, m))
                .collect();
            if diffs[0].n == 0 {
                continue;
            }
            let mut r = vec![
                omega_text(study.rates[rate]),
                policy.to_string(),
                diffs[0].n.to_string(),
            ];
            for d in &diffs {
                r.extend(interval(d));
            }
            lines.push(r);
        }
    }
    csv_file(&out.join("stage2-paired.csv"), &header, lines.into_iter())
}

fn write_reductions(out: &Path, results: &Results) -> CliResult {
    let (study, rows) = (results.study, &results.stage2[..]);
    let header = strings(&[
        "policy",
        "metric",
        "band",
        "rates",
        "ratio_of_totals",
        "ratio_lo",
        "ratio_hi",
        "sims",
        "mean_of_ratios",
        "rates_skipped",
    ]);
    let mut lines = Vec::new();
    for (p, policy) in study.policies.iter().enumerate() {
        for metric in REDUCED {
            for band in Band::ALL {
                let (Some(r), Some(paired)) = (
                    policy_reduction(study, rows, p, metric, band),
                    results.paired.reduction(study, p, metric, band),
                ) else {
                    continue;
                };
                let bounds = paired.bounds;
                lines.push(vec![
                    policy.to_string(),
                    metric.to_string(),
                    band.name().to_string(),
                    r.rates.to_string(),
                    num(r.ratio_of_totals),
                    num(bounds.map(|b| b.low)),
                    num(bounds.map(|b| b.high)),
                    paired.sims.to_string(),
                    num(r.mean_of_ratios),
                    r.skipped.to_string(),
                ]);
            }
        }
    }
    csv_file(&out.join("reductions.csv"), &header, lines.into_iter())
}

fn write_empirical(out: &Path, results: &Results) -> CliResult {
    let header = strings(&[
        "omega",
        "rho",
        "chosen",
        "within",
        "safety_waits_diff_mean",
        "safety_waits_diff_lo",
        "safety_waits_diff_hi",
        "sum_of_costs_diff_pct_mean",
        "sum_of_costs_diff_pct_lo",
        "sum_of_costs_diff_pct_hi",
    ]);
    let rows = results.empirical.as_ref().map_or(&[][..], |e| &e.rows[..]);
    csv_file(
        &out.join("empirical.csv"),
        &header,
        rows.iter().flat_map(|row| {
            row.candidates.iter().map(move |c| {
                let mut r = vec![
                    omega_text(row.omega),
                    c.rho.to_string(),
                    (c.rho == row.rho).to_string(),
                    c.within.to_string(),
                ];
                r.extend(interval(&c.safety_waits));
                r.extend(interval(&c.sum_of_costs));
                r
            })
        }),
    )
}

/// The table as a TOML line for a config's `range_table`.
pub fn toml_table(t: &RangeTable) -> String {
    toml_table_as("range_table", t)
}

/// A table as the config key `key`: `key = [[0.7, 32], [100, 1]]`.
pub fn toml_table_as(key: &str, t: &RangeTable) -> String {
    let rows: Vec<String> = t
        .rows()
        .iter()
        .map(|(b, v)| format!("[{b}, {v}]"))
        .collect();
    format!("{key} = [{}]", rows.join(", "))
}

fn write_table2(out: &Path, results: &Results) -> CliResult {
    let (study, stage1) = (results.study, &results.stage1);
    let ranks = MAX_DERIVED_RANGE as usize;
    let empirical = |omega: f64| {
        results
            .empirical
            .as_ref()
            .and_then(|e| e.rows.iter().find(|r| r.omega == omega))
    };
    let mut header = strings(&[
        "omega",
        "rho_paper",
        "rho_derived",
        "rule",
        "rho_empirical",
        "empirical_within",
    ]);
    for r in 1..=ranks {
        header.extend([format!("p{r}"), format!("p{r}_lo"), format!("p{r}_hi")]);
    }
    header.extend((1..=ranks).map(|r| format!("predicted{r}")));
    csv_file(
        &out.join("table2.csv"),
        &header,
        stage1.derived.iter().map(|d| {
            let e = empirical(d.omega);
            let mut r = vec![
                omega_text(d.omega),
                d.paper.to_string(),
                d.rho.to_string(),
                d.by.name().to_string(),
                e.map_or(String::new(), |e| e.rho.to_string()),
                e.map_or(String::new(), |e| e.within.to_string()),
            ];
            for k in 1..=ranks {
                r.extend([
                    num(d.shares.share(k)),
                    num(d.shares.low(k)),
                    num(d.shares.high(k)),
                ]);
            }
            r.extend((1..=ranks).map(|k| d.shares.predicted[k - 1].to_string()));
            r
        }),
    )?;
    write_atomic(&out.join("table2.md"), |w| {
        writeln!(w, "# Table II: the collision avoidance range ρ, three ways")?;
        writeln!(w)?;
        writeln!(
            w,
            "- **paper**: the paper's Table II (as upper bounds: `{}`).",
            toml_table(&RangeTable::paper())
        )?;
        writeln!(
            w,
            "- **derived** from stage 1 ({} simulations per ω): ρ(ω) = the largest r ≤ {ranks} \
             such that the lower end of the 95 % interval of every realised share p_1 … p_r is \
             ≥ θ = {} (p_j = realised / predicted collisions at rank j, each prediction counted \
             once at its first sighting; 1 = nearest on the robot's path; the interval a \
             bootstrap over the simulations); 1 if p_1 fails; {ranks} if nothing was predicted; \
             then made non-increasing in ω.",
            study.sims, study.theta
        )?;
        writeln!(
            w,
            "- **empirical** from stage 2: per ω the smallest fixed ρ whose mean paired \
             increase against `none` is at most {} safety waits per run and {} % sum of costs \
             (the largest ρ run where none is).",
            study.tolerance.safety_waits, study.tolerance.sum_of_costs
        )?;
        writeln!(w)?;
        write!(w, "| ω (%) | ρ paper | ρ derived | ρ empirical |")?;
        for r in 1..=ranks {
            write!(w, " p{r} [95 % interval] |")?;
        }
        writeln!(w)?;
        write!(w, "|---:|---:|---:|---:|")?;
        for _ in 1..=ranks {
            write!(w, "---:|")?;
        }
        writeln!(w)?;
        for d in &stage1.derived {
            let e = empirical(d.omega).map_or("–".to_string(), |e| {
                format!("{}{}", e.rho, if e.within { "" } else { " †" })
            });
            write!(w, "| {} | {} | {} | {e} |", d.omega, d.paper, d.rho)?;
            for r in 1..=ranks {
                match (d.shares.share(r), d.shares.low(r), d.shares.high(r)) {
                    (Some(p), Some(lo), Some(hi)) => write!(w, " {p:.3} [{lo:.3}, {hi:.3}] |")?,
                    (Some(p), _, _) => write!(w, " {p:.3} |")?,
                    _ => write!(w, " – |")?,
                }
            }
            writeln!(w)?;
        }
        writeln!(w)?;
        writeln!(
            w,
            "`–`: no prediction at that rank (or no empirical choice). `†`: no fixed ρ within \
             the tolerance at that ω."
        )?;
        writeln!(w)?;
        writeln!(w, "The derived table as upper bounds, for a config file:")?;
        writeln!(w)?;
        writeln!(w, "```toml\n{}\n```", toml_table(&stage1.table))?;
        if let Some(e) = &results.empirical {
            writeln!(w)?;
            writeln!(w, "The empirical table:")?;
            writeln!(w)?;
            writeln!(w, "```toml\n{}\n```", toml_table(&e.table))?;
        }
        Ok(())
    })
}
