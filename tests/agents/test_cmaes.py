"""CMA-ES through pycma: equal to one pycma strategy kept alive, to the bit; its state as arrays."""

from __future__ import annotations

import io

import cma
import numpy as np
import pytest

from symnav.agents.cmaes import (
    CMAES,
    FIELDS,
    MAX_CMAES_GENES,
    CMAESParams,
    CMAState,
    costs_of,
)
from symnav.agents.ga import GAParams, GeneticAlgorithm
from symnav.agents.optimizer import OPTIMIZERS, make_optimizer
from symnav.tracks.model import ParamError


def _rng(generation: int, seed: int = 3) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0, generation)))


def _fitness(population: np.ndarray, generation: int) -> np.ndarray:
    """Quantised (so many ties), getting worse every generation (so pycma's median counters
    move), with a NaN and an infinity that must count as the worst."""
    f = -np.floor(3 * np.sum((population - 0.5) ** 2, axis=1)) - 0.5 * generation
    f[::7] += 0.3 * np.sin(np.arange(len(f))[::7] + generation)
    f[1] = np.nan
    f[2] = np.inf
    return f


def _pycma_alive(n: int, popsize: int, generations: int) -> list[np.ndarray]:
    """The populations of one pycma strategy kept alive, sampling generation g from _rng(g)."""
    first = _rng(0)
    x0 = first.uniform(-1.0, 1.0, n)
    source = {"rng": first}
    options = {
        "popsize": popsize,
        "randn": lambda *shape: source["rng"].standard_normal(shape),
        "seed": np.nan,
        "verbose": -9,
        "verb_log": 0,
        "verb_disp": 0,
        "CMA_mirrors": 0,
        "AdaptSigma": cma.sigma_adaptation.CMAAdaptSigmaCSA,
    }
    es = cma.CMAEvolutionStrategy(x0, 0.5, options)
    population = np.array(es.ask())
    populations = [population]
    for g in range(1, generations):
        es.tell(list(population), costs_of(_fitness(population, g)))
        source["rng"] = _rng(g)
        population = np.array(es.ask())
        populations.append(population)
    return populations


def _ours(n: int, popsize: int, generations: int) -> list[np.ndarray]:
    optimizer = CMAES(CMAESParams(population=popsize))
    state = optimizer.initialize(_rng(0), n)
    populations = [state.population]
    for g in range(1, generations):
        state = optimizer.tell(state, _fitness(state.population, g), _rng(g))
        assert state.generation == g + 1
        populations.append(state.population)
    return populations


@pytest.mark.parametrize(
    ("n", "popsize", "generations"),
    [(20, 30, 80), (104, 200, 25), (300, 40, 30), (3, 3, 60)],
    ids=["n20", "n104-pop200", "n300-lazy-eigen", "n3-pop3"],
)
def test_equals_one_pycma_strategy_kept_alive_to_the_bit(n, popsize, generations) -> None:
    alive = _pycma_alive(n, popsize, generations)
    ours = _ours(n, popsize, generations)
    for g, (a, b) in enumerate(zip(alive, ours, strict=True)):
        assert np.array_equal(a, b), f"generation {g + 1} differs"
    assert not np.array_equal(ours[0], ours[-1])


def _through_npz(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    buffer.seek(0)
    with np.load(buffer) as loaded:
        return {name: loaded[name] for name in loaded.files}


def test_saved_and_loaded_state_continues_exactly() -> None:
    optimizer = CMAES(CMAESParams(population=24))
    state = optimizer.initialize(_rng(0), 40)
    for g in range(1, 6):
        state = optimizer.tell(state, _fitness(state.population, g), _rng(g))
    arrays = optimizer.save(state)
    assert {"mean", "sigma", "C", "B", "D", "pc", "ps", "countiter"} <= set(arrays)
    assert int(arrays["countiter"]) == 5 and arrays["C"].shape == (40, 40)
    loaded = optimizer.load(state.generation, state.population, _through_npz(arrays))
    a = optimizer.tell(state, _fitness(state.population, 6), _rng(6))
    b = optimizer.tell(loaded, _fitness(loaded.population, 6), _rng(6))
    assert np.array_equal(a.population, b.population)
    assert all(np.array_equal(a.arrays[k], b.arrays[k]) for k in a.arrays)


def test_the_first_generation_saves_without_the_arrays_of_a_first_tell() -> None:
    optimizer = CMAES(CMAESParams(population=10))
    state = optimizer.initialize(_rng(0), 5)
    arrays = optimizer.save(state)
    assert "mean_old" not in arrays and int(arrays["countiter"]) == 0
    assert set(arrays) <= {name for name, _, _ in FIELDS}
    loaded = optimizer.load(1, state.population, _through_npz(arrays))
    a = optimizer.tell(state, _fitness(state.population, 1), _rng(1))
    b = optimizer.tell(loaded, _fitness(loaded.population, 1), _rng(1))
    assert np.array_equal(a.population, b.population)


def test_the_generator_decides_and_numpys_global_state_is_untouched() -> None:
    before = np.random.get_state()[1].copy()
    optimizer = CMAES(CMAESParams(population=12))
    one = optimizer.initialize(_rng(0), 8)
    again = optimizer.initialize(_rng(0), 8)
    other = optimizer.initialize(_rng(0, seed=4), 8)
    assert np.array_equal(one.population, again.population)
    assert not np.array_equal(one.population, other.population)
    f = _fitness(one.population, 1)
    assert np.array_equal(
        optimizer.tell(one, f, _rng(1)).population, optimizer.tell(again, f, _rng(1)).population
    )
    assert not np.array_equal(
        optimizer.tell(one, f, _rng(1)).population, optimizer.tell(one, f, _rng(2)).population
    )
    assert np.array_equal(np.random.get_state()[1], before)


def test_it_maximises() -> None:
    optimizer = CMAES(CMAESParams(population=16, sigma0=0.3))
    state = optimizer.initialize(_rng(0), 6)
    target = np.linspace(-0.5, 0.5, 6)

    def score(population: np.ndarray) -> np.ndarray:
        return -np.sum((population - target) ** 2, axis=1)

    first = score(state.population).max()
    for g in range(1, 60):
        state = optimizer.tell(state, score(state.population), _rng(g))
    assert score(state.population).max() > -1e-3 > first


def test_costs_negate_the_fitness_and_put_non_finite_last() -> None:
    assert costs_of(np.array([1.0, np.nan, -2.0, np.inf, -np.inf])) == [-1.0, 3.0, 2.0, 3.0, 3.0]
    assert costs_of(np.array([np.nan, np.nan])) == [0.0, 0.0]


def test_state_is_read_only_and_copied() -> None:
    mean = np.zeros(3)
    state = CMAState(2, np.zeros((4, 3)), {"mean": mean})
    mean[0] = 1.0
    assert state.arrays["mean"][0] == 0.0
    with pytest.raises(ValueError):
        state.arrays["mean"][0] = 2.0
    with pytest.raises(ValueError):
        state.population[0, 0] = 2.0
    with pytest.raises(ValueError, match="generation"):
        CMAState(0, np.zeros((4, 3)), {})


def _saved(popsize: int = 6, n: int = 4) -> tuple[CMAES, CMAState, dict[str, np.ndarray]]:
    optimizer = CMAES(CMAESParams(population=popsize))
    state = optimizer.initialize(_rng(0), n)
    state = optimizer.tell(state, _fitness(state.population, 1), _rng(1))
    return optimizer, state, optimizer.save(state)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda a: a.pop("sigma"), "has no CMA-ES array 'sigma'"),
        (lambda a: a.update(extra=np.zeros(2)), r"never saves \(extra\)"),
        (lambda a: a.update(C=np.zeros((4, 3))), r"'C': expected numbers of shape \(4, 4\)"),
        (lambda a: a.update(mean=np.full(4, np.nan)), "'mean': expected finite numbers"),
        (lambda a: a.update(sigma=np.float64(-1.0)), "'sigma': must be > 0"),
        (lambda a: a.update(weights=np.zeros(5)), r"'weights': expected numbers of shape \(6,\)"),
        (lambda a: a.update(countiter=np.str_("x")), "'countiter': expected numbers"),
    ],
    ids=["missing", "unknown", "shape", "nan", "sigma", "weights", "text"],
)
def test_load_names_what_is_wrong(change, message) -> None:
    optimizer, state, arrays = _saved()
    change(arrays)
    with pytest.raises(ValueError, match=message):
        optimizer.load(state.generation, state.population, arrays)


def test_shapes_are_checked() -> None:
    optimizer, state, _ = _saved()
    with pytest.raises(ValueError, match="fitness must have shape"):
        optimizer.tell(state, np.zeros(5), _rng(2))
    with pytest.raises(ValueError, match=r"shape \(5, 4\), not \(6, genes\)"):
        optimizer.ask(CMAState(1, np.zeros((5, 4)), {}))


def test_params_name_the_field_that_breaks_its_rule() -> None:
    cases = [
        ({"population": 2}, "population: must be between 3 and"),
        ({"population": 2.5}, "population: must be an integer"),
        ({"sigma0": 0.0}, "sigma0: must be > 0"),
        ({"sigma0": float("nan")}, "sigma0: must be a finite number"),
        ({"sigma0": 1e7}, "sigma0: must be between"),
        ({"mean_low": 1.0, "mean_high": 1.0}, "mean_high: must be > mean_low = 1.0"),
    ]
    for kwargs, message in cases:
        with pytest.raises(ParamError, match=message):
            CMAESParams(**kwargs)


def test_chromosome_length_is_bounded() -> None:
    optimizer = CMAES(CMAESParams())
    assert optimizer.check(MAX_CMAES_GENES) is None
    with pytest.raises(ParamError, match=f"at most {MAX_CMAES_GENES} genes") as info:
        optimizer.check(MAX_CMAES_GENES + 1)
    assert info.value.name == "n_genes"
    with pytest.raises(ParamError, match="n_genes: must be an integer >= 1"):
        optimizer.check(0)


def test_make_optimizer_knows_both_kinds() -> None:
    assert OPTIMIZERS == ("ga", "cmaes")
    ga = make_optimizer("ga", GAParams(population=8, tournament_size=4), CMAESParams())
    assert isinstance(ga, GeneticAlgorithm) and ga.population_size == 8
    es = make_optimizer("cmaes", GAParams(), CMAESParams(population=9))
    assert isinstance(es, CMAES) and es.population_size == 9 and es.kind == "cmaes"
    with pytest.raises(ValueError, match="one of ga, cmaes"):
        make_optimizer("pso", GAParams(), CMAESParams())
