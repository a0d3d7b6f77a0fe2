"""Graceful, then hard stop of the whole command line on Ctrl-C, SIGTERM and SIGHUP.

After `install()`, the first of those signals raises `Stopped` (a KeyboardInterrupt) in the
main thread, so every `except KeyboardInterrupt` path (keep the last checkpoint, print how to
resume) serves a `kill` or a closed terminal as it serves Ctrl-C. Any further one is a hard
stop: every live child process is killed, the temporary files this process is writing are
deleted, one line goes to stderr (naming what is kept, when a command said so: `keeping`) and
the process ends at once with 128 + the signal number.

The hard stop runs at the main thread's next Python instruction: at once while it waits (a
sleep, a lock, a future's result), after the current step of a long C call otherwise. The API
never installs handlers in a user's process; the command line installs them and `reset()`
puts the previous ones back.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
from collections.abc import Iterator
from types import FrameType

from symnav.tracks.infra import atomic_file

SIGNALS: tuple[signal.Signals, ...] = (signal.SIGINT, signal.SIGTERM) + (
    (signal.SIGHUP,) if hasattr(signal, "SIGHUP") else ()
)
"""The signals `install()` handles: the first stops gracefully, a further one at once."""

_KILL = getattr(signal, "SIGKILL", signal.SIGTERM)  # Windows: os.kill terminates anyway

_stopping: int | None = None  # the signal that started the graceful stop
_previous: dict[int, object] = {}  # the handlers install() replaced
_previous_unraisable = sys.unraisablehook  # the hook install() wrapped
_dropped: int | None = None  # the signal of a Stopped a C callback dropped, not yet raised
_kept: str | None = None  # what a hard stop leaves on disk, as `keeping` last said


class Stopped(KeyboardInterrupt):
    """The first Ctrl-C, SIGTERM or SIGHUP after `install()`: stop gracefully."""

    def __init__(self, signum: int):
        super().__init__(int(signum))
        self.signum = int(signum)

    @property
    def exit_status(self) -> int:
        """128 + the signal number, as a shell reports a process a signal ended."""
        return 128 + self.signum

    @property
    def name(self) -> str:
        """How a user sees the signal: "Ctrl-C", "SIGTERM", "SIGHUP"."""
        return signal_name(self.signum)

    def __str__(self) -> str:
        return f"stopped by {self.name}"


def signal_name(signum: int) -> str:
    """A signal as a user knows it: Ctrl-C for SIGINT, its own name (SIGTERM) otherwise."""
    if signum == signal.SIGINT:
        return "Ctrl-C"
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def exit_status(exc: BaseException) -> int:
    """The status to exit with after `exc`: its own for Stopped, 130 for a KeyboardInterrupt
    (Ctrl-C without `install()`), 1 for anything else."""
    if isinstance(exc, Stopped):
        return exc.exit_status
    if isinstance(exc, KeyboardInterrupt):
        return 128 + signal.SIGINT
    return 1


def install() -> None:
    """Handle SIGINT, SIGTERM and SIGHUP as described above; from the main thread only (the
    rule of `signal.signal`). A signal ignored on entry stays ignored (`nohup` ignores
    SIGHUP, a shell's background job SIGINT). Installing twice keeps the first saved
    handlers."""
    global _stopping, _previous_unraisable, _dropped, _kept
    _stopping = _dropped = _kept = None
    for signum in SIGNALS:
        previous = signal.getsignal(signum)
        if previous is signal.SIG_IGN or previous is _handle:
            continue
        _previous[signum] = previous
        signal.signal(signum, _handle)
    if sys.unraisablehook is not _unraisable:
        _previous_unraisable, sys.unraisablehook = sys.unraisablehook, _unraisable


def reset() -> None:
    """Put back the handlers `install()` replaced (Python's defaults where they were not set
    from Python) and forget a graceful stop in progress; handlers not ours are left alone."""
    global _stopping, _dropped, _kept
    _stopping = _dropped = _kept = None
    if sys.unraisablehook is _unraisable:
        sys.unraisablehook = _previous_unraisable
    for signum in SIGNALS:
        previous = _previous.pop(signum, None)
        if signal.getsignal(signum) is not _handle:
            continue
        if previous is None:
            previous = signal.default_int_handler if signum == signal.SIGINT else signal.SIG_DFL
        signal.signal(signum, previous)


def ignore() -> None:
    """Ignore SIGINT, SIGTERM and SIGHUP from now on (a stopped process on its way out)."""
    for signum in SIGNALS:
        signal.signal(signum, signal.SIG_IGN)


def stopping() -> int | None:
    """The signal that started a graceful stop since `install()`, or None."""
    return _stopping


def raise_if_swallowed() -> None:
    """Raise again the Stopped a C callback dropped since the last call (pymunk's collision
    handlers through cffi, numba's through ctypes, an import lock's weakref callback: each
    hands an exception it cannot raise to sys.unraisablehook, which install() replaced to
    note it). Called after every world step, so a stop is at most one tick late."""
    global _dropped
    if _dropped is not None:
        signum, _dropped = _dropped, None
        raise Stopped(signum)


def raise_if_stopping() -> None:
    """Raise Stopped if a stop signal came since `install()`: at a point (a generation's end)
    the graceful stop, had it been raised and let through, would never have reached; for
    the one a library caught and dropped without a word."""
    if _stopping is not None:
        raise Stopped(_stopping)


def _unraisable(info) -> None:
    """sys.unraisablehook while installed: a Stopped that a C callback could not raise is
    noted for `raise_if_swallowed`, not printed as "Exception ignored" with a traceback.
    Anything else goes to the hook that was there before."""
    global _dropped
    if isinstance(info.exc_value, Stopped):
        _dropped = info.exc_value.signum
        return
    _previous_unraisable(info)


def _handle(signum: int, frame: FrameType | None) -> None:
    global _stopping
    if _stopping is None:
        _stopping = signum
        raise Stopped(signum)
    _hard_stop(signum)


def keeping(what: str | None) -> str | None:
    """Say what a hard stop would now leave on disk, as a clause ("the checkpoint of
    generation 3 is kept"), or None for nothing worth naming; returns what was said before.
    The hard stop's line names it: a user learns whether there is anything to continue."""
    global _kept
    before, _kept = _kept, what
    return before


@contextlib.contextmanager
def keeping_while(what: str | None) -> Iterator[None]:
    """`keeping(what)` for the block. After it, the clause said before it is said again, unless
    none was: what the block kept (a run's checkpoint) is still on disk, so it stays named."""
    before = keeping(what)
    try:
        yield
    finally:
        if before is not None:
            keeping(before)


def _hard_stop(signum: int) -> None:
    """Kill the children, delete the pending temporary files, say so in one line, exit."""
    for child in multiprocessing.active_children():
        _kill(child.pid)
    _release_semaphores()
    atomic_file.remove_pending()  # after the children: none of them is still writing
    for stream in (sys.stdout, sys.stderr):
        try:  # what was printed before (the graceful path's lines) is kept; a stream that
            # blocks (a full pipe) is left by a third signal: its flush is then reentrant
            stream.flush()
        except (AttributeError, OSError, ValueError, RuntimeError):
            pass  # no stream, a closed one, or one interrupted in the middle of a write
    name = signal_name(signum)
    kept = f"; {_kept}" if _kept else ""
    line = f"symnav: stopped at once by a second {name}{kept}\n"
    try:
        os.write(2, line.encode("utf-8", "replace"))  # no buffered stream: safe in a handler
    except OSError:
        pass  # stderr is closed: exit all the same
    os._exit(128 + signum)


def _release_semaphores() -> None:
    """Unlink the named semaphores of this process's worker pools, as their finalizers would
    at a normal exit, so that multiprocessing's resource tracker has none left to warn about
    ("There appear to be 5 leaked semaphore objects"). Only those finalizers run: the others
    (a queue's) could wait on a lock the interrupted main thread holds."""
    from multiprocessing import synchronize, util

    registry = getattr(util, "_finalizer_registry", {})
    for key, finalizer in list(registry.items()):
        if getattr(finalizer, "_callback", None) is synchronize.SemLock._cleanup:
            try:
                finalizer()
            except (OSError, ValueError):
                pass  # already gone
            registry.pop(key, None)


def _kill(pid: int | None) -> None:
    if pid is None or pid == os.getpid():
        return
    try:
        os.kill(pid, _KILL)
    except OSError:
        pass  # already gone (ProcessLookupError) or not ours any more (PermissionError)
