"""rhoplan.Simulation, the map readers and validate: the command's results from Python."""

import gc
import threading

import numpy as np
import pytest

import rhoplan
from conftest import MAPS, cli_error, load_json

MAP = MAPS / "random-32-32-10.map"
SCEN = MAPS / "random-32-32-10-random-1.scen"


def cli_run(cli, tmp_path, *flags):
    """`rhoplan run FLAGS --trace --metrics`: (trace, metrics file) as dicts."""
    trace, metrics = tmp_path / "t.json", tmp_path / "m.json"
    done = cli("run", *flags, "--quiet", "--trace", trace, "--metrics", metrics)
    assert done.returncode == 0, done.stderr
    return load_json(trace), load_json(metrics)


def assert_echo(config, echoed):
    """`config` is the config the command echoes in metrics.json (the keys it leaves out at
    their default are None)."""
    mine = config.to_dict()
    assert mine == {k: echoed.get(k) for k in rhoplan.Config.keys()}


def test_same_seed_same_run_as_the_command(cli, tmp_path):
    """The same settings give, step by step, the positions the command's trace holds (the
    whole trace is the same), and the same totals."""
    trace, metrics = cli_run(cli, tmp_path, "--seed", "7", "--robots", "25", "--steps", "60",
                             "--change-rate", "10")
    sim = rhoplan.Simulation(rhoplan.Config(seed=7, robots=25, steps=60, change_rate=10),
                             trace=True)
    for step in trace["steps"]:
        sim.step()
        assert sim.positions.tolist() == step["positions"]
    assert sim.trace() == trace
    assert sim.metrics == metrics["metrics"]
    assert_echo(sim.config, metrics["config"])
    # Another seed is another run.
    other = rhoplan.Simulation(rhoplan.Config(seed=8, robots=25, steps=60, change_rate=10))
    other.run()
    assert other.positions.tolist() != trace["steps"][-1]["positions"]


def test_map_and_scenario_as_the_command(cli, tmp_path):
    """read_map/read_scen arrays into Simulation give the run of `--map --scen`, and a config
    file's [map] table gives it too."""
    flags = ["--map", MAP, "--scen", SCEN, "--robots", "30", "--dynamic-share", "50",
             "--change-rate", "2", "--steps", "50", "--seed", "3"]
    trace, metrics = cli_run(cli, tmp_path, *flags)
    grid = rhoplan.read_map(MAP)
    assert grid.shape == (32, 32) and grid.dtype == np.bool_
    assert [[x, y] for y, x in zip(*np.nonzero(grid))] == trace["obstacles"]
    starts, goals = rhoplan.read_scen(SCEN, grid)
    config = rhoplan.Config(dynamic_share=50, change_rate=2, steps=50, seed=3)
    sim = rhoplan.Simulation(config, grid, starts[:30], goals[:30], trace=True)
    sim.run()
    assert sim.trace() == trace
    assert sim.metrics == metrics["metrics"]
    assert_echo(sim.config, metrics["config"])
    toml = tmp_path / "c.toml"
    toml.write_text(f'[map]\nfile = "{MAP}"\nscen = "{SCEN}"\n[simulation]\nrobots = 30\n'
                    "dynamic_share = 50\nchange_rate = 2\nsteps = 50\nseed = 3\n")
    from_file = rhoplan.Simulation(rhoplan.Config.from_toml(toml), trace=True)
    from_file.run()
    assert from_file.trace() == trace


def test_input_errors_are_the_commands(cli, tmp_path):
    bad_map = tmp_path / "bad.map"
    bad_map.write_text("type octile\nheight 2\nwidth 3\nmap\n..\n...\n")
    expected = cli_error(cli("run", "--map", bad_map, "--quiet"))
    with pytest.raises(ValueError) as raised:
        rhoplan.read_map(bad_map)
    assert str(raised.value) == expected
    bad_scen = tmp_path / "bad.scen"
    bad_scen.write_text("version 1\n0\trandom-32-32-10.map\t33\t32\t0\t0\t5\t5\t7.07\n")
    expected = cli_error(cli("run", "--map", MAP, "--scen", bad_scen, "--quiet"))
    with pytest.raises(ValueError) as raised:
        rhoplan.read_scen(bad_scen, rhoplan.read_map(MAP))
    assert str(raised.value) == expected.replace(f"{MAP}: ", "")
    expected = cli_error(cli("run", "--robots", "2000", "--quiet"))
    with pytest.raises(ValueError) as raised:
        rhoplan.Simulation(rhoplan.Config(robots=2000))
    assert str(raised.value) == expected
    with pytest.raises(ValueError, match="^cannot read "):
        rhoplan.read_map(tmp_path / "none.map")


def test_bad_arrays_are_named():
    grid = np.zeros((4, 5), dtype=bool)
    grid[1, 2] = True
    cases = [
        (dict(starts=[[2, 1]], targets=[[0, 0]]), "robot 0: start (2, 1) is on an obstacle"),
        (dict(starts=[[0, 0]], targets=[[5, 0]]), "robot 0: target (5, 0) is off the map"),
        (dict(starts=[[-1, 0]], targets=[[1, 1]]), "robot 0: start (-1, 0) is off the map"),
        (dict(starts=[[0, 0], [0, 0]], targets=[[1, 1], [3, 3]]),
         "robots 0 and 1 have the same start (0, 0)"),
        (dict(starts=[[0, 0]], targets=None), "starts and targets go together"),
        (dict(starts=[[0, 0, 0]], targets=[[1, 1, 1]]), "starts must be an (n, 2) array"),
        (dict(starts=[[0, 0]], targets=[[1, 1], [2, 2]]), "1 starts but 2 targets"),
    ]
    for arrays, message in cases:
        with pytest.raises(ValueError) as raised:
            rhoplan.Simulation(rhoplan.Config(), grid, **arrays)
        assert str(raised.value).startswith(message), (arrays, raised.value)
    with pytest.raises(ValueError, match="need a grid"):
        rhoplan.Simulation(rhoplan.Config(), starts=[[0, 0]], targets=[[1, 1]])
    with pytest.raises(ValueError, match="the map is empty"):
        rhoplan.Simulation(rhoplan.Config(), np.zeros((0, 3), dtype=bool))


def test_coordinates_are_whole_numbers_or_refused():
    """Whole numbers in any integer or float dtype are cells; a fractional, infinite, complex
    or non-numeric coordinate is refused with the row, never truncated."""
    grid = np.zeros((4, 5), dtype=bool)
    ok = rhoplan.Simulation(rhoplan.Config(), grid, starts=np.array([[0.0, 0.0]]),
                            targets=np.array([[3, 2]], dtype=np.uint8))
    assert ok.positions.tolist() == [[0, 0]] and ok.targets.tolist() == [[3, 2]]
    cases = [
        (dict(starts=[[0.5, 0]], targets=[[1, 1]]),
         "starts: row 0 is (0.5, 0): coordinates must be whole numbers"),
        (dict(starts=[[0, 0], [1, 0]], targets=[[1, 1], [2, float("inf")]]),
         "targets: row 1 is (2, inf): coordinates must be whole numbers"),
        (dict(starts=[[0, 0]], targets=[[1 + 2j, 1]]), "targets must be whole numbers"),
        (dict(starts=[["a", "b"]], targets=[[1, 1]]), "starts must be whole numbers"),
        (dict(starts=[[True, False]], targets=[[1, 1]]), "starts must be whole numbers"),
        (dict(starts=[], targets=[]), "starts must be an (n, 2) array of (x, y) rows, not of "
                                      "shape (0,)"),
    ]
    for arrays, message in cases:
        with pytest.raises(ValueError) as raised:
            rhoplan.Simulation(rhoplan.Config(), grid, **arrays)
        assert str(raised.value).startswith(message), (arrays, raised.value)
    with pytest.raises(ValueError, match=r"^tasks: row 0 is \(1.25, 2\)"):
        rhoplan.Simulation(rhoplan.Config(tasks="lifelong"), grid, starts=[[0, 0]],
                           targets=[[1, 1]], tasks=[[1.25, 2]])


def test_deep_nesting_is_a_value_error_not_a_crash():
    """A value nested thousands deep (the conversion would recurse that deep) is refused."""
    deep = 1
    for _ in range(100_000):
        deep = [deep]
    with pytest.raises(ValueError, match="nested more than 32 deep"):
        rhoplan.validate({"format": "rhoplan-trace", "steps": deep})
    with pytest.raises(ValueError, match="^range_table: lists, tuples or dicts nested"):
        rhoplan.Config(range_table=deep)


def test_state_is_properties_and_actions_are_methods():
    """positions, targets, grid, paths, metrics, time, robots, config read the state now;
    step, run and trace() act or export."""
    grid = np.zeros((4, 5), dtype=bool)
    sim = rhoplan.Simulation(rhoplan.Config(steps=5), grid, starts=[[0, 0]], targets=[[4, 3]])
    for name in ("positions", "targets", "grid", "paths", "metrics", "time", "robots",
                 "config"):
        assert isinstance(getattr(type(sim), name), property) or not callable(
            getattr(sim, name)), name
    assert sim.paths[0].tolist()[0] == [0, 0] and len(sim.paths[0]) == 8


def test_arrays_are_copies():
    """Arrays are new arrays that own their data: changing one changes nothing else, and they
    outlive the simulation."""
    sim = rhoplan.Simulation(rhoplan.Config(robots=10, steps=30))
    sim.run(5)
    positions, targets, grid, paths = sim.positions, sim.targets, sim.grid, sim.paths
    kept = positions.copy(), targets.copy(), grid.copy()
    again = sim.positions
    assert again is not positions and not np.shares_memory(again, positions)
    positions[:] = -1
    grid[:] = True
    paths[0][:] = -1
    assert (sim.positions == kept[0]).all() and (sim.grid == kept[2]).all()
    assert (sim.paths[0][0] == kept[0][0]).all()
    del sim, again
    gc.collect()
    assert (targets == kept[1]).all() and (positions == -1).all() and grid.all()
    for a in (targets, kept[1]):
        assert a.dtype == np.int64 and a.shape == (10, 2) and a.flags.c_contiguous


def test_step_returns_scalars_and_arrays_come_whole_from_rust():
    """The binding adds no per-robot Python work: a step's result is the same dozen scalars
    whatever the robot count, and positions are one array made in Rust (not a list of rows
    turned into an array)."""
    small = rhoplan.Simulation(rhoplan.Config(robots=5, width=64, height=64))
    large = rhoplan.Simulation(rhoplan.Config(robots=1000, width=256, height=256,
                                              change_rate=1, policy="window:adaptive",
                                              replanning="repair", replan_horizon=16,
                                              bounded_search=True))
    a, b = small.step(), large.step()
    assert list(a) == list(b) and all(type(v) in (int, float) for v in b.values())
    positions = large.positions
    assert positions.shape == (1000, 2) and positions.base is not None
    assert not isinstance(positions.base, (np.ndarray, list))
    assert type(positions.base).__module__ != "numpy"


def test_paths_start_at_the_robots_and_move_one_cell():
    sim = rhoplan.Simulation(rhoplan.Config(robots=15, steps=40))
    sim.run(10)
    positions, targets, grid = sim.positions, sim.targets, sim.grid
    for k, path in enumerate(sim.paths):
        assert (path[0] == positions[k]).all()
        assert (np.abs(np.diff(path, axis=0)).sum(axis=1) <= 1).all()
        assert not grid[path[:, 1], path[:, 0]][:1].any()
        if sim.metrics["not_arrived"] and k not in sim.metrics["not_arrived"]:
            assert (path[-1] == targets[k]).all()


def test_validate_judges_traces():
    sim = rhoplan.Simulation(rhoplan.Config(robots=10, steps=30), trace=True)
    sim.run()
    trace = sim.trace()
    report = rhoplan.validate(trace)
    assert report["valid"] and report["steps"] == 30 and report["robots"] == 10
    assert report["summary"] == "valid: 10 robots, 30 steps, no violations"
    x, y = trace["steps"][4]["positions"][3]
    trace["steps"][5]["positions"][3] = [x + 2, y] if x + 2 < 50 else [x - 2, y]
    report = rhoplan.validate(trace)
    assert not report["valid"]
    assert any(v.startswith("step 6, robot 3: moves from") for v in report["violations"]), report
    with pytest.raises(ValueError, match="^not a valid trace: missing field `steps`"):
        rhoplan.validate({k: v for k, v in trace.items() if k != "steps"})
    with pytest.raises(ValueError, match="^not a rhoplan trace"):
        rhoplan.validate({**trace, "format": "other"})
    with pytest.raises(ValueError, match="records no trace"):
        rhoplan.Simulation().trace()


def test_threads_share_a_simulation():
    sim = rhoplan.Simulation(rhoplan.Config(robots=40, steps=100))
    reads = []

    def work():
        for _ in range(20):
            sim.step()
            reads.append(sim.positions.shape)

    threads = [threading.Thread(target=work) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sim.time == 60 and sim.metrics["steps"] == 60
    assert reads == [(40, 2)] * 60 and sim.metrics["executed_collisions"] == 0


def test_run_defaults_to_the_configured_steps():
    sim = rhoplan.Simulation(rhoplan.Config(steps=12))
    assert sim.run()["steps"] == 12 and sim.time == 12
    assert sim.run()["steps"] == 12
    assert sim.run(3)["steps"] == 15
    assert repr(sim) == "rhoplan.Simulation(20 robots, 50×50 map, t = 15)"


def test_lifelong_tasks_as_the_command(cli, tmp_path):
    """A lifelong run of 20 robots gives, step by step, the command's positions, finished
    tasks and new targets (sim.targets is read anew at each call), and its totals."""
    trace, metrics = cli_run(cli, tmp_path, "--seed", "4", "--robots", "20", "--steps", "100",
                             "--tasks", "lifelong")
    config = rhoplan.Config(seed=4, robots=20, steps=100, tasks="lifelong")
    sim = rhoplan.Simulation(config, trace=True)
    finished = 0
    for step in trace["steps"]:
        targets = sim.targets
        row = sim.step()
        assert sim.positions.tolist() == step["positions"]
        tasks = step.get("tasks", [])
        assert row["tasks_finished"] == len(tasks)
        for task in tasks:
            assert sim.positions[task["robot"]].tolist() == targets[task["robot"]].tolist()
            targets[task["robot"]] = task["target"]
        assert sim.targets.tolist() == targets.tolist()
        finished += len(tasks)
    assert finished > 0
    assert trace["info"]["tasks"] == "lifelong"
    assert sim.trace() == trace
    totals = sim.metrics
    assert totals == metrics["metrics"]
    assert totals["tasks_finished"] == finished and totals["throughput"] == finished / 100
    assert 0 < totals["throughput"] <= totals["throughput_bound"]
    assert_echo(sim.config, metrics["config"])
    assert rhoplan.validate(trace)["valid"]


def test_lifelong_tasks_with_the_scale_profile_as_the_command(cli, tmp_path):
    trace, metrics = cli_run(cli, tmp_path, "--profile", "scale", "--seed", "3", "--robots",
                             "40", "--steps", "60", "--tasks", "lifelong")
    sim = rhoplan.Simulation(rhoplan.Config(profile="scale", seed=3, robots=40, steps=60,
                                            tasks="lifelong"), trace=True)
    sim.run()
    assert sim.trace() == trace
    assert sim.metrics == metrics["metrics"] and sim.metrics["tasks_finished"] > 0
    assert_echo(sim.config, metrics["config"])


def test_lifelong_tasks_from_a_scen_as_the_command(cli, tmp_path):
    """With a .scen the command takes its goals after the robots' rows, then the robots'
    own, as the task list: a config file's [map] does the same, and so do the arrays."""
    flags = ["--map", MAP, "--scen", SCEN, "--robots", "20", "--change-rate", "0", "--steps",
             "80", "--seed", "2", "--tasks", "lifelong"]
    trace, metrics = cli_run(cli, tmp_path, *flags)
    toml = tmp_path / "c.toml"
    toml.write_text(f'[map]\nfile = "{MAP}"\nscen = "{SCEN}"\n[simulation]\nrobots = 20\n'
                    'change_rate = 0\nsteps = 80\nseed = 2\ntasks = "lifelong"\n')
    from_file = rhoplan.Simulation(rhoplan.Config.from_toml(toml), trace=True)
    from_file.run()
    assert from_file.trace() == trace
    assert from_file.metrics == metrics["metrics"]
    grid = rhoplan.read_map(MAP)
    starts, goals = rhoplan.read_scen(SCEN, grid)
    config = rhoplan.Config(change_rate=0, steps=80, seed=2, tasks="lifelong")
    sim = rhoplan.Simulation(config, grid, starts[:20], goals[:20],
                             tasks=np.concatenate([goals[20:], goals[:20]]), trace=True)
    sim.run()
    assert sim.trace() == trace
    first = next(s["tasks"] for s in trace["steps"] if s.get("tasks"))
    assert first[0]["target"] == goals[20].tolist()
    # Without the list the next targets are seeded draws: another run.
    drawn = rhoplan.Simulation(config, grid, starts[:20], goals[:20], trace=True)
    drawn.run()
    assert drawn.trace()["steps"] != trace["steps"]


def test_a_task_list_is_taken_in_order():
    """One robot in a corridor: its targets are the list's cells in order, then again from
    the first."""
    grid = np.zeros((1, 8), dtype=bool)
    config = rhoplan.Config(tasks="lifelong", change_rate=0, steps=60)
    sim = rhoplan.Simulation(config, grid, [[0, 0]], [[2, 0]],
                             tasks=np.array([[5, 0], [1, 0], [7, 0]], dtype=np.int32))
    seen = [sim.targets.tolist()]
    for _ in range(30):
        sim.step()
        if sim.targets.tolist() != seen[-1]:
            seen.append(sim.targets.tolist())
    assert [t[0] for t in seen[:5]] == [[2, 0], [5, 0], [1, 0], [7, 0], [5, 0]]
    assert sim.metrics["tasks_finished"] >= 4


def test_task_list_errors_name_the_row():
    grid = np.zeros((4, 5), dtype=bool)
    lifelong = rhoplan.Config(tasks="lifelong")
    arrays = dict(starts=[[0, 0]], targets=[[1, 1]])
    cases = [
        ([[1, 2], [5, 0]], "task 1: (5, 0) is off the map"),
        ([[1, 2], [2, 2], [0, -1]], "task 2: (0, -1) is off the map"),
        ([[1, 2, 3]], "tasks must be an (m, 2) array of (x, y) rows, not of shape (1, 3)"),
    ]
    for tasks, message in cases:
        with pytest.raises(ValueError) as raised:
            rhoplan.Simulation(lifelong, grid, tasks=tasks, **arrays)
        assert str(raised.value) == message
    # On a generated map too (50×50 by default).
    with pytest.raises(ValueError, match=r"^task 0: \(50, 3\) is off the map$"):
        rhoplan.Simulation(lifelong, tasks=[[50, 3]])
    with pytest.raises(ValueError, match='needs lifelong tasks: Config\\(tasks="lifelong"\\)'):
        rhoplan.Simulation(rhoplan.Config(), grid, tasks=[[1, 2]], **arrays)
    # An empty list is no list: seeded draws.
    config = lifelong.replace(robots=5, steps=20)
    a = rhoplan.Simulation(config, tasks=np.zeros((0, 2), dtype=np.int64), trace=True)
    b = rhoplan.Simulation(config, trace=True)
    a.run(), b.run()
    assert a.trace() == b.trace()


def test_tasks_given_from_outside():
    """external_tasks=True: a robot that finishes waits for give_task; the task given counts
    at the step just run, and the trace with it passes the validator. Bad calls name why."""
    grid = np.zeros((3, 6), dtype=bool)
    with pytest.raises(ValueError, match="need lifelong tasks"):
        rhoplan.Simulation(rhoplan.Config(), grid, starts=[[0, 0]], targets=[[2, 0]],
                           external_tasks=True)
    lifelong = rhoplan.Config(tasks="lifelong", steps=40, change_rate=0)
    with pytest.raises(ValueError, match="not both"):
        rhoplan.Simulation(lifelong, grid, starts=[[0, 0]], targets=[[2, 0]],
                           tasks=[[5, 2]], external_tasks=True)
    sim = rhoplan.Simulation(lifelong, grid, starts=[[0, 0], [0, 2]],
                             targets=[[2, 0], [5, 2]], external_tasks=True, trace=True)
    with pytest.raises(ValueError, match="only after a step"):
        sim.give_task(0, (5, 0))
    while (sim.positions[0] != sim.targets[0]).any():
        sim.step()
    # No task of its own: robot 0 keeps its target.
    sim.step()
    assert sim.targets[0].tolist() == [2, 0] and "tasks_finished" not in sim.metrics
    with pytest.raises(ValueError, match="robot 0: target \\(5, 2\\) is robot 1's target"):
        sim.give_task(0, (5, 2))
    with pytest.raises(ValueError, match=r"^target: row 0 is \(2.5, 0\): coordinates must be whole"):
        sim.give_task(0, (2.5, 0))
    with pytest.raises(ValueError, match="robot 0: target \\(-1, 0\\) is off the map"):
        sim.give_task(0, (-1, 0))
    sim.give_task(0, np.array([5, 0]))
    assert sim.targets[0].tolist() == [5, 0] and sim.metrics["tasks_finished"] == 1
    sim.run()
    assert rhoplan.validate(sim.trace())["valid"]


def test_once_runs_have_no_lifelong_totals():
    sim = rhoplan.Simulation(rhoplan.Config(steps=5))
    assert sim.step()["tasks_finished"] == 0
    totals = sim.run()
    assert not {"tasks_finished", "throughput", "throughput_bound"} & set(totals)
    assert "tasks" not in rhoplan.Simulation(rhoplan.Config(steps=1), trace=True).trace()["info"]


@pytest.mark.parametrize("plan", ["joint", "rehearsed"])
def test_joint_initial_plan_as_the_command(cli, tmp_path, plan):
    """Config(initial_plan="joint" or "rehearsed") plans the crowd together as --initial-plan
    does: the same trace and totals, the plan's report in the metrics, and no collision found
    at ω = 0."""
    flags = ("--seed", "5", "--robots", "40", "--size", "20x20", "--change-rate", "0",
             "--steps", "80", "--initial-plan", plan, "--refine-rounds", "30")
    trace, metrics = cli_run(cli, tmp_path, *flags)
    config = rhoplan.Config(seed=5, robots=40, width=20, height=20, change_rate=0, steps=80,
                            initial_plan=plan, refine_rounds=30)
    sim = rhoplan.Simulation(config, trace=True)
    sim.run()
    assert sim.trace() == trace
    assert sim.metrics == metrics["metrics"]
    report = sim.metrics["joint_plan"]
    assert report["planned"] == 40 and report["final_cost"] <= report["initial_cost"]
    assert report.get("rehearsed", False) == (plan == "rehearsed")
    assert sim.metrics["collisions_found"] == 0
    assert_echo(sim.config, metrics["config"])
    assert rhoplan.validate(trace)["valid"]


def test_obstacles_revealed_from_outside():
    """revealed_obstacles=True: an obstacle found on a robot's way is on the map at once, the
    robot goes round it, and the trace (marked) passes the validator. Bad calls name why."""
    grid = np.zeros((3, 7), dtype=bool)
    static = rhoplan.Config(change_rate=0, steps=30)
    plain = rhoplan.Simulation(static, grid, starts=[[0, 1]], targets=[[6, 1]])
    with pytest.raises(ValueError, match="made with revealed_obstacles=True"):
        plain.reveal_obstacles([[3, 1]])
    changing = rhoplan.Simulation(rhoplan.Config(), revealed_obstacles=True)
    with pytest.raises(ValueError, match="does not change by itself"):
        changing.reveal_obstacles([[0, 0]])
    sim = rhoplan.Simulation(static, grid, starts=[[0, 1]], targets=[[6, 1]], trace=True,
                             revealed_obstacles=True)
    sim.step()
    sim.reveal_obstacles(np.array([[3, 1]]))
    assert sim.grid[1, 3]
    with pytest.raises(ValueError, match=r"cell \(6, 1\) is robot 0's target"):
        sim.reveal_obstacles([[3, 0], [6, 1]])
    assert sim.grid[0, 3], "the cells before the bad one are revealed"
    with pytest.raises(ValueError, match=r"cell \(9, 1\) is off the map"):
        sim.reveal_obstacles([[9, 1]])
    with pytest.raises(ValueError, match=r"obstacle 1: \(-1, 1\) is off the map"):
        sim.reveal_obstacles([[2, 2], [-1, 1]])
    with pytest.raises(ValueError, match="whole"):
        sim.reveal_obstacles([[3.5, 2]])
    sim.run()
    trace = sim.trace()
    assert trace["info"]["revealed"] is True
    assert [3, 1] not in [s["positions"][0] for s in trace["steps"]]
    assert sim.positions.tolist() == [[6, 1]]
    assert rhoplan.validate(trace)["valid"]
