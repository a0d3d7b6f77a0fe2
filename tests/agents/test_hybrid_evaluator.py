"""The hybrid evaluator: in this process until its pool is up (and, by default, until a
generation is long enough to pay for one), with the same outcomes as one process."""

from __future__ import annotations

import numpy as np
import pytest

from symnav.agents import hybrid_evaluator
from symnav.agents.evaluate import EvaluationError, SerialEvaluator
from symnav.agents.hybrid_evaluator import HybridEvaluator, make_evaluator
from symnav.agents.seeding import individual_seeds

pytestmark = pytest.mark.slow  # it spawns worker processes


def _generation(setup, g: int, n: int = 24):
    genes = np.random.default_rng(g).uniform(-1, 1, (n, setup.network.n_genes))
    return genes, individual_seeds(7, g, n)


def _fitness(evaluator, setup, g):
    return evaluator.evaluate_tracks(*_generation(setup, g))[0].fitness


def test_an_explicit_pool_starts_at_once_and_gives_the_serial_outcomes(setup):
    serial = SerialEvaluator(setup, 24)
    hybrid = HybridEvaluator(setup, 24, 2)
    try:
        assert hybrid.pool is not None  # its workers were spawned when it was made
        first = _fitness(hybrid, setup, 1)  # (here or in the pool: whichever is ready)
        for future in hybrid._started:  # wait for the state, not for a time
            future.result()
        assert hybrid.in_pool
        later = _fitness(hybrid, setup, 2)
        assert np.array_equal(first, _fitness(serial, setup, 1))
        assert np.array_equal(later, _fitness(serial, setup, 2))
    finally:
        hybrid.close()


def test_the_default_starts_a_pool_only_after_a_long_generation_that_is_not_the_first(setup):
    never = HybridEvaluator(setup, 24, 2, auto=True, pays_after_s=1e9)
    paid = HybridEvaluator(setup, 24, 2, auto=True, pays_after_s=0.0)
    try:
        for g in (1, 2, 3):
            _fitness(never, setup, g)
        assert never.pool is None
        _fitness(paid, setup, 1)
        assert paid.pool is None  # the first generation loads numba: it never decides
        _fitness(paid, setup, 2)
        assert paid.pool is not None
        for future in paid._started:
            future.result()
        assert paid.in_pool
        assert np.array_equal(_fitness(paid, setup, 3), _fitness(never, setup, 3))
    finally:
        never.close()
        paid.close()


def test_make_evaluator_chooses_by_the_worker_count(setup, monkeypatch):
    monkeypatch.setattr(hybrid_evaluator, "default_workers", lambda: 2)
    one = make_evaluator(setup, 24, 1)
    auto = make_evaluator(setup, 24, 0)
    two = make_evaluator(setup, 24, 2)
    try:
        assert isinstance(one, SerialEvaluator)
        assert isinstance(auto, HybridEvaluator) and auto.auto and auto.pool is None
        assert isinstance(two, HybridEvaluator) and not two.auto and two.pool is not None
    finally:
        for evaluator in (one, auto, two):
            evaluator.close()


@pytest.mark.parametrize(("bad", "rows"), [(3, "0..11"), (20, "12..23")])
def test_a_failure_names_the_generation_rows_in_either_share(setup, bad, rows):
    hybrid = HybridEvaluator(setup, 24, 2)
    try:
        for future in hybrid._started:
            future.result()
        assert hybrid.share == 12 and hybrid.in_pool  # rows 0..11 here, 12..23 in the pool
        genes, seeds = _generation(setup, 5)
        genes[bad, 0] = np.nan
        with pytest.raises(EvaluationError) as info:
            hybrid.evaluate_tracks(genes, seeds)
        assert f"evaluating failed on individuals {rows}: " in str(info.value)
        assert bad in info.value.indices.tolist() and hybrid.pool is None  # the pool is gone
        assert np.array_equal(  # and the next generation is evaluated here, as before
            _fitness(hybrid, setup, 6), _fitness(SerialEvaluator(setup, 24), setup, 6)
        )
    finally:
        hybrid.close()


def test_a_generation_begun_while_the_pool_starts_is_shared_once_it_is_up(setup, monkeypatch):
    """Chunks here until the pool answers, then the rest split: the serial outcomes still."""
    hybrid = HybridEvaluator(setup, 24, 2)
    try:
        for future in hybrid._started:
            future.result()
        monkeypatch.setattr(hybrid_evaluator, "STARTING_CHUNK_ROWS", 3)
        up = iter([False, False, True])  # the pool comes up after two chunks
        monkeypatch.setattr(HybridEvaluator, "in_pool", property(lambda self: next(up, True)))
        shared = []
        real = HybridEvaluator._shared
        monkeypatch.setattr(
            HybridEvaluator,
            "_shared",
            lambda self, g, s, share, offset=0: (
                shared.append((len(g), share, offset)) or real(self, g, s, share, offset)
            ),
        )
        genes, seeds = _generation(setup, 8)
        got = hybrid._while_starting(genes, seeds)[0]
        assert shared == [(18, 9, 6)]  # 6 rows here in chunks of 3; 9 of the 18 left here
        expected = SerialEvaluator(setup, 24).evaluate_tracks(genes, seeds)[0]
        assert np.array_equal(got.fitness, expected.fitness)
        assert np.array_equal(got.ticks, expected.ticks)
    finally:
        hybrid.close()


def test_a_failure_in_a_starting_chunk_names_its_generation_rows(setup, monkeypatch):
    hybrid = HybridEvaluator(setup, 24, 2)
    try:
        monkeypatch.setattr(HybridEvaluator, "in_pool", property(lambda self: False))
        monkeypatch.setattr(hybrid_evaluator, "STARTING_CHUNK_ROWS", 3)
        genes, seeds = _generation(setup, 9)
        genes[10, 0] = np.nan
        with pytest.raises(EvaluationError) as info:
            hybrid._while_starting(genes, seeds)
        assert "evaluating failed on individuals 9..11: " in str(info.value)
        assert info.value.indices.tolist() == [9, 10, 11]
    finally:
        hybrid.close()
