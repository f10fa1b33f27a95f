#!/usr/bin/env python3
"""Run rhoplan's benchmarks and write BENCHMARKS.md from their results.

    python3 scripts/benchmarks.py run [NAME ...] [--maps DIR] [--peers DIR] [--python PY]
        [--pogema-benchmark DIR] [--lorr-archive DIR] [--lorr-2024 DIR]
    python3 scripts/benchmarks.py render
    python3 scripts/benchmarks.py list

`run` builds the release binaries, runs the named benchmarks (all by default; those that need
`--maps`, `--peers`, `--python`, `--pogema-benchmark`, `--lorr-archive` or `--lorr-2024` are
skipped without them), stores their figures with the
date, the commit and the machine in benchmarks/results.json (the others' figures stay), and
renders BENCHMARKS.md. `render` writes BENCHMARKS.md from the stored results alone. Every
section shows the commands that produced its figures. Wall times on a shared machine vary;
where two variants are compared they run alternately.
"""

import argparse
import csv
import datetime
import json
import os
import platform
import re
import statistics
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RESULTS = os.path.join(ROOT, "benchmarks", "results.json")
OUT = os.path.join(ROOT, "BENCHMARKS.md")
B = "target/release/rhoplan"
WH_MAP = "tests/data/large/warehouse-20-40-10-2-2.map"
WH_SCEN = "tests/data/large/warehouse-20-40-10-2-2-10000agents-1.scen"
R20 = "tests/data/maps/random-32-32-20.map"
R20_SCEN = "tests/data/maps/random-32-32-20-gen-1.scen"
WH1 = "tests/data/maps/warehouse-10-20-10-2-1.map"
WH1_SCEN = "tests/data/maps/warehouse-10-20-10-2-1-gen-1-500.scen"
MAZE = "tests/data/maps/maze-32-32-2.map"


def sh(cmd, env=None, cwd=ROOT):
    """Run `cmd` (a list) under /usr/bin/time; its stdout, stderr, wall s, CPU s, peak MB."""
    with tempfile.NamedTemporaryFile("r", suffix=".time") as t:
        full = ["/usr/bin/time", "-o", t.name, "-f", "%e %U %S %M"] + cmd
        e = dict(os.environ, **(env or {}))
        p = subprocess.run(full, cwd=cwd, env=e, capture_output=True, text=True)
        last = [l for l in open(t.name).read().split("\n") if l.strip()][-1].split()
    wall, user, system, kb = float(last[0]), float(last[1]), float(last[2]), int(last[3])
    return {
        "out": p.stdout,
        "err": p.stderr,
        "code": p.returncode,
        "wall": wall,
        "cpu": user + system,
        "mb": kb / 1024,
    }


def num(pattern, text, cast=float):
    m = re.search(pattern, text)
    if not m:
        raise RuntimeError(f"no {pattern!r} in:\n{text[-2000:]}")
    return cast(m.group(1).replace(",", ""))


def summary(out):
    """The figures of `rhoplan run`'s summary."""
    f = {}
    m = re.search(r"arrived (\d+)/(\d+) .*?makespan (.+?), sum of costs (\d+)", out)
    if m:
        f.update(arrived=int(m.group(1)), robots=int(m.group(2)), sum_of_costs=int(m.group(4)))
        f["makespan"] = int(m.group(3)) if m.group(3).isdigit() else None
    m = re.search(r"lifelong tasks: (\d+) finished in (\d+) steps, throughput ([\d.]+) per step"
                  r"; bound n / d̄ = ([\d.]+).*?(\d+) % of it", out)
    if m:
        f.update(tasks=int(m.group(1)), throughput=float(m.group(3)), bound=float(m.group(4)),
                 share=int(m.group(5)))
    f["executed_collisions"] = num(r"executed collisions (\d+)", out, int)
    return f


# ---- the benchmarks --------------------------------------------------------------------------


def bench_paper(ctx):
    runs = [sh([B, "paper", "--out", ctx.tmp("paper"), "-q"]) for _ in range(2)]
    return {"wall": [r["wall"] for r in runs], "cpu": [r["cpu"] for r in runs],
            "mb": max(r["mb"] for r in runs)}


LONG_TIER = ["--release", "--", "--include-ignored", "--skip", "ten_thousand_agents"]


def bench_tests(ctx):
    """A fresh clone: the first tier's build, its run, then the long tier (README, "Set-up")."""
    clone = ctx.tmp("clone")
    subprocess.run(["git", "clone", "-q", ROOT, clone], check=True)
    env = {"CARGO_TARGET_DIR": os.path.join(clone, "target")}
    out = {}
    for name, extra in (("build", ["--no-run"]), ("run", []), ("long", LONG_TIER)):
        r = sh(["cargo", "test", "--workspace", "-q"] + extra, cwd=clone, env=env)
        text = r["out"] + r["err"]
        out[name] = {"wall": r["wall"], "cpu": r["cpu"], "ok": r["code"] == 0,
                     "passed": sum(int(n) for n in re.findall(r"ok\. (\d+) passed", text)),
                     "ignored": sum(int(n) for n in re.findall(r"(\d+) ignored", text))}
    return out


def bench_search(ctx):
    r = sh(["cargo", "bench", "-q", "-p", "rhoplan-bench", "--bench", "search", "--", "--noplot"])
    rows = {}
    for name, mid, unit in re.findall(
            r"search/(\S+)\s+time:\s+\[\S+ \S+ (\S+) (\S+) \S+ \S+\]", r["out"]):
        scale = {"ns": 1e-3, "µs": 1.0, "us": 1.0, "ms": 1e3, "s": 1e6}[unit]
        rows[name] = float(mid) * scale
    return {"us": rows}


def bench_large(ctx):
    joint, lacam, last = [], [], {}
    for _ in range(3):
        for layer, into in (([], joint), (["lacam"], lacam)):
            r = sh(["target/release/large", "1000", "256", "50", "scale", "repair"] + layer,
                   env={"RAYON_NUM_THREADS": "1"})
            into.append(num(r"step median ([\d.]+) ms", r["out"]))
            if not layer:
                last = {"mb": num(r"VmHWM\) (\d+) kB", r["out"], int) / 1024,
                        "repairs": num(r"joint repairs (\d+)", r["out"], int),
                        "rejoined": num(r"rejoining an old path (\d+)", r["out"], int),
                        "collisions": num(r"executed collisions (\d+)", r["out"], int)}
    return dict(last, joint=joint, lacam=lacam)


def bench_solve(ctx):
    out = {}
    for name, args in (("r20-200", [R20, R20_SCEN, "-N", "200"]), ("r20-all", [R20, R20_SCEN]),
                       ("wh-10000", [WH_MAP, WH_SCEN])):
        r = sh([B, "solve"] + args + ["-o", ctx.tmp(name + ".txt")])
        t = r["out"]
        out[name] = {
            "solved": "solved yes" in t, "wall": r["wall"], "mb": r["mb"],
            "soc": num(r"sum of costs (\d+)", t, int), "soc_lb": num(r"lower bound (\d+)", t, int),
            "makespan": num(r"makespan (\d+)", t, int),
            "makespan_lb": num(r"makespan \d+ \(lower bound (\d+)", t, int),
            "first": num(r"(?:first solution|first plan) in ([\d.]+) s", t),
        }
    return out


def bench_crowd10k(ctx):
    r = sh([B, "run", "--map", WH_MAP, "--scen", WH_SCEN, "--robots", "10000", "--steps", "1500",
            "--change-rate", "0", "--profile", "scale"])
    s = sh(["target/release/warehouse10k", "--profile-scale", "--change-rate", "0",
            "--dynamic-share", "0", "--steps", "700", "--out", ctx.tmp("wh10k")])
    t = s["out"]
    return dict(summary(r["out"]), wall=r["wall"], mb=r["mb"],
                step_median_ms=num(r"step median ([\d.]+) ms", t),
                steps_per_s=num(r"= ([\d.]+) steps/s", t), setup_s=num(r"setup ([\d.]+) s", t),
                valid="trace validator: valid" in t)


def bench_maze(ctx):
    scen = ctx.tmp("maze.scen")
    with open(scen, "w") as f:
        subprocess.run([sys.executable, "scripts/gen-scen.py", MAZE, "250", "1"], cwd=ROOT,
                       stdout=f, check=True)
    out = {}
    for n in (150, 200, 250):
        r = sh([B, "run", "--map", MAZE, "--scen", scen, "--robots", str(n), "--change-rate", "0",
                "--profile", "scale", "--steps", "1000"])
        out[str(n)] = dict(summary(r["out"]), wall=r["wall"], mb=r["mb"])
    return out


def bench_changing(ctx):
    out = {}
    cases = [("random-32-32-20", R20, R20_SCEN, 200), ("warehouse-10-20-10-2-1", WH1, WH1_SCEN, 500)]
    if ctx.peers:
        cases.insert(1, ("room-64-64-8", "tests/data/maps/room-64-64-8.map",
                         os.path.join(ctx.peers, "room-64-64-8-gen-1.scen"), 200))
    for name, m, scen, n in cases:
        row = {}
        # ω = 0, ω = 1 %, and ω = 1 % waiting for moving obstacles (docs/model.md).
        for omega in ("0", "1", "1-wait"):
            extra = ["--dynamic-share", "30", "--keep-connected"] if omega != "0" else []
            if omega == "1-wait":
                extra.append("--wait-for-obstacles")
            trace = ctx.tmp(f"changing-{name}-{omega}.json")
            r = sh([B, "run", "--map", m, "--scen", scen, "--robots", str(n), "--steps", "1000",
                    "--change-rate", omega.split("-")[0], "--profile", "scale", "--trace", trace] + extra)
            row[omega] = dict(summary(r["out"]), wall=r["wall"])
            # What the map's changes alone cost: each robot alone, every change known ahead.
            v = sh([B, "validate", "--bound", trace])
            row[omega]["bound"] = num(r"sum of earliest arrivals (\d+)", v["out"], int)
            row[omega]["bound_run"] = num(r"the run's sum of costs (\d+)", v["out"], int)
        out[name] = row
    return out


def bench_peers(ctx):
    r = sh([sys.executable, "scripts/against-lacam3.py", "--peers", ctx.peers, "--maps", ctx.maps,
            "--max-robots", "1000"])
    m = re.search(r"geometric mean over (\d+): SoC ([\d.]+), makespan ([\d.]+)", r["out"])
    table = [l for l in r["out"].split("\n") if l.startswith("|")]
    return {"instances": int(m.group(1)), "soc": float(m.group(2)), "makespan": float(m.group(3)),
            "table": table}


LIFELONG_STEPS = 5000


def bench_lifelong(ctx):
    out = {}
    # The profile alone at three sizes, and the joint plan (--motion joint) at 1,000 beside it.
    for label, robots, extra in (("profile", 1000, []), ("profile", 4000, []),
                                 ("profile", 10000, []), ("joint", 1000, ["--motion", "joint"])):
        csv_path = ctx.tmp(f"lifelong-{label}-{robots}.csv")
        r = sh([B, "run", "--tasks", "lifelong", "--profile", "scale", "--map", WH_MAP, "--scen",
                WH_SCEN, "--robots", str(robots), "--change-rate", "0", "--steps", str(LIFELONG_STEPS),
                "--per-step", csv_path] + extra)
        done = [int(x["tasks_finished"]) for x in csv.DictReader(open(csv_path))]
        trend = sum(done[4000:]) / max(1, sum(done[1000:2000]))
        out[f"{label}-{robots}"] = dict(summary(r["out"]), wall=r["wall"], mb=r["mb"], trend=trend,
                                        robots=robots, label=label)
    return out


def bench_python(ctx):
    r = sh([ctx.python, "crates/rhoplan-py/bench/step_overhead.py", "100"],
           env={"RAYON_NUM_THREADS": "1"})
    rust = sh(["target/release/large", "1000", "256", "100", "bfs", "window:adaptive", "repair",
               "16", "bounded"], env={"RAYON_NUM_THREADS": "1"})
    return {"python_out": r["out"].strip().split("\n")[-3:],
            "rust_median_ms": num(r"step median ([\d.]+) ms", rust["out"])}


POGEMA_EVAL = ["--seeds", "100,101,102", "--density", "0.3", "--obs-radius", "5"]
#: The cases of each run: all planners but the peer on every size, the peer (slow: it plans
#: every agent again whenever a move is refused) beside the centralized policy on the small.
POGEMA_RUNS = [("20:16,20:48,40:64,40:128,80:128,80:256", "decentralized,centralized,astar"),
               ("20:16,20:48,40:64", "centralized,peer")]

#: The POGEMA benchmark's evaluation configs: every set of both problems (run whole unless
#: --pogema-sets names a limit).
POGEMA_SETS = [(name, problem) for problem in ("mapf", "lmapf") for name in (
    "01-random", "02-mazes", "03-warehouse", "04-movingai", "05-puzzles", "06-pathfinding")]


def bench_pogema(ctx):
    out = {}
    for mode in ("finish", "restart"):
        for i, (cases, planners) in enumerate(POGEMA_RUNS):
            r = sh([ctx.python, "crates/rhoplan-py/bench/pogema_eval.py", *POGEMA_EVAL,
                    "--cases", cases, "--planners", planners, "--modes", mode])
            if r["code"] != 0:
                sys.exit(f"pogema_eval.py failed:\n{r['err'][-2000:]}")
            out[f"{mode}-{i}"] = [l for l in r["out"].split("\n") if l.startswith((
                "|", "finish ", "restart ", "decentralized:", "centralized:"))]
            out[f"{mode}-{i}_wall"] = r["wall"]
    return out


def bench_pogema_benchmark(ctx):
    planners = ",".join(k for k, _ in POGEMA_POLICIES)
    # --pogema-sets runs some sets only: the others keep their stored rows (each row says
    # its commit and date).
    wanted = [(name, problem, 0) for name, problem in POGEMA_SETS]
    if ctx.pogema_sets:
        wanted = []
        for x in ctx.pogema_sets.split(","):
            name, problem, *limit = x.split(":")
            if (name, problem) not in POGEMA_SETS or len(limit) > 1 or (
                    limit and not limit[0].isdigit()):
                sys.exit(f"--pogema-sets: {x!r} is not SET:PROBLEM[:K] with SET:PROBLEM one of "
                         f"{', '.join(f'{n}:{p}' for n, p in POGEMA_SETS)}")
            wanted.append((name, problem, int(limit[0]) if limit else 0))
    ran = {}
    for name, problem, limit in wanted:
        r = sh([ctx.python, "crates/rhoplan-py/bench/pogema_benchmark.py", ctx.pogema_benchmark,
                "--sets", name, "--problem", problem, "--planners", planners,
                "--jobs", str(os.cpu_count() or 1), "--limit", str(limit)])
        if r["code"] != 0:
            sys.exit(f"pogema_benchmark.py failed:\n{r['err'][-2000:]}")
        ran[name, problem] = {"set": name, "problem": problem, "limit": limit, "wall": r["wall"],
                              "commit": ctx.commit, "date": ctx.date,
                              "lines": [l for l in r["out"].split("\n") if l.strip()]}
    # The stored rows as they are now (another run may have added some meanwhile).
    stored = read_results().get("pogema_benchmark", {})
    kept = {(r["set"], r["problem"]): r for r in stored.get("figures", [])}
    kept.update(ran)
    return [kept[k] for k in POGEMA_SETS if k in kept]


LORR_INSTANCES = ["MR23-I-04", "MR23-I-03", "MR23-I-05", "MR23-I-07", "MR23-I-08", "MR23-I-01",
                  "MR23-I-02", "MR23-I-06", "MR23-I-09", "MR23-I-10"]


def bench_lorr(ctx):
    """The archive's 2023 main round: each best-known solution rescored by `lorr check`, and
    rhoplan's own `lorr run` (checked the same way)."""
    import glob
    import statistics
    import zipfile
    root = ctx.lorr_archive
    readme = os.path.join(root, "..", "README.md")
    published = {}
    if not os.path.exists(readme):
        print(f"warning: no {readme}: the best-known figures are left out", file=sys.stderr)
    if os.path.exists(readme):
        for m in re.finditer(r"\|\s*(MR23-I-\d+)\s*\|\s*(\d+)\s*\|", open(readme).read()):
            published[m.group(1)] = int(m.group(2))
    out = {}
    for name in LORR_INSTANCES:
        problems = glob.glob(os.path.join(root, "*", name + ".json"))
        if not problems:
            continue
        problem, row = problems[0], {"published": published.get(name)}
        spec = json.load(open(problem))
        row["robots"] = spec.get("teamSize")
        zipped = os.path.join(root, "best_solutions", name + ".json.zip")
        try:
            with zipfile.ZipFile(zipped) as z:
                member = [n for n in z.namelist() if n.endswith(".json")][0]
                best = ctx.tmp(name + ".best.json")
                with open(best, "wb") as f:
                    f.write(z.read(member))
            r = sh([B, "lorr", "check", problem, best])
            row["best_replayed"] = num(r"numTaskFinished\s+\d+\s+(\d+)", r["out"], int)
            row["best_holds"] = "score holds" in r["out"]
        except (OSError, zipfile.BadZipFile, IndexError):
            row["best_replayed"] = None
        mine = ctx.tmp(name + ".out.json")
        r = sh([B, "lorr", "run", problem, "--out", mine])
        if "errands finished" not in r["out"]:
            continue
        row["errands"] = num(r"(\d+) errands finished", r["out"], int)
        row["steps"] = num(r"finished in (\d+) steps", r["out"], int)
        row["wall"], row["mb"] = r["wall"], r["mb"]
        times = json.load(open(mine))["plannerTimes"]
        row["step_median_ms"] = 1000 * statistics.median(times)
        row["step_max_ms"] = 1000 * max(times)
        c = sh([B, "lorr", "check", problem, mine])
        row["holds"] = "score holds" in c["out"]
        # The same layer with robots on the grid: what turning costs (not comparable).
        g = sh([B, "lorr", "run", problem, "--moves", "grid"])
        row["grid"] = num(r"(\d+) errands finished", g["out"], int)
        out[name] = row
    return out


LORR_2024 = ["RANDOM-01", "RANDOM-02", "RANDOM-03", "RANDOM-04", "RANDOM-05", "CITY-01", "CITY-02",
             "GAME", "SORTATION", "WAREHOUSE"]


def bench_lorr2024(ctx):
    """The archive's 2024 main round: each best-known solution replayed by `lorr check` (its
    score where the file keeps its schedule, else its moves), and rhoplan's own `lorr run` with
    its scheduler (checked the same way), with the planner's time per step."""
    import glob
    import statistics
    import zipfile
    root = ctx.lorr_2024
    readme = os.path.join(root, "..", "README.md")
    published = {}
    if not os.path.exists(readme):
        print(f"warning: no {readme}: the best-known figures are left out", file=sys.stderr)
    if os.path.exists(readme):
        for m in re.finditer(r"\|\s*MR24-([A-Z]+(?:-\d+)?)\s*\|\s*(\d+)\s*\|", open(readme).read()):
            published[m.group(1)] = int(m.group(2))
    out = {}
    for name in LORR_2024:
        problems = glob.glob(os.path.join(root, "*", name + ".json"))
        if not problems:
            continue
        problem, row = problems[0], {"published": published.get(name)}
        row["robots"] = json.load(open(problem)).get("teamSize")
        zipped = os.path.join(root, "best_solutions", "MR24-" + name + ".json.zip")
        row["best"] = "absent"
        try:
            with zipfile.ZipFile(zipped) as z:
                member = [n for n in z.namelist() if n.endswith(".json")][0]
                best = ctx.tmp(name + ".best.json")
                with open(best, "wb") as f:
                    f.write(z.read(member))
            r = sh([B, "lorr", "check", problem, best])
            if "score holds" in r["out"]:
                row["best"] = "{:,} (score holds)".format(
                    num(r"numTaskFinished\s+\d+\s+(\d+)", r["out"], int))
            elif "moves hold" in r["out"]:
                row["best"] = "moves hold (no schedule)"
            else:
                row["best"] = "does NOT hold"
        except (OSError, zipfile.BadZipFile, IndexError):
            pass
        mine = ctx.tmp(name + ".out.json")
        r = sh([B, "lorr", "run", problem, "--out", mine])
        if "tasks finished" not in r["out"]:
            continue
        row["tasks"] = num(r"(\d+) tasks finished", r["out"], int)
        row["errands"] = num(r"; (\d+) errands", r["out"], int)
        row["steps"] = num(r"finished in (\d+) steps", r["out"], int)
        row["wall"], row["mb"] = r["wall"], r["mb"]
        times = json.load(open(mine))["plannerTimes"]
        row["step_median_ms"] = 1000 * statistics.median(times)
        row["step_max_ms"] = 1000 * max(times)
        c = sh([B, "lorr", "check", problem, mine])
        row["holds"] = "score holds" in c["out"]
        # The one-step layer beside it (the window planner's starting point).
        p = sh([B, "lorr", "run", problem, "--planner", "pibt", "--out", ctx.tmp(name + ".pibt.json")])
        row["pibt_tasks"] = num(r"(\d+) tasks finished", p["out"], int)
        row["pibt_wall"] = p["wall"]
        out[name] = row
    return out


BENCHES = [
    ("paper", "The paper's whole study", bench_paper, []),
    ("tests", "The test suite", bench_tests, []),
    ("search", "Grid search against the `pathfinding` crate", bench_search, []),
    ("large", "The large step", bench_large, []),
    ("solve", "One-shot MAPF: `rhoplan solve`", bench_solve, []),
    ("crowd10k", "10,000 warehouse robots", bench_crowd10k, []),
    ("peers", "Against lacam3 on the peers' instances", bench_peers, ["peers", "maps"]),
    ("maze", "The dead ends of maze-32-32-2", bench_maze, []),
    ("changing", "A map that changes", bench_changing, []),
    ("lifelong", "Lifelong tasks", bench_lifelong, []),
    ("python", "Stepping from Python", bench_python, ["python"]),
    ("pogema", "POGEMA: rhoplan's policies beside BatchAStarAgent and a centralized peer",
     bench_pogema, ["python"]),
    ("pogema_benchmark", "POGEMA's own benchmark", bench_pogema_benchmark,
     ["python", "pogema_benchmark"]),
    ("lorr", "The League of Robot Runners' 2023 main round (robots that turn)", bench_lorr,
     ["lorr_archive"]),
    ("lorr2024", "The League of Robot Runners' 2024 main round (tasks scheduled by the planner)",
     bench_lorr2024, ["lorr_2024"]),
]


# ---- rendering -------------------------------------------------------------------------------


def fmt(x, d=1):
    return f"{x:,.{d}f}"


def rng(xs, d=1, unit=""):
    lo, hi = min(xs), max(xs)
    return f"{fmt(lo, d)}{unit}" if abs(hi - lo) < 10 ** -d else f"{fmt(lo, d)}–{fmt(hi, d)}{unit}"


def render_paper(f):
    return [
        "`/usr/bin/time target/release/rhoplan paper --out DIR -q` (Table I: 14 rates × 50",
        "simulations; stage 1, 700 runs; stage 2, 12 policies, 8,400 runs), run twice:",
        "",
        "| runs | wall | CPU (user + sys) | peak memory |",
        "|---:|---:|---:|---:|",
        f"| 9,100 | **{rng(f['wall'], 2, ' s')}** | {rng(f['cpu'], 1, ' s')} | {fmt(f['mb'], 0)} MB |",
        "",
        "The target is ≤ 10 s on the two cores. `--ablation` adds eight variants (not timed here).",
    ]


def render_tests(f):
    b, r, g = f["build"], f["run"], f["long"]
    ok = lambda x: "ok" if x["ok"] else "FAILED"
    return [
        "A fresh clone (an empty target directory; the crates already in cargo's cache), under",
        "`/usr/bin/time`: the first tier's build (`cargo test --workspace --no-run -q`), its run",
        "(`cargo test --workspace -q`; the doc-tests compile here) and then the long tier",
        "(`cargo test --workspace -q --release -- --include-ignored --skip ten_thousand_agents`):",
        "",
        "| step | wall | CPU (user + sys) | tests passed | ignored | result |",
        "|---|---:|---:|---:|---:|---|",
        f"| first tier, build | {fmt(b['wall'], 0)} s | {fmt(b['cpu'], 0)} s | | | {ok(b)} |",
        f"| first tier, run | {fmt(r['wall'], 0)} s | {fmt(r['cpu'], 0)} s | {r['passed']} | {r['ignored']} | "
        f"{ok(r)} |",
        f"| **first tier** (`cargo test --workspace`) | **{fmt(b['wall'] + r['wall'], 0)} s** | "
        f"**{fmt(b['cpu'] + r['cpu'], 0)} s** | {r['passed']} | {r['ignored']} | {ok(r)} |",
        f"| long tier | {fmt(g['wall'], 0)} s | {fmt(g['cpu'], 0)} s | {g['passed']} | | {ok(g)} |",
        "",
        f"The target is ≤ 200 s of CPU for the first tier: "
        f"{'met' if b['cpu'] + r['cpu'] <= 200 else 'not met'}. The first tier is unoptimised, runs",
        "a fixed eighth of each property's cases and skips the slowest tests; the long tier runs all,",
        "optimised, at full size. By hand: `cargo test --release --test commands large:: -- --ignored`",
        "(the full 10,000-agent harness, about 25 minutes).",
    ]


def render_search(f):
    us = f["us"]
    maps = sorted({k.split("/")[0] for k in us})
    t = lambda v: f"{v / 1000:.2f} ms" if v >= 1000 else f"{v:.0f} µs"
    rows = ["`cargo bench -p rhoplan-bench --bench search` (criterion; every query of the map's `.scen`,",
            "or 50 seeded pairs; each path checked against `pathfinding::bfs`'s length first). The",
            "hand-written searches stay because they win here:", "",
            "| map | rhoplan BFS | pathfinding BFS | ratio | rhoplan A* | pathfinding A* | ratio |",
            "|---|---:|---:|---:|---:|---:|---:|"]
    for m in maps:
        g = lambda k: us.get(f"{m}/{k}")
        if None in (g("rhoplan_bfs"), g("pathfinding_bfs"), g("rhoplan_astar"), g("pathfinding_astar")):
            continue
        rows.append(f"| {m} | {t(g('rhoplan_bfs'))} | {t(g('pathfinding_bfs'))} | "
                    f"{g('pathfinding_bfs') / g('rhoplan_bfs'):.0f}× | {t(g('rhoplan_astar'))} | "
                    f"{t(g('pathfinding_astar'))} | {g('pathfinding_astar') / g('rhoplan_astar'):.1f}× |")
    return rows


def render_large(f):
    return [
        "`RAYON_NUM_THREADS=1 target/release/large 1000 256 50 scale repair [lacam]`: 1,000 robots",
        "on 256×256, α = 25 %, every wall dynamic, ω = 1 %, one core; the profile's layer `joint`",
        "and the online layer `lacam` run alternately, three times each:",
        "",
        "| layer | step median per run | peak memory |",
        "|---|---|---:|",
        f"| joint (`--profile scale`) | **{', '.join(fmt(x, 2) for x in f['joint'])} ms** | "
        f"{fmt(f['mb'], 0)} MB |",
        f"| lacam | {', '.join(fmt(x, 2) for x in f['lacam'])} ms | |",
        "",
        f"The target is ≤ 5 ms. In 50 steps `joint` repairs {f['repairs']:,} plans, "
        f"{f['rejoined']:,} of them by rejoining the old path past the window; executed "
        f"collisions {f['collisions']}.",
    ]


def render_solve(f):
    rows = ["`/usr/bin/time target/release/rhoplan solve MAP SCEN [-N n]` (default time limit 60 s;",
            "the plan validated before it is written):", "",
            "| instance | solved | SoC (÷ lower bound) | makespan (÷ lower bound) | first plan | wall | peak memory |",
            "|---|---|---:|---:|---:|---:|---:|"]
    names = {"r20-200": "random-32-32-20, gen-1, `-N 200`", "r20-all": "random-32-32-20, gen-1, all 409",
             "wh-10000": "warehouse-20-40-10-2-2, 10000agents-1, all"}
    for k, label in names.items():
        if k not in f:
            continue
        s = f[k]
        rows.append(f"| {label} | {'yes' if s['solved'] else 'no'} | {s['soc']:,} "
                    f"({s['soc'] / s['soc_lb']:.3f}) | {s['makespan']} ({s['makespan'] / s['makespan_lb']:.3f}) "
                    f"| {fmt(s['first'], 2)} s | {fmt(s['wall'], 1)} s | {fmt(s['mb'], 0)} MB |")
    rows += ["", "lacam3 (60 s, the same cores) on random-32-32-20 with 200 agents: SoC 5,272, makespan 56."]
    return rows


def render_crowd10k(f):
    return [
        "The profile alone, ω = 0, on the 340×164 MovingAI warehouse:",
        "",
        "```sh",
        f"/usr/bin/time {B} run --map {WH_MAP} --scen {WH_SCEN} \\",
        "    --robots 10000 --steps 1500 --change-rate 0 --profile scale",
        "target/release/warehouse10k --profile-scale --change-rate 0 --dynamic-share 0 --steps 700 --out DIR",
        "```",
        "",
        "| arrived | SoC | makespan | wall | peak memory | step median (harness) | steps/s | trace |",
        "|---:|---:|---:|---:|---:|---:|---:|---|",
        f"| {f['arrived']:,}/{f['robots']:,} | {f['sum_of_costs']:,} | {f['makespan']} | **{fmt(f['wall'], 1)} s** "
        f"| {fmt(f['mb'], 0)} MB | {fmt(f['step_median_ms'], 1)} ms | {fmt(f['steps_per_s'], 1)} | "
        f"{'valid' if f['valid'] else 'INVALID'} |",
        "",
        "Targets: all home in ≤ 60 s, ≤ 1 GB, ≥ 20 steps/s. lacam3 (60 s): SoC 3,590,794.",
    ]


def render_peers(f):
    return [
        "`python3 scripts/against-lacam3.py --peers $PEERS --maps $MAPS --max-robots 1000`: the profile",
        "alone on the peers' instances of ≤ 1,000 robots against lacam3 1a269b7's 60-s results",
        "(`$PEERS` and `$MAPS` are not in the repository):",
        "",
    ] + f["table"] + ["", f"Geometric mean over {f['instances']}: **SoC {f['soc']:.3f}×, makespan "
                          f"{f['makespan']:.3f}×** lacam3's."]


def render_maze(f):
    rows = ["`python3 scripts/gen-scen.py tests/data/maps/maze-32-32-2.map 250 1 > maze.scen`, then",
            f"`{B} run --map tests/data/maps/maze-32-32-2.map --scen maze.scen --robots N --change-rate 0",
            "--profile scale --steps 1000`:", "", "| robots | arrived | SoC | makespan | wall |", "|---:|---:|---:|---:|---:|"]
    for n, s in f.items():
        rows.append(f"| {n} | {s['arrived']}/{s['robots']} | {s['sum_of_costs']:,} | {s['makespan']} | {fmt(s['wall'], 1)} s |")
    return rows


def render_changing(f):
    rows = ["ω = 1 %, 30 % of the walls dynamic, `--keep-connected`, against the same instance at ω = 0:",
            f"`{B} run --map MAP --scen SCEN --robots N --steps 1000 --profile scale --change-rate 1",
            "--dynamic-share 30 --keep-connected --trace T` (and `--change-rate 0`), then `validate --bound T`",
            "(each robot alone on the run's maps, every change known ahead; docs/trace-format.md);",
            "room-64-64-8 only with `--peers`. The last two columns: ω = 1 % with `--wait-for-obstacles`:", "",
            "| map, robots | arrived, ω = 1 % | SoC, ω = 1 % | SoC, ω = 0 | ratio | target ≤ 1.15 | SoC ÷ bound, ω = 1 % | ω = 0 | waiting: arrived | SoC |",
            "|---|---:|---:|---:|---:|---|---:|---:|---:|---:|"]
    for name, row in f.items():
        a, b, w = row["1"], row["0"], row.get("1-wait")
        ratio = a["sum_of_costs"] / b["sum_of_costs"]
        over = [f"{x['bound_run'] / x['bound']:.3f} ({x['bound']:,})" if x.get("bound") else "–"
                for x in (a, b)]
        wait = f"{w['arrived']}/{w['robots']} | {w['sum_of_costs']:,}" if w else "– | –"
        rows.append(f"| {name}, {a['robots']} | {a['arrived']}/{a['robots']} | {a['sum_of_costs']:,} | "
                    f"{b['sum_of_costs']:,} | {ratio:.3f} | {'met' if ratio <= 1.15 and a['arrived'] == a['robots'] else 'not met'} | "
                    f"{over[0]} | {over[1]} | {wait} |")
    return rows


def render_lifelong(f):
    rows = [f"Robots on the warehouse, each given the `.scen`'s next goal on arrival, {LIFELONG_STEPS:,} steps:",
            f"`{B} run --tasks lifelong --profile scale --map {WH_MAP} \\", f"--scen {WH_SCEN} --robots N",
            f"--change-rate 0 --steps {LIFELONG_STEPS} --per-step steps.csv [--motion joint]`. Under lifelong tasks the",
            "profile runs the lacam layer with `window:1` (docs/model.md, \"Tasks: once or lifelong\"); the",
            "joint plan's row is `--motion joint`. The trend is the tasks of the last 1,000 steps over those",
            f"of steps 1,000–2,000; steps/s is the run's {LIFELONG_STEPS:,} steps over its whole-process wall time:", "",
            "| robots | layer | tasks | throughput | bound n / d̄ | of the bound | trend | steps/s | wall | peak |",
            "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for s in f.values():
        layer = "lacam (the profile)" if s["label"] == "profile" else "joint"
        rows.append(f"| {s['robots']:,} | {layer} | {s['tasks']:,} | {s['throughput']:.3f} | {s['bound']:.3f} | "
                    f"{s['share']} % | {s['trend']:.3f} | {LIFELONG_STEPS / s['wall']:.1f} | {fmt(s['wall'], 1)} s | "
                    f"{s['mb']:.0f} MB |")
    return rows


def render_python(f):
    return ["`RAYON_NUM_THREADS=1 python crates/rhoplan-py/bench/step_overhead.py 100` against",
            "`RAYON_NUM_THREADS=1 target/release/large 1000 256 100 bfs window:adaptive repair 16 bounded`:",
            "", "```"] + f["python_out"] + [f"rust step median {f['rust_median_ms']:.2f} ms", "```"]


def size_classes(lines):
    """The script's per-size lines (`finish 20x20; decentralized CSR 0.833; …`) as
    {size: {(planner, measure): value}}."""
    out = {}
    for line in lines:
        head, _, rest = line.partition("; ")
        if not head.startswith(("finish ", "restart ")):
            continue
        size = head.split()[1]
        for item in rest.split("; "):
            planner, measure, value = item.split()
            out.setdefault(size, {})[planner, measure] = float(value)
    return out


def render_pogema(f):
    lines = ["`python crates/rhoplan-py/bench/pogema_eval.py " + " ".join(POGEMA_EVAL)
             + " --cases CASES --planners PLANNERS --modes MODE` (pogema 1.4.0, w9-pathfinding",
             "0.1.3; POGEMA's default collision system `priority`; random maps of 30 % obstacles,",
             "episodes of 4 × size steps). Per size class, the mean over its cases and seeds of CSR",
             "(`finish`: an agent leaves at its target) or throughput per step (`restart`: lifelong,",
             "POGEMA's targets), with the mean time of one `act`. `peer`: prioritized space-time A*",
             "over w9-pathfinding (`bench/pogema_peers.py`), beside the centralized policy on the",
             "cases " + POGEMA_RUNS[1][0] + " only. Cases: " + POGEMA_RUNS[0][0] + ".", "",
             "| mode | size | decentralized | centralized | A* | centralized (peer's cases) | peer |",
             "|---|---|---:|---:|---:|---:|---:|"]
    refused = {}
    for mode in ("finish", "restart"):
        metric = "CSR" if mode == "finish" else "avg_throughput"
        runs = [size_classes(f[f"{mode}-{i}"]) for i in range(len(POGEMA_RUNS))]
        for size in runs[0]:
            def cell(run, planner):
                v = runs[run].get(size, {})
                if (planner, metric) not in v:
                    return "–"
                return f"{v[planner, metric]:.3f} ({v[planner, 'ms']:.1f} ms)"
            lines.append(f"| {mode} | {size} | {cell(0, 'decentralized')} | {cell(0, 'centralized')} "
                         f"| {cell(0, 'astar')} | {cell(1, 'centralized')} | {cell(1, 'peer')} |")
        for i in range(len(POGEMA_RUNS)):
            for l in f[f"{mode}-{i}"]:
                m = re.match(r"(\w+): (\d+) of (\d+) moves refused", l)
                if m:
                    a, b = refused.get(m.group(1), (0, 0))
                    refused[m.group(1)] = (a + int(m.group(2)), b + int(m.group(3)))
    lines += ["", "Moves POGEMA refused: " + "; ".join(
        f"{p} {a:,} of {b:,}" for p, (a, b) in refused.items()) + "."]
    return lines


#: rhoplan's policies in the POGEMA benchmark's tables: (the script's name, the label here).
POGEMA_POLICIES = [("decentralized", "d"), ("decentralized-known", "d, map known"),
                   ("centralized", "c")]


def render_pogema_benchmark(f):
    lines = ["`python crates/rhoplan-py/bench/pogema_benchmark.py BENCHMARK --sets SET --problem P",
             "--jobs 2` on Cognitive-AI-Systems/pogema-benchmark: its instances, built from its configs",
             "as pogema-toolbox does (`observation_type=\"MAPF\"` for `POMAPF`: the same dynamics); rhoplan's",
             "policies (d: decentralized; d, map known: with the static map given, as the benchmark's",
             "decentralized baselines have it; c: centralized) beside the best published algorithm of",
             "each kind. Means over agent counts of CSR (mapf) or throughput (lmapf); *below at*: counts",
             "under the best published of the kind; SoC over the instances all solved; act: one `act`.", ""]
    shown = None
    for r in f:
        table = [l for l in r["lines"] if l.startswith("|")]
        head = [c.strip() for c in table[0].strip("|").split("|")]
        ours = [(k, label) for k, label in POGEMA_POLICIES if f"rhoplan {k}" in head]
        if shown != ours:
            shown = ours
            lines += ["| set | problem | instances | agents | " + " | ".join(
                f"rhoplan {label}" for _, label in ours) + " | best d | best c | " + " | ".join(
                f"{label} below at" for _, label in ours) + " | SoC ÷ LaCAM | act | commit |",
                "|---|---|---:|---|" + "---:|" * (len(ours) + 2) + "---|" * (len(ours) + 3)]
        cells = [[c.strip() for c in row.strip("|").split("|")] for row in table[2:]]
        num = lambda c: float(c.split()[0]) if c[:1].isdigit() else None  # noqa: E731
        col = {h: i for i, h in enumerate(head)}
        best = {kind: [max((num(c[i]) for i, h in enumerate(head) if h.endswith(f"({kind})")
                            and num(c[i]) is not None), default=None) for c in cells]
                for kind in "dc"}
        mean = lambda vals: statistics.mean(v for v in vals if v is not None)  # noqa: E731
        notes = " ".join(l for l in r["lines"] if l.startswith(("rhoplan ", "SoC ")))
        socs = dict(re.findall(r"([\w-]+) ([\d.]+)x", notes.split("solved:")[-1])) \
            if "solved:" in notes else {}
        acts = dict(re.findall(r"rhoplan ([\w-]+): mean act ([\d.]+) ms", notes))
        count = str(sum(int(c[1]) for c in cells))
        whole = re.search(r": \d+ of (\d+) instances", " ".join(r["lines"]))
        if whole and whole[1] != count:
            count = f"{count} of {whole[1]}"
        row = [r["set"], r["problem"], count,
               f"{cells[0][0]}–{cells[-1][0]}"]
        row += [f"{mean(num(c[col[f'rhoplan {k}']]) for c in cells):.3f}" for k, _ in ours]
        row += [f"{mean(best[kind]):.3f}" if any(v is not None for v in best[kind]) else "—"
                for kind in "dc"]
        for k, _ in ours:
            kind = "c" if k == "centralized" else "d"
            row.append(", ".join(c[0] for c, b in zip(cells, best[kind]) if b is not None
                                 and num(c[col[f"rhoplan {k}"]]) < b) or "–")
        row.append(" / ".join(socs[k] for k, _ in ours if k in socs) or "–")
        row.append(" / ".join(f"{acts[k]} ms" for k, _ in ours if k in acts))
        row.append(r.get("commit", "—"))
        lines.append("| " + " | ".join(row) + " |")
    return lines


def grid_cell(s, pub):
    """The errands on the grid, and their share of the best known."""
    g = s.get("grid")
    if g is None:
        return "–"
    return f"{g:,} ({100 * g / pub:.0f} %)" if pub else f"{g:,}"


def step_times(s):
    """The planner's median and worst time per step of a LoRR row."""
    if s.get("step_median_ms") is None:
        return "–"
    return f"{fmt(s['step_median_ms'], 1)} / {fmt(s['step_max_ms'], 0)} ms"


def render_lorr(f):
    rows = ["The archive's `2023 Competition/Main Round Evaluation Instances` (MAPF-Competition/",
            "Benchmark-Archive): per instance `rhoplan lorr check PROBLEM BEST.json` (the best-known",
            "solution's errands replayed), `/usr/bin/time target/release/rhoplan lorr run PROBLEM --out",
            "OUT.json` (the window planner, the default) and `rhoplan lorr check PROBLEM OUT.json`; last,",
            "`lorr run PROBLEM --moves grid` (moves to any neighbour at once: not comparable, what turning costs):", "",
            "| instance | robots | steps | best known (README) | replayed | rhoplan | share | valid, score holds | step median / max | wall | peak memory | on the grid (not comparable) |",
            "|---|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|"]
    for name in LORR_INSTANCES:
        s = f.get(name)
        if not s:
            continue
        pub, mine = s.get("published"), s.get("errands")
        share = f"{100 * mine / pub:.0f} %" if pub and mine is not None and not s.get("partial") else "–"
        replayed = f"{s['best_replayed']:,}" if s.get("best_replayed") is not None else "absent"
        steps = f"first {s['steps']:,}" if s.get("partial") else f"{s['steps']:,}"
        rows.append(f"| {name} | {s['robots']:,} | {steps} | {'–' if pub is None else format(pub, ',')} | {replayed} | {mine:,} | {share} "
                    f"| {'yes' if s['holds'] else 'NO'} | {step_times(s)} | {fmt(s['wall'], 2)} s "
                    f"| {fmt(s['mb'], 0)} MB | {grid_cell(s, pub)} |")
    rows += ["", "`absent`: not in the archive's snapshot (MR23-I-09's task file too: not run). The start",
             "kit's own simulator (tag 2023-archive, by hand: docs/lorr.md) replayed the outputs of the",
             "one-step layer (`--planner pibt`, up to MR23-I-02) to the same fields; the window planner's",
             "outputs are checked by `lorr check` (and its test by a count of the test's own)."]
    return rows


def pibt_cell(s, pub):
    """The one-step layer's tasks (and share of the best known) for a 2024 row."""
    tasks = s.get("pibt_tasks")
    if tasks is None:
        return "–"
    return f"{tasks:,} ({100 * tasks / pub:.0f} %)" if pub else f"{tasks:,}"


def render_lorr2024(f):
    rows = ["The archive's `2024 Competition/Main Round Evaluation Instances`: per instance `rhoplan",
            "lorr check PROBLEM BEST.json` (the best-known solution's score where the file keeps its",
            "schedule, else its moves), `/usr/bin/time target/release/rhoplan lorr run PROBLEM --out",
            "OUT.json` (rhoplan's scheduler and the window planner, the default) and `rhoplan lorr check",
            "PROBLEM OUT.json`; the time per step is the planner's, scheduler included (the output's",
            "`plannerTimes`); last, the tasks of the one-step layer (`lorr run PROBLEM --planner pibt`):", "",
            "| instance | robots | steps | best known (README) | best replayed | rhoplan tasks (errands) | share | score holds | step median / max | wall | peak memory | one-step layer |",
            "|---|---:|---:|---:|---|---:|---:|---|---:|---:|---:|---:|"]
    for name in LORR_2024:
        s = f.get(name)
        if not s or s.get("tasks") is None:
            continue
        pub, mine = s.get("published"), s["tasks"]
        share = f"{100 * mine / pub:.0f} %" if pub else "–"
        rows.append(f"| {name} | {s['robots']:,} | {s['steps']:,} | {'–' if pub is None else format(pub, ',')} | {s['best']} "
                    f"| {mine:,} ({s['errands']:,}) | {share} | {'yes' if s['holds'] else 'NO'} "
                    f"| {step_times(s)} | {fmt(s['wall'], 2)} s | {fmt(s['mb'], 0)} MB "
                    f"| {pibt_cell(s, pub)} |")
    rows += ["", "`absent`: not in the archive's snapshot. The 2024 start kit's own simulator (tag v2.1.2,",
             "`scripts/lorr-kit-replay.sh PROBLEM OUT.json`, by hand: docs/lorr.md) replayed rhoplan's",
             "ten outputs (the window planner's, and before them the one-step layer's) to the same",
             "file, field for field (the planner's times apart)."]
    return rows


RENDER = {"paper": render_paper, "tests": render_tests, "search": render_search, "large": render_large,
          "solve": render_solve, "crowd10k": render_crowd10k, "peers": render_peers, "maze": render_maze,
          "changing": render_changing, "lifelong": render_lifelong, "python": render_python,
          "pogema": render_pogema, "pogema_benchmark": render_pogema_benchmark, "lorr": render_lorr,
          "lorr2024": render_lorr2024}


def render(results):
    lines = ["# Benchmarks", "",
             "Written by `python3 scripts/benchmarks.py` from `benchmarks/results.json`: each section's",
             "figures with their commands, date, commit and machine; release builds. Wall times on this",
             "shared 2-core machine vary by up to 1.7× from hour to hour for one commit.", ""]
    for name, title, _, needs in BENCHES:
        r = results.get(name)
        lines.append(f"## {title}")
        lines.append("")
        if not r:
            lines += [f"Not measured yet: `python3 scripts/benchmarks.py run {name}`"
                      + "".join(f" --{n.replace('_', '-')} DIR" for n in needs) + ".", ""]
            continue
        lines.append(f"*{r['date']}, commit {r['commit']}, {r['machine']}.*")
        lines.append("")
        lines += RENDER[name](r["figures"])
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


class Ctx:
    def __init__(self, args):
        self.dir = tempfile.mkdtemp(prefix="rhoplan-bench-")
        self.maps, self.peers, self.python = args.maps, args.peers, args.python
        self.pogema_benchmark = args.pogema_benchmark
        self.lorr_archive = args.lorr_archive
        self.lorr_2024 = args.lorr_2024
        self.pogema_sets = args.pogema_sets
        self.commit = self.date = None

    def tmp(self, name):
        return os.path.join(self.dir, name)


def read_results():
    """benchmarks/results.json as it is now ({} before the first run)."""
    if not os.path.exists(RESULTS):
        return {}
    with open(RESULTS) as f:
        return json.load(f)


def machine():
    cores = os.cpu_count()
    try:
        with open("/proc/meminfo") as f:
            gib = int(f.readline().split()[1]) / 2**20
    except OSError:
        gib = 0
    return f"{cores} cores, {gib:.0f} GiB, {platform.machine()}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("what", choices=["run", "render", "list"])
    parser.add_argument("names", nargs="*")
    parser.add_argument("--maps", help="a folder of MovingAI maps and scenarios")
    parser.add_argument("--peers", help="the peers' scenario and results files")
    parser.add_argument("--python", help="a Python with the rhoplan package installed (and, for "
                        "the POGEMA benchmarks, pogema, w9-pathfinding and PyYAML)")
    parser.add_argument("--pogema-benchmark", dest="pogema_benchmark",
                        help="a checkout of Cognitive-AI-Systems/pogema-benchmark")
    parser.add_argument("--lorr-archive", dest="lorr_archive",
                        help="the folder `2023 Competition/Main Round Evaluation Instances` of "
                        "MAPF-Competition/Benchmark-Archive")
    parser.add_argument("--lorr-2024", dest="lorr_2024",
                        help="the folder `2024 Competition/Main Round Evaluation Instances` of "
                        "MAPF-Competition/Benchmark-Archive")
    parser.add_argument("--pogema-sets", dest="pogema_sets", metavar="SET:PROBLEM[:K],...",
                        help="pogema_benchmark: run these sets only (e.g. 03-warehouse:lmapf, "
                        "or 03-warehouse:lmapf:32 for the first 32 maps or seeds), keeping the "
                        "others' stored rows")
    args = parser.parse_args()
    results = read_results()
    if args.what == "list":
        for name, title, _, needs in BENCHES:
            flags = ", ".join("--" + n.replace("_", "-") for n in needs)
            print(f"{name:10} {title}" + (f" (needs {flags})" if needs else ""))
        return
    if args.what == "run":
        unknown = set(args.names) - {b[0] for b in BENCHES}
        if unknown:
            sys.exit(f"unknown benchmarks: {', '.join(sorted(unknown))} (see `list`)")
        subprocess.run(["cargo", "build", "-q", "--release", "--workspace", "--bins"], cwd=ROOT, check=True)
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True).stdout.strip()
        ctx = Ctx(args)
        ctx.commit = commit
        ctx.date = datetime.datetime.now().strftime("%Y-%m-%d %H:%M")
        for name, title, fn, needs in BENCHES:
            if args.names and name not in args.names:
                continue
            if any(getattr(ctx, n) is None for n in needs):
                flags = ", ".join("--" + n.replace("_", "-") for n in needs)
                print(f"skip {name}: needs {flags}", file=sys.stderr)
                continue
            print(f"run {name} …", file=sys.stderr, flush=True)
            figures = fn(ctx)
            # Another run may have written its benchmarks meanwhile: keep them.
            results.update({k: v for k, v in read_results().items() if k != name})
            results[name] = {"date": datetime.datetime.now().strftime("%Y-%m-%d %H:%M"),
                             "commit": commit, "machine": machine(), "figures": figures}
            os.makedirs(os.path.dirname(RESULTS), exist_ok=True)
            with open(RESULTS + ".tmp", "w") as f:
                json.dump(results, f, indent=1, ensure_ascii=False)
                f.write("\n")
            os.replace(RESULTS + ".tmp", RESULTS)
        shutil.rmtree(ctx.dir, ignore_errors=True)
    text = render(results)
    with open(OUT + ".tmp", "w") as f:
        f.write(text)
    os.replace(OUT + ".tmp", OUT)
    print(f"wrote {OUT} ({text.count(chr(10))} lines)", file=sys.stderr)


if __name__ == "__main__":
    main()
