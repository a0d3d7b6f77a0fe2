"""Track files, format 1: load with validation (errors name FILE:LINE:COLUMN), save atomically.

The format is documented in docs/tracks.md and as a JSON Schema in assets/schema/.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from symnav.tracks import builtin
from symnav.tracks.geometry import (
    box_corners,
    box_overlaps_rects,
    box_touches_segments,
    obstacle_rects,
    points_in_rects,
)
from symnav.tracks.infra.atomic_file import write_text_atomic
from symnav.tracks.infra.located_yaml import FieldPath, LocatedDocument, SourceError, parse, shown
from symnav.tracks.infra.source_file import read_text
from symnav.tracks.infra.typed_reader import TypedReader
from symnav.tracks.model import (
    DEFAULT_LANE_WIDTH,
    MAX_AREA,
    MAX_SEGMENTS,
    MAX_SIDE,
    CarFootprint,
    Goal,
    Obstacle,
    Start,
    Track,
)

FORMAT_VERSION = 1
MAX_FILE_BYTES = 5_000_000
MAX_TEXT = 4096  # [characters] bound of the name and the description
MIN_LANE = 10.0  # [px] bound below of lane_width (sensor ranges are multiples of it)

MAX_TRACK_NODES = 80_000
"""Values a track file may hold: the largest legal track is MAX_SEGMENTS two-point walls,
7 values each ([[x, y], [x, y]]), about 70,000; counted while the YAML is composed, so a huge
file is refused after that many values, not after building them all."""
_REQUIRED = ("format", "size", "start", "goal", "walls")
_OPTIONAL = ("name", "description", "lane_width", "obstacles")


class TrackFormatError(SourceError):
    """A track file is invalid; the message reads `FILE:LINE:COLUMN: field: what is wrong`."""


class TrackNotFoundError(TrackFormatError):
    """A name that is no built-in track and no file: the message alone, nothing to locate."""

    located = False

    def __str__(self) -> str:
        return self.message


def _point(
    r: TypedReader, path: FieldPath, value: Any, size: tuple[float, float] | None
) -> tuple[float, float]:
    """A point [x, y] of finite numbers, inside the world `size` when given."""
    items = r.sequence(path, value, "numbers", length=2)
    x, y = (r.number((*path, i), v) for i, v in enumerate(items))
    if size is not None and not (0 <= x <= size[0] and 0 <= y <= size[1]):
        raise r.fail(path, f"point outside the world 0..{size[0]:g} x 0..{size[1]:g} "
                           f"(got [{x:g}, {y:g}])")  # fmt: skip
    return (x, y)


def _read(doc: LocatedDocument, default_name: str) -> Track:
    r = TypedReader.of(doc, TrackFormatError)
    top = r.mapping((), doc.value, _REQUIRED, _OPTIONAL)
    version = top["format"]
    if isinstance(version, bool) or not isinstance(version, int):
        raise r.fail(("format",), f"the version must be the number 1 (got {shown(version)})")
    if version != FORMAT_VERSION:
        raise r.fail(("format",), f"unsupported format version (expected 1, got {shown(version)})")
    name = r.string(("name",), top.get("name", default_name), empty=True, max_length=MAX_TEXT)
    description = r.string(("description",), top.get("description", ""), empty=True,
                           max_length=MAX_TEXT)  # fmt: skip

    size_items = r.sequence(("size",), top["size"], "numbers", length=2)
    size = tuple(r.number(("size", i), v, above=0, maximum=MAX_SIDE, unit=" px")
                 for i, v in enumerate(size_items))  # fmt: skip
    if size[0] * size[1] > MAX_AREA:
        raise r.fail(("size",), f"the world may cover at most {MAX_AREA:g} px^2, e.g. 5000 x "
                                f"5000 (got {size[0]:g} x {size[1]:g})")  # fmt: skip
    lane_width = r.number(("lane_width",), top.get("lane_width", DEFAULT_LANE_WIDTH),
                          minimum=MIN_LANE, unit=" px")  # fmt: skip
    if lane_width > max(size):
        raise r.fail(("lane_width",), f"must be <= the world's larger side {max(size):g} px "
                                      f"(got {lane_width:g})")  # fmt: skip

    start_map = r.mapping(("start",), top["start"], ("position", "heading"))
    start = Start(_point(r, ("start", "position"), start_map["position"], size),
                  r.number(("start", "heading"), start_map["heading"]))  # fmt: skip
    goal_map = r.mapping(("goal",), top["goal"], ("position", "radius"))
    goal = Goal(_point(r, ("goal", "position"), goal_map["position"], size),
                r.number(("goal", "radius"), goal_map["radius"], above=0))  # fmt: skip

    walls = []
    count = 0
    for i, line in enumerate(r.sequence(("walls",), top["walls"], "walls")):
        points = r.sequence(("walls", i), line, "points")
        if len(points) < 2:
            raise r.fail(("walls", i), f"a wall needs at least two points (got {len(points)})")
        pts = tuple(_point(r, ("walls", i, j), p, size) for j, p in enumerate(points))
        for j in range(1, len(pts)):
            if pts[j] == pts[j - 1]:
                raise r.fail(("walls", i, j), f"zero-length segment (got {list(pts[j])} twice)")
        count += len(pts) - 1
        if count > MAX_SEGMENTS:
            raise r.fail(("walls", i), f"too many wall segments (more than {MAX_SEGMENTS})")
        walls.append(pts)

    obstacles = []
    for i, item in enumerate(r.sequence(("obstacles",), top.get("obstacles", []), "obstacles")):
        path = ("obstacles", i)
        m = r.mapping(path, item, ("x", "y", "width", "height"))
        ob = Obstacle(
            r.number((*path, "x"), m["x"]),
            r.number((*path, "y"), m["y"]),
            r.number((*path, "width"), m["width"], above=0),
            r.number((*path, "height"), m["height"], above=0),
        )
        if ob.x < 0 or ob.y < 0 or ob.x + ob.width > size[0] or ob.y + ob.height > size[1]:
            raise r.fail(path, f"obstacle outside the world (got x={ob.x:g}, y={ob.y:g}, "
                               f"width={ob.width:g}, height={ob.height:g})")  # fmt: skip
        count += 4
        if count > MAX_SEGMENTS:
            raise r.fail(path, f"too many segments (more than {MAX_SEGMENTS})")
        obstacles.append(ob)

    return Track(name=name, size=size, start=start, goal=goal, walls=tuple(walls),
                 obstacles=tuple(obstacles), lane_width=lane_width, description=description,
                 source=doc.source)  # fmt: skip


def check_playable(track: Track, footprint: CarFootprint, doc: LocatedDocument | None = None):
    """Raise TrackFormatError when the start footprint touches a wall or lies in (or overlaps)
    an obstacle, when the goal's centre lies inside an obstacle, or when the goal is unreachable.

    (Start and goal positions outside the world are refused by the reader already.)"""
    from symnav.tracks.progress import is_reachable  # grid search; imported late to keep io light

    source = track.source or "<track>"
    doc = doc or LocatedDocument(source, None, {})
    rects = obstacle_rects(track.obstacles)
    corners = box_corners(*track.start.position, track.start.heading, footprint.length,
                          footprint.width)  # fmt: skip
    touches = box_touches_segments(corners, track.segments()).any()
    if touches or box_overlaps_rects(corners, rects).any():
        raise doc.error(("start",), f"the car's {footprint.length:g}x{footprint.width:g} px "
                        "footprint at the start touches a wall or obstacle "
                        f"(got position {list(track.start.position)}, "
                        f"heading {track.start.heading_deg:g})", TrackFormatError)  # fmt: skip
    if track.goal.contains(*track.start.position):
        raise doc.error(("goal",), "the start lies inside the goal circle, so every episode "
                        f"would end before it began (got start at {list(track.start.position)}, "
                        f"goal at {list(track.goal.position)} radius {track.goal.radius:g})",
                        TrackFormatError)  # fmt: skip
    inside = np.flatnonzero(points_in_rects(np.array([track.goal.position]), rects)[0])
    if inside.size:
        ob = track.obstacles[inside[0]]
        raise doc.error(("goal",), "the goal lies inside an obstacle (got goal at "
                        f"{list(track.goal.position)}, obstacles[{inside[0]}] at x={ob.x:g}, "
                        f"y={ob.y:g}, width={ob.width:g}, height={ob.height:g})",
                        TrackFormatError)  # fmt: skip
    if not is_reachable(track, footprint):
        raise doc.error(("goal",), "the goal cannot be reached from the start by a car "
                        f"{footprint.width:g} px wide (got goal at {list(track.goal.position)})",
                        TrackFormatError)  # fmt: skip


def loads(
    text: str,
    source: str = "<string>",
    footprint: CarFootprint | None = None,
    *,
    playable: bool = True,
) -> Track:
    """Parse and validate a track from YAML text. `playable=False` skips only the start-pose
    and reachability checks (the editor opens such a track so that it can be fixed)."""
    doc = parse(text, source, max_nodes=MAX_TRACK_NODES, error=TrackFormatError)
    track = _read(doc, Path(source).stem if source != "<string>" else "track")
    if playable:
        check_playable(track, footprint or CarFootprint(), doc)
    return track


def load(name_or_path: str | os.PathLike, footprint: CarFootprint | None = None) -> Track:
    """Load a built-in track by name (`map6`) or a track file by path.

    A bare name that is neither raises TrackNotFoundError listing the built-ins; a missing
    file (a name with a folder or a .yaml suffix) a located TrackFormatError.
    """
    path = builtin.resolve(name_or_path)
    if not os.path.lexists(path):
        if builtin.looks_like_path(name_or_path):
            raise TrackFormatError(str(path), 0, 0, (), builtin.missing(name_or_path))
        raise TrackNotFoundError(str(path), 0, 0, (), builtin.missing(name_or_path))
    text = read_text(path, MAX_FILE_BYTES, TrackFormatError)
    return loads(text, str(path), footprint)


def _num(value: float) -> int | float:
    return int(value) if float(value).is_integer() and abs(value) < 2**53 else float(value)


def _pt(p: tuple[float, float]) -> list:
    return [_num(p[0]), _num(p[1])]


def to_dict(track: Track) -> dict:
    """The plain-data form of a track, in the key order of the format."""
    data: dict[str, Any] = {"format": FORMAT_VERSION, "name": track.name}
    if track.description:
        data["description"] = track.description
    data["size"] = _pt(track.size)
    data["lane_width"] = _num(track.lane_width)
    data["start"] = {
        "position": _pt(track.start.position),
        "heading": _num(track.start.heading_deg),
    }
    data["goal"] = {"position": _pt(track.goal.position), "radius": _num(track.goal.radius)}
    data["walls"] = [[_pt(p) for p in line] for line in track.walls]
    data["obstacles"] = [
        {"x": _num(o.x), "y": _num(o.y), "width": _num(o.width), "height": _num(o.height)}
        for o in track.obstacles
    ]
    return data


class _TrackDumper(yaml.SafeDumper):
    """Writes the document and the list of walls in block style, and every point, polyline and
    small mapping (start, goal, an obstacle) on one line: `- {x: 400, y: 110, ...}`."""


class _Block(dict):
    """A mapping always written in block style (the document itself)."""


def _flat(value: Any) -> bool:
    """A scalar, or a list of scalars (a point)."""
    return not isinstance(value, (list, dict)) or (
        isinstance(value, list) and all(not isinstance(v, (list, dict)) for v in value)
    )


def _represent_list(dumper: yaml.SafeDumper, data: list):
    flow = all(_flat(v) for v in data)  # a point or a polyline
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


def _represent_dict(dumper: yaml.SafeDumper, data: dict):
    flow = not isinstance(data, _Block) and all(_flat(v) for v in data.values())
    return dumper.represent_mapping("tag:yaml.org,2002:map", data.items(), flow_style=flow)


_TrackDumper.add_representer(list, _represent_list)
_TrackDumper.add_representer(dict, _represent_dict)
_TrackDumper.add_representer(_Block, _represent_dict)


def dumps(track: Track) -> str:
    """The track as YAML text of format 1."""
    return yaml.dump(_Block(to_dict(track)), Dumper=_TrackDumper, sort_keys=False, width=100)


def save(track: Track, path: str | os.PathLike) -> None:
    """Write a track file atomically."""
    write_text_atomic(path, dumps(track))
