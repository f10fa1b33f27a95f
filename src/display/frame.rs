//! One frame of the display: its geometry ([`Layout`]) and its drawing ([`paint`]), the same
//! for every plotters backend (a bitmap for PNG and GIF, SVG text for SVG).
//!
//! A frame is, from top to bottom: a header (two lines of figures), the map with a margin
//! around it, and a legend. Cell (x, y) is the square of [`Layout::cell_rect`]: all geometry
//! goes through that one function, so a test can compute where to look for a cell's colour.

use anyhow::{anyhow, bail, Result};
use plotters::backend::DrawingBackend;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{Color, FontDesc, FontFamily, FontStyle, RGBColor, ShapeStyle};
use rhoplan::trace::Xy;

use super::scene::{lifelong, Replay, Scene};
use super::style::{self, Rgb};

/// Pixels between the map and the image's left, right and bottom edges.
pub const MARGIN: u32 = 10;
/// Height of the header above the map, in pixels.
pub const HEADER_HEIGHT: u32 = 52;
/// Height of the legend below the map (after the margin), in pixels.
pub const LEGEND_HEIGHT: u32 = 50;
/// The least image width, so that the header and the legend fit.
pub const MIN_WIDTH: u32 = 680;
/// The largest image side a frame may have, in pixels (GIF allows 65 535).
pub const MAX_SIDE: u32 = 16_384;
/// The largest image a frame may have, in pixels.
pub const MAX_PIXELS: u64 = 1 << 26;
/// Size of the header's and the legend's text, in pixels.
const TEXT_SIZE: f64 = 15.0;

/// Where everything of a frame goes, in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Pixels per cell (each side).
    pub scale: u32,
    /// Map width W in cells.
    pub columns: u32,
    /// Map height H in cells.
    pub rows: u32,
    /// Image width: `max(W·scale + 2·MARGIN, MIN_WIDTH)`.
    pub width: u32,
    /// Image height: `HEADER_HEIGHT + H·scale + MARGIN + LEGEND_HEIGHT`.
    pub height: u32,
}

impl Layout {
    /// The layout of a `columns` × `rows` map at `scale` pixels per cell; an error when the
    /// image would be larger than [`MAX_SIDE`] or [`MAX_PIXELS`].
    pub fn new(columns: u32, rows: u32, scale: u32) -> Result<Self> {
        if scale == 0 {
            bail!("the scale must be at least 1 pixel per cell");
        }
        let width = (u64::from(columns) * u64::from(scale) + 2 * u64::from(MARGIN))
            .max(u64::from(MIN_WIDTH));
        let height = u64::from(HEADER_HEIGHT)
            + u64::from(rows) * u64::from(scale)
            + u64::from(MARGIN)
            + u64::from(LEGEND_HEIGHT);
        if width > u64::from(MAX_SIDE)
            || height > u64::from(MAX_SIDE)
            || width * height > MAX_PIXELS
        {
            bail!(
                "a {columns}×{rows} map at scale {scale} makes a {width}×{height} image, larger \
                 than the limit ({MAX_SIDE} pixels a side, {MAX_PIXELS} pixels): choose a \
                 smaller --scale"
            );
        }
        Ok(Self {
            scale,
            columns,
            rows,
            width: width as u32,
            height: height as u32,
        })
    }

    /// The scale used when none is given: cells of up to 20 pixels, the map about 800 pixels
    /// on its longer side, at least 1 pixel per cell.
    pub fn default_scale(columns: u32, rows: u32) -> u32 {
        (800 / columns.max(rows).max(1)).clamp(1, 20)
    }

    /// The pixels of cell `(x, y)`: columns `x0..x1` and rows `y0..y1` (ends excluded), with
    /// `x0 = MARGIN + x·scale`, `y0 = HEADER_HEIGHT + y·scale`, `x1 = x0 + scale`, `y1 = y0 + scale`.
    pub fn cell_rect(&self, x: u32, y: u32) -> (i32, i32, i32, i32) {
        let x0 = (MARGIN + x * self.scale) as i32;
        let y0 = (HEADER_HEIGHT + y * self.scale) as i32;
        (x0, y0, x0 + self.scale as i32, y0 + self.scale as i32)
    }

    /// The centre pixel of cell `(x, y)`: `(x0 + scale / 2, y0 + scale / 2)`.
    pub fn cell_centre(&self, x: u32, y: u32) -> (i32, i32) {
        let (x0, y0, _, _) = self.cell_rect(x, y);
        let h = (self.scale / 2) as i32;
        (x0 + h, y0 + h)
    }

    fn centre_of(&self, c: Xy) -> (i32, i32) {
        self.cell_centre(c[0], c[1])
    }

    /// The top of the legend.
    fn legend_top(&self) -> i32 {
        (HEADER_HEIGHT + self.rows * self.scale + MARGIN) as i32
    }
}

/// What a frame draws besides the map and the robots.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Options {
    /// How many past moves of each robot's trail to draw (`None`: all).
    pub trail: Option<usize>,
    /// Whether to draw the planned remaining paths (when the trace has them).
    pub plans: bool,
    /// The robot whose field of view (the cells it saw at the shown step) is tinted.
    pub fov: Option<usize>,
}

/// A backend with errors turned into `anyhow` errors.
struct Pen<'b, B: DrawingBackend> {
    b: &'b mut B,
}

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

impl<B: DrawingBackend> Pen<'_, B> {
    fn fill(&mut self, (x0, y0, x1, y1): (i32, i32, i32, i32), c: Rgb) -> Result<()> {
        self.b
            .draw_rect((x0, y0), (x1, y1), &rgb(c), true)
            .map_err(|e| anyhow!("drawing failed: {e}"))
    }

    /// A hollow square, `w` pixels thick, inside the rectangle.
    fn frame(&mut self, (x0, y0, x1, y1): (i32, i32, i32, i32), w: i32, c: Rgb) -> Result<()> {
        self.fill((x0, y0, x1, y0 + w), c)?;
        self.fill((x0, y1 - w, x1, y1), c)?;
        self.fill((x0, y0 + w, x0 + w, y1 - w), c)?;
        self.fill((x1 - w, y0 + w, x1, y1 - w), c)
    }

    fn path(&mut self, points: &[(i32, i32)], style: ShapeStyle) -> Result<()> {
        if points.len() < 2 {
            return Ok(());
        }
        self.b
            .draw_path(points.iter().copied(), &style)
            .map_err(|e| anyhow!("drawing failed: {e}"))
    }

    fn line(&mut self, a: (i32, i32), b: (i32, i32), style: ShapeStyle) -> Result<()> {
        self.b
            .draw_line(a, b, &style)
            .map_err(|e| anyhow!("drawing failed: {e}"))
    }

    fn circle(&mut self, c: (i32, i32), r: u32, style: ShapeStyle, fill: bool) -> Result<()> {
        self.b
            .draw_circle(c, r, &style, fill)
            .map_err(|e| anyhow!("drawing failed: {e}"))
    }

    fn text(&mut self, s: &str, at: (i32, i32), size: f64, c: Rgb, anchor: Pos) -> Result<()> {
        let colour = rgb(c);
        let style = FontDesc::new(
            FontFamily::Name(rhoplan_draw::font::FAMILY),
            size,
            FontStyle::Normal,
        )
        .color(&colour)
        .pos(anchor);
        self.b
            .draw_text(s, &style, at)
            .map_err(|e| anyhow!("drawing text failed: {e}"))
    }
}

/// A stroke of colour `c`, `w` pixels wide.
fn stroke(c: Rgb, w: u32) -> ShapeStyle {
    rgb(c).stroke_width(w)
}

/// Draw the frame of `scene` (the map as `replay` holds it, which must be at `scene.t`).
pub fn paint<B: DrawingBackend>(
    backend: &mut B,
    layout: &Layout,
    scene: &Scene<'_>,
    replay: &Replay<'_>,
    options: Options,
) -> Result<()> {
    rhoplan_draw::font::ensure_registered();
    let mut pen = Pen { b: backend };
    let s = layout.scale;
    let si = s as i32;
    pen.fill(
        (0, 0, layout.width as i32, layout.height as i32),
        style::BACKGROUND,
    )?;

    // The map: grid lines, obstacles, changed cells, border.
    let (mx0, my0, _, _) = layout.cell_rect(0, 0);
    let (mx1, my1) = (
        mx0 + (layout.columns * s) as i32,
        my0 + (layout.rows * s) as i32,
    );
    if s >= style::GRID_MIN_SCALE {
        for x in 0..layout.columns {
            let (x0, _, _, _) = layout.cell_rect(x, 0);
            pen.fill((x0, my0, x0 + 1, my1), style::GRID)?;
        }
        for y in 0..layout.rows {
            let (_, y0, _, _) = layout.cell_rect(0, y);
            pen.fill((mx0, y0, mx1, y0 + 1), style::GRID)?;
        }
    }
    // The field of view of one robot: its free cells tinted, under everything else.
    if let Some(k) = options.fov {
        let inner = i32::from(s >= style::GRID_MIN_SCALE);
        for &[y, x0, x1] in scene.view(k) {
            for x in x0..=x1 {
                let (cx0, cy0, cx1, cy1) = layout.cell_rect(x, y);
                pen.fill((cx0 + inner, cy0 + inner, cx1, cy1), style::FIELD_OF_VIEW)?;
            }
        }
    }
    let columns = layout.columns as usize;
    for (i, _) in replay.blocked().iter().enumerate().filter(|(_, b)| **b) {
        let (x, y) = ((i % columns) as u32, (i / columns) as u32);
        pen.fill(layout.cell_rect(x, y), style::OBSTACLE)?;
    }
    for c in scene.appeared() {
        pen.fill(layout.cell_rect(c[0], c[1]), style::APPEARED)?;
    }
    for c in scene.vanished() {
        pen.fill(layout.cell_rect(c[0], c[1]), style::VANISHED)?;
    }
    // Lifelong tasks finished at this step: the cell lights up (a ring follows with the
    // markers). The robot stands there, on the target it just reached.
    let positions = scene.positions();
    for task in scene.finished() {
        if let Some(&p) = positions.get(task.robot as usize) {
            pen.fill(layout.cell_rect(p[0], p[1]), style::TASK_DONE)?;
        }
    }
    pen.frame((mx0 - 1, my0 - 1, mx1 + 1, my1 + 1), 1, style::BORDER)?;

    let n = scene.trace.robots.len();
    let thin = (s / 8).max(1);
    // Planned remaining paths, then trails, under the robots.
    if options.plans {
        if let Some(plans) = scene.plans() {
            for (k, plan) in plans.iter().enumerate() {
                let points: Vec<_> = plan.iter().map(|&c| layout.centre_of(c)).collect();
                let colour = rgb(style::robot_colour(k)).mix(style::PLAN_ALPHA);
                pen.path(&points, colour.stroke_width(thin))?;
            }
        }
    }
    if options.trail != Some(0) {
        let w = (s / 5).max(1);
        for k in 0..n {
            let points: Vec<_> = scene
                .trail(k, options.trail)
                .into_iter()
                .map(|c| layout.centre_of(c))
                .collect();
            pen.path(&points, stroke(style::robot_colour(k), w))?;
        }
    }
    // Targets (each robot's current one): hollow squares of the robot's colour.
    let inset = (s / 8) as i32;
    for (k, target) in scene.targets().iter().enumerate() {
        let (x0, y0, x1, y1) = layout.cell_rect(target[0], target[1]);
        let rect = (x0 + inset, y0 + inset, x1 - inset, y1 - inset);
        let c = style::robot_colour(k);
        if s >= 4 {
            pen.frame(rect, (s / 8).max(1) as i32, c)?;
        } else {
            // Too small for a hollow square: the centre pixel, so that robots stand out.
            let (cx, cy) = layout.cell_centre(target[0], target[1]);
            pen.fill((cx, cy, cx + 1, cy + 1), c)?;
        }
    }
    // Robots.
    let radius = (s * 2 / 5).max(1);
    for (k, &p) in positions.iter().enumerate() {
        let c = style::robot_colour(k);
        if s >= 6 {
            let centre = layout.centre_of(p);
            pen.circle(centre, radius + 1, stroke(style::ROBOT_OUTLINE, 1), true)?;
            pen.circle(centre, radius, stroke(c, 1), true)?;
        } else {
            pen.fill(layout.cell_rect(p[0], p[1]), c)?;
        }
    }
    // Headings of robots that turn: an arrowhead on the rim, the way the robot faces.
    if let (Some(letters), true) = (scene.headings(), s >= 6) {
        let r = radius as i32;
        let w = (s / 10).max(1);
        for (&p, letter) in positions.iter().zip(letters.chars()) {
            let (dx, dy) = match letter {
                'E' => (1, 0),
                'S' => (0, 1),
                'W' => (-1, 0),
                'N' => (0, -1),
                _ => continue,
            };
            let (cx, cy) = layout.centre_of(p);
            let tip = (cx + dx * r, cy + dy * r);
            let barb = (r * 9 / 20).max(1);
            let back = (tip.0 - dx * barb, tip.1 - dy * barb);
            let style = stroke(style::ROBOT_OUTLINE, w);
            pen.line((cx + dx * r / 2, cy + dy * r / 2), tip, style)?;
            pen.line((back.0 - dy * barb, back.1 + dx * barb), tip, style)?;
            pen.line((back.0 + dy * barb, back.1 - dx * barb), tip, style)?;
        }
    }
    if s >= style::LABEL_MIN_SCALE {
        let size = f64::from(s) * if n > 99 { 0.4 } else { 0.55 };
        for (k, &p) in positions.iter().enumerate() {
            let c = style::label_colour(style::robot_colour(k));
            let at = layout.centre_of(p);
            pen.text(
                &k.to_string(),
                at,
                size,
                c,
                Pos::new(HPos::Center, VPos::Center),
            )?;
        }
    }
    // Markers: collisions found this step, safety waits, tasks finished.
    let arm = (si * 2 / 5).max(1);
    let mark_w = (s / 6).max(1);
    for col in scene.collisions() {
        let (cx, cy) = layout.centre_of(col.cell);
        let c = if col.resolved {
            style::COLLISION_RESOLVED
        } else {
            style::COLLISION_OPEN
        };
        let w = if col.resolved { mark_w } else { mark_w + 1 };
        pen.line((cx - arm, cy - arm), (cx + arm, cy + arm), stroke(c, w))?;
        pen.line((cx - arm, cy + arm), (cx + arm, cy - arm), stroke(c, w))?;
    }
    for &k in scene.safety_waits() {
        if let Some(&p) = positions.get(k as usize) {
            let ring = radius + 2 + mark_w;
            pen.circle(
                layout.centre_of(p),
                ring,
                stroke(style::SAFETY_WAIT, mark_w),
                false,
            )?;
        }
    }
    for task in scene.finished() {
        if let Some(&p) = positions.get(task.robot as usize) {
            let ring = radius + 3 + 2 * mark_w;
            pen.circle(
                layout.centre_of(p),
                ring,
                stroke(style::TASK_DONE, mark_w + 1),
                false,
            )?;
        }
    }

    // Header.
    let lines = scene.header().lines();
    let top = Pos::new(HPos::Left, VPos::Top);
    pen.text(&lines[0], (MARGIN as i32, 6), TEXT_SIZE, style::TEXT, top)?;
    pen.text(&lines[1], (MARGIN as i32, 27), TEXT_SIZE, style::TEXT, top)?;

    legend(&mut pen, layout, lifelong(scene.trace))
}

/// The legend: ten swatches in two rows of five; with lifelong tasks an eleventh, the
/// finished task, ends the first row (then of six).
fn legend<B: DrawingBackend>(pen: &mut Pen<'_, B>, layout: &Layout, tasks: bool) -> Result<()> {
    #[derive(Clone, Copy)]
    enum Mark {
        Cell(Rgb),
        Robot,
        Target,
        Trail,
        Plan,
        Cross(Rgb),
        Ring,
        TaskDone,
    }
    let mut items = vec![
        (Mark::Cell(style::OBSTACLE), "obstacle"),
        (Mark::Cell(style::APPEARED), "new obstacle"),
        (Mark::Cell(style::VANISHED), "freed cell"),
        (Mark::Robot, "robot"),
        (Mark::Target, "target"),
        (Mark::Trail, "trail"),
        (Mark::Plan, "planned path"),
        (
            Mark::Cross(style::COLLISION_RESOLVED),
            "collision, resolved",
        ),
        (Mark::Cross(style::COLLISION_OPEN), "collision, open"),
        (Mark::Ring, "safety wait"),
    ];
    // Items in each row: the first row's last index (excluded), the row's columns.
    let mut first_row = 5;
    if tasks {
        items.insert(5, (Mark::TaskDone, "task finished"));
        first_row = 6;
    }
    let c = style::robot_colour(0);
    let top = layout.legend_top();
    let inner = (layout.width - 2 * MARGIN) as i32;
    for (i, (mark, label)) in items.into_iter().enumerate() {
        let (row, place, columns) = if i < first_row {
            (0, i, first_row)
        } else {
            (1, i - first_row, 5)
        };
        let x = MARGIN as i32 + place as i32 * (inner / columns as i32);
        let y = top + 4 + row * 22;
        let (sx, sy) = (x + 8, y + 8);
        match mark {
            Mark::Cell(colour) => pen.fill((x + 1, y + 1, x + 16, y + 16), colour)?,
            Mark::Robot => {
                pen.circle((sx, sy), 7, stroke(style::ROBOT_OUTLINE, 1), true)?;
                pen.circle((sx, sy), 6, stroke(c, 1), true)?;
            }
            Mark::Target => pen.frame((x + 2, y + 2, x + 15, y + 15), 2, c)?,
            Mark::Trail => pen.line((x, sy), (x + 16, sy), stroke(c, 3))?,
            Mark::Plan => pen.line(
                (x, sy),
                (x + 16, sy),
                rgb(c).mix(style::PLAN_ALPHA).stroke_width(2),
            )?,
            Mark::Cross(colour) => {
                pen.line((x + 2, y + 2), (x + 14, y + 14), stroke(colour, 2))?;
                pen.line((x + 2, y + 14), (x + 14, y + 2), stroke(colour, 2))?;
            }
            Mark::Ring => pen.circle((sx, sy), 6, stroke(style::SAFETY_WAIT, 2), false)?,
            Mark::TaskDone => {
                pen.fill((x + 3, y + 3, x + 14, y + 14), style::TASK_DONE)?;
                pen.circle((sx, sy), 7, stroke(style::TASK_DONE, 2), false)?;
            }
        }
        pen.text(
            label,
            (x + 22, y + 1),
            TEXT_SIZE,
            style::TEXT,
            Pos::new(HPos::Left, VPos::Top),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geometry_is_one_formula() {
        let l = Layout::new(50, 40, 10).unwrap();
        assert_eq!(l.width, 680);
        assert_eq!(l.height, 52 + 400 + 10 + 50);
        assert_eq!(l.cell_rect(0, 0), (10, 52, 20, 62));
        assert_eq!(l.cell_rect(3, 2), (40, 72, 50, 82));
        assert_eq!(l.cell_centre(3, 2), (45, 77));
        let big = Layout::new(256, 256, 4).unwrap();
        assert_eq!(big.width, 256 * 4 + 20);
    }

    #[test]
    fn huge_images_are_refused() {
        let e = Layout::new(10_000, 10_000, 20).unwrap_err().to_string();
        assert!(e.contains("smaller --scale"), "{e}");
        assert!(Layout::new(5, 5, 0).is_err());
        assert_eq!(Layout::default_scale(50, 50), 16);
        assert_eq!(Layout::default_scale(256, 100), 3);
        assert_eq!(Layout::default_scale(5000, 5000), 1);
    }
}
