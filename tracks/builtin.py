"""The built-in tracks shipped as package data in assets/tracks/."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path


def _folder() -> Path:
    return Path(str(resources.files("symnav.assets.tracks")))


def names() -> list[str]:
    """Names of the built-in tracks, in natural order (map1, map2, ..., map10)."""
    stems = [p.stem for p in _folder().glob("*.yaml")]
    return sorted(
        stems, key=lambda s: (s.rstrip("0123456789"), int(s[len(s.rstrip("0123456789")) :] or 0))
    )


def is_builtin(name: str | os.PathLike) -> bool:
    """True when `name` names a shipped track (not a path)."""
    text = str(name)
    return "/" not in text and os.sep not in text and (_folder() / f"{text}.yaml").is_file()


def resolve(name_or_path: str | os.PathLike) -> Path:
    """A built-in name becomes its file; anything else is taken as a path."""
    text = str(name_or_path)
    candidate = _folder() / f"{text}.yaml"
    if (
        os.sep not in text
        and "/" not in text
        and not text.endswith((".yaml", ".yml"))
        and candidate.exists()
    ):
        return candidate
    return Path(name_or_path)
