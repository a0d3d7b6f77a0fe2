"""Saved controllers and whole-episode replays, without pygame or av.

`load_controller` reads best.yaml (or a run folder's) into a `Controller` ready to drive;
`replay` drives it for one episode and keeps every pose. `symnav plot`, `symnav view`,
`symnav record` and `symnav evaluate` all start here.
"""

from __future__ import annotations

import dataclasses
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from symnav.agents.episode import Outcome, Setup, Simulation, Trace
from symnav.agents.seeding import MAX_SEED
from symnav.app.runs.best_file import SavedController, read_best
from symnav.app.runs.provenance import track_sha256
from symnav.app.runs.run_folder import BEST, TRACK_COPY
from symnav.app.setup.config import ConfigError, parse_replay_overrides, set_source
from symnav.physics.sensors import SensorSpec
from symnav.tracks import builtin, track_file
from symnav.tracks.infra.located_yaml import SourceError
from symnav.tracks.model import ParamError, Track

# ---------------------------------------------------------------- saved controllers


class ControllerError(SourceError):
    """A best.yaml or run folder that cannot be read: `PATH: what is wrong`."""

    def __init__(self, source: str, message: str):
        super().__init__(source, 0, 0, (), message)


@dataclass(frozen=True)
class Controller:
    """A saved chromosome ready to drive: its simulation set-up and its generation."""

    setup: Setup
    genes: np.ndarray
    generation: int | None  # the generation it came from, when best.yaml says
    path: Path  # the best.yaml it was read from
    noise: np.random.SeedSequence  # sensor noise of the replay


def best_yaml_path(path: str | os.PathLike) -> Path:
    """`path` itself, or the best.yaml inside it when it is a run folder."""
    path = Path(path)
    try:
        folder = path.is_dir()
    except (OSError, ValueError):  # a name too long, or holding NUL: read_best says so
        folder = False
    if folder:
        best = path / BEST
        if not best.is_file():
            raise ControllerError(str(path), "no best.yaml in this run folder")
        return best
    return path


def load_controller(
    path: str | os.PathLike,
    track: str | os.PathLike | None = None,
    seed: int | None = None,
    overrides: list[str] | tuple[str, ...] = (),
) -> Controller:
    """Read best.yaml (or a run folder's) and load its track, or `track` instead; `overrides`
    are `--set` items of config.REPLAY_KEYS (the sensor and the episode's rules).

    Raises `ControllerError` for a run folder without best.yaml, `RunFileError` for a
    best.yaml that cannot be read or used and `TrackFormatError` for a bad track (all
    `SourceError`s).
    """
    if seed is not None and (
        isinstance(seed, bool)
        or not isinstance(seed, (int, np.integer))
        or not 0 <= seed <= MAX_SEED
    ):
        raise ParamError("seed", f"must be a whole number from 0 to 2**64 - 1 (got {seed!r})")
    changes = parse_replay_overrides(overrides)  # before any file is read: refused at once
    best = best_yaml_path(path)
    saved = read_best(best)  # RunFileError for anything wrong in it
    if track is not None:
        loaded = track_file.load(track, saved.vehicle.footprint)
    else:
        loaded = _trained_track(best, saved)
    setup = Setup(loaded, saved.vehicle, saved.sensor, saved.network, saved.episode)
    if changes:
        setup = _changed(setup, changes, overrides)
    return Controller(setup, saved.genes, saved.generation, best, saved.noise_seed(seed))


NOISE_KEYS = ("noise_std", "noise_form", "noise_mean")
"""The sensor's noise fields, which a noise-free model refuses."""


def _changed(setup: Setup, changes: dict[str, object], overrides: tuple | list) -> Setup:
    """`setup` with the checked `--set` changes; a rule they break is a ConfigError naming
    the last item that set one of its fields."""
    sensor = {k.partition(".")[2]: v for k, v in changes.items() if k.startswith("sensor.")}
    backend = sensor.pop("backend", setup.backend)
    episode = {k.partition(".")[2]: v for k, v in changes.items() if k.startswith("episode.")}
    if "track.progress_cell" in changes:
        episode["progress_cell"] = changes["track.progress_cell"]

    def fail(exc: ParamError, section: str) -> ConfigError:
        key = "track.progress_cell" if exc.name == "progress_cell" else f"{section}.{exc.name}"
        named = [o for o in overrides if o.partition("=")[0].strip() == key]
        source = set_source(named[-1] if named else overrides[-1])
        return ConfigError(source, 0, 0, tuple(key.split(".")), exc.message)

    spec = setup.sensor
    try:
        if "model" in sensor:  # another model: its own defaults, but the network's beams
            spec = SensorSpec.from_model(
                sensor.pop("model"),
                setup.track.lane_width,
                beams=spec.beams,
                goal_bearing=spec.goal_bearing,
                bearing=spec.bearing,
                bearing_gain=spec.bearing_gain,
                **sensor,
            )
        elif sensor:
            for name in NOISE_KEYS:
                if name in sensor and spec.noise == "none":
                    raise ParamError(name, f"the {spec.model} sensor is noise-free")
            if "noise_form" in sensor:
                sensor["noise"] = sensor.pop("noise_form")
            spec = dataclasses.replace(spec, **sensor)
    except ParamError as exc:
        raise fail(exc, "sensor") from None
    try:
        params = dataclasses.replace(setup.episode, **episode)
    except ParamError as exc:
        raise fail(exc, "episode") from None
    return dataclasses.replace(setup, sensor=spec, episode=params, backend=backend)


def _trained_track(best: Path, saved: SavedController) -> Track:
    """The track `saved` trained on: the one best.yaml names, unless it has changed since
    (its sha256 differs from the provenance's) or is gone, and the run folder keeps its copy;
    then the copy, with a note on stderr."""
    reference = saved.track_reference()
    footprint = saved.vehicle.footprint
    copy = best.parent / TRACK_COPY
    if saved.track_source is None and not builtin.is_builtin(saved.track_name) and copy.is_file():
        return track_file.load(copy, footprint)  # a generated track: its copy is the track
    expected = (saved.provenance or {}).get("track_sha256")
    try:
        named = track_file.load(reference, footprint)
    except SourceError:
        if not copy.is_file():
            raise
        print(f"symnav: {reference} cannot be read; using the run's copy {copy}", file=sys.stderr)
        return track_file.load(copy, footprint)
    if expected is not None and track_sha256(named) != expected:
        if not copy.is_file():  # e.g. the file is gone and a built-in of its name differs
            raise ControllerError(
                str(best),
                f"{reference} is not the track it trained on (its sha256 differs) and the run "
                "folder keeps no copy; give the track with --track",
            )
        print(
            f"symnav: {reference} has changed since training; using the run's copy {copy}",
            file=sys.stderr,
        )
        return track_file.load(copy, footprint)
    return named


# ---------------------------------------------------------------- replays


def result_label(outcome: Outcome, max_ticks: int, car: int = 0) -> str:
    """How car `car`'s episode ended: goal, crashed, tick cap or stalled."""
    if outcome.success[car]:
        return "goal"
    if outcome.collided[car]:
        return "crashed"
    return "tick cap" if int(outcome.ticks[car]) >= max_ticks else "stalled"


def measure_at(simulation: Simulation, pose: np.ndarray) -> np.ndarray:
    """Noise-free ranges (beams,) [px] of a car at `pose`, e.g. at the episode's end."""
    return simulation.measure(pose[None, :])[0]


@dataclass(frozen=True)
class Replay:
    """One car's whole episode as arrays, pose by pose (for the viewer and the plots)."""

    poses: np.ndarray  # (T + 1, 4) x, y [px], θ, δ [rad]: the start, then after each tick
    ranges: np.ndarray  # (T + 1, beams) [px] measured at each pose (the last noise-free)
    best: np.ndarray  # (T + 1,) [px] best progress so far
    outcome: Outcome
    total: float  # [px] progress at the goal
    max_ticks: int  # [ticks] the episode's tick cap on this track

    @property
    def ticks(self) -> int:
        return len(self.poses) - 1


def replay(simulation: Simulation, genes: np.ndarray, seed: np.random.SeedSequence) -> Replay:
    """Drive one episode of `genes` and keep it whole (memory grows with its length)."""
    trace = Trace()
    outcome = simulation.run(np.atleast_2d(genes)[:1], [seed], trace=trace)
    poses = np.vstack([simulation.start_state[None, :], *(s[:1] for s in trace.states)])
    ranges = np.vstack([*(r[:1] for r in trace.ranges), measure_at(simulation, poses[-1])[None]])
    progress = np.array([0.0, *(float(p[0]) for p in trace.progress)])
    return Replay(
        poses,
        ranges,
        np.maximum.accumulate(progress),
        outcome,
        simulation.total,
        simulation.max_ticks,
    )
