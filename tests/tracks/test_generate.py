"""The random track generator: valid, solvable, deterministic, varied."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest

from symnav.tracks import builtin, track_file
from symnav.tracks.generate import corridor_track, corridor_walls, generate, split_walls
from symnav.tracks.model import CarFootprint, Obstacle
from symnav.tracks.progress import is_reachable

SEEDS = range(30)


@pytest.fixture(scope="module")
def generated() -> dict[int, str]:
    return {seed: track_file.dumps(generate(seed)) for seed in SEEDS}


def _turns(track) -> tuple[int, int]:
    match = re.search(r"(\d+) left turns?, (\d+) right turns?", track.description)
    assert match, track.description
    return int(match[1]), int(match[2])


def _on_a_wall(ob: Obstacle, segments: np.ndarray) -> bool:
    """True when one side of the obstacle lies along an axis-aligned wall segment."""
    x0, y0, x1, y1 = ob.x, ob.y, ob.x + ob.width, ob.y + ob.height
    for ax, ay, bx, by in segments:
        if ay == by and ay in (y0, y1) and min(ax, bx) <= x0 and x1 <= max(ax, bx):
            return True
        if ax == bx and ax in (x0, x1) and min(ay, by) <= y0 and y1 <= max(ay, by):
            return True
    return False


@pytest.mark.parametrize("seed", SEEDS)
def test_valid_and_deterministic(seed, generated):
    text = generated[seed]
    track = track_file.loads(
        text, f"random-{seed}.yaml"
    )  # full validation, start footprint, solvable
    assert track_file.dumps(generate(seed)) == text
    assert track == generate(seed)
    left, right = _turns(track)
    assert left >= 1 and right >= 1
    assert track.obstacles
    assert track.size[0] <= 1200 and track.size[1] <= 800
    assert f"generate(seed={seed})" in track.description


@pytest.mark.parametrize("seed", SEEDS[:10])
def test_obstacles_stand_on_walls_and_leave_room(seed):
    track = generate(seed)
    walls = np.array([(*a, *b) for a, b in track.walls])
    for ob in track.obstacles:
        assert _on_a_wall(ob, walls), ob
        assert not track.goal.contains(ob.x + ob.width / 2, ob.y + ob.height / 2)
    # Every gap is at least the car's width + 20 px: a car 30 px wide still gets through
    # (the check's 5 px grid needs a free band a cell or two wide).
    assert is_reachable(track, CarFootprint(width=30.0))


def test_walls_are_axis_aligned(generated):
    for text in generated.values():
        for (ax, ay), (bx, by) in track_file.loads(text).walls:
            assert ax == bx or ay == by


def test_different_seeds_differ(generated):
    assert len(set(generated.values())) == len(generated)
    walls = {track_file.loads(t).walls for t in generated.values()}
    assert len(walls) == len(generated)


def test_seed_from_numpy_integer():
    assert track_file.dumps(generate(np.int64(5))) == track_file.dumps(generate(5))


def test_other_lattices_and_name():
    small = generate(3, cols=6, rows=4, name="small")
    assert small.name == "small"
    assert small.size == (6 * 80 + 40, 4 * 80 + 40)
    assert "cols=6, rows=4" in small.description
    track_file.loads(track_file.dumps(small))
    bare = generate(4, obstacle_rate=0.0)
    assert bare.obstacles == ()
    track_file.loads(track_file.dumps(bare))


def test_bad_arguments():
    with pytest.raises(ValueError, match="at least 4 x 4"):
        generate(0, cols=3)
    with pytest.raises(ValueError, match="no room for obstacles"):
        generate(0, lane_width=40.0)


def test_many_segments_for_benchmarks():
    plain = generate(1)
    track = generate(1, min_segments=501)
    assert len(track.segments()) >= 501 > len(plain.segments())
    assert track_file.loads(track_file.dumps(track)) == track
    assert "generate(seed=1, min_segments=501)" in track.description
    # The same geometry: each wall keeps its ends and its pieces stay on its line.
    assert [(w[0], w[-1]) for w in track.walls] == [(w[0], w[-1]) for w in plain.walls]
    for wall in track.walls:
        xs, ys = zip(*wall)
        assert len(set(xs)) == 1 or len(set(ys)) == 1
    assert (track.obstacles, track.start, track.goal) == (plain.obstacles, plain.start, plain.goal)


def test_split_walls_leaves_enough_alone(corridor):
    assert split_walls(corridor, 3) is corridor
    split = split_walls(corridor, 100)
    assert len(split.segments()) >= 100
    assert len(split.segments()) - 4 == sum(len(w) - 1 for w in split.walls)


@pytest.mark.parametrize("number", [7, 8, 9])
def test_maps_7_to_9_are_generator_output(number):
    track = track_file.load(f"map{number}")
    seed = int(re.search(r"generate\(seed=(\d+)\)", track.description)[1])
    expected = replace(generate(seed), name=f"map{number}")
    assert track_file.dumps(expected) == builtin.resolve(f"map{number}").read_text(encoding="utf-8")


def test_corridor_walls_close_the_path():
    # An L: three cells right, then two down; 80 px cells, lattice at (20, 20).
    path = [(0, 0), (1, 0), (2, 0), (2, 1), (2, 2)]
    walls = set(corridor_walls(path))
    assert ((20.0, 20.0), (260.0, 20.0)) in walls  # the top, merged over three cells
    assert ((20.0, 20.0), (20.0, 100.0)) in walls  # the start is closed behind the car
    assert ((180.0, 260.0), (260.0, 260.0)) in walls  # the goal end is closed
    assert ((20.0, 100.0), (180.0, 100.0)) in walls  # inner side of the turn
    assert len(walls) == 6


def test_corridor_walls_part_stretches_side_by_side():
    # A U: right along row 0, down, back left along row 1: a thin wall parts the two lanes.
    path = [(0, 0), (1, 0), (2, 0), (2, 1), (1, 1), (0, 1)]
    walls = set(corridor_walls(path))
    assert ((20.0, 100.0), (180.0, 100.0)) in walls
    room = set(corridor_walls(path, rooms=[[(1, 0), (2, 0), (1, 1), (2, 1)]]))
    assert ((20.0, 100.0), (100.0, 100.0)) in room  # the room opens the end of the thin wall


def test_corridor_track_pose():
    track = corridor_track("t", [(0, 0), (0, 1), (0, 2), (1, 2), (2, 2)])
    assert track.start.position == (60.0, 60.0)
    assert track.start.heading_deg == 90.0
    assert track.goal.position == (220.0, 220.0)
    track_file.loads(track_file.dumps(track))
