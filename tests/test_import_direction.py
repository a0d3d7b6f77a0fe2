"""Layering: the core packages never pull in the UI stack, and lower layers never import upper ones.

symnav.tracks <- symnav.physics <- symnav.agents <- symnav.app. Every module of the packages
under test is imported (found with pkgutil) in a fresh interpreter, then its sys.modules is
inspected: an import that some other test already made cannot hide a violation.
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
    print(json.dumps({"imported": imported, "loaded": sorted(sys.modules)}))
    """
)


def _import_in_fresh_interpreter(layers: tuple[str, ...]) -> tuple[list[str], set[str]]:
    """(modules imported, names loaded) after importing every module of symnav.<layer>.

    Names loaded are the top-level names of sys.modules, with symnav's own subpackages
    spelt out (`symnav.app`), so a layer that loaded another shows it.
    """
    done = subprocess.run(
        [sys.executable, "-c", _PROBE, ",".join(f"symnav.{layer}" for layer in layers)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.strip().splitlines()[-1])
    loaded = set()
    for module in result["loaded"]:
        parts = module.split(".")
        loaded.add(".".join(parts[:2]) if parts[0] == "symnav" else parts[0])
    return result["imported"], loaded


def test_core_packages_never_import_the_ui_stack():
    imported, loaded = _import_in_fresh_interpreter(CORE)
    for expected in ("tracks.progress", "physics.world", "physics.raycast", "agents.episode"):
        assert f"symnav.{expected}" in imported  # discovery really walked the packages
    assert not loaded & set(UI), f"importing {CORE} loaded {sorted(loaded & set(UI))}"
    assert "symnav.app" not in loaded


@pytest.mark.parametrize(
    ("layer", "forbidden"),
    [
        ("tracks", ("pymunk", "symnav.physics", "symnav.agents", "symnav.app", *UI)),
        ("physics", ("symnav.agents", "symnav.app", *UI)),
        ("agents", ("symnav.app", *UI)),
    ],
)
def test_lower_layers_never_import_upper_ones(layer, forbidden):
    imported, loaded = _import_in_fresh_interpreter((layer,))
    assert len(imported) > 1 and all(m.startswith(f"symnav.{layer}") for m in imported)
    assert "symnav.tracks" in loaded
    bad = sorted(loaded & set(forbidden))
    assert not bad, f"importing every symnav.{layer} module loaded {bad}"
