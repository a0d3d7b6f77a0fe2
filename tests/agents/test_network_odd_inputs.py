"""Odd inputs: extra network inputs (a bearing) that the mirror negates instead of reversing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from symnav.agents.network import NetworkSpec, Weights, forward, mirror_inputs, subset
from symnav.tracks.model import ParamError

# (beams, hidden...) with odd and even beam counts, one and two hidden layers; outputs 2.
SHAPES = [(25, 8), (24, 8), (7, 3), (6, 4, 3), (25, 7, 6), (1, 3), (2, 5, 4)]


def _spec(beams: int, hidden: tuple[int, ...], odd: int, kind: str = "symmetric") -> NetworkSpec:
    return NetworkSpec((beams + odd, *hidden, 2), kind, odd_inputs=odd)  # type: ignore[arg-type]


def _genes(spec: NetworkSpec, pop: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-3.0, 3.0, (pop, spec.n_genes))


def _inputs(spec: NetworkSpec, pop: int, seed: int = 1) -> np.ndarray:
    """Beam-like readings in [0, 1] and odd inputs (bearings) in [-pi, pi]."""
    rng = np.random.default_rng(seed)
    m = spec.mirrored_inputs
    return np.hstack(
        [rng.uniform(0.0, 1.0, (pop, m)), rng.uniform(-math.pi, math.pi, (pop, spec.odd_inputs))]
    )


# --- the mirror ------------------------------------------------------------------------------


def test_mirror_reverses_the_beams_and_negates_the_odd_inputs() -> None:
    spec = NetworkSpec((5, 2), odd_inputs=2)
    x = np.array([[1.0, 2.0, 3.0, 4.0, 5.0], [0.5, 0.0, 0.25, -1.0, 2.0]])
    np.testing.assert_array_equal(
        mirror_inputs(spec, x), [[3.0, 2.0, 1.0, -4.0, -5.0], [0.25, 0.0, 0.5, 1.0, -2.0]]
    )
    np.testing.assert_array_equal(mirror_inputs(spec, x[0]), [3.0, 2.0, 1.0, -4.0, -5.0])
    np.testing.assert_array_equal(mirror_inputs(spec, mirror_inputs(spec, x)), x)
    # Without odd inputs the mirror is the plain reversal of the beams.
    plain = NetworkSpec((5, 2))
    np.testing.assert_array_equal(mirror_inputs(plain, x), x[:, ::-1])
    with pytest.raises(ValueError, match="5 columns"):
        mirror_inputs(spec, np.zeros((2, 4)))


# --- the defining property, exactly ------------------------------------------------------------


@pytest.mark.parametrize("odd", [1, 2])
@pytest.mark.parametrize("shape", SHAPES)
def test_mirrored_world_negates_every_output_exactly(shape: tuple[int, ...], odd: int) -> None:
    spec = _spec(shape[0], shape[1:], odd)
    weights = spec.expand(_genes(spec, 40))
    x = _inputs(spec, 40)
    out = forward(weights, x, odd_inputs=odd)
    mirrored = forward(weights, mirror_inputs(spec, x), odd_inputs=odd)
    assert np.array_equal(mirrored, -out)
    # Not vacuous: the outputs vary, and they depend on the odd inputs.
    assert np.ptp(out) > 0.01
    moved = x.copy()
    moved[:, -1] += 1.0
    assert not np.array_equal(forward(weights, moved, odd_inputs=odd), out)


@settings(max_examples=150, deadline=None, derandomize=True, database=None)
@given(data=st.data())
def test_mirror_property_for_generated_networks(data: st.DataObject) -> None:
    beams = data.draw(st.integers(1, 30), label="beams")
    odd = data.draw(st.integers(1, 3), label="odd_inputs")
    hidden = data.draw(st.lists(st.integers(1, 9), min_size=1, max_size=2), label="hidden")
    outputs = data.draw(st.integers(1, 3), label="outputs")
    pop = data.draw(st.integers(1, 5), label="pop")
    spec = NetworkSpec((beams + odd, *hidden, outputs), "symmetric", odd_inputs=odd)
    values = st.floats(-100.0, 100.0, allow_nan=False, allow_infinity=False)
    genes = data.draw(hnp.arrays(np.float64, (pop, spec.n_genes), elements=values), label="genes")
    x = data.draw(hnp.arrays(np.float64, (pop, beams + odd), elements=values), label="x")
    weights = spec.expand(genes)
    out = forward(weights, x, odd_inputs=odd)
    assert np.array_equal(forward(weights, mirror_inputs(spec, x), odd_inputs=odd), -out)


def test_plain_reversal_is_not_the_mirror_with_odd_inputs() -> None:
    """Reversing the whole vector (the mirror without odd inputs) does not negate the outputs."""
    spec = _spec(25, (8,), 1)
    weights = spec.expand(_genes(spec, 5))
    x = _inputs(spec, 5)
    assert not np.allclose(
        forward(weights, x[:, ::-1], odd_inputs=1), -forward(weights, x, odd_inputs=1)
    )


@pytest.mark.parametrize("odd", [1, 2])
def test_unconstrained_network_does_not_have_the_property(odd: int) -> None:
    spec = _spec(25, (8,), odd, kind="unconstrained")
    assert spec.n_genes == (25 + odd) * 8 + 8 * 2  # odd inputs are just more inputs
    weights = spec.expand(_genes(spec, 5))
    x = _inputs(spec, 5)
    out = forward(weights, x, odd_inputs=odd)
    assert not np.allclose(forward(weights, mirror_inputs(spec, x), odd_inputs=odd), -out)


# --- chromosome layout ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("layers", "odd", "n"),
    [
        ((26, 8, 2), 1, 8 * (12 + 1) + 2 * 4),  # 112
        ((27, 8, 2), 2, 8 * (12 + 2) + 2 * 4),
        ((25, 8, 2), 1, 8 * (12 + 1) + 2 * 4),  # 24 beams
        ((26, 7, 6, 2), 1, 7 * (12 + 1) + 6 * 3 + 2 * 3),
        ((2, 3, 2), 1, 3 * (0 + 1) + 2 * 1),  # one beam: its weight is the middle one, 0
    ],
)
def test_symmetric_chromosome_length(layers: tuple[int, ...], odd: int, n: int) -> None:
    assert NetworkSpec(layers, "symmetric", odd_inputs=odd).n_genes == n


def test_layout_puts_the_odd_genes_after_each_neurons_free_half() -> None:
    spec = NetworkSpec((6, 2, 2), "symmetric", odd_inputs=1)  # 5 beams: 2 * (2 + 1) + 2 * 1 = 8
    w1, w2 = spec.expand(np.arange(1.0, 9.0)).matrices
    np.testing.assert_array_equal(w1[0], [[1, 2, 0, -2, -1, 3], [4, 5, 0, -5, -4, 6]])
    np.testing.assert_array_equal(w2[0], [[7, -7], [8, -8]])
    spec = NetworkSpec((6, 1), "symmetric", odd_inputs=2)  # 4 beams: 2 + 2 = 4
    (w,) = spec.expand(np.arange(1.0, 5.0)).matrices
    np.testing.assert_array_equal(w[0], [[1, 2, -2, -1, 3, 4]])


@pytest.mark.parametrize("odd", [1, 2])
@pytest.mark.parametrize("shape", SHAPES)
def test_expand_compress_round_trips(shape: tuple[int, ...], odd: int) -> None:
    for kind in ("symmetric", "unconstrained"):
        spec = _spec(shape[0], shape[1:], odd, kind)
        genes = _genes(spec, 6)
        weights = spec.expand(genes)
        assert weights.layers == spec.layers
        assert np.array_equal(spec.compress(weights), genes)
        again = spec.expand(spec.compress(weights))
        assert all(np.array_equal(a, b) for a, b in zip(again.matrices, weights.matrices))


@pytest.mark.parametrize("layers", [(25, 8, 2), (24, 7, 6, 2), (5, 3, 2), (1, 1, 2)])
@pytest.mark.parametrize(("kind", "bias"), [("symmetric", False), ("unconstrained", True)])
def test_zero_odd_inputs_is_the_network_without_the_field(
    layers: tuple[int, ...], kind: str, bias: bool
) -> None:
    before = NetworkSpec(layers, kind, bias)  # type: ignore[arg-type]
    spec = NetworkSpec(layers, kind, bias, odd_inputs=0)  # type: ignore[arg-type]
    assert spec == before and before.odd_inputs == 0 and spec.n_genes == before.n_genes
    genes = _genes(spec, 7)
    a, b = spec.expand(genes), before.expand(genes)
    for x, y in zip(a.matrices + (a.biases or ()), b.matrices + (b.biases or ())):
        assert x.tobytes() == y.tobytes()
    assert spec.compress(a).tobytes() == before.compress(b).tobytes()
    x = np.random.default_rng(2).uniform(0.0, 1.0, (7, layers[0]))
    assert forward(a, x, odd_inputs=0).tobytes() == forward(b, x).tobytes()


# --- the kernel's summation order with odd inputs ----------------------------------------------


def _reference_layer(w: np.ndarray, x: np.ndarray, b: np.ndarray | None, m: int) -> np.ndarray:
    """One layer in numpy in the kernel's order (pairs over the first m, middle, odd terms, bias)
    with libm's tanh."""
    k, h = w.shape[2], m // 2
    terms = w * x[:, None, :]
    z = np.zeros(w.shape[:2])
    for j in range(h):
        z += terms[:, :, j] + terms[:, :, m - 1 - j]
    if m % 2:
        z += terms[:, :, h]
    for j in range(m, k):
        z += terms[:, :, j]
    if b is not None:
        z += b
    return 0.5 * np.array([math.tanh(v) for v in (0.5 * z).ravel()]).reshape(z.shape)


@pytest.mark.parametrize("n_out", [1, 3, 4, 5, 9])
@pytest.mark.parametrize(("k", "odd"), [(12, 1), (12, 2), (11, 3), (3, 2)])
def test_kernel_is_the_reference_exactly(n_out: int, k: int, odd: int) -> None:
    spec = NetworkSpec((k, n_out, 2), "unconstrained", bias=True, odd_inputs=odd)
    weights = spec.expand(_genes(spec, 13, seed=3))
    x = _inputs(spec, 13, seed=4) - 0.5
    w, b = weights.matrices, weights.biases
    assert b is not None
    hidden = _reference_layer(w[0], x, b[0], k - odd)
    expected = _reference_layer(w[1], hidden, b[1], n_out)  # hidden layers pair all inputs
    out = forward(weights, x, odd_inputs=odd)
    assert np.array_equal(out, expected)
    for p in range(13):  # bit-identical whatever the batch
        assert np.array_equal(
            forward(subset(weights, [p]), x[p : p + 1], odd_inputs=odd)[0], out[p]
        )


# --- validation ----------------------------------------------------------------------------------


@pytest.mark.parametrize("odd", [-1, 26, 27, True, False, 1.0, 0.0, "1", None])
def test_invalid_odd_inputs_are_param_errors(odd: object) -> None:
    with pytest.raises(ParamError) as error:
        NetworkSpec((26, 8, 2), "symmetric", odd_inputs=odd)  # type: ignore[arg-type]
    assert error.value.name == "odd_inputs"
    assert str(error.value).startswith("odd_inputs: must be")


def test_odd_inputs_bound_names_the_inputs() -> None:
    with pytest.raises(ParamError, match=r"< the 3 inputs.*\(got 3\)"):
        NetworkSpec((3, 2), odd_inputs=3)
    with pytest.raises(ParamError, match="odd_inputs"):
        NetworkSpec((1, 2), "unconstrained", odd_inputs=1)  # no mirrored input would remain


def test_odd_inputs_normalised_to_int() -> None:
    spec = NetworkSpec((26, 8, 2), odd_inputs=np.int64(1))  # type: ignore[arg-type]
    assert type(spec.odd_inputs) is int and spec == NetworkSpec((26, 8, 2), odd_inputs=1)
    assert spec.mirrored_inputs == 25


@pytest.mark.parametrize("odd", [-1, 6, True, 1.5])
def test_forward_rejects_bad_odd_inputs(odd: object) -> None:
    weights = NetworkSpec((6, 2)).expand(np.zeros(6))
    assert isinstance(weights, Weights)
    with pytest.raises(ValueError, match="odd_inputs"):
        forward(weights, np.zeros((1, 6)), odd_inputs=odd)  # type: ignore[arg-type]
