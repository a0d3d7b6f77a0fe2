"""The renderer: pixels where the track's parts must be, cars, beams, shapes, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from symnav.app.media.render import PALETTE, Beams, Renderer, Snapshot, View, render_track, save_png
from symnav.tracks import builtin, track_file


def _at(image: np.ndarray, renderer: Renderer, xy: tuple[float, float]) -> tuple[int, ...]:
    px, py = np.rint(renderer.to_pixels(xy)).astype(int)
    return tuple(int(c) for c in image[py, px])


@pytest.mark.parametrize("size", [None, (801, 301)])
def test_track_parts_are_where_the_track_says(corridor, size):
    renderer = Renderer(corridor, size=size)
    image = renderer.render(Snapshot(corridor))
    assert _at(image, renderer, (200.0, 20.0)) == PALETTE.wall
    assert _at(image, renderer, (200.0, 100.0)) == PALETTE.wall
    assert _at(image, renderer, corridor.start.position) == PALETTE.start
    assert _at(image, renderer, corridor.goal.position) == PALETTE.goal
    assert _at(image, renderer, (200.0, 60.0)) == PALETTE.floor
    assert _at(image, renderer, (200.0, 110.0)) == PALETTE.floor


def _near(image: np.ndarray, renderer: Renderer, xy, color: tuple[int, ...]) -> bool:
    """True when `color` is within one pixel of where world point `xy` lands."""
    px, py = np.rint(renderer.to_pixels(xy)).astype(int)
    window = image[max(0, py - 1) : py + 2, max(0, px - 1) : px + 2]
    return bool((window == color).all(axis=-1).any())


def _check_track_parts(track, renderer: Renderer) -> None:
    image = renderer.render(Snapshot(track))
    assert _at(image, renderer, track.start.position) == PALETTE.start
    assert _at(image, renderer, track.goal.position) == PALETTE.goal
    keep_clear = [(track.start.position, 12.0), (track.goal.position, track.goal.radius + 4)]
    for x0, y0, x1, y1 in track.segments():
        mid = ((x0 + x1) / 2, (y0 + y1) / 2)
        if all(np.hypot(mid[0] - c[0], mid[1] - c[1]) > r for c, r in keep_clear):
            assert _near(image, renderer, mid, PALETTE.wall), (track.name, mid)


@pytest.mark.parametrize("name", builtin.names())
def test_builtin_track_parts_are_drawn(name):
    track = track_file.load(name)
    _check_track_parts(track, Renderer(track, size=(640, 480)))


@pytest.mark.parametrize("size", [None, (640, 480), (217, 151)])
def test_every_segment_is_drawn(box_track, corridor, size):
    for track in (box_track, corridor):
        _check_track_parts(track, Renderer(track, size=size))


def test_obstacle_is_filled(box_track):
    renderer = Renderer(box_track)
    image = renderer.render(Snapshot(box_track))
    assert _at(image, renderer, (150.0, 150.0)) == PALETTE.obstacle
    assert _at(image, renderer, (130.0, 150.0)) == PALETTE.wall  # its outline
    assert _at(image, renderer, (100.0, 100.0)) == PALETTE.floor


def test_shape_dtype_and_even_sides(corridor):
    assert Renderer(corridor).render().shape == (120, 400, 3)
    image = Renderer(corridor, size=(333, 101)).render(Snapshot(corridor))
    assert image.dtype == np.uint8 and image.shape == (102, 334, 3)
    odd = Renderer(corridor, size=(333, 101), even=False).render()
    assert odd.shape == (101, 333, 3)


def test_car_colour_at_its_centre(corridor):
    renderer = Renderer(corridor)
    pose = (200.0, 60.0, 0.4)
    image = renderer.render(Snapshot(corridor, cars=np.array([pose])))
    assert _at(image, renderer, pose[:2]) == PALETTE.car
    crashed = renderer.render(Snapshot(corridor, cars=[pose], crashed=[True]))
    assert _at(crashed, renderer, pose[:2]) == PALETTE.car_crashed
    # The box is oriented: 8 px behind the centre is car, 15 px to the side is floor.
    behind = (200.0 - 8 * np.cos(0.4), 60.0 - 8 * np.sin(0.4))
    beside = (200.0 - 15 * np.sin(0.4), 60.0 + 15 * np.cos(0.4))
    assert _at(image, renderer, behind) == PALETTE.car
    assert _at(image, renderer, beside) == PALETTE.floor


def test_beams_are_drawn_and_can_be_hidden(corridor):
    beams = Beams(origins=[[100.0, 60.0]], angles=[[0.0, np.pi / 2]], ranges=[[8.0, 40.0]],
                  max_range=80.0)  # fmt: skip
    snap = Snapshot(corridor, beams=beams)
    renderer = Renderer(corridor)
    image = renderer.render(snap)
    near, far = _at(image, renderer, (104.0, 60.0)), _at(image, renderer, (100.0, 90.0))
    assert near != PALETTE.floor and far != PALETTE.floor
    assert near[0] > near[1]  # a short range is red ...
    assert far[1] > near[1]  # ... a longer one greener
    assert _at(image, renderer, (130.0, 60.0)) == PALETTE.floor  # beam ends at its range
    renderer.show_beams = False
    assert _at(renderer.render(snap), renderer, (104.0, 60.0)) == PALETTE.floor


def test_trail_and_hud_are_drawn(corridor):
    renderer = Renderer(corridor)
    trail = np.array([[250.0, 40.0], [300.0, 40.0], [350.0, 80.0]])
    image = renderer.render(Snapshot(corridor, trail=trail, hud=(("tick", "12"),)))
    assert _at(image, renderer, (275.0, 40.0)) == PALETTE.trail
    if renderer.font() is not None:
        assert (image[2:20, 2:60] != PALETTE.floor).any(axis=-1).sum() > 50


def test_render_is_deterministic(box_track):
    beams = Beams([[80.0, 150.0]], [np.linspace(-1, 1, 5)], [np.full(5, 50.0)], 100.0)
    snap = Snapshot(box_track, cars=[[60.0, 150.0, 0.0]], beams=beams,
                    trail=[[40.0, 150.0], [60.0, 150.0]], hud=(("gen", "3"),))  # fmt: skip
    first = Renderer(box_track, size=(400, 300)).render(snap)
    again = Renderer(box_track, size=(400, 300))
    again.render(Snapshot(box_track))
    assert np.array_equal(first, again.render(snap))


def test_view_round_trips_and_zooms_about_a_pixel():
    view = View.fit((400.0, 100.0), (800, 400), margin=10.0)
    assert view.scale == pytest.approx(1.95)
    xy = np.array([[12.5, 80.0], [400.0, 0.0]])
    assert np.allclose(view.to_world(view.to_pixels(xy)), xy)
    zoomed = view.zoomed(2.0, (300.0, 200.0))
    assert np.allclose(zoomed.to_world((300.0, 200.0)), view.to_world((300.0, 200.0)))
    assert np.allclose(view.panned(5, -3).to_pixels((0, 0)), view.to_pixels((0, 0)) + (5, -3))


def test_save_png_round_trips(tmp_path, corridor):
    import pygame

    image = render_track(corridor)
    save_png(image, tmp_path / "track.png")
    loaded = pygame.surfarray.array3d(pygame.image.load(str(tmp_path / "track.png")))
    assert np.array_equal(loaded.transpose(1, 0, 2), image)


def test_changed_covers_a_panel_drawn_after_the_frame(corridor):
    """What `draw` and a later `text_panel` (as the viewer's status line) drew is in `changed`,
    and an exclusive renderer's partial repaint equals a whole one."""
    exclusive, whole = Renderer(corridor, exclusive=True), Renderer(corridor)
    pose = np.array([[60.0, 30.0, 0.0]])
    for k, renderer in enumerate((exclusive, whole)):
        renderer.draw(Snapshot(corridor, cars=pose, trail=np.array([[40.0, 30.0], [60.0, 30.0]])))
        renderer.text_panel([f"status {k}"], (6, renderer.size[1] - 6), anchor="bottomleft")
    assert exclusive.changed is None  # (the first frame: anything may have changed)
    before = np.frombuffer(exclusive.surface.get_view("1"), np.uint8).copy()
    later = Snapshot(
        corridor,
        cars=pose + [[5.0, 0.0, 0.0]],
        trail=np.array([[40.0, 30.0], [60.0, 30.0], [60.0, 48.0]]),  # (grows away from the car)
    )
    for renderer in (exclusive, whole):
        renderer.draw(later)
        renderer.text_panel(
            ["a longer status line"], (6, renderer.size[1] - 6), anchor="bottomleft"
        )
    after = np.frombuffer(exclusive.surface.get_view("1"), np.uint8)
    assert np.array_equal(after, np.frombuffer(whole.surface.get_view("1"), np.uint8))
    width, height = exclusive.size
    differs = (after != before).reshape(height, -1).reshape(height, width, 4).any(axis=2)
    covered = np.zeros((height, width), bool)
    for rect in exclusive.changed:
        covered[max(0, rect.top) : rect.bottom, max(0, rect.left) : rect.right] = True
    assert differs.any() and not (differs & ~covered).any()
