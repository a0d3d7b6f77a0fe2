"""Stop signals: the first Ctrl-C, SIGTERM or SIGHUP takes the graceful KeyboardInterrupt path
with 128 + the signal's number; a second one during it ends the process at once, kills its
children, deletes its pending temporary files and prints one line, never a traceback."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from symnav.tracks.infra import signals

posix_only = pytest.mark.skipif(os.name != "posix", reason="POSIX signals")

_SCRIPT = textwrap.dedent(
    """
    import multiprocessing, os, sys, time

    from symnav.tracks.infra import signals
    from symnav.tracks.infra import atomic_file

    if __name__ == "__main__":
        target, mode = sys.argv[1], sys.argv[2]
        signals.install()
        if mode.endswith("kept"):
            signals.keeping("the checkpoint of generation 7 is kept")
        fd, pending = atomic_file.open_temporary(target)  # half a checkpoint
        os.write(fd, b"half a checkpoint")
        os.close(fd)
        child = multiprocessing.get_context("spawn").Process(target=time.sleep, args=(600,))
        child.start()
        print("children", child.pid, flush=True)
        print("pending", pending, flush=True)
        try:
            print("ready", flush=True)
            while True:
                time.sleep(0.05)
        except KeyboardInterrupt as exc:
            print("graceful", type(exc).__name__, exc.name, signals.exit_status(exc), flush=True)
            if mode.startswith("linger"):  # a long graceful path: the second signal ends it
                print("lingering", flush=True)
                while True:
                    time.sleep(0.05)
            child.kill()
            sys.exit(signals.exit_status(exc))
    """
)


def _start(tmp_path: Path, mode: str) -> tuple[subprocess.Popen, Path, list[int]]:
    script = tmp_path / "stop.py"
    script.write_text(_SCRIPT)
    proc = subprocess.Popen(
        [sys.executable, str(script), str(tmp_path / "checkpoint.npz"), mode],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    children = proc.stdout.readline().split()
    assert children[0] == "children", proc.communicate(timeout=60)
    said, name = proc.stdout.readline().split()
    assert said == "pending"
    pending = Path(name)
    assert pending.parent == tmp_path and pending.read_bytes() == b"half a checkpoint"
    assert proc.stdout.readline() == "ready\n"
    return proc, pending, [int(pid) for pid in children[1:]]


def _start_time(pid: int) -> str | None:
    """The process's start time (None once it is gone or a zombie): a pid's identity."""
    if not Path("/proc/self/stat").exists():  # no procfs: whether the pid exists at all
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return None
        return "running"
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return None
    fields = stat.rsplit(")", 1)[1].split()
    return None if fields[0] in "ZX" else fields[19]


def _wait_gone(pids: list[int], started: dict[int, str | None]) -> list[int]:
    """Poll (up to 20 s) until none of `pids` runs; the ones still running."""
    deadline = time.monotonic() + 20
    while True:
        alive = [pid for pid in pids if started[pid] and _start_time(pid) == started[pid]]
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.1)


@posix_only
@pytest.mark.parametrize(
    ("signame", "name", "status"),
    [("SIGTERM", "SIGTERM", 143), ("SIGINT", "Ctrl-C", 130), ("SIGHUP", "SIGHUP", 129)],
)
def test_first_signal_takes_the_graceful_path(tmp_path, signame, name, status):
    proc, pending, _ = _start(tmp_path, "exit")
    proc.send_signal(getattr(signal, signame))
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == status
    assert out == f"graceful Stopped {name} {status}\n"
    assert err == ""
    assert pending.exists()  # the graceful path decides what to keep


@posix_only
@pytest.mark.parametrize(
    ("second", "name", "status"), [("SIGTERM", "SIGTERM", 143), ("SIGINT", "Ctrl-C", 130)]
)
@pytest.mark.parametrize(
    ("mode", "kept"), [("linger", ""), ("linger-kept", "; the checkpoint of generation 7 is kept")]
)
def test_second_signal_is_a_hard_stop(tmp_path, second, name, status, mode, kept):
    """The hard stop's line names what the command said is kept, and nothing otherwise."""
    proc, pending, children = _start(tmp_path, mode)
    started = {pid: _start_time(pid) for pid in children}
    assert all(started.values())
    proc.send_signal(signal.SIGTERM)
    assert proc.stdout.readline() == "graceful Stopped SIGTERM 143\n"
    assert proc.stdout.readline() == "lingering\n"
    proc.send_signal(getattr(signal, second))
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == status
    assert out == ""
    assert err == f"symnav: stopped at once by a second {name}{kept}\n"
    assert not pending.exists()
    assert _wait_gone(children, started) == []  # the spawned and the registered child


@posix_only
def test_hard_stop_with_stderr_closed_still_exits(tmp_path):
    script = tmp_path / "closed.py"
    script.write_text(
        textwrap.dedent(
            """
            import os, sys, time
            from symnav.tracks.infra import signals
            signals.install()
            try:
                print("ready", flush=True)
                while True:
                    time.sleep(0.05)
            except KeyboardInterrupt:
                os.close(2)
                print("lingering", flush=True)
                while True:
                    time.sleep(0.05)
            """
        )
    )
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline() == "ready\n"
    proc.send_signal(signal.SIGTERM)
    assert proc.stdout.readline() == "lingering\n"
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    assert proc.returncode == 143


def test_stopped_carries_the_signal():
    stop = signals.Stopped(signal.SIGTERM)
    assert isinstance(stop, KeyboardInterrupt)
    assert (stop.signum, stop.exit_status, stop.name, str(stop)) == (
        15,
        143,
        "SIGTERM",
        "stopped by SIGTERM",
    )
    assert signals.Stopped(signal.SIGINT).name == "Ctrl-C"
    assert signals.exit_status(signals.Stopped(signal.SIGINT)) == 130
    assert signals.exit_status(KeyboardInterrupt()) == 130
    assert signals.exit_status(ValueError()) == 1


@pytest.mark.skipif(not hasattr(signal, "SIGHUP"), reason="no SIGHUP")
def test_stopped_for_sighup_and_pickling():
    import pickle

    stop = pickle.loads(pickle.dumps(signals.Stopped(signal.SIGHUP)))
    assert (stop.signum, stop.exit_status, stop.name) == (1, 129, "SIGHUP")


def test_install_then_reset_restores_the_handlers():
    def mine(signum, frame):
        pass

    before = {signum: signal.getsignal(signum) for signum in signals.SIGNALS}
    signal.signal(signal.SIGTERM, mine)
    try:
        signals.install()
        signals.install()  # twice: the saved handlers are still the first ones
        assert all(signal.getsignal(s) is signals._handle for s in signals.SIGNALS)
        with pytest.raises(signals.Stopped) as stop:
            signal.raise_signal(signal.SIGTERM)
        assert stop.value.exit_status == 143 and signals.stopping() == signal.SIGTERM
        signals.reset()
        assert signals.stopping() is None
        assert signal.getsignal(signal.SIGTERM) is mine
        assert signal.getsignal(signal.SIGINT) is before[signal.SIGINT]
    finally:
        signals.reset()
        for signum, handler in before.items():
            signal.signal(signum, handler)


@pytest.mark.skipif(not hasattr(signal, "SIGHUP"), reason="no SIGHUP")
def test_an_ignored_signal_stays_ignored():
    """`nohup` ignores SIGHUP: install() leaves it so, and reset() too."""
    term = signal.getsignal(signal.SIGTERM)
    before = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        signals.install()
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) is signals._handle
        signals.reset()
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) is term
    finally:
        signals.reset()
        signal.signal(signal.SIGHUP, before)


def test_a_stop_raised_inside_a_pymunk_callback_is_not_lost(monkeypatch):
    """cffi drops an exception raised in a collision callback; the step raises it again."""
    import numpy as np

    from symnav.agents.episode import Simulation
    from symnav.app import api
    from symnav.app.setup.build import build_setup
    from symnav.physics.world import World

    begin = World._on_begin

    inside = []

    def interrupted(self, arbiter, space, data):
        begin(self, arbiter, space, data)
        inside.append(True)
        signal.raise_signal(signal.SIGTERM)  # the graceful stop, inside the callback

    monkeypatch.setattr(World, "_on_begin", interrupted)
    dropped = []  # what cffi hands on to sys.unraisablehook (to print): nothing of ours
    monkeypatch.setattr(sys, "unraisablehook", lambda info: dropped.append(info.exc_type))
    setup = build_setup(api.load_config(), api.load_track("map6"))  # straight on: a wall
    simulation = Simulation(setup, 1)
    before = {signum: signal.getsignal(signum) for signum in signals.SIGNALS}
    try:
        signals.install()
        with pytest.raises(signals.Stopped) as stop:
            simulation.run(np.zeros((1, setup.network.n_genes)), [np.random.SeedSequence(0)])
        assert stop.value.signum == signal.SIGTERM
    finally:
        signals.reset()
        for signum, handler in before.items():
            signal.signal(signum, handler)
    assert inside == [True] and dropped == []
    assert sys.unraisablehook is not signals._unraisable  # reset() put the hook back


def test_a_dropped_stop_is_raised_once_by_the_next_check(monkeypatch):
    """Any C callback (numba's through ctypes, an import lock's) hands the Stopped it cannot
    raise to sys.unraisablehook; the next check raises it, once; other exceptions are
    printed as before."""
    import types

    printed = []
    monkeypatch.setattr(sys, "unraisablehook", lambda info: printed.append(info.exc_value))
    before = {signum: signal.getsignal(signum) for signum in signals.SIGNALS}
    try:
        signals.install()
        signals.raise_if_swallowed()  # nothing dropped: nothing raised
        sys.unraisablehook(types.SimpleNamespace(exc_value=signals.Stopped(signal.SIGHUP)))
        other = ValueError("not ours")
        sys.unraisablehook(types.SimpleNamespace(exc_value=other))
        with pytest.raises(signals.Stopped) as stop:
            signals.raise_if_swallowed()
        assert stop.value.signum == signal.SIGHUP
        signals.raise_if_swallowed()  # raised once
        assert printed == [other]
    finally:
        signals.reset()
        for signum, handler in before.items():
            signal.signal(signum, handler)


def test_a_stop_that_something_caught_is_raised_again_at_the_next_boundary():
    before = {signum: signal.getsignal(signum) for signum in signals.SIGNALS}
    try:
        signals.install()
        signals.raise_if_stopping()  # no signal yet: nothing
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt:  # a library's `except BaseException: pass`
            pass
        with pytest.raises(signals.Stopped) as stop:
            signals.raise_if_stopping()
        assert stop.value.signum == signal.SIGINT
    finally:
        signals.reset()
        for signum, handler in before.items():
            signal.signal(signum, handler)


def test_keeping_while_names_the_block_then_what_was_named_before():
    """What a block kept stays named after it when nothing was named before; otherwise the
    clause from before comes back (a suite's, around a run of it)."""
    try:
        signals.keeping(None)
        with signals.keeping_while("the run's checkpoint is kept"):
            pass
        assert signals.keeping("the suite's runs are kept") == "the run's checkpoint is kept"
        with signals.keeping_while("the run's checkpoint is kept"):
            assert signals.keeping("the run's checkpoint is kept") == (
                "the run's checkpoint is kept"
            )
        assert signals.keeping(None) == "the suite's runs are kept"
    finally:
        signals.keeping(None)
