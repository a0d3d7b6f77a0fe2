"""CMA-ES through pycma (``cma``), as an ask/tell optimiser over plain arrays (agents/optimizer.py).

pycma's ``CMAEvolutionStrategy`` is a mutable object; here its state between generations is a
set of named arrays (:data:`FIELDS`: the mean, the step size sigma, the covariance matrix C with
its eigenbasis B and D, the evolution paths pc and ps, the recombination weights, the counters
and the median bookkeeping that steers sigma). Each ``tell`` rebuilds a strategy from those
arrays, tells it the fitness, asks it for the next population and takes the arrays out again.
An uninterrupted run and a run resumed from a checkpoint therefore go through the same code,
and tests/agents/test_cmaes.py checks, to the bit, that this equals one pycma strategy kept
alive across the same generations. It reaches into pycma's attributes, so the dependency is
pinned to the 4.6 series (``symnav[cmaes]``).

Randomness: pycma samples with its option ``randn``, given here the step's own
``np.random.Generator`` (pycma's ``seed`` is off), so nothing touches numpy's global state and
the state holds no generator. Fitness is maximised here; pycma minimises the negated fitness,
a NaN or infinite fitness becoming worse than every finite one. No bounds: genes may leave
the initial range [mean_low, mean_high].
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from symnav.agents.ga import (
    MAX_GENE_BOUND,
    MAX_POPULATION,
    GAParams,
    checked_generation,
    is_int,
    is_real,
    sanitize_fitness,
)
from symnav.tracks.model import ParamError

MAX_CMAES_GENES = 2_000
"""Bound of the chromosome length CMA-ES takes: its covariance is n x n (32 MB at 2,000) and
pycma decomposes it in O(n^3) every few generations."""

INSTALL_HINT = "CMA-ES needs pycma: pip install 'symnav[cmaes]' (or pip install 'cma~=4.6.0')"

# (name in the checkpoint, pycma object holding it, attribute); `None`-valued attributes (the
# previous mean and first median before the first tell) are left out of the arrays.
FIELDS: tuple[tuple[str, str, str], ...] = (
    ("x0", "es", "x0"),
    ("mean", "es", "mean"),
    ("sigma", "es", "sigma"),
    ("sigma_old", "es", "_sigma_old"),
    ("mean_old", "es", "mean_old"),
    ("mean_after_tell", "es", "mean_after_tell"),
    ("pc", "es", "pc"),
    ("pc2", "es", "pc2"),
    ("hsig", "es", "hsiglist"),
    ("countiter", "es", "countiter"),
    ("countevals", "es", "countevals"),
    ("itereigenupdated", "es", "itereigenupdated"),
    ("count_eigen", "es", "count_eigen"),
    ("C", "sm", "C"),
    ("B", "sm", "B"),
    ("D", "sm", "D"),
    ("sampler_count_eigen", "sm", "count_eigen"),
    ("sampler_count_tell", "sm", "count_tell"),
    ("sampler_last_update", "sm", "last_update"),
    ("sampler_corr_count_eigen", "sm", "_corr_condition_count_eigen"),
    ("ps", "adapt_sigma", "ps"),
    ("csa_delta", "adapt_sigma", "delta"),
    ("csa_ps_updated_iteration", "adapt_sigma", "_ps_updated_iteration"),
    ("csa_initialized", "adapt_sigma", "is_initialized"),
    ("median", "fit", "median"),
    ("median0", "fit", "median0"),
    ("median_min", "fit", "median_min"),
    ("median_previous", "fit", "median_previous"),
    ("median_got_worse", "fit", "median_got_worse"),
    ("flatfit_iterations", "fit", "flatfit_iterations"),
    ("weights", "sp", "weights"),
)
OPTIONAL = ("mean_old", "median0", "median")
"""Arrays absent before the first tell."""

_VECTORS = ("x0", "mean", "mean_old", "mean_after_tell", "pc", "pc2", "D", "ps")
_MATRICES = ("C", "B")
_FINITE = ("x0", "mean", "sigma", "mean_old", "mean_after_tell", "pc", "pc2", "C", "B", "D", "ps")


@dataclass(frozen=True)
class CMAESParams:
    """CMA-ES's settings: the population (a run's ``ga.population``), the initial step size and
    the range of the initial mean (a run's ``ga.gene_low`` and ``ga.gene_high``).

    The one home of these defaults and rules; an invalid value raises ParamError naming it.
    """

    population: int = GAParams.population  # chromosomes a generation (pycma's lambda)
    sigma0: float = 0.5  # [gene units] initial step size: a quarter of the initial range
    mean_low: float = GAParams.gene_low  # [gene units] the initial mean is U(low, high)
    mean_high: float = GAParams.gene_high

    def __post_init__(self) -> None:
        def fail(name: str, rule: str, related: tuple[str, ...] = ()) -> ParamError:
            return ParamError(name, f"must be {rule} (got {getattr(self, name)!r})", related)

        if not is_int(self.population):
            raise fail("population", "an integer")
        if not 3 <= self.population <= MAX_POPULATION:  # (pycma needs 3)
            raise fail("population", f"between 3 and {MAX_POPULATION} for CMA-ES")
        for name in ("sigma0", "mean_low", "mean_high"):
            if not is_real(getattr(self, name)):
                raise fail(name, "a finite number")
            if abs(getattr(self, name)) > MAX_GENE_BOUND:
                raise fail(name, f"between {-MAX_GENE_BOUND:g} and {MAX_GENE_BOUND:g}")
        if self.sigma0 <= 0:
            raise fail("sigma0", "> 0")
        if self.mean_low >= self.mean_high:
            raise fail("mean_high", f"> mean_low = {self.mean_low!r}", ("mean_low",))


@dataclass(frozen=True, eq=False)
class CMAState:
    """One generation of CMA-ES: its number, the population it asked for (read-only float64
    ``(population, n_genes)``) and pycma's state as named read-only arrays (:data:`FIELDS`)."""

    generation: int
    population: np.ndarray
    arrays: dict[str, np.ndarray]

    def __post_init__(self) -> None:
        generation, pop = checked_generation(self.generation, self.population)
        arrays = {}
        for name, value in self.arrays.items():
            copy = np.array(value, copy=True, order="K")  # (the memory order decides BLAS)
            copy.flags.writeable = False
            arrays[name] = copy
        object.__setattr__(self, "generation", generation)
        object.__setattr__(self, "population", pop)
        object.__setattr__(self, "arrays", arrays)


def import_cma() -> ModuleType:
    """pycma, or RuntimeError saying how to install it."""
    try:
        import cma
    except ImportError:
        raise RuntimeError(INSTALL_HINT) from None
    return cma


def costs_of(fitness: np.ndarray) -> list[float]:
    """pycma's values to minimise: the negated fitness, non-finite ones worse than any other."""
    costs = -sanitize_fitness(fitness)
    finite = np.isfinite(costs)
    worst = float(costs[finite].max()) + 1.0 if finite.any() else 0.0
    return np.where(finite, costs, worst).tolist()


class CMAES:
    """CMA-ES (pycma) as an Optimizer (agents/optimizer.py): ``initialize(rng, n_genes)``,
    ``ask(state)``, ``tell(state, fitness, rng)``, ``save(state)``, ``load(...)``."""

    kind = "cmaes"

    def __init__(self, params: CMAESParams):
        self.params = params

    @property
    def population_size(self) -> int:
        return self.params.population

    def check(self, n_genes: int) -> None:
        """ParamError when CMA-ES cannot take chromosomes of `n_genes` genes."""
        if not is_int(n_genes) or n_genes < 1:
            raise ParamError("n_genes", f"must be an integer >= 1 (got {n_genes!r})")
        if n_genes > MAX_CMAES_GENES:
            raise ParamError(
                "n_genes",
                f"CMA-ES takes at most {MAX_CMAES_GENES} genes (its covariance is genes x "
                f"genes); this network has {n_genes}",
            )

    def initialize(self, rng: np.random.Generator, n_genes: int) -> CMAState:
        """Generation 1: the initial mean from U(mean_low, mean_high), then the first sample."""
        self.check(n_genes)
        p = self.params
        x0 = rng.uniform(p.mean_low, p.mean_high, n_genes)
        es = self._strategy(x0, _sampler(rng))
        return self._asked(1, es)

    def ask(self, state: CMAState) -> np.ndarray:
        """The chromosomes to evaluate, ``(population, n_genes)``, read-only."""
        self._check_population(state.population)
        return state.population

    def tell(self, state: CMAState, fitness: np.ndarray, rng: np.random.Generator) -> CMAState:
        """The next generation: pycma updates its distribution from this one's fitness and
        samples the next population with `rng`."""
        self._check_population(state.population)
        f = np.asarray(fitness, dtype=np.float64)
        if f.shape != (self.params.population,):
            raise ValueError(f"fitness must have shape ({self.params.population},), got {f.shape}")
        es = self._restored(state, rng)
        es.tell([row.copy() for row in state.population], costs_of(f), check_points=False)
        return self._asked(state.generation + 1, es)

    def save(self, state: CMAState) -> dict[str, np.ndarray]:
        """pycma's state as arrays (the population is kept beside them)."""
        return dict(state.arrays)

    def load(
        self, generation: int, population: np.ndarray, arrays: dict[str, np.ndarray]
    ) -> CMAState:
        """The state saved by :meth:`save`; ValueError naming the first array that is missing,
        unknown or not what CMA-ES saves."""
        pop = np.asarray(population)
        self._check_population(pop)
        n = pop.shape[1]
        names = {name for name, _, _ in FIELDS}
        unknown = sorted(set(arrays) - names)
        if unknown:
            raise ValueError(f"holds arrays CMA-ES never saves ({', '.join(unknown)})")
        missing = sorted(names - set(arrays) - set(OPTIONAL))
        if missing:
            raise ValueError(f"has no CMA-ES array {missing[0]!r}")
        for name, value in arrays.items():
            value = np.asarray(value)
            if name in _VECTORS:
                want: tuple[int, ...] | None = (n,)
            elif name in _MATRICES:
                want = (n, n)
            elif name == "weights":
                want = (self.params.population,)
            elif name == "hsig":
                want = None  # (a history of any length)
            else:
                want = ()
            if value.dtype.kind not in "biuf" or (want is not None and value.shape != want):
                shape = "any length" if want is None else want
                raise ValueError(
                    f"CMA-ES array {name!r}: expected numbers of shape {shape} "
                    f"(got shape {value.shape} of {value.dtype})"
                )
            if name in _FINITE and not np.isfinite(value).all():
                raise ValueError(f"CMA-ES array {name!r}: expected finite numbers")
        if float(arrays["sigma"]) <= 0:
            raise ValueError(f"CMA-ES array 'sigma': must be > 0 (got {float(arrays['sigma'])})")
        return CMAState(generation, pop, arrays)

    # --- pycma --------------------------------------------------------------------------------

    def _strategy(self, x0: np.ndarray, randn: Callable[..., np.ndarray]) -> Any:
        cma = import_cma()
        options = {
            "popsize": self.params.population,
            "randn": randn,
            "seed": np.nan,  # never seed numpy's global generator
            # Standard CMA-ES throughout, whose whole state is FIELDS: pycma would mirror
            # samples below popsize 6, and adapt sigma by two-point adaptation (TPA, with
            # injected solutions) on long chromosomes; cumulative step-size adaptation always.
            "CMA_mirrors": 0,
            "AdaptSigma": cma.sigma_adaptation.CMAAdaptSigmaCSA,
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
            "verb_time": False,
        }
        return cma.CMAEvolutionStrategy(np.array(x0, dtype=np.float64), self.params.sigma0, options)

    def _asked(self, generation: int, es: Any) -> CMAState:
        population = np.array(es.ask(), dtype=np.float64)
        return CMAState(generation, population, _arrays_of(es))

    def _restored(self, state: CMAState, rng: np.random.Generator) -> Any:
        """A pycma strategy in the state `state.arrays`, waiting for the fitness of
        `state.population`, that samples from `rng` from then on."""
        arrays = state.arrays
        source = {"rng": None}

        def randn(*shape: int) -> np.ndarray:
            generator = source["rng"]
            return np.zeros(shape) if generator is None else generator.standard_normal(shape)

        es = self._strategy(arrays["x0"], randn)
        es.ask()  # (puts pycma in its between-ask-and-tell state; the sample is discarded)
        for name, holder, attribute in FIELDS:
            if name not in arrays or name == "x0":
                continue
            value = arrays[name]
            target = es if holder == "es" else getattr(es, holder)
            if name == "weights":
                es.sp.weights[:] = value.tolist()
            elif name == "hsig":
                setattr(target, attribute, value.tolist())
            elif value.ndim:
                setattr(target, attribute, value.copy(order="K"))
            else:
                setattr(target, attribute, value.item())
        es.sm._inverse_root_C = None
        es._updateBDfromSM()  # (the strategy's own B, C, D are the sampler's)
        source["rng"] = rng
        return es

    def _check_population(self, population: np.ndarray) -> None:
        if population.ndim != 2 or population.shape[0] != self.params.population:
            raise ValueError(
                f"state population has shape {population.shape}, not "
                f"({self.params.population}, genes)"
            )


def _sampler(rng: np.random.Generator) -> Callable[..., np.ndarray]:
    return lambda *shape: rng.standard_normal(shape)


def _arrays_of(es: Any) -> dict[str, np.ndarray]:
    arrays = {}
    for name, holder, attribute in FIELDS:
        if name == "weights":
            arrays[name] = np.array(list(es.sp.weights), dtype=np.float64)
            continue
        value = getattr(es if holder == "es" else getattr(es, holder), attribute, None)
        if value is None:
            continue
        if name == "hsig":
            arrays[name] = np.array(value, dtype=np.float64)
        else:
            arrays[name] = np.array(value, copy=True, order="K")
    return arrays
