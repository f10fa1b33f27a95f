//! The study's folder: `study.json` (the settings), `runs.jsonl` (one line per finished run)
//! and `timings.jsonl` (their timings, kept apart: not deterministic).
//!
//! `runs.jsonl` and `timings.jsonl` are the two files appended to while the study runs, a
//! line per finished run, flushed at once, so that a killed study can be continued
//! (`--resume`); at the end both are rewritten atomically in the canonical order. Every other
//! file is written atomically (temporary file, then rename).

use std::collections::{HashMap, HashSet};
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{anyhow, Context};
use rhoplan::experiments::{RunKey, RunRecord, Shard, Stage, Study};
use rhoplan::metrics::Timings;
use serde::{Deserialize, Serialize};

use crate::error::{CliError, CliResult};
use crate::files::{check_output, read_text, remove_stale_temps_in, write_atomic};

/// The settings file.
pub const STUDY: &str = "study.json";
/// The runs file.
pub const RUNS: &str = "runs.jsonl";
/// The timings file.
pub const TIMINGS: &str = "timings.jsonl";

/// A finished run: its key, its line in `runs.jsonl` (kept as written, so that rewriting the
/// file reproduces it byte for byte) and the parsed record.
#[derive(Debug, Clone)]
pub struct Line {
    /// The run.
    pub key: RunKey,
    /// Its line, without the newline.
    pub text: String,
    /// The record the line holds.
    pub record: RunRecord,
    /// Its line in `timings.jsonl`, if known.
    pub timing: Option<String>,
}

/// `study.json`.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyFile {
    format: String,
    version: u32,
    study: Study,
    /// The shard this folder holds (`null`: the whole study).
    shard: Option<Shard>,
}

const FORMAT: &str = "rhoplan-paper-study";
const VERSION: u32 = 1;

/// A line of `timings.jsonl`: the run and its timings.
#[derive(Debug, Serialize, Deserialize)]
pub struct TimingRecord {
    /// 1 or 2.
    pub stage: u8,
    /// The policy (`null` in stage 1).
    pub policy: Option<String>,
    /// The motion layer, as in the run's record (only when the study compares layers).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion: Option<rhoplan::motion::Motion>,
    /// ω.
    pub omega: f64,
    /// Simulation number.
    pub sim: u32,
    /// The timings, in seconds.
    #[serde(flatten)]
    pub timings: Timings,
}

/// Make sure `out` is a folder (created if missing), and remove the stale temporary files a
/// killed study left there (see `files::remove_stale_temps_in`).
pub fn prepare_dir(out: &Path) -> CliResult {
    if out.exists() && !out.is_dir() {
        return Err(CliError::input(anyhow!(
            "--out {}: not a folder",
            out.display()
        )));
    }
    // A folder that cannot be made or written is the user's to fix: an input error (exit 2),
    // found before any run.
    std::fs::create_dir_all(out)
        .with_context(|| format!("--out {}: cannot create the folder", out.display()))
        .map_err(CliError::input)?;
    check_output(&out.join(STUDY))?;
    let names: Vec<&str> = [STUDY, RUNS, TIMINGS]
        .into_iter()
        .chain(RESULTS)
        .chain(TOP_RESULTS)
        .collect();
    remove_stale_temps_in(out, &names);
    Ok(())
}

fn write_study(out: &Path, study: &Study, shard: Option<Shard>) -> CliResult {
    let file = StudyFile {
        format: FORMAT.into(),
        version: VERSION,
        study: study.clone(),
        shard,
    };
    write_atomic(&out.join(STUDY), |w| {
        serde_json::to_writer_pretty(&mut *w, &file)?;
        writeln!(w)?;
        Ok(())
    })
}

fn read_study(dir: &Path) -> CliResult<StudyFile> {
    let path = dir.join(STUDY);
    if !path.is_file() {
        return Err(CliError::input(anyhow!(
            "{}: no {STUDY} (not a result folder of rhoplan paper)",
            dir.display()
        )));
    }
    let text = read_text(&path)?;
    let file: StudyFile = serde_json::from_str(&text)
        .map_err(|e| CliError::input(anyhow!("{}: {e}", path.display())))?;
    if file.format != FORMAT || file.version != VERSION {
        return Err(CliError::input(anyhow!(
            "{}: format {} version {}, expected {FORMAT} version {VERSION}",
            path.display(),
            file.format,
            file.version
        )));
    }
    file.study
        .validate()
        .map_err(|e| CliError::input(anyhow!("{}: {e}", path.display())))?;
    Ok(file)
}

/// The settings where two studies differ (for messages).
fn differences(a: &Study, b: &Study) -> String {
    let (Ok(serde_json::Value::Object(a)), Ok(serde_json::Value::Object(b))) =
        (serde_json::to_value(a), serde_json::to_value(b))
    else {
        return "their settings".into();
    };
    let keys: Vec<&str> = a
        .iter()
        .filter(|(k, v)| b.get(*k) != Some(v))
        .map(|(k, _)| k.as_str())
        .collect();
    if keys.is_empty() {
        "their settings".into()
    } else {
        keys.join(", ")
    }
}

/// The files a finished study writes besides the three above (removed when a fresh study
/// starts in the folder, so that no result of an earlier study stays beside new runs).
pub const RESULTS: [&str; 26] = [
    "stage1.csv",
    "stage1-ranks.csv",
    "stage1-ttc.csv",
    "stage1-crowding.csv",
    "stage1-window.csv",
    "stage2.csv",
    "stage2-paired.csv",
    "reductions.csv",
    "empirical.csv",
    "motions.csv",
    "ablation.csv",
    "table2.csv",
    "table2.md",
    "report.md",
    "fig4.svg",
    "fig4.png",
    "fig4c.svg",
    "fig4c.png",
    "fig5.svg",
    "fig5.png",
    "fig6.svg",
    "fig6.png",
    "fig6-cf.svg",
    "fig6-cf.png",
    "fig6-paired.svg",
    "fig6-paired.png",
];

/// The files a study with `--radius-sweep` or `--ablation` writes beside its sub-studies'
/// folders.
pub const TOP_RESULTS: [&str; 4] = [
    "radius-sweep.csv",
    "radius-sweep.svg",
    "radius-sweep.png",
    "ablation.csv",
];

/// Every file a study writes in its folder `out`.
pub fn study_files(out: &Path) -> Vec<PathBuf> {
    [STUDY, RUNS, TIMINGS]
        .into_iter()
        .chain(RESULTS)
        .map(|name| out.join(name))
        .collect()
}

/// Start a fresh study in `out`: remove an earlier study's results, write `study.json`, and
/// empty `runs.jsonl` and `timings.jsonl` (an earlier study's runs there are replaced).
pub fn start(out: &Path, study: &Study, shard: Option<Shard>) -> CliResult {
    for name in RESULTS {
        let path = out.join(name);
        if path.is_file() {
            std::fs::remove_file(&path)
                .with_context(|| format!("cannot remove {}", path.display()))
                .map_err(CliError::failure)?;
        }
    }
    write_study(out, study, shard)?;
    rewrite(out, &[])
}

/// Write `runs.jsonl` and `timings.jsonl` atomically with these lines, in their order.
pub fn rewrite(out: &Path, lines: &[Line]) -> CliResult {
    write_atomic(&out.join(RUNS), |w| {
        for l in lines {
            w.write_all(l.text.as_bytes())?;
            w.write_all(b"\n")?;
        }
        Ok(())
    })?;
    write_atomic(&out.join(TIMINGS), |w| {
        for t in lines.iter().filter_map(|l| l.timing.as_ref()) {
            w.write_all(t.as_bytes())?;
            w.write_all(b"\n")?;
        }
        Ok(())
    })
}

/// Read a `runs.jsonl`. A last line that does not parse is torn (the study was killed while
/// writing it): with `lenient` it is dropped, otherwise it is an error. Every other line must
/// be a run of `study`; a run twice is accepted only as the same line.
fn read_runs(path: &Path, study: &Study, lenient: bool) -> CliResult<Vec<Line>> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let bytes = std::fs::read(path)
        .with_context(|| format!("cannot read {}", path.display()))
        .map_err(CliError::input)?;
    let text = String::from_utf8_lossy(&bytes);
    let raw: Vec<&str> = text.split('\n').collect();
    let last = raw.iter().rposition(|l| !l.trim().is_empty());
    let mut lines: Vec<Line> = Vec::new();
    let mut seen: HashMap<RunKey, usize> = HashMap::new();
    for (i, l) in raw.iter().enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        let at = || format!("{}:{}", path.display(), i + 1);
        let record: RunRecord = match serde_json::from_str(l) {
            Ok(r) => r,
            Err(e) if Some(i) == last && lenient => {
                let _ = e;
                continue;
            }
            Err(e) if Some(i) == last => {
                return Err(CliError::input(anyhow!(
                    "{}: torn last line ({e}): the study did not finish; continue it with \
                     rhoplan paper --resume",
                    at()
                )))
            }
            Err(e) => {
                return Err(CliError::input(anyhow!(
                    "{}: not a run record ({e}); delete the line or start afresh without --resume",
                    at()
                )))
            }
        };
        let key = study
            .key_of(&record)
            .map_err(|e| CliError::input(anyhow!("{}: {e}", at())))?;
        if let Some(&j) = seen.get(&key) {
            if lines[j].text != *l {
                return Err(CliError::input(anyhow!(
                    "{}: the same run as an earlier line, with different results",
                    at()
                )));
            }
            continue;
        }
        seen.insert(key, lines.len());
        lines.push(Line {
            key,
            text: (*l).to_string(),
            record,
            timing: None,
        });
    }
    Ok(lines)
}

/// Read `timings.jsonl` leniently (timings are informative): lines that do not parse are
/// dropped.
fn read_timings(path: &Path) -> Vec<String> {
    std::fs::read(path)
        .map(|b| {
            String::from_utf8_lossy(&b)
                .split('\n')
                .filter(|l| serde_json::from_str::<TimingRecord>(l).is_ok())
                .map(str::to_string)
                .collect()
        })
        .unwrap_or_default()
}

/// Give each run without one its timing line from `timings` (the first for its run).
fn attach_timings(study: &Study, lines: &mut [Line], timings: Vec<String>) {
    let mut by_key: HashMap<RunKey, String> = HashMap::new();
    for t in timings {
        let Ok(r) = serde_json::from_str::<TimingRecord>(&t) else {
            continue;
        };
        if let Ok(key) = study.locate(r.stage, r.policy.as_deref(), r.motion, r.omega, r.sim) {
            by_key.entry(key).or_insert(t);
        }
    }
    for l in lines.iter_mut().filter(|l| l.timing.is_none()) {
        l.timing = by_key.remove(&l.key);
    }
}

/// Continue the study in `out`: check that `study.json` holds the same study and shard, read
/// the finished runs (dropping a torn last line, and a run without its timing line, to run
/// again), and rewrite the two logs with them. A folder
/// without `study.json` and without runs starts afresh.
pub fn resume(out: &Path, study: &Study, shard: Option<Shard>) -> CliResult<Vec<Line>> {
    let runs = out.join(RUNS);
    if !out.join(STUDY).exists() {
        let has_runs = std::fs::metadata(&runs).is_ok_and(|m| m.len() > 0);
        if has_runs {
            return Err(CliError::input(anyhow!(
                "{}: {RUNS} without {STUDY}: cannot check its settings; start afresh without \
                 --resume",
                out.display()
            )));
        }
        start(out, study, shard)?;
        return Ok(Vec::new());
    }
    let file = read_study(out)?;
    if !file.study.same_as(study) {
        return Err(CliError::input(anyhow!(
            "{} holds a different study (it differs in {}): use another --out, or drop \
             --resume to replace it",
            out.display(),
            differences(&file.study, study)
        )));
    }
    if file.shard != shard {
        let name = |s: Option<Shard>| {
            s.map_or_else(|| "the whole study".to_string(), |s| format!("shard {s}"))
        };
        return Err(CliError::input(anyhow!(
            "{} holds {}, not {}",
            out.display(),
            name(file.shard),
            name(shard)
        )));
    }
    let mut lines = read_runs(&runs, study, true)?;
    lines.sort_by_key(|l| l.key);
    attach_timings(study, &mut lines, read_timings(&out.join(TIMINGS)));
    // A run whose timing line was lost (a kill between its two appends) runs again: its
    // record is deterministic, so the study's files come out the same, now with its timing.
    lines.retain(|l| l.timing.is_some());
    rewrite(out, &lines)?;
    Ok(lines)
}

/// Read the shards' folders for `merge`: one study, its runs and timings. Every folder must
/// hold the same study, and together every run but those that wait for a table made of other
/// runs (the derived and empirical tables' runs, which `merge` runs).
pub fn gather(dirs: &[PathBuf]) -> CliResult<(Study, Vec<Line>)> {
    let mut study: Option<(Study, &Path)> = None;
    let mut shards = Vec::new();
    let mut lines: Vec<Line> = Vec::new();
    for dir in dirs {
        if !dir.is_dir() {
            return Err(CliError::input(anyhow!(
                "{}: no such folder",
                dir.display()
            )));
        }
        let file = read_study(dir)?;
        match &study {
            None => study = Some((file.study.clone(), dir)),
            Some((s, first)) if !s.same_as(&file.study) => {
                return Err(CliError::input(anyhow!(
                    "{} and {} hold different studies (they differ in {})",
                    first.display(),
                    dir.display(),
                    differences(s, &file.study)
                )))
            }
            Some(_) => {}
        }
        shards.push(
            file.shard
                .map_or_else(|| "whole".to_string(), |s| s.to_string()),
        );
        let s = &study.as_ref().map_or(&file.study, |s| &s.0).clone();
        let mut read = read_runs(&dir.join(RUNS), s, false)?;
        attach_timings(s, &mut read, read_timings(&dir.join(TIMINGS)));
        lines.extend(read);
    }
    let Some((study, _)) = study else {
        return Err(CliError::input(anyhow!("no folder to merge")));
    };
    // One line per run; the same run in two folders must be the same line.
    lines.sort_by_key(|l| l.key);
    let mut unique: Vec<Line> = Vec::with_capacity(lines.len());
    for l in lines {
        match unique.last() {
            Some(u) if u.key == l.key => {
                if u.text != l.text {
                    return Err(CliError::input(anyhow!(
                        "two folders hold the run (stage {}, ω {}, sim {}) with different results",
                        l.record.stage,
                        l.record.omega,
                        l.record.sim
                    )));
                }
            }
            _ => unique.push(l),
        }
    }
    let have: HashSet<RunKey> = unique.iter().map(|l| l.key).collect();
    let missing: Vec<RunKey> = study
        .runs()
        .into_iter()
        .filter(|k| !study.needs_table(k) && !have.contains(k))
        .collect();
    if let Some(first) = missing.first() {
        let mut policy = study.policy_name(first).unwrap_or_else(|| "-".into());
        if let Some(m) = study.record_motion(first) {
            policy = format!("{policy}, motion {}", m.name());
        }
        return Err(CliError::input(anyhow!(
            "{} runs are missing (the first: stage {}, policy {policy}, ω {}, sim {}); the \
             folders hold shards {}: are all shards given and finished?",
            missing.len(),
            if first.stage == Stage::Research { 1 } else { 2 },
            study.omega(first),
            first.sim,
            shards.join(", ")
        )));
    }
    Ok((study, unique))
}

/// The two logs, open for appending while the study runs.
pub struct RunLog {
    files: Mutex<(File, File)>,
}

impl RunLog {
    /// Open `runs.jsonl` and `timings.jsonl` of `out` for appending.
    pub fn append(out: &Path) -> CliResult<RunLog> {
        let open = |name: &str| {
            let path = out.join(name);
            OpenOptions::new()
                .create(true)
                .append(true)
                .open(&path)
                .with_context(|| format!("cannot open {}", path.display()))
                .map_err(CliError::failure)
        };
        Ok(RunLog {
            files: Mutex::new((open(RUNS)?, open(TIMINGS)?)),
        })
    }

    /// Append a run's line and its timing line, each as one write, flushed.
    pub fn write(&self, run: &str, timing: &str) -> CliResult {
        let mut files = self
            .files
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let mut line = String::with_capacity(run.len() + 1);
        line.push_str(run);
        line.push('\n');
        files
            .0
            .write_all(line.as_bytes())
            .and_then(|()| files.0.flush())
            .context("cannot append to runs.jsonl")
            .map_err(CliError::failure)?;
        let mut line = String::with_capacity(timing.len() + 1);
        line.push_str(timing);
        line.push('\n');
        files
            .1
            .write_all(line.as_bytes())
            .and_then(|()| files.1.flush())
            .context("cannot append to timings.jsonl")
            .map_err(CliError::failure)
    }
}
