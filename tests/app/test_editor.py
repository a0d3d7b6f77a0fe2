"""The editor window, driven by scripted pygame events under SDL's dummy video driver."""

from __future__ import annotations

import numpy as np
import pygame
import pytest

from symnav.app.gui.editor import EditorApp, run_editor
from symnav.app.gui.editor_model import Pick
from symnav.app.media.display import NoDisplayError
from symnav.app.media.render import PALETTE
from symnav.tracks import track_file


@pytest.fixture
def app(tmp_path):
    editor = EditorApp(tmp_path / "drawn.yaml", size=(900, 700))
    yield editor
    editor.close()


def _px(app: EditorApp, xy) -> tuple[int, int]:
    x, y = np.rint(app.renderer.to_pixels(xy)).astype(int)
    return (int(x), int(y))


def _key(app: EditorApp, key: int, mod: int = 0) -> None:
    app.handle(pygame.event.Event(pygame.KEYDOWN, key=key, mod=mod, unicode=""))


def _click(app: EditorApp, xy, button: int = 1) -> None:
    pos = _px(app, xy)
    app.handle(pygame.event.Event(pygame.MOUSEMOTION, pos=pos, rel=(0, 0), buttons=(0, 0, 0)))
    app.handle(pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=pos, button=button))
    app.handle(pygame.event.Event(pygame.MOUSEBUTTONUP, pos=pos, button=button))


def _drag(app: EditorApp, a, b, steps: int = 4) -> None:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    app.handle(pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=_px(app, a), button=1))
    for t in np.linspace(0, 1, steps + 1)[1:]:
        pos = _px(app, a + t * (b - a))
        app.handle(pygame.event.Event(pygame.MOUSEMOTION, pos=pos, rel=(0, 0), buttons=(1, 0, 0)))
    app.handle(pygame.event.Event(pygame.MOUSEBUTTONUP, pos=_px(app, b), button=1))


def test_draw_wall_obstacle_move_goal_undo_redo_save(app):
    assert app.model.track.size == (800.0, 600.0) and not app.path.exists()
    _key(app, pygame.K_2)
    for point in [(400, 100), (400, 250), (520, 250)]:
        _click(app, point)
    _key(app, pygame.K_RETURN)
    _key(app, pygame.K_3)
    _drag(app, (200, 400), (260, 470))
    _key(app, pygame.K_1)
    _drag(app, (740, 300), (700, 500))
    assert app.model.track.goal.position == (700.0, 500.0)
    app.frame()

    _key(app, pygame.K_z, pygame.KMOD_LCTRL)
    assert app.model.track.goal.position == (740.0, 300.0)
    _key(app, pygame.K_z, pygame.KMOD_LCTRL | pygame.KMOD_LSHIFT)
    assert app.model.track.goal.position == (700.0, 500.0)
    _key(app, pygame.K_z, pygame.KMOD_LCTRL)
    _key(app, pygame.K_y, pygame.KMOD_LCTRL)
    assert app.model.dirty
    _key(app, pygame.K_s, pygame.KMOD_LCTRL)
    assert app.model.status.startswith("saved"), app.model.status
    assert not app.model.dirty

    saved = track_file.load(app.path)
    assert saved.walls == (((400.0, 100.0), (400.0, 250.0), (520.0, 250.0)),)
    assert [(o.x, o.y, o.width, o.height) for o in saved.obstacles] == [(200, 400, 60, 70)]
    assert saved.goal.position == (700.0, 500.0) and saved.goal.radius == 20.0
    assert saved.name == "drawn"
    _key(app, pygame.K_ESCAPE)  # deselect
    _key(app, pygame.K_F1)  # hide the help
    assert not app.show_help
    screen = app.frame()
    assert tuple(screen.get_at(_px(app, (400, 175))))[:3] == PALETTE.wall
    assert tuple(screen.get_at(_px(app, (230, 435))))[:3] == PALETTE.obstacle
    assert tuple(screen.get_at(_px(app, (700, 500))))[:3] == PALETTE.goal


def test_an_unplayable_track_is_not_written(app):
    _key(app, pygame.K_s, pygame.KMOD_LCTRL)
    before = app.path.read_bytes()
    _key(app, pygame.K_2)
    _click(app, (100, 250))
    _click(app, (100, 350), button=3)  # right click adds nothing, ends the wall
    assert app.model.track.walls == ()  # a one-point wall is dropped
    _click(app, (100, 250))
    _click(app, (100, 350))
    _key(app, pygame.K_RETURN)
    _key(app, pygame.K_4)
    _click(app, (100, 300))  # the start on the wall
    _key(app, pygame.K_s, pygame.KMOD_LCTRL)
    assert app.path.read_bytes() == before
    assert app.model.status.startswith("not saved:")
    assert "start: the car's 40x20 px footprint" in app.model.status
    assert any("footprint" in line for line in app.status_lines())
    assert app.model.dirty
    app.frame()


def test_start_pose_goal_radius_delete_and_zoom(app):
    _key(app, pygame.K_4)
    _drag(app, (200, 200), (200, 260))  # drag down: heading 90 deg
    assert app.model.track.start.position == (200.0, 200.0)
    assert app.model.track.start.heading_deg == 90.0
    _key(app, pygame.K_RIGHTBRACKET)
    assert app.model.track.start.heading_deg == 105.0
    _key(app, pygame.K_5)
    _drag(app, (600, 300), (640, 300))
    assert app.model.track.goal == type(app.model.track.goal)((600.0, 300.0), 40.0)
    app.handle(pygame.event.Event(pygame.MOUSEWHEEL, x=0, y=-1, flipped=False))
    assert app.model.track.goal.radius == 30.0

    _key(app, pygame.K_3)
    _drag(app, (300, 100), (340, 140))
    _key(app, pygame.K_1)
    scale = app.renderer.view.scale
    app.handle(pygame.event.Event(pygame.MOUSEWHEEL, x=0, y=2, flipped=False))
    assert app.renderer.view.scale > scale
    _click(app, (320, 120))
    assert app.model.selection == Pick("obstacle", 0)
    _key(app, pygame.K_DELETE)
    assert app.model.track.obstacles == ()
    _key(app, pygame.K_f)
    assert app.renderer.view.scale == pytest.approx(scale)
    app.frame()


def test_quit_asks_twice_when_there_are_unsaved_changes(app):
    app.handle(pygame.event.Event(pygame.QUIT))
    assert not app.running  # nothing changed yet
    app.running = True
    app.model.set_start((100, 100))
    app.handle(pygame.event.Event(pygame.QUIT))
    assert app.running and "unsaved" in app.model.status
    pygame.event.post(pygame.event.Event(pygame.QUIT))
    app.run(max_frames=10)
    assert not app.running


def test_run_editor_refuses_headless_and_says_why(tmp_path, monkeypatch):
    monkeypatch.setattr("sys.platform", "linux")
    monkeypatch.setenv("DISPLAY", "")
    monkeypatch.delenv("DISPLAY")
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(NoDisplayError, match=r"^edit needs a display \(no DISPLAY or WAYLAND"):
        run_editor(tmp_path / "new.yaml")
    assert not (tmp_path / "new.yaml").exists()
