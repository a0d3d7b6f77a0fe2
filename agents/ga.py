"""A genetic algorithm over real chromosomes: ask/tell over explicit state, evosax style.

**Fitness is maximised**: larger is better, everywhere in this module. A NaN or infinite
fitness (either sign) counts as the worst possible and never becomes the best; ties are broken
by population index, lowest first.

Operators are pure functions of an explicit ``np.random.Generator`` and arrays (docs/method.md):
uniform initialisation, single-point crossover with the cut at ``round(L * N(mean, std))``,
per-gene replacement mutation, and four selection schemes that each build the next population
(paper section 6.5):

* ``tournament``: every slot's parent is the best of ``tournament_size`` distinct random
  individuals; parents are paired consecutively and their children replace everyone.
* ``top_random``: the ``elite_count`` fittest are paired at random, crossed and mutated; the next
  population is their ``elite_count`` children, then fresh random chromosomes.
* ``elitism``: the ``elite_count`` fittest unchanged (best first), then ``elite_children`` of
  their children (None: as many as ``elite_count``, and fewer when the population has no room),
  then fresh random chromosomes to fill the population.
* ``roulette``: parents drawn with probability proportional to fitness (non-positive and
  non-finite fitness weigh 0; uniform when no fitness is positive); all children, no newcomers.

No global random state is used; the caller passes the generator to each call.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from symnav.tracks.model import ParamError

MAX_POPULATION = 20_000  # [chromosomes]: a generation of 20 k cars peaked at 1.3 GB (limits.md)
MAX_GENE_BOUND = 1e6  # bound of |gene_low| and |gene_high|
MAX_POPULATION_GENES = 50_000_000
"""Bound of population x chromosome length: a population of float64 genes then holds at most
400 MB, and a generation keeps a few such arrays."""

Selection = Literal["tournament", "top_random", "elitism", "roulette"]
SELECTIONS: tuple[str, ...] = ("tournament", "top_random", "elitism", "roulette")


def is_int(value: object) -> bool:
    """A Python or numpy integer, not a bool."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def is_real(value: object) -> bool:
    """A finite Python or numpy number, not a bool."""
    return is_int(value) or (isinstance(value, (float, np.floating)) and math.isfinite(value))


@dataclass(frozen=True)
class GAParams:
    """Hyperparameters, defaults from the paper (section 5) and its predecessor's code.

    The one home of these defaults and rules (app/setup/config.py reads both from here); an invalid
    value raises ParamError (a ValueError) naming the field.
    """

    population: int = 200  # chromosomes
    crossover_probability: float = 1.0  # probability a pair is crossed
    mutation_probability: float = 0.1  # per-gene replacement probability
    selection: Selection = "tournament"
    tournament_size: int = 10  # candidates per tournament
    elite_count: int = 10  # the fittest bred by top_random and kept by elitism
    elite_children: int | None = None  # elitism's children; None: elite_count (of room left)
    crossover_cut_mean: float = 0.95  # mean cut position, fraction of the chromosome length
    crossover_cut_std: float = 0.05  # standard deviation of the cut position, same unit
    gene_low: float = -1.0  # bounds of initial and mutated genes
    gene_high: float = 1.0

    def __post_init__(self) -> None:
        """Raise ParamError (a ValueError) naming the first field that breaks its rule."""

        def fail(name: str, rule: str, related: tuple[str, ...] = ()) -> ParamError:
            return ParamError(name, f"must be {rule} (got {getattr(self, name)!r})", related)

        if not is_int(self.population):
            raise fail("population", "an integer")
        if self.population < 2:
            raise fail("population", ">= 2")
        if self.population > MAX_POPULATION:
            raise fail("population", f"<= {MAX_POPULATION}")
        reals = ("crossover_probability", "mutation_probability", "crossover_cut_mean",
                 "crossover_cut_std", "gene_low", "gene_high")  # fmt: skip
        for name in reals:
            if not is_real(getattr(self, name)):
                raise fail(name, "a finite number")
        for name in ("crossover_probability", "mutation_probability", "crossover_cut_mean"):
            if getattr(self, name) < 0.0:
                raise fail(name, ">= 0")
            if getattr(self, name) > 1.0:
                raise fail(name, "<= 1")
        if self.crossover_cut_std < 0.0:
            raise fail("crossover_cut_std", ">= 0")
        if self.selection not in SELECTIONS:
            raise fail("selection", f"one of {', '.join(SELECTIONS)}")
        for name in ("tournament_size", "elite_count"):
            if not is_int(getattr(self, name)):
                raise fail(name, "an integer")
            if getattr(self, name) < 1:
                raise fail(name, ">= 1")
        # Only the size the chosen scheme uses must fit the population.
        used = {"tournament": "tournament_size", "roulette": None}.get(
            self.selection, "elite_count"
        )
        if used is not None and getattr(self, used) > self.population:
            raise fail(used, f"<= population = {self.population}", ("population", "selection"))
        if self.elite_children is not None:
            if not is_int(self.elite_children):
                raise fail("elite_children", "an integer or null")
            if self.elite_children < 0:
                raise fail("elite_children", ">= 0")
            room = self.population - self.elite_count
            if self.selection == "elitism" and self.elite_children > room:
                raise fail(
                    "elite_children",
                    f"<= population - elite_count = {room}",
                    ("population", "elite_count", "selection"),
                )
        for name in ("gene_low", "gene_high"):
            if abs(getattr(self, name)) > MAX_GENE_BOUND:
                raise fail(name, f"between {-MAX_GENE_BOUND:g} and {MAX_GENE_BOUND:g}")
        if self.gene_low >= self.gene_high:
            raise fail("gene_high", f"> gene_low = {self.gene_low!r}", ("gene_low",))


# --- fitness -------------------------------------------------------------------------------------


def sanitize_fitness(fitness: np.ndarray) -> np.ndarray:
    """Fitness as float64 with every NaN and +-inf replaced by -inf (the worst)."""
    f = np.asarray(fitness, dtype=np.float64)
    return np.where(np.isfinite(f), f, -np.inf)


def rank_order(fitness: np.ndarray) -> np.ndarray:
    """Indices from best to worst; non-finite fitness last; ties by index, lowest first."""
    return np.argsort(-sanitize_fitness(fitness), kind="stable")


def best_index(fitness: np.ndarray) -> int:
    """Index of the best of a 1-D `fitness`: NaN and +-inf count as -inf (never better than a
    finite value), ties go to the lowest index, so 0 when nothing is finite.

    Raises ValueError when `fitness` is empty or not 1-D.
    """
    f = sanitize_fitness(fitness)
    if f.ndim != 1 or f.size == 0:
        raise ValueError(f"fitness must be a non-empty 1-D array (got shape {f.shape})")
    return int(np.argmax(f))


# --- operators -----------------------------------------------------------------------------------


def random_chromosomes(
    rng: np.random.Generator,
    n: int,
    n_genes: int,
    low: float = GAParams.gene_low,
    high: float = GAParams.gene_high,
) -> np.ndarray:
    """``n`` chromosomes ``(n, n_genes)`` with genes drawn from U(low, high)."""
    return rng.uniform(low, high, (n, n_genes))


def crossover_cuts(
    rng: np.random.Generator,
    n: int,
    length: int,
    mean: float = GAParams.crossover_cut_mean,
    std: float = GAParams.crossover_cut_std,
) -> np.ndarray:
    """``n`` cut points ``rint(length * N(mean, std))`` clipped to [1, length - 1]."""
    raw = np.rint(length * rng.normal(mean, std, n))
    return np.clip(raw, 1, length - 1).astype(np.int64)


def crossover(
    rng: np.random.Generator, a: np.ndarray, b: np.ndarray, params: GAParams
) -> tuple[np.ndarray, np.ndarray]:
    """Single-point crossover of pairs ``a[i]``, ``b[i]`` (both ``(pairs, L)``).

    With probability ``params.crossover_probability`` a pair is cut at :func:`crossover_cuts`:
    ``child1 = a[:cut] + b[cut:]`` and ``child2 = b[:cut] + a[cut:]``; otherwise the children are
    copies of the parents. For ``L < 2`` no cut exists and the children are always copies.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.ndim != 2 or a.shape != b.shape:
        raise ValueError(f"parents must be two (pairs, L) arrays, got {a.shape} and {b.shape}")
    pairs, length = a.shape
    if length < 2:
        return a.copy(), b.copy()
    cuts = crossover_cuts(rng, pairs, length, params.crossover_cut_mean, params.crossover_cut_std)
    crossed = rng.random(pairs) < params.crossover_probability
    cuts = np.where(crossed, cuts, length)
    tail = np.arange(length)[None, :] >= cuts[:, None]
    return np.where(tail, b, a), np.where(tail, a, b)


def mutate(
    rng: np.random.Generator,
    genes: np.ndarray,
    probability: float,
    low: float = GAParams.gene_low,
    high: float = GAParams.gene_high,
) -> np.ndarray:
    """A copy of ``genes`` where each gene, with ``probability``, is a fresh U(low, high) value."""
    genes = np.asarray(genes, dtype=np.float64)
    replace = rng.random(genes.shape) < probability
    fresh = rng.uniform(low, high, genes.shape)
    return np.where(replace, fresh, genes)


def _offspring(
    rng: np.random.Generator, population: np.ndarray, parents: np.ndarray, n: int, params: GAParams
) -> np.ndarray:
    """``n`` mutated children of consecutive pairs of ``parents`` (indices, 2 * ceil(n / 2))."""
    c1, c2 = crossover(rng, population[parents[0::2]], population[parents[1::2]], params)
    children = np.empty((2 * len(c1), population.shape[1]))
    children[0::2] = c1
    children[1::2] = c2
    low, high = params.gene_low, params.gene_high
    return mutate(rng, children[:n], params.mutation_probability, low, high)


def _elite_offspring(
    rng: np.random.Generator, population: np.ndarray, elite: np.ndarray, n: int, params: GAParams
) -> np.ndarray:
    """``n`` children of the ``elite`` indices, paired in a random order (cycled if needed)."""
    shuffled = rng.permutation(elite)
    parents = shuffled[np.arange(2 * math.ceil(n / 2)) % len(shuffled)]
    return _offspring(rng, population, parents, n, params)


def tournament(
    rng: np.random.Generator, population: np.ndarray, fitness: np.ndarray, params: GAParams
) -> np.ndarray:
    """Next population: children of tournament winners (best of ``tournament_size`` distinct)."""
    size = len(population)
    slots = 2 * math.ceil(size / 2)
    rank = np.empty(size, dtype=np.int64)
    rank[rank_order(fitness)] = np.arange(size)
    keys = rng.random((slots, size))
    candidates = _smallest(keys, params.tournament_size)
    winners = candidates[np.arange(slots), rank[candidates].argmin(axis=1)]
    return _offspring(rng, population, winners, size, params)


def _smallest(keys: np.ndarray, k: int) -> np.ndarray:
    """Per row, the indices of its `k` smallest keys (ties to the lower index), in no order:
    the set ``argsort(keys, kind="stable")[:, :k]`` holds, in O(size) a row, not O(size log
    size) (at 2000: 0.02 s a generation, not 0.29 s). A row whose k-th and (k+1)-th keys tie
    is sorted."""
    size = keys.shape[1]
    if k >= size:
        return np.argsort(keys, axis=1, kind="stable")[:, :k]
    order = np.argpartition(keys, k, axis=1)
    chosen = order[:, :k]
    rows = np.arange(len(keys))
    tied = keys[rows, chosen.T].max(axis=0) == keys[rows, order[:, k]]
    if tied.any():  # which of the tied keys is in the set: the stable sort's rule
        chosen[tied] = np.argsort(keys[tied], axis=1, kind="stable")[:, :k]
    return chosen


def top_random(
    rng: np.random.Generator, population: np.ndarray, fitness: np.ndarray, params: GAParams
) -> np.ndarray:
    """Next population: ``elite_count`` children of the fittest, then fresh random chromosomes."""
    size, n_genes = population.shape
    elite = rank_order(fitness)[: params.elite_count]
    children = _elite_offspring(rng, population, elite, len(elite), params)
    fresh = random_chromosomes(
        rng, size - len(children), n_genes, params.gene_low, params.gene_high
    )
    return np.concatenate([children, fresh])


def elitism(
    rng: np.random.Generator, population: np.ndarray, fitness: np.ndarray, params: GAParams
) -> np.ndarray:
    """Next population: the fittest unchanged (best first), their children, then fresh random."""
    size, n_genes = population.shape
    elite = rank_order(fitness)[: params.elite_count]
    wanted = len(elite) if params.elite_children is None else params.elite_children
    n_children = min(wanted, size - len(elite))
    if n_children:
        children = _elite_offspring(rng, population, elite, n_children, params)
    else:
        children = np.empty((0, n_genes))
    n_fresh = size - len(elite) - n_children
    fresh = random_chromosomes(rng, n_fresh, n_genes, params.gene_low, params.gene_high)
    return np.concatenate([population[elite], children, fresh])


def roulette_probabilities(fitness: np.ndarray) -> np.ndarray:
    """Selection probabilities proportional to fitness; <= 0 and non-finite weigh 0.

    Uniform when no fitness is positive. Scaled by the maximum first, so huge values cannot
    overflow the sum.
    """
    f = sanitize_fitness(fitness)
    weights = np.where(f > 0.0, f, 0.0)
    top = weights.max(initial=0.0)
    if top <= 0.0:
        return np.full(len(f), 1.0 / len(f))
    weights = weights / top
    return weights / weights.sum()


def roulette(
    rng: np.random.Generator, population: np.ndarray, fitness: np.ndarray, params: GAParams
) -> np.ndarray:
    """Next population: all children of fitness-proportionally drawn pairs."""
    size = len(population)
    parents = rng.choice(size, size=2 * math.ceil(size / 2), p=roulette_probabilities(fitness))
    return _offspring(rng, population, parents, size, params)


SelectionFn = Callable[[np.random.Generator, np.ndarray, np.ndarray, GAParams], np.ndarray]
SCHEMES: dict[str, SelectionFn] = {
    "tournament": tournament,
    "top_random": top_random,
    "elitism": elitism,
    "roulette": roulette,
}


def next_population(
    rng: np.random.Generator, population: np.ndarray, fitness: np.ndarray, params: GAParams
) -> np.ndarray:
    """The next population by ``params.selection``, same shape as ``population``."""
    return SCHEMES[params.selection](rng, population, fitness, params)


# --- ask / tell ----------------------------------------------------------------------------------


def checked_generation(generation: object, population: object) -> tuple[int, np.ndarray]:
    """An optimiser state's generation (an integer >= 1) and population (a read-only float64
    copy, 2-D); ValueError naming the one that is not."""
    if not is_int(generation) or generation < 1:
        raise ValueError(f"generation: must be an integer >= 1 (got {generation!r})")
    pop = np.array(population, dtype=np.float64)
    if pop.ndim != 2:
        raise ValueError(f"population: must be a 2-D array (got shape {pop.shape})")
    pop.flags.writeable = False
    return int(generation), pop


@dataclass(frozen=True, eq=False)
class GAState:
    """One generation: its number (1 = the initial random population) and its chromosomes.

    ``population`` is stored as a read-only float64 copy, shape ``(population, n_genes)``.
    """

    generation: int
    population: np.ndarray

    def __post_init__(self) -> None:
        generation, population = checked_generation(self.generation, self.population)
        object.__setattr__(self, "generation", generation)
        object.__setattr__(self, "population", population)


@dataclass(frozen=True)
class GeneticAlgorithm:
    """The paper's GA as an :class:`~symnav.agents.optimizer.Optimizer`: its structure is the
    hyperparameters; the state of a generation is a :class:`GAState`.

    ``initialize(rng, n_genes)`` -> generation 1; then repeat ``ask(state)`` -> evaluate ->
    ``tell(state, fitness, rng)`` -> next state. Fitness is maximised. The state is its
    population alone, so a checkpoint of the GA holds no arrays beside it (``save`` is empty).
    """

    params: GAParams
    kind = "ga"

    @property
    def population_size(self) -> int:
        return self.params.population

    def check(self, n_genes: int) -> None:
        """ParamError when chromosomes of `n_genes` genes cannot be bred: a negative length,
        or a population that would not fit in memory (MAX_POPULATION_GENES)."""
        if not is_int(n_genes) or n_genes < 0:
            raise ParamError("n_genes", f"must be an integer >= 0 (got {n_genes!r})")
        values = int(self.params.population) * int(n_genes)  # no int64 wrap-around
        if values > MAX_POPULATION_GENES:
            raise ParamError(
                "population",
                f"population x genes = {self.params.population} x {n_genes} = {values} "
                f"genes (~{values * 8 / 2**30:.1f} GiB a copy), more than {MAX_POPULATION_GENES}",
                related=("n_genes",),
            )

    def initialize(self, rng: np.random.Generator, n_genes: int) -> GAState:
        """Generation 1: ``population`` chromosomes of ``n_genes`` from U(gene_low, gene_high)."""
        self.check(n_genes)
        p = self.params
        return GAState(1, random_chromosomes(rng, p.population, n_genes, p.gene_low, p.gene_high))

    def ask(self, state: GAState) -> np.ndarray:
        """The chromosomes to evaluate, ``(population, n_genes)``, read-only."""
        self._check(state)
        return state.population

    def tell(self, state: GAState, fitness: np.ndarray, rng: np.random.Generator) -> GAState:
        """The next generation, bred from ``state`` and its ``fitness`` (one value a row)."""
        self._check(state)
        f = np.asarray(fitness, dtype=np.float64)
        if f.shape != (self.params.population,):
            raise ValueError(f"fitness must have shape ({self.params.population},), got {f.shape}")
        return GAState(state.generation + 1, next_population(rng, state.population, f, self.params))

    def save(self, state: GAState) -> dict[str, np.ndarray]:
        """Nothing beside the population: the GA's state is its population."""
        self._check(state)
        return {}

    def load(
        self, generation: int, population: np.ndarray, arrays: dict[str, np.ndarray]
    ) -> GAState:
        """The state of a checkpoint's generation; ValueError when it holds arrays the GA
        never saves (another optimiser's)."""
        if arrays:
            raise ValueError(
                f"holds arrays of another optimiser ({', '.join(sorted(arrays))}), not the GA's"
            )
        state = GAState(generation, population)
        self._check(state)
        return state

    @staticmethod
    def best_index(fitness: np.ndarray) -> int:
        """Index of the best individual; NaN and infinite fitness never win."""
        return best_index(fitness)

    def _check(self, state: GAState) -> None:
        if state.population.shape[0] != self.params.population:
            raise ValueError(
                f"state population has shape {state.population.shape}, not "
                f"({self.params.population}, genes)"
            )
