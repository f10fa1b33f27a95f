"""rhoplan.pogema.RhoplanPolicy inside POGEMA environments."""

import warnings

import numpy as np
import pytest

pogema = pytest.importorskip("pogema")
from pogema import GridConfig, pogema_v0  # noqa: E402

from rhoplan.pogema import RhoplanPolicy, _distinct_targets  # noqa: E402


def play(grid_config, **keys):
    """One episode: the policy's actions each step checked, POGEMA's final metrics."""
    env = pogema_v0(grid_config)
    obs, _ = env.reset()
    policy = RhoplanPolicy(env, **keys)
    while True:
        actions = policy.act(obs)
        assert len(actions) == grid_config.num_agents
        assert all(type(a) is int and 0 <= a <= 4 for a in actions)
        obs, _, terminated, truncated, infos = env.step(actions)
        if all(terminated) or all(truncated):
            return infos[0]["metrics"], policy


@pytest.mark.parametrize("start, target, action", [
    ((0, 0), (0, 3), 4),  # POGEMA's (row, column): column + 1 is action 4
    ((0, 3), (0, 0), 3),
    ((3, 0), (0, 0), 1),  # row - 1 is action 1
    ((0, 0), (3, 0), 2),
])
def test_actions_follow_pogemas_moves(start, target, action):
    rows = "....\n" * 4 if start[0] != target[0] else "....\n"
    grid_config = GridConfig(map=rows, agents_xy=[list(start)], targets_xy=[list(target)],
                             observation_type="MAPF", max_episode_steps=16, obs_radius=2)
    env = pogema_v0(grid_config)
    obs, _ = env.reset()
    policy = RhoplanPolicy(env)
    assert policy.act(obs) == [action]
    metrics, _ = play(grid_config)
    assert metrics["CSR"] == 1.0


@pytest.mark.parametrize("on_target", ["finish", "nothing", "restart"])
@pytest.mark.parametrize("collisions", ["priority", "block_both", "soft"])
def test_every_mode_and_collision_rule(on_target, collisions):
    """On an easy instance every agent reaches its target (lifelong: keeps reaching new
    ones), whatever POGEMA's rules."""
    warnings.simplefilter("ignore")
    grid_config = GridConfig(size=16, num_agents=8, density=0.25, seed=3,
                             max_episode_steps=64, observation_type="MAPF",
                             on_target=on_target, collision_system=collisions)
    metrics, policy = play(grid_config)
    if on_target == "restart":
        assert metrics["avg_throughput"] > 0.2
    else:
        assert metrics["CSR"] == 1.0 and metrics["ISR"] == 1.0
    assert policy.resyncs >= 1


def test_soft_rules_accept_rhoplans_moves():
    """POGEMA's soft rule forbids what rhoplan forbids (vertex and swap collisions): with
    agents staying on their targets the environment follows the simulation to the end, and
    the policy never has to start again."""
    grid_config = GridConfig(size=32, num_agents=32, density=0.25, seed=5,
                             max_episode_steps=128, observation_type="MAPF",
                             on_target="nothing", collision_system="soft")
    metrics, policy = play(grid_config)
    assert policy.resyncs == 1
    assert metrics["CSR"] == 1.0
    assert policy.simulation.metrics["executed_collisions"] == 0


@pytest.mark.parametrize("collisions, rule", [
    ("priority", "index_order"), ("block_both", "never"), ("soft", "any")])
@pytest.mark.parametrize("on_target", ["finish", "restart"])
def test_the_plan_makes_only_moves_pogema_executes(collisions, rule, on_target):
    """The policy plans under the following rule of the environment's collision system, so
    that POGEMA refuses none of its moves; planned as under the soft rule, POGEMA's priority
    and block_both rules refuse some."""
    warnings.simplefilter("ignore")
    grid_config = GridConfig(size=20, num_agents=48, density=0.3, seed=2,
                             max_episode_steps=80, observation_type="MAPF",
                             on_target=on_target, collision_system=collisions)
    _, policy = play(grid_config)
    assert (policy.simulation.config.following or "any") == rule
    assert policy.moves > 200 and policy.refused == 0, (policy.moves, policy.refused)
    if rule != "any":
        with pytest.warns(UserWarning, match="may refuse"):
            _, careless = play(grid_config, following="any")
        assert careless.refused > careless.moves // 50, (careless.moves, careless.refused)


def test_the_policy_reads_the_environment_not_the_observation():
    grid_config = GridConfig(size=16, num_agents=4, density=0.2, seed=1,
                             observation_type="POMAPF", max_episode_steps=64)
    metrics, _ = play(grid_config)
    assert metrics["CSR"] == 1.0


def test_repeated_targets_are_told_apart():
    grid = np.zeros((3, 3), dtype=bool)
    grid[1, 1] = True
    targets = np.array([[0, 0], [2, 2], [0, 0], [0, 0]])
    out = _distinct_targets(grid, targets)
    assert out[:2].tolist() == [[0, 0], [2, 2]]
    assert len({tuple(t) for t in out.tolist()}) == 4
    assert all(not grid[y, x] for x, y in out.tolist())
    # The nearest free cells that are nobody's target: (1, 0) and (0, 1), in that order.
    assert out[2:].tolist() == [[1, 0], [0, 1]]


def test_lifelong_mode_keeps_pogemas_targets():
    """In POGEMA's lifelong mode POGEMA draws the new targets: the simulation runs with
    lifelong tasks given from outside (it never draws its own), and the scale profile is a
    keyword like any other (with the lifelong tasks asked for, its lifelong settings: the
    lacam layer, window:1)."""
    warnings.simplefilter("ignore")
    grid_config = GridConfig(size=16, num_agents=8, density=0.25, seed=3,
                             max_episode_steps=64, observation_type="MAPF",
                             on_target="restart")
    metrics, policy = play(grid_config, tasks="lifelong", profile="scale")
    config = policy.simulation.config
    assert config.tasks == "lifelong" and config.planner == "astar" and config.motion == "lacam"
    assert config.policy == "window:1"
    assert metrics["avg_throughput"] > 0.2
    env = pogema_v0(grid_config)
    env.reset()
    state = env.unwrapped.grid
    policy = RhoplanPolicy(env)
    policy.act()
    r = state.config.obs_radius
    expected = (np.asarray(state.finishes_xy)[:, ::-1] - r).tolist()
    assert policy.simulation.targets.tolist() == expected


def test_a_room_with_one_free_cell_is_solved():
    """11 agents in a 12-cell room (a sliding puzzle). Under POGEMA's soft collision rule a
    train of agents moves, each into the cell the one ahead leaves, and under priority one
    behind a lower index: the default policy brings every agent home; the paper's safety check
    (motion="hold") cannot. Under block_both only an agent next to the free cell can move, one
    a step, and the plan must solve the sliding puzzle itself (rhoplan's robots stay on their
    targets, where POGEMA's finished agents leave): its stall search finds that in 4 of the 6
    rooms within its budget."""
    warnings.simplefilter("ignore")
    cells = [(r, c) for r in range(3) for c in range(4)]
    rng = np.random.default_rng(1)
    solved = {("soft", "lacam"): 0, ("soft", "hold"): 0, ("priority", "lacam"): 0,
              ("block_both", "lacam"): 0}
    for _ in range(6):
        starts, goals = rng.permutation(12)[:11], rng.permutation(12)[:11]
        for collisions, motion in solved:
            grid_config = GridConfig(map="....\n....\n....\n", observation_type="MAPF",
                                     agents_xy=[list(cells[i]) for i in starts],
                                     targets_xy=[list(cells[i]) for i in goals],
                                     max_episode_steps=64, obs_radius=2,
                                     collision_system=collisions)
            keys = {} if motion == "lacam" else {"motion": "hold"}
            metrics, policy = play(grid_config, **keys)
            solved[collisions, motion] += metrics["CSR"]
            if motion == "lacam":
                assert policy.refused == 0
    assert solved["soft", "lacam"] == 6 and solved["priority", "lacam"] == 6, solved
    assert solved["soft", "hold"] < 6, solved
    assert solved["block_both", "lacam"] >= 4, solved


def test_a_swap_in_a_corridor_with_one_pocket():
    """Two agents swap ends of a corridor with one side pocket: one waits in the pocket."""
    grid_config = GridConfig(map=".......\n###.###\n", agents_xy=[[0, 0], [0, 6]],
                             targets_xy=[[0, 6], [0, 0]], observation_type="MAPF",
                             max_episode_steps=64, obs_radius=2)
    metrics, _ = play(grid_config)
    assert metrics["CSR"] == 1.0, metrics


def test_restart_mode_gives_new_targets_in_place():
    """In POGEMA's lifelong mode a finished agent's new target goes into the running
    simulation as its next task: far fewer new simulations than steps, and the running
    simulation counts the tasks it was given."""
    warnings.simplefilter("ignore")
    # POGEMA's default collision rule (priority), which the plan obeys: no move refused.
    grid_config = GridConfig(size=20, num_agents=24, density=0.2, seed=7,
                             max_episode_steps=96, observation_type="MAPF",
                             on_target="restart")
    env = pogema_v0(grid_config)
    obs, _ = env.reset()
    policy = RhoplanPolicy(env)
    finished = 0
    while True:
        obs, _, terminated, truncated, infos = env.step(policy.act(obs))
        if policy.simulation is not None:
            finished = max(finished, int(policy.simulation.metrics.get("tasks_finished", 0)))
        if all(terminated) or all(truncated):
            break
    metrics = infos[0]["metrics"]
    assert metrics["avg_throughput"] > 0.3, metrics
    assert policy.resyncs <= 96 // 8, policy.resyncs
    # The running simulation counted the tasks it was given.
    assert finished > 0
    sim = policy.simulation
    assert sim.config.tasks == "lifelong"


def test_an_agent_given_anothers_target_waits_on_a_stand_in_without_a_new_simulation():
    """Lifelong targets POGEMA gives two agents at once: the later agent heads for a stand-in
    next to it and, once on it with the target free, takes the target in place; the one
    simulation runs the whole episode and both agents go on finishing targets."""
    warnings.simplefilter("ignore")
    # Agent 1's second target, (1, 3), is agent 0's first: agent 1 gets it at step 1, while
    # agent 0 is still on its way there.
    grid_config = GridConfig(map=".......\n.......\n.......", agents_xy=[[1, 0], [1, 6]],
                             targets_xy=[[[1, 3], [0, 6], [2, 0], [0, 0]],
                                         [[1, 5], [1, 3], [2, 6], [0, 3]]],
                             on_target="restart", collision_system="soft", obs_radius=2,
                             observation_type="MAPF", max_episode_steps=24)
    env = pogema_v0(grid_config)
    obs, _ = env.reset()
    policy = CentralizedPolicy(env)
    shared, reached = 0, set()
    while True:
        obs, _, terminated, truncated, infos = env.step(policy.act(obs))
        targets = [tuple(o["global_target_xy"]) for o in obs]
        shared += targets[0] == targets[1]
        reached |= {tuple(o["global_xy"]) for o in obs}
        if all(terminated) or all(truncated):
            break
    assert shared > 0                      # the two did share a target
    assert (1 + 2, 3 + 2) in reached       # (1, 3) behind the border of obs_radius cells
    assert policy.resyncs == 1, policy.resyncs
    assert infos[0]["metrics"]["avg_throughput"] >= 8 / 24, infos[0]["metrics"]


def test_the_pettingzoo_parallel_api():
    """With GridConfig(integration="PettingZoo") the environment is PettingZoo's parallel
    one: observations and actions are dicts by agent name, finished agents leave."""
    warnings.simplefilter("ignore")
    grid_config = GridConfig(size=12, num_agents=6, density=0.2, seed=2, obs_radius=3,
                             max_episode_steps=64, integration="PettingZoo")
    env = pogema_v0(grid_config)
    observations, _ = env.reset()
    policy = RhoplanPolicy(env)
    steps = 0
    while env.agents:
        actions = policy.act(observations)
        assert set(actions) == set(observations)
        assert all(type(a) is int and 0 <= a <= 4 for a in actions.values())
        observations, _, terminated, truncated, _ = env.step(actions)
        steps += 1
    # Every agent reached its target before the episode's end (none truncated).
    assert steps < 64 and all(terminated.values()), (steps, terminated)



# --- The decentralized policy, and both policies built without the environment -------------

from rhoplan.pogema import CentralizedPolicy, DecentralizedPolicy, toolbox_entries  # noqa: E402


def play_observed(grid_config, policy, blind=False):
    """One episode that gives the policy only the observations (with ``blind``, each one's
    ``global_obstacles`` replaced by zeros of its shape); POGEMA's metrics and the actions."""
    env = pogema_v0(grid_config)
    obs, _ = env.reset()
    trail = []
    while True:
        if blind:
            obs = [dict(o, global_obstacles=np.zeros_like(o["global_obstacles"])) for o in obs]
        actions = policy.act(obs)
        trail.append(actions)
        obs, _, terminated, truncated, infos = env.step(actions)
        if all(terminated) or all(truncated):
            return infos[0]["metrics"], trail


@pytest.mark.parametrize("on_target", ["finish", "nothing", "restart"])
@pytest.mark.parametrize("collisions", ["priority", "block_both", "soft"])
def test_the_decentralized_policy_plans_on_the_observations(on_target, collisions):
    """Built from keywords alone, it plays on the observations: every agent home (lifelong:
    tasks finished), no move refused, and the same actions when the global map is hidden
    from it (it reads only that map's size)."""
    warnings.simplefilter("ignore")
    grid_config = GridConfig(size=16, num_agents=12, density=0.25, seed=3, obs_radius=3,
                             max_episode_steps=64, observation_type="MAPF",
                             on_target=on_target, collision_system=collisions)
    policy = DecentralizedPolicy(collision_system=collisions, on_target=on_target)
    metrics, trail = play_observed(grid_config, policy)
    if on_target == "restart":
        assert metrics["avg_throughput"] > 0.2, metrics
    else:
        assert metrics["CSR"] == 1.0, metrics
    assert policy.refused == 0 and policy.moves > 50, (policy.moves, policy.refused)
    config = policy.simulation.config
    assert config.visibility == 3.0 and config.communication == 3.0
    assert config.unseen_cells == "free"
    policy.reset_states()
    _, blind = play_observed(grid_config, policy, blind=True)
    assert blind == trail


@pytest.mark.parametrize("on_target", ["finish", "restart"])
def test_the_decentralized_policy_under_the_pettingzoo_parallel_api(on_target):
    """POGEMA's PettingZoo environment gives arrays: the policy takes each agent's own cell
    and target from the environment and its window from the array, and plays exactly as on
    the MAPF observations of the same episode."""
    warnings.simplefilter("ignore")
    grid_config = GridConfig(size=14, num_agents=10, density=0.25, seed=5, obs_radius=3,
                             max_episode_steps=48, observation_type="MAPF",
                             on_target=on_target, collision_system="priority")
    _, trail = play_observed(grid_config, DecentralizedPolicy(on_target=on_target))
    env = pogema_v0(grid_config.copy(update=dict(integration="PettingZoo",
                                                 observation_type="default")))
    observations, _ = env.reset()
    policy = DecentralizedPolicy(env)
    parallel = []
    while env.agents and len(parallel) < len(trail):
        actions = policy.act(observations)
        assert set(actions) == set(observations)
        parallel.append([actions.get(f"player_{k}", 0) for k in range(10)])
        observations, _, _, _, _ = env.step(actions)
    assert parallel == trail
    assert policy.refused == 0 and policy.moves > 50


def test_a_known_map_is_the_baselines_setting():
    """With ``known_map`` the agents know the static obstacles from the start (beliefs from
    the true map); their plans change, and the map then matters (hiding it changes them)."""
    warnings.simplefilter("ignore")
    grid_config = GridConfig(size=24, num_agents=16, density=0.3, seed=8, obs_radius=3,
                             max_episode_steps=96, observation_type="MAPF")
    _, exploring = play_observed(grid_config, DecentralizedPolicy())
    known = DecentralizedPolicy(known_map=True)
    metrics, informed = play_observed(grid_config, known)
    assert metrics["CSR"] == 1.0 and known.refused == 0
    # "initial", the default (a key at its default reads as None)
    assert known.simulation.config.unseen_cells in (None, "initial")
    assert informed != exploring
    known.reset_states()
    _, blind = play_observed(grid_config, known, blind=True)
    assert blind != informed


def test_what_the_decentralized_policy_sees_matters():
    """Unlike the centralized policy, its plans change with obs_radius (and the
    communication radius), and the centralized policy's do not."""
    warnings.simplefilter("ignore")
    runs = {}
    for radius in (2, 8):
        grid_config = GridConfig(size=32, num_agents=32, density=0.3, seed=4, obs_radius=radius,
                                 max_episode_steps=128, observation_type="MAPF")
        runs["dec", radius] = play_observed(grid_config, DecentralizedPolicy())[1]
        runs["cen", radius] = play_observed(grid_config, CentralizedPolicy())[1]
        runs["alone", radius] = play_observed(grid_config,
                                              DecentralizedPolicy(communication=0))[1]
    assert runs["cen", 2] == runs["cen", 8]
    assert runs["dec", 2] != runs["dec", 8]
    assert runs["alone", 8] != runs["dec", 8]


def test_the_centralized_policy_reads_mapf_observations_as_the_environment():
    """Without the environment the centralized policy reads the same state from POGEMA's
    MAPF observations: the same actions, step by step."""
    warnings.simplefilter("ignore")
    for on_target in ("finish", "restart"):
        grid_config = GridConfig(size=20, num_agents=24, density=0.25, seed=6,
                                 max_episode_steps=80, observation_type="MAPF",
                                 on_target=on_target)
        env = pogema_v0(grid_config)
        obs, _ = env.reset()
        with_env = CentralizedPolicy(env)
        alone = CentralizedPolicy(on_target=on_target)
        for _ in range(80):
            actions = with_env.act(obs)
            assert alone.act(obs) == actions
            obs, _, terminated, truncated, _ = env.step(actions)
            if all(terminated) or all(truncated):
                break


def test_bad_policy_input_is_a_clear_error():
    with pytest.raises(ValueError, match="collision_system"):
        DecentralizedPolicy(collision_system="hard")
    with pytest.raises(ValueError, match="on_target"):
        CentralizedPolicy(on_target="vanish")
    with pytest.raises(ValueError, match="config"):
        DecentralizedPolicy(42)
    env = pogema_v0(GridConfig(size=8, num_agents=2, observation_type="POMAPF"))
    obs, _ = env.reset()
    with pytest.raises(ValueError, match="observation_type"):
        DecentralizedPolicy().act(obs)
    with pytest.raises(ValueError, match="observation_type"):
        DecentralizedPolicy(env).act(obs)
    arrays = pogema_v0(GridConfig(size=8, num_agents=2, observation_type="default"))
    obs, _ = arrays.reset()
    with pytest.raises(ValueError, match="arrays, which carry no position"):
        DecentralizedPolicy().act(obs)
    with pytest.raises(ValueError, match="known_map: True or False"):
        DecentralizedPolicy(known_map="yes")
    with pytest.warns(UserWarning, match="on_target: no effect with an environment"):
        CentralizedPolicy(env, on_target="restart")


def test_pogema_toolbox_registry_entries():
    """``toolbox_entries`` registers both policies as pogema-toolbox expects: built from an
    algorithm config made of keywords (the toolbox's own keys among them), then
    ``reset_states`` and ``act(observations)`` each episode."""
    warnings.simplefilter("ignore")

    class Registry:
        algorithms = {}

        @classmethod
        def register_algorithm(cls, name, make, make_config=None, preprocessing=None):
            cls.algorithms[name] = (make, make_config)

    toolbox_entries(Registry)
    assert set(Registry.algorithms) == {"rhoplan-centralized", "rhoplan-decentralized"}
    grid_config = GridConfig(size=16, num_agents=8, density=0.25, seed=3,
                             max_episode_steps=64, observation_type="MAPF")
    for name, (make, make_config) in Registry.algorithms.items():
        config = make_config(name=name, num_process=1, parallel_backend="sequential",
                             preprocessing=None, refine_rounds=10)
        assert config.name == name and config.preprocessing is None
        algo = make(config)
        algo.reset_states()
        metrics, _ = play_observed(grid_config, algo)
        assert metrics["CSR"] == 1.0, (name, metrics)


def test_the_centralized_policy_plans_the_crowd_jointly_under_the_soft_rule():
    """Under POGEMA's soft rule the centralized policy takes the joint layer: over the whole
    plan with one target per agent, over a window in lifelong mode (unless a window is
    given); under priority (a rule the joint layer does not keep), or with a motion layer
    given, the lacam layer (or the one given)."""
    warnings.simplefilter("ignore")
    layers = {}
    for collisions, on_target, keys in [("soft", "nothing", {}), ("soft", "finish", {}),
                                        ("priority", "nothing", {}), ("soft", "restart", {}),
                                        ("priority", "restart", {}),
                                        ("soft", "restart", {"plan_window": 12}),
                                        ("soft", "nothing", {"motion": "pibt"})]:
        grid_config = GridConfig(size=16, num_agents=12, density=0.25, seed=3,
                                 max_episode_steps=64, observation_type="MAPF",
                                 on_target=on_target, collision_system=collisions)
        policy = CentralizedPolicy(collision_system=collisions, on_target=on_target, **keys)
        metrics, _ = play_observed(grid_config, policy)
        config = policy.simulation.config
        layers[collisions, on_target, tuple(keys)] = config.motion, config.plan_window
        assert policy.refused == 0
        if on_target != "restart":
            assert metrics["CSR"] == 1.0, (collisions, on_target, metrics)
        else:
            assert metrics["avg_throughput"] > 0.5, (collisions, metrics)
    window = CentralizedPolicy.LIFELONG_WINDOW
    assert layers == {("soft", "nothing", ()): ("joint", None),
                      ("soft", "finish", ()): ("joint", None),
                      ("priority", "nothing", ()): ("lacam", None),
                      ("soft", "restart", ()): ("joint", window),
                      ("priority", "restart", ()): ("lacam", None),
                      ("soft", "restart", ("plan_window",)): ("joint", 12),
                      ("soft", "nothing", ("motion",)): ("pibt", None)}
