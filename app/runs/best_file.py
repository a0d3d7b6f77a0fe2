"""best.yaml: a chromosome with everything needed to drive it again, readable without symnav;
read back with every field checked, an older symnav's file included."""

from __future__ import annotations

import base64
import binascii
import dataclasses
import functools
import os
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from symnav.agents.episode import EpisodeParams, Setup
from symnav.agents.network import NetworkSpec
from symnav.app.runs.run_folder import RunFileError
from symnav.physics.sensors import BEARING_BEFORE, SensorSpec
from symnav.physics.vehicle import VehicleParams
from symnav.tracks.infra import located_yaml
from symnav.tracks.infra.atomic_file import write_text_atomic
from symnav.tracks.infra.located_yaml import FieldPath, shown
from symnav.tracks.infra.source_file import read_text
from symnav.tracks.infra.typed_reader import TypedReader
from symnav.tracks.model import ParamError

ACTIVATION = "sigmoid(x) - 0.5"


BEST_FORMAT = 1  # best.yaml's `format`


MAX_TEXT_GENES = 30_000  # best.yaml writes `genes` as numbers up to this many, else base64
MAX_WRITTEN_WEIGHTS = 30_000  # and `weights` (the genes expanded) up to this many
MAX_BEST_NODES = 75_000  # keys and values: genes 30,000 + weights 30,000 + rows <= 10 x 1024
MAX_BEST_BYTES = 16 * 2**20  # MAX_GENES (1,000,000) genes in base64 are 10.7 MB


GENES_BASE64 = (
    "the genes as little-endian float64, base64: "
    "numpy.frombuffer(base64.b64decode(genes_base64), '<f8')"
)
_BASE64_LINE = 76  # [characters] a line of genes_base64 (MIME's)


def best_document(setup: Setup, genes: np.ndarray, facts: dict) -> dict:
    """best.yaml as plain data, readable without this project."""
    weights = setup.network.expand(genes[None, :])
    count = sum(w[0].size for w in weights.matrices)
    if weights.biases is not None:
        count += sum(b[0].size for b in weights.biases)
    as_text = genes.size <= MAX_TEXT_GENES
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
    }
    if as_text:
        doc["genes"] = [float(g) for g in genes]
    else:  # (537,600 genes as YAML numbers took 5 s to write and 7 s to read: docs/limits.md)
        doc["genes_encoding"] = GENES_BASE64
        doc["genes_base64"] = _base64_lines(genes)
    if not as_text or count > MAX_WRITTEN_WEIGHTS:
        doc["weights_omitted"] = (
            f"{count} weights, more than {MAX_WRITTEN_WEIGHTS}: the genes alone are kept; "
            "NetworkSpec.expand(genes) gives them (docs/limits.md)"
        )
        return doc
    doc["weights"] = [w[0].tolist() for w in weights.matrices]
    if weights.biases is not None:
        doc["biases"] = [b[0].tolist() for b in weights.biases]
    return doc


class _Base64(str):
    """genes_base64's text, written as a literal block of MIME lines."""


class _BestDumper(getattr(yaml, "CSafeDumper", yaml.SafeDumper)):  # libyaml's: same text, faster
    """The safe dumper, with genes_base64 as a literal block."""


_BestDumper.add_representer(
    _Base64, lambda dumper, text: dumper.represent_scalar("tag:yaml.org,2002:str", str(text), "|")
)


def _base64_lines(genes: np.ndarray) -> str:
    """`genes` as base64 of little-endian float64, in lines of `_BASE64_LINE` characters."""
    text = base64.b64encode(np.asarray(genes, dtype="<f8").tobytes()).decode("ascii")
    return "".join(text[i : i + _BASE64_LINE] + "\n" for i in range(0, len(text), _BASE64_LINE))


def write_best(path: Path, setup: Setup, genes: np.ndarray, facts: dict) -> None:
    doc = best_document(setup, genes, facts)
    if "genes_base64" in doc:
        doc["genes_base64"] = _Base64(doc["genes_base64"])
    text = yaml.dump(doc, Dumper=_BestDumper, sort_keys=False, width=120)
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


_BEST_REQUIRED = ("format", "network", "sensor", "vehicle", "episode", "track")
_GENES_KEYS = ("genes", "genes_base64")  # exactly one of them


_BEST_OPTIONAL = (
    *_GENES_KEYS,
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
    "weights_omitted",
    "genes_encoding",
)


ADDED_FIELDS = frozenset(
    {"tick_cap_factor", "goal_bearing", "odd_inputs", "noise_mean", "bearing", "bearing_gain"}
)
"""Fields of best.yaml's sections added after its format 1: optional, with their defaults, so
an older best.yaml still reads (and replays as it trained: its max_ticks is a number)."""


_ANY_LENGTH = MAX_BEST_BYTES  # [characters] best.yaml's strings: bounded by the file alone


class _BestReader(TypedReader):
    """TypedReader with best.yaml's domain checks: a dataclass field's type, a section."""

    def text(self, path: FieldPath, value: Any, *, empty: bool = True) -> str:
        """A string of any length; non-blank unless `empty`."""
        return self.string(path, value, empty=empty, max_length=_ANY_LENGTH)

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
            return self.text(path, value)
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
    `genes`, network.n_genes finite numbers, or `genes_base64`, those numbers as base64 of
    little-endian float64 (whitespace ignored), not both; optionally `generation` (>= 1), `fitness`
    (finite), `noise_seed` {entropy, spawn_key} and `provenance` (a mapping). `weights` and
    `biases` are derived from the genes and ignored, as are training's other facts
    (individual, progress, progress_fraction, ticks, success, genes_encoding).
    """
    source = str(path)
    text = read_text(path, MAX_BEST_BYTES, RunFileError)
    doc = located_yaml.parse(
        text, source, max_nodes=MAX_BEST_NODES, error=RunFileError, aliases=False
    )
    r = _BestReader.of(doc, RunFileError)
    if doc.value is None:
        raise r.fail((), "expected a symnav best.yaml (got an empty document)")
    if not isinstance(doc.value, dict):
        raise r.fail((), f"expected a symnav best.yaml, a mapping (got {shown(doc.value)})")
    top = r.mapping((), doc.value, _BEST_REQUIRED, _BEST_OPTIONAL)
    version = r.whole(("format",), top["format"])
    if version != BEST_FORMAT:
        message = f"unsupported format; this symnav reads {BEST_FORMAT} (got {version})"
        raise r.fail(("format",), message)
    network = _read_network(r, top["network"])
    sensor = r.section("sensor", top["sensor"], SensorSpec)
    _check_inputs(r, network, sensor)
    vehicle = r.section("vehicle", top["vehicle"], VehicleParams)
    episode = r.section("episode", top["episode"], EpisodeParams)
    name, track_source = _read_track(r, top["track"])
    genes = _read_genes(r, top, network)
    generation = top.get("generation")
    if generation is not None:
        generation = r.whole(("generation",), generation, minimum=1)
    fitness = r.number(("fitness",), top["fitness"]) if "fitness" in top else float("nan")
    entropy, spawn_key = _read_noise_seed(r, top)
    provenance = None
    if "provenance" in top:
        provenance = r.mapping(("provenance",), top["provenance"], closed=False)
        if "track_sha256" in provenance:
            r.text(("provenance", "track_sha256"), provenance["track_sha256"])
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


def _check_inputs(r: _BestReader, network: NetworkSpec, sensor: SensorSpec) -> None:
    """The network's first layer and odd inputs are the sensor's."""
    if network.layers[0] != sensor.inputs:
        bearing = " and one for the goal bearing" if sensor.goal_bearing else ""
        raise r.fail(
            ("network", "layers"),
            f"the first layer must be {sensor.inputs}, one input a beam{bearing} "
            f"(got layers {list(network.layers)})",
        )
    if network.odd_inputs != int(sensor.goal_bearing):
        raise r.fail(
            ("network", "odd_inputs"),
            f"must be {int(sensor.goal_bearing)}, the goal bearing's inputs "
            f"(got {network.odd_inputs})",
        )


def _read_track(r: _BestReader, value: Any) -> tuple[str, str | None]:
    """best.yaml's `track`: its name and its source (a path, or None)."""
    track = r.mapping(("track",), value, ("name", "source"))
    name = r.text(("track", "name"), track["name"], empty=False)
    source = track["source"]
    if source is not None:
        r.text(("track", "source"), source)
    return name, source


def _read_noise_seed(r: _BestReader, top: dict) -> tuple[int | None, tuple[int, ...]]:
    """best.yaml's optional `noise_seed`: (entropy, spawn_key), or (None, ()) without one."""
    if "noise_seed" not in top:
        return None, ()
    seed = r.mapping(("noise_seed",), top["noise_seed"], ("entropy", "spawn_key"))
    entropy = r.whole(("noise_seed", "entropy"), seed["entropy"], minimum=0)
    keys = r.sequence(("noise_seed", "spawn_key"), seed["spawn_key"], "whole numbers")
    spawn_key = tuple(
        r.whole(("noise_seed", "spawn_key", i), k, minimum=0) for i, k in enumerate(keys)
    )
    return entropy, spawn_key


def _read_network(r: _BestReader, value: Any) -> NetworkSpec:
    """best.yaml's `network`: its structure; the descriptive keys are not read."""
    net = r.mapping(
        ("network",), value, ("layers", "kind", "bias"), ("odd_inputs", "activation", "steering")
    )
    items = r.sequence(("network", "layers"), net["layers"], "whole numbers")
    layers = tuple(r.whole(("network", "layers", i), n) for i, n in enumerate(items))
    kind = r.text(("network", "kind"), net["kind"])
    bias = r.boolean(("network", "bias"), net["bias"])
    odd = r.whole(("network", "odd_inputs"), net.get("odd_inputs", 0), minimum=0)
    network = r.build("network", NetworkSpec, layers, kind, bias, odd)
    if network.layers[-1] != 2:
        raise r.fail(
            ("network", "layers"),
            f"the last layer must be 2, the two steering outputs (got layers {list(layers)})",
        )
    return network


def _read_genes(r: _BestReader, top: dict, network: NetworkSpec) -> np.ndarray:
    """best.yaml's chromosome: `genes` (numbers) or `genes_base64`, exactly one of them."""
    given = [key for key in _GENES_KEYS if key in top]
    if not given:
        raise r.fail(("genes",), f"missing (required: {' or '.join(_GENES_KEYS)})")
    if len(given) > 1:
        raise r.key_fail(("genes_base64",), "a second copy of the genes: keep genes or this")
    if given[0] == "genes_base64":
        return _read_base64_genes(r, top["genes_base64"], network)
    items = r.sequence(("genes",), top["genes"], "numbers")
    _check_count(r, "genes", len(items), network)
    return np.array([r.number(("genes", i), g) for i, g in enumerate(items)], dtype=float)


def _read_base64_genes(r: _BestReader, value: Any, network: NetworkSpec) -> np.ndarray:
    """genes_base64: base64 (whitespace ignored) of finite little-endian float64 genes."""
    path = ("genes_base64",)
    compact = "".join(r.text(path, value).split())
    try:
        raw = base64.b64decode(compact, validate=True)
    except binascii.Error as exc:
        raise r.fail(path, f"expected base64 text ({exc})") from None
    if len(raw) % 8:
        raise r.fail(path, f"expected whole float64 genes, 8 bytes each (got {len(raw)} bytes)")
    _check_count(r, "genes_base64", len(raw) // 8, network)
    genes = np.frombuffer(raw, dtype="<f8").astype(float)
    bad = np.flatnonzero(~np.isfinite(genes))
    if bad.size:
        raise r.fail(path, f"gene {bad[0]}: expected a finite number (got {genes[bad[0]]})")
    return genes


def _check_count(r: _BestReader, key: str, count: int, network: NetworkSpec) -> None:
    if count != network.n_genes:
        raise r.fail(
            (key,),
            f"expected {network.n_genes} genes, the chromosome of a {network.kind} network "
            f"{list(network.layers)}{' with biases' if network.bias else ''} (got {count})",
        )
