"""checkpoint.npz and checkpoint.yaml: the run after a generation (population, fitness, the
leaders of every generation, the optimiser's state), written atomically without pickle and read
back with every array checked."""

from __future__ import annotations

import dataclasses
import io
import math
import os
import re
import tokenize
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from symnav.agents.ga import best_index
from symnav.agents.seeding import noise_seed
from symnav.app.runs.run_folder import CHECKPOINT, CHECKPOINT_META, RunFileError
from symnav.tracks.infra import signals
from symnav.tracks.infra.atomic_file import write_bytes_atomic, write_text_atomic
from symnav.tracks.infra.located_yaml import shown
from symnav.tracks.infra.source_file import read_bytes
from symnav.tracks.infra.typed_reader import TypedReader

MAX_CHECKPOINT_BYTES = 2 * 2**30
MAX_ENTROPY_DIGITS = 4000  # the decimal digits of a seed_entropy (a SeedSequence's: 39)


@dataclass(frozen=True)
class Leaders:
    """The best individual of every generation so far (row g-1 = generation g)."""

    genes: np.ndarray
    fitness: np.ndarray
    individual: np.ndarray

    @property
    def best_generation(self) -> int:
        return best_index(self.fitness) + 1 if len(self.fitness) else 0

    @property
    def best_fitness(self) -> float:
        return float(self.fitness[self.best_generation - 1]) if len(self.fitness) else -np.inf

    def append(self, genes: np.ndarray, fitness: float, individual: int) -> Leaders:
        return Leaders(
            np.vstack([self.genes, genes[None, :]]),
            np.append(self.fitness, fitness),
            np.append(self.individual, individual),
        )

    def every(self, k: int, seed: int) -> list[tuple[int, np.ndarray, np.random.SeedSequence]]:
        """(generation, genes, its training noise) for generation 1 and every k-th, and the last."""
        last = len(self.fitness)
        picks = sorted({1, last, *range(k, last + 1, k)} - {0})
        return [
            (
                g,
                self.genes[g - 1],
                noise_seed(seed, g, int(self.individual[g - 1])),
            )
            for g in picks
        ]


@dataclass(frozen=True)
class Checkpoint:
    """The run after evaluating `generation`: that population and its fitness, plus the
    leaders of every generation so far (for best.yaml and progress videos).

    `config_text` (the run's resolved config.yaml) and `track_sha256` (of the track it
    trains on) are None in checkpoints written before they were kept. `optimizer` holds the
    optimiser's state beside the population (agents/optimizer.py: none for the GA, pycma's
    for CMA-ES), stored as the arrays `optimizer.NAME`."""

    generation: int
    population: np.ndarray  # (population, genes)
    fitness: np.ndarray  # (population,) [px^2/tick]
    leaders: Leaders
    seed_entropy: int
    config_text: str | None = None
    track_sha256: str | None = None
    optimizer: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)


_CHECKPOINT_ARRAYS = (
    "generation",
    "population",
    "fitness",
    "leader_genes",
    "leader_fitness",
    "leader_individual",
    "seed_entropy",
)


_CHECKPOINT_OPTIONAL = ("config_text", "track_sha256")


OPTIMIZER_PREFIX = "optimizer."
"""Checkpoint arrays named `optimizer.NAME` are the optimiser's state array NAME."""


MAX_OPTIMIZER_ARRAYS = 100


def kept_clause(generation: int) -> str | None:
    """What a hard stop keeps of a run whose last checkpoint is of `generation` (0: none), as
    `signals.keeping` takes it."""
    return f"the checkpoint of generation {generation} is kept" if generation else None


def write_checkpoint(folder: Path, cp: Checkpoint, provenance: dict | None = None) -> None:
    """checkpoint.npz holds everything (one atomic write); checkpoint.yaml mirrors it for
    people, with the run's `provenance` when given. From then on a hard stop's line names
    this checkpoint (`signals.keeping`)."""
    arrays = {
        "generation": np.int64(cp.generation),
        "population": cp.population,
        "fitness": cp.fitness,
        "leader_genes": cp.leaders.genes,
        "leader_fitness": cp.leaders.fitness,
        "leader_individual": cp.leaders.individual,
        "seed_entropy": np.str_(str(cp.seed_entropy)),
    }
    for name in _CHECKPOINT_OPTIONAL:
        if getattr(cp, name) is not None:
            arrays[name] = np.str_(getattr(cp, name))
    for name, value in cp.optimizer.items():
        arrays[OPTIMIZER_PREFIX + name] = value
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    write_bytes_atomic(folder / CHECKPOINT, buffer.getvalue())
    signals.keeping(kept_clause(cp.generation))  # at once: a hard stop may come next
    meta = {
        "generation": cp.generation,
        "best_generation": cp.leaders.best_generation,
        "best_fitness": cp.leaders.best_fitness,
        "rng": {
            "kind": "numpy SeedSequence",
            "entropy": int(cp.seed_entropy),
            "note": "generation g draws from SeedSequence(entropy, spawn_key=(0, g)) for the "
            "optimiser (GA or CMA-ES) and (1, g, i) for individual i's sensor noise, so this "
            "is the whole RNG state",
        },
        "arrays": f"checkpoint.npz: {', '.join(arrays)}",
    }
    if provenance is not None:
        meta["provenance"] = provenance
    write_text_atomic(folder / CHECKPOINT_META, yaml.safe_dump(meta, sort_keys=False))


# What np.load and zipfile raise for a damaged archive: a truncated or flipped file fails
# the zip structure or a CRC (BadZipFile, EOFError), a flipped compression or version field
# (NotImplementedError, zlib.error, OSError), an encryption flag (RuntimeError) or an .npy
# header (ValueError; tokenize.TokenError from numpy's header parser).
_DAMAGED = (
    zipfile.BadZipFile,
    zipfile.LargeZipFile,
    EOFError,
    ValueError,
    OSError,
    zlib.error,
    KeyError,
    NotImplementedError,
    RuntimeError,
    tokenize.TokenError,
    IndexError,  # a header whose descr is an empty tuple
    OverflowError,  # a shape whose element count overflows (2**64 x 0)
)


def _load_arrays(raw: bytes, source: str) -> dict[str, np.ndarray]:
    """Every array of the .npz archive `raw`; RunFileError `damaged (...)` when it is not one."""

    def damaged(reason: str) -> RunFileError:
        return RunFileError(source, 0, 0, (), f"damaged ({reason})")

    if not raw:
        raise damaged("the file is empty")
    if not raw.startswith(b"PK\x03\x04"):
        raise damaged(f"not a .npz archive; it begins {shown(raw[:8])}")
    arrays: dict[str, np.ndarray] = {}
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as data:
            infos = data.zip.infolist()
            total = 0
            seen: set[str] = set()
            for info in infos:
                name = info.filename.removesuffix(".npy")
                if name == info.filename:
                    raise damaged(f"{info.filename!r} is not an array")
                if name in seen:  # numpy would silently take the last of them
                    raise damaged(f"two arrays named {name!r}")
                seen.add(name)
                total += _declared_size(data.zip, info, damaged)
                if total > MAX_CHECKPOINT_BYTES:
                    raise damaged(f"its arrays claim more than {MAX_CHECKPOINT_BYTES} bytes")
            for info in infos:
                arrays[info.filename.removesuffix(".npy")] = data[info.filename]
    except RunFileError:
        raise
    except _DAMAGED as exc:
        reason = str(exc).splitlines()[0] if str(exc) else "the data ends early"
        raise damaged(f"{type(exc).__name__}: {reason[:200]}") from None
    return arrays


def _declared_size(zf: zipfile.ZipFile, info: zipfile.ZipInfo, damaged) -> int:
    """The bytes of the array in member `info` as its .npy header says, checked before it is
    allocated: no object arrays, no more data than the member holds."""
    with zf.open(info) as fh:
        version = np.lib.format.read_magic(fh)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(fh)
        elif version == (2, 0):
            shape, _, dtype = np.lib.format.read_array_header_2_0(fh)
        else:
            raise damaged(f"{info.filename}: unsupported .npy version {version}")
    if dtype.hasobject:
        raise damaged(f"{info.filename} holds Python objects, which are never loaded")
    size = math.prod(shape) * dtype.itemsize
    if size > info.file_size:
        raise damaged(f"{info.filename} claims {size} bytes of data but holds {info.file_size}")
    return size


def read_checkpoint(folder: str | os.PathLike) -> Checkpoint:
    """Read `folder`/checkpoint.npz, every array checked; RunFileError when it is damaged or
    its arrays are not what training writes.

    It holds generation (>= 1), population (P, G) finite, fitness (P,), leader_genes
    (generation, G) finite, leader_fitness (generation,), leader_individual (generation,)
    in [0, P) and seed_entropy (a decimal string); config_text and track_sha256 when the
    checkpoint was written with them (else None).
    """
    path = Path(folder) / CHECKPOINT
    source = str(path)
    arrays = _load_arrays(read_bytes(path, MAX_CHECKPOINT_BYTES, RunFileError), source)
    r = TypedReader(lambda path, message: RunFileError(source, 0, 0, path, message))

    def fail(name: str, message: str) -> RunFileError:
        return r.fail((name,), message)

    optimizer = _optimizer_state(arrays, source, r)

    def array(name: str, kinds: str, shape: tuple[int | None, ...], what: str) -> np.ndarray:
        value = arrays[name]
        fits = value.ndim == len(shape) and all(
            want is None or got == want for got, want in zip(value.shape, shape)
        )
        if value.dtype.kind not in kinds or not fits:
            raise fail(name, f"expected {what} (got shape {value.shape} of {value.dtype})")
        return value

    generation = int(array("generation", "iu", (), "a whole number"))
    generation = r.whole(("generation",), generation, minimum=1)
    population = array("population", "f", (None, None), "a 2-D array of floats (P, G)")
    size, n_genes = population.shape
    if size < 1 or n_genes < 1:
        raise fail("population", f"expected at least 1 x 1 genes (got {size} x {n_genes})")
    if not np.isfinite(population).all():
        raise fail("population", f"expected finite genes (got {_first_bad(population)})")
    fitness = array("fitness", "f", (size,), f"({size},) floats, one per individual of population")
    if not np.isfinite(fitness).all():  # (a car's fitness is distance^2 / ticks: finite)
        raise fail("fitness", f"expected finite numbers (got {_first_bad(fitness)})")
    per = f"one a generation (generation is {generation})"
    shape = f"({generation}, {n_genes}) floats, {per}, of population's {n_genes} genes"
    genes = array("leader_genes", "f", (generation, n_genes), shape)
    if not np.isfinite(genes).all():
        raise fail("leader_genes", f"expected finite genes (got {_first_bad(genes)})")
    leader_fitness = array("leader_fitness", "f", (generation,), f"({generation},) floats, {per}")
    if not np.isfinite(leader_fitness).all():
        raise fail("leader_fitness", f"expected finite numbers (got {_first_bad(leader_fitness)})")
    individual = array(
        "leader_individual", "iu", (generation,), f"({generation},) whole numbers, {per}"
    )
    outside = (individual < 0) | (individual >= size)
    if outside.any():
        k = int(np.argmax(outside))
        raise fail(
            "leader_individual",
            f"must be in [0, {size}), an individual of the population "
            f"(got {int(individual[k])} at {k})",
        )
    return Checkpoint(
        generation=generation,
        population=population.astype(np.float64, copy=False),
        fitness=fitness.astype(np.float64, copy=False),
        leaders=Leaders(
            genes.astype(np.float64, copy=False),
            leader_fitness.astype(np.float64, copy=False),
            individual.astype(np.int64, copy=False),
        ),
        seed_entropy=_seed_entropy(array("seed_entropy", "U", (), "a string"), r),
        config_text=_optional_text(arrays, "config_text", r),
        track_sha256=_track_sha256(arrays, r),
        optimizer=optimizer,
    )


def _first_bad(values: np.ndarray) -> str:
    """'nan at [i, j]': the first non-finite entry of `values`."""
    index = np.unravel_index(int(np.argmax(~np.isfinite(values))), values.shape)
    return f"{float(values[index])!r} at [{', '.join(str(int(i)) for i in index)}]"


def _optimizer_state(
    arrays: dict[str, np.ndarray], source: str, r: TypedReader
) -> dict[str, np.ndarray]:
    """The optimiser's state arrays (`optimizer.NAME`) by NAME; RunFileError for an unknown
    array, too many optimiser arrays or a missing array training writes."""
    optimizer = {}
    for name in arrays:
        if name.startswith(OPTIMIZER_PREFIX) and len(name) > len(OPTIMIZER_PREFIX):
            if arrays[name].dtype.kind not in "biuf":
                raise r.fail((name,), f"expected numbers (got {arrays[name].dtype})")
            optimizer[name[len(OPTIMIZER_PREFIX) :]] = arrays[name]
        elif name not in (*_CHECKPOINT_ARRAYS, *_CHECKPOINT_OPTIONAL):
            known = ", ".join((*_CHECKPOINT_ARRAYS, *_CHECKPOINT_OPTIONAL, "optimizer.NAME"))
            raise RunFileError(source, 0, 0, (), f"unknown array {name!r} (known: {known})")
    if len(optimizer) > MAX_OPTIMIZER_ARRAYS:
        many = f"more than {MAX_OPTIMIZER_ARRAYS} optimizer arrays ({len(optimizer)})"
        raise RunFileError(source, 0, 0, (), many)
    for name in _CHECKPOINT_ARRAYS:
        if name not in arrays:
            raise RunFileError(source, 0, 0, (), f"damaged (no {name} array)")
    return optimizer


def _text_of(value: np.ndarray, name: str, r: TypedReader) -> str:
    """The string in a 0-d text array; numpy raises SystemError for a code point above
    U+10FFFF, which only a damaged file holds."""
    try:
        return str(value.item())
    except (SystemError, ValueError, UnicodeError):
        raise r.fail((name,), "damaged: not a valid string") from None


def _seed_entropy(value: np.ndarray, r: TypedReader) -> int:
    text = _text_of(value, "seed_entropy", r)
    return r.whole_cell(("seed_entropy",), text, minimum=0, max_digits=MAX_ENTROPY_DIGITS)


def _optional_text(arrays: dict[str, np.ndarray], name: str, r: TypedReader) -> str | None:
    value = arrays.get(name)
    if value is None:
        return None
    if value.dtype.kind != "U" or value.ndim != 0:
        raise r.fail((name,), f"expected a string (got shape {value.shape} of {value.dtype})")
    return _text_of(value, name, r)


def _track_sha256(arrays: dict[str, np.ndarray], r: TypedReader) -> str | None:
    text = _optional_text(arrays, "track_sha256", r)
    if text is not None and not re.fullmatch(r"[0-9a-f]{64}", text):
        raise r.fail(("track_sha256",), f"expected 64 hexadecimal digits (got {shown(text)})")
    return text


def check_checkpoint(
    cp: Checkpoint, population: int, n_genes: int, path: str | os.PathLike
) -> None:
    """RunFileError (about the checkpoint file `path`) when its population is not
    `population` x `n_genes`, the size the run's config.yaml needs now."""
    size, genes = cp.population.shape
    if (size, genes) == (population, n_genes):
        return
    changed = []
    if size != population:
        changed.append("ga.population")
    if genes != n_genes:
        changed.append("the network (sensor.beams or network.*)")
    raise RunFileError(
        str(path),
        0,
        0,
        (),
        f"holds a population of {size} x {genes} genes; config.yaml needs {population} x "
        f"{n_genes} ({' and '.join(changed)} changed since the run began)",
    )
