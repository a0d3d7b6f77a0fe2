"""Layering: the core packages never pull in the UI stack, and lower layers never import upper ones.

tracks <- physics <- agents <- app. Every module of the packages under test is imported (found
with pkgutil) in a fresh interpreter, then its sys.modules is inspected: an import that some
other test already made cannot hide a violation.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
UI = ("pygame", "matplotlib", "rich", "av")
CORE = ("tracks", "physics", "agents")

_PROBE = textwrap.dedent(
    """
    import importlib, json, pkgutil, sys

    packages = sys.argv[1].split(",")
    imported = []
    for name in packages:
        package = importlib.import_module(name)
        imported.append(name)
        for info in pkgutil.walk_packages(package.__path__, name + "."):
            importlib.import_module(info.name)
            imported.append(info.name)
    tops = sorted({m.split(".")[0] for m in sys.modules})
    print(json.dumps({"imported": imported, "tops": tops}))
    """
)


def _import_in_fresh_interpreter(packages: tuple[str, ...]) -> tuple[list[str], set[str]]:
    """(modules imported, top-level names in sys.modules) after importing every module."""
    done = subprocess.run(
        [sys.executable, "-c", _PROBE, ",".join(packages)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.strip().splitlines()[-1])
    return result["imported"], set(result["tops"])


def test_core_packages_never_import_the_ui_stack():
    imported, tops = _import_in_fresh_interpreter(CORE)
    for expected in ("tracks.progress", "physics.world", "physics.raycast", "agents.episode"):
        assert expected in imported  # discovery really walked the packages
    assert not tops & set(UI), f"importing {CORE} loaded {sorted(tops & set(UI))}"
    assert "app" not in tops


@pytest.mark.parametrize(
    ("package", "forbidden"),
    [
        ("tracks", ("pymunk", "physics", "agents", "app", *UI)),
        ("physics", ("agents", "app", *UI)),
        ("agents", ("app", *UI)),
    ],
)
def test_lower_layers_never_import_upper_ones(package, forbidden):
    imported, tops = _import_in_fresh_interpreter((package,))
    assert len(imported) > 1 and all(m.split(".")[0] == package for m in imported)
    loaded = sorted(tops & set(forbidden))
    assert not loaded, f"importing every {package} module loaded {loaded}"
