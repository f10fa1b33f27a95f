//! The report's ablation section: each gap to the paper's numbers, the variant that brackets
//! the paper's value, and the one that closes most of the gap.

use super::*;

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

pub(super) fn ablation_section(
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
