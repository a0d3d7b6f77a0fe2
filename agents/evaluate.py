"""Fitness of a whole generation, serially or across worker processes.

Each worker builds its Simulation once (in the pool initializer) and then receives only
chromosomes and seeds. A generation is cut into contiguous chunks, one a worker; because
every car's episode depends only on its own chromosome and its own seed, the result is the
same whatever the number of workers or the order of the cars.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

import numpy as np

from symnav.agents.episode import Outcome, Setup, Simulation


class EvaluationError(RuntimeError):
    """A worker failed; carries the indices and chromosomes it was evaluating."""

    def __init__(self, message: str, indices: np.ndarray, genes: np.ndarray):
        super().__init__(message)
        self.indices = indices
        self.genes = genes


def _chunks(n: int, chunk: int) -> list[tuple[int, int]]:
    """Contiguous [lo, hi) index ranges of at most `chunk` individuals covering 0..n-1."""
    return [(lo, min(lo + chunk, n)) for lo in range(0, n, chunk)]


def _failure(what: str, lo: int, hi: int, genes: np.ndarray, exc: BaseException):
    """The error for a failed chunk: which individuals, their chromosomes and the cause."""
    return EvaluationError(
        f"{what} individuals {lo}..{hi - 1}: {type(exc).__name__}: {exc}",
        np.arange(lo, hi),
        genes[lo:hi],
    )


def _concat(parts: list[Outcome]) -> Outcome:
    return Outcome(
        **{k: np.concatenate([getattr(p, k) for p in parts]) for k in Outcome.__dataclass_fields__}
    )


def default_workers() -> int:
    """All cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@dataclass
class SerialEvaluator:
    """Evaluates in this process."""

    setup: Setup
    capacity: int

    def __post_init__(self):
        self.simulation = Simulation(self.setup, self.capacity)

    def evaluate(self, genes: np.ndarray, seeds: list[np.random.SeedSequence]) -> Outcome:
        outcomes = []
        for lo, hi in _chunks(len(genes), self.capacity):
            try:
                outcomes.append(self.simulation.run(genes[lo:hi], seeds[lo:hi]))
            except Exception as exc:  # re-raised with the chromosomes and the cause attached
                raise _failure("evaluating failed on", lo, hi, genes, exc) from exc
        return _concat(outcomes)

    def close(self) -> None:
        pass


_worker_simulation: Simulation | None = None


def _worker_init(setup: Setup, capacity: int) -> None:
    global _worker_simulation
    # Ctrl-C reaches the whole process group: only the parent handles it (it keeps the last
    # checkpoint and shuts the pool down), so a worker never dies half-way through a chunk.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _worker_simulation = Simulation(setup, capacity)


def _worker_run(genes: np.ndarray, seeds: list[np.random.SeedSequence]) -> Outcome:
    assert _worker_simulation is not None, "worker not initialised"
    return _worker_simulation.run(genes, seeds)


class ProcessEvaluator:
    """Evaluates chunks of a generation in `workers` spawned processes, one world each."""

    def __init__(self, setup: Setup, population: int, workers: int):
        self.workers = workers
        self.chunk = -(-population // workers)
        self.pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_worker_init,
            initargs=(setup, self.chunk),
        )

    def evaluate(self, genes: np.ndarray, seeds: list[np.random.SeedSequence]) -> Outcome:
        bounds = _chunks(len(genes), self.chunk)
        futures = [self.pool.submit(_worker_run, genes[lo:hi], seeds[lo:hi]) for lo, hi in bounds]
        parts = []
        for (lo, hi), future in zip(bounds, futures):
            try:
                parts.append(future.result())
            except BrokenProcessPool as exc:
                self.close()
                raise _failure(
                    "a worker process died while evaluating", lo, hi, genes, exc
                ) from exc
            except Exception as exc:  # whatever the worker raised: re-raised with its cause
                self.close()
                raise _failure("evaluating failed on", lo, hi, genes, exc) from exc
        return _concat(parts)

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


class RayEvaluator:
    """Evaluates chunks of a generation on Ray actors, one Simulation each (built once).

    `address=None` starts a local Ray instance with `workers` CPUs; otherwise it connects to
    the cluster at `address` ("auto", "ray://host:10001", ...). Ray is an optional extra.
    """

    def __init__(self, setup: Setup, population: int, workers: int, address: str | None = None):
        try:
            import ray
        except ImportError:
            raise RuntimeError("the ray backend needs Ray: pip install 'symnav[ray]'") from None
        self.ray = ray
        self._started_here = not ray.is_initialized()
        if self._started_here:
            options = {"num_cpus": workers} if address is None else {"address": address}
            ray.init(include_dashboard=False, log_to_driver=False, **options)
        self.chunk = -(-population // workers)
        actor = ray.remote(num_cpus=1)(_SimulationActor)
        self.actors = [actor.remote(setup, self.chunk) for _ in range(workers)]

    def evaluate(self, genes: np.ndarray, seeds: list[np.random.SeedSequence]) -> Outcome:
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
        return _concat(parts)

    def close(self) -> None:
        for actor in self.actors:
            self.ray.kill(actor)
        if self._started_here:
            self.ray.shutdown()


class _SimulationActor:
    """A Ray actor holding one Simulation (decorated with ray.remote at run time)."""

    def __init__(self, setup: Setup, capacity: int):
        self.simulation = Simulation(setup, capacity)

    def run(self, genes: np.ndarray, seeds: list[np.random.SeedSequence]) -> Outcome:
        return self.simulation.run(genes, seeds)


BACKENDS = ("local", "ray")


def make_evaluator(
    setup: Setup, population: int, workers: int, backend: str = "local", address: str | None = None
):
    """Serial for one local worker, processes for several, or Ray; `workers=0`: all cores."""
    workers = workers or default_workers()
    workers = max(1, min(workers, population))
    if backend == "ray":
        return RayEvaluator(setup, population, workers, address)
    if backend != "local":
        raise ValueError(f"unknown backend {backend!r} (valid: {', '.join(BACKENDS)})")
    if workers == 1:
        return SerialEvaluator(setup, population)
    return ProcessEvaluator(setup, population, workers)
