"""What importing a module of symnav.app loads, seen in a fresh interpreter's sys.modules.

The command line, the replays, the plots (matplotlib is imported inside their functions),
the editor's model and the SDL set-up never load pygame, av or matplotlib at import.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("pygame", "av", "matplotlib")
_PROBE = (
    "import importlib, json, sys; importlib.import_module(sys.argv[1]); "
    "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))"
)


def _loaded_by(module: str) -> set[str]:
    """Top-level names in sys.modules after importing `module` in a fresh interpreter."""
    done = subprocess.run(
        [sys.executable, "-c", _PROBE, module], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    return set(json.loads(done.stdout.strip().splitlines()[-1]))


@pytest.mark.parametrize(
    "module",
    [
        "symnav.app.cli",
        "symnav.app.replay",
        "symnav.app.plots",
        "symnav.app.editor_model",
        "symnav.app.display",
    ],
)
def test_importing_loads_no_ui_stack(module):
    assert not _loaded_by(module) & set(HEAVY)


def test_the_probe_sees_pygame_when_it_is_loaded():
    assert "pygame" in _loaded_by("symnav.app.window_loop")
