//! End-to-end tests of the `rhoplan` command (issue 2): `run` and its output files, config
//! files and flags, MovingAI maps, `validate` on good, tampered and malformed traces, the
//! example configs, and every kind of bad input (exit 2, one clear message, nothing written).

use std::fs;

use crate::common::{map_data, repo_file, TestDir};
use predicates::prelude::*;
use predicates::str::contains;
use serde_json::Value;

/// Parse a JSON output file.
fn json(dir: &TestDir, name: &str) -> Value {
    serde_json::from_str(&dir.read(name)).expect("an output file of valid JSON")
}

/// `rhoplan validate FILE` succeeds on `name`.
fn assert_valid(dir: &TestDir, name: &str) {
    dir.rhoplan(["validate", name])
        .assert()
        .code(0)
        .stdout(contains("valid:"));
}

/// The first `n` rows of a MovingAI map file, as text.
fn map_lines(name: &str) -> Vec<String> {
    fs::read_to_string(map_data(name))
        .expect("a test map")
        .lines()
        .map(str::to_string)
        .collect()
}

/// The outputs every bad-input run is asked for; none of them may appear.
const OUTPUTS: [&str; 6] = [
    "--trace",
    "out/t.json",
    "--metrics",
    "out/m.json",
    "--per-step",
    "out/p.csv",
];

/// Run `rhoplan run ARGS` with the output flags and check the refusal: exit 2, a single
/// `error:` message holding every one of `expected`, no panic, no output file.
fn assert_refused(dir: &TestDir, args: &[&str], expected: &[&str]) {
    fs::create_dir_all(dir.path("out")).expect("the output folder");
    let out = dir
        .rhoplan(["run"].iter().chain(args).chain(&OUTPUTS))
        .assert()
        .code(2)
        .get_output()
        .clone();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.starts_with("error: "), "{stderr}");
    assert_eq!(stderr.matches("error:").count(), 1, "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    for e in expected {
        assert!(stderr.contains(e), "{e:?} not in {stderr}");
    }
    let left: Vec<_> = fs::read_dir(dir.path("out"))
        .expect("the output folder")
        .map(|e| e.expect("an entry").file_name())
        .collect();
    assert!(left.is_empty(), "files written: {left:?}");
}

// ---------------------------------------------------------------------------------------------
// rhoplan run
// ---------------------------------------------------------------------------------------------

#[test]
fn run_with_defaults_prints_a_summary() {
    let dir = TestDir::new();
    dir.rhoplan(["run"])
        .assert()
        .code(0)
        .stdout(contains("50×50"))
        .stdout(contains("20 robots"))
        .stdout(contains("policy adaptive"))
        .stdout(contains("150 steps"))
        .stdout(predicate::function(|out: &str| {
            // "cs N (collision avoidance calls), cf N"
            out.split("cs ").skip(1).any(|rest| {
                let (n, rest) = leading_digits(rest);
                n > 0 && rest.starts_with(" (collision avoidance calls), cf ") && {
                    let tail = &rest[" (collision avoidance calls), cf ".len()..];
                    leading_digits(tail).0 > 0
                }
            })
        }))
        .stdout(contains("executed collisions 0"))
        .stderr(predicate::str::is_empty());
}

#[test]
fn the_range_rule_is_a_flag_and_a_config_key_of_run() {
    let dir = TestDir::new();
    let cs = |args: &[&str]| -> (u64, u64) {
        dir.rhoplan(
            ["run", "--policy", "fixed:1", "--metrics", "m.json"]
                .iter()
                .chain(args),
        )
        .assert()
        .code(0);
        let m = json(&dir, "m.json");
        (
            m["metrics"]["cs"].as_u64().expect("cs"),
            m["metrics"]["overdrawn"].as_u64().expect("overdrawn"),
        )
    };
    let both = cs(&[]);
    assert_eq!(both, cs(&["--range-rule", "both"]), "both is the default");
    let either = cs(&["--range-rule", "either"]);
    assert_eq!(both.1, 0, "the rule both never overdraws");
    assert!(either.1 > 0 && either.0 > both.0, "{either:?} vs {both:?}");
    dir.write(
        "c.toml",
        "[simulation]\npolicy = \"fixed:1\"\nrange_rule = \"either\"\n",
    );
    dir.rhoplan(["run", "--config", "c.toml", "--metrics", "m.json"])
        .assert()
        .code(0)
        .stdout(contains("range rule either"));
    assert_eq!(
        json(&dir, "m.json")["metrics"]["cs"].as_u64(),
        Some(either.0)
    );
    assert_refused(
        &dir,
        &["--range-rule", "any"],
        &["range rule", "both or either"],
    );
}

#[test]
fn run_writes_trace_metrics_and_per_step_files() {
    let dir = TestDir::new();
    dir.rhoplan([
        "run",
        "--steps",
        "40",
        "--trace",
        "t.json",
        "--metrics",
        "m.json",
        "--per-step",
        "p.csv",
        "--quiet",
    ])
    .assert()
    .code(0)
    .stdout(predicate::str::is_empty());
    assert_valid(&dir, "t.json");

    let trace = json(&dir, "t.json");
    assert_eq!(trace["format"], "rhoplan-trace");
    assert_eq!(trace["version"], 1);
    assert_eq!(
        (trace["width"].as_u64(), trace["height"].as_u64()),
        (Some(50), Some(50))
    );
    assert_eq!(trace["robots"].as_array().map(Vec::len), Some(20));
    assert_eq!(trace["obstacles"].as_array().map(Vec::len), Some(625));
    assert_eq!(trace["steps"].as_array().map(Vec::len), Some(40));

    let file = json(&dir, "m.json");
    assert_eq!(file["format"], "rhoplan-metrics");
    assert_eq!(file["config"]["steps"], 40);
    let m = &file["metrics"];
    for key in [
        "robots",
        "steps",
        "cs",
        "cf",
        "collisions_found",
        "collisions_repeated",
        "collisions_unresolved",
        "failed_resolutions",
        "replans",
        "safety_waits",
        "executed_collisions",
        "arrived",
        "arrival_rate",
        "makespan",
        "sum_of_path_lengths",
        "sum_of_costs",
        "not_arrived",
    ] {
        assert!(m.get(key).is_some(), "metrics.{key} missing in {m}");
    }
    assert_eq!(m["steps"], 40);
    assert_eq!(m["executed_collisions"], 0);
    for key in [
        "environment_seconds",
        "search_seconds",
        "avoidance_seconds",
        "planning_seconds",
        "total_seconds",
    ] {
        assert!(file["timings"][key].is_f64(), "timings.{key} missing");
    }

    let csv = dir.read("p.csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 40, "one row per step");
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("column {name} in {header:?}"))
    };
    let (t, cs, cf) = (col("t"), col("cs"), col("cf"));
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row.len(), header.len());
        assert_eq!(row[t], (i + 1).to_string());
    }
    let total = |c: usize| -> u64 {
        rows.iter()
            .map(|r| r[c].parse::<u64>().expect("a count"))
            .sum()
    };
    assert_eq!(m["cs"].as_u64(), Some(total(cs)));
    assert_eq!(m["cf"].as_u64(), Some(total(cf)));
}

#[test]
fn same_seed_twice_gives_identical_outputs_except_timings() {
    let dir = TestDir::new();
    let run = |tag: &str, seed: &str| {
        dir.rhoplan([
            "run",
            "--steps",
            "60",
            "--change-rate",
            "20",
            "--seed",
            seed,
            "--trace",
            &format!("t{tag}.json"),
            "--metrics",
            &format!("m{tag}.json"),
            "--quiet",
        ])
        .assert()
        .code(0);
    };
    run("1", "9");
    run("2", "9");
    run("3", "10");
    assert_eq!(dir.read("t1.json"), dir.read("t2.json"));
    let without_timings = |name: &str| {
        let mut v = json(&dir, name);
        assert!(v["timings"].is_object());
        v.as_object_mut().expect("an object").remove("timings");
        v
    };
    assert_eq!(without_timings("m1.json"), without_timings("m2.json"));
    // And the seed matters.
    assert_ne!(dir.read("t1.json"), dir.read("t3.json"));
}

#[test]
fn flags_override_the_config_file_and_map_paths_are_relative_to_it() {
    let dir = TestDir::new();
    for name in ["random-32-32-10.map", "random-32-32-10-random-1.scen"] {
        dir.write(
            &format!("conf/maps/{name}"),
            fs::read(map_data(name)).expect("test data"),
        );
    }
    dir.write(
        "conf/c.toml",
        "[simulation]\nrobots = 4\nsteps = 12\nseed = 7\nchange_rate = 1.0\n\
         policy = \"fixed:2\"\n\n[map]\nfile = \"maps/random-32-32-10.map\"\n\
         scen = \"maps/random-32-32-10-random-1.scen\"\n",
    );
    dir.rhoplan([
        "run",
        "--config",
        "conf/c.toml",
        "--robots",
        "6",
        "--policy",
        "none",
        "--trace",
        "t.json",
        "--metrics",
        "m.json",
    ])
    .assert()
    .code(0)
    .stdout(contains("random-32-32-10.map (32×32)"))
    .stdout(contains("6 of the scenario's 461 agents"));
    let config = &json(&dir, "m.json")["config"];
    assert_eq!(config["robots"], 6, "flag beats the file");
    assert_eq!(config["policy"], "none", "flag beats the file");
    assert_eq!(config["steps"], 12, "from the file");
    assert_eq!(config["seed"], 7, "from the file");
    assert_eq!(config["change_rate"], 1.0, "from the file");
    let trace = json(&dir, "t.json");
    assert_eq!(trace["width"], 32);
    assert_eq!(trace["obstacles"].as_array().map(Vec::len), Some(102));
    // The scenario's first entries, in order: 11 6 → 7 18, then 29 9 → 1 16.
    assert_eq!(trace["robots"][0]["start"], serde_json::json!([11, 6]));
    assert_eq!(trace["robots"][0]["target"], serde_json::json!([7, 18]));
    assert_eq!(trace["robots"][1]["start"], serde_json::json!([29, 9]));
    assert_eq!(trace["steps"].as_array().map(Vec::len), Some(12));
    assert_valid(&dir, "t.json");
}

#[test]
fn unknown_config_key_names_the_key_and_its_place() {
    let dir = TestDir::new();
    dir.write("c.toml", "[simulation]\nrobots = 5\nrobts = 3\n");
    assert_refused(&dir, &["--config", "c.toml"], &["c.toml:3:1", "robts"]);
    dir.write(
        "d.toml",
        "[simulation]\nrobots = 5\n\n[map]\nfiel = \"x.map\"\n",
    );
    assert_refused(&dir, &["--config", "d.toml"], &["d.toml:5:1", "fiel"]);
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
fn movingai_maps_run_and_their_traces_validate() {
    let maps: [(&str, Option<&str>, u64, u64); 5] = [
        (
            "random-32-32-10.map",
            Some("random-32-32-10-random-1.scen"),
            32,
            32,
        ),
        ("room-64-64-8.map", None, 64, 64),
        ("warehouse-10-20-10-2-1.map", None, 161, 63),
        ("maze-32-32-2.map", None, 32, 32),
        ("empty-32-32.map", None, 32, 32),
    ];
    for (map, scen, width, height) in maps {
        let dir = TestDir::new();
        let map_path = map_data(map);
        let mut args = vec![
            "run".to_string(),
            "--map".into(),
            map_path.display().to_string(),
            "--steps".into(),
            "40".into(),
            "--change-rate".into(),
            "2".into(),
            "--dynamic-share".into(),
            "20".into(),
            "--trace".into(),
            "t.json".into(),
            "--metrics".into(),
            "m.json".into(),
        ];
        if let Some(scen) = scen {
            args.extend(["--scen".into(), map_data(scen).display().to_string()]);
        }
        dir.rhoplan(&args)
            .assert()
            .code(0)
            .stdout(contains(map))
            .stdout(contains("executed collisions 0"));
        let trace = json(&dir, "t.json");
        assert_eq!(
            (trace["width"].as_u64(), trace["height"].as_u64()),
            (Some(width), Some(height)),
            "{map}"
        );
        let metrics = json(&dir, "m.json");
        assert_eq!(
            (
                metrics["config"]["width"].as_u64(),
                metrics["config"]["height"].as_u64()
            ),
            (Some(width), Some(height)),
            "{map}: the echoed config gives the map's size"
        );
        assert_valid(&dir, "t.json");
    }
}

#[test]
fn local_repair_on_a_city_map_validates() {
    let dir = TestDir::new();
    let map = map_data("Berlin_1_256.map").display().to_string();
    let args = [
        "run",
        "--map",
        &map,
        "--robots",
        "150",
        "--steps",
        "40",
        "--change-rate",
        "2",
        "--dynamic-share",
        "30",
        "--planner",
        "astar",
        "--replanning",
        "repair",
        "--replan-horizon",
        "8",
        "--policy",
        "window:adaptive",
        "--trace",
        "t.json",
        "--metrics",
        "m.json",
    ];
    dir.rhoplan(args)
        .assert()
        .code(0)
        .stdout(contains("executed collisions 0"));
    assert_valid(&dir, "t.json");
    // Obstacles did land on paths, so the repair really ran.
    assert!(json(&dir, "m.json")["metrics"]["replans"].as_u64() > Some(0));
}

#[test]
fn impossible_but_well_formed_scenario_runs_and_reports_who_did_not_arrive() {
    let dir = TestDir::new();
    // A plain text grid cut in two by a wall; robot 0's target lies behind it.
    dir.write(
        "walled.txt",
        "; a wall at x = 5 cuts the map in two\n\
         .....#....\n\
         .....#....\n\
         .....#....\n",
    );
    dir.write(
        "walled.scen",
        "version 1\n\
         0\twalled.txt\t10\t3\t0\t0\t8\t1\t9\n\
         0\twalled.txt\t10\t3\t1\t2\t3\t2\t2\n",
    );
    dir.rhoplan([
        "run",
        "--map",
        "walled.txt",
        "--scen",
        "walled.scen",
        "--robots",
        "2",
        "--change-rate",
        "0",
        "--steps",
        "30",
        "--metrics",
        "m.json",
        "--trace",
        "t.json",
    ])
    .assert()
    .code(0)
    .stdout(contains("arrived 1/2"))
    .stdout(contains("not on target at the end: 1 robot: "))
    .stdout(contains("1 with no path to their target at the last step"))
    .stdout(contains("\n    robots 0\n"));
    let m = &json(&dir, "m.json")["metrics"];
    assert_eq!(m["not_arrived"], serde_json::json!([0]));
    assert_eq!(m["arrived"], 1);
    assert_eq!(m["makespan"], Value::Null);
    assert_valid(&dir, "t.json");
}

#[test]
fn example_configs_run_and_validate() {
    let examples: [(&str, &str, f64); 3] = [
        ("paper-low-omega.toml", "change_rate", 1.0),
        ("paper-high-omega.toml", "change_rate", 40.0),
        ("movingai-room.toml", "dynamic_share", 20.0),
    ];
    for (example, key, value) in examples {
        let dir = TestDir::new();
        let config = repo_file(&format!("configs/{example}"));
        dir.rhoplan([
            "run",
            "--config",
            &config.display().to_string(),
            "--steps",
            "20",
            "--trace",
            "t.json",
            "--metrics",
            "m.json",
        ])
        .assert()
        .code(0)
        .stdout(contains("20 steps"));
        let file = json(&dir, "m.json");
        assert_eq!(file["config"][key].as_f64(), Some(value), "{example}");
        assert_eq!(file["config"]["steps"], 20, "{example}");
        assert_valid(&dir, "t.json");
    }
    // The room example runs on the room map, with ω = 2.
    let dir = TestDir::new();
    let config = repo_file("configs/movingai-room.toml");
    dir.rhoplan([
        "run",
        "--config",
        &config.display().to_string(),
        "--steps",
        "5",
        "--trace",
        "t.json",
    ])
    .assert()
    .code(0)
    .stdout(contains("room-64-64-8.map (64×64)"))
    .stdout(contains("ω 2 %"));
}

// ---------------------------------------------------------------------------------------------
// rhoplan validate
// ---------------------------------------------------------------------------------------------

/// A trace of a real run, parsed, for tampering.
fn real_trace(dir: &TestDir) -> Value {
    dir.rhoplan(["run", "--steps", "20", "--trace", "t.json", "--quiet"])
        .assert()
        .code(0);
    json(dir, "t.json")
}

#[test]
fn validate_bounds_a_run_by_its_robots_alone_on_its_maps() {
    let dir = TestDir::new();
    // The paper's map at ω = 5: the run's sum of costs is at least the bound's.
    dir.rhoplan(["run", "--steps", "150", "--trace", "t.json", "--quiet"])
        .assert()
        .code(0);
    let out = dir
        .rhoplan(["validate", "--bound", "t.json"])
        .assert()
        .code(0)
        .get_output()
        .clone();
    let text = String::from_utf8_lossy(&out.stdout);
    let number = |after: &str| -> u64 {
        let rest = text.split(after).nth(1).expect(after);
        let word = rest.split([' ', ';']).next().unwrap_or("");
        word.parse()
            .unwrap_or_else(|_| panic!("a number after {after:?} in {text}"))
    };
    let (alone, run) = (
        number("sum of earliest arrivals "),
        number("the run's sum of costs "),
    );
    assert!(alone > 0 && run >= alone, "{text}");
    let ratio = format!("({:.3} × the bound)", run as f64 / alone as f64);
    assert!(text.contains(&ratio), "{ratio} in {text}");
    // Lifelong tasks: targets change, no bound, a warning.
    dir.rhoplan([
        "run", "--steps", "20", "--tasks", "lifelong", "--trace", "l.json", "--quiet",
    ])
    .assert()
    .code(0);
    dir.rhoplan(["validate", "--bound", "l.json"])
        .assert()
        .code(0)
        .stderr(contains(
            "--bound has no effect on a trace of lifelong tasks",
        ));
}

#[test]
fn validate_names_the_step_and_robot_of_a_two_cell_jump() {
    let dir = TestDir::new();
    let mut trace = real_trace(&dir);
    let width = trace["width"].as_u64().expect("a width");
    let p = &mut trace["steps"][4]["positions"][3];
    let x = p[0].as_u64().expect("an x");
    p[0] = if x + 2 < width { x + 2 } else { x - 2 }.into();
    dir.write("bad.json", trace.to_string());
    dir.rhoplan(["validate", "bad.json"])
        .assert()
        .code(1)
        .stderr(contains("bad.json: invalid trace"))
        .stderr(contains("step 5, robot 3: moves from"))
        .stderr(contains("more than one cell"))
        .stderr(contains("panicked").not());
}

#[test]
fn validate_names_the_step_and_robots_of_a_collision() {
    let dir = TestDir::new();
    // A real trace: robot 1 put on robot 0's cell at step 10.
    let mut trace = real_trace(&dir);
    let cell = trace["steps"][9]["positions"][0].clone();
    trace["steps"][9]["positions"][1] = cell;
    dir.write("bad.json", trace.to_string());
    dir.rhoplan(["validate", "bad.json"])
        .assert()
        .code(1)
        .stderr(contains("step 10, robot 0: vertex collision with robot 1"));

    // A hand-made corridor of two cells: both robots wait (valid), or swap (invalid).
    let corridor = |positions: &str| {
        format!(
            r#"{{"format": "rhoplan-trace", "version": 1, "width": 2, "height": 1,
                "obstacles": [],
                "robots": [{{"start": [0, 0], "target": [1, 0]}},
                           {{"start": [1, 0], "target": [0, 0]}}],
                "steps": [{{"t": 1, "removed": [], "added": [], "positions": {positions}}}]}}"#
        )
    };
    dir.write("wait.json", corridor("[[0, 0], [1, 0]]"));
    assert_valid(&dir, "wait.json");
    dir.write("swap.json", corridor("[[1, 0], [0, 0]]"));
    dir.rhoplan(["validate", "swap.json"])
        .assert()
        .code(1)
        .stderr(contains("step 1, robot 0: swap collision with robot 1"));
    dir.write("vertex.json", corridor("[[1, 0], [1, 0]]"));
    dir.rhoplan(["validate", "vertex.json"])
        .assert()
        .code(1)
        .stderr(contains("step 1, robot 0: vertex collision with robot 1"));
}

#[test]
fn malformed_or_truncated_trace_is_exit_2_with_line_and_column() {
    let dir = TestDir::new();
    real_trace(&dir);
    let text = dir.read("t.json");
    dir.write("cut.json", &text[..text.len() / 2]);
    dir.rhoplan(["validate", "cut.json"])
        .assert()
        .code(2)
        .stderr(predicate::function(|e: &str| {
            located(e, "error: cut.json:1:")
        }))
        .stderr(contains("panicked").not());
    dir.write(
        "bad.json",
        "{\n  \"format\": \"rhoplan-trace\",\n  \"version\": ,\n}\n",
    );
    dir.rhoplan(["validate", "bad.json"])
        .assert()
        .code(2)
        .stderr(predicate::function(|e: &str| {
            located(e, "error: bad.json:3:")
        }));
    dir.rhoplan(["validate", "missing.json"])
        .assert()
        .code(2)
        .stderr(contains("missing.json"));
}

// ---------------------------------------------------------------------------------------------
// Bad input: exit 2, one clear message naming the problem and its place, nothing written
// ---------------------------------------------------------------------------------------------

#[test]
fn truncated_map_is_refused() {
    let dir = TestDir::new();
    let lines = map_lines("empty-32-32.map");
    dir.write("cut.map", lines[..10].join("\n"));
    assert_refused(&dir, &["--map", "cut.map"], &["cut.map:", "too few rows"]);
    dir.write("head.map", "type octile\nheight 32\n");
    assert_refused(&dir, &["--map", "head.map"], &["head.map", "end of file"]);
}

#[test]
fn unknown_map_cell_is_refused_with_its_place() {
    let dir = TestDir::new();
    let mut lines = map_lines("empty-32-32.map");
    lines[6].replace_range(3..4, "x");
    dir.write("x.map", lines.join("\n"));
    assert_refused(
        &dir,
        &["--map", "x.map"],
        &["x.map:7:4", "unknown cell 'x'"],
    );
    dir.write("x.txt", "....\n..?.\n");
    assert_refused(
        &dir,
        &["--map", "x.txt"],
        &["x.txt:2:3", "unknown cell '?'"],
    );
}

#[test]
fn short_map_row_is_refused_with_its_place() {
    let dir = TestDir::new();
    let mut lines = map_lines("empty-32-32.map");
    lines[9].truncate(20);
    dir.write("short.map", lines.join("\n"));
    assert_refused(
        &dir,
        &["--map", "short.map"],
        &["short.map:10:", "row has 20 cells, expected 32"],
    );
}

#[test]
fn map_header_that_disagrees_with_the_rows_is_refused() {
    let dir = TestDir::new();
    let mut lines = map_lines("empty-32-32.map");
    lines[1] = "height 33".into();
    dir.write("tall.map", lines.join("\n"));
    assert_refused(
        &dir,
        &["--map", "tall.map"],
        &["tall.map:", "expected 33, found 32"],
    );
    let mut lines = map_lines("empty-32-32.map");
    lines[2] = "width 31".into();
    dir.write("narrow.map", lines.join("\n"));
    assert_refused(
        &dir,
        &["--map", "narrow.map"],
        &["narrow.map:5:", "row has 32 cells, expected 31"],
    );
}

#[test]
fn huge_map_header_is_refused_before_allocation() {
    let dir = TestDir::new();
    dir.write(
        "huge.map",
        "type octile\nheight 1000000\nwidth 1000000\nmap\n....\n",
    );
    assert_refused(&dir, &["--map", "huge.map"], &["huge.map"]);
}

#[test]
fn scen_start_on_a_wall_or_off_the_map_is_refused() {
    let dir = TestDir::new();
    let map = map_data("random-32-32-10.map").display().to_string();
    // (7, 0) is an obstacle of random-32-32-10.
    dir.write(
        "wall.scen",
        "version 1\n0\trandom-32-32-10.map\t32\t32\t7\t0\t1\t1\t1\n",
    );
    assert_refused(
        &dir,
        &["--map", &map, "--scen", "wall.scen", "--robots", "1"],
        &["wall.scen:2", "start (7, 0) is an obstacle"],
    );
    dir.write(
        "off.scen",
        "version 1\n0\trandom-32-32-10.map\t32\t32\t0\t0\t1\t1\t1\n\
         0\trandom-32-32-10.map\t32\t32\t40\t3\t2\t1\t1\n",
    );
    assert_refused(
        &dir,
        &["--map", &map, "--scen", "off.scen", "--robots", "2"],
        &["off.scen:3", "(40, 3)", "outside"],
    );
}

#[test]
fn more_robots_than_free_cells_is_refused() {
    let dir = TestDir::new();
    assert_refused(&dir, &["--robots", "5000"], &["5000 robots", "1872"]);
    let map = map_data("empty-32-32.map").display().to_string();
    assert_refused(
        &dir,
        &["--map", &map, "--robots", "600"],
        &["empty-32-32.map", "600 robots need 1200", "1024"],
    );
}

#[test]
fn change_rate_above_100_is_refused() {
    let dir = TestDir::new();
    assert_refused(&dir, &["--change-rate", "101"], &["change_rate", "101"]);
    assert_refused(&dir, &["--change-rate=-1"], &["change_rate", "-1"]);
}

#[test]
fn out_of_range_value_in_a_config_file_names_the_file_and_line() {
    let dir = TestDir::new();
    dir.write("c.toml", "[simulation]\nrobots = 5\nchange_rate = 101.0\n");
    assert_refused(
        &dir,
        &["--config", "c.toml"],
        &["c.toml:3:", "change_rate", "101"],
    );
}

#[test]
fn obstacle_share_of_100_is_refused() {
    let dir = TestDir::new();
    assert_refused(&dir, &["--obstacles", "100"], &["obstacle_share", "100"]);
}

#[test]
fn zero_sized_map_is_refused() {
    let dir = TestDir::new();
    assert_refused(&dir, &["--size", "0x5"], &["--size", "0x5"]);
    dir.write("c.toml", "[simulation]\nwidth = 0\n");
    assert_refused(&dir, &["--config", "c.toml"], &["width", "0×50"]);
}

#[test]
fn unparsable_policy_is_refused() {
    let dir = TestDir::new();
    assert_refused(&dir, &["--policy", "lazy"], &["--policy", "'lazy'"]);
    assert_refused(&dir, &["--policy", "fixed:0"], &["--policy", "fixed:0"]);
    dir.write("c.toml", "[simulation]\npolicy = \"fixed:x\"\n");
    assert_refused(&dir, &["--config", "c.toml"], &["c.toml:2:", "fixed:x"]);
}

#[test]
fn scen_without_map_is_refused() {
    let dir = TestDir::new();
    dir.write(
        "s.scen",
        "version 1\n0\trandom-32-32-10.map\t32\t32\t0\t0\t1\t1\t1\n",
    );
    assert_refused(&dir, &["--scen", "s.scen"], &["--map"]);
    dir.write("c.toml", "[map]\nscen = \"s.scen\"\n");
    assert_refused(
        &dir,
        &["--config", "c.toml"],
        &["scenario file needs a map file"],
    );
}

#[test]
fn output_into_a_missing_folder_is_refused_before_running() {
    let dir = TestDir::new();
    let out = dir
        .rhoplan(["run", "--metrics", "m.json", "--trace", "nowhere/t.json"])
        .assert()
        .code(2)
        .stderr(contains("error: cannot write nowhere/t.json"))
        .stderr(contains("does not exist"))
        .get_output()
        .clone();
    assert!(out.stdout.is_empty(), "it ran anyway");
    assert!(!dir.path("m.json").exists(), "a file was written");
    assert!(!dir.path("nowhere").exists());
}

/// `run --visibility --communication`: limited knowledge end to end. The outputs name the
/// radii and count surprises; the trace holds the groups and views and validates; radii that
/// cover the map give the global run's totals; the default run's files hold none of it.
#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
fn run_with_limited_visibility_and_communication() {
    let dir = TestDir::new();
    dir.rhoplan([
        "run",
        "--visibility",
        "0.5",
        "--communication",
        "4",
        "--unseen-cells",
        "free",
        "--record-views",
        "--trace",
        "t.json",
        "--metrics",
        "m.json",
        "--per-step",
        "p.csv",
    ])
    .assert()
    .code(0)
    .stdout(contains(
        "limited knowledge: visibility 0.5, communication 4",
    ));
    assert_valid(&dir, "t.json");
    let m = json(&dir, "m.json");
    assert_eq!(m["config"]["visibility"], 0.5);
    assert_eq!(m["config"]["unseen_cells"], "free");
    let surprises = m["metrics"]["surprises"]
        .as_u64()
        .expect("surprises counted");
    assert!(surprises > 0);
    let t = json(&dir, "t.json");
    let steps = t["steps"].as_array().unwrap();
    assert!(steps
        .iter()
        .all(|s| s["groups"].as_array().unwrap().len() == 20));
    let listed: u64 = steps
        .iter()
        .map(|s| s["surprises"].as_array().map_or(0, |a| a.len() as u64))
        .sum();
    assert_eq!(listed, surprises);
    let per_step = dir.read("p.csv");
    assert!(per_step
        .lines()
        .next()
        .unwrap()
        .ends_with(",surprises,tasks_finished"));

    // Radii covering the 50×50 map (diagonal 70.7): the global run's totals.
    dir.rhoplan(["run", "--metrics", "global.json", "--quiet"])
        .assert()
        .code(0);
    dir.rhoplan([
        "run",
        "--visibility",
        "80",
        "--communication",
        "80",
        "--metrics",
        "eighty.json",
        "--quiet",
    ])
    .assert()
    .code(0);
    let (global, eighty) = (json(&dir, "global.json"), json(&dir, "eighty.json"));
    assert_eq!(global["metrics"], eighty["metrics"]);
    let text = dir.read("global.json");
    for key in [
        "visibility",
        "communication",
        "unseen_cells",
        "record_views",
        "surprises",
    ] {
        assert!(!text.contains(key), "the default metrics file names {key}");
    }
}

/// A config file sets the radii too; a flag overrides it.
#[test]
fn radii_come_from_the_config_file_and_flags_override_them() {
    let dir = TestDir::new();
    dir.write(
        "c.toml",
        "[simulation]\nsteps = 20\nvisibility = 4\ncommunication = \"global\"\n",
    );
    dir.rhoplan(["run", "--config", "c.toml", "--metrics", "m.json"])
        .assert()
        .code(0)
        .stdout(contains("visibility 4, communication global"));
    assert_eq!(json(&dir, "m.json")["config"]["visibility"], 4.0);
    dir.rhoplan([
        "run",
        "--config",
        "c.toml",
        "--visibility",
        "global",
        "--metrics",
        "m.json",
    ])
    .assert()
    .code(0)
    .stdout(contains("limited knowledge").not());
    assert!(json(&dir, "m.json")["config"].get("visibility").is_none());
}

#[test]
fn the_per_step_csv_writes_the_estimate_at_six_significant_digits() {
    let dir = TestDir::new();
    dir.rhoplan(["run", "--steps", "40", "--per-step", "p.csv", "-q"])
        .assert()
        .code(0);
    let text = dir.read("p.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let column = header
        .iter()
        .position(|h| *h == "omega_hat")
        .expect("omega_hat");
    let mut fractions = 0;
    for line in lines {
        let cell = line.split(',').nth(column).expect("an omega_hat cell");
        let digits = cell.chars().filter(char::is_ascii_digit).count();
        assert!(digits <= 7, "ω̂ {cell} in {line}");
        fractions += usize::from(cell.contains('.') && !cell.ends_with(".0"));
    }
    assert!(fractions > 0, "no fractional estimate to look at");
}

/// A flag overrides the config file: a config key it makes moot is not an error, while the
/// same flag against the default (or a key against the same file) is (tests/commands/bad_input.rs).
#[test]
fn a_flag_may_make_a_config_key_moot() {
    let dir = TestDir::new();
    dir.write(
        "c.toml",
        "[simulation]\nwidth = 64\nheight = 64\nobstacle_share = 10\nsteps = 5\n",
    );
    dir.rhoplan([
        "run",
        "--config",
        "c.toml",
        "--map",
        map_data("random-32-32-10.map")
            .to_str()
            .expect("a UTF-8 path"),
    ])
    .assert()
    .code(0)
    .stdout(contains("random-32-32-10.map (32×32)"));
}

#[test]
fn the_summary_explains_unresolved_collisions_and_missed_arrivals() {
    let dir = TestDir::new();
    // Too few steps for anyone to arrive: every robot is still on its way.
    let out = dir
        .rhoplan(["run", "--steps", "3"])
        .assert()
        .code(0)
        .get_output()
        .clone();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("arrived 0/20 (0 %) within 3 steps"), "{text}");
    assert!(
        text.contains("not on target at the end: 20 robots: ")
            && text.contains(" still on their way (their plans reach the target "),
        "{text}"
    );
    // A crowd on a fast map leaves collisions unresolved: the summary says what that means.
    let out = dir
        .rhoplan([
            "run",
            "--steps",
            "40",
            "--robots",
            "40",
            "--change-rate",
            "30",
        ])
        .assert()
        .code(0)
        .get_output()
        .clone();
    let text = String::from_utf8_lossy(&out.stdout);
    let unresolved: u64 = text
        .split("left unresolved ")
        .nth(1)
        .and_then(|r| r.split(';').next())
        .and_then(|n| n.parse().ok())
        .expect("the count of unresolved collisions");
    assert!(unresolved > 0, "{text}");
    assert!(
        text.contains("(left unresolved: collisions in range that avoidance did not resolve"),
        "{text}"
    );
    assert!(text.contains("executed collisions 0"), "{text}");
}

#[test]
fn a_stage_1_run_says_what_ran() {
    let dir = TestDir::new();
    dir.rhoplan(["run", "--no-resolution", "--steps", "10"])
        .assert()
        .code(0)
        .stdout(contains("no resolution (stage 1"))
        .stdout(contains("policy").not());
}

#[test]
fn plans_are_recorded_for_the_view_alone() {
    let dir = TestDir::new();
    dir.rhoplan([
        "run",
        "--steps",
        "6",
        "--record-plans",
        "--view",
        "v.html",
        "-q",
    ])
    .assert()
    .code(0);
    assert!(dir.read("v.html").contains("\"plans\""));
}

#[test]
fn a_bounded_search_without_a_time_window_is_refused_and_with_one_runs() {
    let dir = TestDir::new();
    dir.rhoplan([
        "run",
        "--bounded-search",
        "--steps",
        "5",
        "--metrics",
        "m.json",
    ])
    .assert()
    .code(2)
    .stderr(contains("bounded_search: needs a time-window policy"))
    .stderr(contains("not adaptive"));
    assert!(!dir.path("m.json").exists(), "no output on bad input");
    dir.rhoplan([
        "run",
        "--bounded-search",
        "--policy",
        "window:5",
        "--steps",
        "30",
        "--trace",
        "t.json",
    ])
    .assert()
    .code(0)
    .stdout(contains("executed collisions 0"));
    assert_valid(&dir, "t.json");
}

#[test]
fn run_removes_the_temporary_files_a_killed_run_left_for_its_outputs() {
    let dir = TestDir::new();
    // A run killed while writing out/t.json left its temporary file (the process id
    // 4294967295 runs nowhere); the others are not stale ones of this run's outputs.
    let stale = "out/.rhoplan-tmp-t.json-4294967295-a1B2c3";
    let me = std::process::id();
    let kept = [
        format!("out/.rhoplan-tmp-t.json-{me}-a1B2c3"), // its process (this test) runs
        "out/.rhoplan-tmp-u.json-4294967295-a1B2c3".to_string(), // another file's
        "out/.rhoplan-tmp-t.json-4294967295-a1B2c3.txt".to_string(),
        "out/notes.txt".to_string(),
    ];
    for name in kept.iter().map(String::as_str).chain([stale]) {
        dir.write(name, "partial");
    }
    dir.rhoplan(["run", "--steps", "3", "--trace", "out/t.json", "-q"])
        .assert()
        .code(0);
    assert!(
        !dir.path(stale).exists(),
        "the stale temporary file is left"
    );
    for name in &kept {
        assert!(dir.path(name).exists(), "{name} removed");
    }
    assert_valid(&dir, "out/t.json");
    // What the run writes leaves no temporary file behind.
    let names: Vec<String> = fs::read_dir(dir.path("out"))
        .expect("out/")
        .map(|e| {
            e.expect("an entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    assert_eq!(names.len(), kept.len() + 1, "{names:?}");
}

// ---------------------------------------------------------------------------------------------
// Unwritable standard streams (issue 13): a closed pipe ends quietly, a failed write is exit 1
// ---------------------------------------------------------------------------------------------

/// The writing end of a pipe whose reading end is already closed: every write to it fails
/// with `EPIPE`, from the first one on (no race with a reader that goes away later).
fn closed_pipe() -> std::process::Stdio {
    let mut reader = std::process::Command::new("true")
        .stdin(std::process::Stdio::piped())
        .spawn()
        .expect("`true` runs");
    let end = reader.stdin.take().expect("its stdin");
    reader.wait().expect("`true` ends");
    std::process::Stdio::from(end)
}

/// `/dev/full`: every write to it fails with `ENOSPC`.
fn full_device() -> Option<std::process::Stdio> {
    fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .ok()
        .map(std::process::Stdio::from)
}

/// A folder with a short trace `t.json` and a shard of a tiny study in `s1/`.
fn stream_fixtures() -> TestDir {
    let dir = TestDir::new();
    dir.rhoplan([
        "run", "--steps", "8", "--robots", "4", "--trace", "t.json", "-q",
    ])
    .assert()
    .code(0);
    dir.rhoplan([
        "paper",
        "--sims",
        "1",
        "--rates",
        "0",
        "--steps",
        "5",
        "--robots",
        "4",
        "--policies",
        "none",
        "--shard",
        "1/1",
        "--out",
        "s1",
        "-q",
    ])
    .assert()
    .code(0);
    dir
}

/// Every command that prints, as it prints on success.
const PRINTING: [&[&str]; 12] = [
    &["run", "--steps", "5", "--robots", "4"],
    &["validate", "t.json"],
    &[
        "paper",
        "--sims",
        "1",
        "--rates",
        "0",
        "--steps",
        "5",
        "--robots",
        "4",
        "--policies",
        "none",
        "--out",
        "p",
    ],
    &["merge", "s1", "--out", "m"],
    &["render", "t.json", "--out", "f.png"],
    &["render", "t.json", "--out", "f.gif", "--to", "3"],
    &["view", "t.json", "--out", "v.html"],
    &[
        "export",
        "t.json",
        "--format",
        "mapf-visualizer",
        "--out",
        "plan.txt",
    ],
    &[
        "export",
        "t.json",
        "--format",
        "movingai-map",
        "--out",
        "m.map",
    ],
    &["run", "--help"],
    &["--version"],
    &[
        "lorr",
        "check",
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/lorr/random.domain/MR23-I-04.json"
        ),
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/lorr/random.domain/MR23-I-04.best.json"
        ),
    ],
];

/// Run `rhoplan ARGS` in `dir` with these streams; (exit code, stderr if captured).
fn with_streams(
    dir: &TestDir,
    args: &[&str],
    stdout: std::process::Stdio,
    stderr: Option<std::process::Stdio>,
) -> (Option<i32>, String) {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_rhoplan"));
    cmd.current_dir(dir.path("")).args(args).stdout(stdout);
    let captured = stderr.is_none();
    cmd.stderr(stderr.unwrap_or_else(std::process::Stdio::piped));
    let out = cmd.output().expect("rhoplan runs");
    let text = if captured {
        String::from_utf8_lossy(&out.stderr).into_owned()
    } else {
        String::new()
    };
    (out.status.code(), text)
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
fn a_closed_stdout_ends_every_command_quietly_with_exit_0() {
    let dir = stream_fixtures();
    for args in PRINTING {
        let (code, stderr) = with_streams(&dir, args, closed_pipe(), None);
        assert_eq!(code, Some(0), "rhoplan {}: {stderr}", args.join(" "));
        assert!(
            !stderr.contains("panicked"),
            "rhoplan {}: {stderr}",
            args.join(" ")
        );
        assert!(
            !stderr.contains("error"),
            "rhoplan {}: {stderr}",
            args.join(" ")
        );
    }
    // The work was done all the same: the study and the pictures are complete.
    for file in [
        "p/report.md",
        "m/report.md",
        "f.png",
        "f.gif",
        "v.html",
        "plan.txt",
        "m.map",
    ] {
        assert!(dir.path(file).is_file(), "{file} missing");
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
fn render_view_and_export_say_what_they_wrote_unless_quiet() {
    let dir = stream_fixtures();
    let cases: [(&[&str], &[&str]); 5] = [
        (
            &["render", "t.json", "--out", "f.png"],
            &[
                "rhoplan render: wrote f.png (the frame of step 8 of 0–8, ",
                " px, ",
            ],
        ),
        (
            &[
                "render", "t.json", "--out", "f.gif", "--from", "2", "--fps", "5",
            ],
            &["rhoplan render: wrote f.gif (7 frames, steps 2–8 at 5 fps, "],
        ),
        (
            &["view", "t.json", "--out", "v.html"],
            &["rhoplan view: wrote v.html (the replay of 8 steps of 4 robots on 50×50, "],
        ),
        (
            &[
                "export",
                "t.json",
                "--format",
                "mapf-visualizer",
                "--out",
                "p.txt",
                "--map-out",
                "p.map",
            ],
            &[
                "rhoplan export: wrote p.txt (mapf-visualizer plan: 4 robots, steps 0–8) and \
                 p.map (its static map, 50×50)",
            ],
        ),
        (
            &[
                "export",
                "t.json",
                "--format",
                "movingai-map",
                "--step",
                "3",
                "--out",
                "s.map",
            ],
            &["rhoplan export: wrote s.map (the map at step 3, 50×50, MovingAI .map)"],
        ),
    ];
    for (args, expected) in cases {
        let out = dir.rhoplan(args).assert().code(0).get_output().clone();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert_eq!(
            stdout.lines().count(),
            1,
            "rhoplan {}: {stdout}",
            args.join(" ")
        );
        for e in expected {
            assert!(
                stdout.contains(e),
                "rhoplan {}: {e:?} not in {stdout}",
                args.join(" ")
            );
        }
        let quiet: Vec<&str> = args.iter().copied().chain(["-q"]).collect();
        dir.rhoplan(&quiet).assert().code(0).stdout("");
    }
}

#[test]
fn closed_stdout_and_stderr_keep_the_exit_code() {
    let dir = stream_fixtures();
    // Progress lines (stderr) and the summary (stdout) both go nowhere.
    let args = [
        "paper",
        "--sims",
        "1",
        "--rates",
        "0",
        "--steps",
        "5",
        "--robots",
        "4",
        "--policies",
        "none",
        "--out",
        "q",
    ];
    let (code, _) = with_streams(&dir, &args, closed_pipe(), Some(closed_pipe()));
    assert_eq!(code, Some(0));
    assert!(dir.path("q/report.md").is_file());
    // An input error keeps its exit code when its message cannot be shown.
    for args in [
        &["run", "--steps", "0"][..],
        &["run", "--bogus"],
        &["validate", "nope.json"],
    ] {
        let (code, _) = with_streams(&dir, args, closed_pipe(), Some(closed_pipe()));
        assert_eq!(code, Some(2), "rhoplan {}", args.join(" "));
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
fn a_full_stdout_is_exit_1_with_one_line() {
    let dir = stream_fixtures();
    if full_device().is_none() {
        eprintln!("skipped: no /dev/full here");
        return;
    }
    for args in PRINTING {
        let (code, stderr) = with_streams(&dir, args, full_device().expect("/dev/full"), None);
        let what = format!("rhoplan {}: {stderr}", args.join(" "));
        assert_eq!(code, Some(1), "{what}");
        assert!(!stderr.contains("panicked"), "{what}");
        let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
        assert_eq!(errors.len(), 1, "{what}");
        assert!(
            errors[0].starts_with("error: cannot write to standard output: "),
            "{what}"
        );
        assert!(errors[0].contains("No space left on device"), "{what}");
    }
    // A failed stderr keeps the exit code of the error it could not show.
    for args in [&["run", "--steps", "0"][..], &["run", "--bogus"]] {
        let (code, _) = with_streams(&dir, args, closed_pipe(), full_device());
        assert_eq!(code, Some(2), "rhoplan {}", args.join(" "));
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 11 s unoptimised")]
fn the_scale_profile_sets_its_settings_and_a_flag_overrides_it() {
    let dir = TestDir::new();
    let config_of = |args: &[&str]| {
        dir.rhoplan(
            [
                "run",
                "--robots",
                "30",
                "--steps",
                "40",
                "--metrics",
                "m.json",
            ]
            .iter()
            .chain(args),
        )
        .assert()
        .code(0);
        // The totals hold the settings the run used.
        json(&dir, "m.json")["config"].clone()
    };
    let paper = config_of(&[]);
    assert_eq!(paper["planner"], "bfs");
    assert_eq!(paper["policy"], "adaptive");
    assert!(
        paper.get("motion").is_none(),
        "hold is not written: {paper}"
    );
    let scale = config_of(&["--profile", "scale"]);
    assert_eq!(scale["planner"], "astar");
    assert_eq!(scale["policy"], "window:adaptive");
    assert_eq!(scale["replan_horizon"], 16);
    assert_eq!(scale["bounded_search"], true);
    assert_eq!(scale["motion"], "joint");
    assert_eq!(scale["index_horizon"], 32);
    let overridden = config_of(&["--profile", "scale", "--motion", "lacam"]);
    assert_eq!(overridden["planner"], "astar");
    assert_eq!(overridden["motion"], "lacam");
    dir.rhoplan([
        "run",
        "--robots",
        "30",
        "--steps",
        "40",
        "--profile",
        "scale",
    ])
    .assert()
    .code(0)
    .stdout(contains(
        "policy window:adaptive (range rule both), motion joint",
    ));
    // The trace names the layer when it is not the paper's.
    for (profile, motion) in [("scale", Some("joint")), ("paper", None)] {
        dir.rhoplan([
            "run",
            "--robots",
            "30",
            "--steps",
            "5",
            "--profile",
            profile,
            "--trace",
            "t.json",
        ])
        .assert()
        .code(0);
        assert_eq!(
            json(&dir, "t.json")["info"]["motion"].as_str(),
            motion,
            "{profile}"
        );
    }
    // The index horizon needs the bounded search and a motion layer: given where it has no
    // effect it is a warning; set by the profile and then moot, it is let be.
    dir.rhoplan(["run", "--index-horizon", "8", "--steps", "2"])
        .assert()
        .code(0)
        .stderr(contains(
            "warning: --index-horizon has no effect without the bounded search, a motion layer",
        ));
    for args in [
        &["--profile", "scale", "--motion", "hold"][..],
        &["--profile", "scale", "--index-horizon", "0"][..],
    ] {
        let config = config_of(args);
        assert_eq!(config["bounded_search"], true, "{args:?}");
    }
    dir.rhoplan(["run", "--profile", "huge"])
        .assert()
        .code(2)
        .stderr(contains("unknown profile 'huge' (expected paper or scale)"));
}

/// Under a motion layer the robots it stopped (safety waits) and the robots it moved off their
/// paths (diversions) are counted apart, in the summary, the metrics and the per-step CSV,
/// and the three agree; under `hold` there are no diversions.
#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 3 s unoptimised")]
fn run_counts_the_motion_layers_stops_and_diversions_apart() {
    let dir = TestDir::new();
    for motion in ["pibt", "hold"] {
        let out = dir
            .rhoplan([
                "run",
                "--size",
                "16x16",
                "--robots",
                "80",
                "--steps",
                "60",
                "--motion",
                motion,
                "--metrics",
                "m.json",
                "--per-step",
                "p.csv",
            ])
            .assert()
            .code(0);
        let stdout = String::from_utf8(out.get_output().stdout.clone()).unwrap();
        let m = json(&dir, "m.json")["metrics"].clone();
        let csv = std::fs::read_to_string(dir.path("p.csv")).unwrap();
        let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let sum = |name: &str| -> u64 {
            let i = col(name);
            csv.lines()
                .skip(1)
                .map(|l| l.split(',').nth(i).unwrap().parse::<u64>().unwrap())
                .sum()
        };
        let waits = m["safety_waits"].as_u64().unwrap();
        assert_eq!(sum("safety_waits"), waits, "{motion}");
        if motion == "pibt" {
            let diversions = m["diversions"].as_u64().unwrap();
            assert!(diversions > 0 && waits > 0, "a crowd both ways: {m}");
            assert_eq!(sum("diversions"), diversions);
            assert!(
                stdout.contains(&format!("safety waits {waits}, diversions {diversions} ")),
                "{stdout}"
            );
        } else {
            assert!(m.get("diversions").is_none(), "not written under hold: {m}");
            assert_eq!(sum("diversions"), 0);
            assert!(!stdout.contains("diversions"), "{stdout}");
        }
    }
}

/// `run --tasks lifelong` with a `.scen`: the summary gives the throughput and its bound, the
/// metrics and the per-step CSV count the finished tasks, the trace validates, and the first
/// task handed out is the goal of the first `.scen` row after the robots' own that is no
/// robot's target.
#[test]
fn run_lifelong_tasks_from_a_scen() {
    let dir = TestDir::new();
    let map = map_data("random-32-32-10.map");
    let scen = map_data("random-32-32-10-random-1.scen");
    dir.rhoplan([
        "run",
        "--map",
        map.to_str().unwrap(),
        "--scen",
        scen.to_str().unwrap(),
        "--robots",
        "10",
        "--change-rate",
        "0",
        "--tasks",
        "lifelong",
        "--steps",
        "200",
        "--trace",
        "t.json",
        "--metrics",
        "m.json",
        "--per-step",
        "p.csv",
    ])
    .assert()
    .code(0)
    .stdout(contains("lifelong tasks: "))
    .stdout(contains("throughput "))
    .stdout(contains("bound n / d̄ = "))
    .stdout(contains("makespan").not());
    assert_valid(&dir, "t.json");
    let m = json(&dir, "m.json");
    assert_eq!(m["config"]["tasks"], "lifelong");
    let finished = m["metrics"]["tasks_finished"].as_u64().unwrap();
    assert!(finished > 10, "{finished}");
    let throughput = m["metrics"]["throughput"].as_f64().unwrap();
    assert!((throughput - finished as f64 / 200.0).abs() < 1e-12);
    assert!(m["metrics"]["throughput_bound"].as_f64().unwrap() > throughput);
    let per_step: u64 = dir
        .read("p.csv")
        .lines()
        .skip(1)
        .map(|l| l.rsplit(',').next().unwrap().parse::<u64>().unwrap())
        .sum();
    assert_eq!(per_step, finished);
    // The goals of the file, in row order.
    let goals: Vec<[u64; 2]> = fs::read_to_string(&scen)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            [f[6].parse().unwrap(), f[7].parse().unwrap()]
        })
        .collect();
    let first = goals[10..]
        .iter()
        .find(|g| !goals[..10].contains(g))
        .unwrap();
    let t = json(&dir, "t.json");
    assert_eq!(t["info"]["tasks"], "lifelong");
    let given = t["steps"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|s| s["tasks"].as_array().cloned().unwrap_or_default())
        .next()
        .expect("a task handed out");
    assert_eq!(given["target"], serde_json::json!(first));
}

#[test]
fn unknown_tasks_are_an_input_error() {
    let dir = TestDir::new();
    dir.rhoplan(["run", "--tasks", "forever"])
        .assert()
        .code(2)
        .stderr(contains("once or lifelong"));
}

/// `--initial-plan joint` and `rehearsed` reach the run: the config records it, the metrics
/// give the joint plan's report (its cost is the run's at ω = 0) and its time, the summary
/// says what it did, and the trace passes the validator.
#[test]
fn run_with_a_joint_initial_plan_reports_it() {
    for plan in ["joint", "rehearsed"] {
        run_with_initial_plan(plan);
    }
}

fn run_with_initial_plan(plan: &str) {
    let dir = TestDir::new();
    let crowd = [
        "run",
        "--size",
        "20x20",
        "--robots",
        "40",
        "--change-rate",
        "0",
    ];
    let joint = [
        "--steps",
        "120",
        "--initial-plan",
        plan,
        "--refine-rounds",
        "50",
        "--trace",
        "t.json",
        "--metrics",
        "m.json",
    ];
    let out = dir.rhoplan(crowd.iter().chain(&joint)).assert().code(0);
    let stdout = String::from_utf8_lossy(&out.get_output().stdout).to_string();
    assert!(
        stdout.contains("joint initial plan: 40/40 robots planned together")
            && stdout.contains("after 50 refinement rounds")
            && stdout.contains("rehearsed by the online layers") == (plan == "rehearsed"),
        "{stdout}"
    );
    assert_valid(&dir, "t.json");
    let file = json(&dir, "m.json");
    assert_eq!(file["config"]["initial_plan"], plan);
    assert_eq!(
        file["metrics"]["joint_plan"].get("rehearsed").is_some(),
        plan == "rehearsed"
    );
    assert_eq!(file["config"]["refine_rounds"], 50);
    let m = &file["metrics"];
    assert_eq!(m["joint_plan"]["planned"], 40);
    assert_eq!(m["sum_of_costs"], m["joint_plan"]["final_cost"]);
    assert_eq!(m["cs"], 0);
    assert!(file["timings"]["joint_plan_seconds"].as_f64() > Some(0.0));
    // Without the flag, none of it.
    dir.rhoplan(crowd.iter().chain(&["--metrics", "n.json", "-q"]))
        .assert()
        .code(0);
    let plain = json(&dir, "n.json");
    assert!(plain["metrics"].get("joint_plan").is_none());
    assert!(plain["config"].get("initial_plan").is_none());
    assert!(plain["timings"].get("joint_plan_seconds").is_none());
}

#[test]
fn run_help_comes_in_sections_within_100_columns_and_names_every_key() {
    let dir = TestDir::new();
    let text = |flag: &str| {
        let out = dir.rhoplan(["run", flag]).assert().success();
        String::from_utf8_lossy(&out.get_output().stdout).into_owned()
    };
    let (short, long) = (text("-h"), text("--help"));
    for heading in [
        "Input:",
        "Scenario:",
        "The changing map:",
        "The paper's method:",
        "Crowds:",
        "Performance:",
        "Output:",
    ] {
        assert!(short.contains(&format!("\n{heading}\n")), "{heading} in -h");
    }
    for help in [&short, &long] {
        let widest = help.lines().map(|l| l.chars().count()).max().unwrap_or(0);
        assert!(widest <= 100, "a line of {widest} characters");
    }
    assert!(short.lines().count() * 2 < long.lines().count());
    // --map comes first, where a MovingAI user looks.
    let input = &short[short.find("Input:").unwrap()..];
    assert!(input.lines().nth(1).unwrap().contains("--map"), "{input}");
    // Every config key is a flag, or --config's long help names it as set in the file only.
    let config =
        std::fs::read_to_string(crate::common::repo_file("crates/rhoplan/src/config/mod.rs"))
            .unwrap();
    let start = config.find("pub struct Settings {").unwrap();
    let body = &config[start..start + config[start..].find("\n}\n").unwrap()];
    let keys: Vec<&str> = body
        .lines()
        .filter_map(|l| l.strip_prefix("    pub "))
        .filter_map(|l| l.split(':').next())
        .collect();
    assert!(keys.len() > 30, "{keys:?}");
    let long_flat = long.split_whitespace().collect::<Vec<_>>().join(" ");
    for key in keys {
        let flag = format!("--{}", key.replace('_', "-"));
        let named = match key {
            "width" | "height" => "--size",
            "obstacle_share" => "--obstacles",
            "resolution" => "--no-resolution",
            _ => flag.as_str(),
        };
        assert!(
            long_flat.contains(&format!("{named} ")) || long_flat.contains(key),
            "the key {key} has no flag and --help does not name it"
        );
    }
}

#[test]
fn the_avoidance_settings_of_a_rehearsal_are_not_called_moot_in_stage_1() {
    // A rehearsed first plan resolves collisions under --policy even when the run observes
    // stage 1, so the policy has an effect there: no warning.
    let dir = TestDir::new();
    let args = [
        "run",
        "--no-resolution",
        "--initial-plan",
        "rehearsed",
        "--policy",
        "fixed:1",
        "--steps",
        "3",
        "-q",
    ];
    let out = dir.rhoplan(args).assert().success();
    assert!(
        out.get_output().stderr.is_empty(),
        "{:?}",
        String::from_utf8_lossy(&out.get_output().stderr)
    );
}

#[test]
fn the_run_time_includes_the_first_plan_and_a_pipe_gets_no_progress() {
    let dir = TestDir::new();
    let out = dir
        .rhoplan([
            "run",
            "--initial-plan",
            "joint",
            "--steps",
            "5",
            "--metrics",
            "m.json",
        ])
        .assert()
        .success();
    // stderr is a pipe here: no progress bar, no line.
    assert!(out.get_output().stderr.is_empty());
    let timings = &json(&dir, "m.json")["timings"];
    let (total, joint) = (
        timings["total_seconds"].as_f64().unwrap(),
        timings["joint_plan_seconds"].as_f64().unwrap(),
    );
    assert!(
        joint > 0.0 && total >= joint,
        "total {total}, joint plan {joint}"
    );
}

#[test]
fn the_following_rule_is_a_flag_recorded_in_the_trace_and_validated() {
    let dir = TestDir::new();
    for rule in ["index_order", "never"] {
        dir.rhoplan([
            "run",
            "--robots",
            "40",
            "--steps",
            "30",
            "--change-rate",
            "0",
            "--motion",
            "lacam",
            "--following",
            rule,
            "--trace",
            "t.json",
        ])
        .assert()
        .code(0);
        let trace = json(&dir, "t.json");
        assert_eq!(trace["info"]["following"], rule);
        assert_valid(&dir, "t.json");
        // The validator checks the moves against the rule: under `never` no robot enters a
        // cell a robot stood on at the step's start.
        let steps = trace["steps"].as_array().expect("steps");
        let mut before: Vec<Value> = trace["robots"]
            .as_array()
            .expect("robots")
            .iter()
            .map(|r| r["start"].clone())
            .collect();
        for step in steps {
            let after = step["positions"].as_array().expect("positions");
            for (k, p) in after.iter().enumerate() {
                if *p == before[k] {
                    continue;
                }
                if let Some(j) = before.iter().position(|q| q == p) {
                    assert!(
                        rule == "index_order" && j < k,
                        "{rule}: robot {k} follows robot {j} at step {}",
                        step["t"]
                    );
                }
            }
            before = after.clone();
        }
    }
    // Unknown, and not honoured by the layer: refused, with the key named.
    assert_refused(
        &dir,
        &["--following", "sideways"],
        &["--following", "any, index_order or never"],
    );
    assert_refused(
        &dir,
        &["--following", "never"],
        &["following", "needs the motion layer pibt or lacam"],
    );
}

/// The count of ASCII digits `s` starts with, and the rest.
fn leading_digits(s: &str) -> (usize, &str) {
    let n = s.bytes().take_while(u8::is_ascii_digit).count();
    (n, &s[n..])
}

/// Whether `stderr` starts with `prefix`, a column number and ": not a valid trace".
fn located(stderr: &str, prefix: &str) -> bool {
    stderr.strip_prefix(prefix).is_some_and(|rest| {
        let (n, rest) = leading_digits(rest);
        n > 0 && rest.starts_with(": not a valid trace")
    })
}
