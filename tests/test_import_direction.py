"""Layering: the core packages never pull in the UI stack, and lower layers never import upper ones.

symnav.tracks <- symnav.physics <- symnav.agents <- symnav.app. Every module of the packages
under test is imported (found with pkgutil) in a fresh interpreter, then its sys.modules is
inspected: an import that some other test already made cannot hide a violation.
"""

from __future__ import annotations

import ast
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


# ---- the rooms of the house (CONTRIBUTING.md) --------------------------------------------------
# Each room may import the rooms listed, and nothing else of symnav; `symnav.app` itself (its
# __init__: the version) is open to all. Imports inside functions count as much as those at the
# top. The faces of app/ are its modules at the top: entry and __main__ start the command line,
# which stands on api, bench and gym_env, which stand on the rooms.
_LOWER = ("tracks.infra", "tracks", "physics", "agents")
ALLOWED: dict[str, tuple[str, ...]] = {
    "tracks.infra": (),
    "tracks": ("tracks.infra",),
    "physics": ("tracks.infra", "tracks"),
    "agents": ("tracks.infra", "tracks", "physics"),
    "app.runs": _LOWER,
    "app.setup": _LOWER,
    "app.replay": (*_LOWER, "app.runs", "app.setup"),
    "app.media": (*_LOWER, "app.runs", "app.setup", "app.replay"),
    "app.training": (*_LOWER, "app.runs", "app.setup", "app.replay", "app.media"),
    "app.gui": (*_LOWER, "app.setup", "app.replay", "app.media"),
    "app.experiments": (
        *_LOWER,
        "app.runs",
        "app.setup",
        "app.replay",
        "app.media",
        "app.training",
    ),
    "app.faces": (*_LOWER, "app.runs", "app.setup", "app.replay", "app.media", "app.training"),
    "app.cli": (
        *_LOWER,
        *("app.runs", "app.setup", "app.replay", "app.media", "app.training", "app.gui"),
        *("app.experiments", "app.faces"),
    ),
    "app.entry": ("app.cli", "app.runs", "tracks.infra"),
}
ENTRY_FACES = ("entry", "__main__")
PACKAGES = {"app": "symnav.app", "agents": "symnav.agents", "physics": "symnav.physics"}
PACKAGES["tracks"] = "symnav.tracks"


def _modules() -> dict[str, Path]:
    """Every module of symnav in the checkout: dotted name -> file."""
    found = {}
    for folder, package in PACKAGES.items():
        for path in (ROOT / folder).rglob("*.py"):
            parts = [p for p in path.relative_to(ROOT / folder).with_suffix("").parts]
            found[".".join([package, *(p for p in parts if p != "__init__")])] = path
    return found


def _imports(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the symnav modules it imports anywhere in its file (functions included)."""
    edges = {}
    for name, path in modules.items():
        out = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("symnav."):
                for alias in node.names:
                    child = f"{node.module}.{alias.name}"
                    out.add(child if child in modules else node.module)
            elif isinstance(node, ast.Import):
                out |= {a.name for a in node.names if a.name.startswith("symnav.")}
        edges[name] = {m for m in out if m in modules and m != name}
    return edges


def room_of(module: str) -> str | None:
    """The room (ALLOWED's key) of a dotted module; None for symnav.app's own __init__."""
    parts = module.split(".")[1:]
    if parts == ["app"]:
        return None
    if parts[0] == "app":
        if len(parts) == 2:
            return "app.entry" if parts[1] in ENTRY_FACES else "app.faces"
        return f"app.{parts[1]}"
    if parts[:2] == ["tracks", "infra"]:
        return "tracks.infra"
    return parts[0]


def test_every_import_follows_the_table_of_rooms():
    modules = _modules()
    assert {"symnav.app.cli.main", "symnav.tracks.infra.jit", "symnav.app.api"} <= set(modules)
    rooms = {room_of(m) for m in modules} - {None}
    assert rooms == set(ALLOWED), "a room without a row in ALLOWED, or a row without a room"
    wrong = [
        f"{source} imports {target}"
        for source, targets in _imports(modules).items()
        for target in sorted(targets)
        if (room_of(target) is not None and room_of(target) != room_of(source)
            and room_of(target) not in ALLOWED[room_of(source)])
    ]  # fmt: skip
    assert not wrong, "\n".join(wrong)


def test_no_import_circle_even_through_functions():
    edges = _imports(_modules())
    state: dict[str, int] = {}  # 1: on the path being walked, 2: done

    def walk(module: str, path: list[str]) -> list[str] | None:
        state[module] = 1
        for target in sorted(edges[module]):
            if state.get(target) == 1:
                return [*path[path.index(target) :], target] if target in path else [target]
            if target not in state and (circle := walk(target, [*path, target])):
                return circle
        state[module] = 2
        return None

    for module in sorted(edges):
        if module not in state and (circle := walk(module, [module])):
            raise AssertionError("import circle: " + " -> ".join(circle))


def test_app_keeps_at_most_eight_files_at_its_top():
    top = sorted(p.name for p in (ROOT / "app").glob("*.py"))
    assert len(top) <= 8, top


MAX_FILE_LINES = 600
MAX_FUNCTION_LINES = 80
MAX_LONG_FUNCTIONS = 3
LONG_REASON = f"Longer than {MAX_FUNCTION_LINES} lines"


def _source_files() -> list[Path]:
    return [
        path
        for folder in ("app", "agents", "physics", "tracks", "examples")
        for path in sorted((ROOT / folder).rglob("*.py"))
    ]


def test_no_source_file_is_over_600_lines():
    long = {
        str(path.relative_to(ROOT)): lines
        for path in _source_files()
        if (lines := len(path.read_text(encoding="utf-8").splitlines())) > MAX_FILE_LINES
    }
    assert long == {}


def test_at_most_three_long_functions_each_saying_why():
    long = {}
    for path in _source_files():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    long[f"{path.relative_to(ROOT)}:{node.name}"] = ast.get_docstring(node) or ""
    assert len(long) <= MAX_LONG_FUNCTIONS, sorted(long)
    assert [name for name, doc in long.items() if LONG_REASON not in doc] == []
