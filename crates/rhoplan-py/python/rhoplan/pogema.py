"""rhoplan as a planner inside a POGEMA environment: a centralized policy and a decentralized one.

``CentralizedPolicy`` plans every agent with global knowledge: the whole map, every agent's
position and target (from the environment, or from POGEMA's ``observation_type="MAPF"``
observations, which carry them); under POGEMA's ``soft`` rule it plans the whole crowd
together (the joint motion layer: at once with one target per agent, over a window of
``LIFELONG_WINDOW`` steps with lifelong targets), else with PIBT and LaCAM's search.
``DecentralizedPolicy`` plans on what the agents observe: each agent knows the cells its
observation window has shown it (``obs_radius`` is rhoplan's visibility radius R_v) and
shares its map and path with the agents within its communication radius R_c (rhoplan's
limited visibility and communication, docs/model.md). Both return
POGEMA's actions, one per agent, each step::

    from pogema import pogema_v0, GridConfig
    from rhoplan.pogema import CentralizedPolicy, DecentralizedPolicy

    grid_config = GridConfig(size=32, num_agents=64, density=0.25, seed=1,
                             observation_type="MAPF", max_episode_steps=128)
    env = pogema_v0(grid_config)
    obs, info = env.reset()
    policy = DecentralizedPolicy(collision_system=grid_config.collision_system)
    while True:
        obs, rewards, terminated, truncated, infos = env.step(policy.act(obs))
        if all(terminated) or all(truncated):
            break
    print(infos[0]["metrics"])      # POGEMA's CSR, ISR, ep_length (or SoC, throughput)

``CentralizedPolicy(env)`` reads the environment itself (any ``observation_type``);
``CentralizedPolicy()`` without it reads POGEMA's ``"MAPF"`` observations. Either policy is
built from a ``rhoplan.Config`` (or a dict, or any object with ``dict()``, as pogema-toolbox's
algorithm configs) and keywords, and offers ``act(observations)`` and ``reset_states()``;
observations may be Gymnasium's list or a dict by agent name (actions then come as a dict).
``toolbox_entries()`` registers both with pogema-toolbox. POGEMA's PettingZoo parallel
environment (``GridConfig(integration="PettingZoo")``) makes only the array observations, not
``"MAPF"``: there the centralized policy reads the environment (``CentralizedPolicy(env)``),
and the decentralized one (``DecentralizedPolicy(env)``) reads from it only what the MAPF
observations would have told each agent of itself (its cell and target).

What each policy reads:

- Centralized: from the environment, its Grid's obstacles, agents, targets and which agents
  are active; from ``"MAPF"`` observations, ``global_obstacles``, ``global_xy`` and
  ``global_target_xy`` (with ``on_target="finish"`` an agent on its target has left the
  map). ``RhoplanPolicy`` is its older name.
- Decentralized, per agent and only from its own observation (``"MAPF"``): its position and
  target (``global_xy``, ``global_target_xy``: its own place in the map's frame, as a robot
  knows where it is and where its task is), the obstacles of its window (``obstacles``) and,
  of ``global_obstacles``, only its shape (the map's size). It never reads the obstacles outside
  the windows, the environment or another agent's observation (with array observations,
  PettingZoo's, it reads its own cell and target from the environment instead; with
  ``known_map=True`` the whole of ``global_obstacles``: the static map known from the start,
  as POGEMA's decentralized baselines know it). The cells seen by any agent
  form the simulation's map (unseen cells free); each robot plans on its own belief of it
  (what it saw, and what its group within R_c saw: ``unseen_cells="free"``), as rhoplan's
  limited visibility does; obstacles newly seen go into the running simulation
  (``Simulation.reveal_obstacles``). PIBT's one-step negotiation involves only agents at
  most 2 cells apart, which see each other when ``obs_radius >= 2``; it orders a robot's
  other candidate cells by their distance on the map of all cells seen so far (a simplification:
  a robot's own path, planned on its belief, gives its first candidate). The default motion
  layer is ``pibt`` (LaCAM's stall search is a search over a whole area: not decentralized).

How POGEMA's rules are met (both policies):

- Coordinates: POGEMA's ``(x, y)`` is (row, column); rhoplan's is (column, row). Actions are
  POGEMA's ``GridConfig.MOVES``: 0 wait, 1 row - 1, 2 row + 1, 3 column - 1, 4 column + 1.
- Collision rules: rhoplan's motion has no vertex and no swap collision; whether a robot may
  move into a cell that another one leaves in the same step is its ``following`` rule, which
  the policy sets from the environment's ``collision_system`` (read from the environment, or
  the ``collision_system`` keyword, default ``"priority"``, POGEMA's default): ``"soft"``
  allows it (``following="any"``), ``"priority"`` (agents move one by one in index order)
  only behind a lower index (``"index_order"``), ``"block_both"`` never (``"never"``). The
  plan then makes only moves POGEMA executes (with the motion layers ``pibt`` and ``lacam``,
  which honour the rule; with another layer, or with ``following`` given, the policy keeps
  the config's rule and warns once where it differs). ``moves`` counts the moves the policy
  asked for, ``refused`` those POGEMA did not make. Each step the policy compares what it
  reads with its simulation, and where they differ (a move refused, an agent gone, a target
  changed other than by a finished lifelong task) it makes a new simulation from the state
  as it is: rhoplan plans again from the real state, so nothing is lost but the kept
  resolutions (and, for the decentralized policy, the robots' beliefs). ``resyncs`` counts
  these.
- ``on_target="finish"``: an agent on its target leaves the map (POGEMA hides it); the
  centralized policy drops it from the simulation, the decentralized one keeps it there on
  its target (a robot that others pass, so that the robots keep their beliefs). ``"nothing"``:
  agents stay; rhoplan keeps a robot on its target and plans the others around it (or moves
  it aside and back). ``"restart"`` (lifelong; read from the environment, or the
  ``on_target`` keyword): POGEMA gives the agent a new target; the policy follows it. Two
  agents given the same target (possible in lifelong mode; rhoplan needs distinct targets)
  are told apart: the later one heads for the nearest free cell that is nobody's target until
  the first has arrived and moved on. POGEMA draws each agent's next targets itself, so in
  that mode the simulation runs with lifelong tasks given from outside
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

# The policy's own keywords (not rhoplan Config keys), when it does not read the environment.
_OWN_KEYS = ("collision_system", "on_target")

# Keys of pogema-toolbox's algorithm configs (AlgoBase) that are not rhoplan's.
_TOOLBOX_KEYS = ("name", "num_process", "device", "parallel_backend", "run_episode_func",
                 "seed", "preprocessing")


class _State:
    """One step's view of the environment, in rhoplan's terms: the agents on the map (their
    indices), their cells and targets as ``(x, y)`` rows, the map as the policy knows it
    (``grid[y, x]``, ``True`` an obstacle), whether targets restart, the following rule."""

    def __init__(self, n, agents, positions, targets, grid, restart, rule):
        self.n, self.agents, self.positions, self.targets = n, agents, positions, targets
        self.grid, self.restart, self.rule = grid, restart, rule
        # The agents on the map (``agents`` may hold more: the simulation's robots).
        self.on_map = agents


class _Policy:
    """What both policies share: a ``rhoplan.Simulation`` kept in step with the state they
    read, its moves turned into POGEMA's actions."""

    DEFAULTS: dict = {}

    def __init__(self, config: Any = None, env: Any = None, **keys: Any) -> None:
        if config is not None and _is_env(config):
            env, config = config, env  # CentralizedPolicy(env) or (env, config)
        self.env = env
        settings = _settings_of(config)
        # A motion layer given (keywords or a Config of its own) is kept.
        self._own_motion = "motion" in keys or "motion" in settings or "__config__" in settings
        self._own_window = ("plan_window" in keys or "plan_window" in settings
                            or "__config__" in settings)
        settings.update(keys)
        own = {k: settings.pop(k) for k in _OWN_KEYS if k in settings}
        if env is not None and own:
            warnings.warn(f"{', '.join(own)}: no effect with an environment, which tells "
                          "them; ignored", stacklevel=3)
        self.collision_system = own.get("collision_system", "priority")
        if self.collision_system not in _FOLLOWING:
            raise ValueError(f"collision_system: {self.collision_system!r} is not one of "
                             "priority, block_both or soft")
        self.on_target = own.get("on_target", "finish")
        if self.on_target not in ("finish", "nothing", "restart"):
            raise ValueError(f"on_target: {self.on_target!r} is not one of finish, nothing "
                             "or restart")
        base = settings.pop("__config__", None)
        base = base if base is not None else Config(**self.DEFAULTS)
        self._config = self._fixed(base.replace(**settings))
        # POGEMA's lifelong mode: rhoplan's lifelong tasks, given from POGEMA's targets.
        self._lifelong = self._config.replace(tasks="lifelong")
        # POGEMA's collision system sets the following rule, unless the config names one
        # or its motion layer cannot honour one.
        self._own_rule = "following" in settings or _rule_of(base) != "any"
        self._warned = False
        self.simulation: Optional[Simulation] = None
        self.reset_states()

    def _fixed(self, config: Config) -> Config:
        """The settings POGEMA imposes on ``config``: a static map, one task per robot."""
        return config.replace(change_rate=0, dynamic_share=0, tasks="once")

    def reset_states(self) -> None:
        """Forget the episode (call after ``env.reset()``; a changed environment is also
        noticed on its own)."""
        self.simulation = None
        self.resyncs = 0
        self.moves = 0
        self.refused = 0
        self._agents = np.zeros(0, dtype=np.int64)
        self._grid: Optional[np.ndarray] = None
        self._targets: Optional[np.ndarray] = None
        self._expected: Optional[np.ndarray] = None
        self._before: Optional[np.ndarray] = None

    def act(self, observations: Any = None) -> Any:
        """POGEMA's actions for the agents' next step.

        Parameters
        ----------
        observations : list or dict
            The agents' observations, as ``env.reset`` and ``env.step`` return them (a dict
            by agent name from a PettingZoo parallel environment).

        Returns
        -------
        list of int or dict
            One action per agent (0 for an agent that has left the map); for observations
            given as a dict, a dict of one action per agent observed.
        """
        names = list(observations) if isinstance(observations, dict) else None
        state = self._read(_by_index(observations, names, self.env), names)
        if state.agents.size == 0:
            return self._as_given(names, np.zeros(state.n, dtype=np.int64))
        self._count_refused(state)
        if not (self._in_step(state) and self._follow_targets(state)):
            self._start(state)
        # Sized after the step is in hand: the decentralized policy keeps robots for agents
        # no longer observed (PettingZoo drops them), which may raise the count.
        actions = np.zeros(state.n, dtype=np.int64)
        self.simulation.step()
        after = self.simulation.positions
        moves = after - state.positions
        actions[state.agents] = _ACTIONS[(moves[:, 0] + 1) * 3 + (moves[:, 1] + 1)]
        self._expected, self._before = after, state.positions
        self._after_step(state, actions)
        self.moves += int(np.count_nonzero(actions))
        return self._as_given(names, actions)

    def _read(self, observations: Optional[dict], names) -> _State:
        """The state now, from the environment or from ``observations`` (by agent index)."""
        raise NotImplementedError

    def _after_step(self, state: _State, actions: np.ndarray) -> None:
        """Hook after the step's actions are known (the decentralized policy silences agents
        that have left the map)."""

    def _as_given(self, names, actions: np.ndarray) -> Any:
        """The actions as the environment takes them: a list, one per agent; for
        observations given as a dict, a dict of the agents observed."""
        if names is None:
            return actions.tolist()
        mapping = getattr(self.env, "agent_name_mapping", None) if self.env is not None else None
        index = mapping if mapping is not None else {m: _trailing_number(m) for m in names}
        return {name: int(actions[index[name]]) for name in names}

    def _count_refused(self, state: _State) -> None:
        """Count the moves of the last step that POGEMA refused: an agent still in the
        environment that asked to move and stands where it stood (agents gone are not
        counted)."""
        if self._expected is None:
            return
        kept = np.isin(self._agents, state.agents)
        now = np.isin(state.agents, self._agents)
        before = self._before[kept]
        asked = (self._expected[kept] != before).any(axis=1)
        stayed = (state.positions[now] == before).all(axis=1)
        self.refused += int(np.count_nonzero(asked & stayed))

    def _in_step(self, state: _State) -> bool:
        """Whether the simulation holds the state as it is: the same agents, every agent
        where the last step's plan put it, and the same map (or, where the policy reveals
        obstacles, the old map with obstacles added, which go into the simulation)."""
        if not (self.simulation is not None and self._expected is not None
                and np.array_equal(state.agents, self._agents)
                and np.array_equal(state.positions, self._expected)):
            return False
        return self._same_map(state.grid)

    def _same_map(self, grid: np.ndarray) -> bool:
        return np.array_equal(grid, self._grid)

    def _follow_targets(self, state: _State) -> bool:
        """Bring the simulation's targets to the state's, or say that it needs a new
        simulation. In POGEMA's lifelong mode an agent on its old target with a new one is
        given its next task in place (``Simulation.give_task``): its own target, or where
        another agent has that target a stand-in (the nearest free cell that is nobody's
        target and not where the agent stands). An agent heading for a stand-in keeps
        heading there, and on it, once its own target is free, takes that as its next task.
        Any other change of target (an agent given a new one while not on its simulation
        target: it passed its own on the way to a stand-in) needs a new simulation."""
        targets = state.targets
        changed = np.flatnonzero((targets != self._targets).any(axis=1))
        if changed.size and not state.restart:
            return False
        given = self.simulation.targets
        at = self.simulation.positions
        held = {tuple(c) for c in given.tolist()}
        fresh = set(changed.tolist())
        waiting = [k for k in np.flatnonzero((given != targets).any(axis=1)).tolist()
                   if k not in fresh]
        try:
            # Agents on their stand-ins whose own target has come free take it.
            for k in waiting:
                own = tuple(targets[k].tolist())
                if own not in held and (at[k] == given[k]).all():
                    held.discard(tuple(given[k].tolist()))
                    self.simulation.give_task(k, own)
                    held.add(own)
            for k in changed.tolist():
                target = tuple(targets[k].tolist())
                if target in held:
                    target = _nearest_free(state.grid, target, held | {tuple(at[k].tolist())})
                held.discard(tuple(given[k].tolist()))
                self.simulation.give_task(k, target)
                held.add(target)
        except ValueError:
            return False
        self._targets = targets
        return True

    def _start(self, state: _State) -> None:
        """A new simulation of the state as it is, under the following rule of its
        collision system (where the config's motion layer honours one)."""
        config = self._config_for(state.restart)
        config = self._motion_for(config, state)
        if not self._own_rule and config.motion in ("pibt", "lacam"):
            config = config.replace(following=state.rule)
        elif _rule_of(config) != state.rule and not self._warned:
            self._warned = True
            warnings.warn(
                f"the plan follows the rule following={_rule_of(config)!r}, POGEMA's "
                f"collision system the rule {state.rule!r}: POGEMA may refuse some of its "
                "moves (the motion layers pibt and lacam honour POGEMA's rule when "
                "following is not given)", stacklevel=4)
        self.simulation = Simulation(
            config,
            grid=state.grid,
            starts=state.positions,
            targets=_distinct_targets(state.grid, state.targets),
            external_tasks=state.restart,
            **self._simulation_keys(),
        )
        self.resyncs += 1
        self._agents, self._grid, self._targets = state.agents, state.grid, state.targets

    def _config_for(self, restart: bool) -> Config:
        """The config of a new simulation (lifelong tasks where targets restart)."""
        return self._lifelong if restart else self._config

    def _motion_for(self, config: Config, state: _State) -> Config:
        """The motion layer for the state (the config's, unless a policy chooses)."""
        return config

    def _simulation_keys(self) -> dict:
        return {}


class CentralizedPolicy(_Policy):
    """rhoplan as a centralized planner for a POGEMA environment: every agent planned with
    the whole map and every agent's position and target.

    Parameters
    ----------
    config : rhoplan.Config, dict or pogema-toolbox config, optional
        rhoplan's settings (planner, policy, yield rule, ...; a dict or an object with
        ``dict()`` gives Config keys, pogema-toolbox's own keys left out). ``robots``,
        ``width``, ``height`` and the map come from the environment; ``change_rate`` and
        ``dynamic_share`` are set to 0 (POGEMA's maps do not change), and ``tasks`` to
        ``"once"``, or in POGEMA's lifelong mode to ``"lifelong"`` with the tasks POGEMA
        gives. A POGEMA environment given here is taken as ``env`` (``CentralizedPolicy(env)``).
    env : gymnasium.Env, optional
        A POGEMA environment (``pogema.pogema_v0(GridConfig(...))``, with any wrappers), read
        each step; without it the policy reads ``observation_type="MAPF"`` observations.
    **keys
        Keys that change ``config`` (as ``Config.replace``; ``profile="scale"`` applies the
        scale profile over it), and, without ``env``, ``collision_system`` (default
        ``"priority"``) and ``on_target`` (default ``"finish"``) of the environment.

    Attributes
    ----------
    simulation : rhoplan.Simulation or None
        The simulation that plans the current step.
    resyncs : int
        How many times the simulation was made anew (its first one included) since the
        last ``reset_states``.
    moves, refused : int
        Since the last ``reset_states``: the moves the policy asked for (actions other than
        wait), and those of them that POGEMA did not make (the agent found where it was).
    """

    #: The rhoplan settings a policy starts from when no ``config`` is given: the lacam
    #: motion layer (PIBT moves the agents in the way along, LaCAM's search where they
    #: stall), which solves what the paper's safety check cannot (a room with one free cell:
    #: every move needs the cell another agent leaves at the same step). Under POGEMA's
    #: ``soft`` rule the policy takes the joint layer instead (``motion="joint"``: a plan of
    #: the whole crowd free of conflicts, kept and repaired), unless a config or ``motion``
    #: is given: with one target per agent (``on_target`` ``finish`` or ``nothing``) over the
    #: whole plan, in lifelong mode over a window of ``LIFELONG_WINDOW`` steps.
    DEFAULTS = {"policy": "window:5", "bounded_search": True, "motion": "lacam"}

    #: The joint layer's window in POGEMA's lifelong mode (``plan_window``, unless given):
    #: the conflict-free plan reaches this many steps ahead, so that a new target repairs a
    #: plan of a few steps rather than a whole one (chosen on the POGEMA benchmark's
    #: lifelong sets: docs/pogema.md).
    LIFELONG_WINDOW = 16

    def _motion_for(self, config: Config, state: _State) -> Config:
        # Under the soft rule (no rule a plan must keep beyond the paper's): the joint layer,
        # a conflict-free plan of the whole crowd (LaCAM's search where prioritized planning
        # leaves robots out), kept and repaired; with lifelong targets over a window.
        # The lacam layer otherwise (the joint layer honours no other following rule). A
        # motion layer given is kept.
        if self._own_motion or state.rule != "any":
            return config
        config = config.replace(motion="joint")
        if state.restart and not self._own_window:
            config = config.replace(plan_window=self.LIFELONG_WINDOW)
        return config

    def _read(self, observations, names) -> _State:
        if self.env is None:
            return _state_of_observations(observations, self.collision_system,
                                          self.on_target, global_map=True)
        # The state of POGEMA's Grid (its public attributes; the getters deep-copy them):
        # positions and targets with the border of obs_radius cells, (row, column).
        grid_state = _grid_of(self.env)
        n = len(grid_state.positions_xy)
        active = np.fromiter((grid_state.is_active[k] for k in range(n)), dtype=bool, count=n)
        agents = np.flatnonzero(active)
        r = grid_state.config.obs_radius
        # rhoplan's (x, y) = (column, row) = POGEMA's (y, x).
        positions = np.asarray(grid_state.positions_xy, dtype=np.int64)[agents, ::-1] - r
        targets = np.asarray(grid_state.finishes_xy, dtype=np.int64)[agents, ::-1] - r
        grid = grid_state.obstacles[r:-r, r:-r] != 0
        config = grid_state.config
        restart = getattr(config, "on_target", None) == "restart"
        rule = _FOLLOWING.get(getattr(config, "collision_system", "soft"), "any")
        return _State(n, agents, positions, targets, grid, restart, rule)


#: The centralized policy's older name.
RhoplanPolicy = CentralizedPolicy


class DecentralizedPolicy(_Policy):
    """rhoplan as a decentralized planner for POGEMA: each agent plans on what it has
    observed (its windows of ``obs_radius`` cells, POGEMA's ``observation_type="MAPF"``)
    and shares its map and path with the agents within the communication radius.

    Parameters
    ----------
    config : rhoplan.Config, dict or pogema-toolbox config, optional
        rhoplan's settings, as for ``CentralizedPolicy``; ``visibility`` is the observation's
        ``obs_radius`` and ``unseen_cells`` is ``"free"`` (``"initial"`` with ``known_map``),
        whatever the config says. ``communication`` (R_c, in cells; default: the
        ``obs_radius``) is the radius within which agents share.
    env : POGEMA environment, optional
        Needed only where the observations are arrays (POGEMA's PettingZoo parallel
        environment, ``observation_type="default"``), which carry no position: each agent's
        own cell, target and whether it is still on the map are then read from the
        environment (what ``global_xy`` and ``global_target_xy`` would have told it), while
        the agent's window still comes from its observation (its first channel). With
        ``"MAPF"`` observations only the environment's collision system and ``on_target``
        are read from it (the rules of the world, not its state).
    known_map : bool, default False
        The agents know the map's static obstacles from the start (``global_obstacles``, or
        the environment's map with array observations), as POGEMA's learned and heuristic
        decentralized baselines (Follower, DCC, MATS-LP, MAMBA, SCRIMP) are given them; each
        agent still sees other agents only within ``obs_radius`` and shares within R_c.
    **keys
        Keys that change ``config``, and ``collision_system`` (default ``"priority"``) and
        ``on_target`` (default ``"finish"``) of the environment, which the observations do
        not tell.

    Attributes
    ----------
    simulation, resyncs, moves, refused
        As for ``CentralizedPolicy``.
    """

    #: The rhoplan settings a policy starts from when no ``config`` is given: the motion
    #: layer pibt (a negotiation between neighbours; LaCAM's stall search is not
    #: decentralized).
    DEFAULTS = {"policy": "window:5", "bounded_search": True, "motion": "pibt"}

    def __init__(self, config: Any = None, env: Any = None, **keys: Any) -> None:
        if config is not None and _is_env(config):
            env, config = config, env  # DecentralizedPolicy(env) or (env, config)
        self._communication = None
        settings = _settings_of(config)
        settings.update(keys)
        if "communication" in settings:
            self._communication = settings.pop("communication")
            if self._communication is None:
                raise ValueError("communication: a radius in cells (the agents share within "
                                 "it), not None")
        self.known_map = settings.pop("known_map", False)
        if not isinstance(self.known_map, (bool, np.bool_)):
            raise ValueError(f"known_map: True or False, not {self.known_map!r}")
        self.known_map = bool(self.known_map)
        settings.pop("visibility", None)
        super().__init__(settings, env)
        self._radius: Optional[int] = None

    def reset_states(self) -> None:
        super().reset_states()
        self._memory: Optional[np.ndarray] = None

    def _read(self, observations, names) -> _State:
        observations, rules = self._localised(observations)
        state = _state_of_observations(observations, *rules, global_map=False)
        first = next(iter(observations.values()))
        r = first["obstacles"].shape[0] // 2
        shape = np.shape(first["global_obstacles"])
        if self._memory is None or self._memory.shape != shape or self._radius != r:
            self._memory = np.zeros(shape, dtype=bool)
            if self.known_map:
                self._memory |= np.asarray(first["global_obstacles"]) != 0
            self._radius = r
            self.simulation = None
        # Each agent on the map adds its window's obstacles to what the agents have seen.
        for k in state.agents.tolist():
            obs = observations[k]
            x, y = (int(v) for v in obs["global_xy"])
            window = np.asarray(obs["obstacles"]) != 0
            self._memory[x - r:x + r + 1, y - r:y + r + 1] |= window
        state.grid = self._memory[r:-r, r:-r].copy()
        return state

    def _in_step(self, state: _State) -> bool:
        """As the centralized policy's, except that an agent that has left the map stays in
        the simulation where its plan put it (the others plan round it; no action of it is
        sent): the state becomes the simulation's robots."""
        if self.simulation is None or self._expected is None:
            return False
        if not np.isin(state.agents, self._agents).all():
            return False
        on_map = np.isin(self._agents, state.agents)
        positions = self._expected.copy()
        positions[on_map] = state.positions
        if not np.array_equal(positions, self._expected):
            return False
        targets = self.simulation.targets.copy()
        targets[on_map] = state.targets
        state.agents, state.positions, state.targets = self._agents, positions, targets
        state.n = max(state.n, int(self._agents[-1]) + 1)
        return self._same_map(state.grid)

    def _same_map(self, grid: np.ndarray) -> bool:
        """The map known now is the simulation's with obstacles added: those go into the
        running simulation (``Simulation.reveal_obstacles``)."""
        if (self._grid & ~grid).any():
            return False
        new = grid & ~self._grid
        if new.any():
            ys, xs = np.nonzero(new)
            try:
                self.simulation.reveal_obstacles(np.stack([xs, ys], axis=1))
            except ValueError:
                return False
            self._grid = grid
        return True

    def _after_step(self, state: _State, actions: np.ndarray) -> None:
        # Robots kept in the simulation for agents that have left the map send no action.
        gone = np.setdiff1d(state.agents, state.on_map)
        actions[gone] = 0

    def _config_for(self, restart: bool) -> Config:
        # The observation's radius is the visibility; the communication radius defaults to it.
        r = float(self._radius)
        rc = float(self._communication) if self._communication is not None else r
        unseen = "initial" if self.known_map else "free"
        return super()._config_for(restart).replace(visibility=r, communication=rc,
                                                    unseen_cells=unseen)

    def _localised(self, observations: Optional[dict]) -> tuple:
        """The observations in ``"MAPF"`` form, and the collision system and ``on_target``.
        Array observations (PettingZoo's) carry no position: each agent's own cell and
        target come from the environment, its window from the array's first channel, and of
        the map only its shape (all of it with ``known_map``)."""
        rules = (self.collision_system, self.on_target)
        grid = None
        if self.env is not None:
            grid = _grid_of(self.env)
            rules = (getattr(grid.config, "collision_system", "priority"),
                     getattr(grid.config, "on_target", "finish"))
        if not observations:
            return observations, rules
        first = next(iter(observations.values()))
        if isinstance(first, dict):
            return observations, rules
        if grid is None:
            raise ValueError("these observations are arrays, which carry no position: give "
                             "the environment (DecentralizedPolicy(env)) for each agent's "
                             "own cell and target, or use GridConfig(observation_type=\"MAPF\")")
        world = (grid.obstacles != 0) if self.known_map else np.broadcast_to(
            False, np.shape(grid.obstacles))
        localised = {}
        for k, o in observations.items():
            window = np.asarray(o)
            if window.ndim != 3:
                raise ValueError(f"agent {k}: an observation of shape {window.shape}, not "
                                 "POGEMA's (channels, rows, columns)")
            localised[k] = {"obstacles": window[0], "global_obstacles": world,
                            "global_xy": tuple(grid.positions_xy[k]),
                            "global_target_xy": tuple(grid.finishes_xy[k])}
        return localised, rules

    def _simulation_keys(self) -> dict:
        return {"revealed_obstacles": True}


def toolbox_entries(registry: Any = None) -> None:
    """Register both policies with pogema-toolbox's ``ToolboxRegistry`` (imported from
    ``pogema_toolbox.registry`` when not given) as ``"rhoplan-centralized"`` and
    ``"rhoplan-decentralized"``; an algorithm config's keys other than the toolbox's own are
    rhoplan's (and ``collision_system``, ``on_target``)."""
    if registry is None:
        from pogema_toolbox.registry import ToolboxRegistry as registry
    for name, policy in (("rhoplan-centralized", CentralizedPolicy),
                         ("rhoplan-decentralized", DecentralizedPolicy)):
        registry.register_algorithm(name, policy, _ToolboxConfig)


class _ToolboxConfig(dict):
    """A pogema-toolbox algorithm config: the toolbox's own keys (``name``,
    ``preprocessing``, ... as attributes, as the toolbox reads them) and the policy's."""

    def __init__(self, **keys: Any) -> None:
        super().__init__(keys)
        for k in _TOOLBOX_KEYS:
            setattr(self, k, keys.get(k))

    def dict(self) -> dict:
        return dict(self)


def _grid_of(env: Any) -> Any:
    """The POGEMA Grid of ``env`` (a PettingZoo parallel environment,
    ``GridConfig(integration="PettingZoo")``, holds the POGEMA environment as its ``pogema``)."""
    inner = getattr(env, "pogema", None)
    return (inner if inner is not None else env).unwrapped.grid


def _is_env(obj: Any) -> bool:
    """Whether ``obj`` is an environment (it steps and resets) rather than a config."""
    return hasattr(obj, "step") and hasattr(obj, "reset")


def _settings_of(config: Any) -> dict:
    """The keys a config gives: a ``rhoplan.Config`` as the base (key ``__config__``), a
    dict or an object with ``dict()`` (pydantic) as keys, pogema-toolbox's own left out."""
    if config is None:
        return {}
    if isinstance(config, Config):
        return {"__config__": config}
    if isinstance(config, dict):
        keys = dict(config)
    elif hasattr(config, "dict"):
        keys = dict(config.dict())
    else:
        raise ValueError(f"config: a rhoplan.Config, a dict or a pogema-toolbox config, not "
                         f"{type(config).__name__}")
    for k in _TOOLBOX_KEYS:
        keys.pop(k, None)
    return keys


def _rule_of(config: Config) -> str:
    """The config's following rule (a key at its default reads as None)."""
    return config.following or "any"


def _by_index(observations: Any, names, env: Any) -> Optional[dict]:
    """The observations by agent index (a list's order; a dict's names through the
    environment's ``agent_name_mapping``, or their trailing numbers, ``player_3`` -> 3);
    ``None`` for none."""
    if observations is None:
        return None
    if names is None:
        return dict(enumerate(observations))
    mapping = getattr(env, "agent_name_mapping", None) if env is not None else None
    if mapping is None:
        mapping = {name: _trailing_number(name) for name in names}
    return {mapping[name]: observations[name] for name in names}


def _trailing_number(name: str) -> int:
    digits = len(name) - len(name.rstrip("0123456789"))
    if digits == 0:
        raise ValueError(f"agent {name!r}: no index in its name (give the environment)")
    return int(name[-digits:])


def _state_of_observations(observations: Optional[dict], collision_system, on_target,
                           global_map: bool) -> _State:
    """The state that POGEMA's ``"MAPF"`` observations give: every agent's cell and target
    (``global_xy``, ``global_target_xy``), whether it is on the map (with
    ``on_target="finish"``, an agent on its target has left it), and with ``global_map`` the
    map (``global_obstacles``)."""
    if observations is None:
        raise ValueError("act needs the observations (without an environment the policy reads "
                         "nothing else)")
    if not observations:
        raise ValueError("act needs the observations of at least one agent")
    first = next(iter(observations.values()))
    missing = [k for k in ("global_xy", "global_target_xy", "global_obstacles", "obstacles")
               if k not in first]
    if missing:
        raise ValueError(f"the observations lack {', '.join(missing)}: use "
                         "GridConfig(observation_type=\"MAPF\") (or give the environment)")
    r = first["obstacles"].shape[0] // 2
    observed = np.array(sorted(observations), dtype=np.int64)
    n = int(observed[-1]) + 1
    xy = np.array([observations[k]["global_xy"] for k in observed.tolist()],
                  dtype=np.int64).reshape(-1, 2)
    goal = np.array([observations[k]["global_target_xy"] for k in observed.tolist()],
                    dtype=np.int64).reshape(-1, 2)
    # With on_target="finish" POGEMA hides an agent as it reaches its target (for good).
    on_map = (xy != goal).any(axis=1) if on_target == "finish" else np.ones(len(xy), bool)
    agents = observed[on_map]
    positions, targets = xy[on_map, ::-1] - r, goal[on_map, ::-1] - r
    grid = np.asarray(first["global_obstacles"])[r:-r, r:-r] != 0 if global_map else None
    return _State(n, agents, positions, targets, grid, on_target == "restart",
                  _FOLLOWING[collision_system])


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
