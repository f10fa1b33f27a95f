//! The run behind `rhoplan-bench --bin warehouse10k` and `tests/commands/large.rs`: a MovingAI
//! map and scenario, the first n agents, a share of the map's obstacles dynamic, a number of
//! steps, tasks once or lifelong (the scenario's next goals); per step its time, the arrivals
//! and the tasks finished; at the end the executed motion checked by the independent trace
//! validator, the peak memory, a CSV and a plot.

use std::path::{Path, PathBuf};
use std::time::Instant;

use plotters::coord::Shift;
use plotters::prelude::*;
use rhoplan::config::Settings;
use rhoplan::map::formats::{check_scen, parse_movingai_map, parse_scen};
use rhoplan::map::{Grid, Position};
use rhoplan::planning::PlannerKind;
use rhoplan::scenario::Scenario;
use rhoplan::simulation::Simulation;
use rhoplan::tasks::{scen_task_list, Tasks};
use rhoplan::validation::validate;

use crate as support;
use crate::{drawing, Chart, Planning, FAMILY};

/// The planner of the warehouse run unless `--planner` says otherwise: A*, as a map of this
/// size wants (BENCHMARKS.md).
pub const PLANNER: PlannerKind = PlannerKind::AStar;

/// What to run.
#[derive(Debug, Clone)]
pub struct Options {
    /// The MovingAI map.
    pub map: PathBuf,
    /// Its scenario; the first `agents` rows are the robots.
    pub scen: PathBuf,
    /// Robots n.
    pub agents: usize,
    /// Steps to simulate.
    pub steps: u32,
    /// % of the map's obstacles that are dynamic.
    pub dynamic_share: f64,
    /// ω, % of the dynamic obstacles changed per step.
    pub change_rate: f64,
    /// The planning settings (the planner defaults to [`PLANNER`]).
    pub planning: Planning,
    /// Tasks: `once` (each robot to its row's goal) or `lifelong` (the next goals of the
    /// scenario's rows after the robots' own, in order).
    pub tasks: Tasks,
    /// Folder of `steps.csv`, `arrivals.svg`/`.png` and `summary.txt` (`None`: no files).
    pub out: Option<PathBuf>,
    /// Print a progress line to stderr every this many steps (0: never).
    pub progress: u32,
}

/// What a run measured.
#[derive(Debug, Clone)]
pub struct Summary {
    /// Robots.
    pub agents: usize,
    /// Steps simulated.
    pub steps: u32,
    /// Reading the files, making the scenario and the initial paths, in seconds.
    pub setup_seconds: f64,
    /// The steps, in seconds.
    pub run_seconds: f64,
    /// The median step, in milliseconds.
    pub median_step_ms: f64,
    /// The slowest step, in milliseconds.
    pub max_step_ms: f64,
    /// Robots on their target at the end.
    pub arrived: usize,
    /// Dynamic obstacles.
    pub dynamic: usize,
    /// The motion layer that ran (`hold`, `pibt`, `lacam` or `joint`).
    pub motion: rhoplan::motion::Motion,
    /// The trace validator's violations (0: a valid motion).
    pub violations: usize,
    /// The validator's report, as text.
    pub report: String,
    /// Executed collisions as the simulation counts them.
    pub executed_collisions: u64,
    /// Calls of the avoidance function, of the search function, safety waits.
    pub cs: u64,
    /// Calls of the collision search function.
    pub cf: u64,
    /// Safety waits.
    pub safety_waits: u64,
    /// The tasks the run had (`once` or `lifelong`).
    pub tasks: Tasks,
    /// Lifelong tasks finished (0 with `once`).
    pub tasks_finished: u64,
    /// Peak resident memory since the run started (VmHWM after a reset), in KiB.
    pub peak_kib: Option<u64>,
}

impl Summary {
    /// Steps per second of the run.
    pub fn steps_per_second(&self) -> f64 {
        f64::from(self.steps) / self.run_seconds.max(1e-12)
    }

    /// The summary as text lines.
    pub fn text(&self) -> String {
        format!(
            "{} agents, {} steps, {} dynamic obstacles, motion {}\n\
             setup {:.2} s; steps {:.2} s = {:.3} steps/s; step median {:.1} ms, max {:.1} ms\n\
             arrived {}/{} ({:.1} %); cs {}, cf {}, safety waits {}\n\
             {}\
             peak memory (VmHWM) {}\n\
             executed collisions (simulation's count) {}; trace validator: {}\n",
            self.agents,
            self.steps,
            self.dynamic,
            self.motion.name(),
            self.setup_seconds,
            self.run_seconds,
            self.steps_per_second(),
            self.median_step_ms,
            self.max_step_ms,
            self.arrived,
            self.agents,
            100.0 * self.arrived as f64 / self.agents.max(1) as f64,
            self.cs,
            self.cf,
            self.safety_waits,
            if self.tasks == Tasks::Lifelong {
                format!(
                    "lifelong tasks finished {}, throughput {:.3} per step\n",
                    self.tasks_finished,
                    self.tasks_finished as f64 / f64::from(self.steps.max(1))
                )
            } else {
                String::new()
            },
            self.peak_kib.map_or_else(
                || "not measurable".into(),
                |k| format!("{:.1} MiB", k as f64 / 1024.0)
            ),
            self.executed_collisions,
            self.report
        )
    }
}

fn read(path: &Path) -> anyhow::Result<String> {
    std::fs::read_to_string(path)
        .map_err(|e| anyhow::anyhow!("cannot read {}: {e}", path.display()))
}

/// A MovingAI map and its scenario: the grid and the rows' (start, goal) pairs, checked
/// against the map. An error names the file and, for a parse error, the line.
pub fn read_instance(map: &Path, scen: &Path) -> anyhow::Result<(Grid, Vec<(Position, Position)>)> {
    let grid = parse_movingai_map(&read(map)?, rhoplan::map::DEFAULT_MAX_CELLS)
        .map_err(|e| anyhow::anyhow!("{}:{e}", map.display()))?;
    let entries =
        parse_scen(&read(scen)?).map_err(|e| anyhow::anyhow!("{}:{e}", scen.display()))?;
    check_scen(&entries, &grid).map_err(|e| anyhow::anyhow!("{}:{e}", scen.display()))?;
    Ok((grid, entries.iter().map(|e| (e.start, e.goal)).collect()))
}

/// Run it. An error is a bad input or a failed write; a collision is in the summary (its
/// `violations`), for the caller to fail on.
pub fn run(o: &Options) -> anyhow::Result<Summary> {
    let reset = support::reset_peak_memory();
    let started = Instant::now();
    let (grid, pairs) = read_instance(&o.map, &o.scen)?;
    if pairs.len() < o.agents {
        return Err(anyhow::anyhow!(
            "{}: {} rows, fewer than the {} agents asked for",
            o.scen.display(),
            pairs.len(),
            o.agents
        ));
    }
    let config = Settings {
        robots: o.agents,
        steps: o.steps,
        dynamic_share: o.dynamic_share,
        change_rate: o.change_rate,
        tasks: o.tasks,
        ..Settings::default()
    };
    let config = o.planning.apply(config, PLANNER);
    let tasks = (o.tasks == Tasks::Lifelong).then(|| scen_task_list(&grid, &pairs, o.agents));
    let typed = config.config()?;
    let scenario = Scenario::from_map(grid, &typed, Some(&pairs[..o.agents]))
        .map_err(|e| anyhow::anyhow!("{}: {e}", o.scen.display()))?;
    let dynamic = scenario.dynamic.len();
    let mut sim = Simulation::new(&typed, scenario)
        .map_err(|e| anyhow::anyhow!("{e}"))?
        .with_trace();
    if let Some(list) = tasks {
        sim = sim.with_task_list(list);
    }
    let setup_seconds = started.elapsed().as_secs_f64();
    let running = Instant::now();
    let mut rows: Vec<Row> = Vec::with_capacity(o.steps as usize);
    for t in 1..=o.steps {
        let step = Instant::now();
        let m = sim.step();
        let ms = step.elapsed().as_secs_f64() * 1e3;
        // The validator checks the motion (positions, obstacle changes, waits); the step's
        // predicted collisions (thousands in the jams) and ranges would make the trace grow
        // by tens of MB per step, so they are dropped as they come.
        if let Some(last) = sim.trace_mut().and_then(|t| t.steps.last_mut()) {
            last.collisions = Vec::new();
            last.range = None;
        }
        let arrived = sim
            .positions()
            .iter()
            .zip(sim.targets())
            .filter(|(p, g)| p == g)
            .count();
        rows.push(Row {
            t,
            ms,
            arrived,
            cs: m.cs,
            cf: m.cf,
            replans: m.replans,
            safety_waits: m.safety_waits,
            tasks_finished: m.tasks_finished,
        });
        if o.progress > 0 && t % o.progress == 0 {
            eprintln!(
                "step {t}/{}: {ms:.0} ms, {:.1} s so far, arrived {arrived}/{}",
                o.steps,
                running.elapsed().as_secs_f64(),
                o.agents
            );
        }
    }
    let run_seconds = running.elapsed().as_secs_f64();
    let outcome = sim.finish();
    let report = validate(
        outcome
            .trace
            .as_ref()
            .ok_or_else(|| anyhow::anyhow!("no trace was recorded"))?,
    );
    let mut times: Vec<f64> = rows.iter().map(|r| r.ms).collect();
    times.sort_by(f64::total_cmp);
    let m = &outcome.metrics;
    let summary = Summary {
        agents: o.agents,
        steps: o.steps,
        setup_seconds,
        run_seconds,
        median_step_ms: times.get(times.len() / 2).copied().unwrap_or(0.0),
        max_step_ms: times.last().copied().unwrap_or(0.0),
        arrived: m.arrived as usize,
        dynamic,
        motion: config.motion,
        violations: report.violations.len() + report.omitted,
        report: if report.is_valid() {
            report.to_string()
        } else {
            format!("INVALID\n{report}")
        },
        executed_collisions: m.executed_collisions,
        cs: m.cs,
        cf: m.cf,
        safety_waits: m.safety_waits,
        tasks: o.tasks,
        tasks_finished: m.tasks_finished,
        peak_kib: support::memory_kib()
            .filter(|_| reset)
            .map(|(_, peak)| peak),
    };
    if let Some(out) = &o.out {
        std::fs::create_dir_all(out)
            .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", out.display()))?;
        let mut csv = String::from(
            "t,step_ms,arrived,arrival_rate,cs,cf,replans,safety_waits,tasks_finished\n",
        );
        for r in &rows {
            csv.push_str(&format!(
                "{},{:.3},{},{},{},{},{},{},{}\n",
                r.t,
                r.ms,
                r.arrived,
                r.arrived as f64 / o.agents as f64,
                r.cs,
                r.cf,
                r.replans,
                r.safety_waits,
                r.tasks_finished
            ));
        }
        support::write_file(&out.join("steps.csv"), csv.as_bytes())?;
        let title = format!(
            "{}: {} agents, {} % of the obstacles dynamic, ω = {} %, {}, {}, motion {}",
            o.map
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
            o.agents,
            o.dynamic_share,
            o.change_rate,
            config.policy,
            match config.planner {
                PlannerKind::Bfs => "BFS",
                PlannerKind::AStar => "A*",
            },
            config.motion.name()
        );
        support::save_chart(
            &out.join("arrivals"),
            (1000, 640),
            &Arrivals {
                title,
                agents: o.agents,
                lifelong: o.tasks == Tasks::Lifelong,
                rows: &rows,
            },
        )?;
        support::write_file(&out.join("summary.txt"), summary.text().as_bytes())?;
    }
    Ok(summary)
}

/// One step's measurements.
struct Row {
    t: u32,
    ms: f64,
    arrived: usize,
    cs: u32,
    cf: u32,
    replans: u32,
    safety_waits: u32,
    tasks_finished: u32,
}

/// The plot: arrival rate (lifelong: tasks finished) against the step (top), step time
/// (bottom).
struct Arrivals<'a> {
    title: String,
    agents: usize,
    lifelong: bool,
    rows: &'a [Row],
}

impl Chart for Arrivals<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()> {
        let root = root.titled(&self.title, (FAMILY, 20)).map_err(drawing)?;
        let (top, bottom) = root.split_vertically(root.dim_in_pixel().1 * 3 / 5);
        let steps = self.rows.last().map_or(1, |r| r.t).max(1);
        let value = |r: &Row| {
            if self.lifelong {
                f64::from(r.tasks_finished)
            } else {
                100.0 * r.arrived as f64 / self.agents.max(1) as f64
            }
        };
        let top_value = if self.lifelong {
            self.rows.iter().map(value).fold(1.0f64, f64::max) * 1.05
        } else {
            100.0
        };
        let mut chart = ChartBuilder::on(&top)
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(0u32..steps, 0f64..top_value)
            .map_err(drawing)?;
        chart
            .configure_mesh()
            .y_desc(if self.lifelong {
                "tasks finished per step"
            } else {
                "robots on their target (%)"
            })
            .label_style((FAMILY, 15))
            .draw()
            .map_err(drawing)?;
        chart
            .draw_series(LineSeries::new(
                self.rows.iter().map(|r| (r.t, value(r))),
                BLUE.stroke_width(2),
            ))
            .map_err(drawing)?;
        let top_ms = self.rows.iter().map(|r| r.ms).fold(1.0f64, f64::max) * 1.05;
        let mut chart = ChartBuilder::on(&bottom)
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(0u32..steps, 0f64..top_ms)
            .map_err(drawing)?;
        chart
            .configure_mesh()
            .x_desc("step t")
            .y_desc("step time (ms)")
            .y_label_formatter(&|v: &f64| support::log_tick(*v))
            .label_style((FAMILY, 15))
            .draw()
            .map_err(drawing)?;
        chart
            .draw_series(LineSeries::new(
                self.rows.iter().map(|r| (r.t, r.ms)),
                RED.stroke_width(1),
            ))
            .map_err(drawing)?;
        Ok(())
    }
}
