//! `rhoplan paper --ablation`: the study rerun once per modelling choice that may explain a gap
//! between our numbers and the paper's, each variant changing one choice and nothing else
//! (same seeds, rates and simulations), with the paper's stage-2 policies. Each variant is a
//! complete result folder `DIR/ablation/NAME`; `DIR/ablation.csv` and the report's ablation
//! section set every headline number of each variant beside the study's.

use std::path::Path;
use std::time::Instant;

use anyhow::anyhow;
use rhoplan::avoidance::YieldRule;
use rhoplan::environment::ChangeMode;
use rhoplan::experiments::{Study, StudyPolicy};
use rhoplan::range::RangeRule;

use super::report::Claims;
use super::store::{self, Line};
use super::tables::num;
use super::{execute, Options, Results};
use crate::error::{CliError, CliResult};

/// One modelling choice changed.
pub struct Variant {
    /// The folder name, `DIR/ablation/NAME`.
    pub name: &'static str,
    /// What it changes, for the report.
    pub what: &'static str,
    change: fn(&mut Study),
}

/// The variants, in the report's order.
pub const VARIANTS: [Variant; 8] = [
    Variant {
        name: "rule-either",
        what: "range rule `either`: a collision is resolved when it lies in the range of either robot (the partner's slot overdrawn)",
        change: |s| s.range_rule = RangeRule::Either,
    },
    Variant {
        name: "partner-slots-freed",
        what: "a replanning robot frees its partners' slots of its void resolutions at once",
        change: |s| s.model.free_partner_slots = true,
    },
    Variant {
        name: "robots-30",
        what: "30 robots instead of 20",
        change: |s| s.robots = 30,
    },
    Variant {
        name: "robots-40",
        what: "40 robots instead of 20 (more collisions per robot)",
        change: |s| s.robots = 40,
    },
    Variant {
        name: "change-teleport",
        what: "a changed obstacle teleports to a random free cell instead of moving to a neighbour",
        change: |s| s.model.change_mode = ChangeMode::Teleport,
    },
    Variant {
        name: "change-mixed",
        what: "a changed obstacle moves or teleports, ½ each",
        change: |s| s.model.change_mode = ChangeMode::Mixed,
    },
    Variant {
        name: "yield-priority",
        what: "the higher index yields (fixed priority) instead of the cheaper detour",
        change: |s| s.model.yield_rule = YieldRule::Priority,
    },
    Variant {
        name: "area-radius-2",
        what: "the collision area starts at radius 2 instead of 1",
        change: |s| s.model.area_radius = 2,
    },
];

/// The policies whose numbers the paper gives, in its order.
pub const PAPER_POLICIES: [&str; 5] = ["none", "fixed:1", "fixed:2", "fixed:3", "adaptive"];

/// The studies of the variants of `study`: its settings with one choice changed, and only the
/// paper's policies (those of them the study has).
///
/// # Errors
/// An input error when the study has no `none` (nothing to compare with) or a variant's
/// settings are invalid.
pub fn studies(study: &Study) -> CliResult<Vec<(&'static Variant, Study)>> {
    let policies: Vec<StudyPolicy> = PAPER_POLICIES
        .iter()
        .filter_map(|name| name.parse::<StudyPolicy>().ok())
        .filter(|p| study.policies.contains(p))
        .collect();
    if study.baseline().is_none() {
        return Err(CliError::input(anyhow!(
            "--ablation compares every policy with none: add none to --policies"
        )));
    }
    VARIANTS
        .iter()
        .map(|v| {
            // The variants measure the paper's numbers: under the study's first motion layer
            // alone.
            let mut s = Study {
                policies: policies.clone(),
                motions: Vec::new(),
                ..study.clone()
            };
            (v.change)(&mut s);
            s.validate().map_err(|e| {
                CliError::input(anyhow!("ablation variant {}: invalid setting {e}", v.name))
            })?;
            Ok((v, s))
        })
        .collect()
}

/// One line of the ablation table: a variant (or the study itself, `None`) and its numbers.
pub struct AblationRow {
    /// The variant; `None` for the study as run.
    pub variant: Option<&'static Variant>,
    /// Its headline numbers.
    pub claims: Claims,
}

/// Run every variant into `DIR/ablation/NAME` (resuming with `--resume`), then write
/// `DIR/ablation.csv`; returns the table, the study's own row first.
pub fn run(
    out: &Path,
    resume: bool,
    main: &Results,
    variants: &[(&'static Variant, Study)],
    options: Options,
) -> CliResult<Vec<AblationRow>> {
    let mut rows = vec![AblationRow {
        variant: None,
        claims: Claims::of(main),
    }];
    let root = out.join("ablation");
    store::prepare_dir(&root)?;
    for (variant, study) in variants {
        let dir = root.join(variant.name);
        store::prepare_dir(&dir)?;
        let done: Vec<Line> = if resume && dir.join(store::STUDY).is_file() {
            store::resume(&dir, study, None)?
        } else {
            store::start(&dir, study, None)?;
            Vec::new()
        };
        if !options.quiet {
            outln!(
                "rhoplan paper: ablation {} ({})",
                variant.name,
                variant.what
            )?;
        }
        let lines = execute(&dir, study, None, done, options, Instant::now())?;
        let results = Results::of(study, &lines);
        rows.push(AblationRow {
            variant: Some(variant),
            claims: Claims::of(&results),
        });
    }
    write_csv(out, &rows)?;
    Ok(rows)
}

fn write_csv(out: &Path, rows: &[AblationRow]) -> CliResult {
    crate::files::write_atomic(&out.join("ablation.csv"), |w| {
        let mut csv = csv::Writer::from_writer(w);
        let mut header = vec!["variant".to_string()];
        for (policy, band) in Claims::FACTORS {
            for part in ["", "_lo", "_hi"] {
                header.push(format!("{policy}_{}{part}", band.name()));
            }
        }
        header.extend(
            [
                "none_cs_at_5",
                "none_cs_at_5_lo",
                "none_cs_at_5_hi",
                "static_ratio",
                "static_ratio_lo",
                "static_ratio_hi",
                "collisions_per_robot_t1",
                "distinct_collisions_per_robot",
                "repeat_limit",
                "overdrawn_per_run",
                "safety_waits_per_run",
            ]
            .map(String::from),
        );
        csv.write_record(&header)?;
        for row in rows {
            let c = &row.claims;
            let mut record = vec![row.variant.map_or("study", |v| v.name).to_string()];
            for (i, _) in Claims::FACTORS.iter().enumerate() {
                let f = c.factors[i];
                record.extend([
                    num(f.and_then(|f| f.ratio)),
                    num(f.and_then(|f| f.bounds).map(|b| b.low)),
                    num(f.and_then(|f| f.bounds).map(|b| b.high)),
                ]);
            }
            record.extend([
                num(c.none_cs_at_5.and_then(|i| i.mean)),
                num(c.none_cs_at_5.and_then(|i| i.low())),
                num(c.none_cs_at_5.and_then(|i| i.high())),
                num(c.static_ratio.map(|r| r.0)),
                num(c.static_ratio.and_then(|r| r.1).map(|b| b.low)),
                num(c.static_ratio.and_then(|r| r.1).map(|b| b.high)),
                num(c.initial_per_robot.mean),
                num(c.distinct_per_robot.mean),
                num(c.repeat_limit),
                num(c.overdrawn),
                num(c.safety_waits),
            ]);
            csv.write_record(&record)?;
        }
        csv.flush()?;
        Ok(())
    })
}
