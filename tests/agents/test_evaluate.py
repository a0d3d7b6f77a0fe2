"""Evaluation backends: same results whatever the split; failures are reported, never hidden."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from symnav.agents.episode import Simulation
from symnav.agents.evaluate import EvaluationError, ProcessEvaluator, SerialEvaluator
from symnav.agents.seeding import individual_seeds


def _genes(setup, n, seed=1):
    return np.random.default_rng(seed).uniform(-1, 1, (n, setup.network.n_genes))


def _same(a, b):
    for key in ("fitness", "progress", "ticks", "collided", "success"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)


def test_split_and_order_do_not_change_results(setup):
    """A noisy sensor, cars in batches of 10 vs 3 vs 1 vs shuffled: bit-identical outcomes."""
    genes = _genes(setup, 10)
    seeds = individual_seeds(4, 2, 10)
    whole = SerialEvaluator(setup, 10).evaluate(genes, seeds)
    small = SerialEvaluator(setup, 3).evaluate(genes, seeds)
    _same(whole, small)
    sim = Simulation(setup, 1)
    for i in (0, 7):
        one = sim.run(genes[i : i + 1], seeds[i : i + 1])
        assert one.fitness[0] == whole.fitness[i] and one.ticks[0] == whole.ticks[i]
    order = np.random.default_rng(0).permutation(10)
    shuffled = SerialEvaluator(setup, 10).evaluate(genes[order], [seeds[i] for i in order])
    np.testing.assert_array_equal(shuffled.fitness, whole.fitness[order])


@pytest.mark.slow
def test_process_pool_equals_serial(setup):
    genes = _genes(setup, 12)
    seeds = individual_seeds(9, 1, 12)
    pool = ProcessEvaluator(setup, 12, 2)
    try:
        _same(pool.evaluate(genes, seeds), SerialEvaluator(setup, 12).evaluate(genes, seeds))
    finally:
        pool.close()


@pytest.mark.slow
def test_worker_error_names_the_chromosomes(setup):
    genes = _genes(setup, 6)
    genes[4, 0] = np.nan  # a non-finite chromosome makes a non-finite pose in the worker
    seeds = individual_seeds(0, 1, 6)
    pool = ProcessEvaluator(setup, 6, 2)
    with pytest.raises(EvaluationError) as err:
        pool.evaluate(genes, seeds)
    assert "individuals 3..5" in str(err.value)
    np.testing.assert_array_equal(err.value.indices, [3, 4, 5])
    np.testing.assert_array_equal(err.value.genes, genes[3:6])


@pytest.mark.slow
def test_killed_worker_is_reported(setup):
    genes = _genes(setup, 6)
    seeds = individual_seeds(0, 1, 6)
    pool = ProcessEvaluator(setup, 6, 2)
    pool.evaluate(genes, seeds)  # workers are up
    victim = next(iter(pool.pool._processes))
    os.kill(victim, signal.SIGKILL)
    with pytest.raises(EvaluationError, match="worker process died"):
        pool.evaluate(genes, seeds)


def test_serial_error_names_the_chromosomes(setup):
    genes = _genes(setup, 6)
    genes[1, 0] = np.inf
    seeds = individual_seeds(0, 1, 6)
    with pytest.raises(EvaluationError, match=r"individuals 0\.\.2") as err:
        SerialEvaluator(setup, 3).evaluate(genes, seeds)
    np.testing.assert_array_equal(err.value.genes, genes[0:3])
    assert err.value.__cause__ is not None
