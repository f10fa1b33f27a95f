//! The study's figures, each as SVG and PNG (plotters, the embedded DejaVu Sans):
//!
//! - `fig4`: mean collisions per robot against the step, one line per ω, in two panels (a: low
//!   rates ω < 5 %, b: high rates ω ≥ 5 %), the lowest and highest ω bold (the paper's Fig. 4);
//! - `fig5`: the same for the repeated collisions per step (Fig. 5);
//! - `fig6`: mean cs per run against ω, one line per policy, with 95 % intervals (Fig. 6);
//! - `fig6-cf`: the same for cf;
//! - `radius-sweep` (with `--radius-sweep`): cs, safety waits and surprises per run against the
//!   visibility/communication radius, three panels, one line per policy, 95 % intervals.
//!
//! ω is on a categorical axis (equal spacing, labelled by the study's rates) because the
//! rates span 0.04 to 60. The y axis of fig6 is logarithmic when the means span more than
//! 20×, linear otherwise.

use std::path::Path;

use anyhow::anyhow;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use rhoplan::experiments::{Interval, Stage1, Stage2Row, Study, StudyPolicy, HIGH_RATE};
use rhoplan::range::RangePolicy;

use crate::error::{CliError, CliResult};
use crate::files::write_atomic;
use crate::font::{ensure_registered, FAMILY};

/// Size of the two-panel figures, in pixels.
const PANELS: (u32, u32) = (1400, 560);
/// Size of the Fig. 6 figures, in pixels.
const CALLS: (u32, u32) = (1200, 620);

/// Write every figure.
pub fn write_all(out: &Path, study: &Study, stage1: &Stage1, stage2: &[Stage2Row]) -> CliResult {
    ensure_registered();
    let per_robot = step_series(study, stage1, |s| s.collisions_per_robot.mean);
    let repeated = step_series(study, stage1, |s| s.repeated.mean);
    let title4 = format!(
        "Fig. 4 — mean collisions per robot at each step (stage 1, no avoidance; {} runs per ω)",
        study.sims
    );
    let title5 = format!(
        "Fig. 5 — repeated collisions per step, found again from the step before (stage 1; {} runs per ω)",
        study.sims
    );
    save(
        out,
        "fig4",
        PANELS,
        &Figure::Steps {
            title: &title4,
            y_desc: "collisions per robot",
            lines: &per_robot,
        },
    )?;
    save(
        out,
        "fig5",
        PANELS,
        &Figure::Steps {
            title: &title5,
            y_desc: "repeated collisions (pairs)",
            lines: &repeated,
        },
    )?;
    for (metric, name, what) in [
        (
            "cs",
            "fig6",
            "cs: calls of the collision avoidance function per run",
        ),
        (
            "cf",
            "fig6-cf",
            "cf: calls of the collision search function per run",
        ),
    ] {
        let series = call_series(study, stage2, metric);
        let title = format!(
            "Fig. 6{} — {what} (mean of {} runs, 95 % interval)",
            if metric == "cs" { "" } else { " (cf)" },
            study.sims
        );
        let y_desc = format!("{metric} per run");
        save(
            out,
            name,
            CALLS,
            &Figure::Calls {
                title: &title,
                y_desc: &y_desc,
                study,
                lines: &series,
            },
        )?;
    }
    Ok(())
}

type Area<DB> = DrawingArea<DB, Shift>;

fn drawing<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e:?}")
}

/// A figure to draw on any backend.
enum Figure<'a> {
    /// A two-panel figure of stage 1.
    Steps {
        title: &'a str,
        y_desc: &'a str,
        lines: &'a [StepLine],
    },
    /// A figure of stage 2 against ω.
    Calls {
        title: &'a str,
        y_desc: &'a str,
        study: &'a Study,
        lines: &'a [CallLine],
    },
    /// The radius sweep: one panel per metric against the radius.
    Radii {
        title: &'a str,
        labels: &'a [String],
        panels: &'a [(&'a str, Vec<CallLine>)],
    },
}

impl Figure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> anyhow::Result<()> {
        match *self {
            Figure::Steps {
                title,
                y_desc,
                lines,
            } => draw_steps(root, title, y_desc, lines),
            Figure::Calls {
                title,
                y_desc,
                study,
                lines,
            } => draw_calls(root, title, y_desc, study, lines),
            Figure::Radii {
                title,
                labels,
                panels,
            } => draw_radii(root, title, labels, panels),
        }
    }
}

/// Draw a figure twice, as SVG and as PNG, and write both atomically.
fn save(out: &Path, name: &str, (w, h): (u32, u32), figure: &Figure<'_>) -> CliResult {
    let fail = |e: anyhow::Error| CliError::failure(e.context(format!("{name}: cannot draw")));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(drawing).map_err(fail)?;
        figure.draw(&root).map_err(fail)?;
        root.present().map_err(drawing).map_err(fail)?;
    }
    let mut pixels = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(drawing).map_err(fail)?;
        figure.draw(&root).map_err(fail)?;
        root.present().map_err(drawing).map_err(fail)?;
    }
    write_atomic(&out.join(format!("{name}.svg")), |f| {
        f.write_all(svg.as_bytes())?;
        Ok(())
    })?;
    write_atomic(&out.join(format!("{name}.png")), |f| {
        let mut encoder = png::Encoder::new(f, w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(&pixels)?;
        writer.finish()?;
        Ok(())
    })
}

/// One line of a step figure: ω and (t, value) points.
struct StepLine {
    omega: f64,
    points: Vec<(f64, f64)>,
}

fn step_series(
    study: &Study,
    stage1: &Stage1,
    value: impl Fn(&rhoplan::experiments::Stage1Row) -> Option<f64>,
) -> Vec<StepLine> {
    (0..study.rates.len())
        .map(|rate| StepLine {
            omega: study.rates[rate],
            points: stage1
                .steps
                .iter()
                .filter(|s| s.rate == rate)
                .filter_map(|s| Some((f64::from(s.t), value(s)?)))
                .collect(),
        })
        .collect()
}

/// A colour along a viridis-like ramp (its yellow end left out: unreadable on white).
fn ramp(i: usize, n: usize) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (190.0, 200.0, 40.0),
    ];
    let x = if n <= 1 {
        0.0
    } else {
        i as f64 / (n - 1) as f64
    } * (STOPS.len() - 1) as f64;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round().clamp(0.0, 255.0) as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn omega_label(w: f64) -> String {
    format!("ω = {w} %")
}

/// The two-panel figure of stage 1: low rates left, high rates right, on one y scale.
fn draw_steps<DB: DrawingBackend>(
    root: &Area<DB>,
    title: &str,
    y_desc: &str,
    lines: &[StepLine],
) -> anyhow::Result<()> {
    let root = root
        .titled(title, (FAMILY, 22).into_font())
        .map_err(drawing)?;
    let panels = root.split_evenly((1, 2));
    let t_max = lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.0))
        .fold(1.0, f64::max);
    let y_max = lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.1))
        .fold(0.0, f64::max);
    let y_max = if y_max > 0.0 { y_max * 1.08 } else { 1.0 };
    let (lowest, highest) = (
        lines.first().map(|l| l.omega),
        lines.last().map(|l| l.omega),
    );
    for (panel, (caption, high)) in panels.iter().zip([
        (format!("(a) low rates, ω < {HIGH_RATE} %"), false),
        (format!("(b) high rates, ω ≥ {HIGH_RATE} %"), true),
    ]) {
        let mine: Vec<&StepLine> = lines
            .iter()
            .filter(|l| (l.omega >= HIGH_RATE) == high)
            .collect();
        let mut chart = ChartBuilder::on(panel)
            .caption(&caption, (FAMILY, 18))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_max, 0.0..y_max)
            .map_err(drawing)?;
        chart
            .configure_mesh()
            .x_desc("simulation step t")
            .y_desc(y_desc)
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| tick_text(*y))
            .label_style((FAMILY, 14))
            .axis_desc_style((FAMILY, 16))
            .bold_line_style(RGBColor(222, 222, 222))
            .light_line_style(WHITE)
            .draw()
            .map_err(drawing)?;
        if mine.is_empty() {
            chart
                .draw_series(std::iter::once(Text::new(
                    "no rate of the study in this band",
                    (t_max * 0.25, y_max * 0.5),
                    (FAMILY, 16).into_font(),
                )))
                .map_err(drawing)?;
            continue;
        }
        for (i, line) in mine.iter().enumerate() {
            let bold = Some(line.omega) == lowest || Some(line.omega) == highest;
            let color = ramp(i, mine.len());
            let style = color.stroke_width(if bold { 4 } else { 2 });
            chart
                .draw_series(LineSeries::new(line.points.iter().copied(), style))
                .map_err(drawing)?
                .label(omega_label(line.omega))
                .legend(move |(x, y)| {
                    PathElement::new(
                        vec![(x, y), (x + 24, y)],
                        color.stroke_width(if bold { 4 } else { 2 }),
                    )
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FAMILY, 14))
            .draw()
            .map_err(drawing)?;
    }
    Ok(())
}

/// One line of Fig. 6: a policy and, per rate index, (mean, low, high).
struct CallLine {
    label: String,
    policy: StudyPolicy,
    points: Vec<(usize, f64, f64, f64)>,
}

fn call_series(study: &Study, rows: &[Stage2Row], metric: &str) -> Vec<CallLine> {
    policy_lines(study, rows, |r| (r.policy, r.rate, r.metric(metric)))
}

/// One line per policy of `study`: per row of that policy, its x index and its interval
/// (`point` gives a row's policy index, x index and interval; rows without a mean are left out).
fn policy_lines<R>(
    study: &Study,
    rows: &[R],
    point: impl Fn(&R) -> (usize, usize, Option<&Interval>),
) -> Vec<CallLine> {
    study
        .policies
        .iter()
        .enumerate()
        .map(|(p, &policy)| CallLine {
            label: policy.label(),
            policy,
            points: rows
                .iter()
                .map(&point)
                .filter(|&(policy, _, _)| policy == p)
                .filter_map(|(_, x, i)| {
                    let i = i?;
                    let m = i.mean?;
                    Some((x, m, i.low().unwrap_or(m), i.high().unwrap_or(m)))
                })
                .collect(),
        })
        .collect()
}

/// Colours of the policies: `none` black as in the paper, the others distinct.
fn policy_color(policy: StudyPolicy, i: usize) -> RGBColor {
    const PALETTE: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    if policy == StudyPolicy::Range(RangePolicy::None) {
        BLACK
    } else {
        PALETTE[i % PALETTE.len()]
    }
}

/// "Nice" ticks 1, 2, 5 × 10^k from `lo` to `hi` (both > 0).
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let mut ticks = Vec::new();
    let mut k = lo.log10().floor() as i32;
    while 10f64.powi(k) <= hi && ticks.len() < 64 {
        for m in [1.0, 2.0, 5.0] {
            let v = m * 10f64.powi(k);
            if v >= lo && v <= hi {
                ticks.push(v);
            }
        }
        k += 1;
    }
    ticks
}

fn tick_text(v: f64) -> String {
    if v >= 1000.0 || v == v.round() {
        format!("{v:.0}")
    } else {
        format!("{}", (v * 1000.0).round() / 1000.0)
    }
}

/// Fig. 6: a metric against ω (categorical), one line per policy, a legend on the right.
fn draw_calls<DB: DrawingBackend>(
    root: &Area<DB>,
    title: &str,
    y_desc: &str,
    study: &Study,
    lines: &[CallLine],
) -> anyhow::Result<()> {
    let root = root
        .titled(title, (FAMILY, 22).into_font())
        .map_err(drawing)?;
    let (plot, legend) = root.split_horizontally(root.dim_in_pixel().0 as i32 - 270);
    let values: Vec<f64> = lines
        .iter()
        .flat_map(|l| l.points.iter().flat_map(|p| [p.1, p.3]))
        .collect();
    let positive: Vec<f64> = lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.1))
        .filter(|v| *v > 0.0)
        .collect();
    let lo = positive.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(0.0, f64::max).max(1e-9);
    let log = positive.len() > 1 && hi / lo > 20.0;
    let chart = CallChart {
        study,
        lines,
        log,
        floor: if log { lo / 1.5 } else { 0.0 },
    };
    if log {
        let y_desc = format!("{y_desc} (log scale)");
        let (bottom, top) = (lo / 1.5, hi * 1.3);
        let ticks = log_ticks(bottom, top);
        chart.draw(
            &plot,
            (bottom..top).log_scale().with_key_points(ticks),
            &y_desc,
        )?;
    } else {
        chart.draw(&plot, 0.0..hi * 1.08, y_desc)?;
    }
    // The legend, beside the plot.
    let font = (FAMILY, 15).into_font();
    legend
        .draw(&Text::new(
            "policy",
            (10, 30),
            font.clone().style(FontStyle::Bold),
        ))
        .map_err(drawing)?;
    for (i, line) in lines.iter().enumerate() {
        let color = policy_color(line.policy, i);
        let y0 = 60 + 26 * i as i32;
        let width = if line.policy == StudyPolicy::Range(RangePolicy::None) {
            3
        } else {
            2
        };
        legend
            .draw(&PathElement::new(
                vec![(10, y0), (40, y0)],
                color.stroke_width(width),
            ))
            .map_err(drawing)?;
        legend
            .draw(&Circle::new((25, y0), 3, color.filled()))
            .map_err(drawing)?;
        legend
            .draw(&Text::new(line.label.clone(), (48, y0 - 8), font.clone()))
            .map_err(drawing)?;
    }
    Ok(())
}

/// The plot of Fig. 6, on a linear or a logarithmic y axis.
struct CallChart<'a> {
    study: &'a Study,
    lines: &'a [CallLine],
    log: bool,
    /// On a log axis, values below this (a mean of 0) are drawn at it.
    floor: f64,
}

impl CallChart<'_> {
    fn draw<DB, Y>(&self, plot: &Area<DB>, y_range: Y, y_desc: &str) -> anyhow::Result<()>
    where
        DB: DrawingBackend,
        Y: AsRangedCoord<Value = f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let n = self.study.rates.len();
        let rates = &self.study.rates;
        let mut chart = ChartBuilder::on(plot)
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(70)
            .build_cartesian_2d(-0.5..n as f64 - 0.5, y_range)
            .map_err(drawing)?;
        let x_label = |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < rates.len() {
                format!("{}", rates[i as usize])
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .x_desc("ω: rate of map change, % of obstacles per step (categorical axis)")
            .y_desc(y_desc)
            .x_labels(n)
            .x_label_formatter(&x_label)
            .y_label_formatter(&|v| tick_text(*v))
            .label_style((FAMILY, 14))
            .axis_desc_style((FAMILY, 16))
            .bold_line_style(RGBColor(222, 222, 222))
            .light_line_style(WHITE)
            .draw()
            .map_err(drawing)?;
        let y = |v: f64| if self.log { v.max(self.floor) } else { v };
        let count = self.lines.len();
        for (i, line) in self.lines.iter().enumerate() {
            let color = policy_color(line.policy, i);
            let width = if line.policy == StudyPolicy::Range(RangePolicy::None) {
                3
            } else {
                2
            };
            // Nudge the lines apart a little so that the intervals do not hide each other.
            let dx = if count > 1 {
                (i as f64 / (count - 1) as f64 - 0.5) * 0.24
            } else {
                0.0
            };
            let pts: Vec<(f64, f64)> = line
                .points
                .iter()
                .map(|p| (p.0 as f64 + dx, y(p.1)))
                .collect();
            chart
                .draw_series(LineSeries::new(
                    pts.iter().copied(),
                    color.stroke_width(width),
                ))
                .map_err(drawing)?;
            chart
                .draw_series(line.points.iter().map(|p| {
                    ErrorBar::new_vertical(
                        p.0 as f64 + dx,
                        y(p.2),
                        y(p.1),
                        y(p.3),
                        color.stroke_width(1),
                        6,
                    )
                }))
                .map_err(drawing)?;
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(drawing)?;
        }
        Ok(())
    }
}

/// Size of the radius-sweep figure, in pixels.
const RADII: (u32, u32) = (1500, 560);

/// Write `radius-sweep.svg` and `.png`.
pub fn write_sweep(
    out: &Path,
    study: &Study,
    radii: &[rhoplan::belief::Radius],
    rows: &[super::sweep::SweepRow],
) -> CliResult {
    ensure_registered();
    let labels: Vec<String> = radii.iter().map(|&r| super::sweep::label(r)).collect();
    let panels: Vec<(&str, Vec<CallLine>)> = super::sweep::SWEPT
        .iter()
        .map(|&(metric, desc)| {
            let lines = policy_lines(study, rows, |r| (r.policy, r.radius, r.metric(metric)));
            (desc, lines)
        })
        .collect();
    let title = format!(
        "Limited visibility and communication — per run against the radius (mean over every \
         ω and {} runs per ω, 95 % interval)",
        study.sims
    );
    save(
        out,
        "radius-sweep",
        RADII,
        &Figure::Radii {
            title: &title,
            labels: &labels,
            panels: &panels,
        },
    )
}

/// The radius sweep: three panels side by side (linear y from 0), a legend on the right.
fn draw_radii<DB: DrawingBackend>(
    root: &Area<DB>,
    title: &str,
    labels: &[String],
    panels: &[(&str, Vec<CallLine>)],
) -> anyhow::Result<()> {
    let root = root
        .titled(title, (FAMILY, 20).into_font())
        .map_err(drawing)?;
    let (plots, legend) = root.split_horizontally(root.dim_in_pixel().0 as i32 - 230);
    let areas = plots.split_evenly((1, panels.len().max(1)));
    let n = labels.len();
    for (area, (y_desc, lines)) in areas.iter().zip(panels) {
        let hi = lines
            .iter()
            .flat_map(|l| l.points.iter().map(|p| p.3.max(p.1)))
            .fold(0.0, f64::max)
            .max(1.0);
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5..n as f64 - 0.5, 0.0..hi * 1.08)
            .map_err(drawing)?;
        let x_label = |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < n {
                labels[i as usize].clone()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .x_desc("radius, cells (categorical axis)")
            .y_desc(*y_desc)
            .x_labels(n)
            .x_label_formatter(&x_label)
            .y_label_formatter(&|v| tick_text(*v))
            .label_style((FAMILY, 13))
            .axis_desc_style((FAMILY, 15))
            .bold_line_style(RGBColor(222, 222, 222))
            .light_line_style(WHITE)
            .draw()
            .map_err(drawing)?;
        let count = lines.len();
        for (i, line) in lines.iter().enumerate() {
            let color = policy_color(line.policy, i);
            let dx = if count > 1 {
                (i as f64 / (count - 1) as f64 - 0.5) * 0.24
            } else {
                0.0
            };
            let pts: Vec<(f64, f64)> = line.points.iter().map(|p| (p.0 as f64 + dx, p.1)).collect();
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
                .map_err(drawing)?;
            chart
                .draw_series(line.points.iter().map(|p| {
                    ErrorBar::new_vertical(p.0 as f64 + dx, p.2, p.1, p.3, color.stroke_width(1), 6)
                }))
                .map_err(drawing)?;
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(drawing)?;
        }
    }
    let font = (FAMILY, 15).into_font();
    legend
        .draw(&Text::new(
            "policy",
            (10, 30),
            font.clone().style(FontStyle::Bold),
        ))
        .map_err(drawing)?;
    for (i, line) in panels
        .first()
        .map_or(&[][..], |p| &p.1[..])
        .iter()
        .enumerate()
    {
        let color = policy_color(line.policy, i);
        let y0 = 60 + 26 * i as i32;
        legend
            .draw(&PathElement::new(
                vec![(10, y0), (40, y0)],
                color.stroke_width(2),
            ))
            .map_err(drawing)?;
        legend
            .draw(&Text::new(line.label.clone(), (48, y0 - 8), font.clone()))
            .map_err(drawing)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_nice() {
        assert_eq!(
            log_ticks(3.0, 600.0),
            vec![5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0]
        );
        assert_eq!(tick_text(0.5), "0.5");
        assert_eq!(tick_text(200.0), "200");
        assert_eq!(ramp(0, 3), RGBColor(68, 1, 84));
    }
}
