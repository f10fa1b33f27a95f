//! `rhoplan.Config`: the settings of one simulation, read through the same serde/TOML path as
//! the command's config file, so that every key of the library's `Config` (and every key it
//! gains later) is a keyword here with no change to the bindings.

use std::path::{Path, PathBuf};

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use rhoplan::config::{parse_name, ConfigError, Moot, Profile, Settings};
use serde::Deserialize;

use crate::convert::to_python;
use crate::files::read_text;
use crate::value_error;
use rhoplan_config_text as config_text;

/// The settings of one simulation: the keys and defaults of the TOML config's
/// ``[simulation]`` table.
///
/// Parameters
/// ----------
/// profile : str, optional
///     A named set of settings applied first, as the command's ``--profile``: ``"paper"``
///     (the defaults, the paper's rules; the same as none) or ``"scale"`` (for big maps and
///     dense crowds: ``planner="astar"``, ``policy="window:adaptive"``,
///     ``replan_horizon=16``, ``replanning="repair"``, ``bounded_search=True``,
///     ``motion="joint"``, ``index_horizon=32``). The keys given
///     override it. The profile is not a key: the Config holds the settings it made.
/// **keys
///     Any key of the ``[simulation]`` table (``robots=50``, ``change_rate=1.0``,
///     ``policy="window:adaptive"``, ``range_table=[[0.02, 5], [100, 1]]``,
///     ``tasks="lifelong"``, ...). A key set to ``None`` keeps its default (with a profile,
///     the profile's value). Values are converted to TOML (numpy scalars and arrays too) and
///     read exactly as the ``rhoplan`` command reads its config file.
///
/// Raises
/// ------
/// ValueError
///     For an unknown key, a value of the wrong type, or a value out of range, with the
///     message the ``rhoplan`` command prints, the key in place of the file's line and
///     column (``invalid setting change_rate: 101 is not a rate in % from 0 to 100``,
///     ``tasks: unknown variant `forever`, expected `once` or `lifelong```); for an unknown
///     profile (``unknown profile 'big' (expected paper or scale)``).
///
/// Warns
/// -----
/// UserWarning
///     For a key given that the others make moot, as the command warns of a flag without
///     effect (```change_mode` has no effect with a change rate of 0 (no obstacle changes);
///     it is ignored``); the config is made all the same.
///
/// Keys
/// ----
/// By the stage of a step that reads them (``Config.keys()`` lists them in the library's
/// order; the project's docs/configuration.md gives each one's meaning, default and range):
///
/// - scenario: ``width``, ``height``, ``robots``, ``obstacle_share``, ``steps``, ``seed``,
///   ``assignment``, ``max_cells``, ``moves``
/// - environment (the changing map): ``change_rate``, ``dynamic_share``, ``change_mode``,
///   ``keep_connected``
/// - perception: ``visibility``, ``communication``, ``unseen_cells``, ``record_views``
/// - analysis: ``estimate_window``
/// - planning: ``planner``, ``replanning``, ``repair_slack``, ``replan_horizon``
/// - collision search: ``bounded_search``, ``index_horizon``
/// - avoidance and the range ρ: ``resolution``, ``policy``, ``range_rule``, ``range_table``,
///   ``window_table``, ``free_partner_slots``, ``yield_rule``, ``area_radius``,
///   ``max_area_radius``, ``space_time_replan``, ``max_calls_per_robot``
/// - motion: ``motion``, ``following``, ``plan_window``, ``plan_window_table``, ``refine_work``,
///   ``refine_ms``, ``wait_for_obstacles``
/// - tasks and the first plan: ``tasks``, ``initial_plan``, ``refine_rounds``
/// - output: ``record_plans``
///
/// Notes
/// -----
/// A Config is immutable: ``replace`` returns a changed copy (``config.robots = 7`` is an
/// ``AttributeError`` that says so). Reading a key as an attribute (``config.robots``) gives
/// its value as ``to_dict`` does.
#[pyclass(module = "rhoplan", name = "Config", frozen, eq)]
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// The library's settings.
    pub(crate) settings: Settings,
    /// The `[map]` table of a config file (`file`, `scen`), relative to the file's folder.
    pub(crate) map: MapSection,
}

/// The `[map]` table of a config file.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct MapSection {
    /// The map file (MovingAI `.map`, or a plain text grid).
    pub(crate) file: Option<PathBuf>,
    /// The MovingAI `.scen` file with the robots' starts and goals.
    pub(crate) scen: Option<PathBuf>,
}

/// A config file: the `[simulation]` table and the `[map]` table, as the command reads it.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    #[serde(default)]
    simulation: Settings,
    #[serde(default)]
    map: MapSection,
}

#[pymethods]
impl Config {
    #[new]
    #[pyo3(signature = (*, profile = None, **keys))]
    fn new(
        py: Python<'_>,
        profile: Option<&str>,
        keys: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let profile = profile_of(profile)?;
        let (settings, moot) = with_keys(
            &profiled(&Settings::default(), profile, keys)?,
            profile,
            keys,
        )?;
        warn_moot(py, &moot, |k| given_keys(keys).iter().any(|g| g == k))?;
        Ok(Self {
            settings,
            map: MapSection::default(),
        })
    }

    /// Read a TOML config file as ``rhoplan run --config`` does.
    ///
    /// Parameters
    /// ----------
    /// path : str or os.PathLike
    ///     The file: a ``[simulation]`` table of settings and an optional ``[map]`` table
    ///     (``file``, ``scen``, relative to the file's folder; see ``map_file``).
    /// profile : str, optional
    ///     A profile applied over the file's settings and under the keywords, as
    ///     ``rhoplan run --config FILE --profile NAME`` does (``"paper"`` or ``"scale"``; see
    ///     ``Config``).
    /// **keys
    ///     Keys that override the file's (and the profile's), as the command's flags do;
    ///     ``None`` sets a key to its default (with a profile, the profile's value).
    ///
    /// Returns
    /// -------
    /// Config
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     The message the ``rhoplan`` command prints for the same file
    ///     (``c.toml:3:1: unknown key `robts` in [simulation] (did you mean `robots`?)``).
    #[staticmethod]
    #[pyo3(signature = (path, *, profile = None, **keys))]
    fn from_toml(
        py: Python<'_>,
        path: PathBuf,
        profile: Option<&str>,
        keys: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let profile = profile_of(profile)?;
        let text = read_text(&path)?;
        let places = config_text::check_keys(&path, &text, &Self::keys()).map_err(value_error)?;
        let file: ConfigFile = toml::from_str(&text)
            .map_err(|e| value_error(config_text::type_error(&path, &text, &places, &e)))?;
        let base = path.parent().unwrap_or(Path::new(""));
        let map = MapSection {
            file: file.map.file.map(|p| base.join(p)),
            scen: file.map.scen.map(|p| base.join(p)),
        };
        let given = given_keys(keys);
        let settings = merge(&profiled(&file.simulation, profile, keys)?, profile, keys)?;
        let resolved = settings.resolve().map_err(|e| {
            // Where the faulty value came from: a keyword (no place), or the file.
            let place = if e.key.split('/').any(|k| given.iter().any(|g| g == k)) {
                String::new()
            } else {
                places.prefix("simulation", e.key)
            };
            value_error(format!("{place}invalid setting {e}"))
        })?;
        warn_moot(py, &resolved.moot, |k| {
            given.iter().any(|g| g == k) || places.place("simulation", k).is_some()
        })?;
        Ok(Self { settings, map })
    }

    /// A copy with some keys changed (``None`` sets a key back to its default).
    ///
    /// Parameters
    /// ----------
    /// profile : str, optional
    ///     A profile applied over this config's settings and under the keys (``"paper"`` or
    ///     ``"scale"``; see ``Config``); then ``None`` sets a key to the profile's value.
    /// **keys
    ///     The keys to change.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     As ``Config(**keys)``.
    #[pyo3(signature = (*, profile = None, **keys))]
    fn replace(
        &self,
        py: Python<'_>,
        profile: Option<&str>,
        keys: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let profile = profile_of(profile)?;
        let (settings, moot) = with_keys(&profiled(&self.settings, profile, keys)?, profile, keys)?;
        warn_moot(py, &moot, |k| given_keys(keys).iter().any(|g| g == k))?;
        Ok(Self {
            settings,
            map: self.map.clone(),
        })
    }

    /// Every key and its value, as ``metrics.json`` echoes the settings of a run.
    ///
    /// Returns
    /// -------
    /// dict
    ///     Key to value (``int``, ``float``, ``bool``, ``str``, ``list``, or ``None``). The
    ///     library leaves a few keys out of its echo while they are at their default
    ///     (``visibility``, ``communication``, ``unseen_cells``, ``record_views``); they are
    ///     ``None`` here, which as a keyword also means "the default".
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let echo = to_python(py, &self.settings)?.cast_into::<PyDict>()?;
        let all = PyDict::new(py);
        for key in Self::keys() {
            all.set_item(key, echo.get_item(key)?)?;
        }
        Ok(all)
    }

    /// The keys a Config (and the TOML ``[simulation]`` table) accepts, in the library's
    /// order.
    #[staticmethod]
    fn keys() -> Vec<&'static str> {
        serde_aux::serde_introspection::serde_introspect::<Settings>().to_vec()
    }

    /// The map file of the config file's ``[map]`` table (``None`` without one): a
    /// ``Simulation`` of this config with no ``grid`` reads it, as the command does.
    #[getter]
    fn map_file(&self) -> Option<PathBuf> {
        self.map.file.clone()
    }

    /// The scenario file (MovingAI ``.scen``) of the config file's ``[map]`` table, or
    /// ``None``.
    #[getter]
    fn scen_file(&self) -> Option<PathBuf> {
        self.map.scen.clone()
    }

    fn __getattr__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        match self.to_dict(py)?.get_item(name)? {
            Some(value) => Ok(value),
            None => Err(pyo3::exceptions::PyAttributeError::new_err(format!(
                "'Config' has no key '{name}' (Config.keys() lists them)"
            ))),
        }
    }

    fn __setattr__(&self, name: &str, _value: Bound<'_, PyAny>) -> PyResult<()> {
        let keys = Self::keys();
        let message = if keys.contains(&name) {
            format!(
                "a Config is immutable: config.replace({name}=...) returns a copy with '{name}' \
                 changed"
            )
        } else if ["map_file", "scen_file"].contains(&name) {
            format!("a Config is immutable: '{name}' is read from a config file's [map] table")
        } else {
            match config_text::unknown_key("simulation", name, &keys) {
                Some(unknown) => format!("'Config' has no key '{name}': {unknown}"),
                None => format!("'Config' has no key '{name}'"),
            }
        };
        Err(pyo3::exceptions::PyAttributeError::new_err(message))
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let mine = self.to_dict(py)?;
        let defaults = Self::of(Settings::default()).to_dict(py)?;
        let mut parts = Vec::new();
        for (key, value) in mine.iter() {
            if !defaults
                .get_item(&key)?
                .is_some_and(|d| d.eq(&value).unwrap_or(false))
            {
                parts.push(format!("{}={}", key.str()?, value.repr()?));
            }
        }
        Ok(format!("rhoplan.Config({})", parts.join(", ")))
    }
}

impl Config {
    /// The library's settings.
    pub(crate) fn settings(&self) -> &Settings {
        &self.settings
    }

    /// A config of these settings and no `[map]` table.
    pub(crate) fn of(settings: Settings) -> Self {
        Self {
            settings,
            map: MapSection::default(),
        }
    }
}

/// A `UserWarning` for each setting `given` that the others make moot, as the command warns
/// of a flag or a config key without effect (the library's rules, from [`Settings::resolve`]).
fn warn_moot(py: Python<'_>, moot: &[Moot], given: impl Fn(&str) -> bool) -> PyResult<()> {
    for m in moot.iter().filter(|m| given(m.key)) {
        let text = format!("`{}` has no effect {}; it is ignored", m.key, m.why);
        crate::user_warning(py, text)?;
    }
    Ok(())
}

/// The names of the keywords given.
fn given_keys(keys: Option<&Bound<'_, PyDict>>) -> Vec<String> {
    keys.map(|d| {
        d.keys()
            .iter()
            .filter_map(|k| k.extract::<String>().ok())
            .collect()
    })
    .unwrap_or_default()
}

/// The profile named `name` (none: [`Profile::Paper`], the defaults), as the command's
/// `--profile` reads it.
fn profile_of(name: Option<&str>) -> PyResult<Profile> {
    match name {
        None => Ok(Profile::Paper),
        Some(name) => parse_name(name, "profile", "paper or scale").map_err(value_error),
    }
}

/// `base` under `profile`, applied with the tasks that `keys` give (what the scale profile
/// sets depends on them), as the command applies `--tasks` before `--profile`.
fn profiled(
    base: &Settings,
    profile: Profile,
    keys: Option<&Bound<'_, PyDict>>,
) -> PyResult<Settings> {
    let tasks = merge(base, Profile::Paper, keys)?.tasks;
    Ok(profile.apply(Settings {
        tasks,
        ..base.clone()
    }))
}

/// `base` with `keys` applied, then resolved; errors as the command prints them for flags.
/// A key set to `None` takes its value under `profile`.
fn with_keys(
    base: &Settings,
    profile: Profile,
    keys: Option<&Bound<'_, PyDict>>,
) -> PyResult<(Settings, Vec<Moot>)> {
    let settings = merge(base, profile, keys)?;
    let resolved = settings
        .resolve()
        .map_err(|e: ConfigError| value_error(format!("invalid setting {e}")))?;
    Ok((settings, resolved.moot))
}

/// `base` with `keys` applied (not validated): `base` as a TOML table, each key replaced (for
/// `None`, by its default under `profile`, or removed when that default is not written),
/// read back as TOML text, as the command reads its config file.
fn merge(
    base: &Settings,
    profile: Profile,
    keys: Option<&Bound<'_, PyDict>>,
) -> PyResult<Settings> {
    let Some(keys) = keys.filter(|k| !k.is_empty()) else {
        return Ok(base.clone());
    };
    let as_table = |s: &Settings| {
        toml::Table::try_from(s)
            .map_err(|e| value_error(format!("the settings cannot be written as TOML: {e}")))
    };
    let mut table = as_table(base)?;
    // The profile's values for the tasks in `base` (it sets other keys for lifelong tasks);
    // the tasks' own default is the library's.
    let mut defaults = as_table(&profile.apply(Settings {
        tasks: base.tasks,
        ..Settings::default()
    }))?;
    defaults.remove("tasks");
    for (key, value) in keys.iter() {
        let key: String = key.extract()?;
        // The command's messages for the same key in its config file's [simulation] (a key
        // set to `None` too: a misspelled key is an error, whatever its value).
        let keys = Config::keys();
        if let Some(message) = config_text::unknown_key("simulation", &key, &keys) {
            return Err(value_error(message));
        }
        if value.is_none() {
            match defaults.get(&key) {
                Some(default) => table.insert(key, default.clone()),
                None => table.remove(&key),
            };
            continue;
        }
        let value = toml_value(&key, &value)?;
        // Read the key alone first, so that an error names it (the whole table could fail on
        // any of the keys given).
        let one = toml::Table::from_iter([(key.clone(), value.clone())]);
        read_table::<Settings>(&one)
            .map_err(|m| value_error(config_text::keyed("simulation", &key, &m)))?;
        table.insert(key, value);
    }
    read_table(&table).map_err(value_error)
}

/// A Python value as TOML: numpy arrays and scalars through `tolist()`, then as pythonize
/// reads plain Python values (bool, int, float, str, list, tuple, dict).
fn toml_value(key: &str, value: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    let plain = if value.hasattr("tolist")? && !value.is_instance_of::<PyString>() {
        value.call_method0("tolist")?
    } else {
        value.clone()
    };
    crate::convert::check_depth(&plain, key).map_err(value_error)?;
    pythonize::depythonize::<toml::Value>(&plain)
        .map_err(|e| value_error(format!("{key}: {e} (not a TOML value)")))
}

/// `T` from `table` written as TOML text and read back with `toml::from_str`, the command's
/// reader; the error is toml's message.
fn read_table<T: serde::de::DeserializeOwned>(table: &toml::Table) -> Result<T, String> {
    let text = toml::to_string(table).map_err(|e| e.to_string())?;
    toml::from_str(&text).map_err(|e| config_text::plain_types(e.message()))
}
