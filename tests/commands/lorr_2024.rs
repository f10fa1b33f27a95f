//! `rhoplan lorr` under the League of Robot Runners' 2024 rules (tasks of several errands,
//! scheduled by the planner): rhoplan's run of MR24-RANDOM-01 counted again by a checker of
//! this file's own, the archive's best-known solution replayed (its moves: it keeps no
//! schedule), and files that do not fit refused.

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::common::{repo_file, TestDir};

fn data(name: &str) -> PathBuf {
    repo_file("tests/data/lorr/2024/random.domain").join(name)
}

/// The problem copied into `dir`.
fn copy_problem(dir: &TestDir) -> PathBuf {
    for name in [
        "maps/random-32-32-20.map",
        "agents/random_32_32_20_100.agents",
        "tasks/random_32_32_20.tasks",
    ] {
        dir.write(name, std::fs::read(data(name)).unwrap());
    }
    dir.write(
        "RANDOM-01.json",
        std::fs::read(data("RANDOM-01.json")).unwrap(),
    )
}

fn json(text: &str) -> Value {
    serde_json::from_str(text).unwrap()
}

/// A 2024 solution counted by a checker of this test's own, sharing nothing with the
/// library: the map, starts and errand lists read here; the executed actions moved with the
/// competition's rules (every move legal, no two robots on a cell, no swap); the assignment
/// read from `actualSchedule`; a task finished when its robot has stood on each of its
/// errands in order after a step (one errand a step). Returns the tasks finished and the
/// errands finished.
fn own_count(dir: &Path, solution: &Value) -> (u64, u64) {
    let map = std::fs::read_to_string(dir.join("maps/random-32-32-20.map")).unwrap();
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
    let lines = |name: &str| -> Vec<Vec<i64>> {
        let text = std::fs::read_to_string(dir.join(name)).unwrap();
        text.lines()
            .filter(|l| !l.starts_with('#'))
            .skip(1)
            .map(|l| l.split(',').map(|x| x.trim().parse().unwrap()).collect())
            .collect()
    };
    let starts = lines("agents/random_32_32_20_100.agents");
    let tasks = lines("tasks/random_32_32_20.tasks");
    let n = 100usize;
    let mut at: Vec<(i64, i64, usize)> = starts[..n]
        .iter()
        .map(|l| (l[0] / w, l[0] % w, 0))
        .collect();
    let schedule: Vec<Vec<(usize, i64)>> = solution["actualSchedule"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            s.as_str()
                .unwrap()
                .split(',')
                .filter(|e| !e.is_empty())
                .map(|e| {
                    let (t, id) = e.split_once(':').unwrap();
                    (t.parse().unwrap(), id.parse().unwrap())
                })
                .collect()
        })
        .collect();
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
    // Errands done per task id (task id i is line i mod the list's length).
    let mut done: std::collections::HashMap<i64, usize> = Default::default();
    let mut finished_tasks: std::collections::HashSet<i64> = Default::default();
    let (mut tasks_done, mut errands_done) = (0, 0);
    let steps: Vec<Vec<char>> = (0..paths[0].len())
        .map(|t| paths.iter().map(|p| p[t]).collect())
        .collect();
    for (t, actions) in steps.iter().enumerate() {
        let mut next = at.clone();
        for k in 0..n {
            let (r, c, d) = at[k];
            next[k] = match actions[k] {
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
                let swap = a == (at[j].0, at[j].1) && b == (at[i].0, at[i].1);
                assert!(!swap, "step {t}: robots {i} and {j} swap");
            }
        }
        at = next;
        for k in 0..n {
            // The robot's task after this step's update: its last schedule entry so far.
            let Some(&(_, task)) = schedule[k].iter().rev().find(|e| e.0 <= t + 1) else {
                continue;
            };
            if task < 0 || finished_tasks.contains(&task) {
                continue;
            }
            let errands = &tasks[task as usize % tasks.len()];
            let i = done.entry(task).or_insert(0);
            if at[k].0 * w + at[k].1 == errands[*i] {
                *i += 1;
                errands_done += 1;
                if *i == errands.len() {
                    finished_tasks.insert(task);
                    tasks_done += 1;
                }
            }
        }
    }
    (tasks_done, errands_done)
}

fn run_problem(dir: &TestDir, args: &[&str], out: &str) -> (Value, String) {
    let mut all = vec!["lorr", "run"];
    all.extend(args);
    all.extend(["--out", out]);
    let o = dir.rhoplan(&all).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut v = json(&dir.read(out));
    v.as_object_mut().unwrap().remove("plannerTimes").unwrap();
    (v, String::from_utf8_lossy(&o.stdout).to_string())
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 50 s unoptimised")]
fn rhoplan_schedules_and_runs_a_2024_problem_validly_and_reproducibly() {
    let dir = TestDir::new();
    let problem = copy_problem(&dir);
    let p = problem.to_str().unwrap();
    let (first, stdout) = run_problem(&dir, &[p, "--steps", "120"], "a.json");
    assert!(
        stdout.contains("tasks finished in 120 steps by 100 robots (2024 rules"),
        "{stdout}"
    );
    assert_eq!(first["version"], "2024 LoRR");
    assert_eq!(first["actionModel"], "MAPF_T");
    assert_eq!(first["AllValid"], "Yes");
    assert_eq!(
        (
            first["numPlannerErrors"].as_u64(),
            first["numScheduleErrors"].as_u64()
        ),
        (Some(0), Some(0))
    );
    let claimed = first["numTaskFinished"].as_u64().unwrap();
    let events = first["events"].as_array().unwrap().len() as u64;
    assert_eq!(own_count(&dir.path(""), &first), (claimed, events));
    assert!(claimed > 30, "{claimed} tasks in 120 steps of 100 robots");
    // Every robot holds a task by the second step (the pool of 150 exceeds the team; a robot
    // the first step's bounded hand-overs leave over chooses at the next).
    for (k, log) in first["actualSchedule"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        let held = log.as_str().unwrap().split(',').find_map(|e| {
            let (t, id) = e.split_once(':')?;
            (id != "-1").then(|| t.parse::<u32>().unwrap())
        });
        assert!(held.is_some_and(|t| t <= 2), "robot {k}: {log}");
    }
    let tasks = first["tasks"].as_array().unwrap();
    assert_eq!(
        tasks.len() as u64,
        150 + claimed,
        "the pool topped up to 150"
    );
    dir.rhoplan(["lorr", "check", p, "a.json"]).assert().code(0);
    let (second, _) = run_problem(&dir, &[p, "--steps", "120"], "b.json");
    assert_eq!(first, second);
    // Steps over the time limit are timeouts, and the file still replays to its claims.
    let o = dir
        .rhoplan([
            "lorr",
            "run",
            p,
            "--steps",
            "6",
            "--plan-time-limit",
            "0",
            "--out",
            "late.json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success());
    let late = json(&dir.read("late.json"));
    assert_eq!(late["numEntryTimeouts"], 6);
    assert_eq!(late["actualPaths"][0], "T,T,T,T,T,T");
    dir.rhoplan(["lorr", "check", p, "late.json"])
        .assert()
        .code(0);
    // A claim that does not hold: exit 1.
    let mut inflated = first.clone();
    inflated["numTaskFinished"] = (claimed + 1).into();
    dir.write("inflated.json", inflated.to_string());
    let o = dir
        .rhoplan(["lorr", "check", p, "inflated.json"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stdout).contains("does NOT hold"));
}

/// The first tier's short run: a few steps of the default planner under the 2024 rules,
/// counted again by this file's own checker and by `lorr check`.
#[test]
fn a_short_2024_run_counts_the_same_twice() {
    let dir = TestDir::new();
    let problem = copy_problem(&dir);
    let p = problem.to_str().unwrap();
    let (out, _) = run_problem(&dir, &[p, "--steps", "12"], "s.json");
    assert_eq!(out["AllValid"], "Yes");
    assert_eq!(out["numPlannerErrors"], 0);
    let claimed = out["numTaskFinished"].as_u64().unwrap();
    let events = out["events"].as_array().unwrap().len() as u64;
    assert_eq!(own_count(&dir.path(""), &out), (claimed, events));
    assert!(events > 0, "no errand in 12 steps of 100 robots");
    dir.rhoplan(["lorr", "check", p, "s.json"]).assert().code(0);
}

#[test]
fn the_best_known_2024_solution_replays_its_moves_and_says_what_it_cannot_recompute() {
    let dir = TestDir::new();
    let o = dir
        .rhoplan([
            "lorr".as_ref(),
            "check".as_ref(),
            data("RANDOM-01.json").as_os_str(),
            data("MR24-RANDOM-01.best.json").as_os_str(),
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains("replayed 600 steps of 100 robots' executed actions"),
        "{stdout}"
    );
    assert!(
        stdout.contains("its 696 tasks finished and makespan 600 cannot be recomputed"),
        "{stdout}"
    );
    let row = stdout
        .lines()
        .find(|l| l.starts_with("numPlannerErrors"))
        .unwrap();
    assert_eq!(
        row.split_whitespace().collect::<Vec<_>>(),
        ["numPlannerErrors", "0", "0"]
    );
    assert!(!stdout.contains("score holds"), "{stdout}");
    // Our own checker finds its moves legal (no schedule: no task counted).
    let mut best = json(&std::fs::read_to_string(data("MR24-RANDOM-01.best.json")).unwrap());
    best["actualSchedule"] = Value::Array(vec![Value::String(String::new()); 100]);
    assert_eq!(own_count(&data(""), &best), (0, 0));
}

#[test]
fn files_that_do_not_fit_the_2024_rules_are_refused_with_the_fault() {
    let dir = TestDir::new();
    let problem = copy_problem(&dir);
    let p = problem.to_str().unwrap();
    let run = |args: &[&str]| {
        let o = dir.rhoplan(args).output().unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).to_string(),
        )
    };
    // A 2023 solution for a 2024 problem.
    let old = repo_file("tests/data/lorr/random.domain/MR23-I-04.best.json");
    let (code, err) = run(&["lorr", "check", p, old.to_str().unwrap()]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("a solution under the 2023 rules, for a problem under the 2024 rules"),
        "{err}"
    );
    // An edition rhoplan does not read.
    let mut file = json(&dir.read("RANDOM-01.json"));
    file["version"] = "2026 LoRR".into();
    dir.write("v.json", file.to_string());
    let (code, err) = run(&["lorr", "run", "v.json", "--steps", "3", "--out", "o.json"]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("v.json") && err.contains("\"2026 LoRR\""),
        "{err}"
    );
    assert!(!dir.path("o.json").exists());
    // A pool of no task.
    file["version"] = "2024 LoRR".into();
    file["numTasksReveal"] = 0.001.into();
    dir.write("v.json", file.to_string());
    let (code, err) = run(&["lorr", "run", "v.json", "--steps", "3", "--out", "o.json"]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("numTasksReveal 0.001") && err.contains("at least one task"),
        "{err}"
    );
    // A fractional reveal under the 2023 rules.
    file.as_object_mut().unwrap().remove("version");
    file["numTasksReveal"] = 1.5.into();
    dir.write("v.json", file.to_string());
    let (code, err) = run(&["lorr", "run", "v.json", "--steps", "3", "--out", "o.json"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("whole number"), "{err}");
    // A task line with a bad location: the task file and its line.
    let tasks = dir
        .read("tasks/random_32_32_20.tasks")
        .replacen("\n566,", "\n566,x,", 1);
    dir.write("tasks/random_32_32_20.tasks", tasks);
    let (code, err) = run(&["lorr", "run", p, "--steps", "3", "--out", "o.json"]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("random_32_32_20.tasks") && err.contains("line 3"),
        "{err}"
    );
    // An errand off the map (the map has 1,024 cells): the task file, its line and the task.
    copy_problem(&dir);
    let tasks = dir
        .read("tasks/random_32_32_20.tasks")
        .replacen("\n308,802,", "\n308,5000,", 1);
    dir.write("tasks/random_32_32_20.tasks", tasks);
    let (code, err) = run(&["lorr", "run", p, "--steps", "3", "--out", "o.json"]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("random_32_32_20.tasks: tasks: line 4: task 1: location 5000 is off the map"),
        "{err}"
    );
    // A key without effect under the 2024 rules: a warning, and the run goes on.
    copy_problem(&dir);
    let mut file = json(&dir.read("RANDOM-01.json"));
    file["taskAssignmentStrategy"] = "greedy".into();
    dir.write("w.json", file.to_string());
    let (code, err) = run(&["lorr", "run", "w.json", "--steps", "3", "--out", "o.json"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("warning") && err.contains("taskAssignmentStrategy has no effect"),
        "{err}"
    );
}
