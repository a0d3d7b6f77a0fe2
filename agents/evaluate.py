"""Fitness of a whole generation, serially or across worker processes.

An evaluator drives every chromosome of a generation on every track of its set (one track, or
a training set): each worker builds one Simulation a track once (in the pool initializer) and
then receives only chromosomes and seeds, and the tracks again only when the set changes
(`use`). A generation is cut into contiguous chunks, one a worker; because every car's episode
depends only on its own chromosome, its own seed and the track, the result is the same
whatever the number of workers or the order of the cars.

Worker processes never act on the terminal's signals (Ctrl-C, SIGTERM, SIGHUP reach the whole
process group): the parent decides when to stop and shuts the pool down. They are spawned
with those signals blocked, so one that arrives while a worker is still importing is dropped
instead of printing a traceback, and they die with their parent, even a SIGKILLed one.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from types import FrameType

import numpy as np

from symnav.agents.episode import Outcome, Setup, Simulation
from symnav.agents.seeding import on_track

Setups = tuple[Setup, ...]
"""The set-ups of an evaluator's tracks, one a track, in the set's order."""


class EvaluationError(RuntimeError):
    """A worker failed; carries the indices and chromosomes it was evaluating."""

    def __init__(self, message: str, indices: np.ndarray, genes: np.ndarray):
        super().__init__(message)
        self.indices = indices
        self.genes = genes


def _chunks(n: int, chunk: int) -> list[tuple[int, int]]:
    """Contiguous [lo, hi) index ranges of at most `chunk` individuals covering 0..n-1."""
    return [(lo, min(lo + chunk, n)) for lo in range(0, n, chunk)]


def _failure(what: str, lo: int, hi: int, genes: np.ndarray, exc: BaseException, offset: int = 0):
    """The error for a failed chunk: which individuals (rows `lo`..`hi` of `genes`, which are
    the generation's from `offset` on), their chromosomes and the cause."""
    return EvaluationError(
        f"{what} individuals {lo + offset}..{hi - 1 + offset}: {type(exc).__name__}: {exc}",
        np.arange(lo + offset, hi + offset),
        genes[lo:hi],
    )


def _concat(parts: list[Outcome]) -> Outcome:
    return Outcome(
        **{k: np.concatenate([getattr(p, k) for p in parts]) for k in Outcome.__dataclass_fields__}
    )


def _setups(setups: Setup | Sequence[Setup]) -> Setups:
    chosen = (setups,) if isinstance(setups, Setup) else tuple(setups)
    if not chosen:
        raise ValueError("an evaluator needs at least one track's set-up")
    return chosen


def _simulations(setups: Setups, capacity: int) -> list[Simulation]:
    return [Simulation(setup, capacity) for setup in setups]


def _run_all(
    simulations: list[Simulation], genes: np.ndarray, seeds: list[np.random.SeedSequence]
) -> list[Outcome]:
    """Each chromosome on every track, track t with the noise seeds `on_track(seed, t)`."""
    return [
        simulation.run(genes, [on_track(s, t) for s in seeds])
        for t, simulation in enumerate(simulations)
    ]


def _concat_all(parts: list[list[Outcome]]) -> list[Outcome]:
    """Per track, the chunks' outcomes joined in chunk order."""
    return [_concat([part[t] for part in parts]) for t in range(len(parts[0]))]


def default_workers() -> int:
    """All cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class _Evaluator:
    """What every evaluator offers: `evaluate_tracks` (one Outcome a track), `evaluate` (for a
    one-track evaluator), `use` (another set of tracks) and `close`."""

    setups: Setups
    elsewhere = False
    """Whether the next generation is evaluated in other processes (this one then waits)."""

    def evaluate_tracks(
        self, genes: np.ndarray, seeds: list[np.random.SeedSequence]
    ) -> list[Outcome]:
        raise NotImplementedError

    def evaluate(self, genes: np.ndarray, seeds: list[np.random.SeedSequence]) -> Outcome:
        """The outcomes of a one-track evaluator (see `evaluate_tracks` for a set)."""
        if len(self.setups) != 1:
            raise ValueError(f"this evaluator has {len(self.setups)} tracks: use evaluate_tracks")
        return self.evaluate_tracks(genes, seeds)[0]

    def close(self) -> None:
        pass


class SerialEvaluator(_Evaluator):
    """Evaluates in this process."""

    def __init__(self, setups: Setup | Sequence[Setup], capacity: int):
        self.capacity = capacity
        self.use(setups)

    def use(self, setups: Setup | Sequence[Setup]) -> None:
        """Evaluate on these tracks from now on."""
        self.setups = _setups(setups)
        self.simulations = _simulations(self.setups, self.capacity)

    @property
    def simulation(self) -> Simulation:
        """The Simulation of the first track."""
        return self.simulations[0]

    def evaluate_tracks(
        self, genes: np.ndarray, seeds: list[np.random.SeedSequence], *, offset: int = 0
    ) -> list[Outcome]:
        """Per track, the outcomes of every chromosome (row of `genes`) with its noise seed;
        `offset`: the first row's index in its generation (an error names the rows by it)."""
        parts = []
        for lo, hi in _chunks(len(genes), self.capacity):
            try:
                parts.append(_run_all(self.simulations, genes[lo:hi], seeds[lo:hi]))
            except Exception as exc:  # re-raised with the chromosomes and the cause attached
                raise _failure("evaluating failed on", lo, hi, genes, exc, offset) from exc
        return _concat_all(parts)


_STOP_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)
"""The signals a terminal or a supervisor sends to stop: the parent's business, not a worker's."""

_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


@dataclass
class Parent:
    """What a worker knows of its parent: its pid, and whether the thread that spawns it is
    the main thread (see `ProcessEvaluator._submit`)."""

    pid: int
    spawned_by_main_thread: bool = True


@contextlib.contextmanager
def stop_signals_held() -> Iterator[list[int]]:
    """Spawn worker processes in this block: they start with the stop signals blocked. The
    block sees the list of signals deferred so far.

    The signal mask is per thread and a child inherits its spawning thread's mask across fork
    and exec, so the calling thread blocks them (where pthread_sigmask exists). In the main
    thread, the Python handlers of those signals are deferred as well: the kernel hands a
    signal to any thread that does not block it (numpy's BLAS threads), and a
    KeyboardInterrupt raised half-way through a spawn would leave a child reading a truncated
    pickle. Deferred signals reach the real handlers, in order, when the block ends; a second
    one during the block is delivered at once (for symnav.tracks.infra.signals: a hard stop).
    """
    deferred: list[int] = []
    saved: dict[int, object] = {}
    held = True

    def deliver() -> None:
        first: KeyboardInterrupt | None = None
        while deferred:
            signum = deferred.pop(0)
            try:
                saved[signum](signum, None)
            except KeyboardInterrupt as exc:  # the first one is raised after the others ran
                first = first or exc
        if first is not None:
            raise first

    def defer(signum: int, frame: FrameType | None) -> None:
        deferred.append(signum)
        if not held or len(deferred) > 1:
            deliver()

    if threading.current_thread() is threading.main_thread():
        for signum in _STOP_SIGNALS:
            handler = signal.getsignal(signum)
            if callable(handler):  # SIG_DFL, SIG_IGN and C-level handlers are left alone
                saved[signum] = handler
                signal.signal(signum, defer)
    mask = None
    if hasattr(signal, "pthread_sigmask"):
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)
    try:
        yield deferred
    finally:
        try:
            if mask is not None:
                signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # pending ones: deferred
        finally:
            held = False  # from here on `defer` passes every signal straight on
            for signum, handler in saved.items():
                signal.signal(signum, handler)
            deliver()


def detached_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of `workers` spawned processes, each `detach_worker`ed first (deaf to the stop
    signals, mortal with this process). It spawns them on a submit: submit inside
    `stop_signals_held`."""
    parent = Parent(os.getpid(), threading.current_thread() is threading.main_thread())
    return ProcessPoolExecutor(
        workers,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=detach_worker,
        initargs=(parent,),
    )


def kill_pool(pool: ProcessPoolExecutor) -> None:
    """Stop a pool of `detach_worker` processes at once: they are killed (they ignore the
    SIGTERM a shutdown would send them), then the pool is shut down."""
    for process in list((pool._processes or {}).values()):
        with contextlib.suppress(OSError):
            process.kill()
    pool.shutdown(wait=True, cancel_futures=True)


def _die_with_parent(parent: Parent) -> None:
    """End this worker as soon as its parent process is gone, even SIGKILLed."""
    if sys.platform.startswith("linux") and parent.spawned_by_main_thread:
        # The kernel kills us when the thread that spawned us ends; that is the parent's
        # long-lived main thread (see ProcessEvaluator._submit), so: when the parent ends.
        libc = ctypes.CDLL(None, use_errno=True)  # the C library the interpreter links
        if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0:
            if os.getppid() != parent.pid:  # it died before prctl took effect
                os._exit(1)
            return
    threading.Thread(target=_watch_parent, args=(parent.pid,), daemon=True).start()


def _watch_parent(pid: int) -> None:
    """Poll, once a second, whether the parent still lives; exit at once when it does not."""
    mp_parent = multiprocessing.parent_process()  # its sentinel also works on Windows
    while os.getppid() == pid and (mp_parent is None or mp_parent.is_alive()):
        time.sleep(1.0)
    os._exit(1)


_worker_simulations: list[Simulation] = []
_worker_epoch = 0  # which of the evaluator's sets of tracks the worker's simulations are
_worker_capacity = 0


def detach_worker(parent: Parent) -> None:
    """Make this freshly spawned worker process deaf to the stop signals and mortal with its
    parent (call it first in a pool's initializer; spawn inside `stop_signals_held`).

    Ctrl-C, SIGTERM and SIGHUP reach the whole process group: only the parent handles them
    (it keeps the last checkpoint and shuts the pool down), so a worker never dies half-way
    through its work. They were blocked since the spawn: ignoring them first drops any that
    arrived while this process was starting.
    """
    for signum in _STOP_SIGNALS:
        signal.signal(signum, signal.SIG_IGN)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOP_SIGNALS)
    _die_with_parent(parent)


def _worker_init(setups: Setups, capacity: int, parent: Parent) -> None:
    global _worker_simulations, _worker_capacity
    detach_worker(parent)
    _worker_capacity = capacity
    _worker_simulations = _simulations(setups, capacity)


def _worker_run(
    epoch: int,
    setups: Setups | None,
    genes: np.ndarray,
    seeds: list[np.random.SeedSequence],
) -> list[Outcome]:
    """One chunk on every track; `setups` (sent when `epoch` > 0) replace the worker's tracks
    the first time it sees a new epoch."""
    global _worker_simulations, _worker_epoch
    assert _worker_simulations, "worker not initialised"
    if epoch != _worker_epoch:
        assert setups is not None, "a new set of tracks arrived without its set-ups"
        _worker_simulations = []  # the old worlds go before the new ones are built
        _worker_simulations = _simulations(setups, _worker_capacity)
        _worker_epoch = epoch
    return _run_all(_worker_simulations, genes, seeds)


class ProcessEvaluator(_Evaluator):
    """Evaluates chunks of a generation in `workers` spawned processes, one world a track each."""

    elsewhere = True

    def __init__(self, setups: Setup | Sequence[Setup], population: int, workers: int):
        self.workers = workers
        self.chunk = -(-population // workers)
        self.setups = _setups(setups)
        self._epoch = 0
        self._parent = Parent(os.getpid())
        self._futures: list[Future] = []
        with stop_signals_held():  # multiprocessing's resource tracker may start here
            self.pool = ProcessPoolExecutor(
                max_workers=workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_worker_init,
                initargs=(self.setups, self.chunk, self._parent),
            )

    def use(self, setups: Setup | Sequence[Setup]) -> None:
        """Evaluate on these tracks from now on (each worker rebuilds its worlds once)."""
        self.setups = _setups(setups)
        self._epoch += 1

    def _submit(self, genes: np.ndarray, seeds: list[np.random.SeedSequence]) -> list[Future]:
        """One future a chunk; the workers are spawned here, by the calling thread.

        With the spawn context and no max_tasks_per_child, CPython's ProcessPoolExecutor
        (read in 3.11's concurrent/futures/process.py) starts a worker only inside `submit`,
        in the caller's thread (`_adjust_process_count`); its manager thread starts one only
        to replace a worker that exited after max_tasks_per_child tasks, and if it ever did,
        that thread ends only once the pool is shut down. A worker's PR_SET_PDEATHSIG fires
        when the thread that spawned it ends, so it is used only for workers spawned by the
        main thread, which lives as long as the process; the others poll their parent's pid.
        """
        self._parent.spawned_by_main_thread = threading.current_thread() is threading.main_thread()
        bounds = _chunks(len(genes), self.chunk)
        setups = self.setups if self._epoch else None  # the workers were built with set 0
        with stop_signals_held():
            return [
                self.pool.submit(_worker_run, self._epoch, setups, genes[lo:hi], seeds[lo:hi])
                for lo, hi in bounds
            ]

    def evaluate_tracks(
        self, genes: np.ndarray, seeds: list[np.random.SeedSequence]
    ) -> list[Outcome]:
        """Per track, the outcomes of every chromosome (row of `genes`) with its noise seed."""
        return self.gather(self.submit(genes, seeds), genes)

    def submit(
        self, genes: np.ndarray, seeds: list[np.random.SeedSequence], offset: int = 0
    ) -> list[Future]:
        """Hand the chunks of `genes` (rows `offset`.. of the generation) to the workers and
        return at once (`gather` waits)."""
        try:
            self._futures = self._submit(genes, seeds)
        except BrokenProcessPool as exc:  # a worker died since the last generation
            self.close()
            raise _failure(
                "a worker process died before evaluating", 0, len(genes), genes, exc, offset
            ) from exc
        return self._futures

    def gather(self, futures: list[Future], genes: np.ndarray, offset: int = 0) -> list[Outcome]:
        """Per track, the outcomes of the chunks `submit` handed out for `genes` (rows
        `offset`.. of the generation, as an error names them)."""
        parts = []
        for (lo, hi), future in zip(_chunks(len(genes), self.chunk), futures):
            try:
                parts.append(future.result())
            except BrokenProcessPool as exc:
                self.close()
                raise _failure(
                    "a worker process died while evaluating", lo, hi, genes, exc, offset
                ) from exc
            except Exception as exc:  # whatever the worker raised: re-raised with its cause
                self.close()
                raise _failure("evaluating failed on", lo, hi, genes, exc, offset) from exc
        return _concat_all(parts)

    def close(self) -> None:
        """Shut the pool down without ever waiting on a worker that will not end.

        Idle workers end when told to. Busy ones (the caller was interrupted during a
        generation nobody will read) are killed instead: they write nothing, so nothing is
        lost. So are the survivors of a broken pool (a worker died): the executor stops them
        with SIGTERM, which workers ignore, and would wait for them for ever.
        """
        pool = self.pool
        manager = pool._executor_manager_thread  # None: no worker was ever started
        processes = list((pool._processes or {}).values())
        busy = bool(pool._pending_work_items) or any(not f.done() for f in self._futures)
        self._futures = []  # (the pool's own list also holds work whose future was lost)
        pool.shutdown(wait=False, cancel_futures=True)
        killed = False
        while manager is not None and manager.is_alive():
            if not killed and (busy or pool._broken):
                for process in processes:
                    with contextlib.suppress(OSError):
                        process.kill()  # SIGKILL
                killed = True
            manager.join(timeout=0.1)  # returns as soon as the pool is down
        pool.shutdown(wait=True)  # the rest of its clean-up; nothing is left to wait for


class RayEvaluator(_Evaluator):
    """Evaluates chunks of a generation on Ray actors, one Simulation a track each (built once).

    `address=None` starts a local Ray instance with `workers` CPUs; otherwise it connects to
    the cluster at `address` ("auto", "ray://host:10001", ...). Ray is an optional extra.
    """

    elsewhere = True

    def __init__(
        self,
        setups: Setup | Sequence[Setup],
        population: int,
        workers: int,
        address: str | None = None,
    ):
        try:
            import ray
        except ImportError:
            raise RuntimeError("the ray backend needs Ray: pip install 'symnav[ray]'") from None
        self.ray = ray
        self._started_here = not ray.is_initialized()
        if self._started_here:
            options = {"num_cpus": workers} if address is None else {"address": address}
            try:
                ray.init(include_dashboard=False, log_to_driver=False, **options)
            except (ray.exceptions.RayError, OSError, RuntimeError, ValueError) as exc:
                # OSError covers ConnectionError (no cluster at `address`) and TimeoutError
                if ray.is_initialized():
                    ray.shutdown()
                cause = _first_line(exc)
                raise RuntimeError(f"the ray backend could not start Ray: {cause}") from exc
        self.chunk = -(-population // workers)
        actor = ray.remote(num_cpus=1)(_SimulationActor)
        self.setups = _setups(setups)
        self.actors = [actor.remote(self.setups, self.chunk) for _ in range(workers)]

    def use(self, setups: Setup | Sequence[Setup]) -> None:
        """Evaluate on these tracks from now on (each actor rebuilds its worlds)."""
        self.setups = _setups(setups)
        self.ray.get([actor.use.remote(self.setups) for actor in self.actors])

    def evaluate_tracks(
        self, genes: np.ndarray, seeds: list[np.random.SeedSequence]
    ) -> list[Outcome]:
        """Per track, the outcomes of every chromosome (row of `genes`) with its noise seed."""
        bounds = _chunks(len(genes), self.chunk)
        refs = [
            actor.run.remote(genes[lo:hi], seeds[lo:hi])
            for actor, (lo, hi) in zip(self.actors, bounds)
        ]
        parts = []
        for ref, (lo, hi) in zip(refs, bounds):
            try:
                parts.append(self.ray.get(ref))
            except Exception as exc:  # RayError or the task's own: re-raised with its cause
                raise _failure("a Ray worker failed on", lo, hi, genes, exc) from exc
        return _concat_all(parts)

    def close(self) -> None:
        for actor in self.actors:
            self.ray.kill(actor)
        if self._started_here:
            self.ray.shutdown()


def _first_line(exc: BaseException) -> str:
    """The first non-blank line of `exc`'s message, or its type's name."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return lines[0] if lines else type(exc).__name__


class _SimulationActor:
    """A Ray actor holding one Simulation a track (decorated with ray.remote at run time)."""

    def __init__(self, setups: Setups, capacity: int):
        self.capacity = capacity
        self.simulations = _simulations(setups, capacity)

    def use(self, setups: Setups) -> None:
        self.simulations = []
        self.simulations = _simulations(setups, self.capacity)

    def run(self, genes: np.ndarray, seeds: list[np.random.SeedSequence]) -> list[Outcome]:
        return _run_all(self.simulations, genes, seeds)


BACKENDS = ("local", "ray")
"""Where generations are evaluated: worker processes here, or Ray tasks (the one home of
the choice; train, reproduce and the command line read it)."""
