"""What importing a module of symnav.app loads, seen in a fresh interpreter's sys.modules.

The command line, the replays, the plots (matplotlib is imported inside their functions),
the editor's model and the SDL set-up never load pygame, av or matplotlib at import.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow  # (pyproject.toml: what slow holds)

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
        "symnav.app.cli.main",
        "symnav.app.replay.controller",
        "symnav.app.media.plots",
        "symnav.app.gui.editor_model",
        "symnav.app.media.display",
    ],
)
def test_importing_loads_no_ui_stack(module):
    assert not _loaded_by(module) & set(HEAVY)


def test_the_probe_sees_pygame_when_it_is_loaded():
    assert "pygame" in _loaded_by("symnav.app.gui.window_loop")


_COMPILED = (
    "import importlib, json, pkgutil, sys\n"
    "names = []\n"
    "for sub in ('tracks', 'physics', 'agents', 'app'):\n"
    "    package = importlib.import_module('symnav.' + sub)\n"
    "    prefix = package.__name__ + '.'\n"
    "    found = pkgutil.walk_packages(package.__path__, prefix)\n"
    "    names += [m.name for m in found if not m.name.endswith('__main__')]\n"
    "for name in names:\n"
    "    importlib.import_module(name)\n"
    "from numba.core.registry import CPUDispatcher\n"
    "kernels = {}\n"
    "for name in names:\n"
    "    for attr, value in vars(sys.modules[name]).items():\n"
    "        if isinstance(value, CPUDispatcher):\n"
    "            kernels[name + '.' + attr] = len(value.signatures)\n"
    "print(json.dumps(kernels))"
)


def test_importing_every_module_compiles_no_kernel():
    """numba compiles (or loads from its cache) a kernel at its first call, never at import,
    so `symnav --help` and the light commands pay nothing for the kernels."""
    done = subprocess.run(
        [sys.executable, "-c", _COMPILED], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    kernels = json.loads(done.stdout.strip().splitlines()[-1])
    assert len(kernels) >= 5  # (the ray caster's, the network's, the progress lookup, YUV...)
    assert "symnav.app.media.yuv420._convert" in kernels
    assert {name: n for name, n in kernels.items() if n} == {}
