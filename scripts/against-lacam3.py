#!/usr/bin/env python3
"""rhoplan against lacam3 on the peers' one-shot instances (omega = 0).

Runs `rhoplan run` on every instance that lacam3 solved in the peers' results file (with at
most --max-robots robots), with --profile scale and the flags given after `--`, and prints a
Markdown table of the sum of costs and the makespan beside lacam3's, with the geometric means
of the ratios (BENCHMARKS.md, "Against lacam3 on the peers' instances").

    python3 scripts/against-lacam3.py --peers PEERS --maps MAPS -- --initial-plan rehearsed

PEERS holds the results file (results-*.jsonl, one JSON object per solver and instance:
instance, map, scen, n, solver, solved, soc, makespan) and the scenario files; MAPS the
MovingAI maps (and the scenarios not in PEERS). The peers' files are not part of the
repository.
"""

import argparse
import concurrent.futures
import glob
import json
import math
import os
import subprocess
import sys
import tempfile


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--peers", required=True, help="the peers' directory")
    parser.add_argument("--maps", required=True, help="the MovingAI maps' directory")
    parser.add_argument("--results", help="the results file (default: the newest results-*.jsonl in PEERS)")
    parser.add_argument("--bin", default="target/release/rhoplan", help="the rhoplan binary")
    parser.add_argument("--max-robots", type=int, default=600)
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--jobs", type=int, default=2, help="runs at a time")
    parser.add_argument("flags", nargs="*", help="more flags for `rhoplan run` (after --)")
    args = parser.parse_args()

    results = args.results or max(glob.glob(os.path.join(args.peers, "results-*.jsonl")), default=None)
    if results is None:
        sys.exit(f"against-lacam3: no results-*.jsonl in {args.peers}")
    with open(results) as f:
        rows = [json.loads(line) for line in f if line.strip()]
    lacam = {
        r["instance"]: r
        for r in rows
        if r.get("solver") == "lacam3" and r.get("solved") and r["n"] <= args.max_robots
    }
    if not lacam:
        sys.exit(f"against-lacam3: no instance lacam3 solved with at most {args.max_robots} robots in {results}")

    def scenario(r):
        in_peers = os.path.join(args.peers, r["scen"])
        return in_peers if os.path.exists(in_peers) else os.path.join(args.maps, r["scen"])

    out_dir = tempfile.mkdtemp(prefix="against-lacam3-")

    def run(name):
        r = lacam[name]
        out = os.path.join(out_dir, name + ".json")
        command = [
            args.bin, "run", "--map", os.path.join(args.maps, r["map"]), "--scen", scenario(r),
            "--robots", str(r["n"]), "--steps", str(args.steps), "--change-rate", "0",
            "--profile", "scale", "--metrics", out, "-q", *args.flags,
        ]
        subprocess.run(command, check=True)
        with open(out) as f:
            return name, json.load(f)

    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        done = dict(pool.map(run, sorted(lacam)))

    print("| instance (map, robots) | SoC (× lacam3) | makespan (× lacam3) | joint plan |")
    print("|---|---|---|---|")
    logs = ([], [])
    for name in sorted(lacam):
        r, file = lacam[name], done[name]
        m = file["metrics"]
        plan = file["timings"].get("joint_plan_seconds")
        plan = f"{plan:.1f} s" if plan is not None else "—"
        label = f"{name} ({r['map'].removesuffix('.map')}, {r['n']})"
        if m["arrived"] < r["n"]:
            print(f"| {label} | {m['arrived']}/{r['n']} arrived | — | {plan} |")
            # An instance not solved counts as 3× in the means.
            logs[0].append(math.log(3))
            logs[1].append(math.log(3))
            continue
        soc, span = m["sum_of_costs"] / r["soc"], m["makespan"] / r["makespan"]
        logs[0].append(math.log(soc))
        logs[1].append(math.log(span))
        print(f"| {label} | {m['sum_of_costs']:,} ({soc:.3f}) | {m['makespan']} ({span:.3f}) | {plan} |")
    mean = [math.exp(sum(v) / len(v)) for v in logs]
    print(f"\ngeometric mean over {len(logs[0])}: SoC {mean[0]:.3f}, makespan {mean[1]:.3f}")


if __name__ == "__main__":
    main()
