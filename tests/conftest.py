"""Shared fixtures: a tiny corridor track and a seeded generator."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from symnav.tracks.model import Goal, Obstacle, Start, Track

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")


@pytest.fixture
def corridor() -> Track:
    """A straight 400 x 120 px corridor, 80 px lane, start at the left, goal at the right."""
    return Track(
        name="corridor",
        size=(400.0, 120.0),
        start=Start((40.0, 60.0), 0.0),
        goal=Goal((360.0, 60.0), 20.0),
        walls=(((0.0, 20.0), (400.0, 20.0)), ((0.0, 100.0), (400.0, 100.0))),
        obstacles=(),
        lane_width=80.0,
    )


@pytest.fixture
def box_track() -> Track:
    """An open 300 x 300 px room with one 40 x 40 px obstacle in the middle."""
    return Track(
        name="box",
        size=(300.0, 300.0),
        start=Start((50.0, 150.0), 0.0),
        goal=Goal((250.0, 150.0), 20.0),
        walls=(),
        obstacles=(Obstacle(130.0, 130.0, 40.0, 40.0),),
        lane_width=80.0,
    )


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(12345))


def _train_tiny_run(folder: Path, track: str = "map1", generations: int = 2) -> Path:
    """A two-generation run on a tiny population, serial, without recording at the end."""
    from symnav.app.cli.main import main

    status = main(
        ["train", "--track", track, "--seed", "1", "--out", str(folder), "--workers", "1",
         "--generations", str(generations), "--keep-going", "--no-record", "-q",
         "--set", "ga.population=12", "--set", "ga.tournament_size=3",
         "--set", "sensor.beams=7", "--set", "episode.max_ticks=150"]
    )  # fmt: skip
    assert status == 0
    return folder


@pytest.fixture(scope="session")
def train_tiny_run():
    """`train_tiny_run(folder, track="map1", generations=2) -> folder`: a tiny finished run."""
    return _train_tiny_run
