"""The track editor's model: editing state and commands, pure Python, no pygame.

`EditorModel` holds one track being edited: the tool, the selection, the wall being drawn,
the grid and its snapping, undo and redo (stacks of whole frozen `Track` values), drags,
and saving after the loader's validation. `app.gui.editor` is its window.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from symnav.tracks import track_file
from symnav.tracks.geometry import box_corners, box_touches_segments, point_segment_distance
from symnav.tracks.infra.atomic_file import write_text_atomic
from symnav.tracks.infra.source_file import read_text
from symnav.tracks.model import CarFootprint, Goal, Obstacle, Point, Start, Track

HEADING_STEP = 15.0  # [deg] heading snap and [ ] rotation step
MIN_GRID, MAX_GRID = 1.0, 200.0  # [px]


class Tool(enum.Enum):
    """What a left click does."""

    SELECT = "select"
    WALL = "wall"
    OBSTACLE = "obstacle"
    START = "start"
    GOAL = "goal"


@dataclass(frozen=True)
class Pick:
    """A thing on the track: `kind` is start, goal, wall, vertex, obstacle or corner."""

    kind: str
    index: int = 0  # wall or obstacle index
    part: int = 0  # vertex index in the wall, or corner index (0..3) of the obstacle


def new_track(name: str = "track", size: tuple[float, float] = (800.0, 600.0)) -> Track:
    """An empty room: start at the left facing right, goal at the right."""
    w, h = size
    return Track(name=name, size=(float(w), float(h)), start=Start((60.0, h / 2), 0.0),
                 goal=Goal((w - 60.0, h / 2), 20.0), walls=())  # fmt: skip


def load_for_editing(path: str | os.PathLike) -> tuple[Track, str]:
    """The track in `path` and a note; a track that parses but is not playable still opens.

    A missing file gives a new track named after it. A file that is not a valid track
    raises `TrackFormatError`.
    """
    path = Path(path)
    if not path.exists():
        return new_track(path.stem), f"new track: {path}"
    try:
        return track_file.load(path), f"opened {path}"
    except track_file.TrackFormatError as exc:
        try:  # when only playability failed, open it to be fixed
            text = read_text(path, track_file.MAX_FILE_BYTES, track_file.TrackFormatError)
            track = track_file.loads(text, str(path), playable=False)
        except track_file.TrackFormatError:
            raise exc from None
        return track, f"opened, but not playable yet: {exc}"


def _clean(track: Track) -> Track:
    """Drop repeated points, walls shorter than two points and empty obstacles."""
    walls = []
    for line in track.walls:
        pts = [line[0]] if line else []
        pts += [p for prev, p in zip(line[:-1], line[1:]) if p != prev]
        if len(pts) >= 2:
            walls.append(tuple(pts))
    obstacles = tuple(o for o in track.obstacles if o.width > 0 and o.height > 0)
    return dataclasses.replace(track, walls=tuple(walls), obstacles=obstacles)


def _rect(a: Point, b: Point) -> Obstacle:
    x0, x1 = sorted((a[0], b[0]))
    y0, y1 = sorted((a[1], b[1]))
    return Obstacle(x0, y0, x1 - x0, y1 - y0)


class EditorModel:
    """Editing state of one track: tool, selection, wall being drawn, grid, undo and redo."""

    def __init__(
        self,
        track: Track,
        *,
        grid: float = 10.0,
        snap: bool = True,
        footprint: CarFootprint | None = None,
        history: int = 500,
    ):
        self.tool = Tool.SELECT
        self.selection: Pick | None = None
        self.pending: list[Point] = []  # the wall polyline being drawn
        self.grid = grid
        self.snap = snap
        self.footprint = footprint or CarFootprint()
        self.status = ""
        self._track = track
        self._saved = track
        self._undo: list[Track] = []
        self._redo: list[Track] = []
        self._history = history
        self._base: Track | None = None  # track when the current drag began
        self._anchor: Point = (0.0, 0.0)

    # -- state ------------------------------------------------------------------------------

    @property
    def track(self) -> Track:
        """The track as it is now (including a drag in progress)."""
        return self._track

    @property
    def dirty(self) -> bool:
        """True when the track differs from the one last opened or saved."""
        return self._track != self._saved

    @property
    def can_undo(self) -> bool:
        return bool(self._undo) or bool(self.pending)

    @property
    def can_redo(self) -> bool:
        return bool(self._redo)

    def _apply(self, track: Track) -> bool:
        """Make `track` current as one undoable step; False when nothing changed."""
        track = _clean(track)
        if track == self._track:
            return False
        self._undo.append(self._track)
        del self._undo[: -self._history]
        self._redo.clear()
        self._track = track
        return True

    def undo(self) -> bool:
        """Undo the last step (or drop the last point of the wall being drawn)."""
        self._abort()
        if self.pending:
            self.pending.pop()
            return True
        if not self._undo:
            self.status = "nothing to undo"
            return False
        self._redo.append(self._track)
        self._track = self._undo.pop()
        self._check_selection()
        return True

    def redo(self) -> bool:
        """Redo the last undone step."""
        self._abort()
        if not self._redo:
            self.status = "nothing to redo"
            return False
        self._undo.append(self._track)
        self._track = self._redo.pop()
        self._check_selection()
        return True

    def _abort(self) -> None:
        """Drop a drag in progress."""
        if self._base is not None:
            self._track, self._base = self._base, None

    def _check_selection(self) -> None:
        s = self.selection
        if s is None:
            return
        t = self._track
        valid = (
            s.kind in ("start", "goal")
            or (s.kind == "wall" and s.index < len(t.walls))
            or (s.kind == "vertex" and s.index < len(t.walls) and s.part < len(t.walls[s.index]))
            or (s.kind in ("obstacle", "corner") and s.index < len(t.obstacles))
        )
        if not valid:
            self.selection = None

    # -- grid -------------------------------------------------------------------------------

    def set_tool(self, tool: Tool) -> None:
        """Switch tools; a wall being drawn is finished first."""
        if tool is not Tool.WALL and self.pending:
            self.finish_wall()
        self.tool = tool

    def set_grid(self, size: float) -> None:
        """Grid spacing [px], clipped to 1..200."""
        self.grid = float(min(MAX_GRID, max(MIN_GRID, size)))

    def snap_point(self, p: Point | np.ndarray) -> Point:
        """`p` clamped into the world, then onto the grid when snapping (else to 0.1 px)."""
        w, h = self._track.size
        x, y = float(p[0]), float(p[1])
        if self.snap:
            g = self.grid  # halves round up, not to even
            x, y = math.floor(x / g + 0.5) * g, math.floor(y / g + 0.5) * g
        else:
            x, y = round(x, 1), round(y, 1)
        return (min(w, max(0.0, x)), min(h, max(0.0, y)))

    def _snap_heading(self, degrees: float) -> float:
        step = HEADING_STEP if self.snap else 0.1
        return round(round(degrees / step) * step, 1) % 360.0

    # -- walls ------------------------------------------------------------------------------

    def add_wall_point(self, p: Point, *, axis_lock: bool = False) -> None:
        """Append a point to the wall being drawn; `axis_lock` keeps the segment H or V."""
        q = self.snap_point(p)
        if axis_lock and self.pending:
            last = self.pending[-1]
            q = (q[0], last[1]) if abs(q[0] - last[0]) >= abs(q[1] - last[1]) else (last[0], q[1])
        if not self.pending or q != self.pending[-1]:
            self.pending.append(q)

    def finish_wall(self) -> bool:
        """Add the wall being drawn to the track (needs two points)."""
        pts, self.pending = self.pending, []
        if len(pts) < 2:
            return False
        t = self._track
        self._apply(dataclasses.replace(t, walls=(*t.walls, tuple(pts))))
        self.selection = Pick("wall", len(self._track.walls) - 1)
        self.status = f"wall {len(self._track.walls)}: {len(pts)} points"
        return True

    def cancel(self) -> None:
        """Drop the wall being drawn, or else clear the selection."""
        if self.pending:
            self.pending = []
        else:
            self.selection = None

    # -- one-shot commands ------------------------------------------------------------------

    def set_start(self, position: Point, heading_deg: float | None = None) -> None:
        """Move the start to `position` (snapped); keep its heading unless one is given."""
        t = self._track
        heading = t.start.heading_deg if heading_deg is None else heading_deg
        self._apply(dataclasses.replace(t, start=Start(self.snap_point(position), heading)))

    def set_goal(self, position: Point | None = None, radius: float | None = None) -> None:
        """Move (snapped) and/or resize the goal."""
        t = self._track
        pos = t.goal.position if position is None else self.snap_point(position)
        r = t.goal.radius if radius is None else self._snap_radius(radius)
        self._apply(dataclasses.replace(t, goal=Goal(pos, r)))

    def _snap_radius(self, radius: float) -> float:
        if self.snap:
            return max(self.grid, math.floor(radius / self.grid + 0.5) * self.grid)
        return max(1.0, round(radius, 1))

    def rotate_start(self, degrees: float) -> None:
        """Turn the start heading by `degrees` (positive: clockwise on screen)."""
        s = self._track.start
        start = Start(s.position, round((s.heading_deg + degrees) % 360.0, 1))
        self._apply(dataclasses.replace(self._track, start=start))

    def grow_goal(self, steps: int) -> None:
        """Change the goal radius by `steps` grid steps (5 px without snapping)."""
        step = self.grid if self.snap else 5.0
        self.set_goal(radius=max(step, self._track.goal.radius + steps * step))

    def delete_selected(self) -> bool:
        """Delete the selected wall, vertex or obstacle (start and goal can only move)."""
        s, t = self.selection, self._track
        if s is None:
            self.status = "nothing selected"
            return False
        if s.kind in ("start", "goal"):
            self.status = f"the {s.kind} cannot be deleted, only moved"
            return False
        if s.kind == "wall":
            walls = t.walls[: s.index] + t.walls[s.index + 1 :]
            track = dataclasses.replace(t, walls=walls)
        elif s.kind == "vertex":
            line = t.walls[s.index]
            walls = list(t.walls)
            walls[s.index] = line[: s.part] + line[s.part + 1 :]
            track = dataclasses.replace(t, walls=tuple(walls))
        else:
            obstacles = t.obstacles[: s.index] + t.obstacles[s.index + 1 :]
            track = dataclasses.replace(t, obstacles=obstacles)
        self.selection = None
        self.status = f"deleted {s.kind}"
        return self._apply(track)

    # -- picking ----------------------------------------------------------------------------

    def pick(self, p: Point, tolerance: float) -> Pick | None:
        """The thing at world point `p` within `tolerance` [px]; small things win."""
        t = self._track
        x, y = p
        if math.dist(p, t.start.position) <= tolerance:
            return Pick("start")
        if math.dist(p, t.goal.position) <= tolerance:
            return Pick("goal")
        best: tuple[float, Pick] | None = None
        for i, line in enumerate(t.walls):
            for j, q in enumerate(line):
                d = math.dist(p, q)
                if d <= tolerance and (best is None or d < best[0]):
                    best = (d, Pick("vertex", i, j))
        for i, ob in enumerate(t.obstacles):
            for k, q in enumerate(ob.corners()):
                d = math.dist(p, q)
                if d <= tolerance and (best is None or d < best[0]):
                    best = (d, Pick("corner", i, k))
        if best is not None:
            return best[1]
        if math.dist(p, t.goal.position) <= t.goal.radius:
            return Pick("goal")
        for i in range(len(t.obstacles) - 1, -1, -1):
            ob = t.obstacles[i]
            if ob.x <= x <= ob.x + ob.width and ob.y <= y <= ob.y + ob.height:
                return Pick("obstacle", i)
        for i, line in enumerate(t.walls):
            segs = np.array([(*a, *b) for a, b in zip(line[:-1], line[1:])], dtype=float)
            if point_segment_distance(np.array([p], dtype=float), segs).min() <= tolerance:
                return Pick("wall", i)
        return None

    # -- drags: begin_*, then *_to while the mouse moves, then finish() -----------------------

    def _begin(self, at: Point) -> None:
        self._base = self._track
        self._anchor = (float(at[0]), float(at[1]))

    def begin_move(self, pick: Pick, at: Point) -> None:
        """Start moving `pick` (it becomes the selection) from world point `at`."""
        self.selection = pick
        self._begin(at)

    def move_to(self, at: Point) -> None:
        """Drag the selection so that the grab point follows `at` (snapped, kept in the world)."""
        if self._base is None or self.selection is None:
            return
        dx, dy = at[0] - self._anchor[0], at[1] - self._anchor[1]
        self._track = self._moved(self._base, self.selection, dx, dy)

    def _shift(self, ref: Point, pts: list[Point], dx: float, dy: float) -> tuple[float, float]:
        """The snapped shift of `ref` by (dx, dy), limited so every point stays in the world."""
        target = self.snap_point((ref[0] + dx, ref[1] + dy))
        dx, dy = target[0] - ref[0], target[1] - ref[1]
        xs, ys = [q[0] for q in pts], [q[1] for q in pts]
        w, h = self._track.size
        return (min(w - max(xs), max(-min(xs), dx)), min(h - max(ys), max(-min(ys), dy)))

    def _moved(self, t: Track, s: Pick, dx: float, dy: float) -> Track:
        if s.kind == "start":
            pos = self.snap_point((t.start.position[0] + dx, t.start.position[1] + dy))
            return dataclasses.replace(t, start=Start(pos, t.start.heading_deg))
        if s.kind == "goal":
            pos = self.snap_point((t.goal.position[0] + dx, t.goal.position[1] + dy))
            return dataclasses.replace(t, goal=Goal(pos, t.goal.radius))
        if s.kind in ("wall", "vertex"):
            line = list(t.walls[s.index])
            if s.kind == "vertex":
                q = line[s.part]
                line[s.part] = self.snap_point((q[0] + dx, q[1] + dy))
            else:
                sx, sy = self._shift(line[0], line, dx, dy)
                line = [(q[0] + sx, q[1] + sy) for q in line]
            walls = list(t.walls)
            walls[s.index] = tuple(line)
            return dataclasses.replace(t, walls=tuple(walls))
        ob = t.obstacles[s.index]
        corners = ob.corners()
        if s.kind == "corner":
            q = corners[s.part]
            moved = _rect(corners[(s.part + 2) % 4], self.snap_point((q[0] + dx, q[1] + dy)))
        else:
            sx, sy = self._shift(corners[0], list(corners), dx, dy)
            moved = Obstacle(ob.x + sx, ob.y + sy, ob.width, ob.height)
        obstacles = list(t.obstacles)
        obstacles[s.index] = moved
        return dataclasses.replace(t, obstacles=tuple(obstacles))

    def begin_obstacle(self, at: Point) -> None:
        """Start dragging out a new obstacle with one corner at `at`."""
        self._begin(self.snap_point(at))
        self.selection = Pick("obstacle", len(self._track.obstacles))

    def obstacle_to(self, at: Point) -> None:
        """Stretch the new obstacle's opposite corner to `at`."""
        if self._base is not None:
            ob = _rect(self._anchor, self.snap_point(at))
            self._track = dataclasses.replace(self._base, obstacles=(*self._base.obstacles, ob))

    def begin_start(self, at: Point) -> None:
        """Put the start at `at`; dragging then aims its heading."""
        self._begin(self.snap_point(at))
        s = self._track.start
        self._track = dataclasses.replace(self._track, start=Start(self._anchor, s.heading_deg))
        self.selection = Pick("start")

    def aim_start(self, at: Point) -> None:
        """Point the start heading from its position towards `at`."""
        if self._base is None:
            return
        dx, dy = at[0] - self._anchor[0], at[1] - self._anchor[1]
        if dx or dy:
            heading = self._snap_heading(math.degrees(math.atan2(dy, dx)))
            self._track = dataclasses.replace(self._track, start=Start(self._anchor, heading))

    def begin_goal(self, at: Point) -> None:
        """Put the goal centre at `at`; dragging then sets its radius."""
        self._begin(self.snap_point(at))
        goal = Goal(self._anchor, self._track.goal.radius)
        self._track = dataclasses.replace(self._track, goal=goal)
        self.selection = Pick("goal")

    def size_goal(self, at: Point) -> None:
        """Set the goal radius to the distance from its centre to `at`."""
        if self._base is not None:
            r = self._snap_radius(math.dist(self._anchor, at))
            self._track = dataclasses.replace(self._track, goal=Goal(self._anchor, r))

    def finish(self) -> bool:
        """End the drag in progress as one undoable step; False when nothing changed."""
        if self._base is None:
            return False
        base, self._base = self._base, None
        track, self._track = self._track, base
        changed = self._apply(track)
        if self.selection is not None and self.selection.kind == "corner":
            self.selection = Pick("obstacle", self.selection.index)
        self._check_selection()
        return changed

    @property
    def dragging(self) -> bool:
        return self._base is not None

    # -- checking and saving ----------------------------------------------------------------

    def start_footprint(self) -> tuple[np.ndarray, bool]:
        """The car's box (4, 2) [px] at the start pose, and whether it touches a wall."""
        t, fp = self._track, self.footprint
        corners = box_corners(*t.start.position, t.start.heading, fp.length, fp.width)
        return corners, bool(box_touches_segments(corners, t.segments()).any())

    def save(self, path: str | os.PathLike) -> bool:
        """Validate the track as the loader would, then write it atomically.

        An invalid track is not written; `status` then holds the loader's error.
        """
        if self.pending:
            self.finish_wall()
        track = dataclasses.replace(self._track, name=self._track.name or Path(path).stem)
        text = track_file.dumps(track)
        try:
            track_file.loads(text, str(path), self.footprint)
        except track_file.TrackFormatError as exc:
            self.status = f"not saved: {exc}"
            return False
        try:
            write_text_atomic(path, text)
        except OSError as exc:
            self.status = f"not saved: {path}: {exc.strerror or exc}"
            return False
        self._saved = self._track
        self.status = f"saved {path}"
        return True
