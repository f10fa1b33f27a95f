//! `rhoplan validate`: check a trace on its own.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use clap::Args;
use rhoplan::trace::{Trace, FORMAT, VERSION};
use rhoplan::validation::validate as check;

use crate::error::{CliError, CliResult};
use crate::files::{parse_json, read_bytes, utf8};
use crate::plan::{self, PlanFormat, ReadPlan};
use rhoplan::map::Position;

/// Flags of `rhoplan validate`.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// The trace file (JSON, format rhoplan-trace), or a plan file (`rhoplan solve`'s, in
    /// any of its formats, or lacam3's result file) with --map.
    #[arg(value_name = "TRACE|PLAN")]
    pub trace: PathBuf,
    /// With a plan file: its map (a plan file names its map only by file name).
    #[arg(long, value_name = "FILE")]
    pub map: Option<PathBuf>,
    /// With a plan file: the scenario it solves; its first rows must be the plan's starts and
    /// goals.
    #[arg(long, value_name = "FILE", requires = "map")]
    pub scen: Option<PathBuf>,
    /// Also print a bound on the sum of costs from the trace's maps alone.
    ///
    /// With a valid trace of one task per robot: each robot's earliest arrival had it been
    /// alone and known every change in advance, summed, beside the run's sum of costs (a bound
    /// on the sum of costs of any plan that met the same maps).
    #[arg(long)]
    pub bound: bool,
}

/// Read and parse a trace file; malformed JSON is an input error naming line and column, and
/// another kind of file (a metrics file, a map, …) is named as such.
pub fn read_trace(path: &Path) -> CliResult<Trace> {
    let bytes = read_bytes(path)?;
    if let Some(kind) = kind_of(&bytes) {
        return Err(CliError::input(anyhow!(
            "{}: this is {kind}, not a trace (rhoplan run --trace FILE writes one)",
            path.display()
        )));
    }
    parse_json(path, &utf8(path, bytes)?, "a valid trace")
}

/// What a file other than a trace is, from its contents: the files rhoplan writes or reads
/// (a metrics file, a per-step CSV, a study's files, a config, a map, a scenario, an HTML
/// replay, a picture); `None` for a trace or anything else (then the trace's own errors say
/// what is wrong).
pub fn kind_of(bytes: &[u8]) -> Option<&'static str> {
    let magic: [(&[u8], &str); 3] = [
        (b"\x89PNG", "a PNG picture (rhoplan render)"),
        (b"GIF8", "a GIF animation (rhoplan render)"),
        (b"%PDF", "a PDF document"),
    ];
    if let Some((_, kind)) = magic.iter().find(|(m, _)| bytes.starts_with(m)) {
        return Some(kind);
    }
    let text = std::str::from_utf8(bytes)
        .ok()?
        .trim_start_matches('\u{feff}');
    let start = text.trim_start();
    let first = start.lines().next().unwrap_or("").trim();
    if let Some(format) = crate::plan::format_of(text) {
        return Some(match format {
            PlanFormat::Lacam => {
                "a plan in lacam3's format (rhoplan validate PLAN --map MAP checks it)"
            }
            PlanFormat::Json => {
                "a JSON plan of rhoplan solve (rhoplan validate PLAN --map MAP checks it)"
            }
            PlanFormat::Csv => {
                "a CSV plan of rhoplan solve (rhoplan validate PLAN --map MAP checks it)"
            }
        });
    }
    if start.starts_with('{') {
        let json = serde_json::from_str::<serde_json::Value>(start).ok();
        let format = json
            .as_ref()
            .and_then(|v| v.get("format"))
            .and_then(|f| f.as_str());
        return match format {
            Some("rhoplan-metrics") => Some("a metrics file (rhoplan run --metrics)"),
            Some("rhoplan-paper-study") => Some("a study's settings (study.json of rhoplan paper)"),
            Some(_) => None,
            None => {
                // JSON lines: a study's runs or timings.
                let line = serde_json::from_str::<serde_json::Value>(first).ok()?;
                let has = |k: &str| line.get(k).is_some();
                if has("stage") && has("metrics") {
                    Some("a study's runs (runs.jsonl of rhoplan paper)")
                } else if has("stage") && has("total_seconds") {
                    Some("a study's timings (timings.jsonl of rhoplan paper)")
                } else {
                    None
                }
            }
        };
    }
    let lower = start.to_ascii_lowercase();
    if lower.starts_with("<!doctype html") || lower.starts_with("<html") {
        return Some("an HTML page (rhoplan view writes the replay)");
    }
    if lower.starts_with("<svg") || (lower.starts_with("<?xml") && lower.contains("<svg")) {
        return Some("an SVG picture (rhoplan render)");
    }
    if first.starts_with("type ") && start.lines().any(|l| l.trim() == "map") {
        return Some("a MovingAI map (.map)");
    }
    if first.starts_with("version ") {
        return Some("a MovingAI scenario (.scen)");
    }
    if first.starts_with("t,changed_obstacles,") {
        return Some("a per-step CSV (rhoplan run --per-step)");
    }
    if first.starts_with('#') || first.starts_with('[') && first.ends_with(']') {
        let table = toml::from_str::<toml::Table>(start).ok()?;
        if table.contains_key("simulation") || table.contains_key("map") {
            return Some("a config file (rhoplan run --config)");
        }
        return None;
    }
    let csv_header = first.contains(',')
        && first
            .split(',')
            .all(|c| !c.is_empty() && c.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_'));
    if csv_header {
        return Some("a CSV table (of rhoplan paper or run --per-step)");
    }
    let grid = !start.is_empty()
        && start.lines().all(|l| {
            l.trim()
                .chars()
                .all(|c| matches!(c, '.' | '@' | '#' | 'T' | 'O'))
        });
    if grid {
        return Some("a plain text grid map");
    }
    None
}

/// Run `rhoplan validate`: exit 0 when valid, 1 with the violations listed when not.
pub fn validate(args: ValidateArgs) -> CliResult {
    let bytes = read_bytes(&args.trace)?;
    let plan = std::str::from_utf8(&bytes).ok().and_then(plan::format_of);
    if let Some(format) = plan {
        let text = utf8(&args.trace, bytes)?;
        return validate_plan(&args, &text, format);
    }
    for (flag, given) in [
        ("--map", args.map.is_some()),
        ("--scen", args.scen.is_some()),
    ] {
        if given {
            errln!("warning: {flag} has no effect with a trace (it holds its own map)")?;
        }
    }
    let trace = read_trace(&args.trace)?;
    // Another format or version is not a trace this build can judge: an input error.
    if trace.format != FORMAT {
        return Err(CliError::input(anyhow!(
            "{}: not a rhoplan trace: format {:?}, expected {FORMAT:?}",
            args.trace.display(),
            trace.format
        )));
    }
    if trace.version != VERSION {
        return Err(CliError::input(anyhow!(
            "{}: trace version {} is not supported (this build reads version {VERSION})",
            args.trace.display(),
            trace.version
        )));
    }
    let report = check(&trace);
    if report.is_valid() {
        outln!("{}: {report}", args.trace.display())?;
        if args.bound {
            print_bound(&trace)?;
        }
        Ok(())
    } else {
        Err(CliError::failure(anyhow!(
            "{}: invalid trace\n{report}",
            args.trace.display()
        )))
    }
}

/// The `--bound` lines of a valid trace: the earliest arrivals of its robots alone on its maps
/// beside the run's own arrivals.
fn print_bound(trace: &Trace) -> CliResult {
    let Some(bound) = rhoplan::validation::arrival_bound(trace) else {
        errln!("warning: --bound has no effect on a trace of lifelong tasks (targets change)")?;
        return Ok(());
    };
    let n = bound.earliest.len();
    let reachable = bound.earliest.iter().filter(|e| e.is_some()).count();
    let (alone, run, both) = bound.sums();
    let ratio = if alone > 0 {
        format!("{:.3}", run as f64 / alone as f64)
    } else {
        "—".to_string()
    };
    outln!(
        "  bound: alone on these maps and knowing every change, {reachable} of {n} robots reach \
         their targets within {} steps",
        trace.steps.len()
    )?;
    outln!(
        "  bound: sum of earliest arrivals {alone} over the {both} robots the run brings home \
         too; the run's sum of costs {run} ({ratio} × the bound)"
    )?;
    Ok(())
}

/// Check a plan file of `format` against its map (and scenario): the validator's rules on the
/// plan as a trace on a map that stands still, and the file's own claims (solved: every agent
/// on its goal at the end; its sum of costs and makespan).
fn validate_plan(args: &ValidateArgs, text: &str, format: PlanFormat) -> CliResult {
    let name = args.trace.display();
    let Some(map) = &args.map else {
        return Err(CliError::input(anyhow!(
            "{name} is a plan file ({} format): give its map with --map FILE",
            format.name()
        )));
    };
    let read =
        plan::read_plan(text, format).map_err(|e| CliError::input(anyhow!("{name}: {e:#}")))?;
    let grid = crate::settings::read_map(map, rhoplan::map::DEFAULT_MAX_CELLS)?;
    let ReadPlan {
        summary,
        goals,
        configurations,
    } = read;
    let Some(starts) = configurations.first() else {
        return Err(CliError::input(anyhow!(
            "{name}: the plan has no time step"
        )));
    };
    let n = starts.len();
    let last = configurations.last().unwrap_or(starts);
    let goals = goals.unwrap_or_else(|| last.clone());
    let mut problems = Vec::new();
    if goals.len() != n {
        problems.push(format!("{} goals for {n} agents", goals.len()));
    }
    if let Some(scen) = &args.scen {
        let rows = crate::settings::read_scen(scen, &grid, map)?;
        if rows.len() < n {
            problems.push(format!(
                "{n} agents but {} has {} rows",
                scen.display(),
                rows.len()
            ));
        }
        for (k, ((s, g), row)) in starts.iter().zip(&goals).zip(&rows).enumerate() {
            if (*s, *g) != *row {
                problems.push(format!(
                    "agent {k}: start {s} and goal {g}, but row {k} of {} has {} and {}",
                    scen.display(),
                    row.0,
                    row.1
                ));
            }
        }
    }
    let xy = |p: &Position| [p.x, p.y];
    let plan: Vec<Vec<[u32; 2]>> = configurations
        .iter()
        .map(|c| c.iter().map(xy).collect())
        .collect();
    let targets: Vec<[u32; 2]> = goals.iter().map(xy).collect();
    let trace = rhoplan::solve::plan_trace(&grid, &plan, &targets);
    let report = check(&trace);
    let home = last.len() == goals.len() && last.iter().zip(&goals).all(|(a, b)| a == b);
    let makespan = configurations.len() - 1;
    // (With as many goals as agents: else the count is a problem already.)
    let soc = if goals.len() == n {
        rhoplan::solve::plan_costs(&configurations, &goals).0
    } else {
        0
    };
    if let Some(s) = &summary {
        if s.solved && !home {
            let k = (0..n).find(|&k| last.get(k) != goals.get(k)).unwrap_or(0);
            problems.push(format!(
                "it says solved, but agent {k} ends on {} and its goal is {}",
                last[k],
                goals.get(k).copied().unwrap_or(last[k])
            ));
        }
        if s.solved && s.soc != soc {
            problems.push(format!(
                "soc={} but the plan's sum of costs is {soc}",
                s.soc
            ));
        }
        if s.solved && s.makespan as usize != makespan {
            problems.push(format!(
                "makespan={} but the plan has {makespan} steps",
                s.makespan
            ));
        }
    }
    if report.is_valid() && problems.is_empty() {
        let solved = if home {
            "solved"
        } else {
            "not solved (agents off their goals)"
        };
        outln!("{name}: {report}; {solved}, sum of costs {soc}, makespan {makespan}")?;
        if args.bound {
            print_bound(&trace)?;
        }
        return Ok(());
    }
    let mut lines: Vec<String> = problems;
    if !report.is_valid() {
        lines.push(report.to_string());
    }
    Err(CliError::failure(anyhow!(
        "{name}: invalid plan\n{}",
        lines.join("\n")
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_files_rhoplan_writes_are_told_apart() {
        let cases: [(&[u8], Option<&str>); 12] = [
            (
                br#"{"format": "rhoplan-metrics", "version": 1, "config": {}}"#,
                Some("metrics"),
            ),
            (br#"{"format": "rhoplan-trace", "version": 1}"#, None),
            (
                br#"{"format": "rhoplan-paper-study", "version": 1}"#,
                Some("study.json"),
            ),
            (
                b"{\"stage\":1,\"metrics\":{}}\n{\"stage\":2}\n",
                Some("runs.jsonl"),
            ),
            (b"t,changed_obstacles,omega_hat\n1,2,3\n", Some("per-step")),
            (b"omega,policy,runs\n5,none,3\n", Some("CSV")),
            (b"[simulation]\nrobots = 3\n", Some("config")),
            (
                b"type octile\nheight 1\nwidth 2\nmap\n..\n",
                Some("MovingAI map"),
            ),
            (
                b"version 1\n0\tm.map\t2\t1\t0\t0\t1\t0\t1\n",
                Some("scenario"),
            ),
            (b"<!DOCTYPE html>\n<html>", Some("HTML")),
            (b"\x89PNG\r\n", Some("PNG")),
            (b"{\"format\": \"rhoplan-trace\", \"version\": 1, ", None),
        ];
        for (bytes, kind) in cases {
            let got = kind_of(bytes);
            match kind {
                Some(k) => assert!(
                    got.is_some_and(|g| g.contains(k)),
                    "{:?}: {got:?}",
                    String::from_utf8_lossy(bytes)
                ),
                None => assert_eq!(got, None, "{:?}", String::from_utf8_lossy(bytes)),
            }
        }
    }
}
