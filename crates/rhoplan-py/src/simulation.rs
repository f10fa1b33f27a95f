//! `rhoplan.Simulation`: one simulation, stepped from Python with the GIL released.

use std::sync::Mutex;

use numpy::PyArray2;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use rhoplan::map::{Cell, Grid, GridError, Position};
use rhoplan::scenario::{Scenario, ScenarioError};
use rhoplan::simulation::Simulation as Model;
use rhoplan::tasks::{scen_task_list, Tasks};

use crate::arrays::{
    grid_from_array, obstacle_array, positions_of, task_positions_of, xy_array, GridArray,
};
use crate::config::Config;
use crate::convert::{json_loads, to_python};
use crate::files::{load_map, load_scen};
use crate::value_error;

/// A simulation of a robot group on a grid map whose obstacles keep moving.
///
/// Parameters
/// ----------
/// config : Config, optional
///     The settings (default: ``Config()``, the paper's scenario). Without ``grid``, the map
///     is the config file's ``[map]`` file if it has one (with its ``.scen``, as the command
///     reads them), else a map generated from the config's seed.
/// grid : array_like of bool, optional
///     The map at t = 0, shape ``(height, width)``, ``True`` for an obstacle (``grid[y, x]``,
///     as ``read_map`` gives it); the config's ``width`` and ``height`` become its size.
///     ``dynamic_share`` % of its obstacles are dynamic.
/// starts, targets : array_like of int, optional
///     The robots' starts and targets, shape ``(n, 2)``, one ``(x, y)`` row per robot; both
///     or neither, and only with a map. Then the robot count is n, whatever the config's
///     ``robots`` says, and robot k goes to target k (unless ``assignment`` says otherwise).
///     Without them, starts and targets are drawn from the config's seed.
/// tasks : array_like of int, optional
///     With ``Config(tasks="lifelong")`` only: the task list, shape ``(m, 2)``, one ``(x, y)``
///     cell per row. A robot that finishes a task takes the list's next cell (whoever
///     finishes first takes it; after the last row the list starts again), skipping a cell
///     that is an obstacle now, another robot's target or the robot's own cell. Without it
///     (or with an empty list), next targets are drawn from the free cells with the config's
///     seed; with a config file's ``[map]`` ``.scen`` and no ``tasks``, the list is that
///     file's goals after the robots' rows, then the robots' own, as ``rhoplan run --tasks
///     lifelong --scen`` takes them (from arrays: ``np.concatenate([goals[n:], goals[:n]])``).
/// trace : bool, optional
///     Record the trace (``trace()``), default ``False``.
/// external_tasks : bool, optional
///     With ``Config(tasks="lifelong")`` only, and no ``tasks``: the next tasks come from
///     outside, through ``give_task`` (e.g. from a host environment that draws them itself);
///     a robot that finishes a task keeps its target until it is given the next. Default
///     ``False``.
/// revealed_obstacles : bool, optional
///     On a map that does not change by itself (``change_rate`` or ``dynamic_share`` 0):
///     ``grid`` holds what the robots know of the true map, and ``reveal_obstacles`` adds the
///     obstacles they find (e.g. from a host environment whose map they discover). Default
///     ``False``.
///
/// Raises
/// ------
/// ValueError
///     A bad map, a start or target off the map or on an obstacle, two robots on one cell,
///     too many robots for the free area: the message the ``rhoplan`` command prints. A
///     ``tasks`` row off the map (``task 3: (60, 2) is off the map``), or ``tasks`` with a
///     config whose ``tasks`` is ``"once"``.
///
/// Notes
/// -----
/// ``step`` and ``run`` release the GIL while they simulate, so other Python threads run
/// meanwhile. A Simulation may be shared between threads: every call takes the simulation's
/// lock, so calls from several threads run one after the other (a ``positions`` read while
/// another thread steps waits for that step), never at once. Every array returned is a new
/// array that owns its data: keeping or changing it never touches the simulation.
#[pyclass(module = "rhoplan", name = "Simulation", frozen)]
pub struct Simulation {
    model: Mutex<Model>,
    /// The settings as run (the map's size as `width` and `height`, the robot count).
    config: Config,
}

impl Simulation {
    /// Run `f` on the model with the GIL released and the simulation's lock held.
    fn with<R: Send>(&self, py: Python<'_>, f: impl FnOnce(&mut Model) -> R + Send) -> PyResult<R> {
        py.detach(|| {
            let mut model = self.model.lock().map_err(|_| {
                PyRuntimeError::new_err("this simulation stopped in a panic and cannot go on")
            })?;
            Ok(f(&mut model))
        })
    }
}

#[pymethods]
impl Simulation {
    #[new]
    #[pyo3(signature = (config = None, grid = None, starts = None, targets = None, tasks = None, *, trace = false, external_tasks = false, revealed_obstacles = false))]
    #[expect(
        clippy::too_many_arguments,
        reason = "one argument per keyword of the Python constructor"
    )]
    fn new(
        py: Python<'_>,
        config: Option<PyRef<'_, Config>>,
        grid: Option<GridArray<'_>>,
        starts: Option<Bound<'_, PyAny>>,
        targets: Option<Bound<'_, PyAny>>,
        tasks: Option<Bound<'_, PyAny>>,
        trace: bool,
        external_tasks: bool,
        revealed_obstacles: bool,
    ) -> PyResult<Self> {
        let config = match config {
            Some(c) => c.clone(),
            None => Config::of(Default::default()),
        };
        let mut settings = config.settings().clone();
        if external_tasks && settings.tasks != Tasks::Lifelong {
            return Err(value_error(
                "external tasks (external_tasks=True) need lifelong tasks: Config(tasks=\"lifelong\")",
            ));
        }
        if external_tasks && tasks.is_some() {
            return Err(value_error(
                "a task list (tasks) or external tasks (external_tasks=True), not both",
            ));
        }
        let task_list = match tasks {
            None => None,
            Some(_) if settings.tasks != Tasks::Lifelong => {
                return Err(value_error(
                    "a task list (tasks) needs lifelong tasks: Config(tasks=\"lifelong\")",
                ))
            }
            Some(t) => Some(task_positions_of(&t)?),
        };
        let pairs: Option<Vec<(Position, Position)>> = match (starts, targets) {
            (None, None) => None,
            (Some(s), Some(t)) => {
                let (s, t) = (positions_of(&s, "start")?, positions_of(&t, "target")?);
                if s.len() != t.len() {
                    return Err(value_error(format!(
                        "{} starts but {} targets: one of each per robot",
                        s.len(),
                        t.len()
                    )));
                }
                settings.robots = s.len();
                Some(s.into_iter().zip(t).collect())
            }
            _ => {
                return Err(value_error(
                    "starts and targets go together: give both or neither",
                ))
            }
        };
        // The map: the array given, the config file's map file, or a generated one.
        let (grid, map_path): (Option<Grid>, _) = match (grid, &config.map.file) {
            (Some(array), _) => (Some(grid_from_array(&array, settings.max_cells)?), None),
            (None, Some(path)) => (Some(load_map(path, settings.max_cells)?), Some(path)),
            (None, None) => (None, None),
        };
        // With lifelong tasks and a config file's .scen: its goals after the robots' rows,
        // then the robots' own, as the command takes them.
        let mut scen_tasks = Vec::new();
        let (scenario, typed) = match grid {
            None => {
                if pairs.is_some() {
                    return Err(value_error("starts and targets need a grid"));
                }
                let typed = resolve(&settings)?;
                let scenario = Scenario::generate(&typed).map_err(|e| {
                    let hint = if matches!(e, ScenarioError::Grid(GridError::TooLarge { .. })) {
                        " (max_cells)"
                    } else {
                        ""
                    };
                    value_error(format!("{e}{hint}"))
                })?;
                (scenario, typed)
            }
            Some(grid) => {
                settings.width = grid.width();
                settings.height = grid.height();
                let typed = resolve(&settings)?;
                let pairs = match (&pairs, map_path, &config.map.scen) {
                    (None, Some(map), Some(scen)) => {
                        let from_file = load_scen(py, scen, Some(&grid), Some(map))?;
                        if settings.tasks == Tasks::Lifelong {
                            scen_tasks = scen_task_list(&grid, &from_file, settings.robots);
                        }
                        Some(from_file)
                    }
                    _ => pairs,
                };
                let scenario =
                    Scenario::from_map(grid, &typed, pairs.as_deref()).map_err(
                        |e| match map_path {
                            Some(path) => value_error(format!("{}: {e}", path.display())),
                            None => value_error(e.to_string()),
                        },
                    )?;
                (scenario, typed)
            }
        };
        let mut model = Model::new(&typed, scenario).map_err(|e| value_error(e.to_string()))?;
        let cells = match task_list {
            None => scen_tasks,
            Some(positions) => {
                let grid = model.grid();
                positions
                    .iter()
                    .enumerate()
                    .map(|(row, &p)| {
                        grid.cell_at(p).ok_or_else(|| {
                            value_error(format!("task {row}: ({}, {}) is off the map", p.x, p.y))
                        })
                    })
                    .collect::<PyResult<Vec<_>>>()?
            }
        };
        if external_tasks {
            model = model.with_external_tasks();
        } else if !cells.is_empty() {
            model = model.with_task_list(cells);
        }
        if trace {
            model = model.with_trace();
        }
        if revealed_obstacles {
            model = model.with_revealed_obstacles();
        }
        Ok(Self {
            model: Mutex::new(model),
            config: Config {
                settings,
                map: config.map.clone(),
            },
        })
    }

    /// Give robot ``robot``, which stands on its target after the last step (its task
    /// finished), its next target, as if the simulation's own tasks had given it at that step
    /// (that step's metrics count the finished task; the trace lists it there).
    ///
    /// Parameters
    /// ----------
    /// robot : int
    ///     The robot.
    /// target : array_like of int
    ///     Its next target ``(x, y)``: inside the map, free, not its own cell, nobody else's
    ///     target.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     With ``tasks="once"``, before the first step, for a robot not on its target, or a
    ///     target that is off the map, an obstacle or another robot's
    ///     (``robot 3: target (4, 1) is robot 0's target``).
    fn give_task(&self, py: Python<'_>, robot: usize, target: Bound<'_, PyAny>) -> PyResult<()> {
        let target = crate::arrays::position_of(&target, robot)?;
        self.with(py, |m| m.give_task(robot, target))?
            .map_err(|e| value_error(e.to_string()))
    }

    /// Obstacles the robots found since the last step (with ``revealed_obstacles=True``):
    /// they are on the map at once and are the next step's change of the map (robots whose
    /// paths cross them replan; with a limited visibility, robots learn of them as they see
    /// them). Cells that are obstacles already are left as they are.
    ///
    /// Parameters
    /// ----------
    /// cells : array_like of int, shape (m, 2)
    ///     The obstacles' cells ``(x, y)``.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     Without ``revealed_obstacles=True``, on a map that changes by itself, or for a cell
    ///     off the map or where a robot stands or has its target (``cell (4, 1) is robot 0's
    ///     target``); the cells before it are revealed.
    fn reveal_obstacles(&self, py: Python<'_>, cells: Bound<'_, PyAny>) -> PyResult<()> {
        let cells = crate::arrays::obstacle_positions_of(&cells)?;
        self.with(py, |m| cells.iter().try_for_each(|&c| m.reveal_obstacle(c)))?
            .map_err(|e| match e {
                rhoplan::RevealError::NotEnabled => value_error(
                    "obstacles can be revealed only to a simulation made with \
                     revealed_obstacles=True",
                ),
                e => value_error(e.to_string()),
            })
    }

    /// Simulate one step (the GIL is released meanwhile).
    ///
    /// Returns
    /// -------
    /// dict
    ///     The step's metrics, one number per key (``t``, ``cs``, ``cf``,
    ///     ``collisions_found``, ``replans``, ``safety_waits``, ``arrivals``, ``arrived``,
    ///     ``moves``, ``executed_collisions``, ..., ``tasks_finished``: the robots that finished
    ///     a lifelong task at this step and got the next, 0 with ``tasks="once"``;
    ///     ``diversions``: the robots the motion layer moved off their paths, 0 with
    ///     ``motion="hold"``), as a row of the command's per-step CSV.
    fn step<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let metrics = self.with(py, |m| m.step())?;
        to_python(py, &metrics)
    }

    /// Simulate several steps (the GIL is released meanwhile; Ctrl-C stops between steps).
    ///
    /// Parameters
    /// ----------
    /// steps : int, optional
    ///     How many; default: up to the config's ``steps`` (none once there).
    ///
    /// Returns
    /// -------
    /// dict
    ///     The run's totals, as ``metrics``.
    #[pyo3(signature = (steps = None))]
    fn run<'py>(&self, py: Python<'py>, steps: Option<u32>) -> PyResult<Bound<'py, PyAny>> {
        let to_do = match steps {
            Some(n) => n,
            None => {
                let now = self.with(py, |m| m.time())?;
                self.config.settings().steps.saturating_sub(now)
            }
        };
        for _ in 0..to_do {
            self.with(py, |m| {
                m.step();
            })?;
            py.check_signals()?;
        }
        self.metrics(py)
    }

    /// The run's totals so far, as the command's ``metrics.json`` gives them for a run that
    /// ended now: ``cs``, ``cf``, ``collisions_found``, ``replans``, ``safety_waits``,
    /// ``executed_collisions``, ``arrived``, ``arrival_rate``, ``makespan`` (``None`` until
    /// every robot is on its target), ``sum_of_costs``, ``not_arrived``, ... With
    /// ``tasks="lifelong"`` also ``throughput`` (tasks finished per step), ``tasks_finished``
    /// (left out while 0, as in ``metrics.json``) and ``throughput_bound`` (the bound n / d̄,
    /// d̄ the mean shortest distance of the tasks; left out until one is known).
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let summary = self.with(py, |m| m.summary())?;
        to_python(py, &summary)
    }

    /// Steps simulated so far (the current time t).
    #[getter]
    fn time(&self, py: Python<'_>) -> PyResult<u32> {
        self.with(py, |m| m.time())
    }

    /// The number of robots n.
    #[getter]
    fn robots(&self) -> usize {
        self.config.settings().robots
    }

    /// The settings as run: the config given, with the map's size as ``width`` and
    /// ``height`` and the robot count as ``robots``.
    #[getter]
    fn config(&self) -> Config {
        self.config.clone()
    }

    /// Every robot's cell now: ``int64`` array of shape ``(n, 2)``, ``(x, y)`` rows.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
        let positions = self.with(py, |m| xy_of(m.grid(), m.positions()))?;
        Ok(xy_array(py, &positions))
    }

    /// Every robot's target now: ``int64`` array of shape ``(n, 2)``, ``(x, y)`` rows. With
    /// lifelong tasks it changes as robots finish tasks (read at each call).
    #[getter]
    fn targets<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
        let targets = self.with(py, |m| xy_of(m.grid(), m.targets()))?;
        Ok(xy_array(py, &targets))
    }

    /// The map now: ``bool`` array of shape ``(height, width)``, ``True`` for an obstacle.
    #[getter]
    fn grid<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<bool>>> {
        let (shape, cells) = self.with(py, |m| {
            let g = m.grid();
            let shape = (g.height() as usize, g.width() as usize);
            (shape, g.blocked_cells().to_vec())
        })?;
        Ok(obstacle_array(py, shape, cells))
    }

    /// Every robot's planned path from now on.
    ///
    /// Returns
    /// -------
    /// list of numpy.ndarray
    ///     One ``int64`` array per robot, shape ``(k, 2)``: its cells ``(x, y)`` at times
    ///     t, t + 1, ... to the path's end (its first row is the robot's cell now).
    #[getter]
    fn paths<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyArray2<i64>>>> {
        let paths = self.with(py, |m| {
            let now = m.time();
            let paths: Vec<Vec<Position>> = m
                .paths()
                .iter()
                .map(|p| xy_of(m.grid(), p.remaining(now)))
                .collect();
            paths
        })?;
        Ok(paths.iter().map(|p| xy_array(py, p)).collect())
    }

    /// The trace recorded so far (``trace=True``), as the command's trace file has it.
    ///
    /// Returns
    /// -------
    /// dict
    ///     The trace, format ``rhoplan-trace`` version 1 (docs/trace-format.md): what
    ///     ``json.load`` gives for the file ``rhoplan run --trace`` writes.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     If the simulation records no trace.
    fn trace<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let json = self.with(py, |m| m.trace_mut().map(|t| serde_json::to_string(&*t)))?;
        match json {
            Some(Ok(text)) => json_loads(py, text),
            Some(Err(e)) => Err(value_error(format!("cannot convert the trace: {e}"))),
            None => Err(value_error(
                "this simulation records no trace: make it with Simulation(..., trace=True)",
            )),
        }
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let s = self.config.settings();
        let t = self.time(py)?;
        Ok(format!(
            "rhoplan.Simulation({} robots, {}×{} map, t = {t})",
            s.robots, s.width, s.height
        ))
    }
}

/// The positions of `cells` of `grid`.
fn xy_of(grid: &Grid, cells: &[Cell]) -> Vec<Position> {
    cells.iter().map(|&c| grid.position(c)).collect()
}

/// The settings by stage, checked as the command checks them before it makes a scenario.
fn resolve(settings: &rhoplan::config::Settings) -> PyResult<rhoplan::config::Config> {
    settings
        .config()
        .map_err(|e| value_error(format!("invalid setting {e}")))
}
