//! The study's figures, each as SVG and PNG (plotters, the embedded DejaVu Sans):
//!
//! - `fig4`: mean collisions per robot against the step, one line per ω, in two panels (a: low
//!   rates ω < 5 %, b: high rates ω ≥ 5 %), the lowest and highest ω bold (the paper's Fig. 4);
//! - `fig4c`: the realised share p of stage 1's predictions against their time to collision τ
//!   (binned by powers of two), one line per band of ω with 95 % intervals (the paper's
//!   premise: a collision predicted far ahead comes true less often);
//! - `fig5`: the same for the repeated collisions per step (Fig. 5);
//! - `fig6`: mean cs per run against ω, one line per policy, with 95 % intervals (Fig. 6);
//! - `fig6-cf`: the same for cf;
//! - `fig6-paired`: the paired difference cs(policy) − cs(none) per run against ω, with the
//!   95 % interval of the paired differences (the same simulations under both policies);
//! - `radius-sweep` (with `--radius-sweep`): cs, safety waits and surprises per run against the
//!   visibility/communication radius on a logarithmic axis (of 1 + R), three panels, one line
//!   per policy, 95 % intervals.
//!
//! Each figure carries its title, and the report a caption. Fig. 6 draws a panel per family of
//! policies (the fixed ranges, the adaptive tables, the time windows), each against `none` on
//! one shared y axis, so that no two lines of a panel share a colour. Lines are told apart by colour
//! (the Okabe–Ito palette, safe for colour-blind readers), dash pattern and marker together,
//! so that a grey print or a reader who does not see hues still tells every line apart. ω is
//! on a categorical axis (equal spacing, labelled by the study's rates) because the rates span
//! 0.04 to 60. The y axis of fig6 is logarithmic when the means span more than 20×, linear
//! otherwise.

use std::path::Path;

use plotters::chart::MeshStyle;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use rhoplan::experiments::{Interval, PremiseBand, Stage1, Study, StudyPolicy, HIGH_RATE};
use rhoplan::metrics::TTC_BINS;

use rhoplan_draw::font::{ensure_registered, FAMILY};
use rhoplan_draw::{drawing, render, Chart};

use super::Results;
use crate::error::{CliError, CliResult};
use crate::files::write_atomic;

/// Size of the two-panel figures, in pixels.
const PANELS: (u32, u32) = (1400, 540);
/// Size of one panel of the Fig. 6 figures, in pixels.
const CALLS: (u32, u32) = (1250, 560);

/// Height of a figure's title, in pixels.
const TITLE: u32 = 44;

/// The size of a Fig. 6 figure of `study`: a panel per family of its policies.
fn calls_size(study: &Study) -> (u32, u32) {
    let panels = families(&study.policies).len().max(1) as u32;
    (CALLS.0, CALLS.1 * panels)
}

/// The families of policies that Fig. 6 draws in panels of their own, each against `none`:
/// the fixed ranges, the adaptive tables (Table II, its oracle, the derived and empirical
/// tables), the time windows, and any other; per family its name and the indices of its
/// policies in `policies` (`none` in none of them). Families without a policy are left out.
fn families(policies: &[StudyPolicy]) -> Vec<(&'static str, Vec<usize>)> {
    use rhoplan::experiments::PolicyKind;
    use rhoplan::range::RangePolicy;
    let family = |p: &StudyPolicy| match p.kind {
        PolicyKind::Range(RangePolicy::Fixed(_)) => 0,
        PolicyKind::Range(RangePolicy::Adaptive(_))
        | PolicyKind::AdaptiveDerived
        | PolicyKind::AdaptiveEmpirical => 1,
        PolicyKind::Range(RangePolicy::Window(_)) | PolicyKind::WindowDerived => 2,
        PolicyKind::Range(RangePolicy::None) => 3,
    };
    let names = [
        "fixed ranges ρ",
        "adaptive tables",
        "time windows W",
        "other",
    ];
    (0..names.len())
        .map(|f| {
            let members = (0..policies.len())
                .filter(|&i| !policies[i].is_baseline() && family(&policies[i]) == f)
                .collect();
            (names[f], members)
        })
        .filter(|(_, m): &(_, Vec<usize>)| !m.is_empty())
        .collect()
}

/// The Okabe–Ito palette without its yellow (unreadable on white) and black (kept for
/// `none`, black in the paper too): vermillion, blue, bluish green, reddish purple, orange,
/// sky blue, and a dark grey.
const OKABE_ITO: [RGBColor; 7] = [
    RGBColor(213, 94, 0),
    RGBColor(0, 114, 178),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(90, 90, 90),
];

/// How a line is dashed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Dash {
    Solid,
    Dashed,
    Dotted,
    Long,
}

/// The marker at each point of a line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Marker {
    Circle,
    Triangle,
    Square,
    Cross,
    OpenCircle,
}

/// The look of one line.
#[derive(Debug, Clone, Copy, PartialEq)]
struct LineLook {
    color: RGBColor,
    dash: Dash,
    marker: Marker,
    width: u32,
}

const DASHES: [Dash; 4] = [Dash::Solid, Dash::Dashed, Dash::Dotted, Dash::Long];
const MARKERS: [Marker; 5] = [
    Marker::Triangle,
    Marker::Square,
    Marker::Circle,
    Marker::Cross,
    Marker::OpenCircle,
];

impl LineLook {
    /// The j-th look of a set of lines: colour, dash and marker cycle with periods 7, 4 and 5,
    /// so the first 140 looks are all different and neighbours differ in all three.
    fn nth(j: usize, width: u32) -> Self {
        Self {
            color: OKABE_ITO[j % OKABE_ITO.len()],
            dash: DASHES[j % DASHES.len()],
            marker: MARKERS[j % MARKERS.len()],
            width,
        }
    }

    /// The look of the policies of a figure: `none` solid black and bold, as in the paper;
    /// the others by their place among the rest.
    fn of_policies(policies: &[StudyPolicy]) -> Vec<LineLook> {
        Self::with_baseline(policies.iter().map(|p| p.is_baseline()))
    }

    /// The looks of lines of which some are a baseline (`true`): those solid black and bold,
    /// the others by their place among the rest.
    fn with_baseline(baseline: impl IntoIterator<Item = bool>) -> Vec<LineLook> {
        let mut j = 0;
        baseline
            .into_iter()
            .map(|base| {
                if base {
                    LineLook {
                        color: BLACK,
                        dash: Dash::Solid,
                        marker: Marker::Circle,
                        width: 3,
                    }
                } else {
                    j += 1;
                    LineLook::nth(j - 1, 2)
                }
            })
            .collect()
    }
}

/// Draw `points` (in chart coordinates) as one line of `look`, markers at every point.
fn draw_line<DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    points: &[(f64, f64)],
    look: LineLook,
) -> anyhow::Result<()>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let style = look.color.stroke_width(look.width);
    let pts = points.to_vec();
    match look.dash {
        Dash::Solid => chart.draw_series(LineSeries::new(pts, style)).map(drop),
        Dash::Dashed => chart
            .draw_series(DashedLineSeries::new(pts, 10, 6, style))
            .map(drop),
        Dash::Dotted => chart
            .draw_series(DashedLineSeries::new(pts, 2, 5, style))
            .map(drop),
        Dash::Long => chart
            .draw_series(DashedLineSeries::new(pts, 18, 6, style))
            .map(drop),
    }
    .map_err(drawing)?;
    let fill = look.color.filled();
    let thin = look.color.stroke_width(2);
    let at = points.iter().copied();
    match look.marker {
        Marker::Circle => chart
            .draw_series(at.map(|p| EmptyElement::at(p) + Circle::new((0, 0), 4, fill)))
            .map(drop),
        Marker::OpenCircle => chart
            .draw_series(at.map(|p| EmptyElement::at(p) + Circle::new((0, 0), 4, thin)))
            .map(drop),
        Marker::Triangle => chart
            .draw_series(at.map(|p| EmptyElement::at(p) + TriangleMarker::new((0, 0), 5, fill)))
            .map(drop),
        Marker::Square => chart
            .draw_series(at.map(|p| EmptyElement::at(p) + Rectangle::new([(-4, -4), (4, 4)], fill)))
            .map(drop),
        Marker::Cross => chart
            .draw_series(at.map(|p| EmptyElement::at(p) + Cross::new((0, 0), 5, thin)))
            .map(drop),
    }
    .map_err(drawing)
}

/// A legend entry: a short stretch of the line with its marker, and the label, at pixel row
/// `y` of `area`.
fn legend_entry<DB: DrawingBackend>(
    area: &Area<DB>,
    y: i32,
    look: LineLook,
    label: &str,
) -> anyhow::Result<()> {
    let style = look.color.stroke_width(look.width);
    let segment = vec![(8, y), (52, y)];
    match look.dash {
        Dash::Solid => area.draw(&PathElement::new(segment, style)),
        Dash::Dashed => area.draw(&DashedPathElement::new(segment, 10, 6, style)),
        Dash::Dotted => area.draw(&DashedPathElement::new(segment, 2, 5, style)),
        Dash::Long => area.draw(&DashedPathElement::new(segment, 18, 6, style)),
    }
    .map_err(drawing)?;
    let (fill, thin, c) = (look.color.filled(), look.color.stroke_width(2), (30, y));
    match look.marker {
        Marker::Circle => area.draw(&Circle::new(c, 4, fill)),
        Marker::OpenCircle => area.draw(&Circle::new(c, 4, thin)),
        Marker::Triangle => area.draw(&TriangleMarker::new(c, 5, fill)),
        Marker::Square => area.draw(&Rectangle::new([(26, y - 4), (34, y + 4)], fill)),
        Marker::Cross => area.draw(&Cross::new(c, 5, thin)),
    }
    .map_err(drawing)?;
    area.draw(&Text::new(
        label.to_string(),
        (60, y - 8),
        (FAMILY, 15).into_font(),
    ))
    .map_err(drawing)
}

/// Write every figure.
pub fn write_all(out: &Path, results: &Results) -> CliResult {
    ensure_registered();
    let (study, stage1) = (results.study, &results.stage1);
    let per_robot = step_series(study, stage1, |s| s.collisions_per_robot.mean);
    let repeated = step_series(study, stage1, |s| s.repeated.mean);
    save(
        out,
        "fig4",
        PANELS,
        "Fig. 4: collisions per robot at each step of stage 1, one line per ω (a: ω < 5 %, b: ω ≥ 5 %)",
        &Figure::Steps {
            y_desc: "collisions per robot",
            lines: &per_robot,
        },
    )?;
    save(
        out,
        "fig4c",
        CALLS,
        "Fig. 4c: realised share of stage 1's predictions against the time to collision, per band of ω",
        &Figure::Premise {
            bands: &results.premise.bands,
        },
    )?;
    save(
        out,
        "fig5",
        PANELS,
        "Fig. 5: repeated collisions per step of stage 1, one line per ω (a: ω < 5 %, b: ω ≥ 5 %)",
        &Figure::Steps {
            y_desc: "repeated collisions (pairs)",
            lines: &repeated,
        },
    )?;
    for (metric, name, what) in [
        ("cs", "fig6", "calls of the collision avoidance function"),
        ("cf", "fig6-cf", "calls of the collision search function"),
    ] {
        let series = call_series(results, metric);
        let y_desc = format!("{metric} per run");
        let title = format!("Fig. 6: {metric}, {what}, per run against ω (mean, 95 % interval)");
        save(
            out,
            name,
            calls_size(study),
            &title,
            &Figure::Calls {
                y_desc: &y_desc,
                study,
                lines: &series,
                paired: false,
            },
        )?;
    }
    let paired = paired_series(results, "cs");
    save(
        out,
        "fig6-paired",
        calls_size(study),
        "Fig. 6, paired: cs(policy) − cs(none) on the same simulations, against ω",
        &Figure::Calls {
            y_desc: "cs(policy) − cs(none) per run, paired",
            study,
            lines: &paired,
            paired: true,
        },
    )
}

type Area<DB> = DrawingArea<DB, Shift>;

/// A figure to draw on any backend.
enum Figure<'a> {
    /// A two-panel figure of stage 1.
    Steps {
        y_desc: &'a str,
        lines: &'a [StepLine],
    },
    /// A figure of stage 2 against ω (`paired`: differences against `none`, a zero line), one
    /// panel per family of policies.
    Calls {
        y_desc: &'a str,
        study: &'a Study,
        lines: &'a [CallLine],
        paired: bool,
    },
    /// Stage 1's shares by time to collision, one line per band of ω.
    Premise { bands: &'a [PremiseBand] },
    /// The radius sweep: one panel per metric against the radius.
    Radii {
        radii: &'a [f64],
        labels: &'a [String],
        panels: &'a [(&'a str, Vec<CallLine>)],
    },
}

impl Chart for Figure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> anyhow::Result<()> {
        match *self {
            Figure::Steps { y_desc, lines } => draw_steps(root, y_desc, lines),
            Figure::Premise { bands } => draw_premise(root, bands),
            Figure::Calls {
                y_desc,
                study,
                lines,
                paired,
            } => draw_calls(root, y_desc, study, lines, paired),
            Figure::Radii {
                radii,
                labels,
                panels,
            } => draw_radii(root, radii, labels, panels),
        }
    }
}

/// A figure under its title.
struct Titled<'a> {
    title: &'a str,
    figure: &'a Figure<'a>,
}

impl Chart for Titled<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> anyhow::Result<()> {
        let (head, body) = root.split_vertically(TITLE);
        head.draw(&Text::new(
            self.title.to_string(),
            (16, 12),
            (FAMILY, 20).into_font().style(FontStyle::Bold),
        ))
        .map_err(drawing)?;
        self.figure.draw(&body)
    }
}

/// Draw a figure under `title` twice, as SVG and as PNG, and write both atomically.
fn save(out: &Path, name: &str, (w, h): (u32, u32), title: &str, figure: &Figure<'_>) -> CliResult {
    let fail = |e: anyhow::Error| CliError::failure(e.context(format!("{name}: cannot draw")));
    let drawn = render((w, h + TITLE), &Titled { title, figure }).map_err(fail)?;
    write_atomic(&out.join(format!("{name}.svg")), |f| {
        f.write_all(drawn.svg.as_bytes())?;
        Ok(())
    })?;
    write_atomic(&out.join(format!("{name}.png")), |f| {
        f.write_all(&drawn.png)?;
        Ok(())
    })
}

/// The mesh of every figure: tick labels at `size` points (the y axis's as [`tick_text`]),
/// axis names 2 points larger, light grey major lines and no minor ones.
fn styled<'m, 'a, 'b, X, Y, DB>(
    mesh: &'m mut MeshStyle<'a, 'b, X, Y, DB>,
    size: u32,
) -> &'m mut MeshStyle<'a, 'b, X, Y, DB>
where
    X: Ranged,
    Y: Ranged<ValueType = f64>,
    DB: DrawingBackend,
{
    mesh.y_label_formatter(&|v| tick_text(*v))
        .label_style((FAMILY, size))
        .axis_desc_style((FAMILY, size + 2))
        .bold_line_style(RGBColor(222, 222, 222))
        .light_line_style(WHITE)
}

/// `pick` (`f64::max` or `f64::min`) folded from `start` over `value` of every point of
/// every line.
fn extreme<L: Points>(
    lines: &[L],
    value: impl Fn(&L::Point) -> f64,
    start: f64,
    pick: fn(f64, f64) -> f64,
) -> f64 {
    lines
        .iter()
        .flat_map(|l| l.points())
        .map(value)
        .fold(start, pick)
}

/// A line of a figure: its points.
trait Points {
    /// One point.
    type Point;
    /// The points, in drawing order.
    fn points(&self) -> &[Self::Point];
}

impl Points for StepLine {
    type Point = (f64, f64);
    fn points(&self) -> &[(f64, f64)] {
        &self.points
    }
}

impl Points for CallLine {
    type Point = (usize, f64, f64, f64);
    fn points(&self) -> &[(usize, f64, f64, f64)] {
        &self.points
    }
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

fn omega_label(w: f64) -> String {
    format!("ω = {w} %")
}

/// The two-panel figure of stage 1: low rates left, high rates right, on one y scale. In each
/// panel every rate has its own colour and dash; markers are left out (150 steps a line), and
/// the study's lowest and highest ω are bold, as in the paper.
fn draw_steps<DB: DrawingBackend>(
    root: &Area<DB>,
    y_desc: &str,
    lines: &[StepLine],
) -> anyhow::Result<()> {
    let panels = root.split_evenly((1, 2));
    let t_max = extreme(lines, |p| p.0, 1.0, f64::max);
    let y_max = extreme(lines, |p| p.1, 0.0, f64::max);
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
        styled(
            chart
                .configure_mesh()
                .x_desc("simulation step t")
                .y_desc(y_desc)
                .x_label_formatter(&|x| format!("{x:.0}")),
            14,
        )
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
            let look = LineLook::nth(i, if bold { 4 } else { 2 });
            let style = look.color.stroke_width(look.width);
            let pts = line.points.clone();
            let legend = move |(x, y): (i32, i32)| {
                let seg = vec![(x, y), (x + 28, y)];
                match look.dash {
                    Dash::Solid => DashedPathElement::new(seg, 1000, 1, style),
                    Dash::Dashed => DashedPathElement::new(seg, 10, 6, style),
                    Dash::Dotted => DashedPathElement::new(seg, 2, 5, style),
                    Dash::Long => DashedPathElement::new(seg, 18, 6, style),
                }
            };
            let series = match look.dash {
                Dash::Solid => chart.draw_series(LineSeries::new(pts, style)),
                Dash::Dashed => chart.draw_series(DashedLineSeries::new(pts, 10, 6, style)),
                Dash::Dotted => chart.draw_series(DashedLineSeries::new(pts, 2, 5, style)),
                Dash::Long => chart.draw_series(DashedLineSeries::new(pts, 18, 6, style)),
            }
            .map_err(drawing)?;
            series.label(omega_label(line.omega)).legend(legend);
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

/// Fig. 4c: per band of ω, the realised share against the bin of τ (a categorical axis, the
/// bins doubling), each point with its 95 % interval as a vertical bar; bins with fewer than
/// [`rhoplan::experiments::MIN_REPORTED`] predictions are left out. `ω = 0` is black and bold (nothing fails to happen there).
fn draw_premise<DB: DrawingBackend>(root: &Area<DB>, bands: &[PremiseBand]) -> anyhow::Result<()> {
    let (plot, legend) = root.split_horizontally(root.dim_in_pixel().0 as i32 - 300);
    let last = (TTC_BINS - 1) as f64;
    let mut chart = ChartBuilder::on(&plot)
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(64)
        .build_cartesian_2d(-0.3..last + 0.3, 0.0..1.05)
        .map_err(drawing)?;
    styled(
        chart
            .configure_mesh()
            .x_desc("time to collision τ at the first sighting (steps)")
            .y_desc("share of predictions that happened")
            .x_labels(TTC_BINS)
            .x_label_formatter(&|x| {
                let bin = x.round();
                if (x - bin).abs() < 1e-6 && bin >= 0.0 {
                    super::tables::ttc_label(bin as usize)
                } else {
                    String::new()
                }
            }),
        14,
    )
    .draw()
    .map_err(drawing)?;
    let looks = LineLook::with_baseline(
        bands
            .iter()
            .map(|b| b.label == rhoplan::experiments::BANDS[0].0),
    );
    for (band, &look) in bands.iter().zip(&looks) {
        let shares: Vec<(f64, &rhoplan::experiments::Share)> = band
            .ttc
            .iter()
            .enumerate()
            .filter(|(_, s)| s.predicted >= rhoplan::experiments::MIN_REPORTED)
            .map(|(bin, s)| (bin as f64, s))
            .collect();
        let bars = shares.iter().filter_map(|&(x, s)| {
            let (low, high) = (s.low()?, s.high()?);
            Some(PathElement::new(
                vec![(x, low), (x, high)],
                look.color.stroke_width(1),
            ))
        });
        chart.draw_series(bars).map_err(drawing)?;
        let points: Vec<(f64, f64)> = shares
            .iter()
            .filter_map(|&(x, s)| Some((x, s.share()?)))
            .collect();
        draw_line(&mut chart, &points, look)?;
    }
    legend
        .draw(&Text::new(
            "band of ω (%)".to_string(),
            (8, 30),
            (FAMILY, 15).into_font().style(FontStyle::Bold),
        ))
        .map_err(drawing)?;
    for (i, (band, &look)) in bands.iter().zip(&looks).enumerate() {
        legend_entry(&legend, 60 + 26 * i as i32, look, band.label)?;
    }
    Ok(())
}

/// One line of Fig. 6: a policy and, per x index, (mean, low, high).
#[derive(Clone)]
struct CallLine {
    label: String,
    policy: StudyPolicy,
    points: Vec<(usize, f64, f64, f64)>,
}

fn call_series(results: &Results, metric: &str) -> Vec<CallLine> {
    policy_lines(results.study, &results.stage2, |r| {
        (r.policy, r.rate, r.metric(metric).copied())
    })
}

/// The paired differences metric(policy) − metric(none) per rate, for every policy but `none`
/// (none at all without a `none`).
fn paired_series(results: &Results, metric: &str) -> Vec<CallLine> {
    let study = results.study;
    let Some(none) = study.baseline() else {
        return Vec::new();
    };
    let points: Vec<(usize, usize, Interval)> = (0..study.policies.len())
        .filter(|&p| p != none)
        .flat_map(|p| {
            (0..study.rates.len())
                .map(move |rate| (p, rate, results.paired.difference(rate, p, none, metric)))
        })
        .collect();
    policy_lines(study, &points, |&(p, rate, i)| (p, rate, Some(i)))
        .into_iter()
        .filter(|l| !l.policy.is_baseline())
        .collect()
}

/// One line per policy of `study`: per row of that policy, its x index and its interval
/// (`point` gives a row's policy index, x index and interval; rows without a mean are left out).
fn policy_lines<R>(
    study: &Study,
    rows: &[R],
    point: impl Fn(&R) -> (usize, usize, Option<Interval>),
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
    if v.abs() >= 1000.0 || v == v.round() {
        format!("{v:.0}")
    } else {
        format!("{}", (v * 1000.0).round() / 1000.0)
    }
}

/// Fig. 6: a metric against ω (categorical), a panel per family of policies
/// ([`families`]), each with `none` (unless `paired`) and a legend on the right. Every panel
/// has the same y axis, and within a panel no two lines share a colour.
fn draw_calls<DB: DrawingBackend>(
    root: &Area<DB>,
    y_desc: &str,
    study: &Study,
    lines: &[CallLine],
    paired: bool,
) -> anyhow::Result<()> {
    let body = root;
    let mut panels: Vec<(&str, Vec<&CallLine>)> = families(&study.policies)
        .into_iter()
        .map(|(name, members)| {
            let chosen: Vec<&CallLine> = lines
                .iter()
                .filter(|l| {
                    let at = study.policies.iter().position(|&p| p == l.policy);
                    l.policy.is_baseline() || at.is_some_and(|i| members.contains(&i))
                })
                .collect();
            (name, chosen)
        })
        .filter(|(_, chosen)| chosen.iter().any(|l| !l.policy.is_baseline()))
        .collect();
    if panels.is_empty() {
        panels.push(("", lines.iter().collect()));
    }
    let scale = Scale::of(lines, paired);
    let areas = body.split_evenly((panels.len(), 1));
    for (area, (name, chosen)) in areas.iter().zip(&panels) {
        let (plot, legend) = area.split_horizontally(area.dim_in_pixel().0 as i32 - 300);
        // Within the panel: `none` black and bold, the others by their place in it.
        let mut j = 0;
        let looks: Vec<LineLook> = chosen
            .iter()
            .map(|l| {
                if l.policy.is_baseline() {
                    LineLook::of_policies(&[l.policy])[0]
                } else {
                    j += 1;
                    LineLook::nth(j - 1, 2)
                }
            })
            .collect();
        let owned: Vec<CallLine> = chosen.iter().map(|&l| l.clone()).collect();
        let chart = CallChart {
            study,
            lines: &owned,
            looks: &looks,
            log: scale.log,
            floor: scale.floor,
            zero_line: paired,
        };
        scale.draw(&chart, &plot, y_desc)?;
        draw_legend(&legend, name, &owned, &looks)?;
    }
    Ok(())
}

/// The y axis every panel of a Fig. 6 figure shares: linear, or logarithmic where the means
/// span more than 20× (not for paired differences).
struct Scale {
    log: bool,
    lo: f64,
    hi: f64,
    floor: f64,
}

impl Scale {
    fn of(lines: &[CallLine], paired: bool) -> Self {
        if paired {
            let lo = extreme(lines, |p| p.2, 0.0, f64::min);
            let hi = extreme(lines, |p| p.3, 0.0, f64::max);
            let pad = (hi - lo).max(1.0) * 0.06;
            return Self {
                log: false,
                lo: lo - pad,
                hi: hi + pad,
                floor: 0.0,
            };
        }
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
        if positive.len() > 1 && hi / lo > 20.0 {
            Self {
                log: true,
                lo: lo / 1.5,
                hi: hi * 1.3,
                floor: lo / 1.5,
            }
        } else {
            Self {
                log: false,
                lo: 0.0,
                hi: hi * 1.08,
                floor: 0.0,
            }
        }
    }

    fn draw<DB: DrawingBackend>(
        &self,
        chart: &CallChart<'_>,
        plot: &Area<DB>,
        y_desc: &str,
    ) -> anyhow::Result<()> {
        if self.log {
            let y_desc = format!("{y_desc} (log scale)");
            let ticks = log_ticks(self.lo, self.hi);
            chart.draw(
                plot,
                (self.lo..self.hi).log_scale().with_key_points(ticks),
                &y_desc,
            )
        } else {
            chart.draw(plot, self.lo..self.hi, y_desc)
        }
    }
}

/// The legend of a panel's policies, in a column of its own, under the panel's name.
fn draw_legend<DB: DrawingBackend>(
    legend: &Area<DB>,
    name: &str,
    lines: &[CallLine],
    looks: &[LineLook],
) -> anyhow::Result<()> {
    let head = if name.is_empty() {
        "policy".to_string()
    } else {
        name.to_string()
    };
    legend
        .draw(&Text::new(
            head,
            (8, 30),
            (FAMILY, 15).into_font().style(FontStyle::Bold),
        ))
        .map_err(drawing)?;
    for (i, (line, &look)) in lines.iter().zip(looks).enumerate() {
        legend_entry(legend, 60 + 26 * i as i32, look, &line.label)?;
    }
    Ok(())
}

/// The plot of Fig. 6, on a linear or a logarithmic y axis.
#[derive(Clone, Copy)]
struct CallChart<'a> {
    study: &'a Study,
    lines: &'a [CallLine],
    looks: &'a [LineLook],
    log: bool,
    /// On a log axis, values below this (a mean of 0) are drawn at it.
    floor: f64,
    /// Draw y = 0 (the paired differences' "no change").
    zero_line: bool,
}

impl CallChart<'_> {
    fn draw<DB, Y>(&self, plot: &Area<DB>, y_range: Y, y_desc: &str) -> anyhow::Result<()>
    where
        DB: DrawingBackend,
        Y: AsRangedCoord<Value = f64>,
        Y::CoordDescType: ValueFormatter<f64> + Ranged<ValueType = f64>,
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
        styled(
            chart
                .configure_mesh()
                .x_desc("ω: rate of map change, % of obstacles per step (categorical axis)")
                .y_desc(y_desc)
                .x_labels(n)
                .x_label_formatter(&x_label),
            14,
        )
        .draw()
        .map_err(drawing)?;
        if self.zero_line {
            chart
                .draw_series(LineSeries::new(
                    [(-0.5, 0.0), (n as f64 - 0.5, 0.0)],
                    BLACK.stroke_width(2),
                ))
                .map_err(drawing)?;
        }
        let y = |v: f64| if self.log { v.max(self.floor) } else { v };
        let count = self.lines.len();
        for (i, (line, &look)) in self.lines.iter().zip(self.looks).enumerate() {
            // Nudge the lines apart a little so that the intervals do not hide each other.
            let dx = if count > 1 {
                (i as f64 / (count - 1) as f64 - 0.5) * 0.3
            } else {
                0.0
            };
            let pts: Vec<(f64, f64)> = line
                .points
                .iter()
                .map(|p| (p.0 as f64 + dx, y(p.1)))
                .collect();
            chart
                .draw_series(line.points.iter().map(|p| {
                    ErrorBar::new_vertical(
                        p.0 as f64 + dx,
                        y(p.2),
                        y(p.1),
                        y(p.3),
                        look.color.stroke_width(1),
                        6,
                    )
                }))
                .map_err(drawing)?;
            draw_line(&mut chart, &pts, look)?;
        }
        Ok(())
    }
}

/// Size of the radius-sweep figure, in pixels.
const RADII: (u32, u32) = (1550, 560);

/// Where a radius sits on the sweep's logarithmic axis: at 1 + R for a finite radius;
/// `global` half a decade beyond the largest finite one.
fn radius_position(radius: rhoplan::belief::Radius, largest: f64) -> f64 {
    match radius {
        rhoplan::belief::Radius::Cells(r) => 1.0 + r,
        rhoplan::belief::Radius::Global => (1.0 + largest) * 10f64.sqrt(),
    }
}

/// Write `radius-sweep.svg` and `.png`.
pub fn write_sweep(
    out: &Path,
    study: &Study,
    radii: &[rhoplan::belief::Radius],
    rows: &[super::sweep::SweepRow],
) -> CliResult {
    ensure_registered();
    let largest = radii
        .iter()
        .filter_map(|r| match r {
            rhoplan::belief::Radius::Cells(c) => Some(*c),
            rhoplan::belief::Radius::Global => None,
        })
        .fold(0.0, f64::max);
    let positions: Vec<f64> = radii.iter().map(|&r| radius_position(r, largest)).collect();
    let labels: Vec<String> = radii.iter().map(|&r| super::sweep::label(r)).collect();
    let panels: Vec<(&str, Vec<CallLine>)> = super::sweep::SWEPT
        .iter()
        .map(|&(metric, desc)| {
            let lines = policy_lines(study, rows, |r| {
                (r.policy, r.radius, r.metric(metric).copied())
            });
            (desc, lines)
        })
        .collect();
    save(
        out,
        "radius-sweep",
        RADII,
        "cs, safety waits and surprises per run against the visibility and communication radius",
        &Figure::Radii {
            radii: &positions,
            labels: &labels,
            panels: &panels,
        },
    )
}

/// The radius sweep: three panels side by side (x: the radius on a log axis of 1 + R, linear
/// y from 0), a legend on the right.
fn draw_radii<DB: DrawingBackend>(
    root: &Area<DB>,
    positions: &[f64],
    labels: &[String],
    panels: &[(&str, Vec<CallLine>)],
) -> anyhow::Result<()> {
    let (plots, legend) = root.split_horizontally(root.dim_in_pixel().0 as i32 - 280);
    let areas = plots.split_evenly((1, panels.len().max(1)));
    let (x_lo, x_hi) = positions
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let (x_lo, x_hi) = if x_lo.is_finite() {
        (x_lo / 1.4, x_hi * 1.4)
    } else {
        (1.0, 10.0)
    };
    let no_lines: Vec<CallLine> = Vec::new();
    let first = panels.first().map_or(&no_lines, |p| &p.1);
    let policies: Vec<StudyPolicy> = first.iter().map(|l| l.policy).collect();
    let looks = LineLook::of_policies(&policies);
    for (area, (y_desc, lines)) in areas.iter().zip(panels) {
        let hi = extreme(lines, |p| p.3.max(p.1), 0.0, f64::max).max(1.0);
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(
                (x_lo..x_hi).log_scale().with_key_points(positions.to_vec()),
                0.0..hi * 1.08,
            )
            .map_err(drawing)?;
        let x_label = |x: &f64| {
            positions
                .iter()
                .position(|p| (p - x).abs() <= 1e-9 * p.abs().max(1.0))
                .map_or(String::new(), |i| labels[i].clone())
        };
        styled(
            chart
                .configure_mesh()
                .x_desc("radius R, cells (log axis of 1 + R)")
                .y_desc(*y_desc)
                .x_label_formatter(&x_label),
            13,
        )
        .draw()
        .map_err(drawing)?;
        let x_of = |i: usize| positions.get(i).copied().unwrap_or(0.0);
        for (line, &look) in lines.iter().zip(&looks) {
            let pts: Vec<(f64, f64)> = line.points.iter().map(|p| (x_of(p.0), p.1)).collect();
            chart
                .draw_series(line.points.iter().map(|p| {
                    ErrorBar::new_vertical(x_of(p.0), p.2, p.1, p.3, look.color.stroke_width(1), 6)
                }))
                .map_err(drawing)?;
            draw_line(&mut chart, &pts, look)?;
        }
    }
    draw_legend(&legend, "", first, &looks)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rhoplan::range::RangePolicy;

    #[test]
    fn ticks_are_nice() {
        assert_eq!(
            log_ticks(3.0, 600.0),
            vec![5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0]
        );
        assert_eq!(tick_text(0.5), "0.5");
        assert_eq!(tick_text(200.0), "200");
        assert_eq!(tick_text(-3.0), "-3");
    }

    #[test]
    fn every_policy_of_the_study_looks_different() {
        let looks = LineLook::of_policies(&StudyPolicy::defaults());
        for (i, a) in looks.iter().enumerate() {
            for b in &looks[..i] {
                // Told apart by dash and marker, not by colour alone.
                assert!(
                    (a.dash, a.marker) != (b.dash, b.marker),
                    "{a:?} and {b:?} differ only in colour"
                );
            }
        }
        assert_eq!(looks[0].color, BLACK, "none is black, as in the paper");
        assert!(StudyPolicy::defaults()[0] == StudyPolicy::range(RangePolicy::None));
    }

    #[test]
    fn fig6_draws_a_panel_per_family_and_no_colour_twice_in_one() {
        let policies = StudyPolicy::defaults();
        let families = families(&policies);
        let names: Vec<&str> = families.iter().map(|f| f.0).collect();
        assert_eq!(
            names,
            ["fixed ranges ρ", "adaptive tables", "time windows W"]
        );
        let sizes: Vec<usize> = families.iter().map(|f| f.1.len()).collect();
        assert_eq!(sizes, [5, 4, 2]);
        // Every policy but none in one panel; a panel's colours (none's black and the
        // members' first looks) all differ.
        assert_eq!(sizes.iter().sum::<usize>(), policies.len() - 1);
        for (_, members) in &families {
            let mut colours: Vec<RGBColor> = vec![BLACK];
            colours.extend((0..members.len()).map(|j| LineLook::nth(j, 2).color));
            for (i, c) in colours.iter().enumerate() {
                assert!(!colours[..i].contains(c), "{members:?}");
            }
        }
    }

    #[test]
    fn radii_sit_on_a_log_axis() {
        use rhoplan::belief::Radius;
        assert_eq!(radius_position(Radius::Cells(0.0), 80.0), 1.0);
        assert_eq!(radius_position(Radius::Cells(9.0), 80.0), 10.0);
        assert!(radius_position(Radius::Global, 80.0) > radius_position(Radius::Cells(80.0), 80.0));
    }
}
