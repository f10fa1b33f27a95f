//! The study's tables: `stage1.csv`, `stage1-ranks.csv`, `stage2.csv`, `reductions.csv`,
//! `table2.csv` and `table2.md` (columns in `docs/paper-study.md`).

use std::path::Path;

use rhoplan::experiments::{
    policy_reduction, Band, Interval, Stage1, Stage2Row, Study, MAX_DERIVED_RANGE, STAGE2_METRICS,
};
use rhoplan::metrics::RANKS;
use rhoplan::range::RangeTable;

use crate::error::CliResult;
use crate::files::write_atomic;

/// A number as written in the tables: shortest round-trip decimal, empty when undefined.
pub fn num(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x}"),
        _ => String::new(),
    }
}

/// The three columns of an interval: mean, low, high.
fn interval(i: &Interval) -> [String; 3] {
    [num(i.mean), num(i.low()), num(i.high())]
}

/// The metrics `reductions.csv` gives factors for.
pub const REDUCED: [&str; 2] = ["cs", "cf"];

/// Write every table.
pub fn write_all(out: &Path, study: &Study, stage1: &Stage1, stage2: &[Stage2Row]) -> CliResult {
    write_stage1(out, stage1)?;
    write_ranks(out, stage1)?;
    write_stage2(out, study, stage2)?;
    write_reductions(out, study, stage2)?;
    write_table2(out, study, stage1)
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
                num(Some(s.omega)),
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
    let header = strings(&["omega", "rank", "predicted", "realized", "share"]);
    csv_file(
        &out.join("stage1-ranks.csv"),
        &header,
        stage1.derived.iter().flat_map(|d| {
            (1..=RANKS).map(move |r| {
                vec![
                    num(Some(d.omega)),
                    r.to_string(),
                    d.shares.predicted[r - 1].to_string(),
                    d.shares.realized[r - 1].to_string(),
                    num(d.shares.share(r)),
                ]
            })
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
                num(Some(row.omega)),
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

fn write_reductions(out: &Path, study: &Study, rows: &[Stage2Row]) -> CliResult {
    let header = strings(&[
        "policy",
        "metric",
        "band",
        "rates",
        "ratio_of_totals",
        "mean_of_ratios",
        "rates_skipped",
    ]);
    let mut lines = Vec::new();
    for (p, policy) in study.policies.iter().enumerate() {
        for metric in REDUCED {
            for band in Band::ALL {
                if let Some(r) = policy_reduction(study, rows, p, metric, band) {
                    lines.push(vec![
                        policy.to_string(),
                        metric.to_string(),
                        band.name().to_string(),
                        r.rates.to_string(),
                        num(r.ratio_of_totals),
                        num(r.mean_of_ratios),
                        r.skipped.to_string(),
                    ]);
                }
            }
        }
    }
    csv_file(&out.join("reductions.csv"), &header, lines.into_iter())
}

/// The table as a TOML line for a config's `range_table`.
pub fn toml_table(t: &RangeTable) -> String {
    let rows: Vec<String> = t
        .rows()
        .iter()
        .map(|(b, v)| format!("[{b}, {v}]"))
        .collect();
    format!("range_table = [{}]", rows.join(", "))
}

fn write_table2(out: &Path, study: &Study, stage1: &Stage1) -> CliResult {
    let ranks = MAX_DERIVED_RANGE as usize;
    let mut header = strings(&["omega", "rho_derived", "rho_paper", "rule"]);
    header.extend((1..=ranks).map(|r| format!("p{r}")));
    header.extend((1..=ranks).map(|r| format!("predicted{r}")));
    csv_file(
        &out.join("table2.csv"),
        &header,
        stage1.derived.iter().map(|d| {
            let mut r = vec![
                num(Some(d.omega)),
                d.rho.to_string(),
                d.paper.to_string(),
                d.by.name().to_string(),
            ];
            r.extend((1..=ranks).map(|k| num(d.shares.share(k))));
            r.extend((1..=ranks).map(|k| d.shares.predicted[k - 1].to_string()));
            r
        }),
    )?;
    write_atomic(&out.join("table2.md"), |w| {
        writeln!(
            w,
            "# Table II: the collision avoidance range ρ, derived and the paper's"
        )?;
        writeln!(w)?;
        writeln!(
            w,
            "Derived from stage 1 ({} simulations per ω): ρ(ω) = the largest rank r ≤ {ranks} \
             whose realised share p_r(ω) ≥ θ = {}; 1 if none; {ranks} if nothing was predicted. \
             p_r = realised / predicted collisions at rank r (1 = nearest on the robot's path).",
            study.sims, study.theta
        )?;
        writeln!(w)?;
        write!(w, "| ω (%) | ρ derived | ρ paper |")?;
        for r in 1..=ranks {
            write!(w, " p{r} |")?;
        }
        writeln!(w)?;
        write!(w, "|---:|---:|---:|")?;
        for _ in 1..=ranks {
            write!(w, "---:|")?;
        }
        writeln!(w)?;
        for d in &stage1.derived {
            let mark = if d.rho == d.paper { "" } else { " *" };
            write!(w, "| {} | {}{mark} | {} |", d.omega, d.rho, d.paper)?;
            for r in 1..=ranks {
                match d.shares.share(r) {
                    Some(p) => write!(w, " {p:.3} |")?,
                    None => write!(w, " – |")?,
                }
            }
            writeln!(w)?;
        }
        writeln!(w)?;
        writeln!(
            w,
            "`*`: the derived ρ differs from the paper's. `–`: no prediction at that rank."
        )?;
        writeln!(w)?;
        writeln!(
            w,
            "As upper bounds (midpoints between the study's rates; the paper's Table II is \
             `{}`), for a config file:",
            toml_table(&RangeTable::paper())
        )?;
        writeln!(w)?;
        writeln!(w, "```toml\n{}\n```", toml_table(&stage1.table))?;
        Ok(())
    })
}
