"""The built-in tracks (the ten test tracks and map10-tight) and the JSON Schema of the format."""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import pytest
import yaml

from symnav.tracks import builtin, track_file
from symnav.tracks.geometry import box_corners, box_touches_segments
from symnav.tracks.model import CarFootprint
from symnav.tracks.progress import is_reachable

NAMES = [*(f"map{i}" for i in range(1, 11)), "map10-tight"]  # natural order


def _schema() -> dict:
    return json.loads(
        resources.files("symnav.assets.schema").joinpath("track.schema.json").read_text()
    )


def test_names_in_natural_order():
    assert builtin.names() == NAMES


@pytest.mark.parametrize("name", NAMES)
def test_builtin_is_valid(name):
    track = track_file.load(name)
    assert track.name == name
    assert track.description
    assert track.size[0] <= 1200 and track.size[1] <= 800
    assert track.lane_width == 80
    assert 20 <= track.goal.radius <= 40
    assert is_reachable(track, CarFootprint())
    car = box_corners(*track.start.position, track.start.heading, 40.0, 20.0)
    assert not box_touches_segments(car, track.segments()).any()
    for line in track.walls:  # horizontal and vertical walls, like the paper's maps
        for (ax, ay), (bx, by) in zip(line[:-1], line[1:]):
            assert ax == bx or ay == by


def test_difficulty_rises():
    tracks = {name: track_file.load(name) for name in NAMES}
    assert tracks["map1"].obstacles == () and len(tracks["map1"].walls) == 4
    assert all(not tracks[f"map{i}"].obstacles for i in range(1, 6))
    assert len(tracks["map6"].obstacles) >= 4
    assert len(tracks["map10"].obstacles) > len(tracks["map6"].obstacles)
    for number in (7, 8, 9):
        assert "generate(seed=" in tracks[f"map{number}"].description


def test_schema_is_draft_2020_12():
    schema = _schema()
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    top = set(schema["properties"])
    assert top == {"format", "name", "description", "size", "lane_width", "start", "goal",
                   "walls", "obstacles"}  # fmt: skip
    assert set(schema["required"]) == {"format", "size", "start", "goal", "walls"}


def test_schema_accepts_every_builtin_and_rejects_bad_files():
    import jsonschema  # a test extra: a missing one fails here, it does not skip

    schema = _schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    for name in NAMES:
        data = yaml.safe_load(builtin.resolve(name).read_text(encoding="utf-8"))
        assert list(validator.iter_errors(data)) == [], name
    data = yaml.safe_load(builtin.resolve("map1").read_text(encoding="utf-8"))
    for bad in ({**data, "colour": "red"}, {**data, "size": [1000]},
                {**data, "goal": {"position": [1, 2], "radius": 0}},
                {**data, "walls": [[[20, 110]]]}):  # fmt: skip
        assert list(validator.iter_errors(bad)), bad


@pytest.mark.parametrize(
    ("text", "path_like"),
    [("map1", False), ("nope", False), ("map1.yaml", True), ("a/map1", True), ("x.YML", True)],
)
def test_looks_like_path(text, path_like):
    assert builtin.looks_like_path(text) is path_like


def test_resolve_and_is_builtin_agree():
    assert builtin.is_builtin("map6") and builtin.resolve("map6").is_file()
    for text in ("nope", "map6.yaml", "./map6"):
        assert not builtin.is_builtin(text)
        assert builtin.resolve(text) == Path(text)


def test_missing_names_every_builtin():
    message = builtin.missing("nope")
    assert message.startswith("no built-in track or file named 'nope' (built-ins: map1, map2")
    assert message.endswith("map10, map10-tight)")
    assert builtin.missing("nope.yaml") == "cannot read: the file does not exist"
