"""Feed-forward steering networks: the chromosome layout, its expansion and a batched forward pass.

A network has layers ``(inputs, hidden..., outputs)`` (the app uses ``(beams, 8, 2)``) and the odd
sigmoid ``sigma(x) = 1 / (1 + e^-x) - 0.5`` on every hidden and output neuron. The last
``odd_inputs`` inputs (default 0) are *odd* inputs, such as a bearing, which negate under the
mirror; the first ``m = inputs - odd_inputs`` (the beams) are *mirrored* inputs, which the mirror
reverses: the mirror of ``x`` is ``(x[:m][::-1], -x[m:])`` (:func:`mirror_inputs`). Two kinds
share one interface:

* ``symmetric``: no biases; for every neuron the weights on its mirrored inputs are
  antisymmetric (with ``m`` of them, the weight on input ``m-1-j`` is minus the weight on input
  ``j`` and, for odd ``m``, the middle weight is 0); the weights on odd inputs are free. Mirroring
  the inputs then negates every output, exactly (see :func:`forward`). Only the first layer can
  have odd inputs; a hidden layer's ``m`` is its whole width.
* ``unconstrained``: every weight free, biases optional; odd inputs are just more inputs.

Chromosome layout (a flat float vector, docs/method.md): layer by layer; within a layer neuron by
neuron, all weights going into one neuron consecutive, in input order.

* symmetric: each neuron with ``m`` mirrored inputs stores only their free half, ``h = m // 2``
  genes ``g_0 .. g_{h-1}``, giving ``w[j] = g_j`` and ``w[m-1-j] = -g_j``, followed (first layer
  only) by its ``odd_inputs`` genes, the weights ``w[m], ..., w[k-1]`` of the odd inputs. With
  ``odd_inputs = 0`` every layer has ``m = k``: ``h = k // 2`` genes per neuron.
* unconstrained: each neuron stores its ``k`` weights; with ``bias=True`` the layer's ``out``
  biases follow the layer's ``out * k`` weights (neuron order), before the next layer.

Weights are always batched over a population ``P``: ``matrices[l]`` has shape ``(P, out, in)``
(``matrices[l][p, i, j]`` = weight from input ``j`` to neuron ``i`` of layer ``l``) and
``biases[l]`` shape ``(P, out)``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from operator import index
from typing import Literal

import numpy as np

from symnav.tracks.infra.jit import kernel
from symnav.tracks.model import ParamError

MAX_LAYER = 1024  # [neurons] bound of one layer's size
MAX_LAYERS = 10  # bound of the number of layers, inputs and outputs included
MAX_GENES = 1_000_000  # bound of the chromosome length

Kind = Literal["symmetric", "unconstrained"]
KINDS: tuple[str, ...] = ("symmetric", "unconstrained")
DEFAULT_HIDDEN: tuple[int, ...] = (8,)  # hidden layer sizes of the paper's network


def odd_sigmoid(x: np.ndarray | float) -> np.ndarray:
    """``1 / (1 + exp(-x)) - 0.5``, computed as ``0.5 * tanh(x / 2)``.

    The two are the same function; the tanh form never overflows, has no cancellation near 0
    and is exactly odd in floating point (``odd_sigmoid(-x) == -odd_sigmoid(x)``). This is
    numpy's tanh; :func:`forward` applies the same formula compiled, with libm's tanh, which can
    be an ulp away from numpy's (numpy uses SIMD tanh on some CPUs).
    """
    return 0.5 * np.tanh(0.5 * np.asarray(x, dtype=np.float64))


@dataclass(frozen=True, eq=False)
class Weights:
    """Per-layer weights of a population of ``P`` networks.

    ``matrices[l]``: ``(P, out_l, in_l)``; ``biases``: ``None`` or one ``(P, out_l)`` per layer.
    """

    matrices: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...] | None = None

    def __post_init__(self) -> None:
        mats = tuple(np.ascontiguousarray(m, dtype=np.float64) for m in self.matrices)
        if not mats or any(m.ndim != 3 for m in mats):
            raise ValueError("matrices must be a non-empty sequence of (P, out, in) arrays")
        pop = mats[0].shape[0]
        for prev, m in zip(mats, mats[1:]):
            if m.shape[0] != pop or m.shape[2] != prev.shape[1]:
                raise ValueError(f"layer shapes do not chain: {prev.shape} then {m.shape}")
        object.__setattr__(self, "matrices", mats)
        if self.biases is not None:
            bs = tuple(np.ascontiguousarray(b, dtype=np.float64) for b in self.biases)
            if len(bs) != len(mats) or any(b.shape != m.shape[:2] for b, m in zip(bs, mats)):
                raise ValueError("biases must be one (P, out) array per layer")
            object.__setattr__(self, "biases", bs)

    @property
    def population(self) -> int:
        """Number of networks ``P``."""
        return self.matrices[0].shape[0]

    @property
    def layers(self) -> tuple[int, ...]:
        """Layer sizes ``(inputs, ..., outputs)``."""
        return (self.matrices[0].shape[2],) + tuple(m.shape[1] for m in self.matrices)


@dataclass(frozen=True)
class NetworkSpec:
    """The structure of a network: layer sizes, kind, whether it has biases, and how many of the
    last inputs are odd inputs (negated by the mirror, see the module docstring).

    Invalid values raise ParamError (a ValueError) naming the field.
    """

    layers: tuple[int, ...]
    kind: Kind = "symmetric"
    bias: bool = False
    odd_inputs: int = 0

    def __post_init__(self) -> None:
        try:
            layers = tuple(index(n) for n in self.layers)
        except TypeError:
            raise ParamError("layers", f"must be integers (got {self.layers!r})") from None
        if len(layers) < 2:
            raise ParamError("layers", f"must be >= 2 sizes, inputs to outputs (got {layers!r})")
        if any(n < 1 for n in layers):
            raise ParamError("layers", f"every layer size must be >= 1 (got layers {layers!r})")
        if len(layers) > MAX_LAYERS:
            raise ParamError("layers", f"must be <= {MAX_LAYERS} sizes (got {len(layers)})")
        if any(n > MAX_LAYER for n in layers):
            raise ParamError(
                "layers", f"every layer size must be <= {MAX_LAYER} (got layers {layers!r})"
            )
        if self.kind not in KINDS:
            raise ParamError("kind", f"must be one of {', '.join(KINDS)} (got {self.kind!r})")
        if not isinstance(self.bias, (bool, np.bool_)):
            raise ParamError("bias", f"must be true or false (got {self.bias!r})")
        if self.kind == "symmetric" and self.bias:
            raise ParamError(
                "bias",
                "a symmetric network has no biases (a bias breaks oddness); use kind "
                "unconstrained (got true)",
                related=("kind",),
            )
        odd = self.odd_inputs
        if isinstance(odd, (bool, np.bool_)) or not isinstance(odd, (int, np.integer)):
            raise ParamError("odd_inputs", f"must be a whole number (got {odd!r})")
        if not 0 <= odd < layers[0]:
            raise ParamError(
                "odd_inputs",
                f"must be >= 0 and < the {layers[0]} inputs, so that at least one mirrored "
                f"input remains (got {odd!r})",
                related=("layers",),
            )
        object.__setattr__(self, "layers", layers)
        object.__setattr__(self, "bias", bool(self.bias))
        object.__setattr__(self, "odd_inputs", int(odd))
        if self.n_genes > MAX_GENES:
            raise ParamError(
                "layers", f"needs {self.n_genes} genes, more than {MAX_GENES} (got {layers!r})"
            )

    @property
    def shapes(self) -> tuple[tuple[int, int], ...]:
        """``(out, in)`` of every weight matrix."""
        return tuple(zip(self.layers[1:], self.layers[:-1]))

    @property
    def mirrored_inputs(self) -> int:
        """``m``: the first-layer inputs that the mirror reverses (all but the odd inputs)."""
        return self.layers[0] - self.odd_inputs

    def _odd_per_layer(self) -> tuple[int, ...]:
        """Per layer: its odd inputs (``odd_inputs`` for the first layer, 0 for the others)."""
        return (self.odd_inputs,) + (0,) * (len(self.layers) - 2)

    def _genes_per_layer(self) -> tuple[tuple[int, int], ...]:
        """Per layer: (weight genes, bias genes)."""
        if self.kind == "symmetric":
            return tuple(
                (out * ((k - odd) // 2 + odd), 0)
                for (out, k), odd in zip(self.shapes, self._odd_per_layer())
            )
        return tuple((out * k, out if self.bias else 0) for out, k in self.shapes)

    @property
    def n_genes(self) -> int:
        """Chromosome length (25-8-2: 104 symmetric, 216 unconstrained without biases).

        A symmetric neuron with ``m`` mirrored and ``o`` odd inputs has ``m // 2 + o`` genes
        (26-8-2 with one odd input: 8 * (12 + 1) + 2 * 4 = 112); an unconstrained one ``k``.
        """
        return sum(w + b for w, b in self._genes_per_layer())

    def expand(self, genes: np.ndarray) -> Weights:
        """Chromosomes ``(P, n_genes)`` -> :class:`Weights`; a single ``(n_genes,)`` gives P = 1."""
        g = np.asarray(genes, dtype=np.float64)
        if g.ndim == 1:
            g = g[None, :]
        if g.ndim != 2 or g.shape[1] != self.n_genes:
            raise ValueError(f"genes must have shape (P, {self.n_genes}), got {np.shape(genes)}")
        pop = g.shape[0]
        mats: list[np.ndarray] = []
        biases: list[np.ndarray] = []
        at = 0
        layers = zip(self.shapes, self._genes_per_layer(), self._odd_per_layer())
        for (out, k), (nw, nb), odd in layers:
            block = g[:, at : at + nw]
            at += nw
            if self.kind == "symmetric":
                m = k - odd
                h = m // 2
                free = block.reshape(pop, out, h + odd)
                w = np.zeros((pop, out, k))
                w[:, :, :h] = free[:, :, :h]
                w[:, :, m - h : m] = -free[:, :, :h][:, :, ::-1]
                w[:, :, m:] = free[:, :, h:]
            else:
                w = block.reshape(pop, out, k).copy()
            mats.append(w)
            if nb:
                biases.append(g[:, at : at + nb].copy())
                at += nb
        return Weights(tuple(mats), tuple(biases) if self.bias else None)

    def compress(self, weights: Weights) -> np.ndarray:
        """The inverse of :meth:`expand`: :class:`Weights` -> chromosomes ``(P, n_genes)``.

        For a symmetric network only the free weights are read: the half ``w[:, :, :m // 2]`` of
        the ``m`` mirrored inputs and the weights ``w[:, :, m:]`` of the odd inputs.
        """
        if weights.layers != self.layers:
            raise ValueError(f"weights have layers {weights.layers}, spec has {self.layers}")
        if (weights.biases is not None) != (self.kind == "unconstrained" and self.bias):
            raise ValueError("weights and spec disagree about biases")
        pop = weights.population
        parts: list[np.ndarray] = []
        for layer, (w, odd) in enumerate(zip(weights.matrices, self._odd_per_layer())):
            if self.kind == "symmetric":
                m = w.shape[2] - odd
                free = np.concatenate((w[:, :, : m // 2], w[:, :, m:]), axis=2)
            else:
                free = w
            parts.append(free.reshape(pop, -1))
            if weights.biases is not None:
                parts.append(weights.biases[layer])
        return np.concatenate(parts, axis=1)


def subset(weights: Weights, idx: np.ndarray | list[int] | slice) -> Weights:
    """The weights of some individuals (integer indices, boolean mask or slice), as copies."""
    mats = tuple(m[idx] for m in weights.matrices)
    biases = None if weights.biases is None else tuple(b[idx] for b in weights.biases)
    return Weights(mats, biases)


def mirror_inputs(spec: NetworkSpec, x: np.ndarray) -> np.ndarray:
    """The mirror image of input rows ``x`` (``(..., layers[0])``): ``(x[:m][::-1], -x[m:])``.

    The ``m = layers[0] - odd_inputs`` mirrored inputs (the beams) are reversed and the odd inputs
    negated, as a left-right mirrored world would give; a symmetric network's outputs on the
    mirror are exactly minus its outputs on ``x`` (:func:`forward`). Returns a new array.
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim < 1 or x.shape[-1] != spec.layers[0]:
        raise ValueError(f"inputs must have {spec.layers[0]} columns, got shape {x.shape}")
    m = spec.mirrored_inputs
    return np.concatenate((x[..., :m][..., ::-1], -x[..., m:]), axis=-1)


def _layer(
    w: np.ndarray, x: np.ndarray, bias: np.ndarray, has_bias: bool, m: int, out: np.ndarray
) -> None:
    """``out[p, i] = odd_sigmoid(z[p, i])`` of one layer, ``z`` summed in the fixed order below.

    ``z[p, i] = sum_j w[p, i, j] * x[p, j]``, the first ``m`` (mirrored) terms added pairwise
    from the outside in, ``(w_j x_j + w_{m-1-j} x_{m-1-j})`` for ``j = 0 .. m//2 - 1`` starting
    from 0.0, then the middle term ``j = m//2`` for odd ``m``, then the odd inputs' terms
    ``j = m .. k-1`` in order, then ``bias[p, i]`` when ``has_bias``. With ``m == k`` (no odd
    inputs) the pairs run over all inputs. Every element is computed by the same sequence of
    scalar IEEE operations (no fastmath: no reassociation, no fused multiply-add), so the result
    for one individual never depends on the batch; for rows antisymmetric over the first ``m``
    inputs, mirrored inputs (:func:`mirror_inputs`) give exactly ``-z`` (each pair, the middle
    and each odd term negates), and libm's tanh is odd.

    Four neurons are summed side by side (each in its own order): four independent chains of
    adds instead of one keep the FPU busy; the last ``out % 4`` neurons go one at a time.
    """
    pop, n_out, k = w.shape
    h = m // 2
    for p in range(pop):
        i = 0
        while i < n_out:
            if i + 4 <= n_out:
                z0 = z1 = z2 = z3 = 0.0
                for j in range(h):
                    a, b, r = x[p, j], x[p, m - 1 - j], m - 1 - j
                    z0 += w[p, i, j] * a + w[p, i, r] * b
                    z1 += w[p, i + 1, j] * a + w[p, i + 1, r] * b
                    z2 += w[p, i + 2, j] * a + w[p, i + 2, r] * b
                    z3 += w[p, i + 3, j] * a + w[p, i + 3, r] * b
                if m % 2:
                    c = x[p, h]
                    z0 += w[p, i, h] * c
                    z1 += w[p, i + 1, h] * c
                    z2 += w[p, i + 2, h] * c
                    z3 += w[p, i + 3, h] * c
                for j in range(m, k):
                    c = x[p, j]
                    z0 += w[p, i, j] * c
                    z1 += w[p, i + 1, j] * c
                    z2 += w[p, i + 2, j] * c
                    z3 += w[p, i + 3, j] * c
                if has_bias:
                    z0 += bias[p, i]
                    z1 += bias[p, i + 1]
                    z2 += bias[p, i + 2]
                    z3 += bias[p, i + 3]
                out[p, i] = 0.5 * math.tanh(0.5 * z0)
                out[p, i + 1] = 0.5 * math.tanh(0.5 * z1)
                out[p, i + 2] = 0.5 * math.tanh(0.5 * z2)
                out[p, i + 3] = 0.5 * math.tanh(0.5 * z3)
                i += 4
            else:
                z = 0.0
                for j in range(h):
                    z += w[p, i, j] * x[p, j] + w[p, i, m - 1 - j] * x[p, m - 1 - j]
                if m % 2:
                    z += w[p, i, h] * x[p, h]
                for j in range(m, k):
                    z += w[p, i, j] * x[p, j]
                if has_bias:
                    z += bias[p, i]
                out[p, i] = 0.5 * math.tanh(0.5 * z)
                i += 1


@functools.cache
def _layer_kernel():
    """:func:`_layer` compiled by numba (``cache=True``, no fastmath), on first use: numba is
    imported only by processes that run a network, not by every command that reads a spec."""
    return kernel(_layer, error_model="numpy")


_NO_BIAS = np.zeros((0, 0))


def forward(weights: Weights, inputs: np.ndarray, *, odd_inputs: int = 0) -> np.ndarray:
    """Run ``P`` networks on their own inputs ``(P, in)`` -> outputs ``(P, out)`` in [-0.5, 0.5].

    ``odd_inputs`` (the spec's :attr:`NetworkSpec.odd_inputs`, 0 to ``in - 1``) is how many of the
    last inputs are odd: the first layer pairs only its ``in - odd_inputs`` mirrored inputs, so a
    symmetric network gives exactly ``-forward(w, x)`` on ``mirror_inputs(spec, x)``; hidden
    layers pair all their inputs. With 0 every layer pairs all its inputs.

    One compiled call per layer (:func:`_layer_kernel`), whatever ``P`` (0 and 1 included), so
    individual ``p``'s output is bit-identical whatever the batch it is evaluated in (size, other
    members, order): a fixed scalar summation order, no BLAS. The activation is libm's tanh,
    which may differ from numpy's :func:`odd_sigmoid` (SIMD on some CPUs) by an ulp.
    """
    x = np.ascontiguousarray(inputs, dtype=np.float64)
    matrices, biases = weights.matrices, weights.biases
    if x.shape != (matrices[0].shape[0], matrices[0].shape[2]):
        raise ValueError(
            f"inputs must have shape ({weights.population}, {weights.layers[0]}), got {x.shape}"
        )
    n_in = weights.layers[0]
    whole = not isinstance(odd_inputs, (bool, np.bool_)) and hasattr(odd_inputs, "__index__")
    if not (whole and 0 <= index(odd_inputs) < n_in):
        raise ValueError(f"odd_inputs must be a whole number in [0, {n_in}), got {odd_inputs!r}")
    m = n_in - index(odd_inputs)
    layer_kernel = _layer_kernel()
    for layer, w in enumerate(matrices):
        out = np.empty(w.shape[:2])
        if biases is None:
            layer_kernel(w, x, _NO_BIAS, False, m, out)
        else:
            layer_kernel(w, x, biases[layer], True, m, out)
        x = out
        m = w.shape[1]
    return x
