//! The bad-input catalogue of the `rhoplan` command (issue 5): config TOML, `.map` and text
//! grids, `.scen`, traces for `validate`, flags, the file system and maps too large to allocate.
//!
//! Every case of [`catalogue`] runs the built binary in a fresh folder and must end with its
//! exit code (2 for a usage or input error; 1 only where `validate` finds an invalid trace,
//! which is its verdict, not a refusal), one `error:` message on stderr holding the expected
//! substrings (the problem and, where there is one, `file:line:column`), no panic message, and
//! no file written: `run` cases are given `--trace` and `--metrics` in `out/`, and afterwards
//! the folder must hold exactly the input files and an empty `out/`. One test drives the whole
//! table and reports every failing case at once. Separate tests cover what a table row cannot:
//! well-formed but impossible scenarios (exit 0, and the metrics say who did not arrive), CRLF
//! files (accepted), and a read-only output folder (skipped with a message when run as root).

use std::fs;
use std::path::{Path, PathBuf};

use crate::common::{map_data, repo_file, TestDir};
use serde_json::Value;

/// One row of the catalogue.
struct Case {
    /// What the case is, for the failure report.
    name: &'static str,
    /// The arguments after `rhoplan`.
    args: Vec<String>,
    /// The input files to create first (path in the folder, contents).
    files: Vec<(&'static str, Vec<u8>)>,
    /// Ask for `--trace out/t.json --metrics out/m.json` (a `run` case).
    outputs: bool,
    /// The expected exit code.
    code: i32,
    /// Substrings that the stderr message must hold.
    expected: Vec<&'static str>,
}

/// A `rhoplan run ARGS` case that must be refused as an input error (exit 2), asked for outputs.
fn run(
    name: &'static str,
    args: &[&str],
    files: &[(&'static str, &[u8])],
    expected: &[&'static str],
) -> Case {
    Case {
        name,
        args: std::iter::once("run")
            .chain(args.iter().copied())
            .map(String::from)
            .collect(),
        files: files.iter().map(|(p, c)| (*p, c.to_vec())).collect(),
        outputs: true,
        code: 2,
        expected: expected.to_vec(),
    }
}

/// A `rhoplan run --config c.toml` case with `toml` as the config file.
fn config(name: &'static str, toml: &str, expected: &[&'static str]) -> Case {
    run(
        name,
        &["--config", "c.toml"],
        &[("c.toml", toml.as_bytes())],
        expected,
    )
}

/// A `rhoplan run --map FILE` case with `text` as the map file `file`.
fn map(name: &'static str, file: &'static str, text: &[u8], expected: &[&'static str]) -> Case {
    run(name, &["--map", file], &[(file, text)], expected)
}

/// A `rhoplan run --map m.map --scen s.scen --robots N` case on [`ROOM`] with `scen`.
fn scen(name: &'static str, robots: &str, scen: &str, expected: &[&'static str]) -> Case {
    run(
        name,
        &["--map", "m.map", "--scen", "s.scen", "--robots", robots],
        &[("m.map", ROOM.as_bytes()), ("s.scen", scen.as_bytes())],
        expected,
    )
}

/// A `rhoplan paper ARGS` case (a tiny study into `out/p`) that must be refused as an input
/// error (exit 2) before anything is written.
fn paper(
    name: &'static str,
    args: &[&str],
    files: &[(&'static str, &[u8])],
    expected: &[&'static str],
) -> Case {
    Case {
        name,
        args: ["paper", "--sims", "1", "--rates", "0", "--steps", "5", "-q"]
            .into_iter()
            .chain(args.iter().copied())
            .chain(["--out", "out/p"])
            .map(String::from)
            .collect(),
        files: files.iter().map(|(p, c)| (*p, c.to_vec())).collect(),
        outputs: false,
        code: 2,
        expected: expected.to_vec(),
    }
}

/// A `rhoplan validate t.json` case with `json` as the trace.
fn trace(name: &'static str, json: &str, code: i32, expected: &[&'static str]) -> Case {
    Case {
        name,
        args: vec!["validate".into(), "t.json".into()],
        files: vec![("t.json", json.as_bytes().to_vec())],
        outputs: false,
        code,
        expected: expected.to_vec(),
    }
}

/// Any other command line, asked for no outputs.
fn command(
    name: &'static str,
    args: &[&str],
    files: &[(&'static str, &[u8])],
    code: i32,
    expected: &[&'static str],
) -> Case {
    Case {
        name,
        args: args.iter().map(|a| a.to_string()).collect(),
        files: files.iter().map(|(p, c)| (*p, c.to_vec())).collect(),
        outputs: false,
        code,
        expected: expected.to_vec(),
    }
}

/// A 6×4 MovingAI map with a wall at (2, 1) and (2, 2): rows are lines 5 to 8.
const ROOM: &str = "type octile\nheight 4\nwidth 6\nmap\n......\n..@...\n..@...\n......\n";

/// The `.scen` header and one entry per `(sx, sy, gx, gy)` on `m.map` (6×4).
fn entries(list: &[(u32, u32, u32, u32)]) -> String {
    let mut text = String::from("version 1\n");
    for (sx, sy, gx, gy) in list {
        text.push_str(&format!("0\tm.map\t6\t4\t{sx}\t{sy}\t{gx}\t{gy}\t5\n"));
    }
    text
}

/// A small valid trace: two robots on a 3×1 corridor, one step, `positions` as given.
fn corridor_trace(positions: &str) -> String {
    format!(
        r#"{{"format": "rhoplan-trace", "version": 1, "width": 3, "height": 1,
  "obstacles": [],
  "robots": [{{"start": [0, 0], "target": [1, 0]}}, {{"start": [2, 0], "target": [0, 0]}}],
  "steps": [{{"t": 1, "removed": [], "added": [], "positions": {positions}}}]}}
"#
    )
}

/// Every bad input the command must refuse cleanly.
fn catalogue() -> Vec<Case> {
    let good_scen = entries(&[(0, 0, 5, 3), (1, 0, 4, 3)]);
    let random_map = map_data("random-32-32-10.map").display().to_string();
    let full = corridor_trace("[[0, 0], [2, 0]]");
    let truncated = &full[..full.find("\"robots\": [").expect("a robots field") + 11];
    vec![
        // ---- config TOML -------------------------------------------------------------------
        config(
            "config: wrong type",
            "[simulation]\nrobots = \"many\"\n",
            &[
                "c.toml:2:10: robots: invalid type",
                "expected a whole number from 0",
            ],
        ),
        config(
            "config: unknown key",
            "[simulation]\nrobots = 5\nrobts = 3\n",
            &[
                "c.toml:3:1",
                "unknown key `robts` in [simulation] (did you mean `robots`?)",
            ],
        ),
        config(
            "config: unknown table",
            "[simulaton]\nrobots = 5\n",
            &[
                "c.toml:1:2",
                "unknown table `simulaton` (did you mean `simulation`?)",
            ],
        ),
        config(
            "config: unknown key in [map]",
            "[map]\nfle = \"x.map\"\n",
            &[
                "c.toml:2:1",
                "unknown key `fle` in [map] (did you mean `file`?)",
            ],
        ),
        config(
            "config: TOML syntax error",
            "[simulation\nrobots = 3\n",
            &["c.toml:1:"],
        ),
        config(
            "config: control character",
            "[simulation]\nrobots = 3\u{0}\n",
            &["c.toml:2:"],
        ),
        config(
            "config: negative robots",
            "[simulation]\nrobots = -3\n",
            &["c.toml:2:10", "invalid value: integer `-3`"],
        ),
        config(
            "config: negative steps",
            "[simulation]\nsteps = -1\n",
            &["c.toml:2:", "-1"],
        ),
        config(
            "config: absurd steps",
            "[simulation]\nsteps = 4000000000\n",
            &[
                "invalid setting steps",
                "4000000000 is not from 1 to 1000000",
            ],
        ),
        config(
            "config: zero robots",
            "[simulation]\nrobots = 0\n",
            &["invalid setting robots", "at least one robot"],
        ),
        config(
            "config: ω above 100",
            "[simulation]\nchange_rate = 150.0\n",
            &["invalid setting change_rate", "150"],
        ),
        config(
            "config: ω not a number",
            "[simulation]\nchange_rate = nan\n",
            &["invalid setting change_rate", "NaN"],
        ),
        config(
            "config: visibility negative",
            "[simulation]\nrobots = 5\nvisibility = -2\n",
            &["c.toml:3:14", "radius '-2'", "'global'"],
        ),
        config(
            "config: visibility not a number",
            "[simulation]\nvisibility = nan\n",
            &["c.toml:2:14", "radius 'NaN'"],
        ),
        config(
            "config: communication an unknown word",
            "[simulation]\ncommunication = \"far\"\n",
            &["c.toml:2:17", "radius 'far'"],
        ),
        config(
            "config: unseen_cells unknown",
            "[simulation]\nunseen_cells = \"dark\"\n",
            &[
                "c.toml:2:16",
                "unknown variant `dark`",
                "`initial` or `free`",
            ],
        ),
        config(
            "config: visibility misspelt",
            "[simulation]\nvisibilty = 5\n",
            &[
                "c.toml:2:1",
                "unknown key `visibilty` in [simulation] (did you mean `visibility`?)",
            ],
        ),
        config(
            "config: α negative",
            "[simulation]\nobstacle_share = -5\n",
            &["invalid setting obstacle_share", "-5"],
        ),
        config(
            "config: α of 100 %",
            "[simulation]\nobstacle_share = 100\n",
            &["invalid setting obstacle_share", "100"],
        ),
        config(
            "config: dynamic share above 100",
            "[simulation]\ndynamic_share = 101\n",
            &["invalid setting dynamic_share", "101"],
        ),
        config(
            "config: robots more than free cells",
            "[simulation]\nwidth = 5\nheight = 5\nobstacle_share = 0\nrobots = 30\n",
            &[
                "c.toml:5:1: `robots` in [simulation]: 30 robots need 60 distinct free cells",
                "25",
            ],
        ),
        config(
            "config: zero width",
            "[simulation]\nwidth = 0\n",
            &["invalid setting width/height", "0×50"],
        ),
        config(
            "config: huge size",
            "[simulation]\nwidth = 100000\nheight = 100000\n",
            &["10000000000 cells", "limit is 67108864 cells (max_cells)"],
        ),
        config(
            "config: map over a lowered max_cells",
            // width × height (50 × 50 by default) do not count: the map file is read.
            &format!(
                "[simulation]\nmax_cells = 100\n[map]\nfile = \"{}\"\n",
                random_map.replace('\\', "\\\\")
            ),
            &[
                "random-32-32-10.map",
                "1024 cells",
                "limit is 100 cells",
                "max_cells",
            ],
        ),
        config(
            "config: policy that does not parse",
            "[simulation]\npolicy = \"lazy\"\n",
            &["c.toml:2:", "lazy"],
        ),
        config(
            "config: policy fixed:0",
            "[simulation]\npolicy = \"fixed:0\"\n",
            &["c.toml:2:", "fixed:0"],
        ),
        config(
            "config: range_table bounds not increasing",
            "[simulation]\nrange_table = [[1.0, 2], [0.5, 1]]\n",
            &["c.toml:2:", "row 2", "not above the previous bound"],
        ),
        config(
            "config: range_table empty",
            "[simulation]\nrange_table = []\n",
            &["c.toml:2:", "no rows"],
        ),
        config(
            "config: range_table range 0",
            "[simulation]\nrange_table = [[100.0, 0]]\n",
            &["c.toml:2:", "at least 1"],
        ),
        config(
            "config: range_table row of the wrong shape",
            "[simulation]\nrange_table = [[1.0]]\n",
            &["c.toml:2:"],
        ),
        config(
            "config: change mode that does not parse",
            "[simulation]\nchange_mode = \"jump\"\n",
            &["c.toml:2:", "jump"],
        ),
        config(
            "config: radius out of range",
            "[simulation]\nmax_area_radius = 100\n",
            &["invalid setting max_area_radius", "100"],
        ),
        config(
            "config: estimate window 0",
            "[simulation]\nestimate_window = 0\n",
            &["invalid setting estimate_window"],
        ),
        config(
            "config: call budget 0",
            "[simulation]\nmax_calls_per_robot = 0\n",
            &["invalid setting max_calls_per_robot"],
        ),
        config(
            "config: map file missing",
            "[map]\nfile = \"nope.map\"\n",
            &["c.toml:2:1: `file` in [map]: cannot read", "nope.map"],
        ),
        config(
            "config: scen without map",
            "[map]\nscen = \"s.scen\"\n",
            &[
                "c.toml:2:1: `scen` in [map]",
                "scenario file needs a map file",
            ],
        ),
        config(
            "config: a key misspelt by one letter",
            "[simulation]\nvisiblity = 5\n",
            &["c.toml:2:1: unknown key `visiblity` in [simulation] (did you mean `visibility`?)"],
        ),
        config(
            "config: a key nothing like a setting",
            "[simulation]\nxyzzy = 1\n",
            &[
                "c.toml:2:1: unknown key `xyzzy` in [simulation]",
                "the keys of [simulation]: width",
            ],
        ),
        config(
            "config: a map key under [simulation]",
            "[simulation]\nfile = \"m.map\"\n",
            &["c.toml:2:1: unknown key `file` in [simulation] (it belongs in [map])"],
        ),
        config(
            "config: a setting outside a table",
            "robots = 3\n",
            &["c.toml:1:1: key `robots` outside a table: settings go under [simulation]"],
        ),
        config(
            "config: [[simulation]], an array of tables",
            "[[simulation]]\nrobots = 3\n",
            &[
                "c.toml:1:3",
                "[[simulation]] is an array of tables",
                "write [simulation]",
            ],
        ),
        config(
            "config: simulation a value, not a table",
            "simulation = 3\n",
            &["c.toml:1:1", "`simulation` must be a table"],
        ),
        config(
            "config: [simulation] twice",
            "[simulation]\nrobots = 3\n[simulation]\nsteps = 3\n",
            &["c.toml:3:1", "duplicate key `simulation`"],
        ),
        config(
            "config: a wrong type inside range_table",
            "[simulation]\nrange_table = [[1.0, \"x\"]]\n",
            &[
                "c.toml:2:22: range_table: invalid type",
                "expected a whole number from 0 to 4294967295",
            ],
        ),
        config(
            "config: a wrong type under a dotted key",
            "simulation.robots = \"x\"\n",
            &["c.toml:1:21: robots: invalid type"],
        ),
        config(
            "config: [map] file empty",
            "[map]\nfile = \"\"\n",
            &["c.toml:2:1: `file` in [map] is empty"],
        ),
        config(
            "config: [map] scen empty",
            "[map]\nfile = \"m.map\"\nscen = \"\"\n",
            &["c.toml:3:1: `scen` in [map] is empty"],
        ),
        run(
            "config: [map] file that is not a map",
            &["--config", "c.toml"],
            &[
                ("c.toml", b"[map]\nfile = \"m.map\"\n"),
                ("m.map", b"type octile\nheight x\n"),
            ],
            &[
                "c.toml:2:1: `file` in [map]: m.map:2:8",
                "`height` must be a positive integer",
            ],
        ),
        config(
            "config: steps 0, its key and place",
            "[simulation]\nrobots = 3\nsteps = 0\n",
            &["c.toml:3:1: invalid setting steps"],
        ),
        run(
            "config: file not UTF-8",
            &["--config", "c.toml"],
            &[("c.toml", b"robots = 3\n\xff\xfe\n")],
            &["c.toml", "not UTF-8", "offset 11"],
        ),
        // ---- .map and text grids -----------------------------------------------------------
        map("map: empty file", "m.map", b"", &["m.map: empty file"]),
        map(
            "map: blank file",
            "m.map",
            b"\n  \n\n",
            &["m.map: empty file"],
        ),
        map(
            "map: missing header",
            "m.map",
            b"......\n..@...\n",
            &["m.map:1:1", "expected `type <name>`"],
        ),
        map(
            "map: misspelled height",
            "m.map",
            b"type octile\nheigth 4\nwidth 6\nmap\n......\n",
            &[
                "m.map:2:1",
                "expected `height <H>` or `width <W>`",
                "heigth",
            ],
        ),
        map(
            "map: size not a number",
            "m.map",
            b"type octile\nheight four\nwidth 6\nmap\n......\n",
            &["m.map:2:8", "`height` must be a positive integer", "four"],
        ),
        map(
            "map: negative size",
            "m.map",
            b"type octile\nheight 4\nwidth -6\nmap\n......\n",
            &["m.map:3:7", "`width` must be a positive integer", "-6"],
        ),
        map(
            "map: zero height",
            "m.map",
            b"type octile\nheight 0\nwidth 6\nmap\n",
            &["m.map:2:8", "`height` is 0"],
        ),
        map(
            "map: duplicate width",
            "m.map",
            b"type octile\nwidth 4\nwidth 6\nmap\n",
            &["m.map:3:1", "duplicate `width`"],
        ),
        map(
            "map: missing `map` line",
            "m.map",
            b"type octile\nheight 1\nwidth 6\n......\n",
            &["m.map:4:1", "expected `map`"],
        ),
        map(
            "map: header only",
            "m.map",
            b"type octile\nheight 4\n",
            &["m.map:3", "unexpected end of file"],
        ),
        map(
            "map: short row",
            "m.map",
            ROOM.replace("..@...\n..@", "..@...\n..").as_bytes(),
            &["m.map:7:6", "row has 5 cells, expected 6"],
        ),
        map(
            "map: long row",
            "m.map",
            ROOM.replace("..@...\n..@", "..@....\n..@").as_bytes(),
            &["m.map:6:7", "row has 7 cells, expected 6"],
        ),
        map(
            "map: unknown cell",
            "m.map",
            ROOM.replace("..@...\n..@", "..@x..\n..@").as_bytes(),
            &["m.map:6:4", "unknown cell 'x'"],
        ),
        map(
            "map: too few rows",
            "m.map",
            b"type octile\nheight 4\nwidth 6\nmap\n......\n......\n",
            &["m.map:7", "too few rows: expected 4, found 2"],
        ),
        map(
            "map: trailing garbage",
            "m.map",
            format!("{ROOM}\nsome notes\n").as_bytes(),
            &["m.map:10:1", "trailing garbage after the 4 rows"],
        ),
        map(
            "map: binary noise",
            "m.map",
            b"\x7fELF\x02\x01\x01\x00\x00\x00\xff\xfe",
            &["m.map", "not UTF-8", "offset 10"],
        ),
        map(
            "map: header of 100000×100000 refused before allocation",
            "m.map",
            b"type octile\nheight 100000\nwidth 100000\nmap\n",
            &[
                "m.map: the map is too large",
                "100000×100000 = 10000000000 cells",
                "limit is 67108864 cells",
                "max_cells",
            ],
        ),
        map(
            "map: no free cell for the robots",
            "m.map",
            b"type octile\nheight 2\nwidth 2\nmap\n@@\n@@\n",
            &[
                "m.map",
                "20 robots need 40 distinct free cells",
                "which has 0",
            ],
        ),
        map(
            "text grid: rows of different lengths",
            "g.txt",
            b"......\n....\n",
            &["g.txt:2:5", "row has 4 cells, expected 6"],
        ),
        map(
            "text grid: unknown cell",
            "g.txt",
            b"; a comment\n......\n..?...\n",
            &["g.txt:3:3", "unknown cell '?'"],
        ),
        map(
            "text grid: only comments",
            "g.txt",
            b"; nothing here\n\n; at all\n",
            &["g.txt: no grid rows"],
        ),
        // ---- .scen --------------------------------------------------------------------------
        scen(
            "scen: wrong version",
            "1",
            "version 2\n0\tm.map\t6\t4\t0\t0\t5\t3\t5\n",
            &["s.scen:1:1", "expected `version 1`", "version 2"],
        ),
        scen("scen: empty file", "1", "", &["s.scen: empty file"]),
        scen(
            "scen: no entries",
            "1",
            "version 1\n\n",
            &["s.scen: the scenario has no entries"],
        ),
        scen(
            "scen: missing columns",
            "1",
            "version 1\n0\tm.map\t6\t4\t0\t0\n",
            &["s.scen:2:", "expected 9 fields, found 6"],
        ),
        scen(
            "scen: a field that is not a number",
            "1",
            "version 1\n0\tm.map\t6\t4\t0\ttwo\t5\t3\t5\n",
            &["s.scen:2:15", "field `start y`", "two"],
        ),
        scen(
            "scen: start out of bounds",
            "2",
            &entries(&[(0, 0, 5, 3), (9, 1, 4, 3)]),
            &["s.scen:3", "start (9, 1) lies outside the 6×4 map"],
        ),
        scen(
            "scen: goal out of bounds",
            "1",
            &entries(&[(0, 0, 5, 4)]),
            &["s.scen:2", "goal (5, 4) lies outside"],
        ),
        scen(
            "scen: start on a wall",
            "1",
            &entries(&[(2, 1, 5, 3)]),
            &["s.scen:2", "start (2, 1) is an obstacle"],
        ),
        scen(
            "scen: goal on a wall",
            "1",
            &entries(&[(0, 0, 2, 2)]),
            &["s.scen:2", "goal (2, 2) is an obstacle"],
        ),
        scen(
            "scen: duplicate starts",
            "2",
            &entries(&[(0, 0, 5, 3), (0, 0, 4, 3)]),
            &[
                "s.scen:3",
                "start (0, 0) is already used by the entry on line 2",
            ],
        ),
        scen(
            "scen: duplicate goals",
            "2",
            &entries(&[(0, 0, 5, 3), (1, 0, 5, 3)]),
            &[
                "s.scen:3",
                "goal (5, 3) is already used by the entry on line 2",
            ],
        ),
        scen(
            "scen: map size does not match",
            "1",
            "version 1\n0\tm.map\t32\t32\t0\t0\t5\t3\t5\n",
            &["s.scen:2", "entry gives a 32×32 map, the map is 6×4"],
        ),
        scen(
            "scen: fewer entries than robots",
            "5",
            &good_scen,
            &["m.map", "5 robots but only 2 start/target pairs"],
        ),
        run(
            "scen: file missing",
            &["--map", "m.map", "--scen", "nope.scen"],
            &[("m.map", ROOM.as_bytes())],
            &["cannot read nope.scen"],
        ),
        // ---- traces for validate -------------------------------------------------------------
        trace(
            "trace: truncated JSON",
            truncated,
            2,
            &["t.json:3:", "not a valid trace", "EOF while parsing"],
        ),
        trace(
            "trace: empty file",
            "",
            2,
            &["t.json:1:", "not a valid trace"],
        ),
        trace(
            "trace: not JSON",
            "rhoplan-trace v1\n",
            2,
            &["t.json:1:1", "not a valid trace"],
        ),
        trace(
            "trace: wrong version",
            &corridor_trace("[[0, 0], [2, 0]]").replace("\"version\": 1", "\"version\": 2"),
            2,
            &["t.json", "version 2", "version 1"],
        ),
        trace(
            "trace: wrong format",
            &corridor_trace("[[0, 0], [2, 0]]").replace("rhoplan-trace", "other-trace"),
            2,
            &["t.json", "\"other-trace\"", "rhoplan-trace"],
        ),
        trace(
            "trace: unknown field",
            &corridor_trace("[[0, 0], [2, 0]]").replace("\"obstacles\"", "\"obstacle\""),
            2,
            &["t.json:2:", "unknown field `obstacle`"],
        ),
        trace(
            "trace: a field of the wrong type",
            &corridor_trace("[[0, 0], [2, 0]]").replace("\"width\": 3", "\"width\": -3"),
            2,
            &["t.json:1:", "not a valid trace", "-3"],
        ),
        trace(
            "trace: fewer positions than robots (invalid: exit 1)",
            &corridor_trace("[[0, 0]]"),
            1,
            &[
                "t.json: invalid trace",
                "step 1",
                "1 positions for 2 robots",
            ],
        ),
        trace(
            "trace: a claimed size past the validator's limit (invalid: exit 1)",
            &corridor_trace("[[0, 0], [2, 0]]").replace(
                "\"width\": 3, \"height\": 1",
                "\"width\": 100000, \"height\": 100000",
            ),
            1,
            &["t.json: invalid trace", "exceeds the validator's limit"],
        ),
        command(
            "trace: file missing",
            &["validate", "missing.json"],
            &[],
            2,
            &["cannot read missing.json"],
        ),
        command(
            "trace: a folder",
            &["validate", "out"],
            &[],
            2,
            &["cannot read out"],
        ),
        // ---- paper on a given map (--map, --scen, --scen-rows, --dynamic-share) --------------
        paper(
            "paper: --map missing",
            &["--map", "nowhere.map"],
            &[],
            &["cannot read nowhere.map"],
        ),
        paper(
            "paper: --map with a bad cell",
            &["--map", "m.map"],
            &[(
                "m.map",
                ROOM.replace("..@...\n..@", "..@...\n..x").as_bytes(),
            )],
            &["m.map:7:3", "unknown cell"],
        ),
        paper(
            "paper: --scen of another map size",
            &["--map", "m.map", "--scen", "s.scen", "--robots", "1"],
            &[
                ("m.map", ROOM.as_bytes()),
                ("s.scen", b"version 1\n0\tm.map\t8\t8\t0\t0\t5\t3\t5\n"),
            ],
            &["s.scen:2", "8×8 map, the map is 6×4"],
        ),
        paper(
            "paper: more robots than --scen rows",
            &["--map", "m.map", "--scen", "s.scen", "--robots", "3"],
            &[("m.map", ROOM.as_bytes()), ("s.scen", good_scen.as_bytes())],
            &["s.scen: 2 rows, fewer than the 3 robots of --robots"],
        ),
        paper(
            "paper: --scen with a start on a wall",
            &["--map", "m.map", "--scen", "s.scen", "--robots", "1"],
            &[
                ("m.map", ROOM.as_bytes()),
                ("s.scen", entries(&[(2, 1, 0, 0)]).as_bytes()),
            ],
            &["s.scen:2", "start (2, 1) is an obstacle"],
        ),
        paper(
            "paper: more robots than the map's free area",
            &["--map", "m.map", "--robots", "12"],
            &[("m.map", ROOM.as_bytes())],
            &["impossible setting: m.map", "12 robots need 24"],
        ),
        paper(
            "paper: --dynamic-share above 100",
            &["--map", "m.map", "--dynamic-share", "150"],
            &[("m.map", ROOM.as_bytes())],
            &["--dynamic-share", "'150' is not a share"],
        ),
        paper(
            "paper: --dynamic-share without --map",
            &["--dynamic-share", "10"],
            &[],
            &["--map"],
        ),
        paper(
            "paper: --scen without --map",
            &["--scen", "s.scen"],
            &[("s.scen", good_scen.as_bytes())],
            &["--map"],
        ),
        paper(
            "paper: --scen-rows without --scen",
            &["--map", "m.map", "--scen-rows", "first"],
            &[("m.map", ROOM.as_bytes())],
            &["--scen"],
        ),
        paper(
            "paper: --scen-rows unknown",
            &["--map", "m.map", "--scen", "s.scen", "--scen-rows", "last"],
            &[("m.map", ROOM.as_bytes()), ("s.scen", good_scen.as_bytes())],
            &["unknown rows 'last'", "blocks or first"],
        ),
        paper(
            "paper: --map with --size",
            &["--map", "m.map", "--size", "10x10"],
            &[("m.map", ROOM.as_bytes())],
            &["--size", "cannot be used with"],
        ),
        // ---- flags ---------------------------------------------------------------------------
        run(
            "flags: unknown flag",
            &["--bogus"],
            &[],
            &["unexpected argument '--bogus'"],
        ),
        command(
            "flags: unknown command",
            &["walk"],
            &[],
            2,
            &["unrecognized subcommand 'walk'"],
        ),
        command(
            "flags: validate without a file",
            &["validate"],
            &[],
            2,
            &["required", "<TRACE|PLAN>"],
        ),
        run(
            "flags: --scen without --map",
            &["--scen", "s.scen"],
            &[("s.scen", good_scen.as_bytes())],
            &["--map"],
        ),
        run(
            "flags: --size 0x0",
            &["--size", "0x0"],
            &[],
            &["--size", "'0x0'", "≥ 1"],
        ),
        run(
            "flags: --size without x",
            &["--size", "50"],
            &[],
            &["'50' is not a size"],
        ),
        run(
            "flags: --size 100000x100000 refused before allocation",
            &["--size", "100000x100000"],
            &[],
            &[
                "100000×100000 = 10000000000 cells",
                "limit is 67108864 cells (max_cells)",
            ],
        ),
        run(
            "flags: --steps 0",
            &["--steps", "0"],
            &[],
            &["invalid setting steps", "0"],
        ),
        run(
            "flags: --steps too many",
            &["--steps", "99999999"],
            &[],
            &["invalid setting steps", "1000000"],
        ),
        run(
            "flags: --steps negative",
            &["--steps", "-5"],
            &[],
            &["invalid value '-5' for '--steps <N>'"],
        ),
        run(
            "flags: --robots not a number",
            &["--robots", "abc"],
            &[],
            &["invalid value 'abc'", "--robots"],
        ),
        run(
            "flags: --change-rate above 100",
            &["--change-rate", "101"],
            &[],
            &["invalid setting change_rate", "101"],
        ),
        run(
            "flags: --obstacles of 100",
            &["--obstacles", "100"],
            &[],
            &["invalid setting obstacle_share"],
        ),
        run(
            "flags: --dynamic-share negative",
            &["--dynamic-share=-1"],
            &[],
            &["invalid setting dynamic_share", "-1"],
        ),
        run(
            "flags: --change-mode unknown",
            &["--change-mode", "jump"],
            &[],
            &["unknown change mode 'jump'", "move, teleport or mixed"],
        ),
        run(
            "flags: --planner unknown",
            &["--planner", "dijkstra"],
            &[],
            &["unknown planner 'dijkstra'"],
        ),
        run(
            "flags: --replanning unknown",
            &["--replanning", "local"],
            &[],
            &["unknown replanning 'local'", "full or repair"],
        ),
        run(
            "flags: --assignment unknown",
            &["--assignment", "best"],
            &[],
            &["unknown assignment 'best'"],
        ),
        run(
            "flags: --policy window:0",
            &["--policy", "window:0"],
            &[],
            &["--policy", "window:0"],
        ),
        run(
            "flags: --visibility negative",
            &["--visibility", "-1"],
            &[],
            &["invalid value '-1' for '--visibility <R>'", "cells ≥ 0"],
        ),
        run(
            "flags: --visibility NaN",
            &["--visibility", "NaN"],
            &[],
            &["invalid value 'NaN' for '--visibility <R>'"],
        ),
        run(
            "flags: --communication an unknown word",
            &["--visibility", "3", "--communication", "far"],
            &[],
            &["invalid value 'far' for '--communication <R>'"],
        ),
        run(
            "flags: --unseen-cells unknown",
            &["--visibility", "3", "--unseen-cells", "dark"],
            &[],
            &["unknown unseen-cells rule 'dark'", "initial or free"],
        ),
        paper(
            "paper: --radius-sweep with --visibility global",
            &["--radius-sweep", "1,2", "--visibility", "global"],
            &[],
            &["--radius-sweep with --visibility global", "no effect"],
        ),
        command(
            "flags: paper --radius-sweep with both radii fixed",
            &[
                "paper",
                "--radius-sweep",
                "1,2",
                "--visibility",
                "3",
                "--communication",
                "3",
                "--out",
                "out/study",
            ],
            &[],
            2,
            &["--radius-sweep has nothing to sweep"],
        ),
        command(
            "flags: paper --radius-sweep with a radius twice",
            &["paper", "--radius-sweep", "1,5,1", "--out", "out/study"],
            &[],
            2,
            &["radius 1 is given twice"],
        ),
        command(
            "flags: paper --visibility negative",
            &["paper", "--visibility=-3", "--out", "out/study"],
            &[],
            2,
            &["invalid value '-3' for '--visibility <R>'"],
        ),
        command(
            "flags: paper --radius-sweep with --shard",
            &[
                "paper",
                "--radius-sweep",
                "1,5",
                "--shard",
                "1/2",
                "--out",
                "out/study",
            ],
            &[],
            2,
            &["--radius-sweep", "--shard"],
        ),
        run(
            "flags: --seed negative",
            &["--seed=-1"],
            &[],
            &["invalid value '-1'", "--seed"],
        ),
        run(
            "flags: too many robots for the generated map",
            &["--size", "4x4", "--obstacles", "0", "--robots", "9"],
            &[],
            &["9 robots need 18 distinct free cells", "16"],
        ),
        // ---- file system -----------------------------------------------------------------------
        run(
            "fs: map missing",
            &["--map", "nope.map"],
            &[],
            &["cannot read nope.map"],
        ),
        run(
            "fs: config missing",
            &["--config", "nope.toml"],
            &[],
            &["cannot read nope.toml"],
        ),
        run(
            "fs: map is a folder",
            &["--map", "out"],
            &[],
            &["cannot read out"],
        ),
        // ---- not a trace: the kind of file named (issue 13) --------------------------------
        trace(
            "not a trace: a metrics file",
            "{\n  \"format\": \"rhoplan-metrics\",\n  \"version\": 1,\n  \"config\": {}\n}\n",
            2,
            &["t.json: this is a metrics file (rhoplan run --metrics), not a trace"],
        ),
        trace(
            "not a trace: a per-step CSV",
            "t,changed_obstacles,omega_hat,cs\n1,3,4.5,0\n",
            2,
            &["t.json: this is a per-step CSV (rhoplan run --per-step), not a trace"],
        ),
        trace(
            "not a trace: a config file",
            "[simulation]\nrobots = 3\n",
            2,
            &["this is a config file (rhoplan run --config), not a trace"],
        ),
        trace(
            "not a trace: a map",
            ROOM,
            2,
            &["this is a MovingAI map (.map), not a trace"],
        ),
        trace(
            "not a trace: a study's settings",
            "{\"format\": \"rhoplan-paper-study\", \"version\": 1}",
            2,
            &["this is a study's settings (study.json of rhoplan paper), not a trace"],
        ),
        command(
            "not a trace: render a metrics file",
            &["render", "m.json", "--out", "out/f.png"],
            &[(
                "m.json",
                b"{\"format\": \"rhoplan-metrics\", \"config\": {}}",
            )],
            2,
            &["m.json: this is a metrics file (rhoplan run --metrics), not a trace"],
        ),
        command(
            "not a trace: view a PNG picture",
            &["view", "f.png", "--out", "out/v.html"],
            &[("f.png", b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR")],
            2,
            &["f.png: this is a PNG picture (rhoplan render), not a trace"],
        ),
        // ---- settings without effect: warnings, in `moot_catalogue` -------------------------
        run(
            "a plan window that is not one",
            &["--motion", "joint", "--plan-window", "soon"],
            &[],
            &[
                "'soon' is not a plan window",
                "adaptive, adaptive:oracle, whole",
            ],
        ),
        run(
            "a plan window of no step",
            &["--motion", "joint", "--plan-window", "0"],
            &[],
            &["'0' is not a plan window"],
        ),
        run(
            "a refinement time that is not one",
            &["--motion", "joint", "--refine-ms", "-3"],
            &[],
            &["refine_ms: -3 is not a number of milliseconds from 0 to 60000"],
        ),
        run(
            "refinement work past the bound",
            &["--motion", "joint", "--refine-work", "5000000000"],
            &[],
            &["refine_work: 5000000000 is not from 0 to 1000000000"],
        ),
        run(
            "a joint initial plan with the joint layer",
            &["--motion", "joint", "--initial-plan", "joint"],
            &[],
            &["initial_plan: joint does not go with motion = joint"],
        ),
        run(
            "the joint layer with a limited visibility",
            &["--motion", "joint", "--visibility", "4"],
            &[],
            &["motion: joint needs a global visibility"],
        ),
        run(
            "a joint initial plan with a limited visibility",
            &["--initial-plan", "joint", "--visibility", "5"],
            &[],
            &["initial_plan: joint needs a global visibility"],
        ),
        run(
            "a rehearsed initial plan with a limited visibility",
            &["--initial-plan", "rehearsed", "--visibility", "5"],
            &[],
            &["initial_plan: rehearsed needs a global visibility"],
        ),
        run(
            "refinement rounds past the bound",
            &["--initial-plan", "joint", "--refine-rounds", "4000000000"],
            &[],
            &["refine_rounds: 4000000000 is not from 0 to 1000000"],
        ),
        run(
            "an initial plan that does not exist",
            &["--initial-plan", "together"],
            &[],
            &["together", "independent, joint or rehearsed"],
        ),
        command(
            "fs: paper --out under a regular file",
            &[
                "paper",
                "--sims",
                "1",
                "--rates",
                "0",
                "--steps",
                "5",
                "-q",
                "--out",
                "notes.txt/p",
            ],
            &[("notes.txt", b"a file, not a folder")],
            2,
            &["--out notes.txt/p: cannot create the folder"],
        ),
        // ---- one command's files name the same file (issue 13) -----------------------------
        command(
            "same file: --trace and --metrics",
            &["run", "--trace", "s.json", "--metrics", "s.json"],
            &[],
            2,
            &[
                "--trace s.json and --metrics s.json name the same file",
                "overwrite",
            ],
        ),
        command(
            "same file: --per-step and --view, two spellings",
            &[
                "run",
                "--per-step",
                "out/p.csv",
                "--view",
                "./out/../out/p.csv",
            ],
            &[],
            2,
            &["--per-step out/p.csv and --view ./out/../out/p.csv name the same file"],
        ),
        command(
            "same file: --trace over the --map file",
            &["run", "--map", "m.map", "--trace", "m.map"],
            &[("m.map", ROOM.as_bytes())],
            2,
            &[
                "--trace m.map is the input --map m.map",
                "destroy the input",
            ],
        ),
        command(
            "same file: --metrics over the --scen file",
            &[
                "run",
                "--map",
                "m.map",
                "--scen",
                "s.scen",
                "--robots",
                "2",
                "--metrics",
                "s.scen",
            ],
            &[("m.map", ROOM.as_bytes()), ("s.scen", good_scen.as_bytes())],
            2,
            &["--metrics s.scen is the input --scen s.scen"],
        ),
        command(
            "same file: --metrics over the config file",
            &["run", "--config", "c.toml", "--metrics", "c.toml"],
            &[("c.toml", b"[simulation]\nsteps = 3\n")],
            2,
            &["--metrics c.toml is the input --config c.toml"],
        ),
        command(
            "same file: --trace over the config's [map] file",
            &["run", "--config", "c.toml", "--trace", "m.map"],
            &[
                ("c.toml", b"[map]\nfile = \"m.map\"\n"),
                ("m.map", ROOM.as_bytes()),
            ],
            2,
            &["--trace m.map is the input [map] file of c.toml"],
        ),
        command(
            "same file: view --out is its trace",
            &["view", "t.json", "--out", "t.json"],
            &[("t.json", full.as_bytes())],
            2,
            &["--out t.json is the input trace t.json"],
        ),
        command(
            "same file: render --out is its trace",
            &["render", "t.svg", "--out", "./t.svg"],
            &[("t.svg", full.as_bytes())],
            2,
            &["--out ./t.svg is the input trace t.svg"],
        ),
        command(
            "same file: export --out is its trace",
            &[
                "export",
                "t.json",
                "--format",
                "movingai-map",
                "--out",
                "t.json",
            ],
            &[("t.json", full.as_bytes())],
            2,
            &["--out t.json is the input trace t.json"],
        ),
        command(
            "same file: export --out and --map-out",
            &[
                "export",
                "t.json",
                "--format",
                "mapf-visualizer",
                "--out",
                "out/x",
                "--map-out",
                "out/x",
            ],
            &[("t.json", full.as_bytes())],
            2,
            &["--out out/x and --map-out out/x name the same file"],
        ),
        command(
            "same file: paper --map is a file the study writes",
            &[
                "paper",
                "--sims",
                "1",
                "--rates",
                "0",
                "--steps",
                "5",
                "--map",
                "report.md",
                "--out",
                ".",
            ],
            &[("report.md", b"......\n......\n......\n")],
            2,
            &[
                "--out .:",
                "is the input --map report.md",
                "destroy the input",
            ],
        ),
        command(
            "same file: merge --out is a shard folder",
            &["merge", "out", "--out", "./out"],
            &[],
            2,
            &["--out ./out is the input shard folder out"],
        ),
        command(
            "fs: output in a missing folder",
            &[
                "run",
                "--trace",
                "nowhere/t.json",
                "--metrics",
                "out/m.json",
            ],
            &[],
            2,
            &[
                "cannot write nowhere/t.json",
                "folder nowhere does not exist",
            ],
        ),
        command(
            "fs: output whose folder is a regular file",
            &[
                "run",
                "--metrics",
                "out/m.json",
                "--trace",
                "notes.txt/t.json",
            ],
            &[("notes.txt", b"a file, not a folder")],
            2,
            &["cannot write notes.txt/t.json", "notes.txt is not a folder"],
        ),
        command(
            "fs: output is a folder",
            &["run", "--trace", "out/t.json", "--metrics", "out"],
            &[],
            2,
            &["cannot write out", "it is a folder"],
        ),
    ]
}

/// Every file and folder under `root`, relative to it, sorted.
fn listing(root: &Path) -> Vec<PathBuf> {
    let mut all = Vec::new();
    let mut todo = vec![root.to_path_buf()];
    while let Some(dir) = todo.pop() {
        for entry in fs::read_dir(&dir).expect("a readable folder") {
            let path = entry.expect("a folder entry").path();
            if path.is_dir() {
                todo.push(path.clone());
            }
            all.push(path.strip_prefix(root).expect("under root").to_path_buf());
        }
    }
    all.sort();
    all
}

/// Run `case` in a fresh folder with its files and an empty `out/`.
fn run_case(case: &Case) -> (TestDir, std::process::Output) {
    let dir = TestDir::new();
    fs::create_dir(dir.path("out")).expect("the output folder");
    for (name, contents) in &case.files {
        dir.write(name, contents);
    }
    let mut args = case.args.clone();
    if case.outputs {
        args.extend(["--trace", "out/t.json", "--metrics", "out/m.json"].map(String::from));
    }
    let output = dir.rhoplan(&args).output().expect("rhoplan runs");
    (dir, output)
}

/// Run one case; the list of what went wrong (empty when it passed).
fn check(case: &Case) -> Vec<String> {
    let (dir, output) = run_case(case);
    let stderr = String::from_utf8_lossy(&output.stderr);
    let mut problems = Vec::new();
    if output.status.code() != Some(case.code) {
        problems.push(format!(
            "exit code {:?}, expected {}",
            output.status.code(),
            case.code
        ));
    }
    if !stderr.starts_with("error: ") {
        problems.push("stderr does not start with `error: `".into());
    }
    if stderr.matches("error:").count() != 1 {
        problems.push("stderr does not hold exactly one `error:`".into());
    }
    if stderr.contains("panicked") {
        problems.push("a panic".into());
    }
    for e in &case.expected {
        if !stderr.contains(e) {
            problems.push(format!("{e:?} not in stderr"));
        }
    }
    // Inputs are never written over.
    for (name, contents) in &case.files {
        if fs::read(dir.path(name)).ok().as_ref() != Some(contents) {
            problems.push(format!("the input {name} changed"));
        }
    }
    let mut expected: Vec<PathBuf> = case.files.iter().map(|f| PathBuf::from(f.0)).collect();
    expected.push(PathBuf::from("out"));
    expected.sort();
    let left = listing(&dir.path(""));
    if left != expected {
        problems.push(format!("files afterwards {left:?}, expected {expected:?}"));
    }
    if !problems.is_empty() {
        problems.push(format!("stderr was: {stderr}"));
    }
    problems
}

/// Settings without effect given the others: each a one-line warning, and the command goes
/// on (exit 0, its outputs written).
fn moot_catalogue() -> Vec<Case> {
    let cases = vec![
        run(
            "no effect: --size with --map",
            &["--map", "m.map", "--size", "64x64", "--robots", "2"],
            &[("m.map", ROOM.as_bytes())],
            &["--size has no effect with --map (the map file gives the map)"],
        ),
        run(
            "no effect: --obstacles with --map",
            &["--map", "m.map", "--obstacles", "40", "--robots", "2"],
            &[("m.map", ROOM.as_bytes())],
            &["--obstacles has no effect with --map"],
        ),
        run(
            "no effect: --size with the config's [map] file",
            &["--config", "c.toml", "--size", "64x64", "--robots", "2"],
            &[("c.toml", b"[map]\nfile = \"m.map\"\n"), ("m.map", ROOM.as_bytes())],
            &["--size has no effect with a map file (`file` in [map]"],
        ),
        run(
            "no effect: width and a [map] file in one config",
            &["--config", "c.toml", "--robots", "2"],
            &[
                ("c.toml", b"[simulation]\nwidth = 64\n[map]\nfile = \"m.map\"\n"),
                ("m.map", ROOM.as_bytes()),
            ],
            &[
                "c.toml:2:1: `width`/`height` in [simulation] has no effect with a map file",
                "(c.toml:4:1)",
            ],
        ),
        run(
            "no effect: --policy with --no-resolution",
            &["--no-resolution", "--policy", "fixed:1"],
            &[],
            &["--policy has no effect with collision resolution off (no collision is avoided) (--no-resolution)"],
        ),
        run(
            "no effect: --range-rule with --no-resolution",
            &["--no-resolution", "--range-rule", "either"],
            &[],
            &["--range-rule has no effect with collision resolution off"],
        ),
        config(
            "no effect: a range_table with resolution off",
            "[simulation]\nresolution = false\nrange_table = [[100.0, 2]]\n",
            &["c.toml:3:1: `range_table` in [simulation] has no effect with collision resolution off"],
        ),
        run(
            "no effect: --communication with the default visibility",
            &["--communication", "5"],
            &[],
            &["--communication has no effect with a global visibility (every robot knows the whole map)"],
        ),
        run(
            "no effect: --unseen-cells with --visibility global",
            &["--visibility", "global", "--unseen-cells", "free"],
            &[],
            &["--unseen-cells has no effect with a global visibility"],
        ),
        config(
            "no effect: communication in a config without visibility",
            "[simulation]\ncommunication = 3\n",
            &["c.toml:2:1: `communication` in [simulation] has no effect with a global visibility"],
        ),
        run(
            "no effect: --change-mode with --change-rate 0",
            &["--change-rate", "0", "--change-mode", "teleport"],
            &[],
            &["--change-mode has no effect with a change rate of 0"],
        ),
        run(
            "no effect: --change-mode with --dynamic-share 0",
            &["--dynamic-share", "0", "--change-mode", "mixed"],
            &[],
            &["--change-mode has no effect with a dynamic share of 0"],
        ),
        run(
            "no effect: --keep-connected with --change-rate 0",
            &["--change-rate", "0", "--keep-connected"],
            &[],
            &["--keep-connected has no effect with a change rate of 0"],
        ),
        config(
            "no effect: keep_connected in a config with change_rate 0",
            "[simulation]\nchange_rate = 0\nkeep_connected = true\n",
            &["c.toml:3:1: `keep_connected` in [simulation] has no effect with a change rate of 0", "(c.toml:2:1)"],
        ),
        run(
            "no effect: --refine-rounds without a joint initial plan",
            &["--refine-rounds", "50"],
            &[],
            &["--refine-rounds has no effect without a joint first plan (initial_plan joint or rehearsed, or motion joint)"],
        ),
        run(
            "no effect: --refine-work without the joint layer",
            &["--refine-work", "500"],
            &[],
            &["--refine-work has no effect without the motion layer joint"],
        ),
        run(
            "no effect: --refine-work beside --refine-ms",
            &["--motion", "joint", "--refine-work", "500", "--refine-ms", "5"],
            &[],
            &["--refine-work has no effect with refine_ms (a time budget instead of the work budget) (--refine-ms)"],
        ),
        run(
            "no effect: --replan-horizon with the joint layer",
            &["--motion", "joint", "--replan-horizon", "8"],
            &[],
            &["--replan-horizon has no effect with the motion layer joint (it plans and repairs the paths itself) (--motion)"],
        ),
        config(
            "no effect: plan_window_table with a fixed plan window",
            "[simulation]\nmotion = \"joint\"\nplan_window = 12\nplan_window_table = [[1, 4], [100, 2]]\n",
            &["c.toml:4:1: `plan_window_table` in [simulation] has no effect with the plan window 12"],
        ),
        config(
            "no effect: refine_rounds in a config with an independent initial plan",
            "[simulation]\ninitial_plan = \"independent\"\nrefine_rounds = 5\n",
            &["c.toml:3:1: `refine_rounds` in [simulation] has no effect without a joint first plan", "(c.toml:2:1)"],
        ),
        config(
            "no effect: repair_slack without repair",
            "[simulation]\nrepair_slack = 4\n",
            &["c.toml:2:1: `repair_slack` in [simulation] has no effect without replanning by local repair"],
        ),
        config(
            "no effect: a range_table with a fixed range",
            "[simulation]\npolicy = \"fixed:2\"\nrange_table = [[100.0, 2]]\n",
            &["c.toml:3:1: `range_table` in [simulation] has no effect with the policy fixed:2", "(c.toml:2:1)"],
        ),
        config(
            "no effect: a window_table with the adaptive range",
            "[simulation]\nwindow_table = [[100.0, 2]]\n",
            &["c.toml:2:1: `window_table` in [simulation] has no effect with the policy adaptive"],
        ),
        command(
            "no effect: record_plans in a config without a trace",
            &["run", "--config", "c.toml"],
            &[("c.toml", b"[simulation]\nrecord_plans = true\n")],
            2,
            &["`record_plans = true` in the config file has no effect without --trace or --view"],
        ),
        paper(
            "no effect: paper --communication with a global visibility",
            &["--communication", "3"],
            &[],
            &["--communication 3 has no effect with a global visibility"],
        ),
        command(
            "no effect: --record-plans without --trace",
            &["run", "--record-plans", "--metrics", "out/m.json"],
            &[],
            2,
            &["--record-plans has no effect without --trace or --view"],
        ),
        run(
            "no effect: --record-views with global knowledge",
            &["--record-views"],
            &[],
            &["--record-views has no effect with a global visibility"],
        ),
        run(
            "no effect: --index-horizon 0 without the bounded search",
            &["--index-horizon", "0", "--steps", "3"],
            &[],
            &["--index-horizon has no effect without the bounded search"],
        ),
        run(
            "no effect: --space-time-replan with --no-resolution",
            &["--no-resolution", "--space-time-replan", "false", "--steps", "3"],
            &[],
            &["--space-time-replan has no effect with collision resolution off"],
        ),
        run(
            "no effect: --motion with a flag over a config's motion key",
            &["--config", "c.toml", "--motion", "hold", "--refine-work", "5", "--steps", "3"],
            &[("c.toml", b"[simulation]\nmotion = \"joint\"\n")],
            &["--refine-work has no effect without the motion layer joint"],
        ),
    ];
    cases.into_iter().map(|c| Case { code: 0, ..c }).collect()
}

/// Run one case of [`moot_catalogue`]; the list of what went wrong.
fn check_warning(case: &Case) -> Vec<String> {
    let (dir, output) = run_case(case);
    let stderr = String::from_utf8_lossy(&output.stderr);
    let mut problems = Vec::new();
    if output.status.code() != Some(0) {
        problems.push(format!("exit code {:?}, expected 0", output.status.code()));
    }
    let lines: Vec<&str> = stderr.lines().collect();
    if lines.is_empty() || lines.iter().any(|l| !l.starts_with("warning: ")) {
        problems.push("stderr is not warnings, one a line".into());
    }
    for e in &case.expected {
        if !stderr.contains(e) {
            problems.push(format!("{e:?} not in stderr"));
        }
    }
    let written = if case.outputs { "out/m.json" } else { "out/p" };
    if (case.args[0] != "run" || case.outputs) && !dir.path(written).exists() {
        problems.push(format!("{written} was not written"));
    }
    if !problems.is_empty() {
        problems.push(format!("stderr was: {stderr}"));
    }
    problems
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 10 s unoptimised")]
fn every_setting_without_effect_is_a_warning_and_the_run_goes_on() {
    let cases = moot_catalogue();
    assert!(cases.len() >= 20, "the catalogue has {} cases", cases.len());
    let failures = failures(&cases, check_warning);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The cases that `check` finds problems with, each with its command line and problems.
fn failures(cases: &[Case], check: fn(&Case) -> Vec<String>) -> Vec<String> {
    cases
        .iter()
        .filter_map(|case| {
            let problems = check(case);
            (!problems.is_empty()).then(|| {
                format!(
                    "{} (rhoplan {}):\n    {}",
                    case.name,
                    case.args.join(" "),
                    problems.join("\n    ")
                )
            })
        })
        .collect()
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
fn every_bad_input_is_refused_cleanly() {
    let cases = catalogue();
    assert!(cases.len() >= 40, "the catalogue has {} cases", cases.len());
    let mut names: Vec<&str> = cases.iter().map(|c| c.name).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), cases.len(), "two cases share a name");
    let failures = failures(&cases, check);
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

#[test]
fn the_catalogue_check_catches_a_case_that_is_accepted() {
    // The driver itself can fail: a good run, taken for a bad input, is reported.
    let case = run("a good run", &["--steps", "3"], &[], &["never printed"]);
    let problems = check(&case);
    assert!(
        problems.iter().any(|p| p.starts_with("exit code Some(0)")),
        "{problems:?}"
    );
    assert!(
        problems.iter().any(|p| p.contains("never printed")),
        "{problems:?}"
    );
    assert!(
        problems.iter().any(|p| p.starts_with("files afterwards")),
        "{problems:?}"
    );
}

// ---------------------------------------------------------------------------------------------
// Well-formed but impossible: not errors
// ---------------------------------------------------------------------------------------------

/// The `metrics` object of the metrics file `name`.
fn metrics(dir: &TestDir, name: &str) -> Value {
    let file: Value = serde_json::from_str(&dir.read(name)).expect("a metrics file of JSON");
    file["metrics"].clone()
}

#[test]
fn target_walled_in_by_static_walls_is_not_an_error() {
    let dir = TestDir::new();
    // Robot 0's target (5, 1) is closed in by static walls; robot 1 can arrive.
    dir.write(
        "walled.map",
        "type octile\nheight 3\nwidth 7\nmap\n....@@@\n....@.@\n....@@@\n",
    );
    dir.write(
        "walled.scen",
        "version 1\n0\twalled.map\t7\t3\t0\t0\t5\t1\t9\n0\twalled.map\t7\t3\t0\t2\t3\t0\t3\n",
    );
    let out = dir
        .rhoplan([
            "run",
            "--map",
            "walled.map",
            "--scen",
            "walled.scen",
            "--robots",
            "2",
            "--change-rate",
            "0",
            "--dynamic-share",
            "0",
            "--steps",
            "25",
            "--metrics",
            "m.json",
            "--trace",
            "t.json",
        ])
        .output()
        .expect("rhoplan runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m = metrics(&dir, "m.json");
    assert_eq!(m["not_arrived"], serde_json::json!([0]), "{m}");
    assert_eq!(m["arrived"], 1);
    assert_eq!(m["steps"], 25);
    assert!(
        m["no_path"].as_u64() >= Some(25),
        "robot 0 never has a path: {m}"
    );
    dir.rhoplan(["validate", "t.json"]).assert().code(0);
}

#[test]
fn corridor_deadlock_is_not_an_error() {
    let dir = TestDir::new();
    // A one-cell-wide corridor: the two robots must swap ends and cannot pass each other.
    dir.write("corridor.txt", "......\n");
    dir.write(
        "corridor.scen",
        "version 1\n0 corridor.txt 6 1 0 0 5 0 5\n0 corridor.txt 6 1 5 0 0 0 5\n",
    );
    let out = dir
        .rhoplan([
            "run",
            "--map",
            "corridor.txt",
            "--scen",
            "corridor.scen",
            "--robots",
            "2",
            "--change-rate",
            "0",
            "--steps",
            "40",
            "--metrics",
            "m.json",
            "--trace",
            "t.json",
            "--quiet",
        ])
        .output()
        .expect("rhoplan runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m = metrics(&dir, "m.json");
    let stuck = m["not_arrived"].as_array().expect("a list").len();
    assert!(stuck >= 1, "both robots passed in a one-wide corridor: {m}");
    assert_eq!(m["executed_collisions"], 0);
    dir.rhoplan(["validate", "t.json"]).assert().code(0);
}

// ---------------------------------------------------------------------------------------------
// Accepted variants and the file system
// ---------------------------------------------------------------------------------------------

#[test]
fn crlf_map_and_scen_are_accepted() {
    let dir = TestDir::new();
    let text = fs::read_to_string(map_data("random-32-32-10.map")).expect("a test map");
    dir.write("crlf.map", text.replace('\n', "\r\n"));
    dir.write(
        "crlf.scen",
        "version 1\r\n0\tcrlf.map\t32\t32\t0\t0\t5\t1\t6\r\n0\tcrlf.map\t32\t32\t1\t0\t9\t0\t8\r\n",
    );
    dir.write("crlf.toml", "[simulation]\r\nsteps = 12\r\nrobots = 2\r\n");
    dir.rhoplan([
        "run",
        "--config",
        "crlf.toml",
        "--map",
        "crlf.map",
        "--scen",
        "crlf.scen",
        "--trace",
        "t.json",
        "--metrics",
        "m.json",
    ])
    .assert()
    .code(0);
    assert_eq!(metrics(&dir, "m.json")["steps"], 12);
    dir.rhoplan(["validate", "t.json"]).assert().code(0);
}

#[test]
fn example_config_with_a_bad_flag_is_refused_and_writes_nothing() {
    let example = repo_file("configs/paper-high-omega.toml");
    let case = Case {
        name: "example config, --change-rate 300",
        args: [
            "run",
            "--config",
            example.to_str().expect("a UTF-8 path"),
            "--change-rate",
            "300",
        ]
        .map(String::from)
        .to_vec(),
        files: Vec::new(),
        outputs: true,
        code: 2,
        expected: vec!["invalid setting change_rate", "300"],
    };
    let problems = check(&case);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn regression_robots_near_usize_max_are_refused_not_a_panic() {
    // Was a panic: `2 * n` overflowed in Scenario::from_map.
    let case = run(
        "--robots 2^64 − 1",
        &["--robots", "18446744073709551615"],
        &[],
        &[
            "invalid setting robots",
            "18446744073709551615 robots cannot fit",
            "max_cells",
        ],
    );
    let problems = check(&case);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[cfg(unix)]
#[test]
fn output_in_a_read_only_folder_is_refused() {
    use std::os::unix::fs::PermissionsExt;
    let dir = TestDir::new();
    fs::create_dir(dir.path("ro")).expect("a folder");
    fs::set_permissions(dir.path("ro"), fs::Permissions::from_mode(0o555)).expect("chmod");
    // Root ignores permission bits: then there is nothing to test.
    if fs::write(dir.path("ro/probe"), "x").is_ok() {
        eprintln!("skipped: permission bits do not stop writes here (running as root)");
        fs::remove_file(dir.path("ro/probe")).expect("the probe removed");
        return;
    }
    let out = dir
        .rhoplan(["run", "--steps", "3", "--trace", "ro/t.json"])
        .output()
        .expect("rhoplan runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("cannot write ro/t.json"), "{stderr}");
    assert!(stderr.contains("not writable"), "{stderr}");
    assert_eq!(fs::read_dir(dir.path("ro")).expect("ro").count(), 0);
}
