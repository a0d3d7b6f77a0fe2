"""The config's sections: every key with its type, unit, default, bounds and help (their one
home); app/setup/config.py reads, checks and writes them."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from symnav.agents.cmaes import CMAESParams
from symnav.agents.episode import PROGRESS_KINDS, EpisodeParams
from symnav.agents.ga import SELECTIONS, GAParams
from symnav.agents.network import DEFAULT_HIDDEN, KINDS, NetworkSpec
from symnav.agents.optimizer import OPTIMIZERS
from symnav.agents.seeding import MAX_SEED
from symnav.agents.set_fitness import AGGREGATES
from symnav.agents.success import SuccessRule
from symnav.physics.sensors import BACKENDS as SENSOR_BACKENDS
from symnav.physics.sensors import (
    BEARINGS,
    DEFAULT_BEAMS,
    DEFAULT_MODEL,
    MODELS,
    NOISE_FORMS,
    SensorSpec,
)
from symnav.physics.vehicle import VehicleParams
from symnav.tracks.builtin import DEFAULT_TRACK


def _field(default: Any, kind: str, doc: str, unit: str = "", **rules: Any):
    return field(default=default, metadata={"kind": kind, "doc": doc, "unit": unit, **rules})


def num(default: float | None, unit: str, doc: str, **rules: Any):
    """A real number [unit]; rules: min, max, above (exclusive min), optional."""
    return _field(default, "float", doc, unit, **rules)


def integer(default: int | None, unit: str, doc: str, **rules: Any):
    """An integer [unit]; rules: min, max."""
    return _field(default, "int", doc, unit, **rules)


def choice(default: str, choices: tuple[str, ...], doc: str):
    return _field(default, "choice", doc, choices=choices)


def flag(default: bool, doc: str):
    return _field(default, "bool", doc)


def text(default: str, doc: str):
    return _field(default, "str", doc)


def text_list(default: tuple[str, ...], doc: str):
    return _field(default, "str_list", doc)


def int_list(default: tuple[int, ...], unit: str, doc: str, **rules: Any):
    return _field(default, "int_list", doc, unit, **rules)


SENSOR_MODELS = tuple(MODELS)


MAX_LIST = 10_000  # [entries] bound of a list value (track.names)


MAX_GENERATIONS = 1_000_000


MAX_WORKERS = 1024  # [processes]


@dataclass(frozen=True)
class TrackSection:
    name: str = text(DEFAULT_TRACK, "built-in track name or path to a track YAML file")
    names: tuple[str, ...] = text_list(
        (),
        "a training set, replacing name when not empty: built-in names, track files, folders, "
        "list files, generated:N[:SEED][,OPTION...] (docs/generalisation.md)",
    )
    resample_every: int = integer(
        0,
        "generations",
        "draw the generated:N entries of names afresh every K generations; 0 = never",
        min=0,
        max=MAX_GENERATIONS,
    )
    validation: tuple[str, ...] = text_list(
        (),
        "tracks the run's final driver is chosen on: when not empty, every generation's best "
        "drives them once the run ends and the one that drives most becomes best.yaml (ties: "
        "the later); entries as names' (docs/generalisation.md)",
    )
    progress_cell: float = num(
        EpisodeParams.progress_cell, "px", "grid cell of the geodesic progress field"
    )


@dataclass(frozen=True)
class VehicleSection:
    length: float = num(VehicleParams.length, "px", "car body length")
    width: float = num(VehicleParams.width, "px", "car body width")
    lf: float = num(VehicleParams.lf, "px", "centre of gravity to front axle")
    lr: float = num(VehicleParams.lr, "px", "centre of gravity to rear axle")
    # Stricter than VehicleParams (which allows a parked car): a run needs a moving one.
    speed: float = num(VehicleParams.speed, "px/tick", "constant forward speed", above=0)
    dt: float = num(VehicleParams.dt, "tick", "integration step")
    max_steer_deg: float = num(VehicleParams.max_steer_deg, "deg", "steering angle limit")


@dataclass(frozen=True)
class SensorSection:
    model: str = choice(DEFAULT_MODEL, SENSOR_MODELS, "rangefinder model (docs/method.md, Sensors)")
    beams: int = integer(DEFAULT_BEAMS, "beams", "number of beams over the field of view")
    fov_deg: float | None = num(None, "deg", "field of view; null = the model's", optional=True)
    max_range: float | None = num(
        None, "px", "beam length; null = the model's multiple of the lane width", optional=True
    )
    noise_std: float | None = num(
        None, "1", "noise standard deviation; null = the model's", optional=True
    )
    noise_form: str | None = _field(
        None,
        "choice",
        "noise on a beam's reading r: factor, r * N(mean, std); additive, "
        "r + std * max_range * N(mean, 1); null = the model's (docs/method.md, Sensors)",
        choices=NOISE_FORMS,
        optional=True,
    )
    noise_mean: float | None = num(
        None,
        "1",
        "noise mean: of the factor, or of the additive variate; null = the model's",
        optional=True,
    )
    backend: str = choice("pymunk", SENSOR_BACKENDS, "ray casting implementation")
    goal_bearing: bool = flag(
        False,
        "one more network input: the bearing to a target along the route to the goal "
        "(sensor.bearing; an odd input: a symmetric network stays symmetric)",
    )
    bearing: str = choice(
        SensorSpec.bearing,
        BEARINGS,
        "with goal_bearing (unused without): gradient, the geodesic distance's local gradient "
        "(eight directions); route, the angle to a target ~100 px along the route, keeping "
        "the car's half width + 8 px from walls where it can",
    )
    bearing_gain: float = num(
        SensorSpec.bearing_gain,
        "1",
        "with goal_bearing: the network sees bearing_gain x bearing / pi (not clipped, so the "
        "input stays odd)",
    )


@dataclass(frozen=True)
class NetworkSection:
    kind: str = choice(NetworkSpec.kind, KINDS, "weight constraint")
    hidden: tuple[int, ...] = int_list(
        DEFAULT_HIDDEN, "neurons", "hidden layer sizes, input to output"
    )
    bias: bool = flag(NetworkSpec.bias, "neuron biases (unconstrained only: a bias breaks oddness)")


@dataclass(frozen=True)
class OptimizerSection:
    kind: str = choice(
        "ga", OPTIMIZERS, "ga: the paper's genetic algorithm; cmaes: CMA-ES (symnav[cmaes])"
    )
    sigma0: float = num(
        CMAESParams.sigma0,
        "gene units",
        "cmaes: initial step size (its mean starts in U(ga.gene_low, ga.gene_high))",
    )


@dataclass(frozen=True)
class GASection:
    population: int = integer(
        GAParams.population, "chromosomes", "population size (of either optimizer)"
    )
    crossover_probability: float = num(
        GAParams.crossover_probability, "1", "probability a pair is crossed"
    )
    mutation_probability: float = num(
        GAParams.mutation_probability, "1", "per-gene replacement probability"
    )
    selection: str = choice(GAParams.selection, SELECTIONS, "selection scheme (paper §5.5)")
    tournament_size: int = integer(
        GAParams.tournament_size, "chromosomes", "candidates per tournament"
    )
    elite_count: int = integer(
        GAParams.elite_count, "chromosomes", "fittest kept or bred by top_random and elitism"
    )
    elite_children: int | None = integer(
        GAParams.elite_children,
        "chromosomes",
        "children elitism breeds of its elite, the rest of the population random newcomers; "
        "null = elite_count",
        optional=True,
    )
    crossover_cut_mean: float = num(
        GAParams.crossover_cut_mean, "1", "mean cut position, fraction of the chromosome"
    )
    crossover_cut_std: float = num(
        GAParams.crossover_cut_std, "1", "cut position standard deviation"
    )
    gene_low: float = num(GAParams.gene_low, "1", "lower bound of initial and mutated genes")
    gene_high: float = num(GAParams.gene_high, "1", "upper bound of initial and mutated genes")


@dataclass(frozen=True)
class EpisodeSection:
    max_ticks: int | None = integer(
        EpisodeParams.max_ticks,
        "ticks",
        "tick cap of one episode; null = tick_cap_factor x the shortest path's ticks",
        optional=True,
    )
    tick_cap_factor: float = num(
        EpisodeParams.tick_cap_factor,
        "1",
        "with max_ticks null: the cap is this many times the ticks the shortest path takes",
    )
    stall_ticks: int = integer(
        EpisodeParams.stall_ticks, "ticks", "end when progress has not grown for this long"
    )
    progress: str = choice(EpisodeParams.progress, PROGRESS_KINDS, "distance term of the fitness")
    aggregate: str = choice(
        "mean", AGGREGATES, "fitness on a track set: of each track's fitness / its best possible"
    )


@dataclass(frozen=True)
class RunSection:
    seed: int = integer(0, "", "root seed of the run's SeedSequence", min=0, max=MAX_SEED)
    generations: int = integer(
        100, "generations", "stop after this many generations", min=1, max=MAX_GENERATIONS
    )
    stop_on_success: bool = flag(True, "stop at the first generation whose best reaches the goal")
    car_tick_budget: int = integer(
        0,
        "car-ticks",
        "also stop after the generation at which the run's car-ticks (every chromosome's ticks "
        "on every track, summed) reach this; 0 = no budget (docs/generalisation.md)",
        min=0,
        max=10**15,
    )
    workers: int = integer(
        0,
        "processes",
        "evaluation processes; 0 = all cores, once a generation is long enough to pay for them",
        min=0,
        max=MAX_WORKERS,
    )
    success_noise_seeds: int = integer(
        SuccessRule.noise_seeds,
        "draws",
        "with a noisy sensor, a generation succeeds only when its fittest chromosome, driven "
        "again on this many fresh noise draws, reaches the goal on success_rate of them (on "
        "every track); 0 = the one training draw decides",
    )
    success_rate: float = num(
        SuccessRule.rate, "1", "share of the success_noise_seeds drives that must reach the goal"
    )
    record: bool = flag(True, "record best.mp4 and plots when the run ends")
    record_every: int = integer(
        0,
        "generations",
        "also film the best of every K generations into progress.mp4; 0 = off",
        min=0,
        max=MAX_GENERATIONS,
    )


@dataclass(frozen=True)
class Config:
    track: TrackSection = field(default_factory=TrackSection)
    vehicle: VehicleSection = field(default_factory=VehicleSection)
    sensor: SensorSection = field(default_factory=SensorSection)
    network: NetworkSection = field(default_factory=NetworkSection)
    optimizer: OptimizerSection = field(default_factory=OptimizerSection)
    ga: GASection = field(default_factory=GASection)
    episode: EpisodeSection = field(default_factory=EpisodeSection)
    run: RunSection = field(default_factory=RunSection)


SECTIONS: dict[str, type] = {f.name: f.default_factory for f in dataclasses.fields(Config)}
