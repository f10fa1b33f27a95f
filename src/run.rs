//! `rhoplan run`: one simulation, its summary, and its output files.

use std::path::PathBuf;

use anyhow::{anyhow, Context};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rhoplan::simulation::{RunOutcome, Simulation};
use serde::Serialize;

use crate::error::{CliError, CliResult};
use crate::files::{check_output, write_atomic, Named};
use crate::settings::{load, ScenarioFlags, Setup};

/// Flags of `rhoplan run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioFlags,
    /// Write the trace (JSON, format rhoplan-trace v1) here.
    #[arg(long, value_name = "FILE", help_heading = "Output")]
    pub trace: Option<PathBuf>,
    /// Record every robot's planned remaining path in the trace (large; needs --trace or
    /// --view, which draws them).
    #[arg(long, help_heading = "Output")]
    pub record_plans: bool,
    /// Record each robot's communication group and the cells it saw at every step in the
    /// trace (with a limited --visibility; `render --fov` and the HTML replay show them).
    #[arg(long, help_heading = "Output")]
    pub record_views: bool,
    /// Write the run's totals (JSON) here.
    #[arg(long, value_name = "FILE", help_heading = "Output")]
    pub metrics: Option<PathBuf>,
    /// Write the per-step metrics (CSV) here.
    #[arg(long, value_name = "FILE", help_heading = "Output")]
    pub per_step: Option<PathBuf>,
    /// Write a self-contained HTML replay of the run here.
    #[arg(long, value_name = "FILE", help_heading = "Output")]
    pub view: Option<PathBuf>,
    /// Print nothing on success.
    #[arg(long, short, help_heading = "Output")]
    pub quiet: bool,
}

/// The metrics file: settings, totals, and timings kept apart (they differ between runs).
#[derive(Serialize)]
struct MetricsFile<'a> {
    format: &'static str,
    version: u32,
    config: &'a rhoplan::config::Settings,
    metrics: &'a rhoplan::metrics::RunMetrics,
    /// Not deterministic: left out by determinism checks.
    timings: &'a rhoplan::metrics::Timings,
}

/// Run `rhoplan run`.
pub fn run(args: RunArgs) -> CliResult {
    for out in [&args.trace, &args.metrics, &args.per_step, &args.view]
        .into_iter()
        .flatten()
    {
        check_output(out)?;
    }
    // No output over an input or over another output (checked by `load`, before the map).
    let mut outputs = Vec::new();
    for (flag, path) in [
        ("--trace", &args.trace),
        ("--metrics", &args.metrics),
        ("--per-step", &args.per_step),
        ("--view", &args.view),
    ] {
        outputs.extend(path.iter().map(|p| Named::output(flag, p)));
    }
    let Setup {
        settings: mut config,
        scenario,
        source,
        task_list,
        scen_rows,
        map_file,
    } = load(&args.scenario, &outputs)?;
    config.record_plans |= args.record_plans;
    config.record_views |= args.record_views;
    // Recording settings without a trace to record into have no effect: a warning each.
    let traced = args.trace.is_some() || args.view.is_some();
    for (on, recorded, flag, key) in [
        (
            args.record_plans,
            &mut config.record_plans,
            "--record-plans",
            "record_plans",
        ),
        (
            args.record_views,
            &mut config.record_views,
            "--record-views",
            "record_views",
        ),
    ] {
        // Without the flag, the config file turned it on.
        if *recorded && !traced {
            let what = if on {
                flag.to_string()
            } else {
                format!("`{key} = true` in the config file")
            };
            errln!(
                "warning: {what} has no effect without --trace or --view (there is no trace to \
                 record into); it is ignored"
            )?;
            *recorded = false;
        }
    }
    // The library's rule (with a global visibility every robot sees every cell).
    let resolved = config
        .resolve()
        .map_err(|e| CliError::input(anyhow!("invalid setting {e}")))?;
    if let Some(m) = resolved.moot.iter().find(|m| m.key == "record_views") {
        if config.record_views {
            errln!(
                "warning: --record-views has no effect {}; it is ignored",
                m.why
            )?;
            config.record_views = false;
        }
    }
    // The whole run is timed, its first plan included (seconds with a large joint crowd).
    let started = std::time::Instant::now();
    let progress = Progress::new(args.quiet, config.steps);
    // `resolved.config` holds no record_views with a global visibility: turning the flag off
    // above changes only the keys echoed in metrics.json.
    let mut sim = Simulation::new(&resolved.config, scenario)
        .map_err(CliError::input)?
        .with_task_list(task_list);
    if args.trace.is_some() || args.view.is_some() {
        sim = sim.with_trace();
    }
    progress.planned();
    // `Simulation::run`, step by step, to see at the end where the robots not on their
    // target stand (for the summary).
    for _ in 0..config.steps {
        sim.step();
        progress.step();
    }
    progress.finish();
    let end = EndState::of(&sim);
    let mut outcome = sim.finish();
    outcome.timings.total_seconds = started.elapsed().as_secs_f64();
    write_outputs(&args, &config, &outcome)?;
    if !args.quiet {
        let header = Header {
            source: &source,
            scen_rows,
            given_map: map_file,
            // A MovingAI map whose walls move by the defaults alone: say how to keep them still.
            default_change: map_file
                && args.scenario.config.is_none()
                && args.scenario.change_rate.is_none()
                && args.scenario.dynamic_share.is_none(),
        };
        print_summary(&config, &header, &outcome, &end)?;
        print_written(&args)?;
    }
    Ok(())
}

/// Progress on a terminal's stderr: a spinner while the first paths are planned, then a bar of
/// the steps with its rate and the time left (from the steps alone, so a long first plan does
/// not skew it). Nothing in a pipe or with `-q`. indicatif ignores a failed draw.
struct Progress(Option<ProgressBar>);

impl Progress {
    fn new(quiet: bool, steps: u32) -> Self {
        use std::io::IsTerminal;
        if quiet || !std::io::stderr().is_terminal() {
            return Self(None);
        }
        let bar =
            ProgressBar::with_draw_target(Some(u64::from(steps)), ProgressDrawTarget::stderr());
        let spin = ProgressStyle::with_template("{spinner} planning the first paths, {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_spinner());
        bar.set_style(spin);
        bar.enable_steady_tick(std::time::Duration::from_millis(200));
        Self(Some(bar))
    }

    /// The first paths are planned: from now on, the steps.
    fn planned(&self) {
        if let Some(bar) = &self.0 {
            bar.set_style(crate::output::bar_style(
                "[{bar:30}] step {pos}/{len}, {rate}, {elapsed} gone, about {eta} left",
                "steps",
            ));
            bar.reset_elapsed();
            bar.reset_eta();
        }
    }

    fn step(&self) {
        if let Some(bar) = &self.0 {
            bar.inc(1);
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.0 {
            bar.finish_and_clear();
        }
    }
}

/// Where the robots that are not on their target stand when the run ends.
#[derive(Debug, Default)]
struct EndState {
    /// Robots with a planned path to their target: the steps more their plans need, sorted.
    on_the_way: Vec<u32>,
    /// Robots without a path to their target on the map (obstacles close it off, for now).
    no_path: usize,
    /// Robots without a plan to their target though the map has a way (no conflict-free
    /// plan found for them yet).
    unplanned: usize,
    /// Robots with a path that have come no closer to their targets for the last steps
    /// (a livelock or a jam).
    stalled: Vec<u32>,
}

impl EndState {
    fn of(sim: &Simulation) -> Self {
        let now = sim.time();
        let mut end = EndState {
            stalled: sim.stalled_robots(),
            ..EndState::default()
        };
        let cut_off = sim.cut_off_robots();
        for (k, ((&at, &target), path)) in sim
            .positions()
            .iter()
            .zip(sim.targets())
            .zip(sim.paths())
            .enumerate()
        {
            if at == target || end.stalled.binary_search(&(k as u32)).is_ok() {
                continue;
            }
            if path.last() == target {
                end.on_the_way.push(path.end().saturating_sub(now).max(1));
            } else if cut_off.binary_search(&(k as u32)).is_ok() {
                end.no_path += 1;
            } else {
                end.unplanned += 1;
            }
        }
        end.on_the_way.sort_unstable();
        end
    }
}

fn write_outputs(
    args: &RunArgs,
    config: &rhoplan::config::Settings,
    outcome: &RunOutcome,
) -> CliResult {
    if let (Some(path), Some(trace)) = (&args.trace, &outcome.trace) {
        write_atomic(path, |w| {
            serde_json::to_writer(&mut *w, trace)?;
            Ok(writeln!(w)?)
        })?;
    }
    if let (Some(path), Some(trace)) = (&args.view, &outcome.trace) {
        crate::display::write_view(trace, path)?;
    }
    if let Some(path) = &args.metrics {
        let file = MetricsFile {
            format: "rhoplan-metrics",
            version: 1,
            config,
            metrics: &outcome.metrics,
            timings: &outcome.timings,
        };
        write_atomic(path, |w| {
            serde_json::to_writer_pretty(&mut *w, &file)?;
            Ok(writeln!(w)?)
        })?;
    }
    if let Some(path) = &args.per_step {
        write_atomic(path, |w| {
            let mut csv = csv::Writer::from_writer(w);
            for s in &outcome.per_step {
                // ω̂ at six significant digits (crate::numbers), every count as it is.
                let row = rhoplan::metrics::StepMetrics {
                    omega_hat: crate::numbers::round(s.omega_hat),
                    ..s.clone()
                };
                csv.serialize(&row).context("per-step row")?;
            }
            csv.flush()?;
            Ok(())
        })?;
    }
    Ok(())
}

/// What the summary's first line says of the map and the robots.
struct Header<'a> {
    /// Where the map came from.
    source: &'a str,
    /// With a `.scen`: its rows.
    scen_rows: Option<usize>,
    /// Whether the map was read from a file (not generated).
    given_map: bool,
    /// Whether the walls move by the defaults alone (no change rate or dynamic share given).
    default_change: bool,
}

/// The files the run wrote, one line.
fn print_written(args: &RunArgs) -> CliResult {
    let written: Vec<String> = [
        (&args.trace, "trace"),
        (&args.metrics, "totals"),
        (&args.per_step, "per-step metrics"),
        (&args.view, "HTML replay"),
    ]
    .into_iter()
    .filter_map(|(path, what)| path.as_ref().map(|p| format!("{} ({what})", p.display())))
    .collect();
    if written.is_empty() {
        return Ok(());
    }
    outln!("  wrote {}", written.join(", "))
}

fn print_summary(
    config: &rhoplan::config::Settings,
    header: &Header<'_>,
    o: &RunOutcome,
    end: &EndState,
) -> CliResult {
    let source = header.source;
    let m = &o.metrics;
    let t = &o.timings;
    // What ran: with resolution off there is no policy, whatever the config says.
    let avoidance = if config.resolution {
        let motion = match config.motion {
            rhoplan::motion::Motion::Hold => "",
            rhoplan::motion::Motion::Pibt => ", motion pibt",
            rhoplan::motion::Motion::Lacam => ", motion lacam",
            rhoplan::motion::Motion::Joint => ", motion joint",
        };
        format!(
            "policy {} (range rule {}){motion}",
            config.policy, config.range_rule
        )
    } else {
        "no resolution (stage 1: no avoidance, collisions only observed)".to_string()
    };
    let turning = match config.moves {
        rhoplan::turning::Moves::Grid => "",
        rhoplan::turning::Moves::Turn => " that turn",
    };
    let robots = match header.scen_rows {
        Some(rows) => format!("{} of the scenario's {rows} agents{turning}", m.robots),
        None => format!("{} robots{turning}", m.robots),
    };
    // The paper's generated map: every obstacle moves, as its model has it.
    let change = if !header.given_map && config.dynamic_share >= 100.0 {
        format!("ω {} %", config.change_rate)
    } else if config.change_rate == 0.0 {
        "walls static (ω 0 %)".to_string()
    } else if config.dynamic_share == 0.0 {
        "walls static (none dynamic)".to_string()
    } else {
        format!(
            "walls {} % dynamic, ω {} %",
            config.dynamic_share, config.change_rate
        )
    };
    outln!(
        "rhoplan run: {source}, {robots}, {change}, {avoidance}, {} steps, seed {}",
        m.steps,
        config.seed
    )?;
    if header.default_change && config.change_rate > 0.0 {
        outln!(
            "  (the map's walls move by default, as the paper's do: --change-rate 0 keeps them \
             still and\n  --dynamic-share sets how many move; `rhoplan solve` plans a map that \
             stands still)"
        )?;
    }
    outln!(
        "  cs {} (collision avoidance calls), cf {} (collision search calls)",
        m.cs,
        m.cf
    )?;
    let mut diversions = match config.motion {
        rhoplan::motion::Motion::Hold => String::new(),
        _ => format!(
            ", diversions {} (robots the motion layer moved off their paths)",
            m.diversions
        ),
    };
    if config.moves == rhoplan::turning::Moves::Turn {
        diversions.push_str(&format!("; turns in place {}", m.turns));
    }
    outln!(
        "  collisions found {}, repeated {}, left unresolved {}; replans {}; safety waits {}{diversions}",
        m.collisions_found,
        m.collisions_repeated,
        m.collisions_unresolved,
        m.replans,
        m.safety_waits
    )?;
    if m.collisions_unresolved > 0 {
        let then = match config.motion {
            rhoplan::motion::Motion::Hold => {
                "the motion-control safety check then holds a robot back rather than let the \
                 collision happen"
            }
            rhoplan::motion::Motion::Pibt
            | rhoplan::motion::Motion::Lacam
            | rhoplan::motion::Motion::Joint => {
                "the PIBT motion layer then moves one of the robots elsewhere or keeps it \
                 waiting rather than let the collision happen"
            }
        };
        outln!(
            "  (left unresolved: collisions in range that avoidance did not resolve at their \
             step, no detour or replan found or the step's {} calls spent; {then})",
            u64::from(config.max_calls_per_robot) * u64::from(m.robots)
        )?;
    }
    if config.limited_knowledge() {
        outln!(
            "  limited knowledge: visibility {}, communication {}, unseen cells {}; surprises {}",
            config.visibility,
            config.communication,
            match config.unseen_cells {
                rhoplan::belief::UnseenCells::Initial => "as at t = 0",
                rhoplan::belief::UnseenCells::Free => "free",
            },
            m.surprises
        )?;
    }
    if let Some(j) = &m.joint_plan {
        let first = if j.rehearsed {
            format!(
                "the run rehearsed by the online layers on the map at t = 0, {} steps",
                j.rehearsal_steps
            )
        } else {
            format!(
                "{} pass{} of prioritized planning{}",
                j.passes,
                if j.passes == 1 { "" } else { "es" },
                if j.by_lacam {
                    ", which left robots out: LaCAM's search planned the whole crowd"
                } else {
                    ""
                }
            )
        };
        outln!(
            "  joint initial plan: {}/{} robots planned together in space-time ({first}), sum \
             of costs {} → {} after {} refinement rounds ({} improved), {:.2} s",
            j.planned,
            m.robots,
            j.initial_cost,
            j.final_cost,
            if j.rounds > 0 {
                j.rounds
            } else {
                config.refine_rounds
            },
            j.improved_rounds,
            t.joint_plan_seconds
        )?;
    }
    outln!(
        "  executed collisions {}{}",
        m.executed_collisions,
        if config.resolution {
            ""
        } else {
            " (resolution off: stage-1 observation)"
        }
    )?;
    if let Some(throughput) = m.throughput {
        // Lifelong tasks: throughput instead of arrivals.
        let bound = match m.throughput_bound {
            Some(b) => format!(
                "; bound n / d̄ = {b:.3} (d̄ = {:.1}, the mean shortest distance of the tasks): \
                 {:.0} % of it",
                f64::from(m.robots) / b,
                100.0 * throughput / b
            ),
            None => String::new(),
        };
        outln!(
            "  lifelong tasks: {} finished in {} steps, throughput {throughput:.3} per \
             step{bound}; sum of path lengths {}",
            m.tasks_finished,
            m.steps,
            m.sum_of_path_lengths
        )?;
        return print_times(t);
    }
    let makespan = m
        .makespan
        .map_or_else(|| "— (not all arrived)".to_string(), |v| v.to_string());
    let share = arrival_share(m.arrived, m.robots);
    outln!(
        "  arrived {}/{} ({share} %) within {} steps, makespan {makespan}, sum of costs {}, sum of \
         path lengths {}",
        m.arrived,
        m.robots,
        m.steps,
        m.sum_of_costs,
        m.sum_of_path_lengths
    )?;
    if !m.not_arrived.is_empty() {
        let mut parts = Vec::new();
        if let (Some(first), Some(last)) = (end.on_the_way.first(), end.on_the_way.last()) {
            let median = end.on_the_way[end.on_the_way.len() / 2];
            parts.push(format!(
                "{} still on their way (their plans reach the target {} after the last step, \
                 median {median}: the run ended first)",
                end.on_the_way.len(),
                if first == last {
                    format!("{first} steps")
                } else {
                    format!("{first} to {last} steps")
                }
            ));
        }
        if end.no_path > 0 {
            parts.push(format!(
                "{} with no path to their target at the last step (obstacles close it off; they \
                 wait and retry)",
                end.no_path
            ));
        }
        if end.unplanned > 0 {
            parts.push(format!(
                "{} without a plan to their target at the last step (the map has a way; no \
                 conflict-free plan found for them yet, they wait and are planned again)",
                end.unplanned
            ));
        }
        if !end.stalled.is_empty() {
            let list: Vec<String> = end.stalled.iter().take(10).map(u32::to_string).collect();
            parts.push(format!(
                "{} stalled, in a livelock or a jam (no closer to their targets for the last {} \
                 steps: {}{})",
                end.stalled.len(),
                rhoplan::motion::joint::STALL_STEPS,
                list.join(", "),
                if end.stalled.len() > 10 { ", …" } else { "" }
            ));
        }
        let n = m.not_arrived.len();
        outln!(
            "  not on target at the end: {n} robot{}: {}",
            if n == 1 { "" } else { "s" },
            parts.join("; ")
        )?;
        let list: Vec<String> = m.not_arrived.iter().take(20).map(u32::to_string).collect();
        let more = m.not_arrived.len().saturating_sub(20);
        outln!(
            "    robots {}{}",
            list.join(", "),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        )?;
    }
    print_times(t)
}

/// The summary's last line: where the time went.
/// The share of `robots` that `arrived`, in per cent for the summary: whole where it is all
/// or none, else to a tenth, rounded down (498 of 500 reads 99.6, never 100).
fn arrival_share(arrived: u32, robots: u32) -> String {
    if arrived == robots || arrived == 0 {
        return if robots == 0 || arrived > 0 {
            "100"
        } else {
            "0"
        }
        .to_string();
    }
    let tenths = u64::from(arrived) * 1000 / u64::from(robots);
    format!("{}.{}", tenths / 10, tenths % 10)
}

fn print_times(t: &rhoplan::metrics::Timings) -> CliResult {
    outln!(
        "  time {:.1} ms (environment {:.1} ms, search {:.1} ms, avoidance {:.1} ms, planning {:.1} ms)",
        t.total_seconds * 1e3,
        t.environment_seconds * 1e3,
        t.search_seconds * 1e3,
        t.avoidance_seconds * 1e3,
        t.planning_seconds * 1e3
    )
}

#[cfg(test)]
mod tests {
    use super::arrival_share;

    #[test]
    fn a_share_short_of_all_never_reads_100() {
        assert_eq!(arrival_share(498, 500), "99.6");
        assert_eq!(arrival_share(9999, 10000), "99.9");
        assert_eq!(arrival_share(1, 3), "33.3");
        assert_eq!(arrival_share(20, 20), "100");
        assert_eq!(arrival_share(0, 20), "0");
    }
}
