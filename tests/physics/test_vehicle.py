"""The bicycle model against hand-computed values: one step, a straight line, a circle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from symnav.physics.vehicle import (
    VehicleParams,
    bicycle_step,
    front_centres,
    steering_from_outputs,
)
from symnav.tracks.model import CarFootprint, ParamError


def test_defaults_and_derived_values() -> None:
    p = VehicleParams()
    assert (p.length, p.width, p.lf, p.lr, p.speed, p.dt, p.max_steer_deg) == (
        40.0,
        20.0,
        14.0,
        14.0,
        4.0,
        1.0,
        40.0,
    )
    assert p.footprint == CarFootprint(40.0, 20.0)
    assert p.max_steer == pytest.approx(math.radians(40.0))


@pytest.mark.parametrize("field, value", [("length", 0.0), ("lr", -1.0), ("max_steer_deg", 90.0)])
def test_bad_params_are_rejected(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        VehicleParams(**{field: value})


def test_steering_from_outputs_scales_and_clips() -> None:
    outputs = np.array([[0.5, 0.0], [0.0, 0.25], [0.1, 0.1], [-0.5, 0.5], [0.5, -0.5]])
    delta = steering_from_outputs(outputs, max_steer=0.7)
    np.testing.assert_allclose(delta, [0.35, -0.175, 0.0, -0.7, 0.7])


def test_one_step_by_hand() -> None:
    # tan(delta) = 1/2 with lf = lr: tan(beta) = 1/4, so sin(beta) = 1/sqrt(17), cos = 4/sqrt(17).
    p = VehicleParams()
    state = np.array([[10.0, 20.0, 0.0, 0.0]])
    new = bicycle_step(state, np.array([math.atan(0.5)]), p)
    root17 = math.sqrt(17.0)
    expected = [10.0 + 16.0 / root17, 20.0 + 4.0 / root17, 4.0 / 14.0 / root17, math.atan(0.5)]
    np.testing.assert_allclose(new[0], expected, rtol=0, atol=1e-12)
    assert state[0, 0] == 10.0  # input untouched


def test_command_is_clipped_to_max_steer() -> None:
    p = VehicleParams()
    new = bicycle_step(np.zeros((2, 4)), np.array([2.0, -2.0]), p)
    np.testing.assert_array_equal(new[:, 3], [p.max_steer, -p.max_steer])
    np.testing.assert_allclose(new[0, 1], -new[1, 1])  # mirror-symmetric turns


def test_straight_line() -> None:
    p = VehicleParams()
    heading = math.radians(30.0)
    state = np.array([[5.0, 7.0, heading, 0.0]])
    for _ in range(100):
        state = bicycle_step(state, np.zeros(1), p)
    np.testing.assert_allclose(
        state[0],
        [5.0 + 400.0 * math.cos(heading), 7.0 + 400.0 * math.sin(heading), heading, 0.0],
        rtol=0,
        atol=1e-9,
    )


def test_constant_steer_drives_a_circle_of_radius_lr_over_sin_beta() -> None:
    """A steady delta turns the heading by omega = v sin(beta) / lr per tick.

    Chosen so one revolution is exactly N = 120 ticks. The Euler step keeps the course
    constant within a tick, so the positions are the vertices of a regular polygon with
    side v dt and turn omega: circumradius rho = v dt / (2 sin(omega / 2)), which is the
    continuous radius R = lr / sin(beta) = v / omega to relative order omega^2 / 24
    (1.1e-4 here). After N ticks the polygon closes: the start pose is reached again up to
    float rounding, about N * 1e-16 * 100 px, so 1e-9 px is a tolerance no formula error
    (px-sized) can hide in.
    """
    p = VehicleParams()
    n_rev = 120
    omega = 2.0 * math.pi / n_rev
    beta = math.asin(omega * p.lr / p.speed)
    delta = math.atan(math.tan(beta) * (p.lf + p.lr) / p.lr)
    big_r = p.lr / math.sin(beta)
    rho = p.speed * p.dt / (2.0 * math.sin(omega / 2.0))
    assert abs(rho - big_r) <= big_r * omega**2 / 20.0

    start = np.array([[100.0, 200.0, 0.3, delta]])
    course0 = start[0, 2] + beta
    centre = start[0, :2] + rho * np.array(
        [math.cos(course0 - omega / 2 + math.pi / 2), math.sin(course0 - omega / 2 + math.pi / 2)]
    )
    state = start.copy()
    radii = []
    for tick in range(1, 10 * n_rev + 1):
        state = bicycle_step(state, np.array([delta]), p)
        radii.append(math.dist(state[0, :2], centre))
        if tick % n_rev == 0:
            np.testing.assert_allclose(state[0, :2], start[0, :2], rtol=0, atol=1e-9)
            assert state[0, 2] == pytest.approx(start[0, 2] + 2 * math.pi * tick / n_rev)
    np.testing.assert_allclose(radii, rho, rtol=0, atol=1e-9)
    np.testing.assert_allclose(radii, big_r, rtol=omega**2 / 20.0)


def test_front_centres() -> None:
    state = np.array([[0.0, 0.0, 0.0, 0.1], [10.0, 10.0, math.pi / 2, 0.0]])
    np.testing.assert_allclose(
        front_centres(state, VehicleParams()), [[20, 0], [10, 30]], atol=1e-12
    )


def test_box_defaults_are_the_track_footprints() -> None:
    """One home for the box size: tracks' CarFootprint (tracks cannot import physics)."""
    assert VehicleParams().footprint == CarFootprint()


@pytest.mark.parametrize(
    ("changes", "name", "message"),
    [
        ({"width": math.nan}, "width", "must be a finite number (got nan)"),
        ({"dt": 0.0}, "dt", "must be > 0 (got 0.0)"),
        ({"speed": -1.0}, "speed", "must be >= 0 (got -1.0)"),
        ({"max_steer_deg": 95.0}, "max_steer_deg", "must be < 90 (got 95.0)"),
        ({"lf": 30.0}, "lf", "lf + lr must not exceed the car length 40.0 (got 44.0)"),
    ],
)
def test_rules_raise_param_errors_naming_the_field(changes: dict, name: str, message: str) -> None:
    with pytest.raises(ParamError) as error:
        VehicleParams(**changes)
    assert (error.value.name, error.value.message) == (name, message)
    assert str(error.value) == f"{name}: {message}"


def test_axles_within_the_box_is_a_rule_of_three_fields() -> None:
    VehicleParams(lf=20.0, lr=20.0)  # exactly the length: allowed
    VehicleParams(speed=0.0)  # a parked car is a valid car
    with pytest.raises(ParamError) as error:
        VehicleParams(length=20.0, width=10.0)
    assert error.value.related == ("lr", "length")
