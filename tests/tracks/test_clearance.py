"""The obstacle rules of docs/tracks.md: the generator's four clauses, split in two.

Clauses 1, 2 and 4 (against a side wall in one cell, the gap, the spacing) are the clearance
rule, which every built-in test track map1 ... map10 obeys. Clause 3 (a straight stretch round
the obstacle) is the generator's placement rule, which map10 and the generator's output obey
and map6 breaks once. `map10-tight` breaks the clearance rule.

`clearances` measures each obstacle of a track geometrically: which side wall it stands
against, its lattice cell, the free gap straight across the lane from its free face to the
nearest wall segment or obstacle edge anywhere along its cell, and which clauses it breaks.
Nothing here knows a particular track: the lattice is the generator's (cells `lane_width` px
wide from `DEFAULT_MARGIN` px off the origin), the car's width and the margin are
`CarFootprint().width` and `DEFAULT_GAP_MARGIN`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest

from symnav.tracks import track_file
from symnav.tracks.corridor import DEFAULT_MARGIN, corridor_track
from symnav.tracks.generate import DEFAULT_GAP_MARGIN, generate
from symnav.tracks.model import CarFootprint, Obstacle, Point, Track

LEAST_GAP = CarFootprint().width + DEFAULT_GAP_MARGIN  # [px] free beside every obstacle: 55
TEST_TRACKS = [f"map{i}" for i in range(1, 11)]
CLEARANCE_RULE = (1, 2, 4)  # the clauses every test track obeys
PLACEMENT_RULE = (3,)  # the generator's placement of obstacles along the corridor
WHOLE_RULE = (1, 2, 3, 4)
EPS = 1e-9

Segment = tuple[Point, Point]
Problem = tuple[int, str]  # (clause, what is wrong)


@dataclass(frozen=True)
class Clearance:
    """One obstacle measured: `gap` [px] is free straight across the lane from its free face,
    everywhere along its cell (math.inf when it stands against no side wall); `problems` lists
    what breaks the rule, each with its clause, empty when it obeys all four."""

    index: int
    obstacle: Obstacle
    cell: tuple[int, int] | None  # (column, row) on the lattice
    gap: float
    problems: tuple[Problem, ...]

    def broken(self, clauses: tuple[int, ...] = WHOLE_RULE) -> tuple[str, ...]:
        """What breaks the given clauses."""
        return tuple(text for clause, text in self.problems if clause in clauses)


@dataclass(frozen=True)
class _Frame:
    """Coordinates along the lane and across it, from the side wall an obstacle stands on:
    across = 0 on that wall and grows into the lane."""

    along_x: bool  # the lane runs along x (the wall is horizontal)
    wall: float  # the wall's y (along_x) or x [px]
    inward: float  # +1 or -1: the sign of y (or x) into the lane

    def __call__(self, p: Point) -> tuple[float, float]:
        if self.along_x:
            return p[0], (p[1] - self.wall) * self.inward
        return p[1], (p[0] - self.wall) * self.inward


def _edges(points: tuple[Point, ...]) -> list[Segment]:
    return [(points[i], points[(i + 1) % len(points)]) for i in range(len(points))]


def _walls(track: Track) -> list[Segment]:
    """Every wall segment, the world border included."""
    rows = [(a, b) for line in track.walls for a, b in zip(line[:-1], line[1:])]
    return rows + _edges(track.border())


def _covered(frame: _Frame, walls: list[Segment], across: float, lo: float, hi: float) -> bool:
    """True when walls lying on the line `across` cover [lo, hi] along the lane unbroken."""
    spans = []
    for a, b in walls:
        (s, u), (t, v) = frame(a), frame(b)
        if abs(u - across) < EPS and abs(v - across) < EPS:
            spans.append((min(s, t), max(s, t)))
    reach = lo
    for s, t in sorted(spans):
        if s > reach + EPS:
            break
        reach = max(reach, t)
    return reach >= hi - EPS


def _clip(frame: _Frame, seg: Segment, lo: float, hi: float):
    """The part of `seg` whose along coordinate lies in [lo, hi], as two (along, across)
    points, or None when no part of it with positive length along the lane lies there (a piece
    straight across the lane counts when it lies strictly between lo and hi)."""
    (s0, u0), (s1, u1) = frame(seg[0]), frame(seg[1])
    if abs(s1 - s0) < EPS:
        return ((s0, u0), (s1, u1)) if lo + EPS < s0 < hi - EPS else None
    t0, t1 = sorted(((lo - s0) / (s1 - s0), (hi - s0) / (s1 - s0)))
    t0, t1 = max(t0, 0.0), min(t1, 1.0)
    if t1 - t0 < EPS:
        return None
    return tuple((s0 + (s1 - s0) * t, u0 + (u1 - u0) * t) for t in (t0, t1))


def gap_across(frame: _Frame, depth: float, others: list[Segment], lo: float, hi: float) -> float:
    """Free distance [px] straight across the lane from a face `depth` px off the side wall to
    the nearest of `others` in front of it, anywhere along [lo, hi]; 0 when one crosses the
    face, math.inf when none lies in front."""
    gap = math.inf
    for seg in others:
        piece = _clip(frame, seg, lo, hi)
        if piece is None:
            continue
        near, far = sorted(u for _, u in piece)
        if far <= depth + EPS:
            continue  # beside or behind the obstacle, not across the lane from it
        gap = min(gap, max(near - depth, 0.0))
    return gap


def _inside_open(frame: _Frame, seg: Segment, lo: float, hi: float, width: float) -> bool:
    """True when part of `seg` lies strictly inside the box lo < along < hi, 0 < across < width."""
    piece = _clip(frame, seg, lo, hi)
    if piece is None:
        return False
    (s0, u0), (s1, u1) = piece
    if u1 < u0:
        (s0, u0), (s1, u1) = (s1, u1), (s0, u0)
    # The part of the piece with 0 <= across <= width; its midpoint is strictly inside the box
    # unless the whole piece runs along the box's edge.
    if abs(u1 - u0) < EPS:
        return EPS < u0 < width - EPS
    t0 = max(0.0, (0.0 - u0) / (u1 - u0))
    t1 = min(1.0, (width - u0) / (u1 - u0))
    if t1 - t0 < EPS:
        return False
    t = (t0 + t1) / 2
    s, u = s0 + (s1 - s0) * t, u0 + (u1 - u0) * t
    return lo + EPS < s < hi - EPS and EPS < u < width - EPS


def _cell(track: Track, ob: Obstacle) -> tuple[int, int] | None:
    """The lattice cell that holds the whole obstacle, or None."""
    size = track.lane_width
    col = math.floor((ob.x - DEFAULT_MARGIN) / size + EPS)
    row = math.floor((ob.y - DEFAULT_MARGIN) / size + EPS)
    x0, y0 = DEFAULT_MARGIN + col * size, DEFAULT_MARGIN + row * size
    inside = (
        ob.x >= x0 - EPS
        and ob.x + ob.width <= x0 + size + EPS
        and ob.y >= y0 - EPS
        and ob.y + ob.height <= y0 + size + EPS
    )
    return (col, row) if inside else None


def _stands_on(ob: Obstacle, walls: list[Segment]) -> list[tuple[_Frame, float]]:
    """(frame, depth) for each face of the obstacle that lies along a wall over its whole
    length; the frame's across axis points from that wall into the obstacle."""
    x1, y1 = ob.x + ob.width, ob.y + ob.height
    faces = [
        (_Frame(True, ob.y, 1.0), ob.height, ob.x, x1),  # top face, on a wall below it
        (_Frame(True, y1, -1.0), ob.height, ob.x, x1),  # bottom face
        (_Frame(False, ob.x, 1.0), ob.width, ob.y, y1),  # left face
        (_Frame(False, x1, -1.0), ob.width, ob.y, y1),  # right face
    ]
    return [(f, depth) for f, depth, lo, hi in faces if _covered(f, walls, 0.0, lo, hi)]


def _in_box(frame: _Frame, p: Point, lo: float, hi: float, width: float) -> bool:
    s, u = frame(p)
    return lo < s < hi and 0 < u < width


def _overlaps(frame: _Frame, ob: Obstacle, lo: float, hi: float, width: float) -> bool:
    """True when the obstacle overlaps, with positive area, the box lo..hi along, 0..width
    across."""
    (s0, u0), (s1, u1) = frame((ob.x, ob.y)), frame((ob.x + ob.width, ob.y + ob.height))
    s0, s1 = sorted((s0, s1))
    u0, u1 = sorted((u0, u1))
    return min(s1, hi) - max(s0, lo) > EPS and min(u1, width) - max(u0, 0.0) > EPS


def clearances(track: Track) -> list[Clearance]:
    """Every obstacle of `track` measured against the four clauses of docs/tracks.md."""
    lane = track.lane_width
    walls = _walls(track)
    result = []
    for index, ob in enumerate(track.obstacles):
        # 1. Against a side wall, in one cell.
        problems: list[Problem] = []
        cell = _cell(track, ob)
        if cell is None:
            problems.append((1, "not inside one lattice cell"))
        stands = _stands_on(ob, walls)
        if len(stands) != 1:
            where = "no wall" if not stands else f"{len(stands)} walls (a corner or across)"
            problems.append((1, f"stands on {where}"))
            result.append(Clearance(index, ob, cell, math.inf, tuple(problems)))
            continue
        ((frame, depth),) = stands
        # The obstacle's cell along the lane (where it has none, its own extent).
        s0, s1 = sorted((frame((ob.x, ob.y))[0], frame((ob.x + ob.width, ob.y + ob.height))[0]))
        if cell is not None:
            first = DEFAULT_MARGIN + cell[0 if frame.along_x else 1] * lane
            s0, s1 = first, first + lane
        others = walls + [
            edge
            for j, other in enumerate(track.obstacles)
            if j != index
            for edge in _edges(other.corners())
        ]
        # 2. Gap: straight across the lane, everywhere along the cell.
        gap = gap_across(frame, depth, others, s0, s1)
        if gap < LEAST_GAP - EPS:
            problems.append((2, f"gap {gap:g} px < {LEAST_GAP:g} px"))
        # 3. Straight stretch: side walls unbroken along the cell and one cell each way, and no
        # wall across the lane from two cells before to two cells after.
        if not (
            _covered(frame, walls, 0.0, s0 - lane, s1 + lane)
            and _covered(frame, walls, lane, s0 - lane, s1 + lane)
        ):
            problems.append((3, "side walls broken within one cell (a turn or opening next to it)"))
        if any(_inside_open(frame, w, s0 - 2 * lane, s1 + 2 * lane, lane) for w in walls):
            problems.append((3, "a wall across the lane within two cells"))
        for what, point in (("start", track.start.position), ("goal", track.goal.position)):
            if _in_box(frame, point, s0 - lane, s1 + lane, lane):
                problems.append((3, f"the {what} within one cell"))
        # 4. Spacing: no other obstacle in the next cells. (In its own cell only a gate partner,
        # against the other wall: that is clause 2, two obstacles share a cell only as a gate.)
        partners = 0
        for j, other in enumerate(track.obstacles):
            if j == index or not _overlaps(frame, other, s0 - lane, s1 + lane, lane):
                continue
            if not _overlaps(frame, other, s0, s1, lane):
                problems.append((4, f"obstacle {j} in the next cell"))
                continue
            partners += 1
            opposite = frame.wall + frame.inward * lane
            if partners > 1 or not any(
                abs(f.wall - opposite) < EPS and f.inward == -frame.inward
                for f, _ in _stands_on(other, walls)
            ):
                problems.append((2, f"obstacle {j} in its cell, not as a gate on the other wall"))
        result.append(Clearance(index, ob, cell, gap, tuple(problems)))
    return result


def violations(track: Track, clauses: tuple[int, ...]) -> list[str]:
    """Everything in `track` that breaks the given clauses, one line each."""
    return [
        f"obstacle {c.index} {c.obstacle}: {problem}"
        for c in clearances(track)
        for problem in c.broken(clauses)
    ]


def _corridor(*obstacles: Obstacle) -> Track:
    """A lane along x through cells (0, 0) … (6, 0), then up into (6, 1) … (6, 3)."""
    path = [(c, 0) for c in range(7)] + [(6, r) for r in range(1, 4)]
    return corridor_track("t", path, obstacles=obstacles)


def _corridor(*obstacles: Obstacle) -> Track:
    """A lane along x through cells (0, 0) … (6, 0), then up into (6, 1) … (6, 3)."""
    path = [(c, 0) for c in range(7)] + [(6, r) for r in range(1, 4)]
    return corridor_track("t", path, obstacles=obstacles)


@pytest.mark.parametrize("name", TEST_TRACKS)
def test_builtin_test_tracks_obey_the_clearance_rule(name):
    track = track_file.load(name)
    assert violations(track, CLEARANCE_RULE) == []
    assert all(c.gap >= LEAST_GAP for c in clearances(track))


def test_of_the_test_tracks_only_map6_breaks_the_placement_rule_once():
    # map6's obstacle 1 stands in cell (5, 3), the last straight cell before the turn in (5, 4);
    # its gap is exactly the 55 px of the clearance rule.
    broken = {name: violations(track_file.load(name), PLACEMENT_RULE) for name in TEST_TRACKS}
    obstacle = "obstacle 1 Obstacle(x=420.0, y=285.0, width=25.0, height=30.0)"
    assert {name: lines for name, lines in broken.items() if lines} == {
        "map6": [
            f"{obstacle}: side walls broken within one cell (a turn or opening next to it)",
            f"{obstacle}: a wall across the lane within two cells",
        ]
    }
    one = clearances(track_file.load("map6"))[1]
    assert (one.cell, one.gap, one.broken(CLEARANCE_RULE)) == ((5, 3), 55.0, ())


def test_map10_follows_the_generators_whole_rule():
    measured = clearances(track_file.load("map10"))
    assert [c.problems for c in measured] == [()] * 10
    # Four single obstacles 25 px deep alternating sides along row 7, a gate (12 + 13 px) and a
    # single one along row 4, a single one and a gate along row 1: every gap is 55 px.
    assert [(c.index, c.cell, c.gap) for c in measured] == [
        (0, (2, 7), 55.0),
        (1, (4, 7), 55.0),
        (2, (6, 7), 55.0),
        (3, (8, 7), 55.0),
        (4, (8, 4), 55.0),
        (5, (8, 4), 55.0),
        (6, (6, 4), 55.0),
        (7, (5, 1), 55.0),
        (8, (7, 1), 55.0),
        (9, (7, 1), 55.0),
    ]


def test_map10_tight_breaks_the_clearance_rule():
    measured = clearances(track_file.load("map10-tight"))
    # Its single obstacles are 35 px deep (gap 80 - 35), its two gates 20 + 20 px (80 - 40).
    assert [(c.index, c.gap) for c in measured] == [
        (0, 45.0),
        (1, 45.0),
        (2, 40.0),
        (3, 40.0),
        (4, 45.0),
        (5, 45.0),
        (6, 45.0),
        (7, 45.0),
        (8, 45.0),
        (9, 45.0),
        (10, 40.0),
        (11, 40.0),
    ]
    gap = {c.index: [f"gap {c.gap:g} px < 55 px"] for c in measured}
    assert {c.index: list(c.broken(CLEARANCE_RULE)) for c in measured} == gap
    turn = "side walls broken within one cell (a turn or opening next to it)"
    across = "a wall across the lane within two cells"
    placement = {i: [] for i in range(12)}
    placement.update({i: [turn, across] for i in (2, 3, 5, 6)})
    placement.update({i: [turn, across, "the goal within one cell"] for i in (10, 11)})
    assert {c.index: list(c.broken(PLACEMENT_RULE)) for c in measured} == placement


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("both_sides", [False, True])
def test_generated_tracks_obey_the_whole_rule(seed, both_sides):
    """The rule is the generator's: everything it draws obeys all four clauses, gates
    included."""
    track = generate(seed, obstacles_both_sides=both_sides, branches=2 * both_sides)
    assert track.obstacles
    assert violations(track, WHOLE_RULE) == []
    assert min(c.gap for c in clearances(track)) >= LEAST_GAP


def test_gap_is_measured_straight_across_to_the_opposite_wall():
    # Cell (3, 0) spans x 260..340 and y 20..100; the obstacle stands on the top wall.
    (single,) = clearances(_corridor(Obstacle(280, 20, 30, 25)))
    assert (single.cell, single.gap, single.problems) == ((3, 0), 55.0, ())
    (deep,) = clearances(_corridor(Obstacle(280, 20, 30, 26)))
    assert deep.gap == 54.0 and deep.problems == ((2, "gap 54 px < 55 px"),)
    (bottom,) = clearances(_corridor(Obstacle(300, 80, 20, 20)))
    assert (bottom.gap, bottom.problems) == (60.0, ())


def test_a_gate_leaves_the_band_beside_both_even_when_staggered():
    facing = clearances(_corridor(Obstacle(280, 20, 30, 10), Obstacle(280, 85, 30, 15)))
    assert [(c.gap, c.problems) for c in facing] == [(55.0, ()), (55.0, ())]
    staggered = clearances(_corridor(Obstacle(262, 20, 25, 15), Obstacle(310, 85, 25, 15)))
    assert [c.gap for c in staggered] == [50.0, 50.0]  # 80 - 15 - 15, though they do not overlap
    assert all(c.problems == ((2, "gap 50 px < 55 px"),) for c in staggered)


def test_each_problem_is_filed_under_its_clause():
    turn = "side walls broken within one cell (a turn or opening next to it)"
    across = "a wall across the lane within two cells"
    (next_to_turn,) = clearances(_corridor(Obstacle(445, 20, 30, 20)))  # cell 5, turn in cell 6
    assert next_to_turn.gap == 60.0 and next_to_turn.problems == ((3, turn), (3, across))
    (in_turn,) = clearances(_corridor(Obstacle(525, 20, 30, 20)))  # cell 6, the turn cell
    assert in_turn.problems == ((3, turn), (3, across))
    assert in_turn.broken(CLEARANCE_RULE) == ()
    (in_corner,) = clearances(_corridor(Obstacle(550, 20, 30, 20)))  # against its two walls
    assert in_corner.problems == ((1, "stands on 2 walls (a corner or across)"),)
    (two_before_turn,) = clearances(_corridor(Obstacle(365, 20, 30, 20)))  # cell 4: allowed
    assert two_before_turn.problems == ()
    (by_start,) = clearances(_corridor(Obstacle(125, 20, 30, 20)))  # cell 1
    assert by_start.broken(PLACEMENT_RULE) == (across, "the start within one cell")
    assert by_start.broken(CLEARANCE_RULE) == ()
    first, second = clearances(_corridor(Obstacle(205, 20, 30, 20), Obstacle(285, 80, 30, 20)))
    assert first.problems == ((4, "obstacle 1 in the next cell"),)
    assert second.problems == ((4, "obstacle 0 in the next cell"),)
    same_wall = clearances(_corridor(Obstacle(265, 20, 20, 20), Obstacle(305, 20, 20, 20)))
    assert [c.problems for c in same_wall] == [
        ((2, "obstacle 1 in its cell, not as a gate on the other wall"),),
        ((2, "obstacle 0 in its cell, not as a gate on the other wall"),),
    ]
    (free,) = clearances(_corridor(Obstacle(280, 40, 30, 20)))
    assert free.problems == ((1, "stands on no wall"),) and free.gap == math.inf
    (across_cells,) = clearances(_corridor(Obstacle(250, 20, 30, 20)))  # x 250..280: cells 2, 3
    assert across_cells.cell is None
    assert across_cells.broken((1,)) == ("not inside one lattice cell",)
