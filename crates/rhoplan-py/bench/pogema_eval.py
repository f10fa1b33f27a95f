"""rhoplan's POGEMA policies beside POGEMA's bundled BatchAStarAgent, on POGEMA random maps.

    python crates/rhoplan-py/bench/pogema_eval.py                 # the default cases
    python crates/rhoplan-py/bench/pogema_eval.py --seeds 0,1 --cases 16:8,32:64 --modes nothing

Each instance is ``pogema_v0(GridConfig(size=S, num_agents=N, density=DENSITY, seed=SEED,
obs_radius=R, max_episode_steps=4*S, observation_type="MAPF", on_target=MODE,
collision_system=COLLISIONS))``: a random map, starts and targets drawn by POGEMA. Every
planner plays the same episodes. Per (mode, size, agents, planner) the script prints POGEMA's
own episode metrics averaged over the seeds -- CSR and ISR (``finish`` and ``nothing``),
``ep_length`` and, with ``nothing``, SoC; ``avg_throughput`` with ``restart`` -- and the
planner's time per step: the wall time of its ``act`` call (reading the observations and
planning; POGEMA's own ``env.step`` excluded), mean over all steps of all seeds -- and for
rhoplan's policies the share of their moves that POGEMA refused (0 when the plan obeys the
collision system's rule). Then one line per size class: the mean CSR and ISR (or throughput)
of each planner over the class's agent counts and seeds, and its time per step.

The planners: ``decentralized`` (``rhoplan.pogema.DecentralizedPolicy``: each agent plans on
what its windows of obs_radius cells have shown it and shares within the communication
radius, default obs_radius), ``centralized`` (``CentralizedPolicy``: the whole map and every
agent, from the observations' global part), ``astar`` (``BatchAStarAgent``: each agent alone
with A* over the obstacles it has seen, the other agents ignored, a random action when it did
not move; the same obs_radius), ``peer`` (a centralized peer: prioritized space-time A* over
w9-pathfinding, ``bench/pogema_peers.py``; needs ``pip install w9-pathfinding``).
``--rhoplan KEY=VALUE`` changes rhoplan's settings for both policies.
"""

import argparse
import json
import statistics
import sys
import time
import warnings

import pogema
from pogema import BatchAStarAgent, GridConfig, pogema_v0

import rhoplan
from rhoplan.pogema import CentralizedPolicy, DecentralizedPolicy

CASES = "16:8,16:16,16:32,32:16,32:64,32:128,64:64,64:128,64:256"


def episode(env, policy, seed=None):
    """One episode of ``policy`` on ``env`` (reset with ``seed``, else its config's); POGEMA's
    metrics (with a rhoplan policy's moves asked for and those POGEMA refused), the policy's
    time in ``act`` and the steps. ``bench/pogema_benchmark.py`` runs its episodes here too."""
    obs, _ = env.reset(seed=seed)
    spent, steps = 0.0, 0
    while True:
        t = time.perf_counter()
        actions = policy.act(obs)
        spent += time.perf_counter() - t
        obs, _, terminated, truncated, infos = env.step(actions)
        steps += 1
        if all(terminated) or all(truncated):
            metrics = dict(infos[0]["metrics"])
            if isinstance(policy, (CentralizedPolicy, DecentralizedPolicy)):
                metrics.update(moves=policy.moves, refused=policy.refused)
            return metrics, spent, steps


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", default="0,1,2", help="POGEMA seeds, comma-separated")
    ap.add_argument("--cases", default=CASES, help="SIZE:AGENTS pairs, comma-separated")
    ap.add_argument("--modes", default="finish", help="on_target modes: finish,nothing,restart")
    ap.add_argument("--collisions", default="priority", help="POGEMA collision_system")
    ap.add_argument("--density", type=float, default=0.25, help="obstacle density")
    ap.add_argument("--obs-radius", type=int, default=5, help="POGEMA obs_radius")
    ap.add_argument("--planners", default="decentralized,centralized,astar",
                    help="decentralized, centralized and/or astar")
    ap.add_argument("--rhoplan", action="append", default=[], metavar="KEY=VALUE",
                    help="a rhoplan Config key for the policy (VALUE read as JSON if it parses)")
    ap.add_argument("--json", help="also write every episode's numbers to this file")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    cases = [tuple(int(v) for v in c.split(":")) for c in args.cases.split(",")]
    keys = {}
    for kv in args.rhoplan:
        k, v = kv.split("=", 1)
        try:
            keys[k] = json.loads(v)
        except json.JSONDecodeError:
            keys[k] = v
    central_base = rhoplan.Config(**CentralizedPolicy.DEFAULTS)
    local_base = rhoplan.Config(**DecentralizedPolicy.DEFAULTS)
    central, local = central_base.replace(**keys), local_base.replace(**keys)

    def planners(mode):
        own = dict(collision_system=args.collisions, on_target=mode)
        # The keys as the policies' keywords: a key given (following="any", say) counts as
        # given, which a Config cannot tell from its default.
        return {
            "decentralized": lambda env: DecentralizedPolicy(local_base, **keys, **own),
            "centralized": lambda env: CentralizedPolicy(central_base, **keys, **own),
            "astar": lambda env: BatchAStarAgent(),
            "peer": _peer,
        }
    chosen = args.planners.split(",")
    print(f"pogema {pogema.__version__}, rhoplan {rhoplan.__version__}; seeds {seeds}; "
          f"collision_system {args.collisions}; density {args.density}; obs_radius "
          f"{args.obs_radius}; rhoplan settings: centralized {central!r}, decentralized "
          f"{local!r}", flush=True)
    warnings.simplefilter("ignore")  # POGEMA warns of regenerated tasks on crowded maps
    rows, episodes = [], []
    for mode in args.modes.split(","):
        for size, agents in cases:
            for name in chosen:
                runs = []
                for seed in seeds:
                    grid_config = GridConfig(
                        size=size, num_agents=agents, density=args.density, seed=seed,
                        obs_radius=args.obs_radius, max_episode_steps=4 * size,
                        observation_type="MAPF", on_target=mode,
                        collision_system=args.collisions)
                    env = pogema_v0(grid_config)
                    metrics, spent, steps = episode(env, planners(mode)[name](env))
                    runs.append((metrics, spent, steps))
                    episodes.append(dict(mode=mode, size=size, agents=agents, planner=name,
                                         seed=seed, steps=steps, seconds=spent, **metrics))
                row = dict(mode=mode, size=size, agents=agents, planner=name,
                           ms=1e3 * sum(r[1] for r in runs) / sum(r[2] for r in runs))
                for key in runs[0][0]:
                    row[key] = statistics.mean(r[0][key] for r in runs)
                rows.append(row)
                print(" ".join(f"{k}={_fmt(v)}" for k, v in row.items()), flush=True)
    print("\n| on_target | size | agents | planner | CSR | ISR | ep_length | SoC | throughput "
          "| refused | ms per step |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        cells = [r["mode"], r["size"], r["agents"], r["planner"]] + [
            _fmt(r[k]) if k in r else "—" for k in ("CSR", "ISR", "ep_length", "SoC", "avg_throughput")]
        refused = f"{100 * r['refused'] / r['moves']:.2f} %" if r.get("moves") else "—"
        print("| " + " | ".join(str(c) for c in cells) + f" | {refused} | {r['ms']:.2f} |")
    for name in chosen:
        asked = sum(e.get("moves", 0) for e in episodes if e["planner"] == name)
        if asked:
            refused = sum(e["refused"] for e in episodes if e["planner"] == name)
            print(f"\n{name}: {refused} of {asked} moves refused by POGEMA "
                  f"({100 * refused / asked:.2f} %)")
    print("\nPer size class (mean over agent counts and seeds):")
    for mode in args.modes.split(","):
        for size in sorted({s for s, _ in cases}):
            sel = {p: [r for r in rows if r["mode"] == mode and r["size"] == size and r["planner"] == p]
                   for p in chosen}
            line = [f"{mode} {size}x{size}"]
            for p in chosen:
                for key in ("CSR", "ISR", "avg_throughput"):
                    if key in sel[p][0]:
                        line.append(f"{p} {key} {statistics.mean(r[key] for r in sel[p]):.3f}")
                line.append(f"{p} ms {statistics.mean(r['ms'] for r in sel[p]):.2f}")
            print("; ".join(line))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(episodes, f, indent=1)


def _peer(env):
    """The centralized peer (bench/pogema_peers.py: prioritized space-time A* over
    w9-pathfinding), imported only when asked for."""
    from pogema_peers import PrioritizedPeer
    return PrioritizedPeer(env)


def _fmt(v):
    return f"{v:.3f}" if isinstance(v, float) else str(v)


if __name__ == "__main__":
    sys.exit(main())
