"""The files of a run folder: config.yaml, history.csv, best.yaml and the checkpoint.

Every file is written atomically, so a crash or Ctrl-C never leaves one half-written.
The checkpoint is `checkpoint.npz` (arrays) plus `checkpoint.yaml` (scalars), no pickle.
"""

from __future__ import annotations

import csv
import dataclasses
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from symnav.agents.episode import EpisodeParams, Setup
from symnav.agents.ga import best_index
from symnav.agents.network import NetworkSpec
from symnav.agents.seeding import noise_seed
from symnav.physics.sensors import SensorSpec
from symnav.physics.vehicle import VehicleParams
from symnav.tracks.atomic_file import write_bytes_atomic, write_text_atomic

HISTORY_HEADER = (
    "generation",
    "best_fitness",
    "mean_fitness",
    "median_fitness",
    "best_progress",
    "success",
    "seconds",
)
ACTIVATION = "sigmoid(x) - 0.5"


@dataclass(frozen=True)
class HistoryRow:
    generation: int
    best_fitness: float  # [px^2/tick]
    mean_fitness: float  # [px^2/tick]
    median_fitness: float  # [px^2/tick]
    best_progress: float  # [1] fraction of the track reached by the generation's best car
    success: bool
    seconds: float  # [s] wall time of the generation

    def as_csv(self) -> list[str]:
        return [
            str(self.generation),
            repr(self.best_fitness),
            repr(self.mean_fitness),
            repr(self.median_fitness),
            repr(self.best_progress),
            str(int(self.success)),
            f"{self.seconds:.3f}",
        ]


def write_history(path: Path, rows: list[HistoryRow]) -> None:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(HISTORY_HEADER)
    writer.writerows(row.as_csv() for row in rows)
    write_text_atomic(path, buffer.getvalue())


def read_history(path: Path) -> list[HistoryRow]:
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        return [
            HistoryRow(
                int(r["generation"]),
                float(r["best_fitness"]),
                float(r["mean_fitness"]),
                float(r["median_fitness"]),
                float(r["best_progress"]),
                r["success"] == "1",
                float(r["seconds"]),
            )
            for r in reader
        ]


# ---------------------------------------------------------------- best.yaml


def best_document(setup: Setup, genes: np.ndarray, facts: dict) -> dict:
    """best.yaml as plain data, readable without this project."""
    weights = setup.network.expand(genes[None, :])
    layers_w = [w[0].tolist() for w in weights.matrices]
    doc = {
        "format": 1,
        "network": {
            "layers": list(setup.network.layers),
            "kind": setup.network.kind,
            "bias": setup.network.bias,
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
    provenance: dict | None = None  # what made it (app/provenance.py), when saved

    def noise_seed(self, override: int | None = None) -> np.random.SeedSequence:
        """`SeedSequence(override)`, or by default the one its training episode used."""
        if override is not None or self.noise_entropy is None:
            return np.random.SeedSequence(override or 0)
        return np.random.SeedSequence(self.noise_entropy, spawn_key=self.noise_spawn_key)

    def track_reference(self) -> str:
        """The file it was trained on while that exists, else its name (a built-in's).

        The file comes first: a track of one's own may carry a built-in's name."""
        if self.track_source and Path(self.track_source).is_file():
            return self.track_source
        return self.track_name


def read_best(path: Path) -> SavedController:
    """Read best.yaml; raises ValueError/KeyError/TypeError on a malformed file."""
    doc = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    if not isinstance(doc, dict) or "genes" not in doc or "network" not in doc:
        raise ValueError(f"{path}: not a symnav best.yaml (no 'network' and 'genes')")
    net = doc["network"]
    network = NetworkSpec(tuple(net["layers"]), net["kind"], bool(net["bias"]))
    genes = np.asarray(doc["genes"], dtype=float)
    noise = doc.get("noise_seed")
    if genes.shape != (network.n_genes,):
        raise ValueError(
            f"{path}: genes has {genes.size} values, the network needs {network.n_genes}"
        )
    return SavedController(
        genes=genes,
        network=network,
        sensor=SensorSpec(**doc["sensor"]),
        vehicle=VehicleParams(**doc["vehicle"]),
        episode=EpisodeParams(**doc["episode"]),
        track_name=doc["track"]["name"],
        track_source=doc["track"].get("source"),
        generation=doc["generation"] if isinstance(doc.get("generation"), int) else None,
        noise_entropy=int(noise["entropy"]) if noise else None,
        noise_spawn_key=tuple(int(k) for k in noise["spawn_key"]) if noise else (),
        fitness=float(doc["fitness"]) if "fitness" in doc else float("nan"),
        provenance=doc["provenance"] if isinstance(doc.get("provenance"), dict) else None,
    )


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
    leaders of every generation so far (for best.yaml and progress videos)."""

    generation: int
    population: np.ndarray  # (population, genes)
    fitness: np.ndarray  # (population,) [px^2/tick]
    leaders: Leaders
    seed_entropy: int


def write_checkpoint(folder: Path, cp: Checkpoint, provenance: dict | None = None) -> None:
    """checkpoint.npz holds everything (one atomic write); checkpoint.yaml mirrors it for
    people, with the run's `provenance` when given."""
    buffer = io.BytesIO()
    np.savez(
        buffer,
        generation=np.int64(cp.generation),
        population=cp.population,
        fitness=cp.fitness,
        leader_genes=cp.leaders.genes,
        leader_fitness=cp.leaders.fitness,
        leader_individual=cp.leaders.individual,
        seed_entropy=np.str_(str(cp.seed_entropy)),
    )
    write_bytes_atomic(folder / "checkpoint.npz", buffer.getvalue())
    meta = {
        "generation": cp.generation,
        "best_generation": cp.leaders.best_generation,
        "best_fitness": cp.leaders.best_fitness,
        "rng": {
            "kind": "numpy SeedSequence",
            "entropy": int(cp.seed_entropy),
            "note": "generation g draws from SeedSequence(entropy, spawn_key=(0, g)) for the GA "
            "and (1, g, i) for individual i's sensor noise, so this is the whole RNG state",
        },
        "arrays": "checkpoint.npz: generation, population, fitness, leader_genes, "
        "leader_fitness, leader_individual, seed_entropy",
    }
    if provenance is not None:
        meta["provenance"] = provenance
    write_text_atomic(folder / "checkpoint.yaml", yaml.safe_dump(meta, sort_keys=False))


def read_checkpoint(folder: Path) -> Checkpoint:
    with np.load(folder / "checkpoint.npz", allow_pickle=False) as data:
        cp = Checkpoint(
            generation=int(data["generation"]),
            population=data["population"],
            fitness=data["fitness"],
            leaders=Leaders(
                data["leader_genes"], data["leader_fitness"], data["leader_individual"]
            ),
            seed_entropy=int(str(data["seed_entropy"])),
        )
    if len(cp.population) != len(cp.fitness) or len(cp.leaders.fitness) != cp.generation:
        raise ValueError(f"{folder}: checkpoint arrays disagree in length")
    return cp
