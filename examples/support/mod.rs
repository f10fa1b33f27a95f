//! What the measuring examples share: peak memory from `/proc/self/status`, atomic output
//! files, and a plot drawn as SVG and PNG with the embedded font. Not an example itself (no
//! `main.rs`); included with `#[path]`.

use std::io::Write;
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use rhoplan::planning::PlannerKind;
use rhoplan::repair::Replanning;

#[path = "../../src/font.rs"]
mod font;
#[path = "../../src/names.rs"]
mod names;

pub use font::FAMILY;

/// Parse `--planner`: bfs or astar.
#[cfg_attr(
    test,
    expect(
        dead_code,
        reason = "`tests/large.rs` includes this module through the harness and parses no flags"
    )
)]
pub fn parse_planner(s: &str) -> Result<PlannerKind, String> {
    names::parse_enum(s, "planner", "bfs or astar")
}

/// Parse `--replanning`: full or repair.
#[cfg_attr(
    test,
    expect(
        dead_code,
        reason = "`tests/large.rs` includes this module through the harness and parses no flags"
    )
)]
pub fn parse_replanning(s: &str) -> Result<Replanning, String> {
    names::parse_enum(s, "replanning", "full or repair")
}

/// `VmRSS` and `VmHWM` (peak resident set) of this process, in KiB, from `/proc/self/status`
/// (`None` where there is no such file, e.g. not on Linux).
pub fn memory_kib() -> Option<(u64, u64)> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
    };
    Some((field("VmRSS:")?, field("VmHWM:")?))
}

/// Reset the peak resident set (`VmHWM`) to the current one (Linux: `5` into
/// `/proc/self/clear_refs`); whether it worked.
pub fn reset_peak_memory() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Write `bytes` to `path` atomically (a temporary file in its folder, then a rename).
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let fail = |e: std::io::Error| format!("cannot write {}: {e}", path.display());
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::NamedTempFile::new_in(dir).map_err(fail)?;
    tmp.write_all(bytes).map_err(fail)?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // Temporary files are private (0600); an output is an ordinary file.
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))
            .map_err(fail)?;
    }
    tmp.persist(path).map_err(|e| fail(e.error))?;
    Ok(())
}

/// A chart that can be drawn on any plotters backend.
pub trait Chart {
    /// Draw on `root` (already filled white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// A tick label of a log axis: whole numbers without decimals, small ones with two digits.
pub fn log_tick(v: &f64) -> String {
    if *v >= 10.0 {
        format!("{v:.0}")
    } else if *v >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// A drawing error as text.
pub fn drawing<E: std::fmt::Debug>(e: E) -> String {
    format!("drawing failed: {e:?}")
}

/// Draw `chart` as `stem.svg` and `stem.png`, `size` pixels.
pub fn save_chart(stem: &Path, size: (u32, u32), chart: &impl Chart) -> Result<(), String> {
    font::ensure_registered();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(drawing)?;
        chart.draw(&root)?;
        root.present().map_err(drawing)?;
    }
    let mut pixels = vec![255u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area();
        root.fill(&WHITE).map_err(drawing)?;
        chart.draw(&root)?;
        root.present().map_err(drawing)?;
    }
    let mut png_bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut png_bytes, size.0, size.1);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(drawing)?;
        writer.write_image_data(&pixels).map_err(drawing)?;
        writer.finish().map_err(drawing)?;
    }
    write_file(&stem.with_extension("svg"), svg.as_bytes())?;
    write_file(&stem.with_extension("png"), &png_bytes)
}
