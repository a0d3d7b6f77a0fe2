"""What the command line does with an exception symnav did not expect: a bug report.

The traceback goes to a log file (in the run folder when there is one, else in the user's
cache folder), never to the screen; the screen gets one line that names the log and says
where to report it.
"""

from __future__ import annotations

import os
import platform
import tempfile
import traceback
from datetime import datetime
from pathlib import Path

REPORT_TO = "the symnav maintainers (README, section Reporting a bug)"

_run_folder: Path | None = None


def set_run_folder(folder: Path | None) -> None:
    """The run folder this process writes, where a crash log belongs (None: none)."""
    global _run_folder
    _run_folder = folder


def _log_folders() -> list[Path]:
    folders = [_run_folder] if _run_folder is not None else []
    cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return [*folders, Path(cache) / "symnav", Path(tempfile.gettempdir())]


def write_log(exc: BaseException, argv: list[str]) -> Path | None:
    """Write the traceback of `exc` with the command line and versions; the log's path, or
    None when no folder would take it."""
    from symnav.app import __version__

    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    text = (
        f"symnav {__version__}, Python {platform.python_version()}, {platform.platform()}\n"
        f"command: {' '.join(['symnav', *argv])}\n\n"
        + "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    )
    for folder in _log_folders():
        path = folder / f"symnav-crash-{stamp}-{os.getpid()}.log"
        try:
            folder.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8", errors="backslashreplace")  # (argv's bytes)
        except OSError:
            continue
        return path
    return None


def missing_package(exc: BaseException) -> str | None:
    """The one line for an exception that is a package symnav imports being absent or broken
    (not a bug in symnav: the install is incomplete); None for any other exception."""
    if not isinstance(exc, ModuleNotFoundError) or not exc.name:
        return None
    package = exc.name.partition(".")[0]
    if package == "symnav":
        return None
    return (
        f"symnav: cannot import the package {package!r}, which symnav needs ({exc}); install "
        "symnav again with its dependencies: pip install --force-reinstall symnav (or, in its "
        "source folder, pip install --force-reinstall .)"
    )


def report(exc: BaseException, argv: list[str]) -> str:
    """The one line a user sees for an unexpected exception (its log written first)."""
    log = write_log(exc, argv)
    what = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}".rstrip(": ")
    where = f"the traceback is in {log}" if log else "no log could be written"
    return (
        f"symnav: internal error ({what}); this is a bug in symnav, please report it to "
        f"{REPORT_TO}; {where}"
    )
