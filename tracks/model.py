"""The track as a frozen value: walls, obstacles, start pose, goal and lane width.

Units are pixels and degrees, screen convention: origin top-left, x right, y down;
a heading of 0 deg points along +x and 90 deg along +y (down the screen).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from symnav.tracks.infra.param_error import ParamError  # noqa: F401  (its home for the layers above)

Point = tuple[float, float]

DEFAULT_LANE_WIDTH = 80.0  # [px]
MAX_SIDE = 50_000.0  # [px] bound of the world's width and height
MAX_AREA = 25e6  # [px^2] bound of width x height: its 5 px reachability grid has 1 M cells
MAX_SEGMENTS = 10_000  # bound of a track's wall and obstacle segments


@dataclass(frozen=True)
class Start:
    """The car's initial pose: centre position [px] and heading [deg]."""

    position: Point
    heading_deg: float

    @property
    def heading(self) -> float:
        """Heading [rad]."""
        return math.radians(self.heading_deg)


@dataclass(frozen=True)
class Goal:
    """The goal circle: centre [px] and radius [px]."""

    position: Point
    radius: float

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """True where the point (x, y) [px] lies inside the goal circle."""
        dx = np.asarray(x) - self.position[0]
        dy = np.asarray(y) - self.position[1]
        return dx * dx + dy * dy <= self.radius * self.radius


@dataclass(frozen=True)
class Obstacle:
    """An axis-aligned rectangle: top-left corner (x, y) and size [px]."""

    x: float
    y: float
    width: float
    height: float

    def corners(self) -> tuple[Point, Point, Point, Point]:
        """Corners clockwise on screen from the top-left."""
        x0, y0 = self.x, self.y
        x1, y1 = self.x + self.width, self.y + self.height
        return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


@dataclass(frozen=True)
class CarFootprint:
    """The car's box [px]; the track checks its start pose and solvability with it.

    The defaults are the car's (physics' VehicleParams reads them from here).
    """

    length: float = 40.0
    width: float = 20.0


@dataclass(frozen=True)
class Track:
    """A whole track. Walls are polylines; the world border is a wall too."""

    name: str
    size: tuple[float, float]
    start: Start
    goal: Goal
    walls: tuple[tuple[Point, ...], ...]
    obstacles: tuple[Obstacle, ...] = ()
    lane_width: float = DEFAULT_LANE_WIDTH
    description: str = ""
    source: str | None = field(default=None, compare=False)

    def border(self) -> tuple[Point, Point, Point, Point]:
        """Corners of the world rectangle."""
        w, h = self.size
        return ((0.0, 0.0), (w, 0.0), (w, h), (0.0, h))

    def segments(self) -> np.ndarray:
        """Every wall segment, obstacle edge and border edge as rows (x0, y0, x1, y1) [px]."""
        rows: list[tuple[float, float, float, float]] = []
        for line in self.walls:
            rows.extend((*a, *b) for a, b in zip(line[:-1], line[1:]))
        for polygon in (*(o.corners() for o in self.obstacles), self.border()):
            rows.extend((*polygon[i], *polygon[(i + 1) % 4]) for i in range(4))
        return np.array(rows, dtype=float).reshape(-1, 4)


def mirrored(track: Track) -> Track:
    """The left-right mirror image of `track` (x -> width - x; headings h -> 180 - h deg).

    In the mirror image a car sees its beams in reverse order and the goal bearing negated:
    what the symmetric network's defining property is tested on."""
    width = track.size[0]
    return Track(
        name=track.name + "-mirrored",
        size=track.size,
        start=Start(
            (width - track.start.position[0], track.start.position[1]),
            180.0 - track.start.heading_deg,
        ),
        goal=Goal((width - track.goal.position[0], track.goal.position[1]), track.goal.radius),
        walls=tuple(tuple((width - x, y) for x, y in line) for line in track.walls),
        obstacles=tuple(
            Obstacle(width - o.x - o.width, o.y, o.width, o.height) for o in track.obstacles
        ),
        lane_width=track.lane_width,
        description=track.description,
    )
