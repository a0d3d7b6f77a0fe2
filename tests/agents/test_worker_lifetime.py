"""Worker processes die with their parent, even a SIGKILLed one, and never act on the
terminal's signals: a Ctrl-C to the whole process group while the workers are starting prints
no traceback. Also: Ray that cannot start is one readable RuntimeError."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # (pyproject.toml: what slow holds)

posix_only = pytest.mark.skipif(os.name != "posix", reason="POSIX signals and process groups")

_SCRIPT = textwrap.dedent(
    """
    import os, signal, sys, threading, time

    import numpy as np

    from symnav.agents.episode import EpisodeParams, Setup
    from symnav.agents.evaluate import ProcessEvaluator
    from symnav.agents.network import NetworkSpec
    from symnav.agents.seeding import individual_seeds
    from symnav.physics.sensors import SensorSpec
    from symnav.physics.vehicle import VehicleParams
    from symnav.tracks import track_file


    def build():
        track = track_file.load("map6")
        setup = Setup(
            track=track,
            vehicle=VehicleParams(),
            sensor=SensorSpec.from_model("lidar", track.lane_width, beams=9),
            network=NetworkSpec((9, 4, 2), "symmetric"),
            episode=EpisodeParams(max_ticks=120, stall_ticks=40),
        )
        genes = np.random.default_rng(1).uniform(-1, 1, (8, setup.network.n_genes))
        return ProcessEvaluator(setup, 8, 2), genes, individual_seeds(3, 1, 8)


    if __name__ == "__main__":
        mode = sys.argv[1]
        evaluator, genes, seeds = build()
        if mode == "startup":  # Ctrl-C while the workers import numpy, pymunk, ...
            futures = evaluator._submit(genes, seeds)
            try:
                print("spawning", flush=True)
                while True:
                    time.sleep(0.05)
            except KeyboardInterrupt:
                cars = sum(len(future.result()[0].fitness) for future in futures)
                evaluator.close()
                print(f"interrupted: the workers evaluated all {cars} cars", file=sys.stderr)
                sys.exit(130)
        if mode == "broken":  # a worker killed (the OOM killer) while busy or idle
            from symnav.agents.evaluate import EvaluationError

            for round_ in range(4):
                evaluator, genes, seeds = build()
                evaluator.evaluate(genes, seeds)
                processes = list(evaluator.pool._processes.values())
                os.kill(processes[0].pid, signal.SIGKILL)
                if round_ % 2:  # idle: the pool knows it is broken before the next call
                    while not evaluator.pool._broken:
                        time.sleep(0.01)
                try:
                    evaluator.evaluate(genes, seeds)
                except EvaluationError as exc:
                    print(str(exc).split(":")[0])
                print("alive:", [p.is_alive() for p in processes], flush=True)
            sys.exit(0)
        if mode == "interrupt":  # Ctrl-C at any moment of a training loop
            try:
                print("spawning", flush=True)
                while True:
                    evaluator.evaluate(genes, seeds)
            except KeyboardInterrupt:
                evaluator.close()
                print("interrupted: workers shut down", file=sys.stderr)
                sys.exit(130)
        if mode == "thread":  # spawned by a thread that ends at once after
            results = []
            worker = threading.Thread(
                target=lambda: results.append(evaluator.evaluate(genes, seeds))
            )
            worker.start()
            worker.join()
            first = results[0]
        else:
            first = evaluator.evaluate(genes, seeds)
        again = evaluator.evaluate(genes, seeds)  # the same workers, still alive
        assert np.array_equal(first.fitness, again.fitness)
        print(*sorted(evaluator.pool._processes), flush=True)
        time.sleep(600)
    """
)


def _script(tmp_path: Path) -> Path:
    path = tmp_path / "workers.py"
    path.write_text(_SCRIPT)
    return path


def _start_time(pid: int) -> str | None:
    """The process's start time (None once it is gone or a zombie): a pid's identity."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return None
    fields = stat.rsplit(")", 1)[1].split()
    return None if fields[0] in "ZX" else fields[19]


def _still_running(started: dict[int, str]) -> list[int]:
    """Poll (up to 20 s) until none of the processes runs; the ones still running."""
    deadline = time.monotonic() + 20
    while True:
        alive = [pid for pid, start in started.items() if _start_time(pid) == start]
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.1)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
@pytest.mark.parametrize("spawner", ["main", "thread"])
def test_workers_die_with_a_sigkilled_parent(tmp_path, spawner):
    """Workers spawned by the main thread use PR_SET_PDEATHSIG; those spawned by a thread
    that then ended outlive that thread and watch their parent's pid instead."""
    proc = subprocess.Popen(
        [sys.executable, str(_script(tmp_path)), spawner],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline()
        assert line, proc.communicate(timeout=60)[1]
        workers = [int(pid) for pid in line.split()]
        assert len(workers) == 2
        started = {pid: _start_time(pid) for pid in workers}
        assert all(started.values())
    finally:
        proc.kill()  # SIGKILL: no clean-up of any kind in the parent
        proc.wait()
        proc.stdout.close()  # the workers hold these pipes as long as they live
        proc.stderr.close()
    left = _still_running(started)
    for pid in left:  # do not leave them behind when the test fails
        os.kill(pid, signal.SIGKILL)
    assert left == []


@posix_only
def test_a_killed_worker_is_reported_and_the_survivor_does_not_hang_the_pool(tmp_path):
    """The executor stops the survivors of a broken pool with SIGTERM, which workers ignore:
    close() kills them instead of waiting for ever."""
    done = subprocess.run(
        [sys.executable, str(_script(tmp_path)), "broken"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[1::2] == ["alive: [False, False]"] * 4
    for round_, line in enumerate(lines[0::2]):
        died = re.fullmatch(
            r"a worker process died (before|while) evaluating individuals (.*)", line
        )
        assert died, line
        if round_ % 2:
            assert died.groups() == ("before", "0..7")


def _interrupt_group(tmp_path: Path, mode: str) -> tuple[int, str]:
    """Run the script in its own session, Ctrl-C its whole group once it prints "spawning";
    (exit status, everything the group wrote to stderr)."""
    proc = subprocess.Popen(
        [sys.executable, str(_script(tmp_path)), mode],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        assert proc.stdout.readline() == "spawning\n"
        os.killpg(proc.pid, signal.SIGINT)  # as the terminal does: parent and workers alike
        _, err = proc.communicate(timeout=120)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)  # whatever is left of the group
        proc.communicate(timeout=60)
    return proc.returncode, err


@posix_only
def test_ctrl_c_while_workers_start_prints_no_traceback_and_they_go_on(tmp_path):
    """The workers were importing when the Ctrl-C came: they drop it and evaluate their
    chunks, the parent alone stops."""
    status, err = _interrupt_group(tmp_path, "startup")
    assert "Traceback" not in err, err
    assert err.splitlines() == ["interrupted: the workers evaluated all 8 cars"]
    assert status == 130


@posix_only
def test_ctrl_c_during_evaluation_shuts_the_pool_down_without_a_traceback(tmp_path):
    status, err = _interrupt_group(tmp_path, "interrupt")
    assert "Traceback" not in err, err
    assert err.splitlines() == ["interrupted: workers shut down"]
    assert status == 130


def test_ray_that_cannot_start_is_one_readable_runtime_error(monkeypatch):
    import ray  # a test dependency (pyproject.toml [test]): never skipped

    from symnav.agents.evaluate import RayEvaluator

    def refuse(**options):
        raise ConnectionError(
            "Could not find any running Ray instance.\nPlease specify the one to connect to."
        )

    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "init", refuse)
    with pytest.raises(RuntimeError) as err:
        RayEvaluator(None, 8, 2, address="ray://nowhere.invalid:10001")
    assert str(err.value) == (
        "the ray backend could not start Ray: Could not find any running Ray instance."
    )
    assert isinstance(err.value.__cause__, ConnectionError)


class _Interrupted(KeyboardInterrupt):
    pass


def _poll(done) -> None:
    """Wait (up to 20 s) until `done()` is true."""
    deadline = time.monotonic() + 20
    while not done() and time.monotonic() < deadline:
        time.sleep(0.01)


@contextlib.contextmanager
def _handlers(*signums):
    """Handlers that record the signal and raise _Interrupted, with a thread that blocks
    nothing (so a signal sent to the process is taken at once by some thread)."""
    seen = []

    def handler(signum, frame):
        seen.append(signum)
        raise _Interrupted

    before = {signum: signal.signal(signum, handler) for signum in signums}
    idle = threading.Event()
    threading.Thread(target=idle.wait, daemon=True).start()
    try:
        yield seen, handler
    finally:
        idle.set()
        for signum, old in before.items():
            signal.signal(signum, old)


needs_masks = pytest.mark.skipif(not hasattr(signal, "pthread_sigmask"), reason="no masks")


@needs_masks
def test_a_signal_to_the_process_during_a_spawn_reaches_its_handler_after_it():
    from symnav.agents.evaluate import stop_signals_held

    with _handlers(signal.SIGTERM) as (seen, handler):
        with pytest.raises(_Interrupted):
            with stop_signals_held() as deferred:
                os.kill(os.getpid(), signal.SIGTERM)  # another thread takes it
                _poll(lambda: deferred)
                assert (deferred, seen) == ([signal.SIGTERM], [])
        assert seen == [signal.SIGTERM]
        assert signal.getsignal(signal.SIGTERM) is handler
        assert signal.SIGTERM not in signal.pthread_sigmask(signal.SIG_BLOCK, [])


@needs_masks
def test_a_signal_to_the_spawning_thread_waits_for_the_end_of_the_spawn():
    from symnav.agents.evaluate import stop_signals_held

    with _handlers(signal.SIGTERM) as (seen, _):
        with pytest.raises(_Interrupted):
            with stop_signals_held():
                signal.raise_signal(signal.SIGTERM)  # this thread: blocked, pending
                assert signal.SIGTERM in signal.sigpending() and seen == []
        assert seen == [signal.SIGTERM]
        assert signal.SIGTERM not in signal.sigpending()


@needs_masks
def test_a_second_signal_during_a_spawn_is_delivered_at_once():
    """The user insists (for symnav.tracks.infra.signals the second is a hard stop): both handlers
    run, in order, inside the block."""
    from symnav.agents.evaluate import stop_signals_held

    reached = []
    with _handlers(signal.SIGTERM, signal.SIGHUP) as (seen, _):
        with pytest.raises(_Interrupted):
            with stop_signals_held() as deferred:
                os.kill(os.getpid(), signal.SIGTERM)
                _poll(lambda: deferred)
                reached.append("first deferred")
                os.kill(os.getpid(), signal.SIGHUP)
                _poll(lambda: False)  # ended by _Interrupted
                reached.append("never")
        assert reached == ["first deferred"]
        assert seen == [signal.SIGTERM, signal.SIGHUP]
