"""The `symnav` console command's entry point: quiet from its first instruction.

A Ctrl-C (or SIGTERM, SIGHUP) that arrives while the command line's modules are still being
imported ends the process with 128 + N and one line, not a traceback; `cli.main` then
installs the handlers that keep a run's checkpoint (tracks/infra/signals.py).
"""

from __future__ import annotations

import os
import signal
import sys


def _quiet_exit(signum: int, frame: object) -> None:
    try:
        os.write(2, b"symnav: stopped while starting\n")
    except OSError:  # no stderr: end all the same
        pass
    os._exit(128 + signum)


def main() -> int:
    """Run `symnav` with sys.argv."""
    for name in ("SIGINT", "SIGTERM", "SIGHUP"):
        signum = getattr(signal, name, None)
        if signum is not None and signal.getsignal(signum) is not signal.SIG_IGN:
            signal.signal(signum, _quiet_exit)
    try:
        from symnav.app.cli.main import main as run
    except ModuleNotFoundError as exc:  # a package the command line imports is not installed
        from symnav.app.runs.crash_report import missing_package

        line = missing_package(exc)
        if line is None:
            raise
        print(line, file=sys.stderr)
        return 1  # cli.EXIT_FAILURE: the machine (here its install), not the input
    return run()


if __name__ == "__main__":
    sys.exit(main())
