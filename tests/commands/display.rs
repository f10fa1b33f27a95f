//! End-to-end tests of the map display: `rhoplan render`, `rhoplan view`, `rhoplan export`,
//! and `rhoplan run --view`, run as the built binary.
//!
//! Pixel checks use the frame geometry of `docs/display.md`: cell (x, y) covers columns
//! `MARGIN + x·scale ..` and rows `HEADER + y·scale ..`; its centre is `+ scale / 2`.

use std::path::{Path, PathBuf};
use std::process::{Command as Process, Stdio};
use std::time::{Duration, Instant};

use assert_cmd::Command;
use predicates::prelude::*;
use rhoplan::trace::{Trace, TraceCollision, TraceInfo, TraceRobot, TraceStep, TraceTask};

/// The frame geometry (docs/display.md).
const MARGIN: u32 = 10;
const HEADER: u32 = 52;
const LEGEND: u32 = 50;
const MIN_WIDTH: u32 = 680;

/// Colours (docs/display.md).
const BACKGROUND: [u8; 3] = [0xFF, 0xFF, 0xFF];
const OBSTACLE: [u8; 3] = [0x4D, 0x4D, 0x4D];
const APPEARED: [u8; 3] = [0xA6, 0x61, 0x1A];
const VANISHED: [u8; 3] = [0xA8, 0xDD, 0xB5];
const ROBOTS: [[u8; 3]; 3] = [[0x1F, 0x77, 0xB4], [0xFF, 0x7F, 0x0E], [0x2C, 0xA0, 0x2C]];
const TASK_DONE: [u8; 3] = [0x00, 0xD2, 0x6A];

fn rhoplan() -> Command {
    Command::cargo_bin("rhoplan").expect("the rhoplan binary is built")
}

/// A hand-made trace: an 8×6 map, three robots, two steps.
///
/// At step 1 the obstacle at (4,1) moves to (4,2); robot 0 goes (0,0) → (1,0) → (2,0), robot 1
/// (7,0) → (7,1) → (7,2), robot 2 waits at (0,3) (a safety wait at step 1) and then moves to
/// (1,3). A resolved collision is found at (5,0) at step 1.
fn small_trace() -> Trace {
    let mut t = Trace::new(8, 6);
    t.obstacles = vec![[3, 1], [4, 1], [6, 4]];
    t.robots = vec![
        TraceRobot {
            start: [0, 0],
            target: [2, 5],
        },
        TraceRobot {
            start: [7, 0],
            target: [5, 5],
        },
        TraceRobot {
            start: [0, 3],
            target: [7, 3],
        },
    ];
    t.info = Some(TraceInfo {
        policy: "adaptive".to_string(),
        change_rate: 5.0,
        seed: 7,
        resolution: true,
        visibility: None,
        communication: None,
        motion: None,
        tasks: None,
        following: None,
        revealed: false,
    });
    let mut s1 = TraceStep::new(1, vec![[4, 1]], vec![[4, 2]], vec![[1, 0], [7, 1], [0, 3]]);
    s1.omega_hat = Some(4.5);
    s1.range = Some(vec![Some(2), Some(2), Some(2)]);
    s1.cs = Some(1);
    s1.cf = Some(3);
    s1.safety_waits = vec![2];
    s1.collisions = vec![TraceCollision {
        robots: [0, 1],
        kind: rhoplan::trace::TraceCollisionKind::Vertex,
        cell: [5, 0],
        time: 4,
        resolved: true,
    }];
    let mut s2 = TraceStep::new(2, vec![], vec![], vec![[2, 0], [7, 2], [1, 3]]);
    s2.cs = Some(0);
    s2.cf = Some(1);
    t.steps = vec![s1, s2];
    t
}

/// `rhoplan render TRACE --out OUT ARGS…`, which must succeed.
fn render(trace: &Path, out: &Path, args: &[&str]) {
    rhoplan()
        .arg("render")
        .arg(trace)
        .arg("--out")
        .arg(out)
        .args(args)
        .assert()
        .success();
}

fn write_trace(dir: &Path, trace: &Trace) -> PathBuf {
    let path = dir.join("t.json");
    std::fs::write(&path, serde_json::to_string(trace).unwrap()).unwrap();
    path
}

/// A run of the simulator: 20×20 map, 5 robots, 30 steps, with planned paths.
fn generated_trace(dir: &Path) -> PathBuf {
    let path = dir.join("run.json");
    rhoplan()
        .args([
            "run", "--size", "20x20", "--robots", "5", "--steps", "30", "--quiet",
        ])
        .args(["--record-plans", "--trace"])
        .arg(&path)
        .assert()
        .success();
    path
}

struct Image {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

impl Image {
    fn at(&self, x: u32, y: u32) -> [u8; 3] {
        let i = (y * self.width + x) as usize * 3;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// The centre pixel of cell (x, y) at `scale`.
    fn cell(&self, scale: u32, x: u32, y: u32) -> [u8; 3] {
        self.at(
            MARGIN + x * scale + scale / 2,
            HEADER + y * scale + scale / 2,
        )
    }
}

fn decode_png(path: &Path) -> Image {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    let rgb = match info.color_type {
        png::ColorType::Rgb => buf,
        png::ColorType::Rgba => buf
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect(),
        other => panic!("unexpected PNG colour type {other:?}"),
    };
    Image {
        width: info.width,
        height: info.height,
        rgb,
    }
}

/// Decode a GIF and compose its frames (each frame a rectangle over the last, with
/// transparent pixels keeping the last frame's colour).
fn decode_gif(path: &Path) -> Vec<Image> {
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options
        .read_info(std::fs::File::open(path).unwrap())
        .unwrap();
    let (w, h) = (u32::from(decoder.width()), u32::from(decoder.height()));
    let mut canvas = vec![0u8; (w * h * 3) as usize];
    let mut frames = Vec::new();
    while let Some(f) = decoder.read_next_frame().unwrap() {
        for fy in 0..u32::from(f.height) {
            for fx in 0..u32::from(f.width) {
                let s = ((fy * u32::from(f.width) + fx) * 4) as usize;
                if f.buffer[s + 3] == 0 {
                    continue;
                }
                let (x, y) = (u32::from(f.left) + fx, u32::from(f.top) + fy);
                let d = ((y * w + x) * 3) as usize;
                canvas[d..d + 3].copy_from_slice(&f.buffer[s..s + 3]);
            }
        }
        frames.push(Image {
            width: w,
            height: h,
            rgb: canvas.clone(),
        });
    }
    frames
}

/// The files of a folder, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn png_frame_shows_robots_obstacles_changes_and_free_cells() {
    let dir = tempfile::tempdir().unwrap();
    let trace = write_trace(dir.path(), &small_trace());
    let out = dir.path().join("f.png");
    rhoplan()
        .args(["render"])
        .arg(&trace)
        .arg("--out")
        .arg(&out)
        .args(["--step", "1", "--scale", "10"])
        .assert()
        .success();
    let img = decode_png(&out);
    assert_eq!(
        (img.width, img.height),
        (
            (8 * 10 + 2 * MARGIN).max(MIN_WIDTH),
            HEADER + 6 * 10 + MARGIN + LEGEND
        )
    );
    assert_eq!(img.cell(10, 1, 0), ROBOTS[0], "robot 0 at (1,0)");
    assert_eq!(img.cell(10, 7, 1), ROBOTS[1], "robot 1 at (7,1)");
    assert_eq!(img.cell(10, 0, 3), ROBOTS[2], "robot 2 at (0,3)");
    assert_eq!(img.cell(10, 3, 1), OBSTACLE, "obstacle at (3,1)");
    assert_eq!(img.cell(10, 6, 4), OBSTACLE, "obstacle at (6,4)");
    assert_eq!(img.cell(10, 4, 2), APPEARED, "new obstacle at (4,2)");
    assert_eq!(img.cell(10, 4, 1), VANISHED, "freed cell at (4,1)");
    assert_eq!(img.cell(10, 5, 3), BACKGROUND, "free cell (5,3)");
    // Robot 0's target at (2,5): a hollow square of its colour, 1 pixel in from the cell edge.
    assert_eq!(img.cell(10, 2, 5), BACKGROUND, "the target is hollow");
    assert_eq!(
        img.at(MARGIN + 2 * 10 + 1, HEADER + 5 * 10 + 5),
        ROBOTS[0],
        "robot 0's target square"
    );
    // Step 0: the robots at their starts, the obstacle not yet moved, nothing marked.
    rhoplan()
        .args(["render"])
        .arg(&trace)
        .arg("--out")
        .arg(&out)
        .args(["--step", "0", "--scale", "10"])
        .assert()
        .success();
    let img = decode_png(&out);
    assert_eq!(img.cell(10, 0, 0), ROBOTS[0]);
    assert_eq!(img.cell(10, 4, 1), OBSTACLE);
    assert_eq!(img.cell(10, 4, 2), BACKGROUND);
}

#[test]
fn png_size_follows_scale_and_map_size() {
    let dir = tempfile::tempdir().unwrap();
    let trace = generated_trace(dir.path());
    for scale in [4u32, 40] {
        let out = dir.path().join(format!("s{scale}.png"));
        render(&trace, &out, &["--scale", &scale.to_string()]);
        let img = decode_png(&out);
        assert_eq!(
            (img.width, img.height),
            (
                (20 * scale + 2 * MARGIN).max(MIN_WIDTH),
                HEADER + 20 * scale + MARGIN + LEGEND
            ),
            "scale {scale}"
        );
    }
}

#[test]
fn gif_has_one_frame_per_step_and_the_robots_move() {
    let dir = tempfile::tempdir().unwrap();
    let trace = write_trace(dir.path(), &small_trace());
    let out = dir.path().join("a.gif");
    render(
        &trace,
        &out,
        &["--from", "1", "--to", "2", "--scale", "10", "--fps", "5"],
    );
    let frames = decode_gif(&out);
    assert_eq!(frames.len(), 2 - 1 + 1);
    assert_eq!(
        frames[0].cell(10, 1, 0),
        ROBOTS[0],
        "step 1: robot 0 at (1,0)"
    );
    assert_eq!(
        frames[1].cell(10, 2, 0),
        ROBOTS[0],
        "step 2: robot 0 at (2,0)"
    );
    assert_eq!(
        frames[1].cell(10, 7, 2),
        ROBOTS[1],
        "step 2: robot 1 at (7,2)"
    );
    assert_eq!(
        frames[1].cell(10, 4, 2),
        OBSTACLE,
        "step 2: (4,2) no longer new"
    );
    assert_eq!(frames[1].cell(10, 3, 1), OBSTACLE);
    // The default range is every step, 0 to the last.
    render(&trace, &out, &[]);
    assert_eq!(decode_gif(&out).len(), 3);
}

#[test]
fn svg_has_a_rect_per_obstacle_and_a_circle_per_robot() {
    let dir = tempfile::tempdir().unwrap();
    let trace = write_trace(dir.path(), &small_trace());
    let out = dir.path().join("f.svg");
    render(&trace, &out, &["--step", "2", "--scale", "12"]);
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    let rects = svg
        .split('<')
        .filter(|e| e.starts_with("rect") && e.contains("fill=\"#4D4D4D\""))
        .count();
    // Three obstacles at step 2, and one swatch in the legend.
    assert_eq!(rects, 3 + 1);
    for (k, c) in ROBOTS.iter().enumerate() {
        let fill = format!("fill=\"#{:02X}{:02X}{:02X}\"", c[0], c[1], c[2]);
        let circles = svg
            .split('<')
            .filter(|e| e.starts_with("circle") && e.contains(&fill))
            .count();
        // Robot 0's colour is also the legend's robot.
        assert_eq!(circles, if k == 0 { 2 } else { 1 }, "robot {k}");
    }
    assert!(svg.contains("step 2 / 2"), "the header names the step");
}

fn embedded_trace(html: &str) -> Trace {
    let open = "<script type=\"application/json\" id=\"rhoplan-trace\">";
    let start = html.find(open).expect("the trace is embedded") + open.len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end]).expect("the embedded trace parses")
}

/// Fail if the page refers to anything outside itself.
fn assert_self_contained(html: &str) {
    let lower = html.to_ascii_lowercase();
    for needle in [
        "http:",
        "https:",
        "//",
        "src=",
        "href=",
        "url(",
        "@import",
        "<link",
        "<iframe",
        "<img",
        "<object",
        "<embed",
        "ftp:",
        "ws:",
        "wss:",
        "fetch(",
        "xmlhttprequest",
        "import(",
    ] {
        assert!(
            !lower.contains(needle),
            "the viewer contains {needle:?}: it must not reference anything outside itself"
        );
    }
}

#[test]
fn html_viewer_is_self_contained_and_embeds_the_trace() {
    let dir = tempfile::tempdir().unwrap();
    let trace_path = generated_trace(dir.path());
    let out = dir.path().join("v.html");
    view(&trace_path, &out);
    let html = std::fs::read_to_string(&out).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert_self_contained(&html);
    let original: Trace =
        serde_json::from_str(&std::fs::read_to_string(&trace_path).unwrap()).unwrap();
    assert_eq!(embedded_trace(&html), original);
    assert!(html.contains("<canvas"));
}

#[test]
fn run_view_writes_the_replay() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run.html");
    rhoplan()
        .args([
            "run", "--size", "16x16", "--robots", "4", "--steps", "12", "--quiet",
        ])
        .arg("--view")
        .arg(&out)
        .assert()
        .success();
    let html = std::fs::read_to_string(&out).unwrap();
    assert_self_contained(&html);
    let t = embedded_trace(&html);
    assert_eq!(
        (t.width, t.height, t.robots.len(), t.steps.len()),
        (16, 16, 4, 12)
    );
}

#[test]
fn mapf_visualizer_export_has_a_line_per_step() {
    let dir = tempfile::tempdir().unwrap();
    let trace_path = generated_trace(dir.path());
    let trace: Trace =
        serde_json::from_str(&std::fs::read_to_string(&trace_path).unwrap()).unwrap();
    let out = dir.path().join("plan.txt");
    let map = dir.path().join("plan.map");
    rhoplan()
        .arg("export")
        .arg(&trace_path)
        .args(["--format", "mapf-visualizer", "--out"])
        .arg(&out)
        .arg("--map-out")
        .arg(&map)
        .assert()
        .success();
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<_> = text.lines().collect();
    assert_eq!(lines.len(), trace.steps.len() + 1);
    let map_text = std::fs::read_to_string(&map).unwrap();
    let rows: Vec<&str> = map_text.lines().skip(4).collect();
    assert!(map_text.starts_with("type octile\nheight 20\nwidth 20\nmap\n"));
    for (t, line) in lines.iter().enumerate() {
        let (head, body) = line.split_once(':').unwrap();
        assert_eq!(head, t.to_string());
        // Every cell is "(x,y)," — what mapf-visualizer's parser matches.
        let cells: Vec<[u32; 2]> = body
            .split_terminator("),")
            .map(|c| {
                let (x, y) = c.strip_prefix('(').unwrap().split_once(',').unwrap();
                [x.parse().unwrap(), y.parse().unwrap()]
            })
            .collect();
        assert!(body.ends_with("),"));
        let expected: Vec<_> = match t {
            0 => trace.robots.iter().map(|r| r.start).collect(),
            _ => trace.steps[t - 1].positions.clone(),
        };
        assert_eq!(cells, expected, "line {t}");
        for c in cells {
            let row = rows[c[1] as usize].as_bytes();
            assert_eq!(row[c[0] as usize], b'.', "a robot on a static obstacle");
        }
    }
}

#[test]
fn movingai_export_writes_the_map_at_a_step() {
    let dir = tempfile::tempdir().unwrap();
    let trace = write_trace(dir.path(), &small_trace());
    let out = dir.path().join("m.map");
    rhoplan()
        .arg("export")
        .arg(&trace)
        .args(["--format", "movingai-map", "--step", "1", "--out"])
        .arg(&out)
        .assert()
        .success();
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        "type octile\nheight 6\nwidth 8\nmap\n........\n...@....\n....@...\n........\n......@.\n........\n"
    );
}

/// Run `args` (after `render|view|export TRACE`) on `trace` and expect exit 2 with `message`,
/// and no file left behind but the trace.
fn fails_cleanly(dir: &Path, trace: &Path, args: &[&str], message: &str) {
    let before = listing(dir);
    rhoplan()
        .args(&args[..1])
        .arg(trace)
        .args(&args[1..])
        .current_dir(dir)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(message));
    assert_eq!(listing(dir), before, "{args:?} left a file behind");
}

#[test]
fn bad_input_is_an_input_error_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = write_trace(d, &small_trace());
    let text = std::fs::read_to_string(&good).unwrap();
    let truncated = d.join("truncated.json");
    std::fs::write(&truncated, &text[..text.len() / 2]).unwrap();
    let mut short = small_trace();
    short.steps[1].positions.pop();
    let inconsistent = d.join("short.json");
    std::fs::write(&inconsistent, serde_json::to_string(&short).unwrap()).unwrap();

    let png = ["render", "--out", "o.png"];
    fails_cleanly(d, &truncated, &png, "truncated.json:1:");
    fails_cleanly(
        d,
        &truncated,
        &["view", "--out", "o.html"],
        "not a valid trace",
    );
    fails_cleanly(
        d,
        &inconsistent,
        &png,
        "step 2: has 2 positions for 3 robots",
    );
    fails_cleanly(
        d,
        &inconsistent,
        &["export", "--format", "mapf-visualizer", "--out", "o.txt"],
        "2 positions for 3 robots",
    );
    fails_cleanly(
        d,
        &good,
        &["render", "--out", "o.png", "--step", "3"],
        "--step 3 is past the end of the trace",
    );
    fails_cleanly(
        d,
        &good,
        &["render", "--out", "o.gif", "--from", "2", "--to", "1"],
        "--from 2 is after --to 1",
    );
    fails_cleanly(
        d,
        &good,
        &["render", "--out", "o.gif", "--to", "9"],
        "--to 9 is past the end",
    );
    fails_cleanly(
        d,
        &good,
        &["render", "--out", "o.bmp"],
        "unknown extension .bmp",
    );
    fails_cleanly(
        d,
        &good,
        &["render", "--out", "o.gif", "--fps", "0"],
        "--fps",
    );
    fails_cleanly(
        d,
        &good,
        &["render", "--out", "o.png", "--from", "1"],
        "--from is for an animation",
    );
    fails_cleanly(d, &d.join("missing.json"), &png, "cannot read");
}

/// The Chromium binary: `$RHOPLAN_CHROMIUM`, else the first of the usual names on `$PATH`.
fn find_chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("RHOPLAN_CHROMIUM") {
        let p = PathBuf::from(p);
        if !p.is_file() {
            eprintln!("RHOPLAN_CHROMIUM={} is not a file", p.display());
            return None;
        }
        return Some(p);
    }
    let path = std::env::var_os("PATH").unwrap_or_default();
    for name in ["chromium", "chromium-browser", "google-chrome", "chrome"] {
        for dir in std::env::split_paths(&path).chain([PathBuf::from("/usr/bin")]) {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// Run headless Chromium on `url` with `mode` (`--screenshot=F` or `--dump-dom`); its stdout.
fn chromium(exe: &Path, profile: &Path, mode: &str, url: &str) -> String {
    let mut child = Process::new(exe)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-extensions",
            "--hide-scrollbars",
            "--force-device-scale-factor=1",
            "--window-size=800,600",
            "--virtual-time-budget=4000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(mode)
        .arg(url)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("chromium starts");
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut out = String::new();
            if let Some(mut s) = child.stdout.take() {
                std::io::Read::read_to_string(&mut s, &mut out).unwrap();
            }
            assert!(status.success(), "chromium {mode} {url} failed: {status}");
            return out;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("chromium {mode} {url} did not finish in 60 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The viewer in a real browser: it plays, it draws, and it reports no error. It needs
/// Chromium, so it is ignored by default and the test summary says so (`ignored, needs
/// Chromium …`) rather than reporting `ok` for a test that did not run. Run it with
/// `cargo test --test commands display:: -- --ignored` (Chromium on `$PATH` or `RHOPLAN_CHROMIUM`);
/// under `CI=true`, [`the_browser_test_runs_under_ci`] runs it in the normal test run.
#[test]
#[ignore = "needs Chromium: cargo test --test commands display:: -- --ignored (CI=true runs it always)"]
fn html_viewer_plays_in_headless_chromium() {
    viewer_in_chromium();
}

/// Under `CI=true` the browser test is part of the normal run and fails without Chromium;
/// elsewhere this test checks nothing (the browser test itself shows as ignored).
#[test]
fn the_browser_test_runs_under_ci() {
    if std::env::var("CI").as_deref() == Ok("true") {
        viewer_in_chromium();
    }
}

/// The browser test; it fails when no Chromium is found.
fn viewer_in_chromium() {
    let Some(exe) = find_chromium() else {
        panic!(
            "no Chromium found: install Debian's `chromium` package (apt-get install -y \
             chromium) or set RHOPLAN_CHROMIUM to the browser"
        );
    };
    let dir = tempfile::tempdir().unwrap();
    let trace = generated_trace(dir.path());
    let html = dir.path().join("v.html");
    view(&trace, &html);
    let page = format!("file://{}", html.display());
    let still = format!("{page}?step=0");
    let played = format!("{page}?autoplay=1&speed=60&until=15");
    let shot_a = dir.path().join("a.png");
    let shot_b = dir.path().join("b.png");
    // Three browsers at once: two screenshots and the DOM after playing.
    let runs = [
        (format!("--screenshot={}", shot_a.display()), still.clone()),
        (format!("--screenshot={}", shot_b.display()), played.clone()),
        ("--dump-dom".to_string(), played.clone()),
    ];
    let outputs = chromium_all(&exe, dir.path(), "profile", &runs);
    let dom = &outputs[2];
    let title = dom
        .split_once("<title>")
        .and_then(|(_, rest)| rest.split_once("</title>"))
        .map(|(title, _)| title)
        .expect("the page has a title");
    let errors = dom
        .split_once("<pre id=\"errors\"")
        .and_then(|(_, rest)| rest.split_once("</pre>"))
        .map(|(pre, _)| pre)
        .expect("the page has its error box");
    assert!(
        !title.starts_with("rhoplan-error") && !dom.contains("data-status=\"error\""),
        "the viewer reported an error: {title}\n{errors}"
    );
    assert!(
        dom.contains("data-status=\"ok\""),
        "the viewer did not start"
    );
    assert!(
        dom.contains("data-step=\"15\""),
        "playing did not reach step 15: {}",
        dom.lines().find(|l| l.contains("<body")).unwrap_or("")
    );
    let a = std::fs::read(&shot_a).expect("screenshot at step 0");
    let b = std::fs::read(&shot_b).expect("screenshot at step 15");
    assert_ne!(a, b, "the screenshots at steps 0 and 15 are the same");
    for shot in [&shot_a, &shot_b] {
        let img = decode_png(shot);
        // The canvas: below the controls, above the legend.
        let mut colours = std::collections::HashSet::new();
        let mut obstacles = 0;
        for y in 150..480 {
            for x in 0..img.width {
                let c = img.at(x, y);
                colours.insert(c);
                if near(c, OBSTACLE) {
                    obstacles += 1;
                }
            }
        }
        assert!(colours.len() > 3, "{}: the canvas is blank", shot.display());
        assert!(obstacles > 100, "{}: no obstacles drawn", shot.display());
    }
    lifelong_in_chromium(&exe, dir.path());
    diversions_in_chromium(&exe, dir.path());
}

/// Under a motion layer that moves robots off their paths the header counts them (at step 1
/// of this trace, robot 1), apart from the safety waits; under `hold` it does not.
fn diversions_in_chromium(exe: &Path, dir: &Path) {
    let mut pibt = small_trace();
    pibt.info.as_mut().unwrap().motion = Some("pibt".to_string());
    pibt.steps[0].diversions = vec![1];
    let with = write_trace(dir, &pibt);
    let with_html = dir.join("pibt.html");
    view(&with, &with_html);
    let without = dir.join("hold.html");
    view(&write_trace(dir, &small_trace()), &without);
    let url = |html: &Path, step: u32| format!("file://{}?step={step}", html.display());
    let runs: Vec<(String, String)> = [url(&with_html, 1), url(&with_html, 2), url(&without, 1)]
        .into_iter()
        .map(|u| ("--dump-dom".to_string(), u))
        .collect();
    let doms = chromium_all(exe, dir, "diversions-profile", &runs);
    assert!(
        doms[0].contains("<span>diversions 1</span>"),
        "step 1: {}",
        doms[0]
    );
    assert!(
        doms[1].contains("<span>diversions 0</span>"),
        "step 2: {}",
        doms[1]
    );
    assert!(doms[2].contains("data-status=\"ok\"") && !doms[2].contains("<span>diversions"));
}

/// Whether two screenshot colours are the same within 2 per channel.
fn near(a: [u8; 3], b: [u8; 3]) -> bool {
    a.iter().zip(&b).all(|(p, q)| p.abs_diff(*q) <= 2)
}

/// `rhoplan view TRACE --out HTML`, which must succeed.
fn view(trace: &Path, html: &Path) {
    rhoplan()
        .arg("view")
        .arg(trace)
        .arg("--out")
        .arg(html)
        .assert()
        .success();
}

/// One headless Chromium per `(mode, url)` of `runs`, at once, each with its own profile
/// folder `dir/PREFIX-i`; their outputs in order.
fn chromium_all(exe: &Path, dir: &Path, prefix: &str, runs: &[(String, String)]) -> Vec<String> {
    std::thread::scope(|s| {
        let handles: Vec<_> = runs
            .iter()
            .enumerate()
            .map(|(i, (mode, url))| {
                let profile = dir.join(format!("{prefix}-{i}"));
                s.spawn(move || chromium(exe, &profile, mode, url))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    })
}

/// The replay of the hand-made lifelong trace: the counter, and robot 0's next target drawn
/// from step 2 on (not at step 1, where it finishes its first task).
fn lifelong_in_chromium(exe: &Path, dir: &Path) {
    let trace = write_trace(dir, &lifelong_trace());
    let html = dir.join("life.html");
    view(&trace, &html);
    let page = format!("file://{}?trails=0&markers=0&ids=0", html.display());
    // Steps 1 and 2 opened, and step 1 again after stepping 2, 0, 1 (`bench=3` steps on,
    // wrapping round): the targets walk back too.
    let pages = [
        ("1", format!("{page}&step=1")),
        ("2", format!("{page}&step=2")),
        ("back", format!("{page}&step=1&bench=3")),
    ];
    let runs: Vec<(String, String)> = pages
        .iter()
        .flat_map(|(name, url)| {
            let shot = dir.join(format!("life-{name}.png"));
            [
                ("--dump-dom".to_string(), url.clone()),
                (format!("--screenshot={}", shot.display()), url.clone()),
            ]
        })
        .collect();
    let outputs = chromium_all(exe, dir, "life-profile", &runs);
    for (i, t) in [1, 2, 1].into_iter().enumerate() {
        let dom = &outputs[2 * i];
        let body = dom.lines().find(|l| l.contains("<body")).unwrap_or("");
        assert!(
            body.contains("data-status=\"ok\"")
                && body.contains(&format!("data-step=\"{t}\""))
                && body.contains(&format!("data-tasks=\"{t}\"")),
            "{}: {body}",
            pages[i].0
        );
        assert!(
            dom.contains(&format!("<span>tasks done {t} (+1)</span>")),
            "{}: no counter",
            pages[i].0
        );
    }
    // Find the map from its obstacles at steps 1 and 2: columns 3 to 6, rows 1 to 4 (on the
    // canvas, between the controls and the legend, whose swatch has the obstacles' colour).
    let target_side = |name: &str| {
        let img = decode_png(&dir.join(format!("life-{name}.png")));
        let (mut x0, mut y0, mut x1) = (u32::MAX, u32::MAX, 0);
        for y in 100..img.height - 60 {
            for x in 0..img.width {
                if near(img.at(x, y), OBSTACLE) {
                    x0 = x0.min(x);
                    y0 = y0.min(y);
                    x1 = x1.max(x + 1);
                }
            }
        }
        assert!(x1 > x0, "{name}: no obstacle on the screenshot");
        let c = f64::from(x1 - x0) / 4.0;
        let (left, top) = (f64::from(x0) - 3.0 * c, f64::from(y0) - c);
        // The left side of the square on cell (5,3): c / 8 in from the cell's edge.
        img.at(
            (left + 5.125 * c).round() as u32,
            (top + 3.5 * c).round() as u32,
        )
    };
    for (name, colour) in [("1", BACKGROUND), ("2", ROBOTS[0]), ("back", BACKGROUND)] {
        let seen = target_side(name);
        assert!(near(seen, colour), "{name}: {seen:?} on (5,3)");
    }
}

/// The small trace with robot 0's field of view at step 1: a disk of radius 1 around its
/// cell before the move, (0,0).
fn trace_with_views() -> Trace {
    let mut t = small_trace();
    t.steps[0].groups = Some(vec![0, 1, 2]);
    t.steps[0].views = Some(vec![
        vec![[0, 0, 1], [1, 0, 0]],
        vec![[0, 6, 7], [1, 7, 7]],
        vec![[2, 0, 0], [3, 0, 1], [4, 0, 0]],
    ]);
    t
}

const FIELD_OF_VIEW: [u8; 3] = [0xFF, 0xEE, 0x99];

#[test]
fn render_fov_tints_the_cells_the_robot_saw() {
    let dir = tempfile::tempdir().unwrap();
    let trace = write_trace(dir.path(), &trace_with_views());
    let out = dir.path().join("f.png");
    let render = |fov: &str| {
        let mut cmd = rhoplan();
        cmd.args(["render"])
            .arg(&trace)
            .arg("--out")
            .arg(&out)
            .args(["--step", "1", "--scale", "10"]);
        if !fov.is_empty() {
            cmd.args(["--fov", fov]);
        }
        cmd.assert().success();
        decode_png(&out)
    };
    let img = render("2");
    // Robot 2 saw (0,2), (0,3), (1,3), (0,4): the free ones are tinted, the robot on (0,3)
    // is drawn over the tint.
    assert_eq!(img.cell(10, 0, 2), FIELD_OF_VIEW);
    assert_eq!(img.cell(10, 1, 3), FIELD_OF_VIEW);
    assert_eq!(img.cell(10, 0, 4), FIELD_OF_VIEW);
    assert_eq!(img.cell(10, 0, 3), ROBOTS[2]);
    assert_eq!(img.cell(10, 1, 2), BACKGROUND, "(1,2) is outside its view");
    assert_eq!(img.cell(10, 2, 3), BACKGROUND, "(2,3) is outside its view");
    // Another robot's view, and none.
    let img = render("1");
    assert_eq!(img.cell(10, 6, 0), FIELD_OF_VIEW);
    assert_eq!(img.cell(10, 0, 2), BACKGROUND);
    let img = render("");
    assert_eq!(img.cell(10, 6, 0), BACKGROUND);
}

#[test]
fn gif_fov_keeps_the_tint_exact() {
    let dir = tempfile::tempdir().unwrap();
    let trace = write_trace(dir.path(), &trace_with_views());
    let out = dir.path().join("f.gif");
    let render = |fov: &[&str]| {
        rhoplan()
            .args(["render"])
            .arg(&trace)
            .arg("--out")
            .arg(&out)
            .args(["--scale", "10"])
            .args(fov)
            .assert()
            .success();
        decode_gif(&out)
    };
    // The GIF's frame of step 1 (frame 0 is t = 0, before any view) is the PNG's.
    let frames = render(&["--fov", "2"]);
    assert_eq!(frames[1].cell(10, 0, 2), FIELD_OF_VIEW);
    assert_eq!(frames[1].cell(10, 1, 3), FIELD_OF_VIEW);
    assert_eq!(frames[1].cell(10, 0, 3), ROBOTS[2]);
    assert_eq!(frames[1].cell(10, 1, 2), BACKGROUND);
    assert_eq!(frames[0].cell(10, 0, 2), BACKGROUND, "no view at t = 0");
    let frames = render(&[]);
    assert_eq!(frames[1].cell(10, 0, 2), BACKGROUND);
}

#[test]
fn fov_needs_recorded_views_and_a_robot_of_the_trace() {
    let dir = tempfile::tempdir().unwrap();
    let plain = write_trace(dir.path(), &small_trace());
    fails_cleanly(
        dir.path(),
        &plain,
        &["render", "--out", "f.png", "--fov", "0"],
        "holds no fields of view",
    );
    let views = write_trace(dir.path(), &trace_with_views());
    fails_cleanly(
        dir.path(),
        &views,
        &["render", "--out", "f.png", "--fov", "3"],
        "--fov 3: the trace has robots 0 to 2",
    );
    let mut bad = trace_with_views();
    bad.steps[0].views.as_mut().unwrap()[0] = vec![[0, 3, 9]];
    let bad = write_trace(dir.path(), &bad);
    fails_cleanly(
        dir.path(),
        &bad,
        &["render", "--out", "f.png"],
        "step 1, robot 0: view cell (9, 0) is outside the map",
    );
}

#[test]
fn a_limited_run_records_views_that_render_and_replay() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.json");
    let html = dir.path().join("run.html");
    rhoplan()
        .args([
            "run", "--size", "20x20", "--robots", "5", "--steps", "20", "--quiet",
        ])
        .args([
            "--visibility",
            "3",
            "--communication",
            "6",
            "--record-views",
        ])
        .arg("--trace")
        .arg(&path)
        .arg("--view")
        .arg(&html)
        .assert()
        .success();
    let trace: Trace = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let step = &trace.steps[4];
    let groups = step.groups.as_ref().expect("groups recorded");
    assert!(groups.iter().enumerate().all(|(k, &g)| g as usize <= k));
    // Robot 0 saw, at step 5, the disk of radius 3 around its cell after step 4.
    let [x, y] = trace.steps[3].positions[0];
    let view = &step.views.as_ref().expect("views recorded")[0];
    let cells: usize = view.iter().map(|s| (s[2] - s[1] + 1) as usize).sum();
    let inside = (0..20u32)
        .flat_map(|cy| (0..20u32).map(move |cx| (cx, cy)))
        .filter(|&(cx, cy)| {
            let (dx, dy) = (i64::from(cx) - i64::from(x), i64::from(cy) - i64::from(y));
            dx * dx + dy * dy <= 9
        })
        .count();
    assert_eq!(cells, inside);
    let out = dir.path().join("fov.png");
    render(&path, &out, &["--step", "5", "--fov", "0"]);
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("id=\"fov\""));
    assert_eq!(embedded_trace(&page), trace);
}

/// The small trace as a lifelong run: robot 0's first target is (1,0), reached at step 1,
/// and its next (5,3); robot 2's first is (1,3), reached at step 2, and its next (6,5).
fn lifelong_trace() -> Trace {
    let mut t = small_trace();
    t.robots[0].target = [1, 0];
    t.robots[2].target = [1, 3];
    t.info.as_mut().unwrap().tasks = Some("lifelong".to_string());
    t.steps[0].tasks = vec![TraceTask {
        robot: 0,
        target: [5, 3],
    }];
    t.steps[1].tasks = vec![TraceTask {
        robot: 2,
        target: [6, 5],
    }];
    t
}

impl Image {
    /// At scale 10, the pixel of cell (x, y) on the left side of a target's hollow square.
    fn target_side(&self, x: u32, y: u32) -> [u8; 3] {
        self.at(MARGIN + x * 10 + 1, HEADER + y * 10 + 5)
    }

    /// At scale 10, the cell's last pixel (bottom right): outside the robot's disc and the
    /// target's square, so it is the cell's own colour.
    fn corner(&self, x: u32, y: u32) -> [u8; 3] {
        self.at(MARGIN + x * 10 + 9, HEADER + y * 10 + 9)
    }
}

#[test]
fn lifelong_frames_draw_the_current_targets_and_the_finished_tasks() {
    let dir = tempfile::tempdir().unwrap();
    let trace = write_trace(dir.path(), &lifelong_trace());
    rhoplan().arg("validate").arg(&trace).assert().success();
    let frame = |step: &str| {
        let out = dir.path().join(format!("f{step}.png"));
        render(&trace, &out, &["--step", step, "--scale", "10"]);
        decode_png(&out)
    };
    // Step 0: the first targets.
    let img = frame("0");
    assert_eq!(img.target_side(1, 0), ROBOTS[0], "robot 0's first target");
    assert_eq!(img.target_side(5, 3), BACKGROUND);
    assert_eq!(img.corner(1, 0), BACKGROUND);
    // Step 1: robot 0 stands on its first target and finishes it; its next target is not
    // drawn yet (it holds from step 2 on).
    let img = frame("1");
    assert_eq!(img.cell(10, 1, 0), ROBOTS[0], "robot 0 on its target");
    assert_eq!(
        img.corner(1, 0),
        TASK_DONE,
        "the finished task's cell lights up"
    );
    assert_eq!(
        img.target_side(5, 3),
        BACKGROUND,
        "the next target only from step 2"
    );
    assert_eq!(img.target_side(1, 3), ROBOTS[2], "robot 2's first target");
    // Step 2: robot 0's next target is drawn, the flash is gone; robot 2 finishes.
    let img = frame("2");
    assert_eq!(img.target_side(5, 3), ROBOTS[0], "robot 0's next target");
    assert_eq!(img.corner(1, 0), BACKGROUND, "no flash after the step");
    assert_eq!(img.corner(1, 3), TASK_DONE, "robot 2's finished task");
    assert_eq!(
        img.target_side(6, 5),
        BACKGROUND,
        "robot 2's next target from step 3"
    );
    // The same trace without its tasks: the first targets throughout, no flash.
    let mut once = lifelong_trace();
    once.info.as_mut().unwrap().tasks = None;
    once.steps.iter_mut().for_each(|s| s.tasks.clear());
    // Same path as before: the closure renders it.
    write_trace(dir.path(), &once);
    let img = frame("2");
    assert_eq!(img.target_side(5, 3), BACKGROUND);
    assert_eq!(img.corner(1, 3), BACKGROUND);
}

#[test]
fn lifelong_header_counts_the_tasks_and_the_legend_names_the_mark() {
    let dir = tempfile::tempdir().unwrap();
    let svg_at = |trace: &Path, step: &str| {
        let out = dir.path().join("f.svg");
        render(trace, &out, &["--step", step]);
        std::fs::read_to_string(&out).unwrap()
    };
    let life = dir.path().join("life.json");
    std::fs::write(&life, serde_json::to_string(&lifelong_trace()).unwrap()).unwrap();
    let once = write_trace(dir.path(), &small_trace());
    for (step, counter) in [
        ("0", "tasks done 0 (+0)"),
        ("1", "tasks done 1 (+1)"),
        ("2", "tasks done 2 (+1)"),
    ] {
        let svg = svg_at(&life, step);
        assert!(svg.contains(counter), "step {step}: no {counter:?}");
        assert!(!svg.contains("arrived"), "step {step}: arrivals shown");
        assert!(svg.contains("task finished"), "the legend's mark");
    }
    let svg = svg_at(&once, "2");
    assert!(svg.contains("arrived 0 / 3"));
    assert!(!svg.contains("tasks done") && !svg.contains("task finished"));
}

#[test]
fn lifelong_gif_keeps_the_finished_tasks_colour() {
    let dir = tempfile::tempdir().unwrap();
    let trace = write_trace(dir.path(), &lifelong_trace());
    let out = dir.path().join("a.gif");
    render(&trace, &out, &["--scale", "10"]);
    let frames = decode_gif(&out);
    assert_eq!(frames.len(), 3);
    assert_eq!(frames[1].corner(1, 0), TASK_DONE);
    assert_eq!(frames[1].target_side(5, 3), BACKGROUND);
    assert_eq!(frames[2].target_side(5, 3), ROBOTS[0]);
    assert_eq!(frames[2].corner(1, 0), BACKGROUND);
}

#[test]
fn lifelong_replay_embeds_the_tasks() {
    let dir = tempfile::tempdir().unwrap();
    let trace = write_trace(dir.path(), &lifelong_trace());
    let out = dir.path().join("v.html");
    view(&trace, &out);
    let html = std::fs::read_to_string(&out).unwrap();
    assert_self_contained(&html);
    assert_eq!(embedded_trace(&html), lifelong_trace());
    assert!(
        html.contains("\"task_done\":\"#00D26A\""),
        "the mark's colour"
    );
}

/// A simulated lifelong run: the header's counter is the trace's tasks, and a finished
/// task's next target is drawn from the next step on.
#[test]
fn a_lifelong_run_renders_its_throughput_and_next_targets() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.json");
    let html = dir.path().join("run.html");
    rhoplan()
        .args([
            "run", "--size", "16x16", "--robots", "6", "--steps", "60", "--quiet",
        ])
        .args(["--tasks", "lifelong", "--trace"])
        .arg(&path)
        .arg("--view")
        .arg(&html)
        .assert()
        .success();
    let trace: Trace = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(
        embedded_trace(&std::fs::read_to_string(&html).unwrap()),
        trace
    );
    let total: usize = trace.steps.iter().map(|s| s.tasks.len()).sum();
    assert!(total > 0, "no task finished in 60 steps");
    let last = trace.steps.last().unwrap().tasks.len();
    let svg = dir.path().join("last.svg");
    render(&path, &svg, &[]);
    let text = std::fs::read_to_string(&svg).unwrap();
    let counter = format!("tasks done {total} (+{last})");
    assert!(text.contains(&counter), "no {counter:?} in the last frame");
    // The first task whose next target's cell shows nothing else at its step and the next:
    // no robot, no freed cell, no collision mark.
    let shows_nothing = |t: usize, c: [u32; 2]| {
        let s = &trace.steps[t - 1];
        !s.positions.contains(&c)
            && !s.removed.contains(&c)
            && s.collisions.iter().all(|col| col.cell != c)
    };
    let (t, task) = trace
        .steps
        .iter()
        .enumerate()
        .flat_map(|(i, s)| s.tasks.iter().map(move |k| (i + 1, k)))
        .filter(|(t, _)| *t < trace.steps.len())
        .find(|(t, k)| shows_nothing(*t, k.target) && shows_nothing(t + 1, k.target))
        .expect("a task with a visible next target");
    // The palette's first six colours (docs/display.md).
    let palette = [
        ROBOTS[0],
        ROBOTS[1],
        ROBOTS[2],
        [0xD6, 0x27, 0x28],
        [0x94, 0x67, 0xBD],
        [0x8C, 0x56, 0x4B],
    ];
    let [x, y] = task.target;
    for (step, colour) in [(t, BACKGROUND), (t + 1, palette[task.robot as usize])] {
        let out = dir.path().join(format!("s{step}.png"));
        rhoplan()
            .arg("render")
            .arg(&path)
            .arg("--out")
            .arg(&out)
            .args(["--step", &step.to_string(), "--scale", "10"])
            .args(["--trail", "0", "--no-plans"])
            .assert()
            .success();
        assert_eq!(
            decode_png(&out).target_side(x, y),
            colour,
            "step {step}: robot {}'s next target ({x}, {y})",
            task.robot
        );
    }
}
