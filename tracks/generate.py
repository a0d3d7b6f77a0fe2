"""Seeded random corridor tracks, and the lattice geometry the built-in maps are drawn with.

A track is laid out on a lattice of square cells one lane wide. A corridor is a self-avoiding walk
of cells from the start cell to the goal cell, made of straight runs of at least `min_run` cells
joined by right-angle turns both ways. Walls are drawn on every cell edge that the corridor does not
pass through, so two stretches of the corridor that run side by side are parted by one thin wall.
Rectangular obstacles stand against a side wall in straight cells and leave a gap of at least the
car's width plus a margin.

Options of `generate`, all off by default (and then its output is exactly that of earlier
versions), draw the lane width per track, add dead-end branches at T junctions, insert staircases
of one-cell steps, and stand some obstacles in pairs against both walls of one cell.

The same seed and options always give the same track (the same YAML text from
`track_file.dumps`), and every generated track passes `track_file` validation, including the
start-footprint and reachability checks: `generate` runs each one through
`track_file.loads(track_file.dumps(track))` and draws again when it fails.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from symnav.tracks import lattice_walk
from symnav.tracks.corridor import DEFAULT_MARGIN, Cell, corridor_track, split_walls
from symnav.tracks.model import (
    DEFAULT_LANE_WIDTH,
    MAX_AREA,
    MAX_SEGMENTS,
    CarFootprint,
    Obstacle,
    ParamError,
    Track,
)

DEFAULT_COLS = 14
DEFAULT_ROWS = 9
DEFAULT_OBSTACLE_RATE = 0.6  # share of the cells that may hold an obstacle and get one
DEFAULT_GAP_MARGIN = 35.0  # [px] beyond the car's width left free beside an obstacle
MAX_LATTICE = 60  # bound of cols and rows: 60 x 60 lanes of 80 px fill the largest world
MIN_DEPTH_SHARE = 0.2  # the shallowest obstacle, as a share of the lane width
PAIR_SHARE = 0.5  # with obstacles_both_sides: share of the obstacle cells that get a pair
MAX_FEATURES = 50  # bound of `branches` and `steps`
MAX_LAYOUTS = 1000  # layouts drawn for one track before giving up
MAX_REJECTED = 20  # drawn layouts that may fail validation before giving up
_CAR = CarFootprint()


def _obstacles(
    rng: np.random.Generator,
    path: Sequence[Cell],
    size: float,
    margin: float,
    rate: float,
    footprint: CarFootprint,
    gap_margin: float,
    both_sides: bool = False,
) -> list[Obstacle]:
    """Rectangles against a side wall, leaving a gap >= car width + gap_margin.

    An obstacle stands only in a cell whose neighbours along the path are straight too (so the
    car has a cell to line up before it and after it), never in the start or goal cell and never
    in two consecutive cells. With `both_sides`, about PAIR_SHARE of the obstacle cells hold a
    pair instead (see `_pair`); without, no random number is drawn for that."""
    max_depth = size - footprint.width - gap_margin
    obstacles: list[Obstacle] = []
    last = -10
    for k in range(2, len(path) - 2):
        window = path[k - 2 : k + 3]
        steps = {(q[0] - p[0], q[1] - p[1]) for p, q in zip(window[:-1], window[1:])}
        if len(steps) != 1 or k - last < 2 or rng.random() >= rate:
            continue
        ((dc, _),) = steps
        if both_sides and rng.random() < PAIR_SHARE:
            obstacles.extend(_pair(rng, path[k], bool(dc), size, margin, max_depth))
            last = k
            continue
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


def _pair(
    rng: np.random.Generator, cell: Cell, along_x: bool, size: float, margin: float, depth: float
) -> tuple[Obstacle, Obstacle]:
    """Two rectangles in `cell`, one against each side wall, whose depths across the lane add up
    to at most `depth`: the straight band beside both is as wide as beside a single obstacle.
    Each is at least MIN_DEPTH_SHARE / 2 of the lane deep; along the lane they stand anywhere in
    the cell, facing each other or staggered."""
    least = int(MIN_DEPTH_SHARE * size / 2)
    first = float(rng.integers(least, int(depth) - least + 1))
    second = float(rng.integers(least, int(depth - first) + 1))
    x0 = margin + cell[0] * size
    y0 = margin + cell[1] * size
    pair = []
    near_first = bool(rng.random() < 0.5)
    for d, near in ((first, near_first), (second, not near_first)):
        span = float(rng.integers(int(0.25 * size), int(0.5 * size) + 1))
        along = float(rng.integers(0, int(size - span) + 1))
        if along_x:  # on the top (near) and bottom walls
            pair.append(Obstacle(x0 + along, y0 if near else y0 + size - d, span, d))
        else:  # on the left (near) and right walls
            pair.append(Obstacle(x0 if near else x0 + size - d, y0 + along, d, span))
    return pair[0], pair[1]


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
    lane_widths: tuple[float, float] | None = None,
    branches: int = 0,
    steps: int = 0,
    obstacles_both_sides: bool = False,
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

    Options for varied tracks, all off by default (then no random number is drawn for them):

    - `lane_widths` (low, high) [px]: the lane width is drawn per track from this range (whole
      pixels when the range holds one), instead of `lane_width`. It is the first draw, so the
      whole layout differs from the seed's without it.
    - `branches`: that many dead-end side corridors, each leaving the path at its own T junction
      (a turn cell: the car faces a wall with openings on both sides) and 2-4 cells long where
      there is room; the corridor stays a tree, and the goal stays at the end of the path.
    - `steps`: that many one-lane steps (one cell to the side, one cell on) inserted along the
      path in staircases of 2-3, like map9's staircase but with one-cell legs.
    - `obstacles_both_sides`: about half of the obstacle cells hold a pair, one obstacle against
      each side wall, together leaving footprint.width + gap_margin px straight across (single
      obstacles stand against either wall, with or without this option).

    Branches and obstacle pairs are drawn after the path: alone, they usually keep the path of the
    seed without them (branches also its obstacles), which suits ablations; held-out tracks
    should come from seeds not used for training.

    Each track is checked with `track_file.loads(track_file.dumps(track), footprint=footprint)`
    (a layout that fails is drawn again, from the same generator); a ValueError is raised when no
    valid layout is found, and a ParamError naming `lane_width` or `lane_widths` for a lane
    narrower than `narrowest_lane(footprint, gap_margin)`.
    """
    low, high = _checked(
        cols, rows, lane_width, lane_widths, min_segments, footprint, gap_margin, branches, steps
    )
    options = _Options(
        lane_widths=(low, high) if lane_widths is not None else None,
        branches=int(branches),
        steps=int(steps),
        both_sides=bool(obstacles_both_sides),
    )
    track = _generate(seed, cols, rows, lane_width, obstacle_rate, footprint, gap_margin, options)
    if len(track.segments()) < min_segments:
        track = split_walls(track, min_segments)
        track = replace(
            track,
            description=track.description.replace(
                f"generate(seed={seed}", f"generate(seed={seed}, min_segments={min_segments}", 1
            ),
        )
    return replace(track, name=name) if name is not None else track


def narrowest_lane(footprint: CarFootprint = _CAR, gap_margin: float = DEFAULT_GAP_MARGIN) -> float:
    """[px] The narrowest lane width `generate` takes (`lane_width`, or the low end of
    `lane_widths`), to a hundredth of a pixel: beside an obstacle MIN_DEPTH_SHARE of the lane
    deep, a gap of footprint.width + gap_margin."""
    hundredths = math.floor((footprint.width + gap_margin) / (1 - MIN_DEPTH_SHARE) * 100)
    while _no_room(hundredths / 100, footprint, gap_margin):
        hundredths += 1
    return hundredths / 100


def _no_room(lane: float, footprint: CarFootprint, gap_margin: float) -> bool:
    """True when a lane `lane` px wide is too narrow for an obstacle and the gap beside it."""
    return lane - footprint.width - gap_margin < MIN_DEPTH_SHARE * lane


def _lane_range(lane_widths: tuple[float, float]) -> tuple[float, float]:
    """(low, high) [px] of a lane_widths option, checked."""
    try:
        low, high = (float(w) for w in lane_widths)
    except (TypeError, ValueError):
        raise ValueError(
            f"lane_widths must be two numbers (low, high) [px] (got {lane_widths!r})"
        ) from None
    if not (math.isfinite(low) and math.isfinite(high) and 0 < low <= high):
        raise ValueError(f"lane_widths must be finite with 0 < low <= high (got {low:g}, {high:g})")
    return low, high


@dataclass(frozen=True)
class _Options:
    """The options of `generate` that shape the layout."""

    lane_widths: tuple[float, float] | None = None
    branches: int = 0
    steps: int = 0
    both_sides: bool = False

    def call(self) -> str:
        """The options that are on, as arguments of the generate() call."""
        parts = []
        if self.lane_widths is not None:
            parts.append(f"lane_widths=({self.lane_widths[0]:g}, {self.lane_widths[1]:g})")
        if self.branches:
            parts.append(f"branches={self.branches}")
        if self.steps:
            parts.append(f"steps={self.steps}")
        if self.both_sides:
            parts.append("obstacles_both_sides=True")
        return "".join(f", {part}" for part in parts)


def _checked(
    cols: int,
    rows: int,
    lane_width: float,
    lane_widths: tuple[float, float] | None,
    min_segments: int,
    footprint: CarFootprint,
    gap_margin: float,
    branches: int,
    steps: int,
) -> tuple[float, float]:
    """`generate`'s arguments checked (ValueError, or ParamError naming the lane option);
    returns the lanes' (narrowest, widest) width [px]."""
    if cols < 4 or rows < 4:
        raise ValueError(f"the lattice needs at least 4 x 4 cells (got {cols} x {rows})")
    if cols > MAX_LATTICE or rows > MAX_LATTICE:
        raise ValueError(
            f"the lattice has at most {MAX_LATTICE} cells a side (got {cols} x {rows})"
        )
    if lane_widths is not None:
        if lane_width != DEFAULT_LANE_WIDTH:
            raise ValueError("give lane_width or lane_widths, not both")
        low, high = _lane_range(lane_widths)
    else:
        low = high = lane_width
    side = DEFAULT_MARGIN * 2
    if (cols * high + side) * (rows * high + side) > MAX_AREA:
        raise ValueError(
            f"a {cols} x {rows} lattice of {high:g} px lanes is larger than the largest "
            f"world ({MAX_AREA:g} px^2)"
        )
    if not 0 <= min_segments <= MAX_SEGMENTS:
        raise ValueError(f"min_segments must be between 0 and {MAX_SEGMENTS} (got {min_segments})")
    if _no_room(low, footprint, gap_margin):
        given = ("lane_width", "") if lane_widths is None else ("lane_widths", "the low end ")
        field_, what = given
        raise ParamError(
            field_,
            f"{what}{low:g} px leaves no room for obstacles; the narrowest lane the generator "
            f"can use is {narrowest_lane(footprint, gap_margin):.10g} px (a gap of the car's "
            f"width {footprint.width:g} px + gap_margin {gap_margin:g} px beside an obstacle "
            f"{100 * MIN_DEPTH_SHARE:g} % of the lane deep)",
        )
    for option, value in (("branches", branches), ("steps", steps)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ValueError(f"{option} must be a whole number (got {value!r})")
        if not 0 <= value <= MAX_FEATURES:
            raise ValueError(f"{option} must be between 0 and {MAX_FEATURES} (got {value})")
    return low, high


def _generate(
    seed: int,
    cols: int,
    rows: int,
    lane_width: float,
    obstacle_rate: float,
    footprint: CarFootprint,
    gap_margin: float,
    options: _Options = _Options(),
) -> Track:
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    if options.lane_widths is not None:  # the first draw, and only with the option on
        lane_width = _draw_lane(rng, *options.lane_widths)
    rejected: list[str] = []
    for attempt in range(MAX_LAYOUTS):
        # Three turns take four runs of at least two cells: nine cells with the start.
        length = max(9, int(rng.integers(int(0.20 * cols * rows), int(0.30 * cols * rows) + 1)))
        if options.steps:  # the staircases' cells count towards the share of the lattice used
            length = max(9, length - 2 * options.steps)
        path = lattice_walk.walk(
            rng,
            cols,
            rows,
            length,
            min_run=2,
            max_run=max(4, min(cols, rows) // 2 + 1),
            steps=options.steps,
        )
        if path is None:
            continue
        left, right = lattice_walk.turns(path)
        if left < 1 or right < 1 or left + right < 3:
            continue
        obstacles = _obstacles(
            rng,
            path,
            lane_width,
            DEFAULT_MARGIN,
            obstacle_rate,
            footprint,
            gap_margin,
            options.both_sides,
        )
        if obstacle_rate > 0 and not obstacles and attempt < 100:  # small lattices may have none
            continue
        side_ways: list[list[Cell]] = []
        if options.branches:
            found = lattice_walk.branches(rng, path, cols, rows, options.branches)
            if found is None:
                continue
            side_ways = found
        description = _description(
            seed, cols, rows, lane_width, obstacle_rate, footprint, gap_margin, options,
            (left, right, len(obstacles), len(side_ways)),
        )  # fmt: skip
        track = corridor_track(
            f"random-{seed}",
            path,
            branches=side_ways,
            obstacles=obstacles,
            lane_width=lane_width,
            lattice=(cols, rows),
            description=description,
        )
        problem = _problem(track, footprint)
        if problem is None:
            return track
        rejected.append(problem)
        if len(rejected) >= MAX_REJECTED:
            break
    why = f"; the last drawn layout failed validation: {rejected[-1]}" if rejected else ""
    raise ValueError(
        f"no valid track found for seed {seed} on a {cols} x {rows} lattice with these options "
        f"after {attempt + 1} layouts{why}"
    )


def _description(
    seed: int,
    cols: int,
    rows: int,
    lane_width: float,
    obstacle_rate: float,
    footprint: CarFootprint,
    gap_margin: float,
    options: _Options,
    counts: tuple[int, int, int, int],
) -> str:
    """A generated track's description: the call that makes it again and what it holds
    (`counts`: left turns, right turns, obstacles, dead ends)."""
    left, right, obstacles, dead_ends = counts
    call = f"seed={seed}"
    if (cols, rows) != (DEFAULT_COLS, DEFAULT_ROWS):
        call += f", cols={cols}, rows={rows}"
    if lane_width != DEFAULT_LANE_WIDTH and options.lane_widths is None:
        call += f", lane_width={lane_width:g}"
    if obstacle_rate != DEFAULT_OBSTACLE_RATE:
        call += f", obstacle_rate={obstacle_rate:g}"
    if footprint != _CAR or gap_margin != DEFAULT_GAP_MARGIN:
        call += f", footprint={footprint}, gap_margin={gap_margin:g}"
    call += options.call()
    features = [_count(left, "left turn"), _count(right, "right turn")]
    features.append(_count(obstacles, "obstacle"))
    if options.lane_widths is not None:
        features.insert(0, f"lane {lane_width:g} px")
    if options.branches:
        features.append(_count(dead_ends, "dead end"))
    if options.steps:
        features.append(_count(options.steps, "one-cell step"))
    return f"Random track: tracks.generate.generate({call}); {', '.join(features)}."


def _draw_lane(rng: np.random.Generator, low: float, high: float) -> float:
    """A lane width [px] from [low, high]: whole pixels when the range holds one."""
    first, last = math.ceil(low), math.floor(high)
    if first <= last:
        return float(rng.integers(first, last + 1))
    return float(rng.uniform(low, high))


def _problem(track: Track, footprint: CarFootprint) -> str | None:
    """Why `track` fails `track_file` validation (also of the start pose and reachability by a
    car of `footprint`), or None when it passes."""
    from symnav.tracks import track_file  # the file layer, imported late to keep this one light

    try:
        track_file.loads(track_file.dumps(track), f"{track.name}.yaml", footprint)
    except track_file.TrackFormatError as exc:
        return str(exc)
    return None


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"
