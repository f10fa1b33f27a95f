//! End-to-end tests of `rhoplan paper` and `rhoplan merge` on a small study: the files, their
//! agreement with `runs.jsonl`, determinism across thread counts, shards and resume.
//!
//! These tests check the machinery, never the paper's findings (ours may honestly differ).

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use assert_cmd::Command;
use serde_json::Value;

/// The small study: 3 rates, 3 sims, 30 steps, 10 robots on 20×20, 8 policies (the three
/// tables made of other runs, and one policy under the other range rule).
const STUDY: [&str; 14] = [
    "--rates",
    "0,5,30",
    "--sims",
    "3",
    "--steps",
    "30",
    "--robots",
    "10",
    "--size",
    "20x20",
    "--policies",
    "none,fixed:1,fixed:2,adaptive,adaptive-derived,adaptive-empirical,fixed:1@either,window-derived",
    "--seed",
    "7",
];

/// Files every finished study folder holds.
const FILES: [&str; 27] = [
    "study.json",
    "runs.jsonl",
    "timings.jsonl",
    "stage1.csv",
    "stage1-ranks.csv",
    "stage1-ttc.csv",
    "stage1-crowding.csv",
    "stage1-window.csv",
    "stage2.csv",
    "stage2-paired.csv",
    "empirical.csv",
    "reductions.csv",
    "table2.csv",
    "table2.md",
    "report.md",
    "fig4.svg",
    "fig4.png",
    "fig4c.svg",
    "fig4c.png",
    "fig5.svg",
    "fig5.png",
    "fig6.svg",
    "fig6.png",
    "fig6-cf.svg",
    "fig6-cf.png",
    "fig6-paired.svg",
    "fig6-paired.png",
];

/// The study's policies, in order.
const POLICIES: [&str; 8] = [
    "none",
    "fixed:1",
    "fixed:2",
    "adaptive",
    "adaptive-derived",
    "adaptive-empirical",
    "fixed:1@either",
    "window-derived",
];

fn rhoplan() -> Command {
    Command::cargo_bin("rhoplan").expect("the rhoplan binary is built")
}

/// Run the small study into `out` with extra flags; returns the command's output.
fn study(out: &Path, extra: &[&str]) -> std::process::Output {
    rhoplan()
        .arg("paper")
        .args(STUDY)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .args(extra)
        .output()
        .expect("rhoplan runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("paper-tests")
        .join(name);
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

/// The folder of a study that the tests of this process share, `name-PID`: a test runner
/// that runs each test in a process of its own (cargo nextest) makes one per process rather
/// than two processes writing one folder. Such folders of processes that have ended are
/// removed where the system lists its processes under /proc.
fn shared(name: &str) -> PathBuf {
    let root = Path::new(env!("CARGO_TARGET_TMPDIR")).join("paper-tests");
    let prefix = format!("{name}-");
    if Path::new("/proc/self").exists() {
        for entry in fs::read_dir(&root).into_iter().flatten().flatten() {
            let file = entry.file_name();
            let pid = file.to_str().and_then(|f| f.strip_prefix(&prefix));
            if pid.is_some_and(|p| p.parse::<u32>().is_ok() && !Path::new("/proc").join(p).exists())
            {
                let _ = fs::remove_dir_all(entry.path());
            }
        }
    }
    scratch(&format!("{prefix}{}", std::process::id()))
}

/// The uninterrupted reference run, made once for all tests.
fn reference() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = shared("reference");
        let out = study(&dir, &["--threads", "2"]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        dir
    })
}

/// Every file of a folder but the timings, by name.
fn contents(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.file_type().unwrap().is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != "timings.jsonl")
        .map(|n| (n.clone(), fs::read(dir.join(&n)).unwrap()))
        .collect()
}

fn assert_same(a: &Path, b: &Path) {
    let (ca, cb) = (contents(a), contents(b));
    assert_eq!(
        ca.keys().collect::<Vec<_>>(),
        cb.keys().collect::<Vec<_>>(),
        "the same files"
    );
    for (name, bytes) in &ca {
        assert!(
            bytes == &cb[name],
            "{name} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

fn runs(dir: &Path) -> Vec<Value> {
    fs::read_to_string(dir.join("runs.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect()
}

fn csv_rows(path: &Path) -> Vec<BTreeMap<String, String>> {
    let mut reader = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    reader
        .records()
        .map(|r| {
            let r = r.unwrap();
            assert_eq!(r.len(), header.len(), "{}: a full row", path.display());
            header
                .iter()
                .cloned()
                .zip(r.iter().map(String::from))
                .collect()
        })
        .collect()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Equal as a CSV number and a number computed here are: the tables write six significant
/// digits (src/numbers.rs).
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 5e-6 * a.abs().max(b.abs()) + 1e-12
}

/// The significant digits of a decimal written in a CSV cell (`0.0123` has 3, `120` has 3),
/// or `None` when the cell is not a number.
fn significant_digits(cell: &str) -> Option<usize> {
    cell.parse::<f64>().ok()?;
    let digits: String = cell
        .trim_start_matches('-')
        .chars()
        .filter(char::is_ascii_digit)
        .collect();
    let digits = digits.trim_start_matches('0');
    // In an integer, trailing zeros may be significant; count them (a bound: it never helps).
    Some(if cell.contains('.') {
        digits.len()
    } else {
        digits.trim_end_matches('0').len()
    })
}

/// Every number of every CSV file of `dir` is written at six significant digits at most, or is
/// an integer (counts, ranks): no float noise such as `37.68000000000001`.
fn assert_short_numbers(dir: &Path) {
    let mut files = 0;
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "csv") {
            continue;
        }
        files += 1;
        let mut reader = csv::Reader::from_path(&path).unwrap();
        for (i, record) in reader.records().enumerate() {
            for cell in record.unwrap().iter() {
                if !cell.contains('.') {
                    continue;
                }
                let digits = significant_digits(cell);
                assert!(
                    digits.is_none_or(|d| d <= 6),
                    "{}, row {}: {cell} has {digits:?} significant digits",
                    path.display(),
                    i + 1
                );
            }
        }
    }
    assert!(files > 0, "no CSV file in {}", dir.display());
}

#[test]
fn csv_numbers_are_written_at_six_significant_digits() {
    assert_eq!(significant_digits("37.68000000000001"), Some(16));
    assert_eq!(significant_digits("0.00123"), Some(3));
    assert_short_numbers(reference());
}

#[test]
fn every_file_exists_and_parses() {
    let dir = reference();
    for name in FILES {
        assert!(dir.join(name).is_file(), "{name} is written");
    }
    let study: Value =
        serde_json::from_str(&fs::read_to_string(dir.join("study.json")).unwrap()).unwrap();
    assert_eq!(study["study"]["sims"], 3);
    assert_eq!(study["shard"], Value::Null);
    let runs = runs(dir);
    // 3 rates × 3 sims in stage 1, 3 rates × 8 policies × 3 sims in stage 2.
    assert_eq!(runs.len(), 9 + 72);
    let timings = fs::read_to_string(dir.join("timings.jsonl")).unwrap();
    assert_eq!(timings.lines().count(), runs.len(), "a timing per run");
    for line in timings.lines() {
        let t: Value = serde_json::from_str(line).unwrap();
        assert!(t["total_seconds"].as_f64().unwrap() >= 0.0);
    }
    for (name, rows) in [
        ("stage1.csv", 3 * 30),
        ("stage1-ranks.csv", 3 * 8),
        ("stage1-ttc.csv", 3 * 9),
        ("stage1-crowding.csv", 3 * 36),
        ("stage1-window.csv", 3),
        ("stage2.csv", 3 * 8),
        ("stage2-paired.csv", 3 * 8),
        ("empirical.csv", 3 * 2),
        ("table2.csv", 3),
        ("reductions.csv", 8 * 2 * 3),
    ] {
        assert_eq!(csv_rows(&dir.join(name)).len(), rows, "{name}");
    }
    for fig in ["fig4", "fig4c", "fig5", "fig6", "fig6-cf", "fig6-paired"] {
        let png = fs::read(dir.join(format!("{fig}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{fig}.png is a PNG");
        let svg = fs::read_to_string(dir.join(format!("{fig}.svg"))).unwrap();
        assert!(
            svg.trim_start().starts_with("<svg"),
            "{fig}.svg has an svg root"
        );
        assert!(svg.trim_end().ends_with("</svg>"), "{fig}.svg is complete");
        assert!(svg.contains("ω"), "{fig}.svg has its labels");
    }
    for table in csv_rows(&dir.join("table2.csv")) {
        let rho: u32 = table["rho_derived"].parse().unwrap();
        assert!((1..=5).contains(&rho));
    }
    let report = fs::read_to_string(dir.join("report.md")).unwrap();
    for section in [
        "## Setup",
        "## Stage 1",
        "## Stage 2",
        "price of laziness",
        "Table II",
        "## The premise tested",
    ] {
        assert!(report.contains(section), "report.md has {section}");
    }
}

#[test]
fn runs_are_complete_canonical_and_safe() {
    let runs = runs(reference());
    let key = |r: &Value| {
        let p = r["policy"]
            .as_str()
            .map_or(0, |p| POLICIES.iter().position(|q| *q == p).unwrap());
        (
            r["stage"].as_u64().unwrap(),
            (r["omega"].as_f64().unwrap() * 1000.0) as u64,
            p,
            r["sim"].as_u64().unwrap(),
        )
    };
    let keys: Vec<_> = runs.iter().map(key).collect();
    let mut sorted = keys.clone();
    sorted.sort();
    sorted.dedup();
    assert_eq!(keys, sorted, "canonical order, each run once");
    for r in &runs {
        let m = &r["metrics"];
        if r["stage"] == 2 {
            assert_eq!(m["executed_collisions"], 0, "no executed collision: {r}");
            assert!(r.get("steps").is_none());
        } else {
            assert_eq!(r["policy"], Value::Null);
            assert_eq!(r["steps"]["collisions_found"].as_array().unwrap().len(), 30);
        }
    }
    // Common random numbers: the same seed for a simulation at every ω, in every policy and
    // in stage 1; another seed for another simulation.
    let mut seeds: BTreeMap<u64, Vec<u64>> = BTreeMap::new();
    for r in &runs {
        seeds
            .entry(key(r).3)
            .or_default()
            .push(r["seed"].as_u64().unwrap());
    }
    assert_eq!(seeds.len(), 3);
    for (sim, s) in &seeds {
        assert_eq!(s.len(), 3 * (1 + POLICIES.len()), "sim {sim}");
        assert!(s.iter().all(|&x| x == s[0]), "sim {sim}: {s:?}");
    }
    let firsts: std::collections::BTreeSet<u64> = seeds.values().map(|s| s[0]).collect();
    assert_eq!(firsts.len(), 3, "each simulation its own seed");
}

#[test]
fn aggregates_agree_with_the_runs() {
    let dir = reference();
    let runs = runs(dir);
    let rows = csv_rows(&dir.join("stage2.csv"));
    for row in &rows {
        let omega: f64 = row["omega"].parse().unwrap();
        let mine: Vec<&Value> = runs
            .iter()
            .filter(|r| {
                r["stage"] == 2
                    && r["policy"].as_str() == Some(row["policy"].as_str())
                    && close(r["omega"].as_f64().unwrap(), omega)
            })
            .collect();
        assert_eq!(mine.len(), 3);
        assert_eq!(row["runs"], "3");
        for metric in [
            "cs",
            "cf",
            "safety_waits",
            "executed_collisions",
            "sum_of_path_lengths",
        ] {
            let v: Vec<f64> = mine
                .iter()
                .map(|r| r["metrics"][metric].as_f64().unwrap())
                .collect();
            let got: f64 = row[&format!("{metric}_mean")].parse().unwrap();
            assert!(
                close(got, mean(&v)),
                "{metric} at ω {omega} {}: {got} vs {}",
                row["policy"],
                mean(&v)
            );
            // The interval holds the mean.
            if let (Ok(lo), Ok(hi)) = (
                row[&format!("{metric}_lo")].parse::<f64>(),
                row[&format!("{metric}_hi")].parse::<f64>(),
            ) {
                assert!(lo <= got + 1e-12 && got <= hi + 1e-12);
            }
        }
        let arrival: Vec<f64> = mine
            .iter()
            .map(|r| r["metrics"]["arrived"].as_f64().unwrap() / 10.0)
            .collect();
        assert!(close(
            row["arrival_rate_mean"].parse().unwrap(),
            mean(&arrival)
        ));
        let makespans: Vec<f64> = mine
            .iter()
            .filter_map(|r| r["metrics"]["makespan"].as_f64())
            .collect();
        assert_eq!(row["makespan_runs"], makespans.len().to_string());
        if !makespans.is_empty() {
            assert!(close(
                row["makespan_mean"].parse().unwrap(),
                mean(&makespans)
            ));
        }
    }
    // Stage 1: collisions per robot at a step = 2 × pairs / robots, averaged over the sims.
    let stage1 = csv_rows(&dir.join("stage1.csv"));
    for row in stage1.iter().filter(|r| r["t"] == "1" || r["t"] == "17") {
        let omega: f64 = row["omega"].parse().unwrap();
        let t: usize = row["t"].parse().unwrap();
        let found: Vec<f64> = runs
            .iter()
            .filter(|r| r["stage"] == 1 && close(r["omega"].as_f64().unwrap(), omega))
            .map(|r| 2.0 * r["steps"]["collisions_found"][t - 1].as_f64().unwrap() / 10.0)
            .collect();
        assert!(close(
            row["collisions_per_robot_mean"].parse().unwrap(),
            mean(&found)
        ));
    }
    // p_r in table2.csv: Σ realised / Σ predicted of the stage-1 runs.
    for row in csv_rows(&dir.join("table2.csv")) {
        let omega: f64 = row["omega"].parse().unwrap();
        let (mut p, mut q) = (0.0, 0.0);
        for r in runs
            .iter()
            .filter(|r| r["stage"] == 1 && close(r["omega"].as_f64().unwrap(), omega))
        {
            p += r["metrics"]["rank_realized"][0].as_f64().unwrap();
            q += r["metrics"]["rank_predicted"][0].as_f64().unwrap();
        }
        match row["p1"].parse::<f64>() {
            Ok(p1) => assert!(close(p1, p / q)),
            Err(_) => assert_eq!(q, 0.0),
        }
    }
}

/// Per (policy, ω): the metric of each simulation's run, by sim.
fn per_sim(runs: &[Value], policy: &str, omega: f64, metric: &str) -> BTreeMap<u64, f64> {
    runs.iter()
        .filter(|r| {
            r["stage"] == 2
                && r["policy"].as_str() == Some(policy)
                && close(r["omega"].as_f64().unwrap(), omega)
        })
        .map(|r| {
            (
                r["sim"].as_u64().unwrap(),
                r["metrics"][metric].as_f64().unwrap(),
            )
        })
        .collect()
}

#[test]
fn premise_tables_agree_with_the_runs() {
    let dir = reference();
    let runs = runs(dir);
    let stage1: Vec<&Value> = runs.iter().filter(|r| r["stage"] == 1).collect();
    let count = |r: &Value, field: &str, i: usize| -> u64 {
        r["metrics"]["premise"][field][i].as_u64().unwrap_or(0)
    };
    for row in csv_rows(&dir.join("stage1-ttc.csv")) {
        let omega: f64 = row["omega"].parse().unwrap();
        let from: u32 = row["ttc_from"].parse().unwrap();
        let bin = from.next_power_of_two().trailing_zeros() as usize;
        let mine: Vec<&&Value> = stage1
            .iter()
            .filter(|r| r["omega"].as_f64() == Some(omega))
            .collect();
        let predicted: u64 = mine.iter().map(|r| count(r, "ttc_predicted", bin)).sum();
        let realized: u64 = mine.iter().map(|r| count(r, "ttc_realized", bin)).sum();
        assert_eq!(row["predicted"], predicted.to_string(), "{row:?}");
        assert_eq!(row["realized"], realized.to_string(), "{row:?}");
        // The next move's collision always happens; on a still map every one does.
        if from == 1 || omega == 0.0 {
            assert_eq!(predicted, realized, "{row:?}");
        }
        if let (Ok(p), Ok(lo), Ok(hi)) = (
            row["share"].parse::<f64>(),
            row["share_lo"].parse::<f64>(),
            row["share_hi"].parse::<f64>(),
        ) {
            assert!(lo <= p + 1e-12 && p <= hi + 1e-12, "{row:?}");
        }
    }
    // Every prediction once per view: by τ, by count and rank, and by rank alone.
    for r in &stage1 {
        let ranked: u64 = (0..8)
            .map(|i| r["metrics"]["rank_predicted"][i].as_u64().unwrap())
            .sum();
        let by_ttc: u64 = (0..9).map(|b| count(r, "ttc_predicted", b)).sum();
        assert_eq!(by_ttc, ranked);
    }
    let crowd = csv_rows(&dir.join("stage1-crowding.csv"));
    for row in &crowd {
        let (k, rank): (u32, u32) = (row["count"].parse().unwrap(), row["rank"].parse().unwrap());
        assert!((1..=k).contains(&rank), "{row:?}");
    }
    // The derived window: the rule applied to the table's own lower bounds, then made
    // non-increasing in ω.
    let ttc = csv_rows(&dir.join("stage1-ttc.csv"));
    let mut last = u32::MAX;
    for row in csv_rows(&dir.join("stage1-window.csv")) {
        let bins: Vec<&BTreeMap<String, String>> =
            ttc.iter().filter(|t| t["omega"] == row["omega"]).collect();
        let mut window = 0;
        for t in &bins {
            let Ok(to) = t["ttc_to"].parse::<u32>() else {
                break;
            };
            if to > 32 {
                break;
            }
            if t["predicted"] != "0" && t["share_lo"].parse::<f64>().unwrap() < 0.5 {
                break;
            }
            window = to;
        }
        let none = bins.iter().all(|t| t["predicted"] == "0");
        let window = if none { 32 } else { window.max(1) }.min(last);
        assert_eq!(row["window_derived"], window.to_string(), "{row:?}");
        last = window;
    }
}

#[test]
fn paired_tables_agree_with_the_runs() {
    let dir = reference();
    let runs = runs(dir);
    let rates = [0.0, 5.0, 30.0];
    // stage2-paired.csv: the mean of the per-simulation differences against none.
    for row in csv_rows(&dir.join("stage2-paired.csv")) {
        let omega: f64 = row["omega"].parse().unwrap();
        for metric in ["cs", "safety_waits", "sum_of_costs"] {
            let none = per_sim(&runs, "none", omega, metric);
            let mine = per_sim(&runs, &row["policy"], omega, metric);
            let diffs: Vec<f64> = mine.iter().map(|(s, v)| v - none[s]).collect();
            let got: f64 = row[&format!("{metric}_diff_mean")].parse().unwrap();
            assert!(close(got, mean(&diffs)), "{metric} {row:?}");
        }
    }
    // reductions.csv: the ratio of totals from the runs, inside its paired interval.
    for row in csv_rows(&dir.join("reductions.csv")) {
        let in_band = |w: f64| match row["band"].as_str() {
            "all" => true,
            "low" => w < 5.0,
            _ => w >= 5.0,
        };
        let total = |policy: &str| -> f64 {
            rates
                .iter()
                .filter(|&&w| in_band(w))
                .map(|&w| {
                    per_sim(&runs, policy, w, &row["metric"])
                        .values()
                        .sum::<f64>()
                })
                .sum()
        };
        let (none, mine) = (total("none"), total(&row["policy"]));
        let ratio: Result<f64, _> = row["ratio_of_totals"].parse();
        if mine > 0.0 {
            assert!(close(ratio.clone().unwrap(), none / mine), "{row:?}");
        }
        if let (Ok(r), Ok(lo), Ok(hi)) = (
            ratio,
            row["ratio_lo"].parse::<f64>(),
            row["ratio_hi"].parse::<f64>(),
        ) {
            assert!(lo <= r + 1e-12 && r <= hi + 1e-12, "{row:?}");
        }
        assert_eq!(row["sims"], "3");
    }
    // The rule both never overdraws a slot; its own runs of fixed:1@either are the loose rule's.
    for row in csv_rows(&dir.join("stage2.csv")) {
        if row["policy"] != "fixed:1@either" {
            assert_eq!(row["overdrawn_mean"], "0", "{row:?}");
        }
    }
    // The derived table never grows with ω; the empirical table chose one of the fixed ranges.
    let table2 = csv_rows(&dir.join("table2.csv"));
    let derived: Vec<u32> = table2
        .iter()
        .map(|r| r["rho_derived"].parse().unwrap())
        .collect();
    assert!(derived.windows(2).all(|w| w[0] >= w[1]), "{derived:?}");
    for row in &table2 {
        assert!(
            ["1", "2"].contains(&row["rho_empirical"].as_str()),
            "{row:?}"
        );
        for k in 1..=5 {
            if let (Ok(p), Ok(lo), Ok(hi)) = (
                row[&format!("p{k}")].parse::<f64>(),
                row[&format!("p{k}_lo")].parse::<f64>(),
                row[&format!("p{k}_hi")].parse::<f64>(),
            ) {
                assert!(lo <= p && p <= hi, "{row:?}");
            }
        }
    }
    let chosen: Vec<_> = csv_rows(&dir.join("empirical.csv"))
        .into_iter()
        .filter(|r| r["chosen"] == "true")
        .map(|r| r["rho"].clone())
        .collect();
    let from_table: Vec<_> = table2.iter().map(|r| r["rho_empirical"].clone()).collect();
    assert_eq!(chosen, from_table);
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 5 s unoptimised")]
fn the_ablation_reruns_the_study_once_per_choice() {
    let dir = scratch("ablation");
    let out = rhoplan()
        .args([
            "paper",
            "--rates",
            "0,5",
            "--sims",
            "2",
            "--steps",
            "20",
            "--robots",
            "6",
            "--size",
            "16x16",
            "--policies",
            "none,fixed:1",
            "--ablation",
            "--quiet",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows = csv_rows(&dir.join("ablation.csv"));
    let names: Vec<&str> = rows.iter().map(|r| r["variant"].as_str()).collect();
    assert_eq!(
        names,
        [
            "study",
            "rule-either",
            "partner-slots-freed",
            "robots-30",
            "robots-40",
            "change-teleport",
            "change-mixed",
            "yield-priority",
            "area-radius-2"
        ]
    );
    for name in &names[1..] {
        let sub = dir.join("ablation").join(name);
        assert!(sub.join("report.md").is_file(), "{name}");
        let study: Value =
            serde_json::from_str(&fs::read_to_string(sub.join("study.json")).unwrap()).unwrap();
        assert_eq!(study["study"]["sims"], 2, "{name}: the same simulations");
    }
    let variant = |name: &str| {
        let s: Value = serde_json::from_str(
            &fs::read_to_string(dir.join("ablation").join(name).join("study.json")).unwrap(),
        )
        .unwrap();
        s["study"].clone()
    };
    assert_eq!(variant("rule-either")["range_rule"], "either");
    assert_eq!(variant("robots-40")["robots"], 40);
    assert_eq!(
        variant("change-teleport")["model"]["change_mode"],
        "teleport"
    );
    // The study's own row is the study's own factor.
    let study_row = &rows[0];
    let reduction = csv_rows(&dir.join("reductions.csv"))
        .into_iter()
        .find(|r| r["policy"] == "fixed:1" && r["metric"] == "cs" && r["band"] == "all")
        .unwrap();
    assert_eq!(study_row["fixed:1_all"], reduction["ratio_of_totals"]);
    assert_short_numbers(&dir);
    let report = fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        report.contains("| rule-either |"),
        "the report has the ablation table"
    );
    assert!(report.contains("Which choice accounts for each gap"));
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 2 s unoptimised")]
fn thread_counts_give_identical_files() {
    let dir = scratch("one-thread");
    let out = study(&dir, &["--threads", "1"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_same(reference(), &dir);
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 2 s unoptimised")]
fn merged_shards_equal_the_whole_study() {
    let (a, b, merged) = (scratch("shard-1"), scratch("shard-2"), scratch("merged"));
    for (dir, shard) in [(&a, "1/2"), (&b, "2/2")] {
        let out = study(dir, &["--shard", shard]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            !dir.join("stage2.csv").exists(),
            "a shard writes no aggregate"
        );
        assert!(
            runs(dir)
                .iter()
                .all(|r| r["policy"] != "adaptive-derived" && r["policy"] != "adaptive-empirical"),
            "the runs that wait for a table of other runs are left to the merge"
        );
    }
    let (na, nb) = (runs(&a).len(), runs(&b).len());
    assert_eq!(
        na + nb,
        9 + 3 * 5 * 3,
        "the shards split every run but the derived and empirical tables' ones"
    );
    assert!(na.abs_diff(nb) <= 1);
    // Merging one shard alone is refused: runs are missing.
    let out = rhoplan()
        .arg("merge")
        .arg(&a)
        .arg("--out")
        .arg(&merged)
        .arg("-q")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing"));
    let out = rhoplan()
        .arg("merge")
        .arg(&b)
        .arg(&a)
        .arg("--out")
        .arg(&merged)
        .arg("-q")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_same(reference(), &merged);
}

#[test]
fn merge_refuses_missing_and_mismatched_folders() {
    let out = rhoplan()
        .args(["merge", "/no/such/shard", "--out"])
        .arg(scratch("merge-missing"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no such folder"));
    // A folder of another study (other seed).
    let other = scratch("other-study");
    let flags: Vec<&str> = STUDY.iter().copied().take(12).collect();
    let run = rhoplan()
        .arg("paper")
        .args(&flags)
        .args(["--seed", "8", "--shard", "1/1", "-q", "--out"])
        .arg(&other)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let out = rhoplan()
        .arg("merge")
        .arg(reference())
        .arg(&other)
        .arg("--out")
        .arg(scratch("merge-mismatch"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("different studies") && err.contains("seed"),
        "{err}"
    );
    // A folder that is not a study.
    let empty = scratch("not-a-study");
    let out = rhoplan()
        .arg("merge")
        .arg(&empty)
        .arg("--out")
        .arg(scratch("merge-empty"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("study.json"));
}

/// Copy a folder's study.json and runs.jsonl (nothing else) to a new folder.
fn copy_logs(from: &Path, to: &Path) {
    for name in ["study.json", "runs.jsonl", "timings.jsonl"] {
        fs::copy(from.join(name), to.join(name)).unwrap();
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
fn a_torn_runs_file_resumes_to_the_same_files() {
    let dir = scratch("torn");
    copy_logs(reference(), &dir);
    // Cut runs.jsonl in the middle of a line, as a kill while writing would; keep the lines in
    // an order other than the canonical one, as parallel workers write them.
    let text = fs::read_to_string(dir.join("runs.jsonl")).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines.reverse();
    let kept = lines.len() / 2;
    let mut torn = lines[..kept].join("\n");
    torn.push('\n');
    torn.push_str(&lines[kept][..lines[kept].len() / 2]);
    fs::write(dir.join("runs.jsonl"), torn).unwrap();
    let out = study(&dir, &["--resume"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_same(reference(), &dir);
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
fn a_run_whose_timing_line_was_lost_runs_again_on_resume() {
    let dir = scratch("lost-timings");
    copy_logs(reference(), &dir);
    // A kill between a run's line in runs.jsonl and its line in timings.jsonl: drop a third of
    // the timing lines.
    let text = fs::read_to_string(dir.join("timings.jsonl")).unwrap();
    let kept: Vec<&str> = text
        .lines()
        .enumerate()
        .filter(|(i, _)| i % 3 != 0)
        .map(|(_, l)| l)
        .collect();
    fs::write(dir.join("timings.jsonl"), kept.join("\n") + "\n").unwrap();
    let out = study(&dir, &["--resume"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_same(reference(), &dir);
    let timings = fs::read_to_string(dir.join("timings.jsonl")).unwrap();
    assert_eq!(
        timings.lines().count(),
        runs(&dir).len(),
        "a timing line for every run"
    );
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 2 s unoptimised")]
fn a_stopped_study_resumes_to_the_same_files() {
    let dir = scratch("stopped");
    let out = study(&dir, &["--stop-after", "12", "--threads", "2"]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "a stopped study is not a success"
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("--resume"));
    let done = runs(&dir).len();
    assert!(
        (12..45).contains(&done),
        "{done} runs written before the stop"
    );
    assert!(
        !dir.join("stage2.csv").exists(),
        "no aggregate of a partial study"
    );
    // Stop again in stage 2, then finish.
    let out = study(&dir, &["--resume", "--stop-after", "20"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(runs(&dir).len() >= done + 20);
    let out = study(&dir, &["--resume"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_same(reference(), &dir);
    // Resuming a finished study runs nothing and changes nothing.
    let out = study(&dir, &["--resume"]);
    assert!(out.status.success());
    assert_same(reference(), &dir);
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
fn resume_removes_the_temporary_files_a_killed_study_left() {
    let dir = scratch("stale");
    copy_logs(reference(), &dir);
    // A study killed while writing runs.jsonl and report.md left their temporary files (the
    // process id 4294967295 runs nowhere); beside them, files that are not its own.
    let stale = [
        ".rhoplan-tmp-runs.jsonl-4294967295-a1B2c3",
        ".rhoplan-tmp-report.md-4294967295-Zz9Zz9",
    ];
    let foreign = [
        ".rhoplan-tmp-notes.txt-4294967295-a1B2c3",
        "notes.txt",
        ".rhoplan-tmp-report.md-4294967295-short",
    ];
    for name in stale.iter().chain(&foreign) {
        fs::write(dir.join(name), "partial").unwrap();
    }
    let out = study(&dir, &["--resume"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for name in stale {
        assert!(!dir.join(name).exists(), "{name} left");
    }
    for name in foreign {
        assert!(dir.join(name).exists(), "{name} removed");
        fs::remove_file(dir.join(name)).unwrap();
    }
    assert_same(reference(), &dir);
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
fn resume_refuses_another_study_and_a_fresh_run_replaces() {
    let dir = scratch("replace");
    copy_logs(reference(), &dir);
    let out = study(&dir, &["--resume", "--theta", "0.7"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("different study") && err.contains("theta"),
        "{err}"
    );
    // Without --resume the folder's runs are replaced, not appended to.
    let out = study(&dir, &[]);
    assert!(out.status.success());
    assert_same(reference(), &dir);
}

#[test]
fn bad_flags_are_input_errors() {
    let cases: [(&[&str], &str); 10] = [
        (&["--sims", "0"], "simulations"),
        (&["--rates", "0,-1"], "-1"),
        (&["--rates", "5,101"], "101"),
        (&["--rates", "5,x"], "'x'"),
        (&["--rates", "5,5"], "twice"),
        (&["--shard", "3/2"], "3/2"),
        (&["--theta", "0"], "θ"),
        (&["--theta", "1.5"], "θ"),
        (&["--policies", "none,lazy"], "lazy"),
        (&["--robots", "0"], "robots"),
    ];
    let out_dir = scratch("bad-flags");
    for (flags, needle) in cases {
        assert_refused(flags, &out_dir, needle);
    }
    // Too many robots for the map: an input error too.
    let out = rhoplan()
        .args([
            "paper", "--size", "4x4", "--robots", "30", "--sims", "1", "--rates", "0", "--steps",
            "5", "-q", "--out",
        ])
        .arg(&out_dir)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

// ---------------------------------------------------------------------------------------------
// The study on a given map: --map, --scen, --scen-rows, --dynamic-share
// ---------------------------------------------------------------------------------------------

/// A test data map (absolute path, so that a merge from any folder finds it).
fn data(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/maps")
        .join(name)
        .display()
        .to_string()
}

/// A tiny study on random-32-32-10 with its scenario file at `rates`, and extra flags.
fn map_study(out: &Path, rates: &str, extra: &[&str]) -> std::process::Output {
    rhoplan()
        .arg("paper")
        .args([
            "--rates", rates, "--sims", "2", "--steps", "25", "--robots", "8",
        ])
        .args([
            "--policies",
            "none,fixed:1,adaptive-derived",
            "--dynamic-share",
            "30",
        ])
        .args(["--map", &data("random-32-32-10.map")])
        .args(["--scen", &data("random-32-32-10-random-1.scen")])
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .args(extra)
        .output()
        .expect("rhoplan runs")
}

fn assert_success(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_study_on_a_movingai_map_and_scenario_is_complete_safe_and_deterministic() {
    let (one, two) = (scratch("map-threads-1"), scratch("map-threads-2"));
    assert_success(&map_study(&one, "0,10", &["--threads", "1"]));
    assert_success(&map_study(&two, "0,10", &["--threads", "2"]));
    assert_same(&one, &two);
    for name in FILES {
        assert!(one.join(name).is_file(), "{name} is written");
    }
    let study: Value =
        serde_json::from_str(&fs::read_to_string(one.join("study.json")).unwrap()).unwrap();
    let s = &study["study"];
    assert_eq!(
        (s["width"].as_u64(), s["height"].as_u64()),
        (Some(32), Some(32))
    );
    assert_eq!(
        s["map"]["obstacles"], 102,
        "random-32-32-10 has 102 obstacles"
    );
    assert_eq!(s["map"]["dynamic_share"], 30.0);
    assert_eq!(s["map"]["scen_rows"], "blocks");
    assert_eq!(s["map"]["scen_len"], 461);
    let runs = runs(&one);
    assert_eq!(runs.len(), 2 * 2 + 2 * 3 * 2);
    for r in &runs {
        assert_eq!(r["metrics"]["robots"], 8);
        if r["stage"] == 2 {
            assert_eq!(r["metrics"]["executed_collisions"], 0, "{r}");
        }
    }
    assert_eq!(csv_rows(&one.join("stage2.csv")).len(), 2 * 3);
    let report = fs::read_to_string(one.join("report.md")).unwrap();
    for needle in [
        "random-32-32-10.map",
        "random-32-32-10-random-1.scen",
        "102 obstacles",
        "30 % of the map's obstacles (31)",
        "simulation s takes rows",
    ] {
        assert!(report.contains(needle), "report.md says {needle:?}");
    }
}

#[test]
fn a_map_study_with_the_first_rows_gives_every_simulation_the_same_instance() {
    // At ω = 0 nothing moves, so with the same rows every simulation is the same run; with
    // blocks of rows they are different instances.
    let metrics_by_sim = |rows: &str| {
        let dir = scratch(&format!("map-rows-{rows}"));
        assert_success(&map_study(&dir, "0", &["--scen-rows", rows]));
        runs(&dir)
            .into_iter()
            .filter(|r| r["stage"] == 2 && r["policy"] == "none")
            .map(|r| r["metrics"].clone())
            .collect::<Vec<_>>()
    };
    let first = metrics_by_sim("first");
    assert_eq!(first.len(), 2);
    assert_eq!(first[0], first[1]);
    let blocks = metrics_by_sim("blocks");
    assert_ne!(blocks[0]["sum_of_costs"], blocks[1]["sum_of_costs"]);
}

#[test]
fn a_map_without_scenario_draws_robots_per_run_and_merges_like_the_whole_study() {
    let flags = [
        "--rates",
        "0,20",
        "--sims",
        "2",
        "--steps",
        "20",
        "--robots",
        "6",
        "--policies",
        "none,adaptive-derived",
        "-q",
    ];
    let map = scratch("map-merge-input").join("room.map");
    fs::copy(data("room-64-64-8.map"), &map).unwrap();
    let map = map.display().to_string();
    let whole = scratch("map-whole");
    let paper_at = |share: &str, out: &Path, extra: &[&str]| {
        rhoplan()
            .arg("paper")
            .args(flags)
            .args(["--map", &map, "--dynamic-share", share])
            .arg("--out")
            .arg(out)
            .args(extra)
            .output()
            .unwrap()
    };
    let paper = |out: &Path, extra: &[&str]| paper_at("10", out, extra);
    assert_success(&paper(&whole, &[]));
    let report = fs::read_to_string(whole.join("report.md")).unwrap();
    assert!(report.contains("room.map"), "report.md names the map");
    assert!(report.contains("drawn per run"), "{report}");
    let (a, b, merged) = (
        scratch("map-shard-1"),
        scratch("map-shard-2"),
        scratch("map-merged"),
    );
    assert_success(&paper(&a, &["--shard", "1/2"]));
    assert_success(&paper(&b, &["--shard", "2/2"]));
    let merge = || {
        rhoplan()
            .arg("merge")
            .arg(&a)
            .arg(&b)
            .arg("--out")
            .arg(&merged)
            .arg("-q")
            .output()
            .unwrap()
    };
    assert_success(&merge());
    assert_same(&whole, &merged);
    // The merge reads the map again (its path in study.json): a changed map is refused.
    let text = fs::read_to_string(&map).unwrap();
    fs::write(&map, text.replacen('.', "@", 1)).unwrap();
    let out = merge();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not the map the study was run on"), "{err}");
    // A resume with another dynamic share is another study.
    let out = paper_at("20", &whole, &["--resume"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("different study") && err.contains("map"),
        "{err}"
    );
}

/// `--visibility` and `--communication` rerun the study under those limits: the settings go
/// into study.json and the report, stage2.csv gains the surprises, and the default study's
/// files do not hold any of it.
#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 2 s unoptimised")]
fn a_limited_study_records_its_radii_and_surprises() {
    let dir = scratch("limited");
    let out = dir.join("limited");
    let o = study(&out, &["--visibility", "0.5", "--communication", "3"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let settings: Value =
        serde_json::from_slice(&fs::read(out.join("study.json")).unwrap()).unwrap();
    assert_eq!(settings["study"]["visibility"], 0.5);
    assert_eq!(settings["study"]["communication"], 3.0);
    let rows = csv_rows(&out.join("stage2.csv"));
    let surprises: f64 = rows
        .iter()
        .map(|r| r["surprises_mean"].parse::<f64>().unwrap())
        .sum();
    assert!(
        surprises > 0.0,
        "robots that see only their cell run into obstacles"
    );
    let from_runs: u64 = runs(&out)
        .iter()
        .filter(|r| r["stage"] == 2)
        .map(|r| r["metrics"]["surprises"].as_u64().unwrap_or(0))
        .sum();
    assert!(from_runs > 0);
    assert!(fs::read_to_string(out.join("report.md"))
        .unwrap()
        .contains("| visibility radius | 0.5 cells | 80 |"));
    let reference = reference();
    let plain = fs::read_to_string(reference.join("study.json")).unwrap();
    assert!(!plain.contains("visibility"));
    assert!(!fs::read_to_string(reference.join("stage2.csv"))
        .unwrap()
        .contains("surprises"));
    assert!(!fs::read_to_string(reference.join("runs.jsonl"))
        .unwrap()
        .contains("surprises"));
}

/// `--radius-sweep` runs the study once per radius, each a complete folder, and writes the
/// sweep's table and figure, whose numbers agree with the folders' runs.
#[test]
fn the_radius_sweep_writes_a_folder_per_radius_a_table_and_a_figure() {
    let dir = scratch("sweep");
    let out = dir.join("sweep");
    let o = rhoplan()
        .args(["paper", "--rates", "0,20", "--sims", "2", "--steps", "30"])
        .args([
            "--robots",
            "8",
            "--size",
            "16x16",
            "--policies",
            "none,adaptive",
        ])
        .args(["--radius-sweep", "global,0,2", "--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for r in ["radius-0", "radius-2", "radius-global"] {
        for f in FILES {
            assert!(out.join(r).join(f).is_file(), "{r}/{f}");
        }
    }
    for f in ["radius-sweep.csv", "radius-sweep.svg", "radius-sweep.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    assert_short_numbers(&out);
    let rows = csv_rows(&out.join("radius-sweep.csv"));
    let order: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| (r["radius"].as_str(), r["policy"].as_str()))
        .collect();
    assert_eq!(
        order,
        vec![
            ("0", "none"),
            ("0", "adaptive"),
            ("2", "none"),
            ("2", "adaptive"),
            ("global", "none"),
            ("global", "adaptive")
        ]
    );
    for row in &rows {
        let folder = out.join(format!("radius-{}", row["radius"]));
        let policy = if row["policy"] == "none" { 0 } else { 1 };
        let metrics: Vec<Value> = runs(&folder)
            .into_iter()
            .filter(|r| r["stage"] == 2 && r["policy"] == row["policy"].as_str())
            .map(|r| r["metrics"].clone())
            .collect();
        assert_eq!(metrics.len(), 4, "2 rates × 2 sims (policy {policy})");
        for (column, key) in [
            ("cs_mean", "cs"),
            ("safety_waits_mean", "safety_waits"),
            ("surprises_mean", "surprises"),
        ] {
            let values: Vec<f64> = metrics
                .iter()
                .map(|m| m[key].as_u64().unwrap_or(0) as f64)
                .collect();
            let got: f64 = row[column].parse().unwrap();
            assert!(close(got, mean(&values)), "{column} of {row:?}");
        }
        assert_eq!(row["visibility"], row["radius"]);
    }
    let surprises = |r: &str| -> f64 {
        rows.iter()
            .filter(|x| x["radius"] == r)
            .map(|x| x["surprises_mean"].parse::<f64>().unwrap())
            .sum()
    };
    assert!(surprises("0") > 0.0);
    assert_eq!(surprises("global"), 0.0);
    let svg = fs::read_to_string(out.join("radius-sweep.svg")).unwrap();
    assert!(svg.contains("surprises per run") && svg.contains("safety waits per run"));
    // The global folder is the plain study: no radius in its settings.
    assert!(!fs::read_to_string(out.join("radius-global/study.json"))
        .unwrap()
        .contains("visibility"));
}

// ---------------------------------------------------------------------------------------------
// Motion layers side by side: --motions hold,pibt
// ---------------------------------------------------------------------------------------------

/// A small study under both motion layers (or, with `layers` empty, the same study under
/// `hold` alone).
fn motion_study(out: &Path, layers: &[&str], extra: &[&str]) -> std::process::Output {
    let mut cmd = rhoplan();
    cmd.arg("paper")
        .args([
            "--rates", "0,5,30", "--sims", "2", "--steps", "40", "--robots", "14",
        ])
        .args(["--size", "16x16", "--seed", "7"])
        .args(["--policies", "none,fixed:1,adaptive-empirical"])
        .arg("--out")
        .arg(out)
        .arg("--quiet");
    if !layers.is_empty() {
        cmd.arg("--motions").arg(layers.join(","));
    }
    cmd.args(extra).output().expect("rhoplan runs")
}

/// The uninterrupted study under both layers, made once.
fn motion_reference() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = shared("motions-reference");
        assert_success(&motion_study(&dir, &["hold", "pibt"], &["--threads", "2"]));
        dir
    })
}

#[test]
fn both_motion_layers_run_paired_and_are_set_side_by_side() {
    let dir = motion_reference();
    let all = runs(dir);
    let stage2: Vec<&Value> = all.iter().filter(|r| r["stage"] == 2).collect();
    assert_eq!(stage2.len(), 3 * 3 * 2 * 2, "every policy under each layer");
    assert!(all
        .iter()
        .filter(|r| r["stage"] == 1)
        .all(|r| r.get("motion").is_none()));
    for layer in ["hold", "pibt"] {
        assert_eq!(
            stage2.iter().filter(|r| r["motion"] == layer).count(),
            18,
            "{layer}"
        );
    }
    // Paired: a simulation has one seed under both layers.
    for r in &stage2 {
        let twin = stage2
            .iter()
            .find(|q| {
                q["policy"] == r["policy"]
                    && q["omega"] == r["omega"]
                    && q["sim"] == r["sim"]
                    && q["motion"] != r["motion"]
            })
            .expect("the other layer's run");
        assert_eq!(twin["seed"], r["seed"]);
    }
    let timings = fs::read_to_string(dir.join("timings.jsonl")).unwrap();
    assert_eq!(timings.lines().count(), all.len());
    assert_eq!(timings.matches("\"motion\":\"pibt\"").count(), 18);

    // motions.csv: a row per ω, policy and layer; one cell recomputed from runs.jsonl.
    let rows = csv_rows(&dir.join("motions.csv"));
    assert_eq!(rows.len(), 3 * 3 * 2);
    // hold diverts nobody; pibt's robots moved off their paths are counted apart.
    let diversions = |layer: &str| -> f64 {
        let layer_rows = rows.iter().filter(|r| r["motion"] == layer);
        layer_rows
            .map(|r| r["diversions_mean"].parse::<f64>().unwrap())
            .sum()
    };
    assert_eq!(diversions("hold"), 0.0);
    assert!(diversions("pibt") > 0.0);
    let metric = |r: &Value, m: &str| r["metrics"][m].as_f64().unwrap();
    let of = |layer: &str, omega: f64| -> Vec<&&Value> {
        let mut v: Vec<&&Value> = stage2
            .iter()
            .filter(|r| {
                r["policy"] == "fixed:1"
                    && r["motion"] == layer
                    && r["omega"].as_f64() == Some(omega)
            })
            .collect();
        v.sort_by_key(|r| r["sim"].as_u64());
        v
    };
    for omega in [5.0, 30.0] {
        let (hold, pibt) = (of("hold", omega), of("pibt", omega));
        let row = rows
            .iter()
            .find(|r| {
                r["policy"] == "fixed:1"
                    && r["motion"] == "pibt"
                    && r["omega"].parse::<f64>().unwrap() == omega
            })
            .unwrap();
        assert_eq!(row["runs"], "2");
        let cell = |name: &str| row[name].parse::<f64>().unwrap();
        let cs: Vec<f64> = pibt.iter().map(|r| metric(r, "cs")).collect();
        assert!(close(cell("cs_mean"), mean(&cs)), "{row:?}");
        let waits: Vec<f64> = pibt
            .iter()
            .zip(&hold)
            .map(|(p, h)| metric(p, "safety_waits") - metric(h, "safety_waits"))
            .collect();
        assert!(
            close(cell("safety_waits_diff_mean"), mean(&waits)),
            "{row:?}"
        );
        let costs: Vec<f64> = pibt
            .iter()
            .zip(&hold)
            .map(|(p, h)| metric(p, "sum_of_costs") - metric(h, "sum_of_costs"))
            .collect();
        assert!(
            close(cell("sum_of_costs_diff_mean"), mean(&costs)),
            "{row:?}"
        );
        let arrived = pibt
            .iter()
            .filter(|r| !r["metrics"]["makespan"].is_null())
            .count();
        assert_eq!(row["makespan_runs"], arrived.to_string());
    }
    // The first layer's rows have no difference; the report has the section.
    assert!(rows
        .iter()
        .filter(|r| r["motion"] == "hold")
        .all(|r| r["cs_diff_mean"].is_empty()));
    let report = fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        report.contains("## Motion layers side by side: `hold`, `pibt`"),
        "{report}"
    );
    assert!(report.contains("common random numbers"));
    // The collision line credits every layer, not the safety check alone.
    assert!(report.contains("0 in all"), "{report}");
    assert!(report.contains("under every motion layer"), "{report}");

    // The study's own tables are hold's: those of the same study without --motions.
    let single = scratch("motions-single");
    assert_success(&motion_study(&single, &[], &[]));
    assert!(!single.join("motions.csv").exists());
    for name in [
        "stage1.csv",
        "stage2.csv",
        "stage2-paired.csv",
        "reductions.csv",
        "empirical.csv",
        "table2.csv",
        "fig6.svg",
    ] {
        assert!(
            fs::read(dir.join(name)).unwrap() == fs::read(single.join(name)).unwrap(),
            "{name}"
        );
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 2 s unoptimised")]
fn a_motion_comparison_resumes_and_merges_to_the_same_files() {
    let dir = scratch("motions-stopped");
    let out = motion_study(
        &dir,
        &["hold", "pibt"],
        &["--stop-after", "20", "--threads", "2"],
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(runs(&dir).len() < 6 + 36);
    assert_success(&motion_study(&dir, &["hold", "pibt"], &["--resume"]));
    assert_same(motion_reference(), &dir);
    // Another list of layers is another study.
    let out = motion_study(&dir, &[], &["--resume"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("motions"));

    let (a, b, merged) = (
        scratch("motions-shard-1"),
        scratch("motions-shard-2"),
        scratch("motions-merged"),
    );
    assert_success(&motion_study(&a, &["hold", "pibt"], &["--shard", "1/2"]));
    assert_success(&motion_study(&b, &["hold", "pibt"], &["--shard", "2/2"]));
    let out = rhoplan()
        .arg("merge")
        .arg(&a)
        .arg(&b)
        .arg("--out")
        .arg(&merged)
        .arg("-q")
        .output()
        .unwrap();
    assert_success(&out);
    assert_same(motion_reference(), &merged);
}

#[test]
fn bad_motion_layers_are_input_errors() {
    let out_dir = scratch("motions-bad");
    let cases: [(&[&str], &str); 3] = [
        (
            &["--motions", "hold,push"],
            "unknown motion layer 'push' (expected hold, pibt, lacam or joint)",
        ),
        (
            &["--motions", "pibt,pibt"],
            "motion layer pibt is given twice",
        ),
        (
            &["--motions", "hold,pibt", "--motion", "pibt"],
            "cannot be used with",
        ),
    ];
    for (flags, needle) in cases {
        assert_refused(flags, &out_dir, needle);
    }
}

/// `rhoplan paper FLAGS --out DIR` exits 2 (an input error) with `needle` in its message.
fn assert_refused(flags: &[&str], out_dir: &std::path::Path, needle: &str) {
    let out = rhoplan()
        .arg("paper")
        .args(flags)
        .arg("--out")
        .arg(out_dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{flags:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(needle), "{flags:?}: {err}");
}

/// `--keep-connected` reaches every run: the study records it (study.json's model choices, the
/// report's setup table); the runs at ω = 0 are the reference's, and at ω > 0 some differ (the
/// obstacles go elsewhere) while no stage-2 run executes a collision.
#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 2 s unoptimised")]
fn keep_connected_reaches_every_run() {
    let dir = scratch("connected");
    let o = study(&dir, &["--keep-connected"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let settings: Value =
        serde_json::from_str(&fs::read_to_string(dir.join("study.json")).unwrap()).unwrap();
    assert_eq!(settings["study"]["model"]["keep_connected"], true);
    let report = fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.contains("(no change cuts the map apart)"));
    let key = |r: &Value| {
        (
            r["stage"].clone(),
            r["policy"].clone(),
            r["omega"].clone(),
            r["sim"].clone(),
        )
    };
    let reference: BTreeMap<String, Value> = runs(reference())
        .into_iter()
        .map(|r| (format!("{:?}", key(&r)), r["metrics"].clone()))
        .collect();
    let (mut same, mut differ) = (0, 0);
    for run in runs(&dir) {
        if run["stage"] == 2 {
            assert_eq!(run["metrics"]["executed_collisions"], 0, "{run}");
        }
        let before = &reference[&format!("{:?}", key(&run))];
        if run["omega"].as_f64() == Some(0.0) {
            assert_eq!(&run["metrics"], before, "ω = 0 changes no obstacle");
            same += 1;
        } else if &run["metrics"] != before {
            differ += 1;
        }
    }
    assert!(
        same > 0 && differ > 0,
        "{same} runs at ω = 0, {differ} changed"
    );
}
