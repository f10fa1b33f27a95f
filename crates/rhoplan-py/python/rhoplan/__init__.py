"""rhoplan: collision-free path planning of a robot group on a grid map whose obstacles keep
moving, with the adaptive collision-avoidance range rho, from Python and numpy.

The package wraps the Rust library of the same name (one compiled module, ``rhoplan._rhoplan``):

- ``Config(**keys)`` / ``Config.from_toml(path)``: the settings, with the keys and defaults
  of the command's TOML config (``tasks="lifelong"`` for lifelong tasks), and
  ``profile="scale"`` for the command's ``--profile scale`` (the keys given override it);
- ``Simulation(config, grid=None, starts=None, targets=None, tasks=None)``: ``step()``,
  ``run()`` act; ``positions``, ``targets``, ``grid``, ``paths``, ``metrics``, ``time`` are
  properties (the state now); ``trace()`` exports the record (``tasks``: the lifelong task
  list, ``(m, 2)`` cells);
- ``read_map(path)``, ``read_scen(path)``: MovingAI maps and scenarios as numpy arrays;
- ``validate(trace)``: the independent check of a trace;
- ``rhoplan.pogema.CentralizedPolicy`` and ``DecentralizedPolicy``: rhoplan as a planner
  inside a POGEMA environment, with global knowledge or on the agents' observations
  (imported on its own, it needs the ``pogema`` package).

Conventions: positions are ``(x, y)`` rows (column, row; origin top-left, as MovingAI), maps
are ``bool`` arrays indexed ``grid[y, x]`` with ``True`` for an obstacle, and every array
returned is a fresh copy. Errors in the input raise ``ValueError`` with the message the
``rhoplan`` command prints.

Example
-------
>>> import rhoplan
>>> sim = rhoplan.Simulation(rhoplan.Config(robots=20, steps=150, seed=1))
>>> totals = sim.run()
>>> totals["executed_collisions"]
0
"""

from ._rhoplan import (
    TRACE_FORMAT,
    TRACE_VERSION,
    Config,
    Simulation,
    __version__,
    read_map,
    read_scen,
    validate,
)

__all__ = [
    "Config",
    "Simulation",
    "read_map",
    "read_scen",
    "validate",
    "TRACE_FORMAT",
    "TRACE_VERSION",
    "__version__",
]
