"""Feed-forward steering networks: the chromosome layout, its expansion and a batched forward pass.

A network has layers ``(inputs, hidden..., outputs)`` (the app uses ``(beams, 8, 2)``) and the odd
sigmoid ``sigma(x) = 1 / (1 + e^-x) - 0.5`` on every hidden and output neuron. Two kinds share
one interface:

* ``symmetric``: no biases; for every neuron with ``k`` inputs the weight on input ``k-1-j`` is
  minus the weight on input ``j`` and, for odd ``k``, the middle weight is 0. Mirroring the inputs
  (``x[:, ::-1]``) then negates every output, exactly (see :func:`forward`).
* ``unconstrained``: every weight free, biases optional.

Chromosome layout (a flat float vector, docs/method.md): layer by layer; within a layer neuron by
neuron, all weights going into one neuron consecutive, in input order.

* symmetric: each neuron with ``k`` inputs stores only its free half, ``h = k // 2`` genes
  ``g_0 .. g_{h-1}``, giving ``w[j] = g_j`` and ``w[k-1-j] = -g_j``.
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
    """The structure of a network: layer sizes, kind and whether it has biases.

    Invalid values raise ParamError (a ValueError) naming the field.
    """

    layers: tuple[int, ...]
    kind: Kind = "symmetric"
    bias: bool = False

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
        object.__setattr__(self, "layers", layers)
        object.__setattr__(self, "bias", bool(self.bias))
        if self.n_genes > MAX_GENES:
            raise ParamError(
                "layers", f"needs {self.n_genes} genes, more than {MAX_GENES} (got {layers!r})"
            )

    @property
    def shapes(self) -> tuple[tuple[int, int], ...]:
        """``(out, in)`` of every weight matrix."""
        return tuple(zip(self.layers[1:], self.layers[:-1]))

    def _genes_per_layer(self) -> tuple[tuple[int, int], ...]:
        """Per layer: (weight genes, bias genes)."""
        if self.kind == "symmetric":
            return tuple((out * (k // 2), 0) for out, k in self.shapes)
        return tuple((out * k, out if self.bias else 0) for out, k in self.shapes)

    @property
    def n_genes(self) -> int:
        """Chromosome length (25-8-2: 104 symmetric, 216 unconstrained without biases)."""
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
        for (out, k), (nw, nb) in zip(self.shapes, self._genes_per_layer()):
            block = g[:, at : at + nw]
            at += nw
            if self.kind == "symmetric":
                h = k // 2
                free = block.reshape(pop, out, h)
                w = np.zeros((pop, out, k))
                w[:, :, :h] = free
                w[:, :, k - h :] = -free[:, :, ::-1]
            else:
                w = block.reshape(pop, out, k).copy()
            mats.append(w)
            if nb:
                biases.append(g[:, at : at + nb].copy())
                at += nb
        return Weights(tuple(mats), tuple(biases) if self.bias else None)

    def compress(self, weights: Weights) -> np.ndarray:
        """The inverse of :meth:`expand`: :class:`Weights` -> chromosomes ``(P, n_genes)``.

        For a symmetric network only the free half ``w[:, :, :k // 2]`` of each matrix is read.
        """
        if weights.layers != self.layers:
            raise ValueError(f"weights have layers {weights.layers}, spec has {self.layers}")
        if (weights.biases is not None) != (self.kind == "unconstrained" and self.bias):
            raise ValueError("weights and spec disagree about biases")
        pop = weights.population
        parts: list[np.ndarray] = []
        for layer, w in enumerate(weights.matrices):
            k = w.shape[2]
            free = w[:, :, : k // 2] if self.kind == "symmetric" else w
            parts.append(free.reshape(pop, -1))
            if weights.biases is not None:
                parts.append(weights.biases[layer])
        return np.concatenate(parts, axis=1)


def subset(weights: Weights, idx: np.ndarray | list[int] | slice) -> Weights:
    """The weights of some individuals (integer indices, boolean mask or slice), as copies."""
    mats = tuple(m[idx] for m in weights.matrices)
    biases = None if weights.biases is None else tuple(b[idx] for b in weights.biases)
    return Weights(mats, biases)


def _layer(w: np.ndarray, x: np.ndarray, bias: np.ndarray, has_bias: bool, out: np.ndarray) -> None:
    """``out[p, i] = odd_sigmoid(z[p, i])`` of one layer, ``z`` summed in the fixed order below.

    ``z[p, i] = sum_j w[p, i, j] * x[p, j]``, the terms added pairwise from the outside in,
    ``(w_j x_j + w_{k-1-j} x_{k-1-j})`` for ``j = 0 .. k//2 - 1`` starting from 0.0, then the
    middle term for odd ``k``, then ``bias[p, i]`` when ``has_bias``. Every element is computed by
    the same sequence of scalar IEEE operations (no fastmath: no reassociation, no fused
    multiply-add), so the result for one individual never depends on the batch; for
    antisymmetric rows a mirrored input gives exactly ``-z``, and libm's tanh is odd.

    Four neurons are summed side by side (each in its own order): four independent chains of
    adds instead of one keep the FPU busy; the last ``out % 4`` neurons go one at a time.
    """
    pop, n_out, k = w.shape
    h = k // 2
    for p in range(pop):
        i = 0
        while i < n_out:
            if i + 4 <= n_out:
                z0 = z1 = z2 = z3 = 0.0
                for j in range(h):
                    a, b, m = x[p, j], x[p, k - 1 - j], k - 1 - j
                    z0 += w[p, i, j] * a + w[p, i, m] * b
                    z1 += w[p, i + 1, j] * a + w[p, i + 1, m] * b
                    z2 += w[p, i + 2, j] * a + w[p, i + 2, m] * b
                    z3 += w[p, i + 3, j] * a + w[p, i + 3, m] * b
                if k % 2:
                    c = x[p, h]
                    z0 += w[p, i, h] * c
                    z1 += w[p, i + 1, h] * c
                    z2 += w[p, i + 2, h] * c
                    z3 += w[p, i + 3, h] * c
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
                    z += w[p, i, j] * x[p, j] + w[p, i, k - 1 - j] * x[p, k - 1 - j]
                if k % 2:
                    z += w[p, i, h] * x[p, h]
                if has_bias:
                    z += bias[p, i]
                out[p, i] = 0.5 * math.tanh(0.5 * z)
                i += 1


@functools.cache
def _layer_kernel():
    """:func:`_layer` compiled by numba (``cache=True``, no fastmath), on first use: numba is
    imported only by processes that run a network, not by every command that reads a spec."""
    from numba import njit

    return njit(cache=True, error_model="numpy")(_layer)


_NO_BIAS = np.zeros((0, 0))


def forward(weights: Weights, inputs: np.ndarray) -> np.ndarray:
    """Run ``P`` networks on their own inputs ``(P, in)`` -> outputs ``(P, out)`` in [-0.5, 0.5].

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
    layer_kernel = _layer_kernel()
    for layer, w in enumerate(matrices):
        out = np.empty(w.shape[:2])
        if biases is None:
            layer_kernel(w, x, _NO_BIAS, False, out)
        else:
            layer_kernel(w, x, biases[layer], True, out)
        x = out
    return x
