"""rhoplan's POGEMA policies on the POGEMA benchmark's own instances, beside its published results.

    git clone https://github.com/Cognitive-AI-Systems/pogema-benchmark
    python crates/rhoplan-py/bench/pogema_benchmark.py pogema-benchmark --sets 01-random
    python crates/rhoplan-py/bench/pogema_benchmark.py pogema-benchmark --sets 03-warehouse \\
        --problem lmapf --limit 16 --json out.json

The benchmark (Skrynnik et al., "POGEMA: a benchmark platform for cooperative multi-agent
pathfinding") publishes, per set (``raw_data_MAPF/<set>/`` and ``raw_data_LMAPF/<set>/``),
the evaluation config it ran (``<set>.yaml``: the environment's settings and a grid search
over maps, agent counts and seeds), the maps (``maps.yaml``) and every algorithm's metrics
per instance (``<algorithm>.json``). pogema-toolbox builds each instance as
``GridConfig(map=maps[map_name], num_agents=N, seed=S, **environment)`` (starts and targets
drawn by POGEMA from the seed); this script does the same, runs rhoplan's two policies on it
(``--planners``), and prints, per agent count, the mean CSR and SoC (MAPF; SoC over the
instances every algorithm shown solved) or throughput (lifelong MAPF) of each policy and of
every published algorithm, over the same instances.

Deviations, both about what the policies read, not the instances: the environment is made
with ``observation_type="MAPF"`` where the config says ``"POMAPF"`` (the lifelong sets): the
policies need the agents' places in the map's frame (``global_xy``), which POMAPF's
start-relative coordinates do not give; POGEMA's dynamics do not depend on the observation
type. ``--limit K`` runs the first K maps (or seeds, for sets with one map) of the grid search.
"""

import argparse
import itertools
import json
import statistics
import sys
import warnings
from pathlib import Path

import yaml
from pogema import GridConfig, pogema_v0

from rhoplan.pogema import CentralizedPolicy, DecentralizedPolicy

from pogema_eval import episode

#: Which published algorithms plan centrally (the rest act on their agents' observations).
CENTRALIZED = {"LaCAM", "RHCR"}


def instances(config: dict, limit):
    """The grid search of an evaluation config: (map_name, num_agents, seed) triples, the
    first ``limit`` values of the longest list (maps or seeds) only."""
    env = config["environment"]

    def values(key):
        v = env.get(key)
        return v["grid_search"] if isinstance(v, dict) and "grid_search" in v else [v]

    maps, agents, seeds = values("map_name"), values("num_agents"), values("seed")
    if limit:
        if len(maps) >= len(seeds):
            maps = maps[:limit]
        else:
            seeds = seeds[:limit]
    return list(itertools.product(maps, agents, seeds))


def run(grid_config, policy):
    """One episode (``pogema_eval.episode``); POGEMA's metrics, the policy's time per act in
    ms, its moves and those refused."""
    policy.reset_states()
    metrics, spent, steps = episode(pogema_v0(grid_config), policy, seed=grid_config.seed)
    metrics.update(ms=1e3 * spent / steps)
    return metrics


def published(folder: Path, config: dict):
    """Every published algorithm's metrics: {algorithm: {(map, agents, seed): metrics}} (a
    field the grid search does not vary is not named: None, or the config's agent count)."""
    agents = config["environment"].get("num_agents")
    out = {}
    for path in sorted(folder.glob("*.json")):
        rows = json.loads(path.read_text())
        table = {}
        for row in rows:
            g = row["env_grid_search"]
            table[g.get("map_name"), g.get("num_agents", agents), g.get("seed")] = row["metrics"]
        out[path.stem] = table
    return out


def key_of(config, map_name, agents, seed):
    """An instance's key in the published tables (only the grid-searched fields are named)."""
    env = config["environment"]
    searched = lambda k: isinstance(env.get(k), dict)  # noqa: E731
    return (map_name if searched("map_name") else None, agents,
            seed if searched("seed") else None)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("benchmark", type=Path, help="a checkout of pogema-benchmark")
    ap.add_argument("--sets", default="01-random", help="comma-separated, e.g. 01-random,05-puzzles")
    ap.add_argument("--problem", default="mapf", choices=["mapf", "lmapf"])
    ap.add_argument("--planners", default="decentralized,centralized")
    ap.add_argument("--limit", type=int, default=0, help="the first K maps (or seeds) only")
    ap.add_argument("--json", help="also write every episode's numbers to this file")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    root = args.benchmark / ("raw_data_MAPF" if args.problem == "mapf" else "raw_data_LMAPF")
    makers = {"decentralized": DecentralizedPolicy, "centralized": CentralizedPolicy}
    chosen = args.planners.split(",")
    episodes = []
    for name in args.sets.split(","):
        folder = root / name
        config = yaml.safe_load((folder / f"{name}.yaml").read_text())
        maps = yaml.safe_load((folder / "maps.yaml").read_text())
        env = {k: v for k, v in config["environment"].items()
               if k not in ("name", "with_animation", "map_name", "num_agents", "seed")}
        env["observation_type"] = "MAPF"
        table = published(folder, config)
        todo = instances(config, args.limit)
        print(f"{name} {args.problem}: {len(todo)} instances; environment {env}", flush=True)
        policies = {p: makers[p](collision_system=env.get("collision_system", "priority"),
                                 on_target=env.get("on_target", "finish")) for p in chosen}
        for map_name, agents, seed in todo:
            grid_config = GridConfig(map=maps[map_name], map_name=map_name, num_agents=agents,
                                     seed=seed, **env)
            key = key_of(config, map_name, agents, seed)
            for p, policy in policies.items():
                m = run(grid_config, policy)
                episodes.append(dict(set=name, problem=args.problem, map=map_name,
                                     agents=agents, seed=seed, planner=p, **m))
        report(name, args.problem, episodes, table, chosen, config)
    if args.json:
        Path(args.json).write_text(json.dumps(episodes, indent=1))


def report(name, problem, episodes, table, chosen, config):
    """Per agent count: each rhoplan policy and each published algorithm over the same
    instances."""
    ours = [e for e in episodes if e["set"] == name]
    counts = sorted({e["agents"] for e in ours})
    algos = [a for a in table if a not in chosen]
    metric = "CSR" if problem == "mapf" else "avg_throughput"
    head = ["agents", "instances"] + [f"rhoplan {p}" for p in chosen] + [
        f"{a} ({'c' if a in CENTRALIZED else 'd'})" for a in algos]
    print(f"\n{name}, {metric} (c: centralized, d: decentralized):")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for n in counts:
        mine = {p: {key_of(config, e["map"], n, e["seed"]): e
                    for e in ours if e["agents"] == n and e["planner"] == p} for p in chosen}
        keys = set(next(iter(mine.values())))
        cells = [str(n), str(len(keys))]
        for p in chosen:
            cells.append(f"{statistics.mean(e[metric] for e in mine[p].values()):.3f}")
        for a in algos:
            have = [table[a][k][metric] for k in keys if k in table[a]]
            cells.append(f"{statistics.mean(have):.3f}" if len(have) == len(keys) else
                         (f"{statistics.mean(have):.3f} ({len(have)})" if have else "—"))
        print("| " + " | ".join(cells) + " |")
    for p in chosen:
        mine = [e for e in ours if e["planner"] == p]
        asked = sum(e["moves"] for e in mine)
        print(f"rhoplan {p}: mean act {statistics.mean(e['ms'] for e in mine):.2f} ms, "
              f"{sum(e['refused'] for e in mine)} of {asked} moves refused")
    if problem == "mapf":
        # SoC over the instances every rhoplan policy and LaCAM solved.
        solved = None
        for p in chosen:
            s = {key_of(config, e["map"], e["agents"], e["seed"]) for e in ours
                 if e["planner"] == p and e["CSR"] == 1.0}
            solved = s if solved is None else solved & s
        if "LaCAM" in table:
            solved &= {k for k, m in table["LaCAM"].items() if m["CSR"] == 1.0}
            soc = {p: [e["SoC"] for e in ours if e["planner"] == p and
                       key_of(config, e["map"], e["agents"], e["seed"]) in solved]
                   for p in chosen}
            lacam = [table["LaCAM"][k]["SoC"] for k in solved]
            if lacam:
                ratios = ", ".join(f"{p} {sum(soc[p]) / sum(lacam):.3f}x" for p in chosen)
                print(f"SoC against LaCAM over the {len(lacam)} instances all solved: {ratios}")


if __name__ == "__main__":
    sys.exit(main())
