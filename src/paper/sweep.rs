//! `rhoplan paper --radius-sweep`: the study once per visibility/communication radius (each
//! into `DIR/radius-R`, a complete result folder), then `DIR/radius-sweep.csv` and the figure
//! `radius-sweep.svg`/`.png`: cs, safety waits and surprises per run against the radius, one
//! line per stage-2 policy, each value the mean over every rate and simulation of that policy
//! with its 95 % interval.

use std::path::Path;
use std::time::Instant;

use anyhow::anyhow;
use rhoplan::belief::Radius;
use rhoplan::experiments::{Interval, Stage, Study};

use crate::error::{CliError, CliResult};
use crate::settings::parse_radius;

use super::store::{self, Line};
use super::tables::num;
use super::{execute, plots, study_of, Options, PaperArgs};

/// The comma-separated radii of `--radius-sweep`, finite ones increasing, `global` last.
#[derive(Debug, Clone)]
pub struct Radii(pub Vec<Radius>);

/// Parse `--radius-sweep`: radii (cells ≥ 0, or `global`), distinct.
pub fn parse_radii(s: &str) -> Result<Radii, String> {
    let mut radii = Vec::new();
    for part in s.split(',') {
        let r = parse_radius(part)?;
        if radii.contains(&r) {
            return Err(format!("radius {} is given twice", part.trim()));
        }
        radii.push(r);
    }
    radii.sort_by(|a, b| cells(*a).total_cmp(&cells(*b)));
    Ok(Radii(radii))
}

fn cells(r: Radius) -> f64 {
    match r {
        Radius::Global => f64::INFINITY,
        Radius::Cells(v) => v,
    }
}

/// The radius as a folder name, a CSV cell and an axis label: `global` or its number.
pub fn label(r: Radius) -> String {
    r.to_string()
}

/// One point of the sweep: a radius and a policy, pooled over the rates.
#[derive(Debug, Clone)]
pub struct SweepRow {
    /// Index of the radius in the sweep.
    pub radius: usize,
    /// Index of the policy in the study's policies.
    pub policy: usize,
    /// Stage-2 runs pooled.
    pub runs: usize,
    /// cs per run.
    pub cs: Interval,
    /// Safety waits per run.
    pub safety_waits: Interval,
    /// Surprises per run.
    pub surprises: Interval,
}

impl SweepRow {
    /// The value of a plotted metric: `cs`, `safety_waits` or `surprises`.
    pub fn metric(&self, name: &str) -> Option<&Interval> {
        match name {
            "cs" => Some(&self.cs),
            "safety_waits" => Some(&self.safety_waits),
            "surprises" => Some(&self.surprises),
            _ => None,
        }
    }
}

/// The plotted metrics: column name and axis text.
pub const SWEPT: [(&str, &str); 3] = [
    ("cs", "cs per run"),
    ("safety_waits", "safety waits per run"),
    ("surprises", "surprises per run"),
];

fn rows_of(radius: usize, study: &Study, lines: &[Line]) -> Vec<SweepRow> {
    (0..study.policies.len())
        .map(|policy| {
            let runs: Vec<_> = lines
                .iter()
                .filter(|l| l.key.stage == Stage::Algorithm && l.key.policy == policy)
                .map(|l| &l.record.metrics)
                .collect();
            let of = |f: &dyn Fn(&rhoplan::metrics::RunMetrics) -> u64| {
                Interval::of(&runs.iter().map(|m| f(m) as f64).collect::<Vec<_>>())
            };
            SweepRow {
                radius,
                policy,
                runs: runs.len(),
                cs: of(&|m| m.cs),
                safety_waits: of(&|m| m.safety_waits),
                surprises: of(&|m| m.surprises),
            }
        })
        .collect()
}

/// `rhoplan paper --radius-sweep LIST`.
pub fn sweep(args: &PaperArgs, radii: &Radii) -> CliResult {
    let started = Instant::now();
    if args.visibility.is_some() && args.communication.is_some() {
        return Err(CliError::input(anyhow!(
            "--radius-sweep has nothing to sweep: --visibility and --communication are both \
             given"
        )));
    }
    // Every study is checked before any file is touched.
    let base = study_of(args)?;
    let studies: Vec<Study> = radii
        .0
        .iter()
        .map(|&r| Study {
            visibility: args.visibility.unwrap_or(r),
            communication: args.communication.unwrap_or(r),
            ..base.clone()
        })
        .collect();
    for s in &studies {
        s.validate()
            .map_err(|e| CliError::input(anyhow!("invalid setting {e}")))?;
    }
    let options = Options::paper(args);
    store::prepare_dir(&args.out)?;
    let mut rows = Vec::new();
    for (i, (study, &r)) in studies.iter().zip(&radii.0).enumerate() {
        let dir = args.out.join(format!("radius-{}", label(r)));
        store::prepare_dir(&dir)?;
        let done = if args.resume && dir.join(store::STUDY).is_file() {
            store::resume(&dir, study, None)?
        } else {
            store::start(&dir, study, None)?;
            Vec::new()
        };
        if !args.quiet {
            outln!(
                "rhoplan paper: radius {} (visibility {}, communication {})",
                label(r),
                study.visibility,
                study.communication
            )?;
        }
        let lines = execute(&dir, study, None, done, options, Instant::now())?;
        rows.extend(rows_of(i, study, &lines));
    }
    write_csv(&args.out, &studies, &radii.0, &rows)?;
    plots::write_sweep(&args.out, &base, &radii.0, &rows)?;
    if !args.quiet {
        outln!(
            "rhoplan paper: radius sweep over {} radii in {:.1} s → {}",
            radii.0.len(),
            started.elapsed().as_secs_f64(),
            args.out.join("radius-sweep.csv").display()
        )?;
    }
    Ok(())
}

fn write_csv(out: &Path, studies: &[Study], radii: &[Radius], rows: &[SweepRow]) -> CliResult {
    crate::files::write_atomic(&out.join("radius-sweep.csv"), |w| {
        let mut csv = csv::Writer::from_writer(w);
        let mut header = vec![
            "radius".to_string(),
            "visibility".into(),
            "communication".into(),
            "policy".into(),
            "runs".into(),
        ];
        for (m, _) in SWEPT {
            header.extend([format!("{m}_mean"), format!("{m}_lo"), format!("{m}_hi")]);
        }
        csv.write_record(&header)?;
        for row in rows {
            let study = &studies[row.radius];
            let mut record = vec![
                label(radii[row.radius]),
                label(study.visibility),
                label(study.communication),
                study.policies[row.policy].to_string(),
                row.runs.to_string(),
            ];
            for (m, _) in SWEPT {
                if let Some(i) = row.metric(m) {
                    record.extend([num(i.mean), num(i.low()), num(i.high())]);
                }
            }
            csv.write_record(&record)?;
        }
        csv.flush()?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radii_parse_sorted_with_global_last() {
        let r = parse_radii("global, 10,2.5,0").unwrap().0;
        assert_eq!(
            r,
            vec![
                Radius::Cells(0.0),
                Radius::Cells(2.5),
                Radius::Cells(10.0),
                Radius::Global
            ]
        );
        for bad in ["-1", "5,5", "x", "1,,2", "nan"] {
            assert!(parse_radii(bad).is_err(), "{bad}");
        }
    }
}
