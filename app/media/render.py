"""The one renderer: a snapshot of the world in, an RGB array (H, W, 3) uint8 out.

The window viewer, the MP4 recorder, `symnav tracks show` and the editor all draw through
`Renderer`. It needs no window: it draws on an off-screen pygame surface, so it runs with
or without a display. World units are px, screen convention (x right, y down).
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from symnav.app.media.display import quiet_pygame
from symnav.physics.vehicle import VehicleParams
from symnav.tracks.geometry import box_corners
from symnav.tracks.infra.atomic_file import write_bytes_atomic
from symnav.tracks.model import Track

quiet_pygame()
import pygame  # noqa: E402  (after quiet_pygame: pygame prints its banner at import)

Color = tuple[int, int, int]
_CAR = VehicleParams()  # the default car: its size when a snapshot gives none


@dataclass(frozen=True)
class Palette:
    """Colours (R, G, B) of everything drawn; start green and goal red as in the paper."""

    void: Color = (60, 60, 66)
    floor: Color = (250, 250, 250)
    grid: Color = (228, 228, 232)
    wall: Color = (20, 20, 20)
    obstacle: Color = (110, 110, 118)
    start: Color = (0, 170, 0)
    goal: Color = (220, 0, 0)
    goal_area: Color = (255, 214, 214)
    car: Color = (30, 90, 220)
    car_crashed: Color = (150, 150, 150)
    car_outline: Color = (10, 30, 80)
    trail: Color = (240, 140, 0)
    hud_text: Color = (255, 255, 255)


PALETTE = Palette()


@dataclass(frozen=True)
class Beams:
    """Rangefinder beams of N cars with B beams each, in world units."""

    origins: np.ndarray  # (N, 2) beam origins [px]
    angles: np.ndarray  # (N, B) absolute world angles [rad]
    ranges: np.ndarray  # (N, B) measured ranges [px]
    max_range: float  # [px]

    def __post_init__(self) -> None:
        origins = np.asarray(self.origins, dtype=float).reshape(-1, 2)
        angles = np.asarray(self.angles, dtype=float).reshape(len(origins), -1)
        ranges = np.asarray(self.ranges, dtype=float).reshape(angles.shape)
        object.__setattr__(self, "origins", origins)
        object.__setattr__(self, "angles", angles)
        object.__setattr__(self, "ranges", ranges)

    def ends(self) -> np.ndarray:
        """End points (N, B, 2) [px] of every beam."""
        r = np.nan_to_num(self.ranges, nan=self.max_range, posinf=self.max_range)
        r = np.clip(r, 0.0, self.max_range)
        return self.origins[:, None, :] + r[..., None] * np.stack(
            (np.cos(self.angles), np.sin(self.angles)), axis=-1
        )


@dataclass(frozen=True, eq=False)
class Snapshot:
    """What to draw at one instant; plain data, no simulator objects."""

    track: Track
    cars: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (N, 3) x, y [px], θ [rad]
    car_size: tuple[float, float] = (_CAR.length, _CAR.width)  # (length, width) [px]
    beams: Beams | None = None
    trail: np.ndarray | None = None  # (K, 2) path of the first car [px]
    hud: tuple[tuple[str, str], ...] = ()  # (label, value) lines, top-left
    crashed: np.ndarray | None = None  # (N,) bool; crashed cars are drawn grey

    def __post_init__(self) -> None:
        object.__setattr__(self, "cars", np.asarray(self.cars, dtype=float).reshape(-1, 3))
        if self.trail is not None:
            object.__setattr__(self, "trail", np.asarray(self.trail, dtype=float).reshape(-1, 2))
        if self.crashed is not None:
            object.__setattr__(self, "crashed", np.asarray(self.crashed, dtype=bool).reshape(-1))
        object.__setattr__(self, "hud", tuple((str(k), str(v)) for k, v in self.hud))


@dataclass(frozen=True)
class View:
    """World → pixel transform: pixel = world · scale + offset (no rotation, y down)."""

    scale: float = 1.0  # [pixels per world px]
    offset: tuple[float, float] = (0.0, 0.0)  # pixel position of the world origin

    @classmethod
    def fit(cls, world: tuple[float, float], size: tuple[int, int], margin: float = 0.0) -> View:
        """The largest scale that shows the whole world inside `size` px, centred."""
        avail_w, avail_h = max(1.0, size[0] - 2 * margin), max(1.0, size[1] - 2 * margin)
        scale = min(avail_w / world[0], avail_h / world[1])
        return cls(scale, ((size[0] - world[0] * scale) / 2, (size[1] - world[1] * scale) / 2))

    def to_pixels(self, xy: np.ndarray | tuple[float, float]) -> np.ndarray:
        """World points (..., 2) [px] to pixel coordinates (float)."""
        return np.asarray(xy, dtype=float) * self.scale + np.asarray(self.offset)

    def to_world(self, px: np.ndarray | tuple[float, float]) -> np.ndarray:
        """Pixel coordinates (..., 2) to world points [px]."""
        return (np.asarray(px, dtype=float) - np.asarray(self.offset)) / self.scale

    def zoomed(self, factor: float, about: tuple[float, float]) -> View:
        """Scale by `factor`, keeping the world point under pixel `about` where it is."""
        scale = self.scale * factor
        ox = about[0] - (about[0] - self.offset[0]) * factor
        oy = about[1] - (about[1] - self.offset[1]) * factor
        return View(scale, (ox, oy))

    def panned(self, dx: float, dy: float) -> View:
        """Shift the picture by (dx, dy) pixels."""
        return View(self.scale, (self.offset[0] + dx, self.offset[1] + dy))


def _even_up(n: int) -> int:
    return n + (n % 2)


def _beam_color(t: float) -> Color:
    """Red at range 0 through yellow to green at the maximum range, t in [0, 1]."""
    t = min(1.0, max(0.0, t))
    if t < 0.5:
        return (220, int(round(400 * t)), 0)
    return (int(round(440 * (1.0 - t))), 200, 0)


class Renderer:
    """Draws snapshots of one track to an off-screen surface.

    `size` is the output (width, height) in pixels; the world is scaled to fit it keeping
    its aspect, centred. Without `size` the output is the world at 1 pixel per world px.
    With `even=True` (default) both output sides are rounded up to even numbers, as H.264
    in yuv420p requires. The static picture (floor, grid, walls, obstacles, start, goal) is
    drawn once per track and view and cached; a trail that grows from one frame to the next
    is drawn onto a copy of it one new segment at a time.

    After each `draw`, `changed` holds the rectangles where the frame differs from the one
    drawn before it (None: anywhere), counting what `draw` and `text_panel` drew, so a video
    encoder converts only those (app/media/record.py). With `exclusive=True` (nothing else draws
    on the surface) `draw` also repaints only those rectangles instead of the whole frame.
    """

    def __init__(
        self,
        track: Track,
        *,
        size: tuple[int, int] | None = None,
        show_beams: bool = True,
        even: bool = True,
        grid: float | None = None,
        margin: float = 0.0,
        palette: Palette = PALETTE,
        font_px: int = 16,
        exclusive: bool = False,
    ):
        self.show_beams = show_beams
        self._exclusive = exclusive
        self.palette = palette
        self.margin = margin
        self._track = track
        self._grid = grid
        self._even = even
        self._font_px = font_px
        self._font: pygame.font.Font | None | bool = False  # False: not tried yet
        self._background: pygame.Surface | None = None
        self._bg_key: tuple | None = None
        self._base: pygame.Surface | None = None  # the background with the trail drawn so far
        self._base_key: tuple | None = None
        self._trail_drawn = np.empty((0, 2))  # the trail points on the base, finite, [world px]
        # what was drawn over the base since it was last painted (None: unknown, repaint all)
        self._drawn: list[pygame.Rect] | None = None
        self.changed: list[pygame.Rect] | None = None
        if size is None:
            w, h = (math.ceil(track.size[0]), math.ceil(track.size[1]))
            self._size = (_even_up(w), _even_up(h)) if even else (w, h)
            self._view = View()
        else:
            self._size = (0, 0)
            self.resize(size)
        self._surface = pygame.Surface(self._size)

    # -- geometry ---------------------------------------------------------------------------

    @property
    def size(self) -> tuple[int, int]:
        """Output (width, height) [pixels]."""
        return self._size

    @property
    def view(self) -> View:
        """The current world → pixel transform."""
        return self._view

    @view.setter
    def view(self, view: View) -> None:
        self._view = view

    @property
    def track(self) -> Track:
        """The track drawn when a snapshot does not bring its own."""
        return self._track

    @track.setter
    def track(self, track: Track) -> None:
        self._track = track

    @property
    def grid(self) -> float | None:
        """Grid spacing [world px] drawn on the floor, or None for no grid."""
        return self._grid

    @grid.setter
    def grid(self, spacing: float | None) -> None:
        self._grid = spacing

    def resize(self, size: tuple[int, int]) -> None:
        """Change the output size and refit the view to the track."""
        w, h = max(2, int(size[0])), max(2, int(size[1]))
        self._size = (_even_up(w), _even_up(h)) if self._even else (w, h)
        self._surface = pygame.Surface(self._size)
        self._drawn = None
        self.fit()

    def fit(self) -> None:
        """Reset the view so that the whole track fits the output."""
        self._view = View.fit(self._track.size, self._size, self.margin)

    def to_pixels(self, xy: np.ndarray | tuple[float, float]) -> np.ndarray:
        """World points (..., 2) [px] to pixel coordinates."""
        return self._view.to_pixels(xy)

    def to_world(self, px: np.ndarray | tuple[float, float]) -> np.ndarray:
        """Pixel coordinates (..., 2) to world points [px]."""
        return self._view.to_world(px)

    def _px(self, xy) -> list[tuple[int, int]]:
        pts = np.rint(self._view.to_pixels(np.asarray(xy, dtype=float).reshape(-1, 2)))
        return [(int(x), int(y)) for x, y in pts]

    def _len(self, world_px: float, minimum: int = 1) -> int:
        return max(minimum, int(round(world_px * self._view.scale)))

    # -- drawing ----------------------------------------------------------------------------

    def background(self, track: Track | None = None) -> pygame.Surface:
        """The static picture of `track` (default: the renderer's) in the current view."""
        track = self._track if track is None else track
        key = (track, self._view, self._size, self._grid, self.palette)
        if self._background is None or self._bg_key != key:
            self._background = self._draw_static(track)
            self._bg_key = key
        return self._background

    def _draw_static(self, track: Track) -> pygame.Surface:
        pal = self.palette
        surf = pygame.Surface(self._size)
        surf.fill(pal.void)
        (x0, y0), (x1, y1) = self._px([(0.0, 0.0), track.size])
        pygame.draw.rect(surf, pal.floor, pygame.Rect(x0, y0, x1 - x0, y1 - y0))
        self._draw_grid(surf, track, (x0, y0, x1, y1))
        wall_w = self._len(3.0)
        for ob in track.obstacles:
            (ax, ay), (bx, by) = self._px([(ob.x, ob.y), (ob.x + ob.width, ob.y + ob.height)])
            rect = pygame.Rect(ax, ay, max(1, bx - ax), max(1, by - ay))
            pygame.draw.rect(surf, pal.obstacle, rect)
            pygame.draw.rect(surf, pal.wall, rect, max(1, wall_w // 2))
        for line in track.walls:
            pts = self._px(line)
            pygame.draw.lines(surf, pal.wall, False, pts, wall_w)
            if wall_w > 2:
                for p in pts:
                    pygame.draw.circle(surf, pal.wall, p, wall_w // 2)
        pygame.draw.rect(surf, pal.wall, pygame.Rect(x0, y0, x1 - x0, y1 - y0), wall_w)
        self._draw_goal(surf, track)
        self._draw_start(surf, track)
        return surf

    def _draw_grid(self, surf: pygame.Surface, track: Track, rect: tuple) -> None:
        if not self._grid or self._grid * self._view.scale < 4:
            return
        x0, y0, x1, y1 = rect
        for i in range(1, int(track.size[0] // self._grid) + 1):
            ((gx, _),) = self._px([(i * self._grid, 0.0)])
            pygame.draw.line(surf, self.palette.grid, (gx, y0), (gx, y1))
        for j in range(1, int(track.size[1] // self._grid) + 1):
            ((_, gy),) = self._px([(0.0, j * self._grid)])
            pygame.draw.line(surf, self.palette.grid, (x0, gy), (x1, gy))

    def _dot_px(self) -> int:
        return self._len(6.0, minimum=3)

    def _draw_goal(self, surf: pygame.Surface, track: Track) -> None:
        ((cx, cy),) = self._px([track.goal.position])
        radius = self._len(track.goal.radius, minimum=2)
        pygame.draw.circle(surf, self.palette.goal_area, (cx, cy), radius)
        pygame.draw.circle(surf, self.palette.goal, (cx, cy), radius, max(1, self._len(2.0)))
        pygame.draw.circle(surf, self.palette.goal, (cx, cy), self._dot_px())

    def _draw_start(self, surf: pygame.Surface, track: Track) -> None:
        x, y = track.start.position
        h = track.start.heading
        (cx, cy), tip = self._px([(x, y), (x + 18 * math.cos(h), y + 18 * math.sin(h))])
        pygame.draw.line(surf, self.palette.start, (cx, cy), tip, self._len(2.0))
        pygame.draw.circle(surf, self.palette.start, (cx, cy), self._dot_px())

    def draw(self, snapshot: Snapshot | None = None) -> pygame.Surface:
        """Draw one frame onto the renderer's surface and return that surface (`changed`
        says where it differs from the frame before)."""
        track = snapshot.track if snapshot is not None else self._track
        trail = None if snapshot is None else snapshot.trail
        self.changed = None  # (set when the frame is done; the HUD's panel is in `drawn`)
        base, grown = self._base_with(track, trail)
        before = None if grown is None or self._drawn is None else [*grown, *self._drawn]
        if self._exclusive and before is not None:
            for rect in before:
                self._surface.blit(base, rect, rect)
        else:
            self._surface.blit(base, (0, 0))
        self._drawn = drawn = []
        if snapshot is not None:
            if self.show_beams and snapshot.beams is not None:
                drawn.append(self._draw_beams(snapshot.beams))
            drawn.extend(self._draw_cars(snapshot))
            self._draw_hud(snapshot.hud)  # (text_panel adds its rectangle)
        drawn[:] = [r for r in drawn if r.width and r.height]
        self.changed = None if before is None else [*before, *drawn]
        return self._surface

    def _base_with(
        self, track: Track, trail: np.ndarray | None
    ) -> tuple[pygame.Surface, list[pygame.Rect] | None]:
        """The background of `track` with `trail` drawn on it, and where it changed since the
        last frame (None: the base was drawn afresh). A trail that extends the one drawn
        last time only adds its new segments."""
        background = self.background(track)
        points = np.empty((0, 2)) if trail is None else np.asarray(trail, dtype=float)
        points = points[np.isfinite(points).all(axis=1)] if len(points) else points.reshape(0, 2)
        key = (self._bg_key, id(background))
        old = self._trail_drawn
        extends = (
            self._base is not None
            and self._base_key == key
            and len(points) >= len(old)
            and np.array_equal(points[: len(old)], old)
        )
        if not extends:
            self._base = background.copy()
            self._base_key = key
            self._trail_drawn = np.empty((0, 2))
            old = self._trail_drawn
        grown: list[pygame.Rect] = []
        if len(points) >= 2 and len(points) > len(old):
            start = max(0, len(old) - 1)  # (the last point drawn begins the new segment)
            pts = self._px(points[start:])
            if len(pts) >= 2:
                grown.append(
                    pygame.draw.lines(self._base, self.palette.trail, False, pts, self._len(2.0))
                )
        self._trail_drawn = points.copy()
        return self._base, (grown if extends else None)

    def render(self, snapshot: Snapshot | None = None) -> np.ndarray:
        """Draw one frame and return it as an RGB array (H, W, 3) uint8."""
        surf = self.draw(snapshot)
        data = pygame.image.tobytes(surf, "RGB")
        w, h = surf.get_size()
        return np.frombuffer(data, dtype=np.uint8).reshape(h, w, 3).copy()

    @property
    def surface(self) -> pygame.Surface:
        """The surface of the last frame drawn (for blitting to a window)."""
        return self._surface

    def _draw_beams(self, beams: Beams) -> pygame.Rect:
        """The beams; returns the rectangle they cover."""
        ends = beams.ends()
        ratio = np.nan_to_num(beams.ranges / beams.max_range, nan=1.0, posinf=1.0)
        dot = self._len(2.0, minimum=2)
        covered = pygame.Rect(0, 0, 0, 0)
        for n in range(len(beams.origins)):
            (o,) = self._px([beams.origins[n]])
            for p, t in zip(self._px(ends[n]), ratio[n]):
                color = _beam_color(float(t))
                covered = _union(covered, pygame.draw.line(self._surface, color, o, p))
                if t < 1.0:
                    covered = _union(covered, pygame.draw.circle(self._surface, color, p, dot))
        return covered

    def _draw_cars(self, snapshot: Snapshot) -> list[pygame.Rect]:
        """The cars; returns the rectangles they cover."""
        length, width = snapshot.car_size
        pal = self.palette
        crashed = snapshot.crashed
        covered = []
        for i in range(len(snapshot.cars) - 1, -1, -1):  # the first car ends on top
            x, y, h = snapshot.cars[i]
            if not np.isfinite((x, y, h)).all():
                continue
            hit = crashed is not None and i < len(crashed) and bool(crashed[i])
            body = self._px(box_corners(x, y, h, length, width))
            covered.append(
                pygame.draw.polygon(self._surface, pal.car_crashed if hit else pal.car, body)
            )
            covered.append(pygame.draw.polygon(self._surface, pal.car_outline, body, 1))
            c, s = math.cos(h), math.sin(h)
            local = (
                (0.45 * length, 0.0),
                (0.2 * length, 0.3 * width),
                (0.2 * length, -0.3 * width),
            )
            nose = [(x + u * c - v * s, y + u * s + v * c) for u, v in local]
            covered.append(pygame.draw.polygon(self._surface, pal.car_outline, self._px(nose)))
        return covered

    def font(self) -> pygame.font.Font | None:
        """The HUD font, or None when pygame has no usable font (then text is skipped)."""
        if self._font is False:
            try:
                if not pygame.font.get_init():
                    pygame.font.init()
                self._font = pygame.font.Font(None, self._font_px)
            except (pygame.error, OSError, NotImplementedError, ImportError):
                self._font = None
        return self._font or None

    def text_panel(
        self,
        rows: Sequence[str | tuple[str, str]],
        where: tuple[int, int],
        *,
        anchor: str = "topleft",
    ) -> pygame.Rect | None:
        """Draw text on a translucent dark panel; `anchor` names the panel corner at `where`.

        A row is a line of text or a (label, value) pair; values line up in a second column.
        Returns the panel's rectangle, or None when there is no font or nothing to draw.
        """
        font = self.font()
        if font is None or not rows:
            return None
        color = self.palette.hud_text
        pairs = [(r, "") if isinstance(r, str) else r for r in rows]
        labels = [font.render(a, True, color) for a, _ in pairs]
        values = [font.render(b, True, color) if b else None for _, b in pairs]
        pad, gap, line_h = 4, 10, font.get_linesize() + 2
        column = max((img.get_width() for img, v in zip(labels, values) if v), default=0)
        widths = [
            column + gap + v.get_width() if v else img.get_width() for img, v in zip(labels, values)
        ]
        rect = pygame.Rect(0, 0, max(widths) + 2 * pad, line_h * len(pairs) + 2 * pad)
        setattr(rect, anchor, where)
        panel = pygame.Surface(rect.size, pygame.SRCALPHA)
        panel.fill((0, 0, 0, 160))
        self._surface.blit(panel, rect.topleft)
        if self._drawn is not None:
            self._drawn.append(rect.copy())
        if self.changed is not None:  # (a panel drawn after `draw` changed the frame too)
            self.changed.append(rect.copy())
        for i, (label, value) in enumerate(zip(labels, values)):
            y = rect.top + pad + i * line_h
            self._surface.blit(label, (rect.left + pad, y))
            if value is not None:
                self._surface.blit(value, (rect.left + pad + column + gap, y))
        return rect

    def _draw_hud(self, hud: tuple[tuple[str, str], ...]) -> pygame.Rect | None:
        return self.text_panel(hud, (6, 6))


def _union(a: pygame.Rect, b: pygame.Rect) -> pygame.Rect:
    """The rectangle covering both (an empty one covers nothing)."""
    if not (a.width and a.height):
        return b
    if not (b.width and b.height):
        return a
    return a.union(b)


def save_png(array: np.ndarray, path: str | os.PathLike) -> None:
    """Write an RGB array (H, W, 3) uint8 as a PNG file, atomically."""
    rgb = np.ascontiguousarray(array, dtype=np.uint8)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"expected an RGB array (H, W, 3) (got shape {rgb.shape})")
    surf = pygame.image.frombuffer(rgb.tobytes(), (rgb.shape[1], rgb.shape[0]), "RGB")
    buffer = io.BytesIO()
    pygame.image.save(surf, buffer, "frame.png")
    write_bytes_atomic(path, buffer.getvalue())


def render_track(track: Track, size: tuple[int, int] | None = None) -> np.ndarray:
    """The track alone (walls, obstacles, start, goal) as an RGB array (H, W, 3) uint8."""
    return Renderer(track, size=size).render(Snapshot(track))


def save_track_png(
    track: Track, path: str | os.PathLike, size: tuple[int, int] | None = None
) -> None:
    """`symnav tracks show TRACK -o track.png`: draw the track and write it as a PNG."""
    save_png(render_track(track, size), path)
