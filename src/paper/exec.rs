//! Running a batch of the study's runs in parallel (rayon, a local thread pool), each
//! finished run appended to the logs at once, with progress on stderr: a bar (indicatif) on a
//! terminal, a plain line every tenth of the batch otherwise, nothing with `--quiet`.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressDrawTarget};
use rayon::prelude::*;
use rhoplan::experiments::{RunKey, SimulateError, Study, Tables};

use super::store::{Line, RunLog, TimingRecord};
use crate::error::{CliError, CliResult};

/// The seed of the order in which a batch's runs are handed out (any fixed value).
const ORDER_SEED: u64 = 0x5eed;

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
        let progress = Progress::new(label, keys.len() as u64, self.quiet)?;
        let lines = Mutex::new(Vec::with_capacity(keys.len()));
        // In a seeded random order: every stretch of finished runs is then a fair sample of
        // the batch, so the rate and the time left read from it are not biased by the list's
        // order (its cheap low rates came first, and the time left was read 6× too low). The
        // files do not depend on the order: the logs are rewritten sorted at the end.
        let mut order: Vec<&RunKey> = keys.iter().collect();
        {
            use rand::seq::SliceRandom;
            use rand::SeedableRng;
            order.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(ORDER_SEED));
        }
        self.pool.install(|| {
            order.par_iter().try_for_each(|&key| -> CliResult {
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
                    motion: record.motion,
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
                progress.inc()?;
                let n = self.finished.fetch_add(1, Ordering::SeqCst) + 1;
                if self.stop_after.is_some_and(|s| n >= s) {
                    self.stopped.store(true, Ordering::SeqCst);
                }
                Ok(())
            })
        })?;
        progress.finish()?;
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

/// A progress bar of `total` runs drawn to `target`. indicatif ignores a failed draw (a
/// closed or full terminal), so the bar never ends the command; the test below holds it to
/// that.
fn bar(label: &str, total: u64, target: ProgressDrawTarget) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(total), target);
    bar.set_style(crate::output::bar_style(
        "{prefix:>8} [{bar:30}] {pos}/{len} runs, {rate}, {elapsed} gone, about {eta} left",
        "runs",
    ));
    bar.set_prefix(label.to_string());
    bar.enable_steady_tick(Duration::from_millis(200));
    bar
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
    fn new(label: &str, total: u64, quiet: bool) -> CliResult<Progress> {
        if quiet {
            return Ok(Progress::Quiet);
        }
        if std::io::stderr().is_terminal() {
            let bar = bar(label, total, ProgressDrawTarget::stderr());
            Ok(Progress::Bar(bar))
        } else {
            errln!("{label}: {total} runs")?;
            Ok(Progress::Lines {
                label: label.to_string(),
                total,
                done: AtomicU64::new(0),
                started: Instant::now(),
            })
        }
    }

    fn inc(&self) -> CliResult {
        match self {
            Progress::Quiet => Ok(()),
            Progress::Bar(bar) => {
                bar.inc(1);
                Ok(())
            }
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
                    errln!(
                        "{label}: {n}/{total} runs ({} %), {rate:.0} runs/s, about {left:.0} s left",
                        n * 100 / total
                    )?;
                }
                Ok(())
            }
        }
    }

    fn finish(&self) -> CliResult {
        match self {
            Progress::Quiet => Ok(()),
            Progress::Bar(bar) => {
                bar.finish();
                Ok(())
            }
            Progress::Lines {
                label,
                done,
                started,
                ..
            } => {
                errln!(
                    "{label}: {} runs in {:.1} s",
                    done.load(Ordering::SeqCst),
                    started.elapsed().as_secs_f64()
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A terminal every write to which fails with `error`.
    #[derive(Debug)]
    struct Broken(std::io::ErrorKind);

    impl indicatif::TermLike for Broken {
        fn width(&self) -> u16 {
            80
        }
        fn move_cursor_up(&self, _: usize) -> std::io::Result<()> {
            Err(self.0.into())
        }
        fn move_cursor_down(&self, _: usize) -> std::io::Result<()> {
            Err(self.0.into())
        }
        fn move_cursor_right(&self, _: usize) -> std::io::Result<()> {
            Err(self.0.into())
        }
        fn move_cursor_left(&self, _: usize) -> std::io::Result<()> {
            Err(self.0.into())
        }
        fn write_line(&self, _: &str) -> std::io::Result<()> {
            Err(self.0.into())
        }
        fn write_str(&self, _: &str) -> std::io::Result<()> {
            Err(self.0.into())
        }
        fn clear_line(&self) -> std::io::Result<()> {
            Err(self.0.into())
        }
        fn flush(&self) -> std::io::Result<()> {
            Err(self.0.into())
        }
    }

    #[test]
    fn a_bar_on_a_closed_or_full_terminal_does_not_panic() {
        for kind in [
            std::io::ErrorKind::BrokenPipe,
            std::io::ErrorKind::StorageFull,
        ] {
            let bar = bar(
                "stage 1",
                50,
                ProgressDrawTarget::term_like(Box::new(Broken(kind))),
            );
            for _ in 0..50 {
                bar.inc(1);
                bar.tick();
            }
            bar.finish();
            assert!(bar.is_finished());
        }
    }
}
