"""The random track generator: valid, solvable, deterministic, varied."""

from __future__ import annotations

import importlib
import re
from dataclasses import replace

import numpy as np
import pytest

from symnav.tracks import builtin, track_file
from symnav.tracks.corridor import corridor_track, corridor_walls, split_walls
from symnav.tracks.generate import generate, narrowest_lane
from symnav.tracks.model import CarFootprint, Obstacle, ParamError, Track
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


# --- The options for varied tracks: lane_widths, branches, steps, obstacles_both_sides ---

OPTIONS = {
    "lane_widths": {"lane_widths": (70.0, 120.0)},
    "branches": {"branches": 3},
    "steps": {"steps": 4},
    "both_sides": {"obstacles_both_sides": True},
    "combined": {
        "lane_widths": (72.0, 110.0),
        "branches": 2,
        "steps": 2,
        "obstacles_both_sides": True,
    },
}
CALLS = {
    "lane_widths": "lane_widths=(70, 120)",
    "branches": "branches=3",
    "steps": "steps=4",
    "both_sides": "obstacles_both_sides=True",
    "combined": "lane_widths=(72, 110), branches=2, steps=2, obstacles_both_sides=True",
}
MARGIN = 20.0
STEPS = ((1, 0), (0, 1), (-1, 0), (0, -1))


@pytest.fixture(scope="module")
def varied() -> dict[str, dict[int, tuple[str, Track]]]:
    """label -> seed -> (YAML text, the track read back from it with full validation: the start
    footprint is clear, the goal lies in no obstacle and the default car can reach it)."""
    varied = {}
    for label, kw in OPTIONS.items():
        texts = {seed: track_file.dumps(generate(seed, **kw)) for seed in SEEDS}
        varied[label] = {s: (t, track_file.loads(t, f"random-{s}.yaml")) for s, t in texts.items()}
    return varied


def _tracks(varied, *labels: str) -> list[tuple[dict, Track]]:
    """(options, track) of every seed for the given option sets."""
    return [(OPTIONS[label], varied[label][seed][1]) for label in labels for seed in SEEDS]


def _corridor_graph(track) -> tuple[dict, tuple, tuple]:
    """The corridor as a graph of lattice cells, rebuilt from the walls alone: the cells reached
    from the start cell through cell edges no wall covers, each with its open neighbours;
    also the start and goal cells."""
    size = track.lane_width
    cols = round((track.size[0] - 2 * MARGIN) / size)
    rows = round((track.size[1] - 2 * MARGIN) / size)

    def index(v: float) -> int:
        q = (v - MARGIN) / size
        assert abs(q - round(q)) < 1e-9, v  # every wall lies on the lattice
        return round(q)

    closed = set()  # ("h", lattice line y, column) or ("v", lattice line x, row)
    for line in track.walls:
        for (ax, ay), (bx, by) in zip(line[:-1], line[1:]):
            if ay == by:
                lo, hi = sorted((index(ax), index(bx)))
                closed.update(("h", index(ay), i) for i in range(lo, hi))
            else:
                lo, hi = sorted((index(ay), index(by)))
                closed.update(("v", index(ax), j) for j in range(lo, hi))

    def cell(p) -> tuple[int, int]:
        return int((p[0] - MARGIN) // size), int((p[1] - MARGIN) // size)

    start = cell(track.start.position)
    graph = {start: set()}
    todo = [start]
    while todo:
        c, r = todo.pop()
        for dc, dr in STEPS:
            n = (c + dc, r + dr)
            edge = ("v", max(c, n[0]), r) if dc else ("h", max(r, n[1]), c)
            if 0 <= n[0] < cols and 0 <= n[1] < rows and edge not in closed:
                graph[(c, r)].add(n)
                if n not in graph:
                    graph[n] = set()
                    todo.append(n)
    return graph, start, cell(track.goal.position)


def _main_path(graph: dict, start: tuple, goal: tuple) -> list[tuple[int, int]]:
    """The cells from start to goal in a tree-shaped corridor."""
    parent = {start: None}
    todo = [start]
    while todo:
        a = todo.pop()
        for b in graph[a]:
            if b not in parent:
                parent[b] = a
                todo.append(b)
    path = [goal]
    while parent[path[-1]] is not None:
        path.append(parent[path[-1]])
    return path[::-1]


def _legs(path) -> list[tuple[tuple[int, int], int]]:
    """(step, cells moved) of each straight leg along a path."""
    legs: list[list] = []
    for a, b in zip(path, path[1:]):
        step = (b[0] - a[0], b[1] - a[1])
        if legs and legs[-1][0] == step:
            legs[-1][1] += 1
        else:
            legs.append([step, 1])
    return [(step, n) for step, n in legs]


@pytest.mark.slow
@pytest.mark.parametrize("label", list(OPTIONS))
def test_options_valid_and_deterministic(label, varied):
    texts = {seed: text for seed, (text, _) in varied[label].items()}
    assert len(set(texts.values())) == len(texts)
    for seed, (_, track) in varied[label].items():  # read back with full validation
        assert f"generate(seed={seed}, {CALLS[label]})" in track.description
        left, right = _turns(track)
        assert left >= 1 and right >= 1
    for seed in SEEDS[:4]:
        assert track_file.dumps(generate(seed, **OPTIONS[label])) == texts[seed]


def test_default_corridor_is_one_path(generated):
    for text in generated.values():
        track = track_file.loads(text, playable=False)  # validated in test_valid_and_deterministic
        graph, start, goal = _corridor_graph(track)
        assert sorted(len(n) for n in graph.values())[-1] == 2
        path = _main_path(graph, start, goal)
        assert len(path) == len(graph)
        assert min(n for _, n in _legs(path)) >= 2  # no one-cell legs without `steps`


@pytest.mark.slow
def test_lane_widths_are_drawn_from_the_range(varied):
    widths = set()
    for kw, track in _tracks(varied, "lane_widths", "combined"):
        low, high = kw["lane_widths"]
        w = track.lane_width
        assert low <= w <= high and w == int(w)
        assert f"lane {w:g} px" in track.description
        assert track.size == (2 * MARGIN + 14 * w, 2 * MARGIN + 9 * w)
        _corridor_graph(track)  # every wall on the lattice of that width
        for ob in track.obstacles:  # obstacles scale with the lane and still leave the gap
            assert min(ob.width, ob.height) <= w - 20 - 35
        widths.add(w)
    assert len(widths) > 10
    # A range holding no whole pixel gives a fractional width.
    track = generate(2, lane_widths=(80.2, 80.7))
    assert 80.2 <= track.lane_width <= 80.7
    track_file.loads(track_file.dumps(track))


def test_branches_are_dead_ends_at_t_junctions(varied):
    lengths = []
    for kw, track in _tracks(varied, "branches", "combined"):
        graph, start, goal = _corridor_graph(track)
        degree = {cell: len(n) for cell, n in graph.items()}
        # A tree: one route to the goal, whatever the branches.
        assert sum(degree.values()) // 2 == len(graph) - 1
        assert degree[start] == 1 and degree[goal] == 1
        dead_ends = [c for c, d in degree.items() if d == 1 and c not in (start, goal)]
        junctions = [c for c, d in degree.items() if d == 3]
        assert len(dead_ends) == len(junctions) == kw["branches"], track.description
        assert max(degree.values()) == 3
        assert f"{kw['branches']} dead ends" in track.description
        path = _main_path(graph, start, goal)
        on_path = set(path)
        for junction in junctions:
            k = path.index(junction)
            came = (junction[0] - path[k - 1][0], junction[1] - path[k - 1][1])
            goes = (path[k + 1][0] - junction[0], path[k + 1][1] - junction[1])
            (side,) = graph[junction] - {path[k - 1], path[k + 1]}
            # A T: the path turns, and the branch leaves the other way; straight ahead is wall.
            assert came != goes
            assert (side[0] - junction[0], side[1] - junction[1]) == (-goes[0], -goes[1])
            # The branch touches the path only at its junction.
            cells, todo = {side}, [side]
            while todo:
                for n in graph[todo.pop()] - {junction}:
                    assert n not in on_path
                    if n not in cells:
                        cells.add(n)
                        todo.append(n)
            lengths.append(len(cells))
        assert not any(track.goal.contains(*_centre(c, track)) for c in dead_ends)
    assert max(lengths) <= 4
    assert sum(n >= 2 for n in lengths) >= 0.9 * len(lengths)


def _centre(cell, track):
    return (
        MARGIN + (cell[0] + 0.5) * track.lane_width,
        MARGIN + (cell[1] + 0.5) * track.lane_width,
    )


def test_steps_are_one_cell_legs_in_staircases(varied):
    for kw, track in _tracks(varied, "steps", "combined"):
        graph, start, goal = _corridor_graph(track)
        legs = _legs(_main_path(graph, start, goal))
        assert sum(n == 1 for _, n in legs) == 2 * kw["steps"], track.description
        assert f"{kw['steps']} one-cell steps" in track.description
        k = 0
        while k < len(legs):
            if legs[k][1] != 1:
                k += 1
                continue
            end = k
            while end < len(legs) and legs[end][1] == 1:
                end += 1
            stair = [step for step, _ in legs[k:end]]
            # Side, on, side, on...: the turns alternate and the staircase keeps the heading of
            # the straight run before it, which is followed by a straight run.
            assert len(stair) % 2 == 0 and 0 < k and end < len(legs)
            assert set(stair[1::2]) == {legs[k - 1][0]} and len(set(stair[0::2])) == 1
            k = end


def _walls_against(ob: Obstacle, segments: np.ndarray) -> set[str]:
    """Which walls an obstacle stands against: the sides of it that lie along a wall segment."""
    x0, y0, x1, y1 = ob.x, ob.y, ob.x + ob.width, ob.y + ob.height
    sides = set()
    for ax, ay, bx, by in segments:
        if ay == by and min(ax, bx) <= x0 and x1 <= max(ax, bx):
            sides |= {"top"} if ay == y0 else {"bottom"} if ay == y1 else set()
        if ax == bx and min(ay, by) <= y0 and y1 <= max(ay, by):
            sides |= {"left"} if ax == x0 else {"right"} if ax == x1 else set()
    return sides


def test_obstacles_on_both_walls(varied, generated):
    pairs = singles = 0
    walls_seen = set()
    for _, track in _tracks(varied, "both_sides", "combined"):
        lane = track.lane_width
        segments = np.array([(*a, *b) for a, b in track.walls])
        by_cell: dict[tuple[int, int], list[Obstacle]] = {}
        for ob in track.obstacles:
            assert _on_a_wall(ob, segments), ob
            cell = (int((ob.x - MARGIN) // lane), int((ob.y - MARGIN) // lane))
            by_cell.setdefault(cell, []).append(ob)
        for obs in by_cell.values():
            assert len(obs) <= 2
            sides = [_walls_against(ob, segments) for ob in obs]
            assert all(len(s) == 1 for s in sides)
            walls_seen |= set.union(*sides)
            if len(obs) == 1:
                singles += 1
                continue
            pairs += 1
            (a,), (b,) = sides
            assert {a, b} in ({"left", "right"}, {"top", "bottom"})
            across = [ob.width if a in ("left", "right") else ob.height for ob in obs]
            assert sum(across) <= lane - 20 - 35  # the straight band beside both is >= 55 px
    assert pairs >= 20 and singles >= 20
    assert walls_seen == {"left", "right", "top", "bottom"}
    for text in generated.values():  # without the option, one obstacle per cell
        cells = [(o.x // 80, o.y // 80) for o in track_file.loads(text, playable=False).obstacles]
        assert len(cells) == len(set(cells))


def test_options_record_themselves_with_min_segments():
    track = generate(3, branches=1, min_segments=600)
    assert "generate(seed=3, min_segments=600, branches=1)" in track.description
    assert len(track.segments()) >= 600
    track_file.loads(track_file.dumps(track))


def test_small_lattice_with_options():
    track = generate(5, cols=6, rows=5, branches=1, steps=1, obstacles_both_sides=True)
    assert "cols=6, rows=5, branches=1, steps=1, obstacles_both_sides=True" in track.description
    track_file.loads(track_file.dumps(track))


def test_layouts_that_fail_validation_are_drawn_again(monkeypatch):
    module = importlib.import_module("symnav.tracks.generate")
    real = module._problem
    seen = []

    def reject_two(track, footprint):
        seen.append(track)
        return "rejected for the test" if len(seen) <= 2 else real(track, footprint)

    monkeypatch.setattr(module, "_problem", reject_two)
    track = generate(4, branches=1)
    assert len(seen) == 3 and track == seen[2] and seen[0] != seen[2]
    assert track_file.dumps(track) == track_file.dumps(track_file.loads(track_file.dumps(track)))
    monkeypatch.setattr(module, "_problem", lambda track, footprint: "always rejected")
    with pytest.raises(ValueError, match="failed validation: always rejected"):
        generate(4, steps=1)


def test_bad_option_arguments():
    with pytest.raises(ValueError, match="0 < low <= high"):
        generate(0, lane_widths=(120.0, 70.0))
    with pytest.raises(ValueError, match="two numbers"):
        generate(0, lane_widths=(80.0,))
    with pytest.raises(ValueError, match="lane_widths: the low end 60 px leaves no room"):
        generate(0, lane_widths=(60.0, 100.0))
    with pytest.raises(ValueError, match="not both"):
        generate(0, lane_width=90.0, lane_widths=(80.0, 100.0))
    with pytest.raises(ValueError, match="larger than the largest world"):
        generate(0, cols=60, rows=60, lane_widths=(80.0, 100.0))
    for option, value in (("branches", -1), ("steps", 51), ("branches", 1.5), ("steps", True)):
        with pytest.raises(ValueError, match=option):
            generate(0, **{option: value})
    with pytest.raises(ValueError, match="no valid track found for seed 0 on a 4 x 4 lattice"):
        generate(0, cols=4, rows=4, branches=1)  # no turn between two-cell legs fits


NARROWEST = (
    "lane_widths: the low end 50 px leaves no room for obstacles; the narrowest lane the "
    "generator can use is 68.75 px (a gap of the car's width 20 px + gap_margin 35 px beside an "
    "obstacle 20 % of the lane deep)"
)


def test_the_narrowest_lane_is_named_and_is_itself_taken():
    with pytest.raises(ParamError) as caught:
        generate(1, lane_widths=(50.0, 70.0))
    assert caught.value.name == "lane_widths" and str(caught.value) == NARROWEST
    with pytest.raises(ParamError, match=r"^lane_width: 40 px leaves no room .* is 68\.75 px"):
        generate(0, lane_width=40.0)
    assert narrowest_lane() == 68.75  # (20 + 35) / (1 - 0.2)
    assert generate(1, lane_widths=(68.75, 68.75)).lane_width == 68.75
    with pytest.raises(ParamError, match="is 68.75 px"):
        generate(1, lane_widths=(68.74, 70.0))
    for width in (17.3, 21.0, 22.5, 33.0):  # to a hundredth of a pixel, and taken
        footprint = CarFootprint(width=width)
        least = narrowest_lane(footprint)
        assert least == round(least, 2)
        generate(1, lane_width=least, footprint=footprint)
        with pytest.raises(ParamError, match=f"is {least:g} px"):
            generate(1, lane_width=least - 0.01, footprint=footprint)


@pytest.mark.parametrize(
    "command, prefix",
    [
        (["tracks", "generate", "--seed", "1", "--lane-widths", "50,70"],
         "symnav: cannot generate that track: "),
        (["evaluate", "{run}", "--tracks", "generated:3,lane_widths=50-70"], "symnav: "),
        (["train", "--tracks", "generated:3,lane_widths=50-70", "--out", "{out}",
          "--generations", "1", "--workers", "1", "-q", "--no-record"],
         "symnav: train: track.names: "),
    ],
)  # fmt: skip
def test_every_command_names_the_narrowest_lane_in_one_line(
    command, prefix, capsys, tmp_path_factory, train_tiny_run
):
    from symnav.app.cli.main import main

    run = train_tiny_run(tmp_path_factory.mktemp("run") / "run") if "{run}" in command else None
    out = tmp_path_factory.mktemp("out") / "run"
    argv = [item.format(run=run, out=out) for item in command]
    capsys.readouterr()
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.err == prefix + NARROWEST + "\n"
    assert "Traceback" not in captured.err and captured.out == ""
