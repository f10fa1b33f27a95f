//! The report's stage sections: stage 1 (collision research), the range rule, stage 2, the
//! three ρ tables side by side, and the price of laziness.

use rhoplan::experiments::{derive_range_first_rule, policy_reduction, MAX_DERIVED_RANGE};
use rhoplan::range::{RangeRule, RangeTable};

use super::super::tables::toml_table;
use super::*;

pub(super) fn stage1_section(
    r: &mut String,
    results: &Results,
    claims: &Claims,
) -> std::fmt::Result {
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

pub(super) fn rule_section(r: &mut String, results: &Results, claims: &Claims) -> std::fmt::Result {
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

pub(super) fn stage2_section(r: &mut String, results: &Results) -> std::fmt::Result {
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

pub(super) fn tables_section(r: &mut String, results: &Results) -> std::fmt::Result {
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

pub(super) fn price_section(r: &mut String, results: &Results) -> std::fmt::Result {
    let (study, rows) = (results.study, &results.stage2[..]);
    writeln!(
        r,
        "## What the paper did not measure: the price of laziness"
    )?;
    writeln!(r)?;
    let only_hold = study.motions.is_empty() && study.model.motion.is_hold();
    if results.executed == 0 && only_hold {
        writeln!(
            r,
            "**Executed collisions: 0 in all {} stage-2 runs**: the motion-control safety check \
             catches whatever a lazy range leaves unresolved, at the price of waits.",
            results.stage2_runs
        )?;
    } else if results.executed == 0 {
        writeln!(
            r,
            "**Executed collisions: 0 in all {} stage-2 runs, under every motion layer**: the \
             layer (the safety check holding a robot, or PIBT moving the robot in the way) \
             catches whatever a lazy range leaves unresolved, at the price of waits or detours.",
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
