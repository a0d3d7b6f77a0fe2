"""Genetic algorithm: operators, the four selection schemes, ask/tell and parameter checks."""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np
import pytest

from symnav.agents.ga import (
    SELECTIONS,
    GAParams,
    GAState,
    GeneticAlgorithm,
    best_index,
    crossover,
    crossover_cuts,
    elitism,
    mutate,
    random_chromosomes,
    rank_order,
    roulette,
    roulette_probabilities,
    top_random,
    tournament,
)
from symnav.tracks.model import ParamError


def _rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed))


def _constant_rows(values: np.ndarray, n_genes: int = 12) -> np.ndarray:
    """Row i is filled with values[i]: a child's genes show which parents it came from."""
    return np.repeat(np.asarray(values, dtype=np.float64)[:, None], n_genes, axis=1)


# --- operators ----------------------------------------------------------------------------------


def test_random_chromosomes_are_uniform_in_bounds() -> None:
    genes = random_chromosomes(_rng(), 200, 104, -1.0, 1.0)
    assert genes.shape == (200, 104)
    assert genes.min() >= -1.0 and genes.max() < 1.0
    assert abs(genes.mean()) < 0.02 and abs(genes.var() - 1.0 / 3.0) < 0.02
    assert random_chromosomes(_rng(), 3, 5, 2.0, 3.0).min() >= 2.0


def test_crossover_cuts_concentrate_near_95_percent() -> None:
    cuts = crossover_cuts(_rng(), 20_000, 104, 0.95, 0.05)
    assert cuts.dtype.kind == "i"
    assert cuts.min() >= 1 and cuts.max() <= 103
    assert abs(np.median(cuts) - round(0.95 * 104)) <= 1
    assert np.mean(np.abs(cuts - 0.95 * 104) <= 2 * 0.05 * 104 + 1) > 0.9
    wide = crossover_cuts(_rng(), 5_000, 10, 0.5, 5.0)
    assert wide.min() == 1 and wide.max() == 9


def test_each_child_is_a_prefix_of_one_parent_and_the_suffix_of_the_other() -> None:
    rng = _rng(1)
    a = rng.uniform(-1, 1, (500, 40))
    b = rng.uniform(2, 3, (500, 40))  # disjoint ranges tell the parents apart
    c1, c2 = crossover(rng, a, b, GAParams())
    for i in range(len(a)):
        from_a = c1[i] < 1.5
        cut = int(np.argmin(from_a))
        assert 1 <= cut <= 39
        assert np.all(from_a[:cut]) and not np.any(from_a[cut:])
        assert np.array_equal(c1[i], np.concatenate([a[i, :cut], b[i, cut:]]))
        assert np.array_equal(c2[i], np.concatenate([b[i, :cut], a[i, cut:]]))


def test_crossover_probability() -> None:
    a = np.zeros((4000, 20))
    b = np.ones((4000, 20))
    c1, c2 = crossover(_rng(), a, b, GAParams(crossover_probability=0.0))
    assert np.array_equal(c1, a) and np.array_equal(c2, b)
    c1, _ = crossover(_rng(), a, b, GAParams(crossover_probability=0.3))
    crossed = c1.any(axis=1).mean()
    assert 0.27 < crossed < 0.33


def test_crossover_of_length_one_copies() -> None:
    a, b = np.array([[1.0], [2.0]]), np.array([[3.0], [4.0]])
    c1, c2 = crossover(_rng(), a, b, GAParams())
    assert np.array_equal(c1, a) and np.array_equal(c2, b)
    assert c1 is not a


def test_mutation_rate_and_bounds() -> None:
    genes = np.full((400, 250), 7.0)
    out = mutate(_rng(), genes, 0.1, -1.0, 1.0)
    replaced = out != 7.0
    assert abs(replaced.mean() - 0.1) < 0.005
    assert out[replaced].min() >= -1.0 and out[replaced].max() <= 1.0
    assert np.all(genes == 7.0)  # input untouched
    assert np.array_equal(mutate(_rng(), genes, 0.0), genes)
    assert not np.any(mutate(_rng(), genes, 1.0) == 7.0)


# --- fitness handling ----------------------------------------------------------------------------


def test_nan_and_inf_are_never_best() -> None:
    f = np.array([np.nan, np.inf, -np.inf, 1.0, 2.0, np.nan])
    assert best_index(f) == 4
    assert GeneticAlgorithm.best_index(f) == 4
    assert list(rank_order(f)[:2]) == [4, 3]
    assert best_index(np.array([np.nan, np.nan])) == 0


def test_best_index_is_the_one_rule() -> None:
    """NaN and +-inf count as -inf, ties go to the lowest index, nothing is no answer."""
    assert best_index([-np.inf, np.nan, -5.0]) == 2
    assert best_index(np.array([np.inf, np.nan, -np.inf])) == 0
    assert best_index([0.0, -0.0, 0.0]) == 0
    assert best_index(np.array([3], dtype=np.int64)) == 0
    for bad in (np.array([]), [], np.zeros((2, 2))):
        with pytest.raises(ValueError, match="non-empty 1-D"):
            best_index(bad)
    with pytest.raises(ValueError):
        GeneticAlgorithm.best_index(np.array([]))


def test_ties_are_broken_by_index() -> None:
    f = np.array([1.0, 3.0, 3.0, 0.0, 3.0])
    assert list(rank_order(f)) == [1, 2, 4, 0, 3]
    assert best_index(f) == 1


# --- selection schemes ---------------------------------------------------------------------------


def test_tournament_of_the_whole_population_always_picks_the_best() -> None:
    params = GAParams(population=30, tournament_size=30, mutation_probability=0.0)
    pop = _constant_rows(np.arange(30.0))
    fitness = np.arange(30.0)[::-1].copy()  # row 0 best ...
    fitness[[3, 7]] = [np.inf, np.nan]  # ... and non-finite values never win
    nxt = tournament(_rng(), pop, fitness, params)
    assert nxt.shape == pop.shape and np.all(nxt == 0.0)


def test_tournament_prefers_the_fit_and_handles_odd_populations() -> None:
    params = GAParams(population=51, tournament_size=3, mutation_probability=0.0)
    pop = _constant_rows(np.arange(51.0))
    nxt = tournament(_rng(), pop, np.arange(51.0), params)
    assert nxt.shape == (51, 12)
    assert set(np.unique(nxt)) <= set(range(51))
    assert nxt.mean() > 30.0  # the best of 3 from 0..50 averages 37.5


def test_top_random_breeds_the_fittest_and_fills_with_random() -> None:
    params = GAParams(population=50, selection="top_random", elite_count=10)
    pop = _constant_rows(10.0 + np.arange(50.0))
    fitness = np.arange(50.0)  # rows 40..49 are the elite
    fitness[5] = np.nan
    nxt = top_random(_rng(), pop, fitness, params)
    assert nxt.shape == pop.shape
    children, fresh = nxt[:10], nxt[10:]
    inherited = children[children > 1.0]
    assert inherited.size > 0 and set(np.unique(inherited)) <= set(10.0 + np.arange(40, 50))
    assert np.all(np.abs(fresh) <= 1.0)  # 40 = population - elite_count new chromosomes
    assert np.sum(np.all(np.abs(nxt) <= 1.0, axis=1)) == 40


def test_elitism_keeps_the_fittest_bit_identical() -> None:
    params = GAParams(population=50, selection="elitism", elite_count=10)
    rng = _rng(3)
    pop = rng.uniform(-1.0, 1.0, (50, 20))
    fitness = rng.uniform(0.0, 1.0, 50)
    fitness[[0, 1]] = [np.inf, np.nan]
    nxt = elitism(rng, pop, fitness, params)
    order = rank_order(fitness)[:10]
    assert 0 not in order and 1 not in order
    assert np.array_equal(nxt[:10], pop[order])
    assert nxt.shape == pop.shape


def test_elitism_children_come_from_the_elite_then_random() -> None:
    params = GAParams(population=50, selection="elitism", elite_count=10, mutation_probability=0.0)
    pop = _constant_rows(10.0 + np.arange(50.0))
    nxt = elitism(_rng(), pop, np.arange(50.0), params)
    assert np.array_equal(nxt[:10], pop[49:39:-1])
    assert set(np.unique(nxt[10:20])) <= set(10.0 + np.arange(40, 50))
    assert np.all(np.abs(nxt[20:]) <= 1.0)


def test_elitism_when_the_elite_fills_most_of_the_population() -> None:
    params = GAParams(population=12, selection="elitism", elite_count=10, mutation_probability=0.0)
    pop = _constant_rows(10.0 + np.arange(12.0))
    nxt = elitism(_rng(), pop, np.arange(12.0), params)
    assert nxt.shape == (12, 12)
    assert np.array_equal(nxt[:10], pop[11:1:-1])
    assert np.all(nxt[10:] >= 12.0)  # two children of the elite, no room for random ones


def test_elitism_children_fill_the_population_with_elite_children() -> None:
    """ga.elite_children = population - elite_count (the reading elitism_fill): no newcomers."""
    params = GAParams(population=50, selection="elitism", elite_count=10, elite_children=40,
                      mutation_probability=0.0)  # fmt: skip
    pop = _constant_rows(10.0 + np.arange(50.0))
    nxt = elitism(_rng(), pop, np.arange(50.0), params)
    assert nxt.shape == pop.shape
    assert np.array_equal(nxt[:10], pop[49:39:-1])
    assert set(np.unique(nxt[10:])) <= set(10.0 + np.arange(40, 50))  # every gene an elite's


def test_elitism_with_no_children_keeps_the_elite_and_draws_newcomers() -> None:
    params = GAParams(population=50, selection="elitism", elite_count=10, elite_children=0)
    pop = _constant_rows(10.0 + np.arange(50.0))
    nxt = elitism(_rng(), pop, np.arange(50.0), params)
    assert np.array_equal(nxt[:10], pop[49:39:-1])
    assert np.all(np.abs(nxt[10:]) <= 1.0)


def test_elite_children_unset_is_as_many_as_the_elite_bit_for_bit() -> None:
    pop = _rng(4).uniform(-1.0, 1.0, (50, 20))
    fitness = _rng(5).uniform(0.0, 1.0, 50)
    unset = GAParams(population=50, selection="elitism", elite_count=10)
    ten = dataclasses.replace(unset, elite_children=10)
    assert np.array_equal(
        elitism(_rng(6), pop, fitness, unset), elitism(_rng(6), pop, fitness, ten)
    )


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"elite_children": -1}, "must be >= 0 (got -1)"),
        ({"elite_children": 2.5}, "must be an integer or null (got 2.5)"),
        ({"elite_children": 41}, "must be <= population - elite_count = 40 (got 41)"),
    ],
)
def test_elite_children_is_checked(changes, message) -> None:
    with pytest.raises(ParamError) as caught:
        GAParams(population=50, selection="elitism", elite_count=10, **changes)
    assert caught.value.name == "elite_children" and caught.value.message == message


def test_elite_children_binds_elitism_alone() -> None:
    assert GAParams(population=50, selection="tournament", elite_children=190).elite_children == 190


def test_roulette_never_selects_zero_fitness_when_others_are_positive() -> None:
    params = GAParams(population=40, selection="roulette", mutation_probability=0.0)
    pop = _constant_rows(np.arange(40.0))
    fitness = np.zeros(40)
    fitness[[5, 17, 30]] = [1.0, 2.0, 3.0]
    fitness[[1, 2, 3]] = [np.nan, np.inf, -5.0]
    nxt = roulette(_rng(), pop, fitness, params)
    assert nxt.shape == pop.shape
    assert set(np.unique(nxt)) <= {5.0, 17.0, 30.0}


def test_roulette_probabilities() -> None:
    np.testing.assert_allclose(roulette_probabilities(np.array([1.0, 3.0, 0.0])), [0.25, 0.75, 0])
    for degenerate in ([0.0, 0.0], [np.nan, -1.0], [-np.inf, np.inf]):
        np.testing.assert_array_equal(roulette_probabilities(np.array(degenerate)), [0.5, 0.5])
    huge = roulette_probabilities(np.array([1e308, 1e308, 0.0]))
    np.testing.assert_allclose(huge, [0.5, 0.5, 0.0])


def test_roulette_with_degenerate_fitness_still_breeds_everyone() -> None:
    params = GAParams(population=20, selection="roulette", mutation_probability=0.0)
    nxt = roulette(_rng(), _constant_rows(np.arange(20.0)), np.zeros(20), params)
    assert nxt.shape == (20, 12) and len(np.unique(nxt)) > 5


# --- ask / tell ----------------------------------------------------------------------------------


@pytest.mark.parametrize("selection", SELECTIONS)
def test_ask_tell_generations_and_determinism(selection: str) -> None:
    params = GAParams(population=21, selection=selection, tournament_size=4, elite_count=5)
    ga = GeneticAlgorithm(params)

    def run(seed: int) -> list[np.ndarray]:
        root = np.random.SeedSequence(seed)
        init_seq, *gen_seqs = root.spawn(4)
        state = ga.initialize(np.random.default_rng(init_seq), 30)
        assert state.generation == 1
        history = [state.population]
        for number, seq in enumerate(gen_seqs, start=2):
            pop = ga.ask(state)
            fitness = -np.sum((pop - 0.3) ** 2, axis=1)
            fitness[0] = np.nan
            state = ga.tell(state, fitness, np.random.default_rng(seq))
            assert state.generation == number and state.population.shape == (21, 30)
            history.append(state.population)
        return history

    first, again, other = run(7), run(7), run(8)
    assert all(np.array_equal(x, y) for x, y in zip(first, again))
    assert not np.array_equal(first[-1], other[-1])


def test_state_is_read_only_and_copied() -> None:
    source = np.zeros((4, 3))
    state = GAState(1, source)
    source[0, 0] = 5.0
    assert state.population[0, 0] == 0.0
    with pytest.raises(ValueError):
        state.population[0, 0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        state.generation = 2  # type: ignore[misc]
    with pytest.raises(ValueError, match="generation"):
        GAState(0, source)


def test_tell_checks_shapes() -> None:
    ga = GeneticAlgorithm(GAParams(population=10))
    state = ga.initialize(_rng(), 6)
    with pytest.raises(ValueError, match="fitness"):
        ga.tell(state, np.zeros(9), _rng())
    with pytest.raises(ValueError, match=r"shape \(9, 6\), not \(10, genes\)"):
        ga.ask(GAState(1, np.zeros((9, 6))))


def test_the_ga_state_is_its_population_alone() -> None:
    ga = GeneticAlgorithm(GAParams(population=10))
    state = ga.initialize(_rng(), 6)
    assert ga.save(state) == {}
    loaded = ga.load(4, state.population, {})
    assert loaded.generation == 4 and np.array_equal(loaded.population, state.population)
    with pytest.raises(ValueError, match=r"another optimiser \(mean, sigma\)"):
        ga.load(4, state.population, {"sigma": np.float64(1), "mean": np.zeros(6)})


def test_the_optimum_improves() -> None:
    params = GAParams(population=60, tournament_size=5)
    ga = GeneticAlgorithm(params)
    rng = _rng(11)
    state = ga.initialize(rng, 10)
    target = np.linspace(-0.8, 0.8, 10)

    def score(pop: np.ndarray) -> np.ndarray:
        return -np.sum((pop - target) ** 2, axis=1)

    first = score(ga.ask(state)).max()
    for _ in range(30):
        state = ga.tell(state, score(ga.ask(state)), rng)
    assert score(ga.ask(state)).max() > first + 0.5


# --- parameter validation ------------------------------------------------------------------------


def test_defaults_are_the_papers() -> None:
    p = GAParams()
    assert (p.population, p.crossover_probability, p.mutation_probability) == (200, 1.0, 0.1)
    assert (p.selection, p.tournament_size, p.elite_count) == ("tournament", 10, 10)
    assert (p.crossover_cut_mean, p.crossover_cut_std) == (0.95, 0.05)
    assert (p.gene_low, p.gene_high) == (-1.0, 1.0)


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"population": 1}, "population"),
        ({"population": 2.0}, "population"),
        ({"population": True}, "population"),
        ({"crossover_probability": 1.5}, "crossover_probability"),
        ({"mutation_probability": -0.1}, "mutation_probability"),
        ({"mutation_probability": float("nan")}, "mutation_probability"),
        ({"selection": "rank"}, "selection"),
        ({"tournament_size": 0}, "tournament_size"),
        ({"population": 8, "tournament_size": 9}, "tournament_size"),
        ({"elite_count": 0}, "elite_count"),
        ({"population": 8, "selection": "elitism", "elite_count": 9}, "elite_count"),
        ({"crossover_cut_mean": 1.2}, "crossover_cut_mean"),
        ({"crossover_cut_std": -0.01}, "crossover_cut_std"),
        ({"gene_low": 1.0, "gene_high": 1.0}, "gene_high"),
        ({"gene_low": float("-inf")}, "gene_low"),
    ],
)
def test_params_validation_names_the_field(changes: dict, field: str) -> None:
    with pytest.raises(ValueError, match=rf"^{field}: must be"):
        GAParams(**changes)


def test_params_errors_say_what_the_rule_is() -> None:
    cases = [
        ({"population": 1}, "population: must be >= 2 (got 1)"),
        ({"population": 2.0}, "population: must be an integer (got 2.0)"),
        ({"mutation_probability": 1.5}, "mutation_probability: must be <= 1 (got 1.5)"),
        ({"crossover_probability": -0.1}, "crossover_probability: must be >= 0 (got -0.1)"),
        (
            {"population": 8, "tournament_size": 9},
            "tournament_size: must be <= population = 8 (got 9)",
        ),
        ({"gene_high": -2.0}, "gene_high: must be > gene_low = -1.0 (got -2.0)"),
    ]
    for changes, message in cases:
        with pytest.raises(ParamError) as error:
            GAParams(**changes)
        assert str(error.value) == message
    with pytest.raises(ParamError) as error:
        GAParams(population=8, selection="elitism", elite_count=9)
    assert (error.value.name, error.value.related) == ("elite_count", ("population", "selection"))


def test_operator_defaults_are_the_params_defaults() -> None:
    p = GAParams()
    for fn, names in (
        (random_chromosomes, {"low": p.gene_low, "high": p.gene_high}),
        (mutate, {"low": p.gene_low, "high": p.gene_high}),
        (crossover_cuts, {"mean": p.crossover_cut_mean, "std": p.crossover_cut_std}),
    ):
        parameters = inspect.signature(fn).parameters
        assert {k: parameters[k].default for k in names} == names


def test_sizes_only_bind_the_scheme_that_uses_them() -> None:
    GAParams(population=8, selection="elitism", elite_count=4)  # tournament_size 10 unused
    GAParams(population=8, tournament_size=4)  # elite_count 10 unused
    GAParams(population=4, selection="roulette")


@pytest.mark.parametrize("tied", [False, True])
def test_the_tournaments_candidates_are_the_stable_sorts_k_smallest(tied: bool) -> None:
    """_smallest gives the set argsort(kind='stable')[:, :k] gives, ties at the boundary too."""
    from symnav.agents.ga import _smallest

    rng = np.random.default_rng(7)
    for _ in range(200):
        size, slots = int(rng.integers(2, 40)), int(rng.integers(1, 12))
        k = int(rng.integers(1, size + 2))
        keys = rng.integers(0, 4, (slots, size)) * 1.0 if tied else rng.random((slots, size))
        expected = np.argsort(keys, axis=1, kind="stable")[:, :k]
        assert np.array_equal(np.sort(_smallest(keys, k), axis=1), np.sort(expected, axis=1))
