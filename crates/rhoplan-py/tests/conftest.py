"""Shared helpers: the repository's folders and the `rhoplan` command's binary."""

import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
MAPS = REPO / "tests" / "data" / "maps"


def _binary():
    given = os.environ.get("RHOPLAN_BIN")
    if given:
        return Path(given)
    for profile in ("release", "debug"):
        path = REPO / "target" / profile / "rhoplan"
        if path.exists():
            return path
    return None


@pytest.fixture(scope="session")
def cli():
    """Run the `rhoplan` command: cli(*args) -> CompletedProcess (text). Skipped when its
    binary is not built (`cargo build --release`, or RHOPLAN_BIN), except under CI=true."""
    binary = _binary()
    if binary is None or not binary.exists():
        message = "the rhoplan binary is not built (cargo build --release, or set RHOPLAN_BIN)"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)

    def run(*args, cwd=None):
        return subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True,
                              cwd=cwd)

    return run


def cli_error(done):
    """The message of a failed command, without its `error: ` prefix."""
    assert done.returncode == 2, done
    text = done.stderr.strip()
    assert text.startswith("error: "), text
    return text[len("error: "):]


def load_json(path):
    with open(path) as f:
        return json.load(f)
