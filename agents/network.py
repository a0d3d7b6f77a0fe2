"""Feed-forward steering networks: the chromosome layout, its expansion and a batched forward pass.

A network has layers ``(inputs, hidden..., outputs)`` (the app uses ``(beams, 8, 2)``) and the odd
sigmoid ``sigma(x) = 1 / (1 + e^-x) - 0.5`` on every hidden and output neuron. Two kinds share
one interface:

* ``symmetric``: no biases; for every neuron with ``k`` inputs the weight on input ``k-1-j`` is
  minus the weight on input ``j`` and, for odd ``k``, the middle weight is 0. Mirroring the inputs
  (``x[:, ::-1]``) then negates every output, exactly (see :func:`forward`).
* ``unconstrained``: every weight free, biases optional.

Chromosome layout (a flat float vector, METHOD.md): layer by layer; within a layer neuron by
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

from dataclasses import dataclass
from operator import index
from typing import Literal

import numpy as np

Kind = Literal["symmetric", "unconstrained"]
KINDS: tuple[str, ...] = ("symmetric", "unconstrained")


def odd_sigmoid(x: np.ndarray | float) -> np.ndarray:
    """``1 / (1 + exp(-x)) - 0.5``, computed as ``0.5 * tanh(x / 2)``.

    The two are the same function; the tanh form never overflows, has no cancellation near 0
    and is exactly odd in floating point (``odd_sigmoid(-x) == -odd_sigmoid(x)``).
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
    """The structure of a network: layer sizes, kind and whether it has biases."""

    layers: tuple[int, ...]
    kind: Kind = "symmetric"
    bias: bool = False

    def __post_init__(self) -> None:
        try:
            layers = tuple(index(n) for n in self.layers)
        except TypeError:
            raise ValueError(f"layers must be integers, got {self.layers!r}") from None
        if len(layers) < 2 or any(n < 1 for n in layers):
            raise ValueError(f"layers must be >= 2 sizes, each >= 1, got {layers!r}")
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")
        if not isinstance(self.bias, (bool, np.bool_)):
            raise ValueError(f"bias must be a boolean, got {self.bias!r}")
        if self.kind == "symmetric" and self.bias:
            raise ValueError("bias: a symmetric network has no biases (a bias breaks oddness)")
        object.__setattr__(self, "layers", layers)
        object.__setattr__(self, "bias", bool(self.bias))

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


def _layer_sum(w: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``z[p, i] = sum_j w[p, i, j] * x[p, j]`` with a fixed, mirror-symmetric summation order.

    Terms are added pairwise from the outside in, ``(w_j x_j + w_{k-1-j} x_{k-1-j})`` for
    ``j = 0 .. k//2 - 1``, then the middle term for odd ``k``. Every element is computed by the
    same sequence of scalar IEEE operations, so the result for one individual never depends on the
    batch; and for antisymmetric rows a mirrored input gives exactly ``-z``.
    """
    k = w.shape[2]
    h = k // 2
    terms = w * x[:, None, :]  # (P, out, k): every product at once
    pairs = terms[:, :, :h] + terms[:, :, : k - h - 1 : -1]  # outer pairs, (P, out, h)
    z = np.zeros(w.shape[:2])
    for j in range(h):  # a fixed order of element-wise adds (no reduction, no BLAS)
        z += pairs[:, :, j]
    if k % 2:
        z += terms[:, :, h]
    return z


def forward(weights: Weights, inputs: np.ndarray) -> np.ndarray:
    """Run ``P`` networks on their own inputs ``(P, in)`` -> outputs ``(P, out)`` in (-0.5, 0.5).

    Individual ``p``'s output is bit-identical whatever the batch it is evaluated in (size, other
    members, order): only element-wise operations are used, no BLAS.
    """
    x = np.asarray(inputs, dtype=np.float64)
    if x.ndim != 2 or x.shape != (weights.population, weights.layers[0]):
        raise ValueError(
            f"inputs must have shape ({weights.population}, {weights.layers[0]}), got {x.shape}"
        )
    for layer, w in enumerate(weights.matrices):
        z = _layer_sum(w, x)
        if weights.biases is not None:
            z += weights.biases[layer]
        x = odd_sigmoid(z)
    return x
