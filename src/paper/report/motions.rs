//! The report's section on the motion layers side by side (`--motions hold,pibt`).

use std::fmt::Write as _;

use rhoplan::experiments::{Band, Interval, MotionRuns, Study, HIGH_RATE};

use super::{f, interval_text};
use crate::paper::Results;

/// The section, when the study compares motion layers.
pub(super) fn motions_section(r: &mut String, results: &Results) -> std::fmt::Result {
    let Some(runs) = &results.motions else {
        return Ok(());
    };
    let study = results.study;
    let layers = study.layers();
    let names: Vec<String> = layers.iter().map(|m| format!("`{}`", m.name())).collect();
    let first = &names[0];
    writeln!(r, "## Motion layers side by side: {}", names.join(", "))?;
    writeln!(r)?;
    writeln!(
        r,
        "Every stage-2 run (ω, policy, simulation) was done under each motion layer with the \
         same seed: simulation s is the same instance (map, robots, targets, obstacle changes) \
         under every layer, so the differences Δ = layer − {first} are paired, simulation by \
         simulation (common random numbers), with a t-interval over the {} simulations. The \
         tables and figures above are {first}'s. Per run: per simulation the mean over the \
         band's rates, then the mean over the simulations [95 % interval]. Safety waits under \
         `pibt` and `lacam` are the robots the layer stopped (as under `hold`); the robots it \
         moved off their paths are `motions.csv`'s `diversions`. The makespan is over \
         the runs where every robot arrived (Δ: over the simulations where both layers' runs \
         did); where some run of the cell did not, the cell says over how many runs and adds \
         the arrival rate (*arr.*; its Δ in percentage points). Per ω: `motions.csv`.",
        study.sims
    )?;
    writeln!(r)?;
    for band in [Band::Low, Band::High, Band::All] {
        let rates: Vec<usize> = (0..study.rates.len())
            .filter(|&i| band.contains(study.rates[i]))
            .collect();
        if rates.is_empty() {
            continue;
        }
        let title = match band {
            Band::Low => format!("ω < {HIGH_RATE} %"),
            Band::High => format!("ω ≥ {HIGH_RATE} %"),
            Band::All => "all ω".into(),
        };
        let n = rates.len();
        writeln!(r, "**{title}** ({n} rate{})", if n == 1 { "" } else { "s" })?;
        writeln!(r)?;
        band_table(r, study, runs, &rates, &names)?;
        writeln!(r)?;
    }
    let all: Vec<usize> = (0..study.rates.len()).collect();
    for (layer, name) in names.iter().enumerate().skip(1) {
        let mut parts = Vec::new();
        for (metric, what) in [
            ("cs", "cs"),
            ("safety_waits", "safety waits"),
            ("sum_of_costs", "sum of costs"),
        ] {
            let (mut up, mut down) = (0, 0);
            for p in 0..study.policies.len() {
                let d = runs.difference(&all, p, layer, 0, metric);
                match (d.low(), d.high()) {
                    (Some(lo), _) if lo > 0.0 => up += 1,
                    (_, Some(hi)) if hi < 0.0 => down += 1,
                    _ => {}
                }
            }
            parts.push(format!("{what} lower for {down}, higher for {up}"));
        }
        writeln!(
            r,
            "Over all ω, {name} against {first}, of the {} policies (paired interval clear of \
             0): {}.",
            study.policies.len(),
            parts.join("; ")
        )?;
        writeln!(r)?;
    }
    Ok(())
}

/// Whether every run of a policy under a layer over `rates` has all its robots arrived.
fn all_arrived(runs: &MotionRuns, rates: &[usize], policy: usize, layer: usize) -> bool {
    let done = runs.runs(rates, policy, layer);
    done > 0 && runs.defined(rates, policy, layer, "makespan") == done
}

fn band_table(
    r: &mut String,
    study: &Study,
    runs: &MotionRuns,
    rates: &[usize],
    names: &[String],
) -> std::fmt::Result {
    let mut header = String::from("| policy |");
    let mut rule = String::from("|---|");
    for what in ["cs", "safety waits", "sum of costs", "makespan"] {
        for name in names {
            write!(header, " {what} {name} |")?;
            rule.push_str("---:|");
        }
        for name in &names[1..] {
            write!(header, " Δ {what} {name} |")?;
            rule.push_str("---:|");
        }
    }
    writeln!(r, "{header}")?;
    writeln!(r, "{rule}")?;
    let pct = |i: Interval| Interval {
        mean: i.mean.map(|m| 100.0 * m),
        half_width: i.half_width.map(|h| 100.0 * h),
        ..i
    };
    for (p, policy) in study.policies.iter().enumerate() {
        write!(r, "| `{policy}` |")?;
        for (metric, decimals) in [("cs", 1), ("safety_waits", 2), ("sum_of_costs", 1)] {
            for layer in 0..names.len() {
                let v = runs.mean(rates, p, layer, metric);
                write!(r, " {} |", interval_text(Some(v), decimals))?;
            }
            for layer in 1..names.len() {
                let d = runs.difference(rates, p, layer, 0, metric);
                write!(r, " {} |", signed(d, decimals))?;
            }
        }
        for layer in 0..names.len() {
            let v = interval_text(Some(runs.mean(rates, p, layer, "makespan")), 1);
            if all_arrived(runs, rates, p, layer) {
                write!(r, " {v} |")?;
            } else {
                let arrival = pct(runs.mean(rates, p, layer, "arrival_rate"));
                write!(
                    r,
                    " {v} ({} of {} runs); *arr.* {} % |",
                    runs.defined(rates, p, layer, "makespan"),
                    runs.runs(rates, p, layer),
                    f(arrival.mean, 1)
                )?;
            }
        }
        for layer in 1..names.len() {
            let mut cell = signed(runs.difference(rates, p, layer, 0, "makespan"), 1);
            if !(all_arrived(runs, rates, p, 0) && all_arrived(runs, rates, p, layer)) {
                let d = pct(runs.difference(rates, p, layer, 0, "arrival_rate"));
                write!(cell, "; *arr.* {} pp", signed(d, 1))?;
            }
            write!(r, " {cell} |")?;
        }
        writeln!(r)?;
    }
    Ok(())
}

/// A paired difference with its interval and sign: `+1.2 [+0.3, +2.1]`.
fn signed(i: Interval, decimals: usize) -> String {
    match (i.mean, i.low(), i.high()) {
        (Some(m), Some(lo), Some(hi)) => {
            format!("{m:+.decimals$} [{lo:+.decimals$}, {hi:+.decimals$}]")
        }
        (Some(m), _, _) => format!("{m:+.decimals$}"),
        _ => "–".into(),
    }
}
