"""symnav's applications: the command line, the Python API (`symnav.app.api`), drawing.

`__version__` is looked up when first asked for, so that importing the entry point stays
light (a Ctrl-C while Python starts meets entry.py's one-line handler, not a traceback)."""

from __future__ import annotations

import functools


@functools.cache
def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("symnav")  # the one place: pyproject.toml
    except metadata.PackageNotFoundError:  # imported from a checkout that was never installed
        return "0+unknown"


def __getattr__(name: str) -> str:
    if name == "__version__":
        return _version()
    raise AttributeError(f"module 'symnav.app' has no attribute {name!r}")
