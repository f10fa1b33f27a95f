"""Type stubs of the compiled module ``rhoplan._rhoplan`` (re-exported by ``rhoplan``)."""

import os
from pathlib import Path
from typing import Any, Dict, List, Literal, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

_PathLike = Union[str, "os.PathLike[str]"]
_Profile = Literal["paper", "scale"]

TRACE_FORMAT: str
"""The trace format name written in every trace: ``"rhoplan-trace"``."""
TRACE_VERSION: int
"""The trace format version this build writes and reads."""
__version__: str

class Config:
    """The settings of one simulation: the keys and defaults of the TOML config's
    ``[simulation]`` table (docs/configuration.md).

    ``Config(**keys)`` takes any of those keys (``tasks="lifelong"`` for lifelong tasks);
    ``None`` keeps a key's default. Values go through the TOML reader of the ``rhoplan``
    command, so an unknown key, a wrong type or a value out of range raises ``ValueError``
    with the command's message, the key in place of the file position. A Config is
    immutable; ``replace`` returns a changed copy, and a key reads as an attribute
    (``config.robots``), as ``to_dict`` gives it.

    ``profile`` is applied first, as the command's ``--profile``, and the keys given override
    it: ``"paper"`` (the defaults) or ``"scale"`` (``planner="astar"``,
    ``policy="window:adaptive"``, ``replan_horizon=16``, ``replanning="repair"``,
    ``bounded_search=True``, ``motion="joint"``, ``index_horizon=32``), so
    ``Config(profile="scale", robots=500)`` is ``rhoplan run
    --profile scale --robots 500``. Under a profile a key set to ``None`` takes the
    profile's value. The profile is not a key: the Config holds the settings it made.
    """

    def __init__(self, *, profile: Optional[_Profile] = None, **keys: Any) -> None: ...
    @staticmethod
    def from_toml(
        path: _PathLike, *, profile: Optional[_Profile] = None, **keys: Any
    ) -> "Config":
        """Read a TOML config file as ``rhoplan run --config`` does: the file's keys, then
        the profile, then the keywords, as the command's ``--profile`` and flags; errors
        carry ``file:line:column``."""
    def replace(self, *, profile: Optional[_Profile] = None, **keys: Any) -> "Config":
        """A copy with the profile (if any) applied, then some keys changed (``None``: back
        to the default, or the profile's value)."""
    def to_dict(self) -> Dict[str, Any]:
        """Every key and its value, as ``metrics.json`` echoes them; the keys the library
        leaves out of its echo while at their default are ``None``."""
    @staticmethod
    def keys() -> List[str]:
        """The keys a Config accepts."""
    @property
    def map_file(self) -> Optional[Path]:
        """The ``[map]`` table's ``file`` of a config file (relative to the file's folder)."""
    @property
    def scen_file(self) -> Optional[Path]:
        """The ``[map]`` table's ``scen`` of a config file."""
    def __getattr__(self, key: str) -> Any: ...
    def __setattr__(self, key: str, value: Any) -> None:
        """Always an ``AttributeError``: a Config is immutable (``replace`` makes a copy)."""
    def __eq__(self, other: object) -> bool: ...

class Simulation:
    """A simulation of a robot group on a grid map whose obstacles keep moving.

    ``grid`` is a ``(height, width)`` bool array (``True`` = obstacle, ``grid[y, x]``);
    ``starts`` and ``targets`` are ``(n, 2)`` int arrays of ``(x, y)`` rows, given together
    with a grid (then the robot count is n). Without a grid the map is the config file's
    ``[map]`` file or one generated from the config's seed.

    ``tasks`` (with ``Config(tasks="lifelong")`` only) is an ``(m, 2)`` int array of
    ``(x, y)`` cells, the lifelong task list: a robot that finishes a task takes the next
    cell in order (whoever finishes first; wrapping around). Without it next targets are
    drawn from the config's seed (or, with a config file's ``.scen``, are its goals after
    the robots' rows, as the command takes them).

    ``step`` and ``run`` release the GIL. A Simulation may be shared between threads: its
    calls take a lock and run one after the other. Every array returned is a new copy.
    """

    def __init__(
        self,
        config: Optional[Config] = None,
        grid: Optional[npt.ArrayLike] = None,
        starts: Optional[npt.ArrayLike] = None,
        targets: Optional[npt.ArrayLike] = None,
        tasks: Optional[npt.ArrayLike] = None,
        *,
        trace: bool = False,
        external_tasks: bool = False,
        revealed_obstacles: bool = False,
    ) -> None: ...
    def give_task(self, robot: int, target: npt.ArrayLike) -> None:
        """Give a robot standing on its target (its lifelong task finished at the last step)
        its next target ``(x, y)``, as if the simulation had drawn it at that step."""
    def reveal_obstacles(self, cells: npt.ArrayLike) -> None:
        """(With ``revealed_obstacles=True``, on a static map.) Obstacles the robots found
        since the last step, an ``(m, 2)`` array of ``(x, y)``: on the map at once, and the
        next step's change of the map."""
    def step(self) -> Dict[str, Union[int, float]]:
        """Simulate one step; its metrics (``t``, ``cs``, ``cf``, ``collisions_found``,
        ``replans``, ``safety_waits``, ``arrivals``, ``arrived``, ``moves``,
        ``executed_collisions``, ..., ``tasks_finished``: lifelong tasks finished at this
        step, 0 with ``tasks="once"``; ``diversions``: robots the motion layer moved off
        their paths, 0 with ``motion="hold"``)."""
    def run(self, steps: Optional[int] = None) -> Dict[str, Any]:
        """Simulate ``steps`` steps (default: up to the config's ``steps``); the totals."""
    @property
    def metrics(self) -> Dict[str, Any]:
        """The totals so far, as ``metrics.json`` gives them for a run ending now; with
        lifelong tasks also ``throughput``, ``tasks_finished`` (absent while 0) and
        ``throughput_bound`` (absent until a task's distance is known)."""
    @property
    def time(self) -> int:
        """Steps simulated so far."""
    @property
    def robots(self) -> int:
        """The number of robots n."""
    @property
    def config(self) -> Config:
        """The settings as run (the map's size, the robot count)."""
    @property
    def positions(self) -> npt.NDArray[np.int64]:
        """Every robot's cell now, ``(n, 2)`` of ``(x, y)``."""
    @property
    def targets(self) -> npt.NDArray[np.int64]:
        """Every robot's target now, ``(n, 2)`` of ``(x, y)`` (lifelong tasks change it)."""
    @property
    def grid(self) -> npt.NDArray[np.bool_]:
        """The map now, ``(height, width)``, ``True`` = obstacle."""
    @property
    def paths(self) -> List[npt.NDArray[np.int64]]:
        """Every robot's planned path from now on, ``(k, 2)`` of ``(x, y)`` each."""
    def trace(self) -> Dict[str, Any]:
        """The trace so far (needs ``trace=True``), as the command's trace file."""

def read_map(path: _PathLike, max_cells: int = ...) -> npt.NDArray[np.bool_]:
    """A MovingAI ``.map`` (or plain text grid) as a ``(height, width)`` bool array."""

def read_scen(
    path: _PathLike, grid: Optional[npt.ArrayLike] = None
) -> Tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """A MovingAI ``.scen`` file's starts and goals, ``(n, 2)`` of ``(x, y)`` each;
    checked against ``grid`` when given."""

def validate(trace: Dict[str, Any]) -> Dict[str, Any]:
    """Check a trace as ``rhoplan validate`` does: ``valid``, ``robots``, ``steps``,
    ``violations`` (list of str), ``omitted``, ``summary``."""
