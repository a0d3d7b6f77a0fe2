"""`symnav sense`: the rangefinder readings of one car at one pose."""

from __future__ import annotations

import math

import numpy as np

from symnav.physics.sensors import DEFAULT_BEARING, BeamNoise, PymunkRangefinder, SensorSpec
from symnav.physics.vehicle import VehicleParams, front_centres
from symnav.physics.world import World
from symnav.tracks import track_file
from symnav.tracks.infra.located_yaml import SourceError


class PoseError(SourceError):
    """The pose asked for is not a legal car pose on the track."""


def read_pose(
    track_name: str,
    x: float,
    y: float,
    heading_deg: float,
    model: str,
    beams: int,
    seed: int = 0,
    goal_bearing: bool = False,
    bearing: str = DEFAULT_BEARING,
) -> dict:
    """Readings as plain data: origin [px], absolute beam angles [deg], ranges [px]; with
    `goal_bearing`, also `goal_bearing_deg`, the goal bearing [deg] (`bearing`: gradient or
    route) at the pose, before the network's gain.

    Noisy models draw their noise from `SeedSequence(seed)`.
    """
    vehicle = VehicleParams()
    track = track_file.load(track_name, vehicle.footprint)
    source = track.source or track_name
    for name, value in (("x", x), ("y", y), ("heading", heading_deg)):
        if not math.isfinite(value):
            raise PoseError(source, 0, 0, (name,), f"must be a finite number (got {value})")
    world = World(track, 1, vehicle)
    heading = math.radians(heading_deg)
    if world.touches_wall(x, y, heading):
        raise PoseError(
            source, 0, 0, ("pose",),
            f"a {vehicle.length:g}x{vehicle.width:g} px car at ({x:g}, {y:g}) heading "
            f"{heading_deg:g} deg touches a wall or obstacle",
        )  # fmt: skip
    spec = SensorSpec.from_model(model, track.lane_width, beams=beams)
    state = np.array([[x, y, heading, 0.0]])
    origin = front_centres(state, vehicle)
    # one reading: the cffi loop, so this command never loads numba (0.3 s of start-up)
    ideal = PymunkRangefinder(world, spec, compiled=False).measure(origin, state[:, 2])
    noise = BeamNoise(spec, [np.random.default_rng(np.random.SeedSequence(seed))])
    ranges = noise.apply(ideal, np.array([0]))
    reading = {
        "origin": [float(v) for v in origin[0]],
        "angles_deg": [math.degrees(heading + a) for a in spec.offsets()],
        "ranges": [float(r) for r in ranges[0]],
        "max_range": float(spec.max_range),
        "sensor": model,
    }
    if goal_bearing:
        if bearing == "route":
            from symnav.tracks.route import route_field

            angle = route_field(track).bearing(x, y, heading)
        else:
            from symnav.tracks.progress import progress_field

            angle = progress_field(track).goal_bearing(x, y, heading)
        reading["goal_bearing_deg"] = math.degrees(float(angle))
    return reading
