"""Route bearing: the angle to a look-ahead target along the route (tracks/route.py)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from symnav.app.cli.main import main
from symnav.app.runs.best_file import read_best
from symnav.app.setup.config import load_config, run_config_from_text
from symnav.tracks import track_file
from symnav.tracks.model import Goal, Start, Track, mirrored
from symnav.tracks.progress import progress_field
from symnav.tracks.route import RouteField, route_field


def _l_track() -> Track:
    """A lane along the top (y 20..100) from x = 20 to 600, turning down at x 520..600."""
    outline = ((20.0, 20.0), (600.0, 20.0), (600.0, 300.0), (520.0, 300.0), (520.0, 100.0),
               (20.0, 100.0), (20.0, 20.0))  # fmt: skip
    return Track(
        name="l-bend",
        size=(620.0, 320.0),
        start=Start((60.0, 60.0), 0.0),
        goal=Goal((560.0, 260.0), 20.0),
        walls=(outline,),
    )


def _t_track() -> Track:
    """A lane along y 220..300 to a T at x 520..600: up a 200 px dead end, down to the goal."""
    walls = (
        ((20.0, 300.0), (20.0, 220.0), (520.0, 220.0), (520.0, 20.0), (600.0, 20.0),
         (600.0, 600.0), (520.0, 600.0), (520.0, 300.0), (20.0, 300.0)),
    )  # fmt: skip
    return Track(
        name="t-junction",
        size=(620.0, 620.0),
        start=Start((60.0, 260.0), 0.0),
        goal=Goal((560.0, 560.0), 20.0),
        walls=walls,
    )


def test_straight_corridor_reads_about_zero_far_from_the_turn():
    field = RouteField.build(_l_track())
    xs = np.arange(60.0, 360.0, 5.0)  # > 150 px before the inner corner at x = 520
    bearing = field.bearing(xs, 60.0, 0.0)
    assert np.all(np.abs(bearing) < math.radians(3.0))


def test_bearing_rises_monotonically_towards_the_turn():
    field = RouteField.build(_l_track())
    xs = np.arange(360.0, 515.0, 5.0)
    bearing = field.bearing(xs, 60.0, 0.0)
    assert np.all(bearing > 0.0)  # towards +y: the turn's side (the car's right on screen)
    assert np.all(np.diff(bearing) >= 0.0)
    assert bearing[-1] > math.radians(30.0)


def test_t_junction_points_into_the_branch_that_leads_to_the_goal():
    track = _t_track()
    field = RouteField.build(track)
    for x in (470.0, 490.0, 510.0, 540.0, 560.0):
        assert float(field.bearing(x, 260.0, 0.0)) > math.radians(5.0), x  # down (+y)
    # Facing up the dead end from the junction's middle, the goal lies behind.
    assert abs(float(field.bearing(560.0, 260.0, -math.pi / 2))) > math.radians(90.0)
    flipped = RouteField.build(mirror_y(track))  # the T upside down: the goal branch goes up
    for x in (470.0, 490.0, 510.0, 540.0):
        assert float(flipped.bearing(x, 360.0, 0.0)) < -math.radians(5.0), x


def mirror_y(track: Track) -> Track:
    """`track` flipped top to bottom (y -> height - y)."""
    h = track.size[1]
    return Track(
        name=track.name + "-flipped",
        size=track.size,
        start=Start((track.start.position[0], h - track.start.position[1]), 0.0),
        goal=Goal((track.goal.position[0], h - track.goal.position[1]), track.goal.radius),
        walls=tuple(tuple((x, h - y) for x, y in line) for line in track.walls),
    )


@pytest.mark.parametrize("make", [_l_track, _t_track, lambda: track_file.load("map6")])
def test_mirrored_track_negates_the_bearing(make):
    track = make()
    field, mirror = RouteField.build(track), RouteField.build(mirrored(track))
    # The construction is exactly symmetric: the mirrored tables, bit for bit.
    np.testing.assert_array_equal(mirror.distance, field.distance[:, ::-1])
    np.testing.assert_array_equal(mirror.level, field.level[:, ::-1])
    flipped = field.offset[:, ::-1].copy()
    flipped[..., 0] = -flipped[..., 0]
    np.testing.assert_array_equal(mirror.offset, flipped)
    rng = np.random.default_rng(7)
    w, h = track.size
    x, y = rng.uniform(0.0, w, 4000), rng.uniform(0.0, h, 4000)
    x = np.floor(x / field.cell) * field.cell + rng.uniform(0.01, 0.99, x.size) * field.cell
    heading = rng.uniform(-math.pi, math.pi, x.size)
    bearing = field.bearing(x, y, heading)
    mirrored_bearing = mirror.bearing(w - x, y, math.pi - heading)
    assert np.count_nonzero(bearing) > 100
    # The bearing negates to the rounding of w - x, pi - heading and atan2 (a few ulps of pi).
    np.testing.assert_allclose(mirrored_bearing, -bearing, rtol=0.0, atol=1e-12)


def test_a_narrow_passage_still_has_a_route():
    """A 26 px gap (the car's width + 6 px): narrower than twice the preferred clearance."""
    walls = (
        ((20.0, 20.0), (620.0, 20.0), (620.0, 100.0), (20.0, 100.0), (20.0, 20.0)),
        ((300.0, 20.0), (300.0, 47.0)),
        ((300.0, 73.0), (300.0, 100.0)),
    )
    track = Track("narrow", (640.0, 120.0), Start((60.0, 60.0), 0.0), Goal((580.0, 60.0), 20.0),
                  walls)  # fmt: skip
    field = RouteField.build(track)
    reached = np.isfinite(field.distance)
    reached &= ~_goal(track, field)
    assert reached[:, : 280 // 5].any() and reached[:, 320 // 5 :].any()
    assert np.all(np.isfinite(field.offset[reached]))  # every reachable cell has a target
    js, is_ = np.nonzero(reached)
    centres_x, centres_y = (is_ + 0.5) * field.cell, (js + 0.5) * field.cell
    assert np.all(np.isfinite(field.bearing(centres_x, centres_y, 0.0)))
    # On the centre line before the gap the route leads straight through it.
    assert abs(float(field.bearing(250.0, 60.0, 0.0))) < math.radians(3.0)


def _goal(track: Track, field: RouteField) -> np.ndarray:
    rows, cols = field.level.shape
    xs, ys = (np.arange(cols) + 0.5) * field.cell, (np.arange(rows) + 0.5) * field.cell
    return track.goal.contains(xs[None, :], ys[:, None]) | (field.distance == 0)


def test_non_finite_inputs_and_off_grid_positions():
    field = RouteField.build(_l_track())
    out = field.bearing([np.nan, 60.0, -500.0], [60.0, 60.0, 60.0], [0.0, np.nan, 0.0])
    assert out[0] == 0.0 and np.isnan(out[1]) and out[2] == 0.0
    assert field.bearing(560.0, 260.0, 0.0) == 0.0  # inside the goal: no target


def test_route_field_is_cached_per_track():
    track = _l_track()
    assert route_field(track) is route_field(track)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("sensor.bearing=compass", "must be one of gradient, route (got 'compass')"),
        ("sensor.bearing_gain=0", "must be in (0, 20] (got 0.0)"),
        ("sensor.bearing_gain=21", "must be in (0, 20] (got 21.0)"),
        ("sensor.bearing_gain=fast", "expected a number (got 'fast')"),
    ],
)
def test_config_fields_are_validated(item, message):
    with pytest.raises(ValueError) as info:
        load_config(None, [item])
    key = item.partition("=")[0]
    assert str(info.value).endswith(f"{key}: {message}")


def test_the_default_bearing_is_the_route_bearing_at_gain_16():
    sensor = load_config(None, []).sensor
    assert sensor.bearing == "route" and sensor.bearing_gain == 16.0
    assert load_config(None, ["sensor.bearing=gradient"]).sensor.bearing == "gradient"


def test_an_older_best_yaml_without_the_bearing_fields_replays_the_gradient_bearing(tmp_path):
    """best.yaml files written before `bearing` and `bearing_gain` existed trained with the
    gradient bearing at gain 1; they replay with it, not with today's default."""
    out = tmp_path / "run"
    args = ["train", "--track", "map6", "--set", "sensor.goal_bearing=true", "--set",
            "sensor.bearing=gradient", "--set", "sensor.bearing_gain=1", "--set",
            "ga.population=12", "--generations", "1", "--no-record", "-q", "--workers", "1",
            "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    doc = yaml.safe_load((out / "best.yaml").read_text())
    del doc["sensor"]["bearing"], doc["sensor"]["bearing_gain"]
    old = tmp_path / "old.yaml"
    old.write_text(yaml.safe_dump(doc))
    saved = read_best(old)
    assert saved.sensor.bearing == "gradient" and saved.sensor.bearing_gain == 1.0


def test_route_bearing_trains_and_replays(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "--track", "map6", "--set", "sensor.goal_bearing=true", "--set",
            "sensor.bearing=route", "--set", "ga.population=12", "--generations", "2",
            "--keep-going", "--no-record", "-q", "--workers", "1", "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    doc = yaml.safe_load((out / "best.yaml").read_text())
    assert doc["sensor"]["bearing"] == "route" and doc["sensor"]["bearing_gain"] == 16.0
    saved = read_best(out / "best.yaml")
    assert saved.sensor.bearing == "route" and saved.network.odd_inputs == 1
    capsys.readouterr()
    assert main(["evaluate", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["fitness"] == doc["fitness"]


def test_sense_shows_the_goal_bearing(capsys):
    pose = ["sense", "map6", "--x", "60", "--y", "140", "--heading", "0", "--beams", "5"]
    assert main([*pose, "--goal-bearing", "--bearing", "route", "--json"]) == 0
    reading = json.loads(capsys.readouterr().out)
    assert set(reading) == {"origin", "angles_deg", "ranges", "max_range", "sensor",
                            "goal_bearing_deg"}  # fmt: skip
    expected = route_field(track_file.load("map6")).bearing(60.0, 140.0, 0.0)
    assert reading["goal_bearing_deg"] == math.degrees(float(expected))
    assert main([*pose, "--goal-bearing", "--json"]) == 0  # the route bearing by default
    assert json.loads(capsys.readouterr().out)["goal_bearing_deg"] == reading["goal_bearing_deg"]
    assert main([*pose, "--goal-bearing", "--bearing", "gradient", "--json"]) == 0
    gradient = json.loads(capsys.readouterr().out)["goal_bearing_deg"]
    expected = progress_field(track_file.load("map6")).goal_bearing(60.0, 140.0, 0.0)
    assert gradient == math.degrees(float(expected))
    assert main([*pose, "--json"]) == 0
    assert "goal_bearing_deg" not in json.loads(capsys.readouterr().out)


def test_a_run_config_without_the_bearing_fields_resumes_with_the_gradient_bearing(tmp_path):
    """A run folder written before `bearing` and `bearing_gain` existed trained with the
    gradient bearing at gain 1: --resume continues with it, not with today's default."""
    out = tmp_path / "run"
    args = ["train", "--track", "map6", "--set", "sensor.goal_bearing=true", "--set",
            "sensor.bearing=gradient", "--set", "sensor.bearing_gain=1", "--set",
            "ga.population=12", "--generations", "1", "--keep-going", "--no-record", "-q",
            "--workers", "1", "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    config = out / "config.yaml"
    lines = config.read_text().splitlines(keepends=True)
    config.write_text("".join(x for x in lines if not x.lstrip().startswith("bearing")))
    old = run_config_from_text(config.read_text(), str(config))
    assert old.sensor.bearing == "gradient" and old.sensor.bearing_gain == 1.0
    assert main(["train", "--resume", str(out), "--generations", "2", "-q", "--workers", "1"]) == 0
    saved = read_best(out / "best.yaml")
    assert saved.sensor.bearing == "gradient" and saved.sensor.bearing_gain == 1.0
    assert run_config_from_text("sensor:\n  bearing: route\n", "x").sensor.bearing_gain == 1.0
