//! `rhoplan lorr`: the League of Robot Runners' best-known solution of MR23-I-04 (1,741
//! errands, from the public archive) replayed under the competition's rules, solutions whose
//! claims do not hold refused, and rhoplan's own runs of the problem checked both ways.

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::common::{repo_file, TestDir};

fn data(name: &str) -> PathBuf {
    repo_file("tests/data/lorr/random.domain").join(name)
}

/// The problem copied into `dir` (its map, agents and tasks beside it).
fn copy_problem(dir: &TestDir) -> PathBuf {
    copy_problem_to(dir, "")
}

/// The problem copied into the folder `sub` of `dir`.
fn copy_problem_to(dir: &TestDir, sub: &str) -> PathBuf {
    for name in [
        "maps/random-32-32-20.map",
        "agents/random-32-32-20_100.agents",
        "tasks/random-32-32-20_100.tasks",
    ] {
        dir.write(&format!("{sub}{name}"), std::fs::read(data(name)).unwrap());
    }
    dir.write(
        &format!("{sub}MR23-I-04.json"),
        std::fs::read(data("MR23-I-04.json")).unwrap(),
    )
}

fn best() -> Value {
    serde_json::from_str(&std::fs::read_to_string(data("MR23-I-04.best.json")).unwrap()).unwrap()
}

#[test]
fn the_best_known_solution_of_mr23_i_04_scores_its_1741_errands() {
    let dir = TestDir::new();
    let out = dir
        .rhoplan([
            "lorr".as_ref(),
            "check".as_ref(),
            data("MR23-I-04.json").as_os_str(),
            data("MR23-I-04.best.json").as_os_str(),
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let row = |name: &str| -> Vec<String> {
        let line = stdout.lines().find(|l| l.starts_with(name)).unwrap();
        line.split_whitespace().map(str::to_string).collect()
    };
    assert_eq!(row("numTaskFinished"), ["numTaskFinished", "1741", "1741"]);
    assert_eq!(row("sumOfCost")[1..], ["50000", "50000"]);
    assert_eq!(row("AllValid")[1..], ["Yes", "Yes"]);
    assert!(
        stdout.contains("replayed 500 steps of 100 robots"),
        "{stdout}"
    );
    assert_eq!(row("events").last().map(String::as_str), Some("same"));
}

/// The errands of a solution counted by a checker of this test's own: the map, starts and
/// tasks read here, the actions executed with the competition's rules written out again.
fn own_count(problem_dir: &Path, solution: &Value) -> u64 {
    let map = std::fs::read_to_string(problem_dir.join("maps/random-32-32-20.map")).unwrap();
    let rows: Vec<&str> = map
        .lines()
        .skip_while(|l| l.trim() != "map")
        .skip(1)
        .collect();
    let (h, w) = (rows.len() as i64, rows[0].len() as i64);
    let free = |r: i64, c: i64| {
        r >= 0
            && c >= 0
            && r < h
            && c < w
            && !matches!(rows[r as usize].as_bytes()[c as usize], b'@' | b'T')
    };
    let numbers = |name: &str| -> Vec<i64> {
        let text = std::fs::read_to_string(problem_dir.join(name)).unwrap();
        text.lines()
            .skip(1)
            .map(|l| l.trim().parse().unwrap())
            .collect()
    };
    let starts = numbers("agents/random-32-32-20_100.agents");
    let tasks = numbers("tasks/random-32-32-20_100.tasks");
    let n = 100usize;
    // (row, col, heading 0 = east, clockwise).
    let mut at: Vec<(i64, i64, usize)> = starts[..n].iter().map(|&l| (l / w, l % w, 0)).collect();
    let mut taken = vec![0usize; n];
    let mut goal: Vec<i64> = (0..n).map(|k| tasks[k % tasks.len()]).collect();
    taken.iter_mut().for_each(|t| *t = 1);
    let paths: Vec<Vec<char>> = solution["actualPaths"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            p.as_str()
                .unwrap()
                .split(',')
                .map(|a| a.chars().next().unwrap())
                .collect()
        })
        .collect();
    let steps: Vec<Vec<char>> = (0..paths[0].len())
        .map(|t| paths.iter().map(|p| p[t]).collect())
        .collect();
    let mut finished = 0;
    for (t, actions) in steps.iter().enumerate() {
        let mut next = at.clone();
        for (k, (&(r, c, d), &action)) in at.iter().zip(actions).enumerate() {
            next[k] = match action {
                'F' => {
                    let (dr, dc) = [(0, 1), (1, 0), (0, -1), (-1, 0)][d];
                    assert!(free(r + dr, c + dc), "robot {k} step {t}: a legal move");
                    (r + dr, c + dc, d)
                }
                'R' => (r, c, (d + 1) % 4),
                'C' => (r, c, (d + 3) % 4),
                _ => (r, c, d),
            };
        }
        for i in 0..n {
            for j in i + 1..n {
                let (a, b) = ((next[i].0, next[i].1), (next[j].0, next[j].1));
                assert_ne!(a, b, "step {t}: robots {i} and {j} on one cell");
                let swap = a == (at[j].0, at[j].1) && b == (at[i].0, at[i].1) && a != b;
                assert!(!swap, "step {t}: robots {i} and {j} swap");
            }
        }
        at = next;
        for k in 0..n {
            if at[k].0 * w + at[k].1 == goal[k] {
                finished += 1;
                goal[k] = tasks[(taken[k] * n + k) % tasks.len()];
                taken[k] += 1;
            }
        }
    }
    finished
}

#[test]
fn an_independent_count_of_the_best_solution_agrees() {
    assert_eq!(own_count(&data(""), &best()), 1741);
}

#[test]
fn a_solution_whose_claims_do_not_hold_is_refused() {
    let dir = TestDir::new();
    let problem = copy_problem(&dir);
    let mut claims = best();
    claims["numTaskFinished"] = 1742.into();
    let inflated = dir.write("inflated.json", claims.to_string());
    let out = dir
        .rhoplan([
            "lorr".as_ref(),
            "check".as_ref(),
            problem.as_os_str(),
            inflated.as_os_str(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stdout).contains("does NOT hold"));
    // An unknown action letter: an input error naming the file, the robot and the step.
    let mut swapped = best();
    let paths = swapped["actualPaths"].as_array_mut().unwrap();
    let first: Vec<String> = paths
        .iter()
        .map(|p| p.as_str().unwrap().to_string())
        .collect();
    paths[0] = Value::String(format!("X{}", &first[0][1..]));
    let bad = dir.write("bad.json", swapped.to_string());
    let out = dir
        .rhoplan([
            "lorr".as_ref(),
            "check".as_ref(),
            problem.as_os_str(),
            bad.as_os_str(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.json") && err.contains("robot 0, step 1"),
        "{err}"
    );
}

#[test]
fn bad_problem_files_name_the_file_and_the_fault() {
    let dir = TestDir::new();
    let problem = copy_problem(&dir);
    let solution = dir.write("s.json", best().to_string());
    let run = |problem: &Path| {
        let out = dir
            .rhoplan([
                "lorr".as_ref(),
                "check".as_ref(),
                problem.as_os_str(),
                solution.as_os_str(),
            ])
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).to_string(),
        )
    };
    let broken = dir.write("broken.json", "{\"mapFile\": 3}");
    let (code, err) = run(&broken);
    assert_eq!(code, Some(2));
    assert!(err.contains("broken.json:1:"), "{err}");
    dir.write("agents/random-32-32-20_100.agents", "100\n1\n2\n");
    let (code, err) = run(&problem);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("random-32-32-20_100.agents") && err.contains("100 locations needed"),
        "{err}"
    );
    std::fs::remove_file(dir.path("maps/random-32-32-20.map")).unwrap();
    let (code, err) = run(&problem);
    assert_eq!(code, Some(2));
    assert!(err.contains("random-32-32-20.map"), "{err}");
}

/// `rhoplan lorr run` in `dir` with `args`; its output JSON without `plannerTimes` (the
/// clock's) and its stdout.
fn run_problem(dir: &TestDir, args: &[&str], out: &str) -> (Value, String) {
    let mut all = vec!["lorr", "run"];
    all.extend(args);
    all.extend(["--out", out]);
    let o = dir.rhoplan(&all).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut v: Value = serde_json::from_str(&dir.read(out)).unwrap();
    let times = v.as_object_mut().unwrap().remove("plannerTimes").unwrap();
    assert_eq!(
        times.as_array().unwrap().len(),
        v["actualPaths"][0].as_str().unwrap().split(',').count()
    );
    (v, String::from_utf8_lossy(&o.stdout).to_string())
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 60 s unoptimised")]
fn rhoplan_runs_the_problem_validly_and_reproducibly() {
    let dir = TestDir::new();
    let problem = copy_problem(&dir);
    let p = problem.to_str().unwrap();
    let (first, stdout) = run_problem(&dir, &[p, "--steps", "150"], "a.json");
    assert!(
        stdout.contains("errands finished in 150 steps by 100 robots"),
        "{stdout}"
    );
    assert_eq!(first["AllValid"], "Yes");
    assert_eq!(first["actionModel"], "MAPF_T");
    // Our checker counts the errands again (and asserts every move legal, no vertex or swap).
    let claimed = first["numTaskFinished"].as_u64().unwrap();
    assert_eq!(own_count(&dir.path(""), &first), claimed);
    assert!(
        claimed > 150,
        "{claimed} errands in 150 steps of 100 robots"
    );
    // The command's own check agrees.
    dir.rhoplan(["lorr", "check", p, "a.json"]).assert().code(0);
    // The same problem gives the same file (the planner's times apart).
    let (second, _) = run_problem(&dir, &[p, "--steps", "150"], "b.json");
    assert_eq!(first, second);
}

#[test]
fn the_simulation_time_comes_from_the_archive_unless_given() {
    let dir = TestDir::new();
    let problem = copy_problem_to(&dir, "random.domain/");
    let p = problem.to_str().unwrap();
    dir.write("simulation_time.json", r#"{"I-03": 500, "I-04": 20}"#);
    let (out, _) = run_problem(&dir, &[p], "o.json");
    assert_eq!(out["makespan"], 20);
    let (out, _) = run_problem(&dir, &[p, "--steps", "7"], "o.json");
    assert_eq!(out["makespan"], 7);
    dir.write("simulation_time.json", r#"{"I-03": 500}"#);
    let o = dir.rhoplan(["lorr", "run", p]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("simulation_time.json") && err.contains("I-04") && err.contains("--steps"),
        "{err}"
    );
    let o = dir
        .rhoplan(["lorr", "run", p, "--steps", "0"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        !dir.path("MR23-I-04.out.json").exists(),
        "no output for a refused run"
    );
}

/// `rhoplan run --moves turn`: the summary says the robots turn and counts their turns, the
/// trace carries the headings and validates, a heading turned 180° in one step does not, and
/// the trace renders (with an arrow per robot) and views.
#[test]
fn run_with_robots_that_turn_validates_and_renders() {
    let dir = TestDir::new();
    let out = dir
        .rhoplan([
            "run", "--moves", "turn", "--robots", "12", "--size", "16x16", "--steps", "60",
            "--trace", "t.json", "--view", "t.html",
        ])
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let out = String::from_utf8(out).unwrap();
    assert!(out.contains("12 robots that turn"), "{out}");
    assert!(out.contains("turns in place "), "{out}");
    assert!(out.contains("executed collisions 0"), "{out}");
    let trace: Value = serde_json::from_str(&dir.read("t.json")).unwrap();
    assert_eq!(trace["headings"], "EEEEEEEEEEEE");
    let steps = trace["steps"].as_array().unwrap();
    assert!(steps
        .iter()
        .all(|s| s["headings"].as_str().map(str::len) == Some(12)));
    dir.rhoplan(["validate", "t.json"]).assert().code(0);
    dir.rhoplan(["render", "t.json", "--step", "5", "--out", "t.png", "-q"])
        .assert()
        .code(0);
    assert!(dir.path("t.png").exists());
    assert!(dir.read("t.html").contains(r#""headings":"EEEEEEEEEEEE""#));
    // Every robot faces east at t = 0; one that stays at step 1, turned to west there, breaks
    // the rule of 90°.
    let stays = (0..12)
        .find(|&k| steps[0]["positions"][k] == trace["robots"][k]["start"])
        .expect("a robot that turns at step 1");
    let mut bad = trace.clone();
    let mut letters: Vec<char> = steps[0]["headings"].as_str().unwrap().chars().collect();
    letters[stays] = 'W';
    bad["steps"][0]["headings"] = Value::from(letters.into_iter().collect::<String>());
    dir.write("bad.json", serde_json::to_string(&bad).unwrap());
    let report = dir.rhoplan(["validate", "bad.json"]).assert().code(1);
    let stderr = String::from_utf8(report.get_output().stderr.clone()).unwrap();
    assert!(
        stderr.contains(&format!("step 1, robot {stays}: turns from E to W")),
        "{stderr}"
    );
}

/// `lorr run --moves grid`: the same layer with robots on the grid, errands counted and no
/// output file (it is no entry); `--out` with it is refused.
#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 40 s unoptimised")]
fn the_grid_comparison_counts_errands_and_writes_nothing() {
    let dir = TestDir::new();
    let problem = copy_problem(&dir);
    let p = problem.to_str().unwrap();
    let out = dir
        .rhoplan(["lorr", "run", p, "--steps", "150", "--moves", "grid"])
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let out = String::from_utf8(out).unwrap();
    let count = |text: &str| -> u64 {
        text.split(" errands finished")
            .next()
            .unwrap()
            .rsplit(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    assert!(out.contains("robots on the grid"), "{out}");
    assert!(!dir.path("MR23-I-04.out.json").exists());
    // Turning costs errands: the grid robots finish more in the same steps.
    let (turning, _) = run_problem(&dir, &[p, "--steps", "150"], "t.json");
    assert!(
        count(&out) > turning["numTaskFinished"].as_u64().unwrap(),
        "{out}"
    );
    let refused = dir
        .rhoplan([
            "lorr", "run", p, "--steps", "9", "--moves", "grid", "--out", "g.json",
        ])
        .assert()
        .code(2);
    let stderr = String::from_utf8(refused.get_output().stderr.clone()).unwrap();
    assert!(stderr.contains("--out needs robots that turn"), "{stderr}");
    assert!(!dir.path("g.json").exists());
}

/// `lorr run --planner`: the window planner (the default) finishes more errands than one
/// PIBT step at a time on the same problem, both valid under the independent count.
#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 20 s unoptimised")]
fn the_window_planner_beats_pibt_alone() {
    let dir = TestDir::new();
    let problem = copy_problem(&dir);
    let p = problem.to_str().unwrap();
    let (window, said) = run_problem(&dir, &[p, "--steps", "100"], "w.json");
    let (pibt, pibt_said) =
        run_problem(&dir, &[p, "--steps", "100", "--planner", "pibt"], "p.json");
    // The summary says what the refinement did (20,000 rounds: 200 a step), PIBT's nothing.
    assert!(
        said.contains("rounds of refinement kept a cheaper plan")
            && said.contains("of 20000 rounds"),
        "{said}"
    );
    assert!(!pibt_said.contains("window planner"), "{pibt_said}");
    let count = |v: &Value| v["numTaskFinished"].as_u64().unwrap();
    assert_eq!(own_count(&dir.path(""), &window), count(&window));
    assert_eq!(own_count(&dir.path(""), &pibt), count(&pibt));
    assert!(
        count(&window) > count(&pibt),
        "window {} against PIBT {}",
        count(&window),
        count(&pibt)
    );
}

/// The window's flags are checked (exit 2, no file), and have no effect (a warning) with
/// `--planner pibt`.
#[test]
fn the_window_planner_s_flags_are_checked() {
    let dir = TestDir::new();
    let problem = copy_problem(&dir);
    let p = problem.to_str().unwrap();
    for (flag, value, message) in [
        ("--window", "0", "the window is 1 to 100 steps"),
        ("--window", "101", "the window is 1 to 100 steps"),
        ("--rounds", "100001", "at most 100000 rounds"),
    ] {
        let o = dir
            .rhoplan([
                "lorr", "run", p, "--steps", "3", flag, value, "--out", "x.json",
            ])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{flag} {value}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(message) && err.contains(flag), "{err}");
        assert!(!dir.path("x.json").exists());
    }
    let o = dir
        .rhoplan([
            "lorr",
            "run",
            p,
            "--steps",
            "3",
            "--planner",
            "pibt",
            "--window",
            "5",
            "--out",
            "y.json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("warning: --window has no effect with --planner pibt"),
        "{err}"
    );
    let (short, _) = run_problem(
        &dir,
        &[p, "--steps", "5", "--window", "3", "--rounds", "0"],
        "z.json",
    );
    assert_eq!(short["AllValid"], "Yes");
}
