"""Run-folder lock: a second process is refused with the holder's pid, a killed holder's lock is
taken over, release deletes the lock file, concurrent acquirers never both win, and a folder
that cannot hold a lock gives a one-line RunLockError."""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from symnav.app.runs import run_lock
from symnav.app.runs.run_folder import LOCK_NAME
from symnav.app.runs.run_lock import RunLock, RunLockError

posix_only = pytest.mark.skipif(os.name != "posix", reason="flock and POSIX permissions")

_HOLD = textwrap.dedent(
    """
    import sys, time
    from symnav.app.runs.run_lock import RunLock
    RunLock(sys.argv[1]).acquire()
    time.sleep(600)
    """
)

_RACE = textwrap.dedent(
    """
    import os, sys, time
    from symnav.app.runs.run_lock import RunLock, RunLockError
    folder, go, done = sys.argv[1:]
    print("ready", flush=True)
    deadline = time.monotonic() + 60
    while not os.path.exists(go) and time.monotonic() < deadline:
        pass  # a busy start barrier: every racer leaves it within microseconds
    lock = RunLock(folder)
    try:
        lock.acquire()
    except RunLockError:
        print("refused", flush=True)
        sys.exit(0)
    print("won", flush=True)
    while not os.path.exists(done) and time.monotonic() < deadline:
        time.sleep(0.01)  # hold the lock until every racer has tried
    lock.release()
    """
)


def _holder_facts(folder: Path, pid: int) -> tuple[str, str]:
    """(host, since) once the lock file names `pid` (polled, up to 20 s)."""
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        try:
            text = (folder / LOCK_NAME).read_text()
        except FileNotFoundError:
            text = ""
        found = re.fullmatch(rf"pid {pid} host (\S+) started (\S+)\n", text)
        if found:
            return found[1], found[2]
        time.sleep(0.05)
    raise AssertionError(f"process {pid} never wrote the lock file")


def _hold(folder: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", _HOLD, str(folder)])


@posix_only
def test_a_second_process_is_refused_and_a_killed_ones_lock_is_taken_over(tmp_path):
    holder = _hold(tmp_path)
    try:
        host, since = _holder_facts(tmp_path, holder.pid)
        with pytest.raises(RunLockError) as err:
            RunLock(tmp_path).acquire()
        assert str(err.value) == (
            f"{tmp_path} is in use by another symnav process (pid {holder.pid} on {host}, "
            f"since {since}); wait for it or choose another folder"
        )
    finally:
        holder.kill()
        holder.wait()
    assert (tmp_path / LOCK_NAME).exists()  # left behind by the killed process, unlocked
    with RunLock(tmp_path) as lock:
        assert lock.held
        host, _ = _holder_facts(tmp_path, os.getpid())
        assert host == socket.gethostname()
    assert not (tmp_path / LOCK_NAME).exists()


def test_release_deletes_the_lock_file_and_the_folder_can_be_locked_again(tmp_path):
    lock = RunLock(tmp_path)
    assert lock.acquire() is lock and lock.held
    assert lock.acquire() is lock  # taking a lock held already does nothing
    text = (tmp_path / LOCK_NAME).read_text()
    assert re.fullmatch(
        rf"pid {os.getpid()} host {re.escape(socket.gethostname())} started \S+\n", text
    )
    lock.release()
    assert not lock.held and not (tmp_path / LOCK_NAME).exists()
    lock.release()  # twice: nothing
    with RunLock(tmp_path):
        assert (tmp_path / LOCK_NAME).exists()
    assert not (tmp_path / LOCK_NAME).exists()


def test_a_lock_held_in_this_process_is_refused_too(tmp_path):
    with RunLock(tmp_path):
        with pytest.raises(RunLockError, match=r"is already locked by this process \(since "):
            RunLock(tmp_path).acquire()


@pytest.mark.slow
@posix_only
def test_concurrent_acquirers_never_both_win(tmp_path):
    for round_ in range(10):
        go, done = tmp_path / f"go{round_}", tmp_path / f"done{round_}"
        racers = [
            subprocess.Popen(
                [sys.executable, "-c", _RACE, str(tmp_path), str(go), str(done)],
                stdout=subprocess.PIPE,
                text=True,
            )
            for _ in range(3)
        ]
        try:
            for racer in racers:
                assert racer.stdout.readline() == "ready\n"
            go.touch()
            results = sorted(racer.stdout.readline().strip() for racer in racers)
            assert results == ["refused", "refused", "won"], f"round {round_}"
        finally:
            done.touch()
            for racer in racers:
                racer.communicate(timeout=60)
        assert [racer.returncode for racer in racers] == [0, 0, 0]
        assert not (tmp_path / LOCK_NAME).exists()


@posix_only
def test_a_lock_file_replaced_meanwhile_is_not_trusted(tmp_path, monkeypatch):
    """The holder released (deleted) the file between our open and our flock: the flock we
    got is on a file nobody else will see, so acquire() opens the path anew."""
    import fcntl

    calls = []

    class Racing:
        LOCK_EX, LOCK_NB = fcntl.LOCK_EX, fcntl.LOCK_NB

        @staticmethod
        def flock(fd, operation):
            calls.append(fd)
            if len(calls) == 1:
                os.unlink(tmp_path / LOCK_NAME)  # what a release in another process does
            fcntl.flock(fd, operation)

    monkeypatch.setattr(run_lock, "fcntl", Racing)
    with RunLock(tmp_path) as lock:
        assert len(calls) == 2
        named, held = os.stat(tmp_path / LOCK_NAME), os.fstat(lock._fd)
        assert (named.st_dev, named.st_ino) == (held.st_dev, held.st_ino)
        assert (tmp_path / LOCK_NAME).read_text().startswith(f"pid {os.getpid()} host ")


def test_a_missing_folder_cannot_be_locked(tmp_path):
    missing = tmp_path / "no" / "run"
    with pytest.raises(RunLockError) as err:
        RunLock(missing).acquire()
    assert str(err.value) == f"cannot lock {missing}: No such file or directory"


@posix_only
def test_a_file_is_not_a_folder_to_lock(tmp_path):
    path = tmp_path / "file"
    path.write_text("x")
    with pytest.raises(RunLockError) as err:
        RunLock(path).acquire()
    assert str(err.value) == f"cannot lock {path}: Not a directory"


def test_a_folder_where_the_lock_file_belongs_is_named(tmp_path):
    (tmp_path / LOCK_NAME).mkdir()
    with pytest.raises(RunLockError) as err:
        RunLock(tmp_path).acquire()
    assert (
        str(err.value)
        == f"cannot lock {tmp_path}: its lock file {tmp_path / LOCK_NAME} is a folder"
    )
    assert err.value.machine is False


@posix_only
@pytest.mark.skipif(os.name == "posix" and os.geteuid() == 0, reason="root ignores permissions")
def test_an_unwritable_folder_cannot_be_locked(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        with pytest.raises(RunLockError) as err:
            RunLock(folder).acquire()
        assert str(err.value) == f"cannot lock {folder}: Permission denied"
    finally:
        folder.chmod(0o755)


# ---------------------------------------------------------------- without fcntl (Windows)


def _dead_pid() -> int:
    """The pid of a process that has exited and been reaped."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_without_fcntl_a_live_holder_is_refused_and_a_dead_ones_lock_taken_over(
    tmp_path, monkeypatch
):
    monkeypatch.setattr(run_lock, "fcntl", None)
    host = socket.gethostname()
    path = tmp_path / LOCK_NAME
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
    try:
        path.write_text(f"pid {sleeper.pid} host {host} started 2024-01-01T00:00:00+00:00\n")
        with pytest.raises(RunLockError) as err:
            RunLock(tmp_path).acquire()
        assert str(err.value) == (
            f"{tmp_path} is in use by another symnav process (pid {sleeper.pid} on {host}, "
            "since 2024-01-01T00:00:00+00:00); wait for it or choose another folder"
        )
    finally:
        sleeper.kill()
        sleeper.wait()
    # the same pid, now gone: a stale lock
    with RunLock(tmp_path) as lock:
        assert lock.held
        assert path.read_text().startswith(f"pid {os.getpid()} host {host} started ")
    assert not path.exists()


def test_without_fcntl_another_hosts_lock_is_respected(tmp_path, monkeypatch):
    monkeypatch.setattr(run_lock, "fcntl", None)
    path = tmp_path / LOCK_NAME
    pid = _dead_pid()  # gone here, but that says nothing of the other host
    path.write_text(f"pid {pid} host elsewhere.example started 2024-01-01T00:00:00+00:00\n")
    with pytest.raises(RunLockError, match=rf"\(pid {pid} on elsewhere\.example, since 2024"):
        RunLock(tmp_path).acquire()
    assert path.exists()
