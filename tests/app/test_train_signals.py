"""`symnav train` under signals, as a scheduler, a terminal or the out-of-memory killer sends
them: the run keeps its checkpoint, says so, exits 128 + N, leaves no temporary file, and
`--resume` continues to the history an uninterrupted run writes."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.skipif(os.name != "posix", reason="POSIX signals"), pytest.mark.slow]

# A small run: 8 generations of 12 cars on map1, serial; each generation takes ~0.1 s.
TRAIN = ["train", "--track", "map1", "--seed", "4", "--keep-going", "--workers", "1",
         "--set", "ga.population=12", "--set", "ga.tournament_size=3",
         "--set", "sensor.beams=7", "--set", "episode.max_ticks=200"]  # fmt: skip
GENERATIONS = 8


def _symnav(*args: str) -> list[str]:
    return [sys.executable, "-m", "symnav.app", *args]


def _start(folder: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        _symnav(*TRAIN, "--out", str(folder), *extra),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _wait_for(path: Path, child: subprocess.Popen, deadline_s: float = 120.0) -> None:
    end = time.monotonic() + deadline_s
    while not path.exists():
        assert child.poll() is None, child.communicate()
        assert time.monotonic() < end, f"{path} never appeared"
        time.sleep(0.02)


def _history(folder: Path) -> list[list[str]]:
    """history.csv without its wall-time column."""
    rows = (folder / "history.csv").read_text(encoding="utf-8").splitlines()
    return [row.split(",")[:-1] for row in rows]


def _finish(folder: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        _symnav("train", "--resume", str(folder), "-q"), capture_output=True, text=True, timeout=300
    )


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith((".tmp", ".partial")))


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> list[list[str]]:
    folder = tmp_path_factory.mktemp("whole") / "run"
    done = subprocess.run(
        _symnav(*TRAIN, "--out", str(folder), "--generations", str(GENERATIONS), "-q",
                "--no-record"),
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return _history(folder)


@pytest.mark.parametrize(
    ("signum", "name", "status"),
    [
        (signal.SIGTERM, "SIGTERM", 143),
        (signal.SIGHUP, "SIGHUP", 129),
        (signal.SIGINT, "Ctrl-C", 130),
    ],
)
def test_a_signal_keeps_the_checkpoint_and_resume_continues(
    tmp_path, uninterrupted, signum, name, status
):
    """A run far longer than the test (it cannot end before the signal) is stopped after its
    first checkpoint, then resumed to the reference's length: its first generations are the
    uninterrupted run's, bit for bit (a later generation never changes an earlier one)."""
    folder = tmp_path / "run"
    child = _start(folder, "--generations", "1000", "-q", "--no-record")
    _wait_for(folder / "checkpoint.npz", child)
    os.killpg(child.pid, signum)  # as a terminal or `docker stop` sends it: the whole group
    _, err = child.communicate(timeout=120)
    assert child.returncode == status, err
    assert "Traceback" not in err
    assert f"stopped by {name}: checkpoint of generation " in err
    assert f"continue with symnav train --resume {folder}" in err
    assert _leftovers(folder) == []
    done = subprocess.run(
        _symnav("train", "--resume", str(folder), "-q", "--generations", str(GENERATIONS)),
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert _history(folder)[: GENERATIONS + 1] == uninterrupted


def test_a_second_ctrl_c_stops_at_once_without_a_traceback(tmp_path):
    folder = tmp_path / "run"
    child = _start(folder, "--generations", "1000", "-q", "--no-record")
    _wait_for(folder / "checkpoint.npz", child)
    os.killpg(child.pid, signal.SIGINT)
    time.sleep(0.02)
    os.killpg(child.pid, signal.SIGINT)
    _, err = child.communicate(timeout=60)
    assert child.returncode == 130, err
    assert "Traceback" not in err
    assert _leftovers(folder) == []


@pytest.mark.parametrize("gap_s", [0.02, 0.2])
def test_a_second_ctrl_c_leaves_no_leaked_semaphore(tmp_path, gap_s):
    """Two Ctrl-C's on a run with a pool of two workers: the second stops at once (or finds the
    run stopped); either way the pool's semaphores are released, and multiprocessing's resource
    tracker, which outlives the process, has none to warn about."""
    folder = tmp_path / "run"
    child = subprocess.Popen(
        _symnav("train", "--track", "map6", "--workers", "2", "--generations", "1000",
                "--keep-going", "--no-record", "-q", "--out", str(folder)),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )  # fmt: skip
    _wait_for(folder / "checkpoint.npz", child)
    os.killpg(child.pid, signal.SIGINT)
    time.sleep(gap_s)
    try:
        os.killpg(child.pid, signal.SIGINT)
    except ProcessLookupError:
        pass  # the graceful stop was over already
    _, err = child.communicate(timeout=60)
    time.sleep(1.5)  # the tracker writes its warning to the same stderr once it sees the end
    assert child.returncode == 130, err
    lines = set(err.splitlines())
    assert lines <= {
        f"stopped by Ctrl-C: checkpoint of generation {g} kept; continue with symnav train "
        f"--resume {folder}"
        for g in range(1, 1000)
    } | {
        f"symnav: stopped at once by a second Ctrl-C; the checkpoint of generation {g} is kept"
        for g in range(1, 1000)
    }, err


def test_sigkill_at_random_moments_never_breaks_a_run(tmp_path, uninterrupted):
    """The out-of-memory killer's SIGKILL gives no warning: every moment must be safe."""
    moments = random.Random(9).sample(range(5, 60), 5)  # [x 20 ms] after the first checkpoint
    for k, moment in enumerate(moments):
        folder = tmp_path / f"run{k}"
        child = _start(folder, "--generations", str(GENERATIONS), "-q", "--no-record")
        _wait_for(folder / "config.yaml", child)
        time.sleep(moment * 0.02)
        os.killpg(child.pid, signal.SIGKILL)
        child.communicate(timeout=60)
        done = _finish(folder)
        assert done.returncode == 0, done.stderr
        assert _history(folder) == uninterrupted, f"killed {moment * 20} ms in"
        assert _leftovers(folder) == []


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat", encoding="ascii") as fh:  # a zombie is dead too
        return fh.read().rsplit(")", 1)[1].split()[0] != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_die_when_the_main_process_alone_is_killed(tmp_path):
    folder = tmp_path / "run"
    child = _start(folder, "--generations", "1000", "-q", "--no-record", "--workers", "2")
    _wait_for(folder / "checkpoint.npz", child)
    workers = [
        int(p) for p in Path(f"/proc/{child.pid}/task/{child.pid}/children").read_text().split()
    ]
    assert workers
    os.kill(child.pid, signal.SIGKILL)  # the main process only, as the OOM killer does
    child.communicate(timeout=60)
    end = time.monotonic() + 20
    while any(_alive(pid) for pid in workers) and time.monotonic() < end:
        time.sleep(0.1)
    assert not [pid for pid in workers if _alive(pid)]


def test_a_recording_cut_short_by_sigterm_is_redone_by_resume(tmp_path):
    folder = tmp_path / "run"
    child = _start(folder, "--generations", "2")
    end = time.monotonic() + 120
    for line in child.stderr:  # rich writes the progress lines to stderr
        if line.startswith("recording "):
            break
        assert time.monotonic() < end
    os.killpg(child.pid, signal.SIGTERM)  # within a millisecond of the line: a film takes longer
    _, err = child.communicate(timeout=60)
    assert child.returncode == 143, err
    assert "Traceback" not in err
    assert _leftovers(folder) == []
    done = _finish(folder)
    assert done.returncode == 0, done.stderr
    assert (folder / "best.mp4").stat().st_size > 0 and (folder / "fitness.png").is_file()
