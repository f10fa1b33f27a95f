"""A centralized peer for rhoplan's POGEMA policies: prioritized space-time A* over
w9-pathfinding (``pip install w9-pathfinding``; a benchmark dependency, not the package's).

``PrioritizedPeer(env)`` reads the environment as ``CentralizedPolicy(env)`` does (the whole
map, every agent's position and target) and plans the agents by prioritized planning: one
after another in index order, each by w9-pathfinding's space-time A* (``SpaceTimeAStar``,
paths of at most ``horizon`` steps, a goal where it can stay for good) against a reservation
table of the paths of the ones before (their goals kept reserved); an agent with no such path
waits where it is (its cell reserved). It plans again every ``every`` steps, and at once when
an agent is not where the plan put it (a move POGEMA refused) or an agent's target changed
(lifelong mode). The plan lets an agent follow another into the cell it leaves, as POGEMA's
``soft`` rule does.
"""

from typing import Any, Optional

import numpy as np
from w9_pathfinding.envs import Grid
from w9_pathfinding.mapf import ReservationTable, SpaceTimeAStar

# POGEMA's action for a move (drow, dcol).
_ACTION = {(0, 0): 0, (-1, 0): 1, (1, 0): 2, (0, -1): 3, (0, 1): 4}


class PrioritizedPeer:
    """Prioritized space-time A* (w9-pathfinding's WHCA*) as a centralized POGEMA policy."""

    def __init__(self, env: Any, horizon: int = 64, every: int = 4) -> None:
        self.env, self.horizon, self.every = env, horizon, every
        self.reset_states()

    def reset_states(self) -> None:
        """Forget the episode."""
        self._plan: Optional[dict] = None
        self._age = 0
        self._grid_key = None
        self._planner = None
        self.replans = 0

    def act(self, observations: Any = None) -> list:
        """POGEMA's actions, one per agent (0 for an agent that has left the map)."""
        state = self.env.unwrapped.grid
        n = len(state.positions_xy)
        r = state.config.obs_radius
        active = [k for k in range(n) if state.is_active[k]]
        here = {k: tuple(int(v) - r for v in state.positions_xy[k]) for k in active}
        goal = {k: tuple(int(v) - r for v in state.finishes_xy[k]) for k in active}
        obstacles = np.asarray(state.obstacles[r:-r, r:-r]) != 0
        key = obstacles.tobytes()
        if key != self._grid_key:
            weights = np.where(obstacles, -1, 1).tolist()
            self._env = Grid(weights, edge_collision=True)
            self._planner = SpaceTimeAStar(self._env)
            self._grid_key = key
            self._plan = None
        plan = self._plan
        stale = (plan is None or self._age >= self.every
                 or any(plan["goal"].get(k) != goal[k] for k in active)
                 or any(_at(plan["paths"].get(k), self._age) != here[k] for k in active))
        if stale:
            self._replan(active, here, goal)
        actions = [0] * n
        if self._plan is not None:
            for k in active:
                path = self._plan["paths"][k]
                a, b = _at(path, self._age), _at(path, self._age + 1)
                actions[k] = _ACTION[(b[0] - a[0], b[1] - a[1])]
            self._age += 1
        return actions

    def _replan(self, active, here, goal) -> None:
        """Plan the active agents from where they are, one after another (POGEMA's (row,
        column) as w9's (x, y) = (column, row))."""
        self.replans += 1
        table = ReservationTable(self._env)
        paths = {}
        for k in active:
            start, end = (here[k][1], here[k][0]), (goal[k][1], goal[k][0])
            path = self._planner.find_path(start, end, max_length=self.horizon,
                                           reservation_table=table)
            if not path:
                path = [start]
            table.add_path(path, reserve_destination=True)
            paths[k] = [(y, x) for x, y in path]
        self._plan = {"goal": dict(goal), "paths": paths}
        self._age = 0


def _at(path, t):
    """A path's cell at step ``t`` (its last cell after it ends)."""
    if path is None:
        return None
    return path[min(t, len(path) - 1)]
