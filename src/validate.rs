//! `rhoplan validate`: check a trace on its own.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use clap::Args;
use rhoplan::trace::{Trace, FORMAT, VERSION};
use rhoplan::validation::validate as check;

use crate::error::{CliError, CliResult};
use crate::files::{read_bytes, utf8};

/// Flags of `rhoplan validate`.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// The trace file (JSON, format rhoplan-trace).
    pub trace: PathBuf,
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
    let text = utf8(path, bytes)?;
    serde_json::from_str(&text).map_err(|e| {
        CliError::input(anyhow!(
            "{}:{}:{}: not a valid trace: {e}",
            path.display(),
            e.line(),
            e.column()
        ))
    })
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
        Ok(())
    } else {
        Err(CliError::failure(anyhow!(
            "{}: invalid trace\n{report}",
            args.trace.display()
        )))
    }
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
