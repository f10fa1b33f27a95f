//! The report's set-up: the scenario, the policies, the study map, and the figures' captions.

use super::*;

pub(super) fn setup_section(r: &mut String, study: &Study) -> std::fmt::Result {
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
            "| model choices | change mode `{:?}`{}, yield rule `{:?}`, area radius {}, partner slots {} on a replan | – |",
            m.change_mode,
            if m.keep_connected {
                " (no change cuts the map apart)"
            } else {
                ""
            },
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
            PolicyKind::WindowDerived => "beyond the paper: a time window W(ω̂) from the window \
                 table derived from stage 1's shares by time to collision"
                .into(),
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
pub(super) fn map_rows(r: &mut String, study: &Study, map: &StudyMap) -> std::fmt::Result {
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

pub(super) fn figures_section(r: &mut String, study: &Study) -> std::fmt::Result {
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
            "fig4c",
            format!(
                "**Fig. 4c** — the paper's premise: the share of stage 1's predictions that \
                 happened, against their time to collision τ at the first sighting (bins \
                 doubling), one line per band of ω, with 95 % intervals over the {runs} \
                 simulations (bins with fewer than {} predictions left out).",
                rhoplan::experiments::MIN_REPORTED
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
                 mean of {runs} runs with its 95 % interval, a panel per family of policies \
                 (fixed ranges, adaptive tables, time windows), each against none on one y \
                 axis (colour, dash and marker together tell the lines apart)."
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
