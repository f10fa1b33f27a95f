//! Every reader of rhoplan on arbitrary input (issue 5): `parse_movingai_map`,
//! `parse_text_grid`, `parse_scen` + `check_scen`, TOML → `Config` + `validate`, JSON → `Trace` +
//! `validation::validate`, and a whole short simulation built from bytes.
//!
//! The checks are the fuzz targets' own (`rhoplan_testkit::fuzz`), so the normal test
//! suite runs on stable what `cargo fuzz` runs on nightly: bounded proptests over arbitrary bytes
//! and over near-valid texts (which reach deeper than noise), then every input of the fuzz
//! corpus (`fuzz/corpus/<target>/`) and every input the fuzzer ever flagged or that pins an
//! edge case (`fuzz/regressions/<target>/`). A reader may refuse its input, never panic.
//!
//! 256 cases per property by default; `PROPTEST_CASES=N` overrides the count.

use rhoplan_testkit::fuzz as harness;

use std::fmt::Write as _;
use std::path::PathBuf;

use proptest::prelude::*;
use rhoplan::config::Settings;
use rhoplan::map::formats::parse_movingai_map;
use rhoplan::simulation::Simulation;
use rhoplan::trace::Trace;
use rhoplan::validation::validate;
use rhoplan_testkit::proptest_config;

// ---------------------------------------------------------------------------------------------
// Near-valid texts
// ---------------------------------------------------------------------------------------------

/// A size as a header may write it: small, zero, huge, negative or not a number.
fn size_word() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (1u64..12).prop_map(|v| v.to_string()),
        1 => Just("0".to_string()),
        1 => Just("100000".to_string()),
        1 => Just("18446744073709551616".to_string()),
        1 => Just("-3".to_string()),
        1 => Just("x".to_string()),
        1 => Just(String::new()),
    ]
}

/// A MovingAI `.map` text: a header that is right most of the time, then rows of cells drawn
/// from the format's characters and a few others, with CRLF, blank lines and garbage.
fn map_text() -> impl Strategy<Value = String> {
    let header = (
        prop::sample::select(vec!["type octile", "type", "typo octile", "", "type a b"]),
        size_word(),
        size_word(),
        any::<bool>(),
        prop::sample::select(vec!["map", "map ", "Map", "", "maps"]),
    );
    let row = "[..@@TGSWO#x ]{0,14}";
    (
        header,
        prop::collection::vec(row, 0..14),
        any::<bool>(),
        prop::sample::select(vec!["", "\n", "\n\n", "\ngarbage\n", "\n  \n"]),
    )
        .prop_map(|((kind, h, w, swap, map), rows, crlf, tail)| {
            let mut lines = vec![kind.to_string()];
            let (a, b) = (format!("height {h}"), format!("width {w}"));
            if swap {
                lines.extend([b, a]);
            } else {
                lines.extend([a, b]);
            }
            lines.push(map.to_string());
            lines.extend(rows);
            let eol = if crlf { "\r\n" } else { "\n" };
            lines.join(eol) + tail
        })
}

/// A plain text grid: rows of `.`, `#`, `@` and a few strangers, comments and blank lines.
fn text_grid() -> impl Strategy<Value = String> {
    prop::collection::vec("[..##@ ;x\t]{0,12}", 0..12).prop_map(|rows| rows.join("\n"))
}

/// A `.scen` text: a version line that is right most of the time, then entries of nine
/// fields (sometimes fewer or more) of small numbers, with the right map name most of the time.
fn scen_text() -> impl Strategy<Value = String> {
    let field = prop_oneof![
        6 => (0u32..10).prop_map(|v| v.to_string()),
        1 => Just("8".to_string()),
        1 => Just("-1".to_string()),
        1 => Just("4294967296".to_string()),
        1 => Just("2.5".to_string()),
        1 => Just(String::new()),
    ];
    let name = prop::sample::select(vec![
        harness::SCEN_MAP.to_string(),
        format!("maps/{}", harness::SCEN_MAP),
        "other.map".to_string(),
        String::new(),
    ]);
    let entry = (name, prop::collection::vec(field, 6..9), any::<bool>()).prop_map(
        |(name, fields, tabs)| {
            let mut all = vec!["0".to_string(), name, "8".into(), "8".into()];
            all.extend(fields);
            all.join(if tabs { "\t" } else { " " })
        },
    );
    (
        prop::sample::select(vec![
            "version 1",
            "version 1.0",
            "version 2",
            "",
            "versio 1",
        ]),
        prop::collection::vec(entry, 0..10),
    )
        .prop_map(|(version, entries)| {
            let mut text = format!("{version}\n");
            for e in entries {
                let _ = writeln!(text, "{e}");
            }
            text
        })
}

/// A TOML text of `Config` keys with values of the right type, the wrong type or out of range.
fn config_text() -> impl Strategy<Value = String> {
    let key = prop::sample::select(vec![
        "width",
        "height",
        "robots",
        "obstacle_share",
        "change_rate",
        "change_mode",
        "keep_connected",
        "dynamic_share",
        "steps",
        "seed",
        "policy",
        "range_table",
        "window_table",
        "estimate_window",
        "planner",
        "assignment",
        "yield_rule",
        "area_radius",
        "max_area_radius",
        "resolution",
        "record_plans",
        "bounded_search",
        "max_cells",
        "max_calls_per_robot",
        "robts",
    ]);
    let value = prop::sample::select(vec![
        "0",
        "1",
        "3",
        "8",
        "16",
        "-1",
        "100",
        "1e300",
        "nan",
        "inf",
        "25.5",
        "9223372036854775807",
        "true",
        "\"fixed:2\"",
        "\"window:adaptive\"",
        "\"fixed:0\"",
        "\"teleport\"",
        "\"astar\"",
        "\"optimal\"",
        "\"priority\"",
        "\"\"",
        "[[0.02, 5], [100, 1]]",
        "[[1, 1], [0.5, 2]]",
        "[]",
        "[[nan, 1]]",
        "[[1, 0]]",
    ]);
    prop::collection::vec((key, value), 0..8).prop_map(|pairs| {
        let mut text = String::new();
        for (k, v) in pairs {
            let _ = writeln!(text, "{k} = {v}");
        }
        text
    })
}

/// The JSON of a real trace: a short run of 3 robots on a 6×6 map.
fn real_trace_json() -> String {
    let config = Settings {
        width: 6,
        height: 6,
        robots: 3,
        obstacle_share: 20.0,
        change_rate: 30.0,
        steps: 8,
        record_plans: true,
        ..Settings::default()
    }
    .config()
    .unwrap();
    let scenario = rhoplan::scenario::Scenario::generate(&config).expect("a scenario");
    let outcome = Simulation::new(&config, scenario)
        .expect("a simulation")
        .with_trace()
        .run();
    let trace = outcome.trace.expect("a trace");
    assert!(validate(&trace).is_valid());
    serde_json::to_string(&trace).expect("a trace serializes")
}

/// A real trace with a few bytes overwritten by JSON-ish characters, or cut short.
fn tampered_trace() -> impl Strategy<Value = Vec<u8>> {
    let json = real_trace_json().into_bytes();
    let len = json.len();
    (
        prop::collection::vec(
            (
                0..len,
                prop::sample::select(b"0123456789[]{},:\"-e.9".to_vec()),
            ),
            1..6,
        ),
        prop::option::of(0..len),
    )
        .prop_map(move |(edits, cut)| {
            let mut bytes = json.clone();
            for (i, b) in edits {
                bytes[i] = b;
            }
            if let Some(cut) = cut {
                bytes.truncate(cut);
            }
            bytes
        })
}

// ---------------------------------------------------------------------------------------------
// Properties: a reader refuses or accepts, never panics
// ---------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(proptest_config(256))]

    #[test]
    fn map_readers_never_panic_on_bytes(data in prop::collection::vec(any::<u8>(), 0..400)) {
        harness::map(&data);
    }

    #[test]
    fn map_readers_never_panic_on_near_maps(text in map_text()) {
        harness::map(text.as_bytes());
    }

    #[test]
    fn text_grid_reader_never_panics(text in text_grid()) {
        harness::map(text.as_bytes());
    }

    #[test]
    fn scen_reader_never_panics_on_bytes(data in prop::collection::vec(any::<u8>(), 0..400)) {
        harness::scen(&data);
    }

    #[test]
    fn scen_reader_never_panics_on_near_scens(text in scen_text()) {
        harness::scen(text.as_bytes());
    }

    #[test]
    fn config_reader_never_panics_on_bytes(data in prop::collection::vec(any::<u8>(), 0..300)) {
        harness::config(&data);
    }

    #[test]
    fn config_reader_never_panics_on_near_configs(text in config_text()) {
        harness::config(text.as_bytes());
    }

    #[test]
    fn trace_reader_never_panics_on_bytes(data in prop::collection::vec(any::<u8>(), 0..300)) {
        harness::trace(&data);
    }

    #[test]
    fn trace_reader_never_panics_on_tampered_traces(data in tampered_trace()) {
        harness::trace(&data);
    }

    #[test]
    #[cfg_attr(debug_assertions, ignore = "long tier: about 2 s unoptimised")]
    fn simulation_from_bytes_validates(data in prop::collection::vec(any::<u8>(), 0..300)) {
        harness::simulation(&data);
    }
}

// ---------------------------------------------------------------------------------------------
// The fuzz corpus and the regression inputs
// ---------------------------------------------------------------------------------------------

/// The files of `fuzz/<folder>/<target>/`, sorted (none if the folder does not exist).
fn inputs(folder: &str, target: &str) -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz")
        .join(folder)
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|entries| {
            entries
                .map(|e| e.expect("a folder entry").path())
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

/// Run `check` on every regression input and corpus file of `target`; panics naming the file.
fn replay(target: &str, check: fn(&[u8])) {
    let regressions = inputs("regressions", target);
    assert!(
        !regressions.is_empty(),
        "fuzz/regressions/{target}/ holds no input"
    );
    for path in regressions.iter().chain(&inputs("corpus", target)) {
        // A running fuzzer may remove a corpus file between the listing and the read.
        let Ok(data) = std::fs::read(path) else {
            continue;
        };
        let outcome = std::panic::catch_unwind(|| check(&data));
        assert!(outcome.is_ok(), "{} panicked", path.display());
    }
}

#[test]
fn map_fuzz_inputs_replay() {
    replay("map", harness::map);
}

#[test]
fn scen_fuzz_inputs_replay() {
    replay("scen", harness::scen);
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
fn config_fuzz_inputs_replay() {
    replay("config", harness::config);
}

#[test]
fn trace_fuzz_inputs_replay() {
    replay("trace", harness::trace);
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 4 s unoptimised")]
fn simulation_fuzz_inputs_replay() {
    replay("simulation", harness::simulation);
}

// ---------------------------------------------------------------------------------------------
// Edge cases pinned by name
// ---------------------------------------------------------------------------------------------

#[test]
fn map_header_past_the_limit_is_refused_before_allocation() {
    let text = "type octile\nheight 100000\nwidth 100000\nmap\n";
    let e = parse_movingai_map(text, rhoplan::map::DEFAULT_MAX_CELLS).unwrap_err();
    let message = e.to_string();
    assert!(message.contains("10000000000 cells"), "{message}");
    assert!(message.contains("limit is 67108864"), "{message}");
    // u64::MAX × u64::MAX does not overflow the check either.
    let text = "type octile\nheight 18446744073709551615\nwidth 18446744073709551615\nmap\n";
    assert!(parse_movingai_map(text, u64::MAX).is_err());
}

#[test]
fn trace_claiming_a_huge_map_is_reported_not_allocated() {
    let mut trace = Trace::new(u32::MAX, u32::MAX);
    trace.obstacles = vec![[u32::MAX - 1, 7]];
    let report = validate(&trace);
    assert!(!report.is_valid());
    assert!(
        report.to_string().contains("exceeds the validator's limit"),
        "{report}"
    );
}

#[test]
fn crlf_maps_read_like_lf_maps() {
    let lf = "type octile\nheight 2\nwidth 3\nmap\n..@\nT..\n";
    let crlf = lf.replace('\n', "\r\n");
    assert_eq!(
        parse_movingai_map(&crlf, 100).expect("a CRLF map"),
        parse_movingai_map(lf, 100).expect("an LF map")
    );
}

// ---------------------------------------------------------------------------------------------
// Regressions of library bugs found by the hardening work
// ---------------------------------------------------------------------------------------------

#[test]
fn regression_huge_robot_count_is_refused_not_a_panic() {
    // Was a panic: `2 * n` overflowed in Scenario::from_map.
    let settings = Settings {
        width: 4,
        height: 4,
        robots: usize::MAX / 2 + 1,
        ..Settings::default()
    };
    assert_eq!(settings.resolve().unwrap_err().key, "robots");
    // The same written by stage in Rust, past the resolver.
    let mut config = Settings {
        width: 4,
        height: 4,
        ..Settings::default()
    }
    .config()
    .unwrap();
    config.scenario.robots = settings.robots;
    let outcome = std::panic::catch_unwind(|| rhoplan::scenario::Scenario::generate(&config));
    assert!(
        matches!(
            outcome,
            Ok(Err(rhoplan::scenario::ScenarioError::Config(_)))
        ),
        "{outcome:?}"
    );
}

#[test]
fn regression_a_map_within_max_cells_is_accepted_whatever_width_and_height_say() {
    // Was refused: Settings::validate checked width × height against max_cells although width
    // and height are ignored when a map is given.
    let grid = rhoplan::map::Grid::new(4, 4).expect("a 4×4 grid");
    // width × height keep their defaults (50 × 50 = 2500 cells), above the limit of 100.
    let config = Settings {
        robots: 2,
        max_cells: 100,
        ..Settings::default()
    }
    .config()
    .unwrap();
    let scenario = rhoplan::scenario::Scenario::from_map(grid, &config, None);
    assert!(scenario.is_ok(), "{scenario:?}");
}
