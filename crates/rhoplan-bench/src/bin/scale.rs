//! How the cost of a step grows with the number of robots: n robots (default 100 to 10,000)
//! on a generated W×W map (default 512×512, α = 25 %) at ω = 1 %, a few steps each. Per n: the
//! setup (map, scenario, initial paths), the median, mean and slowest step, cs and cf per step,
//! and the peak memory (VmHWM, reset before each n). Writes `scale.csv` and a log-log plot
//! `scale.svg`/`.png` of the median step (and the setup) against n with the fitted exponent k of
//! cost ∝ n^k; both are rewritten after each n, so a run cut short keeps what it measured.
//!
//! `cargo run --release -p rhoplan-bench --bin scale -- [--robots 100,200,…] [--steps 5] [--planner bfs]
//! [--policy adaptive] [--side 512] [--out DIR]` (`--help` lists the flags).

use rhoplan_bench as support;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;
use plotters::coord::Shift;
use plotters::prelude::*;
use rhoplan::config::Settings;
use rhoplan::planning::PlannerKind;
use rhoplan::scenario::Scenario;
use rhoplan::simulation::Simulation;
use support::{drawing, Chart, FAMILY};

/// The scaling measurement.
#[derive(Debug, Parser)]
struct Args {
    /// Robot counts n, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "100,200,500,1000,2000,5000,10000"
    )]
    robots: Vec<usize>,
    /// Side W of the W×W map.
    #[arg(long, default_value_t = 512)]
    side: u32,
    /// α: obstacle share, in %.
    #[arg(long, default_value_t = 25.0)]
    obstacles: f64,
    /// ω: % of the obstacles changed per step.
    #[arg(long, default_value_t = 1.0)]
    change_rate: f64,
    /// Steps per n (the median of these is the figure).
    #[arg(long, default_value_t = 5)]
    steps: u32,
    /// Policy, planner (default bfs), seed, replanning.
    #[command(flatten)]
    planning: support::Planning,
    /// Start no further n once this many seconds have passed (0: no limit).
    #[arg(long, default_value_t = 0.0)]
    budget: f64,
    /// Output folder (scale.csv, scale.svg, scale.png).
    #[arg(long, default_value = "results/scale")]
    out: PathBuf,
}

/// One n's measurements.
struct Point {
    robots: usize,
    setup_s: f64,
    median_ms: f64,
    mean_ms: f64,
    max_ms: f64,
    cs_per_step: f64,
    cf_per_step: f64,
    peak_mib: Option<f64>,
    executed_collisions: u64,
    arrived: u32,
}

fn measure(a: &Args, robots: usize) -> anyhow::Result<Point> {
    let reset = support::reset_peak_memory();
    let config = Settings {
        width: a.side,
        height: a.side,
        robots,
        obstacle_share: a.obstacles,
        change_rate: a.change_rate,
        steps: a.steps,
        ..Settings::default()
    };
    let config = a.planning.apply(config, PlannerKind::Bfs).config()?;
    let t = Instant::now();
    let scenario =
        Scenario::generate(&config).map_err(|e| anyhow::anyhow!("{robots} robots: {e}"))?;
    let mut sim = Simulation::new(&config, scenario).map_err(|e| anyhow::anyhow!("{e}"))?;
    let setup_s = t.elapsed().as_secs_f64();
    let mut times = Vec::with_capacity(a.steps as usize);
    for _ in 0..a.steps {
        let t = Instant::now();
        sim.step();
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let m = sim.finish().metrics;
    let mean_ms = times.iter().sum::<f64>() / times.len().max(1) as f64;
    times.sort_by(f64::total_cmp);
    let steps = f64::from(a.steps.max(1));
    Ok(Point {
        robots,
        setup_s,
        median_ms: times.get(times.len() / 2).copied().unwrap_or(0.0),
        mean_ms,
        max_ms: times.last().copied().unwrap_or(0.0),
        cs_per_step: m.cs as f64 / steps,
        cf_per_step: m.cf as f64 / steps,
        peak_mib: support::memory_kib()
            .filter(|_| reset)
            .map(|(_, peak)| peak as f64 / 1024.0),
        executed_collisions: m.executed_collisions,
        arrived: m.arrived,
    })
}

/// Least squares of ln y on ln x: (k, c) with y ≈ e^c · x^k (`None` with fewer than 2 points).
fn fit(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / n, sy / n);
    let sxx: f64 = pts.iter().map(|(x, _)| (x - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    if sxx == 0.0 {
        return None;
    }
    let k = sxy / sxx;
    Some((k, my - k * mx))
}

fn write_outputs(a: &Args, points: &[Point]) -> anyhow::Result<()> {
    std::fs::create_dir_all(&a.out)
        .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", a.out.display()))?;
    let mut csv = String::from(
        "robots,side,obstacle_share,change_rate,policy,planner,replanning,replan_horizon,\
         bounded_search,steps,setup_s,step_median_ms,step_mean_ms,step_max_ms,cs_per_step,\
         cf_per_step,peak_mib,executed_collisions,arrived\n",
    );
    for p in points {
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{:.4},{:.3},{:.3},{:.3},{:.1},{:.1},{},{},{}\n",
            p.robots,
            a.side,
            a.obstacles,
            a.change_rate,
            a.planning.policy,
            planner_name(a.planning.planner.unwrap_or(PlannerKind::Bfs)),
            a.planning.replanning.name(),
            a.planning
                .replan_horizon
                .map_or_else(String::new, |h| h.to_string()),
            a.planning.bounded_search,
            a.steps,
            p.setup_s,
            p.median_ms,
            p.mean_ms,
            p.max_ms,
            p.cs_per_step,
            p.cf_per_step,
            p.peak_mib.map_or_else(String::new, |m| format!("{m:.1}")),
            p.executed_collisions,
            p.arrived
        ));
    }
    support::write_file(&a.out.join("scale.csv"), csv.as_bytes())?;
    let title = format!(
        "Step cost against robots: {s}×{s}, α = {} %, ω = {} %, {}, {}, {} replanning{}, {} steps per n",
        a.obstacles,
        a.change_rate,
        a.planning.policy,
        planner_name(a.planning.planner.unwrap_or(PlannerKind::Bfs)),
        a.planning.replanning.name(),
        a.planning.replan_horizon
            .map_or_else(String::new, |h| format!(", replan horizon {h}"))
            + if a.planning.bounded_search { ", bounded search" } else { "" },
        a.steps,
        s = a.side
    );
    support::save_chart(
        &a.out.join("scale"),
        (1000, 680),
        &Scaling { title, points },
    )
}

fn planner_name(p: PlannerKind) -> &'static str {
    match p {
        PlannerKind::Bfs => "bfs",
        PlannerKind::AStar => "astar",
    }
}

/// The log-log plot.
struct Scaling<'a> {
    title: String,
    points: &'a [Point],
}

impl Chart for Scaling<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()> {
        let step: Vec<(f64, f64)> = self
            .points
            .iter()
            .map(|p| (p.robots as f64, p.median_ms))
            .collect();
        let setup: Vec<(f64, f64)> = self
            .points
            .iter()
            .map(|p| (p.robots as f64, p.setup_s * 1e3))
            .collect();
        let all = || {
            step.iter()
                .chain(&setup)
                .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        };
        let (x_lo, x_hi) = all().fold((f64::INFINITY, 0.0f64), |(a, b), (x, _)| {
            (a.min(*x), b.max(*x))
        });
        let (y_lo, y_hi) = all().fold((f64::INFINITY, 0.0f64), |(a, b), (_, y)| {
            (a.min(*y), b.max(*y))
        });
        let (x_lo, x_hi) = if x_lo.is_finite() {
            (x_lo / 1.3, x_hi * 1.3)
        } else {
            (1.0, 10.0)
        };
        let (y_lo, y_hi) = if y_lo.is_finite() {
            (y_lo / 2.0, y_hi * 2.0)
        } else {
            (1.0, 10.0)
        };
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (FAMILY, 19))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(76)
            .build_cartesian_2d((x_lo..x_hi).log_scale(), (y_lo..y_hi).log_scale())
            .map_err(drawing)?;
        chart
            .configure_mesh()
            .x_desc("robots n (log)")
            .y_desc("time in ms (log)")
            .x_label_formatter(&|v: &f64| support::log_tick(*v))
            .y_label_formatter(&|v: &f64| support::log_tick(*v))
            .light_line_style(WHITE)
            .label_style((FAMILY, 15))
            .draw()
            .map_err(drawing)?;
        for (series, color, what) in [
            (&step, BLUE, "median step"),
            (
                &setup,
                RGBColor(0, 140, 0),
                "setup (map, scenario, initial paths)",
            ),
        ] {
            let fitted = fit(series);
            let label = match fitted {
                Some((k, _)) => format!("{what}: ∝ n^{k:.2}"),
                None => what.to_string(),
            };
            chart
                .draw_series(LineSeries::new(
                    series.iter().copied(),
                    color.stroke_width(2),
                ))
                .map_err(drawing)?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 24, y)], color.stroke_width(2))
                });
            chart
                .draw_series(series.iter().map(|&p| Circle::new(p, 4, color.filled())))
                .map_err(drawing)?;
            if let Some((k, c)) = fitted {
                let line = [x_lo, x_hi].map(|x| (x, (c + k * x.ln()).exp()));
                chart
                    .draw_series(LineSeries::new(line, color.mix(0.4).stroke_width(1)))
                    .map_err(drawing)?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FAMILY, 16))
            .draw()
            .map_err(drawing)?;
        Ok(())
    }
}

fn main() -> ExitCode {
    let a = Args::parse();
    let started = Instant::now();
    let mut points = Vec::new();
    println!("robots,setup_s,step_median_ms,step_max_ms,cs_per_step,cf_per_step,peak_mib");
    for &robots in &a.robots {
        if a.budget > 0.0 && started.elapsed().as_secs_f64() > a.budget {
            eprintln!(
                "budget of {} s spent: {robots} robots and more not measured",
                a.budget
            );
            break;
        }
        let p = match measure(&a, robots) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        };
        println!(
            "{},{:.3},{:.2},{:.2},{:.1},{:.1},{}",
            p.robots,
            p.setup_s,
            p.median_ms,
            p.max_ms,
            p.cs_per_step,
            p.cf_per_step,
            p.peak_mib.map_or_else(|| "-".into(), |m| format!("{m:.1}"))
        );
        if p.executed_collisions > 0 {
            eprintln!(
                "error: {} executed collisions at n = {robots}",
                p.executed_collisions
            );
            return ExitCode::from(1);
        }
        points.push(p);
        if let Err(e) = write_outputs(&a, &points) {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    }
    let step: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (p.robots as f64, p.median_ms))
        .collect();
    if let Some((k, _)) = fit(&step) {
        println!(
            "# median step ∝ n^{k:.2} (least squares on log-log); → {}",
            a.out.display()
        );
    }
    ExitCode::SUCCESS
}
