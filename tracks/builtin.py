"""The built-in tracks shipped as package data in assets/tracks/."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from symnav.tracks.infra.suggest import did_you_mean

DEFAULT_TRACK = "map6"
"""The track a run trains on when none is named: the paper's training track."""


def _folder() -> Path:
    return Path(str(resources.files("symnav.assets.tracks")))


def names() -> list[str]:
    """Names of the built-in tracks, in natural order: the ten test tracks map1, map2, ...,
    map10, then the stress track map10-tight."""
    stems = [p.stem for p in _folder().glob("*.yaml")]
    return sorted(
        stems, key=lambda s: (s.rstrip("0123456789"), int(s[len(s.rstrip("0123456789")) :] or 0))
    )


def looks_like_path(name_or_path: str | os.PathLike) -> bool:
    """True when `name_or_path` can only be a file: it has a folder part or a .yaml suffix."""
    text = str(name_or_path)
    return "/" in text or os.sep in text or text.lower().endswith((".yaml", ".yml"))


def is_builtin(name: str | os.PathLike) -> bool:
    """True when `name` names a shipped track (not a path)."""
    if looks_like_path(name):
        return False
    try:
        return (_folder() / f"{name}.yaml").is_file()
    except (OSError, ValueError):  # a name too long for a file, or holding NUL
        return False


def set_names() -> list[str]:
    """Names of the shipped track sets: the folders of assets/tracks/ that hold track files
    (`hand`, the hand-made held-out tracks)."""
    return sorted(p.name for p in _folder().iterdir() if p.is_dir() and any(p.glob("*.yaml")))


def set_folder(name: str) -> Path | None:
    """The folder of the shipped set `name`, or None when there is none of that name (or
    `name` could only be a path)."""
    if looks_like_path(name) or name not in set_names():
        return None
    return _folder() / name


def resolve(name_or_path: str | os.PathLike) -> Path:
    """A built-in name becomes its file; anything else is taken as a path."""
    return _folder() / f"{name_or_path}.yaml" if is_builtin(name_or_path) else Path(name_or_path)


def missing(name_or_path: str | os.PathLike) -> str:
    """What to say when `name_or_path` names neither a built-in track nor an existing file."""
    if looks_like_path(name_or_path):
        return "cannot read: the file does not exist"
    listed = ", ".join(names())
    hint = did_you_mean(str(name_or_path), names())
    return f"no built-in track or file named {str(name_or_path)!r}{hint} (built-ins: {listed})"
