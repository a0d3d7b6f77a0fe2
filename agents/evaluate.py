"""Fitness of a whole generation, serially or across worker processes.

Each worker builds its Simulation once (in the pool initializer) and then receives only
chromosomes and seeds. A generation is cut into contiguous chunks, one a worker; because
every car's episode depends only on its own chromosome and its own seed, the result is the
same whatever the number of workers or the order of the cars.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

import numpy as np

from agents.episode import Outcome, Setup, Simulation


class EvaluationError(RuntimeError):
    """A worker failed; carries the indices and chromosomes it was evaluating."""

    def __init__(self, message: str, indices: np.ndarray, genes: np.ndarray):
        super().__init__(message)
        self.indices = indices
        self.genes = genes


def individual_seeds(root: np.random.SeedSequence, generation: int, n: int):
    """The noise seed of each individual of a generation: spawned from the run's root."""
    return [
        np.random.SeedSequence(root.entropy, spawn_key=(*root.spawn_key, 1, generation, i))
        for i in range(n)
    ]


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
        for lo in range(0, len(genes), self.capacity):
            hi = lo + self.capacity
            outcomes.append(self.simulation.run(genes[lo:hi], seeds[lo:hi]))
        return _concat(outcomes)

    def close(self) -> None:
        pass


_worker_simulation: Simulation | None = None


def _worker_init(setup: Setup, capacity: int) -> None:
    global _worker_simulation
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
        bounds = [(lo, min(lo + self.chunk, len(genes))) for lo in range(0, len(genes), self.chunk)]
        futures = [self.pool.submit(_worker_run, genes[lo:hi], seeds[lo:hi]) for lo, hi in bounds]
        parts = []
        for (lo, hi), future in zip(bounds, futures):
            try:
                parts.append(future.result())
            except BrokenProcessPool as exc:
                self.close()
                raise EvaluationError(
                    f"a worker process died while evaluating individuals {lo}..{hi - 1} ({exc})",
                    np.arange(lo, hi),
                    genes[lo:hi],
                ) from exc
            except (ArithmeticError, ValueError, RuntimeError, MemoryError, OSError) as exc:
                self.close()
                raise EvaluationError(
                    f"evaluating individuals {lo}..{hi - 1} failed: {type(exc).__name__}: {exc}",
                    np.arange(lo, hi),
                    genes[lo:hi],
                ) from exc
        return _concat(parts)

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


def make_evaluator(setup: Setup, population: int, workers: int):
    """Serial for one worker, processes otherwise; `workers=0` means all cores."""
    workers = workers or default_workers()
    workers = max(1, min(workers, population))
    if workers == 1:
        return SerialEvaluator(setup, population)
    return ProcessEvaluator(setup, population, workers)
