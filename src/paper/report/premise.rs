//! The report's test of the paper's premise: whether a collision predicted far ahead comes
//! true less often, by time to collision and by rank within equal counts, and what then
//! explains the saving of a small ρ.

use rhoplan::experiments::{
    MeanTtc, Premise, PremiseRow, Share, MAX_DERIVED_WINDOW, MIN_REPORTED, WINDOW_DERIVED,
};
use rhoplan::metrics::{ttc_bin_range, RANKS, TTC_BINS};
use rhoplan::range::RangeTable;

use super::super::tables::{toml_table_as, ttc_label};
use super::*;

/// The τ bins the report's table shows (τ = 1 … 33–64; the longer ones are rare on the
/// study's map and stay in `stage1-ttc.csv`).
const SHOWN_BINS: usize = 7;
const _: () = assert!(SHOWN_BINS <= TTC_BINS);

/// Whether a share has the predictions to be reported ([`MIN_REPORTED`]).
fn enough(s: &Share) -> bool {
    s.predicted >= MIN_REPORTED
}

/// A share with its interval, `0.74 [0.70, 0.78]`, or `–` with too few predictions.
fn share_text(s: &Share) -> String {
    if !enough(s) {
        return "–".into();
    }
    match (s.share(), s.low(), s.high()) {
        (Some(p), Some(lo), Some(hi)) => format!("{p:.2} [{lo:.2}, {hi:.2}]"),
        (Some(p), _, _) => format!("{p:.2}"),
        _ => "–".into(),
    }
}

/// A mean time to collision with its interval, `17.5 [16.9, 18.1]`.
fn ttc_text(t: MeanTtc) -> String {
    match (t.mean, t.bounds) {
        (Some(m), Some(b)) => format!("{m:.1} [{:.1}, {:.1}]", b.low, b.high),
        (Some(m), None) => format!("{m:.1}"),
        _ => "–".into(),
    }
}

/// Whether `far` lies below `near` with disjoint intervals (`Some(true)`), above
/// (`Some(false)`), or neither / too few predictions (`None`).
fn falls(near: &Share, far: &Share) -> Option<bool> {
    if !enough(near) || !enough(far) {
        return None;
    }
    let (near, far) = (near.bounds?, far.bounds?);
    if far.high < near.low {
        Some(true)
    } else if far.low > near.high {
        Some(false)
    } else {
        None
    }
}

/// Per rate with ω > 0: whether some longer τ bin's share lies below a shorter one's, both
/// intervals disjoint; and whether some longer one lies above.
fn falls_with_ttc(row: &PremiseRow) -> (bool, bool) {
    let (mut down, mut up) = (false, false);
    for a in 0..TTC_BINS {
        for b in a + 1..TTC_BINS {
            match falls(&row.ttc[a], &row.ttc[b]) {
                Some(true) => down = true,
                Some(false) => up = true,
                None => {}
            }
        }
    }
    (down, up)
}

/// A τ bin as a column head: `τ = 2` for a single time, else as [`ttc_label`].
fn bin_label(bin: usize) -> String {
    match ttc_bin_range(bin) {
        (from, Some(to)) if from == to => format!("τ = {from}"),
        _ => ttc_label(bin),
    }
}

pub(super) fn premise_section(r: &mut String, results: &Results) -> std::fmt::Result {
    let (study, premise) = (results.study, &results.premise);
    writeln!(
        r,
        "## The premise tested: do far collisions come true less often?"
    )?;
    writeln!(r)?;
    writeln!(
        r,
        "The method rests on one claim of the paper: on a map that keeps changing, a collision \
         predicted far ahead rarely happens, so a robot need resolve only its ρ nearest. Stage \
         1 measures it directly: every prediction at its first sighting, with its time to \
         collision τ (steps from the sighting to the collision's time), its rank on the \
         robot's path, the robot's count of predictions then, and whether it happened when its \
         time came (`stage1-ttc.csv`, `stage1-crowding.csv`, Fig. 4c). Cells with fewer than \
         {MIN_REPORTED} predictions are left out below (the files keep them); every verdict \
         counts only pairs of cells whose 95 % intervals are disjoint."
    )?;
    writeln!(r)?;
    ttc_part(r, study, premise)?;
    rank_part(r, results)?;
    saving_part(r, results)?;
    Ok(())
}

/// The shares by τ per rate, the derived window beside the default, and the verdict.
fn ttc_part(r: &mut String, study: &Study, premise: &Premise) -> std::fmt::Result {
    let verdicts: Vec<(bool, bool)> = premise
        .rows
        .iter()
        .filter(|p| p.omega > 0.0 && p.ttc.iter().any(|s| s.predicted > 0))
        .map(falls_with_ttc)
        .collect();
    let down = verdicts.iter().filter(|v| v.0).count();
    let up = verdicts.iter().filter(|v| v.1).count();
    let still = premise.rows.iter().find(|p| p.omega == 0.0).and_then(|p| {
        let shares: Vec<f64> = p.ttc.iter().filter_map(Share::share).collect();
        shares.iter().copied().reduce(f64::min)
    });
    let verdict = if verdicts.is_empty() {
        "No rate with ω > 0 has predictions, so the premise cannot be tested".to_string()
    } else if down == verdicts.len() && up == 0 {
        format!(
            "**By time to collision the premise holds, at every rate with ω > 0** ({down} of \
             {}): at each, a prediction further ahead comes true less often, with disjoint \
             intervals, and at none more often",
            verdicts.len()
        )
    } else if down > 0 {
        format!(
            "**By time to collision the premise holds at {down} of {} rates with ω > 0** (a \
             prediction further ahead comes true less often, intervals disjoint), and the \
             opposite is seen at {up}",
            verdicts.len()
        )
    } else {
        format!(
            "**By time to collision the premise is not borne out**: at none of the {} rates \
             with ω > 0 does a prediction further ahead come true less often with disjoint \
             intervals",
            verdicts.len()
        )
    };
    writeln!(
        r,
        "{verdict}.{} The share at τ = 1 is that of the next move, which nothing can change \
         before it happens.",
        match still {
            Some(p) => format!(
                " On the still map (ω = 0) nothing vanishes: the lowest share at any τ is {p:.2}, \
                 so there the premise is void and resolving everything loses nothing."
            ),
            None => String::new(),
        }
    )?;
    writeln!(r)?;

    write!(r, "| ω (%) |")?;
    for bin in 0..SHOWN_BINS {
        write!(r, " {} |", bin_label(bin))?;
    }
    writeln!(r, " W derived | W default |")?;
    write!(r, "|---:|")?;
    for _ in 0..SHOWN_BINS {
        write!(r, "---:|")?;
    }
    writeln!(r, "---:|---:|")?;
    let default = RangeTable::default_window();
    for row in &premise.rows {
        write!(r, "| {} |", row.omega)?;
        for s in &row.ttc[..SHOWN_BINS] {
            write!(r, " {} |", share_text(s))?;
        }
        writeln!(r, " {} | {} |", row.window, default.lookup(row.omega))?;
    }
    writeln!(r)?;
    writeln!(
        r,
        "**W derived** (`stage1-window.csv`): the window analogue of the derived ρ table, from \
         these shares: W(ω) = the upper end τ of the longest run of bins from τ = 1 whose every \
         share has the lower end of its interval ≥ θ = {} (a window W resolves every collision \
         within W steps, so all of them should be likely to come true), at most \
         {MAX_DERIVED_WINDOW}, made non-increasing in ω; **W default**: the default window \
         table of `window:adaptive`, chosen by hand before this was measured. As upper bounds \
         for a config file: `{}`.",
        study.theta,
        toml_table_as("window_table", &premise.window_table)
    )?;
    writeln!(r)?;
    Ok(())
}

/// Why the shares by rank are flat: rank is not time, and crowding mixes in.
fn rank_part(r: &mut String, results: &Results) -> std::fmt::Result {
    let premise = &results.premise;
    let changing: Vec<&PremiseRow> = premise.rows.iter().filter(|p| p.omega > 0.0).collect();
    // Within equal counts k ≥ 2: rank k against rank 1.
    let (mut down, mut up, mut cells) = (0, 0, 0);
    // Crowding: rank 1 of robots with one prediction against rank 1 of the most crowded.
    let (mut crowd_up, mut crowd_down, mut crowd_cells) = (0, 0, 0);
    for row in &changing {
        for k in 2..=RANKS {
            let ranks = &row.crowd[k - 1];
            if enough(&ranks[0]) && enough(&ranks[k - 1]) {
                cells += 1;
            }
            match falls(&ranks[0], &ranks[k - 1]) {
                Some(true) => down += 1,
                Some(false) => up += 1,
                None => {}
            }
        }
        let (alone, crowded) = (&row.crowd[0][0], &row.crowd[RANKS - 1][0]);
        if enough(alone) && enough(crowded) {
            crowd_cells += 1;
        }
        match falls(crowded, alone) {
            Some(true) => crowd_up += 1,
            Some(false) => crowd_down += 1,
            None => {}
        }
    }
    // The pooled shares of the derived table: p_1 against p_5 at each rate with ω > 0.
    let (mut flat, mut pooled) = (0, 0);
    for d in results.stage1.derived.iter().filter(|d| d.omega > 0.0) {
        let (Some(a), Some(b)) = (d.shares.bounds[0], d.shares.bounds[4]) else {
            continue;
        };
        pooled += 1;
        if a.low <= b.high && b.low <= a.high {
            flat += 1;
        }
    }
    let mean_tau = |rank: usize| premise.changing_mean_ttc[rank - 1];
    let (tau1, tau5) = (mean_tau(1), mean_tau(5));
    // Rank 1 is not nearer in time than rank 5 when its interval reaches rank 5's or beyond.
    let not_time = matches!(
        (tau1.bounds, tau5.bounds),
        (Some(a), Some(b)) if a.high >= b.low
    );
    let timing = format!(
        "{} lies on average {} steps ahead and rank 5 {} (means over ω > 0).",
        if not_time {
            "Rank is not time: a robot's predictions are mostly first sighted on its initial \
             plan, all of them far ahead, and rank orders them among themselves, so rank 1"
        } else {
            "Rank 1"
        },
        ttc_text(tau1),
        ttc_text(tau5)
    );
    writeln!(
        r,
        "**By rank the pooled shares p_r of the derived ρ table {}**: p_1 and p_5 overlap at \
         {flat} of {pooled} rates with ω > 0. {} Crowding mixes in too: only a robot with k \
         predictions has a rank k, and the nearest prediction of a robot with {RANKS} or more \
         comes true more often than that of a robot with one at {crowd_up} of {crowd_cells} \
         rates with ω > 0 (less often at {crowd_down}). Held at an equal count k, rank k comes \
         true less often than rank 1 in {down} of {cells} (ω, k) cells with ω > 0 and k = 2 … \
         {RANKS} (more often in {up}){}.",
        if 2 * flat >= pooled {
            "are nearly flat"
        } else {
            "fall with the rank"
        },
        timing,
        if 2 * down > cells {
            ": within equal crowding, the premise holds by rank too"
        } else {
            ""
        }
    )?;
    writeln!(r)?;
    writeln!(
        r,
        "| ω (%) | mean τ, rank 1 | rank 2 | rank 3 | rank 5 | p_1, k = 1 | p_1, k = 3 | p_3, k = 3 | p_1, k ≥ {RANKS} | p_{RANKS}, k ≥ {RANKS} |"
    )?;
    writeln!(r, "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")?;
    for row in &premise.rows {
        let tau = |rank: usize| ttc_text(row.mean_ttc[rank - 1]);
        writeln!(
            r,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            row.omega,
            tau(1),
            tau(2),
            tau(3),
            tau(5),
            share_text(&row.crowd[0][0]),
            share_text(&row.crowd[2][0]),
            share_text(&row.crowd[2][2]),
            share_text(&row.crowd[RANKS - 1][0]),
            share_text(&row.crowd[RANKS - 1][RANKS - 1]),
        )?;
    }
    writeln!(r)?;
    Ok(())
}

/// What explains the saving of a small ρ, and whether a window is the better form.
fn saving_part(r: &mut String, results: &Results) -> std::fmt::Result {
    let study = results.study;
    let factor = |name: &str| {
        named(study, name).and_then(|p| results.paired.reduction(study, p, "cs", Band::All))
    };
    let waits = |name: &str| {
        named(study, name).and_then(|p| across_rates(study, &results.stage2, p, "safety_waits"))
    };
    let candidates = [
        "fixed:1",
        "adaptive",
        "window:5",
        "window:adaptive",
        WINDOW_DERIVED,
    ];
    let present: Vec<&str> = candidates
        .iter()
        .copied()
        .filter(|n| named(study, n).is_some())
        .collect();
    writeln!(
        r,
        "**What explains the saving of a small ρ.** A resolution spends calls on a prediction \
         that comes true only with the share of its time to collision; a policy that defers a \
         prediction gives it time to vanish first. ρ = 1 defers all but a robot's nearest \
         prediction, whatever their times: that deferral is its saving, not a lower share at \
         the higher ranks (above). Its nearest prediction is often far ahead itself (rank 1: \
         p_1 = {} at ω = {HIGH_RATE}), so ρ = 1 still spends calls on predictions that vanish; \
         a time window defers by time itself, which is what the shares by τ say matters.",
        results
            .stage1
            .derived
            .iter()
            .find(|d| d.omega == HIGH_RATE)
            .map_or_else(|| "–".to_string(), |d| f(d.shares.share(1), 2))
    )?;
    writeln!(r)?;
    let windows = ["window:adaptive", "window:5", WINDOW_DERIVED];
    let ranges = ["fixed:1", "adaptive"];
    let runs = |names: &[&str]| names.iter().any(|n| present.contains(n));
    if !runs(&ranges) || !runs(&windows) {
        writeln!(
            r,
            "The study does not run both a range and a window policy, so the two forms are not \
             compared here (the default policies include `fixed:1`, `adaptive`, `window:5` \
             and `window:adaptive`)."
        )?;
        writeln!(r)?;
        return Ok(());
    }
    writeln!(
        r,
        "| policy | cs reduction against `none`, all ω [95 %] | safety waits per run |"
    )?;
    writeln!(r, "|---|---:|---:|")?;
    for name in &present {
        writeln!(
            r,
            "| `{name}` | {} | {} |",
            factor_text(factor(name)),
            f(waits(name), 2)
        )?;
    }
    writeln!(r)?;
    let bounds = |name: &str| factor(name).and_then(|x| x.bounds);
    let best_range = ranges
        .iter()
        .filter_map(|n| Some((*n, bounds(n)?)))
        .max_by(|a, b| a.1.high.total_cmp(&b.1.high));
    let better: Vec<&str> = windows
        .iter()
        .copied()
        .filter(|w| {
            let (Some(wb), Some((_, rb))) = (bounds(w), best_range) else {
                return false;
            };
            let (Some(ww), Some(rw)) = (waits(w), best_range.and_then(|(n, _)| waits(n))) else {
                return false;
            };
            wb.low > rb.high && ww <= rw
        })
        .collect();
    match (best_range, better.is_empty()) {
        (Some((range, _)), false) => writeln!(
            r,
            "**A table by time to collision is the better form of the paper's idea in our \
             model**: {} save{} more calls than the best range policy, `{range}`, with disjoint \
             intervals, and with no more safety waits. {}",
            better
                .iter()
                .map(|w| format!("`{w}`"))
                .collect::<Vec<_>>()
                .join(", "),
            if better.len() == 1 { "s" } else { "" },
            if named(study, WINDOW_DERIVED).is_some() {
                "`window-derived` runs the window table derived above."
            } else {
                "`window-derived` (the derived window table above) is not among the study's \
                 policies; `--policies` adds it."
            }
        )?,
        (Some((range, _)), true) => writeln!(
            r,
            "No window policy of the study saves more calls than the best range policy, \
             `{range}`, with disjoint intervals and no more safety waits: the data do not say \
             that a table by time to collision is the better form here."
        )?,
        (None, _) => writeln!(
            r,
            "No range policy of the study has a reduction to compare."
        )?,
    }
    writeln!(r)?;
    Ok(())
}
