"""The track set of a Gymnasium environment (`TrackEnv(tracks=...)`): its tracks, each loaded
when first drawn, and the simulations built for them, kept for tracks drawn again."""

from __future__ import annotations

import os

import numpy as np

from symnav.agents.episode import Simulation
from symnav.agents.seeding import training_track_seeds
from symnav.app.setup.build import build_setup
from symnav.app.setup.sections import Config
from symnav.app.setup.track_sets import Loader, TrackSetError, parse_generated, track_loaders
from symnav.app.training.train import vehicle_params
from symnav.tracks.infra.located_yaml import SourceError
from symnav.tracks.model import ParamError


def set_loaders(tracks: str | os.PathLike, config: Config, held_out: bool) -> list[Loader]:
    """The set `tracks`: `generated:N` without SEED from `symnav train --tracks`'s seeds (the
    config's run.seed), or with `held_out` from `symnav evaluate --tracks`'s."""
    if isinstance(tracks, os.PathLike):
        tracks = os.fspath(tracks)
    if not isinstance(tracks, str):
        raise TypeError(f"tracks must be a track set, a str (got {type(tracks).__name__})")
    if not tracks.strip():
        raise TrackSetError("expected generated:N, a folder, a list file or a track (got '')")
    if tracks.startswith("generated:") and not held_out:
        generated = parse_generated(tracks)
        if generated.first is None:
            return generated.loaders(training_track_seeds(config.run.seed, 0, 0, generated.n))
    return track_loaders(tracks)


class TrackSet:
    """The tracks of a set, each loaded when first drawn, and their built simulations (one car
    each) by track index: an environment takes one for its episodes on a track and gives it
    back when it moves to another; at most `cache_size` given back are kept, the least recently
    used dropped first. The cars of a vector environment share one."""

    def __init__(self, loaders: list[Loader], config: Config, cache_size: int):
        if isinstance(cache_size, bool) or not isinstance(cache_size, (int, np.integer)):
            raise TypeError(f"cache_size must be a whole number (got {cache_size!r})")
        if cache_size < 0:
            raise ValueError(f"cache_size must be >= 0 simulations (got {cache_size})")
        self.names = tuple(name for name, _ in loaders)
        self._loads = [load for _, load in loaders]
        self._config = config
        self._footprint = vehicle_params(config).footprint
        self._size = int(cache_size)
        self._idle: list[tuple[int, Simulation]] = []  # least recently given back first
        self.built = 0  # simulations built so far

    def index(self, choice: object) -> int:
        """The index of a track named or numbered `choice` (reset's options["track"])."""
        if isinstance(choice, str) and choice in self.names:
            return self.names.index(choice)
        if not isinstance(choice, (bool, np.bool_)) and isinstance(choice, (int, np.integer)):
            if 0 <= choice < len(self.names):
                return int(choice)
        raise ValueError(
            f"options['track'] must name a track of the set or be an index from 0 to "
            f"{len(self.names) - 1} (got {choice!r})"
        )

    def take(self, index: int) -> Simulation:
        for i in range(len(self._idle) - 1, -1, -1):
            if self._idle[i][0] == index:
                return self._idle.pop(i)[1]
        try:
            track = self._loads[index](self._footprint)
        except SourceError as exc:  # a track file: its error names it
            raise TrackSetError(str(exc)) from None
        except ValueError as exc:  # the generator's (a ParamError naming its option)
            raise TrackSetError(f"{self.names[index]}: {exc}") from None
        try:
            simulation = Simulation(build_setup(self._config, track), 1)
        except ParamError as exc:  # a rule that needs the track (the sensor's range)
            raise TrackSetError(f"{self.names[index]}: {exc}") from None
        self.built += 1
        return simulation

    def give(self, index: int, simulation: Simulation) -> None:
        self._idle.append((index, simulation))
        del self._idle[: max(0, len(self._idle) - self._size)]
