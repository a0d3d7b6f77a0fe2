"""Seeded random corridor tracks, and the lattice geometry the built-in maps are drawn with.

A track is laid out on a lattice of square cells one lane wide. A corridor is a self-avoiding walk
of cells from the start cell to the goal cell, made of straight runs of at least `min_run` cells
joined by right-angle turns both ways. Walls are drawn on every cell edge that the corridor does not
pass through, so two stretches of the corridor that run side by side are parted by one thin wall.
Rectangular obstacles stand against a side wall in straight cells and leave a gap of at least the
car's width plus a margin.

The same seed always gives the same track (the same YAML text from `track_file.dumps`), and
every generated track passes `track_file` validation, including the start-footprint and
reachability checks.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import replace

import numpy as np

from symnav.tracks.model import (
    DEFAULT_LANE_WIDTH,
    MAX_AREA,
    MAX_SEGMENTS,
    CarFootprint,
    Goal,
    Obstacle,
    Point,
    Start,
    Track,
)

Cell = tuple[int, int]  # (column, row) on the lattice

_DIRECTIONS = ((1, 0), (0, 1), (-1, 0), (0, -1))  # +x, +y (down), -x, -y: a right turn is +1

DEFAULT_COLS = 14
DEFAULT_ROWS = 9
DEFAULT_MARGIN = 20.0  # [px] between the lattice and the world border
GOAL_RADIUS = 30.0  # [px]
DEFAULT_OBSTACLE_RATE = 0.6  # share of the cells that may hold an obstacle and get one
DEFAULT_GAP_MARGIN = 35.0  # [px] beyond the car's width left free beside an obstacle
MAX_LATTICE = 60  # bound of cols and rows: 60 x 60 lanes of 80 px fill the largest world
MIN_DEPTH_SHARE = 0.2  # the shallowest obstacle, as a share of the lane width
_CAR = CarFootprint()


def cell_centre(cell: Cell, size: float, margin: float) -> Point:
    """Centre [px] of a lattice cell `size` px wide; the lattice starts `margin` px from 0."""
    return (margin + (cell[0] + 0.5) * size, margin + (cell[1] + 0.5) * size)


def corridor_walls(
    path: Sequence[Cell],
    rooms: Iterable[Iterable[Cell]] = (),
    size: float = DEFAULT_LANE_WIDTH,
    margin: float = DEFAULT_MARGIN,
) -> tuple[tuple[Point, Point], ...]:
    """Walls [px] around a corridor that passes through `path` cell by cell.

    Consecutive path cells are open to each other; so are adjacent cells of one room (a set of
    cells, for wider areas). Every other edge of a used cell is a wall. Collinear edges are merged,
    so each returned wall is one straight two-point polyline, in a fixed order.
    """
    open_pairs = {frozenset(pair) for pair in zip(path[:-1], path[1:])}
    used = set(path)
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


def _walk(
    rng: np.random.Generator, cols: int, rows: int, length: int, min_run: int, max_run: int
) -> list[Cell] | None:
    """A self-avoiding walk of straight runs, at least `length` cells, or None when stuck."""
    edge = int(rng.integers(4))  # which side of the lattice the start lies on
    if edge in (0, 2):
        start = (0 if edge == 0 else cols - 1, int(rng.integers(rows)))
        heading = 0 if edge == 0 else 2
    else:
        start = (int(rng.integers(cols)), 0 if edge == 1 else rows - 1)
        heading = 1 if edge == 1 else 3
    path = [start]
    visited = {start}
    runs: list[tuple[int, int]] = []  # (heading, cells added) so a run can be undone
    turns = [0, 0]  # left, right
    budget = 50 * length
    while len(path) < length:
        budget -= 1
        if budget < 0:
            return None
        if runs:
            # Prefer the way we have turned less, so turns go both ways.
            right_first = rng.random() < (turns[0] + 1) / (turns[0] + turns[1] + 2)
            ways = [1, -1] if right_first else [-1, 1]
            options = [(heading + w) % 4 for w in ways]
        else:
            options = [heading]
        placed = False
        for h in options:
            run = int(rng.integers(min_run, max_run + 1))
            dc, dr = _DIRECTIONS[h]
            c, r = path[-1]
            cells = [(c + dc * k, r + dr * k) for k in range(1, run + 1)]
            if all(0 <= x < cols and 0 <= y < rows and (x, y) not in visited for x, y in cells):
                if runs:
                    turns[0 if (h - heading) % 4 == 3 else 1] += 1
                path.extend(cells)
                visited.update(cells)
                runs.append((heading, run))
                heading = h
                placed = True
                break
        if not placed:
            if len(runs) <= 1:
                return None
            previous, run = runs.pop()
            for cell in path[-run:]:
                visited.discard(cell)
            del path[-run:]
            if runs:
                turns[0 if (heading - previous) % 4 == 3 else 1] -= 1
            heading = previous
    return path


def _turns(path: Sequence[Cell]) -> tuple[int, int]:
    """Number of (left, right) turns along a path."""
    left = right = 0
    for a, b, c in zip(path, path[1:], path[2:]):
        cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        left += cross < 0
        right += cross > 0
    return left, right


def _obstacles(
    rng: np.random.Generator,
    path: Sequence[Cell],
    size: float,
    margin: float,
    rate: float,
    footprint: CarFootprint,
    gap_margin: float,
) -> list[Obstacle]:
    """Rectangles against a side wall, leaving a gap >= car width + gap_margin.

    An obstacle stands only in a cell whose neighbours along the path are straight too (so the
    car has a cell to line up before it and after it), never in the start or goal cell and never
    in two consecutive cells."""
    max_depth = size - footprint.width - gap_margin
    obstacles: list[Obstacle] = []
    last = -10
    for k in range(2, len(path) - 2):
        window = path[k - 2 : k + 3]
        steps = {(q[0] - p[0], q[1] - p[1]) for p, q in zip(window[:-1], window[1:])}
        if len(steps) != 1 or k - last < 2 or rng.random() >= rate:
            continue
        ((dc, _),) = steps
        depth = float(rng.integers(int(MIN_DEPTH_SHARE * size), int(max_depth) + 1))  # across
        span = float(rng.integers(int(0.25 * size), int(0.5 * size) + 1))  # along the lane
        along = float(rng.integers(0, int(size - span) + 1))
        side = int(rng.integers(2))
        x0 = margin + path[k][0] * size
        y0 = margin + path[k][1] * size
        if dc:  # the corridor runs along x: the obstacle stands on the top or bottom wall
            y = y0 if side == 0 else y0 + size - depth
            obstacles.append(Obstacle(x0 + along, y, span, depth))
        else:
            x = x0 if side == 0 else x0 + size - depth
            obstacles.append(Obstacle(x, y0 + along, depth, span))
        last = k
    return obstacles


def corridor_track(
    name: str,
    path: Sequence[Cell],
    *,
    rooms: Iterable[Iterable[Cell]] = (),
    obstacles: Sequence[Obstacle] = (),
    lane_width: float = DEFAULT_LANE_WIDTH,
    margin: float = DEFAULT_MARGIN,
    lattice: tuple[int, int] | None = None,
    description: str = "",
) -> Track:
    """A track whose corridor follows `path`: start at the centre of the first cell facing the
    second, goal at the centre of the last. `lattice` (cols, rows) sets the world size; by default
    it just holds the used cells."""
    cells = [*path, *(c for room in rooms for c in room)]
    cols, rows = lattice or (max(c for c, _ in cells) + 1, max(r for _, r in cells) + 1)
    return Track(
        name=name,
        size=(2 * margin + cols * lane_width, 2 * margin + rows * lane_width),
        start=Start(cell_centre(path[0], lane_width, margin), _heading_deg(path[0], path[1])),
        goal=Goal(cell_centre(path[-1], lane_width, margin), GOAL_RADIUS),
        walls=corridor_walls(path, rooms, lane_width, margin),
        obstacles=tuple(obstacles),
        lane_width=lane_width,
        description=description,
    )


def generate(
    seed: int,
    *,
    cols: int = DEFAULT_COLS,
    rows: int = DEFAULT_ROWS,
    lane_width: float = DEFAULT_LANE_WIDTH,
    obstacle_rate: float = DEFAULT_OBSTACLE_RATE,
    min_segments: int = 0,
    name: str | None = None,
    footprint: CarFootprint = _CAR,
    gap_margin: float = DEFAULT_GAP_MARGIN,
) -> Track:
    """A random corridor track from seed `seed`.

    cols x rows lane-wide cells [lane_width px each] plus a 20 px margin make the world (the
    default 14 x 9 gives 1160 x 760 px). The corridor covers roughly 20-30 % of the cells, turns
    both ways and holds obstacles in about `obstacle_rate` of the cells that may hold one, each
    leaving a gap of at least footprint.width + gap_margin px.

    `min_segments` is a knob for benchmarks: the walls are then split into collinear pieces (see
    `split_walls`) until `Track.segments()` has at least that many rows; the geometry, and so
    every sensor reading, stays that of the same seed without it. For a larger world instead,
    raise cols and rows.
    """
    if cols < 4 or rows < 4:
        raise ValueError(f"the lattice needs at least 4 x 4 cells (got {cols} x {rows})")
    if cols > MAX_LATTICE or rows > MAX_LATTICE:
        raise ValueError(
            f"the lattice has at most {MAX_LATTICE} cells a side (got {cols} x {rows})"
        )
    side = DEFAULT_MARGIN * 2
    if (cols * lane_width + side) * (rows * lane_width + side) > MAX_AREA:
        raise ValueError(
            f"a {cols} x {rows} lattice of {lane_width:g} px lanes is larger than the largest "
            f"world ({MAX_AREA:g} px^2)"
        )
    if not 0 <= min_segments <= MAX_SEGMENTS:
        raise ValueError(f"min_segments must be between 0 and {MAX_SEGMENTS} (got {min_segments})")
    if lane_width - footprint.width - gap_margin < MIN_DEPTH_SHARE * lane_width:
        raise ValueError(f"lane_width {lane_width:g} px leaves no room for obstacles")
    track = _generate(seed, cols, rows, lane_width, obstacle_rate, footprint, gap_margin)
    if len(track.segments()) < min_segments:
        track = split_walls(track, min_segments)
        track = replace(
            track,
            description=track.description.replace(
                f"generate(seed={seed}", f"generate(seed={seed}, min_segments={min_segments}", 1
            ),
        )
    return replace(track, name=name) if name is not None else track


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


def _generate(
    seed: int,
    cols: int,
    rows: int,
    lane_width: float,
    obstacle_rate: float,
    footprint: CarFootprint,
    gap_margin: float,
) -> Track:
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    for attempt in range(1000):
        # Three turns take four runs of at least two cells: nine cells with the start.
        length = max(9, int(rng.integers(int(0.20 * cols * rows), int(0.30 * cols * rows) + 1)))
        path = _walk(rng, cols, rows, length, min_run=2, max_run=max(4, min(cols, rows) // 2 + 1))
        if path is None:
            continue
        left, right = _turns(path)
        if left < 1 or right < 1 or left + right < 3:
            continue
        obstacles = _obstacles(
            rng, path, lane_width, DEFAULT_MARGIN, obstacle_rate, footprint, gap_margin
        )
        if obstacle_rate > 0 and not obstacles and attempt < 100:  # small lattices may have none
            continue
        call = f"seed={seed}"
        if (cols, rows) != (DEFAULT_COLS, DEFAULT_ROWS):
            call += f", cols={cols}, rows={rows}"
        if lane_width != DEFAULT_LANE_WIDTH:
            call += f", lane_width={lane_width:g}"
        if obstacle_rate != DEFAULT_OBSTACLE_RATE:
            call += f", obstacle_rate={obstacle_rate:g}"
        if footprint != _CAR or gap_margin != DEFAULT_GAP_MARGIN:
            call += f", footprint={footprint}, gap_margin={gap_margin:g}"
        description = (
            f"Random track: tracks.generate.generate({call}); "
            f"{_count(left, 'left turn')}, {_count(right, 'right turn')}, "
            f"{_count(len(obstacles), 'obstacle')}."
        )
        return corridor_track(
            f"random-{seed}",
            path,
            obstacles=obstacles,
            lane_width=lane_width,
            lattice=(cols, rows),
            description=description,
        )
    raise RuntimeError(f"no track found for seed {seed} on a {cols} x {rows} lattice")


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"
