"""Track format 1: round trips, and one test per kind of bad input (message and line)."""

from __future__ import annotations

import re

import pytest

from symnav.tracks import builtin
from symnav.tracks.track_file import (
    MAX_SEGMENTS,
    TrackFormatError,
    TrackNotFoundError,
    dumps,
    load,
    loads,
    save,
)

# Line numbers of the base document, used by the cases below.
BASE = """\
format: 1
name: t
size: [400, 200]
start: {position: [60, 100], heading: 0}
goal: {position: [340, 100], radius: 30}
walls:
  - [[20, 60], [380, 60]]
  - [[20, 140], [380, 140]]
obstacles:
  - {x: 200, y: 60, width: 20, height: 20}
"""


def edit(old: str, new: str) -> str:
    assert old in BASE
    return BASE.replace(old, new, 1)


def fail(text: str, source: str = "bad.yaml") -> TrackFormatError:
    with pytest.raises(TrackFormatError) as info:
        loads(text, source)
    return info.value


def test_base_document_is_valid():
    track = loads(BASE, "t.yaml")
    assert track.name == "t"
    assert track.size == (400.0, 200.0)
    assert len(track.segments()) == 2 + 4 + 4


@pytest.mark.parametrize("name", builtin.names())
def test_round_trip_of_every_builtin(name, tmp_path):
    track = load(name)
    text = dumps(track)
    assert loads(text) == track
    assert dumps(loads(text)) == text
    # The shipped files are in the canonical form that save writes.
    assert builtin.resolve(name).read_text(encoding="utf-8") == text
    save(track, tmp_path / f"{name}.yaml")
    assert load(tmp_path / f"{name}.yaml") == track


def test_round_trip_keeps_fractions_and_defaults(tmp_path):
    text = edit("start: {position: [60, 100], heading: 0}",
                "start: {position: [60.25, 100.5], heading: -12.5}")  # fmt: skip
    text = text.replace("name: t\n", "")
    track = loads(text, str(tmp_path / "corridor.yaml"))
    assert track.name == "corridor"
    assert track.lane_width == 80.0
    assert track.start.position == (60.25, 100.5)
    assert loads(dumps(track)) == track


def test_error_message_form():
    error = fail(edit("heading: 0", "heading: fast"), "some/dir/bad.yaml")
    assert re.fullmatch(r"some/dir/bad\.yaml:4:\d+: start\.heading: .+ \(got .+\)", str(error))
    assert (error.source, error.line, error.path) == ("some/dir/bad.yaml", 4, ("start", "heading"))


# (case id, text, line, expected start of "field: message").
BAD = [
    ("unknown key", BASE + "colour: red\n", 11, "colour: unknown key (allowed: "),
    ("unknown nested key", edit("radius: 30}", "radius: 30, r: 1}"), 5,
     "goal.r: unknown key (allowed: position, radius)"),
    ("missing key", edit("goal: {position: [340, 100], radius: 30}\n", ""), 1,
     "goal: missing (required: format, size, start, goal, walls)"),
    ("missing nested key", edit("{x: 200, y: 60, width: 20, height: 20}",
                                "{x: 200, y: 60, width: 20}"), 10,
     "obstacles[0].height: missing (required: x, y, width, height)"),
    ("wrong type", edit("size: [400, 200]", "size: big"), 3,
     "size: expected a list of numbers (got 'big')"),
    ("wrong type number", edit("radius: 30", "radius: '30'"), 5,
     "goal.radius: expected a number (got '30')"),
    ("boolean is not a number", edit("heading: 0", "heading: true"), 4,
     "start.heading: expected a number (got True)"),
    ("NaN", edit("heading: 0", "heading: .nan"), 4,
     "start.heading: expected a finite number (got nan)"),
    ("inf", edit("[380, 60]]", "[.inf, 60]]"), 7,
     "walls[0][1][0]: expected a finite number (got inf)"),
    ("huge integer", edit("heading: 0", "heading: 1" + "0" * 400), 4,
     "start.heading: number too large (got '1000000000000000000000000000000000000000'...)"),
    ("point outside the world", edit("position: [340, 100]", "position: [440, 100]"), 5,
     "goal.position: point outside the world 0..400 x 0..200 (got [440, 100])"),
    ("wall point outside the world", edit("[[20, 140], [380, 140]]", "[[20, 140], [380, 240]]"),
     8, "walls[1][1]: point outside the world"),
    ("polyline of one point", edit("[[20, 140], [380, 140]]", "[[20, 140]]"), 8,
     "walls[1]: a wall needs at least two points (got 1)"),
    ("point of three numbers", edit("[[20, 60], [380, 60]]", "[[20, 60, 0], [380, 60]]"), 7,
     "walls[0][0]: expected a list of 2 numbers (got [20, 60, 0])"),
    ("zero-length segment", edit("[[20, 140], [380, 140]]", "[[20, 140], [20, 140]]"), 8,
     "walls[1][1]: zero-length segment (got [20.0, 140.0] twice)"),
    ("zero obstacle size", edit("width: 20", "width: 0"), 10,
     "obstacles[0].width: must be > 0 (got 0)"),
    ("negative obstacle size", edit("height: 20", "height: -5"), 10,
     "obstacles[0].height: must be > 0 (got -5)"),
    ("obstacle outside the world", edit("{x: 200, y: 60,", "{x: 390, y: 60,"), 10,
     "obstacles[0]: obstacle outside the world (got x=390, y=60, width=20, height=20)"),
    ("non-positive world size", edit("size: [400, 200]", "size: [400, 0]"), 3,
     "size[1]: must be > 0 px (got 0)"),
    ("unsupported format version", edit("format: 1", "format: 2"), 1,
     "format: unsupported format version (expected 1, got 2)"),
    ("format version as a string", edit("format: 1", "format: !!str 1"), 1,
     "format: the version must be the number 1 (got '1')"),
    ("format version as a float", edit("format: 1", "format: 1.0"), 1,
     "format: the version must be the number 1 (got 1.0)"),
    ("duplicate key", BASE + "name: u\n", 11, "name: duplicate key"),
    ("start footprint touches a wall", edit("position: [60, 100]", "position: [60, 68]"), 4,
     "start: the car's 40x20 px footprint at the start touches a wall or obstacle "
     "(got position [60.0, 68.0], heading 0)"),
    ("start footprint touches an obstacle", edit("{x: 200, y: 60,", "{x: 70, y: 85,"), 4,
     "start: the car's 40x20 px footprint at the start touches a wall or obstacle"),
    ("start footprint inside an obstacle", edit("{x: 200, y: 60, width: 20, height: 20}",
                                                "{x: 30, y: 80, width: 70, height: 40}"), 4,
     "start: the car's 40x20 px footprint at the start touches a wall or obstacle "
     "(got position [60.0, 100.0], heading 0)"),
    ("goal inside an obstacle", edit("{x: 200, y: 60,", "{x: 330, y: 90,"), 5,
     "goal: the goal lies inside an obstacle (got goal at [340.0, 100.0], obstacles[0] at "
     "x=330, y=90, width=20, height=20)"),
    ("unreachable goal", BASE + "  - {x: 250, y: 60, width: 10, height: 80}\n", 5,
     "goal: the goal cannot be reached from the start by a car 20 px wide "
     "(got goal at [340.0, 100.0])"),
    ("gap narrower than the car", BASE + "  - {x: 250, y: 60, width: 10, height: 62}\n", 5,
     "goal: the goal cannot be reached from the start by a car 20 px wide"),
    ("YAML syntax error", edit("name: t", "name: t: u"), 2,
     "YAML syntax error: mapping values are not allowed here"),
    ("YAML syntax error, unclosed list", edit("size: [400, 200]", "size: [400, 200"), 4,
     "YAML syntax error: expected ',' or ']'"),
    ("python tag", edit("name: t", "name: !!python/object/apply:os.system ['echo hi']"), 2,
     "name: unsupported YAML tag (got tag:yaml.org,2002:python/object/apply:os.system)"),
    ("python object", edit("  - {x: 200", "  - !!python/object:tracks.model.Obstacle {x: 200"),
     10, "obstacles[0]: unsupported YAML tag (got tag:yaml.org,2002:python/object:"),
    ("merge key", edit("goal: {", "goal: {<<: {radius: 3}, "), 5,
     "goal: merge keys (<<) are not supported"),
    ("empty document", "", 1, "expected a mapping (got None)"),
    ("list document", "- 1\n- 2\n", 1, "expected a mapping (got [1, 2])"),
]  # fmt: skip


@pytest.mark.parametrize(("text", "line", "expected"), [c[1:] for c in BAD],
                         ids=[c[0] for c in BAD])  # fmt: skip
def test_bad_input(text, line, expected):
    error = fail(text)
    assert error.line == line, str(error)
    assert re.match(r"bad\.yaml:\d+:\d+: ", str(error))
    assert str(error).split(": ", 1)[1].startswith(expected), str(error)


INSIDE = """\
format: 1
size: [600, 400]
start: {position: [250, 200], heading: 0}
goal: {position: [350, 200], radius: 20}
walls: []
obstacles:
  - {x: 200, y: 100, width: 200, height: 200}
"""


def test_start_and_goal_inside_one_obstacle_are_refused():
    """The reviewer's track: start and goal both inside a 200 x 200 px obstacle."""
    error = fail(INSIDE)
    assert (error.line, error.path) == (3, ("start",))
    assert "touches a wall or obstacle" in str(error)
    error = fail(INSIDE.replace("position: [250, 200]", "position: [100, 200]"))
    assert (error.line, error.path) == (4, ("goal",))
    assert "the goal lies inside an obstacle (got goal at [350.0, 200.0]" in str(error)


def test_goal_on_an_obstacle_edge_is_not_inside():
    track = loads(edit("{x: 200, y: 60,", "{x: 340, y: 90,"))  # goal centre at x = 340
    assert track.obstacles[0].x == track.goal.position[0]


def test_billion_laughs_is_bounded():
    levels = ['a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for prev, name in zip("abcdefgh", "bcdefghi"):
        levels.append(f"{name}: &{name} [" + ", ".join([f"*{prev}"] * 9) + "]")
    text = "\n".join(levels) + "\n"  # 9**9 = 387 million strings once expanded
    error = fail(text)
    assert "document too large (more than 80000 keys and values)" in str(error)
    assert error.line == 1  # the innermost list, reached through the aliases
    assert error.path[0] == "f"  # 9**6 > 80000: expansion stops inside the sixth level


def test_too_many_wall_segments():
    points = ", ".join(f"[{20 + k % 2}, {60 + k % 3}]" for k in range(MAX_SEGMENTS + 2))
    error = fail(edit("  - [[20, 60], [380, 60]]", f"  - [{points}]"))
    assert error.line == 7
    assert str(error).split(": ", 1)[1] == (
        f"walls[0]: too many wall segments (more than {MAX_SEGMENTS})"
    )


def test_too_many_segments_with_obstacles():
    many = "".join(f"  - {{x: {k % 300}, y: 160, width: 1, height: 1}}\n" for k in range(2500))
    error = fail(edit("  - {x: 200, y: 60, width: 20, height: 20}\n", many))
    # 2 wall segments + 4 per obstacle: obstacle 2499 (line 10 + 2499) is one too many.
    assert error.line == 10 + 2499
    assert "obstacles[2499]: too many segments (more than 10000)" in str(error)


def test_date_like_name_is_text():
    assert loads(edit("name: t", "name: 2024-01-01")).name == "2024-01-01"
    assert "name: '2024-01-01'" in dumps(loads(edit("name: t", "name: 2024-01-01")))


def test_missing_file_is_a_located_error(tmp_path):
    with pytest.raises(TrackFormatError) as info:
        load(tmp_path / "nope.yaml")
    assert str(info.value).startswith(
        f"{tmp_path / 'nope.yaml'}: cannot read: the file does not exist"
    )


def test_not_utf8(tmp_path):
    path = tmp_path / "latin1.yaml"
    path.write_bytes(BASE.replace("name: t", "name: caf\xe9").encode("latin-1"))
    with pytest.raises(TrackFormatError, match=r"latin1.yaml:2:10: not UTF-8 text \(byte 0xe9\)$"):
        load(path)


def test_builtin_found_from_any_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert load("map1").name == "map1"


def test_playable_false_skips_only_the_playability_checks():
    text = dumps(load("map1")).replace("position: [60, 140]", "position: [60, 105]")
    with pytest.raises(TrackFormatError, match="start: the car's 40x20 px footprint"):
        loads(text)
    assert loads(text, playable=False).start.position == (60.0, 105.0)
    with pytest.raises(TrackFormatError, match=r"radius: must be > 0 \(got 0\)$"):
        loads(text.replace("radius: 30", "radius: 0"), playable=False)


def test_misspelt_name_lists_the_builtins(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no file called 'nope' here
    with pytest.raises(TrackNotFoundError) as info:
        load("nope")
    listed = ", ".join([*(f"map{i}" for i in range(1, 11)), "map10-tight"])
    assert str(info.value) == f"no built-in track or file named 'nope' (built-ins: {listed})"
    assert isinstance(info.value, TrackFormatError)


@pytest.mark.parametrize("name", ["nope.yaml", "tracks/nope", "nope.YML"])
def test_missing_path_says_the_file_does_not_exist(tmp_path, monkeypatch, name):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(TrackFormatError) as info:
        load(name)
    assert not isinstance(info.value, TrackNotFoundError)
    assert str(info.value) == f"{name}: cannot read: the file does not exist"


def test_a_file_without_suffix_is_still_read(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine").write_text(BASE, encoding="utf-8")
    assert load("mine").name == "t"


def test_other_read_errors_keep_their_reason(tmp_path):
    with pytest.raises(TrackFormatError, match=r": is a folder, not a file$"):
        load(tmp_path)


def test_a_track_far_over_the_value_bound_is_refused_where_the_bound_is_crossed(tmp_path):
    """100,000 obstacles (4 MB): refused at the 80,001st value, counted before any is built."""
    from symnav.tracks import track_file
    from symnav.tracks.track_file import MAX_TRACK_NODES

    base = track_file.dumps(track_file.load("map1")).replace("obstacles: []\n", "")
    rows = "".join(
        f"- {{x: {20 + i % 900}, y: 110, width: 5, height: 5}}\n" for i in range(100_000)
    )
    path = tmp_path / "big.yaml"
    path.write_text(base + "obstacles:\n" + rows)
    with pytest.raises(track_file.TrackFormatError) as error:
        track_file.load(path)
    message = f"document too large (more than {MAX_TRACK_NODES} keys and values)"
    assert str(error.value).endswith(message)
    assert MAX_TRACK_NODES == 80_000
