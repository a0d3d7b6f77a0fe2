"""Packaging: the tests run against the installed symnav, which adds one top-level name."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
import sysconfig
from importlib import metadata
from pathlib import Path

import symnav
import symnav.app

ROOT = Path(__file__).resolve().parents[1]


def _installed() -> metadata.Distribution:
    """symnav's record in site-packages (not the symnav.egg-info a build leaves in the checkout)."""
    (dist,) = metadata.distributions(name="symnav", path=[sysconfig.get_paths()["purelib"]])
    return dist


def _editable() -> bool:
    text = _installed().read_text("direct_url.json") or "{}"
    return bool(json.loads(text).get("dir_info", {}).get("editable"))


def test_the_tests_import_the_installed_package():
    where = Path(symnav.app.__file__).resolve()
    if _editable():
        assert where == ROOT / "app" / "__init__.py"
    else:  # the copy pip made (the venv may sit inside the checkout, as in CI)
        assert where != ROOT / "app" / "__init__.py"
        assert where.parent.parent.name == "symnav" and "site-packages" in where.parts


def test_symnav_is_a_namespace_of_the_five_subpackages():
    assert symnav.__file__ is None  # no __init__.py: the checkout's root is not a package
    for name in ("app", "agents", "physics", "tracks", "assets"):
        origin = Path(importlib.import_module(f"symnav.{name}").__file__).resolve()
        assert origin.parent.name == name and origin.name == "__init__.py"


def test_a_wheel_adds_only_symnav_to_site_packages():
    files = _installed().files or []
    tops = {f.parts[0] for f in files if f.parts[0] not in ("..",)}
    tops = {t for t in tops if not t.endswith(".dist-info") and t != "__pycache__"}
    if _editable():
        tops = {t for t in tops if not t.startswith("__editable__")}
        assert tops <= {"symnav"}, tops
    else:
        assert tops == {"symnav"}, tops


def test_version_comes_from_the_package_metadata():
    done = subprocess.run(
        [sys.executable, "-m", "symnav.app", "--version"], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"symnav {metadata.version('symnav')}"


def test_python_dash_m_works_like_the_command():
    done = subprocess.run(
        [sys.executable, "-m", "symnav.app", "tracks", "list"], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == [*(f"map{i}" for i in range(1, 11)), "map10-tight"]
