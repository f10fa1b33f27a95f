//! The map display (the paper's module 1): see a run.
//!
//! - `rhoplan render`: one frame as PNG or SVG, or an animation as GIF ([`frame`] draws a
//!   frame with plotters, [`encode`] writes PNG and GIF);
//! - `rhoplan view` (and `rhoplan run --view`): one self-contained HTML file that replays the
//!   run in a browser ([`viewer`]);
//! - `rhoplan export`: the run for Kei18's mapf-visualizer, or a map as MovingAI `.map`
//!   ([`export()`]).
//!
//! All of them read the trace, check that it can be drawn ([`scene::check`]) and replay it
//! ([`scene`]); the colours are one table ([`style`]). `docs/display.md` is the user's guide.

mod encode;
mod export;
mod frame;
mod scene;
mod style;
mod viewer;

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use clap::{Args, ValueEnum};
use plotters::backend::{BitMapBackend, DrawingBackend, SVGBackend};
use rhoplan::trace::Trace;

use crate::error::{CliError, CliResult};
use crate::files::{check_distinct, check_output, size_of, write_atomic, write_bytes, Named};
use crate::validate::read_trace;
use frame::{Layout, Options};
use scene::{Replay, Scene};

/// Flags of `rhoplan render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The trace to draw (JSON, format rhoplan-trace).
    pub trace: PathBuf,
    /// Output file: .png or .svg (one frame), .gif (an animation, one frame per step).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// The step of a PNG or SVG frame: 0 is the initial state [default: the last step].
    #[arg(long, value_name = "N")]
    pub step: Option<usize>,
    /// The first step of a GIF [default: 0].
    #[arg(long, value_name = "A")]
    pub from: Option<usize>,
    /// The last step of a GIF [default: the last step].
    #[arg(long, value_name = "B")]
    pub to: Option<usize>,
    /// Frames (steps) per second of a GIF, 1 to 50 [default: 10].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=50))]
    pub fps: Option<u32>,
    /// Pixels per cell, 1 to 64 [default: the map's longer side about 800 pixels, at most 20
    /// pixels per cell].
    #[arg(long, value_name = "PX", value_parser = clap::value_parser!(u32).range(1..=64))]
    pub scale: Option<u32>,
    /// Draw only each robot's last N moves of its trail (0: no trails) [default: the whole
    /// trail; the last 20 moves when robots × steps exceeds 20 000].
    #[arg(long, value_name = "N")]
    pub trail: Option<usize>,
    /// Leave out the planned remaining paths (drawn when the trace has them).
    #[arg(long)]
    pub no_plans: bool,
    /// Tint the cells robot ROBOT saw at the shown step (its field of view; the trace must
    /// have been recorded with `run --visibility R --record-views`).
    #[arg(long, value_name = "ROBOT")]
    pub fov: Option<usize>,
    /// Print nothing on success (by default, one line says what was written).
    #[arg(long, short)]
    pub quiet: bool,
}

/// Flags of `rhoplan view`.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// The trace to replay (JSON, format rhoplan-trace).
    pub trace: PathBuf,
    /// Output HTML file (self-contained: data, script and style inside).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Print nothing on success (by default, one line says what was written).
    #[arg(long, short)]
    pub quiet: bool,
}

/// The formats of `rhoplan export`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExportFormat {
    /// Kei18's mapf-visualizer plan: a line `t:(x,y),(x,y),…,` per step t = 0, 1, …
    MapfVisualizer,
    /// The map as MovingAI `.map` (`@` obstacle, `.` free), at one step.
    MovingaiMap,
}

/// Flags of `rhoplan export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The trace to export (JSON, format rhoplan-trace).
    pub trace: PathBuf,
    /// What to write.
    #[arg(long, value_enum)]
    pub format: ExportFormat,
    /// Output file (the plan for mapf-visualizer, the map for movingai-map).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// With mapf-visualizer: also write the map it needs, as MovingAI `.map` (the cells that
    /// are obstacles at every step).
    #[arg(long, value_name = "FILE")]
    pub map_out: Option<PathBuf>,
    /// With movingai-map: the map at this step [default: 0, the initial map].
    #[arg(long, value_name = "N", conflicts_with = "static_map")]
    pub step: Option<usize>,
    /// With movingai-map: the static map, the cells that are obstacles at every step.
    #[arg(long = "static")]
    pub static_map: bool,
    /// Print nothing on success (by default, one line says what was written).
    #[arg(long, short)]
    pub quiet: bool,
}

/// What `--out` of `render` asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Picture {
    Png,
    Svg,
    Gif,
}

impl Picture {
    fn of(path: &Path) -> CliResult<Self> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("png") => Ok(Self::Png),
            Some("svg") => Ok(Self::Svg),
            Some("gif") => Ok(Self::Gif),
            other => Err(CliError::input(anyhow!(
                "cannot tell what to draw from --out {}: {}; use a .png, .svg or .gif file",
                path.display(),
                match other {
                    Some(e) => format!("unknown extension .{e}"),
                    None => "no extension".to_string(),
                }
            ))),
        }
    }
}

/// Read a trace and check that it can be drawn; both failures are input errors.
fn load(path: &Path) -> CliResult<Trace> {
    let trace = read_trace(path)?;
    scene::check(&trace).map_err(|e| {
        CliError::input(anyhow!(
            "{}: inconsistent trace, cannot display it: {e}",
            path.display()
        ))
    })?;
    Ok(trace)
}

fn usage(message: String) -> CliError {
    CliError::input(anyhow!(message))
}

/// Check that `step` is a step of a trace with `last` steps.
fn in_range(flag: &str, step: usize, last: usize) -> CliResult<usize> {
    if step > last {
        return Err(usage(format!(
            "{flag} {step} is past the end of the trace: its steps are 0 (the initial state) to {last}"
        )));
    }
    Ok(step)
}

/// Run `rhoplan render`: draw a frame (PNG, SVG) or an animation (GIF) of a trace.
pub fn render(args: RenderArgs) -> CliResult {
    let picture = Picture::of(&args.out)?;
    match picture {
        Picture::Png | Picture::Svg => {
            for (flag, given) in [
                ("--from", args.from.is_some()),
                ("--to", args.to.is_some()),
                ("--fps", args.fps.is_some()),
            ] {
                if given {
                    return Err(usage(format!(
                        "{flag} is for an animation (--out F.gif); a PNG or SVG frame takes --step"
                    )));
                }
            }
        }
        Picture::Gif => {
            if args.step.is_some() {
                return Err(usage(
                    "--step is for one frame (--out F.png or F.svg); a GIF takes --from and --to"
                        .to_string(),
                ));
            }
        }
    }
    if let (Some(a), Some(b)) = (args.from, args.to) {
        if a > b {
            return Err(usage(format!(
                "--from {a} is after --to {b}: the animation would have no frame"
            )));
        }
    }
    let trace = load_for(&args.trace, &args.out)?;
    let last = trace.steps.len();
    let scale = args
        .scale
        .unwrap_or_else(|| Layout::default_scale(trace.width, trace.height));
    let layout = Layout::new(trace.width, trace.height, scale).map_err(CliError::input)?;
    if let Some(k) = args.fov {
        if k >= trace.robots.len() {
            return Err(usage(format!(
                "--fov {k}: the trace has robots 0 to {}",
                trace.robots.len().saturating_sub(1)
            )));
        }
        if trace.steps.iter().all(|s| s.views.is_none()) {
            return Err(usage(format!(
                "--fov: {} holds no fields of view; record them with `rhoplan run \
                 --visibility R --record-views --trace FILE`",
                args.trace.display()
            )));
        }
    }
    let options = Options {
        trail: args.trail.or_else(|| default_trail(&trace)),
        plans: !args.no_plans,
        fov: args.fov,
    };
    let what = match picture {
        Picture::Png | Picture::Svg => {
            let t = in_range("--step", args.step.unwrap_or(last), last)?;
            let mut replay = Replay::new(&trace);
            replay.seek(t);
            let scene = replay.scene();
            if picture == Picture::Png {
                let rgb = raster(&layout, &scene, &replay, options)?;
                write_atomic(&args.out, |w| {
                    encode::write_png(w, &rgb, layout.width, layout.height)
                })?;
            } else {
                let svg = vector(&layout, &scene, &replay, options)?;
                write_bytes(&args.out, svg.as_bytes())?;
            }
            format!("the frame of step {t} of 0–{last}")
        }
        Picture::Gif => {
            let from = in_range("--from", args.from.unwrap_or(0), last)?;
            let to = in_range("--to", args.to.unwrap_or(last), last)?;
            let fps = args.fps.unwrap_or(10);
            write_atomic(&args.out, |w| {
                // The finished tasks' colour and the field-of-view tint only for the GIFs
                // that draw them, so that they stay exact (not the palette's nearest).
                let mut extra = Vec::new();
                if scene::lifelong(&trace) {
                    extra.push(style::TASK_DONE);
                }
                if options.fov.is_some() {
                    extra.push(style::FIELD_OF_VIEW);
                }
                let mut gif = encode::GifWriter::new(w, layout.width, layout.height, fps, &extra)?;
                let mut replay = Replay::new(&trace);
                for t in from..=to {
                    replay.seek(t);
                    let scene = replay.scene();
                    let rgb = raster(&layout, &scene, &replay, options)
                        .map_err(|e| anyhow!("{}", e.error))?;
                    gif.frame(&rgb)?;
                }
                gif.finish()
            })?;
            format!("{} frames, steps {from}–{to} at {fps} fps", to - from + 1)
        }
    };
    if !args.quiet {
        outln!(
            "rhoplan render: wrote {} ({what}, {}×{} px, {})",
            args.out.display(),
            layout.width,
            layout.height,
            size_of(&args.out)
        )?;
    }
    Ok(())
}

/// The trail length when none is given: the whole trail, but only the last
/// [`SHORT_TRAIL`] moves for large runs (more than [`LONG_RUN`] robot-steps), as the viewer.
fn default_trail(trace: &Trace) -> Option<usize> {
    (trace.robots.len() * trace.steps.len() > LONG_RUN).then_some(SHORT_TRAIL)
}

/// A run of more robot-steps than this draws short trails by default.
const LONG_RUN: usize = 20_000;
/// The trail length of a large run, in moves.
const SHORT_TRAIL: usize = 20;

/// The trace at `trace`, once the output `out` is known not to be it and to be writable.
fn load_for(trace: &Path, out: &Path) -> CliResult<Trace> {
    check_distinct(&[Named::input("trace", trace), Named::output("--out", out)])?;
    check_output(out)?;
    load(trace)
}

/// A plotters backend's error, as a failure of the command.
fn drawing_failed(e: impl std::fmt::Display) -> CliError {
    CliError::failure(anyhow!("drawing failed: {e}"))
}

/// Draw a frame into an RGB buffer.
fn raster(
    layout: &Layout,
    scene: &Scene<'_>,
    replay: &Replay<'_>,
    options: Options,
) -> CliResult<Vec<u8>> {
    let mut rgb = vec![0u8; layout.width as usize * layout.height as usize * 3];
    {
        let mut backend = BitMapBackend::with_buffer(&mut rgb, (layout.width, layout.height));
        frame::paint(&mut backend, layout, scene, replay, options).map_err(CliError::failure)?;
        backend.present().map_err(drawing_failed)?;
    }
    Ok(rgb)
}

/// Draw a frame as SVG text.
fn vector(
    layout: &Layout,
    scene: &Scene<'_>,
    replay: &Replay<'_>,
    options: Options,
) -> CliResult<String> {
    let mut svg = String::new();
    {
        let mut backend = SVGBackend::with_string(&mut svg, (layout.width, layout.height));
        frame::paint(&mut backend, layout, scene, replay, options).map_err(CliError::failure)?;
        backend.present().map_err(drawing_failed)?;
    }
    Ok(svg)
}

/// Run `rhoplan view`: write the self-contained HTML replay of a trace.
pub fn view(args: ViewArgs) -> CliResult {
    let trace = load_for(&args.trace, &args.out)?;
    write_atomic(&args.out, |w| viewer::write_html(w, &trace))?;
    if !args.quiet {
        outln!(
            "rhoplan view: wrote {} (the replay of {} steps of {} robots on {}×{}, {}; open it \
             in a browser)",
            args.out.display(),
            trace.steps.len(),
            trace.robots.len(),
            trace.width,
            trace.height,
            size_of(&args.out)
        )?;
    }
    Ok(())
}

/// Write the HTML replay of `trace` to `path` (used by `run --view`).
pub fn write_view(trace: &Trace, path: &Path) -> CliResult {
    check_output(path)?;
    scene::check(trace)
        .map_err(|e| CliError::failure(anyhow!("the run's trace cannot be displayed: {e}")))?;
    write_atomic(path, |w| viewer::write_html(w, trace))
}

/// Run `rhoplan export`: the plan for mapf-visualizer, or a map as MovingAI `.map`.
pub fn export(args: ExportArgs) -> CliResult {
    match args.format {
        ExportFormat::MapfVisualizer => {
            if args.step.is_some() || args.static_map {
                return Err(usage(
                    "--step and --static are for --format movingai-map; mapf-visualizer's map \
                     (--map-out) is always the static map"
                        .to_string(),
                ));
            }
        }
        ExportFormat::MovingaiMap => {
            if args.map_out.is_some() {
                return Err(usage(
                    "--map-out is for --format mapf-visualizer; with movingai-map the map is --out"
                        .to_string(),
                ));
            }
        }
    }
    let mut files = vec![
        Named::input("trace", &args.trace),
        Named::output("--out", &args.out),
    ];
    files.extend(args.map_out.iter().map(|m| Named::output("--map-out", m)));
    check_distinct(&files)?;
    check_output(&args.out)?;
    if let Some(map) = &args.map_out {
        check_output(map)?;
    }
    let trace = load(&args.trace)?;
    let size = format!("{}×{}", trace.width, trace.height);
    let what = match args.format {
        ExportFormat::MapfVisualizer => {
            let plan = export::mapf_visualizer_plan(&trace).map_err(CliError::input)?;
            let map = match &args.map_out {
                Some(_) => Some(export::static_map(&trace).map_err(CliError::input)?),
                None => None,
            };
            write_bytes(&args.out, plan.as_bytes())?;
            if let (Some(path), Some(map)) = (&args.map_out, map) {
                write_bytes(path, map.as_bytes())?;
            }
            let plan = format!(
                "{} (mapf-visualizer plan: {} robots, steps 0–{})",
                args.out.display(),
                trace.robots.len(),
                trace.steps.len()
            );
            match &args.map_out {
                Some(map) => format!("{plan} and {} (its static map, {size})", map.display()),
                None => plan,
            }
        }
        ExportFormat::MovingaiMap => {
            let (map, which) = if args.static_map {
                (export::static_map(&trace), "the static map".to_string())
            } else {
                let t = in_range("--step", args.step.unwrap_or(0), trace.steps.len())?;
                (export::map_at(&trace, t), format!("the map at step {t}"))
            };
            let map = map.map_err(CliError::input)?;
            write_bytes(&args.out, map.as_bytes())?;
            format!("{} ({which}, {size}, MovingAI .map)", args.out.display())
        }
    };
    if !args.quiet {
        outln!("rhoplan export: wrote {what}")?;
    }
    Ok(())
}
