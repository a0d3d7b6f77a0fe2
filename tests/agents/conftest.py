"""Fixtures of the evaluator tests."""

from __future__ import annotations

import pytest

from symnav.agents.episode import EpisodeParams, Setup
from symnav.agents.network import NetworkSpec
from symnav.physics.sensors import SensorSpec
from symnav.physics.vehicle import VehicleParams
from symnav.tracks import track_file


@pytest.fixture(scope="module")
def setup() -> Setup:
    """map6 with a 9-beam lidar, a small symmetric network and short episodes."""
    track = track_file.load("map6")
    return Setup(
        track=track,
        vehicle=VehicleParams(),
        sensor=SensorSpec.from_model("lidar", track.lane_width, beams=9),
        network=NetworkSpec((9, 4, 2), "symmetric"),
        episode=EpisodeParams(max_ticks=120, stall_ticks=40),
    )
