"""rhoplan.Config: the command's keys and defaults, its TOML reader and its messages."""

import numpy as np
import pytest

import rhoplan
from conftest import cli_error, load_json

# Bad [simulation] lines, as a config file would hold them.
BAD_LINES = [
    "robts = 3",                      # unknown key
    'robots = "x"',                   # wrong type
    "steps = 1.5",                    # a float for an integer
    "change_rate = 101",              # out of range
    "robots = 0",
    'policy = "fixed:0"',             # a bad value the key's own parser refuses
    'visibility = -2',
    'planner = "dijkstra"',
    "replan_horizon = 0",
    'bounded_search = true',          # needs a time-window policy
    'tasks = "forever"',              # once or lifelong
    "tasks = 1",
]


def test_defaults_are_the_commands(cli, tmp_path):
    """Config() has the keys and defaults the command echoes for a run with no flags."""
    out = tmp_path / "m.json"
    done = cli("run", "--steps", "1", "--quiet", "--metrics", out)
    assert done.returncode == 0, done.stderr
    echoed = load_json(out)["config"]
    mine = rhoplan.Config(steps=1).to_dict()
    assert {k: v for k, v in mine.items() if k in echoed} == echoed
    assert all(mine[k] is None for k in set(mine) - set(echoed))
    # The keys the echo leaves out at their default are None, and None means the default.
    assert set(mine) == set(rhoplan.Config.keys())
    assert rhoplan.Config(**mine) == rhoplan.Config(steps=1)


@pytest.mark.parametrize("line", BAD_LINES)
def test_errors_are_the_commands(cli, tmp_path, line):
    """A bad key or value raises ValueError with the message the command prints: from a file
    the same text; as a keyword, the key in place of the file's line and column."""
    path = tmp_path / "bad.toml"
    path.write_text(f"[simulation]\n{line}\n")
    expected = cli_error(cli("run", "--config", path, "--quiet"))
    with pytest.raises(ValueError) as raised:
        rhoplan.Config.from_toml(path)
    assert str(raised.value) == expected
    # The same line as a keyword.
    key, value = (s.strip() for s in line.split("=", 1))
    value = {"true": True, "false": False}.get(value, value)
    if isinstance(value, str):
        value = value.strip('"') if value.startswith('"') else float(value) if "." in value else int(value)
    keywords = {key: value}
    if key == "bounded_search":
        keywords["policy"] = "adaptive"
    with pytest.raises(ValueError) as raised:
        rhoplan.Config(**keywords)
    file_part = f"{path}:2:"
    assert expected.startswith(file_part), expected
    after_place = expected[len(file_part):].split(": ", 1)[1]
    assert str(raised.value) in (after_place, f"{key}: {after_place}"), (raised.value, expected)


def test_file_errors_are_the_commands(cli, tmp_path):
    cases = {
        "missing.toml": None,
        "syntax.toml": "[simulation]\nrobots = = 3\n",
        "table.toml": "[simulation]\nrobots = 3\n[maps]\nfile = 'x'\n",
        "utf8.toml": b"[simulation]\nseed = 1 # \xff\n",
    }
    for name, text in cases.items():
        path = tmp_path / name
        if isinstance(text, bytes):
            path.write_bytes(text)
        elif text is not None:
            path.write_text(text)
        expected = cli_error(cli("run", "--config", path, "--quiet"))
        with pytest.raises(ValueError) as raised:
            rhoplan.Config.from_toml(path)
        assert str(raised.value) == expected


def test_from_toml_reads_the_file_and_keywords_override_it(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[simulation]\nrobots = 7\npolicy = "fixed:2"\n[map]\nfile = "m.map"\n')
    c = rhoplan.Config.from_toml(path)
    assert (c.robots, c.policy, c.seed) == (7, "fixed:2", 1)
    assert c.map_file == tmp_path / "m.map" and c.scen_file is None
    c = rhoplan.Config.from_toml(path, robots=9, seed=None)
    assert (c.robots, c.policy) == (9, "fixed:2")
    # A keyword's value error names no file place, as a flag's does in the command.
    with pytest.raises(ValueError, match=r"^invalid setting change_rate: 200 "):
        rhoplan.Config.from_toml(path, change_rate=200)


def test_keys_read_as_attributes_and_replace_copies():
    c = rhoplan.Config(robots=5, policy="window:adaptive", replan_horizon=16)
    assert (c.robots, c.policy, c.replan_horizon, c.assignment) == (5, "window:adaptive", 16, None)
    d = c.replace(robots=6, replan_horizon=None)
    assert (d.robots, d.replan_horizon, c.robots) == (6, None, 5)
    assert d.policy == "window:adaptive"
    assert c == rhoplan.Config(**c.to_dict()) and c != d
    with pytest.raises(AttributeError, match="no key 'robts'"):
        c.robts
    assert repr(rhoplan.Config(seed=3)) == "rhoplan.Config(seed=3)"


def test_a_config_is_read_only_and_says_so():
    c = rhoplan.Config(robots=5)
    with pytest.raises(AttributeError, match=r"immutable: config.replace\(robots=...\)"):
        c.robots = 7
    with pytest.raises(AttributeError, match="did you mean `robots`"):
        c.robts = 7
    with pytest.raises(AttributeError, match="immutable"):
        c.map_file = "m.map"
    assert c.robots == 5 and c.replace(robots=7).robots == 7


def test_messages_say_python_types_not_rust_ones(cli, tmp_path):
    """A value of the wrong type names the kind of value wanted, as the command now does."""
    for keywords, wanted in ((dict(robots="x"), "expected a whole number from 0"),
                             (dict(robots=2.5), "expected a whole number from 0"),
                             (dict(change_rate="fast"), "expected a number"),
                             (dict(keep_connected=3), "expected true or false")):
        with pytest.raises(ValueError) as raised:
            rhoplan.Config(**keywords)
        message = str(raised.value)
        assert wanted in message, message
        for rust in ("usize", "u32", "u64", "f64", "a boolean"):
            assert rust not in message, message
    path = tmp_path / "bad.toml"
    path.write_text('[simulation]\nrobots = "x"\n')
    assert "expected a whole number from 0" in cli_error(cli("run", "--config", path))


def test_help_lists_every_key():
    doc = rhoplan.Config.__doc__
    for key in rhoplan.Config.keys():
        assert f"``{key}``" in doc, key


def test_numpy_values_are_plain_values():
    c = rhoplan.Config(seed=np.uint64(7), robots=np.int32(4), change_rate=np.float32(0.5),
                       range_table=np.array([[0.5, 3], [100, 1]], dtype=object))
    assert (c.seed, c.robots, c.change_rate) == (7, 4, 0.5)
    assert c.range_table == [[0.5, 3], [100.0, 1]]
    with pytest.raises(ValueError, match="^robots: "):
        rhoplan.Config(robots={1, 2})


def test_config_reads_new_keys_without_binding_changes():
    """Every key the library's Config has is a keyword: the list comes from the library."""
    keys = rhoplan.Config.keys()
    assert keys[:3] == ["width", "height", "robots"]
    assert {"bounded_search", "visibility", "record_views"} <= set(keys)
    for key in keys:
        value = rhoplan.Config().to_dict()[key]
        assert rhoplan.Config(**{key: value}) == rhoplan.Config()


SCALE = dict(planner="astar", policy="window:adaptive", replan_horizon=16,
             replanning="repair", bounded_search=True, motion="joint", index_horizon=32)
# With lifelong tasks: the lacam layer, only the next step's collisions avoided.
SCALE_LIFELONG = dict(SCALE, motion="lacam", policy="window:1", space_time_replan=False)


def test_tasks_key():
    """tasks = "once" (the default, left out of the echo) or "lifelong", as a keyword and in
    a config file; a bad value names the key."""
    assert rhoplan.Config().tasks is None and rhoplan.Config(tasks="once") == rhoplan.Config()
    c = rhoplan.Config(tasks="lifelong")
    assert c.tasks == "lifelong" and c.to_dict()["tasks"] == "lifelong"
    assert "tasks" in rhoplan.Config.keys()
    assert repr(c) == "rhoplan.Config(tasks='lifelong')"
    assert c.replace(tasks=None) == rhoplan.Config()
    with pytest.raises(ValueError, match=r"^tasks: unknown variant `forever`, expected `once` or `lifelong`"):
        rhoplan.Config(tasks="forever")
    with pytest.raises(ValueError, match=r"^tasks: "):
        c.replace(tasks=2)


def test_tasks_in_a_config_file(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[simulation]\nrobots = 7\ntasks = "lifelong"\n')
    c = rhoplan.Config.from_toml(path)
    assert (c.robots, c.tasks) == (7, "lifelong")
    assert rhoplan.Config.from_toml(path, tasks="once").tasks is None
    path.write_text('[simulation]\ntasks = "Lifelong"\n')
    with pytest.raises(ValueError, match=r"c\.toml:2:\d+: .*unknown variant `Lifelong`"):
        rhoplan.Config.from_toml(path)


def test_scale_profile_then_keys():
    """profile="scale" sets the command's seven scale settings first; keys override them, and
    a key set to None takes the profile's value."""
    scale = rhoplan.Config(profile="scale")
    assert scale == rhoplan.Config(**SCALE)
    assert rhoplan.Config(profile="paper") == rhoplan.Config()
    c = rhoplan.Config(profile="scale", robots=500, planner="bfs", replan_horizon=None)
    assert (c.robots, c.planner, c.replan_horizon, c.motion) == (500, "bfs", 16, "joint")
    # Over a config's settings, under the keys, as --profile over a config file.
    base = rhoplan.Config(robots=9, policy="fixed:2", tasks="lifelong")
    d = base.replace(profile="scale", motion="hold")
    assert d == rhoplan.Config(robots=9, tasks="lifelong",
                               **{**SCALE_LIFELONG, "motion": "hold"})
    assert base.replace(profile="paper") == base
    # With lifelong tasks, given as a key, the profile sets the lacam layer, as the command.
    lifelong = rhoplan.Config(profile="scale", tasks="lifelong")
    assert lifelong == rhoplan.Config(tasks="lifelong", **SCALE_LIFELONG)
    assert rhoplan.Config(profile="scale", tasks="lifelong", policy=None).policy == "window:1"
    # Not a key: not in keys() or to_dict(); the Config holds the settings it made.
    assert "profile" not in rhoplan.Config.keys() and "profile" not in scale.to_dict()
    with pytest.raises(ValueError, match=r"^unknown profile 'big' \(expected paper or scale\)$"):
        rhoplan.Config(profile="big")
    with pytest.raises(ValueError, match="unknown profile"):
        rhoplan.Config.from_toml("none.toml", profile="Scale")


def test_scale_profile_as_the_command(cli, tmp_path):
    """Config(profile=..., **keys) and from_toml(path, profile=..., **keys) are the command's
    --profile with flags after it, over its --config file."""
    out = tmp_path / "m.json"
    done = cli("run", "--profile", "scale", "--robots", "30", "--steps", "1", "--quiet",
               "--metrics", out)
    assert done.returncode == 0, done.stderr
    echoed = load_json(out)["config"]
    mine = rhoplan.Config(profile="scale", robots=30, steps=1)
    assert mine.to_dict() == {k: echoed.get(k) for k in rhoplan.Config.keys()}
    path = tmp_path / "c.toml"
    path.write_text('[simulation]\nplanner = "bfs"\nreplan_horizon = 4\nsteps = 1\n'
                    'tasks = "lifelong"\n')
    done = cli("run", "--config", path, "--profile", "scale", "--motion", "hold", "--quiet",
               "--metrics", out)
    assert done.returncode == 0, done.stderr
    echoed = load_json(out)["config"]
    mine = rhoplan.Config.from_toml(path, profile="scale", motion="hold")
    assert mine.to_dict() == {k: echoed.get(k) for k in rhoplan.Config.keys()}
    assert (mine.planner, mine.replan_horizon, mine.motion) == ("astar", 16, None)


def test_a_misspelled_key_set_to_none_is_an_error_too():
    """None means "the default" for a key, but a key that does not exist is refused whatever
    its value, with the command's suggestion."""
    with pytest.raises(ValueError, match="robts") as raised:
        rhoplan.Config(robts=None)
    assert "robots" in str(raised.value)
    with pytest.raises(ValueError, match="robts"):
        rhoplan.Config().replace(robts=None)


def test_a_key_without_effect_warns_as_the_command_does_and_the_config_stands():
    with pytest.warns(UserWarning, match=r"`change_mode` has no effect with a change rate of 0"):
        c = rhoplan.Config(change_rate=0, change_mode="teleport")
    assert c.change_mode == "teleport"
    # A key that has its effect says nothing.
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rhoplan.Config(change_rate=5, change_mode="teleport")
