"""`symnav edit FILE.yaml`: the track editor's window.

`EditorApp` turns pygame events into `EditorModel` commands (`app.gui.editor_model`, the
editing state) and draws through `app.media.render.Renderer` plus overlays; `app.gui.window_loop`
runs it. Tests drive `EditorApp.handle(event)` and `EditorApp.frame()` under SDL's dummy
video driver.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from symnav.app.gui import window_loop
from symnav.app.gui.editor_model import HEADING_STEP, EditorModel, Tool, load_for_editing
from symnav.app.media import display
from symnav.app.media.display import DEFAULT_WINDOW, NoDisplayError
from symnav.app.media.render import Renderer, Snapshot
from symnav.tracks.model import CarFootprint, Point, Track

import pygame  # isort: skip  (app/media/render.py has silenced pygame's banner)

MIN_SCALE, MAX_SCALE = 0.05, 40.0  # [pixels per world px]
PICK_PX = 8  # pick tolerance [pixels]
DRAG_PX = 5  # a press that moves less than this is a click [pixels]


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
        size: tuple[int, int] = DEFAULT_WINDOW,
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

    def draw(self) -> pygame.Surface:
        """The picture: the track, the overlays, the status bar and the help (off-screen)."""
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
        return surf

    def frame(self) -> pygame.Surface:
        """Draw one frame to the window and return the window surface."""
        return window_loop.show(self.draw())

    def update(self) -> None:
        """The window loop's per-frame step: nothing, the editor changes only on events."""

    def _px(self, pts) -> list[tuple[int, int]]:
        arr = np.rint(self.renderer.to_pixels(np.asarray(pts, dtype=float).reshape(-1, 2)))
        return [(int(x), int(y)) for x, y in arr]

    def _draw_start_footprint(self, surf: pygame.Surface) -> None:
        corners, blocked = self.model.start_footprint()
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
        window_loop.run(self, fps, max_frames=max_frames)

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


def run_editor(path: str | os.PathLike, *, size: tuple[int, int] = DEFAULT_WINDOW) -> int:
    """`symnav edit FILE.yaml`: open the editor window; returns an exit code.

    Raises `TrackFormatError` when the file exists but is not a track, and `NoDisplayError`
    (a RuntimeError) when there is no display to show the window on.
    """
    track, note = load_for_editing(path)
    if display.ensure_video_driver() == "dummy":
        raise NoDisplayError(f"edit needs a display ({display.headless_reason()})")
    app = EditorApp(path, track=track, size=size)
    app.model.status = note
    try:
        app.run()
    finally:
        app.close()
    return 0
