"""The contract every optimiser of chromosomes fulfils, and the ones symnav has.

An optimiser is ask/tell over explicit state (evosax style), maximising fitness:

* ``initialize(rng, n_genes) -> state``: generation 1;
* ``ask(state) -> chromosomes``: the ``(population_size, n_genes)`` float64 array to evaluate;
* ``tell(state, fitness, rng) -> state``: the next generation, from this one's fitness;
* ``save(state) -> {name: array}`` and ``load(generation, population, arrays) -> state``: what
  a checkpoint keeps beside the generation's number and population, plain arrays (no pickle).

The generator of each step is passed in (``agents.seeding.ga_rng(seed, g)`` in a run), never
kept in the state: a generation's draws follow from the run's seed and the generation's
number alone, so a checkpoint needs no generator state and a resumed run draws what an
uninterrupted one draws. A NaN or infinite fitness counts as the worst.

``ga`` is the paper's genetic algorithm (agents/ga.py), the default; ``cmaes`` is CMA-ES
through pycma (agents/cmaes.py, the optional extra ``symnav[cmaes]``).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from symnav.agents.cmaes import CMAES, CMAESParams
from symnav.agents.ga import GAParams, GeneticAlgorithm

OPTIMIZERS: tuple[str, ...] = ("ga", "cmaes")


class State(Protocol):
    """What an optimiser's state shows: its generation (1 = the first) and its population."""

    @property
    def generation(self) -> int: ...

    @property
    def population(self) -> np.ndarray: ...


class Optimizer(Protocol):
    """An optimiser of real chromosomes (module docstring)."""

    kind: str

    @property
    def population_size(self) -> int: ...

    def check(self, n_genes: int) -> None:
        """Raise ParamError when chromosomes of `n_genes` genes cannot be optimised."""
        ...

    def initialize(self, rng: np.random.Generator, n_genes: int) -> State: ...

    def ask(self, state: State) -> np.ndarray: ...

    def tell(self, state: State, fitness: np.ndarray, rng: np.random.Generator) -> State: ...

    def save(self, state: State) -> dict[str, np.ndarray]: ...

    def load(
        self, generation: int, population: np.ndarray, arrays: dict[str, np.ndarray]
    ) -> State: ...


def make_optimizer(kind: str, ga: GAParams, cmaes: CMAESParams) -> Optimizer:
    """The optimiser `kind` ('ga' or 'cmaes'); ValueError for another name."""
    if kind == "ga":
        return GeneticAlgorithm(ga)
    if kind == "cmaes":
        return CMAES(cmaes)
    raise ValueError(f"optimizer kind must be one of {', '.join(OPTIMIZERS)} (got {kind!r})")
