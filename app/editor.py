"""`symnav edit FILE.yaml`: a track editor window.

`EditorModel` is the editing state and its commands, pure Python over frozen `Track`
values (undo and redo are stacks of whole tracks). `EditorApp` turns pygame events into
model commands and draws through `app.render.Renderer` plus overlays. Tests drive
`EditorApp.handle(event)` and `EditorApp.frame()` under SDL's dummy video driver.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from symnav.app import display
from symnav.app.render import Renderer, Snapshot
from symnav.tracks import track_file
from symnav.tracks.atomic_file import write_text_atomic
from symnav.tracks.geometry import box_corners, box_touches_segments, point_segment_distance
from symnav.tracks.model import CarFootprint, Goal, Obstacle, Point, Start, Track

import pygame  # isort: skip  (app.render has silenced pygame's banner)

HEADING_STEP = 15.0  # [deg] heading snap and [ ] rotation step
MIN_GRID, MAX_GRID = 1.0, 200.0  # [px]
MIN_SCALE, MAX_SCALE = 0.05, 40.0  # [pixels per world px]
PICK_PX = 8  # pick tolerance [pixels]
DRAG_PX = 5  # a press that moves less than this is a click [pixels]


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
            track = track_file.loads(path.read_text(encoding="utf-8"), str(path), playable=False)
        except (OSError, UnicodeDecodeError, track_file.TrackFormatError):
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

    def add_obstacle(self, a: Point, b: Point) -> bool:
        """Add the rectangle with opposite corners `a` and `b` (snapped)."""
        ob = _rect(self.snap_point(a), self.snap_point(b))
        t = self._track
        if ob.width <= 0 or ob.height <= 0:
            return False
        self._apply(dataclasses.replace(t, obstacles=(*t.obstacles, ob)))
        self.selection = Pick("obstacle", len(self._track.obstacles) - 1)
        return True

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

    # -- saving -----------------------------------------------------------------------------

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


HELP = (
    ("1 / v", "select: click picks, drag moves; corners resize"),
    ("2 / w", "wall: click adds points, Enter / right-click ends"),
    ("3 / o", "obstacle: drag a rectangle"),
    ("4 / t", "start: click places, drag aims the heading"),
    ("5 / g", "goal: click places, drag or wheel sizes"),
    ("[  ]", "turn start / resize goal (selected or tool)"),
    ("Del / Bksp", "delete selection (Bksp: last wall point)"),
    ("Esc", "drop the wall being drawn / deselect"),
    ("n", "snap to grid on / off"),
    (",  .", "grid smaller / larger"),
    ("shift", "wall segments horizontal or vertical"),
    ("wheel + -", "zoom;  f / 0: fit the track"),
    ("mid-drag, arrows", "pan"),
    ("ctrl+z", "undo;  ctrl+y / ctrl+shift+z: redo"),
    ("ctrl+s", "save (validated first)"),
    ("ctrl+q", "quit;  F1 / h: this help"),
)

_TOOL_KEYS = {
    pygame.K_1: Tool.SELECT, pygame.K_v: Tool.SELECT,
    pygame.K_2: Tool.WALL, pygame.K_w: Tool.WALL,
    pygame.K_3: Tool.OBSTACLE, pygame.K_o: Tool.OBSTACLE,
    pygame.K_4: Tool.START, pygame.K_t: Tool.START,
    pygame.K_5: Tool.GOAL, pygame.K_g: Tool.GOAL,
}  # fmt: skip
_PAN = {pygame.K_LEFT: (1, 0), pygame.K_RIGHT: (-1, 0), pygame.K_UP: (0, 1),
        pygame.K_DOWN: (0, -1)}  # fmt: skip
_HIGHLIGHT = (0, 150, 255)
_PENDING = (0, 110, 230)


class EditorApp:
    """The editor window: events → `EditorModel` commands, frames drawn by `Renderer`."""

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        track: Track | None = None,
        size: tuple[int, int] = (1100, 760),
        grid: float = 10.0,
        footprint: CarFootprint | None = None,
    ):
        self.path = Path(path)
        note = ""
        if track is None:
            track, note = load_for_editing(self.path)
        self.model = EditorModel(track, grid=grid, footprint=footprint)
        self.model.status = note
        self.screen = display.open_window(size, f"symnav edit {self.path.name}")
        size = self.screen.get_size()
        self.renderer = Renderer(track, size=size, even=False, margin=30, grid=grid, font_px=18)
        self.running = True
        self.show_help = True
        self._mouse: tuple[int, int] = (0, 0)
        self._press: tuple[int, int] | None = None  # left press position, while held
        self._panning = False
        self._quit_armed = False

    # -- events -----------------------------------------------------------------------------

    def world(self, pos: tuple[float, float]) -> Point:
        """World point [px] under window pixel `pos`."""
        x, y = self.renderer.to_world(pos)
        return (float(x), float(y))

    def handle(self, event: pygame.event.Event) -> None:
        """Apply one pygame event."""
        kind = event.type
        if kind == pygame.QUIT:
            self.request_quit()
        elif kind == pygame.VIDEORESIZE:
            view = self.renderer.view
            self.renderer.resize(event.size)
            self.renderer.view = view
        elif kind == pygame.KEYDOWN:
            self._key(event.key, getattr(event, "mod", 0))
        elif kind == pygame.MOUSEBUTTONDOWN:
            self._mouse = event.pos
            self._button_down(event.pos, event.button)
        elif kind == pygame.MOUSEBUTTONUP:
            self._mouse = event.pos
            self._button_up(event.button)
        elif kind == pygame.MOUSEMOTION:
            self._motion(event.pos)
        elif kind == pygame.MOUSEWHEEL:
            self._wheel(event.y)

    def request_quit(self) -> None:
        """Quit, but ask for a second request when there are unsaved changes."""
        if self.model.dirty and not self._quit_armed:
            self._quit_armed = True
            self.model.status = "unsaved changes: quit again to discard them, ctrl+s saves"
        else:
            self.running = False

    def _key(self, key: int, mod: int) -> None:
        m = self.model
        ctrl = bool(mod & (pygame.KMOD_CTRL | pygame.KMOD_META))
        shift = bool(mod & pygame.KMOD_SHIFT)
        if key not in (pygame.K_q, pygame.K_LCTRL, pygame.K_RCTRL):
            self._quit_armed = False
        if ctrl:
            if key == pygame.K_s:
                m.save(self.path)
            elif (key == pygame.K_z and shift) or key == pygame.K_y:
                m.redo()
            elif key == pygame.K_z:
                m.undo()
            elif key == pygame.K_q:
                self.request_quit()
            return
        if key in (pygame.K_F1, pygame.K_h):
            self.show_help = not self.show_help
        elif key in _TOOL_KEYS:
            m.set_tool(_TOOL_KEYS[key])
        elif key in (pygame.K_RETURN, pygame.K_KP_ENTER):
            m.finish_wall()
        elif key == pygame.K_ESCAPE:
            m.cancel()
        elif key == pygame.K_BACKSPACE and m.pending:
            m.pending.pop()
        elif key in (pygame.K_DELETE, pygame.K_BACKSPACE):
            m.delete_selected()
        elif key == pygame.K_n:
            m.snap = not m.snap
            m.status = f"snap to grid {'on' if m.snap else 'off'}"
        elif key in (pygame.K_COMMA, pygame.K_PERIOD):
            m.set_grid(m.grid / 2 if key == pygame.K_COMMA else m.grid * 2)
            m.status = f"grid {m.grid:g} px"
        elif key in (pygame.K_LEFTBRACKET, pygame.K_RIGHTBRACKET):
            self._adjust(-1 if key == pygame.K_LEFTBRACKET else 1)
        elif key in (pygame.K_PLUS, pygame.K_EQUALS, pygame.K_KP_PLUS):
            self.zoom(1.25, self._centre())
        elif key in (pygame.K_MINUS, pygame.K_KP_MINUS):
            self.zoom(0.8, self._centre())
        elif key in (pygame.K_f, pygame.K_0, pygame.K_KP0):
            self.renderer.track = m.track
            self.renderer.fit()
        elif key in _PAN:
            dx, dy = _PAN[key]
            self.renderer.view = self.renderer.view.panned(40 * dx, 40 * dy)

    def _adjust(self, direction: int) -> None:
        m = self.model
        target = m.selection.kind if m.selection else m.tool.value
        if target == "start":
            m.rotate_start(direction * HEADING_STEP)
        elif target == "goal":
            m.grow_goal(direction)
        else:
            m.status = "[ ] turn the start or resize the goal: select one first"

    def _centre(self) -> tuple[float, float]:
        w, h = self.renderer.size
        return (w / 2, h / 2)

    def zoom(self, factor: float, about: tuple[float, float]) -> None:
        """Zoom by `factor` about window pixel `about`, within sane limits."""
        view = self.renderer.view
        factor = min(MAX_SCALE / view.scale, max(MIN_SCALE / view.scale, factor))
        self.renderer.view = view.zoomed(factor, about)

    def _button_down(self, pos: tuple[int, int], button: int) -> None:
        m = self.model
        if button == 2:
            self._panning = True
            return
        if button == 3:
            if m.tool is Tool.WALL:
                m.finish_wall()
            else:
                m.cancel()
            return
        if button != 1:
            return  # 4 and 5: the wheel, handled as MOUSEWHEEL
        self._quit_armed = False
        self._press = pos
        p = self.world(pos)
        if m.tool is Tool.SELECT:
            pick = m.pick(p, PICK_PX / self.renderer.view.scale)
            m.selection = pick
            if pick is not None:
                m.begin_move(pick, p)
        elif m.tool is Tool.WALL:
            m.add_wall_point(p, axis_lock=bool(pygame.key.get_mods() & pygame.KMOD_SHIFT))
        elif m.tool is Tool.OBSTACLE:
            m.begin_obstacle(p)
        elif m.tool is Tool.START:
            m.begin_start(p)
        elif m.tool is Tool.GOAL:
            m.begin_goal(p)

    def _motion(self, pos: tuple[int, int]) -> None:
        m = self.model
        last, self._mouse = self._mouse, pos
        if self._panning:
            view = self.renderer.view
            self.renderer.view = view.panned(pos[0] - last[0], pos[1] - last[1])
            return
        if self._press is None or not m.dragging:
            return
        p = self.world(pos)
        moved = math.dist(pos, self._press) >= DRAG_PX
        if m.tool is Tool.SELECT:
            m.move_to(p)
        elif m.tool is Tool.OBSTACLE:
            m.obstacle_to(p)
        elif m.tool is Tool.START and moved:
            m.aim_start(p)
        elif m.tool is Tool.GOAL and moved:
            m.size_goal(p)

    def _button_up(self, button: int) -> None:
        if button == 2:
            self._panning = False
        elif button == 1:
            self._press = None
            self.model.finish()

    def _wheel(self, steps: int) -> None:
        if self.model.tool is Tool.GOAL and not self.model.dragging:
            self.model.grow_goal(int(steps))
        elif steps:
            self.zoom(1.15 ** float(steps), self._mouse)

    # -- drawing ----------------------------------------------------------------------------

    def frame(self) -> pygame.Surface:
        """Draw one frame to the window and return the window surface."""
        m = self.model
        self.renderer.grid = m.grid if m.snap else None
        surf = self.renderer.draw(Snapshot(m.track))
        self._draw_start_footprint(surf)
        self._draw_selection(surf)
        self._draw_pending(surf)
        self._draw_cursor(surf)
        self._draw_status()
        if self.show_help:
            self.renderer.text_panel(HELP, (surf.get_width() - 6, 6), anchor="topright")
        screen = pygame.display.get_surface() or self.screen
        screen.blit(surf, (0, 0))
        pygame.display.flip()
        return screen

    def _px(self, pts) -> list[tuple[int, int]]:
        arr = np.rint(self.renderer.to_pixels(np.asarray(pts, dtype=float).reshape(-1, 2)))
        return [(int(x), int(y)) for x, y in arr]

    def _draw_start_footprint(self, surf: pygame.Surface) -> None:
        t, fp = self.model.track, self.model.footprint
        corners = box_corners(*t.start.position, t.start.heading, fp.length, fp.width)
        blocked = box_touches_segments(corners, t.segments()).any()
        color = self.renderer.palette.goal if blocked else self.renderer.palette.start
        pygame.draw.polygon(surf, color, self._px(corners), 2 if blocked else 1)

    def _handles(self, surf: pygame.Surface, pts, color=_HIGHLIGHT) -> None:
        for x, y in self._px(pts):
            pygame.draw.rect(surf, color, pygame.Rect(x - 3, y - 3, 7, 7), 2)

    def _draw_selection(self, surf: pygame.Surface) -> None:
        s, t = self.model.selection, self.model.track
        if s is None:
            return
        if s.kind in ("start", "goal"):
            item = t.start if s.kind == "start" else t.goal
            ((cx, cy),) = self._px([item.position])
            r = 10 if s.kind == "start" else int(t.goal.radius * self.renderer.view.scale) + 4
            pygame.draw.circle(surf, _HIGHLIGHT, (cx, cy), r, 2)
        elif s.kind in ("wall", "vertex") and s.index < len(t.walls):
            line = t.walls[s.index]
            pygame.draw.lines(surf, _HIGHLIGHT, False, self._px(line), 2)
            self._handles(surf, line)
            if s.kind == "vertex" and s.part < len(line):
                ((x, y),) = self._px([line[s.part]])
                pygame.draw.rect(surf, _HIGHLIGHT, pygame.Rect(x - 4, y - 4, 9, 9))
        elif s.index < len(t.obstacles):
            corners = t.obstacles[s.index].corners()
            pygame.draw.lines(surf, _HIGHLIGHT, True, self._px(corners), 2)
            self._handles(surf, corners)

    def _draw_pending(self, surf: pygame.Surface) -> None:
        m = self.model
        if not m.pending:
            return
        pts = self._px(m.pending)
        if len(pts) >= 2:
            pygame.draw.lines(surf, _PENDING, False, pts, 3)
        self._handles(surf, m.pending, _PENDING)
        (cursor,) = self._px([m.snap_point(self.world(self._mouse))])
        pygame.draw.line(surf, _PENDING, pts[-1], cursor, 1)

    def _draw_cursor(self, surf: pygame.Surface) -> None:
        if self.model.tool is Tool.SELECT or self._panning:
            return
        ((x, y),) = self._px([self.model.snap_point(self.world(self._mouse))])
        pygame.draw.line(surf, _PENDING, (x - 6, y), (x + 6, y))
        pygame.draw.line(surf, _PENDING, (x, y - 6), (x, y + 6))

    def status_lines(self) -> list[str]:
        """The status bar: the last message (wrapped) and the editor state."""
        m = self.model
        x, y = self.world(self._mouse)
        state = (f"{m.tool.value}  |  snap {'on' if m.snap else 'off'}, grid {m.grid:g} px  |  "
                 f"zoom {self.renderer.view.scale * 100:.0f}%  |  ({x:.0f}, {y:.0f}) px  |  "
                 f"{self.path.name}{' (modified)' if m.dirty else ''}  |  F1: help")  # fmt: skip
        font = self.renderer.font()
        width = self.renderer.size[0] - 20
        lines = _wrap(m.status, font, width) if m.status else []
        return [*lines[-4:], state]

    def _draw_status(self) -> None:
        where = (6, self.renderer.size[1] - 6)
        self.renderer.text_panel(self.status_lines(), where, anchor="bottomleft")

    def run(self, *, fps: int = 60, max_frames: int | None = None) -> None:
        """Handle events and draw until the user quits (or `max_frames` frames were drawn)."""
        clock = pygame.time.Clock()
        frames = 0
        while self.running and (max_frames is None or frames < max_frames):
            for event in pygame.event.get():
                self.handle(event)
            self.frame()
            frames += 1
            clock.tick(fps)

    def close(self) -> None:
        """Close the window."""
        display.close_window()


def _wrap(text: str, font: pygame.font.Font | None, width: int) -> list[str]:
    """Split `text` into lines no wider than `width` pixels (by words)."""
    if font is None:
        return [text]
    lines: list[str] = []
    for paragraph in text.splitlines() or [""]:
        line = ""
        for word in paragraph.split(" "):
            candidate = f"{line} {word}" if line else word
            if line and font.size(candidate)[0] > width:
                lines.append(line)
                line = word
            else:
                line = candidate
        lines.append(line)
    return lines


def run_editor(path: str | os.PathLike, *, size: tuple[int, int] = (1100, 760)) -> int:
    """`symnav edit FILE.yaml`: open the editor window; returns an exit code.

    Raises `TrackFormatError` when the file exists but is not a track, and RuntimeError
    when there is no display to show the window on.
    """
    track, note = load_for_editing(path)
    if display.ensure_video_driver() == "dummy":
        raise RuntimeError("symnav edit needs a display (no DISPLAY or WAYLAND_DISPLAY set)")
    app = EditorApp(path, track=track, size=size)
    app.model.status = note
    try:
        app.run()
    finally:
        app.close()
    return 0
