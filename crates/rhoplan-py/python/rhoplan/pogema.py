"""rhoplan as a planner inside a POGEMA environment.

``RhoplanPolicy(env)`` reads the obstacles, the agents and their targets of a POGEMA
environment (``pogema_v0(GridConfig(...))``, any ``observation_type``; the policy reads the
environment itself, so it plans with global knowledge), plans with a ``rhoplan.Simulation``
and returns POGEMA's actions, one per agent, each step::

    from pogema import pogema_v0, GridConfig
    from rhoplan.pogema import RhoplanPolicy

    env = pogema_v0(GridConfig(size=32, num_agents=64, density=0.25, seed=1,
                               observation_type="MAPF", max_episode_steps=128))
    obs, info = env.reset()
    policy = RhoplanPolicy(env)
    while True:
        obs, rewards, terminated, truncated, infos = env.step(policy.act(obs))
        if all(terminated) or all(truncated):
            break
    print(infos[0]["metrics"])      # POGEMA's CSR, ISR, ep_length (or SoC, throughput)

How POGEMA's rules are met:

- Coordinates: POGEMA's ``(x, y)`` is (row, column); rhoplan's is (column, row). Actions are
  POGEMA's ``GridConfig.MOVES``: 0 wait, 1 row - 1, 2 row + 1, 3 column - 1, 4 column + 1.
- Collision rules: rhoplan's motion has no vertex and no swap collision; whether a robot may
  move into a cell that another one leaves in the same step is its ``following`` rule, which
  the policy sets from the environment's ``collision_system``: ``"soft"`` allows it
  (``following="any"``), ``"priority"`` (POGEMA's default: agents move one by one in index
  order) only behind a lower index (``"index_order"``), ``"block_both"`` never (``"never"``).
  The plan then makes only moves POGEMA executes (with the motion layers ``pibt`` and
  ``lacam``, which honour the rule; with another layer, or with ``following`` given, the
  policy keeps the config's rule and warns once where it differs). ``moves`` counts the
  moves the policy asked for, ``refused`` those POGEMA did not make. Each step the policy
  compares the environment with its simulation, and where they differ (a move refused, an
  agent gone, a target changed other than by a finished lifelong task) it makes a new
  simulation from the environment as it is: rhoplan plans again from the real state, so
  nothing is lost but the kept resolutions. ``resyncs`` counts these.
- ``on_target="finish"``: an agent on its target leaves the map (POGEMA hides it); the policy
  drops it from the simulation. ``"nothing"``: agents stay; rhoplan keeps a robot on its
  target and plans the others around it (or moves it aside and back). ``"restart"``
  (lifelong): POGEMA gives the agent a new target; the policy follows it. Two agents given
  the same target (possible in lifelong mode; rhoplan needs distinct targets) are told apart:
  the later one heads for the nearest free cell that is nobody's target until the first has
  arrived and moved on. POGEMA draws each agent's next targets itself (one generator per
  agent, or per-agent sequences from ``GridConfig.targets_xy``, repeats allowed), so in that
  mode the simulation runs with lifelong tasks given from outside
  (``Simulation(..., external_tasks=True)``): an agent's new target goes into the running
  simulation as its next task (``Simulation.give_task``), with no new simulation, unless
  another agent has that target. In the other modes the simulation runs with
  ``tasks = "once"``, whatever the config says.
- The map is static in POGEMA: the simulation runs with ``change_rate = 0`` and no dynamic
  obstacles, whatever the config says.
"""

import warnings
from collections import deque
from typing import Any, Optional

import numpy as np

from . import Config, Simulation

# POGEMA's action for each rhoplan move (dx, dy) = (column change, row change), indexed
# (dx + 1) * 3 + (dy + 1); POGEMA's MOVES are (row change, column change).
_ACTIONS = np.zeros(9, dtype=np.int64)
for _action, (_drow, _dcol) in enumerate([(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1)]):
    _ACTIONS[(_dcol + 1) * 3 + (_drow + 1)] = _action
del _action, _drow, _dcol


# rhoplan's following rule for each POGEMA collision system.
_FOLLOWING = {"soft": "any", "priority": "index_order", "block_both": "never"}


class RhoplanPolicy:
    """rhoplan as a planner for a POGEMA environment.

    Parameters
    ----------
    env : gymnasium.Env
        A POGEMA environment (``pogema.pogema_v0(GridConfig(...))``, with any wrappers).
    config : rhoplan.Config, optional
        rhoplan's settings (planner, policy, yield rule, ...). ``robots``, ``width``,
        ``height`` and the map come from the environment; ``change_rate`` and
        ``dynamic_share`` are set to 0 (POGEMA's maps do not change), and ``tasks`` to
        ``"once"``, or in POGEMA's lifelong mode to ``"lifelong"`` with the tasks POGEMA
        gives.
    **keys
        Keys that change ``config`` (as ``Config.replace``; ``profile="scale"`` applies the
        scale profile over it).

    Attributes
    ----------
    simulation : rhoplan.Simulation or None
        The simulation that plans the current step.
    resyncs : int
        How many times the simulation was made anew from the environment (its first one
        included) since the last ``reset_states``.
    moves, refused : int
        Since the last ``reset_states``: the moves the policy asked for (actions other than
        wait), and those of them that POGEMA did not make (the agent found where it was).
    """

    #: The rhoplan settings a policy starts from when no ``config`` is given: the lacam
    #: motion layer (PIBT moves the agents in the way along, LaCAM's search where they
    #: stall), which solves what the paper's safety check cannot (a room with one free cell:
    #: every move needs the cell another agent leaves at the same step).
    DEFAULTS = {"policy": "window:5", "bounded_search": True, "motion": "lacam"}

    def __init__(self, env: Any, config: Optional[Config] = None, **keys: Any) -> None:
        self.env = env
        base = config if config is not None else Config(**self.DEFAULTS)
        self._config = base.replace(**keys).replace(change_rate=0, dynamic_share=0,
                                                    tasks="once")
        # POGEMA's lifelong mode: rhoplan's lifelong tasks, given from POGEMA's targets.
        self._lifelong = self._config.replace(tasks="lifelong")
        # POGEMA's collision system sets the following rule, unless the config names one
        # or its motion layer cannot honour one.
        self._own_rule = "following" in keys or (
            config is not None and _rule_of(config) != "any")
        self._warned = False
        self.simulation: Optional[Simulation] = None
        self.resyncs = 0
        self.moves = 0
        self.refused = 0
        self._agents = np.zeros(0, dtype=np.int64)
        self._grid: Optional[np.ndarray] = None
        self._targets: Optional[np.ndarray] = None
        self._expected: Optional[np.ndarray] = None
        self._before: Optional[np.ndarray] = None

    def reset_states(self) -> None:
        """Forget the episode (call after ``env.reset()``; a changed environment is also
        noticed on its own)."""
        self.simulation = None
        self.resyncs = 0
        self.moves = 0
        self.refused = 0
        self._expected = None

    def act(self, observations: Any = None) -> list:
        """POGEMA's actions for the agents' next step.

        Parameters
        ----------
        observations : Any, optional
            Not read: the policy reads the environment (accepted so that it drops into a
            loop written for ``BatchAStarAgent.act(observations)``), except that a dict (a
            PettingZoo parallel environment's observations by agent name) asks for a dict of
            actions.

        Returns
        -------
        list of int or dict
            One action per agent of the environment (0 for an agent that has left the map);
            with a PettingZoo parallel environment, a dict of one action per agent observed.
        """
        # The state of POGEMA's Grid (its public attributes; the getters deep-copy them):
        # positions and targets with the border of obs_radius cells, (row, column). A
        # PettingZoo parallel environment (GridConfig(integration="PettingZoo")) holds the
        # POGEMA environment as its `pogema`.
        inner = getattr(self.env, "pogema", None)
        state = (inner if inner is not None else self.env).unwrapped.grid
        n = len(state.positions_xy)
        actions = np.zeros(n, dtype=np.int64)
        active = np.fromiter((state.is_active[k] for k in range(n)), dtype=bool, count=n)
        agents = np.flatnonzero(active)
        if agents.size == 0:
            return self._as_given(observations, actions)
        r = state.config.obs_radius
        # rhoplan's (x, y) = (column, row) = POGEMA's (y, x).
        positions = np.asarray(state.positions_xy, dtype=np.int64)[agents, ::-1] - r
        targets = np.asarray(state.finishes_xy, dtype=np.int64)[agents, ::-1] - r
        grid = state.obstacles[r:-r, r:-r] != 0
        restart = getattr(state.config, "on_target", None) == "restart"
        self._count_refused(agents, positions)
        if not (self._in_step(grid, agents, positions)
                and self._follow_targets(grid, targets, restart)):
            rule = _FOLLOWING.get(getattr(state.config, "collision_system", "soft"), "any")
            self._start(grid, agents, positions, targets, restart, rule)
        self.simulation.step()
        after = self.simulation.positions
        moves = after - positions
        actions[agents] = _ACTIONS[(moves[:, 0] + 1) * 3 + (moves[:, 1] + 1)]
        self._expected, self._before = after, positions
        self.moves += int(np.count_nonzero(moves.any(axis=1)))
        return self._as_given(observations, actions)

    def _count_refused(self, agents, positions) -> None:
        """Count the moves of the last step that POGEMA refused: an agent still in the
        environment that asked to move and stands where it stood (agents gone are not
        counted)."""
        if self._expected is None:
            return
        kept = np.isin(self._agents, agents)
        now = np.isin(agents, self._agents)
        expected = self._expected[kept]
        before = self._before[kept]
        asked = (expected != before).any(axis=1)
        stayed = (positions[now] == before).all(axis=1)
        self.refused += int(np.count_nonzero(asked & stayed))

    def _as_given(self, observations: Any, actions: np.ndarray) -> Any:
        """The actions as the environment takes them: a list, one per agent; for a
        PettingZoo parallel environment (observations a dict by agent name), a dict of the
        agents observed."""
        if isinstance(observations, dict):
            index = self.env.agent_name_mapping
            return {name: int(actions[index[name]]) for name in observations}
        return actions.tolist()

    def _in_step(self, grid, agents, positions) -> bool:
        """Whether the simulation holds the environment as it is: the same map and agents,
        every agent where the last step's plan put it."""
        return (
            self.simulation is not None
            and self._expected is not None
            and np.array_equal(agents, self._agents)
            and np.array_equal(positions, self._expected)
            and np.array_equal(grid, self._grid)
        )

    def _follow_targets(self, grid, targets, restart) -> bool:
        """Bring the simulation's targets to POGEMA's ``targets``, or say that it needs a new
        simulation. In POGEMA's lifelong mode an agent on its old target with a new one is
        given its next task in place (``Simulation.give_task``), a stand-in (the nearest free
        cell nobody has) where another agent has that target; an agent heading for a stand-in
        whose own target has come free needs a new simulation (it has not finished its task),
        as does any other change of target."""
        changed = np.flatnonzero((targets != self._targets).any(axis=1))
        given = self.simulation.targets
        held = {tuple(c) for c in given.tolist()}
        waiting = np.flatnonzero((given != targets).any(axis=1))
        if any(k not in changed and tuple(targets[k].tolist()) not in held for k in waiting):
            return False
        if changed.size == 0:
            return True
        if not restart:
            return False
        try:
            for k in changed.tolist():
                target = tuple(targets[k].tolist())
                if target in held:
                    target = _nearest_free(grid, target, held)
                held.discard(tuple(given[k].tolist()))
                self.simulation.give_task(k, target)
                held.add(target)
        except ValueError:
            return False
        self._targets = targets
        return True

    def _start(self, grid, agents, positions, targets, restart, rule) -> None:
        """A new simulation of the environment as it is, under the following ``rule`` of its
        collision system (where the config's motion layer honours one)."""
        config = self._lifelong if restart else self._config
        if not self._own_rule and config.motion in ("pibt", "lacam"):
            config = config.replace(following=rule)
        elif _rule_of(config) != rule and not self._warned:
            self._warned = True
            warnings.warn(
                f"the plan follows the rule following={_rule_of(config)!r}, POGEMA's "
                f"collision system the rule {rule!r}: POGEMA may refuse some of its moves "
                "(the motion layers pibt and lacam honour POGEMA's rule when following is "
                "not given)", stacklevel=3)
        self.simulation = Simulation(
            config,
            grid=grid,
            starts=positions,
            targets=_distinct_targets(grid, targets),
            external_tasks=restart,
        )
        self.resyncs += 1
        self._agents, self._grid, self._targets = agents, grid, targets


def _rule_of(config: Config) -> str:
    """The config's following rule (a key at its default reads as None)."""
    return config.following or "any"


def _distinct_targets(grid: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """``targets`` with every repeated one (a later robot's) replaced by the nearest free
    cell that is no robot's target (breadth-first over the free cells)."""
    taken = set()
    out = targets.copy()
    repeated = []
    for k, (x, y) in enumerate(targets.tolist()):
        if (x, y) in taken:
            repeated.append(k)
        taken.add((x, y))
    for k in repeated:
        cell = _nearest_free(grid, tuple(targets[k].tolist()), taken)
        out[k] = cell
        taken.add(cell)
    return out


def _nearest_free(grid: np.ndarray, start: tuple, taken: set) -> tuple:
    """The free cell nearest ``start`` (breadth-first over the free cells) that is not in
    ``taken``; ``start`` itself where none is."""
    height, width = grid.shape
    queue, seen = deque([start]), {start}
    while queue:
        x, y = queue.popleft()
        if (x, y) not in taken:
            return (x, y)
        for nx, ny in ((x, y - 1), (x + 1, y), (x, y + 1), (x - 1, y)):
            if 0 <= nx < width and 0 <= ny < height and not grid[ny, nx] and (nx, ny) not in seen:
                seen.add((nx, ny))
                queue.append((nx, ny))
    return start
