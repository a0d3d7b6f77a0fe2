"""Network: chromosome layout, the symmetric constraint, and the batched forward pass."""

from __future__ import annotations

import math

import numpy as np
import pytest

from symnav.agents.network import NetworkSpec, Weights, forward, odd_sigmoid, subset
from symnav.tracks.model import ParamError

DEPTHS = [(25, 2), (25, 8, 2), (24, 7, 6, 2), (5, 3, 2), (1, 1, 2), (15, 8, 2), (20, 3, 2)]


def _random_genes(spec: NetworkSpec, pop: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (pop, spec.n_genes))


def _inputs(pop: int, n: int, seed: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.0, 1.0, (pop, n))


# --- activation ---------------------------------------------------------------------------


def test_odd_sigmoid_matches_the_logistic_form() -> None:
    x = np.linspace(-30.0, 30.0, 1001)
    np.testing.assert_allclose(odd_sigmoid(x), 1.0 / (1.0 + np.exp(-x)) - 0.5, atol=1e-15)
    assert odd_sigmoid(0.0) == 0.0


def test_odd_sigmoid_is_safe_and_odd_for_large_inputs() -> None:
    x = np.array([-np.inf, -1e308, -1000.0, -40.0, 40.0, 1000.0, 1e308, np.inf])
    with np.errstate(all="raise"):
        y = odd_sigmoid(x)
    np.testing.assert_array_equal(y, [-0.5, -0.5, -0.5, -0.5, 0.5, 0.5, 0.5, 0.5])
    z = np.random.default_rng(3).normal(0.0, 10.0, 10_000)
    assert np.array_equal(odd_sigmoid(-z), -odd_sigmoid(z))


# --- spec and chromosome lengths --------------------------------------------------------------


@pytest.mark.parametrize(
    ("layers", "kind", "bias", "n"),
    [
        ((25, 8, 2), "symmetric", False, 104),
        ((25, 8, 2), "unconstrained", False, 216),
        ((25, 8, 2), "unconstrained", True, 226),
        ((24, 7, 6, 2), "symmetric", False, 7 * 12 + 6 * 3 + 2 * 3),
        ((24, 7, 6, 2), "unconstrained", False, 24 * 7 + 7 * 6 + 6 * 2),
        ((1, 1, 2), "symmetric", False, 0),
        ((1, 1, 2), "unconstrained", True, 1 + 1 + 2 + 2),
        ((5, 2), "symmetric", False, 2 * 2),
    ],
)
def test_chromosome_length(layers: tuple[int, ...], kind: str, bias: bool, n: int) -> None:
    assert NetworkSpec(layers, kind, bias).n_genes == n  # type: ignore[arg-type]


@pytest.mark.parametrize("layers", DEPTHS)
def test_chromosome_length_formula(layers: tuple[int, ...]) -> None:
    pairs = list(zip(layers[:-1], layers[1:]))
    assert NetworkSpec(layers, "symmetric").n_genes == sum(o * (i // 2) for i, o in pairs)
    assert NetworkSpec(layers, "unconstrained").n_genes == sum(o * i for i, o in pairs)
    assert NetworkSpec(layers, "unconstrained", True).n_genes == sum(o * (i + 1) for i, o in pairs)


def test_spec_normalises_layers_to_an_int_tuple() -> None:
    spec = NetworkSpec([25, np.int64(8), 2], "symmetric")  # type: ignore[arg-type]
    assert spec.layers == (25, 8, 2) and all(type(n) is int for n in spec.layers)
    assert spec == NetworkSpec((25, 8, 2), "symmetric")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"layers": (25,), "kind": "symmetric"}, "layers"),
        ({"layers": (), "kind": "symmetric"}, "layers"),
        ({"layers": (25, 0, 2), "kind": "symmetric"}, "layers"),
        ({"layers": (25, 2.5, 2), "kind": "symmetric"}, "layers"),
        ({"layers": (25, 2), "kind": "mirrored"}, "kind"),
        ({"layers": (25, 2), "kind": "symmetric", "bias": True}, "bias"),
        ({"layers": (25, 2), "kind": "unconstrained", "bias": "yes"}, "bias"),
    ],
)
def test_spec_validation(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        NetworkSpec(**kwargs)


# --- the symmetric constraint -------------------------------------------------------------------


@pytest.mark.parametrize("layers", DEPTHS)
def test_mirrored_inputs_negate_every_output(layers: tuple[int, ...]) -> None:
    spec = NetworkSpec(layers, "symmetric")
    weights = spec.expand(_random_genes(spec, 30) * 3.0)
    x = _inputs(30, layers[0])
    out = forward(weights, x)
    mirrored = forward(weights, x[:, ::-1])
    np.testing.assert_allclose(mirrored, -out, rtol=0.0, atol=1e-12)
    # Stronger than required: the mirror-symmetric summation order makes it exact.
    assert np.array_equal(mirrored, -out)


def test_unconstrained_network_is_not_odd_in_general() -> None:
    spec = NetworkSpec((25, 8, 2), "unconstrained")
    weights = spec.expand(_random_genes(spec, 5))
    x = _inputs(5, 25)
    assert not np.allclose(forward(weights, x[:, ::-1]), -forward(weights, x))


@pytest.mark.parametrize("layers", DEPTHS)
def test_expanded_symmetric_weights_are_antisymmetric(layers: tuple[int, ...]) -> None:
    spec = NetworkSpec(layers, "symmetric")
    weights = spec.expand(_random_genes(spec, 4))
    assert weights.biases is None
    for w, (out, k) in zip(weights.matrices, spec.shapes):
        assert w.shape == (4, out, k)
        for j in range(k // 2):
            assert np.array_equal(w[:, :, k - 1 - j], -w[:, :, j])
        if k % 2:
            assert np.all(w[:, :, k // 2] == 0.0)


def test_symmetric_layout_is_neuron_major_free_half() -> None:
    spec = NetworkSpec((5, 2, 2), "symmetric")  # 2 * 2 + 2 * 1 = 6 genes
    genes = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    w1, w2 = spec.expand(genes).matrices
    np.testing.assert_array_equal(w1[0], [[1, 2, 0, -2, -1], [3, 4, 0, -4, -3]])
    np.testing.assert_array_equal(w2[0], [[5, -5], [6, -6]])


def test_unconstrained_layout_puts_biases_after_each_layer() -> None:
    spec = NetworkSpec((2, 2, 1), "unconstrained", bias=True)  # 4 + 2 + 2 + 1 = 9 genes
    weights = spec.expand(np.arange(9.0))
    assert weights.biases is not None
    np.testing.assert_array_equal(weights.matrices[0][0], [[0, 1], [2, 3]])
    np.testing.assert_array_equal(weights.biases[0][0], [4, 5])
    np.testing.assert_array_equal(weights.matrices[1][0], [[6, 7]])
    np.testing.assert_array_equal(weights.biases[1][0], [8])


# --- round trips ------------------------------------------------------------


@pytest.mark.parametrize("layers", DEPTHS)
@pytest.mark.parametrize(("kind", "bias"), [("symmetric", False), ("unconstrained", False),
                                            ("unconstrained", True)])  # fmt: skip
def test_genes_weights_genes_round_trip(layers: tuple[int, ...], kind: str, bias: bool) -> None:
    spec = NetworkSpec(layers, kind, bias)  # type: ignore[arg-type]
    genes = _random_genes(spec, 6)
    back = spec.compress(spec.expand(genes))
    assert back.shape == genes.shape and np.array_equal(back, genes)


def test_weights_genes_weights_round_trip_for_unconstrained() -> None:
    spec = NetworkSpec((6, 3, 2), "unconstrained", bias=True)
    rng = np.random.default_rng(5)
    weights = Weights(
        (rng.normal(size=(3, 3, 6)), rng.normal(size=(3, 2, 3))),
        (rng.normal(size=(3, 3)), rng.normal(size=(3, 2))),
    )
    again = spec.expand(spec.compress(weights))
    for a, b in zip(again.matrices + again.biases, weights.matrices + weights.biases):
        assert np.array_equal(a, b)


def test_single_chromosome_expands_to_a_population_of_one() -> None:
    spec = NetworkSpec((25, 8, 2), "symmetric")
    genes = _random_genes(spec, 1)[0]
    weights = spec.expand(genes)
    assert weights.population == 1 and weights.layers == (25, 8, 2)
    assert np.array_equal(spec.compress(weights), genes[None, :])


def test_shape_errors() -> None:
    spec = NetworkSpec((25, 8, 2), "symmetric")
    with pytest.raises(ValueError, match="104"):
        spec.expand(np.zeros((3, 103)))
    weights = spec.expand(np.zeros((3, 104)))
    with pytest.raises(ValueError, match="inputs"):
        forward(weights, np.zeros((3, 24)))
    with pytest.raises(ValueError, match="inputs"):
        forward(weights, np.zeros((2, 25)))
    with pytest.raises(ValueError, match="layers"):
        NetworkSpec((24, 8, 2), "symmetric").compress(weights)


# --- forward ----------------------------------------------------------------


def test_known_tiny_symmetric_network() -> None:
    spec = NetworkSpec((4, 2, 2), "symmetric")
    # hidden: [1, .5, -.5, -1] and [0, 2, -2, 0]; output: [1, -1] and [-.5, .5]
    weights = spec.expand(np.tile([1.0, 0.5, 0.0, 2.0, 1.0, -0.5], (2, 1)))

    def sig(v: float) -> float:
        return 1.0 / (1.0 + math.exp(-v)) - 0.5

    x = np.array([[1.0, 0.0, 0.0, 0.0], [0.2, 0.4, 0.6, 0.8]])
    h0 = [sig(1.0), sig(0.0)]
    h1 = [sig(0.2 + 0.2 - 0.3 - 0.8), sig(0.8 - 1.2)]
    expected = [
        [sig(h0[0] - h0[1]), sig(-0.5 * h0[0] + 0.5 * h0[1])],
        [sig(h1[0] - h1[1]), sig(-0.5 * h1[0] + 0.5 * h1[1])],
    ]
    np.testing.assert_allclose(forward(weights, x), expected, rtol=0.0, atol=1e-15)


def test_known_tiny_unconstrained_network_with_bias() -> None:
    spec = NetworkSpec((2, 1), "unconstrained", bias=True)
    weights = spec.expand(np.array([2.0, -1.0, 0.5]))
    out = forward(weights, np.array([[1.0, 3.0]]))
    assert out.shape == (1, 1)
    assert out[0, 0] == pytest.approx(1.0 / (1.0 + math.exp(0.5)) - 0.5, abs=1e-15)


@pytest.mark.parametrize(
    "spec",
    [
        NetworkSpec((25, 8, 2), "symmetric"),
        NetworkSpec((24, 7, 6, 2), "symmetric"),
        NetworkSpec((25, 8, 2), "unconstrained", bias=True),
    ],
)
def test_forward_is_bit_identical_whatever_the_batch(spec: NetworkSpec) -> None:
    pop = 37
    weights = spec.expand(_random_genes(spec, pop) * 2.0)
    x = _inputs(pop, spec.layers[0])
    full = forward(weights, x)
    assert full.shape == (pop, spec.layers[-1])
    for p in range(pop):
        alone = forward(subset(weights, [p]), x[p : p + 1])
        assert np.array_equal(alone[0], full[p])
    perm = np.random.default_rng(9).permutation(pop)
    assert np.array_equal(forward(subset(weights, perm), x[perm]), full[perm])
    mask = np.arange(pop) % 3 == 0
    assert np.array_equal(forward(subset(weights, mask), x[mask]), full[mask])
    # Batch built from single-chromosome expansions, in reverse order.
    genes = spec.compress(weights)[::-1]
    assert np.array_equal(forward(spec.expand(genes), x[::-1]), full[::-1])


def test_forward_of_an_empty_active_set() -> None:
    spec = NetworkSpec((25, 8, 2), "symmetric")
    weights = subset(spec.expand(_random_genes(spec, 4)), np.zeros(4, dtype=bool))
    assert weights.population == 0
    assert forward(weights, np.zeros((0, 25))).shape == (0, 2)


def test_outputs_are_in_the_open_half_interval() -> None:
    spec = NetworkSpec((25, 8, 2), "unconstrained")
    out = forward(spec.expand(_random_genes(spec, 50) * 50.0), _inputs(50, 25))
    assert np.all(np.abs(out) <= 0.5)


# --- the compiled kernel against a numpy reference ---------------------------------------


def _reference_layer(w: np.ndarray, x: np.ndarray, b: np.ndarray | None, tanh) -> np.ndarray:
    """One layer in plain numpy, in the kernel's summation order: outer pairs from 0.0, the
    middle term for odd k, then the bias; then 0.5 * tanh(0.5 * z) with the given tanh."""
    k = w.shape[2]
    h = k // 2
    terms = w * x[:, None, :]
    pairs = terms[:, :, :h] + terms[:, :, : k - h - 1 : -1]
    z = np.zeros(w.shape[:2])
    for j in range(h):
        z += pairs[:, :, j]
    if k % 2:
        z += terms[:, :, h]
    if b is not None:
        z += b
    return 0.5 * tanh(0.5 * z)


def _libm_tanh(z: np.ndarray) -> np.ndarray:
    return np.array([math.tanh(v) for v in z.ravel()]).reshape(z.shape)


REFERENCE_SPECS = [
    NetworkSpec((25, 8, 2), "symmetric"),
    NetworkSpec((24, 7, 6, 2), "symmetric"),
    NetworkSpec((5, 3, 2), "symmetric"),
    NetworkSpec((1, 1, 2), "symmetric"),
    NetworkSpec((25, 8, 2), "unconstrained"),
    NetworkSpec((25, 8, 2), "unconstrained", bias=True),
    NetworkSpec((15, 9, 5, 1), "unconstrained", bias=True),
]


@pytest.mark.parametrize("spec", REFERENCE_SPECS)
def test_every_layer_matches_numpy(spec: NetworkSpec) -> None:
    """Each compiled layer, fed the same inputs, agrees with numpy (np.tanh) to 1e-15 relative
    (numpy's tanh may be a SIMD one, an ulp off libm's)."""
    pop = 300
    weights = spec.expand(_random_genes(spec, pop, seed=4) * 4.0)
    x = _inputs(pop, spec.layers[0], seed=5)
    for layer, w in enumerate(weights.matrices):
        b = None if weights.biases is None else weights.biases[layer]
        single = Weights((w,), None if b is None else (b,))
        out = forward(single, x)
        np.testing.assert_allclose(out, _reference_layer(w, x, b, np.tanh), rtol=1e-15, atol=0)
        x = out


@pytest.mark.parametrize("spec", REFERENCE_SPECS)
def test_forward_is_the_reference_with_libm_tanh_exactly(spec: NetworkSpec) -> None:
    """With the tanh of the math module (libm's, as numba's) the reference is bit-identical:
    the kernel repeats its operations in its order (no reassociation, no fused multiply-add)."""
    pop = 120
    weights = spec.expand(_random_genes(spec, pop, seed=6) * 4.0)
    x0 = _inputs(pop, spec.layers[0], seed=7)
    x = x0
    for layer, w in enumerate(weights.matrices):
        b = None if weights.biases is None else weights.biases[layer]
        x = _reference_layer(w, x, b, _libm_tanh)
    assert np.array_equal(forward(weights, x0), x)
    np.testing.assert_allclose(forward(weights, x0), x, rtol=0, atol=1e-15)


@pytest.mark.parametrize("n_out", [1, 3, 4, 5, 8, 9])
def test_every_neuron_of_a_wide_or_narrow_layer(n_out: int) -> None:
    """Neurons summed four at a time and the remainder one at a time agree with numpy alike."""
    spec = NetworkSpec((11, n_out), "unconstrained", bias=True)
    weights = spec.expand(_random_genes(spec, 17, seed=8))
    x = _inputs(17, 11, seed=9) - 0.5
    w, b = weights.matrices[0], weights.biases[0]
    assert np.array_equal(forward(weights, x), _reference_layer(w, x, b, _libm_tanh))
    for p in range(17):
        alone = forward(subset(weights, [p]), x[p : p + 1])
        assert np.array_equal(alone[0], forward(weights, x)[p])


def test_forward_accepts_non_contiguous_and_integer_inputs() -> None:
    spec = NetworkSpec((6, 4, 2), "symmetric")
    weights = spec.expand(_random_genes(spec, 5))
    x = _inputs(5, 12)[:, ::2]
    assert np.array_equal(forward(weights, x), forward(weights, np.ascontiguousarray(x)))
    ints = np.arange(30).reshape(5, 6) % 3
    assert np.array_equal(forward(weights, ints), forward(weights, ints.astype(float)))


def test_spec_errors_are_param_errors_naming_the_field() -> None:
    with pytest.raises(ParamError) as error:
        NetworkSpec((25, 2), "symmetric", bias=True)
    assert (error.value.name, error.value.related) == ("bias", ("kind",))
    assert "use kind unconstrained" in error.value.message
    with pytest.raises(ParamError) as error:
        NetworkSpec((25, 8, 0, 2))
    assert str(error.value) == "layers: every layer size must be >= 1 (got layers (25, 8, 0, 2))"
    with pytest.raises(ParamError, match=r"^kind: must be one of symmetric, unconstrained"):
        NetworkSpec((25, 2), "mirrored")  # type: ignore[arg-type]
