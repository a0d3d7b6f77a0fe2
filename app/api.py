"""symnav from Python: load a config and tracks, train, evaluate, build a simulation.

The command line is a thin layer over these functions. A minimal session::

    from symnav.app import api

    config = api.load_config(overrides=["ga.population=50"])
    run = api.train(config, api.load_track("map1"), seed=0, generations=10)
    print(run.first_success, run.best_fitness, api.evaluate(run, api.load_track("map2")))

Errors are exceptions: `SourceError` (a bad config, track or best.yaml; its text names the
file, line and field), `TrainingError` (a run that cannot start or continue).

`evaluate_policy` measures any policy (a callable observation -> action of symnav/Track-v0,
app/gym_env.py: a PPO model's, a GA network's) on a held-out track set by the rules and in the
report of `symnav evaluate --tracks`.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from symnav.agents.episode import Simulation
from symnav.agents.ga import MAX_POPULATION
from symnav.agents.seeding import MAX_SEED, evaluation_seeds
from symnav.app.replay.controller import Controller, best_yaml_path, load_controller
from symnav.app.runs.best_file import read_best
from symnav.app.runs.history import HistoryRow, first_success, read_history
from symnav.app.runs.run_folder import HISTORY
from symnav.app.setup import config as config_module
from symnav.app.setup.build import build_setup
from symnav.app.setup.build import load_track as _load_track
from symnav.app.setup.config import ConfigError, Override
from symnav.app.setup.sections import Config
from symnav.app.training.folders import train_new
from symnav.app.training.reporter import Reporter
from symnav.app.training.train import TrainingError
from symnav.physics.vehicle import VehicleParams
from symnav.tracks import builtin
from symnav.tracks.model import ParamError, Track

__all__ = [
    "Config",
    "ConfigError",
    "Run",
    "TrainingError",
    "evaluate",
    "evaluate_policy",
    "load_config",
    "load_run",
    "load_track",
    "simulation",
    "train",
]

EVALUATE_KEYS = ("success", "collided", "ticks", "progress", "progress_fraction", "fitness")
"""The keys of `evaluate`'s result, and of `symnav evaluate --json`."""


@dataclass(frozen=True, eq=False)
class Run:
    """A run folder as read back: its history, first success and best chromosome."""

    folder: Path
    history: tuple[HistoryRow, ...]  # the rows of history.csv, generation 1 first
    first_success: int | None  # the first generation whose best car reached the goal
    best_genes: np.ndarray  # the best chromosome of the run (best.yaml's genes)
    best_fitness: float  # [px^2/tick] its fitness


def load_config(
    path: str | os.PathLike | None = None, overrides: list[str] | tuple[str, ...] = ()
) -> Config:
    """The defaults, then the YAML file at `path` (or a shipped config's name, such as
    `all-terrain`), then `section.key=value` overrides (a list of strings)."""
    return config_module.load_config(path, overrides)


def load_track(name_or_path: str | os.PathLike, vehicle: VehicleParams | None = None) -> Track:
    """A built-in track (the test tracks `map1` … `map10`, the stress track `map10-tight`) or a
    track file, checked for a car of `vehicle` (default: the default car)."""
    if vehicle is not None and not isinstance(vehicle, VehicleParams):
        raise TypeError(f"vehicle must be a VehicleParams (got {type(vehicle).__name__})")
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise TypeError(f"name_or_path must be a str or a path (got {type(name_or_path).__name__})")
    return _load_track(str(name_or_path), vehicle or VehicleParams())


def load_run(folder: str | os.PathLike) -> Run:
    """Read a run folder (its history.csv and best.yaml); a missing or damaged file raises
    its `SourceError` (RunFileError, ControllerError), naming the file."""
    if not isinstance(folder, (str, os.PathLike)):
        raise TypeError(f"folder must be a str or a path (got {type(folder).__name__})")
    folder = Path(folder)
    best = read_best(best_yaml_path(folder))
    history = tuple(read_history(folder / HISTORY))
    found = first_success(history)
    return Run(folder, history, found, best.genes, best.fitness)


def train(
    config: Config,
    track: Track,
    *,
    seed: int = 0,
    generations: int = 100,
    workers: int | None = None,
    out: str | os.PathLike | None = None,
    keep_going: bool = False,
    quiet: bool = True,
    record: bool = False,
    backend: str = "local",
    address: str | None = None,
) -> Run:
    """Evolve `config`'s network on `track` and return the finished run.

    The keywords win over `config.run`: the root `seed`; stop after `generations`, or at the
    first success unless `keep_going`; `workers` processes (None: `config.run.workers`; 0: all
    cores); `record` films best.mp4 and draws the plots at the end. The run folder is `out`
    (new or empty) or a fresh folder under runs/. Ctrl-C raises KeyboardInterrupt after the
    last finished generation's checkpoint is written (resume it with `symnav train --resume`).

    Workers and the plots are spawned processes, and each imports the calling script: call
    this under `if __name__ == "__main__":` in a script (a notebook needs nothing).
    """
    _check_types(config, track)
    changes = [
        ("seed", "run", "seed", seed),
        ("generations", "run", "generations", generations),
        ("keep_going", "run", "stop_on_success", not keep_going),
        ("record", "run", "record", record),
        ("track", "track", "name", _track_name(track)),
    ]
    if workers is not None:
        changes.append(("workers", "run", "workers", workers))
    config = config_module.with_overrides(
        config,
        [Override(s, k, value, f"train({keyword}=...)") for keyword, s, k, value in changes],
    )
    status, folder = train_new(
        config, track, None if out is None else Path(out), Reporter(quiet), backend, address
    )
    if status > 128:  # stopped by a signal: 130 Ctrl-C, 143 SIGTERM, 129 SIGHUP
        raise KeyboardInterrupt(f"training interrupted; the run so far is in {folder}")
    if status != 0:
        raise TrainingError(f"the run in {folder} is complete but recording its video failed")
    return load_run(folder)


def _track_name(track: Track) -> str:
    """What config.track.name records for `track`: a built-in's name, a file's path, or (a
    track made in memory) its name; the run folder's track.yaml is the copy it trained on."""
    if builtin.is_builtin(track.name) and track.source is not None:
        if Path(track.source).resolve() == builtin.resolve(track.name).resolve():
            return track.name
    return track.source or track.name


def evaluate(
    best: str | os.PathLike | Run,
    track: Track | str | os.PathLike | None = None,
    *,
    seed: int | None = None,
    overrides: list[str] | tuple[str, ...] = (),
) -> dict:
    """Drive one episode with a saved chromosome: a best.yaml, a run folder or a `Run`.

    `track` defaults to the one it trained on; `seed` is the sensor-noise seed (default: the
    training episode's); `overrides` are `section.key=value` items of the sensor and episode
    settings (config.REPLAY_KEYS), as `symnav evaluate --set`. Returns {success, collided,
    ticks, progress [px], progress_fraction, fitness [px^2/tick]}.
    """
    if not isinstance(best, (str, os.PathLike, Run)):
        raise TypeError(
            f"best must be a best.yaml, a run folder or a Run (got {type(best).__name__})"
        )
    controller = _controller(best, track, seed, config_module.overrides_list(overrides))
    simulation = Simulation(controller.setup, 1)
    outcome = simulation.run(controller.genes[None, :], [controller.noise])
    result = {
        "success": bool(outcome.success[0]),
        "collided": bool(outcome.collided[0]),
        "ticks": int(outcome.ticks[0]),
        "progress": float(outcome.progress[0]),
        "progress_fraction": (
            float(outcome.progress[0] / simulation.total) if simulation.total > 0 else 1.0
        ),
        "fitness": float(outcome.fitness[0]),
    }
    assert tuple(result) == EVALUATE_KEYS
    return result


def evaluate_policy(
    policy: Callable[[np.ndarray], object],
    tracks: str | os.PathLike,
    *,
    noise_seeds: int = 1,
    seed: int = 0,
    config: Config | str | os.PathLike | None = None,
    overrides: list[str] | tuple[str, ...] = (),
    observation_dtype: type | str = np.float32,
    progress: Callable[[int, int, str], None] | None = None,
) -> dict:
    """Drive `policy` on every track of the held-out set `tracks`, `noise_seeds` times each,
    and report as `symnav evaluate --tracks` does: {"tracks", "success_rate",
    "mean_progress_fraction", "per_track": [{"track", "noise_seed", "success",
    "progress_fraction", "ticks"}, ...]}, and with K > 1 draws "drive_success_rate",
    "goal_rates" and "success_rule" (a track counts as driven when the goal is reached on at
    least SuccessRule().rate of its draws).

    `policy(observation) -> action`: an observation of symnav/Track-v0 (a numpy array in its
    observation space, of `observation_dtype`), the steering fraction it takes (a number or an
    array of one, finite). The environment is TrackEnv on `config` (a Config, a YAML file or
    None: the defaults) and `overrides`, each track's own sensor range and tick cap included.

    The set and the draws are `symnav evaluate --tracks SET --seed SEED [--noise-seeds K]`'s:
    `generated:N` without SEED starts at 2**32, apart from every training set; one draw uses
    SeedSequence(seed), K draws `seeding.evaluation_seeds(seed, K)`. A GA driver's network as
    `policy`, its run's config.yaml as `config` and observation_dtype=np.float64 (its inputs
    unrounded) gives evaluate's results exactly, on tracks of its training lane width (evaluate
    keeps best.yaml's sensor range; the environment takes each track's).
    """
    from symnav.app.gym_env import TrackEnv  # (gymnasium: only when a policy is driven)
    from symnav.app.replay.evaluation import MAX_NOISE_SEEDS, set_report

    if not callable(policy):
        raise TypeError(
            f"policy must be a callable observation -> action (got {type(policy).__name__})"
        )
    _check_whole("noise_seeds", noise_seeds, 1, MAX_NOISE_SEEDS)
    _check_whole("seed", seed, 0, MAX_SEED, "2**64 - 1")
    if progress is not None and not callable(progress):
        raise TypeError(f"progress must be a callable or None (got {type(progress).__name__})")
    env = TrackEnv(
        config=config, overrides=overrides, tracks=tracks, held_out=True, cache_size=0,
        observation_dtype=observation_dtype,
    )  # fmt: skip
    names = env.track_names
    draws = (
        [np.random.SeedSequence(seed)] if noise_seeds == 1 else evaluation_seeds(seed, noise_seeds)
    )
    rows = []
    for t, name in enumerate(names):
        if progress is not None:
            progress(t, len(names), name)
        for k, noise in enumerate(draws):
            observation, info = env.reset(options={"track": t, "noise": noise})
            ended = False
            while not ended:
                action = _action(policy(observation), name)
                observation, _, terminated, truncated, info = env.step(action)
                ended = terminated or truncated
            rows.append(
                {
                    "track": name,
                    "noise_seed": None if noise_seeds == 1 else k,
                    "success": info["success"],
                    "progress_fraction": info["progress_fraction"],
                    "ticks": info["ticks"],
                }
            )
    env.close()
    return set_report(rows, len(names), noise_seeds)


def _check_whole(name: str, value: object, low: int, high: int, shown: str = "") -> None:
    """TypeError unless `value` is a whole number, ParamError unless low <= value <= high."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be a whole number (got {value!r})")
    if not low <= value <= high:
        raise ParamError(name, f"must be between {low} and {shown or high} (got {value})")


def _action(action: object, track: str) -> np.ndarray:
    """The policy's `action` as the environment takes it, checked: one finite number."""
    try:
        value = np.asarray(action, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise TypeError(
            f"policy must return a number or an array of one (got {type(action).__name__})"
        ) from None
    if value.size != 1:
        raise ValueError(f"policy must return one steering fraction (got {value.size} numbers)")
    if not np.isfinite(value[0]):
        shown = float(value[0])
        raise ValueError(f"policy returned {shown!r} on {track}: the action must be finite")
    return value


def _controller(
    best: str | os.PathLike | Run,
    track: Track | str | os.PathLike | None,
    seed: int | None,
    overrides: tuple[str, ...] = (),
) -> Controller:
    source = best.folder if isinstance(best, Run) else best
    if isinstance(track, Track):
        controller = load_controller(source, None, seed, overrides)
        setup = dataclasses.replace(controller.setup, track=track)
        return dataclasses.replace(controller, setup=setup)
    return load_controller(source, None if track is None else str(track), seed, overrides)


def simulation(config: Config, track: Track, capacity: int) -> Simulation:
    """The world and the rules of `config` on `track`, for up to `capacity` cars at once.

    Bring your own optimiser: `sim.run(genes, seeds)` drives a batch of chromosomes (rows of
    `genes`, `sim.setup.network.n_genes` long) to the end of their episodes and returns their
    fitness; `sim.begin`, `sim.sense` and `sim.tick` step one tick at a time.
    """
    if isinstance(capacity, bool) or not isinstance(capacity, int):
        raise TypeError(f"capacity must be a whole number of cars (got {capacity!r})")
    if not 1 <= capacity <= MAX_POPULATION:
        raise ParamError(
            "capacity", f"must be between 1 and {MAX_POPULATION} cars (got {capacity})"
        )
    _check_types(config, track)
    return Simulation(build_setup(config, track), capacity)


def _check_types(config: object, track: object) -> None:
    """TypeError for a config or track of the wrong kind (say, a track's name for a Track)."""
    if not isinstance(config, Config):
        raise TypeError(f"config must be a Config, from load_config (got {type(config).__name__})")
    if not isinstance(track, Track):
        raise TypeError(f"track must be a Track, from load_track (got {type(track).__name__})")
