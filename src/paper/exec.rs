//! Running a batch of the study's runs in parallel (rayon, a local thread pool), each
//! finished run appended to the logs at once, with progress on stderr: a bar (indicatif) on a
//! terminal, a plain line every tenth of the batch otherwise, nothing with `--quiet`.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use rayon::prelude::*;
use rhoplan::experiments::{RunKey, SimulateError, Study, Tables};

use super::store::{Line, RunLog, TimingRecord};
use crate::error::{CliError, CliResult};

/// Runs batches of runs on a thread pool.
pub struct Runner {
    pool: rayon::ThreadPool,
    quiet: bool,
    stop_after: Option<u64>,
    finished: AtomicU64,
    stopped: AtomicBool,
}

impl Runner {
    /// A runner with `threads` workers (default: one per core).
    pub fn new(threads: Option<usize>, quiet: bool, stop_after: Option<u64>) -> CliResult<Self> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.unwrap_or(0))
            .build()
            .map_err(|e| CliError::failure(anyhow!("cannot start the worker threads: {e}")))?;
        Ok(Self {
            pool,
            quiet,
            stop_after,
            finished: AtomicU64::new(0),
            stopped: AtomicBool::new(stop_after == Some(0)),
        })
    }

    /// Whether `--stop-after` stopped the study.
    pub fn stopped(&self) -> bool {
        self.stopped.load(Ordering::SeqCst)
    }

    /// Runs finished by this runner.
    pub fn finished(&self) -> u64 {
        self.finished.load(Ordering::SeqCst)
    }

    /// Run `keys` (with the ρ tables made of earlier runs), appending each finished run to `log`;
    /// returns their lines, in no particular order.
    pub fn run(
        &self,
        study: &Study,
        label: &str,
        keys: &[RunKey],
        tables: &Tables,
        log: &RunLog,
    ) -> CliResult<Vec<Line>> {
        if keys.is_empty() || self.stopped() {
            return Ok(Vec::new());
        }
        let progress = Progress::new(label, keys.len() as u64, self.quiet);
        let lines = Mutex::new(Vec::with_capacity(keys.len()));
        self.pool.install(|| {
            keys.par_iter().try_for_each(|key| -> CliResult {
                if self.stopped() {
                    return Ok(());
                }
                let (record, timings) = study
                    .simulate(key, tables)
                    .map_err(|e| run_error(study, key, e))?;
                let text = serde_json::to_string(&record).map_err(CliError::failure)?;
                let timing = serde_json::to_string(&TimingRecord {
                    stage: record.stage,
                    policy: record.policy.clone(),
                    omega: record.omega,
                    sim: record.sim,
                    timings,
                })
                .map_err(CliError::failure)?;
                log.write(&text, &timing)?;
                lines
                    .lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner)
                    .push(Line {
                        key: *key,
                        text,
                        record,
                        timing: Some(timing),
                    });
                progress.inc();
                let n = self.finished.fetch_add(1, Ordering::SeqCst) + 1;
                if self.stop_after.is_some_and(|s| n >= s) {
                    self.stopped.store(true, Ordering::SeqCst);
                }
                Ok(())
            })
        })?;
        progress.finish();
        Ok(lines
            .into_inner()
            .unwrap_or_else(std::sync::PoisonError::into_inner))
    }
}

fn run_error(study: &Study, key: &RunKey, e: SimulateError) -> CliError {
    let what = format!(
        "run (stage {}, policy {}, ω {}, sim {}, seed {})",
        key.stage.number(),
        study.policy_name(key).unwrap_or_else(|| "-".into()),
        study.omega(key),
        key.sim,
        study.seed_of(key)
    );
    match e {
        SimulateError::Scenario(e) => CliError::input(anyhow!("{what}: {e}")),
        SimulateError::Study(e) => CliError::failure(anyhow!("{what}: {e}")),
    }
}

/// Progress of a batch on stderr.
enum Progress {
    Quiet,
    Bar(ProgressBar),
    Lines {
        label: String,
        total: u64,
        done: AtomicU64,
        started: Instant,
    },
}

impl Progress {
    fn new(label: &str, total: u64, quiet: bool) -> Progress {
        if quiet {
            return Progress::Quiet;
        }
        if std::io::stderr().is_terminal() {
            let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
            let style = ProgressStyle::with_template(
                "{prefix:>8} [{bar:30}] {pos}/{len} runs, {rate}, {elapsed} gone, about {eta} left",
            )
            .map(|s| {
                s.progress_chars("=> ").with_key(
                    "rate",
                    |state: &ProgressState, w: &mut dyn std::fmt::Write| {
                        let _ = write!(w, "{:.0} runs/s", state.per_sec());
                    },
                )
            })
            .unwrap_or_else(|_| ProgressStyle::default_bar());
            bar.set_style(style);
            bar.set_prefix(label.to_string());
            bar.enable_steady_tick(Duration::from_millis(200));
            Progress::Bar(bar)
        } else {
            eprintln!("{label}: {total} runs");
            Progress::Lines {
                label: label.to_string(),
                total,
                done: AtomicU64::new(0),
                started: Instant::now(),
            }
        }
    }

    fn inc(&self) {
        match self {
            Progress::Quiet => {}
            Progress::Bar(bar) => bar.inc(1),
            Progress::Lines {
                label,
                total,
                done,
                started,
            } => {
                let n = done.fetch_add(1, Ordering::SeqCst) + 1;
                // A line at each tenth of the batch (not at its end: `finish` says that).
                if n < *total && (n * 10 / total) != ((n - 1) * 10 / total) {
                    let secs = started.elapsed().as_secs_f64();
                    let rate = n as f64 / secs.max(1e-9);
                    let left = (total - n) as f64 / rate;
                    eprintln!(
                        "{label}: {n}/{total} runs ({} %), {rate:.0} runs/s, about {left:.0} s left",
                        n * 100 / total
                    );
                }
            }
        }
    }

    fn finish(&self) {
        match self {
            Progress::Quiet => {}
            Progress::Bar(bar) => bar.finish(),
            Progress::Lines {
                label,
                done,
                started,
                ..
            } => {
                eprintln!(
                    "{label}: {} runs in {:.1} s",
                    done.load(Ordering::SeqCst),
                    started.elapsed().as_secs_f64()
                );
            }
        }
    }
}
