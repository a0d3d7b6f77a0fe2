"""The evaluator a run uses (`make_evaluator`), and the local one that never waits for its
pool: generations run in this process until the pool's workers are up, and, by default,
until generations are long enough to pay for a pool.

Starting a pool of spawned workers costs about a second on two cores (each worker imports
numpy, pymunk and numba's cache and builds its worlds), and a generation of a small population
is faster in one process than split over two (the chunks' pickling and the wake-ups cost more
than half a short generation saves). So:

- with an explicit worker count (`run.workers=2`), the workers (one fewer than the count:
  this process is the last) are spawned at once and, while they start, generations are
  evaluated here, STARTING_CHUNK_ROWS at a time; once they are all up, this process
  evaluates one share of what is left of the generation and of each later one, and they the
  others;
- with the default (`run.workers=0`, all cores), no pool is started until one generation
  evaluated here, not the first (which also loads numba's kernels), took `POOL_PAYS_S` or
  more; then it starts as above.

Which process evaluates a chromosome never changes its outcome (each car's episode depends
only on its genes and noise seed, and outcomes are gathered in chromosome order), so every
result is the same as with one worker.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from concurrent.futures import Future

import numpy as np

from symnav.agents.episode import Outcome, Setup
from symnav.agents.evaluate import (
    BACKENDS,
    ProcessEvaluator,
    RayEvaluator,
    SerialEvaluator,
    _concat,
    _Evaluator,
    default_workers,
    stop_signals_held,
)

STARTING_CHUNK_ROWS = 256
"""While the pool starts, a generation is evaluated here this many chromosomes at a time: after
each chunk, the rest is shared with the pool if it is up (a generation of 2000 cars takes
longer than the pool's start; one of the default 200 is a single chunk)."""

POOL_PAYS_S = 1.0
"""[s] With the default worker count, the in-process generation time from which a pool is
started: the pool's start (1.2-1.4 s of one core on a 2-core machine, `symnav bench`'s
`pool_start_s`) is then paid back within a few generations. Below it, in-process is as fast
or faster (docs/performance.md: the main job, default against --workers 1)."""


def _ready() -> int:
    """A worker's answer once it can evaluate at full speed: its pid, after one car has
    driven each of its tracks (which loads the kernels numba compiled or cached)."""
    from symnav.agents import evaluate

    for simulation in evaluate._worker_simulations:
        genes = np.zeros((1, simulation.setup.network.n_genes))
        simulation.run(genes, [np.random.SeedSequence(0)])
    return os.getpid()


class HybridEvaluator(_Evaluator):
    """Evaluates in this process until a pool of `workers - 1` processes is up (and, with
    `auto`, until a generation here takes POOL_PAYS_S), then one share here and the rest in
    the pool: `workers` processes in all."""

    def __init__(
        self,
        setups: Setup | Sequence[Setup],
        population: int,
        workers: int,
        *,
        auto: bool = False,
        pays_after_s: float = POOL_PAYS_S,
    ):
        self.share = -(-population // workers)  # what this process evaluates beside the pool
        # a world of `share` cars (half the building, with 2 workers) unless, by default,
        # whole generations run here until a pool pays
        self.serial = SerialEvaluator(setups, population if auto else self.share)
        self.setups = self.serial.setups
        self.population, self.workers = population, workers
        self.auto, self.pays_after_s = auto, pays_after_s
        self.generations = 0  # evaluated so far, here or in the pool
        self.pool: ProcessEvaluator | None = None
        self._started: list[Future] = []
        if not auto:
            self._start_pool()

    @property
    def elsewhere(self) -> bool:  # type: ignore[override]
        return False  # this process always evaluates a share

    @property
    def in_pool(self) -> bool:
        """Whether the pool is up: every worker it was asked to start has answered."""
        return self.pool is not None and all(f.done() for f in self._started)

    def _start_pool(self) -> None:
        """Spawn `workers - 1` worker processes now (from this thread, with the stop signals
        held); they start while this process goes on evaluating. Once they are up, this
        process evaluates the first `share` chromosomes of each generation itself while they
        evaluate the rest: it would only wait otherwise."""
        rest = self.population - self.share
        self.pool = ProcessEvaluator(self.setups, rest, self.workers - 1)
        with stop_signals_held():
            self._started = [self.pool.pool.submit(_ready) for _ in range(self.workers - 1)]

    def use(self, setups: Setup | Sequence[Setup]) -> None:
        """Evaluate on these tracks from now on (here and in the pool)."""
        self.serial.use(setups)
        self.setups = self.serial.setups
        if self.pool is not None:
            self.pool.use(setups)

    def evaluate_tracks(
        self, genes: np.ndarray, seeds: list[np.random.SeedSequence]
    ) -> list[Outcome]:
        """Per track, the outcomes of every chromosome (row of `genes`) with its noise seed."""
        self.generations += 1
        if self.in_pool and len(genes) > self.share:
            return self._shared(genes, seeds, self.share)
        if self.pool is not None:  # starting: chunk by chunk, the rest shared once it is up
            return self._while_starting(genes, seeds)
        started = time.perf_counter()
        outcomes = self.serial.evaluate_tracks(genes, seeds)
        took = time.perf_counter() - started
        if self.pool is None and self.generations > 1 and took >= self.pays_after_s:
            self._start_pool()
        return outcomes

    def _while_starting(
        self, genes: np.ndarray, seeds: list[np.random.SeedSequence]
    ) -> list[Outcome]:
        """A generation evaluated here, STARTING_CHUNK_ROWS at a time, until the pool is up;
        what is left then is shared between this process and the pool."""
        step = STARTING_CHUNK_ROWS
        parts: list[list[Outcome]] = []
        done = 0
        while done < len(genes):
            left = len(genes) - done
            if self.in_pool and left > 1:
                share = -(-left // self.workers)
                parts.append(self._shared(genes[done:], seeds[done:], share, offset=done))
                break
            chunk = slice(done, done + step)
            parts.append(self.serial.evaluate_tracks(genes[chunk], seeds[chunk], offset=done))
            done += step
        return [_concat([part[t] for part in parts]) for t in range(len(parts[0]))]

    def _shared(
        self,
        genes: np.ndarray,
        seeds: list[np.random.SeedSequence],
        share: int,
        offset: int = 0,
    ) -> list[Outcome]:
        """The first `share` chromosomes evaluated here, the rest in the pool meanwhile;
        `offset`: the first one's index in its generation."""
        assert self.pool is not None
        pool = self.pool
        try:
            futures = pool.submit(genes[share:], seeds[share:], offset=offset + share)
            here = self.serial.evaluate_tracks(genes[:share], seeds[:share], offset=offset)
            there = pool.gather(futures, genes[share:], offset=offset + share)
        except BaseException:  # (a failure, Ctrl-C): the pool's chunks are not waited for
            self.pool, self._started = None, []
            pool.close()
            raise
        return [_concat([a, b]) for a, b in zip(here, there)]

    def close(self) -> None:
        if self.pool is not None:
            self.pool.close()


def make_evaluator(
    setups: Setup | Sequence[Setup],
    population: int,
    workers: int,
    backend: str = "local",
    address: str | None = None,
) -> SerialEvaluator | HybridEvaluator | RayEvaluator:
    """Serial for one local worker, a HybridEvaluator for several, or Ray; `workers=0`: all
    cores, in a pool only once generations pay for it; `setups`: one track's, or one a track
    of a set.

    Local workers are at most the cores this process may use: more would only add memory (each
    holds its own world) and no speed (results do not depend on the worker count)."""
    auto = workers == 0
    workers = workers or default_workers()
    workers = max(1, min(workers, population))
    if backend == "ray":
        return RayEvaluator(setups, population, workers, address)
    if backend != "local":
        raise ValueError(f"unknown backend {backend!r} (valid: {', '.join(BACKENDS)})")
    workers = min(workers, default_workers())
    if workers == 1:
        return SerialEvaluator(setups, population)
    return HybridEvaluator(setups, population, workers, auto=auto)
