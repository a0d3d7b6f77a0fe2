"""symnav's applications: the command line, the Python API (`symnav.app.api`), drawing."""

from importlib import metadata as _metadata

try:
    __version__: str = _metadata.version("symnav")  # the one place: pyproject.toml
except _metadata.PackageNotFoundError:  # imported from a checkout that was never installed
    __version__ = "0+unknown"
