"""The files of a run folder: config.yaml, history.csv, best.yaml and the checkpoint.

Every file is written atomically, so a crash or Ctrl-C never leaves one half-written.
The checkpoint is `checkpoint.npz` (arrays) plus `checkpoint.yaml` (scalars), no pickle.

Every file is read back as input like any other: a file that is damaged, edited by hand or
not what its name says raises one `RunFileError` whose one line names the file, the line and
field where there is one, what is wrong and what was given.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import io
import itertools
import math
import os
import re
import tokenize
import typing
import zipfile
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from symnav.agents.episode import EpisodeParams, Setup
from symnav.agents.ga import best_index
from symnav.agents.network import NetworkSpec
from symnav.agents.seeding import noise_seed
from symnav.physics.sensors import BEARING_BEFORE, SensorSpec
from symnav.physics.vehicle import VehicleParams
from symnav.tracks.infra import located_yaml
from symnav.tracks.infra.atomic_file import write_bytes_atomic, write_text_atomic
from symnav.tracks.infra.located_yaml import FieldPath, LocatedDocument, SourceError, shown
from symnav.tracks.model import ParamError
from symnav.tracks.infra.source_file import read_bytes, read_text

HISTORY_HEADER = (
    "generation",
    "best_fitness",
    "mean_fitness",
    "median_fitness",
    "best_progress",
    "success",
    "success_rate",
    "car_ticks",
    "seconds",
)
OLDER_HEADERS = (
    tuple(c for c in HISTORY_HEADER if c != "success_rate"),
    tuple(c for c in HISTORY_HEADER if c not in ("success_rate", "car_ticks")),
)
"""history.csv as symnav wrote it before success_rate, and before car_ticks: still read, the
missing columns None."""
ACTIVATION = "sigmoid(x) - 0.5"
BEST_FORMAT = 1  # best.yaml's `format`

MAX_BEST_BYTES = 50 * 2**20
MAX_BEST_NODES = 3_000_000  # about what MAX_BEST_BYTES of YAML holds (one gene ~ 22 bytes)
MAX_HISTORY_BYTES = 200 * 2**20
MAX_CHECKPOINT_BYTES = 2 * 2**30


class RunFileError(SourceError):
    """A run folder's file that cannot be used: `FILE:LINE:COLUMN: field: what is wrong (got
    ...)`, or `FILE: field: ...` / `FILE: ...` where the file has no lines (the checkpoint) or
    the problem no field."""


# ---------------------------------------------------------------- history.csv


@dataclass(frozen=True)
class HistoryRow:
    generation: int
    best_fitness: float  # [px^2/tick]
    mean_fitness: float  # [px^2/tick]
    median_fitness: float  # [px^2/tick]
    best_progress: float  # [1] fraction of the track reached by the generation's best car
    success: bool  # by agents/success.py's rule: confirmed on fresh draws with a noisy sensor
    seconds: float  # [s] wall time of the generation
    car_ticks: int | None = None
    """[ticks] simulated in the generation, summed over its cars and tracks (its compute
    budget); None for a generation an older symnav wrote, empty in the file."""
    success_rate: float | None = None
    """[1] the share of the confirming drives of the generation's best that reached the goal
    (the lowest over the tracks), 1 or 0 with an exact sensor or without confirmation; None
    for a generation an older symnav wrote, empty in the file."""

    def as_csv(self) -> list[str]:
        return [
            str(self.generation),
            repr(self.best_fitness),
            repr(self.mean_fitness),
            repr(self.median_fitness),
            repr(self.best_progress),
            str(int(self.success)),
            "" if self.success_rate is None else repr(self.success_rate),
            "" if self.car_ticks is None else str(self.car_ticks),
            f"{self.seconds:.3f}",
        ]


def _write_csv(path: Path, header: tuple[str, ...], rows: list) -> None:
    """A header line, then each row's `as_csv()`, written atomically."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(row.as_csv() for row in rows)
    write_text_atomic(path, buffer.getvalue())


def write_history(path: Path, rows: list[HistoryRow]) -> None:
    _write_csv(path, HISTORY_HEADER, rows)


_WHOLE_TEXT = re.compile(r"[0-9]{1,18}")


def read_history(path: str | os.PathLike) -> list[HistoryRow]:
    """Read history.csv: the header HISTORY_HEADER, then one row a generation, 1, 2, 3, ...

    A row holds 9 comma-separated values: a whole generation, finite numbers, success 0 or 1,
    success_rate (a number from 0 to 1, or empty when unknown), car_ticks (a whole number, or
    empty when unknown) and seconds >= 0. Anything else raises `RunFileError` at its line and
    column; a file with only the header holds no rows. A file with one of OLDER_HEADERS reads
    with the missing columns None.
    """
    source = str(path)
    text = read_text(path, MAX_HISTORY_BYTES, RunFileError)
    header = ",".join(HISTORY_HEADER)
    if not text:
        raise RunFileError(source, 0, 0, (), f"is empty; expected the header line {header}")
    lines = text.split("\n")
    if lines[-1] == "":
        lines.pop()
    columns = {",".join(h): h for h in (HISTORY_HEADER, *OLDER_HEADERS)}
    names = columns.get(lines[0].removesuffix("\r"))
    if names is None:
        raise RunFileError(
            source, 1, 1, (), f"expected the header line {header} (got {shown(lines[0])})"
        )
    rows = []
    for number, line in enumerate(lines[1:], start=2):
        values = line.removesuffix("\r").split(",")
        if len(values) != len(names):
            raise RunFileError(
                source,
                number,
                1,
                (),
                f"expected {len(names)} comma-separated values, {','.join(names)} "
                f"(got {len(values)}: {shown(line)})",
            )
        for k, column in enumerate(HISTORY_HEADER):
            if column not in names:
                values.insert(k, "")
        row = _history_row(source, number, values)
        expected = len(rows) + 1
        if row.generation != expected:
            after = "the first generation" if expected == 1 else "the next generation"
            raise RunFileError(
                source, number, 1, ("generation",), f"expected {expected}, {after} "
                f"(got {row.generation}; generations run 1, 2, 3, ... without a gap or repeat)"
            )  # fmt: skip
        rows.append(row)
    return rows


def _history_row(source: str, number: int, values: list[str]) -> HistoryRow:
    """One data row of history.csv (line `number`), each value checked."""
    columns = list(itertools.accumulate((len(v) + 1 for v in values), initial=1))

    def fail(i: int, message: str) -> RunFileError:
        return RunFileError(source, number, columns[i], (HISTORY_HEADER[i],), message)

    if not _WHOLE_TEXT.fullmatch(values[0]):
        raise fail(0, f"expected a whole number (got {shown(values[0])})")
    numbers = []
    for i in (1, 2, 3, 4, 8):
        try:
            value = float(values[i])
        except ValueError:
            raise fail(i, f"expected a number (got {shown(values[i])})") from None
        if not math.isfinite(value):
            raise fail(i, f"expected a finite number (got {shown(values[i])})")
        numbers.append(value)
    if numbers[4] < 0:
        raise fail(8, f"must be >= 0 [s] (got {shown(values[8])})")
    if values[5] not in ("0", "1"):
        raise fail(5, f"expected 0 or 1 (got {shown(values[5])})")
    rate = None
    if values[6]:
        try:
            rate = float(values[6])
        except ValueError:
            rate = math.nan
        if not 0 <= rate <= 1:  # (NaN too)
            raise fail(6, f"expected a number from 0 to 1 or nothing (got {shown(values[6])})")
    if values[7] and not _WHOLE_TEXT.fullmatch(values[7]):
        raise fail(7, f"expected a whole number of ticks or nothing (got {shown(values[7])})")
    car_ticks = int(values[7]) if values[7] else None
    return HistoryRow(int(values[0]), *numbers[:4], values[5] == "1", numbers[4], car_ticks, rate)


# ---------------------------------------------------------------- per_track.csv

PER_TRACK_HEADER = ("generation", "track", "best_progress", "leader_progress", "leader_success")


@dataclass(frozen=True)
class PerTrackRow:
    """One training track in one generation."""

    generation: int
    track: str  # the track's name
    best_progress: float  # [1] the best progress fraction any chromosome reached there
    leader_progress: float  # [1] the progress fraction of the generation's best chromosome
    leader_success: bool  # whether that chromosome reached the goal there

    def as_csv(self) -> list[str]:
        return [
            str(self.generation),
            self.track,
            repr(self.best_progress),
            repr(self.leader_progress),
            str(int(self.leader_success)),
        ]


def write_per_track(path: Path, rows: list[PerTrackRow]) -> None:
    _write_csv(path, PER_TRACK_HEADER, rows)


def read_per_track(path: str | os.PathLike) -> list[PerTrackRow]:
    """Read per_track.csv: the header PER_TRACK_HEADER, then rows of generations 1, 2, ...
    (several a generation, none going back); anything else raises `RunFileError` at its line."""
    source = str(path)
    text = read_text(path, MAX_HISTORY_BYTES, RunFileError)
    header = ",".join(PER_TRACK_HEADER)
    lines = list(csv.reader(io.StringIO(text)))
    if not lines or lines[0] != list(PER_TRACK_HEADER):
        got = shown(",".join(lines[0])) if lines else "nothing"
        raise RunFileError(source, 1, 1, (), f"expected the header line {header} (got {got})")
    rows: list[PerTrackRow] = []
    seen: set[str] = set()
    for number, values in enumerate(lines[1:], start=2):

        def fail(field_: str, message: str, number=number) -> RunFileError:
            return RunFileError(source, number, 1, (field_,), message)

        if len(values) != len(PER_TRACK_HEADER):
            raise RunFileError(
                source, number, 1, (), f"expected {len(PER_TRACK_HEADER)} values, {header} "
                f"(got {len(values)})"
            )  # fmt: skip
        if not _WHOLE_TEXT.fullmatch(values[0]) or int(values[0]) < 1:
            raise fail("generation", f"expected a whole number >= 1 (got {shown(values[0])})")
        generation = int(values[0])
        if rows and generation < rows[-1].generation:
            raise fail("generation", f"goes back to {generation} after {rows[-1].generation}")
        if not rows or generation != rows[-1].generation:
            seen = set()  # the tracks of this generation so far
        if values[1] in seen:
            raise fail("track", f"a second row of generation {generation} for {shown(values[1])}")
        seen.add(values[1])
        fractions = []
        for name, value in zip(PER_TRACK_HEADER[2:4], values[2:4]):
            try:
                fraction = float(value)
            except ValueError:
                raise fail(name, f"expected a number (got {shown(value)})") from None
            if not math.isfinite(fraction) or fraction < 0:
                raise fail(name, f"expected a finite number >= 0 (got {shown(value)})")
            fractions.append(fraction)
        if values[4] not in ("0", "1"):
            raise fail("leader_success", f"expected 0 or 1 (got {shown(values[4])})")
        rows.append(PerTrackRow(generation, values[1], *fractions, values[4] == "1"))
    return rows


# ---------------------------------------------------------------- best.yaml


def best_document(setup: Setup, genes: np.ndarray, facts: dict) -> dict:
    """best.yaml as plain data, readable without this project."""
    weights = setup.network.expand(genes[None, :])
    layers_w = [w[0].tolist() for w in weights.matrices]
    doc = {
        "format": BEST_FORMAT,
        "network": {
            "layers": list(setup.network.layers),
            "kind": setup.network.kind,
            "bias": setup.network.bias,
            **({"odd_inputs": setup.network.odd_inputs} if setup.network.odd_inputs else {}),
            "activation": ACTIVATION,
            "steering": "delta = clip(max_steer_deg * (o1 - o2), -max_steer_deg, max_steer_deg)",
        },
        "sensor": dataclasses.asdict(setup.sensor),
        "vehicle": dataclasses.asdict(setup.vehicle),
        "episode": dataclasses.asdict(setup.episode),
        "track": {"name": setup.track.name, "source": setup.track.source},
        **facts,
        "genes": [float(g) for g in genes],
        "weights": layers_w,
    }
    if weights.biases is not None:
        doc["biases"] = [b[0].tolist() for b in weights.biases]
    return doc


def write_best(path: Path, setup: Setup, genes: np.ndarray, facts: dict) -> None:
    text = yaml.safe_dump(best_document(setup, genes, facts), sort_keys=False, width=120)
    write_text_atomic(path, text)


@dataclass(frozen=True)
class SavedController:
    """A chromosome read back from best.yaml, with what it was trained with."""

    genes: np.ndarray
    network: NetworkSpec
    sensor: SensorSpec
    vehicle: VehicleParams
    episode: EpisodeParams
    track_name: str
    track_source: str | None
    generation: int | None = None  # the generation it came from, when saved
    noise_entropy: int | None = None  # the training episode's noise SeedSequence, when saved
    noise_spawn_key: tuple[int, ...] = ()
    fitness: float = float("nan")  # [px^2/tick] its training episode's fitness, when saved
    provenance: dict | None = None  # what made it (app/runs/provenance.py), when saved

    def noise_seed(self, override: int | None = None) -> np.random.SeedSequence:
        """`SeedSequence(override)`, or by default the one its training episode used."""
        if override is not None or self.noise_entropy is None:
            return np.random.SeedSequence(override or 0)
        return np.random.SeedSequence(self.noise_entropy, spawn_key=self.noise_spawn_key)

    def track_reference(self) -> str:
        """The file it was trained on while that exists, else its name (a built-in's).

        The file comes first: a track of one's own may carry a built-in's name."""
        try:
            if self.track_source and Path(self.track_source).is_file():
                return self.track_source
        except (OSError, ValueError):  # a name no file can have: the track loader says so
            return self.track_source
        return self.track_name


_BEST_REQUIRED = ("format", "network", "sensor", "vehicle", "episode", "track", "genes")
_BEST_OPTIONAL = (
    "generation",
    "fitness",
    "noise_seed",
    "provenance",
    # descriptive, ignored: training's other facts and the weights the genes expand to
    "individual",
    "progress",
    "progress_fraction",
    "ticks",
    "success",
    "success_rate",
    "tracks",
    "weights",
    "biases",
)


def first_success(history: Sequence[HistoryRow]) -> int | None:
    """The first generation whose best reached the goal (its success rule: on every track, and
    with a noisy sensor on enough fresh noise draws), or None."""
    return next((row.generation for row in history if row.success), None)


def car_ticks_spent(history: Sequence[HistoryRow]) -> int:
    """The car-ticks of every generation of `history`, summed (a row an older symnav wrote
    without them counts 0): what `run.car_tick_budget` is compared with."""
    return sum(row.car_ticks or 0 for row in history)


ADDED_FIELDS = frozenset(
    {"tick_cap_factor", "goal_bearing", "odd_inputs", "noise_mean", "bearing", "bearing_gain"}
)
"""Fields of best.yaml's sections added after its format 1: optional, with their defaults, so
an older best.yaml still reads (and replays as it trained: its max_ticks is a number)."""


class _Checker:
    """Type checks of the values of one parsed YAML document, each error located in it."""

    def __init__(self, doc: LocatedDocument):
        self.doc = doc

    def fail(self, path: FieldPath, message: str) -> RunFileError:
        return self.doc.error(path, message, RunFileError)

    def mapping(
        self,
        path: FieldPath,
        value: Any,
        required: tuple[str, ...],
        optional: tuple[str, ...] = (),
    ) -> dict[str, Any]:
        """`value` as a mapping whose keys are all of `required` and some of `optional`."""
        return self.doc.mapping(path, value, required, optional, RunFileError)

    def number(self, path: FieldPath, value: Any) -> float:
        """A finite int or float (not a bool), as a float."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(path, f"expected a number (got {shown(value)})")
        try:
            number = float(value)
        except OverflowError:  # an int beyond any float
            raise self.fail(path, f"expected a finite number (got {shown(value)})") from None
        if not math.isfinite(number):
            raise self.fail(path, f"expected a finite number (got {shown(value)})")
        return number

    def whole(self, path: FieldPath, value: Any, minimum: int | None = None) -> int:
        """A whole number (an int, or a float such as 3.0), optionally >= `minimum`."""
        if isinstance(value, float) and math.isfinite(value) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(path, f"expected a whole number (got {shown(value)})")
        if minimum is not None and value < minimum:
            raise self.fail(path, f"must be >= {minimum} (got {shown(value)})")
        return value

    def string(self, path: FieldPath, value: Any, *, empty: bool = True) -> str:
        if not isinstance(value, str) or (not empty and not value):
            kind = "a string" if empty else "a non-empty string"
            raise self.fail(path, f"expected {kind} (got {shown(value)})")
        return value

    def boolean(self, path: FieldPath, value: Any) -> bool:
        if not isinstance(value, bool):
            raise self.fail(path, f"expected true or false (got {shown(value)})")
        return value

    def sequence(self, path: FieldPath, value: Any, what: str) -> list:
        if not isinstance(value, list):
            raise self.fail(path, f"expected a list of {what} (got {shown(value)})")
        return value

    def typed(self, path: FieldPath, value: Any, hint: Any) -> Any:
        """`value` checked against a dataclass field's type: float, int, str, bool, X | None."""
        args = typing.get_args(hint)
        if type(None) in args:
            if value is None:
                return None
            rest = [a for a in args if a is not type(None)]
            hint = rest[0] if len(rest) == 1 else hint
        if hint is float:
            return self.number(path, value)
        if hint is int:
            return self.whole(path, value)
        if hint is str:
            return self.string(path, value)
        if hint is bool:
            return self.boolean(path, value)
        return value  # another kind of field: its domain class judges it

    def section(self, name: str, value: Any, cls: type) -> Any:
        """The domain object `cls` built from the mapping `value`, whose keys are exactly the
        fields of `cls`; a ParamError is located at the field it names."""
        hints = _field_types(cls)
        required = tuple(k for k in hints if k not in ADDED_FIELDS)
        optional = tuple(k for k in hints if k in ADDED_FIELDS)
        body = self.mapping((name,), value, required, optional)
        values = {
            key: self.typed((name, key), body[key], hint)
            for key, hint in hints.items()
            if key in body
        }
        if cls is SensorSpec:  # an older best.yaml: the bearing it trained with
            values |= {k: v for k, v in BEARING_BEFORE.items() if k not in body}
        return self.build(name, cls, **values)

    def build(self, name: str, cls: type, *args: Any, **kwargs: Any) -> Any:
        try:
            return cls(*args, **kwargs)
        except ParamError as exc:
            raise self.fail((name, exc.name), exc.message) from None


_NAMED_TYPES = {"float": float, "int": int, "str": str, "bool": bool}


@functools.cache
def _field_types(cls: type) -> dict[str, Any]:
    """{field name: its type} of the dataclass `cls`, in field order."""
    try:
        hints = typing.get_type_hints(cls)
    except NameError:  # an annotation naming what only a type checker imports
        hints = {}
    return {
        f.name: hints.get(f.name, _NAMED_TYPES.get(str(f.type), f.type))
        for f in dataclasses.fields(cls)
    }


def read_best(path: str | os.PathLike) -> SavedController:
    """Read best.yaml; anything wrong in it raises `RunFileError` at its line and field.

    The document is a mapping: `format: 1`; `network` {layers: whole numbers, the first
    sensor.beams, the last 2; kind; bias; the descriptive activation and steering};
    `sensor`, `vehicle` and `episode` with exactly the fields of SensorSpec, VehicleParams
    and EpisodeParams, whose rules they must pass; `track` {name, source: a path or null};
    `genes`, network.n_genes finite numbers; optionally `generation` (>= 1), `fitness`
    (finite), `noise_seed` {entropy, spawn_key} and `provenance` (a mapping). `weights` and
    `biases` are derived from the genes and ignored, as are training's other facts
    (individual, progress, progress_fraction, ticks, success).
    """
    source = str(path)
    text = read_text(path, MAX_BEST_BYTES, RunFileError)
    doc = located_yaml.parse(text, source, max_nodes=MAX_BEST_NODES, error=RunFileError)
    check = _Checker(doc)
    if doc.value is None:
        raise check.fail((), "expected a symnav best.yaml (got an empty document)")
    if not isinstance(doc.value, dict):
        raise check.fail((), f"expected a symnav best.yaml, a mapping (got {shown(doc.value)})")
    top = check.mapping((), doc.value, _BEST_REQUIRED, _BEST_OPTIONAL)
    version = check.whole(("format",), top["format"])
    if version != BEST_FORMAT:
        message = f"unsupported format; this symnav reads {BEST_FORMAT} (got {version})"
        raise check.fail(("format",), message)
    network = _read_network(check, top["network"])
    sensor = check.section("sensor", top["sensor"], SensorSpec)
    if network.layers[0] != sensor.inputs:
        bearing = " and one for the goal bearing" if sensor.goal_bearing else ""
        raise check.fail(
            ("network", "layers"),
            f"the first layer must be {sensor.inputs}, one input a beam{bearing} "
            f"(got layers {list(network.layers)})",
        )
    if network.odd_inputs != int(sensor.goal_bearing):
        raise check.fail(
            ("network", "odd_inputs"),
            f"must be {int(sensor.goal_bearing)}, the goal bearing's inputs "
            f"(got {network.odd_inputs})",
        )
    vehicle = check.section("vehicle", top["vehicle"], VehicleParams)
    episode = check.section("episode", top["episode"], EpisodeParams)
    track = check.mapping(("track",), top["track"], ("name", "source"))
    name = check.string(("track", "name"), track["name"], empty=False)
    track_source = track["source"]
    if track_source is not None:
        check.string(("track", "source"), track_source)
    genes = _read_genes(check, top["genes"], network)
    generation = top.get("generation")
    if generation is not None:
        generation = check.whole(("generation",), generation, minimum=1)
    fitness = float("nan")
    if "fitness" in top:
        fitness = check.number(("fitness",), top["fitness"])
    entropy, spawn_key = None, ()
    if "noise_seed" in top:
        seed = check.mapping(("noise_seed",), top["noise_seed"], ("entropy", "spawn_key"))
        entropy = check.whole(("noise_seed", "entropy"), seed["entropy"], minimum=0)
        keys = check.sequence(("noise_seed", "spawn_key"), seed["spawn_key"], "whole numbers")
        spawn_key = tuple(
            check.whole(("noise_seed", "spawn_key", i), k, minimum=0) for i, k in enumerate(keys)
        )
    provenance = None
    if "provenance" in top:
        provenance = top["provenance"]
        if not isinstance(provenance, dict):
            raise check.fail(("provenance",), f"expected a mapping (got {shown(provenance)})")
        if "track_sha256" in provenance:
            check.string(("provenance", "track_sha256"), provenance["track_sha256"])
    return SavedController(
        genes=genes,
        network=network,
        sensor=sensor,
        vehicle=vehicle,
        episode=episode,
        track_name=name,
        track_source=track_source,
        generation=generation,
        noise_entropy=entropy,
        noise_spawn_key=spawn_key,
        fitness=fitness,
        provenance=provenance,
    )


def _read_network(check: _Checker, value: Any) -> NetworkSpec:
    """best.yaml's `network`: its structure; the descriptive keys are not read."""
    net = check.mapping(
        ("network",), value, ("layers", "kind", "bias"), ("odd_inputs", "activation", "steering")
    )
    items = check.sequence(("network", "layers"), net["layers"], "whole numbers")
    layers = tuple(check.whole(("network", "layers", i), n) for i, n in enumerate(items))
    kind = check.string(("network", "kind"), net["kind"])
    bias = check.boolean(("network", "bias"), net["bias"])
    odd = check.whole(("network", "odd_inputs"), net.get("odd_inputs", 0), minimum=0)
    network = check.build("network", NetworkSpec, layers, kind, bias, odd)
    if network.layers[-1] != 2:
        raise check.fail(
            ("network", "layers"),
            f"the last layer must be 2, the two steering outputs (got layers {list(layers)})",
        )
    return network


def _read_genes(check: _Checker, value: Any, network: NetworkSpec) -> np.ndarray:
    items = check.sequence(("genes",), value, "numbers")
    if len(items) != network.n_genes:
        raise check.fail(
            ("genes",),
            f"expected {network.n_genes} genes, the chromosome of a {network.kind} network "
            f"{list(network.layers)}{' with biases' if network.bias else ''} (got {len(items)})",
        )
    return np.array([check.number(("genes", i), g) for i, g in enumerate(items)], dtype=float)


# ---------------------------------------------------------------- checkpoint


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


def write_checkpoint(folder: Path, cp: Checkpoint, provenance: dict | None = None) -> None:
    """checkpoint.npz holds everything (one atomic write); checkpoint.yaml mirrors it for
    people, with the run's `provenance` when given."""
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
    write_bytes_atomic(folder / "checkpoint.npz", buffer.getvalue())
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
    write_text_atomic(folder / "checkpoint.yaml", yaml.safe_dump(meta, sort_keys=False))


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
    path = Path(folder) / "checkpoint.npz"
    source = str(path)
    arrays = _load_arrays(read_bytes(path, MAX_CHECKPOINT_BYTES, RunFileError), source)

    def fail(name: str, message: str) -> RunFileError:
        return RunFileError(source, 0, 0, (name,), message)

    optimizer = {}
    for name in arrays:
        if name.startswith(OPTIMIZER_PREFIX) and len(name) > len(OPTIMIZER_PREFIX):
            if arrays[name].dtype.kind not in "biuf":
                raise fail(name, f"expected numbers (got {arrays[name].dtype})")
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

    def array(name: str, kinds: str, shape: tuple[int | None, ...], what: str) -> np.ndarray:
        value = arrays[name]
        fits = value.ndim == len(shape) and all(
            want is None or got == want for got, want in zip(value.shape, shape)
        )
        if value.dtype.kind not in kinds or not fits:
            raise fail(name, f"expected {what} (got shape {value.shape} of {value.dtype})")
        return value

    generation = int(array("generation", "iu", (), "a whole number"))
    if generation < 1:
        raise fail("generation", f"must be >= 1 (got {generation})")
    population = array("population", "f", (None, None), "a 2-D array of floats (P, G)")
    size, n_genes = population.shape
    if size < 1 or n_genes < 1:
        raise fail("population", f"expected at least 1 x 1 genes (got {size} x {n_genes})")
    if not np.isfinite(population).all():
        raise fail("population", f"expected finite genes (got {_first_bad(population)})")
    fitness = array("fitness", "f", (size,), f"({size},) floats, one per individual")
    if np.isnan(fitness).any():
        raise fail(
            "fitness", f"expected numbers, not NaN (got NaN at {int(np.argmax(np.isnan(fitness)))})"
        )
    genes = array("leader_genes", "f", (generation, n_genes), f"({generation}, {n_genes}) floats")
    if not np.isfinite(genes).all():
        raise fail("leader_genes", f"expected finite genes (got {_first_bad(genes)})")
    leader_fitness = array("leader_fitness", "f", (generation,), f"({generation},) floats")
    individual = array("leader_individual", "iu", (generation,), f"({generation},) whole numbers")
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
        seed_entropy=_seed_entropy(array("seed_entropy", "U", (), "a string"), fail),
        config_text=_optional_text(arrays, "config_text", fail),
        track_sha256=_track_sha256(arrays, fail),
        optimizer=optimizer,
    )


def _first_bad(values: np.ndarray) -> str:
    """'nan at [i, j]': the first non-finite entry of `values`."""
    index = np.unravel_index(int(np.argmax(~np.isfinite(values))), values.shape)
    return f"{float(values[index])!r} at [{', '.join(str(int(i)) for i in index)}]"


def _text_of(value: np.ndarray, name: str, fail) -> str:
    """The string in a 0-d text array; numpy raises SystemError for a code point above
    U+10FFFF, which only a damaged file holds."""
    try:
        return str(value.item())
    except (SystemError, ValueError, UnicodeError):
        raise fail(name, "damaged: not a valid string") from None


def _seed_entropy(value: np.ndarray, fail) -> int:
    text = _text_of(value, "seed_entropy", fail)
    if not re.fullmatch(r"[0-9]{1,4000}", text):
        raise fail("seed_entropy", f"expected a whole number >= 0 (got {shown(text)})")
    return int(text)


def _optional_text(arrays: dict[str, np.ndarray], name: str, fail) -> str | None:
    value = arrays.get(name)
    if value is None:
        return None
    if value.dtype.kind != "U" or value.ndim != 0:
        raise fail(name, f"expected a string (got shape {value.shape} of {value.dtype})")
    return _text_of(value, name, fail)


def _track_sha256(arrays: dict[str, np.ndarray], fail) -> str | None:
    text = _optional_text(arrays, "track_sha256", fail)
    if text is not None and not re.fullmatch(r"[0-9a-f]{64}", text):
        raise fail("track_sha256", f"expected 64 hexadecimal digits (got {shown(text)})")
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
