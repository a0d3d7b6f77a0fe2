"""The walls of a corridor through lattice cells: one lane wide, closed at both ends, open
where it turns; corridor_track makes a track of one."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import replace

from symnav.tracks.model import (
    DEFAULT_LANE_WIDTH,
    Goal,
    Obstacle,
    Point,
    Start,
    Track,
)

Cell = tuple[int, int]  # (column, row) on the lattice


_DIRECTIONS = ((1, 0), (0, 1), (-1, 0), (0, -1))  # +x, +y (down), -x, -y: a right turn is +1


DEFAULT_MARGIN = 20.0  # [px] between the lattice and the world border


GOAL_RADIUS = 30.0  # [px]


def cell_centre(cell: Cell, size: float, margin: float) -> Point:
    """Centre [px] of a lattice cell `size` px wide; the lattice starts `margin` px from 0."""
    return (margin + (cell[0] + 0.5) * size, margin + (cell[1] + 0.5) * size)


def corridor_walls(
    path: Sequence[Cell],
    rooms: Iterable[Iterable[Cell]] = (),
    size: float = DEFAULT_LANE_WIDTH,
    margin: float = DEFAULT_MARGIN,
    *,
    branches: Iterable[Sequence[Cell]] = (),
) -> tuple[tuple[Point, Point], ...]:
    """Walls [px] around a corridor that passes through `path` cell by cell.

    Consecutive path cells are open to each other; so are consecutive cells of each branch (a
    side corridor, from its junction cell on `path` to its dead end) and adjacent cells of one
    room (a set of cells, for wider areas). Every other edge of a used cell is a wall. Collinear
    edges are merged, so each returned wall is one straight two-point polyline, in a fixed order.
    """
    open_pairs = {frozenset(pair) for pair in zip(path[:-1], path[1:])}
    used = set(path)
    for branch in branches:
        open_pairs.update(frozenset(pair) for pair in zip(branch[:-1], branch[1:]))
        used.update(branch)
    for room in rooms:
        room = set(room)
        used |= room
        for c, r in room:
            for n in ((c + 1, r), (c, r + 1)):
                if n in room:
                    open_pairs.add(frozenset(((c, r), n)))
    horizontal: set[tuple[int, int]] = set()  # (lattice line y, column) of a unit edge
    vertical: set[tuple[int, int]] = set()  # (lattice line x, row)
    for c, r in used:
        for dc, dr in _DIRECTIONS:
            if frozenset(((c, r), (c + dc, r + dr))) in open_pairs:
                continue
            if dr:
                horizontal.add((r + (dr > 0), c))
            else:
                vertical.add((c + (dc > 0), r))
    walls = []
    for line, start, end in _runs(horizontal):
        walls.append(
            (
                (margin + start * size, margin + line * size),
                (margin + end * size, margin + line * size),
            )
        )
    for line, start, end in _runs(vertical):
        walls.append(
            (
                (margin + line * size, margin + start * size),
                (margin + line * size, margin + end * size),
            )
        )
    return tuple(walls)


def _runs(edges: set[tuple[int, int]]) -> list[tuple[int, int, int]]:
    """Merge unit edges (line, index) into maximal runs (line, first index, last index + 1)."""
    runs = []
    for line, index in sorted(edges):
        if runs and runs[-1][0] == line and runs[-1][2] == index:
            runs[-1][2] = index + 1
        else:
            runs.append([line, index, index + 1])
    return [tuple(run) for run in runs]


def _heading_deg(a: Cell, b: Cell) -> float:
    return math.degrees(math.atan2(b[1] - a[1], b[0] - a[0])) % 360.0


def corridor_track(
    name: str,
    path: Sequence[Cell],
    *,
    rooms: Iterable[Iterable[Cell]] = (),
    branches: Iterable[Sequence[Cell]] = (),
    obstacles: Sequence[Obstacle] = (),
    lane_width: float = DEFAULT_LANE_WIDTH,
    margin: float = DEFAULT_MARGIN,
    lattice: tuple[int, int] | None = None,
    description: str = "",
) -> Track:
    """A track whose corridor follows `path`: start at the centre of the first cell facing the
    second, goal at the centre of the last; `branches` and `rooms` as in `corridor_walls`.
    `lattice` (cols, rows) sets the world size; by default it just holds the used cells."""
    branches = [tuple(branch) for branch in branches]
    rooms = [tuple(room) for room in rooms]
    cells = [*path, *(c for room in rooms for c in room), *(c for b in branches for c in b)]
    cols, rows = lattice or (max(c for c, _ in cells) + 1, max(r for _, r in cells) + 1)
    return Track(
        name=name,
        size=(2 * margin + cols * lane_width, 2 * margin + rows * lane_width),
        start=Start(cell_centre(path[0], lane_width, margin), _heading_deg(path[0], path[1])),
        goal=Goal(cell_centre(path[-1], lane_width, margin), GOAL_RADIUS),
        walls=corridor_walls(path, rooms, lane_width, margin, branches=branches),
        obstacles=tuple(obstacles),
        lane_width=lane_width,
        description=description,
    )


def split_walls(track: Track, min_segments: int) -> Track:
    """The same track with every wall cut into equal collinear pieces, so that
    `track.segments()` has at least `min_segments` rows (obstacle and border edges stay whole).
    Walls already in several pieces are split piece by piece."""
    pieces = sum(len(line) - 1 for line in track.walls)
    fixed = len(track.segments()) - pieces
    if not track.walls or fixed + pieces >= min_segments:
        return track
    k = math.ceil((min_segments - fixed) / pieces)
    walls = []
    for line in track.walls:
        points = [line[0]]
        for (ax, ay), (bx, by) in zip(line[:-1], line[1:]):
            points.extend((ax + (bx - ax) * i / k, ay + (by - ay) * i / k) for i in range(1, k + 1))
        walls.append(tuple(points))
    return replace(track, walls=tuple(walls))
