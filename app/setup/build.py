"""A simulation's Setup from a run's config and a track, and a track by name for a car."""

from __future__ import annotations

from symnav.agents.episode import Setup
from symnav.app.setup.config import (
    episode_params,
    network_spec,
    sensor_spec,
    vehicle_params,
)
from symnav.app.setup.sections import Config
from symnav.physics.vehicle import VehicleParams
from symnav.tracks import track_file
from symnav.tracks.model import Track


def load_track(name: str, vehicle: VehicleParams) -> Track:
    return track_file.load(name, vehicle.footprint)


def build_setup(config: Config, track: Track) -> Setup:
    """The simulation pieces a config describes, for one track."""
    return Setup(
        track,
        vehicle_params(config),
        sensor_spec(config, track.lane_width),
        network_spec(config),
        episode_params(config),
        backend=config.sensor.backend,
    )
