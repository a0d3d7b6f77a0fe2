"""The kinematic bicycle car: parameters and pure, batched update functions.

A car's state is a row [x, y, theta, delta]: centre of gravity [px], heading [rad]
and steering angle [rad], in screen coordinates (x right, y down, theta = 0 along +x,
theta = pi/2 along +y). Every function here works on arrays of N cars at once and
never mutates its inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from symnav.tracks.model import CarFootprint, ParamError

MAX_SIZE = 10_000.0  # [px] bound of length, width, lf and lr
MAX_DT = 100.0  # [tick] bound of the time step
MAX_SUBSTEPS = 100
"""Collision sub-steps a tick may need: World checks the car every half of its smaller side,
so a tick's travel speed * dt may be at most MAX_SUBSTEPS * min(length, width) / 2 [px]."""


@dataclass(frozen=True)
class VehicleParams:
    """The car's size, geometry and motion; defaults from docs/method.md, the one place they live
    (the box's size is the track model's CarFootprint default: tracks cannot import physics).

    Attributes:
        length: box length along the heading [px].
        width: box width across the heading [px].
        lf: distance from the centre of gravity to the front axle [px].
        lr: distance from the centre of gravity to the rear axle [px]; lf + lr <= length.
        speed: constant forward speed [px/tick], >= 0 (0: a parked car); speed * dt at most
            MAX_SUBSTEPS * min(length, width) / 2 (the world checks collisions that often).
        dt: time step [tick], at most MAX_DT.
        max_steer_deg: steering limit, either way [deg], in (0, 90).

    Invalid values raise ParamError (a ValueError) naming the field.
    """

    length: float = CarFootprint.length
    width: float = CarFootprint.width
    lf: float = 14.0
    lr: float = 14.0
    speed: float = 4.0
    dt: float = 1.0
    max_steer_deg: float = 40.0

    def __post_init__(self) -> None:
        for name in ("length", "width", "lf", "lr", "dt", "speed", "max_steer_deg"):
            if not math.isfinite(getattr(self, name)):
                raise ParamError(name, f"must be a finite number (got {getattr(self, name)!r})")
        for name in ("length", "width", "lf", "lr", "dt", "max_steer_deg"):
            if not getattr(self, name) > 0:
                raise ParamError(name, f"must be > 0 (got {getattr(self, name)!r})")
        for name in ("length", "width", "lf", "lr"):
            if getattr(self, name) > MAX_SIZE:
                raise ParamError(name, f"must be <= {MAX_SIZE:g} px (got {getattr(self, name)!r})")
        if self.dt > MAX_DT:
            raise ParamError("dt", f"must be <= {MAX_DT:g} (got {self.dt!r})")
        if self.speed < 0:
            raise ParamError("speed", f"must be >= 0 (got {self.speed!r})")
        if self.max_steer_deg >= 90:
            raise ParamError("max_steer_deg", f"must be < 90 (got {self.max_steer_deg!r})")
        most = MAX_SUBSTEPS * min(self.length, self.width) / 2.0
        if self.speed * self.dt > most:
            raise ParamError(
                "speed",
                f"speed * dt must be <= {most:g} px a tick ({MAX_SUBSTEPS} collision checks "
                f"of half the car's smaller side; got {self.speed * self.dt!r})",
                related=("dt", "length", "width"),
            )
        if self.lf + self.lr > self.length:
            raise ParamError(
                "lf",
                f"lf + lr must not exceed the car length {self.length!r} "
                f"(got {self.lf + self.lr!r})",
                related=("lr", "length"),
            )

    @property
    def footprint(self) -> CarFootprint:
        """The car's box as the track model knows it."""
        return CarFootprint(length=self.length, width=self.width)

    @property
    def max_steer(self) -> float:
        """Steering limit [rad]."""
        return math.radians(self.max_steer_deg)


def steering_from_outputs(outputs: np.ndarray, max_steer: float) -> np.ndarray:
    """Steering (N,) [rad] from output neurons (N, 2): max_steer * (o1 - o2), clipped."""
    outputs = np.asarray(outputs, dtype=float)
    return np.clip(max_steer * (outputs[:, 0] - outputs[:, 1]), -max_steer, max_steer)


def bicycle_step(
    state: np.ndarray, delta_cmd: np.ndarray, params: VehicleParams, *, clipped: bool = False
) -> np.ndarray:
    """One tick of the kinematic bicycle (Kong et al. 2015) at the centre of gravity.

    The new steering angle is the command clipped to +-max_steer (`clipped=True`: the caller
    has clipped it already); the pose then advances with it: beta = atan(lr / (lf + lr) *
    tan delta), x += v cos(theta + beta) dt, y += v sin(theta + beta) dt,
    theta += v / lr * sin(beta) dt. Returns a new (N, 4) array.
    """
    state = np.asarray(state, dtype=float)
    limit = params.max_steer
    delta = np.asarray(delta_cmd, dtype=float)
    if not clipped:
        delta = np.clip(delta, -limit, limit)
    beta = np.arctan(params.lr / (params.lf + params.lr) * np.tan(delta))
    course = state[:, 2] + beta
    step = params.speed * params.dt
    new = np.empty_like(state)
    new[:, 0] = state[:, 0] + step * np.cos(course)
    new[:, 1] = state[:, 1] + step * np.sin(course)
    new[:, 2] = state[:, 2] + step / params.lr * np.sin(beta)
    new[:, 3] = delta
    return new


def front_centres(state: np.ndarray, params: VehicleParams) -> np.ndarray:
    """Centres (N, 2) [px] of the cars' front edges: the sensor origin."""
    state = np.asarray(state, dtype=float)
    half = params.length / 2.0
    centres = np.empty((len(state), 2))
    centres[:, 0] = state[:, 0] + half * np.cos(state[:, 2])
    centres[:, 1] = state[:, 1] + half * np.sin(state[:, 2])
    return centres
