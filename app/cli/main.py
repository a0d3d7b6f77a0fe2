"""The `symnav` command line: the parser and the dispatch; each command group's options and
handlers live in its module (tracks, training, experiments, drivers), their shared types in
arguments.

Every user-facing error (a bad track, config or file) is printed as one line without a
traceback and exits with status 2. Heavy modules are imported inside the commands, so that
`symnav --help` and `symnav tracks list` start fast and never initialise pygame.
"""

from __future__ import annotations

import argparse
import errno
import io
import os
import sys
from collections.abc import Sequence

from symnav.app.cli import drivers, experiments, tracks, training
from symnav.app.cli.arguments import (
    EXIT_BUG,
    EXIT_FAILURE,
    EXIT_USAGE,
    HelpFormatter,
    Parser,
    UserError,
    error_line,
)
from symnav.tracks.infra import atomic_file
from symnav.tracks.infra.atomic_file import OutputPathError, WriteError
from symnav.tracks.infra.located_yaml import SourceError
from symnav.tracks.infra.param_error import ParamError

COMMANDS = (
    tracks.add_tracks,
    tracks.add_sense,
    training.add_config,
    training.add_train,
    experiments.add_reproduce,
    experiments.add_report,
    training.add_compare,
    training.add_bench,
    drivers.add_evaluate,
    drivers.add_record,
    drivers.add_plot,
    drivers.add_view,
    tracks.add_edit,
)
"""Each command's parser, in the order --help lists them."""


def build_parser() -> argparse.ArgumentParser:
    """The whole parser: each command group's module adds its commands, in --help's order."""
    parser = Parser(
        prog="symnav",
        description="Evolve symmetric neural-network drivers for a 2D car simulator.",
        formatter_class=HelpFormatter,
    )
    from symnav.app import __version__

    parser.add_argument("--version", action="version", version=f"symnav {__version__}")
    commands = parser.add_subparsers(title="commands", dest="command", required=True)
    for add in COMMANDS:
        add(commands)
    return parser


def _say(line: str) -> None:
    """One line on stderr, even when stderr has gone away."""
    try:
        print(line, file=sys.stderr)
    except (OSError, ValueError):
        pass


class _ClosedOutput(io.TextIOBase):
    """Standard output when the process started without one: a command that prints fails
    with one line (the OSError branch of `main`), a command that prints nothing runs."""

    def write(self, text: str) -> int:
        raise OSError(errno.EBADF, "it is closed")


STANDARD_OUTPUT = "standard output"


class _GuardedOutput:
    """Standard output whose failures (a full disk, /dev/full, an I/O error) are a WriteError
    naming it: `cannot write standard output: No space left on device`."""

    def __init__(self, stream):
        self._stream = stream
        self.failed: WriteError | None = None  # the first failure, even one a caller swallowed

    def _failure(self, exc: OSError) -> WriteError:
        self.failed = self.failed or WriteError(exc.errno, exc.strerror, STANDARD_OUTPUT)
        return self.failed

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise self._failure(exc) from None

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise self._failure(exc) from None
        if self.failed is not None:  # (argparse's --help and --version swallow write errors)
            raise self.failed

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def _quiet_stdout() -> None:
    """Point the standard output's descriptor at /dev/null, so that Python's own flush at exit
    does not fail again on what could not be written."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no descriptor (a test's capture): nothing
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; every error becomes one line on stderr and an exit status.

    2: bad input (a file, an option, a value; the line names it); 1: the machine failed (a
    full disk, a permission); 128 + N: stopped by signal N (Ctrl-C 130, SIGTERM 143, SIGHUP
    129); 70: a bug in symnav, whose traceback goes to a log file, not the screen.
    """
    from symnav.tracks.infra import signals

    argv = list(sys.argv[1:] if argv is None else argv)
    signals.install()
    if sys.stdout is None:  # started with its standard output closed (`symnav ... >&-`)
        sys.stdout = _ClosedOutput()
    given = sys.stdout
    sys.stdout = _GuardedOutput(given)
    try:
        try:
            args = build_parser().parse_args(argv)
        except SystemExit:  # --help, --version or a usage error: printed, then flushed here
            sys.stdout.flush()
            raise
        status = args.handler(args)
        sys.stdout.flush()
        return status
    except (SourceError, UserError, ParamError, OutputPathError) as exc:
        _say(error_line(exc))
        return EXIT_USAGE
    except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM or SIGHUP outside a command's own care
        _say(f"symnav: stopped by {getattr(exc, 'name', 'Ctrl-C')}")
        return signals.exit_status(exc)
    except BrokenPipeError:
        # The reader left (`symnav tracks list | head`): end quietly, and keep Python's own
        # flush at exit from failing on the closed pipe.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except MemoryError:
        _say("symnav: out of memory; see docs/limits.md for what each setting costs")
        return EXIT_FAILURE
    except WriteError as exc:
        if exc.filename == STANDARD_OUTPUT:
            _quiet_stdout()
        _say(f"symnav: {exc}")
        return EXIT_FAILURE
    except OSError as exc:  # the machine: a full disk, a permission, a vanished folder
        where = f"{exc.filename}: " if exc.filename else ""
        _say(f"symnav: {where}{exc.strerror or exc}")
        return EXIT_FAILURE
    except Exception as exc:  # noqa: BLE001  the one place a bug becomes a report, not a traceback
        from symnav.app.runs import crash_report

        missing = crash_report.missing_package(exc)
        if missing is not None:
            _say(missing)
            return EXIT_FAILURE
        _say(crash_report.report(exc, argv))
        return EXIT_BUG
    finally:
        sys.stdout = given
        # A write that a stop or an error cut short between making its temporary file and
        # the block that deletes it on failure: the command is over, nothing writes now.
        atomic_file.remove_pending()
        if signals.stopping() is None:
            signals.reset()
        else:  # the run is kept and the process ends: Python's finalisation would restore the
            signals.ignore()  # default handlers, and a further signal would kill it mid-exit


if __name__ == "__main__":
    sys.exit(main())
