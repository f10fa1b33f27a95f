"""The cost of stepping from Python: the scenario of the library's `large` example (1,000 robots
on 256x256, alpha 25 %, omega 1 %, seed 1) stepped through the bindings, timed per step as the
example times its Rust steps, to compare with

    RAYON_NUM_THREADS=1 cargo run --release -p rhoplan --example large \\
        1000 256 50 bfs window:adaptive repair 16 bounded

Run (the package installed, one core as the example):

    RAYON_NUM_THREADS=1 python crates/rhoplan-py/bench/step_overhead.py [STEPS]

It prints the median and mean of `sim.step()` alone, and of a step followed by reading
`sim.positions` (what a Python loop usually does), and the run's counts, which must equal the
example's (the same run).
"""

import statistics
import sys
import time

import rhoplan


def main():
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 50
    config = rhoplan.Config(width=256, height=256, robots=1000, change_rate=1, steps=steps,
                            planner="bfs", policy="window:adaptive", replanning="repair",
                            replan_horizon=16, bounded_search=True)
    t = time.perf_counter()
    sim = rhoplan.Simulation(config)
    setup = time.perf_counter() - t
    step_ms, loop_ms = [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        sim.step()
        t1 = time.perf_counter()
        positions = sim.positions
        t2 = time.perf_counter()
        step_ms.append((t1 - t0) * 1e3)
        loop_ms.append((t2 - t0) * 1e3)
    assert positions.shape == (1000, 2)
    m = sim.metrics
    print(f"1000 robots, 256×256, {steps} steps from Python: setup {setup * 1e3:.1f} ms, "
          f"step median {statistics.median(step_ms):.2f} ms, mean {statistics.mean(step_ms):.2f} ms; "
          f"step + positions median {statistics.median(loop_ms):.2f} ms, "
          f"mean {statistics.mean(loop_ms):.2f} ms")
    print(f"cs {m['cs']} cf {m['cf']} replans {m['replans']} safety waits {m['safety_waits']} "
          f"executed collisions {m['executed_collisions']} arrived {m['arrived']}/{m['robots']}")


if __name__ == "__main__":
    main()
